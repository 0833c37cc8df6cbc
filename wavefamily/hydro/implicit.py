"""Two more steps for filaments with a configuration-dependent mobility (beside the first-order dense
:class:`wavefamily.hydro.filament.HydroEuler`, whose state, forces and constraints they share).

:class:`HydroSBDF2` -- second order, dense.  The SBDF2 (IMEX-BDF2) step of the package's local-drag
:class:`wavefamily.chain.integrators.SBDF2`, with the mobility evaluated at the extrapolated
configuration r_hat = 2 r_n - r_{n-1} (so that its lag is O(dt^2)):

    (3 r_{n+1} - 4 r_n + r_{n-1}) / (2 dt) = M_hat (-K r_{n+1} + 2 F_n - F_{n-1} + G(e_hat)^T lam_{n+1}) + v_s k,

M_hat = M(r_hat), F = motor + wall (+ extra) forces, e_hat = 2 d_n - d_{n-1} the extrapolated links,
lam_{n+1} = 2 lam_n - lam_{n-1} + mu with mu from the projection |d_i(r_{n+1})| = b (Newton, dense).
The first step is HydroEuler.  Stability: M_hat is symmetric positive definite (the RPY mobility is
for every configuration, the extrapolated one included) and K positive semi-definite, so M_hat K
is similar to M_hat^(1/2) K M_hat^(1/2): real eigenvalues >= 0.  BDF2 is A-stable, so the
implicit bending relaxation is unconditionally stable for any dt (test: the spectral radius of the
two-step recurrence matrix is <= 1 at dt = 10); only the O(dt^2) lag of M and the extrapolated
motor force are explicit.  Cost: one mobility and one dense LU of size N d per step, as HydroEuler.

:class:`HydroKrylov` -- first order, matrix-free, for large N.  HydroEuler's scheme with every
product by M applied without forming it: by the multipole method (:mod:`wavefamily.hydro.fmm`,
free space, optional ``fmm3dpy``) or by the dense matrix-free sum
(:func:`wavefamily.hydro.rpy.mobility_times`, free space or wall).  The bending solve
(I + dt M K) r* = rhs is GMRES, preconditioned by each filament's own dense problem
(I + dt M_ff K_f)^-1 (M_ff the filament's block of M: its own hydrodynamics exactly, the coupling
between filaments left to GMRES; one filament converges in one iteration); each Newton step of
the projection solves J dmu = -g, J = 2 diag(d) L dt M G^T, by GMRES preconditioned by the
filaments' own Jacobians (M -> M_ff).  Work per step: O(F (N d)^3) for the blocks plus a few
products by M per GMRES iteration.  Every GMRES has an iteration cap; one that does not converge raises
:class:`KrylovFailed` (a ProjectionFailed: simulate_hydro ends with status "step_failed").
Memory and work O(n) per product (FMM) apart from the O(n) sparse factors.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg as sla

from wavefamily._validate import ValidationError, choice, integer, real
from wavefamily.chain.model import ProjectionFailed
from wavefamily.hydro.filament import HydroEuler, _embed

__all__ = ["HydroSBDF2", "HydroKrylov", "KrylovFailed", "PRODUCTS"]

PRODUCTS = ("auto", "fmm", "direct")


class KrylovFailed(ProjectionFailed):
    """A GMRES solve of :class:`HydroKrylov` did not reach its tolerance within its iteration cap."""


class HydroSBDF2(HydroEuler):
    """Second-order SBDF2 step with the mobility at the extrapolated configuration (module docstring).

    Same parameters and state as :class:`HydroEuler`; the state also carries the previous step
    (``r_old``, ``lam_old``, ``F_old``, ``d_old``; None before the first, Euler, step).
    """

    name = "hydro_sbdf2"
    order = 2

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._b2 = np.repeat([m.b ** 2 for m in self.models], [m.N for m in self.models])

    def start(self, r0, lam=None) -> dict:
        s = super().start(r0, lam)
        s["r_old"] = None
        return s

    def step(self, state: dict, max_newton: int = 20, tol: float = 1e-12) -> dict:
        r, lam = state["r"], state["lam"]
        F = self.forces(r)
        d_n = self.links(r)
        if state.get("r_old") is None:  # startup: one first-order step (local error O(dt^2))
            new = HydroEuler.step(self, {"r": r, "lam": lam}, max_newton=max_newton, tol=tol)
            return {"r": new["r"], "lam": new["lam"], "r_old": r, "lam_old": lam, "F_old": F, "d_old": d_n}
        dt = self.dt
        n, d = r.shape
        r_old = state["r_old"]
        M = self.mobility(2.0 * r - r_old)
        e_hat = 2.0 * d_n - state["d_old"]
        lam_hat = 2.0 * lam - state["lam_old"]
        c = 2.0 * dt / 3.0
        lu, P = self._dense_operators(M, e_hat, c)
        force = (2.0 * F - state["F_old"]).ravel() + self._tension_force(e_hat, lam_hat)
        rhs = (4.0 * r - r_old).ravel() + 2.0 * dt * (M @ force)
        rhs.reshape(n, d)[:, -1] += 2.0 * dt * self._v_s
        r_star = sla.lu_solve(lu, rhs / 3.0, check_finite=False).reshape(n, d)
        rr, mu = self._project(r_star, P, max_newton, tol)
        self.n_steps += 1
        return {"r": rr, "lam": lam_hat + mu, "r_old": r, "lam_old": lam, "F_old": F, "d_old": d_n}


class HydroKrylov(HydroEuler):
    """HydroEuler's first-order scheme, matrix-free: GMRES with M applied by FMM or by the direct sum.

    Besides HydroEuler's parameters (``drag`` must be "rpy"):

    Parameters
    ----------
    product : "auto", "fmm" or "direct"
        "fmm": :func:`wavefamily.hydro.fmm.mobility_times_fmm` (free space only, needs fmm3dpy);
        "direct": :func:`wavefamily.hydro.rpy.mobility_times` (O(n^2), free space or wall);
        "auto": "fmm" when fmm3dpy is importable and there is no wall, else "direct".
    eps : float
        The FMM's precision (default 1e-10).
    rtol : float
        GMRES relative tolerance of the bending solve and of each Newton correction (1e-10).
    maxiter : int
        Iteration cap of each GMRES solve (200; restart 50).
    tol : float
        Projection tolerance max | |d|^2 / b^2 - 1 | (1e-10).
    """

    name = "hydro_krylov"
    order = 1

    def __init__(self, model, dt: float, drag: str = "rpy", a: float | None = None, wall="model",
                 anchors=None, extra_force=None, *, product: str = "auto", eps: float = 1e-10,
                 rtol: float = 1e-10, maxiter: int = 200, tol: float = 1e-10, max_newton: int = 20):
        super().__init__(model, dt, drag=drag, a=a, wall=wall, anchors=anchors, extra_force=extra_force)
        if self.drag != "rpy":
            raise ValidationError("drag", drag, '"rpy" (local and RFT drags are banded: use HydroEuler or the '
                                  "forest's local step)")
        product = choice("product", product, PRODUCTS)
        from wavefamily.hydro import fmm

        if product == "auto":
            product = "fmm" if (fmm.available() and self.wall is None) else "direct"
        if product == "fmm" and self.wall is not None:
            raise ValidationError("product", product, '"direct" with a wall (the multipole path is free space only)')
        if product == "fmm" and not fmm.available():
            raise ValidationError("product", product, '"direct" (fmm3dpy is not installed: pip install fmm3dpy)')
        self.product = product
        self.eps = real("eps", eps, 1e-15, 1e-1)
        self.rtol = real("rtol", rtol, 1e-15, 0.5)
        self.maxiter = integer("maxiter", maxiter, 1)
        self.tol = real("tol", tol, 1e-15, 1e-2)
        self.max_newton = integer("max_newton", max_newton, 1)
        self._b2 = np.repeat([m.b ** 2 for m in self.models], [m.N for m in self.models])
        self.mu0 = 1.0 / (6.0 * math.pi * self.eta * self.a)
        self.n_products = self.n_gmres = 0

    # ---- the operator -------------------------------------------------------------------------
    def _apply_M(self, x3: np.ndarray, pairs, v: np.ndarray) -> np.ndarray:
        """M v for v of shape (n d,) at the world positions x3 (n, 3)."""
        from wavefamily.hydro.fmm import mobility_times_fmm
        from wavefamily.hydro.rpy import mobility_times

        n, d = self.n, self.model.dimension
        f = _embed(v.reshape(n, d))
        if self.product == "fmm":
            U = mobility_times_fmm(x3, f, self.a, self.eta, eps=self.eps, pairs=pairs)
        else:
            U = mobility_times(x3, f, self.a, self.eta, wall=self.wall, normal=0)
        self.n_products += 1
        return U[:, self._cols].ravel()

    def _tension_sparse(self, e: np.ndarray):
        """G(e)^T as a sparse CSR (n d, n) matrix: the columns of HydroEuler._tension_columns."""
        import scipy.sparse as sp

        n, d = e.shape
        idx = np.arange(n)
        rows = [(idx[:, None] * d + np.arange(d)).ravel()]
        cols = [np.repeat(idx, d)]
        vals = [(-e).ravel()]
        nxt = idx[:-1][self._not_start[1:]]
        rows.append((nxt[:, None] * d + np.arange(d)).ravel())
        cols.append(np.repeat(nxt + 1, d))
        vals.append(e[nxt + 1].ravel())
        return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n * d, n))

    def _links_sparse(self):
        """The link operator L: (n d,) positions -> (n d,) link vectors (each anchor fixed), sparse."""
        import scipy.sparse as sp

        n, d = self.n, self.model.dimension
        sub = np.ones(n - 1)
        sub[self.starts[1:] - 1] = 0.0  # no link across two filaments
        L1 = sp.diags([np.ones(n), -sub], [0, -1], shape=(n, n))
        return sp.kron(L1, sp.identity(d), format="csr")

    def _gmres(self, matvec, b, prec, what):
        import scipy.sparse.linalg as spla

        N = b.size
        A = spla.LinearOperator((N, N), matvec=matvec, dtype=float)
        Pm = spla.LinearOperator((N, N), matvec=prec, dtype=float)
        count = [0]

        def cb(_):
            count[0] += 1

        x, info = spla.gmres(A, b, rtol=self.rtol, atol=0.0, restart=min(50, N), maxiter=self.maxiter, M=Pm,
                             callback=cb, callback_type="pr_norm")
        self.n_gmres += count[0]
        if info != 0 or not np.all(np.isfinite(x)):
            raise KrylovFailed(f"GMRES for {what} did not reach rtol = {self.rtol:g} within {self.maxiter} "
                               f"restarts (info {info}); reduce dt or raise maxiter")
        return x

    # ---- the step ---------------------------------------------------------------------------
    def _self_blocks(self, x3: np.ndarray) -> list:
        """Each filament's own dense mobility block M_ff (N d, N d): the preconditioners' operator."""
        from wavefamily.hydro.rpy import rpy_blocks

        d = self.model.dimension
        out = []
        for s0, m in zip(self.starts, self.models):
            xf = x3[s0:s0 + m.N]
            B = rpy_blocks(xf, xf, self.a, wall=self.wall, normal=0, self_pairs=np.eye(m.N, dtype=bool))
            B = B[:, :, self._cols][:, :, :, self._cols]
            out.append(B.transpose(0, 2, 1, 3).reshape(m.N * d, m.N * d) * self.mu0)
        return out

    def _block_solver(self, mats: list, sizes: list):
        """x -> blockdiag(mats)^-1 x by one LU per block."""
        lus = [sla.lu_factor(A, check_finite=False) for A in mats]
        cuts = np.cumsum(sizes)[:-1]

        def solve(v):
            return np.concatenate([sla.lu_solve(lu, p, check_finite=False) for lu, p in zip(lus, np.split(v, cuts))])
        return solve

    def step(self, state: dict, max_newton: int | None = None, tol: float | None = None) -> dict:
        """One step; ``max_newton`` and ``tol`` default to the constructor's."""
        import scipy.sparse as sp

        max_newton = self.max_newton if max_newton is None else max_newton
        tol = self.tol if tol is None else tol

        dt = self.dt
        r, lam = state["r"], state["lam"]
        n, d = r.shape
        x3 = _embed(self.world(r))
        pairs = None
        if self.product == "fmm":
            from wavefamily.hydro.fmm import near_pairs

            pairs = near_pairs(x3, self.a)
        Mv = lambda v: self._apply_M(x3, pairs, v)  # noqa: E731
        e = self.links(r)
        Gt = self._tension_sparse(e)
        F = self.forces(r).ravel() + Gt @ lam
        rhs = r.ravel() + dt * Mv(F)
        rhs.reshape(n, d)[:, -1] += dt * self._v_s
        Ks = self._Ks
        # preconditioner: each filament's own hydrodynamics exactly (I + dt M_ff K_f)^-1, the coupling
        # between filaments left to GMRES (one filament: GMRES converges in one iteration)
        Mff = self._self_blocks(x3)
        Kf = [np.kron(m.bending.K, np.eye(d)) for m in self.models]
        sizes = [m.N * d for m in self.models]
        prec = self._block_solver([np.eye(A.shape[0]) + dt * A @ K for A, K in zip(Mff, Kf)], sizes)
        r_star = self._gmres(lambda v: v + dt * Mv(Ks @ v), rhs, prec, "the bending solve").reshape(n, d)
        # projection: r = r* + dt M G^T mu, Newton with GMRES inner solves preconditioned by the
        # filaments' own Jacobians 2 diag(d_f) L_f dt M_ff G_f^T
        L = self._links_sparse()
        mu = np.zeros(n)
        rr = r_star
        for it in range(1, max_newton + 2):
            dl = self.links(rr)
            g = np.einsum("ij,ij->i", dl, dl) - self._b2
            if np.abs(g / self._b2).max() <= tol:
                break
            if it > max_newton:
                raise ProjectionFailed(f"constraint projection (matrix-free) did not converge in {max_newton} "
                                       f"Newton iterations (max | |d|^2/b^2 - 1 | = {np.abs(g / self._b2).max():.3g})")
            Dl = sp.csr_matrix((2.0 * dl.ravel(), (np.repeat(np.arange(n), d), np.arange(n * d))), shape=(n, n * d))
            DL = Dl @ L
            Js = []
            for f, (s0, m) in enumerate(zip(self.starts, self.models)):
                rows = slice(s0, s0 + m.N)
                cols = slice(s0 * d, (s0 + m.N) * d)
                Js.append((DL[rows, cols] @ (dt * (Mff[f] @ Gt[cols, rows].toarray()))))
            try:
                pre = self._block_solver(Js, [m.N for m in self.models])
            except (np.linalg.LinAlgError, ValueError):
                raise ProjectionFailed("tension preconditioner singular: reduce dt") from None
            dmu = self._gmres(lambda v: DL @ (dt * Mv(Gt @ v)), -g, pre, "a projection step")
            mu += dmu
            rr = r_star + (dt * Mv(Gt @ mu)).reshape(n, d)
            self.n_newton += 1
        self.n_steps += 1
        if not np.all(np.isfinite(rr)):
            raise ProjectionFailed("the state became non-finite: reduce dt")
        return {"r": rr, "lam": lam + mu}
