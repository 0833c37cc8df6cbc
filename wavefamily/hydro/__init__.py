"""Hydrodynamic interactions of beads: the RPY mobility (free space and above a no-slip wall) and
the fluid velocity the bead forces drive (regularised Stokeslets + Blake images), with tracers.

See docs/forest.md.
"""

from wavefamily.hydro.rpy import mobility, mobility_times, self_mobility_wall
from wavefamily.hydro.flow import fluid_velocity, advect_tracers, TracerResult

__all__ = ["mobility", "mobility_times", "self_mobility_wall", "fluid_velocity", "advect_tracers", "TracerResult"]
