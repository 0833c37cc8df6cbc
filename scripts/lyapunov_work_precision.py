"""Work-precision of wavefamily.lyapunov (issue 11): the error bar of lambda_max against wall time,
and the cost of k tangent vectors against the plain simulation, measured side by side in one run.

    PYTHONPATH=$PWD python3 scripts/lyapunov_work_precision.py [--out results.json] [--quick]

Systems: Lorenz (ODESystem, RK4 dt = 0.01, tau = 0.1, vectorised flow) and the planar 16-link
chain at h = 0 (SBDF2 dt = 0.05, tau = 1/omega0).  Speeds are ratios within this run only.
"""

import argparse
import json
import sys
import time

import numpy as np

import wavefamily as wf
from wavefamily import store
from wavefamily.dynamics.lyapunov import chain_system, start_vector
from wavefamily.orbits import ODESystem
from wavefamily.chain.simulate import initial_state
from wavefamily.scene import paper_scene


def lorenz(x):
    return np.array([10.0 * (x[1] - x[0]), x[0] * (28.0 - x[2]) - x[1], x[0] * x[1] - 8.0 / 3.0 * x[2]])


def obstacle_step_cost(n_steps=1000, reps=3):
    """CPU time per SBDF2 step of the 64-link chain (dt = 0.05) from one settled state per geometry:
    no obstacle (plain SBDF2, numpy), and for a post at d = 5 and a square lattice a = 8 the explicit
    and the linearly implicit repulsion, interleaved over ``reps`` repetitions (min taken), in one run."""
    from wavefamily.chain.integrators import SBDF2
    from wavefamily.chain.obstacles import ContactCheckedStepper
    from wavefamily.dynamics.obstacle_study import scene_for

    rows = []
    cases = {}
    for geo, val in (("free", None), ("post", 5.0), ("square", 8.0)):
        sc = scene_for(geo, val, dt=0.05)
        T = 100.0 if geo == "free" else 60.0
        system = chain_system(sc, int(round(T / 0.05)))
        x = start_vector(system, sc, initial_state(sc))
        x = system.flow(x, T)  # settled (with obstacles: in contact with the posts)
        cases[(geo, val)] = (system, system.unpack(x))
    best = {}
    for _ in range(reps):
        for (geo, val), (system, st0) in cases.items():
            for treatment in ((None,) if geo == "free" else ("explicit", "implicit")):
                if treatment is None:
                    integ = SBDF2(system.model, 0.05, kernel="numpy")
                else:
                    integ = ContactCheckedStepper("sbdf2", system.model, 0.05, system.obstacle_set, treatment=treatment)
                st = dict(st0)
                t0 = time.process_time()
                for _ in range(n_steps):
                    st = integ.step(st)
                dt_cpu = (time.process_time() - t0) / n_steps
                key = (geo, val, treatment)
                best[key] = min(best.get(key, float("inf")), dt_cpu)
    base = best[("free", None, None)]
    for (geo, val, treatment), c in best.items():
        rows.append({"geometry": geo, "value": val, "treatment": treatment or "none", "cpu_ms_per_step": 1e3 * c,
                     "ratio_to_free": c / base})
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=None)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--steps-only", action="store_true", help="only the obstacle step costs")
    a = ap.parse_args(argv)
    out = {"environment": store.environment(), "lorenz": [], "chain": [], "tangent_cost": []}
    out["obstacle_step_cost"] = obstacle_step_cost(n_steps=200 if a.quick else 1000)
    for row in out["obstacle_step_cost"]:
        print("step", row, flush=True)
    if a.steps_only:
        if a.out:
            store.write_json(a.out, {"kind": "lyapunov_work_precision", **store.jsonable(out)})
        return 0
    T_list = [25.0, 50.0, 100.0] if a.quick else [25.0, 50.0, 100.0, 200.0, 400.0, 800.0]
    for T in T_list:
        r = wf.lyapunov(ODESystem(lorenz, 3, steps=10), 1, t_transient=10.0, t_max=T, tau=0.1, start=[1.0, 1.0, 1.0],
                        vectorized=True, n_blocks=10)
        row = {"t_max": T, "lambda1": float(r.exponents[0]), "err": float(r.errors[0]), "seconds": r.seconds,
               "abs_dev_from_0.9056": abs(float(r.exponents[0]) - 0.9056)}
        out["lorenz"].append(row)
        print("lorenz", row, flush=True)
    sc = paper_scene(16, 0.0, dimension=2).with_(**{"run.dt": 0.05})
    # one settled start shared by every chain run
    sys0 = chain_system(sc, 1)
    x0 = start_vector(sys0, sc, initial_state(sc))
    settle = chain_system(sc, int(round(200.0 / 0.05)))
    r_start = settle.physical(settle.flow(x0, 200.0))
    for T in ([50.0, 100.0] if a.quick else [50.0, 100.0, 200.0, 400.0]):
        r = wf.lyapunov(sc, 2, t_transient=20.0, t_max=T, start=r_start, n_blocks=10)
        row = {"t_max": T, "lambda": r.exponents.tolist(), "err": r.errors.tolist(), "seconds": r.seconds}
        out["chain"].append(row)
        print("chain", row, flush=True)
    # cost of k tangent vectors vs the plain flow over the same time (same system, same start)
    T = 50.0
    plain = chain_system(sc, int(round((1.0 / sys0.model.omega0) / 0.05)))
    tau = plain.steps * 0.05
    x = start_vector(plain, sc, r_start)
    t0 = time.perf_counter()
    for _ in range(int(T / tau)):
        x = plain.flow(x, tau)
    t_plain = time.perf_counter() - t0
    for k in (1, 2, 4, 8):
        r = wf.lyapunov(sc, k, t_transient=0.0, t_max=T, start=r_start, n_blocks=5)
        row = {"k": k, "seconds": r.seconds, "plain_seconds": t_plain, "ratio": r.seconds / t_plain,
               "flow_maps": r.flow_maps}
        out["tangent_cost"].append(row)
        print("cost", row, flush=True)
    if a.out:
        store.write_json(a.out, {"kind": "lyapunov_work_precision", **store.jsonable(out)})
    return 0


if __name__ == "__main__":
    sys.exit(main())
