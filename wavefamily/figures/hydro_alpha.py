"""alpha(h), Rc' and P' of the single tethered filament above the wall with three drags (issue 12).

The paper's filament (C = 20, f_k = 2, nu = b = 1) in 3-D with the wall of Eq. wallforce, N = 32 links,
flow h along the wall, from the straight start: the paper's local drag (``simulate``, SBDF2, dt 0.02),
resistive-force theory (zeta_par = zeta_perp / 2) and the RPY mobility with the Swan-Brady wall (a = b/2,
eta = nu b / (6 pi a)), both ``simulate_hydro(method="sbdf2")`` at dt 0.04; windows of 100, steady when
two windows agree to 1e-3 (else status "max_time" at t_max = 600: plotted as open markers).
Rc' = Rc / rho0, P' = omega0 P (rho0, omega0 built on the local drag nu); beta_fit = Rc'^-3 is the beta
one would read off Rc' with Eq. R.

quick: the stored points of ``scripts/forest_hydro_alpha.py`` (its output, committed as the package
data ``wavefamily/figures/forest_hydro_alpha.out``, read with its SHA-256 as provenance; not recomputed) and one point recomputed here (local drag, h = 0.3)
against its stored value; full: every point computed (each a memo: a kill loses the points in progress), the missing points in
parallel through :func:`wavefamily.chain.sweep.map_points` (``reproduce --jobs N``), longest first.
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from pathlib import Path

import numpy as np

from wavefamily.figures._framework import Comparison, FigureData, within

NAME = "hydro_alpha"
PAPER_LABEL = None
TITLE = "alpha(h), Rc' and P' above the wall: local drag (the paper's), RFT and RPY hydrodynamics"

HS = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6)
DRAGS = ("local_sbdf2", "rft", "rpy")
LABEL = {"local_sbdf2": "local drag (paper)", "rft": "RFT", "rpy": "RPY, wall"}
STORED = Path(__file__).resolve().parent / "forest_hydro_alpha.out"  # package data: a wheel ships it


def point(case: dict) -> dict:
    """One point (top level: picklable for a process pool): Rc', P', alpha, status, windows."""
    import wavefamily as wf
    from wavefamily.chain.simulate import simulate
    from wavefamily.hydro._heap import retain_heap
    from wavefamily.hydro.filament import simulate_hydro

    retain_heap()  # the allocator keeps its heap: the same numbers, less system CPU (wavefamily.hydro._heap)
    sc = wf.paper_scene(links=case["links"], h=case["h"], wall=case["wall"], dimension=case["dimension"])
    t0 = time.perf_counter()
    if case["drag"] == "local_sbdf2":
        r = simulate(sc.with_(**{"run.t_max": case["t_max"], "run.dt": 0.02}), raise_on_failure=False)
        return dict(status=r.status.code, Rc_mid=r.Rc_mid, period=r.period, alpha=r.alpha, Rc_change=r.Rc_mid_err,
                    period_change=r.period_err, t_end=r.t_end, seconds=time.perf_counter() - t0)
    rh = simulate_hydro(sc, drag=case["drag"], dt=case["dt"], t_max=case["t_max"], window=case["window"],
                        rtol=case["rtol"], method="sbdf2", raise_on_failure=False, max_seconds=case["max_seconds"])
    return dict(status=rh.status, Rc_mid=rh.Rc_mid, period=rh.period, alpha=rh.alpha, Rc_change=rh.Rc_mid_change,
                period_change=rh.period_change, t_end=rh.t_end, seconds=time.perf_counter() - t0,
                windows=[{k: float(w[k]) for k in ("t_end", "Rc_mid", "period", "alpha")} for w in rh.windows],
                final_state=np.asarray(rh.final_state).tolist())


def case(h: float, drag: str, *, t_max: float = 600.0) -> dict:
    """The point (h, drag) of the study (the same dicts key scripts/forest_hydro_alpha.py's memos)."""
    return dict(name=f"wall_N32_h{h:g}", links=32, dimension=3, h=h, wall=True, drag=drag, dt=0.04, t_max=t_max,
                window=100.0, rtol=1e-3, max_seconds=3000.0)


#: relative CPU cost of a point by drag (measured per step at N = 32 with the wall: the dense RFT and RPY
#: steps ~2-3 ms, the compiled local SBDF2 step ~0.05 ms), to submit the longest points first
_COST = {"rpy": 3.0, "rft": 2.0, "local_sbdf2": 0.1}


def _full_points(todo: list, ctx, executor=None) -> dict:
    """(h, drag) -> :func:`point` for every case of ``todo``: stored points from the figure's memo
    (``ctx.probe``), the others through the package's one parallel driver
    (:func:`wavefamily.chain.sweep.map_points`: ``reproduce --jobs N`` gives it N worker processes),
    longest first, each stored through ``ctx.memo`` as it finishes (a kill loses the points in progress)."""
    from wavefamily.chain.sweep import map_points

    pts, missing = {}, []
    for c in todo:
        v = ctx.probe({"case": c})
        if v is None:
            missing.append(c)
        else:
            pts[(c["h"], c["drag"])] = v
    missing.sort(key=lambda c: -_COST.get(c["drag"], 1.0) * c["t_max"] / c["dt"])
    n_stored = len(pts)

    def done(i, value):
        c = missing[i]
        v = ctx.memo({"case": c}, lambda: value)
        pts[(c["h"], c["drag"])] = v
        ctx.progress(f"h = {c['h']:g} {c['drag']}: {v['status']}, Rc' = {v['Rc_mid']}", len(pts), len(todo))

    if n_stored:
        ctx.progress(f"{n_stored} of {len(todo)} points stored, {len(missing)} to compute")
    map_points(point, [(i, (c,)) for i, c in enumerate(missing)], done, executor=executor)
    return pts


def _stored_sha() -> str | None:
    return hashlib.sha256(STORED.read_bytes()).hexdigest() if STORED.exists() else None


def stored_points() -> dict:
    """(h, drag) -> the last JSON line of ``wavefamily/figures/forest_hydro_alpha.out`` for that point."""
    out = {}
    for line in STORED.read_text().splitlines():
        if line.startswith("{"):
            d = json.loads(line)
            h = float(d["case"].rsplit("_h", 1)[1])
            out[(h, d["drag"])] = d
    return out


#: relative tolerance of the recomputed check point against its stored value: the steadiness test's
#: 1e-3 between windows, twice
CHECK_RTOL = 2e-3


def verdicts(num: dict) -> dict:
    """The verdicts of the figure's comparisons from their numbers (``num``: ``ours`` and ``stored``, dicts of
    Rc_mid, period, alpha): each recomputed value within CHECK_RTOL of the stored one."""
    return {k: within(num["ours"][k], num["stored"][k], CHECK_RTOL, rel=True) for k in ("Rc_mid", "period", "alpha")}


def params(level: str) -> dict:
    if level == "quick":
        return {"level": level, "stored": str(STORED.name), "stored_sha256": _stored_sha(), "check": [0.3, "local_sbdf2"]}
    return {"level": level, "hs": list(HS), "drags": list(DRAGS)}


def compute(p: dict, ctx) -> FigureData:
    t0 = time.perf_counter()
    comparisons = []
    num: dict | None = None
    if p["level"] == "quick":
        if p["stored_sha256"] is None:
            from wavefamily.errors import SolverError

            raise SolverError(f"hydro_alpha quick level: the stored table {STORED} is not here (a wheel ships the "
                              "package only); run the full level (it computes every point)", None)
        pts = stored_points()
        provenance = (f"stored points of scripts/forest_hydro_alpha.py ({STORED.name}, sha256 {p['stored_sha256'][:16]}), "
                      "not recomputed")
        h, drag = p["check"]
        got = ctx.memo({"case": case(h, drag)}, lambda: point(case(h, drag)))
        ref = pts[(h, drag)]
        keys = ("Rc_mid", "period", "alpha")
        num = {"ours": {k: float(got[k]) for k in keys}, "stored": {k: float(ref[k]) for k in keys}}
        v = verdicts(num)
        for k, lab in zip(keys, ("Rc'", "P'", "alpha")):
            comparisons.append(Comparison(
                statement=f"hydro_alpha's stored {lab} (local drag, N = 32, wall, h = {h:g}) recomputed in this run",
                paper=f"{ref[k]:.6g} (stored)", ours=num["ours"][k], uncertainty=CHECK_RTOL * abs(ref[k]),
                method=f"simulate() SBDF2 dt 0.02, the same point; tolerance {CHECK_RTOL:g} relative (the steadiness "
                       "test's 1e-3 between windows, twice)", agrees=v[k]))
    else:
        pts = _full_points([case(h, d) for h in p["hs"] for d in p["drags"]], ctx)
        provenance = "computed (each point a memo of this figure)"
    cols: dict[str, list] = {k: [] for k in ("h", "drag", "steady", "Rc", "P", "alpha", "alpha_over_h", "beta_fit", "pvsrc", "t_end")}
    for (h, drag), v in sorted(pts.items(), key=lambda kv: (DRAGS.index(kv[0][1]), kv[0][0])):
        cols["h"].append(h)
        cols["drag"].append(DRAGS.index(drag))
        cols["steady"].append(1.0 if v["status"] == "steady" else 0.0)
        cols["Rc"].append(v["Rc_mid"])
        cols["P"].append(v["period"])
        cols["alpha"].append(v["alpha"])
        cols["alpha_over_h"].append(v["alpha"] / h)
        cols["beta_fit"].append(v["Rc_mid"] ** -3)
        cols["pvsrc"].append(v["period"] / (2 * math.pi * v["Rc_mid"] * math.sqrt(1 - v["alpha"] ** 2)))
        cols["t_end"].append(v["t_end"])
    T = {k: np.array(v, dtype=float) for k, v in cols.items()}
    rows, summary = _rows(T)
    meta = {"verdict_numbers": num if comparisons else None, "provenance": provenance, "drags": list(DRAGS), "summary": summary, "report_markdown": rows,
            "level_note": "quick: the stored N = 32 points (wavefamily/figures/forest_hydro_alpha.out) with one recomputed; "
                          "full: every point computed", "seconds": time.perf_counter() - t0}
    return FigureData(tables={"points": T}, meta=meta, comparisons=tuple(comparisons))


def _rows(T) -> tuple[str, str]:
    """REPORT rows from the numbers: per drag, alpha/h, Rc', P', beta_fit over the steady points and over
    h <= 0.3, and the shifts against the local drag."""
    md = ["Source: " + "scripts/forest_hydro_alpha.py points (N = 32, 3-D, wall, straight start); means over the "
          "steady points (status steady), ranges over all.", "",
          "| drag | steady points | alpha / h (steady, mean) | alpha / h (all, range) | Rc' (h <= 0.3, steady) | "
          "beta_fit = Rc'^-3 (h <= 0.3, steady) | P' (steady, range) | P' / (2 pi Rc' sqrt(1 - alpha^2)) (steady) |",
          "|---|---|---|---|---|---|---|---|"]
    stats = {}
    for i, drag in enumerate(DRAGS):
        sel = T["drag"] == i
        st = sel & (T["steady"] == 1)
        lo = st & (T["h"] <= 0.3 + 1e-12)
        stats[drag] = {"aoh": float(T["alpha_over_h"][st].mean()), "beta": float(T["beta_fit"][lo].mean()),
                       "P": float(T["P"][st].mean())}
        md.append(f"| {LABEL[drag]} | {int(st.sum())} of {int(sel.sum())} | {T['alpha_over_h'][st].mean():.3f} | "
                  f"{T['alpha_over_h'][sel].min():.3f}-{T['alpha_over_h'][sel].max():.3f} | "
                  f"{T['Rc'][lo].min():.3f}-{T['Rc'][lo].max():.3f} | {T['beta_fit'][lo].min():.4f}-{T['beta_fit'][lo].max():.4f} "
                  f"(mean {stats[drag]['beta']:.4f}) | {T['P'][st].min():.2f}-{T['P'][st].max():.2f} | "
                  f"{T['pvsrc'][st].min():.3f}-{T['pvsrc'][st].max():.3f} |")
    md += ["", "Per h (`*`: not steady by t = 600; the ratios only where both points are steady):", "",
           "| h | alpha / h: local, RFT, RPY | beta_fit: local, RFT, RPY | beta_fit ratio RFT / local, RPY / local | "
           "alpha / h ratio RFT / local, RPY / local |", "|---|---|---|---|---|"]
    paired: dict[str, list] = {"rft": [], "rpy": []}
    for h in sorted(set(T["h"].tolist())):
        row = {}
        for i, drag in enumerate(DRAGS):
            j = np.flatnonzero((T["drag"] == i) & (T["h"] == h))
            row[drag] = None if j.size == 0 else j[0]
        def f(k, d, fmt):
            j = row[d]
            return "-" if j is None else (fmt % T[k][j]) + ("" if T["steady"][j] == 1 else "*")
        rat = []
        for k in ("beta_fit", "alpha_over_h"):
            parts = []
            for d in ("rft", "rpy"):
                jl, jd = row["local_sbdf2"], row[d]
                if jl is not None and jd is not None and T["steady"][jl] == 1 and T["steady"][jd] == 1:
                    parts.append("%.2f" % (T[k][jd] / T[k][jl]))
                    if k == "beta_fit":
                        paired[d].append((T["beta_fit"][jd] / T["beta_fit"][jl], T["alpha_over_h"][jd] / T["alpha_over_h"][jl]))
                else:
                    parts.append("-")
            rat.append(", ".join(parts))
        md.append(f"| {h:g} | " + ", ".join(f("alpha_over_h", d, "%.3f") for d in DRAGS) + " | "
                  + ", ".join(f("beta_fit", d, "%.4f") for d in DRAGS) + f" | {rat[0]} | {rat[1]} |")
    L = stats["local_sbdf2"]
    pr = {d: (np.mean([x[0] for x in v]) if v else float("nan"), len(v)) for d, v in paired.items()}
    summary = ("With the paper's local drag alpha ~ h (alpha/h = %.2f over its steady points); drag anisotropy (RFT) "
               "and RPY hydrodynamics with the wall lower it to %.2f and %.2f; at the same h (both steady) the beta "
               "read off Rc' with Eq. R is %.2f times (RFT, %d points) and %.2f times (RPY, %d points) the local "
               "drag's, and P' is shorter by factors %.1f and %.1f (steady means). The N = 32 local model's beta_fit "
               "depends on h (finite size), so the shift is quoted at equal h." %
               (L["aoh"], stats["rft"]["aoh"], stats["rpy"]["aoh"], pr["rft"][0], pr["rft"][1], pr["rpy"][0],
                pr["rpy"][1], L["P"] / stats["rft"]["P"], L["P"] / stats["rpy"]["P"]))
    return "\n".join(md), summary


def plot(data: FigureData, stem) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    T = data.tables["points"]
    fig, ax = plt.subplots(1, 4, figsize=(17, 4.2))
    for i, (drag, mk) in enumerate(zip(DRAGS, "os^")):
        sel = T["drag"] == i
        o = np.argsort(T["h"][sel])
        for a, k in zip(ax, ("alpha_over_h", "Rc", "P", "beta_fit")):
            x, y, s = T["h"][sel][o], T[k][sel][o], T["steady"][sel][o] == 1
            line, = a.plot(x, y, "-", lw=0.8)
            a.plot(x[s], y[s], mk, color=line.get_color(), label=LABEL[drag])
            a.plot(x[~s], y[~s], mk, mfc="none", color=line.get_color())
    for a, lab in zip(ax, ("alpha / h", "Rc' = Rc / rho0", "P' = omega0 P", "beta_fit = Rc'^-3 (Eq. R)")):
        a.set_xlabel("h")
        a.set_ylabel(lab)
    ax[0].axhline(1.0, color="0.7", lw=0.6)
    ax[3].axhline(0.05, color="0.7", lw=0.6, ls="--")
    ax[0].legend(fontsize=8, title="open: not steady by t = 600", title_fontsize=7)
    ax[0].set_title("alpha / h (paper: alpha = h)")
    ax[3].set_title("beta (paper: 0.05, N = 64, h = 0)")
    fig.suptitle("one tethered filament above the wall, N = 32: " + data.meta.get("provenance", ""), fontsize=9)
    fig.tight_layout()
    fig.savefig(stem.with_suffix(".png"), dpi=110)
    fig.savefig(stem.with_suffix(".pdf"))
    plt.close(fig)
