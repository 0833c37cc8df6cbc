"""Work-precision of the travelling-wave BVP and its continuation (issue 3).

    python scripts/bench_bvp.py [--quick] [--separatrix] [--hard] [--before COMMIT]

For solve_bvp tol from 1e-3 to 1e-10: the true relative error of alpha against the mpmath
quadrature reference (tests/bvp_reference.py), the time and mesh size per solution, and the
time / points / worst error per branch.  ``--separatrix`` adds the approach to E/g = 1.
Times are wall-clock on a shared 2-core machine: compare them as ratios within one run.
Prints markdown tables (pasted into docs/bvp.md).

``--hard``: the hard cases of issue 9 (alpha by the closed-form inverse, E/g up to 1e300, 1e-12
from the separatrix), each with its status and time.  ``--before COMMIT``: the default planar
branches (trace_alpha_branch("librating"), ("rotating")) with the code of this tree and of COMMIT
(extracted by ``git archive`` into a temporary folder), run one after the other in one script
run, each in its own subprocess with OPENBLAS_NUM_THREADS=1: wall and CPU seconds, points,
solve_bvp calls, rejected steps, largest mesh and the worst relative alpha error against the
closed form wavefamily.pendulum.alpha (an independent path: not the BVP).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from bvp_reference import alpha_planar_ref  # noqa: E402

from wavefamily.bvp import WaveOptions, solve_wave  # noqa: E402
from wavefamily.continuation import trace_alpha_branch  # noqa: E402
from wavefamily.continuation.waves import branch_options  # noqa: E402
from wavefamily.errors import SolverError  # noqa: E402

SOLUTIONS = [("librating", -0.9), ("librating", 0.3), ("librating", 0.99), ("rotating", 1.01), ("rotating", 3.0)]
BRANCHES = [("librating", -0.9, 0.99), ("rotating", 1.01, 20.0)]


def solutions_table(tols):
    print("| tol | " + " | ".join(f"{f} {e:g}: rel err / nodes / s" for f, e in SOLUTIONS) + " |")
    print("|---|" + "---|" * len(SOLUTIONS))
    for tol in tols:
        cells = []
        for fam, e in SOLUTIONS:
            t0 = time.perf_counter()
            try:
                s = solve_wave(fam, energy_ratio=e, options=WaveOptions(tol=tol, nodes=400, max_nodes=50000))
                dt = time.perf_counter() - t0
                ref = alpha_planar_ref(e)
                cells.append(f"{abs(s.alpha - ref) / abs(ref):.1e} / {s.nodes} / {dt:.2f}")
            except SolverError as exc:
                cells.append(f"{exc.result.status.name} / - / {time.perf_counter() - t0:.2f}")
        print(f"| {tol:.0e} | " + " | ".join(cells) + " |", flush=True)


def branches_table(tols):
    print("| tol | " + " | ".join(f"{f} [{a:g}, {b:g}]: points / max rel err / s" for f, a, b in BRANCHES) + " |")
    print("|---|" + "---|" * len(BRANCHES))
    for tol in tols:
        cells = []
        for fam, a, b in BRANCHES:
            t0 = time.perf_counter()
            try:
                br = trace_alpha_branch(fam, a, b, options=branch_options(tol, max_nodes=50000))
                dt = time.perf_counter() - t0
                ref = np.array([alpha_planar_ref(e) for e in br.energy_ratio])
                err = float(np.max(np.abs(br.alpha - ref) / np.abs(ref)))
                cells.append(f"{len(br)} / {err:.1e} / {dt:.1f}")
            except SolverError as exc:
                cells.append(f"{exc.result.status.name} / - / {time.perf_counter() - t0:.1f}")
        print(f"| {tol:.0e} | " + " | ".join(cells) + " |", flush=True)


def separatrix_table(tol=1e-8):
    print(f"Direct solves at E/g = 1 -+ d (tol {tol:g}, IVP guess on an adapted 400-node mesh):\n")
    print("| d | librating: rel err / nodes / s | rotating: rel err / nodes / s | P_nat (rotating) |")
    print("|---|---|---|---|")
    for d in (1e-3, 1e-4, 1e-5, 1e-6, 1e-7):
        cells, pn = [], ""
        for fam, e in (("librating", 1 - d), ("rotating", 1 + d)):
            t0 = time.perf_counter()
            try:
                s = solve_wave(fam, energy_ratio=e, options=WaveOptions(tol=tol, nodes=400, max_nodes=50000))
                ref = alpha_planar_ref(e)
                cells.append(f"{abs(s.alpha - ref) / abs(ref):.1e} / {s.nodes} / {time.perf_counter() - t0:.1f}")
                if fam == "rotating":
                    pn = f"{s.period_natural:.2f}"
            except (SolverError, RuntimeError) as exc:
                name = exc.result.status.name if isinstance(exc, SolverError) else "NO_GUESS"
                cells.append(f"{name} / - / {time.perf_counter() - t0:.1f}")
        print(f"| {d:.0e} | " + " | ".join(cells) + f" | {pn} |", flush=True)
    print("\nContinuation towards the separatrix (tol 1e-8, default options, at most 40 points):\n")
    print("| branch | closest E/g | points | solves | max nodes | max rel err | s |")
    print("|---|---|---|---|---|---|---|")
    for fam, a, b in (("librating", 0.999, 1 - 1e-6), ("rotating", 1 + 1e-6, 1.001)):
        t0 = time.perf_counter()
        br = trace_alpha_branch(fam, a, b, options=branch_options(1e-8, raise_on_failure=False, max_steps=40,
                                                                  max_nodes=50000))
        dt = time.perf_counter() - t0
        if len(br) == 0:
            print(f"| {fam} [{a}, {b}] | start failed ({br.status.name}) | 0 | {br.nfev_solves} | - | - | {dt:.1f} |")
            continue
        ref = np.array([alpha_planar_ref(e) for e in br.energy_ratio])
        err = float(np.max(np.abs(br.alpha - ref) / np.abs(ref)))
        close = br.energy_ratio[-1] if fam == "librating" else br.energy_ratio[0]
        print(f"| {fam} [{a}, {b}] ({br.status.name}) | 1 {'-' if fam == 'librating' else '+'} {abs(1 - close):.1e} "
              f"| {len(br)} | {br.nfev_solves} | {br.nodes.max()} | {err:.1e} | {dt:.1f} |", flush=True)


HARD = [("rotating", dict(alpha=0.385)), ("rotating", dict(alpha=0.05)), ("rotating", dict(alpha=0.3)),
        ("rotating", dict(energy_ratio=2e4)), ("rotating", dict(energy_ratio=1e8)),
        ("rotating", dict(energy_ratio=1e300)), ("rotating", dict(energy_ratio=1 + 1e-12)),
        ("librating", dict(energy_ratio=1 - 1e-12)), ("librating", dict(alpha=0.9))]


def hard_table():
    print("| call | status | nodes | alpha rel err (vs mpmath quadrature) | wall s |")
    print("|---|---|---|---|---|")
    for fam, kw in HARD:
        t0 = time.perf_counter()
        try:
            s = solve_wave(fam, **kw)
        except SolverError as exc:
            s = exc.result
        dt = time.perf_counter() - t0
        err = "-"
        if s.status.ok and s.parameter == "alpha":
            err = "prescribed"  # the alpha condition holds to bc_tol; see the tests for checks
            if "alpha" in kw and abs(s.energy_ratio - 1) > 1e-6:  # E/g resolved well enough to check
                err += f"; mpmath at measured E/g: {abs(alpha_planar_ref(s.energy_ratio) - s.alpha) / s.alpha:.1e}"
        elif s.status.ok:
            ref = alpha_planar_ref(kw["energy_ratio"])
            err = f"{abs(s.alpha - ref) / abs(ref):.1e}"
        arg = ", ".join(f"{k}={v!r}" for k, v in kw.items())
        print(f"| solve_wave({fam!r}, {arg}) | {s.status.name} | {s.nodes} | {err} | {dt:.2f} |", flush=True)


_BRANCH_CHILD = r"""
import sys, time, numpy as np
sys.path.insert(0, sys.argv[1])
from wavefamily.continuation import trace_alpha_branch
from wavefamily.pendulum import alpha
fam = sys.argv[2]
t, c = time.perf_counter(), time.process_time()
br = trace_alpha_branch(fam)
t, c = time.perf_counter() - t, time.process_time() - c
ref = alpha(br.energy_ratio)
err = float(np.max(np.abs(br.alpha - ref) / np.abs(ref)))
print(f"{t:.1f} {c:.1f} {len(br)} {br.nfev_solves} {br.rejected_steps} {int(br.nodes.max())} {err:.1e}")
"""


def before_after_table(commit):
    import os
    import subprocess
    import tempfile

    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", PYTHONPATH="")
    with tempfile.TemporaryDirectory() as tmp:
        old = Path(tmp) / "before"
        old.mkdir()
        arch = subprocess.run(["git", "-C", str(ROOT), "archive", commit, "wavefamily"], check=True,
                              capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", str(old)], input=arch, check=True)
        print(f"Default planar branches, before ({commit[:7]}) and after (this tree), tol 1e-8:\n")
        print("| branch | code | wall s | CPU s | points | solve_bvp calls | rejected | max nodes | max rel err |")
        print("|---|---|---|---|---|---|---|---|---|")
        for fam in ("librating", "rotating"):
            for label, root in (("before", old), ("after", ROOT)):
                r = subprocess.run([sys.executable, "-c", _BRANCH_CHILD, str(root), fam], env=env,
                                   capture_output=True, text=True, cwd=tmp)
                if r.returncode:
                    print(f"| {fam} | {label} | failed: {r.stderr.strip().splitlines()[-1]} |||||||", flush=True)
                    continue
                w, c, n, solves, rej, nodes, err = r.stdout.split()
                print(f"| {fam} | {label} | {w} | {c} | {n} | {solves} | {rej} | {nodes} | {err} |", flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="tol 1e-3, 1e-6 only")
    ap.add_argument("--separatrix", action="store_true", help="also the approach to E/g = 1")
    ap.add_argument("--hard", action="store_true", help="only the hard cases of issue 9")
    ap.add_argument("--before", metavar="COMMIT", help="only the default branches, before (COMMIT) and after")
    args = ap.parse_args()
    if args.hard:
        hard_table()
        return
    if args.before:
        before_after_table(args.before)
        return
    tols = [1e-3, 1e-6] if args.quick else [1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10]
    print("Per solution (solve_wave at prescribed E/g):\n")
    solutions_table(tols)
    print("\nPer branch (trace_alpha_branch, default branch options at that tol):\n")
    branches_table([t for t in tols if t >= 1e-9])
    if args.separatrix:
        print()
        separatrix_table()


if __name__ == "__main__":
    main()
