"""Fourier (periodic spectral) collocation of the planar travelling waves.

A planar wave lies in the x-z plane, ``w = (sin theta, 0, -cos theta)`` with theta measured from
-k (Eq. pendulum), and over the period xi in [0, 1) (Sec. Scale Invariant Family: the period is
fixed to 1 and g carries the scale) it solves the pendulum form of Eq. sphericalmotion,

    theta'' + g sin theta - beta theta' = 0,

where ``beta`` is the unfolding parameter of :mod:`wavefamily.bvp.problem` (the plane form's
``beta v`` term projected on the tangent direction): dE/dxi = beta theta'^2 with
E = theta'^2 / 2 - g cos theta, so a periodic solution has beta = 0; it makes the square system
regular (without it the periodic problem of a conservative equation has one redundant row).

Unknowns: ``theta = 2 pi r xi + u(xi)`` with r = 0 (librating) or 1 (rotating: one revolution
per period) and u periodic, represented by its values ``u_j = u(j / N)``, j = 0 .. N - 1 (N
even), plus ``(g, beta, lam)``; lam is E/g.  Equations (N + 3 rows):

* collocation at the N nodes, derivatives by the periodic spectral differentiation matrices
  D1, D2 (:func:`diff_matrices`),
* the phase: ``theta'(0) = 0`` (librating: a turning point at xi = 0) or ``theta(0) = 0``
  (rotating: the bottom at xi = 0), the same phases as the BVP forms,
* the family condition E - (E/g) g = 0 at xi = 0, i.e. ``theta'(0)^2 / 2 - g (cos theta(0) + lam)``,
* one more row: ``lam - lam_fixed`` (a solve at fixed E/g) or the pseudo-arclength row of the
  continuation core (:mod:`wavefamily.continuation.fourier`).

The Jacobian is analytic and dense, of size (N + 3)^2 (``D2 + diag(g cos theta) - beta D1`` and
the border); Newton solves it with LAPACK.  The solution is analytic in a strip around the real
xi axis, so its Fourier coefficients decay geometrically; the number of nodes is chosen from
that decay (:func:`modes_needed`).  Near the separatrix the strip narrows only
logarithmically: at E/g = 0.999 the coefficients of w fall by ~e^-0.48 per harmonic
(half-width K'/(4K) of the strip in xi, K = K(k), k^2 = (1 + E/g) / 2), so a few hundred nodes
reach rounding where solve_bvp's cubic collocation needs 10^3-10^4 nodes for 1e-8.

alpha = <w_z> = -<cos theta> is the mean over the nodes (the trapezoidal rule, spectrally
accurate on a periodic integrand).  :class:`FourierPlaneSolution` evaluates the solution
anywhere as the 6 plane states ``(w_x, w_z, v_x, v_z, q_x, q_z)`` of
:func:`wavefamily.bvp.problem.plane_rhs` (q the running integral of w), so the observables
come from the same :func:`wavefamily.bvp.solve.wave_diagnostics` as the BVP branches.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["diff_matrices", "resample", "spectrum", "modes_needed", "planar_residual", "planar_system",
           "FourierPlaneSolution", "FourierState", "newton", "newton_damped", "from_guess", "defect_floor", "derivatives", "tail",
           "MIN_NODES", "MAX_NODES"]

TWO_PI = 2.0 * math.pi
MIN_NODES = 16
# dense LU of the (N + 3)^2 Jacobian: ~5 ms at N = 256, ~0.1-0.3 s at N = 1024 (loaded
# machine); the default branches need N <= 184 and E/g = 1 -+ 1e-6 about 300
MAX_NODES = 1024


@functools.lru_cache(maxsize=32)
def diff_matrices(N: int) -> tuple:
    """Periodic spectral differentiation on the nodes xi_j = j / N of [0, 1) (N even).

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        D1, D2, each shape (N, N): the first and second derivative of the trigonometric
        interpolant at the nodes (Trefethen, Spectral Methods in MATLAB, ch. 3; D1 drops the
        Nyquist mode, D2 keeps it as cos(pi N xi)), scaled from [0, 2 pi) to [0, 1).
        Read-only (cached).
    """
    if N < 4 or N % 2:
        raise ValueError(f"N must be even and >= 4, got {N}")
    h = TWO_PI / N
    k = np.arange(N)
    d = (k[:, None] - k[None, :]) % N
    sign = np.where(d % 2 == 0, 1.0, -1.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        half = 0.5 * d * h
        D1 = 0.5 * sign / np.tan(half)
        D2 = -0.5 * sign / np.sin(half) ** 2
    D1[d == 0] = 0.0
    D2[d == 0] = -math.pi ** 2 / (3.0 * h * h) - 1.0 / 6.0
    D1 *= TWO_PI
    D2 *= TWO_PI ** 2
    D1.setflags(write=False)
    D2.setflags(write=False)
    return D1, D2


def resample(u: np.ndarray, M: int) -> np.ndarray:
    """The trigonometric interpolant of the periodic node values ``u`` (N,) at M equispaced
    nodes (shape (M,)); the Nyquist mode is dropped (it is below the tail tolerance)."""
    u = np.asarray(u, dtype=float)
    N = u.size
    if M == N:
        return u.copy()
    c = np.fft.rfft(u) / N
    d = np.zeros(M // 2 + 1, dtype=complex)
    K = min(N, M) // 2  # modes 0 .. K - 1 kept (the Nyquist of the smaller grid dropped)
    d[:K] = c[:K]
    return np.fft.irfft(d * M, n=M)


def spectrum(theta: np.ndarray) -> np.ndarray:
    """|Fourier coefficients| of w = (sin theta, -cos theta) on the nodes: max over the two
    components of |c_k| (the amplitude of harmonic k relative to |w| = 1), k = 0 .. N/2,
    shape (N // 2 + 1,)."""
    N = theta.size
    return np.maximum(np.abs(np.fft.rfft(np.sin(theta))), np.abs(np.fft.rfft(np.cos(theta)))) * (2.0 / N)


def modes_needed(a: np.ndarray, target: float, *, margin: float = 1.2) -> int | None:
    """Nodes N whose resolved band holds the spectrum ``a`` (of :func:`spectrum`) to ``target``.

    With K the first harmonic from which every coefficient (the envelope from the right) is
    below ``target``, the tail test of a point (coefficients of the top quarter of the band,
    k >= 3 N / 8, below ``target``) needs N >= 8 K / 3; ``margin`` is added for the branch moving
    on before the next point.  None: the envelope is above ``target`` even at the highest
    harmonic of this grid (under-resolved; the caller refines).

    Returns
    -------
    int or None
        Even, a multiple of 8, >= MIN_NODES.
    """
    env = np.maximum.accumulate(a[::-1])[::-1]
    below = np.flatnonzero(env < target)
    if below.size == 0 or below[0] >= a.size - 1:
        return None
    K = int(below[0])
    N = int(math.ceil(margin * 8.0 * K / 3.0 / 8.0)) * 8
    return max(N, MIN_NODES)


def tail(a: np.ndarray) -> float:
    """The largest coefficient in the top quarter of the band (k >= 3 N / 8): the truncation
    estimate of a solution on N nodes (``a`` from :func:`spectrum`)."""
    N = 2 * (a.size - 1)
    return float(np.max(a[(3 * N) // 8:]))


def defect_floor(N: int) -> float:
    """The rounding floor of the midpoint defect on N nodes: 10 eps N^2.  theta'' carries the
    rounding of the top modes times (pi N)^2; measured 0.5-1.6 eps N^2 at N = 128-512 on both
    branches (E/g = -0.99, 0.999, 3), so a factor ~6-20 of headroom."""
    return 10.0 * np.finfo(float).eps * N * N


def _nodes(N):
    return np.arange(N) / N


def _grid(xi):
    """M if xi is the closed grid j / M, j = 0 .. M (M even), else None."""
    M = xi.size - 1
    if M >= 2 and M % 2 == 0 and xi[0] == 0.0 and xi[-1] == 1.0 and \
            float(np.max(np.abs(xi - np.arange(M + 1) / M))) < 1e-15:
        return M
    return None


def derivatives(u):
    """(D1 u, D2 u) by the FFT, each shape (N,): the same operators as :func:`diff_matrices`
    (D1 without, D2 with the Nyquist mode), but rounded like the FFT (~eps |u| per mode, times
    k^2) instead of like the dense rows, whose entries of size ~3 N^2 cancel: at N = 512 the
    dense D2 applied to sin(2 pi xi) is off by 5.7e-8, which moved alpha by 1.4e-9."""
    N = u.size
    c = np.fft.rfft(u)
    k = np.arange(c.size)
    d1 = c * (2j * math.pi * k)
    d1[-1] = 0.0
    d2 = c * (-(TWO_PI * k) ** 2)
    return np.fft.irfft(d1, n=N), np.fft.irfft(d2, n=N)


def planar_residual(u, g, beta, r):
    """Collocation residual theta'' + g sin theta - beta theta' at the nodes, shape (N,)."""
    N = u.size
    du, ddu = derivatives(u)
    th = TWO_PI * r * _nodes(N) + u
    return ddu + g * np.sin(th) - beta * (du + TWO_PI * r)


def planar_system(z, r: int, last):
    """Residual (N + 3,) and analytic Jacobian (N + 3, N + 3) of the bordered system.

    Parameters
    ----------
    z : numpy.ndarray, shape (N + 3,)
        (u_0 .. u_{N-1}, g, beta, lam).
    r : {0, 1}
        0 librating (phase theta'(0) = 0), 1 rotating (phase theta(0) = 0).
    last : callable
        ``last(z) -> (value, gradient (N + 3,))``: the last row (fixed lam or arclength).
    """
    N = z.size - 3
    u, g, beta, lam = z[:N], z[N], z[N + 1], z[N + 2]
    D1, D2 = diff_matrices(N)
    th = TWO_PI * r * _nodes(N) + u
    s, c = np.sin(th), np.cos(th)
    du, ddu = derivatives(u)
    thp = du + TWO_PI * r
    R = np.empty(N + 3)
    J = np.zeros((N + 3, N + 3))
    R[:N] = ddu + g * s - beta * thp
    J[:N, :N] = D2 - beta * D1
    J[np.arange(N), np.arange(N)] += g * c
    J[:N, N] = s
    J[:N, N + 1] = -thp
    # phase
    if r == 0:
        R[N] = thp[0]
        J[N, :N] = D1[0]
    else:
        R[N] = u[0]
        J[N, 0] = 1.0
    # family condition E - (E/g) g = 0 at xi = 0 (E = theta'^2 / 2 - g cos theta)
    R[N + 1] = 0.5 * thp[0] ** 2 - g * (c[0] + lam)
    J[N + 1, :N] = thp[0] * D1[0]
    J[N + 1, 0] += g * s[0]
    J[N + 1, N] = -(c[0] + lam)
    J[N + 1, N + 2] = -g
    val, grad = last(z)
    R[N + 2] = val
    J[N + 2] = grad
    return R, J


@dataclass
class FourierState:
    """A converged planar wave on N Fourier nodes (internal to the corrector and its kind).

    Attributes
    ----------
    z : numpy.ndarray, shape (N + 3,)
        (u (N,), g, beta, lam), theta = 2 pi r xi + u.
    r : int
        0 librating, 1 rotating.
    niter : int
        Newton iterations spent (all node rounds).
    rounds : int
        Node rounds (1 + refinements).
    defect : float
        max over the interval midpoints of |theta'' + g sin theta - beta theta'| / (1 + |g sin theta - beta theta'|)
        of the interpolant (the analogue of solve_bvp's relative residual, measured between the
        nodes where the collocation does not hold it).
    tail : float
        :func:`tail` of the spectrum.
    bc_res : float
        max |phase|, |family condition| at the solution.
    next_nodes : int
        Nodes for the next predictor (:func:`modes_needed` of this spectrum).
    sol : FourierPlaneSolution or None
        The interpolant (set by the corrector).
    data : dict
        Observables (set by the corrector).
    """

    z: np.ndarray
    r: int
    niter: int
    rounds: int
    defect: float
    tail: float
    bc_res: float
    next_nodes: int
    sol: "FourierPlaneSolution | None" = None
    data: dict = field(default_factory=dict)
    y: "np.ndarray | None" = None  # the plane states on the closed node grid (cached by the kind)

    @property
    def N(self) -> int:
        return self.z.size - 3

    @property
    def u(self):
        return self.z[:-3]

    @property
    def g(self) -> float:
        return float(self.z[-3])

    @property
    def beta(self) -> float:
        return float(self.z[-2])

    @property
    def lam(self) -> float:
        return float(self.z[-1])

    @property
    def theta0(self) -> float:
        return float(self.z[0])

    def on(self, M: int) -> np.ndarray:
        """z with u resampled to M nodes, shape (M + 3,)."""
        return np.concatenate([resample(self.u, M), self.z[-3:]])

    def solution(self) -> "FourierPlaneSolution":
        return FourierPlaneSolution(self.u, self.r, self.g, self.beta)


class FourierPlaneSolution:
    """The trigonometric interpolant of a planar wave as the 6 plane states.

    ``sol(xi, nu=0)`` -> shape (6, len(xi)): ``(w_x, w_z, v_x, v_z, q_x, q_z)`` (nu = 0) or their
    xi-derivatives (nu = 1), with w = (sin theta, -cos theta), v = w' and q(xi) = int_0^xi w (the
    states of :func:`wavefamily.bvp.problem.plane_rhs`); q comes from the Fourier series of
    sin theta and cos theta on twice the nodes (aliasing of the nonlinear functions kept at the
    tail level).
    """

    def __init__(self, u, r, g, beta):
        u = np.asarray(u, dtype=float)
        self.N, self.r, self.g, self.beta = u.size, int(r), float(g), float(beta)
        self._cu = np.fft.rfft(u) / self.N
        self._cu[-1] = 0.0  # the Nyquist mode (dropped, as by D1)
        M = 2 * self.N
        th = TWO_PI * self.r * _nodes(M) + resample(u, M)
        self._cs = np.fft.rfft(np.sin(th)) / M
        self._cc = np.fft.rfft(np.cos(th)) / M
        self._cs[-1] = self._cc[-1] = 0.0

    @staticmethod
    def _series(c, xi, order):
        """sum_k w_k c_k (2 pi i k)^order e^{2 pi i k xi} (real part), w_0 = 1, w_k = 2."""
        k = np.arange(c.size)
        ck = c * (2j * math.pi * k) ** order
        M = _grid(xi)
        if M is not None and c.size <= M // 2 + 1:  # xi = j / M, j = 0 .. M: by the FFT
            d = np.zeros(M // 2 + 1, dtype=complex)
            d[:c.size] = ck  # (the Nyquist entries of c are 0, so irfft's weights are w_k)
            vals = np.fft.irfft(d * M, n=M)
            return np.append(vals, vals[0])
        E = np.exp(2j * math.pi * np.outer(xi, k))
        return (E @ (np.where(k == 0, 1.0, 2.0) * ck)).real

    @classmethod
    def _integral(cls, c, xi):
        """int_0^xi of the series with coefficients c (rfft / M), shape (len(xi),)."""
        k = np.arange(c.size)
        b = np.zeros(c.size, dtype=complex)
        b[1:] = c[1:] / (2j * math.pi * k[1:])
        S = cls._series(b, xi, 0)
        S0 = float(2.0 * np.sum(b.real))
        return c[0].real * xi + S - S0

    def theta(self, xi, nu: int = 0):
        """theta (nu = 0), theta' (1) or theta'' (2) at xi, shape (len(xi),)."""
        xi = np.atleast_1d(np.asarray(xi, dtype=float))
        out = self._series(self._cu, xi, nu)
        if nu == 0:
            out = out + TWO_PI * self.r * xi
        elif nu == 1:
            out = out + TWO_PI * self.r
        return out

    def __call__(self, xi, nu: int = 0):
        xi = np.atleast_1d(np.asarray(xi, dtype=float))
        th, tp = self.theta(xi, 0), self.theta(xi, 1)
        s, c = np.sin(th), np.cos(th)
        if nu == 0:
            return np.vstack([s, -c, tp * c, tp * s, self._integral(self._cs, xi), -self._integral(self._cc, xi)])
        if nu == 1:
            tpp = self.theta(xi, 2)
            return np.vstack([tp * c, tp * s, tpp * c - tp * tp * s, tpp * s + tp * tp * c, s, -c])
        raise ValueError("FourierPlaneSolution gives nu = 0 or 1")

    def defect(self) -> float:
        """max over the midpoints of the nodes of the relative residual (see FourierState.defect)."""
        xm = (np.arange(self.N) + 0.5) / self.N
        th, tp, tpp = self.theta(xm, 0), self.theta(xm, 1), self.theta(xm, 2)
        f = -self.g * np.sin(th) + self.beta * tp
        return float(np.max(np.abs(tpp - f) / (1.0 + np.abs(f))))


def newton(z0, r: int, last, *, tol: float, max_iter: int = 12, budget=None, note: str = ""):
    """Newton on :func:`planar_system` from ``z0`` (N + 3,).

    Stops when the update is below ``tol`` (max-norm of the u update in radians and of the
    parameter updates relative to 1 + |value|), or when from the third iteration on it no longer
    halves while below ``1e3 tol`` (rounding-limited, next to the separatrix); fails (None) after ``max_iter`` iterations, on
    a non-finite or singular system, or on an update of u above 4 radians (a predictor far from
    the branch).  ``budget`` (a :class:`wavefamily._validate.Budget`) is checked at every
    iteration (BudgetExceeded propagates).

    Returns
    -------
    (numpy.ndarray, int) or None
        The solution z and the iterations used.
    """
    z = np.array(z0, dtype=float)
    N = z.size - 3
    prev = math.inf
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        for it in range(1, max_iter + 1):
            if budget is not None:
                budget.tick(0, note)
            R, J = planar_system(z, r, last)
            if not np.all(np.isfinite(R)) or not np.all(np.isfinite(J)):
                return None
            try:
                dz = np.linalg.solve(J, -R)
            except np.linalg.LinAlgError:
                return None
            if not np.all(np.isfinite(dz)):
                return None
            z += dz
            du = float(np.max(np.abs(dz[:N])))
            dp = float(np.max(np.abs(dz[N:]) / (1.0 + np.abs(z[N:]))))
            if du > 4.0:
                return None
            step = max(du, dp)
            if step <= tol:
                return z, it
            # rounding-limited: next to the separatrix the bordered system's condition grows like
            # 1 / (1 - E/g) and the updates stagnate above tol (measured ~1e-10 at E/g = 1 - 1.3e-6
            # for tol 1e-11); an update that no longer halves while below 1e3 tol is accepted
            if it >= 3 and step > 0.5 * prev and step <= 1e3 * tol:
                return z, it
            prev = step
    return None


def newton_damped(z0, r: int, last, *, tol: float, max_iter: int = 40, budget=None, note: str = "",
                  min_damping: float = 1.0 / 256):
    """Damped Newton on :func:`planar_system` (the fallback of the corrector when :func:`newton`
    fails): the step lam dz is accepted when the simplified Newton correction at the trial point
    (the old LU applied to the new residual) is below (1 - lam / 4) |dz| (Deuflhard's natural
    monotonicity test, scaled norm as in :func:`newton`), else lam is halved down to
    ``min_damping``; lam starts from twice the last accepted one.  Same return value and budget
    checks as :func:`newton`."""
    import scipy.linalg as sla

    z = np.array(z0, dtype=float)
    N = z.size - 3

    def scaled(dz, zz):
        return float(np.sqrt(np.sum(dz[:N] ** 2) / N + np.sum((dz[N:] / (1.0 + np.abs(zz[N:]))) ** 2)))

    damp = 1.0
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        for it in range(1, max_iter + 1):
            if budget is not None:
                budget.tick(0, note)
            R, J = planar_system(z, r, last)
            if not (np.all(np.isfinite(R)) and np.all(np.isfinite(J))):
                return None
            try:
                lu = sla.lu_factor(J, check_finite=False)
            except (ValueError, np.linalg.LinAlgError):
                return None
            dz = -sla.lu_solve(lu, R, check_finite=False)
            if not np.all(np.isfinite(dz)):
                return None
            du = float(np.max(np.abs(dz[:N])))
            dp = float(np.max(np.abs(dz[N:]) / (1.0 + np.abs(z[N:]))))
            if max(du, dp) <= tol:
                return z + dz, it
            nd = scaled(dz, z)
            damp = min(1.0, 2.0 * damp)
            while True:
                zt = z + damp * dz
                Rt, _ = planar_system(zt, r, last)
                dzb = -sla.lu_solve(lu, Rt, check_finite=False)
                if np.all(np.isfinite(dzb)) and scaled(dzb, zt) <= (1.0 - damp / 4.0) * nd:
                    break
                damp *= 0.5
                if damp < min_damping:
                    return None
            z = zt
    return None


def from_guess(x, theta, N: int, r: int) -> np.ndarray:
    """u on N Fourier nodes from theta on a (non-uniform) mesh x of [0, 1] (linear interpolation
    of the periodic part theta - 2 pi r xi); shape (N,)."""
    xi = _nodes(N)
    return np.interp(xi, x, np.asarray(theta, dtype=float) - TWO_PI * r * np.asarray(x, dtype=float))
