"""Dynamical-systems diagnostics of the chain and of any flow map (issue 11).

``lyapunov``
    :func:`lyapunov`, the k largest Lyapunov exponents by tangent propagation and QR
    re-orthonormalisation (Benettin et al. 1980; Shimada & Nagashima 1979), on a
    :class:`wavefamily.orbits.FlowSystem` or a :class:`wavefamily.Scene`

``diagnostics``
    :func:`poincare_section`, :func:`tip_spectrum`, :func:`tip_series`
"""

from wavefamily.dynamics.lyapunov import LyapunovResult, LyapunovStatus, lyapunov

__all__ = ["lyapunov", "LyapunovResult", "LyapunovStatus", "poincare_section", "tip_spectrum", "tip_series",
           "PoincareSection", "TipSpectrum"]


def __getattr__(name):
    if name in ("poincare_section", "tip_spectrum", "tip_series", "PoincareSection", "TipSpectrum"):
        from wavefamily.dynamics import diagnostics
        return getattr(diagnostics, name)
    raise AttributeError(f"module 'wavefamily.dynamics' has no attribute {name!r}")
