"""A low-order estimate of R_inf: the tether problem (wavefamily.selection.halfline) discretised
by Chebyshev collocation with a handful of nodes on a short half-line [0, S], closed by the
linear far-field conditions (no growing mode at S).

With n + 1 Chebyshev-Lobatto nodes the six states (theta, kappa, N, Lambda, Ux, Uy) are
polynomials of degree n; the ODE (Eq. R2) is imposed at the n nodes x_1..x_n (6 n equations),
the hinge U = 0, kappa = 0, theta = 0 at x_0 (4) and the three projected far-field conditions at
S (3): 6 (n + 1) + 1 unknowns (with Omega = 1/R).  It is a spectral Galerkin-type reduction of
the selecting end region to 6 (n + 1) + 1 numbers; its error against the converged R_inf
(table in docs/selection.md) says how much of the tether region the selection needs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from wavefamily._validate import integer, real
from wavefamily.errors import SolverError
from wavefamily.filament.rotating import planar_rhs
from wavefamily.selection.halfline import spiral_guess
from wavefamily.selection.linear import circle_state, far_field, reduced_state

__all__ = ["CollocationEstimate", "collocation_estimate"]


@dataclass(frozen=True)
class CollocationEstimate:
    """Result of ``collocation_estimate``.

    Attributes
    ----------
    R : float
        Estimated far-field radius (nan on failure).
    n, S : int, float
        Polynomial degree and half-line length.
    residual : float
        Max |residual| of the collocation equations at the solution.
    nfev : int
        Residual evaluations used.
    ok : bool
    """

    R: float
    n: int
    S: float
    residual: float
    nfev: int
    ok: bool
    x: np.ndarray = None
    y: np.ndarray = None


def _cheb(n):
    """Chebyshev-Lobatto nodes on [0, 1] (increasing) and the differentiation matrix, (n+1,), (n+1, n+1)."""
    j = np.arange(n + 1)
    x = np.cos(np.pi * j / n)  # 1 .. -1
    c = np.where((j == 0) | (j == n), 2.0, 1.0) * (-1.0) ** j
    X = np.tile(x, (n + 1, 1)).T
    dX = X - X.T
    D = np.outer(c, 1 / c) / (dX + np.eye(n + 1))
    D -= np.diag(D.sum(axis=1))
    # map [-1, 1] -> [0, 1] reversed so that nodes increase: t = (1 - x)/2, d/dt = -2 d/dx
    return (1 - x) / 2, -2 * D


def collocation_estimate(n: int = 8, S: float = 6.0, R_guess: float = 2.72, max_nfev: int = 200,
                         raise_on_failure: bool = True, guess=None) -> CollocationEstimate:
    """R from the tether problem on [0, S] collocated at n + 1 Chebyshev nodes.

    Parameters
    ----------
    n : int
        Polynomial degree, 4 <= n <= 64.
    S : float
        Half-line length, in [2, 20].
    R_guess : float
        Start (the crude spiral of halfline.spiral_guess at this radius).
    max_nfev : int
        Budget of residual evaluations of the Levenberg-Marquardt solve.
    raise_on_failure : bool
        Raise SolverError (result attached) when the residual does not vanish (> 1e-8).
    """
    n = integer("n", n, 4, 64)
    S = real("S", S, 2.0, 20.0)
    R_guess = real("R_guess", R_guess, 0.5, 50.0)
    max_nfev = integer("max_nfev", max_nfev, 1, 100_000)
    x, D = _cheb(n)
    if guess is None:
        y0 = spiral_guess(R_guess, S)(x)
    else:  # a previous estimate (any n, same S): its polynomial at the new nodes
        y0 = np.vstack([np.polynomial.chebyshev.Chebyshev.fit(guess.x, row, guess.n)(x) for row in guess.y])
        R_guess = guess.R

    def resid(v):
        y = v[:-1].reshape(6, n + 1)
        om = v[-1]
        ode = (D @ y.T).T - planar_rhs(x, y, om, S)
        R = 1.0 / max(om, 1e-3)
        far = far_field(R).unstable_rows @ (reduced_state(y[:, -1:])[:, 0] - circle_state(R))
        return np.concatenate([ode[:, 1:].ravel(), [y[4, 0], y[5, 0], y[1, 0], y[0, 0]], far])

    v0 = np.concatenate([y0.ravel(), [1.0 / R_guess]])
    with np.errstate(all="ignore"):
        sol = least_squares(resid, v0, method="lm", max_nfev=max_nfev * (v0.size + 1), xtol=1e-14, ftol=1e-14)
    res_max = float(np.max(np.abs(sol.fun)))
    ok = bool(np.isfinite(res_max) and res_max < 1e-8 and sol.x[-1] > 0)
    out = CollocationEstimate(R=1.0 / sol.x[-1] if ok else float("nan"), n=n, S=S, residual=res_max,
                              nfev=int(sol.nfev), ok=ok, x=x, y=sol.x[:-1].reshape(6, n + 1))
    if raise_on_failure and not ok:
        raise SolverError(f"collocation_estimate(n={n}, S={S}): residual {res_max:.2e} did not vanish "
                          f"(raise n or max_nfev, or change S)", out)
    return out
