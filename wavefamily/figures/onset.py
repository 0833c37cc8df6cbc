"""Onset of motion: the spectrum of the straight tethered filament against L, the onset
function D(L) whose first zero is L_c, and the diverging period of the rotating states near
onset (P' ~ 2 pi sqrt(c2 / (L - L_c)))."""

from __future__ import annotations

import math
import time

import numpy as np

from wavefamily.figures._framework import Comparison, FigureData

NAME = "onset"
PAPER_LABEL = None
TITLE = "Spectrum of the straight tethered filament, the critical length L_c and the period at onset"

# The literature threshold is compared in docs/filament.md (f_c = L_c^3 in f L^3/kappa units,
# Eq. scaling: rho0^3 = C/f_k so f_k L^3 / C = (L/rho0)^3); no numeric value could be read
# from the sources available, so none is hard-coded here.


L_C, L_C_TOL = 3.0, 0.5  # "period diverges at finite L of about 3": L_c within 0.5 of 3


def verdicts(num: dict) -> dict:
    """The verdict of the figure's comparison from its number ``L_c`` (see ``compute``)."""
    return {"L_c": bool(abs(num["L_c"] - L_C) < L_C_TOL)}


def params(level: str) -> dict:
    if level == "quick":
        return {"L": [float(v) for v in np.linspace(1.0, 8.0, 57)], "n": 40, "k": 5,
                "omegas": [0.005, 0.01, 0.02, 0.04, 0.08], "tol": 1e-8}
    return {"L": [float(v) for v in np.linspace(0.5, 12.0, 231)], "n": 64, "k": 8,
            "omegas": [0.0025, 0.005, 0.01, 0.02, 0.04, 0.08, 0.16], "tol": 1e-10}


def compute(p: dict, ctx) -> FigureData:
    from wavefamily.filament.continuation import onset_state
    from wavefamily.filament.onset import (critical_length, curvature_spectrum, onset_function_airy,
                                           onset_function_collocation)
    from wavefamily.filament.rotating import RotatingOptions

    t0 = time.perf_counter()
    ra = critical_length("airy", full_result=True)
    rc = critical_length("collocation", full_result=True)
    ctx.progress(f"L_c = {ra.L_c:.15f} (airy), {rc.L_c:.15f} (collocation)")
    Ls = np.array(p["L"])
    k = p["k"]
    spec_re = np.zeros((Ls.size, k))
    spec_im = np.zeros((Ls.size, k))
    D = np.zeros(Ls.size)
    for i, L in enumerate(Ls):
        w = curvature_spectrum(L, n=p["n"], k=k)
        # fewer than k resolved eigenvalues can come back at small L: pad with NaN (not plotted)
        spec_re[i], spec_im[i] = np.nan, np.nan
        spec_re[i, : w.size], spec_im[i, : w.size] = w.real, w.imag
        D[i] = onset_function_collocation(L, n=32)
    n_unstable = np.nan_to_num(spec_re, nan=-1.0).__gt__(1e-9).sum(axis=1)
    # D of the closed form on a few points: the curve and the closed form agree
    check_L = [2.0, 3.0, 5.0]
    D_gap = max(abs(float(onset_function_airy(L)) - onset_function_collocation(L, 32)) for L in check_L)
    # zeros of D beyond the first: where further eigenvalues cross zero
    roots = []
    for a, b, da, db in zip(Ls[:-1], Ls[1:], D[:-1], D[1:]):
        if da * db < 0:
            roots.append(float(critical_length("collocation", bracket=(a, b))))
    # rotating states near onset: Omega fixed, L unknown
    opts = RotatingOptions(tol=p["tol"])
    om, dL, Rc = [], [], []
    for w in p["omegas"]:
        v = ctx.memo({"fig": NAME, "omega": w, "tol": p["tol"]},
                     lambda w=w: (lambda r: {"L": r.L, "Rc": r.Rc_mid, "ok": r.ok})(onset_state(w, opts)))
        if v["ok"]:
            om.append(w)
            dL.append(v["L"] - ra.L_c)
            Rc.append(v["Rc"])
    om, dL = np.array(om), np.array(dL)
    period = 2 * np.pi / om
    # fit log P' = log A + s log(L - L_c) on the two smallest Omega
    slope = float(np.polyfit(np.log(dL[:3]), np.log(period[:3]), 1)[0])
    c2 = float(np.polyfit(om[:3] ** 2, dL[:3], 1)[0])
    prefactor = 2 * math.pi * math.sqrt(c2)
    num = {"L_c": float(ra.L_c)}  # the number, then the verdict from it (verdicts)
    v = verdicts(num)
    comps = (
        Comparison("period diverges at finite L (Fig. RvsL(b)); below it the straight line is static",
                   "L of about 3", ra.L_c, ra.error_bound,
                   "first zero of the Airy/Scorer determinant D(L) (mpmath 40 digits); Chebyshev collocation agrees to "
                   f"{abs(ra.L_c - rc.L_c):.1e}", v["L_c"]),
        Comparison("period at onset P' ~ (L - L_c)^(-1/2) (drift bifurcation; not stated in the paper)", "-",
                   slope, abs(slope + 0.5), f"log-log fit of P' = 2 pi/Omega on the 3 smallest Omega of {[float(v) for v in om]}", None),
    )
    meta = {
        "L_c_airy": ra.L_c, "L_c_collocation": rc.L_c, "L_c_error_bound": ra.error_bound,
        "methods_differ_by": abs(ra.L_c - rc.L_c), "f_c": ra.f_c, "D_closed_form_vs_collocation": D_gap,
        "zero_crossings": roots, "onset_c2": c2, "period_prefactor": prefactor, "period_slope": slope,
        "level_note": ("quick: 57 lengths in [1, 8], n = 40, 5 onset states at tol 1e-8; full: 231 lengths in "
                       "[0.5, 12], n = 64, 7 onset states at tol 1e-10"),
        "seconds": time.perf_counter() - t0, "verdict_numbers": num,
    }
    tables = {"spectrum": {"L": Ls, "n_unstable": n_unstable.astype(float), "D": D,
                           **{f"re{j}": spec_re[:, j] for j in range(k)},
                           **{f"im{j}": spec_im[:, j] for j in range(k)}},
              "near_onset": {"omega": om, "L_minus_Lc": dL, "period": period, "Rc_mid": np.array(Rc)}}
    return FigureData(tables=tables, meta=meta, comparisons=comps)


def plot(data: FigureData, stem) -> None:
    import matplotlib.pyplot as plt

    s = data.tables["spectrum"]
    m = data.meta
    fig, ax = plt.subplots(1, 3, figsize=(13, 4))
    k = sum(1 for c in s if c.startswith("re"))
    for j in range(k):
        re = s[f"re{j}"]
        ax[0].plot(s["L"], np.sign(re) * np.log10(1 + np.abs(re)), ".", ms=2.5, color=f"C{j % 10}")
    ax[0].axhline(0, color="k", lw=0.6)
    ax[0].axvline(m["L_c_airy"], color="r", ls="--", lw=0.8, label=f"L_c = {m['L_c_airy']:.10f}")
    for r in m["zero_crossings"]:
        ax[0].axvline(r, color="grey", ls=":", lw=0.8)
    ax[0].set_xlabel("L / rho0")
    ax[0].set_ylabel("sign(Re lambda) log10(1 + |Re lambda|)")
    ax[0].set_title("(a) eigenvalues of the curvature problem\n(the hinge zero mode is removed)")
    ax[0].legend(fontsize=8)
    ax[1].plot(s["L"], s["D"], "-")
    ax[1].axhline(0, color="k", lw=0.6)
    ax[1].axvline(m["L_c_airy"], color="r", ls="--", lw=0.8)
    ax[1].set_xlabel("L / rho0")
    ax[1].set_ylabel("D(L) = phi(0)")
    ax[1].set_title("(b) onset function: zeros = double zero eigenvalue")
    n = data.tables["near_onset"]
    ax[2].loglog(n["L_minus_Lc"], n["period"], "o", label="rotating states (BVP)")
    xx = np.geomspace(n["L_minus_Lc"].min(), n["L_minus_Lc"].max(), 50)
    ax[2].loglog(xx, m["period_prefactor"] * xx**-0.5, "-", lw=0.8,
                 label=f"2 pi sqrt(c2/(L-L_c)), c2 = {m['onset_c2']:.4f}")
    ax[2].set_xlabel("L - L_c")
    ax[2].set_ylabel("P'")
    ax[2].set_title(f"(c) period at onset, slope {m['period_slope']:.4f}")
    ax[2].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(str(stem) + ".png", dpi=130)
    fig.savefig(str(stem) + ".pdf")
    plt.close(fig)
