# SPDX-License-Identifier: MIT
"""Volume checks before any computation: header probe, value scan, ROI placement (S0, S2).

Each bad file is written small in the test's folder; each refusal must name the key and what
was found, and the reader (what ``run`` calls) must refuse it with the same message. Good files
of every format must probe to the shape and dtype the reader returns. Whether the probe reads
voxels is measured with the bytes this process reads through system calls (``rchar`` of
``/proc/self/io``, Linux) on sparse multi-GB files, not with wall time.
"""

import os
import tracemalloc
from pathlib import Path

from mpi4py import MPI

import numpy as np
import pytest

from fenicsvoid.microct import io, segment
from fenicsvoid.microct.parameters import THRESHOLD_METHODS

VOL = np.random.default_rng(3).integers(0, 1000, (5, 7, 9), dtype=np.uint16)
"""A small grey volume with many levels."""

KEYS = ("path", "shape", "dtype", "byte_order", "offset", "axes", "content")
"""The ``[volume]`` keys a probe refusal may name."""


def _tmp(tmp_path):
    """Rank 0's tmp folder on every rank; each rank writes its own files in it."""
    root = Path(MPI.COMM_WORLD.bcast(str(tmp_path), root=0)) / f"rank{MPI.COMM_WORLD.rank}"
    root.mkdir(parents=True, exist_ok=True)
    return root


def _bytes_read():
    """Bytes this process has read through read(2) and friends (Linux ``rchar``)."""
    with open("/proc/self/io") as fh:
        return int(next(line for line in fh if line.startswith("rchar:")).split()[1])


def _refused(path, match, **keys):
    """The probe and the reader both refuse ``path`` with the same message, matching ``match``."""
    with pytest.raises(ValueError, match=match) as probe:
        io.probe_volume(path, **keys)
    # the case layer splits "key: expected X, found Y" at the first ": " and ", found "
    key, _, rest = str(probe.value).partition(": ")
    assert key in KEYS and rest.startswith("expected ") and ", found " in rest
    if "axes" not in keys and "content" not in keys:     # keys the reader does not take
        with pytest.raises(ValueError) as reader:
            io.read_volume(path, **keys)
        assert str(reader.value) == str(probe.value)
    return str(probe.value)


def _write_slices(folder, volume, names):
    import tifffile

    folder.mkdir()
    for plane, name in zip(volume, names, strict=True):
        tifffile.imwrite(folder / name, plane)
    return folder


# ----------------------------------------------------------------------------- paths


def test_missing_empty_special_and_unreadable_paths(tmp_path, monkeypatch):
    tmp = _tmp(tmp_path)
    _refused(tmp / "missing.npy", r"^path: expected an existing volume file or folder, found "
             r".*missing.npy does not exist$")
    (tmp / "target.npy").symlink_to(tmp / "gone.npy")
    _refused(tmp / "target.npy", r"^path: .* is a broken symbolic link$")
    (tmp / "empty.npy").write_bytes(b"")
    _refused(tmp / "empty.npy", r"^path: expected a volume file, found .*empty.npy is empty "
             r"\(0 bytes\)$")
    (tmp / "empty.raw").write_bytes(b"")
    _refused(tmp / "empty.raw", r"^path: .* is empty", shape=(2, 2, 2), dtype="uint8")
    (tmp / "folder.npy").mkdir()
    _refused(tmp / "folder.npy", r"^path: expected a \.npy file, found .*folder.npy is a folder$")
    np.save(tmp / "v.npy", VOL)
    _refused(f"{tmp / 'v.npy'}/", r"^path: expected a folder of TIFF slices, found .* is a file$")
    os.mkfifo(tmp / "pipe.raw")   # never opened: a FIFO would block the reader
    _refused(tmp / "pipe.raw", r"^path: expected a regular file or a folder, found .* is a "
             r"named pipe$", shape=(2, 2, 2), dtype="uint8")

    def denied(*args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(io, "open", denied, raising=False)   # as root, chmod cannot deny
    _refused(tmp / "v.npy", r"^path: expected a readable file, found .*v.npy \(Permission "
             r"denied\)$")


# ----------------------------------------------------------------------------- .npy


def test_corrupt_and_truncated_npy(tmp_path):
    tmp = _tmp(tmp_path)
    np.save(tmp / "v.npy", VOL)
    data = (tmp / "v.npy").read_bytes()
    (tmp / "short_magic.npy").write_bytes(data[:5])
    _refused(tmp / "short_magic.npy", r"^path: expected a \.npy file with a valid header, found "
             r".*EOF")
    (tmp / "short_header.npy").write_bytes(data[:40])
    _refused(tmp / "short_header.npy", r"^path: expected a \.npy file with a valid header, "
             r"found .*short_header.npy: EOF: reading array header")
    (tmp / "short_data.npy").write_bytes(data[:-1])
    _refused(tmp / "short_data.npy", rf"^path: expected {len(data)} bytes \(a 128 B header and "
             rf"{VOL.nbytes} B of uint16 for shape \(5, 7, 9\)\), found .* holds "
             rf"{len(data) - 1} bytes: the file is truncated$")
    (tmp / "noise.npy").write_bytes(np.random.default_rng(0).bytes(512))
    _refused(tmp / "noise.npy", r"^path: expected a \.npy file with a valid header, found .*"
             r"the magic string is not correct")


@pytest.mark.parametrize(("array", "found"), [
    (VOL[0], r"shape \(7, 9\) \(one 2-D image\)"),
    (VOL[..., None], r"shape \(5, 7, 9, 1\) \(a trailing axis of length 1: save "
                     r"volume\[\.\.\., 0\]\)"),
    (np.zeros((5, 7, 9, 3), np.uint8), r"shape \(5, 7, 9, 3\) \(colour channels\?"),
    (np.zeros((2, 2, 2, 2), np.uint8), r"shape \(2, 2, 2, 2\) in"),
    (np.float32(1.0), r"shape \(\) in"),
])
def test_npy_that_is_not_3d(tmp_path, array, found):
    tmp = _tmp(tmp_path)
    np.save(tmp / "a.npy", array)
    _refused(tmp / "a.npy", rf"^shape: expected a 3-D volume, found {found}")


@pytest.mark.parametrize(("dtype", "found"), [
    (np.complex64, r"complex64 \(complex\)"),
    (object, r"object \(Python objects; volume files are never unpickled\)"),
    (bool, r"bool \(a mask, not grey values\)"),
    (np.float16, r"float16 \(S1's median filter does not support it: convert to float32\)"),
    (np.dtype([("a", "<u2"), ("b", "<f4")]), r"the structured dtype \[\('a', '<u2'\), "
                                             r"\('b', '<f4'\)\]"),
    ("datetime64[s]", r"datetime64\[s\]"),
    ("U2", r"str64"),
])
def test_npy_whose_dtype_is_not_grey_values(tmp_path, dtype, found):
    tmp = _tmp(tmp_path)
    np.save(tmp / "a.npy", np.zeros((2, 3, 4), dtype), allow_pickle=True)
    _refused(tmp / "a.npy", rf"^dtype: expected integer or floating grey values \(int8, .*, "
             rf"float64\), found {found} in .*a.npy$")


def test_npy_too_small_and_stated_keys(tmp_path):
    tmp = _tmp(tmp_path)
    for shape, what in (((0, 7, 9), "an empty volume"), ((5, 1, 9), "a single plane or line")):
        np.save(tmp / "s.npy", np.zeros(shape, np.uint8))
        _refused(tmp / "s.npy", rf"^shape: expected at least {io.MIN_SIDE} voxels along every "
                 rf"axis \(P, M, N\), found shape \({shape[0]}, {shape[1]}, {shape[2]}\) "
                 rf"\({what}")
    np.save(tmp / "v.npy", VOL)
    _refused(tmp / "v.npy", r"^shape: expected \(5, 7, 8\), found .* has shape \(5, 7, 9\), but "
             r"the case gives shape = \[5, 7, 8\]$", shape=(5, 7, 8))
    _refused(tmp / "v.npy", r"^dtype: expected uint8 \(as stated\), found .* holds uint16$",
             dtype="uint8")
    _refused(tmp / "v.npy", r"^offset: expected 0 for a \.npy file .*, found 16$", offset=16)
    _refused(tmp / "v.npy", r"^axes: expected a permutation of x, y, z .*, found 'zzx'$",
             axes="zzx")
    _refused(tmp / "v.npy", r"^content: expected 'grey' or 'labels', found 'gray'$",
             content="gray")
    np.save(tmp / "f.npy", VOL.astype(np.float32))
    _refused(tmp / "f.npy", r"^dtype: expected integer labels 0 \(matrix\), 1 \(fibre\), 2 "
             r"\(void\) for content = 'labels', found float32 in", content="labels")
    # the byte order of a stated dtype is not compared: the header states it
    assert io.probe_volume(tmp / "v.npy", dtype=">u2", shape=[5, 7, 9]).shape == (5, 7, 9)


# ----------------------------------------------------------------------------- raw


def test_raw_size_offset_and_keys(tmp_path):
    tmp = _tmp(tmp_path)
    body = VOL.astype("<u2").tobytes()
    keys = {"shape": (5, 7, 9), "dtype": "uint16"}
    for extra, diff in ((b"x", "1 too many"), (b"", None)):
        (tmp / "v.raw").write_bytes(body + extra)
        if diff is None:
            assert io.probe_volume(tmp / "v.raw", **keys).nbytes == len(body)
        else:
            _refused(tmp / "v.raw", rf"^shape: expected a raw file of offset \+ P·M·N·itemsize "
                     rf"bytes, found .* holds {len(body) + 1} bytes, but shape \(5, 7, 9\) of "
                     rf"uint16 \(2 B\) after an offset of 0 B needs {len(body)} bytes \({diff}\)$",
                     **keys)
    (tmp / "short.raw").write_bytes(body[:-1])
    _refused(tmp / "short.raw", r"needs 630 bytes \(1 missing\)$", **keys)
    # a header declared with offset; the wrong offset on a header-less file names offset
    (tmp / "head.raw").write_bytes(b"HEADER" + VOL.astype(">u2").tobytes())
    got = io.read_volume(tmp / "head.raw", offset=6, byte_order="big", **keys)
    assert np.array_equal(got, VOL) and got.dtype == np.dtype(">u2")
    _refused(tmp / "head.raw", r"^shape: .* after an offset of 0 B needs 630 bytes \(6 too many\)",
             **keys)
    _refused(tmp / "v.raw", r"^offset: .* after an offset of 6 B needs 636 bytes \(6 missing\)$",
             offset=6, **keys)
    _refused(tmp / "v.raw", r"^shape: expected shape = \[P, M, N\] and dtype, since a raw volume "
             r"needs shape and dtype .*, found shape = None, dtype = None for v.raw$")
    _refused(tmp / "v.raw", r"^dtype: expected a numpy dtype name such as 'uint16', found "
             r"'uint17'$", shape=(5, 7, 9), dtype="uint17")
    _refused(tmp / "v.raw", r"^dtype: .* found complex64 \(complex\)", shape=(5, 7, 9),
             dtype="complex64")
    _refused(tmp / "v.raw", r"^byte_order: expected 'little' or 'big', found 'middle'$",
             byte_order="middle", **keys)
    _refused(tmp / "v.raw", r"^offset: expected a non-negative byte count, found -1$", offset=-1,
             **keys)
    for shape in ((5, 7), (5, 0, 9), (5, 7, 9.5)):
        _refused(tmp / "v.raw", r"^shape: expected three positive integers \(P, M, N\)",
                 shape=shape, dtype="uint16")


# ----------------------------------------------------------------------------- TIFF


def test_tiff_pages_must_be_one_grey_plane_each(tmp_path):
    import tifffile

    tmp = _tmp(tmp_path)
    with tifffile.TiffWriter(tmp / "mixed.tif") as tif:
        for k in range(5):
            tif.write(VOL[k, :3] if k == 3 else VOL[k])
    _refused(tmp / "mixed.tif", r"^shape: expected every page of shape \(7, 9\) like page 0 "
             r"\(one plane per page\), found page 3 of shape \(3, 9\) in")
    with tifffile.TiffWriter(tmp / "dtypes.tif") as tif:
        tif.write(VOL[0])
        tif.write(VOL[1].astype(np.uint8))
    _refused(tmp / "dtypes.tif", r"^dtype: expected every page of dtype uint16 like page 0, "
             r"found page 1 of dtype uint8")
    tifffile.imwrite(tmp / "rgb.tif", np.zeros((7, 9, 3), np.uint8), photometric="rgb")
    _refused(tmp / "rgb.tif", r"^dtype: expected one grey sample per pixel, found 3 samples per "
             r"pixel \(RGB\) in rgb.tif$")
    tifffile.imwrite(tmp / "one.tif", VOL[0])
    _refused(tmp / "one.tif", r"^shape: expected at least 2 voxels along every axis \(P, M, N\), "
             r"found shape \(1, 7, 9\)")
    tifffile.imwrite(tmp / "tz.tif", np.zeros((2, 5, 7, 9), np.uint16), imagej=True,
                     metadata={"axes": "TZYX"})
    _refused(tmp / "tz.tif", r"^shape: expected a 3-D volume, found shape \(2, 5, 7, 9\) \(axes "
             r"TZYX: a hyperstack")
    tifffile.imwrite(tmp / "shaped4.tif", np.zeros((2, 4, 7, 9), np.uint16),
                     photometric="minisblack")
    _refused(tmp / "shaped4.tif", r"^shape: expected a 3-D volume, found shape \(2, 4, 7, 9\)")
    tifffile.imwrite(tmp / "c.tif", VOL.astype(np.complex64))
    _refused(tmp / "c.tif", r"^dtype: .* found complex64 \(complex\) in")
    tifffile.imwrite(tmp / "codec.tif", VOL)
    with tifffile.TiffFile(tmp / "codec.tif", mode="r+b") as tif:
        for page in tif.pages:
            page.tags["Compression"].overwrite(65000)   # a compression code nobody decodes
    _refused(tmp / "codec.tif", r"^path: expected a TIFF compression this installation decodes, "
             r"found (65000|EER_V0) in page 0 of codec.tif")  # tifffile names it from 2023 on


def test_corrupt_and_truncated_tiff(tmp_path):
    import tifffile

    tmp = _tmp(tmp_path)
    (tmp / "noise.tif").write_bytes(np.random.default_rng(1).bytes(512))
    _refused(tmp / "noise.tif", r"^path: expected a readable TIFF, found .*noise.tif is not a "
             r"readable TIFF \(TiffFileError: not a TIFF file")
    tifffile.imwrite(tmp / "stack.tif", VOL)
    data = (tmp / "stack.tif").read_bytes()
    (tmp / "cut.tif").write_bytes(data[:400])   # page 0 and its data, then the chain breaks
    _refused(tmp / "cut.tif", r"^path: expected a readable TIFF, found .* \(its page chain is "
             r"broken: .*invalid page offset")
    (tmp / "cut_data.tif").write_bytes(data[:300])   # page 0's data runs past the end
    _refused(tmp / "cut_data.tif", r"^path: expected .* inside the file, found data up to byte "
             r"\d+ in a file of 300 bytes \(truncated\)$|its page chain is broken")


def test_slice_folder_rules(tmp_path):
    tmp = _tmp(tmp_path)
    names = [f"slice_{k + 1}.tif" for k in range(5)]
    _refused(_write_slices(tmp / "gap", VOL, names[:2] + ["slice_4.tif", "slice_5.tif",
                                                          "slice_6.tif"]),
             r"^path: expected consecutive slice numbers 1\.\.6 \(planes are stacked in name "
             r"order\), found 1 missing between slice_2.tif and slice_4.tif \(number 3\) in")
    _refused(_write_slices(tmp / "odd", VOL, names[:4] + ["thumbnail.tif"]),
             r"^path: expected slice files numbered in plane order .*, found thumbnail.tif "
             r"without a number in")
    _refused(_write_slices(tmp / "other", VOL, names[:4] + ["scan_5.tif"]),
             r"^path: expected slice files named alike, slice_<number>.tif, found the odd file "
             r"scan_5.tif in")
    _refused(_write_slices(tmp / "twice", VOL, names[:4] + ["slice_04.tif"]),
             r"^path: expected one slice file per number, found slice_0?4.tif and slice_0?4.tif in")
    folder = _write_slices(tmp / "shapes", VOL, names)
    import tifffile

    tifffile.imwrite(folder / "slice_6.tif", VOL[0, :3])
    _refused(folder, r"^shape: expected every slice of shape \(7, 9\) and dtype uint16 like "
             r"slice_1.tif, found slice slice_6.tif has shape \(3, 9\) and dtype uint16$")
    folder = _write_slices(tmp / "stacked", VOL, names)
    tifffile.imwrite(folder / "slice_6.tif", VOL[:2])
    _refused(folder, r"^shape: expected one 2-D image per slice file, found 2 pages in "
             r"slice_6.tif")
    (tmp / "none").mkdir()
    (tmp / "none" / "notes.txt").write_text("no slices here")
    _refused(tmp / "none", r"^path: expected a folder of \.tif/\.tiff slices, found no "
             r"\.tif/\.tiff file in")


# ----------------------------------------------------------------------------- good files


def _good_files(tmp):
    """(path, keys, the volume written) for every format and layout the reader accepts."""
    import tifffile

    out = []
    np.save(tmp / "c.npy", VOL)
    out.append((tmp / "c.npy", {}, VOL))
    np.save(tmp / "f.npy", np.asfortranarray(VOL.astype(np.float32)))
    out.append((tmp / "f.npy", {}, VOL.astype(np.float32)))
    np.save(tmp / "be.npy", VOL.astype(">i4"))
    out.append((tmp / "be.npy", {}, VOL.astype(">i4")))
    (tmp / "v.bin").write_bytes(b"\0" * 32 + VOL.astype(">u2").tobytes())
    out.append((tmp / "v.bin", {"shape": [5, 7, 9], "dtype": "uint16", "byte_order": "big",
                                "offset": 32}, VOL))
    VOL.astype(np.float64).tofile(tmp / "v.raw")
    out.append((tmp / "v.raw", {"shape": (5, 7, 9), "dtype": "float64"}, VOL.astype(float)))
    tifffile.imwrite(tmp / "shaped.tif", VOL)
    out.append((tmp / "shaped.tif", {}, VOL))
    tifffile.imwrite(tmp / "zlib.tiff", VOL.astype(np.float32), compression="zlib")
    out.append((tmp / "zlib.tiff", {}, VOL.astype(np.float32)))
    tifffile.imwrite(tmp / "be.tif", VOL, byteorder=">")
    out.append((tmp / "be.tif", {}, VOL))
    tifffile.imwrite(tmp / "imagej.tif", VOL.astype(np.uint8), imagej=True)
    out.append((tmp / "imagej.tif", {}, VOL.astype(np.uint8)))
    with tifffile.TiffWriter(tmp / "pages.tif") as tif:   # one series per page
        for plane in VOL:
            tif.write(plane)
    out.append((tmp / "pages.tif", {}, VOL))
    names = [f"slice_{k + 8:04d}.tif" for k in range(5)]   # 0008 .. 0012: natural order
    out.append((_write_slices(tmp / "slices", VOL, names), {}, VOL))
    return out


def test_good_files_probe_to_what_the_reader_loads(tmp_path):
    tmp = _tmp(tmp_path)
    for path, keys, expected in _good_files(tmp):
        info = io.probe_volume(path, **keys)
        for mmap in (True, False):
            volume = io.read_volume(path, mmap=mmap, **keys)
            assert (info.shape, info.dtype) == (volume.shape, volume.dtype), path.name
            assert np.array_equal(volume, expected), path.name
        assert info.nbytes == volume.nbytes
        stats = io.scan_volume(path, chunk_bytes=100, **keys)   # slabs of one plane
        assert (stats.minimum, stats.maximum) == (expected.min(), expected.max())
    info = io.probe_volume(tmp / "c.npy", axes="xzy")
    assert info.shape_xyz == (5, 9, 7)       # x along planes, z along columns, y along rows
    assert io.probe_volume(tmp / "slices").files[0].endswith("slice_0008.tif")


# ----------------------------------------------------------------------------- values


def test_non_finite_grey_values_are_found_in_file_order(tmp_path):
    tmp = _tmp(tmp_path)
    grey = VOL.astype(np.float32)
    grey[2, 3, 4], grey[3, 0, 0], grey[0, 6, 8] = np.nan, np.inf, np.nan
    np.save(tmp / "c.npy", grey)
    np.save(tmp / "f.npy", np.asfortranarray(grey))
    grey.astype(">f8").tofile(tmp / "be.raw")
    # C order meets [0, 6, 8] first, Fortran order [3, 0, 0] (p runs fastest)
    for path, keys, first in ((tmp / "c.npy", {}, r"\[0, 6, 8\] \(nan\)"),
                              (tmp / "f.npy", {}, r"\[3, 0, 0\] \(inf\)"),
                              (tmp / "be.raw", {"shape": (5, 7, 9), "dtype": "float64",
                                                "byte_order": "big"}, r"\[0, 6, 8\] \(nan\)")):
        for chunk in (1, 200, io.CHUNK_BYTES):
            with pytest.raises(ValueError, match=rf"^content: expected finite grey values, found "
                               rf"2 NaN and 1 infinite voxels in .*, the first at \[p, m, n\] = "
                               rf"{first}$"):
                io.scan_volume(path, chunk_bytes=chunk, **keys)


@pytest.mark.parametrize(("bad", "first", "same", "total"), [
    ({(1, 2, 3): 3, (4, 5, 5): 3, (4, 4, 4): -1}, 3, 2, 3),
    ({(0, 0, 1): -1, (2, 2, 2): 3}, -1, 1, 2),
])
def test_labels_outside_0_1_2(tmp_path, bad, first, same, total):
    tmp = _tmp(tmp_path)
    labels = np.random.default_rng(4).integers(0, 3, (5, 7, 9)).astype(np.int16)
    for where, value in bad.items():
        labels[where] = value
    np.save(tmp / "labels.npy", labels)
    where = list(min(bad))
    for chunk in (1, io.CHUNK_BYTES):
        with pytest.raises(ValueError, match=rf"^content: expected labels 0 \(matrix\), 1 "
                           rf"\(fibre\), 2 \(void\) for content = 'labels', found the value "
                           rf"{first} at \[p, m, n\] = \[{where[0]}, {where[1]}, {where[2]}\] "
                           rf"\(the first in file order; {same} voxels hold it, {total} in all "
                           rf"are outside 0, 1, 2\)"):
            io.scan_volume(tmp / "labels.npy", content="labels", chunk_bytes=chunk)
    labels[labels > 2] = 2
    labels[labels < 0] = 0
    np.save(tmp / "labels.npy", labels)
    stats = io.scan_volume(tmp / "labels.npy", content="labels")
    assert (stats.minimum, stats.maximum, stats.rois) == (0, 2, ())
    np.save(tmp / "matrix.npy", np.zeros((3, 4, 5), np.uint8))   # one phase: a valid result
    assert io.scan_volume(tmp / "matrix.npy", content="labels").maximum == 0


def test_constant_and_two_level_grey_volumes(tmp_path):
    tmp = _tmp(tmp_path)
    constant = np.full((5, 7, 9), 7, np.uint16)
    two = np.where(VOL > 500, 255, 0).astype(np.uint8)
    np.save(tmp / "constant.npy", constant)
    np.save(tmp / "two.npy", two)
    for chunk in (1, io.CHUNK_BYTES):
        for method in (None, *THRESHOLD_METHODS):
            with pytest.raises(ValueError, match=r"^content: expected grey values that vary \(a "
                               r"constant volume has nothing to segment\), found the one value 7 "
                               r"in every voxel of .*constant.npy$"):
                io.scan_volume(tmp / "constant.npy", method=method, chunk_bytes=chunk)
        for method in io.THREE_CLASS_METHODS:
            with pytest.raises(ValueError, match=rf"^content: expected at least three grey values "
                               rf"for method = '{method}' \(it makes three classes\), found only "
                               rf"the values 0 and 255 \(a mask\?"):
                io.scan_volume(tmp / "two.npy", method=method, chunk_bytes=chunk)
    # the rule is S3's own: the three-class methods refuse both, min_error segments two levels
    for method in io.THREE_CLASS_METHODS:
        for volume in (constant, two):
            with pytest.raises(ValueError, match="cannot give (3|three) classes"):
                segment.segment_phases(volume, method=method)
    assert io.scan_volume(tmp / "two.npy", method="min_error").maximum == 255
    segment.segment_phases(two, method="min_error")
    # per ROI: S3 segments each ROI alone, so a constant ROI is refused in a good volume
    grey = VOL.copy()
    grey[1:4, 0:3, 0:3] = 10
    np.save(tmp / "roi.npy", grey)
    with pytest.raises(ValueError, match=r"found the one value 10 in every voxel of ROI II "
                       r"\(corner \[1, 0, 0\], side 3\) of"):
        io.scan_volume(tmp / "roi.npy", roi_size=3, roi_corners=[(0, 4, 4), (1, 0, 0)],
                       chunk_bytes=126)
    stats = io.scan_volume(tmp / "roi.npy", roi_size=3, roi_corners=[(0, 4, 4), (2, 3, 5)])
    assert [r[0] for r in stats.rois] == ["I", "II"]
    assert stats.rois[1][1:] == (grey[2:5, 3:6, 5:8].min(), grey[2:5, 3:6, 5:8].max())
    with pytest.raises(ValueError, match=r"^method: expected one of min_error, kmeans, "):
        io.scan_volume(tmp / "roi.npy", method="otsu")


def _occupied_bins(volume, bins):
    counts, _ = segment.histogram(volume, bins=bins)
    return np.count_nonzero(counts)


@pytest.mark.parametrize("method", io.THREE_CLASS_METHODS)
@pytest.mark.parametrize("case", range(6))
def test_histogram_rule_is_the_segmentations(tmp_path, case, method):
    tmp = _tmp(tmp_path)
    v = np.zeros((4, 4, 4), np.float32 if case < 3 else np.uint16)
    v[0, 0, 0] = 1.0 if case < 3 else 60000
    v[1, 1, 1] = (1e-6, 0.5, 1.0 - 1e-6, 1, 3000, 59999)[case]   # near an end, or inside
    if case == 2:
        v[3, 3, 3] = 1.0 - 2.0 / 1024     # inside the last-but-one bin
    np.save(tmp / "v.npy", v)
    bins = 1024
    accepted = np.count_nonzero(segment.histogram(v, bins=bins)[0]) >= 3
    assert accepted == (case in (1, 2, 4))
    if accepted:
        io.scan_volume(tmp / "v.npy", method=method, bins=bins, chunk_bytes=64)
        segment.segment_phases(v, method=method, bins=bins)
    else:
        with pytest.raises(ValueError, match=rf"^content: expected at least three occupied bins "
                           rf"of S3's 1024-bin grey histogram for method = '{method}', found "
                           rf"values only in its first and last bins"):
            io.scan_volume(tmp / "v.npy", method=method, bins=bins, chunk_bytes=64)
        with pytest.raises(ValueError, match="cannot give (3|three) classes"):
            segment.segment_phases(v, method=method, bins=bins)
    io.scan_volume(tmp / "v.npy", method=method)   # without bins: three distinct values suffice


# ----------------------------------------------------------------------------- ROIs


def test_roi_rules():
    shape = (64, 40, 50)
    assert io.check_rois(shape) == (("I", (slice(0, 64), slice(0, 40), slice(0, 50))),)
    rois = io.check_rois(shape, 40, [(0, 0, 10), (24, 0, 0)])
    assert [name for name, _ in rois] == ["I", "II"]
    assert rois[1][1] == (slice(24, 64), slice(0, 40), slice(0, 40))
    assert io.check_rois(shape, 8)[0][1] == (slice(0, 8),) * 3    # no corners: [0, 0, 0]
    with pytest.raises(ValueError, match=r"^roi_corners: expected cubes inside the volume of "
                       r"shape \(64, 40, 50\) \(corner \+ roi_size ≤ shape on every axis\), "
                       r"found the cube of side 40 at \[0, 0, 11\] ends at 51 > 50 along axis 2 "
                       r"\(N\)$"):
        io.check_rois(shape, 40, [(0, 0, 10), (0, 0, 11)])
    with pytest.raises(ValueError, match=r"^roi_size: .* found the cube of side 41 at \[0, 0, 0\] "
                       r"ends at 41 > 40 along axis 1 \(M\)$"):
        io.check_rois(shape, 41)
    with pytest.raises(ValueError, match=r"^roi_corners: expected no corners with roi_size = 0"):
        io.check_rois(shape, 0, [(0, 0, 0)])
    with pytest.raises(ValueError, match=r"^roi_size: expected a side of at least 2 voxels"):
        io.check_rois(shape, 1)
    for size in (-1, 2.5, True):
        with pytest.raises(ValueError, match=r"^roi_size: expected a non-negative integer side"):
            io.check_rois(shape, size)
    for corner in ((0, 0), (0, -1, 0), (0, 0.5, 0)):
        with pytest.raises(ValueError, match=r"^roi_corners: expected non-negative integer "
                           r"indices \[p, m, n\]"):
            io.check_rois(shape, 4, [corner])


# ----------------------------------------------------------------------------- cost


def test_probe_reads_headers_only_and_scan_reads_once_in_bounded_memory(tmp_path):
    import tifffile

    tmp = _tmp(tmp_path)
    big = (1024, 1024, 2048)               # 4 GiB of uint16, sparse: no disk space used
    with open(tmp / "big.npy", "wb") as fh:
        np.lib.format.write_array_header_1_0(
            fh, {"descr": "<u2", "fortran_order": False, "shape": big})
        header = fh.tell()
    os.truncate(tmp / "big.npy", header + 2 * int(np.prod(big)))
    with open(tmp / "big.raw", "wb") as fh:
        fh.truncate(2 * int(np.prod(big)))
    tifffile.memmap(tmp / "big.tif", shape=(64, 4096, 4096), dtype=np.uint16)   # 2 GiB
    # reads through system calls: the headers (a few kB per TIFF page directory, read in
    # buffered blocks), below 1 MiB, where one plane of these volumes is 4 MiB or 32 MiB
    for path, keys in ((tmp / "big.npy", {}), (tmp / "big.raw", {"shape": big, "dtype": "u2"}),
                       (tmp / "big.tif", {})):
        before = _bytes_read()
        info = io.probe_volume(path, **keys)
        assert _bytes_read() - before < 1 << 20, path.name
        assert info.nbytes >= 2 << 30
    # the scan reads each voxel once (rchar counts the read(2) calls, not the page cache),
    # in slabs: the traced peak is a few slabs (the slab buffer, the comparison masks)
    shape = (64, 256, 512)
    with open(tmp / "mid.raw", "wb") as fh:
        fh.truncate(2 * int(np.prod(shape)))                 # 16 MiB of zeros...
        fh.write(np.arange(512, dtype="<u2").tobytes())      # ...with 512 levels in plane 0
    chunk = 1 << 20
    tracemalloc.start()
    before = _bytes_read()
    stats = io.scan_volume(tmp / "mid.raw", shape=shape, dtype="uint16", chunk_bytes=chunk)
    read = _bytes_read() - before
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert (stats.minimum, stats.maximum) == (0, 511)
    assert 2 * np.prod(shape) <= read < 2 * np.prod(shape) + 64 * 1024
    assert peak < 4 * chunk


@pytest.mark.parametrize("fmt", ["zarr", "hdf5"])
def test_a_chunked_store_is_scanned_in_slabs_as_deep_as_its_chunks(tmp_path, fmt):
    """Each storage chunk decoded once: slabs of whole planes as deep as a chunk, not 2 MiB."""
    tmp = _tmp(tmp_path)
    vol = np.random.default_rng(2).integers(0, 200, (40, 24, 16)).astype(np.uint8)
    vol[0, 0, 0], vol[-1, -1, -1] = 0, 255
    if fmt == "zarr":
        import zarr

        path = tmp / "v.zarr"
        zarr.open_array(str(path), mode="w", shape=vol.shape, chunks=(16, 8, 8),
                        dtype=vol.dtype)[...] = vol
        dataset = ""
    else:
        import h5py

        path, dataset = tmp / "v.h5", "grey"
        with h5py.File(path, "w") as fh:
            fh.create_dataset(dataset, data=vol, chunks=(16, 8, 8))
    info = io.probe_volume(path, dataset=dataset)
    slabs = [(axis, start, block.shape[0]) for axis, start, block in
             io._slabs(info, chunk_bytes=24 * 16)]  # one plane's bytes
    assert slabs == [(0, 0, 16), (0, 16, 16), (0, 32, 8)]
    stats = io.scan_volume(path, dataset=dataset, chunk_bytes=24 * 16)
    assert (stats.minimum, stats.maximum) == (0, 255)
