"""The flow a tethered filament (and a small planar forest) drives: the time-averaged fluid velocity
in the filaments' plane as streamlines, and the mean-square displacement of passive tracers.

The motion is simulated with the drag the level names (quick: local drag, whose bead forces
then drive the flow one way; full: RPY hydrodynamics, consistent two-way; about two periods),
steric repulsion between the forest's filaments, and the fluid velocity
is the regularised-Stokeslet sum of the bead forces (:func:`wavefamily.hydro.fluid_velocity`,
free space), averaged over the recorded snapshots.  Tracers start on a ring around the tether
and are advected through the recorded (time-dependent) flow (:func:`wavefamily.hydro.advect_tracers`).
"""

from __future__ import annotations

import time

import numpy as np

from wavefamily.figures._framework import FigureData

NAME = "forest_flow"
PAPER_LABEL = None
TITLE = "Flow driven by a tethered filament and a small forest: time-averaged streamlines, tracer MSD"


def params(level: str) -> dict:
    if level == "quick":
        return {"links": 16, "drag": "local", "forest": 3, "spacing": 10.0, "dt": 0.02, "t_warm": 40.0,
                "t_avg": 36.4, "snap_dt": 0.5, "grid": 21, "tracers": 24}
    return {"links": 32, "drag": "rpy", "forest": 4, "spacing": 12.0, "dt": 0.02, "t_warm": 100.0,
            "t_avg": 40.0, "snap_dt": 0.25, "grid": 41, "tracers": 64}


def _case(p, F, ctx):
    import wavefamily as wf
    from wavefamily.chain.forest import lattice_anchors, simulate_forest
    from wavefamily.chain.simulate import model_of
    from wavefamily.hydro import advect_tracers, fluid_velocity
    from wavefamily.hydro.filament import HydroEuler

    m = model_of(wf.paper_scene(links=p["links"], dimension=2))
    anchors = lattice_anchors(F, 1, p["spacing"], dimension=2)
    dirs = np.tile([0.0, 1.0], (F, 1))
    per = int(round(p["snap_dt"] / p["dt"]))
    from wavefamily.chain.steric import Steric

    st = Steric(np.repeat(np.arange(F), m.N), np.tile(np.arange(m.N), F), m.b, 50.0) if F > 1 else None
    warm = simulate_forest([m] * F, anchors, dirs, drag=p["drag"], steric=st, dt=p["dt"], t_max=p["t_warm"],
                           sample_dt=p["t_warm"], snapshot_every=1)
    res = simulate_forest([m] * F, anchors, dirs, drag=p["drag"], steric=st, dt=p["dt"], t_max=p["t_avg"],
                          sample_dt=p["snap_dt"], snapshot_every=1, initial=warm.final["r"])
    eta = m.nu * m.b / (6 * np.pi * 0.5 * m.b)  # the RPY calibration of wavefamily.hydro.filament (a = b/2)
    emb = lambda Y: np.column_stack([Y[..., 0], np.zeros(Y.shape[:-1]), Y[..., 1]]).reshape(Y.shape[:-1] + (3,))
    X = emb(res.snapshots)
    Fo = emb(res.forces)
    xs = np.linspace(-20.0, 20.0 + p["spacing"] * (F - 1), p["grid"])
    zs = np.linspace(-10.0, 30.0, p["grid"])
    gx, gz = np.meshgrid(xs, zs)
    pts = np.column_stack([gx.ravel(), np.zeros(gx.size), gz.ravel()])
    U = np.zeros_like(pts)
    for k in range(X.shape[0]):
        U += fluid_velocity(pts, X[k], Fo[k], 0.5 * m.b, eta)
    U /= X.shape[0]
    ctx.progress(f"{F} filament(s): {X.shape[0]} snapshots averaged on a {p['grid']}^2 grid")
    ang = np.linspace(0, 2 * np.pi, p["tracers"], endpoint=False)
    c = np.array([p["spacing"] * (F - 1) / 2, 0.0, 8.0])
    T0 = c + np.column_stack([12 * np.cos(ang), np.zeros_like(ang), 12 * np.sin(ang)])
    tr = advect_tracers(T0, res.snapshot_times, X, Fo, 0.5 * m.b, eta)
    return {"x": pts[:, 0], "z": pts[:, 2], "ux": U[:, 0], "uz": U[:, 2]}, \
           {"t": tr.times - tr.times[0], "msd": tr.msd()}, X[-1]


def compute(p: dict, ctx) -> FigureData:
    t0 = time.perf_counter()
    tables, meta = {}, {"level_note": "quick: local-drag motion drives the flow one way; full: RPY two-way"}
    for F, tag in ((1, "one"), (p["forest"], "forest")):
        grid, msd, last = _case(p, F, ctx)
        tables[f"flow_{tag}"] = grid
        tables[f"msd_{tag}"] = msd
        tables[f"shape_{tag}"] = {"x": last[:, 0], "z": last[:, 2]}
        speed = np.hypot(grid["ux"], grid["uz"])
        meta[f"max_mean_speed_{tag}"] = float(speed.max())
        meta[f"msd_end_{tag}"] = float(msd["msd"][-1])
    meta["seconds"] = time.perf_counter() - t0
    return FigureData(tables=tables, meta=meta)


def plot(data: FigureData, stem) -> None:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 3, figsize=(15, 4.6))
    for a, tag in zip(ax[:2], ("one", "forest")):
        g = data.tables[f"flow_{tag}"]
        n = int(round(np.sqrt(g["x"].size)))
        X, Z = g["x"].reshape(n, n), g["z"].reshape(n, n)
        UX, UZ = g["ux"].reshape(n, n), g["uz"].reshape(n, n)
        sp = np.hypot(UX, UZ)
        a.streamplot(X[0], Z[:, 0], UX, UZ, color=np.log10(sp + 1e-12), cmap="viridis", density=1.2, linewidth=0.8)
        s = data.tables[f"shape_{tag}"]
        a.plot(s["x"], s["z"], "r.", ms=3, label="beads (last snapshot)")
        a.set_aspect("equal")
        a.set_xlabel("x / b")
        a.set_ylabel("z / b")
        a.set_title(f"time-averaged flow, {'one filament' if tag == 'one' else 'small forest'}")
    for tag, lab in (("one", "one filament"), ("forest", "forest")):
        m = data.tables[f"msd_{tag}"]
        ax[2].loglog(m["t"][1:], m["msd"][1:], label=lab)
    ax[2].set_xlabel("t")
    ax[2].set_ylabel("tracer MSD / b^2")
    ax[2].legend()
    fig.tight_layout()
    fig.savefig(stem.with_suffix(".png"), dpi=110)
    fig.savefig(stem.with_suffix(".pdf"))
    plt.close(fig)
