"""References for tests/test_chain_references.py, each from a code path that the test's chain run
does not share (printed; the test quotes them with this provenance).

1. The continuum rotating state (wavefamily.filament.rotating_filament: the co-rotating BVP of
   Eq. R2 by solve_bvp, tol 1e-8) at the 64-link chain's length L' = 64 b / rho0 = 29.7062, h = 0:
   Rc_mid and P'.  A different model (the continuum) and different code (no ChainModel).
2. The paper's wall scene at 64 links, h = 0.3 (Eq. wallforce, strength 1, width 1, 3-D, straight
   start, seed 0), integrated by RK4 at dt = 0.004 (the explicit Runge-Kutta of the paper, not the
   SBDF2 the test runs; RK4's time error at this step is ~1e-12, docs/chain.md) to the steady state
   (rtol 1e-4, windows of 100): P', Rc', alpha and the flatness x_rms / y_rms.

    PYTHONPATH=$PWD python3 scripts/make_chain_references.py [continuum|wall]
"""

import sys
import time

import wavefamily as wf
from wavefamily.chain.studies import RHO0
from wavefamily.scene import Observe, Run


def continuum():
    t0 = time.perf_counter()
    L = 64 * 1.0 / RHO0
    r = wf.rotating_filament(L)
    print(f"continuum L'={L!r}: Rc_mid={r.Rc_mid!r} period={r.period!r} status={r.status.name} "
          f"({time.perf_counter() - t0:.1f} s)", flush=True)


def wall():
    t0 = time.perf_counter()
    sc = wf.paper_scene(links=64, h=0.3, wall=True).with_(
        run=Run(integrator="rk4", dt=0.004, t_max=3000.0, sample_dt=0.1, window=100.0),
        observe=Observe(quantities=("Rc_mid", "period", "alpha", "extent")))
    r = wf.simulate(sc)
    print(f"wall rk4 dt=0.004: status={r.status.code} t_end={r.t_end} Rc_mid={r.Rc_mid!r} period={r.period!r} "
          f"period_err={r.period_err!r} alpha={r.alpha!r} flatness={r.extent[0] / r.extent[1]!r} "
          f"min_x={r.final_state[:, 0].min()!r} ({time.perf_counter() - t0:.1f} s)", flush=True)


if __name__ == "__main__":
    which = sys.argv[1:] or ["continuum", "wall"]
    for w in which:
        {"continuum": continuum, "wall": wall}[w]()
