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


def _nearly_flat(h):
    from wavefamily.dynamics import nearly_flat as nf
    from wavefamily.figures import wall_nearly_flat

    p = wall_nearly_flat.params("full")
    t = {}
    last = [time.process_time()]

    def say(msg):  # the stage's CPU seconds from its "done" line
        if msg.endswith(")") and " done (" in msg:
            name = msg.split(": ", 1)[1].split(" done", 1)[0]
            now = time.process_time()
            t[name] = round(now - last[0], 1)
            last[0] = now
        elif msg.endswith("..."):
            last[0] = time.process_time()

    pt = nf.run_point(p["links"], h, t_long=p["t_long"], t_flat=p["t_flat"], lyap_t=p["lyap_t"], progress=say)
    return {"stage_cpu": t, "stages": sorted(k for k in pt if isinstance(pt[k], dict))}


UNITS = {
    "nearly_flat_h0.42": lambda: _nearly_flat(0.42),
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


#: per figure: its full-level settings (summary), its units, and how its CPU is estimated from the
#: measurements: ("whole", None) the figure's own run; ("units", [(unit, count), ...]) timed units times
#: their counts; ("prior", seconds, source) a number measured earlier; ("stages", seconds, source).
INVENTORY = {
    "prolate": ("2000 samples per period, 3 periods", "1", ("whole",)),
    "alpha_vs_e": ("3000 e per branch, 200 mpmath checks, BVP continuation (full)", "1", ("whole",)),
    "onset": ("231 L in [0.5, 12], n = 64, k = 8, 7 omegas, tol 1e-10", "1", ("whole",)),
    "wave_shapes": ("6 waves, tol 1e-9", "6 BVPs (serial)", ("whole",)),
    "wall_multipliers": ("the committed wall orbit studies (64, 128 links), not recomputed", "1", ("whole",)),
    "selection": ("S = 40, L 15..60 every 0.25, tol 1e-8, root 2, 11 matched L", "181 branch points (serial)", ("whole",)),
    "r_vs_l": ("BVP branch to L = 60 at tol 1e-8, ds <= 0.2; 16 chain points dt 0.02 rtol 1e-4",
               "1 branch + 16 chain points", ("whole",)),
    "rad_curv_vs_h": ("N = 64, 128; h = 0..0.9 every 0.05 (19); SBDF2 dt 0.02, t_max 6000, rtol 1e-4",
                      "38 chain points (parallel)", ("whole",)),
    "period_vs_h": ("the same 38 points (reuses rad_curv_vs_h's memos)", "0", ("whole",)),
    "wall_period_vs_h": ("N = 128, wall, 29 h (0.05..0.6, fine 0.36..0.45), continuation in h; committed orbits",
                         "57 chain points (h up, 29, then down, 28; serial: each starts from the previous)", ("whole",)),
    "chain_convergence": ("L' = 15, N = 16..128 (7), dt = refinement_dt(b), t_max 4000, rtol 1e-6",
                          "7 chain points (parallel)", ("whole",)),
    "helical_branch": ("64 and 128 links, helix branch to h = 0.995 at tol 1e-8, ds <= 0.02, 3-D stability of "
                       "every state", "2 branches (parallel; 128 links ~370 s, 64 links ~150 s from ps samples)",
                       ("prior", 518, "this session: reproduce --full --force --jobs 1 --only helical_branch under "
                        "/usr/bin/time -v (user 450.6 + sys 67.4 s); the figure then failed in its post-processing "
                        "(onset_length at h = 0.984 > 0.98; fixed on this branch, replayed from the run's memos)")),
    "work_precision": ("1e6 alpha points, 200 mpmath, BVP tols to 1e-10, branch 1.001..100 to 1e-9, "
                       "64-link 3-D chain: RK4 dt 0.001 reference + 10 fixed-step settings + 3 accuracies",
                       "2 units (parallel; methods ~440 s, of it the six branch traces 1.001..100 ~406 s; chain ~55 s)",
                       ("whole",)),
    "obstacles_chaos": ("29 points (12 posts, 6 square, 6 hexagonal, 4 random, free), k = 2, transient 200, "
                        "Lyapunov 150, series 200, dt 0.05, implicit repulsion",
                        "29 Lyapunov points (parallel)",
                        ("units", [("obstacle_post4", 12 + 1), ("obstacle_square6", 12 + 4)])),
    "forest_flow": ("RPY forest flow + mixing at 4 spacings (4 x 4 forests)", "mixing points",
                    ("prior", 371, "the previous session, full level, figure alone")),
    "forest_states": ("collective states against density", "collective points",
                      ("prior", 293, "the previous session, full level, figure alone")),
    "hydro_alpha": ("6 h x 3 drags (local, RFT, RPY), N = 32, t_max 600", "18 points (serial)",
                    ("prior", 374, "the previous session, full level, figure alone")),
    "wall_nearly_flat": ("64 links, 5 h, every stage: series t_long 6000, sim, orbit, on_orbit, Lyapunov k = 3 "
                         "over 2000, flat t_flat 3000", "5 h x 6 stages (serial)",
                         ("units", [("nearly_flat_h0.42", 5)])),
}


def committed_stage_seconds() -> float:
    """Sum of the stage seconds recorded in the committed 64-link nearly-flat study (wall seconds)."""
    rec = json.loads((Path(__file__).resolve().parents[1] / "wavefamily" / "dynamics" / "nearly_flat_N64.json").read_text())
    return sum(v["seconds"] for p in rec["points"] for v in p.values() if isinstance(v, dict) and "seconds" in v)


def table(records: list[dict]) -> str:
    units = {r["unit"]: r for r in records if "unit" in r and "error" not in r}
    whole = {r["figure"]: r for r in records if "figure" in r}
    lines = ["| figure | full-level settings | units | CPU s | longest unit CPU s | how |", "|---|---|---|---|---|---|"]
    total = 0.0
    for name, (settings, nunits, how) in INVENTORY.items():
        cpu, longest, note = None, None, ""
        if how[0] == "whole" and name in whole:
            cpu, note = whole[name]["cpu_seconds"], f"whole figure, reproduce --full --force --jobs 1 ({whole[name]['folder']})"
        elif how[0] == "units" and all(u in units for u, _ in how[1]):
            cpu = sum(units[u]["cpu_process"] * n for u, n in how[1])
            longest = max(units[u]["cpu_process"] for u, _ in how[1])
            note = " + ".join(f"{n} x {u} ({units[u]['cpu_process']:.1f} s)" for u, n in how[1])
        elif how[0] == "prior":
            cpu, note = how[1], how[2]
        elif how[0] == "stages":
            cpu, note = committed_stage_seconds(), how[2]
        if cpu is None:
            lines.append(f"| {name} | {settings} | {nunits} | not measured | | |")
            continue
        total += cpu
        lines.append(f"| {name} | {settings} | {nunits} | {cpu:.0f} | {'' if longest is None else f'{longest:.0f}'} | {note} |")
    lines.append(f"| **total** | | | **{total:.0f}** | | |")
    lines += ["", f"(For comparison: the stage seconds recorded in wavefamily/dynamics/nearly_flat_N64.json, wall seconds "
              f"on the loaded machine of 2026-12-16 before the compiled tip series, sum to {committed_stage_seconds():.0f} s.)"]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--unit", choices=sorted(UNITS), help="run one unit in this process and print its JSON line")
    ap.add_argument("--units", nargs="*", default=[], help="units to time, each in a subprocess")
    ap.add_argument("--whole", nargs="*", default=[], help="reproduce --full output folders to read")
    ap.add_argument("--table", help="a file of this script's JSON lines: print the inventory table from them")
    args = ap.parse_args(argv)
    if args.table:
        recs = [json.loads(x) for x in Path(args.table).read_text().splitlines() if x.startswith("{")]
        print(table(recs))
        return 0
    if args.unit:
        print(json.dumps(run_unit(args.unit)))
        return 0
    for u in args.units:
        rec = time_unit(u)
        print(json.dumps(rec), flush=True)
    for name, (cpu, wall, d) in sorted(whole_runs(args.whole).items()):
        print(json.dumps({"figure": name, "cpu_seconds": cpu, "wall_seconds": wall, "folder": d}), flush=True)
    return 0



def tip_series_ratio(t_max: float = 200.0, repeat: int = 3) -> dict:
    """CPU of tip_series on the wall study's scene (64 links, h = 0.42, sampled every step) by the compiled
    sampling loop and by the per-sample reference, side by side in this process (min of ``repeat``)."""
    os.environ.setdefault("WAVEFAMILY_CHAIN_KERNEL", "c")
    from wavefamily.dynamics.diagnostics import tip_series
    from wavefamily.orbits.wall import wall_scene

    sc = wall_scene(64, 0.42)
    best = {True: float("inf"), False: float("inf")}
    for _ in range(repeat):
        for comp in (True, False):
            c0 = time.process_time()
            tip_series(sc, t_transient=0.0, t_max=t_max, sample_dt=sc.run.dt, _compiled=comp)
            best[comp] = min(best[comp], time.process_time() - c0)
    steps = round(t_max / sc.run.dt)
    return {"tip_series_steps": steps, "compiled_us_per_step": 1e6 * best[True] / steps,
            "reference_us_per_step": 1e6 * best[False] / steps, "ratio": best[False] / best[True]}


if __name__ == "__main__":
    if "--tip-series" in sys.argv:
        print(json.dumps(tip_series_ratio()))
        sys.exit(0)
    sys.exit(main())
