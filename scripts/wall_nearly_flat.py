"""What are the nearly flat wall states that time-stepping never called stationary (issue 10, part 2)?

    PYTHONPATH=$PWD python3 scripts/wall_nearly_flat.py [--links 64] [--h 0.45 0.42] [--out wall_study]

For each h: the orbit reached from the straight start (simulate, then shooting, refined: the same
memo as scripts/wall_bifurcations.py, key "start"), its multipliers and flatness; then two
independent pieces of evidence, neither using the Arnoldi multipliers:

1. contraction: the orbit's state perturbed by 1e-4 (relative, seeded) mapped by the period map
   K times: |phi^{kT}(x* + dx) - x*| / |x*| against k (decays like |mu_max|^k for an attracting orbit;
   stays for a multiplier on the unit circle; grows for an unstable one);
2. the stationarity test: ``simulate`` started ON the orbit (its bead positions) for t_max: if
   even that run is not called stationary, the failure is the window test's, not the dynamics'.
   The window statistics (Rc_mid, P', alpha of consecutive windows) are recorded.

Writes OUT/N{links}/nearly_flat.json (sealed) and prints it.
"""

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from wavefamily import store
from wavefamily.chain.simulate import simulate
from wavefamily.orbits import periodic_orbit
from wavefamily.orbits.chain import ChainSystem
from wavefamily.orbits.wall import point_record, refine_orbit, study_memo, wall_scene
from wavefamily.scene import Run, Steady


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--links", type=int, default=64)
    ap.add_argument("--h", type=float, nargs="+", default=[0.45])
    ap.add_argument("--out", default="wall_study")
    ap.add_argument("--K", type=int, default=12)
    ap.add_argument("--t-max", type=float, default=1500.0)
    a = ap.parse_args(argv)
    N = a.links
    out = Path(a.out) / f"N{N}"
    memo = study_memo(out / "memo")
    t0 = time.perf_counter()
    res = {"links": N, "points": []}

    def say(m):
        print(f"[{time.perf_counter() - t0:7.0f} s] {m}", file=sys.stderr, flush=True)

    for h in a.h:
        def fam(hh, M):
            return ChainSystem(wall_scene(N, hh), M)

        def fn(h=h):
            o = periodic_orbit(wall_scene(N, h), raise_on_failure=False)
            o = refine_orbit(fam, h, o)
            rec = point_record(h, o)
            rec["simulation"] = o.info.get("simulation")
            return rec
        rec = memo({"what": "start", "links": N, "h": h, "end_drag": "half"}, fn)
        say(f"h = {h}: orbit P' = {rec['P']:.9g}, {rec['status']}, flatness {rec['flatness']:.3g}, "
            f"mu {rec['mu'][:3]}, straight-start simulation {rec.get('simulation')}")
        system = ChainSystem(wall_scene(N, h), rec["steps"])
        x = np.asarray(rec["vector"])
        T = rec["T"]
        rng = np.random.default_rng(0)
        dx = rng.standard_normal(x.size)
        y = x + 1e-4 * np.linalg.norm(x) * dx / np.linalg.norm(dx)
        dist = [float(np.linalg.norm(y - x) / np.linalg.norm(x))]
        for k in range(a.K):
            y = system.flow(y, T)
            dist.append(float(np.linalg.norm(y - x) / np.linalg.norm(x)))
            say(f"  k = {k + 1}: distance {dist[-1]:.3e}")
        sc = wall_scene(N, h)
        sc = sc.with_(run=Run(integrator=sc.run.integrator, dt=sc.run.dt, t_max=a.t_max, sample_dt=sc.run.sample_dt,
                              window=sc.run.window, steady=Steady(rtol=sc.run.steady.rtol)))
        r_orbit = system.physical(x)
        sim = simulate(sc, initial=r_orbit, raise_on_failure=False)
        wins = [{k: getattr(w, k, None) for k in ("t_end", "Rc_mid", "Rc_mid_spread", "period", "alpha")} for w in
                (sim.windows if hasattr(sim, "windows") else [])]
        point = {"h": h, "orbit": {k: v for k, v in rec.items() if k != "vector"}, "contraction": dist,
                 "contraction_rate": float((dist[-1] / dist[1]) ** (1.0 / max(1, a.K - 1))) if dist[1] > 0 else None,
                 "sim_from_orbit": {"status": sim.status.code, "t_end": sim.t_end, "P": sim.period,
                                    "P_err": sim.period_err, "Rc_mid": sim.Rc_mid, "windows": wins}}
        say(f"  simulate from the orbit: {sim.status.code} at t = {sim.t_end}, P' = {sim.period}")
        res["points"].append(point)
        store.write_json(out / "nearly_flat.json", res, indent=1)
    print(json.dumps(res, indent=1, default=str))


if __name__ == "__main__":
    main()
