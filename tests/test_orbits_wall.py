"""The wall-transition study's machinery (wavefamily.orbits.wall) on systems whose bifurcations and
multipliers are known in closed form, so that every reference is exact and shares no code with the
shooting path: the cycle r = 1 of a Hopf normal form with a transverse direction (branch point,
torus, period doubling at mu = 1), and the fold of cycles of r' = r (mu + 2 r^2 - r^4)."""

import math

import numpy as np
import pytest
from _orbit_toys import mobius, transverse

from wavefamily import store
from wavefamily._validate import ValidationError
from wavefamily.orbits import ODESystem, OrbitOptions, shoot
from wavefamily.orbits.wall import (Transition, WallBranch, WallPoint, branch_summaries, critical_value, crossings,
                                    fit_fold, fold_step_check, locate_crossing, point_record, refine_orbit,
                                    trace_branch, turn_index)


def _transverse(mu, kind, steps=100):
    """The unit cycle of x' = x(1 - r^2) - y, y' = y(1 - r^2) + x (T = 2 pi) with a transverse part:
    branch_point: z' = (mu - r^2) z, multiplier exp(2 pi (mu - 1));
    torus: (z, w)' = (mu - r^2)(z, w) + 0.3 (-w, z), multipliers exp(2 pi (mu - 1 +- 0.3 i));
    period_doubling: a plane whose frame turns by phi/2 (Moebius), multipliers -exp(2 pi (mu - 1)), -exp(-2 pi)."""
    if kind == "period_doubling":
        return mobius(mu, steps=steps)  # tests/_orbit_toys.py
    return transverse(mu, pair=kind == "torus", steps=steps)  # tests/_orbit_toys.py


def _fold_family(mu, steps=100):
    """r' = r (mu + 2 r^2 - r^4), theta' = 1 + r^2: cycles r^2 = s = 1 +- e, e = sqrt(1 + mu), meet at
    the fold mu = -1.  Outer cycle: Floquet exponent F'(r) = 4 s (1 - s) = -4 e (1 + e), period
    2 pi / (1 + s) = 2 pi / (2 + e) (P_f = pi at the fold, a sqrt law)."""
    def f(x):
        r2 = x[0] ** 2 + x[1] ** 2
        g = mu + 2 * r2 - r2 * r2
        w = 1.0 + r2
        return np.array([x[0] * g - w * x[1], x[1] * g + w * x[0]])
    return ODESystem(f, 2, steps=steps)


def _point(h, mu, T=1.0, P=1.0):
    return WallPoint(h=h, P=P, T=T, steps=None, mu=np.asarray(mu, dtype=complex), trivial_error=0.0, residual=0.0,
                     status="converged", stability="stable", flatness=math.nan, vector=np.zeros(1))


def test_critical_value_and_crossings():
    mu = [0.9, -0.5, 0.3 + 0.8j, 0.3 - 0.8j, 0.01]
    g, m = critical_value(mu, "branch_point")
    assert m == 0.9 and g == pytest.approx(-0.1, abs=1e-15)  # the real positive one nearest +1
    g, m = critical_value(mu, "period_doubling")
    assert m == -0.5 and g == pytest.approx(-0.5, abs=1e-15)
    g, m = critical_value(mu, "torus")
    assert m == 0.3 + 0.8j and g == pytest.approx(abs(0.3 + 0.8j) - 1, abs=1e-15)
    assert math.isnan(critical_value([0.5 + 0.1j, 0.5 - 0.1j], "branch_point")[0])  # none real
    assert crossings(mu, [1.1, -0.5, 0.3 + 0.8j, 0.3 - 0.8j]) == ["branch_point"]
    assert crossings(mu, [0.9, -1.2, 0.6 + 0.9j, 0.6 - 0.9j]) == ["period_doubling", "torus"]
    assert crossings(mu, mu) == []
    with pytest.raises(ValidationError, match="kind"):
        critical_value(mu, "hopf")


def test_fit_fold_exact_sqrt_law():
    """sigma(mu) = -4 e (1 + e), e = sqrt(1 + mu), P' = 2 pi / (2 + e): the fit from four points at
    1 + mu = 4e-3 .. 5e-4 recovers the fold mu = -1 and P_f = pi, and its stated error bounds the
    true error (the error is the spread over the fits; h(sigma) = -1 + sigma^2/16 + O(sigma^3))."""
    d = np.array([4e-3, 2e-3, 1e-3, 5e-4])
    e = np.sqrt(d)
    hs, sig, Ps = -1.0 + d, -4 * e * (1 + e), 2 * math.pi / (2 + e)
    f = fit_fold(hs, sig, Ps)
    assert abs(f["h_f"] + 1.0) <= f["error"] + 1e-12
    assert abs(f["h_f"] + 1.0) <= 1e-5  # the study's tolerance, met from points within 4e-3 of the fold
    assert f["error"] <= 1e-4
    assert abs(f["P_f"] - math.pi) <= max(f["P_error"], 1e-12) + 1e-3  # P' = P_f - (pi/4) e + ...: 3-term fit
    assert f["side"] == -1.0  # the branch lies above the fold in mu
    with pytest.raises(ValidationError):
        fit_fold([0.1, 0.2], [0.1, 0.2])


def test_refine_orbit_until_trivial_multiplier_is_one():
    """van der Pol (mu = 1) by RK4: at 20 steps per period the trivial multiplier is off by ~1.7e-4
    and at 50 by 3e-10 (docs/orbits.md): refining doubles to 40 (or 80) steps, where it is below
    1e-6.  The period is compared with the reference 6.6632868593 (DOP853, docs/orbits.md)."""
    vdp = lambda x: np.array([x[1], (1 - x[0] ** 2) * x[1] - x[0]])  # noqa: E731
    fam = lambda h, M: ODESystem(vdp, 2, steps=M)  # noqa: E731
    o = shoot(fam(0, 20), [2.0, 0.0], 6.6, raise_on_failure=False)
    assert o.trivial_error > 1e-6
    r = refine_orbit(fam, 0.0, o, max_refine=3)
    assert r.steps in (40, 80) and r.trivial_error <= 1e-6 and r.ok
    # RK4 at 40 steps (h = 0.17): the period is off by O(h^4) ~ 1e-3 (measured 5.5e-4); at 20 it is 7 times more
    assert abs(r.period - 6.6632868593) <= 1e-3 < abs(o.period - 6.6632868593)
    assert refine_orbit(fam, 0.0, o, max_refine=0) is o


@pytest.mark.parametrize("kind", ["branch_point", pytest.param("torus", marks=pytest.mark.slow),
                                  pytest.param("period_doubling", marks=pytest.mark.slow)])
def test_trace_branch_locates_crossing(kind, tmp_path):
    """Traced from mu = 0.8 to 1.3 (first step 0.25) by the continuation core (trace_branch wraps
    arclength_branch), the crossing at mu = 1 (exact: |exp(2 pi (mu - 1))| = 1) is found, named and
    located by the core's bifurcation detector to the requested 1e-5, its stated error bounding the
    true one.  A replay from the memo (compute nothing) gives the same branch."""
    fam = lambda mu, M: _transverse(mu, kind, M)  # noqa: E731
    x0 = [1.05, 0.0, 0.0] + ([0.0] if kind != "branch_point" else [])
    o0 = shoot(fam(0.8, 100), x0, 6.0)
    memo = store.Memo(tmp_path, "test")
    br = trace_branch("test", fam, o0, 0.8, 1.3, 0.25, locate_tol=1e-5, memo=memo)
    assert br.status == "done" and br.end is None
    assert [t.kind for t in br.transitions] == [kind]
    t = br.transitions[0]
    assert t.located and t.error <= 1e-5
    assert abs(t.h - 1.0) <= t.error + 1e-9 and abs(t.h - 1.0) <= 1e-5
    assert abs(abs(t.multiplier) - 1.0) <= 1e-3  # at the nearest evaluated point, within ~1e-5 * 2 pi of the circle
    assert list(br.stable) == [p.h < 1.0 for p in br.points]
    assert br.points[0].h == 0.8 and abs(br.points[-1].h - 1.3) <= 1e-12  # landed on h_stop
    memo2 = store.Memo(tmp_path, "test")
    br2 = trace_branch("test", fam, o0, 0.8, 1.3, 0.25, locate_tol=1e-5, memo=memo2, replay=True)
    assert memo2.misses == 0 and list(br2.hs) == list(br.hs) and br2.transitions[0].h == t.h
    empty = trace_branch("test", fam, o0, 0.8, 1.3, 0.25, memo=store.Memo(tmp_path / "none", "test"), replay=True)
    assert empty.status == "budget" and empty.points == ()  # replay of nothing computes nothing


@pytest.mark.slow
def test_trace_branch_through_fold_and_resume(tmp_path):
    """The outer cycle r^2 = 1 + e continued down in mu passes the fold mu = -1 (the core's fold
    detector; error fold_error) and comes back along the inner cycle r^2 = 1 - e, unstable with
    multiplier exp(4 e (1 - e) T) > 1; P_f = pi (exact).  A second run on the same memo folder
    recomputes nothing and gives the same numbers (the study resumes)."""
    fam = lambda mu, M: _fold_family(mu, M)  # noqa: E731
    mu0 = -0.96
    s0 = 1 + math.sqrt(1 + mu0)
    o0 = shoot(fam(mu0, 100), [math.sqrt(s0), 0.0], 2 * math.pi / (1 + s0))
    memo = store.Memo(tmp_path, "test")
    opts = OrbitOptions(max_newton=8)
    br = trace_branch("outer", fam, o0, mu0, -1.1, 0.02, memo=memo, options=opts, dh_min=1e-4, max_points=14)
    assert br.status == "ended" and br.end is not None and br.end.kind == "fold"
    # RK4 (100 steps) moves the cycle by ~1e-6 (test_orbits_continuation): the fold by as much
    assert abs(br.end.h + 1.0) <= br.end.error + 1e-5
    assert abs(br.end.P - math.pi) <= 1e-2  # the period at the located point; P = pi - (pi/4) e + ...
    assert min(br.hs) > -1.0 - 1e-5
    i = turn_index(br.hs, -1.0)
    assert i is not None and all(p.stable for p in br.points[:i - 1]) and not any(p.stable for p in br.points[i + 1:])
    # the inner cycle: r^2 = 1 - e, e = sqrt(1 + mu) (exact; RK4 at 100 steps: ~1e-6)
    for p in br.points[i + 1:]:
        assert abs(p.vector[0] ** 2 + p.vector[1] ** 2 - (1 - math.sqrt(1 + p.h))) <= 1e-4
    memo2 = store.Memo(tmp_path, "test")
    br2 = trace_branch("outer", fam, o0, mu0, -1.1, 0.02, memo=memo2, options=opts, dh_min=1e-4, max_points=14)
    assert memo2.misses == 0 and memo2.hits > 0
    assert br2.end.h == br.end.h and list(br2.hs) == list(br.hs)


def test_fold_step_check_on_the_exact_fold():
    """fold_step_check on the outer cycle of r' = r (mu + 2 r^2 - r^4) near its fold mu = -1 (exact):
    the critical multiplier is exp(sigma T) with sigma = -4 e (1 + e), T = 2 pi / (2 + e); from the
    point mu = -0.99 (e = 0.1) the square-root law h_f - h = c (1 - mu_c)^2 with the fold at its exact
    place, then M -> 2 M: RK4 at 100 steps has the multiplier to ~1e-5, so the fold moves by
    c * 2 (1 - mu_c) * 1e-5 ~ 3e-7 (<= 1e-6 asserted: small against the study's 1e-5 tolerance)."""
    fam = lambda mu, M: _fold_family(mu, M)  # noqa: E731
    pts = []
    for mu in (-0.97, -0.98, -0.99):
        e = math.sqrt(1 + mu)
        o = shoot(fam(mu, 100), [math.sqrt(1 + e), 0.0], 2 * math.pi / (2 + e))
        pts.append(WallPoint.from_record(point_record(mu, o)))
    fold = Transition("fold", -1.0, 1e-9, (-1.0, -0.99), complex(1.0), math.pi, True, "exact")
    chk = fold_step_check(fam, fold, pts, k=1)
    e = 0.1
    mu_exact = math.exp(-4 * e * (1 + e) * 2 * math.pi / (2 + e))
    assert chk["M"] == 100 and chk["M2"] == 200 and chk["h"] == -0.99
    # RK4 at T/100 = 0.03: the multiplier is off by ~1e-5 (measured 1.03e-5); fourth order: 2 M is ~16x closer (8x asserted)
    err1, err2 = abs(chk["mu_M"] - mu_exact), abs(chk["mu_2M"] - mu_exact)
    assert err1 <= 2e-5 and err2 <= err1 / 8
    assert abs(chk["shift"]) <= 1e-6 and abs(chk["h_f_2M"] + 1.0) <= 1e-6
    assert fold_step_check(fam, fold, pts, k=4) is None  # fewer stable points than k


def test_branch_summaries_split_at_the_fold():
    """A branch traced up that turns at a fold: the points up to the turn are the branch, those
    past it ``name_unstable``; the fold is the branch's end."""
    mk = lambda h, st: WallPoint(h=h, P=1.0, T=1.0, steps=10, mu=np.array([0.5 if st else 1.5], complex),  # noqa: E731
                                 trivial_error=0.0, residual=0.0, status="converged",
                                 stability="stable" if st else "unstable", flatness=0.0, vector=np.zeros(2))
    pts = (mk(0.1, 1), mk(0.2, 1), mk(0.25, 1), mk(0.24, 0), mk(0.2, 0))
    fold = Transition("fold", 0.251, 1e-9, (0.25, 0.251), complex(1.0), 1.0, True, "test", "b")
    br = WallBranch("b", 1.0, pts, (fold,), "ended", "fold", fold)
    assert turn_index([p.h for p in pts], 1.0) == 3 and turn_index([0.1, 0.2], 1.0) is None
    out = branch_summaries(br, {"simulation": None})
    assert sorted(out) == ["b", "b_unstable"]
    assert [q["h"] for q in out["b"]["points"]] == [0.1, 0.2, 0.25] and out["b"]["end"]["kind"] == "fold"
    assert [q["h"] for q in out["b_unstable"]["points"]] == [0.24, 0.2] and out["b_unstable"]["transitions"] == []
    none = WallBranch("b", 1.0, pts[:3], (), "done", "reached", None)
    assert list(branch_summaries(none, {})) == ["b"]


def test_locate_crossing_without_sign_change_is_not_located():
    pa, pb = _point(0.0, [0.5]), _point(1.0, [0.7])
    t = locate_crossing("branch_point", lambda h, p: None, pa, pb)
    assert isinstance(t, Transition) and not t.located and t.bracket == (0.0, 1.0)


def test_point_record_roundtrip():
    o = shoot(_transverse(0.5, "branch_point"), [1.05, 0.0, 0.0], 6.0)
    rec = point_record(0.5, o, omega0=2.0)
    p = WallPoint.from_record(store.jsonable(rec))
    assert p.P == pytest.approx(2.0 * o.period, rel=1e-15) and p.stable
    # the non-trivial multiplier exp(2 pi (0.5 - 1)) = exp(-pi); the radial one exp(-4 pi) (RK4 at 100 steps: ~1e-6 rel)
    assert np.sort(np.abs(p.mu))[-1] == pytest.approx(math.exp(-math.pi), rel=1e-5)


def test_committed_down_branch_is_off_the_wall_plane_and_the_planar_orbit_unstable():
    """The committed 64-link study (scripts/wall_low_h.py fix): no point of the out-of-plane branch
    (down, down_scan) is the planar orbit of the invariant wall plane x = 0 (flatness >= 1e-5; the
    branch's is ~0.4 h^2 >= 1.6e-4 at h >= 0.02, the planar orbit's 0 to 1e-7), the branch is stable
    down to h = 0.02 with its leading |mu| continuous along down_scan (steps of 0.002: |d|mu|| <= 0.005,
    the measured steps are <= 0.0037), and the planar orbits there are unstable by one real multiplier
    with log(mu) / h^2 constant to 5% (mu ~ exp(c h^2), the h -> 0 law of a symmetry-broken mode)."""
    from wavefamily.orbits.wall import load_study

    s = load_study(64)
    if s is None or "down_scan" not in s["branches"]:
        pytest.skip("no committed 64-link study with the down_scan branch")
    down = [q for q in s["branches"]["down"]["points"] if q["h"] >= 0.02]
    scan = sorted(s["branches"]["down_scan"]["points"], key=lambda q: q["h"])
    for q in down + scan:
        assert q["flatness"] >= 1e-5, q["h"]
        assert q["stability"] == "stable", q["h"]
    mm = np.array([q["max_mu"] for q in scan])
    assert len(scan) >= 10 and np.max(np.abs(np.diff(mm))) <= 5e-3
    planar = s["branches"]["planar_wall"]["points"]
    c = []
    for q in planar:
        mu = np.array([complex(*m) for m in q["mu"]])
        real_out = mu[(np.abs(mu.imag) < 1e-9) & (mu.real > 1)]
        assert q["flatness"] <= 1e-6 and q["stability"] == "unstable" and real_out.size == 1
        c.append(math.log(real_out[0].real) / q["h"] ** 2)
    assert len(c) >= 2 and (max(c) - min(c)) <= 0.05 * np.mean(c)
