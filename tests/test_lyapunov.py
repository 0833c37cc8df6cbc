"""wavefamily.lyapunov: Lorenz, a limit cycle, the obstacle-free tethered chain (issue 11).

References
----------
* Lorenz (sigma = 10, rho = 28, beta = 8/3): lambda = (0.9056, 0, -14.5723), J. C. Sprott, *Chaos
  and Time-Series Analysis* (Oxford 2003), table of exponents (computed there over 1e6+ time units),
  and an independent estimate made in this file by a *different method*: the variational equations
  with the analytic Jacobian integrated by RK4 at dt = 0.005 with a QR at every step
  (:func:`_lorenz_variational`), which shares nothing with the finite-difference tangent map of
  the flow map under test.  The sum of the three exponents is exactly the (constant) divergence
  -(sigma + 1 + beta) = -13.6667 (volume contraction), a check that holds at any averaging time.
* Hopf normal form dr/dt = r (mu - r^2), dtheta/dt = 1: the circle r = sqrt(mu) is a limit cycle
  with exponents 0 (along the flow) and -2 mu (radial linearisation), exact.
"""

import math

import numpy as np
import pytest

import wavefamily as wf
from wavefamily._validate import ValidationError
from wavefamily.errors import SolverError
from wavefamily.orbits import ODESystem
from wavefamily.scene import paper_scene

SIGMA, RHO, BETA = 10.0, 28.0, 8.0 / 3.0
LORENZ_LIT = np.array([0.9056, 0.0, -14.5723])  # Sprott (2003)


def lorenz(x):
    return np.array([SIGMA * (x[1] - x[0]), x[0] * (RHO - x[2]) - x[1], x[0] * x[1] - BETA * x[2]])


def hopf(x, mu=1.0):
    q = x[0] ** 2 + x[1] ** 2
    return np.array([x[0] * (mu - q) - x[1], x[1] * (mu - q) + x[0]])


def _lorenz_variational(T, dt=0.005, t_transient=20.0):
    """Independent estimate: variational equations (analytic Jacobian), RK4, QR every step."""
    def f(y):
        x, Q = y[:3], y[3:].reshape(3, 3)
        J = np.array([[-SIGMA, SIGMA, 0.0], [RHO - x[2], -1.0, -x[0]], [x[1], x[0], -BETA]])
        return np.concatenate([lorenz(x), (J @ Q).ravel()])

    y = np.concatenate([[1.0, 1.0, 1.0], np.eye(3).ravel()])
    s = np.zeros(3)
    n_tr, n = int(t_transient / dt), int(T / dt)
    for i in range(n_tr + n):
        k1 = f(y)
        k2 = f(y + 0.5 * dt * k1)
        k3 = f(y + 0.5 * dt * k2)
        k4 = f(y + dt * k3)
        y = y + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        Q, R = np.linalg.qr(y[3:].reshape(3, 3))
        y[3:] = Q.ravel()
        if i >= n_tr:
            s += np.log(np.abs(np.diag(R)))
    return s / (n * dt)


def test_lorenz_short_run_sum_and_error_bars():
    # 40 time units (~1 s): the sum is the exact divergence -(sigma + 1 + beta) up to the RK4 step
    # error (dt = 0.01) and the forward-difference error (fd_eps 1e-7): 1e-3 is ~100x both; each
    # exponent is within 4 of its standard errors of the literature value (a normal deviate beyond
    # 4 sigma has probability 6e-5), and the error bars are small enough to mean something.
    r = wf.lyapunov(ODESystem(lorenz, 3, steps=10), 3, t_transient=10.0, t_max=40.0, tau=0.1,
                    start=[1.0, 1.0, 1.0], vectorized=True)
    assert r.ok and r.exponents.shape == (3,) and r.running.shape == (400, 3)
    assert abs(r.exponents.sum() + (SIGMA + 1 + BETA)) < 1e-3
    assert np.all(np.abs(r.exponents - LORENZ_LIT) <= 4 * r.errors + 1e-3)
    assert r.errors[0] < 0.3 and r.errors[1] < 0.3  # measured 0.17 and 0.1 (finite-time scatter over 4-unit blocks)
    assert 2.0 < r.kaplan_yorke() < 2.1  # Lorenz attractor's D_KY = 2.062 (Sprott 2003)


def test_lorenz_unvectorized_matches_vectorized():
    # The same flow map column by column: the estimate differs only by rounding (1e-9).
    kw = dict(t_transient=1.0, t_max=2.0, tau=0.1, start=[1.0, 1.0, 1.0])
    a = wf.lyapunov(ODESystem(lorenz, 3, steps=10), 2, vectorized=True, **kw)
    b = wf.lyapunov(ODESystem(lorenz, 3, steps=10), 2, vectorized=False, **kw)
    assert np.allclose(a.exponents, b.exponents, atol=1e-6)


@pytest.mark.slow
def test_lorenz_to_one_percent_and_independent_method():
    # 1000 time units: 1% of the literature values (|lambda_2| < 1% of lambda_1), and agreement
    # with the variational-equation estimate over 400 time units within 4 combined standard errors
    # (the independent run's own scatter is estimated as that of ours scaled by sqrt(1000/400)).
    r = wf.lyapunov(ODESystem(lorenz, 3, steps=10), 3, t_transient=20.0, t_max=1000.0, tau=0.1,
                    start=[1.0, 1.0, 1.0], vectorized=True, n_blocks=20)
    assert abs(r.exponents[0] / LORENZ_LIT[0] - 1) < 0.01
    assert abs(r.exponents[1]) < 0.01 * LORENZ_LIT[0]
    assert abs(r.exponents[2] / LORENZ_LIT[2] - 1) < 0.01
    ind = _lorenz_variational(400.0)
    sig = r.errors * math.sqrt(1 + 1000.0 / 400.0)
    assert np.all(np.abs(r.exponents - ind) <= 4 * sig + 2e-3)


def test_limit_cycle_hopf():
    # Exact exponents (0, -2 mu); the neutral one is zero within max(3 sigma, 1e-6): along the flow
    # the growth is bounded, so the estimate is O(FD noise / t) and its block scatter is alike.
    r = wf.lyapunov(ODESystem(hopf, 2, steps=10), 2, t_transient=10.0, t_max=100.0, tau=0.5,
                    start=[0.5, 0.0], vectorized=True)
    assert abs(r.exponents[0]) <= max(3 * r.errors[0], 1e-6)
    assert abs(r.exponents[1] + 2.0) < 1e-5  # RK4 at dt = 0.05 and FD: errors ~1e-7 (measured)


def test_validation_and_budget():
    s = ODESystem(lorenz, 3, steps=10)
    with pytest.raises(ValidationError, match="tau"):
        wf.lyapunov(s, 1, t_transient=0, t_max=1.0, start=[1, 1, 1])
    with pytest.raises(ValidationError, match="k"):
        wf.lyapunov(s, 4, t_transient=0, t_max=1.0, tau=0.1, start=[1, 1, 1])
    with pytest.raises(ValidationError, match="t_max"):
        wf.lyapunov(s, 1, t_transient=0, t_max=0.5, tau=0.1, start=[1, 1, 1])  # < n_blocks intervals
    with pytest.raises(ValidationError, match="start"):
        wf.lyapunov(s, 1, t_transient=0, t_max=1.0, tau=0.1, start=[1, 1])
    with pytest.raises(ValidationError):
        wf.lyapunov("lorenz", 1, t_transient=0, t_max=1.0, tau=0.1)
    with pytest.raises(SolverError) as exc:
        wf.lyapunov(s, 2, t_transient=0, t_max=100.0, tau=0.1, start=[1, 1, 1], max_flow_maps=50)
    res = exc.value.result
    assert res.status.code == "budget" and res.flow_maps <= 50 and res.t_measured < 100.0
    res = wf.lyapunov(s, 2, t_transient=0, t_max=100.0, tau=0.1, start=[1, 1, 1], max_flow_maps=50,
                      raise_on_failure=False)
    assert not res.ok and res.running.shape[0] == round(res.t_measured / 0.1)


def test_tethered_chain_2d_small():
    # 8-link planar chain at h = 0 (L' = 3.7 > L_c ~ 3: it rotates rigidly about the tether, a
    # relative equilibrium): exponent 1 is the rotation = time translation, zero within its error
    # bar (+ 1e-4 for the O(1/t) remainder); exponent 2 is negative by more than 4 sigma.
    # (dt = 0.05: SBDF2 is implicit in bending, and the exponents' step error is far below the
    # tolerances here; it keeps the test at ~2 s)
    sc = paper_scene(8, 0.0, dimension=2).with_(**{"run.dt": 0.05})
    r = wf.lyapunov(sc, 2, t_transient=100.0, t_max=40.0, n_blocks=5)
    assert r.info["integrator"] == "sbdf2" and r.omega0 == pytest.approx(2.0 / 10 ** (1 / 3))
    assert abs(r.exponents[0]) <= 3 * r.errors[0] + 1e-4
    assert r.exponents[1] < -4 * r.errors[1] and r.exponents[1] < -0.01


@pytest.mark.slow
def test_tethered_chain_16_links_2d_and_3d():
    # 16 links at h = 0: in 2-D one zero exponent (the rigid rotation in the plane is the time
    # translation), the next negative; in 3-D three zeros (rotation about the axis and the two
    # tilts of the axis: SO(3)) and then negative.  Measured: 2-D (-5e-6 +- 5e-6, -0.389, ...),
    # 3-D (1e-4, -1.7e-3, 1.6e-3 +- 2e-3, -0.389).
    for d, zeros in ((2, 1), (3, 3)):
        r = wf.lyapunov(paper_scene(16, 0.0, dimension=d), zeros + 1, t_transient=300.0, t_max=200.0)
        for i in range(zeros):
            assert abs(r.exponents[i]) <= 3 * r.errors[i] + 1e-3
        assert r.exponents[zeros] < -0.3 and r.exponents[zeros] < -4 * r.errors[zeros]
