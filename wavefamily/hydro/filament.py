"""One tethered filament whose drag is a dense mobility: RPY hydrodynamics, resistive-force theory,
or the paper's local drag (Eq. microtubule with nu r_t replaced by M^{-1} r_t).

The bead chain of :mod:`wavefamily.chain.model` (bending, motor, wall, flow, link constraints)
is kept term for term; only the map from bead forces to bead velocities changes:

* ``"local"``: U_j = F_j / w_j (the paper's drag; w = nu b, nu b / 2 at the free end).  This path
  reproduces :class:`wavefamily.chain.integrators.IMEXEuler` to rounding (test).
* ``"rft"``: resistive-force theory's anisotropic drag, zeta_par = zeta_perp / 2 with zeta_perp
  = nu: U_j = (I + t_j t_j) F_j / w_j, t_j the bead's unit tangent (mean of its two links).
* ``"rpy"``: the Rotne-Prager-Yamakawa mobility of all beads (:mod:`wavefamily.hydro.rpy`), with
  the Blake/Swan-Brady wall correction when the scene has a wall (the no-slip plane is the
  wall's singular plane x = -width).  Bead radius ``a`` (default b / 2: touching beads) and
  viscosity eta = nu b / (6 pi a), so that an *isolated* bead has the local drag nu b; the
  interactions then lower the chain's effective drag (by ~ 1 / ln(L / a)).  The tether bead 0 is
  held by the substrate: it is not a hydrodynamic bead (as in the local model it has no drag).
  Planar scenes (coordinates (x, z)) lie in the plane y = 0 of the 3-D fluid; the in-plane blocks
  of M are used (forces in the plane move beads in the plane, by symmetry).

The step (first order, :class:`HydroEuler`): the mobility M_n = M(r_n) is frozen over the step and
the bending force is implicit,

    (I + dt M_n K) r* = r_n + dt M_n (F_motor+wall(r_n) + G(e_n)^T lam_n) + dt v_s k,
    r_{n+1} = r* + dt M_n G(e_n)^T mu,   |d_i(r_{n+1})| = b   (Newton on mu, dense N x N solves),
    lam_{n+1} = lam_n + mu.

I + dt M_n K has eigenvalues 1 + dt * eig(M_n^{1/2} K M_n^{1/2}) >= 1 (M_n symmetric positive
definite, K positive semi-definite), so the stiff bending relaxation is unconditionally stable
whatever the mobility; only the O(dt) lag of M and of the motor force remains explicit.  It is
a dense LU of size N d per step: O((N d)^3), meant for one or a few filaments (N d <~ 500).
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from wavefamily._validate import Budget, BudgetExceeded, ValidationError, choice, real
from wavefamily.chain.forest import _Stack
from wavefamily.chain.model import ProjectionFailed
from wavefamily.errors import SolverError
from wavefamily.hydro.rpy import free_mobility_matrix, wall_mobility_matrix

__all__ = ["DRAGS", "HydroEuler", "simulate_hydro", "HydroResult", "bead_forces"]

DRAGS = ("local", "rft", "rpy")


def _embed(r: np.ndarray) -> np.ndarray:
    """(N, 2) planar (x, z) -> (N, 3) (x, 0, z); (N, 3) unchanged."""
    if r.shape[1] == 3:
        return r
    out = np.zeros((r.shape[0], 3))
    out[:, 0], out[:, 2] = r[:, 0], r[:, 1]
    return out


class HydroEuler(_Stack):
    """First-order implicit-bending step with a dense, configuration-dependent mobility.

    One filament, or several (a forest: their beads share one mobility, so they interact
    through the fluid; each keeps its own bending, motor, wall, flow terms and constraints).

    Parameters
    ----------
    model : ChainModel or sequence of ChainModel
        The chain(s) (:func:`wavefamily.chain.simulate.model_of`), all of one dimension d.
    dt : float
    drag : "local", "rft" or "rpy"
    a : float, optional
        RPY bead radius (default b / 2 of the first filament).
    wall : float, None or "model"
        RPY no-slip plane x = wall; "model" (default): -width of the first model's wall term,
        or None without one.
    anchors : array (F, d), optional
        Tether position of each filament (default: the origin).  Each filament's state is
        relative to its anchor (bead 0 of filament f sits at anchors[f]).
    extra_force : callable or None
        ``extra_force(X)`` -> forces (n, d) on the world positions X (n, d) of all beads (beads
        of filament 0 first, then 1, ...); explicit (e.g. :class:`wavefamily.chain.steric.Steric`).

    The state is ``{"r": (n, d), "lam": (n,)}`` with the filaments' rows stacked.
    """

    name = "hydro_euler"
    order = 1

    def __init__(self, model, dt: float, drag: str = "rpy", a: float | None = None, wall="model",
                 anchors=None, extra_force=None):
        _Stack.__init__(self, model, anchors, extra_force)  # models, anchors, starts, n, split/links/world/forces
        models, d = self.models, self.models[0].dimension
        self.model = models[0]
        self.dt = real("dt", dt, 0.0, lo_open=True)
        self.drag = choice("drag", drag, DRAGS)
        self.a = real("a", 0.5 * self.model.b if a is None else a, 0.0, lo_open=True)
        self.eta = self.model.nu * self.model.b / (6.0 * math.pi * self.a)
        if wall == "model":
            wall = None if self.model._wall is None else -self.model._wall.width
        self.wall = None if wall is None else real("wall", wall)
        sizes = [m.N for m in models]
        self._inv_w = np.concatenate([m._inv_w for m in models])
        self._v_s = np.repeat([m._v_s for m in models], sizes)
        self._not_start = np.ones(self.n, dtype=bool)
        self._not_start[self.starts] = False
        self._cols = [0, 2] if d == 2 else [0, 1, 2]
        self.n_steps = self.n_newton = 0

    @functools.cached_property
    def _K(self) -> np.ndarray:
        """The stacked bending stiffness, dense (n d, n d) (built on first use: the dense steps only)."""
        d = self.model.dimension
        return sla.block_diag(*[np.kron(m.bending.K, np.eye(d)) for m in self.models])

    def K_sparse(self):
        """The stacked bending stiffness as a scipy.sparse CSR matrix (n d, n d), O(n) storage."""
        import scipy.sparse as sp

        d = self.model.dimension
        blocks = []
        for m in self.models:
            k0, k1, k2 = m.bending.bands
            Kb = sp.diags([k2, k1, k0, k1, k2], [-2, -1, 0, 1, 2], shape=(m.N, m.N))
            blocks.append(sp.kron(Kb, sp.identity(d)))
        return sp.block_diag(blocks, format="csr")

    # ---- mobility ---------------------------------------------------------------------------
    def mobility(self, r: np.ndarray) -> np.ndarray:
        """M(r), shape (n d, n d), rows bead-major (bead j, coordinate k) -> d j + k like r.ravel()."""
        n, d = r.shape
        if self.drag == "local":
            return np.diag(np.repeat(self._inv_w, d))
        if self.drag == "rft":
            e = self.links(r)
            e /= np.linalg.norm(e, axis=1, keepdims=True)
            t = e.copy()
            t[:-1] += e[1:] * self._not_start[1:, None]  # bead j sits between its links; a free end has one
            t /= np.linalg.norm(t, axis=1, keepdims=True)
            blocks = (np.eye(d) + t[:, :, None] * t[:, None, :]) * self._inv_w[:, None, None]
            M = np.zeros((n, d, n, d))
            M[np.arange(n), :, np.arange(n), :] = blocks
            return M.reshape(n * d, n * d)
        x = _embed(self.world(r))
        if self.wall is None:  # free space: written straight into the bead-major matrix
            return free_mobility_matrix(x, self.a, self._cols) / (6.0 * math.pi * self.eta * self.a)
        # above the wall: the same blocks as rpy_blocks(..., wall=self.wall), written straight into the
        # bead-major matrix (wall_mobility_matrix; equal to rounding, tests/test_hydro.py)
        return wall_mobility_matrix(x, self.a, self.wall, 0, self._cols) / (6.0 * math.pi * self.eta * self.a)

    # ---- the step ---------------------------------------------------------------------------
    def start(self, r0, lam=None) -> dict:
        """Initial state from the stacked (or one filament's) beads ``r0`` (n, d); ``lam`` defaults to
        each filament's velocity-level multipliers."""
        r0 = np.array(r0, dtype=float)
        if lam is None:
            lam = np.concatenate([m.multipliers(x) for m, x in zip(self.models, self.split(r0))])
        return {"r": r0, "lam": np.array(lam, dtype=float)}

    def _tension_columns(self, e: np.ndarray) -> np.ndarray:
        """G(e)^T as a dense (n d, n) matrix: column i is the bead forces of a unit multiplier on link i."""
        n, d = e.shape
        Gt = np.zeros((n, d, n))
        idx = np.arange(n)
        Gt[idx, :, idx] = -e  # bead at the end of link i
        nxt = idx[:-1][self._not_start[1:]]
        Gt[nxt, :, nxt + 1] = e[nxt + 1]  # bead at the start of link i+1 (same filament)
        return Gt.reshape(n * d, n)

    def _tension_force(self, e: np.ndarray, lam: np.ndarray) -> np.ndarray:
        """G(e)^T lam, the bead forces (n d,) of the multipliers lam (n,) on the links e (n, d), in O(n)."""
        t = lam[:, None] * e
        f = -t
        f[:-1] += t[1:] * self._not_start[1:, None]  # bead i starts link i + 1 of its own filament
        return f.ravel()

    @functools.cached_property
    def _Ks(self):
        """:meth:`K_sparse`, built once."""
        return self.K_sparse()

    def _dense_operators(self, M: np.ndarray, e: np.ndarray, c: float):
        """The two dense operators of an implicit step with the frozen mobility M (n d, n d): the LU
        factor of ``I + c M K`` and ``P = c M G(e)^T`` reshaped (n, d, n) (displacement of each bead per
        unit multiplier).  K is banded and G^T has 2 d non-zeros per column, so both products are taken
        as cheap products: ``M K = (K M)^T`` (M is symmetric, to rounding; K sparse) and ``M G^T`` as
        two column sums of M's blocks against the links (O((n d)^2) work each, instead of the dense products' 2 (n d)^3 and 2 (n d)^2 n
        flops); the LU (2/3 (n d)^3) is then the only cubic part of the step.  The same sums in another
        order: trajectories agree with the dense products to rounding (tests/test_hydro_sbdf2.py)."""
        n, d = e.shape
        A = self._Ks @ M  # K M = (M K)^T for symmetric M
        A = c * A.T
        A.flat[:: n * d + 1] += 1.0
        lu = sla.lu_factor(A, check_finite=False)
        # column i of M G^T: -M[:, bead i] e_i + M[:, bead i-1] e_i (bead i-1 of the same filament)
        M3 = M.reshape(n * d, n, d)
        P = -np.einsum("anj,nj->an", M3, e)
        P[:, 1:] += np.einsum("anj,nj->an", M3[:, :-1], e[1:]) * self._not_start[1:]
        P *= c
        return lu, P.reshape(n, d, n)

    def _project(self, r_star: np.ndarray, P: np.ndarray, max_newton: int, tol: float):
        """The dense-mobility constraint projection every dense step shares (this one, HydroSBDF2):
        r = r* + P mu with P (n, d, n) the displacement per unit multiplier, Newton on
        |link_i|^2 = b^2 to ``tol``; returns (r (n, d), mu (n,)); ProjectionFailed if it fails."""
        n, d = r_star.shape
        dP = P.copy()
        dP[1:] -= P[:-1]  # link i = bead row i - row i-1 (each anchor is fixed)
        dP[self.starts] = P[self.starts]
        mu = np.zeros(n)
        b2 = np.repeat([m.b ** 2 for m in self.models], [m.N for m in self.models])
        rr = r_star
        for it in range(1, max_newton + 2):
            dl = self.links(rr)
            g = np.einsum("ij,ij->i", dl, dl) - b2
            if np.abs(g / b2).max() <= tol:
                break
            if it > max_newton:
                raise ProjectionFailed(f"constraint projection (dense mobility) did not converge in {max_newton} "
                                       f"Newton iterations (max | |d|^2/b^2 - 1 | = {np.abs(g / b2).max():.3g}); "
                                       "reduce dt")
            J = 2.0 * np.einsum("ik,ikj->ij", dl, dP)
            try:
                dmu = np.linalg.solve(J, -g)
            except np.linalg.LinAlgError:
                raise ProjectionFailed("tension system singular (dense mobility): reduce dt") from None
            mu += dmu
            rr = r_star + np.einsum("ikj,j->ik", P, mu)
            self.n_newton += 1
        if not np.all(np.isfinite(rr)):
            raise ProjectionFailed("the state became non-finite: reduce dt")
        return rr, mu

    def step(self, state: dict, max_newton: int = 20, tol: float = 1e-12) -> dict:
        dt = self.dt
        r, lam = state["r"], state["lam"]
        n, d = r.shape
        M = self.mobility(r)
        e = self.links(r)
        lu, P = self._dense_operators(M, e, dt)  # P: displacement of each bead per unit mu_i
        F = self.forces(r).ravel() + self._tension_force(e, lam)
        rhs = r.ravel() + dt * (M @ F)
        rhs.reshape(n, d)[:, -1] += dt * self._v_s
        r_star = sla.lu_solve(lu, rhs, check_finite=False).reshape(n, d)
        rr, mu = self._project(r_star, P, max_newton, tol)
        self.n_steps += 1
        return {"r": rr, "lam": lam + mu}


def bead_forces(model, r: np.ndarray, lam: np.ndarray) -> np.ndarray:
    """Total force on each bead (bending + motor + wall + tensions of ``lam``), shape (N, d): the force
    each bead exerts on the fluid, for :func:`wavefamily.hydro.fluid_velocity` (embed 2-D with y = 0)."""
    return model.explicit_force(r, include_bending=True) + model._apply_tension(lam, model.links(r))


@dataclass(frozen=True)
class HydroResult:
    """Result of :func:`simulate_hydro` (dimensionless with the scene's rho0 = (C/f_k)^(1/3) and
    omega0 = f_k / (nu rho0), nu the local drag per length, as in :class:`ChainResult`).

    status : "steady" (the last two windows agree to rtol), "max_time", "budget" or "step_failed".
    Rc_mid, period, alpha : last window (None if not measured); ``*_change``: |last - previous|.
    """

    status: str
    drag: str
    Rc_mid: float | None
    Rc_mid_change: float | None
    period: float | None
    period_change: float | None
    alpha: float | None
    t_end: float
    steps: int
    wall_time: float
    windows: tuple
    final_state: np.ndarray
    final_lam: np.ndarray
    method: str = "euler"

    @property
    def ok(self) -> bool:
        return self.status == "steady"


def simulate_hydro(scene, *, drag: str = "rpy", a: float | None = None, dt: float | None = None,
                   t_max: float | None = None, window: float | None = None, rtol: float = 1e-2,
                   initial: np.ndarray | None = None, max_seconds: float | None = None,
                   progress=None, raise_on_failure: bool = True, method: str = "euler") -> HydroResult:
    """Run one scene's filament with the mobility ``drag`` until Rc', P' and alpha are steady.

    ``method``: "euler" (:class:`HydroEuler`, order 1), "sbdf2"
    (:class:`wavefamily.hydro.implicit.HydroSBDF2`, order 2, same cost per step) or "krylov"
    (:class:`wavefamily.hydro.implicit.HydroKrylov`, matrix-free, drag "rpy" only).

    The scene gives the filament, effects (wall, flow h, dimension) and initial condition;
    ``dt``, ``t_max``, ``window`` default to the scene's run table.  Observables are the
    package's (:mod:`wavefamily.chain.observables`: Rc_mid, period of the middle tangent, alpha),
    sampled every run.sample_dt.  Budget: ``max_seconds`` of wall time; on failure (not steady,
    budget, step failure) :class:`SolverError` with the result attached unless
    ``raise_on_failure=False``.
    """
    from wavefamily.chain.observables import Alpha, Period, RcMid
    from wavefamily.chain.simulate import initial_state, model_of

    model = model_of(scene)
    run = scene.run
    dt = run.dt if dt is None else dt
    t_max = real("t_max", run.t_max if t_max is None else t_max, 0.0, lo_open=True)
    window = real("window", run.window if window is None else window, 0.0, lo_open=True)
    method = choice("method", method, ("euler", "sbdf2", "krylov"))
    if method == "euler":
        integ = HydroEuler(model, dt, drag=drag, a=a)
    else:
        from wavefamily.hydro.implicit import HydroKrylov, HydroSBDF2

        integ = (HydroSBDF2 if method == "sbdf2" else HydroKrylov)(model, dt, drag=drag, a=a)
    per_sample = max(1, int(round(run.sample_dt / integ.dt)))
    steps_per_window = per_sample * max(1, int(round(window / (per_sample * integ.dt))))
    N, b = model.N, model.b
    obs = [RcMid(N, b), Period(N, b), Alpha(N, b)]
    r0 = initial_state(scene) if initial is None else np.array(initial, dtype=float)
    state = integ.start(r0)
    budget = Budget(max_seconds=max_seconds, max_units=int(t_max / integ.dt) + 2, unit="steps",
                    progress=progress).start()
    t, windows, status = 0.0, [], None
    t0 = time.perf_counter()
    try:
        while status is None:
            for k in range(steps_per_window):
                budget.tick()
                state = integ.step(state)
                t += integ.dt
                if (k + 1) % per_sample == 0:
                    for o in obs:
                        o.sample(state["r"], t)
            pw = obs[1].window()
            span = pw["span"]
            w = {"t_end": t, "period": model.omega0 * pw["period"] if math.isfinite(pw["period"]) else math.inf}
            w["Rc_mid"] = obs[0].window(span)["Rc_mid"] / model.rho0
            w["alpha"] = obs[2].window(span)["alpha"]
            windows.append(w)
            if len(windows) >= 2:
                w0 = windows[-2]
                same = all(math.isfinite(w[k]) and math.isfinite(w0[k]) and abs(w[k] - w0[k]) <= rtol * abs(w[k])
                           for k in ("Rc_mid", "period")) and abs(w["alpha"] - w0["alpha"]) <= rtol
                if same:
                    status = "steady"
            if status is None and t + steps_per_window * integ.dt > t_max + 1e-9:
                status = "max_time"
    except BudgetExceeded:
        status = "budget"
    except ProjectionFailed:
        status = "step_failed"
    last = windows[-1] if windows else {}
    prev = windows[-2] if len(windows) >= 2 else {}
    ch = (lambda k: abs(last[k] - prev[k]) if (k in last and k in prev) else None)
    res = HydroResult(status=status, drag=integ.drag, Rc_mid=last.get("Rc_mid"), Rc_mid_change=ch("Rc_mid"),
                      period=last.get("period"), period_change=ch("period"), alpha=last.get("alpha"),
                      method=method,
                      t_end=t, steps=integ.n_steps, wall_time=time.perf_counter() - t0,
                      windows=tuple(windows), final_state=state["r"], final_lam=state["lam"])
    if raise_on_failure and not res.ok:
        raise SolverError(f"simulate_hydro({scene.name}, drag={drag}): {status} at t = {t:g}", res)
    return res
