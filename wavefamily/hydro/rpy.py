"""Rotne-Prager-Yamakawa mobility of equal beads, in free space and above a no-slip wall.

The beads (radius ``a``) sit in a fluid of viscosity ``eta``; the translational mobility M maps
the forces on all beads to their velocities, U = M F, with 3 x 3 blocks M_ij, i, j = 0 .. n-1.

Free space (Rotne & Prager 1969, Yamakawa 1970; the overlapping-bead form of Wajnryb, Mizerski,
Zuk & Szymczak 2013), with mu0 = 1 / (6 pi eta a), r = |r_i - r_j|, rhat = (r_i - r_j) / r::

    M_ii = mu0 I
    M_ij = mu0 (3a / 4r) [ (1 + 2a^2 / (3 r^2)) I + (1 - 2a^2 / r^2) rhat rhat ]      r >= 2a
    M_ij = mu0 [ (1 - 9r / (32 a)) I + (3r / (32 a)) rhat rhat ]                        r < 2a

It is the Oseen tensor (I + rhat rhat) / (8 pi eta r) with both beads' Faxen corrections
(1 + a^2/6 nabla^2), and stays positive definite for every configuration (overlaps included).

Above a no-slip plane (Swan & Brady 2007, Phys. Fluids 19, 113306, appendix; the Blake 1971
image system with the same two Faxen corrections, so that the pair blocks are the image
Stokeslet, source doublet and stresslet of the Blake solution) the free-space blocks gain a
correction that depends on the heights h_i, h_j above the plane.  Its self part is

    M_ii,parallel = mu0 [1 - 9/16 (a/h) + 1/8 (a/h)^3 - 1/16 (a/h)^5]
    M_ii,normal   = mu0 [1 - 9/8 (a/h) + 1/2 (a/h)^3 - 1/8 (a/h)^5],

the Faxen/Lorentz series to order (a/h)^3 (the exact parallel series has -45/256 (a/h)^4 next,
Faucheux & Libchaber 1994; the RPY form has no (a/h)^4 term).  Heights below ``a`` are clamped to
``a`` in the wall correction (the blob overlaps the wall; the form is then no longer a Faxen-
corrected Blake tensor, and clamping keeps M positive definite, as in RigidMultiblobsWall).

Conventions of this package: positions are arrays of shape (n, 3); a wall is the plane
``x[normal] = wall`` (the package's wall normal is the first coordinate, index 0, so a scene's
wall at x = -l is ``wall=-l, normal=0``); the fluid is on the side x[normal] > wall.

Costs: :func:`mobility` builds the dense (3n, 3n) matrix (O(n^2) memory); :func:`mobility_times`
is matrix-free (rows in blocks, O(n * block) memory, O(n^2) work).
"""

from __future__ import annotations

import math

import numpy as np

from wavefamily._validate import ValidationError, array_real, integer, real

__all__ = ["mobility", "mobility_times", "self_mobility_wall", "rpy_blocks", "check_positions", "free_mobility_matrix",
           "wall_mobility_matrix"]


def check_positions(name: str, x, *, wall: float | None = None, normal: int = 0) -> np.ndarray:
    """Validated bead (or point) positions, shape (n, 3), float; with a wall, on the fluid side."""
    p = array_real(name, x, shape=(-1, 3))
    if wall is not None:
        below = p[:, normal] <= wall
        if np.any(below):
            k = int(np.argmax(below))
            raise ValidationError(f"{name}[{k}]", p[k].tolist(),
                                  f"a point with x[{normal}] > wall = {wall:g} (the fluid side of the wall)")
    return p


def _params(a, eta, wall, normal):
    a = real("a", a, 0.0, lo_open=True)
    eta = real("eta", eta, 0.0, lo_open=True)
    if wall is not None:
        wall = real("wall", wall)
    normal = integer("normal", normal, 0, 2)
    return a, eta, wall, normal


def _to_wall_frame(x: np.ndarray, wall: float, normal: int) -> np.ndarray:
    """Coordinates with the wall normal last and the wall at 0 (a permutation and a shift)."""
    order = [k for k in range(3) if k != normal] + [normal]
    y = x[:, order].copy()
    y[:, 2] -= wall
    return y


def _from_wall_frame_blocks(B: np.ndarray, normal: int) -> np.ndarray:
    """Undo :func:`_to_wall_frame`'s permutation on the last two (3 x 3 block) axes."""
    order = [k for k in range(3) if k != normal] + [normal]
    inv = np.argsort(order)
    return B[..., inv, :][..., :, inv]


def _coefficients(s: np.ndarray):
    """The RPY free-space coefficients (c1, c2) of M_ij / mu0 = c1 I + c2 e e^T at s = r / a, shape
    of s: the far form for s >= 2, the overlapping form below (which gives c1 = 1, c2 = 0 at s = 0).
    The one copy :func:`rpy_blocks` and :func:`free_mobility_matrix` both use."""
    far = s >= 2.0
    with np.errstate(divide="ignore", invalid="ignore"):
        s_safe = np.where(far, s, 2.0)
        c1 = np.where(far, 0.75 / s_safe * (1.0 + 2.0 / (3.0 * s_safe**2)), 1.0 - 9.0 * s / 32.0)
        c2 = np.where(far, 0.75 / s_safe * (1.0 - 2.0 / s_safe**2), 3.0 * s / 32.0)
    return c1, c2


def rpy_blocks(xi: np.ndarray, xj: np.ndarray, a: float, *, wall: float | None = None, normal: int = 0,
               self_pairs: np.ndarray | None = None) -> np.ndarray:
    """Blocks M_ij / mu0 (dimensionless) for rows ``xi`` (m, 3) and columns ``xj`` (n, 3): shape (m, n, 3, 3).

    ``self_pairs`` is a boolean (m, n) mask of the pairs that are the same bead (their free-space
    block is I; distance 0 is otherwise treated by the overlapping form, which also gives I).
    """
    rij = xi[:, None, :] - xj[None, :, :]
    r = np.sqrt(np.einsum("mnk,mnk->mn", rij, rij))
    with np.errstate(divide="ignore", invalid="ignore"):
        e = np.where(r[..., None] > 0, rij / np.where(r > 0, r, 1.0)[..., None], 0.0)
    c1, c2 = _coefficients(r / a)
    B = c1[..., None, None] * np.eye(3) + c2[..., None, None] * e[..., :, None] * e[..., None, :]
    if self_pairs is not None:
        B[self_pairs] = np.eye(3)
    if wall is not None:
        yi = _to_wall_frame(xi, wall, normal)
        yj = _to_wall_frame(xj, wall, normal)
        B += _from_wall_frame_blocks(_wall_correction(yi, yj, a), normal)
    return B


def free_mobility_matrix(x: np.ndarray, a: float, cols=(0, 1, 2)) -> np.ndarray:
    """The free-space blocks M_ij / mu0 of :func:`rpy_blocks` (self pairs: I), written straight into the
    dense bead-major matrix: shape (n c, n c), row c i + k = velocity component cols[k] of bead i, for the
    force components ``cols`` (e.g. (0, 2) for the (x, z) plane of a planar chain).

    The same numbers as ``rpy_blocks(x, x, a, self_pairs=eye)[:, :, cols][:, :, :, cols]`` transposed to
    (n, c, n, c), to rounding (the rr term as c2 / r^2 * r_k r_l instead of c2 e_k e_l), without the
    (n, n, 3, 3) intermediate and its two copies: one (n, c, n, c) array filled column pair by column pair.
    """
    x = np.asarray(x, dtype=float)
    n, c = x.shape[0], len(cols)
    return _free_ccnn(x, a, list(cols)).transpose(2, 0, 3, 1).reshape(n * c, n * c)


def _free_ccnn(x: np.ndarray, a: float, cols: list) -> np.ndarray:
    """:func:`free_mobility_matrix`'s numbers in the layout (c, c, n, n) (component pair first: each
    (n, n) slab contiguous, so every operation is one call on a contiguous array)."""
    n = x.shape[0]
    c = len(cols)
    rij = x[:, None, :] - x[None, :, :]
    r2 = np.einsum("mnk,mnk->mn", rij, rij)
    r = np.sqrt(r2)
    c1, c2 = _coefficients(r / a)
    c2 = c2 / np.where(r > 0, r2, 1.0)
    c2[r == 0] = 0.0  # coincident beads and the self pairs: the overlap form's limit I
    idx = np.arange(n)
    c1[idx, idx] = 1.0
    c2[idx, idx] = 0.0
    R = np.moveaxis(rij, 2, 0)[cols]  # (c, n, n)
    D = (c2 * R)[:, None] * R[None, :]  # D[p, q] = (c2 r_p) r_q
    for p in range(c):
        for q in range(p):
            D[p, q] = D[q, p]  # the lower pairs copy the upper ones (the same products as the upper)
        D[p, p] += c1
    return D


def _wall_scalars(yi: np.ndarray, yj: np.ndarray, a: float):
    """The scalars of Swan & Brady's image correction (:func:`_wall_correction`) in the wall frame:
    (ex, ey, ez, f1, f2, f3, f4, f5), each of shape (m, n).  The one copy both assemblies use."""
    hi = np.maximum(yi[:, 2], a) / a
    hj = np.maximum(yj[:, 2], a) / a
    Rx = (yi[:, None, 0] - yj[None, :, 0]) / a
    Ry = (yi[:, None, 1] - yj[None, :, 1]) / a
    Rz = hi[:, None] + hj[None, :]
    hh = hj[None, :] / Rz
    iR = 1.0 / np.sqrt(Rx * Rx + Ry * Ry + Rz * Rz)
    ex, ey, ez = Rx * iR, Ry * iR, Rz * iR
    iR3 = iR**3
    iR5 = iR3 * iR * iR
    ez2 = ez * ez
    f1 = -(3.0 * (1.0 + 2.0 * hh * (1.0 - hh) * ez2) * iR + 2.0 * (1.0 - 3.0 * ez2) * iR3
           - 2.0 * (1.0 - 5.0 * ez2) * iR5) / 3.0
    f2 = -(3.0 * (1.0 - 6.0 * hh * (1.0 - hh) * ez2) * iR - 6.0 * (1.0 - 5.0 * ez2) * iR3
           + 10.0 * (1.0 - 7.0 * ez2) * iR5) / 3.0
    f3 = ez * (3.0 * hh * (1.0 - 6.0 * (1.0 - hh) * ez2) * iR - 6.0 * (1.0 - 5.0 * ez2) * iR3
               + 10.0 * (2.0 - 7.0 * ez2) * iR5) * (2.0 / 3.0)
    f4 = ez * (3.0 * hh * iR - 10.0 * iR5) * (2.0 / 3.0)
    f5 = -(3.0 * hh * hh * ez2 * iR + 3.0 * ez2 * iR3 + (2.0 - 15.0 * ez2) * iR5) * (4.0 / 3.0)
    return ex, ey, ez, f1, f2, f3, f4, f5


def wall_mobility_matrix(x: np.ndarray, a: float, wall: float, normal: int = 0, cols=(0, 1, 2)) -> np.ndarray:
    """The blocks M_ij / mu0 of :func:`rpy_blocks` above the wall ``x[normal] = wall`` (self pairs: the
    free-space I plus their image correction), written straight into the dense bead-major matrix: shape
    (n c, n c), row c i + k = velocity component cols[k] of bead i, for the force components ``cols``.

    The same numbers as ``rpy_blocks(x, x, a, wall=wall, normal=normal, self_pairs=eye)[:, :, cols][:, :, :,
    cols]`` transposed to (n, c, n, c), to rounding: the free part is :func:`free_mobility_matrix`, the image
    part the scalars of :func:`_wall_scalars` added component pair by component pair, without the two
    (n, n, 3, 3) intermediates, their permutations and copies (tests/test_hydro.py compares the two).
    """
    x = np.asarray(x, dtype=float)
    n = x.shape[0]
    cols = list(cols)
    c = len(cols)
    order = [k for k in range(3) if k != normal] + [normal]
    y = x[:, order].copy()
    y[:, 2] -= wall
    ex, ey, ez, f1, f2, f3, f4, f5 = _wall_scalars(y, y, a)
    e = (ex, ey, ez)
    al = [order.index(k) for k in cols]  # wall-frame axis of each component (the normal is axis 2)
    E = np.stack([e[q] for q in al])  # (c, n, n)
    D = f2 * E[:, None] * E[None, :]  # (c, c, n, n): f2 e_al e_be
    for p in range(c):
        D[p, p] += f1
    z = al.index(2) if 2 in al else None
    if z is not None:  # column z (force normal to the wall) gains f3 e_al, row z gains f4 e_be, zz f5
        D[:, z] += f3 * E
        D[z, :] += f4 * E
        D[z, z] += f5
    D *= 0.75
    D += _free_ccnn(x, a, cols)
    return D.transpose(2, 0, 3, 1).reshape(n * c, n * c)


def _wall_correction(yi: np.ndarray, yj: np.ndarray, a: float) -> np.ndarray:
    """Swan & Brady's (2007) image correction to M_ij / mu0, wall z = 0 (frame of :func:`_to_wall_frame`).

    Written in units of a with R = (r_i - r_j*) / a, r_j* the image (x_j, y_j, -h_j), e = R/|R|,
    hh = h_j / (h_i + h_j); in the units 1/(8 pi eta a) of the appendix it reads
    dM = f1 I + f2 e e + f3 e e_z^T ... (see the code), and 3/4 of it in units of mu0.
    Shape (m, n, 3, 3).  Heights are clamped to >= a (see the module docstring).
    """
    ex, ey, ez, f1, f2, f3, f4, f5 = _wall_scalars(yi, yj, a)
    e = np.stack([ex, ey, ez], axis=-1)
    D = f1[..., None, None] * np.eye(3) + f2[..., None, None] * e[..., :, None] * e[..., None, :]
    # column z (force normal to the wall) gains f3 e_i; row z (normal velocity) gains f4 e_j
    D[..., :, 2] += f3[..., None] * e
    D[..., 2, :] += f4[..., None] * e
    D[..., 2, 2] += f5
    # (the appendix's z-z entry also holds f3 ez + f4 ez, added by the two lines above)
    return 0.75 * D


def mobility(x, a: float, eta: float, *, wall: float | None = None, normal: int = 0) -> np.ndarray:
    """The dense RPY mobility (free space, or above the wall ``x[normal] = wall``), shape (3n, 3n).

    Parameters
    ----------
    x : array, shape (n, 3)
        Bead centres.
    a, eta : float
        Bead radius and fluid viscosity (> 0).
    wall : float or None
        Position of the no-slip plane along axis ``normal``; every bead must be on the side
        x[normal] > wall.  None: free space.

    Returns
    -------
    M : ndarray, shape (3n, 3n)
        Symmetric positive definite; row 3i + k is the k-th velocity component of bead i.
    """
    a, eta, wall, normal = _params(a, eta, wall, normal)
    p = check_positions("x", x, wall=wall, normal=normal)
    n = p.shape[0]
    B = rpy_blocks(p, p, a, wall=wall, normal=normal, self_pairs=np.eye(n, dtype=bool))
    return B.transpose(0, 2, 1, 3).reshape(3 * n, 3 * n) / (6.0 * math.pi * eta * a)


def mobility_times(x, F, a: float, eta: float, *, wall: float | None = None, normal: int = 0,
                   block: int = 256) -> np.ndarray:
    """Matrix-free U = M F, shapes (n, 3) -> (n, 3), in row blocks of ``block`` beads.

    Same mobility as :func:`mobility` (O(n^2) work, O(n * block) memory).
    """
    a, eta, wall, normal = _params(a, eta, wall, normal)
    p = check_positions("x", x, wall=wall, normal=normal)
    f = array_real("F", F, shape=(p.shape[0], 3))
    block = integer("block", block, 1)
    n = p.shape[0]
    block = max(1, min(block, 2_000_000 // max(9 * n, 1)))  # a block's (m, n, 3, 3) array stays <~ 16 MB
    U = np.empty_like(p)
    if wall is None:  # free space: scalar coefficients only, U_i = sum_j c1 F_j + c2 (e_ij . F_j) e_ij
        for s in range(0, n, 4 * block):
            rows = slice(s, min(n, s + 4 * block))
            rij = p[rows, None, :] - p[None, :, :]
            r = np.sqrt(np.einsum("mnk,mnk->mn", rij, rij))
            q = r / a
            far = q >= 2.0
            qs = np.where(far, q, 2.0)
            c1 = np.where(far, 0.75 / qs * (1.0 + 2.0 / (3.0 * qs**2)), 1.0 - 9.0 * q / 32.0)
            with np.errstate(divide="ignore", invalid="ignore"):
                c2 = np.where(far, 0.75 / qs * (1.0 - 2.0 / qs**2), 3.0 * q / 32.0) / np.where(r > 0, r * r, 1.0)
            c2[r == 0] = 0.0  # the self pair (and coincident beads): c1 = 1, no rr term
            U[rows] = c1 @ f + np.einsum("mn,mnk->mk", c2 * np.einsum("mnk,nk->mn", rij, f), rij)
        return U / (6.0 * math.pi * eta * a)
    for s in range(0, n, block):
        rows = slice(s, min(n, s + block))
        m = rows.stop - rows.start
        mask = np.zeros((m, n), dtype=bool)
        mask[np.arange(m), np.arange(rows.start, rows.stop)] = True
        B = rpy_blocks(p[rows], p, a, wall=wall, normal=normal, self_pairs=mask)
        U[rows] = np.einsum("mnkl,nl->mk", B, f)
    return U / (6.0 * math.pi * eta * a)


def self_mobility_wall(h, a: float, eta: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """(parallel, normal) self mobility of one bead at height(s) ``h`` >= a above the wall.

    The RPY/Swan-Brady values mu0 [1 - 9/16 (a/h) + 1/8 (a/h)^3 - 1/16 (a/h)^5] and
    mu0 [1 - 9/8 (a/h) + 1/2 (a/h)^3 - 1/8 (a/h)^5], computed from the mobility blocks (not from
    these formulas), for comparison with the Faxen and Lorentz series.  Arrays of h's shape.
    """
    a = real("a", a, 0.0, lo_open=True)
    h = np.atleast_1d(array_real("h", h))
    if np.any(h < a):
        raise ValidationError("h", h.tolist(), f"heights >= a = {a:g}")
    x = np.zeros((h.size, 3))
    x[:, 0] = h
    par, nor = np.empty(h.size), np.empty(h.size)
    for k in range(h.size):
        M = mobility(x[k:k + 1], a, eta, wall=0.0, normal=0)
        par[k], nor[k] = M[1, 1], M[0, 0]
    return par, nor
