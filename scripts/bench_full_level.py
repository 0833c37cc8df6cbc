"""Inventory of ``wavefamily reproduce --full`` (issue 14): per figure, its full-level settings, its units
(the independent points or memos it computes) and its CPU seconds at the current source, without running
the whole level.

How each number is obtained (printed in the table's "how" column):

* ``unit``: one or two units of each kind are timed here, each in a fresh subprocess with
  ``OMP_NUM_THREADS=1`` and the compiled chain step (``WAVEFAMILY_CHAIN_KERNEL=c``, as ``reproduce``
  uses it), CPU = user + system of the subprocess (``resource.getrusage(RUSAGE_CHILDREN)``), and the
  figure's CPU is the unit's CPU times the number of units of that kind (an estimate: the points of a
  sweep differ in how long they run before they are steady).
* ``whole``: the figure was run alone, ``reproduce --full --force --jobs 1 --only NAME --out DIR``
  (never into paper_figures/), and its ``cpu_seconds`` is read from ``DIR/logs/last_run.json``;
  pass the folders with ``--whole DIR ...``.
* ``prior``: measured in an earlier session (quoted, not re-measured here).

Usage::

    PYTHONPATH=$PWD python3 scripts/bench_full_level.py --units chain64 chain128 ... --whole /tmp/a /tmp/b
    PYTHONPATH=$PWD python3 scripts/bench_full_level.py --unit chain64       # one unit, in this process

Output: one JSON line per timed unit, then the table (markdown); ``scripts/bench_full_level.out`` holds
the run of this session.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path


def _rad_curv(links, h):
    from wavefamily.chain.studies import _simulate_point, chain_scene
    from wavefamily.figures import rad_curv_vs_h
    from wavefamily.figures._chain_common import settings_of

    p = rad_curv_vs_h.params("full")
    r = _simulate_point(chain_scene(links=links, h=h, settings=settings_of(p)).to_dict())
    return {"status": r["status"], "t_end": r["t_end"]}


def _wall(h):
    from wavefamily.chain.studies import _simulate_point, chain_scene
    from wavefamily.figures import wall_period_vs_h
    from wavefamily.figures._chain_common import settings_of

    p = wall_period_vs_h.params("full")
    r = _simulate_point(chain_scene(links=p["links"], h=h, wall=True, settings=settings_of(p)).to_dict())
    return {"status": r["status"], "t_end": r["t_end"]}


def _conv(N):
    from dataclasses import replace

    from wavefamily.chain.studies import RHO0, StudySettings, _simulate_point, chain_scene, refinement_dt
    from wavefamily.figures import chain_convergence

    p = chain_convergence.params("full")
    st = StudySettings(t_max=p["t_max"], window=p["window"], rtol=p["rtol"], dimension=p["dimension"])
    b = p["L"] * RHO0 / N
    r = _simulate_point(chain_scene(links=N, b=b, settings=replace(st, dt=refinement_dt(b))).to_dict())
    return {"status": r["status"], "t_end": r["t_end"]}


def _rvl(L):
    from wavefamily.chain.studies import RHO0, StudySettings, _simulate_point, chain_scene
    from wavefamily.figures import r_vs_l

    p = r_vs_l.params("full")
    N = max(4, int(round(L * RHO0)))
    r = _simulate_point(chain_scene(links=N, settings=StudySettings(dt=p["chain_dt"], rtol=p["chain_rtol"])).to_dict())
    return {"status": r["status"], "t_end": r["t_end"], "links": N}


def _obstacle(geo, value):
    from wavefamily.dynamics.obstacle_study import point
    from wavefamily.figures.obstacles_chaos import FULL_SETTINGS

    r = point(geo, value, **FULL_SETTINGS)
    return {"status": r["status"], "verdict": r.get("verdict"), "lambda": r["lambda"]}


UNITS = {
    "chain64_h0.3": lambda: _rad_curv(64, 0.3),
    "chain128_h0.3": lambda: _rad_curv(128, 0.3),
    "chain128_h0.8": lambda: _rad_curv(128, 0.8),
    "wall128_h0.4": lambda: _wall(0.4),
    "wall128_h0.2": lambda: _wall(0.2),
    "conv128": lambda: _conv(128),
    "conv64": lambda: _conv(64),
    "rvl30.2": lambda: _rvl(30.2),
    "rvl8.36": lambda: _rvl(8.36),
    "obstacle_post4": lambda: _obstacle("post", 4.0),
    "obstacle_square6": lambda: _obstacle("square", 6.0),
}


def run_unit(name: str) -> dict:
    t0, c0 = time.perf_counter(), time.process_time()
    info = UNITS[name]()
    return {"unit": name, "cpu": time.process_time() - c0, "wall": time.perf_counter() - t0, **info}


def time_unit(name: str) -> dict:
    """``run_unit`` in a fresh subprocess (one BLAS thread, compiled chain step); its CPU from rusage."""
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", WAVEFAMILY_CHAIN_KERNEL="c")
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, __file__, "--unit", name], env=env, capture_output=True, text=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if out.returncode != 0:
        return {"unit": name, "error": out.stderr[-2000:], "cpu_process": cpu}
    rec = json.loads(out.stdout.strip().splitlines()[-1])
    return dict(rec, cpu_process=cpu, wall_process=time.perf_counter() - t0)


def whole_runs(folders) -> dict:
    """figure -> (cpu_seconds, wall seconds, folder) of reproduce runs read from DIR/logs/last_run.json."""
    out = {}
    for d in folders:
        try:
            rec = json.loads((Path(d) / "logs" / "last_run.json").read_text())
        except (OSError, ValueError):
            continue
        if rec.get("level") != "full":
            continue
        for r in rec.get("figures", []):
            if r.get("status") == "computed":
                out[r["name"]] = (r.get("cpu_seconds"), r.get("seconds"), str(d))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--unit", choices=sorted(UNITS), help="run one unit in this process and print its JSON line")
    ap.add_argument("--units", nargs="*", default=[], help="units to time, each in a subprocess")
    ap.add_argument("--whole", nargs="*", default=[], help="reproduce --full output folders to read")
    args = ap.parse_args(argv)
    if args.unit:
        print(json.dumps(run_unit(args.unit)))
        return 0
    for u in args.units:
        rec = time_unit(u)
        print(json.dumps(rec), flush=True)
    for name, (cpu, wall, d) in sorted(whole_runs(args.whole).items()):
        print(json.dumps({"figure": name, "cpu_seconds": cpu, "wall_seconds": wall, "folder": d}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
