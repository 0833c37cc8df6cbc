"""The obstacle study of issue 11: is the tethered filament's motion chaotic among obstacles?

One point = one geometry around the 64-link planar filament at h = 0 (the paper's settings,
Sec. Numerical Implementation): the free filament rotates rigidly about its tether (a relative
equilibrium, P' = 18.6, tip radius 6.1 b); a post of radius ``R_POST`` at distance d from the tether
(centre (d, 0)), a square or hexagonal lattice of spacing a, or a random field.  For each point:
the ``k`` largest Lyapunov exponents (:func:`wavefamily.lyapunov`, units of omega0, block error
bars), then from the final state a tip series, its power spectrum, its Poincare section, and the
verdict of :func:`wavefamily.dynamics.diagnostics.classify_motion`.

:func:`point` returns a JSON-able dict; the figure (``wavefamily.figures.obstacles_chaos``) and the
script (``scripts/obstacle_chaos_study.py``) store each point through :class:`wavefamily.store.Memo`
so that a kill loses at most the point in progress.
"""

from __future__ import annotations

import math
import time

import numpy as np

from wavefamily.scene import Obstacle, ObstacleField, Repulsion, paper_scene

__all__ = ["GEOMETRIES", "R_POST", "scene_for", "point"]

GEOMETRIES = ("free", "post", "square", "hexagonal", "random")
R_POST = 1.0


def scene_for(geometry: str, value: float | None = None, *, links: int = 64, dt: float = 0.02, seed: int = 0):
    """The scene of one study point: ``value`` is d (post), a (square, hexagonal) or the density
    (random, posts per unit area); posts of radius R_POST, the default repulsion (Eq. wallforce's law)."""
    base = paper_scene(links, 0.0, dimension=2).with_(**{"run.dt": dt})
    base = base.with_(name=f"obstacles_{geometry}_{value}")
    if geometry == "free":
        return base
    if geometry == "post":
        return base.with_(obstacles=(Obstacle("disc", (float(value), 0.0), R_POST),))
    if geometry in ("square", "hexagonal"):
        return base.with_(obstacle_field=ObstacleField(lattice=geometry, spacing=float(value), radius=R_POST))
    if geometry == "random":
        return base.with_(obstacle_field=ObstacleField(lattice="random", density=float(value), radius=R_POST,
                                                       seed=seed, repulsion=Repulsion()))
    raise ValueError(f"geometry must be one of {GEOMETRIES}, got {geometry!r}")


def point(geometry: str, value, *, k: int = 2, t_transient: float = 300.0, t_max: float = 200.0,
          t_series: float = 200.0, links: int = 64, dt: float = 0.02, seed: int = 0, n_blocks: int = 8,
          max_seconds: float | None = None) -> dict:
    """One study point (times in simulation units; exponents in units of omega0)."""
    from wavefamily.dynamics.diagnostics import classify_motion, tip_poincare, tip_series, tip_spectrum
    from wavefamily.dynamics.lyapunov import lyapunov

    t0 = time.perf_counter()
    sc = scene_for(geometry, value, links=links, dt=dt, seed=seed)
    ly = lyapunov(sc, k, t_transient=t_transient, t_max=t_max, n_blocks=n_blocks, raise_on_failure=False,
                  max_seconds=max_seconds)
    out = {"geometry": geometry, "value": value, "status": ly.status.code, "lambda": ly.exponents.tolist(),
           "lambda_err": ly.errors.tolist(), "t_measured": ly.t_measured, "flow_maps": ly.flow_maps,
           "lyapunov_seconds": ly.seconds, "failure": ly.info.get("failure", "")}
    if ly.status.code in ("done", "budget") and ly.t_measured > 0:
        ser = tip_series(sc, start=ly.state, t_transient=0.0, t_max=t_series, sample_dt=0.5, raise_on_failure=False)
        if ser.times.size >= 16:
            spec = tip_spectrum(ser)
            sec = tip_poincare(ser)
            out.update(verdict=classify_motion(ly.exponents, ly.errors) if ly.ok else "unknown",
                       peaks=spec.peaks.tolist(), broadband=spec.broadband,
                       section=sec.points.tolist(), section_distinct=sec.distinct(0.02),
                       tip_x=(ser.tip[::2, 0] / ser.rho0).tolist(), tip_z=(ser.tip[::2, 1] / ser.rho0).tolist(),
                       freq=spec.frequency.tolist(), psd=spec.psd.tolist(), running=ly.running[::10, 0].tolist())
    else:
        out["verdict"] = "contact" if "obstacle" in out["failure"] else "failed"
    out["seconds"] = time.perf_counter() - t0
    return out
