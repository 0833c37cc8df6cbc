"""Scenes: a bead-chain simulation described declaratively (TOML file <-> frozen dataclass).

A scene names the filament, the effects it includes, the initial condition, how long to run
(or when to stop: a steady-state criterion) and the observables to record; the simulator
(:func:`wavefamily.simulate`) builds only what the scene names.  Every field is validated when the
dataclass is built, and :meth:`Scene.from_toml` rejects unknown keys, so a typo is an error.

Example (``paper_figures/scenes/rad_curv_vs_h.toml``)::

    name = "rad_curv_vs_h"

    [filament]
    links = 64
    b = 1.0
    C = 20.0
    f_k = 2.0
    nu = 1.0

    [effects]
    dimension = 3
    flow = { h = 0.2 }
    # wall = { strength = 1.0, width = 1.0 }

    [initial]
    kind = "straight"
    amplitude = 0.01
    seed = 0

    [run]
    integrator = "sbdf2"
    dt = 0.02
    t_max = 2000.0
    sample_dt = 0.1
    window = 100.0
    steady = { rtol = 1e-4 }

    [observe]
    quantities = ["Rc_mid", "period", "alpha"]

Units: the filament and the times are in the simulation's own units (the paper's C = 20, f_k = 2,
nu = 1, b = 1); ``h`` is the dimensionless flow nu v_s / f_k of Eq. rescale.  Results are
reported in the paper's units rho0, 1/omega0 (``wavefamily.units``).
"""

from __future__ import annotations

import math
import os
import tomllib
from dataclasses import dataclass, field, fields, replace
from pathlib import Path

from wavefamily import _validate as V

__all__ = ["Filament", "WallSpec", "Effects", "Initial", "Steady", "Run", "Observe", "Scene",
           "paper_scene", "SceneError", "PAPER_DT", "DEFAULT_INTEGRATOR", "DEFAULT_DT",
           "memory_estimate", "END_DRAGS", "MAX_STEPS", "Obstacle", "ObstacleField", "Repulsion"]

# The paper's explicit Runge-Kutta step (Sec. Comparison With Simulation).
PAPER_DT = 0.001
# The package's default integrator and step: SBDF2 at dt = 0.02 reproduces the RK4 (dt = 0.001)
# steady Rc_mid and P' of the 64-link chain to 1.6e-5 and 4.7e-5 relative (docs/chain.md).
DEFAULT_INTEGRATOR = "sbdf2"
DEFAULT_DT = 0.02
INTEGRATOR_NAMES = ("rk4", "imex_euler", "sbdf2")
INITIAL_KINDS = ("straight",)
QUANTITIES = ("Rc_mid", "period", "alpha", "extent", "snapshots")
# Drag of the free end bead: "half" (it stands for half a link, the trapezoidal lumping; the
# package's default, with which every committed figure was made) or "full" (nu b like every bead).
# The paper does not say which it used (docs/chain.md, "Free-end drag").
END_DRAGS = ("half", "full")
# A run may ask for at most this many steps (t_max / dt): about a day at 100 us per step.
MAX_STEPS = 10**9
# Links are capped so that an integer overflow or a typo is refused before anything is built;
# the memory estimate below refuses smaller chains that would still not fit.
MAX_LINKS = 10**6
_SEED_MAX = 2**63 - 1


class SceneError(V.ValidationError):
    """A scene is malformed: unknown key, wrong type or a value outside its valid range.

    A :class:`wavefamily._validate.ValidationError` (hence a ``ValueError``) whose message names the
    file (when read from one), the key (``filament.links``), the value and what is valid.
    """

    def __init__(self, message: str, *, name: str = "", value=None, valid: str = ""):
        ValueError.__init__(self, message)
        self.name, self.value, self.valid = name, value, valid


def _check(cond: bool, message: str, name: str = "", value=None) -> None:
    if not cond:
        raise SceneError(message, name=name, value=value)


def _v(fn, name, value, *args, **kwargs):
    """Run one ``wavefamily._validate`` check; its ValidationError becomes a SceneError."""
    try:
        return fn(name, value, *args, **kwargs)
    except V.ValidationError as exc:
        raise SceneError(str(exc), name=exc.name, value=exc.value, valid=exc.valid) from None


def _pos(name, x):
    return _v(V.real, name, x, 0.0, lo_open=True)


def _available_memory() -> int:
    """Bytes of physical memory (the budget a chain is checked against); 8 GiB if unknown."""
    try:
        return int(os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return 8 * 2**30


def memory_estimate(scene: "Scene", links: int | None = None) -> int:
    """Bytes the simulator allocates for ``scene`` (an upper estimate, checked before building).

    The model and integrators hold O(N) banded arrays (the pentadiagonal stiffness and its
    factorisations, ~60 N doubles); each window buffers the sampled rows (at most the N beads of d
    coordinates per sample, ``window / sample_dt`` samples); snapshots keep (N+1) d doubles each.
    """
    f, r, o, d = scene.filament, scene.run, scene.observe, scene.effects.dimension
    N = f.links if links is None else links
    model = 8 * N * (60 + 20 * d)
    samples = int(round(r.window / r.sample_dt)) + 1
    rows = N if ("extent" in o.quantities) else 8
    buffers = 8 * samples * rows * d * 2
    snaps = 0
    if "snapshots" in o.quantities:
        snaps = 8 * (N + 1) * d * (int(r.t_max / max(o.snapshot_dt, r.sample_dt)) + 2)
    return model + buffers + snaps


def _human(nbytes: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"):
        if nbytes < 1024 or unit == "EiB":
            return f"{nbytes:.0f} {unit}" if unit == "B" else f"{nbytes:.3g} {unit}"
        nbytes /= 1024


@dataclass(frozen=True)
class Filament:
    """The chain: ``links`` N >= 2 of length ``b`` > 0, stiffness C > 0, motor force per
    length f_k > 0, drag per length nu > 0 (simulation units; paper: 64 or 128, 1, 20, 2, 1),
    and the drag of the free end bead, ``end_drag`` = "half" (nu b / 2, trapezoidal; default) or
    "full" (nu b)."""

    links: int = 64
    b: float = 1.0
    C: float = 20.0
    f_k: float = 2.0
    nu: float = 1.0
    end_drag: str = "half"

    def __post_init__(self):
        _v(V.integer, "filament.links", self.links, 2, MAX_LINKS)
        for name in ("b", "C", "f_k", "nu"):
            _pos(f"filament.{name}", getattr(self, name))
        _v(V.choice, "filament.end_drag", self.end_drag, END_DRAGS)


@dataclass(frozen=True)
class WallSpec:
    """Eq. wallforce: force ``strength`` (x/width)^2/(x/width + 1)^2 along +x for -width < x < 0."""

    strength: float = 1.0
    width: float = 1.0

    def __post_init__(self):
        _pos("effects.wall.strength", self.strength)
        _pos("effects.wall.width", self.width)


@dataclass(frozen=True)
class Effects:
    """What acts on the chain besides bending, motors and drag.

    dimension : 2 (planar, coordinates (x, z)) or 3.
    h : dimensionless flow nu v_s / f_k along k, -1 < h < 1 (|alpha| = |h| < 1 is needed for
        a travelling wave, Eq. w_perp_alpha); None = no flow term at all.
    wall : WallSpec or None (no wall term).
    """

    dimension: int = 3
    h: float | None = None
    wall: WallSpec | None = None

    def __post_init__(self):
        _v(V.integer, "effects.dimension", self.dimension, 2, 3)
        if self.h is not None:
            _v(V.real, "effects.flow.h", self.h, -1.0, 1.0, lo_open=True, hi_open=True)
        _check(self.wall is None or isinstance(self.wall, WallSpec),
               f"effects.wall must be a WallSpec or None, got {self.wall!r}", "effects.wall", self.wall)


@dataclass(frozen=True)
class Initial:
    """Initial condition: ``straight`` along +k with a seeded Gaussian transverse perturbation of
    rms ``amplitude`` (in units of b) per bead, projected onto the link constraints.  With a wall
    the x-perturbation is taken positive (the chain starts on the free side)."""

    kind: str = "straight"
    amplitude: float = 0.01
    seed: int = 0

    def __post_init__(self):
        _v(V.choice, "initial.kind", self.kind, INITIAL_KINDS)
        _v(V.real, "initial.amplitude", self.amplitude, 0.0, 0.5, hi_open=True)
        _v(V.integer, "initial.seed", self.seed, 0, _SEED_MAX)


@dataclass(frozen=True)
class Steady:
    """Stop once the statistics of two consecutive windows (``run.window``) agree:
    |dRc|/Rc <= rtol, |dP|/P <= rtol and |d alpha| <= rtol."""

    rtol: float = 1e-4

    def __post_init__(self):
        _v(V.real, "run.steady.rtol", self.rtol, 0.0, 1.0, lo_open=True, hi_open=True)


@dataclass(frozen=True)
class Run:
    """How to integrate: ``integrator`` (rk4 | imex_euler | sbdf2), step ``dt``, at most
    ``t_max`` simulation time (at most ``MAX_STEPS`` steps), observables sampled every
    ``sample_dt`` (a multiple of dt) and reduced to statistics over windows of ``window`` time
    units (each should hold >= 3 periods; the paper's chain has P ~ 18-20), and a steady-state
    criterion (``steady = false`` in TOML, None here: always run to t_max).

    ``rtol`` (and optionally ``atol``) ask for the error-controlled step instead of a fixed dt
    (:class:`wavefamily.chain.integrators.AdaptiveSBDF2`, as ``simulate(scene, rtol=, atol=)``):
    the local error per unit step is kept below atol + rtol |r| (atol defaults to rtol * b);
    needs integrator = "sbdf2"; ``dt`` is then not used (sample_dt must still be a multiple of
    it).  Unset (None), they are left out of the scene's dict and TOML, so that every scene
    written before they existed, and every stored result keyed on one, is unchanged."""

    integrator: str = DEFAULT_INTEGRATOR
    dt: float = DEFAULT_DT
    t_max: float = 3000.0
    sample_dt: float = 0.1
    window: float = 100.0
    steady: Steady | None = field(default_factory=Steady)
    rtol: float | None = None
    atol: float | None = None

    def __post_init__(self):
        _v(V.choice, "run.integrator", self.integrator, INTEGRATOR_NAMES)
        if self.rtol is not None:
            # the bounds of AdaptiveSBDF2 (0 < rtol < 1, atol > 0)
            _v(V.real, "run.rtol", self.rtol, 0.0, 1.0, lo_open=True, hi_open=True)
            _check(self.integrator == "sbdf2", f"run.rtol (the error-controlled step, variable-step SBDF2) needs "
                   f'run.integrator = "sbdf2", got {self.integrator!r}', "run.integrator", self.integrator)
        if self.atol is not None:
            _check(self.rtol is not None, f"run.atol = {self.atol!r} needs run.rtol (it is the error-controlled "
                   "step's absolute tolerance)", "run.atol", self.atol)
            _pos("run.atol", self.atol)
        for name in ("dt", "t_max", "sample_dt", "window"):
            _pos(f"run.{name}", getattr(self, name))
        ratio = self.sample_dt / self.dt
        # (a subnormal dt makes the ratio inf, which round() cannot take: refused here by name)
        _check(math.isfinite(ratio) and ratio >= 1.0 - 1e-9 and abs(ratio - round(ratio)) < 1e-6,
               f"run.sample_dt = {self.sample_dt} must be a positive integer multiple of run.dt = {self.dt}",
               "run.sample_dt", self.sample_dt)
        _check(self.window >= self.sample_dt * 20,
               f"run.window ({self.window}) must hold at least 20 samples of sample_dt = {self.sample_dt}",
               "run.window", self.window)
        _check(self.t_max >= self.window, f"run.t_max = {self.t_max} must be at least one window ({self.window})",
               "run.t_max", self.t_max)
        steps = self.t_max / self.dt
        _check(steps <= MAX_STEPS, f"run.dt = {self.dt!r} asks for t_max / dt = {steps:.3g} steps, more than "
               f"the {MAX_STEPS:.0e} a run may take: raise run.dt or lower run.t_max", "run.dt", self.dt)
        _check(self.steady is None or isinstance(self.steady, Steady),
               f"run.steady must be a Steady or None, got {self.steady!r}", "run.steady", self.steady)


@dataclass(frozen=True)
class Observe:
    """Observables to record (any of Rc_mid, period, alpha, extent, snapshots) and the snapshot
    interval."""

    quantities: tuple = ("Rc_mid", "period", "alpha")
    snapshot_dt: float = 10.0

    def __post_init__(self):
        _check(isinstance(self.quantities, (list, tuple)) and all(isinstance(x, str) for x in self.quantities),
               f"observe.quantities must be a list of names from {list(QUANTITIES)}, got {self.quantities!r}",
               "observe.quantities", self.quantities)
        q = tuple(self.quantities)
        object.__setattr__(self, "quantities", q)
        bad = [x for x in q if x not in QUANTITIES]
        _check(not bad, f"observe.quantities: unknown {bad}; valid: {QUANTITIES}", "observe.quantities", q)
        _check(len(set(q)) == len(q), f"observe.quantities has duplicates: {q}", "observe.quantities", q)
        _pos("observe.snapshot_dt", self.snapshot_dt)


# ---- obstacles (issue 11): [[obstacles]] entries and the [obstacle_field] table ------------------
# Geometry only; the repulsion, the neighbour search and the contact checks are
# wavefamily.chain.obstacles'.  A scene without them has obstacles == () and obstacle_field ==
# None, builds no obstacle term and writes no key (its dict, and every store key, is unchanged).
OBSTACLE_SHAPES = ("disc", "sphere", "cylinder")
OBSTACLE_LATTICES = ("square", "hexagonal", "random")
_AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}


@dataclass(frozen=True)
class Repulsion:
    """Short-range bead-obstacle repulsion f = strength (range / s - 1)^exponent along the outward
    normal for a gap 0 < s < range to the obstacle's core (zero for s >= range, singular at s = 0).

    exponent = 2 is Eq. wallforce's form with the core's surface as its singular plane, and the
    defaults (strength 1, range 1 = one link, exponent 2) are the paper's wall (docs/chaos.md).
    exponent >= 2 keeps the force C^1 at s = range (zero value and slope there)."""

    strength: float = 1.0
    range: float = 1.0
    exponent: float = 2.0

    def __post_init__(self):
        _pos("obstacle_field.repulsion.strength", self.strength)
        _pos("obstacle_field.repulsion.range", self.range)
        _v(V.real, "obstacle_field.repulsion.exponent", self.exponent, 2.0, 12.0)


@dataclass(frozen=True)
class Obstacle:
    """One obstacle: a ``disc`` (2-D, ``centre`` = (x, z)), a ``sphere`` (3-D, centre (x, y, z)) or an
    infinite ``cylinder`` (3-D: ``centre`` a point on its axis, ``axis`` "x" | "y" | "z" or a 3-vector),
    of core ``radius`` > 0 (simulation length units)."""

    shape: str = "disc"
    centre: tuple = (0.0, 0.0)
    radius: float = 1.0
    axis: object = None
    where: str = field(default="obstacles[0]", repr=False, compare=False)

    def __post_init__(self):
        w = self.where
        _v(V.choice, f"{w}.shape", self.shape, OBSTACLE_SHAPES)
        want = 2 if self.shape == "disc" else 3
        c = _v(V.array_real, f"{w}.centre", self.centre, shape=(want,))
        object.__setattr__(self, "centre", tuple(float(x) for x in c))
        _pos(f"{w}.radius", self.radius)
        if self.shape == "cylinder":
            ax = _AXES.get(self.axis) if isinstance(self.axis, str) else self.axis
            _check(ax is not None, f"{w}.axis must be \"x\", \"y\", \"z\" or a 3-vector for a cylinder, got "
                   f"{self.axis!r}", f"{w}.axis", self.axis)
            a = _v(V.array_real, f"{w}.axis", ax, shape=(3,))
            n = math.sqrt(float(sum(x * x for x in a)))
            _check(n > 0, f"{w}.axis must be a non-zero vector, got {self.axis!r}", f"{w}.axis", self.axis)
            if not isinstance(self.axis, str):  # a tuple, so that the scene stays hashable
                object.__setattr__(self, "axis", tuple(float(x) for x in a))
        else:
            _check(self.axis is None, f"{w}.axis is only for a cylinder (shape = {self.shape!r})", f"{w}.axis",
                   self.axis)

    def unit_axis(self) -> tuple:
        ax = _AXES[self.axis] if isinstance(self.axis, str) else tuple(float(x) for x in self.axis)
        n = math.sqrt(sum(x * x for x in ax))
        return tuple(x / n for x in ax)

    def to_dict(self) -> dict:
        d = {"shape": self.shape, "centre": list(self.centre), "radius": self.radius}
        if self.shape == "cylinder":
            d["axis"] = self.axis if isinstance(self.axis, str) else [float(x) for x in self.axis]
        return d


@dataclass(frozen=True)
class ObstacleField:
    """Many posts, and the repulsion every obstacle exerts.

    lattice : None | "square" | "hexagonal" | "random"
        Posts (discs in 2-D; infinite cylinders along ``axis`` in 3-D) of core ``radius``: on a square
        or hexagonal lattice of ``spacing`` shifted by ``offset`` (default: the tether at the centre of
        a cell, (spacing/2, spacing/2)), or ``density`` posts per unit area placed uniformly with
        ``seed`` (posts whose core would overlap the initial straight filament are dropped, so every
        seed gives a valid start; see docs/chaos.md).  They fill the square |x|, |z| <= ``extent``
        around the tether (default: the filament length + spacing (or + 4 / sqrt(density))).
        None: no posts, only the repulsion settings of the [[obstacles]].
    repulsion : Repulsion
    """

    lattice: str | None = None
    spacing: float | None = None
    radius: float = 1.0
    offset: tuple | None = None
    density: float | None = None
    seed: int = 0
    extent: float | None = None
    axis: str = "y"
    repulsion: Repulsion = field(default_factory=Repulsion)

    def __post_init__(self):
        w = "obstacle_field"
        if self.lattice is not None:
            _v(V.choice, f"{w}.lattice", self.lattice, OBSTACLE_LATTICES)
        _pos(f"{w}.radius", self.radius)
        if self.lattice in ("square", "hexagonal"):
            _check(self.spacing is not None, f"{w}.spacing is needed for a {self.lattice} lattice", f"{w}.spacing")
            _pos(f"{w}.spacing", self.spacing)
            _check(self.spacing > 2 * self.radius, f"{w}.spacing = {self.spacing} must exceed the post diameter "
                   f"2 radius = {2 * self.radius} (posts may not overlap)", f"{w}.spacing", self.spacing)
        if self.lattice == "random":
            _check(self.density is not None, f"{w}.density (posts per unit area) is needed for random posts",
                   f"{w}.density")
            _v(V.real, f"{w}.density", self.density, 0.0, 1.0 / (math.pi * self.radius ** 2), lo_open=True)
        if self.offset is not None:
            o = _v(V.array_real, f"{w}.offset", self.offset, shape=(2,))
            object.__setattr__(self, "offset", tuple(float(x) for x in o))
        _v(V.integer, f"{w}.seed", self.seed, 0, _SEED_MAX)
        if self.extent is not None:
            _pos(f"{w}.extent", self.extent)
        _v(V.choice, f"{w}.axis", self.axis, ("x", "y", "z"))
        _check(isinstance(self.repulsion, Repulsion), f"{w}.repulsion must be a Repulsion, got {self.repulsion!r}",
               f"{w}.repulsion", self.repulsion)

    def to_dict(self) -> dict:
        d = {k: v for k, v in _fields(self).items() if v is not None and k != "repulsion"}
        if "offset" in d:
            d["offset"] = list(d["offset"])
        d["repulsion"] = _fields(self.repulsion)
        return d


def _obstacles_from_dict(data: dict) -> tuple:
    """(obstacles, obstacle_field) of a scene dict (strict keys)."""
    raw = data.get("obstacles", [])
    _check(isinstance(raw, list), f"obstacles must be an array of tables ([[obstacles]]), got {raw!r}", "obstacles")
    obs = []
    for i, o in enumerate(raw):
        _keys(o, {"shape", "centre", "radius", "axis"}, f"obstacles[{i}]")
        obs.append(Obstacle(**o, where=f"obstacles[{i}]"))
    fd = data.get("obstacle_field")
    if fd is None:
        return tuple(obs), None
    fd = dict(fd) if isinstance(fd, dict) else fd
    _keys(fd, {f.name for f in fields(ObstacleField)}, "obstacle_field")
    rep = fd.pop("repulsion", None)
    if rep is not None:
        _keys(rep, {f.name for f in fields(Repulsion)}, "obstacle_field.repulsion")
        fd["repulsion"] = Repulsion(**rep)
    return tuple(obs), ObstacleField(**fd)


def _obstacles_to_dict(scene) -> dict:
    out = {}
    if scene.obstacles:
        out["obstacles"] = [o.to_dict() for o in scene.obstacles]
    if scene.obstacle_field is not None:
        out["obstacle_field"] = scene.obstacle_field.to_dict()
    return out


def _obstacles_to_toml(d: dict) -> list:
    lines = []
    for o in d.get("obstacles", []):
        lines.append("[[obstacles]]")
        lines += [f"{k} = {_toml_value(v)}" for k, v in o.items()]
        lines.append("")
    if "obstacle_field" in d:
        lines.append("[obstacle_field]")
        for k, v in d["obstacle_field"].items():
            if isinstance(v, dict):
                lines.append(f"{k} = {{ " + ", ".join(f"{kk} = {_toml_value(vv)}" for kk, vv in v.items()) + " }")
            else:
                lines.append(f"{k} = {_toml_value(v)}")
        lines.append("")
    return lines


def _check_obstacles(scene) -> None:
    """Dimension of each obstacle, and the tether and the straight initial filament (beads j b k,
    j = 0..N) outside every [[obstacles]] core (the posts of a field are checked when the model
    is built: wavefamily.chain.obstacles)."""
    d = scene.effects.dimension
    for o in scene.obstacles:
        _check(isinstance(o, Obstacle), f"obstacles must hold Obstacle entries, got {o!r}", "obstacles", o)
        ok = (o.shape == "disc") == (d == 2)
        _check(ok, f"{o.where}.shape = {o.shape!r} needs effects.dimension = {2 if o.shape == 'disc' else 3}, the "
               f"scene has {d} (2-D: disc; 3-D: sphere or cylinder)", f"{o.where}.shape", o.shape)
        L = scene.filament.links * scene.filament.b
        c = o.centre
        # nearest point of the segment from the tether (origin) to L k
        if o.shape == "cylinder":
            import numpy as _np

            a = _np.array(o.unit_axis())
            # distance between the segment and the axis line, sampled at the beads (exact enough:
            # the check is on the beads, which are what the repulsion acts on)
            z = _np.arange(scene.filament.links + 1) * scene.filament.b
            p = _np.stack([_np.zeros_like(z), _np.zeros_like(z), z], axis=1) - _np.array(c)
            gap = _np.sqrt(_np.maximum((p * p).sum(1) - (p @ a) ** 2, 0.0)).min() - o.radius
        else:
            zc = c[-1]
            zn = min(max(zc, 0.0), L)
            rest = sum(x * x for x in c[:-1])
            gap = math.sqrt(rest + (zc - zn) ** 2) - o.radius
        _check(gap > 0.0, f"{o.where}: the tether or the initial (straight, along k) filament lies inside the "
               f"obstacle's core (clearance {gap:.4g} <= 0): move its centre or shrink its radius",
               f"{o.where}.centre", o.centre)


@dataclass(frozen=True)
class Scene:
    """A complete, validated simulation description (see the module docstring for the TOML)."""

    name: str = "scene"
    filament: Filament = field(default_factory=Filament)
    effects: Effects = field(default_factory=Effects)
    initial: Initial = field(default_factory=Initial)
    run: Run = field(default_factory=Run)
    observe: Observe = field(default_factory=Observe)
    obstacles: tuple = ()
    obstacle_field: ObstacleField | None = None

    def __post_init__(self):
        object.__setattr__(self, "obstacles", tuple(self.obstacles))
        _check(self.obstacle_field is None or isinstance(self.obstacle_field, ObstacleField),
               f"obstacle_field must be an ObstacleField or None, got {self.obstacle_field!r}", "obstacle_field")
        _check_obstacles(self)
        _check(isinstance(self.name, str) and self.name != "", f"name must be a non-empty string, got {self.name!r}",
               "name", self.name)
        for f, cls in (("filament", Filament), ("effects", Effects), ("initial", Initial), ("run", Run),
                       ("observe", Observe)):
            _check(isinstance(getattr(self, f), cls), f"{f} must be a {cls.__name__}, got {getattr(self, f)!r}", f)
        if "Rc_mid" in self.observe.quantities or "period" in self.observe.quantities:
            _check(self.filament.links >= 4, f"Rc_mid and period need filament.links >= 4, got {self.filament.links}",
                   "filament.links", self.filament.links)
        need, have = memory_estimate(self), _available_memory()
        if need > have // 2:
            # the largest chain that fits, for the message (the estimate is increasing in N)
            lo, hi = 2, self.filament.links
            while hi - lo > 1:
                mid = (lo + hi) // 2
                if memory_estimate(self, mid) > have // 2:
                    hi = mid
                else:
                    lo = mid
            raise SceneError(
                f"filament.links must be an integer in [2, {lo}] for this scene on this machine, got "
                f"{self.filament.links} (a chain of that size with these observables needs {_human(need)}; "
                f"half the machine's memory is {_human(have // 2)})", name="filament.links",
                value=self.filament.links, valid=f"an integer in [2, {lo}]")

    # ---- dict / TOML ------------------------------------------------------------------------
    def to_dict(self) -> dict:
        """Nested plain dict (the TOML structure); None-valued optional tables are omitted."""
        eff = {"dimension": self.effects.dimension}
        if self.effects.h is not None:
            eff["flow"] = {"h": self.effects.h}
        if self.effects.wall is not None:
            eff["wall"] = _fields(self.effects.wall)
        # (rtol / atol only when set: the dicts, and the store keys, of scenes without them stand)
        run = {k: v for k, v in _fields(self.run).items() if k != "steady" and not (k in ("rtol", "atol") and v is None)}
        run["steady"] = False if self.run.steady is None else _fields(self.run.steady)
        obs = _fields(self.observe)
        obs["quantities"] = list(obs["quantities"])
        fil = _fields(self.filament)
        if fil["end_drag"] == "half":  # the default is left out, so that scenes (and the keys of
            del fil["end_drag"]         # every stored result) made before the option existed stand
        return {"name": self.name, "filament": fil, "effects": eff,
                "initial": _fields(self.initial), "run": run, "observe": obs, **_obstacles_to_dict(self)}

    @classmethod
    def from_dict(cls, data: dict) -> "Scene":
        """Build from the nested dict of :meth:`to_dict` (or a parsed TOML file); strict keys and types."""
        _keys(data, {"name", "filament", "effects", "initial", "run", "observe", "obstacles", "obstacle_field"},
              "scene")
        eff = dict(_table(data, "effects", "effects"))
        _keys(eff, {"dimension", "flow", "wall"}, "effects")
        flow = eff.pop("flow", None)
        if flow is not None:
            _keys(flow, {"h"}, "effects.flow")
            _check(flow.get("h") is not None, "effects.flow needs h (e.g. flow = { h = 0.3 })", "effects.flow", flow)
        wall = eff.pop("wall", None)
        if wall is not None:
            _keys(wall, {f.name for f in fields(WallSpec)}, "effects.wall")
        run = dict(_table(data, "run", "run"))
        _keys(run, {f.name for f in fields(Run)}, "run")
        if "steady" in run:  # a table, or `steady = false` for a fixed-length run
            steady = run["steady"]
            if steady is False:
                run["steady"] = None
            else:
                _check(isinstance(steady, dict), f"run.steady must be a table (e.g. {{ rtol = 1e-4 }}) or false, "
                       f"got {steady!r}", "run.steady", steady)
                _keys(steady, {f.name for f in fields(Steady)}, "run.steady")
                run["steady"] = Steady(**steady)
        sections = {}
        for name, sub in (("filament", Filament), ("initial", Initial), ("observe", Observe)):
            d = _table(data, name, name)
            _keys(d, {f.name for f in fields(sub)}, name)
            sections[name] = sub(**d)
        return cls(name=data.get("name", "scene"), filament=sections["filament"],
                   effects=Effects(dimension=eff.get("dimension", 3), h=None if flow is None else flow["h"],
                                   wall=None if wall is None else WallSpec(**wall)),
                   initial=sections["initial"], run=Run(**run), observe=sections["observe"],
                   **dict(zip(("obstacles", "obstacle_field"), _obstacles_from_dict(data))))

    @classmethod
    def from_toml(cls, path) -> "Scene":
        """Read a scene file (UTF-8 TOML); raises :class:`SceneError` naming the file and the bad key or value.

        Every failure to read it (missing, unreadable, not UTF-8, not TOML) is a SceneError too.
        """
        path = Path(path)
        try:
            raw = path.read_bytes()
        except OSError as exc:
            raise SceneError(f"{path}: cannot read the scene file: {exc.strerror or exc}", name=str(path)) from None
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise SceneError(f"{path}: not a UTF-8 text file (byte {exc.start}: {raw[exc.start:exc.start + 1]!r}); "
                             "a scene is TOML, which is UTF-8", name=str(path)) from None
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise SceneError(f"{path}: not valid TOML: {exc}", name=str(path)) from None
        try:
            return cls.from_dict(data)
        except SceneError as exc:
            raise SceneError(f"{path}: {exc}", name=exc.name, value=exc.value, valid=exc.valid) from None

    def to_toml(self) -> str:
        """The scene as TOML text (written by hand: tables, then inline tables for sub-tables)."""
        d = self.to_dict()
        lines = [f"name = {_toml_value(d['name'])}", ""]
        for section in ("filament", "effects", "initial", "run", "observe"):
            lines.append(f"[{section}]")
            for k, v in d[section].items():
                if isinstance(v, dict):
                    inner = ", ".join(f"{kk} = {_toml_value(vv)}" for kk, vv in v.items())
                    lines.append(f"{k} = {{ {inner} }}")
                else:
                    lines.append(f"{k} = {_toml_value(v)}")
            lines.append("")
        lines += _obstacles_to_toml(d)
        return "\n".join(lines)

    def with_(self, **changes) -> "Scene":
        """A copy with dotted-path changes, e.g. ``scene.with_(**{"effects.h": 0.3})``."""
        out = self
        for path, value in changes.items():
            out = _replace_path(out, path.split("."), value)
        return out


def _replace_path(obj, parts, value):
    if len(parts) == 1:
        return replace(obj, **{parts[0]: value})
    return replace(obj, **{parts[0]: _replace_path(getattr(obj, parts[0]), parts[1:], value)})


def _fields(obj) -> dict:
    return {f.name: getattr(obj, f.name) for f in fields(obj)}


def _table(data: dict, key: str, where: str) -> dict:
    d = data.get(key, {})
    _check(isinstance(d, dict), f"[{where}] must be a table, got {key} = {d!r}", where, d)
    return d


def _keys(d, allowed: set, where: str) -> None:
    _check(isinstance(d, dict), f"{where} must be a table, got {d!r}", where, d)
    unknown = sorted(set(d) - allowed, key=repr)  # key: from_dict may be given non-string keys
    _check(not unknown, f"unknown key(s) {unknown} in [{where}]; valid keys: {sorted(allowed)}")


_TOML_ESCAPES = {"\\": "\\\\", '"': '\\"', "\b": "\\b", "\t": "\\t", "\n": "\\n", "\f": "\\f", "\r": "\\r"}


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v)  # shortest round-trip repr; finite by validation
    if isinstance(v, str):
        # a TOML basic string: backslash, quote and every control character escaped (a raw
        # control character, e.g. a newline in the name, is not valid TOML)
        return '"' + "".join(_TOML_ESCAPES.get(c) or (f"\\u{ord(c):04x}" if ord(c) < 0x20 or ord(c) == 0x7f else c)
                             for c in v) + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise SceneError(f"cannot write {v!r} as TOML")


def paper_scene(links: int = 64, h: float = 0.0, wall: bool = False, dimension: int = 3, *,
                name: str | None = None) -> Scene:
    """The paper's settings (C = 20, f_k = 2, nu = 1, b = 1) with the package's default integrator.

    Parameters
    ----------
    links : int
        N (the paper uses 64 and 128).
    h : float
        Dimensionless flow, -1 < h < 1 (h = 0 builds no flow term).
    wall : bool
        Include Eq. wallforce (strength 1, width 1 in simulation units).
    dimension : int
        2 or 3.
    """
    return Scene(name=name or f"paper_N{links}_h{h:g}{'_wall' if wall else ''}_{dimension}d",
                 filament=Filament(links=links),
                 effects=Effects(dimension=dimension, h=None if h == 0.0 else float(h),
                                 wall=WallSpec() if wall else None))
