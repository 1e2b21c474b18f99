# SPDX-License-Identifier: MIT
"""The conventions of each scene's results, as ``summary.json`` states them (``conventions``).

A number without its frame, index order or scaling is a guess for whoever reads it. Every run's
summary carries, under ``conventions``, the frame of every tensor, vector and angle it reports,
the Voigt order and shear scaling of the stiffness, and the sign and scale of pressures. The
statements are built from the constants the code computes with (:data:`VOIGT_ORDER` from
:data:`fenicsvoid.homogenization.tensors.VOIGT_PAIRS`, the frames of
:data:`fenicsvoid.kinematics.FRAMES`), so they cannot drift from it.
"""

from fenicsvoid import kinematics

__all__ = ["VOIGT_ORDER", "of_case"]

def _voigt_order():
    from fenicsvoid.homogenization.tensors import VOIGT_PAIRS

    return [f"{i + 1}{j + 1}" for i, j in VOIGT_PAIRS]


VOIGT_ORDER = _voigt_order()
"""Voigt order of ``C_eff``, ``C_full`` and the RVE's stress and strain vectors: 11, 22, 33,
23, 13, 12 (eq. 4.17). fiberpy and some FE codes order 11, 22, 33, 12, 23, 13: permute before
comparing."""

_FLOW = ("L_ij = dv_i/dx_j (eq. 5.8); gamma_c = sqrt(2 Γ:Γ) with Γ = (L + Lᵀ)/2; "
         "simple shear SS is v3 = γ̇ X2 in the dissertation frame (flow X3, gradient X2, "
         "vorticity X1; spec 05 §1)")
_FIELD = "the field frame: simple shear v1 = γ̇ x2 (flow x1, gradient x2, vorticity x3)"
_EULER = ("Euler angles (φ, θ, ψ) of spec 05 §1 in the dissertation frame: X = Z x with "
          "Z = R1(φ) R3(θ) R1(ψ); the particle axis p = Z e1 = (cos θ, sin θ cos φ, "
          "sin θ sin φ)")
_PRESSURE = ("pressures are absolute: p0 + the Stokes pressure, p0 = [fluid] "
             "reference_pressure, Pa; pbar = (p − p0)/(μ γ̇_c) (eq. 5.126), dimensionless, "
             "μ the (reference) viscosity")


def _particle(dim, frame):
    planar = ("2D: the ellipse moves in the (X2, X3) plane; φ is measured from the gradient "
              "axis X2 towards the flow axis X3")
    return {
        "frame": frame,
        "flow": (_FIELD + ": the custom L, [particle] direction and the reported directions "
                 "(principal_direction, stable_direction, p_opt_direction); computed in "
                 "the dissertation frame, " + _FLOW) if frame == "field" else _FLOW,
        "angles": _EULER if dim == 3 else planar,
        "surface_points": "x_min, x_p_surface_min, p_opt_location: in the particle's own "
                          "frame (local x1 along its axis), m",
        "pressure": _PRESSURE,
    }


def _orientation(case):
    frame = case.flow.frame
    where = _FIELD if frame == "field" else _FLOW
    return {
        "frame": frame,
        "flow": where,
        "tensors": "a_ij = <p_i p_j> (trace 1) in the case's frame: a_steady, a_mean, "
                   "a_steady.npy, points.csv and history.csv",
        "angle_in_plane": "angle of the principal direction in the flow–gradient plane, from "
                          "the flow axis towards the gradient axis, folded into (−π/2, π/2]",
        "rotation_to_field": kinematics.FIELD_ROTATION.tolist() if frame == "dissertation"
        else None,
    }


def _rve():
    return {
        "frame": "the voxel array's axes: x1, x2, x3 = labels[i, j, k] axes 0, 1, 2",
        "voigt_order": VOIGT_ORDER,
        "shear": "engineering shear strains γ_ij = 2 ε_ij in the strain vector; C_eff maps "
                 "(ε11, ε22, ε33, γ23, γ13, γ12) to (σ11, σ22, σ33, σ23, σ13, σ12), Pa",
        "tensors": "cte (1/K) and conductivity (W/(m K)) are 3×3 in the same frame",
        "engineering_constants": "E_i, G_ij, nu_ij from the compliance of C_eff "
                                 "(eq. 4.21), nu_ij = −ε_j/ε_i under σ_i",
    }


def _microct():
    return {
        "frame": "physical (x, y, z) of spec 03 §2: z along the print direction, y normal to "
                 "the bed, x across the bead width; [volume] axes maps the array axes onto it",
        "tensors": "orientation tensors a_ij (Eq. 3.5) in the physical frame, trace 1",
        "tables": "per-object tables: positions and lengths in voxels of the array "
                  "(index frame) unless a column says m",
    }


def _deposition():
    return {
        "frame": "the deposition frame of spec 07 §9.5: x along the substrate (+x its motion), "
                 "y up, the substrate at y = 0, the nozzle axis at x = 0",
        "units": "SI in summary.json and the fields (the solver works in mm)",
        "pressure": "Pa: the Stokes pressure, zero gauge at the traction-free free surface "
                    "(atmospheric), plus [fluid] reference_pressure",
    }


def _gated_disk():
    return {
        "frame": "Cartesian at the fibre's azimuth: x1 radial (outwards from the gate), x2 "
                 "azimuthal, x3 across the gap; z = 0 the mid-plane, z = h a wall",
        "heights": "z/h, dimensionless, in [0, 1] (the flow is symmetric about the mid-plane)",
        "pressure": "p̄ = (p − p0)/(μ γ̇_c) with the local γ̇_c = sqrt(2Γ:Γ) and p0 the local "
                    "lubrication pressure (B.50); p_* in Pa",
        "directions": "unit fibre axes in the frame above, sign chosen with p1 ≥ 0",
    }


def of_case(case):
    """The ``conventions`` entry of a case's summary (a JSON-ready dict), or None."""
    scene = case.scene
    if scene in ("jeffery", "fibre"):
        dim = 2 if getattr(case.particle, "shape", "spheroid") == "ellipse" else 3
        return _particle(dim, case.flow.frame)
    if scene == "orientation":
        return _orientation(case)
    if scene == "rve":
        return _rve()
    if scene == "microct":
        return _microct()
    if scene == "deposition":
        return _deposition()
    if scene == "multiscale":
        doc = _deposition()
        doc["fibres"] = ("the fibre along each streamline is planar in the (x, y) plane of the "
                         "flow; its pressures are those of the Jeffery/FEA path, Pa")
        return doc
    if scene == "gated_disk":
        return _gated_disk()
    return None
