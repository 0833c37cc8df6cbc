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

from wavefamily._validate import ValidationError, integer
from wavefamily.filament.onset import _check_L, _cheb_on
from wavefamily.filament.rotating import PLANAR, RotatingResult, planar_rhs

__all__ = ["PlanarStability", "default_degree", "out_of_plane_operator", "planar_stability", "stability_operator"]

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
