"""The Lyapunov stage's flow map, before/after side by side in one process (issue 14, task nflat).

lyapunov(k = 3, the nearly-flat study's settings except t_max: tau = 1/omega0 -> M = 54 steps, 10 blocks)
on the 64-link wall scene at h = 0.42 from the committed flat orbit, with each flow map over tau

* "before": ChainSystem.flow, the compiled SBDF2 step called once per step from Python (what lyapunov did);
* "after":  wavefamily.dynamics.lyapunov.chain_flow, the same steps in one C call (SBDF2.run_samples);
* "numpy":  the numpy step (the reference), over a tenth of the time.

CPU seconds (time.process_time) and the exponents; before and after must agree to the bit.
Run: OMP_NUM_THREADS=1 PYTHONPATH=$PWD python3 scripts/bench_lyapunov_flow.py [--t-max 216]
"""

import argparse
import sys
import time

import numpy as np

import wavefamily.dynamics.lyapunov  # noqa: F401  (the module; the package exports the function under its name)
from wavefamily.dynamics import nearly_flat as nf

L = sys.modules["wavefamily.dynamics.lyapunov"]


def run(sc, fs, kernel, per_step, t_max):
    orig = L.chain_flow
    if per_step:
        L.chain_flow = lambda s, x, T: s.flow(x, T)
    try:
        c0 = time.process_time()
        r = L.lyapunov(sc, 3, t_transient=21.6, t_max=t_max, start=fs, n_blocks=10, kernel=kernel)
        return time.process_time() - c0, r
    finally:
        L.chain_flow = orig


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--t-max", type=float, default=216.0)
    ap.add_argument("--repeat", type=int, default=2)
    a = ap.parse_args()
    sc, fs = nf._scene(64, 0.42), nf.flat_start(64)
    run(sc, fs, "c", False, 10.8)  # warm: the kernel's build/load
    for _ in range(a.repeat):
        cb, rb = run(sc, fs, "c", True, a.t_max)
        ca, ra = run(sc, fs, "c", False, a.t_max)
        steps = rb.flow_maps * rb.info["steps_per_interval"]
        print(f"before (per-step compiled): {cb:6.2f} CPU s  {cb / steps * 1e6:5.1f} us/step  exponents {rb.exponents}")
        print(f"after  (chain_flow):        {ca:6.2f} CPU s  {ca / steps * 1e6:5.1f} us/step  exponents {ra.exponents}")
        print(f"ratio {cb / ca:.2f}; identical exponents: {np.array_equal(rb.exponents, ra.exponents)}, "
              f"identical final state: {np.array_equal(rb.vector, ra.vector)}")
    cn, rn = run(sc, fs, "numpy", False, a.t_max / 10)
    print(f"numpy reference over t_max / 10: {cn:6.2f} CPU s  "
          f"{cn / (rn.flow_maps * rn.info['steps_per_interval']) * 1e6:5.1f} us/step")


if __name__ == "__main__":
    main()
