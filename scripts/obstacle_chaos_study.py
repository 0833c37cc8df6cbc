"""The obstacle-chaos study (issue 11): lambda_max against the post distance d (a fine grid between
3.5 and 5.5 for a period-doubling cascade), against the lattice spacing a (square and hexagonal,
a = 6..12) and for random fields (two densities, two seeds), with error bars, Poincare sections
(the bifurcation diagram) and the verdict per regime.

Every point runs through wavefamily.dynamics.obstacle_study.run_points: the package's one point
driver (wavefamily.chain.sweep.map_points, --jobs worker processes) with each finished point
stored at once through wavefamily.store.Memo (keyed by its inputs and the source fingerprint of
wavefamily.dynamics.obstacle_study and its closure), so a killed run resumes point by point.
Prints one row per point and writes OUT/study.json (every record; sealed).

    OMP_NUM_THREADS=1 PYTHONPATH=$PWD nice -n 10 python3 scripts/obstacle_chaos_study.py \
        --out /tmp/chaos_study --level full --jobs 2 [--max-seconds 900]
"""

import argparse
import json
import sys
import time

from wavefamily import store
from wavefamily.dynamics.obstacle_study import run_points

# what this session's shared machine could afford for ~20 points (load ~19 on 2 cores, this run
# niced: ~0.05 core per worker); blocks of 20 time units ~ one rotation of the free filament.  The
# figure's full level (wavefamily.figures.obstacles_chaos.FULL_SETTINGS) is longer
SETTINGS = dict(k=2, t_transient=120.0, t_max=100.0, t_series=100.0, dt=0.05, links=64, n_blocks=5,
                treatment="implicit")
LEVELS = {
    "quick": dict(points=[("free", None), ("post", 4.0), ("post", 5.0), ("square", 8.0), ("random", 0.02)],
                  settings=dict(SETTINGS, t_transient=150.0, t_max=100.0, t_series=100.0, n_blocks=6)),
    # the fine d grid first (the route to chaos), then the lattices, then the random fields
    # in order of importance (points finish roughly in this order): the fine d grid (the route to
    # chaos), the dense fields that failed with the explicit repulsion, then the rest
    "full": dict(points=[("post", d) for d in (3.5, 3.75, 4.0, 4.25, 4.5, 4.75, 5.0, 5.25, 5.5)]
                 + [("square", 6.0), ("hexagonal", 6.0), ("random", 0.04, 0), ("random", 0.04, 1),
                    ("random", 0.02, 0), ("random", 0.02, 1)]
                 + [("square", a) for a in (8.0, 10.0, 12.0)] + [("hexagonal", a) for a in (8.0, 10.0, 12.0)],
                 settings=SETTINGS),
    # more points at the same settings (not run this session)
    "extra": dict(points=[("free", None), ("post", 3.0), ("post", 6.0), ("post", 7.0), ("square", 7.0),
                          ("square", 9.0), ("hexagonal", 7.0), ("hexagonal", 9.0)], settings=SETTINGS),
}


KEEP = ("geometry", "value", "seed", "status", "lambda", "lambda_err", "verdict", "peaks", "broadband",
        "section_distinct", "section", "return_times", "reduced_steps", "reduced_steps_measured", "n_obstacles",
        "seconds", "failure")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, help="folder of the point memos and study.json")
    ap.add_argument("--level", choices=sorted(LEVELS), default="quick")
    ap.add_argument("--jobs", type=int, default=1, help="worker processes (map_points)")
    ap.add_argument("--max-seconds", type=float, default=None, help="wall-time budget of each point's Lyapunov run")
    ap.add_argument("--force", action="store_true")
    a = ap.parse_args(argv)
    fp = store.fingerprint("wavefamily.dynamics.obstacle_study")
    memo = store.Memo(a.out, fp, force=a.force)
    lv = LEVELS[a.level]
    t0 = time.perf_counter()

    def progress(msg, done, total):
        print(f"  [{done}/{total}, {time.perf_counter() - t0:.0f} s] {msg}", file=sys.stderr, flush=True)

    got = {}

    def summary(points):
        return {"kind": "obstacle_chaos_study", "level": a.level, "settings": lv["settings"], "fingerprint": fp,
                "environment": store.environment(), "created": store.utc_now(), "points": store.jsonable(points)}

    def on_point(i, rec):  # the summary so far, after every point (the memos hold every record anyway)
        got[i] = {k: rec.get(k) for k in KEEP}
        store.write_json(f"{a.out}/study.json", summary([got[j] for j in sorted(got)]))

    recs = run_points(lv["points"], lv["settings"], memo, max_workers=a.jobs, max_seconds=a.max_seconds,
                      progress=progress, on_point=on_point, checkpoint_dir=a.out)
    rows = []
    for rec in recs:
        lam, err = rec["lambda"], rec["lambda_err"]
        print(f"{rec['geometry']:10s} {str(rec['value']):6s} s{rec.get('seed', 0)} {rec['status']:12s} lambda = "
              + ", ".join(f"{x:+.4f}+-{e:.4f}" for x, e in zip(lam, err))
              + f"  verdict {rec.get('verdict')}  peaks {[round(p, 4) for p in rec.get('peaks', [])[:3]]}"
              + f"  broadband {rec.get('broadband', float('nan')):.3g}  section {rec.get('section_distinct')}"
              + f"  reduced {rec.get('reduced_steps')}/{rec.get('reduced_steps_measured')}  ({rec['seconds']:.0f} s)",
              flush=True)
        rows.append({k: rec.get(k) for k in KEEP})
    store.write_json(f"{a.out}/study.json", summary(rows))
    print(f"# {len(rows)} points, {time.perf_counter() - t0:.0f} s wall; memos {memo.hits} read, "
          f"{len(rows) - memo.hits} computed; fingerprint {fp[:12]}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
