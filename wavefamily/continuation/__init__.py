"""Pseudo-arclength continuation on top of ``scipy.integrate.solve_bvp``.

General part (any solve_bvp problem with a continuation parameter among its unknown
parameters; the problem interface is documented in :mod:`wavefamily.continuation.driver`):
:class:`ContinuationProblem`, :func:`continuation`, :class:`ContinuationOptions`,
:class:`Branch`, :class:`SpecialPoint`, :func:`check_branch`.

The one pseudo-arclength core is :mod:`wavefamily.continuation.core` (``core.run(kind, ...)``, the
problem-kind protocol); problem kinds: :class:`BVPKind` (solve_bvp, used by :func:`continuation`),
periodic orbits (:func:`continue_orbit_branch`, :func:`switch_branch`, :class:`OrbitKindProblem`
in :mod:`wavefamily.continuation.orbits`) and the rotating-state BVP (``filament.continuation``).
See docs/continuation.md.

Travelling-wave families (Eq. sphericalmotion, :mod:`wavefamily.bvp`):
:func:`trace_alpha_branch` (planar branches alpha(E/g)), :func:`trace_family` (helix and
(p, q) families in alpha) and :func:`alpha_vs_e_points` (BVP points for Fig. AlphaVsE).
"""

from wavefamily.continuation.branch import Branch, ContinuationStatus, SpecialPoint, check_branch
from wavefamily.continuation.driver import BVPKind, ContinuationProblem, continuation, remesh, solve_fixed
from wavefamily.continuation.options import ContinuationOptions

__all__ = ["Branch", "ContinuationStatus", "SpecialPoint", "check_branch", "ContinuationProblem", "BVPKind",
           "continuation", "remesh", "solve_fixed", "ContinuationOptions", "trace_alpha_branch",
           "trace_family", "alpha_vs_e_points", "continue_orbit_branch", "switch_branch", "OrbitKindProblem"]

_WAVES = ("trace_alpha_branch", "trace_family", "alpha_vs_e_points")
_ORBITS = ("continue_orbit_branch", "switch_branch", "OrbitKindProblem")


def __getattr__(name):
    # the wave-specific functions import wavefamily.bvp; load them only when used
    if name in _WAVES:
        from wavefamily.continuation import waves

        return getattr(waves, name)
    if name in _ORBITS:
        from wavefamily.continuation import orbits

        return getattr(orbits, name)
    raise AttributeError(f"module 'wavefamily.continuation' has no attribute {name!r}")


# ``wavefamily.continuation`` names both this subpackage and its driver function (the top-level
# export ``wf.continuation(problem, ...)``).  Importing the subpackage rebinds the attribute
# ``wavefamily.continuation`` to the module, so the module itself must be callable: calling it is
# calling :func:`continuation`, whichever of the two a user's ``wf.continuation`` currently is.
import sys as _sys
import types as _types


class _CallableModule(_types.ModuleType):
    def __call__(self, *args, **kwargs):
        return continuation(*args, **kwargs)


_sys.modules[__name__].__class__ = _CallableModule
