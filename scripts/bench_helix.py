"""Before/after of the helical_branch figure's units (issue 14: the 128-link unit's cost), side by
side in one run: each unit (`helical_branch._helix` at the quick level, stability included) runs
in a fresh interpreter on the tree given by `--before` (e.g. a `git archive` of main) and on this
tree, alternately, CPU seconds by `time.process_time` after the imports, one BLAS thread.  Prints
the CPU of each, their ratio, the largest mesh, and the largest relative differences of the
branch columns (h, Omega, P', Rc_mid, alpha) and of the leading growth rates between the two.

    PYTHONPATH=$PWD python3 scripts/bench_helix.py --before /tmp/main --links 128 64
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

CHILD = r"""
import json, sys, time
from wavefamily.figures.helical_branch import _helix, params
p = params("quick")
t0 = time.process_time()
out = _helix(int(sys.argv[1]), p["h_end"], p["tol"], p["ds_max"], p["shape_h"], stability=True)
cpu = time.process_time() - t0
keep = {k: out[k] for k in ("h", "omega", "period", "Rc_mid", "alpha_mid", "n_nodes")}
keep["lead_re"] = out["stability"]["lead_re"]
keep["lead_error"] = out["stability"].get("lead_error")
keep["cpu"] = cpu
print("RESULT" + json.dumps(keep))
"""


def run(tree: str, links: int) -> dict:
    env = dict(os.environ, PYTHONPATH=tree, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    out = subprocess.run([sys.executable, "-c", CHILD, str(links)], env=env, cwd=tree, capture_output=True,
                         text=True, check=True).stdout
    return json.loads(out.split("RESULT", 1)[1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", required=True, help="the tree to compare with (holds wavefamily/)")
    ap.add_argument("--links", type=int, nargs="+", default=[128])
    ap.add_argument("--json", help="write the numbers here")
    a = ap.parse_args(argv)
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    rows = {}
    for n in a.links:
        b = run(a.before, n)
        h = run(here, n)
        import numpy as np

        diff = {}
        for k in ("h", "omega", "period", "Rc_mid", "alpha_mid"):
            x, y = np.array(b[k]), np.array(h[k])
            diff[k] = float(np.max(np.abs(x - y) / np.abs(x).clip(1e-300))) if x.size == y.size else None
        lb, lh = np.array(b["lead_re"]), np.array(h["lead_re"])
        diff["lead_re_abs"] = float(np.max(np.abs(lb - lh))) if lb.size == lh.size else None
        rows[n] = {"cpu_before": b["cpu"], "cpu_after": h["cpu"], "ratio": b["cpu"] / h["cpu"],
                   "max_nodes_before": max(b["n_nodes"]), "max_nodes_after": max(h["n_nodes"]),
                   "states": [len(b["h"]), len(h["h"])], "max_rel_diff": diff,
                   "max_lead_error_after": max(h["lead_error"]) if h["lead_error"] else None}
        r = rows[n]
        print(f"{n} links: CPU {r['cpu_before']:.1f} s -> {r['cpu_after']:.1f} s ({r['ratio']:.1f}x); max nodes "
              f"{r['max_nodes_before']} -> {r['max_nodes_after']}; states {r['states']}; max rel. diff "
              + ", ".join(f"{k} {v:.1e}" for k, v in diff.items() if v is not None)
              + f"; largest lead_error {r['max_lead_error_after']:.1e}", flush=True)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(rows, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
