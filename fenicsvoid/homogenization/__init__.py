# SPDX-License-Identifier: MIT
"""Effective thermo-mechanical properties of short-fibre composites (spec 04, issue 7).

Two routes to the same quantities:

* analytical mean-field homogenisation, numpy only: tensor notation (:mod:`.tensors`), the Eshelby
  and depolarisation tensors of spheroids (:mod:`.eshelby`), the multiphase Mori–Tanaka–Benveniste
  model with length and orientation averaging (:mod:`.mori_tanaka`), bounds and dilute closed forms
  (:mod:`.bounds`) and the post-processing of averaged fields (:mod:`.effective`: constrained least
  squares for ``C_eff``, engineering constants, CTE, conductivity, density, scalar magnitudes);
* periodic-RVE finite-element homogenisation with dolfinx + dolfinx_mpc (voxel meshes, periodic
  constraints, elasticity, conduction, generator and the ``rve`` scene).

Conventions (spec 04 §0): Voigt order 11, 22, 33, 23, 13, 12 with engineering shear strains at the
I/O edges; all tensor algebra on ``(..., 3, 3, 3, 3)`` arrays or in Mandel notation.

The public functions, classes and constants of the package's modules are also available at package
level, imported on first use (e.g. ``fenicsvoid.homogenization.mori_tanaka_ud``).
"""

from fenicsvoid._exports import lazy_exports

# Submodule → the public names it exports here: the union of the ``__all__`` of the submodules
# other than scene, case and figures (PEP 562 lazy re-export: importing the package imports
# no submodule, hence none of dolfinx, petsc4py, gmsh, dask or matplotlib).
# Left out because a submodule has the same name (the import system binds the submodule to
# the package attribute, and ``from fenicsvoid.homogenization import <module>`` must keep working):
# ``mori_tanaka`` — use ``fenicsvoid.homogenization.mori_tanaka.mori_tanaka``.
# ``voxel_mesh`` — use ``fenicsvoid.homogenization.voxel_mesh.voxel_mesh``.
_MODULES = {
    "bounds": ("compliance_voigt_reuss", "dilute_spheres", "hashin_shtrikman",
        "hashin_shtrikman_conductivity", "maxwell_garnett", "spherical_pores", "voigt_reuss",
        "wiener_bounds"),
    "conduction": ("GRADIENT", "ConductionResult", "solve_conduction"),
    # engineering_constants: effective re-exports tensors' function (the same object);
    # it is listed under tensors, the module that defines it.
    "effective": ("conductivity_from_flux", "constraint_matrix", "cte_from_stress", "density",
        "dispersion", "fit_stiffness", "fit_stiffness_closed_form", "levin_cte",
        "normalise_by_matrix", "orientation_deviation", "relative_deviation", "scalar_magnitudes",
        "specific_heat", "subvolumes"),
    "elasticity": ("DELTA_T", "STRAIN", "ElasticPhase", "MechanicalResult", "rigid_body_modes",
        "soft_void", "solve_mechanics"),
    "eshelby": ("depolarization_spheroid", "eshelby_quadrature", "eshelby_sphere",
        "eshelby_spheroid", "hill_polarization", "shape_factors"),
    "generator": ("GeneratorParameters", "Microstructure", "centred_sphere", "fibre_prism",
        "generate", "laminate", "orientation_sampler"),
    "laminates": ("laminate_conductivity", "laminate_stiffness"),
    "mori_tanaka": ("MTResult", "Phase", "UDResult", "advani_tucker_coefficients", "compliance",
        "dilute_strain_concentration", "matrix_poisson", "mori_tanaka_ud",
        "orientation_average_stiffness", "orientation_average_tensor2", "void_phase",
        "weibull_bins"),
    "periodic": ("BLOCK_RTOL", "SEQUENTIAL_RTOL", "PeriodicSpace", "block_cg", "default_rtol",
        "expected_slave_count", "periodic_space"),
    "tensors": ("VOIGT_INDEX", "VOIGT_PAIRS", "compliance_tensor_to_voigt",
        "compliance_voigt_to_mandel", "compliance_voigt_to_tensor", "ddot42", "ddot44",
        "engineering_constants", "identity2", "identity4_sym", "inv4", "isotropic_conductivity",
        "isotropic_moduli", "isotropic_stiffness", "isotropic_stiffness_kg",
        "isotropic_stiffness_lame", "mandel_to_compliance_voigt", "mandel_to_tensor2",
        "mandel_to_tensor4", "mandel_to_voigt", "projector_deviatoric", "projector_volumetric",
        "rotate_stiffness", "rotate_tensor2", "rotate_tensor4", "stiffness_tensor_to_voigt",
        "stiffness_voigt_to_tensor", "strain_voigt_to_tensor", "stress_voigt_to_tensor",
        "tensor2_to_mandel", "tensor4_to_mandel", "tensor_to_strain_voigt",
        "tensor_to_stress_voigt", "transversely_isotropic_stiffness", "voigt_to_mandel"),
    "voxel_mesh": ("VoxelMesh", "phase_indicators", "volume_fractions"),
}
_SUBMODULES = ("bounds", "case", "conduction", "effective", "elasticity", "eshelby", "figures",
               "generator", "laminates", "mori_tanaka", "periodic", "scene", "tensors",
               "voxel_mesh")
"""Submodules, also imported on first attribute access (``fenicsvoid.homogenization.bounds``)."""

__all__, _EXPORTS, __getattr__, __dir__ = lazy_exports(__name__, _MODULES, _SUBMODULES)
