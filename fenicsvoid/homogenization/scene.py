# SPDX-License-Identifier: MIT
"""The ``scene = "rve"`` driver: voxel RVE → periodic FE homogenization (+ Mori–Tanaka) → files.

Steps: labels from ``[microstructure] voxels`` or ``[generator]`` (generated on rank 0 and
broadcast); the voxel mesh (:mod:`.voxel_mesh`); the six mechanical cases and the expansion case
(:mod:`.elasticity`); the three conduction cases (:mod:`.conduction`); post-processing by
:mod:`.effective` (constrained least squares C_eff, engineering constants, CTE, κ, density,
specific heat, scalar magnitudes); Mori–Tanaka (:mod:`.mori_tanaka`) with the same phases,
fractions, orientation and aspect ratios; optional void-free comparison and sub-volume dispersion.

Summary keys (issue 7 contract): ``C_eff`` (6×6, Pa), ``engineering_constants`` {E1, E2, E3, G12,
G13, G23, nu12, nu13, nu23}, ``cte`` (3×3, 1/K), ``conductivity`` (3×3, W/m/K), ``density``
(kg/m³), ``specific_heat`` (J/kg/K), ``mori_tanaka`` (the same keys), ``volume_fractions``,
``dofs``. Besides: ``C_full``, ``R2``, ``magnitudes`` (§2.11) and their matrix-normalised
values, ``solver`` (method, iterations, times), ``void_free`` and ``subvolumes`` when asked.

Choices the spec leaves open:

* ``C_eff`` is the orthotropic constrained fit of §2.6 (as in the text); ``cte`` uses its
  compliance (§2.8); ``C_full`` is reported too (E21).
* ``specific_heat`` is the mass-weighted value (E14: the volume-weighted eq. 4.53 is physically
  inconsistent); ``specific_heat_volume_weighted`` holds eq. 4.53 as printed. Void density 0.
* Voids: spec 04 §2.4 option A (soft phase C_v = r C_m, α_v = α_m, κ_v = r κ_m, r =
  ``[solver] void_stiffness_ratio``); Mori–Tanaka uses zero-stiffness spherical voids (§3.1).
* Mori–Tanaka inputs: ``[microstructure] orientation``/``aspect_ratio`` if given, else the
  hand-over's ``microstructure.json`` next to the labels (a_ij, weight-based aspect-ratio
  distribution as bins), else the generated fibres (a_ij of the placed fibres; the Weibull law
  of the generator as bins, or its fixed aspect ratio). Without any, MT is skipped with a note.
* Transversely isotropic phases are given in the global frame (their ``axis``); MT needs the
  fibre's local axis 1, so its stiffness is rotated to axis x for MT.
* ``void_free = true`` relabels void voxels as matrix (spec 04 §2.1 [impl]) and solves again.
* ``[output] fields = true`` writes ``fields.xdmf`` (+ ``fields.h5``) for ParaView, lengths in
  m: the cell ``phase`` index, and for the ε̂11 load case the periodic fluctuation
  ``fluctuation_11`` (m) and the cell-averaged ``von_mises_11`` (Pa); ``fields.json`` names
  the phases and units. ``phases.npy`` holds the phase labels (uint8).
"""

import json
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fenicsvoid import output, progress
from fenicsvoid import scratch as run_scratch
from fenicsvoid.homogenization import effective, tensors
from fenicsvoid.homogenization.conduction import solve_conduction
from fenicsvoid.homogenization.elasticity import ElasticPhase, soft_void, solve_mechanics
from fenicsvoid.homogenization.voxel_mesh import voxel_mesh

__all__ = ["run"]

CONTRACT = ("C_eff", "engineering_constants", "cte", "conductivity", "density",
            "specific_heat", "mori_tanaka", "volume_fractions", "dofs")
"""The summary keys issue 7 fixes."""

UNITS = {
    "C_eff": "Pa", "engineering_constants": "Pa (E, G), - (nu)", "cte": "1/K",
    "conductivity": "W/m/K", "density": "kg/m^3", "specific_heat": "J/kg/K",
    "mori_tanaka": "as the FE keys", "volume_fractions": "", "dofs": "",
    "C_full": "Pa", "R2": "", "magnitudes": "Pa (K, G, E), 1/K (alpha), W/m/K (kappa)",
    "normalised": "- (by the matrix, spec 04 §0)", "specific_heat_volume_weighted": "J/kg/K",
    "cte_full": "1/K", "conductivity_asymmetry": "", "solver": "s (times)",
    "voxel_shape": "voxel", "voxel_size": "m", "void_free": "as the FE keys",
    "subvolumes": "as the FE keys; xi in %", "generator": "",
}

_AXES = {"x": 0, "y": 1, "z": 2}


def phase_stiffness(table):
    """Voigt stiffness (6, 6) of a ``[materials.NAME]`` table, Pa (global frame)."""
    if not table.axis:
        return tensors.isotropic_stiffness(table.E, table.nu)
    return tensors.transversely_isotropic_stiffness(
        table.E, table.E_transverse, table.G_axial, table.nu, table.nu_transverse,
        axis=_AXES[table.axis])


def _tensor2(table, name):
    """Axial/transverse second-order tensor (cte or conductivity) of a phase table, (3, 3)."""
    axial = getattr(table, name)
    transverse = getattr(table, f"{name}_transverse")
    if not table.axis or transverse is None:
        return axial * np.eye(3)
    t = transverse * np.eye(3)
    t[_AXES[table.axis], _AXES[table.axis]] = axial
    return t


@dataclass
class RVEProperties:
    """Effective properties of one RVE (FE), in the summary's layout."""

    summary: dict
    fields: dict
    mech: object
    cond: object
    voxel_mesh: object = None


def homogenize(comm, labels, phase_tables, solver, *, voxel_size, keep_fields=False):
    """FE homogenization of a phase-index voxel array (spec 04 §2).

    Args:
        comm: MPI communicator.
        labels: phase indices (nx, ny, nz); index i has the material ``phase_tables[i]``
            (a ``RvePhaseTable``, or None for the soft void).
        phase_tables: list of (name, table or None).
        solver: the ``[solver]`` table.
        voxel_size: m.
        keep_fields: keep the fields for the figures.

    Returns:
        :class:`RVEProperties`.
    """
    present = np.bincount(labels.ravel(), minlength=len(phase_tables))
    fractions = present / labels.size
    matrix = next(t for n, t in phase_tables if n == "matrix")
    mat_phase = ElasticPhase(phase_stiffness(matrix), _tensor2(matrix, "cte"))
    elastic, kappa, rho, cp = [], [], [], []
    for name, table in phase_tables:
        if name == "void":
            elastic.append(soft_void(mat_phase, solver.void_stiffness_ratio))
            kappa.append(solver.void_stiffness_ratio * _tensor2(matrix, "conductivity"))
            rho.append(0.0)
            cp.append(0.0)
        else:
            elastic.append(ElasticPhase(phase_stiffness(table), _tensor2(table, "cte")))
            kappa.append(_tensor2(table, "conductivity"))
            rho.append(table.density)
            cp.append(table.specific_heat)
    with progress.stage(f"voxel mesh of {' × '.join(map(str, labels.shape))} voxels"):
        vm = voxel_mesh(comm, labels, voxel_size=voxel_size, cell=solver.cell,
                        n_phases=len(phase_tables))
    options = dict(solver.petsc_options)
    with progress.stage("elasticity: six strains and ΔT"):
        mech = solve_mechanics(vm, elastic, degree=solver.degree, method=solver.method,
                               rtol=solver.rtol, options=options, strain=solver.strain,
                               delta_T=solver.delta_T, keep_fields=keep_fields)
    progress.log.info("elasticity: %d dofs, %s, iterations %s", mech.dofs, mech.method,
                      mech.iterations)
    with progress.stage("conduction: three gradients"):
        cond = solve_conduction(vm, kappa, degree=solver.degree, method=solver.method,
                                rtol=solver.rtol, options=options)
    fit = effective.fit_stiffness(mech.stress, mech.strain)
    _, alpha = effective.cte_from_stress(mech.thermal_stress, mech.delta_T, fit["C"])
    _, alpha_full = effective.cte_from_stress(mech.thermal_stress, mech.delta_T, fit["C_full"])
    k_eff, asym = effective.conductivity_from_flux(cond.flux, cond.gradient)
    rho_eff = effective.density(fractions, rho)
    cp_mass = effective.specific_heat(fractions, cp, rho) if rho_eff > 0 else float("nan")
    summary = {
        "C_eff": fit["C"], "engineering_constants": tensors.engineering_constants(fit["C"]),
        "cte": alpha, "conductivity": k_eff, "density": rho_eff, "specific_heat": cp_mass,
        "specific_heat_volume_weighted": effective.specific_heat(fractions, cp),
        "volume_fractions": {n: float(f) for (n, _), f in zip(phase_tables, fractions,
                                                              strict=True)},
        "dofs": {"displacement": mech.dofs, "temperature": cond.dofs,
                 "slaves_displacement": mech.slaves, "slaves_temperature": cond.slaves},
        "C_full": fit["C_full"], "R2": fit["R2"], "cte_full": alpha_full,
        "conductivity_asymmetry": asym,
        "magnitudes": effective.scalar_magnitudes(fit["C"], alpha, k_eff),
        "solver": {"elastic": {"method": mech.method, "iterations": mech.iterations,
                               "times": mech.times},
                   "conduction": {"method": cond.method, "iterations": cond.iterations,
                                  "times": cond.times}},
    }
    return RVEProperties(summary, mech.fields, mech, cond, vm)


def _normalised(summary, matrix_table):
    """Matrix-normalised values (spec 04 §0): C̄_mn entry-wise, Ē, Ḡ, ν̄, ᾱ, κ̄."""
    C_m = phase_stiffness(matrix_table)
    ec_m = tensors.engineering_constants(C_m)
    mag = summary["magnitudes"]
    mag_m = effective.scalar_magnitudes(C_m, _tensor2(matrix_table, "cte"),
                                        _tensor2(matrix_table, "conductivity"))
    return {"C_eff": effective.normalise_by_matrix(np.asarray(summary["C_eff"]), C_m),
            "engineering_constants": {k: v / ec_m[k] for k, v in
                                      summary["engineering_constants"].items()},
            "cte_diagonal": np.diag(summary["cte"]) / matrix_table.cte,
            "conductivity_diagonal": np.diag(summary["conductivity"]) / matrix_table.conductivity,
            "E_eff": mag["E"] / mag_m["E"], "alpha_eff": mag["alpha"] / mag_m["alpha"],
            "kappa_eff": mag["kappa"] / mag_m["kappa"]}


def _mori_tanaka(phase_tables, fractions, a2, bins, closure):
    """Mori–Tanaka with the FE phases (spec 04 §3), in the summary's layout."""
    from fenicsvoid.homogenization import mori_tanaka as mt

    tables = dict(phase_tables)
    m = tables["matrix"]
    matrix = mt.Phase(fraction=fractions.get("matrix", 0.0), stiffness=phase_stiffness(m),
                      cte=_tensor2(m, "cte"), conductivity=_tensor2(m, "conductivity"),
                      name="matrix")
    inclusions = []
    ar, w = bins
    if fractions.get("fibre", 0.0) > 0:
        f = tables["fibre"]
        C, cte, kap = phase_stiffness(f), _tensor2(f, "cte"), _tensor2(f, "conductivity")
        if f.axis and f.axis != "x":  # MT's local axis 1 is the fibre axis
            R = np.eye(3)[:, [_AXES[f.axis], (_AXES[f.axis] + 1) % 3, (_AXES[f.axis] + 2) % 3]]
            C = tensors.rotate_stiffness(C, R.T)
            cte, kap = R.T @ cte @ R, R.T @ kap @ R
        inclusions.append(mt.Phase(fraction=fractions["fibre"], stiffness=C, cte=cte,
                                   conductivity=kap, aspect_ratio=ar, weights=w, name="fibre"))
    if fractions.get("void", 0.0) > 0:
        inclusions.append(mt.void_phase(fractions["void"]))
    res = mt.mori_tanaka(matrix, inclusions, np.asarray(a2, float), closure=closure)
    out = res.as_summary()
    rho = [tables[n].density if n != "void" else 0.0 for n in fractions]
    cp = [tables[n].specific_heat if n != "void" else 0.0 for n in fractions]
    frac = list(fractions.values())
    out["density"] = effective.density(frac, rho)
    out["specific_heat"] = effective.specific_heat(frac, cp, rho)
    out["magnitudes"] = effective.scalar_magnitudes(res.stiffness, res.cte, res.conductivity)
    out["orientation_tensor"] = np.asarray(a2).tolist()
    out["aspect_ratio_bins"] = {"aspect_ratio": np.asarray(ar).tolist(),
                                "weights": np.asarray(w).tolist()}
    return out


def _mt_inputs(case, micro_info):
    """(a2, (aspect ratios, weights), note) for Mori–Tanaka, or (None, None, note)."""
    from fenicsvoid.homogenization import mori_tanaka as mt

    m = case.microstructure
    a2 = m.orientation if m.orientation is not None else micro_info.get("orientation_tensor")
    if m.aspect_ratio > 0:
        if m.aspect_ratio_shape > 0:
            bins = mt.weibull_bins(m.aspect_ratio_shape, m.aspect_ratio)
        else:
            bins = (np.array([m.aspect_ratio]), np.ones(1))
    else:
        bins = micro_info.get("bins")
    if a2 is None or bins is None or not np.all(np.isfinite(np.asarray(a2, float))):
        return None, None, ("Mori–Tanaka skipped: no fibre orientation tensor and aspect ratio "
                            "(give [microstructure] orientation and aspect_ratio)")
    return a2, bins, None


def _handover_info(case):
    """Orientation tensor and aspect-ratio bins from the hand-over microstructure.json, if any."""
    path = Path(case.microstructure.voxels)
    if not path.is_absolute():
        path = Path(case.path).resolve().parent / path
    meta = path.parent / "microstructure.json"
    if not meta.is_file():
        return {}
    doc = json.loads(meta.read_text())
    info = {}
    if doc.get("orientation_tensor") is not None:
        info["orientation_tensor"] = doc["orientation_tensor"]
    dist = doc.get("aspect_ratio_distribution") or {}
    r, w = np.asarray(dist.get("r", []), float), np.asarray(dist.get("w", []), float)
    if r.size and w.size == r.size and w.sum() > 0:
        keep = r > 0
        info["bins"] = (r[keep], w[keep] / w[keep].sum())
    return info


def _labels_and_info(case, comm):
    """Phase-index labels (rank 0 generates, all receive), the phase list and MT inputs."""
    m = case.microstructure
    label_map = m.label_map
    if m.voxels:
        raw = None
        if comm.rank == 0:
            from fenicsvoid.homogenization.case import load_rve_labels

            raw = load_rve_labels(case)
        raw = comm.bcast(raw, root=0)
        info = comm.bcast(_handover_info(case) if comm.rank == 0 else None, root=0)
        gen_info = None
    else:
        from fenicsvoid.homogenization import generator

        params = case.generator.parameters(m.voxel_size)

        def compute():
            return generator.generate(params)

        ms, shared = output.compute_on_root(comm, compute, shared=lambda r: (
            r.labels, r.orientation_tensor, r.aspect_ratio_mean, r.volume_fractions,
            r.fibres.shape[0], r.attempts))
        raw, a2, ar_mean, fractions, n_fibres, attempts = shared
        label_map = {0: "matrix", 1: "fibre", 2: "void"}
        info = {"orientation_tensor": a2}
        if params.aspect_ratio_shape > 0:
            from fenicsvoid.homogenization import mori_tanaka as mt

            info["bins"] = mt.weibull_bins(params.aspect_ratio_shape, params.aspect_ratio,
                                           a_max=max(params.max_length or min(params.shape), 1.0)
                                           / params.fibre_diameter)
        else:
            info["bins"] = (np.array([params.aspect_ratio]), np.ones(1))
        gen_info = {"fibre_count": n_fibres, "attempts": attempts,
                    "orientation_tensor_placed": np.asarray(a2).tolist(),
                    "aspect_ratio_mean_placed": ar_mean, "volume_fractions": fractions}
    names = [n for n in ("matrix", "fibre", "void") if n in label_map.values()]
    phases = np.zeros(raw.shape, dtype=np.int32)
    for value, name in label_map.items():
        phases[raw == value] = names.index(name)
    return phases.astype(np.int32), names, info, gen_info


def run(case, comm, scratch=None):
    """Run an rve case (collective over ``comm``; rank 0 writes).

    Args:
        case: validated :class:`fenicsvoid.cases.Case` with ``scene = "rve"``.
        comm: MPI communicator.
        scratch: folder for the field files (``[output] fields``) until the result's writer
            moves them (the same path on every rank; the CLI's scratch folder). None: a
            private temporary folder, removed when the result is.

    Returns:
        :class:`fenicsvoid.output.Result`.

    Raises:
        RuntimeError: a generator, mesh or solver failure, on every rank.
    """
    with progress.stage("microstructure"):
        phases, names, info, gen_info = _labels_and_info(case, comm)
    tables = [(n, getattr(case.materials, n) if n != "void" else None) for n in names]
    voxel_size = case.microstructure.voxel_size
    keep = case.output.figures or case.output.fields
    fe = homogenize(comm, phases, tables, case.solver, voxel_size=voxel_size, keep_fields=keep)
    res = dict(fe.summary)
    notes = [f"voids: soft phase, E_v = {case.solver.void_stiffness_ratio:g} E_m (spec 04 §2.4 "
             "option A)" if "void" in names else "no void phase",
             "C_eff: orthotropic constrained least squares (eqs. 4.8–4.18), global frame (E21); "
             "C_full is the unconstrained fit",
             "specific_heat: mass-weighted (E14); specific_heat_volume_weighted is eq. 4.53"]
    matrix_table = case.materials.matrix
    res["normalised"] = _normalised(res, matrix_table)
    fractions = res["volume_fractions"]
    res["mori_tanaka"] = None
    if case.microstructure.mori_tanaka:
        a2, bins, note = _mt_inputs(case, info)
        if a2 is None:
            notes.append(note)
        else:
            with progress.stage("Mori–Tanaka"):
                _, mt_res = output.compute_on_root(
                    comm, lambda: _mori_tanaka(tables, fractions, a2, bins,
                                               case.microstructure.closure))
            mt_res["normalised"] = _normalised(mt_res, matrix_table)
            res["mori_tanaka"] = mt_res
    if case.microstructure.void_free and "void" in names:
        solid = np.where(phases == names.index("void"), names.index("matrix"), phases)
        with progress.stage("void-free RVE"):
            vf = homogenize(comm, solid.astype(np.int32), tables, case.solver,
                            voxel_size=voxel_size).summary
        vf["normalised"] = _normalised(vf, matrix_table)
        res["void_free"] = {k: vf[k] for k in (*CONTRACT[:6], "volume_fractions", "magnitudes",
                                               "normalised")}
    if case.microstructure.subvolumes > 1:
        with progress.stage(f"{case.microstructure.subvolumes}³ sub-volumes"):
            res["subvolumes"] = _subvolumes(comm, phases, tables, case, matrix_table)
    res["voxel_shape"] = list(phases.shape)
    res["voxel_size"] = voxel_size
    if gen_info is not None:
        res["generator"] = gen_info
    figure = _figure_data(comm, fe, phases, names) if keep else None
    if figure is not None:
        figure["strain"] = case.solver.strain
    field_dir, private = None, False
    if case.output.fields:
        with progress.stage("fields for ParaView"):
            field_dir, private = run_scratch.field_folder(comm, scratch)
            try:
                _write_fields(fe, names, field_dir)
            except BaseException:
                if private and comm.rank == 0:
                    shutil.rmtree(field_dir, ignore_errors=True)
                raise
    units = {k: UNITS[k] for k in res}
    result = output.Result(output._plain(res), units, notes,
                           {"figure": figure, "figures": case.output.figures,
                            "field_dir": None if field_dir is None else str(field_dir)}, _write)
    if private:
        run_scratch.remove_with(result, field_dir, comm)
    return result


def _subvolumes(comm, phases, tables, case, matrix_table):
    """FE on the n³ sub-cubes and the dispersion ξ = σ/μ of E_eff, α_eff, κ_eff (§2.12)."""
    n = case.microstructure.subvolumes
    blocks = effective.subvolumes(phases, n)
    rows = []
    for block in progress.steps(blocks, "sub-volume"):
        block = np.ascontiguousarray(block, dtype=np.int32)
        s = homogenize(comm, block, tables, case.solver,
                       voxel_size=case.microstructure.voxel_size).summary
        norm = _normalised(s, matrix_table)
        rows.append({"E_eff": norm["E_eff"], "alpha_eff": norm["alpha_eff"],
                     "kappa_eff": norm["kappa_eff"], "volume_fractions": s["volume_fractions"]})
    out = {"n": n, "count": len(rows), "instances": rows}
    for key in ("E_eff", "alpha_eff", "kappa_eff"):
        values = np.array([r[key] for r in rows])
        out[f"xi_{key}"] = 100.0 * effective.dispersion(values) if len(values) > 1 else None
        out[f"mean_{key}"] = float(values.mean())
    return out


def _write_fields(fe, names, directory):
    """The RVE's fields for ParaView in ``fields.xdmf``, lengths in m (collective).

    ``phase`` (DG0: the index into ``names``, which ``fields.json`` lists), and for the ε̂11
    load case (unit ``[solver] strain`` along x1, the others zero) the periodic fluctuation
    ``fluctuation_11`` (m; P1, interpolated if the solve was of higher degree) and the von Mises
    stress ``von_mises_11`` (Pa, cell average).
    """
    from dolfinx import fem, io

    from fenicsvoid import compat

    u, vm_stress = fe.fields.get("fluctuation_11"), fe.fields.get("von_mises_11")
    mesh = vm_stress.function_space.mesh
    vm = fe.voxel_mesh
    length = vm.voxel_size / vm.h  # m per mesh unit: the longest edge is 1
    Q = vm_stress.function_space
    phase = fem.Function(Q, name="phase")
    dofs = compat.cell_dofs(Q)[:, 0]
    phase.x.array[dofs] = vm.phase.astype(float)
    phase.x.scatter_forward()
    V1 = compat.function_space(mesh, 1, shape=(3,))
    u1 = fem.Function(V1, name="fluctuation_11")
    u1.interpolate(u)
    u1.x.array[:] *= length
    vm_stress.name = "von_mises_11"
    x = mesh.geometry.x
    saved = x.copy()
    try:
        x[:] *= length
        with io.XDMFFile(mesh.comm, str(Path(directory) / "fields.xdmf"), "w") as xdmf:
            xdmf.write_mesh(mesh)
            for f in (phase, u1, vm_stress):
                xdmf.write_function(f, 0.0)
    finally:
        x[:] = saved
    if mesh.comm.rank == 0:
        (Path(directory) / "fields.json").write_text(json.dumps({
            "file": "fields.xdmf", "phases": dict(enumerate(names)),
            "fields": {"phase": "", "fluctuation_11": "m", "von_mises_11": "Pa"},
            "load_case": "strain ε̂11 = [solver] strain, the other components and ΔT zero",
            "lengths": "m"}, indent=2) + "\n")


def _figure_data(comm, fe, phases, names):
    """Gather the cell-wise von Mises stress of case 11 into a voxel array on rank 0."""
    from dolfinx import mesh as dmesh

    vm_field = fe.fields.get("von_mises_11")
    if vm_field is None:
        return None
    domain = vm_field.function_space.mesh
    n_owned = domain.topology.index_map(3).size_local
    mid = dmesh.compute_midpoints(domain, 3, np.arange(n_owned, dtype=np.int32))
    from fenicsvoid import compat

    dofs = compat.cell_dofs(vm_field.function_space)[:n_owned, 0]
    values = vm_field.x.array[dofs]
    mid, values = comm.gather(mid, root=0), comm.gather(values, root=0)
    if comm.rank != 0:
        return None
    mid, values = np.concatenate(mid), np.concatenate(values)
    h = 1.0 / max(phases.shape)
    idx = np.clip(np.floor(mid / h).astype(int), 0, np.array(phases.shape) - 1)
    stress = np.zeros(phases.shape)
    # tetrahedra: 6 cells per voxel, averaged
    count = np.zeros(phases.shape)
    np.add.at(stress, (idx[:, 0], idx[:, 1], idx[:, 2]), values)
    np.add.at(count, (idx[:, 0], idx[:, 1], idx[:, 2]), 1.0)
    return {"phases": phases, "names": names, "von_mises_11": stress / np.maximum(count, 1)}


def _write(folder, result):
    """Write the figures, the labels and the fields into a :class:`ResultsFolder` (rank 0)."""
    r = result.results
    if result.data.get("field_dir") is not None:
        for path in Path(result.data["field_dir"]).iterdir():
            shutil.move(str(path), folder.file(path.name))
        shutil.rmtree(result.data["field_dir"], ignore_errors=True)
    if result.data["figure"] is not None:
        np.save(folder.file("phases.npy"), result.data["figure"]["phases"].astype(np.uint8))
    if not result.data["figures"] or result.data["figure"] is None:
        return
    from fenicsvoid.homogenization import figures

    fig = result.data["figure"]
    figures.microstructure_figure(fig["phases"], fig["names"], folder.file("microstructure.png"))
    figures.stress_slice_figure(fig["von_mises_11"], fig["phases"],
                                folder.file("stress_slice.png"), names=fig["names"],
                                strain=fig.get("strain"))
    if r.get("mori_tanaka") is not None:
        figures.comparison_figure(r["normalised"], r["mori_tanaka"]["normalised"],
                                  folder.file("fea_vs_mori_tanaka.png"))
