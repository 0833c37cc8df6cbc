"""The generic Newton-Krylov shooting core on small systems with known orbits and multipliers.

References are computed independently of the code under test: closed forms (Stuart-Landau),
and scipy's adaptive DOP853 at rtol = atol = 1e-12 with event location (van der Pol period) and
Liouville's formula mu = exp(int_0^T div f dt) for the non-trivial multiplier of a planar cycle,
integrated alongside the orbit (not by shooting, not by the fixed-step RK4 flow map).
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from wavefamily._validate import ValidationError
from wavefamily.errors import SolverError
from wavefamily.orbits import (ODESystem, OrbitKind, OrbitOptions, OrbitStatus, Stability, find_orbit,
                               periodic_orbit, shoot)

# Stuart-Landau: z' = (lam + i om) z - (lam + i gam) |z|^2 z: the circle |z| = 1 with angular
# frequency om - gam, period 2 pi / (om - gam), non-trivial multiplier exp(-2 lam T).
LAM, OM, GAM = 0.7, 2.0, 0.5
T_SL = 2 * math.pi / (OM - GAM)


def sl(x, lam=LAM):
    a, b = x[0], x[1]
    r2 = a * a + b * b
    return np.array([lam * a - OM * b - r2 * (lam * a - GAM * b), OM * a + lam * b - r2 * (GAM * a + lam * b)])


def rot2(x, th):
    c, s = math.cos(th), math.sin(th)
    return np.array([c * x[0] - s * x[1], s * x[0] + c * x[1]])


# 300 RK4 steps per period (h = 0.014): global error ~ h^4 ~ 4e-8 relative; measured below
STEPS = 300


def test_stuart_landau_periodic_orbit_radius_period_multipliers():
    orbit = shoot(ODESystem(sl, 2, steps=STEPS), [1.3, 0.2], 1.1 * T_SL)
    assert orbit.status is OrbitStatus.CONVERGED and orbit.kind is OrbitKind.PERIODIC
    assert orbit.residual <= 1e-9  # the default tolerance
    # RK4 at h = T/300: the period and radius err by O(h^4) ~ 1e-8 (measured 1e-9 .. 1e-8)
    assert abs(orbit.period - T_SL) <= 1e-7 * T_SL
    assert abs(np.linalg.norm(orbit.state) - 1.0) <= 1e-7
    # trivial multiplier 1 to 1e-6 (part of the status) and the radial one exp(-2 lam T)
    assert orbit.trivial_error <= 1e-6
    other = orbit.multipliers[np.argmax(np.abs(orbit.multipliers - 1.0))]
    assert abs(other - math.exp(-2 * LAM * T_SL)) <= 1e-6  # FD + O(h^4) error on a value of 2.8e-3
    assert orbit.stability is Stability.STABLE
    assert orbit.newton_iterations <= 8 and orbit.krylov_iterations >= orbit.newton_iterations


def test_stuart_landau_as_relative_equilibrium_of_its_phase_rotation():
    """The SL circle is a relative equilibrium of z -> e^{i theta} z: Omega = om - gam exactly."""
    gen = lambda x: np.array([-x[1], x[0]])
    system = ODESystem(sl, 2, steps=100, rotation=(rot2, gen))
    T_shoot = 1.0
    orbit = find_orbit(system, [0.8, -0.3], T_shoot)  # auto: symmetric system -> relative equilibrium
    assert orbit.kind is OrbitKind.RELATIVE_EQUILIBRIUM and orbit.ok
    # RK4 at h = 0.01 on the rotation: Omega errs by O(h^4) (measured < 1e-9)
    assert abs(orbit.rotation_rate - (OM - GAM)) <= 1e-7
    assert abs(orbit.period - T_SL) <= 1e-6  # lab period 2 pi / Omega
    assert abs(np.linalg.norm(orbit.state) - 1.0) <= 1e-8
    assert orbit.trivial_error <= 1e-6
    other = orbit.multipliers[np.argmax(np.abs(orbit.multipliers - 1.0))]
    assert abs(other - math.exp(-2 * LAM * T_shoot)) <= 1e-6  # over the shooting time T = 1


def _vdp(mu):
    return lambda x: np.array([x[1], mu * (1 - x[0] ** 2) * x[1] - x[0]])


def _vdp_reference(mu):
    """Period and non-trivial multiplier by DOP853 (rtol = atol = 1e-12): relax onto the cycle,
    then time two upward crossings of x = 0 and integrate div f = mu (1 - x^2) in between."""
    f = _vdp(mu)
    rhs = lambda t, y: np.concatenate([f(y[:2]), [mu * (1 - y[0] ** 2)]])
    ev = lambda t, y: y[0]
    ev.direction = 1.0
    y = solve_ivp(rhs, (0, 60), [2.0, 0.0, 0.0], method="DOP853", rtol=1e-12, atol=1e-12).y[:, -1]
    sol = solve_ivp(rhs, (0, 30), [y[0], y[1], 0.0], method="DOP853", rtol=1e-12, atol=1e-12,
                    events=ev, dense_output=True)
    t0, t1 = sol.t_events[0][:2]
    div = sol.sol(t1)[2] - sol.sol(t0)[2]
    return t1 - t0, math.exp(div), sol.sol(t0)[:2]


def test_van_der_pol_period_and_liouville_multiplier():
    mu = 1.0
    T_ref, m_ref, x_on = _vdp_reference(mu)
    # literature: T(mu = 1) = 6.6632868593231 (our DOP853 reference agrees to 1e-9)
    assert abs(T_ref - 6.6632868593231) <= 1e-9
    orbit = shoot(ODESystem(_vdp(mu), 2, steps=600), x_on + np.array([0.1, -0.05]), 6.5)
    assert orbit.ok
    # RK4, h = T/600 = 0.011: O(h^4) ~ 1e-8 relative on the period
    assert abs(orbit.period - T_ref) <= 1e-7 * T_ref
    assert orbit.trivial_error <= 1e-6
    other = orbit.multipliers[np.argmax(np.abs(orbit.multipliers - 1.0))]
    # Liouville: product of multipliers = exp(int div f); the trivial one is 1.  m_ref ~ 1.5e-3;
    # finite-difference monodromy + RK4 error -> 1e-6 absolute
    assert abs(other - m_ref) <= 1e-6
    assert abs(other.imag) == 0.0


def test_equilibrium_recognised_and_its_multipliers():
    """SL about the centre c: the start at c is an (unstable) equilibrium: multipliers exp((lam +- i om) T)."""
    c = np.array([2.0, -1.0])
    system = ODESystem(lambda x: sl(x - c), 2, steps=200)
    T = 1.0
    orbit = periodic_orbit(system, c + 1e-12, period=T)
    assert orbit.status is OrbitStatus.EQUILIBRIUM and orbit.kind is OrbitKind.EQUILIBRIUM
    assert orbit.ok and math.isinf(orbit.period)
    assert np.allclose(orbit.state, c, atol=1e-10)
    expected = np.exp((LAM + 1j * OM) * T)
    # linearisation at 0 is [[lam, -om], [om, lam]]: multipliers exp((lam +- i om) T), RK4 h = 0.005
    assert np.allclose(np.sort_complex(orbit.multipliers), np.sort_complex([expected, expected.conjugate()]),
                       atol=1e-6)
    assert orbit.stability is Stability.UNSTABLE


def test_no_orbit_ends_with_a_failure_status_not_a_wrong_orbit():
    """A spiral sink has no periodic orbit: shooting collapses onto its equilibrium and says so."""
    c = np.array([1.0, 1.0])
    A = np.array([[-0.1, -1.0], [1.0, -0.1]])
    system = ODESystem(lambda x: A @ (x - c), 2, steps=200)
    with pytest.raises(SolverError) as err:
        shoot(system, c + np.array([1.0, 0.0]), 2 * math.pi)
    res = err.value.result
    assert not res.ok
    assert res.status in (OrbitStatus.COLLAPSED, OrbitStatus.NO_DECREASE, OrbitStatus.MAX_NEWTON)
    assert res.stability is Stability.UNKNOWN and res.multipliers.size == 0


def test_budget_and_validation():
    system = ODESystem(sl, 2, steps=50)
    res = shoot(system, [1.3, 0.2], 1.1 * T_SL, options=OrbitOptions(max_flow_maps=3), raise_on_failure=False)
    assert res.status is OrbitStatus.BUDGET and res.flow_maps == 3
    with pytest.raises(ValidationError, match="T0"):
        shoot(system, [1.0, 0.0], 0.0)
    with pytest.raises(ValidationError, match="x0"):
        shoot(system, [1.0, 0.0, 0.0], 1.0)
    with pytest.raises(ValidationError, match="tol"):
        OrbitOptions(tol=-1.0)
    with pytest.raises(ValidationError, match="kind"):
        shoot(system, [1.0, 0.0], 1.0, kind="relative_equilibrium")  # no symmetry declared


def test_trivial_multiplier_is_part_of_the_status():
    """An under-resolved flow map (RK4 with 20 steps per period) still has a fixed point (residual
    ~1e-14) but no continuous family of them: its 'trivial' multiplier is 1 + 1.7e-4 (measured;
    it falls exponentially with the steps: 2e-5 at 30, 3e-10 at 50): TRIVIAL_MULTIPLIER, not CONVERGED."""
    res = shoot(ODESystem(_vdp(1.0), 2, steps=20), [2.0, 0.0], 6.6, raise_on_failure=False)
    assert res.residual <= 1e-9
    assert res.status is OrbitStatus.TRIVIAL_MULTIPLIER and not res.ok
    assert 1e-6 < res.trivial_error < 1e-2
    good = shoot(ODESystem(_vdp(1.0), 2, steps=50), [2.0, 0.0], 6.6)
    assert good.status is OrbitStatus.CONVERGED and good.trivial_error <= 1e-6
