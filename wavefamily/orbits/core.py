"""Periodic orbits of a flow map by Newton-Krylov shooting, and their Floquet multipliers.

The generic core, independent of the chain: a :class:`FlowSystem` supplies a flow map
``flow(x, T)`` that is smooth in the state x (shape (n,)) and in the time T (e.g. a fixed number M
of steps of length T/M), a vector field (for the phase condition), and optionally a continuous
symmetry (a rotation group of dimension ``group_dim`` = 1 (SO(2)) or 3 (SO(3)), acting by
``rotate(x, theta)`` for theta of shape (group_dim,), with generators ``generators(x)``).
:func:`shoot` solves, for the unknowns the orbit's kind names,

* ``PERIODIC``: phi^T(x) = x, <f(x_k), x - x_k> = 0 (unknowns x, T);
* ``RELATIVE_EQUILIBRIUM``: R(-theta) phi^T(x) = x, <J_a x_k, x - x_k> = 0 for every generator
  J_a (unknowns x, theta; T fixed): a state that rotates rigidly at the rate Omega = |theta| / T
  (the co-rotating frame);
* ``RELATIVE_PERIODIC``: both kinds of phase conditions (unknowns x, T, theta);
* ``EQUILIBRIUM``: phi^T(x) = x at a fixed T, no phase condition (unknowns x),

by Newton's method with the bordered Jacobian applied matrix-free: J v by a forward finite
difference of the flow map, the T column by a finite difference in T, the theta columns by
finite differences of the group action (no flow map), each linear system by restarted GMRES
(``scipy.sparse.linalg.gmres`` on a ``LinearOperator``), and a backtracking line search on the
residual.  The phase conditions remove the neutral directions of the symmetries (time
translation, rotation), so the bordered Jacobian is regular at a hyperbolic orbit.

The Floquet multipliers are the eigenvalues of the monodromy operator v -> R(-theta) D phi^T(x) v
(applied by central differences): Arnoldi (``scipy.sparse.linalg.eigs``) for n > ``dense_max``,
dense columns otherwise.  The trivial multipliers (1 for time translation of a periodic orbit, 1
for the rotation of a relative equilibrium) are identified as those closest to 1; their distance
from 1 must be <= ``trivial_tol``
(for SO(3) the trivial multipliers are 1 and exp(+-i |theta|): the two tilts of the rotation axis
are rotated by the co-rotating frame) (default 1e-6), which is part of the status: a small residual
with a wrong trivial multiplier is not reported as converged.

Every computation is bounded by a :class:`wavefamily._validate.Budget` on flow maps (and
optionally wall time) and ends with an :class:`OrbitStatus`; :func:`shoot` raises
:class:`wavefamily.errors.SolverError` (result attached) unless the status is ok or
``raise_on_failure=False``.
"""

from __future__ import annotations

import enum
import math
import time
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.sparse.linalg import LinearOperator, ArpackNoConvergence, eigs, gmres

from wavefamily._validate import Budget, BudgetExceeded, ValidationError, array_real, boolean, choice, integer, real
from wavefamily.errors import SolverError

__all__ = ["OrbitKind", "OrbitStatus", "Stability", "OrbitOptions", "PeriodicOrbit", "FlowSystem",
           "ODESystem", "FlowFailed", "shoot", "find_orbit", "monodromy_operator", "floquet_multipliers"]


class FlowFailed(FloatingPointError):
    """The flow map could not be evaluated at this state and time (an integrator step failed)."""


class OrbitKind(enum.Enum):
    """Which problem :func:`shoot` solves (see the module docstring)."""

    PERIODIC = "periodic"
    RELATIVE_EQUILIBRIUM = "relative_equilibrium"
    RELATIVE_PERIODIC = "relative_periodic"
    EQUILIBRIUM = "equilibrium"

    @property
    def solves_T(self) -> bool:
        return self in (OrbitKind.PERIODIC, OrbitKind.RELATIVE_PERIODIC)

    @property
    def solves_theta(self) -> bool:
        return self in (OrbitKind.RELATIVE_EQUILIBRIUM, OrbitKind.RELATIVE_PERIODIC)



class OrbitStatus(enum.Enum):
    """Outcome of :func:`shoot`; ``.ok`` for CONVERGED and EQUILIBRIUM; ``.message`` says what to do."""

    CONVERGED = ("converged", "residual <= tol and the trivial multipliers are 1 to trivial_tol", True)
    EQUILIBRIUM = ("equilibrium", "the state is an equilibrium (f(x) = 0): no period; its multipliers "
                   "are those of phi^T at the stated T", True)
    COLLAPSED = ("collapsed_to_equilibrium", "Newton's iterates approached an equilibrium (|f(x)| T / |x| "
                 "-> 0), which solves phi^T(x) = x for every T: this is not a periodic orbit; start closer "
                 "to the orbit (e.g. from a simulation's final state)", False)
    MAX_NEWTON = ("max_newton", "no convergence within max_newton Newton iterations: start closer to the "
                  "orbit or give a better period guess", False)
    NO_DECREASE = ("no_decrease", "the line search found no step that lowers the residual: the start is "
                   "not in the basin of a periodic orbit (or the period guess is far off)", False)
    TRIVIAL_MULTIPLIER = ("trivial_multiplier_off", "the residual is small but a trivial multiplier is not "
                          "1 to trivial_tol: the orbit is not resolved (more steps per period) or the kind "
                          "does not match the symmetries of the system", False)
    FLOW_FAILED = ("flow_failed", "the flow map failed (an integrator step failed or a state became "
                   "non-finite) during Newton's iteration", False)
    BUDGET = ("budget", "the budget of flow maps or wall time was used up", False)

    def __init__(self, code, message, ok):
        self.code, self.message, self.ok = code, message, ok


class Stability(enum.Enum):
    """Verdict from the non-trivial multipliers mu: all |mu| < 1 - tol, some |mu| > 1 + tol, else critical."""

    STABLE = "stable"
    UNSTABLE = "unstable"
    CRITICAL = "critical"
    UNKNOWN = "unknown"  # multipliers not computed (failure, or multipliers=0)


@dataclass(frozen=True)
class OrbitOptions:
    """Options of :func:`shoot` (validated).

    tol : relative residual |R(-theta) phi^T(x) - x| / |x| to reach (default 1e-9).
    max_newton : Newton iterations allowed.
    krylov_rtol : relative tolerance of each GMRES solve (inexact Newton).
    krylov_max : GMRES iterations per Newton step (one restart cycle).
    fd_eps : relative size of the finite-difference perturbation of the flow map (|eps v| = fd_eps
        max(1, |x|)); forward differences for J v, central differences for the multipliers.
    n_multipliers : leading multipliers to compute (0: none; then the status cannot check the
        trivial multiplier and the stability is UNKNOWN).
    dense_max : up to this state size the monodromy matrix is built column by column (n central
        differences) instead of Arnoldi.
    trivial_tol : |mu_trivial - 1| allowed (default 1e-6).
    stability_tol : band |(|mu| - 1)| <= stability_tol reported as CRITICAL.
    max_flow_maps, max_seconds : the budget.
    collapse_tol : |f(x)| T / |x| below which an iterate counts as an equilibrium.
    max_step_T : largest relative change of T in one Newton step.
    """

    tol: float = 1e-9
    max_newton: int = 25
    krylov_rtol: float = 1e-4
    krylov_max: int = 80
    fd_eps: float = 1e-7
    n_multipliers: int = 6
    dense_max: int = 40
    trivial_tol: float = 1e-6
    stability_tol: float = 1e-6
    max_flow_maps: int = 5000
    max_seconds: float | None = None
    collapse_tol: float = 1e-7
    max_step_T: float = 0.3

    def __post_init__(self):
        real("OrbitOptions.tol", self.tol, 0.0, 1e-2, lo_open=True)
        integer("OrbitOptions.max_newton", self.max_newton, 1, 1000)
        real("OrbitOptions.krylov_rtol", self.krylov_rtol, 0.0, 0.5, lo_open=True)
        integer("OrbitOptions.krylov_max", self.krylov_max, 1, 5000)
        real("OrbitOptions.fd_eps", self.fd_eps, 1e-14, 1e-2)
        integer("OrbitOptions.n_multipliers", self.n_multipliers, 0, 200)
        integer("OrbitOptions.dense_max", self.dense_max, 0, 5000)
        real("OrbitOptions.trivial_tol", self.trivial_tol, 0.0, 1.0, lo_open=True)
        real("OrbitOptions.stability_tol", self.stability_tol, 0.0, 1.0)
        integer("OrbitOptions.max_flow_maps", self.max_flow_maps, 1)
        if self.max_seconds is not None:
            real("OrbitOptions.max_seconds", self.max_seconds, 0.0, lo_open=True)
        real("OrbitOptions.collapse_tol", self.collapse_tol, 0.0, 1.0)
        real("OrbitOptions.max_step_T", self.max_step_T, 0.0, 1.0, lo_open=True)


@dataclass(frozen=True)
class PeriodicOrbit:
    """A periodic orbit (or relative equilibrium, or equilibrium) found by :func:`shoot`.

    Attributes
    ----------
    state : ndarray
        The physical state on the orbit (the system's ``physical(x)``: shape (n,) for an
        :class:`ODESystem`, (N, d) bead positions for a chain).
    vector : ndarray, shape (n,)
        The full state vector the flow map acts on (for a chain: the integrator's whole state).
    kind : OrbitKind
    period : float
        The lab-frame period in the system's time units: T for a periodic orbit, 2 pi / |Omega|
        for a relative equilibrium (its shooting time is ``info["T_shoot"]``), inf for an
        equilibrium.
    rotation_rate : float or None
        Omega = theta / T for a relative equilibrium or relative periodic orbit, else None.
    rotation_period : float or None
        2 pi / |Omega| (the period of the rotating state in the lab frame), or None.
    multipliers : ndarray of complex, shape (k,)
        The leading Floquet multipliers of the monodromy over T, by decreasing modulus.
    trivial_multipliers : ndarray of complex
        The ``kind.n_trivial`` multipliers identified with the symmetries (closest to 1).
    trivial_error : float
        max |mu_trivial - 1| (nan if not computed).
    stability : Stability
    max_nontrivial : float
        Largest modulus among the non-trivial multipliers (nan if not computed).
    residual : float
        |R(-theta) phi^T(x) - x| / |x| at ``vector``.
    newton_iterations, krylov_iterations, flow_maps : int
    residual_history : tuple of float
        Residual after each Newton iteration (the first entry: at the start).
    status : OrbitStatus
    seconds : float
    steps : int or None
        Steps per shooting interval of the flow map (M), if the system has one.
    """

    state: np.ndarray = field(repr=False)
    vector: np.ndarray = field(repr=False)
    kind: OrbitKind
    period: float
    rotation_rate: float | None
    rotation_period: float | None
    multipliers: np.ndarray
    trivial_multipliers: np.ndarray
    trivial_error: float
    stability: Stability
    max_nontrivial: float
    residual: float
    newton_iterations: int
    krylov_iterations: int
    flow_maps: int
    residual_history: tuple
    status: OrbitStatus
    seconds: float
    steps: int | None = None
    info: dict = field(default_factory=dict, repr=False)

    @property
    def ok(self) -> bool:
        return self.status.ok

    @property
    def P(self) -> float | None:
        """The period in the paper's units (P' = omega0 P) where the system has units (a chain)."""
        return self.info.get("P")

    @property
    def floquet_exponents(self) -> np.ndarray:
        """log(mu) / T (growth rates per unit time; comparable across shooting times)."""
        T = self.info.get("T_shoot", self.period)
        with np.errstate(divide="ignore"):
            return np.log(self.multipliers.astype(complex)) / T

    def summary(self) -> dict:
        """JSON-able summary (no arrays but the multipliers as [re, im] pairs)."""
        return {"kind": self.kind.value, "status": self.status.code, "message": self.status.message,
                "period": self.period, "rotation_rate": self.rotation_rate,
                "rotation_period": self.rotation_period,
                "multipliers": [[float(m.real), float(m.imag)] for m in self.multipliers],
                "trivial_error": self.trivial_error, "stability": self.stability.value,
                "max_nontrivial": self.max_nontrivial, "residual": self.residual,
                "newton_iterations": self.newton_iterations, "krylov_iterations": self.krylov_iterations,
                "flow_maps": self.flow_maps, "seconds": self.seconds, "steps": self.steps,
                **{k: v for k, v in self.info.items() if isinstance(v, (int, float, str, type(None)))}}


class FlowSystem:
    """What :func:`shoot` needs of a system (subclass it or duck-type it).

    Attributes / methods
    --------------------
    n : int                      size of the state vector
    flow(x, T) -> (n,)           phi^T(x), smooth in x and T; raises FlowFailed on failure
    vector_field(x) -> (n,)      dx/dt (only its direction is used: phase condition, collapse test)
    has_symmetry : bool          a continuous one-parameter symmetry group exists
    group_dim : int              1 (SO(2)) or 3 (SO(3)) when has_symmetry
    rotate(x, theta) -> (n,)     its action, theta of shape (group_dim,) (only if has_symmetry)
    generators(x) -> list        [d/dtheta_a rotate(x, theta) at 0 for a < group_dim]
    physical(x)                  the user-facing state (default: x)
    steps                        steps per shooting interval, or None
    """

    n: int = 0
    has_symmetry: bool = False
    group_dim: int = 0
    steps: int | None = None

    def flow(self, x: np.ndarray, T: float) -> np.ndarray:  # pragma: no cover - interface
        raise NotImplementedError

    def vector_field(self, x: np.ndarray) -> np.ndarray:  # pragma: no cover - interface
        raise NotImplementedError

    def rotate(self, x: np.ndarray, theta: float) -> np.ndarray:
        raise NotImplementedError("this system has no continuous symmetry")

    def generators(self, x: np.ndarray) -> list:
        raise NotImplementedError("this system has no continuous symmetry")

    def trivial_multipliers(self, kind: "OrbitKind", theta) -> np.ndarray:
        """The multipliers the symmetries pin (time translation 1; SO(2): 1; SO(3): 1, e^{+-i|theta|})."""
        out = [1.0] if kind.solves_T else []
        if kind.solves_theta:
            out.append(1.0)
            if self.group_dim == 3:
                a = float(np.linalg.norm(theta))
                out += [complex(math.cos(a), math.sin(a)), complex(math.cos(a), -math.sin(a))]
        return np.array(out, dtype=complex)

    def physical(self, x: np.ndarray):
        return x


class ODESystem(FlowSystem):
    """dx/dt = f(x) with the flow map of ``steps`` classical RK4 steps of length T/steps.

    A fixed number of steps makes phi^T smooth in T (an adaptive integrator's step choice is not).

    Parameters
    ----------
    f : callable (n,) -> (n,)
    n : int
    steps : int
        RK4 steps per shooting interval (global error ~ (T/steps)^4).
    rotation : (rotate, generator) or None
        An SO(2) symmetry: rotate(x, theta) -> (n,) for a scalar angle, generator(x) -> (n,).
    """

    def __init__(self, f, n: int, steps: int = 1000, rotation=None):
        if not callable(f):
            raise ValidationError("ODESystem.f", f, "a callable f(x) -> dx/dt")
        self.f = f
        self.n = integer("ODESystem.n", n, 1)
        self.steps = integer("ODESystem.steps", steps, 1, 10_000_000)
        self.has_symmetry = rotation is not None
        self.group_dim = 1 if rotation is not None else 0
        if rotation is not None:
            self._rotate, self._generator = rotation

    def vector_field(self, x):
        return np.asarray(self.f(x), dtype=float)

    def flow(self, x, T):
        f, h = self.f, T / self.steps
        x = np.array(x, dtype=float)
        for _ in range(self.steps):
            k1 = f(x)
            k2 = f(x + 0.5 * h * k1)
            k3 = f(x + 0.5 * h * k2)
            k4 = f(x + h * k3)
            x = x + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
        if not np.all(np.isfinite(x)):
            raise FlowFailed("the RK4 flow map produced non-finite values")
        return x

    def rotate(self, x, theta):
        return np.asarray(self._rotate(x, float(np.ravel(theta)[0])), dtype=float)

    def generators(self, x):
        return [np.asarray(self._generator(x), dtype=float)]


# ------------------------------------------------------------------------------------------
# Newton-Krylov shooting
# ------------------------------------------------------------------------------------------

class _Counted:
    """The system's flow map with a budget and a counter (one tick per flow map)."""

    def __init__(self, system, budget: Budget):
        self.system, self.budget, self.maps = system, budget, 0

    def __call__(self, x, T):
        self.budget.tick(1)
        self.maps += 1
        return checked_flow(self.system, x, T)


def checked_flow(system, x, T):
    """``system.flow(x, T)``, shape (n,), with an integrator's failure (floating-point error,
    overflow) or a non-finite result raised as :class:`FlowFailed` (the one guard of every flow map
    that shooting and orbit continuation evaluate)."""
    try:
        y = system.flow(x, T)
    except FlowFailed:
        raise
    except (FloatingPointError, OverflowError, ZeroDivisionError) as exc:
        raise FlowFailed(f"the flow map failed: {exc}") from None
    if not np.all(np.isfinite(y)):
        raise FlowFailed("the flow map produced non-finite values")
    return y


def _fd_scale(opts, x):
    return opts.fd_eps * max(1.0, float(np.linalg.norm(x)))


def shoot(system, x0, T0: float, *, kind=OrbitKind.PERIODIC, theta0=0.0,
          options: OrbitOptions | None = None, raise_on_failure: bool = True, progress=None,
          info: dict | None = None) -> PeriodicOrbit:
    """Newton-Krylov shooting for a periodic orbit (or relative equilibrium, or equilibrium).

    Parameters
    ----------
    system : FlowSystem
    x0 : array, shape (n,)
        Start (a point near the orbit).
    T0 : float
        Period guess (PERIODIC, RELATIVE_PERIODIC) or the fixed shooting time (the others).
    kind : OrbitKind or its value string
    theta0 : float or array, shape (group_dim,)
        Rotation-angle guess over T0 (RELATIVE_*; for SO(3) the rotation vector).
    options : OrbitOptions
    raise_on_failure : bool
        Raise :class:`SolverError` (result attached) unless the status is ok.
    progress : None, callable(str) or "stderr"
        One line per Newton iteration (through the budget's reporter).
    info : dict
        Extra entries stored in ``PeriodicOrbit.info``.

    Returns
    -------
    PeriodicOrbit
    """
    t_start = time.perf_counter()
    opts = options if options is not None else OrbitOptions()
    if not isinstance(opts, OrbitOptions):
        raise ValidationError("options", opts, "an OrbitOptions")
    kind = OrbitKind(kind) if not isinstance(kind, OrbitKind) else kind
    x = array_real("x0", x0, shape=(system.n,))
    T = real("T0", T0, 0.0, lo_open=True)
    boolean("raise_on_failure", raise_on_failure)
    if kind.solves_theta and not system.has_symmetry:
        raise ValidationError("kind", kind.value, "a kind without rotation (the system has no continuous symmetry)")
    ng = int(system.group_dim) if kind.solves_theta else 0
    theta = np.zeros(ng)
    if ng:
        theta = array_real("theta0", np.broadcast_to(np.asarray(theta0, dtype=float), (ng,)), shape=(ng,))
    budget = Budget(max_units=opts.max_flow_maps, max_seconds=opts.max_seconds, unit="flow maps",
                    progress=progress, progress_every=10.0).start()
    flow = _Counted(system, budget)
    rot = system.rotate if kind.solves_theta else (lambda y, th: y)

    flow_cache = [None]

    def G(x, T, theta, keep=False):
        y = flow(x, T)
        if keep:
            flow_cache[0] = y
        return rot(y, -theta) if kind.solves_theta else y

    history, krylov_total, newton = [], 0, 0
    status = None
    Gx = None
    res = math.nan
    try:
        Gx = G(x, T, theta, keep=True)
        res = float(np.linalg.norm(Gx - x) / max(np.linalg.norm(x), 1e-300))
        history.append(res)
        while True:
            if res <= opts.tol:
                break
            if newton >= opts.max_newton:
                status = OrbitStatus.MAX_NEWTON
                break
            if kind is not OrbitKind.EQUILIBRIUM and _collapsed(system, x, T, opts):
                status = OrbitStatus.COLLAPSED
                break
            newton += 1
            n = system.n
            rhs = np.concatenate([-(Gx - x), np.zeros(int(kind.solves_T) + ng)])
            # bordered columns and phase rows at the current iterate
            cols, rows = [], []
            if kind.solves_T:
                dT = 1e-6 * T
                cols.append((G(x, T + dT, theta) - Gx) / dT)
                fx = system.vector_field(x)
                rows.append(fx / max(np.linalg.norm(fx), 1e-300))
            if ng:
                y = flow_cache[0]
                for a in range(ng):
                    da = np.zeros(ng)
                    da[a] = 1e-7
                    cols.append((system.rotate(y, -(theta + da)) - system.rotate(y, -(theta - da))) / 2e-7)
                for gx in system.generators(x):
                    rows.append(gx / max(np.linalg.norm(gx), 1e-300))
            eps = _fd_scale(opts, x)

            def matvec(v, x=x, T=T, theta=theta, Gx=Gx, cols=cols, rows=rows, eps=eps):
                v = np.asarray(v, dtype=float).ravel()
                dx = v[:n]
                nv = np.linalg.norm(dx)
                out = np.empty(len(v))
                if nv > 0:
                    h = eps / nv
                    out[:n] = (G(x + h * dx, T, theta) - Gx) / h - dx
                else:
                    out[:n] = 0.0
                for j, c in enumerate(cols):
                    out[:n] += c * v[n + j]
                for j, p in enumerate(rows):
                    out[n + j] = p @ dx
                return out

            m = len(rhs)
            A = LinearOperator((m, m), matvec=matvec, dtype=float)
            count = [0]

            def cb(_):
                count[0] += 1

            dz, _info = gmres(A, rhs, rtol=opts.krylov_rtol, atol=0.0, restart=opts.krylov_max, maxiter=1,
                              callback=cb, callback_type="pr_norm")
            krylov_total += count[0]
            if not np.all(np.isfinite(dz)):
                status = OrbitStatus.NO_DECREASE
                break
            # limit the change of T (a Newton step that halves or doubles T is not trusted)
            scale = 1.0
            if kind.solves_T:
                dTn = dz[n]
                if abs(dTn) > opts.max_step_T * T:
                    scale = opts.max_step_T * T / abs(dTn)
            accepted = False
            for _ in range(8):  # backtracking on the residual
                xn = x + scale * dz[:n]
                Tn = T + scale * dz[n] if kind.solves_T else T
                thn = theta + scale * dz[n + int(kind.solves_T):] if ng else theta
                try:
                    Gn = G(xn, Tn, thn, keep=True)
                except FlowFailed:
                    scale *= 0.5
                    continue
                resn = float(np.linalg.norm(Gn - xn) / max(np.linalg.norm(xn), 1e-300))
                if resn < (1.0 - 1e-4 * scale) * res:
                    accepted = True
                    break
                scale *= 0.5
            if not accepted:
                status = OrbitStatus.NO_DECREASE
                break
            x, T, theta, Gx, res = xn, Tn, thn, Gn, resn
            history.append(res)
            budget.report(f"  Newton {newton}: residual {res:.3e}, T = {T:.10g}, theta = {np.round(theta, 10)}, "
                          f"{count[0]} GMRES iterations, {flow.maps} flow maps")
    except BudgetExceeded:
        status = OrbitStatus.BUDGET
    except FlowFailed:
        status = OrbitStatus.FLOW_FAILED

    # multipliers at the final iterate (converged only: the monodromy of a non-orbit means nothing)
    mult = np.zeros(0, dtype=complex)
    triv = np.zeros(0, dtype=complex)
    triv_err, max_nt, stab = math.nan, math.nan, Stability.UNKNOWN
    info = dict(info or {})
    if status is None and opts.n_multipliers > 0:
        try:
            mult = floquet_multipliers(system, x, T, theta if kind.solves_theta else None, opts, flow=flow)
            expected = system.trivial_multipliers(kind, theta)
            if kind is OrbitKind.EQUILIBRIUM and system.has_symmetry:
                # an equilibrium moved by the group (e.g. the straight chain tilted by SO(3)) comes
                # in a family: one multiplier 1 per independent infinitesimal rotation J_a x
                G = np.stack(system.generators(x), axis=1)
                sv = np.linalg.svd(G, compute_uv=False)
                rank = int(np.sum(sv > 1e-8 * max(1.0, float(np.linalg.norm(x)))))
                expected = np.ones(rank, dtype=complex)
            triv, triv_err, max_nt, stab, info["nontrivial"] = _classify(mult, expected, opts)
        except BudgetExceeded:
            status = OrbitStatus.BUDGET
        except FlowFailed:
            status = OrbitStatus.FLOW_FAILED
        except ArpackNoConvergence as exc:
            info["arpack"] = str(exc)
    if status is None:
        if kind is OrbitKind.EQUILIBRIUM:
            status = OrbitStatus.EQUILIBRIUM
        elif _collapsed(system, x, T, opts):
            status = OrbitStatus.COLLAPSED
        elif triv.size and not (triv_err <= opts.trivial_tol):
            status = OrbitStatus.TRIVIAL_MULTIPLIER
        else:
            status = OrbitStatus.CONVERGED
    if kind.solves_theta:
        Omega = float(theta[0]) / T if ng == 1 else float(np.linalg.norm(theta)) / T
        rot_period = 2 * math.pi / abs(Omega) if Omega != 0 else math.inf
    else:
        Omega = rot_period = None
    # the lab-frame period: of the rotation for a relative equilibrium, none for an equilibrium
    period = {OrbitKind.EQUILIBRIUM: math.inf, OrbitKind.RELATIVE_EQUILIBRIUM: rot_period}.get(kind, T)
    info["T_shoot"] = T
    info["theta"] = (float(theta[0]) if ng == 1 else [float(t) for t in theta]) if ng else None
    result = PeriodicOrbit(
        state=system.physical(x), vector=x, kind=kind, period=period, rotation_rate=Omega,
        rotation_period=rot_period, multipliers=mult, trivial_multipliers=triv, trivial_error=triv_err,
        stability=stab, max_nontrivial=max_nt, residual=res, newton_iterations=newton,
        krylov_iterations=krylov_total, flow_maps=flow.maps, residual_history=tuple(history), status=status,
        seconds=time.perf_counter() - t_start, steps=getattr(system, "steps", None), info=info)
    if raise_on_failure and not status.ok:
        raise SolverError(f"shoot ({kind.value}): {status.code}: {status.message} (residual {res:.3g} after "
                          f"{newton} Newton iterations, {flow.maps} flow maps)", result)
    return result


def _collapsed(system, x, T, opts) -> bool:
    f = system.vector_field(x)
    return float(np.linalg.norm(f)) * T / max(float(np.linalg.norm(x)), 1e-300) < opts.collapse_tol


def _classify(mult, expected, opts):
    """Trivial multipliers (each expected value's nearest computed one), their error, the largest
    other modulus, the verdict."""
    left = list(range(len(mult)))
    picked, err = [], 0.0
    for e in expected:
        if not left:
            err = math.inf
            break
        j = min(left, key=lambda i: abs(mult[i] - e))
        err = max(err, abs(mult[j] - e))
        picked.append(j)
        left.remove(j)
    triv = mult[picked]
    rest = mult[left]
    triv_err = float(err) if len(expected) else 0.0
    max_nt = float(np.max(np.abs(rest))) if rest.size else 0.0
    if max_nt < 1.0 - opts.stability_tol:
        stab = Stability.STABLE
    elif max_nt > 1.0 + opts.stability_tol:
        stab = Stability.UNSTABLE
    else:
        stab = Stability.CRITICAL
    return triv, triv_err, max_nt, stab, rest


def monodromy_operator(system, x, T, theta=None, options: OrbitOptions | None = None, *, flow=None):
    """The LinearOperator v -> R(-theta) D phi^T(x) v (central differences), shape (n, n)."""
    opts = options if options is not None else OrbitOptions()
    flow = flow if flow is not None else system.flow
    n = system.n
    eps = _fd_scale(opts, x) * 10.0  # central differences: error ~ eps^2, rounding ~ 1e-16 / eps

    def G(y):
        z = flow(y, T)
        return system.rotate(z, -theta) if theta is not None else z

    def mv(v):
        v = np.asarray(v).ravel()
        if np.iscomplexobj(v):
            return mv(v.real) + 1j * mv(v.imag)
        nv = np.linalg.norm(v)
        if nv == 0:
            return np.zeros(n)
        h = eps / nv
        return (G(x + h * v) - G(x - h * v)) / (2 * h)

    return LinearOperator((n, n), matvec=mv, dtype=float)


def floquet_multipliers(system, x, T, theta=None, options: OrbitOptions | None = None, *, flow=None):
    """Leading ``options.n_multipliers`` eigenvalues of the monodromy, by decreasing modulus.

    Dense (n central-difference columns, ``numpy.linalg.eigvals``) for n <= dense_max, else
    Arnoldi (``scipy.sparse.linalg.eigs``, which='LM') on :func:`monodromy_operator`.
    Returns ndarray of complex, shape (min(k, n),).
    """
    opts = options if options is not None else OrbitOptions()
    op = monodromy_operator(system, x, T, theta, opts, flow=flow)
    n = system.n
    k = opts.n_multipliers
    if n <= max(opts.dense_max, k + 2):
        Mtx = np.column_stack([op.matvec(e) for e in np.eye(n)])
        mu = np.linalg.eigvals(Mtx)
    else:
        mu = eigs(op, k=k, which="LM", tol=1e-10, ncv=min(n - 1, max(2 * k + 1, 20)),
                  maxiter=200, return_eigenvectors=False)
    mu = np.asarray(mu, dtype=complex)
    mu = mu[np.argsort(-np.abs(mu), kind="stable")]
    return mu[:k]


def find_orbit(system, x0, period: float, *, kind: str = "auto", theta0=None,
               options: OrbitOptions | None = None, equilibrium_tol: float = 1e-8,
               raise_on_failure: bool = True, progress=None) -> PeriodicOrbit:
    """:func:`shoot` with the kind chosen from the start (the generic ``periodic_orbit``).

    ``kind="auto"``: EQUILIBRIUM if |f(x0)| period / |x0| <= equilibrium_tol (the start does not
    move on the time scale of the guess), else RELATIVE_EQUILIBRIUM if the system has a
    continuous symmetry (theta0 then defaults to the least-squares fit of f(x0) by the
    generators, times ``period``), else PERIODIC.  ``period`` is the period guess (or the
    shooting time of an equilibrium / relative equilibrium).
    """
    kind = choice("kind", kind, ("auto",) + tuple(k.value for k in OrbitKind))
    real("equilibrium_tol", equilibrium_tol, 0.0, 1.0)
    x = array_real("x0", x0, shape=(system.n,))
    T = real("period", period, 0.0, lo_open=True)
    if kind == "auto":
        f = system.vector_field(x)
        if float(np.linalg.norm(f)) * T / max(float(np.linalg.norm(x)), 1e-300) <= equilibrium_tol:
            kind = "equilibrium"
        elif system.has_symmetry:
            kind = "relative_equilibrium"
        else:
            kind = "periodic"
    okind = OrbitKind(kind)
    if okind.solves_theta and theta0 is None:
        f = system.vector_field(x)
        A = np.stack(system.generators(x), axis=1)
        omega, *_ = np.linalg.lstsq(A, f, rcond=None)
        theta0 = omega * T
    return shoot(system, x, T, kind=okind, theta0=0.0 if theta0 is None else theta0, options=options,
                 raise_on_failure=raise_on_failure, progress=progress)


def usable_orbit(o: PeriodicOrbit) -> bool:
    """A point a continuation or a refinement may build on: converged, or converged in the residual
    with the trivial multiplier off by more than trivial_tol (the flow map's discretisation)."""
    return o.ok or o.status is OrbitStatus.TRIVIAL_MULTIPLIER


def refine_orbit(family_of_steps, lam, orbit: PeriodicOrbit, *, options: OrbitOptions | None = None,
                 trivial_tol: float = 1e-6, max_refine: int = 2, shots: list | None = None,
                 progress=None) -> PeriodicOrbit:
    """Re-shoot ``orbit`` (at parameter ``lam``) with 2 M, 4 M, ... steps until its trivial multiplier
    is 1 to ``trivial_tol`` (at most ``max_refine`` doublings; the last usable result is returned
    whatever its status, so the caller sees ``trivial_multiplier_off`` if refining did not suffice).

    Without a symmetry that pins it, the time-translation multiplier of a discrete flow map of M
    steps is 1 only to the integrator's order (docs/orbits.md), so refining M is how the status's
    contract ``|mu_trivial - 1| <= 1e-6`` is met.

    family_of_steps : callable (lam, steps) -> FlowSystem
        E.g. ``lambda h, M: chain_family(scene, steps=M)(h)``; a system with
        ``start_vector(state, dt)`` is started from the orbit's physical state, any other from its
        vector.
    shots : list, optional
        Every re-shot orbit is appended (the caller's record of the refinement).
    """
    trivial_tol = real("trivial_tol", trivial_tol, 0.0, 1.0, lo_open=True)
    max_refine = integer("max_refine", max_refine, 0, 8)
    o = orbit
    k = 0
    while usable_orbit(o) and not (o.trivial_error <= trivial_tol) and k < max_refine and o.steps:
        M = 2 * o.steps
        system = family_of_steps(lam, M)
        T = float(o.info.get("T_shoot", o.period))
        x = system.start_vector(np.asarray(o.state), T / M) if hasattr(system, "start_vector") else o.vector
        theta0 = (o.rotation_rate or 0.0) * T if o.kind.solves_theta else 0.0
        if callable(progress):
            progress(f"  refine: trivial multiplier off by {o.trivial_error:.3g}; re-shooting with {M} steps "
                     f"(dt = {T / M:.6g})")
        info = {k_: v for k_, v in o.info.items() if k_ in ("omega0", "rho0", "integrator", "scene", "kernel")}
        o2 = shoot(system, x, T, kind=o.kind, theta0=theta0, options=options, raise_on_failure=False,
                   progress=progress, info=dict(info, dt=T / M, steps=M))
        if shots is not None:
            shots.append(o2)
        if not usable_orbit(o2):
            break
        o = o2
        k += 1
    return o
