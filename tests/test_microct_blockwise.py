# SPDX-License-Identifier: MIT
"""Chunked S1, S3 and S4 (spec 03 §3) on dask arrays against the in-memory functions.

Every comparison is exact equality: the chunked histogram, thresholds, class centres,
detection record and labels of :mod:`fenicsvoid.microct.blockwise` against
:mod:`fenicsvoid.microct.segment` on synthetic bead volumes (uint8, uint16, float32), the 3×3×3
median and outlier median with their automatic τ, and the connected components (numbering
included) against ``features.label_components`` on random masks at densities 0.1, 0.3 (near the
26-connected percolation threshold) and 0.6 and on thin lines and a helix crossing many chunk
borders, with chunks that do not divide the volume. dask's threaded scheduler serves every test
but the last ones, which run on a two-worker ``distributed`` cluster (rank 0 only: one cluster).
"""

import functools
from pathlib import Path

from mpi4py import MPI

import dask
import dask.array as da
import numpy as np
import pytest
from scipy import ndimage

from fenicsvoid.microct import blockwise, features, segment, synthetic

SHAPE = (64, 50, 70)
ODD_CHUNKS = (17, 23, 31)
"""Chunks that divide no axis of :data:`SHAPE`."""
DTYPES = ("uint8", "uint16", "float32")
CONNECTIVITIES = (6, 18, 26)


def _tmp(tmp_path):
    """Rank 0's tmp folder on every rank; each rank writes its own files in it."""
    root = Path(MPI.COMM_WORLD.bcast(str(tmp_path), root=0)) / f"rank{MPI.COMM_WORLD.rank}"
    root.mkdir(parents=True, exist_ok=True)
    return root


@pytest.fixture(scope="module")
def grey():
    """Synthetic bead grey volumes, 64³, σ_n = 0.05, by dtype."""
    return {dt: synthetic.synthetic_bead(size=64, noise=0.05, seed=11, dtype=dt).grey
            for dt in DTYPES}


def _random_mask(density, seed, shape=SHAPE):
    return np.random.default_rng(seed).random(shape) < density


def _assert_same(a, b):
    """Equality of nested dicts of numbers, NaN equal to NaN."""
    if isinstance(a, dict):
        assert a.keys() == b.keys()
        for key in a:
            _assert_same(a[key], b[key])
    else:
        assert a == b or (a != a and b != b), (a, b)


def _assert_labels(mask, chunks, connectivity, **kw):
    """Chunked labels and objects equal the in-memory ones; returns n."""
    ref, n_ref = features.label_components(mask, connectivity=connectivity)
    lab, n = blockwise.label(da.from_array(mask, chunks=chunks), connectivity=connectivity,
                             **kw)
    assert n == n_ref
    assert lab.chunks == da.from_array(mask, chunks=chunks).chunks
    out = lab.compute()
    assert out.dtype == ref.dtype == np.int32
    np.testing.assert_array_equal(out, ref)
    sizes, slices = blockwise.objects(lab, n, **kw)
    assert sizes.dtype == np.int64
    np.testing.assert_array_equal(sizes, np.bincount(ref.ravel()))
    assert slices == ndimage.find_objects(ref)
    lab2, n2, sizes2, lo, hi = blockwise.label_boxes(da.from_array(mask, chunks=chunks),
                                                     connectivity=connectivity, **kw)
    assert n2 == n
    np.testing.assert_array_equal(lab2.compute(), ref)
    np.testing.assert_array_equal(sizes2, sizes)
    np.testing.assert_array_equal(lo, [[s.start for s in sl] for sl in slices] or
                                  np.zeros((0, 3), int))
    np.testing.assert_array_equal(hi, [[s.stop for s in sl] for sl in slices] or
                                  np.zeros((0, 3), int))
    return n


@pytest.mark.parametrize("connectivity", CONNECTIVITIES)
def test_scipy_numbers_components_in_raster_order(connectivity):
    """The numbering rule :func:`blockwise.label` reproduces: label k's first voxel (C order)
    comes before label k + 1's."""
    for seed, density in enumerate((0.1, 0.3, 0.6)):
        lab, n = features.label_components(_random_mask(density, seed, (40, 37, 45)),
                                           connectivity=connectivity)
        flat = lab.ravel()
        nz = np.flatnonzero(flat)
        values, first = np.unique(flat[nz], return_index=True)
        np.testing.assert_array_equal(values, np.arange(1, n + 1))
        assert np.all(np.diff(nz[first]) > 0)


@pytest.mark.parametrize("chunks", [ODD_CHUNKS, SHAPE])
@pytest.mark.parametrize("connectivity", CONNECTIVITIES)
@pytest.mark.parametrize("density", [0.1, 0.3, 0.6])
def test_label_random_masks(density, connectivity, chunks):
    n = _assert_labels(_random_mask(density, int(10 * density)), chunks, connectivity)
    assert n > 0


def _helix(shape, *, radius, pitch, centre):
    """Face-connected voxel path of a helix along P (one component for 6, 18 and 26)."""
    t = np.linspace(0.0, 2 * np.pi * (shape[0] - 1) / pitch, 20 * shape[0])
    pts = np.rint(np.stack([t * pitch / (2 * np.pi), centre[0] + radius * np.cos(t),
                            centre[1] + radius * np.sin(t)], axis=1)).astype(int)
    path = [pts[0]]
    for p in pts[1:]:
        for axis in range(3):  # one axis at a time: face neighbours only
            while path[-1][axis] != p[axis]:
                q = path[-1].copy()
                q[axis] += np.sign(p[axis] - q[axis])
                path.append(q)
    return np.array(path)


def _lines(shape, count, seed):
    """Straight digital lines between random points, steps along up to three axes at once."""
    rng = np.random.default_rng(seed)
    points = []
    for _ in range(count):
        a, b = rng.random((2, 3)) * (np.array(shape) - 1)
        steps = int(np.abs(b - a).max()) + 1
        points.append(np.rint(a + np.linspace(0, 1, steps + 1)[:, None] * (b - a)))
    return np.concatenate(points).astype(int)


def _crossings(path, chunks):
    """Steps of a voxel path that change chunk."""
    block = np.stack([p // c for p, c in zip(path.T, chunks, strict=True)], axis=1)
    return int(np.any(block[1:] != block[:-1], axis=1).sum())


@pytest.mark.parametrize("connectivity", CONNECTIVITIES)
def test_label_helix_and_lines_across_chunks(connectivity):
    shape, chunks = (48, 40, 44), (16, 14, 15)
    path = _helix(shape, radius=14.0, pitch=12.0, centre=(19.5, 21.5))
    assert _crossings(path, chunks) >= 20  # the helix does cross many borders
    mask = np.zeros(shape, bool)
    mask[tuple(path.T)] = True
    assert _assert_labels(mask, chunks, connectivity) == 1
    lines = _lines(shape, 25, seed=5)
    assert _crossings(lines, chunks) >= 50
    mask[tuple(lines.T)] = True
    _assert_labels(mask, chunks, connectivity)


def test_label_synchronous_scheduler_and_thin_chunks():
    """The ``compute`` hook, and chunks one plane thick."""
    mask = _random_mask(0.3, 2, (30, 33, 35))
    sync = functools.partial(dask.compute, scheduler="synchronous")
    chunks = ((1, 12, 1, 16), (33,), (7, 1, 27))
    _assert_labels(mask, chunks, 26, compute=sync)
    _assert_labels(mask, chunks, 6, compute=sync)


def test_label_from_zarr(tmp_path):
    """A mask read chunk by chunk from a zarr store (as the out-of-core pipeline stores it)."""
    import zarr

    mask = _random_mask(0.3, 4)
    path = str(_tmp(tmp_path) / "mask.zarr")
    z = zarr.open(path, mode="w", shape=mask.shape, chunks=ODD_CHUNKS, dtype=bool)
    z[...] = mask
    stored = da.from_array(zarr.open(path, mode="r"), chunks=ODD_CHUNKS)
    ref, n_ref = features.label_components(mask)
    lab, n = blockwise.label(stored)
    assert n == n_ref
    np.testing.assert_array_equal(lab.compute(), ref)


def test_label_empty_and_full_masks():
    for fill, n_expected in ((False, 0), (True, 1)):
        mask = np.full((20, 21, 22), fill)
        assert _assert_labels(mask, (8, 9, 10), 26) == n_expected


def test_label_refuses_bad_input():
    with pytest.raises(ValueError, match="connectivity: expected 6, 18 or 26, found 8"):
        blockwise.label(da.zeros((4, 4, 4), dtype=bool), connectivity=8)
    with pytest.raises(ValueError, match=r"mask: expected a 3-D array \(P, M, N\)"):
        blockwise.label(da.zeros((4, 4), dtype=bool))


def test_objects_with_missing_labels():
    """Sizes and boxes of labels 0..n where some labels (and the largest) have no voxel."""
    rng = np.random.default_rng(8)
    lab = rng.integers(0, 9, (30, 26, 28)).astype(np.int32)
    lab[lab == 4] = 0
    lab[5:9, 3:4, 20:27] = 12  # one small box
    n = 15
    sizes, slices = blockwise.objects(da.from_array(lab, chunks=(7, 11, 9)), n)
    np.testing.assert_array_equal(sizes, np.bincount(lab.ravel(), minlength=n + 1))
    assert slices == ndimage.find_objects(lab, max_label=n)
    assert slices[11] == (slice(5, 9), slice(3, 4), slice(20, 27))
    assert slices[3] is None and slices[14] is None


def test_boxes_are_the_slices_as_arrays():
    """boxes(): row k - 1 holds label k's find_objects corners, -1 for an absent label."""
    rng = np.random.default_rng(9)
    lab = rng.integers(0, 9, (30, 26, 28)).astype(np.int32)
    lab[lab == 4] = 0
    lab[29, 25, 27] = 11  # a one-voxel label in the last corner
    n = 13
    sizes, lo, hi = blockwise.boxes(da.from_array(lab, chunks=(7, 11, 9)), n)
    np.testing.assert_array_equal(sizes, np.bincount(lab.ravel(), minlength=n + 1))
    assert lo.shape == hi.shape == (n, 3) and lo.dtype == hi.dtype == np.int64
    for k, sl in enumerate(ndimage.find_objects(lab, max_label=n)):
        if sl is None:
            assert (lo[k] == -1).all() and (hi[k] == -1).all()
        else:
            assert tuple(lo[k]) == tuple(s.start for s in sl)
            assert tuple(hi[k]) == tuple(s.stop for s in sl)
    np.testing.assert_array_equal(hi[10], [30, 26, 28])
    np.testing.assert_array_equal(lo[10], [29, 25, 27])


def test_objects_refuses_bad_input():
    lab = da.from_array(np.arange(27, dtype=np.int16).reshape(3, 3, 3), chunks=2)
    with pytest.raises(ValueError, match=r"labels: expected values in 0\.\.20, found 0\.\.26"):
        blockwise.objects(lab, 20)
    with pytest.raises(ValueError, match="labels: expected integer labels, found float64"):
        blockwise.objects(lab.astype(float), 26)
    with pytest.raises(ValueError, match="n: expected an integer label count ≥ 0, found -1"):
        blockwise.objects(lab, -1)


@pytest.mark.parametrize("bins", [1024, 64])
@pytest.mark.parametrize("dtype", DTYPES)
def test_histogram(grey, dtype, bins):
    """Both edge rules: one bin per value (uint8 with 1024 bins) and equal bins; the maximum
    falls in the right-closed last bin."""
    vol = grey[dtype]
    counts, edges = blockwise.histogram(da.from_array(vol, chunks=ODD_CHUNKS), bins=bins)
    ref_counts, ref_edges = segment.histogram(vol, bins=bins)
    assert counts.dtype == np.int64
    np.testing.assert_array_equal(edges, ref_edges)
    np.testing.assert_array_equal(counts, ref_counts)
    assert counts.sum() == vol.size and counts[-1] >= 1


def test_histogram_refuses_non_finite(grey):
    vol = grey["float32"].copy()
    vol[40, 30, 60] = np.nan
    with pytest.raises(ValueError, match=r"volume: grey values must be finite \(found NaN"):
        blockwise.histogram(da.from_array(vol, chunks=ODD_CHUNKS))
    with pytest.raises(ValueError, match="volume: expected integer or floating grey values"):
        blockwise.histogram(da.zeros((4, 4, 4), dtype=bool))


@pytest.mark.parametrize("method", segment.METHODS)
@pytest.mark.parametrize("dtype", DTYPES)
def test_segment_phases(grey, dtype, method):
    vol = grey[dtype]
    seg = blockwise.segment_phases(da.from_array(vol, chunks=ODD_CHUNKS), method=method)
    ref = segment.segment_phases(vol, method=method)
    assert isinstance(seg, segment.Segmentation)
    assert seg.thresholds == ref.thresholds
    np.testing.assert_array_equal(seg.centres, ref.centres)
    assert (seg.method, seg.present) == (ref.method, ref.present)
    _assert_same(seg.detection, ref.detection)
    assert isinstance(seg.labels, da.Array)
    labels = seg.labels.compute()
    assert labels.dtype == np.uint8
    np.testing.assert_array_equal(labels, ref.labels)
    assert set(np.unique(labels)) == {segment.MATRIX, segment.FIBRE, segment.VOID}


def test_segment_phases_refuses_what_segment_refuses():
    two = np.zeros((6, 7, 8), np.uint8)
    two[3:] = 200
    with pytest.raises(ValueError, match="method: expected one of min_error, kmeans, "):
        blockwise.segment_phases(da.from_array(two), method="otsu")
    for method, match in (("multiotsu", "volume: 2 grey levels cannot give three classes"),
                          ("kmeans", "counts: 2 occupied bins cannot give 3 classes")):
        with pytest.raises(ValueError, match=match):
            segment.segment_phases(two, method=method)
        with pytest.raises(ValueError, match=match):
            blockwise.segment_phases(da.from_array(two, chunks=3), method=method)


def _crop_with_outliers(vol, shape, seed):
    """A crop of ``shape`` with 1 % salt-and-pepper voxels at the dtype's extremes."""
    crop = vol[:shape[0], 5:5 + shape[1], 3:3 + shape[2]].copy()
    rng = np.random.default_rng(seed)
    hit = rng.random(crop.shape) < 0.01
    top = 1.0 if crop.dtype == np.float32 else np.iinfo(crop.dtype).max
    crop[hit] = np.where(rng.random(hit.sum()) < 0.5, 0, top).astype(crop.dtype)
    return crop


@pytest.mark.parametrize("dtype", DTYPES)
def test_median_denoise(grey, dtype):
    vol = _crop_with_outliers(grey[dtype], (41, 37, 43), 1)
    for chunks in ((13, 17, 19), ((1, 20, 20), (37,), (10, 33))):
        out = blockwise.median_denoise(da.from_array(vol, chunks=chunks)).compute()
        assert out.dtype == vol.dtype
        np.testing.assert_array_equal(out, segment.median_denoise(vol))


@pytest.mark.parametrize("dtype", DTYPES)
def test_outlier_median(grey, dtype):
    """Automatic τ (exact medians of an odd and an even voxel count) and a given τ; the float
    volumes exceed the 65 536 values gathered at once, so the selection histograms first."""
    for shape, tau in (((47, 41, 45), 0.0), ((48, 40, 44), 0.0), ((41, 37, 43), 0.07)):
        vol = _crop_with_outliers(grey[dtype], shape, 2)
        tau = tau if dtype == "float32" else tau * np.iinfo(vol.dtype).max
        out, used = blockwise.outlier_median(da.from_array(vol, chunks=(24, 21, 23)), tau=tau)
        ref, ref_used = segment.outlier_median(vol, tau=tau)
        assert used == ref_used and used > 0
        assert out.dtype == vol.dtype
        computed = out.compute()
        np.testing.assert_array_equal(computed, ref)
        assert np.count_nonzero(computed != vol) > 0


def test_order_statistics_narrowing():
    """The exact selection behind the float τ, with a gathering limit small enough to need
    several histogram passes, ties (a value repeated beyond the limit) and a rank at the top."""
    rng = np.random.default_rng(6)
    x = rng.standard_normal((20, 21, 22)).astype(np.float32)
    x[rng.random(x.shape) < 0.2] = np.float32(0.125)
    ranks = [0, 4000, x.size // 2 - 1, x.size // 2, x.size - 1]
    sync = functools.partial(dask.compute, scheduler="synchronous")
    got = blockwise._order_statistics(da.from_array(x, chunks=(7, 8, 9)), ranks, sync,
                                      bounds=(x.min(), x.max()), bins=8, limit=40)
    assert got == [float(v) for v in np.sort(x.ravel())[ranks]]


def test_outlier_median_refuses_negative_tau(grey):
    with pytest.raises(ValueError, match="tau: expected a threshold ≥ 0"):
        blockwise.outlier_median(da.from_array(grey["uint8"]), tau=-1.0)


@pytest.fixture(scope="module")
def client():
    """A two-worker ``distributed`` cluster, the default scheduler while it lives."""
    import distributed

    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       dashboard_address=None)
    client = distributed.Client(cluster)
    yield client
    client.close()
    cluster.close()


@pytest.mark.skip_in_parallel
def test_label_and_objects_on_cluster(client):
    _assert_labels(_random_mask(0.3, 3), (30, 27, 40), 26)


@pytest.mark.skip_in_parallel
def test_segment_phases_on_cluster(client, grey):
    vol = grey["uint16"]
    darr = da.from_array(vol, chunks=ODD_CHUNKS)
    counts, edges = blockwise.histogram(darr)
    ref_counts, ref_edges = segment.histogram(vol)
    np.testing.assert_array_equal(edges, ref_edges)
    np.testing.assert_array_equal(counts, ref_counts)
    seg = blockwise.segment_phases(darr, method="min_error")
    ref = segment.segment_phases(vol, method="min_error")
    assert seg.thresholds == ref.thresholds
    np.testing.assert_array_equal(seg.labels.compute(), ref.labels)


@pytest.mark.skip_in_parallel
def test_median_filters_on_cluster(client, grey):
    """The median, and the outlier median with τ from the exact counts (uint16), through an
    explicit ``compute`` on the client."""

    def compute(*collections):
        return tuple(client.gather(client.compute(list(collections))))

    vol = _crop_with_outliers(grey["uint16"], (48, 40, 44), 3)
    darr = da.from_array(vol, chunks=(24, 21, 23))
    np.testing.assert_array_equal(blockwise.median_denoise(darr).compute(),
                                  segment.median_denoise(vol))
    out, tau = blockwise.outlier_median(darr, compute=compute)
    ref, ref_tau = segment.outlier_median(vol)
    assert tau == ref_tau
    np.testing.assert_array_equal(client.compute(out).result(), ref)
