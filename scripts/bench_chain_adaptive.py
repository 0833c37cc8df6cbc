"""What accuracy costs on the bead chain (issue 14, priority 3): CPU seconds to reach the
64-link steady state (h = 0, 3-D, straight start) within 0.5%, 0.05% and 0.005% of the converged
value, asking for a step (fixed-step SBDF2, the user picks dt) or for an accuracy: the
error-controlled step ``simulate(scene, rtol=RTOL_PER_ACCURACY * accuracy)`` (variable-step
SBDF2 with an embedded error estimate, error per unit step; the factor 1/7 is the measured
ratio of the observables' error to rtol, ~6.6-6.9 over rtol = 1e-6 ... 1e-3 at N = 64) and,
with --halving, :func:`wavefamily.chain.simulate_to_accuracy` (step halving on the steady
observables), with the numpy step and with the compiled step (WAVEFAMILY_CHAIN_KERNEL=c),
side by side in this one process.

The converged value is the paper's scheme (RK4 at dt = 0.001) on the same model:
Rc' = 2.70958728, P' = 17.06870418 (docs/chain_work_precision.csv, scripts/bench_chain.py part 1);
error = max relative error of Rc' and P'.

Kernels: ``numpy`` (the reference), ``c`` (the compiled fixed step, and the error-controlled step's
whole loop -- variable step, estimate, controller -- in one C call per sample, accel.CAdaptive) and
``c-pyloop`` (the compiled fixed step under the Python controller and the numpy variable step:
the state before the loop was compiled, kept here to measure what compiling it bought).

    PYTHONPATH=$PWD python3 scripts/bench_chain_adaptive.py [--N 64] [--kernels numpy c c-pyloop] [--halving]
"""

from __future__ import annotations

import argparse
import os
import time

from wavefamily.chain.simulate import simulate, simulate_to_accuracy
from wavefamily.scene import Effects, Filament, Observe, Run, Scene, Steady

REF = {64: {"Rc_mid": 2.70958728, "period": 17.06870418}}
TOLS = (5e-3, 5e-4, 5e-5)
FIXED_DT = (0.1, 0.05, 0.02)  # 0.01 and 0.005 (errors 1.2e-5, 2.9e-6) are never the cheapest for these targets
RTOL_PER_ACCURACY = 1.0 / 7.0


def scene(N, dt):
    return Scene(name=f"adaptive_N{N}_{dt}", filament=Filament(links=N), effects=Effects(dimension=3),
                 run=Run(integrator="sbdf2", dt=dt, t_max=3000.0, sample_dt=0.1 if dt <= 0.1 else dt,
                         window=100.0, steady=Steady(rtol=1e-4)),
                 observe=Observe(quantities=("Rc_mid", "period", "alpha")))


def main(N=64, kernels=("numpy", "c"), halving=False):
    ref = REF[N]

    def err(res):
        return max(abs(res.Rc_mid / ref["Rc_mid"] - 1), abs(res.period / ref["period"] - 1))

    print(f"N = {N}, h = 0, 3-D, straight start; error = max relative error of Rc', P' against RK4 dt = 0.001; "
          f"CPU = time.process_time of this process")
    print("| kernel | run | dt | steps | CPU s | error | cheapest fixed step meeting the accuracy |")
    print("|---|---|---|---|---|---|---|")
    rows = []
    from wavefamily.chain import accel

    compiled_loop = accel.CAdaptive
    for kernel in kernels:
        os.environ["WAVEFAMILY_CHAIN_KERNEL"] = "c" if kernel.startswith("c") else kernel
        accel.CAdaptive = (lambda integ: None) if kernel == "c-pyloop" else compiled_loop
        if kernel != "c-pyloop":  # (c-pyloop is compared with the c fixed step measured just before)
            fixed = []
        for dt in FIXED_DT if kernel != "c-pyloop" else ():  # (its fixed step is the c one)
            c0 = time.process_time()
            res = simulate(scene(N, dt))
            c = time.process_time() - c0
            fixed.append((dt, c, err(res)))
            rows.append({"kernel": kernel, "run": "fixed", "dt": dt, "steps": res.steps, "cpu": c, "error": err(res)})
            print(f"| {kernel} | fixed sbdf2 | {dt:g} | {res.steps} | {c:.2f} | {err(res):.1e} | |", flush=True)
        for tol in TOLS:
            rtol = tol * RTOL_PER_ACCURACY
            c0 = time.process_time()
            res = simulate(scene(N, 0.1), rtol=rtol)
            c = time.process_time() - c0
            best = min((x for x in fixed if x[2] <= tol), key=lambda x: x[1], default=None)
            note = f"dt = {best[0]:g}: {best[1]:.2f} s ({c / best[1]:.2f}x)" if best else "none"
            rows.append({"kernel": kernel, "run": f"rtol {rtol:.3g}", "steps": res.steps, "cpu": c,
                         "error": err(res), "rejected": res.rejected_steps})
            print(f"| {kernel} | simulate(rtol={rtol:.3g}) for {tol:g} ({res.rejected_steps} rejected) | "
                  f"{res.dt_range[0]:.2g} .. {res.dt_range[1]:.3g} | {res.steps} | {c:.2f} | {err(res):.1e} | {note} |",
                  flush=True)
        for tol in TOLS if halving else ():
            c0 = time.process_time()
            a = simulate_to_accuracy(scene(N, 0.1), tol)
            c = time.process_time() - c0
            best = min((x for x in fixed if x[2] <= tol), key=lambda x: x[1], default=None)
            note = f"dt = {best[0]:g}: {best[1]:.2f} s" if best else "none"
            rows.append({"kernel": kernel, "run": f"accuracy {tol:g}", "dt": a.dts[-1], "steps": a.steps, "cpu": c,
                         "error": err(a.result), "estimate": a.error, "ok": a.ok})
            print(f"| {kernel} | accuracy {tol:g} (estimate {a.error:.1e}, ok={a.ok}) | "
                  f"{' -> '.join(f'{d:.3g}' for d in a.dts)} | {a.steps} | {c:.2f} | {err(a.result):.1e} | {note} |",
                  flush=True)
    return rows


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--N", type=int, default=64, choices=sorted(REF))
    ap.add_argument("--kernels", nargs="+", default=["numpy", "c", "c-pyloop"], choices=["numpy", "c-pyloop", "c"])
    ap.add_argument("--halving", action="store_true", help="also simulate_to_accuracy (step halving)")
    args = ap.parse_args()
    main(args.N, tuple(args.kernels), args.halving)
