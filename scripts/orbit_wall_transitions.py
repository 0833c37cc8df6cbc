"""Continue the wall scene's orbit in h with the multipliers monitored (issue 10, part 4).

    PYTHONPATH=$PWD python3 scripts/orbit_wall_transitions.py [N] [h0] [h1] [dh] > out.jsonl

Starts from periodic_orbit(paper_scene(N, h0, wall=True)) (a simulation from the straight start,
then shooting), continues to h1 in steps dh (natural parameter, secant predictor, shooting
corrector), and prints one JSON line per accepted point and one per bifurcation found (branch
point / period doubling / torus located to 1e-5 in h; fold extrapolated when the corrector stops).
"""

import json
import sys
import time

from wavefamily.orbits import OrbitOptions, periodic_orbit
from wavefamily.orbits.continuation import chain_family, continue_orbits
from wavefamily.scene import paper_scene

N = int(sys.argv[1]) if len(sys.argv) > 1 else 64
h0 = float(sys.argv[2]) if len(sys.argv) > 2 else 0.35
h1 = float(sys.argv[3]) if len(sys.argv) > 3 else 0.45
dh = float(sys.argv[4]) if len(sys.argv) > 4 else 0.01
scene = paper_scene(N, h=h0, wall=True)
t0 = time.perf_counter()
o0 = periodic_orbit(scene, raise_on_failure=False)
if not (o0.ok or o0.status.code == "trivial_multiplier_off"):
    sys.exit(f"no orbit at h0: {o0.status.code}")
print(json.dumps({"h": h0, "start": True, **o0.summary(), "P": o0.P}), flush=True)
omega0 = o0.info["omega0"]


def report(msg):
    print(json.dumps({"progress": msg, "t": time.perf_counter() - t0}), flush=True)


br = continue_orbits(chain_family(scene, steps=o0.steps), o0, h0, h1, dh, locate_tol=1e-5,
                     options=OrbitOptions(), progress=report)
for lam, o in zip(br.lams, br.orbits):
    print(json.dumps({"h": lam, "P": o.period * omega0, "stability": o.stability.value,
                      "max_nontrivial": o.max_nontrivial,
                      "multipliers": [[float(m.real), float(m.imag)] for m in o.multipliers],
                      "residual": o.residual, "flow_maps": o.flow_maps}), flush=True)
for b in br.bifurcations:
    print(json.dumps({"bifurcation": b.kind, "h": b.lam, "bracket": list(b.bracket),
                      "multiplier": [b.multiplier.real, b.multiplier.imag], "located": b.located}), flush=True)
print(json.dumps({"status": br.status, "message": br.message, "seconds": time.perf_counter() - t0}), flush=True)
