# SPDX-License-Identifier: MIT
"""Block maps of a whole bead (fenicsvoid.microct.maps): exact counts, identities, files.

numpy-only tests run on every rank; file writers use rank 0's ``tmp_path`` with one subfolder
per rank; the dask-cluster test runs on rank 0 only (one cluster).
"""

import math
import xml.etree.ElementTree as ET
from pathlib import Path

from mpi4py import MPI

import dask.array as da
import distributed
import h5py
import numpy as np
import pytest
import zarr

from fenicsvoid.microct import analysis, maps, metrics, synthetic
from fenicsvoid.microct.io import to_xyz

H = 1.4e-6
EPS = np.finfo(float).eps


def _random_labels(shape, seed=0, p=(0.8, 0.12, 0.08)):
    rng = np.random.default_rng(seed)
    return rng.choice(3, size=shape, p=p).astype(np.uint8)


def _folder(tmp_path):
    root = Path(MPI.COMM_WORLD.bcast(str(tmp_path), root=0))
    out = root / f"rank{MPI.COMM_WORLD.rank}"
    out.mkdir(parents=True, exist_ok=True)
    return out


def _same_maps(a, b):
    for name in ("voxels", "phase_voxels", "void_fraction", "fibre_fraction", "centres",
                 "orientation_tensor", "segment_length", "segment_count", "void_count",
                 "void_volume", "tip_void_volume", "tip_void_fraction", "void_diameter_mean",
                 "void_sphericity_mean"):
        x, y = getattr(a, name), getattr(b, name)
        assert (x is None) == (y is None), name
        if x is not None:
            np.testing.assert_array_equal(x, y, err_msg=name)
    assert a.shape == b.shape and a.block == b.block and a.axes == b.axes


def _void_table(n=40, shape=(40, 48, 56), seed=3):
    rng = np.random.default_rng(seed)
    volume = rng.integers(1, 30, n) * H ** 3
    return {"centroid": rng.random((n, 3)) * (np.array(shape) - 1),
            "volume": volume, "equivalent_diameter": metrics.equivalent_diameter(volume),
            "sphericity": rng.uniform(0.5, 0.8, n), "category": rng.integers(0, 3, n)}


def _segment_table(n=50, shape=(40, 48, 56), seed=4):
    rng = np.random.default_rng(seed)
    d = rng.standard_normal((n, 3))
    return {"midpoint": rng.random((n, 3)) * (np.array(shape) - 1),
            "direction": d / np.linalg.norm(d, axis=1, keepdims=True),
            "length": rng.uniform(5, 50, n) * H}


# ----------------------------------------------------------------------------- counts


@pytest.mark.parametrize("block", [7, 12, 64])
def test_block_fractions_are_exact_counts_and_dask_matches_numpy(block):
    shape = (40, 48, 56)
    lab = _random_labels(shape)
    m = maps.block_maps(lab, block=block, spacing=H, voids=_void_table(),
                        segments=_segment_table())
    assert m.grid == tuple(math.ceil(s / block) for s in shape)
    for idx in np.ndindex(*m.grid):
        sl = tuple(slice(i * block, (i + 1) * block) for i in idx)
        expected = np.bincount(lab[sl].ravel(), minlength=3)
        np.testing.assert_array_equal(m.phase_voxels[idx], expected)
        assert m.voxels[idx] == lab[sl].size           # partial blocks keep their count
        assert m.void_fraction[idx] == expected[2] / lab[sl].size
        assert m.fibre_fraction[idx] == expected[1] / lab[sl].size
    # chunks that align with nothing (13, 17, 20 against blocks of 7, 12, 64)
    lazy = da.from_array(lab, chunks=(13, 17, 20))
    _same_maps(m, maps.block_maps(lazy, block=block, spacing=H, voids=_void_table(),
                                  segments=_segment_table()))


def test_representative_size_counts_every_side_in_one_pass_exactly():
    """The study's sides from one read of each chunk: the same maps as one side at a time,
    on chunks that align with no side (dask) and on slabs (numpy)."""
    shape = (40, 48, 56)
    lab = _random_labels(shape)
    sizes = (5, 7, 12, 16, 30)
    lazy = da.from_array(lab, chunks=(13, 17, 20))
    for volume in (lab, lazy):
        rs = maps.representative_size(volume, sizes=sizes, spacing=H, voids=_void_table(),
                                      segments=_segment_table())
        for side, m in zip(rs.sizes, rs.maps, strict=True):
            _same_maps(m, maps.block_maps(lab, block=side, spacing=H, voids=_void_table(),
                                          segments=_segment_table()))
            for idx in np.ndindex(*m.grid):
                sl = tuple(slice(i * side, (i + 1) * side) for i in idx)
                np.testing.assert_array_equal(m.phase_voxels[idx],
                                              np.bincount(lab[sl].ravel(), minlength=3))


def test_zarr_volume_is_read_in_slabs_and_through_dask(tmp_path):
    folder = _folder(tmp_path)
    lab = _random_labels((40, 48, 56), seed=12)
    z = zarr.open_array(str(folder / "labels.zarr"), mode="w", shape=lab.shape,
                        chunks=(16, 16, 16), dtype="u1")
    z[...] = lab
    ref = maps.block_maps(lab, block=12, spacing=H)
    _same_maps(ref, maps.block_maps(z, block=12, spacing=H))
    _same_maps(ref, maps.block_maps(da.from_array(z, chunks=(16, 16, 16)), block=12, spacing=H))


def test_voxel_weighted_mean_of_block_fractions_is_the_volume_fraction():
    lab = _random_labels((40, 48, 56), seed=1)
    whole = metrics.phase_fractions(lab)
    m = maps.block_maps(lab, block=9, spacing=H)
    assert np.array_equal(m.phase_voxels.sum(axis=(0, 1, 2)), np.bincount(lab.ravel()))
    assert m.voxels.sum() == lab.size
    pooled = maps.pooled_values(m)
    assert pooled["void_fraction"] == whole["void"]
    assert pooled["fibre_fraction"] == whole["fibre"]
    # the same identity from the float fractions: rounding of one product per block
    for name, phase in (("void_fraction", "void"), ("fibre_fraction", "fibre")):
        mean = np.sum(getattr(m, name) * m.voxels) / m.voxels.sum()
        assert mean == pytest.approx(whole[phase], rel=4 * EPS * m.voxels.size)


def test_block_centres_in_the_physical_frame():
    # axes "z-xy": planes along z, rows towards −x, columns along y
    shape, block = (10, 12, 7), 4
    m = maps.block_maps(np.zeros(shape, np.uint8), block=block, spacing=H, axes="z-xy")
    # row block 0 holds rows 0..3, i.e. x index 11..8 of to_xyz: centre (9.5 + 0.5) h
    assert m.centres[0, 0, 0] == pytest.approx([10 * H, 2 * H, 2 * H], rel=1e-12)
    # the partial column block (rows 8..11 full, columns 4..6) along y
    assert m.centres[0, 2, 1] == pytest.approx([2 * H, 5.5 * H, 2 * H], rel=1e-12)
    assert np.all(m.centres[..., 0] > 0) and np.all(m.centres[..., 0] < 12 * H)


# ----------------------------------------------------------------------------- tables


def test_orientation_tensor_of_a_hand_made_segment_table():
    shape, L = (32, 32, 32), 10 * H
    # block (0, 0, 0): one segment along x of length 2L, one along z of length L (V8);
    # block (1, 1, 1): one segment at 45° in the x–z plane, given unnormalised;
    # a midpoint on the face 15.5 between two blocks goes to the upper one (block 1).
    segments = {"midpoint": np.array([[3.0, 4.0, 5.0], [15.49, 0.0, 15.49], [20.0, 20.0, 20.0],
                                      [15.5, 0.0, 0.0]]),
                "direction": np.array([[1.0, 0, 0], [0, 0, 1.0], [3.0, 0, 3.0], [0, 1.0, 0]]),
                "length": np.array([2 * L, L, L, L])}
    m = maps.block_maps(np.zeros(shape, np.uint8), block=16, spacing=H, segments=segments)
    a = m.orientation_tensor
    np.testing.assert_allclose(a[0, 0, 0], np.diag([2 / 3, 0, 1 / 3]), atol=4 * EPS)
    np.testing.assert_allclose(a[1, 1, 1], [[0.5, 0, 0.5], [0, 0, 0], [0.5, 0, 0.5]],
                               atol=4 * EPS)
    np.testing.assert_allclose(a[1, 0, 0], np.diag([0.0, 1.0, 0.0]), atol=4 * EPS)
    assert m.segment_count.sum() == 4 and m.segment_count[0, 0, 0] == 2
    assert m.segment_length[0, 0, 0] == pytest.approx(3 * L, rel=4 * EPS)
    empty = m.segment_count == 0
    assert empty.sum() == 5 and np.all(np.isnan(a[empty]))
    full = ~empty
    np.testing.assert_allclose(np.trace(a[full], axis1=-2, axis2=-1), 1.0, atol=4 * EPS)
    # random table: every block equals Eq. (3.5) over its own segments, trace 1
    seg = _segment_table(n=200, shape=shape, seed=8)
    m = maps.block_maps(np.zeros(shape, np.uint8), block=16, spacing=H, segments=seg)
    b = np.floor((seg["midpoint"] + 0.5) / 16).astype(int)
    for idx in np.ndindex(*m.grid):
        sel = np.all(b == idx, axis=1)
        expected, _ = metrics.orientation_tensors(seg["direction"][sel], seg["length"][sel])
        np.testing.assert_allclose(m.orientation_tensor[idx], expected, atol=1e-14)
        assert np.trace(m.orientation_tensor[idx]) == pytest.approx(1.0, abs=1e-14)


def test_void_maps_of_a_hand_made_void_table():
    shape = (32, 32, 32)
    v = np.array([8.0, 2.0, 6.0, 5.0]) * H ** 3
    voids = {"centroid": np.array([[1.0, 1.0, 1.0], [2.0, 3.0, 4.0], [10.0, 0.0, 0.0],
                                   [20.0, 20.0, 20.0]]),
             "volume": v, "equivalent_diameter": metrics.equivalent_diameter(v),
             "sphericity": np.array([0.6, 0.8, 0.7, 0.5]), "category": np.array([1, 0, 1, 2])}
    m = maps.block_maps(np.zeros(shape, np.uint8), block=16, spacing=H, voids=voids)
    # block (0, 0, 0): voids 0, 1, 2 (tip, matrix, tip); block (1, 1, 1): void 3 (fibre)
    assert m.void_count[0, 0, 0] == 3 and m.void_count[1, 1, 1] == 1
    assert m.void_count.sum() == 4
    assert m.tip_void_fraction[0, 0, 0] == pytest.approx(14 / 16, rel=4 * EPS)
    assert m.tip_void_fraction[1, 1, 1] == 0.0          # voids, none at a tip: 0, not NaN
    assert m.void_volume[0, 0, 0] == pytest.approx(16 * H ** 3, rel=4 * EPS)
    d = metrics.equivalent_diameter(v)
    assert m.void_diameter_mean[0, 0, 0] == pytest.approx(d[:3].mean(), rel=4 * EPS)
    assert m.void_sphericity_mean[0, 0, 0] == pytest.approx(0.7, rel=4 * EPS)
    empty = m.void_count == 0
    assert empty.sum() == 6
    for name in ("tip_void_fraction", "void_diameter_mean", "void_sphericity_mean"):
        assert np.all(np.isnan(getattr(m, name)[empty])), name
    pooled = maps.pooled_values(m)
    assert pooled["tip_void_fraction"] == pytest.approx(14 / 21, rel=4 * EPS)
    assert pooled["void_diameter_mean"] == pytest.approx(d.mean(), rel=4 * EPS)


@pytest.fixture(scope="module")
def bead_characterisation():
    bead = synthetic.synthetic_bead(size=64, seed=11)
    ch = analysis.characterise(bead.labels, spacing=bead.parameters.voxel_size)
    return bead, ch


def test_whole_volume_block_reproduces_the_characterisation(bead_characterisation):
    bead, ch = bead_characterisation
    voids, segments = maps.tables_for_maps(ch)
    mt = ch.metrics
    assert mt["void_count"] > 20 and mt["segment_count"] > mt["fibre_count"]  # split fibres
    m = maps.block_maps(bead.labels, block=64, spacing=ch.spacing, voids=voids,
                        segments=segments)
    assert m.grid == (1, 1, 1)
    # rounding only: sums over the same voids in another order
    assert m.tip_void_fraction[0, 0, 0] == pytest.approx(
        mt["fraction_void_volume_at_fibre_tips"], rel=1e-12)
    assert m.void_count[0, 0, 0] == mt["void_count"]
    assert m.void_diameter_mean[0, 0, 0] == pytest.approx(mt["void_equivalent_diameter_mean"],
                                                          rel=1e-12)
    assert m.void_sphericity_mean[0, 0, 0] == pytest.approx(mt["void_sphericity_mean"],
                                                            rel=1e-12)
    np.testing.assert_allclose(m.orientation_tensor[0, 0, 0], mt["orientation_tensor"],
                               atol=1e-14)
    assert m.void_fraction[0, 0, 0] == mt["volume_fractions"]["void"]
    assert m.fibre_fraction[0, 0, 0] == mt["volume_fractions"]["fibre"]
    # every segment midpoint lies on its fibre: a fibre voxel
    q = np.rint(segments["midpoint"]).astype(int)
    assert np.all(bead.labels[tuple(q.T)] == 1)
    # finer blocks pool back to the same values
    fine = maps.pooled_values(maps.block_maps(bead.labels, block=16, spacing=ch.spacing,
                                              voids=voids, segments=segments))
    assert fine["void_fraction"] == mt["volume_fractions"]["void"]
    assert fine["tip_void_fraction"] == pytest.approx(mt["fraction_void_volume_at_fibre_tips"],
                                                      rel=1e-12)
    np.testing.assert_allclose(fine["orientation_tensor"], mt["orientation_tensor"], atol=1e-14)


def test_ground_truth_segments_sit_at_the_axis_midpoints(bead_characterisation):
    bead, _ = bead_characterisation
    ch = analysis.characterise(bead.labels, spacing=bead.parameters.voxel_size,
                               fibres=bead.truth)
    _, segments = maps.tables_for_maps(ch)
    mids = np.array([(f.ends[0] + f.ends[1]) / 2 for f in ch.fibres.fibres if f.voxels > 0])
    np.testing.assert_allclose(segments["midpoint"], mids, atol=1e-12)


# ----------------------------------------------------------------------------- files


@pytest.mark.parametrize("shape, block, axes", [((32, 48, 64), 16, "z-xy"),
                                                ((30, 40, 50), 16, "zyx")])
def test_xdmf_and_hdf5_round_trip(tmp_path, shape, block, axes):
    folder = _folder(tmp_path)
    lab = _random_labels(shape, seed=5)
    m = maps.block_maps(lab, block=block, spacing=H, axes=axes, voids=_void_table(shape=shape),
                        segments=_segment_table(shape=shape))
    xdmf, h5, npz = maps.write_xdmf(m, folder / f"maps_{shape[0]}.xdmf")
    root = ET.parse(xdmf).getroot()
    grid = root.find("Domain/Grid")
    topo, geo = grid.find("Topology"), grid.find("Geometry")
    xyz_cells = to_xyz(np.zeros(m.grid), axes).shape            # (X, Y, Z) blocks
    xyz_shape = to_xyz(np.zeros(shape), axes).shape             # (X, Y, Z) voxels
    assert [int(v) for v in topo.get("Dimensions").split()] == [c + 1 for c in xyz_cells[::-1]]
    if all(s % block == 0 for s in shape):
        assert topo.get("TopologyType") == "3DCoRectMesh"
        assert geo.get("GeometryType") == "ORIGIN_DXDYDZ"
        origin, spacing = (np.array(d.text.split(), float) for d in geo.findall("DataItem"))
        np.testing.assert_array_equal(origin, 0.0)
        np.testing.assert_allclose(spacing, block * H, rtol=1e-15)
        # the grid spans the volume: nodes · spacing = (Z, Y, X) voxels · h
        np.testing.assert_allclose(np.array(xyz_cells[::-1]) * spacing,
                                   np.array(xyz_shape[::-1]) * H, rtol=1e-15)
    else:
        assert topo.get("TopologyType") == "3DRectMesh"
        assert geo.get("GeometryType") == "VXVYVZ"
        with h5py.File(h5, "r") as f:
            for k, name in enumerate("xyz"):
                nodes = f[f"geometry/{name}"][()]
                assert nodes[0] == 0.0 and nodes[-1] == pytest.approx(xyz_shape[k] * H)
                assert np.all(np.diff(nodes) > 0)
    lab_xyz = to_xyz(lab, axes)
    with h5py.File(h5, "r") as f:
        for att in grid.findall("Attribute"):
            name = att.get("Name")
            ref = att.find("DataItem").text.split(":/")[1]
            data = f[ref][()]
            dims = [int(v) for v in att.find("DataItem").get("Dimensions").split()]
            assert list(data.shape) == dims
            if name == "orientation_tensor":
                assert att.get("AttributeType") == "Tensor" and dims[-1] == 9
                xyz = np.stack([to_xyz(m.orientation_tensor[..., i, j], axes)
                                for i in range(3) for j in range(3)], axis=-1)
                np.testing.assert_array_equal(data, np.transpose(xyz, (2, 1, 0, 3)))
            else:
                expected = np.transpose(to_xyz(getattr(m, name), axes), (2, 1, 0))
                np.testing.assert_array_equal(data, expected)
        assert {a.get("Name") for a in grid.findall("Attribute")} >= {
            "void_fraction", "fibre_fraction", "orientation_tensor", "tip_void_fraction",
            "void_diameter_mean", "void_sphericity_mean", "voxels"}
        # independent check of the ordering on a grid of full blocks: cell (iz, iy, ix) is the
        # void fraction of the physical block x ∈ [ix, ix + 1)·block, ... of to_xyz(labels)
        if all(s % block == 0 for s in shape):
            vf = f["void_fraction"][()]
            for iz, iy, ix in [(0, 0, 0), (1, 2, 0), (0, 1, 1)]:
                sl = (slice(ix * block, (ix + 1) * block), slice(iy * block, (iy + 1) * block),
                      slice(iz * block, (iz + 1) * block))
                assert vf[iz, iy, ix] == np.count_nonzero(lab_xyz[sl] == 2) / block ** 3
    _same_maps(m, maps.load_maps(npz))


def test_maps_figure_is_written_with_section_averages(tmp_path):
    folder = _folder(tmp_path)
    shape, block = (32, 48, 64), 16
    lab = _random_labels(shape, seed=6)
    m = maps.block_maps(lab, block=block, spacing=H, voids=_void_table(shape=shape),
                        segments=_segment_table(shape=shape))
    rois = maps.pick_rois(shape, size=16)
    fig = maps.maps_figure(m, folder / "maps.png", rois=rois, roi_size=16, title="test")
    assert (folder / "maps.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    panels = [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]
    assert len(panels) == 6 and len(fig.axes) == 12                 # six colour bars
    # panel 1: void fraction of each (x, y) column of blocks over all of z, from the voxels
    shown = panels[0].collections[0].get_array().reshape(48 // block, 64 // block)
    lab_xyz = to_xyz(lab, "zyx")
    for iy in range(3):
        for ix in range(4):
            col = lab_xyz[ix * block:(ix + 1) * block, iy * block:(iy + 1) * block, :]
            assert shown[iy, ix] == np.count_nonzero(col == 2) / col.size
    assert sorted(t.get_text() for t in panels[0].texts) == ["I", "II", "III", "IV"]
    assert panels[0].get_xlim() == pytest.approx((0.0, 64 * H * 1e3))
    assert panels[0].get_ylim() == pytest.approx((0.0, 48 * H * 1e3))
    # without tables the table panels say so
    fig = maps.maps_figure(maps.block_maps(lab, block=block, spacing=H))
    assert sum(t.get_text() == "not measured" for ax in fig.axes for t in ax.texts) == 4


# ----------------------------------------------------------------------------- ROIs


def test_pick_rois_by_position_in_the_section():
    rois = maps.pick_rois((64, 96, 128), size=32)
    # margin 8; z (P) centred at 16; I y low, II centre, III x high, IV y high
    assert rois == {"I": (16, 8, 48), "II": (16, 32, 48), "III": (16, 32, 88),
                    "IV": (16, 56, 48)}
    # y runs towards −y along the rows: "near the base" is at the high row index
    flipped = maps.pick_rois((64, 96, 128), axes="z-yx", size=32)
    assert flipped["I"] == (16, 56, 48) and flipped["IV"] == (16, 8, 48)
    # z along the columns
    other = maps.pick_rois((96, 128, 64), axes="yxz", size=32)
    assert other == {"I": (8, 48, 16), "II": (32, 48, 16), "III": (32, 88, 16),
                     "IV": (56, 48, 16)}
    with pytest.raises(ValueError, match="roi_size: expected size"):
        maps.pick_rois((64, 96, 128), size=64)
    with pytest.raises(ValueError, match="roi_size"):
        maps.pick_rois((64, 96, 128), size=0)


def test_roi_values_on_block_aligned_rois_equal_the_roi_counts():
    shape, block = (64, 96, 128), 16
    lab = _random_labels(shape, seed=9)
    m = maps.block_maps(lab, block=block, spacing=H)
    rois = maps.pick_rois(shape, size=32, margin=16)
    values = maps.roi_values(m, rois, 32)
    for name, c in rois.items():
        crop = lab[tuple(slice(k, k + 32) for k in c)]
        whole = metrics.phase_fractions(crop)
        assert values[name]["blocks"] == 8
        assert values[name]["void_fraction"] == whole["void"]
        assert values[name]["fibre_fraction"] == whole["fibre"]
    assert maps.roi_values(m, {"V": (0, 0, 0)}, 4)["V"]["blocks"] == 0
    assert math.isnan(maps.roi_values(m, {"V": (0, 0, 0)}, 4)["V"]["void_fraction"])


# ----------------------------------------------------------------------------- noise


def _poisson_bead(n=96, seed=7):
    """2×2×2 voids and fibres on the even lattice, independently, with a gradient along x."""
    rng = np.random.default_rng(seed)
    c = n // 2
    x = (np.arange(c) + 0.5) / c
    p_void, p_fibre = 0.04 + 0.12 * x, 0.08 - 0.04 * x       # means 0.10 and 0.06
    u = rng.random((c, c, c))
    cell = np.where(u < p_void, 2, np.where(u < p_void + p_fibre, 1, 0)).astype(np.uint8)
    lab = np.repeat(np.repeat(np.repeat(cell, 2, 0), 2, 1), 2, 2)
    return lab, p_void, p_fibre


def test_noise_of_a_poisson_field_falls_like_block_to_the_minus_three_halves():
    lab, p_void, p_fibre = _poisson_bead()
    sizes = np.array([8, 12, 16, 24])
    rep = maps.representative_size(lab, sizes=sizes, spacing=H, tolerance=0.15)
    for name, p in (("void_fraction", p_void), ("fibre_fraction", p_fibre)):
        noise = rep.noise[name]
        slope = np.polyfit(np.log(sizes), np.log(noise), 1)[0]
        # −3/2 for a Poisson field; ±0.3 covers the sampling error of the RMS at 24³
        # (64 blocks: ≈ 10 % on the noise over a log-range of ln 3)
        assert -1.8 < slope < -1.2, (name, slope)
        # the analytic scatter: a block of B³ voxels holds B³/8 lattice cells, each 8 voxels of
        # the phase with probability p: σ² = 8 p(1 − p)/B³. The RMS over n blocks has a
        # relative sampling error ≈ 1/√(2n): 1.7 % at 8³ (1728 blocks), 3.1 % at 12³ (512);
        # the bounds are ≈ 3.5 and 3 of them (without the 1/(1 + 1/2k) factor the noise
        # would be 10–17 % high)
        expected = np.sqrt(8 * np.mean(p * (1 - p)) / sizes[:2] ** 3) / p.mean()
        assert noise[0] == pytest.approx(expected[0], rel=0.06)
        assert noise[1] == pytest.approx(expected[1], rel=0.1)
    # predicted fibre noise: 0.17 at 16³, 0.095 at 24³ (void: 0.13, 0.072)
    assert rep.size == 24
    assert maps.representative_size(lab, sizes=sizes, spacing=H, tolerance=0.01).size is None


def test_a_linear_gradient_of_full_planes_has_zero_noise():
    # in every x-plane n the voids fill k(n) = ⌊n/6⌋ of the 16 cells of a 4×4 tile of the
    # (z, y) plane and the fibres k'(n) = ⌊(95 − n)/12⌋ others: the block fractions are affine
    # in the block index along x for blocks of 12 and 24, constant along z and y.
    P, M, N = 48, 48, 96
    j = (np.arange(P)[:, None, None] % 4) * 4 + np.arange(M)[None, :, None] % 4
    n = np.arange(N)[None, None, :]
    lab = np.where(j < n // 6, 2, np.where(j >= 16 - (95 - n) // 12, 1, 0)).astype(np.uint8)
    rep = maps.representative_size(lab, sizes=(12, 24), spacing=H, tolerance=1e-9)
    for m in rep.maps:
        assert np.ptp(m.void_fraction) > 0.5 and np.ptp(m.fibre_fraction) > 0.2
    np.testing.assert_array_equal(rep.noise["void_fraction"], 0.0)
    np.testing.assert_array_equal(rep.noise["fibre_fraction"], 0.0)
    assert rep.size == 12


# ----------------------------------------------------------------------------- errors


def test_bad_input_is_refused_with_the_key():
    lab = np.zeros((8, 8, 8), np.uint8)
    lab[3, 3, 3] = 3
    with pytest.raises(ValueError, match="labels: expected values 0"):
        maps.block_maps(lab, block=4, spacing=H)
    with pytest.raises(ValueError, match="labels: expected values 0"):
        maps.block_maps(da.from_array(lab, chunks=3), block=4, spacing=H)
    with pytest.raises(ValueError, match="labels: expected integer"):
        maps.block_maps(lab.astype(float), block=4, spacing=H)
    with pytest.raises(ValueError, match="block: expected a positive integer"):
        maps.block_maps(lab, block=0, spacing=H)
    with pytest.raises(ValueError, match="spacing"):
        maps.block_maps(lab, block=4, spacing=-1.0)
    ok = np.zeros((8, 8, 8), np.uint8)
    voids = _void_table(n=3, shape=(8, 8, 8))
    voids.pop("sphericity")
    with pytest.raises(ValueError, match="voids: expected a key 'sphericity'"):
        maps.block_maps(ok, block=4, spacing=H, voids=voids)
    seg = _segment_table(n=3, shape=(8, 8, 8))
    seg["length"] = -seg["length"]
    with pytest.raises(ValueError, match="segments: expected non-negative 'length'"):
        maps.block_maps(ok, block=4, spacing=H, segments=seg)
    with pytest.raises(ValueError, match="tolerance"):
        maps.representative_size(ok, sizes=(4,), spacing=H, tolerance=0.0)


# ----------------------------------------------------------------------------- cluster


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       dashboard_address=None)
    cl = distributed.Client(cluster)
    yield cl
    cl.close()
    cluster.close()


@pytest.mark.skip_in_parallel
def test_dask_cluster_gives_the_numpy_maps(client):
    lab, _, _ = _poisson_bead(n=64, seed=2)
    shape = lab.shape
    voids, segments = _void_table(shape=shape), _segment_table(shape=shape)
    lazy = da.from_array(lab, chunks=(24, 20, 28))
    for block in (10, 16):
        ref = maps.block_maps(lab, block=block, spacing=H, voids=voids, segments=segments)
        got = maps.block_maps(lazy, block=block, spacing=H, voids=voids, segments=segments)
        _same_maps(ref, got)
    a = maps.representative_size(lab, sizes=(8, 16), spacing=H)
    b = maps.representative_size(lazy, sizes=(8, 16), spacing=H)
    assert a.size == b.size
    for name in a.noise:
        np.testing.assert_array_equal(a.noise[name], b.noise[name])
