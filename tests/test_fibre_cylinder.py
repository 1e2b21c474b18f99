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
    for fillet, expected in ((1.0, (a, 0.0)), (0.4, (a, b - 0.4))):
        pm = geometry.cylinder_in_disk(MPI.COMM_WORLD, 2 * a, 2 * b, fillet, 20 * a, COARSE)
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
