# SPDX-License-Identifier: MIT
"""3D FEA of a sphere in a ball against its exact confined solution (spec 05 §8 F4)."""

import math

from mpi4py import MPI

import numpy as np
import pytest

from fenicsvoid import kinematics
from fenicsvoid.fibre import geometry, stokes

LAM = 0.2  # a/R
# spec 05 §8 F4: h_surf = 0.2 a, h_far = 1.0 a in a ball R = 5a; refined to 0.025 a at the poles
# ±a e1 (the "tips"), where the pole pressure is checked (54k DOFs)
SIZES = geometry.MeshSizes(tip=0.025, surface=0.2, far=1.0, growth=0.3)


@pytest.fixture(scope="module")
def sphere_in_ball():
    pm = geometry.spheroid_in_ball(MPI.COMM_WORLD, 1.0, 1.0, 1.0 / LAM, SIZES)
    problem = stokes.StokesProblem(pm)
    return problem, stokes.Superposition(problem)


def _drag_factor(lam):
    """Wall factor of a sphere translating in a fixed concentric ball (spec 05 §8 F4)."""
    return (1 - lam**5) / (1 - 9 * lam / 4 + 5 * lam**3 / 2 - 9 * lam**5 / 4 + lam**6)


def _pole_factor(lam):
    """Pole pressure p/(−5μ n·E·n) of a fixed sphere in a ball in pure strain (mean gauge)."""
    N = 4 + 4 * lam + 4 * lam**2 + 4 * lam**3 + 4 * lam**4 + 25 * lam**5 + 25 * lam**6
    D = (4 + 4 * lam + 4 * lam**2 - 21 * lam**3 - 21 * lam**4 + 21 * lam**5 + 21 * lam**6
         - 4 * lam**7 - 4 * lam**8 - 4 * lam**9)
    return N / D


def test_reference_values():
    """The closed forms give the spec's numbers (1.75585 and −5.2534 at λ = 0.2)."""
    assert _drag_factor(LAM) == pytest.approx(1.75585, abs=1e-5)
    assert -5 * _pole_factor(LAM) == pytest.approx(-5.2534, abs=1e-4)


def test_f4_sphere_free_rotation_is_half_the_vorticity(sphere_in_ball):
    """Simple shear: Ψ̇ = Ξ (exact for any λ by symmetry), U = 0; spec tolerance 0.5 %."""
    _, sup = sphere_in_ball
    L = kinematics.deviatoric(kinematics.velocity_gradient("SS"))
    Z = kinematics.rotation_matrix(0.3, -1.1, 0.4)
    L_loc = kinematics.local_gradient(L, Z)
    Y = sup.velocity(L_loc)
    xi = kinematics.half_vorticity_vector(L_loc)
    np.testing.assert_allclose(Y[3:], xi, atol=5e-3 * np.linalg.norm(xi))
    np.testing.assert_allclose(Y[:3], 0.0, atol=5e-3 * np.linalg.norm(xi))


def test_f4_sphere_drag_and_torque(sphere_in_ball):
    """Resistance of the confined sphere: −6πμaK U and −8πμa³Ω/(1 − λ³); spec tolerance 2 %."""
    _, sup = sphere_in_ball
    R = sup.resistance
    drag = -6 * math.pi * _drag_factor(LAM)
    torque = -8 * math.pi / (1 - LAM**3)
    np.testing.assert_allclose(np.diag(R)[:3], drag, rtol=2e-2)
    np.testing.assert_allclose(np.diag(R)[3:], torque, rtol=2e-2)
    # isotropy: the off-diagonal couplings vanish up to the discretisation
    off = R - np.diag(np.diag(R))
    assert np.abs(off).max() < 2e-2 * abs(torque)


def test_f4_sphere_pole_pressure(sphere_in_ball):
    """Fixed-frame uniaxial strain E = diag(1, −½, −½): the pressure at both poles, directly.

    The confined solution's surface pressure is P·(n·E·n), with the pole value
    P = −5μ N/Dn = −5.2534 μE at λ = 0.2 (far-field-mean gauge; spec 05 §8 F4, tolerance 5 %).
    Measured (two poles; Debian 12 gmsh / Debian 13 gmsh mesh the same sizes differently):
    h = 0.2a everywhere: P1 −5.97/−4.60, recovered −5.75/−4.62 (±13 %); poles refined to
    0.05a: P1 −5.14/−5.18 and −4.97/−5.06, recovered −5.18/−5.13 and −4.92/−5.09 (up to −6 %);
    0.025a (this mesh): P1 −5.34/−5.20 and −5.20/−5.20, recovered −5.33/−5.23 and −5.16/−5.17,
    i.e. within 1.7 %. Recovered = :class:`SurfaceTraction` (−n·t of the reaction traction).
    """
    problem, sup = sphere_in_ball
    L_loc = np.diag([1.0, -0.5, -0.5])
    exact = -5 * _pole_factor(LAM)
    p1 = problem.extremes(sup.surface_pressure(L_loc))
    rec = sup.surface.extremes(sup.recovered_pressure(L_loc))
    np.testing.assert_allclose(p1["tips"], exact, rtol=5e-2)
    np.testing.assert_allclose(rec["tips"], exact, rtol=5e-2)
    # the confined solution is quadratic in n too, so the cap fit (fenicsvoid.fibre.tip, ~107
    # vertices per pole) is exact but for the discretisation: measured −0.05/−0.56 % (P1 vertex
    # +1.6/−1.1 %), the two poles within 0.5 % of each other (vertex 2.7 %)
    np.testing.assert_allclose(p1["tips_fit"], exact, rtol=1.5e-2)
    assert abs(p1["tips_fit"][0] - p1["tips_fit"][1]) < 1e-2 * abs(exact)
    # the free sphere does not rotate or translate in pure strain (symmetry)
    np.testing.assert_allclose(sup.velocity(L_loc), 0.0, atol=1e-3)


def test_cylinder_with_hemispherical_ends_geometry():
    """Spec 05 §5 cylinder, r̄_κ = 0.5 (hemispherical ends), r_c = 7: the P2 surface encloses the
    exact volume π r² (L − 2r) + 4π r³/3 and the tips (±L/2, 0, 0) are mesh vertices.

    Tolerance: the curved P2 surface at h = 0.2 H1 has a geometric error O(h³) per unit area,
    measured −7e-5 relative; 5e-4 bounds it (a straight-sided mesh misses by ~2 %). The
    divergence-theorem volume needs a closed surface, so x1 n1 and the radial part must agree.
    """
    import ufl
    from dolfinx import fem

    comm = MPI.COMM_WORLD
    H1, length = 1.0, 7.0
    pm = geometry.cylinder_in_ball(comm, length, H1, 0.5 * H1, 1.5 * length,
                                   geometry.MeshSizes(tip=0.2, surface=0.4, far=3.0,
                                                      growth=0.5))
    r = 0.5 * H1
    exact = math.pi * r**2 * (length - 2 * r) + 4 / 3 * math.pi * r**3
    x, nf = ufl.SpatialCoordinate(pm.mesh), ufl.FacetNormal(pm.mesh)
    ds = ufl.Measure("ds", domain=pm.mesh, subdomain_data=pm.facet_tags)(geometry.PARTICLE)

    def integral(expr):
        return comm.allreduce(fem.assemble_scalar(fem.form(expr * ds)), op=MPI.SUM)

    axial = integral(-x[0] * nf[0])  # n = −nf points out of the particle
    radial = integral(-(x[1] * nf[1] + x[2] * nf[2]) / 2)
    assert axial == pytest.approx(exact, rel=5e-4)
    assert radial == pytest.approx(exact, rel=5e-4)
    np.testing.assert_allclose(pm.tips, [[3.5, 0, 0], [-3.5, 0, 0]])
    problem = stokes.StokesProblem(pm)  # raises unless the tips are pressure vertices
    assert problem.comm.allreduce(len(problem.surface_w), op=MPI.SUM) > 100


def test_transposed_far_fields_by_rotation_equal_direct_solves(sphere_in_ball):
    """The three transposed far-field elements (E₁₀, E₂₀, E₂₁) come from their partners and
    the unit rotations without a solve: each equals a direct solve with the particle at rest."""
    _, sup = sphere_in_ball
    assert sup.n_solves == 11  # 6 rigid + 5 of the 8 far-field elements
    derived = [k for k, E in enumerate(sup.basis) if np.any(np.tril(E, -1))]
    assert len(derived) == 3
    for k in derived:
        w = sup.direct_solve(sup.basis[k], np.zeros(sup.n_rigid))
        np.testing.assert_allclose(sup.far[k].x.array, w.x.array,
                                   atol=1e-9 * np.abs(w.x.array).max())


def test_f4_rotation_resistance_converges_at_the_element_order():
    """Sphere in a ball (spec 05 §8 F4, λ = 0.2): the rotational resistance −8πμa³/(1 − λ³) on two
    meshes, every size and the growth halved. P2/P1 on P2 geometry: the energy error is O(h²),
    and the torque, a residual-form functional, at least as fast: ≥ 4× per halving. Measured
    (max over the three axes) 11.2 % (h = 0.8a, 4.6k DOFs) → 1.9 % (0.4a, 26k) → 0.18 % (0.2a,
    89k, too slow for the suite): ×5.9, then ×10.3, towards the O(h⁴) of a smooth functional.
    """
    torque = -8 * math.pi / (1 - LAM**3)
    errors = []
    for h, growth in ((0.8, 1.6), (0.4, 0.8)):
        sizes = geometry.MeshSizes(tip=h, surface=h, far=2 * h, growth=growth)
        pm = geometry.spheroid_in_ball(MPI.COMM_WORLD, 1.0, 1.0, 1.0 / LAM, sizes)
        sup = stokes.Superposition(stokes.StokesProblem(pm))
        errors.append(np.abs(np.diag(sup.resistance)[3:] / torque - 1).max())
    assert errors[1] < 2.5e-2
    assert errors[0] / errors[1] > 4.0
