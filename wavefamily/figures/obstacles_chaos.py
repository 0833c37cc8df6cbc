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


#: the study's per-point settings (SBDF2 dt = 0.05 with the linearly implicit repulsion, which the
#: dense fields need; k = 2 exponents; scripts/obstacle_chaos_study.py uses the same at --level full)
FULL_SETTINGS = {"k": 2, "t_transient": 200.0, "t_max": 150.0, "t_series": 200.0, "dt": 0.05, "links": 64,
                 "n_blocks": 6, "treatment": "implicit"}
FULL_POINTS = ([["post", d] for d in (3.0, 3.5, 3.75, 4.0, 4.25, 4.5, 4.75, 5.0, 5.25, 5.5, 6.0, 7.0)]
               + [["square", a] for a in (6.0, 7.0, 8.0, 9.0, 10.0, 12.0)]
               + [["hexagonal", a] for a in (6.0, 7.0, 8.0, 9.0, 10.0, 12.0)]
               + [["random", rho, seed] for rho in (0.02, 0.04) for seed in (0, 1)] + [["free", None]])


def params(level: str) -> dict:
    if level == "quick":
        # three points (a post in the period-2 range, a dense square lattice that needs the implicit
        # repulsion, a random field), k = 1, short averages: a coarse look in well under a minute of CPU
        return {"points": [["post", 4.0], ["square", 6.0], ["random", 0.04, 0]],
                "settings": {"k": 1, "t_transient": 100.0, "t_max": 40.0, "t_series": 40.0, "dt": 0.05,
                             "links": 64, "n_blocks": 4, "treatment": "implicit"}}
    return {"points": FULL_POINTS, "settings": FULL_SETTINGS}


def _chaotic(r) -> bool:
    return bool(np.isfinite(r["lambda"][0]) and r["lambda"][0] > max(NSIGMA * r["lambda_err"][0], ZERO_TOL))


def regime_rows(recs) -> list:
    """One REPORT row per regime (one post, square lattice, hexagonal lattice, random field):
    (regime, chaos yes/no, where, the largest lambda_max with its error, the points' verdicts), from
    the records' numbers (lambda_max > max(NSIGMA sigma, ZERO_TOL) is chaos)."""
    rows = []
    for geo, label in (("post", "one post at distance d"), ("square", "square lattice, spacing a"),
                       ("hexagonal", "hexagonal lattice, spacing a"), ("random", "random posts, density")):
        sel = [r for r in recs if r["geometry"] == geo]
        if not sel:
            continue
        done = [r for r in sel if np.isfinite(r["lambda"][0])]
        chaotic = [r for r in done if _chaotic(r)]
        best = max(done, key=lambda r: r["lambda"][0]) if done else None
        where = ", ".join(f"{r['value']}" + (f" (seed {r.get('seed', 0)})" if geo == "random" else "") for r in chaotic)
        per = "; ".join(f"{r['value']}{'/s' + str(r.get('seed', 0)) if geo == 'random' else ''}: "
                        f"{r.get('verdict')}, {r['lambda'][0]:+.4f} +- {r['lambda_err'][0]:.4f}, "
                        f"{r.get('section_distinct')} section pts" for r in sel)
        rows.append({"regime": label, "geometry": geo, "chaos": bool(chaotic), "where": where,
                     "best": None if best is None else (best["value"], best["lambda"][0], best["lambda_err"][0]),
                     "n_failed": len(sel) - len(done), "per_point": per})
    return rows


def compute(p: dict, ctx) -> FigureData:
    from wavefamily.dynamics.obstacle_study import run_points

    settings = p["settings"]
    recs = run_points(p["points"], settings, ctx.memo,
                      progress=lambda msg, i, n: ctx.progress(msg, i, n))
    k = settings["k"]
    cols = {"geometry": np.array([GEO_CODE[r["geometry"]] for r in recs], float),
            "value": np.array([np.nan if r["value"] is None else r["value"] for r in recs], float),
            "seed": np.array([r.get("seed", 0) for r in recs], float),
            "verdict": np.array([VERDICT_CODE[r.get("verdict", "unknown")] for r in recs], float),
            "broadband": np.array([r.get("broadband", np.nan) for r in recs], float),
            "section_points": np.array([r.get("section_distinct", -1) for r in recs], float),
            "peak": np.array([(r.get("peaks") or [np.nan])[0] for r in recs], float),
            "reduced_steps_measured": np.array([r.get("reduced_steps_measured", 0) for r in recs], float),
            "seconds": np.array([r["seconds"] for r in recs], float)}
    for j in range(k):
        cols[f"lambda{j + 1}"] = np.array([r["lambda"][j] for r in recs], float)
        cols[f"lambda{j + 1}_err"] = np.array([r["lambda_err"][j] for r in recs], float)
    paths = {"point": [], "x": [], "z": []}
    spectra = {"point": [], "f": [], "psd": []}
    sections: dict[str, list] = {"point": [], "value": [], "radius": [], "angle": [], "return_time": []}
    for i, r in enumerate(recs):
        for x, z in zip(r.get("tip_x", []), r.get("tip_z", [])):
            paths["point"].append(i), paths["x"].append(x), paths["z"].append(z)
        for f, s in zip(r.get("freq", []), r.get("psd", [])):
            spectra["point"].append(i), spectra["f"].append(f), spectra["psd"].append(s)
        rt = r.get("return_times", [])
        for n, (rad, ang) in enumerate(r.get("section", [])):
            sections["point"].append(i)
            sections["value"].append(np.nan if r["value"] is None else r["value"])
            sections["radius"].append(rad)
            sections["angle"].append(ang)
            sections["return_time"].append(rt[n - 1] if 0 < n <= len(rt) else np.nan)
    tables = {"points": cols, "paths": {c: np.array(v, float) for c, v in paths.items()},
              "spectra": {c: np.array(v, float) for c, v in spectra.items()},
              "sections": {c: np.array(v, float) for c, v in sections.items()}}
    num = {"lambda_max": [r["lambda"][0] for r in recs], "lambda_err": [r["lambda_err"][0] for r in recs]}
    v = verdicts(num)
    chaotic = [r for r in recs if _chaotic(r)]
    where = "; ".join(f"{r['geometry']} {r['value']}: lambda_max = {r['lambda'][0]:.4f} +- {r['lambda_err'][0]:.4f}"
                      for r in chaotic)
    done = [r for r in recs if np.isfinite(r["lambda"][0])]
    best = max(done, key=lambda r: r["lambda"][0]) if done else None
    ours = (f"yes: {where}" if v["chaos"] else "no point completed" if best is None else
            f"no chaos at these points (largest lambda_max = {best['lambda'][0]:.4f} +- {best['lambda_err'][0]:.4f} "
            f"omega0 at {best['geometry']} {best['value']})")
    per_point = ", ".join(f"{r['geometry']} {r['value']}: {r.get('verdict')}" for r in recs)
    method = (f"{settings['links']}-link planar chain, h = 0, SBDF2 dt = {settings['dt']} ({settings['treatment']} "
              f"repulsion); {k} Lyapunov exponent(s) by tangent propagation + QR over {settings['t_max']:g} time "
              f"units after {settings['t_transient']:g}, {settings['n_blocks']} block error bars; chaotic if "
              f"lambda_max > max({NSIGMA:g} sigma, {ZERO_TOL} omega0)")
    comps = [Comparison(
        statement="chaos with obstacles (the paper's conclusion asks whether obstacles lead to chaotic behavior)",
        paper="open question", ours=ours, uncertainty=None, method=f"{method}. Verdicts: {per_point}", agrees=None)]
    regimes = regime_rows(recs)
    for row in regimes:
        b = row["best"]
        txt = ("yes: at " + row["where"] if row["chaos"] else "no") + (
            "" if b is None else f"; largest lambda_max = {b[1]:+.4f} +- {b[2]:.4f} omega0 at {b[0]}") + (
            f"; {row['n_failed']} point(s) failed" if row["n_failed"] else "")
        comps.append(Comparison(statement=f"chaos with obstacles: {row['regime']}", paper="open question", ours=txt,
                                uncertainty=None, method=f"{method}. Points: {row['per_point']}", agrees=None))
    # the route as the post approaches: distinct Poincare section points against d
    route = [(r["value"], r.get("section_distinct")) for r in recs if r["geometry"] == "post"]
    meta = {"level_note": (f"quick: {len(recs)} points, k = {k}, short averages (dt {settings['dt']})"
                           if len(recs) < 8 else
                           "full: posts d = 3..7 (fine grid 3.5..5.5), square and hexagonal a = 6..12, random "
                           f"0.02 and 0.04 (two seeds each), k = {k}"),
            "geometry_codes": GEO_CODE, "verdict_codes": VERDICT_CODE,
            "verdict_numbers": num, "regimes": regimes, "route_section_points": route,
            "statuses": [f"{r['geometry']} {r['value']}: {r['status']} {r.get('failure', '')}".strip() for r in recs]}
    return FigureData(tables=tables, meta=meta, comparisons=tuple(comps))


def plot(data: FigureData, stem) -> None:
    import matplotlib.pyplot as plt

    t = data.tables["points"]
    paths, spectra = data.tables["paths"], data.tables["spectra"]
    sec = data.tables.get("sections", {"point": np.zeros(0)})
    fig, ax = plt.subplots(2, 3, figsize=(15, 8.5))
    # (a) lambda_max against d (one post)
    sel = t["geometry"] == GEO_CODE["post"]
    ax[0, 0].errorbar(t["value"][sel], t["lambda1"][sel], yerr=t["lambda1_err"][sel], fmt="o", mfc="none")
    ax[0, 0].axhline(0.0, color="k", lw=0.7)
    ax[0, 0].set_xlabel("post distance d (links)")
    ax[0, 0].set_ylabel(r"$\lambda_{max}/\omega_0$")
    ax[0, 0].set_title("one post: largest Lyapunov exponent")
    # (b) bifurcation diagram: section radius against d
    if sec["point"].size:
        ps = np.isin(sec["point"], np.nonzero(sel)[0])
        ax[0, 1].plot(sec["value"][ps], sec["radius"][ps], "k.", ms=3)
    ax[0, 1].set_xlabel("post distance d (links)")
    ax[0, 1].set_ylabel(r"$|r_N|/\rho_0$ at the section")
    ax[0, 1].set_title("bifurcation diagram (Poincare section per d)")
    # (c) lattices and random fields
    for g, mk, lab in ((2, "s", "square (x = a)"), (3, "^", "hexagonal (x = a)"), (4, "*", "random (x = 100 density)")):
        sg = t["geometry"] == g
        if np.any(sg):
            x = t["value"][sg] * (100.0 if g == 4 else 1.0) + (0.15 * t["seed"][sg] if g == 4 else 0.0)
            ax[0, 2].errorbar(x, t["lambda1"][sg], yerr=t["lambda1_err"][sg], fmt=mk, mfc="none", label=lab)
    ax[0, 2].axhline(0.0, color="k", lw=0.7)
    ax[0, 2].set_xlabel("a, or 100 x density (links)")
    ax[0, 2].set_ylabel(r"$\lambda_{max}/\omega_0$")
    ax[0, 2].legend(fontsize=7)
    ax[0, 2].set_title("post lattices and random fields")
    n = t["geometry"].size
    show = list(range(n)) if n <= 6 else sorted({int(np.argmax(t["lambda1"])), 0, n // 3, n // 2, n - 2})
    for i in show:
        sp = paths["point"] == i
        if np.any(sp):
            ax[1, 0].plot(paths["x"][sp], paths["z"][sp], lw=0.6, label=f"pt {i}")
        sp = spectra["point"] == i
        if np.any(sp):
            ax[1, 1].semilogy(spectra["f"][sp], spectra["psd"][sp], lw=0.7, label=f"pt {i}")
    ax[1, 0].set_aspect("equal")
    ax[1, 0].set_title(r"tip path ($\rho_0$)")
    ax[1, 0].legend(fontsize=6)
    ax[1, 1].set_xlabel(r"$f/\omega_0$")
    ax[1, 1].set_title("tip power spectrum")
    ax[1, 1].set_xlim(0, 0.5)
    ax[1, 1].legend(fontsize=6)
    ax[1, 2].axis("off")
    vc = {v: k for k, v in data.meta.get("verdict_codes", {}).items()}
    gc = {v: k for k, v in data.meta.get("geometry_codes", {}).items()}
    lines = [f"pt {i}: {gc.get(int(t['geometry'][i]), '?')} {t['value'][i]:g}: "
             f"{vc.get(int(t['verdict'][i]), '?')}, l1 = {t['lambda1'][i]:+.4f}, {int(t['section_points'][i])} sec"
             for i in range(n)]
    ax[1, 2].text(0.0, 1.0, "\n".join(lines), va="top", fontsize=6 if n > 20 else 7, family="monospace")
    fig.tight_layout()
    fig.savefig(stem.with_suffix(".png"), dpi=120)
    fig.savefig(stem.with_suffix(".pdf"))
    plt.close(fig)
