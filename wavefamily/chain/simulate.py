"""Run one scene: build the model from the named terms, integrate, measure, stop when steady.

:func:`simulate` returns a frozen :class:`ChainResult` (always the same type); by default a run
that fails (no steady state within t_max, a bead at the wall singularity, a failed step) raises
:class:`wavefamily.SolverError` with the result attached.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, cast

if TYPE_CHECKING:  # type hints only
    from wavefamily._typing import Progress

import enum
import json
import math
import os
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from wavefamily.chain.integrators import INTEGRATORS, AdaptiveSBDF2, StepSizeTooSmall
from wavefamily.chain.model import ChainModel, ProjectionFailed, WallContact, build_model
from wavefamily.chain.observables import Alpha, Extent, Period, RcMid, Snapshots
from wavefamily.errors import SolverError
from wavefamily.scene import Scene, Steady

__all__ = ["simulate", "simulate_to_accuracy", "AccuracyResult", "ChainResult", "ChainStatus", "WindowStats", "CheckpointError", "model_of", "initial_state"]


class ChainStatus(enum.Enum):
    """Outcome of a run; ``.message`` says what happened and what to do."""

    STEADY = ("steady", "observables stationary to run.steady.rtol over two consecutive windows")
    FIXED_TIME = ("fixed_time", "ran to run.t_max (no steady-state criterion was requested)")
    NO_OSCILLATION = ("no_oscillation", "the chain came to rest (no period): it is probably shorter "
                      "than the critical length (L' ~ 3) or straightened by the flow; period is inf")
    PERIOD_UNRESOLVED = ("period_unresolved", "the middle tangent moves but a window holds fewer than "
                         "three periods: lengthen run.window")
    MAX_TIME = ("max_time", "not stationary within run.t_max: increase run.t_max, lengthen "
                "run.window or loosen run.steady.rtol")
    WALL_CONTACT = ("wall_contact", "a bead reached the singular plane of Eq. wallforce: reduce dt")
    OBSTACLE_CONTACT = ("obstacle_contact", "a bead reached an obstacle's core, where the repulsion is "
                        "singular, even with the step redone in substeps down to dt/64: reduce run.dt or "
                        "soften the repulsion (the scene's obstacle strength and exponent)")
    STEP_FAILED = ("step_failed", "the constraint projection failed: reduce run.dt")
    STEP_TOO_SMALL = ("step_too_small", "the error-controlled step fell below dt_min: loosen rtol/atol "
                      "or lower dt_min")
    DIVERGED = ("diverged", "the state became non-finite: reduce run.dt")
    BUDGET = ("budget", "stopped by the budget (max_seconds or max_steps) before the run ended; the "
              "result holds the last whole window; raise the budget, or pass checkpoint= to resume later")

    def __init__(self, code: str, message: str):
        self.code = code
        self.message = message

    @property
    def ok(self) -> bool:
        return self in (ChainStatus.STEADY, ChainStatus.FIXED_TIME, ChainStatus.NO_OSCILLATION)


@dataclass(frozen=True)
class WindowStats:
    """Statistics of one window (model units: lengths in b's units, times in the scene's)."""

    t_end: float
    Rc_mid: float | None
    Rc_mid_spread: float | None
    period: float | None
    period_err: float | None
    alpha: float | None
    moving: bool | None = None
    extent: list | None = None


@dataclass(frozen=True)
class ChainResult:
    """Result of :func:`simulate` (dimensionless values in the paper's units rho0, 1/omega0).

    Attributes
    ----------
    scene : Scene
        The scene that ran.
    status : ChainStatus
    Rc_mid, Rc_mid_err : float or None
        R_c' at the middle of the chain (last window mean) and its uncertainty (change between
        the last two windows, or the window's standard error); None if not requested.
    period, period_err : float or None
        P' = omega0 P of the middle tangent and its uncertainty.
    alpha, alpha_err : float or None
        <t_z> over the middle half of the chain.
    extent : ndarray, shape (d,), or None
        rms spread of each coordinate over the middle half of the beads (model length units).
    t_end : float
        Simulated time reached (scene units).
    steps, rhs_evaluations, newton_iterations : int
        Totals, substeps included.
    rescued_steps : int
        Implicit steps whose projection failed and that were redone as 4 (or 16, 64) substeps,
        restarting the multistep history (one first-order step each).  Non-zero only in violent
        transients at a large dt; if it grows in the steady state, reduce run.dt.  (Error-
        controlled runs reject such a step instead: ``rejected_steps``.)
    rejected_steps : int
        Error-controlled runs (``simulate(..., rtol=...)``): steps rejected by the error estimate
        or by a failed projection and retried smaller (``steps`` counts the accepted ones); 0 for
        a fixed step.
    dt_range : tuple (float, float) or None
        Error-controlled runs: the smallest and largest accepted step (scene time units).
    wall_time : float
        Seconds spent integrating.
    max_link_error : float
        max | |d_i|/b - 1 | over the window ends (link-length drift).
    windows : tuple[WindowStats, ...]
    snapshot_times : ndarray, shape (S,);  snapshots : ndarray, shape (S, N+1, d)
    final_state : ndarray, shape (N, d)
        Beads 1..N at t_end (start a continuation run from it).
    rho0, omega0 : float
        Units of the scene's filament.
    """

    scene: Scene
    status: ChainStatus
    Rc_mid: float | None
    Rc_mid_err: float | None
    period: float | None
    period_err: float | None
    alpha: float | None
    alpha_err: float | None
    extent: np.ndarray | None
    t_end: float
    steps: int
    rhs_evaluations: int
    newton_iterations: int
    rescued_steps: int
    wall_time: float
    max_link_error: float
    windows: tuple
    snapshot_times: np.ndarray = field(repr=False)
    snapshots: np.ndarray = field(repr=False)
    final_state: np.ndarray = field(repr=False)
    rho0: float = 0.0
    omega0: float = 0.0
    rejected_steps: int = 0
    dt_range: tuple | None = None

    @property
    def ok(self) -> bool:
        return self.status.ok

    def summary(self) -> dict:
        """JSON-able summary (no arrays except nothing): what `wavefamily simulate` writes."""
        return {
            "scene": self.scene.to_dict(), "status": self.status.code, "message": self.status.message,
            "Rc_mid": self.Rc_mid, "Rc_mid_err": self.Rc_mid_err, "period": self.period,
            "period_err": self.period_err, "alpha": self.alpha, "alpha_err": self.alpha_err,
            "extent": None if self.extent is None else self.extent.tolist(),
            "t_end": self.t_end, "steps": self.steps, "rhs_evaluations": self.rhs_evaluations,
            "newton_iterations": self.newton_iterations, "rescued_steps": self.rescued_steps,
            "wall_time": self.wall_time, "rejected_steps": self.rejected_steps,
            "dt_range": None if self.dt_range is None else list(self.dt_range),
            "max_link_error": self.max_link_error, "rho0": self.rho0, "omega0": self.omega0,
            "windows": [w.__dict__ for w in self.windows],
        }


def model_of(scene: Scene, kappa: float = 1.0) -> ChainModel:
    """The chain model with exactly the terms the scene names (obstacles only when it names them)."""
    if scene.obstacles or scene.obstacle_field is not None:
        from wavefamily.chain.obstacles import obstacle_model  # built only for an obstacle scene
        return obstacle_model(scene, kappa=kappa)
    f, e = scene.filament, scene.effects
    v_s = None if e.h is None else e.h * f.f_k / f.nu  # h = nu v_s / f_k (Eq. rescale)
    wall = None if e.wall is None else (e.wall.strength, e.wall.width)
    return build_model(links=f.links, b=f.b, C=f.C, f_k=f.f_k, nu=f.nu, dimension=e.dimension,
                       v_s=v_s, wall=wall, kappa=kappa, end_drag=f.end_drag)


def initial_state(scene: Scene) -> np.ndarray:
    """Beads 1..N of the scene's initial condition, shape (N, d); every link has length b.

    ``straight``: tangents (eps, 1) (2-D) or (eps_x, eps_y, 1) (3-D) normalised, with eps seeded
    Gaussian of rms ``amplitude``; with a wall eps_x >= 0 (start on the free side x >= 0).
    """
    f, e, ic = scene.filament, scene.effects, scene.initial
    rng = np.random.default_rng(ic.seed)
    d = e.dimension
    t = np.zeros((f.links, d))
    t[:, -1] = 1.0
    t[:, :-1] = ic.amplitude * rng.standard_normal((f.links, d - 1))
    if e.wall is not None:
        t[:, 0] = np.abs(t[:, 0])
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    return f.b * np.cumsum(t, axis=0)


def _observables(scene: Scene, n_snap: int) -> list:
    N, b, q = scene.filament.links, scene.filament.b, scene.observe.quantities
    obs = []
    if "Rc_mid" in q:
        obs.append(RcMid(N, b))
    if "period" in q:
        obs.append(Period(N, b))
    if "alpha" in q:
        obs.append(Alpha(N, b))
    if "extent" in q:
        obs.append(Extent(N))
    if "snapshots" in q:
        obs.append(Snapshots(n_snap))
    return obs


def _rel_change(a, b_):
    if a is None or b_ is None:
        return 0.0
    if math.isinf(a) and math.isinf(b_):
        return 0.0
    if not (math.isfinite(a) and math.isfinite(b_)):
        return math.inf
    return abs(a - b_) / max(abs(a), 1e-300)


def _stationary(w1: WindowStats, w0: WindowStats, rtol: float) -> bool:
    da = 0.0 if w1.alpha is None else abs(w1.alpha - w0.alpha)
    return _rel_change(w1.Rc_mid, w0.Rc_mid) <= rtol and _rel_change(w1.period, w0.period) <= rtol and da <= rtol


class CheckpointError(ValueError):
    """A checkpoint file is damaged, of another scene, or not a checkpoint; the message names the file."""


_CKPT_VERSION = 2


def _digest(meta_text: str, arrays: dict) -> str:
    import hashlib

    h = hashlib.sha256(meta_text.encode())
    for k in sorted(arrays):
        a = np.ascontiguousarray(arrays[k], dtype=float)
        h.update(k.encode() + str(a.shape).encode() + a.tobytes())
    return h.hexdigest()


def _save_checkpoint(path: Path, scene: Scene, t: float, state: dict, windows, counters, link_err, adaptive=None):
    arrays = {f"state_{k}": np.asarray(v, dtype=float) for k, v in state.items()
              if v is not None and k not in _ADAPTIVE_SCALARS}
    meta = {"version": _CKPT_VERSION, "scene": scene.to_dict(), "t": t, "windows": [w.__dict__ for w in windows],
            "counters": counters, "link_err": link_err}
    if adaptive is not None:  # the error-controlled step: its settings, step sizes and next step
        meta["adaptive"] = adaptive
    text = json.dumps(meta)
    tmp = path.with_name(path.name + ".tmp.npz")
    np.savez(tmp, meta=np.array(text), sha256=np.array(_digest(text, arrays)), **arrays)
    os.replace(tmp, path)  # atomic: a checkpoint is whole or absent


def _resumable_key(scene_dict: dict) -> dict:
    """The scene without run.t_max: a run may be resumed with a longer t_max."""
    d = json.loads(json.dumps(scene_dict))
    d["run"].pop("t_max", None)
    return d


_WINDOW_FIELDS = {f for f in WindowStats.__dataclass_fields__}
_STATE_KEYS = {"r", "lam", "r_old", "lam_old", "u_old", "d", "d_old", "r_older"}
_ADAPTIVE_SCALARS = ("t", "h", "h_old")


def _load_checkpoint(path: Path, scene: Scene, model: ChainModel):
    """Read and verify a checkpoint: every failure (not an npz, cut off, a checksum that does not
    match, wrong JSON types, arrays of the wrong shape or non-finite) raises CheckpointError
    naming the file; nothing unverified is ever resumed from."""
    import zipfile

    def bad(why):
        return CheckpointError(f"checkpoint {path} is unusable: {why}; delete it (the run restarts from t = 0) "
                               "or pass another checkpoint path")

    try:
        with np.load(path, allow_pickle=False) as z:
            files = set(z.files)
            if "meta" not in files or "sha256" not in files:
                raise bad(f"not a wavefamily checkpoint (entries {sorted(files)})")
            text = str(z["meta"])
            digest = str(z["sha256"])
            arrays = {k: np.array(z[k]) for k in files if k.startswith("state_")}
    except CheckpointError:
        raise
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile) as exc:
        raise bad(f"cannot be read as an npz archive ({type(exc).__name__}: {exc})") from None
    if _digest(text, arrays) != digest:
        raise bad("its checksum does not match its contents (edited or damaged)")
    try:
        meta = json.loads(text)
    except json.JSONDecodeError as exc:
        raise bad(f"its metadata is not JSON ({exc})") from None
    if not isinstance(meta, dict) or meta.get("version") != _CKPT_VERSION:
        raise bad(f"its metadata is not a version-{_CKPT_VERSION} record")
    try:
        ok_scene = _resumable_key(meta["scene"]) == _resumable_key(scene.to_dict())
    except (KeyError, TypeError, AttributeError):
        raise bad("its scene record is malformed") from None
    if not ok_scene:
        raise CheckpointError(f"checkpoint {path} belongs to another scene; delete it or choose another path")
    t, windows, counters, link_err = meta.get("t"), meta.get("windows"), meta.get("counters"), meta.get("link_err")
    num = (int, float)
    if not (isinstance(t, num) and math.isfinite(t) and t >= 0 and isinstance(link_err, num)
            and isinstance(windows, list) and all(isinstance(w, dict) and set(w) <= _WINDOW_FIELDS for w in windows)
            and isinstance(counters, dict)
            and all(isinstance(counters.get(k), int) and counters[k] >= 0
                    for k in ("steps", "rhs_evaluations", "newton_iterations"))):
        raise bad("its metadata has wrong types or values (t, windows, counters, link_err)")
    state = {k[len("state_"):]: v for k, v in arrays.items()}
    shape = (model.N, model.dimension)
    if "r" not in state or not set(state) <= _STATE_KEYS:
        raise bad(f"its state holds {sorted(state)}, not the integrator's")
    for k, v in state.items():
        want = (model.N,) if k.startswith("lam") else shape
        if v.shape != want or not np.all(np.isfinite(v)):
            raise bad(f"state {k} has shape {v.shape} (want {want}) or non-finite entries")
    if "r_old" not in state and "lam" in state and "lam_old" not in state:
        state["r_old"] = None
    try:
        windows = [WindowStats(**w) for w in windows]
    except TypeError:
        raise bad("its window records miss fields") from None
    return meta, state, windows


def _integrator_for(model, name: str, dt: float):
    """``INTEGRATORS[name](model, dt)``, or for a model with obstacles the linearly implicit
    repulsion (:func:`wavefamily.chain.obstacles.integrator_for`; imported here, since obstacles
    imports the orbit code that imports this module)."""
    from wavefamily.chain.obstacles import integrator_for

    return integrator_for(model, name, dt)


def simulate(scene: Scene, *, initial: np.ndarray | None = None, checkpoint: str | os.PathLike | None = None,
             progress: Progress = None, max_seconds: float | None = None, max_steps: int | None = None,
             raise_on_failure: bool = True, rtol: float | None = None, atol: float | None = None,
             dt_max: float | None = None, dt_min: float = 1e-7, dt_initial: float = 1e-3) -> ChainResult:
    """Run a scene until its observables are steady (or t_max).

    With ``rtol`` the step is error-controlled (:class:`wavefamily.chain.integrators.AdaptiveSBDF2`:
    variable-step SBDF2, embedded local error estimate, Hairer-Wanner controller): the scene's
    ``run.dt`` is then not used, the observables are still sampled every ``run.sample_dt`` (by
    the step's quadratic dense output), and windows end on a step.

    Parameters
    ----------
    scene : Scene
    initial : ndarray, shape (N, d), optional
        Start from this state (e.g. the previous point's ``final_state`` in a hysteresis sweep)
        instead of the scene's initial condition; it must have |d_i| = b (it is projected).
    checkpoint : path, optional
        Save the full integrator state there (atomically, with a checksum) after every window,
        and resume from it if it exists and belongs to the same scene (``run.t_max`` may differ: a
        run can be extended).  A damaged checkpoint (not an npz, cut off, edited, wrong types or
        shapes) raises :class:`CheckpointError` naming the file; it is never resumed from.
        Snapshots taken before the checkpoint are not kept.
    progress : callable(str), "stderr" or None
        Called after every window with a one-line report (simulated time, values, time left), and
        every 10 s of wall time within a long window.
    max_seconds : float, optional
        Wall-time budget; when spent the run stops with status ``budget`` (the last whole window's
        values are reported; with ``checkpoint`` it can be resumed).
    max_steps : int, optional
        Step budget (steps of the integrator, rescue substeps not counted); default: the scene's
        own t_max / dt, which validation caps at ``wavefamily.scene.MAX_STEPS``.
    raise_on_failure : bool
        Raise :class:`SolverError` (result attached) unless ``result.ok``.
    rtol, atol : float, optional
        Default: the scene's ``run.rtol`` / ``run.atol`` (each keyword overrides its key).
        Error-controlled step: the local error of every step, estimated per coordinate, is kept
        below ``atol + rtol |r|`` in the rms norm (lengths in the scene's units; atol defaults to
        rtol * b).  Needs ``run.integrator = "sbdf2"``.  What a tolerance buys in the steady
        observables is measured in docs/performance.md ("What accuracy costs").  A checkpoint
        of such a run resumes only with the same rtol, atol, dt_max and dt_min.
    dt_max, dt_min, dt_initial : float
        Bounds of the error-controlled step (dt_max default 0.5) and its first (IMEX Euler) step.

    Returns
    -------
    ChainResult
    """
    from wavefamily import _validate as V

    if not isinstance(scene, Scene):
        raise V.ValidationError("scene", scene, "a wavefamily.Scene (e.g. wf.paper_scene() or Scene.from_toml(path))")
    if max_seconds is not None:
        max_seconds = V.real("max_seconds", max_seconds, 0.0, lo_open=True)
    if max_steps is not None:
        max_steps = V.integer("max_steps", max_steps, 1)
    V.boolean("raise_on_failure", raise_on_failure)
    if checkpoint is not None and not isinstance(checkpoint, (str, os.PathLike)):
        raise V.ValidationError("checkpoint", checkpoint, "a path (str or os.PathLike) or None")
    if progress == "stderr":
        import sys

        progress = (lambda line: print(line, file=sys.stderr, flush=True))
    elif progress is not None and not callable(progress):
        raise V.ValidationError("progress", progress, 'a callable taking one string, "stderr" or None')
    model = model_of(scene)
    run = scene.run
    # the scene's [run] rtol / atol, each overridden by the keyword of the same name
    rtol = run.rtol if rtol is None else rtol
    atol = run.atol if atol is None else atol
    adaptive = rtol is not None
    integrator: Any  # AdaptiveSBDF2 or one of INTEGRATORS (their counters differ)
    if adaptive:
        if run.integrator != "sbdf2":
            raise V.ValidationError("scene.run.integrator", run.integrator,
                                    '"sbdf2" (the error-controlled step is variable-step SBDF2)')
        integrator = AdaptiveSBDF2(model, cast(float, rtol), atol, dt_initial=dt_initial, dt_min=dt_min,
                                   dt_max=0.5 if dt_max is None else dt_max)
        settings = {"rtol": integrator.rtol, "atol": integrator.atol, "dt_max": integrator.dt_max,
                    "dt_min": integrator.dt_min}
        if max_steps is None:
            from wavefamily.scene import MAX_STEPS

            max_steps = MAX_STEPS
    else:
        for name, v in (("atol", atol), ("dt_max", dt_max)):
            if v is not None:
                raise V.ValidationError(name, v, "None unless rtol is given (the error-controlled step)")
        # INTEGRATORS[run.integrator](model, run.dt), or with obstacles the linearly implicit
        # repulsion (docs/chaos.md); RK4 checks its stability limit here
        integrator = _integrator_for(model, run.integrator, run.dt)
    per_sample = int(round(run.sample_dt / run.dt))
    window_t = run.window
    samples_per_window = int(round(window_t / run.sample_dt))
    n_windows_max = int(math.floor(run.t_max / (samples_per_window * run.sample_dt) + 1e-9))
    obs = _observables(scene, max(1, int(round(scene.observe.snapshot_dt / run.sample_dt))))
    snaps = next((o for o in obs if isinstance(o, Snapshots)), None)
    measured = [o for o in obs if not isinstance(o, Snapshots)]

    windows: list[WindowStats] = []
    link_err = 0.0
    t = 0.0
    ckpt = Path(checkpoint) if checkpoint is not None else None
    if ckpt is not None and ckpt.exists():
        meta, state, windows = _load_checkpoint(ckpt, scene, model)
        t = meta["t"]
        saved = meta.get("adaptive")
        if adaptive:
            if not isinstance(saved, dict) or saved.get("settings") != settings:
                raise CheckpointError(f"checkpoint {ckpt} was written by a run with other step settings "
                                      f"({'a fixed step' if saved is None else saved.get('settings')}; this run: "
                                      f"{settings}); delete it or choose another path")
            try:
                state.update(t=float(saved["t"]), h=None if saved["h"] is None else float(saved["h"]),
                             h_old=None if saved["h_old"] is None else float(saved["h_old"]))
                state.setdefault("r_older", None)
                integrator.dt = float(saved["dt_next"])
                integrator.n_rejected = int(saved["rejected"])
                integrator.dt_used = [float(x) for x in saved["dt_used"]]
            except (KeyError, TypeError, ValueError):
                raise CheckpointError(f"checkpoint {ckpt} is unusable: its step-size record is malformed; "
                                      "delete it") from None
            integrator.n_steps = meta["counters"]["steps"]
            integrator._var.update(steps=meta["counters"].get("attempts", 0),
                                   rhs=meta["counters"]["rhs_evaluations"],
                                   newton=meta["counters"]["newton_iterations"])
        else:
            if saved is not None:
                raise CheckpointError(f"checkpoint {ckpt} was written by an error-controlled run (rtol = "
                                      f"{saved.get('settings', {}).get('rtol')}); pass the same rtol, or delete it")
            integrator.n_steps, integrator.n_rhs, integrator.n_newton = (
                meta["counters"]["steps"], meta["counters"]["rhs_evaluations"], meta["counters"]["newton_iterations"])
        link_err = meta["link_err"]
    else:
        if initial is not None:
            r0 = V.array_real("initial", initial, shape=(model.N, model.dimension))
            r0, _, _ = model.project(r0, model.links(r0), 1.0)
        else:
            r0 = initial_state(scene)
        state = None
    steps_at_start = integrator.n_steps
    # the rows of the state the observables read, buffered per sample without Python work per
    # observable; each observable reduces its rows once per window (observables.take)
    rows = np.array(sorted({i for o in measured for i in o.rows}), dtype=np.intp)
    where = {int(i): n for n, i in enumerate(rows)}
    positions = [np.array([where[i] for i in o.rows], dtype=np.intp) for o in measured]
    buf = np.empty((samples_per_window, rows.size, model.dimension))
    times = np.empty(samples_per_window)
    budget = V.Budget(max_units=max_steps, max_seconds=max_seconds, unit="steps",
                      progress=None if progress is None else (lambda m: progress(f"{scene.name}: {m.strip()}")),
                      progress_every=10.0).start()

    status = None
    if run.steady is not None and len(windows) >= 2 and _stationary(windows[-1], windows[-2], run.steady.rtol):
        status = ChainStatus.STEADY  # a checkpoint of a finished run: nothing left to do
    substeppers = {}
    rescued = [0]

    def adaptive_meta():
        return {"settings": settings, "t": state["t"], "h": state["h"], "h_old": state["h_old"],
                "dt_next": integrator.dt, "rejected": integrator.n_rejected,
                "dt_used": [x if math.isfinite(x) else 1e300 for x in integrator.dt_used]}

    def advance(integ, st, depth=0):
        """One step; if an implicit step's projection fails (e.g. the violent buckling of the
        straight start, growth rate ~ T^2 / (4 C nu) ~ 170 at N = 64), redo it as 4 substeps
        (recursively, down to dt / 64) and restart the multistep history from the result."""
        try:
            return integ.step(st)
        except ProjectionFailed:
            if integ.explicit or depth >= 3:
                raise
        sub_dt = integ.dt / 4
        sub = substeppers.get(sub_dt) or substeppers.setdefault(sub_dt, _integrator_for(model, run.integrator, sub_dt))
        s = sub.start(st["r"], st["lam"])
        for _ in range(4):
            s = advance(sub, s, depth + 1)
        rescued[0] += 1
        integ.n_steps += 1
        return integ.start(s["r"], s["lam"])

    t0 = time.perf_counter()
    sample_index = int(round(t / run.sample_dt))
    try:
        if state is None:
            state = {"r": r0}  # what the result shows if the start itself fails
            state = integrator.start(r0)
        while len(windows) < n_windows_max and status is None:
            k = 0
            t_window = (sample_index + samples_per_window) * run.sample_dt
            compiled = adaptive and snaps is None and integrator.can_sample(state)
            if compiled:  # the steps and the dense output of up to 64 samples per C call (the loop below, compiled)
                while k < samples_per_window:
                    n_s = min(samples_per_window - k, 64)
                    state, n_adv, done = integrator.sample(state, sample_index + 1, run.sample_dt, n_s, t_window,
                                                           1e-9 * run.sample_dt, k + n_s == samples_per_window,
                                                           rows, buf[k:k + n_s])
                    budget.tick(n_adv)
                    times[k:k + done] = (sample_index + 1 + np.arange(done)) * run.sample_dt
                    sample_index += done
                    k += done
                t = sample_index * run.sample_dt
                k -= 1  # the last sample's index, as the loop below leaves it
            elif (not adaptive and snaps is None and getattr(integrator, "can_run", None) is not None
                  and integrator.can_run(state)):
                # the fixed compiled step: per_sample steps and the sampled rows of up to 64 samples per
                # C call (the same steps as the loop below, to the bit); a failed step is redone here
                # by `advance` (numpy, rescue substeps), and that sample taken here
                compiled = True
                while k < samples_per_window:
                    n_s = min(samples_per_window - k, 64)
                    if budget.max_units is not None:  # (the step budget stays exact to a sample)
                        n_s = max(1, min(n_s, (budget.max_units - budget.used) // per_sample))
                    state, done, partial = integrator.run_samples(state, n_s, per_sample, rows, buf[k:k + n_s])
                    budget.tick(done * per_sample)
                    times[k:k + done] = (sample_index + 1 + np.arange(done)) * run.sample_dt
                    sample_index += done
                    k += done
                    if done < n_s:
                        for _ in range(per_sample - partial):
                            state = advance(integrator, state)
                        budget.tick(per_sample)
                        sample_index += 1
                        r = state["r"]
                        if not math.isfinite(float(r.sum())):
                            status = ChainStatus.DIVERGED
                            break
                        np.take(r, rows, axis=0, out=buf[k])
                        times[k] = sample_index * run.sample_dt
                        k += 1
                t = sample_index * run.sample_dt
                k -= 1
            for k in range(0 if compiled else samples_per_window):  # (an empty range leaves k as it is)
                if adaptive:  # steps to (or past) the sample, never past the window's end
                    t_next = (sample_index + 1) * run.sample_dt
                    while state["t"] < t_next - 1e-9 * run.sample_dt:
                        state, n_adv = integrator.advance(state, t_next, t_window, 1e-9 * run.sample_dt)
                        budget.tick(n_adv)
                    sample_index += 1
                    t = t_next
                    if k == samples_per_window - 1:
                        state["t"] = t  # the window ends on a step (t_stop), up to rounding
                    r = state["r"]
                    if not math.isfinite(float(r.sum())):
                        status = ChainStatus.DIVERGED
                        break
                    buf[k] = integrator.dense(state, t, rows)
                    times[k] = t
                    if snaps is not None:
                        snaps.sample(integrator.dense(state, t), t)
                    continue
                for _ in range(per_sample):
                    state = advance(integrator, state)
                budget.tick(per_sample)
                sample_index += 1
                t = sample_index * run.sample_dt
                r = state["r"]
                if not math.isfinite(float(r.sum())):
                    status = ChainStatus.DIVERGED
                    break
                np.take(r, rows, axis=0, out=buf[k])  # one copy per sample; reduced per window
                times[k] = t
                if snaps is not None:
                    snaps.sample(r, t)
            if status is not None:
                break
            for o, pos in zip(measured, positions):
                o.take(times[:k + 1], buf[:k + 1, pos])
            link_err = max(link_err, model.link_error(state["r"]))  # drift, checked once per window
            # the period first: its whole-period span is where the other means are taken
            stats = {}
            for o in sorted(measured, key=lambda o: not isinstance(o, Period)):
                stats.update(o.window(stats.get("span")))
            w = WindowStats(t_end=t, Rc_mid=stats.get("Rc_mid"), Rc_mid_spread=stats.get("Rc_mid_spread"),
                            period=stats.get("period"), period_err=stats.get("period_err"), alpha=stats.get("alpha"),
                            moving=stats.get("moving"), extent=stats.get("extent"))
            windows.append(w)
            if ckpt is not None:
                _save_checkpoint(ckpt, scene, t, state, windows, integrator.counters(), link_err,
                                 adaptive_meta() if adaptive else None)
            if progress is not None:
                elapsed = time.perf_counter() - t0
                left = (n_windows_max - len(windows)) * elapsed / max(1, len(windows))
                progress(f"{scene.name}: t = {t:.6g}/{run.t_max:g}, Rc = {w.Rc_mid}, P = {w.period}, "
                         f"alpha = {w.alpha} ({elapsed:.1f} s, at most {left:.0f} s left)")
            if run.steady is not None and len(windows) >= 2 and _stationary(w, windows[-2], run.steady.rtol):
                status = ChainStatus.STEADY
    except V.BudgetExceeded:
        status = ChainStatus.BUDGET
    except WallContact as exc:
        from wavefamily.chain.obstacles import ObstacleContact  # (obstacles imports this module's importers)

        status = ChainStatus.OBSTACLE_CONTACT if isinstance(exc, ObstacleContact) else ChainStatus.WALL_CONTACT
    except ProjectionFailed:
        status = ChainStatus.STEP_FAILED
    except StepSizeTooSmall:
        status = ChainStatus.STEP_TOO_SMALL
    except FloatingPointError:
        status = ChainStatus.DIVERGED
    wall_time = time.perf_counter() - t0
    if status is None:
        status = ChainStatus.FIXED_TIME if run.steady is None else ChainStatus.MAX_TIME
    last = windows[-1] if windows else None
    if status.ok and last is not None and last.period is not None and math.isinf(last.period):
        status = ChainStatus.PERIOD_UNRESOLVED if last.moving else ChainStatus.NO_OSCILLATION

    rho0, omega0 = model.rho0, model.omega0
    Rc = Rc_err = P = P_err = al = al_err = None
    if last is not None:
        prev = windows[-2] if len(windows) >= 2 else None
        if last.Rc_mid is not None:
            Rc = last.Rc_mid / rho0
            change = abs(last.Rc_mid - prev.Rc_mid) if prev is not None and math.isfinite(last.Rc_mid) else math.inf
            Rc_err = (change if math.isfinite(last.Rc_mid) else math.inf) / rho0
        if last.period is not None:
            P = last.period * omega0
            change = abs(last.period - prev.period) if prev is not None and math.isfinite(last.period) else 0.0
            P_err = (max(last.period_err, change) if math.isfinite(last.period) else math.inf) * omega0
        if last.alpha is not None:
            al = last.alpha
            al_err = abs(last.alpha - prev.alpha) if prev is not None else math.inf
    d = model.dimension
    if adaptive:
        c = integrator.counters()
        counts = {"steps": c["steps"], "rhs_evaluations": c["rhs_evaluations"],
                  "newton_iterations": c["newton_iterations"], "rejected_steps": c["rejected_steps"],
                  "dt_range": None if integrator.n_steps == 0 else tuple(integrator.dt_used)}
    else:
        counts = {"steps": integrator.n_steps + sum(x.n_steps for x in substeppers.values()),
                  "rhs_evaluations": integrator.n_rhs + sum(x.n_rhs for x in substeppers.values()),
                  "newton_iterations": integrator.n_newton + sum(x.n_newton for x in substeppers.values())}
    result = ChainResult(
        scene=scene, status=status, Rc_mid=Rc, Rc_mid_err=Rc_err, period=P, period_err=P_err,
        alpha=al, alpha_err=al_err, extent=None if last is None or last.extent is None else np.array(last.extent),
        t_end=t, **counts,
        rescued_steps=rescued[0], wall_time=wall_time, max_link_error=link_err,
        windows=tuple(windows),
        snapshot_times=np.array(snaps.times if snaps else []),
        snapshots=np.array(snaps.frames) if snaps and snaps.frames else np.zeros((0, model.N + 1, d)),
        final_state=np.array(state["r"]), rho0=rho0, omega0=omega0)
    if raise_on_failure and not result.ok:
        raise SolverError(f"simulate({scene.name!r}): {status.code}: {status.message}", result)
    return result


@dataclass(frozen=True)
class AccuracyResult:
    """Result of :func:`simulate_to_accuracy`.

    Attributes
    ----------
    result : ChainResult
        The run at the finest step (its values are the ones to use).
    error : float
        Estimated step error of that run: max over Rc_mid and period of the relative error, and of
        alpha's absolute error, from the O(dt^2) model fitted to the last two runs.
    rtol : float
        The accuracy asked for.
    dts : tuple of float
        The steps tried, in order.
    values : tuple of dict
        Rc_mid, period, alpha of each run.
    steps : int
        Steps of all runs together (the cost).
    ok : bool
        error <= rtol and the last run steady.
    """

    result: ChainResult
    error: float
    rtol: float
    dts: tuple
    values: tuple
    steps: int
    ok: bool


def _obs(res):
    return {"Rc_mid": res.Rc_mid, "period": res.period, "alpha": res.alpha}


def _err_model(v1, v2, dt1, dt2):
    """c of err = c dt^2 for each observable from two runs (relative for Rc, P; absolute for alpha)."""
    out = {}
    for q in ("Rc_mid", "period", "alpha"):
        if v1[q] is None or v2[q] is None or not (math.isfinite(v1[q]) and math.isfinite(v2[q])):
            continue
        diff = abs(v1[q] - v2[q]) / (1.0 if q == "alpha" else abs(v2[q]))
        out[q] = diff / abs(dt1**2 - dt2**2)
    return out


def simulate_to_accuracy(scene: Scene, rtol: float, *, dt_max: float = 0.1, max_runs: int = 6,
                         steady_rtol: float | None = None, max_seconds: float | None = None,
                         progress=None) -> AccuracyResult:
    """Run ``scene`` to its steady state with the step chosen for an accuracy, not given as a dt.

    The step error of the steady observables (Rc_mid, P' relative; alpha absolute) of SBDF2 (or
    IMEX Euler) is controlled a posteriori by step halving on the observables: the scene runs to
    its steady state at ``dt_max``, then from that state at dt_max / 2; the two values fit the
    error model err(dt) = c dt^p (p = the integrator's order), which gives the step that meets
    ``0.7 rtol``; each further run starts from the previous steady state, and the fit is redone
    from the last two runs until the estimated error of the last run is <= ``rtol``.

    Parameters
    ----------
    scene : Scene
        Its run.dt, run.rtol / run.atol and run.steady are ignored: each run stops when two windows agree to
        ``steady_rtol`` (default rtol / 4, so that the stopping rule does not mask the step error;
        a wave whose windows scatter more than that, e.g. a planar wave's Rc at h > 0, ends
        not steady and ``ok`` is False).
    rtol : float
        Accuracy asked for, in (0, 0.1].
    dt_max : float
        First (largest) step.
    max_runs, max_seconds : budget (runs, total wall time).

    Returns
    -------
    AccuracyResult (``ok`` says whether the estimate met rtol within the budget; no exception).
    """
    from wavefamily import _validate as V

    rtol = V.real("rtol", rtol, 0.0, 0.1, lo_open=True)
    dt_max = V.real("dt_max", dt_max, 0.0, lo_open=True)
    max_runs = V.integer("max_runs", max_runs, 2, 50)
    steady_rtol = rtol / 4.0 if steady_rtol is None else V.real("steady_rtol", steady_rtol, 0.0, 0.1, lo_open=True)
    if scene.run.integrator == "rk4":
        raise V.ValidationError("scene.run.integrator", "rk4", "an implicit integrator (sbdf2 or imex_euler): "
                                "RK4's step is bounded by stability, not accuracy")
    order = INTEGRATORS[scene.run.integrator].order
    t0 = time.perf_counter()

    def run_at(dt, initial):
        sample = scene.run.sample_dt if scene.run.sample_dt >= dt else dt
        sample = dt * max(1, round(sample / dt))
        window = max(scene.run.window, 20 * sample)
        sc = scene.with_(run=replace(scene.run, dt=dt, sample_dt=sample, window=window,
                                     steady=Steady(rtol=steady_rtol), rtol=None, atol=None))
        left = None if max_seconds is None else max(1e-3, max_seconds - (time.perf_counter() - t0))
        return simulate(sc, initial=initial, max_seconds=left, raise_on_failure=False)

    dts, vals, results = [], [], []
    dt, initial, error = dt_max, None, math.inf
    if dt < scene.run.sample_dt:
        dt = scene.run.sample_dt / math.ceil(scene.run.sample_dt / dt - 1e-9)
    for k in range(max_runs):
        res = run_at(dt, initial)
        results.append(res)
        dts.append(dt)
        vals.append(_obs(res))
        if progress is not None:
            progress(f"{scene.name}: dt = {dt:.4g}: {res.status.code} Rc' = {res.Rc_mid} P' = {res.period}")
        if not res.ok or res.status is not ChainStatus.STEADY:
            break
        initial = res.final_state
        if k == 0:
            dt = dt / 2.0
            continue
        c = _err_model(vals[-2], vals[-1], dts[-2] ** (order / 2), dts[-1] ** (order / 2))
        if not c:
            break
        error = max(cq * dts[-1] ** order for cq in c.values())
        if error <= rtol:
            break
        cmax = max(c.values())
        dt = min(dts[-1] / 1.5, (0.7 * rtol / cmax) ** (1.0 / order))  # at least a 1.5x smaller step
        dt = max(dt, dts[-1] / 8.0)
        if dt < scene.run.sample_dt:  # a whole fraction of the sampling step: samples stay where they were
            dt = scene.run.sample_dt / math.ceil(scene.run.sample_dt / dt - 1e-9)
    last = results[-1]
    ok = bool(error <= rtol and last.status is ChainStatus.STEADY)
    return AccuracyResult(result=last, error=error, rtol=rtol, dts=tuple(dts), values=tuple(vals),
                          steps=sum(r.steps for r in results), ok=ok)
