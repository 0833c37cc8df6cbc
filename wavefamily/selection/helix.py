"""The helical far field (0 <= h < 1) and the tether half-line problem with flow (Eq. R3).

Far from the ends the rotating filament in the flow h is a helix about the rotation axis k.  In
the frame (e_r, e_psi, k) that follows the polar angle psi of U, the force balance
F' = Omega k x U + t - h k and the moment balance m' = F x t of Eq. R3 are satisfied by the
uniform helix with constant frame components exactly when (derivation in docs/selection.md):

    t = (0, -w, h),  w = sqrt(1 - h^2)        (alpha = t_z = h exactly),
    Omega a = w                                (a = helix radius; P' = 2 pi a / w, Eq. Pdimensionless),
    m = (0, -h w^2/a, -w^3/a),  F = (0, 0, -h w^2/a^2).

The rotation-reduced state is X = (r, t_r, t_psi, t_z, m_r, m_psi, m_z, F_r, F_psi, F_z) (10
components; U_z and psi drop out by the symmetries), with the two invariants |t| = 1 and
m . t = 0 of Eq. R3 giving two neutral (zero) spatial eigenvalues.  The far-field Jacobian is
formed numerically from Eq. R3's kernel (central differences); its growing modes give the
far-field conditions of the tether problem, as at h = 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_bvp

from wavefamily._validate import real
from wavefamily.errors import SolverError
from wavefamily.filament.rotating import planar_to_spatial, spatial_rhs
from wavefamily.selection.halfline import HalfLineOptions, HalfLineStatus

__all__ = ["helix_state", "helix_reduced", "helix_far_field", "helix_tether_problem", "HelixTetherResult",
           "helix_tether_branch"]

_REF = np.array([0.37, -0.52, 0.81, 0.13, -0.44, 0.29, 0.66, -0.71, 0.18, 0.55])  # fixed normaliser


def helix_state(omega, h):
    """Reduced far-field state X* (10,) of the helix rotating at Omega in the flow h."""
    omega = real("omega", omega, 0.0, lo_open=True)
    h = real("h", h, 0.0, 1.0, hi_open=True)
    w = math.sqrt(1 - h * h)
    a = w / omega
    return np.array([a, 0.0, -w, h, 0.0, -h * w * w / a, -w**3 / a, 0.0, 0.0, -h * w * w / a**2])


def helix_reduced(y):
    """Reduced state X (10, m) from the spatial state y = (U, t, m, F) (12, m) of Eq. R3."""
    U, t, m, F = y[0:3], y[3:6], y[6:9], y[9:12]
    r = np.hypot(U[0], U[1])
    c, s = U[0] / r, U[1] / r

    def comp(V):
        return [c * V[0] + s * V[1], -s * V[0] + c * V[1], V[2]]

    return np.array([r] + comp(t) + comp(m) + comp(F))


def _lift(X):
    """A spatial state (12,) with psi = 0 whose reduced state is X."""
    return np.array([X[0], 0.0, 0.0, *X[1:10]])


def _reduced_rhs(X, omega, h):
    """dX/dsigma from Eq. R3 (spatial_rhs): lift X to psi = 0 (e_r = x, e_psi = y), take the
    Cartesian derivative V' of each vector and add the frame rotation, psi' = t_psi / r:
    (V_r)' = V'_x + psi' V_psi, (V_psi)' = V'_y - psi' V_r, (V_z)' = V'_z;  r' = t_r."""
    y = _lift(X)
    f = spatial_rhs(0.0, y[:, None], omega, 1.0, h)[:, 0]
    psi_p = X[2] / X[0]
    out = [X[1]]
    for k in range(3):  # t, m, F
        V, dV = X[1 + 3 * k:4 + 3 * k], f[3 + 3 * k:6 + 3 * k]
        out += [dV[0] + psi_p * V[1], dV[1] - psi_p * V[0], dV[2]]
    return np.array(out)


def helix_far_field(omega, h, step=1e-6):
    """Spatial eigenvalues (10,) and the real far-field rows of the growing modes, (n_u, 10),
    of the helix (Omega, h); each complex left eigenvector is normalised by a fixed vector so
    that the rows are smooth in (Omega, h)."""
    X0 = helix_state(omega, h)
    J = np.empty((10, 10))
    for j in range(10):
        e = np.zeros(10)
        e[j] = step
        J[:, j] = (_reduced_rhs(X0 + e, omega, h) - _reduced_rhs(X0 - e, omega, h)) / (2 * step)
    lam, Wt = np.linalg.eig(J.T)
    order = np.lexsort((lam.imag, lam.real))
    lam, Wt = lam[order], Wt[:, order]
    rows = []
    for j in range(10):
        if lam[j].real > 1e-6 and lam[j].imag > -1e-9:
            w = Wt[:, j] / (Wt[:, j] @ _REF)
            rows += [w.real, w.imag] if lam[j].imag > 1e-9 else [w.real]
    return lam, np.array(rows), J


@dataclass(frozen=True)
class HelixTetherResult:
    """The helical tether half-line problem's solution.

    Attributes
    ----------
    h, S : float
        Flow and truncation length.
    omega : float
        The eigenvalue Omega (nan on failure).
    a : float
        Far-field helix radius sqrt(1 - h^2)/Omega.
    Rc : float
        Far-field radius of curvature a/(1 - h^2) (the finite filament's Rc_mid in the limit).
    period : float
        P' = 2 pi/Omega.
    alpha : float
        Far-field t_z: h exactly (the helix of the far field).
    far_deviation : float
        |X(S) - X*| at the end of the half-line.
    n_unstable : int
        Growing far-field modes imposed (5: 7 + 1 + 5 = 13 conditions for 12 states + Omega).
    status : HalfLineStatus
    n_nodes : int
    """

    h: float
    S: float
    omega: float
    a: float
    Rc: float
    period: float
    alpha: float
    far_deviation: float
    n_unstable: int
    status: HalfLineStatus
    n_nodes: int
    _sol: object = field(default=None, repr=False, compare=False)

    @property
    def ok(self) -> bool:
        return self.status is HalfLineStatus.CONVERGED

    def state(self, sigma):
        """Spatial state (U, t, m, F) at sigma in [0, S], shape (m,) -> (12, m)."""
        if self._sol is None:
            raise ValueError(f"no solution stored (status {self.status.name})")
        return self._sol(np.asarray(sigma, dtype=float) / self.S)


def helix_tether_problem(h, S=20.0, *, guess, omega_guess=None, options: HalfLineOptions | None = None,
                         raise_on_failure=True) -> HelixTetherResult:
    """The tether half-line problem of Eq. R3 in the flow h: U(0) = 0, m(0) = 0, |t(0)| = 1,
    t_y(0) = 0 and no growing helical mode at S (5 conditions); Omega is the eigenvalue.

    Parameters
    ----------
    h : float
        Flow, 0 <= h <= 0.95.
    S : float
        Truncation length.
    guess : HalfLineResult (planar, h = 0), HelixTetherResult (a neighbouring h) or callable
        x -> (12, m) on x = sigma/S.
    omega_guess : float, optional
        Start for Omega (default: the guess's).
    options, raise_on_failure : as for tether_problem.
    """
    h = real("h", h, 0.0, 0.95)
    S = real("S", S, 2.0, 500.0)
    options = options or HalfLineOptions()
    if isinstance(guess, HelixTetherResult):
        if not guess.ok:
            raise ValueError(f"guess must be converged, got status {guess.status.name}")
        g0 = guess
        gfn = lambda x: g0.state(np.clip(np.asarray(x) * S, 0.0, g0.S))  # noqa: E731
        omega_guess = omega_guess or g0.omega
    elif hasattr(guess, "problem"):
        res = guess
        gfn = lambda x: planar_to_spatial(res.state(np.clip(np.asarray(x) * S, 0.0, res.S)))  # noqa: E731
        omega_guess = omega_guess or res.omega
    elif callable(guess):
        gfn = guess
        if omega_guess is None:
            raise ValueError("omega_guess is needed with a callable guess")
    else:
        raise ValueError(f"guess must be a HalfLineResult, HelixTetherResult or callable, got {type(guess).__name__}")
    n_u_expected = None

    def fun(x, y, p):
        return spatial_rhs(x, y, p[0], S, h)

    def bc(ya, yb, p):
        nonlocal n_u_expected
        om = max(p[0], 1e-3)
        _, rows, _ = helix_far_field(om, h)
        if n_u_expected is None:
            n_u_expected = rows.shape[0]
        far = rows @ (helix_reduced(yb[:, None])[:, 0] - helix_state(om, h))
        return np.concatenate([[ya[0], ya[1], ya[2], ya[6], ya[7], ya[8], ya[3] ** 2 + ya[4] ** 2 + ya[5] ** 2 - 1.0,
                                ya[4]], far])

    x = np.linspace(0, 1, int(max(60, options.nodes_per_length * S)))
    with np.errstate(all="ignore"):
        sol = solve_bvp(fun, bc, x, gfn(x), p=np.array([omega_guess]), tol=options.tol, bc_tol=options.bc_tol,
                        max_nodes=options.max_nodes)
    ok = sol.status == 0 and np.all(np.isfinite(sol.y)) and sol.p[0] > 0
    status = HalfLineStatus.CONVERGED if ok else (
        HalfLineStatus.MESH_LIMIT if sol.status == 1 else HalfLineStatus.SINGULAR)
    om = float(sol.p[0]) if ok else float("nan")
    dev = float(np.linalg.norm(helix_reduced(sol.y[:, -1:])[:, 0] - helix_state(om, h))) if ok else float("nan")
    if ok and not dev < 0.1:
        status, om = HalfLineStatus.NOT_ON_CIRCLE, float("nan")
    a = math.sqrt(1 - h * h) / om
    res = HelixTetherResult(h=h, S=S, omega=om, a=a, Rc=a / (1 - h * h), period=2 * math.pi / om, alpha=h,
                            far_deviation=dev, n_unstable=int(n_u_expected or 0), status=status,
                            n_nodes=int(sol.x.size), _sol=sol.sol if status is HalfLineStatus.CONVERGED else None)
    if raise_on_failure and not res.ok:
        raise SolverError(f"helix_tether_problem(h={h}, S={S}): {status.message}", res)
    return res


def helix_tether_branch(h_values, S=20.0, *, start=None, options: HalfLineOptions | None = None,
                        budget=None) -> list:
    """The helical tether problem continued in h (each solve from the previous one), starting
    from the planar tether solution (``start``, default tether_problem(S)).  Stops at the first
    failure (kept last) or when the budget (one unit per solve; default 100 solves, 1800 s) is
    spent.  Returns a list of HelixTetherResult."""
    from wavefamily._validate import Budget, BudgetExceeded
    from wavefamily.selection.halfline import tether_problem

    budget = budget or Budget(max_units=100, max_seconds=1800.0, unit="helical half-line solves")
    budget.start()
    prev = start if start is not None else tether_problem(S, options=options)
    out = []
    for h in h_values:
        try:
            budget.tick(note=f"h = {h}")
        except BudgetExceeded:
            break
        r = helix_tether_problem(float(h), S, guess=prev, options=options, raise_on_failure=False)
        out.append(r)
        if not r.ok:
            break
        prev = r
    return out
