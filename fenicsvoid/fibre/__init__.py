# SPDX-License-Identifier: MIT
"""Single rigid fibre in Newtonian and shear-thinning Stokes flow, by FEA (spec 05 §5–9).

The public functions, classes and constants of the package's modules are also available at package
level, imported on first use (e.g. ``fenicsvoid.fibre.particle_mesh``).
"""

from fenicsvoid._exports import lazy_exports

# Submodule → the public names it exports here: the union of the ``__all__`` of the submodules
# other than scene, case and figures (PEP 562 lazy re-export: importing the package imports
# no submodule, hence none of dolfinx, petsc4py, gmsh, dask or matplotlib).
_MODULES = {
    "convergence": ("FACTORS", "ORDER_RANGE", "Richardson", "TipEstimate", "estimate", "richardson",
        "tip_refined", "transfer"),
    "flows": ("check_flow", "flow_gradients"),
    "geometry": ("FAR_FIELD", "FLUID", "PARTICLE", "MeshSizes", "ParticleMesh", "cylinder_in_ball",
        "cylinder_in_disk", "ellipse_in_disk", "outline_2d", "particle_mesh", "spheroid_in_ball"),
    "motion": ("Orbit", "integrate", "nearest_rotation"),
    "planar": ("FINE", "PlanarInfo", "RateSeries", "planar_orbit", "planar_reason"),
    "stokes": ("FROZEN_LU_OPTIONS", "LINEAR_SOLVERS", "PRESSURE_MASS_OPTIONS", "NonlinearStokes",
        "ScaledLaw", "StokesProblem", "Superposition", "SurfaceTraction", "block_solver",
        "far_field_basis", "rigid_modes", "rigid_near_nullspace", "velocity_index_sets"),
    "tip": ("CAP", "TipFit"),
}
_SUBMODULES = ("case", "convergence", "figures", "flows", "geometry", "motion", "planar", "scene",
               "stokes", "tip")
"""Submodules, also imported on first attribute access (``fenicsvoid.fibre.convergence``)."""

__all__, _EXPORTS, __getattr__, __dir__ = lazy_exports(__name__, _MODULES, _SUBMODULES)
