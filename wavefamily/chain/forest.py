"""Many tethered filaments: per-filament chains, their tethers, the combined state, and a run.

A forest is F chains (each a :class:`wavefamily.chain.model.ChainModel`: its own N, b, C, f_k,
wall and flow terms) tethered at ``anchors`` (F, d); filament f's beads are stored relative to
its anchor, stacked filament after filament into one state r of shape (n, d), n = sum N_f.
The filaments interact only through what is named:

* ``steric``: :class:`wavefamily.chain.steric.Steric` (soft repulsion of beads of different
  filaments, optionally self-avoidance), an explicit force;
* ``drag="rpy"`` (or ``"rft"``): a dense mobility through which the filaments interact
  (:class:`wavefamily.hydro.filament.HydroEuler`, O(n^2) memory, O((n d)^3) per step);
  ``drag="local"`` is the paper's local drag, stepped filament by filament with each chain's own
  banded implicit solve and projection (:class:`ForestLocalEuler`, O(n) per step).

A one-filament forest with local drag and no steric term takes the same steps as
:class:`wavefamily.chain.integrators.IMEXEuler` (tests/test_forest.py: to rounding).

Walls: a wall term acts on each bead's x (the model's coordinate), so tethers of a forest with a
wall must sit on the plane x = 0 (anchors[:, 0] == 0); the hydrodynamic wall is x = -width.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from wavefamily._validate import Budget, BudgetExceeded, ValidationError, array_real, boolean, choice, integer, real
from wavefamily.chain.integrators import _LinearSolve
from wavefamily.chain.model import ProjectionFailed, WallContact
from scipy.linalg import lapack
from wavefamily.errors import SolverError

__all__ = ["ForestLocalEuler", "simulate_forest", "ForestResult", "lattice_anchors", "straight_state",
           "tangent_phase", "ForestScene", "FilamentSpec", "ForestSpec", "simulate_forest_scene"]


class _Stack:
    """Stacking of F filaments' rows into one state (n, d), n = sum N_f, each relative to its anchor.

    The helpers every multi-filament stepper shares (ForestLocalEuler, and HydroEuler with its
    subclasses by inheritance; no dense matrix is built here: O(n) memory): ``split``,
    ``links``, ``world``, ``forces`` (motor + wall + extra, no bending, no tension), ``starts``,
    ``anchors`` (F, d), ``n``, ``models``.
    """

    def __init__(self, models, anchors=None, extra_force=None):
        models = list(models) if isinstance(models, (list, tuple)) else [models]
        if not models:
            raise ValidationError("models", models, "a non-empty list of ChainModel")
        d = models[0].dimension
        if any(m.dimension != d for m in models):
            raise ValidationError("models", [m.dimension for m in models], "models of one dimension")
        F = len(models)
        self.models = models
        self.anchors = np.zeros((F, d)) if anchors is None else array_real("anchors", anchors, shape=(F, d))
        self.extra_force = extra_force
        sizes = [m.N for m in models]
        self.sizes = np.array(sizes, dtype=int)
        self.starts = np.concatenate(([0], np.cumsum(sizes)[:-1])).astype(int)
        self.n = int(sum(sizes))
        self._anchor_rows = np.repeat(self.anchors, sizes, axis=0)

    def split(self, a: np.ndarray) -> list:
        """The stacked rows of ``a`` per filament."""
        return np.split(a, self.starts[1:])

    def links(self, r: np.ndarray) -> np.ndarray:
        """Link vectors of every filament, stacked (n, d): link 0 of each runs from its anchor."""
        dl = r.copy()
        dl[1:] -= r[:-1]
        dl[self.starts] = r[self.starts]
        return dl

    def world(self, r: np.ndarray) -> np.ndarray:
        """Bead positions in the scene (anchor + relative), shape (n, d)."""
        return r + self._anchor_rows

    def forces(self, r: np.ndarray) -> np.ndarray:
        """Motor, wall and extra (steric) forces on every bead, stacked (n, d); no bending, no tension."""
        F = np.concatenate([m.explicit_force(x, include_bending=False) for m, x in zip(self.models, self.split(r))])
        if self.extra_force is not None:
            F += self.extra_force(self.world(r))
        return F

    def start(self, r0, lam=None) -> dict:
        """Initial state from the stacked beads ``r0`` (n, d); ``lam`` defaults to each filament's
        velocity-level multipliers."""
        r0 = np.array(r0, dtype=float)
        if r0.shape != (self.n, self.models[0].dimension):
            raise ValidationError("initial", f"<array of shape {r0.shape}>",
                                  f"the stacked beads, shape ({self.n}, {self.models[0].dimension})")
        if lam is None:
            lam = np.concatenate([m.multipliers(x) for m, x in zip(self.models, self.split(r0))])
        return {"r": r0, "lam": np.array(lam, dtype=float)}


def _model_key(m):
    """Filaments with equal keys have the same step operators and may be stacked into one array."""
    return (m.N, m.b, m.C, m.f_k, m.nu, m.dimension, m.end_drag, m.kappa, repr(m.terms))


class _StackedGroup:
    """G filaments of one model (motor, flow, wall terms only) stepped as arrays of shape (G, N, d):
    one banded Cholesky factor with G d right-hand sides, one block-tridiagonal Newton projection.

    The arithmetic is IMEXEuler's, element for element: the block-diagonal tridiagonal system of the
    G filaments has zero couplings between blocks, so LAPACK's dgtsv eliminates each block as it would
    alone; a filament whose links have converged gets a zero right-hand side (its multipliers stay)."""

    def __init__(self, model, rows: np.ndarray, G: int, dt: float):
        self.m = model
        self.rows = rows  # (G N,) row indices into the stacked state, filament-major; None: all rows in order
        self.G = G
        self.dt = dt
        self.solve = _LinearSolve(model, 1.0, dt)
        self.w = model.w[None, :, None]
        self.inv_w = model._inv_w[None, :, None]
        self.half = 0.5 * model.f_k
        motors = [t for t in model.terms if type(t).__name__ == "Motor"]
        self.has_motor = bool(motors)
        self.wall = model._wall
        self.v_s = model._v_s
        neg_diag_w, off_w, c_w = model._scaled_inv_w(dt)
        self._ndw, self._offw, self._cw = neg_diag_w[None, :, None], off_w[None, :, None], c_w[None]

    def step(self, X, L, ext, tol=1e-12, max_iter=20):
        """One IMEX Euler step of the group: X (G, N, d) relative beads, L (G, N) multipliers, ext
        (G, N, d) or None.  Returns (X_new, L_new, Newton iterations summed over the filaments)."""
        G, N, d = X.shape
        dt = self.dt
        e = np.empty_like(X)
        e[:, 0] = X[:, 0]
        np.subtract(X[:, 1:], X[:, :-1], out=e[:, 1:])
        # nonstiff_velocity: motor (+ wall) force / w, + flow; then the tension of L along e
        Fo = np.zeros_like(X)
        if self.has_motor:
            h = self.half
            Fo[:, 1:-1] -= h * (X[:, 2:] - X[:, :-2])
            Fo[:, 0] -= h * X[:, 1]
            Fo[:, -1] -= h * (X[:, -1] - X[:, -2])
        if self.wall is not None:
            Fo[..., 0] += self.wall.force_x(X[..., 0])
        g = Fo / self.w
        if self.v_s != 0.0:
            g[..., -1] += self.v_s
        t = L[:, :, None] * e
        f = -t
        f[:, :-1] += t[:, 1:]
        g = g + f / self.w
        if ext is not None:
            g = g + ext / self.w
        y = X + dt * g
        # banded implicit bending solve, all filaments as right-hand sides of one factor
        z = (self.w * y).transpose(1, 0, 2).reshape(N, G * d)
        r_star = self.solve.solve_w(z).reshape(N, G, d).transpose(1, 0, 2)
        return self._project(r_star, e, tol, max_iter)

    def _project(self, r_star, e, tol, max_iter):
        G, N, d = r_star.shape
        b2 = self.m.b * self.m.b
        lim = tol * b2
        E = np.empty((3,) + e.shape)
        np.multiply(e, self._ndw, out=E[0])
        np.multiply(e[:, 1:], self._offw, out=E[1, :, :-1])
        np.multiply(e[:, :-1], self._offw, out=E[2, :, 1:])
        E[1, :, -1] = 0.0
        E[2, :, 0] = 0.0
        lam = np.zeros((G, N))
        r = r_star
        d_ = np.empty_like(r)
        done = np.zeros(G, dtype=bool)
        its = np.zeros(G, dtype=int)
        for it in range(1, max_iter + 2):
            d_[:, 0] = r[:, 0]
            np.subtract(r[:, 1:], r[:, :-1], out=d_[:, 1:])
            g = np.einsum("gij,gij->gi", d_, d_)
            g -= b2
            if it > 1:
                now = ~done & (np.abs(g).max(axis=1) <= lim)
                its[now] = it - 1
                done |= now
                if done.all():
                    return r, lam, int(its.sum())
            if it > max_iter:
                break
            M = np.einsum("kgij,gij->kgi", E, d_).reshape(3, G * N)
            np.negative(g, out=g)
            g[done] = 0.0
            _, _, _, dlam, info = lapack.dgtsv(M[2, 1:], M[0], M[1, :-1], g.reshape(G * N), overwrite_dl=1,
                                               overwrite_d=1, overwrite_du=1, overwrite_b=1)
            if info != 0 or not math.isfinite(dlam.sum()):
                raise ProjectionFailed(f"tension system singular (LAPACK dgtsv info={info}); a filament "
                                       "has folded onto itself or the step is too large: reduce dt")
            lam += dlam.reshape(G, N)
            f = lam[:, :, None] * e
            t = -f
            t[:, :-1] += f[:, 1:]
            t *= self._cw
            r = r_star + t
        worst = int(np.argmax(np.where(done, -np.inf, np.abs(g).max(axis=1))))
        raise ProjectionFailed(f"constraint projection did not converge in {max_iter} Newton iterations "
                               f"(filament {worst} of a stacked group, max | |d|^2/b^2 - 1 | = "
                               f"{np.abs(g).max() / b2:.3g}); reduce dt")


class ForestLocalEuler:
    """IMEX Euler for F filaments with local drag: implicit banded bending solve and link projection
    per filament (IMEXEuler's step), plus an explicit coupling force ``extra_force(X)`` on the world
    positions X (n, d) of all beads (steric).  O(n) per step and O(n) memory.

    Filaments of one model (same N, b, C, f_k, nu, terms: every lattice or random forest) are stepped
    together as one array of shape (G, N, d) (:class:`_StackedGroup`: no Python loop over filaments);
    a model with other terms (obstacles) is stepped filament by filament (``stacked=False`` forces that
    reference path for all).  Both give IMEXEuler's numbers to rounding (tests/test_forest.py).
    State ``{"r": (n, d), "lam": (n,)}``."""

    name = "forest_local_euler"
    order = 1

    def __init__(self, models, dt: float, anchors=None, extra_force=None, *, stacked: bool = True):
        self._stack = _Stack(models, anchors, extra_force)
        self.models = self._stack.models
        self.dt = real("dt", dt, 0.0, lo_open=True)
        self.extra_force = extra_force
        self.stacked = boolean("stacked", stacked)
        self.n_steps = self.n_newton = 0
        groups: dict = {}
        self._single = []  # filaments stepped one by one (reference path)
        for f, m in enumerate(self.models):
            if self.stacked and m._fast_ok:
                groups.setdefault(_model_key(m), []).append(f)
            else:
                self._single.append(f)
        self._groups = []
        st, sz = self._stack.starts, self._stack.sizes
        for fs in groups.values():
            rows = np.concatenate([np.arange(st[f], st[f] + sz[f]) for f in fs])
            whole = len(fs) == len(self.models)  # every filament, in order: a reshape, no gather
            self._groups.append(_StackedGroup(self.models[fs[0]], None if whole else rows, len(fs), self.dt))
        self._solves = {f: _LinearSolve(self.models[f], 1.0, self.dt) for f in self._single}

    def __getattr__(self, name):  # split, links, world, starts, anchors, n, start, forces
        if name.startswith("__") or name == "_stack":
            raise AttributeError(name)
        return getattr(self._stack, name)

    def step(self, state: dict) -> dict:
        dt = self.dt
        r, lam = state["r"], state["lam"]
        ext = None if self.extra_force is None else self.extra_force(self._stack.world(r))
        out_r = np.empty_like(r)
        out_l = np.empty_like(lam)
        d = r.shape[1]
        for grp in self._groups:
            N, G = grp.m.N, grp.G
            if grp.rows is None:
                X, L = r.reshape(G, N, d), lam.reshape(G, N)
                E = None if ext is None else ext.reshape(G, N, d)
            else:
                X, L = r[grp.rows].reshape(G, N, d), lam[grp.rows].reshape(G, N)
                E = None if ext is None else ext[grp.rows].reshape(G, N, d)
            Xn, mu, it = grp.step(X, L, E)
            self.n_newton += it
            if grp.rows is None:
                out_r[:] = Xn.reshape(-1, d)
                out_l[:] = (L + mu).reshape(-1)
            else:
                out_r[grp.rows] = Xn.reshape(-1, d)
                out_l[grp.rows] = (L + mu).reshape(-1)
        for f in self._single:
            m = self.models[f]
            s = slice(self._stack.starts[f], self._stack.starts[f] + m.N)
            x, l = r[s], lam[s]
            e = m.links(x)
            g = m.nonstiff_velocity(x) + m._apply_tension(l, e) / m.w[:, None]
            if ext is not None:
                g = g + ext[s] / m.w[:, None]
            x_new, mu, it = m.project(self._solves[f](x + dt * g), e, dt)
            self.n_newton += it
            out_r[s] = x_new
            out_l[s] = l + mu
        self.n_steps += 1
        return {"r": out_r, "lam": out_l}


def lattice_anchors(nx: int, ny: int, spacing: float, dimension: int = 3) -> np.ndarray:
    """Tethers on a square lattice normal to the filaments' initial direction z: shape (nx ny, d).

    3-D: (spacing i, spacing j, 0); 2-D (coordinates (x, z)): nx points (spacing i, 0), ny = 1.
    (With a wall, whose plane is x = -width, tethers need x = 0: use nx = 1, a row along y.)
    """
    nx = integer("nx", nx, 1)
    ny = integer("ny", ny, 1)
    spacing = real("spacing", spacing, 0.0, lo_open=True)
    if dimension == 2:
        if ny != 1:
            raise ValidationError("ny", ny, "1 for a planar (2-D) forest")
        return np.column_stack([spacing * np.arange(nx), np.zeros(nx)])
    return np.array([(spacing * i, spacing * j, 0.0) for i in range(nx) for j in range(ny)])


def straight_state(models, directions, *, amplitude: float = 0.01, seed: int = 0) -> np.ndarray:
    """Stacked initial beads: filament f straight along the unit vector directions[f] (d,), with
    a seeded Gaussian transverse perturbation of rms ``amplitude`` per link; every link has length b."""
    rng = np.random.default_rng(seed)
    out = []
    for m, u in zip(models, np.asarray(directions, dtype=float)):
        u = u / np.linalg.norm(u)
        t = np.tile(u, (m.N, 1)) + amplitude * rng.standard_normal((m.N, m.dimension))
        t /= np.linalg.norm(t, axis=1, keepdims=True)
        out.append(m.b * np.cumsum(t, axis=0))
    return np.concatenate(out)


def tangent_phase(r: np.ndarray, integ, link: int | None = None) -> np.ndarray:
    """Rotation phase of each filament (F,): the angle of its middle link's tangent (link N_f // 2, or
    ``link``) in the plane of its rotation -- (x, z) for planar forests, (x, y) (about the flow/tether
    axis z) in 3-D.  ``r`` is the stacked state (n, d); ``integ`` any forest stepper (its ``starts``,
    ``models``)."""
    starts = np.asarray(integ.starts)
    sizes = np.array([m.N for m in integ.models])
    i = starts + (sizes // 2 if link is None else int(link))
    t = r[i] - r[i - 1]
    return np.arctan2(t[:, 1], t[:, 0])


@dataclass(frozen=True)
class ForestResult:
    """Result of :func:`simulate_forest`.

    status : "done", "budget" or "step_failed"
    times : (S,);  phases : (S, F) unwrapped rotation phases (:func:`tangent_phase`);
    snapshots : (S', n, d) world positions every ``snapshot_every`` samples;
    forces : (S', n, d) the bead forces on the fluid at those snapshots (bending + motor + wall +
    steric + tension);  steps, wall_time, final (state dict);
    tips : (S, F, d) world position of every filament's free end at each sample;
    contacts : (S,) fraction of beads with a steric partner (within sigma) at each sample, or None
    without a steric term;  anchors : (F, d).
    """

    status: str
    times: np.ndarray
    phases: np.ndarray
    snapshot_times: np.ndarray
    snapshots: np.ndarray
    forces: np.ndarray
    steps: int
    wall_time: float
    final: dict
    tips: np.ndarray | None = None
    contacts: np.ndarray | None = None
    anchors: np.ndarray | None = None

    @property
    def ok(self) -> bool:
        return self.status == "done"


def _bead_forces(integ, r, lam):
    """Total force of every bead on the fluid (n, d): motor + wall + extra + bending + tension."""
    F = integ.forces(r)
    out = []
    for m, x, l, f in zip(integ.models, integ.split(r), integ.split(lam), integ.split(F)):
        out.append(f - m.bending.matvec(x) + m._apply_tension(l, m.links(x)))
    return np.concatenate(out)


def simulate_forest(models, anchors, directions, *, drag: str = "local", steric=None, dt: float = 0.02,
                    t_max: float = 100.0, sample_dt: float = 0.5, snapshot_every: int = 20,
                    a: float | None = None, amplitude: float = 0.01, seed: int = 0, initial=None,
                    max_seconds: float | None = None, progress=None, raise_on_failure: bool = True,
                    _integrator=None) -> ForestResult:
    """Run a forest for ``t_max`` and record every filament's phase (and snapshots with forces).

    Parameters
    ----------
    models : list of ChainModel
    anchors : array (F, d);  directions : array (F, d) initial filament directions
    drag : "local" (O(n), :class:`ForestLocalEuler`), "rft" or "rpy" (dense, HydroEuler)
    steric : Steric or None
    initial : None (straight start, seeded perturbation), the stacked beads (n, d), or a state dict
        {"r": (n, d), "lam": (n,)} such as a previous result's ``final`` (JSON lists accepted): the run then
        continues that one exactly (bead positions and tension multipliers), so a long run may be cut
        into stored segments (scripts/forest_collective_rpy.py) and a kill loses one segment.
    max_seconds : wall-time budget; status "budget" when spent (SolverError with the result
        attached unless raise_on_failure=False).
    """
    from wavefamily.hydro.filament import HydroEuler

    drag = choice("drag", drag, ("local", "rft", "rpy"))
    t_max = real("t_max", t_max, 0.0, lo_open=True)
    sample_dt = real("sample_dt", sample_dt, 0.0, lo_open=True)
    if _integrator is not None:
        integ = _integrator
    elif drag == "local":
        integ = ForestLocalEuler(models, dt, anchors=anchors, extra_force=steric)
    else:
        integ = HydroEuler(models, dt, drag=drag, a=a, anchors=anchors, extra_force=steric)
    if isinstance(initial, dict):  # a previous run's ``final`` state: an exact continuation (beads and multipliers)
        if "r" not in initial:
            raise ValidationError("initial", f"<dict with keys {sorted(initial)}>", "a state dict with 'r' (and 'lam')")
        lam0 = initial.get("lam")
        state = integ.start(np.asarray(initial["r"], dtype=float),
                            None if lam0 is None else np.asarray(lam0, dtype=float))
    else:
        state = integ.start(straight_state(models, directions, amplitude=amplitude, seed=seed) if initial is None
                            else initial)
    per = max(1, int(round(sample_dt / integ.dt)))
    n_steps = int(round(t_max / integ.dt))
    budget = Budget(max_units=n_steps + 1, max_seconds=max_seconds, unit="steps", progress=progress).start()
    tip_rows = np.asarray(integ.starts) + np.array([m.N for m in integ.models]) - 1

    def contact(r):
        if steric is None:
            return None
        P = steric.pairs(integ.world(r))
        return np.unique(P).size / integ.n

    times, phases, st, snaps, forces = [0.0], [tangent_phase(state["r"], integ)], [], [], []
    tips, contacts = [integ.world(state["r"])[tip_rows]], [contact(state["r"])]
    status = "done"
    t0 = time.perf_counter()
    k = 0
    try:
        for k in range(1, n_steps + 1):
            budget.tick()
            state = integ.step(state)
            if k % per == 0:
                times.append(k * integ.dt)
                phases.append(tangent_phase(state["r"], integ))
                tips.append(integ.world(state["r"])[tip_rows])
                contacts.append(contact(state["r"]))
                if (len(times) - 1) % snapshot_every == 0:
                    st.append(k * integ.dt)
                    snaps.append(integ.world(state["r"]))
                    forces.append(_bead_forces(integ, state["r"], state["lam"]))
    except BudgetExceeded:
        status = "budget"
    except (ProjectionFailed, WallContact):
        status = "step_failed"
    ph = np.unwrap(np.array(phases), axis=0)
    d = models[0].dimension
    res = ForestResult(status=status, times=np.array(times), phases=ph, snapshot_times=np.array(st),
                       snapshots=np.array(snaps).reshape(-1, integ.n, d), forces=np.array(forces).reshape(-1, integ.n, d),
                       steps=integ.n_steps, wall_time=time.perf_counter() - t0, final=state, tips=np.array(tips),
                       contacts=None if steric is None else np.array(contacts, dtype=float),
                       anchors=np.array(integ.anchors, dtype=float))
    if raise_on_failure and not res.ok:
        raise SolverError(f"simulate_forest: {status} after {integ.n_steps} steps", res)
    return res


# ---- forest scenes ----------------------------------------------------------------------------------

FOREST_DRAGS = ("local", "rft", "rpy")


@dataclass(frozen=True)
class FilamentSpec:
    """One ``[[filaments]]`` entry: tether ``anchor`` (d numbers), initial ``direction`` (d numbers,
    normalised), and optional per-filament ``links``, ``C``, ``f_k`` (default: the scene's [filament])."""

    anchor: tuple
    direction: tuple | None = None
    links: int | None = None
    C: float | None = None
    f_k: float | None = None


@dataclass(frozen=True)
class ForestSpec:
    """The ``[forest]`` table: interactions and (optionally) a generator of tethers.

    drag : "local" (the paper's), "rft" or "rpy" (dense mobility, the filaments interact through the fluid)
    steric : None or {sigma, strength, self_avoid}
    lattice : None or {nx, ny, spacing} (:func:`lattice_anchors`)
    random : None or {count, extent, min_distance, seed}: tethers uniformly in the square
        [0, extent]^2 of the plane z = 0 (3-D) or on [0, extent] of the x axis (2-D), at least
        ``min_distance`` apart (sequential rejection sampling, at most 200 count candidates).
    """

    drag: str = "local"
    steric: dict | None = None
    lattice: dict | None = None
    random: dict | None = None


@dataclass(frozen=True)
class ForestScene:
    """A scene of several filaments: the single-filament :class:`wavefamily.scene.Scene` (filament
    defaults, effects, initial perturbation, run) plus ``filaments`` and ``forest``."""

    scene: object
    filaments: tuple = ()
    forest: ForestSpec = ForestSpec()

    @classmethod
    def from_dict(cls, data: dict) -> "ForestScene":
        """Parse a scene dict holding optional ``filaments`` (list of tables) and ``forest`` (table);
        the rest goes to :meth:`Scene.from_dict`.  Every bad value raises SceneError naming its key."""
        from wavefamily.scene import Scene, SceneError

        if not isinstance(data, dict):
            raise SceneError(f"a scene must be a table, got {data!r}", name="scene", value=data)
        data = dict(data)
        fil = data.pop("filaments", [])
        fo = data.pop("forest", {})
        scene = Scene.from_dict(data)
        d = scene.effects.dimension

        def bad(name, value, valid):
            return SceneError(f"{name} must be {valid}, got {value!r}", name=name, value=value, valid=valid)

        for key in ("rtol", "atol"):  # the forest step is fixed-step: refuse the single filament's error control
            if getattr(scene.run, key, None) is not None:
                raise bad(f"run.{key}", getattr(scene.run, key), "unset for a forest scene (its step is fixed: run.dt)")

        if not isinstance(fil, list):
            raise bad("filaments", fil, "an array of tables ([[filaments]])")
        specs = []
        for k, f in enumerate(fil):
            w = f"filaments[{k}]"
            if not isinstance(f, dict):
                raise bad(w, f, "a table")
            extra = set(f) - {"anchor", "direction", "links", "C", "f_k"}
            if extra:
                raise bad(f"{w}.{sorted(extra)[0]}", f[sorted(extra)[0]], "one of anchor, direction, links, C, f_k")
            try:
                anchor = tuple(float(v) for v in array_real(f"{w}.anchor", f.get("anchor"), shape=(d,)))
                direction = None
                if f.get("direction") is not None:
                    u = array_real(f"{w}.direction", f["direction"], shape=(d,))
                    if not np.linalg.norm(u) > 0:
                        raise bad(f"{w}.direction", f["direction"], "a non-zero vector")
                    direction = tuple(float(v) for v in u / np.linalg.norm(u))
                links = None if f.get("links") is None else integer(f"{w}.links", f["links"], 4, 100000)
                C = None if f.get("C") is None else real(f"{w}.C", f["C"], 0.0, lo_open=True)
                f_k = None if f.get("f_k") is None else real(f"{w}.f_k", f["f_k"], 0.0, lo_open=True)
            except ValidationError as exc:
                if isinstance(exc, SceneError):
                    raise
                raise SceneError(str(exc), name=exc.name, value=exc.value, valid=exc.valid) from None
            if scene.effects.wall is not None and anchor[0] != 0.0:
                raise bad(f"{w}.anchor", list(anchor), "a tether on the plane x = 0 (the scene has a wall)")
            specs.append(FilamentSpec(anchor, direction, links, C, f_k))
        if not isinstance(fo, dict):
            raise bad("forest", fo, "a table")
        extra = set(fo) - {"drag", "steric", "lattice", "random"}
        if extra:
            raise bad(f"forest.{sorted(extra)[0]}", fo[sorted(extra)[0]], "one of drag, steric, lattice, random")
        try:
            drag = choice("forest.drag", fo.get("drag", "local"), FOREST_DRAGS)
            steric = fo.get("steric")
            if steric is not None:
                if not isinstance(steric, dict) or set(steric) - {"sigma", "strength", "self_avoid"}:
                    raise bad("forest.steric", steric, "a table {sigma, strength, self_avoid}")
                steric = {"sigma": real("forest.steric.sigma", steric.get("sigma", scene.filament.b), 0.0, lo_open=True),
                          "strength": real("forest.steric.strength", steric.get("strength", 50.0), 0.0),
                          "self_avoid": boolean("forest.steric.self_avoid", steric.get("self_avoid", False))}
            lat, rnd = fo.get("lattice"), fo.get("random")
            if lat is not None and rnd is not None or (specs and (lat is not None or rnd is not None)):
                raise bad("forest", fo, "at most one of: [[filaments]], forest.lattice, forest.random")
            if lat is not None:
                if not isinstance(lat, dict) or set(lat) - {"nx", "ny", "spacing"}:
                    raise bad("forest.lattice", lat, "a table {nx, ny, spacing}")
                lat = {"nx": integer("forest.lattice.nx", lat.get("nx", 1), 1, 1000),
                       "ny": integer("forest.lattice.ny", lat.get("ny", 1), 1, 1000),
                       "spacing": real("forest.lattice.spacing", lat.get("spacing"), 0.0, lo_open=True)}
                if d == 2 and lat["ny"] != 1:
                    raise bad("forest.lattice.ny", lat["ny"], "1 for a planar (2-D) forest (a row along x)")
            if rnd is not None:
                if not isinstance(rnd, dict) or set(rnd) - {"count", "extent", "min_distance", "seed"}:
                    raise bad("forest.random", rnd, "a table {count, extent, min_distance, seed}")
                rnd = {"count": integer("forest.random.count", rnd.get("count"), 1, 100000),
                       "extent": real("forest.random.extent", rnd.get("extent"), 0.0, lo_open=True),
                       "min_distance": real("forest.random.min_distance", rnd.get("min_distance", 0.0), 0.0),
                       "seed": integer("forest.random.seed", rnd.get("seed", 0), 0)}
        except ValidationError as exc:
            if isinstance(exc, SceneError):
                raise
            raise SceneError(str(exc), name=exc.name, value=exc.value, valid=exc.valid) from None
        return cls(scene=scene, filaments=tuple(specs), forest=ForestSpec(drag, steric, lat, rnd))

    @classmethod
    def from_toml(cls, path) -> "ForestScene":
        import tomllib
        from pathlib import Path

        from wavefamily.scene import SceneError

        try:
            data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
            raise SceneError(f"{path}: cannot read the scene: {exc}", name=str(path)) from None
        try:
            return cls.from_dict(data)
        except ValidationError as exc:
            from wavefamily.scene import SceneError as SE
            raise SE(f"{path}: {exc}", name=getattr(exc, "name", ""), value=getattr(exc, "value", None),
                     valid=getattr(exc, "valid", "")) from None

    # ---- what to build --------------------------------------------------------------------------
    def layout(self) -> tuple[list, np.ndarray, np.ndarray, list]:
        """(per-filament scenes, anchors (F, d), directions (F, d), which use the scene's own initial state)."""
        sc = self.scene
        d = sc.effects.dimension
        z = np.zeros(d)
        z[-1] = 1.0
        fo = self.forest
        if self.filaments:
            anchors = np.array([f.anchor for f in self.filaments])
            dirs = np.array([z if f.direction is None else f.direction for f in self.filaments])
            scenes = []
            for f in self.filaments:
                s = sc
                for key in ("links", "C", "f_k"):
                    if getattr(f, key) is not None:
                        s = s.with_(**{f"filament.{key}": getattr(f, key)})
                scenes.append(s)
        else:
            if fo.lattice is not None:
                anchors = lattice_anchors(fo.lattice["nx"], fo.lattice["ny"], fo.lattice["spacing"], d)
            elif fo.random is not None:
                anchors = _random_anchors(fo.random, d)
            else:
                anchors = np.zeros((1, d))
            dirs = np.tile(z, (len(anchors), 1))
            scenes = [sc] * len(anchors)
        own = [bool(np.allclose(u, z)) for u in dirs]
        return scenes, anchors, dirs, own


def _random_anchors(spec: dict, d: int) -> np.ndarray:
    rng = np.random.default_rng(spec["seed"])
    k = 2 if d == 3 else 1
    P = np.zeros((0, k))
    for _ in range(20):  # rounds of candidates, each kept if min_distance from all kept (sequentially)
        for p in rng.uniform(0, spec["extent"], (10 * spec["count"], k)):
            if len(P) == spec["count"]:
                break
            if len(P) == 0 or np.min(np.linalg.norm(P - p, axis=1)) >= spec["min_distance"]:
                P = np.vstack([P, p])
        if len(P) == spec["count"]:
            break
    else:
        raise ValidationError("forest.random", spec, f"a density that fits {spec['count']} tethers "
                              f"min_distance apart in the extent (placed {len(P)} of 200 count candidates)")
    return np.column_stack([P, np.zeros(len(P))]) if d == 3 else np.column_stack([P[:, 0], np.zeros(len(P))])


class _Independent:
    """Non-interacting filaments (local drag, no steric): each stepped by the scene's own integrator
    (:data:`wavefamily.chain.integrators.INTEGRATORS`), so one filament is exactly :func:`simulate`'s run."""

    def __init__(self, models, dt, integrator, anchors):
        from wavefamily.chain.integrators import INTEGRATORS

        self._stack = _Stack(models, anchors)
        self.models = self._stack.models
        self.dt = dt
        self._ints = [INTEGRATORS[integrator](m, dt) for m in self.models]
        self.n_steps = 0

    def __getattr__(self, name):
        if name.startswith("__") or name == "_stack":
            raise AttributeError(name)
        return getattr(self._stack, name)

    def start(self, r0, lam=None):
        subs = [it.start(x) for it, x in zip(self._ints, self._stack.split(np.asarray(r0, dtype=float)))]
        return self._pack(subs)

    def _pack(self, subs):
        return {"r": np.concatenate([s["r"] for s in subs]),
                "lam": np.concatenate([s.get("lam", np.zeros(len(s["r"]))) for s in subs]), "subs": subs}

    def step(self, state):
        self.n_steps += 1
        return self._pack([it.step(s) for it, s in zip(self._ints, state["subs"])])


def simulate_forest_scene(fs: ForestScene, *, t_max: float | None = None, sample_dt: float | None = None,
                          snapshot_every: int = 20, max_seconds: float | None = None, progress=None,
                          raise_on_failure: bool = True) -> ForestResult:
    """Run a :class:`ForestScene` for ``t_max`` (default: the scene's run.t_max) with its run.dt.

    Filaments that do not interact (local drag, no steric) are stepped by the scene's integrator
    (run.integrator), so a one-filament forest scene is :func:`wavefamily.simulate`'s trajectory;
    interacting ones by :class:`ForestLocalEuler` (local + steric) or HydroEuler (rft, rpy), order 1.
    Each filament's initial state is the scene's own (initial_state, seeded, for filament f with
    seed + f) when it starts along z, else :func:`straight_state` along its direction.
    """
    from wavefamily.chain.simulate import initial_state, model_of
    from wavefamily.chain.steric import Steric

    if not isinstance(fs, ForestScene):
        raise ValidationError("fs", fs, "a ForestScene (ForestScene.from_toml(path))")
    scenes, anchors, dirs, own = fs.layout()
    models = [model_of(s) for s in scenes]
    run = fs.scene.run
    fo = fs.forest
    steric = None
    if fo.steric is not None:
        steric = Steric(np.repeat(np.arange(len(models)), [m.N for m in models]),
                        np.concatenate([np.arange(m.N) for m in models]), fo.steric["sigma"], fo.steric["strength"],
                        self_avoid=fo.steric["self_avoid"])
    init = []
    for f, (s, m, u, o) in enumerate(zip(scenes, models, dirs, own)):
        if o:
            init.append(initial_state(s.with_(**{"initial.seed": s.initial.seed + f})))
        else:
            init.append(straight_state([m], [u], amplitude=s.initial.amplitude, seed=s.initial.seed + f))
    integ = None
    if fo.drag == "local" and steric is None:
        integ = _Independent(models, run.dt, run.integrator, anchors)
    return simulate_forest(models, anchors, dirs, drag=fo.drag, steric=steric, dt=run.dt,
                           t_max=run.t_max if t_max is None else t_max,
                           sample_dt=run.sample_dt if sample_dt is None else sample_dt, snapshot_every=snapshot_every,
                           initial=np.concatenate(init), max_seconds=max_seconds, progress=progress,
                           raise_on_failure=raise_on_failure, _integrator=integ)
