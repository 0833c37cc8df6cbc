"""The wall study's fast path and its fold by the continuation core (issue 10, this session).

* The shooting flow map on the compiled SBDF2 step (``ChainSystem(kernel="c")``, wavefamily.chain.accel)
  against the numpy step, the reference, on a converged wall orbit.
* :func:`wavefamily.orbits.wall.arclength_branch`: pseudo-arclength from two converged orbits through a
  fold of cycles whose location is known in closed form (an exact flow map, so no integrator error
  enters), the stated error bounding the true one, and a rerun replayed from the memo.
"""

import math

import numpy as np
import pytest

from wavefamily import store
from wavefamily._validate import ValidationError
from wavefamily.chain import accel, simulate
from wavefamily.orbits import ChainSystem, FlowSystem, OrbitOptions, OrbitStatus, periodic_orbit, shoot
from wavefamily.orbits.wall import arclength_branch, fold_error, wall_scene

ok, why = accel.available()
needs_kernel = pytest.mark.skipif(not ok, reason=f"compiled chain kernel unavailable: {why}")


# ---- the compiled flow map ------------------------------------------------------------------------

@needs_kernel
def test_compiled_flow_map_agrees_with_numpy_on_a_wall_orbit(monkeypatch):
    sc = wall_scene(16, 0.3)
    monkeypatch.setenv(accel.KERNEL_ENV, "c")  # the transient only (the start; not under test)
    pre = simulate(sc.with_(**{"run.t_max": 100.0, "run.window": 50.0, "run.steady": None}), raise_on_failure=False)
    orbit = periodic_orbit(sc, start=pre.final_state, kernel="c")
    assert orbit.info["kernel"] == "c" and orbit.status is OrbitStatus.CONVERGED
    T, M = orbit.info["T_shoot"], orbit.steps
    fast = ChainSystem(sc, M, kernel="c")
    ref = ChainSystem(sc, M, kernel="numpy")
    assert fast.kernel == "c" and ref.kernel == "numpy"
    x = orbit.vector
    ya, yb = ref.flow(x, T), fast.flow(x, T)
    # one period (~1040 steps) from the same state: the kernels differ by the order of a few sums per
    # step (~1e-16 relative), grown by at most the orbit's transient amplification over a period
    # (the orbit is stable, |mu| <= 0.03); 1e-12 is rounding, a wrong term shows at 1e-4 or more
    assert np.linalg.norm(ya - yb) <= 1e-12 * np.linalg.norm(x)
    # the orbit shot on the compiled step is an orbit of the numpy map to the shooting tolerance
    # (1e-9 relative residual, the default) plus that rounding
    assert np.linalg.norm(ya - x) <= 1e-9 * np.linalg.norm(x) + 1e-12 * np.linalg.norm(x)


def test_chain_system_kernel_choice(monkeypatch):
    sc = wall_scene(8, 0.3)
    assert ChainSystem(sc, 10, kernel="numpy").kernel == "numpy"
    rk = ChainSystem(sc, 10, integrator="rk4", kernel="c")
    assert rk.kernel == "numpy" and "rk4" in rk.kernel_note  # only SBDF2 has a compiled step
    monkeypatch.setenv(accel.KERNEL_ENV, "numpy")
    assert ChainSystem(sc, 10).kernel == "numpy"  # None: the environment decides, as SBDF2 does
    if ok:
        assert ChainSystem(sc, 10, kernel="auto").kernel == "c"  # the wall term is known to the kernel
        monkeypatch.setenv(accel.KERNEL_ENV, "c")
        assert ChainSystem(sc, 10).kernel == "c"
    with pytest.raises(ValidationError, match="kernel"):
        ChainSystem(sc, 10, kernel="fortran")


# ---- a fold of cycles with an exact flow map ------------------------------------------------------

class RiccatiCycles(FlowSystem):
    """theta' = 1, s' = mu - s^2 with r = 1 + s, in Cartesian (x, y) = r (cos theta, sin theta).

    For mu > 0 the cycles r = 1 +- sqrt(mu) (T = 2 pi) meet in a fold at mu = 0; the outer one is
    stable with multiplier exp(-4 pi sqrt(mu)).  The flow map is the closed form
    s(t) = k (s0 + k tanh(k t)) / (k + s0 tanh(k t)), k = sqrt(mu) (imaginary k for mu < 0 gives
    the tan form), so the fold of the discrete problem is exactly at mu = 0."""

    n = 2

    def __init__(self, mu):
        self.mu = float(mu)

    def flow(self, x, T):
        r = math.hypot(x[0], x[1])
        th = math.atan2(x[1], x[0]) + T
        s0 = r - 1.0
        k = complex(self.mu) ** 0.5
        if abs(k) < 1e-12:
            s = s0 / (1.0 + s0 * T)
        else:
            th_ = np.tanh(k * T)
            s = (k * (s0 + k * th_) / (k + s0 * th_)).real
        return np.array([(1.0 + s) * math.cos(th), (1.0 + s) * math.sin(th)])

    def vector_field(self, x):
        r = math.hypot(x[0], x[1])
        ds = self.mu - (r - 1.0) ** 2
        return np.array([ds * x[0] / r - x[1], ds * x[1] / r + x[0]])


def _two_orbits(mu_a=0.04, mu_b=0.02):
    oo = OrbitOptions(tol=1e-12, max_newton=12)
    oa = shoot(RiccatiCycles(mu_a), [1.0 + math.sqrt(mu_a) + 0.01, 0.0], 6.2, options=oo)
    ob = shoot(RiccatiCycles(mu_b), oa.vector, oa.period, options=oo)
    return oo, oa, ob


def test_fold_of_cycles_located_by_the_core_from_two_orbits(tmp_path):
    oo, oa, ob = _two_orbits()
    # the outer cycle and its multiplier, exactly (closed-form flow: rounding only)
    assert abs(np.linalg.norm(oa.state) - 1.2) <= 1e-9
    assert abs(oa.max_nontrivial - math.exp(-4 * math.pi * 0.2)) <= 1e-6  # central differences, eps ~ 1e-6
    memo = store.Memo(tmp_path / "memo", "test")
    run = dict(max_points=7, options=oo, memo=memo, memo_key={"toy": "riccati"})
    br, trans, recs = arclength_branch("outer", RiccatiCycles, oa, 0.04, ob, 0.02, -0.05, 0.1, **run)
    folds = [t for t in trans if t.kind == "fold"]
    assert len(folds) == 1, [t.kind for t in trans]
    f = folds[0]
    # the exact fold is mu = 0; the stated error (4 kappa fold_tol^2) must bound the true one and
    # be below the 1e-5
    assert abs(f.h - 0.0) <= max(f.error, 1e-12) and f.error <= 1e-5 and f.located
    assert abs(abs(f.multiplier) - 1.0) <= 1e-3  # the critical multiplier is +1 at the fold
    # through the fold: the branch came back up on the inner (unstable) cycle r = 1 - sqrt(mu)
    inner = [r for r in recs if np.linalg.norm(r["vector"]) < 1.0]
    assert len(inner) >= 2 and all(r["h"] > 0 for r in inner)
    for r in inner:  # r = 1 - sqrt(mu) to the corrector's tolerance (1e-12 relative residual)
        assert abs(np.linalg.norm(r["vector"]) - (1 - math.sqrt(r["h"]))) <= 1e-8
        assert r["stability"] == "unstable"
    # a rerun is replayed from the memo: no solve is recomputed and the fold is the same float
    misses = memo.misses
    br2, trans2, _ = arclength_branch("outer", RiccatiCycles, oa, 0.04, ob, 0.02, -0.05, 0.1, **run)
    assert memo.misses == misses and memo.hits >= misses
    assert [t.h for t in trans2] == [t.h for t in trans]


def test_fold_error_on_an_exact_parabola():
    s = np.array([0.0, 0.1, 0.2, 0.3])
    lam = 1.0 - 2.0 * (s - 0.17) ** 2  # kappa = 2, vertex (0.17, 1)
    err, kappa, s_v, lam_v = fold_error(s, lam, 0.17, 1.0, 1e-3)
    assert abs(kappa - 2.0) <= 1e-12 and abs(err - 4 * 2.0 * 1e-6) <= 1e-15
    assert abs(s_v - 0.17) <= 1e-12 and abs(lam_v - 1.0) <= 1e-12


def test_two_point_start_validation():
    from wavefamily.continuation.orbits import continue_orbit_branch

    oo, oa, ob = _two_orbits()
    with pytest.raises(ValidationError, match="lam1"):
        continue_orbit_branch(RiccatiCycles, oa, 0.04, -0.05, 0.1, orbit_options=oo, orbit1=ob, lam1=0.04)
    with pytest.raises(ValidationError, match="orbit"):
        continue_orbit_branch(RiccatiCycles, oa, 0.04, -0.05, 0.1, orbit_options=oo, orbit1="not an orbit", lam1=0.02)
