"""Pseudo-arclength continuation on top of ``scipy.integrate.solve_bvp``.

The problem interface
---------------------
A :class:`ContinuationProblem` is an ordinary ``solve_bvp`` problem in which ONE of the
unknown parameters is the continuation parameter ``lam = p[index]``:

``fun(x, y, p) -> dy``
    ``x`` shape (m,), ``y`` shape (n, m), ``p`` shape (k,) (all parameters, ``lam``
    included); returns shape (n, m).  Pure: must not modify its inputs.
``bc(ya, yb, p) -> r``
    ``ya``, ``yb`` shape (n,); returns shape (n + k - 1,): the boundary conditions of the
    problem AT FIXED ``lam`` (``solve_bvp`` with the other k - 1 parameters free).

Optional: ``fun_jac(x, y, p) -> (df_dy (n, n, m), df_dp (n, k, m))`` and ``bc_jac(ya, yb, p) ->
(dbc_dya (n + k - 1, n), dbc_dyb (n + k - 1, n), dbc_dp (n + k - 1, k))``, the analytic Jacobians in
the full ``p`` (the driver drops the ``lam`` column for fixed-``lam`` solves and appends the
arclength row for the corrector); without them solve_bvp uses finite differences.

Nothing else is needed.  The driver solves the fixed-``lam`` problem for the first point
(so the branch starts exactly on the given ``lam``), then frees ``lam`` and adds ONE boundary
condition, the pseudo-arclength condition

    <X - X1, t>_W = ds,   X = (y(a), y(b), p),
    <dX, dX>_W = sum_i w_i (dy_i(a)^2 + dy_i(b)^2) / 2 + sum_j wp_j dp_j^2,

with t the unit secant tangent through the last two points.  A solution of an ODE BVP is
fixed by its boundary values and parameters (uniqueness of the initial-value problem), so X
is a faithful coordinate of the branch; measuring arclength on X keeps the augmented problem
a plain solve_bvp problem (n states, k free parameters, n + k conditions) whose residual does
not involve interpolants of earlier solutions (which would force the mesh to resolve their
kinks).  Weights ``state_weights`` w_i >= 0 and ``param_weights`` wp_j >= 0; a zero weight
leaves a component out of the arclength (e.g. a period that diverges).

Method
------
Predictor: secant.  The first secant comes from a fixed-``lam`` solve at
``lam0 + direction * first_step`` (``first_step = 1e-3 * ds / sqrt(wp)``: a step so small that
the solve converges from the start point in one or two Newton iterations on its mesh), after
which the arclength steps take over; a full natural-parameter step of ``ds / sqrt(wp)`` there
used to fail ten times at the rotating branch's start (a change of 0.45 in E/g near the
separatrix).
Corrector: ``solve_bvp`` on the augmented problem.  Step control: grow after easy solves,
shrink after hard ones, halve and retry on failure down to ``ds_min``; a corrected point
farther than ``max_corrector_distance * ds`` from its predictor is rejected.  The mesh is
bounded by ``max_nodes``.  With ``mesh="residual"`` (default) it is re-adapted after every
accepted point from that solution's collocation residuals (:func:`residual_mesh`: pruned where
the solution became easy, refined where it became hard), and a corrector's mesh may grow at
most ``max_node_growth`` times (a diverging corrector fails fast instead of refining to
``max_nodes``), and every solve settles its Newton on the given mesh before solve_bvp may
refine (``settle_rounds``, :func:`_solve`: an unconverged first round otherwise makes solve_bvp
triple the mesh); with ``mesh="grow"`` the accepted mesh is kept (solve_bvp only adds nodes)
and re-adapted (equidistributed arclength of the solution curve) when it grows past
``remesh_threshold * max_nodes``.  Folds: sign change of the ``lam``
component of consecutive secants, then located as the extremum of ``lam`` along the local
arclength (bounded Brent search to ``fold_tol``).  The branch ends exactly on ``lam_min`` or
``lam_max``: a step that crosses one is replaced by a fixed-``lam`` solve on it.

Budget: ``ContinuationOptions.max_seconds`` (wall time) and ``progress`` (a callable or "stderr",
one line at most every ``progress_every`` seconds while it runs); the wall clock is checked at every
right-hand-side evaluation, so a solve_bvp call that runs long is stopped inside, and the
branch so far is returned (or raised with SolverError) with status BUDGET_EXCEEDED.

Example: Bratu's problem ``u'' + lam exp(u) = 0``, ``u(0) = u(1) = 0`` (fold at
lam = 3.51383...) is ``fun = lambda x, y, p: np.vstack([y[1], -p[0] * np.exp(y[0])])``,
``bc = lambda ya, yb, p: np.array([ya[0], yb[0]])`` with ``n=2, k=1, index=0``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from scipy.integrate import solve_bvp

from wavefamily import _validate as V
from wavefamily.continuation import core
from wavefamily.continuation.branch import Branch
from wavefamily.continuation.options import ContinuationOptions

__all__ = ["ContinuationProblem", "BVPKind", "continuation", "solve_fixed", "remesh", "residual_mesh", "settled_mesh"]


@dataclass(frozen=True)
class ContinuationProblem:
    """A solve_bvp problem with a continuation parameter ``p[index]`` (see module docstring).

    Attributes
    ----------
    fun, bc : callable
        ``fun(x, y, p)`` shape (n, m); ``bc(ya, yb, p)`` shape (n + k - 1,).
    n : int
        Number of ODE states.
    k : int
        Number of parameters, the continuation parameter included.
    index : int
        Position of the continuation parameter in ``p``.
    state_weights : tuple of float or None
        Arclength weights of the states, length n, >= 0 (None: all 1).
    param_weights : tuple of float or None
        Arclength weights of the parameters, length k, >= 0, ``param_weights[index] > 0``
        (None: all 1).
    fun_jac, bc_jac : callable or None
        Analytic Jacobians in the full ``p`` (see the module docstring); None: finite differences.
    observe : callable or None
        ``observe(sol, p, x) -> dict[str, float]``: observables stored per point in
        ``Branch.data``; ``sol(x, nu=0)`` is the solve_bvp interpolant restricted to the n
        states (shape (n, len(x))), ``p`` shape (k,), ``x`` the solution's mesh.
    admissible : callable or None
        ``admissible(data) -> str or None`` on the observables of a converged solve: a
        string (the reason) rejects the point as if the corrector had failed (e.g. an
        unfolding parameter that did not come out ~0).  Needs ``observe``.
    name : str
    """

    fun: Callable
    bc: Callable
    n: int
    k: int
    index: int
    state_weights: tuple | None = None
    param_weights: tuple | None = None
    observe: Callable | None = None
    admissible: Callable | None = None
    name: str = ""
    fun_jac: Callable | None = None
    bc_jac: Callable | None = None

    def __post_init__(self):
        if not (isinstance(self.n, int) and self.n >= 1):
            raise ValueError(f"ContinuationProblem.n must be an int >= 1, got {self.n!r}")
        if not (isinstance(self.k, int) and self.k >= 1):
            raise ValueError(f"ContinuationProblem.k must be an int >= 1, got {self.k!r}")
        if not (isinstance(self.index, int) and 0 <= self.index < self.k):
            raise ValueError(f"ContinuationProblem.index must be in [0, {self.k - 1}], got {self.index!r}")
        if self.state_weights is not None:
            w = np.asarray(self.state_weights, dtype=float)
            if w.shape != (self.n,) or np.any(w < 0) or not np.all(np.isfinite(w)):
                raise ValueError(f"state_weights must be {self.n} finite numbers >= 0, got {self.state_weights!r}")
        if self.param_weights is not None:
            w = np.asarray(self.param_weights, dtype=float)
            if w.shape != (self.k,) or np.any(w < 0) or not np.all(np.isfinite(w)):
                raise ValueError(f"param_weights must be {self.k} finite numbers >= 0, got {self.param_weights!r}")
            if w[self.index] <= 0:
                raise ValueError("param_weights[index] (the continuation parameter) must be > 0")
        if self.admissible is not None and self.observe is None:
            raise ValueError("ContinuationProblem.admissible needs observe (it judges the observables)")

    @property
    def wy(self) -> np.ndarray:
        return np.ones(self.n) if self.state_weights is None else np.asarray(self.state_weights, dtype=float)

    @property
    def wp(self) -> np.ndarray:
        return np.ones(self.k) if self.param_weights is None else np.asarray(self.param_weights, dtype=float)


@dataclass
class _Point:
    """One converged point (internal): solve_bvp result restricted to the problem's states."""

    x: np.ndarray          # (m,)
    y: np.ndarray          # (n, m)
    p: np.ndarray          # (k,)
    sol: Callable          # x -> (n, len(x)) interpolant
    niter: int
    rms: float
    bc_res: float
    guess_x: np.ndarray    # mesh for the next predictor (re-adapted if the mesh grew)
    data: dict = field(default_factory=dict)


class _Restricted:
    """A solve_bvp interpolant restricted to its first n components (the problem's states)."""

    def __init__(self, sol, n):
        self._sol, self._n = sol, n

    def __call__(self, x, nu=0):
        return self._sol(x, nu)[: self._n]


def _solve(fun, bc, x, y, p, options, fun_jac=None, bc_jac=None, budget=None, max_nodes=None,
           fail_above: float | None = None):
    """solve_bvp with the driver's tolerances; floating-point trouble is a failed solve.

    ``budget`` (the running continuation's): its wall time is checked at every right-hand-side
    evaluation (:meth:`Budget.wrap`; :class:`wavefamily._validate.BudgetExceeded` propagates to
    the core).

    Newton before refinement (``options.settle_rounds``, mesh="residual" only): solve_bvp refines
    after each Newton round (at most 4 Jacobians), and where that round has not converged its
    residuals are the Newton error's, not the mesh's: it then inserts 2 nodes in nearly every
    interval.  Measured on the rotating branch near the separatrix (E/g 1.001 .. 1.01): from a
    residual-adapted mesh that suffices for the converged state (5829 nodes at tol 1e-9), every
    corrector and the second fixed-E/g solve went to 3x the nodes (17485) and the next
    residual mesh shrank them back by 3x, and each failed corrector Newton-iterated on 3x the
    nodes up to max_nodes (2-5 CPU s each at tol 1e-9; 9 of them at the branch's start).  So the
    solve first runs up to ``settle_rounds`` solve_bvp calls that may not add a node
    (max_nodes = the mesh size: one Newton round each, from the last one's iterate), until it
    converges there, or at most half its intervals are above tol (the mesh's residual, which
    solve_bvp refines locally), or its largest residual stops halving; only then solve_bvp
    refines, from the settled iterate, within the cap.  The
    returned ``niter`` counts solve_bvp's mesh rounds as a plain call would (the first Newton
    round and the refining rounds; the step control's measure).  When the first round needs
    no settling, the refining call starts from solve_bvp's own next mesh and state
    (:func:`settled_mesh`), so the solve is the plain solve_bvp call's, node for node.  ``fail_above`` (the
    pseudo-arclength corrector's): a settled iterate whose largest residual is above it fails
    without refinement (a predictor the Newton cannot reach from: refining its iterate only
    spends Newton rounds on ever more nodes up to the cap).
    """
    if budget is not None:
        fun = budget.wrap(fun, note=lambda xx, *_: f"solve_bvp on {xx.size} nodes")
    kw = {}
    if fun_jac is not None:
        kw["fun_jac"] = fun_jac
    if bc_jac is not None:
        kw["bc_jac"] = bc_jac
    cap = options.max_nodes if max_nodes is None else max_nodes

    def call(xx, yy, pp, nodes):
        # solve_bvp's Newton may wander through huge trial states: overflow there is a failed
        # solve (we check finiteness below), not an exception.
        with np.errstate(over="ignore", invalid="ignore", divide="ignore", under="ignore"):
            try:
                r = solve_bvp(fun, bc, xx, yy, p=pp, tol=options.bvp_tol, bc_tol=options.bc_tol, max_nodes=nodes, **kw)
            except (FloatingPointError, np.linalg.LinAlgError, ValueError, ZeroDivisionError):
                return None
        rp = np.zeros(0) if r.p is None else np.asarray(r.p, dtype=float)
        if not (np.all(np.isfinite(r.y)) and np.all(np.isfinite(rp))):
            return None
        return r

    rounds = 0
    settle = options.settle_rounds if options.mesh == "residual" else 0
    prev = np.inf
    for _ in range(settle):
        res = call(x, y, p, max(x.size, 2))
        if res is None or res.status == 2:  # overflow or a singular Jacobian: failed
            return None
        rounds += int(res.niter)
        if res.success:
            res.niter = rounds
            return res
        r = float(np.max(res.rms_residuals)) if res.rms_residuals is not None else np.inf
        if fail_above is not None and not r <= max(1.0, fail_above):
            # a relative residual above 1 (the collocation defect larger than the right-hand
            # side): the corrector's iterate is nowhere near a solution.  Measured on the
            # rotating branch's start at tol 1e-8 and 1e-9: the correctors that failed had
            # 20 .. 6000 after their first round, those that converged at most 5e-2
            return None
        x, y, p = res.x, res.y, (None if p is None else np.asarray(res.p, dtype=float))
        if not np.isfinite(r) or r > 0.5 * prev or np.mean(res.rms_residuals > options.bvp_tol) <= 0.5:
            # settled: at most half the intervals above tol (the mesh's residual, not the
            # Newton's: solve_bvp refines only those), or the residual no longer halves:
            # refine from here, as solve_bvp's next round would (its insertion, its spline)
            x, y = settled_mesh(res, options.bvp_tol)
            break
        prev = r
    if settle and fail_above is not None:
        if not r <= fail_above:
            return None
        # a settled corrector needs a local refinement (at most half its intervals above tol):
        # beyond CORRECTOR_ROUNDS refining rounds solve_bvp is refining a wandering Newton
        # (measured on the librating branch at tol 1e-9 near E/g = 0.964, 0.966 and 0.997:
        # settled at 3e-9 .. 9e-9, then 14-16 rounds to 13000-17000 nodes and the cap, ~30 CPU s
        # each; the good refinements there and on the rotating branch take at most 3 rounds)
        for k in range(CORRECTOR_ROUNDS):
            res = call(x, y, p, x.size)
            if res is None or res.status == 2:
                return None
            if res.success:
                res.niter = k + 2  # the first Newton round and these
                return res
            x, y = settled_mesh(res, options.bvp_tol)
            p = None if p is None else np.asarray(res.p, dtype=float)
            if x.size > cap:
                return None
        return None
    res = call(x, y, p, max(cap, x.size))
    if res is None or not res.success:
        return None
    # the step control's measure, solve_bvp's mesh rounds: the first Newton round and the
    # refining call's rounds (the extra settling rounds on the same mesh not counted), so an
    # uninterrupted solve_bvp path counts what a plain solve_bvp call does
    res.niter = int(res.niter) + (1 if rounds else 0)
    return res


#: Refining rounds a settled pseudo-arclength corrector may take (:func:`_solve`)
CORRECTOR_ROUNDS = 6


def settled_mesh(res, tol: float):
    """(x (m',), y (n, m')): the mesh and starting state solve_bvp's next round would use after
    the round that returned ``res`` (its insertion rule: one node in each interval with
    tol < rms < 100 tol, two where rms >= 100 tol; the state from its C1 spline ``res.sol``), so
    that a solve continued from them takes the path of an uninterrupted solve_bvp."""
    x, r = res.x, res.rms_residuals
    one = np.flatnonzero((r > tol) & (r < 100 * tol))
    two = np.flatnonzero(r >= 100 * tol)
    # scipy.integrate._bvp.modify_mesh's arithmetic, so that the nodes are the very same
    new = np.sort(np.hstack((x, 0.5 * (x[one] + x[one + 1]), (2 * x[two] + x[two + 1]) / 3,
                             (x[two] + 2 * x[two + 1]) / 3)))
    return new, res.sol(new)


def remesh(sol, x, nodes: int) -> np.ndarray:
    """A mesh of ``nodes`` points on [x[0], x[-1]] equidistributing the solution's arclength.

    Parameters
    ----------
    sol : callable
        ``sol(x, nu)`` -> shape (n, len(x)), the solution and its derivative (nu = 1).
    x : numpy.ndarray, shape (m,)
        Current mesh.
    nodes : int

    Returns
    -------
    numpy.ndarray, shape (nodes,)
        Half of the density is uniform, half follows ``sqrt(1 + sum_i (L y_i'/range_i)^2)``,
        so the fast regions keep their nodes while no interval becomes empty.
    """
    fine = np.unique(np.concatenate([x, 0.5 * (x[1:] + x[:-1])]))
    y = sol(fine)
    dy = sol(fine, 1)
    span = np.ptp(y, axis=1)
    span = np.where(span > 0, span, 1.0)
    L = fine[-1] - fine[0]
    m = np.sqrt(1.0 + np.sum((L * dy / span[:, None]) ** 2, axis=0))
    m = m + m.mean()
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (m[1:] + m[:-1]) * np.diff(fine))])
    new = np.interp(np.linspace(0.0, cum[-1], nodes), cum, fine)
    new[0], new[-1] = x[0], x[-1]
    return new


# The residual of solve_bvp's collocation (the defect of its C1 cubic interpolant, rms per
# interval) scales as h^3 on smooth solutions: measured on the librating wave at E/g = 0.5
# (tol 1e-8, 3293 nodes), halving h divides the rms residuals by 7.7-8.3.
_RESIDUAL_ORDER = 3.0


def residual_mesh(x, rms, tol: float, *, safety: float = 0.5, floor: float = 0.5, min_nodes: int = 10,
                  max_nodes: int = 20000) -> np.ndarray:
    """A mesh on [x[0], x[-1]] whose predicted collocation residuals are ``safety * tol``.

    From a converged solve_bvp result on the mesh ``x`` with per-interval rms residuals
    ``rms`` (its ``rms_residuals``), the residual density ``c_i = rms_i / h_i^3``
    (``_RESIDUAL_ORDER``) is equidistributed: the new mesh has local step
    ``h(x) = (safety * tol / c(x))^(1/3)``, so that the next solve on a nearby solution meets
    ``tol`` on its starting mesh (one Newton solve, no refinement rounds) while the mesh does
    not keep the nodes an earlier solution needed elsewhere (it is pruned, not only grown).

    Parameters
    ----------
    x : numpy.ndarray, shape (m,)
    rms : numpy.ndarray, shape (m - 1,)
    tol : float
        solve_bvp's ``tol``.
    safety : float
        Target residual as a fraction of ``tol`` (0 < safety <= 1).
    min_nodes, max_nodes : int
        Bounds of the new mesh size.

    Returns
    -------
    numpy.ndarray, shape (nodes,)
        Increasing, with the end points of ``x``.
    """
    h = np.diff(x)
    r = np.where(np.isfinite(rms), np.asarray(rms, dtype=float), 0.0)
    rho = (np.maximum(r, 0.0) / h ** _RESIDUAL_ORDER) ** (1.0 / _RESIDUAL_ORDER)  # nodes per unit length, up to a factor
    # floor: a fraction of the mean density, so that no interval empties where the residual is
    # at rounding level; the slow passage near the top of a libration close to the separatrix
    # needs it: with a floor of 1/4 alpha at E/g = 0.999 (tol 1e-8) was off by 1.0e-8 relative,
    # with 1/2 by 9.6e-9 (the grown meshes of mesh="grow": 1.2e-9 on 20% more nodes)
    total = float(np.sum(rho * h))
    rho = np.maximum(rho, floor * total / (x[-1] - x[0]))
    cum = np.concatenate([[0.0], np.cumsum(rho * h)])
    nodes = int(np.ceil(cum[-1] / (safety * tol) ** (1.0 / _RESIDUAL_ORDER))) + 1
    nodes = min(max(nodes, min_nodes), max_nodes)
    new = np.interp(np.linspace(0.0, cum[-1], nodes), cum, x)
    new[0], new[-1] = x[0], x[-1]
    return new


def _point(problem, res, options) -> _Point:
    n = problem.n
    sol = _Restricted(res.sol, n)
    p = np.array(res.p, dtype=float)
    with np.errstate(over="ignore", invalid="ignore"):
        bc_res = float(np.max(np.abs(problem.bc(res.y[:n, 0], res.y[:n, -1], p))))
    x = res.x
    guess_x = x
    if options.mesh == "residual" and res.rms_residuals is not None and x.size > 2:
        guess_x = residual_mesh(x, res.rms_residuals, options.bvp_tol, safety=options.mesh_safety,
                                max_nodes=options.max_nodes)
    elif x.size > options.remesh_threshold * options.max_nodes:
        guess_x = remesh(sol, x, options.remesh_nodes)
    pt = _Point(x=x, y=res.y[:n], p=p, sol=sol, niter=int(res.niter),
                rms=float(np.max(res.rms_residuals)), bc_res=bc_res, guess_x=guess_x)
    if problem.observe is not None:
        pt.data = {k: float(v) for k, v in problem.observe(sol, p, x).items()}
        if problem.admissible is not None and problem.admissible(pt.data) is not None:
            return None
    return pt


def solve_fixed(problem: ContinuationProblem, x, y, p, options: ContinuationOptions, budget=None):
    """Solve the problem at fixed ``lam = p[index]`` (the other parameters free).

    Parameters
    ----------
    x : numpy.ndarray, shape (m,)
    y : numpy.ndarray, shape (n, m)
        Initial guess.
    p : numpy.ndarray, shape (k,)
        Guess of all parameters; ``p[index]`` is held fixed.
    budget : wavefamily._validate.Budget or None
        Checked at every right-hand-side evaluation (None: none).

    Returns
    -------
    _Point or None
        None if solve_bvp failed or the point is not admissible.
    """
    p = np.asarray(p, dtype=float)
    lam = p[problem.index]
    free = [j for j in range(problem.k) if j != problem.index]

    def full(pf):
        out = np.empty(problem.k)
        out[free] = pf
        out[problem.index] = lam
        return out

    def fun(xx, yy, pf=None):
        return problem.fun(xx, yy, full(pf if pf is not None else np.empty(0)))

    def bc(ya, yb, pf=None):
        return problem.bc(ya, yb, full(pf if pf is not None else np.empty(0)))

    fun_jac = bc_jac = None
    if problem.fun_jac is not None:
        def fun_jac(xx, yy, pf=None):
            J, Jp = problem.fun_jac(xx, yy, full(pf if pf is not None else np.empty(0)))
            return (J, Jp[:, free]) if free else J
    if problem.bc_jac is not None:
        def bc_jac(ya, yb, pf=None):
            A, B, P = problem.bc_jac(ya, yb, full(pf if pf is not None else np.empty(0)))
            return (A, B, P[:, free]) if free else (A, B)
    pf0 = p[free] if free else None
    if free:
        res = _solve(fun, bc, x, y, pf0, options, fun_jac, bc_jac, budget)
    else:
        res = _solve(lambda xx, yy: fun(xx, yy), lambda ya, yb: bc(ya, yb), x, y, None, options,
                     None if fun_jac is None else (lambda xx, yy: fun_jac(xx, yy)),
                     None if bc_jac is None else (lambda ya, yb: bc_jac(ya, yb)), budget)
    if res is None:
        return None
    # re-insert lam so that the point carries every parameter
    res.p = full(res.p if free else np.empty(0))
    return _point(problem, res, options)


def _vec(pt: _Point) -> np.ndarray:
    """The branch coordinate X = (y(a), y(b), p) of a point, shape (2 n + k,)."""
    return np.concatenate([pt.y[:, 0], pt.y[:, -1], pt.p])


def _weights(problem) -> np.ndarray:
    return np.concatenate([0.5 * problem.wy, 0.5 * problem.wy, problem.wp])


def _distance(problem, a: _Point, b: _Point) -> float:
    d = _vec(a) - _vec(b)
    return float(np.sqrt(np.sum(_weights(problem) * d * d)))


def _arclength_solve(problem, base: _Point, t0: _Point, t1: _Point, dt: float, ds: float,
                     guess: tuple, options, budget=None):
    """Corrector: solve with lam free and the pseudo-arclength condition.

    The unit tangent is ``(X(t1) - X(t0)) / dt``; the condition is <X - X(base), t>_W = ds.
    ``guess`` is (x, y (n, m), p (k,)).
    """
    n = problem.n
    W = _weights(problem)
    tan = W * (_vec(t1) - _vec(t0)) / dt
    xb = _vec(base)

    def bc(ya, yb, p):
        r = problem.bc(ya, yb, p)
        X = np.concatenate([ya, yb, p])
        return np.concatenate([r, [np.dot(X - xb, tan) - ds]])

    bc_jac = None
    if problem.bc_jac is not None:
        def bc_jac(ya, yb, p):
            A, B, P = problem.bc_jac(ya, yb, p)
            return (np.vstack([A, tan[None, :n]]), np.vstack([B, tan[None, n:2 * n]]),
                    np.vstack([P, tan[None, 2 * n:]]))

    x, y, p = guess
    # a corrector that diverges makes solve_bvp refine towards max_nodes (measured: 4-8 s per
    # failed step on the librating branch near E/g = 0.8 against 0.1-0.2 s per good one); its
    # mesh may grow only max_node_growth times the predictor's, so a bad step fails fast and is
    # halved
    cap = options.max_nodes
    if options.max_node_growth is not None and options.mesh == "residual":
        cap = min(cap, max(int(options.max_node_growth * x.size), 100))
    # a corrector whose settled residual asks for more than max_node_growth times the nodes
    # (the residual ~ h^3) fails at once and the step is halved
    fail = None if options.max_node_growth is None else options.bvp_tol * options.max_node_growth ** _RESIDUAL_ORDER
    res = _solve(problem.fun, bc, x, y, p, options, problem.fun_jac, bc_jac, budget, max_nodes=cap, fail_above=fail)
    if res is None:
        return None
    return _point(problem, res, options)


def _predict(problem, base: _Point, t0: _Point, t1: _Point, dt: float, ds: float):
    x = base.guess_x
    y = base.sol(x) + ds * (t1.sol(x) - t0.sol(x)) / dt
    p = base.p + ds * (t1.p - t0.p) / dt
    return x, y, p


def _blend(a: _Point, b: _Point, f: float):
    """Linear interpolation (1 - f) a + f b on a's guess mesh."""
    x = a.guess_x
    return x, (1 - f) * a.sol(x) + f * b.sol(x), (1 - f) * a.p + f * b.p


def continuation(problem: ContinuationProblem, x0, y0, p0, lam_min: float, lam_max: float,
                 options: ContinuationOptions = ContinuationOptions(), *, direction: int = 1) -> Branch:
    """Continue a solve_bvp problem in ``lam = p[index]`` from ``p0[index]`` to an end of
    ``[lam_min, lam_max]`` by pseudo-arclength.

    Parameters
    ----------
    problem : ContinuationProblem
    x0 : numpy.ndarray, shape (m,)
    y0 : numpy.ndarray, shape (n, m)
    p0 : numpy.ndarray, shape (k,)
        Starting guess; the first point is solved at ``lam = p0[index]`` exactly.
    lam_min, lam_max : float
        The branch stops (landing exactly) where it first leaves this interval;
        ``lam_min <= p0[index] <= lam_max``.
    options : ContinuationOptions
    direction : {+1, -1}
        Initial direction of ``lam``.

    Returns
    -------
    Branch
        Raises :class:`SolverError` (with the Branch attached) unless the status is
        COMPLETED, when ``options.raise_on_failure`` (the default).
    """
    p0 = np.asarray(p0, dtype=float)
    if p0.shape != (problem.k,):
        raise V.ValidationError("p0", f"<array of shape {p0.shape}>", f"an array of shape ({problem.k},)")
    if not isinstance(options, ContinuationOptions):
        raise V.ValidationError("options", options, "a ContinuationOptions")
    kind = BVPKind(problem, options)
    return core.run(kind, lam_min, lam_max, options, guess=(np.asarray(x0, dtype=float), np.asarray(y0, dtype=float), p0),
                    lam0=float(p0[problem.index]), direction=direction)


class BVPKind:
    """The solve_bvp problem kind of the continuation core (:mod:`wavefamily.continuation.core`).

    A point is a :class:`_Point`; a guess is ``(x (m,), y (n, m), p (k,))``; the branch
    coordinate is X = (y(a), y(b), p) with the weights of the problem (module docstring).
    """

    def __init__(self, problem: ContinuationProblem, options: ContinuationOptions):
        self.problem, self.options = problem, options
        self.name = problem.name
        self.lam_scale = 1.0 / float(np.sqrt(problem.wp[problem.index]))
        self.budget = None

    def lam(self, pt):
        return float(pt.p[self.problem.index])

    def distance(self, a, b):
        return _distance(self.problem, a, b)

    def distance_to_guess(self, pt, guess):
        x, y, p = guess
        pred = _Point(x=x, y=y, p=p, sol=None, niter=0, rms=0.0, bc_res=0.0, guess_x=x)
        return _distance(self.problem, pt, pred)

    def solve_at(self, lam, guess):
        x, y, p = guess
        p = np.array(p, dtype=float)
        p[self.problem.index] = lam
        return solve_fixed(self.problem, x, y, p, self.options, self.budget)

    def guess_of(self, pt, lam):
        p = pt.p.copy()
        p[self.problem.index] = lam
        return pt.guess_x, pt.sol(pt.guess_x), p

    def correct(self, base, t0, t1, dt, ds, guess):
        return _arclength_solve(self.problem, base, t0, t1, dt, ds, guess, self.options, self.budget)

    def predict(self, base, t0, t1, dt, ds):
        return _predict(self.problem, base, t0, t1, dt, ds)

    def blend(self, a, b, f):
        return _blend(a, b, f)

    def niter(self, pt):
        return pt.niter

    def record(self, pt):
        return {"nodes": pt.x.size, "rms": pt.rms, "bc_res": pt.bc_res, "p": pt.p, "data": pt.data,
                "solution": (pt.x, pt.y, pt.p, pt.sol), "remeshed": pt.guess_x is not pt.x}
