"""``wavefamily simulate SCENE.toml``: run one bead-chain scene and write its results.

Writes ``OUT.json`` (the result summary: scene, status, Rc_mid, period, alpha with
uncertainties, counters, per-window statistics) and ``OUT.csv`` (the window time series), and
``OUT.npz`` (final state, snapshots) where OUT defaults to the scene file's path without suffix.

A scene with ``[[filaments]]`` or a ``[forest]`` table (docs/forest.md) is a forest: it runs through
:func:`wavefamily.chain.forest.simulate_forest_scene` with the same flags and output files --
OUT.json (status, steps, per-filament rotation rates, the order parameters and patterns of
:mod:`wavefamily.chain.collective`), OUT.csv (per sample: t, coherence, polar, swirl, contacts and
each filament's phase), OUT.npz (final state, anchors, phases, tips, snapshots).
"""

from __future__ import annotations

import csv
import json
import sys
from pathlib import Path

import numpy as np


def add_arguments(parser) -> None:
    from wavefamily._validate import argtype, real

    parser.add_argument("scene", type=Path,
                        help="scene file (TOML), see docs/chain.md; a scene with [[filaments]] or a [forest] table "
                             "(lattice, random field, steric, drag) runs a forest, see docs/forest.md")
    parser.add_argument("--out", type=Path, default=None,
                        help="output path stem (default: the scene path without .toml)")
    parser.add_argument("--checkpoint", action="store_true",
                        help="save the state after every window to OUT.ckpt.npz and resume from it")
    parser.add_argument("--json", action="store_true",
                        help="print the result summary (OUT.json's content) on stdout instead of the one line")
    parser.add_argument("--max-seconds", type=argtype(real, "--max-seconds", lo=0.0, lo_open=True), default=None, metavar="S",
                        help="wall-time budget of the run (status 'budget' when spent; the partial result is written)")


def _checked_out(args) -> Path | None:
    """OUT: ``--out``, or the scene's path without its suffix; its folder checked (and created)
    before computing, so that a result is never lost to an unwritable folder.  None (with the
    message printed) when it cannot be written."""
    from wavefamily._validate import ValidationError, path_writable

    out = args.out if args.out is not None else args.scene.with_suffix("")
    try:
        path_writable("--out", out.parent if str(out.parent) else Path("."))
    except ValidationError as exc:
        print(f"wavefamily simulate: {exc}", file=sys.stderr)
        return None
    return out


def _sibling(out: Path, ext: str) -> Path:
    """OUT + ext, the stem kept whole: ``runs/h0.4`` -> ``runs/h0.4.json`` (``Path.with_suffix``
    would write ``runs/h0.json``, and two stems differing after a dot would overwrite each other)."""
    return out.with_name(out.name + ext)


def _progress(args):
    """Progress lines on stderr unless -q."""
    return None if getattr(args, "quiet", False) else (lambda line: print(line, file=sys.stderr, flush=True))

def run(args) -> int:
    from wavefamily.chain.simulate import simulate
    from wavefamily.errors import SolverError
    from wavefamily.scene import Scene, SceneError

    max_seconds = getattr(args, "max_seconds", None)
    if max_seconds is not None and not (max_seconds > 0 and np.isfinite(max_seconds)):
        print(f"wavefamily simulate: --max-seconds must be a finite number > 0, got {max_seconds!r}", file=sys.stderr)
        return 2
    if _is_forest(args.scene):
        return _run_forest(args)
    try:
        scene = Scene.from_toml(args.scene)
    except (OSError, SceneError) as exc:
        print(f"wavefamily simulate: {exc}", file=sys.stderr)
        return 2
    out = _checked_out(args)
    if out is None:
        return 2
    progress = _progress(args)
    code = 0
    try:
        result = simulate(scene, checkpoint=_sibling(out, ".ckpt.npz") if args.checkpoint else None,
                          progress=progress, max_seconds=max_seconds)
    except SolverError as exc:
        print(f"wavefamily simulate: {exc}", file=sys.stderr)
        result, code = exc.result, 1
    except ValueError as exc:  # e.g. a step above the RK4 stability limit
        print(f"wavefamily simulate: {exc}", file=sys.stderr)
        return 2
    summary = result.summary()
    _sibling(out, ".json").write_text(json.dumps(summary, indent=2))
    with _sibling(out, ".csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        cols = ["t_end", "Rc_mid", "Rc_mid_spread", "period", "period_err", "alpha"]
        w.writerow(cols)
        for win in summary["windows"]:
            w.writerow(["" if win[c] is None else repr(win[c]) for c in cols])
    np.savez(_sibling(out, ".npz"), final_state=result.final_state, snapshot_times=result.snapshot_times,
             snapshots=result.snapshots)
    if getattr(args, "json", False):
        print(json.dumps(summary, indent=2))
        return code
    print(f"{scene.name}: {result.status.code}  Rc' = {result.Rc_mid}  P' = {result.period}  "
          f"alpha = {result.alpha}  ({result.wall_time:.1f} s) -> {out}.json/.csv/.npz")
    return code


# ---- forest scenes ([[filaments]] / [forest]) ------------------------------------------------------

def _is_forest(path: Path) -> bool:
    """Whether the scene file names several filaments or a forest (unreadable files: False, and the
    single-filament reader reports why)."""
    import tomllib

    try:
        data = tomllib.loads(Path(path).read_bytes().decode("utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError, ValueError):
        return False
    return isinstance(data, dict) and ("filaments" in data or "forest" in data)


def forest_summary(fs, res) -> dict:
    """The JSON summary of a forest run: scene, status, counts, per-filament rates, order parameters."""
    from wavefamily.chain.collective import classify, order_parameters

    F = res.phases.shape[1]
    summary = {"scene": fs.scene.name, "kind": "forest", "status": res.status, "filaments": F,
               "beads": int(res.final["r"].shape[0]), "drag": fs.forest.drag, "steric": fs.forest.steric,
               "steps": int(res.steps), "t_end": float(res.times[-1]), "wall_time": float(res.wall_time),
               "anchors": np.asarray(res.anchors).tolist()}
    if len(res.times) >= 4:
        op = order_parameters(res)
        op.pop("series")
        summary["omega"] = op.pop("omega").tolist()
        summary["order_parameters"] = {k: v for k, v in op.items() if k not in ("F",)}
        if F > 1:
            summary["patterns"] = classify(op)["why"]
    return summary


def _run_forest(args) -> int:
    from wavefamily._validate import ValidationError
    from wavefamily.chain.collective import order_parameters
    from wavefamily.chain.forest import ForestScene, simulate_forest_scene
    from wavefamily.errors import SolverError
    from wavefamily.scene import SceneError

    try:
        fs = ForestScene.from_toml(args.scene)
        fs.layout()  # a random field that does not fit is refused here, before computing
    except (OSError, SceneError, ValidationError) as exc:
        print(f"wavefamily simulate: {args.scene}: {exc}" if str(args.scene) not in str(exc) else
              f"wavefamily simulate: {exc}", file=sys.stderr)
        return 2
    if args.checkpoint:
        print("wavefamily simulate: --checkpoint is not available for forest scenes ([[filaments]] / [forest]); "
              "use run.t_max and --max-seconds, or a sweep (wavefamily.chain.collective) for resumable runs",
              file=sys.stderr)
        return 2
    out = _checked_out(args)
    if out is None:
        return 2
    progress = _progress(args)
    code = 0
    try:
        res = simulate_forest_scene(fs, max_seconds=getattr(args, "max_seconds", None), progress=progress)
    except SolverError as exc:
        print(f"wavefamily simulate: {exc}", file=sys.stderr)
        res, code = exc.result, 1
    except ValueError as exc:
        print(f"wavefamily simulate: {exc}", file=sys.stderr)
        return 2
    summary = forest_summary(fs, res)
    _sibling(out, ".json").write_text(json.dumps(summary, indent=2))
    F = res.phases.shape[1]
    with _sibling(out, ".csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["t", "coherence", "polar", "swirl", "contacts"] + [f"phi_{j}" for j in range(F)])
        if len(res.times) >= 4:
            s = order_parameters(res)["series"]
            for k in range(len(res.times)):
                w.writerow([repr(float(s[c][k])) for c in ("t", "coherence", "polar", "swirl", "contacts")]
                           + [repr(float(v)) for v in res.phases[k]])
    np.savez(_sibling(out, ".npz"), final_state=res.final["r"], anchors=res.anchors, times=res.times,
             phases=res.phases, tips=res.tips, snapshot_times=res.snapshot_times, snapshots=res.snapshots)
    if getattr(args, "json", False):
        print(json.dumps(summary, indent=2))
        return code
    op = summary.get("order_parameters", {})
    pats = ", ".join(summary.get("patterns", {})) or "-"
    print(f"{fs.scene.name}: {res.status}  {F} filaments, {summary['beads']} beads, t = {summary['t_end']:g}  "
          f"coherence = {op.get('coherence', float('nan')):.3f}  contacts = {op.get('contacts', float('nan')):.3f}  "
          f"patterns: {pats}  ({res.wall_time:.1f} s) -> {out}.json/.csv/.npz")
    return code
