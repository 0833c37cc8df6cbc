"""The error-controlled chain step (AdaptiveSBDF2, ``simulate(scene, rtol=...)``): the variable-step
SBDF2 coefficients and their order on an exact solution, the order of the chain's variable step,
the accuracy a tolerance buys on a short chain against its RK4 reference, checkpoints, bad values."""

import functools
import math
from dataclasses import replace

import numpy as np
import pytest

from wavefamily import _validate as V
from wavefamily.chain.integrators import RK4, SBDF2, AdaptiveSBDF2, lagrange_weights, sbdf2_coefficients
from wavefamily.chain.model import build_model
from wavefamily.chain.simulate import simulate
from wavefamily.errors import SolverError
from wavefamily.scene import Effects, Filament, Observe, Run, Scene, Steady


def test_variable_step_coefficients_are_exact_for_quadratics_and_reduce_to_sbdf2():
    for omega in (0.3, 0.8, 1.0, 1.7, 2.0):
        a0, a1, a2, e1, e2 = sbdf2_coefficients(omega)
        h = 0.37
        tn1, tn, tm = 0.0, -h, -h - h / omega
        for p in (0, 1, 2):  # the backward difference differentiates 1, t, t^2 exactly at t_{n+1}
            y = lambda t: (t + 0.5) ** p  # noqa: E731
            dy = p * (tn1 + 0.5) ** (p - 1) if p else 0.0
            assert (a0 * y(tn1) - a1 * y(tn) + a2 * y(tm)) / h == pytest.approx(dy, abs=1e-13)
        for p in (0, 1):  # the extrapolation is exact for lines
            g = lambda t: (t + 0.5) ** p  # noqa: E731
            assert e1 * g(tn) - e2 * g(tm) == pytest.approx(g(tn1), abs=1e-14)
    assert sbdf2_coefficients(1.0) == (1.5, 2.0, 0.5, 2.0, 1.0)  # the constant-step SBDF2
    assert lagrange_weights((-2.0, -1.0, 0.0), 1.0) == pytest.approx((1.0, -3.0, 3.0))


def _imex_scalar(h0, T, k=4.0):
    """Variable-step SBDF2 on y' = -k y (implicit) + y cos t (explicit), exact y = exp(-k t + sin t),
    with steps cycling through 1, 1.9, 0.6 times h0 (omega from 0.32 to 1.9); start: one exact
    history value (so that only the SBDF2 steps are measured)."""
    exact = lambda t: math.exp(-k * t + math.sin(t))  # noqa: E731
    pattern = (1.0, 1.9, 0.6)
    ts = [0.0, h0]
    ys = [exact(0.0), exact(h0)]
    i = 0
    while ts[-1] < T - 1e-12:
        dt = min(h0 * pattern[i % 3], T - ts[-1])
        i += 1
        omega = dt / (ts[-1] - ts[-2])
        a0, a1, a2, e1, e2 = sbdf2_coefficients(omega)
        g = lambda t, y: y * math.cos(t)  # noqa: E731
        rhs = a1 * ys[-1] - a2 * ys[-2] + dt * (e1 * g(ts[-1], ys[-1]) - e2 * g(ts[-2], ys[-2]))
        ys.append(rhs / (a0 + dt * k))
        ts.append(ts[-1] + dt)
    return abs(ys[-1] - exact(T)) / exact(T)


def test_variable_step_sbdf2_is_second_order_on_an_exact_solution():
    hs = np.array([0.02, 0.01, 0.005, 0.0025])
    errs = np.array([_imex_scalar(h, 3.0) for h in hs])
    slope = np.polyfit(np.log(hs), np.log(errs), 1)[0]
    # measured 2.00 (errors 2.4e-4 ... 3.8e-6); 0.1 tells order 2 from a first-order error in
    # the coefficients (slope 1) or an uncorrected constant-step formula (no convergence)
    assert abs(slope - 2.0) < 0.1, (slope, errs)


@functools.lru_cache(maxsize=1)
def _eight_links():
    # the problem of test_chain_integrators' order test: 8 links of b = 2 with flow, bent start, T = 2;
    # reference RK4 at dt = 5e-4 (its error ~1e-12 from the 1e-15 at 1.25e-4 and order 4, far
    # below the SBDF2 errors 5e-4 ... 7e-3 measured here)
    model = build_model(links=8, b=2.0, C=20.0, f_k=2.0, nu=1.0, dimension=2, v_s=0.5)
    ang = 0.6 * np.sin(0.9 * np.arange(8))
    r0 = 2.0 * np.cumsum(np.stack([np.sin(ang), np.cos(ang)], axis=1), axis=0)
    integ = RK4(model, 5e-4)
    s = integ.start(r0)
    for _ in range(4000):
        s = integ.step(s)
    return model, r0, s["r"]


def _chain_variable(model, r0, h0, T=2.0):
    """The chain's variable step along a fixed step sequence (1, 1.6, 0.7) h0, no controller."""
    a = AdaptiveSBDF2(model, 1e-3)
    s = a.start(r0)
    t, i = 0.0, 0
    while t < T - 1e-12:
        dt = min(h0 * (1.0, 1.6, 0.7)[i % 3], T - t)
        i += 1
        if s["h"] is not None and abs(dt / s["h"] - 1.0) > 1e-12:
            new = a._variable_step(s, dt, dt / s["h"])
        else:
            new = a._engine(dt).step(s)
        new.update(t=t + dt, h=dt, h_old=s["h"], r_older=s["r_old"])
        s, t = new, t + dt
    return s["r"], a


def test_the_chains_variable_step_is_second_order_and_agrees_with_sbdf2_at_constant_step():
    model, r0, ref = _eight_links()
    hs = np.array([0.04, 0.02, 0.01])
    errs = np.array([np.abs(_chain_variable(model, r0, h)[0] - ref).max() for h in hs])
    slope = np.polyfit(np.log(hs), np.log(errs), 1)[0]
    # measured 1.98 (errors 7.3e-3, 1.9e-3, 4.8e-4); as test_chain_integrators' 0.3 band
    assert abs(slope - 2.0) < 0.3, (slope, errs)
    # omega = 1 through the variable formula is the fixed step: agreement to rounding
    fixed = SBDF2(model, 0.02)
    a = AdaptiveSBDF2(model, 1e-3)
    s = fixed.start(r0)
    for _ in range(3):
        s = fixed.step(s)
    one = fixed.step(s)
    two = a._variable_step(s, 0.02, 1.0)
    assert np.abs(one["r"] - two["r"]).max() < 1e-12 * np.abs(one["r"]).max()
    assert np.abs(one["lam"] - two["lam"]).max() < 1e-10 * np.abs(one["lam"]).max()


# The planar 16-link chain's steady state at h = 0 by RK4 at dt = 0.002 on the same ChainModel
# (scripts/chain_reference.py, scripts/chain_reference.out): see test_chain_integrators.REFERENCE.
REF16 = {"Rc_mid": 1.6244742435231312, "period": 16.89911852456612}


def _short(t_max=2000.0, steady=1e-5, links=16, window=100.0):
    return Scene(name="short_adaptive", filament=Filament(links=links), effects=Effects(dimension=2),
                 run=Run(integrator="sbdf2", dt=0.02, t_max=t_max, sample_dt=0.1, window=window,
                         steady=None if steady is None else Steady(rtol=steady)),
                 observe=Observe(quantities=("Rc_mid", "period", "alpha")))


def _err16(res):
    return max(abs(res.Rc_mid / REF16["Rc_mid"] - 1), abs(res.period / REF16["period"] - 1))


@pytest.mark.slow  # ~6.5 s of CPU (14449 + 4330 steps)
def test_a_tolerance_buys_an_accuracy_on_a_short_chain():
    loose = simulate(_short(), rtol=1e-4)
    tight = simulate(_short(), rtol=1e-5)
    assert loose.status.code == tight.status.code == "steady"
    # error per unit step: the steady observables' error scales like the tolerance (measured
    # 16 links: err / rtol = 6.1 (1e-4, 4330 steps, 21 rejected), 5.5 (1e-5, 14449 steps, 39
    # rejected); 64 links 5.7-6.9 (scripts/bench_chain_adaptive.out)); the
    # bound 10 rtol is the documented reading of a tolerance (docs/performance.md)
    for res, rtol in ((loose, 1e-4), (tight, 1e-5)):
        assert _err16(res) < 10 * rtol, (rtol, _err16(res))
    assert _err16(tight) < _err16(loose)  # a tighter tolerance is more accurate ...
    assert tight.steps > loose.steps  # ... and costs more steps
    lo, hi = tight.dt_range
    assert 0 < lo < hi <= 0.5 and tight.rejected_steps >= 0 and tight.max_link_error < 1e-10


def test_an_error_controlled_checkpoint_resumes_to_the_uninterrupted_run(tmp_path):
    ck = tmp_path / "ad.npz"
    sc = lambda t_max: _short(t_max=t_max, steady=None, links=8, window=5.0)  # noqa: E731
    # (windows of 5 time units hold under three periods: the status is period_unresolved, beside
    # the point here, which is that a resumed run is the uninterrupted one)
    first = simulate(sc(10.0), rtol=1e-3, checkpoint=ck, raise_on_failure=False)
    assert first.t_end == pytest.approx(10.0) and ck.exists()
    resumed = simulate(sc(15.0), rtol=1e-3, checkpoint=ck, raise_on_failure=False)
    straight = simulate(sc(15.0), rtol=1e-3, raise_on_failure=False)
    assert resumed.t_end == pytest.approx(15.0) and resumed.steps > first.steps
    assert resumed.steps == straight.steps and resumed.rejected_steps == straight.rejected_steps
    np.testing.assert_array_equal(resumed.final_state, straight.final_state)  # the same arithmetic
    from wavefamily.chain.simulate import CheckpointError

    with pytest.raises(CheckpointError, match="other step settings"):
        simulate(sc(15.0), rtol=1e-4, checkpoint=ck, raise_on_failure=False)
    with pytest.raises(CheckpointError, match="error-controlled"):
        simulate(sc(15.0), checkpoint=ck, raise_on_failure=False)


def test_bad_tolerances_and_a_step_floor_too_high_are_named():
    with pytest.raises(V.ValidationError, match="rtol"):
        simulate(_short(), rtol=-1.0)
    with pytest.raises(V.ValidationError, match="atol"):
        simulate(_short(), atol=1e-3)  # atol without rtol: a fixed-step run would ignore it
    with pytest.raises(V.ValidationError, match="integrator"):
        simulate(_short().with_(run=replace(_short().run, integrator="rk4", dt=0.002)), rtol=1e-4)
    with pytest.raises(V.ValidationError, match="dt_min"):
        simulate(_short(), rtol=1e-4, dt_min=1.0, dt_max=0.5)
    # a floor the violent start cannot respect at this tolerance: a status, the result attached
    with pytest.raises(SolverError, match="step_too_small") as info:
        simulate(_short(), rtol=1e-9, dt_min=0.05, dt_initial=0.05)
    assert info.value.result.status.code == "step_too_small"


def test_the_general_variable_step_agrees_with_the_fast_one_to_rounding():
    # models with terms the fast path does not know (obstacles) take the reference form
    # (velocities instead of forces): the same step must come out (measured 9e-16 in r, 1e-14 in lam)
    model = build_model(links=8, b=2.0, C=20.0, f_k=2.0, nu=1.0, dimension=2, v_s=0.5)
    ang = 0.6 * np.sin(0.9 * np.arange(8))
    r0 = 2.0 * np.cumsum(np.stack([np.sin(ang), np.cos(ang)], axis=1), axis=0)
    fixed = SBDF2(model, 0.02)
    s = fixed.start(r0)
    for _ in range(3):
        s = fixed.step(s)
    fast = AdaptiveSBDF2(model, 1e-3)._variable_step(s, 0.03, 1.5)
    object.__setattr__(model, "_fast_ok", False)  # a frozen dataclass: this one model only
    general = AdaptiveSBDF2(model, 1e-3)._variable_step(s, 0.03, 1.5)
    assert np.abs(fast["r"] - general["r"]).max() < 1e-12
    assert np.abs(fast["lam"] - general["lam"]).max() < 1e-11 * np.abs(fast["lam"]).max()


# ---- [run] rtol / atol in scene files ------------------------------------------------------------

# store.key_of(scene.to_dict()) of scenes that exist, computed at commit cbd74f0 (before run.rtol /
# run.atol existed) by this same expression: a scene that does not set them keeps its dict and so
# the key of every stored result (sweep points, the figure store)
_OLD_KEYS = {"paper_scene()": "e1cf365e0a99a5d4", "period_vs_h.toml": "ce7b26730cc30b0c",
             "r_vs_l.toml": "7ee0a14d1b11224e", "rad_curv_vs_h.toml": "7fea582f2785f1b7"}


def test_scenes_without_run_rtol_keep_their_dict_and_store_key():
    from pathlib import Path

    from wavefamily import store
    from wavefamily.scene import paper_scene

    root = Path(__file__).resolve().parents[1] / "paper_figures" / "scenes"
    for name, key in _OLD_KEYS.items():
        sc = paper_scene() if name == "paper_scene()" else Scene.from_toml(root / name)
        assert sc.run.rtol is None and sc.run.atol is None
        assert "rtol" not in sc.to_dict()["run"] and "atol" not in sc.to_dict()["run"]
        assert store.key_of(sc.to_dict()) == key, name
        toml = sc.to_toml()
        assert toml.count("rtol") == toml.count("steady = { rtol") and "atol" not in toml  # only the steady rule's


def test_run_rtol_round_trips_and_bad_values_are_named(tmp_path):
    from wavefamily.scene import SceneError

    sc = _short().with_(**{"run.rtol": 1e-4, "run.atol": 2e-5})
    p = tmp_path / "a.toml"
    p.write_text(sc.to_toml())
    back = Scene.from_toml(p)
    assert back == sc and back.run.rtol == 1e-4 and back.run.atol == 2e-5
    assert _short().with_(**{"run.rtol": 1e-4}).to_dict()["run"]["rtol"] == 1e-4
    bad = [({"run.rtol": 0.0}, "run.rtol"), ({"run.rtol": 1.0}, "run.rtol"), ({"run.rtol": float("nan")}, "run.rtol"),
           ({"run.atol": 1e-3}, "run.atol"), ({"run.rtol": 1e-4, "run.atol": -1.0}, "run.atol"),
           ({"run.rtol": "1e-4"}, "run.rtol")]
    for change, name in bad:
        with pytest.raises(SceneError, match=name.replace(".", r"\.")):
            _short().with_(**change)
    with pytest.raises(SceneError, match="sbdf2"):
        _short().with_(run=replace(_short().run, integrator="rk4", dt=0.002, rtol=1e-4))
    p.write_text(sc.to_toml().replace("rtol = 0.0001\n", "rtol = 0.0001\nrtoll = 1\n", 1))
    with pytest.raises(SceneError, match="rtoll"):  # a typo is an error (strict keys)
        Scene.from_toml(p)


def test_run_rtol_is_simulates_rtol_and_the_cli_and_sweeps_honour_it(tmp_path, monkeypatch, capsys):
    import json

    from wavefamily.chain.sweep import sweep
    from wavefamily.cli import main

    monkeypatch.delenv("WAVEFAMILY_CHAIN_KERNEL", raising=False)
    base = _short(t_max=4.0, steady=None, links=8, window=2.0)
    sc = base.with_(**{"run.rtol": 1e-3})
    by_key = simulate(base, rtol=1e-3, raise_on_failure=False)
    by_scene = simulate(sc, raise_on_failure=False)
    assert by_scene.dt_range is not None and by_scene.steps == by_key.steps  # the error-controlled step ran
    np.testing.assert_array_equal(by_scene.final_state, by_key.final_state)  # the same run
    fixed = simulate(base, raise_on_failure=False)
    assert fixed.dt_range is None and fixed.steps == 200  # the unchanged scene: t_max / dt fixed steps
    # a keyword overrides the key: rtol=1e-4 is a different (more steps) run
    assert simulate(sc, rtol=1e-4, raise_on_failure=False).steps > by_scene.steps
    # the CLI: a scene file with [run] rtol runs error-controlled
    p = tmp_path / "s.toml"
    p.write_text(sc.to_toml())
    main(["simulate", str(p), "--out", str(tmp_path / "o"), "-q"])
    summary = json.loads((tmp_path / "o.json").read_text())
    assert summary["steps"] == by_scene.steps and summary["dt_range"] == list(by_scene.dt_range)
    assert summary["scene"]["run"]["rtol"] == 1e-3
    # a sweep (serial executor: the point in this process)
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(1) as ex:
        pts = sweep([sc], tmp_path / "sw", executor=ex)
    assert pts[0].summary["steps"] == by_scene.steps and pts[0].summary["dt_range"] is not None
