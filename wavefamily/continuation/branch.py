"""The result of a continuation: a :class:`Branch` of converged points and its special points."""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np

from wavefamily.continuation.options import ContinuationOptions


class ContinuationStatus(enum.Enum):
    """How a continuation ended; ``.message`` says what to do."""

    COMPLETED = "the branch reached the end of the parameter interval (landed exactly on it)"
    MAX_STEPS = "stopped after max_steps points: increase ContinuationOptions.max_steps or ds_max"
    STEP_TOO_SMALL = ("the corrector failed even at ds_min: the branch may end, turn sharply or "
                      "need more mesh nodes; try a larger max_nodes, a looser bvp_tol, a smaller "
                      "ds_min or another continuation parameter")
    START_FAILED = ("the first point did not converge: give a better starting guess or mesh, or "
                    "a looser bvp_tol")
    BUDGET_EXCEEDED = ("the wall-time budget (ContinuationOptions.max_seconds) was used up: the points so far "
                       "are in the Branch; raise max_seconds or loosen bvp_tol")
    LAND_FAILED = ("the last step crossed the end of the interval but the solve exactly on it failed: "
                   "try a smaller ds_max or a larger max_nodes")

    @property
    def message(self) -> str:
        return self.value

    @property
    def ok(self) -> bool:
        return self is ContinuationStatus.COMPLETED


@dataclass(frozen=True)
class SpecialPoint:
    """A special point of a branch (a fold, where the parameter turns back).

    Attributes
    ----------
    kind : str
        ``"fold"`` (a turning point of the parameter), or the label a problem kind gives a sign
        change of one of its test functions (periodic orbits: ``"branch_point"``,
        ``"period_doubling"``, ``"torus"``; see :mod:`wavefamily.continuation.core`).
    index : int
        A fold lies between branch points ``index`` and ``index + 2`` (the secant tangents
        ``index -> index+1`` and ``index+1 -> index+2`` have parameter components of opposite
        sign); any other special point between ``index`` and ``index + 1``.
    lam : float
        The located value of the continuation parameter at the point.
    s : float
        Its arclength (same measure as ``Branch.s``).
    bracket : tuple[float, float]
        Arclength interval ``(s_lo, s_hi)`` of branch points known to enclose it.
    p : numpy.ndarray, shape (k,)
        All BVP parameters at the located point.
    located : bool
        True if the location converged: a fold to ``ContinuationOptions.fold_tol`` in
        arclength, any other point to ``ContinuationOptions.bifurcation_tol`` in the parameter.
    width : float
        Final width of the location bracket (a fold: arclength; otherwise: the parameter).
    evaluations : int
        Corrector solves spent locating it.
    data : dict[str, float]
        The problem's observables (``ContinuationProblem.observe``) at the point (and
        ``test_function``, its value there, for a bifurcation).
    solution : object
        The problem kind's solution at the located point (e.g. a ``PeriodicOrbit``), or None.
    test : str
        The test function whose sign change found it ("" for a fold).
    """

    kind: str
    index: int
    lam: float
    s: float
    bracket: tuple
    p: np.ndarray
    located: bool
    width: float
    evaluations: int
    data: dict = field(default_factory=dict)
    solution: object = field(default=None, repr=False, compare=False)
    test: str = ""


@dataclass(frozen=True)
class Branch:
    """Converged points of a continued family, in order along the branch.

    Attributes
    ----------
    status : ContinuationStatus
    lam : numpy.ndarray, shape (npts,)
        The continuation parameter at each point.
    s : numpy.ndarray, shape (npts,)
        Arclength (weighted norm of the problem), strictly increasing from 0.
    p : numpy.ndarray, shape (npts, k)
        All BVP parameters at each point (``p[:, index] == lam``).
    niter : numpy.ndarray of int, shape (npts,)
        solve_bvp Newton iterations of the accepted solve.
    nodes : numpy.ndarray of int, shape (npts,)
        Mesh size of each accepted solution.
    max_rms_residual : numpy.ndarray, shape (npts,)
        max over mesh intervals of solve_bvp's relative rms collocation residual.
    max_bc_residual : numpy.ndarray, shape (npts,)
        max |bc| of the problem's own boundary conditions at each point.
    converged : numpy.ndarray of bool, shape (npts,)
        solve_bvp reported success (always True for stored points; kept for the checker).
    ds : numpy.ndarray, shape (npts,)
        Step length requested for the step that produced each point (0 for the first).
    data : dict[str, numpy.ndarray]
        Observables of each point (``ContinuationProblem.observe``), each shape (npts,);
        also readable as attributes (``branch.alpha``).
    special_points : tuple[SpecialPoint, ...]
    solutions : tuple
        The solve_bvp results (``x``, ``y``, ``p``, ``sol``) of each point.
    options : ContinuationOptions
        The options used.
    rejected_steps : int
        Corrector failures (each followed by a halved step).
    nfev_solves : int
        Total solve_bvp calls (accepted, rejected, landing, fold location).
    remeshes : int
        Number of mesh re-adaptations.
    name : str
        Problem name.
    test_values : tuple[dict[str, float], ...]
        The problem kind's bifurcation test functions at each point (empty dicts if none).
    """

    status: ContinuationStatus
    lam: np.ndarray
    s: np.ndarray
    p: np.ndarray
    niter: np.ndarray
    nodes: np.ndarray
    max_rms_residual: np.ndarray
    max_bc_residual: np.ndarray
    converged: np.ndarray
    ds: np.ndarray
    data: dict
    special_points: tuple
    solutions: tuple
    options: ContinuationOptions
    rejected_steps: int
    nfev_solves: int
    remeshes: int
    name: str = ""
    test_values: tuple = ()

    def __getattr__(self, name):
        # observables (``alpha``, ``energy_ratio``, ...) are attributes too
        data = object.__getattribute__(self, "data")
        if name in data:
            return data[name]
        raise AttributeError(f"Branch has no attribute or observable {name!r}; observables: {sorted(data)}")

    def __len__(self):
        return int(self.lam.size)

    @property
    def folds(self) -> tuple:
        return tuple(sp for sp in self.special_points if sp.kind == "fold")

    @property
    def bifurcations(self) -> tuple:
        """The special points other than folds (sign changes of the test functions)."""
        return tuple(sp for sp in self.special_points if sp.kind != "fold")

    def columns(self) -> dict:
        """All per-point 1-D arrays as a dict (for CSV output): lam, s, p_j, ... and observables."""
        cols = {"lam": self.lam, "s": self.s}
        for j in range(self.p.shape[1]):
            cols[f"p{j}"] = self.p[:, j]
        cols.update(niter=self.niter, nodes=self.nodes, max_rms_residual=self.max_rms_residual,
                    max_bc_residual=self.max_bc_residual)
        cols.update(self.data)
        return cols


def check_branch(branch: Branch, *, rms_tol: float | None = None, bc_tol: float | None = None,
                 bounds: dict | None = None, require_completed: bool = True) -> tuple:
    """Check a computed branch; return a tuple of failure descriptions (empty when it passes).

    Checks: arclength strictly increasing from 0; every point converged with its rms
    collocation residual <= ``rms_tol`` (default ``branch.options.bvp_tol``) and boundary
    residual <= ``bc_tol`` (default ``max(bvp_tol, branch.options.bc_tol or 0)``, times 10
    for solve_bvp's own slack -- it stops when the bc residual is below bc_tol, measured
    before its last Newton update); every special point inside its bracket, the bracket
    between the branch points it names, and (for a fold) its parameter value an extremum of
    the neighbouring points; and for each ``name: bound`` in ``bounds`` that
    ``max |branch.data[name]| <= bound`` (e.g. ``{"norm_w_error": 1e-8}``).

    Parameters
    ----------
    branch : Branch
    rms_tol, bc_tol : float, optional
    bounds : dict[str, float], optional
    require_completed : bool
        Whether a status other than COMPLETED is a failure.
    """
    fails = []
    opts = branch.options
    rms_tol = opts.bvp_tol if rms_tol is None else rms_tol
    bc_tol = 10 * max(opts.bvp_tol, opts.bc_tol or 0.0) if bc_tol is None else bc_tol
    n = len(branch)
    if n < 2:
        fails.append(f"branch has {n} points (< 2)")
    if require_completed and not branch.status.ok:
        fails.append(f"status {branch.status.name}: {branch.status.message}")
    for name in ("lam", "s", "niter", "nodes", "max_rms_residual", "max_bc_residual", "converged", "ds"):
        arr = getattr(branch, name)
        if arr.shape != (n,):
            fails.append(f"{name} has shape {arr.shape}, expected ({n},)")
    for name, arr in branch.data.items():
        if np.shape(arr) != (n,):
            fails.append(f"observable {name} has shape {np.shape(arr)}, expected ({n},)")
        elif not np.all(np.isfinite(arr)):
            fails.append(f"observable {name} has non-finite values")
    if branch.p.shape[0] != n:
        fails.append(f"p has {branch.p.shape[0]} rows, expected {n}")
    if n and branch.s[0] != 0.0:
        fails.append(f"arclength starts at {branch.s[0]}, expected 0")
    if n > 1 and not np.all(np.diff(branch.s) > 0):
        fails.append("arclength is not strictly increasing")
    if not np.all(branch.converged):
        fails.append(f"points {np.flatnonzero(~branch.converged).tolist()} did not converge")
    bad = np.flatnonzero(branch.max_rms_residual > rms_tol)
    if bad.size:
        fails.append(f"points {bad.tolist()} have rms residual > {rms_tol:g} (max {branch.max_rms_residual.max():.3g})")
    bad = np.flatnonzero(branch.max_bc_residual > bc_tol)
    if bad.size:
        fails.append(f"points {bad.tolist()} have bc residual > {bc_tol:g} (max {branch.max_bc_residual.max():.3g})")
    for sp in branch.special_points:
        lo, hi = sp.bracket
        span = 2 if sp.kind == "fold" else 1  # a fold between index and index + 2, else index + 1
        if not (0 <= sp.index < n - span):
            fails.append(f"{sp.kind} index {sp.index} outside the branch")
            continue
        if not lo <= sp.s <= hi:
            fails.append(f"{sp.kind} at s={sp.s} outside its bracket [{lo}, {hi}]")
        if lo < branch.s[sp.index] - 1e-12 or hi > branch.s[sp.index + span] + 1e-12:
            fails.append(f"{sp.kind} bracket [{lo}, {hi}] not between its branch points")
        if sp.kind == "fold":
            near = branch.lam[sp.index: sp.index + 3]
            if not (sp.lam >= near.max() - 1e-12 or sp.lam <= near.min() + 1e-12):
                fails.append(f"fold lam={sp.lam} is not an extremum of its neighbours {near.tolist()}")
        if not sp.located:
            tol = "fold_tol" if sp.kind == "fold" else "bifurcation_tol"
            fails.append(f"{sp.kind} near s={sp.s} not located to {tol} (width {sp.width:g})")
    for name, bound in (bounds or {}).items():
        if name not in branch.data:
            fails.append(f"no observable {name!r} to bound")
            continue
        worst = float(np.max(np.abs(branch.data[name])))
        if not worst <= bound:
            fails.append(f"max |{name}| = {worst:.3g} > {bound:g}")
    return tuple(fails)
