"""Companion diagnostics: the tip's time series, a Poincare section, the tip's power spectrum,
and a verdict periodic / quasi-periodic / chaotic from the Lyapunov exponents.

* :func:`tip_series` -- the free end r_N(t) (and the free end's angle) of a scene's chain, sampled
  every ``sample_dt`` by the scene's own flow map (:func:`wavefamily.dynamics.lyapunov.chain_system`:
  the integrator of the scene, contact-checked when it names obstacles).
* :func:`poincare_section` -- the crossings of a section variable s(t) through ``level`` in one
  direction (linear interpolation between samples), with observables interpolated there and the
  return times.  A periodic orbit gives one point (repeated), a quasi-periodic one a closed curve,
  a chaotic one a scattered set.
* :func:`tip_spectrum` -- Welch's power spectral density of the tip coordinates (summed), with
  frequencies in units of omega0 (f' = f / omega0: a peak at f' is a period P' = 1 / f', Eq.
  scaling), its leading peaks and the fraction of the power outside them (small for periodic and
  quasi-periodic motion, large for broadband chaos).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from wavefamily._validate import Budget, BudgetExceeded, ValidationError, array_real, integer, real
from wavefamily.errors import SolverError
from wavefamily.orbits.core import FlowFailed

__all__ = ["TipSeries", "tip_series", "PoincareSection", "poincare_section", "tip_poincare", "TipSpectrum",
           "tip_spectrum", "classify_motion"]


@dataclass(frozen=True)
class TipSeries:
    """The free end's path.

    times : ndarray (m,)  simulation time since the end of the transient
    tip : ndarray (m, d)  r_N (x, z) in 2-D, (x, y, z) in 3-D, simulation length units
    end_angle : ndarray (m,)  angle of the last link d_{N-1} in the x-z plane, atan2(t_x, t_z), unwrapped
    omega0, rho0 : units;  final_state : (N, d);  status : "done" | "budget" | "flow_failed";  info : dict
    """

    times: np.ndarray
    tip: np.ndarray
    end_angle: np.ndarray
    omega0: float
    rho0: float
    final_state: np.ndarray = field(repr=False)
    status: str = "done"
    info: dict = field(default_factory=dict, repr=False)


def tip_series(scene, *, t_transient: float, t_max: float, sample_dt: float | None = None, start=None,
               integrator: str | None = None, max_seconds: float | None = None, progress=None,
               raise_on_failure: bool = True, treatment: str = "implicit", _compiled: bool = True) -> TipSeries:
    """Sample the free end of ``scene``'s chain every ``sample_dt`` (default run.sample_dt) for t_max
    after a transient t_transient (simulation time units).  ``start``: bead positions (N, d).
    ``treatment``: the obstacle repulsion's, as in :func:`wavefamily.lyapunov`.

    A scene without obstacles whose step is compiled (``WAVEFAMILY_CHAIN_KERNEL=c``, SBDF2 or RK4) is
    sampled by the compiled sampling loop (:meth:`wavefamily.chain.integrators.SBDF2.run_samples`:
    the very compiled step, 64 samples per call, ~8x less CPU at sample_dt = dt on 64 links); the
    per-sample flow maps (``_compiled=False``) are the reference: the two differ only in that the
    reference rebuilds the step's derived state (link vectors, the previous force) from (r, r_old)
    at every sample, i.e. to rounding (tests/test_tip_series_compiled.py compares them)."""
    from wavefamily.chain.simulate import initial_state
    from wavefamily.dynamics.lyapunov import chain_system, start_vector
    from wavefamily.scene import Scene

    if not isinstance(scene, Scene):
        raise ValidationError("scene", scene, "a wavefamily.Scene")
    t_transient = real("t_transient", t_transient, 0.0)
    t_max = real("t_max", t_max, 0.0, lo_open=True)
    dt = scene.run.dt
    sample_dt = real("sample_dt", scene.run.sample_dt if sample_dt is None else sample_dt, 0.0, lo_open=True)
    M = max(1, int(round(sample_dt / dt)))
    sample_dt = M * dt
    system = chain_system(scene, M, integrator, treatment)
    r0 = initial_state(scene) if start is None else array_real("start", start, shape=(system.N, system.d))
    budget = Budget(max_seconds=max_seconds, max_units=None if max_seconds else 10**12, unit="samples",
                    progress=progress).start()
    n_tr, n = int(round(t_transient / sample_dt)), int(round(t_max / sample_dt))
    tips = np.empty((n, system.d))
    ang = np.empty(n)
    status, info, k = "done", {}, 0
    try:
        x = start_vector(system, scene, r0)
        i = 0
        if _compiled:
            # the compiled sampling loop (the same compiled step, called in C, 64 samples a call); the
            # per-sample path below is the reference and finishes whatever this one does not
            i, k, x = _compiled_samples(system, x, M, sample_dt, n_tr, n, tips, ang, budget)
        while i < n_tr + n:
            budget.tick(1)
            x = system.flow(x, sample_dt)
            if i >= n_tr:
                r = system.physical(x)
                tips[k] = r[-1]
                t = r[-1] - r[-2]
                ang[k] = math.atan2(t[0], t[-1])
                k += 1
            i += 1
    except BudgetExceeded:
        status = "budget"
    except FlowFailed as exc:
        status, info["failure"] = "flow_failed", str(exc)
    res = TipSeries(times=sample_dt * np.arange(1, k + 1), tip=tips[:k], end_angle=np.unwrap(ang[:k]),
                    omega0=system.model.omega0, rho0=system.model.rho0,
                    final_state=np.array(system.physical(x)) if k or n_tr else np.array(r0), status=status,
                    info={**info, "sample_dt": sample_dt, "integrator": system.integrator})
    if raise_on_failure and status != "done":
        raise SolverError(f"tip_series({scene.name!r}): {status}" + (f": {info['failure']}" if info else ""), res)
    return res


def _compiled_samples(system, x, M: int, sample_dt: float, n_tr: int, n: int, tips, ang, budget):
    """The samples of :func:`tip_series` by the compiled sampling loop where it applies (a plain
    :class:`wavefamily.orbits.ChainSystem`, its step compiled): (samples done, samples kept, packed
    state).  Stops at the first chunk with a failed step and returns the state before that chunk
    (the caller's per-sample path redoes it and raises or rescues as it always did)."""
    from wavefamily.orbits.chain import ChainSystem

    if type(system) is not ChainSystem:  # obstacle systems: contact-checked steps, per sample
        return 0, 0, x
    if system.steps is None:  # a flow map without a fixed number of steps: per sample
        return 0, 0, x
    integ = system._stepper(sample_dt / system.steps)
    state = system.unpack(np.asarray(x, dtype=float))
    if getattr(integ, "can_run", None) is None or not integ.can_run(state):
        return 0, 0, x
    N = system.N
    rows = np.array([N - 2, N - 1], dtype=np.int64)
    buf = np.empty((64, 2, system.d))
    i = k = 0
    while i < n_tr + n:
        m = min(64, n_tr + n - i)
        budget.tick(m)
        new, done, _ = integ.run_samples(state, m, M, rows, buf[:m])
        if done < m or not np.all(np.isfinite(new["r"])):
            break
        keep = np.arange(m) + i >= n_tr
        if np.any(keep):
            b = buf[:m][keep]
            t = b[:, 1] - b[:, 0]
            tips[k:k + b.shape[0]] = b[:, 1]
            ang[k:k + b.shape[0]] = np.arctan2(t[:, 0], t[:, -1])
            k += b.shape[0]
        state, x = new, system.pack(new)
        i += m
    return i, k, x


@dataclass(frozen=True)
class PoincareSection:
    """Crossings of s(t) = level in ``direction``: ``times`` (K,), ``points`` (K, m) the observables
    there, ``return_times`` (K-1,)."""

    times: np.ndarray
    points: np.ndarray
    return_times: np.ndarray

    def distinct(self, tol: float) -> int:
        """Number of clusters of section points (greedy, radius ``tol``): 1 for a periodic orbit."""
        reps = []
        for p in self.points:
            if not any(np.max(np.abs(p - q)) <= tol for q in reps):
                reps.append(p)
        return len(reps)


def poincare_section(t, s, values, *, level: float = 0.0, direction: int = 1) -> PoincareSection:
    """Section of the series ``values`` (shape (n, m) or (n,)) where s(t) crosses ``level``.

    direction +1: upward crossings (s - level goes from < 0 to >= 0), -1 downward, 0 both; the
    crossing time and the observables are linearly interpolated between the two samples.
    """
    t = array_real("t", t)
    s = array_real("s", s, shape=t.shape)
    v = np.asarray(values, dtype=float)
    v = v.reshape(t.size, -1)
    integer("direction", direction, -1, 1)
    g = s - real("level", level)
    a, b = g[:-1], g[1:]
    up = (a < 0) & (b >= 0)
    down = (a > 0) & (b <= 0)
    sel = up if direction == 1 else down if direction == -1 else (up | down)
    i = np.nonzero(sel)[0]
    w = a[i] / (a[i] - b[i])
    times = t[i] + w * (t[i + 1] - t[i])
    pts = v[i] + w[:, None] * (v[i + 1] - v[i])
    return PoincareSection(times=times, points=pts, return_times=np.diff(times))


def tip_poincare(series: TipSeries) -> PoincareSection:
    """The section of the tip's motion at the upward crossings of x_tip through its mean, recording
    (|r_N| / rho0, free end angle mod 2 pi): the observables of the issue's "free end's angle"."""
    x = series.tip[:, 0]
    vals = np.stack([np.linalg.norm(series.tip, axis=1) / series.rho0, np.mod(series.end_angle, 2 * np.pi)], axis=1)
    return poincare_section(series.times, x, vals, level=float(np.mean(x)) if x.size else 0.0, direction=1)


@dataclass(frozen=True)
class TipSpectrum:
    """``frequency`` (F,) in units of omega0, ``psd`` (F,) summed over the tip coordinates,
    ``peaks`` the leading peak frequencies (largest first), ``broadband`` the fraction of the
    power outside +-2 bins of the peaks."""

    frequency: np.ndarray
    psd: np.ndarray
    peaks: np.ndarray
    broadband: float


def tip_spectrum(series: TipSeries, *, n_peaks: int = 5, segments: int = 4) -> TipSpectrum:
    """Welch PSD (Hann windows, ``segments`` segments with 50% overlap, linear detrend) of the tip."""
    from scipy.signal import find_peaks, welch

    n_peaks = integer("n_peaks", n_peaks, 1, 100)
    segments = integer("segments", segments, 1, 1000)
    t = series.times
    if t.size < 16:
        raise ValidationError("series", t.size, "a series of at least 16 samples")
    dt = float(t[1] - t[0])
    nper = max(16, int(2 * t.size / (segments + 1)))
    psd = None
    for c in range(series.tip.shape[1]):
        f, p = welch(series.tip[:, c], fs=1.0 / dt, nperseg=min(nper, t.size), detrend="linear")
        psd = p if psd is None else psd + p
    f = f / series.omega0  # cycles per 1/omega0
    idx, _ = find_peaks(psd)
    idx = idx[np.argsort(psd[idx])[::-1][:n_peaks]]
    mask = np.zeros(psd.size, bool)
    for i in idx:
        mask[max(0, i - 2):i + 3] = True
    total = float(psd[1:].sum())
    broad = float(psd[1:][~mask[1:]].sum() / total) if total > 0 else 0.0
    return TipSpectrum(frequency=f, psd=psd, peaks=f[idx], broadband=broad)


def classify_motion(exponents, errors, *, zero_tol: float = 5e-3, nsigma: float = 4.0) -> str:
    """"chaotic" if lambda_1 > max(nsigma sigma_1, zero_tol); else by the number of exponents
    consistent with 0 (|lambda| <= max(nsigma sigma, zero_tol)): 0 "equilibrium", 1 "periodic",
    >= 2 "quasi-periodic" (a torus; with a continuous symmetry a relative equilibrium or relative
    periodic orbit also has extra zeros, so use this on scenes without one, e.g. with obstacles).
    Exponents in units of omega0."""
    lam = np.asarray(exponents, dtype=float)
    err = np.asarray(errors, dtype=float)
    if lam[0] > max(nsigma * err[0], zero_tol):
        return "chaotic"
    z = int(np.sum(np.abs(lam) <= np.maximum(nsigma * err, zero_tol)))
    return "equilibrium" if z == 0 else "periodic" if z == 1 else "quasi-periodic"
