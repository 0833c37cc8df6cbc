"""Collective states of a forest against density (issue 12): the full level of figures/forest_states.py
as a script with a table.  3-D forests of paper filaments (16 links, C = 20, f_k = 2, flow h = 0.3 along
z, tethers on the plane z = 0), local drag + steric repulsion (sigma = b, k = 20, dt = 0.02), straight
seeded starts, t = 120; order parameters over t in [60, 120] (wavefamily.chain.collective) and the
patterns they give.  Every point is stored as it finishes (OUT/collective-<key>.json); a re-run reads the
finished ones back.

    OMP_NUM_THREADS=1 PYTHONPATH=$PWD nice -n 10 python3 scripts/forest_collective.py [OUT] [--jobs N]
"""
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import json
import sys

from wavefamily.chain.collective import collective_sweep
from wavefamily.figures.forest_states import specs

import _args

A = _args.parse(__doc__, "scripts/forest_collective_points", jobs=True)
out, jobs = A.out, A.jobs
got = collective_sweep(specs("full"), out, max_workers=jobs, progress=lambda s: print(s, file=sys.stderr, flush=True))
print("| layout | F | spacing / extent | tethers per L^2 | coherence | polar | swirl | spin | contacts | rate ratio | patterns | run s |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|")
for g in got:
    s = g["spec"]
    geo = s.get("spacing", s.get("extent"))
    print(f"| {s['layout']} | {g['F']} | {geo:g} | {g['density']:.3g} | {g['coherence']:.3f} | "
          f"{g['polar']:.3f} | {g['swirl']:+.3f} | {g['spin']:.2f} | {g['contacts']:.3f} | "
          f"{g['rate_ratio']:.3f} | {', '.join(g['patterns'])} | {g['wall_time']:.0f} |")
print(json.dumps({"free_omega": got[0]["omega"][0], "status": [g["status"] for g in got]}))
