"""``wavefamily orbit SCENE.toml``: the scene's periodic orbit (relative equilibrium, equilibrium) by
Newton-Krylov shooting, with its Floquet multipliers and stability (:func:`wavefamily.periodic_orbit`).

Writes ``OUT.json`` (:meth:`PeriodicOrbit.summary`: kind, status, period T and P', rotation rate,
multipliers as [re, im] pairs, trivial-multiplier error, stability, residual, Newton / Krylov /
flow-map counts, the scene's units) and ``OUT.npz`` (``state``, shape (N, d) bead positions on the
orbit; ``vector``, the integrator's whole state; ``multipliers``, complex, shape (k,)), where OUT
defaults to the scene file's path without suffix plus ``.orbit``.

The start is the scene's own transient (``simulate`` to steady or t_max) unless ``--start`` names
an ``.npz`` holding ``final_state`` (e.g. the ``OUT.npz`` of ``wavefamily simulate``) or ``state``
(an earlier ``orbit`` result).  Exit 1 (the result still written) when the status is not ok.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

KINDS = ("auto", "periodic", "relative_equilibrium", "equilibrium")


def add_arguments(parser) -> None:
    from wavefamily._validate import argtype, integer, real

    parser.add_argument("scene", type=Path, help="bead-chain scene file (TOML), see docs/chain.md")
    parser.add_argument("--start", type=Path, default=None, metavar="NPZ",
                        help="start state: an .npz with final_state (from `wavefamily simulate`) or state (from "
                             "`wavefamily orbit`); default: run the scene's transient first")
    parser.add_argument("--kind", choices=KINDS, default="auto",
                        help="auto: equilibrium if at rest, relative equilibrium in 3-D without a wall, else periodic")
    parser.add_argument("--period", type=argtype(real, "--period", lo=0.0, lo_open=True), default=None, metavar="T",
                        help="period guess in simulation time units (default: measured)")
    parser.add_argument("--tol", type=argtype(real, "--tol", lo=0.0, hi=1e-2, lo_open=True), default=1e-9,
                        help="relative residual |phi^T(x) - x| / |x| to reach (default 1e-9)")
    parser.add_argument("--multipliers", type=argtype(integer, "--multipliers", parse=int, lo=0, hi=200), default=6, metavar="K",
                        help="leading Floquet multipliers to compute (default 6; 0: none, stability unknown)")
    parser.add_argument("--refine", type=argtype(integer, "--refine", parse=int, lo=0, hi=8), default=0, metavar="N",
                        help="up to N halvings of the step while the trivial multiplier is off by more than 1e-6 "
                             "(a wall scene: the discrete map's time-translation error, O(dt^2)); default 0")
    parser.add_argument("--max-seconds", type=argtype(real, "--max-seconds", lo=0.0, lo_open=True), default=None, metavar="S",
                        help="wall-time budget of the transient and the shooting together (status 'budget')")
    parser.add_argument("--out", type=Path, default=None,
                        help="output path stem (default: the scene path without .toml, plus .orbit)")
    parser.add_argument("--json", action="store_true", help="print OUT.json's content on stdout")


def _fail(msg: str) -> int:
    print(f"wavefamily orbit: {msg}", file=sys.stderr)
    return 2


def _start_state(path: Path) -> np.ndarray:
    """The bead positions stored in ``path`` (``final_state`` or ``state``), shape (N, d)."""
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {key: np.array(z[key], dtype=float) for key in ("final_state", "state") if key in z.files}
            keys = sorted(z.files)
    except (OSError, EOFError, ValueError) as exc:
        raise ValueError(f"--start {path}: not a readable .npz ({exc})") from exc
    if not arrays:
        raise ValueError(f"--start {path}: holds neither final_state nor state (keys: {keys})")
    return arrays["final_state"] if "final_state" in arrays else arrays["state"]


def run(args) -> int:
    from wavefamily._validate import ValidationError, path_writable
    from wavefamily.chain.cli import _is_forest
    from wavefamily.errors import SolverError
    from wavefamily.orbits.chain import periodic_orbit
    from wavefamily.orbits.core import OrbitOptions
    from wavefamily.scene import Scene, SceneError

    if _is_forest(args.scene):
        return _fail(f"{args.scene}: a forest scene ([[filaments]] / [forest]) has no single chain to shoot; "
                     "`wavefamily simulate` runs it")
    try:
        scene = Scene.from_toml(args.scene)
    except (OSError, SceneError) as exc:
        return _fail(str(exc))
    try:
        options = OrbitOptions(tol=args.tol, n_multipliers=args.multipliers, max_seconds=args.max_seconds)
        start = None if args.start is None else _start_state(args.start)
    except (ValidationError, ValueError) as exc:
        return _fail(str(exc))
    out = args.out if args.out is not None else args.scene.with_suffix("").with_name(args.scene.stem + ".orbit")
    try:
        path_writable("--out", out.parent if str(out.parent) else Path("."))
    except ValidationError as exc:
        return _fail(str(exc))
    quiet = getattr(args, "quiet", False)
    progress = None if quiet else (lambda line: print(line, file=sys.stderr, flush=True))
    code = 0
    try:
        orbit = periodic_orbit(scene, start, kind=args.kind, period=args.period, options=options,
                               raise_on_failure=False, progress=progress, refine=args.refine)
    except SolverError as exc:  # the transient run failed, or no period could be measured
        print(f"wavefamily orbit: {exc}", file=sys.stderr)
        return 1
    except (ValidationError, ValueError) as exc:  # e.g. a start of the wrong shape, a kind the scene forbids
        return _fail(str(exc))
    summary = orbit.summary()
    summary["scene"] = scene.name
    summary["refinements"] = orbit.info.get("refinements", [])
    if "simulation" in orbit.info:  # the transient's own P' and error, beside the orbit's
        summary["simulation"] = orbit.info["simulation"]
    Path(f"{out}.json").write_text(json.dumps(summary, indent=2, default=str))
    np.savez(f"{out}.npz", state=np.asarray(orbit.state), vector=np.asarray(orbit.vector),
             multipliers=np.asarray(orbit.multipliers, dtype=complex))
    if not orbit.ok:
        print(f"wavefamily orbit: {scene.name}: {orbit.status.code}: {orbit.status.message}", file=sys.stderr)
        code = 1
    if getattr(args, "json", False):
        print(json.dumps(summary, indent=2, default=str))
        return code
    P = orbit.P
    print(f"{scene.name}: {orbit.kind.value} {orbit.status.code}  P' = {P}  stability {orbit.stability.value}  "
          f"max |mu| (non-trivial) = {orbit.max_nontrivial:.6g}  trivial error {orbit.trivial_error:.2g}  "
          f"residual {orbit.residual:.2g}  ({orbit.seconds:.1f} s) -> {out}.json/.npz")
    return code
