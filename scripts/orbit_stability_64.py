"""Stability of the 64-link chain's steady states by shooting (issue 10, part 3).

For each scene: simulate to steady (the scene's SBDF2, dt = 0.02), then periodic_orbit from the
final state; print one JSON line per scene (period P' beside the simulation's, residual, leading
multipliers, verdict, cost).  Usage: PYTHONPATH=$PWD python3 scripts/orbit_stability_64.py [N] > out.jsonl
"""

import json
import sys
import time

from wavefamily.orbits import periodic_orbit
from wavefamily.scene import paper_scene

N = int(sys.argv[1]) if len(sys.argv) > 1 else 64
cases = [(0.0, False), (0.2, False), (0.5, False), (0.8, False), (0.35, True), (0.40, True), (0.45, True)]
if len(sys.argv) > 2:
    cases = [c for c in cases if c[1] == (sys.argv[2] == "wall")]
for h, wall in cases:
    scene = paper_scene(N, h=h, wall=wall)
    t0 = time.perf_counter()
    o = periodic_orbit(scene, raise_on_failure=False)
    out = {"N": N, "h": h, "wall": wall, **o.summary(), "P": o.P, "Rc_mid": o.info.get("Rc_mid"),
           "simulation": o.info.get("simulation"), "total_seconds": time.perf_counter() - t0}
    print(json.dumps(out), flush=True)
