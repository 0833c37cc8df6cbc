"""Planar travelling waves in closed form (Sec. Two Dimensional Solutions).

A planar wave is a pendulum orbit of Eq. sphericalmotion in the x-z plane.  With theta measured
from -k (the paper's convention) the tangent is

    w = (sin theta, 0, -cos theta),        theta'' = -g sin theta      (Eq. pendulum),

with xi = sigma - tau playing the role of time, energy E = theta'^2/2 - g cos theta and
e = E/g.  The orbit librates for -1 < e < 1 and rotates for e > 1 (e = 1 is the separatrix).
The drift of Eq. travelling is

    alpha = <w_z> = -<cos theta>          (Eq. alpha_constraint),

the average over one period of xi: alpha -> -1 at the bottom (e -> -1), alpha -> 1 at the
separatrix from both sides and alpha ~ 1/(4 e) -> 0 as e -> infinity.

In terms of the complete elliptic integrals K(m), E(m) of the first and second kind, with the
*parameter* m (not the modulus k = sqrt(m)),

    librating:  m = (1 + e)/2,       alpha = 1 - 2 E(m)/K(m),
    rotating:   m = 2/(1 + e),       alpha = e - (1 + e) E(m)/K(m)
                                           = (2/m) (1 - E/K) - 1.

(The paper prints both with slips; see ``docs/errata.md``.)  Evaluated as printed, the
rotating form cancels catastrophically for large e (alpha = O(1/e) is the difference of two
O(e) terms) and the librating form loses digits near the separatrix, where m must be formed
as 1 - (1 - m).

Stable evaluation (:func:`alpha`)
---------------------------------
Both branches are evaluated from the arithmetic-geometric mean with a_0 = 1, b_0 = k' =
sqrt(1 - m), c_0 = sqrt(m), using the classical identity (Abramowitz & Stegun 17.6.4)

    1 - E/K = sum_{n>=0} 2^(n-1) c_n^2,      c_{n+1} = c_n^2 / (4 a_{n+1}).

The n = 0 term is m/2, so with S = sum_{n>=1} 2^n c_n^2 (a sum of positive terms, each computed
without subtraction):

    librating:  alpha = S - (1 - m),          rotating:  alpha = S / m.

The complementary parameter 1 - m is formed exactly from e ((1 - e)/2 or (e - 1)/(e + 1)), and
c_1 = (1 - k')/2 is formed as m / (2 (1 + k')), so no step subtracts nearly equal numbers
except the final one on the librating branch, which is absolute-error exact (its two terms are
O(1)).  Around the zero of that branch, |e - e0| < 0.05 with e0 = 0.65222953196994067..., the
Taylor series about e0 (wavefamily/_alpha_zero_series.py) takes over and keeps relative
accuracy down to alpha = 0.  Observed accuracy (tests/test_pendulum.py, scripts/bench_alpha.py):
relative error at most 1.0e-15 on the rotating branch for every e in (1, 1e300] and 1.7e-15
on the librating branch, including next to its zero.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, overload

if TYPE_CHECKING:  # type hints only
    import mpmath

    from wavefamily._typing import ArrayLike, FloatOrArray, NDArray, NDArray

import math
from dataclasses import dataclass

import numpy as np

from wavefamily import _alpha_zero_series as _Z

__all__ = [
    "alpha",
    "alpha_mp",
    "alpha_naive",
    "energy_ratio",
    "PlanarOrbit",
    "planar_orbit",
    "scale_family",
    "ScaleFamilyCheck",
    "BRANCHES",
]

BRANCHES = ("librating", "rotating")

# The AGM converges quadratically; from k' >= 1e-160 (far below any double e can produce:
# 1 - m >= 2.7e-17) it needs at most 13 steps.  The cap only guards against a bug.
_AGM_MAX_STEPS = 40
# Stop when the next term of S is below this fraction of S: one unit in the last place.
_AGM_REL_STOP = 2.0**-60


# ---------------------------------------------------------------------------------------------
# validation
# ---------------------------------------------------------------------------------------------

_E_RANGE = "valid: -1 < e < 1 (librating branch) or e > 1 (rotating branch); e = 1 is the separatrix"


def _check_e(e) -> np.ndarray:
    """Validate e = E/g (scalar or array).  Policy: any bad element raises ValueError."""
    try:
        # strings are refused even when numeric ("0"): numpy would parse them (found by a property test)
        if np.asarray(e).dtype.kind in "US":
            raise TypeError
        arr = np.asarray(e, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"e = E/g must be a real number or an array of them, got {e!r}; {_E_RANGE}") from None
    if np.all((arr > -1.0) & (arr != 1.0)):  # one pass for the common case (NaN fails both)
        return arr
    bad_nan = np.isnan(arr)
    if np.any(bad_nan):
        raise ValueError(f"e = E/g is NaN at {int(bad_nan.sum())} element(s); {_E_RANGE}")
    bad_low = arr <= -1.0
    if np.any(bad_low):
        raise ValueError(f"e = E/g = {arr[bad_low].flat[0]!r} <= -1 is below the bottom of the pendulum "
                         f"({int(bad_low.sum())} element(s)); {_E_RANGE}")
    bad_sep = arr == 1.0
    raise ValueError(f"e = E/g = 1 exactly is the separatrix (infinite period, not a periodic wave) "
                     f"at {int(bad_sep.sum())} element(s); {_E_RANGE}")


# ---------------------------------------------------------------------------------------------
# the AGM kernel
# ---------------------------------------------------------------------------------------------


def _agm(m: np.ndarray, m1: np.ndarray):
    """AGM sums for parameter m with complement m1 = 1 - m (both given accurately).

    Parameters
    ----------
    m, m1 : numpy.ndarray, same shape, 0 < m, m1 < 1 (or m = 0 / m1 = 1 at the limit)

    Returns
    -------
    c1 : numpy.ndarray
        c_1 = (1 - k')/2 = m / (2 (1 + k')), k' = sqrt(m1).
    T : numpy.ndarray
        sum_{n>=1} 2^(n-1) (c_n / c_1)^2  (so S = 2 c1^2 T and 1 - E/K = m/2 + c1^2 T).
    a : numpy.ndarray
        the AGM of 1 and k' (K = pi / (2 a)).
    steps : int
        AGM steps taken (for the whole array).
    """
    shape = np.shape(m)
    m, m1 = np.atleast_1d(np.asarray(m, dtype=float)), np.atleast_1d(np.asarray(m1, dtype=float))  # in-place ops need arrays
    kp = np.sqrt(m1)
    c1 = m / (2.0 * (1.0 + kp))
    quarter_c1 = 0.25 * c1
    a = 0.5 * (1.0 + kp)  # a_1
    b = np.sqrt(kp)  # b_1
    d = np.ones_like(m)  # d_n = c_n / c_1, n = 1
    T = np.ones_like(m)
    p = 1.0  # 2^(n-1)
    for steps in range(1, _AGM_MAX_STEPS + 1):
        a_next = a + b
        a_next *= 0.5
        np.multiply(a, b, out=b)
        np.sqrt(b, out=b)
        a = a_next
        # c_{n+1} = c_n^2 / (4 a_{n+1})  <=>  d_{n+1} = c1 d_n^2 / (4 a_{n+1}); no subtraction
        d *= d
        d *= quarter_c1
        d /= a
        p *= 2.0
        term = d * d
        term *= p
        T += term
        # T >= 1, so term <= 2^-60 bounds the next term relative to T (in-place ops and a
        # single reduction: this loop is the whole cost of alpha())
        if term.max(initial=0.0) <= _AGM_REL_STOP:
            # a has converged too: a_n - b_n = 2 c_{n+1} = 2 c1 d_{n+1} is below 1 ulp of a
            return c1.reshape(shape), T.reshape(shape), a.reshape(shape), steps
    raise RuntimeError("AGM did not converge: this is a bug in wavefamily.pendulum")  # pragma: no cover


def _params(e: np.ndarray):
    """(m, m1, librating mask) for e in the valid domain, each of m, m1 with full relative accuracy."""
    lib = e < 1.0
    # librating: m = (1+e)/2, m1 = (1-e)/2 (exact for e near -1 resp. near 1: Sterbenz)
    # rotating:  m = 2/(1+e), m1 = (e-1)/(e+1) = (e-1) m/2 (e - 1 exact for 1 < e <= 2);
    # e = inf is evaluated at the largest double (m1 -> 1) and its alpha set to 0 by the caller
    ef = np.minimum(e, np.finfo(float).max)
    ep1 = 1.0 + ef
    m = np.where(lib, 0.5 * ep1, 2.0 / ep1)
    m1 = np.where(lib, 0.5 * (1.0 - ef), (ef - 1.0) * (0.5 * m))
    return m, m1, lib


if TYPE_CHECKING:  # type hints only: a float for a float, an array for an array
    @overload
    def alpha(e: float) -> float: ...

    @overload
    def alpha(e: ArrayLike) -> NDArray: ...


def alpha(e: ArrayLike) -> FloatOrArray:
    """The drift alpha = <w_z> of the planar wave with energy ratio e = E/g.

    Eq. alpha_constraint averaged over one period of Eq. pendulum; the corrected closed forms of
    Eqs. avecosthetaEllipticBounded (librating, -1 < e < 1) and avecosthetaElliptic (rotating,
    e > 1), evaluated by the cancellation-free AGM sums described in the module docstring.

    Parameters
    ----------
    e : float or array_like, any shape
        E/g, with -1 < e < 1 or 1 < e <= inf (e = inf gives the limit alpha = 0).

    Returns
    -------
    float or numpy.ndarray
        alpha, same shape as ``e`` (a Python float for scalar input); -1 < alpha < 1.
        Relative error below 1e-13 (measured: 1.7e-15) against 40-digit mpmath for every double
        e in (-1, 1) and (1, 1e300], including next to the zero of alpha at e0 = 0.65222953...
        (for e > 4e307 the result is subnormal and loses relative precision).

    Raises
    ------
    ValueError
        If any element is NaN, <= -1 or exactly 1 (array policy: one bad element raises for the
        whole array; the message names the valid range).
    """
    arr = _check_e(e)
    if arr.ndim == 0:
        return _alpha_scalar(float(arr))
    m, m1, lib = _params(arr)
    c1, T, _, _ = _agm(m, m1)
    # librating: alpha = S - m1 with S = 2 c1^2 T; rotating: alpha = S/m = 2 c1 (c1/m) T with
    # c1/m = 1/(2 (1 + k')) (no underflow of c1^2 for e up to 1e308)
    T *= 2.0 * c1
    out = np.where(lib, T * c1 - m1, T * (c1 / m))
    near = np.abs(arr - _Z.E0_HI) < _Z.RADIUS
    if near.any():  # around the zero of the librating branch: the series keeps relative accuracy
        out[near] = _zero_series(arr[near])
    if np.isinf(arr).any():
        out = np.where(np.isinf(arr), 0.0, out)  # the limit alpha -> 0 as e -> inf
    return float(out) if out.ndim == 0 else out


def _zero_series(e):
    """alpha near its zero e0 on the librating branch, |e - e0| < 0.05: the Taylor series of
    wavefamily/_alpha_zero_series.py (80-digit mpmath coefficients, remainder < 1e-18 relative).

    d = (e - E0_HI) - E0_LO is exact to ~1e-32: e - E0_HI is exact (Sterbenz, e within a factor 2
    of E0_HI), so alpha = sum c_k d^k keeps full relative accuracy down to alpha = 0, where the
    closed form (a difference of O(1) numbers) has only absolute accuracy ~1e-16.
    """
    d = (e - _Z.E0_HI) - _Z.E0_LO
    acc = _Z.COEFFS[-1]
    for c in _Z.COEFFS[-2:0:-1]:  # Horner, down to the linear coefficient
        acc = acc * d + c
    return acc * d


def _alpha_scalar(e: float) -> float:
    """:func:`alpha` for one valid float, in plain floats (50x less overhead than 0-d arrays).

    The same operations in the same order as :func:`_params`, :func:`_agm` and :func:`alpha`
    (IEEE +, *, /, sqrt are correctly rounded in both), so the result is bit-identical to the
    array path (tests/test_pendulum.py::test_scalar_path_is_bit_identical).
    """
    if e == math.inf:
        return 0.0
    if abs(e - _Z.E0_HI) < _Z.RADIUS:
        return float(_zero_series(e))
    ep1 = 1.0 + e
    if e < 1.0:
        m, m1 = 0.5 * ep1, 0.5 * (1.0 - e)
    else:
        m = 2.0 / ep1
        m1 = (e - 1.0) * (0.5 * m)
    kp = math.sqrt(m1)
    c1 = m / (2.0 * (1.0 + kp))
    quarter_c1 = 0.25 * c1
    a, b, d, T, p = 0.5 * (1.0 + kp), math.sqrt(kp), 1.0, 1.0, 1.0
    for _ in range(_AGM_MAX_STEPS):
        a_next = (a + b) * 0.5
        b = math.sqrt(a * b)
        a = a_next
        d = d * d * quarter_c1 / a
        p *= 2.0
        term = d * d * p
        T += term
        if term <= _AGM_REL_STOP:
            T *= 2.0 * c1
            return T * c1 - m1 if e < 1.0 else T * (c1 / m)
    raise RuntimeError("AGM did not converge: this is a bug in wavefamily.pendulum")  # pragma: no cover


def alpha_naive(e):
    """The closed forms evaluated as printed (signs corrected): the baseline of the benchmark.

    librating ``1 - 2 E(m)/K(m)`` with m = (1+e)/2 and rotating ``e - (1+e) E(m)/K(m)`` with
    m = 2/(1+e), scipy.special.ellipk/ellipe.  Loses every digit for e >~ 1e8 (see
    scripts/bench_alpha.py); kept only to measure what :func:`alpha` fixes.

    Parameters
    ----------
    e : float or array_like
        As for :func:`alpha`.
    """
    from scipy.special import ellipe, ellipk

    arr = _check_e(e)
    lib = arr < 1.0
    m = np.where(lib, 0.5 * (1.0 + arr), 2.0 / (1.0 + arr))
    r = ellipe(m) / ellipk(m)
    out = np.where(lib, 1.0 - 2.0 * r, arr - (1.0 + arr) * r)
    return float(out) if out.ndim == 0 else out


def _elliptic_KE(m: np.ndarray, m1: np.ndarray):
    """K(m), E(m) from the AGM (accurate for m -> 1 because m1 is given directly)."""
    c1, T, a, _ = _agm(m, m1)
    K = np.pi / (2.0 * a)
    return K, K * (1.0 - 0.5 * m - c1 * c1 * T)


# ---------------------------------------------------------------------------------------------
# the mpmath reference
# ---------------------------------------------------------------------------------------------


def alpha_mp(e: float | str, dps: int = 40, method: str = "elliptic") -> mpmath.mpf:
    """alpha(e) in arbitrary precision (mpmath), for references.

    Independent of the double path: ``method="elliptic"`` uses mpmath's ellipk/ellipe in the
    parameter convention with the closed forms as written (``1 - 2E/K`` and ``e - (1+e)E/K``),
    with extra working digits to absorb their cancellation; ``method="quad"`` integrates Eq.
    avependulumcostheta directly by tanh-sinh quadrature (librating: theta from 0 to the turning
    point arccos(-e); rotating: 0 to pi with the integrand rewritten so the O(1) parts cancel
    analytically).  The two agree to the working precision (tests/test_pendulum.py).

    Parameters
    ----------
    e : float, str or mpmath.mpf
        E/g, -1 < e < 1 or e > 1 (a float is taken exactly).
    dps : int
        Decimal digits of the result, 15 <= dps <= 1000.
    method : {"elliptic", "quad"}

    Returns
    -------
    mpmath.mpf
        alpha rounded to ``dps`` digits.
    """
    import mpmath

    if not isinstance(dps, int) or not 15 <= dps <= 1000:
        raise ValueError(f"dps must be an integer in [15, 1000], got {dps!r}")
    if method not in ("elliptic", "quad"):
        raise ValueError(f"method must be 'elliptic' or 'quad', got {method!r}")
    with mpmath.workdps(dps + 20):
        x = mpmath.mpf(e)
        if mpmath.isnan(x) or x <= -1 or x == 1 or mpmath.isinf(x):
            raise ValueError(f"e = {e!r} is outside the domain; {_E_RANGE} (finite for alpha_mp)")
        # the elliptic forms cancel ~log10(e) digits on the rotating branch and
        # ~log10(1/(1-|e|)) near the ends: add them as guard digits
        guard = 20 + int(abs(mpmath.log10(abs(x) + 1))) + int(abs(mpmath.log10(abs(1 - abs(x)) + mpmath.mpf(10) ** -(dps + 50))))
    with mpmath.workdps(dps + guard):
        x = mpmath.mpf(e)
        if method == "elliptic":
            if x < 1:
                m = (1 + x) / 2
                val = 1 - 2 * mpmath.ellipe(m) / mpmath.ellipk(m)
            else:
                m = 2 / (1 + x)
                val = x - (1 + x) * mpmath.ellipe(m) / mpmath.ellipk(m)
        else:
            if x < 1:
                # Eq. avependulumcostheta for libration: time weight 1/theta' ~ 1/sqrt(e + cos)
                # up to the turning point top = arccos(-e).  With t = top (1 - u),
                # e + cos t = 2 sin(top u / 2) sin(top (2 - u) / 2) keeps full relative accuracy
                # next to the turning point, where tanh-sinh puts its nodes.
                top = mpmath.acos(-x)

                def weight(u):
                    return 1 / mpmath.sqrt(2 * mpmath.sin(top * u / 2) * mpmath.sin(top * (2 - u) / 2))

                num = mpmath.quad(lambda u: -mpmath.cos(top * (1 - u)) * weight(u), [0, 1])
                den = mpmath.quad(weight, [0, 1])
            else:
                G = 1 / x
                # -cos/sqrt(1+G cos) = -cos + G cos^2 / (sqrt(1+G cos) (1 + sqrt(1+G cos))) and the
                # integral of -cos over (0, pi) vanishes: a positive integrand, no cancellation
                def f_num(t):
                    c = mpmath.cos(t)
                    r = mpmath.sqrt(1 + G * c)
                    return G * c * c / (r * (1 + r))

                num = mpmath.quad(f_num, [0, mpmath.pi / 2, mpmath.pi])
                den = mpmath.quad(lambda t: 1 / mpmath.sqrt(1 + G * mpmath.cos(t)), [0, mpmath.pi / 2, mpmath.pi])
            val = num / den
    with mpmath.workdps(dps):
        return +val


# ---------------------------------------------------------------------------------------------
# the inverse: e from alpha on a named branch
# ---------------------------------------------------------------------------------------------

_TINY = np.finfo(float).tiny


def _check_branch(branch) -> str:
    if branch not in BRANCHES:
        raise ValueError(f"branch must be one of {BRANCHES}, got {branch!r}")
    return branch


def _invert_librating(a: float) -> float:
    from scipy.optimize import brentq

    lo, hi = np.nextafter(-1.0, 0.0), np.nextafter(1.0, 0.0)
    # alpha is increasing in e; the ends are clamped to the nearest double inside the branch
    if a <= alpha(lo):
        return float(lo)
    if a >= alpha(hi):
        return float(hi)
    e = brentq(lambda x: alpha(x) - a, lo, hi, xtol=1e-300, rtol=4 * np.finfo(float).eps, maxiter=200)
    # polish: brentq stops at rtol = 4 eps; two secant steps from there reach the nearest double
    for _ in range(2):
        h = 1e-7 * max(1e-9, min(1.0 + e, 1.0 - e))
        lo_h, hi_h = max(e - h, lo), min(e + h, hi)
        slope = (alpha(hi_h) - alpha(lo_h)) / (hi_h - lo_h)
        e = float(np.clip(e - (alpha(e) - a) / slope, lo, hi))
    return e


def _invert_rotating(a: float) -> float:
    from scipy.optimize import brentq

    lo_t = math.log(np.nextafter(1.0, 2.0) - 1.0)  # t = log(e - 1)
    hi_t = math.log(np.finfo(float).max)

    def f(t):  # log alpha is nearly linear in t for large e: brentq converges fast.  The log of
        # the ratio, not the difference of logs (|log alpha| ~ 700 would cost 3 digits)
        return math.log(alpha(1.0 + math.exp(t)) / a)

    if f(lo_t) <= 0.0:
        return float(np.nextafter(1.0, 2.0))
    t = brentq(f, lo_t, hi_t, xtol=1e-14, rtol=4 * np.finfo(float).eps, maxiter=200)
    x = math.exp(t)  # x = e - 1; polish multiplicatively so that x keeps full relative accuracy
    for _ in range(2):
        # the step in log x must move 1 + x by many ulp, or the two alphas coincide (slope 0) when
        # x is within ~1e-10 of the separatrix; there brentq's t (xtol 1e-14) is already final
        h = max(1e-6, 1e3 * np.finfo(float).eps / x)
        slope = math.log(alpha(1.0 + x * math.exp(h)) / alpha(1.0 + x * math.exp(-h))) / (2 * h)
        if not (math.isfinite(slope) and slope != 0.0):
            break
        x = x * math.exp(-math.log(alpha(1.0 + x) / a) / slope)
    return float(max(1.0 + x, np.nextafter(1.0, 2.0)))


if TYPE_CHECKING:  # type hints only: a float for a float, an array for an array
    @overload
    def energy_ratio(alpha_value: float, branch: str) -> float: ...

    @overload
    def energy_ratio(alpha_value: ArrayLike, branch: str) -> NDArray: ...


def energy_ratio(alpha_value: ArrayLike, branch: str) -> FloatOrArray:
    """The energy ratio e = E/g with ``alpha(e) == alpha_value`` on the named branch.

    For 0 < alpha < 1 there are two solutions, one per branch (Fig. AlphaVsE); for
    -1 < alpha <= 0 only the librating branch has one.

    Parameters
    ----------
    alpha_value : float or array_like, any shape
        librating: -1 < alpha < 1; rotating: 0 < alpha < 1 and alpha >= 2.2e-308 (the smallest
        normal double: e ~ 1/(4 alpha) must be finite).
    branch : {"librating", "rotating"}

    Returns
    -------
    float or numpy.ndarray
        e, same shape as ``alpha_value``; relative error within a few ulp of the exact inverse.
        Near the separatrix the exact e lies exponentially close to 1 (1 - alpha ~ 4/ln(16/|e-1|)):
        for alpha above ~0.9005 (librating) or ~0.8988 (rotating) it is closer to 1 than the
        neighbouring doubles, and the result is clamped to the nearest double inside the branch
        (1 - 2^-53 or 1 + 2^-52), so that it is always a valid input of :func:`alpha`.
        Cost: one root solve (about 40 evaluations of :func:`alpha`) per element.

    Raises
    ------
    ValueError
        Unknown branch, or any element NaN or outside the branch's range (array policy: one bad
        element raises for the whole array).
    """
    _check_branch(branch)
    try:  # strings are refused even when numeric ("0.3"), as in alpha()
        if np.asarray(alpha_value).dtype.kind in "US":
            raise TypeError
        arr = np.asarray(alpha_value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"alpha must be a real number or an array of them, got {alpha_value!r}") from None
    if np.any(np.isnan(arr)):
        raise ValueError(f"alpha is NaN at {int(np.isnan(arr).sum())} element(s)")
    if branch == "librating":
        bad = (arr <= -1.0) | (arr >= 1.0)
        if np.any(bad):
            raise ValueError(f"alpha = {arr[bad].flat[0]!r} is outside (-1, 1), the range of the librating branch")
        solve = _invert_librating
    else:
        bad = (arr < _TINY) | (arr >= 1.0)
        if np.any(bad):
            raise ValueError(f"alpha = {arr[bad].flat[0]!r} is outside (0, 1), the range of the rotating branch "
                             f"(alpha >= {_TINY:.4g} so that e ~ 1/(4 alpha) is finite)")
        solve = _invert_rotating
    out = np.array([solve(float(a)) for a in arr.ravel()]).reshape(arr.shape)
    return float(out) if out.ndim == 0 else out


# ---------------------------------------------------------------------------------------------
# the orbit in closed form
# ---------------------------------------------------------------------------------------------


def _check_g(g) -> float:
    g = float(g)
    if not math.isfinite(g) or g <= 0.0:
        raise ValueError(f"g must be finite and > 0 (gravity of Eq. pendulum), got {g!r}")
    return g


@dataclass(frozen=True)
class PlanarOrbit:
    """A planar travelling wave: the pendulum orbit of Eq. pendulum in closed form.

    Initial condition theta(0) = 0 (the tangent points along -k), theta'(0) = +sqrt(2 (E + g)) > 0.
    With omega the frequency below and the Jacobi functions sn, cn, dn, am of parameter m:

    librating (m = (1+e)/2, k = sqrt(m), omega = sqrt(g)):
        sin(theta/2) = k sn(omega xi),  theta' = 2 k omega cn(omega xi),
        period (one full swing, there and back) P_xi = 4 K(m) / omega;
    rotating (m = 2/(1+e), omega = sqrt(g (1+e)/2)):
        theta/2 = am(omega xi),  theta' = 2 omega dn(omega xi),
        period (one full turn, theta -> theta + 2 pi) P_xi = 2 K(m) / omega.

    Attributes
    ----------
    e : float
        E/g.
    g : float
        The constant of Eq. sphericalmotion (> 0).
    branch : {"librating", "rotating"}
    m, m1 : float
        Parameter of the elliptic functions and its complement 1 - m (each to full accuracy).
    omega : float
        Frequency multiplying xi in the Jacobi functions.
    alpha : float
        <w_z> = :func:`alpha` (e).
    period : float
        Period in xi (P_xi above); for the wave at tau = 0 it is also the period in sigma.

    Notes
    -----
    Arrays returned are shaped (3, n) (components first, like scipy's ``solve_bvp``): row 0 is x,
    row 1 is y (identically 0) and row 2 is z.  The Jacobi functions are computed here by the
    descending AGM from m and 1 - m (not scipy.special.ellipj, which loses ~eps/(1 - m) in the
    period near the separatrix); tested against mpmath to 1 - m = 5e-16.
    """

    e: float
    g: float
    branch: str
    m: float
    m1: float
    omega: float
    alpha: float
    period: float

    def _jacobi(self, xi):
        xi = np.asarray(xi, dtype=float)
        if not np.all(np.isfinite(xi)):
            raise ValueError("xi must be finite")
        return _jacobi(self.omega * xi, self.m, self.m1)  # sn, cn, dn, am, Z/m

    def theta(self, xi):
        """theta(xi), shape of ``xi``; grows without bound on the rotating branch."""
        sn, cn, dn, ph, _ = self._jacobi(xi)
        if self.branch == "librating":
            return 2.0 * np.arcsin(np.sqrt(self.m) * sn)
        return 2.0 * ph

    def theta_dot(self, xi):
        """d theta / d xi, shape of ``xi``."""
        sn, cn, dn, ph, _ = self._jacobi(xi)
        if self.branch == "librating":
            return 2.0 * np.sqrt(self.m) * self.omega * cn
        return 2.0 * self.omega * dn

    def w(self, xi):
        """The unit tangent w = (sin theta, 0, -cos theta), shape (3, n) for ``xi`` of shape (n,).

        Formed from the Jacobi functions directly (sin theta = 2 sin(theta/2) cos(theta/2), cos
        theta = 1 - 2 sin^2(theta/2)), so that |w| = 1 to rounding.
        """
        sn, cn, dn, ph, _ = self._jacobi(xi)
        if self.branch == "librating":
            k = np.sqrt(self.m)
            s_half, c_half = k * sn, dn
        else:
            s_half, c_half = sn, cn
        return np.stack([2.0 * s_half * c_half, np.zeros_like(sn), -(1.0 - 2.0 * s_half * s_half)])

    def u(self, sigma, tau: float = 0.0):
        """The filament centreline u(sigma, tau) = u_d(sigma - tau) + alpha sigma k (Eq. travelling).

        Parameters
        ----------
        sigma : array_like, shape (n,)
        tau : float

        Returns
        -------
        numpy.ndarray, shape (3, n)
        """
        sigma = np.asarray(sigma, dtype=float)
        out = self.u_d(sigma - float(tau))
        out[2] += self.alpha * sigma
        return out

    def u_d(self, xi):
        """Filament shape with the drift removed, u_d(xi) = u - alpha sigma k, xi = sigma - tau.

        Eq. travelling with w = du/dsigma integrated in closed form from u(0) = 0.  With
        int_0^x sn^2 = (x - E(am x | m)) / m and E(am x) = (E/K) x + Z(x) (Jacobi zeta), the
        drift alpha sigma cancels exactly and what is left is periodic:

        librating: u_x = (4 k / omega) sin^2(am/2),          u_z = -(2 / omega) Z(omega sigma);
        rotating:  u_x = (2 / omega) sn^2 / (1 + dn),        u_z = -(2 / (m omega)) Z(omega sigma),

        with Z from the AGM (see :func:`_jacobi`); these forms of u_x avoid 1 - cn and 1 - dn.

        Parameters
        ----------
        xi : array_like, shape (n,)

        Returns
        -------
        numpy.ndarray, shape (3, n)
            u_d(0) = 0; periodic in xi with period ``self.period`` (that is Eq. ud_constraint).
        """
        sn, cn, dn, am, Z_over_m = self._jacobi(xi)
        om = self.omega
        if self.branch == "librating":
            ux = (4.0 * np.sqrt(self.m) / om) * np.sin(0.5 * am) ** 2
            uz = -(2.0 * self.m / om) * Z_over_m
        else:
            ux = (2.0 / om) * sn * sn / (1.0 + dn)
            uz = -(2.0 / om) * Z_over_m
        return np.stack([ux, np.zeros_like(ux), uz])

    def shape(self, n: int = 401, periods: float = 1.0):
        """sigma on [0, periods * period] (n points) and u_d(sigma) at tau = 0, shapes (n,), (3, n)."""
        if not isinstance(n, (int, np.integer)) or n < 2:
            raise ValueError(f"n must be an integer >= 2, got {n!r}")
        if not (math.isfinite(periods) and periods > 0):
            raise ValueError(f"periods must be finite and > 0, got {periods!r}")
        sigma = np.linspace(0.0, periods * self.period, int(n))
        return sigma, self.u_d(sigma)

    def energy(self, xi):
        """E(xi) = theta'^2/2 - g cos theta (constant along the orbit), shape of ``xi``."""
        return 0.5 * self.theta_dot(xi) ** 2 + self.g * self.w(np.atleast_1d(xi))[2].reshape(np.shape(xi))


def _jacobi(u: np.ndarray, m: float, m1: float):
    """Jacobi sn, cn, dn, am(u | m) and the Jacobi zeta function over m, by the descending AGM.

    A&S 16.4: a_0 = 1, b_0 = k' = sqrt(m1), c_0 = sqrt(m); phi_N = 2^N a_N u and
    phi_{n-1} = (phi_n + arcsin(c_n sin(phi_n) / a_n)) / 2, am = phi_0.  The same amplitudes give
    the Jacobi zeta function Z(u | m) = E(am u | m) - (E/K) u = sum_{n>=1} c_n sin(phi_n) (the AGM
    form of E(phi|m), A&S 17.6), a sum with no cancellation; it is returned as Z/m (c_n/m is
    formed directly), which stays accurate as m -> 0.

    The AGM starts from k' = sqrt(m1) given to full relative accuracy, so the quarter period is
    exactly the K of :func:`planar_orbit`.  scipy.special.ellipj takes m alone and re-forms 1 - m,
    which costs ~eps/m1 relative in K: at 1 - m = 5e-8 its sn(2K) is 1.1e-9 instead of 0
    (tests/test_pendulum.py::test_jacobi_against_mpmath).  dn is formed as sqrt(m1 + m cn^2), a
    sum of non-negative terms.

    Returns
    -------
    sn, cn, dn, am, Z_over_m : numpy.ndarray, each of the shape of ``u``
    """
    u = np.asarray(u, dtype=float)
    # c_{n+1} = c_n^2 / (4 a_{n+1}) (no subtraction); cm_n = c_n / m carried separately
    a, b, c, cm = [1.0], math.sqrt(m1), [math.sqrt(m)], [0.0]
    while c[-1] > 1e-17 * a[-1] and len(a) < _AGM_MAX_STEPS:
        a_next = 0.5 * (a[-1] + b)
        cm.append(0.25 / a_next if len(c) == 1 else cm[-1] * c[-1] / (4.0 * a_next))
        c.append(c[-1] * c[-1] / (4.0 * a_next))
        b = math.sqrt(a[-1] * b)
        a.append(a_next)
    n = len(a) - 1
    phi = (2.0**n * a[n]) * u
    Z_over_m = np.zeros_like(phi)
    for i in range(n, 0, -1):
        s_phi = np.sin(phi)
        Z_over_m += cm[i] * s_phi
        phi = 0.5 * (phi + np.arcsin(c[i] * s_phi / a[i]))
    sn, cn = np.sin(phi), np.cos(phi)
    dn = np.sqrt(m1 + m * cn * cn)
    return sn, cn, dn, phi, Z_over_m


def planar_orbit(e: float, g: float = 1.0) -> PlanarOrbit:
    """The planar wave with energy ratio e = E/g and constant g of Eq. sphericalmotion.

    Parameters
    ----------
    e : float
        -1 < e < 1 (librating) or e > 1 (rotating), finite.
    g : float
        > 0.  Only sets the scale: by Sec. Scale Invariant Family, g -> lambda^2 g maps
        w(xi) -> w(lambda xi) at the same e and alpha.

    Returns
    -------
    PlanarOrbit
    """
    arr = _check_e(e)
    if arr.ndim != 0 or not np.isfinite(arr):
        raise ValueError(f"planar_orbit takes one finite e, got {e!r}")
    g = _check_g(g)
    m, m1, lib = _params(arr)
    K, _ = _elliptic_KE(m, m1)
    if lib:
        omega = math.sqrt(g)
        period = 4.0 * float(K) / omega
    else:
        omega = math.sqrt(g * (1.0 + float(arr)) / 2.0)
        period = 2.0 * float(K) / omega
    return PlanarOrbit(e=float(arr), g=g, branch="librating" if lib else "rotating", m=float(m), m1=float(m1),
                       omega=omega, alpha=alpha(float(arr)), period=period)


# ---------------------------------------------------------------------------------------------
# the scale family (Sec. Scale Invariant Family), checked by direct integration
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ScaleFamilyCheck:
    """Members w_lambda(xi) = w(lambda xi) of one scale family, each integrated numerically.

    Attributes
    ----------
    e : float
        E/g of the base orbit.
    lambdas : numpy.ndarray, shape (n,)
    g : numpy.ndarray, shape (n,)
        lambda^2 g_base, the constant each member was integrated with.
    energy_ratio : numpy.ndarray, shape (n,)
        E/g measured on the integrated orbit one period after the start.
    alpha : numpy.ndarray, shape (n,)
        <w_z> by quadrature of the integrated orbit over its measured period.
    period : numpy.ndarray, shape (n,)
        Measured period in xi (expected: base period / lambda).
    w_error : numpy.ndarray, shape (n,)
        max over one base period of |w_lambda(xi / lambda) - w_base(xi)| (expected ~ rtol).
    u_error : numpy.ndarray, shape (n,)
        max |lambda u_lambda(xi / lambda) - u_base(xi)| for the drift-removed shapes (u -> u/lambda).
    rtol : float
        Relative tolerance given to solve_ivp.
    """

    e: float
    lambdas: np.ndarray
    g: np.ndarray
    energy_ratio: np.ndarray
    alpha: np.ndarray
    period: np.ndarray
    w_error: np.ndarray
    u_error: np.ndarray
    rtol: float


def _integrate_pendulum(g: float, theta_dot0: float, xi_end: float, rtol: float):
    """Eq. pendulum from theta(0) = 0 with u = int w carried along, by solve_ivp (DOP853)."""
    from scipy.integrate import solve_ivp

    def rhs(xi, y):  # y = theta, theta', u_x, u_z
        return [y[1], -g * math.sin(y[0]), math.sin(y[0]), -math.cos(y[0])]

    def crossing(xi, y):  # theta' = 0 (libration turning point) or theta = 2 pi (full turn)
        return y[1] if theta_dot0 ** 2 < 4.0 * g else y[0] - 2.0 * math.pi

    return solve_ivp(rhs, (0.0, xi_end), [0.0, theta_dot0, 0.0, 0.0], method="DOP853", rtol=rtol,
                     atol=rtol * 1e-2, dense_output=True, events=crossing)


def scale_family(e: float, lambdas: ArrayLike, g: float = 1.0, rtol: float = 1e-11) -> ScaleFamilyCheck:
    """Demonstrate Sec. Scale Invariant Family numerically.

    For each lambda, integrate Eq. pendulum with g_lambda = lambda^2 g from theta = 0 with
    theta'(0) = lambda theta'_base(0) (the derivative of w(lambda xi)), then measure E/g, the
    period and alpha = <w_z> from the numerical orbit alone, and compare the orbit and the
    drift-removed shape with the base orbit rescaled (w(lambda xi), u/lambda).

    Parameters
    ----------
    e : float
        E/g of the base orbit (-1 < e < 1 or e > 1).
    lambdas : array_like, shape (n,)
        Scale factors, each finite and > 0.
    g : float
        g of the base orbit (> 0).
    rtol : float
        solve_ivp relative tolerance, 1e-13 <= rtol <= 1e-3 (atol = rtol/100 on theta, theta', u).

    Returns
    -------
    ScaleFamilyCheck
    """
    lambdas = np.atleast_1d(np.asarray(lambdas, dtype=float))
    if lambdas.ndim != 1 or not np.all(np.isfinite(lambdas)) or np.any(lambdas <= 0):
        raise ValueError("lambdas must be a 1-D array of finite numbers > 0")
    if not (1e-13 <= rtol <= 1e-3):
        raise ValueError(f"rtol must lie in [1e-13, 1e-3], got {rtol!r}")
    base = planar_orbit(e, g)
    td0 = float(base.theta_dot(0.0))
    xi_base = np.linspace(0.0, base.period, 257)
    w_base, u_base = base.w(xi_base), base.u_d(xi_base)
    out = {k: [] for k in ("g", "energy_ratio", "alpha", "period", "w_error", "u_error")}
    for lam in lambdas:
        g_l = lam * lam * base.g
        sol = _integrate_pendulum(g_l, lam * td0, 1.5 * base.period / lam, rtol)
        ev = sol.t_events[0]
        # libration: theta' = 0 at a quarter and three quarters of the swing -> period from those
        if base.branch == "librating":
            ev = ev[ev > 0.0]
            period = 2.0 * (ev[1] - ev[0])
        else:
            period = ev[0]
        th, thd, ux, uz = sol.sol(np.array([0.0, period]))
        E = 0.5 * thd[1] ** 2 - g_l * math.cos(th[1])  # measured one period on, not the initial value
        alpha_l = (uz[1] - uz[0]) / period  # <w_z> = (u_z(P) - u_z(0)) / P: quadrature by the ODE
        xi_l = xi_base / lam
        y = sol.sol(xi_l)
        w_l = np.stack([np.sin(y[0]), np.zeros_like(y[0]), -np.cos(y[0])])
        u_l = np.stack([y[2], np.zeros_like(y[2]), y[3] - alpha_l * xi_l])
        out["g"].append(g_l)
        out["energy_ratio"].append(E / g_l)
        out["alpha"].append(alpha_l)
        out["period"].append(period)
        out["w_error"].append(float(np.max(np.abs(w_l - w_base))))
        out["u_error"].append(float(np.max(np.abs(lam * u_l - u_base))))
    return ScaleFamilyCheck(e=base.e, lambdas=lambdas, rtol=rtol, **{k: np.array(v) for k, v in out.items()})
