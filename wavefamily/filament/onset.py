"""Linear stability of the straight tethered filament and its critical length L_c.

Linearising Eq. dimensionless (h = 0) about the straight state u = sigma e, whose tension is
T'(sigma) = sigma - L (compressive, from (T' e)' = e with T'(L) = 0), a transverse
displacement y(sigma, tau) n obeys

    y_tau = A y,   A y = -y'''' - (L - sigma) y''                                   (1)

(the follower force -y' cancels the T'' y' = y' part of (T' y')'), with the hinge
y(0) = y''(0) = 0 and the free end y''(L) = y'''(L) = 0 (zero moment and zero force, T'(L) = 0).
Rigid rotation about the hinge, y = sigma, is a zero mode of (1) for every L.

The curvature phi = y'' removes that mode.  Applying d^2/dsigma^2 to (1) gives

    lambda phi = -phi'''' - ((L - sigma) phi)''                                     (2)

with phi(0) = phi''(0) = 0 (the second from (1) at sigma = 0) and phi(L) = phi'(L) = 0.  The
spectrum of (1) is {0} united with the spectrum of (2).  The straight state loses stability
where an eigenvalue of (2) crosses zero; there the zero of (1) becomes algebraically double
(a generalised eigenvector psi with A psi = sigma exists, psi'' = phi), which is the
drift (parity-breaking) bifurcation of an SO(2)-symmetric system: the rotating states that
bifurcate there turn at a rate Omega -> 0, so the period diverges at onset.

At lambda = 0, (2) integrates to phi'' + (L - sigma) phi = -sigma (normalising the constant),
phi(L) = phi'(L) = 0; L_c is the smallest root of D(L) = phi(0; L).  Two independent
evaluations of D are provided:

* ``onset_function_airy``: closed form with x = sigma - L,
  phi = 1 + pi L Gi(x) + a Ai(x) + b Bi(x) (Scorer Gi: Gi'' - x Gi = -1/pi), in mpmath;
* ``onset_function_collocation``: Chebyshev collocation of the same two-point problem in
  double precision, spectrally convergent in the number of points.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Literal, overload

import dataclasses
import enum
import functools
import types
from dataclasses import dataclass

import mpmath as mp
import numpy as np
import scipy.linalg

from wavefamily._validate import ValidationError, boolean, choice, integer, real
from wavefamily.errors import SolverError

__all__ = [
    "cheb",
    "straight_spectrum",
    "curvature_spectrum",
    "onset_function_airy",
    "onset_function_collocation",
    "critical_length",
    "OnsetStatus",
    "OnsetResult",
    "generalised_mode",
    "onset_length",
    "onset_root",
]


def _check_L(L, name: str = "L") -> float:
    """L in units of rho0: a finite real number > 0 (wavefamily._validate.real)."""
    return real(name, L, 0.0, lo_open=True)


def _check_h(h, name: str = "h") -> float:
    """The flow h (Eq. rescale): a finite real number in [0, 1) (h >= 1: the flow overcomes the motors)."""
    return real(name, h, 0.0, 1.0, hi_open=True)


#: onset_length is offered for h <= H_MAX_ONSET, where L_H = L_H_AT_HMAX (measured: n = 64 and
#: n = 96 agree to 1e-10 there; at h = 0.99, L_H ~ 89 is beyond what n = 64 resolves reliably)
H_MAX_ONSET = 0.98
L_H_AT_HMAX = 49.1274


def onset_length(h: float, n: int = 64, xtol: float = 1e-10):
    """Length L_H(h) above which the straight filament along k (flow h) is unstable.

    For h = 0 this is L_c (critical_length()).  For 0 < h < 1 the straight state loses
    stability at a Hopf point: a complex pair lambda = +-i omega_H of A_h (see
    straight_spectrum) crosses the imaginary axis, so the helix that bifurcates there rotates
    at the finite rate omega_H (no divergence of the period); its branch in h at fixed L ends
    at the h where L_H(h) = L (tests/test_rotating.py).

    Returns
    -------
    (float, float)
        L_H and omega_H = |Im lambda| at L_H.  Accuracy ~1e-5 in L (rounding of the 4th-order
        collocation at n = 64 against the n = 96 value).
    """
    from scipy.optimize import brentq

    h = _check_h(h)
    n = integer("n", n, 16, 200)
    xtol = real("xtol", xtol, 1e-14, 1.0)
    if h == 0.0:
        return critical_length(), 0.0
    if h > H_MAX_ONSET:
        raise ValidationError("h", h, f"<= {H_MAX_ONSET} for onset_length",
                              f"L_H(h) grows without bound as h -> 1 (L_H = {L_H_AT_HMAX} at h = {H_MAX_ONSET}); "
                              f"beyond, the Chebyshev degree n <= 200 cannot resolve the straight state")

    def f(L):
        return float(straight_spectrum(L, n=n, k=1, h=h)[0].real)

    # the threshold grows with h (measured: 3.14 at h = 0.01, 14.17 at 0.9); scan up from L_c
    # (budget: at most 350 steps of 2%, i.e. L up to 1e4 x L_c)
    a = 0.99 * critical_length()
    if f(a) >= 0:
        raise SolverError(f"straight state already unstable at L = {a}: unexpected for h = {h}", None)
    for _ in range(350):
        b = a * 1.02
        if f(b) >= 0:
            break
        a = b
    else:
        raise SolverError(f"no onset found below L = {a:.4g} for h = {h}", None)
    L_H = brentq(f, a, b, xtol=xtol, maxiter=200)
    return float(L_H), float(abs(straight_spectrum(L_H, n=n, k=1, h=h)[0].imag))


def cheb(n: int):
    """Chebyshev differentiation matrix on the n + 1 Gauss-Lobatto points of [-1, 1].

    Returns ``(D, x)`` with ``D`` of shape (n+1, n+1) and ``x`` of shape (n+1,), x[0] = 1
    (Trefethen, Spectral Methods in MATLAB, cheb.m).
    """
    n = integer("n", n, 1, 2000)
    x = np.cos(np.pi * np.arange(n + 1) / n)
    c = np.ones(n + 1)
    c[0] = c[-1] = 2.0
    c *= (-1.0) ** np.arange(n + 1)
    X = np.tile(x, (n + 1, 1)).T
    dX = X - X.T
    D = np.outer(c, 1.0 / c) / (dX + np.eye(n + 1))
    D -= np.diag(D.sum(axis=1))
    return D, x


def _cheb_on(L: float, n: int):
    """Differentiation matrices on sigma in [0, L]: sigma = L (1 - x)/2, so sigma[0] = 0."""
    D, x = cheb(n)
    sigma = L * (1.0 - x) / 2.0
    D1 = D * (-2.0 / L)
    return D1, sigma


_RESOLVED = 1e5


def _cutoff(L: float) -> float:
    """|lambda| above which eigenvalues are discarded as unresolved: 1e5 for L >= 4, growing
    like L^-4 below (bending-dominated eigenvalues scale as L^-4; at L = 0.5 the first three
    are -2.9e3, -3.7e4, -1.7e5)."""
    return _RESOLVED * max(1.0, (4.0 / L) ** 4)


def _eig_with_bcs(Aop: np.ndarray, bc_rows: list[tuple[int, np.ndarray]], cutoff: float = _RESOLVED):
    """Generalised eigenvalues of A v = lambda B v, with the given rows replaced by BC rows
    (B zero there): the standard way of imposing BCs in collocation (Trefethen ch. 7).
    The infinite eigenvalues the BC rows create are discarded."""
    n = Aop.shape[0]
    A = Aop.copy()
    B = np.eye(n)
    for row, vec in bc_rows:
        A[row] = vec
        B[row] = 0.0
    w, V = scipy.linalg.eig(A, B)
    # keep the resolved part of the spectrum: the BC rows give infinite eigenvalues, and the
    # top of the discrete spectrum (|lambda| ~ n^8 / L^4) is unresolved, its real parts
    # rounding noise; `cutoff` (see _cutoff) keeps the leading, bending-dominated eigenvalues
    with np.errstate(invalid="ignore"):
        ok = np.isfinite(w) & (np.abs(w) < cutoff)
    w, V = w[ok], V[:, ok]
    order = np.argsort(-w.real)
    return w[order], V[:, order]


def straight_spectrum(L, n: int = 64, k: int = 8, h: float = 0.0):
    """Leading eigenvalues of Eq. (1) (the transverse operator A of the straight filament).

    Parameters
    ----------
    L : float
        Filament length (> 0), units of rho0.
    n : int
        Chebyshev polynomial degree (n + 1 collocation points).
    k : int
        How many eigenvalues to return (largest real part first).
    h : float
        Flow along the filament, 0 <= h < 1.  The straight state then lies along k with
        T' = (1 - h)(sigma - L) and the transverse operator is
        A_h y = -y'''' - (1 - h)(L - sigma) y'' - h y' (the follower force no longer cancels
        T'' y', and y = sigma is no longer a zero mode: A_h sigma = -h).

    Returns
    -------
    numpy.ndarray, shape (k,), complex
        Eigenvalues lambda of y_tau = A y, sorted by decreasing real part.  At h = 0 one of
        them is the exact zero of rigid rotation about the hinge (y = sigma), resolved to the
        rounding of the collocation (~1e-6 at n = 64).
    """
    L = _check_L(L)
    h = _check_h(h)
    n = integer("n", n, 8, 400)
    k = integer("k", k, 1, n)
    D1, sigma = _cheb_on(L, n)
    D2 = D1 @ D1
    D3 = D2 @ D1
    D4 = D2 @ D2
    A = -D4 - (1.0 - h) * np.diag(L - sigma) @ D2 - h * D1
    e0 = np.zeros(n + 1)
    e0[0] = 1.0
    # rows 0, 1 at sigma = 0 and n-1, n at sigma = L (the rows next to the ends carry the BCs)
    w, _ = _eig_with_bcs(A, [(0, e0), (1, D2[0]), (n, D2[n]), (n - 1, D3[n])], _cutoff(L))
    return w[:k]


def curvature_spectrum(L, n: int = 64, k: int = 8, vectors: bool = False):
    """Leading eigenvalues of Eq. (2) for phi = y'': the spectrum of (1) without the zero mode.

    Parameters and return as :func:`straight_spectrum`; with ``vectors=True`` also returns
    ``(sigma, V)`` with V of shape (n+1, k), the eigenfunctions phi on the collocation points.
    """
    L = _check_L(L)
    n = integer("n", n, 8, 400)
    k = integer("k", k, 1, n)
    D1, sigma = _cheb_on(L, n)
    D2 = D1 @ D1
    D4 = D2 @ D2
    A = -D4 - D2 @ np.diag(L - sigma)
    e0 = np.zeros(n + 1)
    e0[0] = 1.0
    eL = np.zeros(n + 1)
    eL[n] = 1.0
    w, V = _eig_with_bcs(A, [(0, e0), (1, D2[0]), (n, eL), (n - 1, D1[n])], _cutoff(L))
    if vectors:
        return w[:k], (sigma, V[:, :k])
    return w[:k]


def _phi_lambda0(L: float, n: int):
    """Chebyshev solution of phi'' + (L - sigma) phi = -sigma with phi(L) = phi'(L) = 0 (the
    curvature problem at lambda = 0).  Returns (D1, sigma, phi) on the n + 1 points."""
    D1, sigma = _cheb_on(L, n)
    M = D1 @ D1 + np.diag(L - sigma)
    rhs = -sigma.copy()
    M[n] = 0.0
    M[n, n] = 1.0
    rhs[n] = 0.0
    M[n - 1] = D1[n]
    rhs[n - 1] = 0.0
    return D1, sigma, np.linalg.solve(M, rhs)


def onset_function_collocation(L, n: int = 48) -> float:
    """D(L) = phi(0) for phi'' + (L - sigma) phi = -sigma, phi(L) = phi'(L) = 0, by Chebyshev
    collocation with n + 1 points (double precision; spectral convergence in n).

    The zero of D is L_c: there the generalised eigenvector psi (psi'' = phi, A psi = sigma)
    satisfies all four boundary conditions of Eq. (1).
    """
    _, _, phi = _phi_lambda0(_check_L(L), integer("n", n, 4, 400))
    return float(phi[0])


def _airy_phi(L, dps: int):
    """(a, b) of phi = 1 + pi L Gi(x) + a Ai(x) + b Bi(x), x = sigma - L, from phi = phi' = 0
    at x = 0 (sigma = L); mpmath at ``dps`` digits."""
    with mp.workdps(dps):
        L = mp.mpf(L)
        c = mp.pi * L
        M = mp.matrix([[mp.airyai(0), mp.airybi(0)], [mp.airyai(0, 1), mp.airybi(0, 1)]])
        r = mp.matrix([-(1 + c * mp.scorergi(0)), -c * mp.diff(mp.scorergi, 0)])
        ab = mp.lu_solve(M, r)
        return ab[0], ab[1]


def onset_function_airy(L, dps: int = 40):
    """D(L) = phi(0) in closed form (Airy and Scorer functions), mpmath at ``dps`` digits.

    Returns an mpmath mpf.  Independent of :func:`onset_function_collocation` (no
    discretisation); the two agree to ~1e-13 at n = 48 (tests/test_onset.py).
    """
    with mp.workdps(dps):
        Lm = mp.mpf(L)
        a, b = _airy_phi(Lm, dps)
        x = -Lm
        return 1 + mp.pi * Lm * mp.scorergi(x) + a * mp.airyai(x) + b * mp.airybi(x)


class OnsetStatus(enum.Enum):
    """Outcome of :func:`critical_length`; each member's message says what to do."""

    CONVERGED = "converged: the root is bracketed and the bracket is below xtol"
    NO_SIGN_CHANGE = "D(L) has no sign change in the bracket: widen `bracket` (L_c is near 3.1)"
    NOT_CONVERGED = "root finder did not reach xtol: raise `maxiter` or `dps`"

    @property
    def message(self) -> str:
        return self.value


@dataclass(frozen=True)
class OnsetResult:
    """Result of :func:`critical_length`.

    Attributes
    ----------
    L_c : float
        Critical length (units of rho0).
    status : OnsetStatus
    method : str
        "airy" or "collocation".
    error_bound : float
        Width of the final bracket (airy) or the change between n and 2n (collocation).
    iterations : int
        Root-finder iterations.
    residual : float
        |D(L_c)|.
    options : dict
        The options used (bracket, xtol, dps or n).
    """

    L_c: float
    status: OnsetStatus
    method: str
    error_bound: float
    iterations: int
    residual: float
    options: dict

    @property
    def f_c(self) -> float:
        """The follower-force threshold f L^3 / kappa = L_c^3 (the literature's parameter)."""
        return self.L_c**3


if TYPE_CHECKING:  # type hints only: a float by default, the OnsetResult with full_result=True
    @overload
    def critical_length(method: str = ..., *, bracket: tuple[float, float] = ..., xtol: float = ...,
                        dps: int = ..., n: int = ..., maxiter: int = ...,
                        full_result: Literal[False] = ...) -> float: ...

    @overload
    def critical_length(method: str = ..., *, bracket: tuple[float, float] = ..., xtol: float = ...,
                        dps: int = ..., n: int = ..., maxiter: int = ...,
                        full_result: Literal[True]) -> OnsetResult: ...


def critical_length(method: str = "airy", *, bracket: tuple[float, float] = (2.5, 3.5), xtol: float = 1e-14,
                    dps: int = 40, n: int = 32, maxiter: int = 200,
                    full_result: bool = False) -> float | OnsetResult:
    """Critical length L_c of the straight tethered filament (h = 0, Eq. dimensionless).

    Below L_c every eigenvalue of Eq. (1) other than the zero mode has negative real part;
    at L_c a real eigenvalue of the curvature problem (2) crosses zero and the rotating
    states bifurcate (module docstring).

    Parameters
    ----------
    method : {"airy", "collocation"}
        "airy": bisection/secant on the closed form D(L) in mpmath (``dps`` digits);
        "collocation": brentq on the Chebyshev D(L) with ``n`` + 1 points (double precision).
    bracket : (float, float)
        Interval of L holding a single sign change of D (default holds the first root only).
    xtol : float
        Absolute tolerance on L_c (the root finder's bracket width).  > 0.
    dps : int
        mpmath digits for "airy" (>= 20).
    n : int
        Chebyshev degree for "collocation" (>= 16).
    maxiter : int
        Root-finder iteration limit.
    full_result : bool
        Return the :class:`OnsetResult` instead of the float.

    Returns
    -------
    float or OnsetResult
        L_c = 3.126862813499139 (units of rho0); raises SolverError on failure.

    Every input is validated (wavefamily._validate): method one of the two, bracket two
    finite reals 0 < lo < hi <= 1000, xtol in [1e-30, 1], dps an integer in [20, 200] (the
    cost of the Scorer function grows fast with dps), n in [16, 256], maxiter in [1, 10000];
    the root finder's budget is ``maxiter`` evaluations (a few dozen are used).
    """
    choice("method", method, ("airy", "collocation"))
    try:
        lo, hi = bracket
    except (TypeError, ValueError):
        raise ValidationError("bracket", bracket, "a pair (lo, hi) of reals with 0 < lo < hi") from None
    lo = real("bracket[0]", lo, 0.0, 1000.0, lo_open=True)
    hi = real("bracket[1]", hi, 0.0, 1000.0, lo_open=True)
    if not lo < hi:
        raise ValidationError("bracket", bracket, "a pair (lo, hi) of reals with 0 < lo < hi")
    xtol = real("xtol", xtol, 1e-30, 1.0)
    dps = integer("dps", dps, 20, 200)
    n = integer("n", n, 16, 256)
    maxiter = integer("maxiter", maxiter, 1, 10_000)
    full_result = boolean("full_result", full_result)
    res = _critical_length(method, (lo, hi), xtol, dps, n, maxiter)
    return res if full_result else res.L_c


@functools.lru_cache(maxsize=32)
def _critical_length(method, bracket, xtol, dps, n, maxiter) -> OnsetResult:
    """The computation of :func:`critical_length`, cached: the solvers ask for L_c often and
    the result is a pure function of the options (failures raise and are not cached)."""
    if method not in ("airy", "collocation"):
        raise ValueError(f"method must be 'airy' or 'collocation', got {method!r}")
    lo, hi = (float(bracket[0]), float(bracket[1]))
    if not (0 < lo < hi and np.isfinite(hi)):
        raise ValueError(f"bracket must satisfy 0 < lo < hi < inf, got {bracket!r}")
    if not (xtol > 0):
        raise ValueError(f"xtol must be > 0, got {xtol!r}")
    if method == "airy" and dps < 20:
        raise ValueError(f"dps must be >= 20, got {dps}")
    if method == "collocation" and n < 16:
        raise ValueError(f"n must be >= 16, got {n}")
    options = dict(method=method, bracket=(lo, hi), xtol=xtol, maxiter=maxiter)
    if method == "airy":
        options["dps"] = dps
        with mp.workdps(dps):
            calls = [0]

            def f(L):
                calls[0] += 1
                return onset_function_airy(L, dps)

            a, b = mp.mpf(lo), mp.mpf(hi)
            fa, fb = f(a), f(b)
            if fa * fb > 0:
                res = OnsetResult(float("nan"), OnsetStatus.NO_SIGN_CHANGE, method, float("inf"), 0,
                                  float("nan"), options)
                raise SolverError(res.status.message, res)
            # Anderson-Bjorck bracketing secant in mpmath, then a certificate: D changes sign
            # across [L_c - xtol/2, L_c + xtol/2], so |L_c - root| <= xtol/2 (D is evaluated
            # to ~dps digits, far below its change over xtol since D'(L_c) ~ 4).
            try:
                Lc = mp.findroot(f, (a, b), solver="anderson", maxsteps=maxiter, tol=mp.mpf(10) ** (-dps + 8))
                it = calls[0]  # evaluations of D (mpmath does not report its step count)
            except (ValueError, ZeroDivisionError):
                Lc = None
            if Lc is None or not (a <= Lc <= b):
                res = OnsetResult(float("nan"), OnsetStatus.NOT_CONVERGED, method, float("inf"), maxiter,
                                  float("nan"), options)
                raise SolverError(res.status.message, res)
            half = mp.mpf(xtol) / 2
            certified = f(Lc - half) * f(Lc + half) < 0
            status = OnsetStatus.CONVERGED if certified else OnsetStatus.NOT_CONVERGED
            res = OnsetResult(float(Lc), status, method, float(half), it, float(abs(f(Lc))), options)
    else:
        options["n"] = n
        from scipy.optimize import brentq

        f = lambda L: onset_function_collocation(L, n)  # noqa: E731
        if f(lo) * f(hi) > 0:
            res = OnsetResult(float("nan"), OnsetStatus.NO_SIGN_CHANGE, method, float("inf"), 0,
                              float("nan"), options)
            raise SolverError(res.status.message, res)
        Lc, info = brentq(f, lo, hi, xtol=xtol, rtol=4 * np.finfo(float).eps, maxiter=maxiter,
                          full_output=True, disp=False)
        L2 = brentq(lambda L: onset_function_collocation(L, 2 * n), lo, hi, xtol=xtol,
                    rtol=4 * np.finfo(float).eps, maxiter=maxiter)
        status = OnsetStatus.CONVERGED if info.converged else OnsetStatus.NOT_CONVERGED
        res = OnsetResult(float(Lc), status, method, abs(L2 - Lc), info.iterations, abs(f(Lc)), options)
    if res.status is not OnsetStatus.CONVERGED:
        raise SolverError(res.status.message, res)
    # read-only options: the cached result is shared between callers
    return dataclasses.replace(res, options=types.MappingProxyType(dict(res.options)))


def onset_root(k: int = 1) -> float:
    """The k-th zero of the onset function D(L) (k = 1: L_c), where the k-th real eigenvalue
    of the curvature problem crosses zero and the k-th branch of rotating states bifurcates.

    Located on a grid of step 0.05 in L with the collocation D, then refined with the closed
    form (``critical_length("airy", bracket=...)``, certified to 5e-15).  Zeros found:
    3.1268628135, 4.7632748275, 6.1220409061, 7.3415928777, 8.4632259917, ...
    """
    k = integer("k", k, 1, 40)
    if k == 1:
        return critical_length()
    grid = np.arange(2.5, 2.5 + 2.0 * k + 10.0, 0.05)
    D = np.array([onset_function_collocation(L) for L in grid])
    idx = np.nonzero(D[:-1] * D[1:] < 0)[0]
    if idx.size < k:
        raise SolverError(f"fewer than {k} zeros of D(L) below L = {grid[-1]:.1f}", None)
    i = idx[k - 1]
    return critical_length("airy", bracket=(float(grid[i]), float(grid[i + 1])))


def generalised_mode(L, n: int = 48):
    """The generalised eigenvector psi (A psi = sigma, Eq. (1)) with psi(0) = psi'(0) = 0.

    At L = L_c it satisfies every BC of (1); it is the shape y = Omega psi of the slowly
    rotating state at onset (linearised co-rotating frame: A y = Omega sigma), so it is the
    initial guess of the rotating-state solver near L_c.

    Returns
    -------
    sigma : numpy.ndarray, shape (n+1,)
    psi, dpsi, phi, dphi : numpy.ndarray, shape (n+1,)
        psi, psi', psi'' = phi and phi' on the Chebyshev points (sigma increasing).
    """
    L = _check_L(L)
    D1, sigma, phi = _phi_lambda0(L, n)
    # psi'' = phi with psi(0) = psi'(0) = 0: integrate twice (solve with the rows at sigma = 0)
    M2 = D1 @ D1
    r2 = phi.copy()
    e0 = np.zeros(n + 1)
    e0[0] = 1.0
    M2[0] = e0
    r2[0] = 0.0
    M2[1] = D1[0]
    r2[1] = 0.0
    psi = np.linalg.solve(M2, r2)
    order = np.argsort(sigma)
    return sigma[order], psi[order], (D1 @ psi)[order], phi[order], (D1 @ phi)[order]
