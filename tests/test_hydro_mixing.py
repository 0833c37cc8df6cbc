"""Mixing by a forest (wavefamily.hydro.mixing): the lag MSD, its exponent and D_eff against closed forms
and brute force, and one tiny forest point end to end (budget, store resume)."""

import math

import numpy as np
import pytest

from wavefamily._validate import ValidationError
from wavefamily.hydro.mixing import lag_msd, mixing_point, mixing_spec, mixing_sweep, msd_analysis, regime


def _brute_lag_msd(P, K, drift=False):
    # reference by explicit loops over lags, origins and tracers (not the vectorised path under test)
    S, m, _ = P.shape
    out = np.zeros((K + 1, m))
    for k in range(1, K + 1):
        for j in range(m):
            acc = 0.0
            for s in range(S - k):
                d = P[s + k, j] - P[s, j]
                if drift:
                    d = d - np.mean(P[s + k] - P[s], axis=0)
                acc += float(d @ d)
            out[k, j] = acc / (S - k)
    return out


@pytest.mark.parametrize("drift", [False, True])
def test_lag_msd_equals_brute_force(drift):
    rng = np.random.default_rng(3)
    P = np.cumsum(rng.standard_normal((30, 5, 3)), axis=0) + np.linspace(0, 6, 30)[:, None, None]
    got = lag_msd(P, drift=drift)
    ref = _brute_lag_msd(P, 15, drift=drift)
    # same sums in another order: rounding only
    assert np.max(np.abs(got - ref)) <= 1e-12 * np.max(ref)


def test_ballistic_paths_closed_form_and_drift_removal():
    # X = x0 + v t: MSD(tau) = |v|^2 tau^2 exactly, nu = 2, D_eff = mean of |v|^2 tau / 6 over the window;
    # one common velocity: the dispersion is 0
    t = 0.5 * np.arange(41)
    v = np.array([0.3, -0.2, 0.6])
    P = np.random.default_rng(0).uniform(0, 5, (1, 8, 3)) + t[:, None, None] * v
    M = lag_msd(P)
    tau = 0.5 * np.arange(M.shape[0])
    assert np.allclose(M, (v @ v) * tau[:, None] ** 2, rtol=1e-12, atol=1e-14)
    an = msd_analysis(tau, M, blocks=4)
    sel = (tau >= 0.5 * tau[-1]) & (tau > 0)
    assert an["nu"] == pytest.approx(2.0, abs=1e-10)  # an exact power law: slope 2 to rounding
    assert an["D_eff"] == pytest.approx(np.mean((v @ v) * tau[sel] / 6), rel=1e-12)
    assert an["regime"] == "ballistic"
    assert np.max(lag_msd(P, drift=True)) <= 1e-24 * (v @ v)


def test_random_walk_gives_its_diffusivity():
    # Gaussian steps of variance 2 D dt per coordinate: E MSD(tau) = 6 D tau exactly, so nu ~ 1 and D_eff ~ D;
    # 400 tracers x 200 steps: the block error is a few %; assert within 4 block standard errors + 2 %
    D, dt = 0.7, 0.25
    rng = np.random.default_rng(11)
    P = np.cumsum(math.sqrt(2 * D * dt) * rng.standard_normal((200, 400, 3)), axis=0)
    M = lag_msd(P)
    tau = dt * np.arange(M.shape[0])
    an = msd_analysis(tau, M, blocks=8)
    assert 0 < an["D_err"] < 0.1 * D
    assert abs(an["D_eff"] - D) <= 4 * an["D_err"] + 0.02 * D
    assert abs(an["nu"] - 1.0) <= 4 * an["nu_err"] + 0.02
    assert an["regime"] == "diffusive-like"


def test_bounded_paths_are_trapped():
    # tracers on circles of random phase (a closed streamline): MSD is bounded, and over lags of several
    # periods its log-log slope is near 0 (<= 0.5 by the regime's threshold)
    t = 0.2 * np.arange(801)
    rng = np.random.default_rng(5)
    ph = rng.uniform(0, 2 * np.pi, 16)
    R = rng.uniform(1, 3, 16)
    P = np.stack([R * np.cos(2.0 * t[:, None] + ph), R * np.sin(2.0 * t[:, None] + ph), np.zeros((t.size, 16))], -1)
    an = msd_analysis(0.2 * np.arange(401), lag_msd(P), blocks=4)
    assert an["nu"] <= 0.5 and an["regime"] == "trapped"
    assert regime(float("nan")) == "undetermined"


def test_msd_analysis_and_spec_validation():
    with pytest.raises(ValidationError):
        msd_analysis(np.arange(10.0), np.ones((10, 6)), blocks=4)  # 4 does not divide 6
    with pytest.raises(ValidationError):
        mixing_spec(spacing=4.0, tracers=10, blocks=4)
    with pytest.raises(ValidationError):
        mixing_spec(spacing=-1.0)
    with pytest.raises(ValidationError):
        mixing_spec(spacing=4.0, t_track=1.0, sample_dt=0.5)  # fewer than 8 samples
    with pytest.raises(ValidationError):
        mixing_spec(spacing=4.0, sample_dt=0.25, dt=0.02)  # not a whole number of steps: would record every 0.24


def _tiny(**kw):
    # one filament, short runs: the whole pipeline (forest, recorded flow with the wall's images, tracers)
    return mixing_spec(spacing=8.0, n_side=1, t_warm=2.0, t_track=4.0, sample_dt=0.5, tracers=4, blocks=2, **kw)


def test_tiny_point_end_to_end_and_budget(tmp_path):
    out = mixing_point(_tiny())
    assert out["status"] == "done" and out["F"] == 1
    assert len(out["tau"]) == len(out["msd"]) == 5 and out["msd"][0] == 0.0  # 9 samples: lags 0..4
    assert out["final_heights"][0] > 0.0  # no tracer crosses the no-slip plane
    assert math.isfinite(out["nu"]) and out["mean_speed"] > 0
    stopped = mixing_point(_tiny(max_seconds=1e-6))
    assert stopped["status"] == "budget"
    # a sweep stores the finished point and serves it on the next call, identical
    a = mixing_sweep([_tiny()], tmp_path)
    b = mixing_sweep([_tiny()], tmp_path)
    assert a[0]["computed"] and not b[0]["computed"]
    assert b[0]["msd"] == a[0]["msd"] and b[0]["D_eff"] == a[0]["D_eff"]
    with pytest.raises(ValidationError):
        mixing_sweep([{"spacing": 1.0}], tmp_path)
