"""Obstacles and chaos (issue 11): lambda_max of the tethered 64-link planar filament at h = 0 near
one post at distance d and among post lattices of spacing a (and a random field), with the tip's
path and spectrum per regime.  The paper's conclusion asks whether obstacles lead to chaotic
behaviour; the REPORT row answers from this run's numbers.

Each point: :func:`wavefamily.dynamics.obstacle_study.point` (Lyapunov exponents by tangent
propagation + QR with block-average error bars, then a tip series, its Welch spectrum and its
Poincare section), memoised per point (``ctx.memo``).
"""

from __future__ import annotations

import numpy as np

from wavefamily.figures._framework import Comparison, FigureData

NAME = "obstacles_chaos"
PAPER_LABEL = None
TITLE = "Obstacles and chaos: lambda_max of the tethered filament near a post and among post lattices"

GEO_CODE = {"free": 0, "post": 1, "square": 2, "hexagonal": 3, "random": 4}
VERDICT_CODE = {"equilibrium": 0, "periodic": 1, "quasi-periodic": 2, "chaotic": 3, "contact": -1,
                "failed": -2, "unknown": -3}


ZERO_TOL, NSIGMA = 5e-3, 4.0  # classify_motion's thresholds: chaotic if lambda_1 > max(4 sigma, 0.005 omega0)


def verdicts(num: dict) -> dict:
    """The REPORT row's yes/no from its numbers: ``num["lambda_max"]``, ``num["lambda_err"]`` (one per
    point, units of omega0; NaN for a failed point).  {"chaos": True} if some point has
    lambda_max > max(NSIGMA sigma, ZERO_TOL).  The paper asks but does not answer, so the
    Comparison's ``agrees`` stays None; this is the answer, not an agreement."""
    lam = np.asarray(num["lambda_max"], float)
    err = np.asarray(num["lambda_err"], float)
    ok = np.isfinite(lam) & np.isfinite(err)
    return {"chaos": bool(np.any(lam[ok] > np.maximum(NSIGMA * err[ok], ZERO_TOL)))}


def params(level: str) -> dict:
    if level == "quick":
        # a few points, dt 0.05 (SBDF2), short averages: a coarse look in well under a minute of CPU
        return {"points": [["post", 5.0], ["square", 8.0]], "k": 1, "t_transient": 150.0, "t_max": 60.0,
                "t_series": 60.0, "dt": 0.05, "links": 64, "n_blocks": 6}
    return {"points": [["free", None]] + [["post", d] for d in (3.0, 4.0, 5.0, 6.0, 7.0, 8.0)]
            + [["square", a] for a in (6.0, 7.0, 8.0, 10.0, 12.0)] + [["hexagonal", a] for a in (7.0, 9.0)]
            + [["random", 0.02], ["random", 0.04]],
            "k": 3, "t_transient": 400.0, "t_max": 400.0, "t_series": 300.0, "dt": 0.02, "links": 64,
            "n_blocks": 8}


def compute(p: dict, ctx) -> FigureData:
    from wavefamily.dynamics.obstacle_study import point

    settings = {k: p[k] for k in ("k", "t_transient", "t_max", "t_series", "dt", "links", "n_blocks")}
    recs = []
    for i, (geo, val) in enumerate(p["points"]):
        ctx.progress(f"{geo} {val}", i, len(p["points"]))
        recs.append(ctx.memo({"geometry": geo, "value": val, **settings},
                             lambda geo=geo, val=val: point(geo, val, **settings)))
    k = p["k"]
    cols = {"geometry": np.array([GEO_CODE[r["geometry"]] for r in recs], float),
            "value": np.array([np.nan if r["value"] is None else r["value"] for r in recs], float),
            "verdict": np.array([VERDICT_CODE[r.get("verdict", "unknown")] for r in recs], float),
            "broadband": np.array([r.get("broadband", np.nan) for r in recs], float),
            "section_points": np.array([r.get("section_distinct", -1) for r in recs], float),
            "peak": np.array([(r.get("peaks") or [np.nan])[0] for r in recs], float),
            "seconds": np.array([r["seconds"] for r in recs], float)}
    for j in range(k):
        cols[f"lambda{j + 1}"] = np.array([r["lambda"][j] for r in recs], float)
        cols[f"lambda{j + 1}_err"] = np.array([r["lambda_err"][j] for r in recs], float)
    paths = {"point": [], "x": [], "z": []}
    spectra = {"point": [], "f": [], "psd": []}
    for i, r in enumerate(recs):
        for x, z in zip(r.get("tip_x", []), r.get("tip_z", [])):
            paths["point"].append(i), paths["x"].append(x), paths["z"].append(z)
        for f, s in zip(r.get("freq", []), r.get("psd", [])):
            spectra["point"].append(i), spectra["f"].append(f), spectra["psd"].append(s)
    tables = {"points": cols, "paths": {c: np.array(v, float) for c, v in paths.items()},
              "spectra": {c: np.array(v, float) for c, v in spectra.items()}}
    num = {"lambda_max": [r["lambda"][0] for r in recs], "lambda_err": [r["lambda_err"][0] for r in recs]}
    v = verdicts(num)
    chaotic = [r for r in recs if r["lambda"][0] > max(NSIGMA * r["lambda_err"][0], ZERO_TOL)]
    where = "; ".join(f"{r['geometry']} {r['value']}: lambda_max = {r['lambda'][0]:.4f} +- {r['lambda_err'][0]:.4f}"
                      for r in chaotic)
    done = [r for r in recs if np.isfinite(r["lambda"][0])]
    best = max(done, key=lambda r: r["lambda"][0]) if done else None
    ours = (f"yes: {where}" if v["chaos"] else "no point completed" if best is None else
            f"no chaos at these points (largest lambda_max = {best['lambda'][0]:.4f} +- {best['lambda_err'][0]:.4f} "
            f"omega0 at {best['geometry']} {best['value']})")
    per_point = ", ".join(f"{r['geometry']} {r['value']}: {r.get('verdict')}" for r in recs)
    comps = (Comparison(
        statement="chaos with obstacles (the paper's conclusion asks whether obstacles lead to chaotic behavior)",
        paper="open question", ours=ours, uncertainty=None,
        method=(f"{p['links']}-link planar chain, h = 0, SBDF2 dt = {p['dt']}; {k} Lyapunov exponent(s) by "
                f"tangent propagation + QR over {p['t_max']:g} time units after {p['t_transient']:g}, block "
                f"error bars; chaotic if lambda_max > max(4 sigma, 0.005 omega0). Verdicts: {per_point}"),
        agrees=None),)
    meta = {"level_note": "quick: 2 points, k = 1, short averages (dt 0.05)" if len(recs) < 5 else
            "full: posts d = 3..8, square a = 6..12, hexagonal a = 7, 9, two random fields, k = 3",
            "geometry_codes": GEO_CODE, "verdict_codes": VERDICT_CODE,
            "verdict_numbers": num,
            "statuses": [f"{r['geometry']} {r['value']}: {r['status']} {r.get('failure', '')}".strip() for r in recs]}
    return FigureData(tables=tables, meta=meta, comparisons=comps)


def plot(data: FigureData, stem) -> None:
    import matplotlib.pyplot as plt

    t = data.tables["points"]
    paths, spectra = data.tables["paths"], data.tables["spectra"]
    fig, ax = plt.subplots(2, 2, figsize=(10, 8))
    for g, mk, lab in ((1, "o", "one post (x = d)"), (2, "s", "square lattice (x = a)"),
                       (3, "^", "hexagonal lattice (x = a)"), (4, "*", "random (x = 100 density)"),
                       (0, "D", "free (x = 0)")):
        sel = t["geometry"] == g
        if np.any(sel):
            x = t["value"][sel] * (100.0 if g == 4 else 1.0)
            x = np.where(np.isnan(x), 0.0, x)
            ax[0, 0].errorbar(x, t["lambda1"][sel], yerr=t["lambda1_err"][sel], fmt=mk, mfc="none", label=lab)
    ax[0, 0].axhline(0.0, color="k", lw=0.7)
    ax[0, 0].set_xlabel("d or a (links)")
    ax[0, 0].set_ylabel(r"$\lambda_{max}/\omega_0$")
    ax[0, 0].legend(fontsize=7)
    ax[0, 0].set_title("largest Lyapunov exponent")
    n = t["geometry"].size
    for i in range(n):
        sel = paths["point"] == i
        if np.any(sel):
            ax[0, 1].plot(paths["x"][sel], paths["z"][sel], lw=0.6, label=f"pt {i}")
        sel = spectra["point"] == i
        if np.any(sel):
            ax[1, 0].semilogy(spectra["f"][sel], spectra["psd"][sel], lw=0.7, label=f"pt {i}")
    ax[0, 1].set_aspect("equal")
    ax[0, 1].set_title(r"tip path ($\rho_0$)")
    ax[1, 0].set_xlabel(r"$f/\omega_0$")
    ax[1, 0].set_title("tip power spectrum")
    ax[1, 0].set_xlim(0, 0.5)
    ax[1, 0].legend(fontsize=6)
    ax[1, 1].axis("off")
    vc = {v: k for k, v in data.meta.get("verdict_codes", {}).items()}
    gc = {v: k for k, v in data.meta.get("geometry_codes", {}).items()}
    lines = [f"pt {i}: {gc.get(int(t['geometry'][i]), '?')} {t['value'][i]:g}: "
             f"{vc.get(int(t['verdict'][i]), '?')}, lambda1 = {t['lambda1'][i]:.4f}" for i in range(n)]
    ax[1, 1].text(0.0, 1.0, "\n".join(lines), va="top", fontsize=7, family="monospace")
    fig.tight_layout()
    fig.savefig(stem.with_suffix(".png"), dpi=120)
    fig.savefig(stem.with_suffix(".pdf"))
    plt.close(fig)
