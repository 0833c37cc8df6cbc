"""The helical branch: rigidly rotating states of the finite filament in the flow h (no wall),
continued in h from the planar spiral at the paper's chain lengths (64 and 128 links, C = 20,
f_k = 2, link length 1: L = 64/rho0 and 128/rho0 with rho0 = 10^(1/3)).  Rc_mid(h), P'(h),
alpha (mean t_z over the middle half) against h, and the test of Eq. PvsRc,
P' = 2 pi R_c' sqrt(1 - alpha^2).

Stability: every state of the branch is linearised in 3-D (Eq. S4,
wavefamily.filament.stability.rotating_stability, in and out of the plane); the curves are solid
where the state is stable and dashed where it is not, the points where the verdict changes are
marked, and panels (e), (f) show the leading non-trivial growth rate (co-rotating frame) and the
Floquet multiplier per rotation period |exp(lambda P')|."""

from __future__ import annotations

import time

import numpy as np

from wavefamily.figures._framework import Comparison, FigureData

NAME = "helical_branch"
PAPER_LABEL = None
TITLE = "Helical rotating states at L = 64/rho0, 128/rho0: Rc_mid(h), P'(h), alpha(h) and Eq. PvsRc"

RHO0 = 10.0 ** (1.0 / 3.0)  # (C/f_k)^(1/3) with C = 20, f_k = 2 (Eq. scaling), in link lengths


PVSRC_TOL = 0.05   # Eq. PvsRc "excellent agreement within finite-size effects": within 5% relative (h <= 0.7)
SPREAD_TOL = 0.1   # "R_c nearly constant for h < 0.7": (max - min) / mean below 10%
LINKS_TOL = 0.05   # "very close" / "good agreement" of 64 and 128 links: within 5% relative (h <= 0.7)


def verdicts(num: dict) -> dict:
    """The verdicts of the figure's comparisons from their numbers (see ``compute``).

    ``num``: ``links`` (chain sizes run), per size n ``PvsRc_dev_n`` (max relative deviation of
    Eq. PvsRc with the measured alpha) and ``Rc_spread_n``; with two sizes ``Rc_links_rel`` and
    ``P_links_rel`` (max relative differences, h <= 0.7).
    """
    v = {}
    for n in num["links"]:
        v[f"PvsRc_{n}"] = bool(num[f"PvsRc_dev_{n}"] < PVSRC_TOL)
        v[f"Rc_constant_{n}"] = bool(num[f"Rc_spread_{n}"] < SPREAD_TOL)
    if "Rc_links_rel" in num:
        v["Rc_links"] = bool(num["Rc_links_rel"] < LINKS_TOL)
        v["P_links"] = bool(num["P_links_rel"] < LINKS_TOL)
    return v


def params(level: str) -> dict:
    if level == "quick":
        return {"links": [64, 128], "h_end": 0.9, "tol": 1e-6, "ds_max": 0.06, "shape_h": [0.3, 0.6, 0.9],
                "stability": True}
    return {"links": [64, 128], "h_end": 0.995, "tol": 1e-8, "ds_max": 0.02, "shape_h": [0.2, 0.5, 0.8, 0.9],
            "stability": True}


def _stability(pts):
    """The 3-D linear stability (Eq. S4) of each branch point: leading non-trivial growth rate,
    multiplier per period, symmetry-mode error, verdict (JSON-able lists)."""
    from wavefamily.filament.stability import check_degree, degree_3d, rotating_stability

    out = {"lead_re": [], "lead_im": [], "mu_period": [], "symmetry_error": [], "lead_error": [], "stable": [],
           "n_unstable": []}
    for p in pts:
        st = rotating_stability(p, n=degree_3d(p.L), k=6)
        out["lead_error"].append(float(st.lead_error))
        out["lead_re"].append(float(st.leading.real))
        out["lead_im"].append(float(st.leading.imag))
        out["mu_period"].append(float(abs(np.exp(st.leading * st.period))))
        out["symmetry_error"].append(st.symmetry_error)
        out["stable"].append(bool(st.stable))
        out["n_unstable"].append(int(st.n_unstable))
    out["n"] = degree_3d(pts[0].L) if pts else None
    out["n_check"] = check_degree(out["n"]) if pts else None
    return out


def _helix(links, h_end, tol, ds_max, shape_h, stability=False):
    from wavefamily.filament.continuation import BranchOptions, _land, helix_branch, planar_at
    from wavefamily.filament.rotating import SPATIAL, RotatingOptions

    o = RotatingOptions(tol=tol)
    L = links / RHO0
    base = planar_at(L, o)
    br = helix_branch(base, h_end, o, BranchOptions(ds=min(0.03, ds_max), ds_max=ds_max, ds_min=1e-5, weight=1.0))
    pts = list(br.points)
    out = {"L": L, "h": [p.h for p in pts], "omega": [p.omega for p in pts], "period": [p.period for p in pts],
           "Rc_mid": [p.Rc_mid for p in pts], "alpha_mid": [p.alpha_mid for p in pts],
           "n_nodes": [p.n_nodes for p in pts], "status": br.status.name, "folds": list(br.folds),
           "max_nodes_used": br.max_nodes_used, "h_last": pts[-1].h if pts else float("nan"), "shapes": {}}
    if stability:
        out["stability"] = _stability(pts)
    hs = np.array(out["h"])
    for hv in shape_h:
        if not pts or hv > hs.max():
            continue
        i = int(np.argmin(np.abs(hs - hv)))
        j = i - 1 if i > 0 else 1
        r = _land("h", pts[j], pts[i], hv, SPATIAL, {"L": L}, o)
        if r.ok:
            st = r.state(np.linspace(0, 1, 800))
            out["shapes"][str(hv)] = {"x": st[0].tolist(), "y": st[1].tolist(), "z": st[2].tolist()}
    return out


def _changes(h, stable, lead_re):
    """h where the verdict changes: the zero of Re lambda_lead interpolated between the two points."""
    out = []
    for i in range(len(h) - 1):
        if stable[i] != stable[i + 1]:
            a, b = lead_re[i], lead_re[i + 1]
            out.append(float(h[i] + (h[i + 1] - h[i]) * (-a) / (b - a)) if b != a else float(h[i]))
    return out


def _stability_meta(r, h):
    sb = r["stability"]
    st = np.array(sb["stable"], dtype=bool)
    lre = np.array(sb["lead_re"])
    inner = (h > 0)
    err = np.array(sb["lead_error"])
    i_max = int(np.argmax(np.where(inner, lre, -np.inf))) if inner.any() else -1
    return {"n": sb["n"], "n_check": sb["n_check"], "all_stable": bool(st.all()), "n_points": int(h.size),
            "n_stable": int(st.sum()),
            # the computed error of each state's leading growth rate (rotating_stability.lead_error:
            # a second degree with the frame turned): its largest value bounds every Re lambda the
            # verdict rests on; each verdict is safe where |Re lambda_lead| exceeds it
            "max_lead_error": float(err.max()), "h_of_max_lead_error": float(h[int(np.argmax(err))]),
            "lead_error_of_max_lead_re": float(err[i_max]) if i_max >= 0 else float("nan"),
            "verdicts_exceed_error": bool(np.all(np.abs(lre) > err)),
            "changes_h": _changes(h, st, lre), "max_symmetry_error": float(np.max(sb["symmetry_error"])),
            "max_lead_re_h_gt_0": float(lre[inner].max()) if inner.any() else float("nan"),
            "h_of_max_lead_re": float(h[inner][np.argmax(lre[inner])]) if inner.any() else float("nan"),
            "lead_re_last": float(lre[-1]), "h_last": float(h[-1]),
            "max_mu_period_h_gt_0": float(np.max(np.array(sb["mu_period"])[inner])) if inner.any() else float("nan")}


def _stability_row(n, r, h) -> Comparison:
    """The REPORT row: which helical states are stable (the verdict computed from the eigenvalues)."""
    m = _stability_meta(r, h)
    if m["all_stable"]:
        ours = (f"all {m['n_points']} states stable, 0 <= h <= {m['h_last']:.4f} (largest non-trivial Re lambda "
                f"{m['max_lead_re_h_gt_0']:.2e} +- {m['lead_error_of_max_lead_re']:.1e} at h = {m['h_of_max_lead_re']:.4f}, "
                f"{m['lead_re_last']:.2e} at the last h; every |Re lambda_lead| above its error: "
                f"{'yes' if m['verdicts_exceed_error'] else 'NO'})")
    else:
        ours = (f"{m['n_stable']} of {m['n_points']} states stable; the verdict changes at h = "
                + ", ".join(f"{x:.4f}" for x in m["changes_h"]))
    return Comparison(f"(added) which helical states are stable ({n} links, L = {r['L']:.4f}): 3-D linearisation "
                      "Eq. S4 of every branch state", "- (simulations reach them: attractors)", ours,
                      m["max_lead_error"],
                      f"rotating_stability, Chebyshev n = {m['n']}; uncertainty: the largest computed error of a "
                      f"state's leading growth rate (at h = {m['h_of_max_lead_error']:.4f}; |Re lambda(n) - Re lambda"
                      f"(n' = {m['n_check']}, frame turned)| and the symmetry modes' errors, lead_error)", None)


def compute(p: dict, ctx) -> FigureData:
    from wavefamily.chain.sweep import map_points

    t0 = time.perf_counter()
    stab = bool(p.get("stability", False))
    keys = {n: {"fig": NAME, "links": n, "h_end": p["h_end"], "tol": p["tol"], "ds_max": p["ds_max"],
                "shape_h": p["shape_h"], "stability": stab, "lead_error": stab} for n in p["links"]}
    # each chain length is an independent point: stored ones are read back, the others run through
    # the package's point driver (map_points: reproduce's --jobs processes, else serially), the
    # longest (most links) first, each stored as it finishes
    found: dict = {n: ctx.probe(keys[n]) for n in p["links"]}
    todo = sorted((n for n in p["links"] if found[n] is None), reverse=True)
    for n in todo:
        ctx.progress(f"helix branch, {n} links (L = {n / RHO0:.4f}) to h = {p['h_end']}")

    def done(n, value):
        found[n] = ctx.memo(keys[n], lambda: value)
        ctx.progress(f"helix branch, {n} links: {len(value['h'])} states, {value['status']}")

    map_points(_helix, [(n, (n, p["h_end"], p["tol"], p["ds_max"], p["shape_h"], stab)) for n in todo], done)
    runs: dict = {n: found[n] for n in p["links"]}
    tables = {}
    meta = {"level_note": ("quick: tol 1e-6, h up to 0.9, steps <= 0.06; full: tol 1e-8, h up to 0.995 "
                           "(or the end of the helix), steps <= 0.02"), "rho0": RHO0}
    comps = []
    num = {"links": [int(n) for n in runs]}  # the numbers; the verdicts from them (verdicts)
    for n, r in runs.items():
        h = np.array(r["h"])
        P = np.array(r["period"])
        Rc = np.array(r["Rc_mid"])
        a = np.array(r["alpha_mid"])
        # <t_z> -> 1 where the helix straightens; rounding may put it a hair above 1
        P_alpha = 2 * np.pi * Rc * np.sqrt(np.clip(1 - a**2, 0.0, None))
        P_h = 2 * np.pi * Rc * np.sqrt(1 - h**2)
        tables[f"links{n}"] = {"h": h, "omega": np.array(r["omega"]), "period": P, "Rc_mid": Rc, "alpha_mid": a,
                               "P_PvsRc_alpha": P_alpha, "P_PvsRc_h": P_h,
                               "n_nodes": np.array(r["n_nodes"], dtype=float)}
        if "stability" in r:
            sb = r["stability"]
            tables[f"links{n}"].update({"lead_re": np.array(sb["lead_re"]), "lead_im": np.array(sb["lead_im"]),
                                        "mu_period": np.array(sb["mu_period"]),
                                        "symmetry_error": np.array(sb["symmetry_error"]),
                                        "lead_error": np.array(sb["lead_error"]),
                                        "stable": np.array(sb["stable"], dtype=float)})
            comps.append(_stability_row(n, r, h))
            meta[f"stability{n}"] = _stability_meta(r, h)
        for k, s in r["shapes"].items():
            tables[f"shape{n}_h{float(k):g}"] = {"x": np.array(s["x"]), "y": np.array(s["y"]), "z": np.array(s["z"])}
        low = h <= 0.7 + 1e-12
        dev_alpha = float(np.max(np.abs(a[low] - h[low])))
        dev_P = float(np.max(np.abs(P[low] - P_alpha[low]) / P[low]))
        dev_Ph = float(np.max(np.abs(P[low] - P_h[low]) / P[low]))
        Rc_spread = float((Rc[low].max() - Rc[low].min()) / Rc[low].mean())
        meta_n: dict = {"L": r["L"], "status": r["status"], "h_last": r["h_last"], "folds": r["folds"],
                        "max_nodes_used": r["max_nodes_used"], "n_points": int(h.size),
                        "max_alpha_minus_h_h_le_0.7": dev_alpha, "max_rel_PvsRc_alpha_h_le_0.7": dev_P,
                        "max_rel_PvsRc_h_h_le_0.7": dev_Ph, "Rc_spread_h_le_0.7": Rc_spread}
        meta[f"links{n}"] = meta_n
        from wavefamily.filament.onset import H_MAX_ONSET

        if r["status"] != "CONVERGED" and h.size and float(h[-1]) > H_MAX_ONSET:
            # onset_length cannot resolve the straight state beyond H_MAX_ONSET (the full level's
            # 128-link branch ends on the straight state at h = 0.984): no Hopf-length row, the reason recorded
            meta_n["L_H_at_h_last"] = (f"not computed: h_last = {float(h[-1]):.6f} > {H_MAX_ONSET}, "
                                                  "beyond onset_length's range")
        elif r["status"] != "CONVERGED" and h.size:
            # the branch ended before h_end: it should end on the Hopf point of the straight
            # state, L_H(h_last) = L with omega_H = Omega (docs/filament.md)
            from wavefamily.filament.onset import onset_length

            L_H, w_H = onset_length(float(h[-1]))
            meta_n.update({"L_H_at_h_last": L_H, "omega_H_at_h_last": w_H,
                                      "omega_last": float(r["omega"][-1])})
            comps.append(Comparison(f"(added) the helix ({n} links) ends where the straight state's Hopf length "
                                    f"L_H(h) equals L: L_H(h_last = {h[-1]:.6f})", f"L = {r['L']:.6f}", L_H, 1e-4,
                                    "onset_length (collocation n = 64) at the last converged h", None))
        method = f"continuation in h of the co-rotating BVP (Eq. R3), L = {r['L']:.4f}, tol {p['tol']}"
        num[f"PvsRc_dev_{n}"], num[f"Rc_spread_{n}"] = dev_P, Rc_spread
        v = verdicts(dict(num, links=[int(n)]))
        comps += [
            Comparison(f"alpha = h (Sec. Steady State; {n} links, h <= 0.7): max |<t_z>_mid - h|", "alpha = h",
                       dev_alpha, p["tol"] * 10, method, None),
            Comparison(f"Eq. PvsRc, P' = 2 pi Rc sqrt(1 - alpha^2), alpha measured ({n} links, h <= 0.7): max relative deviation",
                       "excellent agreement within finite-size effects", dev_P, p["tol"] * 10, method, v[f"PvsRc_{n}"]),
            Comparison(f"Eq. PvsRc with alpha = h ({n} links, h <= 0.7): max relative deviation", "-", dev_Ph,
                       p["tol"] * 10, method, None),
            Comparison(f"R_c nearly constant for h < 0.7 ({n} links): (max - min)/mean of Rc_mid", "nearly constant",
                       Rc_spread, p["tol"] * 10, method, v[f"Rc_constant_{n}"]),
        ]
    if len(runs) == 2:
        (n1, r1), (n2, r2) = runs.items()
        h1, h2 = np.array(r1["h"]), np.array(r2["h"])
        grid = np.linspace(0.0, min(0.7, h1.max(), h2.max()), 36)
        dRc = np.abs(np.interp(grid, h1, r1["Rc_mid"]) - np.interp(grid, h2, r2["Rc_mid"])) / np.interp(grid, h2, r2["Rc_mid"])
        dP = np.abs(np.interp(grid, h1, r1["period"]) - np.interp(grid, h2, r2["period"])) / np.interp(grid, h2, r2["period"])
        hi = np.linspace(0.7, min(0.9, h1.max(), h2.max()), 12)  # below the ends of the helices
        dRc_hi = np.abs(np.interp(hi, h1, r1["Rc_mid"]) - np.interp(hi, h2, r2["Rc_mid"])) / np.interp(hi, h2, r2["Rc_mid"])
        meta["rel_diff_64_128_Rc_h_le_0.7"] = float(dRc.max())
        meta["rel_diff_64_128_P_h_le_0.7"] = float(dP.max())
        meta["rel_diff_64_128_Rc_h_0.7_0.9"] = float(dRc_hi.max())
        num["Rc_links_rel"], num["P_links_rel"] = float(dRc.max()), float(dP.max())
        v = verdicts(num)
        comps += [
            Comparison("Fig. RadCurvVSh: Rc for 64 links very close to 128 links except at the highest h (max rel. diff, h <= 0.7)",
                       "very close", float(dRc.max()), None, "both branches interpolated in h", v["Rc_links"]),
            Comparison("Fig. RadCurvVSh: ... and at the highest h (max rel. diff, 0.7 <= h <= 0.9)", "differ", float(dRc_hi.max()),
                       None, "both branches interpolated in h", None),
            Comparison("Fig. PeriodVSh(a): periods of 64 and 128 links agree at all h (max rel. diff, h <= 0.7)",
                       "good agreement", float(dP.max()), None, "both branches interpolated in h", v["P_links"]),
        ]
    meta["verdict_numbers"] = num
    meta["seconds"] = time.perf_counter() - t0
    return FigureData(tables=tables, meta=meta, comparisons=tuple(comps))


def _styled(ax, x, y, stable, color, label):
    """Solid where stable, dashed where not (each segment takes the verdict of its left point)."""
    x, y = np.asarray(x), np.asarray(y)
    if stable is None:
        ax.plot(x, y, "-", color=color, label=label)
        return
    st = np.asarray(stable) > 0.5
    first = True
    i = 0
    while i < x.size - 1:
        j = i
        while j < x.size - 1 and st[j] == st[i]:
            j += 1
        ax.plot(x[i:j + 1], y[i:j + 1], "-" if st[i] else "--", color=color, label=label if first else None)
        first = False
        i = j


def plot(data: FigureData, stem) -> None:
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(15, 8.4))
    ax = [fig.add_subplot(2, 3, i + 1) for i in range(3)]
    ax3 = fig.add_subplot(2, 3, 4, projection="3d")
    ax5 = fig.add_subplot(2, 3, 5)
    ax6 = fig.add_subplot(2, 3, 6)
    runs = sorted((int(k[5:]), v) for k, v in data.tables.items() if k.startswith("links"))
    for j, (n, t) in enumerate(runs):
        c = f"C{j}"
        stable = t.get("stable")
        _styled(ax[0], t["h"], t["Rc_mid"], stable, c, f"{n} links (L = {data.meta[f'links{n}']['L']:.2f})")
        _styled(ax[1], t["h"], t["period"], stable, c, f"P' (BVP), {n} links")
        ax[1].plot(t["h"], t["P_PvsRc_alpha"], ":", color=c, lw=1, label=f"2 pi Rc sqrt(1-alpha^2), {n}")
        ax[2].plot(t["h"], t["alpha_mid"] - t["h"], "-", color=c, label=f"{n} links")
        if "lead_re" in t:
            _styled(ax5, t["h"], t["lead_re"], stable, c, f"{n} links")
            _styled(ax6, t["h"], t["mu_period"], stable, c, f"{n} links")
            for hc in data.meta.get(f"stability{n}", {}).get("changes_h", []):
                for a in (ax[1], ax5):
                    a.axvline(hc, color=c, lw=0.8, ls="-.")
                    a.plot([hc], [0 if a is ax5 else np.interp(hc, t["h"], t["period"])], "kx", ms=8)
    ax[0].set_xlabel("h")
    ax[0].set_ylabel("Rc_mid / rho0")
    ax[0].set_yscale("log")  # Rc_mid -> inf where the helix ends on the straight state
    ax[0].set_title("(a) radius of curvature at L/2 (solid: stable, dashed: unstable)")
    ax[1].set_xlabel("h")
    ax[1].set_ylabel("P'")
    ax[1].set_title("(b) period and Eq. PvsRc (x: change of stability)")
    ax[2].set_xlabel("h")
    ax[2].set_ylabel("<t_z>_mid - h")
    ax[2].axhline(0, color="k", lw=0.5)
    ax[2].set_title("(c) alpha (mean t_z, middle half) - h")
    ax5.set_xlabel("h")
    ax5.set_ylabel("Re lambda (leading non-trivial)")
    ax5.set_yscale("symlog", linthresh=1e-3)
    ax5.axhline(0, color="k", lw=0.5)
    ax5.set_title("(e) leading growth rate, Eq. S4 (h = 0: tilts excluded, symmetry)")
    ax6.set_xlabel("h")
    ax6.set_ylabel("|exp(lambda P')|")
    ax6.axhline(1, color="k", lw=0.5)
    ax6.set_title("(f) leading Floquet multiplier per rotation period")
    for a in ax + [ax5, ax6]:
        if a.get_legend_handles_labels()[0]:
            a.legend(fontsize=7)
    shapes = sorted((k, v) for k, v in data.tables.items() if k.startswith("shape"))
    for j, (k, s) in enumerate(shapes[:4]):
        ax3.plot(s["x"], s["y"], s["z"], lw=0.8, label=k.replace("shape", "").replace("_", " links, "))
    ax3.set_box_aspect((1, 1, 2))
    ax3.set_title("(d) helices (tether at 0, k = z)")
    if shapes:
        ax3.legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(str(stem) + ".png", dpi=130)
    fig.savefig(str(stem) + ".pdf")
    plt.close(fig)
