"""Time integrators of the bead chain (methods, apart from the model and the run).

* :class:`RK4` -- the paper's explicit classical Runge-Kutta (order 4) on the Baumgarte-
  stabilised velocity field :meth:`ChainModel.velocity`; reference at dt = 0.001.  It refuses a
  step above its linear stability limit :meth:`ChainModel.explicit_dt_max`.
* :class:`IMEXEuler` -- implicit Euler in the (linear, constant) bending force, explicit in
  motor/flow/wall, and the constraint tensions by an incremental projection (order 1).
* :class:`SBDF2` -- the second-order semi-implicit BDF (implicit bending, second-order
  extrapolation of the other forces and of the tensions, then a projection that makes every
  link length exactly b).  Order 2; the package's default.

Incremental projection (why the tensions are extrapolated): the predictor includes the tension
forces of the extrapolated multipliers lam_hat, then :meth:`ChainModel.project` adds a
correction mu = O(dt^2) along the predicted link directions; this keeps the splitting error
between the implicit bending solve and the projection at O(dt^2 * mu) = O(dt^4) per step, so the
declared order holds (tests/test_chain_integrators.py measures the slopes).

The implicit operators (I + dt W^{-1}K)^{-1} and (3 I + 2 dt W^{-1}K)^{-1} are constant: they
are Cholesky-factorised once in band storage (O(N) memory at any N) and applied by LAPACK's
banded triangular solves.  No step calls a BLAS-3 routine, so numpy's BLAS threads are never
used by a step (at N = 64-128 a thread pool only adds overhead); nothing is set globally.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack

__all__ = ["RK4", "IMEXEuler", "SBDF2", "INTEGRATORS", "StepTooLarge"]


class StepTooLarge(ValueError):
    """dt exceeds an explicit scheme's linear stability limit."""


class _LinearSolve:
    """x = (a I + c W^{-1} K)^{-1} y for y of shape (N, d), factorised once.

    Solved as (a W + c K) x = W y: a symmetric positive definite pentadiagonal system, Cholesky-
    factorised once in band storage (LAPACK dpbtrf) and solved per step by dpbtrs (banded
    triangular solves, BLAS level 2 at most): O(N) memory and work, and no BLAS-3 call that
    numpy's BLAS would spread over threads.  ``solve_w(z)`` takes z = W y directly.
    """

    def __init__(self, model, a: float, c: float):
        self._w = model.w[:, None]
        ab = model.bending.upper_banded(a * model.w, c)
        self._chol, info = lapack.dpbtrf(ab)
        if info != 0:
            raise ValueError(f"implicit operator not positive definite (LAPACK dpbtrf info={info})")

    def solve_w(self, z: np.ndarray) -> np.ndarray:
        x, info = lapack.dpbtrs(self._chol, z)
        return x

    def __call__(self, y: np.ndarray) -> np.ndarray:
        return self.solve_w(self._w * y)


class _Base:
    name = ""
    order = 0
    explicit = False

    def __init__(self, model, dt: float):
        if not (np.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be finite and > 0, got {dt!r}")
        self.model = model
        self.dt = float(dt)
        self.n_steps = 0
        self.n_rhs = 0
        self.n_newton = 0

    def counters(self) -> dict:
        return {"steps": self.n_steps, "rhs_evaluations": self.n_rhs, "newton_iterations": self.n_newton}


class RK4(_Base):
    """Classical fourth-order Runge-Kutta on dr/dt = v(r) (Baumgarte-stabilised tensions).

    Stability: the step must satisfy dt * max eig(W^{-1}K) <= 2.785 (RK4 on the negative real
    axis); above it the constructor raises :class:`StepTooLarge`.
    """

    name = "rk4"
    order = 4
    explicit = True

    def __init__(self, model, dt: float):
        super().__init__(model, dt)
        limit = model.explicit_dt_max()
        if self.dt > limit:
            raise StepTooLarge(
                f"dt = {self.dt:g} exceeds the RK4 stability limit {limit:.4g} "
                f"(= 2.785 / max eig(W^-1 K) = {limit * model.C / (model.nu * model.b**4):.4g} nu b^4 / C "
                f"for N = {model.N}); use dt <= {limit:.4g} or an implicit integrator (sbdf2)")

    def start(self, r0: np.ndarray) -> dict:
        return {"r": np.array(r0, dtype=float)}

    def step(self, state: dict) -> dict:
        v, dt, r = self.model.velocity, self.dt, state["r"]
        k1 = v(r)
        k2 = v(r + (0.5 * dt) * k1)
        k3 = v(r + (0.5 * dt) * k2)
        k4 = v(r + dt * k3)
        self.n_steps += 1
        self.n_rhs += 4
        return {"r": r + (dt / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)}


class IMEXEuler(_Base):
    """First-order IMEX Euler: implicit bending, explicit rest, incremental tension projection."""

    name = "imex_euler"
    order = 1

    def __init__(self, model, dt: float):
        super().__init__(model, dt)
        self._solve = _LinearSolve(model, 1.0, self.dt)

    def start(self, r0: np.ndarray, lam: np.ndarray | None = None) -> dict:
        """Initial state; ``lam`` (multipliers) defaults to the velocity-level ones of r0."""
        r0 = np.array(r0, dtype=float)
        return {"r": r0, "lam": self.model.multipliers(r0) if lam is None else np.array(lam)}

    def step(self, state: dict) -> dict:
        m, dt = self.model, self.dt
        r, lam = state["r"], state["lam"]
        e = m.links(r)
        g = m.nonstiff_velocity(r) + m._apply_tension(lam, e) / m.w[:, None]
        r_new, mu, it = m.project(self._solve(r + dt * g), e, dt)
        self.n_steps += 1
        self.n_rhs += 1
        self.n_newton += it
        return {"r": r_new, "lam": lam + mu}


class SBDF2(_Base):
    """Second-order semi-implicit BDF (SBDF2 / IMEX-BDF2) with incremental tension projection.

    The step is::

        (3 r_{n+1} - 4 r_n + r_{n-1}) / (2 dt) = -W^{-1} K r_{n+1} + 2 g_n - g_{n-1}
                                                 + W^{-1} G(e_hat)^T lam_{n+1},

    g = W^{-1}(motor + wall) + flow, e_hat = 2 d_n - d_{n-1}; the first step is IMEX Euler.
    """

    name = "sbdf2"
    order = 2

    def __init__(self, model, dt: float, kernel: str | None = None):
        """``kernel``: "numpy" (the reference) or "c" (the optional compiled step,
        :mod:`wavefamily.chain.accel`; agrees with numpy to rounding); default: the environment
        variable WAVEFAMILY_CHAIN_KERNEL, else "numpy".  "c" falls back to numpy (``self.kernel``
        says which runs) when the kernel cannot be built or the model has terms it does not know."""
        super().__init__(model, dt)
        self._solve = _LinearSolve(model, 3.0, 2.0 * self.dt)
        self._euler = IMEXEuler(model, dt)
        w = model.w[:, None]
        self._w4, self._w1, self._two_dt, self._c = 4.0 * w, w.copy(), 2.0 * self.dt, 2.0 * self.dt / 3.0
        self._flow = (2.0 * self.dt * model._v_s) * model.w if model._v_s != 0.0 else None
        from wavefamily.chain import accel

        self._cstep = None
        self.kernel = "numpy"
        self.kernel_note = ""
        if accel.requested(kernel) == "c":
            if not model._fast_ok:
                self.kernel_note = "the model has terms the compiled step does not know"
            else:
                try:
                    self._cstep = accel.CStep(self)
                    self.kernel = "c"
                except OSError as exc:
                    self.kernel_note = str(exc)

    def start(self, r0: np.ndarray, lam: np.ndarray | None = None) -> dict:
        """Initial state (the first step will be IMEX Euler); ``lam`` as in IMEXEuler.start."""
        s = self._euler.start(r0, lam)
        return {"r": s["r"], "lam": s["lam"], "r_old": None}

    @staticmethod
    def from_history(m, r: np.ndarray, r_old: np.ndarray, lam: np.ndarray, lam_old: np.ndarray) -> dict:
        """The full step state from its independent parts (r, r_old shape (N, d); lam, lam_old shape
        (N,)): the link vectors and the force u_old are derived, as :meth:`step` would have kept them.
        ``m`` is the ChainModel.  The hook for code that treats the two-step history as one vector
        (``wavefamily.orbits``)."""
        d_old = m.links(r_old)
        return {"r": r, "lam": lam, "r_old": r_old, "lam_old": lam_old,
                "u_old": m.motor_wall_force(r_old, d_old), "d": m.links(r), "d_old": d_old}

    def step(self, state: dict) -> dict:
        m, dt = self.model, self.dt
        if state["r_old"] is None:  # startup: one first-order step (local error O(dt^2))
            new = self._euler.step({"r": state["r"], "lam": state["lam"]})
            self.n_steps += 1
            self.n_rhs += 1
            self.n_newton += self._euler.n_newton
            self._euler.n_newton = 0
            r = state["r"]
            d_old = m.links(r)
            return {"r": new["r"], "lam": new["lam"], "r_old": r, "lam_old": state["lam"],
                    "u_old": m.motor_wall_force(r, d_old), "d": m.links(new["r"]), "d_old": d_old}
        if not m._fast_ok:
            return self._step_general(state)
        if self._cstep is not None:
            got = self._cstep(state)
            if got is not None:  # else (projection failed, wall reached) numpy redoes it and raises
                r_new, lam_new, u, d_new, it = got
                self.n_steps += 1
                self.n_rhs += 1
                self.n_newton += it
                return {"r": r_new, "lam": lam_new, "r_old": state["r"], "lam_old": state["lam"], "u_old": u,
                        "d": d_new, "d_old": state["d"]}
        # W rhs = W (4 r_n - r_{n-1}) + 2 dt (2 u_n - u_{n-1} + G(e_hat)^T lam_hat) + 2 dt W v_s k,
        # u = motor + wall force; then (3 W + 2 dt K) r* = W rhs; then the projection
        r, d = state["r"], state["d"]
        lam, lam_old = state["lam"], state["lam_old"]
        lam_hat = lam + lam
        lam_hat -= lam_old
        e_hat = d + d
        e_hat -= state["d_old"]
        u = m.motor_wall_force(r, d)
        f = lam_hat[:, None] * e_hat
        z = u + u
        z -= state["u_old"]
        z -= f
        z[:-1] += f[1:]
        z *= self._two_dt
        z += self._w4 * r
        z -= self._w1 * state["r_old"]
        if self._flow is not None:
            z[:, -1] += self._flow
        r_new, mu, it, d_new = m._project(self._solve.solve_w(z), e_hat, self._c)
        self.n_steps += 1
        self.n_rhs += 1
        self.n_newton += it
        mu += lam_hat
        return {"r": r_new, "lam": mu, "r_old": r, "lam_old": lam, "u_old": u, "d": d_new, "d_old": d}

    def _step_general(self, state: dict) -> dict:
        """The same step for a model with terms the fast path does not know (reference form)."""
        m, dt = self.model, self.dt
        r, r_old = state["r"], state["r_old"]
        lam_hat = 2.0 * state["lam"] - state["lam_old"]
        e_hat = 2.0 * state["d"] - state["d_old"]
        g = m.nonstiff_velocity(r)
        g_old = m.nonstiff_velocity(r_old)
        rhs = 4.0 * r - r_old + (2.0 * dt) * (2.0 * g - g_old + m._apply_tension(lam_hat, e_hat) / m.w[:, None])
        r_new, mu, it, d_new = m._project(self._solve(rhs), e_hat, 2.0 * dt / 3.0)
        self.n_steps += 1
        self.n_rhs += 2
        self.n_newton += it
        return {"r": r_new, "lam": lam_hat + mu, "r_old": r, "lam_old": state["lam"],
                "u_old": state["u_old"], "d": d_new, "d_old": state["d"]}


INTEGRATORS = {cls.name: cls for cls in (RK4, IMEXEuler, SBDF2)}
