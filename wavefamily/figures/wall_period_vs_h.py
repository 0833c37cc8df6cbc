"""Fig. WallPeriodVSh: P' against h with the wall of Eq. wallforce (y-z plane), 128 links.

Redone with the periodic orbits (issue 10): P'(h) of every branch of the wall scene's orbits
(:mod:`wavefamily.orbits.wall`: the flat wave, the out-of-plane orbit up and down), solid where
stable and dashed where not, the located bifurcations marked and named, and the time-stepping
sweep's points on top.  The branches come from the committed studies at 64 and 128 links
(``orbit_links``; thin lines and triangles 64, thick lines and stars 128; no orbit computed; with
``orbits="compute"`` through the memos shared with Fig. wall_multipliers).  The comparisons stay those of the sweep; the
orbits' rows beside the paper's numbers are Fig. wall_multipliers'.

h is swept up and then down, every run starting from the previous run's final state, so that
hysteresis at the transitions shows as two values of P' at one h.  The shape is classified by
its flatness x_rms / y_rms over the middle half of the chain, averaged over whole periods of
the last window (x is the wall normal): ~0 flat
against the wall, O(1) a flattened helix.  The paper: flat for small h, a transition to flattened
helices at h ~ 0.385, and almost flat, sine-like waves from h ~ 0.425.
"""

from __future__ import annotations

import numpy as np

from wavefamily.chain.studies import h_sweep
from wavefamily.figures._chain_common import points_context, run_note, settings_of, table
from wavefamily.figures._framework import Comparison, FigureData

NAME = "wall_period_vs_h"
PAPER_LABEL = "fig:WallPeriodVSh"
TITLE = "P' vs h with the wall (128 links), swept up and down (hysteresis), with the shape's flatness"

FLAT = 0.3  # window-mean x_rms / y_rms below this: "flat" (quick run, N = 64: 0.05-0.15 flat, 0.55 helix)


# the paper's non-analytic points (sweep up): verdict key, h, the kind of jump in flatness, label
TRANSITIONS = (("flat_to_helix", 0.385, "flat -> helix", "flat to flattened helix"),
               ("helix_to_flat", 0.425, "helix -> flat", "flattened helix to nearly flat, sine-like"))
H_TOL = 0.01  # "h ~ 0.385": the paper's h is read as +- 0.01, on top of our grid bracket's half width


def verdicts(num: dict) -> dict:
    """The verdicts of the figure's comparisons from their numbers (see ``compute``).

    ``num[key]`` for each key of TRANSITIONS: ``[mid, half, lo, hi]`` of the bracket in h where the
    flatness jumps (and its ends lo, hi), or None where no such jump was found on the grid (no number: does not agree).
    """
    v = {}
    for key, target, _, _ in TRANSITIONS:
        b = num[key]
        v[key] = b is not None and bool(abs(b[0] - target) <= b[1] + H_TOL)
    return v


def params(level: str) -> dict:
    if level == "quick":
        return {"links": 64, "h_up": [0.3, 0.38, 0.42, 0.5], "integrator": "sbdf2", "dt": 0.05, "t_max": 800.0,
                "window": 100.0, "rtol": 1e-3, "seed": 0, "orbits": "committed", "orbit_links": [64, 128]}
    fine = [round(0.36 + 0.005 * i, 3) for i in range(19)]  # 0.36 .. 0.45 every 0.005
    coarse = [round(0.05 * i, 2) for i in range(1, 8)] + [0.5, 0.55, 0.6]
    return {"links": 128, "h_up": sorted(set(coarse + fine)), "integrator": "sbdf2", "dt": 0.02,
            "t_max": 6000.0, "window": 150.0, "rtol": 1e-4, "seed": 0,
            "orbits": "committed", "orbit_links": [64, 128]}  # the orbit study takes hours: scripts/wall_bifurcations.py (Fig. wall_multipliers)


def _orbit_tables(p: dict, ctx) -> dict:
    """The branches of the wall scene's orbits at ``p["orbit_links"]`` (default [p["links"]]) links
    (wall_multipliers.studies): tables ``branches`` (links, branch id, h, P', stable, flatness) and
    ``bifurcations`` (links, branch, kind id, h, error, P')."""
    from wavefamily.figures import wall_multipliers as wm

    src = p.get("orbits", "committed")
    st = wm.studies({"links": list(p.get("orbit_links", [p["links"]])), "source": src, "dh": 0.01,
                     "dh_min": 1.5e-5}, ctx)
    br = {k: [] for k in ("links", "branch", "h", "P", "stable", "flatness")}
    bf = {k: [] for k in ("links", "branch", "kind", "h", "error", "P")}
    for N, s in st.items():
        for name, b in s["branches"].items():
            for q in b["points"]:
                for col, val in zip(br, (N, wm.BRANCH_IDS[name], q["h"], q["P"], q["stability"] == "stable",
                                         q["flatness"])):
                    br[col].append(float(val))
            for t in b["transitions"]:
                if t["kind"] == "jump":  # not a bifurcation (wall.jump_ratio): not marked
                    continue
                for col, val in zip(bf, (N, wm.BRANCH_IDS[name], wm.KIND_IDS[t["kind"]], t["h"], t["error"], t["P"])):
                    bf[col].append(float(val))
    return {"branches": {k: np.array(v, dtype=float) for k, v in br.items()},
            "bifurcations": {k: np.array(v, dtype=float) for k, v in bf.items()}}


def _flatness(pt):
    if pt.get("extent") is None:  # a run that produced no window (failed at once)
        return np.inf
    x_rms, y_rms, _ = pt["extent"]  # window means over whole periods (observable "extent")
    return float(x_rms / max(y_rms, 1e-300))


def compute(p: dict, ctx) -> FigureData:
    N = p["links"]
    hs = p["h_up"] + p["h_up"][::-1][1:]  # up, then down from the top, one continuous chain of states
    pts = h_sweep(hs, links=N, wall=True, continuation=True, settings=settings_of(p),
                  memo=points_context(ctx).memo, progress=ctx.progress)
    cols = table(pts)
    n_up = len(p["h_up"])
    cols["direction"] = np.array([1.0] * n_up + [-1.0] * (len(hs) - n_up))  # +1 up, -1 down
    cols["flatness"] = np.array([_flatness(q) for q in pts])
    comps = []
    up = cols["direction"] == 1
    flat_up = cols["flatness"][up] < FLAT
    h_up = cols["h"][up]
    jumps = [(h_up[i], h_up[i + 1], "flat -> helix" if flat_up[i] else "helix -> flat")
             for i in range(len(h_up) - 1) if flat_up[i] != flat_up[i + 1]]
    num = {}  # the numbers, then the verdicts from them (verdicts), then the comparisons
    for key, target, kind, _ in TRANSITIONS:
        cand = [j for j in jumps if j[2] == kind]
        if cand:
            lo, hi, _ = min(cand, key=lambda j: abs(0.5 * (j[0] + j[1]) - target))
            num[key] = [float(0.5 * (lo + hi)), float(0.5 * (hi - lo)), float(lo), float(hi)]
        else:
            num[key] = None
    v = verdicts(num)
    for key, target, kind, label in TRANSITIONS:
        if num[key] is not None:
            mid, half, lo, hi = num[key]
            comps.append(Comparison(
                statement=f"non-analytic point at h ~ {target} ({label}), {N} links, sweep up",
                paper=f"h ~ {target}", ours=mid, uncertainty=half,
                method=f"flatness x_rms/y_rms crosses {FLAT} between h = {lo:g} and {hi:g}",
                agrees=v[key]))
        else:
            comps.append(Comparison(statement=f"non-analytic point at h ~ {target} ({label}), {N} links",
                                    paper=f"h ~ {target}", ours="not found on this grid", uncertainty=None,
                                    method=f"flatness threshold {FLAT}", agrees=v[key]))
    # hysteresis: P' up vs down at the same h, beyond the combined uncertainty
    hyst = []
    for h in p["h_up"][:-1]:
        iu = np.nonzero(up & (cols["h"] == h))[0]
        idn = np.nonzero(~up & (cols["h"] == h))[0]
        if iu.size and idn.size:
            a, b = cols["period"][iu[0]], cols["period"][idn[0]]
            err = cols["period_err"][iu[0]] + cols["period_err"][idn[0]]
            shape_differs = (cols["flatness"][iu[0]] < FLAT) != (cols["flatness"][idn[0]] < FLAT)
            if (np.isfinite(a) and np.isfinite(b) and abs(a - b) > max(err, 1e-3 * abs(a))) or shape_differs:
                both_steady = cols["ok"][iu[0]] == 1 and cols["ok"][idn[0]] == 1
                hyst.append(f"{h:g}" + ("" if both_steady else " (one run not stationary)"))
    comps.append(Comparison(
        statement="hysteresis at the transitions (the paper does not say): h where the up and down sweeps "
                  "differ in P' or in shape",
        paper="not stated", ours=", ".join(hyst) if hyst else "none", uncertainty=None,
        method="continuation sweep up then down, each run from the previous final state", agrees=None))
    meta = {
        "links": N,
        "level_note": ("quick: 64 links (not 128), h in {0.3, 0.38, 0.42, 0.5} up and down, dt 0.05, "
                       "t_max 800: a coarse look; the paper's transitions are for 128 links"
                       if N == 64 else "full: 128 links, h 0.05 .. 0.6 with steps of 0.005 in 0.36 .. 0.45"),
        "run": run_note(p) + "; sweep h up then down, every run from the previous run's final state "
                              "(the first from the straight start)",
        "statuses": [f"h={q['h']} ({'up' if d > 0 else 'down'}): {q['status']}" for q, d in
                     zip(pts, cols["direction"])],
        "transitions_up": [f"{a}..{b}: {k}" for a, b, k in jumps],
        "verdict_numbers": num,
    }
    orbits = _orbit_tables(p, ctx)
    meta["orbits"] = (f"{orbits['branches']['h'].size} orbits on the branches at {N} links "
                      f"({'the committed study' if p.get('orbits', 'committed') == 'committed' else 'computed'})")
    return FigureData(tables={"points": cols, **orbits}, meta=meta, comparisons=tuple(comps))


def plot(data: FigureData, stem) -> None:
    import matplotlib.pyplot as plt

    from wavefamily.figures.wall_multipliers import BRANCH_IDS, KIND_IDS, PART_OF

    t = data.tables["points"]
    fig, (a, b) = plt.subplots(2, 1, figsize=(6.5, 7), sharex=True)
    ob = data.tables.get("branches")
    names = {v: k for k, v in BRANCH_IDS.items()}
    colours = {"flat": "green", "up": "purple", "down": "purple", "up_unstable": "purple", "flat_unstable": "green",
               "down_unstable": "purple", "planar_wall": "grey", "down_scan": "purple",
               "flat_down": "green", "flat_down_unstable": "green", "low_h_down": "purple", "low_h_flat": "green",
               "down_low": "purple", "down_low_unstable": "purple"}
    if ob is not None and ob["h"].size:
        lk = ob["links"] if "links" in ob else np.full(ob["h"].size, data.meta.get("links", 0), dtype=float)
        for N, bid in sorted({(int(n), int(b_)) for n, b_ in zip(lk, ob["branch"])}):
            sel = (ob["branch"] == bid) & (lk == N)
            h, P, st, fl = ob["h"][sel], ob["P"][sel], ob["stable"][sel], ob["flatness"][sel]
            o = np.argsort(h)
            h, P, st, fl = h[o], P[o], st[o], fl[o]
            lw = 1.8 if N >= 128 else 0.9  # 128 links thick, 64 thin
            for i in range(len(h) - 1):  # solid where both ends are stable, dashed otherwise
                ls = "-" if st[i] and st[i + 1] else "--"
                a.plot(h[i:i + 2], P[i:i + 2], ls, color=colours[names[bid]], lw=lw)
                b.plot(h[i:i + 2], fl[i:i + 2], ls, color=colours[names[bid]], lw=lw * 0.7)
            if not names[bid].endswith("_unstable") and names[bid] not in PART_OF:  # a part: its branch's label
                a.plot([], [], "-", color=colours[names[bid]], lw=lw,
                       label=f"orbits, {N} links: {names[bid]} (dashed: unstable)")
        bf = data.tables["bifurcations"]
        bl = bf["links"] if "links" in bf else np.full(bf["h"].size, data.meta.get("links", 0), dtype=float)
        kinds = {v: k for k, v in KIND_IDS.items()}
        for i in range(bf["h"].size):
            if not np.isfinite(bf["P"][i]):
                continue
            a.plot(bf["h"][i], bf["P"][i], "k*" if bl[i] >= 128 else "k^", ms=9 if bl[i] >= 128 else 6)
            a.annotate(f"{kinds[int(bf['kind'][i])].replace('_', ' ')} ({int(bl[i])})\nh = {bf['h'][i]:.5f}",
                       (bf["h"][i], bf["P"][i]), textcoords="offset points",
                       xytext=(5, 5) if bl[i] >= 128 else (5, -22), fontsize=7)  # 64 below, 128 above
    for d, mk, col, lab in ((1, "o", "blue", "sweep h up"), (-1, "x", "red", "sweep h down")):
        sel = t["direction"] == d
        a.errorbar(t["h"][sel], t["period"][sel], yerr=t["period_err"][sel], fmt=mk, color=col, mfc="none",
                   label=lab)
        b.plot(t["h"][sel], t["flatness"][sel], mk, color=col, mfc="none", label=lab)
    b.axhline(FLAT, color="k", lw=0.8, ls="--")
    for ax in (a, b):
        for x in (0.385, 0.425):
            ax.axvline(x, color="gray", lw=0.6, ls=":")
    a.set_ylabel("P' = omega0 P")
    a.set_title(f"Fig. WallPeriodVSh ({data.meta.get('links', '?')}-link chain, wall of Eq. wallforce)")
    b.set_ylabel("flatness x_rms / y_rms\n(orbits: start snapshot)")
    b.set_xlabel("h = alpha")
    a.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(stem.with_suffix(".png"), dpi=120)
    fig.savefig(stem.with_suffix(".pdf"))
