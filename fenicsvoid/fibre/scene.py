# SPDX-License-Identifier: MIT
"""The ``scene = "fibre"`` driver: FEA orbit of one rigid particle, Newtonian or shear-thinning.

One mesh in the particle frame (:mod:`fenicsvoid.fibre.geometry`), one Newtonian factorisation
and its unit solutions (:class:`fenicsvoid.fibre.stokes.Superposition`); the orientation is
advanced by RK4 (:mod:`fenicsvoid.fibre.motion`) with the torque-free angular velocity of the
superposition (Newtonian) or of the outer Newton on the nonlinear problem (GNF), warm-started
from the previous evaluation. Surface-pressure extremes are recorded at every step; Newtonian runs
are compared with Jeffery's solution (:mod:`fenicsvoid.jeffery`) at the same orientations.

Choices the spec leaves open:

* Internally lengths are in b, time in 1/γ̇_c and stress in μ_ref γ̇_c with
  ``μ_ref = μ(γ̇_c)`` (spec 05 §7.10); γ̇_c = sqrt(2Γ:Γ) of the case's L, named or custom, in
  both dimensions. TA and STA are not trace-free: their deviatoric part drives the FEA
  (∮u·n = tr(L)·Vol otherwise; spec 05 §1: TA is rest, STA is SS), their full Γ sets γ̇_c (as
  Table 5.3 and the Jeffery scene in 3D). A flow without rate of strain (a rigid rotation,
  Γ = 0) has no γ̇_c and is refused.
* 2D (ellipse): the mesh plane is the (X2, X3) plane of the flow (y1, y2) = (X2, X3), angle φ
  from X2 towards X3. Only planar flows (``L1j = Lj1 = 0`` in the deviatoric L) are accepted:
  SS, STA, TA and such custom L; SUA, UA, BA, PST and SBA have ε̇1 ≠ 0, a flow through the
  plane the 2D model cannot carry, and are refused rather than replaced by their in-plane
  deviator (:mod:`fenicsvoid.fibre.flows`, a ValueError naming the key, checked again here
  after the case check).
* Defaults (units of b; §8 sizes, checked by the benchmark): 2D ``domain_factor = 40`` (2D
  confinement decays only as (a/R)²: −7.7 % on φ̇(π/2) at R = 10a, −0.5 % at 40a), h_tip = 0.025,
  h_surface = 0.1, h_far = 3, growth 0.2; 3D ``domain_factor = 10`` (spec), h_tip = b/8,
  h_surface = b/3, h_far = a, growth 0.3.
* Shear-thinning SNES: plain Newton (one LU per step) in 2D, the frozen-LU Newton–Krylov
  variant (:data:`fenicsvoid.fibre.stokes.FROZEN_LU_OPTIONS`) in 3D, unless ``[solver.snes]``
  is given; with ``[solver] linear = "iterative"`` each Newton step is solved by MINRES with
  the viscosity-weighted block preconditioner (no factorisation: the 3D rungs whose LU does
  not fit in memory).
* Default step Δt = 0.1/γ̇_c; ``t_end = 0`` runs one full period (tumbling) or until the stall
  (``stall_tolerance`` on ``|φ̇|``), at most three times the longer of Jeffery's period or stall
  time for this flow and start and the simple-shear period 2π(r_e + 1/r_e)/γ̇_c (the rate of
  strain of SBA or STA is mostly extension, so their period is several of the latter).
* ``p_tip_*`` are over both tips (±a e1) and all steps; pressures are absolute
  (``p0 = [fluid] reference_pressure`` is the far-field mean, spec §5 gauge). The tip value is
  the cap fit of :mod:`fenicsvoid.fibre.tip` in 3D (``tip_pressure_method = "fit"``; the P1
  vertex value at a 3D pole is several per cent off on meshes that give the rate to 0.03 %),
  with the vertex values as ``p_tip_vertex_*``; ``p_surface_*`` are then the extremes with each
  tip cap's values replaced by its fit (the pole outlier otherwise sets the minimum). In 2D, or
  without a fit (a cap with too few vertices), all are the vertex values (``"vertex"``; in 3D
  a note says why).
* Jeffery differences (Newtonian runs): ``jeffery_rate_difference = max_t |ω − ω_J| /
  max_t |ω_J|`` with ω = φ̇ in 2D and the local angular velocity vector Ψ̇ in 3D (φ̇ alone can
  vanish all along: in BA p turns in θ only), and ``jeffery_tip_pressure_difference =
  max_t |p_tip − p_tip,J| / max_t |p_tip,J|`` (both signals cross zero, so they are normalised
  by their amplitude), with ω_J and p_tip,J evaluated at the FEA orientations;
  ``jeffery_period_difference`` is relative.
  Where Jeffery's amplitude is zero (TA: the deviatoric flow is at rest) they are normalised by
  γ̇_c and μ_ref γ̇_c instead, and a note says so.
* Tip error estimate (``[solver] tip_error_estimate``: on by default in 2D, off in 3D; its
  cost, 4–9 cold solves of the run's mesh, in :mod:`fenicsvoid.fibre.case`): at the instant of the
  surface minimum the torque-free problem is solved again on two tip-refined meshes
  (:mod:`fenicsvoid.fibre.convergence`) and the minimum extrapolated by Richardson with the
  observed order: ``p_min_extrapolated`` (and its error ``p_min_extrapolated_error``),
  ``tip_pressure_error`` (the estimated error of ``p_surface_min``), ``tip_convergence_order``,
  the rung values, tip sizes and DOFs, and the cost ``tip_estimate_time``. Off: these keys
  are null.
* Cylinders (``[particle] shape = "cylinder"``, ``fillet_radius`` r_κ; spec 05 §5 "Cylinder",
  L2544–2558): 3D, or with ``[solver] dimension = 2`` the rectangle of its section with rounded
  corners (:mod:`fenicsvoid.fibre.geometry`); ``aspect_ratio`` is r_c = length/diameter. The
  Jeffery comparisons use the spheroid (ellipse) of the cylinder's equivalent aspect ratio
  ``equivalent_aspect_ratio`` = sqrt(φ̇(0)/φ̇(π/2)) in simple shear from two superposition
  solves: by linearity in L a centrally symmetric body turns exactly as a Jeffery particle of
  some r_eq (Bretherton 1962), so the rate and period differences measure the orbit
  integration only; its tip pressure is not the cylinder's, so no tip difference is reported.
  ``p_tip_*`` are at the end-face centres (vertex values, no cap fit) and ``p_surface_*`` the
  extremes, which sit where an end meets its rounded edge (L2783–2787); no tip error estimate.
* Fields (``[output] fields = true``): velocity and pressure (interpolated to the geometry's
  degree) at the instant of the surface-pressure minimum and at the end, in ``fields.xdmf``;
  written (collectively) into ``scratch`` (the run's scratch folder beside the results folder,
  :mod:`fenicsvoid.scratch`; from Python without one, a private temporary folder removed with
  the result) and moved into the results folder by rank 0.
"""

import dataclasses
import math
import shutil
import time
from pathlib import Path

from mpi4py import MPI

import numpy as np

from fenicsvoid import kinematics, output, progress
from fenicsvoid import scratch as run_scratch
from fenicsvoid.fibre import case as fibre_case
from fenicsvoid.fibre import convergence, flows, geometry, motion, planar, stokes, tip
from fenicsvoid.jeffery import orbits, pressure

UNITS = {
    "period": "s", "half_period": "s", "stall_angle": "rad", "stall_time": "s",
    "p_tip_min": "Pa", "p_tip_max": "Pa", "p_surface_min": "Pa", "p_surface_max": "Pa",
    "p_tip_vertex_min": "Pa", "p_tip_vertex_max": "Pa", "tip_pressure_method": "",
    "pbar_tip_min": "", "pbar_tip_max": "", "pbar_surface_min": "", "pbar_surface_max": "",
    "t_p_surface_min": "s", "x_p_surface_min": "m", "dofs": "", "cells": "", "steps": "",
    "dimension": "", "domain_factor": "", "shear_rate_c": "1/s", "reference_viscosity": "Pa s",
    "factor_time": "s", "solve_time": "s", "orbit_time": "s", "model": "",
    "shape": "", "fillet_radius": "m", "equivalent_aspect_ratio": "",
    "jeffery_period": "s", "jeffery_period_difference": "", "jeffery_rate_difference": "",
    "jeffery_tip_pressure_difference": "", "jeffery_tip_pressure_vertex_difference": "",
    "snes_iterations": "", "continuations": "", "orbit": "", "planar_nodes": "",
    "planar_rate_error": "", "planar_converged": "", "planar_off_plane": "",
    "tip_error_estimate": "", "p_min_extrapolated": "Pa", "p_min_extrapolated_error": "Pa",
    "pbar_min_extrapolated": "", "tip_pressure_error": "Pa", "tip_pressure_relative_error": "",
    "tip_convergence_order": "", "tip_convergence_p_min": "Pa", "tip_convergence_h_tip": "m",
    "tip_convergence_dofs": "", "tip_estimate_time": "s",
}

HISTORY_UNITS = {
    "t": "s", "phi": "rad", "theta": "rad", "psi": "rad", "phi_rate": "rad/s",
    **{f"omega{k}": "rad/s" for k in (1, 2, 3)},
    **{f"jeffery_omega{k}": "rad/s" for k in (1, 2, 3)},
    "p_tip": "Pa", "p_tip_2": "Pa", "p_tip_vertex": "Pa", "p_tip_vertex_2": "Pa",
    "p_min": "Pa", "p_max": "Pa", "pbar_tip": "", "pbar_min": "", "pbar_max": "",
    **{f"x_min_{k}": "m" for k in (1, 2, 3)},
    "jeffery_phi_rate": "rad/s", "jeffery_p_tip": "Pa", "jeffery_pbar_tip": "",
}
"""Units of the ``history.csv`` columns: Euler angles and rates, the local angular velocity
Ψ̇ (3D), absolute pressures, ``pbar_* = (p − p0)/(μ_ref γ̇_c)`` (5.126, dimensionless) and the
surface minimum's point in the particle frame."""

@dataclasses.dataclass
class Setup:
    """Everything the run derives from the case (non-dimensional where noted)."""

    dim: int
    r_e: float
    b: float
    L: np.ndarray       # deviatoric (3D) or its (X2, X3) block (2D), 1/s
    rate: float         # γ̇_c, 1/s
    law: object         # ScaledLaw
    mu_ref: float       # Pa s
    p0: float           # Pa
    angles0: tuple
    shape: str = "ellipsoid"   # or "cylinder"
    fillet: float = 0.0        # r_κ/b of a cylinder
    r_jeffery: float = 0.0     # aspect ratio of the Jeffery particle compared with (r_e, or
    #                            the cylinder's equivalent aspect ratio, set by build)

    def __post_init__(self):
        if not self.r_jeffery:
            self.r_jeffery = self.r_e


def setup(case):
    """Derive the dimension, flow, scales and law of a fibre case.

    Raises:
        ValueError: a flow the scene cannot run
            (:func:`fenicsvoid.fibre.flows.check_flow`).
    """
    dim = fibre_case.dimension(case)
    L_full, L_dev = flows.check_flow(case.flow, dim)
    L = kinematics.in_plane_gradient(L_dev) if dim == 2 else L_dev
    rate = float(kinematics.scalar_rate(L_full))
    law = case.fluid.law(rate)
    scaled = stokes.ScaledLaw(law, rate)
    angles = tuple(case.particle.angles_in(case.flow.frame))
    shape = "cylinder" if case.particle.shape == "cylinder" else "ellipsoid"
    return Setup(dim, case.particle.aspect_ratio, case.particle.semi_minor, L, rate, scaled,
                 scaled.reference, case.fluid.reference_pressure, angles, shape,
                 fibre_case.fillet(case))


def equivalent_aspect_ratio(s, sup):
    """The aspect ratio of the Jeffery particle that turns like this one in simple shear.

    ``r_eq = sqrt(φ̇(0)/φ̇(π/2))`` (spec 05 §5 "Cylinder", cheap matching [DER]): Jeffery's
    ``φ̇ = (γ̇/2)(1 + κ cos 2φ)`` gives ``φ̇(0)/φ̇(π/2) = (1 + κ)/(1 − κ) = r_e²``; φ is the angle
    of the axis from the gradient direction in the flow–gradient plane. Two Newtonian
    superposition solves (microseconds).
    """
    L = kinematics.velocity_gradient("SS")
    if s.dim == 2:
        L2 = kinematics.in_plane_gradient(L)
        rates = [sup.velocity(kinematics.local_gradient(L2, orbits.planar_rotation(phi)))[2]
                 for phi in (0.0, 0.5 * math.pi)]
    else:
        rates = [np.linalg.norm(sup.velocity(kinematics.local_gradient(
            L, kinematics.rotation_matrix(phi, -0.5 * math.pi, 0.0)))[3:6])
            for phi in (0.0, 0.5 * math.pi)]
    return float(math.sqrt(abs(rates[0] / rates[1])))


def build(case, comm):
    """Mesh, problem and Newtonian superposition of a case (collective)."""
    s = setup(case)
    dim = s.dim
    m = fibre_case.solver_option(case, "domain_factor", dim)
    sizes = geometry.MeshSizes(tip=fibre_case.solver_option(case, "h_tip", dim),
                               surface=fibre_case.solver_option(case, "h_surface", dim),
                               far=fibre_case.solver_option(case, "h_far", dim),
                               growth=fibre_case.solver_option(case, "growth", dim),
                               outer=case.solver.h_outer or None)
    axes = (s.r_e, 1.0) if dim == 2 else (s.r_e, 1.0, 1.0)
    shape = "cylinder" if s.shape == "cylinder" else "spheroid"
    pm = geometry.particle_mesh(comm, axes, m * s.r_e, sizes, order=case.solver.geometry_order,
                                shape=shape, fillet=s.fillet)
    problem = stokes.StokesProblem(pm, quadrature_degree=case.solver.quadrature_degree)
    sup = stokes.Superposition(problem, options=dict(case.solver.petsc),
                               linear=case.solver.linear)
    if s.shape == "cylinder":
        s.r_jeffery = equivalent_aspect_ratio(s, sup)
    return s, m, problem, sup


def _local(s, state):
    """Non-dimensional local gradient at an orientation state (φ in 2D, Z in 3D)."""
    R = orbits.planar_rotation(state) if s.dim == 2 else state
    return kinematics.local_gradient(s.L, R) / s.rate


def _fitted(problem):
    """True if the tip values are the cap fit: 3D ellipsoids.

    The 3D pole vertex is the noisy value; a 2D tip vertex is not (bench_fibre 2d-d: +0.07 %
    against the fit's +0.25 %).
    """
    return problem.dim == 3 and problem.tip_fit is not None


def _record(problem, p_surface):
    vertex = problem.extremes(p_surface)
    ext = vertex["fit"] if _fitted(problem) else vertex
    return {"tips": ext["tips"], "tips_vertex": vertex["tips"],
            "min": ext["min"], "max": ext["max"], "x_min": ext["x_min"], "x_max": ext["x_max"]}


def _initial_state(s):
    phi, theta, psi = s.angles0
    if s.dim == 2:
        return float(phi)
    return kinematics.rotation_matrix(phi, theta, psi)


def _gather_field(problem, w):
    """Pressure (P1 dofs) and coordinates of the whole mesh, gathered on rank 0."""
    Q = problem.Q
    n = Q.dofmap.index_map.size_local
    x = Q.tabulate_dof_coordinates()[:n, :problem.dim]
    p = w.x.array[np.asarray(problem.Q_to_W)[:n]]
    xs = problem.comm.gather(x, root=0)
    ps = problem.comm.gather(p, root=0)
    if problem.comm.rank == 0:
        return np.vstack(xs), np.concatenate(ps)
    return None


def _gather_surface(problem, values):
    xs = problem.comm.gather(problem.surface_x, root=0)
    vs = problem.comm.gather(values, root=0)
    if problem.comm.rank == 0:
        return np.vstack(xs), np.concatenate(vs)
    return None


def _write_fields(problem, snapshots, directory):
    """Velocity and pressure at chosen instants in ``fields.xdmf`` (collective)."""
    from dolfinx import fem, io

    from fenicsvoid import compat

    mesh = problem.mesh
    order = mesh.geometry.cmap.degree if hasattr(mesh.geometry.cmap, "degree") else 1
    V = compat.function_space(mesh, order, shape=(problem.dim,))
    S = compat.function_space(mesh, order)
    u_out, p_out = fem.Function(V), fem.Function(S)
    u_out.name, p_out.name = "velocity", "pressure"
    with io.XDMFFile(problem.comm, str(Path(directory) / "fields.xdmf"), "w") as xdmf:
        xdmf.write_mesh(mesh)
        for t, w in snapshots:
            u, p = w.sub(0).collapse(), w.sub(1).collapse()
            u_out.interpolate(u)
            p_out.interpolate(p)
            xdmf.write_function(u_out, t)
            xdmf.write_function(p_out, t)


def run(case, comm, scratch=None):
    """Run a fibre case (collective over ``comm``; rank 0 writes).

    Args:
        case: validated :class:`fenicsvoid.cases.Case` with ``scene = "fibre"``.
        comm: MPI communicator.
        scratch: folder for the field files until the result's writer moves them (the same
            path on every rank; the CLI's scratch folder). None: a private temporary folder,
            removed when the result is.

    Returns:
        :class:`fenicsvoid.output.Result`.

    Raises:
        RuntimeError: a mesh or solver failure, on every rank.
    """
    with progress.stage("mesh and Stokes problem"):
        s, m, problem, sup = build(case, comm)
    progress.log.info("%dD fibre, %d dofs, %d cells", s.dim, problem.dofs,
                      problem.pmesh.n_cells)
    newtonian = s.law.newtonian
    gnf = None
    if not newtonian:
        # 3D with LU: one LU kept across Newton steps and RK4 stages
        # (stokes.FROZEN_LU_OPTIONS); [solver] linear = "iterative": MINRES on each Jacobian
        # with the viscosity-weighted block preconditioner (no factorisation)
        linear = case.solver.linear
        snes = dict(case.solver.snes) or (dict(stokes.FROZEN_LU_OPTIONS)
                                          if s.dim == 3 and linear == "lu" else {})
        gnf = stokes.NonlinearStokes(problem, sup, s.law, options=snes,
                                     torque_tolerance=case.solver.torque_tolerance
                                     * s.r_e ** s.dim,
                                     continuation_step=case.solver.continuation_step,
                                     linear=linear)
    rot = 2 if s.dim == 2 else slice(3, 6)
    warm = {"omega": None, "w": None}

    def rate(state):
        L_loc = _local(s, state)
        if newtonian:
            Y = sup.velocity(L_loc)
            return Y[rot], lambda: _record(problem, sup.surface_pressure(L_loc, Y))
        omega0 = warm["omega"] if warm["omega"] is not None else sup.velocity(L_loc)[rot]
        omega, w, _ = gnf.solve(L_loc, np.atleast_1d(omega0), warm["w"])
        warm["omega"], warm["w"] = omega, w
        p_surf = problem.surface_pressure(w) - problem.gauge(w)
        rec = _record(problem, p_surf)
        rec["w"] = w
        return (float(omega[0]) if s.dim == 2 else omega), rec

    tm = case.time
    dt_hat = tm.dt * s.rate if tm.dt else 0.1
    reference = _jeffery_reference(s)
    auto = tm.t_end == 0
    t_end_hat = tm.t_end * s.rate if not auto else 3 * _horizon(s, reference)
    if tm.n_steps:
        dt_hat = t_end_hat / tm.n_steps
    start = time.perf_counter()
    sv = case.solver
    planar_info = None
    with progress.stage("orbit"):
        if sv.orbit == "planar":
            orb, planar_info = planar.planar_orbit(
                rate, _initial_state(s), stall_tolerance=tm.stall_tolerance / s.rate,
                nodes=sv.planar_nodes, tolerance=sv.planar_tolerance,
                max_nodes=sv.planar_max_nodes, phi0=s.angles0[0])
        else:
            orb = motion.integrate(rate, _initial_state(s), dt=dt_hat, t_end=t_end_hat,
                                   stall_tolerance=tm.stall_tolerance / s.rate,
                                   stop_at_period=auto, stop_at_stall=auto,
                                   phi0=s.angles0[0])
    orbit_time = comm.allreduce(time.perf_counter() - start, op=MPI.MAX)
    scale = s.mu_ref * s.rate
    t = orb.t / s.rate
    tips = np.array([r["tips"] for r in orb.records]) * scale
    tips_vertex = np.array([r["tips_vertex"] for r in orb.records]) * scale
    p_min = np.array([r["min"] for r in orb.records]) * scale
    p_max = np.array([r["max"] for r in orb.records]) * scale
    x_min = np.array([r["x_min"] for r in orb.records]) * s.b
    k_min = int(np.argmin(p_min))
    angles = motion.euler_angles(orb, s.angles0)
    phi_rate = orb.phi_rate * s.rate
    history = {"t": t, "phi": angles[:, 0], "theta": angles[:, 1], "psi": angles[:, 2],
               "phi_rate": phi_rate}
    if s.dim == 3:
        for k in range(3):
            history[f"omega{k + 1}"] = orb.omega[:, k] * s.rate
    history.update({"p_tip": s.p0 + tips[:, 0], "p_tip_2": s.p0 + tips[:, 1],
                    "p_tip_vertex": s.p0 + tips_vertex[:, 0],
                    "p_tip_vertex_2": s.p0 + tips_vertex[:, 1],
                    "p_min": s.p0 + p_min, "p_max": s.p0 + p_max,
                    "pbar_tip": tips[:, 0] / scale, "pbar_min": p_min / scale,
                    "pbar_max": p_max / scale})
    for k in range(s.dim):
        history[f"x_min_{k + 1}"] = x_min[:, k]
    res = {
        "period": None if orb.period is None else orb.period / s.rate,
        "half_period": None if orb.half_period is None else orb.half_period / s.rate,
        "stall_angle": orb.stall_angle, "stall_time":
            None if orb.stall_time is None else orb.stall_time / s.rate,
        "p_tip_min": s.p0 + tips.min(), "p_tip_max": s.p0 + tips.max(),
        "p_tip_vertex_min": s.p0 + tips_vertex.min(),
        "p_tip_vertex_max": s.p0 + tips_vertex.max(),
        "tip_pressure_method": "fit" if _fitted(problem) else "vertex",
        "p_surface_min": s.p0 + p_min.min(), "p_surface_max": s.p0 + p_max.max(),
        "pbar_tip_min": tips.min() / scale, "pbar_tip_max": tips.max() / scale,
        "pbar_surface_min": p_min.min() / scale, "pbar_surface_max": p_max.max() / scale,
        "t_p_surface_min": t[k_min], "x_p_surface_min": x_min[k_min],
        "dofs": problem.dofs, "cells": problem.pmesh.n_cells, "steps": len(t) - 1,
        "dimension": s.dim, "domain_factor": m, "shear_rate_c": s.rate,
        "reference_viscosity": s.mu_ref, "factor_time": sup.factor_time,
        "solve_time": sup.solve_time, "orbit_time": orbit_time,
        "model": case.fluid.model,
        "shape": case.particle.shape,
        "fillet_radius": case.particle.fillet_radius,
        "equivalent_aspect_ratio": s.r_jeffery if s.shape == "cylinder" else None,
        "snes_iterations": None if gnf is None else gnf.snes_iterations,
        "continuations": None if gnf is None else gnf.continuations,
        "orbit": sv.orbit,
        "planar_nodes": None if planar_info is None else planar_info.nodes,
        "planar_rate_error": None if planar_info is None else planar_info.rate_error,
        "planar_converged": None if planar_info is None else planar_info.converged,
        "planar_off_plane": None if planar_info is None else planar_info.off_plane,
    }
    res.update(_jeffery_differences(s, orb, history, tips, newtonian, tips_vertex, reference))
    notes = list(case.flow.notes)
    if planar_info is not None:
        notes.append(f"orbit: planar (fenicsvoid.fibre.planar), the rate at "
                     f"{planar_info.nodes} angles over π, estimated relative rate error "
                     f"{planar_info.rate_error:.2g}; the history rows are those angles and "
                     "the period is twice the half period")
        if tm.t_end or tm.dt or tm.n_steps:
            notes.append("orbit: planar runs a half period or to the stall; [time] t_end, dt "
                         "and n_steps are not used (only stall_tolerance)")
        if not planar_info.converged:
            notes.append(f"orbit: the rate interpolant did not meet planar_tolerance = "
                         f"{sv.planar_tolerance:g} within planar_max_nodes = "
                         f"{sv.planar_max_nodes} (estimated {planar_info.rate_error:.2g})")
    with progress.stage("tip pressure"):
        res.update(_tip_estimate(case, s, problem, sup, gnf, orb, k_min, notes))
    # figure data (collective gathers) and fields
    L_min = _local(s, orb.Z[k_min] if s.dim == 3 else orb.phi[k_min])
    if newtonian:
        w_min = sup.solution(L_min)
        w_end = sup.solution(_local(s, orb.Z[-1] if s.dim == 3 else orb.phi[-1]))
    else:
        w_min, w_end = orb.records[k_min]["w"], orb.records[-1]["w"]
    figure = {"scale": scale, "b": s.b, "axes": (s.r_e * s.b, s.b), "t": t[k_min],
              "outline": geometry.outline_2d(s.r_e * s.b, s.b, s.fillet * s.b
                                             if s.shape == "cylinder" else None)}
    if s.dim == 2:
        field = _gather_field(problem, w_min)
        g = problem.gauge(w_min)
        if field is not None:
            figure["field"] = (field[0] * s.b, (field[1] - g) * scale)
    else:
        p_min_surface = problem.surface_pressure(w_min) - problem.gauge(w_min)
        if _fitted(problem):  # as the reported extremes: the tip caps fitted
            p_min_surface = problem.tip_fit.smoothed(p_min_surface)
        surf = _gather_surface(problem, p_min_surface)
        if surf is not None:
            figure["surface"] = (surf[0] * s.b, surf[1] * scale)
    field_dir, private = None, False
    if case.output.fields:
        field_dir, private = run_scratch.field_folder(comm, scratch)
        try:
            _write_fields(problem, [(float(t[k_min]), w_min), (float(t[-1]), w_end)], field_dir)
        except BaseException:
            if private and comm.rank == 0:
                shutil.rmtree(field_dir, ignore_errors=True)
            raise
    if _fitted(problem):
        notes.append(f"p_tip: quadratic-in-the-normal fit over each tip cap |n_⊥| < "
                     f"{tip.CAP:g} ({' and '.join(str(c) for c in problem.tip_fit.counts)} "
                     f"vertices; fenicsvoid.fibre.tip), p_surface_* with the caps fitted; "
                     f"p_tip_vertex_*: the P1 vertex values")
    elif s.dim == 3:
        notes.append(f"p_tip: the P1 tip vertex values ({problem.tip_fit_note})")
    if s.shape == "cylinder":
        notes.append(f"cylinder (r_c = {s.r_e:g}, r_κ/diameter = {0.5 * s.fillet:.4g}): its "
                     "equivalent aspect ratio r_eq = sqrt(φ̇(0)/φ̇(π/2)) in simple shear is "
                     f"{s.r_jeffery:.5g}; the Jeffery period, rate and history columns are "
                     "those of the spheroid or ellipse of aspect ratio r_eq (its tip pressure "
                     "is not the cylinder's: no tip pressure difference); p_tip is at the "
                     "end-face centres, p_surface_min where the pressure is lowest (at the "
                     "rounded edges)")
    if _at_rest(s):
        notes.append("the deviatoric flow is zero (TA): the particle stays at rest and the "
                     "pressure is p0; the Jeffery differences are normalised by gamma_c and "
                     "mu gamma_c")
    units = {k: UNITS[k] for k in res}
    result = output.Result(output._plain(res), units, notes,
                           {"history": history, "figure": figure,
                            "figures": case.output.figures,
                            "field_dir": None if field_dir is None else str(field_dir)}, _write)
    if private:
        run_scratch.remove_with(result, field_dir, comm)
    return result


def _tip_estimate(case, s, problem, sup, gnf, orb, k_min, notes):
    """Tip-refinement error estimate of ``p_surface_min`` at the instant of the minimum.

    :func:`fenicsvoid.fibre.convergence.estimate` at the orientation of the minimum, from the
    run's converged solution there (shear-thinning) or its superposition (Newtonian). Keys are
    None when the estimate is off.
    """
    keys = [k for k in UNITS if k.startswith(("tip_conv", "tip_pressure_err",
                                              "tip_pressure_rel", "tip_estimate"))]
    out = dict.fromkeys(keys + ["p_min_extrapolated", "p_min_extrapolated_error",
                                "pbar_min_extrapolated"])
    on = case.solver.tip_error_estimate
    out["tip_error_estimate"] = bool(s.dim == 2 and s.shape != "cylinder" if on is None else on)
    if not out["tip_error_estimate"] or _at_rest(s):
        out["tip_error_estimate"] = False
        return out
    L_min = _local(s, orb.Z[k_min] if s.dim == 3 else orb.phi[k_min])
    linear = dict(case.solver.petsc) or None
    fit = _fitted(problem)
    if gnf is None:
        est = convergence.estimate(problem, L_min, superposition=sup, linear_options=linear,
                                   fit=fit)
    else:
        omega = orb.phi_rate[k_min:k_min + 1] if s.dim == 2 else orb.omega[k_min]
        est = convergence.estimate(problem, L_min, nonlinear=gnf,
                                   solution=orb.records[k_min]["w"], omega=omega,
                                   linear_options=linear, fit=fit)
    scale = s.mu_ref * s.rate
    r = est.p_min
    out.update({
        "p_min_extrapolated": s.p0 + r.extrapolated * scale,
        "p_min_extrapolated_error": r.extrapolated_error * scale,
        "pbar_min_extrapolated": r.extrapolated,
        "tip_pressure_error": r.error * scale,
        "tip_pressure_relative_error": r.error / max(abs(r.extrapolated), 1e-300),
        "tip_convergence_order": r.order,
        "tip_convergence_p_min": [s.p0 + v * scale for v in r.values],
        "tip_convergence_h_tip": [h * s.b for h in est.h_tip],
        "tip_convergence_dofs": list(est.dofs), "tip_estimate_time": est.seconds_total})
    rungs = ", ".join(f"{v:.4g}" for v in r.values)
    if r.asymptotic:
        notes.append(f"tip error estimate: surface minimum (pbar) {rungs} on the tip ladder "
                     f"h_tip = {', '.join(f'{h:.3g}' for h in est.h_tip)} b, observed order "
                     f"{r.order:.2f}, extrapolated {r.extrapolated:.4g} "
                     "(fenicsvoid.fibre.convergence)")
    else:
        notes.append(f"tip error estimate: surface minimum (pbar) {rungs} on the tip ladder "
                     "is not in the asymptotic range (differences change sign or the order is "
                     "outside [0.3, 4]): no order claimed, p_min_extrapolated is the finest "
                     "rung and its error the largest spread of the rungs")
    return out


def _at_rest(s):
    return not np.any(s.L)


def _jeffery_reference(s):
    """Jeffery's orbit summary for the flow and start of the run (spec 05 §2; period, stall)."""
    # one unit of strain: the summary does not depend on the length, and the closed form's
    # quadrature (one sub-interval per 0.05 of strain) stays short at any rate
    t_probe = 1.0 / s.rate
    if s.dim == 3:
        return orbits.orbit(s.L, s.r_jeffery, s.angles0, t_probe, n_steps=1)
    L3 = np.pad(s.L, ((1, 0), (1, 0)))  # the (X2, X3) block back in 3×3
    return orbits.orbit(L3, s.r_jeffery, (s.angles0[0], -0.5 * math.pi, 0.0), t_probe,
                        planar=True, n_steps=1)


def _horizon(s, reference):
    """Automatic run length in units of 1/γ̇_c (module docstring: three times this)."""
    shear_period = 2 * math.pi * (s.r_jeffery + 1 / s.r_jeffery)  # simple shear, γ̇ = γ̇_c
    times = [t * s.rate for t in (reference.period, reference.stall_time) if t]
    return max([shear_period, *times])


def _difference(values, reference, fallback):
    """``max_t |values − reference|`` over the amplitude ``max_t |reference|`` (or ``fallback``).

    Scalars (M,) or vectors (M, 3), with the Euclidean norm per instant.
    """
    def size(x):
        x = np.asarray(x, dtype=float)
        return np.abs(x) if x.ndim == 1 else np.linalg.norm(x, axis=-1)

    amplitude = float(np.max(size(reference)))
    return float(np.max(size(np.asarray(values) - reference))
                 / (amplitude if amplitude > 0 else fallback))


def _jeffery_differences(s, orb, history, tips, newtonian, tips_vertex, reference):
    """Jeffery's φ̇ and tip pressure at the FEA orientations, and the largest differences."""
    r_j = s.r_jeffery
    axes = np.array([r_j, 1.0] if s.dim == 2 else [r_j, 1.0, 1.0]) * s.b
    mu = s.mu_ref
    if s.dim == 2:
        rate_j = orbits.planar_angular_velocity(s.L, orb.phi, r_j)
        L_loc = kinematics.local_gradient(s.L, orbits.planar_rotation(orb.phi))
        omega, omega_j = history["phi_rate"], rate_j
    else:
        Psi = orbits.angular_velocity(s.L, orb.Z, axes)
        rate_j = np.array([motion._phi_and_rate(Z, w, 0.0)[1] for Z, w in zip(orb.Z, Psi,
                                                                               strict=True)])
        L_loc = kinematics.local_gradient(s.L, orb.Z)
        omega = np.column_stack([history[f"omega{k + 1}"] for k in range(3)])
        omega_j = Psi
        for k in range(3):
            history[f"jeffery_omega{k + 1}"] = Psi[:, k]
    if _at_rest(s):  # no flow, no disturbance: p = p0 (the formulas normalise by γ̇_c of L)
        tip_j = np.zeros(len(orb.t))
    elif s.dim == 2:
        tip_j = pressure.ellipse_pressure_extrema(L_loc, axes, viscosity=mu).p_tip
    else:
        tip_j = pressure.spheroid_tip_pressure(L_loc, axes, viscosity=mu)
    history["jeffery_phi_rate"] = rate_j
    history["jeffery_p_tip"] = s.p0 + tip_j
    history["jeffery_pbar_tip"] = tip_j / (s.mu_ref * s.rate)
    out = {"jeffery_period": None, "jeffery_period_difference": None,
           "jeffery_rate_difference": None, "jeffery_tip_pressure_difference": None,
           "jeffery_tip_pressure_vertex_difference": None}
    out["jeffery_period"] = reference.period
    if not newtonian:
        return out
    out["jeffery_rate_difference"] = _difference(omega, omega_j, s.rate)
    if s.shape == "cylinder":  # the equivalent spheroid turns alike, its tips are not alike
        return _period_difference(out, orb, s)
    for key, values in (("jeffery_tip_pressure_difference", tips),
                        ("jeffery_tip_pressure_vertex_difference", tips_vertex)):
        out[key] = _difference(values.mean(axis=1), tip_j, mu * s.rate)
    return _period_difference(out, orb, s)


def _period_difference(out, orb, s):
    period = None if orb.period is None else orb.period / s.rate
    if period is not None and out["jeffery_period"]:
        out["jeffery_period_difference"] = period / out["jeffery_period"] - 1.0
    return out


def _write(folder, result):
    """Write the CSV history, figures and fields into a :class:`ResultsFolder` (rank 0).

    ``history.csv``: one row per step, the columns of :data:`HISTORY_UNITS` (``omega*``,
    ``jeffery_omega*`` and ``x_min_3`` in 3D only).
    """
    folder.write_csv("history.csv", result.data["history"], HISTORY_UNITS)
    if result.data["figures"]:
        from fenicsvoid.fibre import figures

        figures.history_figure(result.data["history"], folder.file("history.png"),
                               stall_angle=result.results["stall_angle"])
        figures.pressure_figure(result.data["figure"], folder.file("pressure.png"))
    if result.data["field_dir"] is not None:
        for path in Path(result.data["field_dir"]).iterdir():
            shutil.move(str(path), folder.file(path.name))
        shutil.rmtree(result.data["field_dir"], ignore_errors=True)


__all__ = ["build", "run", "setup"]
