"""Measurements on the chain, built only when a scene names them.

Each observable is a small object with ``sample(r, t)`` (called every ``sample_dt``), and
``window(span)`` -> dict of window statistics over the samples with t in ``span`` (the whole
periods found by ``period``, so that a window holding a fraction of a period biases nothing);
then it forgets the window's samples.  Names:

``Rc_mid``
    Radius of the circle through the three beads around the middle of the chain (beads
    N/2 - 1, N/2, N/2 + 1): R_c = b / (2 sin(theta/2)) for turning angle theta, which tends to
    1/curvature as b -> 0.  Window mean (model length units) and its spread.
``alpha``
    <t_z> over the middle half of the links (links N/4 .. 3N/4 - 1) and the window
    (Eq. alpha_constraint; the paper's claim is alpha = h).  Planar scenes use their
    second coordinate (z).
``period``
    The period of the middle link's tangent t_m(t): its fluctuation about the window mean is
    projected on the principal axis (largest variance) and the upward zero crossings are
    located by linear interpolation; P = mean spacing, uncertainty = standard error of the
    spacings plus the interpolation error bound dt_s (2 pi dt_s / P)^2 / 8.  This treats rotating
    (helical, spiral) and librating (flat, sine-like) waves alike.
``extent``
    rms spread of each coordinate over the middle half of the beads (window mean), shape (d,).
``snapshots``
    Shape snapshots r (shape (N+1, d), bead 0 included) every ``snapshot_dt``.
"""

from __future__ import annotations

import math

import numpy as np

from wavefamily.chain.model import circumradius

__all__ = ["RcMid", "Alpha", "Period", "Extent", "Snapshots", "OBSERVABLES", "period_from_tangent"]


STRAIGHT = 1e9  # Rc_mid above STRAIGHT * b is reported as inf (straight)


class RcMid:
    """Observable ``Rc_mid``: radius of the circle through the three beads around the middle.

    Parameters
    ----------
    N : int
        Number of links (at least 4).
    b : float
        Link length (model units).

    ``window(span)`` returns ``{"Rc_mid": mean, "Rc_mid_spread": std}`` over the window's samples
    (``inf`` for a straight chain); see the module docstring for the definition.
    """

    name = "Rc_mid"

    def __init__(self, N: int, b: float = 1.0):
        if N < 4:
            raise ValueError(f"Rc_mid needs at least 4 links, got N = {N}")
        self.j = N // 2  # bead index of the middle bead
        self.b = b
        self._samples, self._t = [], []

    @property
    def rows(self) -> tuple:
        """Rows of the state (beads 1..N) this observable reads (the simulator buffers only these)."""
        return (self.j - 2, self.j - 1, self.j)

    def sample(self, r, t):
        j = self.j
        p0 = r[j - 2] if j >= 2 else np.zeros_like(r[0])
        self._samples.append(float(circumradius(p0, r[j - 1], r[j])))
        self._t.append(t)

    def take(self, times, X):
        """Many samples at once: X[k] = r[rows] at times[k], shape (M, 3, d)."""
        self._samples.extend(circumradius(X[:, 0], X[:, 1], X[:, 2]).tolist())
        self._t.extend(times.tolist())

    def window(self, span=None) -> dict:
        x = _in_span(self._samples, self._t, span)
        self._samples, self._t = [], []
        # R > 1e9 b means a turning angle below 1e-9 rad: straight (a chain below the critical
        # length relaxes to straight exponentially, and its finite but exploding R would never
        # look stationary)
        if np.any(~np.isfinite(x)) or np.min(x) > STRAIGHT * self.b:
            return {"Rc_mid": math.inf, "Rc_mid_spread": math.inf}
        return {"Rc_mid": float(x.mean()), "Rc_mid_spread": float(x.std())}


class Alpha:
    """Observable ``alpha``: <t_z> over links N/4 .. 3N/4 - 1 and the window (Eq. alpha_constraint).

    Parameters
    ----------
    N : int
        Number of links.
    b : float
        Link length (model units).
    """

    name = "alpha"

    def __init__(self, N: int, b: float):
        self.lo, self.hi, self.b = N // 4, max(3 * N // 4, N // 4 + 1), b
        self._samples, self._t = [], []

    @property
    def rows(self) -> tuple:
        # the mean of the link z-increments over links lo..hi-1 telescopes to
        # (z_{bead hi} - z_{bead lo}) / (hi - lo): rows hi - 1 and lo - 1 (bead 0 is the origin)
        return (self.hi - 1,) + ((self.lo - 1,) if self.lo >= 1 else ())

    def sample(self, r, t):
        # t_z of links lo..hi-1: (r_{i+1} - r_i)_z / b, with r_0 = 0
        z = r[:, -1]
        zp = np.concatenate(([0.0], z))
        self._samples.append(float(np.mean(zp[self.lo + 1:self.hi + 1] - zp[self.lo:self.hi]) / self.b))
        self._t.append(t)

    def take(self, times, X):
        z_hi = X[:, 0, -1]
        z_lo = X[:, 1, -1] if self.lo >= 1 else 0.0
        self._samples.extend(((z_hi - z_lo) / ((self.hi - self.lo) * self.b)).tolist())
        self._t.extend(times.tolist())

    def window(self, span=None) -> dict:
        x = _in_span(self._samples, self._t, span)
        self._samples, self._t = [], []
        return {"alpha": float(x.mean()), "alpha_spread": float(x.std())}


def _in_span(samples, times, span):
    """Samples with span[0] <= t < span[1] (whole periods: no partial-period bias); all if None."""
    x, t = np.array(samples), np.array(times)
    if span is None:
        return x
    keep = (t >= span[0]) & (t < span[1])
    return x[keep] if np.count_nonzero(keep) >= 2 else x


def period_from_tangent(times: np.ndarray, tangent: np.ndarray) -> tuple[float, float, int, tuple | None]:
    """Period of a vector time series from upward zero crossings of its principal component.

    Parameters
    ----------
    times : ndarray, shape (M,)
        Equally spaced sample times.
    tangent : ndarray, shape (M, d)
        The tangent samples.

    Returns
    -------
    period, uncertainty, crossings, span : float, float, int, (float, float) or None
        (inf, inf, n, None) when fewer than three upward crossings are found; ``span`` is the
        time from the first to the last crossing (a whole number of periods).
    """
    x = tangent - tangent.mean(axis=0)
    cov = x.T @ x
    if not np.all(np.isfinite(cov)) or np.max(np.abs(cov)) == 0.0:
        return math.inf, math.inf, 0, None
    _, vecs = np.linalg.eigh(cov)
    s = x @ vecs[:, -1]
    up = np.nonzero((s[:-1] < 0.0) & (s[1:] >= 0.0))[0]
    if up.size < 3:
        return math.inf, math.inf, int(up.size), None
    frac = s[up] / (s[up] - s[up + 1])  # linear interpolation of the crossing
    tc = times[up] + frac * (times[up + 1] - times[up])
    gaps = np.diff(tc)
    dt_s = times[1] - times[0]
    P = float(gaps.mean())
    sem = float(gaps.std(ddof=1) / math.sqrt(gaps.size)) if gaps.size > 1 else P
    # linear interpolation of a crossing of a signal of period P errs by <~ dt_s (2 pi dt_s / P)^2 / 8
    interp = dt_s * (2 * math.pi * dt_s / P) ** 2 / 8
    return P, float(sem + interp), int(up.size), (float(tc[0]), float(tc[-1]))


class Period:
    """Observable ``period``: the period of the middle link's tangent, from its zero crossings.

    Parameters
    ----------
    N : int
        Number of links.
    b : float
        Link length (model units).

    ``window(span)`` gives the period and its uncertainty (:func:`period_from_tangent`).
    """

    name = "period"

    def __init__(self, N: int, b: float):
        self.i = N // 2  # link index of the middle link
        self.b = b
        self._t, self._v = [], []

    @property
    def rows(self) -> tuple:
        return (self.i - 1, self.i)

    def sample(self, r, t):
        i = self.i
        self._v.append((r[i] - r[i - 1]) / self.b)
        self._t.append(t)

    def take(self, times, X):
        self._v.extend((X[:, 1] - X[:, 0]) / self.b)
        self._t.extend(times.tolist())

    def window(self, span=None) -> dict:
        times, v = np.array(self._t), np.array(self._v)
        self._t, self._v = [], []
        P, err, n, whole = period_from_tangent(times, v)
        # does the middle tangent move at all?  (1e-6 rad: far below any wave, far above rounding)
        moving = bool(v.size and np.max(np.ptp(v, axis=0)) > 1e-6)
        return {"period": P, "period_err": err, "crossings": n, "span": whole, "moving": moving}


class Extent:
    """rms spread of each coordinate over the middle half of the beads, window-averaged.

    With the wall (normal x), extent_x / extent_y says how flat the wave lies against it.
    """

    name = "extent"

    def __init__(self, N: int):
        self.lo, self.hi = N // 4, max(3 * N // 4, N // 4 + 1)
        self._samples, self._t = [], []

    @property
    def rows(self) -> tuple:
        return tuple(range(self.lo, self.hi))

    def sample(self, r, t):
        self._samples.append(r[self.lo:self.hi].std(axis=0))
        self._t.append(t)

    def take(self, times, X):
        self._samples.extend(X.std(axis=1))
        self._t.extend(times.tolist())

    def window(self, span=None) -> dict:
        x = _in_span(self._samples, self._t, span)
        self._samples, self._t = [], []
        return {"extent": [float(v) for v in x.mean(axis=0)]}


class Snapshots:
    """Observable ``snapshots``: the bead positions r, shape (N+1, d), every ``every`` samples.

    Parameters
    ----------
    every : int
        Keep one frame every ``every`` calls of ``sample``.
    """

    name = "snapshots"

    def __init__(self, every: int):
        self.every = every
        self.frames = []
        self.times = []
        self._count = 0

    def sample(self, r, t):
        if self._count % self.every == 0:
            self.frames.append(np.vstack([np.zeros((1, r.shape[1])), r]))
            self.times.append(t)
        self._count += 1

    def window(self, span=None) -> dict:
        return {}


OBSERVABLES = ("Rc_mid", "period", "alpha", "extent", "snapshots")
