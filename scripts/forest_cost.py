"""Cost per step against the number of beads n: local drag + steric (ForestLocalEuler, O(n)) and
dense RPY (HydroEuler, O(n^2) mobility + O((n d)^3) solve), and the matrix-free RPY product
(mobility_times, O(n^2)); fitted power laws and the largest forest a 10-minute run of 5000 steps
(t = 100 at dt = 0.02) reaches.  3-D forests of 16-link paper filaments on a square lattice
(spacing 6 b, steric sigma = b, k = 50).  Timings are medians of repeated steps in this one run.

    PYTHONPATH=$PWD python3 scripts/forest_cost.py
"""
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import json
import time

import numpy as np

import wavefamily as wf
from wavefamily.chain.forest import ForestLocalEuler, lattice_anchors, straight_state
from wavefamily.chain.simulate import model_of
from wavefamily.chain.steric import Steric
from wavefamily.hydro import mobility_times
from wavefamily.hydro.filament import HydroEuler

LINKS = 16
m = model_of(wf.paper_scene(links=LINKS, dimension=3))


def forest(F):
    k = int(np.ceil(np.sqrt(F)))
    anc = lattice_anchors(k, k, 6.0)[:F]
    st = Steric(np.repeat(np.arange(F), LINKS), np.tile(np.arange(LINKS), F), 1.0, 50.0)
    r0 = straight_state([m] * F, np.tile([0.0, 0.0, 1.0], (F, 1)), seed=1)
    return anc, st, r0


def per_step(integ, r0, reps):
    s = integ.start(r0)
    s = integ.step(s)
    ts = []
    for _ in range(reps):
        t = time.perf_counter()
        s = integ.step(s)
        ts.append(time.perf_counter() - t)
    return float(np.median(ts))


rows = []
for F in (1, 4, 16, 64, 256, 1024):
    anc, st, r0 = forest(F)
    c = per_step(ForestLocalEuler([m] * F, 0.02, anchors=anc, extra_force=st), r0, 5 if F >= 256 else 20)
    rows.append(dict(method="local+steric", F=F, n=F * LINKS, seconds=c))
    print(json.dumps(rows[-1]), flush=True)
for F in (1, 2, 4, 8, 16):
    anc, st, r0 = forest(F)
    c = per_step(HydroEuler([m] * F, 0.02, drag="rpy", anchors=anc, extra_force=st), r0, 3 if F >= 8 else 10)
    rows.append(dict(method="dense rpy", F=F, n=F * LINKS, seconds=c))
    print(json.dumps(rows[-1]), flush=True)
rng = np.random.default_rng(0)
for n in (256, 1024, 4096):
    x = rng.uniform(0, n ** (1 / 3) * 2, (n, 3))
    f = rng.standard_normal((n, 3))
    t = time.perf_counter()
    mobility_times(x, f, 0.5, 1.0)
    rows.append(dict(method="rpy product", F=None, n=n, seconds=time.perf_counter() - t))
    print(json.dumps(rows[-1]), flush=True)

print("\n| method | n beads | s per step (product) |")
print("|---|---|---|")
for r in rows:
    print(f"| {r['method']} | {r['n']} | {r['seconds']:.3g} |")
for meth in ("local+steric", "dense rpy", "rpy product"):
    R = [r for r in rows if r["method"] == meth]
    n = np.array([r["n"] for r in R], float)
    s = np.array([r["seconds"] for r in R])
    big = n >= n.max() / 16  # fit the larger sizes (the small ones are per-call overhead)
    p, lc = np.polyfit(np.log(n[big]), np.log(s[big]), 1)
    line = f"{meth}: cost ~ n^{p:.2f} over n = {int(n[big].min())}..{int(n.max())}"
    if meth != "rpy product":
        n10 = float(np.exp((np.log(600.0 / 5000) - lc) / p))
        line += f"; 5000 steps in 10 min up to n ~ {n10:.3g} beads ({n10 / LINKS:.3g} filaments of {LINKS} links)"
    print(line)
print("load average:", os.getloadavg())
