"""The Fourier-collocation problem kind of the planar wave branches (Eq. pendulum in E/g).

:class:`PlanarFourierKind` is a problem kind of the one continuation core
(:mod:`wavefamily.continuation.core`: the same predictor, step control, budget, fold detector
and :class:`~wavefamily.continuation.branch.Branch`) whose corrector is Newton on the Fourier
collocation of :mod:`wavefamily.bvp.fourier` (dense analytic Jacobian bordered by the phase,
the E/g condition and the arclength row).  It is the default corrector of
:func:`wavefamily.continuation.waves.trace_alpha_branch` (``method="fourier"``).

Points are :class:`wavefamily.bvp.fourier.FourierState` (u on N nodes, g, beta, lam = E/g);
a guess is the vector z = (u (N,), g, beta, lam).  Branch coordinate and weights: those of the
plane-form BVP kind (``plane_continuation_problem``: X = (w_x(0), w_z(0), lam) with weights
(1, 1, e_weight); w(0) = (sin theta(0), -cos theta(0))), so a step ds means the same on both
correctors.

Accuracy control (``ContinuationOptions.bvp_tol`` = tol): a point is accepted when Newton's
update is below ``max(1e-3 tol, 1e-12)``, the Fourier tail of w (largest coefficient in the top
quarter of the band, :func:`wavefamily.bvp.fourier.tail`) is below tol and the relative defect
of the interpolant at the midpoints of the nodes is below tol or its rounding floor
(:func:`wavefamily.bvp.fourier.defect_floor`, 10 eps N^2: a tol below ~1e-12 is met by the
tail and by alpha, not by the defect, and ``check_branch`` reports the defect); otherwise the nodes are raised
(to :func:`wavefamily.bvp.fourier.modes_needed` of the spectrum, at least 1.5x) and Newton
resumes from the resampled solution.  The next predictor's node count comes from the accepted
point's spectrum (so the count follows the branch, down as well as up).  ``Branch.nodes`` holds
N, ``max_rms_residual`` the midpoint defect, ``niter`` the Newton iterations.
"""

from __future__ import annotations

import math

import numpy as np

from wavefamily.bvp import fourier as F
from wavefamily.bvp.problem import PlaneSolution, parse_family
from wavefamily.continuation import core
from wavefamily.continuation.options import ContinuationOptions

__all__ = ["PlanarFourierKind", "run_branch", "UNFOLD_TOL"]

# |beta| of an accepted point (as plane_continuation_problem's unfold_tol): on the discrete
# problem beta comes out at rounding (measured 1e-15 .. 1e-19)
UNFOLD_TOL = 1e-6


class PlanarFourierKind:
    """The planar branch in E/g on Fourier nodes as a continuation-core problem kind.

    Parameters
    ----------
    family : {"librating", "rotating"}
    e_weight : float
        Arclength weight of E/g (> 0).
    options : ContinuationOptions
        ``bvp_tol`` is the accuracy (module docstring); ``max_nodes`` caps N (also at
        :data:`wavefamily.bvp.fourier.MAX_NODES`).
    """

    def __init__(self, family: str, e_weight: float, options: ContinuationOptions):
        self.fam = parse_family(family)
        if self.fam.kind not in ("librating", "rotating"):
            raise ValueError(f"PlanarFourierKind is for 'librating' or 'rotating', got {family!r}")
        self.r = 0 if self.fam.kind == "librating" else 1
        self.W = np.array([1.0, 1.0, float(e_weight)])
        self.options = options
        self.tol = float(options.bvp_tol)
        self.newton_tol = max(1e-3 * self.tol, 1e-12)
        # N is even, at least MIN_NODES (a max_nodes below 16 is raised to 16) and at most MAX_NODES
        self.max_nodes = max(F.MIN_NODES, min(int(options.max_nodes), F.MAX_NODES) // 2 * 2)
        self.name = f"{self.fam.kind} branch in energy_ratio (Fourier)"
        self.lam_scale = 1.0 / math.sqrt(e_weight)
        self.budget = None
        self.rounds = 0  # node rounds over all solves (the benchmark's breakdown)
        self.newton_steps = 0

    # ---------------------------------------------------------------- coordinates
    @staticmethod
    def _X(z):
        th0 = z[0]  # theta(0) = u_0 (the node xi = 0)
        return np.array([math.sin(th0), -math.cos(th0), z[-1]])

    def lam(self, pt):
        return pt.lam

    def distance(self, a, b):
        d = self._X(a.z) - self._X(b.z)
        return float(np.sqrt(np.sum(self.W * d * d)))

    def distance_to_guess(self, pt, guess):
        d = self._X(pt.z) - self._X(guess)
        return float(np.sqrt(np.sum(self.W * d * d)))

    def tail_target(self, lam: float) -> float:
        """The Fourier tail a point at E/g = ``lam`` must reach: tol, times |1 - E/g| / 1e-4 within
        1e-4 of the separatrix.  There the E/g condition is ill-conditioned (d alpha / d(E/g) ~
        1 / (|1 - E/g| log^2 |1 - E/g|), wavefamily.bvp.solve.SEPARATRIX_SWITCH) and amplifies
        the truncation: with the tail at tol = 1e-8 alpha was off by 3.2e-6 at E/g = 1 + 1e-8
        (128 nodes); with this target by 3.7e-12 (256 nodes)."""
        return self.tol * min(1.0, abs(1.0 - lam) / 1e-4)

    # ---------------------------------------------------------------- correctors
    def solve_at(self, lam, guess):
        z = np.array(guess, dtype=float)
        z[-1] = lam

        def last(zz):
            grad = np.zeros(zz.size)
            grad[-1] = 1.0
            return zz[-1] - lam, grad

        # a start from the closed form next to the separatrix may need more nodes before Newton
        # converges at all (E/g = 1 + 1e-8: fails on 64 nodes, converges on 128): twice the
        # nodes, twice at most
        for _ in range(3):
            pt = self._solve(z, last)
            N = z.size - 3
            if pt is not None or 2 * N > self.max_nodes:
                return pt
            z = np.concatenate([F.resample(z[:N], 2 * N), z[N:]])
        return pt

    def correct(self, base, t0, t1, dt, ds, guess):
        return self._solve(np.array(guess, dtype=float), self.arclength_row(base, t0, t1, dt, ds))

    def arclength_row(self, base, t0, t1, dt, ds):
        """``last(z) -> (value, gradient (N + 3,))``: <X(z) - X(base), W (X(t1) - X(t0)) / dt> - ds."""
        tan = self.W * (self._X(t1.z) - self._X(t0.z)) / dt
        xb = self._X(base.z)

        def last(zz):
            X = self._X(zz)
            grad = np.zeros(zz.size)
            grad[0] = tan[0] * math.cos(zz[0]) + tan[1] * math.sin(zz[0])
            grad[-1] = tan[2]
            return float(np.dot(X - xb, tan) - ds), grad

        return last

    def _solve(self, z, last):
        """Newton, then node rounds until the tail and the midpoint defect are below tol."""
        niter = rounds = 0
        note = f"{self.name}: Newton"
        while True:
            rounds += 1
            self.rounds += 1
            res = F.newton(z, self.r, last, tol=self.newton_tol, budget=self.budget, note=note)
            if res is None:
                # next to the separatrix g depends on E/g like log^2 |1 - E/g| and plain Newton
                # oscillates from the predictor (measured at E/g = 1 + 1e-6); the damped one
                # converges there (from 1 + 1e-6 to 1 + 4.5e-4 in 17 iterations)
                res = F.newton_damped(z, self.r, last, tol=self.newton_tol, budget=self.budget, note=note)
            if res is None:
                return None
            z, it = res
            niter += it
            self.newton_steps += it
            N = z.size - 3
            th = F.TWO_PI * self.r * np.arange(N) / N + z[:N]
            a = F.spectrum(th)
            t = F.tail(a)
            sol = F.FourierPlaneSolution(z[:N], self.r, z[N], z[N + 1])
            target = self.tail_target(float(z[-1]))
            defect = sol.defect() if t <= target else math.inf
            if t <= target and defect <= max(self.tol, F.defect_floor(N)):
                break
            if N >= self.max_nodes:
                return None
            need = F.modes_needed(a, target)
            M = max(need or 2 * N, 8 * int(math.ceil(1.5 * N / 8)))
            M = min(M, self.max_nodes)
            z = np.concatenate([F.resample(z[:N], M), z[N:]])
        g, beta = float(z[N]), float(z[N + 1])
        if not (g > 0.0 and abs(beta) <= UNFOLD_TOL):
            return None
        R, _ = F.planar_system(z, self.r, last)
        nxt = F.modes_needed(a, target) or N
        nxt = int(min(max(nxt, F.MIN_NODES), self.max_nodes))
        pt = F.FourierState(z=z, r=self.r, niter=niter, rounds=rounds, defect=defect, tail=t,
                            bc_res=float(max(abs(R[N]), abs(R[N + 1]))), next_nodes=nxt)
        pt.sol = sol
        pt.data = self._observe(pt)
        return pt

    def _observe(self, pt):
        from wavefamily.bvp.solve import wave_diagnostics

        x = np.linspace(0.0, 1.0, pt.N + 1)
        p = np.array([pt.g, pt.beta, pt.lam])
        return {k: float(v) for k, v in wave_diagnostics(self.fam, PlaneSolution(pt.sol), p, x).items()}

    # ---------------------------------------------------------------- predictor
    def predict(self, base, t0, t1, dt, ds):
        M = base.next_nodes
        return base.on(M) + ds * (t1.on(M) - t0.on(M)) / dt

    def blend(self, a, b, f):
        M = a.next_nodes
        return (1.0 - f) * a.on(M) + f * b.on(M)

    def guess_of(self, pt, lam):
        z = pt.on(pt.next_nodes)
        z[-1] = lam
        return z

    def niter(self, pt):
        return pt.niter

    def label(self, pt):
        return f"E/g = {pt.lam:.6g}, {pt.N} nodes"

    def record(self, pt):
        x = np.linspace(0.0, 1.0, pt.N + 1)
        p = np.array([pt.g, pt.beta, pt.lam])
        if pt.y is None:
            pt.y = pt.sol(x)
        return {"nodes": pt.N, "rms": pt.defect, "bc_res": pt.bc_res, "p": p, "data": pt.data,
                "solution": (x, pt.y, p, pt.sol), "remeshed": pt.next_nodes != pt.N}


def start_vector(family: str, energy_ratio: float, nodes: int = 64) -> np.ndarray:
    """The closed-form orbit (:func:`wavefamily.bvp.guesses.planar_closed_form_guess`, only a
    starting guess) on ``nodes`` Fourier nodes: z = (u (nodes,), g, 0, E/g)."""
    from wavefamily.bvp.guesses import planar_closed_form_guess
    from wavefamily.bvp.solve import _planar_states

    guess = planar_closed_form_guess(family, energy_ratio, nodes=400)
    r = 0 if family == "librating" else 1
    u = F.from_guess(guess.x, _planar_states(guess.y)[0], nodes, r)
    return np.concatenate([u, [guess.g, 0.0, energy_ratio]])


def run_branch(family: str, e_min: float, e_max: float, e_weight: float, options: ContinuationOptions):
    """The branch from ``e_min`` to ``e_max`` on :class:`PlanarFourierKind` through the core.

    Returns
    -------
    (Branch, PlanarFourierKind)
        The branch (raised with SolverError by the core unless COMPLETED, when
        ``options.raise_on_failure``) and the kind (its ``rounds`` and ``newton_steps``).
    """
    kind = PlanarFourierKind(family, e_weight, options)
    br = core.run(kind, e_min, e_max, options, guess=start_vector(family, e_min, min(64, kind.max_nodes)), lam0=e_min)
    return br, kind
