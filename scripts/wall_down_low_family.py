"""Whether the 128-link ``down_low`` trace stays on the out-of-plane family below h = 0.06 (issue 10, end 2).

    PYTHONPATH=$PWD python3 scripts/wall_down_low_family.py [--down-memo DIR] [--out out/wall_down_low_family]
        [--max-hours 0.4] [--replay] [--commit]

At 64 links two distinct stable orbits coexist below h ~ 0.09 (the out-of-plane family A and the flat family B,
docs/orbits.md, scripts/wall_low_h_families.py), and a pseudo-arclength trace can pass from one to the other
without a bifurcation.  The same evidence at 128 links (M = 2068, the ``down_low`` trace's steps):

* ``A`` (the out-of-plane family): the ``down_low`` corrector state at h = 0.06897 (the last point above 0.06,
  read from the memo folder of the run that traced it, ``--down-memo``; re-shot there: P' must be the committed
  one), followed by **natural steps** (:func:`wavefamily.orbits.shoot` with the secant predictor, the walk of
  scripts/wall_low_h_families.py) to the h of ``down_low``'s points below 0.06 (0.05213, 0.03519, 0.02);
* ``B`` (the flat family): the committed 128-link ``flat_down`` branch's last stable state (the flat branch
  traced below h = 0.30 by scripts/wall_flat_down.py --links 128 --from-straight 0.30; M = 1039), restarted at
  M = 2068 (``ChainSystem.start_vector``), followed by natural steps to the same h.

At each of those h the ``down_low`` trace's own state (its corrector solve in ``--down-memo``) is compared with
A and with B by the distance **minimised over the phase** (``phase_distance`` of wall_low_h_families: min over
t of |r(phi^t(x_1)) - r(x_2)| / |r(x_2)|, so the phase condition's choice of the states does not enter; two
points of one orbit give ~0) and by the beads' rms distance from the wall plane x_rms (x_rms / h^2 per family).
The trace is on A at h when d(down_low, A) << d(A, B) and on B when d(down_low, B) << d(A, B).

Every shot is a memo (wavefamily.store) in OUT/N128/ (a kill loses at most the shot in progress; rerun to resume,
--replay to rebuild from the memos only).  Writes OUT/down_low_family_N128.json; with --commit the verdicts go to
the committed study as ``summary["down_low_family"]`` (provenance: this command, the solver fingerprint).
"""

from __future__ import annotations

import argparse
import glob
import json
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import wall_low_h_families as fam  # noqa: E402  (the walk, the shot memo, the phase distance: one mechanism)

from wavefamily import store  # noqa: E402
from wavefamily._validate import Budget, BudgetExceeded  # noqa: E402
from wavefamily.orbits import wall  # noqa: E402
from wavefamily.orbits.core import OrbitOptions  # noqa: E402

LINKS = 128
M = 2068
H_ABOVE = 0.0689652440687517  # the down_low point above 0.06 whose state starts A
SAME = 0.1
INTERMEDIATE = (0.06, 0.045, 0.0275)  # natural-step points between the trace's h (steps <= 0.01, as at 64 links)  # d(down_low, X) / d(A, B) below this: the trace is on family X


def memo_states(folder) -> dict:
    """{h: (x, T_shoot)} of the continuation core's corrector solves stored in ``folder`` (the down_low run)."""
    out = {}
    for f in sorted(glob.glob(str(Path(folder) / "memo-*.json"))):
        rec = store.read_json(f)  # sealed: verified on read (None if damaged)
        v = rec.get("value") if rec else None
        if isinstance(v, dict) and v.get("ok") and "x" in v and v.get("lam") is not None:
            out[float(v["lam"])] = (np.asarray(v["x"], float), float(v["T"]))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--down-memo", default="/work/scratch/walls_out_0.7.0/wall_extend/N128/memo")
    ap.add_argument("--out", default="out/wall_down_low_family")
    ap.add_argument("--max-hours", type=float, default=0.4)
    ap.add_argument("--replay", action="store_true")
    ap.add_argument("--commit", action="store_true")
    a = ap.parse_args(argv)
    fam.LINKS, fam.M = LINKS, M  # the helpers of wall_low_h_families at 128 links, the down_low steps
    say = fam.say
    study = wall.load_study(LINKS)
    dl = study["branches"]["down_low"]
    if any(q["steps"] != M for q in dl["points"]):
        raise SystemExit("down_low is not at M = 2068 throughout")
    fd = study["branches"].get("flat_down")
    if not fd or fd.get("last_stable_index") is None:
        raise SystemExit("no 128-link flat_down branch with a stable point (scripts/wall_flat_down.py --links 128)")
    states = memo_states(a.down_memo)
    low = [q for q in dl["points"] if q["h"] < 0.06]
    hs = [q["h"] for q in sorted(low, key=lambda q: -q["h"])]
    for h in hs + [H_ABOVE]:
        if not any(abs(k - h) < 1e-12 for k in states):
            raise SystemExit(f"{a.down_memo}: no corrector state at h = {h}")
    st = lambda h: next(v for k, v in states.items() if abs(k - h) < 1e-12)  # noqa: E731
    memo = store.Memo(Path(a.out) / f"N{LINKS}", store.fingerprint(*wall.SOLVER_MODULES))
    budget = Budget(max_seconds=a.max_hours * 3600, unit="shots").start()
    opts = OrbitOptions(max_newton=12, n_multipliers=8, max_flow_maps=1500)

    def log(f, r):
        say(f"  {f} h = {r['h']:.7f}: {r['status']} res {r['residual']:.1e} triv {r['trivial_error']:.1e} "
            f"P' {r['P']:.10f} x_rms {r.get('x_rms', math.nan):.3e} mu "
            + ", ".join(f"{complex(*q):.5f}" for q in r["mu"][:3]))

    res = {"A": [], "B": [], "down_low": []}
    pB = fd["points"][fd["last_stable_index"]]
    try:
        xa, Ta = st(H_ABOVE)
        a0 = fam.shot(memo, budget, "A", H_ABOVE, xa, Ta, opts, a.replay)
        log("A", a0)
        # natural steps of <= 0.01 in h (as at 64 links), through the trace's h
        gridA = sorted(set(hs) | {h for h in INTERMEDIATE if h < H_ABOVE}, reverse=True)
        res["A"] = [a0] + fam.walk(memo, budget, "A", a0["vector"], a0["T"], H_ABOVE, gridA, opts, a.replay, log)
        sB = fam.system(pB["h"], pB["steps"])
        xb = fam.system(pB["h"]).start_vector(sB.physical(np.asarray(fd["last_stable_vector"], float)), pB["T"] / M)
        b0 = fam.shot(memo, budget, "B", pB["h"], xb, pB["T"], opts, a.replay)
        log("B", b0)
        # from the flat branch's lowest stable point outward (up from h = 0.02 at 128 links) through the trace's h
        gridB = [h for h in sorted(set(hs) | set(INTERMEDIATE), key=lambda h: abs(h - pB["h"]))
                 if abs(h - pB["h"]) > 1e-9 and (h - pB["h"]) * (max(hs) - pB["h"]) > 0 and min(hs) <= h <= max(hs)]
        hB = gridB
        res["B"] = [b0] + fam.walk(memo, budget, "B", b0["vector"], b0["T"], pB["h"], hB, opts, a.replay, log)
        for h in hs:  # the trace's own states, shot again at their h (their x_rms; P' must be the committed)
            x, T = st(h)
            r = fam.shot(memo, budget, "down_low", h, x, T, opts, a.replay)
            log("down_low", r)
            res["down_low"].append(r)
    except BudgetExceeded as exc:
        say(f"budget: {exc}")
    byh = {f: {round(r["h"], 9): r for r in v if fam.ok(r)} for f, v in res.items()}
    cmp = []
    for h in hs:
        k = round(h, 9)
        rd, ra, rb = byh["down_low"].get(k), byh["A"].get(k), byh["B"].get(k)
        if rd is None or ra is None:
            continue
        q = next(q for q in dl["points"] if abs(q["h"] - h) < 1e-12)
        d_dA = fam.phase_distance(h, ra["vector"], rd["vector"], ra["T"])
        d_dB = fam.phase_distance(h, rb["vector"], rd["vector"], rb["T"]) if rb else None
        d_AB = fam.phase_distance(h, ra["vector"], rb["vector"], ra["T"]) if rb else None
        on = (None if d_AB is None else "A" if d_dA < SAME * d_AB else "B" if d_dB < SAME * d_AB else "neither")
        row = {"h": h, "P_down_low": rd["P"], "P_committed": q["P"], "P_A": ra["P"], "P_B": rb["P"] if rb else None,
               "d_down_low_A": d_dA, "d_down_low_B": d_dB, "d_A_B": d_AB, "on_family": on,
               "x_rms": {"down_low": rd["x_rms"], "A": ra["x_rms"], "B": rb["x_rms"] if rb else None},
               "x_rms_over_h2": {"down_low": rd["x_rms"] / h ** 2, "A": ra["x_rms"] / h ** 2,
                                 "B": rb["x_rms"] / h ** 2 if rb else None},
               "mu": {"down_low": rd["mu"][:2], "A": ra["mu"][:2], "B": rb["mu"][:2] if rb else None}}
        cmp.append(row)
        say(f"h = {h:.6f}: d(down_low, A) {d_dA:.2e}, d(down_low, B) {d_dB}, d(A, B) {d_AB}: on {on}; "
            f"x_rms/h^2 {row['x_rms_over_h2']}")
    verdict = ("not established (no comparison)" if not cmp else
               "A: the out-of-plane family at every h below 0.06" if all(r["on_family"] == "A" for r in cmp) else
               "B: the flat family at h = " + ", ".join(f"{r['h']:.5f}" for r in cmp if r["on_family"] == "B")
               if any(r["on_family"] == "B" for r in cmp) else
               "mixed: " + ", ".join(f"{r['h']:.5f}: {r['on_family']}" for r in cmp))
    say(f"verdict: {verdict}")
    strip = lambda r: {k: v for k, v in r.items() if k != "vector"}  # noqa: E731
    out = {"fingerprint": memo.fingerprint, "links": LINKS, "steps": M, "comparison": cmp, "verdict": verdict,
           "same_ratio": SAME, "start_A": {"memo": a.down_memo, "h": H_ABOVE},
           "start_B": {"branch": "flat_down", "h": pB["h"], "steps": pB["steps"], "restarted_at": M},
           "families": {f: [strip(r) for r in v] for f, v in res.items()}}
    Path(a.out).mkdir(parents=True, exist_ok=True)
    store.write_json(Path(a.out) / f"down_low_family_N{LINKS}.json", out, indent=1)
    if a.commit and cmp:
        path = Path(wall.__file__).parent / wall.STUDY_FILE.format(links=LINKS)
        committed = store.read_json(path)
        s = dict(committed["summary"])
        s["down_low_family"] = {**{k: v for k, v in out.items() if k != "families"},
                                "made_by": "scripts/wall_down_low_family.py " + " ".join(sys.argv[1:]),
                                "created": store.utc_now()}
        off = [r for r in cmp if r["on_family"] != "A"]  # a point of another orbit leaves the branch (as wall_low_h.py)
        if off:
            b = dict(s["branches"]["down_low"])
            keep, moved = [], list(b.get("removed_points", []))
            for i, q in enumerate(b["points"]):
                r = next((r for r in off if abs(r["h"] - q["h"]) < 1e-12), None)
                if r is None:
                    keep.append(q)
                else:
                    moved.append({"index": i, "point": q, "why": f"on family {r['on_family']} (not the out-of-plane "
                                  f"family A): d(down_low, A) = {r['d_down_low_A']:.3g}, d(down_low, B) = "
                                  f"{r['d_down_low_B']}, d(A, B) = {r['d_A_B']} (scripts/wall_down_low_family.py)"})
            s["branches"] = {**s["branches"], "down_low": dict(b, points=keep, removed_points=moved)}
        store.write_json(path, {**{k: v for k, v in committed.items() if k not in ("summary", "checksum")},
                                "summary": s, "made_by": committed.get("made_by", "")
                                + "; scripts/wall_down_low_family.py " + " ".join(sys.argv[1:])}, indent=1)
        say(f"committed {path}")


if __name__ == "__main__":
    main()
