"""Tests of wavefamily.selection: the far-field linearisation about the rotating circle, the
half-line end problems and the predicted approach of the finite filament to R_inf.

References: tests/data/selection_branch.json, the primary branch of the *full* finite filament
(wavefamily.filament.rotating_filament, Eq. R2, solve_bvp tol 1e-8, L = 15..60 step 0.25; made by
scripts/make_selection_reference.py; accuracy ~1e-11 relative, its `check` entries), which shares
no code path with the half-line solver except the right side of Eq. R2.
"""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from wavefamily._validate import ValidationError
from wavefamily.errors import SolverError
from wavefamily.filament.rotating import planar_rhs
from wavefamily.selection import (HalfLineOptions, HalfLineStatus, far_field, far_field_matrix, spatial_eigenvalues,
                                  tether_convergence, tether_problem)
from wavefamily.selection.approach import approach_exponents, matrix_pencil
from wavefamily.selection.linear import circle_state, reduced_rhs, reduced_state

DATA = Path(__file__).parent / "data" / "selection_branch.json"


@pytest.fixture(scope="module")
def branch():
    d = json.loads(DATA.read_text())
    a = np.array(d["rows"], dtype=float)
    return {"L": a[:, 0], "omega": a[:, 1], "period": a[:, 2], "Rc_mid": a[:, 3], "check": d["check"]}


def _window(br, key, lo, hi):
    sel = (br["L"] >= lo - 1e-9) & (br["L"] <= hi + 1e-9)
    return br[key][sel]


def _R_inf_from_branch(br, lo=30.0, hi=60.0):
    """R_inf = P'_inf / 2 pi from the finite filament: the nu = 0 amplitude of a 4-exponential
    matrix-pencil fit of P'(L) (constant + the three modes of Eq. A1), L in [lo, hi]."""
    nu, c, _ = matrix_pencil(_window(br, "period", lo, hi), 4, 0.25)
    i = int(np.argmin(np.abs(nu)))
    return float(c[i].real) / (2 * math.pi), nu


# ------------------------------------------------------------------------------------------
# the linearisation (S1)-(S4)


def test_reduced_system_is_eq_R2_in_polar_form(rng):
    # d/dsigma of reduced_state(y) along the flow of Eq. R2 (planar_rhs, the finite filament's
    # kernel) equals reduced_rhs: central differences with step 1e-5 (error ~1e-10 x third
    # derivatives O(1)), so 1e-8 absolute.
    for _ in range(5):
        y = np.array([rng.uniform(-3, 3), rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1),
                      rng.uniform(0.5, 3), rng.uniform(0.5, 3)])
        om = rng.uniform(0.1, 1.0)
        f = lambda v: planar_rhs(0.0, v[:, None], om, 1.0)[:, 0]  # noqa: E731
        # chain rule: d z/d sigma = (d z/d y) f(y), by a central difference along f
        h = 1e-5
        dz = (reduced_state((y + h * f(y))[:, None]) - reduced_state((y - h * f(y))[:, None]))[:, 0] / (2 * h)
        assert np.allclose(dz, reduced_rhs(reduced_state(y[:, None])[:, 0], om), atol=1e-8)


@pytest.mark.parametrize("R", [1.0, 2.7232579845, 4.945, 10.0])
def test_circle_is_fixed_point_and_S2_is_its_jacobian(R):
    z = circle_state(R)
    assert np.allclose(reduced_rhs(z, 1.0 / R), 0.0, atol=1e-15)
    # central-difference Jacobian of (S1), step 1e-6: truncation ~1e-12, rounding ~1e-10
    J = np.empty((5, 5))
    for j in range(5):
        e = np.zeros(5)
        e[j] = 1e-6
        J[:, j] = (reduced_rhs(z + e, 1.0 / R) - reduced_rhs(z - e, 1.0 / R)) / 2e-6
    assert np.allclose(J, far_field_matrix(R), atol=1e-8)


@pytest.mark.parametrize("R", [0.8, 2.7232579845, 4.945, 6.585, 20.0])
def test_spatial_eigenvalues_closed_form(R):
    mu = spatial_eigenvalues(R)
    # (a) they are the eigenvalues of (S2) (LAPACK, independent of the polynomial): 1e-10
    ev = np.linalg.eigvals(far_field_matrix(R))
    assert np.allclose(np.sort_complex(mu), np.sort_complex(ev), atol=1e-10)
    # (b) each solves (S4) beta q (1 + q^2)^2 = 1 - q^2 with q = R mu (relative 1e-12)
    q = R * mu
    assert np.allclose(q * (1 + q**2) ** 2 / R**3, 1 - q**2, atol=1e-12 * np.max(np.abs(q)) ** 5)
    # (c) the split that makes the tether problem well posed: 2 decaying, 3 growing modes
    ff = far_field(R)
    assert (ff.n_stable, ff.n_unstable) == (2, 3)
    assert ff.unstable_rows.shape == (3, 5) and ff.stable_rows.shape == (2, 5)
    # (d) the projectors annihilate the other subspace: W V = I to rounding
    assert np.allclose(ff.W @ ff.V, np.eye(5), atol=1e-10)
    Vs = ff.V[:, ff.mu.real < 0]
    assert np.allclose(ff.unstable_rows @ Vs, 0.0, atol=1e-10)


def test_eigenvalues_at_R_inf_and_large_R_limit():
    # the numbers quoted in docs/selection.md, from the quintic (S3) by np.roots + Newton,
    # checked against eig of (S2) above; here to the 1e-8 of the printed digits
    mu = spatial_eigenvalues(2.7232579845)
    assert np.allclose(mu.real, [-0.82268684, -0.41833281, 0.33756114, 0.45172925, 0.45172925], atol=1e-8)
    assert np.isclose(abs(mu[-1].imag), 0.97807124, atol=1e-8)
    # beta -> 0: q -> +-1 (mu R -> +-1) and mu^3 -> -1 (the bending modes); the corrections are
    # O(R^-3) in q, so at R = 1000 they are < 1e-8 (2e-3 allowed in mu^3 for the O(1/R) terms)
    mu = spatial_eigenvalues(1000.0)
    slow = mu[np.abs(mu) < 0.1]
    assert np.allclose(np.sort(slow.real) * 1000.0, [-1.0, 1.0], atol=1e-5)
    fast = mu[np.abs(mu) > 0.1]
    assert np.allclose(fast**3, -1.0, atol=2e-3)


def test_symbolic_check_can_fail():
    # the sympy derivation of (S1)-(S4) joins check-symbolic (every identity must pass, tested in
    # test_symbolic.py); here: a wrong coefficient in (S3) is caught by the same verifier
    import sympy as sp

    from wavefamily.symbolic import verify

    R, mu = sp.Symbol("R", positive=True), sp.Symbol("mu")
    J = sp.Matrix([[0, 1, 0, 0, 0], [-1 / R**2, 0, 1, 0, 0], [0, 0, 0, -1, 0], [0, 1, 0, 0, 1 / R],
                   [-1 / R, 0, 0, -1 / R, 0]])
    good = mu**5 + 2 * mu**3 / R**2 + mu**2 + mu / R**4 - 1 / R**2
    det = (mu * sp.eye(5) - J).det(method="berkowitz")
    assert verify("S3", det - good).passed
    assert not verify("S3 wrong", det - (good + mu**3 / R**2)).passed


# ------------------------------------------------------------------------------------------
# how the finite filament approaches R_inf (against the full continuation)


def test_reference_data_accuracy(branch):
    # the stored branch against one tol-1e-9 solve at L = 20, 40, 60 (made by the script): the
    # tol-1e-8 data are accurate to 1e-9 relative (docs/filament.md: ~tol/100 .. tol/1000), and
    # the continuation from onset reproduces the stored sweep (chained solves) to 1e-9
    assert [c["L"] for c in branch["check"]] == [20.0, 40.0, 60.0]
    for c in branch["check"]:
        assert c["status"] == "CONVERGED" and c["reproduced_rel_omega"] < 1e-9
        assert c["rel_err_omega"] < 1e-9 and c["rel_err_Rc_mid"] < 1e-9


def test_period_approach_exponents_match_fit(branch):
    # Eq. (A1): P'(L) - P'_inf has exactly the exponents -mu_r, -mu_c, -conj(mu_c) of the growing
    # far-field modes.  Guess-free 4-exponential matrix-pencil fits of the continuation's P'(L)
    # on L in [15, 40] and [30, 60] must reproduce them to 1% (the bar; observed 0.05%
    # and 0.005%: the neglected second-order terms decay like exp(-0.76 L)).
    R_inf, _ = _R_inf_from_branch(branch)
    ex = approach_exponents(R_inf)
    for lo, hi, tol in [(15.0, 40.0, 1e-2), (30.0, 60.0, 1e-3)]:
        nu, _, sv = matrix_pencil(_window(branch, "period", lo, hi), 4, 0.25)
        assert sv[4] < 1e-3 * sv[3]  # the data hold 4 exponentials: a gap in the singular values
        decaying = nu[np.abs(nu) > 1e-3]
        real_mode = decaying[np.abs(decaying.imag) < 1e-9]
        pair = decaying[decaying.imag > 1e-3]
        assert real_mode.size == 1 and pair.size == 1
        assert abs(real_mode[0].real / ex.period[0].real - 1) < tol      # mu_r = 0.33756
        assert abs(pair[0].real / ex.period[1].real - 1) < tol           # kappa = Re mu_c = 0.45173
        assert abs(pair[0].imag / ex.k - 1) < tol                        # k = Im mu_c = 0.97807


def test_Rc_mid_oscillation_matches_half_rates(branch):
    # Eq. (A2): the damped oscillation of Rc_mid(L) about R_inf is the free end's complex pair
    # seen at distance L/2: decay Re(mu_c)/2 = 0.22586, wavenumber Im(mu_c)/2 = 0.48904.  An
    # 8-exponential pencil of Rc_mid on L in [25, 60] finds the pair to 1% (observed 0.03%); the
    # slower real terms exp(-0.169 L) and exp(-0.209 L) are too close to separate by a free fit
    # (they merge into one exponent between them, checked below).
    R_inf, _ = _R_inf_from_branch(branch)
    ex = approach_exponents(R_inf)
    pair_pred = ex.Rc_mid[np.abs(ex.Rc_mid.imag) > 0.3][0]
    nu, _, _ = matrix_pencil(_window(branch, "Rc_mid", 25.0, 60.0), 8, 0.25)
    osc = nu[(nu.imag > 0.3) & (nu.imag < 0.7)]
    assert osc.size == 1
    assert abs(osc[0].real / pair_pred.real - 1) < 1e-2
    assert abs(osc[0].imag / abs(pair_pred.imag) - 1) < 1e-2
    slow = nu[(np.abs(nu.imag) < 1e-6) & (np.abs(nu) > 1e-3) & (np.abs(nu) < 0.3)]
    assert slow.size >= 1 and np.all((slow.real < -0.1688 + 0.01) & (slow.real > -0.2092 - 0.01))


def test_R_inf_reference_from_branch(branch):
    # the sharper reference: P'_inf from pencil fits on three windows agrees to 1e-8 (the
    # windows' residual terms differ: exp(-0.34 * 20) * 1e-2 ~ 1e-5 relative shrinks to ~1e-11)
    R1, _ = _R_inf_from_branch(branch, 30.0, 60.0)
    R2, _ = _R_inf_from_branch(branch, 25.0, 50.0)
    R3, _ = _R_inf_from_branch(branch, 35.0, 60.0)
    assert abs(R1 - R2) < 1e-8 and abs(R1 - R3) < 1e-8
    # and it lies within the documented R_inf = 2.723258 +- 1.4e-5
    assert abs(R1 - 2.723258) < 1.4e-5


# ------------------------------------------------------------------------------------------
# the tether problem has R as eigenvalue


def test_tether_problem_gives_R_inf(branch):
    # S = 12 from the crude spiral guess (no finite-filament input): the truncation error is
    # ~1e-8 (tether_convergence: 2.8e-7 at S = 10, 1.2e-9 at S = 15), so 1e-6 against the
    # continuation's R_inf (the bar), and the far end is on the circle
    R_ref, _ = _R_inf_from_branch(branch)
    res = tether_problem(12.0, 2.72, options=HalfLineOptions(tol=1e-7))
    assert res.ok and res.problem == "tether"
    assert abs(res.R - R_ref) < 1e-6
    assert res.far_deviation < 5e-3
    assert abs(res.omega * res.R - 1) < 1e-15
    # hinge conditions hold on the solution
    y0 = res.state(np.array([0.0]))[:, 0]
    assert np.allclose(y0[[0, 1, 4, 5]], 0.0, atol=1e-9)


def test_half_line_input_validation():
    with pytest.raises(ValidationError, match="S must be"):
        tether_problem(-1.0)
    with pytest.raises(ValidationError, match="R_guess"):
        tether_problem(10.0, float("nan"))
    with pytest.raises(ValidationError, match="tol"):
        HalfLineOptions(tol=0.5)
    with pytest.raises(ValidationError):
        far_field_matrix(0.0)
    with pytest.raises(ValueError, match="guess"):
        tether_problem(10.0, guess=42)


def test_tether_failure_is_reported_not_raised_bare():
    # a 4-node-per-length mesh cap the solver cannot meet: MESH_LIMIT, as SolverError with the
    # result attached, or returned with raise_on_failure=False
    opts = HalfLineOptions(tol=1e-10, max_nodes=100)
    with pytest.raises(SolverError) as e:
        tether_problem(8.0, 2.72, options=opts)
    assert e.value.result.status in (HalfLineStatus.MESH_LIMIT, HalfLineStatus.SINGULAR)
    res = tether_problem(8.0, 2.72, options=opts, raise_on_failure=False)
    assert not res.ok and math.isnan(res.R)


# ------------------------------------------------------------------------------------------
# slow: convergence in S, the free end, the further branches


@pytest.mark.slow
def test_tether_convergence_in_S(branch):
    # R(S) converges exponentially in the truncation length (observed ~exp(-1.1 S)); S >= 25
    # agree to 1e-12 among themselves and to 1e-9 with the continuation's pencil R_inf (whose
    # window spread is ~1e-9)
    R_ref, _ = _R_inf_from_branch(branch)
    res = tether_convergence((10.0, 15.0, 20.0, 25.0, 30.0))
    assert all(r.ok for r in res)
    R = np.array([r.R for r in res])
    err = np.abs(R - R[-1])
    assert err[0] > err[1] > err[2] > 0 and err[3] < 1e-12
    assert abs(R[-1] - R_ref) < 1e-9


@pytest.mark.slow
def test_free_end_adapts_to_any_R():
    # the free-end problem (6 conditions, 6 unknowns, R given) has a solution for R = 2.0, R_inf
    # and 3.0 alike: it selects nothing
    from wavefamily.selection import free_end_problem

    S = 25.0

    def circle_guess(R):
        def g(x):
            s = (np.asarray(x) - 1) * S
            ph = -(s + S) / R
            return np.vstack([-math.pi / 2 + ph, np.full_like(s, -1 / R), 0 * s, 0 * s, R * np.cos(ph), R * np.sin(ph)])
        return g

    for R in (2.0, 2.7232579845, 3.0):
        res = free_end_problem(R, S, guess=circle_guess(R))
        assert res.ok and res.far_deviation < 1e-3
        yb = res.state(np.array([0.0]))[:, 0]
        assert np.allclose(yb[1:4], 0.0, atol=1e-9)


def test_convergence_sweep_honours_its_budget():
    # a wall-time budget already spent: the sweep stops before any solve, with status BUDGET
    from wavefamily._validate import Budget

    out = tether_convergence((10.0, 20.0), budget=Budget(max_seconds=1e-9))
    assert len(out) == 1 and out[0].status is HalfLineStatus.BUDGET and not out[0].ok


def test_collocation_estimate_input_validation():
    from wavefamily.selection.estimate import collocation_estimate

    with pytest.raises(ValidationError, match="n must be"):
        collocation_estimate(2)
    with pytest.raises(ValidationError, match="S must be"):
        collocation_estimate(6, 100.0)


@pytest.mark.slow
def test_low_order_estimate(branch):
    # degree-6 Chebyshev collocation on [0, 3] (continued from n = 4, 5): R within 1% of R_inf
    # (observed -0.55%); at S = 6 and n = 16 it converges to solve_bvp's R(S = 6) (two
    # discretisations of the same truncated problem) to 1e-5 (observed 2.7e-6, the n-error)
    from wavefamily.selection.estimate import collocation_estimate

    R_ref, _ = _R_inf_from_branch(branch)
    g = None
    for n in (4, 5, 6):
        g = collocation_estimate(n, 3.0, guess=g)
    assert abs(g.R / R_ref - 1) < 1e-2
    g = None
    for n in (4, 5, 6, 8, 10, 12, 16):
        g = collocation_estimate(n, 6.0, guess=g)
    bvp6 = tether_problem(6.0)
    assert abs(g.R - bvp6.R) < 1e-5


@pytest.mark.slow
def test_second_eigenvalue_is_the_second_branch():
    # the tether problem from the spiral with R_guess = 4.9 converges to R_2; against the
    # finite filament's branch born at the 2nd zero of D, continued to L = 40: its P'/2pi
    # approaches R_2 like exp(-0.199 L) (the slow growing mode at R_2), 3.5e-4 x O(1) at L = 40,
    # so 1e-3; and R_2 is converged in S to 1e-10 between S = 40 and 50
    from wavefamily.filament import RotatingOptions
    from wavefamily.filament.continuation import planar_branch

    first = tether_problem(12.0, 4.9)
    res = tether_convergence((30.0, 40.0, 50.0), guess=first)
    assert all(r.ok for r in res)
    assert abs(res[-1].R - res[-2].R) < 1e-10
    R2 = res[-1].R
    assert abs(R2 - 4.945) < 1e-3
    br = planar_branch(40.0, RotatingOptions(tol=1e-7), root=2)
    assert abs(br.points[-1].period / (2 * math.pi) - R2) < 1e-3
    # and the far field of R_2 has the same 2 + 3 split
    assert (far_field(R2).n_stable, far_field(R2).n_unstable) == (2, 3)


# ------------------------------------------------------------------------------------------
# h > 0: the helical far field


@pytest.mark.parametrize("h", [0.0, 0.1, 0.5, 0.9])
def test_helix_with_alpha_h_is_the_far_field_of_eq_R3(h):
    # the closed-form helix (t_z = h, Omega a = sqrt(1 - h^2), m, F of wavefamily.selection.helix)
    # is a fixed point of Eq. R3 in the frame that follows the polar angle: its sigma-derivative,
    # from Eq. R3's own kernel plus the frame rotation, vanishes to rounding
    from wavefamily.selection.helix import _reduced_rhs, helix_state

    om = math.sqrt(1 - h * h) / 2.8
    X = helix_state(om, h)
    assert X[3] == h  # alpha = t_z = h
    assert np.max(np.abs(_reduced_rhs(X, om, h))) < 1e-14
    # a helix with another pitch is not: t_z - h = F_z' != 0 (the exact argument for alpha = h)
    Xb = X.copy()
    w2 = math.sqrt(1 - (h + 0.05) ** 2)
    Xb[2], Xb[3] = -w2, h + 0.05
    assert np.max(np.abs(_reduced_rhs(Xb, om, h))) > 1e-3


def test_helical_far_field_counts():
    # at h = 0 the 10 reduced spatial eigenvalues are the 5 planar ones (S3), 2 zeros (the
    # invariants |t| = 1, m.t = 0) and 3 out-of-plane ones; for h in (0, 0.9] the split stays
    # 5 growing, so the tether problem keeps 8 + 5 = 13 conditions for 12 states + Omega.
    # Tolerance 1e-7: central-difference Jacobian (step 1e-6: truncation 1e-12, rounding 1e-10,
    # amplified by the eigenvector conditioning)
    from wavefamily.selection.helix import helix_far_field

    R = 2.7232579845
    lam, rows, _ = helix_far_field(1 / R, 0.0)
    planar = spatial_eigenvalues(R)
    for mu in planar:
        assert np.min(np.abs(lam - mu)) < 1e-7
    assert np.sum(np.abs(lam) < 1e-7) == 2
    assert rows.shape == (5, 10)
    for h in (0.3, 0.6, 0.9):
        lam, rows, _ = helix_far_field(math.sqrt(1 - h * h) / R, h)
        assert rows.shape == (5, 10) and np.sum(lam.real > 1e-6) == 5


@pytest.mark.slow
def test_helical_tether_problem_against_finite_filament():
    # the helical tether problem (S = 20) continued to h = 0.3 against the full filament's
    # helical branch at 128 links (L = 59.412; tests/data/selection_helix.json, tol 1e-7): P'
    # is global (finite-size ~1e-9 at L = 59, scripts/selection_helix.py) and the S = 20
    # truncation error is 1.3e-10 at h = 0.3, so 1e-7; Rc_mid is local (its finite-size tail
    # ~exp(-0.17 L/2) x O(1): observed 4e-5), so 1e-3
    from wavefamily.selection import helix_tether_branch

    ref = json.loads((Path(__file__).parent / "data" / "selection_helix.json").read_text())
    fil = {(int(r[0]), round(r[2], 2)): r for r in ref["rows"]}
    br = helix_tether_branch([0.1, 0.2, 0.3], 20.0)
    assert len(br) == 3 and all(r.ok for r in br)
    for r in br:
        f = fil[(128, round(r.h, 2))]
        assert r.alpha == r.h and r.n_unstable == 5
        assert abs(r.period / f[4] - 1) < 1e-7
        assert abs(r.Rc / f[5] - 1) < 1e-3


@pytest.mark.slow
def test_matched_half_lines_predict_R_of_L(branch):
    # no fit: the tether problem on [0, L/2] with the free-end tail's growing-mode components at
    # L/2 (approach.matched_radius) predicts P'(L)/2pi - R_inf of the full filament; the neglected
    # products of the two tails are ~exp(-0.21 L) relative (1.5e-2 at L = 20, observed 4e-4), so
    # 5e-3 at L = 20 and 30
    from wavefamily.selection import free_end_problem
    from wavefamily.selection.approach import matched_radius

    R = tether_problem(20.0).R
    S = 25.0

    def circle_guess(x):
        s = (np.asarray(x) - 1) * S
        ph = -(s + S) / R
        return np.vstack([-math.pi / 2 + ph, np.full_like(s, -1 / R), 0 * s, 0 * s, R * np.cos(ph), R * np.sin(ph)])

    free = free_end_problem(R, S, guess=circle_guess)
    for L in (20.0, 30.0):
        m = matched_radius(L, free)
        i = int(np.argmin(np.abs(branch["L"] - L)))
        dR_full = branch["period"][i] / (2 * math.pi) - R
        assert abs((m.R - R) / dR_full - 1) < 5e-3
