"""Stability of the chain's rotating (h = 0) and helical (0 < h < 1) states without a wall
(issue 10, "Without a wall"), by shooting with :func:`wavefamily.orbits.periodic_orbit`.

Without a wall the chain's steady states are relative equilibria: they rotate rigidly about k
at the rate Omega.  :func:`periodic_orbit` solves them in the co-rotating frame over a shooting
time T_s = M dt ~ P / 3 and returns the leading Floquet multipliers mu of the monodromy over
T_s (the trivial ones -- rotation about k; at h = 0 also the two tilts of the plane of
rotation, e^{+-i theta} -- identified and removed).  Here every multiplier is also given per
rotation period, mu^(P / T_s) with P = 2 pi / |Omega|, and as an exponent
sigma = log|mu| / T_s' in the paper's time tau = omega0 t (T_s' = omega0 T_s), which is what
the continuum's growth rate (:func:`wavefamily.filament.stability.rotating_stability`) is
compared with: mu_period = exp(sigma P').

:func:`helical_chain_study` walks a grid of h at fixed N, each orbit started from the previous
one (continuation in h; the first from a simulation of the scene to steady), and refines the
grid where the leading per-period multiplier comes near 1 or the verdict changes.  Every point
is a memo of :mod:`wavefamily.store` (keyed by N, h, the predecessor's h and the options, and by
the source fingerprint of this module's closure), so a killed study loses at most the point in
progress and a re-run serves the finished ones.
"""

from __future__ import annotations

import math
import time

import numpy as np

from wavefamily._validate import Budget, BudgetExceeded, ValidationError, array_real, integer, path_writable, real
from wavefamily.errors import SolverError

__all__ = ["helical_chain_point", "helical_chain_study", "HELICAL_REFINE_MU", "DEFAULT_H_GRID"]

#: Refine between grid neighbours where the leading non-trivial multiplier per rotation period
#: exceeds this (the attraction is weak: the approach to a change of stability), or where the
#: verdict differs.
HELICAL_REFINE_MU = 0.9

#: The default grid of h (0.1 steps; the helix of the paper's chain exists up to h ~ 0.95+).
DEFAULT_H_GRID = tuple(round(0.1 * i, 10) for i in range(10))


def _per_period(mu: np.ndarray, T_shoot: float, P_lab: float) -> np.ndarray:
    """mu^(P / T_s) for complex mu (principal branch of the power: the modulus is exact, the
    phase is only defined mod 2 pi / (P / T_s), so only |.| is used downstream)."""
    mu = np.asarray(mu, dtype=complex)
    return np.abs(mu) ** (P_lab / T_shoot) * np.exp(1j * np.angle(mu) * (P_lab / T_shoot))


def helical_chain_point(links: int, h: float, start=None, period: float | None = None, *, tol: float = 1e-9,
                        n_multipliers: int = 8, max_seconds: float | None = None, progress=None) -> dict:
    """One relative equilibrium of the paper's chain (N = links, no wall, 3-D) at flow h and its
    stability.

    Parameters
    ----------
    links : int
        N (the paper: 64, 128).
    h : float
        Flow, 0 <= h < 1.
    start : array, shape (N, 3), optional
        Bead positions near the orbit (e.g. the orbit at a neighbouring h).  None: simulate the
        scene to steady first (as :func:`periodic_orbit` does).
    period : float, optional
        The period guess in simulation time (with ``start``).
    tol, n_multipliers, max_seconds : the shooting's OrbitOptions (residual, multipliers, budget).

    Returns
    -------
    dict (JSON-able)
        ``h``, ``links``, ``status`` (the OrbitStatus code), ``ok``, ``stability`` (the orbit's
        verdict), ``P`` (P'), ``omega`` (Omega' = 2 pi / P' with the sign of the rotation),
        ``T_shoot_prime`` (omega0 T_s), ``multipliers`` (non-trivial, [re, im] over T_s, by
        decreasing modulus), ``mu_period`` (their moduli per rotation period),
        ``mu_lead_period`` (the largest), ``sigma_lead`` (log of the leading |mu| / T_s'),
        ``trivial_error``, ``residual``, ``flow_maps``, ``seconds``, ``state`` (positions, list of
        N triples; the start of the next point).
    """
    from wavefamily.orbits.chain import periodic_orbit
    from wavefamily.orbits.core import OrbitOptions
    from wavefamily.scene import paper_scene

    links = integer("links", links, 2, 4096)
    h = real("h", h, 0.0, 1.0, hi_open=True)
    if start is not None:
        start = array_real("start", start)  # its shape is checked by periodic_orbit
    opts = OrbitOptions(tol=tol, n_multipliers=n_multipliers, max_seconds=max_seconds)
    scene = paper_scene(links, h=h, wall=False)
    t0 = time.perf_counter()
    o = periodic_orbit(scene, start=start, period=period, kind="relative_equilibrium" if start is not None else "auto",
                       options=opts, raise_on_failure=False, progress=progress)
    omega0 = o.info.get("omega0", float("nan"))
    T_s = float(o.info.get("T_shoot", float("nan")))
    out = {"links": links, "h": h, "status": o.status.code, "ok": bool(o.ok), "kind": o.kind.value,
           "stability": o.stability.value, "residual": float(o.residual), "trivial_error": float(o.trivial_error),
           "flow_maps": int(o.flow_maps), "seconds": time.perf_counter() - t0, "started_from": "simulation" if start is None else "start"}
    if o.kind.value != "relative_equilibrium" or not math.isfinite(T_s):
        out.update({"P": float("nan"), "state": None})
        return out
    # the non-trivial multipliers: drop those the symmetries pin (as _classify does, nearest first)
    mult = np.asarray(o.multipliers, dtype=complex)
    left = list(range(mult.size))
    for e in o.trivial_multipliers:
        if left:
            j = min(left, key=lambda i: abs(mult[i] - e))
            left.remove(j)
    rest = mult[left]
    rest = rest[np.argsort(-np.abs(rest), kind="stable")]
    P_lab = float(o.rotation_period)  # 2 pi / |Omega| in simulation time
    mp = np.abs(_per_period(rest, T_s, P_lab))
    Tsp = T_s * omega0
    lead = float(np.abs(rest[0])) if rest.size else float("nan")
    out.update({"P": float(o.P), "omega": float(math.copysign(2 * math.pi / o.P, o.rotation_rate)),
                "T_shoot_prime": Tsp, "period_sim": float(o.period),
                "multipliers": [[float(m.real), float(m.imag)] for m in rest],
                "mu_period": [float(m) for m in mp], "mu_lead_period": float(mp[0]) if mp.size else float("nan"),
                "sigma_lead": math.log(lead) / Tsp if lead > 0 else float("-inf"),
                "Rc_mid": o.info.get("Rc_mid"), "state": np.asarray(o.state).tolist()})
    return out


def _fingerprint():
    from wavefamily import store

    return store.fingerprint("wavefamily.orbits.helical")


def helical_chain_study(links: int, h_values=DEFAULT_H_GRID, *, folder, refine: int = 3, force: bool = False,
                        tol: float = 1e-9, max_seconds: float | None = None, progress=None) -> dict:
    """The chain's relative equilibria along h at N = links, with their stability (resumable).

    Parameters
    ----------
    links : int
    h_values : sequence of float
        Increasing, in [0, 1); the first orbit is reached by simulating its scene, each next
        one is started from the previous (continuation in h).
    folder : path
        Memo folder of :class:`wavefamily.store.Memo` (one file per point).
    refine : int
        Rounds of bisection between neighbours whose leading per-period multiplier exceeds
        :data:`HELICAL_REFINE_MU` or whose verdicts differ (0: none).
    force : bool
        Recompute points already stored.
    tol : float
        Shooting residual.
    max_seconds : float, optional
        Wall-time budget of the whole study: when it is used up the study stops after the point
        in progress and returns ``status = "budget"`` with the points done.
    progress : callable(str) or None

    Returns
    -------
    dict
        ``links``, ``points`` (the dicts of :func:`helical_chain_point`, without ``state``, by
        increasing h), ``status`` ("done" / "budget" / "failed"), ``changes`` (h intervals where
        the verdict changes), ``seconds``.
    """
    from wavefamily import store

    links = integer("links", links, 2, 4096)
    hs = [real("h_values", v, 0.0, 1.0, hi_open=True) for v in h_values]
    if not hs or any(b <= a for a, b in zip(hs, hs[1:])):
        raise ValidationError("h_values", h_values, "a non-empty increasing sequence in [0, 1)")
    refine = integer("refine", refine, 0, 10)
    folder = path_writable("folder", folder)
    memo = store.Memo(folder, _fingerprint(), force=force)
    budget = Budget(max_seconds=max_seconds, progress=progress).start()
    say = budget.report
    t0 = time.perf_counter()
    pts: dict[float, dict] = {}
    status = "done"

    def run(h, prev):
        key = {"study": "helical_chain", "links": links, "h": h, "prev_h": None if prev is None else prev["h"],
               "tol": tol}
        start = None if prev is None or prev.get("state") is None else prev["state"]
        per = None if prev is None or start is None else prev["period_sim"]

        def fn():
            say(f"N = {links}, h = {h:.6g} (from {'simulation' if start is None else 'h = %.6g' % prev['h']})")
            left = None if max_seconds is None else max(1.0, max_seconds - budget.elapsed)
            p = helical_chain_point(links, h, start=start, period=per, tol=tol, max_seconds=left, progress=progress)
            if start is not None and not p["ok"] and p["status"] != "budget":
                # the continuation step failed: start from the simulation instead
                q = helical_chain_point(links, h, tol=tol, max_seconds=left, progress=progress)
                q["continuation_failed"] = p["status"]
                p = q
            if p["status"] == "budget":  # not stored: the point is recomputed by the next run
                raise BudgetExceeded("wall-time", f"{max_seconds:g} s", f"{budget.elapsed:.1f} s")
            return p

        p = memo(key, fn)
        say(f"  N = {links}, h = {h:.6g}: {p['status']}, {p['stability']}, mu_lead/period = "
            f"{p.get('mu_lead_period', float('nan')):.4g}")
        return p

    try:
        prev = None
        for h in hs:
            budget.tick(0, note=f"N = {links}, h = {h}")
            p = run(h, prev)
            pts[h] = p
            prev = p if p.get("state") is not None else prev
        for _ in range(refine):
            new = []
            keys = sorted(pts)
            for a, b in zip(keys, keys[1:]):
                pa, pb = pts[a], pts[b]
                weak = max(pa.get("mu_lead_period", 0.0) or 0.0, pb.get("mu_lead_period", 0.0) or 0.0) > HELICAL_REFINE_MU
                if weak or pa["stability"] != pb["stability"]:
                    new.append((round(0.5 * (a + b), 12), pa))
            if not new:
                break
            for h, pa in new:
                budget.tick(0, note=f"N = {links}, refine h = {h}")
                pts[h] = run(h, pa if pa.get("state") is not None else None)
    except BudgetExceeded:
        status = "budget"
    keys = sorted(pts)
    points = [{k: v for k, v in pts[h].items() if k != "state"} for h in keys]
    if status == "done" and not all(p["ok"] for p in points):
        status = "failed"
    changes = [[a["h"], b["h"]] for a, b in zip(points, points[1:]) if a["stability"] != b["stability"]]
    return {"links": links, "points": points, "status": status, "changes": changes,
            "seconds": time.perf_counter() - t0}
