"""Continuation of the rotating states: in L from onset (h = 0, planar, Eq. R2) and in h from
the planar state (spatial, Eq. R3).

Method: pseudo-arclength in the plane (lambda, w Omega) of the free parameter lambda (L or h)
and the rotation rate, written as one extra boundary condition of the BVP, with a secant
predictor for both the parameters and the whole state (y_pred = y1 + s (y1 - y0)) and step
halving on failure.  Near onset the branch is the parabola L - L_c ~ c Omega^2 (a square-root
fold of Omega(L), vertical in L), so it is started on the Omega axis: two solves at fixed small
Omega with L free, from the linear mode Omega psi of the onset analysis.  Every solve re-meshes
(fresh uniform mesh), so the mesh never accumulates along the branch.

The planar branch in L (:func:`planar_branch`) corrects by default on the Chebyshev collocation
of :mod:`wavefamily.filament.planar_cheb` (:class:`_ChebyshevKind`, a problem kind of the same
continuation core with the same predictor and step control; ``method="solve_bvp"`` keeps the
solve_bvp corrector :class:`_RotatingKind`, which the branches in h and :func:`planar_at` use).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.interpolate import BarycentricInterpolator

from wavefamily._validate import Budget, BudgetExceeded, choice, integer, real
from wavefamily.filament import planar_cheb
from wavefamily.filament.onset import _check_h, _check_L, critical_length, generalised_mode, onset_root
from wavefamily.filament.rotating import (
    MAX_SOLVES,
    PLANAR,
    SPATIAL,
    RotatingOptions,
    RotatingResult,
    RotatingStatus,
    _bvp,
    _Mode,
    _result_from,
    SPATIAL as _SPATIAL,
    adapted_mesh,
    solve_tol,
    planar_to_spatial,
    stretched_guess,
)

__all__ = ["FilamentBranch", "BranchOptions", "onset_state", "planar_branch", "helix_branch",
           "planar_at", "helix_at", "onset_coefficient"]


#: Largest factor by which the mesh of a helix (Eq. R3) may coarsen from one solve to the next
#: (:func:`_mesh`).  rotating.adapted_mesh lets an interval at most double, which suits the
#: planar branch; along the helix branch every corrector refines (solve_bvp inserts nodes where
#: its first Newton round is still off, mostly at the free end) and its converged residuals are
#: then ~1e-9 against tol 1e-6 there: with a factor 2 the next mesh kept most of those nodes and
#: the meshes grew step by step, from 1300 nodes at h = 0.3 to 60000 at h = 0.9 at 128 links
#: (a state a fresh uniform mesh resolves with 1216 nodes to the same 7e-9 in Rc_mid).  The H^3
#: law gives the factor (0.4 tol / r)^(1/3) = 7.4 for r = 1e-9 at tol 1e-6; 10 lets the mesh
#: return to the density the state needs in one solve.
HELIX_COARSEN = 10.0


#: Newton-only rounds of a helix corrector before solve_bvp may refine (rotating._bvp's
#: settle_rounds; the planar correctors keep 0)
HELIX_SETTLE = 3


def _mesh(result: RotatingResult, tol: float, L_new: float | None = None, max_nodes: int | None = None,
          safety: float = 0.4) -> np.ndarray:
    """The starting mesh (on x = sigma/L) of a solve from ``result``: rotating.adapted_mesh for a
    planar state (unchanged: the planar callers keep their meshes); for a spatial one the same
    density law, width H (safety tol / r)^(1/3) for the interval with rms residual r, with the
    factor limited to [1/20, HELIX_COARSEN] instead of [1/20, 2] (adapted_mesh's ``coarsen``)."""
    return adapted_mesh(result, tol, L_new=L_new, safety=safety, max_nodes=max_nodes,
                        coarsen=2.0 if result.model != _SPATIAL else HELIX_COARSEN)


@dataclass(frozen=True)
class BranchOptions:
    """Step control of the continuation.

    Attributes
    ----------
    ds : float
        First pseudo-arclength step in the (lambda, weight * Omega) plane.
    ds_min, ds_max : float
        Step limits; a step below ds_min stops the branch (status NOT_CONVERGED).
    weight : float
        Weight of Omega against lambda in the arclength (Omega ~ 0.3, L up to 60: weight 10
        makes both count).
    grow : float
        Factor by which a step grows after an easy solve.
    easy_iterations : int
        A solve that needed at most this many solve_bvp iterations is easy (the step grows).
    max_steps : int
        Limit on the number of continuation steps.
    """

    ds: float = 0.2
    ds_min: float = 1e-5
    ds_max: float = 2.0
    weight: float = 10.0
    grow: float = 1.6
    easy_iterations: int = 4
    max_steps: int = 400

    def __post_init__(self):
        real("BranchOptions.ds_min", self.ds_min, 0.0, lo_open=True)
        real("BranchOptions.ds_max", self.ds_max, self.ds_min)
        real("BranchOptions.ds", self.ds, self.ds_min, self.ds_max)
        real("BranchOptions.weight", self.weight, 0.0, lo_open=True)
        real("BranchOptions.grow", self.grow, 1.0)
        integer("BranchOptions.easy_iterations", self.easy_iterations, 1)
        integer("BranchOptions.max_steps", self.max_steps, 1, 100_000)


def make_budget(max_seconds=None, progress=None, budget: Budget | None = None) -> Budget:
    """The budget of one entry point: at most MAX_SOLVES BVP solves and ``max_seconds`` of
    wall time, progress lines to ``progress`` (a callable, "stderr" or None: silent) every 10 s.
    An enclosing call passes its own ``budget`` on (then the other arguments are ignored)."""
    if budget is not None:
        return budget
    if max_seconds is not None:
        real("max_seconds", max_seconds, 0.0, lo_open=True)
    if progress is not None and progress != "stderr" and not callable(progress):
        from wavefamily._validate import ValidationError

        raise ValidationError("progress", progress, 'None, "stderr" or a callable taking one string')
    return Budget(max_units=MAX_SOLVES, max_seconds=max_seconds, unit="BVP solves", progress=progress).start()


@dataclass(frozen=True)
class FilamentBranch:
    """A continued family of rotating states.

    Attributes
    ----------
    parameter : str
        "L" or "h".
    points : tuple[RotatingResult, ...]
        The converged states in order along the branch.
    status : RotatingStatus
        CONVERGED if the branch reached its end value; otherwise why it stopped.
    lam, omega, period, Rc_mid, alpha_mid : numpy.ndarray, shape (n,)
        The parameter and the observables along the branch.
    folds : tuple[float, ...]
        Parameter values where d lambda / d s changed sign (folds of the branch).
    rejected_steps : int
        Trial steps that failed and were halved.
    max_nodes_used : int
        Largest mesh of any solve (re-meshing keeps it bounded).
    """

    parameter: str
    points: tuple
    status: RotatingStatus
    folds: tuple = ()
    rejected_steps: int = 0
    lam: np.ndarray = field(init=False, repr=False)
    omega: np.ndarray = field(init=False, repr=False)
    period: np.ndarray = field(init=False, repr=False)
    Rc_mid: np.ndarray = field(init=False, repr=False)
    alpha_mid: np.ndarray = field(init=False, repr=False)
    max_nodes_used: int = field(init=False)

    def __post_init__(self):
        pts = self.points
        lam = np.array([getattr(p, self.parameter) for p in pts])
        object.__setattr__(self, "lam", lam)
        object.__setattr__(self, "omega", np.array([p.omega for p in pts]))
        object.__setattr__(self, "period", np.array([p.period for p in pts]))
        object.__setattr__(self, "Rc_mid", np.array([p.Rc_mid for p in pts]))
        object.__setattr__(self, "alpha_mid", np.array([p.alpha_mid for p in pts]))
        object.__setattr__(self, "max_nodes_used", max((p.n_nodes for p in pts), default=0))


# ---------------------------------------------------------------------------------------------
# onset


def _linear_mode(n: int = 40, root: int = 1):
    """psi, psi', psi'', psi''' at the root-th zero of D, as interpolants on [0, L_root]."""
    L_c = onset_root(root)
    sigma, psi, dpsi, phi, dphi = generalised_mode(L_c, n)
    return L_c, [BarycentricInterpolator(sigma, f) for f in (psi, dpsi, phi, dphi)]


def _onset_guess(omega: float, L: float, root: int = 1):
    """Planar state y = Omega psi (linearised co-rotating frame, A y = Omega sigma) on x."""
    L_c, (psi, dpsi, phi, dphi) = _linear_mode(root=root)

    def guess(x):
        s = L_c * x  # the mode lives on [0, L_c]; stretched to [0, L]
        sig = L * x
        return np.vstack([omega * dpsi(s), omega * phi(s), -omega * dphi(s), sig - L, sig, omega * psi(s)])

    return guess


def onset_state(omega: float, options: RotatingOptions | None = None, L_guess: float | None = None,
                root: int = 1, budget: Budget | None = None) -> RotatingResult:
    """The planar rotating state with given small rotation rate Omega (L is the unknown).

    ``root`` = k selects the branch born at the k-th zero of D (k = 1: the primary branch
    from L_c; k >= 2: the branches born where further eigenvalues cross zero)."""
    omega = real("omega", omega, -1.0, 1.0)
    if omega == 0.0:
        from wavefamily._validate import ValidationError

        raise ValidationError("omega", omega, "a nonzero real number in [-1, 1]", "Omega = 0 is the straight state")
    options = options or RotatingOptions()
    L_c = onset_root(root)
    L0 = L_guess if L_guess is not None else L_c
    mode = _Mode(model=PLANAR, L=L0, h=0.0, free="L", extra=lambda p, yb: p[0] - omega)
    sol, status = _bvp(mode, _onset_guess(omega, L0, root), [omega, L0], options, budget=budget)
    return _result_from(sol, status, mode, options)


def onset_coefficient(options: RotatingOptions | None = None, omegas=(0.01, 0.02), budget: Budget | None = None):
    """Fit L - L_c = c2 Omega^2 + c4 Omega^4 from two small-Omega states; returns (c2, c4).

    Near onset P' = 2 pi / |Omega| = 2 pi sqrt(c2 / (L - L_c)) (1 + O(L - L_c)).  Raises
    SolverError if an onset state does not converge.
    """
    from wavefamily.errors import SolverError

    L_c = critical_length()
    w1, w2 = omegas
    r1 = onset_state(w1, options, budget=budget)
    r2 = onset_state(w2, options, budget=budget)
    if not (r1.ok and r2.ok):
        bad = r1 if not r1.ok else r2
        raise SolverError(f"onset state at Omega = {bad.omega} did not converge: {bad.status.message}", bad)
    d1, d2 = r1.L - L_c, r2.L - L_c
    # d = c2 w^2 + c4 w^4, two equations
    M = np.array([[w1**2, w1**4], [w2**2, w2**4]])
    c2, c4 = np.linalg.solve(M, [d1, d2])
    return float(c2), float(c4)


# ---------------------------------------------------------------------------------------------
# generic pseudo-arclength


def _extrap(r0: RotatingResult, r1: RotatingResult, s: float, to_spatial: bool = False):
    """State predictor x -> y1 + s (y1 - y0)."""
    f0, f1 = r0._sol, r1._sol
    if to_spatial:
        return lambda x: planar_to_spatial(f1(x))
    return lambda x: f1(x) + s * (f1(x) - f0(x))


class _RotatingKind:
    """The rotating-state BVP as a problem kind of the continuation core
    (:mod:`wavefamily.continuation.core`).

    A point is a :class:`RotatingResult`; the branch coordinate is X = (lam, weight * Omega) (the
    plane of the free parameter lam = L or h and the rotation rate); the arclength corrector is
    the BVP with lam free and ONE extra boundary condition <X - X(base), tau> = ds (the secant
    tangent tau), its guess the secant extrapolation y1 + s (y1 - y0) of the whole state on the
    mesh adapted to the base state (:func:`_mesh`), capped at max(5000, 4 x its nodes) so
    that a step that is too long fails fast; a point with lam <= 0 (or h outside [0, 1)) is
    rejected.  The fixed-lam solve (the landing on lam_end) interpolates the state linearly.
    """

    lam_scale = 1.0

    def __init__(self, parameter, model, fixed, options, bopts):
        self.parameter, self.model, self.fixed, self.options, self.w = parameter, model, fixed, options, bopts.weight
        self.name = f"rotating states in {parameter}"
        self.budget = None
        self.last_failure = None

    def lam(self, r):
        return float(getattr(r, self.parameter))

    def X(self, r):
        return np.array([getattr(r, self.parameter), self.w * r.omega])

    def distance(self, a, b):
        return float(np.hypot(*(self.X(a) - self.X(b))))

    def distance_to_guess(self, r, guess):
        return 0.0  # the corrector distance is not limited (as before the port)

    def _Lh(self, lam):
        L = self.fixed.get("L", 0.0)
        h = self.fixed.get("h", 0.0)
        if self.parameter == "L":
            L = lam
        else:
            h = lam
        return L, h

    def _mj(self, r):
        return int(np.argmax(np.abs(r.t[-1]))) if self.model == SPATIAL else 2

    def predict(self, base, t0, t1, dt, ds):
        # (r0, r1, s): the state y1 + s (y1 - y0) with s = ds / |X1 - X0|
        return ("extrap", t0, t1, ds / dt)

    def blend(self, a, b, f):
        return ("extrap", a, b, f - 1.0)

    def guess_of(self, r, lam):  # pragma: no cover - the filament branches start from two points
        return ("extrap", r, r, 0.0)

    def correct(self, base, t0, t1, dt, ds, guess):
        _, g0, g1, s = guess
        z1 = self.X(base)
        tau = (self.X(t1) - self.X(t0)) / dt
        w = self.w

        def extra(p, yb, z1=z1, tau=tau, ds=ds):
            return (p[1] - z1[0]) * tau[0] + (w * p[0] - z1[1]) * tau[1] - ds

        zp = z1 + ds * tau
        L, h = self._Lh(zp[0])
        mode = _Mode(model=self.model, L=L, h=h, free=self.parameter, extra=extra, mj=self._mj(base))
        cap = max(5000, 4 * base.n_nodes)
        x = _mesh(base, self.options.tol, L_new=L, max_nodes=cap)
        sol, status = _bvp(mode, _extrap(g0, g1, s), [zp[1] / w, zp[0]], self.options, node_cap=cap, x=x,
                           budget=self.budget, settle_rounds=HELIX_SETTLE if self.model == SPATIAL else 0)
        res = _result_from(sol, status, mode, self.options)
        lam_new = getattr(res, self.parameter) if res.ok else float("nan")
        if res.ok and (self.parameter != "h" or 0.0 <= lam_new < 1.0) and lam_new > 0:
            return res
        self.last_failure = res.status if not res.ok else RotatingStatus.NOT_CONVERGED
        return None

    def solve_at(self, target, guess):
        _, r0, r1, s = guess
        omega0 = r1.omega + s * (r1.omega - r0.omega)
        L, h = self._Lh(target)
        mode = _Mode(model=self.model, L=L, h=h, free=None, mj=self._mj(r1))
        x = _mesh(r1, solve_tol(self.options), L_new=L, max_nodes=self.options.max_nodes)
        sol, status = _bvp(mode, _extrap(r0, r1, s), [omega0], self.options, x=x, budget=self.budget)
        res = _result_from(sol, status, mode, self.options)
        return res if res.ok else None

    def niter(self, r):
        return int(r.niter)

    def record(self, r):
        return {"nodes": r.n_nodes, "rms": 0.0, "bc_res": 0.0, "p": [self.lam(r), r.omega],
                "data": {"omega": r.omega}, "solution": r}


class _ChebyshevKind(_RotatingKind):
    """The planar rotating state (Eq. R2) on Chebyshev points (:mod:`wavefamily.filament.planar_cheb`)
    as a problem kind of the continuation core: the branch coordinate, predictor, step control
    and records of :class:`_RotatingKind`; the corrector is Newton on the Chebyshev collocation
    (dense analytic Jacobian) with the same arclength condition, started at the degree the
    base state's spectrum asks for and raised until the coefficient tail is below
    planar_cheb.tail_target(options.tol).  ``newton_steps`` and ``rounds`` count the Newton
    iterations and the degrees tried (the benchmark's breakdown)."""

    def __init__(self, options, bopts):
        super().__init__("L", PLANAR, {"h": 0.0}, options, bopts)
        self.name = "rotating planar states in L (Chebyshev)"
        self.target = planar_cheb.tail_target(options.tol)
        self.newton_steps = self.rounds = self.factorisations = 0
        self.lu_cache: dict = {}  # the chord iteration's LU factors, kept from step to step
        self._facts: dict = {}

    def niter(self, r):
        # the step control's measure of difficulty: LU factorisations of the solve (the chord
        # iteration keeps one from the previous step while the updates contract; 0 or 1: easy)
        return self._facts.get(id(r), 1)

    def _solve(self, guess_fn, n, omega0, L0, extra):
        info: dict = {}
        st = planar_cheb.solve(guess_fn, n, omega0, L0, extra, self.target, self.budget, lu_cache=self.lu_cache,
                               max_degree=self.options.max_nodes - 1, info=info)
        if st is None:
            # MESH_LIMIT: the state needs more than planar_cheb.MAX_DEGREE (or max_nodes - 1)
            # Chebyshev points (L beyond ~300 at tol 1e-8): method="solve_bvp" or rotating_filament
            self.last_failure = RotatingStatus.MESH_LIMIT if info.get("degree_limit") else RotatingStatus.SINGULAR
            return None
        self.newton_steps += st.niter
        self.rounds += st.rounds
        self.factorisations += st.factorisations
        res = planar_cheb.to_result(st, self.options)
        self._facts[id(res)] = st.factorisations
        if not res.ok or not res.L > 0:
            self.last_failure = res.status if not res.ok else RotatingStatus.NOT_CONVERGED
            return None
        return res

    def correct(self, base, t0, t1, dt, ds, guess):
        _, g0, g1, s = guess
        z1 = self.X(base)
        tau = (self.X(t1) - self.X(t0)) / dt
        w = self.w

        def extra(om, L, z1=z1, tau=tau, ds=ds):
            return (L - z1[0]) * tau[0] + (w * om - z1[1]) * tau[1] - ds, w * tau[1], tau[0]

        zp = z1 + ds * tau
        return self._solve(_extrap(g0, g1, s), _keep_degree(base), zp[1] / w, zp[0], extra)

    def solve_at(self, target, guess):
        _, r0, r1, s = guess
        return _cheb_land(r0, r1, target, self.options, self.budget, kind=self)


def _keep_degree(r) -> int:
    """The degree of the next solve after the Chebyshev state r: r's own degree unless its
    spectrum asks for more (then 10% more than it asks) or for less than 80% of it, so that the
    degree changes in steps of >= 10% and the chord iteration can keep its LU factors from step
    to step (measured to L = 60 at tol 1e-8: 17 degrees instead of ~120)."""
    n, need = r.n_nodes - 1, r.degree_next
    if need > n:
        return min(planar_cheb.MAX_DEGREE, int(math.ceil(1.1 * need)))
    return n if 0.8 * n <= need else need


def _cheb_land(r0, r1, target, options, budget=None, kind=None):
    """The Chebyshev state at exactly L = target from the state extrapolated from r0, r1
    (Chebyshev states); returns a RotatingResult (status SINGULAR if Newton failed)."""
    l0, l1 = r0.L, r1.L
    s = (target - l1) / (l1 - l0) if l1 != l0 else 0.0
    omega0 = r1.omega + s * (r1.omega - r0.omega)

    def extra(om, L):
        return L - target, 0.0, 1.0

    if kind is not None:
        return kind._solve(_extrap(r0, r1, s), _keep_degree(r1), omega0, target, extra)
    st = planar_cheb.solve(_extrap(r0, r1, s), _keep_degree(r1), omega0, target, extra,
                           planar_cheb.tail_target(options.tol), budget)
    if st is None:
        from wavefamily.filament.rotating import _failed

        return _failed(target, 0.0, RotatingStatus.SINGULAR, options)
    return planar_cheb.to_result(st, options)


def _cheb_onset_state(omega, options, root=1, budget=None):
    """The planar state with rotation rate Omega (L free) on Chebyshev points, from the linear
    mode of the onset analysis (as :func:`onset_state`)."""
    L_c = onset_root(root)

    def extra(om, L):
        return om - omega, 1.0, 0.0

    st = planar_cheb.solve(_onset_guess(omega, L_c, root), 24 + 8 * root, omega, L_c, extra,
                           planar_cheb.tail_target(options.tol), budget)
    if st is None:
        from wavefamily.filament.rotating import _failed

        return _failed(L_c, 0.0, RotatingStatus.SINGULAR, options)
    return planar_cheb.to_result(st, options)


def _arc(parameter, points, lam_end, model, fixed, options, bopts, budget: Budget | None = None, kind=None):
    """Pseudo-arclength (the continuation core with :class:`_RotatingKind`) from the last two of
    `points` until lam reaches lam_end (landing exactly on it).

    Step control as before the port: the step grows by ``bopts.grow`` after a solve of at most
    ``bopts.easy_iterations`` iterations and is halved on failure down to ``bopts.ds_min``; folds
    (sign changes of d lam / d s) are recorded at the middle point of the turn, not located (the
    onset fold is where the branch meets the straight state, a singular point of the BVP).
    Returns (points, status, folds, rejected); status BUDGET if the budget ran out (the points so
    far are kept)."""
    from wavefamily.continuation import ContinuationOptions, ContinuationStatus
    from wavefamily.continuation import core

    points = list(points)
    kind = kind or _RotatingKind(parameter, model, fixed, options, bopts)
    direction = np.sign(lam_end - getattr(points[-1], parameter)) or 1.0
    lam_end = float(lam_end)
    lo, hi = (-1.0, lam_end) if direction > 0 else (lam_end, 1e12)
    if not lo < hi:
        return points, RotatingStatus.CONVERGED, [], 0
    copts = ContinuationOptions(ds=bopts.ds, ds_min=bopts.ds_min, ds_max=bopts.ds_max, grow=bopts.grow,
                                easy_iterations=bopts.easy_iterations, hard_iterations=10 ** 9,
                                max_steps=bopts.max_steps + 2, bvp_tol=options.tol, max_corrector_distance=1.0,
                                detect_folds=True, locate_folds=False, max_seconds=None, raise_on_failure=False)
    br = core.run(kind, lo, hi, copts, start_points=tuple(points[-2:]), budget=budget)
    new = list(br.solutions[2:])
    head = points[:-2] + list(br.solutions[:2])
    pts = head + [replace(r, steps=len(head) + i + (1 if i == len(new) - 1 and br.status.ok else 0))
                  for i, r in enumerate(new)]
    folds = [float(f.lam) for f in br.folds]
    status = {ContinuationStatus.COMPLETED: RotatingStatus.CONVERGED,
              ContinuationStatus.BUDGET_EXCEEDED: RotatingStatus.BUDGET,
              ContinuationStatus.STEP_TOO_SMALL: kind.last_failure or RotatingStatus.NOT_CONVERGED,
              }.get(br.status, RotatingStatus.NOT_CONVERGED)
    return pts, status, folds, br.rejected_steps


def _land(parameter, r0, r1, target, model, fixed, options, budget: Budget | None = None):
    """Solve at exactly lam = target (fixed), from the state interpolated between r0 and r1,
    on the mesh adapted to r1 (Chebyshev states: by the Chebyshev corrector, :func:`_cheb_land`)."""
    if r1.discretisation == "chebyshev":
        return _cheb_land(r0, r1, target, options, budget)
    l0, l1 = getattr(r0, parameter), getattr(r1, parameter)
    s = (target - l1) / (l1 - l0) if l1 != l0 else 0.0
    omega0 = r1.omega + s * (r1.omega - r0.omega)
    L = target if parameter == "L" else fixed["L"]
    h = target if parameter == "h" else fixed.get("h", 0.0)
    mj = int(np.argmax(np.abs(r1.t[-1]))) if model == SPATIAL else 2
    mode = _Mode(model=model, L=L, h=h, free=None, mj=mj)
    x = _mesh(r1, solve_tol(options), L_new=L, max_nodes=options.max_nodes)
    sol, status = _bvp(mode, _extrap(r0, r1, s), [omega0], options, x=x, budget=budget)
    return _result_from(sol, status, mode, options)


# ---------------------------------------------------------------------------------------------
# branches


def planar_branch(L_end: float, options: RotatingOptions | None = None, bopts: BranchOptions | None = None,
                  omegas=(0.02, 0.04), root: int = 1, *, method: str = "chebyshev", max_seconds: float | None = None,
                  progress=None, budget: Budget | None = None) -> FilamentBranch:
    """The planar rotating branch from onset (Omega ~ 0.02) up to L = L_end (h = 0).

    ``root`` = k: the branch born at the k-th zero of D (onset.onset_root); k = 1 is the
    primary branch (R_inf = 2.7233), k = 2, 3, ... rotate more slowly with larger radii.
    ``max_seconds`` (wall time), ``progress`` (callable, "stderr" or None) and the cap of
    MAX_SOLVES BVP solves make its budget; when it runs out the branch so far is returned with
    status BUDGET.  Budget: about 300 solves to L = 60 at ds_max = 0.2.

    ``method``: "chebyshev" (default; the corrector is Newton on the Chebyshev collocation of
    :mod:`wavefamily.filament.planar_cheb`, dense analytic Jacobian, degree from the coefficient
    decay, accuracy at least that of solve_bvp at ``options.tol``; the points are RotatingResults
    with ``discretisation == "chebyshev"``, ``n_nodes`` Chebyshev points) or "solve_bvp"
    (scipy's 4th-order collocation on meshes adapted from the neighbouring state).  Both run on
    the one continuation core with the same step control.  Cost to L = 60 at tol 1e-8
    (ds_max 0.2, 301 states): docs/filament.md, scripts/bench_rvsl.py."""
    L_end = _check_L(L_end, "L_end")
    root = integer("root", root, 1, 40)
    method = choice("method", method, ("chebyshev", "solve_bvp"))
    options = options or RotatingOptions()
    bopts = bopts or BranchOptions()
    budget = make_budget(max_seconds, progress, budget)
    cheb = method == "chebyshev"
    try:
        if cheb:
            pts = [_cheb_onset_state(w, options, root=root, budget=budget) for w in omegas]
        else:
            pts = [onset_state(w, options, root=root, budget=budget) for w in omegas]
    except BudgetExceeded:
        return FilamentBranch("L", (), RotatingStatus.BUDGET)
    if not all(p.ok for p in pts):
        bad = next(p for p in pts if not p.ok)
        return FilamentBranch("L", tuple(p for p in pts if p.ok), bad.status)
    kind = _ChebyshevKind(options, bopts) if cheb else None
    pts, status, folds, rej = _arc("L", pts, L_end, PLANAR, {"h": 0.0}, options, bopts, budget, kind=kind)
    pts = _end_exactly("L", pts, L_end, PLANAR, {"h": 0.0}, options, status, budget)
    return FilamentBranch("L", tuple(pts), status, tuple(folds), rej)


def _end_exactly(parameter, pts, lam_end, model, fixed, options, status, budget=None):
    """Replace the point that overshot lam_end by the state at exactly lam_end."""
    if status is not RotatingStatus.CONVERGED or len(pts) < 3:
        return pts
    last = getattr(pts[-1], parameter)
    prev = getattr(pts[-2], parameter)
    if (last - lam_end) * (prev - lam_end) < 0:
        try:
            res = _land(parameter, pts[-2], pts[-1], lam_end, model, fixed, options, budget)
        except BudgetExceeded:
            return pts
        if res.ok:
            return pts[:-1] + [replace(res, steps=len(pts))]
    return pts


#: Above this length rotating_filament starts from the state at L_FAR (continued from onset at
#: a loose tolerance, cached per process) and inserts turns of the far-field circle
#: (rotating.stretched_guess), in jumps of at most a factor JUMP in L.  At L = 20 the middle of
#: the filament is on the circle to 0.5% in curvature and Omega is 1/R_inf to 3e-4.
L_FAR = 20.0
JUMP = 5.0
#: Tolerance of the intermediate states that only serve as guesses.
GUESS_TOL = 1e-5


_FAR_BASES: dict = {}


def _far_base(options: RotatingOptions, budget: Budget) -> RotatingResult:
    """The planar state at L_FAR at the guess tolerance: a pure function of ``options``, kept
    per process once converged (failures and budget stops are not kept).  It runs on the
    caller's budget."""
    res = _FAR_BASES.get(options)
    if res is None:
        res = _planar_near(L_FAR, options, BranchOptions(ds_max=2.0), budget)
        if res.ok:
            if len(_FAR_BASES) >= 8:
                _FAR_BASES.pop(next(iter(_FAR_BASES)))
            _FAR_BASES[options] = res
    return res


def _planar_near(L, options, bopts, budget):
    """Continuation from onset to L and a landing at L (no final tightening)."""
    br = planar_branch(L, options, bopts, budget=budget, method="solve_bvp")  # its states seed solve_bvp meshes
    if br.status is not RotatingStatus.CONVERGED:
        if not br.points:
            from wavefamily.filament.rotating import _failed

            return _failed(L, 0.0, br.status, options)
        return _result_with_status(br.points[-1], br.status)
    lams = br.lam
    i = int(np.argmin(np.abs(lams - L)))
    j = max(i - 1, 0) if i > 0 else 1
    res = _land("L", br.points[j], br.points[i], L, PLANAR, {"h": 0.0}, options, budget)
    return _with_steps(res, len(br.points))


def _tighten(res: RotatingResult, options: RotatingOptions, budget) -> RotatingResult:
    """The same state re-solved at options.tol on the mesh adapted from res (a guess)."""
    if not res.ok or res.options.tol <= options.tol:
        return res
    mode = _Mode(model=PLANAR, L=res.L, h=0.0)
    x = adapted_mesh(res, solve_tol(options), max_nodes=options.max_nodes)
    sol, status = _bvp(mode, res._sol, [res.omega], options, x=x, budget=budget)
    return _with_steps(_result_from(sol, status, mode, options), res.steps)


def planar_at(L: float, options: RotatingOptions | None = None, bopts: BranchOptions | None = None,
              *, max_seconds: float | None = None, progress=None, budget: Budget | None = None) -> RotatingResult:
    """The planar rotating state at exactly L (> L_c).

    * L - L_c < 0.05: onset expansion (two small-Omega states give c2, c4; one solve at the
      predicted Omega with L free, one at fixed L).
    * L <= L_FAR: continuation from onset at the guess tolerance GUESS_TOL, a landing at L,
      then one solve at options.tol on the adapted mesh.
    * L > L_FAR: from the (cached) state at L_FAR, jumps in L by factors <= JUMP, each from the
      previous state with turns of the far-field circle inserted (rotating.stretched_guess),
      at GUESS_TOL; then one solve at options.tol on the adapted mesh.  Cost: linear in L
      (mesh sized to the number of turns).

    Budget as :func:`planar_branch`; on BUDGET the result has that status."""
    options = options or RotatingOptions()
    budget = make_budget(max_seconds, progress, budget)
    L_c = critical_length()
    d = L - L_c
    loose = replace(options, tol=max(options.tol, GUESS_TOL))
    try:
        if d < 0.05:
            return _planar_onset(L, d, options, budget)
        if L <= L_FAR or bopts is not None:
            res = _planar_near(L, loose, bopts or BranchOptions(ds_max=2.0), budget)
            return _tighten(res, options, budget)
        base = _far_base(loose, budget)
        budget.tick(0, note=f"state at L = {L_FAR} ready, jumping to L = {L}")
        if not base.ok:
            return base
        cur = base
        while cur.L < L:
            L_next = min(L, JUMP * cur.L)
            # The last jump: from the state at L_FAR (a continuation point) it is made at the
            # guess tolerance and then tightened on the adapted mesh (measured at L = 100:
            # 0.35 s + 3.0 s, 9217 nodes, against 10.3 s and 15468 nodes directly at tol); from a
            # state that is itself a jump (L >= 100, whose middle is a clean circle) it is made
            # directly at tol on the repeated middle density (measured at L = 1000: 31 s and
            # 80761 nodes, against 53 s and 99999 nodes by the tightening).
            direct = L_next == L and cur.L >= JUMP * L_FAR
            o = options if direct else loose
            g, x = stretched_guess(cur, L_next, solve_tol(o))
            mode = _Mode(model=PLANAR, L=L_next, h=0.0)
            sol, status = _bvp(mode, g, [cur.omega], o, x=x, budget=budget)
            nxt = _result_from(sol, status, mode, o, steps=cur.steps + 1)
            if not nxt.ok:
                return _with_steps(nxt, cur.steps + 1)
            cur = nxt
        return _tighten(cur, options, budget)
    except BudgetExceeded:
        from wavefamily.filament.rotating import _failed

        return _failed(L, 0.0, RotatingStatus.BUDGET, options)


def _planar_onset(L, d, options, budget):
    # Near onset Omega ~ sqrt((L - L_c)/c2): an error eps in the force balance moves the
    # effective L - L_c by ~eps and Omega by ~eps / (2 (L - L_c)), and the residual
    # control of solve_bvp (relative to 1 + |f|, with f ~ 1) does not see that.  Measured
    # at L - L_c = 1e-4: tol 1e-8 gave 1.6e-6 relative error in Omega.  So the tolerance is
    # tightened by (L - L_c)/0.05 (floor 1e-11); the result records the tol used.
    options = replace(options, tol=max(options.tol * min(1.0, d / 0.05), 1e-11))
    # L - L_c = c2 Omega^2 + ...: start at the predicted Omega with L free, then fix L
    # (c2, c4 only seed the guess: the default tolerance is plenty)
    from wavefamily.errors import SolverError

    try:
        c2, c4 = onset_coefficient(budget=budget)
    except SolverError:
        from wavefamily.filament.rotating import _failed

        return _failed(L, 0.0, RotatingStatus.SINGULAR, options)
    w = math.sqrt(d / c2)
    w = math.sqrt(max((-c2 + math.sqrt(c2 * c2 + 4 * c4 * d)) / (2 * c4), 0.0)) if c4 > 0 else w
    r0 = onset_state(w, options, L_guess=L, budget=budget)
    if not r0.ok:
        return r0
    mode = _Mode(model=PLANAR, L=L, h=0.0)
    sol, status = _bvp(mode, r0._sol, [r0.omega], options, budget=budget)
    return _result_from(sol, status, mode, options)


def helix_branch(base: RotatingResult, h_end: float, options: RotatingOptions | None = None,
                 bopts: BranchOptions | None = None, h_first: float = 0.02, *, max_seconds: float | None = None,
                 progress=None, budget: Budget | None = None) -> FilamentBranch:
    """Continue a planar state (h = 0) in h at fixed L as a spatial state (Eq. R3).

    Budget as :func:`planar_branch` (status BUDGET with the states so far)."""
    if not isinstance(base, RotatingResult) or not base.ok:
        from wavefamily._validate import ValidationError

        raise ValidationError("base", getattr(base, "status", base), "a converged RotatingResult")
    h_end = _check_h(h_end, "h_end")
    h_first = real("h_first", h_first, 0.0, 0.5, lo_open=True)
    options = options or RotatingOptions()
    bopts = bopts or BranchOptions(ds=0.03, ds_max=0.05, ds_min=1e-5, weight=1.0)
    budget = make_budget(max_seconds, progress, budget)
    L = base.L
    try:
        m0 = _Mode(model=SPATIAL, L=L, h=0.0, mj=2 if base.model == SPATIAL else int(np.argmax(np.abs(base.t[-1]))))
        g0 = (lambda x: planar_to_spatial(base._sol(x))) if base.model == PLANAR else base._sol
        x0 = _mesh(base, solve_tol(options), max_nodes=options.max_nodes) if base._rms is not None else None
        sol, st = _bvp(m0, g0, [base.omega], options, x=x0, budget=budget)
        r0 = _result_from(sol, st, m0, options)
        if not r0.ok:
            return FilamentBranch("h", (), r0.status)
        m1 = _Mode(model=SPATIAL, L=L, h=h_first, mj=int(np.argmax(np.abs(r0.t[-1]))))
        sol, st = _bvp(m1, r0._sol, [r0.omega], options, x=_mesh(r0, solve_tol(options), max_nodes=options.max_nodes),
                       budget=budget)
        r1 = _result_from(sol, st, m1, options)
        if not r1.ok:
            return FilamentBranch("h", (r0,), r1.status)
    except BudgetExceeded:
        return FilamentBranch("h", (), RotatingStatus.BUDGET)
    pts, status, folds, rej = _arc("h", [r0, r1], h_end, SPATIAL, {"L": L}, options, bopts, budget)
    pts = _end_exactly("h", pts, h_end, SPATIAL, {"L": L}, options, status, budget)
    return FilamentBranch("h", tuple(pts), status, tuple(folds), rej)


def helix_at(base: RotatingResult, h: float, options: RotatingOptions | None = None, *,
             max_seconds: float | None = None, progress=None, budget: Budget | None = None) -> RotatingResult:
    """The helix at flow h and the length of the planar state ``base``."""
    options = options or RotatingOptions()
    budget = make_budget(max_seconds, progress, budget)
    br = helix_branch(base, h, options, budget=budget)
    if br.status is not RotatingStatus.CONVERGED or len(br.points) < 2:
        last = br.points[-1] if br.points else base
        return _result_with_status(last, br.status if br.status is not RotatingStatus.CONVERGED
                                   else RotatingStatus.NOT_CONVERGED)
    i = int(np.argmin(np.abs(br.lam - h)))
    j = i - 1 if i > 0 else 1
    try:
        res = _land("h", br.points[j], br.points[i], h, SPATIAL, {"L": base.L}, options, budget)
    except BudgetExceeded:
        return _result_with_status(br.points[i], RotatingStatus.BUDGET)
    return _with_steps(res, len(br.points))


def _with_steps(res: RotatingResult, steps: int) -> RotatingResult:
    return replace(res, steps=steps)


def _result_with_status(res: RotatingResult, status: RotatingStatus) -> RotatingResult:
    return replace(res, status=status, omega=float("nan"), period=float("nan"), Rc_mid=float("nan"))
