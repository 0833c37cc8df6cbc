"""The flat branch below h = 0.38 (issue 10 (a): the hysteresis' lower end on the flat side).

    PYTHONPATH=$PWD python3 scripts/wall_flat_down.py [--links 64] [--stop 0.02] [--dh 0.01] [--max-points 40]
        [--max-hours 1] [--out out/wall_flat_down] [--replay] [--commit]

Starts from the flat control orbit stored in the committed study (``summary["controls"]["flat"]``,
h = 0.38, M = 1098; scripts/wall_controls.py) and traces the flat branch down in h by
:func:`wavefamily.orbits.wall.trace_branch` (the continuation core's pseudo-arclength with its fold and
bifurcation detectors; the trivial multiplier of every point as the monodromy's eigenvalue).  Every
solve is a memo in OUT/N{links}/ (a kill loses at most the solve in progress; rerun with the same
arguments to resume, --replay to rebuild from the memos only).  With --commit the branch is written
into the committed study as ``flat_down`` (its points, transitions and end), with provenance.
"""

import argparse
import json
import sys
import time
from pathlib import Path

from wavefamily import store
from wavefamily.orbits import wall
from wavefamily.orbits.chain import ChainSystem
from wavefamily.orbits.core import OrbitOptions


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--links", type=int, default=64)
    ap.add_argument("--stop", type=float, default=0.02)
    ap.add_argument("--dh", type=float, default=0.01)
    ap.add_argument("--max-points", type=int, default=40)
    ap.add_argument("--max-hours", type=float, default=1.0)
    ap.add_argument("--out", default="out/wall_flat_down")
    ap.add_argument("--replay", action="store_true")
    ap.add_argument("--commit", action="store_true")
    a = ap.parse_args(argv)
    t0 = time.perf_counter()

    def say(msg):
        print(f"[{time.perf_counter() - t0:7.0f} s] {msg}", file=sys.stderr, flush=True)

    study = wall.load_study(a.links)
    c = dict(study["controls"]["flat"])
    c.setdefault("multipliers", c["mu"])
    start = wall._orbit_from_record(c)

    def family_of_steps(h, M):
        return ChainSystem(wall.wall_scene(a.links, h), M, kernel="auto")

    memo = wall.study_memo(Path(a.out) / f"N{a.links}")
    br = wall.trace_branch("flat_down", family_of_steps, start, c["h"], a.stop, a.dh, memo=memo,
                           key={"links": a.links, "end_drag": "half", "h_start": c["h"], "from": "controls.flat"},
                           options=OrbitOptions(max_newton=8), max_points=a.max_points,
                           max_seconds=a.max_hours * 3600, progress=say, replay=a.replay)
    for p in br.points:
        say(f"  h = {p.h:.8f} P' {p.P:.8f} {p.stability} |mu|max {p.max_mu:.4f} triv {p.trivial_error:.1e} "
            f"flat {p.flatness:.3g} {p.status}")
    parts = wall.branch_summaries(br, {"simulation": None})
    Path(a.out).mkdir(parents=True, exist_ok=True)
    store.write_json(Path(a.out) / f"flat_down_N{a.links}.json", {"summary": parts}, indent=1)
    print(json.dumps({k: {kk: vv for kk, vv in v.items() if "vector" not in kk} for k, v in parts.items()},
                     indent=1, default=str))
    if a.commit:
        path = Path(wall.__file__).parent / wall.STUDY_FILE.format(links=a.links)
        committed = store.read_json(path)
        summ = dict(committed["summary"])
        summ["branches"] = {**summ["branches"], **parts}
        store.write_json(path, {**{k: v for k, v in committed.items() if k not in ("summary", "checksum")},
                                "summary": summ, "made_by": committed.get("made_by", "")
                                + "; scripts/wall_flat_down.py " + " ".join(sys.argv[1:])}, indent=1)
        say(f"committed {path}")


if __name__ == "__main__":
    main()
