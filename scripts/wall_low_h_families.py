"""The two stable orbits at h ~ 0.06 of the 64-link wall scene: which branch each is, and where each ends
or changes stability below 0.06 (issue 10 (d)).

    PYTHONPATH=$PWD python3 scripts/wall_low_h_families.py [--down-state MEMO.json] [--h-low 0.004]
        [--out out/wall_low_h_families] [--max-hours 0.6] [--replay] [--commit]

Two families, each followed by natural steps in h at M = 2068 (the down branch's steps) with
:func:`wavefamily.orbits.shoot` (secant predictor in (x, T) from the two previous points; the undeflated
Arnoldi multipliers, trivial multiplier checked to 1e-6):

* ``A`` (the out-of-plane branch ``down``): from the state of the committed ``down`` point at
  h = 0.0608803 (``--down-state``: the memo record of the run that traced it, a ``correct`` solve of the
  continuation core whose ``x`` is the flow-map state; re-shot at that h first, which must give the
  committed P' and multipliers), first up to the committed point at 0.0871031 (continuity with the branch),
  then down to ``--h-low``.
* ``B`` (the flat branch ``flat_down``): from the committed state of its last stable point (h = 0.0546403,
  M = 1098), restarted at M = 2068 (``ChainSystem.start_vector``), first up to 0.0915 (the committed flat
  point, at M = 1098: P' to the step's O(dt^2)), then down to ``--h-low``; its multipliers are compared with
  the committed ``down_scan`` points (natural steps from the down branch's end at h = 0.02).

Every point records P', the six leading non-trivial multipliers, the flatness, the state's distance to the
wall plane (the beads' rms and max |x|, x the wall normal) and, where both families have a point at the same
h, the distance between the two states.  A change of stability between consecutive points is located by
bisection in h (each evaluation one shot from the nearer point) to 1e-5.  Every shot is a memo in OUT/N64/
(a kill loses at most the point in progress).  With --commit the families go to the committed study as
branches ``low_h_down`` and ``low_h_flat`` with the comparison under ``summary["low_h_families"]``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from wavefamily import store
from wavefamily._validate import Budget, BudgetExceeded
from wavefamily.orbits import wall
from wavefamily.orbits.chain import ChainSystem
from wavefamily.orbits.core import OrbitOptions, shoot

T0 = time.perf_counter()
LINKS = 64
M = 2068
LOCATE_TOL = 1e-5


def say(msg):
    print(f"[{time.perf_counter() - T0:7.0f} s] {msg}", file=sys.stderr, flush=True)


def system(h, steps=M):
    return ChainSystem(wall.wall_scene(LINKS, h), steps, kernel="auto")


def wall_distance(sysk, x):
    r = np.asarray(sysk.physical(np.asarray(x, float)), float)
    return float(np.sqrt(np.mean(r[:, 0] ** 2))), float(np.max(np.abs(r[:, 0])))


def shot(memo, budget, fam, h, x0, T0_, opts, replay):
    key = {"what": "low_h_family", "family": fam, "links": LINKS, "h": round(float(h), 12), "steps": M,
           "x": wall._digest(x0), "T": float(T0_)}
    if replay and not memo.path(key).exists():
        raise BudgetExceeded("replay (stored results only)", 0, 1)
    budget.tick(note=f"{fam} h = {h}")

    def fn():
        sysk = system(h)
        om = sysk.model.omega0
        o = shoot(sysk, np.asarray(x0, float), float(T0_), options=opts, raise_on_failure=False,
                  info={"omega0": om})
        rec = wall.point_record(h, o, om)
        rec["x_rms"], rec["x_max"] = wall_distance(sysk, o.vector)
        return rec
    return memo(key, fn)


def phase_distance(h, xa, xb, T, chunks=200):
    """min over the phase t of |r(phi^t(x_a)) - r(x_b)| / |r(x_b)| (the beads' positions): the distance of x_b
    from the closed orbit through x_a, independent of where the phase condition put either state (two points
    of one orbit: ~0; two orbits: > 0).  One period in ``chunks`` pieces (the same dt = T / M as the flow map),
    then single steps around the nearest chunk, and the minimum of the parabola through the three smallest
    squared distances (d^2 is quadratic in t near its minimum: the step's sampling does not limit it)."""
    per = max(1, M // chunks)
    sysc, sys1 = system(h, per), system(h, 1)
    rb = np.asarray(sysc.physical(np.asarray(xb, float)), float)
    nb = np.linalg.norm(rb)
    x = np.asarray(xa, float)
    states, d = [], []
    for _ in range(int(math.ceil(M / per)) + 1):
        states.append(x)
        d.append(float(np.linalg.norm(np.asarray(sysc.physical(x), float) - rb) / nb))
        x = sysc.flow(x, T * per / M)
    k = int(np.argmin(d))
    x = states[max(k - 1, 0)]
    fine = []
    for _ in range(2 * per + 1):
        fine.append(float(np.linalg.norm(np.asarray(sys1.physical(x), float) - rb) / nb))
        x = sys1.flow(x, T / M)
    j = int(np.clip(np.argmin(fine), 1, len(fine) - 2))
    y = np.array(fine[j - 1:j + 2]) ** 2
    c2 = 0.5 * (y[0] - 2 * y[1] + y[2])
    c1 = 0.5 * (y[2] - y[0])
    ymin = y[1] - c1 * c1 / (4 * c2) if c2 > 0 else y[1]
    return float(math.sqrt(max(ymin, 0.0)))


def ok(rec):
    return rec["status"] in ("converged", "trivial_multiplier_off") and rec["residual"] <= 1e-8


def g_stab(rec):
    """max |mu| - 1 over the non-trivial multipliers (< 0 stable)."""
    return max(abs(complex(*m)) for m in rec["mu"]) - 1.0 if rec["mu"] else math.nan


def walk(memo, budget, fam, x, T, h0, hs, opts, replay, log):
    """Natural steps from (x, T) at h0 through hs (in order); secant predictor.  Returns the records."""
    pts = [(h0, np.asarray(x, float), float(T))]
    out = []
    for h in hs:
        if len(pts) >= 2:
            (h1, x1, T1), (h2, x2, T2) = pts[-2], pts[-1]
            f = (h - h2) / (h2 - h1)
            xg, Tg = x2 + f * (x2 - x1), T2 + f * (T2 - T1)
        else:
            xg, Tg = pts[-1][1], pts[-1][2]
        rec = shot(memo, budget, fam, h, xg, Tg, opts, replay)
        log(fam, rec)
        if not ok(rec):
            # retry from the last point itself (no extrapolation), then stop
            rec = shot(memo, budget, fam, h, pts[-1][1], pts[-1][2], opts, replay)
            log(fam, rec)
            if not ok(rec):
                say(f"  {fam}: no orbit at h = {h} from h = {pts[-1][0]}: {rec['status']} -- stop")
                break
        out.append(rec)
        pts.append((h, np.asarray(rec["vector"], float), rec["T"]))
    return out


def locate(memo, budget, fam, a, b, opts, replay, log):
    """Bisection on g = max|mu| - 1 between records a and b (opposite signs) to LOCATE_TOL in h."""
    n = 0
    while abs(b["h"] - a["h"]) > 2 * LOCATE_TOL and n < 20:
        h = 0.5 * (a["h"] + b["h"])
        near = a if abs(a["h"] - h) <= abs(b["h"] - h) else b
        rec = shot(memo, budget, fam, h, near["vector"], near["T"], opts, replay)
        log(fam, rec)
        n += 1
        if not ok(rec):
            break
        if g_stab(rec) * g_stab(a) > 0:
            a = rec
        else:
            b = rec
    kinds = wall.crossings(np.array([complex(*m) for m in a["mu"]]), np.array([complex(*m) for m in b["mu"]]))
    # a bracket whose ends' distances to the wall plane differ by more than 10x is not a crossing on one family:
    # the shot from the nearer end landed on another orbit (the planar one, x = 0): a "jump" (as wall.jump_ratio)
    xr = max(a["x_rms"], b["x_rms"]) / max(min(a["x_rms"], b["x_rms"]), 1e-300)
    kind = "jump" if xr > 10 else (kinds[0] if kinds else "none")
    return {"kind": kind, "x_rms_ratio": xr, "h": 0.5 * (a["h"] + b["h"]), "error": 0.5 * abs(b["h"] - a["h"]),
            "bracket": sorted([a["h"], b["h"]]), "multiplier": [float(np.real(complex(*b["mu"][0]))),
                                                                float(np.imag(complex(*b["mu"][0])))],
            "P": b["P"], "located": kind != "jump" and 0.5 * abs(b["h"] - a["h"]) <= LOCATE_TOL,
            "method": "bisection on max|mu| - 1" + (f"; the bracket's ends differ in x_rms by {xr:.3g}x: the corrector "
                                                      "passed onto another orbit (not a bifurcation)" if kind == "jump"
                                                      else ""),
            "branch": "",
            "mu_a": a["mu"][:4], "mu_b": b["mu"][:4], "evaluations": n}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--down-state", default="/tmp/walls/study/N64/memo/memo-d0480edafed54040.json")
    ap.add_argument("--h-low", type=float, default=0.004)
    ap.add_argument("--out", default="out/wall_low_h_families")
    ap.add_argument("--max-hours", type=float, default=0.6)
    ap.add_argument("--replay", action="store_true")
    ap.add_argument("--commit", action="store_true")
    a = ap.parse_args(argv)
    study = wall.load_study(LINKS)
    fp = store.fingerprint(*wall.SOLVER_MODULES)
    memo = store.Memo(Path(a.out) / f"N{LINKS}", fp)
    budget = Budget(max_seconds=a.max_hours * 3600, unit="shots").start()
    opts = OrbitOptions(max_newton=12, n_multipliers=8, max_flow_maps=1500)
    down = study["branches"]["down"]["points"]
    pA = next(q for q in down if abs(q["h"] - 0.0608803) < 1e-6)
    pA_up = next(q for q in down if abs(q["h"] - 0.0871031) < 1e-6)
    fd = study["branches"]["flat_down"]
    pB = fd["points"][fd["last_stable_index"]]
    pB_up = next(q for q in fd["points"] if abs(q["h"] - 0.0915) < 1e-3)
    scan = study["branches"]["down_scan"]["points"]

    def log(fam, r):
        say(f"  {fam} h = {r['h']:.7f}: {r['status']} res {r['residual']:.1e} triv {r['trivial_error']:.1e} "
            f"P' {r['P']:.9f} x_rms {r.get('x_rms', math.nan):.2e} x_max {r.get('x_max', math.nan):.2e} flat "
            f"{r['flatness']:.2e} mu " + ", ".join(f"{complex(*q):.5f}" for q in r["mu"][:4]))

    rec = json.load(open(a.down_state))
    if abs(rec["value"]["lam"] - pA["h"]) > 1e-9:
        raise SystemExit(f"{a.down_state}: h = {rec['value']['lam']}, not the down point's {pA['h']}")
    xA = np.asarray(rec["value"]["x"], float)
    sB = system(pB["h"], 1098)
    xB = system(pB["h"]).start_vector(sB.physical(np.asarray(fd["last_stable_vector"], float)), pB["T"] / M)
    res = {"A": [], "B": []}
    try:
        a0 = shot(memo, budget, "A", pA["h"], xA, pA["T"], opts, a.replay)
        log("A", a0)
        b0 = shot(memo, budget, "B", pB["h"], xB, pB["T"], opts, a.replay)
        log("B", b0)
        res["A"].append(a0)
        res["B"].append(b0)
        upA = walk(memo, budget, "A", a0["vector"], a0["T"], a0["h"], [0.07, pA_up["h"]], opts, a.replay, log)
        upB = walk(memo, budget, "B", b0["vector"], b0["T"], b0["h"], [0.07, pB_up["h"]], opts, a.replay, log)
        res["A"] += upA
        res["B"] += upB
        grid = [h for h in (0.05, 0.04, 0.03, 0.025, 0.02, 0.015, 0.01, 0.007, 0.004) if h >= a.h_low - 1e-12]
        # the common grid (B first down to 0.05 so both families are compared at 0.05 .. h_low)
        res["A"] += walk(memo, budget, "A", a0["vector"], a0["T"], a0["h"], [0.055] + grid, opts, a.replay, log)
        res["B"] += walk(memo, budget, "B", b0["vector"], b0["T"], b0["h"], grid, opts, a.replay, log)
    except BudgetExceeded as exc:
        say(f"budget: {exc}")
    # stability changes along each family (sorted by h) -> located by bisection
    locs = {}
    for fam in ("A", "B"):
        pts = sorted([r for r in res[fam] if ok(r)], key=lambda r: r["h"])
        for r1, r2 in zip(pts, pts[1:]):
            if g_stab(r1) * g_stab(r2) < 0:
                try:
                    locs.setdefault(fam, []).append(locate(memo, budget, fam, r1, r2, opts, a.replay, log))
                except BudgetExceeded as exc:
                    say(f"budget while locating: {exc}")
    # comparisons
    cmp = []
    byh = {fam: {round(r["h"], 9): r for r in res[fam] if ok(r)} for fam in res}
    for h in sorted(set(byh["A"]) & set(byh["B"])):
        ra, rb = byh["A"][h], byh["B"][h]
        dx = float(np.linalg.norm(np.asarray(ra["vector"]) - np.asarray(rb["vector"])) / np.linalg.norm(ra["vector"]))
        mua, mub = complex(*ra["mu"][0]), complex(*rb["mu"][0])
        dphase = phase_distance(h, ra["vector"], rb["vector"], ra["T"]) if ra["x_rms"] > 1e-5 else None
        # the method's check: a point of A's own orbit 777 steps on (not on the chunk grid) must come out at ~0
        dself = (phase_distance(h, ra["vector"], system(h, 777).flow(np.asarray(ra["vector"], float), ra["T"] * 777 / M),
                                ra["T"]) if ra["x_rms"] > 1e-5 and h in (0.05, 0.02) else None)
        cmp.append({"h": h, "P_A": ra["P"], "P_B": rb["P"], "dx_rel": dx, "orbit_distance": dphase,
                    "self_distance_check": dself, "mu_A": ra["mu"][:4], "mu_B": rb["mu"][:4],
                    "x_rms_A": ra["x_rms"], "x_rms_B": rb["x_rms"], "dmu_lead": abs(mua - mub)})
        say(f"h = {h}: |x_A - x_B|/|x| {dx:.2e}, orbit distance {dphase}, self {dself}, P' {ra['P']:.9f} / "
            f"{rb['P']:.9f}, lead mu {mua:.5f} / {mub:.5f}, "
            f"x_rms {ra['x_rms']:.2e} / {rb['x_rms']:.2e}")
    scan_cmp = []
    for r in res["B"]:
        q = min(scan, key=lambda s: abs(s["h"] - r["h"]))
        if abs(q["h"] - r["h"]) < 1e-9:
            scan_cmp.append({"h": r["h"], "P_B": r["P"], "P_scan": q["P"], "mu_B": r["mu"][:2], "mu_scan": q["mu"][:2],
                             "dmu": min(abs(complex(*r["mu"][0]) - complex(*m)) for m in q["mu"][:2])})
    for r in res["A"]:
        q = min(scan, key=lambda s: abs(s["h"] - r["h"]))
        if abs(q["h"] - r["h"]) < 1e-9:
            scan_cmp.append({"h": r["h"], "family": "A", "P_A": r["P"], "P_scan": q["P"], "mu_A": r["mu"][:2],
                             "mu_scan": q["mu"][:2],
                             "dmu": min(abs(complex(*r["mu"][0]) - complex(*m)) for m in q["mu"][:2])})
    checks = {"A_start_vs_committed": {"dP_rel": abs(res["A"][0]["P"] - pA["P"]) / pA["P"] if res["A"] else None,
                                       "mu": res["A"][0]["mu"][:2] if res["A"] else None, "mu_committed": pA["mu"][:2]},
              "A_at_0.0871_vs_committed": next(({"dP_rel": abs(r["P"] - pA_up["P"]) / pA_up["P"], "mu": r["mu"][:2],
                                                "mu_committed": pA_up["mu"][:2]} for r in res["A"]
                                               if abs(r["h"] - pA_up["h"]) < 1e-12), None),
              "B_at_0.0915_vs_committed_M1098": next(({"dP_rel": abs(r["P"] - pB_up["P"]) / pB_up["P"],
                                                      "mu": r["mu"][:2], "mu_committed": pB_up["mu"][:2]}
                                                     for r in res["B"] if abs(r["h"] - pB_up["h"]) < 1e-12), None)}
    say(json.dumps({"checks": checks, "locations": locs}, default=str)[:3000])
    say("down_scan against the families: " + json.dumps(scan_cmp, default=str)[:3000])
    strip = lambda r: {k: v for k, v in r.items() if k != "vector"}  # noqa: E731
    out = {"fingerprint": fp, "families": {f: [strip(r) for r in v] for f, v in res.items()}, "comparison": cmp,
           "down_scan": scan_cmp, "checks": checks, "locations": locs,
           "start_A": {"memo": a.down_state, "h": pA["h"], "steps": M},
           "start_B": {"branch": "flat_down", "h": pB["h"], "steps": 1098, "restarted_at": M}}
    Path(a.out).mkdir(parents=True, exist_ok=True)
    store.write_json(Path(a.out) / f"families_N{LINKS}.json", out, indent=1)
    if a.commit:
        path = Path(wall.__file__).parent / wall.STUDY_FILE.format(links=LINKS)
        committed = store.read_json(path)
        s = dict(committed["summary"])
        br = dict(s["branches"])
        keys = ("h", "P", "T", "steps", "stability", "mu", "trivial_error", "residual", "status", "flatness",
                "x_rms", "x_max")

        def pt(r):
            q = {k: r[k] for k in keys}
            q["max_mu"] = max(abs(complex(*m)) for m in r["mu"]) if r["mu"] else 0.0
            return q
        for fam, name, what in (("A", "low_h_down", "the out-of-plane branch 'down' below h = 0.0609"),
                                ("B", "low_h_flat", "the flat branch 'flat_down' below h = 0.0546")):
            pts = sorted([r for r in res[fam] if ok(r)], key=lambda r: -r["h"])
            br[name] = {"status": "points", "message": f"{what} by natural steps at M = {M} "
                        "(scripts/wall_low_h_families.py)", "points": [pt(r) for r in pts], "transitions": [
                            {**loc, "branch": name} for loc in locs.get(fam, [])],
                        "end": None, "last_vector": pts[-1]["vector"] if pts else None}
        s["branches"] = br
        s["low_h_families"] = {k: v for k, v in out.items() if k != "families"}
        store.write_json(path, {**{k: v for k, v in committed.items() if k not in ("summary", "checksum")},
                                "summary": s, "made_by": committed.get("made_by", "")
                                + "; scripts/wall_low_h_families.py " + " ".join(sys.argv[1:])}, indent=1)
        say(f"committed {path}")


if __name__ == "__main__":
    main()
