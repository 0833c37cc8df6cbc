"""The chain's rotating (h = 0) and helical states without a wall: stability along h (issue 10).

Resumable: every orbit is a memo of wavefamily.store in FOLDER (default
out/helical_stability/, not committed); a re-run serves the finished points.  Prints one JSON
line per chain size with the points (h, P', leading non-trivial multiplier per rotation period,
verdict) and writes the same to FOLDER/study_N.json.

With --continuum: the continuum helices of the same lengths L = N / rho0 (rho0 = 10^(1/3)) at
the chain's h (wavefamily.filament.stability.helical_stability, 3-D linearisation Eq. S4, BVP
tol 1e-6), one memo per length, and a table of the chain's leading non-trivial multiplier per
rotation period beside the continuum's |exp(lambda P')| (FOLDER/compare_N.json).

Usage: PYTHONPATH=$PWD python3 scripts/helical_stability.py [--links 64 128] [--h 0 0.1 ...]
       [--refine 3] [--max-seconds S] [--folder DIR] [--force] [--continuum]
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
    ap.add_argument("--continuum", action="store_true")
    a = ap.parse_args(argv)
    if a.continuum:
        return continuum(a)
    for n in a.links:
        res = helical_chain_study(n, a.h, folder=Path(a.folder) / f"N{n}", refine=a.refine, force=a.force,
                                  max_seconds=a.max_seconds, progress="stderr")
        store.write_json(Path(a.folder) / f"study_{n}.json", {"kind": "helical_chain_study", **res}, indent=1)
        print(json.dumps(store.jsonable(res)), flush=True)
    return 0


RHO0 = 10.0 ** (1.0 / 3.0)


def continuum(a) -> int:
    from wavefamily.filament.stability import degree_3d, helical_stability

    for n in a.links:
        L = n / RHO0
        memo = store.Memo(Path(a.folder) / "continuum", store.fingerprint("wavefamily.filament.stability"),
                          force=a.force)
        chain = store.read_json(Path(a.folder) / f"study_{n}.json")
        hs = sorted(set(a.h) | ({p["h"] for p in chain["points"]} if chain else set()))
        key = {"study": "helical_continuum", "L": L, "h": hs, "tol": 1e-6, "n": degree_3d(L)}
        rec = memo(key, lambda: {"points": [s.summary() for s in helical_stability(
            L, hs, max_seconds=a.max_seconds, progress="stderr")]})
        cont = {round(p["h"], 9): p for p in rec["points"]}
        rows = []
        for p in (chain["points"] if chain else []):
            c = cont.get(round(p["h"], 9))
            if c is None or not p.get("ok"):
                continue
            rows.append({"h": p["h"], "P_chain": p["P"], "P_continuum": c["period"],
                         "mu_chain": p["mu_lead_period"], "mu_continuum": c["mu_lead_period"],
                         "sigma_chain": p["sigma_lead"], "sigma_continuum": c["leading"][0],
                         "stable_chain": p["stability"] == "stable", "stable_continuum": c["stable"]})
        out = {"links": n, "L": L, "continuum": rec["points"], "compare": rows}
        store.write_json(Path(a.folder) / f"compare_{n}.json", {"kind": "helical_compare", **out}, indent=1)
        for r in rows:
            print(f"N = {n}  h = {r['h']:.4f}  P' chain {r['P_chain']:.5f} continuum {r['P_continuum']:.5f}  "
                  f"mu/period chain {r['mu_chain']:.4f} continuum {r['mu_continuum']:.4f}  "
                  f"sigma chain {r['sigma_chain']:.5f} continuum {r['sigma_continuum']:.5f}", flush=True)
        if not rows:
            for c in rec["points"]:
                print(json.dumps(c), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
