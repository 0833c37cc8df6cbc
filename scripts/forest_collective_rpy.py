"""RPY collective states: a 4 x 4 forest of 16-link filaments above the no-slip wall, dense RPY
(HydroEuler with the Swan-Brady wall mobility) against local drag, at two densities; the order
parameters of wavefamily.chain.collective (order_parameters, classify) over the second half of a short run.

Paper filaments (C = 20, f_k = 2, nu = 1, b = 1), 3-D, the wall of Eq. wallforce (no-slip plane x = -1),
flow h = 0.3 along z; tethers on the wall's plane x = 0 at (0, D i, Z j), i, j = 0..3: D the cross-stream
spacing (the density), Z = 20 b > L along the flow (a filament started straight along z would otherwise run
through the tethers downstream of it), started straight along z (seeded perturbation 0.01), steric sigma = b,
k = 20, dt = 0.02.  The free rate omega_free (for rate_ratio) is one filament's of the same drag above
the same wall (second half of a run of T_FREE).  Each run is a wavefamily.store memo, with a budget.

    OMP_NUM_THREADS=1 PYTHONPATH=$PWD nice -n 10 python3 scripts/forest_collective_rpy.py [OUT] [--t-max T]
"""
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import json
import sys
import time

import numpy as np

import wavefamily as wf
from wavefamily import store
from wavefamily.chain.collective import classify, order_parameters
from wavefamily.chain.forest import simulate_forest
from wavefamily.chain.simulate import model_of
from wavefamily.chain.steric import Steric

argv = list(sys.argv[1:])
T = 40.0
if "--t-max" in argv:
    i = argv.index("--t-max")
    T = float(argv[i + 1])
    del argv[i:i + 2]
args = [a for a in argv if not a.startswith("--")]
OUT = args[0] if args else "forest_out/collective_rpy"
memo = store.Memo(OUT, store.fingerprint("wavefamily.chain.forest", "wavefamily.hydro.filament", "wavefamily.hydro.rpy",
                                         "wavefamily.chain.steric", "wavefamily.chain.collective"))
LINKS, H, DT, T_FREE = 16, 0.3, 0.02, 60.0
SPACINGS = [4.0, 8.0]
ZS = 20.0
if "--spacing" in argv:
    i = argv.index("--spacing")
    SPACINGS = [float(argv[i + 1])]
    del argv[i:i + 2]
m = model_of(wf.paper_scene(links=LINKS, dimension=3, h=H, wall=True))
Z = [0.0, 0.0, 1.0]


def anchors(D):
    return np.array([(0.0, D * i, ZS * j) for i in range(4) for j in range(4)])


def free(drag):
    def run():
        res = simulate_forest([m], np.zeros((1, 3)), [Z], drag=drag, dt=DT, t_max=T_FREE, sample_dt=0.5, seed=0,
                              snapshot_every=10 ** 9, raise_on_failure=True, max_seconds=3000.0)
        half = res.times >= res.times[-1] / 2
        return {"omega_free": float(np.polyfit(res.times[half], res.phases[half, 0], 1)[0])}

    return memo({"free": drag, "links": LINKS, "h": H, "dt": DT, "T": T_FREE, "wall": True}, run)["omega_free"]


rows = []
for D in SPACINGS:
    for drag in ("rpy", "local"):
        wfree = free(drag)

        def run():
            anc = anchors(D)
            F = len(anc)
            st = Steric(np.repeat(np.arange(F), LINKS), np.tile(np.arange(LINKS), F), 1.0, 20.0)
            t0 = time.perf_counter()
            res = simulate_forest([m] * F, anc, [Z] * F, drag=drag, steric=st, dt=DT, t_max=T, sample_dt=0.5, seed=0,
                                  amplitude=0.01, snapshot_every=10 ** 9, raise_on_failure=False, max_seconds=2400.0)
            if len(res.times) < 4:
                return {"status": res.status, "t_end": float(res.times[-1]), "steps": res.steps, "op": None,
                        "patterns": [], "why": {}, "seconds": time.perf_counter() - t0, "series": None}
            op = order_parameters(res, omega_free=wfree)
            cl = classify(op)
            keep = {k: v for k, v in op.items() if k != "series"}
            keep["omega"] = [float(x) for x in op["omega"]]
            return {"status": res.status, "t_end": float(res.times[-1]), "steps": res.steps, "op": keep,
                    "patterns": cl["patterns"], "why": cl["why"], "seconds": time.perf_counter() - t0,
                    "series": {k: np.asarray(v).tolist() for k, v in op["series"].items()}}

        v = memo({"D": D, "Z": ZS, "drag": drag, "links": LINKS, "h": H, "dt": DT, "T": T, "steric": [1.0, 20.0], "seed": 0}, run)
        op = v["op"]
        if op is None:
            print(json.dumps({"D": D, "drag": drag, "status": v["status"], "t_end": v["t_end"]}), flush=True)
            continue
        row = dict(D=D, drag=drag, status=v["status"], t_end=v["t_end"], omega_free=wfree,
                   density=LINKS ** 2 / (D * ZS), **{k: op[k] for k in ("coherence", "polar", "nematic", "swirl",
                                                                                 "spin", "contacts", "rate_ratio")},
                   patterns=v["patterns"], seconds=v["seconds"])
        rows.append(row)
        print(json.dumps(row), flush=True)

print("\n| D / b | tethers per L^2 | drag | status, t | free rate | coherence | polar | swirl | spin | contacts | rate ratio "
      "| patterns | s |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
for r in rows:
    print(f"| {r['D']:g} | {r['density']:.2f} | {r['drag']} | {r['status']}, {r['t_end']:g} | {r['omega_free']:.4f} | "
          f"{r['coherence']:.3f} | {r['polar']:.3f} | {r['swirl']:+.3f} | {r['spin']:.2f} | {r['contacts']:.3f} | "
          f"{r['rate_ratio']:.3f} | {', '.join(r['patterns'])} | {r['seconds']:.0f} |")
