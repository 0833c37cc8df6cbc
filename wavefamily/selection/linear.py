"""The linearisation of the rotating filament about the rotating circle (h = 0), in closed form.

Far from both ends a long rotating filament (Eq. R2, docs/filament.md) lies on a circle of radius
R centred on the rotation axis and traversed at unit speed, with Omega R = 1 (the Sec. Circular
Orbits state with alpha = 0; for Omega > 0, the sense of wavefamily.filament.rotating_filament, the
circle is traversed clockwise).  Eq. R2 is autonomous in sigma and invariant under rotations about
k, so with the polar form U = r (cos psi, sin psi) and chi = theta - psi (the angle of the tangent
to the radius) the five quantities

    z = (r, chi, kappa, N, Lambda)                                                        (S1)

obey a closed system (``reduced_rhs``; psi' = sin(chi)/r decouples):

    r' = cos chi,   chi' = kappa - sin(chi)/r,   kappa' = -N,
    N' = Omega r cos chi - Lambda kappa,   Lambda' = Omega r sin chi + 1 + N kappa.

The circle is its fixed point z* = (R, -pi/2, -1/R, 0, 0) with Omega = 1/R (no other fixed point
has r > 0: Lambda = N = 0 and cos chi = 0 are forced).  The Jacobian at z* is

        [  0     1     0     0     0  ]
        [-1/R^2  0     1     0     0  ]
    J = [  0     0     0    -1     0  ]                                                   (S2)
        [  0     1     0     0    1/R ]
        [-1/R    0     0   -1/R    0  ]

and its characteristic polynomial (sympy-checked, wavefamily.symbolic) factorises: with q = R mu,

    det(mu - J) = mu^5 + 2 mu^3/R^2 + mu^2 + mu/R^4 - 1/R^2
                = R^-5 [ q (1 + q^2)^2 + R^3 (q^2 - 1) ],                                  (S3)

i.e. the spatial eigenvalues mu (perturbations ~ exp(mu sigma)) are q/R with

    beta q (1 + q^2)^2 = 1 - q^2,     beta = R^-3 (Eq. R).                                 (S4)

For the selected R = 2.7233 (beta = 0.0495): mu = 0.4517 +- 0.9781 i, 0.3376 (growing towards
larger sigma) and -0.4183, -0.8227 (decaying).  For beta -> 0: q -> +-1 (mu = +-1/R) and
q^3 -> -1/beta (mu^3 = -1, the bending modes of the unit-drag filament).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from wavefamily._validate import real

__all__ = ["reduced_rhs", "far_field_matrix", "characteristic_coefficients", "spatial_eigenvalues",
           "FarField", "far_field", "left_eigenvector", "reduced_state", "circle_state"]


def reduced_rhs(z, omega):
    """Right side of the rotation-reduced planar system (S1): z = (r, chi, kappa, N, Lambda),
    shape (5,) or (5, m) -> same shape."""
    r, chi, k, N, Lam = z
    c, s = np.cos(chi), np.sin(chi)
    return np.array([c, k - s / r, -N, omega * r * c - Lam * k, omega * r * s + 1.0 + N * k])


def circle_state(R):
    """The fixed point z* of (S1) for the circle of radius R (Omega = 1/R), shape (5,)."""
    R = real("R", R, 0.0, lo_open=True)
    return np.array([R, -math.pi / 2, -1.0 / R, 0.0, 0.0])


def far_field_matrix(R):
    """The Jacobian (S2) of (S1) at the circle of radius R (Omega = 1/R), shape (5, 5)."""
    R = real("R", R, 0.0, lo_open=True)
    return np.array([
        [0.0, 1.0, 0.0, 0.0, 0.0],
        [-1.0 / R**2, 0.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, 0.0, -1.0, 0.0],
        [0.0, 1.0, 0.0, 0.0, 1.0 / R],
        [-1.0 / R, 0.0, 0.0, -1.0 / R, 0.0],
    ])


def characteristic_coefficients(R):
    """Coefficients (highest power first) of det(mu - J) = mu^5 + 2 mu^3/R^2 + mu^2 + mu/R^4 - 1/R^2
    (Eq. S3), shape (6,)."""
    R = real("R", R, 0.0, lo_open=True)
    return np.array([1.0, 0.0, 2.0 / R**2, 1.0, 1.0 / R**4, -1.0 / R**2])


def spatial_eigenvalues(R):
    """The five spatial eigenvalues mu = q/R of the circle of radius R, roots of (S4),
    sorted by real part (complex, shape (5,)); each root polished by Newton on (S3)."""
    c = characteristic_coefficients(R)
    mu = np.roots(c).astype(complex)
    dc = np.polyder(c)
    for _ in range(3):
        mu = mu - np.polyval(c, mu) / np.polyval(dc, mu)
    return mu[np.lexsort((mu.imag, mu.real))]


@dataclass(frozen=True)
class FarField:
    """The spectral split of the far field (the rotating circle of radius R).

    Attributes
    ----------
    R, omega : float
        Circle radius and rotation rate 1/R.
    mu : numpy.ndarray, shape (5,), complex
        Spatial eigenvalues, sorted by real part.
    V : numpy.ndarray, shape (5, 5), complex
        Right eigenvectors (columns), J V = V diag(mu).
    W : numpy.ndarray, shape (5, 5), complex
        Left eigenvectors (rows, closed form ``left_eigenvector``) scaled so that W V = I: the
        modal amplitudes of a perturbation dz are W dz.
    stable_rows, unstable_rows : numpy.ndarray, shape (n_s, 5), (n_u, 5), real
        Real projectors: ``unstable_rows @ dz = 0`` says that dz has no growing component (the
        far-field condition of the tether problem, sigma -> +inf), ``stable_rows @ dz = 0`` that it
        has no decaying one (the free-end problem, sigma -> -inf).  A complex pair contributes
        the real and imaginary parts of one left eigenvector.
    """

    R: float
    omega: float
    mu: np.ndarray
    V: np.ndarray
    W: np.ndarray
    stable_rows: np.ndarray
    unstable_rows: np.ndarray

    @property
    def n_stable(self) -> int:
        return int(np.sum(self.mu.real < 0))

    @property
    def n_unstable(self) -> int:
        return int(np.sum(self.mu.real > 0))


def left_eigenvector(mu, R):
    """The left eigenvector w of (S2) for the eigenvalue mu (w J = mu w), in closed form with
    w_5 = 1:  w = (-(R mu^4 + mu^2/R + R mu), -(R mu^3 + mu/R), -(R mu^2 + 1/R), R mu, 1).

    (Solving w J = mu w column by column from the last gives w_4..w_1; the first column then
    holds exactly when mu solves (S3).)  Smooth in R, so projectors built from it do not jump
    when R changes inside a Newton iteration.  Shape (5,) (complex for complex mu)."""
    mu = complex(mu)
    return np.array([-(R * mu**4 + mu**2 / R + R * mu), -(R * mu**3 + mu / R), -(R * mu**2 + 1.0 / R),
                     R * mu, 1.0])


def _real_rows(mu, R, mask):
    rows = []
    for j in np.flatnonzero(mask):
        if mu[j].imag < -1e-12:
            continue  # its conjugate partner (Im > 0) gives the same two real rows
        w = left_eigenvector(mu[j], R)
        rows += [w.real, w.imag] if mu[j].imag > 1e-12 else [w.real]
    return np.array(rows).reshape(-1, 5)


def far_field(R) -> FarField:
    """Eigenvalues, eigenvectors and the stable/unstable projectors of (S2) at radius R."""
    J = far_field_matrix(R)
    mu_sorted = spatial_eigenvalues(R)
    lam, V = np.linalg.eig(J)
    # order the numerical eigenvectors like the polished roots of (S3)
    order = [int(np.argmin(np.abs(lam - m))) for m in mu_sorted]
    V = V[:, order]
    W = np.array([left_eigenvector(m, R) for m in mu_sorted])
    W = W / np.einsum("ij,ji->i", W, V)[:, None]          # biorthonormal: W V = I
    if np.any(np.abs(mu_sorted.real) < 1e-12):
        raise ValueError(f"R = {R!r}: a spatial eigenvalue lies on the imaginary axis (no hyperbolic split)")
    return FarField(R=float(R), omega=1.0 / float(R), mu=mu_sorted, V=V, W=W,
                    stable_rows=_real_rows(mu_sorted, float(R), mu_sorted.real < 0),
                    unstable_rows=_real_rows(mu_sorted, float(R), mu_sorted.real > 0))


def reduced_state(y):
    """The reduced variables (S1) from the planar state y = (theta, kappa, N, Lambda, Ux, Uy) of
    Eq. R2, shape (6, m) -> (5, m); chi in (-pi, pi] (the circle has chi = -pi/2)."""
    th, k, N, Lam, ux, uy = y
    r = np.hypot(ux, uy)
    c, s = np.cos(th), np.sin(th)
    cos_chi = (ux * c + uy * s) / r          # U.t / r
    sin_chi = (ux * s - uy * c) / r          # (k x U).t / r
    return np.array([r, np.arctan2(sin_chi, cos_chi), k, N, Lam])
