"""Refit the end of the out-of-plane branch from a log of scripts/orbit_wall_transitions.py.

    PYTHONPATH=$PWD python3 scripts/wall_fold_refit.py LOG.jsonl [omega0]

The log's progress lines ("lam = h: T = ..., |mu|max = ...") of the points approaching the end
are fitted to the fold's square-root law by wavefamily.orbits.wall.fit_fold (sigma = log|mu|max / T,
h(sigma) = h_f + a sigma^2 (+ b sigma^3)), on the last 5, 4 and 3 points.  The largest non-trivial
|mu| is taken as the critical (real, positive) multiplier: the log does not say whether it is real,
so this is an estimate, not a location.  omega0 (P' = omega0 T) defaults to the paper scene's
0.9283177667225557 (f_k / (nu rho0), rho0 = 10^(1/3)).
"""

import json
import math
import re
import sys

from wavefamily.orbits.wall import fit_fold

path = sys.argv[1]
om = float(sys.argv[2]) if len(sys.argv) > 2 else 0.9283177667225557
pts = []
for line in open(path):
    d = json.loads(line)
    m = re.search(r"lam = ([0-9.]+): T = ([0-9.]+), \|mu\|max = ([0-9.eE+-]+)", d.get("progress", ""))
    if m:
        pts.append(tuple(float(g) for g in m.groups()))
for k in (5, 4, 3):
    sel = pts[-k:]
    f = fit_fold([p[0] for p in sel], [math.log(p[2]) / p[1] for p in sel], [p[1] * om for p in sel])
    print(json.dumps({"points": k, "h": [p[0] for p in sel], "h_f": f["h_f"], "error": f["error"], "P_f": f["P_f"],
                      "P_error": f["P_error"], "fits": f["fits"]}))
