# SPDX-License-Identifier: MIT
"""Macro deposition flow: planar nozzle, gap and bead with a computed free surface (spec 07).

The public functions, classes and constants of the package's modules are also available at package
level, imported on first use (e.g. ``fenicsvoid.deposition.deposition_mesh``).
"""

import importlib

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
_EXPORTS = {name: module for module, names in _MODULES.items() for name in names}
"""Public name → the submodule (of this package) that defines it."""

_SUBMODULES = ("case", "fields", "figures", "flux", "free_surface", "geometry", "pressure",
               "problems", "scene", "stokes")
"""Submodules, also imported on first attribute access (``fenicsvoid.deposition.fields``)."""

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
