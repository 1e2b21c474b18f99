# SPDX-License-Identifier: MIT
"""``[microstructure] voxels`` of the rve scene in every format the micro-CT reader reads.

One asymmetric label volume (x, y, z) written as the hand-over's ``.npy`` (x, y, z), as a
multi-page TIFF and a folder of TIFF slices (pages along z: ``axes = "zyx"``), as HDF5 with
two datasets and as zarr: :func:`load_rve_labels` returns the same (x, y, z) array from each.
Serial (file readers): rank 0 only.
"""

import numpy as np
import pytest

from fenicsvoid import cases
from fenicsvoid.homogenization.case import load_rve_labels

pytestmark = pytest.mark.skip_in_parallel

XYZ = np.random.default_rng(5).choice(np.uint8([0, 1, 2]), (5, 4, 3))


def _case(folder, voxels, extra=""):
    path = folder / "rve.toml"
    path.write_text(f'scene = "rve"\n[microstructure]\nvoxels = "{voxels}"\n{extra}')
    return cases.load_case(path)


def test_npy_in_the_hand_over_order(tmp_path):
    np.save(tmp_path / "l.npy", XYZ)
    np.testing.assert_array_equal(load_rve_labels(_case(tmp_path, "l.npy")), XYZ)


def test_tiff_stack_and_slices_along_z(tmp_path):
    tifffile = pytest.importorskip("tifffile")
    zyx = np.ascontiguousarray(np.transpose(XYZ, (2, 1, 0)))
    tifffile.imwrite(tmp_path / "stack.tif", zyx, photometric="minisblack")
    (tmp_path / "slices").mkdir()
    for k, page in enumerate(zyx):
        tifffile.imwrite(tmp_path / "slices" / f"s_{k:03d}.tif", page, photometric="minisblack")
    for name in ("stack.tif", "slices"):
        got = load_rve_labels(_case(tmp_path, name, 'axes = "zyx"\n'))
        np.testing.assert_array_equal(got, XYZ)
    # read without the mapping, the stack is another (transposed) microstructure
    assert load_rve_labels(_case(tmp_path, "stack.tif")).shape == (3, 4, 5)


def test_hdf5_dataset_and_zarr(tmp_path):
    h5py = pytest.importorskip("h5py")
    zarr = pytest.importorskip("zarr")
    with h5py.File(tmp_path / "v.h5", "w") as f:
        f["labels"] = XYZ
        f["other"] = np.zeros((2, 2, 2), np.uint8)
    got = load_rve_labels(_case(tmp_path, "v.h5", 'dataset = "labels"\n'))
    np.testing.assert_array_equal(got, XYZ)
    zarr.save_array(str(tmp_path / "v.zarr"), XYZ)
    np.testing.assert_array_equal(load_rve_labels(_case(tmp_path, "v.zarr")), XYZ)


def test_bad_axes_and_unreadable_files_name_the_key(tmp_path):
    np.save(tmp_path / "l.npy", XYZ)
    with pytest.raises(cases.CaseError, match=r"\[microstructure\] axes"):
        _case(tmp_path, "l.npy", 'axes = "xxz"\n')
    (tmp_path / "bad.npy").write_bytes(b"not an array")
    with pytest.raises(cases.CaseError, match=r"\[microstructure\] voxels: expected a readable "
                       r"file of integer labels"):
        load_rve_labels(_case(tmp_path, "bad.npy"))
    np.save(tmp_path / "flat.npy", np.zeros((4, 4), np.uint8))
    with pytest.raises(cases.CaseError, match="a 3-D volume"):
        load_rve_labels(_case(tmp_path, "flat.npy"))
