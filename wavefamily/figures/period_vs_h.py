"""Fig. PeriodVSh: (a) P' = omega0 P against h for 64 and 128 links; (b) P' predicted by
Eq. PvsRc, P' = 2 pi R_c' sqrt(1 - alpha^2), from the measured R_c' with the measured alpha and
with the paper's alpha = h, against the measured P'.  Uses the same simulation points as
Fig. RadCurvVSh (shared cache).
"""

from __future__ import annotations

import numpy as np

from wavefamily.figures import rad_curv_vs_h
from wavefamily.figures._chain_common import run_note, table
from wavefamily.figures._framework import Comparison, FigureData

NAME = "period_vs_h"
PAPER_LABEL = "fig:PeriodVSh"
TITLE = "P' vs h (a) for 64 and 128 links and (b) against Eq. PvsRc from the measured Rc' and alpha"


PVSRC_TOL = 0.03  # Eq. PvsRc "excellent agreement within finite-size effects": within 3% relative
LINKS_TOL = 0.02  # "good agreement" of P' for the two chain sizes: within 2% relative


def verdicts(num: dict) -> dict:
    """The verdicts of the figure's comparisons from their numbers (see ``compute``).

    ``num``: ``PvsRc_dev`` and ``PvsRc_h_dev`` (max relative deviation of Eq. PvsRc from the
    measured P', with the measured alpha and with alpha = h) and ``P_links_rel`` (max relative
    difference of P' between the two chain sizes); a number the run did not produce is absent,
    and so is its verdict.
    """
    v = {}
    if "PvsRc_dev" in num:
        v["PvsRc"] = bool(num["PvsRc_dev"] < PVSRC_TOL)
    if "PvsRc_h_dev" in num:
        v["PvsRc_alpha_h"] = bool(num["PvsRc_h_dev"] < PVSRC_TOL)
    if "P_links_rel" in num:
        v["P_links"] = bool(num["P_links_rel"] < LINKS_TOL)
    return v


def params(level: str) -> dict:
    return rad_curv_vs_h.params(level)  # the same points: one simulation serves both figures


def compute(p: dict, ctx) -> FigureData:
    cols = table(rad_curv_vs_h.sweep_points(p, ctx))
    alpha = np.clip(cols["alpha"], -1.0, 1.0)
    cols["P_pred"] = 2 * np.pi * cols["Rc_mid"] * np.sqrt(1 - alpha**2)  # Eq. PvsRc
    # propagated: dP/P = dRc/Rc + alpha dalpha / (1 - alpha^2)
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = cols["Rc_mid_err"] / cols["Rc_mid"] + np.abs(alpha) * cols["alpha_err"] / (1 - alpha**2)
    cols["P_pred_err"] = np.where(np.isfinite(rel), cols["P_pred"] * rel, np.inf)
    cols["P_pred_h"] = 2 * np.pi * cols["Rc_mid"] * np.sqrt(1 - cols["h"] ** 2)  # Eq. PvsRc with the paper's alpha = h
    ok = cols["ok"] == 1
    comps = []
    N0 = 64 if 64 in p["links"] else p["links"][0]  # the paper's panel (b) uses 64 links
    hs = sorted(set(cols["h"][ok & (cols["links"] == N0)].tolist()))
    keep = hs[:-2] if len(hs) > 3 else hs  # the paper omits the highest two h (finite size)
    sel = ok & (cols["links"] == N0) & np.isin(cols["h"], keep)
    dev = np.abs(cols["P_pred"][sel] / cols["period"][sel] - 1)
    dev_h = np.abs(cols["P_pred_h"][sel] / cols["period"][sel] - 1)
    num = {}  # the numbers, then the verdicts from them (verdicts), then the comparisons
    if dev.size:
        num["PvsRc_dev"], num["PvsRc_h_dev"] = float(dev.max()), float(dev_h.max())
    both, rel = [], []
    if len(p["links"]) == 2:
        both = [h for h in p["h"] if np.count_nonzero(ok & (cols["h"] == h)) == 2]
        rel = [abs(cols["period"][(cols["h"] == h) & (cols["links"] == p["links"][0])][0] /
                   cols["period"][(cols["h"] == h) & (cols["links"] == p["links"][1])][0] - 1) for h in both]
        if rel:
            num["P_links_rel"] = float(max(rel))
    v = verdicts(num)
    if dev.size:
        comps.append(Comparison(
            statement=f"Eq. PvsRc P' = 2 pi Rc' sqrt(1 - alpha^2) holds ({N0} links, h in {keep}): max relative deviation",
            paper="excellent agreement within finite-size effects", ours=num["PvsRc_dev"],
            uncertainty=float(np.max(cols["P_pred_err"][sel] / cols["period"][sel])),
            method="measured Rc_mid, alpha and P' of the same runs", agrees=v["PvsRc"]))
        comps.append(Comparison(
            statement=f"Eq. PvsRc with the paper's alpha = h ({N0} links, h in {keep}): max relative deviation",
            paper="excellent agreement within finite-size effects", ours=num["PvsRc_h_dev"],
            uncertainty=float(np.max(cols["Rc_mid_err"][sel] / cols["Rc_mid"][sel])),
            method="measured Rc_mid and P', alpha set to h", agrees=v["PvsRc_alpha_h"]))
    if "P_links_rel" in num:
        comps.append(Comparison(
            statement=f"P' agrees for both chain sizes ({p['links'][0]}, {p['links'][1]}) at all h: max relative difference",
            paper="good agreement", ours=num["P_links_rel"], uncertainty=None, method=f"h in {both}",
            agrees=v["P_links"]))
    meta = {"level_note": (
            "quick: h in {0, 0.3, 0.6, 0.9} only, SBDF2 dt = 0.05" if len(p["h"]) <= 4 else
             "full: 64 and 128 links, h = 0 .. 0.9 step 0.05"),
            "run": run_note(p), "verdict_numbers": num}
    return FigureData(tables={"points": cols}, meta=meta, comparisons=tuple(comps))


def plot(data: FigureData, stem) -> None:
    import matplotlib.pyplot as plt

    t = data.tables["points"]
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
    Ns = sorted(set(t["links"].tolist()))
    for N, mk, col in zip(Ns, ("o", "+"), ("blue", "red")):
        sel = (t["links"] == N) & (t["ok"] == 1)
        a.errorbar(t["h"][sel], t["period"][sel], yerr=t["period_err"][sel], fmt=mk, color=col, ms=7,
                   mfc="none", label=f"{int(N)} links")
    N0 = 64 if 64 in Ns else Ns[0]
    sel = (t["links"] == N0) & (t["ok"] == 1)
    b.plot(t["h"][sel], t["P_pred"][sel], "^", color="green", label="Eq. PvsRc, measured Rc' and alpha")
    if "P_pred_h" in t:
        b.plot(t["h"][sel], t["P_pred_h"][sel], "x", color="purple", ms=7, label="Eq. PvsRc, measured Rc', alpha = h")
    b.plot(t["h"][sel], t["period"][sel], "o", color="blue", mfc="none", label="measured P'")
    for ax, lab in ((a, "(a)"), (b, f"(b) {int(N0)} links")):
        ax.set_xlabel("h = alpha")
        ax.set_ylabel("P' = omega0 P")
        ax.set_title(f"Fig. PeriodVSh {lab}")
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(stem.with_suffix(".png"), dpi=120)
    fig.savefig(stem.with_suffix(".pdf"))
