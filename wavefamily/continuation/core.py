"""The one pseudo-arclength continuation core of the package.

Every continued family of the package -- the travelling waves of Eq. sphericalmotion
(:mod:`wavefamily.continuation.driver`, solve_bvp), and the periodic orbits of a flow map
(:mod:`wavefamily.continuation.orbits`, Newton-Krylov shooting) -- is a zero set F(u, lam) = 0
traced by :func:`run` with a *problem kind* that supplies the corrector.  The core owns the
step control, the predictor, the budget, the fold detector, the bifurcation detector on the
kind's test functions and the assembly of the one :class:`~wavefamily.continuation.branch.Branch`
type; the kind owns everything that depends on what a point is.

The problem-kind protocol
-------------------------
A point ``pt`` is whatever the kind returns from its solves (opaque to the core).  The kind has

``name`` : str
    The kind's name (in messages).
``lam(pt) -> float``
    The continuation parameter of a point.
``distance(a, b) -> float``
    The weighted arclength norm |X(a) - X(b)|_W of the kind's branch coordinates X.
``solve_at(lam, guess) -> pt or None``
    The corrector at FIXED lam (the start, the first secant, the landing on an end).
``correct(base, t0, t1, dt, ds, guess) -> pt or None``
    The pseudo-arclength corrector: F(u, lam) = 0 together with
    <X - X(base), (X(t1) - X(t0)) / dt>_W = ds.  None: failed (the core halves the step).
``predict(base, t0, t1, dt, ds) -> guess``
    The secant predictor X(base) + ds (X(t1) - X(t0)) / dt (in the kind's unknowns).
``blend(a, b, f) -> guess``
    (1 - f) a + f b (for the landing, the fold and bifurcation location).
``guess_of(pt, lam) -> guess``
    The point's unknowns with lam replaced (for the tiny first natural-parameter step).
``niter(pt) -> int``
    Newton iterations of the corrector (the step control grows / shrinks on it).
``record(pt) -> dict``
    ``nodes``, ``rms`` (corrector residual), ``bc_res`` (the kind's second residual), ``p``
    (shape (k,): the parameters, lam among them), ``data`` (observables, dict of float),
    ``solution`` (stored in ``Branch.solutions``), ``remeshed`` (bool).
``test_functions(pt) -> dict[str, float]`` (optional; an empty dict or missing: none)
    Bifurcation test functions; a sign change of one between consecutive points is a
    bifurcation, located along the arclength by the Illinois (modified regula falsi) method to
    ``ContinuationOptions.bifurcation_tol`` in lam.
``classify(name, near_fold) -> str or None`` (optional)
    The special point's kind for a sign change of test function ``name`` (``near_fold``: a fold
    was detected on the same or the neighbouring interval); None drops it (e.g. the multiplier
    +1 of a fold, which the fold detector already reports).  Default: the test function's name.
``label(pt) -> str`` (optional): a short description for progress lines.

Detectors
---------
* Fold: sign change of d lam / d s (the lam component of consecutive secants), located as the
  extremum of lam along the local arclength by a bounded Brent search to
  ``ContinuationOptions.fold_tol`` in arclength (the error in lam is then O(fold_tol^2)); with
  ``locate_folds=False`` recorded at the middle point of the turn (``located`` False).
* Bifurcation: sign change of a test function g between consecutive points, located by the
  Illinois method on g(sigma) along the arclength from the earlier point, each evaluation one
  corrector solve, until the bracket is below ``bifurcation_tol`` in lam (default 1e-5).

Budget: ``ContinuationOptions.max_seconds`` and ``progress``; the kind receives the budget
(``kind.budget``) and checks it inside its solver (:meth:`wavefamily._validate.Budget.wrap`),
so that one long solve also stops; the branch so far is returned (or raised) with status
BUDGET_EXCEEDED.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import minimize_scalar

from wavefamily import _validate as V
from wavefamily.continuation.branch import Branch, ContinuationStatus, SpecialPoint
from wavefamily.continuation.options import ContinuationOptions
from wavefamily.errors import SolverError

__all__ = ["run", "continue_from_points"]


class _State:
    """The growing branch (internal)."""

    def __init__(self, kind, options):
        self.kind, self.o = kind, options
        self.points, self.ds_used, self.s = [], [], [0.0]
        self.specials = []
        self.solves = self.rejected = self.remeshes = 0
        self.tests = []  # test-function values per point

    def accept(self, pt, ds):
        if self.points:
            self.s.append(self.s[-1] + self.kind.distance(pt, self.points[-1]))
        self.points.append(pt)
        self.ds_used.append(float(ds))
        rec = self.kind.record(pt)
        if rec.get("remeshed"):
            self.remeshes += 1
        tf = getattr(self.kind, "test_functions", None)
        self.tests.append(dict(tf(pt)) if tf is not None else {})


def _solve_at(st, lam, guess):
    st.solves += 1
    return st.kind.solve_at(lam, guess)


def _correct(st, base, t0, t1, dt, ds, guess):
    st.solves += 1
    return st.kind.correct(base, t0, t1, dt, ds, guess)


def run(kind, lam_min: float, lam_max: float, options: ContinuationOptions, *, guess=None, lam0=None,
        direction: int = 1, start_points: tuple | None = None, budget: V.Budget | None = None) -> Branch:
    """Trace the branch of ``kind`` from one point (``guess`` at ``lam0``, solved there exactly,
    then a tiny natural-parameter step in ``direction`` for the first secant) or from two
    converged points (``start_points = (pt0, pt1)``: the direction is pt0 -> pt1), until it
    leaves ``[lam_min, lam_max]`` (landing exactly on the end) or a budget stops it.
    ``budget``: an enclosing computation's :class:`Budget` to run on (then
    ``options.max_seconds`` and ``progress`` are not used); default: one made from the options.

    Returns
    -------
    Branch
        Raises :class:`SolverError` (the Branch attached) unless COMPLETED when
        ``options.raise_on_failure``.
    """
    if not isinstance(options, ContinuationOptions):
        raise V.ValidationError("options", options, "a ContinuationOptions")
    if direction not in (1, -1):
        raise V.ValidationError("direction", direction, "+1 or -1")
    lam_min = V.real("lam_min", lam_min)
    lam_max = V.real("lam_max", lam_max)
    if not lam_min < lam_max:
        raise V.ValidationError("(lam_min, lam_max)", (lam_min, lam_max), "finite with lam_min < lam_max")
    st = _State(kind, options)
    if budget is None:
        budget = V.Budget(max_units=None, max_seconds=options.max_seconds, unit="corrector evaluations",
                          progress=options.progress, progress_every=options.progress_every).start()
    kind.budget = budget
    try:
        if start_points is not None:
            status = _from_two(st, start_points, lam_min, lam_max)
        else:
            lam0 = V.real("lam0", lam0)
            if not lam_min <= lam0 <= lam_max:
                raise V.ValidationError("lam0", lam0, f"the start, inside [lam_min, lam_max] = [{lam_min}, {lam_max}]",
                                        "the start is outside")
            status = _from_one(st, guess, lam0, lam_min, lam_max, direction)
    except V.BudgetExceeded:
        status = ContinuationStatus.BUDGET_EXCEEDED
    finally:
        kind.budget = None
    if options.progress is not None:
        budget.report(f"{kind.name or 'continuation'}: {status.name}, {len(st.points)} points, "
                      f"{st.solves} solves in {budget.elapsed:.1f} s")
    branch = _make_branch(st, status)
    if options.raise_on_failure and not branch.status.ok:
        raise SolverError(f"continuation of {branch.name or 'problem'} stopped after {len(branch)} points: "
                          f"{branch.status.name}: {branch.status.message}", branch)
    return branch


def continue_from_points(kind, pt0, pt1, lam_min: float, lam_max: float, options: ContinuationOptions) -> Branch:
    """:func:`run` started from two converged points (the direction is pt0 -> pt1)."""
    return run(kind, lam_min, lam_max, options, start_points=(pt0, pt1))


def _from_one(st, guess, lam0, lam_min, lam_max, direction):
    kind, o = st.kind, st.o
    first = _solve_at(st, lam0, guess)
    if first is None:
        return ContinuationStatus.START_FAILED
    st.accept(first, 0.0)
    if lam0 == (lam_max if direction > 0 else lam_min):
        return ContinuationStatus.COMPLETED
    # first step: a tiny natural-parameter step, only to get the first secant
    step = 1e-3 * o.ds
    scale = getattr(kind, "lam_scale", 1.0)
    while True:
        lam1 = lam0 + direction * step * scale
        landing = not lam_min < lam1 < lam_max
        lam1 = min(max(lam1, lam_min), lam_max)
        pt = _solve_at(st, lam1, kind.guess_of(first, lam1))
        if pt is not None:
            break
        st.rejected += 1
        step *= 0.5
        if step < o.ds_min:
            return ContinuationStatus.STEP_TOO_SMALL
    st.accept(pt, step)
    _check_tests(st)
    if landing:
        return ContinuationStatus.COMPLETED
    return _loop(st, lam_min, lam_max)


def _from_two(st, pts, lam_min, lam_max):
    a, b = pts
    for pt in (a, b):
        if pt is None:
            return ContinuationStatus.START_FAILED
    st.accept(a, 0.0)
    st.accept(b, st.kind.distance(a, b))
    _check_tests(st)
    lam_b = st.kind.lam(b)
    if not lam_min < lam_b < lam_max:
        return ContinuationStatus.COMPLETED
    return _loop(st, lam_min, lam_max)


def _loop(st, lam_min, lam_max):
    kind, o = st.kind, st.o
    points = st.points
    ds = o.ds
    prev_sign = np.sign(kind.lam(points[-1]) - kind.lam(points[-2]))
    while len(points) < o.max_steps:
        t0, t1 = points[-2], points[-1]
        dt = kind.distance(t1, t0)
        guess = kind.predict(t1, t0, t1, dt, ds)
        new = _correct(st, t1, t0, t1, dt, ds, guess)
        ok = new is not None
        if ok:
            ok = (kind.distance_to_guess(new, guess) <= o.max_corrector_distance * ds
                  and kind.distance(new, t1) > 0)
        if not ok:
            st.rejected += 1
            ds *= 0.5
            if ds < o.ds_min:
                return ContinuationStatus.STEP_TOO_SMALL
            continue
        lam_new = kind.lam(new)
        lam1 = kind.lam(t1)
        if not lam_min < lam_new < lam_max:
            bound = lam_max if lam_new >= lam_max else lam_min
            f = (bound - lam1) / (lam_new - lam1)
            land = _solve_at(st, bound, kind.blend(t1, new, f))
            if land is None:
                st.rejected += 1
                ds *= 0.5
                if ds < o.ds_min:
                    return ContinuationStatus.LAND_FAILED
                continue
            st.accept(land, ds * f)
            _check_fold(st, prev_sign)
            _check_tests(st)
            return ContinuationStatus.COMPLETED
        st.accept(new, ds)
        sign = _check_fold(st, prev_sign)
        _check_tests(st)
        prev_sign = sign if sign != 0 else prev_sign
        label = getattr(kind, "label", None)
        if label is not None:
            kind.budget.tick(0, lambda: label(new))
        it = kind.niter(new)
        if it <= o.easy_iterations:
            ds = min(ds * o.grow, o.ds_max)
        elif it >= o.hard_iterations:
            ds = max(ds * o.shrink, o.ds_min)
    return ContinuationStatus.MAX_STEPS


def _check_fold(st, prev_sign):
    """Detect (and locate) a fold between the last three points; return the last secant sign."""
    kind, o, points = st.kind, st.o, st.points
    sign = np.sign(kind.lam(points[-1]) - kind.lam(points[-2]))
    if not o.detect_folds or len(points) < 3 or sign == 0 or prev_sign == 0 or sign == prev_sign:
        return sign
    i = len(points) - 3
    a, c = points[i], points[i + 2]
    d_ac = kind.distance(c, a)
    turn = prev_sign  # +1: lam was increasing -> a maximum
    evals = {"n": 0}
    cache = {}

    def point_at(sig):
        if sig in cache:
            return cache[sig]
        evals["n"] += 1
        pt = _correct(st, a, a, c, d_ac, sig, kind.blend(a, c, sig / d_ac))
        cache[sig] = pt
        return pt

    def objective(sig):
        pt = point_at(sig)
        if pt is None:
            return np.inf
        return -turn * kind.lam(pt)

    if o.locate_folds:
        r = minimize_scalar(objective, bounds=(0.0, d_ac), method="bounded",
                            options={"xatol": o.fold_tol, "maxiter": 200})
        best = point_at(float(r.x))
        located = bool(r.success) and best is not None
    else:  # recorded at the middle point of the turn
        best, located = None, False
    if best is None:  # fall back to the middle point of the bracket
        best = points[i + 1]
    rec = kind.record(best)
    s_fold = st.s[i] + kind.distance(best, a)
    st.specials.append(SpecialPoint(kind="fold", index=i, lam=float(kind.lam(best)), s=float(s_fold),
                                    bracket=(float(st.s[i]), float(st.s[i + 2])), p=np.array(rec["p"], dtype=float),
                                    located=located, width=float(o.fold_tol if located else d_ac),
                                    evaluations=evals["n"], data=dict(rec.get("data", {})),
                                    solution=rec.get("solution")))
    return sign


def _check_tests(st):
    """Locate every test function that changed sign between the last two points."""
    if len(st.points) < 2 or not st.tests[-1]:
        return
    g_a, g_b = st.tests[-2], st.tests[-1]
    for name in g_b:
        ga, gb = g_a.get(name, math.nan), g_b[name]
        if not (math.isfinite(ga) and math.isfinite(gb)) or ga == 0.0 or np.sign(ga) == np.sign(gb):
            continue
        j = len(st.points) - 2
        # labelled when the branch is assembled (a fold on this interval may be detected one
        # step later): see _label
        _locate(st, j, name, name, ga, gb)


def _locate(st, j, name, label, ga, gb):
    """Illinois iteration on g(sigma) along the arclength from point j to j + 1."""
    kind, o = st.kind, st.o
    a, b = st.points[j], st.points[j + 1]
    d = kind.distance(b, a)
    lo, hi = (0.0, ga, a), (d, gb, b)  # (sigma, g, point)
    side, evals, best = 0, 0, None
    tf = kind.test_functions
    for _ in range(o.bifurcation_max_evaluations):
        if abs(kind.lam(hi[2]) - kind.lam(lo[2])) <= o.bifurcation_tol:
            break
        s0, g0, _ = lo
        s1, g1, _ = hi
        sig = (s0 * g1 - s1 * g0) / (g1 - g0)
        w = s1 - s0
        sig = min(max(sig, s0 + 0.02 * w), s1 - 0.02 * w)  # strictly inside
        evals += 1
        pt = _correct(st, a, a, b, d, sig, kind.blend(a, b, sig / d))
        if pt is None:
            break
        g = tf(pt).get(name, math.nan)
        if not math.isfinite(g):
            break
        if g == 0.0:
            lo = hi = (sig, g, pt)
            break
        if np.sign(g) == np.sign(g1):
            hi = (sig, g, pt)
            if side == 1:
                lo = (lo[0], 0.5 * lo[1], lo[2])
            side = 1
        else:
            lo = (sig, g, pt)
            if side == -1:
                hi = (hi[0], 0.5 * hi[1], hi[2])
            side = -1
    width = abs(kind.lam(hi[2]) - kind.lam(lo[2]))
    located = width <= o.bifurcation_tol
    best = lo if abs(lo[1]) <= abs(hi[1]) else hi
    pt = best[2]
    rec = kind.record(pt)
    data = dict(rec.get("data", {}))
    data["test_function"] = float(best[1])
    lam_lo, lam_hi = sorted((float(kind.lam(lo[2])), float(kind.lam(hi[2]))))
    data["lam_lo"], data["lam_hi"] = lam_lo, lam_hi  # the final bracket in the parameter
    st.specials.append(SpecialPoint(kind=label, index=j, lam=float(kind.lam(pt)), s=float(st.s[j] + best[0]),
                                    bracket=(float(st.s[j] + lo[0]), float(st.s[j] + hi[0])),
                                    p=np.array(rec["p"], dtype=float), located=bool(located), width=float(width),
                                    evaluations=evals, data=data, solution=rec.get("solution"), test=name))


def _label(st):
    """Label the test-function crossings (``kind.classify(name, near_fold)``; None drops one)."""
    from dataclasses import replace

    classify = getattr(st.kind, "classify", None)
    folds = [sp for sp in st.specials if sp.kind == "fold"]
    out = list(folds)
    for sp in st.specials:
        if sp.kind == "fold":
            continue
        near_fold = any(f.index in (sp.index - 1, sp.index) for f in folds)
        label = classify(sp.test, near_fold) if classify is not None else sp.test
        if label is not None:
            out.append(replace(sp, kind=label))
    return out


def _make_branch(st, status) -> Branch:
    kind, points = st.kind, st.points
    st.specials = _label(st)
    npts = len(points)
    recs = [kind.record(pt) for pt in points]
    keys = sorted(recs[0].get("data", {})) if npts else []
    k = len(recs[0]["p"]) if npts else 1
    return Branch(
        status=status,
        lam=np.array([kind.lam(pt) for pt in points], dtype=float),
        s=np.array(st.s[:npts], dtype=float),
        p=np.array([r["p"] for r in recs], dtype=float).reshape(npts, k),
        niter=np.array([kind.niter(pt) for pt in points], dtype=int),
        nodes=np.array([r["nodes"] for r in recs], dtype=int),
        max_rms_residual=np.array([r["rms"] for r in recs], dtype=float),
        max_bc_residual=np.array([r["bc_res"] for r in recs], dtype=float),
        converged=np.ones(npts, dtype=bool),
        ds=np.array(st.ds_used[:npts], dtype=float),
        data={key: np.array([r["data"][key] for r in recs], dtype=float) for key in keys},
        special_points=tuple(sorted(st.specials, key=lambda sp: sp.s)),
        solutions=tuple(r["solution"] for r in recs),
        options=st.o,
        rejected_steps=st.rejected,
        nfev_solves=st.solves,
        remeshes=st.remeshes,
        name=kind.name,
        test_values=tuple(st.tests),
    )
