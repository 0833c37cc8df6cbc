"""Shooting on the bead chain: equilibria (straight chain), relative equilibria (rotation about the
tether), periodic orbits (wall), each against a long simulation of the same scene and step.

The long simulation (wavefamily.simulate) measures the period from zero crossings of the middle
tangent (wavefamily.chain.observables); shooting finds the fixed point of M integrator steps by
Newton-Krylov: the two share the integrator and nothing else.
"""

import math

import numpy as np
import pytest

from wavefamily._validate import ValidationError
from wavefamily.chain import simulate
from wavefamily.chain.simulate import model_of
from wavefamily.errors import SolverError
from wavefamily.orbits import ChainSystem, OrbitKind, OrbitOptions, OrbitStatus, Stability, periodic_orbit
from wavefamily.scene import paper_scene


def _straight(N, d, b=1.0):
    r = np.zeros((N, d))
    r[:, -1] = b * np.arange(1, N + 1)
    return r


def _velocity_jacobian_growth(scene, r, eps=1e-7):
    """Largest real part of the eigenvalues of d v / d r at r (dense central differences of the
    continuous-time velocity field, not of the integrator the orbit code shoots with)."""
    m = model_of(scene)
    n = r.size
    J = np.empty((n, n))
    for j in range(n):
        e = np.zeros(n)
        e[j] = eps
        J[:, j] = (m.velocity(r + e.reshape(r.shape)) - m.velocity(r - e.reshape(r.shape))).ravel() / (2 * eps)
    return float(np.max(np.linalg.eigvals(J).real))


@pytest.mark.parametrize("N", [6, 12])
def test_straight_chain_is_recognised_as_an_equilibrium_with_the_right_stability(N):
    # planar chain, flow h = 0.3, IMEX Euler (state r, lam: n = 3N), shooting time 1 (50 steps): cheap
    scene = paper_scene(N, h=0.3, dimension=2)
    orbit = periodic_orbit(scene, start=_straight(N, 2), period=1.0, integrator="imex_euler")
    assert orbit.status is OrbitStatus.EQUILIBRIUM and orbit.kind is OrbitKind.EQUILIBRIUM
    assert math.isinf(orbit.period) and math.isinf(orbit.P)
    assert np.max(np.abs(orbit.state - _straight(N, 2))) <= 1e-10  # it is the straight chain
    # the verdict agrees with the sign of the largest growth rate of the continuous linearisation
    sigma = _velocity_jacobian_growth(scene, _straight(N, 2))
    assert (orbit.stability is Stability.STABLE) == (sigma < 0)
    assert (orbit.stability is Stability.UNSTABLE) == (sigma > 0)
    # L' = 6/2.154 = 2.8 is below the critical length, L' = 5.6 above it
    assert orbit.stability is (Stability.STABLE if N == 6 else Stability.UNSTABLE)


def test_chain_system_packs_the_whole_integrator_state_and_rotates_equivariantly(rng):
    scene = paper_scene(8, h=0.4)  # 3-D with flow: SO(2) about k
    system = ChainSystem(scene, steps=10)
    assert system.group_dim == 1 and system.n == 2 * 8 * 3 + 2 * 8
    r = _straight(8, 3) + 0.05 * rng.standard_normal((8, 3))
    x = system.start_vector(r, 0.02)
    assert np.array_equal(system.pack(system.unpack(x)), x)
    # the flow map commutes with rotation about k (to rounding), the generator is its derivative
    th = 0.7
    lhs = system.flow(system.rotate(x, [th]), 0.2)
    rhs = system.rotate(system.flow(x, 0.2), [th])
    assert np.max(np.abs(lhs - rhs)) <= 1e-11 * np.max(np.abs(rhs))
    g = system.generators(x)[0]
    fd = (system.rotate(x, [1e-6]) - system.rotate(x, [-1e-6])) / 2e-6
    assert np.max(np.abs(g - fd)) <= 1e-8 * np.max(np.abs(x))
    assert ChainSystem(paper_scene(8, h=0.4, wall=True), 10).group_dim == 0  # the wall breaks it
    assert ChainSystem(paper_scene(8), 10).group_dim == 3  # no flow: SO(3) about the tether
    assert ChainSystem(paper_scene(8, dimension=2), 10).group_dim == 1  # planar, no flow: SO(2)


def test_chain_validation():
    scene = paper_scene(8, h=0.3, wall=True)
    with pytest.raises(ValidationError, match="start"):
        periodic_orbit(scene, start=np.zeros((7, 3)))
    with pytest.raises(ValidationError, match="kind"):
        periodic_orbit(scene, start=_straight(8, 3) + 0.01, period=20.0, kind="relative_equilibrium")
    with pytest.raises(ValidationError, match="kind"):
        periodic_orbit(scene, kind="limit_cycle")
    with pytest.raises(ValidationError, match="scene"):
        periodic_orbit("paper")


# ---- against long simulations (minutes on a loaded machine) -----------------------------------

def _check_against_simulation(scene, expect_kind):
    sim = simulate(scene)  # SBDF2, dt = 0.02, steady to rtol 1e-4 over 100-time-unit windows
    orbit = periodic_orbit(scene, start=sim.final_state, period=sim.period / sim.omega0)
    assert orbit.kind is expect_kind and orbit.status is OrbitStatus.CONVERGED
    assert orbit.residual <= 1e-9  # the default tolerance
    assert orbit.trivial_error <= 1e-6
    # the period: within 3 of the simulation's stated errors (its P_err is the standard error of the
    # crossing spacings plus the interpolation bound, plus the change between its last two windows)
    assert abs(orbit.P - sim.period) <= 3 * sim.period_err, (orbit.P, sim.period, sim.period_err)
    return sim, orbit


@pytest.mark.slow
def test_rotating_state_h0_is_a_stable_relative_equilibrium_of_so3():
    sim, orbit = _check_against_simulation(paper_scene(16), OrbitKind.RELATIVE_EQUILIBRIUM)
    # SO(3): trivial multipliers 1 and exp(+-i |theta|) (the two tilts of the rotation plane)
    assert len(orbit.trivial_multipliers) == 3
    assert orbit.stability is Stability.STABLE  # the simulation reached it from a straight start


@pytest.mark.slow
def test_helical_state_is_a_relative_equilibrium_about_k():
    sim, orbit = _check_against_simulation(paper_scene(16, h=0.5), OrbitKind.RELATIVE_EQUILIBRIUM)
    assert len(orbit.trivial_multipliers) == 1 and orbit.stability is Stability.STABLE
    assert orbit.rotation_rate is not None and orbit.rotation_rate != 0.0


@pytest.mark.slow
def test_wall_state_is_a_periodic_orbit():
    sim, orbit = _check_against_simulation(paper_scene(16, h=0.3, wall=True), OrbitKind.PERIODIC)
    assert orbit.stability is Stability.STABLE and orbit.rotation_rate is None


@pytest.mark.slow
def test_short_chain_without_start_is_an_equilibrium():
    orbit = periodic_orbit(paper_scene(6, h=0.3))  # the transient run comes to rest
    assert orbit.status is OrbitStatus.EQUILIBRIUM and orbit.stability is Stability.STABLE
    assert orbit.info["simulation"]["status"] == "no_oscillation"
