"""The bead chain: discrete forces of Eq. microtubule, composed from the terms a scene names.

The filament is N links of length b between beads r_0 .. r_N; bead 0 is tethered at the origin
(freely hinged), bead N is free.  The state is the array ``r`` of shape (N, d) holding beads
1..N (bead 0 is always the origin); d = 2 (planar: coordinates (x, z), the x-z plane) or 3
(x, y, z).  The flow is along the last coordinate (k), the wall normal is the first (i).

Discretisation of Eq. microtubule, nu r_t = -C r_ssss + (T r_s)_s - f_k r_s + nu v_s k:

* Drag.  Bead j carries the drag of the filament length it represents, w_j = nu b for
  1 <= j < N and w_N = nu b / 2 (lumped, trapezoidal; ``end_drag="half"``, the default) or
  w_N = nu b (``end_drag="full"``, every bead alike), so that every force below is a force
  per bead and the velocity is force / w_j.
* Bending (:class:`Bending`).  The discrete energy
  U = (C / (2 b^3)) sum_{j=1}^{N-1} |r_{j+1} - 2 r_j + r_{j-1}|^2, which is the trapezoidal
  form of (C/2) int |r_ss|^2 ds and, on the constraint |r_{j+1} - r_j| = b, equals
  (C/b) sum (1 - t_j . t_{j+1}) up to terms that depend on link lengths only (those have
  gradients along the links and are absorbed by the tensions).  Its force -dU/dr = -K r is
  *linear* with a constant symmetric pentadiagonal K (free-end conditions come out of the
  energy).  Interior rows reproduce -C r_ssss b.
* Motor (:class:`Motor`).  The force -f_k b t_i on link i is shared half-and-half by its two
  beads: F_j = -(f_k/2)(r_{j+1} - r_{j-1}) (interior), F_N = -(f_k/2)(r_N - r_{N-1}), i.e.
  -f_k r_s b with centred differences; also linear.
* Flow (:class:`Flow`).  nu v_s k per length -> w_j v_s k per bead: every bead is advected with
  velocity v_s k.
* Wall (:class:`Wall`, Eq. wallforce).  f_w = A (x/l)^2 / (x/l + 1)^2 i on every bead with
  -l < x < 0, zero for x >= 0, singular at x = -l.  The paper prints x^2/(x+1)^2 with no
  units; we read it in the simulation's own units (A = 1 force unit per bead, l = 1 length
  unit = one link at the paper's b = 1), see docs/chain.md.
* Tension.  Lagrange multipliers lam_i of the constraints |d_i|^2 = b^2 (d_i = r_{i+1} - r_i)
  act on the beads as lam_i d_i - lam_{i-1} d_{i-1} (so T_i = lam_i b).  For the explicit
  schemes they are fixed by the velocity-level constraint
  d_i . (v_{i+1} - v_i) = -kappa (|d_i|^2 - b^2) / 2, a tridiagonal solve, where the
  Baumgarte term (rate kappa) makes the constraint manifold attracting so that link-length
  drift decays instead of accumulating.  The implicit schemes instead project each step
  exactly onto the constraints (:meth:`ChainModel.project`).

Dimensionless units (Eqs. rescale, scaling; ``wavefamily.units``): rho0 = (C/f_k)^(1/3),
omega0 = f_k/(nu rho0), h = nu v_s/f_k, L' = N b / rho0, R_c' = R_c / rho0, P' = omega0 P.
As b -> 0 at fixed N b the chain tends to Eq. microtubule (refinement study in docs/chain.md).

Every kernel is a pure function of (model, state): inputs are never modified.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import lapack

__all__ = [
    "Bending",
    "Motor",
    "Flow",
    "Wall",
    "ChainModel",
    "build_model",
    "RK4_REAL_STABILITY",
]

# RK4's stability region meets the negative real axis at -2.7853 (root of
# 1 + z + z^2/2 + z^3/6 + z^4/24 = 1 with z < 0); see tests/test_chain_model.py.
RK4_REAL_STABILITY = 2.785293563405282


END_DRAGS = ("half", "full")


def _drag_weights(N: int, b: float, nu: float, end_drag: str = "half") -> np.ndarray:
    """Drag per bead, shape (N,): nu b, and at the free end nu b / 2 ("half": the bead stands for
    half a link, the trapezoidal lumping) or nu b ("full").  The paper does not say which."""
    if end_drag not in END_DRAGS:
        raise ValueError(f"end_drag must be one of {END_DRAGS}, got {end_drag!r}")
    w = np.full(N, nu * b)
    if end_drag == "half":
        w[-1] = 0.5 * nu * b
    return w


@dataclass(frozen=True)
class Bending:
    """Bending force -K r from the discrete energy (C / (2 b^3)) sum |r_{j+1} - 2 r_j + r_{j-1}|^2.

    K is symmetric positive semi-definite pentadiagonal (beads 1..N, bead 0 fixed) and is stored
    by its three distinct diagonals only (O(N) memory, whatever N): ``bands[k]`` is diagonal k,
    k = 0, 1, 2, of length N - k.  :attr:`K` builds the dense matrix on demand (tests, small N).

    Attributes
    ----------
    bands : tuple of three ndarrays, shapes (N,), (N-1,), (N-2,)
    """

    bands: tuple
    C: float
    b: float
    linear = True

    @staticmethod
    def build(N: int, b: float, C: float) -> "Bending":
        # K = (C/b^3) D^T D with D the second differences r_{j+1} - 2 r_j + r_{j-1}, j = 1..N-1,
        # over beads 0..N with bead 0's column dropped.  Row j of D touches beads j-1, j, j+1 with
        # weights (1, -2, 1); it adds w_p w_q to K[p-1, q-1] for the beads p, q >= 1 it touches.
        k = [np.zeros(N), np.zeros(max(N - 1, 0)), np.zeros(max(N - 2, 0))]
        wts = (1.0, -2.0, 1.0)
        j = np.arange(1, N)
        for a in range(3):  # vectorised over the rows j of D: O(N) setup, once per model
            p = j - 1 + a  # bead index of the a-th entry of row j
            keep = p >= 1  # bead 0 (the tether) is not a state variable
            for c in range(a, 3):
                np.add.at(k[c - a], p[keep] - 1, wts[a] * wts[c])
        scale = C / b**3
        bands = tuple(x * scale for x in k)
        for x in bands:
            x.setflags(write=False)
        return Bending(bands=bands, C=C, b=b)

    @property
    def K(self) -> np.ndarray:
        """The dense (N, N) stiffness (built on each access; for tests and small N)."""
        k0, k1, k2 = self.bands
        return np.diag(k0) + np.diag(k1, 1) + np.diag(k1, -1) + np.diag(k2, 2) + np.diag(k2, -2)

    def matvec(self, r: np.ndarray) -> np.ndarray:
        """K r for r of shape (N, d) (banded: five shifted products)."""
        k0, k1, k2 = self.bands
        y = k0[:, None] * r
        y[:-1] += k1[:, None] * r[1:]
        y[1:] += k1[:, None] * r[:-1]
        y[:-2] += k2[:, None] * r[2:]
        y[2:] += k2[:, None] * r[:-2]
        return y

    def upper_banded(self, a_diag: np.ndarray, c: float) -> np.ndarray:
        """diag(a_diag) + c K in LAPACK upper band storage (shape (3, N)), for dpbtrf."""
        k0, k1, k2 = self.bands
        ab = np.zeros((3, k0.size))
        ab[2] = a_diag + c * k0
        ab[1, 1:] = c * k1
        ab[0, 2:] = c * k2
        return ab

    def energy(self, r: np.ndarray) -> float:
        """U(r) = r^T K r / 2 summed over coordinates (the discrete bending energy)."""
        return 0.5 * float(np.sum(r * self.matvec(r)))

    def force(self, r: np.ndarray) -> np.ndarray:
        return -self.matvec(r)

    def add_force(self, r, out):
        out -= self.matvec(r)


@dataclass(frozen=True)
class Motor:
    """Motor force -f_k r_s per length, as -(f_k/2)(r_{j+1} - r_{j-1}) per bead (centred)."""

    f_k: float
    linear = True

    def force(self, r: np.ndarray) -> np.ndarray:
        out = np.zeros_like(r)
        self.add_force(r, out)
        return out

    def add_force(self, r, out):
        half = 0.5 * self.f_k
        out[1:-1] -= half * (r[2:] - r[:-2])
        out[0] -= half * r[1]  # r_0 = 0
        out[-1] -= half * (r[-1] - r[-2])


@dataclass(frozen=True)
class Flow:
    """Uniform flow v_s along k: adds v_s to the last coordinate (z) of every bead velocity."""

    v_s: float
    linear = False

    def add_velocity(self, v):
        v[:, -1] += self.v_s


@dataclass(frozen=True)
class Wall:
    """Eq. wallforce: f = A (x/l)^2 / (x/l + 1)^2 along +x for -l < x < 0 (per bead).

    Raises
    ------
    WallContact
        If a bead has reached x <= -l, where the force is singular.
    """

    strength: float = 1.0
    width: float = 1.0
    linear = False

    def force_x(self, x: np.ndarray) -> np.ndarray:
        """Wall force on beads at abscissae ``x`` (shape (N,)); raises at the singular plane."""
        y = x / self.width
        if np.any(y <= -1.0):
            j = int(np.argmin(y))
            raise WallContact(
                f"bead {j + 1} reached the wall singularity x = -{self.width} (x = {x[j]:.6g}); "
                "reduce dt or the flow h, or start the chain further from the wall")
        inside = np.minimum(y, 0.0)  # x >= 0 feels nothing
        return self.strength * inside**2 / (inside + 1.0) ** 2

    def add_force(self, r, out):
        out[:, 0] += self.force_x(r[:, 0])


class WallContact(FloatingPointError):
    """A bead reached the singular plane x = -l of Eq. wallforce."""


@dataclass(frozen=True)
class ChainModel:
    """The right-hand side of the chain, composed at setup from the named terms only.

    Attributes
    ----------
    N, b, C, f_k, nu : the filament (links, link length, stiffness, motor force, drag per length)
    dimension : int
        2 (coordinates (x, z)) or 3 (x, y, z).
    bending : Bending
    terms : tuple
        The other force/velocity terms the scene names (Motor, Flow, Wall), nothing else.
    kappa : float
        Baumgarte rate of the velocity-level constraint (1 / time), explicit schemes only.
    """

    N: int
    b: float
    C: float
    f_k: float
    nu: float
    dimension: int
    bending: Bending
    terms: tuple
    kappa: float = 1.0
    end_drag: str = "half"
    w: np.ndarray = field(repr=False, default=None)
    _force_terms: tuple = field(repr=False, default=())
    _velocity_terms: tuple = field(repr=False, default=())
    _inv_w: np.ndarray = field(repr=False, default=None)
    _neg_half_fk: float = field(repr=False, default=0.0)
    _wall: object = field(repr=False, default=None)
    _v_s: float = field(repr=False, default=0.0)
    _fast_ok: bool = field(repr=False, default=False)

    def __post_init__(self):
        object.__setattr__(self, "w", _drag_weights(self.N, self.b, self.nu, self.end_drag))
        object.__setattr__(self, "_inv_w", 1.0 / self.w)
        object.__setattr__(self, "_force_terms", tuple(t for t in self.terms if hasattr(t, "add_force")))
        object.__setattr__(self, "_velocity_terms", tuple(t for t in self.terms if hasattr(t, "add_velocity")))
        motor = [t for t in self.terms if isinstance(t, Motor)]
        object.__setattr__(self, "_neg_half_fk", -0.5 * motor[0].f_k if motor else 0.0)
        object.__setattr__(self, "_wall", next((t for t in self.terms if isinstance(t, Wall)), None))
        flow = [t for t in self.terms if isinstance(t, Flow)]
        object.__setattr__(self, "_v_s", flow[0].v_s if flow else 0.0)
        unknown = [t for t in self.terms if not isinstance(t, (Motor, Flow, Wall))]
        object.__setattr__(self, "_fast_ok", len(motor) == 1 and not unknown
                           and sum(isinstance(t, Wall) for t in self.terms) <= 1 and len(flow) <= 1)

    # ---- units -------------------------------------------------------------------------
    @property
    def rho0(self) -> float:
        return (self.C / self.f_k) ** (1.0 / 3.0)

    @property
    def omega0(self) -> float:
        return self.f_k / (self.nu * self.rho0)

    @property
    def L_dimless(self) -> float:
        return self.N * self.b / self.rho0

    def term_names(self) -> tuple[str, ...]:
        return ("Bending",) + tuple(type(t).__name__ for t in self.terms)

    # ---- stiffness -----------------------------------------------------------------------
    def bending_rate_max(self) -> float:
        """Largest eigenvalue of W^{-1} K (1/time): the stiffest bending relaxation rate.

        Computed from the banded symmetric form W^{-1/2} K W^{-1/2} (LAPACK dsbevx via
        scipy.linalg.eigvals_banded, the largest eigenvalue only): O(N) memory.
        """
        from scipy.linalg import eigvals_banded

        s = 1.0 / np.sqrt(self.w)
        k0, k1, k2 = self.bending.bands
        ab = np.zeros((3, self.N))
        ab[0] = k0 * s * s
        ab[1, :-1] = k1 * s[:-1] * s[1:]
        ab[2, :-2] = k2 * s[:-2] * s[2:]
        return float(eigvals_banded(ab, lower=True, select="i", select_range=(self.N - 1, self.N - 1))[-1])

    def explicit_dt_max(self, real_stability: float = RK4_REAL_STABILITY) -> float:
        """Stability limit dt < real_stability / max eig(W^{-1} K) of an explicit scheme.

        max eig = c C / (nu b^4) with c -> 16 from the interior stencil [1, -4, 6, -4, 1]
        (computed: c = 15.98 at N = 64; the free end with its half weight does not raise it),
        so dt_max(RK4) = 2.785 / (16 C / (nu b^4)) = 0.174 nu b^4 / C = 0.0087 at the paper's
        C = 20, b = nu = 1.  Tension stiffness (~4 abs(T) / (nu b^2)) is not included; it is
        smaller at the paper's settings (test_rk4_stability_constant_and_limit).
        """
        return real_stability / self.bending_rate_max()

    # ---- forces ----------------------------------------------------------------------------
    def links(self, r: np.ndarray) -> np.ndarray:
        """d_i = r_{i+1} - r_i, i = 0..N-1, shape (N, d) (r_0 = 0)."""
        d = np.empty_like(r)
        d[0] = r[0]
        d[1:] = r[1:] - r[:-1]
        return d

    def link_error(self, r: np.ndarray) -> float:
        """max_i | |d_i| / b - 1 |, the relative link-length drift."""
        d = self.links(r)
        return float(np.max(np.abs(np.sqrt(np.einsum("ij,ij->i", d, d)) / self.b - 1.0)))

    def nonstiff_velocity(self, r: np.ndarray) -> np.ndarray:
        """W^{-1} (forces other than bending) + flow velocity, shape (N, d): the explicit part."""
        U = self.explicit_force(r, include_bending=False) / self.w[:, None]
        self.add_velocity_terms(U)
        return U

    def explicit_force(self, r: np.ndarray, include_bending: bool) -> np.ndarray:
        """Sum of the named force terms (per bead, shape (N, d)), bending optional."""
        F = -self.bending.matvec(r) if include_bending else np.zeros_like(r)
        for t in self._force_terms:
            t.add_force(r, F)
        return F

    def add_velocity_terms(self, v: np.ndarray) -> None:
        for t in self._velocity_terms:
            t.add_velocity(v)

    def _tension_matrix(self, d: np.ndarray, e: np.ndarray):
        """Tridiagonal of row i: d_i . (change of v_{i+1} - v_i) per unit lam, links e carry lam.

        Returns (sub, diag, sup) for rows i = 0..N-1 (lam_N = 0, v_0 = 0).
        """
        inv_w = 1.0 / self.w
        de = np.einsum("ij,ij->i", d, e)
        diag = -de * inv_w  # -d_i.e_i / w_{i+1}
        diag[1:] -= de[1:] * inv_w[:-1]  # -d_i.e_i / w_i for i >= 1 (v_0 = 0 has no term)
        sup = np.einsum("ij,ij->i", d[:-1], e[1:]) * inv_w[:-1]  # lam_{i+1}: d_i.e_{i+1}/w_{i+1}
        sub = np.einsum("ij,ij->i", d[1:], e[:-1]) * inv_w[:-1]  # lam_{i-1}: d_i.e_{i-1}/w_i
        return sub, diag, sup

    def _apply_tension(self, lam: np.ndarray, e: np.ndarray) -> np.ndarray:
        """Bead forces of link multipliers lam (shape (N,)), shape (N, d).

        Bead j (row j-1) starts link j and ends link j-1: it gets lam_j e_j - lam_{j-1} e_{j-1}
        (lam > 0 pulls the beads of a link together: a tension); lam_N = 0.
        """
        g = lam[:, None] * e
        f = -g
        f[:-1] += g[1:]
        return f

    def velocity(self, r: np.ndarray) -> np.ndarray:
        """dr/dt with constraint tensions (Baumgarte-stabilised), shape (N, d).  Pure.

        The tension system G W^-1 G^T lam = rhs is symmetric positive definite tridiagonal here
        (directions = current links), so LAPACK's dptsv (no pivoting) solves it.
        """
        inv_w = self._inv_w
        F = -self.bending.matvec(r)
        for t in self._force_terms:
            t.add_force(r, F)
        U = F * inv_w[:, None]
        for t in self._velocity_terms:
            t.add_velocity(U)
        d = np.empty_like(r)
        d[0] = r[0]
        np.subtract(r[1:], r[:-1], out=d[1:])
        dU = U.copy()
        dU[1:] -= U[:-1]
        dd = (d * d).sum(axis=1)
        rhs = (d * dU).sum(axis=1) + 0.5 * self.kappa * (dd - self.b**2)
        diag = dd * inv_w
        diag[1:] += dd[1:] * inv_w[:-1]
        off = (d[:-1] * d[1:]).sum(axis=1) * inv_w[:-1]
        _, _, lam, info = lapack.dptsv(diag, -off, rhs)
        if info != 0 or not np.all(np.isfinite(lam)):
            raise ProjectionFailed(f"tension system not positive definite (LAPACK dptsv info={info}): "
                                   "the chain has folded onto itself or the step is too large: reduce dt")
        g = lam[:, None] * d
        U -= g * inv_w[:, None]
        U[:-1] += g[1:] * inv_w[:-1, None]
        return U

    def tensions(self, r: np.ndarray) -> np.ndarray:
        """Link tensions T_i = lam_i b (force units) of the velocity-level constraint, shape (N,)."""
        return self.multipliers(r) * self.b

    def multipliers(self, r: np.ndarray) -> np.ndarray:
        """Multipliers lam (force / length) that keep d|d_i|/dt = 0 exactly at ``r``, shape (N,)."""
        F = self.explicit_force(r, include_bending=True)
        U = F / self.w[:, None]
        self.add_velocity_terms(U)
        d = self.links(r)
        dU = U.copy()
        dU[1:] -= U[:-1]
        rhs = -np.einsum("ij,ij->i", d, dU)
        sub, diag, sup = self._tension_matrix(d, d)
        return _tridiag_solve(sub, diag, sup, rhs)

    def project(self, r_star: np.ndarray, e: np.ndarray, c: float, *, tol: float = 1e-12,
                max_iter: int = 20) -> tuple[np.ndarray, np.ndarray, int]:
        """Project onto |d_i| = b along the constraint forces of links ``e`` (SHAKE-like).

        Finds lam with r = r_star + c W^{-1} G(e)^T lam and max_i | |d_i|^2 / b^2 - 1 | <= tol
        by Newton's method (a tridiagonal solve per iteration).

        Parameters
        ----------
        r_star : ndarray, shape (N, d)
            The unconstrained update.
        e : ndarray, shape (N, d)
            Link vectors that give the constraint-force directions (a prediction of the links
            at the new time; its error enters the step at second order).
        c : float
            Scale of the multiplier (the step's implicit coefficient times dt).

        Returns
        -------
        r : ndarray, shape (N, d)
        lam : ndarray, shape (N,)
            The multipliers found.
        iterations : int
        """
        r, lam, it, _ = self._project(r_star, e, c, tol, max_iter)
        return r, lam, it

    def _scaled_inv_w(self, c: float):
        """(2c (1/w_i + 1/w_{i-1}), 2c / w_i (i < N-1), c / w (as a column)), cached per c."""
        cache = self.__dict__.setdefault("_c_cache", {})
        got = cache.get(c)
        if got is None:
            iw = self._inv_w
            both = iw.copy()
            both[1:] += iw[:-1]
            got = cache[c] = (-2.0 * c * both, 2.0 * c * iw[:-1], (c * iw)[:, None])
        return got

    def _project(self, r_star, e, c, tol=1e-12, max_iter=20):
        """:meth:`project`, also returning the links of the result (reused by the next step).

        Few numpy calls per Newton iteration (the per-call overhead, not the arithmetic, is the
        cost at N <= 1000): the three diagonals of the tridiagonal G(r) W^{-1} G(e)^T come out of
        one contraction of the links d with the stacked, pre-scaled directions E (built once per
        projection: e does not change during the iteration).
        """
        neg_diag_w, off_w, c_w = self._scaled_inv_w(c)
        b2 = self.b * self.b
        lim = tol * b2
        N = self.N
        # E[0] = e_i * (-2c (1/w_i + 1/w_{i-1}))  -> diag_i = d_i . E[0, i]
        # E[1, i] = e_{i+1} * 2c / w_i (i < N-1) -> sup_i = d_i . e_{i+1} 2c / w_i
        # E[2, i+1] = e_i * 2c / w_i (i < N-1)   -> sub_i = d_{i+1} . e_i 2c / w_i
        E = np.empty((3,) + e.shape)
        np.multiply(e, neg_diag_w[:, None], out=E[0])
        np.multiply(e[1:], off_w[:, None], out=E[1, :-1])
        np.multiply(e[:-1], off_w[:, None], out=E[2, 1:])
        E[1, -1] = 0.0
        E[2, 0] = 0.0
        lam = np.zeros(N)
        r = r_star
        d = np.empty_like(r)
        for it in range(1, max_iter + 2):
            d[0] = r[0]
            np.subtract(r[1:], r[:-1], out=d[1:])
            g = _rowdot("ij,ij->i", d, d)
            g -= b2
            if it > 1 and np.abs(g).max() <= lim:
                return r, lam, it - 1, d
            if it > max_iter:
                break
            M = _rowdot("kij,ij->ki", E, d)
            np.negative(g, out=g)
            _, _, _, dlam, info = lapack.dgtsv(M[2, 1:], M[0], M[1, :-1], g, overwrite_dl=1, overwrite_d=1,
                                               overwrite_du=1, overwrite_b=1)
            if info != 0 or not math.isfinite(dlam.sum()):
                raise ProjectionFailed(f"tension system singular (LAPACK dgtsv info={info}); the chain "
                                       "has folded onto itself or the step is too large: reduce dt")
            lam += dlam
            f = lam[:, None] * e
            t = -f
            t[:-1] += f[1:]
            t *= c_w
            r = r_star + t
        raise ProjectionFailed(f"constraint projection did not converge in {max_iter} Newton "
                               f"iterations (max | |d|^2/b^2 - 1 | = {np.abs(g).max() / b2:.3g}); "
                               "reduce dt")

    def motor_wall_force(self, r: np.ndarray, d: np.ndarray) -> np.ndarray:
        """Motor (+ wall) force per bead from r and its links d = :meth:`links` (r), shape (N, d).

        The motor's -(f_k/2)(r_{j+1} - r_{j-1}) is -(f_k/2)(d_j + d_{j-1}) (and -(f_k/2) d_{N-1} at
        the free end): two calls on the links the step already has.  Flow is a velocity, not here.
        """
        F = d * self._neg_half_fk
        F[:-1] += F[1:]
        if self._wall is not None:
            self._wall.add_force(r, F)
        return F


try:  # numpy's C einsum without the Python dispatch layer (half the call cost on (N, 3) arrays)
    from numpy._core.multiarray import c_einsum as _rowdot
except ImportError:  # pragma: no cover - numpy < 2 or a future layout: the public einsum, same kernel
    try:
        from numpy.core.multiarray import c_einsum as _rowdot
    except ImportError:
        _rowdot = np.einsum


class ProjectionFailed(FloatingPointError):
    """Newton's method for the link constraints did not converge (the step is too large)."""


def _tridiag_solve(sub, diag, sup, rhs):
    # LAPACK gtsv (partial pivoting): the matrix is -G W^-1 G^T, negative definite for a
    # chain whose links are not degenerate, so the solve is well posed.
    _, _, _, x, info = lapack.dgtsv(sub, diag, sup, rhs)
    if info != 0 or not np.all(np.isfinite(x)):
        raise ProjectionFailed(f"tension system singular (LAPACK dgtsv info={info}); the chain "
                               "has folded onto itself or the step is too large: reduce dt")
    return x


def build_model(*, links: int, b: float, C: float, f_k: float, nu: float, dimension: int,
                v_s: float | None = None, wall: tuple[float, float] | None = None,
                kappa: float = 1.0, end_drag: str = "half", obstacles=None) -> ChainModel:
    """Compose the chain RHS from the named effects only.

    Bending, motor and drag are always present (they define the filament).  The flow term is
    built only if ``v_s`` is not None and non-zero, the wall only if ``wall`` is given as
    (strength, width) -- and a wall needs the x coordinate, which both 2-D (x, z) and 3-D have.
    ``end_drag`` is the free end bead's drag, "half" (nu b / 2, default) or "full" (nu b).
    ``obstacles`` is an :class:`wavefamily.chain.obstacles.ObstacleSet` (appended as a force term) or
    None (nothing is built).
    """
    if dimension not in (2, 3):
        raise ValueError(f"dimension must be 2 or 3, got {dimension!r}")
    terms = [Motor(f_k=f_k)]
    if v_s is not None and v_s != 0.0:
        terms.append(Flow(v_s=v_s))
    if wall is not None:
        terms.append(Wall(strength=wall[0], width=wall[1]))
    if obstacles is not None:
        terms.append(obstacles)
    return ChainModel(N=links, b=b, C=C, f_k=f_k, nu=nu, dimension=dimension,
                      bending=Bending.build(links, b, C), terms=tuple(terms), kappa=kappa,
                      end_drag=end_drag)


def circumradius(p0: np.ndarray, p1: np.ndarray, p2: np.ndarray) -> np.ndarray:
    """Radius of the circle through three points (arrays of shape (..., d)); inf if collinear."""
    a = np.linalg.norm(p1 - p0, axis=-1)
    c = np.linalg.norm(p2 - p1, axis=-1)
    e = np.linalg.norm(p2 - p0, axis=-1)
    u, v = p1 - p0, p2 - p1
    if p0.shape[-1] == 2:
        cross = np.abs(u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0])
    else:
        cross = np.linalg.norm(np.cross(u, v), axis=-1)
    with np.errstate(divide="ignore"):
        return np.where(cross > 0, a * c * e / (2.0 * np.where(cross > 0, cross, 1.0)), math.inf)
