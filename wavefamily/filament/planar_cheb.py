"""Chebyshev collocation of the planar rotating state (Eq. R2), a second discretisation of the
co-rotating BVP next to solve_bvp's 4th-order collocation (:mod:`wavefamily.filament.rotating`).

The state y = (theta, kappa, N, Lambda, Ux, Uy) of Eq. (R2) on x = sigma / L in [0, 1] is
represented by its values on the n + 1 Chebyshev-Gauss-Lobatto points x_j = (1 - cos(pi j/n))/2
(the points of :func:`wavefamily.filament.onset.cheb`, mapped so that x_0 = 0 is the tether).
The unknowns are z = (y (6, n+1) row by row, Omega, L); the equations are

* the collocation D y_i - (L f(y, Omega))_i = 0 at every point (D = d/dx, dense), except that
  six rows are replaced by the boundary conditions of their component (row replacement,
  Trefethen ch. 7): theta(0) = kappa(0) = Ux(0) = Uy(0) = 0 at x = 0, N(1) = Lambda(1) = 0 at
  x = 1;
* the seventh boundary condition kappa(1) = 0 (its row determines Omega);
* one extra scalar condition on (Omega, L): Omega fixed (the start at onset), L fixed (a state
  at given length) or the pseudo-arclength condition of the continuation.

Newton's method solves it with the dense analytic Jacobian (:func:`jacobian`, built from
:func:`wavefamily.filament.rotating.planar_jac`; checked against central differences in
tests/test_planar_cheb.py).  Accuracy control: the solution converges spectrally in n, and a
state is accepted when the Chebyshev coefficients of every component (relative to
max(1, max |y_i|)) are below ``target`` over the top eighth of the band
(:func:`tail`); otherwise n is raised to the degree the spectrum asks for
(:func:`degree_needed`, at least 1.5 n) and Newton resumes from the resampled state.  The
continuation passes each accepted state's own degree estimate on to the next step, so n
follows the branch (about 30 at onset, 150 at L = 60 for target 1e-11).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
from numpy.polynomial import chebyshev as C
from scipy.fft import dct
from scipy.linalg.lapack import dgetrs as _getrs

from wavefamily.filament.onset import _cheb_on
from wavefamily.filament.rotating import (PLANAR, RotatingOptions, RotatingResult, RotatingStatus, planar_jac,
                                          planar_rhs)

__all__ = ["MIN_DEGREE", "MAX_DEGREE", "ChebPlanar", "cheb_points", "coefficients", "tail", "degree_needed",
           "residual", "jacobian", "newton", "solve", "to_result", "tail_target"]

#: Smallest and largest polynomial degree n (n + 1 points; the dense system has 6 n + 8
#: unknowns: at n = 600, 3608, a 100 MB matrix and ~1 s per LU on one core).
MIN_DEGREE = 16
MAX_DEGREE = 600
#: Iterations (linear solves, chord or Newton) per degree before the solve is declared failed.
NEWTON_MAX = 30
#: Components whose boundary condition replaces their collocation row: (component, point).
#: theta, kappa, Ux, Uy at x = 0 (j = 0); N, Lambda at x = 1 (j = n).
_REPLACED_AT_0 = (0, 1, 4, 5)
_REPLACED_AT_1 = (2, 3)


def tail_target(tol: float) -> float:
    """The coefficient tail a state must reach for a requested ``RotatingOptions.tol``:
    1e-3 tol (floor 1e-13).  solve_bvp at tol gives Omega and Rc_mid to ~tol/100 .. tol/1000
    away from onset (docs/filament.md, work-precision table); 1e-3 tol on the coefficients
    gives the Chebyshev states at least that accuracy (measured in tests/test_planar_cheb.py
    against solve_bvp at tol 1e-10)."""
    return max(1e-3 * float(tol), 1e-13)


_OPS: dict = {}


def _ops(n: int):
    """(D, x) for degree n: D = d/dx on the points x (ascending, x[0] = 0, x[n] = 1); cached."""
    op = _OPS.get(n)
    if op is None:
        D, x = _cheb_on(1.0, n)  # sigma = (1 - t)/2 in [0, 1], sigma[0] = 0
        op = (D, x)
        if len(_OPS) > 64:
            _OPS.pop(next(iter(_OPS)))
        _OPS[n] = op
    return op


def cheb_points(n: int) -> np.ndarray:
    """The n + 1 points x_j = (1 - cos(pi j / n)) / 2 on [0, 1], shape (n+1,)."""
    return _ops(n)[1]


def coefficients(v: np.ndarray) -> np.ndarray:
    """Chebyshev coefficients (in t = 1 - 2x) of values on the points, shape (..., n+1) ->
    (..., n+1): the type-I DCT of the values at t_j = cos(pi j / n)."""
    v = np.asarray(v, dtype=float)
    n = v.shape[-1] - 1
    c = dct(v, type=1, axis=-1) / n
    c[..., 0] *= 0.5
    c[..., -1] *= 0.5
    return c


def evaluate(c: np.ndarray, x, nu: int = 0) -> np.ndarray:
    """The interpolant with coefficients c (k, n+1) and its nu-th x-derivative at x -> (k, m)."""
    t = 1.0 - 2.0 * np.asarray(x, dtype=float)
    cc = c.T
    if nu:
        cc = C.chebder(cc, nu, axis=0) * (-2.0) ** nu
    return np.atleast_2d(C.chebval(t, cc, tensor=True))


def _scales(y: np.ndarray) -> np.ndarray:
    return np.maximum(1.0, np.max(np.abs(y), axis=1))


def tail(y: np.ndarray) -> float:
    """Largest Chebyshev coefficient over the top eighth of the band (at least 4 coefficients),
    relative to max(1, max |y_i|), over the six components; y of shape (6, n+1)."""
    c = np.abs(coefficients(y)) / _scales(y)[:, None]
    n = y.shape[1] - 1
    k = max(4, (n + 1) // 8)
    return float(np.max(c[:, -k:]))


def degree_needed(y: np.ndarray, target: float) -> int:
    """The degree at which every component's (relative) coefficients have fallen below
    target / 10, plus a margin of 1/8 + 6 (at least MIN_DEGREE, at most MAX_DEGREE)."""
    c = np.abs(coefficients(y)) / _scales(y)[:, None]
    above = np.nonzero(np.max(c, axis=0) > 0.1 * target)[0]
    last = int(above[-1]) if above.size else 0
    return int(min(MAX_DEGREE, max(MIN_DEGREE, math.ceil(1.125 * last) + 6)))


def values_from(c: np.ndarray, n_new: int) -> np.ndarray:
    """The values on the n_new + 1 points of the polynomial with coefficients c (k, n+1)
    (truncated or zero-padded to degree n_new), by the type-I DCT: shape (k, n_new+1)."""
    k, m = c.shape
    a = np.zeros((k, n_new + 1))
    q = min(m, n_new + 1)
    a[:, :q] = c[:, :q]
    a[:, 1:-1] *= 0.5
    return dct(a, type=1, axis=-1)


def resample(y: np.ndarray, n_new: int) -> np.ndarray:
    """The interpolant of y (k, n+1) on the n_new + 1 points, shape (k, n_new+1)."""
    if y.shape[1] - 1 == n_new:
        return y.copy()
    return values_from(coefficients(y), n_new)


# ---------------------------------------------------------------------------------------------
# the discrete system


def _split(z: np.ndarray, n: int):
    return z[: 6 * (n + 1)].reshape(6, n + 1), float(z[-2]), float(z[-1])


def residual(z: np.ndarray, n: int, extra) -> np.ndarray:
    """The collocation residual of z = (y (6, n+1) flattened, Omega, L), shape (6 n + 8,).

    ``extra(omega, L) -> (value, d/d omega, d/d L)`` is the last equation."""
    D, x = _ops(n)
    y, omega, L = _split(z, n)
    R = y @ D.T - planar_rhs(x, y, omega, L)
    for i in _REPLACED_AT_0:
        R[i, 0] = y[i, 0]
    for i in _REPLACED_AT_1:
        R[i, n] = y[i, n]
    return np.concatenate([R.ravel(), [y[1, n], extra(omega, L)[0]]])


def jacobian(z: np.ndarray, n: int, extra) -> np.ndarray:
    """The analytic Jacobian d residual / d z, shape (6 n + 8, 6 n + 8) (dense)."""
    D, x = _ops(n)
    y, omega, L = _split(z, n)
    J, dw, dL = planar_jac(x, y, omega, L)
    m = n + 1
    M = 6 * m
    A = np.zeros((M + 2, M + 2))
    idx = np.arange(m)
    for i in range(6):
        rows = slice(i * m, (i + 1) * m)
        A[rows, i * m:(i + 1) * m] = D
        for k in range(6):
            Jik = J[i, k]
            if np.any(Jik):
                A[i * m + idx, k * m + idx] -= Jik
        A[rows, M] = -dw[i]
        A[rows, M + 1] = -dL[i]
    for i in _REPLACED_AT_0:
        r = i * m
        A[r] = 0.0
        A[r, r] = 1.0
    for i in _REPLACED_AT_1:
        r = i * m + n
        A[r] = 0.0
        A[r, r] = 1.0
    A[M, 1 * m + n] = 1.0
    _, gw, gL = extra(omega, L)
    A[M + 1, M], A[M + 1, M + 1] = gw, gL
    return A


@dataclass
class ChebPlanar:
    """A converged planar state on Chebyshev points.

    y : numpy.ndarray, shape (6, n+1) -- (theta, kappa, N, Lambda, Ux, Uy) at cheb_points(n)
    omega, L : float
    niter : int -- Newton iterations (all degrees)
    tail : float -- the coefficient tail (:func:`tail`)
    degree_next : int -- the degree its spectrum asks for at the target (:func:`degree_needed`)
    """

    y: np.ndarray
    omega: float
    L: float
    niter: int
    tail: float
    degree_next: int
    rounds: int = 1  # degrees tried (1: the predictor's degree sufficed)
    factorisations: int = 1  # LU factorisations of the Jacobian (the chord iteration keeps them)

    @property
    def n(self) -> int:
        return self.y.shape[1] - 1


def newton(y0: np.ndarray, omega0: float, L0: float, extra, newton_tol: float, budget=None,
           max_iter: int = NEWTON_MAX, lu=None, note: str = ""):
    """Newton's method on the collocation from y0 (6, n+1), as a chord iteration: the LU
    factors of a Jacobian are kept while the updates contract by at least CHORD_RATE per
    iteration and refactorised at the current iterate when they do not.  ``lu``: factors of
    an earlier Jacobian at this degree to start with (a neighbouring state's; None: factorise at
    y0).  Returns (y, omega, L, niter, ok, lu, factorisations): ok when the scaled update
    max |dz_i| / max(1, max |z_i|) fell below newton_tol; niter counts the linear solves."""
    n = y0.shape[1] - 1
    z = np.concatenate([np.asarray(y0, dtype=float).ravel(), [omega0, L0]])
    scale = np.concatenate([np.repeat(_scales(y0), n + 1), [1.0, max(1.0, abs(L0))]])
    if lu is not None and lu[0].shape[0] != z.size:
        lu = None
    fact = 0
    prev = math.inf
    fresh = False
    fail = (None, math.nan, math.nan, 0, False, None, 0)
    for it in range(1, max_iter + 1):
        if budget is not None:
            budget.tick(0, note=note)  # the wall-time limit, checked at every iteration
        with np.errstate(over="ignore", invalid="ignore"):
            F = residual(z, n, extra)
            if not np.all(np.isfinite(F)):
                return fail
            if lu is None:
                A = jacobian(z, n, extra)
                if not np.all(np.isfinite(A)):
                    return fail
                lu = sla.lu_factor(A, overwrite_a=True, check_finite=False)
                fact += 1
                fresh = True
            dz, info = _getrs(lu[0], lu[1], -F)
        step = float(np.max(np.abs(dz) / scale))
        if not np.isfinite(step):
            return fail
        if not fresh and prev < math.inf and step > CHORD_RATE * prev:
            lu = None  # the kept factors no longer contract fast enough: refactorise here
            continue
        if step > 1e3:
            return fail
        z += dz
        prev, fresh = step, False
        if step < newton_tol:
            y, omega, L = _split(z, n)
            return y.copy(), omega, L, it, True, lu, fact
    return fail


#: A kept LU (chord iteration) is refactorised when an update is not at least this factor
#: smaller than the one before.
CHORD_RATE = 0.25


def solve(guess_fn, n: int, omega0: float, L0: float, extra, target: float, budget=None, lu_cache=None,
          max_degree: int = MAX_DEGREE, info: dict | None = None):
    """Solve at degree n from guess_fn(x) -> (6, m); raise the degree until the tail is below
    ``target``.  Returns a :class:`ChebPlanar` or None (Newton failed, or MAX_DEGREE reached).
    ``lu_cache``: a dict {degree: LU factors} kept by the caller between neighbouring solves
    (the chord iteration starts from them).  ``max_degree``: the largest degree tried (at most
    MAX_DEGREE); when the target needs more, ``info["degree_limit"]`` is set (if ``info`` is given).
    Budget: one unit (a "BVP solve") per call."""
    max_degree = int(min(MAX_DEGREE, max(MIN_DEGREE, max_degree)))
    n = int(min(max_degree, max(MIN_DEGREE, n)))
    note = f"Chebyshev planar solve at L = {L0:.6g}, degree {n}"
    if budget is not None:
        budget.tick(1, note=note)
    y = np.asarray(guess_fn(cheb_points(n)), dtype=float)
    omega, L = float(omega0), float(L0)
    newton_tol = max(0.1 * target, 1e-13)
    total = rounds = facts = 0
    while True:
        rounds += 1
        lu0 = lu_cache.get(n) if lu_cache is not None else None
        y1, w1, L1, it, ok, lu, fact = newton(y, omega, L, extra, newton_tol, budget, lu=lu0, note=note)
        total += it
        facts += fact
        if not ok:
            if lu_cache is not None:
                lu_cache.pop(n, None)
            return None
        if lu_cache is not None:
            lu_cache.clear()
            lu_cache[n] = lu
        t = tail(y1)
        need = degree_needed(y1, target)
        if t <= target:
            return ChebPlanar(y1, w1, L1, total, t, need, rounds, facts)
        if n >= max_degree:
            if info is not None:
                info["degree_limit"] = True
            return None
        n_new = int(min(max_degree, max(need, math.ceil(1.5 * n))))
        y, omega, L, n = resample(y1, n_new), w1, L1, n_new


class ChebInterpolant:
    """x -> the state (6, m) (and its nu-th x-derivative) of a :class:`ChebPlanar`: the callable
    ``RotatingResult._sol`` of a Chebyshev state."""

    def __init__(self, y: np.ndarray):
        self.y = y
        self.c = coefficients(y)

    def __call__(self, x, nu: int = 0):
        m = np.size(x) - 1
        if nu == 0 and m >= 1 and x is _OPS.get(m, (None, None))[1]:
            # on the points of some degree m (the cached array): the values by the DCT
            return self.y.copy() if m == self.y.shape[1] - 1 else values_from(self.c, m)
        return evaluate(self.c, x, nu)


def midpoint_defect(st: ChebPlanar) -> float:
    """max over the points between the collocation points (the odd points of degree 2n) of
    |y' - L f(y)| / (1 + |L f(y)|): the collocation residual where it is not imposed, in
    solve_bvp's relative measure."""
    n2 = 2 * st.n  # the odd points of degree 2n lie between the points of degree n
    D2, x2 = _ops(n2)
    y2 = resample(st.y, n2)
    dy = y2 @ D2[1::2].T
    f = planar_rhs(x2[1::2], y2[:, 1::2], st.omega, st.L)
    return float(np.max(np.abs(dy - f) / (1.0 + np.abs(f))))


def to_result(st: ChebPlanar, options: RotatingOptions, steps: int = 0) -> RotatingResult:
    """The :class:`RotatingResult` of a Chebyshev state (sigma on the n + 1 points; ``_sol`` the
    Chebyshev interpolant; ``_rms`` None; ``discretisation`` "chebyshev"; ``max_residual`` the
    midpoint defect; ``niter`` the degrees tried, the analogue of solve_bvp's mesh rounds)."""
    y, omega, L = st.y, st.omega, st.L
    x = cheb_points(st.n)
    th, k, N, Lam, ux, uy = y
    sol = ChebInterpolant(y)
    k_mid = float(sol(np.array([0.5]))[1, 0])
    amp = float(np.max(np.abs(k)))
    status = RotatingStatus.CONVERGED if amp >= options.amplitude_floor else RotatingStatus.STRAIGHT
    good = status is RotatingStatus.CONVERGED
    F0 = np.array([Lam[0] * math.cos(th[0]) - N[0] * math.sin(th[0]),
                   Lam[0] * math.sin(th[0]) + N[0] * math.cos(th[0]), 0.0])
    return RotatingResult(
        L=L, h=0.0, omega=omega if good else math.nan,
        period=2 * math.pi / abs(omega) if good and omega != 0 else math.nan,
        Rc_mid=1.0 / abs(k_mid) if good and k_mid != 0 else math.nan, alpha_mid=0.0 if good else math.nan,
        sigma=L * x, r=np.column_stack([ux, uy, np.zeros_like(ux)]),
        t=np.column_stack([np.cos(th), np.sin(th), np.zeros_like(th)]), kappa=k.copy(), T=Lam - k**2,
        tether_force=F0, status=status, model=PLANAR, niter=st.rounds, n_nodes=st.n + 1,
        max_residual=midpoint_defect(st), options=options, steps=steps, _sol=sol if good else None, _rms=None,
        discretisation="chebyshev", degree_next=st.degree_next)
