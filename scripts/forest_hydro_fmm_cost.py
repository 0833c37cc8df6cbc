"""Cost of one RPY mobility product U = M F against the number of beads n: the dense matrix (build +
product), the dense matrix-free sum (wavefamily.hydro.mobility_times) and the multipole path
(wavefamily.hydro.fmm.mobility_times_fmm, eps 1e-6), measured side by side for each n (one
configuration, the methods interleaved, best of `reps`); then the cost of one implicit step of a
free-space 3-D forest of 16-link filaments: the dense-LU HydroEuler against the matrix-free HydroKrylov
(direct and FMM products).  Each point is a store memo (a kill loses the point in progress).

    OMP_NUM_THREADS=1 PYTHONPATH=$PWD nice -n 10 python3 scripts/forest_hydro_fmm_cost.py [OUT] [--quick]

Times are wall seconds on the machine as loaded at the time: compare them only within one n.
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
from wavefamily.chain.forest import lattice_anchors, straight_state
from wavefamily.chain.simulate import model_of
from wavefamily.hydro import mobility, mobility_times
from wavefamily.hydro.filament import HydroEuler
from wavefamily.hydro.fmm import mobility_times_fmm
from wavefamily.hydro.implicit import HydroKrylov

args = [a for a in sys.argv[1:] if not a.startswith("--")]
OUT = args[0] if args else "forest_out/hydro_fmm_cost"
quick = "--quick" in sys.argv
memo = store.Memo(OUT, store.fingerprint("wavefamily.hydro.fmm", "wavefamily.hydro.rpy", "wavefamily.hydro.implicit"))
A, ETA = 0.5, 1.0 / (3 * np.pi)


def forest_beads(n, links=32, spacing=8.0, seed=0):
    """n beads as ceil(n / links) tethered chains of touching beads (b = 2a = 1) on a square lattice,
    random directions in the upper half space: the configurations the step meets."""
    F = -(-n // links)
    side = int(np.ceil(np.sqrt(F)))
    rng = np.random.default_rng(seed)
    out = []
    for f in range(F):
        u = rng.standard_normal(3)
        u[2] = abs(u[2]) + 0.5
        t = u / np.linalg.norm(u) + 0.3 * rng.standard_normal((links, 3))
        t /= np.linalg.norm(t, axis=1, keepdims=True)
        out.append(np.array([spacing * (f % side), spacing * (f // side), 0.0]) + np.cumsum(t, axis=0))
    return np.concatenate(out)[:n]


def best(fn, reps):
    ts = []
    for _ in range(reps):
        t0 = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t0)
    return min(ts), out


NS = [128, 512, 2048] if quick else [128, 256, 512, 1024, 2048, 4096, 8192, 16384, 32768]
rows = []
for n in NS:
    def point():
        x = forest_beads(n)
        F = np.random.default_rng(1).standard_normal((n, 3))
        reps = 3 if n <= 2048 else 1
        row = {"n": n}
        tf, Uf = best(lambda: mobility_times_fmm(x, F, A, ETA, eps=1e-6), reps)
        row["fmm_s"] = tf
        if n <= 8192:
            td, Ud = best(lambda: mobility_times(x, F, A, ETA), reps)
            row["direct_s"] = td
            row["fmm_rel_l2_err"] = float(np.linalg.norm(Uf - Ud) / np.linalg.norm(Ud))
        if n <= 1024:
            row["dense_matrix_s"], _ = best(lambda: mobility(x, A, ETA) @ F.ravel(), reps)
        return row
    v = memo({"what": "product", "n": n, "eps": 1e-6}, point)
    rows.append(v)
    print(json.dumps(v), flush=True)

for F in ([4, 16] if quick else [4, 16, 64, 256]):
    def step_point():
        m = model_of(wf.paper_scene(links=16, dimension=3))
        side = int(np.sqrt(F))
        anchors = lattice_anchors(side, F // side, 8.0)
        R0 = straight_state([m] * F, np.tile([0.0, 0.0, 1.0], (F, 1)), amplitude=0.3)
        row = {"filaments": F, "n": 16 * F}
        integs = {"krylov_direct": lambda: HydroKrylov([m] * F, 0.02, anchors=anchors, product="direct", rtol=1e-8, tol=1e-10),
                  "krylov_fmm": lambda: HydroKrylov([m] * F, 0.02, anchors=anchors, product="fmm", eps=1e-8, rtol=1e-8, tol=1e-10)}
        if 16 * F * 3 <= 3072:
            integs["dense_euler"] = lambda: HydroEuler([m] * F, 0.02, anchors=anchors)
        for name, make in integs.items():
            if name == "krylov_direct" and F > 64:
                continue
            I = make()
            s = I.start(R0)
            s = I.step(s)  # warm-up (startup multipliers, first factorisations)
            t0 = time.perf_counter()
            for _ in range(3):
                s = I.step(s)
            row[name + "_s_per_step"] = (time.perf_counter() - t0) / 3
            if hasattr(I, "n_gmres"):
                row[name + "_gmres_per_step"] = I.n_gmres / 4
                row[name + "_products_per_step"] = I.n_products / 4
        return row
    v = memo({"what": "step", "filaments": F}, step_point)
    rows.append(v)
    print(json.dumps(v), flush=True)

pr = [r for r in rows if "fmm_s" in r]
for key in ("fmm_s", "direct_s", "dense_matrix_s"):
    pts = [(r["n"], r[key]) for r in pr if key in r and r["n"] >= 512]
    if len(pts) >= 2:
        ln = np.log([p[0] for p in pts])
        lt = np.log([p[1] for p in pts])
        print(f"{key}: cost ~ n^{np.polyfit(ln, lt, 1)[0]:.2f} over n = {pts[0][0]}..{pts[-1][0]}")
cross = [r["n"] for r in pr if "direct_s" in r and r["fmm_s"] < r["direct_s"]]
print("FMM faster than the direct sum from n =", min(cross) if cross else "none measured")
