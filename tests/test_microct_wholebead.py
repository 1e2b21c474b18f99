# SPDX-License-Identifier: MIT
"""The microct scene on the dask engine: a folder of TIFF slices through S0–S11 and maps.

The dask engine's whole-volume results equal the in-memory engine's (same thresholds from the
global histogram, the same objects); the maps pool back to the whole volume exactly; the ROIs
picked from the maps are characterised as in-memory ROIs; bad ``[compute]``/``[maps]`` keys are
refused by ``check`` before any computation.
"""

import json
import re
import textwrap
from pathlib import Path

from mpi4py import MPI

import numpy as np
import pytest

from fenicsvoid import cases, cli, output
from fenicsvoid.microct import synthetic
from fenicsvoid.microct.scene import CONTRACT

tifffile = pytest.importorskip("tifffile")
pytest.importorskip("dask")


def _shared(tmp_path):
    return Path(MPI.COMM_WORLD.bcast(str(tmp_path), root=0))


@pytest.fixture(scope="module")
def slices(tmp_path_factory):
    """A synthetic bead written as one TIFF file per plane (rank 0), 64 × 72 × 80 voxels."""
    root = Path(MPI.COMM_WORLD.bcast(str(tmp_path_factory.mktemp("slices")), root=0))
    folder = root / "scan"
    bead = synthetic.synthetic_bead(size=80, seed=7, noise=0.02, orientation="z")
    grey = bead.grey[:64, :72, :80]
    if MPI.COMM_WORLD.rank == 0:
        folder.mkdir()
        for k, plane in enumerate(grey):
            tifffile.imwrite(folder / f"slice_{k:04d}.tif", plane)
    MPI.COMM_WORLD.Barrier()
    return folder, grey


def _case(folder, path, body, comm=MPI.COMM_WORLD):
    text = textwrap.dedent(f"""\
        scene = "microct"
        title = "TIFF slices on the dask engine"
        [volume]
        path = "{folder}"
        voxel_size = 1.4e-6
        """) + textwrap.dedent(body)
    if comm.rank == 0:
        path.write_text(text)
    comm.Barrier()
    return cases.load_case(path)


def _run(case, out, comm=MPI.COMM_WORLD):
    cli.run_case(case, out, comm)
    return json.loads((out / "summary.json").read_text())


def _close(a, b, where=""):
    if isinstance(a, dict):
        for k in a:
            _close(a[k], b[k], f"{where}.{k}")
    elif a is None or b is None:
        assert a is None and b is None, where
    else:
        np.testing.assert_allclose(np.asarray(a, float), np.asarray(b, float), rtol=1e-12,
                                   atol=1e-300, err_msg=where)


def test_dask_engine_equals_memory_engine_and_maps_pool_back(slices, tmp_path):
    folder, grey = slices
    tmp = _shared(tmp_path)
    mem = _case(folder, tmp / "mem.toml", """\
        [compute]
        engine = "memory"
        [output]
        figures = false
        """)
    dsk = _case(folder, tmp / "dask.toml", """\
        [compute]
        engine = "dask"
        workers = 1
        chunk = 24
        [maps]
        block = 16
        roi_size = 24
        [output]
        figures = true
        """)
    ref = _run(mem, tmp / "out_mem")
    got = _run(dsk, tmp / "out_dask")
    for key in CONTRACT + ("theta_vf", "theta_vt", "d_vf", "segment_count", "tips"):
        _close(got[key], ref[key], key)
    assert got["segmentation"]["I"]["thresholds"] == ref["segmentation"]["I"]["thresholds"]
    # the maps pooled over every block are the whole volume's values (exact counts)
    whole = got["maps"]["whole"]
    assert whole["voxels"] == grey.size
    assert whole["void_fraction"] == got["volume_fractions"]["void"]
    assert whole["fibre_fraction"] == got["volume_fractions"]["fibre"]
    assert whole["tip_void_fraction"] == pytest.approx(
        got["fraction_void_volume_at_fibre_tips"], rel=1e-12)
    assert got["maps"]["grid"] == [4, 5, 5]  # partial blocks kept: ceil(64, 72, 80 / 16)
    assert got["compute"]["engine"] == "dask" and got["compute"]["chunks"] == [24, 24, 24]
    # ROIs I–IV by position, each a 24³ cube characterised in memory with its sub-volumes
    assert sorted(got["rois"]) == ["I", "II", "III", "IV"]
    corners = {k: v["corner"] for k, v in got["rois"].items()}
    assert corners["I"][1] < corners["II"][1] < corners["IV"][1]  # base, centre, top in y
    assert corners["III"][2] > corners["II"][2]  # the free edge at large x
    for name, roi in got["rois"].items():
        assert sum(roi["volume_fractions"].values()) == pytest.approx(1.0, abs=1e-12)
        assert roi["map_values"]["voxels"] > 0
    out = tmp / "out_dask"
    for name in ("maps.xdmf", "maps.h5", "maps.npz", "maps.png", "representative_size.png",
                 "voids.csv", "fibres.csv", "roi_II/labels.npy"):
        assert (out / name).exists(), name
    voids, units = output.read_csv(out / "voids.csv")
    assert len(voids["volume_m3"]) == got["void_count"]
    assert units["equivalent_diameter_m"] == "m" and units["faces"] == "voxel^2"
    d = voids["equivalent_diameter_m"]
    assert np.mean(d[np.isfinite(d)]) == pytest.approx(got["void_equivalent_diameter_mean"],
                                                       rel=1e-10)   # 12 digits on disk
    for path in out.rglob("*.csv"):   # every table states its units, the ROIs' too
        header = path.read_text(encoding="utf-8").splitlines()[0].split(",")
        assert all(re.fullmatch(r"[A-Za-z0-9_]+ \[[^\]]+\]", c) for c in header), path


@pytest.mark.parametrize("body, key", [
    ('[compute]\nengine = "gpu"\n', "[compute] engine"),
    ('[compute]\nengine = "dask"\nscheduler = "localhost:8786"\n', "[compute] scheduler"),
    ('[compute]\nchunk = 4\n', "[compute] chunk"),
    ('[maps]\nblock = 200\n', "[maps] block"),
    ('[maps]\nblock = 16\nroi_size = 60\n', "[maps] roi_size"),
    ('[maps]\nsizes = [8, 16]\n', "[maps] sizes"),
])
def test_check_refuses_bad_compute_and_maps_keys(slices, tmp_path, body, key):
    folder, _ = slices
    tmp = _shared(tmp_path)
    with pytest.raises(cases.CaseError, match=key.replace("[", r"\[").replace("]", r"\]")):
        _case(folder, tmp / "bad.toml", body)


def test_check_refuses_corner_rois_on_the_dask_engine(slices, tmp_path):
    folder, _ = slices
    tmp = _shared(tmp_path)
    with pytest.raises(cases.CaseError, match=r"\[volume\] roi_size"):
        _case(folder, tmp / "corners.toml", """\
            roi_size = 16
            roi_corners = [[0, 0, 0]]
            [compute]
            engine = "dask"
            """)


@pytest.mark.skip_in_parallel
def test_two_workers_give_the_same_summary(slices, tmp_path):
    """A local cluster of 2 worker processes: the same whole-volume results."""
    folder, _ = slices
    one = _case(folder, tmp_path / "one.toml", """\
        [compute]
        engine = "dask"
        workers = 1
        chunk = 32
        progress = false
        """, MPI.COMM_SELF)
    two = _case(folder, tmp_path / "two.toml", """\
        [compute]
        engine = "dask"
        workers = 2
        chunk = 32
        progress = false
        """, MPI.COMM_SELF)
    a = _run(one, tmp_path / "one", MPI.COMM_SELF)
    b = _run(two, tmp_path / "two", MPI.COMM_SELF)
    for key in CONTRACT:
        _close(b[key], a[key], key)
    assert "local cluster: 2 workers" in b["compute"]["scheduler"]


def _bead_case(path, body, comm=MPI.COMM_WORLD):
    if comm.rank == 0:
        path.write_text(textwrap.dedent(body))
    comm.Barrier()
    return cases.load_case(path)


def test_bead_scale_volume_maps_equal_its_exact_truth(tmp_path):
    """A generated bead (noise 0.02 = 1/15 of the grey step: no voxel misclassified) through the
    dask engine: whole-volume fractions and every block of the fraction maps equal the exact
    truth; the void fraction is highest in the centre blocks, as prescribed."""
    tmp = _shared(tmp_path)
    case = _bead_case(tmp / "bead.toml", """\
        scene = "microct"
        title = "bead-scale synthetic"
        [bead]
        shape = [48, 96, 128]
        seed = 4
        chunk = 32
        void_fraction_centre = 0.15
        void_fraction_edge = 0.02
        [compute]
        workers = 1
        chunk = 32
        progress = false
        [maps]
        block = 32
        [output]
        figures = false
        """)
    got = _run(case, tmp / "out")
    truth = got["truth"]
    for k in ("matrix", "fibre", "void"):
        assert truth["errors"]["volume_fractions"][k] == 0.0
    for name in ("void_fraction", "fibre_fraction"):
        assert truth["maps"]["errors"][name]["max"] == 0.0
    assert truth["fibres_placed"] > 50
    maps = np.load(tmp / "out" / "maps.npz")
    vf = maps["void_fraction"] if "void_fraction" in maps else None
    assert vf is not None and vf.shape == (2, 3, 4)
    section = vf.mean(axis=0)  # (y blocks, x blocks)
    centre = section[1, 1:3].mean()
    edge = np.concatenate([section[:, 0], section[:, -1]]).mean()
    assert centre > edge


@pytest.mark.parametrize("body, key", [
    ('[bead]\nshape = [48, 48, 48]\n[compute]\nengine = "memory"\n', r"\[compute\] engine"),
    ('[bead]\nshape = [48, 48, 48]\n[synthetic]\nsize = 32\n', r"\[bead\] shape"),
    ('[bead]\nshape = [48, 48]\n', r"\[bead\] shape"),
    ('[bead]\nshape = [48, 48, 48]\nfibre_fraction = 0.7\n', r"\[bead\] fibre_fraction"),
])
def test_bead_table_refusals(tmp_path, body, key):
    tmp = _shared(tmp_path)
    with pytest.raises(cases.CaseError, match=key):
        _bead_case(tmp / "b.toml", 'scene = "microct"\n' + body)
