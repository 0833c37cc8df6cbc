"""Fig. AlphaVsE: alpha = <w_z> against E/g = 1/G over both planar branches (closed form).

Table ``closed_form`` (energy_ratio, alpha, branch) is the stable AGM evaluation of
:func:`wavefamily.pendulum.alpha`; table ``mp_check`` holds 40-digit mpmath values at sample
points.  An optional table ``bvp`` (energy_ratio, alpha), added by the BVP solver, is drawn as
markers on top.
"""

from __future__ import annotations

import numpy as np

from wavefamily.figures._framework import Comparison, FigureData, within

NAME = "alpha_vs_e"
PAPER_LABEL = "fig:AlphaVsE"
TITLE = "alpha = <w_z> against E/g on the librating and rotating branches"


# the BVP overlay agrees with the closed form if their max relative deviation is at most this:
# 100x the quick level's solve_bvp tol of 1e-6 (alpha is an integral of the solution, docs/bvp.md)
BVP_TOL = 1e-4


def verdicts(num: dict) -> dict:
    """The verdicts of the closed-form comparisons from their numbers (see ``compute``)."""
    d = 1e-6
    return {
        "tail": within(num["four_e_alpha"], 1.0, 1e-13),
        "two_values": bool(num["e_two"][0] < 1.0 < num["e_two"][1] and num["round_trip"] <= 1e-13),
        "separatrix": bool(all(within(c, 4.0, 0.4) for c in num["sep_scaled"])),
        "small_oscillations": within(num["one_plus_alpha"], d / 2, d**2),
        "printed_form": within(num["printed"], num["quad_cos"], 1e-12),
    }


def verdict_bvp(bvp_rel: float) -> bool:
    return within(bvp_rel, 0.0, BVP_TOL)


def params(level: str) -> dict:
    n = {"quick": 300, "full": 3000}[level]
    return {"n_per_branch": n, "n_mp_check": {"quick": 24, "full": 200}[level],
            "log_gap_min": -14, "e_max_exp": 8, "bvp_level": level}


def _grids(p):
    n = p["n_per_branch"]
    gaps = np.logspace(p["log_gap_min"], 0, n // 2)
    lib = np.unique(np.concatenate([-1.0 + gaps, 1.0 - gaps]))
    lib = lib[(lib > -1.0) & (lib < 1.0)]
    rot = np.unique(1.0 + np.logspace(p["log_gap_min"], p["e_max_exp"], n))
    return lib, rot[rot > 1.0]


def compute(params: dict, ctx) -> FigureData:
    import mpmath

    from wavefamily.pendulum import alpha, alpha_mp, alpha_naive, energy_ratio

    lib, rot = _grids(params)
    e = np.concatenate([lib, rot])
    a = alpha(e)
    branch = np.array(["librating"] * lib.size + ["rotating"] * rot.size)
    ctx.progress(f"closed form at {e.size} points")
    # accuracy against mpmath on an even subsample of both branches
    idx = np.unique(np.linspace(0, e.size - 1, params["n_mp_check"]).astype(int))
    ref = np.array([float(alpha_mp(float(x), dps=40)) for x in e[idx]])
    err = np.abs(a[idx] - ref)
    rel = err / np.abs(ref)
    naive_rel = np.abs(alpha_naive(e[idx]) - ref) / np.abs(ref)
    ctx.progress(f"mpmath check at {idx.size} points: max error {rel.max():.2e}")

    # the paper's statements checked by this figure: the numbers, then the verdicts from them
    e_sep_lo, e_sep_hi = np.nextafter(1.0, 0.0), np.nextafter(1.0, 2.0)
    a_035 = 0.385
    two = (energy_ratio(a_035, "librating"), energy_ratio(a_035, "rotating"))
    with mpmath.workdps(30):
        printed = float(alpha_mp(2.0, dps=30))  # (1/G)(1 - (1+G) E/K) at e = 2 equals alpha, i.e. -<cos theta>
        quad_cos = -float(alpha_mp(2.0, dps=30, method="quad"))  # <cos theta> of Eq. avependulumcostheta
    gaps = 10.0 ** -np.arange(3, 13)
    num = {
        "four_e_alpha": float(4e12 * alpha(1e12)),
        "e_two": [float(two[0]), float(two[1])],
        "round_trip": float(max(abs(alpha(two[0]) - a_035), abs(alpha(two[1]) - a_035))),
        "sep_scaled": [float((1 - alpha(1 - d)) * np.log(16 / d)) for d in gaps]
        + [float((1 - alpha(1 + d)) * np.log(16 / d)) for d in gaps],
        "one_plus_alpha": float(1 + alpha(-1 + 1e-6)),
        "printed": printed,
        "quad_cos": quad_cos,
    }
    v = verdicts(num)
    comps = (
        Comparison("alpha -> 0 as G = g/E -> 0 (Sec. Two Dimensional Solutions)", "alpha -> 0",
                   f"4 e alpha(e) = {num['four_e_alpha']:.15f} at e = 1e12", None,
                   "stable AGM form; alpha = G/4 + 9 G^3/128 + O(G^5) (wavefamily.symbolic); agrees if "
                   "|4 e alpha(e) - 1| <= 1e-13 (alpha's accuracy contract) at e = 1e12", v["tail"]),
        Comparison("two values of E/g for one positive alpha (Fig. AlphaVsE)", "two values",
                   f"alpha = {a_035}: E/g = {two[0]:.12g} (librating), {two[1]:.12g} (rotating)", None,
                   f"energy_ratio on each branch; agrees if one E/g < 1 < the other and the round trip "
                   f"|alpha(E/g) - alpha| = {num['round_trip']:.1e} <= 1e-13", v["two_values"]),
        Comparison("alpha -> 1 at the separatrix E/g = 1 from both sides (Fig. AlphaVsE)", "alpha -> 1",
                   f"alpha(1 - 2^-53) = {alpha(e_sep_lo):.6f}, alpha(1 + 2^-52) = {alpha(e_sep_hi):.6f}; "
                   f"(1 - alpha) ln(16/|1 - E/g|) in [{min(num['sep_scaled']):.3f}, {max(num['sep_scaled']):.3f}]",
                   None,
                   "the approach is logarithmic, 1 - alpha ~ 4/ln(16/|1 - E/g|), so alpha stays below ~0.9 for "
                   "every double E/g; agrees if (1 - alpha) ln(16/|1 - E/g|) is within 0.4 (10%) of 4 for "
                   "|1 - E/g| = 1e-3 ... 1e-12 on both sides", v["separatrix"]),
        Comparison("|alpha| close to 1 for small oscillations, E/g -> -1 (Sec. Two Dimensional Solutions)",
                   "|alpha| -> 1", f"alpha(-1 + 1e-6) = {alpha(-1 + 1e-6):.12f}", None,
                   "alpha ~ -1 + (1 + E/g)/2 + O((1 + E/g)^2); agrees if |1 + alpha - d/2| <= d^2 at d = 1e-6",
                   v["small_oscillations"]),
        Comparison("Eq. avecosthetaElliptic as printed gives <cos theta> (theta from -k)",
                   "(1/G)(1 - (1+G) E/K) = <cos theta>",
                   f"at E/g = 2: printed form {printed:.15f}, <cos theta> by quadrature {quad_cos:.15f}", None,
                   "mpmath 30 digits; agrees if they differ by <= 1e-12; the printed form is alpha = -<cos theta> "
                   "(docs/errata.md)", v["printed_form"]),
    )
    # BVP continuation points (wavefamily.continuation, not the closed form) on top;
    # bvp_level None leaves them out (tests of the closed-form part)
    bvp_table, bvp_rel = None, None
    if params["bvp_level"] is not None:
        from wavefamily.continuation.waves import alpha_vs_e_points

        ctx.progress(f"BVP continuation of both branches ({params['bvp_level']})")
        pts = ctx.memo({"fig": "alpha_vs_e", "bvp_level": params["bvp_level"]},
                       lambda: alpha_vs_e_points(params["bvp_level"]))
        be = np.concatenate([pts["librating"]["energy_ratio"], pts["rotating"]["energy_ratio"]])
        ba = np.concatenate([pts["librating"]["alpha"], pts["rotating"]["alpha"]])
        bvp_rel = float(np.max(np.abs(ba / alpha(be) - 1)))
        bvp_table = {"energy_ratio": be, "alpha": ba}
        comps += (Comparison("Fig. AlphaVsE by BVP continuation (Eq. sphericalmotion + Eq. alpha_constraint) against "
                             "the closed form", "(the paper plots the closed form only)", bvp_rel, None,
                             f"pseudo-arclength continuation on solve_bvp, tol {pts['tol']:g}, {be.size} points; "
                             f"E/g from {be.min():.4g} to {be.max():.4g}; max relative deviation; agrees if "
                             f"<= {BVP_TOL:g}", verdict_bvp(bvp_rel)),)
    meta = {
        "level_note": ("quick: 300 points per branch, 24 mpmath checks, BVP branches at tol 1e-6 over E/g in "
                       "[-0.9, 0.99] and [1.01, 20]; full: 3000 and 200, BVP at tol 1e-8 over [-0.99, 0.999] "
                       "and [1.001, 100]"),
        "bvp_max_relative_deviation": bvp_rel,
        "verdict_numbers": num,
        "method": "alpha by the cancellation-free AGM sums (wavefamily.pendulum.alpha)",
        "max_error_vs_mpmath": float(rel.max()),
        "max_error_naive_formula": float(naive_rel.max()),
        "error_measure": "relative, |alpha - ref| / |ref|",
    }
    tables = {
        "closed_form": {"energy_ratio": e, "alpha": a, "branch": branch},
        "mp_check": {"energy_ratio": e[idx], "alpha": a[idx], "alpha_mp": ref, "error": rel},
    }
    if bvp_table is not None:
        tables["bvp"] = bvp_table
    return FigureData(tables=tables, meta=meta, comparisons=comps)


def plot(data: FigureData, stem) -> None:
    import matplotlib.pyplot as plt

    t = data.tables["closed_form"]
    e, a, br = np.asarray(t["energy_ratio"], float), np.asarray(t["alpha"], float), np.asarray(t["branch"])
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    styles = {"librating": dict(color="C0", label="librating, $-1<E/g<1$"),
              "rotating": dict(color="C3", label="rotating, $E/g>1$")}
    gap = np.abs(e - 1.0)
    for name, st in styles.items():
        sel = br == name
        ax1.plot(e[sel], a[sel], lw=1.6, **st)
        ax2.plot(gap[sel], a[sel], lw=1.6, **st)
    rot = (br == "rotating") & (e > 3.0)
    ax2.plot(gap[rot], 0.25 / e[rot], "k:", lw=1, label=r"$g/(4E)$")
    bvp = data.tables.get("bvp")
    if bvp is not None:
        be, ba = np.asarray(bvp["energy_ratio"], float), np.asarray(bvp["alpha"], float)
        ax1.plot(be, ba, "ko", ms=4, mfc="none", label="BVP")
        ax2.plot(np.abs(be - 1.0), ba, "ko", ms=4, mfc="none", label="BVP")
    ax1.axvline(1.0, color="0.4", ls="--", lw=1)
    ax1.axhline(0.0, color="0.8", lw=0.8)
    ax1.set_xlim(-1.0, 8.0)
    ax1.set_ylim(-1.05, 1.05)
    ax1.set_xlabel(r"$E/g = 1/G$")
    ax1.set_ylabel(r"$\alpha = \langle w_z \rangle$")
    ax1.text(1.08, -0.9, "separatrix $E/g=1$", color="0.3", fontsize=9)
    ax1.legend(loc="lower right", fontsize=9)
    ax2.set_xscale("log")
    ax2.set_yscale("symlog", linthresh=1e-9)
    ax2.axhline(0.0, color="0.8", lw=0.8)
    ax2.set_xlabel(r"$|E/g - 1|$ (separatrix at left; bottom $E/g=-1$ at 2; tail at right)")
    ax2.set_ylabel(r"$\alpha$ (symlog, linear below $10^{-9}$)")
    ax2.legend(loc="lower left", fontsize=9)
    fig.suptitle("Fig. AlphaVsE: drift of the planar waves (closed form, double precision)")
    fig.tight_layout()
    fig.savefig(stem.with_suffix(".png"), dpi=150)
    fig.savefig(stem.with_suffix(".pdf"))
    plt.close(fig)
