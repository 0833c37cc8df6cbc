"""Helical travelling waves: circular orbits of Eq. sphericalmotion (Sec. Circular Orbits).

The tangent runs round a horizontal circle of the unit sphere at height w_z = alpha
(Eq. alpha_constraint),

    w(xi) = (w_perp cos(Omega xi), w_perp sin(Omega xi), alpha),   w_perp = sqrt(1 - alpha^2)
                                                                   (Eq. w_perp_alpha),

with xi = sigma - tau.  The paper's v is |d w_perp / d xi| = Omega w_perp, which is also the
curvature |w'| of the centreline, so the radius of curvature is R_c = 1/v.  Integrating w
gives a helix of radius R = w_perp / Omega and axial advance alpha per unit arclength:

    R = (1 - alpha^2) / v                               (Eq. Ralpha_v)
    R = R_c (1 - alpha^2)                               (Sec. Comparison With Simulation)
    S = 2 pi R / sqrt(1 - alpha^2)                      (Eq. SRalpha, arclength of one turn)
    P' = S = 2 pi R / sqrt(1 - alpha^2)                 (Eq. Pdimensionless; wave speed is 1)
       = 2 pi R_c sqrt(1 - alpha^2)                     (Eq. PvsRc)
    P = 2 pi R nu / (f_k sqrt(1 - alpha^2))             (Eq. T_circle, R dimensional)
    pitch = alpha S                                     (axial rise per turn)

Eq. sphericalmotion, w'' - T' w = -g k, with constant T' then requires

    T' = -Omega^2 = -v^2 / (1 - alpha^2),    g = -Omega^2 alpha,  i.e.  g / v^2 = -alpha / (1 - alpha^2).

The paper prints g/v^2 = +alpha/(1 - alpha^2): with its own sign of g in Eq. sphericalmotion
(and in Eq. pendulum, where g > 0 makes theta = 0, w = -k, the stable bottom) a conical
pendulum hangs *below* the equator, so alpha > 0 needs g < 0.  See docs/errata.md;
tests/test_helix.py checks the residual of Eq. sphericalmotion with both signs.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, overload

if TYPE_CHECKING:  # type hints only
    from wavefamily._typing import ArrayLike, FloatOrArray, NDArray

import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "w_perp",
    "g_over_v2",
    "R_from_v",
    "S_from_R",
    "P_from_R",
    "R_from_Rc",
    "Rc_from_R",
    "helix_period",
    "helix_period_dimensional",
    "Helix",
]


def _real_array(name: str, value) -> np.ndarray:
    """value as a float array; strings (even numeric) and non-numbers raise ValueError naming it."""
    try:
        if np.asarray(value).dtype.kind in "US":  # numpy would parse "0.3"
            raise TypeError
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number or an array of them, got {value!r}") from None


def _check_alpha(alpha) -> np.ndarray:
    a = _real_array("alpha", alpha)
    if np.any(np.isnan(a)) or np.any(np.abs(a) >= 1.0):
        raise ValueError(f"alpha must lie in (-1, 1) (a helix needs w_perp = sqrt(1 - alpha^2) > 0), got {alpha!r}")
    return a


def _check_positive(name: str, value) -> np.ndarray:
    x = _real_array(name, value)
    if not np.all(np.isfinite(x)) or np.any(x <= 0):
        raise ValueError(f"{name} must be finite and > 0, got {value!r}")
    return x


def _out(x):
    x = np.asarray(x)
    return float(x) if x.ndim == 0 else x


def w_perp(alpha):
    """w_perp = sqrt(1 - alpha^2), Eq. w_perp_alpha; alpha in (-1, 1), any shape.

    Formed as sqrt((1 - alpha)(1 + alpha)) so that it keeps full relative accuracy as |alpha| -> 1.
    """
    a = _check_alpha(alpha)
    return _out(np.sqrt((1.0 - a) * (1.0 + a)))


def g_over_v2(alpha):
    """g / v^2 = -alpha / (1 - alpha^2) (the paper's text without the sign slip; see module docstring)."""
    a = _check_alpha(alpha)
    return _out(-a / ((1.0 - a) * (1.0 + a)))


def R_from_v(v, alpha):
    """Helix radius R = (1 - alpha^2) / v, Eq. Ralpha_v (v = |d w_perp / d xi| > 0)."""
    a = _check_alpha(alpha)
    return _out((1.0 - a) * (1.0 + a) / _check_positive("v", v))


def S_from_R(R, alpha):
    """Arclength of one turn S = 2 pi R / sqrt(1 - alpha^2), Eq. SRalpha."""
    return _out(2.0 * np.pi * _check_positive("R", R) / w_perp(alpha))


def P_from_R(R, alpha):
    """Dimensionless period P' = 2 pi R / sqrt(1 - alpha^2), Eq. Pdimensionless (equal to S: speed 1)."""
    return S_from_R(R, alpha)


def R_from_Rc(Rc, alpha):
    """Helix radius from the radius of curvature, R = R_c (1 - alpha^2)."""
    a = _check_alpha(alpha)
    return _out(_check_positive("Rc", Rc) * (1.0 - a) * (1.0 + a))


def Rc_from_R(R, alpha):
    """Radius of curvature from the helix radius, R_c = R / (1 - alpha^2)."""
    a = _check_alpha(alpha)
    return _out(_check_positive("R", R) / ((1.0 - a) * (1.0 + a)))


if TYPE_CHECKING:  # type hints only: a float for a float, an array for an array
    @overload
    def helix_period(Rc: float, alpha: float) -> float: ...

    @overload
    def helix_period(Rc: ArrayLike, alpha: ArrayLike) -> NDArray: ...


def helix_period(Rc: ArrayLike, alpha: ArrayLike) -> FloatOrArray:
    """Dimensionless period P' = 2 pi R_c' sqrt(1 - alpha^2), Eq. PvsRc.

    Parameters
    ----------
    Rc : float or array_like
        Radius of curvature R_c' = R_c / rho0 (> 0).
    alpha : float or array_like
        Drift alpha = h, in (-1, 1); broadcasts with ``Rc``.

    Returns
    -------
    float or numpy.ndarray
        P' = omega0 P.
    """
    return _out(2.0 * np.pi * _check_positive("Rc", Rc) * w_perp(alpha))


def helix_period_dimensional(R, alpha, f_k, nu):
    """Dimensional period P = 2 pi R nu / (f_k sqrt(1 - alpha^2)), Eq. T_circle (R dimensional)."""
    return _out(2.0 * np.pi * _check_positive("R", R) * _check_positive("nu", nu)
                / (_check_positive("f_k", f_k) * w_perp(alpha)))


@dataclass(frozen=True)
class Helix:
    """A helical travelling wave of drift alpha and radius of curvature Rc (dimensionless units).

    Build it from alpha and one scale with :meth:`from_scale` (R, Rc, v or g); the fields are the
    canonical pair.  Eq. sphericalmotion fixes everything else (module docstring).

    Attributes
    ----------
    alpha : float
        w_z = <w_z> = h, in (-1, 1).
    Rc : float
        Radius of curvature R_c' = 1/v (> 0).
    """

    alpha: float
    Rc: float

    def __post_init__(self):
        _check_alpha(self.alpha)
        _check_positive("Rc", self.Rc)
        object.__setattr__(self, "alpha", float(self.alpha))
        object.__setattr__(self, "Rc", float(self.Rc))

    @classmethod
    def from_scale(cls, alpha: float, *, R: float | None = None, Rc: float | None = None,
                   v: float | None = None, g: float | None = None) -> "Helix":
        """The helix with drift alpha and exactly one of R, Rc, v, g.

        ``g`` must have the sign of -alpha (g / v^2 = -alpha/(1 - alpha^2)); alpha = 0 does not
        determine the scale from g (g = 0 for every radius) and is rejected with ``g``.
        """
        given = {k: val for k, val in (("R", R), ("Rc", Rc), ("v", v), ("g", g)) if val is not None}
        if len(given) != 1:
            raise ValueError(f"give exactly one scale of R, Rc, v, g; got {sorted(given) or 'none'}")
        a = float(_check_alpha(alpha))
        (name, value), = given.items()
        if name == "R":
            return cls(a, float(Rc_from_R(value, a)))
        if name == "Rc":
            return cls(a, float(_check_positive("Rc", value)))
        if name == "v":
            return cls(a, 1.0 / float(_check_positive("v", value)))
        g_val = float(value)
        if not math.isfinite(g_val) or a == 0.0 or g_val == 0.0 or math.copysign(1.0, g_val) == math.copysign(1.0, a):
            raise ValueError(f"g = {value!r} with alpha = {a!r}: a helix needs g != 0 of the opposite sign to "
                             "alpha (g / v^2 = -alpha / (1 - alpha^2)), and alpha != 0")
        v2 = g_val / float(g_over_v2(a))
        return cls(a, 1.0 / math.sqrt(v2))

    # derived quantities -------------------------------------------------------------------
    @property
    def w_perp(self) -> float:
        return float(w_perp(self.alpha))

    @property
    def v(self) -> float:
        """|d w_perp / d xi| = curvature = 1/R_c."""
        return 1.0 / self.Rc

    @property
    def Omega(self) -> float:
        """Angular rate of w about k, per unit xi (Omega_p of the paper)."""
        return self.v / self.w_perp

    @property
    def R(self) -> float:
        """Helix radius R = R_c (1 - alpha^2)."""
        return float(R_from_Rc(self.Rc, self.alpha))

    @property
    def S(self) -> float:
        """Arclength of one turn, Eq. SRalpha."""
        return float(S_from_R(self.R, self.alpha))

    @property
    def P(self) -> float:
        """Dimensionless period P', Eq. PvsRc (= S)."""
        return float(helix_period(self.Rc, self.alpha))

    @property
    def pitch(self) -> float:
        """Axial rise per turn, alpha S (negative for alpha < 0)."""
        return self.alpha * self.S

    @property
    def g(self) -> float:
        """g of Eq. sphericalmotion: -v^2 alpha / (1 - alpha^2)."""
        return float(g_over_v2(self.alpha)) * self.v ** 2

    @property
    def tension(self) -> float:
        """Constant T' = g w_z - |w'|^2 = -v^2 / (1 - alpha^2)."""
        return -self.v ** 2 / self.w_perp ** 2

    def w(self, xi):
        """Tangent w(xi), shape (3, n) for ``xi`` of shape (n,)."""
        xi = np.asarray(xi, dtype=float)
        ph = self.Omega * xi
        return np.stack([self.w_perp * np.cos(ph), self.w_perp * np.sin(ph), np.full_like(ph, self.alpha)])

    def u_d(self, xi):
        """Drift-removed shape u_d(xi) = R (sin(Omega xi), -cos(Omega xi), 0), shape (3, n), xi = sigma - tau."""
        ph = self.Omega * np.asarray(xi, dtype=float)
        return np.stack([self.R * np.sin(ph), -self.R * np.cos(ph), np.zeros_like(ph)])

    def u(self, sigma, tau: float = 0.0):
        """Centreline u(sigma, tau) = u_d(sigma - tau) + alpha sigma k (Eq. travelling), shape (3, n).

        The axis of the helix is the z axis: u_d = R (sin(Omega xi), -cos(Omega xi), 0), the
        integral of w_perp with the constant chosen so that <u_d> = 0 (Eq. ud_constraint).
        """
        sigma = np.asarray(sigma, dtype=float)
        out = self.u_d(sigma - float(tau))
        out[2] += self.alpha * sigma
        return out
