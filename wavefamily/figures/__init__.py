"""One module per figure (paper figures and the package's additions); see ``_framework``.

``FIGURES`` lists them in report order; ``GROUPS`` names sets for ``wavefamily figures NAME``.
A module listed here that does not exist yet is reported as missing, not skipped silently.
"""

FIGURES = [
    # paper figures
    "wavefamily.figures.prolate",            # Fig. prolate                       (issue: analytic core)
    "wavefamily.figures.alpha_vs_e",         # Fig. AlphaVsE                      (analytic core + BVP)
    "wavefamily.figures.rad_curv_vs_h",      # Fig. RadCurvVSh                    (chain)
    "wavefamily.figures.period_vs_h",        # Fig. PeriodVSh (a), (b)            (chain)
    "wavefamily.figures.wall_period_vs_h",   # Fig. WallPeriodVSh                 (chain)
    "wavefamily.figures.r_vs_l",             # Fig. RvsL (a), (b)                 (filament BVP + chain)
    # additions
    "wavefamily.figures.wave_shapes",        # BVP travelling waves: planar, helix, (p, q)
    "wavefamily.figures.onset",              # spectrum of the straight filament, L_c
    "wavefamily.figures.helical_branch",     # rotating-state BVP, Rc_mid(h), P'(h)
    "wavefamily.figures.chain_convergence",  # chain -> continuum as N grows
    "wavefamily.figures.selection",          # what selects the scale: the tether half-line problem
    "wavefamily.figures.work_precision",     # error against wall time, every method, one run
    "wavefamily.figures.obstacles_chaos",    # lambda_max near a post / among posts (issue 11)
    "wavefamily.figures.wall_multipliers",   # Floquet multipliers of the wall orbits along h (issue 10)
    "wavefamily.figures.wall_nearly_flat",   # the wall's nearly flat states: orbits, approach, window test (10, 11)
    "wavefamily.figures.forest_flow",        # flow driven by one filament and a small forest, tracer MSD (issue 12)
    "wavefamily.figures.forest_states",      # collective states of a forest against density, animation (issue 12)
    "wavefamily.figures.hydro_alpha",        # alpha(h), Rc', P' above the wall: local drag, RFT, RPY (issue 12)
]

GROUPS = {
    "alpha": ["prolate", "alpha_vs_e"],
    "paper": ["prolate", "alpha_vs_e", "rad_curv_vs_h", "period_vs_h", "wall_period_vs_h", "r_vs_l"],
}


def short_name(module: str) -> str:
    return module.rsplit(".", 1)[1]
