"""Integrators: observed order slopes against the declared order, costs, checkpoints, and the
steady state of a short chain against a converged reference (provenance below)."""

import dataclasses

import numpy as np
import pytest

from wavefamily.chain.integrators import INTEGRATORS, IMEXEuler, RK4, SBDF2
from wavefamily.chain.model import build_model
from wavefamily.chain.simulate import simulate
from wavefamily.scene import Effects, Filament, Observe, Run, Scene, Steady


def _bent_start(N, b):
    ang = 0.6 * np.sin(0.9 * np.arange(N))
    return b * np.cumsum(np.stack([np.sin(ang), np.cos(ang)], axis=1), axis=0)


def _run(model, cls, dt, r0, T):
    integ = cls(model, dt)
    s = integ.start(r0)
    for _ in range(int(round(T / dt))):
        s = integ.step(s)
    return s["r"], integ


@pytest.fixture(scope="module")
def order_problem():
    # 8 links of b = 2 (dt_max(RK4) = 0.15) with flow, from a bent planar start, to T = 2;
    # reference: RK4 at dt = 1.25e-4 (its error ~1e-15, far below the errors measured here),
    # computed once for the three integrators, by the compiled RK4 where it builds (the numpy
    # step's trajectory to the bit, tests/test_chain_accel.py; 16000 numpy steps cost ~10 s)
    model = build_model(links=8, b=2.0, C=20.0, f_k=2.0, nu=1.0, dimension=2, v_s=0.5)
    r0 = _bent_start(8, 2.0)
    integ = RK4(model, 1.25e-4, kernel="c")
    if integ.can_run(integ.start(r0)):
        rows = np.arange(len(r0))
        out = np.empty((1, len(r0), 2))
        _, done, _ = integ.run_samples(integ.start(r0), 1, 16000, rows, out)
        assert done == 1
        ref = out[0]
    else:
        ref, _ = _run(model, RK4, 1.25e-4, r0, 2.0)
    return model, r0, ref


@pytest.mark.parametrize("cls", [RK4, SBDF2, IMEXEuler])
def test_observed_order_matches_the_declared_order(cls, order_problem):
    model, r0, ref = order_problem
    dts = np.array([0.04, 0.02, 0.01])
    errs = np.array([np.abs(_run(model, cls, dt, r0, 2.0)[0] - ref).max() for dt in dts])
    slope = np.polyfit(np.log(dts), np.log(errs), 1)[0]
    # measured slopes: rk4 4.14, sbdf2 1.97, imex_euler 0.98; 0.3 tells each order from the next
    assert abs(slope - cls.order) < 0.3, (cls.name, slope, errs)


def test_implicit_schemes_keep_links_exact_and_cost_one_newton_iteration_per_step():
    model = build_model(links=32, b=1.0, C=20.0, f_k=2.0, nu=1.0, dimension=3)
    r0 = np.cumsum(np.stack([0.1 * np.sin(np.arange(32)), 0.1 * np.cos(np.arange(32)), np.ones(32)], 1), 0)
    r0 /= np.linalg.norm(np.diff(np.vstack([np.zeros(3), r0]), axis=0), axis=1).max()
    r0 = model.project(r0, model.links(r0), 1.0)[0]
    r, integ = _run(model, SBDF2, 0.02, r0, 20.0)
    assert model.link_error(r) < 1e-12  # projection tolerance 1e-12 on |d|^2/b^2
    # Newton on the link constraints: the correction is O(dt^2), so ~1 iteration per step
    assert integ.n_newton <= 1.5 * integ.n_steps and integ.n_rhs == integ.n_steps


def test_registry_declares_order_and_explicitness():
    assert {k: (v.order, v.explicit) for k, v in INTEGRATORS.items()} == {
        "rk4": (4, True), "imex_euler": (1, False), "sbdf2": (2, False)}


# CONVERGENCE CHECK, not an independent reference: the steady state of the planar 16-link chain
# (C = 20, f_k = 2, nu = 1, b = 1, seed 0) by another integrator (RK4 at dt = 0.002) on the *same*
# ChainModel, from scripts/chain_reference.py (output kept in scripts/chain_reference.out), last
# window [400, 500]; its windows agree to 1e-15 (Rc, h = 0), 7e-5 (Rc, h = 0.3: the planar wave's
# Rc varies along the period), 2e-7 (P'); SBDF2 at dt = 0.0025 agrees to 1e-7.  It checks SBDF2's
# time discretisation at dt = 0.02, nothing about the model.  The model is checked against the
# continuum in tests/test_chain_references.py.
REFERENCE = {
    0.0: {"Rc_mid": 1.6244742435231312, "period": 16.89911852456612, "tol_Rc": 1e-4},
    0.3: {"Rc_mid": 1.8862087306397224, "period": 19.329876659367695, "alpha": 0.3531690856968276,
          "tol_Rc": 5e-4},
}


def _short_scene(h, integrator="sbdf2", dt=0.02):
    return Scene(name="short", filament=Filament(links=16), effects=Effects(dimension=2, h=None if h == 0 else h),
                 run=Run(integrator=integrator, dt=dt, t_max=2000.0, sample_dt=0.1,
                         window=100.0, steady=Steady(rtol=1e-5)),
                 observe=Observe(quantities=("Rc_mid", "period", "alpha")))


@pytest.mark.parametrize("h", [0.0, 0.3])
def test_steady_state_of_a_short_chain_converges_to_the_rk4_value_of_the_same_model(h):
    res = simulate(_short_scene(h))
    ref = REFERENCE[h]
    assert res.status.code == "steady"
    # SBDF2 at dt = 0.02 vs the reference: its time error is ~1e-5 (docs/chain.md); the tolerance
    # adds the stopping criterion (rtol 1e-5) and, at h = 0.3, the reference's own window scatter
    assert res.Rc_mid == pytest.approx(ref["Rc_mid"], rel=ref["tol_Rc"])
    assert res.period == pytest.approx(ref["period"], rel=1e-4)
    if "alpha" in ref:
        assert res.alpha == pytest.approx(ref["alpha"], abs=3e-4)  # window scatter 1e-4 (see above)
    assert res.period_err < 1e-3 * res.period  # the stated uncertainty is small and finite


def test_checkpoint_resume_reproduces_an_uninterrupted_run(tmp_path):
    base = Scene(name="ck", filament=Filament(links=12), effects=Effects(dimension=2),
                 run=Run(t_max=100.0, window=50.0, steady=Steady(rtol=1e-12)),
                 observe=Observe(quantities=("Rc_mid", "period")))
    longer = base.with_(run=Run(t_max=150.0, window=50.0, steady=Steady(rtol=1e-12)))
    ck = tmp_path / "ck.npz"
    first = simulate(base, checkpoint=ck, raise_on_failure=False)
    assert first.t_end == pytest.approx(100.0) and ck.exists()
    resumed = simulate(longer, checkpoint=ck, raise_on_failure=False)
    straight = simulate(longer, raise_on_failure=False)
    assert resumed.steps == straight.steps  # counters carried over: nothing recomputed
    np.testing.assert_array_equal(resumed.final_state, straight.final_state)  # bitwise: same arithmetic


# CONVERGENCE CHECK (same ChainModel, another integrator): the paper's 64-link chain at h = 0,
# 3-D, RK4 at dt = 0.001 (the paper's scheme), from scripts/bench_chain.py
# (docs/chain_work_precision.csv): Rc' = 2.70958728, P' = 17.06870418.
PAPER64 = {"Rc_mid": 2.70958728, "period": 17.06870418}


def test_a_large_step_rescues_the_violent_start_and_still_meets_the_target():
    from wavefamily.scene import paper_scene

    res = simulate(paper_scene(links=64).with_(run=Run(dt=0.1, sample_dt=0.1)))
    # the straight start buckles at rate ~ T^2/(4 C nu) ~ 170: the first SBDF2 step at dt = 0.1
    # fails its projection and is redone as substeps, once; then the run is steady
    assert res.status.code == "steady" and 1 <= res.rescued_steps <= 3
    # measured: 3.7e-4 (Rc'), 1.1e-3 (P'); the target is 5e-3
    assert res.Rc_mid == pytest.approx(PAPER64["Rc_mid"], rel=1e-3)
    assert res.period == pytest.approx(PAPER64["period"], rel=2e-3)


def test_a_step_that_fails_even_as_substeps_is_a_step_failed_error(monkeypatch):
    from wavefamily.chain import model as cm
    from wavefamily.errors import SolverError

    def fail(*args, **kwargs):
        raise cm.ProjectionFailed("forced")

    monkeypatch.setattr(cm.ChainModel, "project", fail)
    with pytest.raises(SolverError, match="step_failed") as info:
        simulate(_short_scene(0.0))
    assert info.value.result.status.code == "step_failed" and np.all(np.isfinite(info.value.result.final_state))


def test_resuming_a_finished_run_from_its_checkpoint_does_no_work(tmp_path):
    ck = tmp_path / "done.npz"
    # a loose stopping rule ends the run sooner (t = 200 instead of 300): what is tested is that a
    # finished run resumed from its checkpoint takes no step, not the steady values
    scene = _short_scene(0.0)
    scene = scene.with_(run=dataclasses.replace(scene.run, steady=Steady(rtol=1e-3)))
    first = simulate(scene, checkpoint=ck)
    again = simulate(scene, checkpoint=ck)
    assert again.status.code == "steady" and again.steps == first.steps and again.Rc_mid == first.Rc_mid
