"""Periodic orbits of the bead chain of a scene (Eq. microtubule discretised, wavefamily.chain).

The flow map is the scene's own integrator (``scene.run.integrator``) run for a fixed number M
of steps of length T/M, so it is smooth in T and, at T = M dt, is exactly what
:func:`wavefamily.simulate` does over M steps.  The map acts on the integrator's *whole* state,
packed into one vector:

* rk4: r (beads 1..N, shape (N, d));
* imex_euler: r and the link multipliers lam (shape (N,));
* sbdf2: r, r_old, lam, lam_old (the two-step history; the link vectors and u_old are derived by
  ``SBDF2.from_history``),

so that a fixed point of the map is a periodic state of a long simulation with that step, not of
a restarted one (a restart would insert a first-order step every period).

Handled so that Newton's system is regular:

* the link constraints |d_i| = b: every step ends with a projection onto them, so the map's
  image lies on the constraint manifold and a perturbation off it is mapped back (multiplier 0);
  the fixed point is automatically on the manifold and no constraint rows are needed;
* the tether: bead 0 is the origin and is not in the state (no translation symmetry);
* time translation: the phase condition <f(x_k), x - x_k> = 0;
* rotations (no wall): about k in 3-D with flow (SO(2)), about the tether in the plane of a 2-D
  chain without flow (SO(2)), every rotation about the tether in 3-D without flow (SO(3)): the
  steady states are relative equilibria r(t) = R(Omega t) r(0), solved in the co-rotating frame,
  R(-theta) phi^T(x) = x with <J_a x_k, x - x_k> = 0 for the unknown rotation theta
  (Omega = |theta| / T).  The wall (normal i) breaks every rotation; flow in 2-D leaves none.

The straight state of a chain shorter than the critical length is an equilibrium: it is
recognised (the simulation comes to rest, or the start does not move) and solved as one.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:  # type hints only
    from wavefamily._typing import Progress

import math
import time
from dataclasses import replace

import numpy as np

from wavefamily._validate import ValidationError, array_real, boolean, choice, integer, real
from wavefamily.chain.integrators import INTEGRATORS, SBDF2
from wavefamily.chain.model import ProjectionFailed, WallContact, circumradius
from wavefamily.chain.observables import period_from_tangent
from wavefamily.chain.simulate import ChainStatus, model_of, simulate
from wavefamily.errors import SolverError
from wavefamily.orbits.core import (FlowFailed, FlowSystem, OrbitKind, OrbitOptions, OrbitStatus, PeriodicOrbit,
                                    find_orbit, refine_orbit, shoot)
from wavefamily.scene import Scene

__all__ = ["ChainSystem", "periodic_orbit"]

_KINDS = ("auto", "periodic", "relative_equilibrium", "equilibrium")


class ChainSystem(FlowSystem):
    """The chain of ``scene`` as a :class:`FlowSystem` (flow map: M steps of the scene's integrator).

    Parameters
    ----------
    scene : Scene
    steps : int
        M, steps per shooting interval (the step is T / M).
    integrator : str or None
        rk4 | imex_euler | sbdf2 (default: the scene's).
    kernel : "auto" | "c" | "numpy" | None
        The SBDF2 step's kernel (:mod:`wavefamily.chain.accel`): "c" the compiled step (agrees with
        numpy to rounding, 4-6x faster at 64 links; it knows the motor, flow and wall terms), "numpy"
        the reference, "auto" "c" where it can be built, else numpy; None (the default): the
        environment variable WAVEFAMILY_CHAIN_KERNEL (else numpy), as :class:`SBDF2`.
        :func:`periodic_orbit`, :func:`wavefamily.orbits.continuation.chain_family` and the wall
        study pass "auto".  Which one runs
        is :attr:`kernel` (``kernel_note`` says why numpy if "c" was asked for); other integrators
        have only numpy.
    """

    def __init__(self, scene: Scene, steps: int, integrator: str | None = None, kernel: str | None = None):
        if not isinstance(scene, Scene):
            raise ValidationError("scene", scene, "a wavefamily.Scene")
        self.scene = scene
        self.model = model_of(scene)
        self.steps = integer("steps", steps, 1, 10_000_000)
        self.integrator = choice("integrator", integrator or scene.run.integrator, tuple(INTEGRATORS))
        N, d = self.model.N, self.model.dimension
        self.N, self.d = N, d
        self._nr = N * d
        parts = {"rk4": ("r",), "imex_euler": ("r", "lam"), "sbdf2": ("r", "r_old", "lam", "lam_old")}
        self.parts = parts[self.integrator]
        self._sizes = [self._nr if p.startswith("r") else N for p in self.parts]
        self.n = int(sum(self._sizes))
        # continuous symmetries: none with a wall; without flow (h = 0) every rotation about the
        # tether (SO(2) in the plane of a 2-D chain, SO(3) in 3-D); with flow, rotation about k (3-D)
        e = scene.effects
        if e.wall is not None or (e.h is not None and d == 2):
            self.group_dim = 0
        elif e.h is None:
            self.group_dim = 1 if d == 2 else 3
        else:
            self.group_dim = 1
        self._axes = (0, 1)  # (x, z) in 2-D, (x, y) about k in 3-D
        self.has_symmetry = self.group_dim > 0
        self._cache = {}
        if kernel is not None:
            kernel = choice("kernel", kernel, ("auto", "c", "numpy"))
        self._kernel_req = kernel
        if self.integrator == "sbdf2":
            self.kernel, self.kernel_note = _sbdf2_kernel(self.model, kernel)
        else:
            self.kernel, self.kernel_note = "numpy", f"{self.integrator} has no compiled step"

    # ---- packing ------------------------------------------------------------------------------
    def pack(self, state: dict) -> np.ndarray:
        """The integrator's state dict -> one vector, shape (n,)."""
        return np.concatenate([np.ravel(state[p]) for p in self.parts])

    def unpack(self, x: np.ndarray) -> dict:
        out, i = {}, 0
        for p, s in zip(self.parts, self._sizes):
            v = x[i:i + s]
            out[p] = v.reshape(self.N, self.d) if p.startswith("r") else v.copy()
            i += s
        if self.integrator == "sbdf2":  # the derived parts of the step state, from the integrator
            return SBDF2.from_history(self.model, out["r"], out["r_old"], out["lam"], out["lam_old"])
        return out

    def physical(self, x):
        """Bead positions r (beads 1..N), shape (N, d)."""
        return np.array(x[:self._nr]).reshape(self.N, self.d)

    def _stepper(self, dt: float):
        integ = self._cache.get(dt)
        if integ is None:
            if len(self._cache) > 6:
                self._cache.clear()
            if self.integrator == "sbdf2":
                integ = SBDF2(self.model, dt, kernel=self.kernel)
            else:
                integ = INTEGRATORS[self.integrator](self.model, dt)
            self._cache[dt] = integ
        return integ

    def start_vector(self, r: np.ndarray, dt: float, settle_steps: int = 20) -> np.ndarray:
        """A full integrator state from bead positions: start there and take ``settle_steps`` steps."""
        integ = self._stepper(dt)
        st = integ.start(r)
        try:
            for _ in range(settle_steps):
                st = integ.step(st)
        except (ProjectionFailed, WallContact) as exc:
            raise FlowFailed(str(exc)) from None
        return self.pack(st)

    # ---- the flow map -------------------------------------------------------------------------
    def flow(self, x, T):
        """phi^T(x): M steps of length T/M of the integrator from the packed state x."""
        if not (T > 0 and math.isfinite(T)):
            raise FlowFailed(f"shooting time T = {T!r} is not positive")
        integ = self._stepper(T / self.steps)
        st = self.unpack(np.asarray(x, dtype=float))
        try:
            for _ in range(self.steps):
                st = integ.step(st)
        except (ProjectionFailed, WallContact) as exc:
            raise FlowFailed(str(exc)) from None
        y = self.pack(st)
        if not np.all(np.isfinite(y)):
            raise FlowFailed("the chain state became non-finite")
        return y

    def vector_field(self, x):
        """dx/dt on the position parts (model.velocity), 0 on the multiplier parts."""
        out = np.zeros(self.n)
        i = 0
        for p, s in zip(self.parts, self._sizes):
            if p.startswith("r"):
                out[i:i + s] = self.model.velocity(x[i:i + s].reshape(self.N, self.d)).ravel()
            i += s
        return out

    # ---- rotations ----------------------------------------------------------------------------
    def _matrix(self, theta) -> np.ndarray:
        """The d x d rotation of the group element theta (shape (group_dim,))."""
        theta = np.ravel(theta)
        if self.group_dim == 1:
            c, s = math.cos(theta[0]), math.sin(theta[0])
            R = np.eye(self.d)
            a, b = self._axes
            R[a, a], R[a, b], R[b, a], R[b, b] = c, -s, s, c
            return R
        ang = float(np.linalg.norm(theta))  # SO(3): Rodrigues
        if ang == 0.0:
            return np.eye(3)
        k = theta / ang
        K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
        return np.eye(3) + math.sin(ang) * K + (1 - math.cos(ang)) * (K @ K)

    def rotate(self, x, theta):
        """Rotate every position part by the group element theta; multipliers are invariant."""
        y = np.array(x, dtype=float)
        R = self._matrix(theta)
        i = 0
        for p, sz in zip(self.parts, self._sizes):
            if p.startswith("r"):
                y[i:i + sz] = (y[i:i + sz].reshape(self.N, self.d) @ R.T).ravel()
            i += sz
        return y

    def generators(self, x):
        """[J_a x]: the infinitesimal rotations of every position part (zero on multipliers)."""
        out = []
        for a in range(self.group_dim):
            th = np.zeros(self.group_dim)
            th[a] = 1.0
            if self.group_dim == 1:
                G = np.zeros((self.d, self.d))
                i0, i1 = self._axes
                G[i0, i1], G[i1, i0] = -1.0, 1.0
            else:
                e = np.eye(3)[a]
                G = np.array([[0, -e[2], e[1]], [e[2], 0, -e[0]], [-e[1], e[0], 0]])
            g = np.zeros(self.n)
            i = 0
            for p, sz in zip(self.parts, self._sizes):
                if p.startswith("r"):
                    g[i:i + sz] = (np.asarray(x[i:i + sz]).reshape(self.N, self.d) @ G.T).ravel()
                i += sz
            out.append(g)
        return out

    def rotation_estimate(self, r: np.ndarray) -> np.ndarray:
        """The angular velocity (shape (group_dim,)) that best fits v(r) ~ Omega x r (least squares):
        exact if r is a relative equilibrium."""
        v = self.model.velocity(r)
        gens = self.generators(np.concatenate([r.ravel(), np.zeros(self.n - self._nr)]))
        A = np.stack([g[:self._nr] for g in gens], axis=1)
        sol, *_ = np.linalg.lstsq(A, v.ravel(), rcond=None)
        return sol


def _sbdf2_kernel(model, kernel):
    """(kernel that runs, note) for ``ChainSystem(kernel=...)``: "auto" is "c" where the compiled
    step can be built and knows every term of the model, else "numpy"; None defers to the
    environment (:func:`wavefamily.chain.accel.requested`)."""
    from wavefamily.chain import accel

    want = accel.requested(None) if kernel is None else kernel
    if want == "numpy":
        return "numpy", ""
    if not model._fast_ok:
        return "numpy", "the model has terms the compiled step does not know"
    ok, why = accel.available()
    if not ok:
        return "numpy", why
    return "c", ""


def _estimate_period(system: ChainSystem, r: np.ndarray, dt: float, t_probe: float):
    """Run the integrator from r for t_probe and measure the middle tangent's period (period_from_tangent).

    Returns (period or inf, final r, moving: bool)."""
    integ = system._stepper(dt)
    st = integ.start(r)
    n = int(round(t_probe / dt))
    i = system.N // 2
    times, tang = [], []
    try:
        for k in range(n):
            st = integ.step(st)
            rr = st["r"]
            times.append((k + 1) * dt)
            tang.append((rr[i] - rr[i - 1]) / system.model.b)
    except (ProjectionFailed, WallContact) as exc:
        raise FlowFailed(str(exc)) from None
    tang = np.array(tang)
    moving = bool(np.max(np.ptp(tang, axis=0)) > 1e-6)
    P, _, _, _ = period_from_tangent(np.array(times), tang)
    return P, st["r"], moving


def periodic_orbit(scene: Scene, start: np.ndarray | None = None, *, kind: str = "auto", period: float | None = None,
                   steps: int | None = None, integrator: str | None = None,
                   options: OrbitOptions | None = None, equilibrium_tol: float = 1e-6,
                   raise_on_failure: bool = True, progress: Progress = None,
                   kernel: str | None = "auto", refine: int = 0) -> PeriodicOrbit:
    """A periodic orbit (relative equilibrium, equilibrium) of the scene's chain by shooting.

    Parameters
    ----------
    scene : Scene
        Its filament, effects, ``run.integrator`` and ``run.dt`` define the flow map; with
        ``start=None`` its initial condition and run settings define the transient.
    start : ndarray, shape (N, d), optional
        Bead positions near the orbit (e.g. ``simulate(scene).final_state``).  None: run
        :func:`wavefamily.simulate` on the scene until steady (or to run.t_max: a run that is not
        stationary by then still gives the start), and start from its final state.
    kind : "auto" | "periodic" | "relative_equilibrium" | "equilibrium"
        auto: an equilibrium if the start does not move (or the simulation came to rest); else a
        relative equilibrium (rotation about k) in 3-D without a wall, a periodic orbit otherwise.
    period : float, optional
        Period guess in simulation time units (default: the simulation's, or measured from a
        probe run of ~10 periods from ``start``).
    steps : int, optional
        M, steps per shooting interval; default round(period / run.dt), so dt = T/M ~ run.dt
        (a relative equilibrium is shot over exactly M run.dt).
    integrator : str, optional
        Override the scene's integrator.
    kernel : "auto" | "c" | "numpy" | None
        The flow map's SBDF2 kernel (:class:`ChainSystem`; "auto": compiled where available).
    options : OrbitOptions
        Newton-Krylov and multiplier options (tolerance 1e-9 by default).
    equilibrium_tol : float
        The start counts as at rest if |v(r)| / |r| * (1/omega0) <= equilibrium_tol.
    raise_on_failure : bool
        Raise :class:`SolverError` (result attached) unless the status is ok.
    progress : None, callable(str), "stderr"
    refine : int
        Up to this many halvings of the step (M doubled, the orbit re-shot from the last one) while
        the orbit converges but its trivial multiplier is off by more than ``options.trivial_tol``.
        Without a symmetry that pins it (a wall scene), the time-translation multiplier of the
        discrete flow map is 1 only to the integrator's order: SBDF2 on the 64-link wall scene at
        h = 0.4 gives |mu - 1| = 4.6e-6 at dt = 0.02, 1.1e-6 at 0.01, 1.6e-7 at 0.005 (see
        docs/orbits.md).  Default 0: the scene's own step, as a simulation of it uses.
        ``info["refinements"]`` lists (steps, dt, P', trivial_error) of every shot.

    Returns
    -------
    PeriodicOrbit
        ``period`` in simulation time units, ``P`` = omega0 period (the paper's P'),
        ``info`` with ``omega0``, ``rho0``, ``dt`` (= T/M), ``integrator``, ``Rc_mid`` (R_c' of the
        orbit's start state) and, when a simulation ran, ``simulation`` (its period P', error, t_end).
    """
    if isinstance(scene, FlowSystem):  # the generic core: start is the state, period the guess
        if start is None or period is None:
            raise ValidationError("start" if start is None else "period", None,
                                  "given (a FlowSystem needs a start state and a period guess)")
        return find_orbit(scene, start, period, kind=kind, options=options, raise_on_failure=raise_on_failure,
                          progress=progress)
    if not isinstance(scene, Scene):
        raise ValidationError("scene", scene, "a wavefamily.Scene or a wavefamily.orbits.FlowSystem")
    kind = choice("kind", kind, _KINDS)
    boolean("raise_on_failure", raise_on_failure)
    refine = integer("refine", refine, 0, 8)
    real("equilibrium_tol", equilibrium_tol, 0.0, 1.0)
    if period is not None:
        period = real("period", period, 0.0, lo_open=True)
    if steps is not None:
        steps = integer("steps", steps, 1, 10_000_000)
    opts = options if options is not None else OrbitOptions()
    max_total = opts.max_seconds  # the whole call's wall-time budget: transient, shooting, refinement
    N, d = scene.filament.links, scene.effects.dimension
    dt = scene.run.dt
    probe = ChainSystem(scene, 1, integrator, kernel=kernel)
    model = probe.model
    info = {"omega0": model.omega0, "rho0": model.rho0, "integrator": probe.integrator, "scene": scene.name,
            "kernel": probe.kernel}

    at_rest = False
    t_start = time.perf_counter()
    if start is None:
        # the transient run shares the caller's wall-time budget (options.max_seconds), so that a
        # budgeted call returns in about that time even when the scene's t_max is long
        sim = simulate(scene, raise_on_failure=False, progress=progress if callable(progress) else None,
                       max_seconds=max_total)
        info["simulation"] = {"status": sim.status.code, "P": sim.period, "P_err": sim.period_err,
                              "t_end": sim.t_end}
        if sim.status is ChainStatus.NO_OSCILLATION:
            at_rest = True
        elif not sim.ok and sim.status is not ChainStatus.MAX_TIME:
            # (MAX_TIME: not stationary by t_max -- a slowly attracting orbit is exactly where
            # shooting helps, so it starts from the final state anyway)
            raise SolverError(f"periodic_orbit({scene.name!r}): the transient run failed: {sim.status.code}: "
                              f"{sim.status.message}", sim)
        r = np.array(sim.final_state)
        if period is None and not at_rest and sim.period is not None and math.isfinite(sim.period):
            period = sim.period / model.omega0
    else:
        r = array_real("start", start, shape=(N, d))
        r, _, _ = model.project(r, model.links(r), 1.0)
    v = model.velocity(r)
    if float(np.linalg.norm(v)) / max(float(np.linalg.norm(r)), 1e-300) / model.omega0 <= equilibrium_tol:
        at_rest = True
    if period is None and not at_rest and kind != "equilibrium":
        # ~10 periods of the paper's chain (P' ~ 17-20, i.e. ~ 20 / omega0)
        P_est, r, moving = _estimate_period(probe, r, dt, t_probe=200.0 / model.omega0)
        if not moving:
            at_rest = True
        elif not math.isfinite(P_est):
            raise SolverError(f"periodic_orbit({scene.name!r}): no period could be measured from the start "
                              "over 200/omega0 (the state moves but does not repeat); pass period=")
        period = P_est
    if kind == "auto":
        if at_rest:
            kind = "equilibrium"
        elif probe.has_symmetry:
            kind = "relative_equilibrium"
        else:
            kind = "periodic"
    okind = OrbitKind(kind)
    if okind is OrbitKind.EQUILIBRIUM:
        T0 = period if period is not None else 10.0 / model.omega0
    else:
        T0 = period
    if okind is OrbitKind.RELATIVE_EQUILIBRIUM and steps is None:
        # a third of the rotation period: the angle ~ 2 pi / 3 keeps SO(3)'s axis well defined
        # (at |theta| = 2 pi every axis gives the identity and the theta columns degenerate)
        T0 = T0 / 3.0
    M = steps if steps is not None else max(1, int(round(T0 / dt)))
    if okind in (OrbitKind.EQUILIBRIUM, OrbitKind.RELATIVE_EQUILIBRIUM):
        T0 = M * dt  # the scene's own step exactly
    system = ChainSystem(scene, M, integrator, kernel=kernel)
    x0 = system.start_vector(r, T0 / M)
    theta0 = 0.0
    if okind.solves_theta:
        if not system.has_symmetry:
            raise ValidationError("kind", kind, "periodic or equilibrium (this scene has no rotation symmetry: "
                                  "it has a wall or is planar)")
        theta0 = system.rotation_estimate(system.physical(x0)) * T0
    info.update({"dt": T0 / M, "steps": M})
    if max_total is not None:
        # what the transient and the period probe left of the budget (at least a moment, so that
        # shoot reports BUDGET with its start state rather than failing to validate)
        opts = replace(opts, max_seconds=max(max_total - (time.perf_counter() - t_start), 1e-3))
    orbit = shoot(system, x0, T0, kind=okind, theta0=theta0, options=opts, raise_on_failure=False,
                  progress=progress, info=info)
    shot_orbits = [orbit]
    if refine > 0:
        if max_total is not None:
            opts = replace(opts, max_seconds=max(max_total - (time.perf_counter() - t_start), 1e-3))
        orbit = refine_orbit(lambda _lam, m: ChainSystem(scene, m, integrator, kernel=kernel), None, orbit,
                             options=opts, trivial_tol=opts.trivial_tol, max_refine=refine, shots=shot_orbits,
                             progress=progress)
        M = orbit.steps or M
    shots = [_shot_record(o, o.steps or M, model.omega0) for o in shot_orbits]
    P = orbit.period * model.omega0 if math.isfinite(orbit.period) else math.inf
    rr = orbit.state
    j = N // 2
    Rc = float(circumradius(rr[j - 2] if j >= 2 else np.zeros(d), rr[j - 1], rr[j])) / model.rho0
    new_info = {**info, **orbit.info}  # the transient's record kept through a refinement
    new_info.update({"P": P, "Rc_mid": Rc, "dt": orbit.info["T_shoot"] / M, "refinements": shots})
    orbit = replace(orbit, info=new_info)
    if raise_on_failure and not orbit.ok:
        hint = ""
        if orbit.status is OrbitStatus.TRIVIAL_MULTIPLIER:
            hint = (f"; the trivial multiplier is off by {orbit.trivial_error:.2g} at dt = {new_info['dt']:.3g}, "
                    "the discrete map's time-translation error (O(dt^2) for SBDF2): pass refine=2 or a smaller "
                    "run.dt, or raise_on_failure=False to keep this orbit")
        raise SolverError(f"periodic_orbit({scene.name!r}): {orbit.status.code}: {orbit.status.message} "
                          f"(residual {orbit.residual:.3g}, {orbit.newton_iterations} Newton iterations){hint}", orbit)
    return orbit


def _shot_record(orbit: PeriodicOrbit, steps: int, omega0: float) -> dict:
    """One shot of :func:`periodic_orbit` (JSON-able): steps M, dt = T/M, P', trivial error, status."""
    T = float(orbit.info.get("T_shoot", orbit.period))
    return {"steps": int(steps), "dt": T / steps,
            "P": float(orbit.period * omega0) if math.isfinite(orbit.period) else math.inf,
            "trivial_error": float(orbit.trivial_error), "status": orbit.status.code}
