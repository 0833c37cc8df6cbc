"""The chain's rotating (h = 0) and helical states without a wall: stability along h (issue 10).

Resumable: every orbit is a memo of wavefamily.store in FOLDER (default
out/helical_stability/, not committed); a re-run serves the finished points.  Prints one JSON
line per chain size with the points (h, P', leading non-trivial multiplier per rotation period,
verdict) and writes the same to FOLDER/study_N.json.

Usage: PYTHONPATH=$PWD python3 scripts/helical_stability.py [--links 64 128] [--h 0 0.1 ...]
       [--refine 3] [--max-seconds S] [--folder DIR] [--force]
"""

import argparse
import json
import sys
from pathlib import Path

from wavefamily import store
from wavefamily.orbits.helical import DEFAULT_H_GRID, helical_chain_study


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--links", type=int, nargs="+", default=[64, 128])
    ap.add_argument("--h", type=float, nargs="+", default=list(DEFAULT_H_GRID))
    ap.add_argument("--refine", type=int, default=3)
    ap.add_argument("--max-seconds", type=float, default=None)
    ap.add_argument("--folder", default="out/helical_stability")
    ap.add_argument("--force", action="store_true")
    a = ap.parse_args(argv)
    for n in a.links:
        res = helical_chain_study(n, a.h, folder=Path(a.folder) / f"N{n}", refine=a.refine, force=a.force,
                                  max_seconds=a.max_seconds, progress="stderr")
        store.write_json(Path(a.folder) / f"study_{n}.json", {"kind": "helical_chain_study", **res}, indent=1)
        print(json.dumps(store.jsonable(res)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
