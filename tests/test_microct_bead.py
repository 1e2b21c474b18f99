# SPDX-License-Identifier: MIT
"""Bead-scale synthetic volumes: chunk-independent labels, the zarr store, exact block truth.

numpy-only tests run on every rank with fixed seeds; each rank writes its stores in its own
subfolder of rank 0's temporary folder. The test on a dask cluster runs on rank 0 only.
"""

import dataclasses
import math
from pathlib import Path

from mpi4py import MPI

import numpy as np
import pytest

from fenicsvoid.microct import bead, synthetic

SMALL = bead.BeadScaleParameters(shape=(64, 48, 96), chunk=16, seed=3)


@pytest.fixture(scope="module")
def small_tables():
    return bead.bead_tables(SMALL)


@pytest.fixture(scope="module")
def small_volume(small_tables):
    """Labels, void ids and grey values of SMALL assembled from its generation chunks."""
    labels = np.zeros(SMALL.shape, np.uint8)
    void_id = np.zeros(SMALL.shape, np.int32)
    grey = np.zeros(SMALL.shape, SMALL.dtype)
    for region in bead.chunk_regions(SMALL.shape, SMALL.chunk):
        labels[region], void_id[region] = bead.chunk_labels(small_tables, region)
        lab, grey[region] = bead.rasterise_chunk(SMALL, small_tables, region)
        assert np.array_equal(lab, labels[region])
    return labels, void_id, grey


@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as c, distributed.Client(c) as client:
        yield client


def _folder(tmp_path):
    """This rank's own subfolder of rank 0's temporary folder."""
    root = Path(MPI.COMM_WORLD.bcast(str(tmp_path), root=0))
    folder = root / f"rank{MPI.COMM_WORLD.rank}"
    folder.mkdir()
    return folder


def _assemble(tables, chunk):
    labels = np.zeros(tables.shape, np.uint8)
    for region in bead.chunk_regions(tables.shape, chunk):
        labels[region] = bead.chunk_labels(tables, region)[0]
    return labels


def _read(dst, name):
    import zarr

    return zarr.open_array(str(dst / name), mode="r")[...]


@pytest.mark.parametrize("key, value, match", [
    ("shape", (64, 48), "shape"), ("void_fraction_centre", 0.6, "void_fraction_centre"),
    ("a_zz_edge", 1.2, "a_zz_edge"), ("grey_levels", (0.5, 0.2, 0.8), "grey_levels"),
    ("chunk", 4, "chunk"), ("aspect_ratio_max", 1.5, "aspect_ratio_max"),
    ("dtype", "int8", "dtype"), ("axes", "zyy", "axes"), ("orientation_nodes", 1, "nodes")])
def test_parameters_refuse_bad_values(key, value, match):
    with pytest.raises(ValueError, match=match):
        bead.BeadScaleParameters(**{key: value})


def test_prescribed_fields_at_centre_edge_and_midway():
    p = SMALL
    P, M, N = p.shape
    # index points (p, m, n): centre; edge midpoints ξ = ±1 (x faces) and η = ±1 (y faces);
    # ξ = 1/2 on the x axis, where the smoothstep is exactly 1/2
    points = np.array([[5, (M - 1) / 2, (N - 1) / 2], [5, (M - 1) / 2, -0.5],
                       [5, (M - 1) / 2, N - 0.5], [5, -0.5, (N - 1) / 2],
                       [5, M - 0.5, (N - 1) / 2], [5, (M - 1) / 2, 0.75 * N - 0.5]])
    void, a = bead.target_fields(p, points)
    mid = 0.5 * (p.void_fraction_centre + p.void_fraction_edge)
    expected = [p.void_fraction_centre] + [p.void_fraction_edge] * 4 + [mid]
    assert void == pytest.approx(expected, abs=1e-14)
    a_zz = [p.a_zz_centre] + [p.a_zz_edge] * 4 + [0.5 * (p.a_zz_centre + p.a_zz_edge)]
    assert a[:, 2, 2] == pytest.approx(a_zz, abs=1e-14)
    assert np.trace(a, axis1=1, axis2=2) == pytest.approx(np.ones(6), abs=1e-14)
    assert a[:, 0, 0] == pytest.approx(a[:, 1, 1], abs=0)          # equal split
    assert np.count_nonzero(a - np.einsum("kii,ij->kij", a, np.eye(3))) == 0   # diagonal


def test_labels_do_not_depend_on_the_chunking(small_tables, small_volume):
    labels = small_volume[0]
    assert np.array_equal(_assemble(small_tables, 32), labels)
    assert np.array_equal(_assemble(small_tables, 24), labels)        # partial chunks
    whole, _ = bead.chunk_labels(small_tables, (slice(None),) * 3)     # one call
    assert np.array_equal(whole, labels)
    counts = np.bincount(labels.ravel(), minlength=3)
    assert counts[1] > 0 and counts[2] > 0


def test_labels_equal_the_synthetic_voxelisers(small_tables, small_volume):
    # independent rasterisation with synthetic's whole-volume voxelisers: fibres first, then
    # voids over matrix only (the same rules; equality is exact since no voxel centre lies
    # within rounding of an object surface for these random tables)
    ref = np.zeros(SMALL.shape, np.uint8).ravel()
    f, v = small_tables.fibres, small_tables.voids
    for c, p, length, d in zip(f["centre"], f["direction"], f["length"], f["diameter"],
                               strict=True):
        ref[synthetic.cylinder_voxels(SMALL.shape, c, p, length, d)] = 1
    for c, axis, (a, b) in zip(v["centre"], v["axis"], v["semi_axes"], strict=True):
        idx = synthetic.spheroid_voxels(SMALL.shape, c, axis, a, b)
        ref[idx[ref[idx] == 0]] = 2
    assert np.array_equal(ref.reshape(SMALL.shape), small_volume[0])


def test_placement_keeps_the_clearance_and_ignores_hash_cell_and_chunk(small_tables):
    f = small_tables.fibres
    q0 = f["centre"] - 0.5 * f["length"][:, None] * f["direction"]
    q1 = f["centre"] + 0.5 * f["length"][:, None] * f["direction"]
    gaps = [synthetic.segment_distances(q0[i], q1[i], q0[:i], q1[:i]).min()
            for i in range(1, len(q0))]
    assert min(gaps) >= SMALL.fibre_diameter + SMALL.gap                 # brute force O(n²)
    other = bead.bead_tables(dataclasses.replace(SMALL, hash_cell=17.0, chunk=32))
    for kind in ("fibres", "voids"):          # neither the hash grid nor the chunk matters
        for key, value in getattr(small_tables, kind).items():
            assert np.array_equal(getattr(other, kind)[key], value)
    stats = small_tables.stats
    assert stats["nominal_placed"] >= stats["nominal_target"]


def test_pair_checks_grow_linearly_with_the_fibre_count():
    # fixed r = 8 (l = 40 voxels), no voids (no tip margin): 4× the volume holds ~4× the fibres;
    # an all-pairs test would make 16× the checks
    counts = []
    for shape in ((64, 128, 128), (64, 256, 256)):
        p = bead.BeadScaleParameters(shape=shape, aspect_ratio=8.0, void_fraction_centre=0.0,
                                     void_fraction_edge=0.0)
        fibres, stats = bead.place_fibres(p, np.random.default_rng(11))
        counts.append((len(fibres["length"]), stats["pair_checks"]))
    (n1, c1), (n4, c4) = counts
    assert 3.5 < n4 / n1 < 4.5
    assert c4 / c1 <= 5.0
    assert (c4 / n4) / (c1 / n1) < 1.25


def test_store_holds_what_the_chunks_return_and_refuses_an_existing_dst(
        tmp_path, small_tables, small_volume):
    folder = _folder(tmp_path)
    dst = folder / "bead.zarr"
    returned = bead.write_bead(SMALL, dst, tables=small_tables)
    assert returned is small_tables
    labels, _, grey = small_volume
    assert np.array_equal(_read(dst, "labels"), labels)
    assert np.array_equal(_read(dst, "grey"), grey)
    assert sorted(p.name for p in folder.iterdir()) == ["bead.zarr"]
    params, tables = bead.read_truth(dst)
    assert params == SMALL
    for kind in ("fibres", "voids"):
        for key, value in getattr(small_tables, kind).items():
            assert np.array_equal(getattr(tables, kind)[key], value)
    import zarr

    attrs = zarr.open_group(str(dst), mode="r").attrs
    assert attrs["phase_voxels"] == np.bincount(labels.ravel(), minlength=3).tolist()
    with pytest.raises(ValueError, match="dst: expected a path that does not exist"):
        bead.write_bead(SMALL, dst, tables=small_tables)
    assert sorted(p.name for p in folder.iterdir()) == ["bead.zarr"]


def test_failed_write_leaves_nothing_behind(tmp_path, small_tables, monkeypatch):
    folder = _folder(tmp_path)
    original = bead.rasterise_chunk

    def failing(params, tables, region):
        if region[0].start == 32 and region[1].start == 16:
            raise RuntimeError("disk full")
        return original(params, tables, region)

    monkeypatch.setattr(bead, "rasterise_chunk", failing)
    with pytest.raises(RuntimeError, match="disk full"):
        bead.write_bead(SMALL, folder / "bead.zarr", tables=small_tables)
    assert list(folder.iterdir()) == []


def _label_counts(tables, volume, block):
    """Voxels, fibre, void and tip-void voxels of each block, counted on the whole volume."""
    labels, void_id, _ = volume
    tip = np.concatenate([[False], tables.voids["kind"] == 0])[void_id] & (labels == 2)
    nb = tuple(-(-n // block) for n in labels.shape)
    out = np.zeros((4,) + nb, np.int64)
    for idx in np.ndindex(nb):
        region = tuple(slice(i * block, (i + 1) * block) for i in idx)
        lab = labels[region]
        out[(slice(None),) + idx] = (lab.size, np.count_nonzero(lab == 1),
                                     np.count_nonzero(lab == 2), np.count_nonzero(tip[region]))
    return out


def test_block_truth_counts_equal_the_labels(small_tables, small_volume):
    block = 20            # 64, 48, 96 → 4, 3, 5 blocks, the last of each partial
    labels = small_volume[0]
    truth = bead.block_truth(SMALL, small_tables, block)
    assert truth.voxels.shape == (4, 3, 5)
    voxels, fibre, void, tip = _label_counts(small_tables, small_volume, block)
    assert np.array_equal(truth.voxels, voxels)
    assert np.array_equal(truth.fibre_voxels, fibre)
    assert np.array_equal(truth.void_voxels, void)
    assert np.array_equal(truth.tip_void_voxels, tip)
    assert tip.sum() > 0 and (void - tip).sum() > 0
    assert np.array_equal(truth.fibre_fraction, truth.fibre_voxels / truth.voxels)
    assert np.array_equal(truth.void_fraction, truth.void_voxels / truth.voxels)
    assert truth.fibre_voxels.sum() == np.count_nonzero(labels == 1)
    defined = truth.fibre_length > 0
    a = truth.orientation_tensor[defined]
    assert np.trace(a, axis1=1, axis2=2) == pytest.approx(np.ones(len(a)), abs=1e-12)
    assert np.abs(a - np.swapaxes(a, 1, 2)).max() < 1e-15
    assert np.linalg.eigvalsh(a).min() > -1e-12
    assert np.isnan(truth.orientation_tensor[~defined]).all()
    # the clipped lengths add up to each fibre's length inside the volume
    f = small_tables.fibres
    inside = sum(max(0.0, t1 - t0) for t0, t1 in (synthetic.clip_segment(c, p, L, SMALL.shape)
                 for c, p, L in zip(f["centre"], f["direction"], f["length"], strict=True)))
    assert truth.fibre_length.sum() == pytest.approx(inside, rel=1e-12)


def test_block_orientation_is_the_clipped_length_average():
    # Eq. (3.5) on a hand-made table, blocks of 32 in a 64³ volume (index axes p, m, n are
    # z, y, x): A along x from n = 0 to 40 crosses the plane n = 31.5 (31.5 + 8.5 voxels);
    # B along z from p = 25 to 55 crosses p = 31.5 (6.5 + 23.5); C at 45° in the x–z plane
    # leaves the volume through p = n = 63.5 after 10 + 3.5·√2 voxels.
    s = math.sqrt(0.5)
    fibres = {"centre": np.array([[16.0, 16, 20], [40, 10, 10], [60, 50, 60]]),
              "direction": np.array([[0.0, 0, 1], [1, 0, 0], [s, 0, s]]),
              "length": np.array([40.0, 30, 20]), "diameter": np.full(3, 5.0)}
    voids = {"centre": np.zeros((0, 3)), "axis": np.zeros((0, 3)),
             "semi_axes": np.zeros((0, 2)), "diameter": np.zeros(0),
             "kind": np.zeros(0, np.int8), "fibre": np.zeros(0, np.int64)}
    params = bead.BeadScaleParameters(shape=(64, 64, 64), chunk=32)
    tables = bead.BeadTables(params.shape, fibres, voids, index_cell=params.chunk)
    truth = bead.block_truth(params, tables, 32)
    lc = 10.0 + 3.5 * math.sqrt(2.0)
    expected_length = np.zeros((2, 2, 2))
    expected_length[0, 0, 0] = 31.5 + 6.5
    expected_length[0, 0, 1] = 8.5
    expected_length[1, 0, 0] = 23.5
    expected_length[1, 1, 1] = lc
    assert truth.fibre_length == pytest.approx(expected_length, abs=1e-12)
    a = truth.orientation_tensor          # physical (x, y, z)
    assert a[0, 0, 0] == pytest.approx(np.diag([31.5 / 38, 0, 6.5 / 38]), abs=1e-14)
    assert a[0, 0, 1] == pytest.approx(np.diag([1.0, 0, 0]), abs=1e-14)
    assert a[1, 0, 0] == pytest.approx(np.diag([0.0, 0, 1]), abs=1e-14)
    assert a[1, 1, 1] == pytest.approx(0.5 * np.array([[1.0, 0, 1], [0, 0, 0], [1, 0, 1]]),
                                       abs=1e-14)
    assert np.isnan(a[0, 1, 0]).all()
    # the block fractions see exactly the rasterised fibres
    labels = bead.chunk_labels(tables, (slice(None),) * 3)[0]
    assert truth.fibre_voxels.sum() == np.count_nonzero(labels == 1) > 0


def test_centre_has_more_voids_and_less_alignment_than_the_edge():
    # A15 trend on a thin slab (many distinct fibres per voxel): r = 10 and tip voids of
    # d = 10 voxels, so that the regions hold ~100 tip voids and ~500 voxels of fibre axis.
    # Regions by the block centre: ρ < 0.5 (centre, 12 blocks) and ρ > 0.9 (edge, 20 blocks).
    # Seeds 0–5 give ϑ_v 0.068–0.090 (centre) vs 0.019–0.051 (edge) and a_zz 0.61–0.69 vs
    # 0.78–0.92; the tip share of the void voxels is 0.88–0.91 for a prescribed 0.9.
    p = bead.BeadScaleParameters(shape=(24, 192, 192), chunk=32, seed=1, aspect_ratio=10.0,
                                 tip_void_diameter=10.0)
    tables = bead.bead_tables(p)
    truth = bead.block_truth(p, tables, 24)
    centres = 0.5 * (truth.corner + np.minimum(truth.corner + 24, p.shape) - 1)
    rho = np.hypot(*bead.section_coordinates(p, centres))
    regions = {"centre": rho < 0.5, "edge": rho > 0.9}
    void, target_void, a_zz, target_a_zz = {}, {}, {}, {}
    for name, m in regions.items():
        void[name] = truth.void_voxels[m].sum() / truth.voxels[m].sum()
        target_void[name] = truth.target_void_fraction[m].mean()
        weight = truth.fibre_length[m]
        a_zz[name] = np.sum(np.nan_to_num(truth.orientation_tensor[m][:, 2, 2]) * weight) \
            / weight.sum()
        target_a_zz[name] = truth.target_orientation_tensor[m][:, 2, 2].mean()
    assert void["centre"] - void["edge"] > 0.25 * (target_void["centre"] - target_void["edge"])
    assert a_zz["edge"] - a_zz["centre"] > 0.25 * (target_a_zz["edge"] - target_a_zz["centre"])
    share = truth.tip_void_voxels.sum() / truth.void_voxels.sum()
    assert share == pytest.approx(p.tip_void_fraction, abs=0.1)


@pytest.mark.parametrize("dtype", ["uint8", "uint16", "float32"])
def test_grey_levels_recover_the_labels_at_zero_noise(small_tables, dtype):
    p = bead.BeadScaleParameters(shape=SMALL.shape, chunk=SMALL.chunk, seed=SMALL.seed,
                                 noise=0.0, dtype=dtype)
    region = (slice(16, 48), slice(0, 48), slice(32, 96))
    labels, grey = bead.rasterise_chunk(p, small_tables, region)
    assert grey.dtype == np.dtype(dtype)
    top = {"uint8": 255, "uint16": 65535, "float32": 1.0}[dtype]
    levels = np.array(p.grey_levels) * top                    # void, matrix, fibre
    nearest = np.argmin(np.abs(grey[..., None] - levels), axis=-1)
    assert np.array_equal(np.array([2, 0, 1])[nearest], labels)


def test_grey_noise_is_reproducible_per_chunk(small_tables, small_volume):
    region = (slice(16, 32), slice(16, 32), slice(48, 64))
    labels, grey = bead.rasterise_chunk(SMALL, small_tables, region)
    assert np.array_equal(grey, small_volume[2][region])
    wider = (slice(16, 32), slice(16, 32), slice(48, 80))
    labels_w, grey_w = bead.rasterise_chunk(SMALL, small_tables, wider)
    assert np.array_equal(labels_w[..., :16], labels)               # labels: any chunking
    assert not np.array_equal(grey_w[..., :16], grey)              # noise: seeded per chunk
    # σ_n = 0.02 of the uint8 range: the deviations from the levels have that SD (±10 %)
    lut = np.rint(np.array([SMALL.grey_levels[1], SMALL.grey_levels[2],
                            SMALL.grey_levels[0]]) * 255)
    sd = np.std(grey_w.astype(float) - lut[labels_w]) / 255
    assert sd == pytest.approx(SMALL.noise, rel=0.1)


def test_regions_outside_the_volume_are_refused(small_tables):
    with pytest.raises(ValueError, match="region"):
        bead.chunk_labels(small_tables, (slice(0, 65), slice(None), slice(None)))
    with pytest.raises(ValueError, match="region"):
        bead.chunk_labels(small_tables, (slice(0, 8), slice(None)))
    with pytest.raises(ValueError, match="block"):
        bead.block_truth(SMALL, small_tables, 0)


@pytest.mark.skip_in_parallel
def test_cluster_gives_the_same_store_and_block_truth(tmp_path, small_tables, small_volume,
                                                      cluster):
    dst = tmp_path / "bead.zarr"
    bead.write_bead(SMALL, dst, client=cluster, tables=small_tables)
    labels, _, grey = small_volume
    assert np.array_equal(_read(dst, "labels"), labels)
    assert np.array_equal(_read(dst, "grey"), grey)
    remote = bead.block_truth(SMALL, small_tables, 20, client=cluster)
    counts = (remote.voxels, remote.fibre_voxels, remote.void_voxels, remote.tip_void_voxels)
    assert np.array_equal(np.stack(counts), _label_counts(small_tables, small_volume, 20))
