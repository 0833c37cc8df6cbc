"""The obstacle-chaos study (issue 11): lambda_max against the post distance d and the lattice spacing a.

Every point goes through wavefamily.store.Memo (keyed by its inputs and the source fingerprint of
wavefamily.dynamics.obstacle_study and its closure), so a killed run resumes at the point in
progress.  Prints one row per point and the verdicts.

    PYTHONPATH=$PWD python3 scripts/obstacle_chaos_study.py --out /tmp/chaos_study [--level full]
"""

import argparse
import json
import sys
import time

from wavefamily import store
from wavefamily.dynamics.obstacle_study import point

LEVELS = {
    # (geometry, value) lists; per-point settings
    "quick": dict(points=[("free", None), ("post", 5.0), ("post", 7.0), ("square", 8.0), ("random", 0.02)],
                  settings=dict(k=2, t_transient=300.0, t_max=200.0, t_series=200.0, dt=0.05)),
    # more geometries at the quick settings (what this session could afford on a shared machine)
    "medium": dict(points=[("post", d) for d in (2.5, 3.5, 4.0, 6.0)]
                   + [("square", a) for a in (6.0, 7.0, 10.0)] + [("hexagonal", a) for a in (7.0, 9.0)]
                   + [("random", 0.04)],
                   settings=dict(k=2, t_transient=300.0, t_max=200.0, t_series=200.0, dt=0.05)),
    "full": dict(points=[("free", None)] + [("post", d) for d in (3.0, 4.0, 5.0, 6.0, 7.0, 8.0)]
                 + [("square", a) for a in (6.0, 7.0, 8.0, 10.0, 12.0)] + [("hexagonal", a) for a in (7.0, 9.0)]
                 + [("random", 0.02), ("random", 0.04)],
                 settings=dict(k=3, t_transient=400.0, t_max=400.0, t_series=300.0, dt=0.02)),
}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, help="folder of the point memos")
    ap.add_argument("--level", choices=sorted(LEVELS), default="quick")
    ap.add_argument("--max-seconds", type=float, default=None, help="wall-time budget per point")
    ap.add_argument("--force", action="store_true")
    a = ap.parse_args(argv)
    memo = store.Memo(a.out, store.fingerprint("wavefamily.dynamics.obstacle_study"), force=a.force)
    lv = LEVELS[a.level]
    rows = []
    t0 = time.perf_counter()
    for i, (geo, val) in enumerate(lv["points"]):
        key = {"geometry": geo, "value": val, **lv["settings"]}
        rec = memo(key, lambda: point(geo, val, max_seconds=a.max_seconds, **lv["settings"]))
        lam, err = rec["lambda"], rec["lambda_err"]
        row = (f"{geo:10s} {str(val):6s} {rec['status']:12s} lambda = "
               + ", ".join(f"{x:+.4f}+-{e:.4f}" for x, e in zip(lam, err))
               + f"  verdict {rec.get('verdict')}  peaks {[round(p, 4) for p in rec.get('peaks', [])[:3]]}"
               + f"  broadband {rec.get('broadband', float('nan')):.3g}  section {rec.get('section_distinct')}"
               + f"  ({rec['seconds']:.0f} s)")
        print(row, flush=True)
        print(f"  [{i + 1}/{len(lv['points'])}, {time.perf_counter() - t0:.0f} s]", file=sys.stderr, flush=True)
        rows.append({k: rec.get(k) for k in ("geometry", "value", "status", "lambda", "lambda_err", "verdict",
                                             "peaks", "broadband", "section_distinct", "seconds", "failure")})
    print(json.dumps(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
