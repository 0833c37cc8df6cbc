"""The wall transitions as bifurcations of periodic orbits (issue 10; Fig. WallPeriodVSh).

The chain of ``paper_scene(N, h, wall=True)`` (Eq. microtubule with Eq. wallforce, the wall the
y-z plane, normal i) has periodic orbits in the lab frame.  This module traces its branches in
h = alpha with their Floquet multipliers, by calls of the existing API only:
:func:`wavefamily.orbits.periodic_orbit` for a start, and **one way to trace a branch**: the
continuation core's pseudo-arclength (:func:`wavefamily.continuation.orbits.continue_orbit_branch`,
called by :func:`arclength_branch`; :func:`trace_branch` is a thin wrapper of it that makes the two
start points), which goes through folds and locates every special point with the core's detectors:

* a **fold** (saddle-node of cycles: dh/ds changes sign, a real multiplier through +1 there):
  Brent on h(s) to ``fold_tol`` in arclength, the error in h from :func:`fold_error`; checked by
  halving the time step (:func:`fold_step_check`);
* a **branch point** / **period doubling** / **torus** (a real multiplier through +1 with the
  branch continuing, a real one through -1, a complex pair through the unit circle): a sign change
  of the deflated multipliers' test function of that class, located by Illinois to 1e-5 in h.

:func:`locate_crossing` (brentq on g(h) = mu_c(h) - 1, :func:`critical_value`) and :func:`fit_fold`
(the square-root law fitted to the approach of a fold: h(sigma) = h_f + a sigma^2 + b sigma^3 in the
Floquet exponent sigma = log(mu_c) / T) remain as independent tools (e.g. the comparison in
``scripts/wall_fold_arclength.py``); no branch is traced by them.

**The steps are refined** at a branch's start until the trivial multiplier is 1 to ``trivial_tol``
= 1e-6 (:func:`refine_orbit`: M -> 2 M steps, at most ``max_refine`` times), and the branch is
traced at that M: on orbits whose beads enter the wall zone x < 0 Eq. wallforce switches on as x^2,
and the SBDF2 map at dt = 0.02 leaves the trivial multiplier at 1 + 3e-6 (docs/orbits.md); at
dt = 0.01 it is 1 - 3e-7.

Results are stored through :mod:`wavefamily.store` (the starts, and every solve and multiplier
computation of a branch), so a killed study resumes losing at most the solve in progress.  The
memos are keyed by the study's inputs and the source fingerprint of the solvers (the starts:
:data:`START_MODULES`; the branches: :data:`SOLVER_MODULES`, the shooting and the continuation
core, with their closure), not of this module: an edit of the analysis here does not recompute
the orbits.

The free-end drag model is the scene's ``filament.end_drag`` (default "half": nu b / 2 on the
end bead, the trapezoidal lumping); :func:`wall_scene` takes it as a parameter.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from wavefamily import store
from wavefamily._validate import Budget, BudgetExceeded, ValidationError, choice, integer, real
from wavefamily.errors import SolverError
from wavefamily.orbits.core import (OrbitKind, OrbitOptions, OrbitStatus, PeriodicOrbit, Stability, refine_orbit,
                                    shoot, usable_orbit)

__all__ = ["WallPoint", "Transition", "WallBranch", "wall_scene", "refine_orbit", "critical_value",
           "crossings", "fit_fold", "locate_crossing", "trace_branch", "point_record", "wall_study", "load_study",
           "study_memo", "SOLVER_MODULES", "START_MODULES", "ARCLENGTH_MODULES", "turn_index", "fold_step_check",
           "branch_summaries", "CROSSING_KINDS", "BRANCHES", "STUDY_FILE", "arclength_branch",
           "fold_error", "jump_ratio", "JUMP_RATIO"]

#: the solvers of a branch's start (periodic_orbit from the straight start, refined): its memo's fingerprint
START_MODULES = ("wavefamily.orbits.chain", "wavefamily.orbits.continuation")
#: the solvers of :func:`trace_branch` / :func:`arclength_branch` (the study memo's fingerprint)
SOLVER_MODULES = START_MODULES + ("wavefamily.continuation.orbits", "wavefamily.continuation.core")
ARCLENGTH_MODULES = SOLVER_MODULES
CROSSING_KINDS = ("branch_point", "period_doubling", "torus")
_REAL_TOL = 1e-9  # |Im mu| <= this * max(1, |mu|): a real multiplier (Arnoldi returns exact conjugate pairs)


def wall_scene(links: int, h: float, end_drag: str = "half"):
    """``paper_scene(links, h, wall=True)`` with the free-end drag model ``end_drag`` ("half" | "full")."""
    from wavefamily.scene import END_DRAGS, paper_scene

    links = integer("links", links, 2, 4096)
    h = real("h", h, -1.0, 1.0, lo_open=True, hi_open=True)
    end_drag = choice("end_drag", end_drag, tuple(END_DRAGS))
    sc = paper_scene(links, h=h, wall=True)
    return sc.with_(**{"filament.end_drag": end_drag}) if end_drag != sc.filament.end_drag else sc


# ---- points -----------------------------------------------------------------------------------

@dataclass(frozen=True)
class WallPoint:
    """One orbit of a branch, as stored.

    h : parameter; P : P' = omega0 T (T for a generic system without units); T : period;
    steps : M (flow map of M steps of T/M); mu : non-trivial multipliers, complex, shape (k,)
    (by decreasing modulus); trivial_error : |mu_trivial - 1|; residual; status (OrbitStatus code);
    stability ("stable" | "unstable" | "critical"); flatness : x_rms / y_rms of the middle half of
    the chain in the orbit's start snapshot (x the wall normal; ~0 flat, O(1) out of plane), nan
    for a generic system; vector : the flow map's state, shape (n,).
    """

    h: float
    P: float
    T: float
    steps: int | None
    mu: np.ndarray = field(repr=False)
    trivial_error: float
    residual: float
    status: str
    stability: str
    flatness: float
    vector: np.ndarray = field(repr=False)

    @property
    def max_mu(self) -> float:
        return float(np.max(np.abs(self.mu))) if self.mu.size else 0.0

    @property
    def stable(self) -> bool:
        return self.stability == "stable"

    @classmethod
    def from_record(cls, rec: dict) -> "WallPoint":
        mu = np.array([complex(a, b) for a, b in rec["mu"]], dtype=complex)
        return cls(h=float(rec["h"]), P=float(rec["P"]), T=float(rec["T"]), steps=rec.get("steps"), mu=mu,
                   trivial_error=float(rec["trivial_error"]), residual=float(rec["residual"]),
                   status=rec["status"], stability=rec["stability"], flatness=float(rec["flatness"]),
                   vector=np.asarray(rec["vector"], dtype=float))


def _flatness(state) -> float:
    r = np.asarray(state)
    if r.ndim != 2 or r.shape[1] != 3:
        return math.nan
    N = r.shape[0]
    m = r[N // 4: 3 * N // 4]
    return float(np.sqrt(np.mean((m[:, 0] - m[:, 0].mean()) ** 2)) /
                 max(np.sqrt(np.mean((m[:, 1] - m[:, 1].mean()) ** 2)), 1e-300))


def point_record(h: float, orbit: PeriodicOrbit, omega0: float | None = None) -> dict:
    """The JSON-able record of one orbit at h (see :class:`WallPoint`); P' = omega0 T with
    ``omega0`` given or from ``orbit.info`` (T itself if neither: a system without units)."""
    mu = np.asarray(orbit.info.get("nontrivial", []), dtype=complex)
    om = omega0 if omega0 is not None else orbit.info.get("omega0")
    P = orbit.period * om if om is not None else orbit.period
    return {"h": float(h), "P": float(P), "T": float(orbit.info.get("T_shoot", orbit.period)),
            "steps": orbit.steps, "mu": [[float(m.real), float(m.imag)] for m in mu],
            "multipliers": [[float(m.real), float(m.imag)] for m in orbit.multipliers],
            "trivial_error": float(orbit.trivial_error), "residual": float(orbit.residual),
            "status": orbit.status.code, "stability": orbit.stability.value,
            "flatness": _flatness(orbit.state), "vector": [float(v) for v in orbit.vector],
            "flow_maps": int(orbit.flow_maps), "seconds": float(orbit.seconds),
            "omega0": om}


def _orbit_from_record(rec: dict) -> PeriodicOrbit:
    """A PeriodicOrbit rebuilt from a stored record (to continue from it after a resume)."""
    mu = np.array([complex(a, b) for a, b in rec["mu"]], dtype=complex)
    mult = np.array([complex(a, b) for a, b in rec["multipliers"]], dtype=complex)
    status = {s.code: s for s in OrbitStatus}[rec["status"]]
    info = {"T_shoot": rec["T"], "nontrivial": mu, "theta": None, "P": rec["P"], "omega0": rec.get("omega0")}
    vec = np.asarray(rec["vector"], dtype=float)
    return PeriodicOrbit(state=vec, vector=vec, kind=OrbitKind.PERIODIC, period=rec["T"], rotation_rate=None,
                         rotation_period=None, multipliers=mult, trivial_multipliers=np.ones(1, dtype=complex),
                         trivial_error=rec["trivial_error"], stability=Stability(rec["stability"]),
                         max_nontrivial=float(np.max(np.abs(mu))) if mu.size else 0.0, residual=rec["residual"],
                         newton_iterations=0, krylov_iterations=0, flow_maps=0, residual_history=(),
                         status=status, seconds=0.0, steps=rec.get("steps"), info=info)


_usable = usable_orbit


# ---- test functions and crossings -------------------------------------------------------------------

def _real(mu):
    mu = np.asarray(mu, dtype=complex)
    return np.abs(mu.imag) <= _REAL_TOL * np.maximum(1.0, np.abs(mu))


def critical_value(mu, kind: str) -> tuple[float, complex]:
    """The test function g = mu_c - 1 of ``kind`` and the multiplier mu_c, from the non-trivial
    multipliers ``mu`` (complex, shape (k,)):

    branch_point / fold : mu_c the real positive multiplier nearest +1, g = mu_c - 1;
    period_doubling : mu_c the real negative multiplier nearest -1, g = -mu_c - 1 = |mu_c| - 1;
    torus : mu_c the complex multiplier (Im > 0) nearest the unit circle, g = |mu_c| - 1.

    g < 0 inside the unit circle, > 0 outside.  (nan, nan) when there is no such multiplier.
    """
    kind = choice("kind", kind, CROSSING_KINDS + ("fold",))
    mu = np.asarray(mu, dtype=complex)
    re = _real(mu)
    sel = {"branch_point": re & (mu.real > 0), "fold": re & (mu.real > 0), "period_doubling": re & (mu.real < 0),
           "torus": ~re & (mu.imag > 0)}[kind]
    cand = mu[sel]
    if cand.size == 0:
        return math.nan, complex(math.nan, math.nan)
    with np.errstate(divide="ignore"):
        j = int(np.argmin(np.abs(np.log(np.abs(cand)))))
    m = cand[j]
    g = float(m.real - 1.0) if kind in ("branch_point", "fold") else float(abs(m) - 1.0)
    return g, complex(m)


def crossings(mu_a, mu_b) -> list[str]:
    """The kinds of unit-circle crossings between two points: where the count of non-trivial
    multipliers outside the unit circle of a class (real > 1, real < -1, complex) differs."""
    out = []
    for name in CROSSING_KINDS:
        def count(mu):
            mu = np.asarray(mu, dtype=complex)
            o = np.abs(mu) > 1.0
            re = _real(mu)
            return int(np.sum(o & {"branch_point": re & (mu.real > 0), "period_doubling": re & (mu.real < 0),
                                   "torus": ~re}[name]))
        if count(mu_a) != count(mu_b):
            out.append(name)
    return out


@dataclass(frozen=True)
class Transition:
    """Where a branch ends or changes stability.

    kind : "fold" | "branch_point" | "period_doubling" | "torus" | "none" (the corrector failed with
        no multiplier approaching the unit circle: not a bifurcation we can name) | "jump" (a test
        function changed sign without vanishing: the corrector passed between two orbits; :func:`jump_ratio`)
    h : located parameter; error : its uncertainty (brentq: the final bracket's half width plus the
        tolerance; fold: the spread of the fits); bracket : (lo, hi)
    multiplier : the critical multiplier at the point nearest h
    P : P' there; located : error <= the requested tolerance
    method : how it was located; branch : the branch's name; evaluations : solves used
    step_check : for a fold, :func:`fold_step_check`'s dict (the shift of h_f when the time step is halved) or None
    """

    kind: str
    h: float
    error: float
    bracket: tuple
    multiplier: complex
    P: float
    located: bool
    method: str
    branch: str = ""
    evaluations: int = 0
    step_check: dict | None = None

    def record(self) -> dict:
        out = {"kind": self.kind, "h": self.h, "error": self.error, "bracket": list(self.bracket),
               "multiplier": [self.multiplier.real, self.multiplier.imag], "P": self.P, "located": self.located,
               "method": self.method, "branch": self.branch, "evaluations": self.evaluations}
        if self.step_check is not None:
            out["step_check"] = dict(self.step_check)
        return out

    @classmethod
    def from_record(cls, r: dict) -> "Transition":
        return cls(kind=r["kind"], h=r["h"], error=r["error"], bracket=tuple(r["bracket"]),
                   multiplier=complex(*r["multiplier"]), P=r["P"], located=r["located"], method=r["method"],
                   branch=r.get("branch", ""), evaluations=r.get("evaluations", 0), step_check=r.get("step_check"))


def fit_fold(hs, sigmas, Ps=None, *, side: float | None = None) -> dict:
    """The fold h_f from points approaching it (the generic square-root law).

    Parameters
    ----------
    hs : array, shape (k,), k >= 3
        Parameter values on the branch, nearest the fold last or in any order.
    sigmas : array, shape (k,)
        The critical Floquet exponent sigma = log(mu_c) / T at each (-> 0 at the fold).  Near a
        fold h = h_f + a sigma^2 + b sigma^3 + ...: fitted by least squares in (h_f, a[, b]).
    Ps : array, shape (k,), optional
        P' at each; fitted to P_f + c sqrt(|h_f - h|) + d |h_f - h| with h_f from the sigma fit.
    side : +1 if the branch lies at h < h_f (ends going up), -1 if at h > h_f; default from the data.

    Returns
    -------
    dict with h_f, error (the spread of h_f over the fits: orders 2 and 3, all points and the
    nearest k - 1), a, P_f (or nan), P_error (the spread of P_f), and the fits' h_f values.
    """
    hs = np.asarray(hs, dtype=float)
    sg = np.asarray(sigmas, dtype=float)
    if hs.shape != sg.shape or hs.ndim != 1 or hs.size < 3 or not np.all(np.isfinite(sg)):
        raise ValidationError("hs, sigmas", (hs.shape, sg.shape), "equal 1-D arrays of >= 3 finite values")
    order = np.argsort(np.abs(sg))  # nearest the fold first
    hs, sg = hs[order], sg[order]
    Ps_ = None if Ps is None else np.asarray(Ps, dtype=float)[order]

    def fit(idx, deg):
        s = sg[idx]
        A = np.column_stack([np.ones_like(s)] + [s ** p for p in range(2, deg + 1)])
        coef, *_ = np.linalg.lstsq(A, hs[idx], rcond=None)
        return coef

    k = hs.size
    fits = []
    for idx in (np.arange(k), np.arange(k - 1)):
        for deg in (2, 3):
            if idx.size >= deg:  # unknowns: h_f and deg - 1 coefficients
                fits.append(float(fit(idx, deg)[0]))
    main = fit(np.arange(k), 3 if k >= 4 else 2)
    h_f = float(main[0])
    err = float(max(abs(f - h_f) for f in fits)) if fits else math.inf
    if side is None:
        side = 1.0 if np.mean(hs) < h_f else -1.0
    out = {"h_f": h_f, "error": err, "a": float(main[1]), "fits": fits, "side": side, "P_f": math.nan,
           "P_error": math.nan}
    if Ps_ is not None and k >= 3:
        Pf = []
        for hf in [h_f] + fits:
            d = np.abs(hf - hs)
            A = np.column_stack([np.ones(k), np.sqrt(d), d]) if k >= 4 else np.column_stack([np.ones(k), np.sqrt(d)])
            coef, *_ = np.linalg.lstsq(A, Ps_, rcond=None)
            Pf.append(float(coef[0]))
        out["P_f"] = Pf[0]
        out["P_error"] = float(max(abs(p - Pf[0]) for p in Pf))
    return out


def locate_crossing(kind: str, solve, pa: WallPoint, pb: WallPoint, *, tol: float = 1e-5, max_evals: int = 30,
                    branch: str = "") -> Transition:
    """The root of g(h) = mu_c(h) - 1 (:func:`critical_value`) between two points by brentq.

    solve : callable (h, WallPoint nearest) -> WallPoint or None (one shooting solve from that
        point's state, refined; None if it failed).  Memoise it to make the location resumable.
    tol : the location's tolerance in h (brentq's xtol = tol / 4).
    """
    from scipy.optimize import brentq

    kind = choice("kind", kind, CROSSING_KINDS)
    tol = real("tol", tol, 0.0, lo_open=True)
    ga, _ = critical_value(pa.mu, kind)
    gb, mb = critical_value(pb.mu, kind)
    lo, hi = sorted((pa.h, pb.h))
    if not (math.isfinite(ga) and math.isfinite(gb)) or ga * gb > 0:
        return Transition(kind, 0.5 * (pa.h + pb.h), 0.5 * abs(pb.h - pa.h), (lo, hi), mb, math.nan, False,
                          "no sign change of g at the bracket's ends (crossing by counts only)", branch)
    pts = [pa, pb]
    n = [0]

    class _Stop(Exception):
        pass

    def g(h):
        if h == pa.h:
            return ga
        if h == pb.h:
            return gb
        near = min(pts, key=lambda p: abs(p.h - h))
        n[0] += 1
        if n[0] > max_evals:
            raise _Stop("max_evals")
        p = solve(h, near)
        if p is None:
            raise _Stop(f"no orbit at h = {h:.10g}")
        v, _ = critical_value(p.mu, kind)
        if not math.isfinite(v):
            raise _Stop(f"no {kind} multiplier at h = {h:.10g}")
        pts.append(p)
        return v

    try:
        root, rr = brentq(g, pa.h, pb.h, xtol=tol / 4, rtol=4 * np.finfo(float).eps, maxiter=max_evals,
                          full_output=True)
        # the final bracket: the two evaluated points nearest the root with opposite signs of g
        ev = sorted(pts, key=lambda p: p.h)
        gs = [critical_value(p.mu, kind)[0] for p in ev]
        blo, bhi = lo, hi
        for i in range(len(ev) - 1):
            if gs[i] * gs[i + 1] <= 0 and ev[i].h <= root <= ev[i + 1].h:
                blo, bhi = ev[i].h, ev[i + 1].h
        err = max(tol / 4, min(root - blo, bhi - root))
        near = min(pts, key=lambda p: abs(p.h - root))
        _, m = critical_value(near.mu, kind)
        return Transition(kind, float(root), float(err), (blo, bhi), m, float(near.P), err <= tol,
                          f"brentq on g = mu_c - 1 (xtol {tol / 4:g}), {n[0]} shooting solves", branch, n[0])
    except _Stop as exc:
        ev = sorted(pts, key=lambda p: p.h)
        gs = [critical_value(p.mu, kind)[0] for p in ev]
        blo, bhi = lo, hi
        for i in range(len(ev) - 1):
            if math.isfinite(gs[i]) and math.isfinite(gs[i + 1]) and gs[i] * gs[i + 1] <= 0:
                blo, bhi = ev[i].h, ev[i + 1].h
        return Transition(kind, 0.5 * (blo + bhi), 0.5 * (bhi - blo), (blo, bhi), mb, math.nan,
                          0.5 * (bhi - blo) <= tol, f"brentq stopped: {exc}", branch, n[0])


# ---- branches ----------------------------------------------------------------------------------------

@dataclass(frozen=True)
class WallBranch:
    """A traced branch: points in continuation order, the crossings located along it, how it ends.

    name : e.g. "flat" or "out_of_plane"; direction : +1 (h up) or -1
    points : tuple of WallPoint; transitions : tuple of Transition (crossings, then the end if a fold)
    status : "done" (reached h_stop) | "ended" (the corrector found no orbit beyond the last point:
        see ``end``) | "budget" | "no_start"
    end : Transition or None -- how the branch ends (fold, or "none")
    """

    name: str
    direction: float
    points: tuple
    transitions: tuple
    status: str
    message: str
    end: Transition | None = None

    @property
    def hs(self) -> np.ndarray:
        return np.array([p.h for p in self.points])

    @property
    def Ps(self) -> np.ndarray:
        return np.array([p.P for p in self.points])

    @property
    def stable(self) -> np.ndarray:
        return np.array([p.stable for p in self.points])


def _sigma(p: WallPoint) -> float:
    g, m = critical_value(p.mu, "fold")
    if not math.isfinite(g) or m.real <= 0:
        return math.nan
    return math.log(m.real) / p.T


def trace_branch(name: str, family_of_steps, start: PeriodicOrbit, h_start: float, h_stop: float, dh: float, *,
                 memo=None, key: dict | None = None, options: OrbitOptions | None = None, dh_min: float = 1.25e-4,
                 locate_tol: float = 1e-5, trivial_tol: float = 1e-6, max_refine: int = 2, max_points: int = 40,
                 fold_tol: float | None = None, max_seconds: float | None = None, progress=None,
                 replay: bool = False) -> WallBranch:
    """Trace a branch from ``start`` (an orbit at h_start) towards h_stop: a thin wrapper of
    :func:`arclength_branch` (the continuation core's pseudo-arclength, through folds), so that this
    module has one way to trace a branch.

    1. ``start`` is refined (:func:`refine_orbit`: M -> 2 M until its trivial multiplier is 1 to
       ``trivial_tol``); the branch is traced at that M (the flow map must not change along it).
    2. A second orbit one natural step ``dh`` towards h_stop (shooting from the first; the step
       halved down to ``dh_min`` where it fails): the core's first secant.
    3. :func:`arclength_branch` from the two inside [min(h_start, h_stop), max(h_start, h_stop)],
       first and largest arclength step their W-distance (so ~dh per step where the branch is
       straight in h), the core's fold detector (Brent on h(s) to ``fold_tol``, default ds / 100;
       error :func:`fold_error`) and bifurcation detector (the deflated multipliers' test functions,
       Illinois to ``locate_tol`` = 1e-5 in h).  Past a fold the branch comes back (unstable orbits)
       until it lands on the interval's end or ``max_points`` points.

    family_of_steps : callable (h, steps) -> FlowSystem
    memo : a :class:`wavefamily.store.Memo` (or None: nothing stored): the refined start, the second
        orbit, every corrector solve and multiplier computation of the core; key : the study's inputs
        (added to every memo key).
    max_points : points of the branch (the core's max_steps); max_seconds : wall-time budget.
    progress : callable(str) or None
    replay : only read the memo (compute nothing): the branch as far as it was stored, status
        "budget" at the first solve not stored.

    Returns
    -------
    WallBranch
        points in branch order (beyond a fold: the unstable side); transitions: the core's special
        points (fold, branch_point, period_doubling, torus; see :class:`Transition`); status "done"
        (landed on h_stop, no fold), "ended" (a fold was passed: ``end`` is it; or the corrector
        failed: ``end`` of kind "none"), "budget" (max_points, max_seconds or replay).
    """
    dh = real("dh", dh, 0.0, lo_open=True)
    dh_min = real("dh_min", dh_min, 0.0, dh)
    max_points = integer("max_points", max_points, 3, 10_000)
    say = progress or (lambda m: None)
    key = dict(key or {})
    key.update({"branch": name, "dh": dh, "dh_min": dh_min, "trivial_tol": trivial_tol})
    direction = 1.0 if h_stop >= h_start else -1.0
    opts = options if options is not None else OrbitOptions()
    omega0 = start.info.get("omega0")
    store_ = _ReplayMemo(memo) if (replay and memo is not None) else memo

    def memo_(k, fn):
        return store_(k, fn) if store_ is not None else fn()

    lo_h, hi_h = sorted((float(h_start), float(h_stop)))
    try:
        rec0 = memo_({**key, "what": "trace_start", "h": round(float(h_start), 12), "steps": start.steps,
                      "T": float(start.info.get("T_shoot", start.period)), "x": _digest(start.vector)},
                     lambda: point_record(h_start, refine_orbit(family_of_steps, h_start, start, options=opts,
                                                                trivial_tol=trivial_tol, max_refine=max_refine),
                                          omega0))
        o_a = _orbit_from_record(rec0)
        M = o_a.steps
        fam = lambda h: family_of_steps(h, M)  # noqa: E731

        def second(step):
            h1 = float(h_start) + direction * step
            o = shoot(fam(h1), o_a.vector, o_a.info["T_shoot"], kind=o_a.kind, options=opts, raise_on_failure=False)
            return {"ok": o.status is OrbitStatus.CONVERGED, "point": point_record(h1, o, omega0)}
        step, rec1 = dh, None
        while step >= dh_min * (1 - 1e-12):
            r = memo_({**key, "what": "trace_second", "h": round(float(h_start), 12), "step": step, "steps": M}, 
                      lambda step=step: second(step))
            if r["ok"]:
                rec1 = r["point"]
                break
            step *= 0.5
    except BudgetExceeded as exc:
        return WallBranch(name=name, direction=direction, points=(), transitions=(), status="budget",
                          message=f"replay: the start is not stored ({exc})")
    p_a = _point(rec0)
    end: Transition | None
    if rec1 is None:
        end = Transition("none", p_a.h, dh_min, tuple(sorted((p_a.h, p_a.h + direction * dh_min))),
                         critical_value(p_a.mu, "fold")[1], p_a.P, False,
                         f"no orbit one natural step from the start (down to {dh_min:g})", name)
        return WallBranch(name=name, direction=direction, points=(p_a,), transitions=(end,), status="ended",
                          message=end.method, end=end)
    o_b = _orbit_from_record(rec1)
    say(f"  {name}: start h = {p_a.h:.8g} (M = {M}, P' = {p_a.P:.9g}, {p_a.stability}), second h = {rec1['h']:.8g}")
    br, trans, recs = arclength_branch(name, fam, o_a, float(h_start), o_b, rec1["h"], lo_h, hi_h, ds=None,
                                       max_points=max_points, fold_tol=fold_tol, options=opts, memo=store_,
                                       memo_key={**key, "steps": M}, max_seconds=max_seconds, progress=say,
                                       omega0=omega0, locate_tol=locate_tol, first_step="full")
    points = tuple(_point(r) for r in recs) if recs else (p_a, _point(rec1))
    folds = [t for t in trans if t.kind == "fold"]
    code = br.status.name
    if folds:
        status, end = "ended", folds[0]
        message = f"fold at h = {end.h:.10g} +- {end.error:.2g}, then {code.lower()} on the other side"
    elif code == "COMPLETED":
        status, end, message = "done", None, "reached h_stop" if any(abs(p.h - h_stop) < 1e-12 for p in points) \
            else "landed on the interval's end"
    elif code in ("BUDGET_EXCEEDED", "MAX_STEPS"):
        status, end = "budget", None
        message = ("replay: the stored solves end here" if replay else f"{code.lower()}: {br.status.message}")
    else:  # STEP_TOO_SMALL, LAND_FAILED, START_FAILED: the corrector failed without a turn
        last = points[-1]
        status = "ended"
        end = Transition("none", last.h, dh_min, tuple(sorted((last.h, last.h + direction * dh_min))),
                         critical_value(last.mu, "fold")[1], last.P, False,
                         f"the corrector failed beyond the last point ({code}) without a fold", name)
        message = end.method
    for t in trans:
        say(f"  {name}: {t.kind} at h = {t.h:.10g} +- {t.error:.2g}")
    return WallBranch(name=name, direction=direction, points=points, transitions=tuple(trans), status=status,
                      message=message, end=end)


def _point(rec: dict) -> WallPoint:
    p = WallPoint.from_record(rec)
    object.__setattr__(p, "_rec", rec)  # the full record (multipliers, omega0) to continue from it
    return p


class _ReplayMemo:
    """A memo that only reads: a key not stored raises BudgetExceeded (the core then stops with
    status BUDGET_EXCEEDED and returns the branch so far)."""

    def __init__(self, memo):
        self.memo, self.fingerprint = memo, memo.fingerprint

    def path(self, key):
        return self.memo.path(key)

    def __call__(self, key, fn):
        if not self.memo.path(key).exists():
            raise BudgetExceeded("replay (stored results only)", 0, 1)
        return self.memo(key, fn)


def _digest(a) -> str:
    from wavefamily.continuation.orbits import _digest as d

    return d(a)


def turn_index(lams, direction: float) -> int | None:
    """The index of the first point past the first turn of a branch traced in ``direction`` (+1: h
    increasing at first): the first i with direction * (lam[i] - lam[i-1]) < 0, or None."""
    lams = list(lams)
    return next((i for i in range(1, len(lams)) if direction * (lams[i] - lams[i - 1]) < 0), None)


# ---- pseudo-arclength through a fold (the continuation core) ----------------------------------------

def fold_error(s, lam, s_f, lam_f, fold_tol: float):
    """The uncertainty in lam of a fold located by the core (Brent on lam(s) to ``fold_tol`` in
    arclength).  Near the fold lam(s) ~ lam_f - kappa (s - s_f)^2, so an arclength error delta moves
    lam by kappa delta^2; kappa is the curvature of the least-squares parabola through the three
    branch points (s, lam) nearest the fold (shape (k,), k >= 3), a secant estimate at the spacing
    of the points, taken 4-fold for safety.  Returns (error = 4 kappa fold_tol^2, kappa, s and lam
    of that parabola's vertex: a coarse independent estimate of the fold, O(spacing^2) off)."""
    s = np.asarray(s, dtype=float)
    lam = np.asarray(lam, dtype=float)
    idx = np.argsort(np.abs(s - s_f))[:3]
    c2, c1, c0 = np.polyfit(s[idx] - s_f, lam[idx], 2)
    kappa = abs(float(c2))
    s_v = -c1 / (2 * c2) if c2 != 0 else 0.0
    lam_v = c0 - c1 * c1 / (4 * c2) if c2 != 0 else c0
    return float(4.0 * kappa * fold_tol ** 2), kappa, float(s_v + s_f), float(lam_v)


#: a located sign change whose |g| at the end of Illinois is above this fraction of the smaller |g| at the
#: two branch points around it is a discontinuity of the test function ("jump"), not a crossing: on a
#: continuous g Illinois shrinks |g| with the bracket (from ~1e-2 to ~1e-5 in h: by 10^2 .. 10^4)
JUMP_RATIO = 0.1


def jump_ratio(br, sp) -> float:
    """|g| at a located bifurcation (recomputed from its solution's multipliers; the core's stored value
    may carry Illinois' halving) over min |g| at the branch points j, j + 1 that bracket it.  nan-safe:
    0 when it cannot be computed (then the point is taken as located by the core)."""
    from wavefamily.continuation.orbits import test_values

    def g_of(sol):
        mu = getattr(sol, "multipliers", None)
        return abs(test_values(mu).get(sp.test, math.nan)) if mu is not None else math.nan

    j = int(sp.index)
    if sp.solution is None or j + 1 >= len(br.solutions):
        return 0.0
    g_loc = g_of(sp.solution)
    ends = [g_of(br.solutions[j]), g_of(br.solutions[j + 1])]
    ends = [e for e in ends if math.isfinite(e) and e > 0]
    if not ends or not math.isfinite(g_loc):
        return 0.0
    return float(g_loc / min(ends))


def arclength_branch(name: str, family, orbit_a: PeriodicOrbit, h_a: float, orbit_b: PeriodicOrbit, h_b: float,
                     h_min: float, h_max: float, *, ds: float | None = None, max_points: int = 12,
                     fold_tol: float | None = None, options: OrbitOptions | None = None, memo=None,
                     memo_key: dict | None = None, max_seconds: float | None = 3600.0, progress=None,
                     omega0: float | None = None, locate_tol: float = 1e-5, first_step: str = "half"):
    """A branch of the wall scene by the continuation core's pseudo-arclength API
    (:func:`wavefamily.continuation.orbits.continue_orbit_branch` from the two converged orbits
    ``orbit_a`` at h_a and ``orbit_b`` at h_b, same steps M), through folds: the core's fold
    detector (sign change of dh/ds, Brent on h(s) to ``fold_tol`` in arclength) and its bifurcation
    detector (the deflated multipliers' test functions, Illinois to 1e-5 in h) name and locate
    every special point.

    family : callable h -> FlowSystem (fixed M); ds : the first arclength step (default: the
    W-distance of the two orbits times 1/2 (``first_step`` "half") or 1 ("full")); the largest step is
    max(ds, that distance); max_points : points of the branch; locate_tol : the bifurcation
    detector's tolerance in h (``bifurcation_tol``);
    fold_tol : default ds / 100; memo, memo_key : every corrector solve and multiplier computation
    stored (:class:`wavefamily.continuation.orbits.OrbitKindProblem`); max_seconds : the budget.

    Returns
    -------
    (Branch, list of Transition, list of point records (:func:`point_record`, in branch order))
    A fold's ``error`` is :func:`fold_error` (the parabola through the neighbouring points).
    """
    from dataclasses import replace as _replace

    from wavefamily.continuation.options import ContinuationOptions
    from wavefamily.continuation.orbits import OrbitKindProblem, continue_orbit_branch

    opts = options if options is not None else OrbitOptions(max_newton=8)
    probe = OrbitKindProblem(family, opts)
    pa = probe._finish(np.asarray(orbit_a.vector, float), float(orbit_a.info["T_shoot"]), float(h_a), 0, 0.0, 0,
                       multipliers=False)
    pb = probe._finish(np.asarray(orbit_b.vector, float), float(orbit_b.info["T_shoot"]), float(h_b), 0, 0.0, 0,
                       multipliers=False)
    d_ab = probe.distance(pa, pb)
    first_step = choice("first_step", first_step, ("half", "full"))
    ds = (0.5 if first_step == "half" else 1.0) * d_ab if ds is None else real("ds", ds, 0.0, lo_open=True)
    fold_tol = ds / 100.0 if fold_tol is None else real("fold_tol", fold_tol, 0.0, lo_open=True)
    co = ContinuationOptions(ds=ds, ds_min=ds / 64, ds_max=max(ds, d_ab), max_steps=integer("max_points", max_points, 3),
                             easy_iterations=3, hard_iterations=6, fold_tol=fold_tol, max_seconds=max_seconds,
                             progress=progress, raise_on_failure=False, max_corrector_distance=0.75,
                             bifurcation_tol=real("locate_tol", locate_tol, 0.0, lo_open=True))
    br = continue_orbit_branch(family, orbit_a, h_a, h_min, h_max, orbit_options=opts, options=co, orbit1=orbit_b,
                               lam1=h_b, memo=memo, memo_key=memo_key)
    recs = []
    for lam, sol in zip(br.lam, br.solutions):
        o = sol.orbit
        if omega0 is not None:
            o = _replace(o, info={**o.info, "omega0": omega0})
        recs.append(point_record(float(lam), o, omega0))
    trans = []
    for sp in br.special_points:
        sol = sp.solution
        mu = sol.multipliers if sol is not None and sol.multipliers is not None else np.zeros(0, complex)
        P = sol.T * omega0 if (sol is not None and omega0 is not None) else (sol.T if sol is not None else math.nan)
        if sp.kind == "fold":
            err, kappa, s_v, lam_v = fold_error(br.s, br.lam, sp.s, sp.lam, fold_tol)
            g, m = critical_value(mu, "fold") if mu.size else (math.nan, complex(math.nan, math.nan))
            near = br.lam[sp.index:sp.index + 3]
            inner = float(near[np.argmin(np.abs(near - sp.lam))])  # the branch point nearest the fold in h
            trans.append(Transition("fold", float(sp.lam), err, tuple(sorted((inner, float(sp.lam)))), m, float(P),
                                    bool(sp.located) and err <= 1e-5,
                                    f"continuation core: pseudo-arclength, fold of dh/ds located by Brent on h(s) to "
                                    f"{fold_tol:.3g} in arclength ({sp.evaluations} corrector solves); error = 4 kappa "
                                    f"fold_tol^2 (kappa = {kappa:.4g} from the parabola through the 3 nearest "
                                    f"points, whose vertex is at h = {lam_v:.10g})", name, int(sp.evaluations)))
        else:
            kind = sp.kind if sp.kind in CROSSING_KINDS else "branch_point"
            g, m = critical_value(mu, kind) if mu.size else (math.nan, complex(math.nan, math.nan))
            lo, hi = sp.data.get("lam_lo", sp.lam), sp.data.get("lam_hi", sp.lam)
            ratio = jump_ratio(br, sp)
            if ratio > JUMP_RATIO:
                trans.append(Transition("jump", float(sp.lam), float(max(hi - lo, 0.0)), (float(lo), float(hi)), m,
                                        float(P), False, f"continuation core: the test function {sp.test} changed "
                                        f"sign but does not vanish where Illinois ends (|g| there {ratio:.2g} x the "
                                        f"smaller |g| of the two branch points around it; a crossing gives << "
                                        f"{JUMP_RATIO}): a discontinuity, the corrector passed between two orbits, "
                                        f"not a bifurcation ({sp.evaluations} corrector solves)", name,
                                        int(sp.evaluations)))
                continue
            trans.append(Transition(sp.kind, float(sp.lam), float(max(hi - lo, 0.0)), (float(lo), float(hi)), m, float(P),
                                    bool(sp.located), f"continuation core: Illinois on the test function {sp.test} "
                                    f"({sp.evaluations} corrector solves)", name, int(sp.evaluations)))
    return br, trans, recs


# ---- the study -------------------------------------------------------------------------------------

#: branch name -> (h at the straight start, h where the tracing stops)
BRANCHES = {"flat": (0.35, 0.45), "up": (0.40, 0.45), "down": (0.40, 0.30)}
#: the committed summaries of the study (written by scripts/wall_bifurcations.py --commit)
STUDY_FILE = "wall_study_N{links}.json"


def study_memo(folder):
    """The :class:`wavefamily.store.Memo` of the study's orbits in ``folder``, keyed by the solvers'
    source fingerprint (:data:`SOLVER_MODULES`)."""
    return store.Memo(folder, store.fingerprint(*SOLVER_MODULES))


def wall_study(links: int, branches=("flat", "up", "down"), *, memo=None, end_drag: str = "half", dh: float = 0.01,
               dh_min: float = 1.25e-4,
               starts: dict | None = None, options: OrbitOptions | None = None, max_seconds: float | None = None,
               progress=None, on_branch=None, replay: bool = False, kernel: str | None = "auto",
               max_points: int | dict = 24, step_check: int | None = 3, stops: dict | None = None) -> dict:
    """Trace the branches of the wall scene at ``links`` links (:data:`BRANCHES`): each from the
    orbit reached by :func:`periodic_orbit` from the straight start at its start h (simulate to
    steady, then shooting; refined), then :func:`trace_branch` (pseudo-arclength, the continuation
    core) towards its stop h, first step ``dh``; every fold passed is checked by halving the time
    step (:func:`fold_step_check` on the ``step_check``-th stable point before it; None: no check).

    memo : a Memo (:func:`study_memo`) or None; starts, stops : {branch: h} overrides of :data:`BRANCHES`;
    options : OrbitOptions of the corrector (default: max_newton = 8);
    max_points : points per branch (an int, or {branch: int}); max_seconds : budget per branch;
    on_branch : callable(summary) after each branch (to save it);
    replay : build the summary from the memo only (compute nothing; see :func:`trace_branch`);
    kernel : the flow map's SBDF2 step (:class:`wavefamily.orbits.ChainSystem`; "auto": compiled where
    available, which knows the wall term; the orbits agree with numpy to rounding).

    Returns
    -------
    dict (JSON-able): links, end_drag, dh, branches: {name: {status, message, points: [...],
    transitions: [...], end, start_simulation, last_vector}} (points without their state vectors);
    the orbits past a branch's fold (its unstable side) under ``name + "_unstable"``.
    """
    from wavefamily.orbits.chain import ChainSystem, periodic_orbit

    links = integer("links", links, 2, 4096)
    end_drag = choice("end_drag", end_drag, ("half", "full"))
    for b in branches:
        choice("branches", b, tuple(BRANCHES))
    say = progress or (lambda m: None)
    opts = options if options is not None else OrbitOptions(max_newton=8)

    def family_of_steps(h, M):
        return ChainSystem(wall_scene(links, h, end_drag), M, kernel=kernel)

    # the starts are computed by periodic_orbit alone: keyed by its solvers' fingerprint, in the same folder
    start_memo = (store.Memo(memo.folder, store.fingerprint(*START_MODULES)) if memo is not None
                  and hasattr(memo, "folder") else memo)

    def memo_(k, fn):
        return start_memo(k, fn) if start_memo is not None else fn()

    summary = {"links": links, "end_drag": end_drag, "dh": dh, "dh_min": dh_min, "integrator": "sbdf2",
               "dt": wall_scene(links, 0.4, end_drag).run.dt, "method": "pseudo-arclength (trace_branch)",
               "branches": {}}
    for name in branches:
        h0, h1 = BRANCHES[name]
        if starts and name in starts:
            h0 = float(starts[name])
        if stops and name in stops:
            h1 = float(stops[name])

        def fn(h0=h0):
            o = periodic_orbit(wall_scene(links, h0, end_drag), raise_on_failure=False)
            sim = o.info.get("simulation")
            o = refine_orbit(family_of_steps, h0, o)
            rec = point_record(h0, o)
            rec["simulation"] = sim
            return rec
        k0 = {"what": "start", "links": links, "h": h0, "end_drag": end_drag}
        if replay and (start_memo is None or not start_memo.path(k0).exists()):
            summary["branches"][name] = {"status": "no_start", "message": "replay: start not stored", "points": [],
                                         "transitions": [], "end": None, "last_vector": None}
            continue
        rec0 = memo_(k0, fn)
        say(f"{name}: start at h = {h0}: P' = {rec0['P']:.9g}, {rec0['status']}, flatness {rec0['flatness']:.3g}")
        if rec0["status"] not in ("converged", "trivial_multiplier_off"):
            summary["branches"][name] = {"status": "no_start", "message": rec0["status"], "points": [],
                                         "transitions": [], "end": None}
            continue
        mp = max_points.get(name, 24) if isinstance(max_points, dict) else max_points
        br = trace_branch(name, family_of_steps, _orbit_from_record(rec0), h0, h1, dh, memo=memo,
                          key={"links": links, "end_drag": end_drag, "h_start": h0}, options=opts, dh_min=dh_min,
                          max_points=mp, max_seconds=max_seconds, progress=say, replay=replay)
        if step_check:
            br = _with_step_checks(br, family_of_steps, step_check, memo, opts, replay, say)
        summary["branches"].update(branch_summaries(br, rec0))
        if on_branch is not None:
            on_branch(summary)
    return summary


def _with_step_checks(br: WallBranch, family_of_steps, k: int, memo, opts, replay, say) -> WallBranch:
    """``br`` with every fold's Transition carrying its :func:`fold_step_check` (where it could be made)."""
    from dataclasses import replace as _replace

    out = []
    for t in br.transitions:
        if t.kind == "fold":
            i = turn_index([p.h for p in br.points], br.direction)
            stable = [p for p in (br.points[:i] if i is not None else br.points) if p.stable]
            try:
                chk = fold_step_check(family_of_steps, t, stable, k=k, memo=_ReplayMemo(memo) if replay and memo
                                      is not None else memo, options=opts)
            except BudgetExceeded:
                chk = None
            if chk is not None:
                say(f"  {br.name}: step check: the fold moves by {chk['shift']:+.2e} at 2 M (to {chk['h_f_2M']:.8f}; "
                    f"~{chk['h_f_dt0']:.8f} at dt -> 0)")
                t = _replace(t, step_check=chk)
        out.append(t)
    end = next((t for t in out if t.kind == "fold"), br.end)
    return _replace(br, transitions=tuple(out), end=end)


def fold_step_check(family_of_steps, fold: Transition, stable_points, *, k: int = 3, memo=None,
                    options: OrbitOptions | None = None) -> dict | None:
    """The time step's shift of a fold located at fixed M: the k-th stable point before the fold
    (``stable_points`` in branch order, M steps each) shot again with 2 M steps (and with M, by the
    same method: :func:`shoot`'s undeflated multipliers), its critical real multiplier mu_c compared.
    Near the fold h_f - h = c (1 - mu_c)^2 (the square-root law) with c from the M point, so the
    fold moves by dh_f = c [(1 - mu_2M)^2 - (1 - mu_M)^2]; SBDF2 is second order, so dt -> 0 lies a
    further dh_f / 3 on (Richardson).  Returns a dict (h, M, mu_M, mu_2M, P_M, P_2M, c, shift,
    h_f_2M, h_f_dt0, status_2M, residual_2M) or None (fewer than k stable points, no real positive
    multiplier, or a solve failed)."""
    pts = [p for p in stable_points if p.steps]
    if len(pts) < k or not math.isfinite(fold.h):
        return None
    p = pts[-k]
    M, M2 = p.steps, 2 * p.steps
    opts = options if options is not None else OrbitOptions(max_newton=12)

    def shot(steps):
        s1 = family_of_steps(p.h, M)
        sysk = family_of_steps(p.h, steps)
        x = (sysk.start_vector(s1.physical(p.vector), p.T / steps) if steps != M and hasattr(sysk, "start_vector")
             else p.vector)
        o = shoot(sysk, x, p.T, options=opts, raise_on_failure=False)
        return point_record(p.h, o, p.P / p.T if p.T else None)

    def get(steps):
        k_ = {"what": "fold_step_check", "h": round(p.h, 12), "steps": steps, "x": _digest(p.vector), "T": p.T}
        return memo(k_, lambda: shot(steps)) if memo is not None else shot(steps)

    r1, r2 = get(M), get(M2)
    if r1["status"] not in ("converged", "trivial_multiplier_off") or r2["status"] not in ("converged",
                                                                                        "trivial_multiplier_off"):
        return None
    mu1 = critical_value(np.array([complex(*z) for z in r1["mu"]]), "fold")[1].real
    mu2 = critical_value(np.array([complex(*z) for z in r2["mu"]]), "fold")[1].real
    if not (math.isfinite(mu1) and math.isfinite(mu2)) or mu1 >= 1:
        return None
    c = (fold.h - p.h) / (1 - mu1) ** 2
    dh = c * ((1 - mu2) ** 2 - (1 - mu1) ** 2)
    return {"h": p.h, "M": M, "M2": M2, "mu_M": mu1, "mu_2M": mu2, "P_M": r1["P"], "P_2M": r2["P"], "c": c,
            "shift": dh, "h_f_2M": fold.h + dh, "h_f_dt0": fold.h + dh * 4 / 3, "status_2M": r2["status"],
            "residual_2M": r2["residual"]}


def branch_summaries(br: WallBranch, rec0) -> dict:
    """The study's summaries of a traced branch: {name: the points up to its first fold, name +
    "_unstable": the points past it (if any)}; see :func:`wall_study`."""
    i = turn_index([p.h for p in br.points], br.direction) if br.end is not None and br.end.kind == "fold" else None
    if i is None:
        return {br.name: _branch_summary(br, rec0)}
    from dataclasses import replace as _replace

    before = _replace(br, points=br.points[:i])
    after = _replace(br, name=br.name + "_unstable", points=br.points[i:], transitions=(), end=None,
                     status="arclength", message=f"the orbits beyond the fold of {br.name!r} (pseudo-arclength)")
    return {br.name: _branch_summary(before, rec0), after.name: _branch_summary(after, {"simulation": None})}


def _branch_summary(br: WallBranch, rec0) -> dict:
    return {"status": br.status, "message": br.message, "start_simulation": rec0.get("simulation"),
            "points": [{"h": p.h, "P": p.P, "T": p.T, "steps": p.steps, "stability": p.stability,
                        "max_mu": p.max_mu, "mu": [[float(m.real), float(m.imag)] for m in p.mu],
                        "trivial_error": p.trivial_error, "residual": p.residual, "status": p.status,
                        "flatness": p.flatness} for p in br.points],
            "transitions": [t.record() for t in br.transitions],
            "end": br.end.record() if br.end is not None else None,
            # the last point's flow-map state (to restart there, e.g. a time-stepping check of the end)
            "last_vector": [float(v) for v in br.points[-1].vector] if br.points else None,
            # the last stable point's (its index in points, and its state)
            **_last_stable(br.points)}


def _last_stable(points) -> dict:
    i = next((j for j in range(len(points) - 1, -1, -1) if points[j].stable), None)
    return {"last_stable_index": i, "last_stable_vector": None if i is None else [float(v) for v in points[i].vector]}


def load_study(links: int, folder=None) -> dict | None:
    """The committed study summary at ``links`` (``wavefamily/orbits/wall_study_N{links}.json``, sealed
    by :mod:`wavefamily.store` and verified on read) or None if absent or damaged.

    The summary carries ``provenance``: when and by which command it was made, the solver source
    fingerprint that computed it and whether that is the current source's (``current``: False means
    the solvers changed since; rerun ``scripts/wall_bifurcations.py`` to recompute through the memos).
    """
    from pathlib import Path

    folder = Path(folder) if folder is not None else Path(__file__).parent
    rec = store.read_json(folder / STUDY_FILE.format(links=integer("links", links, 2, 4096)))
    if rec is None:
        return None
    made = rec.get("solver_fingerprint")
    now = store.fingerprint(*SOLVER_MODULES)
    return {**rec["summary"], "provenance": {"created": rec.get("created"), "made_by": rec.get("made_by"),
                                             "solver_fingerprint": made, "current_fingerprint": now,
                                             "current": made == now}}
