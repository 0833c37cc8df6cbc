"""Fig. RadCurvVSh: R_c' = R_c / rho0 at the middle link against h, 64 and 128 links, no wall.

Also checks beta = R_c'^(-3) at h = 0 (Eq. R) against the paper's 0.05 +- 0.0005, the paper's
alpha = h, "R_c is nearly constant for h < 0.7" and "64 links very close to 128 except at the
highest h".
"""

from __future__ import annotations

import numpy as np

from wavefamily.chain.studies import beta_from_point, h_sweep
from wavefamily.figures._chain_common import points_context, run_note, settings_of, table
from wavefamily.figures._framework import Comparison, FigureData

NAME = "rad_curv_vs_h"
PAPER_LABEL = "fig:RadCurvVSh"
TITLE = "Rc' at the middle link vs h (bead chain, 64 and 128 links, no wall)"


BETA, BETA_TOL = 0.05, 0.0005  # Eq. R: the paper's beta = 0.05 +- 0.0005 (its quoted uncertainty)
ALPHA_TOL = 0.02   # max |alpha - h|: the paper's "alpha = h" read as within 0.02 (finite-size effects)
SPREAD_TOL = 0.1   # "nearly constant": (max - min) / mean of Rc' below 10% for h < 0.7
LINKS_TOL = 0.02   # "very close": 64 and 128 links within 2% relative below the two highest h


def verdicts(num: dict) -> dict:
    """The verdicts of the figure's comparisons from their numbers (see ``compute``).

    ``num``: ``links`` (the chain sizes), ``beta_N`` and ``beta_err_N`` (at h = 0),
    ``alpha_minus_h_N`` (max |alpha - h|), ``Rc_spread_N`` (h < 0.7) and ``Rc_links_rel``
    (max relative difference of Rc' between the two chain sizes); a number the run did not
    produce is absent, and so is its verdict.
    """
    v = {}
    for N in num["links"]:
        if f"beta_{N}" in num:
            v[f"beta_{N}"] = bool(abs(num[f"beta_{N}"] - BETA) <= BETA_TOL + num[f"beta_err_{N}"])
    for N in num["links"]:
        if f"alpha_minus_h_{N}" in num:
            v[f"alpha_eq_h_{N}"] = bool(num[f"alpha_minus_h_{N}"] < ALPHA_TOL)
        if f"Rc_spread_{N}" in num:
            v[f"Rc_constant_{N}"] = bool(num[f"Rc_spread_{N}"] < SPREAD_TOL)
    if "Rc_links_rel" in num:
        v["links_close"] = bool(num["Rc_links_rel"] < LINKS_TOL)
    return v


def params(level: str) -> dict:
    if level == "quick":
        return {"links": [64, 128], "h": [0.0, 0.3, 0.6, 0.9], "integrator": "sbdf2", "dt": 0.05,
                "t_max": 1500.0, "window": 100.0, "rtol": 1e-3, "seed": 0}
    return {"links": [64, 128], "h": [round(0.05 * i, 2) for i in range(0, 19)], "integrator": "sbdf2",
            "dt": 0.02, "t_max": 6000.0, "window": 150.0, "rtol": 1e-4, "seed": 0}


def sweep_points(p: dict, ctx) -> list[dict]:
    pts_ctx = points_context(ctx)
    out = []
    for N in p["links"]:
        out += h_sweep(p["h"], links=N, settings=settings_of(p), memo=pts_ctx.memo, progress=ctx.progress)
    return out


def compute(p: dict, ctx) -> FigureData:
    pts = sweep_points(p, ctx)
    cols = table(pts)
    comps = []
    N_small, N_big = p["links"][0], p["links"][-1]
    num = {"links": [int(N) for N in p["links"]]}
    # the numbers first, then the verdicts from them (verdicts), then the comparisons
    # beta from the paper's chain lengths only (finite-size effects: 32 links give 0.0476)
    h0 = [q for q in pts if q["h"] == 0.0 and q["status"] == "steady" and q["links"] >= 64]
    for q in h0:
        step_err = 1e-4 if p["dt"] >= 0.05 else 2e-5  # relative Rc' error of SBDF2 (bench_chain)
        beta, berr = beta_from_point(dict(q, Rc_mid_err=q["Rc_mid_err"] + step_err * q["Rc_mid"]))
        num[f"beta_{q['links']}"], num[f"beta_err_{q['links']}"] = float(beta), float(berr)
    ok = cols["ok"] == 1
    for N in p["links"]:
        sel = ok & (cols["links"] == N)
        if np.count_nonzero(sel):
            num[f"alpha_minus_h_{N}"] = float(np.max(np.abs(cols["alpha"][sel] - cols["h"][sel])))
        low = sel & (cols["h"] < 0.7)
        if np.count_nonzero(low) >= 2:
            rc = cols["Rc_mid"][low]
            num[f"Rc_spread_{N}"] = float((rc.max() - rc.min()) / rc.mean())
    both = [h for h in p["h"] if np.count_nonzero(ok & (cols["h"] == h)) == len(p["links"])]
    keep = both[:-2] if len(both) > 3 else both
    if len(p["links"]) == 2 and both:
        rel = [abs(cols["Rc_mid"][(cols["h"] == h) & (cols["links"] == N_small)][0] /
                   cols["Rc_mid"][(cols["h"] == h) & (cols["links"] == N_big)][0] - 1) for h in keep]
        num["Rc_links_rel"] = float(max(rel))
    v = verdicts(num)
    for q in h0:
        N = q["links"]
        comps.append(Comparison(
            statement=f"Eq. R at h = 0: beta = Rc'^-3 ({N} links)", paper="0.05 +- 0.0005",
            ours=num[f"beta_{N}"], uncertainty=num[f"beta_err_{N}"],
            method=(f"bead chain, {p['integrator']} dt = {p['dt']}, Rc' = {q['Rc_mid']:.6f} at the middle link; "
                    "uncertainty = stationarity between windows plus the step error (relative 1e-4 in Rc' at "
                    "dt = 0.05, 2e-5 at 0.02: docs/chain.md), times 3"),
            agrees=v[f"beta_{N}"]))
    for N in p["links"]:
        sel = ok & (cols["links"] == N)
        if f"alpha_minus_h_{N}" in num:
            comps.append(Comparison(
                statement=f"alpha = h (Eq. travelling with alpha = h), {N} links: max |alpha - h|",
                paper="alpha = h", ours=num[f"alpha_minus_h_{N}"], uncertainty=float(np.max(cols["alpha_err"][sel])),
                method="alpha = <t_z> over the middle half of the links and whole periods",
                agrees=v[f"alpha_eq_h_{N}"]))
        if f"Rc_spread_{N}" in num:
            low = sel & (cols["h"] < 0.7)
            comps.append(Comparison(
                statement=f"Rc is nearly constant for h < 0.7 ({N} links): (max - min) / mean of Rc'",
                paper="nearly constant", ours=num[f"Rc_spread_{N}"], uncertainty=None,
                method=f"h in {sorted(set(cols['h'][low].tolist()))}", agrees=v[f"Rc_constant_{N}"]))
    if "Rc_links_rel" in num:
        comps.append(Comparison(
            statement=f"Rc' of {N_small} links is very close to {N_big} links except at the highest h: "
                      "max relative difference below the two highest h",
            paper="very close", ours=num["Rc_links_rel"], uncertainty=None,
            method=f"h in {keep}", agrees=v["links_close"]))
    meta = {
        "level_note": ("quick: h in {0, 0.3, 0.6, 0.9} only, SBDF2 dt = 0.05 "
                       "(error ~3e-4 vs RK4 dt = 0.001), rtol 1e-3" if len(p["h"]) <= 4 else
                       "full: 64 and 128 links, h = 0 .. 0.9 step 0.05, SBDF2 dt = 0.02 (agrees with the "
                       "paper's RK4 dt = 0.001 to 5e-5, docs/chain.md), rtol 1e-4"),
        "run": run_note(p),
        "statuses": [f"N={q['links']} h={q['h']}: {q['status']}" for q in pts],
        "verdict_numbers": num,
    }
    return FigureData(tables={"points": cols}, meta=meta, comparisons=tuple(comps))


def plot(data: FigureData, stem) -> None:
    import matplotlib.pyplot as plt

    t = data.tables["points"]
    fig, ax = plt.subplots(figsize=(5.5, 4))
    for N, mk, col in zip(sorted(set(t["links"].tolist())), ("^", "+"), ("green", "red")):
        sel = (t["links"] == N) & (t["ok"] == 1)
        ax.errorbar(t["h"][sel], t["Rc_mid"][sel], yerr=t["Rc_mid_err"][sel], fmt=mk, color=col, ms=7,
                    label=f"{int(N)} links")
    ax.set_xlabel("h = alpha")
    ax.set_ylabel("R_c / rho0 (middle link)")
    ax.set_title("Fig. RadCurvVSh (bead chain)")
    ax.legend()
    fig.tight_layout()
    fig.savefig(stem.with_suffix(".png"), dpi=120)
    fig.savefig(stem.with_suffix(".pdf"))
