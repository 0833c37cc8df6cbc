"""What selects the scale: the reduced (half-line) model of a long rotating filament (issue 13).

* ``linear``: the rotation-reduced planar system about the rotating circle and its spatial
  eigenvalues in closed form (Eqs. S1-S4; docs/selection.md).
* ``halfline``: the tether and free-end regions as half-line BVPs with projected far-field
  conditions; the tether problem has R as an eigenvalue.
* ``approach``: the predicted exponents of R(L) -> R_inf and a guess-free exponential fit.
* ``estimate``: a low-order (Chebyshev-collocation) estimate of R_inf.
* ``helix``: the helical far field (h > 0, alpha = h exactly) and the helical tether problem.
"""

from wavefamily.selection.halfline import (
    HalfLineOptions,
    HalfLineResult,
    HalfLineStatus,
    free_end_problem,
    tether_convergence,
    tether_problem,
)
from wavefamily.selection.helix import HelixTetherResult, helix_tether_branch, helix_tether_problem
from wavefamily.selection.linear import far_field, far_field_matrix, spatial_eigenvalues

__all__ = ["far_field", "far_field_matrix", "spatial_eigenvalues", "tether_problem", "free_end_problem",
           "tether_convergence", "HalfLineOptions", "HalfLineResult", "HalfLineStatus", "helix_tether_problem",
           "helix_tether_branch", "HelixTetherResult"]
