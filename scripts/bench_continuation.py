"""Continuation speed before/after, side by side in one run, with a cProfile breakdown (issue 14).

    PYTHONPATH=$PWD python3 scripts/bench_continuation.py                 # quick and full planar branches
    PYTHONPATH=$PWD python3 scripts/bench_continuation.py --level quick --old 2fc5229

"before" is a frozen copy of the package at ``--old`` (default cbd74f0, the start of the colloc
branch: solve_bvp continuation; 2fc5229 is the start of the earlier contspeed branch), exported with ``git archive`` into a temporary folder; "after" is this tree.
Each branch (``trace_alpha_branch`` of Fig. AlphaVsE: quick = tol 1e-6, librating
[-0.9, 0.99], rotating [1.01, 20], ds_max 0.3; full = tol 1e-8 on the default ranges
[-0.99, 0.999] and [1.001, 100]) runs in a fresh subprocess per tree, the trees alternating
(before, after, before, after, ... for ``--repeats``), one BLAS thread, under cProfile; CPU
seconds are process time of the child including the profiler's overhead (the same on both
sides: ~0.5 us per Python call, a few % here).  The minimum over the repeats is reported.

Breakdown columns (from the profile).  solve_bvp trees: solve_bvp calls; mesh rounds (solve_bvp's
outer iterations, each one Newton solve: calls of its solve_newton); LU factorisations of the
collocation Jacobian (SuperLU gstrf) and their seconds; Newton steps (LU solves); the seconds in
the right-hand side (fun), in the Jacobians (analytic fun_jac/bc_jac or solve_bvp's finite
differences), in assembling the sparse Jacobian.  Fourier trees (wavefamily/bvp/fourier.py):
corrector calls (PlanarFourierKind._solve), node rounds (calls of fourier.newton), dense LU
solves (numpy.linalg.solve) and their seconds, Newton steps (= the LU solves), fun = the FFT
derivatives of the residual, jac = planar_system's own time (dense Jacobian and residual).
Both: corrector seconds (solve_bvp or fourier.newton, cumulative), observables
(wave_diagnostics), the seconds outside the corrector (predictor, meshes, observables, the
continuation core); nodes (max over the accepted points).  Accuracy: max relative error of the branch's alpha against the mpmath
quadrature of tests/bvp_reference.py (40 digits), which shares no code with the BVP.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CHILD = r'''
import cProfile, json, pstats, sys, time
import numpy as np
sys.path.insert(0, sys.argv[4])
from bvp_reference import alpha_planar_ref
from wavefamily.continuation import waves
from wavefamily.continuation.waves import trace_alpha_branch
# the options of level_branches(level): this tree's planar step control, the old tree's generic one
branch_options = getattr(waves, "planar_branch_options", waves.branch_options)
fam, level = sys.argv[1], sys.argv[2]
if level == "quick":
    lo, hi = {"librating": (-0.9, 0.99), "rotating": (1.01, 20.0)}[fam]
    opts = branch_options(1e-6, ds_max=0.3)
else:
    lo, hi = {"librating": (-0.99, 0.999), "rotating": (1.001, 100.0)}[fam]
    opts = branch_options(1e-8)
pr = cProfile.Profile(time.process_time)  # CPU seconds in the breakdown (wall time is 5-20x CPU under load)
t0 = time.process_time()
pr.enable()
br = trace_alpha_branch(fam, lo, hi, options=opts)
pr.disable()
cpu = time.process_time() - t0
st = pstats.Stats(pr).stats
def pick(pred, field):  # field 1: ncalls, 2: tottime, 3: cumtime
    return sum(v[{1: 1, 2: 2, 3: 3}[field]] for k, v in st.items() if pred(k))
is_ = lambda file_end, name: (lambda k: k[0].endswith(file_end) and k[2] == name)
builtin = lambda frag: (lambda k: k[0] == "~" and frag in k[2])
np_solve = lambda k: k[2] == "solve" and "linalg" in k[0]
ref = np.array([alpha_planar_ref(e) for e in br.energy_ratio])
fourier = pick(is_("fourier.py", "newton"), 1) > 0
if fourier:  # the Fourier corrector (wavefamily/bvp/fourier.py)
    corrector_s = pick(is_("fourier.py", "newton"), 3)
    brk = dict(calls=int(pick(is_("planar_fourier.py", "_solve"), 1)),
               rounds=int(pick(is_("fourier.py", "newton"), 1)),
               lu=int(pick(np_solve, 1)), lu_s=pick(np_solve, 3),
               newton=int(pick(np_solve, 1)),  # one dense LU solve per Newton step
               fun_s=pick(is_("fourier.py", "derivatives"), 3),
               jac_s=pick(is_("fourier.py", "planar_system"), 2),  # the dense Jacobian and residual assembly
               assembly_s=0.0)
else:  # solve_bvp
    corrector_s = pick(is_("_bvp.py", "solve_bvp"), 3)
    brk = dict(calls=int(pick(is_("_bvp.py", "solve_bvp"), 1)),
               rounds=int(pick(is_("_bvp.py", "solve_newton"), 1)),
               lu=int(pick(builtin("gstrf"), 1)), lu_s=pick(builtin("gstrf"), 2) + pick(builtin("'solve' of 'SuperLU'"), 2),
               newton=int(pick(builtin("'solve' of 'SuperLU'"), 1)),
               fun_s=sum(pick(is_("problem.py", f), 3) for f in ("wave_rhs", "planar_rhs")),
               jac_s=sum(pick(is_("problem.py", f), 3) for f in ("wave_jac", "planar_jac"))
                     + pick(is_("_bvp.py", "estimate_fun_jac"), 3) + pick(is_("_bvp.py", "estimate_bc_jac"), 3),
               assembly_s=pick(is_("_bvp.py", "construct_global_jac"), 3))
out = dict(
    cpu=cpu, corrector="fourier" if fourier else "solve_bvp", points=len(br), solves=int(br.nfev_solves),
    rejected=int(br.rejected_steps), **brk, corrector_s=corrector_s,
    observe_s=pick(is_("solve.py", "wave_diagnostics"), 3), driver_s=cpu - corrector_s,
    nodes_max=int(br.nodes.max()), nodes_mean=float(br.nodes.mean()),
    err=float(np.max(np.abs(br.alpha - ref) / np.abs(ref))),
    folds=len(br.folds), status=br.status.name)
print("RESULT " + json.dumps(out))
'''


def run_child(tree: str, fam: str, level: str) -> dict:
    env = dict(os.environ, PYTHONPATH=tree, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    r = subprocess.run([sys.executable, "-c", CHILD, fam, level, tree, str(ROOT / "tests")], env=env, cwd=tree,
                       capture_output=True, text=True, check=False)
    for line in r.stdout.splitlines():
        if line.startswith("RESULT "):
            return json.loads(line[7:])
    raise RuntimeError(f"child failed on {tree} ({fam}, {level}):\n{r.stderr[-3000:]}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--old", default="cbd74f0", help="git commit of the 'before' tree (default: the colloc branch start, solve_bvp)")
    ap.add_argument("--level", choices=("quick", "full", "both"), default="both")
    ap.add_argument("--families", default="librating,rotating")
    ap.add_argument("--repeats", type=int, default=1)
    args = ap.parse_args()
    levels = ("quick", "full") if args.level == "both" else (args.level,)
    fams = args.families.split(",")
    rows = []
    with tempfile.TemporaryDirectory() as old_tree:
        arch = subprocess.run(["git", "archive", args.old, "wavefamily"], cwd=ROOT, capture_output=True, check=True)
        subprocess.run(["tar", "-x", "-C", old_tree], input=arch.stdout, check=True)
        for level in levels:
            for fam in fams:
                best = {}
                for _ in range(args.repeats):
                    for tag, tree in (("before", old_tree), ("after", str(ROOT))):
                        res = run_child(tree, fam, level)
                        if tag not in best or res["cpu"] < best[tag]["cpu"]:
                            best[tag] = res
                rows.append((level, fam, best["before"], best["after"]))
                print(f"{level} {fam}: before {best['before']['cpu']:.1f} s, after {best['after']['cpu']:.1f} s", flush=True)
                for tag in ("before", "after"):  # the row's numbers at once (a cut-off run keeps them)
                    print(f"  {tag}: " + json.dumps(best[tag]), flush=True)
    cols = ("cpu", "corrector", "points", "calls", "rejected", "rounds", "lu", "newton", "lu_s", "fun_s", "jac_s",
            "assembly_s", "corrector_s", "observe_s", "driver_s", "nodes_max", "err")
    print()
    print(f"before = {args.old} (git archive), after = this tree; CPU s under cProfile, one BLAS thread, "
          f"min of {args.repeats}")
    print()
    print("| level | branch | tree | CPU s | corrector | points | corrector calls | rejected | mesh/node rounds | "
          "LU factorisations | Newton steps | LU s | fun s | jac s | assembly s | corrector s | observables s | "
          "outside corrector s | max nodes | max rel err alpha | before/after CPU |")
    print("|" + "---|" * 21)
    for level, fam, b, a in rows:
        for tag, r in (("before", b), ("after", a)):
            cells = []
            for c in cols:
                v = r[c]
                cells.append(f"{v:.2e}" if c == "err" else (f"{v:.2f}" if isinstance(v, float) else str(v)))
            ratio = f"{b['cpu'] / a['cpu']:.1f}x" if tag == "after" else ""
            print(f"| {level} | {fam} | {tag} | " + " | ".join(cells) + f" | {ratio} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
