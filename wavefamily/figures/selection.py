"""What selects the scale (issue 13): the reduced half-line model of the long rotating filament.

(a) the tether half-line problem's curvature against the full finite filament's near the tether,
(b) the free-end half-line problem (at the tether's R) against the full filament near sigma = L,
(c) the approach of the finite filament to the infinite limit: |P'(L)/2pi - R_inf| and
    |Rc_mid(L) - R_inf| with the fits whose exponents are fixed by the far-field spectrum
    (Eqs. A1, A2; only amplitudes fitted), R_inf from the tether problem,
(d) the spectrum of the linearisation about the circle: mu(R) for R in [0.8, 10], the selected
    R_1, R_2 marked.
"""

from __future__ import annotations

import math
import time

import numpy as np

from wavefamily.figures._framework import Comparison, FigureData

NAME = "selection"
PAPER_LABEL = None
TITLE = "What selects the scale: the tether half-line problem, its spectrum and the approach R(L) -> R_inf"


R_PAPER = 0.05 ** (-1 / 3)  # the selected scale of Eq. R with the paper's beta = 0.05: R = 2.7144
R_TOL = 0.009 + 1e-6  # the paper's beta +- 0.0005 carried to R (+- 0.009), plus the solve's accuracy


def verdicts(num: dict) -> dict:
    """The verdict of the figure's comparison from its number ``R_inf`` (see ``compute``)."""
    return {"R_inf": bool(abs(num["R_inf"] - R_PAPER) < R_TOL)}


def params(level: str) -> dict:
    if level == "quick":
        # cheap enough for the default test run (reproduce --quick): ~10-15 s on one free core
        return {"S": 12.0, "S_free": 15.0, "L_full": 20.0, "tol": 1e-5, "L_lo": 15.0, "L_hi": 30.0, "dL": 1.0,
                "root2": False, "L_matched": [20.0, 28.0]}
    return {"S": 40.0, "S_free": 30.0, "L_full": 40.0, "tol": 1e-8, "L_lo": 15.0, "L_hi": 60.0, "dL": 0.25,
            "root2": True, "L_matched": [16.0, 18.0, 20.0, 25.0, 30.0, 35.0, 40.0, 45.0, 50.0, 55.0, 60.0]}


def _circle_guess(R, S):
    def g(x):
        s = (np.asarray(x) - 1) * S
        ph = -(s + S) / R
        return np.vstack([-math.pi / 2 + ph, np.full_like(s, -1 / R), 0 * s, 0 * s, R * np.cos(ph), R * np.sin(ph)])
    return g


def _fit_fixed(L, dev, nus):
    """Least-squares amplitudes of dev(L) ~ sum Re(c_j exp(nu_j L)) with the exponents fixed."""
    cols = []
    for nu in nus:
        if abs(nu.imag) < 1e-12:
            cols.append(np.exp(nu.real * L))
        elif nu.imag > 0:
            cols += [np.exp(nu.real * L) * np.cos(nu.imag * L), np.exp(nu.real * L) * np.sin(nu.imag * L)]
    A = np.array(cols).T
    w = 1 / np.maximum(np.abs(dev), 1e-14)  # relative weighting: every decade counts
    c = np.linalg.lstsq(A * w[:, None], dev * w, rcond=None)[0]
    return A @ c


def compute(p: dict, ctx) -> FigureData:
    from wavefamily.filament import RotatingOptions
    from wavefamily.filament.rotating import rotating_filament
    from wavefamily.selection import free_end_problem, spatial_eigenvalues, tether_problem
    from wavefamily.selection.approach import approach_exponents, matched_radius

    t0 = time.perf_counter()
    ctx.progress("tether half-line problem")
    teth = tether_problem(p["S"])
    R_inf = teth.R
    # the truncation error of R(S): the change when the half-line is 6 longer (R(S) converges
    # exponentially in S, docs/selection.md, so this difference bounds the error of R(S))
    R_err = abs(tether_problem(p["S"] + 6.0, guess=teth).R - R_inf)
    ctx.progress(f"R_inf = {R_inf:.12f}; free-end half-line problem")
    free = free_end_problem(R_inf, p["S_free"], guess=_circle_guess(R_inf, p["S_free"]))
    ctx.progress("matched half-line prediction of R(L)")
    R_m = []
    prev = None
    for L in p["L_matched"]:
        if L / 2 > p["S_free"]:
            continue
        m = matched_radius(L, free, tether=prev)
        prev = m
        R_m.append((L, m.R))
    ctx.progress("finite filament")
    opts = RotatingOptions(tol=p["tol"])
    full = rotating_filament(p["L_full"], options=opts)
    Ls = np.arange(p["L_lo"], p["L_hi"] + 1e-9, p["dL"])
    s = full if abs(p["L_full"] - Ls[0]) < 1e-12 else rotating_filament(float(Ls[0]), options=opts)
    rows = []
    for i, L in enumerate(Ls):
        s = rotating_filament(float(L), options=opts, guess=s)
        rows.append((float(L), s.period, s.Rc_mid))
        if i % 20 == 0:
            ctx.progress(f"branch L = {L:.2f}", i + 1, Ls.size)
    L_arr, P_arr, Rc_arr = (np.array(c) for c in zip(*rows))
    ex = approach_exponents(R_inf)
    dR_P = P_arr / (2 * math.pi) - R_inf
    dR_mid = Rc_arr - R_inf
    fit_P = _fit_fixed(L_arr, dR_P, ex.period)
    mid_nus = np.concatenate([ex.Rc_mid, ex.period])
    fit_mid = _fit_fixed(L_arr, dR_mid, mid_nus)
    # spectrum
    Rg = np.geomspace(0.8, 10.0, 200)
    mus = np.array([spatial_eigenvalues(r) for r in Rg])
    xs_t = np.linspace(0, p["S"], 800)
    xs_f = np.linspace(-p["S_free"], 0, 800)
    sig = full.sigma
    tables = {
        "tether": {"s": xs_t, "kappa": teth.state(xs_t)[1], "x": teth.state(xs_t)[4], "y": teth.state(xs_t)[5]},
        "free_end": {"s": xs_f, "kappa": free.state(xs_f)[1]},
        "full": {"sigma": sig, "kappa": full.kappa, "x": full.r[:, 0], "y": full.r[:, 1]},
        "approach": {"L": L_arr, "period": P_arr, "Rc_mid": Rc_arr, "fit_P": fit_P, "fit_mid": fit_mid},
        "matched": {"L": np.array([r[0] for r in R_m]), "R": np.array([r[1] for r in R_m])},
        "spectrum": {"R": Rg, **{f"re{j}": mus[:, j].real for j in range(5)}, **{f"im{j}": mus[:, j].imag for j in range(5)}},
    }
    meta = {"R_inf": R_inf, "R_inf_truncation_error": R_err, "S": p["S"], "far_deviation": teth.far_deviation,
            "mu_R_inf": [[m.real, m.imag] for m in spatial_eigenvalues(R_inf)],
            "omega_full": full.omega, "L_full": p["L_full"],
            "fit_rel_rms_P": float(np.sqrt(np.mean(((fit_P - dR_P) / dR_P) ** 2))),
            "seconds": 0.0}
    if p["root2"]:
        r2 = tether_problem(12.0, 4.9)
        r2 = tether_problem(p["S"] + 20.0, guess=r2)
        meta["R_2"] = r2.R
    meta["seconds"] = time.perf_counter() - t0
    meta["verdict_numbers"] = {"R_inf": float(R_inf)}
    comps = (
        Comparison("the selected scale (Sec. Selection of Scale): R_inf from the tether half-line problem",
                   "beta = 0.05 +- 0.0005 (R = 2.714 +- 0.009)", R_inf, R_err,
                   f"tether half-line BVP, S = {p['S']}, projected far-field conditions (wavefamily.selection); "
                   f"uncertainty = |R(S + 6) - R(S)|",
                   verdicts(meta["verdict_numbers"])["R_inf"]),
        # the paper's open question has no value to agree with: the row states what this run found
        Comparison("the open question (Sec. Conclusion): an analytic model that predicts the precise scale selected",
                   "open",
                   f"the tether end selects: R is the eigenvalue of its half-line problem, R_inf = {R_inf:.11f}; "
                   f"far-field spectrum at R_inf: {int(np.sum(np.real(spatial_eigenvalues(R_inf)) < 0))} decaying, "
                   f"{int(np.sum(np.real(spatial_eigenvalues(R_inf)) > 0))} growing modes; "
                   f"P'(L) - P'_inf ~ exp(-{-max(np.real(ex.period)):.4f} L)",
                   None, "reduced model (docs/selection.md): linearisation about the circle, projected far-field "
                   "conditions, counting conditions against unknowns", None),
    )
    return FigureData(tables=tables, meta=meta, comparisons=comps)


def plot(data: FigureData, stem) -> None:
    import matplotlib.pyplot as plt

    m = data.meta
    t, f, full, a, sp = (data.tables[k] for k in ("tether", "free_end", "full", "approach", "spectrum"))
    L_full = m["L_full"]
    fig, ax = plt.subplots(2, 2, figsize=(11, 8.2))
    A = ax[0, 0]
    near = full["sigma"] <= t["s"][-1]
    A.plot(full["sigma"][near], -full["kappa"][near], "-", lw=2.2, color="0.75", label=f"full filament, L = {L_full:g}")
    A.plot(t["s"], -t["kappa"], "--", color="C0", label=f"tether half-line problem, S = {t['s'][-1]:g}")
    A.axhline(1 / m["R_inf"], color="k", ls=":", lw=0.8, label=f"1/R_inf, R_inf = {m['R_inf']:.8f}")
    A.set_xlabel("sigma (from the tether)")
    A.set_ylabel("curvature |kappa|")
    A.set_title("(a) the selecting end: tether region")
    A.legend(fontsize=7, loc="lower right")
    ins = A.inset_axes([0.55, 0.5, 0.42, 0.45])
    ins.plot(full["x"][near], full["y"][near], "-", lw=2.2, color="0.75")
    ins.plot(t["x"], t["y"], "--", color="C0", lw=0.8)
    ins.plot([0], [0], "k^", ms=4)
    ins.set_aspect("equal")
    ins.set_xticks([])
    ins.set_yticks([])
    B = ax[0, 1]
    s_end = full["sigma"] - L_full
    nearf = s_end >= f["s"][0]
    B.plot(s_end[nearf], -full["kappa"][nearf], "-", lw=2.2, color="0.75", label=f"full filament, L = {L_full:g}")
    B.plot(f["s"], -f["kappa"], "--", color="C3", label="free-end half-line problem at R_inf")
    B.axhline(1 / m["R_inf"], color="k", ls=":", lw=0.8)
    B.set_xlabel("sigma - L (from the free end)")
    B.set_ylabel("curvature |kappa|")
    B.set_title("(b) the free end adapts to any R")
    B.legend(fontsize=7, loc="lower left")
    C = ax[1, 0]
    L = a["L"]
    C.semilogy(L, np.abs(a["period"] / (2 * np.pi) - m["R_inf"]), "o", ms=2.5, color="C0", label="|P'(L)/2pi - R_inf| (full filament)")
    C.semilogy(L, np.abs(a["fit_P"]), "-", lw=0.8, color="C0", label="Eq. A1: exponents -0.3376, -0.4517 +- 0.9781i")
    mt = data.tables.get("matched")
    if mt is not None and len(mt["L"]):
        C.semilogy(mt["L"], np.abs(mt["R"] - m["R_inf"]), "kx", ms=7, label="matched half-lines (no fit)")
    C.semilogy(L, np.abs(a["Rc_mid"] - m["R_inf"]), "s", ms=2.5, color="C1", label="|Rc_mid(L) - R_inf|")
    C.semilogy(L, np.abs(a["fit_mid"]), "-", lw=0.8, color="C1", label="Eq. A2: exponents -|mu_j|/2 (+ A1)")
    mu_r = m["mu_R_inf"][2][0]  # the slowest growing mode, 0.3376 at R_1
    C.semilogy(L, 3 * np.exp(-mu_r * (L - L[0])) * abs(a["period"][0] / (2 * np.pi) - m["R_inf"]), ":", color="k",
               lw=0.7, label=f"slope exp(-{mu_r:.4f} L)")
    C.semilogy(L, 3 * np.exp(-mu_r / 2 * (L - L[0])) * abs(a["Rc_mid"][0] - m["R_inf"]), "-.", color="k",
               lw=0.7, label=f"slope exp(-{mu_r / 2:.4f} L)")
    C.set_xlabel("L")
    C.set_ylabel("deviation from R_inf")
    C.set_title("(c) approach to R_inf (exponents predicted, amplitudes fitted)")
    devs = np.concatenate([np.abs(a["period"] / (2 * np.pi) - m["R_inf"]), np.abs(a["Rc_mid"] - m["R_inf"])])
    devs = devs[devs > 0]
    C.set_ylim(0.3 * devs.min(), 300 * devs.max())  # room for the legend above the data
    C.legend(fontsize=6.5, loc="upper right", ncol=2)
    D = ax[1, 1]
    for j in range(5):
        D.plot(sp[f"re{j}"], sp[f"im{j}"], ".", ms=1.5, color="0.6")
    mu = np.array(m["mu_R_inf"])
    D.plot(mu[:, 0], mu[:, 1], "o", color="C0", label=f"R_1 = {m['R_inf']:.4f}")
    if "R_2" in m:
        from wavefamily.selection import spatial_eigenvalues

        mu2 = spatial_eigenvalues(m["R_2"])
        D.plot(mu2.real, mu2.imag, "s", color="C2", mfc="none", label=f"R_2 = {m['R_2']:.4f}")
    D.axvline(0, color="k", lw=0.6)
    D.set_xlabel("Re mu (decaying < 0 < growing)")
    D.set_ylabel("Im mu")
    D.set_title("(d) spatial eigenvalues about the circle, R in [0.8, 10]")
    D.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(str(stem) + ".png", dpi=130)
    fig.savefig(str(stem) + ".pdf")
    plt.close(fig)
