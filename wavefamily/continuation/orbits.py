"""Periodic orbits as a problem kind of the continuation core (:mod:`wavefamily.continuation.core`).

F(x, T, lam) = phi^T_lam(x) - x = 0 for a flow map phi of a :class:`wavefamily.orbits.FlowSystem`
family ``lam -> system`` (kind PERIODIC: time-periodic orbits, e.g. the chain in the wall scene).

Corrector (pseudo-arclength): Newton-Krylov on the bordered system in z = (x, T, lam), n + 2
equations,

    phi^T_lam(x) - x = 0,                  (n)   the shooting equations
    <f(x_b), x - x_b> = 0,                  (1)   phase condition (x_b: the base point)
    <X - X_b, tau>_W - ds = 0,              (1)   arclength row, X = (x, T, lam)

with the Jacobian applied matrix-free (J v by a forward difference of the flow map, the T and lam
columns by forward differences), restarted GMRES on a ``LinearOperator`` and a backtracking line
search -- the same ingredients as :func:`wavefamily.orbits.shoot`, which is the corrector at
fixed lam.  Arclength norm: |dX|_W^2 = state_weight |dx|^2 / n + period_weight dT^2 + dlam^2.

Multipliers (:func:`orbit_multipliers`): by default the eigenvalues of the monodromy M itself
(``trivial="undeflated"``: Arnoldi, or dense columns, for k + 1 eigenvalues); the trivial one is the
eigenvalue nearest 1 and ``trivial_error`` = |mu_trivial - 1| is that eigenvalue's distance, the
discretisation check that ``shoot`` makes (a status ``trivial_multiplier_off`` above ``trivial_tol``).
``trivial="rayleigh"`` is the former measure: Arnoldi on the deflated operator v -> P M P v,
P = I - f f^T / |f|^2, f = f(x), and the Rayleigh quotient |<f, M f> / |f|^2 - 1|, which is not the
eigenvalue (f is the vector field, not the discrete map's invariant-curve tangent: it carries the step's
O(dt^2) misalignment, 1e-5 .. 3e-5 on the 128-link flat wave, and picks up the critical eigenvector near a
fold, up to 1e-3) -- so that status would call resolved orbits unresolved.

Test functions, for each class c of non-trivial multipliers:

* ``mu_plus`` (a real multiplier through +1): g = (-1)^(N+) * min |mu - 1| over the non-trivial
  multipliers that are real positive or complex, N+ = number of real multipliers > 1.  It is
  continuous when a complex pair meets the real axis and splits into two real ones (N+ is unchanged
  there, or changes by 2 if they meet outside the unit circle) and changes sign exactly when a real
  multiplier crosses +1.  (The former g = (-1)^N min |log |mu|| over the real positive multipliers
  alone is nan while that class is empty, so a pair that became real between two points with one of
  them already outside -- the 64-link wall branch near h = 0.03 -- gave no sign change; see
  :func:`test_values`.)
* ``mu_minus`` (through -1): the same with |mu + 1|, real negative or complex, N- real < -1;
* ``mu_complex`` (a pair through the unit circle): g = (-1)^(Nc) * min_{mu complex} |log |mu||,
  Nc = number of complex multipliers outside (nan while no complex multiplier exists).

Labels:
``mu_plus`` -> ``"branch_point"`` (a real multiplier through +1 without a turning point; at a
fold the fold detector reports it), ``mu_minus`` -> ``"period_doubling"``, ``mu_complex`` ->
``"torus"``.  Each is located by the core to ``bifurcation_tol`` (default 1e-5) in lam.

Branch switching: :func:`switch_branch` starts the new branch at a located branch point along
the critical eigenvector (the monodromy's eigenvector for the multiplier nearest +1).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.sparse.linalg import LinearOperator, eigs, gmres

from wavefamily import _validate as V
from wavefamily.continuation import core
from wavefamily.continuation.branch import Branch
from wavefamily.continuation.options import ContinuationOptions
from wavefamily.orbits.core import (FlowFailed, OrbitKind, OrbitOptions, OrbitStatus, PeriodicOrbit, Stability,
                                    checked_flow, monodromy_operator, shoot)

__all__ = ["OrbitPoint", "OrbitKindProblem", "continue_orbit_branch", "switch_branch", "orbit_multipliers"]

_LABELS = {"mu_plus": "branch_point", "mu_minus": "period_doubling", "mu_complex": "torus"}


@dataclass
class OrbitPoint:
    """One converged orbit of the branch (internal to the kind, exposed in ``Branch.solutions``).

    x : (n,) state on the orbit; T : period; lam : parameter; niter : Newton iterations;
    residual : |phi^T(x) - x| / |x|; multipliers : (k,) non-trivial multipliers (trivial one
    removed), by decreasing modulus; trivial_error : |mu_trivial - 1| (:func:`orbit_multipliers`); vectors : (n, k)
    their eigenvectors or None; orbit : the PeriodicOrbit of the point.

    The multipliers (and ``orbit``) of a corrector solve are computed when the core first needs
    them (an accepted point's record and test functions, a bifurcation location), not for the
    solves of a fold location, where only lam is used: until then ``multipliers`` is None.
    """

    x: np.ndarray
    T: float
    lam: float
    niter: int
    residual: float
    multipliers: np.ndarray
    trivial_error: float
    vectors: np.ndarray | None
    flow_maps: int
    orbit: PeriodicOrbit | None = None


def orbit_multipliers(system, x, T, options: OrbitOptions, *, vectors: bool = False, flow=None,
                      trivial: str = "undeflated"):
    """The non-trivial Floquet multipliers, by decreasing modulus, and the trivial multiplier's error.

    Returns (mu (k,), trivial_error, V (n, k) or None): k = min(n_multipliers, n - 1).

    trivial : "undeflated" (default): the leading k + 1 eigenvalues of the monodromy M (n central-
        difference columns for n <= dense_max, else Arnoldi); the trivial multiplier is the one nearest
        1, trivial_error = |mu_trivial - 1| (the eigenvalue, as ``shoot`` checks it), mu the others.
        "rayleigh": Arnoldi on the deflated v -> P M P v (P = I - f f^T / |f|^2) and trivial_error =
        |<f, M f> / |f|^2 - 1| (the module docstring says why that is not the eigenvalue).
    flow : the flow map to use (e.g. one that ticks a budget; default ``system.flow``).
    """
    trivial = V.choice("trivial", trivial, ("undeflated", "rayleigh"))
    op = monodromy_operator(system, x, T, None, options, flow=flow)
    n = system.n
    k = max(1, min(options.n_multipliers, n - 1))
    if trivial == "undeflated":
        kk = min(k + 1, n)
        if n <= max(options.dense_max, kk + 2):
            M = np.column_stack([op.matvec(e) for e in np.eye(n)])
            mu, W = np.linalg.eig(M) if vectors else (np.linalg.eigvals(M), None)
        else:
            res = eigs(op, k=kk, which="LM", tol=1e-10, ncv=min(n - 1, max(2 * kk + 1, 20)), maxiter=200,
                       return_eigenvectors=vectors)
            mu, W = (res if vectors else (res, None))
        mu = np.asarray(mu, dtype=complex)
        j = int(np.argmin(np.abs(mu - 1.0)))
        triv_err = float(abs(mu[j] - 1.0))
        keep = np.array([i for i in range(mu.size) if i != j], dtype=int)
        mu = mu[keep]
        W = None if W is None else np.asarray(W)[:, keep]
        order = np.argsort(-np.abs(mu), kind="stable")[:k]
        return mu[order], triv_err, (None if W is None else W[:, order])
    f = system.vector_field(x)
    fn = f / max(np.linalg.norm(f), 1e-300)
    Mf = op.matvec(fn)
    triv_err = abs(float(fn @ Mf) - 1.0)

    def P(v):
        return v - fn * (fn @ v)

    if n <= max(options.dense_max, k + 2):
        M = np.column_stack([op.matvec(e) for e in np.eye(n)])
        Pm = np.eye(n) - np.outer(fn, fn)
        A = Pm @ M @ Pm
        if vectors:
            mu, W = np.linalg.eig(A)
        else:
            mu, W = np.linalg.eigvals(A), None
        # drop the deflated direction (eigenvalue ~0 with eigenvector ~f)
        if W is not None:
            drop = int(np.argmax(np.abs(fn @ W)))
        else:
            drop = int(np.argmin(np.abs(mu)))
        keep = np.array([i for i in range(n) if i != drop], dtype=int)
        mu = mu[keep]
        W = W[:, keep] if W is not None else None
    else:
        A = LinearOperator((n, n), matvec=lambda v: P(op.matvec(P(np.asarray(v).ravel()))), dtype=float)
        res = eigs(A, k=k, which="LM", tol=1e-10, ncv=min(n - 1, max(2 * k + 1, 20)), maxiter=200,
                   return_eigenvectors=vectors)
        mu, W = (res if vectors else (res, None))
    order = np.argsort(-np.abs(mu), kind="stable")[:k]
    mu = np.asarray(mu, dtype=complex)[order]
    W = None if W is None else np.asarray(W)[:, order]
    return mu, triv_err, W


def _classes(mu, imag_tol=1e-6):
    mu = np.asarray(mu, dtype=complex)
    real_ = np.abs(mu.imag) <= imag_tol * np.maximum(1.0, np.abs(mu))
    return {"mu_plus": mu[real_ & (mu.real > 0)], "mu_minus": mu[real_ & (mu.real < 0)],
            "mu_complex": mu[~real_ & (mu.imag > 0)]}


def test_values(mu) -> dict:
    """The three signed test functions of the module docstring, from the non-trivial multipliers
    ``mu`` (complex, shape (k,)); nan where a class's candidate set is empty."""
    mu = np.asarray(mu, dtype=complex)
    cl = _classes(mu)
    out = {}
    for name, sign in (("mu_plus", 1.0), ("mu_minus", -1.0)):
        real_c = cl[name]
        cand = np.concatenate([real_c, cl["mu_complex"]])  # the complex class: one of each pair
        if cand.size == 0:
            out[name] = math.nan
            continue
        n_out = int(np.sum(sign * real_c.real > 1.0))
        out[name] = float((-1) ** n_out * np.min(np.abs(cand - sign)))
    m = cl["mu_complex"]
    if m.size == 0:
        out["mu_complex"] = math.nan
    else:
        with np.errstate(divide="ignore"):
            lg = np.log(np.abs(m))
        out["mu_complex"] = float((-1) ** int(np.sum(lg > 0)) * np.min(np.abs(lg)))
    return out


class OrbitKindProblem:
    """The periodic-orbit problem kind of the continuation core (module docstring).

    Parameters
    ----------
    family : callable lam -> FlowSystem
        Same state size for every lam; kind PERIODIC.
    options : OrbitOptions
        Tolerances of every shooting solve (``tol`` is the residual |phi^T(x) - x| / |x|),
        multipliers (``n_multipliers``, ``dense_max``), the finite-difference step.
    state_weight, period_weight : float
        Arclength weights (module docstring).
    name : str
    memo : :class:`wavefamily.store.Memo` or None
        Every corrector solve and every multiplier computation is stored, keyed by its inputs
        (digests of the arrays, with ``memo_key``): a killed continuation rerun with the same memo
        replays the stored solves (the core's path is a deterministic function of them) and loses at
        most the solve in progress.
    memo_key : dict
        Added to every memo key (e.g. the family's inputs: links, steps, end drag).
    trivial : "undeflated" (default) | "rayleigh"
        How the trivial multiplier is measured (:func:`orbit_multipliers`): the status of every
        point (``converged`` or ``trivial_multiplier_off``) is |mu_trivial - 1| <= ``trivial_tol``.
    """

    def __init__(self, family, options: OrbitOptions | None = None, *, state_weight: float = 1.0,
                 period_weight: float = 1.0, name: str = "periodic orbits", max_newton: int | None = None,
                 memo=None, memo_key: dict | None = None, trivial: str = "undeflated"):
        if not callable(family):
            raise V.ValidationError("family", family, "a callable lam -> FlowSystem")
        self.family = family
        self.opts = options if options is not None else OrbitOptions()
        if not isinstance(self.opts, OrbitOptions):
            raise V.ValidationError("options", self.opts, "an OrbitOptions")
        self.wx = V.real("state_weight", state_weight, 0.0)
        self.wT = V.real("period_weight", period_weight, 0.0)
        self.max_newton = self.opts.max_newton if max_newton is None else V.integer("max_newton", max_newton, 1, 1000)
        self.name = name
        self.budget: V.Budget | None = None
        self.lam_scale = 1.0
        self._systems: dict = {}
        self.flow_maps = 0
        self.memo, self.memo_key = memo, dict(memo_key or {})
        self.trivial = V.choice("trivial", trivial, ("undeflated", "rayleigh"))

    # -- helpers -------------------------------------------------------------------------
    def system(self, lam):
        lam = float(lam)
        sys_ = self._systems.get(lam)
        if sys_ is None:
            if len(self._systems) > 64:
                self._systems.clear()
            sys_ = self._systems[lam] = self.family(lam)
        return sys_

    def _flow(self, lam, x, T):
        if self.budget is not None:
            self.budget.tick(1)
        self.flow_maps += 1
        return checked_flow(self.system(lam), x, T)

    def _W(self, n):
        return np.concatenate([np.full(n, self.wx / n), [self.wT, 1.0]])

    @staticmethod
    def X(pt):
        return np.concatenate([pt.x, [pt.T, pt.lam]])

    def _finish(self, x, T, lam, niter, res, maps0, multipliers: bool = True):
        pt = OrbitPoint(x=x, T=T, lam=lam, niter=niter, residual=res, multipliers=None, trivial_error=math.nan,
                        vectors=None, flow_maps=self.flow_maps - maps0, orbit=None)
        return self.complete(pt) if multipliers else pt

    def complete(self, pt: OrbitPoint) -> OrbitPoint:
        """Fill in the point's multipliers, eigenvectors and PeriodicOrbit (once; memoised on
        ``memo`` when the kind has one)."""
        if pt.multipliers is not None:
            return pt
        lam, x, T = pt.lam, pt.x, pt.T
        system = self.system(lam)
        maps0 = self.flow_maps

        def compute():
            mu_, terr_, W_ = orbit_multipliers(system, x, T, self.opts, vectors=True,
                                               flow=lambda y, t: self._flow(lam, y, t), trivial=self.trivial)
            return mu_, terr_, W_

        if self.memo is not None:
            def fn():
                mu_, terr_, W_ = compute()
                return {"mu": [[float(m.real), float(m.imag)] for m in mu_], "trivial_error": float(terr_),
                        "W_re": np.real(W_).tolist(), "W_im": np.imag(W_).tolist(), "flow_maps": self.flow_maps - maps0}
            rec = self.memo({"what": "multipliers", "trivial": self.trivial, "lam": float(lam), "T": float(T), "x": _digest(x),
                             **self.memo_key}, fn)
            mu = np.array([complex(a, b) for a, b in rec["mu"]], dtype=complex)
            terr = float(rec["trivial_error"])
            W = np.asarray(rec["W_re"], dtype=float) + 1j * np.asarray(rec["W_im"], dtype=float)
        else:
            mu, terr, W = compute()
        max_nt = float(np.max(np.abs(mu))) if mu.size else 0.0
        tol = self.opts.stability_tol
        stab = (Stability.STABLE if max_nt < 1 - tol else Stability.UNSTABLE if max_nt > 1 + tol
                else Stability.CRITICAL)
        status = OrbitStatus.CONVERGED if terr <= self.opts.trivial_tol else OrbitStatus.TRIVIAL_MULTIPLIER
        pt.orbit = PeriodicOrbit(
            state=system.physical(x), vector=x, kind=OrbitKind.PERIODIC, period=T, rotation_rate=None,
            rotation_period=None, multipliers=mu, trivial_multipliers=np.array([1.0 + 0j]), trivial_error=terr,
            stability=stab, max_nontrivial=max_nt, residual=pt.residual, newton_iterations=pt.niter,
            krylov_iterations=0, flow_maps=pt.flow_maps + self.flow_maps - maps0, residual_history=(pt.residual,),
            status=status, seconds=0.0, steps=getattr(system, "steps", None),
            info={"T_shoot": T, "theta": None, "nontrivial": mu, "lam": lam})
        pt.multipliers, pt.trivial_error, pt.vectors = mu, terr, W
        pt.flow_maps += self.flow_maps - maps0
        return pt

    def point_from_orbit(self, orbit: PeriodicOrbit, lam: float) -> OrbitPoint:
        """A converged :class:`PeriodicOrbit` of ``family(lam)`` as a point of the branch."""
        if not isinstance(orbit, PeriodicOrbit) or orbit.kind is not OrbitKind.PERIODIC:
            raise V.ValidationError("orbit", orbit, "a PeriodicOrbit of kind PERIODIC")
        if not (orbit.ok or orbit.status is OrbitStatus.TRIVIAL_MULTIPLIER):
            raise V.ValidationError("orbit", orbit.status.code, "a converged PeriodicOrbit")
        return self._finish(np.array(orbit.vector, dtype=float), float(orbit.info["T_shoot"]), float(lam),
                            orbit.newton_iterations, float(orbit.residual), self.flow_maps)

    # -- the protocol ------------------------------------------------------------------
    def lam(self, pt):
        return pt.lam

    def distance(self, a, b):
        d = self.X(a) - self.X(b)
        return float(np.sqrt(np.sum(self._W(a.x.size) * d * d)))

    def distance_to_guess(self, pt, guess):
        d = self.X(pt) - guess
        return float(np.sqrt(np.sum(self._W(pt.x.size) * d * d)))

    def solve_at(self, lam, guess):
        """Fixed lam: :func:`wavefamily.orbits.shoot` (its own budget of flow maps); stored on the
        memo like the corrector solves."""
        if self.memo is None:
            return self._solve_at(lam, guess)
        guess = np.asarray(guess, dtype=float)

        def fn():
            pt = self._solve_at(lam, guess)
            if pt is None:
                return {"ok": False}
            return {"ok": True, "x": pt.x.tolist(), "T": pt.T, "lam": pt.lam, "niter": pt.niter,
                    "residual": pt.residual, "flow_maps": pt.flow_maps}
        if self.budget is not None:
            self.budget.tick(0)
        rec = self.memo({"what": "solve_at", "lam": float(lam), "guess": _digest(guess), "n": guess.size - 2,
                         **self.memo_key}, fn)
        if not rec["ok"]:
            return None
        return OrbitPoint(x=np.asarray(rec["x"], dtype=float), T=float(rec["T"]), lam=float(rec["lam"]),
                          niter=int(rec["niter"]), residual=float(rec["residual"]), multipliers=None,
                          trivial_error=math.nan, vectors=None, flow_maps=int(rec["flow_maps"]))

    def _solve_at(self, lam, guess):
        n = guess.size - 2
        x, T = guess[:n], float(guess[n])
        opts = replace_n(self.opts, 0)
        b = self.budget
        if b is not None:
            b.tick(0)
            if b.max_seconds is not None:  # shoot has its own budget: give it the time that is left
                from dataclasses import replace

                left = max(b.max_seconds - b.elapsed, 1e-3)
                opts = replace(opts, max_seconds=left if opts.max_seconds is None else min(left, opts.max_seconds))
        o = shoot(self.system(lam), x, T, kind=OrbitKind.PERIODIC, options=opts, raise_on_failure=False)
        self.flow_maps += o.flow_maps
        if o.status is OrbitStatus.BUDGET and b is not None:
            b.tick(0)  # raises BudgetExceeded if the wall time is spent (else: shoot's own cap)
        if o.status is not OrbitStatus.CONVERGED:
            return None
        return self._finish(np.array(o.vector), float(o.info["T_shoot"]), float(lam), o.newton_iterations,
                            float(o.residual), self.flow_maps - o.flow_maps)

    def guess_of(self, pt, lam):
        return np.concatenate([pt.x, [pt.T, lam]])

    def predict(self, base, t0, t1, dt, ds):
        return self.X(base) + ds * (self.X(t1) - self.X(t0)) / dt

    def blend(self, a, b, f):
        return (1 - f) * self.X(a) + f * self.X(b)

    def correct(self, base, t0, t1, dt, ds, guess):
        tau = (self.X(t1) - self.X(t0)) / dt
        return self.correct_tangent(base, tau, ds, guess)

    def correct_tangent(self, base, tau, ds, guess):
        """Newton-Krylov on the bordered system (module docstring) from ``guess`` = X, shape (n + 2,);
        the point without its multipliers (:meth:`complete`), or None."""
        if self.memo is None:
            return self._correct_tangent(base, tau, ds, guess)
        n = base.x.size

        def fn():
            pt = self._correct_tangent(base, tau, ds, guess)
            if pt is None:
                return {"ok": False}
            return {"ok": True, "x": pt.x.tolist(), "T": pt.T, "lam": pt.lam, "niter": pt.niter,
                    "residual": pt.residual, "flow_maps": pt.flow_maps}
        key = {"what": "correct", "base": _digest(self.X(base)), "tau": _digest(tau), "ds": float(ds),
               "guess": _digest(guess), "n": n, **self.memo_key}
        if self.budget is not None:
            self.budget.tick(0)
        rec = self.memo(key, fn)
        if not rec["ok"]:
            return None
        return OrbitPoint(x=np.asarray(rec["x"], dtype=float), T=float(rec["T"]), lam=float(rec["lam"]),
                          niter=int(rec["niter"]), residual=float(rec["residual"]), multipliers=None,
                          trivial_error=math.nan, vectors=None, flow_maps=int(rec["flow_maps"]))

    def _correct_tangent(self, base, tau, ds, guess):
        o = self.opts
        n = base.x.size
        Wt = self._W(n) * tau
        Xb = self.X(base)
        fb = self.system(base.lam).vector_field(base.x)
        fb = fb / max(np.linalg.norm(fb), 1e-300)
        z = np.array(guess, dtype=float)
        maps0 = self.flow_maps

        def resid(z, Gz=None):
            x, T, lam = z[:n], z[n], z[n + 1]
            if T <= 0:
                raise FlowFailed("non-positive period")
            G = self._flow(lam, x, T) if Gz is None else Gz
            r = np.concatenate([G - x, [fb @ (x - base.x), Wt @ (z - Xb) - ds]])
            return r, G

        def size(r, x):
            return float(np.linalg.norm(r[:n]) / max(np.linalg.norm(x), 1e-300)) + abs(r[n]) + abs(r[n + 1])

        try:
            r, G = resid(z)
            err = size(r, z[:n])
            it = 0
            while err > o.tol:
                if it >= self.max_newton:
                    return None
                it += 1
                x, T, lam = z[:n], z[n], z[n + 1]
                dT = 1e-6 * T
                cT = (self._flow(lam, x, T + dT) - G) / dT
                dl = 1e-6 * max(1.0, abs(lam))
                cl = (self._flow(lam + dl, x, T) - G) / dl
                eps = o.fd_eps * max(1.0, float(np.linalg.norm(x)))

                def mv(v, x=x, T=T, lam=lam, G=G, cT=cT, cl=cl, eps=eps):
                    v = np.asarray(v, dtype=float).ravel()
                    dx = v[:n]
                    nv = np.linalg.norm(dx)
                    out = np.empty(n + 2)
                    out[:n] = ((self._flow(lam, x + (eps / nv) * dx, T) - G) / (eps / nv) - dx) if nv > 0 else 0.0
                    out[:n] += cT * v[n] + cl * v[n + 1]
                    out[n] = fb @ dx
                    out[n + 1] = Wt @ v
                    return out

                A = LinearOperator((n + 2, n + 2), matvec=mv, dtype=float)
                dz, _ = gmres(A, -r, rtol=o.krylov_rtol, atol=0.0, restart=min(o.krylov_max, n + 2), maxiter=1)
                if not np.all(np.isfinite(dz)):
                    return None
                scale = 1.0
                if abs(dz[n]) > o.max_step_T * T:
                    scale = o.max_step_T * T / abs(dz[n])
                for _ in range(8):
                    zn = z + scale * dz
                    try:
                        rn, Gn = resid(zn)
                    except FlowFailed:
                        scale *= 0.5
                        continue
                    errn = size(rn, zn[:n])
                    if errn < (1.0 - 1e-4 * scale) * err:
                        break
                    scale *= 0.5
                else:
                    return None
                z, r, G, err = zn, rn, Gn, errn
        except FlowFailed:
            return None
        res = float(np.linalg.norm(r[:n]) / max(np.linalg.norm(z[:n]), 1e-300))
        return self._finish(z[:n].copy(), float(z[n]), float(z[n + 1]), it, res, maps0, multipliers=False)

    def niter(self, pt):
        return pt.niter

    def record(self, pt):
        mu = self.complete(pt).multipliers
        return {"nodes": pt.x.size, "rms": pt.residual, "bc_res": pt.trivial_error, "p": np.array([pt.lam, pt.T]),
                "data": {"period": pt.T, "max_multiplier": float(np.max(np.abs(mu))) if mu.size else 0.0,
                         "trivial_error": pt.trivial_error},
                "solution": pt, "remeshed": False}

    def test_functions(self, pt):
        return test_values(self.complete(pt).multipliers)

    def classify(self, name, near_fold):
        if name == "mu_plus" and near_fold:
            return None  # the real multiplier through +1 of a fold: reported by the fold detector
        return _LABELS[name]

    def label(self, pt):
        mu = self.complete(pt).multipliers
        return f"lam = {pt.lam:.8g}, T = {pt.T:.8g}, |mu|max = {np.max(np.abs(mu)) if mu.size else 0.0:.6g}"


def _digest(a) -> str:
    """sha256 of an array's float64 bytes (a memo key part: equal inputs give equal digests)."""
    import hashlib

    return hashlib.sha256(np.ascontiguousarray(np.asarray(a, dtype=float)).tobytes()).hexdigest()[:32]


def replace_n(opts: OrbitOptions, n_multipliers: int) -> OrbitOptions:
    from dataclasses import replace

    return replace(opts, n_multipliers=n_multipliers)


def _options(options, tol):
    o = options if options is not None else ContinuationOptions(ds=0.05, ds_max=0.2, max_steps=200,
                                                                  bvp_tol=tol, easy_iterations=3, hard_iterations=6)
    if not isinstance(o, ContinuationOptions):
        raise V.ValidationError("options", o, "a ContinuationOptions")
    return o


def continue_orbit_branch(family, orbit0: PeriodicOrbit, lam0: float, lam_min: float, lam_max: float, *,
                          direction: int = 1, orbit_options: OrbitOptions | None = None,
                          options: ContinuationOptions | None = None, state_weight: float = 1.0,
                          period_weight: float = 1.0, orbit1: PeriodicOrbit | None = None,
                          lam1: float | None = None, memo=None, memo_key: dict | None = None) -> Branch:
    """Pseudo-arclength continuation of a periodic orbit in lam (through folds), multipliers monitored.

    Parameters
    ----------
    family : callable lam -> FlowSystem
    orbit0 : PeriodicOrbit
        A converged orbit (kind PERIODIC) of ``family(lam0)``.
    lam0 : float
    lam_min, lam_max : float
        The branch ends (landing exactly) where it leaves [lam_min, lam_max].
    direction : +1 or -1
        Initial direction of lam.
    orbit_options : OrbitOptions
    options : ContinuationOptions
        Step control (``ds`` in the arclength of the module docstring), ``fold_tol``,
        ``bifurcation_tol`` (default 1e-5 in lam), ``max_seconds``, ``progress``,
        ``raise_on_failure``; ``bvp_tol`` is not used by this kind (the tolerance is
        ``orbit_options.tol``).
    state_weight, period_weight : float
    orbit1, lam1 : PeriodicOrbit, float, optional
        A second converged orbit of the same branch at lam1 (same steps M; e.g. one natural step
        from ``orbit0``): the core starts from the two points (the first secant is orbit0 ->
        orbit1, ``direction`` is then not used) instead of a tiny natural step from ``orbit0``.
    memo, memo_key : a :class:`wavefamily.store.Memo` and its extra key (see
        :class:`OrbitKindProblem`): a killed continuation rerun with the same memo replays the
        stored solves.

    Returns
    -------
    Branch
        ``lam``; ``p[:, 0]`` = lam, ``p[:, 1]`` = T; ``solutions``: :class:`OrbitPoint` (with
        ``.orbit``, a PeriodicOrbit); ``special_points``: folds and bifurcations;
        ``max_rms_residual``: the shooting residual; ``max_bc_residual``: the trivial
        multiplier's error; ``data``: period, max_multiplier, trivial_error.
    """
    oo = orbit_options if orbit_options is not None else OrbitOptions()
    opts = _options(options, oo.tol)
    kind = OrbitKindProblem(family, oo, state_weight=state_weight, period_weight=period_weight, memo=memo,
                            memo_key=memo_key)
    lam0 = V.real("lam0", lam0)
    p0 = kind.point_from_orbit(orbit0, lam0)
    if orbit1 is not None:
        lam1 = V.real("lam1", lam1)
        if lam1 == lam0:
            raise V.ValidationError("lam1", lam1, "a parameter different from lam0")
        p1 = kind.point_from_orbit(orbit1, lam1)
        if p1.x.size != p0.x.size:
            raise V.ValidationError("orbit1", p1.x.size, f"an orbit of the same state size as orbit0 ({p0.x.size})")
        return core.run(kind, lam_min, lam_max, opts, start_points=(p0, p1))
    return core.run(kind, lam_min, lam_max, opts, guess=kind.X(p0), lam0=lam0, direction=direction)


def switch_branch(branch: Branch, special, lam_min: float, lam_max: float, *, ds: float | None = None,
                  sign: int = 1, family=None, orbit_options: OrbitOptions | None = None,
                  options: ContinuationOptions | None = None, state_weight: float = 1.0,
                  period_weight: float = 1.0) -> Branch:
    """Continue the new branch born at a located ``branch_point`` of ``branch``.

    The first point is the corrector from the branch point along the critical eigenvector v
    (the monodromy's eigenvector for the multiplier nearest +1; tangent tau = (v, 0, 0) scaled
    to unit W-norm, step ``sign * ds``); the core then continues from the two points.
    ``family`` (and the weights) must be those of ``branch``'s run.
    """
    if special.kind != "branch_point" or special.solution is None:
        raise V.ValidationError("special", special.kind, "a located branch_point of the branch")
    if family is None:
        raise V.ValidationError("family", family, "the family of the branch (lam -> FlowSystem)")
    oo = orbit_options if orbit_options is not None else OrbitOptions()
    opts = _options(options, oo.tol)
    ds = opts.ds if ds is None else V.real("ds", ds, 0.0, lo_open=True)
    if sign not in (1, -1):
        raise V.ValidationError("sign", sign, "+1 or -1")
    kind = OrbitKindProblem(family, oo, state_weight=state_weight, period_weight=period_weight)
    bp = special.solution
    mu, _, W = orbit_multipliers(kind.system(bp.lam), bp.x, bp.T, oo, vectors=True)
    j = int(np.argmin(np.abs(mu - 1.0)))
    v = np.real(W[:, j])
    n = v.size
    tau = np.concatenate([v, [0.0, 0.0]])
    tau /= math.sqrt(float(np.sum(kind._W(n) * tau * tau)))
    tau *= sign
    budget = V.Budget(max_units=None, max_seconds=opts.max_seconds, unit="corrector evaluations").start()
    kind.budget = budget
    try:
        bp = kind._finish(bp.x, bp.T, bp.lam, bp.niter, bp.residual, kind.flow_maps)
        first = kind.correct_tangent(bp, tau, ds, kind.X(bp) + ds * tau)
    finally:
        kind.budget = None
    return core.run(kind, lam_min, lam_max, opts, start_points=(bp, first))
