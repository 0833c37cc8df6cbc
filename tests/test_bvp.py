"""solve_wave: the travelling-wave BVP of Eq. sphericalmotion + Eq. alpha_constraint."""

import math

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

from bvp_reference import alpha_planar_ref
from wavefamily.bvp import WaveOptions, WaveStatus, shooting_jacobian, solve_wave
from wavefamily.bvp.guesses import pendulum_rhs, pq_bifurcation_alpha, pq_guess, rotation_number
from wavefamily.bvp.problem import WaveFamily, parse_family, wave_rhs
from wavefamily.errors import SolverError

TOL = 1e-8


@pytest.fixture(scope="module")
def planar():
    # one solve per (family, E/g) shared by the tests below (each ~1 s)
    out = {}
    for fam, e in [("librating", -0.5), ("librating", 0.3), ("librating", 0.9), ("rotating", 1.5), ("rotating", 3.0)]:
        out[(fam, e)] = solve_wave(fam, energy_ratio=e, options=WaveOptions(tol=TOL))
    return out


def test_tension_elimination_symbolic():
    # Eq. sphericalmotion w'' = T w - g k; on |w| = 1: w.w' = 0 and w.w'' = -|w'|^2, so dotting
    # with w gives -|w'|^2 = T - g w_z.  Check with sympy on a generic curve on the sphere.
    t = sp.symbols("t")
    th, ph = sp.Function("th")(t), sp.Function("ph")(t)
    g = sp.symbols("g")
    w = sp.Matrix([sp.sin(th) * sp.cos(ph), sp.sin(th) * sp.sin(ph), -sp.cos(th)])
    wd, wdd = w.diff(t), w.diff(t, 2)
    T = g * w[2] - wd.dot(wd)
    # the component of (w'' - T w + g k) along w vanishes identically with this T
    expr = sp.simplify((wdd - T * w + g * sp.Matrix([0, 0, 1])).dot(w))
    assert expr == 0


@pytest.mark.parametrize("key", [("librating", -0.5), ("librating", 0.3), ("librating", 0.9),
                                 ("rotating", 1.5), ("rotating", 3.0)])
def test_planar_alpha_against_quadrature(planar, key):
    s = planar[key]
    assert s.status is WaveStatus.SUCCESS
    ref = alpha_planar_ref(key[1])
    # tol 1e-8 on the collocation residual gives alpha to ~1e-10 (work-precision table in
    # docs/bvp.md); 1e-8 relative is the requirement
    assert abs(s.alpha - ref) <= 1e-8 * abs(ref)
    # the E/g condition is imposed at xi = 0; the mean over the orbit is conserved to ~tol
    assert abs(s.energy_ratio - key[1]) <= 1e-7 * max(1.0, abs(key[1]))


def test_planar_invariants_and_unfolding(planar):
    for s in planar.values():
        # the unfolding parameter must come out zero: its scale is 1/xi at period 1, and it is
        # set by the discretisation error (~tol)
        assert abs(s.beta) < 1e-9
        assert s.gamma == 0.0
        # |w| = 1 held by the damped off-sphere mode to the collocation error
        assert s.norm_w_error < 1e-8
        # <w> along k: exactly by planarity (w_y = 0) and by the reflection symmetry (w_x)
        assert abs(s.mean_w[0]) < 1e-9 and abs(s.mean_w[1]) < 1e-12
        # integral constraint: the quadrature state equals Simpson on the interpolant
        assert s.constraint_error < 1e-9
        # energy conserved over the orbit, L_z = 0 for a planar orbit
        assert s.energy_drift < 1e-7
        assert abs(s.Lz) < 1e-12
        assert s.closure_error < 1e-8
        assert s.period == 1.0 and math.isclose(s.period_natural, math.sqrt(s.g))


def test_planar_cost(planar):
    # cost is part of the contract: Newton converges in a handful of iterations from the IVP
    # guess and the mesh stays far below max_nodes
    for s in planar.values():
        assert s.niter <= 10
        assert s.nodes < 10000
        assert s.nfev < 400


def test_scale_invariance_natural_period(planar):
    # Sec. Scale Invariant Family: the period in natural units (g = 1) is sqrt(g) at period 1;
    # compare with an IVP of theta'' = -sin theta from the turning point (independent)
    s = planar[("librating", 0.3)]
    th = math.acos(-0.3)

    def ev(t, y):
        return y[1]

    ev.direction = 1.0
    ev.terminal = True
    r = solve_ivp(lambda t, y: [y[1], -math.sin(y[0])], (0, 50), [th, 0.0], events=ev, rtol=1e-12, atol=1e-12)
    assert abs(2 * r.t_events[0][0] - s.period_natural) < 1e-7 * s.period_natural


@pytest.mark.parametrize("alpha", [-0.8, -0.5, -0.2, 0.4])
def test_helix_exact(alpha):
    # circular orbit at height alpha (Sec. Circular Orbits): with period 1, Omega = 2 pi,
    # T = -Omega^2, g = -Omega^2 alpha, E/g = (3 alpha^2 - 1) / (2 alpha), L_z = Omega (1 - alpha^2)
    s = solve_wave("helix", alpha=alpha, options=WaveOptions(tol=TOL))
    om = 2 * math.pi
    assert abs(s.g - (-om * om * alpha)) < 1e-7 * om * om
    assert abs(s.energy_ratio - (3 * alpha**2 - 1) / (2 * alpha)) < 1e-7
    assert abs(s.Lz - om * (1 - alpha**2)) < 1e-7
    assert abs(s.alpha - alpha) < 1e-12
    assert np.all(np.abs(s.tension(s.x) + om * om) < 1e-6 * om * om)
    assert abs(s.beta) < 1e-9 and s.norm_w_error < 1e-9


def _sv(J):
    return np.linalg.svd(J, compute_uv=False)


@pytest.mark.parametrize("fam,kw", [("librating", dict(energy_ratio=0.3)), ("rotating", dict(energy_ratio=3.0)),
                                    ("helix", dict(alpha=-0.5))])
def test_jacobian_regular_and_plain_problem_singular(fam, kw):
    s = solve_wave(fam, options=WaveOptions(tol=1e-6), **kw)
    J = shooting_jacobian(s)
    sv = _sv(J)
    # regular: the smallest singular value is O(1e-3) of the largest (measured 2e-4 .. 3e-4);
    # a degenerate formulation gives ~1e-10 (rounding of the central differences)
    assert sv[-1] / sv[0] > 1e-5
    # the plain periodic BVP (no unfolding parameter beta, no shift phase condition) is
    # square and singular: remove the beta column and the phase row
    ncol = J.shape[1]
    phase_row = 9  # rows: 6 periodicity (or planarity), 3 q(0) = 0, then the (first) phase condition
    beta_col = 10
    keep_rows = [i for i in range(J.shape[0]) if i != phase_row]
    keep_cols = [j for j in range(ncol) if j != beta_col]
    sv_plain = _sv(J[np.ix_(keep_rows, keep_cols)])
    assert sv_plain[-1] / sv_plain[0] < 1e-8


def test_pq_wave_closed_nonplanar_along_k():
    fam = parse_family("2/3")
    guess = pq_guess(fam)
    s = solve_wave(fam, alpha=guess.alpha, guess=guess, options=WaveOptions(tol=1e-8))
    assert s.status is WaveStatus.SUCCESS
    # neither flat nor helical: L_z != 0 and the height oscillates
    assert s.Lz_natural > 0.1
    assert np.ptp(s.y[2]) > 0.1
    # <w> along k: <w_x>, <w_y> vanish by the 3-fold rotation symmetry of a (2, 3) orbit
    assert abs(s.mean_w[0]) < 1e-8 and abs(s.mean_w[1]) < 1e-8
    # both unfolding parameters vanish (energy and L_z)
    assert abs(s.beta) < 1e-8 and abs(s.gamma) < 1e-8
    # independent check by shooting: the guess is a brentq-closed IVP orbit (rtol 1e-11)
    assert abs(s.energy_ratio - guess.energy_ratio) < 1e-7
    assert abs(s.g - guess.g) < 1e-6 * guess.g
    # integrate the BVP's initial state with DOP853: the orbit closes after xi = 1 ...
    y0 = s.y[:6, 0]
    r = solve_ivp(lambda t, y: pendulum_rhs(t, y, s.g), (0, 1), y0, method="DOP853", rtol=1e-12, atol=1e-12)
    assert np.max(np.abs(r.y[:, -1] - y0)) < 1e-6 * np.max(np.abs(y0))
    # ... and the rotation number per height oscillation is p/q
    th_a = math.acos(-s.y[2, 0])
    zmin = s.sol(np.linspace(0, 1 / 3, 2001))[2].min()
    R, _, _ = rotation_number(th_a, math.acos(-zmin))
    assert abs(R - 2 / 3) < 1e-5
    J = shooting_jacobian(s)
    sv = _sv(J)
    assert sv[-1] / sv[0] > 1e-6


# slow (3-9 s each idle): the (p, q) path is in the default run through test_pq_wave_closed_nonplanar_along_k (2/3)
@pytest.mark.slow
@pytest.mark.parametrize("name", ["3/4", "3/5", "4/5"])
def test_more_pq_families(name):
    # a few more (p, q) waves: closed after q oscillations and p turns, <w> along k
    fam = parse_family(name)
    guess = pq_guess(fam)
    s = solve_wave(fam, alpha=guess.alpha, guess=guess, options=WaveOptions(tol=1e-7))
    assert s.status is WaveStatus.SUCCESS
    assert abs(s.mean_w[0]) < 1e-8 and abs(s.mean_w[1]) < 1e-8  # q-fold rotation symmetry
    assert abs(s.beta) < 1e-7 and abs(s.gamma) < 1e-7
    assert s.Lz_natural > 0.1 and np.ptp(s.y[2]) > 0.1  # neither helical nor flat
    # shooting reference (brentq-closed IVP orbit) agrees on the scale-free E/g
    assert abs(s.energy_ratio - guess.energy_ratio) < 1e-6
    # the azimuth advances p turns over the period: count the unwrapped angle of w_perp
    xi = np.linspace(0, 1, 20001)
    W = s.sol(xi)
    turns = (np.unwrap(np.arctan2(W[1], W[0]))[-1] - math.atan2(W[1, 0], W[0, 0])) / (2 * math.pi)
    assert abs(turns - fam.p) < 1e-6
    # and the height oscillates q times (q maxima of w_z per period)
    z = W[2]
    maxima = np.sum((z[1:-1] > z[:-2]) & (z[1:-1] >= z[2:]))
    assert maxima + (z[0] >= z[1]) == fam.q


@pytest.mark.parametrize("e", [-0.5, 0.3, 0.9, 1.5, 3.0, 10.0])
def test_paper_elliptic_forms_are_alpha(planar, e):
    # Erratum: Eqs. avecosthetaEllipticBounded / avecosthetaElliptic as printed evaluate to
    # <w_z> = alpha = -<cos theta> (theta from -k), not to <cos theta>
    from wavefamily.figures.wave_shapes import _paper_alpha

    printed = _paper_alpha(e)
    minus_cos = alpha_planar_ref(e)  # quadrature of -<cos theta>
    assert abs(printed - minus_cos) < 1e-12 * max(1.0, abs(minus_cos))
    assert abs(printed + minus_cos) > 0.05  # and it is not +<cos theta>
    key = ("librating" if e < 1 else "rotating", e)
    if key in planar:
        assert abs(planar[key].alpha - printed) < 1e-8 * abs(printed)


def test_pq_bifurcation_alpha():
    # small oscillations about the conical pendulum: omega_r^2 / Omega^2 = 1 + 3 cos^2 theta0;
    # check against an IVP rotation number of a tiny oscillation about the helix at alpha*
    a = pq_bifurcation_alpha(2, 3)
    th0 = math.acos(-a)
    R, _, _ = rotation_number(th0 + 1e-4, th0 - 1e-4)
    assert abs(R - 2 / 3) < 1e-6


def test_unfolded_rhs_reduces_to_sphericalmotion(rng):
    # on |w| = 1, w.v = 0 and beta = gamma = 0 the rhs is w'' = (g w_z - |v|^2) w - g k
    w = rng.normal(size=(3, 5))
    w /= np.linalg.norm(w, axis=0)
    v = rng.normal(size=(3, 5))
    v -= np.sum(v * w, axis=0) * w
    y = np.vstack([w, v, np.zeros((3, 5))])
    g = 1.7
    f = wave_rhs(np.zeros(5), y, np.array([g, 0.0, 0.0, 0.3]), True)
    T = g * w[2] - np.sum(v * v, axis=0)
    expect = T * w - g * np.array([0, 0, 1.0])[:, None]
    assert np.allclose(f[3:6], expect, rtol=0, atol=1e-14)
    assert np.allclose(f[6:9], w, rtol=0, atol=0)
    # the inputs are not modified (pure kernel)
    assert np.array_equal(y[:3], w)


def test_failure_max_nodes_raises_with_result():
    opts = WaveOptions(tol=1e-10, max_nodes=60, nodes=20)
    with pytest.raises(SolverError) as exc:
        solve_wave("librating", energy_ratio=0.5, options=opts)
    res = exc.value.result
    assert res.status is WaveStatus.MAX_NODES
    assert "max_nodes" in res.message
    # option to return instead of raising
    res2 = solve_wave("librating", energy_ratio=0.5,
                      options=WaveOptions(tol=1e-10, max_nodes=60, nodes=20, raise_on_failure=False))
    assert res2.status is WaveStatus.MAX_NODES and not res2.status.ok


def test_failure_singular_jacobian():
    # a guess of the straight filament (w = -k, v = 0: the equilibrium) for the librating
    # family in the 9-state sphere form: the phase and E/g conditions are degenerate there (the
    # 4-state pendulum form converges from it: its E/g condition pushes theta(0) off 0)
    from wavefamily.bvp.guesses import Guess

    x = np.linspace(0, 1, 30)
    y = np.zeros((9, 30))
    y[2] = -1.0
    y[8] = -x
    g = Guess(x=x, y=y, g=39.0, alpha=-1.0, energy_ratio=-1.0)
    res = solve_wave("librating", energy_ratio=0.2, guess=g,
                     options=WaveOptions(raise_on_failure=False, formulation="sphere"))
    assert res.status is WaveStatus.SINGULAR_JACOBIAN
    assert "singular Jacobian" in res.message
    with pytest.raises(SolverError, match="SINGULAR_JACOBIAN"):
        solve_wave("librating", energy_ratio=0.2, guess=g, options=WaveOptions(formulation="sphere"))
    # the pendulum form converges from it to the trivial g = 0 "orbit": refused as DEGENERATE
    r4 = solve_wave("librating", energy_ratio=0.2, guess=g,
                    options=WaveOptions(raise_on_failure=False, formulation="pendulum"))
    assert r4.status is WaveStatus.DEGENERATE and r4.g == 0.0


def test_failure_nonfinite_guess():
    # a NaN in the guess: reported as NONFINITE, never returned as a "solution"
    from wavefamily.bvp.guesses import Guess, planar_guess

    g = planar_guess("librating", 0.2)
    y = g.y.copy()
    y[0, 5] = np.nan
    res = solve_wave("librating", energy_ratio=0.2, guess=Guess(g.x, y, g.g, g.alpha, g.energy_ratio),
                     options=WaveOptions(raise_on_failure=False))
    assert res.status is WaveStatus.NONFINITE
    with pytest.raises(SolverError):
        res.sol(np.array([0.5]))


def test_post_checks_fire():
    # the unfolding and |w| = 1 checks are real: with absurdly tight bounds they fail
    r = solve_wave("rotating", energy_ratio=3.0,
                   options=WaveOptions(tol=1e-6, unfold_tol=1e-30, raise_on_failure=False, formulation="sphere"))
    assert r.status is WaveStatus.UNFOLDING_NONZERO
    r = solve_wave("rotating", energy_ratio=3.0,
                   options=WaveOptions(tol=1e-6, constraint_tol=1e-30, raise_on_failure=False))
    assert r.status is WaveStatus.CONSTRAINT_VIOLATED


@pytest.mark.parametrize("kw,match", [
    (dict(family="librating", energy_ratio=1.5), r"energy_ratio must be .* in \(-1, 1\)"),
    (dict(family="rotating", energy_ratio=0.5), r"energy_ratio must be .* in \(1, 1e\+300\]"),
    (dict(family="rotating", energy_ratio=float("inf")), "energy_ratio must be a finite"),
    (dict(family="rotating", energy_ratio="2"), "energy_ratio must be a finite real"),
    (dict(family="librating", alpha=1.0), r"alpha must be .* in \(-1, 1\)"),
    (dict(family="librating", alpha=float("nan")), "alpha must be a finite"),
    (dict(family="rotating", alpha=-0.2), r"alpha must be in \(2.5e-301, 0.898758\) on the rotating branch"),
    (dict(family="rotating", alpha=0.95), "beyond the branch maximum"),
    (dict(family="librating", alpha=0.95), r"in \(-1, 0.900504\) on the librating branch"),
    (dict(family="helix", alpha=0.0), "degenerate"),
    (dict(family="librating"), "exactly one"),
    (dict(family="librating", alpha=0.1, energy_ratio=0.1), "exactly one"),
    (dict(family="wobbly", alpha=0.1), "family must be one of"),
    (dict(family=3, alpha=0.1), "family must be"),
    (dict(family="2/3", alpha=0.1), "need a starting guess"),
    (dict(family="helix", alpha=0.5, options=WaveOptions(formulation="pendulum")), "the pendulum form is planar"),
])
def test_bad_input(kw, match):
    # every refusal is a ValidationError (a ValueError) naming the parameter and what is valid,
    # raised before any solving
    from wavefamily._validate import ValidationError

    fam = kw.pop("family")
    with pytest.raises(ValidationError, match=match):
        solve_wave(fam, **kw)


@pytest.mark.parametrize("bad,match", [("1/3", "1/2 < p/q < 1"), ("2/4", "coprime"), ("a/b", "integers"),
                                       ("1/1", "q >= 2")])
def test_bad_pq(bad, match):
    with pytest.raises(ValueError, match=match):
        parse_family(bad)


@pytest.mark.parametrize("field,value", [("tol", 0.0), ("tol", float("nan")), ("nodes", 2), ("nodes", 200.0),
                                         ("max_nodes", 5), ("unfold_tol", -1.0), ("bc_tol", 0.0),
                                         ("max_seconds", 0.0), ("progress", 3), ("formulation", "cubic"),
                                         ("raise_on_failure", 1)])
def test_options_validated(field, value):
    with pytest.raises(ValueError, match=field):
        WaveOptions(**{field: value})


def test_collocation_order_four():
    # solve_bvp is 4th-order collocation (Kierzenka-Shampine); declared in wavefamily.bvp.ORDER.
    # On fixed uniform meshes (tol so loose that solve_bvp does not refine) the error in alpha
    # must fall like N^-4.
    from wavefamily.bvp import ORDER
    from wavefamily.bvp.guesses import planar_guess

    ref = alpha_planar_ref(0.3)
    errs, Ns = [], [40, 80, 160]
    for N in Ns:
        g = planar_guess("librating", 0.3, nodes=N)
        s = solve_wave("librating", energy_ratio=0.3, guess=g,
                       options=WaveOptions(tol=1e3, nodes=N, max_nodes=N, unfold_tol=1.0, constraint_tol=1.0))
        assert s.nodes == N
        errs.append(abs(s.alpha - ref))
    slope = -np.polyfit(np.log(Ns), np.log(errs), 1)[0]
    assert abs(slope - ORDER) < 0.5, (slope, errs)


def test_wave_family_dataclass():
    f = WaveFamily("pq", 3, 4)
    assert f.name == "3/4" and f.unfold_Lz and f.nparams == 4
    assert parse_family("helix").nparams == 3


# ---------------------------------------------------------------- issue 9: nothing hangs

def test_rotating_by_alpha_uses_the_closed_form_inverse():
    # these three never returned (a brentq over IVP guesses); now E/g comes from
    # wavefamily.pendulum.energy_ratio and the BVP is solved at the given alpha.  The check is
    # independent of both: the mpmath quadrature of alpha at the E/g the BVP solution measures.
    # Its E/g is resolved to ~1e-10 (energy conservation at tol 1e-8), which moves alpha by
    # |d alpha / d(E/g)| * 1e-10 < 1e-9 here.
    for a in (0.385, 0.05, 0.3):
        s = solve_wave("rotating", alpha=a, options=WaveOptions(max_seconds=20.0))
        assert s.status is WaveStatus.SUCCESS and s.parameter == "alpha"
        assert abs(s.alpha - a) < 1e-10  # the alpha condition itself, to bc_tol
        assert abs(alpha_planar_ref(s.energy_ratio) - a) < 1e-8 * a


def test_rotating_large_energy_ratio():
    # E/g = 2e4 failed with a negative time limit in the IVP guess; the closed-form guess holds
    s = solve_wave("rotating", energy_ratio=2e4, options=WaveOptions(max_seconds=20.0))
    ref = alpha_planar_ref(2e4)
    # alpha ~ 1.25e-5; tol 1e-8 gives ~1e-10 relative (docs/bvp.md); 1e-8 is the requirement
    assert abs(s.alpha - ref) < 1e-8 * ref


def test_rotating_energy_ratio_1e300_refused_with_orbit_attached():
    # alpha = 2.5e-301 is far below the absolute rounding floor (~1e-17) of q_z(1): refused with
    # ALPHA_UNRESOLVED within the budget, the converged orbit attached.  Its g (period^2 in
    # natural units) is resolved: the far-field limit of the closed form, g E/g -> 2 pi^2
    # (period 2 K(m) / sqrt((1 + e)/2), K -> pi/2), to 1e-8 (the tol).
    with pytest.raises(SolverError, match="ALPHA_UNRESOLVED") as exc:
        solve_wave("rotating", energy_ratio=1e300, options=WaveOptions(max_seconds=20.0))
    r = exc.value.result
    assert r.status is WaveStatus.ALPHA_UNRESOLVED
    assert abs(r.g * 1e300 / (2 * math.pi**2) - 1) < 1e-8


@pytest.mark.parametrize("fam,e", [("rotating", 1 + 1e-12),
                                   pytest.param("librating", 1 - 1e-12, marks=pytest.mark.slow)])
def test_within_1e12_of_separatrix(fam, e):
    # E/g = 1 +- 1e-12 hung (rotating) or failed; now solved at the closed-form alpha of that E/g
    # (the E/g condition is ill-conditioned there).  Independent check: the period in natural
    # units against mpmath's complete elliptic integral K(m) at 30 digits (librating
    # 4 K((1+e)/2), rotating 2 K(2/(1+e)) / sqrt((1+e)/2)), to 1e-6 relative (the BVP fixes g
    # to ~tol; the period is a well-conditioned function of alpha near the separatrix).
    import mpmath as mp

    s = solve_wave(fam, energy_ratio=e, options=WaveOptions(max_seconds=60.0))
    assert s.status is WaveStatus.SUCCESS and s.parameter == "alpha"
    with mp.workdps(30):
        E = mp.mpf(e)
        P = 4 * mp.ellipk((1 + E) / 2) if fam == "librating" else 2 * mp.ellipk(2 / (1 + E)) / mp.sqrt((1 + E) / 2)
    assert abs(s.period_natural / float(P) - 1) < 1e-6
    # the measured E/g is within the energy resolution (~1e-10 at tol 1e-8) of the separatrix
    assert abs(s.energy_ratio - 1) < 1e-8


@pytest.mark.slow
def test_librating_alpha_0_9():
    # ended in a bare brentq message; 0.9 is inside the librating range (-1, 0.900504) (E/g =
    # 1 - 1.1e-16, the last double): solved at that alpha; beyond the range a ValidationError
    # names the reachable interval (test_bad_input)
    s = solve_wave("librating", alpha=0.9, options=WaveOptions(max_seconds=60.0))
    assert abs(s.alpha - 0.9) < 1e-10 and s.energy_ratio > 1 - 1e-8


def test_budget_stops_a_solve():
    # a wall-time budget far below the cost: BUDGET_EXCEEDED, result attached, no hang; progress
    # lines go to the callable given
    lines = []
    opts = WaveOptions(tol=1e-10, max_seconds=0.05, progress=lines.append, raise_on_failure=False)
    import wavefamily._validate as V

    r = solve_wave("librating", energy_ratio=1 - 1e-9, options=opts)
    assert r.status is WaveStatus.BUDGET_EXCEEDED and "wall-time" in r.message
    with pytest.raises(SolverError, match="BUDGET_EXCEEDED"):
        solve_wave("librating", energy_ratio=1 - 1e-9, max_seconds=0.05)
    del V


@pytest.mark.parametrize("key", [("librating", 0.3), ("rotating", 3.0)])
def test_sphere_and_pendulum_forms_agree(planar, key):
    # the 4-state pendulum form (used near the separatrix) and the 9-state sphere form (Eq.
    # sphericalmotion with the unfolding, the default elsewhere) are different discretised
    # problems: alpha and g agree to the accuracy of either (1e-9 / 1e-10 at tol 1e-8; bound 1e-8)
    s9 = planar[key]
    s4 = solve_wave(key[0], energy_ratio=key[1], options=WaveOptions(tol=TOL, formulation="pendulum"))
    assert abs(s9.alpha - s4.alpha) < 1e-8 * abs(s4.alpha)
    assert abs(s9.g - s4.g) < 1e-8 * s4.g
    assert abs(s9.beta) < 1e-9 and s4.beta == 0.0


def _bc_jac_matches_differences(bc, jacs, ya, yb, p, h, tol, label=()):
    """Each column of the boundary Jacobians (dbc/dya, dbc/dyb, dbc/dp) = ``jacs`` against central
    differences of ``bc`` with step ``h``, to ``tol``."""
    for which, M in enumerate(jacs):
        for i in range(M.shape[1]):
            args = [ya.copy(), yb.copy(), p.copy()]
            args[which][i] += h
            up = bc(*args)
            args[which][i] -= 2 * h
            dn = bc(*args)
            assert np.max(np.abs((up - dn) / (2 * h) - M[:, i])) < tol, (*label, which, i)


def test_planar_jacobians_against_finite_differences():
    # analytic fun_jac / bc_jac of the pendulum form against central differences (step 1e-6:
    # truncation ~1e-12, rounding ~1e-10 on O(10) entries)
    from wavefamily.bvp.problem import planar_bc, planar_jac, planar_rhs

    rng = np.random.default_rng(3)
    x = np.linspace(0, 1, 7)
    y = rng.normal(size=(4, 7))
    p = np.array([12.3, 0.4])
    J, Jp = planar_jac(x, y, p)
    h = 1e-6
    for i in range(4):
        d = np.zeros((4, 1))
        d[i] = h
        fd = (planar_rhs(x, y + d, p) - planar_rhs(x, y - d, p)) / (2 * h)
        assert np.max(np.abs(fd - J[:, i])) < 1e-8
    for j in range(2):
        d = np.zeros(2)
        d[j] = h
        fd = (planar_rhs(x, y, p + d) - planar_rhs(x, y, p - d)) / (2 * h)
        assert np.max(np.abs(fd - Jp[:, j])) < 1e-8
    for kind in ("librating", "rotating"):
        for par in ("alpha", "energy_ratio"):
            bc, bcj = planar_bc(kind, par)
            ya, yb = rng.normal(size=4), rng.normal(size=4)
            _bc_jac_matches_differences(bc, bcj(ya, yb, p), ya, yb, p, h, 1e-8)


@pytest.mark.parametrize("unfold", [False, True])
def test_sphere_jacobians_against_finite_differences(unfold):
    # analytic fun_jac / bc_jac of the 9-state problem (wave_jac, wave_bc_jac) against central
    # differences of wave_rhs / wave_bc (step 1e-6 on O(1) random states: truncation ~1e-12 times
    # third derivatives of a rational function with |w|^2 ~ 9 in the denominator, rounding
    # ~1e-10 on O(10) entries; measured 1e-9 at most, bound 1e-7)
    from wavefamily.bvp.problem import wave_bc, wave_bc_jac, wave_jac, wave_rhs

    rng = np.random.default_rng(5)
    x = np.linspace(0, 1, 6)
    y = rng.normal(size=(9, 6))
    k = 4 if unfold else 3
    p = rng.normal(size=k) * np.array([10.0] + [0.3] * (k - 1))
    J, Jp = wave_jac(x, y, p, unfold)
    assert J.shape == (9, 9, 6) and Jp.shape == (9, k, 6)
    h = 1e-6
    for i in range(9):
        d = np.zeros((9, 1))
        d[i] = h
        fd = (wave_rhs(x, y + d, p, unfold) - wave_rhs(x, y - d, p, unfold)) / (2 * h)
        assert np.max(np.abs(fd - J[:, i])) < 1e-7
    for j in range(k):
        d = np.zeros(k)
        d[j] = h
        fd = (wave_rhs(x, y, p + d, unfold) - wave_rhs(x, y, p - d, unfold)) / (2 * h)
        assert np.max(np.abs(fd - Jp[:, j])) < 1e-7
    kinds = ("2/3", "5/6") if unfold else ("librating", "rotating", "helix")
    for name in kinds:
        fam = parse_family(name)
        for par in ("alpha", "energy_ratio"):
            bc, bcj = wave_bc(fam, par), wave_bc_jac(fam, par)
            ya, yb = rng.normal(size=9), rng.normal(size=9)
            A, B, P = bcj(ya, yb, p)
            assert A.shape == B.shape == (8 + k, 9) and P.shape == (8 + k, k)
            _bc_jac_matches_differences(bc, (A, B, P), ya, yb, p, h, 1e-7, (name, par))
