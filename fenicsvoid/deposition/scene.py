# SPDX-License-Identifier: MIT
"""The ``scene = "deposition"`` driver: nozzle + gap + bead flow with a computed free surface.

Case tables (:mod:`fenicsvoid.cases`): ``[geometry]`` (dimensions and speeds, SI; the mass
balance U_in·W_in = V_s·h_b is checked on input), ``[fluid]`` (the rheology keys of the fibre
scene), ``[solver]`` (mesh sizes, PETSc options), ``[free_surface]`` (FS1 "computed" or FS0
"fixed", relaxation and tolerances), ``[output]``.

``summary.json`` keys (issue 5): ``bead_height`` (m, the top surface at Γ5), ``swell_ratio``,
``pressure_drop`` (Pa), ``max_shear_rate`` (1/s), ``mass_balance_error``,
``free_surface_iterations``, ``kinematic_residual``, ``dofs``; and diagnostics.

Choices the spec leaves open:

* ``swell_ratio`` = the largest height of the top free surface over the far-field bead
  thickness h_b (1 for a level bead without a bulge). The planar die-swell check (V5) uses
  h_jet/H instead (:mod:`fenicsvoid.deposition.problems`).
* ``pressure_drop`` = mean pressure over Γ1 minus the atmospheric gauge (0; ``[fluid]
  reference_pressure`` is added to every reported pressure). ``pressure_drop_<section>``
  splits it into inlet, contraction, capillary and gap (the exit-plane pressure) with the
  lubrication estimates next to them (:mod:`fenicsvoid.deposition.pressure`).
* ``kinematic_residual_outside_corners`` (RMS) and ``kinematic_residual_max_outside_corners``:
  the kinematic residual without the vertices within ``[free_surface] exclude_radius`` (D/20)
  of the lips and the contact point (spec 07 §1.7); the spec's tolerance (max ``|u·n|/|u|`` <
  1e-3, §1.4) applies to the max: ``kinematic_residual_outside_corners_below_tolerance``.
* ``contact_slip_length``: the Navier-slip patch on Γ4 next to the contact point (spec 07
  §1.4; ``[free_surface] contact_slip_cells``, default 2 contact cells, free slip), with
  ``contact_model = "patch"``; ``navier_slip_length`` the slip length ℓ_s on the whole of Γ4
  with ``contact_model = "navier"`` (0 otherwise), ``contact_model`` and ``surface_stream``.
* ``section_flux_error_max`` (and per kind ``_nozzle``, ``_bead``, ``_front``, ``_front_lip``):
  the largest ``|∫u·n − expected|/Q`` over cross-sections of the nozzle, the bead and the region
  ahead of the nozzle (:func:`fenicsvoid.deposition.flux.section_fluxes`);
  ``kinematic_residual_max_outside_d50``: max ``|u·n|/|u|`` at the surface vertices outside D/50
  of the lips and the contact point (issue 16's target 1e-3).
* ``mass_balance_error`` = ``|V_s·h_exit − U_in·W_in| / (U_in·W_in)`` with h_exit the computed
  height at Γ5 (0 for FS0 by construction); ``free_surface_leak`` = ∫_Γ3 u·n ds / Q is the flux
  through the free surface (it is concentrated at the contact point, spec §1.4).
* ``max_shear_rate`` = max of γ̇ = sqrt(2 D:D) at the mesh vertices: it is the lip
  singularity's value and grows under refinement (spec §1.7: reported, not hidden);
  ``max_shear_rate_outside_corners`` excludes disks of radius D/20 around the lips and the
  contact point.
* The power-law regularisation: ``[fluid] regularisation`` is relative to 10·U_in/W_in, so the
  default 1e-3 gives γ̇_ε = 1e-2 U_in/W_in (spec §1.6).
* Fields (``[output] fields``): velocity (m/s), pressure (Pa), shear rate (1/s) and viscosity
  (Pa·s) at the vertices (P1), coordinates in m, in ``fields.xdmf``; written (collectively)
  into ``scratch`` (the run's scratch folder beside the results folder,
  :mod:`fenicsvoid.scratch`; from Python without one, a private temporary folder removed with
  the result) and moved into the results folder by rank 0.
* ``free_surface_history.csv``: one row per free-surface iteration
  (:meth:`fenicsvoid.deposition.free_surface.History.as_columns`), SI like every result:
  ``end_height`` and ``contact_x`` are converted from the solver's mm to m (the last row's
  ``end_height`` is ``bead_height``); residuals, ``contact_flux`` (per Q) and ``max_move``
  (per D) are dimensionless. Each header cell states the unit (:mod:`fenicsvoid.output`).
"""

import dataclasses
import shutil
from pathlib import Path

from mpi4py import MPI

import numpy as np

from fenicsvoid import compat, output, progress
from fenicsvoid import scratch as run_scratch
from fenicsvoid.deposition import fields, free_surface, geometry, problems

__all__ = ["Solution", "build", "macro_flow", "run", "solve", "summary_results"]

MM = 1e-3

UNITS = {
    "bead_height": "m", "swell_ratio": "", "pressure_drop": "Pa", "max_shear_rate": "1/s",
    "max_shear_rate_outside_corners": "1/s", "mass_balance_error": "",
    "free_surface_iterations": "", "kinematic_residual": "", "kinematic_residual_max": "",
    "kinematic_residual_below_tolerance": "", "dofs": "", "cells": "", "free_surface_leak": "",
    "contact_point_x": "m", "bead_height_mass_balance": "m", "flux": "m^2/s",
    "snes_iterations": "", "continuations": "", "solve_time": "s", "model": "",
    "free_surface_mode": "", "max_surface_height": "m",
    "kinematic_residual_outside_corners": "", "kinematic_residual_max_outside_corners": "",
    "kinematic_residual_outside_corners_below_tolerance": "", "contact_slip_length": "m",
    "contact_model": "", "navier_slip_length": "m", "surface_stream": "",
    "section_flux_error_max": "", "kinematic_residual_max_outside_d50": "",
    **{f"section_flux_error_{k}": "" for k in ("nozzle", "bead", "front", "front_lip")},
    **{f"pressure_drop_{k}{e}": "Pa" for k in ("inlet", "contraction", "capillary", "gap")
       for e in ("", "_lubrication")},
}


def nozzle_geometry(case):
    """The case's :class:`geometry.NozzleGeometry` in mm."""
    g = case.geometry
    return geometry.NozzleGeometry(
        capillary_width=g.capillary_width / MM, gap=g.gap / MM, inlet_width=g.inlet_width / MM,
        inlet_length=g.inlet_length / MM, contraction_angle=g.contraction_angle,
        capillary_length=g.capillary_length / MM, bead_length=g.bead_length / MM,
        bead_height=g.bead_height / MM)


@dataclasses.dataclass
class Solution:
    """A solved deposition flow: mesh, Stokes problem, surfaces and history (mm inside)."""

    fmesh: object
    flow: object
    nozzle: object
    surfaces: list
    history: object
    inlet_speed: float   # mm/s
    print_speed: float   # mm/s

    def boundary(self):
        """Counter-clockwise domain boundary polygon (k, 2), mm."""
        g = self.nozzle
        top, left = self.surfaces[0].points, self.surfaces[1].points
        r, R = 0.5 * g.capillary_width, 0.5 * g.inlet_width
        walls = np.array([[r, g.capillary_entrance_y], [R, g.contraction_top_y],
                          [R, g.inlet_y], [-R, g.inlet_y], [-R, g.contraction_top_y],
                          [-r, g.capillary_entrance_y]])
        return np.vstack([left[-1:], [[g.exit_x, 0.0]], top[::-1], walls, left[:-1]])


def contact_slip(case, sizes, law, U_in, g):
    """The Navier-slip patch at the contact point: ``(length mm, friction Pa·s/mm)`` or None.

    None for FS0 or ``contact_slip_cells = 0``; β = ``contact_friction`` μ_ref / length.
    """
    fs = case.free_surface
    if fs.mode == "fixed" or fs.contact_slip_cells == 0:
        return None
    h = sizes.contact if sizes.contact is not None else sizes.corner / 3
    length = fs.contact_slip_cells * h
    mu_ref = float(law.viscosity(6.0 * U_in * g.inlet_width / g.capillary_width ** 2))
    return length, fs.contact_friction * mu_ref / length


def slip_length(case):
    """ℓ_s (m) of ``contact_model = "navier"``: ``slip_length`` × D (default D/30)."""
    fs = case.free_surface
    factor = fs.slip_length if fs.slip_length is not None else 1.0 / 30.0
    return factor * case.geometry.capillary_width


def stream(case):
    """The free-surface stream function: ``[free_surface] stream`` or the model's default."""
    fs = case.free_surface
    if fs.stream is not None:
        return fs.stream
    return "flux" if fs.contact_model == "navier" else "projection"


def build(case, comm):
    """Mesh and Stokes problem of a deposition case on the FS0 shape (collective)."""
    g = nozzle_geometry(case)
    sizes = case.solver.mesh_sizes(case.geometry.capillary_width)  # mm, defaults with the table
    fmesh = geometry.deposition_mesh(comm, g, sizes)
    U_in, V_s = case.geometry.inlet_speed / MM, case.geometry.print_speed / MM
    law = case.fluid.law(10.0 * U_in / g.inlet_width)
    fs = case.free_surface
    navier = fs.contact_model == "navier" and fs.mode != "fixed"
    slip = {"slip_length": slip_length(case) / MM, "contact_stagnation": True} if navier else \
        {"contact_slip": contact_slip(case, sizes, law, U_in, g)}
    flow = problems.deposition_flow(fmesh, law, U_in, V_s,
                                    zero_penetration=fs.mode == "fixed", **slip,
                                    quadrature_degree=case.solver.quadrature_degree,
                                    options=dict(case.solver.petsc),
                                    snes_options=dict(case.solver.snes),
                                    continuation_step=case.solver.continuation_step)
    return g, fmesh, flow, U_in, V_s


def solve(case, comm):
    """Build and solve a deposition case: FS1 iteration or the FS0 solve (collective).

    Returns:
        :class:`Solution`.

    Raises:
        FreeSurfaceError, SolverError: on every rank.
    """
    with progress.stage("mesh and Stokes problem"):
        g, fmesh, flow, U_in, V_s = build(case, comm)
    fs = case.free_surface
    with progress.stage("Stokes solve on the fixed surface" if fs.mode == "fixed"
                        else "free surface"):
        surfaces, history = free_surface.iterate(
            flow, length_scale=g.capillary_width, relaxation=fs.relaxation,
            tolerance=fs.tolerance, move_tolerance=fs.move_tolerance, max_step=fs.max_step,
            max_iterations=fs.max_iterations, fixed=fs.mode == "fixed",
            exclude_radius=fs.exclude_radius, stream=stream(case))
    return Solution(fmesh, flow, g, surfaces, history, U_in, V_s)


def macro_flow(solution, *, projected=True):
    """The :class:`fields.MacroFlow` (SI, the coupling interface) of a :class:`Solution`."""
    return fields.MacroFlow(solution.flow, solution.nozzle, solution.boundary(),
                            solution.print_speed * MM, projected=projected)


def _vertex_fields(flow):
    """P1 interpolants of |u|-parts, p, γ̇ and μ (Functions, mm units)."""
    from dolfinx import fem

    from fenicsvoid import rheology

    mesh = flow.mesh
    V1 = compat.function_space(mesh, 1, shape=(2,))
    S1 = compat.function_space(mesh, 1)
    u, p = flow.split()
    u1, p1, g1, m1 = fem.Function(V1), fem.Function(S1), fem.Function(S1), fem.Function(S1)
    u1.interpolate(u)
    p1.interpolate(p)
    s = rheology.scalar_rate_squared(u)
    import ufl

    g1.interpolate(compat.interpolation_expression(ufl.sqrt(s + 1e-300), S1))
    if flow.law.newtonian:   # UFL folds the constant law to a number without a domain
        m1.x.array[:] = float(flow.law.viscosity(1.0))
    else:
        m1.interpolate(compat.interpolation_expression(flow.law.of_rate_squared(s), S1))
    return u1, p1, g1, m1


def _gather_vertices(mesh, funcs):
    """Owned vertex coordinates, values and the triangles, gathered on rank 0 (collective)."""
    S = funcs[1].function_space
    n = S.dofmap.index_map.size_local
    x = S.tabulate_dof_coordinates()[:n, :2]
    vals = [f.x.array.reshape(-1, f.function_space.dofmap.index_map_bs)[:n] for f in funcs]
    g_index = S.dofmap.index_map.local_to_global(np.arange(n, dtype=np.int32))
    cells = compat.cell_dofs(S)
    n_cells = mesh.topology.index_map(2).size_local
    all_local = np.arange(S.dofmap.index_map.size_local + S.dofmap.index_map.num_ghosts,
                          dtype=np.int32)
    glob = S.dofmap.index_map.local_to_global(all_local)
    tri = glob[cells[:n_cells]]
    gathered = mesh.comm.gather((g_index, x, vals, tri), root=0)
    if mesh.comm.rank != 0:
        return None
    N = sum(len(gi) for gi, *_ in gathered)
    X = np.zeros((N, 2))
    V = [np.zeros((N, v.shape[1])) for v in gathered[0][2]]
    for gi, xi, vi, _ in gathered:
        X[gi] = xi
        for k, v in enumerate(vi):
            V[k][gi] = v
    T = np.vstack([t for *_, t in gathered])
    return X, V, T


def _results(case, sol):
    flow, g, hist = sol.flow, sol.nozzle, sol.history
    Q = sol.inlet_speed * g.inlet_width                      # mm²/s
    h_exit = float(sol.surfaces[0].points[-1, 1])
    h_max = float(sol.surfaces[0].points[:, 1].max())
    p_in = flow.integrate(flow.pressure() * flow.ds(geometry.INLET)) / g.inlet_width
    leak = flow.boundary_flux(geometry.FREE) / Q
    u1, p1, g1, m1 = _vertex_fields(flow)
    n_owned = g1.function_space.dofmap.index_map.size_local
    rates = g1.x.array[:n_owned]
    xv = g1.function_space.tabulate_dof_coordinates()[:n_owned, :2]
    corners = np.vstack([g.lips, sol.surfaces[1].points[-1:]])
    far = np.min(np.linalg.norm(xv[:, None, :] - corners[None], axis=2), axis=1) \
        > g.capillary_width / 20
    gmax = flow.comm.allreduce(float(rates.max()) if rates.size else 0.0, op=MPI.MAX)
    gmax_far = flow.comm.allreduce(float(rates[far].max()) if far.any() else 0.0, op=MPI.MAX)
    p0 = case.fluid.reference_pressure
    from fenicsvoid.deposition import pressure

    sections = pressure.budget(flow, g, flow.law, Q)
    res = {
        "bead_height": h_exit * MM,
        "swell_ratio": h_max / g.bead_height,
        "pressure_drop": p_in,
        "max_shear_rate": gmax,
        "max_shear_rate_outside_corners": gmax_far,
        "mass_balance_error": abs(sol.print_speed * h_exit - Q) / Q,
        "free_surface_iterations": len(hist.residual),
        "kinematic_residual": hist.residual[-1],
        "kinematic_residual_max": hist.residual_max[-1],
        "kinematic_residual_below_tolerance": hist.converged_residual,
        "kinematic_residual_outside_corners":
            hist.residual_outside[-1] if hist.residual_outside else None,
        "kinematic_residual_max_outside_corners":
            hist.residual_max_outside[-1] if hist.residual_max_outside else None,
        "kinematic_residual_outside_corners_below_tolerance":
            hist.converged_residual_outside,
        "contact_slip_length": (sol.flow.slip_length if sol.flow.slip else 0.0) * MM,
        "contact_model": case.free_surface.contact_model,
        "navier_slip_length": getattr(sol.flow, "navier_slip_length", 0.0) * MM,
        "surface_stream": stream(case),
        "free_surface_leak": leak,
        "free_surface_mode": case.free_surface.mode,
        "contact_point_x": float(sol.surfaces[1].points[-1, 0]) * MM,
        "max_surface_height": h_max * MM,
        "bead_height_mass_balance": g.bead_height * MM,
        "flux": Q * MM * MM,
        "dofs": flow.dofs, "cells": sol.fmesh.n_cells,
        "snes_iterations": flow.snes_iterations, "continuations": flow.continuations,
        "solve_time": flow.solve_time, "model": case.fluid.model,
    }
    from fenicsvoid.deposition import flux

    fluxes = flux.section_fluxes(flow, g, sol.surfaces, Q)
    res["section_flux_error_max"] = fluxes["max_error"]
    for key, value in fluxes.items():
        if key.startswith("max_error_"):
            res[f"section_flux_error_{key[len('max_error_'):]}"] = value
    worst, _ = flux.kinematic_outside(flow, sol.fmesh, sol.surfaces, g.capillary_width / 50)
    res["kinematic_residual_max_outside_d50"] = worst
    for name, (fe, lub) in sections.items():
        res[f"pressure_drop_{name}"] = fe
        res[f"pressure_drop_{name}_lubrication"] = lub
    return res, (u1, p1, g1, m1), p0


def summary_results(case, solution):
    """The deposition summary dict (SI; the keys of issue 5) of a solved case (collective)."""
    return output._plain(_results(case, solution)[0])


def _sections(sol):
    """Velocity profiles across the nozzle (mm, mm/s): name → (x, v) (collective)."""
    g = sol.nozzle
    u, _ = sol.flow.split()
    levels = {"inlet": 0.5 * (g.contraction_top_y + g.inlet_y),
              "capillary entrance": g.capillary_entrance_y,
              "capillary middle": g.gap + 0.5 * g.capillary_length,
              "exit plane": g.gap + 1e-9}
    out = {}
    for name, y in levels.items():
        half = float(g.wall_x(y))
        x = np.linspace(-half, half, 81)
        (uv,), _ = fields.evaluate_functions(sol.flow.mesh, [u], np.column_stack([x, 0 * x + y]))
        out[name] = (x, -uv[:, 1])
    return out


def _grid(sol, n=(120, 90)):
    """U sampled on a grid of the gap/bead window for streamlines (mm, mm/s; collective)."""
    g = sol.nozzle
    xs = np.linspace(-g.capillary_width, g.exit_x, n[0])
    ys = np.linspace(0.0, g.capillary_entrance_y, n[1])
    X, Y = np.meshgrid(xs, ys)
    u, _ = sol.flow.split()
    (uv,), found = fields.evaluate_functions(sol.flow.mesh, [u],
                                             np.column_stack([X.ravel(), Y.ravel()]))
    return xs, ys, uv[:, 0].reshape(X.shape), uv[:, 1].reshape(X.shape)


def run(case, comm, scratch=None):
    """Run a deposition case (collective over ``comm``; rank 0 writes).

    Args:
        case: validated :class:`fenicsvoid.cases.Case` with ``scene = "deposition"``.
        comm: MPI communicator.
        scratch: folder for the field files until the result's writer moves them (the same
            path on every rank; the CLI's scratch folder). None: a private temporary folder,
            removed when the result is.

    Returns:
        :class:`fenicsvoid.output.Result`.

    Raises:
        RuntimeError: a mesh, solver or free-surface failure, on every rank.
    """
    sol = solve(case, comm)
    with progress.stage("results"):
        res, funcs, p0 = _results(case, sol)
    u1, p1, g1, m1 = funcs
    figure = None
    if case.output.figures:
        gathered = _gather_vertices(sol.flow.mesh, [u1, p1, g1, m1])
        sections = _sections(sol)
        grid = _grid(sol)
        if comm.rank == 0:
            X, (U, P, G, M), T = gathered
            figure = {"x": X, "u": U, "p": P[:, 0] + p0, "rate": G[:, 0], "tri": T,
                      "sections": sections, "grid": grid,
                      "surfaces": [s.points for s in sol.surfaces],
                      "nozzle": dataclasses.asdict(sol.nozzle), "law": sol.flow.law,
                      "inlet_speed": sol.inlet_speed, "model": case.fluid.model}
    field_dir, private = None, False
    if case.output.fields:
        field_dir, private = run_scratch.field_folder(comm, scratch)
        try:
            _write_fields(sol.flow.mesh, funcs, p0, field_dir)
        except BaseException:
            if private and comm.rank == 0:
                shutil.rmtree(field_dir, ignore_errors=True)
            raise
    notes = [f"geometry (mm): {dataclasses.asdict(sol.nozzle)} (spec 07 §9.5 preset L defaults "
             "unless set; not from the source papers)",
             "lengths in the solver are mm; results are SI"]
    if sol.history.converged_residual is False:
        notes.append(f"kinematic residual {res['kinematic_residual']:.3g} above the tolerance "
                     f"{case.free_surface.tolerance:g} at the fixed point of the surface "
                     "iteration: discretisation-limited, refine [solver] h_surface/h_corner")
    if res.get("kinematic_residual_outside_corners") is not None:
        notes.append(f"kinematic residual outside r < {case.free_surface.exclude_radius:g} D of "
                     f"the lips and the contact point: RMS "
                     f"{res['kinematic_residual_outside_corners']:.3g}, max "
                     f"{res['kinematic_residual_max_outside_corners']:.3g}")
    notes.append("the lips are stick-slip singularities and the contact point a moving contact "
                 "line: max_shear_rate grows under refinement (spec 07 §1.7); "
                 "max_shear_rate_outside_corners excludes r < D/20 around them")
    units = {k: UNITS[k] for k in res}
    result = output.Result(output._plain(res), units, notes,
                           {"history": sol.history.as_columns(length_unit=MM), "figure": figure,
                            "field_dir": None if field_dir is None else str(field_dir),
                            "solution": sol}, _write)
    if private:
        run_scratch.remove_with(result, field_dir, comm)
    return result


def _write_fields(mesh, funcs, p0, directory):
    """Velocity (m/s), pressure, shear rate, viscosity on a copy of the mesh in m (collective)."""
    from dolfinx import io

    u1, p1, g1, m1 = funcs
    names = ("velocity", "pressure", "shear_rate", "viscosity")
    x = mesh.geometry.x
    saved = x.copy()
    u1.x.array[:] *= MM
    p1.x.array[:] += p0
    try:
        x[:] *= MM
        with io.XDMFFile(mesh.comm, str(Path(directory) / "fields.xdmf"), "w") as xdmf:
            xdmf.write_mesh(mesh)
            for f, name in zip((u1, p1, g1, m1), names, strict=True):
                f.name = name
                xdmf.write_function(f, 0.0)
    finally:
        x[:] = saved
        u1.x.array[:] /= MM
        p1.x.array[:] -= p0


def _write(folder, result):
    """Write the free-surface history (SI, module docstring), figures and fields (rank 0)."""
    folder.write_csv("free_surface_history.csv", result.data["history"],
                     free_surface.HISTORY_UNITS)
    if result.data["figure"] is not None:
        from fenicsvoid.deposition import figures

        figures.field_figures(result.data["figure"], folder)
        figures.profile_figure(result.data["figure"], folder.file("velocity_profiles.png"))
    if result.data["field_dir"] is not None:
        for path in Path(result.data["field_dir"]).iterdir():
            shutil.move(str(path), folder.file(path.name))
        shutil.rmtree(result.data["field_dir"], ignore_errors=True)
