# SPDX-License-Identifier: MIT
"""Single rigid fibre in Newtonian and shear-thinning Stokes flow, by FEA (spec 05 §5–9).

The public functions, classes and constants of the package's modules are also available at package
level, imported on first use (e.g. ``fenicsvoid.fibre.particle_mesh``).
"""

import importlib

# Submodule → the public names it exports here: the union of the ``__all__`` of the submodules
# other than scene, case and figures (PEP 562 lazy re-export: importing the package imports
# no submodule, hence none of dolfinx, petsc4py, gmsh, dask or matplotlib).
_MODULES = {
    "convergence": ("FACTORS", "ORDER_RANGE", "Richardson", "TipEstimate", "estimate", "richardson",
        "tip_refined", "transfer"),
    "flows": ("check_flow", "flow_gradients"),
    "geometry": ("FAR_FIELD", "FLUID", "PARTICLE", "MeshSizes", "ParticleMesh", "cylinder_in_ball",
        "ellipse_in_disk", "particle_mesh", "spheroid_in_ball"),
    "motion": ("Orbit", "integrate", "nearest_rotation"),
    "stokes": ("FROZEN_LU_OPTIONS", "LINEAR_SOLVERS", "PRESSURE_MASS_OPTIONS", "NonlinearStokes",
        "ScaledLaw", "StokesProblem", "Superposition", "SurfaceTraction", "block_solver",
        "far_field_basis", "rigid_modes", "rigid_near_nullspace", "velocity_index_sets"),
    "tip": ("CAP", "TipFit"),
}
_EXPORTS = {name: module for module, names in _MODULES.items() for name in names}
"""Public name → the submodule (of this package) that defines it."""

_SUBMODULES = ("case", "convergence", "figures", "flows", "geometry", "motion", "scene", "stokes",
               "tip")
"""Submodules, also imported on first attribute access (``fenicsvoid.fibre.convergence``)."""

__all__ = sorted(_EXPORTS)

if len(_EXPORTS) != sum(map(len, _MODULES.values())):  # never shadow silently
    raise ImportError(f"{__name__}: a public name is listed under two submodules")


def __getattr__(name):
    """A public name or a submodule, imported on first use (PEP 562)."""
    module = _EXPORTS.get(name)
    if module is not None:
        value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
        globals()[name] = value
        return value
    if name in _SUBMODULES:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    """The public names, the submodules and the module's globals, sorted."""
    return sorted({*__all__, *_SUBMODULES, *globals()})
