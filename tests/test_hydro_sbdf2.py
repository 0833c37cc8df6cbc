"""The second-order dense-mobility step (wavefamily.hydro.implicit.HydroSBDF2).

References: the package's local-drag SBDF2 (wavefamily.chain.integrators.SBDF2, banded, a different
implementation of the same scheme) for the drag="local" path; a fine-step run for the order (slow
test) and, in the default run, the order from three step sizes' successive differences; the
eigenvalues of the two-step recurrence for the stability claim."""
import numpy as np
import pytest

import wavefamily as wf
from wavefamily.chain.integrators import SBDF2
from wavefamily.chain.simulate import initial_state, model_of
from wavefamily.hydro.implicit import HydroSBDF2


def _run(integ, r0, n):
    s = integ.start(r0)
    for _ in range(n):
        s = integ.step(s)
    return s


def test_local_drag_is_the_chain_sbdf2():
    # with M = W^-1 the scheme is the package's SBDF2 (same extrapolations of force, tension, links, the
    # same Euler start); measured 1e-14 of the chain's extent after 100 steps; bound: 1e-11 (rounding of
    # dense against banded solves, 100 steps)
    sc = wf.paper_scene(links=12, dimension=3, wall=True, h=0.3)
    m = model_of(sc)
    r0 = initial_state(sc)
    ref = _run(SBDF2(m, 0.01), r0, 100)["r"]
    got = _run(HydroSBDF2(m, 0.01, drag="local"), r0, 100)["r"]
    assert np.abs(got - ref).max() <= 1e-11 * np.abs(ref).max()


def test_rpy_second_order_from_successive_differences():
    # planar N = 8, RPY, t = 1 from the straight start: the order p = log2(|r(dt)-r(dt/2)| / |r(dt/2)-r(dt/4)|)
    # (no reference needed); measured 1.97 here (the slow test finds 1.97 / 1.96 against a dt/16 run);
    # a first-order scheme gives 1, so [1.8, 2.2] separates them with room for the O(dt^3) remainder
    sc = wf.paper_scene(links=8, dimension=2)
    m = model_of(sc)
    r0 = initial_state(sc)
    rs = [_run(HydroSBDF2(m, dt, drag="rpy"), r0, int(round(1.0 / dt)))["r"] for dt in (0.025, 0.0125, 0.00625)]
    p = np.log2(np.abs(rs[0] - rs[1]).max() / np.abs(rs[1] - rs[2]).max())
    assert 1.8 <= p <= 2.2
    assert m.link_error(rs[2]) <= 1e-10


@pytest.mark.slow
@pytest.mark.parametrize("dim,wall", [(2, False), (3, True)])
def test_rpy_second_order_against_fine_reference(dim, wall):
    # errors at t = 1 against a dt = 0.1/128 run: measured orders 1.97, 1.96 (planar) and 1.85, 1.87
    # (3-D above the wall, h = 0.3: the wall correction clamps heights at a, not smooth there); an
    # order-1 scheme gives 1.0 (HydroEuler: 0.6-0.9 here): the bound 1.75 separates them
    sc = wf.paper_scene(links=8, dimension=dim, wall=wall, h=0.3 if wall else 0.0)
    m = model_of(sc)
    r0 = initial_state(sc)
    ref = _run(HydroSBDF2(m, 0.1 / 128, drag="rpy"), r0, 1280)["r"]
    errs = [np.abs(_run(HydroSBDF2(m, dt, drag="rpy"), r0, int(round(1 / dt)))["r"] - ref).max()
            for dt in (0.1 / 4, 0.1 / 8, 0.1 / 16)]
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(orders >= 1.75) and np.all(orders <= 2.3)


def test_bdf2_recurrence_unconditionally_stable():
    # the two-step recurrence of the stiff part, r_{n+1} = (3 I + 2 dt A)^-1 (4 r_n - r_{n-1}), A = M K with M
    # the RPY mobility (wall) of a random chain: spectral radius of its companion matrix <= 1 at dt = 10
    # (1000x the RK4 limit); K's null modes give the root 1 exactly, hence 1 + 1e-9
    sc = wf.paper_scene(links=12, dimension=3, wall=True)
    m = model_of(sc)
    H = HydroSBDF2(m, 10.0, drag="rpy")
    rng = np.random.default_rng(0)
    n = 36
    for _ in range(3):
        t = rng.standard_normal((12, 3))
        t[:, 0] = np.abs(t[:, 0])
        r = np.cumsum(t / np.linalg.norm(t, axis=1, keepdims=True), axis=0)
        B = np.linalg.inv(3 * np.eye(n) + 2 * H.dt * H.mobility(r) @ H._K)
        C = np.block([[4 * B, -B], [np.eye(n), np.zeros((n, n))]])
        assert np.abs(np.linalg.eigvals(C)).max() <= 1 + 1e-9


def test_simulate_hydro_method_choice():
    # simulate_hydro names its step: an unknown method is refused naming the parameter; "sbdf2" runs
    # (budget: a window that cannot close before 0.2 s of wall time ends with status "budget")
    from wavefamily._validate import ValidationError
    from wavefamily.errors import SolverError
    from wavefamily.hydro.filament import simulate_hydro

    sc = wf.paper_scene(links=8, dimension=2)
    with pytest.raises(ValidationError, match="method"):
        simulate_hydro(sc, method="rk4")
    with pytest.raises(SolverError) as exc:
        simulate_hydro(sc, drag="rpy", dt=0.05, t_max=1e6, window=4e5, max_seconds=0.2, method="sbdf2")
    assert exc.value.result.status == "budget" and exc.value.result.method == "sbdf2"


def _dense_reference_step(H, state):
    """HydroEuler's step as it was written before the sparse products (dense M from rpy_blocks, dense
    M @ K and M @ G^T), kept here as the reference of the faster step: same scheme, other code path."""
    import math

    import scipy.linalg as sla

    from wavefamily.hydro.filament import _embed
    from wavefamily.hydro.rpy import rpy_blocks

    r, lam = state["r"], state["lam"]
    n, d = r.shape
    x = _embed(H.world(r))
    B = rpy_blocks(x, x, H.a, wall=H.wall, normal=0, self_pairs=np.eye(n, dtype=bool))[:, :, H._cols][:, :, :, H._cols]
    M = B.transpose(0, 2, 1, 3).reshape(n * d, n * d) / (6.0 * math.pi * H.eta * H.a)
    Gt = H._tension_columns(H.links(r))
    rhs = r.ravel() + H.dt * (M @ (H.forces(r).ravel() + Gt @ lam))
    rhs.reshape(n, d)[:, -1] += H.dt * H._v_s
    r_star = sla.solve(np.eye(n * d) + H.dt * (M @ H._K), rhs).reshape(n, d)
    rr, mu = H._project(r_star, (H.dt * (M @ Gt)).reshape(n, d, n), 20, 1e-12)
    return {"r": rr, "lam": lam + mu}


@pytest.mark.parametrize("dim, wall", [(2, False), (3, False), (3, True)])
def test_sparse_product_step_is_the_dense_step(dim, wall):
    # the dense step's M K and M G^T as sparse-dense products and the free-space mobility written straight
    # into the bead-major matrix (HydroEuler._dense_operators, rpy.free_mobility_matrix, and above the wall
    # rpy.wall_mobility_matrix) against the dense
    # formulas written out above, 3 filaments (touching at spacing 3 b), 20 steps of dt = 0.02: measured
    # 3e-14 of the extent (positions) and 1e-12 (multipliers) -- rounding of reordered sums; bound 1e-11
    from wavefamily.chain.forest import straight_state
    from wavefamily.hydro.filament import HydroEuler

    m = model_of(wf.paper_scene(links=10, dimension=dim, h=0.0 if dim == 2 else 0.3, wall=wall))
    if dim == 2:
        anc, u = np.array([[0.0, 0], [3.0, 0], [6.0, 0]]), [0.0, 1.0]
    else:
        anc, u = np.array([[0.0, 0, 0], [0.0, 3.0, 0], [0.0, 0.0, 3.0]]), [0.0, 0.0, 1.0]
        if wall:
            anc = np.array([[0.0, 0, 0], [0.0, 3.0, 0], [0.0, 6.0, 0]])
    H = HydroEuler([m] * 3, 0.02, drag="rpy", anchors=anc)
    s = s_ref = H.start(straight_state([m] * 3, [u] * 3, amplitude=0.1, seed=4))
    for _ in range(20):
        s = H.step(s)
        s_ref = _dense_reference_step(H, s_ref)
    scale = np.abs(s_ref["r"]).max()
    assert np.abs(s["r"] - s_ref["r"]).max() <= 1e-11 * scale
    assert np.abs(s["lam"] - s_ref["lam"]).max() <= 1e-11 * max(1.0, np.abs(s_ref["lam"]).max())
