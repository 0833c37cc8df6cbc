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

Near the fold (``--near-fold H``, default off; e.g. 0.409 at 64 links, below the out-of-plane
branch's fold at h_f ~ 0.40997): work-precision of one orbit, in this one process, from the same start
(the committed study's orbit at the nearest h, shot to the run's steps M; SBDF2 on the compiled step
where available, for both methods):

* time-stepping: the flow map iterated period by period (exactly the SBDF2 steps of a long run),
  the residual |phi^T(x) - x| / |x| after each period, and the critical multiplier estimated from
  the contraction of successive differences |x_{n+1} - x_n| / |x_n - x_{n-1}| (power iteration);
* shooting: :func:`wavefamily.orbits.shoot` to tol = 1e-6, 1e-8, 1e-10 (Arnoldi multipliers);

each against the reference (shooting to 1e-11): seconds and flow maps to each residual, the error of
the critical multiplier.

    PYTHONPATH=$PWD python3 scripts/bench_orbits.py --near-fold 0.409 --N 64 --steps 2088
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


def near_fold(N, h, steps, periods):
    import numpy as np

    from wavefamily.orbits import OrbitOptions, shoot
    from wavefamily.orbits.chain import ChainSystem
    from wavefamily.orbits.wall import critical_value, load_study, wall_scene

    study = load_study(N)
    if study is None:
        raise SystemExit(f"no committed wall study at {N} links (wavefamily/orbits/wall_study_N{N}.json)")
    up = study["branches"]["up"]
    last = up["points"][-1]
    src = ChainSystem(wall_scene(N, last["h"]), last["steps"])
    system = ChainSystem(wall_scene(N, h), steps, kernel="auto")
    x0 = system.start_vector(src.physical(np.asarray(up["last_vector"])), last["T"] / steps)
    T0 = last["T"]
    print(f"\n== near the fold: {N} links, h = {h}, M = {steps}, kernel {system.kernel}; start: the committed "
          f"'up' orbit at h = {last['h']}")
    t0 = time.perf_counter()
    ref = shoot(system, x0, T0, options=OrbitOptions(tol=1e-11, max_newton=12), raise_on_failure=False)
    t_ref = time.perf_counter() - t0
    _, mu_ref = critical_value(ref.info["nontrivial"], "fold")
    T = ref.info["T_shoot"]
    print(f"reference: shooting to 1e-11: {ref.status.code}, residual {ref.residual:.2e}, P' = "
          f"{T * system.model.omega0:.10f}, mu_c = {mu_ref.real:.8f}, {ref.flow_maps} flow maps, {t_ref:.1f} s")
    rows = []
    # time-stepping: iterate the flow map at the reference period from the same start
    x = x0.copy()
    t0 = time.perf_counter()
    prev_d = None
    targets = [1e-4, 1e-6, 1e-8, 1e-10]
    reached = {}
    mu_ts = float("nan")
    for n in range(1, periods + 1):
        y = system.flow(x, T)
        res = float(np.linalg.norm(y - x) / np.linalg.norm(x))
        d = float(np.linalg.norm(y - x))
        if prev_d is not None and prev_d > 0:
            mu_ts = d / prev_d
        prev_d = d
        x = y
        for tg in targets:
            if res <= tg and tg not in reached:
                reached[tg] = (n, time.perf_counter() - t0, res, mu_ts)
        if res <= targets[-1]:
            break
    secs = time.perf_counter() - t0
    for tg in targets:
        n, sec, res, mu = reached.get(tg, (None, None, None, None))
        rows.append((f"time-stepping to {tg:g}", n, sec, res, None if mu is None else abs(mu - mu_ref.real)))
    if targets[-1] not in reached:
        rows.append((f"time-stepping, {periods} periods (cut)", periods, secs, res, abs(mu_ts - mu_ref.real)))
    for tol in (1e-6, 1e-8, 1e-10):
        t0 = time.perf_counter()
        o = shoot(system, x0, T0, options=OrbitOptions(tol=tol, max_newton=12), raise_on_failure=False)
        sec = time.perf_counter() - t0
        _, mu = critical_value(o.info.get("nontrivial", []), "fold") if o.info.get("nontrivial") is not None \
            else (None, complex("nan"))
        rows.append((f"shooting to {tol:g}", o.flow_maps, sec, o.residual, abs(mu.real - mu_ref.real)))
    print(f"{'method':34s} {'flow maps':>10s} {'seconds':>9s} {'residual':>10s} {'|mu_c - ref|':>13s}")
    for name, n, sec, res, dmu in rows:
        f = (lambda v, fmt: "-" if v is None else format(v, fmt))
        print(f"{name:34s} {f(n, '10d'):>10s} {f(sec, '9.1f'):>9s} {f(res, '10.2e'):>10s} {f(dmu, '13.2e'):>13s}")
    print("(time-stepping's flow maps are periods of M steps each; shooting's include the Newton-Krylov "
          "Jacobian products and the Arnoldi multipliers)")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--N", type=int, default=16)
    ap.add_argument("--t-start", type=float, default=100.0)
    ap.add_argument("--rtol", type=float, nargs="+", default=[1e-4, 1e-5],
                    help="stationarity tolerances of the time-stepping runs (t_max 3000)")
    ap.add_argument("--scenes", default="wall,helix", help="comma list of wall, helix")
    ap.add_argument("--near-fold", type=float, default=None, help="h of the work-precision point near the fold")
    ap.add_argument("--steps", type=int, default=2088, help="M per period at the near-fold point")
    ap.add_argument("--periods", type=int, default=400, help="time-stepping periods at most (near the fold)")
    args = ap.parse_args()
    if args.near_fold is not None:
        near_fold(args.N, args.near_fold, args.steps, args.periods)
        return
    table = {"wall": paper_scene(args.N, h=0.3, wall=True), "helix": paper_scene(args.N, h=0.5)}
    for name in args.scenes.split(","):
        one(table[name], args.t_start, args.rtol)


if __name__ == "__main__":
    main()
