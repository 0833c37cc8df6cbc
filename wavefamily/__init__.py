"""wavefamily: travelling waves of a tethered elastic filament driven by motors.

Reproduces and extends J. M. Deutsch, M. E. Brunner and W. M. Saxton, "Analysis of
microtubule motion due to drag from kinesin walkers" (the paper in
``../shared/paper/deutsch-brunner-saxton.tex``).  Names follow the paper's symbols:
``alpha`` is <w_z> (Eq. alpha_constraint), ``e`` or ``energy_ratio`` is E/g, ``g`` the
gravity-like integration constant of Eq. sphericalmotion, ``h`` the dimensionless flow,
``Rc`` the radius of curvature R_c' and ``P`` the period P', all in the paper's
dimensionless units (Eqs. rescale, scaling) unless a name says otherwise.

The public API is re-exported here lazily: importing ``wavefamily`` does no work and
imports no submodule until a name is used.
"""

from importlib import import_module as _import_module

__version__ = "0.8.0"  # the one place (pyproject reads it); semantic versioning, see CHANGELOG.md

# public name -> submodule that defines it.  One place, so that `dir(wavefamily)` and the
# docs agree with what is importable.
_EXPORTS = {
    # closed-form planar branches (Sec. Two Dimensional Solutions)
    "alpha": "wavefamily.pendulum",
    "alpha_mp": "wavefamily.pendulum",
    "energy_ratio": "wavefamily.pendulum",
    "PlanarOrbit": "wavefamily.pendulum",
    "planar_orbit": "wavefamily.pendulum",
    "scale_family": "wavefamily.pendulum",
    # helices (Sec. Circular Orbits)
    "helix_period": "wavefamily.helix",
    "Helix": "wavefamily.helix",
    # travelling-wave BVP and continuation
    "solve_wave": "wavefamily.bvp",
    "WaveSolution": "wavefamily.bvp",
    "trace_alpha_branch": "wavefamily.continuation",
    "continuation": "wavefamily.continuation",
    "ContinuationOptions": "wavefamily.continuation",
    "Branch": "wavefamily.continuation",
    # the finite filament
    "critical_length": "wavefamily.filament",
    "rotating_filament": "wavefamily.filament",
    # the bead chain and scenes
    "Scene": "wavefamily.scene",
    "paper_scene": "wavefamily.scene",
    "simulate": "wavefamily.chain",
    # periodic orbits of the chain and their Floquet multipliers (Newton-Krylov shooting)
    "periodic_orbit": "wavefamily.orbits",
    "PeriodicOrbit": "wavefamily.orbits",
    # Lyapunov exponents and chaos diagnostics (issue 11)
    "lyapunov": "wavefamily.dynamics",
    # errors shared by every solver
    "SolverError": "wavefamily.errors",
}

__all__ = sorted(_EXPORTS) + ["units", "__version__"]


def __getattr__(name):
    if name == "units":
        return _import_module("wavefamily.units")
    try:
        module = _EXPORTS[name]
    except KeyError:
        raise AttributeError(f"module 'wavefamily' has no attribute {name!r}") from None
    value = getattr(_import_module(module), name)
    globals()[name] = value  # cache: the next lookup is a plain attribute
    return value


def __dir__():
    return __all__
