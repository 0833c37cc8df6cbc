"""Cost per step of a forest with local drag + steric (ForestLocalEuler) against the number of beads n:
the stacked step (all filaments as one (F, N, d) array) and the per-filament reference path
(stacked=False) side by side in one run, with the steric force's share; fitted power laws and the
largest forest a run of 5000 steps (t = 100 at dt = 0.02) reaches in ten minutes.  3-D forests of
16-link paper filaments (h = 0.3) on a square lattice of spacing 3 b, started straight along z (seeded perturbation 0.01), steric sigma = b,
k = 20.  Timings: medians of repeated steps (after a warm-up step), interleaved; writes the plot
scripts/forest_cost_local.png.

    OMP_NUM_THREADS=1 PYTHONPATH=$PWD nice -n 10 python3 scripts/forest_cost_local.py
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

from _args import median_step

LINKS = 16
m = model_of(wf.paper_scene(links=LINKS, dimension=3, h=0.3))


rows = []
for k in (2, 4, 8, 16, 32, 64):
    F = k * k
    anc = lattice_anchors(k, k, 3.0)
    st = Steric(np.repeat(np.arange(F), LINKS), np.tile(np.arange(LINKS), F), 1.0, 20.0)
    r0 = straight_state([m] * F, np.tile([0.0, 0.0, 1.0], (F, 1)), amplitude=0.01, seed=1)
    reps = 30 if F <= 256 else 6
    fast = ForestLocalEuler([m] * F, 0.02, anchors=anc, extra_force=st)
    slow = ForestLocalEuler([m] * F, 0.02, anchors=anc, extra_force=st, stacked=False)
    sf, ss = fast.step(fast.start(r0)), slow.step(slow.start(r0))
    cf, cs = [], []
    for _ in range(2):  # interleaved: both see the same load
        c, sf = median_step(fast, sf, reps)
        cf.append(c)
        c, ss = median_step(slow, ss, reps)
        cs.append(c)
    X = fast.world(sf["r"])
    ts = []
    for _ in range(reps):
        t = time.perf_counter()
        st(X)
        ts.append(time.perf_counter() - t)
    rows.append(dict(F=F, n=F * LINKS, stacked=min(cf), per_filament=min(cs), steric=float(np.median(ts)),
                     pairs=st.n_pairs))
    print(json.dumps(rows[-1]), flush=True)

print("\n| F | n beads | stacked s/step | per-filament s/step | ratio | steric share of stacked |")
print("|---|---|---|---|---|---|")
for r in rows:
    print(f"| {r['F']} | {r['n']} | {r['stacked']:.3g} | {r['per_filament']:.3g} | {r['per_filament'] / r['stacked']:.1f} | "
          f"{r['steric'] / r['stacked']:.2f} |")
n = np.array([r["n"] for r in rows], float)
for key in ("stacked", "per_filament"):
    s = np.array([r[key] for r in rows])
    big = n >= 1024
    p, lc = np.polyfit(np.log(n[big]), np.log(s[big]), 1)
    n10 = np.exp((np.log(600.0 / 5000) - lc) / p)
    print(f"{key}: cost ~ n^{p:.2f} over n = {int(n[big].min())}..{int(n.max())}; 5000 steps in 10 min up to "
          f"n ~ {n10:.0f} beads ({n10 / LINKS:.0f} filaments of {LINKS} links)")
print(f"load average: {os.getloadavg()}")

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

fig, ax = plt.subplots(figsize=(5.5, 4))
ax.loglog(n, [r["stacked"] for r in rows], "o-", label="stacked (one array)")
ax.loglog(n, [r["per_filament"] for r in rows], "s--", label="per filament (reference)")
ax.loglog(n, [r["steric"] for r in rows], "^:", label="steric force alone")
ax.loglog(n, rows[-1]["stacked"] * n / n[-1], "k-", lw=0.5, label="O(n)")
ax.set_xlabel("beads n")
ax.set_ylabel("seconds per step")
ax.set_title("local drag + steric, 16-link filaments")
ax.legend(fontsize=8)
fig.tight_layout()
fig.savefig(os.path.join(os.path.dirname(__file__), "forest_cost_local.png"), dpi=110)
