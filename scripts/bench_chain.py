"""Benchmark of the bead-chain integrators and of building only the named terms.

Part 1 (the issue's target and the work-precision data): for N = 64, 32 (or --Ns ...), h = 0, 3-D, the reference is the paper's scheme (RK4, dt = 0.001) run to a steady
state; every other (integrator, dt) runs the same scene side by side in this one process, and
we report |Rc'/Rc'_ref - 1|, |P'/P'_ref - 1| and wall time / reference wall time.
Writes docs/chain_work_precision.csv and docs/chain_work_precision.png.

Part 2 ("builds only what it names"): the same planar chain (no flow, no wall) stepped by a
model built from its named terms (2 coordinates, Bending + Motor) and by one that carries every
term and a third coordinate (Flow with v_s = 0, a Wall of zero strength and its singular plane far away, z-x plane embedded in
3-D): same trajectory, cost ratio printed.

    python scripts/bench_chain.py                  # ~10 minutes on one core
    python scripts/bench_chain.py --part 1 --Ns 128  # add N = 128 to the table
    python scripts/bench_chain.py --part 3           # per-step cost, before/after side by side
    python scripts/bench_chain.py --part 4           # accuracy-driven step vs fixed dt
    python scripts/bench_chain.py --part 5           # Newton iterations per step against dt
    python scripts/bench_chain.py --part 6           # RK4: numpy against the compiled step

Part 3 (issue 14): per-step CPU and wall time of simulate() at N = 64, 128 and dt = 0.005 .. 0.1,
the branch-start commit against this tree, alternating subprocesses, min of 3.

Part 6 (issue 14): the paper's RK4 at dt = 0.001, numpy step against the compiled one
(``RK4(kernel="c")``, accel.CRK4): CPU per step, alternating in this process, min of 3, from a
converged state, with the largest difference of the states reached; then the compiled RK4's run
of part 1's 64-link scene to its steady state against part 1's numpy values (REF64).
"""

from __future__ import annotations

import argparse
import csv
import time
from pathlib import Path

import numpy as np

from wavefamily.chain.integrators import SBDF2, RK4
from wavefamily.chain.model import Bending, ChainModel, Flow, Motor, Wall
from wavefamily.chain.simulate import initial_state, model_of, simulate
from wavefamily.scene import Effects, Filament, Observe, Run, Scene, Steady

ROOT = Path(__file__).resolve().parents[1]


def scene(N, integrator, dt):
    return Scene(name=f"bench_N{N}_{integrator}_{dt}", filament=Filament(links=N), effects=Effects(dimension=3),
                 run=Run(integrator=integrator, dt=dt, t_max=3000.0, sample_dt=0.1 if dt <= 0.1 else dt,
                         window=100.0, steady=Steady(rtol=1e-4)),
                 observe=Observe(quantities=("Rc_mid", "period", "alpha")))


def part1(Ns):
    rows = []
    cases = {"rk4": [0.001, 0.002, 0.004, 0.005], "imex_euler": [0.002, 0.005, 0.01, 0.02, 0.05],
             "sbdf2": [0.005, 0.01, 0.02, 0.05, 0.1]}
    for N in Ns:
        ref = simulate(scene(N, "rk4", 0.001))
        print(f"N={N} reference rk4 dt=0.001: Rc'={ref.Rc_mid:.8f} P'={ref.period:.8f} "
              f"t_end={ref.t_end} wall={ref.wall_time:.2f}s", flush=True)
        for integ, dts in cases.items():
            for dt in dts:
                r = ref if (integ, dt) == ("rk4", 0.001) else simulate(scene(N, integ, dt))
                row = {"N": N, "integrator": integ, "dt": dt, "Rc_mid": r.Rc_mid, "period": r.period,
                       "err_Rc": abs(r.Rc_mid / ref.Rc_mid - 1), "err_P": abs(r.period / ref.period - 1),
                       "wall_time": r.wall_time, "speedup": ref.wall_time / r.wall_time, "t_end": r.t_end,
                       "steps": r.steps, "rescued_steps": r.rescued_steps}
                rows.append(row)
                print(f"  {integ:10s} dt={dt:<6g} err_Rc={row['err_Rc']:.2e} err_P={row['err_P']:.2e} "
                      f"wall={r.wall_time:7.2f}s  speedup={row['speedup']:6.1f}x  t_end={r.t_end} rescued={r.rescued_steps}",
                      flush=True)
    return rows


def write(rows):
    out = ROOT / "docs" / "chain_work_precision.csv"
    if out.exists():  # keep the rows of chain sizes not rerun now
        done = {r["N"] for r in rows}
        with out.open() as fh:
            old = [r for r in csv.DictReader(fh) if int(r["N"]) not in done]
        for r in old:
            for k in r:
                r[k] = r[k] if k == "integrator" else (int(r[k]) if k in ("N", "steps", "rescued_steps") else float(r[k]))
        rows = old + rows
    with out.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, key, label in ((axes[0], "err_Rc", "|Rc'/Rc'_ref - 1|"), (axes[1], "err_P", "|P'/P'_ref - 1|")):
        for N in sorted({r["N"] for r in rows}):
            for integ, mk in (("rk4", "o"), ("imex_euler", "s"), ("sbdf2", "^")):
                sel = [r for r in rows if r["N"] == N and r["integrator"] == integ and r[key] > 0]
                if sel:
                    ax.loglog([r["wall_time"] for r in sel], [r[key] for r in sel], mk + "-",
                              label=f"{integ} N={N}")
        ax.axhline(5e-3, color="k", lw=0.8, ls="--")
        ax.set_xlabel("wall time to steady state [s]")
        ax.set_ylabel(label + " vs RK4 dt=0.001")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle("chain work-precision, h = 0, 3-D (dashed: the 0.5% target)")
    fig.tight_layout()
    fig.savefig(ROOT / "docs" / "chain_work_precision.png", dpi=120)
    print(f"wrote {out} and docs/chain_work_precision.png")


def part2(N=64, steps=3000):
    minimal = Scene(filament=Filament(links=N), effects=Effects(dimension=2))
    m2 = model_of(minimal)
    # the same physics with every term and the third coordinate carried along
    m3 = ChainModel(N=N, b=1.0, C=20.0, f_k=2.0, nu=1.0, dimension=3, bending=Bending.build(N, 1.0, 20.0),
                    terms=(Motor(f_k=2.0), Flow(v_s=0.0), Wall(strength=0.0, width=1e6)))
    r2 = initial_state(minimal)
    r3 = np.stack([r2[:, 0], np.zeros(N), r2[:, 1]], axis=1)
    for cls, dt in ((RK4, 0.001), (SBDF2, 0.02)):
        times = {}
        finals = {}
        for label, m, r0 in (("named terms, 2-D", m2, r2), ("all terms, 3-D", m3, r3)):
            integ = cls(m, dt)
            s = integ.start(r0)
            t0 = time.perf_counter()
            for _ in range(steps):
                s = integ.step(s)
            times[label] = time.perf_counter() - t0
            finals[label] = s["r"]
        same = np.abs(finals["named terms, 2-D"] - finals["all terms, 3-D"][:, [0, 2]]).max()
        print(f"{cls.name}: {steps} steps: named-only {times['named terms, 2-D']:.3f}s, all terms "
              f"{times['all terms, 3-D']:.3f}s, ratio {times['all terms, 3-D'] / times['named terms, 2-D']:.2f}x "
              f"(same trajectory to {same:.1e})")


# Part 3: per-step cost, before (the branch-start commit, exported by `git archive` into a temporary
# folder) and after (this tree), side by side in alternating subprocesses; each measures simulate()
# over 2000 steps from a converged state (no start transient, no rescued steps; imports and a first
# call outside the timing), at the scene's sampling (sample_dt = max(0.1, dt)), and reports CPU
# (process time: all threads) and wall microseconds per step.
BEFORE = "cbd74f0"  # the branch start of the kernel session (compiled step called once per step from Python)
BEFORE_KERNEL = "c"  # (8635350 with "numpy": the second session's start, scripts/bench_chain_part3.out of then)
_MEASURE = r"""
import json, sys, time
import numpy as np
import wavefamily as wf
from wavefamily.scene import Run
N, dt, steps, warm = int(sys.argv[1]), float(sys.argv[2]), int(sys.argv[3]), np.load(sys.argv[4])
from wavefamily.chain import simulate  # imported (and a first call made) outside the timing
t_span = steps * dt
sc = wf.paper_scene(links=N).with_(run=Run(dt=dt, t_max=t_span, sample_dt=max(0.1, dt), window=t_span / 2, steady=None))
simulate(sc.with_(run=Run(dt=dt, t_max=40 * max(0.1, dt), sample_dt=max(0.1, dt), window=20 * max(0.1, dt), steady=None)),
         initial=warm, raise_on_failure=False)
c0, w0 = time.process_time(), time.perf_counter()
res = simulate(sc, initial=warm, raise_on_failure=False)
c1, w1 = time.process_time(), time.perf_counter()
print(json.dumps({"cpu_us": 1e6 * (c1 - c0) / res.steps, "wall_us": 1e6 * (w1 - w0) / res.steps, "steps": res.steps,
                  "status": res.status.code, "rescued": res.rescued_steps}))
"""


def part3(Ns=(64, 128), dts=(0.005, 0.02, 0.05, 0.1), repeats=3, steps=2000):
    """Per-step CPU of simulate(): the branch start (BEFORE), this tree's numpy step and its
    compiled step (WAVEFAMILY_CHAIN_KERNEL=c), alternating subprocesses, min of ``repeats``."""
    import json
    import os
    import subprocess
    import sys
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run(f"git -C {ROOT} archive {BEFORE} | tar -x -C {tmp}", shell=True, check=True)
        configs = {"before": (tmp, BEFORE_KERNEL), "numpy": (str(ROOT), "numpy"), "c": (str(ROOT), "c")}
        warm = {}
        for N in Ns:  # a converged state to start from (this tree; every config starts from it)
            base = Scene(name="warm", filament=Filament(links=N), effects=Effects(dimension=3),
                         run=Run(dt=0.02, t_max=200.0, window=100.0, steady=None))
            warm[N] = str(Path(tmp) / f"warm{N}.npy")
            np.save(warm[N], simulate(base, raise_on_failure=False).final_state)
        print(f"per-step cost of simulate() (us per step, min of {repeats}; CPU and wall; {steps} steps per run; "
              f"3-D, h = 0, from a converged state); before = {BEFORE} with kernel {BEFORE_KERNEL}")
        print("| N | dt | before CPU | numpy CPU | C CPU | before wall | numpy wall | C wall | CPU before/C |")
        print("|---|---|---|---|---|---|---|---|---|")
        rows = []
        for N in Ns:
            for dt in dts:
                best = {k: None for k in configs}
                for _ in range(repeats):
                    for label, (tree, kernel) in configs.items():
                        env = dict(os.environ, PYTHONPATH=tree, WAVEFAMILY_CHAIN_KERNEL=kernel)
                        out = subprocess.run([sys.executable, "-c", _MEASURE, str(N), str(dt), str(steps), warm[N]],
                                             env=env, capture_output=True, text=True, check=True, cwd=tree)
                        m = json.loads(out.stdout.strip().splitlines()[-1])
                        if best[label] is None or m["cpu_us"] < best[label]["cpu_us"]:
                            best[label] = m
                b, a, c = best["before"], best["numpy"], best["c"]
                rows.append((N, dt, b, a, c))
                print(f"| {N} | {dt:g} | {b['cpu_us']:.1f} | {a['cpu_us']:.1f} | {c['cpu_us']:.1f} | {b['wall_us']:.1f} | "
                      f"{a['wall_us']:.1f} | {c['wall_us']:.1f} | {b['cpu_us'] / c['cpu_us']:.2f}x |", flush=True)
    return rows


# Part 5: Newton iterations of the projection per step against dt (issue 14: does the projection
# cost rise at large dt?), N = 64, 128, 3-D, h = 0: the compiled SBDF2 stepped directly (no
# sampling) for 2000 steps from a converged state after 50 steps of its own, and through
# simulate() from the same state (its restart included), as part 3 runs it.
def part5(Ns=(64, 128), dts=(0.005, 0.02, 0.05, 0.1), steps=2000):
    import os

    os.environ["WAVEFAMILY_CHAIN_KERNEL"] = "c"
    print(f"Newton iterations per step (compiled SBDF2, 3-D, h = 0, {steps} steps from a converged state)")
    print("| N | dt | stepped directly | through simulate() (restart included) | rescued |")
    print("|---|---|---|---|---|")
    for N in Ns:
        base = Scene(name="warm", filament=Filament(links=N), effects=Effects(dimension=3),
                     run=Run(dt=0.02, t_max=200.0, window=100.0, steady=None))
        warm = simulate(base, raise_on_failure=False).final_state
        m = model_of(base)
        for dt in dts:
            f = SBDF2(m, dt)
            s = f.start(warm)
            for _ in range(50):
                s = f.step(s)
            n0 = f.n_newton
            for _ in range(steps):
                s = f.step(s)
            t_span = steps * dt
            sc = base.with_(run=Run(dt=dt, t_max=t_span, sample_dt=max(0.1, dt), window=t_span / 2, steady=None))
            res = simulate(sc, initial=warm, raise_on_failure=False)
            print(f"| {N} | {dt:g} | {(f.n_newton - n0) / steps:.4f} | {res.newton_iterations / res.steps:.4f} | "
                  f"{res.rescued_steps} |", flush=True)


# Part 4: CPU to reach the 64-link steady state (h = 0, 3-D) within 0.5%, 0.05%, 0.005% of the
# converged value (the paper's RK4 at dt = 0.001 on the same model: Rc' = 2.70958728,
# P' = 17.06870418, docs/chain_work_precision.csv), fixed-step SBDF2 (today's path: the user picks
# dt) against simulate_to_accuracy (the user picks the accuracy), side by side in this process.
REF64 = {"Rc_mid": 2.70958728, "period": 17.06870418}


def part4(N=64):
    from wavefamily.chain.simulate import simulate_to_accuracy

    def err(res):
        return max(abs(res.Rc_mid / REF64["Rc_mid"] - 1), abs(res.period / REF64["period"] - 1))

    print(f"N = {N}, h = 0, 3-D, straight start; error = max relative error of Rc', P' against RK4 dt = 0.001")
    print("| run | dt | steps | CPU s | error |")
    print("|---|---|---|---|---|")
    fixed = []
    for dt in (0.1, 0.05, 0.02, 0.01, 0.005):
        c0 = time.process_time()
        res = simulate(scene(N, "sbdf2", dt))
        c = time.process_time() - c0
        fixed.append((dt, c, err(res)))
        print(f"| fixed sbdf2 | {dt:g} | {res.steps} | {c:.2f} | {err(res):.1e} |", flush=True)
    for tol in (5e-3, 5e-4, 5e-5):
        c0 = time.process_time()
        a = simulate_to_accuracy(scene(N, "sbdf2", 0.1), tol)
        c = time.process_time() - c0
        # the cheapest fixed step that met the same accuracy (what a user who knew the answer would pick)
        best = min((x for x in fixed if x[2] <= tol), key=lambda x: x[1], default=None)
        note = f"cheapest fixed step meeting it: dt = {best[0]:g}, {best[1]:.2f} s" if best else "no fixed step met it"
        print(f"| accuracy {tol:g} (est. {a.error:.1e}, ok={a.ok}) | {' -> '.join(f'{d:.3g}' for d in a.dts)} | "
              f"{a.steps} | {c:.2f} | {err(a.result):.1e} | {note}", flush=True)


def part6(cases=((16, 2), (64, 3), (128, 3)), repeats=3, steps_numpy=1000, steps_c=20000):
    """RK4 dt 0.001: CPU us per step of RK4.step (numpy) and of RK4.run_samples (compiled; one
    sample every 100 steps, as simulate runs it), min of ``repeats``, alternating; then the
    compiled run of the 64-link steady state against REF64 (part 1's numpy RK4)."""
    print(f"RK4 dt 0.001 per step (CPU us, min of {repeats}; numpy {steps_numpy} steps, compiled {steps_c}; "
          "h = 0, from a converged state)")
    print("| N | D | numpy CPU us | C CPU us | numpy / C | max abs state difference after the numpy steps |")
    print("|---|---|---|---|---|---|")
    for N, D in cases:
        base = Scene(name="warm", filament=Filament(links=N), effects=Effects(dimension=D),
                     run=Run(dt=0.02, t_max=200.0, window=100.0, steady=None))
        warm = simulate(base, raise_on_failure=False).final_state
        m = model_of(base)
        best = {"numpy": np.inf, "c": np.inf}
        diff = None
        for _ in range(repeats):
            a = RK4(m, 0.001, kernel="numpy")
            s = a.start(warm)
            t0 = time.process_time()
            for _ in range(steps_numpy):
                s = a.step(s)
            best["numpy"] = min(best["numpy"], (time.process_time() - t0) / steps_numpy)
            c = RK4(m, 0.001, kernel="c")
            rows = np.arange(N)
            out = np.empty((steps_numpy // 100, N, D))
            same, _, _ = c.run_samples(c.start(warm), steps_numpy // 100, 100, rows, out)
            diff = float(np.max(np.abs(same["r"] - s["r"])))
            out = np.empty((steps_c // 100, N, D))
            t0 = time.process_time()
            c.run_samples(c.start(warm), steps_c // 100, 100, rows, out)
            best["c"] = min(best["c"], (time.process_time() - t0) / steps_c)
        print(f"| {N} | {D} | {best['numpy'] * 1e6:.1f} | {best['c'] * 1e6:.2f} | {best['numpy'] / best['c']:.0f}x | "
              f"{diff:.1e} |", flush=True)
    import os

    os.environ["WAVEFAMILY_CHAIN_KERNEL"] = "c"
    t0 = time.process_time()
    ref = simulate(scene(64, "rk4", 0.001))
    cpu = time.process_time() - t0
    print(f"compiled RK4 dt 0.001, N = 64, 3-D, to the steady state: Rc' = {ref.Rc_mid:.8f}, P' = {ref.period:.8f} "
          f"(part 1, numpy: {REF64['Rc_mid']:.8f}, {REF64['period']:.8f}; relative differences "
          f"{abs(ref.Rc_mid / REF64['Rc_mid'] - 1):.1e}, {abs(ref.period / REF64['period'] - 1):.1e}), "
          f"t_end = {ref.t_end:g}, {ref.steps} steps, {cpu:.1f} CPU s")


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--Ns", type=int, nargs="+", default=[64, 32],
                    help="chain sizes for part 1 (rows of other sizes already in the CSV are kept)")
    ap.add_argument("--part", choices=("1", "2", "3", "4", "5", "6", "both"), default="both")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    if args.part == "3":
        part3(repeats=args.repeats)
    if args.part == "5":
        part5()
    if args.part == "6":
        part6(repeats=args.repeats)
    if args.part == "4":
        part4()
    if args.part in ("2", "both"):
        part2()
    if args.part in ("1", "both"):
        rows = part1(args.Ns)
        write(rows)
