"""The continuation core's multipliers of a periodic orbit (wavefamily.continuation.orbits): the trivial
multiplier measured as an eigenvalue (issue 10: "the trivial multipliers must come out at 1 to 1e-6:
part of the status"), and the real-multiplier test function across a complex pair becoming real."""

import math

import numpy as np
import pytest

from wavefamily._validate import ValidationError
from wavefamily.continuation.orbits import orbit_multipliers
from wavefamily.continuation.orbits import test_values as tvals
from wavefamily.orbits import ODESystem, OrbitOptions, shoot

LAM, OM, GAM = 0.7, 2.0, 0.5  # Stuart-Landau z' = (lam + i om) z - (lam + i gam) |z|^2 z


def _sl(x):
    r2 = x[0] * x[0] + x[1] * x[1]  # analytic in x (no abs): the complex step below differentiates it
    a, b = LAM * (1 - r2), OM - GAM * r2
    return np.array([a * x[0] - b * x[1], b * x[0] + a * x[1]])


def _rk4(x, T, steps):
    """The RK4 map of ODESystem.flow written again, in complex arithmetic (for the complex step)."""
    h = T / steps
    for _ in range(steps):
        k1 = _sl(x)
        k2 = _sl(x + 0.5 * h * k1)
        k3 = _sl(x + 0.5 * h * k2)
        k4 = _sl(x + h * k3)
        x = x + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
    return x


def test_trivial_multiplier_is_the_eigenvalue_not_the_rayleigh_quotient():
    """Stuart-Landau on a coarse RK4 map (12 steps a period).  The map commutes with the rotations
    (RK4 of an SO(2)-equivariant field is equivariant), so its periodic circle is a continuum of fixed
    points and the trivial multiplier is exactly 1 at any step; but the circle's radius is the map's
    (not 1), where f(x) has a radial part, so the vector field is not the trivial eigenvector and the
    Rayleigh quotient <f, M f> / |f|^2 is not 1.  The undeflated measure must give the eigenvalue."""
    steps = 12
    system = ODESystem(_sl, 2, steps=steps)
    o = shoot(system, [1.02, 0.0], 2 * math.pi / (OM - GAM), options=OrbitOptions(tol=1e-12))
    x, T = np.asarray(o.vector), o.info["T_shoot"]
    opts = OrbitOptions(n_multipliers=1)
    mu, terr, W = orbit_multipliers(system, x, T, opts, vectors=True)
    mu_r, terr_r, _ = orbit_multipliers(system, x, T, opts, trivial="rayleigh")
    # reference monodromy: complex-step derivative of the test's own RK4 (error ~1e-30 per column,
    # no cancellation), eigenvalues by numpy
    Mref = np.column_stack([np.imag(_rk4(x + 1e-30j * e, T, steps)) / 1e-30 for e in np.eye(2)])
    ev = np.linalg.eigvals(Mref)
    j = int(np.argmin(np.abs(ev - 1.0)))
    assert abs(ev[j] - 1.0) <= 1e-10  # the exact 1 of the equivariant map (checks the reference)
    # the core's measure: central differences of the flow map (error ~ fd_eps^2 |M''| ~ 1e-10 .. 1e-8)
    assert terr <= 1e-8
    assert abs(mu[0] - ev[1 - j]) <= 1e-7 and W.shape == (2, 1)
    # the former measure misses the eigenvalue by the radial part of f (measured 1e-3 here): it would
    # call this resolved orbit "trivial_multiplier_off"
    assert terr_r > 1e-5
    assert abs(terr - o.trivial_error) <= 1e-8  # shoot's undeflated check, the same quantity


def test_test_function_mu_plus_sees_a_pair_that_became_real_and_crossed():
    """A complex pair meets the real axis inside the unit circle, splits, one real multiplier crosses
    +1 (the situation of the 64-link wall branch's spurious point at h = 0.034): the real-positive class
    is empty at the first point, so the former test function (min |log|mu|| over that class) was nan
    there and could not change sign; mu_plus = (-1)^(N_+) min |mu - 1| over real-positive and complex
    multipliers changes sign, and is continuous at the collision."""
    before = [0.98 + 0.005j, 0.98 - 0.005j, -0.03]
    after = [1.02, 0.975, -0.03]
    g0, g1 = tvals(before)["mu_plus"], tvals(after)["mu_plus"]
    assert g0 > 0 > g1
    assert abs(g0 - abs(0.98 + 0.005j - 1)) <= 1e-15 and abs(g1 + 0.02) <= 1e-12
    # continuity at the collision: a pair 1e-9 off the real axis against two equal reals
    ga = tvals([0.99 + 1e-9j, 0.99 - 1e-9j])["mu_plus"]
    gb = tvals([0.99, 0.99])["mu_plus"]
    assert abs(ga - gb) <= 1e-8
    # a pair meeting the axis outside the circle (N_+ 0 -> 2): no sign change
    assert tvals([1.05 + 0.01j, 1.05 - 0.01j])["mu_plus"] > 0 and tvals([1.06, 1.04])["mu_plus"] > 0
    # the same for -1 (period doubling)
    assert tvals([-0.98 + 0.005j, -0.98 - 0.005j])["mu_minus"] > 0 > tvals([-1.02, -0.975])["mu_minus"]
    # a torus: a complex pair through the circle
    assert tvals([0.5 + 0.8j, 0.5 - 0.8j])["mu_complex"] > 0 > tvals([0.6 + 0.9j, 0.6 - 0.9j])["mu_complex"]
    assert math.isnan(tvals([-0.5])["mu_plus"]) and math.isnan(tvals([0.5])["mu_complex"])


def test_orbit_multipliers_validates_the_trivial_measure():
    system = ODESystem(_sl, 2, steps=12)
    with pytest.raises(ValidationError):
        orbit_multipliers(system, np.array([1.0, 0.0]), 4.0, OrbitOptions(), trivial="deflated")


def _collision(mu):
    """The unit cycle (T = 2 pi) with a transverse plane p' = A p, A = [[-0.1, 1], [mu - 0.5, -0.1]]:
    exponents -0.1 +- sqrt(mu - 0.5), complex for mu < 0.5, real beyond; the larger reaches 0 at
    mu = 0.51 (multiplier exp(2 pi (-0.1 + sqrt(mu - 0.5))) through +1), 0.01 after the pair became real."""
    def f(x):
        r2 = x[0] ** 2 + x[1] ** 2
        return np.array([x[0] * (1 - r2) - x[1], x[1] * (1 - r2) + x[0], -0.1 * x[2] + x[3],
                         (mu - 0.5) * x[2] - 0.1 * x[3]])
    return ODESystem(f, 4, steps=100)


def test_core_locates_a_real_multiplier_through_one_born_from_a_complex_pair():
    """The core (continue_orbit_branch) from mu = 0.3 (complex pair inside) in steps larger than the
    0.01 between the pair's collision (0.5) and the crossing (0.51): the former test function was nan
    on the complex side and saw nothing; the crossing must be found and located to 1e-5."""
    from wavefamily.continuation.options import ContinuationOptions
    from wavefamily.continuation.orbits import continue_orbit_branch

    o0 = shoot(_collision(0.3), [1.0, 0.0, 0.0, 0.0], 2 * math.pi)
    # the leading 2 multipliers only (the pair): as on the wall branch, no other real positive multiplier
    # is among those monitored (the radial exp(-4 pi) would otherwise keep the real class non-empty)
    br = continue_orbit_branch(_collision, o0, 0.3, 0.0, 0.8, orbit_options=OrbitOptions(n_multipliers=2),
                               options=ContinuationOptions(ds=0.15, ds_max=0.3, max_steps=20))
    (bp,) = br.bifurcations
    assert bp.kind == "branch_point" and bp.located
    assert abs(bp.lam - 0.51) <= 1e-5  # the exact crossing (RK4's O(h^4) shift of the exponent: ~1e-7)
    assert any(lam < 0.5 for lam in br.lam[:2]) and not br.folds
    from wavefamily.orbits.wall import JUMP_RATIO, jump_ratio

    assert jump_ratio(br, bp) < 1e-2 * JUMP_RATIO  # a continuous crossing: |g| shrinks with the bracket


def _switch(mu):
    """The unit cycle with a transverse z' = a z, a = -0.1 below mu = 0.5 and +0.1 from it: the multiplier
    jumps from exp(-0.2 pi) to exp(0.2 pi) (a discontinuous family, as when the corrector passes between two
    orbits): the test function changes sign without vanishing."""
    a = -0.1 if mu < 0.5 else 0.1

    def f(x):
        r2 = x[0] ** 2 + x[1] ** 2
        return np.array([x[0] * (1 - r2) - x[1], x[1] * (1 - r2) + x[0], a * x[2]])
    return ODESystem(f, 3, steps=100)


def test_a_sign_change_without_a_zero_is_a_jump_not_a_branch_point():
    from wavefamily.continuation.options import ContinuationOptions
    from wavefamily.continuation.orbits import continue_orbit_branch
    from wavefamily.orbits.wall import JUMP_RATIO, jump_ratio

    o0 = shoot(_switch(0.3), [1.0, 0.0, 0.0], 2 * math.pi)
    br = continue_orbit_branch(_switch, o0, 0.3, 0.0, 0.8, orbit_options=OrbitOptions(n_multipliers=1),
                               options=ContinuationOptions(ds=0.15, ds_max=0.3, max_steps=20))
    (bp,) = br.bifurcations
    # Illinois closes on the discontinuity at 0.5; the solution kept is on one side, where g is the
    # constant |exp(-0.2 pi) - 1| = 0.47 of that side's end: ratio 1 (measured 1.0), not << JUMP_RATIO
    assert abs(bp.lam - 0.5) <= 1e-4 and jump_ratio(br, bp) >= 5 * JUMP_RATIO
