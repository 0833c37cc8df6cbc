"""Extend a committed wall-study branch from its last stored orbit (issue 10, the lower transition).

    PYTHONPATH=$PWD python3 scripts/wall_branch_extend.py BRANCH H_STOP [--links 64] [--dh 0.0025]
        [--dh-min 1.25e-4] [--out wall_study] [--max-hours 1] [--commit]

BRANCH is a branch of wavefamily/orbits/wall_study_N{links}.json (flat, up, down).  Its last point's
flow-map state is shot again at its h and steps (SBDF2, the compiled step where available; this
checks the stored orbit: the residual must come out at the tolerance), then
:func:`wavefamily.orbits.wall.trace_branch` continues it towards H_STOP (pseudo-arclength by the
continuation core, first step --dh): crossings of the unit circle located by the core's bifurcation
detector (to 1e-5), a fold by its fold detector, the orbits past a fold stored as BRANCH_unstable.  Every step is a memo in OUT/N{links}/memo (wavefamily.store,
the study's memo: a killed run resumes).  The branch (old points, then the new ones) is written to
OUT/N{links}/extend_{BRANCH}.json; with --commit it replaces the branch in the committed study
(wavefamily/orbits/wall_study_N{links}.json, sealed, with the solver fingerprint).
"""

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from wavefamily import store
from wavefamily.orbits import wall
from wavefamily.orbits.chain import ChainSystem
from wavefamily.orbits.core import OrbitOptions, shoot


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("branch")
    ap.add_argument("h_stop", type=float)
    ap.add_argument("--links", type=int, default=64)
    ap.add_argument("--dh", type=float, default=0.0025)
    ap.add_argument("--dh-min", type=float, default=1.25e-4)
    ap.add_argument("--end-drag", default="half", choices=("half", "full"))
    ap.add_argument("--out", default="wall_study")
    ap.add_argument("--max-hours", type=float, default=1.0)
    ap.add_argument("--commit", action="store_true")
    ap.add_argument("--as-part", default=None, metavar="NAME",
                    help="with --commit: store the new points as a branch NAME of their own (a part of BRANCH, "
                         "e.g. down_low; Fig. wall_multipliers' PART_OF) with this run's solver fingerprint, the "
                         "study's other branches and its fingerprint unchanged")
    ap.add_argument("--max-points", type=int, default=40)
    a = ap.parse_args(argv)
    out = Path(a.out) / f"N{a.links}"
    out.mkdir(parents=True, exist_ok=True)
    memo = wall.study_memo(out / "memo")
    t0 = time.perf_counter()

    def say(msg):
        print(f"[{time.perf_counter() - t0:7.0f} s] {msg}", file=sys.stderr, flush=True)

    path = Path(wall.__file__).parent / wall.STUDY_FILE.format(links=a.links)
    committed = store.read_json(path)
    if committed is None or a.branch not in committed["summary"]["branches"]:
        raise SystemExit(f"{path}: no branch {a.branch!r}")
    old = committed["summary"]["branches"][a.branch]
    last = old["points"][-1]
    if committed["summary"].get("end_drag", "half") != a.end_drag:
        raise SystemExit("the committed study has another end drag")

    def family_of_steps(h, M):
        return ChainSystem(wall.wall_scene(a.links, h, a.end_drag), M, kernel="auto")

    opts = OrbitOptions(max_newton=8)
    omega0 = family_of_steps(last["h"], 1).model.omega0

    def fn():
        sysl = family_of_steps(last["h"], last["steps"])
        o = shoot(sysl, np.asarray(old["last_vector"]), last["T"], options=opts, raise_on_failure=False,
                  info={"omega0": omega0})
        return wall.point_record(last["h"], o, omega0)

    key0 = {"what": "extend_start", "links": a.links, "branch": a.branch, "h": last["h"], "steps": last["steps"],
            "end_drag": a.end_drag}
    rec0 = memo(key0, fn)
    say(f"{a.branch}: restart at h = {last['h']}: {rec0['status']}, P' = {rec0['P']:.10g} (stored "
        f"{last['P']:.10g}), residual {rec0['residual']:.2e}, |mu|max {max(abs(complex(*m)) for m in rec0['mu']):.4g}")
    o0 = wall._orbit_from_record(rec0)
    br = wall.trace_branch(a.branch, family_of_steps, o0, last["h"], a.h_stop, a.dh, memo=memo,
                           key={"links": a.links, "end_drag": a.end_drag, "h_start": last["h"], "extend": True},
                           options=opts, dh_min=a.dh_min, max_seconds=a.max_hours * 3600, progress=say,
                           max_points=a.max_points)
    parts = wall.branch_summaries(br, {"simulation": old.get("start_simulation")})
    new = parts[a.branch]
    merged = dict(new)
    merged["points"] = old["points"] + new["points"][1:]
    merged["transitions"] = old.get("transitions", []) + new["transitions"]
    merged["extended_from"] = {"h": last["h"], "P_restart": rec0["P"], "residual_restart": rec0["residual"]}
    store.write_json(out / f"extend_{a.branch}.json", {"summary": merged}, indent=1)
    print(json.dumps({k: v for k, v in merged.items() if k not in ("last_vector",)}, indent=1))
    if a.commit and a.as_part:
        summ = dict(committed["summary"])
        part = dict(new, made_by="scripts/wall_branch_extend.py " + " ".join(sys.argv[1:]),
                    solver_fingerprint=store.fingerprint(*wall.SOLVER_MODULES), created=store.utc_now(),
                    extended_from=merged["extended_from"], part_of=a.branch)
        summ["branches"] = {**summ["branches"], a.as_part: part,
                            **{a.as_part + k[len(a.branch):]: v for k, v in parts.items() if k != a.branch}}
        store.write_json(path, {**{k: v for k, v in committed.items() if k not in ("summary", "checksum")},
                                "summary": summ, "made_by": committed.get("made_by", "")
                                + "; scripts/wall_branch_extend.py " + " ".join(sys.argv[1:])}, indent=1)
        say(f"committed {path} ({a.as_part}: {len(new['points'])} points)")
    elif a.commit:
        summ = dict(committed["summary"])
        summ["branches"] = {**summ["branches"], a.branch: merged,
                            **{k: v for k, v in parts.items() if k != a.branch}}  # the side past a fold
        store.write_json(path, {"summary": summ, "created": store.utc_now(), "environment": store.environment(),
                                "solver_fingerprint": store.fingerprint(*wall.SOLVER_MODULES),
                                "made_by": (committed.get("made_by", "") + "; scripts/wall_branch_extend.py "
                                            + " ".join(sys.argv[1:]))}, indent=1)


if __name__ == "__main__":
    main()
