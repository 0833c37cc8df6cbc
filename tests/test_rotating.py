"""Rigidly rotating states of the finite filament (wavefamily.filament.rotating, continuation)."""

import dataclasses
import math
import time

import numpy as np
import pytest

import wavefamily
from wavefamily._validate import ValidationError
from wavefamily.errors import SolverError
from wavefamily.filament import continuation as cont
from wavefamily.filament.rotating import (
    ORDER,
    PLANAR,
    SPATIAL,
    RotatingOptions,
    RotatingStatus,
    rotating_filament,
    solve_at,
)

L_C = 3.126862813499138785  # scripts/ref_filament.py (Airy/Scorer determinant, mpmath 60 digits)
FAST = RotatingOptions(tol=1e-6)


def _torque_omega(res):
    """Omega from the torque balance about the tether alone: the z torque of the force density
    F' = Omega k x U + t - h k vanishes (F(L) = 0, m(0) = m(L) = 0), so
    Omega = -int (U x t)_z / int (Ux^2 + Uy^2).  Independent of how the BVP was solved."""
    U, t, s = res.r, res.t, res.sigma
    num = np.trapezoid(U[:, 0] * t[:, 1] - U[:, 1] * t[:, 0], s)
    den = np.trapezoid(U[:, 0] ** 2 + U[:, 1] ** 2, s)
    return -num / den


@pytest.fixture(scope="module")
def state8():
    return rotating_filament(8.0)


def test_planar_state_checks(state8):
    r = state8
    assert r.status is RotatingStatus.CONVERGED and r.model == PLANAR and r.ok
    assert r.period == pytest.approx(2 * math.pi / abs(r.omega), rel=1e-15)
    # |t| = 1, r' = t, zero moment at both ends, zero force and tension at the free end
    np.testing.assert_allclose(np.linalg.norm(r.t, axis=1), 1.0, atol=1e-12)
    assert abs(r.kappa[0]) < 1e-9 and abs(r.kappa[-1]) < 1e-9 and abs(r.T[-1]) < 1e-9
    # trapezoid on the final mesh (~1900 nodes, h ~ 4e-3): O(h^2) ~ 1e-5 relative
    assert _torque_omega(r) == pytest.approx(r.omega, rel=1e-4)
    assert r.n_nodes < r.options.max_nodes and r.max_residual < r.options.tol


def test_tolerance_sweep_gives_1e6_relative_and_4th_order(state8):
    # CONVERGENCE CHECK (not an independent reference): the reference is the same solver at
    # tol 1e-10 (scripts/ref_filament.py, branch-start code): omega 0.3681144085528435,
    # Rc_mid 1.7664313286332933.  The accuracy against independent references is asserted by
    # test_planar_state_against_chebyshev_collocation.
    ref_w, ref_R = 0.3681144085528435, 1.7664313286332933
    errs, nodes = [], []
    for tol in (1e-5, 1e-6, 1e-7, 1e-8):
        r = rotating_filament(8.0, options=RotatingOptions(tol=tol))
        errs.append(max(abs(r.omega / ref_w - 1), abs(r.Rc_mid / ref_R - 1)))
        nodes.append(r.n_nodes)
    # the default tol 1e-8 must give the brief's 1e-6 with a wide margin; errors fall with tol
    assert errs[3] < 1e-9 and errs[1] < 1e-6
    assert all(b < a for a, b in zip(errs, errs[1:]))
    assert abs(state8.omega / ref_w - 1) < 1e-9
    # observed order over the adaptive meshes: log err against log n_nodes, measured -4.27;
    # a 2nd-order method would give -2
    slope = np.polyfit(np.log(nodes), np.log(errs), 1)[0]
    assert -ORDER - 1.0 < slope < -ORDER + 0.7


def test_fresh_mesh_density_does_not_change_the_answer(state8):
    # CONVERGENCE CHECK: a 4x denser starting mesh (of the onset states the continuation starts
    # from) gives the same state (measured 2e-12)
    r = rotating_filament(8.0, options=RotatingOptions(nodes_per_length=40.0))
    assert r.omega == pytest.approx(state8.omega, rel=1e-10) and r.Rc_mid == pytest.approx(state8.Rc_mid, rel=1e-10)


def test_planar_and_spatial_formulations_agree(state8):
    r3 = solve_at(8.0, 0.0, state8, RotatingOptions(), model=SPATIAL)
    assert r3.ok and r3.model == SPATIAL
    # two different ODE systems (Eqs. R2, R3) at tol 1e-8
    assert r3.omega == pytest.approx(state8.omega, rel=1e-8)
    assert r3.Rc_mid == pytest.approx(state8.Rc_mid, rel=1e-8)
    assert np.max(np.abs(r3.r[:, 2])) < 1e-10 and abs(r3.alpha_mid) < 1e-10


def test_near_onset_tiny_slow_state():
    c2, c4 = cont.onset_coefficient()
    # two-term fit from Omega = 0.01, 0.02 at the default tol: 3.4242; the tol 1e-10 fit of figure
    # onset (full) gives 3.4247 -- c2 only seeds the near-onset guess
    assert c2 == pytest.approx(3.4247, rel=1e-3)
    r = rotating_filament(L_C + 1e-4)
    assert r.ok and 0 < r.omega < 0.01
    # P' = 2 pi sqrt(c2 / (L - L_c)) to O(L - L_c): the drift-bifurcation law
    assert r.period == pytest.approx(2 * math.pi * math.sqrt(c2 / 1e-4), rel=1e-3)
    assert r.Rc_mid > 50  # barely bent
    # and its tension is that of the straight state, T' = sigma - L, up to O(kappa^2) ~ 2e-4
    assert np.max(np.abs(r.T - (r.sigma - r.L))) < 1e-3
    assert _torque_omega(r) == pytest.approx(r.omega, rel=1e-3)


def test_period_exponent_at_onset():
    d = []
    for w in (0.005, 0.01):
        r = cont.onset_state(w)
        d.append(r.L - L_C)
    slope = math.log(2 * math.pi / 0.01 / (2 * math.pi / 0.005)) / math.log(d[1] / d[0])
    assert slope == pytest.approx(-0.5, abs=2e-3)  # corrections are O(Omega^2) ~ 1e-4


def test_below_onset_reports_no_rotating_state():
    with pytest.raises(SolverError) as exc:
        rotating_filament(3.0)
    assert exc.value.result.status is RotatingStatus.NO_ROTATING_STATE
    assert "L_c" in str(exc.value)
    r = rotating_filament(L_C - 1e-6, raise_on_failure=False)
    assert r.status is RotatingStatus.NO_ROTATING_STATE and math.isnan(r.omega) and not r.ok


def test_straight_state_is_not_returned_as_rotating(state8):
    # from a straight, non-rotating guess Newton lands on the trivial solution: it must be flagged
    straight = dataclasses.replace(
        state8, omega=0.0,
        _sol=lambda x: np.vstack([0 * x, 0 * x, 0 * x, 8.0 * x - 8.0, 8.0 * x, 0 * x]))
    r = solve_at(8.0, 0.0, straight, RotatingOptions())
    assert r.status is RotatingStatus.STRAIGHT and math.isnan(r.omega) and math.isnan(r.period)


def test_mesh_limit_status():
    # a mesh budget that cannot hold the state is refused before computing, saying what is
    # reachable (nodes_needed(8, 1e-8) = 1048 > 100)
    with pytest.raises(ValidationError, match=r"L must be a length <= 0 .*max_nodes 100"):
        rotating_filament(8.0, options=RotatingOptions(max_nodes=100, min_nodes=10))
    # one that passes the estimate but is too small for the end regions ends with MESH_LIMIT
    r = rotating_filament(8.0, options=RotatingOptions(max_nodes=1100, min_nodes=10), raise_on_failure=False)
    assert r.status is RotatingStatus.MESH_LIMIT and "max_nodes" in r.status.message
    with pytest.raises(SolverError):
        rotating_filament(8.0, options=RotatingOptions(max_nodes=1100, min_nodes=10))


def test_out_of_reach_length_is_refused_with_what_is_reachable():
    with pytest.raises(ValidationError) as exc:
        rotating_filament(5000.0)
    assert exc.value.name == "L" and "<= 1230" in str(exc.value) and "max_nodes" in str(exc.value)


def test_budget_stops_a_long_run_with_status_and_progress():
    lines = []
    t0 = time.perf_counter()
    r = rotating_filament(1000.0, options=RotatingOptions(), max_seconds=0.5, progress=lines.append,
                          raise_on_failure=False)
    # the wall-time limit is checked at every evaluation of the ODE right side, so the run stops
    # within one evaluation of it (ms) plus the set-up (L_c, imports): 20 s is a loose bound
    assert time.perf_counter() - t0 < 20.0
    assert r.status is RotatingStatus.BUDGET and "max_seconds" in r.status.message and math.isnan(r.omega)
    with pytest.raises(SolverError, match="budget"):
        rotating_filament(1000.0, max_seconds=0.5)
    with pytest.raises(ValidationError, match="max_seconds"):
        rotating_filament(10.0, max_seconds=-1.0)
    with pytest.raises(ValidationError, match="progress"):
        rotating_filament(10.0, progress=3)


def test_progress_lines_when_it_runs_long():
    from wavefamily._validate import Budget

    lines = []
    b = Budget(max_units=100, unit="BVP solves", progress=lines.append, progress_every=1e-9).start()
    br = cont.planar_branch(4.0, FAST, budget=b)
    assert br.status is RotatingStatus.CONVERGED
    assert lines and all("BVP solves" in ln for ln in lines) and "L =" in lines[-1]
    # the same budget caps the number of solves: a cap of 3 stops the branch with BUDGET
    b3 = Budget(max_units=3, unit="BVP solves").start()
    br3 = cont.planar_branch(30.0, FAST, budget=b3)
    assert br3.status is RotatingStatus.BUDGET and len(br3.points) <= 3


def test_long_filament_L60_remeshes():
    br = cont.planar_branch(60.0, FAST)
    assert br.status is RotatingStatus.CONVERGED and br.lam[-1] == pytest.approx(60.0, abs=1e-12)
    assert br.folds == ()  # Omega(L) has no fold beyond the onset parabola
    # re-meshing: no solve came near the node limit (measured max ~1200 of 100000)
    assert br.max_nodes_used < 3000
    assert all(p.niter <= 10 for p in br.points)
    # the rotating circle far from the ends: P' = 2 pi R (Eq. Pdimensionless, alpha = 0)
    assert br.period[-1] == pytest.approx(2 * math.pi * br.Rc_mid[-1], rel=1e-4)
    assert br.period[-1] == pytest.approx(17.11073, rel=1e-5)


def test_helix_h09():
    r = rotating_filament(20.0, 0.9, options=FAST)
    assert r.ok and r.model == SPATIAL and r.omega > 0
    # finite L: <t_z> over the middle half is close to, not equal to, h (measured 0.957)
    assert 0.9 < r.alpha_mid < 1.0
    assert _torque_omega(r) == pytest.approx(r.omega, rel=1e-3)
    np.testing.assert_allclose(np.linalg.norm(r.t, axis=1), 1.0, atol=1e-6)
    assert r.n_nodes < 3000
    # the flow term: integrating F' = Omega k x U + t - h k with F(L) = 0 gives the tether's
    # axial reaction F_z(0) = h L - U_z(L) (the drag of the flow on the whole filament minus the
    # motors' pull); an exact identity, met to the BVP tolerance
    assert r.tether_force[2] == pytest.approx(0.9 * 20.0 - r.r[-1, 2], abs=1e-4)


def test_helix_small_h_matches_PvsRc():
    base = rotating_filament(30.0, options=FAST)
    r = cont.helix_at(base, 0.3, FAST)
    # Eq. PvsRc with alpha = h holds up to finite-size effects: at L = 30 Rc_mid differs from its
    # L -> inf value by 1.4e-3 already at h = 0; measured deviation here 2.0e-3
    assert r.period == pytest.approx(2 * math.pi * r.Rc_mid * math.sqrt(1 - 0.3**2), rel=5e-3)
    assert base.period != pytest.approx(r.period, rel=1e-3)  # the flow does change the period


@pytest.mark.parametrize("L", [0.0, -2.0, float("nan"), float("inf"), None])
def test_bad_L(L):
    with pytest.raises(ValueError, match="L must be"):
        rotating_filament(L)


@pytest.mark.parametrize("h", [-0.1, 1.0, 1.5, float("nan")])
def test_bad_h(h):
    with pytest.raises(ValueError, match=r"h must be"):
        rotating_filament(10.0, h)


@pytest.mark.parametrize("field,value", [("tol", 0.0), ("tol", 1e-15), ("tol", float("nan")), ("bc_tol", 2.0),
                                         ("max_nodes", 10), ("nodes_per_length", -1.0), ("min_nodes", 5)])
def test_bad_options(field, value):
    with pytest.raises(ValueError, match=field):
        RotatingOptions(**{field: value})


def test_bad_guess_and_options_type(state8):
    with pytest.raises(ValidationError, match="options"):
        rotating_filament(8.0, options={"tol": 1e-6})
    bad = dataclasses.replace(state8, status=RotatingStatus.SINGULAR)
    with pytest.raises(ValueError, match="guess"):
        rotating_filament(8.0, guess=bad)


def test_public_names():
    assert wavefamily.rotating_filament is rotating_filament
    with pytest.raises(ValueError):
        cont.BranchOptions(ds=1.0, ds_max=0.5)


@pytest.mark.slow
def test_helix_branch_ends_on_the_hopf_point_of_the_straight_state():
    # At fixed L the helix exists for h < h_H(L), where L = onset_length(h_H): continuing in h,
    # the helix straightens and its rate tends to the Hopf frequency omega_H.  L = 8:
    # h_H = 0.7667641, omega_H = 0.4631045 (brentq on onset_length, n = 64).
    from scipy.optimize import brentq

    from wavefamily.filament.onset import onset_length

    h_H = brentq(lambda h: onset_length(h)[0] - 8.0, 0.7, 0.8, xtol=1e-7)
    w_H = onset_length(h_H)[1]
    # tol 1e-6: with meshes adapted to the residuals (which then sit near tol, not far below it
    # as after bisection refinement) tol 1e-5 put the end 1.6e-4 beyond h_H; 1e-6 gives
    # h_end = 0.766744, Omega = 0.4631018 (measured)
    o = RotatingOptions(tol=1e-6)
    br = cont.helix_branch(rotating_filament(8.0, options=o), 0.99, o,
                           cont.BranchOptions(ds=0.03, ds_max=0.05, ds_min=1e-4, weight=1.0))
    assert br.status in (RotatingStatus.STRAIGHT, RotatingStatus.NOT_CONVERGED, RotatingStatus.SINGULAR)
    # the last converged state is within the final step (ds_min ~ 1e-4) of the Hopf point
    assert br.lam[-1] == pytest.approx(h_H, abs=2e-3) and br.lam[-1] < h_H + 1e-4
    assert br.omega[-1] == pytest.approx(w_H, rel=2e-3)
    assert br.Rc_mid[-1] > 10 * br.Rc_mid[0]  # nearly straight at the middle
    with pytest.raises(SolverError) as exc:
        rotating_filament(8.0, h_H + 0.01)
    assert exc.value.result.status is RotatingStatus.NO_ROTATING_STATE


def test_continuation_passes_the_onset_fold():
    # The onset parabola L - L_c = c2 Omega^2 is a fold of the branch in L.  Started on the
    # Omega < 0 side, the pseudo-arclength driver must run down to L_c, record the fold there,
    # turn onto the mirror branch (Omega > 0) and reach L = 3.3, without jumping onto the
    # straight solution Omega = 0 that crosses the parabola at the fold.
    pts = [cont.onset_state(w, FAST) for w in (-0.06, -0.04)]
    b = cont.BranchOptions(ds=0.01, ds_max=0.05, weight=10.0)
    out, status, folds, rej = cont._arc("L", pts, 3.3, PLANAR, {"h": 0.0}, FAST, b)
    assert status is RotatingStatus.CONVERGED
    assert len(folds) == 1 and folds[0] == pytest.approx(L_C, abs=2e-3)  # a step from the tip
    assert out[-1].omega > 0 and out[-1].L >= 3.3
    assert all(abs(p.omega) > 1e-4 for p in out)  # never on the straight branch


def test_cli_rotating(capsys, tmp_path):
    import json

    from wavefamily.cli import main

    shape = tmp_path / "s.csv"
    assert main(["rotating", "--L", "6", "--tol", "1e-6", "--json", "--shape", str(shape)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["status"] == "CONVERGED" and out["period"] == pytest.approx(2 * math.pi / out["omega"], rel=1e-12)
    data = np.loadtxt(shape, delimiter=",", skiprows=1)
    assert data.shape[1] == 6 and data[0, 0] == 0.0 and data[-1, 0] == pytest.approx(6.0)
    assert main(["rotating", "--L", "2"]) == 1 and "L_c" in capsys.readouterr().err
    assert main(["rotating", "--L", "-1"]) == 2 and "L must be" in capsys.readouterr().err
    assert main(["rotating", "--L", "8", "--h", "1.2"]) == 2


def test_near_onset_accuracy_with_tightened_tol():
    # reference: direct solve at L - L_c = 1e-4 with tol 1e-12 (5115 nodes), scripts/ref_filament.py
    ref_w, ref_R = 0.0054041860515461095, 71.73709208188575
    r = rotating_filament(L_C + 1e-4)
    assert r.options.tol == pytest.approx(1e-8 * 1e-4 / 0.05)  # the tightened tol is recorded
    # the brief's 1e-6; measured ~1e-9 (without tightening: 1.6e-6)
    assert abs(r.omega / ref_w - 1) < 1e-7 and abs(r.Rc_mid / ref_R - 1) < 1e-7


def test_second_branch_is_a_distinct_rotating_state():
    # the branch born at the 2nd zero of D (L = 4.76327) is another rotating state with a larger
    # scale: P' -> 31.07 (R = P'/2 pi = 4.945) against 17.11 on the primary branch (docs)
    br = cont.planar_branch(12.0, FAST, cont.BranchOptions(ds_max=1.0), root=2)
    assert br.status is RotatingStatus.CONVERGED and br.lam[0] == pytest.approx(4.7633, abs=0.02)
    assert br.period[-1] == pytest.approx(31.114, rel=1e-3)  # measured 31.1141 at L = 12, tol 1e-6
    prim = rotating_filament(12.0, options=FAST)
    assert br.period[-1] > 1.7 * prim.period
    assert _torque_omega(br.points[-1]) == pytest.approx(br.omega[-1], rel=1e-3)


# ---------------------------------------------------------------------------------------------
# Independent references: Chebyshev collocation of Eqs. R2 / R3 on [0, L] with Newton, written
# here from the equations and boundary conditions (no code of wavefamily.filament is used to
# build or solve the system).  The solver's state only seeds Newton after a 1e-3 perturbation
# of every component and 1% of Omega; the test checks that the seed is not already the answer.


def _cheb(n):
    """Chebyshev points x_j = cos(pi j / n) and the differentiation matrix (Trefethen, cheb.m)."""
    x = np.cos(np.pi * np.arange(n + 1) / n)
    c = np.r_[2.0, np.ones(n - 1), 2.0] * (-1.0) ** np.arange(n + 1)
    X = np.tile(x, (n + 1, 1)).T
    D = np.outer(c, 1 / c) / (X - X.T + np.eye(n + 1))
    return D - np.diag(D.sum(axis=1)), x


def _bary_mid(values, n):
    """Value at x = 0 (sigma = L/2) of the Chebyshev interpolant (barycentric formula)."""
    x = np.cos(np.pi * np.arange(n + 1) / n)
    w = np.r_[0.5, np.ones(n - 1), 0.5] * (-1.0) ** np.arange(n + 1)
    if n % 2 == 0:
        return values[..., n // 2]
    return np.sum(w * values / (0.0 - x), axis=-1) / np.sum(w / (0.0 - x))


def _cheb_newton(L, n, ncomp, rhs_jac, bc_rows, drop, seed, omega0, iters=12):
    """Square collocation system: every ODE row except the dropped (component, end) pairs,
    plus the BC rows; unknowns the ncomp x (n+1) values and Omega.  Returns (Y, Omega, its,
    first residual)."""
    D, x = _cheb(n)
    sig = L * (1 - x) / 2  # sigma[0] = 0 (tether), sigma[n] = L (free end)
    D = D * (-2.0 / L)
    m = n + 1
    keep = np.ones((ncomp, m), bool)
    for comp, end in drop:
        keep[comp, 0 if end == 0 else n] = False
    z = np.concatenate([seed(sig).ravel(), [omega0]])
    r_first = None
    for it in range(iters):
        Y, w = z[:-1].reshape(ncomp, m), z[-1]
        f, dfdy, dfdw = rhs_jac(Y, w)
        R = (Y @ D.T) - f  # (ncomp, m)
        bc, dbc = bc_rows(Y)
        r = np.concatenate([R[keep], bc])
        if r_first is None:
            r_first = np.max(np.abs(r))
        J = np.zeros((ncomp * m, ncomp * m + 1))
        for a in range(ncomp):
            J[a * m:(a + 1) * m, a * m:(a + 1) * m] += D
            for b in range(ncomp):
                J[a * m:(a + 1) * m, b * m:(b + 1) * m] -= np.diag(dfdy[a, b])
            J[a * m:(a + 1) * m, -1] = -dfdw[a]
        J = np.vstack([J[keep.ravel()], dbc])
        dz = np.linalg.solve(J, -r)
        z = z + dz
        if np.max(np.abs(dz)) < 1e-13:
            break
    return z[:-1].reshape(ncomp, m), z[-1], it, r_first


def _planar_reference(L, n, seed, omega0):
    """Eq. R2 (y = theta, kappa, N, Lambda, Ux, Uy) with U(0) = 0, kappa(0) = 0, theta(0) = 0,
    kappa(L) = N(L) = Lambda(L) = 0."""
    m = n + 1

    def rhs_jac(Y, w):
        th, k, N, Lam, ux, uy = Y
        c, s = np.cos(th), np.sin(th)
        Ut, kUt = ux * c + uy * s, ux * s - uy * c
        f = np.array([k, -N, w * Ut - Lam * k, w * kUt + 1 + N * k, c, s])
        J = np.zeros((6, 6, m))
        J[0, 1] = 1
        J[1, 2] = -1
        J[2, 0], J[2, 1], J[2, 3], J[2, 4], J[2, 5] = -w * kUt, -Lam, -k, w * c, w * s
        J[3, 0], J[3, 1], J[3, 2], J[3, 4], J[3, 5] = w * Ut, N, k, w * s, -w * c
        J[4, 0], J[5, 0] = -s, c
        return f, J, np.array([0 * th, 0 * th, Ut, kUt, 0 * th, 0 * th])

    def bc_rows(Y):
        idx = [(0, 0), (4, 0), (5, 0), (1, 0), (1, n), (2, n), (3, n)]
        rows = np.zeros((7, 6 * m + 1))
        for i, (comp, j) in enumerate(idx):
            rows[i, comp * m + j] = 1.0
        return np.array([Y[c_, j] for c_, j in idx]), rows

    drop = [(0, 0), (4, 0), (5, 0), (1, n), (2, n), (3, n)]
    return _cheb_newton(L, n, 6, rhs_jac, bc_rows, drop, seed, omega0)


# Chebyshev degrees: the reference changes by < 2e-14 (Omega) and < 5e-14 (Rc_mid) between n and
# 1.5 n (measured: L = 5 at n = 40/60/80, L = 14 at 80/120/160, L = 30 at 120/160/200)
@pytest.mark.parametrize("L,n", [(5.0, 40), (30.0, 120), pytest.param(14.0, 80, marks=pytest.mark.slow)])
def test_planar_state_against_chebyshev_collocation(L, n):
    r = rotating_filament(L)
    seed = lambda s: r.state(s / L) * (1 + 1e-3 * np.sin(s))  # noqa: E731
    Y, w, its, r_first = _planar_reference(L, n, seed, 1.01 * r.omega)
    assert r_first > 1e-4 and its >= 2  # Newton had work to do: the seed is not the answer
    Rc = 1 / abs(_bary_mid(Y[1], n))
    # the default tol 1e-8 gives Omega, Rc_mid to ~1e-11 (docs/filament.md; measured 5e-13 and
    # 5e-12 at L = 14, 4e-13 and 7e-13 at L = 30): 3e-11 leaves a margin for platform rounding
    assert abs(r.omega / w - 1) < 3e-11
    assert abs(r.Rc_mid / Rc - 1) < 3e-11
    assert abs(r.period / (2 * math.pi / abs(w)) - 1) < 3e-11


def _spatial_reference(L, h, n, seed, omega0):
    """Eq. R3 (y = U, t, m, F) with U(0) = 0, m(0) = 0, |t(0)| = 1, t_y(0) = 0, F(L) = 0,
    m_x(L) = m_y(L) = 0 (m.t = 0 gives the third; the solver's t(L) is mostly in-plane here)."""
    mm = n + 1

    def skew(a):
        z = 0 * a[0]
        return np.array([[z, -a[2], a[1]], [a[2], z, -a[0]], [-a[1], a[0], z]])

    def rhs_jac(Y, w):
        U, t, M, F = Y[0:3], Y[3:6], Y[6:9], Y[9:12]
        f = np.vstack([t, np.cross(M, t, axis=0), np.cross(F, t, axis=0),
                       np.array([-w * U[1] + t[0], w * U[0] + t[1], t[2] - h])])
        J = np.zeros((12, 12, mm))
        for i in range(3):
            J[i, 3 + i] = 1
            J[9 + i, 3 + i] = 1
        J[3:6, 3:6], J[3:6, 6:9] = skew(M), -skew(t)
        J[6:9, 3:6], J[6:9, 9:12] = skew(F), -skew(t)
        J[9, 1], J[10, 0] = -w, w
        z = 0 * U[0]
        return f, J, np.array([z] * 9 + [-U[1], U[0], z])

    def bc_rows(Y):
        lin = [(0, 0), (1, 0), (2, 0), (6, 0), (7, 0), (8, 0), (4, 0), (9, n), (10, n), (11, n), (6, n), (7, n)]
        rows = np.zeros((13, 12 * mm + 1))
        vals = [Y[c_, j] for c_, j in lin]
        for i, (c_, j) in enumerate(lin):
            rows[i, c_ * mm + j] = 1.0
        t0 = Y[3:6, 0]
        vals.append(t0 @ t0 - 1.0)
        for i in range(3):
            rows[12, (3 + i) * mm] = 2 * t0[i]
        return np.array(vals), rows

    drop = [(0, 0), (1, 0), (2, 0), (6, 0), (7, 0), (8, 0), (3, 0), (4, 0), (9, n), (10, n), (11, n), (6, n)]
    return _cheb_newton(L, n, 12, rhs_jac, bc_rows, drop, seed, omega0)


@pytest.mark.slow
def test_helix_against_chebyshev_collocation():
    L, h, n = 10.0, 0.3, 80
    r = rotating_filament(L, h)
    assert r.model == SPATIAL
    seed = lambda s: r.state(s / L) * (1 + 1e-3 * np.sin(s))  # noqa: E731
    Y, w, its, r_first = _spatial_reference(L, h, n, seed, 1.01 * r.omega)
    assert r_first > 1e-4 and its >= 2
    Rc = 1 / np.linalg.norm(_bary_mid(Y[6:9], n))
    # default tol 1e-8: measured 2.0e-13 (Omega) and 1.9e-13 (Rc_mid); the reference changes by
    # 1e-16 from n = 80 to 100.  3e-11 as for the planar states
    assert abs(r.omega / w - 1) < 3e-11 and abs(r.Rc_mid / Rc - 1) < 3e-11
    # alpha_mid: mean t_z over the middle half, by Clenshaw-Curtis-free Gauss-Legendre on the
    # Chebyshev interpolant of t_z
    from numpy.polynomial import chebyshev as C

    xs = np.cos(np.pi * np.arange(n + 1) / n)
    coef = C.chebfit(xs, Y[5], n)
    g, gw = np.polynomial.legendre.leggauss(64)
    a_ref = np.sum(gw * C.chebval(0.5 * g, coef)) / 2.0  # x in [-1/2, 1/2] is sigma in [L/4, 3L/4]
    assert abs(r.alpha_mid - a_ref) < 1e-9  # (measured alpha_mid = 0.393973; the solver's C1 interpolant)


def test_cli_rotating_checks_the_output_folder_before_computing(capsys, tmp_path, monkeypatch):
    import wavefamily.filament.rotating as rotating
    from wavefamily.cli import main

    def must_not_run(*a, **k):
        raise AssertionError("rotating_filament ran before the output folder was checked")

    monkeypatch.setattr(rotating, "rotating_filament", must_not_run)
    blocker = tmp_path / "file"
    blocker.write_text("x")
    # the --shape folder is a file: refused (exit 2) before any computing, with a one-line message
    assert main(["rotating", "--L", "60", "--shape", str(blocker / "s.csv")]) == 2
    err = capsys.readouterr().err
    assert "--shape" in err and "folder" in err and "Traceback" not in err
    monkeypatch.undo()
    assert main(["rotating", "--L", "8", "--max-seconds", "-1"]) == 2 and "max_seconds" in capsys.readouterr().err


def test_analytic_jacobians_match_finite_differences():
    from wavefamily.filament.rotating import planar_jac, planar_rhs, spatial_jac, spatial_rhs

    rng = np.random.default_rng(3)
    x = np.linspace(0, 1, 7)
    for n, rhs, jac, args in ((6, planar_rhs, planar_jac, (0.37, 8.0)), (12, spatial_rhs, spatial_jac, (0.41, 8.0, 0.3))):
        y = rng.normal(size=(n, x.size))
        J, dw, dL = jac(x, y, *args)[:3]
        eps = 1e-6
        for j in range(n):
            e = np.zeros((n, 1))
            e[j] = eps
            fd = (rhs(x, y + e, *args) - rhs(x, y - e, *args)) / (2 * eps)
            # central differences: O(eps^2 f''') ~ 1e-10 for these O(1..10) right sides
            np.testing.assert_allclose(J[:, j], fd, atol=1e-7)
        a = list(args)
        for k, d in ((0, dw), (1, dL)):
            ap, am = list(a), list(a)
            ap[k] += eps
            am[k] -= eps
            np.testing.assert_allclose(d, (rhs(x, y, *ap) - rhs(x, y, *am)) / (2 * eps), atol=1e-7)
        if n == 12:
            dh = jac(x, y, *args)[3]
            ap, am = list(a), list(a)
            ap[2] += eps
            am[2] -= eps
            np.testing.assert_allclose(dh, (rhs(x, y, *ap) - rhs(x, y, *am)) / (2 * eps), atol=1e-7)


@pytest.mark.slow
def test_helix_branch_meshes_stay_near_what_the_state_needs():
    # (slow: ~10 s) issue 14: along the helix branch at 64 links (L = 29.7, the figure's quick
    # level) the meshes grew step by step (rotating.adapted_mesh lets a mesh at most halve while
    # every corrector refines): 4524 nodes at h = 0.896 where a solve from a fresh uniform mesh
    # needs ~620 (and 60000 against 1216 at 128 links).  continuation._mesh lets a helix mesh
    # coarsen by up to HELIX_COARSEN.  Reference: the last state re-solved at fixed h from the
    # fresh uniform mesh (rotating._fresh_mesh, not the adapted one).  Bounds: the branch's
    # largest mesh within 5x the fresh solve's (measured 2042 against 620 nodes, 3.3x; before:
    # 4524, 7.3x), and Rc_mid, P' equal to 1e-7 relative (measured 1.3e-8, 5e-9: both at tol
    # 1e-6, whose error is ~tol/100).
    from wavefamily.filament.rotating import _Mode, _bvp, _result_from

    L = 64 / 10 ** (1 / 3)
    br = cont.helix_branch(cont.planar_at(L, FAST), 0.9, FAST,
                           cont.BranchOptions(ds=0.03, ds_max=0.06, ds_min=1e-5, weight=1.0))
    assert br.status is RotatingStatus.CONVERGED
    r = br.points[-1]
    mode = _Mode(model=SPATIAL, L=L, h=r.h, free=None, mj=int(np.argmax(np.abs(r.t[-1]))))
    fresh = _result_from(*_bvp(mode, r._sol, [r.omega], FAST), mode, FAST)
    assert fresh.ok
    assert br.max_nodes_used < 5 * fresh.n_nodes
    assert fresh.Rc_mid == pytest.approx(r.Rc_mid, rel=1e-7) and fresh.period == pytest.approx(r.period, rel=1e-7)
