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

import math

import numpy as np
from scipy.linalg import lapack

__all__ = ["RK4", "IMEXEuler", "SBDF2", "AdaptiveSBDF2", "INTEGRATORS", "StepTooLarge", "StepSizeTooSmall",
           "sbdf2_coefficients", "lagrange_weights"]


def _compiled(model, kernel, make):
    """The compiled step an integrator asked for: ``(handle, kernel, note)``, where ``make(accel)``
    builds the handle (:class:`wavefamily.chain.accel.CRK4` or ``CStep``) and ``kernel`` is "c" or
    "numpy"; ``note`` says why the numpy path runs where "c" was requested (a term the compiled
    step does not know, or the build / load failure)."""
    from wavefamily.chain import accel

    if accel.requested(kernel) != "c":
        return None, "numpy", ""
    if not model._fast_ok:
        return None, "numpy", "the model has terms the compiled step does not know"
    try:
        return make(accel), "c", ""
    except OSError as exc:
        return None, "numpy", str(exc)

class StepTooLarge(ValueError):
    """dt exceeds an explicit scheme's linear stability limit."""


def sbdf2_coefficients(omega: float) -> tuple[float, float, float, float, float]:
    """Coefficients of the variable-step SBDF2 step of size dt after a step dt / omega.

    With t_{n+1} - t_n = dt and t_n - t_{n-1} = dt / omega, the second-order backward
    difference at t_{n+1} and the linear extrapolation of the explicit terms to t_{n+1} are::

        (a0 y_{n+1} - a1 y_n + a2 y_{n-1}) / dt = F(y_{n+1}) + e1 g_n - e2 g_{n-1},
        a0 = (1 + 2 omega) / (1 + omega),  a1 = 1 + omega,  a2 = omega^2 / (1 + omega),
        e1 = 1 + omega,  e2 = omega.

    Derivation: differentiate the quadratic through (t_{n-1}, y_{n-1}), (t_n, y_n),
    (t_{n+1}, y_{n+1}) at t_{n+1} (a0 - a1 + a2 = 0, consistency; exact for y = t, t^2), and
    extrapolate the line through (t_{n-1}, g_{n-1}), (t_n, g_n) to t_{n+1}.  omega = 1 gives the
    constant-step SBDF2 (3/2, 2, 1/2, 2, 1).  The scheme is zero-stable for omega < 1 + sqrt(2);
    :class:`AdaptiveSBDF2` keeps omega <= 2.  Returns (a0, a1, a2, e1, e2).
    """
    w = float(omega)
    return (1.0 + 2.0 * w) / (1.0 + w), 1.0 + w, w * w / (1.0 + w), 1.0 + w, w


def lagrange_weights(nodes, t: float) -> tuple[float, ...]:
    """Weights l_j(t) of the Lagrange polynomial through ``nodes`` (times): sum_j l_j(t) y_j is
    the interpolant (or extrapolant) at ``t``.  Used for the predictor of the error estimate and
    for the dense output of :class:`AdaptiveSBDF2`."""
    out = []
    for j, tj in enumerate(nodes):
        w = 1.0
        for k, tk in enumerate(nodes):
            if k != j:
                w *= (t - tk) / (tj - tk)
        out.append(w)
    return tuple(out)


class StepSizeTooSmall(FloatingPointError):
    """The error-controlled step fell below its lower bound dt_min."""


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

    def __init__(self, model, dt: float, kernel: str | None = None):
        """``kernel``: "numpy" (the reference, :meth:`step`) or "c" (the compiled steps of
        :meth:`run_samples`, :class:`wavefamily.chain.accel.CRK4`; agree with numpy to rounding);
        default: $WAVEFAMILY_CHAIN_KERNEL, else "numpy".  "c" falls back to numpy (``self.kernel``
        says which runs) when the kernel cannot be built or the model has terms it does not know."""
        super().__init__(model, dt)
        limit = model.explicit_dt_max()
        if self.dt > limit:
            raise StepTooLarge(
                f"dt = {self.dt:g} exceeds the RK4 stability limit {limit:.4g} "
                f"(= 2.785 / max eig(W^-1 K) = {limit * model.C / (model.nu * model.b**4):.4g} nu b^4 / C "
                f"for N = {model.N}); use dt <= {limit:.4g} or an implicit integrator (sbdf2)")
        self._crun, self.kernel, self.kernel_note = _compiled(model, kernel, lambda accel: accel.CRK4(self))

    def start(self, r0: np.ndarray) -> dict:
        return {"r": np.array(r0, dtype=float)}

    def can_run(self, state: dict) -> bool:
        """Whether :meth:`run_samples` runs compiled (the compiled kernel is in use)."""
        return self._crun is not None

    def run_samples(self, state: dict, n: int, per_sample: int, rows: np.ndarray, out: np.ndarray):
        """Compiled (:meth:`can_run`): ``n`` times ``per_sample`` steps, then beads ``rows`` of r into
        ``out[j]`` (shape (n, R, d)), in one C call: the steps of :meth:`step` (``ChainModel.velocity``
        four times a step) without numpy's per-call overhead.  (new state, samples written, steps
        into the sample that failed), as :meth:`SBDF2.run_samples`: fewer than n samples means a
        step failed there; the state is the last good one and the caller redoes that step through
        :meth:`step` (numpy, which raises its own error)."""
        assert self._crun is not None, "run_samples needs the compiled step (can_run)"
        rows64 = np.ascontiguousarray(rows, dtype=np.int64)
        buf = out if out.flags.c_contiguous else np.empty(out.shape)
        new, done, partial, steps = self._crun.run(state, n, per_sample, rows64, buf)
        self.n_steps += steps
        self.n_rhs += 4 * steps
        if buf is not out:
            out[:done] = buf[:done]
        return new, done, partial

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
        self._cstep, self.kernel, self.kernel_note = _compiled(model, kernel, lambda accel: accel.CStep(self))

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

    def can_run(self, state: dict) -> bool:
        """Whether :meth:`run_samples` runs compiled from this state (the compiled kernel, past the start)."""
        return self._cstep is not None and state["r_old"] is not None

    def run_samples(self, state: dict, n: int, per_sample: int, rows: np.ndarray, out: np.ndarray):
        """Compiled (:meth:`can_run`): ``n`` times ``per_sample`` steps, then beads ``rows`` of r into
        ``out[j]`` (shape (n, R, d)), in one C call: ``simulate``'s per-sample loop without its Python
        work per sample, the trajectory of the same steps called one by one (to the bit).
        (new state, samples written, steps into the sample that failed): fewer than n samples means
        a step failed there; the state is the last good one, and the caller redoes that step through
        :meth:`step` (numpy, which raises its own error or is rescued)."""
        rows64 = np.ascontiguousarray(rows, dtype=np.int64)
        buf = out if out.flags.c_contiguous else np.empty(out.shape)
        assert self._cstep is not None, "run_samples needs the compiled step (can_run)"
        new, done, partial, steps, newton = self._cstep.run(state, n, per_sample, rows64, buf)
        self.n_steps += steps
        self.n_rhs += steps
        self.n_newton += newton
        if buf is not out:
            out[:done] = buf[:done]
        return new, done, partial

    def _step_general(self, state: dict) -> dict:
        """The same step for a model with terms the fast path does not know (reference form)."""
        rhs, g, lam_hat, e_hat = self._general_rhs(state)
        return self._general_finish(state, self._solve(rhs), lam_hat, e_hat)

    def _general_rhs(self, state: dict, g_old=None):
        """The reference form's right-hand side 4 r_n - r_{n-1} + 2 dt (2 g_n - g_{n-1} + W^-1 G^T
        lam_hat), shape (N, d), with g_n, lam_hat, e_hat; ``g_old`` = g_{n-1} when the caller kept
        it (else evaluated here)."""
        m, dt = self.model, self.dt
        r, r_old = state["r"], state["r_old"]
        lam_hat = 2.0 * state["lam"] - state["lam_old"]
        e_hat = 2.0 * state["d"] - state["d_old"]
        g = m.nonstiff_velocity(r)
        if g_old is None:
            g_old = m.nonstiff_velocity(r_old)
            self.n_rhs += 1
        rhs = 4.0 * r - r_old + (2.0 * dt) * (2.0 * g - g_old + m._apply_tension(lam_hat, e_hat) / m.w[:, None])
        return rhs, g, lam_hat, e_hat

    def _general_finish(self, state: dict, x, lam_hat, e_hat) -> dict:
        """Project the implicit solve's ``x`` (N, d) onto the links and return the next state."""
        r_new, mu, it, d_new = self.model._project(x, e_hat, 2.0 * self.dt / 3.0)
        self.n_steps += 1
        self.n_rhs += 1
        self.n_newton += it
        return {"r": r_new, "lam": lam_hat + mu, "r_old": state["r"], "lam_old": state["lam"],
                "u_old": state["u_old"], "d": d_new, "d_old": state["d"]}


class AdaptiveSBDF2:
    """SBDF2 with an embedded local error estimate and step-size control: ask for an accuracy.

    The step (:func:`sbdf2_coefficients`) is the variable-step form of :class:`SBDF2`; in the
    numpy reference (``kernel="numpy"``) a step of the same size as the last one is exactly the
    fixed-step :class:`SBDF2` step and a step after a change of size (omega != 1) runs
    :meth:`_variable_step`.  With ``kernel="c"`` (fast-path models) the whole of :meth:`step` --
    both step forms, the estimate, the controller, the rejections -- and ``simulate``'s sampling
    loop (:meth:`sample`) run in C (:class:`wavefamily.chain.accel.CAdaptive`), tested to take the
    same accepted/rejected sequence and to agree to rounding (tests/test_chain_accel.py).  Steps are taken from the grid dt_max * 2^(-k/4), so that the
    few sizes in use keep their factorised operators (a cache of fixed-step engines) and the size
    changes only when the controller asks for at least a 2^(1/4) = 1.19x change.

    Error estimate (Milne's device): the quadratic extrapolation P of the last three accepted
    states to t_{n+1} has the error dt^3 y^(3) (constant steps), the BDF2 step (2/9) dt^3 y^(3) of
    the other sign, so ``est = (2/11) (r_{n+1} - P)`` estimates the step's local error; at
    variable steps the factor is :meth:`_milne`'s (it tends to 0 with omega, where the
    predictor's error dominates the difference).  Exact for the implicit part; the explicit extrapolation of the
    motor/flow/wall terms adds an O(dt^3) term of its own, so the estimate is an indicator of
    the right order, and what a tolerance buys is measured in scripts/bench_chain_adaptive.py).
    The error norm is Hairer-Wanner's (II.4.11) per unit step ("error per unit step": the local
    error divided by the step in the paper's time unit 1/omega0):
    ``err = sqrt(mean((est / (atol + rtol |r_{n+1}|))^2)) / (omega0 dt)`` over the N x d
    coordinates; a step with err <= 1 is accepted.  Per unit step, because then the global error
    (O(dt^2)) and so the error of the steady observables scale like the tolerance itself, not
    like its 2/3 power (per step), and a tolerance reads as an accuracy.  Controller
    (Hairer-Wanner II.4.13 with the per-unit-step error ~ dt^2): the next step is
    ``dt * min(fac_max, max(fac_min, safety * err^(-1/2)))``,
    rounded down to the grid, with hysteresis: after an accepted step the size is kept unless
    that factor is >= GROW = 1.3 (a rejection shrinks it), fac_max = 1 right after a rejection,
    and omega <= fac_max <= 2
    (zero-stability of variable-step BDF2 needs omega < 1 + sqrt 2).  Default fac_max = 1.25 (one
    grid level per step): a doubling (parasitic root omega^2 / (1 + 2 omega) = 0.8 at omega = 2)
    excites the history's parasitic mode, which the next estimates see; on the 16-link chain at
    rtol = 1e-5, fac_max = 2 rejected 6129 of 14664 steps, 1.5 1925 of 13879, 1.25 379 of 13776
    (same error, 1.7x less CPU than 2).  A step whose constraint
    projection fails is rejected and retried at a quarter of the size.  The first step is IMEX
    Euler at ``dt_initial``; it and the next two (SBDF2) steps are accepted without an estimate
    (their three-point history holds the first-order start, whose O(dt^2) error no smaller step
    would remove), which is why dt_initial is small.  A step rejected at dt_min raises.

    Counters: ``n_steps`` accepted steps, ``n_rejected`` rejected ones; ``counters()`` adds the
    right-hand sides and Newton iterations of every attempt.  A step below dt_min raises
    :class:`StepSizeTooSmall`.
    """

    name = "sbdf2"
    order = 2
    explicit = False
    GRID = 4  # steps per factor 2 of the step-size grid
    GROW = 1.3  # an accepted step grows the next only when safety * err^(-1/2) >= GROW

    def __init__(self, model, rtol: float, atol: float | None = None, *, dt_initial: float = 1e-3,
                 dt_min: float = 1e-7, dt_max: float = 0.5, safety: float = 0.9, fac_min: float = 0.2,
                 fac_max: float = 1.25, kernel: str | None = None):
        from wavefamily import _validate as V

        self.model = model
        self.rtol = V.real("rtol", rtol, 0.0, 1.0, lo_open=True)
        self.atol = self.rtol * model.b if atol is None else V.real("atol", atol, 0.0, lo_open=True)
        self.dt_max = V.real("dt_max", dt_max, 0.0, lo_open=True)
        self.dt_min = V.real("dt_min", dt_min, 0.0, self.dt_max, lo_open=True)
        dt_initial = V.real("dt_initial", dt_initial, self.dt_min, self.dt_max)
        self.safety = V.real("safety", safety, 0.1, 1.0)
        self.fac_min = V.real("fac_min", fac_min, 0.01, 1.0, hi_open=True)
        self.fac_max = V.real("fac_max", fac_max, 1.0, 2.0)
        self.kernel_request = kernel
        self.dt = self._grid(dt_initial)  # the next step's size
        self.n_steps = self.n_rejected = 0
        self._var = {"steps": 0, "rhs": 0, "newton": 0}
        self._engines: dict = {}
        self._solves: dict = {}
        self.dt_used = [math.inf, 0.0]  # smallest, largest accepted step
        self.omega0 = float(model.omega0)  # error per unit step of the paper's time 1/omega0
        self.last_err: float | None = None
        self._est_coef: dict = {}
        eng = self._engine(self.dt)
        self.kernel, self.kernel_note = eng.kernel, eng.kernel_note
        self._cad = None  # the compiled error-controlled loop (accel.CAdaptive), with the compiled step
        if self.kernel == "c":
            from wavefamily.chain import accel

            self._cad = accel.CAdaptive(self)

    # -- step sizes and cached operators
    def _grid(self, dt: float) -> float:
        """The largest grid step dt_max 2^(-k/GRID) <= dt (dt_min if below it)."""
        if dt >= self.dt_max:
            return self.dt_max
        k = math.ceil(self.GRID * math.log2(self.dt_max / dt) - 1e-9)
        return max(self.dt_max * 2.0 ** (-k / self.GRID), self.dt_min)

    def _engine(self, dt: float) -> SBDF2:
        eng = self._engines.get(dt)
        if eng is None:
            if len(self._engines) >= 48:  # off-grid sizes (window ends) must not pile up
                self._retire(next(iter(self._engines)))
            eng = self._engines[dt] = SBDF2(self.model, dt, kernel=self.kernel_request)
        return eng

    def _retire(self, dt):
        eng = self._engines.pop(dt)
        self._var["steps"] += eng.n_steps
        self._var["rhs"] += eng.n_rhs
        self._var["newton"] += eng.n_newton

    def _solve(self, a0: float, dt: float) -> _LinearSolve:
        key = (a0, dt)
        sol = self._solves.get(key)
        if sol is None:
            if len(self._solves) >= 64:
                self._solves.pop(next(iter(self._solves)))
            sol = self._solves[key] = _LinearSolve(self.model, a0, dt)
        return sol

    def counters(self) -> dict:
        engines = list(self._engines.values())
        return {"steps": self.n_steps, "rejected_steps": self.n_rejected,
                "attempts": self._var["steps"] + sum(e.n_steps for e in engines),
                "rhs_evaluations": self._var["rhs"] + sum(e.n_rhs for e in engines),
                "newton_iterations": self._var["newton"] + sum(e.n_newton for e in engines)}

    # -- the step
    def start(self, r0: np.ndarray, lam: np.ndarray | None = None, t: float = 0.0) -> dict:
        """Initial state at time ``t`` (r0 shape (N, d); lam as in :meth:`IMEXEuler.start`)."""
        s = self._engine(self.dt).start(r0, lam)
        s.update(t=float(t), h=None, h_old=None, r_older=None)
        return s

    def _variable_step(self, state: dict, dt: float, omega: float) -> dict:
        """One SBDF2 step of size dt after a step dt / omega (:func:`sbdf2_coefficients`)."""
        m = self.model
        a0, a1, a2, e1, e2 = sbdf2_coefficients(omega)
        r, r_old, d = state["r"], state["r_old"], state["d"]
        lam = state["lam"]
        lam_hat = e1 * lam - e2 * state["lam_old"]
        e_hat = e1 * d - e2 * state["d_old"]
        solve = self._solve(a0, dt)
        w = m.w[:, None]
        if m._fast_ok:
            # (a0 W + dt K) r* = W (a1 r_n - a2 r_{n-1}) + dt (e1 u_n - e2 u_{n-1} + G(e_hat)^T lam_hat
            #                     + W v_s k), u = motor + wall force (SBDF2.step halved, at omega = 1)
            u = m.motor_wall_force(r, d)
            f = lam_hat[:, None] * e_hat
            z = e1 * u - e2 * state["u_old"] - f
            z[:-1] += f[1:]
            z *= dt
            z += w * (a1 * r - a2 * r_old)
            if m._v_s != 0.0:
                z[:, -1] += (dt * m._v_s) * m.w
            x = solve.solve_w(z)
            self._var["rhs"] += 1
        else:
            u = state["u_old"]
            g = m.nonstiff_velocity(r)
            g_old = m.nonstiff_velocity(r_old)
            rhs = a1 * r - a2 * r_old + dt * (e1 * g - e2 * g_old + m._apply_tension(lam_hat, e_hat) / w)
            x = solve(rhs)
            self._var["rhs"] += 2
        r_new, mu, it, d_new = m._project(x, e_hat, dt / a0)
        self._var["steps"] += 1
        self._var["newton"] += it
        return {"r": r_new, "lam": lam_hat + mu, "r_old": r, "lam_old": lam, "u_old": u, "d": d_new, "d_old": d}

    def advance(self, state: dict, t_until: float, t_stop: float | None = None, slack: float = 0.0,
                max_steps: int = 256) -> tuple[dict, int]:
        """Accepted steps until ``state["t"] >= t_until - slack`` (at most ``max_steps``, none past
        ``t_stop``): (new state, steps taken).  With the compiled kernel the whole loop (steps,
        estimates, controller, rejections) is one C call (:class:`wavefamily.chain.accel.CAdaptive`);
        else it is :meth:`step` repeated, the reference."""
        n = 0
        while n < max_steps and state["t"] < t_until - slack:
            if self._cad is not None and state["h"] is not None:
                state, k = self._c_advance(state, t_until, t_stop, slack, max_steps - n)
                n += k
                continue
            state = self.step(state, t_stop)
            n += 1
        return state, n

    def can_sample(self, state: dict) -> bool:
        """Whether :meth:`sample` runs compiled from this state (the compiled kernel, past the first step)."""
        return self._cad is not None and state["h"] is not None

    def sample(self, state: dict, i0: int, sample_dt: float, n: int, t_stop: float | None, slack: float,
               snap_last: bool, rows: np.ndarray, out: np.ndarray) -> tuple[dict, int, int]:
        """Compiled (:meth:`can_sample`): steps to each sample time (i0 + j) sample_dt (j < n) in turn and
        the dense output of beads ``rows`` (shape (R,)) there into ``out`` (shape (n, R, d)), as
        ``simulate``'s loop of :meth:`advance` and :meth:`dense` does it, in one C call; ``snap_last``:
        the last sample ends a window (the state's t is set to it).  (new state, steps, samples)."""
        rows64 = np.ascontiguousarray(rows, dtype=np.int64)
        buf = out if out.flags.c_contiguous else np.empty(out.shape)
        assert self._cad is not None, "sample needs the compiled loop (can_sample)"
        new, k, code, dt_fail, done = self._cad.sample(self, state, i0, sample_dt, n, t_stop, slack, snap_last,
                                                       rows64, buf)
        self._c_raise(new, code, dt_fail)
        if buf is not out:
            out[:done] = buf[:done]
        return new, k, done

    def _c_advance(self, state, t_until, t_stop, slack, max_steps):
        new, k, code, dt_fail = self._cad.advance(self, state, t_until, t_stop, slack, max_steps)
        self._c_raise(new, code, dt_fail)
        return new, k

    def _c_raise(self, new, code, dt_fail):
        if code == 2:  # a bead at the wall singularity: numpy's wall force raises its own message
            self.model.motor_wall_force(new["r"], new["d"])
            from wavefamily.chain.model import WallContact

            raise WallContact("a bead reached the wall singularity (compiled step)")  # pragma: no cover
        if code == 3:
            raise StepSizeTooSmall(
                f"the error-controlled SBDF2 step fell to {dt_fail:.3g} < dt_min = {self.dt_min:g} at t = "
                f"{new['t']:.6g} ({self.n_rejected} rejected steps): loosen rtol/atol or lower dt_min")
        if code == 4:
            raise StepSizeTooSmall(
                f"the error-controlled SBDF2 step was rejected at dt_min = {self.dt_min:g} at t = {new['t']:.6g} "
                f"({self.n_rejected} rejected steps): loosen rtol/atol or lower dt_min")

    def step(self, state: dict, t_stop: float | None = None) -> dict:
        """One accepted step (rejected attempts retried inside); it does not pass ``t_stop``."""
        from wavefamily.chain.model import ProjectionFailed

        t, h = state["t"], state["h"]
        if self._cad is not None and h is not None:
            return self._c_advance(state, math.inf, t_stop, 0.0, 1)[0]
        rejected = False
        while True:
            dt = self.dt
            if h is not None:
                dt = min(dt, self.fac_max * h)
            if t_stop is not None:
                left = t_stop - t
                if left <= dt * (1.0 + 1e-9):
                    dt = left
                elif left < 2.0 * dt:
                    dt = 0.5 * left  # two equal steps to the stop, not one tiny one
            if dt < self.dt_min * (1.0 - 1e-12) and (t_stop is None or dt < t_stop - t):
                raise StepSizeTooSmall(
                    f"the error-controlled SBDF2 step fell to {dt:.3g} < dt_min = {self.dt_min:g} at t = {t:.6g} "
                    f"({self.n_rejected} rejected steps): loosen rtol/atol or lower dt_min")
            omega = None if h is None else dt / h
            try:
                if omega is None or abs(omega - 1.0) < 1e-12:
                    new = self._engine(dt).step(state)
                else:
                    new = self._variable_step(state, dt, omega)
            except ProjectionFailed:
                self._reject(dt, 0.25, t)
                rejected = True
                continue
            err = None
            if state["r_older"] is not None and self.n_steps >= 3:  # history free of the Euler start
                key = (dt, h, state["h_old"])
                coef = self._est_coef.get(key)
                if coef is None:  # predictor weights and error factor, constant while the steps are
                    if len(self._est_coef) >= 256:
                        self._est_coef.clear()
                    l0, l1, l2 = lagrange_weights((-h - key[2], -h, 0.0), dt)
                    coef = self._est_coef[key] = (l0, l1, l2, self._milne(*key) / (self.omega0 * dt)
                                                  / math.sqrt(new["r"].size))
                est = new["r"] - coef[2] * state["r"]
                est -= coef[1] * state["r_old"]
                est -= coef[0] * state["r_older"]
                sc = np.abs(new["r"])
                sc *= self.rtol
                sc += self.atol
                est /= sc
                err = coef[3] * math.sqrt(float(np.vdot(est, est)))
                if not math.isfinite(err):
                    err = math.inf
            self.last_err = err
            fac = self.fac_max if err is None else self.safety * (max(err, 1e-10) ** (-0.5))
            if err is not None and err > 1.0:
                self._reject(dt, max(self.fac_min, fac), t)
                rejected = True
                continue
            # accepted: keep the size unless the estimate leaves room for a larger one (hysteresis:
            # a size change costs a variable-coefficient step and excites the parasitic mode, so
            # the size changes up only when fac >= GROW and down only by a rejection)
            fac = 1.0 if (rejected or err is not None and fac < self.GROW) else min(self.fac_max, fac)
            # a step shortened by t_stop does not shrink the controlled size
            base = self.dt if (t_stop is not None and dt < self.dt) else dt
            self.dt = min(self._grid(base * fac), self.dt_max)
            self.n_steps += 1
            self.dt_used[0] = min(self.dt_used[0], dt)
            self.dt_used[1] = max(self.dt_used[1], dt)
            new.update(t=t + dt, h=dt, h_old=h, r_older=state["r_old"])
            return new

    @staticmethod
    def _milne(dt: float, h: float, h_old: float) -> float:
        """|E_B / (E_P - E_B)|: the factor from (r_{n+1} - P) to the BDF2 local error, both errors
        per unit y^(3) (Taylor): the predictor's E_P = dt (dt + h) (dt + h + h_old) / 6 (Lagrange
        remainder), the variable-step BDF2's E_B = (a1 dt^3 - a2 (dt + h)^3) / (6 a0) (the
        residual of y = t^3/6 times dt / a0).  2/11 at constant step."""
        a0, a1, a2, _, _ = sbdf2_coefficients(dt / h)
        cb = (a1 * dt**3 - a2 * (dt + h) ** 3) / (6.0 * a0)
        cp = dt * (dt + h) * (dt + h + h_old) / 6.0
        return abs(cb / (cp - cb))

    def _reject(self, dt: float, fac: float, t: float) -> None:
        self.n_rejected += 1
        if dt <= self.dt_min * (1.0 + 1e-12):
            raise StepSizeTooSmall(
                f"the error-controlled SBDF2 step was rejected at dt_min = {self.dt_min:g} at t = {t:.6g} "
                f"({self.n_rejected} rejected steps): loosen rtol/atol or lower dt_min")
        self.dt = self._grid(dt * fac)

    @staticmethod
    def dense(state: dict, t: float, rows=None) -> np.ndarray:
        """The state's beads (``rows`` of them, default all) at time t within the last step, by the
        quadratic through the last three states (error O(dt^3), the order of the local error)."""
        t1, h = state["t"], state["h"]
        r = state["r"] if rows is None else state["r"][rows]
        if h is None:
            return np.array(r)
        if state["r_older"] is None:
            l0, l1 = lagrange_weights((t1 - h, t1), t)
            r_old = state["r_old"] if rows is None else state["r_old"][rows]
            return l0 * r_old + l1 * r
        # lagrange_weights((t1 - h - h_old, t1 - h, t1), t) written out (called once per sample)
        x0, x1 = t1 - h - state["h_old"], t1 - h
        a, b_, c = t - x0, t - x1, t - t1
        out = (a * b_ / ((t1 - x0) * (t1 - x1))) * r
        out += (a * c / ((x1 - x0) * (x1 - t1))) * (state["r_old"] if rows is None else state["r_old"][rows])
        out += (b_ * c / ((x0 - x1) * (x0 - t1))) * (state["r_older"] if rows is None else state["r_older"][rows])
        return out


INTEGRATORS = {cls.name: cls for cls in (RK4, IMEXEuler, SBDF2)}
