# SPDX-License-Identifier: MIT
"""S3 with rare and absent phases (spec 03 §3 S3, §7): ``min_error`` against exact truth.

The grid: void fraction over {0, 0.1, 0.5, 1, 5, 15} % with fibres at ≈ 8 %, fibre fraction
over the same values with voids at ≈ 1 %, and neither phase, each at the bundled case's noise
σ_n = 0.02, at 0.04 and at 0.05 (levels 0.2/0.5/0.8: contrast-to-noise 15, 7.5 and 6 between
neighbouring levels), 80³ voxels, uint8 as the generator writes by default. Criteria per cell:
each phase fraction within 10 % of the truth (0.05 % absolute where the truth is ≤ 0.5 %), the
void count (26-connected components after the pipeline's ``min_void_voxels`` rule, 1 by
default and 2 at σ_n = 0.05, see :data:`NOISES`) within 5 %, and an absent phase reported
absent (no threshold, fraction 0). Running this file prints the table of the grid for
``min_error`` and ``kmeans``, with σ_n = 0.05 and ``min_void_voxels = 1`` as well::

    .venv/bin/python tests/test_microct_segment.py

The generator's voids and fibres are scaled to the box (tip/flank/matrix voids of 6/4/4
voxels, fibres of aspect ratio 10, 1 voxel clearance) so that 0.1 % of 80³ = 512 voxels is
tens of voids rather than a fraction of one tip void of the default bead; the fibre row has
aligned fibres (15 % isotropic fibres do not pack) and matrix voids only (a bead with 0.1 %
fibres has too few tips for tip voids).
"""

import json
import math
from pathlib import Path

from mpi4py import MPI

import numpy as np
import pytest
from scipy import stats

from fenicsvoid import cases, cli
from fenicsvoid.microct import features, segment, synthetic
from fenicsvoid.microct.parameters import PipelineParameters

FRACTIONS = (0.0, 0.001, 0.005, 0.01, 0.05, 0.15)
NOISES = ((0.02, 1), (0.04, 1), (0.05, 2))
"""(σ_n, ``min_void_voxels``): the bundled case's noise, twice it, and contrast-to-noise 6 with
the small-object rule the scene's note advises there (no global threshold keeps both the
fraction and single-voxel noise specks out at that noise)."""
SIZE = 80
_SMALL = {"tip_void_diameter": 8.4e-6, "flank_void_diameter": 5.6e-6,
          "matrix_void_diameter": 5.6e-6, "aspect_ratio": 10.0, "gap": 1.0}


def _cells():
    """(void, fibre) target fractions of the grid."""
    return ([(v, 0.08) for v in FRACTIONS] + [(0.01, f) for f in FRACTIONS]
            + [(0.0, 0.0)])


def _labels(void, fibre, *, seed=0):
    """Exact labels of one grid cell (the generator's; grey rendered per noise level)."""
    if fibre == 0.08:
        kw = {"void_shares": (0.3, 0.2, 0.5)}
    else:
        kw = {"void_shares": (0.0, 0.0, 1.0), "orientation": "z"}
    return synthetic.synthetic_bead(size=SIZE, seed=seed, void_fraction=void,
                                    fibre_fraction=fibre, noise=0.0, **_SMALL, **kw).labels


def _void_count(labels, min_void_voxels=None):
    """Void components as the pipeline counts them (connectivity, ``min_void_voxels``)."""
    p = PipelineParameters()
    keep = p.min_void_voxels if min_void_voxels is None else min_void_voxels
    lab, n = features.label_components(labels == segment.VOID, connectivity=p.connectivity)
    if n == 0:
        return 0
    return int(np.count_nonzero(np.bincount(lab.ravel())[1:] >= keep))


def _fraction_ok(found, truth):
    if truth == 0:
        return found == 0
    if truth <= 0.005:
        return abs(found - truth) <= 0.0005
    return abs(found - truth) <= 0.10 * truth


def grid_rows(cells, noises, methods):
    """One row per (cell, noise, method): truth, found, errors and the criteria met."""
    rows = []
    for void, fibre in cells:
        truth = _labels(void, fibre)
        t = {"void": float(np.mean(truth == segment.VOID)),
             "fibre": float(np.mean(truth == segment.FIBRE))}
        for noise, min_void in noises:
            t["count"] = _void_count(truth, min_void)
            grey = synthetic.render_grey(truth, noise=noise, dtype="uint8",
                                         rng=np.random.default_rng(1))
            for method in methods:
                seg = segment.segment_phases(grey, method=method)
                f = {"void": float(np.mean(seg.labels == segment.VOID)),
                     "fibre": float(np.mean(seg.labels == segment.FIBRE)),
                     "count": _void_count(seg.labels, min_void)}
                ok = {p: _fraction_ok(f[p], t[p]) for p in ("void", "fibre")}
                ok["count"] = abs(f["count"] - t["count"]) <= 0.05 * t["count"]
                for k, p in enumerate(("void", "fibre")):
                    if t[p] == 0:   # absent: reported absent, no threshold
                        ok[p] = ok[p] and not seg.present[k] and math.isinf(seg.thresholds[k])
                rows.append({"cell": (void, fibre), "noise": noise, "min_void": min_void,
                             "method": method, "truth": dict(t), "found": f, "ok": ok,
                             "present": seg.present})
    return rows


def _format(rows):
    """Markdown table: one line per cell and noise, truth then each method's found values."""
    methods = list(dict.fromkeys(r["method"] for r in rows))
    head = "| ϑ_v, ϑ_f target | σ_n (min_void_voxels) | truth ϑ_v, ϑ_f, voids |"
    rule = "|---|---|---|"
    for m in methods:
        head += f" {m}: ϑ_v (err), ϑ_f (err), voids | met |"
        rule += "---|---|"
    lines = [head, rule]
    groups = {}
    for r in rows:
        groups.setdefault((r["cell"], r["noise"], r["min_void"]), {})[r["method"]] = r
    for (cell, noise, min_void), by in groups.items():
        t = next(iter(by.values()))["truth"]
        line = (f"| {cell[0] * 100:g} %, {cell[1] * 100:g} % | {noise} ({min_void}) | "
                f"{t['void'] * 100:.3f} %, {t['fibre'] * 100:.3f} %, {t['count']} |")
        for m in methods:
            r = by[m]
            f = r["found"]

            def err(p, t=t, f=f):
                return (f"{(f[p] - t[p]) / t[p] * 100:+.1f} %" if t[p] > 0.005
                        else f"{(f[p] - t[p]) * 100:+.3f} pt")

            met = "yes" if all(r["ok"].values()) else "no: " + ", ".join(
                k for k, v in r["ok"].items() if not v)
            line += (f" {f['void'] * 100:.3f} % ({err('void')}), {f['fibre'] * 100:.3f} % "
                     f"({err('fibre')}), {f['count']} | {met} |")
        lines.append(line)
    return "\n".join(lines)


def test_min_error_meets_the_criteria_on_the_grid():
    """Every cell of the grid (module docstring), the cells shared out over the ranks."""
    comm = MPI.COMM_WORLD
    mine = _cells()[comm.rank::comm.size]
    rows = grid_rows(mine, NOISES, ("min_error",))
    failed = [r for r in rows if not all(r["ok"].values())]
    failed = [r for part in comm.allgather(failed) for r in part]
    n_rows = comm.allreduce(len(rows))
    assert n_rows == len(_cells()) * len(NOISES)
    assert not failed, "\n" + _format(failed)


def test_kmeans_makes_a_void_class_of_matrix_noise():
    """The failure ``min_error`` replaces: without voids, k-means (S3, ``imsegkmeans3``) must
    still make three classes, and cuts the void class out of the matrix peak.

    For a Gaussian matrix beside a fibre peak, the two low centres split the matrix near its
    mean: about half of the matrix (≈ 46 % of this volume, 8 % being fibre) becomes "void".
    """
    truth = _labels(0.0, 0.08)
    grey = synthetic.render_grey(truth, noise=0.02, dtype="uint8", rng=np.random.default_rng(1))
    km = segment.segment_phases(grey, method="kmeans")
    me = segment.segment_phases(grey, method="min_error")
    assert np.mean(km.labels == segment.VOID) > 0.4
    assert km.present == (True, True) and not km.detection["void"]["present"]
    assert me.present == (False, True) and me.thresholds[0] == -math.inf
    assert not np.any(me.labels == segment.VOID)


def _gaussian_histogram(rng, n, mean=100.0, sigma=8.0):
    values = np.rint(rng.normal(mean, sigma, n)).astype(np.int64)
    edges = np.arange(values.min() - 0.5, values.max() + 1.0)
    return np.histogram(values, bins=edges)[0], edges


def test_phase_evidence_false_detection_and_sensitivity():
    """A Gaussian matrix alone is never a phase (α = 1e-6 per phase: over 2 × 40 trials the
    chance of any detection is 8e-5); a phase of 200 voxels at 8σ in 2·10⁵ is found on its
    side only, and the matrix fit recovers μ, σ to their sampling error (σ/√n, σ/√(2n))."""
    rng = np.random.default_rng(11)
    n = 200_000
    for _ in range(40):
        counts, edges = _gaussian_histogram(rng, n)
        ev = segment.phase_evidence(counts, edges)
        assert not ev["void"]["present"] and not ev["fibre"]["present"]
        m = ev["matrix"]
        # 5 standard errors (fit over ±2σ uses 95 % of the voxels)
        assert m["mean"] == pytest.approx(100.0, abs=5 * 8.0 / math.sqrt(0.95 * n))
        assert m["sigma"] == pytest.approx(8.0, rel=5 / math.sqrt(2 * 0.95 * n) * 3)
        assert m["voxels"] == pytest.approx(n, rel=0.01)
    values = np.concatenate([np.rint(rng.normal(100.0, 8.0, n)),
                             np.rint(rng.normal(164.0, 8.0, 200))]).astype(np.int64)
    edges = np.arange(values.min() - 0.5, values.max() + 1.0)
    counts = np.histogram(values, bins=edges)[0]
    ev = segment.min_error_thresholds(counts, edges, segment.phase_evidence(counts, edges))
    assert ev["fibre"]["present"] and not ev["void"]["present"]
    assert ev["void"]["threshold"] == -math.inf and math.isnan(ev["void"]["mean"])
    # the 200 voxels above the 4σ cut (132): moments of a Gaussian truncated 4σ below its mean
    assert ev["fibre"]["mean"] == pytest.approx(164.0, abs=3 * 8.0 / math.sqrt(200))
    assert ev["fibre"]["voxels"] == pytest.approx(200, abs=5)
    t, m, f = ev["fibre"]["threshold"], ev["matrix"], ev["fibre"]
    # equal density of the two fitted Gaussians ≈ 132 + 8² ln(1000)/64 = 138.9 lies inside the
    # Neyman–Pearson bound μ_m + σ_m·z(0.05/n_m) ≈ 140.2, so the threshold is that bound
    def log_density(x, mean, sd, voxels):
        return math.log(voxels / sd) - 0.5 * ((x - mean) / sd) ** 2

    bound = m["mean"] + m["sigma"] * stats.norm.isf(0.05 / m["voxels"])
    assert t == pytest.approx(bound, rel=1e-12)
    assert f["expected_false"] == pytest.approx(0.05, rel=1e-9)
    assert log_density(t, f["mean"], f["sigma"], f["voxels"]) > log_density(
        t, m["mean"], m["sigma"], m["voxels"])
    # the phase voxels left below t under the fitted Gaussian: z = (164 − 140.2)/8 ≈ 3
    assert f["expected_missed"] == pytest.approx(
        f["voxels"] * stats.norm.cdf((t - f["mean"]) / f["sigma"]), rel=1e-9)
    assert 0 < f["expected_missed"] < 1.0


def test_min_error_errors_name_the_problem():
    counts, edges = _gaussian_histogram(np.random.default_rng(3), 10_000)
    with pytest.raises(ValueError, match="k: expected a positive"):
        segment.phase_evidence(counts, edges, k=0.0)
    with pytest.raises(ValueError, match=r"alpha: expected a probability in \(0, 1\)"):
        segment.phase_evidence(counts, edges, alpha=1.0)
    ev = segment.phase_evidence(counts, edges)
    with pytest.raises(ValueError, match="false_voxels: expected a positive"):
        segment.min_error_thresholds(counts, edges, ev, false_voxels=0.0)
    with pytest.raises(ValueError, match=r"keep: expected a share in \(0.5, 1\)"):
        segment.min_error_thresholds(counts, edges, ev, keep=1.0)
    with pytest.raises(ValueError, match="counts: expected a histogram with at least one"):
        segment.gaussian_peak(np.zeros(5), np.arange(6.0))
    # a matrix tail heavier than the Gaussian's, not a phase of its own: an exponential excess
    # from 3σ outwards (≈ 300 voxels in 10⁶) passes the presence test, but its Poisson-ML
    # Gaussian sits on the matrix side of the cut and outnumbers the matrix nowhere
    n, sigma = 1_000_000, 10.0
    x = np.arange(-400.0, 101.0)
    edges = np.append(x - 0.5, x[-1] + 0.5)
    counts = np.rint(n * np.diff(stats.norm.cdf(edges / sigma))).astype(np.int64)
    tail = x <= -30
    counts[tail] += np.rint(30 * np.exp(-(np.abs(x[tail]) - 30) / 10)).astype(np.int64)
    ev = segment.phase_evidence(counts, edges)
    assert ev["void"]["present"]
    with pytest.raises(RuntimeError, match="does not separate from the matrix"):
        segment.min_error_thresholds(counts, edges, ev)


def test_min_error_reproduces_kmeans_on_the_bundled_case():
    """cases/microct_synthetic_bead.toml's bead (σ_n = 0.02, 15σ between levels): the
    default method gives the k-means labels voxel for voxel, and both the exact truth."""
    case = cases.load_case(Path(__file__).resolve().parent.parent / "cases"
                           / "microct_synthetic_bead.toml")
    p = case.synthetic
    bead = synthetic.synthetic_bead(size=p.size, seed=p.seed, noise=p.noise,
                                    fibre_fraction=p.fibre_fraction,
                                    void_fraction=p.void_fraction, orientation=p.orientation)
    me = segment.segment_phases(bead.grey)
    km = segment.segment_phases(bead.grey, method="kmeans")
    assert me.method == "min_error" and me.present == (True, True)
    assert np.array_equal(me.labels, km.labels)
    assert np.array_equal(me.labels, bead.labels)


def _shared_tmp(tmp_path):
    return Path(MPI.COMM_WORLD.bcast(str(tmp_path), root=0))


@pytest.mark.parametrize("name, void, fibre", [("no_voids", 0.0, 0.08),
                                               ("no_fibres", 0.01, 0.0)])
def test_scene_without_voids_or_without_fibres(tmp_path, name, void, fibre):
    """A grey .npy with one phase absent through the whole scene: the absent phase has count
    0, fraction 0 and a null threshold, its means are null with a note, no NaN is written, and
    the present phase is the truth (σ_n = 0.02: exact segmentation, as for the bundled case)."""
    tmp = _shared_tmp(tmp_path)
    truth = _labels(void, fibre, seed=4)[:48, :48, :48].copy()
    grey = synthetic.render_grey(truth, noise=0.02, dtype="uint8", rng=np.random.default_rng(2))
    if MPI.COMM_WORLD.rank == 0:
        np.save(tmp / f"{name}.npy", grey)
    MPI.COMM_WORLD.Barrier()
    case = cases.parse_case({"scene": "microct", "volume": {"path": f"{name}.npy"},
                             "segmentation": {"rve_divisions": [2]},
                             "output": {"figures": False}}, tmp / f"{name}.toml")
    out = tmp / "out"
    doc = cli.run_case(case, out, MPI.COMM_WORLD)
    text = (out / "summary.json").read_text()
    assert "NaN" not in text and "Infinity" not in text
    s = json.loads(text)
    assert (doc["void_count"], doc["fibre_count"]) == (s["void_count"], s["fibre_count"])
    seg = s["segmentation"]["I"]
    assert seg["method"] == "min_error"
    frac = s["volume_fractions"]
    assert frac["void"] == np.mean(truth == 2) and frac["fibre"] == np.mean(truth == 1)
    notes = " ".join(s["notes"])
    if void == 0:
        assert s["void_count"] == 0 and frac["void"] == 0.0
        assert seg["thresholds"][0] is None and seg["present"]["void"] is False
        assert s["void_count_by_class"] == {"tip": 0, "fibre_not_tip": 0, "matrix": 0}
        for key in ("void_equivalent_diameter_mean", "void_sphericity_mean",
                    "fraction_void_volume_at_fibre_tips", "theta_vf", "d_vm", "phi_vf"):
            assert s[key] is None, key
        assert "no void phase" in notes and "no voids: void_count = 0" in notes
        assert s["fibre_count"] > 0 and s["fibre_aspect_ratio_mean"] > 1
    else:
        assert s["fibre_count"] == 0 and frac["fibre"] == 0.0
        assert seg["thresholds"][1] is None and seg["present"]["fibre"] is False
        assert s["void_count"] == _void_count(truth) > 0
        assert s["fraction_void_volume_at_fibre_tips"] == 0.0   # voids, none at a tip
        assert s["theta_vm"] == 1.0                              # all in the matrix
        assert s["fibre_aspect_ratio_mean"] is None
        assert s["orientation_tensor"] == [[None] * 3] * 3
        assert "no fibre phase" in notes and "no fibres: fibre_count = 0" in notes
    labels = np.load(out / "roi_I" / "labels.npy")
    assert labels.dtype == np.uint8 and np.array_equal(np.bincount(labels.ravel(), minlength=3),
                                                       np.bincount(truth.ravel(), minlength=3))


if __name__ == "__main__":
    print(_format(grid_rows(_cells(), NOISES + ((0.05, 1),), ("min_error", "kmeans"))))
