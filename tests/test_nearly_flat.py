"""The nearly flat study's analysis (wavefamily.dynamics.nearly_flat) on systems with closed forms.

References are closed forms, not the code under test: the Stuart-Landau oscillator
r' = mu r - r^3, theta' = omega has the limit cycle r = sqrt(mu), period T = 2 pi / omega and the
non-trivial Floquet multiplier exp(-2 mu T) (linearising r' at sqrt(mu): -2 mu), and its radius
r(t) = sqrt(mu) / sqrt(1 + (mu / r0^2 - 1) exp(-2 mu t)) in closed form (no integrator).
"""

import math

import numpy as np
import pytest

from wavefamily._validate import ValidationError
from wavefamily.dynamics.diagnostics import poincare_section
from wavefamily.dynamics.nearly_flat import approach_fit, rate_check, verdict, window_test


def stuart_landau(mu, omega, r0, t):
    r = math.sqrt(mu) / np.sqrt(1.0 + (mu / r0 ** 2 - 1.0) * np.exp(-2.0 * mu * t))
    return r * np.cos(omega * t), r * np.sin(omega * t)


@pytest.mark.parametrize("mu", [0.02, 0.05])
def test_approach_rate_is_log_multiplier_over_period_stuart_landau(mu):
    """The identity of task item 2 on a closed form: the fitted rate of the successive return
    distances equals log|mu_max| / T = -2 mu (the multiplier exp(-2 mu T))."""
    omega = 1.3
    T = 2 * math.pi / omega
    dt = 0.002
    r0 = 0.8 * math.sqrt(mu)
    c = mu / r0 ** 2 - 1.0
    t = np.arange(0.0, 260.0, dt)
    x, y = stuart_landau(mu, omega, r0, t)
    sec = poincare_section(t, y, np.column_stack([x]), level=0.0, direction=1)  # theta = 0: points r_k
    # interpolation floor: the chord through two samples misses the crossing by <~ (omega dt)^2 / 8 r
    floor = math.sqrt(mu) * (omega * dt) ** 2 / 8
    # fitted from where c exp(-2 mu t) <= 0.005: the next term of r(t) (relative 3/2 c exp(-2 mu t))
    # then biases the slope by < 1%
    t_skip = math.log(c / 0.005) / (2 * mu)
    fit = approach_fit(sec.times, sec.points, floor=floor, t_skip=t_skip)
    assert fit.law == "exponential"
    assert fit.n_used >= 10
    chk = rate_check(fit.rate, fit.rate_err, math.exp(-2 * mu * T), T, rtol=0.02)
    assert chk["agrees"], chk  # 2%: the < 1% bias above plus the section's interpolation noise
    assert abs(fit.rate + 2 * mu) <= 0.02 * 2 * mu


def test_approach_algebraic_law_is_told_from_exponential():
    """d_k = k^-2 (an algebraic approach, e.g. at a fold): the algebraic fit wins with exponent -2."""
    k = np.arange(1, 200, dtype=float)
    pts = np.cumsum(1.0 / k ** 2)[:, None]  # successive differences are exactly (k + 1)^-2
    fit = approach_fit(k, pts)
    assert fit.law == "algebraic"
    assert abs(fit.exponent + 2.0) < 1e-9  # exact power law: the log-log fit is exact up to rounding


def test_approach_of_a_torus_does_not_decay():
    """A quasi-periodic signal (frequencies 1 and sqrt 2): return points on a closed curve, the
    successive distances stay O(1): no approach (decay > -1 or no fit)."""
    t = np.arange(0.0, 2000.0, 0.01)
    y = np.sin(t) + 0.3 * np.sin(math.sqrt(2.0) * t)
    x = np.cos(t) + 0.3 * np.cos(math.sqrt(2.0) * t)
    sec = poincare_section(t, y, x, level=0.0, direction=1)
    fit = approach_fit(sec.times, sec.points, floor=1e-6)
    assert fit.law == "none" or fit.decay > -1.0
    assert np.median(fit.distances) > 0.05  # the section curve has width ~0.3 * 2: distances O(0.1)


def test_verdict_rules_from_numbers():
    """Each rule of verdict() on the numbers that trigger it (thresholds as documented)."""
    per = {"ok": True, "mu_max": 0.5, "P": 20.0, "distance": 1e-6}
    zero = {"exponents": [1e-4, -0.03, -0.05], "errors": [1e-3, 1e-3, 1e-3]}
    v = verdict(lyap=zero, approach=None, orbit=per, on_orbit={"stationary": False}, t_test=5000.0)
    # t_settle = 20 ln(1e-4) / ln(0.5) = 265.8 < 5000: attracting fast; the test failed on the orbit
    assert v["verdict"] == "periodic" and v["window_test_blamed"] is True
    assert abs(v["t_settle"] - 20 * math.log(1e-4) / math.log(0.5)) < 1e-9
    slow = dict(per, mu_max=0.999)  # t_settle = 1.84e5 > 5000
    v = verdict(lyap=zero, approach=None, orbit=slow, on_orbit={"stationary": False}, t_test=5000.0)
    assert v["verdict"] == "slowly attracting periodic" and v["window_test_blamed"] is False
    chaos = {"exponents": [0.05, 0.0, -0.1], "errors": [0.002, 0.002, 0.002]}
    assert verdict(lyap=chaos, approach=None, orbit=per)["verdict"] == "chaotic"
    torus = {"exponents": [1e-4, -2e-4, -0.05], "errors": [1e-3, 1e-3, 1e-3]}
    v = verdict(lyap=torus, approach={"law": "none"}, orbit={"ok": False, "mu_max": math.nan, "distance": 1.0})
    assert v["verdict"] == "quasi-periodic"
    far = dict(per, distance=0.1)  # an orbit that the long run's final state does not lie on
    assert verdict(lyap={"exponents": [0.0, -0.03], "errors": [1e-3, 1e-3]}, approach={"law": "exponential",
                   "decay": -5.0}, orbit=far)["verdict"] == "undetermined"


def _rigid_rows(R, omega, n=400, wobble=0.0):
    """Three beads of a circle of radius R (chord 1) rotating rigidly at omega (one period recorded);
    ``wobble`` modulates the middle bead's offset from the chord (Rc then varies in time)."""
    T = 2 * math.pi / omega
    t = np.arange(n) * T / n
    half = math.asin(0.5 / R)
    rows = []
    for ti in t:
        a = omega * ti
        pts = []
        for s in (-1, 0, 1):
            ang = 2 * half * s
            p = np.array([R * math.sin(ang), R * (1 - math.cos(ang)) * (1 + wobble * math.sin(a)) , 0.0])
            c, sn = math.cos(a), math.sin(a)
            pts.append([c * p[0] - sn * p[2], p[1], sn * p[0] + c * p[2]])
        rows.append(pts)
    return t, np.array(rows), T


def test_window_test_on_a_rigid_rotation_passes_and_on_a_varying_radius_fails():
    """The sweep's window test on exactly periodic motions (no dynamics): a rigid rotation keeps the
    circumradius constant (Rc changes <= 1e-5, the interpolation of the record) and the period exact to the crossing
    interpolation; a circumradius that swings by a factor ~3 each period changes between windows by
    more than rtol = 1e-4 (whole-period spans do not contain a whole number of samples)."""
    t, rows, T = _rigid_rows(5.0, 0.3)
    wt = window_test(t, rows, T, window=150.0, sample_dt=0.1, links=64, n_windows=5)
    # the recorded positions (400 per period) are interpolated linearly: the chord of a rotation by
    # 2 pi / 400 shortens a position by <= (2 pi / 400)^2 / 8 = 3.1e-5, which bounds the error of each
    # circumradius sample; the window means then change by well under that and far under rtol = 1e-4
    assert np.max(wt["Rc_change"]) <= 1e-5
    assert np.allclose(wt["Rc_mid"], 5.0, rtol=1e-4)  # the chord geometry: circumradius R, to the 3.1e-5 above
    # period: linear interpolation of crossings, error <~ dt (2 pi dt / P)^2 / 8 per crossing
    assert np.max(np.abs(wt["period"] - T)) <= 0.1 * (2 * math.pi * 0.1 / T) ** 2
    t, rows, T = _rigid_rows(5.0, 0.3, wobble=0.9)
    wt = window_test(t, rows, T, window=150.0, sample_dt=0.1, links=64, n_windows=5)
    assert np.max(wt["Rc_change"]) > 1e-4


def test_window_test_and_approach_fit_validate():
    with pytest.raises(ValidationError):
        window_test([0.0, 1.0], np.zeros((2, 2, 3)), 2.0, window=10.0, sample_dt=0.1, links=8)
    with pytest.raises(ValidationError):
        approach_fit([0.0, 1.0, 2.0], [[0.0], [1.0], [2.0]], floor=-1.0)


# ---- the controls: the orbit at the control's intended h, not a branch's last point (issue 10 (d)) ----

def _toy_study():
    """A wall-study summary shaped like wall_study_N64.json: the down branch traced from 0.40 to 0.02
    (state stored only at its last point), and a control orbit stored at 0.36."""
    pts = [{"h": h, "P": 19.0 + h, "T": 20.0 + h, "steps": 2068} for h in (0.40, 0.36201, 0.0342, 0.02)]
    return {"branches": {"down": {"points": pts, "last_vector": [2.0, 2.0], "last_stable_index": 3,
                                  "last_stable_vector": [2.0, 2.0]},
                         "flat": {"points": pts[:1], "last_vector": [3.0]}},
            "controls": {"down": {"h": 0.36, "P": 19.381942, "T": 20.9, "steps": 2068, "vector": [1.0, 1.0]}}}


def test_control_state_is_the_orbit_at_the_intended_h_not_the_branch_end():
    from wavefamily.dynamics.nearly_flat import CONTROL_H, control_state

    s = _toy_study()
    q = control_state(s, "down", CONTROL_H["down"])
    # the stored control at 0.36 (the branch's last point is at 0.02 and must not be taken)
    assert q is not None and q["h"] == 0.36 and q["source"] == "controls" and q["vector"] == [1.0, 1.0]
    assert control_state(s, "down", 0.02)["source"] == "last point"
    # no state stored at 0.40 (a point without its state) nor at 0.30: None, never another h's orbit
    assert control_state(s, "down", 0.40) is None and control_state(s, "down", 0.30) is None
    assert control_state(s, "flat", 0.38) is None and control_state(s, "nope", 0.38) is None
    with pytest.raises(ValidationError):
        control_state(s, "down", float("nan"))


def test_control_orbits_leave_out_a_branch_without_a_state_at_its_h(tmp_path):
    """control_orbits on a study file with no orbit at any control's h returns no controls (instead of the
    branch ends, which is what it did before)."""
    from wavefamily import store
    from wavefamily.dynamics.nearly_flat import control_orbits

    s = _toy_study()
    s.pop("controls")
    store.write_json(tmp_path / "wall_study_N64.json", {"summary": s})
    assert control_orbits(64, folder=tmp_path) == []


def test_committed_controls_are_at_their_h_and_reproduce_the_committed_window_study():
    """The committed 64-link study stores an orbit at every control's h (scripts/wall_controls.py: re-shot
    from the states the study held at those h when the nearly-flat controls were made) and its P' is the
    one of the committed nearly-flat controls (nearly_flat_N64.json) to 1e-7 relative: both are shooting
    solves to residual 1e-9 of the same M-step map, whose P' agree to ~1e-9; 1e-7 allows for the solver
    changes in between."""
    from wavefamily.dynamics.nearly_flat import CONTROL_H, control_state
    from wavefamily.orbits.wall import load_study

    s = load_study(64)
    nf = store_read_nearly_flat(64)
    ref = {c["branch"]: c for c in nf["controls"]}
    for name, h in CONTROL_H.items():
        q = control_state(s, name, h)
        assert q is not None and q["source"] == "controls", name
        assert abs(q["P"] - ref[name]["P"]) <= 1e-7 * ref[name]["P"], (name, q["P"], ref[name]["P"])
        assert abs(ref[name]["h"] - h) <= 1e-9
        c = s["controls"][name]
        assert c["status"] == "converged" and c["residual"] <= 1e-9 and c["trivial_error"] <= 1e-6


def store_read_nearly_flat(links):
    from pathlib import Path

    from wavefamily import store
    import wavefamily.dynamics as d

    return store.read_json(Path(d.__file__).parent / f"nearly_flat_N{links}.json")


@pytest.mark.slow
def test_control_orbits_reproduce_the_committed_controls():
    """control_orbits(64) on the stored control orbits gives the committed nearly-flat study's control
    rows (made from the states of the study at the time, before the branches were traced further): the
    same window pass fractions (counts of 39 pairs: equal) and median Rc_mid changes to 1e-6 relative
    (the same orbits to P' 1e-9, one period stepped; the window means agree to rounding).  ~50 s."""
    from wavefamily.dynamics.nearly_flat import CONTROL_H, control_orbits

    ref = {c["branch"]: c for c in store_read_nearly_flat(64)["controls"]}
    got = {c["branch"]: c for c in control_orbits(64)}
    assert set(got) == set(CONTROL_H)
    for name, c in got.items():
        assert abs(c["h"] - CONTROL_H[name]) <= 1e-9 and c["source"] == "controls"
        assert c["pass_fraction"] == ref[name]["pass_fraction"], name
        assert abs(c["median_Rc_change"] - ref[name]["median_Rc_change"]) <= 1e-6 * ref[name]["median_Rc_change"]
