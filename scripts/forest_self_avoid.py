"""What self-avoidance does to the selected Rc' and P' of the paper's filament (local drag).

The paper's planar spiral passes through itself; here non-adjacent beads of the filament repel
(Steric with self_avoid, sigma = b, k = 50, |i - j| > 2) and the run is compared with the same run
without it.  Rc_mid and P' over t in [T/2, T] with the package's observables.

    PYTHONPATH=$PWD python3 scripts/forest_self_avoid.py [T] [N]
"""
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
import sys

import numpy as np

import wavefamily as wf
from wavefamily.chain.forest import simulate_forest
from wavefamily.chain.observables import Period, RcMid
from wavefamily.chain.simulate import initial_state, model_of
from wavefamily.chain.steric import Steric

T = float(sys.argv[1]) if len(sys.argv) > 1 else 300.0
N = int(sys.argv[2]) if len(sys.argv) > 2 else 64
print("| dimension | self-avoidance | Rc' | P' | min non-adjacent distance / b |")
print("|---|---|---|---|---|")
for dim in (2, 3):
    sc = wf.paper_scene(links=N, dimension=dim)
    m = model_of(sc)
    for sa in (False, True):
        st = Steric(np.zeros(N, int), np.arange(N), 1.0, 50.0, self_avoid=True) if sa else None
        res = simulate_forest([m], np.zeros((1, dim)), [np.eye(dim)[-1]], steric=st, dt=0.02, t_max=T,
                              sample_dt=0.1, snapshot_every=1, initial=initial_state(sc), raise_on_failure=False)
        keep = res.snapshot_times >= T / 2
        rc, pe = RcMid(N, 1.0), Period(N, 1.0)
        for t, X in zip(res.snapshot_times[keep], res.snapshots[keep]):
            rc.sample(X, t)
            pe.sample(X, t)
        p = pe.window()
        r = rc.window(p["span"])
        X = res.snapshots[keep]
        dmin = min(np.min(np.linalg.norm(x[:, None] - x[None], axis=-1)[np.triu_indices(N, 3)]) for x in X[::10])
        print(f"| {dim} | {sa} | {r['Rc_mid'] / m.rho0:.4f} | {p['period'] * m.omega0:.3f} | {dmin:.3f} | ({res.status})",
              flush=True)
