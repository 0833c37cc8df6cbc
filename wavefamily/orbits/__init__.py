"""Periodic orbits by Newton-Krylov shooting and their Floquet multipliers (issue 10).

``core``   the generic solver: :func:`shoot` on any :class:`FlowSystem` (an ODE by fixed-step RK4:
           :class:`ODESystem`), the frozen :class:`PeriodicOrbit`, :class:`OrbitStatus`,
           :func:`floquet_multipliers`

``chain``  the bead chain of a :class:`wavefamily.Scene`: :func:`periodic_orbit`, :class:`ChainSystem`
"""

from wavefamily.orbits.core import (FlowFailed, FlowSystem, ODESystem, OrbitKind, OrbitOptions, OrbitStatus,
                                    PeriodicOrbit, Stability, find_orbit, floquet_multipliers, monodromy_operator,
                                    shoot)

__all__ = ["shoot", "find_orbit", "periodic_orbit", "PeriodicOrbit", "OrbitKind", "OrbitStatus", "OrbitOptions", "Stability",
           "FlowSystem", "ODESystem", "ChainSystem", "FlowFailed", "floquet_multipliers", "monodromy_operator"]


def __getattr__(name):
    if name in ("periodic_orbit", "ChainSystem"):
        from wavefamily.orbits import chain
        return getattr(chain, name)
    raise AttributeError(f"module 'wavefamily.orbits' has no attribute {name!r}")
