"""Cost of a steady state by shooting against reaching it by time-stepping, side by side (issue 10).

For each scene (default: the 16-link chain with the wall at h = 0.3, and without it at h = 0.5),
in this one process:

1. time-stepping: ``simulate(scene)`` from the straight start until steady (two windows of 100
   time units agree to rtol; rtol = 1e-4, the package default, and 1e-5; t_max 3000);
2. shooting: a short run (``--t-start`` time units) from the same straight start, then
   ``periodic_orbit`` from its final state to the residual 1e-9 (Floquet multipliers included).

Reported: integrator steps (load-independent), wall seconds, and P' of each against the shooting
value (whose own error is the residual; the SBDF2 step's discretisation error, common to both,
is not part of the comparison).  Steps are the fair measure on a shared machine; seconds are
measured in the same process one after the other.

    PYTHONPATH=$PWD python3 scripts/bench_orbits.py [--N 16] [--t-start 100]
"""

from __future__ import annotations

import argparse
import time

from wavefamily.chain import simulate
from wavefamily.orbits import periodic_orbit
from wavefamily.scene import paper_scene


def one(scene, t_start, rtols):
    print(f"\n== {scene.name}", flush=True)
    rows = []
    for rtol in rtols:
        s = scene.with_(**{"run.steady.rtol": rtol, "run.t_max": 3000.0})
        t0 = time.perf_counter()
        sim = simulate(s, raise_on_failure=False)
        rows.append((f"simulate rtol={rtol:g}", sim.steps, time.perf_counter() - t0, sim.period, sim.status.code))
        print(rows[-1], flush=True)
    t0 = time.perf_counter()
    pre = simulate(scene.with_(**{"run.t_max": t_start, "run.window": t_start / 2, "run.steady": None}),
                   raise_on_failure=False)  # a short fixed-time run: its statistics are not used
    orbit = periodic_orbit(scene, start=pre.final_state, raise_on_failure=False)
    secs = time.perf_counter() - t0
    steps_probe = 0 if orbit.info.get("simulation") else int(round(200.0 / pre.omega0 / scene.run.dt))
    shoot_steps = pre.steps + steps_probe + orbit.flow_maps * orbit.steps
    rows.append((f"shoot (start t={t_start:g})", shoot_steps, secs, orbit.P, orbit.status.code))
    ref = orbit.P
    print(f"{'method':28s} {'steps':>9s} {'seconds':>9s} {'P_prime':>16s} {'|P - P_shoot|':>14s}  status")
    for name, steps, secs, P, st in rows:
        print(f"{name:28s} {steps:9d} {secs:9.1f} {P:16.10f} {abs(P - ref):14.3e}  {st}")
    print(f"shooting: residual {orbit.residual:.2e}, {orbit.newton_iterations} Newton, {orbit.krylov_iterations} "
          f"GMRES, {orbit.flow_maps} flow maps of {orbit.steps} steps, multipliers |mu|max(nontrivial) = "
          f"{orbit.max_nontrivial:.4g}, trivial error {orbit.trivial_error:.1e}, {orbit.stability.value}")
    return rows, orbit


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--N", type=int, default=16)
    ap.add_argument("--t-start", type=float, default=100.0)
    ap.add_argument("--rtol", type=float, nargs="+", default=[1e-4, 1e-5],
                    help="stationarity tolerances of the time-stepping runs (t_max 3000)")
    ap.add_argument("--scenes", default="wall,helix", help="comma list of wall, helix")
    args = ap.parse_args()
    table = {"wall": paper_scene(args.N, h=0.3, wall=True), "helix": paper_scene(args.N, h=0.5)}
    for name in args.scenes.split(","):
        one(table[name], args.t_start, args.rtol)


if __name__ == "__main__":
    main()
