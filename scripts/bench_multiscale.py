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
* the error of the analytic (Jeffery) path against the FEA path on the feature streamlines
  (ψ4, ψc, ψ19): largest |ΔP_min,Jeffery − ΔP_min,FEA| over angles of the overall extremes, relative
  to |ΔP_min,FEA|, and the largest angle difference, for the dilute domain (R = 40a) and the
  effective domain m = 4 (R = 2a);
* scaling: the FEA ensemble on one rank (COMM_SELF, rank 0) against all ranks (split);
* the effective-domain chain on the fine mesh: θ_s(m) for m = 2.5 … 5 against Eq. 7.7 and m.

Run from the tree root: ``mpirun -n 2 .venv/bin/python scripts/bench_multiscale.py [--out DIR]
[--flow NAME|module:function] [--streamlines N] [--quick] [--no-gnf]``. Writes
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
        from fenicsvoid import cases
        from fenicsvoid.deposition import scene as deposition

        case = cases.load_case(Path(__file__).resolve().parent.parent / "cases"
                               / "lsam_multiscale.toml")
        return deposition.macro_flow(deposition.solve(case, comm))
    module, _, func = name.partition(":")
    if not func:
        raise SystemExit(f"--flow: expected stagnation, poiseuille, deposition or module:function, "
                         f"found {name!r}")
    return getattr(importlib.import_module(module), func)(comm)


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
    args = parser.parse_args()
    comm = MPI.COMM_WORLD
    rank0 = comm.rank == 0
    report = {"flow": args.flow, "ranks": comm.size, "streamlines": args.streamlines}

    flow = make_flow(args.flow, comm)
    lines, t_sl = timed(comm, lambda: sl.streamlines(flow, args.streamlines))
    report["streamline_time"] = t_sl
    report["samples"] = [len(ln.t) for ln in lines]
    report["evaluations"] = [ln.trajectory.evaluations for ln in lines]
    report["residence_time"] = {ln.label: ln.residence_time for ln in lines}
    n_angles = 13
    n_lines = len(lines)

    jef, t_j = timed(comm, lambda: ensemble.fibre_ensemble(lines, comm, viscosity=MU)[0])
    report["jeffery_time_per_streamline_angle"] = t_j / (n_lines * n_angles)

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

    if not args.no_gnf:
        fea = fibre_fem.FibreFEA(comm, radius_factor=2.0, sizes=sizes)
        line = {ln.label: ln for ln in lines}["psi_c"]
        # n = 0.5 matched to μ = 817 Pa·s at the streamline's mean rate (same μ_ref as Newtonian)
        rate_ref = float(np.mean(line.gamma_dot))
        law = rheology.PowerLaw(consistency=MU * rate_ref ** 0.5, power_index=0.5,
                                regularisation_rate=1e-3 * rate_ref)
        stride = max(1, (len(line.t) - 1) // 20)
        hist, t_g = timed(comm, lambda: fea.along_streamline_gnf(line, law, theta0=[0.0],
                                                                 stride=stride))
        newt = fea.along_streamline(line, theta0=[0.0], viscosity=MU, stride=stride)
        report["gnf"] = {"time_per_streamline_angle": t_g, "rk4_steps": len(hist.t) - 1,
                         "snes_iterations": hist.info["snes_iterations"],
                         "dp_min_gnf": float(hist.dp_min.min()),
                         "dp_min_newtonian": float(newt.dp_min.min())}

    chain_m = (2.5, 3.0, 3.5, 4.0, 4.5, 5.0)
    chain, t_c = timed(comm, lambda: ed.effective_domain(comm, m_values=chain_m, sizes=sizes))
    chain["time"] = t_c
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
            print(f"GNF FEA n = 0.5: {g['time_per_streamline_angle']:.1f} s per streamline "
                  f"per angle ({g['rk4_steps']} RK4 steps), ΔP_min {g['dp_min_gnf']:.4g} Pa vs "
                  f"Newtonian {g['dp_min_newtonian']:.4g} Pa")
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
