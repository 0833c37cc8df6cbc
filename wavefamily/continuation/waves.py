"""Continuation of the travelling-wave families (Eq. sphericalmotion) with the general driver.

* :func:`trace_alpha_branch` -- the planar branches alpha(E/g), continued in E/g (the
  continuation lands exactly on ``e_min`` and ``e_max``); alpha = <w_z> comes out of the
  corrector (Eq. alpha_constraint; the Fourier collocation by default, solve_bvp with
  ``method="bvp"``), never from the closed form.
* :func:`trace_family` -- helices and (p, q) families, continued in alpha.
* :func:`alpha_vs_e_points` -- BVP points for Fig. AlphaVsE.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # type hints only
    from wavefamily._typing import Progress

import dataclasses

import numpy as np

from wavefamily import _validate as V
from wavefamily.bvp.guesses import helix_guess, planar_closed_form_guess, pq_guess
from wavefamily.bvp.problem import parse_family
from wavefamily.bvp.solve import wave_continuation_problem
from wavefamily.continuation.branch import Branch
from wavefamily.continuation.driver import continuation
from wavefamily.continuation.options import ContinuationOptions

__all__ = ["trace_alpha_branch", "trace_family", "alpha_vs_e_points", "level_branches", "points_from_branches", "DEFAULT_RANGES", "branch_options",
           "planar_branch_options", "METHODS"]

# The planar ranges of the issue: librating from E/g <= -0.99 to >= 0.999, rotating from
# <= 1.001 to >= 100.
DEFAULT_RANGES = {"librating": (-0.99, 0.999), "rotating": (1.001, 100.0)}

# Arclength weight of E/g.  The rotating branch spans E/g in (1, 100] while its shape barely
# changes for large E/g: a small weight lets the step in E/g grow to ~ds_max / sqrt(weight).
_E_WEIGHT = {"librating": 1.0, "rotating": 0.002}


def branch_options(tol: float = 1e-8, **changes) -> ContinuationOptions:
    """The default options of the wave branches at solve_bvp tolerance ``tol``.

    ``bc_tol = tol`` as well; ``ds``/``ds_max`` sized so that a planar branch takes
    ~30-60 points; ``changes`` override any field (validated by ContinuationOptions).
    """
    base: dict[str, Any] = dict(bvp_tol=tol, bc_tol=tol, ds=0.02, ds_min=1e-7, ds_max=0.15, max_nodes=20000,
                remesh_nodes=600, remesh_threshold=0.25, fold_tol=1e-6)
    base.update(changes)
    return ContinuationOptions(**base)


# solve_bvp's niter counts its mesh rounds: on the residual-adapted mesh
# (ContinuationOptions.mesh) an easy step of a planar branch needs 1 or 2, and 3 or more means
# the solution moved farther than the mesh could follow, so the step grows after <= 2 and
# shrinks from 3 (the generic 3 / 7 grew the step after 3-round solves into failed correctors on
# the librating branch near E/g = 0.8, each refining to max_nodes)
_PLANAR_STEPS = dict(easy_iterations=2, hard_iterations=3)
# the Fourier corrector's niter counts Newton iterations: from the secant predictor a point
# takes 3-4 (measured on both default branches at tol 1e-8: 26 of 29 and 41 of 48 points), so
# the step grows after <= 4 and shrinks from 8 (with 3 / 6 the rotating branch kept its step
# after 4-iteration solves and took 91 points instead of 48, for the same accuracy)
_FOURIER_STEPS = dict(easy_iterations=4, hard_iterations=8)
METHODS = ("fourier", "bvp")


def planar_branch_options(tol: float = 1e-8, method: str = "fourier", **changes) -> ContinuationOptions:
    """:func:`branch_options` with the step control of the planar branches for ``method``: the
    default of :func:`trace_alpha_branch`.  "fourier": grow after <= 4 Newton iterations, shrink
    from 8; "bvp": grow after <= 2 solve_bvp mesh rounds, shrink from 3."""
    V.choice("method", method, METHODS)
    steps = _FOURIER_STEPS if method == "fourier" else _PLANAR_STEPS
    return branch_options(tol, **{**steps, **changes})


def trace_alpha_branch(family: str, e_min: float | None = None, e_max: float | None = None, *,
                       tol: float = 1e-8, options: ContinuationOptions | None = None,
                       max_seconds: float | None = None, progress: Progress = None, method: str = "fourier",
                       formulation: str | None = None) -> Branch:
    """alpha(E/g) along a planar branch by continuation in E/g.

    Parameters
    ----------
    family : {"librating", "rotating"}
    e_min, e_max : float
        The branch starts exactly on ``e_min`` and ends exactly on ``e_max`` (the driver
        lands on them).  Defaults: ``DEFAULT_RANGES[family]``.  Librating needs
        -1 < e_min < e_max < 1, rotating 1 < e_min < e_max.
    tol : float
        The corrector's tolerance (``bvp_tol`` of the options; also bc_tol).  "fourier": the
        Fourier tail of w and the midpoint defect of the interpolant are below it
        (:mod:`wavefamily.continuation.planar_fourier`); alpha then agrees with the mpmath
        quadrature to ~1e-13 relative on the default branches at tol 1e-8 (4e-11 at the start
        E/g = 1.001 of the rotating one).  "bvp": solve_bvp's rms relative collocation residual
        per interval; alpha to ~1e-9 at 1e-8 (docs/bvp.md has the work-precision table).
    options : ContinuationOptions, optional
        Full control (then ``tol`` is ignored); default :func:`planar_branch_options` of
        ``method``.
    max_seconds : float, optional
        Wall-time budget (overrides ``options.max_seconds``, default 1800 s); when spent the
        branch so far is raised with SolverError (status BUDGET_EXCEEDED).
    progress : callable or "stderr", optional
        Progress lines (overrides ``options.progress``; default silent).
    method : {"fourier", "bvp"}
        "fourier" (default): Newton on the periodic Fourier collocation of the pendulum form
        (:mod:`wavefamily.bvp.fourier`; 16-200 nodes, dense analytic Jacobian), a problem kind of
        the same continuation core.  On the default branches at tol 1e-8 it takes ~0.3-0.5 CPU s
        per branch (docs/continuation.md).  "bvp": solve_bvp continuation
        (:func:`wavefamily.continuation.driver.continuation`) in ``formulation``.
    formulation : {"sphere", "pendulum"}, optional
        For ``method="bvp"`` only (default "sphere"):
        "sphere": the 9-state problem of Eq. sphericalmotion with unfolding, solved
        on its invariant x-z plane (6 states, :func:`wavefamily.bvp.solve.plane_continuation_problem`:
        the same residuals, meshes and solutions, a smaller collocation system) with analytic
        Jacobians.
        "pendulum": the 4-state planar form with analytic Jacobians
        (:func:`wavefamily.bvp.solve.planar_continuation_problem`): cheaper per point, but its
        corrector accepts states whose alpha is off by up to ~5e-7 relative near E/g = 0.9 at
        tol 1e-8 (solve_bvp's residual test admits them; measured in scripts/bench_bvp.py), so it
        is not the default.

    Returns
    -------
    Branch
        ``energy_ratio`` (= ``lam``, exactly e_min ... e_max) and ``alpha`` 1-D arrays in
        order; also ``g``, ``beta``, ``Lz_natural``, ``period_natural``, ``mean_wx``,
        ``mean_wy``, ``norm_w_error``, ``constraint_error``, ``energy_drift`` and
        ``energy_ratio_measured`` (mean E / g of the solution, a check of the E/g condition).
        ``nodes`` is the mesh size (Fourier: N), ``max_rms_residual`` the collocation residual
        (Fourier: the relative defect at the midpoints of the nodes), ``solutions`` the
        ``(x, y (6, m), p, sol)`` of each point in the plane states of
        :func:`wavefamily.bvp.problem.plane_rhs`.
    """
    if family not in DEFAULT_RANGES:
        raise V.ValidationError("family", family, "'librating' or 'rotating' (trace_alpha_branch)")
    V.choice("method", method, METHODS)
    if formulation is not None:
        V.choice("formulation", formulation, ("pendulum", "sphere"))
        if method != "bvp":
            raise V.ValidationError("formulation", formulation, "None with method='fourier'",
                                    "the formulation chooses the solve_bvp form: pass method='bvp'")
    lo, hi = DEFAULT_RANGES[family]
    e_min = lo if e_min is None else V.real("e_min", e_min)
    e_max = hi if e_max is None else V.real("e_max", e_max)
    if family == "librating" and not -1.0 < e_min < e_max < 1.0:
        raise V.ValidationError("(e_min, e_max)", (e_min, e_max), "-1 < e_min < e_max < 1 on the librating branch")
    if family == "rotating" and not (1.0 < e_min < e_max <= 1e300):
        raise V.ValidationError("(e_min, e_max)", (e_min, e_max), "1 < e_min < e_max <= 1e300 on the rotating branch")
    if options is not None and not isinstance(options, ContinuationOptions):
        raise V.ValidationError("options", options, "a ContinuationOptions")
    opts = planar_branch_options(V.real("tol", tol, 0.0, lo_open=True), method) if options is None else options
    if options is None and method == "bvp" and family == "rotating":
        # settle the Newton before solve_bvp refines (ContinuationOptions.settle_rounds): next to
        # the separatrix every solve otherwise tripled its mesh and every failed corrector refined
        # to max_nodes (391 CPU s at tol 1e-9 against 18 s at 1e-8; settled: the same 46 points and
        # alpha errors, 24-32 CPU s at load ~8, docs/performance.md).  Not on the librating branch,
        # whose alpha next to E/g = 0.999 relies on the over-resolved meshes (2.4e-8 at tol 1e-8
        # settled, 9.6e-9 not)
        opts = dataclasses.replace(opts, settle_rounds=3)
    over: dict[str, Any] = {}
    if max_seconds is not None:
        over["max_seconds"] = max_seconds
    if progress is not None:
        over["progress"] = progress
    if over:
        opts = dataclasses.replace(opts, **over)
    if method == "fourier":
        from wavefamily.continuation.planar_fourier import run_branch

        branch, _ = run_branch(family, e_min, e_max, _E_WEIGHT[family], opts)
        return _with_exact_energy_ratio(branch)
    if formulation in (None, "sphere"):
        # the 9-state problem on its invariant x-z plane (6 states; same residuals, meshes and
        # solutions as the 9-state form, a smaller collocation system)
        from wavefamily.bvp.problem import PLANE_STATES
        from wavefamily.bvp.solve import plane_continuation_problem

        problem = plane_continuation_problem(family, "energy_ratio", _E_WEIGHT[family])
        problem = dataclasses.replace(problem, name=f"{family} branch in E/g")
        guess = planar_closed_form_guess(family, e_min, nodes=400)
        p0 = np.array([guess.g, 0.0, e_min])
        y0 = guess.y[list(PLANE_STATES)]
    else:
        from wavefamily.bvp.solve import _planar_states, planar_continuation_problem

        problem = planar_continuation_problem(family, "energy_ratio", _E_WEIGHT[family])
        guess = planar_closed_form_guess(family, e_min, nodes=400)
        p0 = np.array([guess.g, e_min])
        y0 = _planar_states(guess.y)
    branch = continuation(problem, guess.x, y0, p0, e_min, e_max, opts)
    return _with_exact_energy_ratio(branch)


def _with_exact_energy_ratio(branch: Branch) -> Branch:
    data = dict(branch.data)
    # (a branch that failed at its start has no points and no observables)
    data["energy_ratio_measured"] = data.get("energy_ratio", branch.lam.copy())
    data["energy_ratio"] = branch.lam.copy()
    return dataclasses.replace(branch, data=data)


def trace_family(family: str, lam_min: float, lam_max: float, *, parameter: str = "alpha",
                 start: float | None = None, direction: int = 1, tol: float = 1e-8,
                 options: ContinuationOptions | None = None, theta_b: float | None = None,
                 max_seconds: float | None = None, progress=None) -> Branch:
    """Continue the helices or a (p, q) family in alpha (or in E/g).

    Parameters
    ----------
    family : str
        "helix" or "p/q" (e.g. "2/3"); also "librating"/"rotating" (continued in alpha).
    lam_min, lam_max : float
        The branch stops (landing exactly) where the parameter leaves [lam_min, lam_max].
    parameter : {"alpha", "energy_ratio"}
        The continuation parameter; "energy_ratio" only for (p, q) families (the (5, 6)
        family has a fold in E/g).
    start : float, optional
        Starting alpha for helix/planar families (default: alpha_min for direction +1, else
        alpha_max).  For (p, q) the start is the shooting orbit with lower apsis ``theta_b``
        (see :func:`wavefamily.bvp.guesses.pq_guess`) and its alpha.
    direction : {+1, -1}
        Initial direction of alpha.
    tol : float
        solve_bvp tolerance (also bc_tol).
    max_seconds, progress :
        Wall-time budget and progress lines (override ``options``; see trace_alpha_branch).
    """
    try:
        fam = parse_family(family)
    except (TypeError, ValueError) as exc:
        raise V.ValidationError("family", family, "'helix', 'p/q', 'librating' or 'rotating'", str(exc)) from None
    V.choice("parameter", parameter, ("alpha", "energy_ratio"))
    if parameter == "energy_ratio" and fam.kind != "pq":
        raise V.ValidationError("parameter", parameter, "'alpha' for this family",
                                "trace_family continues in E/g only (p, q) families; use trace_alpha_branch for planar ones")
    lam_min, lam_max = V.real("lam_min", lam_min), V.real("lam_max", lam_max)
    if not lam_min < lam_max:
        raise V.ValidationError("(lam_min, lam_max)", (lam_min, lam_max), "lam_min < lam_max")
    if parameter == "alpha" and fam.kind != "pq":
        if fam.kind == "helix":
            lo, hi = -1.0, 1.0
            if lam_min < 0.0 < lam_max:
                raise V.ValidationError("(lam_min, lam_max)", (lam_min, lam_max), "an interval not containing 0",
                                        "the helix at alpha = 0 is degenerate (g = 0): continue each sign apart")
        else:
            from wavefamily.bvp.solve import planar_alpha_range

            lo, hi = planar_alpha_range(fam.kind)
        if not (lo < lam_min and lam_max < hi):
            raise V.ValidationError("(lam_min, lam_max)", (lam_min, lam_max),
                                    f"inside ({lo:.6g}, {hi:.6g}), the alpha range of the {fam.name} family")
    if start is not None:
        start = V.real("start", start, lam_min, lam_max)
    if max_seconds is not None or progress is not None:
        base = branch_options(tol) if options is None else options
        extra: dict[str, Any] = {}
        if max_seconds is not None:
            extra["max_seconds"] = max_seconds
        if progress is not None:
            extra["progress"] = progress
        options = dataclasses.replace(base, **extra)
    opts = branch_options(V.real("tol", tol, 0.0, lo_open=True)) if options is None else options
    problem = wave_continuation_problem(fam, parameter)
    if fam.kind == "pq":
        guess = pq_guess(fam, theta_b=theta_b, nodes=600)
        a0 = guess.alpha if parameter == "alpha" else guess.energy_ratio
        if not lam_min <= a0 <= lam_max:
            raise V.ValidationError("(lam_min, lam_max)", (lam_min, lam_max), f"an interval containing the (p, q) "
                                    f"start's {parameter} = {a0:.6f} (set by theta_b)")
        p0 = np.array([guess.g, 0.0, 0.0, a0])
    else:
        a0 = (lam_min if direction > 0 else lam_max) if start is None else float(start)
        if fam.kind == "helix":
            guess = helix_guess(a0, nodes=200)
        else:
            from wavefamily.bvp.solve import planar_energy_ratio_for_alpha

            guess = planar_closed_form_guess(fam.kind, planar_energy_ratio_for_alpha(fam.kind, a0), nodes=400)
        p0 = np.array([guess.g, 0.0, a0])
    return continuation(problem, guess.x, guess.y, p0, lam_min, lam_max, opts, direction=direction)


def alpha_vs_e_points(level: str = "quick") -> dict:
    """BVP points (E/g, alpha) for Fig. AlphaVsE, computed by continuation (not closed form).

    Parameters
    ----------
    level : {"quick", "full"}
        "quick": tol 1e-6 on short branches (librating E/g in [-0.9, 0.99], rotating in
        [1.01, 20]; a few seconds).  "full": the default branches of
        :func:`trace_alpha_branch` at tol 1e-8 (librating [-0.99, 0.999], rotating
        [1.001, 100]).

    Returns
    -------
    dict
        ``{"librating": {"energy_ratio": (n1,), "alpha": (n1,)}, "rotating": {...},
        "tol": float}``.
    """
    return points_from_branches(level_branches(level))


def level_branches(level: str, method: str = "fourier") -> dict:
    """The planar branches behind :func:`alpha_vs_e_points` at ``level`` (dict of Branch),
    computed by ``method`` (see :func:`trace_alpha_branch`)."""
    V.choice("method", method, METHODS)
    if level == "quick":
        ranges = {"librating": (-0.9, 0.99), "rotating": (1.01, 20.0)}
        opts = planar_branch_options(1e-6, method, ds_max=0.3)
    elif level == "full":
        ranges = DEFAULT_RANGES
        opts = planar_branch_options(1e-8, method)
    else:
        raise ValueError(f"level must be 'quick' or 'full', got {level!r}")
    out = {fam: trace_alpha_branch(fam, lo, hi, options=opts, method=method) for fam, (lo, hi) in ranges.items()}
    return out


def points_from_branches(branches: dict) -> dict:
    """``{"librating": Branch, "rotating": Branch}`` -> the dict of :func:`alpha_vs_e_points`."""
    out: dict[str, Any] = {"tol": float(next(iter(branches.values())).options.bvp_tol)}
    for fam, br in branches.items():
        out[fam] = {"energy_ratio": br.energy_ratio.copy(), "alpha": br.alpha.copy()}
    return out
