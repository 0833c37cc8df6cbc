"""Continued travelling-wave families: planar alpha(E/g), helices, (p, q); hard cases.

Every computed branch goes through :func:`check_branch` (monotone arclength, converged
points, special points in their brackets, |w| = 1 and the integral constraint).
"""

import math

import numpy as np
import pytest

from bvp_reference import alpha_planar_ref
from wavefamily.bvp import WaveOptions, solve_wave
from wavefamily.bvp.guesses import pq_bifurcation_alpha, pq_guess
from wavefamily.bvp.problem import parse_family
from wavefamily.continuation import check_branch, trace_alpha_branch, trace_family
from wavefamily.continuation.waves import alpha_vs_e_points, branch_options, level_branches, points_from_branches

# |w| = 1 and the integral constraint: both are held by the collocation to ~tol (the damped
# off-sphere mode and the quadrature states); <w_x>, <w_y> vanish by symmetry to rounding.
def _bounds(tol):
    return {"norm_w_error": 30 * tol, "constraint_error": 10 * tol, "mean_wx": 10 * tol, "mean_wy": 10 * tol,
            "beta": 1e-6, "gamma": 1e-6}


def _rel_err(br):
    ref = np.array([alpha_planar_ref(e) for e in br.energy_ratio])
    return np.abs(br.alpha - ref) / np.abs(ref)


@pytest.fixture(scope="module")
def quick_branches():
    # the branches of Fig. AlphaVsE's quick level (alpha_vs_e_points("quick"))
    return level_branches("quick")


@pytest.mark.parametrize("fam", ["librating", "rotating"])
def test_quick_planar_branch(quick_branches, fam):
    br = quick_branches[fam]
    assert check_branch(br, bounds=_bounds(1e-6)) == ()
    lo, hi = (-0.9, 0.99) if fam == "librating" else (1.01, 20.0)
    # lands exactly on the ends, in order
    assert br.energy_ratio[0] == lo and br.energy_ratio[-1] == hi
    assert np.all(np.diff(br.energy_ratio) > 0)
    # tol 1e-6 gives alpha to ~1e-7 relative (work-precision table, docs/bvp.md)
    assert np.max(_rel_err(br)) < 1e-6
    # the measured E/g of each solution equals the imposed one (energy conserved)
    assert np.max(np.abs(br.energy_ratio_measured - br.energy_ratio)) < 1e-5
    # cost: one or two solves per point; the mesh stays bounded
    assert br.nfev_solves <= 2 * len(br) + 5 and len(br) < 60
    assert np.all(br.nodes <= br.options.max_nodes)


def test_alpha_monotone_on_branches(quick_branches):
    # Fig. AlphaVsE: alpha rises from -1 on the librating branch and falls towards 0 on the
    # rotating one ("two possible values of E/g corresponding to one value of positive alpha")
    assert np.all(np.diff(quick_branches["librating"].alpha) > 0)
    assert np.all(np.diff(quick_branches["rotating"].alpha) < 0)


def test_against_wavefamily_alpha(quick_branches):
    # runs once the closed forms (issue 1, wavefamily/pendulum.py) are merged
    import wavefamily.pendulum as pend  # a plain import: an import error must fail, not skip
    for br in quick_branches.values():
        ref = np.array([float(pend.alpha(e)) for e in br.energy_ratio])
        assert np.max(np.abs(br.alpha - ref) / np.abs(ref)) < 1e-6


def test_helix_branch_exact():
    br = trace_family("helix", -0.9, -0.1, tol=1e-6)
    assert check_branch(br, bounds=_bounds(1e-6)) == ()
    assert br.lam[0] == -0.9 and br.lam[-1] == -0.1
    assert np.max(np.abs(br.alpha - br.lam)) < 1e-6  # q_z(1) = lam to bc_tol
    om = 2 * math.pi
    # Sec. Circular Orbits at period 1: g = -Omega^2 alpha, E/g = (3 alpha^2 - 1) / (2 alpha)
    assert np.max(np.abs(br.g + om * om * br.alpha)) < 1e-6 * om * om
    assert np.max(np.abs(br.energy_ratio - (3 * br.alpha**2 - 1) / (2 * br.alpha))) < 1e-6
    assert br.folds == ()


def test_pq_branch_short():
    fam = parse_family("2/3")
    a0 = pq_guess(fam).alpha
    hi = a0 + 0.05
    br = trace_family("2/3", a0 - 0.01, hi, tol=1e-6, options=branch_options(1e-6, ds=0.02, ds_max=0.05))
    assert check_branch(br, bounds=_bounds(1e-6)) == ()
    assert br.lam[-1] == hi and abs(br.alpha[-1] - hi) < 1e-6
    # non-planar closed orbits: L_z / sqrt(g) stays away from 0 and from the helix value
    assert np.all(br.Lz_natural > 0.1)
    assert np.all(br.alpha > pq_bifurcation_alpha(2, 3))


def test_alpha_vs_e_points_quick(quick_branches):
    pts = points_from_branches(quick_branches)
    assert pts["tol"] == 1e-6
    for fam in ("librating", "rotating"):
        e, a = pts[fam]["energy_ratio"], pts[fam]["alpha"]
        assert e.shape == a.shape and e.size > 5
        ref = np.array([alpha_planar_ref(x) for x in e])
        assert np.max(np.abs(a - ref) / np.abs(ref)) < 1e-6
    with pytest.raises(ValueError, match="level"):
        alpha_vs_e_points("medium")


@pytest.mark.parametrize("kw,match", [
    (dict(family="helix"), "librating' or 'rotating"),
    (dict(family="librating", e_min=0.5, e_max=0.2), "-1 < e_min < e_max < 1"),
    (dict(family="rotating", e_min=0.5, e_max=2.0), "1 < e_min < e_max"),
    (dict(family="rotating", e_min="2"), "e_min must be a finite real"),
    (dict(family="rotating", e_max=float("nan")), "e_max must be a finite real"),
    (dict(family="rotating", tol=0.0), "tol must be"),
    (dict(family="rotating", formulation="cartesian"), "formulation must be one of"),
    (dict(family="rotating", options=3), "options must be a ContinuationOptions"),
])
def test_trace_alpha_branch_bad_input(kw, match):
    from wavefamily._validate import ValidationError

    with pytest.raises(ValidationError, match=match):
        trace_alpha_branch(**kw)


@pytest.mark.parametrize("args,match", [
    (("helix", -0.5, 0.5), "not containing 0"),
    (("helix", -1.5, -0.5), "alpha range of the helix"),
    (("librating", 0.2, 0.95), r"inside \(-1, 0.900504\)"),
    (("wobbly", 0.1, 0.2), "family must be"),
    (("helix", -0.2, -0.5), "lam_min < lam_max"),
])
def test_trace_family_bad_input(args, match):
    from wavefamily._validate import ValidationError

    with pytest.raises(ValidationError, match=match):
        trace_family(*args)


@pytest.mark.slow
@pytest.mark.parametrize("method,bound", [("bvp", 1e-5), ("fourier", 1e-9)])
def test_rotating_branch_near_its_start(method, bound):
    # the piece next to E/g = 1.001 where the old first step (0.45 in E/g) failed ten times; the
    # first secant now comes from a tiny step, but longer arclength steps there still fail at
    # max_nodes and are halved (solve_bvp: 3 minutes on the loaded machine: slow; Fourier: 0.2 s).
    # The branch completes and is accurate.
    br = trace_alpha_branch("rotating", 1.001, 1.05, tol=1e-6, method=method)
    assert br.energy_ratio[0] == 1.001 and br.energy_ratio[-1] == 1.05
    # solve_bvp: tol 1e-6 gives ~1e-7 away from the separatrix; at the start E/g = 1.001
    # (d alpha / d(E/g) ~ 30) the measured error is 1.8e-6.  Fourier: its tail test at tol 1e-6
    # leaves alpha within ~1e-11 (measured 2e-11 on the quick rotating branch)
    assert np.max(_rel_err(br)) < bound


def test_pendulum_form_branch():
    # the 4-state form with analytic Jacobians on a short piece, against the mpmath quadrature;
    # its corrector admits alpha errors of up to ~50 tol (docs/bvp.md), bound 1e-4 at tol 1e-6
    br = trace_alpha_branch("librating", -0.5, 0.5, tol=1e-6, method="bvp", formulation="pendulum")
    assert check_branch(br, bounds=_bounds(1e-6)) == ()
    assert br.energy_ratio[0] == -0.5 and br.energy_ratio[-1] == 0.5
    assert np.max(_rel_err(br)) < 1e-4


# ---------------------------------------------------------------- hard cases

def test_tiny_libration_alpha_near_minus_one():
    # E/g = -1 + 2e-6: theta_max ~ 2e-3, alpha = -1 + 1e-6 (alpha + 1 ~ theta_max^2 / 4)
    s = solve_wave("librating", energy_ratio=-1 + 2e-6, options=WaveOptions(tol=1e-8))
    ref = alpha_planar_ref(-1 + 2e-6)
    assert abs(1 + s.alpha) < 1.1e-6
    # relative error of alpha + 1 (the small quantity), not only of alpha
    assert abs((s.alpha - ref) / (1 + ref)) < 1e-6
    assert abs(s.beta) < 1e-9


def test_rotating_alpha_to_zero():
    # E/g = 1e4: alpha ~ 1/(4 E/g) = 2.5e-5; relative error of alpha itself
    s = solve_wave("rotating", energy_ratio=1e4, options=WaveOptions(tol=1e-8))
    ref = alpha_planar_ref(1e4)
    assert 2e-5 < s.alpha < 3e-5
    assert abs(s.alpha - ref) < 1e-8 * ref


def test_rotating_within_1e6_of_separatrix():
    # E/g = 1 + 1e-6: the period in natural units is 17.3 and the passage through the bottom
    # is a thin fast region.  solve_bvp's residual is relative to 1 + |f| with |f| ~ g =
    # P_nat^2 ~ 300, and d alpha / d(E/g) ~ 1/((e - 1) log^2): at tol 1e-8 the error measured
    # is 4.8e-8 relative (scripts/bench_bvp.py --separatrix), on ~9700 nodes.
    s = solve_wave("rotating", energy_ratio=1 + 1e-6, options=WaveOptions(tol=1e-8, nodes=400, max_nodes=50000))
    ref = alpha_planar_ref(1 + 1e-6)
    assert abs(s.alpha - ref) < 1e-7 * ref
    assert s.period_natural > 17
    assert s.nodes < 20000


@pytest.mark.slow
def test_librating_branch_to_separatrix():
    # solve_bvp continued from 0.999 towards 1 - 1e-6 with at most 30 points (several minutes:
    # meshes of 10^4 nodes).  alpha is ill-conditioned there, d alpha / d(E/g) ~ 1 / ((1 - e) log^2),
    # so the collocation error shows up amplified (measured up to 4.7e-6 relative at tol 1e-8).
    # The bound asserted is how close the branch must get: within 1e-4 of the separatrix.  (The
    # Fourier corrector's branch to 1 - 1e-6 is test_fourier.py::test_branches_into_the_separatrix.)
    br = trace_alpha_branch("librating", 0.999, 1 - 1e-6, method="bvp",
                            options=branch_options(1e-8, max_steps=30, max_nodes=50000, raise_on_failure=False))
    assert check_branch(br, bounds=_bounds(1e-8), require_completed=False) == ()
    assert 1 - br.energy_ratio[-1] < 1e-4
    assert np.max(_rel_err(br)) < 1e-5


@pytest.mark.slow
@pytest.mark.parametrize("method", ["fourier", "bvp"])
@pytest.mark.parametrize("fam", ["librating", "rotating"])
def test_default_planar_branches(fam, method):
    # issue 3: at default settings librating reaches -0.99 .. 0.999, rotating 1.001 .. 100,
    # every point within 1e-8 relative of alpha (measured: Fourier 1.6e-13 / 4e-11, solve_bvp
    # 9.6e-9 / 1.6e-9; the solve_bvp branches take ~30 CPU s each: slow)
    br = trace_alpha_branch(fam, method=method)
    lo, hi = (-0.99, 0.999) if fam == "librating" else (1.001, 100.0)
    assert br.energy_ratio[0] <= lo and br.energy_ratio[-1] >= hi
    assert check_branch(br, bounds=_bounds(1e-8)) == ()
    assert np.max(_rel_err(br)) < 1e-8


@pytest.mark.slow
def test_default_planar_branches_against_wavefamily_alpha():
    import wavefamily.pendulum as pend  # a plain import: an import error must fail, not skip
    for fam in ("librating", "rotating"):
        br = trace_alpha_branch(fam)
        ref = np.array([float(pend.alpha(e)) for e in br.energy_ratio])
        assert np.max(np.abs(br.alpha - ref) / np.abs(ref)) < 1e-8


@pytest.mark.slow
def test_fold_in_pq_5_6_family_in_energy_ratio():
    # The (5, 6) family, continued in E/g from the shooting orbit with lower apsis
    # 0.3 theta0* (E/g = 1.021), turns back at a maximum of E/g (a fold).  Independent
    # location: maximise E/g over the lower apsis of brentq-closed IVP orbits (shooting,
    # rtol 1e-11).
    from scipy.optimize import minimize_scalar

    fam = parse_family("5/6")
    th0 = math.acos(-pq_bifurcation_alpha(5, 6))
    # tol 1e-6, 16 points: the fold is passed at about the 10th point (E/g rises from 1.021)
    br = trace_family("5/6", 1.0, 1.2, parameter="energy_ratio", theta_b=0.3 * th0, tol=1e-6,
                      options=branch_options(1e-6, ds=0.02, ds_max=0.1, max_steps=16, raise_on_failure=False))
    assert check_branch(br, bounds=_bounds(1e-6), require_completed=False) == ()
    assert len(br.folds) == 1
    f = br.folds[0]
    r = minimize_scalar(lambda tb: -pq_guess(fam, theta_b=tb, nodes=50).energy_ratio,
                        bounds=(0.08 * th0, 0.25 * th0), method="bounded", options={"xatol": 1e-6})
    e_fold = -r.fun
    # fold located to fold_tol^2 in E/g; the BVP at tol 1e-6 carries E/g to ~1e-7
    assert abs(f.lam - e_fold) < 2e-6
    assert 1.0 < f.lam < 1.1
    # after the fold E/g decreases again
    assert br.lam[-1] < f.lam


@pytest.mark.parametrize("fam,e", [("librating", 0.5), ("rotating", 3.0)])
def test_plane_form_is_the_sphere_form(fam, e):
    # the planar branches run on the 9-state problem's invariant x-z plane (6 states): one
    # fixed-E/g solve from the same closed-form guess in both forms gives the same mesh and the
    # same solution (the dropped states' residuals are exactly 0 in the 9-state form); bound
    # 1e-10 on alpha and g / g: rounding of two different sparse LU factorisations through a
    # few Newton steps at tol 1e-6
    from wavefamily.bvp.guesses import planar_closed_form_guess
    from wavefamily.bvp.problem import PLANE_STATES
    from wavefamily.bvp.solve import plane_continuation_problem, wave_continuation_problem
    from wavefamily.continuation.driver import solve_fixed

    opts = branch_options(1e-6)
    g = planar_closed_form_guess(fam, e, nodes=200)
    p0 = np.array([g.g, 0.0, e])
    a = solve_fixed(wave_continuation_problem(fam, "energy_ratio"), g.x, g.y, p0, opts)
    b = solve_fixed(plane_continuation_problem(fam, "energy_ratio"), g.x, g.y[list(PLANE_STATES)], p0, opts)
    assert a is not None and b is not None
    assert a.x.size == b.x.size
    assert abs(a.data["alpha"] - b.data["alpha"]) < 1e-10
    assert abs(a.data["g"] - b.data["g"]) < 1e-10 * a.data["g"]
    assert np.max(np.abs(a.y[list(PLANE_STATES)] - b.y)) < 1e-8
    assert np.max(np.abs(a.y[[1, 4, 7]])) < 1e-12  # the 9-state solution is planar
