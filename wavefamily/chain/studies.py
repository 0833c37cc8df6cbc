"""The paper's chain studies as functions: h-sweeps, Rc'/P' against L (Fig. RvsL), beta (Eq. R),
and the chain -> continuum refinement.  Each point goes through ``memo`` (a figure Context's
``memo`` or any callable ``memo(key, fn) -> dict``) so that a long study resumes without loss.

Independent points (every study but a continuation h-sweep) run in parallel through
:func:`wavefamily.chain.sweep.map_points`: pass ``executor`` (any ``concurrent.futures.Executor``)
or ``max_workers``; by default the worker count is :func:`wavefamily.chain.sweep.point_jobs`
(the ``WAVEFAMILY_POINT_JOBS`` environment variable that ``wavefamily reproduce --jobs N`` sets,
else 1: serial).  Points already in ``memo`` are read, not recomputed; each computed point is
stored through ``memo`` as soon as it finishes (in the calling process), so a kill loses only
the points in progress.  The values do not depend on the worker count: every point is its own
deterministic run from the seeded straight start.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from wavefamily.chain.simulate import simulate
from wavefamily.chain.sweep import map_points
from wavefamily.scene import Effects, Filament, Initial, Observe, Run, Scene, Steady, WallSpec
from wavefamily.units import rho0 as _rho0

__all__ = ["StudySettings", "chain_scene", "run_point", "run_points", "h_sweep", "rc_period_vs_length", "beta_from_point",
           "refinement", "no_memo", "RHO0"]

POINT_FIELDS = ("Rc_mid", "Rc_mid_err", "period", "period_err", "alpha", "alpha_err", "extent", "t_end",
                "wall_time")
RHO0 = float(_rho0(Filament().C, Filament().f_k))  # 2.1544 for the paper's C = 20, f_k = 2


@dataclass(frozen=True)
class StudySettings:
    """Run settings shared by the points of a study (validated when the scenes are built).

    integrator, dt, t_max, window : as in :class:`wavefamily.scene.Run`
    rtol : steady-state tolerance (:class:`wavefamily.scene.Steady`)
    seed : seed of the straight start's noise
    dimension : 2 or 3
    end_drag : the free end bead's drag, "half" (default, the committed figures) or "full"
    """

    integrator: str = "sbdf2"
    dt: float = 0.02
    t_max: float = 3000.0
    window: float = 100.0
    rtol: float = 1e-4
    seed: int = 0
    dimension: int = 3
    end_drag: str = "half"


def no_memo(key, fn):
    """The trivial memo: compute every time."""
    return fn()


def chain_scene(*, links: int, h: float = 0.0, wall: bool = False, b: float = 1.0,
                settings: StudySettings = StudySettings()) -> Scene:
    """A scene with the paper's filament (C = 20, f_k = 2, nu = 1) and the given run settings."""
    st = settings
    return Scene(name=f"N{links}_b{b:g}_h{h:g}{'_wall' if wall else ''}_{st.dimension}d",
                 filament=Filament(links=links, b=b, end_drag=st.end_drag),
                 effects=Effects(dimension=st.dimension, h=None if h == 0 else float(h),
                                 wall=WallSpec() if wall else None),
                 initial=Initial(seed=st.seed),
                 run=Run(integrator=st.integrator, dt=st.dt, t_max=st.t_max,
                         sample_dt=st.dt * max(1, round(0.1 / st.dt)),  # ~0.1, a multiple of dt
                         window=st.window, steady=Steady(rtol=st.rtol)),
                 observe=Observe(quantities=("Rc_mid", "period", "alpha") + (("extent",) if wall else ())))


def _point_dict(res) -> dict:
    out = {k: getattr(res, k) for k in POINT_FIELDS}
    out["status"] = res.status.code
    out["final_state"] = res.final_state
    return out


def run_point(scene: Scene, memo=no_memo, initial=None, key_extra=None) -> dict:
    """Simulate one scene through ``memo``; a failed run is recorded (status), not raised.

    Returns a dict with Rc_mid, period, alpha and their errors (paper units), t_end, wall_time,
    status and final_state (shape (N, d)).  Values of unfinished runs are those of the last
    window (status says why).
    """
    key = {"scene": scene.to_dict(), "extra": key_extra}

    def fn():
        return _point_dict(simulate(scene, initial=initial, raise_on_failure=False))

    return memo(key, fn)


class _Miss(Exception):
    """Raised inside ``memo`` to ask whether a point is stored without computing it."""


def _probe(memo, key: dict):
    """The stored value of ``key`` in ``memo``, or None (nothing is computed or written)."""

    def miss():
        raise _Miss

    try:
        return memo(key, miss)
    except _Miss:
        return None


def _simulate_point(scene_dict: dict) -> dict:
    # top level, so that a process pool can pickle it
    return _point_dict(simulate(Scene.from_dict(scene_dict), raise_on_failure=False))


def _cost(scene: Scene) -> float:
    """Rough relative cost of a point (links x steps), to start the longest first."""
    return scene.filament.links * scene.run.t_max / scene.run.dt


def run_points(scenes, memo=no_memo, *, executor=None, max_workers: int | None = None, on_point=None) -> list[dict]:
    """:func:`run_point` for independent scenes (each from its own initial condition), in parallel.

    Stored points are read from ``memo``; the others run through
    :func:`wavefamily.chain.sweep.map_points` (``executor``, or ``max_workers`` processes, default
    :func:`wavefamily.chain.sweep.point_jobs`), longest first, each stored as it finishes.
    ``on_point(i, point)`` is called once per point as it becomes available (completion order).
    The keys are those of :func:`run_point` (a point is the same record whichever path made it).

    Returns
    -------
    list of dict (as :func:`run_point`), in the order of ``scenes``.
    """
    scenes = list(scenes)
    keys = [{"scene": sc.to_dict(), "extra": None} for sc in scenes]
    out: list = [None] * len(scenes)
    todo = []
    for i, key in enumerate(keys):
        out[i] = None if memo is no_memo else _probe(memo, key)
        if out[i] is None:
            todo.append(i)
        elif on_point is not None:
            on_point(i, out[i])
    todo.sort(key=lambda i: -_cost(scenes[i]))

    def done(i, value):
        out[i] = memo(keys[i], lambda: value)
        if on_point is not None:
            on_point(i, out[i])

    map_points(_simulate_point, [(i, (scenes[i].to_dict(),)) for i in todo], done, executor=executor,
               max_workers=max_workers)
    return out


def h_sweep(h_values, *, links: int, wall: bool = False, continuation: bool = False,
            settings: StudySettings = StudySettings(), memo=no_memo, progress=None, executor=None,
            max_workers: int | None = None) -> list[dict]:
    """Steady states at each h.  ``continuation``: each point starts from the previous final
    state (for hysteresis sweep h up, then down; serial), else every point from the straight
    start (independent: in parallel, see :func:`run_points`)."""
    h_values = list(h_values)
    label = lambda h: f"N={links} h={h:g}{' wall' if wall else ''}"  # noqa: E731

    def say(pt, h, n_done):
        if progress is not None:
            progress(f"{label(h)}: {pt['status']} Rc'={_fmt(pt['Rc_mid'])} P'={_fmt(pt['period'])} "
                     f"alpha={_fmt(pt['alpha'])}", n_done, len(h_values))

    if not continuation:
        scenes = [chain_scene(links=links, h=h, wall=wall, settings=settings) for h in h_values]
        count = [0]

        def on_point(i, pt):
            count[0] += 1
            say(pt, h_values[i], count[0])

        pts = run_points(scenes, memo, executor=executor, max_workers=max_workers, on_point=on_point)
        return [dict(pt, h=float(h), links=links) for pt, h in zip(pts, h_values)]
    out, prev, past = [], None, []
    for i, h in enumerate(h_values):
        sc = chain_scene(links=links, h=h, wall=wall, settings=settings)
        pt = run_point(sc, memo, initial=None if prev is None else np.array(prev), key_extra={"after": past})
        pt = dict(pt, h=float(h), links=links)
        out.append(pt)
        prev = pt["final_state"]
        past = past + [float(h)]
        say(pt, h, i + 1)
    return out


def _fmt(x):
    return "None" if x is None else f"{x:.5g}"


_COLUMNS = ("Rc_mid", "Rc_mid_err", "period", "period_err", "alpha")


def _collect(cols: dict, pts: list[dict]) -> None:
    for pt in pts:
        for k in _COLUMNS:
            cols.setdefault(k, []).append(math.inf if pt[k] is None else pt[k])


def _reporter(progress, labels):
    """on_point for :func:`run_points`: one progress line per point as it becomes available."""
    count = [0]

    def on_point(i, pt):
        count[0] += 1
        if progress is not None:
            progress(f"{labels[i]}: {pt['status']} Rc'={_fmt(pt['Rc_mid'])} P'={_fmt(pt['period'])}",
                     count[0], len(labels))

    return on_point


def rc_period_vs_length(L_values, *, h: float = 0.0, b: float = 1.0, settings: StudySettings = StudySettings(),
                        memo=no_memo, progress=None, executor=None, max_workers: int | None = None) -> dict:
    """Fig. RvsL from simulation: Rc' at the middle link and P' against L' = N b / rho0, at h = 0.

    N = round(L' rho0 / b) (at least 4); the L' actually simulated is returned.  The points are
    independent (in parallel, see :func:`run_points`).

    Returns
    -------
    dict of ndarrays, shape (len(L_values),): L, links, Rc_mid, Rc_mid_err, period, period_err,
    alpha (period = inf and Rc_mid = inf below the critical length, where the chain is straight
    and static).
    """
    links = [max(4, int(round(L * RHO0 / b))) for L in L_values]
    cols = {"L": [N * b / RHO0 for N in links], "links": links}
    scenes = [chain_scene(links=N, h=h, b=b, settings=settings) for N in links]
    labels = [f"L'={N * b / RHO0:.3g} (N={N})" for N in links]
    _collect(cols, run_points(scenes, memo, executor=executor, max_workers=max_workers,
                              on_point=_reporter(progress, labels)))
    return {k: np.array(v, dtype=float) for k, v in cols.items()}


def beta_from_point(pt: dict) -> tuple[float, float]:
    """beta = Rc'^(-3) (Eq. R in the paper's units) and its propagated uncertainty."""
    Rc, err = pt["Rc_mid"], pt["Rc_mid_err"]
    beta = Rc**-3.0
    return beta, 3.0 * beta * err / Rc


# Below this link length the step of :func:`refinement` shrinks like b^2 rather than b: the tension
# term, explicit in SBDF2, has a stability limit ~ nu b^2 / abs(T). Measured at L' = 15 from the
# straight start: b = 0.2525 fails its first step at dt = 0.005 = 0.02 b and runs at 0.0025; every
# b >= 0.5 ran at 0.02 b.
B_TENSION = 0.5


def refinement_dt(b: float, dt_per_b: float = 0.02) -> float:
    """The step of :func:`refinement`: dt = dt_per_b * b * min(1, b / B_TENSION)."""
    return dt_per_b * b * min(1.0, b / B_TENSION)


def refinement(L: float, N_values, *, h: float = 0.0, settings: StudySettings = StudySettings(),
               dt_per_b: float = 0.02, memo=no_memo, progress=None, executor=None,
               max_workers: int | None = None) -> dict:
    """Chain -> continuum at fixed L' = N b / rho0: Rc' and P' for each N with b = L' rho0 / N.

    The step is :func:`refinement_dt` (``settings.dt`` is ignored): the time error then shrinks with
    the space error, and below ``B_TENSION`` the step also respects the explicit tension term's
    limit ~ b^2 (the tension stiffness ~ abs(T) / (nu b^2) enters SBDF2's extrapolation explicitly).
    The points are independent (in parallel, see :func:`run_points`).
    """
    N_values = list(N_values)
    bs = [L * RHO0 / N for N in N_values]
    cols = {"links": list(N_values), "b": bs}
    scenes = [chain_scene(links=N, h=h, b=b, settings=replace(settings, dt=refinement_dt(b, dt_per_b)))
              for N, b in zip(N_values, bs)]
    labels = [f"L'={L:g} N={N} b={b:.4g}" for N, b in zip(N_values, bs)]
    _collect(cols, run_points(scenes, memo, executor=executor, max_workers=max_workers,
                              on_point=_reporter(progress, labels)))
    return {k: np.array(v, dtype=float) for k, v in cols.items()}
