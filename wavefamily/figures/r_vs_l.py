"""Fig. RvsL: the radius of curvature at mid-length, Rc_mid(L), and the period P'(L) of the
rigidly rotating planar state (h = 0) as continuous curves from onset (L_c = 3.1269, where P'
diverges) to L = 60, by continuation of the co-rotating BVP (wavefamily.filament; the corrector
is Newton on the Chebyshev collocation of wavefamily.filament.planar_cheb, planar_branch's
default), with the planar spiral shapes at several L, and the bead-chain simulation (b = 1, the
paper's chain) at a few lengths on top (table "chain": columns L, links, Rc_mid, period; inf where the chain stays
straight)."""

from __future__ import annotations

import math
import time

import numpy as np

from wavefamily.figures._framework import Comparison, FigureData

NAME = "r_vs_l"
PAPER_LABEL = "fig:RvsL"
TITLE = "Rc_mid(L) and P'(L) of the rotating planar filament (h = 0), continuous in L"


R_PAPER = 0.05 ** (-1 / 3)  # Eq. R with the paper's beta = 0.05: R_c' = 2.7144
BETA, BETA_TOL = 0.05, 0.0005  # the paper's beta = 0.05 +- 0.0005 (its quoted uncertainty)
R_TOL = R_PAPER * BETA_TOL / BETA / 3  # that uncertainty carried to R = beta^(-1/3): 0.009
L_LEVEL_R = (10.0, 25.0)  # "levels off at L of about 20": our 1% settling length in 10 .. 25
L_LEVEL_P = (10.0, 20.0)  # "a constant value at L of about 15": our 0.1% settling length in 10 .. 20
DEV14_TOL = 0.03  # "L = 14: within 3% of the asymptotic value" (the paper's 3%)
L_C, L_C_TOL = 3.0, 0.5  # "diverges at finite L of about 3": L_c within 0.5 of 3


def verdicts(num: dict) -> dict:
    """The verdicts of the figure's comparisons from their numbers (see ``compute``).

    ``num``: the settling lengths ``Rc_level_L`` (1%) and ``P_level_L`` (0.1%), ``dev14_R``,
    ``dev14_P``, ``R_inf`` +- ``R_inf_error``, ``beta`` +- ``beta_error``, ``L_c``, the numbers of
    local extrema ``n_extrema_R`` and ``n_extrema_P`` for L > 4, and the chain's bracket of the
    onset, ``chain_straight_max`` and ``chain_moving_min`` (None where the chain runs give none).
    """
    lo, hi = num["chain_straight_max"], num["chain_moving_min"]
    return {
        "Rc_levels_off": bool(L_LEVEL_R[0] <= num["Rc_level_L"] <= L_LEVEL_R[1]),
        "P_levels_off": bool(L_LEVEL_P[0] <= num["P_level_L"] <= L_LEVEL_P[1]),
        "Rc_14": bool(num["dev14_R"] < DEV14_TOL),
        "P_14": bool(num["dev14_P"] < DEV14_TOL),
        "R_inf": bool(abs(num["R_inf"] - R_PAPER) <= num["R_inf_error"] + R_TOL),
        "beta": bool(abs(num["beta"] - BETA) <= BETA_TOL + num["beta_error"]),
        "L_c": bool(abs(num["L_c"] - L_C) < L_C_TOL),
        "Rc_non_monotonic": bool(num["n_extrema_R"] >= 1),
        "P_non_monotonic": bool(num["n_extrema_P"] >= 1),
        "chain_onset": bool(lo is not None and hi is not None and lo < num["L_c"] < hi),
    }


def params(level: str) -> dict:
    if level == "quick":
        return {"L_end": 60.0, "tol": 1e-6, "tol_check": 1e-5, "shapes": [4.0, 8.0, 14.0, 30.0, 60.0],
                "ds_max": 0.6, "extra_roots": [],
                "chain_L": [2.32, 4.18, 6.96, 13.9, 30.2], "chain_dt": 0.05, "chain_rtol": 1e-3}
    return {"L_end": 60.0, "tol": 1e-8, "tol_check": 1e-7, "shapes": [3.5, 4.0, 6.0, 8.0, 14.0, 20.0, 30.0, 60.0],
            "ds_max": 0.2, "extra_roots": [2, 3, 4],
            "chain_L": [2.32, 2.78, 3.25, 3.71, 4.18, 5.11, 6.04, 6.96, 8.36, 10.2, 12.1, 13.9, 16.2, 20.0, 25.1, 30.2],
            "chain_dt": 0.02, "chain_rtol": 1e-4}


def _branch(L_end, tol, shapes, ds_max):
    from wavefamily.filament.continuation import BranchOptions, _land, planar_branch
    from wavefamily.filament.rotating import PLANAR, RotatingOptions

    o = RotatingOptions(tol=tol)
    br = planar_branch(L_end, o, BranchOptions(ds_max=ds_max))
    pts = list(br.points)
    out = {"L": [p.L for p in pts], "omega": [p.omega for p in pts], "period": [p.period for p in pts],
           "Rc_mid": [p.Rc_mid for p in pts], "n_nodes": [p.n_nodes for p in pts],
           "status": br.status.name, "folds": list(br.folds), "max_nodes_used": br.max_nodes_used}
    lams = np.array(out["L"])

    def at(L):
        i = int(np.argmin(np.abs(lams - L)))
        j = i - 1 if i > 0 else 1
        return _land("L", pts[j], pts[i], L, PLANAR, {"h": 0.0}, o)

    out["shapes"] = {}
    for L in shapes:
        r = at(L)
        xs = np.linspace(0, 1, 600)
        st = r.state(xs)
        out["shapes"][str(L)] = {"x": st[4].tolist(), "y": st[5].tolist(), "Rc_mid": r.Rc_mid, "period": r.period}
    r14 = at(14.0)
    out["L14"] = {"Rc_mid": r14.Rc_mid, "period": r14.period, "omega": r14.omega}
    return out


def _extra_branch(k, L_end, tol):
    from wavefamily.filament.continuation import BranchOptions, planar_branch
    from wavefamily.filament.onset import onset_root
    from wavefamily.filament.rotating import RotatingOptions

    br = planar_branch(L_end, RotatingOptions(tol=tol), BranchOptions(ds_max=0.5), root=k)
    return {"L": br.lam.tolist(), "Rc_mid": br.Rc_mid.tolist(), "period": br.period.tolist(),
            "status": br.status.name, "L_onset": onset_root(k)}


def _chain_points(p: dict, ctx) -> dict:
    """Rc' and P' of the bead chain (b = 1, h = 0, 3-D) at the lengths p["chain_L"] (memoised)."""
    from wavefamily.chain.studies import StudySettings, rc_period_vs_length
    from wavefamily.figures._chain_common import points_context

    settings = StudySettings(dt=p["chain_dt"], rtol=p["chain_rtol"])
    ctx.progress(f"chain simulations at {len(p['chain_L'])} lengths")
    return rc_period_vs_length(p["chain_L"], settings=settings, memo=points_context(ctx).memo, progress=ctx.progress)


def compute(p: dict, ctx) -> FigureData:
    from wavefamily.filament.onset import critical_length

    t0 = time.perf_counter()
    L_c = critical_length()
    ctx.progress(f"planar branch to L = {p['L_end']} at tol {p['tol']}")
    b = ctx.memo({"fig": NAME, "L_end": p["L_end"], "tol": p["tol"], "shapes": p["shapes"], "ds_max": p["ds_max"]},
                 lambda: _branch(p["L_end"], p["tol"], p["shapes"], p["ds_max"]))
    ctx.progress(f"check branch at tol {p['tol_check']}")
    bc = ctx.memo({"fig": NAME, "L_end": p["L_end"], "tol": p["tol_check"], "shapes": [14.0], "ds_max": 2.0},
                  lambda: _branch(p["L_end"], p["tol_check"], [14.0], 2.0))
    # the branches born at the further zeros of D (onset_root(k), k >= 2): other rotating
    # states with larger radii (docs/filament.md, "a discrete set of scales")
    extra = {}
    for k in p.get("extra_roots", []):
        ctx.progress(f"branch k = {k} (born at zero {k} of D)")
        extra[k] = ctx.memo({"fig": NAME, "root": k, "L_end": p["L_end"], "tol": p["tol"]},
                            lambda k=k: _extra_branch(k, p["L_end"], p["tol"]))
    chain = _chain_points(p, ctx)
    L = np.array(b["L"])
    P = np.array(b["period"])
    Rc = np.array(b["Rc_mid"])
    # asymptote: far from both ends the state is the rotating circle of Sec. Circular Orbits
    # with alpha = 0, so P' = 2 pi R (Eq. Pdimensionless) and R = Rc; P' converges much faster
    # in L than Rc_mid (a global versus a local quantity), so R_inf = P'(L_end) / 2 pi.
    far = L >= L[-1] - 10.0
    R_inf = float(P[-1] / (2 * math.pi))
    dR_trunc = float((P[far].max() - P[far].min()) / (2 * math.pi))
    dR_local = abs(float(Rc[-1]) - R_inf)
    dR_tol = abs(b["L14"]["Rc_mid"] - bc["L14"]["Rc_mid"])
    dR = dR_trunc + dR_local + dR_tol
    P_inf = float(P[-1])
    dP = float(P[far].max() - P[far].min()) + abs(b["L14"]["period"] - bc["L14"]["period"])
    beta = R_inf**-3
    dbeta = 3 * beta * dR / R_inf

    def settle(y, y_inf, eps):
        bad = np.nonzero(np.abs(y - y_inf) > eps * abs(y_inf))[0]
        return float(L[bad[-1] + 1]) if bad.size and bad[-1] + 1 < L.size else float(L[0])

    L_level = {e: settle(Rc, R_inf, e) for e in (0.03, 0.01, 0.001)}
    P_level = {e: settle(P, P_inf, e) for e in (0.03, 0.01, 0.001)}
    Rc14, P14 = b["L14"]["Rc_mid"], b["L14"]["period"]
    dev14_R = abs(Rc14 - R_inf) / R_inf
    dev14_P = abs(P14 - P_inf) / P_inf
    mid = L > 4.0
    dR_sign = np.sign(np.diff(Rc[mid]))
    n_extrema_R = int(np.sum(dR_sign[1:] * dR_sign[:-1] < 0))
    dP_sign = np.sign(np.diff(P[mid]))
    n_extrema_P = int(np.sum(dP_sign[1:] * dP_sign[:-1] < 0))
    method = (f"pseudo-arclength continuation of the co-rotating BVP (Eq. R2), Chebyshev collocation "
              f"(filament.planar_cheb, coefficient tail 1e-3 tol) at tol {p['tol']}, {len(L)} states, L_c = {L_c:.10f}")
    moving = np.isfinite(chain["period"])
    bracket = (~moving).any() and moving.any()
    # the numbers, then the verdicts from them (verdicts), then the comparisons
    num = {"Rc_level_L": L_level[0.01], "P_level_L": P_level[0.001], "dev14_R": float(dev14_R),
           "dev14_P": float(dev14_P), "R_inf": R_inf, "R_inf_error": float(dR), "beta": float(beta),
           "beta_error": float(dbeta), "L_c": float(L_c), "n_extrema_R": n_extrema_R, "n_extrema_P": n_extrema_P,
           "chain_straight_max": float(chain["L"][~moving].max()) if bracket else None,
           "chain_moving_min": float(chain["L"][moving].min()) if bracket else None}
    v = verdicts(num)
    comps = (
        Comparison("Fig. RvsL(a): Rc_mid(L) levels off at L of about 20 (we: last L with |Rc_mid - R_inf| > 1%)",
                   "L ~ 20", L_level[0.01], float(np.max(np.diff(L))), method,
                   v["Rc_levels_off"]),
        Comparison("Fig. RvsL(b): P'(L) decreases to a constant value at L of about 15 (we: last L with |P' - P'_inf| > 0.1%)",
                   "L ~ 15", P_level[0.001], float(np.max(np.diff(L))), method,
                   v["P_levels_off"]),
        Comparison("L = 14: Rc_mid within 3% of its asymptotic value", "< 3%", dev14_R, dR / R_inf,
                   "solve at L = 14 vs R_inf = P'_inf / 2 pi", v["Rc_14"]),
        Comparison("L = 14: P' within 3% of its asymptotic value", "< 3%", dev14_P, dP / P_inf,
                   "solve at L = 14 vs P'(L = 60)", v["P_14"]),
        Comparison("asymptotic R_c' = R_c/rho0 at h = 0 (Eq. R: beta^(-1/3))", "0.05^(-1/3) = 2.7144 (+-0.009)",
                   R_inf, dR, "P'(L_end)/2 pi; error: spread of P' over the last 10 of L + |Rc_mid(L_end) - R_inf| + tol change",
                   v["R_inf"]),
        Comparison("Eq. R: beta = (R_c'/1)^(-3) from the numerical solution", "0.05 +- 0.0005", beta, dbeta,
                   "beta = R_inf^-3", v["beta"]),
        Comparison("asymptotic period P'_inf at h = 0", "-", P_inf, dP, method, None),
        Comparison("period diverges at finite L of about 3", "L ~ 3", L_c, 1e-14,
                   "critical_length() (see figure onset)", v["L_c"]),
        Comparison("Rc_mid(L) non-monotonic (number of local extrema for L > 4)", "non-monotonic",
                   n_extrema_R, None, method, v["Rc_non_monotonic"]),
        Comparison("P'(L) slightly non-monotonic (number of local extrema for L > 4)", "slightly non-monotonic",
                   n_extrema_P, None, method, v["P_non_monotonic"]),
    )
    meta = {
        "L_c": L_c, "R_inf": R_inf, "R_inf_error": dR, "P_inf": P_inf, "P_inf_error": dP, "beta": beta,
        "beta_error": dbeta, "Rc_level_L": {str(k): v for k, v in L_level.items()},
        "P_level_L": {str(k): v for k, v in P_level.items()}, "Rc_14": Rc14, "P_14": P14,
        "dev14_R": dev14_R, "dev14_P": dev14_P, "Rc_min": float(Rc[mid].min()), "P_min": float(P[mid].min()),
        "L_at_P_min": float(L[mid][np.argmin(P[mid])]), "L_at_Rc_max": float(L[mid][np.argmax(Rc[mid])]),
        "Rc_max": float(Rc[mid].max()), "folds": b["folds"], "branch_status": b["status"],
        "max_nodes_used": b["max_nodes_used"], "n_points": int(L.size),
        "tol_change_Rc14": dR_tol, "verdict_numbers": num,
        "level_note": ("quick: solve_bvp tol 1e-6 (error check at 1e-5), 5 shapes, primary branch only; full: "
                       "tol 1e-8 (check 1e-7), 8 shapes, and the branches from the 2nd-4th zeros of D; "
                       "both continue to L = 60"),
        "seconds": time.perf_counter() - t0,
    }
    comps += (
        Comparison("chain simulation (b = 1): straight and static below L of about 3", "L ~ 3",
                   f"straight at L <= {chain['L'][~moving].max():.3g}, moving at L >= {chain['L'][moving].min():.3g}"
                   if (~moving).any() and moving.any() else "no bracket", None,
                   f"SBDF2 dt {p['chain_dt']}, to steady state (rtol {p['chain_rtol']})",
                   v["chain_onset"]),
    )
    tables = {"chain": {k: chain[k] for k in ("L", "links", "Rc_mid", "period")},
              "branch": {"L": L, "Rc_mid": Rc, "period": P, "omega": np.array(b["omega"]),
                         "n_nodes": np.array(b["n_nodes"], dtype=float)}}
    for k, s in b["shapes"].items():
        tables[f"shape_L{float(k):g}"] = {"x": np.array(s["x"]), "y": np.array(s["y"])}
    for k, e in extra.items():
        tables[f"branch_root{k}"] = {"L": np.array(e["L"]), "Rc_mid": np.array(e["Rc_mid"]),
                                     "period": np.array(e["period"])}
        meta[f"root{k}"] = {"L_onset": e["L_onset"], "P_end": e["period"][-1], "R_from_P": e["period"][-1] / (2 * math.pi),
                            "Rc_mid_end": e["Rc_mid"][-1], "status": e["status"]}
    return FigureData(tables=tables, meta=meta, comparisons=comps)


def plot(data: FigureData, stem) -> None:
    import matplotlib.pyplot as plt

    b = data.tables["branch"]
    m = data.meta
    chain = data.tables.get("chain")
    fig, axes = plt.subplots(2, 3, figsize=(14, 8.2))
    ax = axes[0]
    ax[0].plot(b["L"], b["Rc_mid"], "-", label="primary branch (BVP)")
    ax[0].axhline(m["R_inf"], color="grey", ls=":", lw=0.8, label=f"R_inf = {m['R_inf']:.5f}")
    ax[1].plot(b["L"], b["period"], "-", label="primary branch (BVP)")
    ax[1].axhline(m["P_inf"], color="grey", ls=":", lw=0.8, label=f"P'_inf = {m['P_inf']:.5f}")
    ax[1].axvline(m["L_c"], color="k", ls=":", lw=0.8, label=f"L_c = {m['L_c']:.5f}")
    for j, name in enumerate(sorted(k for k in data.tables if k.startswith("branch_root"))):
        e = data.tables[name]
        lab = f"branch k = {name[11:]} (unstable)"
        col = ("C2", "C4", "C5", "C6", "C8")[j % 5]
        ax[0].plot(e["L"], e["Rc_mid"], "--", lw=0.9, color=col, label=lab)
        ax[1].plot(e["L"], e["period"], "--", lw=0.9, color=col, label=lab)
    if chain is not None and len(chain.get("L", [])):
        ok = np.isfinite(chain["period"]) & np.isfinite(chain["Rc_mid"])
        ax[0].plot(chain["L"][ok], chain["Rc_mid"][ok], "k+", ms=7, label="bead chain, b = 1 (moving)")
        ax[1].plot(chain["L"][ok], chain["period"][ok], "k+", ms=7, label="bead chain, b = 1 (moving)")
        ax[1].plot(chain["L"][~ok], np.zeros((~ok).sum()), "kx", ms=6, label="bead chain: straight, static")
    ax[0].set_ylim(0, 1.4 * max([m["Rc_max"]] + [v["R_from_P"] for k, v in m.items() if k.startswith("root")]))
    ax[0].set_xlabel("L / rho0")
    ax[0].set_ylabel("Rc_mid / rho0")
    ax[0].set_title("(a) radius of curvature at L/2")
    ax[1].set_ylim(0, 4 * m["P_inf"])  # branches k >= 2 settle at P' = 31, 41, 50
    ax[1].set_xlabel("L / rho0")
    ax[1].set_ylabel("P' = P omega0")
    ax[1].set_title("(b) period")
    for a in ax[:2]:
        a.legend(fontsize=7, loc="upper right")
    shapes = sorted((float(k.split("shape_L")[1]), v) for k, v in data.tables.items() if k.startswith("shape_L"))
    for j, (L, s) in enumerate(shapes):
        ax[2].plot(s["x"], s["y"], "-", lw=1, color=f"C{j}", label=f"L = {L:g}")
        ax[2].plot(s["x"][-1:], s["y"][-1:], "o", ms=3, color=f"C{j}")
    ax[2].plot([0], [0], "k^", ms=6)
    ax[2].set_aspect("equal")
    ax[2].set_title("(c) rotating planar shapes (tether at origin)")
    ax[2].legend(fontsize=7)
    # (d), (e): the primary branch alone, zoomed on its asymptotes, where the paper's features
    # are: Rc_mid's non-monotonic levelling off (max above R_inf near L = 14, then a damped
    # oscillation) and the dip of P' (its minimum near L = 5) before it settles below P'_inf
    zb = axes[1]
    L = np.asarray(b["L"])
    Rc = np.asarray(b["Rc_mid"])
    P = np.asarray(b["period"])
    sel = L >= 6.0
    zb[0].plot(L[sel], Rc[sel], "-", color="C0", label="primary branch (BVP)")
    zb[0].axhline(m["R_inf"], color="grey", ls=":", lw=0.8, label=f"R_inf = {m['R_inf']:.5f}")
    if chain is not None and len(chain.get("L", [])):
        ok = np.isfinite(chain["Rc_mid"]) & (np.asarray(chain["L"]) >= 6.0)
        zb[0].plot(np.asarray(chain["L"])[ok], np.asarray(chain["Rc_mid"])[ok], "k+", ms=7, label="bead chain, b = 1")
    dev = max(float(np.max(np.abs(Rc[L >= 10.0] - m["R_inf"]))) if np.any(L >= 10.0) else 0.1, 1e-3)
    zb[0].set_ylim(m["R_inf"] - 1.6 * dev, m["R_inf"] + 1.6 * dev)
    zb[0].set_xlabel("L / rho0")
    zb[0].set_ylabel("Rc_mid / rho0")
    zb[0].set_title("(d) zoom of (a): primary branch near R_inf")
    zb[0].legend(fontsize=7, loc="lower right")
    selp = L >= 4.0
    zb[1].plot(L[selp], P[selp], "-", color="C0", label="primary branch (BVP)")
    zb[1].axhline(m["P_inf"], color="grey", ls=":", lw=0.8, label=f"P'_inf = {m['P_inf']:.5f}")
    zb[1].plot([m["L_at_P_min"]], [m["P_min"]], "v", color="C3", ms=6,
               label=f"min P' = {m['P_min']:.4f} at L = {m['L_at_P_min']:.3g}")
    lo, hi = float(np.min(P[selp])), float(np.max(P[L >= 8.0])) if np.any(L >= 8.0) else m["P_inf"]
    pad = 0.08 * (max(hi, m["P_inf"]) - lo)
    zb[1].set_ylim(lo - pad, max(hi, m["P_inf"]) + pad)
    zb[1].set_xlabel("L / rho0")
    zb[1].set_ylabel("P' = P omega0")
    zb[1].set_title("(e) zoom of (b): the dip of P' and its approach to P'_inf")
    zb[1].legend(fontsize=7, loc="lower right")
    # (f): relative approach to the asymptotes on a log scale
    # (P'_inf is P'(L_end) and R_inf = P'_inf / 2 pi, so the last 5 of L carry no information)
    far = (L >= 6.0) & (L <= L[-1] - 5.0)
    zb[2].semilogy(L[far], np.abs(Rc[far] / m["R_inf"] - 1), "-", label="|Rc_mid / R_inf - 1|")
    zb[2].semilogy(L[far], np.abs(P[far] / m["P_inf"] - 1), "-", label="|P' / P'_inf - 1|")
    zb[2].set_xlabel("L / rho0")
    zb[2].set_title("(f) approach to the asymptotes (primary branch)")
    zb[2].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(str(stem) + ".png", dpi=130)
    fig.savefig(str(stem) + ".pdf")
    plt.close(fig)
