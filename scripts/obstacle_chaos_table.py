"""The markdown table, the route and the verdict per regime of an obstacle-chaos study, from its
OUT/study.json (written by scripts/obstacle_chaos_study.py; the record is verified on read).

    PYTHONPATH=$PWD python3 scripts/obstacle_chaos_table.py /tmp/chaos_study/study.json

Verdicts are computed here from the numbers: wavefamily.dynamics.diagnostics.classify_motion per
point (chaotic if lambda_1 > max(4 sigma_1, 0.005 omega0)) and
wavefamily.figures.obstacles_chaos.regime_rows per regime.  The section count is the number of
clusters (radius 0.02 in |r_N|/rho0 and the end angle) of the Poincare section points; the return
times (units of 1/omega0) show a period-2 orbit as two alternating values.
"""

import sys

import numpy as np

from wavefamily import store
from wavefamily.figures.obstacles_chaos import regime_rows


def _fmt_val(r):
    if r["geometry"] == "random":
        return f"{r['value']} (seed {r.get('seed', 0)})"
    return "" if r["value"] is None else f"{r['value']:g}"


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    rec = store.read_json(argv[0])
    if rec is None:
        print(f"{argv[0]}: no verified study record", file=sys.stderr)
        return 1
    pts = rec["points"]
    order = {"free": 0, "post": 1, "square": 2, "hexagonal": 3, "random": 4}
    pts = sorted(pts, key=lambda r: (order[r["geometry"]], r["value"] or 0.0, r.get("seed", 0)))
    print(f"settings: {rec['settings']}; fingerprint {rec['fingerprint'][:12]}; {len(pts)} points\n")
    print("| geometry | value | lambda_1 | lambda_2 | peaks (f/omega0) | broadband | section pts | return times P' "
          "| reduced (all/measured) | verdict |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in pts:
        lam = [f"{x:+.4f} +- {e:.4f}" if np.isfinite(x) else "--" for x, e in zip(r["lambda"], r["lambda_err"])]
        rt = r.get("return_times") or []
        rts = ", ".join(f"{x:.2f}" for x in rt[:6]) + (" ..." if len(rt) > 6 else "")
        peaks = ", ".join(f"{p:.4f}" for p in (r.get("peaks") or [])[:3])
        bb = r.get("broadband")
        print(f"| {r['geometry']} | {_fmt_val(r)} | {lam[0]} | {lam[1] if len(lam) > 1 else ''} | {peaks} | "
              f"{'' if bb is None else f'{bb:.3g}'} | {r.get('section_distinct')} | {rts} | "
              f"{r.get('reduced_steps')}/{r.get('reduced_steps_measured')} | {r.get('verdict')} ({r['status']}) |")
    print("\nroute as the post approaches (d: section points, return times):")
    for r in pts:
        if r["geometry"] == "post":
            rt = r.get("return_times") or []
            print(f"  d = {r['value']:g}: {r.get('section_distinct')} section point(s); return times "
                  f"{[round(x, 2) for x in rt]}; radius at section {[round(p[0], 3) for p in r.get('section') or []]}")
    print("\nper regime:")
    for row in regime_rows(pts):
        b = row["best"]
        print(f"  {row['regime']}: chaos {'yes at ' + row['where'] if row['chaos'] else 'no'}; largest lambda_max "
              + ("--" if b is None else f"{b[1]:+.4f} +- {b[2]:.4f} at {b[0]}")
              + (f"; {row['n_failed']} failed" if row["n_failed"] else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
