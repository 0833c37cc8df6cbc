"""Collective states of a forest against density (issue 12): 3-D forests of paper filaments (16 links,
C = 20, f_k = 2, flow h = 0.3 along z, tethers on the plane z = 0), local drag + steric repulsion
(sigma = b, k = 20, dt = 0.02), from straight seeded starts, t = 200 (~11 free turns); order parameters
over t in [100, 200] (wavefamily.chain.collective) and the patterns they give.

Points: one free filament (the rate reference), 8 x 8 lattices at spacings 16 .. 1.5, 10 x 10 lattices at
two spacings, and random fields of 64 tethers (two seeds) at two densities.  Every point is stored as it
finishes (OUT/collective-<key>.json); a re-run reads the finished ones back.

    OMP_NUM_THREADS=1 PYTHONPATH=$PWD nice -n 10 python3 scripts/forest_collective.py [OUT] [--jobs N]
"""
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import json
import sys

from wavefamily.chain.collective import collective_sweep, point_spec

out = sys.argv[1] if len(sys.argv) > 1 and not sys.argv[1].startswith("--") else "scripts/forest_collective_points"
jobs = int(sys.argv[sys.argv.index("--jobs") + 1]) if "--jobs" in sys.argv else 1
T = 200.0
specs = [point_spec(n_side=1, spacing=1.0, t_max=T)]
specs += [point_spec(n_side=8, spacing=s, t_max=T) for s in (16.0, 10.0, 7.0, 5.0, 3.5, 2.5, 1.5)]
specs += [point_spec(n_side=10, spacing=s, t_max=T) for s in (7.0, 2.5)]
specs += [point_spec(layout="random", count=64, extent=e, min_distance=1.0, seed=sd, t_max=T)
          for e in (56.0, 20.0) for sd in (1, 2)]
got = collective_sweep(specs, out, max_workers=jobs, progress=lambda s: print(s, file=sys.stderr, flush=True))
print("| layout | F | spacing / extent | density (per L^2) | coherence | polar | swirl | spin | contacts | rate ratio | patterns | s |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|")
for g in got:
    s = g["spec"]
    geo = s.get("spacing", s.get("extent"))
    print(f"| {s['layout']} (seed {s['seed']}) | {g['F']} | {geo:g} | {g['density']:.3g} | {g['coherence']:.3f} | "
          f"{g['polar']:.3f} | {g['swirl']:+.3f} | {g['spin']:.2f} | {g['contacts']:.3f} | "
          f"{g['rate_ratio']:.3f} | {', '.join(g['patterns'])} | {g['wall_time']:.0f} |")
print(json.dumps({"free_omega": got[0]["omega"][0], "status": [g["status"] for g in got]}))
