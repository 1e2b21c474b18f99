# SPDX-License-Identifier: MIT
"""Taylor–Hood Stokes flow around one rigid particle in the particle frame (spec 05 §5).

Equations (5.86)–(5.89), weak form (5.101): find ``(u, p)`` with

    ∫ 2μ(γ̇) D(u):D(v) dx − ∫ p div v dx − ∫ q div u dx = 0,  γ̇ = sqrt(2 D:D),

``u = L_loc x`` on the far field (BC1, deviatoric ``L_loc = Zᵀ L Z``), ``u = U + Ψ̇ × x`` on the
particle (BC3; 2D: ``u = U + φ̇ (−x2, x1)``), and the pressure pinned to 0 at one far-field
vertex (BC2). Everything here is non-dimensional: lengths in b, rates in γ̇_c, stresses in
μ_ref·γ̇_c (the scene converts).

Hydrodynamic force and torque (generalised forces ``F_k`` on the particle, in rigid mode k) are
the residual ("volume") form of spec §10, ``F_k = −R(u, p; ξ_k)``, with ``ξ_k`` the velocity of
the Newtonian unit solution of rigid mode k (equal to mode k on the particle, 0 on the far field).
Since the discrete residual vanishes on interior test functions, this is exactly the reaction of
the particle's Dirichlet dofs (spec §5 (a)); the sign is fixed by the Stokes-drag test (F4).

Choices the spec leaves open:

* **Newtonian superposition** (spec §5 (b)): one LU of the constant matrix; unit solutions for
  the rigid modes (2D: 2 translations + rotation; 3D: 3 + 3) with u = 0 outside, and for a basis
  of trace-free ``L_loc`` (2D: 3; 3D: 8, symmetric and antisymmetric) with the particle fixed.
  ``Ẏ = −R⁻¹ F_L c`` with R the (negative definite) resistance matrix, and the surface pressure
  is the same linear combination of the unit pressures: an orbit costs back-substitutions only.
  The basis' transposed pairs E_ij, E_ji differ by a far-field rotation, whose solution is the
  rigid motion minus the unit rotations: 11 solves in 3D (5 in 2D), not 14 (6).
* **Gauge** (spec §5 BC2 [CHOICE]): pressures are reported shifted so that the mean over the
  far-field boundary is 0 (the scene adds p0).
* **Surface pressure** is the P1 pressure at the particle-surface vertices (spec §5 outputs).
  A recovered surface pressure is available too (:class:`SurfaceTraction`: ``p = −n·t`` with
  the consistent reaction traction t, at the P2 surface nodes; ``Superposition.
  recovered_pressure``, ``NonlinearStokes.recovered_pressure``). Measured: it matches the P1
  value within ~1 % for the 2D Newtonian tip and the circle, does not improve the coarse sphere
  poles of F4 (P1 −5.97/−4.60, recovered −5.75/−4.62, exact −5.25), and oscillates between
  vertex and mid-edge nodes in the tip layer of a power law n = 0.2 (so the scene keeps P1).
  The tip value is also fitted over each tip cap (:class:`fenicsvoid.fibre.tip.TipFit`,
  ``extremes(...)["tips_fit"]``): the P1 vertex value at a 3D pole is the noisiest one.
* **Quadrature**: one fixed degree (default 4) for the Newtonian and the nonlinear forms, so that
  a power law with n = 1 reproduces the Newtonian solution to solver tolerance.
* **GNF** (spec §5 (c)): SNES Newton on the nonlinear Stokes problem at given particle velocity,
  inside an outer Newton on Ψ̇ (U_c = 0 exactly by central symmetry, spec §5) that drives the
  torque to ``|Q| ≤ tol`` (non-dimensional, default 1e-8 of μ_ref γ̇_c a^d). The torque Jacobian
  comes from tangent problems (rotation mode j on the particle, 0 outside), back-substituted with
  the SNES's last factorisation; if a direct start of the SNES fails, continuation in the power
  index n from 1 in steps of 0.2 (spec §5), halving a step that fails (down to 0.2/64).
  After each outer step the next SNES starts from the first-order predictor
  ``w + Σ_j ∂w/∂ω_j Δω_j`` (the tangent solutions of the torque Jacobian), so that it needs
  about one Newton step; one Jacobian matrix and SNES serve every power index (the MUMPS
  analysis of the fixed sparsity is kept). :data:`FROZEN_LU_OPTIONS` is a Newton–Krylov
  variant that reuses one LU across steps (the 3D scene's default).
"""

import dataclasses
import math
import time

from mpi4py import MPI
from petsc4py import PETSc

import numpy as np

from fenicsvoid import compat, solvers
from fenicsvoid.fibre import geometry
from fenicsvoid.fibre.tip import TipFit

__all__ = ["FROZEN_LU_OPTIONS", "LINEAR_SOLVERS", "PRESSURE_MASS_OPTIONS",
           "NonlinearStokes", "ScaledLaw",
           "StokesProblem",
           "Superposition", "SurfaceTraction", "block_solver", "far_field_basis",
           "rigid_modes", "rigid_near_nullspace", "velocity_index_sets"]


def rigid_modes(dim):
    """Rigid-body modes in the particle frame: functions x (gdim, N) → velocity (gdim, N).

    2D: translations e1, e2 and the rotation (−x2, x1) (counter-clockwise, = φ̇ of
    :func:`fenicsvoid.jeffery.orbits.planar_angular_velocity`). 3D: e1, e2, e3 and e_k × x.
    """
    def translation(k):
        return lambda x: np.eye(dim)[:, [k]] * np.ones(x.shape[1])

    if dim == 2:
        return [translation(0), translation(1), lambda x: np.vstack([-x[1], x[0]])]
    rotations = [lambda x: np.vstack([0 * x[0], -x[2], x[1]]),
                 lambda x: np.vstack([x[2], 0 * x[0], -x[0]]),
                 lambda x: np.vstack([-x[1], x[0], 0 * x[0]])]
    return [translation(0), translation(1), translation(2), *rotations]


def far_field_basis(dim):
    """A basis of trace-free d×d velocity gradients, shape (n, d, d): 3 in 2D, 8 in 3D."""
    basis = []
    for i in range(dim):
        for j in range(dim):
            if i != j:
                E = np.zeros((dim, dim))
                E[i, j] = 1.0
                basis.append(E)
    for i in range(dim - 1):
        E = np.zeros((dim, dim))
        E[i, i], E[dim - 1, dim - 1] = 1.0, -1.0
        basis.append(E)
    return np.array(basis)


@dataclasses.dataclass(frozen=True)
class ScaledLaw:
    """A viscosity law in non-dimensional form: ``μ̂(ŝ) = μ(γ̇_c² ŝ)/μ_ref``.

    Args:
        law: a :class:`fenicsvoid.rheology.ViscosityModel`.
        rate: γ̇_c, 1/s.
        viscosity: μ_ref, Pa·s (default μ(γ̇_c)).
    """

    law: object
    rate: float = 1.0
    viscosity: float | None = None

    @property
    def reference(self):
        """μ_ref (Pa·s)."""
        return self.viscosity if self.viscosity is not None else \
            self.law.reference_viscosity(self.rate)

    def of_rate_squared(self, s):
        """Non-dimensional viscosity of the non-dimensional ŝ = γ̂̇² (UFL or numpy)."""
        return self.law.of_rate_squared(self.rate ** 2 * s) / self.reference

    @property
    def newtonian(self):
        """True if the law is rate-independent."""
        return self.law.newtonian

    @property
    def power_index(self):
        """The power index n of the law (1 for a Newtonian law, declared by the law)."""
        return 1.0 if self.law.is_newtonian else self.law.power_index

    def with_power_index(self, n):
        """The same law with power index n (continuation), same μ_ref."""
        return ScaledLaw(dataclasses.replace(self.law, power_index=n), self.rate, self.reference)


class StokesProblem:
    """Spaces, boundary conditions and forms of the particle-frame problem (collective).

    Args:
        pmesh: :class:`fenicsvoid.fibre.geometry.ParticleMesh` (lengths in b).
        quadrature_degree: quadrature degree of every form.
    """

    def __init__(self, pmesh, *, quadrature_degree=4):
        import ufl
        from dolfinx import fem

        self.pmesh = pmesh
        mesh = pmesh.mesh
        self.mesh, self.comm, self.dim = mesh, mesh.comm, mesh.geometry.dim
        self.W = compat.taylor_hood_space(mesh)
        self.V, self.V_to_W = self.W.sub(0).collapse()
        self.Q, self.Q_to_W = self.W.sub(1).collapse()
        fdim = self.dim - 1
        ft = pmesh.facet_tags
        self.particle_facets = ft.indices[ft.values == geometry.PARTICLE]
        far_facets = ft.indices[ft.values == geometry.FAR_FIELD]
        sub_u, sub_p = self.W.sub(0), self.W.sub(1)
        self.u_far, self.u_particle = fem.Function(self.V), fem.Function(self.V)
        self.p_pin = fem.Function(self.Q)
        dofs_far = fem.locate_dofs_topological((sub_u, self.V), fdim, far_facets)
        dofs_particle = fem.locate_dofs_topological((sub_u, self.V), fdim, self.particle_facets)
        pin = pmesh.pin
        tol = 1e-6 * pmesh.radius
        dofs_pin = fem.locate_dofs_geometrical(
            (sub_p, self.Q), lambda x: np.linalg.norm(x[:self.dim].T - pin, axis=1) < tol)
        found = self.comm.allreduce(len(dofs_pin[1]), op=MPI.SUM)
        if found == 0:
            raise RuntimeError(f"pressure pin: no pressure dof at the far-field point {pin}")
        self.dofs_far, self.dofs_particle, self.dofs_pin = dofs_far, dofs_particle, dofs_pin
        self.bcs = [fem.dirichletbc(self.u_far, dofs_far, sub_u),
                    fem.dirichletbc(self.u_particle, dofs_particle, sub_u),
                    fem.dirichletbc(self.p_pin, dofs_pin, sub_p)]
        self.dx = ufl.Measure("dx", domain=mesh,
                              metadata={"quadrature_degree": quadrature_degree})
        self.ds = ufl.Measure("ds", domain=mesh, subdomain_data=ft)
        self.w = fem.Function(self.W)
        v, q = ufl.TestFunctions(self.W)
        zero = fem.Constant(mesh, np.zeros(self.dim, dtype=PETSc.ScalarType))
        self.zero_form = fem.form(ufl.inner(zero, v) * self.dx)
        self._surface_dofs()
        # outer-boundary mean of p (gauge) as a form of the solution's pressure
        one = fem.Constant(mesh, PETSc.ScalarType(1.0))
        self.far_length = self.integrate(one * self.ds(geometry.FAR_FIELD))
        self.far_mean_form = fem.form(ufl.split(self.w)[1] * self.ds(geometry.FAR_FIELD))

    # ------------------------------------------------------------------ helpers

    @property
    def dofs(self):
        """Global number of degrees of freedom (velocity + pressure)."""
        imap = self.W.dofmap.index_map
        return imap.size_global * self.W.dofmap.index_map_bs

    def integrate(self, expr):
        """``comm.allreduce`` of the assembled scalar form (STYLE §8)."""
        from dolfinx import fem

        return self.comm.allreduce(fem.assemble_scalar(fem.form(expr)), op=MPI.SUM)

    def _surface_dofs(self):
        """Owned P1 pressure dofs on the particle: W indices, coordinates, tip markers."""
        from dolfinx import fem

        w_dofs, q_dofs = fem.locate_dofs_topological((self.W.sub(1), self.Q), self.dim - 1,
                                                       self.particle_facets)
        owned = q_dofs < self.Q.dofmap.index_map.size_local
        self.surface_w = np.asarray(w_dofs)[owned]
        self.surface_x = self.Q.tabulate_dof_coordinates()[np.asarray(q_dofs)[owned],
                                                          :self.dim]
        self.tip_local = []
        tol = 1e-8 * self.pmesh.semi_axes[0]
        for tip in self.pmesh.tips:
            hit = np.flatnonzero(np.linalg.norm(self.surface_x - tip, axis=1) < tol)
            self.tip_local.append(int(hit[0]) if hit.size else -1)
        counts = self.comm.allreduce(np.array([int(k >= 0) for k in self.tip_local]), op=MPI.SUM)
        if np.any(counts != 1):
            raise RuntimeError(f"surface pressure: the tips {self.pmesh.tips.tolist()} are not "
                               f"pressure vertices (found {counts.tolist()} owners)")
        # the fitted tip pressure (ellipsoids only; a cap with too few vertices: none, why)
        self.tip_fit, self.tip_fit_note = None, "the particle is not an ellipsoid"
        if self.pmesh.shape == "ellipsoid":
            try:
                self.tip_fit = TipFit(self.surface_x, self.pmesh.semi_axes, self.comm)
                self.tip_fit_note = ""
            except ValueError as exc:  # raised on every rank (global counts)
                self.tip_fit_note = str(exc)

    def set_far_field(self, L_loc):
        """Far-field BC1 ``u = L_loc x`` (L_loc (d, d), non-dimensional)."""
        L_loc = np.asarray(L_loc, dtype=float)
        self.u_far.interpolate(lambda x: L_loc @ x[:self.dim])
        self.u_far.x.scatter_forward()

    def set_rigid(self, velocity):
        """Particle BC3 from generalised velocities Ẏ (2D: U1, U2, φ̇; 3D: U, Ψ̇)."""
        velocity = np.asarray(velocity, dtype=float)
        modes = rigid_modes(self.dim)
        self.u_particle.interpolate(lambda x: sum(c * m(x[:self.dim])
                                                  for c, m in zip(velocity, modes, strict=True)))
        self.u_particle.x.scatter_forward()

    def gauge(self, w=None):
        """Outer-boundary mean of the pressure of ``w`` (default the current solution)."""
        from dolfinx import fem

        if w is not None and w is not self.w:
            self.w.x.array[:] = w.x.array
        return self.comm.allreduce(fem.assemble_scalar(self.far_mean_form),
                                   op=MPI.SUM) / self.far_length

    def surface_pressure(self, w):
        """Owned particle-surface P1 pressures of ``w`` (unshifted), shape (n_local,)."""
        return w.x.array[self.surface_w].copy()

    def rhs(self, bcs, a_form):
        """Right-hand side of a Dirichlet-only problem: lifting of the BC values."""
        from dolfinx.fem import petsc as fpetsc

        b = fpetsc.create_vector(self.zero_form)
        with b.localForm() as local:
            local.set(0.0)
        fpetsc.apply_lifting(b, [a_form], [bcs])
        b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        fpetsc.set_bc(b, bcs)
        return b

    def extremes(self, p_surface):
        """Global min and max of a surface pressure with locations, and the tip values.

        Args:
            p_surface: owned surface values (n_local,), already gauge-shifted.

        Returns:
            dict with ``min``, ``x_min``, ``max``, ``x_max``, ``tips`` (2,, the P1 vertex
            values), and ``tips_fit`` and ``fit`` (the dict of the same extremes of the values
            with each tip cap replaced by its fit, :meth:`fenicsvoid.fibre.tip.TipFit.smoothed`;
            NaN and None without a fit, ``tip_fit_note`` says why).
        """
        out = _extremes(self.comm, p_surface, self.surface_x, self.tip_local)
        out["tips_fit"], out["fit"] = np.full(2, np.nan), None
        if self.tip_fit is not None:
            fit = _extremes(self.comm, self.tip_fit.smoothed(p_surface), self.surface_x,
                            self.tip_local)
            out["tips_fit"], out["fit"] = fit["tips"], fit
        return out


def _extremes(comm, p_surface, x, tip_local):
    """Global min/max of owned surface values with their points, and the tip values."""
    if p_surface.size:
        k_min, k_max = int(np.argmin(p_surface)), int(np.argmax(p_surface))
        local = (p_surface[k_min], x[k_min], p_surface[k_max], x[k_max])
    else:
        local = (math.inf, None, -math.inf, None)
    tips = np.array([p_surface[k] if k >= 0 else 0.0 for k in tip_local])
    gathered = comm.allgather(local)
    lo = min(gathered, key=lambda g: g[0])
    hi = max(gathered, key=lambda g: g[2])
    return {"min": float(lo[0]), "x_min": np.asarray(lo[1]), "max": float(hi[2]),
            "x_max": np.asarray(hi[3]), "tips": comm.allreduce(tips, op=MPI.SUM)}


class SurfaceTraction:
    """Recovered particle-surface pressure from the consistent reaction traction; collective.

    The P1 pressure at a surface vertex converges slowly at a sharp tip (spec 05 §10: −9.6
    against −15.53). The reaction of the particle's Dirichlet velocity dofs, ``r_i = R(w; φ_i)``
    (the residual of (5.101) on the P2 basis functions φ_i of the particle surface), is the
    variationally consistent traction: the surface field ``t`` with ``∫_Γ t·φ_i ds = −r_i``
    (the traction σ·n on the particle, n its outward normal), found by one solve with the P2
    surface mass matrix ``M = ∫_Γ u·v ds`` (identity on every other dof). On a rigid no-slip
    surface the normal viscous stress vanishes (∇(u − rigid) = g ⊗ n with g·n = div u = 0), so
    ``−n·σ·n = p`` and the recovered surface pressure is ``p = −n·t`` at the P2 surface nodes
    (vertices and edge midpoints). It uses the whole stress of the elements touching the
    surface, P2 velocity gradients included, rather than the P1 vertex value alone.

    The normal n is the L2 projection of the (curved, P2-geometry) facet normal on the same
    surface space, normalised at each node, so any particle shape works (spheroid, cylinder).

    Args:
        problem: :class:`StokesProblem`.
        options: PETSc options of the surface-mass solve (prefix ``fenicsvoid_fibre_traction_``;
            default CG + Jacobi, rtol 1e-13).

    Attributes:
        x: owned surface-node coordinates (n_local, d).
        tip_local: local index of each tip node in ``x`` or −1 (2,).
    """

    def __init__(self, problem, *, options=None):
        import ufl
        from dolfinx import fem
        from dolfinx.fem import petsc as fpetsc

        self.problem = pr = problem
        V, dim = pr.V, pr.dim
        imap = V.dofmap.index_map
        n_blocks = imap.size_local + imap.num_ghosts
        blocks = np.asarray(fem.locate_dofs_topological(V, dim - 1, pr.particle_facets))
        others = np.setdiff1d(np.arange(n_blocks, dtype=np.int32), blocks).astype(np.int32)
        bc = fem.dirichletbc(fem.Function(V), others)
        u, v = ufl.TrialFunction(V), ufl.TestFunction(V)
        ds = pr.ds(geometry.PARTICLE)
        # the zero volume term only gives the identity rows a place in the sparsity pattern
        zero = fem.Constant(pr.mesh, PETSc.ScalarType(0.0))
        mass = ufl.inner(u, v) * ds + zero * ufl.inner(u, v) * ufl.dx(domain=pr.mesh)
        self.M = fpetsc.assemble_matrix(fem.form(mass), bcs=[bc])
        self.M.assemble()
        # CG + Jacobi: the surface mass matrix is well conditioned after diagonal scaling
        # (bounded independently of h); a direct solve would factorise the stored zeros
        defaults = {"ksp_type": "cg", "pc_type": "jacobi", "ksp_rtol": 1e-13,
                    "ksp_atol": 1e-30, "ksp_max_it": 2000}
        defaults.update(options or {})
        self.ksp = solvers.linear_solver(self.M, pr.comm, solvers.prefix("fibre", "traction"),
                                         defaults)
        self.ksp.setUp()
        owned = blocks[blocks < imap.size_local]
        self.blocks = owned
        self.x = V.tabulate_dof_coordinates()[owned, :dim]
        # W indices of the owned V dofs (V_to_W is unrolled: block k, component c → k·d + c)
        self.v_to_w = np.asarray(pr.V_to_W).reshape(-1, dim)[:imap.size_local]
        self._t = fem.Function(V)
        self._rhs = fem.Function(V)
        nf = ufl.FacetNormal(pr.mesh)
        # FacetNormal points out of the fluid, i.e. into the particle: n = −nf
        b = fpetsc.assemble_vector(fem.form(ufl.inner(-nf, v) * ds))
        b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        fpetsc.set_bc(b, [bc])
        n = fem.Function(V)
        solvers.solve(self.ksp, b, compat.petsc_vector(n))
        b.destroy()
        normal = n.x.array[:imap.size_local * dim].reshape(-1, dim)[owned]
        self.normal = normal / np.linalg.norm(normal, axis=1, keepdims=True)
        self.tip_local = []
        tol = 1e-8 * pr.pmesh.semi_axes[0]
        for tip in pr.pmesh.tips:
            hit = np.flatnonzero(np.linalg.norm(self.x - tip, axis=1) < tol)
            self.tip_local.append(int(hit[0]) if hit.size else -1)
        counts = pr.comm.allreduce(np.array([int(k >= 0) for k in self.tip_local]), op=MPI.SUM)
        if np.any(counts != 1):
            raise RuntimeError(f"recovered pressure: the tips {pr.pmesh.tips.tolist()} are not "
                               f"velocity nodes (found {counts.tolist()} owners)")

    def traction(self, residual):
        """Surface traction σ·n on the particle from an assembled residual vector.

        Args:
            residual: ``R(w; ·)`` on the mixed space, ghost-accumulated (PETSc Vec).

        Returns:
            (n_local, d) traction at the owned surface nodes (non-dimensional).
        """
        dim = self.problem.dim
        r = residual.getArray(readonly=True)
        rhs = self._rhs.x.array
        rhs[:] = 0.0
        owned = rhs[:len(self.v_to_w) * dim].reshape(-1, dim)
        owned[self.blocks] = -r[self.v_to_w[self.blocks]]
        self._rhs.x.scatter_forward()
        solvers.solve(self.ksp, compat.petsc_vector(self._rhs), compat.petsc_vector(self._t))
        return self._t.x.array[:len(self.v_to_w) * dim].reshape(-1, dim)[self.blocks].copy()

    def pressure(self, residual):
        """Recovered surface pressure ``p = −n·t`` at the owned surface nodes (pin gauge)."""
        return -np.einsum("ij,ij->i", self.normal, self.traction(residual))

    def extremes(self, p_surface):
        """As :meth:`StokesProblem.extremes`, on the recovered surface nodes."""
        return _extremes(self.problem.comm, p_surface, self.x, self.tip_local)


def _stokes_forms(problem, law):
    """UFL residual R(w; v), its Jacobian, for a (scaled) law; w = problem.w."""
    import ufl

    from fenicsvoid import rheology

    u, p = ufl.split(problem.w)
    v, q = ufl.TestFunctions(problem.W)
    mu = rheology.ufl_viscosity(law, u)
    dx = problem.dx
    F = (2.0 * mu * ufl.inner(ufl.sym(ufl.grad(u)), ufl.sym(ufl.grad(v))) * dx
         - p * ufl.div(v) * dx - q * ufl.div(u) * dx)
    J = ufl.derivative(F, problem.w, ufl.TrialFunction(problem.W))
    return F, J


LINEAR_SOLVERS = ("lu", "iterative", "iterative-hypre", "iterative-gamg")
"""Linear solvers of :class:`Superposition`: LU, or MINRES + block preconditioner
(:func:`block_solver`; ``iterative`` = ``iterative-hypre``, BoomerAMG on the velocity block,
``iterative-gamg`` GAMG with the rigid-body near-nullspace).

Measured (3D r_e = 6 spheroid, R = 10a, one rotation unit solve to rtol 1e-8, serial):

* pressure block: Jacobi on the pressure mass matrix (one diagonal scaling) 80 MINRES
  iterations at 81k and at 129k DOFs; four Chebyshev–Jacobi sweeps
  (:data:`PRESSURE_MASS_OPTIONS`, an almost exact mass inverse) 56 at both sizes, 25 % less
  CPU per solve; an exact mass solve (inner CG to 1e-10) also 56. The count does not grow
  with refinement (81k → 129k DOFs); the coarse r_e = 2, R = 5a test mesh (7k DOFs, growth
  0.8) takes 78 (Jacobi 101).
* velocity block: an exact velocity solve (LU of K) instead of one BoomerAMG V-cycle gives
  45 iterations (with the exact mass), at 8× the cost; BoomerAMG nodal coarsening 58, GAMG
  105: one BoomerAMG V-cycle stays the default.
* pressure gauge: the pin (BC2, an identity row in A and P) and, instead, no pin with the
  constant pressure as the null space of A (``MatSetNullSpace``, its component removed from
  the right-hand side; the discrete outer flux is 1e-15, so the system is consistent) take the
  same iterations (80/82, 56/56): the pin only adds one isolated eigenvalue. The pin stays.
* the remaining 45 iterations with both blocks exact are the discrete inf-sup constant of the
  ball-minus-spheroid mesh (MINRES with exact blocks would take 3 if M_p were the Schur
  complement).

Cost against MUMPS (one factorisation + 14 back-substitutions, measured before the rotation
identity cut them to 11 (:meth:`Superposition._far_rotation`); 2-core machine under load, CPU
seconds): 81k DOFs 7.6 s per iterative unit solve (≈ 105 s for 14) against ≈ 116 s for LU at
99k; 129k DOFs 12.2 s (≈ 170 s) against 155 s; the whole 3D rung (mesh, set-up, 14 solves of
57–59 iterations) 258 s at 166k DOFs with a peak of 1.3 GB, against 215 s and 13.4 GB for LU at
151k. The iterative cost grows as N and the LU cost faster than N^1.5 (spec 05 §10), so the
iterative path wins above ~150k DOFs and is the only one beyond LU's memory; LU stays the
default for the smaller meshes."""

PRESSURE_MASS_OPTIONS = {
    "fieldsplit_p_ksp_type": "chebyshev", "fieldsplit_p_ksp_max_it": 4,
    "fieldsplit_p_ksp_chebyshev_eigenvalues": "0.5,2.5",
    "fieldsplit_p_ksp_norm_type": "none", "fieldsplit_p_pc_type": "jacobi"}
"""Pressure block of :func:`block_solver`: four Chebyshev sweeps with Jacobi on ``M_p/μ``.

The spectrum of ``diag(M)⁻¹M`` of a P1 mass matrix lies in the element bounds [1/2, 5/2]
(tetrahedra; [1/2, 2] for triangles), independent of the mesh, so a fixed Chebyshev
polynomial in those bounds is a fixed, symmetric positive definite approximation of ``M⁻¹``
(four sweeps reduce the error by 1/T_4(3/2) = 1/23.5), as MINRES requires. It stays positive
definite for any eigenvalue up to 3.5 (where T_4 reaches T_4(3/2)), which covers the slightly
non-affine cells of the curved P2 geometry and the pin's unit row.

References:
    A. J. Wathen, T. Rees, Chebyshev semi-iteration in preconditioning for problems including
    the mass matrix, Electron. Trans. Numer. Anal. 34 (2009) 125–135.
"""


def velocity_index_sets(problem):
    """PETSc index sets of the owned velocity and pressure rows of the mixed space.

    PCFieldSplit needs sorted sets; ``order`` maps them back to the collapsed spaces: entry i
    of the velocity block is the owned V value ``order[i]`` (used for the near-nullspace). The
    velocity set gets block size d when every node's d components are consecutive rows.

    Returns:
        ``(is_u, is_p, order)``.
    """
    W, comm, dim = problem.W, problem.comm, problem.dim
    imap = W.dofmap.index_map
    bs = W.dofmap.index_map_bs
    owned = imap.size_local * bs
    offset = imap.local_range[0] * bs
    sets = []
    for space, to_w, block in ((problem.V, problem.V_to_W, dim), (problem.Q, problem.Q_to_W, 1)):
        n = space.dofmap.index_map.size_local * space.dofmap.index_map_bs
        rows = np.asarray(to_w, dtype=np.int64)[:n]
        if np.any(rows >= owned):
            raise RuntimeError("mixed space: an owned sub-space dof maps to a ghost row")
        order = np.argsort(rows, kind="stable")
        rows = rows[order]
        index_set = PETSc.IS().createGeneral((rows + offset).astype(PETSc.IntType), comm=comm)
        if block > 1:
            nodes = order.reshape(-1, block) // block if n % block == 0 else None
            blocked = nodes is not None and bool(np.all(nodes == nodes[:, :1])) and \
                bool(np.all(np.diff(rows.reshape(-1, block), axis=1) == 1))
            if comm.allreduce(blocked, op=MPI.LAND):
                index_set.setBlockSize(block)
            velocity_order = order
        sets.append(index_set)
    return sets[0], sets[1], velocity_order


def rigid_near_nullspace(problem, order):
    """Orthonormal rigid-body modes of the velocity block (GAMG's near-nullspace).

    Args:
        problem: :class:`StokesProblem`.
        order: the velocity ``order`` of :func:`velocity_index_sets`.

    Returns:
        A ``PETSc.NullSpace`` of 3 (2D) or 6 (3D) vectors.
    """
    from dolfinx import fem

    V = problem.V
    n = V.dofmap.index_map.size_local * V.dofmap.index_map_bs
    f = fem.Function(V)
    vectors = []
    for mode in rigid_modes(problem.dim):
        f.interpolate(mode)
        vec = PETSc.Vec().createMPI((n, PETSc.DECIDE), comm=problem.comm)
        vec.setArray(f.x.array[:n][order])
        for other in vectors:  # Gram–Schmidt (twice is enough for 6 vectors)
            vec.axpy(-vec.dot(other), other)
        for other in vectors:
            vec.axpy(-vec.dot(other), other)
        vec.scale(1.0 / vec.norm())
        vectors.append(vec)
    return PETSc.NullSpace().create(vectors=vectors, comm=problem.comm)


def block_solver(problem, A, options=None, *, velocity_pc="hypre", viscosity=1.0,
                 velocity_block="strain"):
    """MINRES with a block-diagonal preconditioner for the Taylor–Hood matrix A (set up).

    Preconditioning matrix ``P = diag(K, M_p/μ)``: K the viscous block ``∫ 2μ D(u):D(v)`` of
    (5.101) with the same boundary conditions as A (one AMG V-cycle; GAMG gets the rigid-body
    near-nullspace), and the viscosity-weighted pressure mass matrix ``∫ p q/μ`` (four
    Chebyshev–Jacobi sweeps, :data:`PRESSURE_MASS_OPTIONS`), the standard spectrally
    equivalent approximation of the Schur complement ``B K⁻¹ Bᵀ``; the
    pinned pressure row (BC2) is the identity in both. A and P are symmetric (Dirichlet rows
    and columns removed), so MINRES applies. One set-up (the AMG hierarchy) serves every
    right-hand side.

    Args:
        problem: :class:`StokesProblem`.
        A: the assembled matrix of (5.101) with ``problem.bcs``.
        options: PETSc options over :func:`fenicsvoid.solvers.saddle_point_options` and
            :data:`PRESSURE_MASS_OPTIONS` (prefix ``fenicsvoid_fibre_stokes_``).
        velocity_pc: ``"gamg"`` or ``"hypre"``.
        viscosity: μ of the viscous block and the pressure weight (UFL expression or number).
        velocity_block: ``"strain"`` (K as in A) or ``"laplacian"`` (``∫ μ ∇u:∇v``, spectrally
            equivalent to K on the homogeneous Dirichlet space by Korn's inequality, and
            friendlier to scalar AMG).

    Returns:
        ``(ksp, P)``: the set-up ``PETSc.KSP`` and its preconditioning matrix.
    """
    import ufl
    from dolfinx import fem
    from dolfinx.fem import petsc as fpetsc

    pr = problem
    u, p = ufl.TrialFunctions(pr.W)
    v, q = ufl.TestFunctions(pr.W)
    mu = viscosity
    if velocity_block == "strain":
        a_u = 2.0 * mu * ufl.inner(ufl.sym(ufl.grad(u)), ufl.sym(ufl.grad(v))) * pr.dx
    elif velocity_block == "laplacian":
        a_u = mu * ufl.inner(ufl.grad(u), ufl.grad(v)) * pr.dx
    else:
        raise ValueError(f"velocity_block: expected 'strain' or 'laplacian', found "
                         f"{velocity_block!r}")
    a_p = a_u + (1.0 / mu) * p * q * pr.dx
    P = fpetsc.assemble_matrix(fem.form(a_p), bcs=pr.bcs)
    P.assemble()
    is_u, is_p, order = velocity_index_sets(pr)
    nsp = rigid_near_nullspace(pr, order) if velocity_pc == "gamg" else None
    opts = dict(PRESSURE_MASS_OPTIONS)
    opts.update(options or {})
    ksp = solvers.saddle_point_solver(A, P, pr.comm, solvers.prefix("fibre", "stokes"),
                                      [("u", is_u), ("p", is_p)], nsp, opts,
                                      velocity_pc=velocity_pc)
    return ksp, P


class Superposition:
    """Newtonian unit solutions on one factorisation (spec 05 §5 (b)); collective.

    Args:
        problem: :class:`StokesProblem`.
        options: PETSc options for the linear solver (prefix ``fenicsvoid_fibre_stokes_``).
        linear: ``"lu"`` (one factorisation) or ``"iterative"`` (MINRES with the block
            preconditioner of :func:`block_solver`, one AMG set-up; ``"iterative-gamg"``
            for GAMG instead of BoomerAMG on the velocity block), see :data:`LINEAR_SOLVERS`.
        traction_options: PETSc options of the surface-traction solve (:class:`SurfaceTraction`).

    Attributes:
        surface: the :class:`SurfaceTraction` (recovered pressure nodes, their extremes).
        resistance: R (n_rigid, n_rigid), force in mode k per unit velocity in mode j.
        far_forces: F_L (n_rigid, n_basis): force in mode k of far-field basis m, particle fixed.
        factor_time: wall time of assembly + factorisation, or of assembly + preconditioner
            set-up for the iterative solver (s, max over ranks).
        solve_time: mean wall time of one back-substitution or iterative solve (s).
        iterations: Krylov iterations of each unit solve (1 each for LU): one per rigid mode
            and one per far-field basis element except the transposes, which differ from an
            earlier element by a rotation (:meth:`_far_rotation`; ``n_solves`` = 11 in 3D,
            5 in 2D); later direct solves append theirs.
    """

    def __init__(self, problem, *, options=None, traction_options=None, linear="lu"):
        import ufl
        from dolfinx import fem
        from dolfinx.fem import petsc as fpetsc

        from fenicsvoid import rheology

        if linear not in LINEAR_SOLVERS:
            raise ValueError(f"linear: expected one of {LINEAR_SOLVERS}, found {linear!r}")
        self.linear = linear
        self.iterations = []
        self.problem = pr = problem
        dim = pr.dim
        F, _ = _stokes_forms(pr, rheology.Newtonian(1.0))
        self.residual_form = fem.form(F)
        u, p = ufl.TrialFunctions(pr.W)
        v, q = ufl.TestFunctions(pr.W)
        a = (2.0 * ufl.inner(ufl.sym(ufl.grad(u)), ufl.sym(ufl.grad(v))) * pr.dx
             - p * ufl.div(v) * pr.dx - q * ufl.div(u) * pr.dx)
        self.a_form = fem.form(a)
        start = time.perf_counter()
        A = fpetsc.assemble_matrix(self.a_form, bcs=pr.bcs)
        A.assemble()
        self.A = A
        if linear == "lu":
            self.ksp = solvers.linear_solver(A, pr.comm, solvers.prefix("fibre", "stokes"),
                                             options)
            self.ksp.setUp()
        else:
            self.ksp, self.P = block_solver(pr, A, options,
                                            velocity_pc=linear.partition("-")[2] or "hypre")
        self.factor_time = pr.comm.allreduce(time.perf_counter() - start, op=MPI.MAX)
        n_rigid = 3 if dim == 2 else 6
        self.basis = far_field_basis(dim)
        self.rigid, self.far = [], []
        start = time.perf_counter()
        for j in range(n_rigid):
            pr.set_far_field(np.zeros((dim, dim)))
            pr.set_rigid(np.eye(n_rigid)[j])
            self.rigid.append(self._solve())
        for m, E in enumerate(self.basis):
            k = next((k for k in range(m) if np.array_equal(self.basis[k], E.T)), None)
            if k is None:
                pr.set_far_field(E)
                pr.set_rigid(np.zeros(n_rigid))
                self.far.append(self._solve())
            else:  # E = E_kᵀ = E_k + (E − E_k), the second part a rotation: no solve
                self.far.append(self._far_rotation(E - self.basis[k], self.far[k]))
        self.n_solves = len(self.iterations)
        self.solve_time = (pr.comm.allreduce(time.perf_counter() - start, op=MPI.MAX)
                           / self.n_solves)
        # test functions ξ_k: unit rigid velocities with the pressure part zeroed
        self.xi = []
        for w in self.rigid:
            xi = w.copy()
            xi.x.array[pr.Q_to_W] = 0.0
            self.xi.append(xi)
        # one residual per unit solution gives its forces and its recovered surface pressure
        self.surface = SurfaceTraction(pr, options=traction_options)
        rigid = [self._reactions(w) for w in self.rigid]
        far = [self._reactions(w) for w in self.far]
        self.resistance = np.array([f for f, _ in rigid]).T
        self.far_forces = np.array([f for f, _ in far]).T
        self.rigid_pr = np.array([p for _, p in rigid]).T
        self.far_pr = np.array([p for _, p in far]).T
        self.rigid_p = np.array([pr.surface_pressure(w) for w in self.rigid]).T
        self.far_p = np.array([pr.surface_pressure(w) for w in self.far]).T
        self.rigid_gauge = np.array([pr.gauge(w) for w in self.rigid])
        self.far_gauge = np.array([pr.gauge(w) for w in self.far])

    @property
    def n_rigid(self):
        """Number of rigid modes (3 in 2D, 6 in 3D)."""
        return len(self.rigid)

    def _far_rotation(self, W, base):
        """Unit solution of the far field ``(W + E_k) x`` from that of E_k, W antisymmetric.

        A far-field rotation ``W x = ω × x`` with the particle turning at ω is the rigid motion
        u = W x, p = 0 of the whole domain, which the discrete problem holds exactly (linear
        velocity in P2, divergence-free, the pin at p = 0). By linearity the far-field solution
        with the particle at rest is ``W x − Σ_j ω_j u_j``, u_j the unit rotations: one solve
        of the 3D basis' three transposed pairs (2D: one pair) is saved each, for any shape.
        """
        from dolfinx import fem

        pr, dim = self.problem, self.problem.dim
        omega = [W[1, 0]] if dim == 2 else [W[2, 1], W[0, 2], W[1, 0]]
        rigid_v = fem.Function(pr.V)
        rigid_v.interpolate(lambda x: W @ x[:dim])
        w = base.copy()
        w.x.array[np.asarray(pr.V_to_W)] += rigid_v.x.array
        rotations = self.rigid[-len(omega):]
        for om, u_j in zip(omega, rotations, strict=True):
            w.x.array[:] -= om * u_j.x.array
        return w

    def _solve(self):
        from dolfinx import fem

        pr = self.problem
        b = pr.rhs(pr.bcs, self.a_form)
        w = fem.Function(pr.W)
        solvers.solve(self.ksp, b, compat.petsc_vector(w))
        self.iterations.append(self.ksp.getIterationNumber())
        w.x.scatter_forward()
        b.destroy()
        return w

    def direct_solve(self, L_loc, velocity):
        """One direct solve with the given far field and particle velocity (a check)."""
        self.problem.set_far_field(L_loc)
        self.problem.set_rigid(velocity)
        return self._solve()

    def _reactions(self, w):
        """Forces (:meth:`force`) and recovered surface pressure (pin gauge) of ``w``."""
        from dolfinx.fem import petsc as fpetsc

        self.problem.w.x.array[:] = w.x.array
        r = fpetsc.assemble_vector(self.residual_form)
        r.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        forces = np.array([-r.dot(compat.petsc_vector(x)) for x in self.xi])
        p = self.surface.pressure(r)
        r.destroy()
        return forces, p

    def force(self, w, xi=None):
        """Generalised forces on the particle ``F_k = −R(w; ξ_k)`` (spec §10 residual form).

        Args:
            w: a solution Function on the mixed space.
            xi: test functions (default the rigid unit solutions).

        Returns:
            (n_rigid,) forces then torques (non-dimensional).
        """
        from dolfinx.fem import petsc as fpetsc

        pr = self.problem
        pr.w.x.array[:] = w.x.array
        r = fpetsc.assemble_vector(self.residual_form)
        r.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        out = np.array([-r.dot(compat.petsc_vector(x)) for x in (xi or self.xi)])
        r.destroy()
        return out

    def coefficients(self, L_loc):
        """Coefficients c of a trace-free L_loc in :func:`far_field_basis` (exact)."""
        L_loc = np.asarray(L_loc, dtype=float)
        scale = max(np.abs(L_loc).max(), np.finfo(float).tiny)
        if abs(np.trace(L_loc)) > 1e-10 * scale:
            raise ValueError(f"L_loc: expected a trace-free gradient, found trace "
                             f"{np.trace(L_loc):.3g}")
        L_loc = L_loc - np.trace(L_loc) / len(L_loc) * np.eye(len(L_loc))  # rounding of Zᵀ L Z
        B = self.basis.reshape(len(self.basis), -1).T
        c, *_ = np.linalg.lstsq(B, L_loc.ravel(), rcond=None)
        return c

    def velocity(self, L_loc):
        """Force- and torque-free generalised velocity ``Ẏ = −R⁻¹ F_L c`` (spec §5 (b))."""
        return -np.linalg.solve(self.resistance, self.far_forces @ self.coefficients(L_loc))

    def surface_pressure(self, L_loc, velocity=None):
        """Owned surface pressures (gauge: far-field mean 0) of the superposed solution."""
        c = self.coefficients(L_loc)
        Y = self.velocity(L_loc) if velocity is None else np.asarray(velocity, dtype=float)
        return self.far_p @ c + self.rigid_p @ Y - (self.far_gauge @ c + self.rigid_gauge @ Y)

    def recovered_pressure(self, L_loc, velocity=None):
        """Recovered surface pressures of the superposed solution (far-field mean 0).

        Args:
            L_loc: trace-free local gradient (d, d), non-dimensional.
            velocity: generalised particle velocity; default the force-free one.

        Returns:
            (n_local,) values at the owned nodes ``self.surface.x`` (:class:`SurfaceTraction`).
        """
        c = self.coefficients(L_loc)
        Y = self.velocity(L_loc) if velocity is None else np.asarray(velocity, dtype=float)
        return self.far_pr @ c + self.rigid_pr @ Y - (self.far_gauge @ c + self.rigid_gauge @ Y)

    def solution(self, L_loc, velocity=None):
        """The superposed solution Function (for fields and checks)."""
        from dolfinx import fem

        c = self.coefficients(L_loc)
        Y = self.velocity(L_loc) if velocity is None else np.asarray(velocity, dtype=float)
        w = fem.Function(self.problem.W)
        for coef, wm in zip((*c, *Y), (*self.far, *self.rigid), strict=True):
            w.x.array[:] += coef * wm.x.array
        return w


FROZEN_LU_OPTIONS = {"ksp_type": "gmres", "ksp_gmres_restart": 40, "ksp_max_it": 40,
                     "ksp_rtol": 1e-9, "ksp_atol": 1e-14, "snes_lag_preconditioner": -2,
                     "snes_lag_preconditioner_persists": True}
"""Optional SNES options of :class:`NonlinearStokes`: Newton–Krylov with a frozen LU.

Each Newton step solves the exact (re-assembled) Jacobian by GMRES, preconditioned by an LU
factorisation of an earlier Jacobian; the LU is computed once and kept across Newton steps,
outer iterations, RK4 stages and time steps (``snes_lag_preconditioner -2`` + ``persists``),
and recomputed when the power index changes or a solve with it fails (GMRES not converged in
``ksp_max_it``, or a line-search failure), after which that solve is repeated. Not the
default: in 2D a factorisation costs only ~15 back-substitutions, and the frozen LU needed
~30 GMRES iterations per Newton step (measured, 10k DOFs, n = 0.5: 124 factorisation times per
RK4 step against ~30 for plain Newton). It is meant for 3D, where one LU costs ~100 solves:
measured (bench_fibre 3d-z, r_e = 6, 67k DOFs, 2 ranks, n = 0.5, one RK4 step = three new stages
and the next step's first, 18 SNES iterations either way) 143 s wall / 81 s CPU per rank against
460 s / 446 s for plain Newton, i.e. 4.3 (wall) and 2.5 (CPU) times the 33 s of one Newtonian
factorisation, against 13.9 times.
"""


class NonlinearStokes:
    """Shear-thinning Stokes with torque-free rotation (spec 05 §5 (c)); collective.

    Args:
        problem: :class:`StokesProblem`.
        superposition: the Newtonian :class:`Superposition` (test functions ξ, warm start).
        law: a :class:`ScaledLaw`.
        options: PETSc options of the SNES (prefix ``fenicsvoid_fibre_snes_``), over
            :data:`FROZEN_LU_OPTIONS` and the project's Newton defaults.
        torque_tolerance: outer-Newton tolerance on ``|Q|`` (non-dimensional, units μ_ref γ̇_c b^d).
        max_outer: outer Newton iterations before failing.
        continuation_step: step in n of the continuation from n = 1.
        linear: the Jacobian solves: ``"lu"`` (direct, default) or ``"iterative"``
            (``"iterative-hypre"``, ``"iterative-gamg"``): MINRES with the block-diagonal
            preconditioner of :func:`block_solver` rebuilt at each Jacobian from the current
            viscosity, ``P = diag(∫ 2μ(γ̇) D(u):D(v), ∫ p q/μ(γ̇))``. The Jacobian of a
            generalised Newtonian law is symmetric (the residual is the derivative of the
            dissipation potential), and for 0 < n ≤ 1 its velocity block is positive definite
            (the tangent viscosity along D is nμ > 0), so MINRES applies; no factorisation
            is stored (3D rungs whose LU does not fit).
    """

    def __init__(self, problem, superposition, law, *, options=None, torque_tolerance=None,
                 max_outer=25, continuation_step=0.2, linear="lu"):
        from dolfinx import fem

        if linear not in LINEAR_SOLVERS:
            raise ValueError(f"linear: expected one of {LINEAR_SOLVERS}, found {linear!r}")
        self.problem, self.sup, self.law = problem, superposition, law
        self.linear = linear
        self.velocity_pc = "gamg" if linear == "iterative-gamg" else "hypre"
        base = {}
        if linear != "lu":
            base = solvers.saddle_point_options(self.velocity_pc)
            base.update(PRESSURE_MASS_OPTIONS)
            base["ksp_rtol"] = 1e-9
        base.update(options or {})
        self.options = base
        self.frozen = self.options.get("snes_lag_preconditioner") is not None and \
            self.options.get("ksp_type", "preonly") != "preonly"
        self.refactorisations = 0
        a = problem.pmesh.semi_axes[0]
        self.torque_tolerance = (torque_tolerance if torque_tolerance is not None
                                 else 1e-8 * a ** problem.dim)
        self.max_outer, self.continuation_step = max_outer, continuation_step
        dim = problem.dim
        self.rot = [2] if dim == 2 else [3, 4, 5]
        self.dw = fem.Function(problem.W)
        self.u_far_t, self.u_part_t = fem.Function(problem.V), fem.Function(problem.V)
        self.bcs_t = [fem.dirichletbc(self.u_far_t, problem.dofs_far, problem.W.sub(0)),
                      fem.dirichletbc(self.u_part_t, problem.dofs_particle, problem.W.sub(0)),
                      problem.bcs[2]]
        self._forms = {}
        self.tangents = [fem.Function(problem.W) for _ in self.rot]
        self.snes_iterations = 0
        self.continuations = 0
        self.snes = None
        self._set_law(law)

    def _set_law(self, law):
        import ufl
        from dolfinx import fem
        from dolfinx.fem import petsc as fpetsc

        key = law.power_index
        if key not in self._forms:
            F, J = _stokes_forms(self.problem, law)
            P = None
            if self.linear != "lu":
                from fenicsvoid import rheology

                pr = self.problem
                u, p = ufl.TrialFunctions(pr.W)
                v, q = ufl.TestFunctions(pr.W)
                mu = rheology.ufl_viscosity(law, ufl.split(pr.w)[0])
                P = fem.form(2.0 * mu * ufl.inner(ufl.sym(ufl.grad(u)), ufl.sym(ufl.grad(v)))
                             * pr.dx + (1.0 / mu) * p * q * pr.dx)
            self._forms[key] = (fem.form(F), fem.form(J), fem.form(ufl.action(J, self.dw)), P)
        self.F_form, self.J_form, self.Jdw_form, self.P_form = self._forms[key]
        changed = self.snes is not None and law is not getattr(self, "current", None)
        self.current = law
        if self.snes is not None:
            # same sparsity for every law: keep the matrix, the SNES and its analysis; a new
            # power index changes the Jacobian too much for the frozen LU
            if changed and self.frozen:
                self._refactorise()
            return
        self._fresh = True
        self.A = fpetsc.create_matrix(self.J_form)
        self.P = None if self.P_form is None else fpetsc.create_matrix(self.P_form)
        self.b = fpetsc.create_vector(self.F_form)
        self.snes = solvers.nonlinear_solver(self.problem.comm,
                                             solvers.prefix("fibre", "snes"), self.options)
        self.snes.setFunction(self._F, self.b)
        if self.P is None:
            self.snes.setJacobian(self._J, self.A)
        else:
            self.snes.setJacobian(self._J, self.A, self.P)
            is_u, is_p, order = velocity_index_sets(self.problem)
            if self.velocity_pc == "gamg":
                is_u.compose("nearnullspace", rigid_near_nullspace(self.problem, order))
            pc = self.snes.getKSP().getPC()
            pc.setType("fieldsplit")
            pc.setFieldSplitIS(("u", is_u), ("p", is_p))
            self._index_sets = (is_u, is_p)

    def _F(self, snes, x, b):
        from dolfinx.fem import petsc as fpetsc

        self._load(x)
        with b.localForm() as local:
            local.set(0.0)
        fpetsc.assemble_vector(b, self.F_form)
        fpetsc.apply_lifting(b, [self.J_form], [self.problem.bcs], [x], -1.0)
        b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        fpetsc.set_bc(b, self.problem.bcs, x, -1.0)

    def _load(self, x):
        """Make the coefficient w equal to the SNES iterate x (the line search uses copies)."""
        x.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
        wvec = compat.petsc_vector(self.problem.w)
        if x.handle != wvec.handle:
            x.copy(wvec)
        self.problem.w.x.scatter_forward()

    def _J(self, snes, x, A, P):
        from dolfinx.fem import petsc as fpetsc

        self._load(x)
        A.zeroEntries()
        fpetsc.assemble_matrix(A, self.J_form, self.problem.bcs)
        A.assemble()
        if self.P_form is not None and P is not None and P.handle != A.handle:
            P.zeroEntries()
            fpetsc.assemble_matrix(P, self.P_form, self.problem.bcs)
            P.assemble()

    def _refactorise(self):
        """Rebuild the LU at the next Jacobian, then freeze it again (lag −2)."""
        key = f"{self.snes.getOptionsPrefix()}snes_lag_preconditioner"
        database = PETSc.Options()
        database[key] = -2  # petsc4py 3.18 has no SNES.setLagPreconditioner
        try:
            self.snes.setFromOptions()
        finally:
            del database[key]
        self._fresh = True

    def _newton(self, x):
        """One SNES solve from x; with a frozen LU, refactorise once and retry on failure."""
        pr = self.problem
        start = pr.w.x.array.copy() if self.frozen else None
        fresh, self._fresh = self._fresh, False
        try:
            solvers.solve_nonlinear(self.snes, x)
        except solvers.SolverError:
            if not self.frozen or fresh:
                raise  # the LU was already that of this solve's first Jacobian
            self.snes_iterations += self.snes.getIterationNumber()
            pr.w.x.array[:] = start
            self._refactorise()
            self.refactorisations += 1
            solvers.solve_nonlinear(self.snes, x)
        self.snes_iterations += self.snes.getIterationNumber()

    def _snes_solve(self, guess):
        """SNES at the current BCs from ``guess``; continuation in n if a direct start fails."""
        pr = self.problem
        x = compat.petsc_vector(pr.w)
        target = self.law
        start = guess.x.array.copy()
        try:
            pr.w.x.array[:] = start
            self._newton(x)
            pr.w.x.scatter_forward()
            return
        except solvers.SolverError as first:
            if target.power_index >= 1.0:
                raise
            failure = first
        self.continuations += 1
        pr.w.x.array[:] = start
        n_done, step = 1.0, self.continuation_step
        try:
            while n_done > target.power_index:
                n_next = max(n_done - step, target.power_index)
                law = target if n_next == target.power_index else \
                    target.with_power_index(float(n_next))
                self._set_law(law)
                saved = pr.w.x.array.copy()
                try:
                    self._newton(x)
                except solvers.SolverError:
                    pr.w.x.array[:] = saved
                    step *= 0.5
                    if step < self.continuation_step / 64:
                        raise
                    continue
                n_done = n_next
        except solvers.SolverError as err:
            self._set_law(target)
            raise solvers.SolverError(f"{failure}; continuation in n (steps down to "
                                      f"{step:.3g}) failed at n = {n_done - step:.3g}: "
                                      f"{err}") from None
        pr.w.x.scatter_forward()

    def _torque(self):
        from dolfinx.fem import petsc as fpetsc

        r = fpetsc.assemble_vector(self.F_form)
        r.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        out = np.array([-r.dot(compat.petsc_vector(self.sup.xi[k])) for k in self.rot])
        r.destroy()
        return out

    def recovered_pressure(self, w):
        """Recovered surface pressure of a solution ``w`` of this law (far-field mean 0).

        Args:
            w: a converged solution Function of this law.

        Returns:
            (n_local,) values at the owned nodes ``superposition.surface.x``
            (:class:`SurfaceTraction`).
        """
        from dolfinx.fem import petsc as fpetsc

        pr = self.problem
        pr.w.x.array[:] = w.x.array
        r = fpetsc.assemble_vector(self.F_form)
        r.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        p = self.sup.surface.pressure(r)
        r.destroy()
        return p - pr.gauge(w)

    def _torque_jacobian(self):
        """dQ_k/dω_j from tangent solves with the SNES's factorisation (spec §5 (c))."""
        from dolfinx.fem import petsc as fpetsc

        pr = self.problem
        ksp = self.snes.getKSP()
        if self.snes.getIterationNumber() == 0:
            # the SNES took no step (converged at its start): no factorisation of this law's
            # Jacobian may exist yet; assemble it at the solution, the KSP factorises on solve
            P = self.A if self.P is None else self.P
            self._J(self.snes, compat.petsc_vector(pr.w), self.A, P)
            ksp.setOperators(self.A, P)
        self.u_far_t.x.array[:] = 0.0
        J = np.zeros((len(self.rot), len(self.rot)))
        for col, j in enumerate(self.rot):
            self.u_part_t.interpolate(rigid_modes(pr.dim)[j])
            self.u_part_t.x.scatter_forward()
            b = pr.rhs(self.bcs_t, self.J_form)
            solvers.solve(ksp, b, compat.petsc_vector(self.dw))
            self.dw.x.scatter_forward()
            self.tangents[col].x.array[:] = self.dw.x.array  # ∂w/∂ω_j (predictor)
            r = fpetsc.assemble_vector(self.Jdw_form)
            r.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
            J[:, col] = [-r.dot(compat.petsc_vector(self.sup.xi[k])) for k in self.rot]
            r.destroy()
            b.destroy()
        return J

    def solve(self, L_loc, omega0, guess=None):
        """Torque-free angular velocity in the far field L_loc (outer Newton, spec §5 (c)).

        Args:
            L_loc: trace-free local gradient (d, d), non-dimensional.
            omega0: initial angular velocity (2D: (1,), 3D: (3,)).
            guess: initial mixed Function (warm start); default the Newtonian superposition.

        Returns:
            ``(omega, w, outer_iterations)``; w is a copy of the converged solution.

        Raises:
            SolverError: SNES failure (after continuation) or outer Newton not converged.
        """
        pr = self.problem
        omega = np.array(omega0, dtype=float).reshape(len(self.rot))
        pr.set_far_field(L_loc)
        if guess is None:
            guess = self.sup.solution(L_loc)
        history = []
        for it in range(1, self.max_outer + 1):
            velocity = np.zeros(self.sup.n_rigid)
            velocity[self.rot] = omega
            pr.set_rigid(velocity)
            self._snes_solve(guess)
            guess = pr.w
            torque = self._torque()
            history.append(float(np.linalg.norm(torque)))
            if history[-1] <= self.torque_tolerance:
                return omega, pr.w.copy(), it
            delta = -np.linalg.solve(self._torque_jacobian(), torque)
            omega = omega + delta
            # first-order predictor w + Σ ∂w/∂ω_j Δω_j: the next SNES starts almost converged
            guess = pr.w.copy()
            for d, tangent in zip(delta, self.tangents, strict=True):
                guess.x.array[:] += d * tangent.x.array
        raise solvers.SolverError(f"outer Newton on the particle rotation did not converge in "
                                  f"{self.max_outer} iterations: |Q| = {history} (tolerance "
                                  f"{self.torque_tolerance:.3g})")
