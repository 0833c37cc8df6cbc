"""How R(L) approaches R_inf: the exponents predicted by the far-field spectrum, and a guess-free
exponential fit (matrix pencil) to check them on the finite filament's branch.

Asymptotics (docs/selection.md).  A long filament is the circle with two end tails: the tether
tail, a combination of the decaying modes exp(mu_s sigma) (mu_s = -0.418, -0.823 at R_inf), and
the free-end tail, a combination of the growing modes exp(mu_u (sigma - L)) (mu_u = 0.338,
0.452 +- 0.978 i).  Only the tether problem fixes R (wavefamily.selection.halfline), and at first
order it feels the far end only through the growing-mode amplitudes that the free-end tail has
left at the tether, ~exp(-mu_u L).  Hence

    P'(L) - P'_inf ~ a exp(-mu_r L) + exp(-Re mu_c L) [b cos(Im mu_c L) + c sin(Im mu_c L)]  (A1)

with mu_r = 0.33756 (real) and mu_c = 0.45173 + 0.97807 i; the tether tail acts on R only at
second order (its decaying modes reach the free end, which adapts, and come back as growing
modes: exp(-(mu_u - mu_s) L)).  The curvature at the midpoint sees both tails at distance L/2,

    Rc_mid(L) - R_inf ~ sum over all five modes of  A_j exp(-|mu_j| L / 2)   (+ (A1)/(2 pi)),  (A2)

so its slowest terms are exp(-0.169 L) (free end, real), exp(-0.209 L) (tether, real) and the
oscillation exp(-0.226 L) cos(0.489 L + phi) (free end, complex pair): the "damped oscillation"
of Rc_mid about R_inf has the decay rate Re(mu_c)/2 and the wavenumber Im(mu_c)/2, and P'
converges twice as fast in the exponent as the local Rc_mid.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wavefamily._validate import array_real, integer, real
from wavefamily.selection.linear import spatial_eigenvalues

__all__ = ["ApproachExponents", "approach_exponents", "matrix_pencil", "matched_radius"]


@dataclass(frozen=True)
class ApproachExponents:
    """Predicted decay exponents (per unit L) of the approach to the infinite-filament limit.

    Attributes
    ----------
    R : float
        Far-field radius used.
    period : numpy.ndarray, shape (3,), complex
        Exponents nu of P'(L) - P'_inf ~ sum c exp(nu L), Eq. (A1): -mu_r, -mu_c, -conj(mu_c).
    Rc_mid : numpy.ndarray, shape (5,), complex
        Exponents of the midpoint terms of Eq. (A2): -|mu_j|/2 for the five modes (the growing
        modes as seen from the free end, the decaying ones from the tether), sorted by real part
        (slowest last).
    """

    R: float
    period: np.ndarray
    Rc_mid: np.ndarray

    @property
    def kappa(self) -> float:
        """Decay rate of the oscillation of P'(L): Re(mu_c)."""
        return float(-self.period[1].real)

    @property
    def k(self) -> float:
        """Wavenumber (in L) of the oscillation of P'(L): Im(mu_c)."""
        return float(abs(self.period[1].imag))


def approach_exponents(R) -> ApproachExponents:
    """The exponents of Eqs. (A1), (A2) from the spatial eigenvalues at R (e.g. R_inf)."""
    mu = spatial_eigenvalues(R)
    up = mu[mu.real > 0]
    real_u = up[np.abs(up.imag) < 1e-12]
    pair = up[up.imag > 1e-12]
    if real_u.size != 1 or pair.size != 1:
        raise ValueError(f"R = {R!r}: expected one real and one complex pair of growing modes, got {up}")
    period = np.array([-real_u[0], -pair[0], -np.conj(pair[0])])
    mid = np.where(mu.real > 0, -mu / 2, mu / 2)
    mid = mid[np.lexsort((mid.imag, mid.real))]
    return ApproachExponents(R=float(R), period=period, Rc_mid=mid)


def matrix_pencil(y, n_modes: int, dL: float):
    """Exponents nu and amplitudes c of y_n = sum_j c_j exp(nu_j n dL) from uniform samples, by
    the matrix-pencil method (Hua & Sarkar 1990): the SVD of the Hankel matrix of the samples is
    truncated to n_modes, and the nu_j are the logs of the eigenvalues of the shifted pencil.
    Needs no starting values (a constant limit is the mode nu = 0).

    Parameters
    ----------
    y : array, shape (n,)
        Samples at L_0 + n dL.
    n_modes : int
        Number of exponentials (include 1 for a nonzero limit).
    dL : float
        Sample spacing.

    Returns
    -------
    nu : numpy.ndarray, shape (n_modes,), complex, sorted by real part
    c : numpy.ndarray, shape (n_modes,), complex (amplitudes at the first sample)
    sv : numpy.ndarray (the leading n_modes + 3 singular values: the gap after n_modes says how
        many exponentials the data hold)
    """
    y = array_real("y", y)
    n_modes = integer("n_modes", n_modes, 1, max(1, y.size // 3))
    dL = real("dL", dL, 0.0, lo_open=True)
    n = y.size
    p = n // 2
    H = np.array([y[i:i + p + 1] for i in range(n - p)])
    _, sv, Vh = np.linalg.svd(H, full_matrices=False)
    V = Vh[:n_modes].conj().T
    z = np.linalg.eigvals(np.linalg.pinv(V[:-1]) @ V[1:]).astype(complex)
    nu = np.log(z) / dL
    order = np.lexsort((nu.imag, nu.real))
    nu, z = nu[order], z[order]
    A = np.vander(z, n, increasing=True).T  # A[n, j] = z_j^n
    c = np.linalg.lstsq(A, y.astype(complex), rcond=None)[0]
    return nu, c, sv[: n_modes + 3]


def matched_radius(L, free, tether=None, options=None):
    """R(L) of a filament of finite length L predicted by matching the two half-line problems at
    sigma = L/2: the tether problem on [0, L/2] whose growing-mode components at L/2 are those of
    the free-end tail ``free`` (a free_end_problem solution at R_inf, S >= L/2) at sigma - L = -L/2,
    instead of 0.  First order in the free-end tail: it predicts P'(L)/2 pi - R_inf, with an
    error ~exp(-0.21 L) relative (the neglected products of the two tails).

    Parameters
    ----------
    L : float
        Filament length (10 <= L <= 2 free.S).
    free : HalfLineResult
        Converged free-end solution.
    tether : HalfLineResult, optional
        Start for the tether solve (default: the homogeneous tether problem on [0, L/2]).

    Returns
    -------
    HalfLineResult of the matched tether problem (its R is the prediction).
    """
    from wavefamily.selection.halfline import tether_problem
    from wavefamily.selection.linear import circle_state, far_field, reduced_state

    L = real("L", L, 10.0, 2 * free.S)
    if not free.ok or free.problem != "free end":
        raise ValueError("free must be a converged free_end_problem result")
    S = L / 2
    z_free = reduced_state(free.state(np.array([-S])))[:, 0]

    def values(R):
        # the free tail's growing components, taken about the tether's circle z*(R): the
        # difference z*(R_inf) - z*(R) is O(dR) and belongs to the circle, not to the tail
        return far_field(R).unstable_rows @ (z_free - circle_state(free.R))

    start = tether if tether is not None else tether_problem(S, options=options)
    return tether_problem(S, guess=start, options=options, far_values=values)
