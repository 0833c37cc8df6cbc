"""The travelling-wave BVP: Eq. sphericalmotion over one period of xi, for solve_bvp.

Eq. sphericalmotion, ``w'' - T w = -g k`` with ``|w| = 1`` (w the tangent, T the tension,
primes d/dxi), is a particle on the unit sphere under gravity ``-g k``.  Dotting it with w
and using ``w.w' = 0``, ``w.w'' = -|w'|^2`` eliminates the tension:

    T = g w_z - |w'|^2                                        (on |w| = 1).

States (n = 9), shape (9, m): ``y = (w_x, w_y, w_z, v_x, v_y, v_z, q_x, q_y, q_z)`` with
``v = w'`` and the quadrature states ``q' = w``, ``q(0) = 0``, so that over the period
xi in [0, 1] ``q(1) = <w>`` (Eq. alpha_constraint: ``<w> = alpha k``).

Scale invariance (Sec. Scale Invariant Family): if w(xi) solves Eq. sphericalmotion with g,
then w(lambda xi) solves it with lambda^2 g and has the same <w>.  We therefore FIX the period
to 1 and let g carry the scale; E/g, alpha and L_z / sqrt|g| are scale-free, and the period
in natural units (|g| = 1) is sqrt|g|.

The right-hand side used (pure, vectorised) is

    w' = v,
    v' = T w - g k + beta v + gamma k x w,
    T  = (g w_z - |v|^2 - (beta + C1) (w.v) - C2 (|w|^2 - 1) / 2) / |w|^2,

which equals Eq. sphericalmotion on |w| = 1, w.v = 0 when beta = gamma = 0.  Why each term:

* The C1, C2 terms make a = |w|^2 - 1 obey ``a'' + C1 a' + C2 a = 0`` exactly, so the only
  PERIODIC a is a = 0: |w| = 1 is enforced by periodicity, without extra conditions and
  without the resonances of the plain Hill equation a'' = 2 T a.
* The orbit is conservative, so periodicity alone has redundant rows (energy E and angular
  momentum L_z are conserved) and the Jacobian of a plain periodic BVP is singular.  We
  UNFOLD: ``beta v`` gives dE/dxi = beta |v|^2 and ``gamma k x w`` gives
  dL_z/dxi = beta L_z + gamma (w_x^2 + w_y^2).  Over a closed orbit both integrate to zero,
  which forces beta = gamma = 0 (Gram matrix positive definite off the helix); the solver
  reports them and the tests check they come out ~0.
* One phase condition per continuous symmetry: the shift in xi, and the rotation about k.

Families and their conditions (all have periodicity, q(0) = 0 and one condition fixing the
family parameter lam, either alpha = q_z(1) or the energy ratio E/g at xi = 0):

========== ============================ ===================================== =========
family     unknown parameters p         extra conditions                      k (len p)
========== ============================ ===================================== =========
librating  (g, beta, lam)               w_y(0) = v_y(0) = 0 (x-z plane; these       3
rotating                                replace the redundant periodicity of
                                        w_y, v_y); phase (w x v)_y(0) = 0
                                        (turning point) for librating,
                                        v_z(0) = 0 (bottom) for rotating.
helix      (g, beta, lam)               phase w_y(0) = 0 (on a circle the          3
                                        shift and the rotation coincide: one
                                        condition)
pq         (g, beta, gamma, lam)        phases v_z(0) = 0 (height extremum)          4
                                        and w_y(0) = 0 (azimuth)
========== ============================ ===================================== =========

E = |v|^2 / 2 + g w_z is the energy of the particle (per unit mass, potential g w_z),
E/g = -1 at the bottom and +1 at the separatrix of the planar pendulum (theta measured from
-k, Eq. pendulum: w_z = -cos theta); L_z = w_x v_y - w_y v_x.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["C1", "C2", "FAMILIES", "PARAMETERS", "WaveFamily", "wave_rhs", "wave_jac", "wave_bc", "wave_bc_jac",
           "parse_family", "plane_rhs", "plane_jac", "plane_bc", "plane_embed", "PlaneSolution"]

# Damping of the off-sphere mode a = |w|^2 - 1 (a'' + C1 a' + C2 a = 0): a double root at
# -1, whose distance 1 from every 2 pi i j keeps the periodicity condition on a well
# conditioned; larger values only make the ODE stiffer for no gain.
C1 = 2.0
C2 = 1.0

FAMILIES = ("librating", "rotating", "helix", "pq")
PARAMETERS = ("alpha", "energy_ratio")


@dataclass(frozen=True)
class WaveFamily:
    """Which travelling waves: a planar branch, the helices or a (p, q) family.

    Attributes
    ----------
    kind : {"librating", "rotating", "helix", "pq"}
    p, q : int
        For ``kind == "pq"``: the orbit closes after q height oscillations and p turns
        about k (rotation number p/q per oscillation; the spherical pendulum has
        1/2 < p/q < 1), coprime.  Ignored (0) otherwise.
    """

    kind: str
    p: int = 0
    q: int = 0

    def __post_init__(self):
        if self.kind not in FAMILIES:
            raise ValueError(f"family must be one of {FAMILIES} or 'p/q', got {self.kind!r}")
        if self.kind == "pq":
            if not (isinstance(self.p, int) and isinstance(self.q, int) and self.p >= 1 and self.q >= 2):
                raise ValueError(f"(p, q) must be ints with p >= 1, q >= 2, got ({self.p!r}, {self.q!r})")
            if np.gcd(self.p, self.q) != 1:
                raise ValueError(f"p and q must be coprime, got ({self.p}, {self.q})")
            if not 0.5 < self.p / self.q < 1.0:
                raise ValueError(f"closed non-planar orbits of the spherical pendulum have 1/2 < p/q < 1 "
                                 f"(apsidal angle between pi/2 and pi); got p/q = {self.p}/{self.q}")

    @property
    def name(self) -> str:
        return f"{self.p}/{self.q}" if self.kind == "pq" else self.kind

    @property
    def unfold_Lz(self) -> bool:
        """Whether gamma (the L_z unfolding) is an unknown: only for (p, q)."""
        return self.kind == "pq"

    @property
    def nparams(self) -> int:
        return 4 if self.unfold_Lz else 3


def parse_family(family) -> WaveFamily:
    """``"librating" | "rotating" | "helix" | "p/q"`` (or a WaveFamily) -> WaveFamily."""
    if isinstance(family, WaveFamily):
        return family
    if not isinstance(family, str):
        raise TypeError(f"family must be a string or WaveFamily, got {type(family).__name__}")
    if "/" in family:
        try:
            p, q = (int(t) for t in family.split("/"))
        except ValueError:
            raise ValueError(f"a (p, q) family is written 'p/q' with integers, got {family!r}") from None
        return WaveFamily("pq", p, q)
    return WaveFamily(family)


def wave_rhs(x, y, p, unfold_Lz: bool):
    """Right-hand side of the unfolded, stabilised Eq. sphericalmotion (module docstring).

    Parameters
    ----------
    x : numpy.ndarray, shape (m,)
    y : numpy.ndarray, shape (9, m)
    p : numpy.ndarray, shape (3,) or (4,)
        (g, beta, lam) or (g, beta, gamma, lam); lam is not used by the ODE.
    unfold_Lz : bool
        Whether p[2] is gamma.

    Returns
    -------
    numpy.ndarray, shape (9, m)
    """
    w = y[0:3]
    v = y[3:6]
    g, beta = p[0], p[1]
    ww = np.sum(w * w, axis=0)
    vv = np.sum(v * v, axis=0)
    b = np.sum(w * v, axis=0)
    T = (g * w[2] - vv - (beta + C1) * b - 0.5 * C2 * (ww - 1.0)) / ww
    dv = T * w + beta * v
    dv[2] = dv[2] - g
    if unfold_Lz:
        gamma = p[2]
        dv[0] = dv[0] - gamma * w[1]
        dv[1] = dv[1] + gamma * w[0]
    return np.vstack([v, dv, w])


def wave_jac(x, y, p, unfold_Lz: bool):
    """Analytic ``fun_jac`` of :func:`wave_rhs` (Eq. sphericalmotion, unfolded and stabilised).

    With ``N = g w_z - |v|^2 - (beta + C1) w.v - C2 (|w|^2 - 1) / 2`` and ``T = N / |w|^2``:
    ``dT/dw = (g k - (beta + C1) v - C2 w - 2 T w) / |w|^2``, ``dT/dv = (-2 v - (beta + C1) w) / |w|^2``,
    ``dT/dg = w_z / |w|^2``, ``dT/dbeta = -w.v / |w|^2``; ``dv' = T w + beta v - g k (+ gamma k x w)``.

    Parameters
    ----------
    x : numpy.ndarray, shape (m,)
    y : numpy.ndarray, shape (9, m)
    p : numpy.ndarray, shape (3,) or (4,)
        (g, beta, lam) or (g, beta, gamma, lam).
    unfold_Lz : bool

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        df/dy shape (9, 9, m) and df/dp shape (9, k, m) (k = len(p); the lam column is 0).
    """
    w = y[0:3]
    v = y[3:6]
    g, beta = p[0], p[1]
    m = y.shape[1]
    ww = np.sum(w * w, axis=0)
    vv = np.sum(v * v, axis=0)
    b = np.sum(w * v, axis=0)
    c = beta + C1
    T = (g * w[2] - vv - c * b - 0.5 * C2 * (ww - 1.0)) / ww
    dTdw = (-c * v - C2 * w - 2.0 * T * w) / ww
    dTdw[2] += g / ww
    dTdv = (-2.0 * v - c * w) / ww
    J = np.zeros((9, 9, m))
    J[0:3, 3:6] = np.eye(3)[:, :, None]
    J[6:9, 0:3] = np.eye(3)[:, :, None]
    J[3:6, 0:3] = w[:, None, :] * dTdw[None, :, :]
    J[3:6, 3:6] = w[:, None, :] * dTdv[None, :, :]
    for i in range(3):
        J[3 + i, i] += T
        J[3 + i, 3 + i] += beta
    k = len(p)
    Jp = np.zeros((9, k, m))
    Jp[3:6, 0] = w * (w[2] / ww)
    Jp[5, 0] -= 1.0
    Jp[3:6, 1] = v - w * (b / ww)
    if unfold_Lz:
        gamma = p[2]
        J[3, 1] -= gamma
        J[4, 0] += gamma
        Jp[3, 2] = -w[1]
        Jp[4, 2] = w[0]
    return J, Jp


def wave_bc_jac(family: WaveFamily, parameter: str):
    """Analytic ``bc_jac(ya, yb, p)`` of :func:`wave_bc`: (dbc/dya (r, 9), dbc/dyb (r, 9),
    dbc/dp (r, k)) with r = 9 + k - 1 rows in the order of :func:`wave_bc`."""
    if parameter not in PARAMETERS:
        raise ValueError(f"parameter must be one of {PARAMETERS}, got {parameter!r}")
    kind = family.kind
    k = family.nparams

    def bc_jac(ya, yb, p):
        g, lam = p[0], p[-1]
        r = 9 + k - 1
        A = np.zeros((r, 9))
        B = np.zeros((r, 9))
        P = np.zeros((r, k))
        if kind in ("librating", "rotating"):
            idx = [0, 2, 3, 5]
        else:
            idx = list(range(6))
        row = 0
        for i in idx:
            A[row, i], B[row, i] = -1.0, 1.0
            row += 1
        for i in (6, 7, 8):
            A[row, i] = 1.0
            row += 1
        if kind in ("librating", "rotating"):
            A[row, 1] = 1.0
            A[row + 1, 4] = 1.0
            if kind == "librating":
                A[row + 2, 2], A[row + 2, 3] = ya[3], ya[2]
                A[row + 2, 0], A[row + 2, 5] = -ya[5], -ya[0]
            else:
                A[row + 2, 5] = 1.0
            row += 3
        elif kind == "helix":
            A[row, 1] = 1.0
            row += 1
        else:
            A[row, 5] = 1.0
            A[row + 1, 1] = 1.0
            row += 2
        if parameter == "alpha":
            B[row, 8] = 1.0
            P[row, k - 1] = -1.0
        else:
            A[row, 3:6] = ya[3:6]
            A[row, 2] = g
            P[row, 0] = ya[2] - lam
            P[row, k - 1] = -g
        return A, B, P

    return bc_jac


def wave_bc(family: WaveFamily, parameter: str):
    """The boundary conditions ``bc(ya, yb, p)`` (shape (9 + k - 1,)) of ``family`` with the
    family parameter ``lam = p[-1]`` being ``parameter`` ("alpha" or "energy_ratio")."""
    if parameter not in PARAMETERS:
        raise ValueError(f"parameter must be one of {PARAMETERS}, got {parameter!r}")
    kind = family.kind

    def bc(ya, yb, p):
        g, lam = p[0], p[-1]
        if parameter == "alpha":
            fix = yb[8] - lam
        else:
            # E - (E/g) g at xi = 0; E/g is scale-free, this form stays finite as g -> 0
            fix = 0.5 * (ya[3] ** 2 + ya[4] ** 2 + ya[5] ** 2) + g * (ya[2] - lam)
        if kind in ("librating", "rotating"):
            per = yb[[0, 2, 3, 5]] - ya[[0, 2, 3, 5]]
            phase = ya[2] * ya[3] - ya[0] * ya[5] if kind == "librating" else ya[5]
            extra = [ya[1], ya[4], phase]
        elif kind == "helix":
            per = yb[:6] - ya[:6]
            extra = [ya[1]]
        else:
            per = yb[:6] - ya[:6]
            extra = [ya[5], ya[1]]
        return np.concatenate([per, ya[6:9], extra, [fix]])

    return bc


# ---------------------------------------------------------------------------------------------
# the planar (pendulum) form of the same BVP
# ---------------------------------------------------------------------------------------------
#
# A planar wave lies in the x-z plane (w_y = w_y' = 0 is invariant), and on |w| = 1 it is
# w = (sin theta, 0, -cos theta) with theta from -k (Eq. pendulum: theta'' = -g sin theta).  The
# 9-state problem restricted to that plane is therefore the 4-state problem
#
#     y = (theta, theta', q_x, q_z),   theta'' = -g sin theta,   q_x' = sin theta,   q_z' = -cos theta,
#
# with parameters p = (g, lam) and conditions (n + k - 1 = 5):
#
#     librating: theta(1) = theta(0), theta'(0) = 0 (turning point: the phase), q(0) = 0, fix;
#     rotating:  theta(0) = 0 (bottom: the phase), theta(1) = theta(0) + 2 pi, q(0) = 0, fix;
#
# fix = q_z(1) - alpha or E - (E/g) g at xi = 0 with E = theta'^2 / 2 - g cos theta.  No
# unfolding is needed: with one degree of freedom the energy makes theta'(1) = +-theta'(0)
# automatic, so the periodicity of theta' is the one redundant row and is left out.  |w| = 1
# holds exactly.  It has 4 states instead of 9 and needs about half the nodes at the same tol
# (869 against 1869 at E/g = 3, tol 1e-8), so a solve is ~5-10x cheaper; it is the default for the
# planar families (WaveOptions.formulation, trace_alpha_branch) and the 9-state form stays
# available ("sphere") and tested against it.

PLANAR_N = 4


def planar_rhs(x, y, p):
    """Right-hand side of the planar form, y shape (4, m), p = (g, lam) -> shape (4, m)."""
    th = y[0]
    s, c = np.sin(th), np.cos(th)
    return np.vstack([y[1], -p[0] * s, s, -c])


def planar_jac(x, y, p):
    """Analytic ``fun_jac`` of :func:`planar_rhs`: (df/dy shape (4, 4, m), df/dp shape (4, 2, m))."""
    th = y[0]
    m = th.size
    s, c = np.sin(th), np.cos(th)
    J = np.zeros((4, 4, m))
    J[0, 1] = 1.0
    J[1, 0] = -p[0] * c
    J[2, 0] = c
    J[3, 0] = s
    Jp = np.zeros((4, 2, m))
    Jp[1, 0] = -s
    return J, Jp


def planar_bc(kind: str, parameter: str):
    """``(bc(ya, yb, p) -> shape (5,), bc_jac(ya, yb, p) -> (dya (5, 4), dyb (5, 4), dp (5, 2)))``
    of the planar form (see the comment above) with lam = p[1] being ``parameter``."""
    if kind not in ("librating", "rotating"):
        raise ValueError(f"the planar form has kinds 'librating' and 'rotating', got {kind!r}")
    if parameter not in PARAMETERS:
        raise ValueError(f"parameter must be one of {PARAMETERS}, got {parameter!r}")
    lib = kind == "librating"
    by_alpha = parameter == "alpha"
    two_pi = 2.0 * np.pi

    def bc(ya, yb, p):
        g, lam = p[0], p[1]
        if by_alpha:
            fix = yb[3] - lam
        else:
            fix = 0.5 * ya[1] ** 2 - g * (np.cos(ya[0]) + lam)
        if lib:
            return np.array([yb[0] - ya[0], ya[1], ya[2], ya[3], fix])
        return np.array([ya[0], yb[0] - ya[0] - two_pi, ya[2], ya[3], fix])

    def bc_jac(ya, yb, p):
        g, lam = p[0], p[1]
        A = np.zeros((5, 4))
        B = np.zeros((5, 4))
        P = np.zeros((5, 2))
        if lib:
            A[0, 0], B[0, 0] = -1.0, 1.0
            A[1, 1] = 1.0
        else:
            A[0, 0] = 1.0
            A[1, 0], B[1, 0] = -1.0, 1.0
        A[2, 2] = 1.0
        A[3, 3] = 1.0
        if by_alpha:
            B[4, 3] = 1.0
            P[4, 1] = -1.0
        else:
            A[4, 0] = g * np.sin(ya[0])
            A[4, 1] = ya[1]
            P[4, 0] = -(np.cos(ya[0]) + lam)
            P[4, 1] = -g
        return A, B, P

    return bc, bc_jac


def planar_embed(y):
    """Planar states (4, m) -> the 9 states (w, w', q) of :func:`wave_rhs`, shape (9, m)."""
    th, td = y[0], y[1]
    s, c = np.sin(th), np.cos(th)
    z = np.zeros_like(th)
    return np.vstack([s, z, -c, td * c, z, td * s, y[2], z, y[3]])


class PlanarSolution:
    """A planar-form interpolant seen as the 9-state one: ``sol(xi, nu=0)`` -> shape (9, len(xi))."""

    def __init__(self, sol):
        self._sol = sol

    def __call__(self, xi, nu=0):
        y = self._sol(xi)
        if nu == 0:
            return planar_embed(y)
        if nu != 1:
            raise ValueError("PlanarSolution gives nu = 0 or 1")
        dy = self._sol(xi, 1)
        th, td, tdd = y[0], y[1], dy[1]
        s, c = np.sin(th), np.cos(th)
        z = np.zeros_like(th)
        return np.vstack([td * c, z, td * s, tdd * c - td * td * s, z, tdd * s + td * td * c, s, z, -c])


# ---------------------------------------------------------------------------------------------
# the 9-state problem restricted to its invariant x-z plane (6 states)
# ---------------------------------------------------------------------------------------------
#
# A planar wave has w_y = v_y = q_y = 0 identically (the ODE keeps them 0 and the conditions
# w_y(0) = v_y(0) = q_y(0) = 0 of the planar families fix them).  Dropping those three states,
# and the three conditions that hold them at 0, leaves the same unfolded, stabilised
# Eq. sphericalmotion on y = (w_x, w_z, v_x, v_z, q_x, q_z) with the same parameters
# (g, beta, lam) and conditions (n + k - 1 = 8): periodicity of w_x, w_z, v_x, v_z, q(0) = 0, the
# phase and the family condition.  solve_bvp sees the same residuals (the dropped components'
# residuals are exactly 0 in the 9-state form, and its rms residual sums over components), so
# it picks the same meshes and returns the same solution to rounding, at the cost of a
# 6 n-row instead of a 9 n-row collocation system (its sparse LU is most of a solve).

PLANE_STATES = (0, 2, 3, 5, 6, 8)       # the 9-state rows kept
_PLANE_BC_ROWS = (0, 1, 2, 3, 4, 6, 9, 10)  # wave_bc rows kept (q_y(0), w_y(0), v_y(0) dropped)


def plane_embed(y6):
    """Plane states (6, m) or (6,) -> the 9 states of :func:`wave_rhs` (zeros in the y rows)."""
    y6 = np.asarray(y6)
    y9 = np.zeros((9,) + y6.shape[1:], dtype=y6.dtype)
    y9[list(PLANE_STATES)] = y6
    return y9


def plane_rhs(x, y, p):
    """Right-hand side of the plane form, y shape (6, m), p = (g, beta, lam) -> shape (6, m)."""
    return wave_rhs(x, plane_embed(y), p, False)[list(PLANE_STATES)]


def plane_jac(x, y, p):
    """Analytic ``fun_jac`` of :func:`plane_rhs`: (df/dy (6, 6, m), df/dp (6, 3, m))."""
    J, Jp = wave_jac(x, plane_embed(y), p, False)
    rows = list(PLANE_STATES)
    return J[rows][:, rows], Jp[rows]


def plane_bc(kind: str, parameter: str):
    """``(bc(ya, yb, p) -> (8,), bc_jac(ya, yb, p) -> (dya (8, 6), dyb (8, 6), dp (8, 3)))`` of the
    plane form of the planar family ``kind`` with lam = p[2] being ``parameter``."""
    if kind not in ("librating", "rotating"):
        raise ValueError(f"the plane form has kinds 'librating' and 'rotating', got {kind!r}")
    fam = WaveFamily(kind)
    bc9, bcj9 = wave_bc(fam, parameter), wave_bc_jac(fam, parameter)
    rows, cols = list(_PLANE_BC_ROWS), list(PLANE_STATES)

    def bc(ya, yb, p):
        return bc9(plane_embed(ya), plane_embed(yb), p)[rows]

    def bc_jac(ya, yb, p):
        A, B, P = bcj9(plane_embed(ya), plane_embed(yb), p)
        return A[rows][:, cols], B[rows][:, cols], P[rows]

    return bc, bc_jac


class PlaneSolution:
    """A plane-form interpolant seen as the 9-state one: ``sol(xi, nu=0)`` -> shape (9, len(xi))."""

    def __init__(self, sol):
        self._sol = sol

    def __call__(self, xi, nu=0):
        return plane_embed(self._sol(xi, nu))
