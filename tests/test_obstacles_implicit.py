"""The linearly implicit obstacle repulsion (issue 11, dense fields): its stiffness blocks against a
finite-difference Jacobian, its order near a post against an independent RK4 reference, and the
dense lattice that the explicit treatment cannot integrate at dt = 0.05."""

import math

import numpy as np
import pytest

from wavefamily.chain.obstacles import (ContactCheckedStepper, ImplicitObstacleSBDF2, ObstacleSet, obstacle_integrator,
                                        obstacle_model, obstacle_term)
from wavefamily.chain.simulate import initial_state
from wavefamily.scene import Obstacle, ObstacleField, Repulsion, paper_scene


def _fd_jacobian_block(T, r, j):
    """dF_j/dr_j by central differences (step 1e-6: truncation ~1e-12 against the O(1) stiffness)."""
    d = r.shape[1]
    J = np.zeros((d, d))
    for a in range(d):
        rp, rm = r.copy(), r.copy()
        rp[j, a] += 1e-6
        rm[j, a] -= 1e-6
        J[:, a] = (T.force_brute(rp)[j] - T.force_brute(rm)[j]) / 2e-6
    return J


@pytest.mark.parametrize("dim", [2, 3])
def test_normal_stiffness_is_the_normal_part_of_the_jacobian(dim):
    # dF/dr = f'(s) n n^T + (f/D)(I - n n^T) for one obstacle; the implicit part S is -f' n n^T, so
    # J + S must equal the tangential part (f/D)(I - n n^T), computed here from the geometry alone
    # (f from the law, D and n from the bead's position).  Tolerance 1e-6 relative: the central
    # difference's truncation and rounding at step 1e-6.
    rep = Repulsion(strength=1.3, range=0.8, exponent=3.0)
    if dim == 2:
        obs = (Obstacle("disc", (0.0, 0.0), 1.0),)
        beads = np.array([[1.3, 0.4], [-0.2, 1.5], [0.9, -0.9]])
        cen = lambda p: p  # noqa: E731 - offset from the centre
    else:
        obs = (Obstacle("cylinder", (0.0, 0.0, 0.0), 1.0, axis="y"),)
        beads = np.array([[1.3, 2.0, 0.4], [-0.2, -5.0, 1.5], [0.9, 0.3, -0.9]])
        cen = lambda p: p * np.array([1.0, 0.0, 1.0])  # noqa: E731 - normal to the y axis
    T = ObstacleSet(obs, rep, dim)
    rows, S = T.normal_stiffness(beads)
    assert rows.tolist() == [0, 1, 2]
    for j in range(3):
        off = cen(beads[j])
        D = np.linalg.norm(off)
        n = off / D
        s = D - 1.0
        f = rep.strength * (rep.range / s - 1.0) ** rep.exponent
        P = np.eye(dim) - np.outer(n, n)
        if dim == 3:
            P[1, 1] = 0.0  # nothing along the axis
            P[1, :] = P[:, 1] = 0.0
        J = _fd_jacobian_block(T, beads, j)
        assert np.allclose(J + S[j], f / D * P, rtol=1e-6, atol=1e-6 * np.abs(S[j]).max())
        assert np.all(np.linalg.eigvalsh(S[j]) >= -1e-12)  # positive semi-definite


def _near_post(strength=0.1):
    # an 8-link chain that buckles, rotates about its tether and runs into a post on its swept
    # circle (centre (4, 4), radius 1.5) between t = 21.5 and 24; a repulsion of strength 0.1 lets
    # it press to a gap of 0.13 there, where the explicit rate -f'/w ~ 2 A y / s^2 ~ 80 makes the
    # extrapolated repulsion unstable at dt = 0.05 (dt * rate ~ 4)
    sc = paper_scene(8, 0.0, dimension=2).with_(obstacles=(Obstacle("disc", (4.0, 4.0), 1.5),),
                                                obstacle_field=ObstacleField(repulsion=Repulsion(strength=strength)))
    T = obstacle_term(sc)
    m = obstacle_model(sc, term=T)
    st = ContactCheckedStepper("sbdf2", m, 0.05, T)
    s = st.start(initial_state(sc))
    for _ in range(400):  # to t = 20, before the contact
        s = st.step(s)
    assert st.n_reduced == 0 and T.min_gap(s["r"])[0] > 1.0  # not yet in range
    return T, m, s["r"]


def _run(name, T, m, r, dt, t_end, treatment="implicit"):
    st = ContactCheckedStepper(name, m, dt, T, treatment=treatment)
    s = st.start(r)
    gap = math.inf
    for _ in range(int(round(t_end / dt))):
        s = st.step(s)
        gap = min(gap, T.min_gap(s["r"])[0])
    return s["r"], st, gap


@pytest.mark.slow
def test_implicit_repulsion_near_a_post_against_rk4():
    # Through the contact (t = 20 .. 24) at dt = 0.05 and 0.025: the implicit treatment needs no
    # reduced step, its error against RK4 at dt = 0.004 (explicit repulsion: another integrator,
    # another treatment; its own error 8e-8, measured against dt = 0.002) falls by 2^(2 +- 0.35)
    # per halving (measured 1.97), and it gets the closest approach right to 2% (measured 0.1298
    # against 0.1285, 1.1%).
    T, m, r = _near_post()
    t_end = 4.0
    ref, _, gap_ref = _run("rk4", T, m, r, 0.004, t_end)
    assert 0.1 < gap_ref < 0.2
    err = []
    for dt in (0.05, 0.025):
        x, st, gap = _run("sbdf2", T, m, r, dt, t_end)
        assert st.n_reduced_total == 0 and st.inner.n_implicit > 0
        assert isinstance(st.inner, ImplicitObstacleSBDF2)
        err.append(np.abs(x - ref).max())
        if dt == 0.05:
            assert abs(gap / gap_ref - 1.0) < 0.02, (gap, gap_ref)
    slope = math.log2(err[0] / err[1])
    assert abs(slope - 2.0) < 0.35, (err, slope)


def test_explicit_repulsion_reduces_where_implicit_does_not():
    # A softer post (strength 0.03: closest approach 0.074, where 2 A y / s^2 ~ 140 per unit drag):
    # at dt = 0.05 the explicit SBDF2 must refuse steps (measured 3) and still overshoots to a third
    # of the gap (measured 0.020); the implicit one refuses none and stays within 5% of its own
    # dt = 0.02 approach (0.0742, measured in the development run; here: 0.0753).
    T, m, r = _near_post(0.03)
    _, st_e, gap_e = _run("sbdf2", T, m, r, 0.05, 4.0, treatment="explicit")
    _, st_i, gap_i = _run("sbdf2", T, m, r, 0.05, 4.0)
    assert st_e.n_reduced_total > 0 and st_i.n_reduced_total == 0
    assert abs(gap_i / 0.0742 - 1.0) < 0.05 and gap_e < 0.5 * gap_i, (gap_e, gap_i)


@pytest.mark.slow
def test_implicit_repulsion_order_near_a_post():
    # The same window at dt = 0.05, 0.025, 0.0125 against RK4 at dt = 0.002: observed order of the
    # implicit SBDF2 within 0.35 of 2 at both halvings (measured 1.97, 2.06; errors 2.6e-3, 6.7e-4,
    # 1.6e-4), IMEX Euler's within 0.35 of 1 (measured 0.96, 0.98 at dt = 0.0125 .. 0.003125).
    T, m, r = _near_post()
    t_end = 4.0
    ref, _, _ = _run("rk4", T, m, r, 0.002, t_end)
    for name, order, dts in (("sbdf2", 2, (0.05, 0.025, 0.0125)), ("imex_euler", 1, (0.0125, 0.00625, 0.003125))):
        err = []
        for dt in dts:
            x, st, _ = _run(name, T, m, r, dt, t_end)
            assert st.n_reduced_total == 0
            err.append(np.abs(x - ref).max())
        slopes = [math.log2(err[i] / err[i + 1]) for i in range(2)]
        assert all(abs(s - order) < 0.35 for s in slopes), (name, err, slopes)


def test_treatment_choice_and_rk4_stays_explicit():
    sc = paper_scene(8, 0.0, dimension=2).with_(obstacles=(Obstacle("disc", (4.0, 4.0), 1.5),))
    T = obstacle_term(sc)
    m = obstacle_model(sc, term=T)
    assert type(obstacle_integrator("rk4", m, 0.005, T)).__name__ == "RK4"
    assert type(obstacle_integrator("sbdf2", m, 0.05, T, "explicit")).__name__ == "SBDF2"
    from wavefamily._validate import ValidationError
    with pytest.raises(ValidationError, match="treatment"):
        obstacle_integrator("sbdf2", m, 0.05, T, "semi")
    # the drop-in for INTEGRATORS[name](model, dt): implicit repulsion for a model with obstacles,
    # the plain integrator (same class as before) for one without
    from wavefamily.chain.obstacles import integrator_for
    from wavefamily.chain.simulate import model_of
    assert type(integrator_for(m, "sbdf2", 0.05)).__name__ == "ImplicitObstacleSBDF2"
    assert type(integrator_for(model_of(paper_scene(8, 0.0, dimension=2)), "sbdf2", 0.05)).__name__ == "SBDF2"


@pytest.mark.slow
def test_dense_square_lattice_runs_implicit_not_explicit():
    # The 64-link filament among square posts a = 6 (the study's densest lattice) at dt = 0.05:
    # the explicit repulsion fails within 10 time units (projection fails even at dt / 64, gap
    # 0.017: measured), the implicit one runs 100 time units with every bead outside every core
    # (the 4 reduced steps are the violent buckling of the straight start, which the obstacle-free
    # chain also needs: simulate's substeps).
    from wavefamily.dynamics.lyapunov import start_vector
    from wavefamily.dynamics.obstacle_study import scene_for
    from wavefamily.chain.obstacles import ObstacleChainSystem
    from wavefamily.orbits.core import FlowFailed

    sc = scene_for("square", 6.0, dt=0.05)
    out = {}
    for treatment in ("explicit", "implicit"):
        s = ObstacleChainSystem(sc, 20, treatment=treatment)
        x = start_vector(s, sc, initial_state(sc))
        try:
            for i in range(100):
                x = s.flow(x, 1.0)
                assert s.obstacle_set.min_gap(s.physical(x))[0] > 0.0
            out[treatment] = ("ok", i + 1, s.n_reduced)
        except FlowFailed:
            out[treatment] = ("failed", i, s.n_reduced)
    assert out["explicit"][0] == "failed" and out["explicit"][1] < 10
    assert out["implicit"][0] == "ok" and out["implicit"][2] <= 8, out
