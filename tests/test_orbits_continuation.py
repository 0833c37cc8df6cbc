"""Continuation of periodic orbits with the multipliers monitored, on systems whose bifurcations
are known in closed form (the cycle and its Floquet exponents are explicit)."""

import math

import numpy as np
import pytest
from _orbit_toys import mobius, transverse

from wavefamily._validate import ValidationError
from wavefamily.orbits import ODESystem, OrbitOptions, shoot
from wavefamily.orbits.continuation import chain_family, continue_orbits


def _transverse(mu, pair):
    """tests/_orbit_toys.transverse at 100 steps a period: a branch point (pair False) or a torus
    (pair True) at mu = 1."""
    return transverse(mu, pair, steps=100)


_mobius = mobius  # tests/_orbit_toys.py


@pytest.mark.parametrize("pair,kind", [(False, "branch_point"), (True, "torus"), (None, "period_doubling")])
def test_branch_point_torus_period_doubling_located_to_1e5(pair, kind):
    family = (lambda mu: _transverse(mu, pair)) if pair is not None else _mobius
    x0 = [1.05, 0.0, 0.0] + ([0.0] if pair is not False else [])
    o0 = shoot(family(0.5), x0, 6.0)
    br = continue_orbits(family, o0, 0.5, 1.3, 0.25)
    assert br.status == "done"
    assert [b.kind for b in br.bifurcations] == [kind]
    b = br.bifurcations[0]
    assert b.located and b.bracket[1] - b.bracket[0] <= 1e-5
    assert abs(b.lam - 1.0) <= 1e-5  # the exact crossing: exp(2 pi (mu - 1)) has modulus 1 at mu = 1
    assert abs(abs(b.multiplier) - 1.0) <= 1e-4
    assert list(br.stable) == [lam < 1.0 for lam in br.lams]


@pytest.mark.slow
def test_fold_of_cycles_located():
    """r' = r (mu + 2 r^2 - r^4), theta' = 1: cycles r^2 = 1 +- sqrt(1 + mu) meet in a fold at
    mu = -1 (r = 1).  Continuing the outer (stable) cycle down in mu, the corrector fails past the
    fold; the fold is extrapolated in the Floquet exponent (which passes through 0 there)."""
    def family(mu):
        def f(x):
            r2 = x[0] ** 2 + x[1] ** 2
            g = mu + 2 * r2 - r2 * r2
            return np.array([x[0] * g - x[1], x[1] * g + x[0]])
        return ODESystem(f, 2, steps=100)
    mu0 = -0.9
    r0 = math.sqrt(1 + math.sqrt(1 + mu0))
    o0 = shoot(family(mu0), [r0, 0.0], 2 * math.pi)
    # RK4, h = 2 pi / 100: the weakly attracting cycle (exponent -0.8) shifts by ~1e-6 (measured 1.1e-6)
    assert abs(np.linalg.norm(o0.state) - r0) <= 1e-5
    br = continue_orbits(family, o0, mu0, -1.1, 0.04, options=OrbitOptions(max_newton=8), locate_tol=1e-4)
    assert br.status == "corrector_failed"
    fold = [b for b in br.bifurcations if b.kind == "fold"]
    assert len(fold) == 1 and fold[0].located
    assert abs(fold[0].lam + 1.0) <= 1e-5  # the exact fold at mu = -1
    assert min(br.lams) > -1.0  # no point beyond the fold was accepted


def test_continuation_validation():
    o = shoot(_transverse(0.5, False), [1.05, 0.0, 0.0], 6.0)
    with pytest.raises(ValidationError, match="dlam"):
        continue_orbits(lambda m: _transverse(m, False), o, 0.5, 1.0, -0.1)
    with pytest.raises(ValidationError, match="parameter"):
        chain_family(None, "filament.links", steps=10)
