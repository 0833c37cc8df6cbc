"""The wall transitions as bifurcations of periodic orbits: the full study (issue 10).

    PYTHONPATH=$PWD python3 scripts/wall_bifurcations.py [--links 64] [--branches flat,up,down]
        [--out wall_study] [--end-drag half] [--dh 0.01] [--max-hours 2]

Branches of paper_scene(N, h, wall=True) (SBDF2, dt = 0.02 refined to 0.01 / 0.005 where the
trivial multiplier is off by more than 1e-6):

* ``flat``  the flat wave, from the straight start at h = 0.35 (simulate, then shooting), continued
  up to 0.45;
* ``up``    the out-of-plane orbit from the straight start at h = 0.40, continued up to 0.45;
* ``down``  the same orbit continued down to 0.30.

Every step and every location solve is a memo in OUT/N{links}/memo (wavefamily.store): a killed
run resumes where it stopped.  The summary (points without state vectors, transitions,
hysteresis) is written to OUT/N{links}/study.json (sealed, atomic) and printed.
"""

import argparse
import json
import sys
import time
from pathlib import Path

from wavefamily import store
from wavefamily.orbits import periodic_orbit
from wavefamily.orbits.chain import ChainSystem
from wavefamily.orbits.wall import (SOLVER_MODULES, WallBranch, _orbit_from_record, point_record, refine_orbit,
                                    trace_branch, wall_scene)

BRANCHES = {"flat": (0.35, 0.45), "up": (0.40, 0.45), "down": (0.40, 0.30)}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--links", type=int, default=64)
    ap.add_argument("--branches", default="flat,up,down")
    ap.add_argument("--out", default="wall_study")
    ap.add_argument("--end-drag", default="half", choices=("half", "full"))
    ap.add_argument("--dh", type=float, default=0.01)
    ap.add_argument("--max-hours", type=float, default=2.0)
    ap.add_argument("--start", type=float, nargs="*", default=None,
                    help="override the start h of each branch given (same order as --branches)")
    a = ap.parse_args(argv)
    N = a.links
    out = Path(a.out) / f"N{N}"
    out.mkdir(parents=True, exist_ok=True)
    memo = store.Memo(out / "memo", store.fingerprint(*SOLVER_MODULES))
    t0 = time.perf_counter()

    def say(msg):
        print(f"[{time.perf_counter() - t0:7.0f} s] {msg}", file=sys.stderr, flush=True)

    def family_of_steps(h, M):
        return ChainSystem(wall_scene(N, h, a.end_drag), M)

    def start_at(h):
        def fn():
            o = periodic_orbit(wall_scene(N, h, a.end_drag), raise_on_failure=False)
            o = refine_orbit(family_of_steps, h, o)
            rec = point_record(h, o)
            rec["simulation"] = o.info.get("simulation")
            return rec
        rec = memo({"what": "start", "links": N, "h": h, "end_drag": a.end_drag}, fn)
        return _orbit_from_record(rec), rec

    names = a.branches.split(",")
    summary = {"links": N, "end_drag": a.end_drag, "dh": a.dh, "branches": {}}
    for i, name in enumerate(names):
        h0, h1 = BRANCHES[name]
        if a.start and i < len(a.start):
            h0 = a.start[i]
        o0, rec0 = start_at(h0)
        say(f"{name}: start at h = {h0}: P' = {rec0['P']:.9g}, status {rec0['status']}, "
            f"flatness {rec0['flatness']:.3g}, simulation {rec0.get('simulation')}")
        if rec0["status"] not in ("converged", "trivial_multiplier_off"):
            summary["branches"][name] = {"status": "no_start", "start": rec0["status"]}
            continue
        br = trace_branch(name, family_of_steps, o0, h0, h1, a.dh, memo=memo,
                          key={"links": N, "end_drag": a.end_drag, "h_start": h0},
                          max_seconds=a.max_hours * 3600, progress=say)
        summary["branches"][name] = branch_summary(br, rec0)
        store.write_json(out / "study.json", summary, indent=1)
    print(json.dumps(summary, indent=1))


def branch_summary(br: WallBranch, rec0) -> dict:
    return {"status": br.status, "message": br.message, "start_simulation": rec0.get("simulation"),
            "points": [{"h": p.h, "P": p.P, "T": p.T, "steps": p.steps, "stability": p.stability,
                        "max_mu": p.max_mu, "mu": [[m.real, m.imag] for m in p.mu],
                        "trivial_error": p.trivial_error, "residual": p.residual, "status": p.status,
                        "flatness": p.flatness} for p in br.points],
            "transitions": [t.record() for t in br.transitions],
            "end": br.end.record() if br.end is not None else None}


if __name__ == "__main__":
    main()
