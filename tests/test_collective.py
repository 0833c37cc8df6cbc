"""Order parameters and patterns of forest runs (wavefamily.chain.collective).

References: synthetic runs whose order parameters are known in closed form (phases, tips and contacts
written here by hand: equal phases, evenly spread phases, a rigid vortex of the tips, linear phases of
known slopes), and a tiny real run of the package for the wiring."""
import math
from types import SimpleNamespace

import numpy as np
import pytest

from wavefamily._validate import ValidationError
from wavefamily.chain.collective import classify, collective_sweep, order_parameters, point_spec


def _fake(phases, tips, anchors, t, contacts=None):
    return SimpleNamespace(times=t, phases=phases, tips=tips, anchors=anchors, contacts=contacts)


def _ring(F, radius=5.0):
    a = 2 * np.pi * np.arange(F) / F
    return np.column_stack([radius * np.cos(a), radius * np.sin(a), np.zeros(F)]), a


def test_in_phase_rotation_is_coherent_aligned_and_not_a_swirl():
    # every filament rotates with the same phase omega t (omega = 0.3): coherence = polar = 1, nematic = 1,
    # the tips move as one (uniform velocity): swirl = 0 (to rounding), spin = 1, omega_j = 0.3 (linear fit
    # of exactly linear phases: rounding)
    F, t = 16, np.linspace(0, 40, 161)
    anc, _ = _ring(F)
    ph = np.tile(0.3 * t[:, None], (1, F))
    tips = anc[None] + np.stack([3 * np.cos(ph), 3 * np.sin(ph), np.full_like(ph, 5.0)], axis=-1)
    op = order_parameters(_fake(ph, tips, anc, t, np.zeros(t.size)), omega_free=0.3)
    assert op["coherence"] == pytest.approx(1.0, abs=1e-12) and op["polar"] == pytest.approx(1.0, abs=1e-12)
    assert op["nematic"] == pytest.approx(1.0, abs=1e-12) and op["spin"] == 1.0
    assert abs(op["swirl"]) <= 1e-12
    assert np.allclose(op["omega"], 0.3, rtol=1e-10) and op["rate_ratio"] == pytest.approx(1.0, rel=1e-10)
    assert classify(op)["patterns"] == ["phase-locked", "aligned"]


def test_splay_state_has_no_order_and_is_independent_spirals():
    # phases spread evenly, phi_j = omega t + 2 pi j / F: sum_j exp(i phi_j) = 0, so coherence = polar = 0
    # (to rounding); the tips of filaments on a ring with phi_j = the ring angle + omega t turn about their
    # own tethers, not about the centre: the swirl of their velocities is exactly 0 by symmetry?  No --
    # v_j is perpendicular to (tip - anchor), at angle phi_j + pi/2; (a_j - c) at angle 2 pi j / F:
    # cross = 3 * 5 * omega * cos(omega t) for every j, so swirl = cos(omega t), whose mean over the window is
    # the closed form [sin(omega t)] / (omega T_window)
    F, t = 12, np.linspace(0, 60, 601)
    anc, a = _ring(F)
    w = 0.25
    ph = w * t[:, None] + a[None, :]
    tips = anc[None] + np.stack([3 * np.cos(ph), 3 * np.sin(ph), np.zeros_like(ph)], axis=-1)
    op = order_parameters(_fake(ph, tips, anc, t, np.zeros(t.size)), omega_free=w)
    assert op["coherence"] <= 1e-12 and op["polar"] <= 1e-12
    win = t >= 30
    # the velocities are central differences of the sampled tips (np.gradient): the exact cos(w t) times
    # sin(w dt)/(w dt) = 1 - 1e-4 inside, one-sided at the ends; 2e-3 covers both
    expect = np.mean(np.cos(w * t[win]))
    assert op["swirl"] == pytest.approx(expect, abs=2e-3)
    assert classify(op)["patterns"] == ["independent spirals"]


def test_rigid_vortex_is_a_swirl_and_slow_rotation_is_jammed():
    # every tip drifting along the ring's tangent at its tether (counter-clockwise about the centre):
    # v_j parallel to z x (a_j - c), so swirl = +1 exactly; filaments turning at 0.1 of the free rate:
    # rate_ratio = 0.1 -> "jammed"
    F, t = 20, np.linspace(0, 20, 201)
    anc, a = _ring(F)
    tangent = np.column_stack([-np.sin(a), np.cos(a), np.zeros(F)])
    tips = anc[None] + 0.05 * t[:, None, None] * tangent[None] + [0.0, 0.0, 4.0]
    rng = np.random.default_rng(1)
    ph = 0.03 * t[:, None] + rng.uniform(0, 2 * np.pi, F)[None, :]
    op = order_parameters(_fake(ph, tips, anc, t, np.full(t.size, 0.2)), omega_free=0.3)
    assert op["swirl"] == pytest.approx(1.0, abs=1e-12)
    assert op["rate_ratio"] == pytest.approx(0.1, rel=1e-10) and op["contacts"] == pytest.approx(0.2)
    v = classify(op)
    assert "jammed" in v["patterns"] and "swirl" in v["patterns"]
    assert v["floor"] == pytest.approx(max(2 / math.sqrt(F), 0.3))


def test_bad_inputs():
    with pytest.raises(ValidationError, match="layout"):
        point_spec(layout="hexagonal")
    with pytest.raises(ValidationError, match="sample_dt"):
        point_spec(dt=0.02, sample_dt=0.01)
    with pytest.raises(ValidationError, match="res"):
        order_parameters(_fake(np.zeros((2, 3)), np.zeros((2, 3, 3)), np.zeros((3, 3)), np.arange(2.0)))
    with pytest.raises(ValidationError, match="specs"):
        collective_sweep([{"n_side": 2}], "/tmp/unused-collective")


def test_small_real_sweep_stores_and_resumes(tmp_path):
    # a free filament and a 2 x 2 lattice (real runs, t = 4): the points are written, a second call reads
    # them back (computed False) with the same numbers, and the free point's rate_ratio is 1 exactly
    specs = [point_spec(n_side=1, spacing=1.0, t_max=4.0, links=8), point_spec(n_side=2, spacing=2.0, t_max=4.0, links=8)]
    first = collective_sweep(specs, tmp_path)
    assert [g["computed"] for g in first] == [True, True] and all(g["status"] == "done" for g in first)
    assert len(list(tmp_path.glob("collective-*.json"))) == 2
    again = collective_sweep(specs, tmp_path)
    assert [g["computed"] for g in again] == [False, False]
    for a, b in zip(first, again):
        assert a["omega"] == b["omega"] and a["coherence"] == b["coherence"]
    assert first[0]["rate_ratio"] == 1.0 and first[1]["F"] == 4 and first[0]["density"] == 0.0
    assert len(first[1]["series"]["t"]) == 9  # samples at 0, 0.5, ..., 4


# ---- phase_sync: synthetic phases with closed-form answers --------------------------------------------

def _phases(offsets, omega=1.0, decay=None, t_max=100.0, S=2001):
    """phi_j(t) = omega t + offsets_j (1 + decay_j-envelope): offsets relax as exp(-t / tau) when decay = tau."""
    t = np.linspace(0.0, t_max, S)
    off = np.asarray(offsets, dtype=float)
    env = 1.0 if decay is None else np.exp(-t / decay)[:, None]
    return t, omega * t[:, None] + off[None, :] * env


def test_phase_sync_in_phase_with_known_locking_time():
    from wavefamily.chain.collective import SYNC_TOLERANCES, phase_sync

    # offsets (0, 1, -1.5) relaxing as exp(-t/10): the largest pair difference is 2.5 exp(-t/10), below the
    # settle tolerance 0.2 from t* = 10 ln(2.5 / 0.2) = 25.26; the sampling step 0.05 bounds the error
    t, ph = _phases([0.0, 1.0, -1.5], decay=10.0)
    out = phase_sync(t, ph)
    assert out["pattern"] == "in phase" and out["locked"]
    t_star = 10.0 * math.log(2.5 / SYNC_TOLERANCES["settle"])
    assert abs(out["locking_time"] - t_star) <= 0.05 + 1e-9
    # Kuramoto R = 1 once in phase (late window: offsets below 2.5 e^-8 = 8e-4, so 1 - R < 1e-6)
    assert out["R_late"] > 1 - 1e-6
    assert np.allclose(out["omega"], 1.0, atol=1e-4)  # slopes of omega t + O(e^-8) offsets


def test_phase_sync_antiphase_splay_and_drifting():
    from wavefamily.chain.collective import phase_sync

    # two antiphase pairs: constant differences 0 and pi; R = |1 - 1 + 1 - 1| / 4 = 0
    t, ph = _phases([0.0, np.pi, 0.0, np.pi])
    out = phase_sync(t, ph)
    assert out["pattern"] == "antiphase" and out["locking_time"] == 0.0
    assert np.abs(out["kuramoto"]).max() < 1e-12
    # an even splay of 4 (a travelling wave): R = 0 (sum of the 4th roots of unity), pattern "splay"
    t, ph = _phases([0.0, np.pi / 2, np.pi, 3 * np.pi / 2])
    out = phase_sync(t, ph)
    assert out["pattern"] == "splay" and np.abs(out["kuramoto"]).max() < 1e-12
    # constant but uneven offsets: "locked" (another pattern), R = |1 + e^{0.7 i} + e^{2 i}| / 3
    t, ph = _phases([0.0, 0.7, 2.0])
    out = phase_sync(t, ph)
    assert out["pattern"] == "locked"
    assert abs(out["R_late"] - abs(1 + np.exp(0.7j) + np.exp(2j)) / 3) < 1e-12
    # different rates 1 and 1.3 over the window t in [80, 100] (401 samples, step h = 0.3 * 0.05 in dphi):
    # |<e^{i dphi}>| = |sin(401 h / 2) / (401 sin(h / 2))| = 0.0446 (the discrete Dirichlet kernel; the
    # continuous |sin 3| / 3 = 0.047) < 0.95: drifting, no locking time
    t = np.linspace(0.0, 100.0, 2001)
    out = phase_sync(t, np.column_stack([t, 1.3 * t]))
    assert out["pattern"] == "drifting" and out["locking_time"] is None
    h = 0.3 * 0.05
    assert abs(out["lock"][0] - abs(math.sin(401 * h / 2) / (401 * math.sin(h / 2)))) < 1e-12
    # barely turning phases (rate 0.01 of a free 1.0): jammed whatever the phases
    t, ph = _phases([0.0, 0.5], omega=0.01)
    assert phase_sync(t, ph, omega_free=1.0)["pattern"] == "jammed"
    # equal rates, in phase on average but with a difference fluctuating as 0.8 sin(5 t): |<e^{i dphi}>| =
    # J0(0.8) = 0.846 < 0.95 over many periods (0.8 sin(5 t): 16 periods in the window [80, 100], J0 to ~1e-2;
    # the fitted rates differ by 3e-3, drift 0.07 < 0.2): "in phase (loose)"
    t = np.linspace(0.0, 100.0, 2001)
    out = phase_sync(t, np.column_stack([t, t + 0.8 * np.sin(5 * t)]))
    assert out["pattern"] == "in phase (loose)" and out["frequency_locked"] and not out["locked"]
    assert abs(out["lock"][0] - 0.8463) < 0.03
    # a slow drift of 0.01 rad/t: over the 20-unit window the difference moves 0.2 (+) rad though lock stays
    # |sin(0.1)/0.1| = 0.998: not frequency-locked (drift 0.2 > settle 0.2 after the +1e-3), "drifting"
    out = phase_sync(t, np.column_stack([t, 1.0101 * t]))
    assert out["pattern"] == "drifting" and out["lock"][0] > 0.99
    with pytest.raises(ValidationError):
        phase_sync(t, ph[:, :1])
