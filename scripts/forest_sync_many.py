"""Synchronisation of 3 and 4 filaments through the fluid (a row, a square, a triangle): pairwise phase
differences and the Kuramoto order parameter R(t) = |<exp(i phi_j)>_j| against time, the locked
pattern (wavefamily.chain.collective.phase_sync: in phase, antiphase, splay, locked, drifting, jammed)
and its locking time; RPY hydrodynamics (HydroEuler, dense, order 1) against the local-drag control.

Paper filaments (C = 20, f_k = 2, nu = 1, b = 1).  Layouts:

* rows: planar (x, z) filaments of N = 32 links tethered D apart along x (the two-filament study of
  scripts/forest_sync.py extended), h = 0;
* square / triangle: 3-D filaments of N = 16 links, flow h = 0.3 along z (the forests of
  docs/forest.md), tethers on the plane z = 0 at the corners of a square / an equilateral triangle of
  side D, free space.

Start: one filament is run alone (same drag) for T_warm from the straight start; filament f starts from
that state rotated about its tether by a seeded random angle psi_f in the plane of its rotation ((x, z)
in 2-D, (x, y) about the flow axis z in 3-D: a symmetry of the single filament, so each starts on the
free limit cycle with the phase offset psi_f exactly).  Steric repulsion sigma = b, k = 50; dt = 0.02.
Each run is a wavefamily.store memo (a kill loses the run in progress only), with a budget.

    OMP_NUM_THREADS=1 PYTHONPATH=$PWD nice -n 10 python3 scripts/forest_sync_many.py [OUT] [--only NAME,..]
        [--quick] [--plot]
"""
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import json
import math
import sys
import time

import numpy as np

import wavefamily as wf
from wavefamily import store
from wavefamily.chain.collective import phase_sync
from wavefamily.chain.forest import simulate_forest
from wavefamily.chain.simulate import model_of
from wavefamily.chain.steric import Steric

argv = list(sys.argv[1:])
only = None
if "--only" in argv:
    i = argv.index("--only")
    only = argv[i + 1].split(",")
    del argv[i:i + 2]
quick = "--quick" in argv
plot = "--plot" in argv
args = [a for a in argv if not a.startswith("--")]
OUT = args[0] if args else "forest_out/sync_many"
memo = store.Memo(OUT, store.fingerprint("wavefamily.chain.forest", "wavefamily.hydro.filament",
                                         "wavefamily.hydro.rpy", "wavefamily.chain.steric"))
DT = 0.02
SEED = 1


def _tri(D):
    return np.array([[0.0, 0.0, 0.0], [D, 0.0, 0.0], [D / 2, D * math.sqrt(3) / 2, 0.0]])


CONFIGS = {
    # name: (dimension, links, h, anchors, t_max, t_warm)
    "row3_D32": (2, 32, 0.0, np.array([[0.0, 0.0], [32.0, 0.0], [64.0, 0.0]]), 200.0, 100.0),
    "row4_D32": (2, 32, 0.0, np.array([[32.0 * k, 0.0] for k in range(4)]), 200.0, 100.0),
    "row3_D24": (2, 32, 0.0, np.array([[0.0, 0.0], [24.0, 0.0], [48.0, 0.0]]), 200.0, 100.0),
    "square_D8": (3, 16, 0.3, np.array([[0.0, 0, 0], [8.0, 0, 0], [0.0, 8.0, 0], [8.0, 8.0, 0]]), 200.0, 60.0),
    "square_D16": (3, 16, 0.3, np.array([[0.0, 0, 0], [16.0, 0, 0], [0.0, 16.0, 0], [16.0, 16.0, 0]]), 200.0, 60.0),
    "triangle_D8": (3, 16, 0.3, _tri(8.0), 200.0, 60.0),
}
if quick:
    CONFIGS = {"quick_row3": (2, 12, 0.0, np.array([[0.0, 0.0], [12.0, 0.0], [24.0, 0.0]]), 20.0, 10.0)}
DRAGS = ["rpy", "local"]


def rotate(r, psi):
    """Rotate relative bead positions (N, d) by psi in the plane of the first two coordinates."""
    c, s = math.cos(psi), math.sin(psi)
    out = r.copy()
    out[:, 0] = c * r[:, 0] - s * r[:, 1]
    out[:, 1] = s * r[:, 0] + c * r[:, 1]
    return out


def run_config(name, drag):
    dim, N, h, anc, T, T_warm = CONFIGS[name]
    F = len(anc)
    key = dict(name=name, dim=dim, N=N, h=h, anchors=anc.tolist(), T=T, T_warm=T_warm, drag=drag, dt=DT,
               seed=SEED, steric=[1.0, 50.0], start="rotated_warm")

    def run():
        m = model_of(wf.paper_scene(links=N, dimension=dim, h=h))
        z = [0.0] * (dim - 1) + [1.0]
        t0 = time.perf_counter()
        warm = simulate_forest([m], np.zeros((1, dim)), [z], drag=drag, dt=DT, t_max=T_warm, sample_dt=0.5,
                               seed=SEED, snapshot_every=10 ** 9, raise_on_failure=True, max_seconds=3000.0)
        half = warm.times >= warm.times[-1] / 2
        omega_free = float(np.polyfit(warm.times[half], warm.phases[half, 0], 1)[0])
        psi = np.random.default_rng(SEED).uniform(0.0, 2 * np.pi, F)
        init = np.concatenate([rotate(warm.final["r"], p) for p in psi])
        st = Steric(np.repeat(np.arange(F), N), np.tile(np.arange(N), F), 1.0, 50.0)
        res = simulate_forest([m] * F, anc, [z] * F, drag=drag, steric=st, dt=DT, t_max=T, sample_dt=0.5,
                              initial=init, snapshot_every=10 ** 9, raise_on_failure=False, progress=None,
                              max_seconds=4000.0)
        return dict(status=res.status, omega_free=omega_free, psi=psi.tolist(), times=res.times.tolist(),
                    phases=res.phases.tolist(), contacts=res.contacts.tolist(), steps=res.steps,
                    seconds=time.perf_counter() - t0)

    return memo(key, run)


rows = []
for name in CONFIGS:
    if only and name not in only:
        continue
    for drag in DRAGS:
        v = run_config(name, drag)
        t, ph = np.array(v["times"]), np.array(v["phases"])
        s = phase_sync(t, ph, omega_free=v["omega_free"])
        row = dict(name=name, drag=drag, status=v["status"], F=s["F"], pattern=s["pattern"], locked=s["locked"],
                   lock_min=float(s["lock"].min()), R0=float(s["kuramoto"][0]), R_late=s["R_late"],
                   locking_time=s["locking_time"], dphi_late=[round(float(x), 3) for x in s["dphi_late"]],
                   pairs=s["pairs"], omega=[round(float(x), 4) for x in s["omega"]], omega_free=v["omega_free"],
                   rate_ratio=s["rate_ratio"], contacts=float(np.mean(v["contacts"])), seconds=v["seconds"])
        rows.append(row)
        print(json.dumps(row), flush=True)

print("\n| layout | drag | pattern | min pair lock | R(0) | R late | locking time | late dphi (pairs) | rates (rad/t) "
      "| free rate | contacts | s |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|")
for r in rows:
    lt = "-" if r["locking_time"] is None else f"{r['locking_time']:.1f}"
    print(f"| {r['name']} | {r['drag']} | {r['pattern']} | {r['lock_min']:.3f} | {r['R0']:.3f} | {r['R_late']:.3f} | {lt} | "
          f"{', '.join(f'{p[0]}{p[1]}: {d:+.2f}' for p, d in zip(r['pairs'], r['dphi_late']))} | "
          f"{', '.join(f'{w:.3f}' for w in r['omega'])} | {r['omega_free']:.4f} | {r['contacts']:.3f} | {r['seconds']:.0f} |")

if plot and rows:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = [n for n in CONFIGS if not only or n in only]
    fig, axes = plt.subplots(2, len(names), figsize=(3.2 * len(names), 5.2), squeeze=False, sharex="col")
    for c, name in enumerate(names):
        for drag, ls in (("rpy", "-"), ("local", ":")):
            v = run_config(name, drag)  # served from the memo
            t, ph = np.array(v["times"]), np.array(v["phases"])
            s = phase_sync(t, ph, omega_free=v["omega_free"])
            for k, (i, j) in enumerate(s["pairs"]):
                if j == i + 1 or (i == 0 and j == s["F"] - 1):
                    axes[0, c].plot(t, s["dphi"][:, k], ls, lw=0.8, color=f"C{k}", label=f"{i}-{j}" if drag == "rpy" else None)
            axes[1, c].plot(t, s["kuramoto"], ls, color="k" if drag == "rpy" else "0.5", lw=1.0, label=drag)
        axes[0, c].set_title(name, fontsize=9)
        axes[0, c].set_ylim(-math.pi, math.pi)
        axes[1, c].set_ylim(0, 1.02)
        axes[1, c].set_xlabel("t")
        axes[0, c].legend(fontsize=6, loc="lower right")
        axes[1, c].legend(fontsize=6, loc="lower right")
    axes[0, 0].set_ylabel("dphi (RPY solid, local dotted)")
    axes[1, 0].set_ylabel("Kuramoto R(t)")
    fig.tight_layout()
    out = os.path.join(os.path.dirname(os.path.abspath(__file__)), "forest_sync_many.png")
    fig.savefig(out, dpi=110)
    print("wrote", out)
