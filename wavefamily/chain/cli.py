"""``wavefamily simulate SCENE.toml``: run one bead-chain scene and write its results.

Writes ``OUT.json`` (the result summary: scene, status, Rc_mid, period, alpha with
uncertainties, counters, per-window statistics) and ``OUT.csv`` (the window time series), and
``OUT.npz`` (final state, snapshots) where OUT defaults to the scene file's path without suffix.
"""

from __future__ import annotations

import csv
import json
import sys
from pathlib import Path

import numpy as np


def add_arguments(parser) -> None:
    parser.add_argument("scene", type=Path, help="scene file (TOML), see docs/chain.md")
    parser.add_argument("--out", type=Path, default=None,
                        help="output path stem (default: the scene path without .toml)")
    parser.add_argument("--checkpoint", action="store_true",
                        help="save the state after every window to OUT.ckpt.npz and resume from it")
    parser.add_argument("--json", action="store_true",
                        help="print the result summary (OUT.json's content) on stdout instead of the one line")


def run(args) -> int:
    from wavefamily.chain.simulate import simulate
    from wavefamily.errors import SolverError
    from wavefamily.scene import Scene, SceneError

    try:
        scene = Scene.from_toml(args.scene)
    except (OSError, SceneError) as exc:
        print(f"wavefamily simulate: {exc}", file=sys.stderr)
        return 2
    from wavefamily._validate import ValidationError, path_writable

    out = args.out if args.out is not None else args.scene.with_suffix("")
    try:  # checked (and created) before computing: a result is never lost to an unwritable folder
        path_writable("--out", out.parent if str(out.parent) else Path("."))
    except ValidationError as exc:
        print(f"wavefamily simulate: {exc}", file=sys.stderr)
        return 2
    progress = None if getattr(args, "quiet", False) else (lambda line: print(line, file=sys.stderr, flush=True))
    code = 0
    try:
        result = simulate(scene, checkpoint=out.with_suffix(".ckpt.npz") if args.checkpoint else None,
                          progress=progress)
    except SolverError as exc:
        print(f"wavefamily simulate: {exc}", file=sys.stderr)
        result, code = exc.result, 1
    except ValueError as exc:  # e.g. a step above the RK4 stability limit
        print(f"wavefamily simulate: {exc}", file=sys.stderr)
        return 2
    summary = result.summary()
    out.with_suffix(".json").write_text(json.dumps(summary, indent=2))
    with out.with_suffix(".csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        cols = ["t_end", "Rc_mid", "Rc_mid_spread", "period", "period_err", "alpha"]
        w.writerow(cols)
        for win in summary["windows"]:
            w.writerow(["" if win[c] is None else repr(win[c]) for c in cols])
    np.savez(out.with_suffix(".npz"), final_state=result.final_state, snapshot_times=result.snapshot_times,
             snapshots=result.snapshots)
    if getattr(args, "json", False):
        print(json.dumps(summary, indent=2))
        return code
    print(f"{scene.name}: {result.status.code}  Rc' = {result.Rc_mid}  P' = {result.period}  "
          f"alpha = {result.alpha}  ({result.wall_time:.1f} s) -> {out}.json/.csv/.npz")
    return code
