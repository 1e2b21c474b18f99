# SPDX-License-Identifier: MIT
"""Iterative Taylor–Hood solver (MINRES + block AMG / pressure-mass preconditioner) against LU.

The unit solutions of the Newtonian superposition (spec 05 §5 (b)) by
:func:`fenicsvoid.fibre.stokes.block_solver` must give the LU answer to solver tolerance: the
resistance matrix, the far-field forces, the force-free angular velocity and the surface
pressure of a coarse 3D spheroid in a ball (BoomerAMG on the velocity block; one set-up serves
all 14 right-hand sides), and one unit solve with GAMG and the rigid-body near-nullspace;
serial and on 2 ranks. The Chebyshev pressure-mass block relies on Wathen's eigenvalue
bounds, checked on the same mesh.
"""

from mpi4py import MPI
from petsc4py import PETSc

import numpy as np
import pytest

from fenicsvoid import compat, kinematics
from fenicsvoid.fibre import geometry, stokes

R_E = 2.0
# coarse: R = 5a, h = 0.7b on the particle
SIZES = geometry.MeshSizes(tip=0.7, surface=0.7, far=3.0, growth=0.8)
RTOL = 1e-10  # MINRES, relative to the preconditioned right-hand side


@pytest.fixture(scope="module")
def problem():
    pm = geometry.spheroid_in_ball(MPI.COMM_WORLD, R_E, 1.0, 5 * R_E, SIZES)
    return stokes.StokesProblem(pm)


@pytest.fixture(scope="module")
def lu(problem):
    return stokes.Superposition(problem)


def _max(comm, values):
    return comm.allreduce(float(np.abs(values).max()) if values.size else 0.0, op=MPI.MAX)


def test_iterative_unit_solutions_equal_lu(problem, lu):
    """Resistance, far-field forces, Ψ̇ and surface p of MINRES (BoomerAMG) equal LU.

    With rtol 1e-10 on the preconditioned residual (about 120 iterations per unit solve,
    nearly independent of the mesh: 136 at 59k DOFs for 1e-8) the differences are rounding
    of that tolerance; 1e-7 of each quantity's scale leaves room for the condition number.
    """
    it = stokes.Superposition(problem, linear="iterative", options={"ksp_rtol": RTOL})
    assert it.linear == "iterative" and it.n_solves == len(it.iterations) == 11
    assert all(1 < n < 1000 for n in it.iterations)
    scale = np.abs(lu.resistance).max()
    np.testing.assert_allclose(it.resistance, lu.resistance, rtol=0, atol=1e-7 * scale)
    np.testing.assert_allclose(it.far_forces, lu.far_forces, rtol=0,
                               atol=1e-7 * np.abs(lu.far_forces).max())
    comm = problem.comm
    L = kinematics.deviatoric(kinematics.velocity_gradient("SS"))
    for phi in (0.0, 0.25 * np.pi, 0.5 * np.pi):
        Z = kinematics.rotation_matrix(phi, -0.5 * np.pi, 0.0)
        L_loc = kinematics.local_gradient(L, Z)
        np.testing.assert_allclose(it.velocity(L_loc), lu.velocity(L_loc), rtol=0, atol=1e-7)
        p_it, p_lu = it.surface_pressure(L_loc), lu.surface_pressure(L_loc)
        assert _max(comm, p_it - p_lu) <= 1e-6 * max(_max(comm, p_lu), 1.0)


def test_gamg_near_nullspace_solve_equals_lu(problem, lu):
    """GAMG on the velocity block with the rigid-body near-nullspace: one unit solve = LU.

    The near-nullspace vectors are the rigid modes in the (sorted) velocity-block order; they
    are orthonormal, and the solution of the rotation unit problem equals LU's.
    """
    is_u, _, order = stokes.velocity_index_sets(problem)
    nsp = stokes.rigid_near_nullspace(problem, order)
    vecs = nsp.getVecs()
    gram = np.array([[a.dot(b) for b in vecs] for a in vecs])
    np.testing.assert_allclose(gram, np.eye(6), atol=1e-12)
    ksp, _ = stokes.block_solver(problem, lu.A, {"ksp_rtol": RTOL}, velocity_pc="gamg")
    problem.set_far_field(np.zeros((3, 3)))
    problem.set_rigid(np.eye(6)[5])
    b = problem.rhs(problem.bcs, lu.a_form)
    x = lu.A.createVecRight()
    ksp.solve(b, x)
    assert ksp.getConvergedReason() > 0
    ref = compat.petsc_vector(lu.rigid[5])
    x.axpy(-1.0, ref)
    assert x.norm() <= 1e-7 * ref.norm()


def test_pressure_mass_spectrum_within_chebyshev_bounds(problem):
    """diag(M_p)⁻¹M_p lies in Wathen's element bounds [1/2, 5/2] on the curved P2-geometry mesh.

    The pressure block of :func:`fenicsvoid.fibre.stokes.block_solver` is a fixed Chebyshev
    polynomial on these bounds (:data:`fenicsvoid.fibre.stokes.PRESSURE_MASS_OPTIONS`); it is
    a symmetric positive definite preconditioner, as MINRES needs, for eigenvalues up to 3.5.
    The bounds are exact for affine P1 tetrahedra; the Lanczos (CG) estimates of the extreme
    eigenvalues on the curved cells exceed them by 1.3e-5 (measured), so 1e-3 is allowed.
    """
    import ufl
    from dolfinx import fem
    from dolfinx.fem import petsc as fpetsc

    p, q = ufl.TrialFunction(problem.Q), ufl.TestFunction(problem.Q)
    M = fpetsc.assemble_matrix(fem.form(p * q * problem.dx))
    M.assemble()
    ksp = PETSc.KSP().create(problem.comm)
    ksp.setOperators(M)
    ksp.setType("cg")
    ksp.getPC().setType("jacobi")
    ksp.setTolerances(rtol=1e-12, atol=0.0, max_it=1000)
    ksp.setComputeSingularValues(True)
    b, x = M.createVecLeft(), M.createVecRight()
    rng = np.random.default_rng(1234 + problem.comm.rank)
    b.setArray(rng.standard_normal(b.getLocalSize()))
    ksp.solve(b, x)
    assert ksp.getConvergedReason() > 0
    largest, smallest = ksp.computeExtremeSingularValues()
    assert 0.5 * (1 - 1e-3) <= smallest <= largest <= 2.5 * (1 + 1e-3)
    ksp.destroy()
    M.destroy()


@pytest.mark.parametrize("n", [0.5, 0.2])
def test_shear_thinning_iterative_jacobian_equals_lu(problem, lu, n):
    """The torque-free GNF solve with MINRES + the viscosity-weighted block preconditioner
    (rebuilt at each Jacobian; no factorisation) gives the LU answer: the angular velocity
    and the surface pressure of the coarse spheroid in shear at n = 0.5 and 0.2."""
    from fenicsvoid import rheology

    law = stokes.ScaledLaw(rheology.PowerLaw(1.0, n, 1e-3), 1.0)
    Z = kinematics.rotation_matrix(0.4, -1.2, 0.3)
    L_loc = kinematics.local_gradient(kinematics.deviatoric(kinematics.velocity_gradient("SS")),
                                      Z)
    results = {}
    for linear in ("lu", "iterative"):
        gnf = stokes.NonlinearStokes(problem, lu, law, linear=linear,
                                     options={"ksp_rtol": 1e-11} if linear != "lu" else None)
        omega, w, outer = gnf.solve(L_loc, lu.velocity(L_loc)[3:6])
        p = problem.surface_pressure(w) - problem.gauge(w)
        results[linear] = (omega, p, gnf.snes_iterations)
    (o_lu, p_lu, _), (o_it, p_it, its) = results["lu"], results["iterative"]
    comm = MPI.COMM_WORLD
    assert np.abs(o_it - o_lu).max() < 1e-7 * np.abs(o_lu).max()
    assert _max(comm, p_it - p_lu) < 1e-6 * _max(comm, p_lu)
    assert its > 0
