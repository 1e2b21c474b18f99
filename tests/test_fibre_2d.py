# SPDX-License-Identifier: MIT
"""2D FEA of a rigid particle in a disk against exact solutions and Jeffery (spec 05 §8 F1–F3)."""

from mpi4py import MPI

import numpy as np
import pytest

from fenicsvoid import kinematics, rheology
from fenicsvoid.fibre import geometry, stokes
from fenicsvoid.jeffery import orbits, pressure

R_E = 6.0
SHEAR = kinematics.in_plane_gradient(kinematics.velocity_gradient("SS"))  # v2 = γ̇ y1, γ̇ = 1
FINE = geometry.MeshSizes(tip=0.025, surface=0.1, far=3.0, growth=0.2)


def _local(phi):
    return kinematics.local_gradient(SHEAR, orbits.planar_rotation(phi))


def _superposition(m, sizes=FINE, comm=MPI.COMM_WORLD, a=R_E):
    pm = geometry.ellipse_in_disk(comm, a, 1.0, m * a, sizes)
    problem = stokes.StokesProblem(pm)
    return problem, stokes.Superposition(problem)


@pytest.fixture(scope="module")
def ellipse10():
    return _superposition(10.0)


def test_f1_circle_in_disk_exact_confined_solution():
    """Circle a = 1 in a disk R = 5 (λ = 0.2), simple shear (spec 05 §8 F1)."""
    lam = 0.2
    problem, sup = _superposition(1 / lam, geometry.MeshSizes(tip=0.05, surface=0.05, far=0.5,
                                                              growth=0.2), a=1.0)
    Y = sup.velocity(SHEAR)
    # free rotation = half the vorticity, exact for any λ by symmetry; no translation
    assert Y[2] == pytest.approx(0.5, abs=1e-4)
    np.testing.assert_allclose(Y[:2], 0.0, atol=1e-6)
    ext = problem.extremes(sup.surface_pressure(SHEAR))
    # stretching point: p = −4μE(1 + λ² + 4λ⁴)/(1 − λ²)³ with E = γ̇/2 (far-field-mean gauge)
    exact = -4 * 0.5 * (1 + lam**2 + 4 * lam**4) / (1 - lam**2) ** 3
    assert ext["min"] == pytest.approx(exact, rel=1e-2)
    assert ext["max"] == pytest.approx(-exact, rel=1e-2)
    x = ext["x_min"] / np.linalg.norm(ext["x_min"])
    assert abs(x[0] * x[1]) == pytest.approx(0.5, abs=1e-2)  # on a diagonal (stretching axis)
    # the recovered pressure (−n·t of the reaction traction) meets the same 1 % bound
    rec = sup.surface.extremes(sup.recovered_pressure(SHEAR))
    assert rec["min"] == pytest.approx(exact, rel=1e-2)
    assert rec["max"] == pytest.approx(-exact, rel=1e-2)


@pytest.mark.parametrize("phi", [0.0, np.pi / 4])
def test_f2_ellipse_rate_against_jeffery(ellipse10, phi):
    """φ̇ at φ = 0, π/4 within 0.5 % at R = 10a (spec 05 §8 F2); tip pressure within 3 %."""
    problem, sup = ellipse10
    L_loc = _local(phi)
    Y = sup.velocity(L_loc)
    jeffery = orbits.planar_angular_velocity(SHEAR, phi, R_E)
    assert Y[2] == pytest.approx(jeffery, rel=5e-3)
    if phi > 0:
        ext = problem.extremes(sup.surface_pressure(L_loc))
        exact = pressure.ellipse_pressure_extrema(L_loc, (R_E, 1.0)).p_tip  # −(1 + r_e) = −7
        assert exact == pytest.approx(-7.0, rel=1e-12)
        # confinement at R = 10a raises |p_tip| by ~2 % [measured −7.09]; spec: 3 %
        np.testing.assert_allclose(ext["tips"], exact, rtol=3e-2)
        assert ext["min"] == pytest.approx(exact, rel=3e-2)
        # recovered tip pressure: measured −7.04/−7.06 (P1 −7.09/−7.10), same 3 %
        rec = sup.surface.extremes(sup.recovered_pressure(L_loc))
        np.testing.assert_allclose(rec["tips"], exact, rtol=3e-2)


def test_f2_confinement_error_shrinks_as_the_domain_grows():
    """φ̇(π/2) is the small difference of two torques: its confinement error ∝ (a/R)².

    Spec 05 §8 F2 expected 0.5 % at R = 10a; 2D confinement is larger: −7.7 % at 10a, −2.0 % at
    20a, −0.5 % at 40a on these meshes, i.e. the O((a/R)²) law of a 2D stresslet's image.
    """
    L_loc = _local(np.pi / 2)
    jeffery = orbits.planar_angular_velocity(SHEAR, np.pi / 2, R_E)
    errors = []
    for m in (10.0, 20.0, 40.0):
        _, sup = _superposition(m)
        errors.append(sup.velocity(L_loc)[2] / jeffery - 1)
    ratios = errors[0] / errors[1], errors[1] / errors[2]
    for ratio in ratios:
        assert 3.5 < ratio < 4.5  # (a/R)²: 4 per doubling of R
    assert abs(errors[2]) < 6e-3


def test_superposition_equals_a_direct_solve(ellipse10):
    problem, sup = ellipse10
    L_loc = _local(0.3)
    Y = sup.velocity(L_loc)
    w = sup.direct_solve(L_loc, Y)
    # the direct solution with the superposed velocities is force- and torque-free
    np.testing.assert_allclose(sup.force(w), 0.0, atol=1e-10)
    p_direct = problem.surface_pressure(w) - problem.gauge(w)
    # LU back-substitutions vs one solve: rounding, ~1e-12 of the O(10) pressures
    np.testing.assert_allclose(sup.surface_pressure(L_loc), p_direct, atol=1e-9)
    # the recovered pressure is linear in the solution too (CG rtol 1e-13 on the surface mass)
    _, p_rec = sup._reactions(w)
    np.testing.assert_allclose(sup.recovered_pressure(L_loc), p_rec - problem.gauge(w),
                               atol=1e-8)


def test_power_law_n1_equals_newtonian(ellipse10):
    """A power law with n = 1 through the nonlinear path (SNES + outer Newton) = superposition."""
    problem, sup = ellipse10
    L_loc = _local(0.7762)
    Y = sup.velocity(L_loc)
    law = stokes.ScaledLaw(rheology.PowerLaw(1.0, 1.0), 1.0)
    gnf = stokes.NonlinearStokes(problem, sup, law)
    omega, w, outer = gnf.solve(L_loc, [Y[2] + 0.05])
    # linear problem: one Newton step for the first SNES; the outer Newton's exact Jacobian
    # converges in one step from a wrong guess (plus the converged check), and its tangent
    # predictor w + ∂w/∂ω Δω is then the exact solution, so the second SNES takes no step
    assert outer == 2 and gnf.snes_iterations == 1
    # the outer tolerance 1e-8 a² on the torque (non-dimensional) bounds |Δω| by ~1e-8
    assert omega[0] == pytest.approx(Y[2], rel=1e-7)
    p = problem.surface_pressure(w) - problem.gauge(w)
    np.testing.assert_allclose(p, sup.surface_pressure(L_loc), atol=1e-6)


def test_frozen_lu_newton_krylov_equals_newton(ellipse10):
    """Power law n = 0.5: the frozen-LU Newton–Krylov SNES (stokes.FROZEN_LU_OPTIONS, the 3D
    scene's default) reaches the same torque-free state as plain Newton, warm-started along
    three orientations as the RK4 stages are, with one factorisation for all of them."""
    problem, sup = ellipse10
    law = stokes.ScaledLaw(rheology.PowerLaw(1.0, 0.5, 1e-3), 1.0)
    plain = stokes.NonlinearStokes(problem, sup, law)
    frozen = stokes.NonlinearStokes(problem, sup, law, options=stokes.FROZEN_LU_OPTIONS)
    states = {}
    for name, gnf in (("plain", plain), ("frozen", frozen)):
        omega, w, out = [sup.velocity(_local(0.7762))[2]], None, []
        for phi in (0.7762, 0.80, 0.83):
            omega, w, _ = gnf.solve(_local(phi), omega, w)
            out.append((omega[0], problem.surface_pressure(w) - problem.gauge(w)))
        states[name] = out
    assert frozen.refactorisations <= 1 + frozen.continuations
    for (o_p, p_p), (o_f, p_f) in zip(states["plain"], states["frozen"], strict=True):
        # both stop at the torque tolerance 1e-8 a² (|Δω| ~ 1e-8) and SNES rtol
        assert o_f == pytest.approx(o_p, rel=1e-6)
        np.testing.assert_allclose(p_f, p_p, atol=1e-5 * np.abs(p_p).max())


def test_serial_equals_parallel():
    """The same gmsh mesh solved on COMM_SELF (rank 0) and on all ranks: the same answers."""
    sizes = geometry.MeshSizes(tip=0.05, surface=0.2, far=3.0, growth=0.2)
    L_loc = _local(0.5)
    problem, sup = _superposition(10.0, sizes)
    Y = sup.velocity(L_loc)
    ext = problem.extremes(sup.surface_pressure(L_loc))
    comm = MPI.COMM_WORLD
    ref = None
    if comm.rank == 0:
        p1, s1 = _superposition(10.0, sizes, comm=MPI.COMM_SELF)
        e1 = p1.extremes(s1.surface_pressure(L_loc))
        ref = (s1.velocity(L_loc), e1["tips"], e1["min"], e1["max"])
    ref = comm.bcast(ref, root=0)
    # identical discrete problem, different partition: LU rounding only
    np.testing.assert_allclose(Y, ref[0], atol=1e-10)
    np.testing.assert_allclose(ext["tips"], ref[1], atol=1e-9)
    assert ext["min"] == pytest.approx(ref[2], abs=1e-9)
    assert ext["max"] == pytest.approx(ref[3], abs=1e-9)


def test_transposed_far_field_by_rotation_equals_a_direct_solve(ellipse10):
    """E₁₀ = E₀₁ − 2A is built from E₀₁'s solution and the unit rotation, not solved: it must
    equal a direct solve of that far field with the particle at rest (velocity, pressure)."""
    problem, sup = ellipse10
    assert sup.n_solves == 5  # 3 rigid + 2 of the 3 far-field elements
    k = next(k for k, E in enumerate(sup.basis) if E[1, 0] == 1.0)
    w = sup.direct_solve(sup.basis[k], np.zeros(sup.n_rigid))
    scale = np.abs(w.x.array).max()
    np.testing.assert_allclose(sup.far[k].x.array, w.x.array, atol=1e-10 * scale)
