"""Side-by-side CPU of the forest/hydro parts this session changed, old path against new, in one run
(issue 14; ratios only, CPU seconds = process time, min of ``--reps``).  Output: scripts/forest_bench_parts.out.

1. The RPY mobility above the wall (N = 32 beads, 3-D, a state of the h = 0.3 filament after 200 steps):
   rpy_blocks + slice + transpose (the assembly before) against rpy.wall_mobility_matrix; the largest
   relative difference of the two matrices.
2. One HydroSBDF2 step (drag "rpy", wall) with each assembly (the step before / now).
3. The steric force: 8 x 8 forests of 16 links (the forest_states lattice) at spacings 16, 7, 2.5 b from the
   straight start to t = T: Steric searching every call (the path before) against the contact-free skip;
   whether the final states are equal bit for bit, and the share of skipped searches.
4. fluid_velocity of 64 points and 256 beads above the wall (the mixing tracers' call), in a fresh process
   with WAVEFAMILY_RETAIN_HEAP=0 (glibc's default heap trimming, before) and with retain_heap(): user and
   system CPU per call and minor page faults.

    python3 scripts/forest_bench_parts.py [--reps 3] [--t-max 12]
"""
from __future__ import annotations

import math
import os
import subprocess
import sys
import textwrap
import time

import numpy as np

import _args

DOC = __doc__


def _positive(text: str) -> float:
    import argparse

    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text!r}")
    if not v > 0 or not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text!r}")
    return v


def cpu_min(fn, k, reps):
    best = math.inf
    for _ in range(reps):
        t = time.process_time()
        for _ in range(k):
            fn()
        best = min(best, (time.process_time() - t) / k)
    return best


def main():
    import argparse

    lines_ = DOC.strip().splitlines()
    ap = argparse.ArgumentParser(description=lines_[0], epilog="\n".join(lines_[1:]),
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--reps", type=_args.positive_int, default=3, help="repetitions; the minimum is kept (default 3)")
    ap.add_argument("--t-max", type=_positive, default=12.0, help="forest run length (default 12)")
    args = ap.parse_args()
    import wavefamily as wf
    from wavefamily.chain.simulate import initial_state, model_of
    from wavefamily.hydro.filament import _embed
    from wavefamily.hydro.implicit import HydroSBDF2
    from wavefamily.hydro.rpy import rpy_blocks, wall_mobility_matrix

    lines = [f"# scripts/forest_bench_parts.py, {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, load "
             f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores; CPU per call, min of {args.reps}", ""]

    class OldAssembly(HydroSBDF2):
        def mobility(self, r):
            n, d = r.shape
            x = _embed(self.world(r))
            B = rpy_blocks(x, x, self.a, wall=self.wall, normal=0, self_pairs=np.eye(n, dtype=bool))
            B = B[:, :, self._cols][:, :, :, self._cols]
            return B.transpose(0, 2, 1, 3).reshape(n * d, n * d) / (6.0 * math.pi * self.eta * self.a)

    sc = wf.paper_scene(links=32, h=0.3, wall=True, dimension=3)
    m = model_of(sc)
    new, old = HydroSBDF2(m, 0.04, drag="rpy"), OldAssembly(m, 0.04, drag="rpy")
    s = new.start(initial_state(sc))
    for _ in range(200):
        s = new.step(s)
    r = s["r"]
    Mo, Mn = old.mobility(r), new.mobility(r)
    t_old = cpu_min(lambda: old.mobility(r), 200, args.reps)
    t_new = cpu_min(lambda: new.mobility(r), 200, args.reps)
    lines += ["| part | before (CPU) | now (CPU) | before / now | check |", "|---|---|---|---|---|",
              f"| RPY mobility with the wall, N = 32 | {t_old * 1e6:.0f} us | {t_new * 1e6:.0f} us | {t_old / t_new:.2f}x | "
              f"max rel. difference {np.abs(Mo - Mn).max() / np.abs(Mo).max():.1e} |"]
    print("\n".join(lines), flush=True)
    so, sn = dict(s), dict(s)
    t_old = cpu_min(lambda: old.step(so), 100, args.reps)
    t_new = cpu_min(lambda: new.step(sn), 100, args.reps)
    lines.append(f"| HydroSBDF2 step, RPY + wall, N = 32 | {t_old * 1e6:.0f} us | {t_new * 1e6:.0f} us | {t_old / t_new:.2f}x | "
                 "the same scheme |")
    print(lines[-1], flush=True)

    from wavefamily.chain.collective import _build, point_spec
    from wavefamily.chain.forest import simulate_forest
    from wavefamily.chain.steric import Steric

    class SearchEveryCall(Steric):
        def _still_clear(self, X):
            return False

    for sp in (16.0, 7.0, 2.5):
        spec = point_spec(n_side=8, spacing=sp, t_max=args.t_max)
        mm, anchors, dirs, st = _build(spec)
        ref = SearchEveryCall(st.filament, st.index, st.sigma, st.strength)
        kw = dict(drag="local", dt=spec["dt"], t_max=spec["t_max"], sample_dt=spec["sample_dt"],
                  amplitude=spec["amplitude"], seed=spec["seed"])
        res, cpu = {}, {}
        for tag, obj in (("before", ref), ("now", st)):
            best = math.inf
            for _ in range(max(1, args.reps - 1)):
                t = time.process_time()
                res[tag] = simulate_forest([mm] * len(anchors), anchors, dirs, steric=obj, **kw)
                best = min(best, time.process_time() - t)
            cpu[tag] = best
        same = np.array_equal(res["before"].final["r"], res["now"].final["r"])
        share = st.n_skipped / max(1, st.n_skipped + st.n_searched)
        lines.append(f"| 8 x 8 forest + steric, spacing {sp:g} b, t = {args.t_max:g} | {cpu['before']:.2f} s | "
                     f"{cpu['now']:.2f} s | {cpu['before'] / cpu['now']:.2f}x | final state bit for bit: {same}; "
                     f"{share:.0%} of the searches skipped |")
        print(lines[-1], flush=True)

    code = textwrap.dedent("""
        import resource, sys, numpy as np
        from wavefamily.hydro.flow import fluid_velocity
        from wavefamily.hydro._heap import retain_heap
        status = retain_heap()
        rng = np.random.default_rng(0)
        Y = rng.normal(size=(256, 3)) * 5; Y[:, 0] = np.abs(Y[:, 0]) - 0.4
        P = rng.normal(size=(64, 3)) * 5; P[:, 0] = np.abs(P[:, 0]) - 0.9
        F = rng.normal(size=(256, 3))
        fluid_velocity(P, Y, F, 0.5, 0.1, wall=-1.0)
        r0 = resource.getrusage(resource.RUSAGE_SELF)
        for _ in range(20):
            U = fluid_velocity(P, Y, F, 0.5, 0.1, wall=-1.0)
        r1 = resource.getrusage(resource.RUSAGE_SELF)
        print((r1.ru_utime - r0.ru_utime) / 20, (r1.ru_stime - r0.ru_stime) / 20,
              (r1.ru_minflt - r0.ru_minflt) / 20, float(np.abs(U).sum()).hex(), status)
    """)
    got = {}
    for tag, env in (("before", "0"), ("now", "")):
        e = dict(os.environ, WAVEFAMILY_RETAIN_HEAP=env, PYTHONPATH=os.pathsep.join(sys.path))
        best = None
        for _ in range(args.reps):
            out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=e, check=True)
            u, sy, fl, h, st_ = out.stdout.split(maxsplit=4)
            st_ = st_.strip()
            v = (float(u) + float(sy), float(u), float(sy), float(fl), h, st_)
            best = v if best is None or v[0] < best[0] else best
        got[tag] = best
    b, n = got["before"], got["now"]
    lines.append(f"| fluid_velocity 64 x 256, wall (user + system) | {b[0] * 1e3:.1f} ms ({b[1] * 1e3:.1f} + {b[2] * 1e3:.1f}), "
                 f"{b[3]:.0f} faults | {n[0] * 1e3:.1f} ms ({n[1] * 1e3:.1f} + {n[2] * 1e3:.1f}), {n[3]:.0f} faults | "
                 f"{b[0] / n[0]:.2f}x | same result bit for bit: {b[4] == n[4]} (heap: {b[5]} / {n[5]}) |")
    text = "\n".join(lines)
    print(lines[-1])
    with open(os.path.join(os.path.dirname(os.path.abspath(__file__)), "forest_bench_parts.out"), "w") as f:
        f.write(text + "\n")


if __name__ == "__main__":
    main()
