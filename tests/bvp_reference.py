"""Independent reference values for the BVP tests (no code from wavefamily).

* alpha_planar_ref(e): alpha = <w_z> = -<cos theta> of the planar pendulum (Eq.
  avependulumcostheta; theta from -k, w_z = -cos theta) by mpmath tanh-sinh quadrature at
  30 digits of the time average  int cos(theta) dt / int dt,  dt = dtheta / sqrt(2 g (e + cos theta)).
  Librating (-1 < e < 1): substitution sin(theta/2) = k sin(phi), k^2 = (1 + e)/2, which
  removes the turning-point singularity:  <cos theta> = int_0^{pi/2} (1 - 2 k^2 sin^2 phi) /
  sqrt(1 - k^2 sin^2 phi) dphi / int_0^{pi/2} dphi / sqrt(1 - k^2 sin^2 phi).
  Rotating (e > 1): the integrals over theta in [0, pi] directly (smooth integrand).
  This is quadrature, not the paper's elliptic closed forms.
* bratu_fold(): the fold of u'' + lam e^u = 0, u(0) = u(1) = 0.  The exact solutions are
  u = -2 ln(cosh((x - 1/2) th / 2) / cosh(th / 4)) with lam = th^2 / (2 cosh^2(th / 4));
  d lam / d th = 0 gives th tanh(th / 4) = 4, solved by mpmath.findroot at 30 digits.
``scripts/bvp_reference.py`` prints these values.
"""

import functools

import mpmath as mp

DPS = 30


def alpha_planar_ref(e) -> float:
    """alpha at E/g = e (float), 30-digit quadrature rounded to a double (cached: the planar
    branch tests ask for the same points several times)."""
    return _alpha_planar_ref(float(e))


@functools.lru_cache(maxsize=4096)
def _alpha_planar_ref(e: float) -> float:
    with mp.workdps(DPS):
        e = mp.mpf(e)
        if -1 < e < 1:
            k2 = (1 + e) / 2
            num = mp.quad(lambda f: (1 - 2 * k2 * mp.sin(f) ** 2) / mp.sqrt(1 - k2 * mp.sin(f) ** 2), [0, mp.pi / 2])
            den = mp.quad(lambda f: 1 / mp.sqrt(1 - k2 * mp.sin(f) ** 2), [0, mp.pi / 2])
        elif e > 1:
            num = mp.quad(lambda t: mp.cos(t) / mp.sqrt(e + mp.cos(t)), [0, mp.pi / 2, mp.pi])
            den = mp.quad(lambda t: 1 / mp.sqrt(e + mp.cos(t)), [0, mp.pi / 2, mp.pi])
        else:
            raise ValueError("e must be in (-1, 1) or > 1")
        return float(-num / den)


def bratu_fold():
    """(lam_c, u_max at the fold) of the 1-D Bratu problem."""
    with mp.workdps(DPS):
        th = mp.findroot(lambda t: t * mp.tanh(t / 4) - 4, 4.8)
        lam = th ** 2 / (2 * mp.cosh(th / 4) ** 2)
        umax = 2 * mp.log(mp.cosh(th / 4))
        return float(lam), float(umax)
