# SPDX-License-Identifier: MIT
"""Multiscale coupling: macro streamlines, the fibre along them, effective domain (spec 07 §2–4).

The public functions, classes and constants of the package's modules are also available at package
level, imported on first use (e.g. ``fenicsvoid.coupling.trace``).
"""

from fenicsvoid._exports import lazy_exports

# Submodule → the public names it exports here: the union of the ``__all__`` of the submodules
# other than scene, case and figures (PEP 562 lazy re-export: importing the package imports
# no submodule, hence none of dolfinx, petsc4py, gmsh, dask or matplotlib).
# Left out because a submodule has the same name (the import system binds the submodule to
# the package attribute, and ``from fenicsvoid.coupling import <module>`` must keep working):
# ``effective_domain`` — use ``fenicsvoid.coupling.effective_domain.effective_domain``.
# ``streamlines`` — use ``fenicsvoid.coupling.streamlines.streamlines``.
_MODULES = {
    "analytic_flows": ("LinearFlow", "PoiseuilleChannel", "SolidRotation"),
    "effective_domain": ("RADIUS_PER_DOMAIN_FACTOR", "STALL_TOLERANCE", "domain_factor_fit",
        "interaction_coefficient", "match_domain_factor", "stall_angle", "stall_angle_fit",
        "steady_angle", "steady_angle_fit"),
    "ensemble": ("FIDELITIES", "fibre_ensemble", "map_streamlines", "response_table", "split",
        "tip_error"),
    "fibre_fem": ("DEFAULT_SIZES", "FibreFEA", "along_streamline_table"),
    "frames": ("FibreHistory", "GradientPath", "default_initial_angles", "fold", "rk4_angles",
        "to_fibre_plane"),
    "gnf_response": ("LOCAL_INDEX_TOLERANCE", "MAX_RATES", "RATE_FLOOR", "ResponseTable",
        "decompose", "strain"),
    "jeffery2d": ("FIBRE_CH7", "along_streamline", "angular_velocity"),
    "nucleation": ("ATMOSPHERIC_PRESSURE", "IF97_TEMPERATURE_RANGE", "MODELS", "critical_pressure",
        "critical_pressure_record", "laplace_pressure", "moisture_critical_pressure",
        "moisture_partial_pressure", "saturation_pressure"),
    "pressure_bounds": ("aggregate", "corner_mask", "critical_margin", "extremes",
        "location_extremes", "margin", "margin_map", "node_margin", "relative_orientation",
        "risk_map", "streamline_summary", "time_below", "void_risk", "windows"),
    "streamlines": ("Seeds", "Streamline", "Trajectory", "feature_labels", "flux_across", "sample",
        "seed_inlet", "trace"),
}
_SUBMODULES = ("analytic_flows", "case", "effective_domain", "ensemble", "fibre_fem", "figures",
               "frames", "gnf_response", "jeffery2d", "nucleation", "pressure_bounds", "scene",
               "streamlines")
"""Submodules, also imported on first attribute access (``fenicsvoid.coupling.analytic_flows``)."""

__all__, _EXPORTS, __getattr__, __dir__ = lazy_exports(__name__, _MODULES, _SUBMODULES)
