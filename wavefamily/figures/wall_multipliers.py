"""The wall transitions as bifurcations: the leading Floquet multipliers of the wall scene's
periodic orbits in the complex plane along each branch (unit circle drawn), and the located
transitions beside the paper's h ~ 0.385 and 0.425 and the time-stepping sweeps' brackets.

Branches (:mod:`wavefamily.orbits.wall`): the flat wave continued up from h = 0.35, the
out-of-plane (flattened helix) orbit continued up and down from the straight start near 0.40,
Eq. microtubule with Eq. wallforce, SBDF2 dt = 0.02 refined where the trivial multiplier is off
by more than 1e-6.  Both levels: the committed studies (``wavefamily/orbits/wall_study_N64.json`` and
``_N128.json``, written by ``scripts/wall_bifurcations.py --commit``, sealed and verified on read) --
no orbit is computed; with ``source="compute"`` the study is recomputed through this figure's memos.
"""

from __future__ import annotations

import math

import numpy as np

from wavefamily.figures._framework import Comparison, FigureData

NAME = "wall_multipliers"
PAPER_LABEL = None
TITLE = "Floquet multipliers of the wall scene's orbits along h: the transitions as bifurcations"

BRANCH_IDS = {"flat": 0, "up": 1, "down": 2, "up_unstable": 3, "flat_unstable": 4,
              "down_unstable": 5,  # *_unstable: beyond a fold
              "planar_wall": 6,  # the orbit in the wall plane x = 0 (scripts/wall_low_h.py)
              "down_scan": 7,  # the down branch near h = 0.03 by natural steps (scripts/wall_low_h.py)
              "flat_down": 8, "flat_down_unstable": 9,  # the flat branch below 0.38 (scripts/wall_flat_down.py)
              "low_h_down": 10, "low_h_flat": 11,  # both below h ~ 0.06 (scripts/wall_low_h_families.py)
              "down_low": 12, "down_low_unstable": 13}  # 128 links: down below 0.334 (wall_branch_extend.py --as-part)
KIND_IDS = {"fold": 0, "branch_point": 1, "period_doubling": 2, "torus": 3, "none": 4,
            "jump": 5}  # jump: a discontinuity of a test function (wall.jump_ratio), not a bifurcation
H_TOL = 0.01  # "h ~ 0.385": the paper's h read as +- 0.01 (as in Fig. WallPeriodVSh), on top of our error

#: the paper's transitions (sweep up): verdict key, h, which end of which branch it is
TRANSITIONS = (("flat_to_helix", 0.385, "flat", "the flat wave's end or loss of stability (sweep up)"),
               ("helix_to_flat", 0.425, "up", "the out-of-plane orbit's upper end (sweep up)"))

#: the time-stepping sweeps' brackets (h up then down, each run from the previous state): 128 links,
#: SBDF2 dt 0.02, steps 0.005 (Fig. WallPeriodVSh full level, paper_figures/full/REPORT.md and
#: erratum 13): up: flat -> helix in (0.380, 0.385), helix -> nearly flat in (0.405, 0.410); down:
#: the helix persists to 0.35.  64 links, quick level (dt 0.05, h in {0.3, 0.38, 0.42, 0.5}):
#: (0.30, 0.38) and (0.38, 0.42) (paper_figures/data/wall_period_vs_h.json).
SWEEP_BRACKETS = {128: {"flat_to_helix": (0.380, 0.385), "helix_to_flat": (0.405, 0.410)},
                  64: {"flat_to_helix": (0.30, 0.38), "helix_to_flat": (0.38, 0.42)}}


def verdicts(num: dict) -> dict:
    """``num[f"{key}_{N}"]`` = [h, error] of the located transition (or None: not found) for each
    key of TRANSITIONS and each chain size N in ``num["links"]``.  Verdicts:
    ``{key}_{N}``: |h - paper| <= error + H_TOL; ``{key}_{N}_in_sweep``: h within the sweep's bracket
    at N links (SWEEP_BRACKETS), widened by the error."""
    v = {}
    for N in num["links"]:
        for key, target, _, _ in TRANSITIONS:
            b = num.get(f"{key}_{N}")
            v[f"{key}_{N}"] = b is not None and bool(abs(b[0] - target) <= b[1] + H_TOL)
            br = SWEEP_BRACKETS.get(int(N), {}).get(key)
            if br is not None:
                v[f"{key}_{N}_in_sweep"] = b is not None and bool(br[0] - b[1] <= b[0] <= br[1] + b[1])
    return v


def params(level: str) -> dict:
    if level == "quick":  # the committed studies (a chain size without one is left out)
        return {"links": [64, 128], "source": "committed"}
    # the study takes hours at 64 links and more at 128 on this machine: the figure reads the committed
    # studies at both levels (with their solver fingerprints checked, see meta["provenance"]); the study
    # itself runs in scripts/wall_bifurcations.py (resumable) or with source="compute" in params
    return {"links": [64, 128], "source": "committed", "dh": 0.01, "dh_min": 1.5e-5}


def studies(p: dict, ctx) -> dict:
    """{N: study summary} from the committed files (quick) or computed through the shared memos
    ``cache/wall_orbits`` (full; Fig. WallPeriodVSh reads the same)."""
    from wavefamily.orbits import wall

    out = {}
    shared = None if p["source"] == "committed" else ctx.shared("wall_orbits", *wall.SOLVER_MODULES)
    for N in p["links"]:
        if p["source"] == "committed":
            s = wall.load_study(N)
        else:  # memos shared with Fig. WallPeriodVSh (cache/wall_orbits), keyed by the solvers' source
            assert shared is not None
            s = wall.wall_study(N, memo=shared.memo, dh=p["dh"], dh_min=p["dh_min"], progress=ctx.progress)
        if s is not None:
            out[N] = s
    return out


#: branches traced as parts of another (their points belong to that branch's family): the flat branch
#: below its start (scripts/wall_flat_down.py, from the flat control orbit at 0.38) is the flat branch
PART_OF = {"flat_down": "flat", "flat_down_unstable": "flat_unstable", "low_h_flat": "flat", "low_h_down": "down",
           "down_low": "down", "down_low_unstable": "down_unstable"}


def family_points(summary: dict, branch: str) -> list:
    """The points of ``branch`` and of every branch traced as a part of it (:data:`PART_OF`), sorted by h,
    a point traced twice (|dh| <= 1e-9) kept once; per part only the points before the part leaves its
    family: before its first "jump" transition (the corrector passed onto another orbit,
    :func:`wavefamily.orbits.wall.jump_ratio`) and before the first of its ``removed_points`` (a point found
    to be another orbit, e.g. the planar orbit of the wall plane, scripts/wall_low_h.py), in branch order:
    beyond either the points' family is not established."""
    out = []
    for name in (branch,) + tuple(k for k, v in PART_OF.items() if v == branch):
        b = summary["branches"].get(name)
        if not b:
            continue
        pts = list(b.get("points", []))
        if len(pts) >= 2:
            d = 1.0 if pts[-1]["h"] >= pts[0]["h"] else -1.0
            cuts = [t["h"] for t in b.get("transitions", []) if t["kind"] == "jump"]
            cuts += [q.get("point", q)["h"] for q in b.get("removed_points", [])]  # {"index", "point", "why"}
            if cuts:
                cut = min(cuts, key=lambda c: d * c)  # the first in branch order
                pts = [q for q in pts if d * (q["h"] - cut) < 0]
        out.extend(pts)
    out.sort(key=lambda q: q["h"])
    kept: list = []
    for q in out:
        if not kept or abs(q["h"] - kept[-1]["h"]) > 1e-9:
            kept.append(q)
    return kept


def stable_range(points) -> tuple | None:
    """(min h, max h) of the stable points, or None."""
    hs = [q["h"] for q in points if q["stability"] == "stable"]
    return (min(hs), max(hs)) if hs else None


def located(summary: dict, branch: str):
    """The transition ending (or destabilising) ``branch``: its first located transition where the
    branch leaves stability, or its end; None if the branch has neither."""
    b = summary["branches"].get(branch)
    if not b:
        return None
    for t in b["transitions"]:
        if t["kind"] not in ("none", "jump") and math.isfinite(t["h"]):
            return t
    return None


def reverification_note(r: dict, prov: dict | None) -> str:
    """The sentence of the REPORT row for a study's ``reverification`` (scripts/wall_reverify.py): what it
    computed, under which fingerprint, and whether that is the current source's."""
    s = r["summary"]
    cur = prov.get("current_fingerprint") if prov else None
    fmt = lambda x: "-" if x is None else f"{x:.2g}"  # noqa: E731
    return (f"re-verified by scripts/wall_reverify.py at {r['created'][:10]} under solver fingerprint "
            f"{r['fingerprint']}" + (" (the current source)" if r["fingerprint"] == cur else
                                     f" (not the current {cur}: rerun it)")
            + f": {s['reproduced']} of {s['points']} sampled points re-shot to their stated error, max |dP'|/P' "
            f"{fmt(s['max_dP_rel'])}, max |d mu| {fmt(s['max_dmu'])}, max |dx|/|x| {fmt(s['max_dx_rel'])} over "
            f"{s['states_compared']} stored states (each a fixed point of the current flow map to residual <= "
            f"{fmt(s.get('max_residual_own_state'))}), refinement to 2 M tried at {len(s['refined'])} (trivial "
            f"multiplier brought to <= 1e-6 at {sum(1 for q in s['refined'] if q[5] == 'converged')})"
            + (f"; P' moved beyond its error at " + ", ".join(f"{b}[{i}] h = {h:.6g}" for b, i, h, _ in s["moved_P"])
               if s.get("moved_P") else "")
            + (f"; P' and state within their error but the multipliers moved beyond 5e-3 at "
               + ", ".join(f"{b}[{i}] h = {h:.6g} ({d:.2g})" for b, i, h, d in s["moved_mu"])
               + " (the earlier source's deflated Arnoldi)" if s.get("moved_mu") else "")
            + (f"; {len(s['other_orbit'])} walked points reached no stored orbit" if s.get("other_orbit") else "")
            + "; the current values stored, the earlier ones under 'previous'")


def flat_down_end(b: dict) -> str:
    """How a traced part ends, from its stored transitions and points: a fold, a loss of stability (a crossing),
    a jump onto another orbit (:func:`wavefamily.orbits.wall.jump_ratio`) or its interval's end."""
    trs = [t for t in b.get("transitions", []) if t["kind"] != "none"]
    if trs:
        return "; " + ", ".join(f"{t['kind']} at h = {t['h']:.6g} +- {t['error']:.2g}"
                                + (" (the corrector passed onto another orbit, not a bifurcation)"
                                   if t["kind"] == "jump" else "") for t in trs)
    pts = b.get("points", [])
    return f"; no special point down to h = {min(q['h'] for q in pts):.6g}" if pts else ""


def total_error(t: dict) -> float:
    """A located transition's uncertainty: its location error at fixed M plus, where the study
    checked it (``step_check``, :func:`wavefamily.orbits.wall.fold_step_check`), the time step's
    shift of it extrapolated to dt -> 0 (4/3 of the shift at 2 M: SBDF2 is second order)."""
    chk = t.get("step_check")
    return float(t["error"]) + (4.0 / 3.0 * abs(float(chk["shift"])) if chk else 0.0)


def compute(p: dict, ctx) -> FigureData:
    st = studies(p, ctx)
    mul: dict[str, list] = {k: [] for k in ("links", "branch", "h", "re", "im", "stable")}
    pts: dict[str, list] = {k: [] for k in ("links", "branch", "h", "P", "stable", "max_mu", "flatness", "trivial_error")}
    trs: dict[str, list] = {k: [] for k in ("links", "branch", "kind", "h", "error", "P")}
    num = {"links": sorted(st)}
    comps = []
    hyst, bounded, ends = {}, {}, {}
    for N, s in sorted(st.items()):
        for name, b in s["branches"].items():
            for q in b["points"]:
                for re_, im_ in q["mu"]:
                    for col, val in zip(("links", "branch", "h", "re", "im", "stable"),
                                        (N, BRANCH_IDS[name], q["h"], re_, im_, q["stability"] == "stable")):
                        mul[col].append(float(val))
                for col, val in zip(pts, (N, BRANCH_IDS[name], q["h"], q["P"], q["stability"] == "stable",
                                          q["max_mu"], q["flatness"], q["trivial_error"])):
                    pts[col].append(float(val))
            for t in b["transitions"]:
                for col, val in zip(trs, (N, BRANCH_IDS[name], KIND_IDS[t["kind"]], t["h"], t["error"], t["P"])):
                    trs[col].append(float(val))
        for key, target, branch, label in TRANSITIONS:
            t = located(s, branch)
            num[f"{key}_{N}"] = None if t is None else [float(t["h"]), total_error(t)]
        # the hysteresis: where both the flat and the out-of-plane orbit are stable; the whole flat branch
        # (flat with flat_down, family_points) and the out-of-plane one (up with down), each up to where
        # its family is established
        fr = stable_range(family_points(s, "flat"))
        orr = stable_range(family_points(s, "up") + family_points(s, "down"))
        hy = (max(fr[0], orr[0]), min(fr[1], orr[1])) if fr and orr else None
        ends[N] = {"flat": fr, "out_of_plane": orr}
        # bounded by the located ends where the study has them: the out-of-plane branch's lower end
        # (the 'down' branch's transition) and the flat branch's upper end
        lo_t, hi_t = located(s, "down"), located(s, "flat")
        if hy is not None and (lo_t is not None or hi_t is not None):
            hy = (float(lo_t["h"]) if lo_t is not None else hy[0], float(hi_t["h"]) if hi_t is not None else hy[1])
            bounded[N] = (lo_t is not None, hi_t is not None)
        if hy is not None and hy[0] > hy[1]:  # the computed stable ranges do not overlap
            hy = None
            bounded.pop(N, None)
        hyst[N] = hy
    v = verdicts(num)
    for N, s in sorted(st.items()):
        for key, target, branch, label in TRANSITIONS:
            b = num[f"{key}_{N}"]
            t = located(s, branch)
            br = SWEEP_BRACKETS.get(int(N), {}).get(key)
            if b is None:
                comps.append(Comparison(statement=f"h ~ {target}: {label}, periodic orbits, {N} links",
                                        paper=f"h ~ {target}", ours="not located", uncertainty=None,
                                        method=f"branch {branch!r}: {s['branches'].get(branch, {}).get('message')}",
                                        agrees=v[f"{key}_{N}"]))
                continue
            chk = t.get("step_check")
            how = (f"{t['kind']} of the {branch!r} branch: {t['method']}; free-end drag {s['end_drag']!r}, "
                   f"SBDF2 dt {s['dt']} refined where the trivial multiplier is off by > 1e-6"
                   + (f"; +- = location error + 4/3 of the step check's shift ({chk['shift']:+.2g} at M = "
                      f"{chk['M']} -> {chk['M2']})" if chk else "; +- = location error at fixed M"))
            comps.append(Comparison(statement=f"h ~ {target}: {label}, periodic orbits, {N} links",
                                    paper=f"h ~ {target}", ours=b[0], uncertainty=b[1], method=how,
                                    agrees=v[f"{key}_{N}"]))
            if br is not None:
                comps.append(Comparison(
                    statement=f"the same transition against the time-stepping sweep's bracket, {N} links",
                    paper=f"sweep: ({br[0]:g}, {br[1]:g})", ours=b[0], uncertainty=b[1],
                    method="the located h within the bracket (SWEEP_BRACKETS: provenance in the module)",
                    agrees=v[f"{key}_{N}_in_sweep"]))
        hy = hyst[N]
        fr, orr = ends[N]["flat"], ends[N]["out_of_plane"]
        whose = ("" if hy is None or fr is None or orr is None else
                 " of both branches" if fr[0] == orr[0] else
                 " of the " + ("flat" if fr[0] > orr[0] else "out-of-plane") + " branch")
        comps.append(Comparison(
            statement=f"hysteresis: h where a flat and an out-of-plane orbit are both stable, {N} links "
                      "(the paper does not say)", paper="not stated",
            ours="none among the computed points" if hy is None else (f"[{hy[0]:.6g}, {hy[1]:.6g}] (" + (
                "computed points" if N not in bounded else
                "lower end: " + ("located" if bounded[N][0] else f"last stable point{whose}") + ", upper end: "
                + ("located" if bounded[N][1] else "last stable point")) + ")"),
            uncertainty=None, method="stable points of the whole branches (flat: 'flat' with 'flat_down' below its "
                                     "start; out of plane: 'up' with 'down'; each up to a jump onto another orbit), "
                                     "bounded by the located transitions where found (the out-of-plane branch's "
                                     "lower end, the flat branch's upper end); stable ranges: flat "
                                     + ("none" if fr is None else f"[{fr[0]:.6g}, {fr[1]:.6g}]") + ", out of plane "
                                     + ("none" if orr is None else f"[{orr[0]:.6g}, {orr[1]:.6g}]"),
            agrees=None))
        fd = s["branches"].get("flat_down")
        if fd and fd.get("points"):  # the flat branch traced below its start (scripts/wall_flat_down.py)
            stab = [q["h"] for q in fd["points"] if q["stability"] == "stable"]
            uns = [q["h"] for q in fd["points"] if q["stability"] != "stable"]
            comps.append(Comparison(
                statement=f"the flat branch below its start, {N} links: h range of its stable orbits "
                          "(the paper does not say)", paper="not stated",
                ours=("none" if not stab else f"[{min(stab):.6g}, {max(stab):.6g}]")
                + (f"; unstable points at h = {', '.join(f'{u:.4g}' for u in sorted(uns))}" if uns else ""),
                uncertainty=None, method=f"branch 'flat_down': {fd.get('message')}" + flat_down_end(fd)
                + (f"; from {fd['start']}" if fd.get("start") else "")
                + " (docs/orbits.md: below h ~ 0.09 the flat, out-of-plane and planar orbits are near-degenerate)",
                agrees=None))
        dlf = s.get("down_low_family")
        if dlf:  # scripts/wall_down_low_family.py: is the out-of-plane trace one family below h = 0.06?
            comps.append(Comparison(
                statement=f"the out-of-plane trace below h = 0.06, {N} links: which family its points are on "
                          "(the paper does not say)", paper="not stated", ours=dlf["verdict"], uncertainty=None,
                method="distance minimised over the phase between the trace's orbit and the out-of-plane family A "
                       "(natural steps from the trace's point at h = 0.069) and the flat family B (natural steps from "
                       "the flat branch's lowest stable point): " + "; ".join(
                           f"h = {r['h']:.4g}: d(trace, A) {r['d_down_low_A']:.2g}, d(trace, B) "
                           + ("-" if r["d_down_low_B"] is None else f"{r['d_down_low_B']:.2g}") + ", d(A, B) "
                           + ("-" if r["d_A_B"] is None else f"{r['d_A_B']:.2g}") for r in dlf["comparison"])
                       + f" (on a family: distance < {dlf['same_ratio']:g} d(A, B))", agrees=None))
        lhs = s.get("low_h_scaled")
        if lhs:  # scripts/wall_low_h_scaled.py: the off-plane families below h = 0.00625 by a scaled predictor
            fams = lhs["families"]
            comps.append(Comparison(
                statement=f"the off-plane orbits below h = {lhs['h_start']:g}, {N} links: lowest h reached off the "
                          "wall plane, and their stability (the paper does not say)", paper="not stated",
                ours="; ".join(f"{f}: h = {lhs['lowest_off_plane'][f]:g}, " + (
                    "all stable" if all(q["stability"] == "stable" for q in v if q["off_plane"]) else "not all stable")
                    for f, v in fams.items()), uncertainty=None,
                method="natural steps with the wall-normal coordinate scaled by (h / h_prev)^2, shoot to residual "
                       f"{lhs['tol']:g}; x_rms / h^2 of the states: " + "; ".join(
                           f"{f} " + ", ".join(f"{q['x_rms'] / q['h'] ** 2:.3g}" for q in v) for f, v in fams.items())
                       + "; max |mu| at the lowest h: " + ", ".join(
                           f"{f} {max(abs(complex(*m)) for m in v[-1]['mu']):.6f}" for f, v in fams.items()),
                agrees=None))
        tof = s.get("trivial_off_points")
        if tof:  # scripts/wall_trivial_off.py: the points beside the folds left at trivial_multiplier_off
            rows = [r for r in tof["points"] if r["plan"] != "done_2M"]
            ok = [r for r in rows if (r.get("result") or {}).get("status") == "converged"]
            comps.append(Comparison(
                statement=f"points beside the folds whose refinement to 2 M left the trivial multiplier off by "
                          f"> 1e-6, {N} links", paper="(issue 10: 1 to 1e-6)",
                ours=f"{len(ok)} of {len(rows)} refined to <= 1e-6 at 4 M; {len(rows) - len(ok)} keep "
                     "trivial_multiplier_off", uncertainty=None,
                method="scripts/wall_trivial_off.py: " + "; ".join(
                    f"{r['branch']}[{r['index']}] h = {r['h']:.7g}: "
                    + ("refined, " + f"{r['result']['trivial_error']:.2g} at {r['result']['steps']}" if r in ok else
                       "2 M found no orbit (at the fold)" if r.get("order") is None else
                       f"order {r['order']:.2f} (e {r['trivial_error_M']:.2g} -> {r['trivial_error_2M']:.2g})")
                    for r in rows), agrees=None))
    for key, target, branch, label in TRANSITIONS:  # the chain length's effect, where both sizes are located
        a, b = num.get(f"{key}_64"), num.get(f"{key}_128")
        if a is not None and b is not None:
            comps.append(Comparison(
                statement=f"h ~ {target} ({label}): 128 links against 64 links", paper="(128 links in the paper)",
                ours=b[0] - a[0], uncertainty=a[1] + b[1],
                method=f"h_f(128) - h_f(64) = {b[0]:.7f} - {a[0]:.7f}, errors added", agrees=None))
    prov = {str(N): s.get("provenance") for N, s in st.items()}
    stale = [N for N, pr in prov.items() if pr is not None and not pr["current"]]
    rever = {str(N): s["reverification"] for N, s in st.items() if s.get("reverification")}
    meta = {"level_note": ((f"the committed studies at {', '.join(map(str, sorted(st)))} links (no orbit computed "
                            "in this run; made by scripts/wall_bifurcations.py)"
                            + (f"; computed by an earlier solver source at {', '.join(stale)} links "
                               "(fingerprints in meta['provenance'])" if stale else "")
                            + "".join(f"; {N} links " + reverification_note(r, prov.get(N)) for N, r in rever.items())
                            + ("; rerun scripts/wall_reverify.py (or the study) to recompute"
                               if any(N not in rever for N in stale) else ""))
                           if p["source"] == "committed" else "the study computed at 64 and 128 links"),
            "provenance": prov,
            "reverification": {N: r["summary"] for N, r in rever.items()},
            "studies": {str(N): {"end_drag": s["end_drag"], "dt": s["dt"], "dh": s["dh"],
                                 "branches": {n: {"status": b["status"], "message": b["message"],
                                                  "transitions": b["transitions"]}
                                              for n, b in s["branches"].items()}} for N, s in st.items()},
            "hysteresis": {str(N): hy for N, hy in hyst.items()},
            "stable_ranges": {str(N): e for N, e in ends.items()},
            "verdict_numbers": num}
    tables = {"multipliers": {k: np.array(v, dtype=float) for k, v in mul.items()},
              "points": {k: np.array(v, dtype=float) for k, v in pts.items()},
              "transitions": {k: np.array(v, dtype=float) for k, v in trs.items()}}
    return FigureData(tables=tables, meta=meta, comparisons=tuple(comps))


def plot(data: FigureData, stem) -> None:
    import matplotlib.pyplot as plt

    m = data.tables["multipliers"]
    names = {v: k for k, v in BRANCH_IDS.items()}
    panel = {BRANCH_IDS[k]: BRANCH_IDS[v] for k, v in PART_OF.items()}  # a part of a branch in its panel
    fam = np.array([panel.get(int(b), int(b)) for b in m["branch"]], dtype=float)
    present = sorted({(int(N), int(b)) for N, b in zip(m["links"], fam)}) if m["h"].size else []
    n = max(1, len(present))
    fig, axes = plt.subplots(1, n, figsize=(4.2 * n, 4.4), squeeze=False)
    th = np.linspace(0, 2 * np.pi, 400)
    for ax, (N, b) in zip(axes[0], present or [(0, 0)]):
        ax.plot(np.cos(th), np.sin(th), color="k", lw=0.8)
        sel = (m["links"] == N) & (fam == b)
        if sel.any():
            sc = ax.scatter(m["re"][sel], m["im"][sel], c=m["h"][sel], cmap="viridis", s=14)
            fig.colorbar(sc, ax=ax, fraction=0.046, pad=0.04, label="h")
        ax.set_aspect("equal")
        lim = max(1.2, 1.1 * float(np.max(np.hypot(m["re"][sel], m["im"][sel])))) if sel.any() else 1.2
        ax.set_xlim(-lim, lim)  # the unstable orbits beyond a fold have a multiplier > 1
        ax.set_ylim(-lim, lim)
        ax.axhline(0, color="gray", lw=0.4)
        ax.axvline(0, color="gray", lw=0.4)
        ax.set_title(f"{names.get(b, '?')} branch, {N} links", fontsize=9)
        ax.set_xlabel("Re mu")
    axes[0][0].set_ylabel("Im mu")
    fig.suptitle("Leading non-trivial Floquet multipliers along h (unit circle: stability boundary)", fontsize=10)
    fig.tight_layout()
    fig.savefig(stem.with_suffix(".png"), dpi=120)
    fig.savefig(stem.with_suffix(".pdf"))
