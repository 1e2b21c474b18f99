# SPDX-License-Identifier: MIT
"""Taylor–Hood Stokes flow of a generalised-Newtonian melt in a planar domain (spec 07 §1.1, §1.6).

Equations (5.86)–(5.89): div u = 0, div σ = 0, σ = 2 μ(γ̇) D − p I, γ̇ = sqrt(2 D:D); weak form
(spec 07 §1.6)

    F(u, p; v, q) = ∫ 2 μ(γ̇) D(u):D(v) dx − ∫ p div v dx − ∫ q div u dx = 0,

with Dirichlet data on the tagged boundaries and the natural condition σ·n = 0 elsewhere (the
free surface Γ3 is traction-free, spec §1.3). P2/P1 (Taylor–Hood) on first-order triangles.

Units and scaling: lengths in mm, velocities in mm/s, so rates are in 1/s and, with μ in Pa·s,
stresses in Pa. The forms are divided by a reference viscosity μ_ref (the law at a typical
rate) so that the saddle-point matrix is O(1); the unknown is p/μ_ref.

Choices the spec leaves open:

* Newtonian: one assembly and LU (``fenicsvoid_deposition_stokes_``). GNF: PETSc SNES newtonls +
  bt with the UFL Jacobian (``fenicsvoid_deposition_snes_``), initial guess the Newtonian
  solution; if a direct start fails, continuation in the power index n from 1 in steps of 0.2
  (halved on failure, down to 0.2/32). For the power law the continuation keeps μ at the matching
  rate γ̇_m fixed, ``m_n = μ(γ̇_m) γ̇_m^(1−n)`` (spec §1.6: m_n = 817·100^(1−n)).
* The developed inflow profile of the active law (spec §1.3): closed forms for Newtonian (V1)
  and the power law (V2, regularisation ignored: its effect is below 1e-3, spec §7); for
  Carreau and Cross the planar Poiseuille profile is integrated numerically (γ̇(s) from
  μ(γ̇)γ̇ = G|s| as a cubic spline, integrated exactly; :func:`developed_profile`).
* Navier slip (:class:`NavierSlip`): v·n = 0 by a Dirichlet condition, the tangential
  friction ``∫ β (u − U_w)_t·v_t ds`` in the weak form (spec 07 §1.4 contact-point patch).
* SNES tolerances: ``snes_rtol`` is relative to the initial residual of the first (cold)
  solve; every later solve of the same flow (warm free-surface iterations, continuation steps)
  stops at that absolute level, ``max(snes_atol, rtol·‖F₀,cold‖)``, instead of at rtol times
  its own, already small, initial residual (that chased round-off and failed the line search).
  ``snes_iterations`` counts every Newton iteration, failed attempts included.
* Quadrature degree 4 for every form (P2 velocity: exact for the Newtonian form).
* The power law's m, n and γ̇_ε enter the forms as ``fem.Constant`` s, so the continuation
  compiles one form; the other laws are compiled per continuation step.
"""

import dataclasses
import time

from mpi4py import MPI
from petsc4py import PETSc

import numpy as np

from fenicsvoid import compat, solvers

__all__ = ["DirichletData", "NavierSlip", "StokesFlow", "developed_profile",
           "power_law_poiseuille"]


def power_law_poiseuille(s, mean, half_width, n):
    """Planar Poiseuille velocity of a power-law fluid (spec 07 §7 V2).

    ``u/U = ((2n+1)/(n+1)) [1 − (|s|/h)^((n+1)/n)]`` (n = 1: the Newtonian 1.5 U (1 − (s/h)²)).

    Args:
        s: distance from the centreline (any shape), same unit as h.
        mean: mean velocity U.
        half_width: h = W/2.
        n: power index.

    Returns:
        u (shape of s).
    """
    s = np.abs(np.asarray(s, dtype=float)) / half_width
    return mean * (2 * n + 1) / (n + 1) * (1.0 - np.clip(s, 0.0, 1.0) ** ((n + 1) / n))


def power_law_pressure_gradient(mean, half_width, n, consistency):
    """Pressure gradient ``|dp/dx|`` = m ((2n+1) U/n)^n / h^(n+1) of power-law Poiseuille (V2)."""
    return consistency * ((2 * n + 1) * mean / n) ** n / half_width ** (n + 1)


def _developed_shear_rate(law, mean, half_width, samples):
    """G and the antiderivative A of γ̇(s) for a general viscosity law (V1/V2 generalised).

    The wall-stress balance ``μ(γ̇) γ̇ = G |s|`` is solved for γ̇(s) on ``samples`` points, γ̇ is
    a cubic spline integrated exactly (u(s) = A(h) − A(s), A' = γ̇, A(0) = 0; fourth order in the
    sample spacing: a trapezoidal rule left the flux 2e-6 low) and the pressure gradient G is
    found by bisection on the mean velocity.
    """
    from scipy import interpolate, optimize

    sg = np.linspace(0.0, half_width, samples)

    def rate(stress):
        # μ(γ̇) γ̇ is increasing for the laws here (n > 0)
        if stress == 0.0:
            return 0.0
        hi = stress / float(law.viscosity(1e-12)) * 10 + 1.0
        while float(law.viscosity(hi)) * hi < stress:
            hi *= 10
        return optimize.brentq(lambda g: float(law.viscosity(g)) * g - stress, 0.0, hi,
                               xtol=1e-14 * hi)

    def antiderivative(G):
        return interpolate.CubicSpline(sg, [rate(G * s) for s in sg]).antiderivative()

    def mean_of(G):
        A = antiderivative(G)
        return float(A(half_width) - A.integrate(0.0, half_width) / half_width)

    G0 = 3.0 * float(law.viscosity(mean / half_width)) * mean / half_width ** 2
    lo, hi = G0, G0
    while mean_of(lo) > mean:
        lo /= 2
    while mean_of(hi) < mean:
        hi *= 2
    G = optimize.brentq(lambda G: mean_of(G) - mean, lo, hi, rtol=1e-12)
    return G, antiderivative(G)


def developed_pressure_gradient(law, mean, half_width, samples=401):
    """Pressure gradient ``|dp/dx|`` of fully developed planar Poiseuille flow with mean ``mean``.

    Newtonian 3μU/h², power law :func:`power_law_pressure_gradient` (V1, V2); any other law
    from the wall-stress balance of :func:`developed_profile` (the same G that profile uses).

    Args:
        law: a :class:`fenicsvoid.rheology.ViscosityModel` (μ in Pa·s, rates in 1/s).
        mean: mean velocity (mm/s).
        half_width: h (mm).
        samples: points of the numerical profile (general laws).

    Returns:
        ``|dp/dx|`` in Pa per length unit of ``half_width``.
    """
    from fenicsvoid import rheology

    if isinstance(law, rheology.Newtonian):
        return 3.0 * float(law.viscosity(1.0)) * mean / half_width ** 2
    if isinstance(law, rheology.PowerLaw):
        return power_law_pressure_gradient(mean, half_width, law.power_index, law.consistency)
    return _developed_shear_rate(law, mean, half_width, samples)[0]


def developed_profile(law, mean, half_width, samples=401):
    """Fully developed planar Poiseuille profile u(s) of a viscosity law, with mean ``mean``.

    Newtonian and power law in closed form (V1, V2); otherwise the wall-stress balance
    ``μ(γ̇) γ̇ = G |s|`` is solved for γ̇(s) and integrated from the wall, G found by bisection on
    the mean velocity (:func:`_developed_shear_rate`).

    Args:
        law: a :class:`fenicsvoid.rheology.ViscosityModel` (μ in Pa·s, rates in 1/s).
        mean: mean velocity (mm/s).
        half_width: h (mm).
        samples: points of the numerical profile.

    Returns:
        A function s ↦ u(s) (numpy, ``|s| ≤ h``).
    """
    from fenicsvoid import rheology

    if isinstance(law, rheology.Newtonian):
        return lambda s: power_law_poiseuille(s, mean, half_width, 1.0)
    if isinstance(law, rheology.PowerLaw):
        return lambda s: power_law_poiseuille(s, mean, half_width, law.power_index)
    _, A = _developed_shear_rate(law, mean, half_width, samples)
    top = float(A(half_width))
    return lambda s: top - A(np.clip(np.abs(np.asarray(s, dtype=float)), 0.0, half_width))


@dataclasses.dataclass(frozen=True)
class DirichletData:
    """A Dirichlet condition on the facets of one tag.

    Attributes:
        tag: facet tag.
        value: callable x (3, N) → (2, N) velocity (``component`` None) or (N,) component
            values, mm/s; or a constant tuple / float.
        component: None for the full velocity, 0 or 1 for one component.
        where: optional callable midpoints (3, k) → bool (k,) selecting facets of the tag.
    """

    tag: int
    value: object
    component: int | None = None
    where: object = None


@dataclasses.dataclass(frozen=True)
class NavierSlip:
    """A Navier-slip (Robin) condition on part of a wall.

    Impermeable, tangential traction ``t·σn = −β (u − U_w)·t`` (β = 0: free slip).

    The normal component must be set to the wall's (0 here) by a :class:`DirichletData` on the
    same facets; this adds the tangential friction term ``∫ β (u − U_w)_t · v_t ds`` to the
    weak form.

    Attributes:
        tag: facet tag.
        friction: β, Pa·s/mm (stress per slip velocity, mm/s).
        wall_velocity: U_w, mm/s (tuple).
        where: optional callable midpoints (3, k) → bool (k,) selecting facets of the tag.
    """

    tag: int
    friction: float
    wall_velocity: tuple = (0.0, 0.0)
    where: object = None


@dataclasses.dataclass(frozen=True)
class _Scaled:
    """μ(s)/μ_ref for the forms (UFL or numpy)."""

    law: object
    reference: float

    def of_rate_squared(self, s):
        return self.law.of_rate_squared(s) / self.reference


def _continuation_law(law, n, match_rate):
    """The law at power index n on the continuation path (module docstring)."""
    from fenicsvoid import rheology

    if isinstance(law, rheology.PowerLaw):
        mu_m = float(law.viscosity(match_rate))
        return dataclasses.replace(law, power_index=n,
                                   consistency=mu_m * match_rate ** (1.0 - n))
    return dataclasses.replace(law, power_index=n)


class StokesFlow:
    """Spaces, boundary conditions and solvers of one planar Stokes problem (collective).

    Args:
        fmesh: :class:`fenicsvoid.deposition.geometry.FlowMesh` (mm).
        law: :class:`fenicsvoid.rheology.ViscosityModel` (Pa·s).
        dirichlet: list of :class:`DirichletData`.
        rate_scale: a typical rate (1/s): μ_ref = μ(rate_scale), and the matching rate of the
            continuation.
        quadrature_degree: of every form.
        options, snes_options: PETSc options of the linear and nonlinear solvers.
        continuation_step: step in n of the continuation.
        pressure_pin: a mesh vertex (2,) where p = 0, for problems whose boundary data fix
            every normal velocity (no traction-free part sets the gauge); None otherwise.
        slip: list of :class:`NavierSlip` (the facets are selected once: the mesh moves, its
            topology does not).
    """

    def __init__(self, fmesh, law, dirichlet, *, rate_scale=1.0, quadrature_degree=4,
                 options=None, snes_options=None, continuation_step=0.2, pressure_pin=None,
                 slip=()):
        import ufl
        from dolfinx import fem

        self.fmesh, self.mesh = fmesh, fmesh.mesh
        self.comm = self.mesh.comm
        self.law, self.rate_scale = law, float(rate_scale)
        self.mu_ref = float(law.viscosity(self.rate_scale))
        self.options, self.snes_options = options, snes_options
        self.continuation_step = continuation_step
        self.W = compat.taylor_hood_space(self.mesh)
        self.V, self.V_to_W = self.W.sub(0).collapse()
        self.Q, self.Q_to_W = self.W.sub(1).collapse()
        self.dx = ufl.Measure("dx", domain=self.mesh,
                              metadata={"quadrature_degree": quadrature_degree})
        self.ds = ufl.Measure("ds", domain=self.mesh, subdomain_data=fmesh.facet_tags)
        self.n = ufl.FacetNormal(self.mesh)
        self.w = fem.Function(self.W)
        self.dirichlet = list(dirichlet)
        self.pressure_pin = pressure_pin
        self._make_slip(list(slip))
        self._make_bcs()
        self.snes_iterations = 0
        self.continuations = 0
        self.solve_time = 0.0
        self._newton = None
        self._linear = None
        self._tolerances = None
        self._reference_residual = None

    # ------------------------------------------------------------------ set-up

    def _make_slip(self, slip):
        """Facet tags and constants of the Navier-slip parts (:class:`NavierSlip`)."""
        import ufl
        from dolfinx import fem
        from dolfinx import mesh as dmesh

        self.slip, self._slip_terms = slip, []
        if not slip:
            return
        ft = self.fmesh.facet_tags
        indices, values = [], []
        for k, s in enumerate(slip):
            facets = ft.indices[ft.values == s.tag]
            if s.where is not None and len(facets):
                mid = dmesh.compute_midpoints(self.mesh, 1, facets)
                facets = facets[np.asarray(s.where(mid.T), dtype=bool)]
            indices.append(facets)
            values.append(np.full(len(facets), k + 1, dtype=np.int32))
        indices, values = np.concatenate(indices), np.concatenate(values)
        order = np.argsort(indices)
        tags = dmesh.meshtags(self.mesh, 1, indices[order].astype(np.int32), values[order])
        self.ds_slip = ufl.Measure("ds", domain=self.mesh, subdomain_data=tags)
        for k, s in enumerate(slip):
            beta = fem.Constant(self.mesh, PETSc.ScalarType(s.friction / self.mu_ref))
            wall = fem.Constant(self.mesh, np.asarray(s.wall_velocity, dtype=PETSc.ScalarType))
            self._slip_terms.append((k + 1, beta, wall))

    def _slip_form(self, u, v, wall=True):
        """``Σ ∫ (β/μ_ref) (u − U_w)_t · v_t ds`` over the slip parts (UFL, or None)."""
        import ufl

        form = None
        n = self.n
        for k, beta, wall_u in self._slip_terms:
            w = u - wall_u if wall else u
            tw = w - ufl.dot(w, n) * n
            tv = v - ufl.dot(v, n) * n
            term = beta * ufl.inner(tw, tv) * self.ds_slip(k)
            form = term if form is None else form + term
        return form

    def _make_bcs(self):
        from dolfinx import fem

        ft = self.fmesh.facet_tags
        self.bcs, self._bc_functions = [], []
        for d in self.dirichlet:
            facets = ft.indices[ft.values == d.tag]
            if d.where is not None and len(facets):
                from dolfinx import mesh as dmesh

                mid = dmesh.compute_midpoints(self.mesh, 1, facets)
                facets = facets[np.asarray(d.where(mid.T), dtype=bool)]
            if d.component is None:
                sub, space = self.W.sub(0), self.V
            else:
                sub = self.W.sub(0).sub(d.component)
                space = sub.collapse()[0]
            func = fem.Function(space)
            dofs = fem.locate_dofs_topological((sub, space), 1, facets)
            self.bcs.append(fem.dirichletbc(func, dofs, sub))
            self._bc_functions.append((func, d))
        if self.pressure_pin is not None:
            pin = np.asarray(self.pressure_pin, dtype=float)
            tol = 1e-9 * max(1.0, float(np.abs(pin).max()))
            dofs = fem.locate_dofs_geometrical(
                (self.W.sub(1), self.Q),
                lambda x: np.hypot(x[0] - pin[0], x[1] - pin[1]) < tol)
            if self.comm.allreduce(len(dofs[1]), op=MPI.SUM) == 0:
                raise RuntimeError(f"pressure pin: no pressure dof at {pin.tolist()}")
            self.bcs.append(fem.dirichletbc(fem.Function(self.Q), dofs, self.W.sub(1)))
        self.update_bcs()

    def update_bcs(self):
        """Re-interpolate the Dirichlet data (after the mesh moved)."""
        for func, d in self._bc_functions:
            value = d.value
            if callable(value):
                func.interpolate(value)
            elif d.component is None:
                const = np.asarray(value, dtype=float)
                func.interpolate(lambda x, c=const: np.outer(c, np.ones(x.shape[1])))
            else:
                func.interpolate(lambda x, c=float(value): np.full(x.shape[1], c))
            func.x.scatter_forward()

    def _power_law_constants(self, law):
        """Constants (m/μ_ref, n, γ̇_ε²) of a power law: one compiled form for every n."""
        from dolfinx import fem

        if getattr(self, "_pl", None) is None:
            self._pl = tuple(fem.Constant(self.mesh, PETSc.ScalarType(1.0)) for _ in range(3))
        m, n, e2 = self._pl
        m.value = law.consistency / self.mu_ref
        n.value = law.power_index
        e2.value = law.regularisation_rate ** 2
        return self._pl

    def _forms(self, law):
        import ufl

        from fenicsvoid import rheology

        u, p = ufl.split(self.w)
        v, q = ufl.TestFunctions(self.W)
        if isinstance(law, rheology.PowerLaw):
            # (5.110) regularised, with the parameters as Constants (continuation in n
            # without recompiling): μ/μ_ref = (m/μ_ref) (γ̇² + γ̇_ε²)^((n−1)/2)
            m, n, e2 = self._power_law_constants(law)
            mu = m * (rheology.scalar_rate_squared(u) + e2) ** (0.5 * (n - 1.0))
        else:
            mu = rheology.ufl_viscosity(_Scaled(law, self.mu_ref), u)
        F = (2.0 * mu * ufl.inner(ufl.sym(ufl.grad(u)), ufl.sym(ufl.grad(v))) * self.dx
             - p * ufl.div(v) * self.dx - q * ufl.div(u) * self.dx)
        if self._slip_terms:
            F = F + self._slip_form(u, v)
        J = ufl.derivative(F, self.w, ufl.TrialFunction(self.W))
        return F, J

    # ------------------------------------------------------------------ helpers

    @property
    def dofs(self):
        """Global number of velocity + pressure degrees of freedom."""
        imap = self.W.dofmap.index_map
        return int(imap.size_global * self.W.dofmap.index_map_bs)

    def integrate(self, expr):
        """``comm.allreduce`` of an assembled scalar form (STYLE §8)."""
        from dolfinx import fem

        return float(self.comm.allreduce(fem.assemble_scalar(fem.form(expr)), op=MPI.SUM))

    def velocity(self):
        """The velocity part of the solution (UFL), mm/s."""
        import ufl

        return ufl.split(self.w)[0]

    def pressure(self):
        """The pressure part of the solution (UFL), Pa."""
        import ufl

        return self.mu_ref * ufl.split(self.w)[1]

    def boundary_flux(self, tag):
        """Outward flux ∫ u·n ds over the facets of ``tag``, mm²/s (per unit depth)."""
        import ufl

        return self.integrate(ufl.dot(self.velocity(), self.n) * self.ds(tag))

    def split(self):
        """Collapsed (u, p) Functions; p in Pa."""
        u = self.w.sub(0).collapse()
        p = self.w.sub(1).collapse()
        p.x.array[:] *= self.mu_ref
        return u, p

    # ------------------------------------------------------------------ solves

    def solve_newtonian(self, viscosity=None):
        """Linear Stokes solve with a constant viscosity (default μ_ref): the GNF start."""
        import ufl
        from dolfinx import fem
        from dolfinx.fem import petsc as fpetsc

        start = time.perf_counter()
        mu = 1.0 if viscosity is None else viscosity / self.mu_ref
        if self._linear is None or self._linear[0] != mu:
            u, p = ufl.TrialFunctions(self.W)
            v, q = ufl.TestFunctions(self.W)
            a = (2.0 * mu * ufl.inner(ufl.sym(ufl.grad(u)), ufl.sym(ufl.grad(v))) * self.dx
                 - p * ufl.div(v) * self.dx - q * ufl.div(u) * self.dx)
            zero = fem.Constant(self.mesh, np.zeros(2, dtype=PETSc.ScalarType))
            L = ufl.inner(zero, v) * self.dx
            if self._slip_terms:
                a = a + self._slip_form(u, v, wall=False)
                L = L - self._slip_form(ufl.as_vector([0.0, 0.0]), v)
            self._linear = (mu, fem.form(a), fem.form(L))
        _, a_form, L_form = self._linear
        A = fpetsc.assemble_matrix(a_form, bcs=self.bcs)
        A.assemble()
        b = fpetsc.assemble_vector(L_form)
        fpetsc.apply_lifting(b, [a_form], [self.bcs])
        b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        fpetsc.set_bc(b, self.bcs)
        ksp = solvers.linear_solver(A, self.comm, solvers.prefix("deposition", "stokes"),
                                    self.options)
        try:
            solvers.solve(ksp, b, compat.petsc_vector(self.w))
        finally:
            ksp.destroy()
            A.destroy()
            b.destroy()
        self.w.x.scatter_forward()
        self.solve_time += self.comm.allreduce(time.perf_counter() - start, op=MPI.MAX)

    def solve(self, *, warm=False):
        """Solve with the flow's law: linear if Newtonian, else SNES (+ continuation).

        Args:
            warm: start the SNES from the current solution (e.g. the previous free-surface
                iterate) instead of the Newtonian solution.

        Raises:
            SolverError: the linear solve failed, or the SNES failed even with continuation.
        """
        if self.law.newtonian:
            self.solve_newtonian(float(self.law.viscosity(self.rate_scale)))
            return
        start = time.perf_counter()
        if not warm:
            self.solve_newtonian()
        guess = self.w.x.array.copy()
        try:
            self._snes(self.law)
        except solvers.SolverError as first:
            self.continuations += 1
            self.w.x.array[:] = guess
            self._continuation(first)
        self.solve_time += self.comm.allreduce(time.perf_counter() - start, op=MPI.MAX)

    def _continuation(self, failure):
        n_target = self.law.power_index
        n_done, step = 1.0, self.continuation_step
        while n_done > n_target:
            n_next = max(n_done - step, n_target)
            law = self.law if n_next == n_target else \
                _continuation_law(self.law, n_next, self.rate_scale)
            saved = self.w.x.array.copy()
            try:
                self._snes(law)
            except solvers.SolverError as err:
                self.w.x.array[:] = saved
                step *= 0.5
                if step < self.continuation_step / 32:
                    raise solvers.SolverError(
                        f"{failure}; continuation in n failed at n = {n_next:.4g} (step "
                        f"{2 * step:.3g}): {err}") from None

                continue
            n_done = n_next

    def _snes(self, law):
        from dolfinx import fem
        from dolfinx.fem import petsc as fpetsc

        from fenicsvoid import rheology

        if isinstance(law, rheology.PowerLaw):
            key = "power_law"
            self._power_law_constants(law)
        else:
            key = (law.power_index, getattr(law, "consistency", None))
        if self._newton is None or self._newton[0] != key:
            F, J = self._forms(law)
            F_form, J_form = fem.form(F), fem.form(J)
            if self._newton is not None:
                for obj in self._newton[3:]:
                    obj.destroy()
            A = fpetsc.create_matrix(J_form)
            b = fpetsc.create_vector(F_form)
            snes = solvers.nonlinear_solver(self.comm, solvers.prefix("deposition", "snes"),
                                            self.snes_options)
            self._newton = (key, F_form, J_form, snes, A, b)
        _, F_form, J_form, snes, A, b = self._newton
        w, bcs = self.w, self.bcs

        def load(x):
            x.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
            wvec = compat.petsc_vector(w)
            if x.handle != wvec.handle:
                x.copy(wvec)
            w.x.scatter_forward()

        def residual(snes, x, r):
            load(x)
            with r.localForm() as local:
                local.set(0.0)
            fpetsc.assemble_vector(r, F_form)
            fpetsc.apply_lifting(r, [J_form], [bcs], [x], -1.0)
            r.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
            fpetsc.set_bc(r, bcs, x, -1.0)

        def jacobian(snes, x, J, P):
            load(x)
            J.zeroEntries()
            fpetsc.assemble_matrix(J, J_form, bcs)
            J.assemble()

        snes.setFunction(residual, b)
        snes.setJacobian(jacobian, A)
        x = compat.petsc_vector(w)
        # Tolerances: the configured rtol is relative to the first (cold) solve's initial
        # residual; later solves from a nearby state (warm FS1 iterations, continuation steps)
        # stop at the same absolute level instead of chasing rtol·(their small initial
        # residual) into round-off, which failed the line search and fell back to the
        # continuation (module docstring).
        if self._tolerances is None:
            self._tolerances = snes.getTolerances()[:2]
        rtol, atol = self._tolerances
        if self._reference_residual is not None:
            snes.setTolerances(rtol=rtol, atol=max(atol, rtol * self._reference_residual))
        snes.setConvergenceHistory()
        try:
            solvers.solve_nonlinear(snes, x)
        finally:
            self.snes_iterations += snes.getIterationNumber()
            history = snes.getConvergenceHistory()[0]
            if self._reference_residual is None and len(history):
                self._reference_residual = float(history[0])
        w.x.scatter_forward()

    def destroy(self):
        """Free the PETSc objects of the nonlinear solver."""
        if self._newton is not None:
            for obj in self._newton[3:]:
                obj.destroy()
            self._newton = None


def rate_scale(mean, width):
    """A typical wall shear rate 6 U/W (planar Newtonian Poiseuille), 1/s."""
    return 6.0 * mean / width


__all__ += ["developed_pressure_gradient", "power_law_pressure_gradient", "rate_scale"]
