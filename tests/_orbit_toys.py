"""Test systems with exactly known Floquet multipliers, shared by the orbit and continuation tests."""

import math

import numpy as np

from wavefamily.orbits.core import ODESystem


def mobius(mu, steps=100):
    """The unit cycle (phase phi = t, T = 2 pi) with a transverse plane q = (u, w) whose frame turns
    by phi / 2: q = R(phi/2) p, p' = diag(mu - 1, -1) p, so the monodromy on q is
    R(pi) diag(e^{2 pi (mu - 1)}, e^{-2 pi}) with multipliers -e^{2 pi (mu - 1)} and -e^{-2 pi}:
    a period doubling at mu = 1.  State shape (4,)."""
    a, b = mu - 1.0, -1.0

    def f(x):
        r2 = x[0] ** 2 + x[1] ** 2
        r = math.sqrt(r2)
        c, s = x[0] / r, x[1] / r
        u, w = x[2], x[3]
        du = -0.5 * w + 0.5 * (a + b) * u + 0.5 * (a - b) * (c * u + s * w)
        dw = 0.5 * u + 0.5 * (a + b) * w + 0.5 * (a - b) * (s * u - c * w)
        return np.array([x[0] * (1 - r2) - x[1], x[1] * (1 - r2) + x[0], du, dw])
    return ODESystem(f, 4, steps=steps)


def transverse(mu, pair=False, steps=100):
    """The unit cycle of x' = x(1 - r^2) - y, y' = y(1 - r^2) + x (T = 2 pi) with a transverse
    direction z' = (mu - r^2) z (``pair`` False: real multiplier exp(2 pi (mu - 1)), through +1 at
    mu = 1, a branch point, the cycle continuing on both sides) or a transverse pair
    (z, w)' = (mu - r^2)(z, w) + 0.3 (-w, z) (``pair`` True: complex multipliers
    exp(2 pi (mu - 1 +- 0.3 i)), a torus bifurcation at mu = 1).  State shape (3,) or (4,)."""
    def f(x):
        r2 = x[0] ** 2 + x[1] ** 2
        out = [x[0] * (1 - r2) - x[1], x[1] * (1 - r2) + x[0], (mu - r2) * x[2]]
        if pair:
            out[2] -= 0.3 * x[3]
            out.append(0.3 * x[2] + (mu - r2) * x[3])
        return np.array(out)
    return ODESystem(f, 4 if pair else 3, steps=steps)
