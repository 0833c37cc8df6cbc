"""The general pseudo-arclength driver, on Bratu's problem (a known fold)."""

import dataclasses

import numpy as np
import pytest

from bvp_reference import bratu_fold
from wavefamily.continuation import (Branch, ContinuationOptions, ContinuationProblem, ContinuationStatus,
                                     check_branch, continuation)
from wavefamily.errors import SolverError


def _bratu(**kw):
    def fun(x, y, p):
        return np.vstack([y[1], -p[0] * np.exp(y[0])])

    def bc(ya, yb, p):
        return np.array([ya[0], yb[0]])

    def observe(sol, p, x):
        return {"u_half": float(sol(np.array([0.5]))[0, 0])}

    return ContinuationProblem(fun=fun, bc=bc, n=2, k=1, index=0, observe=observe, name="bratu", **kw)


X0 = np.linspace(0, 1, 21)
Y0 = np.zeros((2, 21))


@pytest.fixture(scope="module")
def bratu_branch():
    opts = ContinuationOptions(ds=0.1, ds_max=0.5, bvp_tol=1e-8)
    return continuation(_bratu(), X0, Y0, np.array([0.5]), 0.5, 3.6, opts)


def test_bratu_fold_located(bratu_branch):
    br = bratu_branch
    lam_c, u_c = bratu_fold()
    assert br.status is ContinuationStatus.COMPLETED
    assert len(br.folds) == 1
    f = br.folds[0]
    # a fold is an extremum: lam is located to O(fold_tol^2 + tol); measured 3e-11
    assert abs(f.lam - lam_c) < 1e-8
    # the state at the fold is located to O(fold_tol + tol)
    assert abs(f.data["u_half"] - u_c) < 1e-5
    assert f.located and f.evaluations < 40


def test_bratu_branch_lands_and_checks(bratu_branch):
    br = bratu_branch
    assert check_branch(br) == ()
    # starts exactly on the given lam, ends exactly on lam_min after the fold
    assert br.lam[0] == 0.5 and br.lam[-1] == 0.5
    # the upper branch: u(1/2) grows past the fold value
    assert br.u_half[-1] > 4.0
    # cost: one corrector per point plus the fold search (measured 42 solves, 32 points)
    assert br.nfev_solves < 80
    assert br.rejected_steps <= 3
    assert np.all(br.nodes <= br.options.max_nodes)


def test_bratu_lower_branch_against_exact(bratu_branch):
    # exact solutions: u(1/2) = 2 ln cosh(th/4) with lam = th^2 / (2 cosh^2(th/4))
    from scipy.optimize import brentq

    br = bratu_branch
    i_fold = br.folds[0].index
    for lam, u in zip(br.lam[:i_fold], br.u_half[:i_fold]):
        th = brentq(lambda t: t**2 / (2 * np.cosh(t / 4) ** 2) - lam, 1e-9, 4.798714560)
        assert abs(u - 2 * np.log(np.cosh(th / 4))) < 1e-7  # bvp_tol 1e-8, relative residual


def test_landing_exactly_on_end():
    opts = ContinuationOptions(ds=0.1, ds_max=0.7, bvp_tol=1e-6)
    br = continuation(_bratu(), X0, Y0, np.array([0.1]), 0.1, 1.234567, opts)
    assert br.lam[0] == 0.1 and br.lam[-1] == 1.234567
    assert check_branch(br) == ()
    assert br.folds == ()


def test_max_steps_raises_with_branch_attached():
    opts = ContinuationOptions(ds=0.01, ds_max=0.01, bvp_tol=1e-6, max_steps=3)
    with pytest.raises(SolverError) as exc:
        continuation(_bratu(), X0, Y0, np.array([0.1]), 0.1, 3.0, opts)
    br = exc.value.result
    assert isinstance(br, Branch) and br.status is ContinuationStatus.MAX_STEPS and len(br) == 3
    assert "max_steps" in br.status.message
    br2 = continuation(_bratu(), X0, Y0, np.array([0.1]), 0.1, 3.0, dataclasses.replace(opts, raise_on_failure=False))
    assert br2.status is ContinuationStatus.MAX_STEPS
    assert check_branch(br2, require_completed=False) == ()
    assert check_branch(br2) != ()


def test_start_failed():
    # Bratu has no solution for lam > 3.5138
    opts = ContinuationOptions(bvp_tol=1e-6, raise_on_failure=False)
    br = continuation(_bratu(), X0, Y0, np.array([4.0]), 0.0, 5.0, opts)
    assert br.status is ContinuationStatus.START_FAILED and len(br) == 0


def test_step_too_small():
    # an inadmissible region: points with u(1/2) > 0.5 are rejected, so the corrector
    # "fails" at every step size once the branch gets there
    base = _bratu()
    pr = dataclasses.replace(base, admissible=lambda d: None if d["u_half"] < 0.5 else "too high")
    opts = ContinuationOptions(ds=0.1, ds_min=1e-3, bvp_tol=1e-6, raise_on_failure=False)
    br = continuation(pr, X0, Y0, np.array([0.5]), 0.0, 3.6, opts)
    assert br.status is ContinuationStatus.STEP_TOO_SMALL
    assert np.all(br.u_half < 0.5) and br.rejected_steps > 3


def test_mesh_bounded_and_readapted():
    # a thin layer (lam large in a singularly perturbed problem eps u'' = u - 1 ... ) forces
    # solve_bvp to add nodes; with a low threshold the driver re-adapts the mesh
    def fun(x, y, p):
        return np.vstack([y[1], (y[0] - 1.0) * p[0]])

    def bc(ya, yb, p):
        return np.array([ya[0], yb[0]])

    pr = ContinuationProblem(fun=fun, bc=bc, n=2, k=1, index=0)
    opts = ContinuationOptions(ds=0.5, ds_max=50.0, bvp_tol=1e-6, max_nodes=3000, remesh_nodes=150,
                               remesh_threshold=0.05, mesh="grow")
    br = continuation(pr, X0, Y0, np.array([1.0]), 1.0, 3000.0, opts)
    assert br.status.ok and br.lam[-1] == 3000.0
    assert np.all(br.nodes <= 3000)
    assert br.remeshes >= 1
    assert check_branch(br) == ()


def test_residual_mesh_follows_the_solution():
    # mesh="residual" (the default): after every point the mesh is re-adapted from the
    # collocation residuals, so a re-solve at the same lam on it needs one solve_bvp round
    # (its residuals are predicted at mesh_safety * tol = tol / 2) and the branch into the thin
    # layers of eps u'' = u - 1 completes within max_nodes with far fewer nodes than
    # solve_bvp's own refinement keeps (mesh="grow" on the same branch)
    from scipy.integrate import solve_bvp

    from wavefamily.continuation.driver import residual_mesh

    def fun(x, y, p):
        return np.vstack([y[1], (y[0] - 1.0) * p[0]])

    def bc(ya, yb, p):
        return np.array([ya[0], yb[0]])

    lam = 400.0
    f = lambda x, y: fun(x, y, [lam])  # noqa: E731
    b = lambda ya, yb: bc(ya, yb, [lam])  # noqa: E731
    r = solve_bvp(f, b, X0, np.vstack([1 - np.exp(-20 * X0 * (1 - X0)), np.zeros_like(X0)]), tol=1e-6,
                  max_nodes=20000)
    assert r.success
    xn = residual_mesh(r.x, r.rms_residuals, 1e-6)
    r2 = solve_bvp(f, b, xn, r.sol(xn), tol=1e-6, max_nodes=20000)
    assert r2.success and r2.niter == 1 and r2.x.size == xn.size
    assert np.max(r2.rms_residuals) < 1e-6
    pr = ContinuationProblem(fun=fun, bc=bc, n=2, k=1, index=0)
    kw = dict(ds=0.5, ds_max=50.0, bvp_tol=1e-6, max_nodes=3000)
    br = continuation(pr, X0, Y0, np.array([1.0]), 1.0, 3000.0, ContinuationOptions(**kw))
    grown = continuation(pr, X0, Y0, np.array([1.0]), 1.0, 3000.0, ContinuationOptions(mesh="grow", **kw))
    assert br.status.ok and br.lam[-1] == 3000.0 and check_branch(br) == ()
    # the same last solution (u on a grid, both at tol 1e-6 on a layer of width 1/sqrt(3000):
    # bound 1e-5) on fewer nodes
    xs = np.linspace(0, 1, 101)
    assert np.max(np.abs(br.solutions[-1][3](xs)[0] - grown.solutions[-1][3](xs)[0])) < 1e-5
    assert br.nodes[-1] < grown.nodes[-1]


@pytest.mark.parametrize("kw,match", [
    (dict(ds=1.0, ds_max=0.5), "ds_min <= ds <= ds_max"),
    (dict(ds=1e-9, ds_min=1e-7), "ds_min <= ds <= ds_max"),
    (dict(ds=-0.1), "ds"),
    (dict(grow=0.9), "grow"),
    (dict(shrink=1.0), "shrink"),
    (dict(easy_iterations=5, hard_iterations=5), "easy_iterations"),
    (dict(max_steps=1), "max_steps"),
    (dict(bvp_tol=0.0), "bvp_tol"),
    (dict(max_nodes=5), "max_nodes"),
    (dict(remesh_nodes=50000), "remesh_nodes"),
    (dict(remesh_threshold=0.0), "remesh_threshold"),
    (dict(mesh="fine"), "mesh"),
    (dict(mesh_safety=0.0), "mesh_safety"),
    (dict(max_node_growth=0.5), "max_node_growth"),
    (dict(fold_tol=float("nan")), "fold_tol"),
    (dict(bc_tol=-1.0), "bc_tol"),
])
def test_options_validated(kw, match):
    with pytest.raises(ValueError, match=match):
        ContinuationOptions(**kw)


def test_problem_validated():
    f = _bratu()
    with pytest.raises(ValueError, match="index"):
        dataclasses.replace(f, index=1)
    with pytest.raises(ValueError, match="state_weights"):
        dataclasses.replace(f, state_weights=(1.0,))
    with pytest.raises(ValueError, match="param_weights"):
        dataclasses.replace(f, param_weights=(0.0,))
    with pytest.raises(ValueError, match="admissible needs observe"):
        dataclasses.replace(f, observe=None, admissible=lambda d: None)
    opts = ContinuationOptions()
    with pytest.raises(ValueError, match="outside"):
        continuation(f, X0, Y0, np.array([5.0]), 0.0, 1.0, opts)
    with pytest.raises(ValueError, match="direction"):
        continuation(f, X0, Y0, np.array([0.5]), 0.0, 1.0, opts, direction=2)
    with pytest.raises(ValueError, match="shape"):
        continuation(f, X0, Y0, np.array([0.5, 1.0]), 0.0, 1.0, opts)


def test_check_branch_catches_problems(bratu_branch):
    br = bratu_branch
    bad = dataclasses.replace(br, s=br.s[::-1].copy())
    assert any("arclength" in m for m in check_branch(bad))
    bad = dataclasses.replace(br, max_rms_residual=br.max_rms_residual * 0 + 1.0)
    assert any("rms residual" in m for m in check_branch(bad))
    f = br.folds[0]
    moved = dataclasses.replace(f, s=f.bracket[1] + 1.0)
    bad = dataclasses.replace(br, special_points=(moved,))
    assert any("outside its bracket" in m for m in check_branch(bad))
    assert any("u_half" in m for m in check_branch(br, bounds={"u_half": 1.0}))


def _bratu_jac():
    # Bratu with analytic Jacobians (the driver drops / appends their lam column and arclength row)
    def fun_jac(x, y, p):
        m = x.size
        J = np.zeros((2, 2, m))
        J[0, 1] = 1.0
        J[1, 0] = -p[0] * np.exp(y[0])
        Jp = np.zeros((2, 1, m))
        Jp[1, 0] = -np.exp(y[0])
        return J, Jp

    def bc_jac(ya, yb, p):
        return np.array([[1.0, 0.0], [0.0, 0.0]]), np.array([[0.0, 0.0], [1.0, 0.0]]), np.zeros((2, 1))

    return _bratu(fun_jac=fun_jac, bc_jac=bc_jac)


def test_analytic_jacobians_give_the_same_fold():
    # the same branch with fun_jac / bc_jac: the fold agrees with the exact one to the same 1e-9
    # (located to fold_tol^2 in lam) as the finite-difference branch
    opts = ContinuationOptions(ds=0.1, ds_max=0.5, bvp_tol=1e-8)
    br = continuation(_bratu_jac(), X0, Y0, np.array([0.5]), 0.5, 3.6, opts)
    lam_c, _ = bratu_fold()
    assert br.status is ContinuationStatus.COMPLETED and len(br.folds) == 1
    assert abs(br.folds[0].lam - lam_c) < 1e-9
    assert check_branch(br) == ()


def test_budget_stops_the_branch_with_points_attached():
    # a wall-time budget far below the cost: BUDGET_EXCEEDED, the branch so far attached to the
    # SolverError; with raise_on_failure=False it is returned.  Progress goes to the callable.
    lines = []
    opts = ContinuationOptions(ds=0.01, ds_max=0.02, bvp_tol=1e-8, max_seconds=0.2, progress=lines.append,
                               progress_every=0.05)
    with pytest.raises(SolverError, match="BUDGET_EXCEEDED") as exc:
        continuation(_bratu(), X0, Y0, np.array([0.5]), 0.5, 3.6, opts)
    br = exc.value.result
    assert br.status is ContinuationStatus.BUDGET_EXCEEDED and isinstance(br, Branch)
    assert any("BUDGET_EXCEEDED" in ln for ln in lines)
    br2 = continuation(_bratu(), X0, Y0, np.array([0.5]), 0.5, 3.6,
                       dataclasses.replace(opts, raise_on_failure=False, progress=None))
    assert br2.status is ContinuationStatus.BUDGET_EXCEEDED


@pytest.mark.parametrize("kw,match", [(dict(max_seconds=0.0), "max_seconds"), (dict(progress=5), "progress"),
                                      (dict(progress_every=-1.0), "progress_every"),
                                      (dict(raise_on_failure="yes"), "raise_on_failure")])
def test_budget_options_validated(kw, match):
    from wavefamily._validate import ValidationError

    with pytest.raises(ValidationError, match=match):
        ContinuationOptions(**kw)
