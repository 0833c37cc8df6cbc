"""The Chebyshev collocation of the planar rotating state (wavefamily.filament.planar_cheb) and
planar_branch's Chebyshev corrector (the default) against the solve_bvp path."""

import math

import numpy as np
import pytest

from wavefamily._validate import Budget, ValidationError
from wavefamily.filament import continuation as cont
from wavefamily.filament import planar_cheb as PC
from wavefamily.filament.rotating import RotatingOptions, RotatingStatus, solve_at

FAST = RotatingOptions(tol=1e-6)
FULL = RotatingOptions(tol=1e-8)


@pytest.fixture(scope="module")
def branch10():
    """The Chebyshev branch to L = 10 at the full level's tol 1e-8 (~1 s)."""
    return cont.planar_branch(10.0, FULL, cont.BranchOptions(ds_max=0.5))


def test_values_coefficients_and_resampling_are_exact_for_polynomials():
    # a known function: the interpolant of exp(3x) on 25 points is exact to rounding (the
    # Chebyshev error of an entire function at degree 24 is ~3^25/25! ~ 1e-13 relative);
    # numpy's own chebfit on the same points is the independent check of the coefficients
    n = 24
    x = PC.cheb_points(n)
    assert x[0] == 0.0 and x[-1] == 1.0 and np.all(np.diff(x) > 0)
    v = np.exp(3 * x)[None, :]
    c = PC.coefficients(v)
    c_np = np.polynomial.chebyshev.chebfit(1 - 2 * x, v[0], n)
    np.testing.assert_allclose(c[0], c_np, atol=1e-12)  # rounding of a degree-24 fit (|c| <= 20)
    xs = np.linspace(0, 1, 37)
    np.testing.assert_allclose(PC.evaluate(c, xs)[0], np.exp(3 * xs), rtol=2e-13)
    np.testing.assert_allclose(PC.evaluate(c, xs, 1)[0], 3 * np.exp(3 * xs), rtol=1e-11)  # D amplifies by ~n^2
    # resampling to a higher degree and back returns the values (a degree-24 polynomial is exact)
    np.testing.assert_allclose(PC.resample(PC.resample(v, 40), n), v, rtol=1e-13)


def test_jacobian_matches_central_differences():
    # at a perturbed state (not a solution), with an extra condition coupling Omega and L.
    # Central differences with h = 1e-6 |z|: truncation ~h^2 |F'''| ~ 1e-12, rounding
    # ~eps |F| / h ~ 1e-9 (|F| ~ 1e1 with D ~ n^2 = 400), so 1e-8 relative to max |A|.
    rng = np.random.default_rng(1)
    n = 20
    x = PC.cheb_points(n)
    y = np.vstack([3 * x, 0.3 + 0.1 * x, 0.05 * x, -0.02 * x, np.sin(3 * x), 1 - np.cos(3 * x)])
    y += 0.01 * rng.standard_normal(y.shape)
    z = np.concatenate([y.ravel(), [0.31, 7.0]])

    def extra(om, L):
        return om * L - 2.0, L, om

    A = PC.jacobian(z, n, extra)
    Afd = np.empty_like(A)
    for j in range(z.size):
        h = 1e-6 * max(1.0, abs(z[j]))
        zp, zm = z.copy(), z.copy()
        zp[j] += h
        zm[j] -= h
        Afd[:, j] = (PC.residual(zp, n, extra) - PC.residual(zm, n, extra)) / (2 * h)
    assert np.max(np.abs(A - Afd)) < 1e-8 * np.max(np.abs(A))


def test_state_agrees_with_solve_bvp(branch10):
    # the Chebyshev state at L = 8 (tol 1e-8: coefficient tail 1e-11) against solve_bvp at the
    # same tol 1e-8 started from it on a fresh mesh: solve_bvp's own error at tol 1e-8 is
    # 1e-13 .. 4e-12 relative (against tol 1e-10 at L = 6, 14, 30; measured Chebyshev vs tol
    # 1e-10: 1e-15 .. 7e-15, the slow test below), so 1e-10
    pts = branch10.points
    i = int(np.argmin(np.abs(branch10.lam - 8.0)))
    r = cont._land("L", pts[i - 1], pts[i], 8.0, "planar", {"h": 0.0}, FULL)
    assert r.ok and r.discretisation == "chebyshev" and r.L == 8.0
    ref = solve_at(8.0, 0.0, r, FULL)
    assert ref.ok and ref.discretisation == "solve_bvp"
    assert abs(r.omega / ref.omega - 1) < 1e-10
    assert abs(r.Rc_mid / ref.Rc_mid - 1) < 1e-10
    assert abs(r.period / ref.period - 1) < 1e-10
    # the state itself (kappa along the filament, on the reference mesh; solve_bvp's nodes are
    # accurate to ~tol): 1e-8
    k_cheb = r.state(ref.sigma / 8.0)[1]
    assert np.max(np.abs(k_cheb - ref.kappa)) < 1e-8


def test_state_against_the_independent_chebyshev_reference_of_test_rotating(branch10):
    # tests/test_rotating.py's own Chebyshev-Newton of Eq. R2, written there from the equations
    # (no wavefamily.filament code), n = 40, converged in n to < 5e-14 (docs/filament.md,
    # "Independent references"): Omega = 0.41571765455776855, Rc_mid = 1.1488035711389426 at
    # L = 5.  5e-13: that convergence plus the 1e-11 target's margin (measured 1e-15)
    pts = branch10.points
    i = int(np.argmin(np.abs(branch10.lam - 5.0)))
    r = cont._land("L", pts[i - 1], pts[i], 5.0, "planar", {"h": 0.0}, FULL)
    assert abs(r.omega / 0.41571765455776855 - 1) < 5e-13
    assert abs(r.Rc_mid / 1.1488035711389426 - 1) < 5e-13


def test_onset_point_is_more_accurate_than_solve_bvp_at_the_same_tol():
    # At Omega = 0.02 (L free) the Chebyshev onset state at tol 1e-6 against solve_bvp's at
    # tol 1e-10 (which differs from tol 1e-11 by 1.6e-14 in L): near onset solve_bvp's residual
    # control is blind to the small quantities that set L(Omega) (docs/filament.md; measured at
    # tol 1e-6: |dL| = 2.4e-8, and a relative P' difference of 8.7e-6 at the fixed L = 3.128
    # of that point, scripts/bench_rvsl.out); the coefficient tail is not (measured |dL| 4e-15).
    ref = cont.onset_state(0.02, RotatingOptions(tol=1e-10))
    cheb = cont._cheb_onset_state(0.02, FAST)
    bvp = cont.onset_state(0.02, FAST)
    assert ref.ok and cheb.ok and bvp.ok
    assert abs(cheb.L - ref.L) < 1e-11  # 1e-3 tol on the coefficients; the reference is good to ~1e-13
    assert abs(cheb.L - ref.L) < abs(bvp.L - ref.L)


def test_branch_agrees_with_the_solve_bvp_branch():
    # the same continuation with either corrector (tol 1e-6, steps <= 1): at every L of the
    # solve_bvp branch away from onset (L > 3.3, where solve_bvp's own error at tol 1e-6 is
    # ~3e-9 relative) the Chebyshev state there agrees to 1e-7 (measured 2e-9)
    bc = cont.planar_branch(12.0, FAST, cont.BranchOptions(ds_max=1.0))
    bb = cont.planar_branch(12.0, FAST, cont.BranchOptions(ds_max=1.0), method="solve_bvp")
    assert bc.status is bb.status is RotatingStatus.CONVERGED
    assert all(p.discretisation == "chebyshev" for p in bc.points)
    assert all(p.discretisation == "solve_bvp" for p in bb.points)
    assert bc.lam[-1] == bb.lam[-1] == 12.0
    worst = 0.0
    for L, R, P in zip(bb.lam, bb.Rc_mid, bb.period):
        if L < 3.3:
            continue
        i = int(np.argmin(np.abs(bc.lam - L)))
        j = i - 1 if i > 0 else 1
        r = cont._land("L", bc.points[j], bc.points[i], L, "planar", {"h": 0.0}, FAST)
        worst = max(worst, abs(r.Rc_mid / R - 1), abs(r.period / P - 1))
    assert worst < 1e-7
    # the Chebyshev branch: every point meets its coefficient target, the degree follows L
    assert all(p.n_nodes - 1 <= PC.MAX_DEGREE for p in bc.points)
    assert bc.points[-1].n_nodes > bc.points[2].n_nodes


def test_degree_from_the_spectrum_converges(branch10):
    # self-convergence: the state at L = 10 at the degree the branch chose and re-solved at
    # 1.5 times that degree agree to the target 1e-11 in Omega and Rc_mid (measured 1e-15);
    # and the chosen degree meets the target
    r1 = branch10.points[-1]
    n = r1.n_nodes - 1
    assert PC.tail(r1.state(PC.cheb_points(n))) <= PC.tail_target(FULL.tol)
    st = PC.solve(r1._sol, int(1.5 * n), r1.omega, 10.0, lambda om, L: (L - 10.0, 0.0, 1.0), PC.tail_target(FULL.tol))
    assert st is not None and st.n == int(1.5 * n)
    r2 = PC.to_result(st, FULL)
    assert abs(r2.omega / r1.omega - 1) < 1e-11 and abs(r2.Rc_mid / r1.Rc_mid - 1) < 1e-11


def test_bad_method_budget_and_neighbouring_calls(branch10):
    with pytest.raises(ValidationError, match="method"):
        cont.planar_branch(5.0, FAST, method="fourier")
    b = Budget(max_units=3, unit="BVP solves").start()
    br = cont.planar_branch(30.0, FAST, budget=b)
    assert br.status is RotatingStatus.BUDGET and len(br.points) <= 3
    br = cont.planar_branch(60.0, FAST, max_seconds=1e-3)
    assert br.status is RotatingStatus.BUDGET
    # a Chebyshev state seeds the solve_bvp solvers: a warm start, the spatial form, stability
    from wavefamily import rotating_filament
    from wavefamily.filament.stability import planar_stability

    r = branch10.points[-1]
    w = rotating_filament(10.5, options=FAST, guess=r)
    assert w.ok and w.discretisation == "solve_bvp" and abs(w.omega - r.omega) < 0.02
    st = planar_stability(r)
    assert st.stable  # the primary branch is stable at L = 10 (tests/test_stability.py)
    assert math.isfinite(r.max_residual) and r.max_residual < 1e-8  # the midpoint defect


@pytest.mark.slow
def test_full_level_branch_to_60_against_solve_bvp():
    # Fig. RvsL's full level (tol 1e-8, ds_max 0.2, 301 states in ~6 s CPU): at L = 14, 30, 60
    # the states against solve_bvp at tol 1e-10 (from tol 1e-8, on adapted meshes): 1e-11
    br = cont.planar_branch(60.0, FULL, cont.BranchOptions(ds_max=0.2))
    assert br.status is RotatingStatus.CONVERGED and len(br.points) > 250 and br.folds == ()
    for L in (14.0, 30.0, 60.0):
        i = int(np.argmin(np.abs(br.lam - L)))
        j = i - 1 if i > 0 else 1
        r = cont._land("L", br.points[j], br.points[i], L, "planar", {"h": 0.0}, FULL)
        ref = solve_at(L, 0.0, solve_at(L, 0.0, r, FULL), RotatingOptions(tol=1e-10))
        assert ref.ok
        assert abs(r.omega / ref.omega - 1) < 1e-11 and abs(r.Rc_mid / ref.Rc_mid - 1) < 1e-11
    assert br.period[-1] == pytest.approx(17.1107345, rel=1e-8)  # docs/filament.md: 17.1107345 +- 2e-7
