"""The fold of the out-of-plane wall orbit located by the continuation core (issue 10, priority 2).

    PYTHONPATH=$PWD python3 scripts/wall_fold_arclength.py [--links 64] [--branch up] [--steps 2088]
        [--h-a 0.408] [--h-b 0.409] [--max-points 10] [--out wall_study] [--max-hours 1]

(the flat branch's end: --branch flat --steps 1098 --h-a 0.38 --h-b 0.3825 --h-min 0.37 --h-max 0.40)

1. The start: the committed study's last 'up' point (wavefamily/orbits/wall_study_N{links}.json,
   its flow-map state), re-shot at h_b with M = --steps steps per period (SBDF2, compiled step
   where available), then one natural step to h_a < h_b (shooting from the h_b orbit).
2. :func:`wavefamily.orbits.wall.arclength_branch` from the two orbits: the core's
   pseudo-arclength continuation up through the fold and back down the unstable (saddle) branch;
   the fold located by the core's detector (Brent on h(s)), its error from the parabola through
   the neighbouring points (:func:`wavefamily.orbits.wall.fold_error`).
3. Beside it, the square-root fit (:func:`wavefamily.orbits.wall.fit_fold`) of the stable points
   below the fold (the previous session's method), for comparison.

Every shooting solve, corrector solve and multiplier computation is a memo in OUT/N{links}/arc_memo
(wavefamily.store): a killed run rerun with the same arguments replays them.  The result is
written to OUT/N{links}/arclength_{branch}_M{steps}.json (sealed) and printed.
"""

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from wavefamily import store
from wavefamily.orbits import wall
from wavefamily.orbits.chain import ChainSystem
from wavefamily.orbits.core import OrbitOptions, shoot


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--links", type=int, default=64)
    ap.add_argument("--branch", default="up", help="the committed branch whose last orbit starts the run")
    ap.add_argument("--steps", type=int, default=2088)
    ap.add_argument("--h-a", type=float, default=0.408)
    ap.add_argument("--h-b", type=float, default=0.409)
    ap.add_argument("--h-min", type=float, default=0.404)
    ap.add_argument("--h-max", type=float, default=0.4125)
    ap.add_argument("--max-points", type=int, default=10)
    ap.add_argument("--ds", type=float, default=None)
    ap.add_argument("--end-drag", default="half", choices=("half", "full"))
    ap.add_argument("--kernel", default="auto", choices=("auto", "c", "numpy"))
    ap.add_argument("--out", default="wall_study")
    ap.add_argument("--max-hours", type=float, default=1.0)
    ap.add_argument("--commit", action="store_true",
                    help="merge into the committed study: the stable points beyond the branch's last one and "
                         "the special points into BRANCH, the unstable points beyond a fold into BRANCH_unstable")
    ap.add_argument("--step-check", type=int, default=None, metavar="K",
                    help="after the run: shoot the K-th stable point from the fold (e.g. 3) again with 2 M steps "
                         "and estimate how far the step moves the fold (see step_check)")
    a = ap.parse_args(argv)
    out = Path(a.out) / f"N{a.links}"
    out.mkdir(parents=True, exist_ok=True)
    memo = store.Memo(out / "arc_memo", store.fingerprint(*wall.ARCLENGTH_MODULES))
    t0 = time.perf_counter()

    def say(msg):
        print(f"[{time.perf_counter() - t0:7.0f} s] {msg}", file=sys.stderr, flush=True)

    study = wall.load_study(a.links)
    if study is None or not study["branches"].get(a.branch, {}).get("last_vector"):
        raise SystemExit(f"no committed {a.branch!r} branch with a state at {a.links} links")
    up = study["branches"][a.branch]
    last = up["points"][-1]
    M = a.steps
    opts = OrbitOptions(max_newton=8)
    key = {"links": a.links, "steps": M, "end_drag": a.end_drag, "kernel": a.kernel, "branch": a.branch}

    def family(h):
        return ChainSystem(wall.wall_scene(a.links, h, a.end_drag), M, kernel=a.kernel)

    omega0 = family(a.h_b).model.omega0

    def start_b():
        s0 = ChainSystem(wall.wall_scene(a.links, last["h"], a.end_drag), last["steps"])
        r = s0.physical(np.asarray(up["last_vector"]))
        sysb = family(a.h_b)
        x = np.asarray(up["last_vector"]) if M == last["steps"] else sysb.start_vector(r, last["T"] / M)
        o = shoot(sysb, x, last["T"], options=opts, raise_on_failure=False)
        return wall.point_record(a.h_b, o, omega0)

    rec_b = memo({"what": "arc_start", "h": a.h_b, "from": last["h"], **key}, start_b)
    say(f"h_b = {a.h_b}: {rec_b['status']}, P' = {rec_b['P']:.10g}, residual {rec_b['residual']:.2e}, "
        f"mu {rec_b['mu'][:2]}")
    ob = wall._orbit_from_record(rec_b)

    def start_a():
        o = shoot(family(a.h_a), ob.vector, ob.info["T_shoot"], options=opts, raise_on_failure=False)
        return wall.point_record(a.h_a, o, omega0)

    rec_a = memo({"what": "arc_start", "h": a.h_a, "from": a.h_b, **key}, start_a)
    say(f"h_a = {a.h_a}: {rec_a['status']}, P' = {rec_a['P']:.10g}, residual {rec_a['residual']:.2e}, "
        f"mu {rec_a['mu'][:2]}")
    oa = wall._orbit_from_record(rec_a)
    br, trans, recs = wall.arclength_branch(a.branch, family, oa, a.h_a, ob, a.h_b, a.h_min, a.h_max, ds=a.ds,
                                            max_points=a.max_points, options=opts, memo=memo, memo_key=key,
                                            max_seconds=a.max_hours * 3600, progress=say, omega0=omega0)
    say(f"branch: {br.status.name}, {len(br)} points, {br.nfev_solves} corrector solves")
    print(f"{'h':>14s} {'P_prime':>14s} {'mu_c':>12s} {'|mu|max':>10s} {'trivial':>9s} {'residual':>9s} stability")
    for r in recs:
        g, m = wall.critical_value(np.array([complex(*z) for z in r["mu"]]), "fold")
        print(f"{r['h']:14.10f} {r['P']:14.9f} {m.real:12.8f} {max(abs(complex(*z)) for z in r['mu']):10.6f} "
              f"{r['trivial_error']:9.2e} {r['residual']:9.2e} {r['stability']}")
    for t in trans:
        print(f"{t.kind}: h = {t.h:.10f} +- {t.error:.2g}, P' = {t.P:.8g}, mu_c = {t.multiplier:.6g}; {t.method}")
    # the previous method beside it: the sqrt law fitted to the stable points below the fold
    below = [r for r in recs if r["stability"] == "stable"]
    fit = None
    if len(below) >= 3:
        pts = [wall._point(r) for r in below]
        sig = [wall._sigma(p) for p in pts]
        if all(math.isfinite(x) for x in sig):
            fit = wall.fit_fold([p.h for p in pts], sig, [p.P for p in pts])
            print(f"sqrt-law fit of the {len(pts)} stable points: h_f = {fit['h_f']:.10f} +- {fit['error']:.2g}, "
                  f"P'_f = {fit['P_f']:.6g}")
    summary = {"links": a.links, "branch": a.branch, "steps": M, "end_drag": a.end_drag, "kernel": family(a.h_b).kernel,
               "status": br.status.name, "corrector_solves": int(br.nfev_solves), "seconds": time.perf_counter() - t0,
               "points": [{k: v for k, v in r.items() if k != "vector"} for r in recs],
               "transitions": [t.record() for t in trans], "sqrt_fit": fit,
               "solver_fingerprint": memo.fingerprint}
    store.write_json(out / f"arclength_{a.branch}_M{M}.json", {"summary": summary, "made_by": "scripts/wall_fold_arclength.py "
                     + " ".join(sys.argv[1:]), "created": store.utc_now()}, indent=1)
    print(json.dumps({k: v for k, v in summary.items() if k != "points"}, indent=1, default=str))
    if a.commit:
        commit(a, recs, trans, br)
    if a.step_check:
        step_check(a, recs, trans, memo, key, omega0, opts)


def step_check(a, recs, trans, memo, key, omega0, opts):
    """The step's shift of the fold: :func:`wavefamily.orbits.wall.fold_step_check` on the K-th stable
    point before the fold (shot again with 2 M steps; the square-root law turns the change of the
    critical multiplier into a shift of h_f; SBDF2 second order: dt -> 0 a further shift / 3 on)."""
    folds = [t for t in trans if t.kind == "fold"]
    if not folds:
        print("step check: no fold")
        return
    stable = [wall._point(r) for r in recs if r["stability"] == "stable"]

    def family_of_steps(h, M):
        return ChainSystem(wall.wall_scene(a.links, h, a.end_drag), M, kernel=a.kernel)
    chk = wall.fold_step_check(family_of_steps, folds[0], stable, k=a.step_check, memo=memo,
                               options=OrbitOptions(max_newton=12))
    if chk is None:
        print("step check: not possible (too few stable points or a failed solve)")
        return
    print(f"step check at h = {chk['h']:.10f}: mu_c = {chk['mu_M']:.8f} (M = {chk['M']}), {chk['mu_2M']:.8f} "
          f"(M = {chk['M2']}, {chk['status_2M']}, residual {chk['residual_2M']:.2e}, P' {chk['P_M']:.9f} -> "
          f"{chk['P_2M']:.9f}); c = {chk['c']:.5g}: the fold moves by {chk['shift']:+.2e} to {chk['h_f_2M']:.8f} "
          f"at 2 M, ~{chk['h_f_dt0']:.8f} at dt -> 0")


def commit(a, recs, trans, br):
    """Merge the arclength branch into wavefamily/orbits/wall_study_N{links}.json (see --commit)."""
    path = Path(wall.__file__).parent / wall.STUDY_FILE.format(links=a.links)
    committed = store.read_json(path)
    summ = dict(committed["summary"])
    old = dict(summ["branches"][a.branch])
    h_last = old["points"][-1]["h"]
    sign = 1.0 if a.h_b > a.h_a else -1.0
    folds = [t for t in trans if t.kind == "fold"]
    i_fold = None
    if folds:  # the first point past the fold (the branch turned): the secant changed sign there
        lam = list(br.lam)
        i_fold = next((i for i in range(1, len(lam)) if sign * (lam[i] - lam[i - 1]) < 0), None)
    before = recs if i_fold is None else recs[:i_fold]
    after = [] if i_fold is None else recs[i_fold:]
    strip = lambda r: {k: r[k] for k in ("h", "P", "T", "steps", "stability", "mu", "trivial_error", "residual",  # noqa: E731
                                         "status", "flatness")} | {"max_mu": max([abs(complex(*m)) for m in r["mu"]] or [0.0])}
    new_pts = [strip(r) for r in before if sign * (r["h"] - h_last) > 1e-12]
    old["points"] = old["points"] + new_pts
    if new_pts:
        old["last_vector"] = [r for r in before if sign * (r["h"] - h_last) > 1e-12][-1]["vector"]
    old["transitions"] = [t for t in old.get("transitions", []) if t["kind"] != "none"] + [t.record() for t in trans]
    if folds:
        old["status"], old["end"] = "ended", folds[0].record()
        old["message"] = f"fold located by the continuation core (scripts/wall_fold_arclength.py, M = {a.steps})"
    summ["branches"] = {**summ["branches"], a.branch: old}
    if after:
        summ["branches"][f"{a.branch}_unstable"] = {
            "status": "arclength", "message": f"the orbits beyond the fold of {a.branch!r} (pseudo-arclength)",
            "points": [strip(r) for r in after], "transitions": [], "end": None, "last_vector": after[-1]["vector"],
            "start_simulation": None}
    store.write_json(path, {"summary": summ, "created": store.utc_now(), "environment": store.environment(),
                            "solver_fingerprint": store.fingerprint(*wall.SOLVER_MODULES),
                            "arclength_fingerprint": store.fingerprint(*wall.ARCLENGTH_MODULES),
                            "made_by": committed.get("made_by", "") + "; scripts/wall_fold_arclength.py "
                            + " ".join(sys.argv[1:])}, indent=1)
    print(f"merged into {path}: {len(new_pts)} points into {a.branch!r}, {len(after)} into {a.branch}_unstable")


if __name__ == "__main__":
    main()
