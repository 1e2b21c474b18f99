# SPDX-License-Identifier: MIT
"""A fibre in the lubrication flow of a centre-gated disk (spec 05 §4, Appendix B.6).

Modules: ``flow`` (the radial lubrication flow between the plates, (B.30)–(B.31)),
``fibre_pressure`` (Jeffery's surface pressure of a fibre at any point of the gap: its minimum
over orientations, the dissertation's grid check, trajectories from the gate), ``scene`` (the
``scene = "gated_disk"`` driver).

The public functions, classes and constants of the package's modules are also available at package
level, imported on first use (e.g. ``fenicsvoid.gated_disk.minimum_map``).
"""

from fenicsvoid._exports import lazy_exports

# Submodule → the public names it exports here (PEP 562 lazy re-export: importing the package
# imports no submodule).
_MODULES = {
    "fibre_pressure": ("PressureMap", "Trajectory", "grid_minimum", "minimum_map",
        "tip_coefficient", "trajectory"),
    "flow": ("gap_pressure_drop", "mean_velocity", "radial_velocity", "transit_time", "velocity",
        "velocity_gradient"),
}
_SUBMODULES = ("case", "fibre_pressure", "figures", "flow", "scene")
"""Submodules, also imported on first attribute access (``fenicsvoid.gated_disk.flow``)."""

__all__, _EXPORTS, __getattr__, __dir__ = lazy_exports(__name__, _MODULES, _SUBMODULES)
