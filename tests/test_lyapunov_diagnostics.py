"""Poincare sections, tip spectra and the motion verdict (wavefamily.dynamics.diagnostics)."""

import math

import numpy as np
import pytest

from wavefamily.dynamics.diagnostics import (TipSeries, classify_motion, poincare_section, tip_poincare,
                                             tip_series, tip_spectrum)
from wavefamily.scene import paper_scene


def _series(t, x, z, omega0=1.0):
    tip = np.stack([x, z], axis=1)
    return TipSeries(times=t, tip=tip, end_angle=np.arctan2(x, z), omega0=omega0, rho0=1.0, final_state=tip[-2:])


def test_section_of_periodic_and_quasiperiodic_signals():
    # s = sin t crosses 0 upwards at t = 2 pi n; a period-2pi observable (cos 2t) is the same point
    # every time (1 cluster), an incommensurate one (cos sqrt(2) t) fills a curve (many clusters).
    # Linear interpolation between samples 0.01 apart: crossing times to ~1e-6 (error ~ dt^2 s''/s').
    t = np.arange(0, 200, 0.01)
    s = np.sin(t)
    per = poincare_section(t, s, np.cos(2 * t))
    assert np.allclose(per.return_times, 2 * np.pi, atol=1e-5)
    assert per.distinct(1e-3) == 1
    qp = poincare_section(t, s, np.cos(math.sqrt(2) * t))
    assert qp.distinct(0.05) >= 10 and qp.points.shape == (per.points.shape[0], 1)
    down = poincare_section(t, s, t, direction=-1)
    assert np.allclose(np.mod(down.times, 2 * np.pi), np.pi, atol=1e-5)


def test_spectrum_peak_and_broadband():
    # A tip on a circle at frequency f = 0.05 per time unit, omega0 = 0.5: the peak at f / omega0 =
    # 0.1 to one Welch bin; a noise-driven tip has most of its power outside the peaks.
    t = np.arange(0, 1000, 0.5)
    f = 0.05
    sp = tip_spectrum(_series(t, np.cos(2 * np.pi * f * t), np.sin(2 * np.pi * f * t), omega0=0.5))
    bin_width = sp.frequency[1] - sp.frequency[0]
    assert abs(sp.peaks[0] - 0.1) <= bin_width and sp.broadband < 0.05
    rng = np.random.default_rng(0)
    noisy = tip_spectrum(_series(t, np.cumsum(rng.standard_normal(t.size)) * 0.01 + rng.standard_normal(t.size),
                                 rng.standard_normal(t.size)))
    assert noisy.broadband > 0.5


def test_classify_motion():
    # chaotic: lambda_1 above max(4 sigma, 0.005); else the count of exponents consistent with 0
    assert classify_motion([0.05, 0.0, -0.3], [0.005, 0.001, 0.01]) == "chaotic"
    assert classify_motion([0.01, 0.0, -0.3], [0.005, 0.001, 0.01]) == "quasi-periodic"
    assert classify_motion([0.001, -0.2], [0.001, 0.01]) == "periodic"
    assert classify_motion([-0.1, -0.2], [0.001, 0.01]) == "equilibrium"


@pytest.mark.slow
def test_tip_series_of_rotating_chain():
    # The 8-link planar chain at h = 0 rotates rigidly about its tether: the tip's distance from
    # the tether is constant (section: one cluster in (|r_N|, end angle)) and the spectrum's peak is
    # one rotation (the tip's angular speed from the path itself, an independent measure).
    sc = paper_scene(8, 0.0, dimension=2).with_(**{"run.dt": 0.05})
    s = tip_series(sc, t_transient=150.0, t_max=80.0, sample_dt=0.5)
    rho = np.linalg.norm(s.tip, axis=1)
    assert np.ptp(rho) / rho.mean() < 1e-4
    sec = tip_poincare(s)
    assert sec.points.shape[0] >= 2 and sec.distinct(1e-3) == 1
    ang = np.unwrap(np.arctan2(s.tip[:, 0], s.tip[:, 1]))
    f_path = abs(ang[-1] - ang[0]) / (s.times[-1] - s.times[0]) / (2 * np.pi) / s.omega0
    sp = tip_spectrum(s, segments=1)
    assert abs(sp.peaks[0] - f_path) <= (sp.frequency[1] - sp.frequency[0])
