# SPDX-License-Identifier: MIT
"""Solver set-up from option dicts (fenicsvoid.solvers): options reach what reads them late."""

from mpi4py import MPI
from petsc4py import PETSc

import numpy as np
import pytest

from fenicsvoid import solvers


def _diagonal(n=12):
    A = PETSc.Mat().createAIJ([n, n], comm=MPI.COMM_WORLD)
    A.setUp()
    start, end = A.getOwnershipRange()
    for i in range(start, end):
        A[i, i] = 2.0 + i
    A.assemble()
    return A


def _assert_solves_diagonal(ksp, A, rtol):
    """``ksp`` solves ``diag(2 + i) x = 1`` to ``rtol``."""
    b, x = A.createVecs()
    b.set(1.0)
    solvers.solve(ksp, b, x)
    start, end = A.getOwnershipRange()
    assert np.allclose(x.getArray(), 1.0 / (2.0 + np.arange(start, end)), rtol=rtol)


@pytest.mark.skipif(solvers.default_direct_options()["pc_factor_mat_solver_type"] != "mumps",
                    reason="PETSc without MUMPS")
def test_mumps_workspace_option_reaches_the_factorisation():
    """ICNTL(14) is read in the symbolic factorisation (KSPSetUp), after setFromOptions."""
    ksp = solvers.linear_solver(_diagonal(), MPI.COMM_WORLD, solvers.prefix("test", "lu"))
    ksp.setUp()
    assert ksp.getPC().getFactorMatrix().getMumpsIcntl(14) == 80
    ksp = solvers.linear_solver(_diagonal(), MPI.COMM_WORLD, solvers.prefix("test", "lu"),
                                {"mat_mumps_icntl_14": 35})
    ksp.setUp()
    assert ksp.getPC().getFactorMatrix().getMumpsIcntl(14) == 35


def test_no_option_leaks_into_the_next_solver_of_the_same_prefix():
    prefix = solvers.prefix("test", "leak")
    A = _diagonal()
    ksp = solvers.linear_solver(A, MPI.COMM_WORLD, prefix, {"ksp_type": "cg", "pc_type": "jacobi",
                                                            "ksp_rtol": 1e-12})
    assert ksp.getType() == "cg"
    ksp = solvers.linear_solver(A, MPI.COMM_WORLD, prefix)
    assert ksp.getType() == "preonly" and ksp.getPC().getType() == "lu"
    assert not any(k.startswith(prefix + "ksp_rtol") for k in PETSc.Options().getAll())
    _assert_solves_diagonal(ksp, A, 1e-14)
    solvers.clear_options(prefix)
    assert not any(k.startswith(prefix) for k in PETSc.Options().getAll())


def test_a_krylov_solver_gets_no_factorisation_options():
    """CG + Jacobi from the direct defaults: no LU-package keys left for PETSc to call unused."""
    prefix = solvers.prefix("test", "krylov")
    A = _diagonal()
    ksp = solvers.linear_solver(A, MPI.COMM_WORLD, prefix, {"ksp_type": "cg", "pc_type": "jacobi",
                                                            "ksp_rtol": 1e-12})
    ksp.setUp()
    keys = [k for k in PETSc.Options().getAll() if k.startswith(prefix)]
    assert keys and not any("factor" in k or "mumps" in k or "superlu" in k for k in keys)
    _assert_solves_diagonal(ksp, A, 1e-10)
    solvers.clear_options(prefix)
