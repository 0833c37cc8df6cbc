"""3-D linear stability of the rotating (h = 0) and helical (0 < h < 1) states
(wavefamily.filament.stability.rotating_stability, Eq. S4).

References come from code that does not share the 3-D operator: the scalar transverse operator
of the straight state (onset.straight_spectrum, onset.critical_length by mpmath's Airy/Scorer
closed form, onset.onset_length), and the planar theta-Lambda operator with its separate
out-of-plane equation (S3) (stability.planar_stability)."""

import numpy as np
import pytest
from scipy.optimize import brentq

from wavefamily.filament.onset import _cheb_on, critical_length, onset_length, straight_spectrum
from wavefamily.filament.rotating import RotatingOptions, rotating_filament
from wavefamily.filament.stability import _leading, helical_stability, operator_3d, planar_stability, rotating_stability

FAST = RotatingOptions(tol=1e-6)  # as tests/test_stability.py: the L = 10 state is shared in the process


def _mismatch(got, ref):
    """max over ref of the distance to its nearest unused eigenvalue in got (conjugates identified)."""
    left = [complex(g.real, abs(g.imag)) for g in got]
    worst = 0.0
    for r in ref:
        r = complex(r.real, abs(r.imag))
        j = int(np.argmin([abs(g - r) for g in left]))
        worst = max(worst, abs(left.pop(j) - r))
    return worst


def _straight(L, h, n):
    """Eq. (S4) about the straight state along k in the flow h: t = k, T' = (1 - h)(sigma - L)."""
    _, s = _cheb_on(L, n)
    one = np.ones(n + 1)
    z = np.zeros(n + 1)
    t, e1, e2 = np.array([z, z, one]), np.array([one, z, z]), np.array([z, one, z])
    return operator_3d(L, t, e1, e2, (1.0 - h) * (s - L), 0.0, n)


@pytest.mark.parametrize("h", [0.0, 0.5])
def test_straight_state_spectrum_is_the_scalar_one_twice(h):
    # about the straight state the two transverse directions decouple, each is Eq. (1) of onset.py
    # (with the flow: A_h); the tension mode is not an eigenvalue.  Both Chebyshev, n = 48:
    # measured agreement 1e-9; 1e-6 allows the rounding of two 4th-order collocations
    L, n = 6.0, 48
    w = _leading(*_straight(L, h, n), 8)
    ref = straight_spectrum(L, n=n, k=4, h=h)
    ref2 = np.sort_complex(np.repeat(ref, 2))
    np.testing.assert_allclose(np.sort_complex(w), ref2, atol=1e-6)


def test_planar_onset_crossing_at_L_c():
    # the leading non-rotation eigenvalue of the straight state crosses 0 at L_c (drift
    # bifurcation).  At h = 0 the rigid rotations about the hinge are the exact double zero,
    # so the crossing eigenvalue is the third: brentq on it.  Reference: L_c by mpmath (Airy/Scorer
    # closed form, 14 digits).  Tolerance 1e-7: the collocation at n = 40 resolves L_c to ~1e-9
    # (onset.py's collocation D(L) test) and brentq's xtol is 1e-12.
    def third(L):
        w = _leading(*_straight(L, 0.0, 40), 4)
        w = w[np.argsort(np.abs(w))]
        return float(w[2].real)

    Lc = brentq(third, 2.8, 3.5, xtol=1e-12)
    assert abs(Lc - critical_length()) < 1e-7


def test_hopf_crossing_with_flow():
    # with the flow (h = 0.4) the straight state along k loses stability at a Hopf point: the
    # leading pair crosses the imaginary axis at L_H(h) with frequency omega_H (onset_length,
    # scalar operator, n = 64, quoted ~1e-5 in L).  Our 3-D operator at n = 48 (a bracket of
    # +-0.05 about L_H: the root must lie in it): 1e-5 in L, 1e-5 relative in omega.
    h = 0.4
    LH, wH = onset_length(h)
    lead = lambda L: float(_leading(*_straight(L, h, 48), 1)[0].real)
    L0 = brentq(lead, LH - 0.05, LH + 0.05, xtol=1e-9)
    assert abs(L0 - LH) < 1e-5
    w = _leading(*_straight(L0, h, 48), 2)
    assert abs(abs(w[0].imag) - wH) < 1e-5 * wH


@pytest.fixture(scope="module")
def planar10():
    return rotating_filament(10.0, options=FAST)


def test_h0_spectrum_is_in_plane_union_out_of_plane(planar10):
    # at h = 0 the 3-D spectrum splits into the planar theta-Lambda operator's (co-rotating) and
    # the out-of-plane Eq. (S3)'s (z is unchanged by rotations about k): two independent
    # discretisations of different equations about the same state.  Measured agreement 4e-5
    # with this tol 1e-6 state (2e-7 with tol 1e-8): the two operators use different derived
    # quantities of the state (T by spectral differentiation of F.t - |m|^2 against the BVP's
    # Lambda'), so its error does not cancel; 2e-4 = 5x that.
    r = planar10
    s = rotating_stability(r, n=50, k=9)
    p = planar_stability(r, n=50, k=6)
    ref = np.concatenate([p.eigenvalues[:5], p.out_of_plane[:4]])
    assert _mismatch(s.eigenvalues, ref) < 2e-4


def test_h0_symmetry_modes(planar10):
    # the rotation about k (lambda = 0) and the two tilts of the plane of rotation
    # (lambda = +-i Omega in the co-rotating frame).  Measured error 6e-6 at n = 50 (L = 10,
    # state tol 1e-6; 2e-7 with tol 1e-8): 1e-4 allows the state's tol amplified by the
    # 4th-order operator.
    s = rotating_stability(planar10, n=50)
    assert s.symmetry_error < 1e-4
    assert s.stable and s.leading.real < -0.1  # the planar state is stable in 3-D (measured -0.336)


def test_bad_input(planar10):
    with pytest.raises(ValueError, match="n must be"):
        rotating_stability(planar10, n=10)
    with pytest.raises(ValueError, match="converged RotatingResult"):
        rotating_stability("state")
    with pytest.raises(ValueError, match="n_check"):
        rotating_stability(planar10, n=50, n_check=50)
    with pytest.raises(ValueError, match="estimate_error"):
        rotating_stability(planar10, n=50, estimate_error="yes")
    off = rotating_stability(planar10, n=50, estimate_error=False)
    assert np.isnan(off.lead_error) and off.n_check == 0


@pytest.fixture(scope="module")
def helix6():
    # a helix of the finite filament: L = 6 in the flow h = 0.3 (L_H(0.3) < 6: it exists)
    return rotating_filament(6.0, 0.3, options=FAST)


def test_helix_rotation_mode_and_resolution(helix6):
    # 0 < h < 1: only the rotation about k is a symmetry (lambda = 0); measured 1e-6 at n = 36
    # and 44; 1e-4 allows the state's tol 1e-6 amplified by the 4th-order operator.  Resolution:
    # the leading non-trivial eigenvalue at n = 36 and 44 agree to 1e-7 (measured); 1e-5 is the
    # state's error again.
    a = rotating_stability(helix6, n=36)
    b = rotating_stability(helix6, n=44)
    assert a.symmetry_error < 1e-4 and b.symmetry_error < 1e-4
    assert abs(a.leading - b.leading) < 1e-5 or abs(a.leading - np.conj(b.leading)) < 1e-5
    assert b.stable and b.leading.real < 0


def test_helical_stability_lands_on_the_grid():
    # the along-h driver: states exactly at the requested h, all stable here
    out = helical_stability(4.0, [0.0, 0.2], ds_max=0.1)
    assert [s.h for s in out] == [0.0, 0.2]
    # symmetry error measured 1.05e-4 (L = 4, h = 0, state tol 1e-6; 1e-8 with tol 1e-10): 1e-3
    assert max(s.symmetry_error for s in out) < 1e-3 and all(s.stable for s in out)


@pytest.mark.slow
def test_helix_end_is_the_straight_states_hopf_point():
    # at fixed L = 4 the helix ends where L_H(h) = L (onset_length: h_end = 0.3649); there it merges
    # with the straight state at its Hopf point (supercritical): in the co-rotating frame the
    # helix's amplitude mode (real) tends to 0, and the straight state's pair +-i omega_H (lab
    # frame, omega_H = Omega) appears at 2 i Omega.  Values beyond the end are skipped.
    # (Rewritten this session: it failed on the branch-start code too -- its branch turned back
    # after h = 0.3628 and the landings at 0.34, 0.36 failed, which helical_stability now cuts --
    # and it asked the pair to lead, while the measured leading eigenvalue near the end is the
    # real amplitude mode: -0.0795 at h = 0.34, -0.0198 at 0.36, with the pair at
    # -0.0497 + 0.468i, 2 Omega = 0.497.)
    out = helical_stability(4.0, [0.20, 0.30, 0.34, 0.36, 0.95], ds_max=0.05)
    assert [s.h for s in out] == [0.20, 0.30, 0.34, 0.36] and all(s.stable for s in out)
    last = out[-1]
    re = [s.leading.real for s in out[1:]]
    assert all(b > a for a, b in zip(re, re[1:]))  # from h = 0.3 the margin shrinks towards the end
    # h = 0.36 is 1.3% of h_end before the end: the amplitude mode at 1/6 of its h = 0.3 value
    # (measured -0.0198 against -0.118) and real; the pair within 10% of 2 Omega in Im (measured
    # 5.8%: it approaches linearly in h_end - h), Re above half the h = 0.3 margin (measured -0.0497)
    assert abs(last.leading.imag) < 1e-9 and last.leading.real > out[1].leading.real / 4
    pair = last.nontrivial[np.argmin(np.abs(last.nontrivial - 2j * abs(last.omega)))]
    assert abs(pair.imag / (2 * abs(last.omega)) - 1) < 0.1 and pair.real > out[1].leading.real / 2


def test_reduced_eigenproblem_equals_the_qz_of_the_pencil(planar10):
    # _leading_reduced eliminates the boundary and tension unknowns (Schur complement) and solves a
    # standard problem; the QZ of the full pencil (_leading) is the reference.  L = 10, n = 50:
    # measured agreement 5.7e-8 on the leading 6 (the same in repeated runs); 1e-6 allows the
    # rounding of two eigensolvers on eigenvalues with condition numbers up to ~1e5 and is still
    # 6x below the discretisation error at this n (the symmetry modes' 6e-6, test_h0_symmetry_modes).
    # Each of the reduced problem's leading 6 is looked up among the QZ's leading 12 (so that a
    # near tie at the cut cannot pick different sets).
    from wavefamily.filament.stability import _base_3d, _leading_reduced

    r = planar10
    A, B = operator_3d(r.L, *_base_3d(r, 50), r.omega, 50)
    assert _mismatch(_leading(A, B, 12), _leading_reduced(A, B, 6)) < 1e-6


def test_lead_error_bounds_an_independent_computation_at_128_links():
    # Issue 10's 128-link row quoted the symmetry modes' error (5.5e-5) as its uncertainty, while
    # the leading eigenvalues of the 128-link states scattered by 3e-4 between runs.  Cause: at
    # L = 59.4 the eigenvalues near Re = -0.2 (the far-field circle's) have condition numbers
    # 1e6-1e7, and at h = 0 the leading one is among them, so the noise of the BVP state (tol
    # 1e-6, sampled at the Chebyshev points) and the rounding move it by up to 1e-2 between
    # degrees.  lead_error is computed (a second degree, frame turned); here it must bound the
    # difference to an independent computation: the planar theta-Lambda operator with its
    # out-of-plane Eq. (S3) (another formulation, another eigensolver, QZ) about the same state
    # solved at tol 1e-8, at degree 160.  Measured: Re lambda_lead = -0.19304 (3-D, tol 1e-6,
    # n = 138) against -0.19196 (reference): 1.1e-3, lead_error 3.0e-3.
    from wavefamily.filament.stability import degree_3d

    L = 128 / 10 ** (1 / 3)
    r = rotating_filament(L, options=FAST)
    s = rotating_stability(r, n=degree_3d(L))
    ref_state = rotating_filament(L, options=RotatingOptions(tol=1e-8), guess=r)
    p = planar_stability(ref_state, n=160)
    in_plane = p.eigenvalues[np.abs(p.eigenvalues) > 1e-3]            # the rotation zero mode out
    out = p.out_of_plane[np.abs(np.abs(p.out_of_plane) - abs(r.omega)) > 1e-3]  # the tilt pair out
    ref = max(in_plane.real.max(), out.real.max())
    assert s.n_check > s.n and np.isfinite(s.lead_error)
    assert abs(s.leading.real - ref) <= s.lead_error
    # not vacuous: the error is far below the margin of the verdict (Re lambda ~ -0.19)
    assert s.lead_error < 0.05 * abs(s.leading.real) and s.stable
