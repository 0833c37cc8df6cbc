"""Starting guesses for the travelling-wave BVP from initial-value solves of the pendulum.

Each guess integrates the spherical pendulum (Eq. sphericalmotion with T = g w_z - |w'|^2,
g = 1) over one closed orbit with ``solve_ivp`` and rescales it to period 1 (Sec. Scale
Invariant Family: xi -> P xi, g -> P^2 g, v -> P v).  They are only guesses -- the BVP
corrects them -- but they are close, so the first solve converges in a few iterations.
The (p, q) guess is also an independent shooting solution used by the tests.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import cumulative_simpson, solve_ivp
from scipy.optimize import brentq

from wavefamily.bvp.problem import WaveFamily

__all__ = ["Guess", "pendulum_rhs", "planar_guess", "planar_closed_form_guess", "helix_guess", "pq_guess",
           "rotation_number"]

_K = np.array([0.0, 0.0, 1.0])
_IVP_RTOL = 1e-11  # guesses and the shooting reference: far below any BVP tolerance used
_IVP_ATOL = 1e-12


@dataclass(frozen=True)
class Guess:
    """A closed orbit rescaled to period 1.

    Attributes
    ----------
    x : numpy.ndarray, shape (m,)
    y : numpy.ndarray, shape (9, m)
        (w, v, q) on the mesh x (q the running integral of w).
    g : float
        g for period 1.
    alpha : float
        <w_z> of the orbit.
    energy_ratio : float
        E/g.
    """

    x: np.ndarray
    y: np.ndarray
    g: float
    alpha: float
    energy_ratio: float


def pendulum_rhs(t, y, g=1.0):
    """Spherical pendulum in Cartesian form, y = (w, v) shape (6,) or (6, m)."""
    w, v = y[:3], y[3:6]
    T = g * w[2] - np.sum(v * v, axis=0)
    dv = T * w
    dv[2] = dv[2] - g
    return np.concatenate([v, dv]) if y.ndim == 1 else np.vstack([v, dv])


def _adapted_mesh(yfun, P, nodes):
    """``nodes`` points on [0, 1] equidistributing the arclength of (xi, w, w'/max|w'|).

    Near the separatrix the orbit crosses the bottom in a thin fast region; a uniform mesh
    would make solve_bvp add thousands of nodes there before Newton even converges.
    Half of the density is uniform so that no interval becomes empty.
    """
    xf = np.linspace(0.0, 1.0, 20 * nodes + 1)
    Y = yfun(P * xf)
    w, v = Y[:3], P * Y[3:6]
    vs = v / max(float(np.max(np.abs(v))), 1e-300)
    d = np.sqrt(np.sum(np.diff(w, axis=1) ** 2 + np.diff(vs, axis=1) ** 2, axis=0))
    dens = d + np.mean(d)
    cum = np.concatenate([[0.0], np.cumsum(dens)])
    x = np.interp(np.linspace(0.0, cum[-1], nodes), cum, xf)
    x[0], x[-1] = 0.0, 1.0
    return x


def _rescale(yfun, P, nodes):
    """Guess on [0, 1] from ``yfun(t)`` -> (6, len(t)), the orbit in natural time t in [0, P]."""
    x = _adapted_mesh(yfun, P, nodes)
    Y = yfun(P * x)
    w = Y[:3]
    v = P * Y[3:6]
    # q = running integral of w: cumulative Simpson on a fine uniform grid (error ~1e-13),
    # so that the guess's alpha is a shooting reference, not only a starting value
    xf = np.linspace(0.0, 1.0, 40 * nodes + 1)
    qf = cumulative_simpson(yfun(P * xf)[:3], x=xf, axis=1, initial=0.0)
    q = np.vstack([np.interp(x, xf, qf[i]) for i in range(3)])
    g = P * P
    alpha = float(q[2, -1])
    E = 0.5 * np.sum(v[:, 0] ** 2) + g * w[2, 0]
    return Guess(x=x, y=np.vstack([w, v, q]), g=g, alpha=alpha, energy_ratio=float(E / g))


def _first_event(y0, tmax, ev, what):
    """Integrate the pendulum from y0 and return (solution, time of the first event t > 0)."""
    sol = solve_ivp(pendulum_rhs, (0.0, tmax), y0, rtol=_IVP_RTOL, atol=_IVP_ATOL, dense_output=True, events=ev)
    times = sol.t_events[0]
    times = times[times > 1e-9]  # an event exactly at the start is the start itself
    if times.size == 0:
        raise RuntimeError(f"no {what} found within t < {tmax}")
    return sol, float(times[0])


def planar_guess(kind: str, energy_ratio: float, nodes: int = 200) -> Guess:
    """Planar orbit in the x-z plane at E/g = ``energy_ratio``, period 1.

    ``kind="librating"`` (-1 < E/g < 1): starts at the turning point theta_max =
    arccos(-E/g), theta decreasing.  ``kind="rotating"`` (E/g > 1): starts at the bottom with
    theta' = sqrt(2 (E/g + 1)).  theta is measured from -k (Eq. pendulum), w_z = -cos theta.
    """
    e = float(energy_ratio)
    if kind == "librating":
        if not -1.0 < e < 1.0:
            raise ValueError(f"librating orbits need -1 < E/g < 1, got {e}")
        th = math.acos(-e)
        y0 = np.array([math.sin(th), 0.0, -math.cos(th), 0.0, 0.0, 0.0])
        # period of the planar pendulum grows like log(1/(1 - e)) near the separatrix
        tmax = 8.0 * (2 * math.pi + math.log(32.0 / max(1.0 - e, 1e-300)))

        def ev(t, y):
            return y[2] * y[3] - y[0] * y[5]  # (w x v)_y = -theta': back at the turning point

        ev.direction = -1.0  # -theta' goes + -> -: theta at its minimum -theta_max (half period)
        ev.terminal = True
    elif kind == "rotating":
        if not e > 1.0:
            raise ValueError(f"rotating orbits need E/g > 1, got {e}")
        y0 = np.array([0.0, 0.0, -1.0, math.sqrt(2.0 * (e + 1.0)), 0.0, 0.0])
        # one turn takes at most ~2 pi + log(32 / (e - 1)) (g = 1); for large e it is ~2 pi / sqrt(2 e),
        # so the log term is clipped at 0 (it went negative above e ~ 1.7e4, a negative time limit)
        tmax = 8.0 * (2 * math.pi + max(0.0, math.log(32.0 / (e - 1.0))))

        def ev(t, y):
            return y[0]  # w_x = sin theta: back through the bottom with theta = 2 pi

        ev.direction = 1.0
        ev.terminal = 2  # solve_ivp counts the start (w_x = 0 rising) as the first occurrence
    else:
        raise ValueError(f"planar kind must be 'librating' or 'rotating', got {kind!r}")
    sol, t_event = _first_event(y0, tmax, ev, f"closed {kind} orbit for E/g = {e}")
    if kind == "librating":
        # theta goes theta_max -> -theta_max (theta' = 0: the event) in half a period.  The
        # second half is the mirror image theta(t + P/2) = -theta(t): integrating it instead
        # would amplify the IVP error by ~1/(1 - E/g) near the unstable top.
        half = t_event
        P = 2.0 * half
        sol = solve_ivp(pendulum_rhs, (0.0, half), y0, rtol=_IVP_RTOL, atol=_IVP_ATOL, dense_output=True)
        mirror = np.array([-1.0, 1.0, 1.0, -1.0, 1.0, 1.0])[:, None]

        def yfun(t):
            t = np.asarray(t, dtype=float)
            second = t > half
            out = sol.sol(np.where(second, t - half, t))
            return np.where(second[None, :], mirror * out, out)
    else:
        # one turn bottom -> bottom; the second half is the time-reversed mirror
        # theta(P - t) = 2 pi - theta(t), again to keep the IVP error off the unstable top
        P = t_event
        half = 0.5 * P
        rev = np.array([-1.0, 1.0, 1.0, 1.0, 1.0, -1.0])[:, None]

        def yfun(t):
            t = np.asarray(t, dtype=float)
            second = t > half
            out = sol.sol(np.where(second, P - t, t))
            return np.where(second[None, :], rev * out, out)
    return _rescale(yfun, P, nodes)


def planar_closed_form_guess(kind: str, energy_ratio: float, nodes: int = 200) -> Guess:
    """Planar orbit at E/g = ``energy_ratio`` from the closed form (Eq. pendulum), period 1.

    The same orbit, phase and mesh as :func:`planar_guess` (librating: from the turning point,
    theta decreasing; rotating: from the bottom, theta' > 0), but evaluated from the Jacobi
    elliptic functions of :class:`wavefamily.pendulum.PlanarOrbit` (AGM from m and 1 - m)
    instead of an IVP.  It costs ~1 ms and holds where the IVP cannot: within 1e-12 of the
    separatrix (the IVP error is amplified ~1/|1 - E/g| through the top) and for E/g up to
    1e300 (the IVP would integrate theta' ~ 1e150).  Only a starting guess: the BVP does not
    use it beyond its first Newton iterate, so the solution stays independent of the closed
    form (the tests compare the two).

    Parameters
    ----------
    kind : {"librating", "rotating"}
    energy_ratio : float
        -1 < E/g < 1 (librating) or 1 < E/g < inf (rotating).
    nodes : int
        Mesh size, equidistributing the arclength of (w, w'/max|w'|) plus a uniform floor.
    """
    from wavefamily.pendulum import planar_orbit

    e = float(energy_ratio)
    if kind == "librating":
        if not -1.0 < e < 1.0:
            raise ValueError(f"librating orbits need -1 < E/g < 1, got {e}")
        shift = 0.25  # the closed form starts at the bottom; the BVP phase is the turning point
    elif kind == "rotating":
        if not (e > 1.0 and math.isfinite(e)):
            raise ValueError(f"rotating orbits need 1 < E/g < inf, got {e}")
        shift = 0.0
    else:
        raise ValueError(f"planar kind must be 'librating' or 'rotating', got {kind!r}")
    # period 1: the period scales like 1/sqrt(g) (Sec. Scale Invariant Family)
    g = planar_orbit(e, 1.0).period ** 2
    orb = planar_orbit(e, g)
    P = orb.period  # 1 to rounding

    def yfun(t):
        s = np.asarray(t, dtype=float) / P + shift
        w = orb.w(s)
        td = orb.theta_dot(s)
        v = np.stack([-td * w[2], np.zeros_like(td), td * w[0]])  # theta' (cos theta, 0, sin theta)
        return np.vstack([w, v])

    x = _adapted_mesh(yfun, 1.0, nodes)
    Y = yfun(x)
    s = x + shift
    q = orb.u_d(s) - orb.u_d(np.array([shift]))
    q[2] += orb.alpha * x
    return Guess(x=x, y=np.vstack([Y, q]), g=float(g), alpha=float(orb.alpha), energy_ratio=e)


def helix_guess(alpha: float, nodes: int = 100) -> Guess:
    """The circular orbit at height w_z = alpha (Sec. Circular Orbits), period 1, exact.

    w = (rho cos 2 pi xi, rho sin 2 pi xi, alpha), rho = sqrt(1 - alpha^2); Eq.
    sphericalmotion gives T = -Omega^2 and g = -Omega^2 alpha with Omega = 2 pi.
    """
    if not -1.0 < alpha < 1.0:
        raise ValueError(f"helices need -1 < alpha < 1, got {alpha}")
    x = np.linspace(0.0, 1.0, nodes)
    om = 2.0 * math.pi
    rho = math.sqrt(1.0 - alpha * alpha)
    c, s = np.cos(om * x), np.sin(om * x)
    w = np.vstack([rho * c, rho * s, np.full_like(x, alpha)])
    v = np.vstack([-om * rho * s, om * rho * c, np.zeros_like(x)])
    q = np.vstack([rho * s / om, rho * (1.0 - c) / om, alpha * x])
    g = -om * om * alpha
    E = 0.5 * om * om * rho * rho + g * alpha
    return Guess(x=x, y=np.vstack([w, v, q]), g=g, alpha=alpha,
                 energy_ratio=float(E / g) if g != 0 else math.inf)


def _apsis_state(theta_a, theta_b):
    """State at the upper apsis theta_a (w_z max) of the orbit whose lower apsis is theta_b."""
    sa, sb = math.sin(theta_a), math.sin(theta_b)
    s2 = 2.0 * (math.cos(theta_a) - math.cos(theta_b)) / (1.0 - sa * sa / (sb * sb))
    return np.array([sa, 0.0, -math.cos(theta_a), 0.0, math.sqrt(s2), 0.0])


def rotation_number(theta_a: float, theta_b: float):
    """Azimuth advance / 2 pi per height oscillation of the spherical pendulum (g = 1).

    The orbit has its upper apsis at polar angle theta_a and its lower one at theta_b
    (angles from -k, 0 < theta_b < theta_a < pi - theta_b).  Returns (rotation number,
    oscillation period, solve_ivp solution).
    """
    y0 = _apsis_state(theta_a, theta_b)

    def ev(t, y):
        return y[5]

    ev.direction = -1.0  # v_z + -> -: the next upper apsis
    ev.terminal = 2  # the start (v_z = 0 falling) counts as the first occurrence
    sol, P = _first_event(y0, 40.0, ev, f"upper apsis for theta_a={theta_a}, theta_b={theta_b}")
    w = sol.sol(P)
    return (math.atan2(w[1], w[0]) % (2.0 * math.pi)) / (2.0 * math.pi), P, sol


def pq_bifurcation_alpha(p: int, q: int) -> float:
    """alpha* < 0 of the helix from which the (p, q) family branches.

    Small oscillations about the circular orbit at polar angle theta0 (from -k) have
    omega_r^2 = Omega^2 (1 + 3 cos^2 theta0); the rotation number Omega / omega_r equals p/q
    at cos^2 theta0 = ((q/p)^2 - 1) / 3, and alpha = w_z = -cos theta0.
    """
    return -math.sqrt(((q / p) ** 2 - 1.0) / 3.0)


def pq_guess(family: WaveFamily, theta_b: float | None = None, nodes: int = 400) -> Guess:
    """A closed (p, q) orbit by shooting, rescaled to period 1 (q height oscillations).

    Parameters
    ----------
    family : WaveFamily
        kind "pq".
    theta_b : float, optional
        Lower apsis (polar angle from -k); the upper apsis theta_a is found by brentq so
        that the rotation number is p/q.  Default: half way between the bottom and the
        bifurcating helix, theta_b = theta0* / 2.
    """
    if family.kind != "pq":
        raise ValueError("pq_guess needs a (p, q) family")
    th0 = math.acos(-pq_bifurcation_alpha(family.p, family.q))
    tb = 0.5 * th0 if theta_b is None else float(theta_b)
    if not 0.0 < tb < th0:
        raise ValueError(f"theta_b must be in (0, theta0*) = (0, {th0:.6f}) for {family.name}, got {tb}")
    target = family.p / family.q

    def f(ta):
        return rotation_number(ta, tb)[0] - target

    lo, hi = tb + 1e-4, math.pi - tb - 1e-3
    ta = brentq(f, lo, hi, xtol=1e-13, rtol=1e-13)
    _, P1, _ = rotation_number(ta, tb)
    y0 = _apsis_state(ta, tb)
    P = family.q * P1
    sol = solve_ivp(pendulum_rhs, (0.0, P), y0, rtol=_IVP_RTOL, atol=_IVP_ATOL, dense_output=True)
    return _rescale(sol.sol, P, nodes)
