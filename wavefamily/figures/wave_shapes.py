"""Travelling-wave shapes from the BVP: planar (librating, rotating), a helix, a (p, q) wave.

Each wave is a :func:`wavefamily.solve_wave` solution of Eq. sphericalmotion with Eq.
alpha_constraint; the filament u(sigma) is reconstructed by Eq. travelling
(:func:`wavefamily.bvp.shapes.filament_shape`) with wavelength S = 1 (arbitrary, Sec. Scale
Invariant Family).  Librations look like sine waves, rotations loop backwards (Fig. prolate),
the helix is Sec. Circular Orbits and the (2, 3) wave is neither flat nor helical.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from wavefamily.figures._framework import Comparison, FigureData

NAME = "wave_shapes"
PAPER_LABEL = None
TITLE = "Travelling waves by BVP: sine-like libration, looping rotation, helix and a (2, 3) wave"

# (label, family, parameter, value)
_WAVES = [
    ("librating_small", "librating", "energy_ratio", -0.5),
    ("librating_large", "librating", "energy_ratio", 0.9),
    ("rotating_looped", "rotating", "energy_ratio", 1.2),
    ("rotating_fast", "rotating", "energy_ratio", 5.0),
    ("helix", "helix", "alpha", -0.5),
    ("pq_2_3", "2/3", "alpha", None),  # alpha of the shooting start (lower apsis theta0*/2)
]


S_TOL = 1e-6  # Eq. SRalpha: S = 1 within 1e-6, the BVP tolerance of the quick level (the loosest)
PRINTED = ("librating_small", "rotating_fast")  # the waves where the printed Eqs. avecosthetaElliptic(Bounded) are checked


def verdicts(num: dict) -> dict:
    """The verdicts of the figure's comparisons from their numbers (see ``compute``).

    ``num``: ``S_pred`` (Eq. SRalpha's arclength of one turn, 1 for the exact helix), ``tol`` (the
    BVP tolerance) and, per label of PRINTED, ``printed_label = [paper's alpha, ours]``: they agree
    within 10 tol (the error of alpha from a solve at tol).
    """
    v = {"SRalpha": bool(abs(num["S_pred"] - 1.0) < S_TOL)}
    for label in PRINTED:
        pa, alpha = num[f"printed_{label}"]
        v[f"printed_{label}"] = bool(abs(pa - alpha) < 10 * num["tol"])
    return v


def params(level: str) -> dict:
    if level not in ("quick", "full"):
        raise ValueError(f"level must be 'quick' or 'full', got {level!r}")
    return {"tol": 1e-6 if level == "quick" else 1e-9, "periods": 3, "samples_per_period": 400,
            "waves": [list(w) for w in _WAVES]}


def _paper_alpha(e: float) -> float:
    """The paper's printed elliptic forms (Eqs. avecosthetaEllipticBounded, avecosthetaElliptic).

    scipy's ellipk/ellipe take the parameter m = k^2, as the paper's arguments (e+1)/2 and
    2G/(1+G) are.  As printed they evaluate to <w_z> = alpha (see docs/notes/issue-3.md, Errata).
    """
    from scipy.special import ellipe, ellipk

    if e < 1:
        m = (e + 1) / 2
        return float(-2 * ellipe(m) / ellipk(m) + 1)
    G = 1 / e
    m = 2 * G / (1 + G)
    return float((1 - (1 + G) * ellipe(m) / ellipk(m)) / G)


def compute(p: dict, ctx) -> FigureData:
    from wavefamily.bvp import WaveOptions, solve_wave
    from wavefamily.bvp.guesses import pq_guess
    from wavefamily.bvp.problem import parse_family
    from wavefamily.bvp.shapes import filament_shape

    tol = p["tol"]
    n = p["periods"] * p["samples_per_period"]
    # whole periods, uniform, endpoint excluded: means over the samples are period averages
    sigma = np.linspace(0.0, float(p["periods"]), n, endpoint=False)
    tables, summary, comps = {}, {k: [] for k in ("index", "alpha", "energy_ratio", "g", "Lz_natural",
                                                   "mean_wx", "mean_wy", "norm_w_error", "beta", "nodes")}, []
    sols = {}
    for i, (label, fam, par, val) in enumerate(p["waves"]):
        ctx.progress(f"solving {label}", i + 1, len(p["waves"]))
        opts = WaveOptions(tol=tol, nodes=400)
        if fam.count("/"):
            guess = pq_guess(parse_family(fam), nodes=600)
            s = solve_wave(fam, alpha=guess.alpha, guess=guess, options=opts)
        else:
            s = solve_wave(fam, options=opts, **{par: val})
        sols[label] = s
        u = filament_shape(s, sigma)
        tables[label] = {"sigma": sigma, "x": u[0], "y": u[1], "z": u[2]}
        for k, v in (("index", i), ("alpha", s.alpha), ("energy_ratio", s.energy_ratio), ("g", s.g),
                     ("Lz_natural", s.Lz_natural), ("mean_wx", s.mean_w[0]), ("mean_wy", s.mean_w[1]),
                     ("norm_w_error", s.norm_w_error), ("beta", s.beta), ("nodes", s.nodes)):
            summary[k].append(float(v))
    tables["summary"] = {k: np.array(v) for k, v in summary.items()}
    # Eq. SRalpha: arclength of one turn S = 2 pi R / sqrt(1 - alpha^2) (S = 1 here)
    h = sols["helix"]
    uh = np.vstack([tables["helix"][c] for c in "xyz"])
    center = uh[:2].mean(axis=1, keepdims=True)
    R = float(np.mean(np.hypot(*(uh[:2] - center))))
    S_pred = 2 * math.pi * R / math.sqrt(1 - h.alpha**2)
    # the numbers, then the verdicts from them (verdicts), then the comparisons
    num = {"S_pred": float(S_pred), "tol": float(tol),
           **{f"printed_{label}": [float(_paper_alpha(sols[label].energy_ratio)), float(sols[label].alpha)]
              for label in PRINTED}}
    v = verdicts(num)
    comps.append(Comparison(statement="Eq. SRalpha: one turn of the helix has arclength S = 2 pi R / sqrt(1 - alpha^2)",
                            paper="S = 2 pi R / sqrt(1 - alpha^2)", ours=S_pred, uncertainty=1e-6,
                            method=f"BVP helix at alpha = {h.alpha}, u(sigma) by Eq. travelling with S = 1, R = mean radius",
                            agrees=v["SRalpha"]))
    for label in PRINTED:
        s = sols[label]
        pa = _paper_alpha(s.energy_ratio)
        comps.append(Comparison(
            statement=f"Eqs. avecosthetaElliptic(Bounded) at E/g = {s.energy_ratio:g}: the printed expression",
            paper=f"{pa:.10f} (labelled <cos theta>; it equals <w_z> = alpha)", ours=s.alpha,
            uncertainty=10 * tol, method=f"solve_wave {label}, tol {tol:g}", agrees=v[f"printed_{label}"]))
    pq = sols["pq_2_3"]
    comps.append(Comparison(
        statement="Eq. alpha_constraint for a non-planar closed (2, 3) orbit: <w> is along k",
        paper="(not discussed: the paper considers only circular and planar orbits)",
        ours=float(max(abs(pq.mean_w[0]), abs(pq.mean_w[1]))), uncertainty=10 * tol,
        method="solve_wave 2/3, quadrature states q(1) = <w>", agrees=None))
    meta = {"level_note": "quick: solve_bvp tol 1e-6 (full: 1e-9); same six waves, 3 periods each",
            "labels": [w[0] for w in p["waves"]], "families": [w[1] for w in p["waves"]],
            "tol": tol, "helix_radius": R, "verdict_numbers": num}
    return FigureData(tables=tables, meta=meta, comparisons=tuple(comps))


def plot(data: FigureData, stem) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = data.meta["labels"]
    summ = data.tables["summary"]
    fig = plt.figure(figsize=(12, 7.5))
    planar = [lb for lb in labels if lb.startswith(("librating", "rotating"))]
    for j, lb in enumerate(planar):
        ax = fig.add_subplot(2, 3, j + 1)
        t = data.tables[lb]
        ax.plot(t["z"], t["x"], lw=1.4)
        ax.set_aspect("equal", adjustable="datalim")
        i = labels.index(lb)
        ax.set_title(f"{lb.replace('_', ' ')}: E/g = {summ['energy_ratio'][i]:.3g}, "
                     f"$\\alpha$ = {summ['alpha'][i]:.3f}", fontsize=9)
        ax.set_xlabel("z (along k)")
        ax.set_ylabel("x")
    for j, lb in enumerate([lb for lb in labels if lb not in planar]):
        ax = fig.add_subplot(2, 3, 5 + j, projection="3d")
        t = data.tables[lb]
        ax.plot(t["x"], t["y"], t["z"], lw=1.2)
        i = labels.index(lb)
        ax.set_title(f"{lb.replace('_', ' ')}: $\\alpha$ = {summ['alpha'][i]:.3f}, "
                     f"$L_z/\\sqrt{{g}}$ = {summ['Lz_natural'][i]:.3f}", fontsize=9)
        ax.set_xlabel("x")
        ax.set_ylabel("y")
        ax.set_zlabel("z")
    fig.suptitle("Travelling waves u(sigma) by BVP (3 wavelengths, S = 1, Eq. travelling)")
    fig.tight_layout()
    fig.savefig(Path(stem).with_suffix(".png"), dpi=110)
    fig.savefig(Path(stem).with_suffix(".pdf"))
    plt.close(fig)
