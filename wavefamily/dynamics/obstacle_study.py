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

__all__ = ["GEOMETRIES", "R_POST", "scene_for", "point", "point_key", "run_points"]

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
          treatment: str = "implicit", max_seconds: float | None = None, checkpoint=None) -> dict:
    """One study point (times in simulation units; exponents in units of omega0).

    ``treatment``: how the repulsion enters the step (:data:`wavefamily.chain.obstacles.TREATMENTS`;
    default the linearly implicit one, which the dense fields need at dt = 0.05).  ``max_seconds``
    bounds the Lyapunov run (status ``budget``: the exponents of the time reached).  ``checkpoint``:
    the Lyapunov run's checkpoint file (``lyapunov(checkpoint=...)``: a point killed mid-run resumes
    inside its Lyapunov run).

    Returns a JSON-able dict: status, lambda (k,), lambda_err (k,), the verdict
    (:func:`wavefamily.dynamics.diagnostics.classify_motion`), reduced steps, and from the tip
    series the spectrum's peaks and broadband fraction, the Poincare section (upward crossings of
    x_tip through its mean: ``section`` = [|r_N| / rho0, end angle] per crossing,
    ``return_times`` in units of 1/omega0, ``section_distinct`` clusters of radius 0.02), a
    decimated tip path (units of rho0), the spectrum and the running lambda_1."""
    from wavefamily.dynamics.diagnostics import classify_motion, tip_poincare, tip_series, tip_spectrum
    from wavefamily.dynamics.lyapunov import lyapunov

    t0 = time.perf_counter()
    sc = scene_for(geometry, value, links=links, dt=dt, seed=seed)
    ly = lyapunov(sc, k, t_transient=t_transient, t_max=t_max, n_blocks=n_blocks, raise_on_failure=False,
                  max_seconds=max_seconds, treatment=treatment, checkpoint=checkpoint)
    out = {"geometry": geometry, "value": value, "seed": seed, "treatment": treatment, "status": ly.status.code,
           "lambda": ly.exponents.tolist(), "lambda_err": ly.errors.tolist(), "t_measured": ly.t_measured,
           "flow_maps": ly.flow_maps, "lyapunov_seconds": ly.seconds, "failure": ly.info.get("failure", ""),
           "reduced_steps": ly.info.get("reduced_steps", 0),
           "reduced_steps_measured": ly.info.get("reduced_steps_measured", 0),
           "n_obstacles": ly.info.get("n_obstacles", 0)}
    if ly.status.code in ("done", "reduced", "budget") and ly.t_measured > 0:
        ser = tip_series(sc, start=ly.state, t_transient=0.0, t_max=t_series, sample_dt=0.5, raise_on_failure=False,
                         treatment=treatment)
        if ser.times.size >= 16:
            spec = tip_spectrum(ser)
            sec = tip_poincare(ser)
            out.update(verdict=classify_motion(ly.exponents, ly.errors) if ly.ok else "unknown",
                       peaks=spec.peaks.tolist(), broadband=spec.broadband,
                       section=sec.points.tolist(), return_times=(sec.return_times * ser.omega0).tolist(),
                       section_distinct=sec.distinct(0.02),
                       tip_x=(ser.tip[::2, 0] / ser.rho0).tolist(), tip_z=(ser.tip[::2, 1] / ser.rho0).tolist(),
                       freq=spec.frequency.tolist(), psd=spec.psd.tolist(), running=ly.running[::10, 0].tolist(),
                       series_status=ser.status)
        else:
            out["verdict"] = "failed"
    else:
        out["verdict"] = "contact" if "obstacle" in out["failure"] else "failed"
    out["seconds"] = time.perf_counter() - t0
    return out


def point_cost(geometry: str, value) -> float:
    """A point's relative cost, only to start the longest first (never a limit): the wall seconds per
    point of scripts/obstacle_chaos_study.out (full level, 21 points) are ~180-240 s for posts at
    d <= 5.5, the lattices at a = 6 and the denser random field, ~120-150 s at a = 8-10 and ~70 s at
    a = 12 (fewer repulsion pairs per step), so: 1 for a post, (6 / a) for a lattice spacing a,
    25 x density for a random field, 0.3 for the free filament."""
    if geometry == "post":
        return 1.0
    if geometry in ("square", "hexagonal"):
        return 6.0 / float(value)
    if geometry == "random":
        return 25.0 * float(value)
    return 0.3


def point_key(geometry: str, value, settings: dict, seed: int = 0) -> dict:
    """The store key of one point: its geometry, value, seed and every setting of :func:`point`."""
    return {"geometry": geometry, "value": value, "seed": seed, **settings}


def _point_task(geometry, value, seed, settings, max_seconds, checkpoint=None):
    # top level, so that a process pool can pickle it
    return point(geometry, value, seed=seed, max_seconds=max_seconds, checkpoint=checkpoint, **settings)


def run_points(points, settings: dict, memo, *, executor=None, max_workers: int | None = None,
               max_seconds: float | None = None, progress=None, on_point=None,
               checkpoint_dir=None) -> list[dict]:
    """:func:`point` for each (geometry, value[, seed]) of ``points``, through the package's one
    point driver (:func:`wavefamily.chain.sweep.map_points`: ``executor`` or ``max_workers``
    processes, default :func:`wavefamily.chain.sweep.point_jobs`), each stored in ``memo`` (a
    :class:`wavefamily.store.Memo` or a figure context's ``memo``) as it finishes, in this process.
    Stored points are read back, not recomputed, so a killed study resumes point by point.

    ``max_seconds``: the wall-time budget of each point's Lyapunov run; ``progress(message, done,
    total)``; ``on_point(i, record)`` as each point becomes available; ``checkpoint_dir``: a folder
    for the Lyapunov checkpoints of the points in progress (``ck-<key>.json``, removed when the
    point is stored), so that a kill loses at most a minute of a point.  Returns the records in
    the order of ``points``."""
    from pathlib import Path

    from wavefamily import store
    from wavefamily.chain.sweep import map_points

    class _Miss(Exception):
        pass

    def miss():
        raise _Miss

    pts = [tuple(p) + (0,) * (3 - len(p)) for p in points]
    keys = [point_key(g, v, settings, sd) for g, v, sd in pts]
    out: list = [None] * len(pts)
    todo = []
    count = [0]

    def say(i):
        count[0] += 1
        r = out[i]
        if progress is not None:
            lam = ", ".join(f"{x:+.4f}+-{e:.4f}" for x, e in zip(r["lambda"], r["lambda_err"]))
            progress(f"{r['geometry']} {r['value']} seed {r.get('seed', 0)}: {r['status']} lambda = {lam} "
                     f"{r.get('verdict')} ({r['seconds']:.0f} s)", count[0], len(pts))
        if on_point is not None:
            on_point(i, r)

    for i, key in enumerate(keys):
        try:
            out[i] = memo(key, miss)
        except _Miss:
            todo.append(i)
            continue
        say(i)

    todo.sort(key=lambda i: -point_cost(pts[i][0], pts[i][1]))  # the longest first: the workers finish together

    def ck(i):
        return None if checkpoint_dir is None else str(Path(checkpoint_dir) / f"ck-{store.key_of(keys[i])}.json")

    def done(i, value):
        out[i] = memo(keys[i], lambda: value)
        if ck(i) is not None:
            Path(ck(i)).unlink(missing_ok=True)
        say(i)

    map_points(_point_task, [(i, (pts[i][0], pts[i][1], pts[i][2], settings, max_seconds, ck(i))) for i in todo],
               done, executor=executor, max_workers=max_workers)
    return out
