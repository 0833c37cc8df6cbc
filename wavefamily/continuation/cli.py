"""``wavefamily branch librating|rotating|helix|p/q``: continue a travelling-wave family.

Writes ``OUT/branch_NAME.csv`` (one row per converged point: the continuation parameter,
arclength, BVP parameters, cost and every observable), ``OUT/branch_NAME.json`` (family,
parameter, status, options, special points, timing) and ``OUT/branch_NAME.png`` (alpha vs
E/g and the parameter along the arclength).
"""

from __future__ import annotations

import argparse
import csv
import json
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np

from wavefamily._validate import argtype, integer, real
from wavefamily.bvp.guesses import pq_bifurcation_alpha
from wavefamily.bvp.problem import parse_family


def _family(text: str) -> str:
    """argparse type of FAMILY: a usage error (exit 2, one line) for anything parse_family refuses."""
    try:
        parse_family(text)
    except (TypeError, ValueError) as exc:
        raise argparse.ArgumentTypeError(f"invalid family {text!r}: {exc} (librating | rotating | helix | p/q)")
    return text


# the options' converters: wavefamily._validate.argtype, the one converter of every command line
_tol = argtype(real, "--tol", lo=0.0, hi=1.0, lo_open=True, hi_open=True)
_max_steps = argtype(integer, "--max-steps", parse=int, lo=2)
_seconds = argtype(real, "--max-seconds", lo=0.0, lo_open=True)


def add_arguments(parser) -> None:
    parser.add_argument("family", type=_family, help="librating | rotating | helix | p/q (e.g. 2/3)")
    parser.add_argument("--min", dest="lam_min", type=argtype(real, "--min"), default=None,
                        help="lower end of the parameter (default: librating -0.99, rotating 1.001 in E/g; "
                             "helix -0.95; p/q alpha* + 0.01 in alpha)")
    parser.add_argument("--max", dest="lam_max", type=argtype(real, "--max"), default=None,
                        help="upper end (default: librating 0.999, rotating 100; helix -0.05; p/q 0.5)")
    parser.add_argument("--parameter", choices=("alpha", "energy_ratio"), default=None,
                        help="continuation parameter (default: energy_ratio for planar, alpha otherwise)")
    parser.add_argument("--tol", type=_tol, default=1e-8, help="solve_bvp tolerance in (0, 1) (default 1e-8)")
    parser.add_argument("--max-steps", type=_max_steps, default=400, help="maximum number of points (default 400)")
    parser.add_argument("--max-seconds", type=_seconds, default=1800.0,
                        help="wall-time budget in seconds (default 1800); the points so far are written")
    parser.add_argument("--out", type=Path, default=Path("branches"), help="output folder (default ./branches)")
    parser.add_argument("--no-plot", action="store_true", help="skip the PNG")
    parser.add_argument("--json", action="store_true",
                        help="print branch_NAME.json's content (status, points, special points, timing) on stdout")


def _run_branch(args):
    from wavefamily.continuation.waves import DEFAULT_RANGES, branch_options, trace_alpha_branch, trace_family

    fam = parse_family(args.family)
    opts = branch_options(args.tol, max_steps=args.max_steps, raise_on_failure=False,
                          max_seconds=getattr(args, "max_seconds", 1800.0),
                          progress=None if getattr(args, "quiet", False) else "stderr")
    planar = fam.kind in ("librating", "rotating")
    parameter = args.parameter or ("energy_ratio" if planar else "alpha")
    if planar and parameter == "energy_ratio":
        lo, hi = DEFAULT_RANGES[fam.kind]
        lo = lo if args.lam_min is None else args.lam_min
        hi = hi if args.lam_max is None else args.lam_max
        return trace_alpha_branch(fam.kind, lo, hi, options=opts), parameter
    if fam.kind == "helix":
        lo = -0.95 if args.lam_min is None else args.lam_min
        hi = -0.05 if args.lam_max is None else args.lam_max
    elif fam.kind == "pq":
        lo = pq_bifurcation_alpha(fam.p, fam.q) + 0.01 if args.lam_min is None else args.lam_min
        hi = 0.5 if args.lam_max is None else args.lam_max
    else:
        lo = (-0.95 if fam.kind == "librating" else 0.05) if args.lam_min is None else args.lam_min
        hi = 0.6 if args.lam_max is None else args.lam_max
    return trace_family(fam.name, lo, hi, parameter=parameter, options=opts), parameter


def run(args) -> int:
    """Compute and write the branch; bad values raise ValidationError (before any computing, the
    output folder included), which the CLI boundary turns into a one-line usage error."""
    from wavefamily._validate import path_writable

    out = path_writable("--out", args.out)  # checked (and created) before computing
    t0 = time.perf_counter()
    branch, parameter = _run_branch(args)
    elapsed = time.perf_counter() - t0
    name = args.family.replace("/", "-")
    cols = branch.columns()
    csv_path = out / f"branch_{name}.csv"
    with csv_path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(list(cols))
        for row in zip(*cols.values()):
            w.writerow([repr(float(v)) for v in row])
    meta = {
        "family": args.family, "parameter": parameter, "status": branch.status.name,
        "message": branch.status.message, "points": len(branch), "seconds": elapsed,
        "solves": branch.nfev_solves, "rejected_steps": branch.rejected_steps, "remeshes": branch.remeshes,
        "options": asdict(branch.options),
        "special_points": [{"kind": sp.kind, "lam": sp.lam, "s": sp.s, "bracket": list(sp.bracket),
                            "located": sp.located, "alpha": sp.data.get("alpha"),
                            "energy_ratio": sp.data.get("energy_ratio")} for sp in branch.special_points],
        "columns": list(cols),
    }
    (out / f"branch_{name}.json").write_text(json.dumps(meta, indent=2, default=float))
    if not args.no_plot and len(branch):
        _plot(branch, parameter, args.family, out / f"branch_{name}.png")
    if getattr(args, "json", False):
        print(json.dumps(meta, indent=2, default=float))
        return 0 if branch.status.ok else 1
    print(f"{args.family}: {branch.status.name}, {len(branch)} points in {elapsed:.1f} s -> {csv_path}")
    for sp in branch.special_points:
        print(f"  {sp.kind} at {parameter} = {sp.lam:.10g} (alpha = {sp.data.get('alpha', float('nan')):.8g})")
    return 0 if branch.status.ok else 1


def _plot(branch, parameter, family, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(9, 3.6))
    e = branch.data["energy_ratio"]
    a1.plot(e, branch.data["alpha"], "o-", ms=3)
    a1.set_xlabel("E/g")
    a1.set_ylabel(r"$\alpha = \langle w_z \rangle$")
    if np.nanmax(np.abs(e)) > 20:
        a1.set_xscale("symlog", linthresh=2.0)
    a2.plot(branch.s, branch.lam, "o-", ms=3)
    for sp in branch.special_points:
        a2.plot([sp.s], [sp.lam], "r*", ms=10, label=sp.kind)
        a1.plot([sp.data.get("energy_ratio", np.nan)], [sp.data.get("alpha", np.nan)], "r*", ms=10)
    if branch.special_points:
        a2.legend()
    a2.set_xlabel("arclength s")
    a2.set_ylabel(parameter)
    fig.suptitle(f"{family}: {branch.status.name}, {len(branch)} points")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
