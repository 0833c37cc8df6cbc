"""Fig. RvsL's continuation (planar_branch to L = 60 from onset) before/after, side by side in one
run, with a cProfile breakdown and the after-vs-before agreement at every L of the branch (issue 14).

    PYTHONPATH=$PWD python3 scripts/bench_rvsl.py                    # quick and full, before = b088abc
    PYTHONPATH=$PWD python3 scripts/bench_rvsl.py --level quick --repeats 2

"before" is a frozen copy of the package at ``--old`` (default b088abc: solve_bvp continuation,
meshes adapted from the neighbouring state, analytic fun_jac), exported with ``git archive`` into
a temporary folder; "after" is this tree (``planar_branch``'s default ``method="chebyshev"``:
wavefamily/filament/planar_cheb.py).  The levels are those of figures/r_vs_l.py: quick = tol 1e-6,
ds_max 0.6; full = tol 1e-8, ds_max 0.2; both from Omega = 0.02, 0.04 to L = 60.  Each run is a
fresh subprocess with one BLAS thread under cProfile (process time); CPU seconds are the child's
process time including the profiler's overhead (the same on both sides); the minimum over
``--repeats`` (before and after alternating) is reported.  "CPU" is a second, unprofiled run in
the same child (the profiler costs the Python-heavy Chebyshev corrector more than solve_bvp).

Breakdown: solves (solve_bvp calls / Chebyshev corrector calls), rounds (solve_bvp's mesh rounds =
calls of its solve_newton / Chebyshev degrees tried), LU factorisations (SuperLU gstrf / LAPACK
getrf of the dense Jacobian) and their seconds, linear solves (Newton or chord steps) and their
seconds, Jacobian seconds (solve_bvp's construct_global_jac + fun_jac / planar_cheb.jacobian),
corrector seconds (solve_bvp / planar_cheb.solve, cumulative), and the rest (predictor, meshes,
observables, the continuation core).  nodes: max over the states (mesh nodes / Chebyshev points).

Agreement: the after tree solves (Chebyshev, fixed L, from its neighbouring branch states) at every
L of the before branch and reports max |Rc_mid_after / Rc_mid_before - 1| and the same for P'
(the before branch's own accuracy is ~tol/100 .. tol/1000, docs/filament.md).  The output goes to
stdout and scripts/bench_rvsl.out (``--out``).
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
from wavefamily.filament import continuation as C
from wavefamily.filament.rotating import RotatingOptions
tol, ds_max, side, out = float(sys.argv[1]), float(sys.argv[2]), sys.argv[3], sys.argv[4]
o = RotatingOptions(tol=tol)
t0 = time.process_time()
C.planar_branch(60.0, o, C.BranchOptions(ds_max=ds_max))  # unprofiled: the plain CPU seconds
cpu_plain = time.process_time() - t0
if hasattr(C, "planar_cheb"):  # LAPACK's f2py routines are invisible to cProfile: count them
    _getrs = C.planar_cheb._getrs
    def dgetrs(*a, **k):
        return _getrs(*a, **k)
    C.planar_cheb._getrs = dgetrs
pr = cProfile.Profile(time.process_time)
t0 = time.process_time()
pr.enable()
br = C.planar_branch(60.0, o, C.BranchOptions(ds_max=ds_max))
pr.disable()
cpu = time.process_time() - t0
st = pstats.Stats(pr)
def find(file_part, func):
    calls = tt = ct = 0.0
    for (f, _, fn), (cc, nc, t, c, _) in st.stats.items():
        if file_part in f and fn == func:
            calls += nc; tt += t; ct += c
    return calls, tt, ct
def builtin(part):
    calls = ct = 0.0
    for (f, _, fn), (cc, nc, t, c, _) in st.stats.items():
        if f == "~" and part in fn:
            calls += nc; ct += c
    return calls, 0.0, ct
cheb = getattr(br.points[-1], "discretisation", "solve_bvp") == "chebyshev"
if cheb:
    solves = find("planar_cheb.py", "solve")
    rounds = find("planar_cheb.py", "newton")
    lu = find("_decomp_lu.py", "lu_factor")
    lsolve = find("", "dgetrs")
    jac = find("planar_cheb.py", "jacobian")
else:
    solves = find("_bvp.py", "solve_bvp")
    rounds = find("_bvp.py", "solve_newton")
    lu = builtin("gstrf")
    lsolve = builtin("'solve' of 'SuperLU'")
    j1, j2 = find("_bvp.py", "construct_global_jac"), find("rotating.py", "fun_jac")
    jac = (j1[0], 0.0, j1[2] + j2[2])
corr = solves
res = {"side": side, "cpu": cpu, "cpu_plain": cpu_plain, "states": len(br.points), "status": br.status.name,
       "nodes": int(br.max_nodes_used), "solves": int(solves[0]), "rounds": int(rounds[0]),
       "lu": int(lu[0]), "lu_s": lu[2], "lin": int(lsolve[0]), "lin_s": lsolve[2], "jac_s": jac[2],
       "corr_s": corr[2], "rest_s": cpu - corr[2],
       "L": br.lam.tolist(), "Rc_mid": br.Rc_mid.tolist(), "period": br.period.tolist()}
if side == "after" and len(sys.argv) > 5:
    ref = json.load(open(sys.argv[5]))
    lam = br.lam
    dR, dP, worst = [], [], None
    for L, R, P in zip(ref["L"], ref["Rc_mid"], ref["period"]):
        i = int(np.argmin(np.abs(lam - L)))
        j = i - 1 if i > 0 else 1
        r = C._land("L", br.points[j], br.points[i], L, "planar", {"h": 0.0}, o)
        dR.append(abs(r.Rc_mid / R - 1.0))
        dP.append(abs(r.period / P - 1.0))
    far = np.array(ref["L"]) >= 3.5
    res.update(agree_far_Rc=float(np.max(np.array(dR)[far])), agree_far_P=float(np.max(np.array(dP)[far])))
    k = int(np.argmax(dR))
    res.update(agree_points=len(dR), agree_Rc=max(dR), agree_P=max(dP), agree_Rc_at=ref["L"][k],
               agree_P_at=ref["L"][int(np.argmax(dP))], agree_Rc_median=float(np.median(dR)),
               agree_P_median=float(np.median(dP)))
json.dump(res, open(out, "w"))
'''


def run_child(tree: Path, tol: float, ds_max: float, side: str, ref: str | None = None) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree), OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1",
               MKL_NUM_THREADS="1")
    with tempfile.NamedTemporaryFile(suffix=".json", delete=False) as f:
        out = f.name
    cmd = [sys.executable, "-c", CHILD, str(tol), str(ds_max), side, out] + ([ref] if ref else [])
    subprocess.run(cmd, env=env, check=True, cwd=str(tree))
    with open(out) as f:
        return json.load(f)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--old", default="b088abc")
    ap.add_argument("--level", choices=("quick", "full", "both"), default="both")
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--out", default=str(ROOT / "scripts" / "bench_rvsl.out"))
    a = ap.parse_args(argv)
    levels = {"quick": (1e-6, 0.6), "full": (1e-8, 0.2)}
    todo = ["quick", "full"] if a.level == "both" else [a.level]
    lines = []

    def say(s=""):
        print(s, flush=True)
        lines.append(s)

    with tempfile.TemporaryDirectory() as tmp:
        old = Path(tmp) / "old"
        old.mkdir()
        arch = subprocess.run(["git", "archive", a.old, "wavefamily"], cwd=ROOT, check=True, capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", str(old)], input=arch, check=True)
        say(f"# Fig. RvsL continuation (planar_branch to L = 60), before = {a.old} (solve_bvp), after = this tree "
            f"(Chebyshev); min of {a.repeats} run(s), CPU seconds (process time; unprofiled and under cProfile), 1 BLAS thread")
        for level in todo:
            tol, ds_max = levels[level]
            best = {}
            for _ in range(a.repeats):
                b = run_child(old, tol, ds_max, "before")
                ref = Path(tmp) / f"ref_{level}.json"
                ref.write_text(json.dumps(b))
                c = run_child(ROOT, tol, ds_max, "after", str(ref))
                for r in (b, c):
                    if r["side"] not in best or r["cpu"] < best[r["side"]]["cpu"]:
                        best[r["side"]] = r
            say()
            say(f"## {level}: tol {tol:g}, ds_max {ds_max}")
            say()
            say("| tree | CPU [s] | CPU under cProfile [s] | states | status | max nodes | solves | rounds | LU | LU [s] | linear solves | "
                "lin. [s] | Jacobian [s] | corrector [s] | rest [s] |")
            say("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
            for side in ("before", "after"):
                r = best[side]
                say(f"| {side} | {r['cpu_plain']:.1f} | {r['cpu']:.1f} | {r['states']} | {r['status']} | {r['nodes']} | {r['solves']} | "
                    f"{r['rounds']} | {r['lu']} | {r['lu_s']:.1f} | {r['lin']} | {r['lin_s']:.1f} | {r['jac_s']:.1f} | "
                    f"{r['corr_s']:.1f} | {r['rest_s']:.1f} |")
            c, b = best["after"], best["before"]
            say()
            say(f"ratio before/after CPU: {b['cpu_plain'] / c['cpu_plain']:.1f}x (under cProfile {b['cpu'] / c['cpu']:.1f}x)")
            say(f"P'(60): before {b['period'][-1]:.12g}, after {c['period'][-1]:.12g}; "
                f"Rc_mid(60): before {b['Rc_mid'][-1]:.12g}, after {c['Rc_mid'][-1]:.12g}")
            say(f"agreement at the {c['agree_points']} L of the before branch (Chebyshev solve at each): "
                f"max |dRc_mid/Rc_mid| = {c['agree_Rc']:.1e} (L = {c['agree_Rc_at']:.4g}; median {c['agree_Rc_median']:.1e}), "
                f"max |dP'/P'| = {c['agree_P']:.1e} (L = {c['agree_P_at']:.4g}; median {c['agree_P_median']:.1e}); "
                f"for L >= 3.5: {c['agree_far_Rc']:.1e}, {c['agree_far_P']:.1e}")
    Path(a.out).write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
