# SPDX-License-Identifier: MIT
"""Macro deposition flow: planar nozzle, gap and bead with a computed free surface (spec 07).

The public functions, classes and constants of the package's modules are also available at package
level, imported on first use (e.g. ``fenicsvoid.deposition.deposition_mesh``).
"""

from fenicsvoid._exports import lazy_exports

# Submodule → the public names it exports here: the union of the ``__all__`` of the submodules
# other than scene, case and figures (PEP 562 lazy re-export: importing the package imports
# no submodule, hence none of dolfinx, petsc4py, gmsh, dask or matplotlib).
_MODULES = {
    "fields": ("MacroFlow", "evaluate_functions", "project_gradient"),
    "flux": ("kinematic_outside", "section_fluxes"),
    "free_surface": ("FreeSurfaceError", "Surface", "iterate", "polyline_flux", "stream_function",
        "surface_vertices"),
    "geometry": ("EXIT", "FLUID", "FREE", "INLET", "OUTLET", "SUBSTRATE", "SYMMETRY", "WALL",
        "FlowMesh", "MeshSizes", "NozzleGeometry", "channel_mesh", "deposition_mesh", "swell_mesh"),
    "pressure": ("SECTIONS", "lubrication_drops", "section_pressures"),
    "problems": ("channel_flow", "deposition_flow", "swell_flow"),
    "stokes": ("DirichletData", "NavierSlip", "StokesFlow", "developed_profile",
        "power_law_poiseuille"),
}
_SUBMODULES = ("case", "fields", "figures", "flux", "free_surface", "geometry", "pressure",
               "problems", "scene", "stokes")
"""Submodules, also imported on first attribute access (``fenicsvoid.deposition.fields``)."""

__all__, _EXPORTS, __getattr__, __dir__ = lazy_exports(__name__, _MODULES, _SUBMODULES)
