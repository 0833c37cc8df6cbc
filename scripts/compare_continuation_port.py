"""Compare the branches of two checkouts of wavefamily (e.g. before and after the continuation core).

    git archive <old-commit> wavefamily | tar -x -C /tmp/old
    PYTHONPATH=$PWD python3 scripts/compare_continuation_port.py /tmp/old [--alpha]

Runs the same branches in a subprocess on each tree (the Bratu branch through its fold; the planar
rotating branch to L = 8, the onset-fold branch to L = 3.3 and the helix branch at L = 6 to h = 0.3,
all at tol 1e-6; with --alpha also trace_alpha_branch("rotating", 1.001, 3.0)) and prints the
largest differences in lam, s / Omega, and whether the folds, solve counts and statuses agree.
Measured 2026-12-16 (commit 0f1e865 and after against 8635350): Bratu and the alpha branch bitwise
identical; planar and helix branches to 1.4e-13 in L and 8e-16 in Omega (two runs); the onset-fold branch identical but its last point
(now exactly L = 3.3, before the overshooting L = 3.30238).
"""

import os
import pickle
import subprocess
import sys
import tempfile

import numpy as np

CHILD = r'''
import pickle, sys, numpy as np
from wavefamily.continuation import ContinuationProblem, continuation, ContinuationOptions
from wavefamily.filament import continuation as cont
from wavefamily.filament.rotating import RotatingOptions, PLANAR
out = {}
fun = lambda x, y, p: np.vstack([y[1], -p[0] * np.exp(y[0])])
bc = lambda ya, yb, p: np.array([ya[0], yb[0]])
br = continuation(ContinuationProblem(fun, bc, 2, 1, 0, name="bratu"), np.linspace(0, 1, 11), np.zeros((2, 11)),
                  np.array([0.1]), 0.05, 3.6, ContinuationOptions(ds=0.1, max_steps=200, raise_on_failure=False))
out["bratu"] = dict(lam=br.lam, s=br.s, folds=[f.lam for f in br.folds], solves=br.nfev_solves, status=br.status.name)
if "--alpha" in sys.argv:
    from wavefamily.continuation import trace_alpha_branch
    b2 = trace_alpha_branch("rotating", 1.001, 3.0)
    out["alpha"] = dict(lam=b2.lam, s=b2.s, folds=[f.lam for f in b2.folds], solves=b2.nfev_solves, status=b2.status.name)
FAST = RotatingOptions(tol=1e-6)
b = cont.planar_branch(8.0, FAST)
out["planar"] = dict(lam=b.lam, s=b.omega, folds=list(b.folds), solves=b.rejected_steps, status=b.status.name)
pts = [cont.onset_state(w, FAST) for w in (-0.06, -0.04)]
o, status, folds, rej = cont._arc("L", pts, 3.3, PLANAR, {"h": 0.0}, FAST, cont.BranchOptions(ds=0.01, ds_max=0.05, weight=10.0))
out["onset"] = dict(lam=np.array([p.L for p in o]), s=np.array([p.omega for p in o]), folds=folds, solves=rej, status=status.name)
hb = cont.helix_branch(cont.planar_at(6.0, FAST), 0.3, FAST)
out["helix"] = dict(lam=hb.lam, s=hb.omega, folds=list(hb.folds), solves=hb.rejected_steps, status=hb.status.name)
pickle.dump(out, open(sys.argv[1], "wb"))
'''


def run(tree, path, extra):
    env = dict(os.environ, PYTHONPATH=tree)
    subprocess.run([sys.executable, "-c", CHILD, path, *extra], env=env, check=True, cwd=tree)
    with open(path, "rb") as fh:
        return pickle.load(fh)


def main():
    old_tree = os.path.abspath(sys.argv[1])
    new_tree = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
    extra = [a for a in sys.argv[2:] if a == "--alpha"]
    with tempfile.TemporaryDirectory() as d:
        a = run(old_tree, os.path.join(d, "old.pkl"), extra)
        b = run(new_tree, os.path.join(d, "new.pkl"), extra)
    for name in a:
        x, y = a[name], b[name]
        same_len = x["lam"].shape == y["lam"].shape
        dl = float(np.max(np.abs(x["lam"] - y["lam"]))) if same_len else float("nan")
        ds = float(np.max(np.abs(x["s"] - y["s"]))) if same_len else float("nan")
        print(f"{name:7s} points {x['lam'].size}/{y['lam'].size}  max|dlam| {dl:.3g}  max|ds or dOmega| {ds:.3g}  "
              f"folds {'same' if x['folds'] == y['folds'] else (x['folds'], y['folds'])}  "
              f"counts {x['solves']}/{y['solves']}  status {x['status']}/{y['status']}")


if __name__ == "__main__":
    main()
