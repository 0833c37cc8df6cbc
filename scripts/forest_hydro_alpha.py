"""alpha(h), Rc' and P' of the single tethered filament above the wall (3-D, N = 32) with the paper's
local drag, resistive-force theory (zeta_par = zeta_perp / 2) and the RPY mobility (Swan-Brady wall),
over h = 0.1 .. 0.6; and the planar N = 64 filament with RPY run long (is there a steady state?).

The points run through wavefamily.chain.sweep.map_points (``--jobs J`` worker processes); each
finished point is a store memo (per-point file, keyed by the case and the source fingerprint of
the simulators): a kill loses at most the points in progress, a rerun serves the finished ones.
Local drag is the package's simulate() (SBDF2, the paper's model); RFT and RPY are
simulate_hydro(method="sbdf2") (HydroSBDF2, second order, dense).

    OMP_NUM_THREADS=1 PYTHONPATH=$PWD nice -n 10 python3 scripts/forest_hydro_alpha.py [OUT] [--jobs J] [--drags a,b] [--quick | --n64] [--drags a,b] [--names n1,n2] [--report]
"""
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import json
import time

import numpy as np

from wavefamily import store
from wavefamily.chain.sweep import map_points
from wavefamily.figures.hydro_alpha import case
from wavefamily.figures.hydro_alpha import point as compute  # one point: the figure's (top level, picklable)

import _args

HS = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6)
DRAGS = ("local_sbdf2", "rft", "rpy")


def cases(quick: bool) -> list:
    hs = (0.2, 0.4) if quick else HS
    out = []
    for h in hs:
        for drag in DRAGS:
            out.append(case(h, drag, t_max=200.0 if quick else 600.0))
    return out


def cases_n64() -> list:
    """The steady N = 64 states at h = 0 (``--n64``): planar without a wall, planar with the wall of
    Eq. wallforce (the plane of motion normal to the wall) and 3-D with the wall; RPY against local drag."""
    out = []
    for name, dim, wall in (("planar_N64", 2, False), ("planar_N64_wall", 2, True), ("wall3d_N64", 3, True)):
        for drag in ("local_sbdf2", "rpy"):
            out.append(dict(name=name, links=64, dimension=dim, h=0.0, wall=wall, drag=drag, dt=0.05,
                            t_max=3000.0, window=100.0, rtol=1e-3, max_seconds=3000.0))
    return out


def main():
    A = _args.parse(__doc__, "forest_out/hydro_alpha", jobs=True,
                    subsets={"--drags": (str, "a subset of the drags, e.g. a second process for the cheap ones: local_sbdf2,rft"),
                             "--names": (str, "a subset of the cases, e.g. a second process for one: planar_N64_wall")},
                    flags={"--quick": "h = 0.2, 0.4 to t = 200", "--n64": "the steady N = 64 states at h = 0",
                           "--report": "only the table of the finished points"})
    jobs, drags, names, quick, n64, out = A.jobs, A.drags, A.names, A.quick, A.n64, A.out
    memo = _args.memo(out, "wavefamily.hydro.filament", "wavefamily.hydro.implicit", "wavefamily.chain.simulate")
    todo, results = [], {}
    for c in (cases_n64() if n64 else cases(quick)):
        if (drags is not None and c["drag"] not in drags) or (names is not None and c["name"] not in names):
            continue
        rec = store.read_json(memo.path(c), expect={"key": c, "fingerprint": memo.fingerprint})
        if rec is not None:
            results[c["name"] + "/" + c["drag"]] = (c, rec["value"])
        else:
            todo.append(c)
    todo.sort(key=lambda c: c["drag"] != "rpy")  # the RPY points (the longest) first

    def done(tag, value):
        c = next(c for c in todo if c["name"] + "/" + c["drag"] == tag)
        results[tag] = (c, memo(c, lambda: value))
        print(json.dumps({"case": c["name"], "drag": c["drag"], **{k: v for k, v in value.items() if k not in ("windows", "final_state")}}),
              flush=True)

    if A.report:  # only the table of the finished points
        todo = []
    map_points(compute, [(c["name"] + "/" + c["drag"], (c,)) for c in todo], done, max_workers=jobs)
    print("\n| h | drag | status | Rc' | P' | alpha | beta = Rc'^-3 | t_end | s |\n|---|---|---|---|---|---|---|---|---|")
    for tag in sorted(results, key=lambda t: (results[t][0]["h"], DRAGS.index(results[t][0]["drag"]))):
        c, v = results[tag]
        f = lambda x: "-" if x is None else f"{x:.4g}"  # noqa: E731
        beta = None if v["Rc_mid"] is None else v["Rc_mid"] ** -3
        print(f"| {c['name']} | {c['drag']} | {v['status']} | {f(v['Rc_mid'])} | {f(v['period'])} | {f(v['alpha'])} "
              f"| {f(beta)} | {v['t_end']:.0f} | {v['seconds']:.0f} |")


if __name__ == "__main__":
    main()
