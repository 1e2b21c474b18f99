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

from fenicsvoid import progress

__all__ = ["PeriodicSpace", "periodic_space", "expected_slave_count", "block_cg",
           "default_rtol", "BLOCK_RTOL", "SEQUENTIAL_RTOL"]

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
    :meth:`solve_all` solves all load cases together (block CG with the KSP's preconditioner,
    :func:`block_cg`); :meth:`solve` one at a time.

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

        from fenicsvoid import compat, solvers

        t0 = time.perf_counter()
        mpc = self.space.mpc
        self._assemble_rhs()
        x = compat.petsc_vector(u)
        solvers.solve(self.ksp, self.b, x)
        x.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
        compat.mpc_backsubstitution(mpc, u)
        self.iterations.append(int(self.ksp.getIterationNumber()))
        self.solve_times.append(_max_time(self.space.V.mesh.comm, time.perf_counter() - t0))

    def _assemble_rhs(self):
        """Assemble the current linear form into ``self.b`` (constraint, lifting, BCs)."""
        from petsc4py import PETSc

        import dolfinx_mpc
        from dolfinx.fem import petsc as fpetsc

        mpc = self.space.mpc
        dolfinx_mpc.assemble_vector(self._L, mpc, b=self.b)
        dolfinx_mpc.apply_lifting(self.b, [self._a], [self.space.bcs], mpc)
        self.b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        fpetsc.set_bc(self.b, self.space.bcs)

    def solve_all(self, cases, functions, *, block=True):
        """Solve for several right-hand sides of the same matrix, back-substitute each.

        ``cases[j]()`` sets the constants of the linear form for case j. With a CG solver and
        ``block`` every right-hand side is assembled first and they are solved together by
        :func:`block_cg` with the KSP's preconditioner and tolerances (``iterations`` gets the
        block iteration at which each case converged, ``solve_times`` one entry for the lot);
        otherwise each case goes through :meth:`solve` in turn (LU factors or CG).

        Args:
            cases: callables, one per load case, each setting the constants of ``L``.
            functions: Functions on ``space.mpc.function_space`` (overwritten), one per case.
            block: use block CG when the KSP is CG.

        Raises:
            fenicsvoid.solvers.SolverError: a solve that did not converge.
        """
        import time

        from fenicsvoid import compat

        if len(cases) != len(functions):
            raise ValueError(f"solve_all: expected one Function per case ({len(cases)}), found "
                             f"{len(functions)}")
        if not (block and self.ksp.getType() == "cg" and len(cases) > 1):
            pairs = zip(cases, functions, strict=True)
            for set_case, u in progress.steps(pairs, "load case", total=len(cases)):
                set_case()
                self.solve(u)
            return
        t0 = time.perf_counter()
        n = self.A.getLocalSize()[0]
        B = np.zeros((n, len(cases)), order="F")
        for j, set_case in enumerate(cases):
            set_case()
            self._assemble_rhs()
            B[:, j] = self.b.getArray(readonly=True)
        rtol, _, _, max_it = self.ksp.getTolerances()  # atol 0 (iterative_defaults)
        X, its = block_cg(self.A, self.ksp.getPC(), B, rtol=rtol, max_it=max_it,
                          name=self.ksp.getOptionsPrefix())
        for j, u in enumerate(functions):
            u.x.array[:n] = X[:, j]
            u.x.scatter_forward()
            compat.mpc_backsubstitution(self.space.mpc, u)
        self.iterations.extend(int(i) for i in its)
        self.solve_times.append(_max_time(self.space.V.mesh.comm, time.perf_counter() - t0))

    def destroy(self):
        """Free the PETSc objects."""
        self.ksp.destroy()
        self.A.destroy()
        self.b.destroy()


def block_cg(A, pc, B, *, rtol, max_it, name="", drop=1e-10):
    """Block preconditioned conjugate gradients for ``A X = B``, all columns at once.

    Spec 04 §2.13 (the seven elastic right-hand sides share one matrix). O'Leary's block CG
    with the search block kept A-orthonormal and rank-revealing, and converged columns
    deflated (the variable-block form of Ji & Li's breakdown-free block CG)::

        R = B, Z = M R, P = orth_A(Z)
        repeat:  α = Pᵀ R;  X += P α;  R −= (A P) α;  Z = M R    (active columns)
                 stop column j when ‖Z_j‖ ≤ rtol ‖M B_j‖
                 P = orth_A(Z − P (A P)ᵀ Z)

    ``orth_A(W)`` scales the columns of W to unit A-norm, diagonalises their A-Gram matrix
    and drops the directions whose eigenvalue is below ``drop`` times the largest (singular
    values below √drop = 1e-5 of a unit column): exactly or nearly dependent right-hand sides
    (for a two-phase isotropic RVE the expansion load is a combination of the three normal
    ones, Levin's relation, spec V4) cost nothing and do not break the recurrence. Each
    iteration applies A once to the whole block (``MatMatMult``, one pass over A instead of
    one per column) and the preconditioner to every active column; the Krylov space of all
    columns together converges in fewer iterations than each column alone (about 19 instead
    of 28 for the seven elastic cases). The stopping test is PETSc's default for CG
    (preconditioned residual norm relative to that of the right-hand side, atol 0), per
    column, so each column meets the tolerance of a single-RHS CG.

    The effective moduli are bilinear outputs b_iᵀ A⁻¹ b_j (the stress average of case j is
    the load vector of case i applied to ũ_j). With the residual of column j orthogonal to a
    search space that holds the approximate solution x_i of every other column, the output
    error is b_iᵀ e_j = e_iᵀ A e_j: quadratic in the solver error, where a separate CG per
    column leaves x_iᵀ r_j, linear in it. Measured (24³ sphere, 8³/12³ three phases with soft
    voids, against LU or rtol 1e-12): block rtol 1e-4 changes C_ij by ≤ 3.3e-8 of itself, α by
    ≤ 4.6e-7, κ by ≤ 3.8e-9; per-case CG needs rtol 1e-6 for 2.6e-7, 4.5e-7, 2.7e-8. Hence
    :data:`BLOCK_RTOL`.

    Args:
        A: assembled SPD ``PETSc.Mat``.
        pc: the set-up SPD preconditioner (``PETSc.PC``).
        B: right-hand sides, owned rows, shape (n_local, s).
        rtol: relative tolerance of the preconditioned residual norm, per column.
        max_it: most block iterations.
        name: solver name (options prefix) for error messages.
        drop: relative eigenvalue threshold of the rank-revealing A-orthonormalisation.

    Returns:
        (X, iterations): solutions (n_local, s) and, per column, the block iteration at which
        it converged (0 for a zero right-hand side).

    Raises:
        fenicsvoid.solvers.SolverError: not converged within ``max_it``, or breakdown.

    References:
        D. P. O'Leary, The block conjugate gradient algorithm and related methods, Linear
        Algebra Appl. 29 (1980) 293–322, doi:10.1016/0024-3795(80)90247-5.
        H. Ji, Y. Li, A breakdown-free block conjugate gradient method, BIT 57 (2017)
        379–403, doi:10.1007/s10543-016-0631-z.
    """
    from petsc4py import PETSc

    from fenicsvoid.solvers import SolverError

    comm = A.getComm().tompi4py()
    n, s = B.shape
    size = A.getSize()[0]

    def gram(X, Y):
        return comm.allreduce(X.T @ Y, op=_sum())

    def norms(X):
        return np.sqrt(comm.allreduce(np.einsum("ij,ij->j", X, X), op=_sum()))

    def dense(X):
        return PETSc.Mat().createDense(((n, size), (PETSc.DECIDE, X.shape[1])), array=X,
                                       comm=A.getComm())

    def apply_A(P):
        P = np.asfortranarray(P)
        Pm = dense(P)
        Qm = A.matMult(Pm)
        Q = np.array(Qm.getDenseArray(), order="F")
        Pm.destroy()
        Qm.destroy()
        return Q

    xv, yv = A.createVecLeft(), A.createVecLeft()

    def apply_M(R):  # column by column (PCMatApply of GAMG measured no faster, .elasticity)
        Z = np.empty_like(R, order="F")
        for j in range(R.shape[1]):
            xv.setArray(R[:, j])
            pc.apply(xv, yv)
            Z[:, j] = yv.getArray(readonly=True)
        return Z

    def orth(W, Q):
        G = gram(W, Q)
        d = np.sqrt(np.abs(np.diag(G)))
        d[d == 0] = 1.0
        lam, V = np.linalg.eigh(0.5 * (G + G.T) / np.outer(d, d))
        keep = lam > drop * max(lam.max(), 0.0)
        T = (V[:, keep] / np.sqrt(lam[keep])) / d[:, None]
        return W @ T, Q @ T

    try:
        scale = norms(B)
        scale[scale == 0] = 1.0
        R = np.asfortranarray(B / scale)
        X = np.zeros((n, s), order="F")
        iterations = np.zeros(s, dtype=int)
        Z = apply_M(R)
        z0 = norms(Z)
        active = np.flatnonzero(z0 > 0)
        P = Q = None
        if active.size:
            P, Q = orth(Z[:, active], apply_A(Z[:, active]))
        it = 0
        tick = progress.Every()
        while active.size:
            if P.shape[1] == 0:
                raise SolverError(f"block CG {name}: breakdown (search block empty) after "
                                  f"{it} iterations, {active.size} columns unconverged")
            it += 1
            alpha = gram(P, R[:, active])
            X[:, active] += P @ alpha
            R[:, active] -= Q @ alpha
            Z = apply_M(R[:, active])
            ratio = norms(Z) / z0[active]
            done = ratio <= rtol
            iterations[active[done]] = it
            if done.all():
                break
            if it >= max_it:
                raise SolverError(f"block CG {name} did not converge: {int((~done).sum())} of "
                                  f"{s} columns above rtol {rtol:g} after {it} iterations "
                                  f"(largest relative residual {ratio.max():.2e})")
            if tick():
                progress.log.info("block CG %s: iteration %d, %d of %d load cases converged, "
                                  "largest relative residual %.1e (rtol %.0e)", name, it,
                                  s - active.size + int(done.sum()), s, ratio.max(), rtol)
            active, Z = active[~done], Z[:, ~done]
            W = Z - P @ gram(Q, Z)
            P, Q = orth(W, apply_A(W))
    finally:
        xv.destroy()
        yv.destroy()
    return X * scale, iterations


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


UNSMOOTHED_MIN_DOFS = 4_000_000
"""Elasticity dofs from which GAMG aggregates without smoothing the prolongator.

Smoothed aggregation's Galerkin products dominate the memory of a large RVE: measured peak
resident memory summed over 2 ranks, 4.7 kB per dof at 96³ (2.74M dofs: 1.6 GB per rank mesh +
constraint, 2.0 after assembly, 5.5 after GAMG set-up, 6.45 after the block solves), so 128³
(6.4M dofs) would need ≈ 28–31 GB. Unsmoothed aggregation (``pc_gamg_agg_nsmooths 0``) at 64³:
peak 1957 → 1312 MB per rank (−33 %), set-up 34 → 11 s, block-CG iterations 15 → 32, CPU
+18 %, stresses equal to 1e-8. Below the threshold the faster smoothed variant is kept (96³
fits in 13 GB); above it the leaner one. Measured at 128³ (6.44M dofs, sphere c = 0.1, 2 ranks,
all ten load cases): peak 9.5 GB per rank (19.1 GB together, within 24 GiB), 49 block-CG
iterations (elastic) and 6 (conduction), 1114 s CPU on the busier rank. ``[solver]
pc_gamg_agg_nsmooths`` overrides either choice.
"""


def iterative_defaults(rtol, *, elasticity, dofs=0):
    """CG + GAMG defaults (spec 04 §7 prototype: threshold 0.01, Chebyshev/Jacobi smoothing).

    The elasticity matrix from ``dolfinx_mpc.assemble_matrix`` already carries block size 3, so
    GAMG aggregates nodes, not components, with the six rigid-body modes. Measured at 24³
    (sphere c = 0.1, contrast 90, 2 ranks, CPU s per rank for set-up | two solves, iterations):
    threshold 0.01: 1.6 | 4.3 (28); 0.02: 1.4 | 3.5 (27); −1 (no dropping): 1.3 | 5.7 (43);
    Chebyshev sweeps 1: 1.4 | 4.0 (40), 3: 1.4 | 4.0 (24); unsmoothed aggregation
    (agg_nsmooths 0) with one sweep: 0.5 | 5.8 (67). These CPU times were taken on a loaded
    machine and repeat to about ±20 %; within that the variants tie, except for the clearly
    worse no-dropping and unsmoothed ones, so the prototype's set stays, except that the
    unsmoothed variant, slower but a third leaner, takes over for large elasticity problems
    (:data:`UNSMOOTHED_MIN_DOFS`). The per-iteration cost is memory-bound matrix traffic
    (spec 04 §7).

    Args:
        rtol: relative residual tolerance of CG (see :mod:`.elasticity` for its justification).
        elasticity: True for the vector problem (GAMG with the rigid-body near-null space).
        dofs: global dofs; elasticity from :data:`UNSMOOTHED_MIN_DOFS` on aggregates without
            prolongator smoothing, to fit the memory.

    Returns:
        dict of PETSc options.
    """
    lean = elasticity and dofs >= UNSMOOTHED_MIN_DOFS
    return {"ksp_type": "cg", "ksp_rtol": rtol, "ksp_atol": 0.0, "ksp_max_it": 2000,
            "pc_type": "gamg", "pc_gamg_threshold": 0.01 if elasticity else 0.02,
            "pc_gamg_agg_nsmooths": 0 if lean else 1, "mg_levels_ksp_type": "chebyshev",
            "mg_levels_pc_type": "jacobi", "mg_levels_ksp_max_it": 2,
            "ksp_error_if_not_converged": True}


BLOCK_RTOL = 1e-4
"""Default CG tolerance with block CG (functional errors quadratic in it; :func:`block_cg`)."""

SEQUENTIAL_RTOL = 1e-6
"""Default CG tolerance with one CG per load case (errors linear in it)."""


def default_rtol(rtol, block):
    """``rtol`` if given, else :data:`BLOCK_RTOL` (block CG) or :data:`SEQUENTIAL_RTOL`."""
    if rtol is not None:
        return float(rtol)
    return BLOCK_RTOL if block else SEQUENTIAL_RTOL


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
    return "cg", iterative_defaults(rtol, elasticity=elasticity, dofs=dofs)
