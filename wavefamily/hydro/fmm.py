"""The free-space RPY mobility product U = M F by the fast multipole method (optional extra ``[fmm]``:
the ``fmm3dpy`` package of the Flatiron FMM3D library), O(n) work instead of O(n^2).

Decomposition (the standard one for RPY, e.g. Liang, Gimbutas, Greengard, Huang & Jiang 2013,
J. Comput. Phys. 234, 133): for non-overlapping beads (r >= 2a) the RPY pair block of
:mod:`wavefamily.hydro.rpy` is the Faxen-corrected Oseen tensor, and with biharmonic G
(lap^2 G = 0 away from the source) the two Faxen operators combine into one,

    M_ij = (1 + a^2/6 lap_i)(1 + a^2/6 lap_j) G = (1 + a^2/3 lap) G(r),
    8 pi eta G_kl = delta_kl / r + r_k r_l / r^3,
    lap G_kl = (2 delta_kl / r^3 - 6 r_k r_l / r^5) / (8 pi eta) = -(2 / (8 pi eta)) d_k d_l (1/r),

so that, with phi(x) = sum_j F_j . (x - y_j) / |x - y_j|^3 the potential of Laplace dipoles of
strength F_j,

    U_i = mu0 F_i + sum_{j != i} G(x_i - y_j) F_j + (a^2 / (12 pi eta)) grad phi(x_i),

i.e. ``U = mu0 F + stokeslet_sum / eta + (a^2 / (3 eta)) grad lfmm_dipoles`` in FMM3D's
normalisations (its Stokeslet is (delta/r + rr/r^3) / (8 pi), its Laplace kernel 1 / (4 pi r):
checked in tests/test_hydro_fmm.py).  Two FMM calls per product: one Stokes (Stokeslets), one
Laplace (dipoles, gradient at the sources).

Near pairs (r < 2a, the overlapping-bead branch of Wajnryb et al. 2013) are corrected directly:
a KD-tree (``scipy.spatial.cKDTree.query_pairs``) finds them in O(n) for bounded density, and
the far-field form the FMM used is replaced by the overlap form, pair by pair.  Coincident beads
(r = 0) are skipped by the FMM (FMM3D omits source-target pairs closer than its threshold); their
overlap block mu0 I is added.

**The wall.**  The Blake image system is not in fmm3dpy.  Without the Faxen corrections, Blake's
tensor at the image point y* = (y1, y2, -h) is a combination of point singularities with strengths
linear in F and in h: an image Stokeslet -F, a Stokes doublet of strength ~ h (F_par, -F_z) x e_z and
a source dipole of strength ~ h^2 (F_par, -F_z) (Blake 1971, Eq. 17), each available in FMM3D (Stokeslet,
stresslet + rotlet = Stokes doublet, and a Laplace dipole's gradient), so the *unregularised*
image sum could be done exactly by further FMM calls with mirrored sources (Gimbutas, Greengard &
Veerapaneni 2015, J. Fluid Mech. 776 R1, do it with Laplace FMMs; not implemented or checked here).  The RPY (Swan-Brady)
form applies (1 + a^2/6 lap) at both beads to the image part as well: at the source, on
h-dependent strengths (further terms, not derived as singularities here), and the heights are
clamped at a near the wall (not a singularity sum).  This package does not claim that path: with a wall the products
are the dense matrix-free sums of :func:`wavefamily.hydro.rpy.mobility_times` (O(n^2)).
"""

from __future__ import annotations

import math

import numpy as np

from wavefamily._validate import ValidationError, array_real, real
from wavefamily.hydro.rpy import _params, check_positions

__all__ = ["available", "mobility_times_fmm", "near_pairs"]


def available() -> bool:
    """True when the optional ``fmm3dpy`` is importable."""
    try:
        import fmm3dpy  # noqa: F401
    except ImportError:
        return False
    return True


def _fmm3dpy():
    try:
        import fmm3dpy
    except ImportError:
        raise ImportError("the multipole path needs the optional extra [fmm]: pip install fmm3dpy") from None
    return fmm3dpy


def near_pairs(x: np.ndarray, a: float) -> np.ndarray:
    """Index pairs (i < j) of beads closer than 2a, shape (p, 2), by a KD-tree."""
    from scipy.spatial import cKDTree

    p = cKDTree(x).query_pairs(2.0 * a * (1.0 - 1e-15), output_type="ndarray")
    return p.reshape(-1, 2).astype(np.intp)


def _pair_correction(x, F, pairs, a):
    """sum over near pairs of (overlap block - far-field block) F, units of mu0; shape (n, 3)."""
    U = np.zeros_like(x)
    if pairs.size == 0:
        return U
    i, j = pairs[:, 0], pairs[:, 1]
    rij = x[i] - x[j]
    r = np.sqrt(np.einsum("pk,pk->p", rij, rij))
    s = r / a
    tiny = s < 1e-12  # coincident: the FMM skipped them; overlap block = I, no far part to remove
    ss = np.where(tiny, 1.0, s)
    e = rij / np.where(tiny, 1.0, r)[:, None]
    far1 = np.where(tiny, 0.0, 0.75 / ss * (1.0 + 2.0 / (3.0 * ss**2)))
    far2 = np.where(tiny, 0.0, 0.75 / ss * (1.0 - 2.0 / ss**2))
    c1 = (1.0 - 9.0 * s / 32.0) - far1
    c2 = np.where(tiny, 0.0, 3.0 * s / 32.0) - far2
    # U_i += (c1 I + c2 e e) F_j and U_j += the same block (symmetric in e) times F_i
    eFj = np.einsum("pk,pk->p", e, F[j])
    eFi = np.einsum("pk,pk->p", e, F[i])
    np.add.at(U, i, c1[:, None] * F[j] + (c2 * eFj)[:, None] * e)
    np.add.at(U, j, c1[:, None] * F[i] + (c2 * eFi)[:, None] * e)
    return U


def mobility_times_fmm(x, F, a: float, eta: float, *, eps: float = 1e-8, wall: float | None = None,
                       normal: int = 0, pairs: np.ndarray | None = None) -> np.ndarray:
    """U = M F for the free-space RPY mobility of :func:`wavefamily.hydro.rpy.mobility`, by FMM.

    Parameters
    ----------
    x, F : arrays, shape (n, 3)
        Bead centres and forces.
    a, eta : float
        Bead radius and viscosity.
    eps : float
        The FMM's requested relative precision (FMM3D's ``eps``, in [1e-15, 1e-1]); the near-pair
        correction is exact.  Measured: relative l2 error of U below eps (tests/test_hydro_fmm.py).
    wall : None
        Only free space: a wall raises ValidationError (use ``mobility_times``; see the module
        docstring for why).
    pairs : array (p, 2), optional
        Near pairs from :func:`near_pairs` (recomputed when absent).

    Returns
    -------
    U : ndarray, shape (n, 3)
    """
    a, eta, wall, normal = _params(a, eta, wall, normal)
    if wall is not None:
        raise ValidationError("wall", wall, "None (the multipole path is free space only; a wall's products "
                              "are dense: wavefamily.hydro.mobility_times)")
    eps = real("eps", eps, 1e-15, 1e-1)
    p = check_positions("x", x)
    f = array_real("F", F, shape=(p.shape[0], 3))
    n = p.shape[0]
    mu0 = 1.0 / (6.0 * math.pi * eta * a)
    if n == 0:
        return np.zeros((0, 3))
    if n == 1:
        return mu0 * f
    fmm = _fmm3dpy()
    src = np.ascontiguousarray(p.T)
    fT = np.ascontiguousarray(f.T)
    st = fmm.stfmm3d(eps=eps, sources=src, stoklet=fT, ifppreg=1)
    lp = fmm.lfmm3d(eps=eps, sources=src, dipvec=fT, pg=2)
    U = st.pot.reshape(3, n).T / eta + (a * a / (3.0 * eta)) * lp.grad.reshape(3, n).T
    U += mu0 * f
    if pairs is None:
        pairs = near_pairs(p, a)
    U += mu0 * _pair_correction(p, f, pairs, a)
    return U
