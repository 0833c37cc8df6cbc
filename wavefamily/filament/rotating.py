"""Rigidly rotating states of the finite tethered filament (h = 0: planar spiral; 0 < h < 1:
helix), solved as steady BVPs in the co-rotating frame with scipy.integrate.solve_bvp.

Model (Eq. dimensionless, with d u/d sigma in place of the printed d u/d s): with the
contact force F = -u''' + T' u' (so that Eq. dimensionless reads u_tau = F' - u' + h k),
a state rotating rigidly about k at rate Omega, u(sigma, tau) = R_k(Omega tau) U(sigma),
satisfies in the co-rotating frame

    F' = Omega k x U + t - h k,    U' = t,   |t| = 1,                             (R1)

with the hinge U(0) = 0, U''(0) = 0 (zero moment) and the free end F(L) = 0, U''(L) = 0.

Planar form (h = 0, tangent angle theta, t = (cos theta, sin theta), n = k x t, curvature
kappa = theta', F = Lambda t + N n with Lambda = T' + kappa^2 and N = -kappa'):

    theta' = kappa,  kappa' = -N,
    N' = Omega U.t - Lambda kappa,   Lambda' = Omega (k x U).t + 1 + N kappa,   U' = t,  (R2)

BCs U(0) = 0, kappa(0) = 0, kappa(L) = N(L) = Lambda(L) = 0 and the phase condition
theta(0) = 0 (the rotation about k is a symmetry): 7 conditions for 6 states + Omega.

Spatial form (any h): states U, t, m = t x t' (the bending moment; |m| = curvature) and F,

    U' = t,   t' = m x t,   m' = F x t,   F' = Omega k x U + t - h k,               (R3)

BCs U(0) = 0, m(0) = 0, |t(0)| = 1, the phase t_y(0) = 0, F(L) = 0 and two components of
m(L) (the third follows from m.t = 0, which (R3) conserves, like |t|): 13 conditions for 12
states + Omega.  The tension is T' = F.t - |m|^2.

Both are written on x = sigma / L in [0, 1] so that L can be an unknown of the BVP (used for
continuation through onset, where Omega(L) has a square-root fold, and through any later
fold).  Every solve starts from a fresh uniform mesh (re-meshing), so the mesh never grows
along a continuation.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:  # type hints only
    from wavefamily._typing import Progress

import enum
import math
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.integrate import solve_bvp

from wavefamily._validate import Budget, BudgetExceeded, ValidationError, boolean, integer, real
from wavefamily.errors import SolverError
from wavefamily.filament.onset import _check_h, _check_L  # one place for the input checks

__all__ = ["ORDER", "RotatingOptions", "RotatingStatus", "RotatingResult", "rotating_filament", "PLANAR", "SPATIAL"]

PLANAR = "planar"
SPATIAL = "spatial"

#: Order of the discretisation: scipy's solve_bvp is 4th-order (3-point Lobatto IIIA
#: collocation), so the error of Omega and Rc_mid falls like n_nodes^-4 (tested: observed
#: slope -4.3 over the adaptive meshes of a tolerance sweep).
ORDER = 4

#: Largest RotatingOptions.max_nodes accepted: 12 states x 2e6 nodes is a sparse system of
#: 2.4e7 unknowns (~5 GB of LU factors), beyond which a solve cannot run on a workstation.
MAX_NODES_LIMIT = 2_000_000

#: At fixed L the BVP is solved in sigma (see _bvp) at tol * SIGMA_TOL_FACTOR: measured at
#: L = 14 and 30 against tol 1e-11 references, the sigma-scaled solve at 1e-9 is as accurate
#: as the x-scaled one at 1e-8 (Omega, Rc_mid to 4e-12 .. 4e-13 against 3e-12 .. 6e-12).
SIGMA_TOL_FACTOR = 0.1


def solve_tol(options, free=None) -> float:
    """The solve_bvp tolerance of a solve with parameter ``free`` (None: fixed L, sigma-scaled)."""
    return options.tol * (SIGMA_TOL_FACTOR if free is None else 1.0)


#: Default cap on the number of solve_bvp calls of one rotating_filament / branch call (the
#: budget's unit); a continuation to L = 60 at tol 1e-8 needs ~300, rotating_filament(1000) ~10.
MAX_SOLVES = 5000


@dataclass(frozen=True)
class RotatingOptions:
    """Options of the rotating-state solver.

    Attributes
    ----------
    tol : float
        solve_bvp ``tol``: on each mesh interval the collocation residual r satisfies
        ``max |r / (1 + |f|)| < tol`` (scaled by the interval length, scipy's definition).
        Omega and Rc_mid converge like tol (docs/filament.md, work-precision table).  Within
        0.05 of onset, rotating_filament tightens it by (L - L_c)/0.05 (floor 1e-11), because
        there Omega ~ sqrt(L - L_c) amplifies residual errors; the result's options show the
        tol used.
    bc_tol : float
        solve_bvp ``bc_tol``: max absolute residual of the boundary conditions.
    max_nodes : int
        Mesh-size limit of one solve (hitting it is status MESH_LIMIT).
    nodes_per_length : float
        Density (nodes per unit sigma) of the fresh uniform mesh every solve starts from.
    min_nodes : int
        Minimum size of that mesh.
    amplitude_floor : float
        A converged state with max |kappa| below this is the straight state (status STRAIGHT).
    """

    tol: float = 1e-8
    bc_tol: float = 1e-10
    max_nodes: int = 100_000
    nodes_per_length: float = 10.0
    min_nodes: int = 60
    amplitude_floor: float = 1e-7

    def __post_init__(self):
        real("RotatingOptions.tol", self.tol, 1e-13, 1.0, hi_open=True)
        real("RotatingOptions.bc_tol", self.bc_tol, 0.0, 1.0, lo_open=True, hi_open=True)
        real("RotatingOptions.amplitude_floor", self.amplitude_floor, 0.0, 1.0, lo_open=True, hi_open=True)
        integer("RotatingOptions.max_nodes", self.max_nodes, 100, MAX_NODES_LIMIT,
                reason_hi="a larger collocation system does not fit in memory")
        real("RotatingOptions.nodes_per_length", self.nodes_per_length, 0.0, 1e4, lo_open=True)
        integer("RotatingOptions.min_nodes", self.min_nodes, 10, self.max_nodes)


class RotatingStatus(enum.Enum):
    """Outcome of a rotating-state solve; ``message`` says what to do."""

    CONVERGED = "converged"
    NO_ROTATING_STATE = ("no rotating state: L is at or below onset, the straight filament is stable "
                         "(choose L > L_c = wavefamily.critical_length() at h = 0, "
                         "L > onset_length(h) for h > 0)")
    STRAIGHT = ("the solver converged to the straight (non-rotating) state: no rotating state was "
                "found from this guess (for h > 0: the helix may not exist at this (L, h); "
                "continue from a nearby solution with `guess=`)")
    MESH_LIMIT = "solve_bvp reached max_nodes: raise RotatingOptions.max_nodes or loosen tol"
    SINGULAR = ("solve_bvp met a singular Jacobian or diverged: start from a closer solution "
                "(`guess=`) or a smaller continuation step")
    NOT_CONVERGED = "continuation stalled (step below its minimum): the branch may end here"
    BUDGET = ("the budget was used up (max_seconds= wall time or the cap on BVP solves): raise "
              "max_seconds=, or start closer with guess=; the last converged state is attached")

    @property
    def message(self) -> str:
        return self.value if isinstance(self.value, str) else self.value[0]


@dataclass(frozen=True)
class RotatingResult:
    """A rigidly rotating state (or the failure to find one).

    Attributes
    ----------
    L, h : float
        Length (units of rho0) and flow (Eq. rescale).
    omega : float
        Rotation rate Omega about k (units of omega0); its sign is the sense of rotation (the
        mirror-image state has -Omega).
    period : float
        P' = 2 pi / |Omega|.
    Rc_mid : float
        Radius of curvature 1/|kappa| at sigma = L/2 (the paper's measurement point).
    alpha_mid : float
        Mean of t_z over the middle half, L/4 <= sigma <= 3L/4 (0 for the planar state).
    sigma : numpy.ndarray, shape (n,)
        Final mesh in arclength.
    r : numpy.ndarray, shape (n, 3)
        Shape u(sigma) in the co-rotating frame at tau = 0.
    t : numpy.ndarray, shape (n, 3)
        Tangent u'.
    kappa : numpy.ndarray, shape (n,)
        Curvature (signed, planar; |m|, spatial).
    T : numpy.ndarray, shape (n,)
        Tension T'(sigma).
    tether_force : numpy.ndarray, shape (3,)
        F(0): the force the tether exerts balance to.
    status : RotatingStatus
    model : str
        "planar" (Eq. R2) or "spatial" (Eq. R3).
    niter : int
        solve_bvp iterations (mesh rounds) of the final solve; Chebyshev states: the degrees
        tried (1: the predicted degree met the coefficient target).
    n_nodes : int
        Final mesh size.
    max_residual : float
        Max relative collocation residual reported by solve_bvp.
    options : RotatingOptions
    steps : int
        Continuation steps taken to reach this state (0 for a direct solve).
    discretisation : str
        "solve_bvp" (4th-order collocation on an adaptive mesh; ``n_nodes`` mesh points) or
        "chebyshev" (:mod:`wavefamily.filament.planar_cheb`: ``n_nodes`` Chebyshev points;
        ``max_residual`` is the collocation defect at their midpoints).
    """

    L: float
    h: float
    omega: float
    period: float
    Rc_mid: float
    alpha_mid: float
    sigma: np.ndarray = field(repr=False)
    r: np.ndarray = field(repr=False)
    t: np.ndarray = field(repr=False)
    kappa: np.ndarray = field(repr=False)
    T: np.ndarray = field(repr=False)
    tether_force: np.ndarray = field(repr=False)
    status: RotatingStatus = RotatingStatus.CONVERGED
    model: str = PLANAR
    niter: int = 0
    n_nodes: int = 0
    max_residual: float = float("nan")
    options: RotatingOptions = field(default_factory=RotatingOptions, repr=False)
    steps: int = 0
    _sol: object = field(default=None, repr=False, compare=False)
    _rms: object = field(default=None, repr=False, compare=False)  # solve_bvp rms residual per interval
    discretisation: str = field(default="solve_bvp", compare=False)  # or "chebyshev" (filament.planar_cheb)
    degree_next: int = field(default=0, repr=False, compare=False)  # chebyshev: the degree its spectrum asks for

    @property
    def ok(self) -> bool:
        return self.status is RotatingStatus.CONVERGED

    def state(self, x):
        """The BVP state at x = sigma/L (array of shape (m,) -> (n_states, m))."""
        if self._sol is None:
            raise ValueError("no solution stored (status %s)" % self.status.name)
        return self._sol(np.asarray(x, dtype=float))


# ---------------------------------------------------------------------------------------------
# kernels (pure: never modify their inputs)


def planar_rhs(x, y, omega, L):
    """Right side of Eq. (R2) on x = sigma/L: d y/dx, y = (theta, kappa, N, Lambda, Ux, Uy),
    shape (6, m) -> (6, m)."""
    th, k, N, Lam, ux, uy = y
    c, s = np.cos(th), np.sin(th)
    Ut = ux * c + uy * s
    kUt = ux * s - uy * c  # (k x U).t with k x U = (-Uy, Ux)
    return L * np.vstack([k, -N, omega * Ut - Lam * k, omega * kUt + 1.0 + N * k, c, s])


def spatial_rhs(x, y, omega, L, h):
    """Right side of Eq. (R3) on x = sigma/L: y = (U, t, m, F), shape (12, m) -> (12, m)."""
    U, t, m, F = y[0:3], y[3:6], y[6:9], y[9:12]
    dt = np.cross(m, t, axis=0)
    dm = np.cross(F, t, axis=0)
    dF = np.vstack([-omega * U[1] + t[0], omega * U[0] + t[1], t[2] - h])
    return L * np.vstack([t, dt, dm, dF])


def planar_to_spatial(y):
    """Embed a planar state (6, m) as a spatial one (12, m) in the plane z = 0."""
    th, k, N, Lam, ux, uy = y
    c, s = np.cos(th), np.sin(th)
    z = np.zeros_like(th)
    t = np.vstack([c, s, z])
    n = np.vstack([-s, c, z])
    m = np.vstack([z, z, k])
    F = Lam * t + N * n
    return np.vstack([ux, uy, z, t, m, F])


def planar_jac(x, y, omega, L):
    """Analytic Jacobians of :func:`planar_rhs`: (df/dy of shape (6, 6, m), df/dOmega and
    df/dL of shape (6, m)).  Checked against finite differences in tests/test_rotating.py."""
    th, k, N, Lam, ux, uy = y
    c, s = np.cos(th), np.sin(th)
    Ut = ux * c + uy * s
    kUt = ux * s - uy * c
    m = th.size
    J = np.zeros((6, 6, m))
    J[0, 1] = 1.0
    J[1, 2] = -1.0
    J[2, 0], J[2, 1], J[2, 3], J[2, 4], J[2, 5] = -omega * kUt, -Lam, -k, omega * c, omega * s
    J[3, 0], J[3, 1], J[3, 2], J[3, 4], J[3, 5] = omega * Ut, N, k, omega * s, -omega * c
    J[4, 0] = -s
    J[5, 0] = c
    J *= L
    dw = L * np.vstack([0 * th, 0 * th, Ut, kUt, 0 * th, 0 * th])
    dL = np.vstack([k, -N, omega * Ut - Lam * k, omega * kUt + 1.0 + N * k, c, s])
    return J, dw, dL


def _skew(a):
    """[a]_x of shape (3, 3, m) with [a]_x b = a x b."""
    z = np.zeros_like(a[0])
    return np.array([[z, -a[2], a[1]], [a[2], z, -a[0]], [-a[1], a[0], z]])


def spatial_jac(x, y, omega, L, h):
    """Analytic Jacobians of :func:`spatial_rhs`: (df/dy (12, 12, m), df/dOmega, df/dL, df/dh,
    each (12, m))."""
    U, t, mm, F = y[0:3], y[3:6], y[6:9], y[9:12]
    m = U.shape[1]
    J = np.zeros((12, 12, m))
    eye = np.eye(3)[:, :, None]
    J[0:3, 3:6] = eye
    st = _skew(t)
    J[3:6, 3:6] = _skew(mm)       # d(m x t)/dt = [m]_x
    J[3:6, 6:9] = -st             # d(m x t)/dm = -[t]_x
    J[6:9, 3:6] = _skew(F)        # d(F x t)/dt = [F]_x
    J[6:9, 9:12] = -st            # d(F x t)/dF = -[t]_x
    J[9, 1] = -omega
    J[10, 0] = omega
    J[9:12, 3:6] = eye
    J *= L
    z = np.zeros(m)
    dw = L * np.vstack([z] * 9 + [-U[1], U[0], z])
    dL = spatial_rhs(x, y, omega, 1.0, h)
    dh = L * np.vstack([z] * 11 + [-np.ones(m)])
    return J, dw, dL, dh


# ---------------------------------------------------------------------------------------------
# one BVP solve in a given mode


@dataclass(frozen=True)
class _Mode:
    """What is fixed and what is free in one solve.

    free: None (p = [Omega]), "L" or "h" (p = [Omega, lambda] with one extra condition);
    extra(p) -> float is that condition (fixed Omega, or pseudo-arclength).
    """

    model: str
    L: float
    h: float
    free: str | None = None
    extra: object = None
    mj: int = 2  # spatial: the component of m(L) left out (largest |t(L)| component)


def _funs(mode: _Mode, budget: Budget | None = None, note: str = ""):
    """(fun, bc, fun_jac) of solve_bvp for this mode.  ``budget``: its wall-time limit is
    checked at every evaluation of fun (tick(0)), so that one long solve_bvp call also stops
    on time (BudgetExceeded propagates out of solve_bvp)."""
    if mode.model == PLANAR:
        def fun(x, y, p):
            L = p[1] if mode.free == "L" else mode.L
            return planar_rhs(x, y, p[0], L)

        def fun_jac(x, y, p):
            L = p[1] if mode.free == "L" else mode.L
            J, dw, dL = planar_jac(x, y, p[0], L)
            dp = [dw] if mode.free is None else [dw, dL]
            return J, np.stack(dp, axis=1)

        def bc(ya, yb, p):
            base = [ya[4], ya[5], ya[1], ya[0], yb[1], yb[2], yb[3]]
            if mode.free is not None:
                base.append(mode.extra(p, yb))
            return np.array(base)
    else:
        keep = [6 + i for i in range(3) if i != mode.mj]

        def fun(x, y, p):
            L = p[1] if mode.free == "L" else mode.L
            h = p[1] if mode.free == "h" else mode.h
            return spatial_rhs(x, y, p[0], L, h)

        def fun_jac(x, y, p):
            L = p[1] if mode.free == "L" else mode.L
            h = p[1] if mode.free == "h" else mode.h
            J, dw, dL, dh = spatial_jac(x, y, p[0], L, h)
            dp = [dw] if mode.free is None else [dw, dL if mode.free == "L" else dh]
            return J, np.stack(dp, axis=1)

        def bc(ya, yb, p):
            base = [ya[0], ya[1], ya[2], ya[6], ya[7], ya[8], ya[3] ** 2 + ya[4] ** 2 + ya[5] ** 2 - 1.0,
                    ya[4], yb[9], yb[10], yb[11], yb[keep[0]], yb[keep[1]]]
            if mode.free is not None:
                base.append(mode.extra(p, yb))
            return np.array(base)
    if budget is not None:  # wall time checked at every evaluation (tick(0): the unit is a solve)
        fun = budget.wrap(fun, 0, note)
    return fun, bc, fun_jac


def _fresh_mesh(L: float, options: RotatingOptions) -> np.ndarray:
    n = int(max(options.min_nodes, math.ceil(options.nodes_per_length * L)))
    n = min(n, options.max_nodes // 4)
    return np.linspace(0.0, 1.0, n)


def _bvp(mode: _Mode, guess_fn, p0, options: RotatingOptions, node_cap: int | None = None,
         x: np.ndarray | None = None, budget: Budget | None = None, settle_rounds: int = 0):
    """Run solve_bvp from guess_fn(x).  Returns (sol, status).

    ``x``: the starting mesh on [0, 1] (e.g. :func:`adapted_mesh` of a neighbouring state);
    default a fresh uniform mesh.  ``node_cap`` (continuation trial steps) lowers max_nodes so
    that a step that is too long fails fast instead of refining a non-converging iterate up to
    options.max_nodes.  ``budget``: one tick per call (the unit is one BVP solve) and its
    wall-time limit checked inside; BudgetExceeded propagates to the entry point.
    ``settle_rounds`` (default 0: off): Newton-only solve_bvp rounds on the given mesh before it
    may refine, as :func:`wavefamily.continuation.driver._solve` (solve_bvp refines nearly every
    interval after a first Newton round that has not converged yet)."""
    if x is None:
        L_mesh = p0[1] if mode.free == "L" else mode.L
        x = _fresh_mesh(L_mesh, options)
    note = (f"{mode.model} solve at L = {mode.L:.6g}, h = {mode.h:.6g}" + (f" ({mode.free} free)" if mode.free else "")
            + f", {x.size} nodes")
    if budget is not None:
        budget.tick(1, note=note)
    y0 = guess_fn(x)
    max_nodes = min(options.max_nodes, node_cap) if node_cap else options.max_nodes
    max_nodes = max(max_nodes, 2 * x.size)
    # At fixed L the BVP is solved in sigma itself (the scaled mode with L = 1 on [0, L]):
    # solve_bvp's residual is relative to 1 + |dy/d(variable)|, and on x = sigma/L every
    # derivative carries a factor L, which makes the tolerance on the components that vanish on
    # the far-field circle (kappa', N', Lambda') L times stricter than on the others; in sigma
    # the residual test means the same at every L, so the mesh grows like L, not L^(4/3).
    scale = mode.L if mode.free is None else 1.0
    m_solve = mode if mode.free is not None else replace(mode, L=1.0)
    fun, bc, fun_jac = _funs(m_solve, budget, note)
    xs, pp, tol = x * scale, np.asarray(p0, dtype=float), solve_tol(options, mode.free)
    prev, rounds = np.inf, 0
    for _ in range(settle_rounds):
        rounds += 1
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            sol = solve_bvp(fun, bc, xs, y0, p=pp, tol=tol, bc_tol=options.bc_tol, fun_jac=fun_jac, max_nodes=xs.size)
        if sol.status != 1 or not (np.all(np.isfinite(sol.y)) and np.all(np.isfinite(sol.p))):
            break  # converged on the given mesh (status 0), or failed: taken as it is below
        r = float(np.max(sol.rms_residuals))
        xs, y0, pp = sol.x, sol.y, np.asarray(sol.p, dtype=float)
        if not r <= 0.5 * prev or np.mean(sol.rms_residuals > tol) <= 0.5:
            from wavefamily.continuation.driver import settled_mesh

            xs, y0 = settled_mesh(sol, tol)  # settled: solve_bvp's next round from here
            sol = None
            break
        prev = r
        sol = None
    else:
        sol = None
    if sol is None:
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            # a diverging Newton iterate may overflow inside solve_bvp; it reports that as a
            # failure status, which we turn into SINGULAR below (never a silent NaN)
            sol = solve_bvp(fun, bc, xs, y0, p=pp, tol=tol, bc_tol=options.bc_tol, fun_jac=fun_jac,
                            max_nodes=max(max_nodes, xs.size))
        if rounds:
            sol.niter = int(sol.niter) + 1  # solve_bvp's mesh rounds: the first Newton round and the refining ones
    if scale != 1.0:
        sol = _Unscaled(sol, scale)
    finite = np.all(np.isfinite(sol.y)) and np.all(np.isfinite(sol.p))
    if sol.status == 0 and finite:
        status = RotatingStatus.CONVERGED
    elif sol.status == 1:
        status = RotatingStatus.MESH_LIMIT
    else:
        status = RotatingStatus.SINGULAR
    return sol, status


class _Unscaled:
    """A solve_bvp result on sigma in [0, L] seen on x = sigma/L (x, sol(x); y, p unchanged;
    rms_residuals are per interval and need no change)."""

    def __init__(self, sol, L):
        self._s, self._L = sol, L
        self.x = sol.x / L
        self.y, self.p, self.status, self.niter = sol.y, sol.p, sol.status, sol.niter
        self.rms_residuals, self.message = sol.rms_residuals, sol.message
        inner = sol.sol
        self.sol = lambda x, nu=0: inner(np.asarray(x) * L, nu) * (L**nu)


def adapted_mesh(result: "RotatingResult", tol: float, L_new: float | None = None,
                 safety: float = 0.4, max_nodes: int | None = None, coarsen: float = 2.0) -> np.ndarray:
    """A mesh on x = sigma/L in [0, 1] sized for ``tol`` from a converged state's residuals.

    solve_bvp's rms residual on an interval of width H scales like H^3 (the derivative error of
    its 4th-order cubic-spline collocation), so the interval that had residual r is given the
    width H (safety tol / r)^(1/3) (factor limited to [1/20, 2]); the new mesh equidistributes
    that density.  A solve on it usually passes solve_bvp's residual test in its first round
    instead of refining a uniform mesh 3-5 times, and the mesh is re-made for every solve (it
    never accumulates nodes along a continuation).  ``L_new``: the target length when it
    differs from result.L (the density is kept per unit sigma, so a jump in L is allowed only
    through :func:`stretched_guess`, which inserts turns).  ``coarsen``: the largest factor by which
    an interval may widen in one solve (2; the helix branch allows 10, filament.continuation._mesh,
    because its correctors over-resolve the free end and a factor 2 ratchets the meshes up)."""
    sig = result.sigma
    H = np.diff(sig)
    r = np.asarray(result._rms, dtype=float)
    fac = np.clip((safety * tol / np.maximum(r, 1e-300)) ** (1.0 / 3.0), 0.05, coarsen)
    dens = 1.0 / (H * fac)  # nodes per unit sigma on each old interval
    return _mesh_from_density(sig, dens, L_new or result.L, max_nodes)


def _mesh_from_density(sig, dens, L_new, max_nodes=None):
    """Equidistribute a piecewise-constant density (per unit sigma on the intervals of the
    sigma-mesh ``sig``) onto [0, L_new] (linearly stretched) and return the mesh in x."""
    cum = np.concatenate([[0.0], np.cumsum(dens * np.diff(sig))])
    n = int(math.ceil(cum[-1] * L_new / sig[-1])) + 1
    n = max(n, 20)
    if max_nodes is not None:
        n = min(n, max(20, max_nodes // 2))
    x = np.interp(np.linspace(0.0, cum[-1], n), cum, sig / sig[-1])
    x[0], x[-1] = 0.0, 1.0
    return x


def stretched_guess(result: "RotatingResult", L_new: float, tol: float, safety: float = 0.4):
    """Guess and mesh for the planar state at L_new > result.L by inserting turns of circle.

    Far from both ends a long rotating filament lies on a circle about the tether (F ~ 0,
    N ~ 0, Lambda ~ 0, kappa ~ 1/R: Sec. Circular Orbits with alpha = 0).  The state at L is
    cut at sigma_s = L/2, the circle through that point (its position, tangent angle and
    curvature) is continued over L_new - L, and the outer part is rotated about the circle's
    centre by the inserted angle and shifted in sigma.  The intrinsic quantities (kappa, N,
    Lambda) are copied.  The mesh density of the middle is repeated over the insertion, so the
    mesh is sized to the number of turns.  Returns (guess_fn on x in [0, 1], x-mesh)."""
    L0 = result.L
    dL = L_new - L0
    sol = result._sol
    ss = 0.5 * L0
    th_s, k_s, N_s, Lam_s, ux_s, uy_s = sol(np.array([ss / L0]))[:, 0]
    cth, sth = math.cos(th_s), math.sin(th_s)
    # centre of the osculating circle at sigma_s: U_s + n_s / kappa_s with n_s = k x t_s
    cx, cy = ux_s - sth / k_s, uy_s + cth / k_s
    phi = k_s * dL  # inserted angle

    def guess(x):
        sg = np.asarray(x) * L_new
        out = np.empty((6, sg.size))
        a = sg <= ss
        b = (sg > ss) & (sg < ss + dL)
        c = sg >= ss + dL
        out[:, a] = sol(sg[a] / L0)
        d = sg[b] - ss
        ang = k_s * d
        out[0, b] = th_s + ang
        out[1, b], out[2, b], out[3, b] = k_s, N_s, Lam_s
        ca, sa = np.cos(ang), np.sin(ang)
        out[4, b] = cx + ca * (ux_s - cx) - sa * (uy_s - cy)
        out[5, b] = cy + sa * (ux_s - cx) + ca * (uy_s - cy)
        yc = sol((sg[c] - dL) / L0)
        cp, sp = math.cos(phi), math.sin(phi)
        out[0, c] = yc[0] + phi
        out[1:4, c] = yc[1:4]
        out[4, c] = cx + cp * (yc[4] - cx) - sp * (yc[5] - cy)
        out[5, c] = cy + sp * (yc[4] - cx) + cp * (yc[5] - cy)
        return out

    # mesh: the adapted density of the state at L0, its middle value repeated over the insertion
    sig = result.sigma
    H = np.diff(sig)
    r = np.asarray(result._rms, dtype=float)
    fac = np.clip((safety * tol / np.maximum(r, 1e-300)) ** (1.0 / 3.0), 0.05, 2.0)
    dens = 1.0 / (H * fac)
    mid = (sig[:-1] > 0.25 * L0) & (sig[1:] < 0.75 * L0)
    d_mid = float(np.median(dens[mid])) if mid.any() else float(np.median(dens))
    i = int(np.searchsorted(sig, ss))
    sig_new = np.concatenate([sig[:i], [ss, ss + dL], sig[i:] + dL])
    dens_new = np.concatenate([dens[:i - 1], [dens[i - 1], d_mid, dens[i - 1]], dens[i:]])
    x = _mesh_from_density(sig_new, dens_new, L_new)
    return guess, x


def _result_from(sol, status, mode: _Mode, options: RotatingOptions, steps: int = 0) -> RotatingResult:
    p = sol.p
    omega = float(p[0])
    L = float(p[1]) if mode.free == "L" else mode.L
    h = float(p[1]) if mode.free == "h" else mode.h
    x = sol.x
    y = sol.y
    sigma = L * x
    if mode.model == PLANAR:
        th, k, N, Lam, ux, uy = y
        r = np.column_stack([ux, uy, np.zeros_like(ux)])
        t = np.column_stack([np.cos(th), np.sin(th), np.zeros_like(th)])
        kappa = k.copy()
        T = Lam - k**2
        k_mid = float(sol.sol(0.5)[1])
        F0 = np.array([y[3, 0] * np.cos(th[0]) - y[2, 0] * np.sin(th[0]),
                       y[3, 0] * np.sin(th[0]) + y[2, 0] * np.cos(th[0]), 0.0])
        alpha_mid = 0.0
    else:
        r = y[0:3].T.copy()
        t = y[3:6].T.copy()
        m = y[6:9]
        F = y[9:12]
        kappa = np.sqrt(np.sum(m**2, axis=0))
        T = np.sum(F * y[3:6], axis=0) - kappa**2
        k_mid = float(np.linalg.norm(sol.sol(0.5)[6:9]))
        F0 = F[:, 0].copy()
        # mean t_z over the middle half by Gauss-Legendre on the C1 interpolant
        gx, gw = np.polynomial.legendre.leggauss(64)
        xs = 0.5 + 0.25 * gx
        alpha_mid = float(np.sum(gw * sol.sol(xs)[5]) / 2.0)
    amp = float(np.max(np.abs(kappa)))
    if status is RotatingStatus.CONVERGED and amp < options.amplitude_floor:
        status = RotatingStatus.STRAIGHT
    good = status is RotatingStatus.CONVERGED
    with np.errstate(divide="ignore"):
        Rc = 1.0 / abs(k_mid) if (good and k_mid != 0) else float("nan")
        period = 2 * math.pi / abs(omega) if (good and omega != 0) else float("nan")
    return RotatingResult(
        L=L, h=h, omega=omega if good else float("nan"), period=period, Rc_mid=Rc,
        alpha_mid=alpha_mid if good else float("nan"), sigma=sigma, r=r, t=t, kappa=kappa, T=T,
        tether_force=F0, status=status, model=mode.model, niter=int(sol.niter), n_nodes=int(x.size),
        max_residual=float(np.max(sol.rms_residuals)) if sol.rms_residuals.size else float("nan"),
        options=options, steps=steps, _sol=sol.sol if good else None,
        _rms=np.asarray(sol.rms_residuals) if good else None,
    )


# ---------------------------------------------------------------------------------------------
# guesses and single solves


def _guess_from(result: RotatingResult, model: str):
    """A guess function x -> state for `model` from a previous result (any L, same x grid)."""
    sol = result._sol
    if result.model == model:
        return lambda x: sol(x)
    if result.model == PLANAR and model == SPATIAL:
        return lambda x: planar_to_spatial(sol(x))
    raise ValueError("a spatial result cannot seed a planar solve")


def _largest_t_component(result: RotatingResult) -> int:
    return int(np.argmax(np.abs(result.t[-1])))


def solve_at(L: float, h: float, guess: RotatingResult, options: RotatingOptions, steps: int = 0,
             model: str | None = None, budget: Budget | None = None) -> RotatingResult:
    """One solve at fixed (L, h) with Omega unknown, from the state of ``guess`` (on the mesh
    adapted to the guess's residuals when it has them)."""
    model = model or (PLANAR if h == 0.0 and guess.model == PLANAR else SPATIAL)
    mj = _largest_t_component(guess) if model == SPATIAL else 2
    mode = _Mode(model=model, L=L, h=h, free=None, mj=mj)
    x = adapted_mesh(guess, solve_tol(options), L_new=L, max_nodes=options.max_nodes) if guess._rms is not None else None
    sol, status = _bvp(mode, _guess_from(guess, model), [guess.omega], options, x=x, budget=budget)
    return _result_from(sol, status, mode, options, steps)


def nodes_needed(L: float, tol: float) -> int:
    """Estimated (lower bound of the) final mesh of a planar state of length L at ``tol``:
    ~400 nodes for the two end regions plus ~81 per unit length of the far-field circle at
    tol 1e-8 (measured: 80761 nodes at L = 1000), scaling like tol^(-1/3) (the residual is
    O(H^3)).  Used to refuse, before computing, requests that cannot fit in max_nodes."""
    return int((400 + 81.0 * L) * (1e-8 / tol) ** (1.0 / 3.0))


def rotating_filament(L: float, h: float = 0.0, *, options: RotatingOptions | None = None, guess: RotatingResult | None = None,
                      raise_on_failure: bool = True, max_seconds: float | None = None,
                      progress: Progress = None) -> RotatingResult:
    """The rigidly rotating state of the tethered filament of length L in the flow h.

    Parameters
    ----------
    L : float
        Length in units of rho0, > 0.  For L <= L_c = 3.126862813499139 (h = 0) no rotating
        state exists: the result has status NO_ROTATING_STATE (and SolverError is raised).
        L is reachable while its estimated mesh (:func:`nodes_needed`, ~81 L nodes at tol
        1e-8) fits in ``options.max_nodes``; beyond, ValidationError says which L is.
    h : float
        Flow along k (Eq. rescale), 0 <= h < 1.  h = 0 gives the planar spiral (Eq. R2);
        h > 0 the helix (Eq. R3), reached by continuation in h from the planar state.
    options : RotatingOptions, optional
        Tolerances and mesh controls (defaults: tol 1e-8, which gives Omega and Rc_mid to
        about 1e-11 relative away from onset; see docs/filament.md).
    guess : RotatingResult, optional
        A nearby converged state to start from (skips the continuation from onset).
    raise_on_failure : bool
        Raise SolverError (with the result attached) unless the status is CONVERGED.
    max_seconds : float, optional
        Wall-time limit; when it is reached the result has status BUDGET (SolverError if
        raise_on_failure).  There is always a cap of MAX_SOLVES solve_bvp calls.
    progress : callable, "stderr" or None
        Where progress lines go while it runs (every 10 s); None (default): silent.

    Cost (docs/filament.md, scripts/bench_filament.py): continuation from onset up to L = 20
    (kept per process), then jumps with inserted turns of the far-field circle: linear in L.
    Measured from a cold start on a heavily loaded 2-core machine: L = 100 in 15 s, L = 1000
    in 31-53 s (before: neither finished in 150 s); with the L = 20 state kept, L = 100 in 3 s.

    Returns
    -------
    RotatingResult
    """
    from wavefamily.filament import continuation as cont  # local: continuation imports this module
    from wavefamily.filament.onset import critical_length, onset_length

    L = _check_L(L)
    h = _check_h(h)
    raise_on_failure = boolean("raise_on_failure", raise_on_failure)
    options = options or RotatingOptions()
    if not isinstance(options, RotatingOptions):
        raise ValidationError("options", options, "a RotatingOptions (or None)")
    if guess is not None and not (isinstance(guess, RotatingResult) and guess.ok):
        raise ValidationError("guess", getattr(guess, "status", guess), "a converged RotatingResult")
    need = nodes_needed(L, options.tol) * (2 if h > 0 else 1)
    if need > options.max_nodes:
        L_max = max(0.0, (options.max_nodes / (2 if h > 0 else 1) / (1e-8 / options.tol) ** (1 / 3) - 400) / 81.0)
        raise ValidationError("L", L, f"a length <= {L_max:.0f} at tol {options.tol:g} and max_nodes "
                              f"{options.max_nodes} (raise RotatingOptions.max_nodes, up to {MAX_NODES_LIMIT}, "
                              "or loosen tol)", f"it needs about {need} mesh nodes")
    budget = cont.make_budget(max_seconds, progress)
    L_c = critical_length()
    # below onset the straight state is linearly stable and no rotating branch bifurcates
    # (h = 0: L_c; h > 0: the Hopf length L_H(h) > L_c, wavefamily.filament.onset.onset_length)
    L_on = L_c if h == 0.0 else onset_length(h)[0]
    if L <= L_on:
        res = _failed(L, h, RotatingStatus.NO_ROTATING_STATE, options)
        if raise_on_failure:
            what = "L_c" if h == 0.0 else f"L_H(h = {h})"
            raise SolverError(f"L = {L!r} <= {what} = {L_on:.10f}: {res.status.message}", res)
        return res
    try:
        if guess is not None:
            budget.tick(0)
            res = solve_at(L, h, guess, options, model=PLANAR if (h == 0.0 and guess.model == PLANAR) else SPATIAL,
                           budget=budget)
        elif h == 0.0:
            res = cont.planar_at(L, options, budget=budget)
        else:
            base = cont.planar_at(L, options, budget=budget)
            if not base.ok:
                res = base
            else:
                res = cont.helix_at(base, h, options, budget=budget)
    except BudgetExceeded:
        res = _failed(L, h, RotatingStatus.BUDGET, options)
    if raise_on_failure and not res.ok:
        raise SolverError(f"rotating_filament(L={L}, h={h}): {res.status.message}"
                          + (f" (after {budget.elapsed:.1f} s, {budget.used} BVP solves)"
                             if res.status is RotatingStatus.BUDGET else ""), res)
    return res


def _failed(L, h, status, options) -> RotatingResult:
    e = np.zeros(0)
    return RotatingResult(L=L, h=h, omega=float("nan"), period=float("nan"), Rc_mid=float("nan"),
                          alpha_mid=float("nan"), sigma=e, r=np.zeros((0, 3)), t=np.zeros((0, 3)),
                          kappa=e, T=e, tether_force=np.zeros(3), status=status,
                          model=PLANAR if h == 0 else SPATIAL, options=options)
