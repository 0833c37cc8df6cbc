"""``wavefamily rotating --L 20 --h 0.3``: one rigidly rotating finite filament."""

from __future__ import annotations

import json
import sys

import numpy as np


def add_arguments(parser) -> None:
    parser.add_argument("--L", type=float, required=True, help="length in units of rho0 (> L_c = 3.1269)")
    parser.add_argument("--h", type=float, default=0.0, help="flow along k, 0 <= h < 1 (default 0: planar spiral)")
    parser.add_argument("--tol", type=float, default=1e-8, help="solve_bvp tolerance (default 1e-8)")
    parser.add_argument("--shape", type=str, default=None, help="write sigma, x, y, z, kappa, T as CSV to this file")
    parser.add_argument("--max-seconds", type=float, default=None,
                        help="wall-time limit; on reaching it the command stops with exit 1 (default: none)")
    parser.add_argument("--progress", action="store_true", help="print progress lines to stderr while it runs (same as -v)")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of text")


def run(args) -> int:
    from wavefamily.errors import SolverError
    from wavefamily.filament.rotating import RotatingOptions, rotating_filament

    from pathlib import Path

    from wavefamily._validate import path_writable

    try:
        if args.shape:  # checked (and its folder created) before computing, so no result is lost
            path_writable("--shape folder", Path(args.shape).resolve().parent)
        res = rotating_filament(args.L, args.h, options=RotatingOptions(tol=args.tol),
                                max_seconds=args.max_seconds, progress="stderr" if args.progress or getattr(args, "verbosity", 0) > 0 else None)
    except ValueError as exc:
        print(f"wavefamily rotating: {exc}", file=sys.stderr)
        return 2
    except SolverError as exc:
        print(f"wavefamily rotating: {exc}", file=sys.stderr)
        return 1
    out = dict(L=res.L, h=res.h, omega=res.omega, period=res.period, Rc_mid=res.Rc_mid,
               alpha_mid=res.alpha_mid, model=res.model, status=res.status.name, n_nodes=res.n_nodes,
               niter=res.niter, continuation_steps=res.steps, max_residual=res.max_residual,
               tether_force=[float(v) for v in res.tether_force], tol=args.tol)
    if args.shape:
        data = np.column_stack([res.sigma, res.r, res.kappa, res.T])
        try:
            np.savetxt(args.shape, data, delimiter=",", header="sigma,x,y,z,kappa,T", comments="")
        except OSError as exc:  # the numbers are still printed below: nothing computed is lost
            print(f"wavefamily rotating: could not write --shape {args.shape}: {exc.strerror or exc}", file=sys.stderr)
            out["shape_error"] = str(exc)
    rc = 1 if "shape_error" in out else 0
    if args.json:
        print(json.dumps(out, indent=2))
        return rc
    print(f"rotating state at L = {res.L:g}, h = {res.h:g} ({res.model}; units rho0, 1/omega0)")
    print(f"  Omega   = {res.omega:.12g}")
    print(f"  P'      = {res.period:.12g}   (2 pi/|Omega|)")
    print(f"  Rc_mid  = {res.Rc_mid:.12g}   (radius of curvature at sigma = L/2)")
    if res.model == "spatial":
        print(f"  alpha   = {res.alpha_mid:.12g}   (mean t_z over L/4..3L/4; the paper's alpha = h)")
    print(f"  mesh {res.n_nodes} nodes, {res.steps} continuation steps, residual {res.max_residual:.1e} (tol {args.tol:g})")
    return rc
