"""The travelling-wave BVP (Eq. sphericalmotion with Eq. alpha_constraint) for solve_bvp.

:func:`solve_wave` solves one wave of a family ("librating", "rotating", "helix", "p/q") at
prescribed alpha or E/g and returns a frozen :class:`WaveSolution`; the formulation (states,
tension elimination, unfolding, phase conditions) is documented in
:mod:`wavefamily.bvp.problem`; :mod:`wavefamily.bvp.shapes` reconstructs the filament
u(sigma) (Eq. travelling); :mod:`wavefamily.bvp.fourier` is the periodic Fourier collocation of
the planar waves (the default corrector of ``trace_alpha_branch``).
"""

from wavefamily.bvp.problem import FAMILIES, WaveFamily, parse_family, wave_bc, wave_rhs
from wavefamily.bvp.solve import (WaveOptions, WaveSolution, WaveStatus, shooting_jacobian, solve_wave,
                                  wave_continuation_problem, wave_diagnostics)

# Order of the discretisation: solve_bvp's collocation (Kierzenka & Shampine 2001) is a
# 4th-order method (C^1 cubic, 3-point Lobatto); tests/test_bvp.py measures the slope.
ORDER = 4

__all__ = ["ORDER", "FAMILIES", "WaveFamily", "parse_family", "wave_bc", "wave_rhs", "WaveOptions", "WaveSolution",
           "WaveStatus", "shooting_jacobian", "solve_wave", "wave_continuation_problem", "wave_diagnostics"]
