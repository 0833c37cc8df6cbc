"""Re-verify the committed wall studies under the current solver source (issue 10 (b), (c)).

    PYTHONPATH=$PWD python3 scripts/wall_reverify.py [--links 64 128] [--every 3] [--out out/wall_reverify]
        [--max-hours 1] [--replay] [--commit]

The committed studies (``wavefamily/orbits/wall_study_N{N}.json``) were traced by an earlier solver source
(their ``solver_fingerprint``); their points carry no state except the stored ones (each branch's
``last_vector`` / ``last_stable_vector``, the 64-link ``controls``).  This script re-shoots a sample of
the stored points with the current :func:`wavefamily.orbits.shoot` (the flow map of the stored steps M,
compiled SBDF2 step where available, the undeflated Arnoldi multipliers: the trivial multiplier is the
eigenvalue nearest 1) and stores, per point, the differences of P', of the state (where one is stored) and
of the leading non-trivial multipliers against the stored values.

Sample, per branch: every ``--every``-th point, the first and the last, the two points next to each fold
(the last two of a branch that ends at a fold, the first two of its ``*_unstable`` side), the points with a
stored state, and the points whose stored trivial error exceeds 1e-6 although their status was converged
or off by the eigenvalue measure (the 128-link ``down`` branch's four).  The walk starts at a branch's
stored state (shot again at its own h: the state difference) and goes outward through the sampled points,
each shot from the nearest re-shot one (a secant predictor in (x, h) from the two nearest when they have
the same M; the period guess is the stored point's T).

A point is **reproduced** when |dP'| / P' <= tol_P = 10 x 1e-9 / max(|1 - mu_c|, 1e-2) (the residual
tolerance 1e-9 amplified by (I - monodromy)^-1, mu_c the stored non-trivial multiplier nearest 1; 10 for
safety), the leading stored multiplier and every other of the leading three with modulus >= 0.1 agree
with the re-shot ones to tol_mu = 5e-3, and the stability verdict is the same.  Why 5e-3: the stored
multipliers of the earlier source are partly the deflated Arnoldi with the Rayleigh-quotient trivial measure,
whose misalignment is O(dt^2) (7e-4 on a 12-step RK4 Stuart-Landau map, docs/orbits.md); measured here on
the 128-link points re-shot from their own states (P' and state unchanged to 1e-11) the leading multiplier
moves by up to 2.6e-3 next to the flat fold, the small ones (|mu| < 0.1, a cluster near 0 of which Arnoldi's
six are not a well-defined set) by 1e-2 to 3e-2: those are reported (``dmu_all``) but not judged.
A re-shot point whose trivial
multiplier is off by more than 1e-6 is refined (:func:`wavefamily.orbits.core.refine_orbit`: 2 M steps).

Every shot is a memo (:mod:`wavefamily.store`) in OUT/N{N}/, keyed by the point and its start's digest and
the solvers' fingerprint: a kill loses at most the point in progress; rerun to resume, ``--replay`` to
rebuild from the memos only.  Writes OUT/reverify_N{N}.json (sealed); with ``--commit`` the result goes to
``wavefamily/orbits/wall_study_N{N}.json`` as ``summary["reverification"]`` (what ran, under which
fingerprint, max differences, each point's record), each re-shot point gets ``reverified`` (the new values),
and a point re-shot from its own state or reproduced gets the current values (the refined ones where the
refinement brought the trivial multiplier closer to 1) with the old under ``previous``; a point re-shot from a
neighbour that did not come back to the stored orbit keeps its values (with a note).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

from wavefamily import store
from wavefamily._validate import Budget, BudgetExceeded
from wavefamily.orbits import wall
from wavefamily.orbits.chain import ChainSystem
from wavefamily.orbits.core import OrbitOptions, refine_orbit, shoot

T0 = time.perf_counter()
TOL_MU = 5e-3
MU_FLOOR = 0.1  # multipliers below this modulus are not compared for the verdict (reported in dmu_all)
RESIDUAL_TOL = 1e-9
TRIVIAL_TOL = 1e-6
N_MU = 3  # leading non-trivial multipliers compared


def say(msg):
    print(f"[{time.perf_counter() - T0:7.0f} s] {msg}", file=sys.stderr, flush=True)


def tol_P(mu) -> float:
    mu = np.asarray(mu, dtype=complex)
    d = float(np.min(np.abs(1.0 - mu))) if mu.size else 1.0
    return 10.0 * RESIDUAL_TOL / max(d, 1e-2)


def mu_diff(old, new, floor: float = 0.0) -> float:
    """max over the leading N_MU stored multipliers (those of modulus >= ``floor``, the leading one always)
    of the distance to the nearest re-shot one."""
    old = np.asarray(old, dtype=complex)[:N_MU]
    new = np.asarray(new, dtype=complex)
    if old.size == 0:
        return 0.0
    if new.size == 0:
        return math.inf
    sel = [m for j, m in enumerate(old) if j == 0 or abs(m) >= floor]
    return float(max(np.min(np.abs(new - m)) for m in sel))


def _mu(rec):
    return np.array([complex(a, b) for a, b in rec["mu"]], dtype=complex)


def sample(branch_name, b, every):
    pts = b["points"]
    n = len(pts)
    idx = set(range(0, n, every)) | {0, n - 1}
    ends_at_fold = any(t["kind"] == "fold" for t in b.get("transitions", []))
    if ends_at_fold:
        idx |= {max(n - 2, 0), n - 1}
    if branch_name.endswith("_unstable"):
        idx |= {0, min(1, n - 1)}
    # the eigenvalue measure just over the contract (issue 10 (c): 1.1e-6 .. 1.9e-6 at 128 links)
    idx |= {i for i, p in enumerate(pts) if TRIVIAL_TOL < p["trivial_error"] < 2e-6}
    return sorted(idx)


def memo_states(folders) -> list:
    """(h, steps, x, source) of every converged corrector solve in the memo folders ``folders`` (the
    continuation core's ``correct`` records of the runs that traced the studies: their ``x`` is the
    flow-map state), to re-shoot a stored point from its own state."""
    import glob
    import json

    out = []
    for d in folders or ():
        for f in sorted(glob.glob(str(Path(d) / "memo-*.json"))):
            try:
                r = json.load(open(f))
            except (OSError, ValueError):
                continue
            v = r.get("value")
            if isinstance(v, dict) and v.get("ok") and "x" in v and "lam" in v and r.get("key", {}).get("steps"):
                out.append((float(v["lam"]), int(r["key"]["steps"]), np.asarray(v["x"], float),
                            f"{Path(f).parent.name}/{Path(f).name}", r["key"].get("branch")))
    return out


STATES: list = []
SOURCES: dict = {}


def anchors(b, name=""):
    """{index: vector} of the stored states of a branch: its ``last_vector`` / ``last_stable_vector`` and
    the memo states (:data:`STATES`) of the same branch (the memo key's branch is the name's first word)
    whose h equals a point's to 1e-11 at the same steps."""
    out = {}
    n = len(b["points"])
    for i, p in enumerate(b["points"]):
        for h, M, x, src, mb in STATES:
            if abs(h - p["h"]) <= 1e-11 and M == p["steps"] and mb == name.split("_")[0]:
                out[i] = x
                SOURCES[id(x)] = src
    if b.get("last_vector") and n:
        out[n - 1] = np.asarray(b["last_vector"], float)
    i = b.get("last_stable_index")
    if b.get("last_stable_vector") and i is not None and i < n:
        out[int(i)] = np.asarray(b["last_stable_vector"], float)
    return out


def reverify_branch(N, name, b, every, memo, opts, budget, replay):
    pts = b["points"]
    own = anchors(b)  # the branch's own stored vectors: always re-shot (the state difference)
    anc = anchors(b, name)
    if not anc:
        return None
    todo = sorted(set(sample(name, b, every)) | set(own))
    # the points with a state first, then the others each from the nearest point done
    todo = [i for i in todo if i in anc] + sorted([i for i in todo if i not in anc],
                                                  key=lambda i: min(abs(i - a) for a in anc))
    done = {}  # index -> (vector, T, steps, h)
    out = []

    def system(h, M):
        return ChainSystem(wall.wall_scene(N, h), M, kernel="auto")

    for i in todo:
        p = pts[i]
        h, M = float(p["h"]), int(p["steps"])
        if i in anc:
            x0, src = anc[i], "stored state" + (f" ({SOURCES[id(anc[i])]})" if id(anc[i]) in SOURCES else "")
        else:
            side = sorted(done, key=lambda j: abs(i - j))
            if not side:
                say(f"  N{N} {name}[{i}]: no re-shot point to start from, skipped")
                continue
            j = side[0]
            xj, Tj, Mj, hj = done[j]
            if Mj != M:
                sj = system(hj, Mj)
                x0 = system(h, M).start_vector(sj.physical(xj), float(p["T"]) / M)
                src = f"point {j} (M {Mj} -> {M})"
            elif (len(side) > 1 and done[side[1]][2] == M and done[side[1]][3] != hj
                  and (side[1] - j) * (j - i) > 0):  # the two nearest on one side of i: a secant
                xk, _, _, hk = done[side[1]]
                x0 = xj + (h - hj) / (hj - hk) * (xj - xk)
                src = f"secant from points {j}, {side[1]}"
            else:
                x0, src = xj, f"point {j}"
        key = {"links": N, "branch": name, "index": i, "h": round(h, 12), "steps": M, "T": float(p["T"]),
               "x": wall._digest(x0)}

        def fn(x0=x0, h=h, M=M, p=p):
            sysk = system(h, M)
            om = sysk.model.omega0
            o = shoot(sysk, x0, float(p["T"]), options=opts, raise_on_failure=False, info={"omega0": om})
            rec = wall.point_record(h, o, om)
            rec["refined"] = None
            if o.status.code == "trivial_multiplier_off" or (wall.usable_orbit(o) and o.trivial_error > TRIVIAL_TOL):
                shots = []
                o2 = refine_orbit(lambda hh, MM: system(hh, MM), h, o, options=opts, trivial_tol=TRIVIAL_TOL,
                                  max_refine=1, shots=shots)
                if shots:
                    rec["refined"] = wall.point_record(h, o2 if o2 is not o else shots[-1], om)
            return rec
        if replay and not memo.path(key).exists():
            say(f"  N{N} {name}[{i}] h = {h:.8f}: not stored (replay), stopping the branch")
            break
        try:
            budget.tick(note=f"{name}[{i}]")
        except BudgetExceeded as exc:
            say(f"  budget: {exc}")
            return {"points": out, "status": "budget"}
        t1 = time.perf_counter()
        r = memo(key, fn)
        ok = r["status"] in ("converged", "trivial_multiplier_off") and r["residual"] <= 1e-8
        if not ok and i not in anc and not src.startswith("point"):  # the predictor failed: from the point itself
            x0 = xj if Mj == M else system(h, M).start_vector(system(hj, Mj).physical(xj), float(p["T"]) / M)
            src = f"point {j} (after the predictor's {r['status']})"
            key = dict(key, x=wall._digest(x0))
            r = memo(key, lambda x0=x0: fn(x0=x0))
            ok = r["status"] in ("converged", "trivial_multiplier_off") and r["residual"] <= 1e-8
        if ok:
            done[i] = (np.asarray(r["vector"], float), r["T"], M, h)
        dP = abs(r["P"] - p["P"]) / abs(p["P"])
        dmu, dmu_all = mu_diff(_mu(p), _mu(r), MU_FLOOR), mu_diff(_mu(p), _mu(r))
        dx = (float(np.linalg.norm(np.asarray(r["vector"]) - anc[i]) / np.linalg.norm(anc[i]))
              if i in anc else None)
        tp = tol_P(_mu(p))
        ref = r.get("refined")
        rec = {"index": i, "h": h, "steps": M, "start": src, "P_stored": p["P"], "P": r["P"], "dP_rel": dP,
               "tol_P": tp, "dmu": dmu, "dmu_all": dmu_all, "tol_mu": TOL_MU, "dx_rel": dx, "status": r["status"],
               "residual": r["residual"], "trivial_error": r["trivial_error"],
               "stored_trivial_error": p["trivial_error"], "stored_status": p["status"],
               "stability": r["stability"], "stored_stability": p["stability"],
               "mu": r["mu"][:6], "mu_stored": p["mu"][:6], "flow_maps": r["flow_maps"], "seconds": r["seconds"],
               "flatness": r["flatness"], "T": r["T"],
               "reproduced": bool(ok and dP <= tp and dmu <= TOL_MU and r["stability"] == p["stability"]),
               "own_state": i in anc,
               "refined": None if ref is None else {k: ref[k] for k in ("P", "T", "steps", "mu", "trivial_error",
                                                                        "residual", "status", "stability",
                                                                        "flatness", "flow_maps", "seconds")}}
        out.append(rec)
        say(f"  N{N} {name}[{i}] h = {h:.8f} M {M}: {r['status']} res {r['residual']:.1e} triv "
            f"{r['trivial_error']:.1e} dP' {dP:.1e} (tol {tp:.0e}) dmu {dmu:.1e}"
            + (f" dx {dx:.1e}" if dx is not None else "") + f" {'ok' if rec['reproduced'] else 'MOVED'}"
            + (f"; refined M {ref['steps']}: {ref['status']} triv {ref['trivial_error']:.1e} P' {ref['P']:.9g}"
               if ref else "") + f" [{time.perf_counter() - t1:.0f} s, {src}]")
    return {"points": out, "status": "done"}


def reverify_controls(N, study, memo, opts, budget, replay):
    out = []
    for name, c in (study.get("controls") or {}).items():
        h, M = float(c["h"]), int(c["steps"])
        x0 = np.asarray(c["vector"], float)
        key = {"links": N, "branch": "controls." + name, "h": round(h, 12), "steps": M, "T": float(c["T"]),
               "x": wall._digest(x0)}

        def fn(x0=x0, h=h, M=M, c=c):
            sysk = ChainSystem(wall.wall_scene(N, h), M, kernel="auto")
            om = sysk.model.omega0
            o = shoot(sysk, x0, float(c["T"]), options=opts, raise_on_failure=False, info={"omega0": om})
            return wall.point_record(h, o, om)
        if replay and not memo.path(key).exists():
            continue
        budget.tick(note=f"controls.{name}")
        r = memo(key, fn)
        dP = abs(r["P"] - c["P"]) / abs(c["P"])
        dmu, dmu_all = mu_diff(_mu(c), _mu(r), MU_FLOOR), mu_diff(_mu(c), _mu(r))
        dx = float(np.linalg.norm(np.asarray(r["vector"]) - x0) / np.linalg.norm(x0))
        tp = tol_P(_mu(c))
        ok = r["status"] in ("converged", "trivial_multiplier_off")
        out.append({"index": None, "h": h, "steps": M, "start": "stored state", "P_stored": c["P"], "P": r["P"],
                    "dP_rel": dP, "tol_P": tp, "dmu": dmu, "dmu_all": dmu_all, "tol_mu": TOL_MU, "dx_rel": dx, "status": r["status"],
                    "residual": r["residual"], "trivial_error": r["trivial_error"],
                    "stored_trivial_error": c["trivial_error"], "stored_status": c["status"],
                    "stability": r["stability"], "stored_stability": c["stability"], "mu": r["mu"][:6],
                    "mu_stored": c["mu"][:6], "flow_maps": r["flow_maps"], "seconds": r["seconds"],
                    "flatness": r["flatness"], "T": r["T"], "branch": "controls." + name,
                    "reproduced": bool(ok and dP <= tp and dmu <= TOL_MU and r["stability"] == c["stability"]),
                    "refined": None})
        say(f"  N{N} controls.{name} h = {h}: {r['status']} dP' {dP:.1e} dmu {dmu:.1e} dx {dx:.1e}")
    return out


def summarise(res: dict) -> dict:
    allrows = [dict(r, branch=r.get("branch", b)) for b, v in res.items() for r in v["points"]]
    # the maxima over the stored orbits re-computed: those re-shot from their own state, and those reached from a
    # neighbour that reproduced them; a walk that reached another orbit (or failed) is listed under other_orbit
    rows = [r for r in allrows if r["reproduced"] or r.get("own_state", True)]
    fin = lambda xs: [x for x in xs if x is not None and math.isfinite(x)]  # noqa: E731
    return {"points": len(allrows), "reproduced": sum(r["reproduced"] for r in allrows),
            "stored_orbits_recomputed": len(rows),
            "max_dP_rel": max(fin([r["dP_rel"] for r in rows]), default=None),
            "max_dmu": max(fin([r["dmu"] for r in rows]), default=None),
            "max_dmu_all": max(fin([r.get("dmu_all") for r in rows]), default=None),
            "max_dx_rel": max(fin([r["dx_rel"] for r in rows]), default=None),
            "states_compared": sum(r["dx_rel"] is not None for r in rows),
            "max_residual": max(fin([r["residual"] for r in rows]), default=None),
            "moved": [[r["branch"], r["index"], r["h"]] for r in rows if not r["reproduced"] and r.get("own_state", True)],
            # of those: P' beyond tol_P, or only the multipliers beyond tol_mu (P' and the state within their error)
            "moved_P": [[r["branch"], r["index"], r["h"], r["dP_rel"]] for r in rows
                        if not r["reproduced"] and r.get("own_state", True) and not r["dP_rel"] <= r["tol_P"]],
            "moved_mu": [[r["branch"], r["index"], r["h"], r["dmu"]] for r in rows
                         if not r["reproduced"] and r.get("own_state", True) and r["dP_rel"] <= r["tol_P"]],
            "other_orbit": [[r["branch"], r["index"], r["h"], r["status"], r["dP_rel"], r["dmu"]] for r in allrows
                            if not r["reproduced"] and not r.get("own_state", True)],
            "refined": [[r["branch"], r["index"], r["h"], r["refined"]["steps"], r["refined"]["trivial_error"],
                         r["refined"]["status"]] for r in rows if r.get("refined")],
            "max_residual_own_state": max(fin([r["residual"] for r in rows if r.get("own_state")]), default=None),
            "max_trivial_error_converged": max(fin([r["trivial_error"] for r in rows if r["status"] == "converged"]),
                                               default=None)}


def commit(N, res, summ, fp, argv):
    path = Path(wall.__file__).parent / wall.STUDY_FILE.format(links=N)
    committed = store.read_json(path)
    s = dict(committed["summary"])
    branches = {k: dict(v) for k, v in s["branches"].items()}
    for bname, v in res.items():
        if bname == "controls":
            continue
        b = branches[bname]
        pts = [dict(q) for q in b["points"]]
        # the points whose state is stored beside the branch (last_vector, last_stable_vector) keep their steps
        # M (the stored state is a state of M steps): their refined values only under "reverified"
        with_vector = {len(pts) - 1, b.get("last_stable_index")}
        for r in v["points"]:
            q = pts[r["index"]]
            ref = r.get("refined")
            new = (ref if r["index"] not in with_vector and ref and ref["status"] in ("converged", "trivial_multiplier_off")
                   and ref["trivial_error"] < r["trivial_error"] else None)
            src = new or {k: r[k] for k in ("P", "T", "mu", "trivial_error", "residual", "status", "stability",
                                           "flatness")}
            q["reverified"] = {"fingerprint": fp, "P": r["P"], "dP_rel": r["dP_rel"], "dmu": r["dmu"],
                               "dx_rel": r["dx_rel"], "status": r["status"], "trivial_error": r["trivial_error"],
                               "residual": r["residual"], "reproduced": r["reproduced"],
                               "refined": r.get("refined")}
            if not r["reproduced"] and not r.get("own_state"):
                q["reverified"]["note"] = ("re-shot from a neighbouring point, not from its own state: the orbit "
                                           "reached is not the stored one (another orbit nearby, or the point "
                                           "moved); the stored values are kept")
            if r["reproduced"] or r.get("own_state"):  # the stored orbit, re-computed: its current values
                q["previous"] = {k: q[k] for k in ("P", "T", "steps", "mu", "trivial_error", "residual", "status",
                                                   "stability", "flatness") if k in q}
                mu = src["mu"]
                q.update({"P": src["P"], "T": src["T"], "mu": mu, "trivial_error": src["trivial_error"],
                          "residual": src["residual"], "status": src["status"], "stability": src["stability"],
                          "flatness": src["flatness"], "steps": (new or {}).get("steps", q["steps"]),
                          "max_mu": float(max(abs(complex(a, b_)) for a, b_ in mu)) if mu else 0.0})
        b["points"] = pts
        branches[bname] = b
    s["branches"] = branches
    s["reverification"] = {"fingerprint": fp, "created": store.utc_now(), "command":
                           "scripts/wall_reverify.py " + " ".join(argv), "summary": summ,
                           "criteria": {"tol_P": "10 x 1e-9 / max(|1 - mu_c|, 1e-2) relative",
                                        "tol_mu": TOL_MU, "mu_floor": MU_FLOOR, "trivial_tol": TRIVIAL_TOL},
                           "points": {b: v["points"] for b, v in res.items()}}
    store.write_json(path, {**{k: v for k, v in committed.items() if k not in ("summary", "checksum")},
                            "summary": s, "made_by": committed.get("made_by", "")
                            + "; scripts/wall_reverify.py " + " ".join(argv)}, indent=1)
    say(f"committed {path}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--links", type=int, nargs="+", default=[64, 128])
    ap.add_argument("--every", type=int, default=3)
    ap.add_argument("--every-branch", nargs="*", default=[], metavar="NAME=K",
                    help="--every for one branch (e.g. flat_down=1: every point, single steps between them)")
    ap.add_argument("--branches", nargs="*", default=None, help="default: every branch with a stored state")
    ap.add_argument("--out", default="out/wall_reverify")
    ap.add_argument("--max-hours", type=float, default=1.0)
    ap.add_argument("--states", nargs="*", default=[], help="memo folders of the runs that traced the studies "
                    "(their corrector states: a stored point is re-shot from its own state)")
    ap.add_argument("--replay", action="store_true")
    ap.add_argument("--commit", action="store_true")
    a = ap.parse_args(argv)
    argv = sys.argv[1:] if argv is None else list(argv)
    STATES.extend(memo_states(a.states))
    say(f"{len(STATES)} memo states from {a.states}")
    fp = store.fingerprint(*wall.SOLVER_MODULES)
    opts = OrbitOptions(max_newton=12, max_flow_maps=1500)
    budget = Budget(max_seconds=a.max_hours * 3600, unit="re-shot points").start()
    for N in a.links:
        study = wall.load_study(N)
        memo = store.Memo(Path(a.out) / f"N{N}", fp)
        say(f"N = {N}: study by {study['provenance']['solver_fingerprint']}, now {fp}")
        res = {}
        try:
            for name, b in study["branches"].items():
                if a.branches is not None and name not in a.branches:
                    continue
                every = dict((kv.split("=")[0], int(kv.split("=")[1])) for kv in a.every_branch).get(name, a.every)
                r = reverify_branch(N, name, b, every, memo, opts, budget, a.replay)
                if r is not None:
                    res[name] = r
            if study.get("controls") and (a.branches is None or "controls" in a.branches):
                res["controls"] = {"points": reverify_controls(N, study, memo, opts, budget, a.replay)}
        except BudgetExceeded as exc:
            say(f"budget: {exc}")
        summ = summarise(res)
        summ["study_fingerprint"] = study["provenance"]["solver_fingerprint"]
        summ["fingerprint"] = fp
        say(f"N = {N}: {summ['reproduced']}/{summ['points']} reproduced; max dP'/P' {summ['max_dP_rel']}, "
            f"max dmu {summ['max_dmu']}, max dx {summ['max_dx_rel']} ({summ['states_compared']} states); "
            f"moved {summ['moved']}; refined {summ['refined']}")
        Path(a.out).mkdir(parents=True, exist_ok=True)
        store.write_json(Path(a.out) / f"reverify_N{N}.json", {"summary": summ, "points": res}, indent=1)
        if a.commit:
            commit(N, res, summ, fp, argv)


if __name__ == "__main__":
    main()
