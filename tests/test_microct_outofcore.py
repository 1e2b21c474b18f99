# SPDX-License-Identifier: MIT
"""The chunked pipeline (S4–S10 on dask) against the in-memory one on volumes that fit.

Equality is the test: the same components, fibres, tips and voids in the same order, every
count exactly and every float to rounding (1e-12 relative: the chunked reductions sum in
another order). Synthetic beads (spec 03 §7) with fibres and voids cut by many chunk borders;
an absent phase; a 2-worker dask cluster. Every test is a serial computation (numpy and dask's
own schedulers, no MPI): it runs on rank 0 only, since a second rank would repeat it.
"""

from pathlib import Path

import numpy as np
import pytest

from fenicsvoid.microct import analysis, maps, outofcore, synthetic
from fenicsvoid.microct.parameters import PipelineParameters

da = pytest.importorskip("dask.array")

pytestmark = pytest.mark.skip_in_parallel

H = 1.4e-6
RTOL = 1e-12


def _scratch(tmp_path, name):
    return Path(tmp_path) / name


def _assert_tables_equal(a, b, where="tables"):
    if isinstance(a, dict):
        assert set(a) == set(b), where
        for k in a:
            _assert_tables_equal(a[k], b[k], f"{where}[{k}]")
        return
    x, y = np.asarray(a), np.asarray(b)
    assert x.shape == y.shape, where
    if x.dtype.kind in "biu" and y.dtype.kind in "biu":
        np.testing.assert_array_equal(x, y, err_msg=where)
    else:
        np.testing.assert_allclose(x.astype(float), y.astype(float), rtol=RTOL, atol=1e-300,
                                   equal_nan=True, err_msg=where)


def _metrics_equal(a, b):
    for k in a:
        va, vb = a[k], b[k]
        if isinstance(va, dict | list) or np.ndim(va):
            _assert_tables_equal(_plain(va), _plain(vb), k)
        elif isinstance(va, float) and np.isnan(va):
            assert np.isnan(vb), k
        else:
            assert va == pytest.approx(vb, rel=RTOL, abs=1e-300), k


def _plain(v):
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    if isinstance(v, list) and v and isinstance(v[0], dict):
        return {str(i): _plain(x) for i, x in enumerate(v)}
    return np.asarray(v, float) if not isinstance(v, str) else np.zeros(0)


@pytest.fixture(scope="module")
def bead():
    return synthetic.synthetic_bead(size=64, seed=11, orientation="isotropic")


@pytest.mark.parametrize("chunks", [(24, 20, 28), (16, 16, 16), (64, 64, 64)])
def test_chunked_equals_in_memory(bead, chunks, tmp_path):
    """Every table and metric of the chunked pipeline equals the in-memory pipeline's."""
    params = PipelineParameters()
    ref = analysis.characterise(bead.labels, spacing=H, params=params)
    got = outofcore.characterise_chunked(da.from_array(bead.labels, chunks=chunks), spacing=H,
                                         params=params, scratch=_scratch(tmp_path, "s"))
    assert got.tables["fibres"]["length"].size == ref.tables["fibres"]["length"].size > 5
    assert got.tables["voids"]["voxels"].size == ref.tables["voids"]["voxels"].size > 5
    _assert_tables_equal(got.tables, ref.tables)
    _metrics_equal(got.metrics, ref.metrics)
    # the fibre_id volume itself (the hand-over's phase tags) is the in-memory one
    import zarr

    fid = np.asarray(zarr.open(got.stores["fibre_id"], mode="r")[...])
    np.testing.assert_array_equal(fid, ref.fibres.fibre_id)
    vlab = np.asarray(zarr.open(got.stores["void_label"], mode="r")[...])
    np.testing.assert_array_equal(vlab, ref.voids.void_label)
    # the positions of the map tables: segment midpoints and void centroids
    voids, segments = maps.tables_for_maps(ref)
    np.testing.assert_allclose(got.segment_midpoint, segments["midpoint"], rtol=RTOL)
    np.testing.assert_allclose(got.void_centroid, voids["centroid"], rtol=RTOL)


def test_grey_intensity_and_filters_equal_in_memory(bead, tmp_path):
    """``fibre_intensity = "grey"``, a void-size filter and 6-connectivity, chunked as in memory."""
    params = PipelineParameters(fibre_intensity="grey", min_void_voxels=8, connectivity=6,
                                tip_region="phase", contact_gap=2)
    grey = synthetic.render_grey(bead.labels, noise=0.0)
    ref = analysis.characterise(bead.labels, spacing=H, params=params, grey=grey)
    got = outofcore.characterise_chunked(da.from_array(bead.labels, chunks=(20, 30, 25)),
                                         spacing=H, params=params, grey=grey,
                                         scratch=_scratch(tmp_path, "g"))
    _assert_tables_equal(got.tables, ref.tables)


def _broken_and_crossing_fibres():
    """Fibres broken by 2-voxel gaps across chunk borders, and two crossing pairs (clusters)."""
    c, d, length = [], [], []
    for y, z in ((12, 12), (40, 20), (24, 50)):  # along axis 2, broken at x ≈ 27
        c += [(z, y, 14), (z, y, 40)]
        d += [(0, 0, 1), (0, 0, 1)]
        length += [22, 22]
    c += [(14, 52, 52), (38, 52, 52)]  # along axis 0
    d += [(1, 0, 0), (1, 0, 0)]
    length += [20, 24]
    s = np.sqrt(0.5)
    c += [(48, 30, 32), (48, 30, 32), (8, 40, 44), (8, 40, 44)]
    d += [(0, 0, 1), (0, s, s), (0, 1, 0), (0, s, -s)]
    length += [40, 40, 36, 36]
    labels, _, _ = synthetic.fibre_volume((64, 64, 64), np.array(c, float), np.array(d, float),
                                          np.array(length, float), diameter=5.0, spacing=H)
    return labels


def test_stitches_and_clusters_across_chunks_equal_in_memory(tmp_path):
    """Fragments stitched across chunk borders and split clusters, chunked as in memory.

    The synthetic bead's fibres keep a clearance, so it has neither: this volume has 8
    stitches and 2 clusters in memory with Debian 12's scikit-image (9 with Debian 13's: the
    thinning differs), every broken fibre's gap on a 16³ chunk border or inside a chunk of
    its neighbour's piece.
    """
    labels = _broken_and_crossing_fibres()
    params = PipelineParameters(fibre_diameter=7e-6)
    ref = analysis.characterise(labels, spacing=H, params=params)
    assert ref.tables["stitches"] >= 4 and ref.tables["clusters"] >= 1  # what is tested
    for chunks in ((16, 16, 16), (27, 21, 29)):
        got = outofcore.characterise_chunked(da.from_array(labels, chunks=chunks), spacing=H,
                                             params=params,
                                             scratch=_scratch(tmp_path, f"s{chunks[1]}"))
        _assert_tables_equal(got.tables, ref.tables)
        _metrics_equal(got.metrics, ref.metrics)


@pytest.mark.parametrize("phase", [1, 2])
def test_an_absent_phase(bead, phase, tmp_path):
    """No fibres (or no voids): empty tables, null means, as in memory."""
    labels = np.where(bead.labels == phase, 0, bead.labels).astype(np.uint8)
    ref = analysis.characterise(labels, spacing=H)
    got = outofcore.characterise_chunked(da.from_array(labels, chunks=32), spacing=H,
                                         scratch=_scratch(tmp_path, f"a{phase}"))
    _assert_tables_equal(got.tables, ref.tables)
    _metrics_equal(got.metrics, ref.metrics)


def test_two_workers_equal_in_memory(bead, tmp_path):
    """The same on a local dask cluster of 2 worker processes."""
    from fenicsvoid.microct.compute import Engine

    ref = analysis.characterise(bead.labels, spacing=H)
    with Engine(workers=2, local_directory=str(tmp_path / "dask")) as engine:
        assert engine.client is not None
        got = outofcore.characterise_chunked(da.from_array(bead.labels, chunks=32), spacing=H,
                                             scratch=tmp_path / "w", engine=engine)
    _assert_tables_equal(got.tables, ref.tables)


def test_a_chunk_reports_only_the_voids_it_holds():
    """S8/S9 per-chunk results grow with the chunk's voids, not with the volume's."""
    shape = (16, 16, 64)
    vl = np.zeros(shape, np.int32)
    for j in range(30):  # 30 one-voxel voids along x, 2 of them in the first chunk
        vl[8, 8, 2 * j + 1] = j + 1
    labels = np.where(vl > 0, 2, 0).astype(np.uint8)
    chunk = (slice(0, 16), slice(0, 16), slice(0, 4))
    lo, hi, _ = outofcore._halo(chunk, 1, shape)
    box = tuple(slice(int(a), int(b)) for a, b in zip(lo, hi, strict=True))
    (f_ids, f_counts), border, (s_ids, sums), phases = outofcore._faces_chunk(
        vl[box], labels[box], chunk, shape)
    np.testing.assert_array_equal(f_ids, [1, 2])
    np.testing.assert_array_equal(f_counts, [6, 6])  # a lone voxel has six faces
    np.testing.assert_array_equal(s_ids, [1, 2])
    np.testing.assert_array_equal(sums, [[8, 8, 1], [8, 8, 3]])
    assert border.size == 0  # x = 0 is matrix here
    assert phases.tolist() == [16 * 16 * 4 - 2, 0, 2]
