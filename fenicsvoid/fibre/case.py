# SPDX-License-Identifier: MIT
"""Case tables of ``scene = "fibre"``.

The shared flow, particle, fluid, time and output tables and ``[solver]`` (dimension, domain,
mesh, PETSc options).

``[fluid]`` is a viscosity law of :data:`fenicsvoid.rheology.LAWS`
(:class:`fenicsvoid.case_tables.FibreFluidTable`; shear-thinning, 0 < n ≤ 1). Its keys keep the
registry's defaults (μ = 1 Pa s): the summary reports the normalised pressures
p̄ = (p − p0)/(μ_ref γ̇_c) beside the absolute ones.

Cross-table rules (:func:`check`):

* ``[solver] dimension`` agrees with ``[particle] shape`` (ellipse 2, spheroid 3) or is 0; a
  cylinder is 3D by default and its 2D section (a rectangle with rounded corners) with
  ``dimension = 2`` (:func:`dimension`);
* a cylinder's rounded edges are resolved: ``h_tip`` (the size on them; by default the
  dimension's default or r_κ/4, the smaller) is at most r_κ, and it has no tip error estimate
  (the tip-refinement ladder is the ellipsoids'); a 3D cylinder with filleted ends needs
  ``[solver] geometry_order = 1`` (:mod:`fenicsvoid.fibre.geometry`: gmsh's order-2 fillets);
* the flow is one the scene runs (:func:`fenicsvoid.fibre.flows.check_flow`: a rate of strain;
  for the 2D ellipse no component L_1j or L_i1 of the deviatoric L, the flow in the (X2, X3)
  plane), with the flow type and the offending components in the message;
* ``[particle] aspect_ratio ≥ 1``: the particle mesher builds prolate particles a ≥ b
  (:func:`fenicsvoid.fibre.geometry.particle_mesh`; 1.0, 1.01 and 200 mesh and run in 2D,
  r_e = 200 at 826k DOFs, 3.1 GB, 80 s for one step);
* the mesh sizes with the scene's defaults filled in (:data:`SOLVER_DEFAULTS`, the scene's
  ``DEFAULTS``) are those the mesher accepts (:class:`fenicsvoid.fibre.geometry.MeshSizes`:
  h_tip ≤ h_surface ≤ h_far ≤ h_outer), and none is larger than what it meshes: h_tip and
  h_surface at most the semi-major axis a = r_e (units of b; a larger cell turns the particle
  into a polygon of a few edges: h = 10 gave the 2D tip pressure 82 % off), h_far and h_outer
  at most the domain radius R = m·a (h = 300 > R = 240 gave 166 DOFs and a 99 % error);
  a small domain factor (R/a down to 1.00001 in 2D) meshes and runs, so only R/a > 1 is
  required;
* a step budget (:data:`MAX_STEPS`, :data:`MAX_STEPS_SHEAR_THINNING`) on the steps the run may
  take, ``ceil(t_end/dt)`` in units of 1/γ̇_c as the scene plans them (:func:`planned_steps`;
  with ``t_end = 0`` the automatic horizon of the scene, three times the longest of the
  simple-shear period 2π(r_e + 1/r_e)/γ̇_c and Jeffery's period and stall time for this flow
  and start).
"""

import dataclasses
import math

import numpy as np

from fenicsvoid import kinematics
from fenicsvoid.case_tables import (
    FibreFluidTable,
    FlowTable,
    OutputTable,
    ParticleTable,
    TimeTable,
    count_text,
)
from fenicsvoid.cases import CaseError, Invalid, field, library_error

__all__ = ["DEFAULT_STEP", "MAX_STEPS", "MAX_STEPS_SHEAR_THINNING", "SOLVER_DEFAULTS", "TABLES",
           "FibreSolverTable", "check", "dimension", "fillet", "planned_steps", "solver_option"]

SOLVER_DEFAULTS = {2: {"domain_factor": 40.0, "h_tip": 0.025, "h_surface": 0.1, "h_far": 3.0,
                       "growth": 0.2},
                   3: {"domain_factor": 10.0, "h_tip": 0.125, "h_surface": 1 / 3, "h_far": 0.0,
                       "growth": 0.3}}
"""``[solver]`` defaults per dimension (units of b; ``h_far = 0`` in 3D means a); the scene
builds its mesh from these (:func:`solver_option`)."""

DEFAULT_STEP = 0.1
"""The scene's step Δt γ̇_c when ``[time] dt = 0``."""

MAX_STEPS = 100_000
"""Steps a Newtonian run may take: each is four torque-free solves (RK4 stages), 0.9 ms in 2D
by superposition (1e5 steps: 1.5 min), far more in 3D."""

MAX_STEPS_SHEAR_THINNING = 10_000
"""Steps a shear-thinning run may take: each is four Newton solves (3.5 s at the 2D default
of 17k DOFs: 1e4 steps are ten hours) and keeps a copy of the solution (8 B per DOF: 1.4 GB
over 1e4 steps in 2D)."""


@dataclasses.dataclass(frozen=True)
class FibreSolverTable:
    """``[solver]`` of the fibre scene: dimension, domain, mesh (units of b), PETSc options.

    ``dimension = 0`` takes it from ``[particle] shape`` (ellipse 2, spheroid 3). A size or
    factor of 0 takes the scene's default for the dimension (:mod:`fenicsvoid.fibre.scene`).
    ``petsc`` and ``snes`` are tables of PETSc options (without prefix) for the linear Stokes
    solver (``fenicsvoid_fibre_stokes_``) and the nonlinear one (``fenicsvoid_fibre_snes_``).
    ``linear`` selects the Newtonian unit-solution solver: ``"lu"`` (default) or ``"iterative"``
    (MINRES + block AMG/pressure-mass preconditioner; ``"iterative-gamg"``, ``"iterative-hypre"``),
    and the shear-thinning Jacobian solves with it (MINRES with the preconditioner weighted by
    the current viscosity, no factorisation).
    ``tip_error_estimate`` adds the tip-refinement error estimate of the surface minimum
    (:mod:`fenicsvoid.fibre.convergence`: two tip-refined solves at the instant of the minimum,
    the reported minimum extrapolated with its estimated error). Left out (null), it is on in
    2D and off in 3D. Measured in 2D on 2 ranks: the bundled Newtonian period
    (``fibre_ellipse_2d``) 6.5 s run + 4.8 s estimate (rungs 30k, 43k, 111k DOFs); the bundled
    n = 0.5 RK4 step 8.1 s + 8.5 s (17k, 30k, 104k DOFs); at the Table 5.2 state (R = 10a,
    n = 0.2) 107 s against 11–27 s for one cold torque-free solve, i.e. a fraction of any
    shear-thinning orbit (tens of such solves). In 3D the rungs are tip-refined 3D meshes
    (several times the run's DOFs each): set ``true`` to pay for it.

    ``orbit`` chooses how the orientation is advanced: ``"rk4"`` (default; four solves per
    step, any flow and start) or ``"planar"`` (:mod:`fenicsvoid.fibre.planar`: the rate at
    ``planar_nodes`` angles of the flow–gradient plane, doubled while the interpolant's
    estimated relative error exceeds ``planar_tolerance``, up to ``planar_max_nodes``; a half
    period or the run to the stall from 16–64 solves). ``"planar"`` needs an axis that starts
    in the (X2, X3) plane and a flow that does not couple X1 to it (SS, SUA, PST, SBA, STA,
    every 2D flow); ``[time]`` then sets only ``stall_tolerance``.
    """

    dimension: int = 0
    domain_factor: float = field(0.0, unit="a")
    h_tip: float = field(0.0, unit="b")
    h_surface: float = field(0.0, unit="b")
    h_far: float = field(0.0, unit="b")
    h_outer: float = field(0.0, unit="b")
    growth: float = field(0.0, unit="-")
    geometry_order: int = 2
    quadrature_degree: int = 4
    torque_tolerance: float = field(1e-8, unit="-")
    continuation_step: float = field(0.2, unit="-")
    petsc: tuple = field((), kind="options")
    snes: tuple = field((), kind="options")
    linear: str = "lu"
    tip_error_estimate: bool = field(None, kind=bool)
    orbit: str = "rk4"
    planar_nodes: int = field(16, unit="-")
    planar_tolerance: float = field(1e-4, unit="-")
    planar_max_nodes: int = field(128, unit="-")

    def __post_init__(self):
        if self.orbit not in ("rk4", "planar"):
            raise Invalid("orbit", "'rk4' or 'planar'", self.orbit)
        if self.planar_nodes < 4 or self.planar_nodes % 2:
            raise Invalid("planar_nodes", "an even number of angles ≥ 4", self.planar_nodes)
        if not (self.planar_max_nodes >= self.planar_nodes
                and self.planar_max_nodes % self.planar_nodes == 0
                and _power_of_two(self.planar_max_nodes // self.planar_nodes)):
            raise Invalid("planar_max_nodes", f"planar_nodes · 2^k (planar_nodes = "
                          f"{self.planar_nodes}: the refinements halve the spacing)",
                          self.planar_max_nodes)
        if not 0 < self.planar_tolerance < 1:
            raise Invalid("planar_tolerance", "a relative rate error in (0, 1)",
                          self.planar_tolerance)
        if self.linear not in ("lu", "iterative", "iterative-hypre", "iterative-gamg"):
            raise Invalid("linear", "'lu', 'iterative', 'iterative-hypre' or 'iterative-gamg'",
                          self.linear)
        if self.dimension not in (0, 2, 3):
            raise Invalid("dimension", "2, 3 or 0 (from [particle] shape)", self.dimension)
        for key in ("domain_factor", "h_tip", "h_surface", "h_far", "h_outer", "growth"):
            value = getattr(self, key)
            if not (value >= 0 and math.isfinite(value)):
                raise Invalid(key, "a non-negative number (0 = default)", value)
        if 0 < self.domain_factor <= 1:
            raise Invalid("domain_factor", "R/a > 1 (the particle must fit)", self.domain_factor)
        if self.geometry_order not in (1, 2):
            raise Invalid("geometry_order", "1 or 2", self.geometry_order)
        if not 1 <= self.quadrature_degree <= 12:
            raise Invalid("quadrature_degree", "an integer in [1, 12]", self.quadrature_degree)
        if not self.torque_tolerance > 0:
            raise Invalid("torque_tolerance", "a positive tolerance", self.torque_tolerance)
        if not 0 < self.continuation_step <= 1:
            raise Invalid("continuation_step", "a step in (0, 1]", self.continuation_step)


def _power_of_two(k):
    return k >= 1 and k & (k - 1) == 0


TABLES = {"flow": FlowTable, "particle": ParticleTable, "fluid": FibreFluidTable,
          "solver": FibreSolverTable, "time": TimeTable, "output": OutputTable}
"""Tables of the fibre scene; a table not listed is an error."""


def dimension(case):
    """2 or 3: the ellipse 2, the spheroid 3, the cylinder ``[solver] dimension`` (0: 3)."""
    shape = case.particle.shape
    if shape == "cylinder":
        return case.solver.dimension or 3
    return {"ellipse": 2, "spheroid": 3}[shape]


def fillet(case):
    """A cylinder's r_κ in units of b (semi_minor), else 0."""
    p = case.particle
    return p.fillet_radius / p.semi_minor if p.shape == "cylinder" else 0.0


def solver_option(case, key, dim):
    """A ``[solver]`` size or factor with the scene's default for ``dim`` (0 = default).

    A cylinder's default ``h_tip`` is the smaller of the dimension's default and r_κ/4.
    """
    value = getattr(case.solver, key)
    if value:
        return value
    value = SOLVER_DEFAULTS[dim][key]
    if key == "h_far" and value == 0.0:
        value = case.particle.aspect_ratio
    if key == "h_tip" and case.particle.shape == "cylinder":
        value = min(value, 0.25 * fillet(case))
    return value


def _check_flow(case, dim):
    """The flow rules of :func:`fenicsvoid.fibre.flows.check_flow` as a case error."""
    from fenicsvoid.fibre import flows

    try:
        return flows.check_flow(case.flow, dim)
    except ValueError as err:
        bad = library_error(err)
        key = bad.key if bad.key.startswith("[") else f"[flow] {bad.key}"
        raise CaseError(case.path, key, bad.expected, bad.found) from None


def _check_mesh(case, dim):
    """Mesh sizes the mesher accepts and that fit the particle and the domain."""
    r_e = case.particle.aspect_ratio
    m = solver_option(case, "domain_factor", dim)
    radius = m * r_e
    given = {k: bool(getattr(case.solver, k)) for k in ("h_tip", "h_surface", "h_far")}
    sizes = {k: solver_option(case, k, dim) for k in given}

    def show(k):
        return f"{k} = {sizes[k]:.6g}{'' if given[k] else ' (default)'}"

    order = ("h_tip", "h_surface", "h_far")
    for small, large in zip(order[:-1], order[1:], strict=True):
        if sizes[small] > sizes[large]:
            key = small if given[small] else large
            raise CaseError(case.path, f"[solver] {key}", "h_tip ≤ h_surface ≤ h_far (units of "
                            f"b; 0 = the {dim}D defaults)", ", ".join(show(k) for k in order))
    for key in ("h_tip", "h_surface"):
        if sizes[key] > r_e:
            raise CaseError(case.path, f"[solver] {key}", f"a size at most the semi-major axis "
                            f"a = r_e = {r_e:g} (units of b: a larger cell does not resolve the "
                            "particle)", show(key))
    outer = case.solver.h_outer
    for key, value in (("h_far", sizes["h_far"]), ("h_outer", outer)):
        if value > radius:
            raise CaseError(case.path, f"[solver] {key}", f"a size at most the domain radius "
                            f"R = domain_factor·r_e = {m:g}·{r_e:g} = {radius:g} (units of b)",
                            f"{key} = {value:g}")
    if outer and outer < sizes["h_far"]:
        raise CaseError(case.path, "[solver] h_outer", f"a size ≥ h_far = {sizes['h_far']:g} "
                        "(units of b; 0 = max(h_far, R/8))", f"h_outer = {outer:g}")
    from fenicsvoid.fibre import geometry

    try:
        geometry.MeshSizes(tip=sizes["h_tip"], surface=sizes["h_surface"], far=sizes["h_far"],
                           growth=solver_option(case, "growth", dim), outer=outer or None)
    except ValueError as err:
        bad = library_error(err)
        key = {"tip": "h_tip", "surface": "h_surface", "far": "h_far", "outer": "h_outer"}.get(
            bad.key, bad.key)
        raise CaseError(case.path, f"[solver] {key}", bad.expected, bad.found) from None


def _horizon(case, dim, L_dev):
    """The scene's automatic run length for ``t_end = 0``, in units of 1/γ̇_c (three times).

    The simple-shear period 2π(r_e + 1/r_e) and Jeffery's period and stall time for this flow
    and start (:func:`fenicsvoid.jeffery.orbits.orbit`, as the scene's reference, through
    :func:`fenicsvoid.jeffery.case.probe_orbit`), in 1/γ̇_c.
    """
    from fenicsvoid.jeffery.case import probe_orbit

    r_e, angles = case.particle.aspect_ratio, tuple(case.particle.angles_in(case.flow.frame))
    rate = float(kinematics.scalar_rate(case.flow.velocity_gradient))
    if dim == 3:
        ref = probe_orbit(case, L_dev, angles, planar=False)
    else:
        L3 = np.pad(kinematics.in_plane_gradient(L_dev), ((1, 0), (1, 0)))
        ref = probe_orbit(case, L3, (angles[0], -0.5 * math.pi, 0.0), planar=True)
    times = [t * rate for t in (ref.period, ref.stall_time) if t]
    return 3 * max([2 * math.pi * (r_e + 1 / r_e), *times])


def planned_steps(case, dim=None, L_dev=None):
    """Steps the fibre run plans (it may stop earlier at the period or the stall).

    Args:
        case: a fibre :class:`fenicsvoid.cases.Case`.
        dim: 2 or 3 (default from ``[particle] shape``).
        L_dev: the deviatoric L the scene runs (default :func:`fenicsvoid.fibre.flows.
            flow_gradients`).

    Returns:
        ``(steps, t_end, dt)``: the step count of ``fenicsvoid.fibre.motion.integrate``,
        ``ceil(t_end/dt − 1e-9)``, with the end time and step in s.
    """
    from fenicsvoid.fibre import flows

    dim = dim or dimension(case)
    if L_dev is None:
        L_dev = flows.flow_gradients(case.flow)[1]
    tm = case.time
    rate = float(kinematics.scalar_rate(case.flow.velocity_gradient))
    t_end_hat = tm.t_end * rate if tm.t_end else _horizon(case, dim, L_dev)
    if tm.n_steps:
        return tm.n_steps, t_end_hat / rate, t_end_hat / rate / tm.n_steps
    dt_hat = tm.dt * rate if tm.dt else DEFAULT_STEP
    ratio = t_end_hat / dt_hat
    steps = max(1, math.ceil(ratio - 1e-9)) if math.isfinite(ratio) else math.inf
    return steps, t_end_hat / rate, dt_hat / rate


def _check_steps(case, dim, L_dev):
    steps, t_end, dt = planned_steps(case, dim, L_dev)
    shear_thinning = not case.fluid.law(1.0).is_newtonian
    limit = MAX_STEPS_SHEAR_THINNING if shear_thinning else MAX_STEPS
    if steps <= limit:
        return
    tm = case.time
    span = (f"t_end = {t_end:.6g} s" if tm.t_end else
            f"the automatic t_end = {t_end:.6g} s (three times the longest of the shear period "
            "2π(r_e + 1/r_e)/γ̇_c and Jeffery's period and stall time)")
    if tm.n_steps:
        key, given = "[time] n_steps", f"n_steps = {tm.n_steps}"
    elif tm.dt:
        key = "[time] dt"
        given = f"dt = {tm.dt:.6g} s gives {count_text(steps)} steps over {span}"
    else:
        key, given = "[time] t_end", (f"{span} with the default dt = {DEFAULT_STEP:g}/γ̇_c = "
                                      f"{dt:.6g} s gives {count_text(steps)} steps")
    kind = "shear-thinning" if shear_thinning else "Newtonian"
    raise CaseError(case.path, key, f"at most {limit} steps for a {kind} fibre run (each step "
                    "is four FE solves)", given)


def check(case):
    """Cross-table rules of the fibre scene (module docstring).

    Raises:
        CaseError: ``[solver] dimension`` contradicts ``[particle] shape``, a flow the scene
            cannot run, an oblate particle, mesh sizes the mesher refuses or that exceed the
            particle or the domain, or more steps than the budget.
    """
    dim = dimension(case)
    if case.solver.dimension not in (0, dim):
        raise CaseError(case.path, "[solver] dimension", f"{dim} for [particle] shape = "
                        f"'{case.particle.shape}' (or 0)", case.solver.dimension)
    if case.particle.shape == "cylinder":
        h_tip, rho = solver_option(case, "h_tip", dim), fillet(case)
        if h_tip > rho * (1 + 1e-12):
            raise CaseError(case.path, "[solver] h_tip", f"at most the fillet radius r_κ/b = "
                            f"{rho:.6g} (units of b: the size on the rounded edges)",
                            f"h_tip = {h_tip:.6g}")
        if case.solver.tip_error_estimate:
            raise CaseError(case.path, "[solver] tip_error_estimate", "false or unset for a "
                            "cylinder (the tip-refinement ladder is the ellipsoids')", "true")
        if dim == 3 and rho < 1.0 - 1e-9 and case.solver.geometry_order == 2:
            raise CaseError(case.path, "[solver] geometry_order", "1 for a 3D cylinder with "
                            "filleted (not hemispherical) ends: gmsh's curved order-2 cells on "
                            "the fillets' torus patches are inconsistent (the divergence-theorem "
                            "volumes differ by 4 %; fenicsvoid.fibre.geometry)",
                            "geometry_order = 2 (the default)")
    _, L_dev = _check_flow(case, dim)
    if not case.particle.aspect_ratio >= 1:
        raise CaseError(case.path, "[particle] aspect_ratio", "r_e = a/b ≥ 1 (the fibre scene "
                        "meshes prolate particles; an oblate one runs as scene = 'jeffery')",
                        case.particle.aspect_ratio)
    _check_mesh(case, dim)
    if case.solver.orbit == "planar":
        _check_planar(case, dim, L_dev)
    else:
        _check_steps(case, dim, L_dev)


def _check_planar(case, dim, L_dev):
    """A planar orbit needs the axis in the (X2, X3) plane and a flow without X1 coupling."""
    from fenicsvoid import kinematics
    from fenicsvoid.fibre import planar

    if dim == 2:
        return
    phi, theta, psi = case.particle.angles_in(case.flow.frame)
    why = planar.planar_reason(L_dev, kinematics.rotation_matrix(phi, theta, psi), tol=1e-9)
    if why is not None:
        key = "[flow]" if "flow" in why else "[particle] orientation or direction"
        raise CaseError(case.path, "[solver] orbit", f"'rk4' here: 'planar' needs an in-plane "
                        f"orbit, and {why} ({key})", "'planar'")
