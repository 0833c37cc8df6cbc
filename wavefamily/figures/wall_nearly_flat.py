"""The wall scene's nearly flat states at 0.415 <= h <= 0.45 (issues 10 and 11): periodic orbits,
slowly attracting ones, a torus or chaos -- and why the sweeps' window test never called them stationary.

Per h (:mod:`wavefamily.dynamics.nearly_flat`): the successive distances of the Poincare return points
of a long run from the straight start (with the fitted exponential rate beside log|mu_max| / P' of the
orbit shot from the run's final state), the section points, the tip's spectrum, the k = 3 Lyapunov
exponents, and the window test started on the orbit.  Quick level: the committed study
(``wavefamily/dynamics/nearly_flat_N64.json``, written by ``scripts/wall_nearly_flat.py --commit``,
sealed and verified on read; its solvers' source fingerprint is compared with the current one in
meta["provenance"]) -- nothing is simulated.  Full level: the 64-link study computed through the
shared memos ``cache/nearly_flat`` (every stage of every h one memo; hours on a loaded machine).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from wavefamily.figures._framework import Comparison, FigureData

NAME = "wall_nearly_flat"
PAPER_LABEL = None
TITLE = "The wall's nearly flat states (0.415 <= h <= 0.45): periodic orbits, their approach and the window test"

VERDICT_CODE = {"periodic": 1, "slowly attracting periodic": 2, "quasi-periodic": 3, "chaotic": 4,
                "undetermined": 0}
COMMITTED = "nearly_flat_N{links}.json"


def verdicts(num: dict) -> dict:
    """The REPORT rows' verdicts from their numbers (lists over ``num["h"]``): ``lambda`` / ``lambda_err``
    (k exponents per h, units of omega0), ``orbit_ok``, ``mu_max``, ``P``, ``distance`` (the long run's
    final state from the shot orbit), ``on_orbit_stationary`` and ``t_test`` (the sweep's t_max in units
    of 1/omega0).  Per h: ``verdict_{h}`` (the code of :func:`wavefamily.dynamics.nearly_flat.verdict`)
    and ``test_blamed_{h}``; overall ``chaos`` (some h chaotic) and ``all_periodic`` (every h a periodic
    orbit, slowly attracting or not)."""
    from wavefamily.dynamics.nearly_flat import verdict

    out = {}
    codes = []
    for i, h in enumerate(num["h"]):
        lam = num["lambda"][i]
        ly = None if lam is None else {"exponents": lam, "errors": num["lambda_err"][i]}
        orbit = None if num["mu_max"][i] is None else {"ok": bool(num["orbit_ok"][i]), "mu_max": num["mu_max"][i],
                                                         "P": num["P"][i], "distance": num["distance"][i]}
        st = num["on_orbit_stationary"][i]
        ap = {"law": num["approach_law"][i], "decay": num["approach_decay"][i]}
        v = verdict(lyap=ly, approach=ap, orbit=orbit, on_orbit=None if st is None else {"stationary": st},
                    t_test=num["t_test"][i])
        out[f"verdict_{h:g}"] = VERDICT_CODE[v["verdict"]]
        out[f"test_blamed_{h:g}"] = bool(v["window_test_blamed"])
        codes.append(v["verdict"])
    out["chaos"] = "chaotic" in codes
    out["all_periodic"] = bool(codes) and all(c in ("periodic", "slowly attracting periodic") for c in codes)
    return out


def params(level: str) -> dict:
    if level == "quick":
        return {"links": 64, "source": "committed"}
    return {"links": 64, "source": "compute", "h": [0.41, 0.415, 0.42, 0.43, 0.45], "t_long": 6000.0,
            "t_flat": 3000.0, "lyap_t": 2000.0}


def load_committed(links: int, folder=None) -> dict | None:
    """The committed study (sealed; None if absent or damaged) with ``provenance``: the solvers'
    fingerprint that made it and whether it is the current source's."""
    from wavefamily import store
    from wavefamily.dynamics.nearly_flat import SOLVER_MODULES

    folder = Path(folder) if folder is not None else Path(__file__).resolve().parents[1] / "dynamics"
    rec = store.read_json(folder / COMMITTED.format(links=int(links)))
    if rec is None:
        return None
    now = store.fingerprint(*SOLVER_MODULES)
    rec["provenance"] = {"created": rec.get("created"), "made_by": rec.get("runs", rec.get("made_by")),
                         "solver_fingerprint": rec.get("solver_fingerprint"), "current_fingerprint": now,
                         "current": rec.get("solver_fingerprint") == now}
    return rec


def _study(p, ctx) -> dict | None:
    from wavefamily.dynamics import nearly_flat as nf

    if p["source"] == "committed":
        return load_committed(p["links"])
    shared = ctx.shared("nearly_flat", *nf.SOLVER_MODULES)
    pts = []
    for i, h in enumerate(p["h"]):
        ctx.progress(f"h = {h}", i, len(p["h"]))
        pt = nf.run_point(p["links"], h, memo=shared.memo, t_long=p["t_long"], t_flat=p["t_flat"], lyap_t=p["lyap_t"],
                          progress=ctx.progress)
        pts.append(nf.summary_of(pt))
    return {"links": p["links"], "points": pts, "solver_fingerprint": shared.fingerprint,
            "provenance": {"computed": True}}


def _g(d, *keys, default=math.nan):
    for k in keys:
        if not isinstance(d, dict) or k not in d or d[k] is None:
            return default
        d = d[k]
    return d


def _extend(table: dict, h: float, **columns) -> None:
    """Append equal-length columns (and h for each row) to a table of lists."""
    n = len(next(iter(columns.values())))
    table["h"].extend([h] * n)
    for k, v in columns.items():
        table[k].extend(float(x) for x in v)


def compute(p: dict, ctx) -> FigureData:
    st = _study(p, ctx)
    pts = [] if st is None else sorted(st["points"], key=lambda q: q["h"])
    cols: dict[str, list] = {k: [] for k in ("h", "verdict", "P", "mu_max", "lambda1", "lambda1_err", "lambda2", "lambda2_err",
                            "lambda3", "lambda3_err", "rate", "rate_err", "rate_predicted", "t_settle",
                            "sim_stationary", "on_orbit_stationary", "emulation_Rc_change", "Rc_min", "Rc_max",
                            "flatness", "distance", "flat_start_distance")}
    dist: dict[str, list] = {k: [] for k in ("h", "t", "d", "used")}
    sec: dict[str, list] = {k: [] for k in ("h", "x", "y", "z")}
    spec: dict[str, list] = {k: [] for k in ("h", "f", "psd")}
    mult: dict[str, list] = {k: [] for k in ("h", "re", "im")}
    num: dict[str, list] = {k: [] for k in ("h", "lambda", "lambda_err", "orbit_ok", "mu_max", "P", "distance",
                           "on_orbit_stationary", "t_test", "approach_law", "approach_decay")}
    for q in pts:
        h = q["h"]
        lam = _g(q, "lyapunov", "exponents", default=[math.nan] * 3) + [math.nan] * 3
        err = _g(q, "lyapunov", "errors", default=[math.nan] * 3) + [math.nan] * 3
        row = {"h": h, "verdict": VERDICT_CODE[q["verdict"]["verdict"]], "P": _g(q, "orbit", "P"),
               "mu_max": _g(q, "orbit", "mu_max"), "lambda1": lam[0], "lambda1_err": err[0], "lambda2": lam[1],
               "lambda2_err": err[1], "lambda3": lam[2], "lambda3_err": err[2], "rate": _g(q, "approach", "rate"),
               "rate_err": _g(q, "approach", "rate_err"), "rate_predicted": _g(q, "rate_check", "predicted"),
               "t_settle": q["verdict"].get("t_settle", math.nan),
               "sim_stationary": float(_g(q, "sim", "stationary", default=math.nan)),
               "on_orbit_stationary": float(_g(q, "on_orbit", "stationary", default=math.nan)),
               "emulation_Rc_change": _g(q, "window_emulation", "max_Rc_change"),
               "Rc_min": _g(q, "orbit", "Rc_min_prime"), "Rc_max": _g(q, "orbit", "Rc_max_prime"),
               "flatness": _g(q, "orbit", "flatness"), "distance": _g(q, "orbit", "distance"),
               "flat_start_distance": _g(q, "flat_start", "final_section_distance")}
        for k, v in row.items():
            cols[k].append(float(v))
        dd = q.get("distances", {})
        _extend(dist, h, t=dd.get("t", []), d=dd.get("d", []), used=[float(u) for u in dd.get("used", [])])
        sp_ = np.asarray(q.get("plot", {}).get("section", []), float).reshape(-1, 3)
        _extend(sec, h, x=sp_[:, 0], y=sp_[:, 1], z=sp_[:, 2])
        _extend(spec, h, f=q.get("plot", {}).get("f", []), psd=q.get("plot", {}).get("psd", []))
        mu_ = np.asarray(_g(q, "orbit", "mu", default=[]), float).reshape(-1, 2)
        _extend(mult, h, re=mu_[:, 0], im=mu_[:, 1])
        orb = q.get("orbit")
        num["h"].append(h)
        num["lambda"].append(q["lyapunov"]["exponents"] if q.get("lyapunov") else None)
        num["lambda_err"].append(q["lyapunov"]["errors"] if q.get("lyapunov") else None)
        num["orbit_ok"].append(bool(orb["ok"]) if orb else False)
        num["mu_max"].append(orb["mu_max"] if orb else None)
        num["P"].append(orb["P"] if orb else None)
        num["distance"].append(orb["distance"] if orb else None)
        num["on_orbit_stationary"].append(_g(q, "on_orbit", "stationary", default=None))
        num["t_test"].append(q["verdict"].get("t_test"))
        num["approach_law"].append(_g(q, "approach", "law", default=None))
        num["approach_decay"].append(_g(q, "approach", "decay", default=0.0))
    v = verdicts(num) if pts else {"chaos": False, "all_periodic": False}
    comps = []
    for q in pts:
        h = q["h"]
        vv = q["verdict"]
        lam = _g(q, "lyapunov", "exponents", default=None)
        err = _g(q, "lyapunov", "errors", default=None)
        ours = (f"{vv['verdict']}: P' = {_g(q, 'orbit', 'P'):.8g}, |mu_max| = {_g(q, 'orbit', 'mu_max'):.4g}"
                + (f", lambda = " + ", ".join(f"{a:.2g} +- {b:.1g}" for a, b in zip(lam, err)) if lam else "")
                + (f", approach rate {_g(q, 'approach', 'rate'):.4g} (log|mu|/P' = {_g(q, 'rate_check', 'predicted'):.4g})"
                   if "rate_check" in q else "")
                + f"; sweep-setting run from straight: {_g(q, 'sim', 'status', default='-')}"
                + f"; started on the orbit: {_g(q, 'on_orbit', 'status', default='-')}")
        comps.append(Comparison(
            statement=f"what the nearly flat state is at h = {h:g}, {p['links']} links (sweeps: not stationary "
                      f"by t = 6000)", paper="not stated (the paper: 'almost completely flat', sine-like)",
            ours=ours, uncertainty=_g(q, "lyapunov", "errors", default=[None])[0],
            method=("k = 3 Lyapunov exponents (tangent propagation + QR, block error bars), Poincare return "
                    "distances of a t = 6000 run fitted to exp(s t), orbit by Newton-Krylov shooting from the run's "
                    "final state (refined); verdict by wavefamily.dynamics.nearly_flat.verdict: "
                    + "; ".join(vv["reasons"])), agrees=None))
    comps.append(Comparison(
        statement="do the nearly flat states become chaotic (issue 11)?", paper="not asked",
        ours="yes" if v["chaos"] else "no: " + ("every h a periodic orbit" if v["all_periodic"] else
                                                "no h chaotic (see the verdicts per h)"),
        uncertainty=None, method="lambda_1 > max(4 sigma, 0.005 omega0) at some h", agrees=None))
    em = [(q["h"], q.get("window_emulation")) for q in pts if q.get("window_emulation")]
    ctl = [] if st is None else st.get("controls", [])
    if em:
        comps.append(Comparison(
            statement="why the sweeps never called the nearly flat states stationary: the window test on the exact "
                      "orbit (fraction of consecutive window pairs with Rc_mid and P' changes <= rtol 1e-4)",
            paper="not stationary to 1e-4 by t = 6000 (our full-level sweep, 128 links)",
            ours="; ".join(f"h = {h:g}: median Rc_mid change {e['median_Rc_change']:.2g}, pass fraction "
                           f"{e['pass_fraction']:.2f}" for h, e in em)
            + ("; controls (stationary in the sweeps): " + "; ".join(
                f"{c['branch']} h = {c['h']:.4g}: {c['median_Rc_change']:.2g}, {c['pass_fraction']:.2f}" for c in ctl)
               if ctl else ""),
            uncertainty=None,
            method="wavefamily.dynamics.nearly_flat.window_test: simulate's Period and RcMid observables on one recorded "
                   "period of the shot orbit, periodically extended over t_max / window = 40 windows (no dynamics)",
            agrees=None))
    prov = None if st is None else st.get("provenance")
    meta = {"level_note": ("the committed 64-link study (no simulation in this run; scripts/wall_nearly_flat.py)"
                           if p["source"] == "committed" else "the 64-link study computed"),
            "provenance": prov, "controls": ctl, "verdict_codes": VERDICT_CODE, "verdict_numbers": num, "verdicts": v,
            "per_h": [{"h": q["h"], "verdict": q["verdict"], "sim": q.get("sim"), "on_orbit": q.get("on_orbit"),
                       "window_emulation": q.get("window_emulation"), "rate_check": q.get("rate_check"),
                       "approach": q.get("approach"), "flat_start": q.get("flat_start")} for q in pts]}
    tables = {"points": {k: np.array(c, float) for k, c in cols.items()},
              "distances": {k: np.array(c, float) for k, c in dist.items()},
              "section": {k: np.array(c, float) for k, c in sec.items()},
              "spectra": {k: np.array(c, float) for k, c in spec.items()},
              "multipliers": {k: np.array(c, float) for k, c in mult.items()}}
    return FigureData(tables=tables, meta=meta, comparisons=tuple(comps))


def plot(data: FigureData, stem) -> None:
    import matplotlib.pyplot as plt

    t = data.tables["points"]
    d, s, sp, m = (data.tables[k] for k in ("distances", "section", "spectra", "multipliers"))
    hs = list(t["h"])
    cmap = plt.get_cmap("viridis")
    col = {h: cmap(i / max(1, len(hs) - 1)) for i, h in enumerate(hs)}
    fig, ax = plt.subplots(2, 2, figsize=(11, 8.5))
    for i, h in enumerate(hs):
        sel = d["h"] == h
        if np.any(sel):
            ax[0, 0].semilogy(d["t"][sel], d["d"][sel], ".", ms=2, color=col[h], label=f"h = {h:g}")
            r, rp = t["rate"][i], t["rate_predicted"][i]
            u = sel & (d["used"] > 0)
            if np.any(u) and np.isfinite(rp):
                t0, d0 = d["t"][u][0], d["d"][u][0]
                tt = np.array([t0, d["t"][u][-1]])
                ax[0, 0].semilogy(tt, d0 * np.exp(rp * (tt - t0)), "--", color=col[h], lw=0.8)
        sel = s["h"] == h
        if np.any(sel):
            ax[0, 1].plot(s["x"][sel], s["z"][sel], "o", ms=3, mfc="none", color=col[h], label=f"h = {h:g}")
        sel = sp["h"] == h
        if np.any(sel):
            ax[1, 0].semilogy(sp["f"][sel], sp["psd"][sel], lw=0.7, color=col[h], label=f"h = {h:g}")
        sel = m["h"] == h
        if np.any(sel):
            ax[1, 1].plot(m["re"][sel], m["im"][sel], "o", ms=4, color=col[h], label=f"h = {h:g}")
    if d["t"].size:  # the approach takes a few hundred omega0 t; the rest is the floor
        ax[0, 0].set_xlim(0.0, min(float(d["t"].max()), 1500.0))
    ax[0, 0].set_xlabel(r"$\omega_0 t$")
    ax[0, 0].set_ylabel(r"$|p_{k+1} - p_k|/\rho_0$")
    ax[0, 0].set_title("successive Poincare returns (dashed: slope log|mu_max|/P')", fontsize=9)
    ax[0, 0].legend(fontsize=7)
    ax[0, 1].set_xlabel(r"$x_{tip}/\rho_0$ (wall normal)")
    ax[0, 1].set_ylabel(r"$z_{tip}/\rho_0$")
    ax[0, 1].set_title("section y_tip = median, upward: last 60 returns", fontsize=9)
    ax[1, 0].set_xlabel(r"$f/\omega_0$")
    ax[1, 0].set_title("tip power spectrum (second half of the run)", fontsize=9)
    th = np.linspace(0, 2 * np.pi, 300)
    ax[1, 1].plot(np.cos(th), np.sin(th), "k", lw=0.7)
    ax[1, 1].set_aspect("equal")
    ax[1, 1].set_xlim(-1.1, 1.1)
    ax[1, 1].set_ylim(-1.1, 1.1)
    ax[1, 1].set_title("leading non-trivial Floquet multipliers", fontsize=9)
    vc = {v: k for k, v in data.meta.get("verdict_codes", VERDICT_CODE).items()}
    txt = "\n".join(f"h = {h:g}: {vc.get(int(t['verdict'][i]), '?')}, lambda1 = {t['lambda1'][i]:.1e}"
                    for i, h in enumerate(hs))
    ax[1, 1].text(-1.05, -1.05, txt, fontsize=6.5, family="monospace", va="bottom")
    fig.tight_layout()
    fig.savefig(stem.with_suffix(".png"), dpi=120)
    fig.savefig(stem.with_suffix(".pdf"))
    plt.close(fig)
