"""Property-based tests of the public API (hypothesis): random valid inputs give finite results,
random invalid inputs raise a ValueError that names the parameter.

The properties are stated on the closed forms, whose cost is microseconds, so each test runs a
few hundred examples in well under a second; the solvers' properties (budgets, refusals) are in
the solvers' own test files, where one example costs seconds.
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import wavefamily as wf
from wavefamily import units

# E/g on each branch.  The rotating branch is sampled in log10(e - 1) so that both the separatrix
# (e - 1 = 1e-12) and the far tail (e = 1e300) are reached.
librating_e = st.floats(min_value=-1.0, max_value=1.0, exclude_min=True, exclude_max=True)
rotating_e = st.floats(min_value=-12.0, max_value=300.0).map(lambda t: 1.0 + 10.0**t)
# +inf is not here: alpha(inf) = 0 is the documented limit of the rotating branch (test_pendulum)
# strings are refused even when numeric ("0"): numpy would parse them
bad_reals = st.one_of(st.just(math.nan), st.just(-math.inf), st.text(max_size=3), st.none())


@settings(max_examples=60, deadline=None)
@given(st.one_of(librating_e, rotating_e))
def test_alpha_is_finite_and_inside_the_sphere(e):
    a = wf.alpha(e)
    # |<w_z>| <= 1 on the unit sphere; equality only in the limits e -> -1 (alpha -> -1)
    assert math.isfinite(a) and -1.0 <= a < 1.0


@settings(max_examples=60, deadline=None)
@given(rotating_e.filter(lambda e: e < 1e250))
def test_energy_ratio_inverts_alpha_on_the_rotating_branch(e):
    # energy_ratio solves alpha(e) = a on a branch; stated as a backward error, which does not
    # depend on the conditioning of alpha(e) near the separatrix: alpha(energy_ratio(a)) = a to
    # 1e-12 relative (the root finder's tolerance, with a margin for rounding in alpha).
    a = wf.alpha(e)
    a2 = wf.alpha(wf.energy_ratio(a, "rotating"))
    assert abs(a2 - a) <= 1e-12 * a


@settings(max_examples=40, deadline=None)
@given(bad_reals)
def test_alpha_refuses_non_numbers_naming_e(bad):
    with pytest.raises(ValueError, match=r"e|E/g"):
        wf.alpha(bad)


@settings(max_examples=40, deadline=None)
@given(st.floats(min_value=1e-6, max_value=1e6), st.floats(min_value=-0.999, max_value=0.999))
def test_helix_period_is_finite_positive(Rc, alpha):
    P = wf.helix_period(Rc, alpha)
    # Eq. PvsRc, evaluated independently here
    assert math.isfinite(P) and P > 0
    assert abs(P - 2 * math.pi * Rc * math.sqrt(1 - alpha * alpha)) <= 1e-13 * P


@settings(max_examples=40, deadline=None)
@given(st.one_of(st.floats(min_value=1.0), st.floats(max_value=-1.0), st.just(math.nan)))
def test_helix_period_refuses_alpha_off_the_sphere(alpha):
    with pytest.raises(ValueError, match="alpha"):
        wf.helix_period(1.0, alpha)


positive = st.floats(min_value=1e-30, max_value=1e30)


@settings(max_examples=40, deadline=None)
@given(positive, positive, positive)
def test_units_are_finite_for_positive_parameters(C, f_k, nu):
    p = units.Physical(C=C, f_k=f_k, nu=nu)
    assert math.isfinite(p.rho0) and p.rho0 > 0
    assert math.isfinite(p.omega0) and p.omega0 > 0
    # rho0 = (C/f_k)^(1/3), Eq. scaling, evaluated independently
    assert abs(p.rho0 - (C / f_k) ** (1 / 3)) <= 1e-12 * p.rho0


@settings(max_examples=40, deadline=None)
@given(st.sampled_from(["C", "f_k", "nu"]), st.one_of(st.floats(max_value=0.0), st.just(math.nan),
                                                   st.just(math.inf)))
def test_units_refuse_nonpositive_naming_the_field(name, bad):
    kw = {"C": 1.0, "f_k": 1.0, "nu": 1.0, name: bad}
    with pytest.raises(ValueError, match=name):
        units.Physical(**kw)
