"""The flow a tethered filament (and a small planar forest) drives: the time-averaged fluid velocity
in the filaments' plane as streamlines, and the mean-square displacement of passive tracers.

The motion is simulated with the drag the level names (quick: local drag, whose bead forces
then drive the flow one way; full: RPY hydrodynamics, consistent two-way; about two periods),
steric repulsion between the forest's filaments, and the fluid velocity
is the regularised-Stokeslet sum of the bead forces (:func:`wavefamily.hydro.fluid_velocity`,
free space), averaged over the recorded snapshots.  Tracers start on a ring around the tether
and are advected through the recorded (time-dependent) flow (:func:`wavefamily.hydro.advect_tracers`).

Bottom row: mixing against forest density (:mod:`wavefamily.hydro.mixing`, :func:`mixing_specs`): forests
tethered above the no-slip wall at several lattice spacings, tracers in the flow of their bead forces with
the wall's images; the time-origin-averaged MSD against lag (dispersion dotted), D_eff and the MSD
exponent against density, with tracer-block error bars; REPORT rows from the same numbers.
"""

from __future__ import annotations

import time

import numpy as np

from wavefamily.figures._framework import FigureData

NAME = "forest_flow"
PAPER_LABEL = None
TITLE = "Flow driven by a tethered filament and a small forest: time-averaged streamlines, tracer MSD, mixing against density"


def mixing_specs(level: str) -> list:
    """The mixing points (:func:`wavefamily.hydro.mixing.mixing_spec`) of a level: forests of 16-link
    filaments above the wall at lattice spacings from 16 b (= L, one tether per L^2) to 2.5 b (41 per L^2).
    quick: 2 x 2 forests at two spacings, short runs, 16 tracers; full: 4 x 4 forests at four spacings,
    t = 60 + 120, 64 tracers in 8 blocks (``scripts/forest_mixing.py`` runs the same points)."""
    from wavefamily.hydro.mixing import mixing_spec

    if level == "quick":
        return [mixing_spec(spacing=s, n_side=2, t_warm=20.0, t_track=30.0, sample_dt=0.5, tracers=16, blocks=4)
                for s in (16.0, 4.0)]
    return [mixing_spec(spacing=s, n_side=4, t_warm=60.0, t_track=120.0, sample_dt=0.24, tracers=64, blocks=8)
            for s in (16.0, 8.0, 4.0, 2.5)]


def params(level: str) -> dict:
    if level == "quick":
        return {"links": 16, "drag": "local", "forest": 3, "spacing": 10.0, "dt": 0.02, "t_warm": 40.0,
                "t_avg": 36.4, "snap_dt": 0.5, "grid": 21, "tracers": 24, "mixing": mixing_specs(level)}
    return {"links": 32, "drag": "rpy", "forest": 4, "spacing": 12.0, "dt": 0.02, "t_warm": 100.0,
            "t_avg": 40.0, "snap_dt": 0.25, "grid": 41, "tracers": 64, "mixing": mixing_specs(level)}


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
    from wavefamily.hydro._heap import retain_heap

    retain_heap()  # the allocator keeps its heap: the same numbers, less system CPU (wavefamily.hydro._heap)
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
    from wavefamily.hydro.mixing import mixing_sweep

    pts = mixing_sweep(p["mixing"], ctx.cache_dir / "mixing", progress=ctx.progress)
    bad = [g for g in pts if g["status"] != "done"]
    if bad:
        from wavefamily.errors import SolverError

        raise SolverError(f"forest_flow: mixing points not finished: {[(g['spacing'], g['status']) for g in bad]}", pts)
    keys = ("density", "spacing", "F", "nu", "nu_err", "D_eff", "D_err", "nu_disp", "nu_err_disp", "D_eff_disp",
            "D_err_disp", "drift_speed", "mean_speed", "min_bead_height", "lifted_beads")
    tables["mixing"] = {k: np.array([g[k] for g in pts], dtype=float) for k in keys}
    tables["mixing_msd"] = {"density": np.concatenate([np.full(len(g["tau"]), g["density"]) for g in pts]),
                            "tau": np.concatenate([g["tau"] for g in pts]),
                            "msd": np.concatenate([g["msd"] for g in pts]),
                            "msd_disp": np.concatenate([g["msd_disp"] for g in pts])}
    mix: dict = {"mixing": [{k: g[k] for k in keys + ("regime", "regime_disp", "window", "msd_end")} for g in pts]}
    meta.update(mix)
    meta["report_markdown"] = mixing_markdown(pts)
    meta["seconds"] = time.perf_counter() - t0
    return FigureData(tables=tables, meta=meta)


def mixing_markdown(pts) -> str:
    """REPORT rows of the mixing points, from their numbers."""
    f = pts[0]["spec"]
    md = [f"Mixing against density: {pts[0]['F']}-filament forests ({f['forest']['links']} links, h = "
          f"{f['forest']['h']:g}) tethered on the wall-parallel plane x = 0 above the no-slip wall x = -1, local drag + "
          f"steric; {f['tracers']} tracers advected for t = {f['t_track']:g} through the bead forces' flow with the "
          f"wall's images; MSD(tau) averaged over time origins; exponent nu and D_eff = MSD / (6 tau) over the "
          f"window, +- the standard error over {f['blocks']} tracer blocks.", "",
          "Dispersion: the same with displacements relative to the tracers' mean displacement (the common "
          "drift removed); drift speed: |mean displacement| / tau at the largest lag.", "",
          "| spacing / b | tethers per L^2 | MSD: nu | MSD: D_eff (b^2 / t) | MSD: regime | dispersion: nu | "
          "dispersion: D_eff (b^2 / t) | dispersion: regime | drift speed (b / t) | mean tracer speed (b / t) | window (t) |",
          "|---|---|---|---|---|---|---|---|---|---|---|"]
    for g in pts:
        md.append(f"| {g['spacing']:g} | {g['density']:.3g} | {g['nu']:.2f} +- {g['nu_err']:.2f} | "
                  f"{g['D_eff']:.3g} +- {g['D_err']:.2g} | {g['regime']} | {g['nu_disp']:.2f} +- {g['nu_err_disp']:.2f} | "
                  f"{g['D_eff_disp']:.3g} +- {g['D_err_disp']:.2g} | {g['regime_disp']} | {g['drift_speed']:.3g} | "
                  f"{g['mean_speed']:.3g} | {g['window'][0]:g}-{g['window'][1]:g} |")
    return "\n".join(md)


def plot(data: FigureData, stem) -> None:
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 3, figsize=(15, 9.2))
    ax = axes[0]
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
    if "mixing" in data.tables:
        _plot_mixing(axes[1], data)
    else:
        for a in axes[1]:
            a.set_visible(False)
    fig.tight_layout()
    fig.savefig(stem.with_suffix(".png"), dpi=110)
    fig.savefig(stem.with_suffix(".pdf"))
    plt.close(fig)


def _plot_mixing(ax, data: FigureData) -> None:
    M, T = data.tables["mixing"], data.tables["mixing_msd"]
    for d in M["density"]:
        sel = (T["density"] == d) & (T["tau"] > 0)
        ax[0].loglog(T["tau"][sel], T["msd"][sel], label=f"{d:.3g} per L^2")
    tt = np.array([T["tau"][T["tau"] > 0].min(), T["tau"].max()])
    for k, ls in ((1, ":"), (2, "--")):
        ax[0].loglog(tt, T["msd"][T["tau"] > 0].min() * (tt / tt[0]) ** k, "k" + ls, lw=0.7, label=f"~ tau^{k}")
    ax[0].set_xlabel("lag tau")
    ax[0].set_ylabel("MSD(tau) / b^2 (time-origin average)")
    ax[0].set_title("tracer MSD above the wall (dotted grey: dispersion)")
    ax[0].legend(fontsize=7)
    for d in M["density"]:
        sel = (T["density"] == d) & (T["tau"] > 0)
        ax[0].loglog(T["tau"][sel], T["msd_disp"][sel], ":", color="0.5", lw=0.8)
    ax[1].errorbar(M["density"], M["D_eff"], yerr=M["D_err"], fmt="o-", capsize=3, label="MSD")
    ax[1].errorbar(M["density"], M["D_eff_disp"], yerr=M["D_err_disp"], fmt="o--", mfc="none", capsize=3,
                   label="dispersion (drift removed)")
    ax[1].legend(fontsize=7)
    ax[1].set_xscale("log")
    ax[1].set_xlabel("tethers per L^2")
    ax[1].set_ylabel("D_eff = MSD / (6 tau) over the window (b^2 / t)")
    ax[1].set_title("effective diffusivity against density")
    ax[2].errorbar(M["density"], M["nu"], yerr=M["nu_err"], fmt="s-", capsize=3, label="MSD")
    ax[2].errorbar(M["density"], M["nu_disp"], yerr=M["nu_err_disp"], fmt="s--", mfc="none", capsize=3,
                   label="dispersion")
    ax[2].legend(fontsize=7)
    for y in (0.5, 1.0, 1.5):
        ax[2].axhline(y, color="0.7", lw=0.6, ls="--" if y != 1.0 else "-")
    ax[2].set_xscale("log")
    ax[2].set_xlabel("tethers per L^2")
    ax[2].set_ylabel("MSD exponent nu")
    ax[2].set_title("ballistic (>= 1.5) / diffusive-like / trapped (<= 0.5)")
