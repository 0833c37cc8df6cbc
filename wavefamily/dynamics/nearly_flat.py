"""The wall scene's nearly flat states (issues 10 and 11): what are the states at 0.415 <= h <= 0.45
that the paper-setting sweeps never called stationary by t = 6000?

The wall scene is ``wavefamily.orbits.wall.wall_scene(N, h)`` (Eq. microtubule with Eq. wallforce,
the wall the y-z plane).  Four independent kinds of evidence are computed per h, each by the package's
existing solvers (read only):

1. **the approach** (:func:`approach_fit`): a long simulation (``tip_series``, every step sampled), its
   Poincare section (upward crossings of the tip's in-plane coordinate y through its late median,
   :func:`wavefamily.dynamics.diagnostics.poincare_section`), and the distances of successive return
   points d_k = |p_{k+1} - p_k| against time.  An attracting periodic orbit with leading non-trivial
   multiplier mu gives d_k ~ |mu|^k = exp(s t) with s = log|mu| / T (exponential, not algebraic); a
   torus or chaos gives d_k that do not decay.  The fit is restricted to d_k above the section's
   measurement floor, estimated from the same series sampled at twice the step (linear interpolation
   error ~ step^2);
2. **Lyapunov exponents** (k = 3, :func:`wavefamily.lyapunov`, block error bars, units of omega0):
   a periodic orbit has lambda_1 = 0 (time translation) and lambda_2 = log|mu_max| / P' < 0; a
   torus a second zero; chaos lambda_1 > 0;
3. **the orbit** (:func:`wavefamily.orbits.periodic_orbit` from the long run's final state, refined by
   :func:`wavefamily.orbits.wall.refine_orbit`): residual, period and Floquet multipliers; the
   identity s = log|mu_max| / T between 1 and 3 is checked (:func:`rate_check`);
4. **the stationarity test on the orbit** (``simulate`` with the sweep's settings -- window 150,
   rtol 1e-4 -- started *on* the converged orbit): if even that run is not called stationary, the
   failure is the window test's, not the dynamics'.  :func:`window_test` runs the same test (the package's own
   Rc_mid and period observables) on the orbit's recorded period, periodically extended: what the test
   reports on an exactly periodic motion, with no dynamics at all.

:func:`verdict` turns these numbers into the per-h verdict ("periodic", "slowly attracting periodic",
"quasi-periodic", "chaotic", "undetermined") by stated rules.  :func:`run_point` computes one h with
every stage stored through a :class:`wavefamily.store.Memo` (one memo per stage), so that a kill loses
at most the stage in progress.  ``scripts/wall_nearly_flat.py`` runs the study.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from wavefamily import store
from wavefamily._validate import ValidationError, array_real, integer, real

__all__ = ["ApproachFit", "approach_fit", "section_of", "section_floor", "tail_floor", "rate_check", "window_test", "orbit_distance", "orbit_period", "control_orbits", "control_state", "CONTROL_H", "verdict", "VERDICTS",
           "SWEEP", "SOLVER_MODULES", "study_memo", "run_point", "summary_of", "markdown_table", "markdown_window_table", "flat_start", "N_WINDOWS"]

#: the paper-setting sweep's stationarity test (wavefamily.figures.wall_period_vs_h, full level)
SWEEP = {"t_max": 6000.0, "window": 150.0, "rtol": 1e-4}
#: the verdicts :func:`verdict` can give
VERDICTS = ("periodic", "slowly attracting periodic", "quasi-periodic", "chaotic", "undetermined")
#: the solvers whose source keys the stored runs (not this module's analysis)
SOLVER_MODULES = ("wavefamily.chain.simulate", "wavefamily.dynamics.diagnostics", "wavefamily.dynamics.lyapunov",
                  "wavefamily.orbits.chain", "wavefamily.orbits.wall")


# ---- the approach to the attractor ------------------------------------------------------------

@dataclass(frozen=True)
class ApproachFit:
    """Fit of the successive return distances d_k (see :func:`approach_fit`).

    times : (K,) return times t_k (units of 1/omega0 if the caller scaled them); distances : (K,) d_k;
    floor : measurement floor of d_k; used : (K,) bool, the points fitted;
    rate, rate_err : s and its standard error in log d = a + s t (per time unit);
    exponent, exponent_err : p in log d = b + p log t (the algebraic alternative);
    rms_exp, rms_alg : rms residuals of the two fits (in log d); law : "exponential" | "algebraic" |
    "none" (fewer than ``min_points`` above the floor: converged to the floor or no approach);
    decay : the exponential fit's change of log d over the fitted range, rate * (t_last - t_first)
    (negative: approach; ~0 for return points on a closed curve); n_used : points fitted.
    """

    times: np.ndarray
    distances: np.ndarray
    floor: float
    used: np.ndarray
    rate: float
    rate_err: float
    exponent: float
    exponent_err: float
    rms_exp: float
    rms_alg: float
    law: str
    decay: float
    n_used: int

    def record(self) -> dict:
        return {"rate": self.rate, "rate_err": self.rate_err, "exponent": self.exponent,
                "exponent_err": self.exponent_err, "rms_exp": self.rms_exp, "rms_alg": self.rms_alg,
                "law": self.law, "decay": self.decay, "n_used": self.n_used, "floor": self.floor}


def _linfit(x, y):
    """Least squares y = a + s x: (a, s, se(s), rms residual)."""
    A = np.column_stack([np.ones_like(x), x])
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    res = y - A @ coef
    dof = max(1, x.size - 2)
    s2 = float(res @ res) / dof
    cov = s2 * np.linalg.inv(A.T @ A)
    return float(coef[0]), float(coef[1]), float(math.sqrt(max(cov[1, 1], 0.0))), float(math.sqrt(np.mean(res ** 2)))


def approach_fit(times, points, *, floor: float = 0.0, floor_factor: float = 10.0, t_skip: float = 0.0,
                 t_skip_peak: bool = False, min_points: int = 5) -> ApproachFit:
    """The distances of successive return points and their law of approach.

    Parameters
    ----------
    times : array, shape (K + 1,)
        Return times (crossings of a Poincare section).
    points : array, shape (K + 1, m)
        The section points.
    floor : float
        Measurement floor of the distances (e.g. the section's interpolation error); points with
        d_k < floor_factor * floor are not fitted.
    t_skip : float
        Returns before this time are not fitted (the transient far from the attractor).
    t_skip_peak : bool
        Also skip the returns up to the largest d_k (the end of the transient).
    min_points : int
        Fewer points above the floor: law "none".

    Returns
    -------
    ApproachFit, with d_k = |p_{k+1} - p_k| at t_k = times[k + 1].  For an attracting periodic
    orbit with leading non-trivial multiplier mu and period T, d_k ~ c |mu|^k and the rate is
    log|mu| / T; the law is "exponential" when that fit's rms residual is below the algebraic one's.
    """
    t = array_real("times", times)
    p = np.asarray(points, dtype=float).reshape(t.size, -1)
    floor = real("floor", floor, 0.0)
    floor_factor = real("floor_factor", floor_factor, 1.0)
    min_points = integer("min_points", min_points, 3)
    d = np.linalg.norm(np.diff(p, axis=0), axis=1)
    tk = t[1:]
    used = (d > floor_factor * floor) & (d > 0) & (tk >= t_skip)
    if t_skip_peak and d.size:  # the transient's last large jump (the largest d_k) is not part of the approach
        used[:int(np.argmax(d)) + 1] = False
    # only the first contiguous run above the floor: once d_k has reached the floor it stays there
    if np.any(used):
        first = int(np.argmax(used))
        below = np.nonzero(~used[first:])[0]
        if below.size:
            used[first + below[0]:] = False
    nan = math.nan
    n = int(used.sum())
    if n < min_points:
        return ApproachFit(tk, d, floor, used, nan, nan, nan, nan, nan, nan, "none", nan, n)
    x, y = tk[used], np.log(d[used])
    _, s, se, rms_e = _linfit(x, y)
    if np.all(x > 0):
        _, q, qe, rms_a = _linfit(np.log(x), y)
    else:
        q, qe, rms_a = nan, nan, nan
    law = "exponential" if not (rms_a < rms_e) else "algebraic"
    return ApproachFit(tk, d, floor, used, s, se, q, qe, rms_e, rms_a, law, float(s * (x[-1] - x[0])), n)


def section_of(series, *, axis: int = 1, stride: int = 1):
    """Poincare section of a :class:`wavefamily.dynamics.diagnostics.TipSeries`: the upward crossings
    of the tip's coordinate ``axis`` (default 1 = y, in the plane of a flat wave beside the wall)
    through its median over the last half of the series, recording the tip (x, y, z) / rho0.
    ``stride``: use every stride-th sample (the floor estimate compares stride 1 and 2)."""
    from wavefamily.dynamics.diagnostics import poincare_section

    t = series.times[::stride]
    tip = series.tip[::stride] / series.rho0
    s = tip[:, axis]
    level = float(np.median(s[s.size // 2:]))
    return poincare_section(t, s, tip, level=level, direction=1)


def tail_floor(distances, *, fraction: float = 0.25, flat: float = 1.0) -> float:
    """The floor the return distances have settled on: the median of the last ``fraction`` of d_k if
    that tail is flat (its fitted change of log d over the tail is within +-``flat``), else 0 (still
    approaching: no floor seen)."""
    d = np.asarray(distances, float)
    n = max(5, int(d.size * fraction))
    if d.size < 2 * n or np.any(d[-n:] <= 0):
        return 0.0
    y = np.log(d[-n:])
    x = np.arange(n, dtype=float)
    s = np.polyfit(x, y, 1)[0]
    return float(np.median(d[-n:])) if abs(s * (n - 1)) <= flat else 0.0


def section_floor(series, axis: int = 1) -> float:
    """The measurement floor of the section's return distances: the median |p(step) - p(2 step)|
    over matched crossings (the linear interpolation error grows like step^2, so that difference is
    ~3/4 of the error at 2 step, ~3 times the error at step); the floor of d_k (a difference of two
    errors) is taken as that median (a conservative sqrt(2) * 3 / 4 * 3 ~ 3 times the error)."""
    a = section_of(series, axis=axis, stride=1)
    b = section_of(series, axis=axis, stride=2)
    if a.times.size < 3 or b.times.size < 3:
        return math.nan
    j = np.searchsorted(b.times, a.times).clip(1, b.times.size - 1)
    j = np.where(np.abs(b.times[j - 1] - a.times) < np.abs(b.times[j] - a.times), j - 1, j)
    dif = np.linalg.norm(a.points - b.points[j], axis=1)
    return float(np.median(dif))


# ---- the identity between the approach and the multiplier ------------------------------------------

def rate_check(rate: float, rate_err: float, mu_max: float, T: float, *, rtol: float = 0.1) -> dict:
    """Compare the measured approach rate s with log|mu_max| / T.

    Returns {"predicted", "measured", "error", "relative", "agrees"}: agrees when the difference is
    within 3 rate_err + rtol |predicted| (rtol covers the sub-leading multipliers' part of the
    early returns and the section's projection)."""
    pred = math.log(mu_max) / T if mu_max > 0 else -math.inf
    diff = rate - pred
    ok = bool(math.isfinite(diff) and abs(diff) <= 3.0 * rate_err + rtol * abs(pred))
    return {"predicted": pred, "measured": rate, "error": rate_err, "relative": abs(diff) / abs(pred) if pred else
            math.inf, "agrees": ok}


# ---- the window test on an exactly periodic signal --------------------------------------------------

def window_test(t, rows, period: float, *, window: float, sample_dt: float, links: int, b: float = 1.0,
                n_windows: int = 8, t0: float = 0.0) -> dict:
    """The sweep's window test (``simulate``'s Rc_mid and period observables) on an exactly periodic
    motion, with no dynamics: what the test can report for a given orbit at these settings.

    Parameters
    ----------
    t : array, shape (m,)
        Times in [0, period) at which one period of the motion is recorded.
    rows : array, shape (m, 3, d)
        Beads N/2 - 2, N/2 - 1, N/2 (the rows that ``RcMid`` and ``Period`` read) at those times.
    period : the motion's period; window, sample_dt : the scene's run.window and run.sample_dt;
    links, b : the chain (N, link length); n_windows : windows to emulate; t0 : time of the first sample
        minus sample_dt (the phase of the sample grid).

    The positions at the sample times t0 + k sample_dt are the periodic linear interpolation of
    ``rows``; consecutive windows go through :class:`wavefamily.chain.observables.Period` (its
    whole-period span) and :class:`RcMid` over that span, as in ``simulate``.

    Returns {"Rc_mid": (n_windows,), "period": (n_windows,), "Rc_change": (n_windows - 1,) relative
    changes of consecutive windows, "period_change": (n_windows - 1,)} (lengths in b's units).
    """
    from wavefamily.chain.observables import Period, RcMid

    t = array_real("t", t)
    X = np.asarray(rows, dtype=float)
    if X.ndim != 3 or X.shape[0] != t.size or X.shape[1] != 3:
        raise ValidationError("rows", X.shape, f"an array of shape ({t.size}, 3, d)")
    period = real("period", period, 0.0, lo_open=True)
    window = real("window", window, 0.0, lo_open=True)
    sample_dt = real("sample_dt", sample_dt, 0.0, lo_open=True)
    n_windows = integer("n_windows", n_windows, 2, 100000)
    per = int(round(window / sample_dt))
    tt = np.concatenate([t, [t[0] + period]])
    XX = np.concatenate([X, X[:1]], axis=0).reshape(tt.size, -1)
    rc_obs, p_obs = RcMid(links, b), Period(links, b)
    rc, P = [], []
    for w in range(n_windows):
        ts = t0 + sample_dt * np.arange(w * per + 1, (w + 1) * per + 1)
        ph = np.mod(ts - t[0], period) + t[0]
        Y = np.stack([np.interp(ph, tt, XX[:, c]) for c in range(XX.shape[1])], axis=1).reshape(ts.size, 3, -1)
        p_obs.take(ts, Y[:, 1:3])
        rc_obs.take(ts, Y)
        ps = p_obs.window()
        rs = rc_obs.window(ps.get("span"))
        rc.append(rs["Rc_mid"])
        P.append(ps["period"])
    rca, Pa = np.asarray(rc), np.asarray(P)
    return {"Rc_mid": rca, "period": Pa, "Rc_change": np.abs(np.diff(rca)) / np.abs(rca[1:]),
            "period_change": np.abs(np.diff(Pa)) / np.abs(Pa[1:])}


# ---- the verdict --------------------------------------------------------------------------------------

def verdict(*, lyap: dict | None, approach: dict | None, orbit: dict | None, on_orbit: dict | None = None,
            zero_tol: float = 5e-3, nsigma: float = 4.0, rtol: float = SWEEP["rtol"],
            t_test: float | None = None) -> dict:
    """The verdict for one h from its numbers (never written by hand).

    Parameters
    ----------
    lyap : {"exponents", "errors"} (units of omega0) or None
    approach : an :meth:`ApproachFit.record` (rate per unit of omega0 t) or None
    orbit : {"ok", "mu_max", "P", "distance"} -- the shot orbit: converged with trivial multiplier 1
        (ok), the largest non-trivial |mu|, P' = omega0 T and the relative distance of the long run's
        final state from it; or None
    on_orbit : {"stationary"} -- whether ``simulate`` started on the orbit passed the window test
    zero_tol, nsigma : an exponent is consistent with 0 if |lambda| <= max(nsigma sigma, zero_tol)
        (``classify_motion``'s thresholds); chaotic if lambda_1 > that.
    rtol : the sweep's stationarity tolerance; t_test : its t_max in units of 1/omega0.

    Rules (in order):

    * chaotic: lambda_1 > max(nsigma sigma_1, zero_tol);
    * periodic: the orbit converged (ok) from the long run's final state with |mu_max| < 1, and the
      final state lies on it (distance <= 1e-3); "slowly attracting periodic" if moreover the time to
      contract an O(1) deviation to rtol, t_settle = P' log(rtol) / log|mu_max|, exceeds t_test (then
      the dynamics alone explain a sweep that is not stationary by t_test);
    * quasi-periodic: no such orbit, lambda_1 and lambda_2 both consistent with 0, and the return
      distances do not decay (approach law "none" with no fit, or decay > -1);
    * otherwise "undetermined".

    Returns {"verdict", "reasons": [...], "t_settle", "window_test_blamed", "t_test"}: window_test_blamed is
    True when the orbit is an attractor that settles before t_test and simulate on it still failed
    the window test (the failure is the test's).
    """
    reasons = []
    lam = np.asarray(lyap["exponents"], float) if lyap else np.zeros(0)
    err = np.asarray(lyap["errors"], float) if lyap else np.zeros(0)
    t_settle = math.nan
    blamed = None
    if lam.size and lam[0] > max(nsigma * err[0], zero_tol):
        reasons.append(f"lambda_1 = {lam[0]:.3g} +- {err[0]:.2g} > max({nsigma:g} sigma, {zero_tol:g})")
        return {"verdict": "chaotic", "reasons": reasons, "t_settle": t_settle, "window_test_blamed": False, "t_test": t_test}
    if lam.size:
        reasons.append("lambda = " + ", ".join(f"{a:.3g} +- {b:.2g}" for a, b in zip(lam, err)))
    if orbit and orbit.get("ok") and orbit.get("mu_max", math.inf) < 1.0 and orbit.get("distance", 1.0) <= 1e-3:
        mu = float(orbit["mu_max"])
        t_settle = orbit["P"] * math.log(rtol) / math.log(mu) if 0 < mu < 1 else 0.0
        reasons.append(f"orbit shot from the final state: |mu_max| = {mu:.6g}, P' = {orbit['P']:.8g}, the final "
                       f"state {orbit['distance']:.2g} from it; t_settle' = {t_settle:.4g}")
        slow = t_test is not None and t_settle > t_test
        v = "slowly attracting periodic" if slow else "periodic"
        if on_orbit is not None:
            blamed = (not slow) and (not on_orbit.get("stationary", False))
            reasons.append("simulate started on the orbit: " + ("stationary" if on_orbit.get("stationary") else
                                                               "NOT stationary (the window test fails on the orbit)"))
        return {"verdict": v, "reasons": reasons, "t_settle": t_settle, "window_test_blamed": blamed, "t_test": t_test}
    if orbit is not None:
        reasons.append(f"no attracting orbit through the final state (ok {orbit.get('ok')}, |mu_max| "
                       f"{orbit.get('mu_max')}, distance {orbit.get('distance')})")
    if lam.size >= 2 and np.all(np.abs(lam[:2]) <= np.maximum(nsigma * err[:2], zero_tol)):
        ap = approach or {}
        decaying = ap.get("law") not in (None, "none") and ap.get("decay", 0.0) <= -1.0
        if not decaying:
            reasons.append("two exponents consistent with 0 and return distances that do not decay")
            return {"verdict": "quasi-periodic", "reasons": reasons, "t_settle": t_settle,
                    "window_test_blamed": False, "t_test": t_test}
    return {"verdict": "undetermined", "reasons": reasons, "t_settle": t_settle, "window_test_blamed": blamed, "t_test": t_test}


# ---- the study: one h, every stage memoised -------------------------------------------------------------

def study_memo(folder):
    """The :class:`wavefamily.store.Memo` of the study's runs, keyed by the solvers' fingerprint."""
    return store.Memo(folder, store.fingerprint(*SOLVER_MODULES))


def _scene(links, h, t_max=None, window=None, rtol=None):
    from wavefamily.orbits.wall import wall_scene
    from wavefamily.scene import Run, Steady

    sc = wall_scene(links, h)
    r = sc.run
    if t_max is None:
        return sc
    return sc.with_(run=Run(integrator=r.integrator, dt=r.dt, t_max=t_max, sample_dt=r.sample_dt, window=window,
                            steady=Steady(rtol=rtol)))


def flat_start(links: int = 64):
    """Bead positions (N, 3) of the flat orbit at the end of the committed flat branch
    (``wavefamily/orbits/wall_study_N{links}.json``, h = 0.38 at 64 links), or None."""
    from wavefamily.orbits.wall import load_study

    s = load_study(links)
    if s is None or "flat" not in s["branches"] or not s["branches"]["flat"].get("last_vector"):
        return None
    v = np.asarray(s["branches"]["flat"]["last_vector"], float)
    return v[:3 * links].reshape(links, 3)


def _series_stage(sc, start, t_max, max_seconds):
    from wavefamily.dynamics.diagnostics import tip_series, tip_spectrum

    t0 = time.perf_counter()
    ser = tip_series(sc, t_transient=0.0, t_max=t_max, sample_dt=sc.run.dt, start=start, max_seconds=max_seconds,
                     raise_on_failure=False)
    om = ser.omega0
    sec = section_of(ser)
    floor = section_floor(ser)
    half = ser.times > ser.times[-1] / 2 if ser.times.size else np.zeros(0, bool)
    from wavefamily.dynamics.diagnostics import TipSeries
    late = TipSeries(times=ser.times[half][::5], tip=ser.tip[half][::5], end_angle=ser.end_angle[half][::5],
                     omega0=om, rho0=ser.rho0, final_state=ser.final_state)
    spec = tip_spectrum(late) if late.times.size >= 16 else None
    P_tail = float(np.mean(sec.return_times[-20:]) * om) if sec.return_times.size >= 20 else math.nan
    tail = ser.times > ser.times[-1] - 3 * (P_tail / om if math.isfinite(P_tail) else 60.0)
    return {"status": ser.status, "t_end": float(ser.times[-1]) if ser.times.size else 0.0,
            "omega0": om, "rho0": ser.rho0,
            "section_times": (sec.times * om).tolist(), "section_points": sec.points.tolist(),
            "return_times": (sec.return_times * om).tolist(), "floor": floor,
            "spectrum": None if spec is None else {"f": spec.frequency[spec.frequency <= 1.0].tolist(),
                                                  "psd": spec.psd[spec.frequency <= 1.0].tolist(),
                                                  "peaks": spec.peaks.tolist(), "broadband": spec.broadband},
            "tip_tail": (ser.tip[tail][::5] / ser.rho0).tolist(),
            "final_state": ser.final_state.tolist(), "seconds": time.perf_counter() - t0,
            "failure": ser.info.get("failure", "")}


def _windows_of(sim):
    return [{"t_end": w.t_end, "Rc_mid": w.Rc_mid, "Rc_mid_spread": w.Rc_mid_spread, "period": w.period,
             "alpha": w.alpha} for w in sim.windows]


def _sim_stage(sc, initial, max_seconds):
    from wavefamily.chain.simulate import simulate

    sim = simulate(sc, initial=initial, raise_on_failure=False, max_seconds=max_seconds)
    return {"status": sim.status.code, "t_end": sim.t_end, "P": sim.period, "P_err": sim.period_err,
            "Rc_mid": sim.Rc_mid, "Rc_mid_err": sim.Rc_mid_err, "alpha": sim.alpha, "windows": _windows_of(sim),
            "wall_time": sim.wall_time, "omega0": sim.omega0, "rho0": sim.rho0}


def _orbit_stage(links, h, start, max_seconds):
    from wavefamily.orbits import periodic_orbit
    from wavefamily.orbits.chain import ChainSystem
    from wavefamily.orbits.core import OrbitOptions
    from wavefamily.orbits.wall import point_record, refine_orbit, wall_scene

    t0 = time.perf_counter()
    opts = OrbitOptions(max_seconds=max_seconds, n_multipliers=6)
    o = periodic_orbit(wall_scene(links, h), start=np.asarray(start), options=opts, raise_on_failure=False)
    o = refine_orbit(lambda hh, M: ChainSystem(wall_scene(links, hh), M), h, o, options=opts)
    rec = point_record(h, o)
    rec["ok"] = bool(o.ok)
    rec["max_mu"] = float(max((abs(complex(a, b)) for a, b in rec["mu"]), default=0.0))
    rec["seconds_total"] = time.perf_counter() - t0
    # one period on the orbit, every step: the middle circumradius (Rc_mid's rows) to explain the window test
    sys1 = ChainSystem(wall_scene(links, h), 1)
    M = int(rec["steps"])
    dt = rec["T"] / M
    from wavefamily.chain.model import circumradius

    x = np.asarray(rec["vector"], float)
    j = links // 2
    r_start = np.asarray(start, float)
    rc, ts, rows, dmin = [], [], [], math.inf
    for i in range(M):
        r = sys1.physical(x)
        rc.append(float(circumradius(r[j - 2] if j >= 2 else np.zeros(3), r[j - 1], r[j])))
        rows.append(r[j - 2:j + 1].tolist())  # the rows of the window test's Rc_mid and period observables
        dmin = min(dmin, float(np.linalg.norm(r - r_start) / np.linalg.norm(r)))
        ts.append(i * dt)
        x = sys1.flow(x, dt)
    rec["period_Rc"] = rc
    rec["period_t"] = ts
    rec["period_rows"] = rows
    rec["distance"] = dmin  # of the long run's final state from the orbit (closest point over one period)
    rec["closure"] = float(np.linalg.norm(x - np.asarray(rec["vector"])) / np.linalg.norm(x))
    return rec


def orbit_distance(links: int, h: float, orbit: dict, states) -> list:
    """Relative distances min_t |r - r_orbit(t)| / |r_orbit(t)| of bead positions ``states`` (each (N, 3))
    from the stored orbit ``orbit`` (a record of the "orbit" stage: vector, steps, T), over one period
    sampled at its M steps; each state is also compared with its mirror image y -> -y (a symmetry of
    the wall scene: the wall is the y-z plane and the flow is along z).  Returns [(direct, mirror), ...]."""
    from wavefamily.orbits.chain import ChainSystem

    sys1 = ChainSystem(_scene(links, h), 1)
    x = np.asarray(orbit["vector"], float)
    M = int(orbit["steps"])
    dt = orbit["T"] / M
    S = [np.asarray(r, float) for r in states]
    flip = np.array([1.0, -1.0, 1.0])
    best = [[math.inf, math.inf] for _ in S]
    for _ in range(M):
        r = sys1.physical(x)
        nr = np.linalg.norm(r)
        for i, q in enumerate(S):
            best[i][0] = min(best[i][0], float(np.linalg.norm(q - r) / nr))
            best[i][1] = min(best[i][1], float(np.linalg.norm(q * flip - r) / nr))
        x = sys1.flow(x, dt)
    return [tuple(b) for b in best]


def orbit_period(links: int, h: float, vector, steps: int, T: float) -> dict:
    """One period of a stored orbit of the wall scene (its flow-map state ``vector``, ``steps`` M, period
    T), every step: times (M,), the Rc_mid rows (M, 3, 3) (beads N/2 - 2 .. N/2) and Rc_mid (M,) in b's
    units."""
    from wavefamily.chain.model import circumradius
    from wavefamily.orbits.chain import ChainSystem

    sys1 = ChainSystem(_scene(links, h), 1)
    x = np.asarray(vector, float)
    M = integer("steps", steps, 1)
    dt = real("T", T, 0.0, lo_open=True) / M
    j = links // 2
    t, rows, rc = np.arange(M) * dt, np.empty((M, 3, 3)), np.empty(M)
    for i in range(M):
        r = sys1.physical(x)
        rows[i] = r[j - 2:j + 1]
        rc[i] = circumradius(r[j - 2], r[j - 1], r[j])
        x = sys1.flow(x, dt)
    return {"t": t, "rows": rows, "Rc": rc, "rho0": sys1.model.rho0, "sample_dt": sys1.scene.run.sample_dt,
            "b": sys1.scene.filament.b}


#: windows emulated: the sweep's t_max / window
N_WINDOWS = int(SWEEP["t_max"] / SWEEP["window"])


def _window_stats(wt) -> dict:
    """Statistics of an emulated window test: the largest and median relative change of Rc_mid and
    of the period between consecutive windows, and the fraction of consecutive pairs that pass
    (both changes <= rtol: the test stops at the first such pair)."""
    rc, pc = np.asarray(wt["Rc_change"]), np.asarray(wt["period_change"])
    ok = (rc <= SWEEP["rtol"]) & (pc <= SWEEP["rtol"])
    return {"max_Rc_change": float(rc.max()), "median_Rc_change": float(np.median(rc)),
            "max_period_change": float(pc.max()), "pass_fraction": float(ok.mean()),
            "first_pass_window": int(np.argmax(ok)) + 1 if ok.any() else None}


#: the controls' intended h, per branch of the wall study: states inside the sweeps' range that the
#: sweeps called stationary (the flattened helix in the hysteresis, the flat wave below its fold, the
#: flattened helix just below its fold).  They were the study's branch ends when the controls were
#: first made; the branches have since been traced further (the down branch to h = 0.02), so the
#: control is the orbit *at* this h, not a branch's last point (:func:`control_state`).
CONTROL_H = {"down": 0.36, "flat": 0.38, "up": 0.409}
#: a stored state counts as the control's orbit if its h is this close to the intended h
CONTROL_H_TOL = 1e-9


def control_state(study: dict, branch: str, h: float) -> dict | None:
    """The stored orbit of ``branch`` at ``h`` in a wall study summary (``load_study``), or None.

    Candidates, each a flow-map state with its h, M and T: the study's ``controls[branch]`` (the orbits
    shot at the controls' h, ``scripts/wall_controls.py``), the branch's last point (``last_vector``) and
    last stable point (``last_stable_vector``).  The one at h (to :data:`CONTROL_H_TOL`) is returned as
    {"h", "P", "T", "steps", "vector", "source"}; None if no stored state is at h (a branch end elsewhere
    is *not* substituted)."""
    h = real("h", h, -1.0, 1.0)
    cands = []
    c = (study.get("controls") or {}).get(branch)
    if c and c.get("vector"):
        cands.append({"h": c["h"], "P": c["P"], "T": c["T"], "steps": c["steps"], "vector": c["vector"],
                      "source": "controls"})
    b = (study.get("branches") or {}).get(branch) or {}
    pts = b.get("points") or []
    if pts and b.get("last_vector"):
        p = pts[-1]
        cands.append({"h": p["h"], "P": p["P"], "T": p["T"], "steps": p["steps"], "vector": b["last_vector"],
                      "source": "last point"})
    i = b.get("last_stable_index")
    if i is not None and b.get("last_stable_vector") and 0 <= i < len(pts):
        p = pts[i]
        cands.append({"h": p["h"], "P": p["P"], "T": p["T"], "steps": p["steps"], "vector": b["last_stable_vector"],
                      "source": "last stable point"})
    at = [q for q in cands if abs(q["h"] - h) <= CONTROL_H_TOL]
    return at[0] if at else None


def control_orbits(links: int = 64, *, at: dict | None = None, folder=None) -> list:
    """The window test emulated (:func:`window_test`) on the control orbits of the committed wall study
    (``wavefamily/orbits/wall_study_N{links}.json``): for each branch of ``at`` (default
    :data:`CONTROL_H`: the flattened helix down at 0.36, the flat wave at 0.38, the flattened helix up
    at 0.409) the stored orbit at that h (:func:`control_state`) -- the controls, states that the sweeps
    did call stationary.  A branch with no stored orbit at its h is left out (its h is not replaced by
    another).  Returns one dict per control: branch, links, h, P, Rc_min/Rc_max (units of rho0),
    max_Rc_change, median_Rc_change, max_period_change, pass_fraction, first_pass_window, source."""
    from wavefamily.orbits.wall import load_study

    links = integer("links", links, 4, 4096)
    s = load_study(links, folder)
    out = []
    for name, h in (CONTROL_H if at is None else at).items():
        q = None if s is None else control_state(s, name, h)
        if q is None:
            continue
        op = orbit_period(links, q["h"], q["vector"], q["steps"], q["T"])
        wt = window_test(op["t"], op["rows"], q["T"], window=SWEEP["window"], sample_dt=op["sample_dt"], links=links,
                         b=op["b"], n_windows=N_WINDOWS)
        out.append({"branch": name, "links": links, "h": q["h"], "P": q["P"], "Rc_min": float(op["Rc"].min() / op["rho0"]),
                    "Rc_max": float(op["Rc"].max() / op["rho0"]), "source": q["source"], **_window_stats(wt)})
    return out


def run_point(links: int, h: float, *, memo=None, t_long: float = SWEEP["t_max"], t_flat: float = 3000.0,
              lyap_t: float = 2000.0, lyap_k: int = 3, stages=("series", "sim", "orbit", "on_orbit", "lyapunov",
                                                                    "flat"),
              max_seconds: float = 3600.0, progress=None) -> dict:
    """Every stage of the study at one h (each one memo; see the module docstring).

    Stages: "series" (tip series from the straight start for t_long, every step: section, floor,
    spectrum, final state), "sim" (``simulate`` with the sweep's window test from the straight start),
    "orbit" (shooting from the series' final state, refined; one period of Rc_mid on it), "on_orbit"
    (``simulate`` with the window test started on the orbit), "lyapunov" (k = lyap_k exponents over lyap_t
    after 200 from the series' final state), "flat" (tip series for t_flat from the committed flat orbit).
    Times in simulation units.  max_seconds: budget of each stage.  Returns the dict of stage records.
    """
    links = integer("links", links, 4, 4096)
    h = real("h", h, -1.0, 1.0, lo_open=True, hi_open=True)
    say = progress or (lambda m: None)
    mem = memo if memo is not None else (lambda k, fn: fn())
    base = {"links": links, "h": round(float(h), 12)}
    out = {"links": links, "h": h}
    sc = _scene(links, h)
    sweep_sc = _scene(links, h, SWEEP["t_max"], SWEEP["window"], SWEEP["rtol"])
    t0 = time.perf_counter()

    def stage(name, key, fn):
        if name not in stages:
            return None
        say(f"h = {h}: {name} ...")
        rec = mem({**base, "stage": name, **key}, fn)
        say(f"h = {h}: {name} done ({time.perf_counter() - t0:.0f} s)")
        out[name] = rec
        return rec

    ser = stage("series", {"t_max": t_long, "sample": "dt"}, lambda: _series_stage(sc, None, t_long, max_seconds))
    stage("sim", dict(SWEEP), lambda: _sim_stage(sweep_sc, None, max_seconds))
    orb = None
    if ser is not None and ser["status"] in ("done", "budget"):
        fs = np.asarray(ser["final_state"])
        orb = stage("orbit", {"from": "series", "t_max": t_long}, lambda: _orbit_stage(links, h, fs, max_seconds))
        if orb is not None and orb["status"] in ("converged", "trivial_multiplier_off"):
            from wavefamily.orbits.chain import ChainSystem

            r_orb = ChainSystem(sc, int(orb["steps"])).physical(np.asarray(orb["vector"], float))
            stage("on_orbit", {**SWEEP, "orbit_T": orb["T"]}, lambda: _sim_stage(sweep_sc, r_orb, max_seconds))

        def ly_fn():
            from wavefamily.dynamics.lyapunov import lyapunov

            r = lyapunov(sc, lyap_k, t_transient=200.0, t_max=lyap_t, start=fs, n_blocks=10, max_seconds=max_seconds,
                         raise_on_failure=False)
            return {**r.summary(), "running_t": (r.times[::20] * r.omega0).tolist(),
                    "running": r.running[::20].tolist()}
        stage("lyapunov", {"k": lyap_k, "t_max": lyap_t, "t_transient": 200.0, "from": "series"}, ly_fn)
    fl = flat_start(links)
    if fl is not None:
        stage("flat", {"t_max": t_flat, "sample": "dt", "start": "flat_branch_end"},
              lambda: _series_stage(sc, fl, t_flat, max_seconds))
    return out


def summary_of(point: dict, *, t_test: float | None = None) -> dict:
    """The analysed numbers of one :func:`run_point` result (JSON-able, no large arrays):
    approach fit, rate check, Lyapunov exponents, orbit, window tests, flat-start comparison, verdict."""
    out = {"links": point["links"], "h": point["h"]}
    ser = point.get("series")
    ap = None
    if ser:
        om = ser["omega0"]
        st = np.asarray(ser["section_times"])
        sp = np.asarray(ser["section_points"])
        if st.size >= 4:
            dd = np.linalg.norm(np.diff(sp, axis=0), axis=1)
            tf = tail_floor(dd)
            fl = ser["floor"] if math.isfinite(ser["floor"]) else 0.0
            # the settled tail's level where there is one (the interpolation estimate is an upper bound)
            fit = approach_fit(st, sp, floor=min(fl, tf) if tf > 0 else fl, t_skip_peak=True)
            ap = fit.record()
            out["approach"] = ap
            out["distances"] = {"t": fit.times.tolist(), "d": fit.distances.tolist(), "used": fit.used.tolist()}
        spec = ser.get("spectrum") or {}
        f = np.asarray(spec.get("f", []))
        keep = f <= 0.25  # P' >= 4: the wave's harmonics; decimated for the figure's table
        out["plot"] = {"section": np.asarray(ser["section_points"])[-60:].tolist(),
                       "f": f[keep].tolist(), "psd": np.asarray(spec.get("psd", []))[keep].tolist()}
        out["series"] = {"status": ser["status"], "t_end": ser["t_end"], "t_end_prime": ser["t_end"] * om,
                         "returns": int(st.size), "P_tail": float(np.mean(ser["return_times"][-20:])) if
                         len(ser["return_times"]) >= 20 else math.nan,
                         "P_tail_spread": float(np.std(ser["return_times"][-20:])) if
                         len(ser["return_times"]) >= 20 else math.nan,
                         "broadband": (ser.get("spectrum") or {}).get("broadband"),
                         "peaks": (ser.get("spectrum") or {}).get("peaks"), "seconds": ser["seconds"],
                         "section_spread_tail": float(np.max(np.ptp(sp[-20:], axis=0))) if sp.shape[0] >= 20
                         else math.nan}
        if t_test is None:
            t_test = SWEEP["t_max"] * om
    orb = point.get("orbit")
    orbit_num = None
    if orb:
        orbit_num = {"ok": orb["ok"] or orb["status"] == "converged", "status": orb["status"], "P": orb["P"],
                     "T": orb["T"], "mu_max": orb["max_mu"], "mu": orb["mu"][:6], "residual": orb["residual"],
                     "trivial_error": orb["trivial_error"], "steps": orb["steps"], "distance": orb["distance"],
                     "flatness": orb["flatness"], "closure": orb["closure"], "seconds": orb["seconds_total"]}
        rc = np.asarray(orb["period_Rc"])
        orbit_num["Rc_min_prime"] = float(rc.min() / ser["rho0"]) if ser else float(rc.min())
        orbit_num["Rc_max_prime"] = float(rc.max() / ser["rho0"]) if ser else float(rc.max())
        out["orbit"] = orbit_num
        if ap is not None and math.isfinite(ap["rate"]) and 0 < orb["max_mu"]:
            out["rate_check"] = rate_check(ap["rate"], ap["rate_err"], orb["max_mu"], orb["P"])
        # the window test on the exact orbit, no dynamics: the orbit's middle rows periodically extended
        if orb.get("period_rows"):
            sc = _scene(point["links"], point["h"])
            wt = window_test(np.asarray(orb["period_t"]), np.asarray(orb["period_rows"]), orb["T"],
                             window=SWEEP["window"], sample_dt=sc.run.sample_dt, links=point["links"],
                             b=sc.filament.b, n_windows=N_WINDOWS)
            rho0 = ser["rho0"] if ser else 1.0
            out["window_emulation"] = {"Rc_mid_prime": (wt["Rc_mid"] / rho0).tolist(), "rtol": SWEEP["rtol"],
                                       **_window_stats(wt)}
    for name in ("sim", "on_orbit"):
        s = point.get(name)
        if s:
            w = s["windows"]
            rc_ch = [abs(b["Rc_mid"] - a["Rc_mid"]) / abs(b["Rc_mid"]) for a, b in zip(w[:-1], w[1:])
                     if a["Rc_mid"] and b["Rc_mid"] and math.isfinite(a["Rc_mid"]) and math.isfinite(b["Rc_mid"])]
            p_ch = [abs(b["period"] - a["period"]) / abs(b["period"]) for a, b in zip(w[:-1], w[1:])
                    if a["period"] and b["period"]]
            a_ch = [abs(b["alpha"] - a["alpha"]) for a, b in zip(w[:-1], w[1:])
                    if a["alpha"] is not None and b["alpha"] is not None]
            out[name] = {"status": s["status"], "t_end": s["t_end"], "P": s["P"], "P_err": s["P_err"],
                         "Rc_mid": s["Rc_mid"], "Rc_mid_err": s["Rc_mid_err"], "windows": len(w),
                         "Rc_change_last": rc_ch[-5:], "P_change_last": p_ch[-5:], "alpha_change_last": a_ch[-5:],
                         "stationary": s["status"] == "steady"}
    ly = point.get("lyapunov")
    if ly:
        out["lyapunov"] = {"status": ly["status"], "exponents": ly["exponents"], "errors": ly["errors"],
                           "t_measured": ly["t_measured"], "seconds": ly["seconds"]}
        if orbit_num and orbit_num["mu_max"] > 0:
            out["lyapunov"]["predicted_lambda2"] = math.log(orbit_num["mu_max"]) / orbit_num["P"]
    fl = point.get("flat")
    if fl and ser:
        a = np.asarray(fl["section_points"])
        b = np.asarray(ser["section_points"])
        if a.shape[0] >= 2 and b.shape[0] >= 2:
            dist = (orbit_distance(point["links"], point["h"], orb, [fl["final_state"]])[0]
                    if orb and fl.get("final_state") else (math.nan, math.nan))
            out["flat_start"] = {"status": fl["status"], "t_end": fl["t_end"],
                                 "orbit_distance": dist[0], "mirror_orbit_distance": dist[1],
                                 "final_section_distance": float(np.linalg.norm(a[-1] - b[-1])),
                                 "P_tail": float(np.mean(fl["return_times"][-20:])) if len(fl["return_times"]) >= 20
                                 else math.nan,
                                 "last_step": float(np.linalg.norm(a[-1] - a[-2]))}
    v = verdict(lyap=out.get("lyapunov"), approach=ap, orbit=orbit_num,
                on_orbit=out.get("on_orbit"), t_test=t_test)
    out["verdict"] = v
    return out


def _check():  # pragma: no cover - import-time sanity of the public names
    for n in __all__:
        if n not in globals():
            raise ValidationError("__all__", n, "a defined name")


def markdown_table(summaries) -> str:
    """The study's per-h table (markdown) from :func:`summary_of` results, for docs/nearly_flat.md."""
    def f(x, fmt):
        return "-" if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, fmt)

    rows = ["| h | verdict | P' | abs(mu_max) | lambda_1, lambda_2, lambda_3 (omega0) | log abs(mu_max) / P' | approach: exponential rate "
            "(fit rms in log d; the algebraic fit t^p) | sweep run from straight | run started on the orbit | window test emulated on the orbit: "
            "max Rc change | Rc'_mid on the orbit min .. max | flat start ends on |",
            "|" + "---|" * 12]
    for q in sorted(summaries, key=lambda q: q["h"]):
        o, ly, ap, rc = q.get("orbit") or {}, q.get("lyapunov") or {}, q.get("approach") or {}, q.get("rate_check") or {}
        lam = ", ".join(f"{a:.2g} +- {b:.1g}" for a, b in zip(ly.get("exponents", []), ly.get("errors", []))) or "-"
        sim, on = q.get("sim") or {}, q.get("on_orbit") or {}
        em = q.get("window_emulation") or {}
        fl = q.get("flat_start") or {}
        fl_s = "-"
        if fl:
            d, m = fl.get("orbit_distance", math.nan), fl.get("mirror_orbit_distance", math.nan)
            fl_s = (f"the orbit ({d:.1g})" if d <= 1e-3 else f"its mirror y -> -y ({m:.1g})" if m <= 1e-3 else
                    f"elsewhere ({min(d, m):.2g})")
        rows.append("| " + " | ".join([
            f"{q['h']:g}", q["verdict"]["verdict"], f(o.get("P"), ".8g"), f(o.get("mu_max"), ".4g"), lam,
            f(rc.get("predicted"), ".4g"),
            (f"{f(ap.get('rate'), '.4g')} +- {f(ap.get('rate_err'), '.1g')} (rms {f(ap.get('rms_exp'), '.2f')}; "
             f"algebraic: p = {f(ap.get('exponent'), '.3g')}, rms {f(ap.get('rms_alg'), '.2f')}; {ap.get('n_used')} returns)"
             if ap else "-"),
            (f"{sim['status']} at t = {sim['t_end']:g}" if sim else "-"),
            (f"{on['status']} at t = {on['t_end']:g}" if on else "-"),
            f(em.get("max_Rc_change"), ".2g"),
            (f"{o['Rc_min_prime']:.3g} .. {o['Rc_max_prime']:.3g}" if o.get("Rc_min_prime") is not None else "-"),
            fl_s]) + " |")
    return "\n".join(rows)


def markdown_window_table(summaries, controls=()) -> str:
    """The window test emulated on each orbit (markdown): the study's points (:func:`summary_of`) and
    the controls (:func:`control_orbits`)."""
    rows = ["| state | links | h | P' | Rc'_mid on the orbit min .. max | median / max Rc_mid change between windows "
            "| max P' change | pass fraction (of 39 pairs) |", "|" + "---|" * 8]
    items = [(f"nearly flat ({q['verdict']['verdict']})", q["links"], q["h"], (q.get("orbit") or {}).get("P"),
              (q.get("orbit") or {}).get("Rc_min_prime"), (q.get("orbit") or {}).get("Rc_max_prime"),
              q["window_emulation"]) for q in summaries if q.get("window_emulation")]
    items += [(f"control: {c['branch']} branch end", c.get("links", "-"), c["h"], c["P"], c["Rc_min"], c["Rc_max"], c)
              for c in controls]
    for name, N, h, P, lo, hi, e in sorted(items, key=lambda r: (str(r[1]), r[2])):
        rows.append(f"| {name} | {N} | {h:.4g} | {P:.8g} | {lo:.3g} .. {hi:.3g} | {e['median_Rc_change']:.2g} / "
                    f"{e['max_Rc_change']:.2g} | {e['max_period_change']:.1g} | {e['pass_fraction']:.2f} |")
    return "\n".join(rows)

