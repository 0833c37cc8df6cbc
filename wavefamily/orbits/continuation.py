"""Continuation of periodic orbits in a parameter with the Floquet multipliers monitored.

Natural-parameter continuation with :func:`wavefamily.orbits.shoot` as the corrector (secant
predictor in (x, T, theta) from the last two points), the non-trivial multipliers computed at
every point, and the bifurcations where they cross the unit circle detected between consecutive
points and located:

* ``branch_point``  a real multiplier through +1 and the branch continues on the other side
  (e.g. the reflection-symmetric flat orbit losing its symmetric stability: a pitchfork);
* ``period_doubling``  a real multiplier through -1;
* ``torus``  a complex pair through the unit circle (Neimark-Sacker);
* ``fold``  the corrector cannot continue and the leading real multiplier approaches +1: at a
  generic fold the Floquet exponent sigma = log(mu) / T goes like sqrt(lam - lam_f), so lam_f is
  located by extrapolating sigma^2 (linear in lam) from the last points to zero.

Crossings are located by the Illinois (modified regula falsi) method on g(lam) = |mu(lam)| - 1
for the crossing multiplier, each evaluation a shooting solve from the nearest point, until the
bracket is below ``locate_tol`` (default 1e-5) in lam.  Natural-parameter continuation cannot
turn at a fold; ``continue_orbits(..., method="arclength")`` runs the package's continuation core
(:mod:`wavefamily.continuation.orbits`: pseudo-arclength with the bordered Newton-Krylov
corrector, through folds; docs/continuation.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from wavefamily._validate import Budget, BudgetExceeded, ValidationError, boolean, choice, integer, real
from wavefamily.errors import SolverError
from wavefamily.orbits.core import OrbitKind, OrbitOptions, OrbitStatus, PeriodicOrbit, shoot, usable_orbit

__all__ = ["OrbitBifurcation", "OrbitBranch", "continue_orbits", "chain_family"]


@dataclass(frozen=True)
class OrbitBifurcation:
    """A bifurcation found along an orbit branch.

    kind : "branch_point" | "period_doubling" | "torus" | "fold"
    lam : located parameter value
    bracket : (lo, hi) bracket of lam at the end of the location (width <= locate_tol if located)
    multiplier : the crossing multiplier at the located point (for a fold: the last computed one)
    located : bool -- the bracket reached locate_tol (fold: the extrapolation used >= 3 points)
    """

    kind: str
    lam: float
    bracket: tuple
    multiplier: complex
    located: bool


@dataclass(frozen=True)
class OrbitBranch:
    """Points (lam, PeriodicOrbit) in continuation order, bifurcations, and how the run ended.

    status : "done" (reached lam_end) | "corrector_failed" (a fold or the end of the basin:
    see ``bifurcations``) | "budget" | "turned" (method="arclength": the branch turned at a fold
    and left the interval at its other end).
    """

    lams: tuple
    orbits: tuple = field(repr=False)
    bifurcations: tuple
    status: str
    message: str

    @property
    def periods(self) -> np.ndarray:
        return np.array([o.period for o in self.orbits])

    @property
    def stable(self) -> np.ndarray:
        return np.array([o.stability.value == "stable" for o in self.orbits])


_usable = usable_orbit


def _crossings(mu):
    """Counts of non-trivial multipliers outside the unit circle: (real > 1, real < -1, complex)."""
    mu = np.asarray(mu, dtype=complex)
    out = np.abs(mu) > 1.0
    real_ = np.abs(mu.imag) <= 1e-9 * np.maximum(1.0, np.abs(mu))
    return (int(np.sum(out & real_ & (mu.real > 0))), int(np.sum(out & real_ & (mu.real < 0))),
            int(np.sum(out & ~real_)))


def _g(orbit, kind):
    """Test function |mu_c| - 1 for the multiplier of the class of ``kind`` nearest the unit circle
    (in |log |mu||, so that a large multiplier that just crossed beats a tiny one)."""
    mu = np.asarray(orbit.info.get("nontrivial", []), dtype=complex)
    real_ = np.abs(mu.imag) <= 1e-9 * np.maximum(1.0, np.abs(mu))
    sel = {"branch_point": real_ & (mu.real > 0), "period_doubling": real_ & (mu.real < 0),
           "torus": ~real_}[kind]
    cand = mu[sel]
    if cand.size == 0:
        return math.nan, complex(math.nan)
    with np.errstate(divide="ignore"):
        j = int(np.argmin(np.abs(np.log(np.abs(cand)))))  # nearest the circle in log-modulus
    return float(abs(cand[j]) - 1.0), complex(cand[j])


def continue_orbits(family, orbit0: PeriodicOrbit, lam0: float, lam_end: float, dlam: float, *,
                    options: OrbitOptions | None = None, locate_tol: float = 1e-5, max_points: int = 200,
                    max_seconds: float | None = None, raise_on_failure: bool = False, progress=None,
                    method: str = "natural", lam_other: float | None = None) -> OrbitBranch:
    """Continue ``orbit0`` (a converged orbit of ``family(lam0)``) to ``lam_end`` in steps ``dlam``.

    ``method="arclength"`` runs the package's continuation core instead
    (:func:`wavefamily.continuation.orbits.continue_orbit_branch`: pseudo-arclength through
    folds, bifurcations located on the multipliers' test functions to ``locate_tol``, first step
    ``dlam``); the branch then ends where it leaves [min(lam0, lam_end), max(lam0, lam_end)] (or
    [lam_other, lam_end] if ``lam_other`` is given, for a branch that turns at a fold and runs
    back past lam0).  Kind PERIODIC only.  "natural" (the default): natural-parameter steps
    as below, stopping at a fold.

    Parameters
    ----------
    family : callable lam -> FlowSystem
        The system at parameter lam (same state layout for every lam).
    orbit0 : PeriodicOrbit
        Converged at lam0 (its kind is kept along the branch).
    lam0, lam_end, dlam : float
        Start, end and step size (> 0; the direction is that of lam_end - lam0).
    options : OrbitOptions for every shooting solve.
    locate_tol : bracket width in lam at which a crossing counts as located.
    max_points, max_seconds : the budget (points, including location solves).
    raise_on_failure : raise SolverError (branch attached) unless the status is "done".
    progress : callable(str) or None.

    Returns
    -------
    OrbitBranch
    """
    lam0 = real("lam0", lam0)
    lam_end = real("lam_end", lam_end)
    dlam = real("dlam", dlam, 0.0, lo_open=True)
    locate_tol = real("locate_tol", locate_tol, 0.0, lo_open=True)
    integer("max_points", max_points, 2)
    boolean("raise_on_failure", raise_on_failure)
    choice("method", method, ("natural", "arclength"))
    if not isinstance(orbit0, PeriodicOrbit) or not _usable(orbit0):
        raise ValidationError("orbit0", orbit0, "a converged PeriodicOrbit")
    if method == "arclength":
        return _arclength(family, orbit0, lam0, lam_end, dlam, options, locate_tol, max_points, max_seconds,
                          raise_on_failure, progress, lam_other)
    opts = options if options is not None else OrbitOptions()
    kind = orbit0.kind
    direction = 1.0 if lam_end >= lam0 else -1.0
    budget = Budget(max_units=max_points, max_seconds=max_seconds, unit="orbit solves").start()

    def T_of(o):
        return o.info["T_shoot"]

    flagged = []

    def solve(lam, x, T, theta):
        budget.tick()
        o = shoot(family(lam), x, T, kind=kind, theta0=0.0 if theta is None else theta, options=opts,
                  raise_on_failure=False)
        if o.status is OrbitStatus.TRIVIAL_MULTIPLIER:
            # the residual converged; the flow map's discretisation leaves the trivial multiplier
            # off by more than trivial_tol: keep the point (its multipliers are still the
            # monodromy's), and say so in the branch's message
            flagged.append(lam)
        return o

    lams, orbits, bifs = [lam0], [orbit0], []
    status, message = "done", "reached lam_end"
    say = progress or (lambda m: None)
    step = dlam
    try:
        while direction * (lam_end - lams[-1]) > 1e-12:
            lam = lams[-1] + direction * min(step, abs(lam_end - lams[-1]))
            o1 = orbits[-1]
            x, T, th = o1.vector, T_of(o1), o1.info.get("theta")
            if len(orbits) >= 2:  # secant predictor
                o0, l0 = orbits[-2], lams[-2]
                f = (lam - lams[-1]) / (lams[-1] - l0)
                x = o1.vector + f * (o1.vector - o0.vector)
                T = T_of(o1) + f * (T_of(o1) - T_of(o0))
                if th is not None:
                    th = np.asarray(th) + f * (np.asarray(th) - np.asarray(o0.info.get("theta")))
            o = solve(lam, x, T, th)
            if not _usable(o) and len(orbits) >= 2 and step == dlam:  # retry without the secant
                o = solve(lam, o1.vector, T_of(o1), o1.info.get("theta"))
            if not _usable(o):
                if step / 2 >= locate_tol:  # halve the step: close in on a fold
                    step /= 2
                    continue
                status = "corrector_failed"
                message = f"no orbit at lam = {lam:.10g} from lam = {lams[-1]:.10g}: {o.status.code}"
                fold = _fold(lams, orbits, lam, locate_tol)
                if fold is not None:
                    bifs.append(fold)
                    message += f"; fold at lam = {fold.lam:.10g} (extrapolated)"
                break
            c_prev = _crossings(orbits[-1].info.get("nontrivial", []))
            c_new = _crossings(o.info.get("nontrivial", []))
            for idx, name in enumerate(("branch_point", "period_doubling", "torus")):
                if c_prev[idx] != c_new[idx]:
                    bifs.append(_locate(name, lams[-1], orbits[-1], lam, o, solve, T_of, locate_tol))
                    say(f"  {name} near lam = {bifs[-1].lam:.8g}")
            lams.append(lam)
            orbits.append(o)
            say(f"  lam = {lam:.8g}: T = {o.period:.10g}, |mu|max = {o.max_nontrivial:.6g}, {o.stability.value}")
    except BudgetExceeded:
        status, message = "budget", f"budget used up ({budget.used} orbit solves)"
    if flagged:
        message += (f"; {len(flagged)} point(s) with the trivial multiplier off by more than trivial_tol "
                    f"(h = {', '.join(f'{v:.6g}' for v in flagged[:5])}): refine the flow map's steps there")
    branch = OrbitBranch(lams=tuple(lams), orbits=tuple(orbits), bifurcations=tuple(bifs), status=status,
                         message=message)
    if raise_on_failure and status != "done":
        raise SolverError(f"continue_orbits: {status}: {message}", branch)
    return branch


def _arclength(family, orbit0, lam0, lam_end, dlam, options, locate_tol, max_points, max_seconds,
               raise_on_failure, progress, lam_other):
    """continue_orbits(method="arclength"): the continuation core, its Branch as an OrbitBranch."""
    from wavefamily.continuation import ContinuationOptions, ContinuationStatus
    from wavefamily.continuation.orbits import continue_orbit_branch

    if orbit0.kind is not OrbitKind.PERIODIC:
        raise ValidationError("orbit0", orbit0.kind.value, "an orbit of kind periodic for method='arclength'")
    other = lam0 if lam_other is None else real("lam_other", lam_other)
    lo, hi = min(other, lam_end), max(other, lam_end)
    if not lo < hi or not lo <= lam0 <= hi:
        raise ValidationError("lam_other", lam_other, f"a value that puts lam0 = {lam0} inside [lam_other, lam_end]")
    direction = 1 if lam_end >= lam0 else -1
    ds = max(dlam, 1e-6)
    copts = ContinuationOptions(ds=ds, ds_min=min(1e-7, ds), ds_max=max(4 * ds, ds), max_steps=max(max_points, 3),
                                bifurcation_tol=locate_tol, max_seconds=max_seconds, progress=progress,
                                progress_every=10.0, raise_on_failure=False)
    br = continue_orbit_branch(family, orbit0, lam0, lo, hi, direction=direction, orbit_options=options,
                               options=copts)
    orbits = tuple(p.orbit for p in br.solutions)
    bifs = []
    for sp in br.special_points:
        mu = sp.solution.multipliers if sp.solution is not None else np.zeros(0)
        m = complex(mu[int(np.argmin(np.abs(np.abs(mu) - 1.0)))]) if mu.size else complex(math.nan)
        bracket = (sp.data.get("lam_lo", sp.lam), sp.data.get("lam_hi", sp.lam))  # a fold: its located lam
        bifs.append(OrbitBifurcation(sp.kind, sp.lam, bracket, m, sp.located))
    reached = br.status is ContinuationStatus.COMPLETED and abs(br.lam[-1] - lam_end) <= 1e-12 * max(1.0, abs(lam_end))
    if br.status is ContinuationStatus.BUDGET_EXCEEDED:
        status = "budget"
    elif reached:
        status = "done"
    elif br.status is ContinuationStatus.COMPLETED:
        status = "turned"
    else:
        status = "corrector_failed"
    message = f"{br.status.name}: {br.status.message}" + (
        f"; folds at lam = {', '.join(f'{f.lam:.10g}' for f in br.folds)}" if br.folds else "")
    branch = OrbitBranch(lams=tuple(float(v) for v in br.lam), orbits=orbits, bifurcations=tuple(bifs),
                         status=status, message=message)
    if raise_on_failure and status != "done":
        raise SolverError(f"continue_orbits: {status}: {message}", branch)
    return branch


def _locate(name, la, oa, lb, ob, solve, T_of, tol):
    """Illinois iteration on g(lam) = |mu_c| - 1 between two converged points."""
    ga, _ = _g(oa, name)
    gb, mb = _g(ob, name)
    if not (math.isfinite(ga) and math.isfinite(gb)) or ga * gb > 0:
        lam = 0.5 * (la + lb)
        return OrbitBifurcation(name, lam, (min(la, lb), max(la, lb)), mb, False)
    side = 0
    for _ in range(40):
        if abs(lb - la) <= tol:
            break
        lam = (la * gb - lb * ga) / (gb - ga)
        # keep strictly inside and not too close to an end
        w = lb - la
        lam = min(max(lam, la + 0.02 * w), lb - 0.02 * w) if w > 0 else min(max(lam, lb - 0.02 * w), la + 0.02 * w)
        near = oa if abs(lam - la) < abs(lam - lb) else ob
        o = solve(lam, near.vector, T_of(near), near.info.get("theta"))
        if not _usable(o):
            break
        g, m = _g(o, name)
        if not math.isfinite(g):
            break
        if g * gb < 0:
            la, ga, oa = lb, gb, ob
            lb, gb, ob = lam, g, o
            side = 0
        else:
            lb, gb, ob = lam, g, o
            if side == 1:
                ga *= 0.5
            side = 1
        mb = m
    lo, hi = min(la, lb), max(la, lb)
    lam = (la * gb - lb * ga) / (gb - ga) if gb != ga else 0.5 * (la + lb)
    return OrbitBifurcation(name, float(min(max(lam, lo), hi)), (lo, hi), mb, hi - lo <= tol)


def _fold(lams, orbits, lam_fail, tol):
    """A fold beyond the last point: the branch is smooth in the Floquet exponent
    sigma = log(mu)/T of the real multiplier nearest +1, which passes through 0 at the fold, so
    lam(sigma) is fitted by a polynomial through the last (up to 4) points and evaluated at
    sigma = 0.  None if that multiplier is not approaching +1 (|sigma| T_shoot > 0.5 at the last
    point).  ``located``: the fold lies within tol of the bracket [last point, failed step]."""
    k = min(4, len(orbits))
    if k < 2:
        return None
    sig, ls, mus = [], [], []
    for lam, o in zip(lams[-k:], orbits[-k:]):
        g, m = _g(o, "branch_point")
        if not math.isfinite(g):
            return None
        sig.append(math.log(abs(m)) / o.info["T_shoot"])
        ls.append(lam)
        mus.append(m)
    if abs(sig[-1]) * orbits[-1].info["T_shoot"] > 0.5:
        return None
    coef = np.polyfit(sig, ls, k - 1)
    lam_f = float(np.polyval(coef, 0.0))
    lo, hi = sorted((lams[-1], lam_fail))
    located = (lo - tol <= lam_f <= hi + tol) and hi - lo <= 2 * tol
    return OrbitBifurcation("fold", lam_f, (lo, hi), mus[-1], bool(located))


def chain_family(scene, parameter: str = "effects.h", *, steps: int, integrator: str | None = None,
                 kernel: str | None = "auto"):
    """lam -> ChainSystem(scene with ``parameter`` = lam, steps, kernel=kernel): the chain as a family in
    h (or any dotted scene field: ``filament.links`` is not allowed, it changes the state size);
    ``kernel`` the SBDF2 step's (:class:`wavefamily.orbits.ChainSystem`; "auto": compiled where
    available)."""
    from wavefamily.orbits.chain import ChainSystem

    if parameter == "filament.links":
        raise ValidationError("parameter", parameter, "a scene field that keeps the state size")

    def family(lam):
        return ChainSystem(scene.with_(**{parameter: float(lam)}), steps, integrator, kernel=kernel)

    return family
