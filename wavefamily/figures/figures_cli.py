"""``wavefamily figures NAME...``: regenerate the named figures (or groups) only, no report."""

from __future__ import annotations

import sys

from wavefamily._validate import path_writable
from wavefamily.figures.reproduce import add_run_arguments, jobs_of, prepare_process, resolve, run_figures


def add_arguments(parser) -> None:
    parser.add_argument("names", nargs="+", help="figure NAMEs or groups (alpha, paper)")
    add_run_arguments(parser)


def run(args) -> int:
    modules = resolve(args.names)
    out = path_writable("--out", args.out)  # checked (and created) before any computing
    prepare_process()  # the same process settings as reproduce (one BLAS thread, compiled chain step)
    results = run_figures(modules, args.level, out, force=args.force, jobs=jobs_of(args))
    bad = [r["name"] for r in results if r["status"] in ("failed", "missing")]
    if bad:
        print(f"wavefamily figures: not made: {', '.join(bad)}", file=sys.stderr)
        return 1
    return 0
