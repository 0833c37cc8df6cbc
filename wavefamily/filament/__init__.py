"""The finite tethered filament: onset of motion (straight-state spectrum, L_c) and the
rigidly rotating states (planar spiral at h = 0, helix for 0 < h < 1) as BVPs in the
co-rotating frame.  See docs/filament.md."""

from wavefamily.filament.onset import (  # noqa: F401
    OnsetResult,
    OnsetStatus,
    critical_length,
    curvature_spectrum,
    onset_function_airy,
    onset_function_collocation,
    straight_spectrum,
)
from wavefamily.filament.rotating import (  # noqa: F401,E402
    RotatingOptions,
    RotatingResult,
    RotatingStatus,
    rotating_filament,
)
from wavefamily.filament.stability import (  # noqa: F401,E402
    PlanarStability,
    RotatingStability,
    helical_stability,
    planar_stability,
    rotating_stability,
)
