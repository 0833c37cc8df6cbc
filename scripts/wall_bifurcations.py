"""The wall transitions as bifurcations of periodic orbits: the full study (issue 10).

    PYTHONPATH=$PWD python3 scripts/wall_bifurcations.py [--links 64] [--branches flat,up,down]
        [--out wall_study] [--end-drag half] [--dh 0.01] [--max-hours 2] [--commit]

Branches of paper_scene(N, h, wall=True) (SBDF2, dt = 0.02, refined to 0.01 / 0.005 where the
trivial multiplier is off by more than 1e-6), see wavefamily.orbits.wall.BRANCHES:

* ``flat``  the flat wave, from the straight start at h = 0.35 (simulate, then shooting), continued
  up to 0.45;
* ``up``    the out-of-plane orbit from the straight start at h = 0.40, continued up to 0.45;
* ``down``  the same orbit continued down to 0.30.

(--start / --stop override them.)  Each branch is traced by wavefamily.orbits.wall.trace_branch
(pseudo-arclength by the continuation core, through folds and back along the unstable side, at most
--max-points points); every fold is checked by halving the time step (fold_step_check).
At 128 links (the study committed as wavefamily/orbits/wall_study_N128.json):

    PYTHONPATH=$PWD python3 scripts/wall_bifurcations.py --links 128 --branches flat,up,down \
        --start 0.30 0.40 0.40 --stop 0.45 0.45 0.25 --max-points 22 --commit

Every step and every location solve is a memo in OUT/N{links}/memo (wavefamily.store): a killed
run resumes where it stopped (branches may run in separate processes on the same OUT).  The
summary (points without state vectors, transitions) is written to OUT/N{links}/study.json (sealed,
atomic) after each branch and printed; with --commit also to wavefamily/orbits/wall_study_N{links}.json
(merged with the branches already there), which Fig. wall_multipliers reads at the quick level.
"""

import argparse
import json
import sys
import time
from pathlib import Path

from wavefamily import store
from wavefamily.orbits import wall


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--links", type=int, default=64)
    ap.add_argument("--branches", default="flat,up,down")
    ap.add_argument("--out", default="wall_study")
    ap.add_argument("--end-drag", default="half", choices=("half", "full"))
    ap.add_argument("--dh", type=float, default=0.01)
    ap.add_argument("--dh-min", type=float, default=1.25e-4, help="smallest step (approach of a fold)")
    ap.add_argument("--max-hours", type=float, default=2.0)
    ap.add_argument("--start", type=float, nargs="*", default=None,
                    help="override the start h of each branch given (same order as --branches)")
    ap.add_argument("--stop", type=float, nargs="*", default=None,
                    help="override the stop h of each branch given (same order as --branches)")
    ap.add_argument("--max-points", type=int, default=24, help="points per branch (pseudo-arclength)")
    ap.add_argument("--step-check", type=int, default=3, help="the K-th stable point before a fold shot with 2 M "
                    "steps (the time step's shift of the fold; 0: none)")
    ap.add_argument("--commit", action="store_true", help="merge the summary into wavefamily/orbits/")
    ap.add_argument("--replay", action="store_true", help="compute nothing: the summary of what is stored")
    ap.add_argument("--table", action="store_true", help="print the summary as markdown tables (points, special points)")
    a = ap.parse_args(argv)
    out = Path(a.out) / f"N{a.links}"
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()

    def say(msg):
        print(f"[{time.perf_counter() - t0:7.0f} s] {msg}", file=sys.stderr, flush=True)

    names = a.branches.split(",")
    starts = {n: h for n, h in zip(names, a.start)} if a.start else None
    stops = {n: h for n, h in zip(names, a.stop)} if a.stop else None

    def save(summary):
        store.write_json(out / f"study_{'_'.join(names)}.json", {"summary": summary}, indent=1)
        if a.commit:
            path = Path(wall.__file__).parent / wall.STUDY_FILE.format(links=a.links)
            old = store.read_json(path) if path.exists() else None
            merged = dict(old["summary"]) if old else {k: v for k, v in summary.items() if k != "branches"}
            merged["branches"] = {**(old["summary"]["branches"] if old else {}), **summary["branches"]}
            store.write_json(path, {"summary": merged, "created": store.utc_now(),
                                    "environment": store.environment(),
                                    # the solvers' source that computed the memos behind it (its memo key)
                                    "solver_fingerprint": store.fingerprint(*wall.SOLVER_MODULES),
                                    "made_by": "scripts/wall_bifurcations.py " + " ".join(sys.argv[1:])}, indent=1)

    summary = wall.wall_study(a.links, names, memo=wall.study_memo(out / "memo"), end_drag=a.end_drag, dh=a.dh, dh_min=a.dh_min,
                              starts=starts, stops=stops, max_seconds=a.max_hours * 3600, progress=say, on_branch=save,
                              replay=a.replay, max_points=a.max_points, step_check=a.step_check or None)
    save(summary)
    if a.table:
        print(markdown(summary))
    else:
        print(json.dumps(summary, indent=1))


def markdown(summary) -> str:
    """The study's points and special points as markdown tables (docs/orbits.md)."""
    out = ["| branch | h | P' | M | leading non-trivial multipliers | stability | flatness |", "|---|---|---|---|---|---|---|"]
    for name, b in summary["branches"].items():
        for q in b["points"]:
            mu = sorted((complex(*m) for m in q["mu"]), key=lambda z: -abs(z))[:2]
            ms = ", ".join(f"{z.real:.4f}" + (f"{z.imag:+.4f}i" if abs(z.imag) > 1e-9 else "") for z in mu)
            out.append(f"| {name} | {q['h']:.8g} | {q['P']:.8g} | {q['steps']} | {ms} | {q['stability']} | "
                       f"{q['flatness']:.3g} |")
    out += ["", "| branch | kind | h | error | P' | multiplier | step check (shift at 2 M; h_f at dt -> 0) |",
            "|---|---|---|---|---|---|---|"]
    for name, b in summary["branches"].items():
        for t in b["transitions"]:
            chk = t.get("step_check")
            cs = (f"{chk['shift']:+.2e} (mu_c {chk['mu_M']:.5f} -> {chk['mu_2M']:.5f} at h = {chk['h']:.7g}); "
                  f"{chk['h_f_dt0']:.7f}" if chk else "-")
            m = complex(*t["multiplier"])
            out.append(f"| {name} | {t['kind']} | {t['h']:.9f} | {t['error']:.2g} | {t['P']:.7g} | "
                       f"{m.real:.4f}{m.imag:+.4f}i | {cs} |")
    return "\n".join(out)


if __name__ == "__main__":
    main()
