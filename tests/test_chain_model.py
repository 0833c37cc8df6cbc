"""Discrete forces, tensions, constraint drift, stability limit and 'builds only what it names'."""

import numpy as np
import pytest

from wavefamily.chain import model as cm
from wavefamily.chain.integrators import RK4, StepTooLarge
from wavefamily.chain.simulate import model_of, simulate
from wavefamily.errors import SolverError
from wavefamily.scene import Effects, Filament, Observe, Run, Scene, Steady, WallSpec, paper_scene


def _random_chain(rng, N=12, d=3, b=1.0, x_positive=False):
    t = rng.standard_normal((N, d))
    if x_positive:  # stay on the free side of the wall
        t[:, 0] = np.abs(t[:, 0])
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    return b * np.cumsum(t, axis=0)


def test_bending_force_is_minus_gradient_of_the_discrete_energy(rng):
    m = cm.build_model(links=12, b=0.7, C=20.0, f_k=2.0, nu=1.0, dimension=3)
    r = _random_chain(rng, b=0.7) + 0.05 * rng.standard_normal((12, 3))  # off the constraint too
    F = m.bending.force(r)
    eps = 1e-6
    grad = np.zeros_like(r)
    for idx in np.ndindex(r.shape):
        rp, rm = r.copy(), r.copy()
        rp[idx] += eps
        rm[idx] -= eps
        grad[idx] = (m.bending.energy(rp) - m.bending.energy(rm)) / (2 * eps)
    # central differences of a quadratic are exact up to rounding ~ eps_mach * U / eps ~ 1e-8
    np.testing.assert_allclose(F, -grad, atol=1e-6 * np.abs(F).max())


def test_curvature_energy_equals_the_cosine_form_on_the_constraint(rng):
    b, C = 1.3, 20.0
    m = cm.build_model(links=10, b=b, C=C, f_k=2.0, nu=1.0, dimension=3)
    r = _random_chain(rng, N=10, b=b)
    d = m.links(r)
    t = d / b
    cosine_form = (C / b) * np.sum(1.0 - np.einsum("ij,ij->i", t[:-1], t[1:]))
    assert m.bending.energy(r) == pytest.approx(cosine_form, rel=1e-12)  # an identity: rounding only


@pytest.mark.parametrize("b", [0.2, 0.1, 0.05])
def test_interior_forces_approach_the_continuum_at_second_order(b):
    # smooth curve r(s) = (a sin ks, s): the bending force per bead / b -> -C r_ssss and the
    # motor force / b -> -f_k r_s, both with O(b^2) error (centred differences)
    N = int(round(4.0 / b))
    s = b * np.arange(1, N + 1)
    a, k = 0.3, 1.7
    r = np.stack([a * np.sin(k * s), s], axis=1)
    m = cm.build_model(links=N, b=b, C=20.0, f_k=2.0, nu=1.0, dimension=2)
    inner = slice(N // 4, 3 * N // 4)
    F_b = m.bending.force(r)[inner, 0] / b
    exact_b = -20.0 * a * k**4 * np.sin(k * s[inner])
    F_m = m.terms[0].force(r)[inner, 0] / b
    exact_m = -2.0 * a * k * np.cos(k * s[inner])
    # leading errors: C a k^6 b^2 / 6 (4th difference), f_k a k^3 b^2 / 6 (centred 1st)
    assert np.abs(F_b - exact_b).max() <= 20.0 * a * k**6 * b**2 / 6 * 1.1
    assert np.abs(F_m - exact_m).max() <= 2.0 * a * k**3 * b**2 / 6 * 1.1


def test_velocity_keeps_every_link_length(rng):
    m = cm.build_model(links=20, b=1.0, C=20.0, f_k=2.0, nu=1.0, dimension=3, v_s=0.7, wall=(1.0, 1.0))
    t = rng.standard_normal((20, 3))
    t[:, 0] = 0.1 * np.sin(np.arange(20))  # x wanders in (-1, 1): some beads feel the wall
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    r = np.cumsum(t, axis=0)
    assert np.any((r[:, 0] < 0) & (r[:, 0] > -1))
    v = m.velocity(r)
    d = m.links(r)
    dv = v.copy()
    dv[1:] -= v[:-1]
    # d/dt |d_i|^2 / 2 = d_i . (v_{i+1} - v_i) = 0 on the constraint, up to the solve's rounding
    assert np.abs(np.einsum("ij,ij->i", d, dv)).max() < 1e-10 * np.abs(v).max()


def test_baumgarte_term_makes_link_drift_decay_at_rate_kappa(rng):
    m = cm.build_model(links=10, b=1.0, C=20.0, f_k=2.0, nu=1.0, dimension=2, kappa=1.0)
    r = _random_chain(rng, N=10, d=2) * 1.001  # every link 0.1% too long
    g0 = m.link_error(r)
    integ = RK4(m, 0.002)
    s = integ.start(r)
    for _ in range(1000):  # t = 2
        s = integ.step(s)
    # d g/dt = -kappa g for g = |d|^2 - b^2  =>  relative length error decays as exp(-kappa t)
    assert m.link_error(s["r"]) == pytest.approx(g0 * np.exp(-2.0), rel=0.02)


def test_projection_reaches_the_constraint_in_few_newton_iterations(rng):
    m = cm.build_model(links=30, b=1.0, C=20.0, f_k=2.0, nu=1.0, dimension=3)
    r = _random_chain(rng, N=30)
    r_star = r + 0.01 * rng.standard_normal(r.shape)
    out, lam, it = m.project(r_star, m.links(r), 0.02, tol=1e-13)
    assert m.link_error(out) < 1e-12 and it <= 6  # Newton: quadratic convergence from 1e-2


def test_rk4_stability_constant_and_limit():
    # RK4's amplification 1 + z + z^2/2 + z^3/6 + z^4/24 has modulus 1 at z = -2.7853
    z = -cm.RK4_REAL_STABILITY
    assert abs(1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24) == pytest.approx(1.0, abs=1e-12)
    m = model_of(paper_scene(links=64))
    limit = m.explicit_dt_max()
    # documented estimate: dt_max = 2.785 / (c C / (nu b^4)) with c ~ 16 (interior stencil)
    assert 0.0087 < limit < 0.0088  # c = 15.98 at N = 64, computed by eigvalsh
    with pytest.raises(StepTooLarge, match="stability limit"):
        RK4(m, 1.01 * limit)
    # and the limit is real: the stiffest bending mode grows just above it, decays just below
    s = 1 / np.sqrt(m.w)
    vals, vecs = np.linalg.eigh(s[:, None] * m.bending.K * s[None, :])
    A = -(m.bending.K / m.w[:, None])
    x0 = vecs[:, -1] * s  # eigenvector of W^-1 K
    for factor, grows in ((1.02, True), (0.98, False)):
        dt, x = factor * limit, x0.copy()
        for _ in range(200):
            k1 = A @ x; k2 = A @ (x + dt / 2 * k1); k3 = A @ (x + dt / 2 * k2); k4 = A @ (x + dt * k3)
            x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        assert (np.linalg.norm(x) > np.linalg.norm(x0)) == grows


def test_wall_force_of_eq_wallforce():
    w = cm.Wall(strength=1.0, width=1.0)
    x = np.array([0.5, 0.0, -0.5, -0.9])
    np.testing.assert_allclose(w.force_x(x), [0.0, 0.0, 1.0, 0.81 / 0.01], rtol=1e-14)
    with pytest.raises(cm.WallContact, match="bead 2 reached the wall singularity"):
        w.force_x(np.array([0.3, -1.0]))


def test_builds_only_the_named_terms_and_coordinates():
    planar = model_of(paper_scene(links=16, dimension=2))
    assert planar.term_names() == ("Bending", "Motor") and planar.dimension == 2
    full = model_of(paper_scene(links=16, h=0.3, wall=True, dimension=3))
    assert full.term_names() == ("Bending", "Motor", "Flow", "Wall")


def test_a_planar_scene_runs_no_wall_or_flow_code_and_no_unasked_observable(monkeypatch):
    def boom(*args, **kwargs):
        raise AssertionError("code of an effect the scene did not name was run")

    monkeypatch.setattr(cm.Wall, "add_force", boom)
    monkeypatch.setattr(cm.Flow, "add_velocity", boom)
    from wavefamily.chain import observables as ob

    monkeypatch.setattr(ob.Period, "sample", boom)
    monkeypatch.setattr(ob.Alpha, "sample", boom)
    scene = Scene(filament=Filament(links=8), effects=Effects(dimension=2),
                  run=Run(t_max=20.0, window=10.0, steady=None), observe=Observe(quantities=("Rc_mid",)))
    res = simulate(scene)
    assert res.period is None and res.alpha is None and res.Rc_mid is not None
    assert res.final_state.shape == (8, 2)  # no third coordinate


def test_a_bead_at_the_wall_singularity_is_an_error():
    scene = Scene(filament=Filament(links=8), effects=Effects(dimension=2, wall=WallSpec()),
                  run=Run(t_max=20.0, window=10.0, steady=None), observe=Observe(quantities=("Rc_mid",)))
    into_wall = np.stack([-np.arange(1.0, 9.0), np.zeros(8)], axis=1)  # straight along -x
    with pytest.raises(SolverError, match="wall_contact") as info:
        simulate(scene, initial=into_wall)
    assert info.value.result.status.code == "wall_contact"


def test_a_short_chain_comes_to_rest_and_reports_no_period_not_nan():
    # L' = 4 / 2.154 = 1.86, below the critical length (~3): the straight chain is stable
    scene = Scene(filament=Filament(links=4), effects=Effects(dimension=2),
                  run=Run(t_max=200.0, window=20.0, steady=Steady(rtol=1e-6)))
    res = simulate(scene)
    assert res.status.code == "no_oscillation" and res.period == np.inf and res.Rc_mid == np.inf


def test_not_steady_within_t_max_raises_with_the_result():
    scene = paper_scene(links=16, dimension=2).with_(run=Run(t_max=40.0, window=20.0, steady=Steady(rtol=1e-12)))
    with pytest.raises(SolverError, match="max_time") as info:
        simulate(scene)
    assert info.value.result.t_end == pytest.approx(40.0) and len(info.value.result.windows) == 2


def test_a_window_too_short_for_three_periods_is_reported_not_called_rest():
    scene = Scene(filament=Filament(links=12), effects=Effects(dimension=2),
                  run=Run(t_max=120.0, window=40.0, steady=None))  # 40 < 3 periods (~60)
    with pytest.raises(SolverError, match="period_unresolved"):
        simulate(scene)


def test_a_non_finite_state_is_reported_as_diverged_never_returned_as_nan(monkeypatch):
    from wavefamily.chain import integrators

    def nan_step(self, state):
        return dict(state, r=np.full_like(state["r"], np.nan))

    monkeypatch.setattr(integrators.SBDF2, "step", nan_step)
    with pytest.raises(SolverError, match="diverged") as info:
        simulate(paper_scene(links=8, dimension=2))
    res = info.value.result
    assert res.status.code == "diverged" and res.Rc_mid is None and res.period is None  # no NaN values


def test_an_initial_state_of_the_wrong_shape_is_rejected():
    with pytest.raises(ValueError, match=r"initial must be an array of shape \(8, 2\), got '<array of shape \(8, 3\)>'"):
        simulate(paper_scene(links=8, dimension=2), initial=np.zeros((8, 3)))


@pytest.mark.parametrize("N", [2, 3, 5, 17])
def test_banded_stiffness_equals_the_dense_second_difference_form(N):
    # K = (C / b^3) D^T D with D the (N-1) x (N+1) second-difference matrix over beads 0..N and the
    # tether's column dropped, built densely here (the model stores three diagonals only)
    b, C = 0.7, 20.0
    D = np.zeros((N - 1, N + 1))
    for j in range(N - 1):
        D[j, j:j + 3] = (1.0, -2.0, 1.0)
    K = (C / b**3) * (D[:, 1:].T @ D[:, 1:])
    B = cm.Bending.build(N, b, C)
    np.testing.assert_allclose(B.K, K, rtol=1e-15, atol=1e-12)  # same sums of small integers times C/b^3
    r = np.random.default_rng(1).standard_normal((N, 3))
    np.testing.assert_allclose(B.matvec(r), K @ r, rtol=1e-13, atol=1e-11)
