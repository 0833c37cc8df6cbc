"""Lyapunov exponents by tangent propagation and QR re-orthonormalisation (the standard method).

For a flow map phi^tau (a :class:`wavefamily.orbits.FlowSystem`: an ODE by fixed-step RK4, or
the bead chain of a scene as M steps of its own integrator, :class:`wavefamily.orbits.ChainSystem`)
the k largest exponents are

    lambda_i = lim (1 / (n tau)) sum_{j=1}^{n} log |R^{(j)}_{ii}|,    D phi^tau(x_{j-1}) Q_{j-1} = Q_j R^{(j)}

(Benettin, Galgani, Giorgilli & Strelcyn 1980; Shimada & Nagashima 1979): k orthonormal tangent
vectors Q (shape (n, k)) are carried by the linearised flow and re-orthonormalised by a QR
factorisation every tau.  The linearised flow is *not* a second integrator: D phi^tau(x) v is the
forward finite difference (phi^tau(x + h v) - phi^tau(x)) / h of the same flow map, with
h = fd_eps max(1, |x|) as in the shooting core (``wavefamily.orbits.core``).  For the chain this
respects the link constraints automatically: every step ends with the projection onto
|d_i| = b, so the map's image lies on the constraint manifold and a perturbation off it is mapped
back onto it (its multiplier is 0); the tangent vectors after the first interval lie in the
tangent space of the manifold and the exponents are those of the constrained dynamics
(Eq. microtubule discretised).

Error bars: the time after the transient is cut into ``n_blocks`` equal blocks; the exponent of
each block is its own average of log |R_ii| / tau, the estimate is their mean (= the overall
average) and its error is the standard error std(blocks) / sqrt(n_blocks).  The running averages
(after each re-orthonormalisation) are kept for a convergence plot.  For a zero exponent of a
symmetry (time translation, rotation) the growth along the direction is bounded, so the
estimate is O(1 / t) and lies inside its error bar.

Units: for a scene the exponents are given in units of omega0 (the paper's rate, Eq. scaling:
``exponents`` = lambda / omega0, ``rates`` = lambda in simulation units); times (t_transient,
t_max, tau) are in the scene's simulation units, like ``run.t_max``.  For a FlowSystem omega0 = 1.
"""

from __future__ import annotations

import enum
import math
import time
from dataclasses import dataclass, field

import numpy as np

from wavefamily._validate import Budget, BudgetExceeded, ValidationError, array_real, boolean, integer, real
from wavefamily.errors import SolverError
from wavefamily.orbits.core import FlowFailed, FlowSystem

__all__ = ["lyapunov", "LyapunovResult", "LyapunovStatus", "chain_flow"]


class LyapunovStatus(enum.Enum):
    """Outcome of :func:`lyapunov`; ``.message`` says what happened and what to do."""

    DONE = ("done", "ran to t_max; exponents are block averages with standard errors", True)
    BUDGET = ("budget", "the budget (max_seconds or max_flow_maps) ran out before t_max: the exponents are "
              "those of the time reached (fewer blocks, larger error bars); raise the budget", False)
    FLOW_FAILED = ("flow_failed", "the flow map failed (an integrator step failed, a bead reached an "
                   "obstacle's core or the wall, or the state became non-finite); the exponents are those "
                   "of the time reached; reduce run.dt or move the obstacle", False)
    REDUCED = ("reduced", "ran to t_max, but steps of the measured part were refused at an obstacle (contact or a "
               "failed projection) and redone as substeps (info['reduced_steps_measured']): the flow map is not "
               "smooth across such a step, so a finite-difference tangent through it may be off; the exponents "
               "are kept, check them at a smaller run.dt", True)
    DEGENERATE = ("degenerate", "a tangent vector collapsed (|R_ii| = 0): k is larger than the dimension "
                  "of the dynamics (e.g. the chain's constraint manifold) or fd_eps is too small", False)

    def __init__(self, code, message, ok):
        self.code, self.message, self.ok = code, message, ok


@dataclass(frozen=True)
class LyapunovResult:
    """Result of :func:`lyapunov`.

    Attributes
    ----------
    exponents : ndarray, shape (k,)
        The k largest exponents, largest first (units of omega0 for a scene; 1/time otherwise).
    errors : ndarray, shape (k,)
        Standard errors of the block means (same units).
    block_exponents : ndarray, shape (n_blocks_done, k)
    times : ndarray, shape (m,)
        Time since the end of the transient at each re-orthonormalisation (simulation units).
    running : ndarray, shape (m, k)
        Running averages (the estimates after each interval; same units as ``exponents``).
    rates : ndarray, shape (k,)
        exponents * omega0 (per simulation time unit).
    omega0 : float
    tau : float
        Re-orthonormalisation interval (simulation time units).
    t_transient, t_measured : float
        Transient discarded; time averaged over.
    flow_maps : int
        Flow-map evaluations (each over tau): (k + 1) per interval, +1 per transient interval.
    seconds : float
    status : LyapunovStatus
    state : ndarray
        The system's physical state at the end (for a scene: bead positions, shape (N, d)).
    vector : ndarray, shape (n,)
        The full state vector at the end (to continue from).
    info : dict
        For a scene: scene, integrator, dt, steps_per_interval, N, dimension, t_align; with
        obstacles ``reduced_steps`` (steps refused at a core and redone as substeps, all of the run)
        and ``reduced_steps_measured`` (those while the tangent vectors were carried: status
        ``reduced`` if any); after a failure ``failure`` (the flow map's message).
    """

    exponents: np.ndarray
    errors: np.ndarray
    block_exponents: np.ndarray
    times: np.ndarray = field(repr=False)
    running: np.ndarray = field(repr=False)
    rates: np.ndarray = field(repr=False)
    omega0: float
    tau: float
    t_transient: float
    t_measured: float
    flow_maps: int
    seconds: float
    status: LyapunovStatus
    state: np.ndarray = field(repr=False)
    vector: np.ndarray = field(repr=False)
    info: dict = field(default_factory=dict, repr=False)

    @property
    def ok(self) -> bool:
        return self.status.ok

    @property
    def lambda_max(self) -> float:
        return float(self.exponents[0])

    @property
    def lambda_max_err(self) -> float:
        return float(self.errors[0])

    def kaplan_yorke(self) -> float:
        """Kaplan-Yorke dimension j + sum_{i<=j} lambda_i / |lambda_{j+1}| from the k exponents
        (nan if the partial sums stay positive through all k: more exponents are needed)."""
        lam = np.asarray(self.exponents)
        c = np.cumsum(lam)
        if c[0] < 0:
            return 0.0
        j = int(np.max(np.nonzero(c >= 0)[0])) + 1
        if j >= lam.size:
            return math.nan
        return j + c[j - 1] / abs(lam[j])

    def summary(self) -> dict:
        return {"status": self.status.code, "exponents": self.exponents.tolist(), "errors": self.errors.tolist(),
                "omega0": self.omega0, "tau": self.tau, "t_transient": self.t_transient,
                "t_measured": self.t_measured, "flow_maps": self.flow_maps, "seconds": self.seconds,
                "n_blocks": int(self.block_exponents.shape[0]), **{k: v for k, v in self.info.items()
                                                                   if isinstance(v, (int, float, str, bool))}}


def chain_system(scene, steps: int, integrator: str | None = None, treatment: str = "implicit",
                 kernel: str | None = None):
    """The flow map of ``scene``'s chain over ``steps`` steps: :class:`ChainSystem`, or, when the scene
    names obstacles, :class:`wavefamily.chain.obstacles.ObstacleChainSystem` (contact-checked steps;
    ``treatment`` of the repulsion: "implicit" (linearly implicit, the default) or "explicit").
    ``kernel`` (plain chains only): the SBDF2 step's kernel, as :class:`ChainSystem` (None: the
    environment variable WAVEFAMILY_CHAIN_KERNEL, else numpy)."""
    fd = getattr(scene, "obstacle_field", None)
    if getattr(scene, "obstacles", None) or (fd is not None and fd.lattice is not None):
        from wavefamily.chain.obstacles import ObstacleChainSystem

        return ObstacleChainSystem(scene, steps, integrator, treatment=treatment)
    from wavefamily.orbits.chain import ChainSystem

    return ChainSystem(scene, steps, integrator, kernel=kernel)


_NO_ROWS = np.empty(0, dtype=np.int64)


def chain_flow(system, x, T):
    """phi^T(x) of ``system`` (shape (n,) -> (n,)): for a plain :class:`wavefamily.orbits.ChainSystem`
    whose SBDF2 step is compiled, its M steps in **one** C call (the compiled sampling loop,
    :meth:`wavefamily.chain.integrators.SBDF2.run_samples`, one sample of M steps, no rows sampled),
    else ``system.flow(x, T)``.

    Why (issue 14): :meth:`ChainSystem.flow` calls the compiled step once per step from Python, and at
    64 links the ctypes call with its ~40 converted arguments and the copies in and out of every step
    cost about twice the step's arithmetic; the loop runs the very same C step (``sbdf2_step``) on the
    same state, so ``chain_flow`` equals ``system.flow`` **to the bit** (tests/test_lyapunov_fast.py).
    A step that fails in C (projection, wall) is redone, with the steps after it, by ``system``'s own
    per-step path (the numpy step raises its error, turned into :class:`FlowFailed` as ``flow`` does)."""
    from wavefamily.orbits.chain import ChainSystem

    if type(system) is not ChainSystem or system.integrator != "sbdf2" or system.kernel != "c":
        return system.flow(x, T)
    if not (T > 0 and math.isfinite(T)):
        raise FlowFailed(f"shooting time T = {T!r} is not positive")
    integ = system._stepper(T / system.steps)
    state = system.unpack(np.asarray(x, dtype=float))
    if not integ.can_run(state):
        return system.flow(x, T)
    new, done, partial = integ.run_samples(state, 1, system.steps, _NO_ROWS, np.empty((1, 0, system.d)))
    if done < 1:  # step `partial` failed in C: it and the rest per step (numpy redoes it, raises or rescues)
        from wavefamily.chain.model import ProjectionFailed, WallContact

        try:
            for _ in range(system.steps - partial):
                new = integ.step(new)
        except (ProjectionFailed, WallContact) as exc:
            raise FlowFailed(str(exc)) from None
    y = system.pack(new)
    if not np.all(np.isfinite(y)):
        raise FlowFailed("the chain state became non-finite")
    return y


def start_vector(system, scene, r0, t_settle: float = 10.0):
    """The packed state of ``system`` (a chain system of ``scene``) from bead positions r0.

    ``system.start_vector(r0, run.dt)`` (20 steps at run.dt); if that fails (the violent buckling
    of a straight start at a large dt, where simulate's own steps are rescued by substeps), the
    start is first integrated for ``t_settle`` at run.dt / 8 and then packed."""
    from wavefamily.chain.model import ProjectionFailed, WallContact

    dt = scene.run.dt
    try:
        try:
            return system.start_vector(r0, dt)
        except FlowFailed:
            fine = chain_system(scene, max(1, int(round(8 * t_settle / dt))), system.integrator,
                                getattr(system, "treatment", "implicit"), getattr(system, "kernel", None))
            x = fine.flow(fine.start_vector(r0, dt / 8), t_settle)
            return system.start_vector(fine.physical(x), dt)
    except (ProjectionFailed, WallContact) as exc:  # e.g. a start with a bead inside an obstacle's core
        raise FlowFailed(str(exc)) from None


def lyapunov(system_or_scene, k: int = 1, *, t_transient: float, t_max: float, tau: float | None = None,
             n_blocks: int = 10, start=None, seed: int = 0, fd_eps: float = 1e-7, integrator: str | None = None,
             vectorized: bool = False, max_seconds: float | None = None, max_flow_maps: int | None = None,
             progress=None, raise_on_failure: bool = True, treatment: str = "implicit", checkpoint=None,
             checkpoint_every: float = 60.0, kernel: str | None = None) -> LyapunovResult:
    """The k largest Lyapunov exponents, with block-average error bars and running estimates.

    Parameters
    ----------
    system_or_scene : FlowSystem or Scene
        A :class:`wavefamily.orbits.FlowSystem` (e.g. ``ODESystem(f, n, steps)``: its flow over
        ``tau`` is ``steps`` RK4 steps) or a :class:`wavefamily.Scene` (its chain, its integrator
        and ``run.dt``; obstacles when it names them).
    k : int
        Number of exponents (1 <= k <= n).
    t_transient : float
        Time integrated before measuring (the state only, except its last t_max / n_blocks, where
        the tangent vectors are carried too so that they have aligned when the average starts).
    t_max : float
        Time averaged over after the transient (rounded down to whole intervals tau).
    tau : float, optional
        Re-orthonormalisation interval; for a scene default 1 / omega0 rounded to whole steps of
        run.dt; required for a FlowSystem.
    n_blocks : int
        Blocks for the error bars (>= 2).
    start : array, optional
        Start state: shape (n,) for a FlowSystem (required), bead positions (N, d) for a scene
        (default: the scene's initial condition).
    seed : int
        Seed of the random initial tangent vectors.
    fd_eps : float
        Relative finite-difference step of the tangent map.
    integrator : str, optional
        Override the scene's integrator.
    vectorized : bool
        The system's ``flow`` accepts a stack of states of shape (n, m) and maps each column (true
        for an :class:`ODESystem` whose f broadcasts over trailing axes): one call per interval.
    max_seconds, max_flow_maps : budget; when spent the status is ``budget``.
    progress : callable(str), "stderr" or None
    raise_on_failure : bool
        Raise :class:`SolverError` (result attached) unless the status is ``done`` (or ``reduced``).
    treatment : str
        A scene with obstacles: how the repulsion enters the step, "implicit" (its normal stiffness
        in the implicit operator, :class:`wavefamily.chain.obstacles.ImplicitObstacleSBDF2`; the
        default) or "explicit" (extrapolated like the wall).
    checkpoint : path, optional
        A file that holds the run's whole state (the system state, the k tangent vectors, the
        logarithms so far, the counters), rewritten atomically (:func:`wavefamily.store.write_json`,
        sealed) every ``checkpoint_every`` seconds of wall time and when the run ends.  If the file
        exists, verifies and was written by a run with the same inputs (scene or system, k, tau,
        times, n_blocks, seed, fd_eps, start), the run continues from it: a run killed at any moment
        resumes at its last checkpoint and ends with the exponents of an uninterrupted run (the
        arithmetic is the same; tests/test_lyapunov_checkpoint.py kills a subprocess).  A checkpoint
        of other inputs is not used (a :class:`wavefamily.store.StoreWarning` if it is damaged) and is
        overwritten.  A run stopped by its budget resumes the same way with a new budget.
    checkpoint_every : float
        Seconds of wall time between checkpoints (> 0).
    kernel : "auto" | "c" | "numpy" | None
        A scene without obstacles: the SBDF2 step's kernel (:class:`wavefamily.orbits.ChainSystem`;
        None: $WAVEFAMILY_CHAIN_KERNEL, else numpy).  With "c" each flow map over tau runs its steps
        in one C call (:func:`chain_flow`, the same steps to the bit as the compiled step called per
        step; ~2.5x less CPU at 64 links than that, ~6x less than numpy); "numpy" is the reference.

    Returns
    -------
    LyapunovResult
    """
    from wavefamily.scene import Scene

    k = integer("k", k, 1)
    t_transient = real("t_transient", t_transient, 0.0)
    t_max = real("t_max", t_max, 0.0, lo_open=True)
    n_blocks = integer("n_blocks", n_blocks, 2, 10_000)
    seed = integer("seed", seed, 0)
    fd_eps = real("fd_eps", fd_eps, 1e-13, 1e-2)
    boolean("vectorized", vectorized)
    boolean("raise_on_failure", raise_on_failure)
    if max_seconds is not None:
        max_seconds = real("max_seconds", max_seconds, 0.0, lo_open=True)
    if max_flow_maps is not None:
        max_flow_maps = integer("max_flow_maps", max_flow_maps, 1)
    checkpoint_every = real("checkpoint_every", checkpoint_every, 0.0, lo_open=True)
    if checkpoint is not None:
        from pathlib import Path

        from wavefamily._validate import path_writable

        checkpoint = Path(checkpoint)
        path_writable("checkpoint", checkpoint.parent)  # its folder: created, writable, before computing
    if progress is not None and progress != "stderr" and not callable(progress):
        raise ValidationError("progress", progress, 'a callable taking one string, "stderr" or None')
    info: dict = {}
    if isinstance(system_or_scene, Scene):
        scene = system_or_scene
        probe = chain_system(scene, 1, integrator, treatment, kernel)
        omega0 = probe.model.omega0
        dt = scene.run.dt
        if tau is None:
            tau = 1.0 / omega0
        tau = real("tau", tau, 0.0, lo_open=True)
        M = max(1, int(round(tau / dt)))
        tau = M * dt
        system = chain_system(scene, M, integrator, treatment, kernel)
        if start is None:
            from wavefamily.chain.simulate import initial_state

            r0 = initial_state(scene)
        else:
            r0 = array_real("start", start, shape=(system.N, system.d))
        def make_start():
            try:
                return start_vector(system, scene, r0)
            except FlowFailed as exc:
                raise SolverError(f"lyapunov({scene.name!r}): the start state cannot be integrated: {exc}") from None

        key_system = {"scene": scene.to_dict(), "integrator": system.integrator,
                      "treatment": getattr(system, "treatment", None)}
        if getattr(system, "kernel", "numpy") != "numpy":  # (numpy: the key of the runs before the kernel)
            key_system["kernel"] = system.kernel
        key_start = np.asarray(r0, dtype=float)
        info.update(scene=scene.name, integrator=system.integrator, dt=dt, steps_per_interval=M, N=system.N,
                    dimension=system.d, kernel=getattr(system, "kernel", "numpy"))
        if hasattr(system, "obstacle_set"):
            info.update(treatment=system.treatment, n_obstacles=system.obstacle_set.n_obstacles)
    elif isinstance(system_or_scene, FlowSystem) or (hasattr(system_or_scene, "flow") and hasattr(system_or_scene, "n")):
        system = system_or_scene
        omega0 = 1.0
        if tau is None:
            raise ValidationError("tau", None, "given for a FlowSystem (the re-orthonormalisation interval)")
        tau = real("tau", tau, 0.0, lo_open=True)
        if start is None:
            raise ValidationError("start", None, "given for a FlowSystem (a state of shape (n,))")
        x0 = array_real("start", start, shape=(system.n,))
        def make_start():
            return x0

        key_system = {"class": type(system).__name__, "n": int(system.n), "steps": getattr(system, "steps", None)}
        key_start = x0
    else:
        raise ValidationError("system_or_scene", system_or_scene, "a wavefamily.Scene or a wavefamily.orbits.FlowSystem")
    n = int(system.n)
    if k > n:
        raise ValidationError("k", k, f"an integer in [1, {n}] (the state has n = {n} components)")
    n_transient = int(math.floor(t_transient / tau + 1e-9))
    n_meas = int(math.floor(t_max / tau + 1e-9))
    if n_meas < n_blocks:
        raise ValidationError("t_max", t_max, f"at least n_blocks * tau = {n_blocks * tau:g} (one interval per block)")
    # the tangent vectors are carried through the last block-length of the transient too, so that
    # the random start vectors have turned into the leading directions before the average begins
    # (otherwise the first block holds that turning, a bias of O(1 / t_max) with a large error bar)
    n_align = min(n_transient, max(1, n_meas // n_blocks))
    info["t_align"] = n_align * tau
    budget = Budget(max_units=max_flow_maps, max_seconds=max_seconds, unit="flow maps", progress=progress,
                    progress_every=10.0).start()
    logs = np.zeros((n_meas, k))
    status = LyapunovStatus.DONE
    done = 0
    flows = 0
    j_first = -n_transient
    reduced_at_align = None
    reduced_offset = 0  # reduced steps of the runs before the checkpoint this one resumed
    seconds_before = 0.0
    ck_key = None
    resumed = None
    if checkpoint is not None:
        from wavefamily import store

        ck_key = {"system": key_system, "k": k, "tau": tau, "n_transient": n_transient, "n_meas": n_meas,
                  "n_blocks": n_blocks, "seed": seed, "fd_eps": fd_eps, "vectorized": bool(vectorized),
                  "start": store.key_of(np.asarray(key_start, dtype=float).tolist())}
        resumed = store.read_json(checkpoint, expect={"kind": "lyapunov-checkpoint", "key": ck_key}) \
            if checkpoint.exists() else None
    if resumed is not None:
        st = resumed["state"]
        x = np.array(st["x"], dtype=float)
        Q = np.array(st["Q"], dtype=float).reshape(n, k)
        done = int(st["done"])
        logs[:done] = np.array(st["logs"], dtype=float).reshape(done, k)
        flows, j_first = int(st["flows"]), int(st["next_j"])
        reduced_at_align = st["reduced_at_align"]
        reduced_offset = int(st["reduced"])
        seconds_before = float(st["seconds"])
        if st.get("status") is not None:
            status = LyapunovStatus[st["status"]]
        info["resumed_from"] = {"next_j": j_first, "time_measured": done * tau, "checkpoints": int(st["count"])}
    else:
        rng = np.random.default_rng(seed)
        Q, _ = np.linalg.qr(rng.standard_normal((n, k)))
        x = np.asarray(make_start(), dtype=float)
    t0 = time.perf_counter()
    ck = {"count": 0 if resumed is None else int(resumed["state"]["count"]), "last": t0}

    def n_reduced_now() -> int:
        return reduced_offset + int(getattr(system, "n_reduced", 0))

    def save(next_j, final_status=None):
        from wavefamily import store

        ck["count"] += 1
        ck["last"] = time.perf_counter()
        store.write_json(checkpoint, {"kind": "lyapunov-checkpoint", "key": ck_key, "created": store.utc_now(),
                                      "state": {"next_j": next_j, "x": x.tolist(), "Q": Q.ravel().tolist(),
                                                "done": done, "logs": logs[:done].ravel().tolist(), "flows": flows,
                                                "reduced_at_align": reduced_at_align, "reduced": n_reduced_now(),
                                                "seconds": seconds_before + time.perf_counter() - t0,
                                                "count": ck["count"],
                                                "status": None if final_status is None else final_status.name}})

    next_j = j_first
    if status is not LyapunovStatus.DONE:  # a checkpoint of a run that ended (degenerate): nothing to redo
        j_first = n_meas
    try:
        for j in range(j_first, n_meas):
            if checkpoint is not None and time.perf_counter() - ck["last"] >= checkpoint_every:
                save(j)
            next_j = j
            if j < -n_align:  # the transient: the state only
                budget.tick(1, "transient")
                x = chain_flow(system, x, tau)
                flows += 1
                continue
            if reduced_at_align is None:
                reduced_at_align = n_reduced_now()
            budget.tick(k + 1, f"t = {j * tau:.4g}/{n_meas * tau:.4g}")
            h = fd_eps * max(1.0, float(np.linalg.norm(x)))
            if vectorized:
                Y = np.asarray(system.flow(np.column_stack([x[:, None], x[:, None] + h * Q]), tau))
                y, JQ = Y[:, 0], (Y[:, 1:] - Y[:, :1]) / h
            else:
                y = chain_flow(system, x, tau)
                JQ = np.empty((n, k))
                for i in range(k):
                    JQ[:, i] = (chain_flow(system, x + h * Q[:, i], tau) - y) / h
            flows += k + 1
            if not (np.all(np.isfinite(JQ)) and np.all(np.isfinite(y))):
                raise FlowFailed("the tangent map became non-finite")
            Q, R = np.linalg.qr(JQ)
            d = np.abs(np.diag(R))
            if np.any(d <= 0.0):
                status = LyapunovStatus.DEGENERATE
                break
            x = y
            if j >= 0:
                logs[j] = np.log(d)
                done = j + 1
            next_j = j + 1
        else:
            next_j = n_meas
    except BudgetExceeded:
        status = LyapunovStatus.BUDGET
    except FlowFailed as exc:
        status = LyapunovStatus.FLOW_FAILED
        info["failure"] = str(exc)
    if checkpoint is not None:  # the end (or where the budget stopped it): resumable from here
        save(next_j, status if status is LyapunovStatus.DEGENERATE else None)
        info["checkpoint"] = str(checkpoint)
        info["checkpoints_written"] = ck["count"]
    seconds = seconds_before + time.perf_counter() - t0
    if hasattr(system, "n_reduced"):  # obstacle scenes: steps refused at a core and redone as substeps
        info["reduced_steps"] = n_reduced_now()
        info["reduced_steps_measured"] = n_reduced_now() - (reduced_at_align or 0) \
            if reduced_at_align is not None else 0
        if status is LyapunovStatus.DONE and info["reduced_steps_measured"] > 0:
            status = LyapunovStatus.REDUCED
    logs = logs[:done]
    times = tau * np.arange(1, done + 1)
    running = (np.cumsum(logs, axis=0) / times[:, None]) / omega0 if done else np.zeros((0, k))
    nb = min(n_blocks, done)
    if nb >= 2:
        per = done // nb
        used = logs[:per * nb].reshape(nb, per, k)
        blocks = used.sum(axis=1) / (per * tau) / omega0
        exps = blocks.mean(axis=0)
        errs = blocks.std(axis=0, ddof=1) / math.sqrt(nb)
    else:
        blocks = np.zeros((0, k))
        exps = running[-1] if done else np.full(k, math.nan)
        errs = np.full(k, math.inf)
    physical = system.physical(x) if hasattr(system, "physical") else x
    result = LyapunovResult(exponents=np.asarray(exps), errors=np.asarray(errs), block_exponents=blocks,
                            times=times, running=running, rates=np.asarray(exps) * omega0, omega0=omega0, tau=tau,
                            t_transient=n_transient * tau, t_measured=done * tau, flow_maps=flows, seconds=seconds,
                            status=status, state=np.array(physical), vector=np.array(x), info=info)
    if raise_on_failure and not result.ok:
        raise SolverError(f"lyapunov: {status.code}: {status.message} (t measured {done * tau:.4g} of "
                          f"{n_meas * tau:.4g})" + (f": {info['failure']}" if "failure" in info else ""), result)
    return result
