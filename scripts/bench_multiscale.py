# SPDX-License-Identifier: MIT
"""Benchmark of the multiscale coupling: streamlines × initial angles per fidelity (issue 6).

For a macro flow (default: the analytic plane stagnation flow ``u = (εx, −εy)`` that turns a
downward inflow onto the substrate direction, scaled to the deposition numbers — Γ1 of width
5.08 mm at y = 9 mm, ε = 24 mm/s / 9 mm; or ``--flow poiseuille``; or ``--flow deposition``, the
main job's macro flow (``cases/lsam_multiscale.toml``, free surface computed); or
``--flow module:function``,
a function ``f(comm)`` returning any object with the macro-flow interface, e.g. the deposition
solver's flow) the benchmark measures

* the streamline stage: seeding + Dormand–Prince + sampling, wall time and evaluations;
* per fidelity, the wall time per streamline per initial angle: the Jeffery fast path, the
  Newtonian FEA by superposition (setup = mesh + factorisation reported separately), and, on one
  streamline and one angle with a coarse RK4 stride, the shear-thinning FEA (power law n = 0.5);
* the shear-thinning FEA from the response table (:mod:`fenicsvoid.coupling.gnf_response`,
  17 and 33 χ nodes): its build time, the time per streamline per angle on every streamline,
  and its difference from the direct outer Newton on the same streamline and stride;
* the error of the analytic (Jeffery) path against the FEA path on the feature streamlines
  (ψ4, ψc, ψ19): largest |ΔP_min,Jeffery − ΔP_min,FEA| over angles of the overall extremes, relative
  to |ΔP_min,FEA|, and the largest angle difference, for the dilute domain (R = 40a) and the
  effective domain m = 4 (R = 2a);
* scaling: the FEA ensemble on one rank (COMM_SELF, rank 0) against all ranks (split);
* the effective-domain chain on the fine mesh: θ_s(m) for m = 2.5 … 5 against Eq. 7.7 and m.

``--refinement-study 2,1.41,1 [--case lsam_multiscale_power_law]`` instead runs the main job
(the whole scene: free surface, streamlines, FEA on every streamline) with the case's macro
mesh sizes scaled by each factor and reports ψ1–ψ4 and ψ19–ψ22's minima per rung and their
change between rungs (:func:`refinement_study`).

``--lip-study 50,100,200`` instead runs the lip-refinement study of spec 07 §1.7 on the main
job's macro flow: for each lip mesh size h_corner = D/k (the contact point at h_corner/3, the
deposition default), the free-surface flow, the streamlines and the Jeffery path on every
streamline are recomputed, and the edge streamlines ψ1/ψN (the ones passing closest to the
lips) and the global minimum are reported with and without the nodes inside the D/20 corner
disks, together with the largest ‖L‖ sampled on each edge streamline (over all its nodes, and
over the nodes outside the two lip disks) and its closest approach to a lip. Minima that
converge under refinement are discretisation-independent; minima that grow like the stick-slip
stress (~ r^(−1/2) at the distance the streamline passes) are not.

Run from the tree root: ``mpirun -n 2 .venv/bin/python scripts/bench_multiscale.py [--out DIR]
[--flow NAME|module:function] [--streamlines N] [--quick] [--no-gnf] [--lip-study K1,K2,…]``. Writes
``DIR/bench_multiscale.json`` and ``DIR/bench_multiscale.png`` (rank 0) and prints a table.
"""

import argparse
import importlib
import json
import sys
import time
from pathlib import Path

from mpi4py import MPI

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from fenicsvoid import rheology  # noqa: E402
from fenicsvoid.coupling import analytic_flows as af  # noqa: E402
from fenicsvoid.coupling import effective_domain as ed  # noqa: E402
from fenicsvoid.coupling import ensemble, fibre_fem  # noqa: E402
from fenicsvoid.coupling import streamlines as sl  # noqa: E402

MU = 817.0


def make_flow(name, comm):
    if name == "stagnation":
        eps = 0.024 / 9e-3
        return af.LinearFlow.stagnation(eps, ((0.3e-3, 9e-3), (5.38e-3, 9e-3)), 16.585e-3,
                                        capillary_entrance_y=7.54e-3, nozzle_exit_y=1.2e-3,
                                        bounds=((0.0, 1.0), (0.0, 1.0)), print_speed=0.1016,
                                        comm=comm)
    if name == "poiseuille":
        return af.PoiseuilleChannel(5.08e-3, 0.024, 20e-3, viscosity=MU, comm=comm)
    if name == "deposition":       # the main job's macro flow (computed free surface)
        from fenicsvoid.deposition import scene as deposition

        return deposition.macro_flow(deposition.solve(main_case(), comm))
    module, _, func = name.partition(":")
    if not func:
        raise SystemExit(f"--flow: expected stagnation, poiseuille, deposition or module:function, "
                         f"found {name!r}")
    return getattr(importlib.import_module(module), func)(comm)


def main_case(**solver):
    """The main job's case (``cases/lsam_multiscale.toml``) with ``[solver]`` keys replaced."""
    import dataclasses

    from fenicsvoid import cases

    case = cases.load_case(Path(__file__).resolve().parent.parent / "cases"
                           / "lsam_multiscale.toml")
    if not solver:
        return case
    tables = dict(case.tables)
    tables["solver"] = dataclasses.replace(case.solver, **solver)
    return dataclasses.replace(case, tables=tables)


def lip_study(comm, divisors, n_lines, out):
    """Edge-streamline minima against the lip mesh size h_corner = D/k (spec 07 §1.7)."""
    from fenicsvoid.coupling import pressure_bounds as pb
    from fenicsvoid.coupling import scene as ms
    from fenicsvoid.deposition import scene as deposition

    rows = []
    for k in divisors:
        case = main_case()
        D = case.geometry.capillary_width
        case = main_case(h_corner=D / k, h_contact=D / (3 * k))
        cpu0 = time.process_time()
        sol, t_macro = timed(comm, lambda case=case: deposition.solve(case, comm))
        flow = deposition.macro_flow(sol)
        macro = deposition.summary_results(case, sol)
        corners = ms.singular_points(sol)
        radius = case.multiscale.corner_radius * D
        lines, t_sl = timed(comm, lambda flow=flow: sl.streamlines(flow, n_lines, strict=False))
        done = [ln for ln in lines if ln.status == "exit"]
        jef, t_j = timed(comm, lambda done=done: ensemble.fibre_ensemble(done, comm,
                                                                         viscosity=MU)[0])
        summ = {ln.label: pb.streamline_summary(h, ln, corners=corners, corner_radius=radius)
                for ln, h in zip(done, jef, strict=True)}
        cpu = comm.allreduce(time.process_time() - cpu0, op=MPI.SUM)
        edge = {}
        for ln in done:
            if ln.label not in ("psi1", f"psi{n_lines}"):
                continue
            r = summ[ln.label]
            _, dist = pb.corner_mask(ln.x, corners[:2], radius)  # distance to the two lips
            norm = np.linalg.norm(ln.L, axis=(1, 2))
            edge[ln.label] = {
                "p_fibre_min": r["p_fibre_min"], "min_in_corner": r["min_in_corner"],
                "corner_distance_at_min": r["corner_distance_at_min"],
                "p_fibre_min_outside_corners": r["p_fibre_min_outside_corners"],
                "lip_distance_min": float(dist.min()), "L_max": float(norm.max()),
                "L_max_outside_corners": float(norm[dist >= radius].max())
                if (dist >= radius).any() else None}
        allmin = min(summ.values(), key=lambda r: r["p_fibre_min"])
        outs = [r for r in summ.values() if r["p_fibre_min_outside_corners"] is not None]
        outmin = min(outs, key=lambda r: r["p_fibre_min_outside_corners"])
        rows.append({"h_corner_over_D": 1.0 / k, "dofs": macro["dofs"],
                     "free_surface_iterations": macro["free_surface_iterations"],
                     "kinematic_residual": macro["kinematic_residual"],
                     "max_shear_rate": macro["max_shear_rate"],
                     "max_shear_rate_outside_corners": macro["max_shear_rate_outside_corners"],
                     "streamlines_exit": len(done), "macro_time": t_macro,
                     "streamline_time": t_sl, "jeffery_time": t_j, "cpu_time": cpu,
                     "global_p_fibre_min": allmin["p_fibre_min"],
                     "global_min_streamline": allmin["label"],
                     "global_min_in_corner": allmin["min_in_corner"],
                     "global_p_fibre_min_outside_corners":
                         outmin["p_fibre_min_outside_corners"],
                     "global_min_outside_corners_streamline": outmin["label"],
                     "edge": edge})
        if comm.rank == 0:
            e = " ".join(f"{lab}: {v['p_fibre_min'] * 1e-6:.3f}/"
                         f"{(v['p_fibre_min_outside_corners'] or 0) * 1e-6:.3f} MPa "
                         f"(in corner {v['min_in_corner']}, ‖L‖max {v['L_max']:.0f}/"
                         f"{v['L_max_outside_corners'] or 0:.0f} 1/s, lip dist "
                         f"{v['lip_distance_min'] * 1e6:.0f} µm)" for lab, v in edge.items())
            print(f"h_corner = D/{k}: {macro['dofs']} dofs, macro {t_macro:.1f} s, global min "
                  f"{allmin['p_fibre_min'] * 1e-6:.3f} MPa ({allmin['label']}), outside corners "
                  f"{outmin['p_fibre_min_outside_corners'] * 1e-6:.3f} MPa "
                  f"({outmin['label']}); {e}; CPU {cpu:.0f} s", flush=True)
    if comm.rank == 0:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "bench_multiscale_lips.json").write_text(json.dumps(
            {"ranks": comm.size, "streamlines": n_lines, "study": rows}, indent=2,
            default=float))
    return rows


def refinement_study(comm, factors, case_name, out):
    """ψ1–ψ4 (and ψ19–ψ22) fibre minima of the main job under refinement of the macro mesh.

    Each rung scales the case's ``[solver]`` sizes (bulk, lips, surface, contact) by f and runs
    the multiscale scene (free surface, streamlines, FEA on every streamline); reported per
    rung: DOFs, the flux and kinematic measures of the free surface, every edge streamline's
    minimum with and without the corner disks, and the relative change between consecutive
    rungs (issue 16's target: the two finest within 3 %).
    """
    import dataclasses

    from fenicsvoid import cases
    from fenicsvoid.coupling import scene as ms

    base = cases.load_case(Path(__file__).resolve().parent.parent / "cases" / f"{case_name}.toml")
    keys = ("h_bulk", "h_corner", "h_surface", "h_contact")
    rows = []
    for f in factors:
        solver = dataclasses.replace(base.solver, **{k: getattr(base.solver, k) * f for k in keys
                                                     if getattr(base.solver, k)})
        case = dataclasses.replace(base, tables=dict(base.tables, solver=solver))
        res, t = timed(comm, lambda case=case: ms.run(case, comm))
        r = res.results
        dep = r["deposition"]
        lines = {row["label"]: row for row in r["streamlines"]}
        n = case.multiscale.n_streamlines
        edge = [f"psi{i}" for i in (1, 2, 3, 4, n - 3, n - 2, n - 1, n)]
        rows.append({"factor": f, "dofs": dep["dofs"], "time": t,
                     "free_surface_iterations": dep["free_surface_iterations"],
                     "section_flux_error_max": dep.get("section_flux_error_max"),
                     "kinematic_residual_max_outside_d50":
                         dep.get("kinematic_residual_max_outside_d50"),
                     "global_p_fibre_min": r["global_p_fibre_min"],
                     "global_p_fibre_min_outside_corners":
                         r["global_p_fibre_min_outside_corners"],
                     "p_fibre_min": {k: lines[k]["p_fibre_min"] for k in edge},
                     "p_fibre_min_outside_corners":
                         {k: lines[k]["p_fibre_min_outside_corners"] for k in edge}})
        say(comm, f"refinement f = {f}: {dep['dofs']} dofs, {t:.0f} s, "
                  + ", ".join(f"{k} {lines[k]['p_fibre_min'] * 1e-6:.3f}" for k in edge)
                  + " MPa")
    for prev, row in zip(rows[:-1], rows[1:], strict=True):
        row["change"] = {k: abs(row["p_fibre_min"][k] / prev["p_fibre_min"][k] - 1.0)
                         for k in row["p_fibre_min"]}
    if comm.rank == 0:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        (out / f"bench_multiscale_refinement_{case_name}.json").write_text(json.dumps(
            {"ranks": comm.size, "case": case_name, "study": rows}, indent=2, default=float))
        for row in rows[1:]:
            print(f"f = {row['factor']}: change against the coarser rung "
                  + ", ".join(f"{k} {100 * v:.1f} %" for k, v in row["change"].items()))
    return rows


def say(comm, message):
    """Progress line on rank 0 (the stages take minutes)."""
    if comm.rank == 0:
        print(f"[bench_multiscale] {message}", flush=True)


def timed(comm, fn):
    comm.Barrier()
    start = time.perf_counter()
    out = fn()
    return out, comm.allreduce(time.perf_counter() - start, op=MPI.MAX)


def compare(jef, fea):
    rel, dth = [], []
    for hj, hf in zip(jef, fea, strict=True):
        a, b = hj.dp_min.min(axis=1), hf.dp_min.min(axis=1)
        rel.append(float(np.max(np.abs(a - b) / np.abs(b))))
        dth.append(float(np.max(np.abs(hj.theta - hf.theta))))
    return {"dp_min_rel": rel, "theta_abs": dth}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="results/bench_multiscale")
    parser.add_argument("--flow", default="stagnation")
    parser.add_argument("--streamlines", type=int, default=22)
    parser.add_argument("--quick", action="store_true", help="coarse FEA meshes only")
    parser.add_argument("--no-gnf", action="store_true")
    parser.add_argument("--lip-study", default=None,
                        help="comma-separated k: lip mesh sizes h_corner = D/k (only this study)")
    parser.add_argument("--refinement-study", default=None,
                        help="comma-separated factors f of the main job's macro mesh sizes, "
                             "coarse to fine (only this study)")
    parser.add_argument("--case", default="lsam_multiscale",
                        help="bundled case of --refinement-study (lsam_multiscale or "
                             "lsam_multiscale_power_law)")
    args = parser.parse_args()
    comm = MPI.COMM_WORLD
    if args.refinement_study:
        refinement_study(comm, [float(f) for f in args.refinement_study.split(",")], args.case,
                         args.out)
        return
    if args.lip_study:
        lip_study(comm, [int(k) for k in args.lip_study.split(",")], args.streamlines, args.out)
        return
    rank0 = comm.rank == 0
    report = {"flow": args.flow, "ranks": comm.size, "streamlines": args.streamlines}

    flow, t_flow = timed(comm, lambda: make_flow(args.flow, comm))
    say(comm, f"macro flow {args.flow}: {t_flow:.1f} s")
    report["flow_time"] = t_flow
    lines, t_sl = timed(comm, lambda: sl.streamlines(flow, args.streamlines))
    say(comm, f"{len(lines)} streamlines: {t_sl:.1f} s")
    report["streamline_time"] = t_sl
    report["samples"] = [len(ln.t) for ln in lines]
    report["evaluations"] = [ln.trajectory.evaluations for ln in lines]
    report["residence_time"] = {ln.label: ln.residence_time for ln in lines}
    n_angles = 13
    n_lines = len(lines)

    jef, t_j = timed(comm, lambda: ensemble.fibre_ensemble(lines, comm, viscosity=MU)[0])
    report["jeffery_time_per_streamline_angle"] = t_j / (n_lines * n_angles)
    say(comm, f"Jeffery path, {n_lines} streamlines × {n_angles} angles: {t_j:.1f} s")

    sizes = fibre_fem.geometry.MeshSizes(tip=0.05, surface=0.2, far=1.0, growth=0.3) \
        if args.quick else fibre_fem.DEFAULT_SIZES
    feature = set(sl.feature_labels(args.streamlines).values())
    jef_f = [h for h in jef if h.label in feature]
    errors = {}
    for name, R in (("effective_m4", 2.0), ("dilute_R40a", 40.0)):
        s = sizes if R < 10 else fibre_fem.geometry.MeshSizes(
            tip=sizes.tip, surface=sizes.surface, far=3.0, growth=sizes.growth)
        fea = fibre_fem.FibreFEA(comm, radius_factor=R, sizes=s)
        paths, t_f = timed(comm, lambda fea=fea: [fea.along_streamline(ln, viscosity=MU)
                                                  for ln in lines if ln.label in feature])
        errors[name] = compare(jef_f, paths)
        errors[name].update({"dofs": fea.dofs, "setup_time": fea.setup_time,
                             "time_per_streamline_angle": t_f / (len(paths) * n_angles)})
        say(comm, f"FEA path {name} on the feature streamlines: {t_f:.1f} s "
                  f"(set-up {fea.setup_time:.1f} s, {fea.dofs} dofs)")
    report["fea"] = errors

    # scaling: FEA ensemble (m = 4) on one rank vs all ranks
    kw = {"fidelity": "fea", "viscosity": MU, "sizes": sizes, "radius_factor": 2.0}
    _, t_par = timed(comm, lambda: ensemble.fibre_ensemble(lines, comm, **kw))
    t_ser = None
    if rank0:
        start = time.perf_counter()
        ensemble.fibre_ensemble(lines, MPI.COMM_SELF, **kw)
        t_ser = time.perf_counter() - start
    report["fea_ensemble_time"] = {"ranks_1": comm.bcast(t_ser, root=0), f"ranks_{comm.size}":
                                   t_par}
    say(comm, f"FEA ensemble, all streamlines: {report['fea_ensemble_time']}")

    if not args.no_gnf:
        fea = fibre_fem.FibreFEA(comm, radius_factor=2.0, sizes=sizes)
        line = {ln.label: ln for ln in lines}["psi_c"]
        # n = 0.5 matched to μ = 817 Pa·s at the streamline's mean rate (same μ_ref as Newtonian)
        rate_ref = float(np.mean(line.gamma_dot))
        law = rheology.PowerLaw(consistency=MU * rate_ref ** 0.5, power_index=0.5,
                                regularisation_rate=1e-3 * rate_ref)
        stride = max(1, (len(line.t) - 1) // 20)
        newt = fea.along_streamline(line, theta0=[0.0], viscosity=MU, stride=stride)
        # warm-start and tolerance variants against the plain warm start at tight tolerances
        variants = {"plain": {"predictor": False},
                    "predictor": {"predictor": True},
                    "predictor_loose": {"predictor": True, "torque_tolerance": 1e-6,
                                        "options": {"snes_rtol": 1e-6, "snes_atol": 1e-8}}}
        report["gnf"] = {"rk4_steps": None, "dp_min_newtonian": float(newt.dp_min.min()),
                         "variants": {}}
        base = None
        for name, kw in variants.items():
            cpu0 = time.process_time()
            hist, t_g = timed(comm, lambda kw=kw: fea.along_streamline_gnf(
                line, law, theta0=[0.0], stride=stride, **kw))
            cpu = comm.allreduce(time.process_time() - cpu0, op=MPI.SUM)
            base = hist if base is None else base
            report["gnf"]["rk4_steps"] = len(hist.t) - 1
            report["gnf"]["variants"][name] = {
                "time_per_streamline_angle": t_g, "cpu_time": cpu,
                "snes_iterations": hist.info["snes_iterations"],
                "outer_iterations": hist.info["outer_iterations"], "solves": hist.info["solves"],
                "dp_min_gnf": float(hist.dp_min.min()),
                "theta_difference": float(np.max(np.abs(hist.theta - base.theta))),
                "dp_min_relative_difference": float(np.max(np.abs(hist.dp_min - base.dp_min))
                                                    / np.max(np.abs(base.dp_min)))}
            say(comm, f"GNF FEA variant {name}: {t_g:.1f} s")
        report["gnf"].update(report["gnf"]["variants"]["predictor"])
        # the response table (gnf_response): built once, then every streamline and angle
        for angles in (17, 33):
            table, t_tab = timed(comm, lambda angles=angles: ensemble.response_table(
                [line], comm, law, angles=angles, radius_factor=2.0, sizes=sizes)[0])
            semi = (42e-6, 7e-6)
            hist, t_p = timed(comm, lambda table=table: fibre_fem.along_streamline_table(
                line, table, theta0=[0.0], stride=stride, semi_axes=semi))
            full, t_full = timed(comm, lambda table=table: ensemble.fibre_ensemble(
                lines, comm, fidelity="fea_gnf_table", table=table)[0])
            report["gnf"]["variants"][f"table_{angles}"] = {
                "table_time": t_tab, "table_solves": table.solves,
                "table_rates": len(table.rates),
                "time_per_streamline_angle": t_p,
                "all_streamlines_time_per_streamline_angle": t_full / (n_lines * n_angles),
                "cpu_time": None, "snes_iterations": table.snes_iterations,
                "outer_iterations": table.outer_iterations, "solves": table.solves,
                "dp_min_gnf": float(hist.dp_min.min()),
                "theta_difference": float(np.max(np.abs(hist.theta - base.theta))),
                "dp_min_relative_difference": float(np.max(np.abs(hist.dp_min - base.dp_min))
                                                    / np.max(np.abs(base.dp_min)))}
            say(comm, f"GNF response table, {angles} angles: {t_tab:.1f} s to build, "
                      f"{t_full:.1f} s for all streamlines × {n_angles} angles")

    chain_m = (2.5, 3.0, 3.5, 4.0, 4.5, 5.0)
    chain, t_c = timed(comm, lambda: ed.effective_domain(comm, m_values=chain_m, sizes=sizes))
    chain["time"] = t_c
    say(comm, f"effective-domain chain, m = {chain_m}: {t_c:.1f} s")
    report["effective_domain"] = chain

    if rank0:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "bench_multiscale.json").write_text(json.dumps(report, indent=2, default=float))
        print(f"flow {args.flow}: {n_lines} streamlines in {t_sl:.3f} s "
              f"({sum(report['evaluations'])} point evaluations)")
        print(f"Jeffery: {report['jeffery_time_per_streamline_angle'] * 1e3:.3f} ms "
              f"per streamline per angle")
        for name, e in errors.items():
            print(f"FEA {name}: {e['dofs']} dofs, setup {e['setup_time']:.2f} s, "
                  f"{e['time_per_streamline_angle'] * 1e3:.2f} ms per streamline per angle; "
                  f"Jeffery vs FEA ΔP_min rel. {max(e['dp_min_rel']):.3g}, "
                  f"θ {max(e['theta_abs']):.3g} rad")
        print(f"FEA ensemble: {report['fea_ensemble_time']}")
        if "gnf" in report:
            g = report["gnf"]
            for name, v in g["variants"].items():
                cpu = "—" if v["cpu_time"] is None else f"{v['cpu_time']:.1f} s"
                print(f"GNF FEA n = 0.5 ({name}): {v['time_per_streamline_angle']:.3g} s wall, "
                      f"{cpu} CPU per streamline per angle ({g['rk4_steps']} RK4 "
                      f"steps, {v['solves']} solves, {v['outer_iterations']} outer, "
                      f"{v['snes_iterations']} SNES iterations), ΔP_min {v['dp_min_gnf']:.4g} Pa "
                      f"(Newtonian {g['dp_min_newtonian']:.4g} Pa); vs plain: θ "
                      f"{v['theta_difference']:.2g} rad, ΔP {v['dp_min_relative_difference']:.2g}")
        print(f"effective domain: θ_s {np.round(chain['theta_s'], 4).tolist()} vs (7.7) "
              f"{np.round(chain['theta_s_fit'], 4).tolist()}; m = {chain['domain_factor']:.3f} "
              f"(7.9: {chain['domain_factor_fit']:.3f})")
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(1, 2, figsize=(10, 4))
        m = np.linspace(2.5, 5.4, 50)
        ax[0].plot(m, ed.stall_angle_fit(m), "k-", label="Eq. 7.7")
        ths = [np.nan if v is None else v for v in chain["theta_s"]]
        ax[0].plot(chain_m, ths, "o", label="FEA (R = m a/2)")
        ax[0].axhline(chain["theta_FT"], color="C1", ls="--", label="θ_FT (Newton)")
        ax[0].set_xlabel("domain factor m")
        ax[0].set_ylabel("stall angle (rad)")
        ax[0].legend()
        for name, e in errors.items():
            ax[1].loglog([e["time_per_streamline_angle"]], [max(e["dp_min_rel"])], "o",
                         label=f"FEA {name}")
        ax[1].set_xlabel("FEA time per streamline per angle (s)")
        ax[1].set_ylabel("Jeffery vs FEA: rel. ΔP_min difference")
        ax[1].legend()
        fig.tight_layout()
        fig.savefig(out / "bench_multiscale.png", dpi=120)
    comm.Barrier()


if __name__ == "__main__":
    main()
