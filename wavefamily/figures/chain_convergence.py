"""Chain -> continuum: Rc' at the middle link and P' against N at fixed L' = N b / rho0, h = 0.

The discrete forces are second-order accurate in b (tests/test_chain_model.py), so Rc'(N) and
P'(N) should approach their continuum limits as N^-2.  The observed order p and the Richardson
limit are fitted from the three finest chains; the lead compares the limit with the continuum
rotating-state BVP.
"""

from __future__ import annotations

import numpy as np

from wavefamily.chain.studies import StudySettings, refinement
from wavefamily.figures._chain_common import points_context
from wavefamily.figures._framework import Comparison, FigureData

NAME = "chain_convergence"
PAPER_LABEL = None
TITLE = "bead chain -> continuum: Rc' and P' vs N at fixed L' (h = 0)"


ORDER, ORDER_TOL = 2.0, 0.5  # the forces are O(b^2): an observed order within 0.5 of 2
CHANGE_TOL = 1e-3   # no order fitted: the two finest chains differ by less than 0.1% relative
CONTINUUM_TOL = 0.01  # the finest chain within 1% of the continuum (rotating-state BVP)
QUANTITIES = ("Rc_mid", "period")


def verdicts(num: dict) -> dict:
    """The verdicts of the figure's comparisons from their numbers (see ``compute``).

    ``num``: ``failed_links`` (chains that did not run: ``all_ran`` is then False) and, for
    ``key`` in QUANTITIES, ``key_order`` (observed Richardson order, NaN where none is fitted),
    ``key_finest_change`` and ``key_error_finest`` (against the continuum BVP).
    """
    v = {"all_ran": not num["failed_links"]}
    for key in QUANTITIES:
        order = num[f"{key}_order"]
        if order is not None and np.isfinite(order):
            v[f"{key}_order"] = bool(abs(order - ORDER) < ORDER_TOL)
        else:
            v[f"{key}_converges"] = bool(num[f"{key}_finest_change"] < CHANGE_TOL)
        v[f"{key}_continuum"] = bool(num[f"{key}_error_finest"] < CONTINUUM_TOL)
    return v


def params(level: str) -> dict:
    if level == "quick":
        return {"L": 7.5, "links": [8, 16, 32], "dimension": 2, "t_max": 1500.0, "window": 100.0, "rtol": 1e-5}
    return {"L": 15.0, "links": [16, 24, 32, 48, 64, 96, 128], "dimension": 2, "t_max": 4000.0, "window": 100.0,
            "rtol": 1e-6}


def _richardson(N, y):
    """Observed order p and limit y_inf from the three finest points (N in ratio q each)."""
    (N1, N2, N3), (y1, y2, y3) = N[-3:], y[-3:]
    q1, q2 = N2 / N1, N3 / N2
    d1, d2 = y2 - y1, y3 - y2
    if d1 == 0 or d2 == 0 or d1 * d2 < 0 or abs(q1 - q2) > 1e-9:
        return np.nan, np.nan
    p = np.log(d1 / d2) / np.log(q1)
    return float(p), float(y3 + d2 / (q2**p - 1))


def compute(p: dict, ctx) -> FigureData:
    settings = StudySettings(t_max=p["t_max"], window=p["window"], rtol=p["rtol"], dimension=p["dimension"])
    cols = refinement(p["L"], p["links"], settings=settings, memo=points_context(ctx).memo, progress=ctx.progress)
    comps = []
    meta = {"L": p["L"], "level_note": ("quick: L' = 7.5, N in {8, 16, 32}" if p["links"][0] == 8 else
                                        "full: L' = 15, N = 16 .. 128"),
            "run": (f"planar chain (dimension {p['dimension']}), h = 0, b = L' rho0 / N, SBDF2 with dt = 0.02 b min(1, 2 b), "
                    f"straight start with seeded noise; stop when Rc', P' change by < {p['rtol']:g} between "
                    f"windows of {p['window']:g}")}
    # a run that failed (status step_failed: its values are inf) is reported, not fitted
    ok = np.isfinite(cols["Rc_mid"]) & np.isfinite(cols["period"])
    failed = [int(n) for n in cols["links"][~ok]]
    meta["failed_links"] = failed
    cols_ok = {k: v[ok] for k, v in cols.items()}
    N = cols_ok["links"]
    top = int(N.max())
    geometric = [int(n) for n in N if n in (top, top // 2, top // 4)]
    sel = np.isin(N, geometric)
    cols_all, cols = cols, cols_ok
    err_sel = {}
    for key in QUANTITIES:
        order, limit = _richardson(N[sel], cols[key][sel])
        meta[f"{key}_order"], meta[f"{key}_limit"] = order, limit
        y = cols[key][sel]
        meta[f"{key}_finest_change"] = float(abs(y[-1] / y[-2] - 1))
    # the continuum limit itself, solved directly: the rotating-state BVP at the same L' (h = 0)
    from wavefamily.filament import rotating_filament

    cont = rotating_filament(p["L"])
    for key in QUANTITIES:
        exact = float(getattr(cont, key))
        meta[f"{key}_continuum"] = exact
        err = np.abs(cols[key] / exact - 1)
        err_sel[key] = err[sel]
        meta[f"{key}_error_finest"] = float(err[-1])  # cols holds only the chains that ran here
    # the numbers, then the verdicts from them (verdicts), then the comparisons
    num = {"failed_links": failed, **{f"{key}_{x}": meta[f"{key}_{x}"] for key in QUANTITIES
                                      for x in ("order", "finest_change", "error_finest")}}
    meta["verdict_numbers"] = num
    v = verdicts(num)
    if failed:
        comps.append(Comparison(
            statement=f"chain -> continuum at L' = {p['L']}: every chain of the refinement runs",
            paper="(not in the paper)", ours=f"failed at N = {failed}", uncertainty=None,
            method=("SBDF2 treats the tension explicitly; its stability limit shrinks like b^2 "
                    "(wavefamily.chain.studies.refinement_dt)"),
            agrees=v["all_ran"]))
    for key in QUANTITIES:
        order, limit = meta[f"{key}_order"], meta[f"{key}_limit"]
        if np.isfinite(order):
            comps.append(Comparison(
                statement=f"chain -> continuum: observed order of {key} in 1/N at L' = {p['L']} (forces are O(b^2))",
                paper="(not in the paper)", ours=order, uncertainty=None,
                method=f"Richardson from N = {geometric}; limit {limit:.6g}",
                agrees=v[f"{key}_order"]))
        else:  # differences change sign: no clean power law; say how converged the finest pair is
            y = cols[key][sel]
            comps.append(Comparison(
                statement=f"chain -> continuum: {key} converges as N grows at L' = {p['L']} (relative change "
                          "between the two finest chains; the differences change sign, so no order is fitted)",
                paper="(not in the paper)", ours=meta[f"{key}_finest_change"],
                uncertainty=float(cols[f"{key}_err"][sel][-1] / y[-1]),
                method=f"N = {geometric}", agrees=v[f"{key}_converges"]))
    for key in QUANTITIES:
        slope = float(np.polyfit(np.log(N[sel]), np.log(np.maximum(err_sel[key], 1e-300)), 1)[0])
        meta[f"{key}_slope_vs_continuum"] = slope
        comps.append(Comparison(
            statement=f"chain -> continuum at L' = {p['L']}: {key} of the finest chain (N = {int(N[-1])}) against "
                      "the rotating-state BVP",
            paper="(not in the paper)", ours=meta[f"{key}_error_finest"], uncertainty=None,
            method=f"rotating_filament(L={p['L']}) tol 1e-8: {key} = {meta[f'{key}_continuum']:.8g}; log-log slope "
                   f"of the error in N: {slope:.2f}", agrees=v[f"{key}_continuum"]))
    cols = dict(cols_all, Rc_mid_continuum=np.full(cols_all["links"].shape, meta["Rc_mid_continuum"]),
                period_continuum=np.full(cols_all["links"].shape, meta["period_continuum"]))
    return FigureData(tables={"refinement": cols}, meta=meta, comparisons=tuple(comps))


def plot(data: FigureData, stem) -> None:
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter

    t = data.tables["refinement"]
    ran = np.isfinite(t["Rc_mid"]) & np.isfinite(t["period"])  # failed runs (inf) are listed, not drawn
    t = {k: np.asarray(v)[ran] for k, v in t.items()}
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, key, lab in ((axes[0], "Rc_mid", "Rc' (middle link)"), (axes[1], "period", "P'")):
        lim = data.meta.get(f"{key}_limit")
        exact = data.meta.get(f"{key}_continuum")
        if exact is not None:
            err = np.abs(t[key] / exact - 1)
            ax.loglog(t["links"], err, "o-", label=f"|{lab} / continuum BVP - 1| (BVP: {exact:.6g})")
            ax.loglog(t["links"], err[0] * (t["links"][0] / t["links"]) ** 2, "k--", lw=0.8, label="slope -2")
            ax.set_ylabel("relative error against the continuum")
        elif lim is not None and np.isfinite(lim):
            ax.loglog(t["links"], np.abs(t[key] - lim), "o-", label=f"|{lab} - Richardson limit {lim:.5g}|")
            ax.loglog(t["links"], np.abs(t[key][0] - lim) * (t["links"][0] / t["links"]) ** 2, "k--", lw=0.8,
                      label="slope -2")
        else:
            ax.semilogx(t["links"], t[key], "o-", label=lab)
        ax.set_xlabel(f"N (b = L' rho0 / N, L' = {data.meta.get('L')})")
        ax.xaxis.set_minor_formatter(NullFormatter())  # minor labels collide within one decade
        ax.legend(fontsize=8)
    failed = data.meta.get("failed_links") or []
    fig.suptitle("bead chain -> continuum (h = 0)" + (f"; failed to run: N = {failed}" if failed else ""))
    fig.tight_layout()
    fig.savefig(stem.with_suffix(".png"), dpi=120)
    fig.savefig(stem.with_suffix(".pdf"))
