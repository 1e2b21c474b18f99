# SPDX-License-Identifier: MIT
"""Fibre-orientation tensors: closures, evolution models and the exact-Jacobian Newton solver.

Spec 06 (steady-state orientation tensor by Newton–Raphson). Modules:

* ``closures`` — closure approximations ``A4(a)`` with exact directional derivatives ``dA4[E]``
  (spec §3–§5), and the closure registry;
* ``eigen`` — sorted eigen-decomposition of ``a`` and its exact derivatives (spec §4, App. C.1);
* ``models`` — orientation models ``F(a) = Da/Dt`` and their directional derivatives (spec §2);
* ``newton`` — batched Newton–Raphson for the steady state ``F(a) = 0`` (spec §6);
* ``reduced`` — the fast residual and exact Jacobian of Jeffery/FT/SRF and RSC in the Newton
  unknowns (flow part built once per point, closure only contracted: ``Closure.contract``);
* ``transient`` — time integration of the same models, the reference for Newton (spec §7);
* ``interaction`` — fibre-interaction coefficient and preferred-angle relations (spec §8, Ch. 7);
* ``scene`` — the ``scene = "orientation"`` driver.

Tensors are numpy arrays ``(..., 3, 3)`` (or ``(..., 2, 2)`` for planar closures) that broadcast
over leading axes.

The public functions, classes and constants of the package's modules are also available at package
level, imported on first use (e.g. ``fenicsvoid.orientation.model``).
"""

from fenicsvoid._exports import lazy_exports

# Submodule → the public names it exports here: the union of the ``__all__`` of the submodules
# other than scene, case and figures (PEP 562 lazy re-export: importing the package imports
# no submodule, hence none of dolfinx, petsc4py, gmsh, dask or matplotlib).
# Name collision: FD_STEP is models.FD_STEP (the step of the models' central-difference
# fallback, 1e-7); closures.FD_STEP (1e-6, the closures' fallback) stays
# ``fenicsvoid.orientation.closures.FD_STEP``.
_MODULES = {
    "closures": ("ALIASES", "AMBIGUOUS", "CLOSURES", "CODE_IDS", "SYMMETRY_TOL", "TRACE_TOL",
        "BetaFormClosure", "Closure", "ClosureContraction", "ClosureDerivative",
        "DegenerateSpectrumWarning", "IBOFClosure", "OrthotropicClosure", "closure"),
    "eigen": ("FAST_EIGH_GAP", "GAP_TOL", "EigenDerivative", "eigen_derivatives", "eigenvalue_gap",
        "fast_eigh", "fast_eigvalsh", "fast_smallest_eigenvector", "inverse_gaps", "sorted_eigh"),
    "interaction": ("R_E_CH7", "EmbeddedClosure", "bay_interaction_coefficient", "steady_angle",
        "steady_angle_fit"),
    "models": ("ARD", "ARDRSC", "COMMON_PARAMETERS", "DIFFUSIONS", "FD_STEP", "GAP_TOLERANCE",
        "MODELS", "MRD", "NEM", "RPR", "RSC", "SRF", "Diffusion", "Dz", "Flow", "FolgarTucker",
        "IsotropicARD", "Jeffery", "Linearisation", "OrientationModel", "PhelpsTucker",
        "PrincipalARD", "Spectrum", "WangPhelpsTucker", "jeffery_vector_jacobian",
        "jeffery_vector_rate", "model", "model_parameters", "shape_factor_from_aspect_ratio",
        "spectrum"),
    "newton": ("GUESSES", "PAPER_AXES", "PHYSICAL_TOLERANCE", "SINGULAR_CONDITION", "STATUSES",
        "SteadyState", "basis", "batched_solve", "from_paper_frame", "from_unknowns",
        "jeffery_blend_guess", "jeffery_direction", "jeffery_vector_steady", "off_degeneracy",
        "steady_state", "table_6_16_guess", "to_paper_frame", "to_unknowns"),
    "reduced": ("ReducedFT", "ReducedRSC"),
    "transient": ("Transient", "integrate", "long_time_state", "rk4"),
}
_SUBMODULES = ("case", "closures", "eigen", "figures", "interaction", "models", "newton", "reduced",
               "scene", "transient")
"""Submodules, also imported on first attribute access (``fenicsvoid.orientation.closures``)."""

__all__, _EXPORTS, __getattr__, __dir__ = lazy_exports(__name__, _MODULES, _SUBMODULES)
