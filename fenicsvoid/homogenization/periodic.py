# SPDX-License-Identifier: MIT
"""Periodic constraints for a box RVE with dolfinx_mpc (spec 04 §2.3, §7).

The periodic boundary conditions of eqs. 4.1–4.3 (faces, edges with ``(−e_jkm)^n``, vertices with
``(−1)^δ_jk``) all reduce to ``u(x⁺) − u(x⁻) = ε̂·(x⁺ − x⁻)`` per periodic image pair. With the
fluctuation split ``u = ε̂·x + ũ`` they become plain periodicity of ũ (and of T̃ for conduction),
which is what this module imposes.

Construction (spec 04 §7 lesson (a)): **one** ``create_periodic_constraint_topological`` call on a
meshtag of all facets on x = L_x, y = L_y, z = L_z (§2.3's single geometrical call works as well).
The mesh must be O(1) in size (:mod:`.voxel_mesh` scales the longest edge to 1): with voxel
coordinates 0 … 24 both calls abort in dolfinx_mpc 0.5.0 on 2 ranks
(``append_master_data: num_found == num_unique``), on the unit box they do not.

Slaves are all dofs with ``x_k = L_k`` for any k; the relation sends *every* coordinate equal to
``L_k`` to 0 in one step, so an edge slave maps to the origin-side edge and the corner (L, L, L)
to the origin, and no constraint chains arise. Three independent face constraints give
the wrong slave count and break symmetry silently (§7), so the slave count is checked against
``bs·((nx+1)(ny+1)(nz+1) − nx·ny·nz)`` — ``3((N+1)³ − N³)`` for a vector space on an N³ cube —
and a mismatch raises.

The null space (rigid translations of ũ, constants of T̃) is removed by a homogeneous Dirichlet
pin, passed to the constraint. **The pin is an interior node, not the master corner** that §2.3
suggests: dolfinx_mpc 0.5.0 adds the slave contributions to a master's row after the Dirichlet
rows were eliminated, so a pinned master keeps its off-diagonal entries — the matrix is then
unsymmetric and the pin is not enforced (measured: the "pinned" origin moved by 0.28 voxel and a
z-laminate showed a C14 coupling of 1e-5·C11). A node none of whose cells touches a slave face
(the node nearest the centre) is an ordinary dof, its elimination is exact, and it fixes the same
constant. Averages do not depend on which node is pinned (ε(ũ) is invariant under translations).
This needs at least 3 cells per axis.

Choices the spec leaves open: the geometric tolerance of the slave test is 1e-6 voxel edges.
"""

from dataclasses import dataclass

import numpy as np

__all__ = ["PeriodicSpace", "periodic_space", "expected_slave_count"]

_TOL = 1e-6
"""Geometric tolerance for "x_k = L_k", in voxel edges."""


@dataclass
class PeriodicSpace:
    """A function space with its periodic multi-point constraint and corner pin.

    Attributes:
        V: the original (unconstrained) Lagrange space.
        mpc: the finalized ``dolfinx_mpc.MultiPointConstraint``.
        bcs: the corner pin (list with one ``DirichletBC``).
        slaves: global number of slave dofs (block components counted).
    """

    V: object
    mpc: object
    bcs: list
    slaves: int


def expected_slave_count(shape, bs):
    """Slave dofs of a fully periodic Q1 box: bs·(Π(n_k + 1) − Π n_k) (spec 04 §7).

    Args:
        shape: cells per axis (nx, ny, nz).
        bs: block size (3 for displacement, 1 for temperature).

    Returns:
        int.
    """
    nodes = int(np.prod([n + 1 for n in shape]))
    return bs * (nodes - int(np.prod(shape)))


def periodic_space(V, lengths, cells):
    """Constrain ``V`` to periodic functions on the box [0, L] and pin one interior node.

    Args:
        V: a Lagrange space (scalar, or vector with block size 3) on a box mesh.
        lengths: box edges (L_x, L_y, L_z), mesh units, shape (3,).
        cells: cells per axis (n_x, n_y, n_z) of the box.

    Returns:
        :class:`PeriodicSpace`.

    Raises:
        RuntimeError: the slave count differs from :func:`expected_slave_count` (degree-1
            spaces only; for higher degrees the count is not checked).
    """
    from petsc4py import PETSc

    import dolfinx_mpc
    from dolfinx import fem
    from dolfinx import mesh as dmesh

    from fenicsvoid import compat

    L = np.asarray(lengths, dtype=float)
    cells = tuple(int(n) for n in cells)
    h = L / np.asarray(cells, dtype=float)
    tol = _TOL * h.min()
    comm = V.mesh.comm
    bs = V.dofmap.index_map_bs

    def on_slave_face(x):
        return np.logical_or.reduce([np.isclose(x[k], L[k], atol=tol) for k in range(3)])

    def relation(x):
        out = x.copy()
        for k in range(3):
            hit = np.isclose(x[k], L[k], atol=tol)
            out[k][hit] = x[k][hit] - L[k]
        return out

    if min(cells) < 3:
        raise ValueError(f"periodic RVE: expected at least 3 cells per axis, found {list(cells)}")
    centre = np.floor(np.asarray(cells) / 2) * h

    def at_centre(x):
        return np.logical_and.reduce([np.isclose(x[k], centre[k], atol=tol) for k in range(3)])

    dofs = fem.locate_dofs_geometrical(V, at_centre)
    zero = np.zeros(bs, dtype=PETSc.ScalarType) if bs > 1 else PETSc.ScalarType(0.0)
    pin = fem.dirichletbc(zero, dofs, V)
    domain = V.mesh
    fdim = domain.topology.dim - 1
    facets = dmesh.locate_entities_boundary(domain, fdim, on_slave_face)
    order = np.argsort(facets)
    tags = dmesh.meshtags(domain, fdim, facets[order].astype(np.int32),
                          np.full(facets.size, 1, dtype=np.int32))
    mpc = dolfinx_mpc.MultiPointConstraint(V)
    mpc.create_periodic_constraint_topological(V, tags, 1, relation, [pin])
    mpc.finalize()
    slaves = comm.allreduce(int(mpc.num_local_slaves), op=_sum())
    degree = compat.element_degree(V)
    if degree == 1:
        expected = expected_slave_count(cells, bs)
        if slaves != expected:
            raise RuntimeError(f"periodic constraint: {slaves} slave dofs, expected {expected} "
                               f"= {bs}·((nx+1)(ny+1)(nz+1) − nx·ny·nz) for a {cells} box: "
                               "corners/edges constrained wrongly")
    return PeriodicSpace(V, mpc, [pin], slaves)


def _sum():
    from mpi4py import MPI

    return MPI.SUM


class ConstrainedSystem:
    """One periodic linear system, assembled once and solved for many right-hand sides (§2.13).

    The bilinear form is assembled with the constraint (dolfinx_mpc 0.5.0's ``LinearProblem``
    reassembles A on every solve, spec 04 §7), the KSP is set up once (AMG hierarchy or LU
    factors), and each right-hand side is the same compiled linear form with new constants.

    Args:
        space: :class:`PeriodicSpace`.
        a: the UFL bilinear form.
        L: the UFL linear form (its constants change between load cases).
        options_prefix: PETSc options prefix (:func:`fenicsvoid.solvers.prefix`).
        defaults: default PETSc options (copied); ``options`` override them.
        options: user PETSc options, or None.
        near_nullspace: callable A → list of PETSc vectors (GAMG's near-null space), or None.
    """

    def __init__(self, space, a, L, *, options_prefix, defaults, options=None,
                 near_nullspace=None):
        import time

        from petsc4py import PETSc

        import dolfinx_mpc
        from dolfinx import fem

        from fenicsvoid import solvers

        self.space = space
        mpc = space.mpc
        self._a, self._L = fem.form(a), fem.form(L)
        t0 = time.perf_counter()
        self.A = dolfinx_mpc.assemble_matrix(self._a, mpc, bcs=space.bcs)
        self.b = dolfinx_mpc.assemble_vector(self._L, mpc)
        self.assembly_time = _max_time(space.V.mesh.comm, time.perf_counter() - t0)
        if near_nullspace is not None:
            self._modes = near_nullspace(self.A)
            self.A.setNearNullSpace(PETSc.NullSpace().create(vectors=self._modes,
                                                             comm=space.V.mesh.comm))
        t0 = time.perf_counter()
        self.ksp = PETSc.KSP().create(space.V.mesh.comm)
        self.ksp.setOperators(self.A)
        self.options = solvers.configure(self.ksp, options_prefix, defaults, options)
        # GAMG reads its level-smoother options (mg_levels_*, mg_coarse_*) only in KSPSetUp;
        # solvers.configure keeps them in the database until the prefix is configured again
        self.ksp.setUp()
        self.setup_time = _max_time(space.V.mesh.comm, time.perf_counter() - t0)
        self.iterations = []
        self.solve_times = []
        self.method = "lu" if self.ksp.getPC().getType() == "lu" else self.ksp.getType()

    @property
    def dofs(self):
        """Global number of unknowns before constraints (V's dofs × block size)."""
        imap = self.space.V.dofmap.index_map
        return imap.size_global * self.space.V.dofmap.index_map_bs

    def solve(self, u):
        """Assemble the current right-hand side, solve into Function ``u``, back-substitute.

        Args:
            u: a Function on ``space.mpc.function_space`` (overwritten).

        Raises:
            fenicsvoid.solvers.SolverError: the KSP did not converge (reason, iterations).
        """
        import time

        from petsc4py import PETSc

        import dolfinx_mpc
        from dolfinx.fem import petsc as fpetsc

        from fenicsvoid import compat, solvers

        t0 = time.perf_counter()
        mpc = self.space.mpc
        dolfinx_mpc.assemble_vector(self._L, mpc, b=self.b)
        dolfinx_mpc.apply_lifting(self.b, [self._a], [self.space.bcs], mpc)
        self.b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        fpetsc.set_bc(self.b, self.space.bcs)
        x = compat.petsc_vector(u)
        solvers.solve(self.ksp, self.b, x)
        x.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
        compat.mpc_backsubstitution(mpc, u)
        self.iterations.append(int(self.ksp.getIterationNumber()))
        self.solve_times.append(_max_time(self.space.V.mesh.comm, time.perf_counter() - t0))

    def destroy(self):
        """Free the PETSc objects."""
        self.ksp.destroy()
        self.A.destroy()
        self.b.destroy()


class LinearAverages:
    """Volume integrals of fields linear in the fluctuation, as one assembled vector each.

    A volume average such as ⟨σ⟩ (eq. 4.6) or ⟨q⟩ (eq. 4.32) is ``(1/|Ω|)(ℓ_i(ũ) + c_i)`` with
    ℓ_i a linear functional of ũ and c_i a constant of the load case. ℓ_i(ũ) = r_i · ũ with
    ``r_i = assemble_vector(ℓ_i(v))`` over *all* dofs of the unconstrained space (slaves
    included, which back-substitution has set), so the averages of a solve are one small dense
    product ``R ũ`` plus an allreduce instead of one volume integral per component and case.
    The result equals ``assemble_scalar`` of the same integrand to round-off.

    Args:
        V: the unconstrained space of the test functions in ``forms``.
        forms: UFL linear forms ℓ_i(v), one per component.
    """

    def __init__(self, V, forms):
        from petsc4py import PETSc

        from dolfinx import fem
        from dolfinx.fem import petsc as fpetsc

        self.comm = V.mesh.comm
        self.n = V.dofmap.index_map.size_local * V.dofmap.index_map_bs
        rows = []
        for f in forms:
            vec = fpetsc.assemble_vector(fem.form(f))
            vec.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
            rows.append(np.array(vec.getArray(readonly=True)[:self.n]))
            vec.destroy()
        self.R = np.array(rows).reshape(len(forms), self.n)

    def __call__(self, u):
        """Global ``R ũ`` for Function ``u`` (on the constrained or the original space)."""
        imap = u.function_space.dofmap.index_map
        if imap.size_local * u.function_space.dofmap.index_map_bs != self.n:
            raise ValueError(f"LinearAverages: expected {self.n} owned dofs, found "
                             f"{imap.size_local * u.function_space.dofmap.index_map_bs}")
        return self.comm.allreduce(self.R @ u.x.array[:self.n], op=_sum())


def phase_volumes(chi, comm):
    """|Ω_p| = ∫ χ_p dΩ of each DG0 phase indicator (global)."""
    import ufl
    from dolfinx import fem

    local = np.array([fem.assemble_scalar(fem.form(c * ufl.dx(c.function_space.mesh)))
                      for c in chi])
    return comm.allreduce(local, op=_sum())


def _max_time(comm, seconds):
    from mpi4py import MPI

    return comm.allreduce(seconds, op=MPI.MAX)


def iterative_defaults(rtol, *, elasticity):
    """CG + GAMG defaults (spec 04 §7 prototype: threshold 0.01, Chebyshev/Jacobi smoothing).

    The elasticity matrix from ``dolfinx_mpc.assemble_matrix`` already carries block size 3, so
    GAMG aggregates nodes, not components, with the six rigid-body modes. Measured at 24³
    (sphere c = 0.1, contrast 90, 2 ranks, CPU s per rank for set-up | two solves, iterations):
    threshold 0.01: 1.6 | 4.3 (28); 0.02: 1.4 | 3.5 (27); −1 (no dropping): 1.3 | 5.7 (43);
    Chebyshev sweeps 1: 1.4 | 4.0 (40), 3: 1.4 | 4.0 (24); unsmoothed aggregation
    (agg_nsmooths 0) with one sweep: 0.5 | 5.8 (67). These CPU times were taken on a loaded
    machine and repeat to about ±20 %; within that the variants tie, except for the clearly
    worse no-dropping and unsmoothed ones, so the prototype's set stays. The per-iteration cost
    is memory-bound matrix traffic (spec 04 §7).

    Args:
        rtol: relative residual tolerance of CG (see :mod:`.elasticity` for its justification).
        elasticity: True for the vector problem (GAMG with the rigid-body near-null space).

    Returns:
        dict of PETSc options.
    """
    return {"ksp_type": "cg", "ksp_rtol": rtol, "ksp_atol": 0.0, "ksp_max_it": 2000,
            "pc_type": "gamg", "pc_gamg_threshold": 0.01 if elasticity else 0.02,
            "pc_gamg_agg_nsmooths": 1, "mg_levels_ksp_type": "chebyshev",
            "mg_levels_pc_type": "jacobi", "mg_levels_ksp_max_it": 2,
            "ksp_error_if_not_converged": True}


def choose_defaults(method, dofs, rtol, *, elasticity, lu_max_dofs=12_000):
    """PETSc defaults for ``method`` = "auto" | "lu" | "cg" (auto: LU up to ``lu_max_dofs``).

    LU by MUMPS is exact but its cost grows fast (spec 04 §7: 12 s at 16³, 145 s at 24³ with the
    reference BLAS); the AMG-preconditioned CG is linear in the dofs.
    """
    from fenicsvoid import solvers

    if method not in ("auto", "lu", "cg"):
        raise ValueError(f"solver method: expected 'auto', 'lu' or 'cg', found {method!r}")
    if method == "lu" or (method == "auto" and dofs <= lu_max_dofs):
        return "lu", solvers.default_direct_options()
    return "cg", iterative_defaults(rtol, elasticity=elasticity)
