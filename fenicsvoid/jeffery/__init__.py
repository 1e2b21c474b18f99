# SPDX-License-Identifier: MIT
"""Jeffery's analytic solution for a rigid ellipsoid in a linear Newtonian flow (spec 05 §2–4).

Modules: ``orbits`` (rotation, periods, stall), ``integrals`` (Jeffery's constants),
``pressure`` (surface and field pressure), ``optimise`` (pressure minimisation over surface point
and orientation), ``scene`` (the ``scene = "jeffery"`` driver).

The public functions, classes and constants of the package's modules are also available at package
level, imported on first use (e.g. ``fenicsvoid.jeffery.orbit``).
"""

from fenicsvoid._exports import lazy_exports

# Submodule → the public names it exports here: the union of the ``__all__`` of the submodules
# other than scene, case and figures (PEP 562 lazy re-export: importing the package imports
# no submodule, hence none of dolfinx, petsc4py, gmsh, dask or matplotlib).
# Left out because a submodule has the same name (the import system binds the submodule to
# the package attribute, and ``from fenicsvoid.jeffery import <module>`` must keep working):
# ``velocity`` — use ``fenicsvoid.jeffery.velocity.velocity``.
_MODULES = {
    "integrals": ("JefferyIntegrals", "chi", "chi_derivatives", "delta", "jeffery_integrals",
        "thesis_upper", "validate_axes"),
    "optimise": ("AnalyticMinimum", "ExactMinimum", "PressureMinimum", "analytic_minimum",
        "canonical_start", "exact_minimum", "minimise_pressure", "pressure_objective",
        "pressure_value", "rotation_matrix_ad"),
    "orbits": ("DEFAULT_STALL_TOLERANCE", "METHODS", "FlowRegime", "Orbit", "ShearExtension",
        "angular_velocity", "classify", "closed_form_angles", "critical_D",
        "critical_shear_to_extension", "direction_rate", "euler_rates", "half_period",
        "integrate_direction", "integrate_rotation", "jeffery_matrix", "measured_period",
        "onset_angle", "orbit", "orbit_constant", "planar_angular_velocity", "planar_rotation",
        "shape_coefficients", "shape_factor", "shear_extension_parameters", "spheroid_semi_axes",
        "stall_angle", "stall_orientation_newton", "stall_time", "stalls", "tumbling_period"),
    "pressure": ("EllipseExtrema", "SurfaceExtrema", "coefficient_matrix",
        "ellipse_pressure_extrema", "ellipse_surface_pressure", "ellipsoidal_lambda",
        "field_pressure", "pressure_coefficients", "pressure_scale", "spheroid_tip_pressure",
        "surface_pressure", "surface_pressure_extrema", "tip_pressure"),
    "velocity": ("SURFACE_RTOL", "TRACE_RTOL", "VelocityCoefficients", "disturbance_velocity",
        "velocity_coefficients"),
}
_SUBMODULES = ("case", "figures", "integrals", "optimise", "orbits", "pressure", "scene",
               "velocity")
"""Submodules, also imported on first attribute access (``fenicsvoid.jeffery.integrals``)."""

__all__, _EXPORTS, __getattr__, __dir__ = lazy_exports(__name__, _MODULES, _SUBMODULES)
