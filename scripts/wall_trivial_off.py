"""The stored wall-study points left at ``trivial_multiplier_off`` beside the folds: refine those that one more
halving of the step can bring to 1e-6, and state for each of the others why it cannot (issue 10, end 3).

    PYTHONPATH=$PWD python3 scripts/wall_trivial_off.py [--links 64 128] [--reverify-memo DIR_WITH_N64_N128]
        [--out out/wall_trivial_off] [--max-hours 0.5] [--replay] [--commit]

The points: those whose re-verification (scripts/wall_reverify.py) tried the refinement to 2 M steps and left the
trivial multiplier off by more than 1e-6 (``point["reverified"]["refined"]``).  Their states at M and at 2 M are
the re-verification's memos (``--reverify-memo``, the corrector states it shot).  Per point:

* e_M, e_2M: the trivial multiplier's error (the monodromy's eigenvalue nearest 1) at M and 2 M; the observed
  order p = log2(e_M / e_2M) (the SBDF2 step's error would give p ~ 2);
* the gap |1 - mu_c| to the critical multiplier (the non-trivial one nearest 1, at 2 M), and the distance of the
  point to its branch's fold (at M) with the fold's step shift (``step_check``);
* **refined** (``refine_orbit`` from the 2 M orbit to 4 M steps, a memo in OUT) when the 2 M shot converged,
  p >= 0.5 and the predicted e_4M = e_2M 2^-p is at most 1e-6; the point's status is then the 4 M shot's;
* otherwise the reason, from those numbers: the 2 M shot found no orbit (no_decrease: the point lies within the
  fold's step shift of the fold, so at 2 M it may be past the fold, and Newton's (I - monodromy) is singular
  there); the error does not fall with the step (p < 0.5: it is not the step's but the near-degenerate pair of
  the trivial and the critical multiplier, which the finite-difference Arnoldi resolves only to ~eps / gap); or
  more halvings than one are predicted (the number stated).

Every shot is a memo (wavefamily.store, a kill loses at most the point in progress).  With --commit the records go
to each committed study as ``summary["trivial_off_points"]`` and a refined point gets the 4 M values (the earlier
ones under ``previous_refine``; a point whose M state is its branch's stored ``last_vector`` /
``last_stable_vector`` keeps its M values and status, with the 4 M ones under ``refined_4M``).
"""

from __future__ import annotations

import argparse
import glob
import math
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from wavefamily import store
from wavefamily._validate import Budget, BudgetExceeded
from wavefamily.orbits import wall
from wavefamily.orbits.chain import ChainSystem
from wavefamily.orbits.core import OrbitOptions, refine_orbit

T0 = time.perf_counter()
TRIVIAL_TOL = 1e-6
MIN_ORDER = 0.5
PREDICT_SAFETY = 1.0


def say(msg):
    print(f"[{time.perf_counter() - T0:7.0f} s] {msg}", file=sys.stderr, flush=True)


def reverify_records(folder) -> dict:
    """{(branch, index): value} of the re-verification's shots in ``folder`` that tried a refinement."""
    out = {}
    for f in sorted(glob.glob(str(Path(folder) / "memo-*.json"))):
        rec = store.read_json(f)
        if rec and isinstance(rec.get("value"), dict) and rec["value"].get("refined"):
            out[(rec["key"]["branch"], int(rec["key"]["index"]))] = rec["value"]
    return out


def fold_of(summary, branch):
    """The fold transition of ``branch`` (or of the branch it is the unstable side of)."""
    base = branch[: -len("_unstable")] if branch.endswith("_unstable") else branch
    b = summary["branches"].get(base, {})
    return next((t for t in b.get("transitions", []) if t["kind"] == "fold"), None)


def analyse(summary, name, i, p, v) -> dict:
    """The numbers and the plan for one point (no computation)."""
    ref = v["refined"]
    eM, e2 = float(v["trivial_error"]), float(ref["trivial_error"])
    mu2 = [complex(*m) for m in (ref["mu"] or v["mu"])]
    gap = min((abs(1 - m) for m in mu2), default=math.nan)
    t = fold_of(summary, name)
    d_fold = abs(p["h"] - t["h"]) if t else None
    shift = t["step_check"]["shift"] if t and t.get("step_check") else None
    rec = {"branch": name, "index": i, "h": p["h"], "steps": v["steps"], "steps_2M": ref["steps"],
           "trivial_error_M": eM, "trivial_error_2M": e2, "status_2M": ref["status"], "gap_critical": gap,
           "distance_to_fold": d_fold, "fold_h": t["h"] if t else None, "fold_step_shift": shift}
    if ref["status"] == "converged" and e2 <= TRIVIAL_TOL:
        rec.update(order=math.log2(eM / e2) if e2 > 0 else None, plan="done_2M", reason=(
            f"already refined by the re-verification: 1 to {e2:.2g} at 2 M = {ref['steps']} (its values under "
            "'reverified'; the stored point keeps its M state's values)"))
        return rec
    if ref["status"] not in ("converged", "trivial_multiplier_off") or not math.isfinite(e2):
        where = f"the point is {d_fold:.2g} in h from the fold at M" if d_fold is not None else "no fold stored"
        sh = (f", and the fold moves by {shift:+.2g} when the step is halved (step_check), so at 2 M the point is "
              "at or near the fold" if shift is not None else " (the fold's step shift is not stored with it)")
        rec.update(order=None, plan="reason", reason=(
            f"the 2 M shot found no orbit ({ref['status']}): {where}{sh}, where Newton's (I - monodromy) is "
            "near-singular; the M point keeps its status"))
        return rec
    p_ord = math.log2(eM / e2) if e2 > 0 else math.inf
    rec["order"] = p_ord
    if p_ord < MIN_ORDER:
        rec.update(plan="reason", reason=(
            f"the trivial error does not fall with the step (e_M {eM:.2g} -> e_2M {e2:.2g}, order {p_ord:.2f}, "
            f"against ~2 for the SBDF2 step): it is not the step's error, so halving the step again is not "
            f"expected to reach 1e-6; the cause is not established (gap to the critical multiplier |1 - mu_c| = "
            f"{gap:.2g}; candidates: the near-degenerate trivial/critical pair where the gap is small, the wall "
            "term's x^2 switch at x = 0)"))
        return rec
    pred = e2 * 2.0 ** (-p_ord)
    rec["predicted_4M"] = pred
    if pred <= PREDICT_SAFETY * TRIVIAL_TOL:
        rec["plan"] = "refine"
    else:
        k = math.ceil(math.log2(e2 / TRIVIAL_TOL) / p_ord)
        rec.update(plan="reason", reason=(
            f"at the observed order {p_ord:.2f} (e_M {eM:.2g} -> e_2M {e2:.2g}) one more halving is predicted to "
            f"give {pred:.2g} > {PREDICT_SAFETY * TRIVIAL_TOL:.2g}: 1e-6 needs {k} more halvings "
            f"({ref['steps'] * 2 ** k} steps; gap |1 - mu_c| = {gap:.2g}), not attempted (cost); the point keeps "
            "its status"))
    return rec


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--links", type=int, nargs="*", default=[64, 128])
    ap.add_argument("--reverify-memo", default="/work/scratch/walls_out_0.7.0/wall_reverify")
    ap.add_argument("--out", default="out/wall_trivial_off")
    ap.add_argument("--max-hours", type=float, default=0.5)
    ap.add_argument("--replay", action="store_true")
    ap.add_argument("--commit", action="store_true")
    a = ap.parse_args(argv)
    budget = Budget(max_seconds=a.max_hours * 3600, unit="shots").start()
    opts = OrbitOptions(max_newton=12)
    fp = store.fingerprint(*wall.SOLVER_MODULES)
    for N in a.links:
        study = wall.load_study(N)
        recs = reverify_records(Path(a.reverify_memo) / f"N{N}")
        memo = store.Memo(Path(a.out) / f"N{N}", fp)
        rows = []
        for name, b in study["branches"].items():
            for i, p in enumerate(b["points"]):
                ref = (p.get("reverified") or {}).get("refined")
                if p["status"] != "trivial_multiplier_off" or not ref:
                    continue
                v = recs.get((name, i))
                if v is None or abs(v["h"] - p["h"]) > 1e-12:
                    rows.append({"branch": name, "index": i, "h": p["h"], "plan": "reason",
                                 "reason": "the re-verification's states are not in --reverify-memo"})
                    continue
                r = analyse(study, name, i, p, v)
                if r["plan"] == "refine":
                    key = {"what": "trivial_off_refine", "links": N, "branch": name, "index": i, "h": round(p["h"], 12),
                           "steps": v["refined"]["steps"], "x": wall._digest(v["refined"]["vector"])}
                    if a.replay and not memo.path(key).exists():
                        r["result"] = None
                    else:
                        try:
                            budget.tick(note=f"N{N} {name}[{i}]")

                            def fn(v=v, h=p["h"]):
                                o2 = wall._orbit_from_record(dict(v["refined"], multipliers=v["refined"]["mu"]))
                                fam = lambda hh, MM: ChainSystem(wall.wall_scene(N, hh), MM, kernel="auto")  # noqa: E731
                                # refine_orbit restarts from the bead positions (start_vector), not the 2 M state
                                o2 = replace(o2, state=fam(h, o2.steps).physical(o2.vector))
                                shots = []
                                o4 = refine_orbit(fam, h, o2, options=opts, trivial_tol=TRIVIAL_TOL, max_refine=1,
                                                  shots=shots)
                                out = wall.point_record(h, o4 if o4 is not o2 else shots[-1] if shots else o2,
                                                        v.get("omega0"))
                                out.pop("vector", None)
                                return out
                            r["result"] = memo(key, fn)
                        except BudgetExceeded as exc:
                            say(f"budget: {exc}")
                            r["result"] = None
                    res = r.get("result")
                    if res is not None:
                        r["reason"] = (f"refined to {res['steps']} steps: {res['status']}, trivial error "
                                       f"{res['trivial_error']:.2g} (predicted {r['predicted_4M']:.2g})")
                    else:
                        r["reason"] = "refinement to 4 M not computed (budget)"
                rows.append(r)
                say(f"N{N} {name}[{i}] h = {p['h']:.9f}: {r['plan']}: {r.get('reason')}")
        out = {"fingerprint": fp, "links": N, "points": rows, "criteria": {
            "min_order": MIN_ORDER, "predict_safety": PREDICT_SAFETY, "trivial_tol": TRIVIAL_TOL},
            "made_by": "scripts/wall_trivial_off.py " + " ".join(sys.argv[1:]), "created": store.utc_now()}
        Path(a.out).mkdir(parents=True, exist_ok=True)
        store.write_json(Path(a.out) / f"trivial_off_N{N}.json", out, indent=1)
        if a.commit:
            path = Path(wall.__file__).parent / wall.STUDY_FILE.format(links=N)
            committed = store.read_json(path)
            s = dict(committed["summary"])
            br = {k: dict(v, points=[dict(q) for q in v["points"]]) for k, v in s["branches"].items()}
            for r in rows:
                res = r.get("result")
                if res is not None and res["status"] == "converged":
                    b = br[r["branch"]]
                    q = b["points"][r["index"]]
                    if r["index"] in (len(b["points"]) - 1, b.get("last_stable_index")):
                        # the branch's stored state (last_vector / last_stable_vector) is this point's M state:
                        # it keeps its M values (a restart from the state needs them), the 4 M ones beside them
                        q["refined_4M"] = {k: res[k] for k in ("P", "T", "steps", "mu", "trivial_error", "residual",
                                                               "status", "stability")}
                        continue
                    prev = {k: v for k, v in q.items() if k not in ("previous", "reverified", "previous_refine")}
                    q.update({k: res[k] for k in ("P", "T", "steps", "mu", "trivial_error", "residual", "status",
                                                  "stability", "flatness")},
                             max_mu=max((abs(complex(*m)) for m in res["mu"]), default=0.0), previous_refine=prev)
            s["branches"] = br
            s["trivial_off_points"] = out
            store.write_json(path, {**{k: v for k, v in committed.items() if k not in ("summary", "checksum")},
                                    "summary": s, "made_by": committed.get("made_by", "")
                                    + "; scripts/wall_trivial_off.py " + " ".join(sys.argv[1:])}, indent=1)
            say(f"committed {path}")


if __name__ == "__main__":
    main()
