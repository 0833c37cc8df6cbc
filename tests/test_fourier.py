"""The Fourier-collocation corrector of the planar branches (wavefamily.bvp.fourier and its
continuation kind wavefamily.continuation.planar_fourier).

References: the mpmath quadrature of tests/bvp_reference.py (30 digits, shares no code with the
corrector), solve_bvp on the 9-state problem (solve_wave, a different discretisation), and
central differences for the Jacobian.
"""

import math

import numpy as np
import pytest

from bvp_reference import alpha_planar_ref
from wavefamily.bvp import fourier as F
from wavefamily.continuation import check_branch, trace_alpha_branch
from wavefamily.continuation.planar_fourier import PlanarFourierKind, start_vector
from wavefamily.continuation.waves import planar_branch_options

TOL = 1e-8


def _kind(fam, tol=TOL, **changes):
    return PlanarFourierKind(fam, 1.0 if fam == "librating" else 0.002, planar_branch_options(tol, **changes))


def _solve(fam, e, nodes=64, tol=TOL):
    kind = _kind(fam, tol)
    pt = kind.solve_at(e, start_vector(fam, e, nodes))
    assert pt is not None
    return pt


def test_differentiation_matrices_exact_on_trigonometric_polynomials():
    # D1, D2 (dense, for the Jacobian) and the FFT derivatives (for the residual) differentiate
    # sin(2 pi k xi), cos(2 pi k xi) exactly for k < N/2; bound: rounding of O(N^2 k^2) entries
    # (dense) relative to the derivative's size (2 pi k)^2, measured 3e-13 at N = 32
    N = 32
    D1, D2 = F.diff_matrices(N)
    xi = np.arange(N) / N
    for k in (1, 3, 7, 15):
        for f, df, ddf in ((np.sin, np.cos, lambda t: -np.sin(t)), (np.cos, lambda t: -np.sin(t), lambda t: -np.cos(t))):
            u = f(2 * math.pi * k * xi)
            d1 = 2 * math.pi * k * df(2 * math.pi * k * xi)
            d2 = (2 * math.pi * k) ** 2 * ddf(2 * math.pi * k * xi)
            fd1, fd2 = F.derivatives(u)
            scale1, scale2 = 2 * math.pi * k, (2 * math.pi * k) ** 2
            assert np.max(np.abs(D1 @ u - d1)) < 1e-11 * scale1
            assert np.max(np.abs(D2 @ u - d2)) < 1e-11 * scale2
            assert np.max(np.abs(fd1 - d1)) < 1e-12 * scale1
            assert np.max(np.abs(fd2 - d2)) < 1e-12 * scale2


@pytest.mark.parametrize("fam,e", [("librating", 0.7), ("rotating", 1.3)])
def test_jacobian_against_finite_differences(fam, e, rng):
    # the analytic bordered Jacobian (collocation rows, phase, E/g row, arclength row) against
    # central differences of the residual at a perturbed (non-solution) state; step 1e-6 on
    # entries up to |D2| ~ 3 N^2 = 3e3 (N = 32): truncation ~1e-12 |f'''|, rounding
    # ~1e-16 * 3e3 / 1e-6 = 3e-7; measured 1e-7, bound 1e-5 absolute on entries of size up to 3e3
    r = 0 if fam == "librating" else 1
    z = start_vector(fam, e, 32)
    z[:-3] += 1e-2 * rng.normal(size=32)
    z[-2] = 0.05  # beta != 0 so that its column and the -beta D1 term are exercised
    kind = _kind(fam)
    t0 = kind.solve_at(e, start_vector(fam, e, 32))
    t1 = kind.solve_at(e + 0.01, start_vector(fam, e + 0.01, 32))
    assert t0 is not None and t1 is not None
    arc = kind.arclength_row(t1, t0, t1, kind.distance(t1, t0), 0.01)
    lasts = {"fixed": lambda zz: (zz[-1] - e, np.eye(zz.size)[-1]), "arclength": arc}
    for name, last in lasts.items():
        R, J = F.planar_system(z, r, last)
        h = 1e-6
        fd = np.empty_like(J)
        for j in range(z.size):
            zp, zm = z.copy(), z.copy()
            zp[j] += h
            zm[j] -= h
            fd[:, j] = (F.planar_system(zp, r, last)[0] - F.planar_system(zm, r, last)[0]) / (2 * h)
        assert np.max(np.abs(fd - J)) < 1e-5, name
        assert np.max(np.abs(J)) > 1e3  # the D2 block is in there


# measured (tol 1e-8): 7e-15 .. 4e-11 relative; bound 1e-9: the target 1e-8 with a margin of 10
@pytest.mark.parametrize("fam,e", [("librating", -0.99), ("librating", 0.3), ("librating", 0.999),
                                   ("rotating", 1.001), ("rotating", 3.0), ("rotating", 100.0)])
def test_point_against_mpmath(fam, e):
    pt = _solve(fam, e)
    ref = alpha_planar_ref(e)
    alpha = -float(np.mean(np.cos(F.TWO_PI * pt.r * np.arange(pt.N) / pt.N + pt.u)))
    assert abs(alpha - ref) <= 1e-9 * abs(ref)
    # the observable alpha = q_z(1) of the interpolant is the same mean (spectral quadrature)
    assert abs(pt.data["alpha"] - alpha) < 1e-13
    # unfolding parameter at rounding (the discrete problem is conservative to rounding)
    assert abs(pt.beta) < 1e-12
    assert pt.tail <= TOL and pt.defect <= TOL


@pytest.mark.parametrize("fam,e", [("librating", 0.9), ("rotating", 1.5)])
def test_point_against_solve_bvp(fam, e):
    # a different discretisation (solve_bvp's cubic collocation of the 9-state form at tol
    # 1e-8, < 1 s) of the same wave: alpha, g (the period in natural units squared) and the
    # shape w(xi) agree to the BVP's own accuracy (measured 1.6e-10 / 7e-11 / 9e-11 at
    # librating 0.9, 5e-11 / 7e-11 / 4e-11 at rotating 1.5, where the Fourier alpha is within
    # 7e-16 of mpmath: the difference is the BVP's error); bounds 1e-9 relative, 1e-9 absolute
    from wavefamily.bvp import WaveOptions, solve_wave

    pt = _solve(fam, e)
    s = solve_wave(fam, energy_ratio=e, options=WaveOptions(tol=1e-8))
    assert abs(pt.data["alpha"] - s.alpha) < 1e-9 * abs(s.alpha)
    assert abs(pt.g - s.g) < 1e-9 * s.g
    xs = np.linspace(0.0, 1.0, 41)
    assert np.max(np.abs(s.sol(xs)[[0, 2]] - pt.sol(xs)[:2])) < 1e-9


def test_interpolant_solves_the_plane_form():
    # between the nodes the interpolant satisfies the 6-state plane ODE of the BVP
    # (wavefamily.bvp.problem.plane_rhs, independent code) to the tolerance, and sol(xi, 1) is
    # its derivative (central differences, step 1e-5: error ~1e-10 |y'''|, |y'''| ~ g^1.5 ~ 3e3)
    from wavefamily.bvp.problem import plane_rhs

    pt = _solve("librating", 0.99)
    xs = np.random.default_rng(1).uniform(0, 1, 25)
    p = np.array([pt.g, pt.beta, pt.lam])
    y, dy = pt.sol(xs), pt.sol(xs, 1)
    f = plane_rhs(xs, y, p)
    assert np.max(np.abs(dy - f) / (1 + np.abs(f))) < TOL
    h = 1e-5
    fd = (pt.sol(xs + h) - pt.sol(xs - h)) / (2 * h)
    assert np.max(np.abs(fd - dy)) < 1e-5 * np.max(np.abs(dy))
    assert abs(pt.sol(np.array([1.0]))[5, 0] - pt.data["alpha"]) < 1e-13


def test_node_count_follows_the_spectrum():
    # started on 16 nodes at E/g = 0.999 the corrector raises N until the tail is below tol;
    # the nodes needed grow towards the separatrix (the strip of analyticity narrows like
    # 1 / log(1 / (1 - E/g))) and stay small: measured 136 at 0.999, 40 at 0.3
    far, near = _solve("librating", 0.3, nodes=16), _solve("librating", 0.999, nodes=16)
    assert near.rounds >= 2 and near.N > far.N
    assert near.N <= 512
    assert abs(near.data["alpha"] - alpha_planar_ref(0.999)) < 1e-9


def test_budget_and_bad_input():
    from wavefamily._validate import ValidationError
    from wavefamily.errors import SolverError

    with pytest.raises(ValidationError, match="method must be one of"):
        trace_alpha_branch("librating", method="spectral")
    with pytest.raises(ValidationError, match="formulation"):
        trace_alpha_branch("librating", formulation="pendulum")
    # a budget that is spent at once stops the branch with BUDGET_EXCEEDED (SolverError with the
    # branch attached), not a hang
    with pytest.raises(SolverError, match="BUDGET_EXCEEDED") as exc:
        trace_alpha_branch("librating", max_seconds=1e-6)
    assert exc.value.result is not None
    # a node cap too small for tol: the start fails with a status (16 nodes hold w at E/g = 0.9
    # to ~1e-4 only), not a hang or a bare exception
    opts = planar_branch_options(1e-8, max_nodes=16, remesh_nodes=10, raise_on_failure=False)
    br = trace_alpha_branch("librating", 0.9, 0.95, options=opts)
    assert br.status.name == "START_FAILED" and len(br) == 0


_B = {"norm_w_error": 30 * TOL, "constraint_error": 10 * TOL, "mean_wx": 10 * TOL, "mean_wy": 10 * TOL, "beta": 1e-6}


@pytest.fixture(scope="module")
def default_branches():
    # the default branches of Fig. AlphaVsE at tol 1e-8 (the full level): ~0.4 CPU s each
    return {fam: trace_alpha_branch(fam) for fam in ("librating", "rotating")}


@pytest.mark.parametrize("fam,lo,hi", [("librating", -0.99, 0.999), ("rotating", 1.001, 100.0)])
def test_default_branches_fourier(default_branches, fam, lo, hi):
    # every point against the closed form (wavefamily.pendulum.alpha: AGM elliptic integrals, no
    # code shared with the collocation; itself checked against mpmath in test_pendulum); measured
    # max 1.6e-13 (librating) and 4.0e-11 (rotating, at its start E/g = 1.001); the issue's
    # requirement is 1e-8
    from wavefamily.pendulum import alpha

    br = default_branches[fam]
    assert br.energy_ratio[0] == lo and br.energy_ratio[-1] == hi
    assert check_branch(br, bounds=_B) == ()
    ref = alpha(br.energy_ratio)
    assert np.max(np.abs(br.alpha - ref) / np.abs(ref)) < 1e-8
    # the measured E/g of each solution is the imposed one (energy conserved to rounding;
    # measured 1e-13 relative)
    assert np.max(np.abs(br.energy_ratio_measured - br.energy_ratio) / np.abs(br.energy_ratio)) < 1e-10
    assert np.all(np.diff(br.energy_ratio) > 0)
    assert br.nodes.max() <= 512


@pytest.mark.slow
@pytest.mark.parametrize("fam", ["librating", "rotating"])
def test_default_branches_fourier_against_mpmath(default_branches, fam):
    # the same branches, every point against the 30-digit mpmath quadrature (~0.1 s a point)
    br = default_branches[fam]
    ref = np.array([alpha_planar_ref(e) for e in br.energy_ratio])
    assert np.max(np.abs(br.alpha - ref) / np.abs(ref)) < 1e-8


@pytest.mark.parametrize("fam,lo,hi", [("librating", 0.999, 1 - 1e-6), ("rotating", 1 + 1e-6, 1.001)])
def test_branches_into_the_separatrix(fam, lo, hi):
    # within 1e-6 of the separatrix (period in natural units ~17, g ~ 300-1200): the Fourier
    # corrector needs 150-310 nodes and the damped Newton fallback (rotating start), ~0.4 s each;
    # alpha measured within 5e-13 / 4e-11 of the closed form (solve_bvp: minutes and 4.7e-6,
    # test_continuation_waves.py::test_librating_branch_to_separatrix); bound 1e-9
    from wavefamily.pendulum import alpha

    br = trace_alpha_branch(fam, lo, hi)
    assert br.energy_ratio[0] == lo and br.energy_ratio[-1] == hi
    assert check_branch(br, bounds=_B) == ()
    assert np.max(np.abs(br.alpha / alpha(br.energy_ratio) - 1)) < 1e-9
    assert br.nodes.max() <= 512
