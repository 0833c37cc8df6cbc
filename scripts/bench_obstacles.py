"""The obstacle step, numpy against compiled (issue 14; output ``scripts/bench_obstacles.out``).

Part 1 (``--part steps``): CPU microseconds per step of the obstacle flow map
(:class:`wavefamily.chain.obstacles.ObstacleChainSystem`, 64-link planar chain at h = 0, SBDF2
dt = 0.05 with the linearly implicit repulsion: the obstacles_chaos figure's step) with
``kernel="numpy"`` and ``kernel="c"``, side by side in one process: both systems start from one state
after a transient of 50 time units (numpy), then alternate flow maps of 20 steps, ``--repeat``
rounds, the minimum per kernel (``time.process_time``).  Also printed: how many of the steps had a
bead within the repulsion's range (implicit steps), and the largest relative difference of the two
kernels' states after one flow map from the same state (rounding).

Part 2 (``--part point``): one full-level point of the figure (``obstacle_study.point`` with the
figure's FULL_SETTINGS) in a fresh subprocess per kernel (``WAVEFAMILY_CHAIN_KERNEL``,
``OMP_NUM_THREADS=1``), CPU = user + system of the child (``resource.getrusage``), with the
point's lambda_1, lambda_2 and verdict; the CPU of ``import scipy.signal`` (the tip spectrum's
import, once per process) is measured alike and printed.

Part 3 (``--compare DIR``): the figure at the full level, computed into DIR by
``OMP_NUM_THREADS=1 nice -n 10 python3 -m wavefamily reproduce --full --force --jobs 1 --no-report --only
obstacles_chaos --out DIR``, against the committed record ``paper_figures/full/data/obstacles_chaos.json``:
every point's lambda_1, lambda_2 (difference in units of the two runs' combined error bar) and verdict,
every REPORT row's text, and the compute CPU seconds (output ``scripts/bench_obstacles_full.out``).

Usage::

    PYTHONPATH=$PWD python3 scripts/bench_obstacles.py [--part steps point] [--repeat 3]
    PYTHONPATH=$PWD python3 scripts/bench_obstacles.py --compare /tmp/obst_full
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time

GEOS = [("post", 4.0), ("square", 6.0), ("hexagonal", 6.0), ("random", 0.04)]


def steps_part(repeat: int) -> list[dict]:
    import numpy as np

    from wavefamily.chain.obstacles import ObstacleChainSystem
    from wavefamily.chain.simulate import initial_state
    from wavefamily.dynamics.lyapunov import start_vector
    from wavefamily.dynamics.obstacle_study import scene_for

    out = []
    M, dt = 20, 0.05
    for geo, val in GEOS:
        sc = scene_for(geo, val, dt=dt)
        sn = ObstacleChainSystem(sc, M, kernel="numpy")
        scc = ObstacleChainSystem(sc, M, kernel="c")
        x = start_vector(sn, sc, initial_state(sc))
        for _ in range(50):
            x = sn.flow(x, M * dt)
        diff = float(np.max(np.abs(sn.flow(x, M * dt) - scc.flow(x, M * dt))) / np.max(np.abs(x)))
        best = {"numpy": np.inf, "c": np.inf}
        xs = {"numpy": x.copy(), "c": x.copy()}
        impl0 = sn._stepper(M * dt / M).counters()["implicit_obstacle_steps"]
        n0 = sn._stepper(M * dt / M).n_steps
        for _ in range(repeat):
            for name, s in (("numpy", sn), ("c", scc)):
                t0 = time.process_time()
                for _ in range(5):
                    xs[name] = s.flow(xs[name], M * dt)
                best[name] = min(best[name], (time.process_time() - t0) / (5 * M) * 1e6)
        c = sn._stepper(M * dt / M)
        impl = (c.counters()["implicit_obstacle_steps"] - impl0) / max(1, c.n_steps - n0)
        out.append({"geometry": geo, "value": val, "us_numpy": round(best["numpy"], 1), "us_c": round(best["c"], 1),
                    "ratio": round(best["numpy"] / best["c"], 1), "implicit_fraction": round(impl, 2),
                    "one_flow_rel_diff": diff, "kernel_c": scc.kernel})
        print(json.dumps(out[-1]), flush=True)
    return out


def _child(kind: str, kernel: str, geo: str = "post", val: float = 4.0) -> dict:
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", WAVEFAMILY_CHAIN_KERNEL=kernel)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    proc = subprocess.run([sys.executable, __file__, "--child", kind, geo, str(val)], env=env, capture_output=True,
                          text=True, check=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {"kernel": kernel, "cpu": round(cpu, 2), **json.loads(proc.stdout.strip().splitlines()[-1])}


def point_part(geos) -> list[dict]:
    out = []
    r = _child("import", "numpy")
    print(json.dumps(r), flush=True)
    out.append(r)
    for geo, val in geos:
        for kernel in ("numpy", "c"):
            r = _child("point", kernel, geo, val)
            print(json.dumps(r), flush=True)
            out.append(r)
    return out


def child(kind, geo, val):
    if kind == "import":
        t0 = time.process_time()
        import numpy  # noqa: F401
        import scipy  # noqa: F401

        t1 = time.process_time()
        import scipy.signal  # noqa: F401

        print(json.dumps({"what": "import scipy.signal", "numpy_scipy_cpu": round(t1 - t0, 2),
                          "scipy_signal_cpu": round(time.process_time() - t1, 2)}))
        return
    from wavefamily.dynamics.obstacle_study import point
    from wavefamily.figures.obstacles_chaos import FULL_SETTINGS

    r = point(geo, float(val), **FULL_SETTINGS)
    print(json.dumps({"what": f"point {geo} {val}", "lambda": r["lambda"], "lambda_err": r["lambda_err"],
                      "verdict": r["verdict"], "status": r["status"], "reduced": r["reduced_steps"],
                      "lyapunov_seconds": round(r["lyapunov_seconds"], 2)}))


def compare(after_dir: str, before_dir: str = "paper_figures/full/data") -> None:
    import csv
    import math
    from pathlib import Path

    def load(d):
        d = Path(d)
        return (json.loads((d / "obstacles_chaos.json").read_text()),
                list(csv.DictReader(open(d / "obstacles_chaos__points.csv"))))

    (b, rb), (a, ra) = load(before_dir), load(Path(after_dir) / "data")
    geo = {0: "free", 1: "post", 2: "square", 3: "hexagonal", 4: "random"}
    verdict = {v: k for k, v in b["meta"]["verdict_codes"].items()}
    print(f"compute CPU s: before (committed record, {b['computed_at']}) {b['compute_cpu_seconds']:.1f}, "
          f"after ({a['computed_at']}) {a['compute_cpu_seconds']:.1f}: "
          f"{b['compute_cpu_seconds'] / a['compute_cpu_seconds']:.1f}x\n")
    print("| point | lambda_1 before | lambda_1 after | diff / err | lambda_2 before | lambda_2 after | diff / err | "
          "verdict before / after |")
    print("|---|---|---|---|---|---|---|---|")
    worst, same = 0.0, 0
    for x, y in zip(rb, ra):
        assert (x["geometry"], x["value"], x["seed"]) == (y["geometry"], y["value"], y["seed"])
        f = float
        z = [abs(f(x[k]) - f(y[k])) / math.hypot(f(x[k + "_err"]), f(y[k + "_err"])) for k in ("lambda1", "lambda2")]
        worst = max(worst, *z)
        g = geo[int(f(x["geometry"]))]
        name = f"{g} {x['value']}" + (f" seed {int(f(x['seed']))}" if g == "random" else "")
        vb, va = verdict[int(f(x["verdict"]))], verdict[int(f(y["verdict"]))]
        same += vb == va
        print(f"| {name} | {f(x['lambda1']):+.5f} +- {f(x['lambda1_err']):.5f} | {f(y['lambda1']):+.5f} +- "
              f"{f(y['lambda1_err']):.5f} | {z[0]:.1e} | {f(x['lambda2']):+.5f} +- {f(x['lambda2_err']):.5f} | "
              f"{f(y['lambda2']):+.5f} +- {f(y['lambda2_err']):.5f} | {z[1]:.1e} | {vb} / {va} |")
    print(f"\nverdicts equal: {same} of {len(rb)}; largest exponent difference: {worst:.1e} of the combined error bar")
    print("\nREPORT rows (ours):")
    for cb, ca in zip(b["comparisons"], a["comparisons"]):
        print(f"* {cb['statement']}: {'same text' if cb['ours'] == ca['ours'] else 'DIFFERS'}; before: {cb['ours']}"
              + ("" if cb["ours"] == ca["ours"] else f"; after: {ca['ours']}"))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--part", nargs="+", default=["steps", "point"], choices=["steps", "point"])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--child", nargs=3, help=argparse.SUPPRESS)
    ap.add_argument("--compare", metavar="DIR", help="compare the full-level figure in DIR with the committed record")
    a = ap.parse_args(argv)
    if a.child:
        return child(*a.child)
    if a.compare:
        return compare(a.compare)
    from wavefamily.chain import accel

    print(f"# {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, load {os.getloadavg()[0]:.1f}; compiled obstacle "
          f"step: {accel.available()[1]}", flush=True)
    if "steps" in a.part:
        rows = steps_part(a.repeat)
        print("\n| geometry | numpy us/step | C us/step | ratio | steps with a bead in range | one flow map: max rel. diff |")
        print("|---|---|---|---|---|---|")
        for r in rows:
            print(f"| {r['geometry']} {r['value']:g} | {r['us_numpy']} | {r['us_c']} | {r['ratio']}x | "
                  f"{r['implicit_fraction']:.0%} | {r['one_flow_rel_diff']:.1e} |")
    if "point" in a.part:
        rows = point_part([("post", 4.0), ("square", 6.0)])
        print("\n| point | kernel | CPU s | lambda_1 +- err | lambda_2 +- err | verdict |")
        print("|---|---|---|---|---|---|")
        for r in rows[1:]:
            lam, err = r["lambda"], r["lambda_err"]
            print(f"| {r['what']} | {r['kernel']} | {r['cpu']} | {lam[0]:+.5f} +- {err[0]:.5f} | "
                  f"{lam[1]:+.5f} +- {err[1]:.5f} | {r['verdict']} |")
        print(f"\n(of each point's CPU, `import numpy, scipy`: {rows[0]['numpy_scipy_cpu']} s and `import scipy.signal` "
              f"(the tip spectrum's): {rows[0]['scipy_signal_cpu']} s)")


if __name__ == "__main__":
    main()
