"""Validated options of the pseudo-arclength continuation driver."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class ContinuationOptions:
    """Options of :func:`wavefamily.continuation.continuation` (checked when built).

    Every step length is measured in the weighted arclength norm of the problem
    (``ContinuationProblem.state_weights`` / ``param_weights``):
    ``||dX||^2 = mean_x sum_i w_i dy_i(x)^2 + sum_j wp_j dp_j^2``.

    Attributes
    ----------
    ds : float
        First step length (ds_min <= ds <= ds_max).
    ds_min, ds_max : float
        Bounds of the adaptive step.  A corrector failure halves the step; below ``ds_min``
        the driver stops with status ``STEP_TOO_SMALL``.
    grow, shrink : float
        Step factors after an easy (``niter <= easy_iterations``) or hard
        (``niter >= hard_iterations``) corrector solve; grow > 1 > shrink > 0.
    easy_iterations, hard_iterations : int
        Newton-iteration counts of ``solve_bvp`` (its ``niter``) that trigger grow / shrink.
    max_steps : int
        Maximum number of accepted continuation points (>= 2).
    bvp_tol : float
        ``tol`` of ``scipy.integrate.solve_bvp``: on every mesh interval the relative
        collocation residual ``norm(r / (1 + |f|))`` (rms over the interval) is below it.
    bc_tol : float or None
        ``bc_tol`` of ``solve_bvp``: max-norm bound on the boundary-condition residuals
        (None: solve_bvp's default, equal to ``bvp_tol``).
    max_nodes : int
        Node limit passed to every ``solve_bvp`` call (a solve that needs more fails and the
        step is halved).  The mesh never grows past it.
    remesh_nodes : int
        When an accepted solution has more than ``remesh_threshold * max_nodes`` nodes, its
        mesh is re-adapted to ``remesh_nodes`` nodes equidistributing the solution's
        arclength (plus a uniform floor) before the next step.
    remesh_threshold : float
        Fraction of ``max_nodes`` (in (0, 1]) above which the mesh is re-adapted
        (``mesh="grow"`` only).
    mesh : {"residual", "grow"}
        The mesh each next predictor starts from.  "residual" (default): re-adapted after every
        accepted point from its collocation residuals
        (:func:`wavefamily.continuation.driver.residual_mesh`: the residual density
        equidistributed so that the predicted residual is ``mesh_safety * bvp_tol``), so the
        mesh follows the branch, pruned as well as refined.  "grow": the accepted solution's own
        mesh (solve_bvp only adds nodes), re-adapted to ``remesh_nodes`` only when it passes
        ``remesh_threshold * max_nodes`` (the behaviour before mesh="residual" existed).
    mesh_safety : float
        Target residual of the re-adapted mesh as a fraction of ``bvp_tol`` (in (0, 1]).
    max_node_growth : float or None
        A pseudo-arclength corrector's mesh may grow to at most this factor times its
        predictor's mesh (and ``max_nodes``); beyond it the solve fails and the step is halved
        (a diverging corrector otherwise refines up to ``max_nodes`` before it fails).  >= 1;
        None: only ``max_nodes``.  Used with ``mesh="residual"`` only (the predictor's mesh is
        then sized for the solution; "grow" re-adapts to the fixed ``remesh_nodes``).
    settle_rounds : int
        Newton-only solve_bvp rounds (no node added) before a solve may refine, ``mesh="residual"``
        only (:func:`wavefamily.continuation.driver._solve`: solve_bvp otherwise refines nearly
        every interval after a Newton round that has not converged yet).  >= 0; 0 (default):
        solve_bvp refines after its first round (the behaviour before the option existed).
        ``trace_alpha_branch("rotating", method="bvp")`` uses 3; on the librating branch the
        settled (smaller) meshes carry alpha to 2.4e-8 at tol 1e-8 next to the separatrix
        against 9.6e-9 with solve_bvp's over-resolved ones, beyond the 1e-8 the branch promises,
        so it stays off there and in the other callers.
    max_corrector_distance : float
        A corrected point farther than ``max_corrector_distance * ds`` from its predictor is
        rejected (protects against jumping to another branch); > 0.
    detect_folds : bool
        Detect folds (sign change of the parameter component of the secant tangent).
    fold_tol : float
        Folds are located (Brent search for the extremum of the parameter along the local
        arclength) until the bracket in arclength is below ``fold_tol`` (> 0).
    locate_folds : bool
        Locate each detected fold (Brent search, default True); False records it at the middle
        point of the turn (e.g. where the fold is a singular point of the corrector).
    bifurcation_tol : float
        A sign change of a problem kind's test function (a bifurcation) is located until the
        bracket is below ``bifurcation_tol`` in the parameter (> 0; default 1e-5).
    bifurcation_max_evaluations : int
        Corrector solves allowed for locating one bifurcation (>= 1).
    max_seconds : float or None
        Wall-time budget of the whole continuation (default 1800 s; None: none), checked at every
        right-hand-side evaluation; when spent the status is BUDGET_EXCEEDED.
    progress : callable, "stderr" or None
        Progress lines while it runs (``progress(message)``, at most every ``progress_every``
        seconds, and one at the end); None (default): silent.
    progress_every : float
        Seconds between progress lines (> 0).
    raise_on_failure : bool
        Raise :class:`wavefamily.errors.SolverError` (with the Branch attached) if the
        branch does not reach its end (default True); else return it with its status.
    """

    ds: float = 0.05
    ds_min: float = 1e-7
    ds_max: float = 0.5
    grow: float = 1.6
    shrink: float = 0.5
    easy_iterations: int = 3
    hard_iterations: int = 7
    max_steps: int = 400
    bvp_tol: float = 1e-8
    bc_tol: float | None = None
    max_nodes: int = 20000
    remesh_nodes: int = 400
    remesh_threshold: float = 0.25
    mesh: str = "residual"
    mesh_safety: float = 0.5
    max_node_growth: float | None = 4.0
    settle_rounds: int = 0
    max_corrector_distance: float = 0.75
    detect_folds: bool = True
    fold_tol: float = 1e-6
    locate_folds: bool = True
    bifurcation_tol: float = 1e-5
    bifurcation_max_evaluations: int = 60
    max_seconds: float | None = 1800.0
    progress: object = None
    progress_every: float = 10.0
    raise_on_failure: bool = True

    def __post_init__(self):
        for name in ("ds", "ds_min", "ds_max", "bvp_tol", "fold_tol", "bifurcation_tol", "max_corrector_distance"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"ContinuationOptions.{name} must be finite and > 0, got {v!r}")
        if not self.ds_min <= self.ds <= self.ds_max:
            raise ValueError(
                f"ContinuationOptions needs ds_min <= ds <= ds_max, got "
                f"ds_min={self.ds_min}, ds={self.ds}, ds_max={self.ds_max}")
        if not self.grow > 1.0:
            raise ValueError(f"ContinuationOptions.grow must be > 1, got {self.grow}")
        if not 0.0 < self.shrink < 1.0:
            raise ValueError(f"ContinuationOptions.shrink must be in (0, 1), got {self.shrink}")
        if not 1 <= self.easy_iterations < self.hard_iterations:
            raise ValueError("ContinuationOptions needs 1 <= easy_iterations < hard_iterations, got "
                             f"{self.easy_iterations}, {self.hard_iterations}")
        if not (isinstance(self.max_steps, int) and self.max_steps >= 2):
            raise ValueError(f"ContinuationOptions.max_steps must be an int >= 2, got {self.max_steps!r}")
        if self.bc_tol is not None and not (math.isfinite(self.bc_tol) and self.bc_tol > 0):
            raise ValueError(f"ContinuationOptions.bc_tol must be None or > 0, got {self.bc_tol!r}")
        if not (isinstance(self.max_nodes, int) and self.max_nodes >= 10):
            raise ValueError(f"ContinuationOptions.max_nodes must be an int >= 10, got {self.max_nodes!r}")
        if not (isinstance(self.remesh_nodes, int) and 10 <= self.remesh_nodes <= self.max_nodes):
            raise ValueError("ContinuationOptions.remesh_nodes must be an int in [10, max_nodes], got "
                             f"{self.remesh_nodes!r} (max_nodes={self.max_nodes})")
        from wavefamily import _validate as V

        V.integer("ContinuationOptions.settle_rounds", self.settle_rounds, 0, 100)
        V.integer("ContinuationOptions.bifurcation_max_evaluations", self.bifurcation_max_evaluations, 1, 10_000)

        if self.max_seconds is not None:
            V.real("ContinuationOptions.max_seconds", self.max_seconds, 0.0, lo_open=True)
        V.real("ContinuationOptions.progress_every", self.progress_every, 0.0, lo_open=True)
        if not (self.progress is None or self.progress == "stderr" or callable(self.progress)):
            raise V.ValidationError("ContinuationOptions.progress", self.progress, 'None, "stderr" or a callable')
        V.boolean("ContinuationOptions.detect_folds", self.detect_folds)
        V.boolean("ContinuationOptions.locate_folds", self.locate_folds)
        V.boolean("ContinuationOptions.raise_on_failure", self.raise_on_failure)
        V.choice("ContinuationOptions.mesh", self.mesh, ("residual", "grow"))
        V.real("ContinuationOptions.mesh_safety", self.mesh_safety, 0.0, 1.0, lo_open=True)
        if self.max_node_growth is not None:
            V.real("ContinuationOptions.max_node_growth", self.max_node_growth, 1.0)
        if not 0.0 < self.remesh_threshold <= 1.0:
            raise ValueError(f"ContinuationOptions.remesh_threshold must be in (0, 1], got {self.remesh_threshold}")
