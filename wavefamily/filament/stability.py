"""Linear stability of the planar rotating states (h = 0) against in-plane perturbations.

Dynamics in the tangent angle (lab frame, Eq. dimensionless with h = 0): with
u_tau = F' - t = a t + b n, a = Lambda' + kappa kappa' - 1, b = -kappa'' + Lambda kappa
(Lambda = T' + kappa^2), inextensibility t . (u_tau)' = 0 and theta_tau = n . (u_tau)' give

    theta_tau = G = 2 Lambda' kappa + Lambda kappa' + kappa^2 kappa' - kappa - kappa''',   (S1)
    0 = H = Lambda'' + kappa'^2 + 2 kappa kappa'' - Lambda kappa^2,                       (S2)

with kappa = theta', the hinge kappa(0) = kappa''(0) = 0, Lambda'(0) = 1 (u_tau(0) = 0) and
the free end kappa(L) = kappa'(L) = Lambda(L) = 0.  A rigidly rotating state is
theta = theta_s(sigma) + Omega tau with G = Omega, H = 0.  Linearising (S1)-(S2) about it
gives lambda d_theta = dG[d_theta, d_Lambda], 0 = dH[d_theta, d_Lambda]: a generalised
eigenproblem, solved here by Chebyshev collocation.  d_theta = const (rotation about the
tether) is always a zero mode.  About the straight state (kappa = 0, Lambda = sigma - L)
(S1) reduces to theta_tau = -theta'''' - (L - sigma) theta'' + theta', i.e. d/dsigma of Eq. (1)
of onset.py for theta = y', so the spectrum there is that of straight_spectrum (tested).

Out-of-plane perturbations z(sigma, tau) of a planar state decouple at linear order (the
reflection z -> -z; the tension perturbation is second order in z because z' is normal to the
plane): from Eq. dimensionless,

    z_tau = -z'''' + (T'_s z')' - z',   z(0) = z''(0) = 0,  z''(L) = z'''(L) = 0,         (S3)

with the base tension T'_s(sigma), which is constant in time for a rigidly rotating state, so
(S3) is autonomous in the lab frame.  Tilting the plane of rotation is neutral (at h = 0 any
axis is equivalent): z = c . U_s(sigma, tau) oscillates at the rotation rate, so (S3) always
has the pair lambda = +-i Omega (tested).  About the straight state (S3) is Eq. (1).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from wavefamily._validate import ValidationError, boolean, integer, real
from wavefamily.filament.onset import _check_L, _cheb_on
from wavefamily.filament.rotating import PLANAR, RotatingResult, planar_rhs

__all__ = ["PlanarStability", "RotatingStability", "default_degree", "operator_3d", "out_of_plane_operator",
           "planar_stability", "rotating_stability", "stability_operator", "helical_stability", "helix_end", "degree_3d",
           "check_degree"]

#: |lambda| of the rotation zero mode left by rounding (4th-order collocation, n <= 120):
#: measured <= 2e-4; eigenvalues with Re lambda above this (other than the zero mode) count
#: as unstable.
ZERO_MODE_TOL = 1e-3


@dataclass(frozen=True)
class PlanarStability:
    """Leading in-plane eigenvalues of a planar rotating state.

    Attributes
    ----------
    eigenvalues : numpy.ndarray, shape (k,), complex
        Largest real part first; includes the rotation zero mode.
    zero_mode : complex
        The eigenvalue closest to 0 (rounding of the exact zero, |.| <~ 2e-4).
    n_unstable : int
        In-plane eigenvalues other than the zero mode with Re lambda > ZERO_MODE_TOL.
    out_of_plane : numpy.ndarray, shape (k,), complex
        Leading eigenvalues of the out-of-plane problem (S3).
    tilt_pair : tuple of complex
        The two eigenvalues of (S3) nearest +-i Omega (the neutral tilt of the plane).
    n_unstable_out_of_plane : int
        Eigenvalues of (S3) other than the tilt pair with Re lambda > ZERO_MODE_TOL.
    n : int
        Chebyshev degree used.
    L, omega : float
        The state's length and rotation rate.
    """

    eigenvalues: np.ndarray
    zero_mode: complex
    n_unstable: int
    n: int
    L: float
    omega: float
    out_of_plane: np.ndarray = None
    tilt_pair: tuple = ()
    n_unstable_out_of_plane: int = 0

    @property
    def stable(self) -> bool:
        """No unstable direction in or out of the plane (the neutral modes excluded)."""
        return self.n_unstable == 0 and self.n_unstable_out_of_plane == 0


def stability_operator(L, kappa, dkappa, ddkappa, Lam, dLam, n):
    """Matrices (A, B) of lambda B v = A v, v = (d_theta, d_Lambda) on n + 1 Chebyshev points
    (sigma from 0 to L), for a base state given by its values on those points (shape (n+1,)).
    Pure: the inputs are not modified."""
    L = _check_L(L)
    D1, _ = _cheb_on(L, n)
    D2 = D1 @ D1
    D3 = D2 @ D1
    D4 = D3 @ D1
    m = n + 1
    dg = np.diag
    I = np.eye(m)
    Z = np.zeros((m, m))
    # dG = 2 dLam' k + 2 Lam' dk + dLam k' + Lam dk' + 2 k k' dk + k^2 dk' - dk - dk''' (dk = D1 dth)
    Gth = 2 * dg(dLam) @ D1 + dg(Lam) @ D2 + 2 * dg(kappa * dkappa) @ D1 + dg(kappa**2) @ D2 - D1 - D4
    Glam = 2 * dg(kappa) @ D1 + dg(dkappa)
    # dH = dLam'' + 2 k' dk' + 2 k'' dk + 2 k dk'' - k^2 dLam - 2 Lam k dk
    Hth = 2 * dg(dkappa) @ D2 + 2 * dg(ddkappa) @ D1 + 2 * dg(kappa) @ D3 - 2 * dg(Lam * kappa) @ D1
    Hlam = D2 - dg(kappa**2)
    A = np.block([[Gth, Glam], [Hth, Hlam]])
    B = np.block([[I, Z], [Z, Z]])
    zero = np.zeros(m)
    eL = np.zeros(m)
    eL[n] = 1.0
    # sigma[0] = 0, sigma[n] = L; BCs replace the rows next to the ends
    rows = [(0, D1[0], zero), (1, D3[0], zero), (n, D1[n], zero), (n - 1, D2[n], zero),  # kappa(0) = kappa''(0) = 0, kappa(L) = kappa'(L) = 0
            (m, zero, D1[0]), (m + n, zero, eL)]  # d_Lambda'(0) = 0, d_Lambda(L) = 0
    for r, vth, vlam in rows:
        A[r] = np.concatenate([vth, vlam])
        B[r] = 0.0
    return A, B


def _leading(A, B, k):
    w = scipy.linalg.eig(A, B, right=False)
    with np.errstate(invalid="ignore"):
        w = w[np.isfinite(w) & (np.abs(w) < 1e5)]  # drop the BC rows' infinite and unresolved eigenvalues
    return w[np.argsort(-w.real)][:k]


def _leading_reduced(A, B, k):
    """The leading k finite eigenvalues of lambda B X = A X when B is a 0/1 diagonal selector
    (the 3-D operator: identity on the interior rows of (a, b), zero on the boundary rows and on
    the tension rows), by eliminating the algebraic unknowns: with D the rows/columns where B = 1
    and G the others, 0 = A_GD X_D + A_GG X_G gives the standard problem
    lambda X_D = (A_DD - A_DG A_GG^-1 A_GD) X_D, solved by LAPACK geev (with balancing).  The
    finite spectrum is that of the pencil (the Schur complement is exact); the size drops from
    3 (n + 1) to 2 (n + 1) - 8 and no infinite eigenvalues are computed: 7-10x faster than the QZ
    of :func:`_leading` at n = 138-160, equal to it within the rounding scatter (measured: 6e-8 at
    L = 10, n = 50; the well-conditioned modes at 128 links to 1e-6)."""
    d = np.diag(B).copy()
    if not (np.all((d == 0.0) | (d == 1.0)) and np.count_nonzero(B) == np.count_nonzero(d)):
        return _leading(A, B, k)  # not a selector: the general QZ
    D, G = np.flatnonzero(d), np.flatnonzero(d == 0.0)
    M = A[np.ix_(D, D)] - A[np.ix_(D, G)] @ np.linalg.solve(A[np.ix_(G, G)], A[np.ix_(G, D)])
    w = scipy.linalg.eigvals(M, overwrite_a=True, check_finite=False)
    with np.errstate(invalid="ignore"):
        w = w[np.isfinite(w) & (np.abs(w) < 1e5)]  # drop the unresolved top of the spectrum
    return w[np.argsort(-w.real)][:k]


def default_degree(L: float) -> int:
    """Chebyshev degree for a state of length L: 2.5 L + 40 clipped to [80, 160].  Longer
    states wind more and need more points; beyond ~200 the rounding of 4th-order collocation
    (~n^8 eps) spoils the leading eigenvalues (measured at L = 30, 60: n = 120-240 agree to
    ~3e-3, n = 320 does not)."""
    return int(min(160, max(80, 2.5 * L + 40)))


def planar_stability(result: RotatingResult, n: int | None = None, k: int = 6) -> PlanarStability:
    """In-plane linear stability of a converged planar rotating state.

    Parameters
    ----------
    result : RotatingResult
        Converged, model "planar" (h = 0).
    n : int, optional
        Chebyshev degree (>= 24); default :func:`default_degree` (L).
    k : int
        Number of leading eigenvalues returned.
    """
    if not isinstance(result, RotatingResult) or not result.ok or result.model != PLANAR:
        raise ValidationError("result", getattr(result, "status", result), "a converged planar RotatingResult")
    n = default_degree(result.L) if n is None else n
    # a dense generalised eigenproblem of size 2 (n + 1): n <= 400 (~2 s); beyond, the rounding
    # of 4th-order collocation (~n^8 eps) spoils the leading eigenvalues anyway (default_degree)
    n = integer("n", n, 24, 400)
    k = integer("k", k, 1, 2 * n)
    L = result.L
    _, sigma = _cheb_on(L, n)
    x = sigma / L
    y = result.state(x)
    dy = planar_rhs(x, y, result.omega, L) / L  # d/dsigma of (theta, kappa, N, Lambda, Ux, Uy)
    kappa, N, Lam = y[1], y[2], y[3]
    A, B = stability_operator(L, kappa, -N, -dy[2], Lam, dy[3], n)
    w = _leading(A, B, k)
    i0 = int(np.argmin(np.abs(w)))
    rest = np.delete(w, i0)
    # out of the plane, Eq. (S3): T'_s = Lambda - kappa^2, T'_s' = Lambda' - 2 kappa kappa'
    T = Lam - kappa**2
    dT = dy[3] + 2 * kappa * N
    Az, Bz = out_of_plane_operator(L, T, dT, n)
    wz = _leading(Az, Bz, k + 2)
    ip = int(np.argmin(np.abs(wz - 1j * abs(result.omega))))
    im = int(np.argmin(np.abs(wz + 1j * abs(result.omega))))
    restz = np.delete(wz, [ip, im]) if ip != im else np.delete(wz, ip)
    return PlanarStability(eigenvalues=w, zero_mode=complex(w[i0]), n_unstable=int(np.sum(rest.real > ZERO_MODE_TOL)),
                           n=n, L=L, omega=result.omega, out_of_plane=wz[:k],
                           tilt_pair=(complex(wz[ip]), complex(wz[im])),
                           n_unstable_out_of_plane=int(np.sum(restz.real > ZERO_MODE_TOL)))


def out_of_plane_operator(L, T, dT, n):
    """Matrices (A, B) of Eq. (S3), z_tau = -z'''' + T z'' + T' z' - z', with the hinge and
    free-end BCs, for the tension T and its derivative dT on the n + 1 Chebyshev points."""
    L = _check_L(L)
    D1, _ = _cheb_on(L, n)
    D2 = D1 @ D1
    D3 = D2 @ D1
    D4 = D2 @ D2
    A = -D4 + np.diag(T) @ D2 + np.diag(dT) @ D1 - D1
    B = np.eye(n + 1)
    e0 = np.zeros(n + 1)
    e0[0] = 1.0
    for r, v in ((0, e0), (1, D2[0]), (n, D2[n]), (n - 1, D3[n])):
        A[r] = v
        B[r] = 0.0
    return A, B


# ---------------------------------------------------------------------------------------------
# the rotating state in 3-D (any h): vector form with the tension as Lagrange multiplier


#: |lambda| of a symmetry mode (the rotation about k: lambda = 0; at h = 0 the tilts of the plane
#: of rotation: lambda = +-i Omega in the co-rotating frame) left by discretisation and by the
#: BVP state's own error (tol 1e-6 .. 1e-8).  Measured <= 3e-5 at n <= 160 away from onset
#: (docs/filament.md "Stability in 3-D"); eigenvalues other than the symmetry modes with
#: Re lambda > ZERO_MODE_TOL count as unstable.
SYMMETRY_TOL = 1e-3


@dataclass(frozen=True)
class RotatingStability:
    """Linear stability of a rotating (h = 0) or helical (0 < h < 1) state in 3-D (Eq. S4).

    Growth rates lambda are those of the co-rotating frame, in which the state is steady; a
    perturbation grows like exp(lambda tau) there.  The Floquet multipliers of the state seen
    as a relative equilibrium over one rotation period P' = 2 pi / |Omega| are exp(lambda P')
    (``multipliers``), which is what shooting on the chain gives (wavefamily.orbits.helical).

    Attributes
    ----------
    eigenvalues : numpy.ndarray, shape (k,), complex
        Leading eigenvalues, largest real part first, the symmetry modes included.
    symmetry_modes : numpy.ndarray, complex
        The eigenvalues identified with the symmetries: the rotation about k (nearest 0), and at
        h = 0 the two tilts of the plane of rotation (nearest +-i Omega).
    symmetry_error : float
        max |lambda_sym - exact| over the symmetry modes (0 and +-i Omega).
    nontrivial : numpy.ndarray, complex
        The other eigenvalues (largest real part first).
    leading : complex
        nontrivial[0]: the leading non-trivial growth rate (its real part decides stability).
    n_unstable : int
        Non-trivial eigenvalues with Re lambda > SYMMETRY_TOL.
    n : int
        Chebyshev degree used.
    L, h, omega, period : float
        The state's length, flow, rotation rate Omega and P' = 2 pi / |Omega|.
    lead_error : float
        Estimated error of Re ``leading``: max of |Re lambda_lead(n) - Re lambda_lead(n_check)|
        (the second computation at degree n_check with the normal frame turned) and the two
        symmetry errors; NaN if not estimated.
    n_check : int
        The second degree (0: not estimated).
    """

    eigenvalues: np.ndarray
    symmetry_modes: np.ndarray
    symmetry_error: float
    nontrivial: np.ndarray
    n_unstable: int
    n: int
    L: float
    h: float
    omega: float
    period: float
    lead_error: float = float("nan")
    n_check: int = 0

    @property
    def leading(self) -> complex:
        return complex(self.nontrivial[0]) if self.nontrivial.size else complex("nan")

    @property
    def stable(self) -> bool:
        """No non-trivial eigenvalue with Re lambda > SYMMETRY_TOL."""
        return self.n_unstable == 0

    @property
    def multipliers(self) -> np.ndarray:
        """exp(lambda P') of the non-trivial eigenvalues: the Floquet multipliers per rotation period."""
        return np.exp(self.nontrivial * self.period)

    def summary(self) -> dict:
        """JSON-able summary."""
        c = lambda z: [float(np.real(z)), float(np.imag(z))]
        return {"L": self.L, "h": self.h, "omega": self.omega, "period": self.period, "n": self.n,
                "leading": c(self.leading), "nontrivial": [c(z) for z in self.nontrivial],
                "symmetry_modes": [c(z) for z in self.symmetry_modes], "symmetry_error": self.symmetry_error,
                "n_unstable": self.n_unstable, "stable": self.stable,
                "lead_error": self.lead_error, "n_check": self.n_check,
                "mu_lead_period": float(abs(np.exp(self.leading * self.period)))}


def _frame_transport(result: RotatingResult):
    """(state, frame): the state on x = sigma/L in spatial form (callable, shape (12, len(x)))
    and the dense output of the parallel-transported normal vector e1(x) (shape (3, len(x))).

    The frame solves e1' = -(e1 . t') t from e1(0) perpendicular to t(0) (DOP853, rtol 1e-12, on
    the state's interpolant), so it is as smooth as t and spectral differentiation applies.  It
    does not depend on the Chebyshev degree: :func:`rotating_stability` solves it once and samples
    it at both degrees (the same numbers as two solves: the integration is deterministic)."""
    from scipy.integrate import solve_ivp

    from wavefamily.filament.rotating import planar_to_spatial

    L = result.L

    def state(xx):
        y = result.state(np.atleast_1d(np.asarray(xx, dtype=float)))
        return planar_to_spatial(y) if result.model == PLANAR else y

    y0 = state(0.0)[:, 0]
    t0 = y0[3:6] / np.linalg.norm(y0[3:6])
    a = np.array([0.0, 0.0, 1.0]) if abs(t0[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    e0 = a - (a @ t0) * t0
    e0 /= np.linalg.norm(e0)

    def rhs(xx, e):
        y = state(xx)[:, 0]
        # dt/dx = L m x t (Eq. R3); the cross product written out (np.cross's axis handling
        # cost ~20x the arithmetic on 3-vectors, and this runs ~1500 times per state)
        (m0, m1, m2), (t0_, t1_, t2_) = y[6:9], y[3:6]
        e_tp = L * (e[0] * (m1 * t2_ - m2 * t1_) + e[1] * (m2 * t0_ - m0 * t2_) + e[2] * (m0 * t1_ - m1 * t0_))
        return -e_tp * y[3:6]

    sol = solve_ivp(rhs, (0.0, 1.0), e0, method="DOP853", rtol=1e-12, atol=1e-13, dense_output=True)
    if not sol.success:  # pragma: no cover - a smooth linear ODE on a converged state
        raise ValidationError("result", result.status, "a state whose frame can be transported", sol.message)
    return state, sol.sol


def _base_3d(result: RotatingResult, n: int, transport=None):
    """t, e1, e2 (a parallel-transported normal frame) and T of a converged state on the n + 1
    Chebyshev points (shapes (3, n+1) and (n+1,)).  ``transport``: the state's
    :func:`_frame_transport` (default: solved here)."""
    state, frame = _frame_transport(result) if transport is None else transport
    _, sigma = _cheb_on(result.L, n)
    x = sigma / result.L
    y = state(x)
    t = y[3:6] / np.linalg.norm(y[3:6], axis=0)
    e1 = frame(x)
    e1 = e1 - np.sum(e1 * t, axis=0) * t  # re-orthonormalise (the transport keeps it to ~1e-12)
    e1 /= np.linalg.norm(e1, axis=0)
    e2 = np.cross(t, e1, axis=0)
    m, F = y[6:9], y[9:12]
    T = np.sum(F * t, axis=0) - np.sum(m * m, axis=0)
    return t, e1, e2, T


def operator_3d(L, t, e1, e2, T, omega, n):
    r"""Matrices (A, B) of the generalised eigenproblem lambda B X = A X of Eq. (S4) on the n + 1
    Chebyshev points (sigma from 0 to L), X = (a, b, q) of size 3 (n + 1).

    Eq. (S4) linearises u_tau = F' - u' + h k, F = -u''' + T' u', |u'| = 1 (Eq. dimensionless) in
    the frame rotating at Omega about k, about a steady state U (tangent t, tension T): the
    displacement v (v(0) = 0) and the tension perturbation q obey

        lambda v = R := -Omega k x v - v'''' + (T v')' + (q t)' - v',      t . v' = 0.

    The constraint is solved by writing the tangent perturbation w = v' = a e1 + b e2 in a normal
    frame (e1, e2) of t; then lambda w = R' has no integral of w left (k x v' = k x w):

        lambda a = e1 . R',  lambda b = e2 . R',  0 = t . R'  (the last: the tension equation),
        R' = -Omega k x w - w'''' + (T w')' + (T' w)' + (q t)'' - w',

    with the hinge e_j . w'(0) = 0 (zero moment) and R(0) = 0 (v_tau(0) = 0: 3 conditions), and
    the free end e_j . w'(L) = 0 (zero moment) and F(L) = -w''(L) + T(L) w(L) + q(L) t(L) = 0: 10
    conditions for two fourth-order fields (a, b) and one second-order one (q).  h only enters
    through the state.  Inputs t, e1, e2 of shape (3, n+1), T of shape (n+1,); pure."""
    L = _check_L(L)
    D1, _ = _cheb_on(L, n)
    D2 = D1 @ D1
    D3 = D2 @ D1
    D4 = D2 @ D2
    m = n + 1
    dg = np.diag
    I = np.eye(m)
    Zm = np.zeros((m, m))
    P = [np.hstack([dg(e1[i]), dg(e2[i]), Zm]) for i in range(3)]  # w_i = P_i X
    Qs = np.hstack([Zm, Zm, I])                                    # q = Qs X
    Lw = -D4 + D1 @ dg(T) @ D1 + D1 @ dg(D1 @ T) - D1              # w -> -w'''' + (T w')' + (T' w)' - w'
    Rp = [Lw @ P[i] + D2 @ dg(t[i]) @ Qs for i in range(3)]
    Rp[0] = Rp[0] + omega * P[1]   # -Omega k x w = Omega (w_y, -w_x, 0)
    Rp[1] = Rp[1] - omega * P[0]
    A = np.vstack([sum(dg(e[i]) @ Rp[i] for i in range(3)) for e in (e1, e2, t)])
    B = np.zeros_like(A)
    B[:2 * m, :2 * m] = np.eye(2 * m)
    # boundary rows (sigma[0] = 0, sigma[n] = L)
    R0 = [(-D3 + D1 @ dg(T) - I) @ P[i] + D1 @ dg(t[i]) @ Qs for i in range(3)]  # R at 0 (k x v(0) = 0)
    FL = [(-D2 + dg(T)) @ P[i] + dg(t[i]) @ Qs for i in range(3)]
    W1 = [D1 @ P[i] for i in range(3)]

    def proj(e, Ms, j):
        return sum(e[i, j] * Ms[i][j] for i in range(3))

    rows = [(0, proj(e1, W1, 0)), (1, proj(e1, R0, 0)), (n - 1, proj(e1, FL, n)), (n, proj(e1, W1, n)),
            (m, proj(e2, W1, 0)), (m + 1, proj(e2, R0, 0)), (m + n - 1, proj(e2, FL, n)), (m + n, proj(e2, W1, n)),
            (2 * m, proj(t, R0, 0)), (2 * m + n, proj(t, FL, n))]
    for r, v in rows:
        A[r] = v
        B[r] = 0.0
    return A, B


#: The frame rotation of the check computation of :func:`rotating_stability` (radians): the
#: normal frame (e1, e2) turned by a constant angle spans the same plane, so the spectrum is
#: mathematically unchanged while every rounding of the operator changes.
CHECK_ANGLE = 1.0


def check_degree(n: int) -> int:
    """The second Chebyshev degree of :func:`rotating_stability`'s error estimate: n + max(8, n // 8)
    (n = 138 -> 155; higher, so that the rounding, which grows with n, is not underestimated)."""
    return int(n + max(8, n // 8))


def _spectrum_3d(result: RotatingResult, n: int, k: int, angle: float = 0.0, transport=None):
    """(leading eigenvalues, symmetry-mode indices, symmetry error) of Eq. (S4) at degree n with
    the normal frame turned by ``angle`` (``transport``: the state's :func:`_frame_transport`)."""
    t, e1, e2, T = _base_3d(result, n, transport)
    if angle:
        c, s = np.cos(angle), np.sin(angle)
        e1, e2 = c * e1 + s * e2, -s * e1 + c * e2
    A, B = operator_3d(result.L, t, e1, e2, T, result.omega, n)
    w = _leading_reduced(A, B, k + 3)
    W = abs(result.omega)
    exact = [0.0] + ([1j * W, -1j * W] if result.h == 0.0 else [])
    left = list(range(w.size))
    picked, err = [], 0.0
    for e in exact:
        j = min(left, key=lambda i: abs(w[i] - e))
        err = max(err, abs(w[j] - e))
        picked.append(j)
        left.remove(j)
    return w, picked, left, float(err)


def rotating_stability(result: RotatingResult, n: int | None = None, k: int = 8, *,
                       estimate_error: bool = True, n_check: int | None = None) -> RotatingStability:
    """Linear stability in 3-D of a converged rotating (h = 0, planar or spatial form) or helical
    (0 < h < 1) state: the leading eigenvalues of Eq. (S4) (:func:`operator_3d`), in and out of
    the plane of rotation at once.

    The error of the leading growth rate is estimated, not assumed: the spectrum is computed a
    second time at the degree ``n_check`` (default :func:`check_degree` (n)) with the normal frame
    turned by CHECK_ANGLE (the same spectrum in exact arithmetic, every rounding changed), and
    ``lead_error`` = max(|Re lambda_lead(n) - Re lambda_lead(n_check)|, both symmetry errors).  It
    covers the discretisation, the rounding and the noise of the BVP state sampled at two sets of
    points, which the eigenvalues of a long filament amplify: at 128 links (L = 59.4) the
    eigenvalues near Re = -0.2 (the far-field circle's) have condition numbers 1e6-1e7, and at h = 0
    the leading one is among them (docs/filament.md, "Stability in 3-D: the error of the
    eigenvalues").

    Parameters
    ----------
    result : RotatingResult
        Converged (:func:`wavefamily.filament.rotating.rotating_filament`, a branch point).
    n : int, optional
        Chebyshev degree (24 .. 400); default :func:`default_degree` (L).  The eigenproblem is
        reduced to a standard one of size 2 (n + 1) - 8 (:func:`_leading_reduced`).
    k : int
        Number of leading eigenvalues kept (>= 4).
    estimate_error : bool
        Compute ``lead_error`` (a second eigenproblem; False: ``lead_error`` is NaN).
    n_check : int, optional
        The second degree (24 .. 400, != n).

    Returns
    -------
    RotatingStability
    """
    if not isinstance(result, RotatingResult) or not result.ok:
        raise ValidationError("result", getattr(result, "status", result), "a converged RotatingResult")
    n = default_degree(result.L) if n is None else n
    n = integer("n", n, 24, 400)
    k = integer("k", k, 4, 3 * n)
    estimate_error = boolean("estimate_error", estimate_error)
    nc = 0
    if estimate_error:
        nc = check_degree(n) if n_check is None else integer("n_check", n_check, 24, 400)
        if nc == n:
            raise ValidationError("n_check", n_check, f"a degree other than n = {n}")
    transport = _frame_transport(result)  # one frame transport for both degrees
    w, picked, left, err = _spectrum_3d(result, n, k, transport=transport)
    rest = w[left][:k]
    lead_error = float("nan")
    if estimate_error:
        w2, _, left2, err2 = _spectrum_3d(result, nc, k, CHECK_ANGLE, transport)
        rest2 = w2[left2]
        if rest.size and rest2.size:
            lead_error = max(abs(float(rest[0].real) - float(rest2[0].real)), err, err2)
    return RotatingStability(eigenvalues=w[:k], symmetry_modes=w[picked], symmetry_error=err, nontrivial=rest,
                             n_unstable=int(np.sum(rest.real > SYMMETRY_TOL)), n=n, L=result.L, h=result.h,
                             omega=result.omega, period=result.period, lead_error=lead_error,
                             n_check=nc)


def degree_3d(L: float) -> int:
    """Chebyshev degree of :func:`rotating_stability` for a state of length L: 2 L + 20 clipped
    to [40, 160].  Short states need few points and suffer from rounding at many (~(n^2/L)^4 eps:
    at L = 4, n = 40 gives the symmetry modes to 1e-8, n = 120 to 3e-3); long ones wind more
    (measured in docs/filament.md "Stability in 3-D")."""
    return int(min(160, max(40, 2 * float(L) + 20)))


def helix_end(L: float):
    """The h at which the helix of length L ends on the straight state: L_H(h) = L (brentq on
    onset_length, ~1e-5 in L); None if L_H(0.98) < L (the helix reaches beyond onset_length's
    range, h <= 0.98)."""
    from scipy.optimize import brentq

    from wavefamily.filament.onset import H_MAX_ONSET, onset_length

    L = _check_L(L)
    f = lambda h: onset_length(h)[0] - L
    if f(H_MAX_ONSET) < 0:
        return None
    if f(0.0) >= 0:
        return 0.0
    return float(brentq(f, 0.0, H_MAX_ONSET, xtol=1e-8))


def helical_stability(L: float, h_values, options=None, *, n: int | None = None, ds_max: float = 0.06,
                      max_seconds: float | None = None, progress=None) -> list:
    """The 3-D stability of the helical states of length L at the given h (continuation in h from
    the planar state, :func:`wavefamily.filament.continuation.helix_branch`, landing exactly on
    each h).

    Parameters
    ----------
    L : float
        Length (> L_c).
    h_values : sequence of float
        In [0, 1); values beyond the end of the helix (where L_H(h) = L, :func:`helix_end`) less
        2e-3 are skipped (the continuation would crawl into the end point).
    options : RotatingOptions, optional
        BVP tolerances (default tol 1e-6, the helical_branch figure's quick level).
    n : int, optional
        Chebyshev degree (default :func:`degree_3d` (L)).
    ds_max : float
        Largest continuation step.
    max_seconds : float, optional
        Wall-time budget of the continuation (SolverError with the branch attached when it runs out).

    Returns
    -------
    list of RotatingStability, by increasing h (one per h reached)
    """
    from wavefamily.errors import SolverError
    from wavefamily.filament.continuation import BranchOptions, _land, helix_branch, planar_at
    from wavefamily.filament.rotating import SPATIAL, RotatingOptions, RotatingStatus

    L = _check_L(L)
    hs = sorted(float(real("h_values", v, 0.0, 1.0, hi_open=True)) for v in h_values)
    if not hs:
        raise ValidationError("h_values", h_values, "a non-empty sequence in [0, 1)")
    o = options or RotatingOptions(tol=1e-6)
    n = degree_3d(L) if n is None else integer("n", n, 24, 400)
    base = planar_at(L, o, max_seconds=max_seconds, progress=progress)
    if not base.ok:
        raise SolverError(f"helical_stability(L={L}): the planar state: {base.status.message}", base)
    h_end = helix_end(L)
    h_top = min(0.999, max(hs) + 0.02) if h_end is None else min(max(hs) + 0.02, h_end - 2e-3)
    br = helix_branch(base, h_top, o,
                      BranchOptions(ds=min(0.03, ds_max), ds_max=ds_max, ds_min=1e-5, weight=1.0),
                      max_seconds=max_seconds, progress=progress)
    if br.status is RotatingStatus.BUDGET:
        raise SolverError(f"helical_stability(L={L}): {br.status.message}", br)
    pts = list(br.points)
    # keep the part of the branch that advances in h: near the end of the helix a corrector can
    # land on another solution and the branch turn back (measured at L = 4, h_top = 0.3629: after
    # h = 0.3628 the points ran back to 0.2235 .. 0.211 and ended STRAIGHT, on the branch-start
    # code as well), and a landing between points of the two parts refined to max_nodes
    k = 1
    while k < len(pts) and pts[k].h > pts[k - 1].h:
        k += 1
    pts = pts[:k]
    ph = np.array([p.h for p in pts])
    out = []
    for hv in hs:
        if hv > ph.max():
            break
        i = int(np.searchsorted(ph, hv))
        i = min(max(i, 1), len(pts) - 1)
        r = pts[i] if abs(ph[i] - hv) < 1e-12 else _land("h", pts[i - 1], pts[i], hv, SPATIAL, {"L": L}, o)
        if r.ok:
            out.append(rotating_stability(r, n=n))
    return out
