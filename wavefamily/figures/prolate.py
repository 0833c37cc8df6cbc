"""Fig. prolate: a rotating-branch planar wave that loops back, beside a librating sine-like one.

Both are the closed-form orbits of :func:`wavefamily.planar_orbit` integrated into the filament
shape u(sigma) = u_d(sigma) + alpha sigma k at tau = 0 (Eq. travelling), in units of rho0.  The
caption's claim ("close to a prolate cycloid but differs from it in functional form") is checked
by fitting the prolate cycloid with the same wavelength and loop width and measuring the gap.
"""

from __future__ import annotations

import numpy as np

from wavefamily.figures._framework import Comparison, FigureData

NAME = "prolate"
PAPER_LABEL = "fig:prolate"
TITLE = "planar travelling waves: a looping (rotating) one and a sine-like (librating) one"


GAP_RANGE = (1e-3, 0.5)


def verdicts(num: dict) -> dict:
    """The verdicts of the figure's comparisons from their numbers (see ``compute``)."""
    return {"rotating_loops": bool(num["rot_wz"][0] < 0.0 < num["rot_wz"][1]),
            "cycloid": bool(GAP_RANGE[0] < num["gap"] < GAP_RANGE[1]),
            "librating_no_loops": bool(not (num["lib_wz"][0] < 0.0 < num["lib_wz"][1]))}


def params(level: str) -> dict:
    return {"e_rotating": 1.5, "e_librating": -0.5, "g": 1.0, "periods": 3,
            "n_per_period": {"quick": 400, "full": 2000}[level]}


def _cycloid_gap(z, x, wavelength, n_t=4001):
    """Distance from the curve (z, x) to the prolate cycloid of the same wavelength and x-range.

    Cycloid: z = r t - d sin t, x = x_mid - d cos t with 2 pi r = wavelength and d = half the
    x-range; the phase is matched at the start (t = 0 at the curve's first point, where x is
    minimal).  Returns (max distance / d, d / r).
    """
    r = wavelength / (2 * np.pi)
    d = 0.5 * (x.max() - x.min())
    x_mid = 0.5 * (x.max() + x.min())
    t = np.linspace(0.0, 2 * np.pi * (z[-1] - z[0]) / wavelength, n_t)
    cz, cx = z[0] + r * t - d * np.sin(t), x_mid - d * np.cos(t)
    dist = np.sqrt((z[:, None] - cz[None, :]) ** 2 + (x[:, None] - cx[None, :]) ** 2).min(axis=1)
    return float(dist.max() / d), float(d / r)


def compute(params: dict, ctx) -> FigureData:
    from wavefamily.pendulum import planar_orbit

    tables, info = {}, {}
    for name in ("rotating", "librating"):
        orb = planar_orbit(params[f"e_{name}"], params["g"])
        n = params["n_per_period"] * params["periods"] + 1
        sigma = np.linspace(0.0, params["periods"] * orb.period, n)
        u = orb.u(sigma)  # the filament itself, drift included (Eq. travelling at tau = 0)
        z = u[2]
        x = u[0] - 0.5 * (u[0].max() + u[0].min())  # centred on the axis
        tables[name] = {"sigma": sigma, "x": x, "z": z, "w_z": orb.w(sigma)[2]}
        wz = tables[name]["w_z"]
        # the filament turns back (loops) iff dz/dsigma = w_z takes both signs along it
        info[name] = {"e": orb.e, "alpha": orb.alpha, "period": orb.period, "wavelength": orb.alpha * orb.period,
                      "loops_back": bool(wz.min() < 0.0 < wz.max())}
        ctx.progress(f"{name}: alpha = {orb.alpha:.6f}, period {orb.period:.6f}")
    rot = tables["rotating"]
    one = rot["sigma"] <= info["rotating"]["period"] * (1 + 1e-12)
    gap, ratio = _cycloid_gap(rot["z"][one], rot["x"][one], info["rotating"]["wavelength"])
    num = {"rot_wz": [float(rot["w_z"].min()), float(rot["w_z"].max())],
           "lib_wz": [float(tables["librating"]["w_z"].min()), float(tables["librating"]["w_z"].max())], "gap": gap}
    v = verdicts(num)
    comps = (
        Comparison("rotating-branch waves loop backwards (Sec. Two Dimensional Solutions, Fig. prolate)",
                   "loops back", f"dz/dsigma = w_z spans [{rot['w_z'].min():.3f}, {rot['w_z'].max():.3f}] "
                   f"(E/g = {info['rotating']['e']}, alpha = {info['rotating']['alpha']:.6f})", None,
                   "closed form (Jacobi functions); agrees if w_z takes both signs", v["rotating_loops"]),
        Comparison("close to a prolate cycloid but differs from it in functional form (Fig. prolate)",
                   "close, but not equal", f"max distance to the matched prolate cycloid = {gap:.3f} x loop half-width "
                   f"(d/r = {ratio:.3f})", None,
                   "cycloid with the same wavelength and x-range, phase matched at sigma = 0; agrees if "
                   f"{GAP_RANGE[0]:g} < gap < {GAP_RANGE[1]:g} (close: below half the loop; not equal: above the "
                   "polyline's 1e-3 resolution)", v["cycloid"]),
        Comparison("librating waves look sinusoidal, no loops (Sec. Two Dimensional Solutions)", "no loops",
                   f"min w_z = {tables['librating']['w_z'].min():.3f}, max w_z = {tables['librating']['w_z'].max():.3f}",
                   None, "agrees if w_z keeps one sign: the filament never turns back", v["librating_no_loops"]),
    )
    meta = {"level_note": "quick: 400 points per period; full: 2000 (the curves are exact either way)",
            "orbits": info, "cycloid_gap_over_halfwidth": gap, "verdict_numbers": num}
    return FigureData(tables=tables, meta=meta, comparisons=comps)


def plot(data: FigureData, stem) -> None:
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    meta = data.meta.get("orbits", {})
    for ax, name, color, kind in ((axes[0], "rotating", "C3", "loops back"), (axes[1], "librating", "C0", "sine-like")):
        t = data.tables[name]
        z, x = np.asarray(t["z"], float), np.asarray(t["x"], float)
        # a travelling wave's mean direction is +k when alpha > 0 and -k when alpha < 0:
        # draw the filament so that it runs left to right in both panels
        sgn = 1.0 if np.mean(np.diff(z)) >= 0 else -1.0
        ax.plot(sgn * z, x, color=color, lw=1.6)
        ax.plot(sgn * z[0], x[0], "ko", ms=4)
        ax.set_aspect("equal")
        info = meta.get(name, {})
        ax.set_xlabel(r"$z/\rho_0$" if sgn > 0 else r"$-z/\rho_0$ (this wave drifts along $-k$)")
        ax.set_ylabel(r"$x/\rho_0$")
        ax.set_title(f"{name} ({kind}): $E/g$ = {info.get('e', float('nan')):g}, "
                     rf"$\alpha$ = {info.get('alpha', float('nan')):.4f}")
    fig.suptitle("Fig. prolate: planar travelling waves at $\\tau = 0$ ($g = 1$)")
    fig.tight_layout()
    fig.savefig(stem.with_suffix(".png"), dpi=150)
    fig.savefig(stem.with_suffix(".pdf"))
    plt.close(fig)
