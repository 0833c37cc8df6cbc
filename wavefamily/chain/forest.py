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

from wavefamily._validate import Budget, BudgetExceeded, ValidationError, array_real, choice, integer, real
from wavefamily.chain.integrators import _LinearSolve
from wavefamily.chain.model import ProjectionFailed
from wavefamily.errors import SolverError

__all__ = ["ForestLocalEuler", "simulate_forest", "ForestResult", "lattice_anchors", "straight_state",
           "tangent_phase"]


class ForestLocalEuler:
    """IMEX Euler for F filaments with local drag: each filament's banded implicit bending solve and
    its projection (the steps of IMEXEuler), plus an explicit coupling force ``extra_force(X)`` on the
    world positions X (n, d) of all beads (steric).  O(n) per step.  State ``{"r": (n, d), "lam": (n,)}``."""

    name = "forest_local_euler"
    order = 1

    def __init__(self, models, dt: float, anchors=None, extra_force=None):
        from wavefamily.hydro.filament import HydroEuler  # the stacking helpers (links, world, split)

        self._stack = HydroEuler(models, dt, drag="local", anchors=anchors, extra_force=extra_force, wall=None)
        self.models = self._stack.models
        self.dt = self._stack.dt
        self.extra_force = extra_force
        self._solves = [_LinearSolve(m, 1.0, self.dt) for m in self.models]
        self.n_steps = self.n_newton = 0

    def __getattr__(self, name):  # split, links, world, starts, anchors, n, start
        if name.startswith("__") or name == "_stack":
            raise AttributeError(name)
        return getattr(self._stack, name)

    def step(self, state: dict) -> dict:
        dt = self.dt
        r, lam = state["r"], state["lam"]
        ext = None if self.extra_force is None else self.extra_force(self._stack.world(r))
        out_r, out_l = [], []
        for f, (m, x, l) in enumerate(zip(self.models, self._stack.split(r), self._stack.split(lam))):
            e = m.links(x)
            g = m.nonstiff_velocity(x) + m._apply_tension(l, e) / m.w[:, None]
            if ext is not None:
                s = self._stack.starts[f]
                g = g + ext[s:s + m.N] / m.w[:, None]
            x_new, mu, it = m.project(self._solves[f](x + dt * g), e, dt)
            self.n_newton += it
            out_r.append(x_new)
            out_l.append(l + mu)
        self.n_steps += 1
        return {"r": np.concatenate(out_r), "lam": np.concatenate(out_l)}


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
    """Rotation phase of each filament (F,): the angle of its middle link's tangent in the plane of
    its rotation -- (x, z) for planar forests, (x, y) (about the flow/tether axis z) in 3-D."""
    out = []
    for m, x in zip(integ.models, integ.split(r)):
        i = m.N // 2 if link is None else link
        t = x[i] - x[i - 1]
        out.append(math.atan2(t[1], t[0]) if m.dimension == 2 else math.atan2(t[1], t[0]))
    return np.array(out)


@dataclass(frozen=True)
class ForestResult:
    """Result of :func:`simulate_forest`.

    status : "done", "budget" or "step_failed"
    times : (S,);  phases : (S, F) unwrapped rotation phases (:func:`tangent_phase`);
    snapshots : (S', n, d) world positions every ``snapshot_every`` samples;
    forces : (S', n, d) the bead forces on the fluid at those snapshots (bending + motor + wall +
    steric + tension);  steps, wall_time, final (state dict).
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

    @property
    def ok(self) -> bool:
        return self.status == "done"


def _bead_forces(integ, r, lam):
    F = integ.forces(r) if hasattr(integ, "forces") else integ._stack.forces(r)
    out = []
    for m, x, l, f in zip(integ.models, integ.split(r), integ.split(lam), integ.split(F)):
        out.append(f - m.bending.matvec(x) + m._apply_tension(l, m.links(x)))
    return np.concatenate(out)


def simulate_forest(models, anchors, directions, *, drag: str = "local", steric=None, dt: float = 0.02,
                    t_max: float = 100.0, sample_dt: float = 0.5, snapshot_every: int = 20,
                    a: float | None = None, amplitude: float = 0.01, seed: int = 0, initial=None,
                    max_seconds: float | None = None, progress=None, raise_on_failure: bool = True) -> ForestResult:
    """Run a forest for ``t_max`` and record every filament's phase (and snapshots with forces).

    Parameters
    ----------
    models : list of ChainModel
    anchors : array (F, d);  directions : array (F, d) initial filament directions
    drag : "local" (O(n), :class:`ForestLocalEuler`), "rft" or "rpy" (dense, HydroEuler)
    steric : Steric or None
    max_seconds : wall-time budget; status "budget" when spent (SolverError with the result
        attached unless raise_on_failure=False).
    """
    from wavefamily.hydro.filament import HydroEuler

    drag = choice("drag", drag, ("local", "rft", "rpy"))
    t_max = real("t_max", t_max, 0.0, lo_open=True)
    sample_dt = real("sample_dt", sample_dt, 0.0, lo_open=True)
    if drag == "local":
        integ = ForestLocalEuler(models, dt, anchors=anchors, extra_force=steric)
    else:
        integ = HydroEuler(models, dt, drag=drag, a=a, anchors=anchors, extra_force=steric)
    r0 = straight_state(models, directions, amplitude=amplitude, seed=seed) if initial is None else initial
    state = integ.start(r0)
    per = max(1, int(round(sample_dt / integ.dt)))
    n_steps = int(round(t_max / integ.dt))
    budget = Budget(max_units=n_steps + 1, max_seconds=max_seconds, unit="steps", progress=progress).start()
    times, phases, st, snaps, forces = [0.0], [tangent_phase(state["r"], integ)], [], [], []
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
                if (len(times) - 1) % snapshot_every == 0:
                    st.append(k * integ.dt)
                    snaps.append(integ.world(state["r"]))
                    forces.append(_bead_forces(integ, state["r"], state["lam"]))
    except BudgetExceeded:
        status = "budget"
    except ProjectionFailed:
        status = "step_failed"
    ph = np.unwrap(np.array(phases), axis=0)
    d = models[0].dimension
    res = ForestResult(status=status, times=np.array(times), phases=ph, snapshot_times=np.array(st),
                       snapshots=np.array(snaps).reshape(-1, integ.n, d), forces=np.array(forces).reshape(-1, integ.n, d),
                       steps=integ.n_steps, wall_time=time.perf_counter() - t0, final=state)
    if raise_on_failure and not res.ok:
        raise SolverError(f"simulate_forest: {status} after {integ.n_steps} steps", res)
    return res
