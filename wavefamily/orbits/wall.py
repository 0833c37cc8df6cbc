"""The wall transitions as bifurcations of periodic orbits (issue 10; Fig. WallPeriodVSh).

The chain of ``paper_scene(N, h, wall=True)`` (Eq. microtubule with Eq. wallforce, the wall the
y-z plane, normal i) has periodic orbits in the lab frame.  This module traces its branches in
h = alpha with their Floquet multipliers, by calls of the existing API only
(:func:`wavefamily.orbits.periodic_orbit` for a start, :func:`wavefamily.orbits.continuation.continue_orbits`
for every step in h, :func:`wavefamily.orbits.shoot` to refine a point), and locates where each
branch ends or changes stability:

* a **branch point** / **period doubling** / **torus** (a real multiplier through +1 with the
  branch continuing, a real one through -1, a complex pair through the unit circle) between two
  points of a branch is located as the scalar root of the test function
  ``g(h) = mu_c(h) - 1`` (:func:`critical_value`) by ``scipy.optimize.brentq``, each evaluation
  one shooting solve from the nearer end of the bracket;
* a **fold** (the corrector finds no orbit beyond the last point, the critical real multiplier
  going to +1) is located by fitting the approach of the critical multiplier and of P' to the
  generic square-root law, from the points close to it (:func:`fit_fold`): with the Floquet
  exponent sigma = log(mu_c) / T of the critical multiplier, h(sigma) = h_f + a sigma^2 + b
  sigma^3 (smooth through the fold, where sigma = 0), and P'(h) = P_f + c sqrt(h_f - h) + d (h_f - h);
  the stated error is the spread of h_f between fits on different point subsets and orders.

**The steps are refined** until the trivial multiplier is 1 to ``trivial_tol`` = 1e-6
(:func:`refine_orbit`: M -> 2 M steps, at most ``max_refine`` times): on orbits whose beads enter
the wall zone x < 0 Eq. wallforce switches on as x^2, and the SBDF2 map at dt = 0.02 leaves the
trivial multiplier at 1 + 3e-6 (docs/orbits.md); at dt = 0.01 it is 1 - 3e-7.

Results are stored through :mod:`wavefamily.store` (one memo per step of a branch and per
evaluation of a location), so a killed study resumes losing at most the solve in progress.  The
memos are keyed by the study's inputs and the source fingerprint of the solvers
(``wavefamily.orbits.chain``, ``wavefamily.orbits.continuation`` and their closure; see
:data:`SOLVER_MODULES`), not of this module: an edit of the analysis here does not recompute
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
from wavefamily.orbits.core import OrbitKind, OrbitOptions, OrbitStatus, PeriodicOrbit, Stability, shoot

__all__ = ["WallPoint", "Transition", "WallBranch", "wall_scene", "refine_orbit", "critical_value",
           "crossings", "fit_fold", "locate_crossing", "trace_branch", "point_record", "wall_study", "load_study",
           "study_memo", "SOLVER_MODULES", "CROSSING_KINDS", "BRANCHES", "STUDY_FILE", "arclength_branch",
           "fold_error"]

SOLVER_MODULES = ("wavefamily.orbits.chain", "wavefamily.orbits.continuation")
#: the solvers of :func:`arclength_branch` (its memo's fingerprint)
ARCLENGTH_MODULES = SOLVER_MODULES + ("wavefamily.continuation.orbits", "wavefamily.continuation.core")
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


def _usable(o: PeriodicOrbit) -> bool:
    return o.ok or o.status is OrbitStatus.TRIVIAL_MULTIPLIER


# ---- refinement of the flow map -------------------------------------------------------------------

def refine_orbit(family_of_steps, h: float, orbit: PeriodicOrbit, *, options: OrbitOptions | None = None,
                 trivial_tol: float = 1e-6, max_refine: int = 2) -> PeriodicOrbit:
    """Re-shoot ``orbit`` (at parameter h) with 2 M, 4 M, ... steps until its trivial multiplier is
    1 to ``trivial_tol`` (at most ``max_refine`` doublings; the last result is returned whatever its
    status, so the caller sees ``trivial_multiplier_off`` if refining did not suffice).

    family_of_steps : callable (h, steps) -> FlowSystem (e.g. ``lambda h, M: chain_family(scene, steps=M)(h)``)
    """
    trivial_tol = real("trivial_tol", trivial_tol, 0.0, 1.0, lo_open=True)
    max_refine = integer("max_refine", max_refine, 0, 6)
    o = orbit
    k = 0
    while _usable(o) and not (o.trivial_error <= trivial_tol) and k < max_refine and o.steps:
        M = 2 * o.steps
        system = family_of_steps(h, M)
        T = o.info.get("T_shoot", o.period)
        x = system.start_vector(np.asarray(o.state), T / M) if hasattr(system, "start_vector") else o.vector
        o2 = shoot(system, x, T, kind=o.kind, options=options, raise_on_failure=False,
                   info={k_: v for k_, v in o.info.items() if k_ in ("omega0", "rho0", "integrator", "scene")})
        if not _usable(o2):
            break
        o = o2
        k += 1
    return o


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
        no multiplier approaching the unit circle: not a bifurcation we can name)
    h : located parameter; error : its uncertainty (brentq: the final bracket's half width plus the
        tolerance; fold: the spread of the fits); bracket : (lo, hi)
    multiplier : the critical multiplier at the point nearest h
    P : P' there (fold: the fitted P_f); located : error <= the requested tolerance
    method : how it was located; branch : the branch's name; evaluations : solves used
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

    def record(self) -> dict:
        return {"kind": self.kind, "h": self.h, "error": self.error, "bracket": list(self.bracket),
                "multiplier": [self.multiplier.real, self.multiplier.imag], "P": self.P, "located": self.located,
                "method": self.method, "branch": self.branch, "evaluations": self.evaluations}

    @classmethod
    def from_record(cls, r: dict) -> "Transition":
        return cls(kind=r["kind"], h=r["h"], error=r["error"], bracket=tuple(r["bracket"]),
                   multiplier=complex(*r["multiplier"]), P=r["P"], located=r["located"], method=r["method"],
                   branch=r.get("branch", ""), evaluations=r.get("evaluations", 0))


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
                 locate_tol: float = 1e-5, trivial_tol: float = 1e-6, max_refine: int = 2,
                 max_solves: int = 400, max_seconds: float | None = None, progress=None,
                 replay: bool = False) -> WallBranch:
    """Trace a branch from ``start`` (an orbit at h_start) towards h_stop in steps dh.

    Each step is one call of :func:`continue_orbits` from the last point to the next grid value
    (which halves its step down to ``dh_min`` where the corrector fails: the approach of a fold);
    its last point is refined (:func:`refine_orbit`) and stored; crossings of the unit circle
    between consecutive points are located by :func:`locate_crossing` to ``locate_tol``; where no
    orbit exists beyond a point, the end is fitted by :func:`fit_fold`.

    family_of_steps : callable (h, steps) -> FlowSystem
    memo : a :class:`wavefamily.store.Memo` (or None: nothing stored); key : the study's inputs
        (added to every memo key).
    max_solves, max_seconds : the budget (orbit solves; a BudgetExceeded ends with status "budget").
    progress : callable(str) or None
    replay : only read the memo (compute nothing): the branch as far as it was stored, status "budget"
        at the first step not stored.

    Returns
    -------
    WallBranch
    """
    from wavefamily.orbits.continuation import continue_orbits

    dh = real("dh", dh, 0.0, lo_open=True)
    dh_min = real("dh_min", dh_min, 0.0, dh)
    say = progress or (lambda m: None)
    budget = Budget(max_units=max_solves, max_seconds=max_seconds, unit="orbit solves").start()
    key = dict(key or {})
    key.update({"branch": name, "dh": dh, "dh_min": dh_min, "trivial_tol": trivial_tol})
    direction = 1.0 if h_stop >= h_start else -1.0
    opts = options if options is not None else OrbitOptions()

    def memo_(k, fn):
        if memo is None:
            return fn()
        if replay and not memo.path(k).exists():  # replay: stored results only, stop at the first missing one
            raise BudgetExceeded("replay (stored results only)", 0, 1)
        return memo(k, fn)

    def solve_at(h, near: WallPoint):
        """One refined shooting solve at h from a stored point (for the location)."""
        def fn():
            budget.tick()
            o0 = _orbit_from_record(near._rec)
            br = continue_orbits(lambda lam: family_of_steps(lam, near.steps), o0, near.h, h, abs(h - near.h),
                                 options=opts, locate_tol=abs(h - near.h) * 2 + 1e-12, max_points=4)
            if br.status != "done":
                return {"ok": False}
            o = refine_orbit(family_of_steps, h, br.orbits[-1], options=opts, trivial_tol=trivial_tol,
                             max_refine=max_refine)
            return {"ok": _usable(o), "point": point_record(h, o, omega0)}
        rec = memo_({**key, "what": "locate", "h": round(float(h), 12), "from": round(near.h, 12),
                     "steps": near.steps}, fn)
        if not rec.get("ok"):
            return None
        return _point(rec["point"])

    omega0 = start.info.get("omega0")
    first = _point(point_record(h_start, start, omega0))
    points = [first]
    transitions = []
    status, message, end = "done", "reached h_stop", None
    h = h_start
    n_grid = int(math.floor(abs(h_stop - h_start) / dh + 1e-9))
    grid = [h_start + direction * dh * (i + 1) for i in range(n_grid)]
    if not grid or abs(grid[-1] - h_stop) > 1e-12:
        grid.append(h_stop)
    t0 = time.perf_counter()
    try:
        for h_next in grid:
            prev = points[-1]

            def step_fn(prev=prev, h_next=h_next):
                budget.tick()
                o0 = _orbit_from_record(prev._rec)
                fam = lambda lam: family_of_steps(lam, prev.steps)  # noqa: E731
                width = abs(h_next - prev.h)
                # one step, no location inside continue_orbits (locate_tol = the step: crossings are
                # located here by brentq); where it fails, again with the step halving down to dh_min
                br = continue_orbits(fam, o0, prev.h, h_next, width, options=opts, locate_tol=width, max_points=3)
                if br.status != "done":
                    br = continue_orbits(fam, o0, prev.h, h_next, width, options=opts, locate_tol=dh_min,
                                         max_points=int(4 * math.log2(max(2.0, dh / dh_min)) + 12))
                recs = [point_record(l_, o_, omega0) for l_, o_ in zip(br.lams[1:], br.orbits[1:])]
                if br.status == "done":
                    o = refine_orbit(family_of_steps, h_next, br.orbits[-1], options=opts,
                                     trivial_tol=trivial_tol, max_refine=max_refine)
                    recs[-1] = point_record(h_next, o, omega0)
                return {"status": br.status, "message": br.message, "points": recs}
            rec = memo_({**key, "what": "step", "from": round(prev.h, 12), "to": round(h_next, 12),
                         "steps": prev.steps}, step_fn)
            new = [_point(r) for r in rec["points"]]
            for p in new:
                q = points[-1]
                for kind in crossings(q.mu, p.mu):
                    say(f"  {name}: {kind} between h = {q.h:.8g} and {p.h:.8g}; locating")
                    tr = locate_crossing(kind, solve_at, q, p, tol=locate_tol, branch=name)
                    transitions.append(tr)
                    say(f"  {name}: {kind} at h = {tr.h:.8g} +- {tr.error:.2g} ({tr.method})")
                points.append(p)
                say(f"  {name}: h = {p.h:.8g}: P' = {p.P:.8g}, |mu|max = {p.max_mu:.4g}, {p.stability}, "
                    f"trivial {p.trivial_error:.2g}, steps {p.steps} ({time.perf_counter() - t0:.0f} s)")
            if rec["status"] != "done":
                status, message = "ended", rec["message"]
                end = _end_of(name, points, direction, dh_min)
                if end is not None:
                    transitions.append(end)
                    say(f"  {name}: ends at h = {end.h:.8g} +- {end.error:.2g}: {end.kind} ({end.method})")
                break
    except BudgetExceeded as exc:
        status = "budget"
        message = ("replay: the stored steps end here" if replay else
                   f"budget used up ({budget.used} orbit solves, {exc})")
    return WallBranch(name=name, direction=direction, points=tuple(points), transitions=tuple(transitions),
                      status=status, message=message, end=end)


def _point(rec: dict) -> WallPoint:
    p = WallPoint.from_record(rec)
    object.__setattr__(p, "_rec", rec)  # the full record (multipliers, omega0) to continue from it
    return p


def _end_of(name, points, direction, dh_min) -> Transition:
    """How a branch ends where the corrector found no orbit beyond ``points[-1]``: a fold if the
    critical real multiplier approaches +1 over the last points (fit of the sqrt law), else "none"."""
    last = points[-1]
    near = [p for p in points[-6:] if math.isfinite(_sigma(p))]
    sig = [_sigma(p) for p in near]
    lo, hi = sorted((last.h, last.h + direction * dh_min))
    g_last, m_last = critical_value(last.mu, "fold")
    # approaching +1: |sigma| T <= 0.5 at the last point and decreasing towards it
    approaching = (len(near) >= 3 and near[-1] is last and abs(sig[-1]) * last.T <= 0.5
                   and abs(sig[-1]) < abs(sig[0]))
    if not approaching:
        return Transition("none", last.h, dh_min, (lo, hi), m_last, last.P, False,
                          "no orbit beyond the last point and no real multiplier approaching +1", name)
    f = fit_fold([p.h for p in near], sig, [p.P for p in near])
    return Transition("fold", f["h_f"], f["error"], (lo, hi), m_last, f["P_f"], f["error"] <= 1e-5,
                      f"sqrt law: h(sigma) = h_f + a sigma^2 (+ b sigma^3) fitted through {len(near)} points "
                      f"(last at {last.h:.8g}, mu_c = {m_last.real:.4g}); P_f = {f['P_f']:.6g} +- "
                      f"{f['P_error']:.2g}", name, 0)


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


def arclength_branch(name: str, family, orbit_a: PeriodicOrbit, h_a: float, orbit_b: PeriodicOrbit, h_b: float,
                     h_min: float, h_max: float, *, ds: float | None = None, max_points: int = 12,
                     fold_tol: float | None = None, options: OrbitOptions | None = None, memo=None,
                     memo_key: dict | None = None, max_seconds: float | None = 3600.0, progress=None,
                     omega0: float | None = None):
    """A branch of the wall scene by the continuation core's pseudo-arclength API
    (:func:`wavefamily.continuation.orbits.continue_orbit_branch` from the two converged orbits
    ``orbit_a`` at h_a and ``orbit_b`` at h_b, same steps M), through folds: the core's fold
    detector (sign change of dh/ds, Brent on h(s) to ``fold_tol`` in arclength) and its bifurcation
    detector (the deflated multipliers' test functions, Illinois to 1e-5 in h) name and locate
    every special point.

    family : callable h -> FlowSystem (fixed M); ds : the first arclength step (default: half the
    W-distance of the two orbits, also the largest step); max_points : points of the branch;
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
    ds = 0.5 * d_ab if ds is None else real("ds", ds, 0.0, lo_open=True)
    fold_tol = ds / 100.0 if fold_tol is None else real("fold_tol", fold_tol, 0.0, lo_open=True)
    co = ContinuationOptions(ds=ds, ds_min=ds / 64, ds_max=max(ds, d_ab), max_steps=integer("max_points", max_points, 3),
                             easy_iterations=3, hard_iterations=6, fold_tol=fold_tol, max_seconds=max_seconds,
                             progress=progress, raise_on_failure=False, max_corrector_distance=0.75)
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
               progress=None, on_branch=None, replay: bool = False, kernel: str | None = "auto") -> dict:
    """Trace the branches of the wall scene at ``links`` links (:data:`BRANCHES`): each from the
    orbit reached by :func:`periodic_orbit` from the straight start at its start h (simulate to
    steady, then shooting; refined), then :func:`trace_branch` to its stop h in steps ``dh``.

    memo : a Memo (:func:`study_memo`) or None; starts : {branch: h_start} overrides;
    options : OrbitOptions of the continuation steps (default: max_newton = 8, so that a failed
    step past a fold costs at most 8 Newton iterations);
    max_seconds : budget per branch; on_branch : callable(summary) after each branch (to save it);
    replay : build the summary from the memo only (compute nothing; see :func:`trace_branch`);
    kernel : the flow map's SBDF2 step (:class:`wavefamily.orbits.ChainSystem`; "auto": compiled where
    available, which knows the wall term; the orbits agree with numpy to rounding).

    Returns
    -------
    dict (JSON-able): links, end_drag, dh, branches: {name: {status, message, points: [...],
    transitions: [...], end, start_simulation}} (points without their state vectors).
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

    def memo_(k, fn):
        return memo(k, fn) if memo is not None else fn()

    summary = {"links": links, "end_drag": end_drag, "dh": dh, "dh_min": dh_min, "integrator": "sbdf2",
               "dt": wall_scene(links, 0.4, end_drag).run.dt, "branches": {}}
    for name in branches:
        h0, h1 = BRANCHES[name]
        if starts and name in starts:
            h0 = float(starts[name])

        def fn(h0=h0):
            o = periodic_orbit(wall_scene(links, h0, end_drag), raise_on_failure=False)
            o = refine_orbit(family_of_steps, h0, o)
            rec = point_record(h0, o)
            rec["simulation"] = o.info.get("simulation")
            return rec
        k0 = {"what": "start", "links": links, "h": h0, "end_drag": end_drag}
        if replay and (memo is None or not memo.path(k0).exists()):
            summary["branches"][name] = {"status": "no_start", "message": "replay: start not stored", "points": [],
                                         "transitions": [], "end": None, "last_vector": None}
            continue
        rec0 = memo_(k0, fn)
        say(f"{name}: start at h = {h0}: P' = {rec0['P']:.9g}, {rec0['status']}, flatness {rec0['flatness']:.3g}")
        if rec0["status"] not in ("converged", "trivial_multiplier_off"):
            summary["branches"][name] = {"status": "no_start", "message": rec0["status"], "points": [],
                                         "transitions": [], "end": None}
            continue
        br = trace_branch(name, family_of_steps, _orbit_from_record(rec0), h0, h1, dh, memo=memo,
                          key={"links": links, "end_drag": end_drag, "h_start": h0}, options=opts, dh_min=dh_min,
                          max_seconds=max_seconds, progress=say, replay=replay)
        summary["branches"][name] = _branch_summary(br, rec0)
        if on_branch is not None:
            on_branch(summary)
    return summary


def _branch_summary(br: WallBranch, rec0) -> dict:
    return {"status": br.status, "message": br.message, "start_simulation": rec0.get("simulation"),
            "points": [{"h": p.h, "P": p.P, "T": p.T, "steps": p.steps, "stability": p.stability,
                        "max_mu": p.max_mu, "mu": [[float(m.real), float(m.imag)] for m in p.mu],
                        "trivial_error": p.trivial_error, "residual": p.residual, "status": p.status,
                        "flatness": p.flatness} for p in br.points],
            "transitions": [t.record() for t in br.transitions],
            "end": br.end.record() if br.end is not None else None,
            # the last point's flow-map state (to restart there, e.g. a time-stepping check of the end)
            "last_vector": [float(v) for v in br.points[-1].vector] if br.points else None}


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
