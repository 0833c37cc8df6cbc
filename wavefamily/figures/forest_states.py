"""Collective states of a forest against density (issue 12): order parameters and an animation.

3-D forests of the paper's filaments (C = 20, f_k = 2, nu = b = 1, flow h = 0.3 along z), tethered on
square lattices of the plane z = 0 (and, at the full level, random fields), local drag + soft steric
repulsion (sigma = b, k = 20), started straight along z with seeded perturbations.  Per point
(:mod:`wavefamily.chain.collective`, each stored as it finishes): phase coherence, polar alignment of
the tips, swirl of the tip velocities, steric contact fraction, rotation rate against one free
filament, and the patterns :func:`wavefamily.chain.collective.classify` computes from them.  The
densest lattice's last frames are animated (GIF through matplotlib's PillowWriter, ``stem.gif``).

quick: 3 x 3 lattices at two spacings + the free filament, t = 30; full: 8 x 8 lattices at six
spacings, 10 x 10 at one, random fields of 64 tethers at two densities, t = 120 (order parameters over
t in [60, 120], about 3 free turns).
"""

from __future__ import annotations

import time

import numpy as np

from wavefamily.figures._framework import FigureData

NAME = "forest_states"
PAPER_LABEL = None
TITLE = "Collective states of a forest: phase coherence, alignment, swirl, jamming against density"

ORDER = ("coherence", "polar", "swirl", "contacts", "rate_ratio")


def specs(level: str) -> list:
    """The points of a level (:func:`wavefamily.chain.collective.point_spec`); the densest lattice keeps
    frames for the animation."""
    from wavefamily.chain.collective import point_spec

    if level == "quick":
        T = 30.0
        return [point_spec(n_side=1, spacing=1.0, t_max=T), point_spec(n_side=3, spacing=12.0, t_max=T),
                point_spec(n_side=3, spacing=2.5, t_max=T, frames=1)]
    T = 120.0
    out = [point_spec(n_side=1, spacing=1.0, t_max=T)]
    out += [point_spec(n_side=8, spacing=s, t_max=T, frames=2 if s == 2.5 else 0)
            for s in (16.0, 7.0, 5.0, 3.5, 2.5, 1.5)]
    out += [point_spec(n_side=10, spacing=2.5, t_max=T)]
    out += [point_spec(layout="random", count=64, extent=e, min_distance=1.0, seed=1, t_max=T) for e in (56.0, 20.0)]
    return out


def params(level: str) -> dict:
    return {"level": level}


def compute(p: dict, ctx) -> FigureData:
    from wavefamily.chain.collective import collective_sweep

    t0 = time.perf_counter()
    got = collective_sweep(specs(p["level"]), ctx.cache_dir / "points", progress=ctx.progress)
    pts = [g for g in got if g["F"] > 1]
    cols: dict[str, list] = {"density": [], "F": [], "random": []}
    for k in ORDER:
        cols[k] = []
    for g in pts:
        cols["density"].append(g["density"])
        cols["F"].append(g["F"])
        cols["random"].append(1.0 if g["spec"]["layout"] == "random" else 0.0)
        for k in ORDER:
            cols[k].append(g[k])
    tables = {"points": {k: np.array(v, dtype=float) for k, v in cols.items()}}
    anim = next(g for g in got if g.get("frames"))
    fr = np.array(anim["frames"])  # (K, n, 3)
    K, n, _ = fr.shape
    tables["frames"] = {"frame": np.repeat(np.arange(K), n).astype(float), "bead": np.tile(np.arange(n), K).astype(float),
                        "x": fr[..., 0].ravel(), "y": fr[..., 1].ravel(), "z": fr[..., 2].ravel()}
    s = anim["series"]
    tables["series"] = {k: np.array(s[k], dtype=float) for k in ("t", "coherence", "polar", "swirl", "contacts")}
    meta = {"patterns": [{"density": g["density"], "F": g["F"], "layout": g["spec"]["layout"], "patterns": g["patterns"],
                          **{k: g[k] for k in ORDER}} for g in pts],
            "free_omega": got[0]["omega"][0], "animated": {"F": anim["F"], "density": anim["density"],
                                                          "links": anim["spec"]["links"], "patterns": anim["patterns"]},
            "computed_points": sum(g["computed"] for g in got), "seconds": time.perf_counter() - t0}
    return FigureData(tables=tables, meta=meta)


def plot(data: FigureData, stem) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    P = data.tables["points"]
    fig, ax = plt.subplots(1, 3, figsize=(15, 4.4))
    order = np.argsort(P["density"])
    for k, mk in zip(ORDER, "os^dv"):
        for rnd, fill in ((0.0, True), (1.0, False)):
            sel = order[P["random"][order] == rnd]
            if sel.size:
                ax[0].plot(P["density"][sel], P[k][sel], mk + ("-" if fill else ""), mfc=None if fill else "none",
                           label=f"{k}{' (random)' if rnd else ''}")
    ax[0].set_xscale("log")
    ax[0].axhline(0, color="0.8", lw=0.5)
    ax[0].set_xlabel("tethers per L^2")
    ax[0].set_ylabel("order parameter")
    ax[0].legend(fontsize=7)
    ax[0].set_title("order parameters against density")
    S = data.tables["series"]
    for k in ("coherence", "polar", "swirl", "contacts"):
        ax[1].plot(S["t"], S[k], label=k)
    a = data.meta["animated"]
    ax[1].set_xlabel("t")
    ax[1].set_title(f"densest lattice, F = {a['F']}: {', '.join(a['patterns'])}")
    ax[1].legend(fontsize=7)
    Fr = data.tables["frames"]
    K = int(Fr["frame"].max()) + 1
    n = Fr["x"].size // K
    N = int(a["links"])
    X, Y = Fr["x"].reshape(K, n), Fr["y"].reshape(K, n)
    for j in range(n // N):
        ax[2].plot(X[-1, j * N:(j + 1) * N], Y[-1, j * N:(j + 1) * N], "-", lw=1)
    ax[2].set_aspect("equal")
    ax[2].set_xlabel("x / b")
    ax[2].set_ylabel("y / b")
    ax[2].set_title("last frame, seen from above")
    fig.tight_layout()
    fig.savefig(stem.with_suffix(".png"), dpi=110)
    fig.savefig(stem.with_suffix(".pdf"))
    plt.close(fig)
    write_animation(X, Y, N, stem.with_suffix(".gif"))


def write_animation(X: np.ndarray, Y: np.ndarray, N: int, path, fps: int = 10) -> None:
    """A GIF of frames X, Y (K, n) (filaments of N beads each, seen from above) through PillowWriter."""
    import matplotlib.pyplot as plt
    from matplotlib.animation import FuncAnimation, PillowWriter

    K, n = X.shape
    fig, ax = plt.subplots(figsize=(4, 4))
    lines = [ax.plot([], [], "-", lw=1)[0] for _ in range(n // N)]
    pad = 1.0
    ax.set_xlim(X.min() - pad, X.max() + pad)
    ax.set_ylim(Y.min() - pad, Y.max() + pad)
    ax.set_aspect("equal")
    title = ax.set_title("")

    def frame(k):
        for j, ln in enumerate(lines):
            ln.set_data(X[k, j * N:(j + 1) * N], Y[k, j * N:(j + 1) * N])
        title.set_text(f"frame {k + 1}/{K}")
        return lines

    FuncAnimation(fig, frame, frames=K, blit=False).save(str(path), writer=PillowWriter(fps=fps), dpi=60)
    plt.close(fig)
