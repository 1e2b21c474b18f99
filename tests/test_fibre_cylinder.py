# SPDX-License-Identifier: MIT
"""2D cylinders with rounded corners (spec 05 §5 "Cylinder"): geometry, where the pressure sits."""

import math

from mpi4py import MPI

import numpy as np
import pytest

from fenicsvoid import kinematics
from fenicsvoid.fibre import geometry, stokes
from fenicsvoid.jeffery import orbits

SHEAR = kinematics.in_plane_gradient(kinematics.velocity_gradient("SS"))
COARSE = geometry.MeshSizes(tip=0.04, surface=0.15, far=3.0, growth=0.3)


def _local(phi):
    return kinematics.local_gradient(SHEAR, orbits.planar_rotation(phi))


def _area(pm):
    import dolfinx
    import ufl

    one = dolfinx.fem.Constant(pm.mesh, 1.0)
    local = dolfinx.fem.assemble_scalar(dolfinx.fem.form(one * ufl.dx(domain=pm.mesh)))
    return pm.mesh.comm.allreduce(local, op=MPI.SUM)


@pytest.mark.parametrize("fillet", [1.0, 0.3])
def test_rounded_rectangle_has_its_exact_area_and_tip_vertices(fillet):
    a, b, R = 3.0, 1.0, 30.0
    pm = geometry.cylinder_in_disk(MPI.COMM_WORLD, 2 * a, 2 * b, fillet, R, COARSE)
    assert pm.shape == "cylinder" and pm.semi_axes == (a, b)
    particle = 4 * a * b - (4 - math.pi) * fillet**2
    # curved P2 cells: the arcs and the far circle to O(h⁴)
    assert math.pi * R**2 - _area(pm) == pytest.approx(particle, rel=2e-4)
    x = pm.mesh.geometry.x[:, :2]
    for tip in pm.tips:
        found = np.any(np.linalg.norm(x - tip, axis=1) < 1e-12)
        assert MPI.COMM_WORLD.allreduce(found, op=MPI.LOR)


def test_pressure_minimum_sits_where_the_end_meets_its_rounded_corner():
    """L2783–2787: the extremes sit at the ends of the curved end section; with semicircular
    ends (r_κ = b) at the tips. Fore–aft symmetry: both ends alike."""
    a, b = 6.0, 1.0
    # the two ends' vertex values differ by the meshes' asymmetry: 0.31 % at h_tip = 0.04b
    sizes = geometry.MeshSizes(tip=0.02, surface=0.15, far=3.0, growth=0.3)
    for fillet, expected in ((1.0, (a, 0.0)), (0.4, (a, b - 0.4))):
        pm = geometry.cylinder_in_disk(MPI.COMM_WORLD, 2 * a, 2 * b, fillet, 20 * a, sizes)
        problem = stokes.StokesProblem(pm)
        sup = stokes.Superposition(problem)
        ext = problem.extremes(sup.surface_pressure(_local(np.pi / 4)))
        np.testing.assert_allclose(np.abs(ext["x_min"]), expected, atol=0.05)
        np.testing.assert_allclose(ext["tips"][0], ext["tips"][1], rtol=2e-3)
        # the rotation is that of a Jeffery particle of some equivalent aspect ratio:
        # φ̇(π/4) = (φ̇(0) + φ̇(π/2))/2 exactly for φ̇ = (γ̇/2)(1 + κ cos 2φ)
        w = [sup.velocity(_local(phi))[2] for phi in (0.0, np.pi / 4, np.pi / 2)]
        assert w[1] == pytest.approx(0.5 * (w[0] + w[2]), rel=2e-3)
        assert w[0] / w[2] > 1.0


def _cylinder_case(**particle):
    from fenicsvoid import cases

    data = {"scene": "fibre",
            "particle": {"shape": "cylinder", "aspect_ratio": 4.0, "semi_minor": 1.0,
                         "fillet_radius": 0.3, **particle},
            "solver": {"dimension": 2, "domain_factor": 15.0, "h_tip": 0.06, "h_surface": 0.15,
                       "growth": 0.3},
            "time": {"dt": 0.4}, "output": {"figures": False}}
    return cases.parse_case(data, "cylinder.toml")


def test_scene_turns_the_cylinder_as_jefferys_particle_of_its_equivalent_aspect_ratio(tmp_path):
    """Bretherton (1962): a centrally symmetric body in a linear Stokes flow turns as an ellipse
    of some aspect ratio r_eq, since its rate is linear in L: φ̇(φ) = A + B cos 2φ exactly. The
    FE orbit therefore has Jeffery's period at r_eq = sqrt(φ̇(0)/φ̇(π/2)) to the integrator's
    error, and r_eq lies below the geometric r_c (the square ends turn like a shorter ellipse)."""
    from pathlib import Path

    from fenicsvoid import cli

    case = _cylinder_case()
    out = Path(MPI.COMM_WORLD.bcast(str(tmp_path), root=0)) / "cyl"
    doc = cli.run_case(case, out, MPI.COMM_WORLD)
    assert doc["shape"] == "cylinder" and doc["fillet_radius"] == 0.3
    r_eq = doc["equivalent_aspect_ratio"]
    assert 1.0 < r_eq < 4.0
    assert doc["period"] == pytest.approx(2 * math.pi * (r_eq + 1 / r_eq), rel=1e-4)
    assert doc["jeffery_period_difference"] == pytest.approx(0.0, abs=1e-4)
    assert doc["jeffery_rate_difference"] < 1e-4
    assert doc["jeffery_tip_pressure_difference"] is None
    assert doc["tip_error_estimate"] is False and doc["p_min_extrapolated"] is None
    # the minimum where an end meets its rounded corner, below the end-centre value
    np.testing.assert_allclose(np.abs(doc["x_p_surface_min"]), (4.0, 0.7), atol=0.07)
    assert doc["p_surface_min"] < doc["p_tip_min"] < 0.0


@pytest.mark.parametrize("particle,solver,key", [
    ({"fillet_radius": None}, {}, "[particle] fillet_radius"),
    ({"fillet_radius": 1.5}, {}, "[particle] fillet_radius"),
    ({"aspect_ratio": 1.0, "fillet_radius": 1.0}, {}, "[particle] aspect_ratio"),
    ({}, {"h_tip": 0.5, "h_surface": 0.5}, "[solver] h_tip"),
    ({}, {"tip_error_estimate": True}, "[solver] tip_error_estimate"),
    ({}, {"dimension": 3}, "[solver] geometry_order"),
    ({}, {"dimension": 0}, "[solver] geometry_order"),
])
def test_cylinder_cases_are_refused_with_the_key(particle, solver, key):
    from fenicsvoid import cases

    p = {"shape": "cylinder", "aspect_ratio": 4.0, "semi_minor": 1.0, "fillet_radius": 0.3,
         **particle}
    p = {k: v for k, v in p.items() if v is not None}
    with pytest.raises(cases.CaseError) as err:
        cases.parse_case({"scene": "fibre", "particle": p,
                          "solver": {"dimension": 2, **solver}}, "bad.toml")
    assert err.value.key == key


def test_3d_cylinder_cases_pass_the_check():
    """Hemispherical ends at order 2, filleted ends at order 1 (the case check only)."""
    from fenicsvoid import cases

    for fillet, order in ((1.0, 2), (0.3, 1)):
        case = cases.parse_case({"scene": "fibre", "particle": {
            "shape": "cylinder", "aspect_ratio": 4.0, "semi_minor": 1.0, "fillet_radius": fillet},
            "solver": {"geometry_order": order}}, "ok.toml")
        assert case.scene == "fibre"


@pytest.mark.parametrize("scene,shape", [("fibre", "spheroid"), ("jeffery", "cylinder"),
                                         ("gated_disk", "cylinder")])
def test_fillet_belongs_to_the_fibre_scenes_cylinder(scene, shape):
    from fenicsvoid import cases

    p = {"shape": shape, "fillet_radius": 1e-6}
    with pytest.raises(cases.CaseError) as err:
        cases.parse_case({"scene": scene, "particle": p}, "bad.toml")
    assert err.value.key == ("[particle] fillet_radius" if shape != "cylinder"
                             else "[particle] shape")



def test_the_triangle_quality_measure():
    """4√3·area/Σ edge²: 1 for an equilateral triangle, ~0 for a flat one, below the
    refusal threshold (geometry.MIN_TRIANGLE_QUALITY)."""
    import gmsh

    gmsh.initialize()
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        for lift, expected in ((math.sqrt(3) / 2, 1.0), (1e-9, 0.0)):
            gmsh.model.add(f"tri{lift}")
            s = gmsh.model.addDiscreteEntity(2)
            gmsh.model.mesh.addNodes(2, s, [1, 2, 3], [0, 0, 0, 1, 0, 0, 0.5, lift, 0])
            gmsh.model.mesh.addElementsByType(s, 2, [1], [1, 2, 3])
            q = geometry._min_triangle_quality(gmsh.model)
            assert q == pytest.approx(expected, abs=1e-8)
            gmsh.model.remove()
    finally:
        gmsh.finalize()
    assert 1e-8 < geometry.MIN_TRIANGLE_QUALITY < 0.1


def test_a_flat_triangle_is_refused():
    """Frontal-Delaunay's flat triangles at r_κ = 0.025b, h_tip = r_κ/16 (module MIN_...).

    They come from Debian 12's gmsh 4.11; another gmsh may mesh this corner without one, and
    then the mesh must be good (the quality measure itself is tested above)."""
    sizes = geometry.MeshSizes(tip=0.025 / 16, surface=0.1, far=3.0, growth=0.2)
    try:
        pm = geometry.cylinder_in_disk(MPI.COMM_WORLD, 12.0, 2.0, 0.025, 120.0, sizes)
    except RuntimeError as err:
        assert "flat" in str(err)
        return
    import gmsh

    assert not gmsh.__version__.startswith("4.11"), "Debian 12's gmsh made no flat triangle"
    assert pm.mesh.topology.index_map(2).size_global > 0
