# SPDX-License-Identifier: MIT
"""The microct scene end to end, and a generated bead against its ground truth (spec 03 V18)."""

import json
from pathlib import Path

from mpi4py import MPI

import numpy as np
import pytest

from fenicsvoid import cases, cli
from fenicsvoid.microct import analysis, segment, synthetic
from fenicsvoid.microct.parameters import PipelineParameters
from fenicsvoid.microct.scene import CONTRACT

REPO = Path(__file__).resolve().parent.parent
H = 1.4e-6


def _shared_tmp(tmp_path):
    return Path(MPI.COMM_WORLD.bcast(str(tmp_path), root=0))


def test_generated_bead_matches_its_ground_truth():
    """Grey bead (σ_n = 0.02, 8σ between levels) through S3–S10 vs the exact truth."""
    bead = synthetic.synthetic_bead(size=96, seed=3, orientation="z", noise=0.02)
    seg = segment.segment_phases(bead.grey)
    got = analysis.characterise(seg.labels, spacing=H).metrics
    ref = analysis.characterise(bead.labels, spacing=H, fibres=bead.truth).metrics
    # segmentation at 8σ misclassifies P(|z| > 8) ≈ 1e-15 of the voxels: exact fractions
    for k in ("matrix", "fibre", "void"):
        assert got["volume_fractions"][k] == ref["volume_fractions"][k]
    assert got["void_count"] == ref["void_count"] and got["fibre_count"] == ref["fibre_count"]
    # the realised tensor of the placed fibres; the error is the skeleton PCA (V6: < 0.5°)
    # plus the +1-voxel length bias of the projection extent on fibres clipped by the faces
    assert np.abs(np.asarray(got["orientation_tensor"]) - bead.orientation_tensor).max() < 0.02
    assert ref["orientation_tensor"] == pytest.approx(bead.orientation_tensor, abs=1e-12)
    # contact with fibres depends on the labels only: exact
    assert got["theta_vf"] == ref["theta_vf"]
    # tips: detected end points sit within one voxel of the true cap centres, so a void whose
    # contact with the tip ball is marginal may flip; one tip void of this bead is ≈ 2 % of V_v
    assert got["fraction_void_volume_at_fibre_tips"] == pytest.approx(
        ref["fraction_void_volume_at_fibre_tips"], abs=0.03)
    for key, lo, hi in (("fraction_void_volume_at_fibre_tips", 0, 1), ("theta_vf", 0, 1)):
        assert lo <= got[key] <= hi
    assert got["theta_vt"] <= got["theta_vf"]
    assert np.trace(got["orientation_tensor"]) == pytest.approx(1.0, abs=1e-12)


def test_scene_end_to_end(tmp_path):
    case = cases.parse_case({"scene": "microct", "title": "small bead",
                             "synthetic": {"size": 64, "seed": 2},
                             "segmentation": {"rve_divisions": [2]}}, "bead.toml")
    out = _shared_tmp(tmp_path) / "bead"
    doc = cli.run_case(case, out, MPI.COMM_WORLD)
    on_disk = json.loads((out / "summary.json").read_text())
    for key in CONTRACT:
        assert key in on_disk and key in on_disk["units"], key
    assert set(on_disk["volume_fractions"]) == {"matrix", "fibre", "void"}
    assert sum(on_disk["volume_fractions"].values()) == pytest.approx(1.0, abs=1e-12)
    assert np.array(on_disk["orientation_tensor"]).shape == (3, 3)
    assert on_disk["units"]["void_equivalent_diameter_mean"] == "m"
    assert 1e-6 < on_disk["void_equivalent_diameter_mean"] < 30e-6
    assert on_disk["errors"]["volume_fractions"]["void"] == 0.0
    assert doc["void_count"] == on_disk["void_count"] > 0
    assert on_disk["rve"]["I"]["2"]["blocks"] == 8
    roi = out / "roi_I"
    labels = np.load(roi / "labels.npy")
    assert labels.shape == (64, 64, 64) and labels.dtype == np.uint8 and labels.max() == 2
    meta = json.loads((roi / "microstructure.json").read_text())
    assert meta["axis_order"] == "xyz" and meta["voxel_size"] == 1.4e-6
    assert meta["labels"] == {"0": "matrix", "1": "fibre", "2": "void"}
    for png in ("slices_I.png", "histograms_I.png", "view3d_I.png"):
        assert (out / png).stat().st_size > 10_000, png


def test_the_roi_voxels_for_paraview(tmp_path):
    """[output] fields: roi_I/volume.xdmf holds the labels, categories and void ids in the
    physical frame; each void's voxels are its volume in voids.csv, and the categories are
    those of the labels (fibre where 1, a void category where 2)."""
    import h5py

    from fenicsvoid import output
    from fenicsvoid.microct import io

    case = cases.parse_case({"scene": "microct", "title": "small bead",
                             "synthetic": {"size": 48, "seed": 5},
                             "output": {"fields": True, "figures": False}}, "bead.toml")
    out = _shared_tmp(tmp_path) / "bead"
    cli.run_case(case, out, MPI.COMM_WORLD)
    if MPI.COMM_WORLD.rank != 0:
        return
    roi = out / "roi_I"
    text = (roi / "volume.xdmf").read_text()
    assert 'TopologyType="3DCoRectMesh" Dimensions="49 49 49"' in text
    with h5py.File(roi / "volume.h5", "r") as f:
        labels, category, void_id = (f[k][...] for k in ("labels", "category", "void_id"))
        assert f.attrs["spacing"] == pytest.approx(case.synthetic.voxel_size)
    # stored [iz, iy, ix]: the transpose of the hand-over's x, y, z labels
    assert np.array_equal(labels.transpose(2, 1, 0), np.load(roi / "labels.npy"))
    assert np.array_equal(category == 1, labels == 1)
    assert np.array_equal(np.isin(category, (2, 3, 4)), void_id > 0)
    assert np.all(labels[void_id > 0] == 2)
    voids, units = output.read_csv(roi / "voids.csv")
    assert units["volume_m3"] == "m^3"
    counts = np.bincount(void_id.ravel(), minlength=len(voids["volume_m3"]) + 1)[1:]
    h = case.synthetic.voxel_size
    assert np.allclose(counts * h ** 3, voids["volume_m3"], rtol=1e-12, atol=0)
    with pytest.raises(ValueError, match="one shape"):
        io.write_volume_xdmf({"a": np.zeros((2, 2, 2), np.uint8),
                              "b": np.zeros((2, 2, 3), np.uint8)}, tmp_path / "x.xdmf",
                             spacing=1e-6)


def test_scene_reads_a_label_file_and_reports_a_bad_raw_file(tmp_path):
    tmp = _shared_tmp(tmp_path)
    lab, _, _ = synthetic.fibre_volume((40, 40, 60), [[20, 20, 30]], [[0, 0, 1]], [40.0])
    lab[5:9, 5:9, 5:9] = 2
    if MPI.COMM_WORLD.rank == 0:
        np.save(tmp / "labels.npy", lab)
        (tmp / "grey.raw").write_bytes(bytes(100))
    MPI.COMM_WORLD.Barrier()
    case = cases.parse_case({"scene": "microct", "volume": {
        "path": "labels.npy", "content": "labels", "voxel_size": 1.4e-6},
        "segmentation": {"rve_divisions": [2]}, "output": {"figures": False}},
        tmp / "labels.toml")
    doc = cli.run_case(case, tmp / "out", MPI.COMM_WORLD)
    assert doc["fibre_count"] == 1 and doc["void_count"] == 1
    assert doc["orientation_tensor"][0][0] == pytest.approx(1.0, abs=1e-12)
    assert doc["fraction_void_volume_at_fibre_tips"] == 0.0
    # the bad raw file is refused when the case is read (the header probe), before any run
    with pytest.raises(cases.CaseError, match=r"\[volume\] shape: .* holds 100 bytes, but shape "
                       r"\(4, 5, 6\)") as err:
        cases.parse_case({"scene": "microct", "volume": {
            "path": "grey.raw", "shape": [4, 5, 6], "dtype": "uint8"}}, tmp / "raw.toml")
    assert err.value.file == str(tmp / "raw.toml")


def test_scene_pools_two_rois(tmp_path):
    """Two 40³ ROIs of a label file: the pooled counts are the sums, the pooled fractions the
    voxel-weighted means, the pooled orientation the length-weighted mean (Eq. 3.5 over all
    segments), each ROI reported on its own."""
    tmp = _shared_tmp(tmp_path)
    lab, _, _ = synthetic.fibre_volume((40, 40, 80), [[20, 20, 20], [20, 20, 60]],
                                       [[0, 0, 1], [0, 1, 0]], [20.0, 10.0])
    lab[5:9, 5:9, 45:49] = 2
    lab[30:33, 30:33, 70:73] = 2
    if MPI.COMM_WORLD.rank == 0:
        np.save(tmp / "two.npy", lab)
    MPI.COMM_WORLD.Barrier()
    case = cases.parse_case({"scene": "microct", "volume": {
        "path": "two.npy", "content": "labels", "roi_size": 40,
        "roi_corners": [[0, 0, 0], [0, 0, 40]]},
        "segmentation": {"rve_divisions": [2]}, "output": {"figures": False}},
        tmp / "two.toml")
    doc = cli.run_case(case, tmp / "out", MPI.COMM_WORLD)
    one, two = doc["rois"]["I"], doc["rois"]["II"]
    assert (one["void_count"], two["void_count"], doc["void_count"]) == (0, 2, 2)
    assert doc["fibre_count"] == one["fibre_count"] + two["fibre_count"] == 2
    for phase in ("matrix", "fibre", "void"):
        assert doc["volume_fractions"][phase] == pytest.approx(
            (one["volume_fractions"][phase] + two["volume_fractions"][phase]) / 2, rel=1e-12)
    a = np.array(doc["orientation_tensor"])          # physical (x, y, z) = index (n, m, p)
    l1, l2 = one["fibre_length_mean"], two["fibre_length_mean"]
    assert a[0, 0] == pytest.approx(l1 / (l1 + l2), abs=1e-9)
    assert a[1, 1] == pytest.approx(l2 / (l1 + l2), abs=1e-9)


@pytest.mark.parametrize("data, key", [
    ({"segmentation": {"connectivity": 8}}, "[segmentation] connectivity"),
    ({"segmentation": {"tip_region": "sphere"}}, "[segmentation] tip_region"),
    ({"synthetic": {"void_shares": [0.5, 0.5, 0.5]}}, "[synthetic] void_shares"),
    ({"synthetic": {"orientation": "diagonal"}}, "[synthetic] orientation"),
    ({"volume": {"voxel_size": -1.0}}, "[volume] voxel_size"),
    ({"volume": {"roi_corners": [[0, 0, 0]]}}, "[volume] roi_corners"),
    ({"volume": {"path": "a.npy"}, "synthetic": {"size": 32}}, "[synthetic]"),
    ({"volume": {"path": "scan.raw"}}, "[volume] shape")])
def test_bad_microct_cases_name_the_key(data, key):
    with pytest.raises(cases.CaseError, match=key.replace("[", r"\[").replace("]", r"\]")):
        cases.parse_case({"scene": "microct", **data}, "bad.toml")


def test_bundled_microct_case_is_valid():
    for path in sorted((REPO / "cases").glob("microct*.toml")):
        case = cases.load_case(path)
        assert case.scene == "microct" and case.title
        assert isinstance(case.segmentation, PipelineParameters)


def test_long_tables_are_binary_only(tmp_path, monkeypatch):
    """Above CSV_ROWS a table is .npz only (all rows, with units); below, both."""
    from fenicsvoid import output
    from fenicsvoid.microct import scene

    n = 5
    tables = {"voids": {"volume": np.arange(n) * 1e-18, "faces": np.arange(n),
                        "equivalent_diameter": np.ones(n), "sphericity": np.ones(n),
                        "sphericity_mc": np.ones(n), "category": np.zeros(n),
                        "touches_border": np.zeros(n, bool)},
              "fibres": {"length": np.ones(2), "diameter": np.ones(2),
                         "aspect_ratio": np.ones(2), "volume": np.ones(2),
                         "has_tip_void": np.zeros(2, bool), "fragments": np.ones(2),
                         "direction": np.eye(3)[:2]},
              "segments": {"length": np.ones(3), "direction": np.eye(3)}}
    monkeypatch.setattr(scene, "CSV_ROWS", 4)
    if MPI.COMM_WORLD.rank != 0:
        return
    with output.ResultsFolder(tmp_path / "out") as folder:
        assert scene.write_tables(folder, tables) == ["voids"]
    out = tmp_path / "out"
    assert not (out / "voids.csv").exists() and (out / "fibres.csv").is_file()
    cols, units = output.read_npz(out / "voids.npz")
    assert np.array_equal(cols["faces"], np.arange(n)) and units["volume_m3"] == "m^3"
    assert scene.table_notes(tables) == [
        "tables longer than 4 rows are written as .npz only (output.read_npz): voids.npz "
        "(5 rows)"]
