"""Cost per step against the number of beads n for the three forest paths, side by side in one run:

* local drag + steric: the stacked ForestLocalEuler (O(n));
* dense RPY: HydroEuler (free space; HydroSBDF2 costs the same per step and is the same code), with the
  dense step before this session's change (dense M K and M G^T products, mobility through rpy_blocks;
  written out below as `OldDense`) timed beside it for the speedup (same trajectory to rounding:
  tests/test_hydro_sbdf2.py::test_sparse_product_step_is_the_dense_step);
* the multipole path: HydroKrylov with FMM products (fmm3dpy, eps 1e-10 by default; here eps = 1e-6),
  and HydroKrylov with the direct matrix-free product beside it.

3-D forests of 16-link paper filaments (C = 20, f_k = 2, h = 0.3) on a square lattice of spacing 3 b,
straight along z with a seeded perturbation (0.01, as scripts/forest_cost_local.py), steric sigma = b, k = 20, dt = 0.02.  Timings:
medians of repeated steps after one warm-up step (fewer repeats for the slow ones, stated in the
output), the paths' steps alternated one by one at each size so that they see the same load.  The timings are CPU seconds
(time.process_time, one BLAS thread; wall seconds kept in the memos).  64 and 256 filaments (n = 1024, 4096)
take one hydro step each without a warm-up (dense where memory allows: n d = 12288 at 256 filaments, 4.9 GB peak resident;
Krylov with FMM products where fmm3dpy is installed; the direct Krylov product at 64 only), each path its own
memo.  Fitted power laws over the
largest sizes of each path, and from them the largest forest each path runs 5000 steps of in ten
minutes (0.12 s per step), extrapolated; ``--check`` then runs simulate_forest at the predicted size
(local, dense) for CHECK_STEPS steps and compares its measured seconds per step with the law.  Each
size is a wavefamily.store memo (a kill loses the size in progress).  Writes forest_cost_paths.png.

    OMP_NUM_THREADS=1 PYTHONPATH=$PWD nice -n 10 python3 scripts/forest_cost_paths.py [OUT] [--check]
"""
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import json
import math
import sys
import time

import numpy as np
import scipy.linalg as sla

import wavefamily as wf
from wavefamily.chain.forest import ForestLocalEuler, lattice_anchors, simulate_forest, straight_state
from wavefamily.chain.simulate import model_of
from wavefamily.chain.steric import Steric
from wavefamily.hydro import fmm
from wavefamily.hydro.filament import HydroEuler, _embed
from wavefamily.hydro.implicit import HydroKrylov
from wavefamily.hydro.rpy import rpy_blocks

import _args

A = _args.parse(__doc__, "forest_out/cost_paths",
                # --only-paths a,b: at the one-step sizes measure only these paths (a second process can then run another
                # path of the same size at the same time; each path is its own memo, and a last run without the option
                # tabulates them all)
                subsets={"--only-paths": (str, "at the one-step sizes, only these paths")},
                flags={"--check": "run simulate_forest at the predicted ten-minute sizes"})
OUT = A.out
CHECK = A.check
ONLY = A.only_paths
LINKS, SPACING, DT = 16, 3.0, 0.02
BUDGET = 600.0 / 5000  # seconds per step for 5000 steps in ten minutes
CHECK_STEPS = 300
m = model_of(wf.paper_scene(links=LINKS, dimension=3, h=0.3))
memo = _args.memo(OUT, "wavefamily.chain.forest", "wavefamily.hydro.filament", "wavefamily.hydro.implicit",
                  "wavefamily.hydro.rpy", "wavefamily.hydro.fmm", "wavefamily.chain.steric")


class OldDense(HydroEuler):
    """The dense step as it was before this session (dense products): the speedup's reference."""

    def step(self, state, max_newton=20, tol=1e-12):
        r, lam = state["r"], state["lam"]
        n, d = r.shape
        x = _embed(self.world(r))
        B = rpy_blocks(x, x, self.a, wall=self.wall, normal=0, self_pairs=np.eye(n, dtype=bool))
        M = B.transpose(0, 2, 1, 3).reshape(n * d, n * d) / (6.0 * math.pi * self.eta * self.a)
        Gt = self._tension_columns(self.links(r))
        rhs = r.ravel() + self.dt * (M @ (self.forces(r).ravel() + Gt @ lam))
        rhs.reshape(n, d)[:, -1] += self.dt * self._v_s
        lu = sla.lu_factor(np.eye(n * d) + self.dt * (M @ self._K), check_finite=False)
        r_star = sla.lu_solve(lu, rhs, check_finite=False).reshape(n, d)
        rr, mu = self._project(r_star, (self.dt * (M @ Gt)).reshape(n, d, n), max_newton, tol)
        self.n_steps += 1
        return {"r": rr, "lam": lam + mu}


def setup(k):
    F = k * k
    anc = lattice_anchors(k, k, SPACING)
    st = Steric(np.repeat(np.arange(F), LINKS), np.tile(np.arange(LINKS), F), 1.0, 20.0)
    r0 = straight_state([m] * F, np.tile([0.0, 0.0, 1.0], (F, 1)), amplitude=0.01, seed=1)
    return F, anc, st, r0


def make(path, k):
    F, anc, st, r0 = setup(k)
    if path == "local":
        return ForestLocalEuler([m] * F, DT, anchors=anc, extra_force=st), r0
    if path == "dense":
        return HydroEuler([m] * F, DT, anchors=anc, extra_force=st), r0
    if path == "dense_old":
        return OldDense([m] * F, DT, anchors=anc, extra_force=st), r0
    prod = "fmm" if path == "krylov_fmm" else "direct"
    return HydroKrylov([m] * F, DT, anchors=anc, extra_force=st, product=prod, eps=1e-6, rtol=1e-8, tol=1e-10), r0


PLAN = {  # lattice side k (F = k^2 filaments, n = 16 k^2 beads): repeats per path (0: not run)
    1: {"local": 30, "dense": 20, "dense_old": 20, "krylov_fmm": 0, "krylov_direct": 0},
    2: {"local": 30, "dense": 20, "dense_old": 20, "krylov_fmm": 2, "krylov_direct": 2},
    3: {"local": 30, "dense": 10, "dense_old": 10, "krylov_fmm": 0, "krylov_direct": 0},
    4: {"local": 30, "dense": 6, "dense_old": 6, "krylov_fmm": 1, "krylov_direct": 1},
    6: {"local": 20, "dense": 3, "dense_old": 3, "krylov_fmm": 0, "krylov_direct": 0},
    8: {"local": 20, "dense": 1, "krylov_fmm": 1, "krylov_direct": 1},   # 64 filaments: one hydro step each
    16: {"local": 10, "dense": 1, "krylov_fmm": 1},                      # 256: dense n d = 12288 (4.9 GB peak resident)
    32: {"local": 6},
    64: {"local": 4},
}
paths = ["local", "dense", "dense_old", "krylov_fmm", "krylov_direct"]
if not fmm.available():
    print("fmm3dpy not installed: the krylov_fmm column is skipped")
#: sizes whose hydro paths take one step each with no warm-up step (a step there costs a minute or more: the
#: imports and first factorisations a warm-up absorbs are negligible beside it), each path its own memo (a kill
#: loses the path in progress)
ONE_STEP = (8, 16)
rows = []


def measure_paths(k, reps, run):
    # one warm-up step each (not at ONE_STEP sizes' hydro paths), then the paths' steps alternated one by one
    # (A B C A B C ...), so that every path sees the same load; the median of each path's steps
    integ, state, ts, cs, n0 = {}, {}, {p: [] for p in run}, {p: [] for p in run}, {}
    for p in run:
        integ[p], r0 = make(p, k)
        state[p] = integ[p].start(r0)
        if not (k in ONE_STEP and p != "local"):
            state[p] = integ[p].step(state[p])  # warm-up step (imports, first factorisations)
        n0[p] = getattr(integ[p], "n_products", 0)
    for i in range(max(reps[p] for p in run)):
        for p in run:
            if i < reps[p]:
                t, c = time.perf_counter(), time.process_time()
                state[p] = integ[p].step(state[p])
                ts[p].append(time.perf_counter() - t)
                cs[p].append(time.process_time() - c)
    out = {p: {"seconds": float(np.median(ts[p])), "cpu_seconds": float(np.median(cs[p])), "reps": reps[p],
               "products_per_step": (integ[p].n_products - n0[p]) / reps[p] if p.startswith("krylov") else None,
               "warm_up": not (k in ONE_STEP and p != "local"), "load": os.getloadavg()[0]}
           for p in run}
    return {"n": LINKS * k * k, "F": k * k, "paths": out, "load": os.getloadavg()[0]}


for k, reps in PLAN.items():
    run = [p for p in paths if reps.get(p, 0) > 0 and not (p == "krylov_fmm" and not fmm.available())]
    if k in ONE_STEP:
        run = [p for p in run if ONLY is None or p in ONLY]
        v = {"n": LINKS * k * k, "F": k * k, "paths": {}, "load": 0.0}
        for p in run:
            w = memo({"k": k, "path": p, "reps": reps[p], "links": LINKS, "spacing": SPACING, "warm_up": p == "local"},
                     lambda p=p: measure_paths(k, reps, [p]))
            v["paths"].update(w["paths"])
            v["load"] = max(v["load"], w["load"])
            print(f"# k = {k}: {p} {w['paths'][p]['seconds']:.4g} s/step", file=sys.stderr, flush=True)
    else:
        v = memo({"k": k, "reps": reps, "links": LINKS, "spacing": SPACING}, lambda: measure_paths(k, reps, run))
    rows.append(v)
    print(json.dumps(v), flush=True)


#: the timings fitted and tabulated: CPU seconds per step (time.process_time, one BLAS thread), which the other
#: engineers' load inflates far less than wall seconds ("seconds", kept in the memos)
KEY = "cpu_seconds"


def fit(path, n_min):
    pts = [(r["n"], r["paths"][path][KEY]) for r in rows if path in r["paths"] and r["n"] >= n_min]
    if len(pts) < 2:
        return None
    n, s = np.array(pts, dtype=float).T
    p, c = np.polyfit(np.log(n), np.log(s), 1)
    return {"exponent": float(p), "coef": float(math.exp(c)), "over": [int(n.min()), int(n.max())],
            "n_max_10min": float((BUDGET / math.exp(c)) ** (1.0 / p))}


fits = {"local": fit("local", 1024), "dense": fit("dense", 144), "dense_old": fit("dense_old", 144),
        "krylov_fmm": fit("krylov_fmm", 64), "krylov_direct": fit("krylov_direct", 64)}
print("\nCPU seconds per step (time.process_time, median over the repeats):")
print("\n| n | F | local + steric (s) | dense RPY, HydroEuler (s) | dense, before (s) | before / now | "
      "Krylov FMM (s) | Krylov direct (s) | products / step (FMM) | load |")
print("|---|---|---|---|---|---|---|---|---|---|")
for r in rows:
    P = r["paths"]

    def g(p):
        return f"{P[p][KEY]:.4g}" if p in P else "-"

    ratio = f"{P['dense_old'][KEY] / P['dense'][KEY]:.2f}" if "dense" in P and "dense_old" in P else "-"
    pps = f"{P['krylov_fmm']['products_per_step']:.0f}" if "krylov_fmm" in P else "-"
    print(f"| {r['n']} | {r['F']} | {g('local')} | {g('dense')} | {g('dense_old')} | {ratio} | {g('krylov_fmm')} | "
          f"{g('krylov_direct')} | {pps} | {r['load']:.1f} |")
print()
for p, f in fits.items():
    smallest = min(((r["paths"][p][KEY], r["n"]) for r in rows if p in r["paths"]), default=None, key=lambda x: x[1])
    if f and smallest[0] > BUDGET and f["n_max_10min"] < smallest[1]:
        print(f"fit {p}: seconds/step = {f['coef']:.3g} n^{f['exponent']:.2f} over n = {f['over'][0]}..{f['over'][1]}; "
              f"5000 steps in 10 min: no forest -- the smallest measured (n = {smallest[1]}) already costs "
              f"{smallest[0]:.3g} s per step, {smallest[0] / BUDGET:.0f}x the 0.12 s budget", flush=True)
    elif f:
        print(f"fit {p}: seconds/step = {f['coef']:.3g} n^{f['exponent']:.2f} over n = {f['over'][0]}..{f['over'][1]}; "
              f"5000 steps in 10 min (0.12 s/step) up to n ~ {f['n_max_10min']:.0f} beads "
              f"(~{f['n_max_10min'] / LINKS:.0f} filaments of {LINKS} links), extrapolated", flush=True)

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

fig, ax = plt.subplots(figsize=(6.0, 4.2))
labels = {"local": "local drag + steric (stacked)", "dense": "dense RPY (HydroEuler, now)",
          "dense_old": "dense RPY (before: dense products)", "krylov_fmm": "HydroKrylov, FMM products",
          "krylov_direct": "HydroKrylov, direct products"}
for i, p in enumerate(paths):
    pts = [(r["n"], r["paths"][p][KEY]) for r in rows if p in r["paths"]]
    if not pts:
        continue
    n, s = np.array(pts).T
    ax.loglog(n, s, "o-" if p != "dense_old" else "o--", color=f"C{i}", label=labels[p], ms=4)
    f = fits.get(p)
    if f:
        nn = np.geomspace(f["over"][0], max(f["over"][1], f["n_max_10min"]), 30)
        ax.loglog(nn, f["coef"] * nn ** f["exponent"], ":", color=f"C{i}", lw=0.8)
ax.axhline(BUDGET, color="k", lw=0.6)
ax.text(20, BUDGET * 1.15, "5000 steps in 10 min", fontsize=7)
ax.set_xlabel("beads n")
ax.set_ylabel("CPU seconds per step")
ax.set_title("forest step cost (3-D, 16-link filaments, lattice 3 b)", fontsize=9)
ax.legend(fontsize=7)
fig.tight_layout()
png = os.path.join(os.path.dirname(os.path.abspath(__file__)), "forest_cost_paths.png")
fig.savefig(png, dpi=110)
print("wrote", png)

if CHECK:
    for p in ("local", "dense"):
        f = fits[p]
        if not f:
            continue
        k = max(1, int(round(math.sqrt(f["n_max_10min"] / LINKS))))

        def check():
            F, anc, st, r0 = setup(k)
            t0, c0 = time.perf_counter(), time.process_time()
            res = simulate_forest([m] * F, anc, np.tile([0.0, 0.0, 1.0], (F, 1)), drag="local" if p == "local" else "rpy",
                                  steric=st, dt=DT, t_max=CHECK_STEPS * DT, sample_dt=0.5, initial=r0,
                                  snapshot_every=10 ** 9, raise_on_failure=False, max_seconds=1800.0)
            return {"status": res.status, "steps": res.steps, "seconds": time.perf_counter() - t0,
                    "cpu_seconds": time.process_time() - c0, "load": os.getloadavg()[0]}

        v = memo({"check": p, "k": k, "steps": CHECK_STEPS}, check)
        n = LINKS * k * k
        pred = f["coef"] * n ** f["exponent"]
        got = v[KEY] / max(v["steps"], 1)
        print(f"check {p}: n = {n} ({k * k} filaments), simulate_forest {v['steps']} steps ({v['status']}) in "
              f"{v[KEY]:.1f} CPU s = {got:.4f} s/step against the law's {pred:.4f} (ratio {got / pred:.2f}); "
              f"5000 steps would take {5000 * got / 60:.1f} min; load {v['load']:.1f}", flush=True)
