"""The two end regions of a long rotating filament as half-line problems (h = 0, Eq. R2).

A long rotating filament is, away from its ends, the rotating circle of radius R (Omega R = 1,
wavefamily.selection.linear).  Each end region is a half-line problem: Eq. R2 with that end's
conditions, and far from the end the circle, imposed on a truncated half-line of length S by
projecting the deviation dz = z(S) - z*(R) of the rotation-reduced state (S1) onto the modes
that would grow away from the end: those must be absent.

Counting (the far field (S2) has n_s = 2 decaying and n_u = 3 growing modes for every R > 0 of
interest, e.g. mu = -0.823, -0.418 | 0.338, 0.452 +- 0.978 i at R = 2.7233):

* **Tether, sigma in [0, inf)** (``tether_problem``): 6 states (theta, kappa, N, Lambda, U) and
  the unknown Omega = 1/R.  At sigma = 0: U = 0 (2), kappa = 0 (1) and the phase theta = 0 (1);
  at sigma = S: no growing mode (n_u = 3).  7 conditions for 6 + 1 unknowns: a well-posed
  problem in which **R is an eigenvalue** (a discrete set R_1 = 2.7233, R_2 = 4.945, ...).
* **Free end, sigma - L in (-inf, 0]** (``free_end_problem``): 6 states, R given.  At the end:
  kappa = N = Lambda = 0 (3); at sigma - L = -S: no decaying mode (n_s = 2) and the phase (1).
  6 conditions for 6 unknowns at *every* R: the free end adapts to any circle and selects
  nothing.

So the tether region selects the scale.  Both are solved with scipy's solve_bvp on x = s/S in
[0, 1] (4th-order collocation), on a fresh uniform mesh.  The truncation error is quadratic in
the neglected nonlinearity of the stable manifold: R(S) - R_inf = O(exp(2 Re(mu_s) S)) with the
slowest decaying mu_s = -0.418, i.e. ~exp(-0.84 S) (shown by ``tether_convergence``).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_bvp

from wavefamily._validate import Budget, BudgetExceeded, boolean, integer, real
from wavefamily.errors import SolverError
from wavefamily.filament.rotating import planar_rhs
from wavefamily.selection.linear import circle_state, far_field, reduced_state

__all__ = ["HalfLineOptions", "HalfLineStatus", "HalfLineResult", "tether_problem", "free_end_problem",
           "spiral_guess", "tether_convergence", "TETHER", "FREE_END"]

TETHER = "tether"
_SPIRAL_S = 12.0  # longest half-line started from spiral_guess directly
FREE_END = "free end"


@dataclass(frozen=True)
class HalfLineOptions:
    """Options of the half-line solves.

    Attributes
    ----------
    tol : float
        solve_bvp ``tol`` (relative collocation residual); R converges like tol/100..tol/1000.
    bc_tol : float
        solve_bvp ``bc_tol``.
    max_nodes : int
        Mesh-size limit (status MESH_LIMIT when reached).
    nodes_per_length : float
        Density of the fresh uniform starting mesh (nodes per unit sigma).
    """

    tol: float = 1e-9
    bc_tol: float = 1e-11
    max_nodes: int = 100_000
    nodes_per_length: float = 10.0

    def __post_init__(self):
        real("HalfLineOptions.tol", self.tol, 1e-13, 1e-2)
        real("HalfLineOptions.bc_tol", self.bc_tol, 1e-14, 1e-2)
        integer("HalfLineOptions.max_nodes", self.max_nodes, 100, 10_000_000)
        real("HalfLineOptions.nodes_per_length", self.nodes_per_length, 1.0, 1000.0)


class HalfLineStatus(enum.Enum):
    """Outcome of a half-line solve; ``message`` says what to do."""

    CONVERGED = "converged"
    MESH_LIMIT = "solve_bvp reached max_nodes: raise HalfLineOptions.max_nodes or loosen tol"
    SINGULAR = ("solve_bvp met a singular Jacobian or diverged: start from a closer guess "
                "(guess=, or R_guess nearer a root) or a shorter S")
    NOT_ON_CIRCLE = ("converged, but the far end is not near the circle (|z(S) - z*| > 0.1 R): the "
                     "truncated half-line is too short or the solve found a spurious state")
    BUDGET = "the budget (Budget.max_units solves or max_seconds) was used up"

    @property
    def message(self) -> str:
        return self.value


@dataclass(frozen=True)
class HalfLineResult:
    """A solution of a half-line end problem.

    Attributes
    ----------
    problem : str
        "tether" or "free end".
    R, omega : float
        Far-field circle radius and Omega = 1/R (the eigenvalue of the tether problem; given for
        the free end).
    S : float
        Truncation length of the half-line.
    s : numpy.ndarray, shape (n,)
        Arclength from the end: sigma in [0, S] (tether) or sigma - L in [-S, 0] (free end).
    y : numpy.ndarray, shape (6, n)
        Planar state (theta, kappa, N, Lambda, Ux, Uy) of Eq. R2 on the mesh.
    far_deviation : float
        |z - z*| at the far end of the half-line (the linearisation's small parameter).
    status : HalfLineStatus
    niter, n_nodes : int
    max_residual : float
    options : HalfLineOptions
    """

    problem: str
    R: float
    omega: float
    S: float
    s: np.ndarray = field(repr=False)
    y: np.ndarray = field(repr=False)
    far_deviation: float = float("nan")
    status: HalfLineStatus = HalfLineStatus.CONVERGED
    niter: int = 0
    n_nodes: int = 0
    max_residual: float = float("nan")
    options: HalfLineOptions = field(default_factory=HalfLineOptions, repr=False)
    _sol: object = field(default=None, repr=False, compare=False)

    @property
    def ok(self) -> bool:
        return self.status is HalfLineStatus.CONVERGED

    @property
    def period(self) -> float:
        """P' = 2 pi R of the far-field circle."""
        return 2 * math.pi * self.R

    def state(self, s):
        """Planar state at arclength s from the end (shape (m,) -> (6, m))."""
        if self._sol is None:
            raise ValueError(f"no solution stored (status {self.status.name})")
        s = np.asarray(s, dtype=float)
        x = s / self.S if self.problem == TETHER else 1.0 + s / self.S
        return self._sol(x)

    @property
    def kappa(self) -> np.ndarray:
        return self.y[1]


def spiral_guess(R: float, S: float, lead: float = 2.0):
    """A crude start for the tether problem, independent of the finite filament: the curvature
    rises smoothly from 0 at the hinge to the circle's -1/R, kappa = -(1 - exp(-(s/lead)^2))/R,
    and theta, U follow by quadrature.  Returns guess(x) -> (6, m) on x = s/S."""
    R = real("R", R, 0.0, lo_open=True)
    S = real("S", S, 0.0, lo_open=True)
    s = np.linspace(0.0, S, 4001)
    k = -(1.0 - np.exp(-(s / lead) ** 2)) / R
    th = np.concatenate([[0.0], np.cumsum(0.5 * (k[1:] + k[:-1]) * np.diff(s))])
    ux = np.concatenate([[0.0], np.cumsum(0.5 * (np.cos(th[1:]) + np.cos(th[:-1])) * np.diff(s))])
    uy = np.concatenate([[0.0], np.cumsum(0.5 * (np.sin(th[1:]) + np.sin(th[:-1])) * np.diff(s))])
    N = -np.gradient(k, s)
    Y = np.vstack([th, k, N, np.zeros_like(s), ux, uy])

    def guess(x):
        return np.vstack([np.interp(np.asarray(x) * S, s, row) for row in Y])

    return guess


def _far_conditions(zb, R, rows_name):
    ff = far_field(R)
    dz = zb - circle_state(R)
    return getattr(ff, rows_name) @ dz


def _mesh(S, options):
    n = int(max(60, math.ceil(options.nodes_per_length * S)))
    return np.linspace(0.0, 1.0, min(n, options.max_nodes // 4))


def _status(sol):
    finite = np.all(np.isfinite(sol.y)) and np.all(np.isfinite(sol.p if sol.p is not None else 0.0))
    if sol.status == 0 and finite:
        return HalfLineStatus.CONVERGED
    if sol.status == 1:
        return HalfLineStatus.MESH_LIMIT
    return HalfLineStatus.SINGULAR


def _guess_fn(guess, S, R, problem):
    if guess is None:
        if problem != TETHER:
            raise ValueError("free_end_problem needs guess= (a HalfLineResult or a callable)")
        return spiral_guess(R, S)
    if isinstance(guess, HalfLineResult):
        if not guess.ok:
            raise ValueError(f"guess must be a converged HalfLineResult, got status {guess.status.name}")
        if problem == TETHER:
            # keep the tether part; continue beyond the old S on the circle by rotation
            return lambda x: _extend_tether(guess, np.asarray(x) * S)
        return lambda x: _extend_free(guess, (np.asarray(x) - 1.0) * S)
    if callable(guess):
        return guess
    raise ValueError(f"guess must be None, a HalfLineResult or a callable x -> (6, m), got {type(guess).__name__}")


def _extend_tether(res, s):
    """State at s (beyond res.S: continued on the circle by rotating the last point)."""
    inside = np.clip(s, 0.0, res.S)
    y = res.state(inside)
    extra = s - inside
    if np.any(extra > 0):
        y = _rotate_on(y, extra, res.omega)
    return y


def _extend_free(res, s):
    inside = np.clip(s, -res.S, 0.0)
    y = res.state(inside)
    extra = s - inside  # <= 0
    if np.any(extra < 0):
        y = _rotate_on(y, extra, res.omega)
    return y


def _rotate_on(y, ds, omega):
    """Advance points by arclength ds along the clockwise circle of radius 1/omega."""
    ang = -omega * ds  # clockwise: theta decreases by ds/R
    c, s_ = np.cos(ang), np.sin(ang)
    out = y.copy()
    out[0] = y[0] + ang
    out[4] = c * y[4] - s_ * y[5]
    out[5] = s_ * y[4] + c * y[5]
    return out


def _finish(problem, sol, status, S, R, options, s_of_x):
    y = sol.y
    zb = reduced_state((y[:, -1] if problem == TETHER else y[:, 0])[:, None])[:, 0]
    dev = float(np.linalg.norm(zb - circle_state(R))) if status is HalfLineStatus.CONVERGED else float("nan")
    if status is HalfLineStatus.CONVERGED and not dev < 0.1 * R:
        status = HalfLineStatus.NOT_ON_CIRCLE
    good = status is HalfLineStatus.CONVERGED
    return HalfLineResult(problem=problem, R=float(R) if good else float("nan"),
                          omega=1.0 / float(R) if good else float("nan"), S=float(S), s=s_of_x(sol.x), y=y,
                          far_deviation=dev, status=status, niter=int(sol.niter), n_nodes=int(sol.x.size),
                          max_residual=float(np.max(sol.rms_residuals)) if sol.rms_residuals.size else float("nan"),
                          options=options, _sol=sol.sol if good else None)


def tether_problem(S=30.0, R_guess=2.72, *, guess=None, options: HalfLineOptions | None = None,
                   raise_on_failure: bool = True, far_values=None) -> HalfLineResult:
    """The tether end region on [0, S]: Eq. R2 with U(0) = 0, kappa(0) = 0, theta(0) = 0 and no
    growing far-field mode at S (3 conditions from ``FarField.unstable_rows``); Omega = 1/R is
    the eigenvalue.

    Parameters
    ----------
    S : float
        Truncation length (> 0; R converges like exp(-0.84 S), S >= 25 gives ~1e-9).
    R_guess : float
        Starting radius (selects the root: 2.72 -> R_1, 4.9 -> R_2, with a guess shape of that branch).
    guess : HalfLineResult or callable, optional
        A previous solution (any S: extended on its circle) or guess(x) -> (6, m) on x = sigma/S.
        Default: ``spiral_guess(R_guess, S)``, which converges to R_1 (no finite-filament input).
    options : HalfLineOptions, optional
    raise_on_failure : bool
        Raise SolverError (result attached) unless CONVERGED.
    far_values : callable R -> array (3,), optional
        Prescribed growing-mode components ``unstable_rows(R) @ (z(S) - z*(R))`` instead of 0:
        the tail of the free end of a filament of finite length, seen at sigma = S (used by
        ``wavefamily.selection.approach.matched_radius``).

    Returns
    -------
    HalfLineResult (problem "tether"): R, omega, the shape y(s) on s in [0, S].
    """
    S = real("S", S, 0.5, 1000.0)
    R_guess = real("R_guess", R_guess, 0.05, 1000.0)
    boolean("raise_on_failure", raise_on_failure)
    options = options or HalfLineOptions()
    if isinstance(guess, HalfLineResult) and guess.ok and guess.problem == TETHER:
        R_guess = guess.R
    if guess is None and S > _SPIRAL_S:
        # the crude spiral start converges on a short half-line; longer ones continue from it
        first = tether_problem(_SPIRAL_S, R_guess, options=options, raise_on_failure=False)  # homogeneous
        if not first.ok:
            if raise_on_failure:
                raise SolverError(f"tether_problem(S={_SPIRAL_S}, R_guess={R_guess}) (start of the "
                                  f"continuation to S = {S}): {first.status.message}", first)
            return first
        guess, R_guess = first, first.R
    gfn = _guess_fn(guess, S, R_guess, TETHER)

    def fun(x, y, p):
        return planar_rhs(x, y, p[0], S)

    def bc(ya, yb, p):
        R = 1.0 / max(p[0], 1e-3)  # a wild Newton iterate (Omega <= 0) stays finite and fails
        far = _far_conditions(reduced_state(yb[:, None])[:, 0], R, "unstable_rows")
        if far_values is not None:
            far = far - far_values(R)
        return np.concatenate([[ya[4], ya[5], ya[1], ya[0]], far])

    x = _mesh(S, options)
    with np.errstate(over="ignore", invalid="ignore", divide="ignore", under="ignore"):
        sol = solve_bvp(fun, bc, x, gfn(x), p=np.array([1.0 / R_guess]), tol=options.tol, bc_tol=options.bc_tol,
                        max_nodes=options.max_nodes)
    status = _status(sol)
    R = 1.0 / float(sol.p[0]) if status is HalfLineStatus.CONVERGED and sol.p[0] > 0 else float("nan")
    if status is HalfLineStatus.CONVERGED and not (R > 0):
        status = HalfLineStatus.SINGULAR
    res = _finish(TETHER, sol, status, S, R if R > 0 else 1.0, options, lambda x: x * S)
    if raise_on_failure and not res.ok:
        raise SolverError(f"tether_problem(S={S}, R_guess={R_guess}): {res.status.message}", res)
    return res


def free_end_problem(R, S=30.0, *, guess, options: HalfLineOptions | None = None,
                     raise_on_failure: bool = True) -> HalfLineResult:
    """The free-end region on sigma - L in [-S, 0] for a given circle radius R: Eq. R2 with
    kappa = N = Lambda = 0 at the end, no decaying far-field mode at -S (2 conditions from
    ``FarField.stable_rows``) and the phase Uy(-S) = 0, Ux(-S) > 0.  Solvable for every R.

    Parameters
    ----------
    R : float
        Radius of the far-field circle (> 0).
    S : float
        Truncation length.
    guess : HalfLineResult or callable
        A previous free-end solution (any R, S) or guess(x) -> (6, m) on x = 1 + (sigma - L)/S.
    options, raise_on_failure : as for tether_problem.

    Returns
    -------
    HalfLineResult (problem "free end"), s = sigma - L in [-S, 0].
    """
    R = real("R", R, 0.05, 1000.0)
    S = real("S", S, 0.5, 1000.0)
    boolean("raise_on_failure", raise_on_failure)
    options = options or HalfLineOptions()
    gfn = _guess_fn(guess, S, R, FREE_END)
    omega = 1.0 / R

    def fun(x, y):
        return planar_rhs(x, y, omega, S)

    def bc(ya, yb):
        far = _far_conditions(reduced_state(ya[:, None])[:, 0], R, "stable_rows")
        return np.concatenate([[yb[1], yb[2], yb[3], ya[5]], far])

    x = _mesh(S, options)
    y0 = gfn(x)
    # rotate the guess so that its far end lies on the positive x axis (the phase condition)
    ang = -math.atan2(y0[5, 0], y0[4, 0])
    y0 = _rotate_on(y0, np.full(x.size, -ang / omega), omega) if abs(ang) > 0 else y0
    with np.errstate(over="ignore", invalid="ignore", divide="ignore", under="ignore"):
        sol = solve_bvp(fun, bc, x, y0, tol=options.tol, bc_tol=options.bc_tol, max_nodes=options.max_nodes)
    status = _status(sol)
    res = _finish(FREE_END, sol, status, S, R, options, lambda x: (x - 1.0) * S)
    if raise_on_failure and not res.ok:
        raise SolverError(f"free_end_problem(R={R}, S={S}): {res.status.message}", res)
    return res


def tether_convergence(S_values=(10.0, 15.0, 20.0, 25.0, 30.0, 35.0), R_guess=2.72, *, guess=None,
                       options: HalfLineOptions | None = None, budget: Budget | None = None):
    """R of the tether problem for a sequence of truncation lengths, each solve started from the
    previous one (continuation in S).

    Returns
    -------
    list of HalfLineResult (one per S; stops early, with the failed result last, on failure or
    when the budget (one unit per solve; default 50 solves, 600 s) is used up: then the last
    result has status BUDGET).
    """
    budget = budget or Budget(max_units=50, max_seconds=600.0, unit="half-line solves")
    budget.start()
    out = []
    prev = guess
    for S in S_values:
        try:
            budget.tick(note=f"S = {S}")
        except BudgetExceeded:
            out.append(HalfLineResult(problem=TETHER, R=float("nan"), omega=float("nan"), S=float(S), s=np.zeros(0),
                                      y=np.zeros((6, 0)), status=HalfLineStatus.BUDGET))
            break
        res = tether_problem(S, R_guess, guess=prev, options=options, raise_on_failure=False)
        out.append(res)
        if not res.ok:
            break
        prev = res
    return out
