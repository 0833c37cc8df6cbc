"""Obstacles for the bead chain: discs, spheres, infinite cylinders, post lattices and random posts.

Geometry comes from the scene's ``[[obstacles]]`` entries and ``[obstacle_field]`` table
(:class:`wavefamily.scene.Obstacle`, :class:`wavefamily.scene.ObstacleField`); this module builds

* :class:`ObstacleSet` -- the force term of the chain (``add_force(r, out)``, like
  :class:`wavefamily.chain.model.Wall`): every bead at a gap 0 < s < l from an obstacle's core
  (s = distance to the centre (disc, sphere) or to the axis (cylinder) minus the core radius R)
  feels

      f = A (l / s - 1)^p   along the outward normal,

  zero for s >= l and singular at s = 0.  p = 2 is Eq. wallforce, A (x/l)^2 / (x/l + 1)^2 with
  x = s - l: the paper's wall law with the core's surface as its singular plane; the default
  A = 1, l = 1, p = 2 is the paper's wall (docs/chaos.md).  The force is C^1 at s = l (value and
  slope 0), so a trajectory that stays out of range is integrated with the scheme's full order.
* The neighbour search: obstacles are static, so their centres (projected onto the plane
  normal to a cylinder's axis) go once into a :class:`scipy.spatial.cKDTree` per group (discs;
  spheres; cylinders of one axis); each force evaluation is one vectorised ``query`` of the N
  beads for their K nearest centres within max R + l (K bounded a priori: the obstacles within
  the cutoff of a point are pairwise within 2 cutoff, so K = the largest such neighbourhood).
  Cost per evaluation O(N log M), i.e. O(N) in the beads and independent of the far obstacles
  (tested against :meth:`ObstacleSet.force_brute`).
* Contact: a bead inside a core (s <= 0) raises :class:`ObstacleContact`.  The steppers of
  :class:`ObstacleChainSystem` (:class:`ContactCheckedStepper`) check every step's result too:
  a step that would put a bead inside a core is refused and redone as 4 substeps (recursively
  down to dt / 64); if that still fails the flow map fails with a message naming the bead, the
  obstacle and the gap, and :func:`wavefamily.lyapunov` reports status ``flow_failed``.  The
  number of reduced steps is counted (``n_reduced``).

A scene without obstacles builds none of this (the model's terms are unchanged: no extra work
per step).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.spatial import cKDTree

from wavefamily._validate import choice
from wavefamily.chain.model import ProjectionFailed, WallContact
from wavefamily.scene import Obstacle, ObstacleField, Repulsion, Scene, SceneError

__all__ = ["ObstacleContact", "ObstacleSet", "obstacle_term", "obstacle_model", "field_posts",
           "ContactCheckedStepper", "ObstacleChainSystem", "ImplicitObstacleSBDF2", "ImplicitObstacleIMEXEuler",
           "obstacle_integrator", "integrator_for", "TREATMENTS", "CObstacleStep"]


class ObstacleContact(WallContact, ProjectionFailed):
    """A bead reached an obstacle's core (gap s <= 0), where the repulsion is singular.

    A :class:`WallContact` (so ``simulate`` reports it as a contact, not as a diverged run) and a
    :class:`ProjectionFailed` (so an implicit step that meets it is retried with substeps)."""


_MAX_CELLS = 2_000_000


@dataclass(frozen=True)
class _Group:
    """Obstacles that share a metric: projector P (p, d) onto the space the distance is taken in,
    and their cell list (cells of side ``cutoff``; ``cand[c]`` = the obstacles whose centre lies in
    cell c or one of its neighbours, i.e. every obstacle within the cutoff of a point of c, padded
    with the sentinel M).  ``cand`` is None when the cells would be too many (obstacles spread far
    apart); then the KD-tree is queried instead."""

    kind: str
    P: np.ndarray
    centres: np.ndarray  # (M, p), projected
    radii: np.ndarray  # (M,)
    index: np.ndarray  # (M,) positions in the ObstacleSet's list
    tree: object
    K: int
    cutoff: float
    lo: np.ndarray = None
    shape: tuple = ()
    cand: np.ndarray = None
    padded: np.ndarray = None  # centres with a far sentinel row, (M + 1, p)

    @staticmethod
    def build(kind, P, C, R, idx, cutoff):
        tree = cKDTree(C)
        # obstacles within the cutoff of one point are pairwise within 2 cutoff of each other
        nb = tree.query_ball_point(C, 2.0 * cutoff, return_length=True)
        K = int(min(len(idx), max(1, int(np.max(nb)))))
        M, p = C.shape
        lo = C.min(axis=0) - cutoff
        shape = tuple(int(x) for x in np.maximum(1, np.ceil((C.max(axis=0) + cutoff - lo) / cutoff)))
        cand = padded = None
        if math.prod(shape) <= _MAX_CELLS:
            cell = np.minimum(np.floor((C - lo) / cutoff).astype(np.int64), np.array(shape) - 1)
            lists = {}
            for off in np.array(np.meshgrid(*([[-1, 0, 1]] * p), indexing="ij")).reshape(p, -1).T:
                c = cell + off
                ok = np.all((c >= 0) & (c < np.array(shape)), axis=1)
                flat = np.ravel_multi_index(tuple(c[ok].T), shape)
                for f, m in zip(flat, np.nonzero(ok)[0]):
                    lists.setdefault(int(f), []).append(int(m))
            Kc = max(len(v) for v in lists.values())
            cand = np.full((math.prod(shape) + 1, Kc), M, dtype=np.int64)  # last row: outside the grid
            for f, v in lists.items():
                cand[f, :len(v)] = v
            padded = np.vstack([C, np.full((1, p), 1e150)])
        return _Group(kind, P, C, R, np.asarray(idx), tree, K, cutoff, lo, shape, cand, padded)


@dataclass(frozen=True)
class ObstacleSet:
    """The obstacle force term (static obstacles, one :class:`Repulsion` law).

    Attributes
    ----------
    obstacles : tuple of wavefamily.scene.Obstacle
    repulsion : wavefamily.scene.Repulsion
    dimension : int
    """

    obstacles: tuple
    repulsion: Repulsion
    dimension: int
    linear = False
    _groups: tuple = field(default=(), repr=False)
    _memo: dict = field(default=None, repr=False, compare=False)
    search: str = field(default="cells", compare=False)  # "cells" | "tree" (the tests compare both)

    def __post_init__(self):
        d = self.dimension
        groups = {}
        for i, o in enumerate(self.obstacles):
            if o.shape == "cylinder":
                a = np.array(o.unit_axis())
                key = ("cylinder", tuple(np.round(a, 12)))
            else:
                key = (o.shape, None)
            groups.setdefault(key, []).append(i)
        out = []
        ell = self.repulsion.range
        for (kind, ax), idx in groups.items():
            if kind == "cylinder":
                a = np.array(ax)
                # two unit vectors normal to the axis
                helper = np.eye(3)[int(np.argmin(np.abs(a)))]
                u = np.cross(a, helper)
                u /= np.linalg.norm(u)
                v = np.cross(a, u)
                P = np.stack([u, v])
            else:
                P = np.eye(d)
            C = np.array([self.obstacles[i].centre for i in idx], dtype=float) @ P.T
            R = np.array([self.obstacles[i].radius for i in idx], dtype=float)
            out.append(_Group.build(kind, P, C, R, idx, float(R.max() + ell)))
        object.__setattr__(self, "_groups", tuple(out))
        object.__setattr__(self, "_memo", {})

    @property
    def n_obstacles(self) -> int:
        return len(self.obstacles)

    # ---- geometry ----------------------------------------------------------------------------
    def _pairs(self, g: _Group, r: np.ndarray):
        """(bead rows, obstacle rows in g, distance, projected offset) of the pairs within g.cutoff.

        Cell list (vectorised: each bead's cell, its candidate obstacles, their distances; O(N K_c))
        or, without cells or with ``search="tree"``, one KD-tree query for the K nearest."""
        q = r @ g.P.T
        if g.cand is not None and self.search == "cells":
            c = np.floor((q - g.lo) / g.cutoff).astype(np.int64)
            inside = np.all((c >= 0) & (c < np.array(g.shape)), axis=1)
            flat = np.full(r.shape[0], g.cand.shape[0] - 1, dtype=np.int64)
            if np.any(inside):
                flat[inside] = np.ravel_multi_index(tuple(c[inside].T), g.shape)
            j = g.cand[flat]  # (N, Kc)
            off = q[:, None, :] - g.padded[j]
            dist = np.sqrt((off * off).sum(-1))
            rows, cols = np.nonzero(dist < g.cutoff)
            jj = j[rows, cols]
            return rows, jj, dist[rows, cols], off[rows, cols]
        dist, j = g.tree.query(q, k=g.K, distance_upper_bound=g.cutoff)
        dist = np.asarray(dist).reshape(r.shape[0], -1)
        j = np.asarray(j).reshape(r.shape[0], -1)
        ok = j < g.centres.shape[0]
        rows, cols = np.nonzero(ok)
        jj = j[rows, cols]
        return rows, jj, dist[rows, cols], q[rows] - g.centres[jj]

    def _all_pairs(self, r: np.ndarray):
        """The pairs of every group, memoised for the last few states (a step's result is checked and
        then evaluated again by the next step, and SBDF2 evaluates r_old once more)."""
        key = r.tobytes()
        got = self._memo.get(key)
        if got is None:
            if len(self._memo) >= 4:
                self._memo.pop(next(iter(self._memo)))
            got = self._memo[key] = [self._pairs(g, r) for g in self._groups]
        return got

    def gaps(self, r: np.ndarray) -> np.ndarray:
        """Gap s of every bead to every obstacle's core, shape (N, M) (brute force; for tests and checks)."""
        r = np.asarray(r, dtype=float)
        out = np.empty((r.shape[0], self.n_obstacles))
        for g in self._groups:
            q = r @ g.P.T
            D = np.sqrt(((q[:, None, :] - g.centres[None]) ** 2).sum(-1))
            out[:, g.index] = D - g.radii[None]
        return out

    def min_gap(self, r: np.ndarray):
        """(smallest gap, bead index (0-based in r), obstacle index) by the neighbour search."""
        best = (math.inf, -1, -1)
        for g, (rows, jj, dist, _) in zip(self._groups, self._all_pairs(np.asarray(r, dtype=float))):
            if rows.size:
                s = dist - g.radii[jj]
                i = int(np.argmin(s))
                if s[i] < best[0]:
                    best = (float(s[i]), int(rows[i]), int(g.index[jj[i]]))
        return best

    def _contact(self, s, bead, obstacle):
        o = self.obstacles[obstacle]
        return ObstacleContact(
            f"bead {bead + 1} reached the core of obstacle {obstacle} ({o.shape}, centre {list(o.centre)}, "
            f"radius {o.radius}): gap {s:.4g} <= 0; the step is refused: reduce run.dt, or weaken the "
            "drive/strengthen obstacle_field.repulsion")

    def check(self, r: np.ndarray) -> None:
        """Raise :class:`ObstacleContact` if a bead of ``r`` (shape (N, d)) is inside a core."""
        s, bead, ob = self.min_gap(r)
        if s <= 0.0:
            raise self._contact(s, bead, ob)

    # ---- the force -----------------------------------------------------------------------------
    def _magnitude(self, s: np.ndarray) -> np.ndarray:
        rep = self.repulsion
        y = np.clip(rep.range / s - 1.0, 0.0, None)  # s >= range: 0
        return rep.strength * y ** rep.exponent

    def _in_range(self, r):
        """The bead-obstacle pairs within the repulsion's range, per group with any: yields
        (g, rows, dist, off, s) (bead rows, distance to the centre or axis, offset in the group's
        frame, gap s = dist - radius, all restricted to s < range); raises on contact (s <= 0)."""
        for g, (rows, jj, dist, off) in zip(self._groups, self._all_pairs(r)):
            if rows.size == 0:
                continue
            s = dist - g.radii[jj]
            if np.any(s <= 0.0):
                i = int(np.argmin(s))
                raise self._contact(float(s[i]), int(rows[i]), int(g.index[jj[i]]))
            act = s < self.repulsion.range
            if np.any(act):
                yield g, rows[act], dist[act], off[act], s[act]

    def add_force(self, r, out):
        """Add the repulsion of every obstacle to ``out`` (shape (N, d)); raise on contact."""
        for g, rows, dist, off, s in self._in_range(r):
            f = self._magnitude(s) / dist
            np.add.at(out, rows, (off * f[:, None]) @ g.P)

    def force(self, r: np.ndarray) -> np.ndarray:
        out = np.zeros_like(np.asarray(r, dtype=float))
        self.add_force(r, out)
        return out

    def force_brute(self, r: np.ndarray) -> np.ndarray:
        """The same force by all N x M pairs (the reference of the neighbour-search test)."""
        r = np.asarray(r, dtype=float)
        out = np.zeros_like(r)
        for g in self._groups:
            q = r @ g.P.T
            off = q[:, None, :] - g.centres[None]
            D = np.sqrt((off ** 2).sum(-1))
            s = D - g.radii[None]
            if np.any(s <= 0):
                raise ObstacleContact("contact (brute force)")
            mag = np.where(s < self.repulsion.range, self._magnitude(s), 0.0) / D
            out += ((off * mag[..., None]).sum(1)) @ g.P
        return out


    def normal_stiffness(self, r: np.ndarray):
        """The repulsion's normal stiffness at ``r`` (shape (N, d)): (rows, S) with S of shape (m, d, d),

            S_j = sum over the obstacles within range of bead j of  -f'(s) n n^T,
            -f'(s) = A p (l / s - 1)^(p - 1) l / s^2  (>= 0),

        n the unit outward normal (in the plane normal to a cylinder's axis); ``rows`` the m beads
        (0-based) that feel an obstacle.  This is the positive semi-definite (stiff) part of the
        force's Jacobian dF/dr = f'(s) n n^T + (f(s) / D) (I - n n^T); the linearly implicit steps
        (:class:`ImplicitObstacleSBDF2`) take -S into their implicit operator.  The tangential part
        f / D (I - n n^T) (D the distance to the centre or axis, >= R) is bounded by A (l/s-1)^p / R,
        not stiff in the same way (1/s^2 against 1/s^3), and stays explicit.  Raises
        :class:`ObstacleContact` on contact."""
        r = np.asarray(r, dtype=float)
        d = r.shape[1]
        rep = self.repulsion
        rows_all, blocks = [], []
        for g, rows, dist, off, sa in self._in_range(r):
            y = rep.range / sa - 1.0
            kn = rep.strength * rep.exponent * y ** (rep.exponent - 1.0) * rep.range / (sa * sa)
            n = (off / dist[:, None]) @ g.P  # (m, d) unit normals in the bead's space
            rows_all.append(rows)
            blocks.append(kn[:, None, None] * n[:, :, None] * n[:, None, :])
        if not rows_all:
            return np.zeros(0, dtype=np.int64), np.zeros((0, d, d))
        rows = np.concatenate(rows_all)
        B = np.concatenate(blocks)
        mask = np.zeros(r.shape[0], dtype=bool)
        mask[rows] = True
        u = np.flatnonzero(mask)
        S = np.zeros((u.size, d, d))
        np.add.at(S, (np.cumsum(mask) - 1)[rows], B)
        return u, S


# ---- fields of posts --------------------------------------------------------------------------
def field_posts(scene: Scene) -> tuple:
    """The posts of ``scene.obstacle_field`` as :class:`Obstacle` entries (discs in 2-D, cylinders
    along the field's axis in 3-D), in the (x, z) plane around the tether.

    Square lattice: offset + a (i, j); hexagonal: offset + i (0, a) + j (a sqrt(3)/2, a/2) (one
    lattice vector along k, the initial filament's direction), default offsets (a/2, a/2) and
    (a sqrt(3)/4, 0), which leave a straight channel along k through the tether.  Random:
    round(density (2 extent)^2) posts, uniform, seeded; a post that would overlap an earlier one or
    come within radius + range of the initial straight filament is dropped.

    Raises
    ------
    SceneError
        A lattice post's core holds the tether or a bead of the straight initial filament.
    """
    fd: ObstacleField | None = scene.obstacle_field
    if fd is None or fd.lattice is None:
        return ()
    return _field_posts(fd, scene.effects.dimension, scene.filament.links * scene.filament.b)


@functools.lru_cache(maxsize=16)
def _field_posts(fd: ObstacleField, d: int, L: float) -> tuple:
    """:func:`field_posts` of a field (frozen, hashable), dimension and filament length, kept for the
    last few fields: a study builds several flow maps of one scene (a random field of ~900 posts
    took ~0.6 s a build)."""
    R = fd.radius
    if fd.lattice in ("square", "hexagonal"):
        a = fd.spacing
        ext = fd.extent if fd.extent is not None else L + a
        if fd.lattice == "square":
            off = fd.offset if fd.offset is not None else (a / 2, a / 2)
            e1, e2 = np.array([a, 0.0]), np.array([0.0, a])
        else:
            off = fd.offset if fd.offset is not None else (a * math.sqrt(3) / 4, 0.0)
            e1, e2 = np.array([0.0, a]), np.array([a * math.sqrt(3) / 2, a / 2])
        n = int(math.ceil(2 * ext / min(a, a * math.sqrt(3) / 2))) + 2
        i, j = np.meshgrid(np.arange(-n, n + 1), np.arange(-n, n + 1), indexing="ij")
        pts = np.array(off)[None] + i.reshape(-1, 1) * e1 + j.reshape(-1, 1) * e2
        pts = pts[(np.abs(pts[:, 0]) <= ext) & (np.abs(pts[:, 1]) <= ext)]
        # clearance of the straight initial filament (x = 0, 0 <= z <= L)
        zc = np.clip(pts[:, 1], 0.0, L)
        clear = np.hypot(pts[:, 0], pts[:, 1] - zc) - R
        if np.any(clear <= 0):
            p = pts[int(np.argmin(clear))]
            raise SceneError(f"obstacle_field: the {fd.lattice} lattice has a post (centre (x, z) = ({p[0]:.4g}, "
                             f"{p[1]:.4g}), radius {R}) on the tether or the initial straight filament; change "
                             "obstacle_field.offset or spacing", name="obstacle_field.offset", value=fd.offset)
    else:
        ext = fd.extent if fd.extent is not None else L + 4.0 / math.sqrt(fd.density)
        rng = np.random.default_rng(fd.seed)
        n = int(round(fd.density * (2 * ext) ** 2))
        cand = rng.uniform(-ext, ext, size=(n, 2))
        kept = np.empty((len(cand), 2))  # the posts kept so far: kept[:m] (one array, not a list per test)
        m = 0
        rng_range = fd.repulsion.range
        for p in cand:
            zc = min(max(p[1], 0.0), L)
            if math.hypot(p[0], p[1] - zc) - R < rng_range:
                continue
            if m and np.min(np.hypot(*(kept[:m] - p).T)) < 2 * R:
                continue
            kept[m] = p
            m += 1
        pts = kept[:m].copy()
    out = []
    for k, (x, z) in enumerate(pts):
        if d == 2:
            out.append(Obstacle("disc", (float(x), float(z)), R, where=f"obstacle_field[{k}]"))
        else:
            c = [0.0, 0.0, 0.0]
            plane = [ax for ax in (0, 1, 2) if ax != "xyz".index(fd.axis)]
            # the posts stand in the plane normal to the axis: (x, z) for axis y
            c[plane[0]], c[plane[1]] = float(x), float(z)
            out.append(Obstacle("cylinder", tuple(c), R, axis=fd.axis, where=f"obstacle_field[{k}]"))
    return tuple(out)


def obstacle_term(scene: Scene) -> ObstacleSet | None:
    """The :class:`ObstacleSet` of the scene's ``[[obstacles]]`` and ``[obstacle_field]``, or None."""
    obs = tuple(scene.obstacles) + field_posts(scene)
    if not obs:
        return None
    rep = scene.obstacle_field.repulsion if scene.obstacle_field is not None else Repulsion()
    return ObstacleSet(obstacles=obs, repulsion=rep, dimension=scene.effects.dimension)


def obstacle_model(scene: Scene, kappa: float = 1.0, term: ObstacleSet | None = None):
    """The scene's chain model with its obstacle term (``term``, default :func:`obstacle_term`)
    appended (``build_model(obstacles=...)``)."""
    from wavefamily.chain.model import build_model

    f, e = scene.filament, scene.effects
    v_s = None if e.h is None else e.h * f.f_k / f.nu
    wall = None if e.wall is None else (e.wall.strength, e.wall.width)
    return build_model(links=f.links, b=f.b, C=f.C, f_k=f.f_k, nu=f.nu, dimension=e.dimension, v_s=v_s,
                       wall=wall, kappa=kappa, end_drag=f.end_drag,
                       obstacles=term if term is not None else obstacle_term(scene))


# ---- linearly implicit repulsion ---------------------------------------------------------------
def _implicit_solve(model, S_rows, S, a: float, c: float, z: np.ndarray) -> np.ndarray:
    """x of (a W + c K + c S) x = z for z of shape (N, d): K the bending matrix (the same on every
    coordinate), S the per-bead d x d normal stiffness blocks at the beads ``S_rows``.

    The beads' coordinates are interleaved (index j d + alpha), so the matrix is symmetric positive
    definite and banded with kd = 2 d super-diagonals (K couples beads up to two apart, S the
    coordinates of one bead): LAPACK dpbtrf/dpbtrs on an (2d + 1, N d) band, O(N d^3) work per step."""
    from scipy.linalg import lapack

    N, d = z.shape
    n, kd = N * d, 2 * d
    cache = model.__dict__.setdefault("_obstacle_band_cache", {})
    base = cache.get((a, c))
    if base is None:  # a W + c K in interleaved band storage, once per (a, c)
        base = np.zeros((kd + 1, n))
        k0, k1, k2 = model.bending.bands
        for al in range(d):
            base[kd, al::d] = a * model.w + c * k0
            base[kd - d, d + al::d] = c * k1
            base[kd - 2 * d, 2 * d + al::d] = c * k2
        cache[(a, c)] = base
    ab = base.copy()
    for al in range(d):
        for be in range(al, d):
            ab[kd + al - be, S_rows * d + be] += c * S[:, al, be]
    chol, info = lapack.dpbtrf(ab)
    if info != 0:
        raise ProjectionFailed(f"the linearly implicit obstacle operator is not positive definite (LAPACK dpbtrf "
                               f"info={info})")
    x, info = lapack.dpbtrs(chol, z.reshape(n, 1))
    return x.reshape(N, d)


class CObstacleStep:
    """The compiled obstacle step (``_obstacle_kernel.c``'s ``obstacle_run``, built and loaded by
    :func:`wavefamily.chain.accel.load_obstacle`) bound to one :class:`ImplicitObstacleSBDF2`: ``n`` of its
    steps, each followed by :class:`ContactCheckedStepper`'s contact check, in one C call (the
    numpy step's arithmetic without its ~150 numpy calls a step).  :meth:`run` returns the state
    after the steps that succeeded; the step that failed (contact, a failed projection or implicit
    operator, the wall) is for the numpy path to redo (it raises or is rescued by substeps).

    Raises OSError (no compiler, a failed build) or ValueError (a model or obstacle set the kernel
    does not know: terms other than motor, flow, wall and one obstacle set; a group without a cell
    list; ``search="tree"``) from the constructor; then the numpy step runs."""

    _ARR = ("r", "r_old", "d", "d_old", "lam", "lam_old", "g")

    def __init__(self, integ):
        from wavefamily.chain import accel
        from wavefamily.chain.model import Flow, Motor, Wall

        m, obs = integ.model, integ.obstacles
        kinds = [type(t) for t in m.terms]
        if (kinds.count(Motor) != 1 or sum(isinstance(t, ObstacleSet) for t in m.terms) != 1
                or any(k not in (Motor, Flow, Wall, ObstacleSet) for k in kinds) or kinds.count(Wall) > 1
                or kinds.count(Flow) > 1 or obs not in m.terms):
            raise ValueError("the model has terms the compiled obstacle step does not know")
        if obs.search != "cells" or any(g.cand is None for g in obs._groups):
            raise ValueError("the compiled obstacle step needs the cell lists (search='cells')")
        self.fn = accel.load_obstacle()
        N, D = m.N, m.dimension
        self.N, self.D = N, D
        ng = len(obs._groups)
        gi = np.zeros((ng, 6), dtype=np.int64)
        gd = np.zeros((ng, 13))
        keep = []
        for i, g in enumerate(obs._groups):
            p = g.centres.shape[1]
            gi[i, :3] = (p, g.cand.shape[1], g.centres.shape[0])
            gi[i, 3:3 + p] = g.shape
            gd[i, 0] = g.cutoff
            gd[i, 1:1 + p] = g.lo
            gd[i, 4:4 + p * D] = np.asarray(g.P, dtype=float).ravel()
            keep.append((np.ascontiguousarray(g.cand, dtype=np.int64), np.ascontiguousarray(g.padded, dtype=float),
                         np.ascontiguousarray(g.radii, dtype=float)))
        cap = N * int(sum(g.cand.shape[1] for g in obs._groups))
        gcand = np.array([k[0].ctypes.data for k in keep], dtype=np.uintp)
        gcent = np.array([k[1].ctypes.data for k in keep], dtype=np.uintp)
        grad = np.array([k[2].ctypes.data for k in keep], dtype=np.uintp)
        ND = N * D
        c = 2.0 * integ.dt / 3.0  # the projection's c, as SBDF2._general_finish
        ndw, offw, cw = (np.ascontiguousarray(a, dtype=float).ravel() for a in m._scaled_inv_w(c))
        k0, k1, k2 = (np.ascontiguousarray(b if b.size else np.zeros(1), dtype=float) for b in m.bending.bands)
        chol = np.ascontiguousarray(integ._solve._chol, dtype=float)
        w = np.ascontiguousarray(m.w, dtype=float)
        self.st = {k: np.empty(N) if k.startswith("lam") else np.empty((N, D)) for k in self._ARR}
        work = np.empty(9 * ND + 2 * ND * D + 2 * cap * D + 6 * N + (2 * D + 1) * ND)
        iwork = np.zeros(2 * cap + N + 8, dtype=np.intc)
        self._keep = (keep, gi, gd, gcand, gcent, grad, ndw, offw, cw, k0, k1, k2, chol, w, work, iwork)
        ptrs = ([self.st[k].ctypes.data for k in self._ARR]
                + [a.ctypes.data for a in (w, chol, k0, k1, k2, ndw, offw, cw, work, iwork, gi, gd, gcand, gcent,
                                           grad)])
        self.ptrs = np.array(ptrs, dtype=np.uintp)
        wall = m._wall
        w_on, w_A, w_l = (1, float(wall.strength), float(wall.width)) if wall is not None else (0, 0.0, 1.0)
        self.ip = np.array([N, D, w_on, 20, 0, 0, ng, cap], dtype=np.intc)  # 20: ChainModel._project's max_iter
        rep = obs.repulsion
        self.par = np.array([2.0 * integ.dt, 0.5 * m.f_k, m._v_s, w_A, w_l, m.b * m.b, 1e-12 * m.b * m.b,
                             float(rep.strength), float(rep.range), float(rep.exponent)])
        self.cnt = np.zeros(6, dtype=np.int64)
        self._args = tuple(a.ctypes.data for a in (self.ptrs, self.ip, self.par, self.cnt))

    def run(self, state: dict, n: int):
        """(state after the steps taken, steps taken, Newton iterations, force evaluations, implicit
        steps, code of the failed step or 0); ``state`` needs r_old (past the first step)."""
        st = self.st
        for k in self._ARR[:-1]:
            np.copyto(st[k], state[k])
        g = state.get("g")
        if g is not None:
            np.copyto(st["g"], g)
        self.ip[4], self.ip[5] = n, g is not None
        self.fn(*self._args)
        steps, newton, rhs, impl, code, have_g = (int(x) for x in self.cnt)
        if steps:
            new = {k: v.copy() for k, v in st.items()}
            new["u_old"] = state.get("u_old")
        elif have_g and g is None:
            new = {**state, "g": st["g"].copy()}
        else:
            new = state
        return new, steps, newton, rhs, impl, code


def _obstacle_kernel(integ, kernel):
    """(CObstacleStep or None, kernel that runs, note) for ``ImplicitObstacleSBDF2(kernel=...)``."""
    from wavefamily.chain import accel

    if accel.requested(kernel) != "c":
        return None, "numpy", ""
    try:
        return CObstacleStep(integ), "c", ""
    except (OSError, ValueError) as exc:
        return None, "numpy", str(exc)


def _implicit_integrators():
    from wavefamily.chain.integrators import SBDF2, IMEXEuler

    class ImplicitObstacleIMEXEuler(IMEXEuler):
        """IMEX Euler with the obstacle repulsion's normal stiffness S(r_n) (:meth:`ObstacleSet.normal_stiffness`)
        in the implicit operator (linearly implicit: one linear solve, no Newton iteration):

            (W + dt (K + S_n)) r* = W (r_n + dt g_n) + dt S_n r_n,   then the projection,

        i.e. the repulsion F(r_{n+1}) ~ F(r_n) - S_n (r_{n+1} - r_n).  Order 1 (the scheme is IMEX Euler
        for the splitting f = (f + W^-1 S_n r) - W^-1 S_n r with S_n frozen over the step).  Without a
        bead in range S = 0 and the step is IMEX Euler's, with its constant factorisation."""

        name = "imex_euler"

        def __init__(self, model, dt: float, obstacles: "ObstacleSet"):
            super().__init__(model, dt)
            self.obstacles = obstacles
            self.n_implicit = 0

        def step(self, state: dict) -> dict:
            m, dt = self.model, self.dt
            r, lam = state["r"], state["lam"]
            rows, S = self.obstacles.normal_stiffness(r)
            if rows.size == 0:
                return super().step(state)
            e = m.links(r)
            g = m.nonstiff_velocity(r) + m._apply_tension(lam, e) / m.w[:, None]
            z = m.w[:, None] * (r + dt * g)
            z[rows] += dt * np.einsum("mab,mb->ma", S, r[rows])
            r_new, mu, it = m.project(_implicit_solve(m, rows, S, 1.0, dt, z), e, dt)
            self.n_steps += 1
            self.n_rhs += 1
            self.n_newton += it
            self.n_implicit += 1
            return {"r": r_new, "lam": lam + mu}

    class ImplicitObstacleSBDF2(SBDF2):
        """SBDF2 with the obstacle repulsion's normal stiffness in the implicit operator (linearly
        implicit, Eq. microtubule discretised with the obstacle term)::

            (3 W + 2 dt (K + S_n)) r* = W (4 r_n - r_{n-1}) + 2 dt W (2 g_n - g_{n-1} + W^-1 G^T lam_hat)
                                        + 2 dt S_n (2 r_n - r_{n-1}),

        then the projection onto the links.  S_n = S(r_n) (:meth:`ObstacleSet.normal_stiffness`) is
        frozen over the step, so this is SBDF2 for the splitting f = (f + W^-1 S_n r) - W^-1 S_n r:
        the extra term is S_n (r_{n+1} - 2 r_n + r_{n-1}) = O(dt^2), and the order stays 2
        (tests/test_obstacles.py::test_implicit_repulsion_order_near_a_post).  The stiff normal
        rate -f'(s) / w ~ 2 A l^2 / (w s^3) of the explicit treatment (stable only for
        dt ~< s^3 / (A l^2)) is then implicit.  g_{n-1} is kept from the previous step (one force
        evaluation per step instead of two; recomputed when the state comes from elsewhere, to
        the same bits).  A step without a bead in range is SBDF2's."""

        name = "sbdf2"

        def __init__(self, model, dt: float, obstacles: "ObstacleSet", kernel: str | None = None):
            """``kernel``: "numpy" (the reference) or "c" (:class:`CObstacleStep`, the compiled step;
            agrees with numpy to rounding); default $WAVEFAMILY_CHAIN_KERNEL, else "numpy".  "c"
            falls back to numpy (``self.kernel`` says which runs, ``kernel_note`` why) when the
            kernel cannot be built or does not know the model."""
            super().__init__(model, dt, kernel="numpy")
            self.obstacles = obstacles
            self._euler = ImplicitObstacleIMEXEuler(model, dt, obstacles)
            self.n_implicit = 0
            self._cobst, self.kernel, self.kernel_note = _obstacle_kernel(self, kernel)

        def run_steps(self, state: dict, n: int):
            """Up to ``n`` compiled steps (each contact-checked) from ``state`` (past the first step):
            (state, steps taken); fewer than ``n`` means the next step failed in C and must be
            redone by :meth:`step` (numpy, which raises or is rescued)."""
            new, steps, newton, rhs, impl, _ = self._cobst.run(state, n)
            self.n_steps += steps
            self.n_rhs += rhs
            self.n_newton += newton
            self.n_implicit += impl
            return new, steps

        def step(self, state: dict) -> dict:
            new = super().step(state)
            if state["r_old"] is None:
                self.n_implicit += self._euler.n_implicit
                self._euler.n_implicit = 0
            return new

        def _step_general(self, state: dict) -> dict:
            if self._cobst is not None:
                new, steps = self.run_steps(state, 1)
                if steps == 1:
                    return new
                state = new  # (with g_old if the kernel evaluated it: the same arithmetic)
            m, dt = self.model, self.dt
            r, r_old = state["r"], state["r_old"]
            rhs, g, lam_hat, e_hat = self._general_rhs(state, state.get("g"))
            rows, S = self.obstacles.normal_stiffness(r)
            if rows.size == 0:
                x = self._solve(rhs)
            else:
                z = m.w[:, None] * rhs
                z[rows] += (2.0 * dt) * np.einsum("mab,mb->ma", S, 2.0 * r[rows] - r_old[rows])
                x = _implicit_solve(m, rows, S, 3.0, 2.0 * dt, z)
                self.n_implicit += 1
            return {**self._general_finish(state, x, lam_hat, e_hat), "g": g}

        def counters(self) -> dict:
            c = super().counters()
            c["implicit_obstacle_steps"] = self.n_implicit
            return c

    return ImplicitObstacleIMEXEuler, ImplicitObstacleSBDF2


ImplicitObstacleIMEXEuler, ImplicitObstacleSBDF2 = _implicit_integrators()

#: how the obstacle repulsion enters the step: "implicit" (the default of the implicit integrators:
#: its normal stiffness in the implicit operator, :class:`ImplicitObstacleSBDF2`) or "explicit" (a
#: force term like the wall, extrapolated; RK4 is always explicit)
TREATMENTS = ("implicit", "explicit")


def obstacle_integrator(name: str, model, dt: float, obstacles: "ObstacleSet", treatment: str = "implicit",
                        kernel: str | None = None):
    """The integrator ``name`` (rk4 | imex_euler | sbdf2) of a model with the obstacle term ``obstacles``:
    with ``treatment="implicit"`` the linearly implicit SBDF2 / IMEX Euler of this module, else (and
    for rk4) ``wavefamily.chain.integrators.INTEGRATORS[name]`` (the repulsion explicit).  ``kernel``:
    the implicit SBDF2's (``ImplicitObstacleSBDF2(kernel=...)``; default $WAVEFAMILY_CHAIN_KERNEL)."""
    from wavefamily.chain.integrators import INTEGRATORS

    treatment = choice("treatment", treatment, TREATMENTS)
    if treatment == "implicit" and name == "sbdf2":
        return ImplicitObstacleSBDF2(model, dt, obstacles, kernel=kernel)
    if treatment == "implicit" and name == "imex_euler":
        return ImplicitObstacleIMEXEuler(model, dt, obstacles)
    return INTEGRATORS[name](model, dt)


def integrator_for(model, name: str, dt: float, treatment: str = "implicit"):
    """The integrator ``name`` for ``model``: :func:`obstacle_integrator` when the model has an
    :class:`ObstacleSet` term (the linearly implicit repulsion by default), else
    ``INTEGRATORS[name](model, dt)`` -- a drop-in for ``INTEGRATORS[name](model, dt)`` in code that
    builds steps for any scene (``wavefamily.chain.simulate``: see docs/chaos.md)."""
    from wavefamily.chain.integrators import INTEGRATORS

    obs = next((t for t in getattr(model, "terms", ()) if isinstance(t, ObstacleSet)), None)
    if obs is None:
        return INTEGRATORS[name](model, dt)
    return obstacle_integrator(name, model, dt, obs, treatment)


# ---- contact-checked steps ----------------------------------------------------------------------
class ContactCheckedStepper:
    """An integrator (``INTEGRATORS[name](model, dt)``) whose steps never end with a bead in a core.

    A step whose result has a bead inside a core, or that meets one in a stage, or whose constraint
    projection fails (the repulsion is stiff near contact), is refused and redone
    as 4 substeps of dt / 4 (each checked the same way, down to ``max_depth`` = 3 levels, dt / 64);
    the multistep history is then rebuilt at spacing dt (SBDF2: r_old = the state before the step).
    ``n_reduced`` counts the reduced steps.
    """

    def __init__(self, name: str, model, dt: float, obstacles: ObstacleSet, max_depth: int = 3, _depth: int = 0,
                 treatment: str = "implicit", kernel: str | None = None):
        self.inner = obstacle_integrator(name, model, dt, obstacles, treatment, kernel)
        self.kernel = getattr(self.inner, "kernel", "numpy") if isinstance(self.inner, ImplicitObstacleSBDF2) \
            else "numpy"
        self._kernel_req = kernel
        self.treatment = treatment if name != "rk4" else "explicit"
        self.name, self.model, self.dt, self.obstacles = name, model, self.inner.dt, obstacles
        self.explicit, self.order = self.inner.explicit, self.inner.order
        self.max_depth, self._depth = max_depth, _depth
        self._sub = None
        self.n_reduced = 0

    @property
    def n_steps(self):
        return self.inner.n_steps + (self._sub.n_steps if self._sub else 0)

    def start(self, r0, lam=None):
        self.obstacles.check(np.asarray(r0))
        return self.inner.start(r0) if self.name == "rk4" else self.inner.start(r0, lam)

    def step(self, st: dict) -> dict:
        try:
            new = self.inner.step(st)
            self.obstacles.check(new["r"])
            return new
        except ProjectionFailed as exc:  # ObstacleContact included; a projection that fails near
            if self._depth >= self.max_depth:  # contact (the repulsion is stiff there) is reduced alike
                if isinstance(exc, ObstacleContact):
                    raise
                gap, bead, ob = self.obstacles.min_gap(np.asarray(st["r"]))
                raise ProjectionFailed(f"{exc} (even at dt / {4 ** self.max_depth:g}; nearest obstacle: bead "
                                       f"{bead + 1} at gap {gap:.3g} from obstacle {ob}: the explicit repulsion "
                                       "is stiff near contact)") from None
        if self._sub is None:
            self._sub = ContactCheckedStepper(self.name, self.model, self.dt / 4, self.obstacles, self.max_depth,
                                              self._depth + 1, self.treatment, self._kernel_req)
        s = self._sub.start(st["r"], st.get("lam"))
        for _ in range(4):
            s = self._sub.step(s)
        self.n_reduced += 1
        if self.name == "rk4":
            return {"r": s["r"]}
        if self.name == "imex_euler":
            return {"r": s["r"], "lam": s["lam"]}
        from wavefamily.chain.integrators import SBDF2

        return SBDF2.from_history(self.model, s["r"], st["r"], s["lam"], st["lam"])

    def run(self, st: dict, n: int) -> dict:
        """``n`` calls of :meth:`step` from ``st``: with the compiled step (``kernel == "c"``, past the
        first step) in runs of compiled steps, each step that fails there redone by :meth:`step`
        (the numpy step, its contact check and substeps), so the steps are :meth:`step`'s."""
        if self.kernel != "c" or st.get("r_old") is None:
            for _ in range(n):
                st = self.step(st)
            return st
        left = n
        while left > 0:
            st, done = self.inner.run_steps(st, left)
            left -= done
            if left > 0:
                st = self.step(st)
                left -= 1
        return st

    @property
    def n_reduced_total(self) -> int:
        """Reduced steps at this level and inside the substeps (a substep can be reduced again)."""
        return self.n_reduced + (self._sub.n_reduced_total if self._sub else 0)

    def counters(self) -> dict:
        c = self.inner.counters()
        c["reduced_steps"] = self.n_reduced
        c["implicit_obstacle_steps"] = getattr(self.inner, "n_implicit", 0)
        return c


def _orbit_chain_system():
    from wavefamily.orbits.chain import ChainSystem

    return ChainSystem


class ObstacleChainSystem(_orbit_chain_system()):
    """:class:`wavefamily.orbits.ChainSystem` of a scene with obstacles: the model has the
    obstacle term, every step is contact-checked (:class:`ContactCheckedStepper`), and there is no
    continuous symmetry (the obstacles break the rotations)."""

    def __init__(self, scene: Scene, steps: int, integrator: str | None = None, treatment: str = "implicit",
                 kernel: str | None = None):
        """``kernel``: the implicit SBDF2's (:class:`ImplicitObstacleSBDF2`): "c" (compiled), "numpy"
        (the reference) or None ($WAVEFAMILY_CHAIN_KERNEL, else numpy); :attr:`kernel` says which runs."""
        super().__init__(scene, steps, integrator)
        self.treatment = choice("treatment", treatment, TREATMENTS)
        if kernel is not None:
            kernel = choice("kernel", kernel, ("c", "numpy"))
        self._obst_kernel = kernel
        # the model ChainSystem built (model_of: obstacle_model of the scene) holds the obstacle term
        self.obstacle_set = next((t for t in self.model.terms if isinstance(t, ObstacleSet)), None)
        if self.obstacle_set is None:
            raise SceneError(f"scene {scene.name!r} names no obstacles", name="obstacles")
        self.group_dim = 0
        self.has_symmetry = False
        self._cache = {}
        self._reduced_gone = 0
        probe = self._stepper(scene.run.dt)
        self.kernel = probe.kernel
        self.kernel_note = getattr(probe.inner, "kernel_note", "")

    def flow(self, x, T):
        """phi^T(x): M contact-checked steps of length T/M from the packed state x
        (:meth:`ContactCheckedStepper.run`: compiled where it can be, the numpy step otherwise)."""
        from wavefamily.orbits.core import FlowFailed

        if not (T > 0 and math.isfinite(T)):
            raise FlowFailed(f"shooting time T = {T!r} is not positive")
        integ = self._stepper(T / self.steps)
        st = self.unpack(np.asarray(x, dtype=float))
        try:
            st = integ.run(st, self.steps)
        except (ProjectionFailed, WallContact) as exc:
            raise FlowFailed(str(exc)) from None
        y = self.pack(st)
        if not np.all(np.isfinite(y)):
            raise FlowFailed("the chain state became non-finite")
        return y

    @property
    def n_reduced(self) -> int:
        """Steps refused (contact, failed projection) and redone as substeps, over every step size used;
        counted since construction (a cleared stepper cache keeps its count in ``_reduced_gone``)."""
        return self._reduced_gone + sum(s.n_reduced_total for s in self._cache.values())

    def _stepper(self, dt: float):
        integ = self._cache.get(dt)
        if integ is None:
            if len(self._cache) > 6:
                self._reduced_gone += sum(s.n_reduced_total for s in self._cache.values())
                self._cache.clear()
            integ = self._cache[dt] = ContactCheckedStepper(self.integrator, self.model, dt, self.obstacle_set,
                                                            treatment=self.treatment, kernel=self._obst_kernel)
        return integ
