# SPDX-License-Identifier: MIT
"""Benchmark of the micro-CT pipeline (issue 8): synthetic beads of 128³, 250³, 500³ voxels.

For each size: generation time (not counted), then S3 segmentation + S4–S10 characterisation
of the grey volume (the pipeline a 250³ ROI goes through), wall time, peak resident memory of
the process, and the error of each summary metric against the exact ground truth. PoreSpy's
region-property route runs on the same labels when it is importable (it is an optional
extra). Prints a table and writes ``bench_microct.json`` and ``bench_microct.png``.

Usage: ``.venv/bin/python scripts/bench_microct.py [--sizes 128 250 500] [--out DIR]``.
"""

import argparse
import json
import resource
import time
from pathlib import Path

import numpy as np

from fenicsvoid.microct import analysis, segment, synthetic

KEYS = ("fraction_void_volume_at_fibre_tips", "theta_vf", "theta_vm", "theta_ft",
        "void_equivalent_diameter_mean", "void_sphericity_mean", "fibre_aspect_ratio_mean")


def _peak_mb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def run(size, seed=0):
    t0 = time.perf_counter()
    bead = synthetic.synthetic_bead(size=size, seed=seed, noise=0.02)
    t_gen = time.perf_counter() - t0
    truth = analysis.characterise(bead.labels, spacing=1.4e-6, fibres=bead.truth).metrics
    t0 = time.perf_counter()
    seg = segment.segment_phases(bead.grey)
    t_seg = time.perf_counter() - t0
    ch = analysis.characterise(seg.labels, spacing=1.4e-6)
    m = ch.metrics
    t_all = time.perf_counter() - t0
    row = {"size": size, "generate_s": t_gen, "segment_s": t_seg, "pipeline_s": t_all,
           "peak_rss_mb": _peak_mb(), "fibres": m["fibre_count"], "voids": m["void_count"],
           "clusters": m["fibre_clusters"], "stitches": m["fibre_stitches"],
           "errors": {k: float(m[k] - truth[k]) for k in KEYS},
           "fraction_errors": {k: float(m["volume_fractions"][k] - truth["volume_fractions"][k])
                               for k in ("matrix", "fibre", "void")},
           "orientation_error_max": float(np.abs(np.asarray(m["orientation_tensor"])
                                                 - bead.orientation_tensor).max()),
           "truth": {k: float(truth[k]) for k in KEYS}}
    row.update(_porespy_side_by_side(ch.voids.void_label))
    return row


def _porespy_side_by_side(void_label):
    """PoreSpy's ``regionprops_3D`` and ours on the same void labels: time and agreement.

    Both give every void's voxel volume (equal by construction) and a marching-cubes
    sphericity; the difference is the surface-area recipe (ours: level 0.5 on the zero-padded
    crop, :func:`fenicsvoid.microct.metrics.marching_cubes_area`).
    """
    try:
        from porespy.metrics import regionprops_3D
    except ImportError:
        return {"porespy_regionprops_s": None}
    from fenicsvoid.microct import metrics

    t0 = time.perf_counter()
    ours = metrics.component_table(void_label, spacing=1.0, marching_cubes=True)
    t_ours = time.perf_counter() - t0
    t0 = time.perf_counter()
    props = regionprops_3D(void_label)
    theirs = {"volume": np.array([r.volume for r in props], float),
              "sphericity": np.array([r.sphericity for r in props], float)}
    t_ps = time.perf_counter() - t0
    # Voids of a few voxels have Φ_mc > 1 in both recipes (the surface encloses less than the
    # voxel volume V of Eq. 3.4): compare on voids of at least 5³ voxels.
    ok = (np.isfinite(theirs["sphericity"]) & np.isfinite(ours["sphericity_mc"])
          & (ours["voxels"] >= 125))
    rel = np.abs(theirs["sphericity"][ok] / ours["sphericity_mc"][ok] - 1.0)
    return {"porespy_regionprops_s": t_ps, "ours_component_table_mc_s": t_ours,
            "porespy_voids": len(props), "compared_voids_125_voxels_or_more": int(ok.sum()),
            "porespy_volume_max_abs_diff_voxels": float(np.abs(theirs["volume"]
                                                              - ours["voxels"]).max()),
            "porespy_sphericity_mean": float(np.mean(theirs["sphericity"][ok])),
            "ours_sphericity_mc_mean": float(np.mean(ours["sphericity_mc"][ok])),
            "sphericity_rel_diff_median": float(np.median(rel)) if rel.size else None,
            "sphericity_rel_diff_max": float(rel.max()) if rel.size else None}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[128, 250, 500])
    parser.add_argument("--out", default="results/bench_microct")
    parser.add_argument("--quick", action="store_true", help="only the 128³ bead")
    args = parser.parse_args(argv)
    if args.quick:
        args.sizes = [128]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    try:
        import porespy  # noqa: F401
    except ImportError:
        print("note: PoreSpy is not installed; its region-property route is not compared")
    rows = []
    for size in args.sizes:
        row = run(size)
        rows.append(row)
        print(f"{size:4d}³  pipeline {row['pipeline_s']:7.1f} s (segmentation "
              f"{row['segment_s']:.1f} s)  peak RSS {row['peak_rss_mb']:7.0f} MB  "
              f"fibres {row['fibres']:5d}  voids {row['voids']:6d}  clusters {row['clusters']}",
              flush=True)
        print("       errors vs truth: " + ", ".join(f"{k} {v:+.4g}" for k, v in
                                                   row["errors"].items())
              + f", |Δa|max {row['orientation_error_max']:.4f}, fractions "
              + ", ".join(f"{k} {v:+.2e}" for k, v in row["fraction_errors"].items()), flush=True)
        if row.get("porespy_regionprops_s") is not None:
            print(f"       PoreSpy regionprops_3D {row['porespy_regionprops_s']:.1f} s vs ours "
                  f"{row['ours_component_table_mc_s']:.1f} s on {row['porespy_voids']} voids; "
                  f"volumes differ by {row['porespy_volume_max_abs_diff_voxels']:.0f} voxels; "
                  f"on the {row['compared_voids_125_voxels_or_more']} voids ≥ 5³ voxels: "
                  f"sphericity mean {row['porespy_sphericity_mean']:.4f} vs ours (marching cubes) "
                  f"{row['ours_sphericity_mc_mean']:.4f}, relative difference median "
                  f"{row['sphericity_rel_diff_median']:.3g}, "
                  f"max {row['sphericity_rel_diff_max']:.3g}",
                  flush=True)
    (out / "bench_microct.json").write_text(json.dumps(rows, indent=2) + "\n")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    sizes = [r["size"] for r in rows]
    ax[0].loglog(sizes, [r["pipeline_s"] for r in rows], "o-", label="pipeline")
    ax[0].axhline(60, color="r", ls="--", label="target 250³ < 60 s")
    ax[0].set_xlabel("cube side (voxels)")
    ax[0].set_ylabel("wall time (s)")
    ax[0].legend()
    for k in KEYS:
        ax[1].semilogx(sizes, [abs(r["errors"][k]) for r in rows], "o-", label=k)
    ax[1].set_xlabel("cube side (voxels)")
    ax[1].set_ylabel("|measured − truth|")
    ax[1].legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(out / "bench_microct.png", dpi=100)


if __name__ == "__main__":
    main()
