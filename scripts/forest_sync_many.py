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

``--set close``: rows of 3 and 4 planar N = 32 filaments (h = 0, free space) at D = 16, 8, 12 b, each with
its rotation planes in the plane of the row ("in": 2-D (x, z) filaments tethered along x) and out of it ("out":
3-D filaments, each rotating in its own plane z = z_f, tethered D apart along z, i.e. the row normal to the
planes); every filament starts from one planar warm state (a 2-D run of T_warm = 100, its own memo, embedded as
(x, z) -> (x, y, 0) for "out") rotated by psi_f in its plane.  The table adds the locking verdict ("in phase" /
"antiphase" when phase_sync finds the run phase-locked, else "none"), the drift, and for "out" the beads' largest
distance from their plane over the window; --plot writes scripts/forest_sync_rows.png.

    OMP_NUM_THREADS=1 PYTHONPATH=$PWD nice -n 10 python3 scripts/forest_sync_many.py [OUT] [--only NAME,..]
        [--set far|close] [--quick] [--plot]
"""
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import json
import math
import time

import numpy as np

import wavefamily as wf
from wavefamily.chain.collective import SYNC_TOLERANCES, phase_sync
from wavefamily.chain.forest import simulate_forest
from wavefamily.chain.simulate import model_of
from wavefamily.chain.steric import Steric

import _args

A = _args.parse(__doc__, "forest_out/sync_many",
                subsets={"--only": (str, "run only these layouts (names from the table)"),
                         "--drags": (str, "run only these drags (default rpy,local)")},
                options={"--set": (str, "far", "the layouts: 'far' (the rows at 24-32 b, square, triangle) or 'close' "
                                               "(rows of 3 and 4 at D <= 16 b, rotation planes in and out of the row)"),
                         "--dt": (float, 0.02, "the time step (part of every run's key)")},
                flags={"--quick": "one small row (a smoke run)", "--plot": "write the png from the memos"})
only = A.only
quick = A.quick
plot = A.plot
OUT = A.out
memo = _args.memo(OUT, "wavefamily.chain.forest", "wavefamily.hydro.filament", "wavefamily.hydro.rpy",
                  "wavefamily.chain.steric")
DT = A.dt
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
def _row(D, F, along):
    """F tethers D apart along coordinate ``along`` (2-D: x; 3-D: z, normal to the rotation plane (x, y))."""
    if along == "x2":
        return np.array([[D * k, 0.0] for k in range(F)])
    return np.array([[0.0, 0.0, D * k] for k in range(F)])


# The close rows (--set close): planar N = 32 paper filaments at h = 0, no wall, D <= 16 b.
#   in:  rotation planes = the plane of the row: 2-D (x, z) filaments tethered along x (the rows above);
#   out: 3-D filaments rotating in the planes z = z_f, tethered along z: the row is normal to the planes.
# Each filament starts from the same planar warm state (a 2-D run; for "out" embedded as (x, z) -> (x, y, 0)),
# rotated by psi_f in its plane.  name: (dimension, links, h, anchors, t_max, t_warm, warm dimension)
CLOSE = {}
for _D in (16.0, 8.0, 12.0):
    for _F in (3, 4):
        CLOSE[f"row{_F}_in_D{_D:g}"] = (2, 32, 0.0, _row(_D, _F, "x2"), 200.0, 100.0, 2)
        CLOSE[f"row{_F}_out_D{_D:g}"] = (3, 32, 0.0, _row(_D, _F, "z3"), 200.0, 100.0, 2)
CLOSE_SET = A.set == "close"
if A.set not in ("far", "close"):
    raise SystemExit(f"forest_sync_many.py: --set must be 'far' or 'close', not {A.set!r}")
if CLOSE_SET:
    CONFIGS = CLOSE
if quick and CLOSE_SET:  # a smoke run of the close set's code path: two short rows of 12-link filaments
    CONFIGS = {"quick_row3_in_D8": (2, 12, 0.0, _row(8.0, 3, "x2"), 10.0, 10.0, 2),
               "quick_row3_out_D8": (3, 12, 0.0, _row(8.0, 3, "z3"), 10.0, 10.0, 2)}
elif quick:
    CONFIGS = {"quick_row3": (2, 12, 0.0, np.array([[0.0, 0.0], [12.0, 0.0], [24.0, 0.0]]), 20.0, 10.0)}
DRAGS = A.drags if A.drags is not None else ["rpy", "local"]


def rotate(r, psi):
    """Rotate relative bead positions (N, d) by psi in the plane of the first two coordinates."""
    c, s = math.cos(psi), math.sin(psi)
    out = r.copy()
    out[:, 0] = c * r[:, 0] - s * r[:, 1]
    out[:, 1] = s * r[:, 0] + c * r[:, 1]
    return out


def warm_state(dim, N, h, T_warm, drag):
    """One filament alone from the straight start (seeded), run for T_warm: its last beads (N, dim) and its
    rotation rate over the second half (a store memo of its own: shared by the close rows)."""
    z = [0.0] * (dim - 1) + [1.0]

    def run():
        m = model_of(wf.paper_scene(links=N, dimension=dim, h=h))
        warm = simulate_forest([m], np.zeros((1, dim)), [z], drag=drag, dt=DT, t_max=T_warm, sample_dt=0.5,
                               seed=SEED, snapshot_every=10 ** 9, raise_on_failure=True, max_seconds=3000.0)
        half = warm.times >= warm.times[-1] / 2
        return {"r": warm.final["r"].tolist(), "omega_free": float(np.polyfit(warm.times[half], warm.phases[half, 0], 1)[0])}

    v = memo(dict(warm=drag, dim=dim, N=N, h=h, T_warm=T_warm, dt=DT, seed=SEED), run)
    return np.array(v["r"]), v["omega_free"]


def run_close(name, drag):
    """A close row: filaments from the shared planar warm state, embedded in 3-D for the 'out' rows."""
    dim, N, h, anc, T, T_warm, wdim = CONFIGS[name]
    F = len(anc)
    key = dict(name=name, dim=dim, N=N, h=h, anchors=anc.tolist(), T=T, T_warm=T_warm, drag=drag, dt=DT,
               seed=SEED, steric=[1.0, 50.0], start="rotated_planar_warm")

    def run():
        t0 = time.perf_counter()
        r_w, omega_free = warm_state(wdim, N, h, T_warm, drag)
        if dim == 3:  # the planar (x, z) state in the plane (x, y) of a 3-D filament
            r_w = np.column_stack([r_w[:, 0], r_w[:, 1], np.zeros(len(r_w))])
        m = model_of(wf.paper_scene(links=N, dimension=dim, h=h))
        psi = np.random.default_rng(SEED).uniform(0.0, 2 * np.pi, F)
        init = np.concatenate([rotate(r_w, p) for p in psi])
        st = Steric(np.repeat(np.arange(F), N), np.tile(np.arange(N), F), 1.0, 50.0)
        res = simulate_forest([m] * F, anc, [[0.0] * (dim - 1) + [1.0]] * F, drag=drag, steric=st, dt=DT, t_max=T,
                              sample_dt=0.5, initial=init, snapshot_every=20, raise_on_failure=False, progress=None,
                              max_seconds=4000.0)
        out = dict(status=res.status, omega_free=omega_free, psi=psi.tolist(), times=res.times.tolist(),
                   phases=res.phases.tolist(), contacts=res.contacts.tolist(), steps=res.steps,
                   seconds=time.perf_counter() - t0)
        if dim == 3:  # how far the beads leave their filament's plane z = z_f (every 10 time units)
            dz = res.snapshots[:, :, 2] - np.repeat(anc[:, 2], N)[None, :]
            out["out_of_plane"] = {"t": res.snapshot_times.tolist(), "max_dz": np.abs(dz).max(axis=1).tolist()}
        return out

    return memo(key, run)


def run_config(name, drag):
    if CLOSE_SET:
        return run_close(name, drag)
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


def verdict(s):
    """The locking verdict: 'in phase' / 'antiphase' (phase-locked, SYNC_TOLERANCES) or 'none'."""
    if s["locked"] and s["pattern"] in ("in phase", "antiphase"):
        return s["pattern"]
    return "none"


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
        if CLOSE_SET:
            late = t >= s["t_from"]
            row.update(verdict=verdict(s) if v["status"] == "done" else f"n/a ({v['status']} at t = {t[-1]:g})",
                       drift=s["drift"], t_end=float(t[-1]),
                       contacts_late=float(np.mean(np.array(v["contacts"])[late])))
            if "out_of_plane" in v:
                oo = v["out_of_plane"]
                row["max_dz_late"] = float(max(d for tt, d in zip(oo["t"], oo["max_dz"]) if tt >= s["t_from"]))
        rows.append(row)
        print(json.dumps(row), flush=True)

if CLOSE_SET:
    print(f"\n# verdict: 'in phase' / 'antiphase' when phase-locked (chain.collective.phase_sync, SYNC_TOLERANCES = "
          f"{SYNC_TOLERANCES}: over the last 20 % every pair's |<exp(i dphi)>| > lock and the rates' spread x window "
          "<= settle), else 'none' (pattern says why); locking time: the last exit of any pair from +-settle of its late "
          "difference; max |dz|: the beads' largest distance from their filament's plane over the window ('out' rows)")
    print("\n| layout | drag | verdict | pattern | locking time | min pair lock | drift (rad) | R(0) | R late | late dphi (pairs) "
          "| rates (rad/t) | free rate | contacts late | max abs dz late | status, t | s |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        lt = "-" if r["locking_time"] is None else f"{r['locking_time']:.1f}"
        dz = f"{r['max_dz_late']:.3f}" if "max_dz_late" in r else "-"
        print(f"| {r['name']} | {r['drag']} | {r['verdict']} | {r['pattern']} | {lt} | {r['lock_min']:.3f} | {r['drift']:.3g} | "
              f"{r['R0']:.3f} | {r['R_late']:.3f} | "
              f"{', '.join(f'{p[0]}{p[1]}: {d:+.2f}' for p, d in zip(r['pairs'], r['dphi_late']))} | "
              f"{', '.join(f'{w:.3f}' for w in r['omega'])} | {r['omega_free']:.4f} | {r['contacts_late']:.3f} | {dz} | "
              f"{r['status']}, {r['t_end']:g} | {r['seconds']:.0f} |")
else:
    print("\n| layout | drag | pattern | min pair lock | R(0) | R late | locking time | late dphi (pairs) | rates (rad/t) "
          "| free rate | contacts | s |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        lt = "-" if r["locking_time"] is None else f"{r['locking_time']:.1f}"
        print(f"| {r['name']} | {r['drag']} | {r['pattern']} | {r['lock_min']:.3f} | {r['R0']:.3f} | {r['R_late']:.3f} | {lt} | "
              f"{', '.join(f'{p[0]}{p[1]}: {d:+.2f}' for p, d in zip(r['pairs'], r['dphi_late']))} | "
              f"{', '.join(f'{w:.3f}' for w in r['omega'])} | {r['omega_free']:.4f} | {r['contacts']:.3f} | {r['seconds']:.0f} |")

if plot and rows and CLOSE_SET:  # the close rows: one panel per layout, D down, (F, plane) across
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = [n for n in CONFIGS if not only or n in only]
    Ds = sorted({float(n.rsplit("_D", 1)[1]) for n in names}, reverse=True)
    kinds = [k for k in ("row3_in", "row3_out", "row4_in", "row4_out", "quick_row3_in", "quick_row3_out")
             if any(n.startswith(k + "_D") for n in names)]
    fig, axes = plt.subplots(len(Ds), len(kinds), figsize=(3.3 * len(kinds), 2.5 * len(Ds)), squeeze=False, sharex=True)
    for name in names:
        ax = axes[Ds.index(float(name.rsplit("_D", 1)[1])), kinds.index(name.rsplit("_D", 1)[0])]
        axr = ax.twinx()
        for drag, ls in (("rpy", "-"), ("local", ":")):
            v = run_config(name, drag)  # served from the memo
            t, ph = np.array(v["times"]), np.array(v["phases"])
            s = phase_sync(t, ph, omega_free=v["omega_free"])
            for k, (i, j) in enumerate(s["pairs"]):
                if j == i + 1:
                    ax.plot(t, s["dphi"][:, k], ls, lw=0.7, color=f"C{k}", label=f"{i}-{j}" if drag == "rpy" else None)
            axr.plot(t, s["kuramoto"], ls, color="k", lw=1.1 if drag == "rpy" else 0.8,
                     label=f"R, {drag}: {verdict(s)}")
        ax.set_ylim(-math.pi, math.pi)
        axr.set_ylim(0, 1.05)
        ax.set_title(name, fontsize=8)
        ax.legend(fontsize=5, loc="lower left")
        axr.legend(fontsize=5, loc="lower right")
    for ax in axes[-1]:
        ax.set_xlabel("t")
    for ax in axes[:, 0]:
        ax.set_ylabel("dphi of neighbours")
    fig.suptitle("rows at D <= 16 b: neighbour phase differences (colours) and R(t) (black, right axis); "
                 "RPY solid, local drag dotted", fontsize=8)
    fig.tight_layout()
    out = os.path.join(os.path.dirname(os.path.abspath(__file__)), "forest_sync_rows.png")
    fig.savefig(out, dpi=110)
    print("wrote", out)
elif plot and rows:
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
