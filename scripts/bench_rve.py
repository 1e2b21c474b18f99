# SPDX-License-Identifier: MIT
"""Benchmark of the periodic-RVE FE homogenization (issue 7): speed against error.

Ladder of N³ voxel RVEs (default 16, 24, 32, 48, 64) holding one centred sphere of volume
fraction c = 0.1 (fibre properties in ABS, Table 4.1), and for each rung all ten load cases: six
mechanical, the thermal-expansion case and three conduction cases, on one matrix per physics
(assembled once, solver set up once). Reported per rung: dofs, constraint/assembly/setup/solve
times, CG iterations, peak resident memory (max over ranks), and the error of the Hill K, G,
E_eff, α_eff and κ_eff against the finest rung and against the dilute-sphere closed forms
(Mori–Tanaka, Maxwell–Garnett; spec 04 V9). ``--tets`` adds P1 tetrahedra (6 per voxel) and
``--p2`` P2 tetrahedra on the same voxels; ``--rtol-study N`` measures the change of C_eff with
the CG tolerance (1e-4 … 1e-12) at one size, which is what justifies the default rtol.
The load cases of one matrix are solved together by block CG; ``--sequential`` solves them
one by one, ``--compare-sequential`` runs both and records the change of C_eff, α_eff, κ_eff.
Each row records wall time, CPU time (summed over ranks and the largest rank's) and the
machine's hypervisor steal over the rung (``/proc/stat``), which on a shared VM inflates the
wall time but not the CPU time.

Usage: ``mpirun -n 2 .venv/bin/python scripts/bench_rve.py [--sizes 16 24 32 48 64]
[--tets] [--p2] [--rtol 1e-4] [--rtol-study 32] [--sequential | --compare-sequential]
[--out DIR]``. Writes ``bench_rve.json`` and
``bench_rve.png``.
"""

import argparse
import json
import resource
import time
from pathlib import Path

from mpi4py import MPI

import numpy as np

from fenicsvoid.clock import cpu_ticks
from fenicsvoid.homogenization import bounds, effective, generator, tensors
from fenicsvoid.homogenization.conduction import solve_conduction
from fenicsvoid.homogenization.elasticity import ElasticPhase, solve_mechanics
from fenicsvoid.homogenization.periodic import default_rtol
from fenicsvoid.homogenization.voxel_mesh import voxel_mesh

MATRIX = ElasticPhase.isotropic(2.55e9, 0.35, 90.1e-6)
FIBRE = ElasticPhase.isotropic(230e9, 0.20, -0.61e-6)
KAPPA = [0.175, 3.06]


def _steal(comm, before):
    """Steal seconds (all CPUs) and steal fraction of all CPU ticks since ``before`` (rank 0)."""
    import os

    after = cpu_ticks() if comm.rank == 0 else None
    out = None
    if before is not None and after is not None:
        d_steal, d_total = after[0] - before[0], after[1] - before[1]
        out = {"steal_s": d_steal / os.sysconf("SC_CLK_TCK"),
               "steal_fraction": d_steal / d_total if d_total else 0.0}
    return comm.bcast(out, root=0)


def _peak_mb(comm):
    return comm.allreduce(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, op=MPI.MAX)


def _progress(comm, text):
    """One progress line on rank 0 (a 128³ rung runs for half an hour)."""
    if comm.rank == 0:
        print(f"  {text}", flush=True)


def rung(comm, n, *, cell="hexahedron", degree=1, rtol=None, fraction=0.1, block=True):
    """All ten load cases on an n³ sphere RVE; timings, iterations and effective moduli."""
    labels = generator.centred_sphere(n, fraction).astype(np.int32)
    c = float(labels.mean())
    ticks = cpu_ticks() if comm.rank == 0 else None
    c0 = time.process_time()
    t0 = time.perf_counter()
    vm = voxel_mesh(comm, labels, cell=cell)
    t_mesh = comm.allreduce(time.perf_counter() - t0, op=MPI.MAX)
    _progress(comm, f"{n}³ {cell}: mesh {t_mesh:.1f} s, peak {_peak_mb(comm):.0f} MB per rank; "
                    f"elasticity (7 load cases) ...")
    t0 = time.perf_counter()
    c1 = time.process_time()
    mech = solve_mechanics(vm, [MATRIX, FIBRE], degree=degree, method="cg", rtol=rtol,
                           block=block)
    t_mech = comm.allreduce(time.perf_counter() - t0, op=MPI.MAX)
    cpu_mech = comm.allreduce(time.process_time() - c1, op=MPI.SUM)
    _progress(comm, f"{n}³ {cell}: elasticity {t_mech:.1f} s ({max(mech.iterations)} "
                    f"iterations), peak {_peak_mb(comm):.0f} MB per rank; conduction ...")
    t0 = time.perf_counter()
    c1 = time.process_time()
    cond = solve_conduction(vm, KAPPA, degree=degree, method="cg", rtol=rtol, block=block)
    t_cond = comm.allreduce(time.perf_counter() - t0, op=MPI.MAX)
    cpu_cond = comm.allreduce(time.process_time() - c1, op=MPI.SUM)
    cpu_rank = time.process_time() - c0
    cpu = comm.allreduce(cpu_rank, op=MPI.SUM)
    cpu_max = comm.allreduce(cpu_rank, op=MPI.MAX)
    steal = _steal(comm, ticks)
    fit = effective.fit_stiffness(mech.stress, mech.strain)
    _, alpha = effective.cte_from_stress(mech.thermal_stress, mech.delta_T, fit["C_full"])
    kappa, _ = effective.conductivity_from_flux(cond.flux, cond.gradient)
    mag = effective.scalar_magnitudes(fit["C_full"], alpha, kappa)
    Km, Gm = tensors.isotropic_moduli(MATRIX.stiffness)
    Ki, Gi = tensors.isotropic_moduli(FIBRE.stiffness)
    K_mt, G_mt = bounds.dilute_spheres(Km, Gm, Ki, Gi, c)
    k_mg = bounds.maxwell_garnett(KAPPA[0], KAPPA[1], c)
    rtol = default_rtol(rtol, block)
    return {"n": n, "cell": cell, "degree": degree, "rtol": rtol, "c": c, "block": block,
            "dofs_displacement": mech.dofs, "dofs_temperature": cond.dofs,
            "mesh_s": t_mesh, "elastic_s": t_mech, "conduction_s": t_cond,
            "total_s": t_mesh + t_mech + t_cond, "cpu_s_all_ranks": cpu,
            "cpu_s_max_rank": cpu_max, "cpu_elastic_s_all_ranks": cpu_mech,
            "cpu_conduction_s_all_ranks": cpu_cond, "steal": steal,
            "elastic_times": mech.times,
            "conduction_times": cond.times, "iterations_elastic": mech.iterations,
            "iterations_conduction": cond.iterations, "peak_rss_mb": _peak_mb(comm),
            "C_full": fit["C_full"].tolist(), "K": mag["K"], "G": mag["G"], "E": mag["E"],
            "alpha": mag["alpha"], "kappa": mag["kappa"],
            "error_vs_mori_tanaka": {"K": mag["K"] / K_mt - 1, "G": mag["G"] / G_mt - 1,
                                     "kappa": mag["kappa"] / k_mg - 1}}


def change(row, ref):
    """Change of C_eff, α_eff and κ_eff of ``row`` against ``ref`` (two :func:`rung` rows).

    ``C_change`` is the largest entry change relative to max|C|, ``C_change_entrywise`` the
    largest relative change of the nine orthotropic entries (each against itself).
    """
    ref_C = np.array(ref["C_full"])
    mask = np.zeros((6, 6), bool)
    mask[:3, :3] = True
    mask[3, 3] = mask[4, 4] = mask[5, 5] = True
    dC = np.abs(np.array(row["C_full"]) - ref_C)
    return {"C_change": float(dC.max() / np.abs(ref_C).max()),
            "C_change_entrywise": float((dC[mask] / np.abs(ref_C[mask])).max()),
            "alpha_change": abs(row["alpha"] / ref["alpha"] - 1),
            "kappa_change": abs(row["kappa"] / ref["kappa"] - 1)}


def rtol_study(comm, n, rtols=(1e-4, 3e-5, 1e-5, 3e-6, 1e-6, 1e-8, 1e-10, 1e-12), block=True):
    """Change of C_eff, α_eff and κ_eff against rtol = 1e-12 (:func:`change`)."""
    rows = [rung(comm, n, rtol=r, block=block) for r in rtols]
    return [{"rtol": r["rtol"], "block": block, "elastic_s": r["elastic_s"],
             "cpu_elastic_s_all_ranks": r["cpu_elastic_s_all_ranks"],
             "iterations": r["iterations_elastic"], **change(r, rows[-1])} for r in rows]


def _plot(rows, path):
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for cell in sorted({(r["cell"], r["degree"]) for r in rows}):
        sel = [r for r in rows if (r["cell"], r["degree"]) == cell]
        label = f"{cell[0]} P{cell[1]}"
        axes[0].loglog([r["total_s"] for r in sel],
                       [abs(r["error_vs_mori_tanaka"]["G"]) for r in sel], "o-",
                       label=f"{label}: |G/G_MT − 1|")
        axes[0].loglog([r["total_s"] for r in sel],
                       [abs(r["error_vs_mori_tanaka"]["K"]) for r in sel], "s--",
                       label=f"{label}: |K/K_MT − 1|")
        axes[1].loglog([r["dofs_displacement"] for r in sel], [r["total_s"] for r in sel], "o-",
                       label=f"{label}: all 10 cases")
    axes[0].set_xlabel("wall time, s (10 load cases)")
    axes[0].set_ylabel("error against Mori–Tanaka (dilute sphere)")
    axes[1].set_xlabel("displacement dofs")
    axes[1].set_ylabel("wall time, s")
    for ax in axes:
        ax.legend(fontsize=7)
        ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _print(comm, row):
    if comm.rank != 0:
        return
    e, st = row["error_vs_mori_tanaka"], row["steal"] or {"steal_fraction": float("nan")}
    print(f"{row['cell'][:3]} P{row['degree']} N={row['n']:3d} "
          f"{'block' if row['block'] else 'seq'} dofs={row['dofs_displacement']:8d} "
          f"total {row['total_s']:7.1f} s, cpu {row['cpu_s_all_ranks']:7.1f} s (max rank "
          f"{row['cpu_s_max_rank']:6.1f}), steal {100 * st['steal_fraction']:4.1f} % "
          f"(elastic {row['elastic_s']:6.1f} s / cpu {row['cpu_elastic_s_all_ranks']:6.1f}, "
          f"conduction {row['conduction_s']:5.1f}) its {max(row['iterations_elastic'])}"
          f"/{max(row['iterations_conduction'])} RSS {row['peak_rss_mb']:7.0f} MB | "
          f"vs MT: K {100 * e['K']:+.2f} % G {100 * e['G']:+.2f} % "
          f"κ {100 * e['kappa']:+.2f} %", flush=True)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[16, 24, 32, 48, 64])
    parser.add_argument("--tets", action="store_true", help="also P1 tetrahedra")
    parser.add_argument("--p2", action="store_true", help="also P2 tetrahedra (small sizes)")
    parser.add_argument("--rtol", type=float, default=None,
                        help="CG tolerance (default 1e-4 block CG, 1e-6 one CG per case)")
    parser.add_argument("--rtol-study", type=int, default=0, metavar="N")
    parser.add_argument("--quick", action="store_true", help="sizes 16 24 only")
    parser.add_argument("--sequential", action="store_true",
                        help="one CG per right-hand side instead of block CG")
    parser.add_argument("--compare-sequential", action="store_true",
                        help="also run each hex rung with one CG per right-hand side")
    parser.add_argument("--out", default="results/bench_rve")
    args = parser.parse_args()
    comm = MPI.COMM_WORLD
    sizes = [16, 24] if args.quick else args.sizes
    rows = []
    variants = [("hexahedron", 1)] + ([("tetrahedron", 1)] if args.tets else []) \
        + ([("tetrahedron", 2)] if args.p2 else [])
    for cell, degree in variants:
        for n in sizes:
            if degree == 2 and n > 32:
                continue
            row = rung(comm, n, cell=cell, degree=degree, rtol=args.rtol,
                       block=not args.sequential)
            rows.append(row)
            _print(comm, row)
            if args.compare_sequential and cell == "hexahedron" and not args.sequential:
                seq = rung(comm, n, cell=cell, degree=degree, rtol=args.rtol, block=False)
                _print(comm, seq)
                row["sequential"] = {k: seq[k] for k in (
                    "total_s", "elastic_s", "conduction_s", "cpu_s_all_ranks", "cpu_s_max_rank",
                    "cpu_elastic_s_all_ranks", "cpu_conduction_s_all_ranks", "steal",
                    "elastic_times", "conduction_times", "iterations_elastic",
                    "iterations_conduction", "C_full", "alpha", "kappa")}
                row["block_vs_sequential"] = change(row, seq)
                if comm.rank == 0:
                    print(f"  block vs sequential: {row['block_vs_sequential']}", flush=True)
    finest = {}
    for r in rows:
        key = (r["cell"], r["degree"])
        if key not in finest or r["n"] > finest[key]["n"]:
            finest[key] = r
    for r in rows:
        f = finest[(r["cell"], r["degree"])]
        r["error_vs_finest"] = {q: r[q] / f[q] - 1 for q in ("K", "G", "E", "alpha", "kappa")}
    doc = {"ranks": comm.size, "rows": rows}
    if args.rtol_study:
        doc["rtol_study"] = rtol_study(comm, args.rtol_study, block=not args.sequential)
        if comm.rank == 0:
            for r in doc["rtol_study"]:
                print(f"rtol {r['rtol']:.0e}: elastic {r['elastic_s']:.1f} s (cpu "
                      f"{r['cpu_elastic_s_all_ranks']:.1f}), its {max(r['iterations'])}, C "
                      f"change {r['C_change']:.2e} (entrywise {r['C_change_entrywise']:.2e}), "
                      f"α change {r['alpha_change']:.2e}, κ change {r['kappa_change']:.2e}")
    if comm.rank == 0:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "bench_rve.json").write_text(json.dumps(doc, indent=1) + "\n")
        _plot(rows, out / "bench_rve.png")
        print(f"written {out}/bench_rve.json and bench_rve.png")


if __name__ == "__main__":
    main()
