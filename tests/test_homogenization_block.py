# SPDX-License-Identifier: MIT
"""Block CG over the load cases of one RVE matrix (spec 04 §2.13; :func:`periodic.block_cg`).

The block solve must give the same effective properties as one CG per right-hand side, to the
accuracy the default tolerances are chosen for (|ΔC_ij|/|C_ij| < 1e-6 at block rtol 1e-4 and
per-case rtol 1e-6: the block output errors are quadratic in the solver error, module docstring
of :mod:`fenicsvoid.homogenization.elasticity`), and handle dependent right-hand sides
(the expansion load of a two-phase isotropic RVE is a combination of the normal-strain loads,
Levin's relation, V4) and zero ones.
"""

from mpi4py import MPI
from petsc4py import PETSc

import numpy as np
import pytest

from fenicsvoid.homogenization import effective, generator
from fenicsvoid.homogenization.conduction import solve_conduction
from fenicsvoid.homogenization.elasticity import ElasticPhase, soft_void, solve_mechanics
from fenicsvoid.homogenization.periodic import block_cg
from fenicsvoid.homogenization.voxel_mesh import voxel_mesh
from fenicsvoid.solvers import SolverError

MATRIX = ElasticPhase.isotropic(2.55e9, 0.35, 90.1e-6)
FIBRE = ElasticPhase.isotropic(230e9, 0.20, -0.61e-6)
KAPPA_M, KAPPA_F = 0.175, 3.06
ACCURACY = 1e-6  # the C_eff accuracy the default rtols are chosen to hold (bench_rve.py)


def _laplacian(comm, n):
    """1D Dirichlet Laplacian tridiag(−1, 2, −1), n rows split over the ranks, and the rows."""
    A = PETSc.Mat().createAIJ(((PETSc.DECIDE, n), (PETSc.DECIDE, n)), nnz=(3, 2), comm=comm)
    lo, hi = A.getOwnershipRange()
    for i in range(lo, hi):
        A.setValue(i, i, 2.0)
        if i > 0:
            A.setValue(i, i - 1, -1.0)
        if i < n - 1:
            A.setValue(i, i + 1, -1.0)
    A.assemble()
    return A, lo, hi


def _jacobi(A):
    pc = PETSc.PC().create(A.getComm())
    pc.setOperators(A)
    pc.setType("jacobi")
    pc.setUp()
    return pc


def test_block_cg_dependent_and_zero_columns():
    """Columns (b1, b2, b1 + 2 b2, 0): exact solutions, the dependent column costs nothing."""
    comm = MPI.COMM_WORLD
    n = 60
    A, lo, hi = _laplacian(comm, n)
    rng = np.random.default_rng(5)
    b = rng.standard_normal((n, 2))
    B_full = np.column_stack([b[:, 0], b[:, 1], b[:, 0] + 2 * b[:, 1], np.zeros(n)])
    X, its = block_cg(A, _jacobi(A), np.asfortranarray(B_full[lo:hi]), rtol=1e-12, max_it=200)
    K = 2 * np.eye(n) - np.eye(n, k=1) - np.eye(n, k=-1)
    exact = np.linalg.solve(K, B_full)
    err = comm.allreduce(float(np.abs(X - exact[lo:hi]).max()), op=MPI.MAX)
    # cond(K) ≈ 1.5e3 for n = 60: rtol 1e-12 on the residual → ≲ 1e-9 on x of size ~1e2
    assert err < 1e-9 * np.abs(exact).max()
    assert its[3] == 0
    # two independent directions in exact arithmetic: at most n/2 + 1 block iterations
    assert max(its) <= n // 2 + 1


def test_block_cg_raises_when_not_converged():
    comm = MPI.COMM_WORLD
    A, lo, hi = _laplacian(comm, 40)
    B = np.asfortranarray(np.random.default_rng(1).standard_normal((hi - lo, 3)))
    with pytest.raises(SolverError, match="did not converge"):
        block_cg(A, _jacobi(A), B, rtol=1e-12, max_it=2, name="test_")


@pytest.mark.parametrize("labels, phases, kappas", [
    # two-phase sphere: the expansion right-hand side depends on the normal ones (V4)
    (generator.centred_sphere(10, 0.1).astype(np.int32), [MATRIX, FIBRE], [KAPPA_M, KAPPA_F]),
    # three phases with soft voids (option A, r = 1e-4): conditioning ~1/r
    (np.random.default_rng(2).integers(0, 3, size=(8, 8, 8)).astype(np.int32),
     [MATRIX, FIBRE, soft_void(MATRIX, 1e-4)], [KAPPA_M, KAPPA_F, 1e-4 * KAPPA_M]),
])
def test_block_equals_sequential_cg(labels, phases, kappas):
    """Block CG (default rtol 1e-4) and per-case CG (1e-6) match LU to the stated accuracy.

    Measured margins: block C_ij ≤ 2.7e-8, α ≤ 4.6e-7, κ ≤ 3.8e-9 of themselves; per-case
    C_ij ≤ 2.6e-7, α ≤ 4.5e-7 (module docstring of ``elasticity``).
    """
    vm = voxel_mesh(MPI.COMM_WORLD, labels)
    out = {}
    for name, kw in (("lu", {"method": "lu"}), ("seq", {"method": "cg", "block": False}),
                     ("block", {"method": "cg", "block": True})):
        mech = solve_mechanics(vm, phases, **kw)
        cond = solve_conduction(vm, kappas, **kw)
        C = effective.fit_stiffness(mech.stress, mech.strain)["C_full"]
        _, alpha = effective.cte_from_stress(mech.thermal_stress, mech.delta_T, C)
        kappa, _ = effective.conductivity_from_flux(cond.flux, cond.gradient)
        out[name] = (C, alpha, kappa, mech.iterations, cond.iterations)
    C0, a0, k0 = out["lu"][:3]
    ortho = np.zeros((6, 6), bool)
    ortho[:3, :3] = True
    ortho[[3, 4, 5], [3, 4, 5]] = True
    for name in ("seq", "block"):
        C, alpha, kappa = out[name][:3]
        assert (np.abs(C - C0)[ortho] / np.abs(C0[ortho])).max() < ACCURACY
        assert np.abs(C - C0).max() < ACCURACY * np.abs(C0).max()
        assert np.abs(alpha - a0).max() < ACCURACY * np.abs(a0).max()
        assert np.abs(kappa - k0).max() < ACCURACY * np.abs(k0).max()
    # the block Krylov space of all cases converges no later than each case alone
    assert max(out["block"][3]) <= max(out["seq"][3])
    assert max(out["block"][4]) <= max(out["seq"][4])


def test_unsmoothed_aggregation_for_large_elasticity():
    """Above ``UNSMOOTHED_MIN_DOFS`` elasticity GAMG drops prolongator smoothing (memory), and
    that preconditioner still gives C_eff and α_eff to the stated accuracy against LU."""
    from fenicsvoid.homogenization.periodic import UNSMOOTHED_MIN_DOFS, choose_defaults

    def smooths(dofs, elasticity):
        return choose_defaults("cg", dofs, 1e-4, elasticity=elasticity)[1]["pc_gamg_agg_nsmooths"]

    assert smooths(UNSMOOTHED_MIN_DOFS - 1, True) == 1
    assert smooths(UNSMOOTHED_MIN_DOFS, True) == 0
    assert smooths(10 * UNSMOOTHED_MIN_DOFS, False) == 1  # scalar AMG: smoothed stays lean
    vm = voxel_mesh(MPI.COMM_WORLD, generator.centred_sphere(10, 0.1).astype(np.int32))
    out = {}
    for name, kw in (("lu", {"method": "lu"}),
                     ("lean", {"method": "cg", "options": {"pc_gamg_agg_nsmooths": 0}})):
        mech = solve_mechanics(vm, [MATRIX, FIBRE], **kw)
        C = effective.fit_stiffness(mech.stress, mech.strain)["C_full"]
        out[name] = (C, effective.cte_from_stress(mech.thermal_stress, mech.delta_T, C)[1])
    (C0, a0), (C, alpha) = out["lu"], out["lean"]
    assert np.abs(C - C0).max() < ACCURACY * np.abs(C0).max()
    assert np.abs(alpha - a0).max() < ACCURACY * np.abs(a0).max()
