"""``solve_wave``: one travelling wave (Eq. sphericalmotion + Eq. alpha_constraint) by solve_bvp."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:  # type hints only
    from wavefamily._typing import Progress

import enum
import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy.integrate import simpson, solve_bvp, solve_ivp

from wavefamily import _validate as V
from wavefamily.bvp.guesses import Guess, helix_guess, planar_closed_form_guess, pq_guess
from wavefamily.bvp.problem import (PLANE_STATES, PlanarSolution, PlaneSolution, WaveFamily, parse_family, plane_bc,
                                    plane_jac, plane_rhs, planar_bc, planar_embed, planar_jac, planar_rhs, wave_bc,
                                    wave_bc_jac, wave_jac, wave_rhs)
from wavefamily.errors import SolverError

__all__ = ["WaveOptions", "WaveStatus", "WaveSolution", "solve_wave", "wave_diagnostics",
           "wave_continuation_problem", "shooting_jacobian", "planar_energy_ratio_for_alpha", "planar_alpha_range",
           "planar_continuation_problem", "plane_continuation_problem", "SEPARATRIX_SWITCH"]

# Within this distance of the separatrix (|E/g - 1| < SEPARATRIX_SWITCH) a planar wave given by
# E/g is solved at the alpha the closed form gives for that E/g (wavefamily.pendulum.alpha):
# there d alpha / d(E/g) ~ 1 / (|1 - E/g| log^2 |1 - E/g|) makes the E/g condition
# ill-conditioned (a bc residual of 1e-8 moves alpha by ~1e-2 at 1e-12), while the alpha
# condition is well conditioned.  Measured at E/g = 1 + 1e-6, tol 1e-8: 15231 nodes by E/g,
# 3753 by alpha (scripts/bench_bvp.py --hard).
SEPARATRIX_SWITCH = 1e-4


@dataclass(frozen=True)
class WaveOptions:
    """Options of :func:`solve_wave` (validated through :mod:`wavefamily._validate`).

    Attributes
    ----------
    tol : float
        solve_bvp ``tol``: on each mesh interval the rms of the relative collocation
        residual ``r / (1 + |f|)`` is below it (period of xi = 1).  > 0 (a huge tol keeps the
        starting mesh: the order test uses that).
    bc_tol : float or None
        solve_bvp ``bc_tol`` (max-norm of the boundary residuals); None: equal to ``tol``.
    max_nodes : int
        Node limit of solve_bvp (10 ... 10^6); exceeding it is status MAX_NODES.
    nodes : int
        Nodes of the starting guess mesh (5 ... max_nodes).
    unfold_tol : float
        The unfolding parameters beta, gamma (units 1/xi at period 1) must come out with
        |beta|, |gamma| <= unfold_tol, else status UNFOLDING_NONZERO.
    constraint_tol : float or None
        max over the mesh (and midpoints) of ||w| - 1| must be <= constraint_tol, else status
        CONSTRAINT_VIOLATED.  None (default): ``100 * tol`` (measured ||w| - 1| is 1e-3 to
        1e-1 of tol: |w| = 1 is held by the collocation, see wavefamily.bvp.problem).
    max_seconds : float or None
        Wall-time budget of the solve (default 120 s; None: no limit).  Checked at every
        right-hand-side evaluation of solve_bvp; when spent the solve stops with status
        BUDGET_EXCEEDED.
    progress : callable, "stderr" or None
        Progress lines (``progress(message)``, at most every 10 s) while a solve runs long;
        None (default): silent.
    formulation : {"auto", "sphere", "pendulum"}
        "sphere": the 9-state problem of :mod:`wavefamily.bvp.problem` for every family.
        "pendulum": the planar form (theta, theta', q_x, q_z) with analytic Jacobians, planar
        families only.  "auto" (default): "pendulum" for planar waves within SEPARATRIX_SWITCH
        of the separatrix, "sphere" otherwise (see the comment in ``_solve``).
        Both give the same WaveSolution (9 states on the mesh; the planar one embedded).
    raise_on_failure : bool
        Raise :class:`SolverError` with the WaveSolution attached (default) or return it.
    """

    tol: float = 1e-8
    bc_tol: float | None = None
    max_nodes: int = 20000
    nodes: int = 200
    unfold_tol: float = 1e-5
    constraint_tol: float | None = None
    max_seconds: float | None = 120.0
    progress: Callable | str | None = None
    formulation: str = "auto"
    raise_on_failure: bool = True

    def __post_init__(self):
        V.real("WaveOptions.tol", self.tol, 0.0, lo_open=True)
        V.real("WaveOptions.unfold_tol", self.unfold_tol, 0.0, lo_open=True)
        if self.constraint_tol is not None:
            V.real("WaveOptions.constraint_tol", self.constraint_tol, 0.0, lo_open=True)
        if self.bc_tol is not None:
            V.real("WaveOptions.bc_tol", self.bc_tol, 0.0, lo_open=True)
        V.integer("WaveOptions.max_nodes", self.max_nodes, 10, 10**6)
        V.integer("WaveOptions.nodes", self.nodes, 5, self.max_nodes)
        if self.max_seconds is not None:
            V.real("WaveOptions.max_seconds", self.max_seconds, 0.0, lo_open=True)
        if not (self.progress is None or self.progress == "stderr" or callable(self.progress)):
            raise V.ValidationError("WaveOptions.progress", self.progress, 'None, "stderr" or a callable')
        V.choice("WaveOptions.formulation", self.formulation, ("auto", "sphere", "pendulum"))
        V.boolean("WaveOptions.raise_on_failure", self.raise_on_failure)


class WaveStatus(enum.Enum):
    """Outcome of :func:`solve_wave`; ``.message`` says what to do."""

    SUCCESS = "converged: collocation residual below tol, unfolding ~0, |w| = 1 held"
    MAX_NODES = "solve_bvp needed more than max_nodes mesh nodes: raise max_nodes or loosen tol"
    SINGULAR_JACOBIAN = ("solve_bvp met a singular Jacobian: the BVP is degenerate here (a bifurcation, "
                         "alpha -> 0 on the helix, or a poor guess); move the parameter or give a guess")
    BC_TOLERANCE = "solve_bvp could not meet bc_tol: loosen bc_tol or tighten tol"
    NONFINITE = "the iteration produced non-finite values: give a better guess"
    UNFOLDING_NONZERO = ("converged to an orbit of the unfolded (non-conservative) system: beta or gamma "
                         "is not ~0, so this is not a solution of Eq. sphericalmotion; give a better guess")
    CONSTRAINT_VIOLATED = "|w| = 1 is violated beyond constraint_tol: tighten tol or raise max_nodes"
    DEGENERATE = ("converged to a degenerate orbit (g <= 0 or a non-finite E/g on a planar branch, e.g. the "
                  "straight filament with g = 0): give a better guess")
    BUDGET_EXCEEDED = "the wall-time budget (WaveOptions.max_seconds) was used up before solve_bvp finished"
    ALPHA_UNRESOLVED = ("the orbit converged but |alpha| is below the rounding floor of its quadrature "
                        "(~1e-16 absolute) divided by tol, so alpha is not resolved to tol relative: on the "
                        "rotating branch alpha ~ 1/(4 E/g); use wavefamily.pendulum.alpha there")

    @property
    def message(self) -> str:
        return self.value

    @property
    def ok(self) -> bool:
        return self is WaveStatus.SUCCESS


_SCIPY_STATUS = {0: WaveStatus.SUCCESS, 1: WaveStatus.MAX_NODES, 2: WaveStatus.SINGULAR_JACOBIAN,
                 3: WaveStatus.BC_TOLERANCE}


@dataclass(frozen=True)
class WaveSolution:
    """One travelling wave, Eq. sphericalmotion over one period xi in [0, 1].

    Attributes
    ----------
    family : str
        "librating", "rotating", "helix" or "p/q".
    parameter : str
        Which quantity was prescribed: "alpha" or "energy_ratio".
    status : WaveStatus
    x : numpy.ndarray, shape (m,)
        Mesh in xi (period 1).
    y : numpy.ndarray, shape (9, m)
        (w, w', q) on the mesh; q(xi) = int_0^xi w.
    sol : callable
        ``sol(xi)`` -> shape (9, len(xi)): the C^1 cubic interpolant of solve_bvp.
    p : numpy.ndarray, shape (3,) or (4,)
        All BVP parameters (g, beta[, gamma], lam).
    g : float
        g at period 1 (Eq. sphericalmotion's integration constant; carries the scale).
    beta, gamma : float
        Unfolding parameters (must be ~0; gamma is 0 where not an unknown).
    alpha : float
        <w_z> = q_z(1) (Eq. alpha_constraint); the travelling wave has h = alpha.
    energy_ratio : float
        E/g (scale-free).
    energy : float
        E = |w'|^2 / 2 + g w_z at period 1 (mean over the mesh).
    Lz : float
        Angular momentum w_x w_y' - w_y w_x' at period 1 (mean).
    Lz_natural : float
        L_z / sqrt|g|: the scale-free angular momentum (natural units |g| = 1).
    period : float
        The period in xi, 1 by construction.
    period_natural : float
        The period in natural units |g| = 1: sqrt|g| (inf if g = 0).
    mean_w : numpy.ndarray, shape (3,)
        <w> = q(1); <w_x>, <w_y> ~ 0 shows <w> is along k.
    norm_w_error : float
        max ||w| - 1| over mesh nodes and midpoints.
    energy_drift, Lz_drift : float
        ptp of E and L_z over the same points, relative to max(|E|, |g|) and max |w'|.
    constraint_error : float
        |q_z(1) - Simpson quadrature of w_z| (the integral constraint held by the states).
    closure_error : float
        max |(w, w')(1) - (w, w')(0)| relative to max(1, max|w'|).
    rms_residual : float
        max over intervals of solve_bvp's relative rms collocation residual.
    bc_residual : float
        max |bc| at the solution.
    niter : int
        Newton iterations of solve_bvp.
    nfev : int
        Evaluations of the right-hand side (each on a whole mesh).
    nodes : int
        Final mesh size.
    options : WaveOptions
    message : str
        The status message (and solve_bvp's own).
    """

    family: str
    parameter: str
    status: WaveStatus
    x: np.ndarray
    y: np.ndarray
    sol: Callable
    p: np.ndarray
    g: float
    beta: float
    gamma: float
    alpha: float
    energy_ratio: float
    energy: float
    Lz: float
    Lz_natural: float
    period: float
    period_natural: float
    mean_w: np.ndarray
    norm_w_error: float
    energy_drift: float
    Lz_drift: float
    constraint_error: float
    closure_error: float
    rms_residual: float
    bc_residual: float
    niter: int
    nfev: int
    nodes: int
    options: WaveOptions
    message: str

    @property
    def w(self) -> np.ndarray:
        """Tangent on the mesh, shape (3, m)."""
        return self.y[0:3]

    def tension(self, xi) -> np.ndarray:
        """T(xi) = g w_z - |w'|^2 (the T' of Eq. sphericalmotion), shape (len(xi),)."""
        Y = self.sol(np.asarray(xi, dtype=float))
        return self.g * Y[2] - np.sum(Y[3:6] ** 2, axis=0)


def wave_diagnostics(family: WaveFamily, sol, p, x) -> dict:
    """Observables and invariant checks of a BVP solution (also the Branch observables).

    Parameters
    ----------
    family : WaveFamily
    sol : callable
        ``sol(xi)`` -> shape (9, len(xi)).
    p : numpy.ndarray, shape (3,) or (4,)
    x : numpy.ndarray, shape (m,)
        The mesh; diagnostics use the nodes and the interval midpoints.
    """
    xf = np.unique(np.concatenate([x, 0.5 * (x[1:] + x[:-1])]))
    Y = sol(xf)
    w, v = Y[0:3], Y[3:6]
    g = float(p[0])
    E = 0.5 * np.sum(v * v, axis=0) + g * w[2]
    Lz = w[0] * v[1] - w[1] * v[0]
    vmax = float(np.max(np.sqrt(np.sum(v * v, axis=0))))
    Emean = float(np.mean(E))
    q1 = Y[6:9, -1]
    alpha = float(q1[2])
    with np.errstate(divide="ignore"):
        e_ratio = Emean / g if g != 0.0 else math.copysign(math.inf, Emean)
    ends = np.abs(Y[:6, -1] - Y[:6, 0])
    return {
        "alpha": alpha,
        "energy_ratio": float(e_ratio),
        "g": g,
        "beta": float(p[1]),
        "gamma": float(p[2]) if family.unfold_Lz else 0.0,
        "energy": Emean,
        "Lz": float(np.mean(Lz)),
        "Lz_natural": float(np.mean(Lz)) / math.sqrt(abs(g)) if g != 0.0 else math.inf,
        "period_natural": math.sqrt(abs(g)),
        "mean_wx": float(q1[0]),
        "mean_wy": float(q1[1]),
        "norm_w_error": float(np.max(np.abs(np.sqrt(np.sum(w * w, axis=0)) - 1.0))),
        "energy_drift": float(np.ptp(E)) / max(abs(Emean), abs(g), 1e-300),
        "Lz_drift": float(np.ptp(Lz)) / max(vmax, 1e-300),
        "constraint_error": abs(alpha - float(simpson(w[2], x=xf))),
        "closure_error": float(np.max(ends)) / max(1.0, vmax),
    }


def wave_continuation_problem(family, parameter: str = "alpha", unfold_tol: float = 1e-6):
    """The :class:`~wavefamily.continuation.ContinuationProblem` of a family, lam = p[-1].

    Arclength weights: w (the shape) and lam only.  g, w' and the unfolding parameters are
    left out: g = P_nat^2 and |w'| ~ P_nat carry the period in natural units, which diverges
    at the separatrix and must not make the step collapse.  A point whose unfolding
    parameters exceed ``unfold_tol`` in modulus is rejected (not a solution of Eq.
    sphericalmotion: near a circular orbit the unfolded system has spurious periodic orbits
    with gamma = -beta Omega, on which the unfolding force vanishes).
    """
    if not (math.isfinite(unfold_tol) and unfold_tol > 0):
        raise ValueError(f"unfold_tol must be finite and > 0, got {unfold_tol!r}")
    from wavefamily.continuation.driver import ContinuationProblem

    fam = parse_family(family)
    unfold = fam.unfold_Lz
    k = fam.nparams

    def fun(x, y, p):
        return wave_rhs(x, y, p, unfold)

    def fun_jac(x, y, p):
        return wave_jac(x, y, p, unfold)

    def observe(sol, p, x):
        return wave_diagnostics(fam, sol, p, x)

    def admissible(data):
        worst = max(abs(data["beta"]), abs(data["gamma"]))
        return None if worst <= unfold_tol else f"unfolding parameter {worst:.3g} > {unfold_tol:g}"

    return ContinuationProblem(fun=fun, bc=wave_bc(fam, parameter), n=9, k=k, index=k - 1,
                               state_weights=(1.0, 1.0, 1.0) + (0.0,) * 6,
                               param_weights=(0.0,) * (k - 1) + (1.0,), observe=observe,
                               admissible=admissible, fun_jac=fun_jac, bc_jac=wave_bc_jac(fam, parameter),
                               name=f"{fam.name} in {parameter}")


def plane_continuation_problem(kind: str, parameter: str = "energy_ratio", e_weight: float = 1.0,
                               unfold_tol: float = 1e-6):
    """The 9-state problem of a planar family restricted to its x-z plane (6 states,
    :func:`wavefamily.bvp.problem.plane_rhs`) as a ContinuationProblem, lam = p[2], with analytic
    ``fun_jac`` / ``bc_jac``.

    It is :func:`wave_continuation_problem` without the three states that vanish on a planar
    wave: solve_bvp sees the same residuals and picks the same meshes (module comment in
    :mod:`wavefamily.bvp.problem`), on a collocation system of 6 instead of 9 states per node.
    Weights as there: w (the shape) and lam (weight ``e_weight``); ``observe`` gives the same
    observables (the solution embedded: :class:`~wavefamily.bvp.problem.PlaneSolution`); points
    with |beta| > ``unfold_tol`` are rejected.
    """
    from wavefamily.continuation.driver import ContinuationProblem

    V.choice("kind", kind, ("librating", "rotating"))
    V.choice("parameter", parameter, ("alpha", "energy_ratio"))
    V.real("e_weight", e_weight, 0.0, lo_open=True)
    fam = parse_family(kind)
    bc, bc_jac = plane_bc(kind, parameter)

    def observe(sol, p, x):
        return wave_diagnostics(fam, PlaneSolution(sol), p, x)

    def admissible(data):
        return None if abs(data["beta"]) <= unfold_tol else f"unfolding parameter {data['beta']:.3g} > {unfold_tol:g}"

    return ContinuationProblem(fun=plane_rhs, bc=bc, n=6, k=3, index=2, state_weights=(1.0, 1.0, 0.0, 0.0, 0.0, 0.0),
                               param_weights=(0.0, 0.0, e_weight), observe=observe, admissible=admissible,
                               fun_jac=plane_jac, bc_jac=bc_jac, name=f"{kind} branch in {parameter}")


def planar_continuation_problem(kind: str, parameter: str = "energy_ratio", e_weight: float = 1.0):
    """The :class:`~wavefamily.continuation.ContinuationProblem` of a planar branch in the
    4-state pendulum form (:func:`wavefamily.bvp.problem.planar_rhs`), lam = p[1], with the
    analytic ``fun_jac`` / ``bc_jac``.

    Arclength weights: theta (the shape; at xi = 0 it is the amplitude theta_max of a libration
    and 0 for a rotation, fixed by the phase) and lam with weight ``e_weight``; theta', q and g
    are left out (g = P_nat^2 diverges at the separatrix).  ``observe`` gives the same
    observables as the 9-state problem (the solution embedded: :class:`PlanarSolution`), so
    Branch.data has the same keys (beta = gamma = 0: no unfolding is needed).
    """
    from wavefamily.continuation.driver import ContinuationProblem

    V.choice("kind", kind, ("librating", "rotating"))
    V.choice("parameter", parameter, ("alpha", "energy_ratio"))
    V.real("e_weight", e_weight, 0.0, lo_open=True)
    fam = parse_family(kind)
    bc, bc_jac = planar_bc(kind, parameter)

    def observe(sol, p, x):
        return wave_diagnostics(fam, PlanarSolution(sol), np.array([p[0], 0.0, p[1]]), x)

    return ContinuationProblem(fun=planar_rhs, bc=bc, n=4, k=2, index=1, state_weights=(1.0, 0.0, 0.0, 0.0),
                               param_weights=(0.0, e_weight), observe=observe, fun_jac=planar_jac, bc_jac=bc_jac,
                               name=f"{kind} branch in {parameter} (pendulum form)")


def planar_alpha_range(kind: str) -> tuple:
    """The alpha a planar branch reaches with E/g a double: ``(lo, hi)``, open at both ends.

    From the closed form (:func:`wavefamily.pendulum.alpha`): librating alpha rises from -1 (the
    bottom, E/g -> -1) to alpha(1 - 2^-53) = 0.89955 at the double next to the separatrix;
    rotating alpha falls from alpha(1 + 2^-52) = 0.89940 to alpha(1e300) = 2.5e-301.  The exact
    branches approach 1 only logarithmically (1 - alpha ~ 4 / ln(16 / |1 - E/g|)), so alpha
    above these values needs E/g closer to 1 than any double.
    """
    from wavefamily.pendulum import alpha as alpha_cf

    if kind == "librating":
        return -1.0, float(alpha_cf(float(np.nextafter(1.0, 0.0))))
    if kind == "rotating":
        return float(alpha_cf(1e300)), float(alpha_cf(float(np.nextafter(1.0, 2.0))))
    raise V.ValidationError("kind", kind, "'librating' or 'rotating'")


def planar_energy_ratio_for_alpha(kind: str, alpha: float) -> float:
    """E/g of the planar orbit with <w_z> = alpha: the closed form inverted
    (:func:`wavefamily.pendulum.energy_ratio`, a bracketed root solve of ~40 evaluations, ~1 ms).

    Raises ValidationError if alpha is outside :func:`planar_alpha_range` (naming the range).
    """
    from wavefamily.pendulum import energy_ratio

    lo, hi = planar_alpha_range(kind)
    a = V.real("alpha", alpha)
    if not lo < a < hi:
        reason = ("alpha beyond the branch maximum: it needs E/g closer to the separatrix than a double"
                  if a >= hi else "below the branch minimum")
        raise V.ValidationError("alpha", alpha, f"in ({lo:.6g}, {hi:.6g}) on the {kind} branch", reason)
    return float(energy_ratio(a, kind))


def _default_guess(fam: WaveFamily, parameter: str, value: float, nodes: int) -> Guess:
    if fam.kind in ("librating", "rotating"):
        e = value if parameter == "energy_ratio" else planar_energy_ratio_for_alpha(fam.kind, value)
        return planar_closed_form_guess(fam.kind, e, nodes)
    if fam.kind == "helix":
        if parameter != "alpha":
            raise V.ValidationError("energy_ratio", value, "not given for the helix family (pass alpha=...)")
        return helix_guess(value, nodes)
    raise V.ValidationError("guess", None, f"a starting guess for (p, q) waves at a given {parameter}: use "
                            "trace_family or pass guess= (e.g. wavefamily.bvp.guesses.pq_guess)",
                            "(p, q) waves need a starting guess")


def _check_guess(guess, fam: WaveFamily) -> None:
    """A Guess or WaveSolution (anything with a mesh x (m,), states y (9, m), g and, for the
    planar families, energy_ratio): refused before any work with a message naming ``guess``."""
    valid = "a Guess or WaveSolution (mesh x of shape (m,), states y of shape (9, m), finite g)"
    if not all(hasattr(guess, a) for a in ("x", "y", "g")):
        raise V.ValidationError("guess", guess, valid)
    # non-finite entries are not refused here: they are reported as status NONFINITE (test_bvp)
    x = V.array_real("guess.x", guess.x, shape=(-1,), finite=False)
    V.array_real("guess.y", guess.y, shape=(9, len(x)), finite=False)
    if len(x) < 2:
        raise V.ValidationError("guess.x", f"<mesh of {len(x)} nodes>", "a mesh of at least 2 nodes")
    V.real("guess.g", guess.g, finite=False)
    if fam.kind in ("librating", "rotating"):
        V.real("guess.energy_ratio", getattr(guess, "energy_ratio", None), finite=False)


def _check_request(fam: WaveFamily, alpha, energy_ratio):
    """Validate the prescribed value; returns (parameter, value)."""
    if (alpha is None) == (energy_ratio is None):
        raise V.ValidationError("alpha/energy_ratio", (alpha, energy_ratio), "exactly one of alpha= or energy_ratio=")
    parameter = "alpha" if alpha is not None else "energy_ratio"
    if parameter == "alpha":
        value = V.real("alpha", alpha, -1.0, 1.0, lo_open=True, hi_open=True)
        if fam.kind in ("librating", "rotating"):
            planar_energy_ratio_for_alpha(fam.kind, value)  # raises with the reachable range
        if fam.kind == "rotating" and not value > 0.0:
            raise V.ValidationError("alpha", alpha, "0 < alpha < 1 on the rotating branch")
        if fam.kind == "helix" and value == 0.0:
            raise V.ValidationError("alpha", alpha, "alpha != 0 for the helix",
                                    "degenerate: g = 0, every great circle")
    else:
        if fam.kind == "librating":
            value = V.real("energy_ratio", energy_ratio, -1.0, 1.0, lo_open=True, hi_open=True)
        elif fam.kind == "rotating":
            value = V.real("energy_ratio", energy_ratio, 1.0, 1e300, lo_open=True)
        else:
            value = V.real("energy_ratio", energy_ratio)
    return parameter, value


def solve_wave(family: str, *, alpha: float | None = None, energy_ratio: float | None = None,
               options: WaveOptions = WaveOptions(), guess: object = None, max_seconds: float | None = None,
               progress: Progress = None) -> WaveSolution:
    """Solve for one travelling wave of a family at prescribed alpha or E/g.

    Parameters
    ----------
    family : str or WaveFamily
        "librating", "rotating", "helix" or "p/q" (e.g. "2/3").
    alpha, energy_ratio : float
        Exactly one: <w_z> (Eq. alpha_constraint) or E/g.  Librating: -1 < E/g < 1, alpha in
        ``planar_alpha_range("librating")`` = (-1, 0.89955); rotating: 1 < E/g <= 1e300, alpha in
        (2.5e-301, 0.89940) (the alpha range is what E/g reaches as a double, see
        :func:`planar_alpha_range`); helix: alpha only, -1 < alpha < 1, alpha != 0 (degenerate:
        all great circles); (p, q): needs ``guess``.
        A planar wave given by alpha is started from the closed-form orbit at the E/g of
        :func:`wavefamily.pendulum.energy_ratio` (not searched for) and solved at that alpha.
        A planar wave given by E/g within ``SEPARATRIX_SWITCH`` = 1e-4 of the separatrix is
        solved at the closed-form alpha of that E/g (``parameter`` is then "alpha"): there the
        E/g condition is ill-conditioned (module constant's comment); the solution's measured
        ``energy_ratio`` is resolved to ~1e-10 only at tol 1e-8.
    options : WaveOptions
    guess : Guess or WaveSolution, optional
        Starting guess (mesh, states, g).  Default: the closed-form orbit (planar,
        :func:`wavefamily.bvp.guesses.planar_closed_form_guess`) or the exact circle (helix).
    max_seconds : float, optional
        Overrides ``options.max_seconds`` (the wall-time budget, default 120 s).
    progress : callable or "stderr", optional
        Overrides ``options.progress``.

    Limits and times (measured on the shared 2-core machine, tol 1e-8, docs/bvp.md):
    every call returns or raises within ``max_seconds``.  Rotating E/g up to 1e300 converges in
    ~1 s; above E/g ~ 1e7 alpha ~ 1/(4 E/g) is below 2.2e-16 / tol and the status is
    ALPHA_UNRESOLVED (orbit attached).  E/g within 1e-12 of the separatrix: rotating solves
    (alpha condition, ~5000 nodes, a few s); librating needs more than the default 20000 nodes
    (MAX_NODES, within ~30 s): use ``WaveOptions(max_nodes=...)`` or a looser tol.

    Returns
    -------
    WaveSolution
        Raises SolverError (solution attached) on any non-SUCCESS status unless
        ``options.raise_on_failure`` is False; bad arguments raise ValidationError (a
        ValueError naming the parameter, the value and what is valid).
    """
    try:
        fam = parse_family(family)
    except (TypeError, ValueError) as exc:
        raise V.ValidationError("family", family, "'librating', 'rotating', 'helix' or 'p/q' with coprime "
                                "1/2 < p/q < 1", str(exc)) from None
    if not isinstance(options, WaveOptions):
        raise V.ValidationError("options", options, "a WaveOptions")
    parameter, value = _check_request(fam, alpha, energy_ratio)
    if max_seconds is not None:
        V.real("max_seconds", max_seconds, 0.0, lo_open=True)
    if not (progress is None or progress == "stderr" or callable(progress)):
        raise V.ValidationError("progress", progress, 'None, "stderr" or a callable')
    if guess is not None:
        _check_guess(guess, fam)
    budget = V.Budget(max_units=None, unit="right-hand-side evaluations",
                      max_seconds=options.max_seconds if max_seconds is None else max_seconds,
                      progress=options.progress if progress is None else progress)
    if fam.kind in ("librating", "rotating") and parameter == "energy_ratio" and abs(value - 1.0) < SEPARATRIX_SWITCH:
        from wavefamily.pendulum import alpha as alpha_cf

        if guess is None:
            guess = planar_closed_form_guess(fam.kind, value, options.nodes)
        parameter, value = "alpha", float(alpha_cf(value))
    if guess is None:
        guess = _default_guess(fam, parameter, value, options.nodes)
    return _solve(fam, parameter, value, guess, options, budget)


def _planar_states(y9):
    """9 states (w, w', q) -> the planar form (theta, theta', q_x, q_z), shape (4, m)."""
    th = np.unwrap(np.arctan2(y9[0], -y9[2]))
    th = th - 2 * np.pi * np.round(th[0] / (2 * np.pi))
    td = y9[3] * np.cos(th) + y9[5] * np.sin(th)
    return np.vstack([th, td, y9[6], y9[8]])


def _solve(fam, parameter, value, guess, options, budget) -> WaveSolution:
    x0, y0, g0 = np.asarray(guess.x, dtype=float), np.asarray(guess.y, dtype=float), float(guess.g)
    planar = fam.kind in ("librating", "rotating")
    form = options.formulation
    if form == "pendulum" and not planar:
        raise V.ValidationError("WaveOptions.formulation", form, "'auto' or 'sphere' for the "
                                f"{fam.name} family", "the pendulum form is planar")
    # "auto": the 4-state pendulum form only within SEPARATRIX_SWITCH of the separatrix (where it
    # needs 2-4x fewer nodes and the sphere form exceeds 20000 nodes on the librating side);
    # elsewhere the 9-state sphere form, whose alpha is ~10x more accurate at the same tol
    # (measured: 7e-11 against 1.5e-9 at E/g = 0.3, tol 1e-8) and which converges from coarse
    # guesses where the pendulum form's mesh refinement runs away (E/g = 0.999: MAX_NODES)
    near = planar and abs(guess.energy_ratio - 1.0) < SEPARATRIX_SWITCH
    pendulum = planar and (form == "pendulum" or (form == "auto" and near))
    counter = {"nfev": 0}
    budget.start()
    note = f"solve_wave({fam.name}, {parameter}={value:.10g})"

    if pendulum:
        bc4, bcj4 = planar_bc(fam.kind, parameter)
        pfree0 = np.array([g0])

        def full(pf):
            return np.array([pf[0], 0.0, value])

        def fun(x, y, pf):
            counter["nfev"] += 1
            return planar_rhs(x, y, (pf[0], value))

        def fun_jac(x, y, pf):
            J, Jp = planar_jac(x, y, (pf[0], value))
            return J, Jp[:, :1]

        def bc(ya, yb, pf):
            return bc4(ya, yb, (pf[0], value))

        def bc_jac(ya, yb, pf):
            A, B, P = bcj4(ya, yb, (pf[0], value))
            return A, B, P[:, :1]

        jac = dict(fun_jac=fun_jac, bc_jac=bc_jac)
        x0s, y0s = x0, (_planar_states(y0) if y0.shape[0] == 9 else y0)
    else:
        bc_full = wave_bc(fam, parameter)
        pfree0 = np.array([g0, 0.0, 0.0] if fam.unfold_Lz else [g0, 0.0])

        def full(pf):
            return np.concatenate([pf, [value]])

        def fun(x, y, pf):
            counter["nfev"] += 1
            return wave_rhs(x, y, full(pf), fam.unfold_Lz)

        def bc(ya, yb, pf):
            return bc_full(ya, yb, full(pf))

        bcj_full = wave_bc_jac(fam, parameter)

        def fun_jac(x, y, pf):  # analytic (tests/test_bvp.py checks it against differences)
            J, Jp = wave_jac(x, y, full(pf), fam.unfold_Lz)
            return J, Jp[:, :-1]

        def bc_jac(ya, yb, pf):
            A, B, P = bcj_full(ya, yb, full(pf))
            return A, B, P[:, :-1]

        jac = dict(fun_jac=fun_jac, bc_jac=bc_jac)
        x0s, y0s = x0, y0

    err = ""
    over_budget = None
    fun = budget.wrap(fun, note=lambda x, *_: f"{note}: mesh of {x.size} nodes")
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        try:
            res = solve_bvp(fun, bc, x0s, y0s, p=pfree0, tol=options.tol, bc_tol=options.bc_tol,
                            max_nodes=options.max_nodes, **jac)
        except V.BudgetExceeded as exc:
            res, over_budget, err = None, exc, str(exc)
        except (FloatingPointError, np.linalg.LinAlgError, ValueError, ZeroDivisionError) as exc:
            res = None
            err = str(exc)
    if res is None or not (np.all(np.isfinite(res.y)) and np.all(np.isfinite(res.p))):
        status = WaveStatus.BUDGET_EXCEEDED if over_budget is not None else WaveStatus.NONFINITE
        msg = err if res is None else res.message
        x, y = x0, y0
        p = full(pfree0)
        sol = _nan_sol
        niter = 0 if res is None else int(res.niter)
        rms = math.inf
    else:
        status = _SCIPY_STATUS.get(res.status, WaveStatus.NONFINITE)
        msg = res.message
        x, p, niter = res.x, full(res.p), int(res.niter)
        if pendulum:
            y, sol = planar_embed(res.y), PlanarSolution(res.sol)
            bc_res = float(np.max(np.abs(bc(res.y[:, 0], res.y[:, -1], res.p))))
        else:
            y, sol = res.y, res.sol
            bc_res = float(np.max(np.abs(bc_full(y[:, 0], y[:, -1], p))))
        rms = float(np.max(res.rms_residuals)) if res.rms_residuals is not None else math.inf
    if sol is _nan_sol:
        d = {k: math.nan for k in ("alpha", "energy_ratio", "energy", "Lz", "Lz_natural", "period_natural",
                                   "mean_wx", "mean_wy", "norm_w_error", "energy_drift", "Lz_drift",
                                   "constraint_error", "closure_error")}
        d.update(g=float(p[0]), beta=0.0, gamma=0.0)
        bc_res = math.inf
    else:
        d = wave_diagnostics(fam, sol, p, x)
    if status.ok:
        if planar and not (d["g"] > 0 and math.isfinite(d["energy_ratio"])):
            status = WaveStatus.DEGENERATE
        elif max(abs(d["beta"]), abs(d["gamma"])) > options.unfold_tol:
            status = WaveStatus.UNFOLDING_NONZERO
        elif d["norm_w_error"] > (100 * options.tol if options.constraint_tol is None else options.constraint_tol):
            status = WaveStatus.CONSTRAINT_VIOLATED
        elif parameter == "energy_ratio" and abs(d["alpha"]) * options.tol < np.finfo(float).eps:
            # alpha = q_z(1) is the mean of an O(1) oscillation: its absolute rounding floor is
            # ~eps (measured 2e-17 on 1145 nodes at E/g = 1e12), so it is resolved to tol only
            # while |alpha| >= eps / tol
            status = WaveStatus.ALPHA_UNRESOLVED
    out = WaveSolution(
        family=fam.name, parameter=parameter, status=status, x=x, y=y, sol=sol, p=p,
        g=d["g"], beta=d["beta"], gamma=d["gamma"], alpha=d["alpha"], energy_ratio=d["energy_ratio"],
        energy=d["energy"], Lz=d["Lz"], Lz_natural=d["Lz_natural"], period=1.0,
        period_natural=d["period_natural"], mean_w=np.array([d["mean_wx"], d["mean_wy"], d["alpha"]]),
        norm_w_error=d["norm_w_error"], energy_drift=d["energy_drift"], Lz_drift=d["Lz_drift"],
        constraint_error=d["constraint_error"], closure_error=d["closure_error"], rms_residual=rms,
        bc_residual=bc_res, niter=niter, nfev=counter["nfev"], nodes=int(np.size(x)), options=options,
        message=f"{status.message} (solve_bvp: {msg}; {budget.elapsed:.1f} s)")
    if options.raise_on_failure and not status.ok:
        raise SolverError(f"solve_wave({fam.name}, {parameter}={value}): {status.name}: {out.message}", out)
    return out


def _nan_sol(xi):
    raise SolverError("this WaveSolution did not converge: it has no solution to evaluate")


def shooting_jacobian(solution: WaveSolution, rel_step: float = 1e-6, rtol: float = 1e-12) -> np.ndarray:
    """Jacobian of the shooting form of the BVP at a solution (independent of collocation).

    F(y0, p_free) = bc(y0, Phi(y0, p), p), with Phi the flow of the ODE over xi in [0, 1]
    (solve_ivp, DOP853 at ``rtol``), differentiated by central differences of relative step
    ``rel_step``.  The collocation Jacobian of solve_bvp is regular on fine meshes exactly
    when this one is; its smallest singular value measures the distance from degeneracy.

    Returns
    -------
    numpy.ndarray, shape (9 + k - 1, 9 + k - 1)
        Columns: the 9 initial states, then the free parameters (g, beta[, gamma]).
    """
    fam = parse_family(solution.family)
    bc = wave_bc(fam, solution.parameter)
    lam = solution.p[-1]
    z0 = np.concatenate([solution.y[:, 0], solution.p[:-1]])

    def F(z):
        p = np.concatenate([z[9:], [lam]])
        r = solve_ivp(lambda t, y: wave_rhs(t, y[:, None], p, fam.unfold_Lz)[:, 0], (0.0, 1.0), z[:9],
                      method="DOP853", rtol=rtol, atol=rtol)
        return bc(z[:9], r.y[:, -1], p)

    J = np.empty((z0.size, z0.size))
    for j in range(z0.size):
        h = rel_step * max(1.0, abs(z0[j]))
        zp, zm = z0.copy(), z0.copy()
        zp[j] += h
        zm[j] -= h
        J[:, j] = (F(zp) - F(zm)) / (2 * h)
    return J

