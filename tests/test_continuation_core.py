"""The one continuation core (wavefamily.continuation.core): the problem-kind protocol on a scalar
zero set with folds known in closed form, the periodic-orbit kind on ODEs whose cycles and
Floquet multipliers are explicit, and Budget.wrap.

References are closed forms (stated in each test): no number here comes from the code under test.
"""

import math

import numpy as np
import pytest
from _orbit_toys import mobius

from wavefamily._validate import Budget, BudgetExceeded, ValidationError
from wavefamily.continuation import ContinuationOptions, ContinuationStatus, check_branch
from wavefamily.continuation import core
from wavefamily.continuation.orbits import continue_orbit_branch, switch_branch
from wavefamily.orbits import ODESystem, shoot
from wavefamily.orbits.continuation import continue_orbits


# ------------------------------------------------------------------------------------------
# Budget.wrap


def test_budget_wrap_ticks_and_stops_inside_the_call():
    b = Budget(max_units=3, unit="calls").start()
    seen = []
    f = b.wrap(lambda x: x + 1, note=lambda x: seen.append(x) or f"x = {x}")
    assert [f(i) for i in range(3)] == [1, 2, 3]
    assert b.used == 3
    assert seen == []  # the note is built only when a progress line is due (progress=None: never)
    with pytest.raises(BudgetExceeded, match="calls budget of 3"):
        f(3)
    b0 = Budget(max_units=1, unit="solves").start()
    g = b0.wrap(lambda: 7, 0)  # n = 0: only the wall clock is checked, no unit counted
    assert [g() for _ in range(5)] == [7] * 5 and b0.used == 0
    with pytest.raises(ValidationError, match="Budget.wrap fun"):
        b.wrap(3)
    lines = []
    bp = Budget(max_units=None, max_seconds=100.0, progress=lines.append, progress_every=1e-9).start()
    bp.wrap(lambda x: x, note=lambda x: f"arg {x}")(5)
    assert lines and lines[-1].endswith("arg 5")


# ------------------------------------------------------------------------------------------
# the protocol on a scalar S-curve


class _SCurve:
    """F(u, lam) = u - u^3 - lam = 0: folds at u = -+1/sqrt(3), lam = -+2/(3 sqrt 3); test function
    g = u, which changes sign at lam = 0.  A point is (u, lam, niter); X = (u, lam), W = 1."""

    name = "S-curve"
    lam_scale = 1.0
    budget = None

    @staticmethod
    def lam(pt):
        return pt[1]

    @staticmethod
    def X(pt):
        return np.array(pt[:2])

    def distance(self, a, b):
        return float(np.linalg.norm(self.X(a) - self.X(b)))

    def distance_to_guess(self, pt, guess):
        return float(np.linalg.norm(self.X(pt) - guess))

    def solve_at(self, lam, guess):
        u = guess[0]
        for it in range(1, 30):
            du = -(u - u ** 3 - lam) / (1 - 3 * u * u)
            u += du
            if abs(du) < 1e-14:
                return (u, lam, it)
        return None

    def guess_of(self, pt, lam):
        return np.array([pt[0], lam])

    def predict(self, base, t0, t1, dt, ds):
        return self.X(base) + ds * (self.X(t1) - self.X(t0)) / dt

    def blend(self, a, b, f):
        return (1 - f) * self.X(a) + f * self.X(b)

    def correct(self, base, t0, t1, dt, ds, guess):
        tau = (self.X(t1) - self.X(t0)) / dt
        z = np.array(guess, dtype=float)
        for it in range(1, 30):
            u, lam = z
            r = np.array([u - u ** 3 - lam, tau @ (z - self.X(base)) - ds])
            J = np.array([[1 - 3 * u * u, -1.0], tau])
            dz = np.linalg.solve(J, -r)
            z = z + dz
            if np.max(np.abs(dz)) < 1e-14:
                return (z[0], z[1], it)
        return None

    @staticmethod
    def niter(pt):
        return pt[2]

    @staticmethod
    def record(pt):
        return {"nodes": 1, "rms": abs(pt[0] - pt[0] ** 3 - pt[1]), "bc_res": 0.0, "p": [pt[1]],
                "data": {"u": pt[0]}, "solution": pt}

    @staticmethod
    def test_functions(pt):
        return {"u": pt[0]}


def test_core_folds_and_bifurcation_on_the_s_curve():
    kind = _SCurve()
    u0 = -1.324717957244746  # u - u^3 = 1: the real root of u^3 - u + 1 = 0 (the plastic number's negative)
    opts = ContinuationOptions(ds=0.05, ds_max=0.2, max_steps=200, bvp_tol=1e-12)
    br = core.run(kind, -1.0, 1.0, opts, guess=np.array([u0 + 0.01, 1.0]), lam0=1.0, direction=-1)
    assert br.status is ContinuationStatus.COMPLETED
    assert check_branch(br) == ()
    assert br.lam[0] == 1.0 and br.lam[-1] == -1.0  # lands exactly on both ends
    lf = 2 / (3 * math.sqrt(3))
    folds = br.folds
    assert [round(f.lam / lf) for f in folds] == [-1, 1]
    for f in folds:
        # located to fold_tol = 1e-6 in arclength: lam is quadratic there, the error O(1e-12)
        assert abs(abs(f.lam) - lf) <= 1e-9
    (b,) = br.bifurcations
    assert b.kind == "u" and b.located and b.width <= 1e-5
    assert abs(b.lam) <= 1e-5  # g = u = 0 exactly at lam = 0, located to bifurcation_tol = 1e-5 in lam
    # start from two points: the same branch, and no first tiny step
    p0, p1 = kind.solve_at(1.0, [u0]), kind.solve_at(0.99, [u0])
    br2 = core.continue_from_points(kind, p0, p1, -1.0, 1.0, opts)
    assert br2.status is ContinuationStatus.COMPLETED and len(br2.folds) == 2
    assert abs(br2.folds[0].lam + lf) <= 1e-9


def test_core_validates_and_raises_with_branch():
    kind = _SCurve()
    opts = ContinuationOptions()
    with pytest.raises(ValidationError, match="lam0"):
        core.run(kind, -1.0, 1.0, opts, guess=np.array([0.0, 0.0]), lam0=2.0)
    with pytest.raises(ValidationError, match="direction"):
        core.run(kind, -1.0, 1.0, opts, guess=np.array([0.0, 0.0]), lam0=0.0, direction=0)
    with pytest.raises(ValueError, match="bifurcation_tol"):
        ContinuationOptions(bifurcation_tol=0.0)
    from wavefamily.errors import SolverError

    # max_steps = 3 cannot reach the end: SolverError with the branch attached
    with pytest.raises(SolverError, match="MAX_STEPS") as exc:
        core.run(kind, -1.0, 1.0, ContinuationOptions(max_steps=3), guess=np.array([-1.3, 1.0]), lam0=1.0,
                 direction=-1)
    assert len(exc.value.result) == 3


# ------------------------------------------------------------------------------------------
# periodic orbits on the core


def _bautin(mu):
    """r' = r (mu + 2 r^2 - r^4), theta' = 1: cycles r^2 = 1 +- sqrt(1 + mu) (T = 2 pi), meeting in a
    fold at mu = -1, r = 1; non-trivial multiplier exp(2 pi 4 r^2 (1 - r^2)): < 1 outside, > 1 inside."""
    def f(x):
        r2 = x[0] ** 2 + x[1] ** 2
        g = mu + 2 * r2 - r2 * r2
        return np.array([x[0] * g - x[1], x[1] * g + x[0]])
    return ODESystem(f, 2, steps=100)


def _pitchfork(mu):
    """The unit cycle (T = 2 pi) with z' = (mu - r^2) z - z^3: at mu = 1 the multiplier
    exp(2 pi (mu - 1)) passes +1 without a fold; for mu > 1 the new cycles z = +-sqrt(mu - 1) with
    multiplier exp(-4 pi (mu - 1))."""
    def f(x):
        r2 = x[0] ** 2 + x[1] ** 2
        return np.array([x[0] * (1 - r2) - x[1], x[1] * (1 - r2) + x[0], (mu - r2) * x[2] - x[2] ** 3])
    return ODESystem(f, 3, steps=100)


_mobius = mobius  # tests/_orbit_toys.py


def _torus(mu):
    """The unit cycle with (z, w)' = (mu - r^2)(z, w) + 0.3 (-w, z): multipliers exp(2 pi (mu - 1 +- 0.3 i)),
    a complex pair through the unit circle (Neimark-Sacker) at mu = 1."""
    def f(x):
        r2 = x[0] ** 2 + x[1] ** 2
        return np.array([x[0] * (1 - r2) - x[1], x[1] * (1 - r2) + x[0], (mu - r2) * x[2] - 0.3 * x[3],
                         0.3 * x[2] + (mu - r2) * x[3]])
    return ODESystem(f, 4, steps=100)


def _bautin_run(lam_max, mu0=-0.9, max_steps=100):
    r0 = math.sqrt(1 + math.sqrt(1 + mu0))
    o0 = shoot(_bautin(mu0), [r0, 0.0], 2 * math.pi)
    opts = ContinuationOptions(ds=0.05, ds_max=0.2, max_steps=max_steps)
    return continue_orbit_branch(_bautin, o0, mu0, -1.1, lam_max, direction=-1, options=opts)


def _check_bautin(br, lam_max):
    assert br.status is ContinuationStatus.COMPLETED and check_branch(br) == ()
    (fold,) = br.folds
    # the exact fold of cycles is mu = -1; RK4 with h = 2 pi / 100 shifts the discrete map's fold
    # by O(h^4) (measured 6.6e-7), well inside the 1e-5 the issue asks for
    assert fold.located and abs(fold.lam + 1.0) <= 1e-5
    assert not br.bifurcations  # the multiplier through +1 at the fold is the fold, not a branch point
    assert br.lam[-1] == lam_max  # passed the turning point and came back to the other end
    i = int(np.argmin(br.lam))
    r = np.array([np.linalg.norm(p.x) for p in br.solutions])
    outer = np.sqrt(1 + np.sqrt(1 + br.lam[:i]))
    inner = np.sqrt(1 - np.sqrt(1 + br.lam[i + 1:]))
    # RK4's O(h^4) shift of the cycle (1e-6 at mu = -0.9, the old test); sqrt(1 + mu) amplifies it
    # near the fold, where the two cycles meet: compare away from it
    far = np.abs(br.lam[:i] + 1) > 1e-2
    assert np.max(np.abs(r[:i] - outer)[far]) <= 1e-5
    far = np.abs(br.lam[i + 1:] + 1) > 1e-2
    assert np.max(np.abs(r[i + 1:] - inner)[far]) <= 1e-5
    mm = br.data["max_multiplier"]
    assert np.all(mm[:i][np.abs(br.lam[:i] + 1) > 1e-2] < 1) and np.all(mm[i + 1:][np.abs(br.lam[i + 1:] + 1) > 1e-2] > 1)
    # the multiplier exp(8 pi r^2 (1 - r^2)) on the inner cycle at the end
    r_end = inner[-1]
    assert abs(math.log(mm[-1]) - 8 * math.pi * r_end ** 2 * (1 - r_end ** 2)) <= 1e-4


@pytest.mark.slow
def test_bautin_fold_of_cycles_passed_by_arclength():
    # from the outer cycle at mu = -0.9 through the fold at mu = -1 along the inner (unstable)
    # cycle to mu = -0.5 (~12-30 s on the loaded 2-core machine: slow)
    _check_bautin(_bautin_run(-0.5), -0.5)


def test_pitchfork_of_cycles_located_and_switched():
    o0 = shoot(_pitchfork(0.5), [1.0, 0.0, 0.0], 2 * math.pi)
    opts = ContinuationOptions(ds=0.1, ds_max=0.3, max_steps=60)
    br = continue_orbit_branch(_pitchfork, o0, 0.5, 0.0, 1.3, options=opts)
    assert check_branch(br) == () and not br.folds
    (bp,) = br.bifurcations
    assert bp.kind == "branch_point" and bp.located
    assert abs(bp.lam - 1.0) <= 1e-5  # exp(2 pi (mu - 1)) = 1 at mu = 1
    nb = switch_branch(br, bp, 0.0, 1.3, ds=0.05, family=_pitchfork, options=opts)
    assert nb.status is ContinuationStatus.COMPLETED and nb.lam[-1] == 1.3
    z = np.array([p.x[2] for p in nb.solutions])
    # the new cycles: z^2 = mu - r^2 with r = 1 up to RK4's O(h^4) shift of the unit cycle (~1e-6)
    assert np.all(z[1:] > 0) and np.max(np.abs(z ** 2 - (nb.lam - 1))) <= 1e-5
    # their non-trivial multipliers: exp(-4 pi (mu - 1)) (transverse) and the radial exp(-4 pi)
    mu_last = nb.solutions[-1].multipliers
    assert abs(abs(mu_last[0]) - math.exp(-4 * math.pi * 0.3)) <= 1e-5


@pytest.mark.slow
@pytest.mark.parametrize("family,x0,label", [(_mobius, [1.0, 0, 0, 0], "period_doubling"),
                                             (_torus, [1.0, 0, 0, 0], "torus")])
def test_period_doubling_and_torus_on_the_core(family, x0, label):
    o0 = shoot(family(0.5), x0, 2 * math.pi)
    br = continue_orbit_branch(family, o0, 0.5, 0.0, 1.3,
                               options=ContinuationOptions(ds=0.1, ds_max=0.3, max_steps=60))
    assert check_branch(br) == ()
    (b,) = br.bifurcations
    assert b.kind == label and b.located and abs(b.lam - 1.0) <= 1e-5  # exact crossing at mu = 1


def test_continue_orbits_arclength_keyword():
    o0 = shoot(_pitchfork(0.5), [1.0, 0.0, 0.0], 2 * math.pi)
    br = continue_orbits(_pitchfork, o0, 0.5, 1.3, 0.1, method="arclength")
    assert br.status == "done" and br.lams[-1] == 1.3
    assert [b.kind for b in br.bifurcations] == ["branch_point"]
    b = br.bifurcations[0]
    assert abs(b.lam - 1.0) <= 1e-5 and b.located
    assert b.bracket[0] <= b.lam <= b.bracket[1] and b.bracket[1] - b.bracket[0] <= 1e-5
    assert list(br.stable) == [lam < 1.0 - 1e-4 for lam in br.lams]
    with pytest.raises(ValidationError, match="method"):
        continue_orbits(_pitchfork, o0, 0.5, 1.3, 0.1, method="newton")


def test_orbit_branch_budget_stops_inside_a_solve_with_the_branch_attached():
    from wavefamily.errors import SolverError

    o0 = shoot(_pitchfork(0.5), [1.0, 0.0, 0.0], 2 * math.pi)
    # 1 ms: far below one orbit solve (hundreds of RK4 flow-map steps in Python, >= 10 ms on any
    # machine), so the budget is always exceeded inside the first solves, whatever the load (0.3 s
    # was not: a quiet machine finished the 6-point branch in time)
    opts = ContinuationOptions(ds=0.1, ds_max=0.3, max_steps=60, max_seconds=1e-3)
    with pytest.raises(SolverError, match="BUDGET_EXCEEDED") as exc:
        continue_orbit_branch(_pitchfork, o0, 0.5, 0.0, 1.3, options=opts)
    br = exc.value.result
    # the full branch has 6 points and takes ~1-5 s; 1 ms stops it inside the first point(s)
    assert br.status is ContinuationStatus.BUDGET_EXCEEDED and len(br) < 6
    if len(br):
        assert br.lam[0] == 0.5
    if len(br) >= 2:
        assert check_branch(br, require_completed=False) == ()
    with pytest.raises(ValidationError, match="orbit"):
        continue_orbit_branch(_pitchfork, "not an orbit", 0.5, 0.0, 1.3)


def test_wf_continuation_stays_the_driver_after_the_subpackage_is_imported():
    # importing wavefamily.continuation rebinds wf.continuation to the module (the import system's
    # setattr on the parent); the module must then still call the driver, with the same result
    import importlib

    import wavefamily as wf

    importlib.import_module("wavefamily.continuation")
    from wavefamily.continuation import continuation as driver

    assert callable(wf.continuation)
    with pytest.raises(TypeError) as a:  # the driver's own signature error, reached through the module
        wf.continuation()
    with pytest.raises(TypeError) as b:
        driver()
    assert str(a.value) == str(b.value)
