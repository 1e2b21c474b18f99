# SPDX-License-Identifier: MIT
"""Out-of-core volumes: lazy reading of every format, the chunk rule, zarr conversion (S0).

Every lazy array must equal what the in-memory reader returns, value for value and in dtype,
with chunks that do not divide the volume; the dask graph must carry paths and offsets, never
voxels (measured on sparse multi-GB files by the pickled graph's size and the bytes read
through system calls); a conversion must round-trip exactly, never write over anything it
did not write, and leave nothing behind when it fails. The tests that start a dask cluster run
on rank 0 only (one cluster), at the end of the file.
"""

import os
import pickle
from pathlib import Path

from mpi4py import MPI

import numpy as np
import pytest

from fenicsvoid.microct import io, lazy

VOL = np.random.default_rng(7).integers(0, 60000, (37, 41, 45), dtype=np.uint16)
"""A small grey volume whose sides no chunk below divides."""

CHUNKS = (16, 12, 20)
"""Chunks that divide no side of :data:`VOL`."""


def _tmp(tmp_path):
    """Rank 0's tmp folder on every rank; each rank writes its own files in it."""
    root = Path(MPI.COMM_WORLD.bcast(str(tmp_path), root=0)) / f"rank{MPI.COMM_WORLD.rank}"
    root.mkdir(parents=True, exist_ok=True)
    return root


def _bytes_read():
    """Bytes this process has read through read(2) and friends (Linux ``rchar``)."""
    with open("/proc/self/io") as fh:
        return int(next(line for line in fh if line.startswith("rchar:")).split()[1])


def _formats(tmp):
    """(label, path, keys, format) of every format and layout, each holding VOL's values."""
    import h5py
    import tifffile
    import zarr

    out = []
    np.save(tmp / "c.npy", VOL)
    out.append(("npy C", tmp / "c.npy", {}, "npy"))
    np.save(tmp / "f.npy", np.asfortranarray(VOL.astype(np.float32)))
    out.append(("npy Fortran", tmp / "f.npy", {}, "npy"))
    (tmp / "le.raw").write_bytes(b"\1" * 32 + VOL.astype("<u2").tobytes())
    out.append(("raw little", tmp / "le.raw",
                {"shape": VOL.shape, "dtype": "uint16", "offset": 32}, "raw"))
    (tmp / "be.raw").write_bytes(b"\2" * 17 + VOL.astype(">i4").tobytes())
    out.append(("raw big", tmp / "be.raw", {"shape": VOL.shape, "dtype": "int32",
                                             "byte_order": "big", "offset": 17}, "raw"))
    tifffile.imwrite(tmp / "flat.tif", VOL)
    out.append(("tiff contiguous", tmp / "flat.tif", {}, "tiff"))
    tifffile.imwrite(tmp / "zlib.tif", VOL, compression="zlib", byteorder=">")
    out.append(("tiff zlib", tmp / "zlib.tif", {}, "tiff"))
    (tmp / "slices").mkdir()
    for k, plane in enumerate(VOL):
        tifffile.imwrite(tmp / "slices" / f"slice_{k:04d}.tif", plane)
    out.append(("tiff slices", tmp / "slices", {}, "tiff_slices"))
    with h5py.File(tmp / "scan.h5", "w") as fh:
        fh.create_dataset("scan/grey", data=VOL, chunks=(8, 41, 45), compression="gzip")
        fh["scan/preview"] = VOL[0]
    out.append(("hdf5 chunked", tmp / "scan.h5", {}, "hdf5"))
    with h5py.File(tmp / "two.hdf5", "w") as fh:
        fh["a"] = VOL[::-1]
        fh["b"] = VOL.astype(">u2")
    out.append(("hdf5 named", tmp / "two.hdf5", {"dataset": "b"}, "hdf5"))
    top = zarr.open_array(str(tmp / "top.zarr"), mode="w", shape=VOL.shape, chunks=(10, 20, 16),
                          dtype=VOL.dtype)
    top[...] = VOL
    out.append(("zarr array", tmp / "top.zarr", {}, "zarr"))
    group = zarr.open_group(str(tmp / "group.zarr"), mode="w")
    _zarr_member(group.create_group("scan"), "grey", VOL, (9, 9, 9))
    _zarr_member(group, "labels", np.zeros(VOL.shape, np.uint8), (9, 9, 9))
    out.append(("zarr group", tmp / "group.zarr", {"dataset": "scan/grey"}, "zarr"))
    unnamed = zarr.open_array(str(tmp / "unnamed"), mode="w", shape=VOL.shape,
                              chunks=(20, 20, 20), dtype=VOL.dtype)
    unnamed[...] = VOL
    out.append(("zarr folder not named .zarr", tmp / "unnamed", {}, "zarr"))
    return out


def _reference(path, keys):
    return io.read_volume(path, **keys)


def _zarr_member(group, name, values, chunks):
    """An array ``name`` of ``group`` holding ``values`` (Group.zeros: zarr 2 and 3 alike)."""
    array = group.zeros(name=name, shape=values.shape, chunks=chunks, dtype=values.dtype)
    array[...] = values


# ----------------------------------------------------------------------------- reading


def test_every_format_reads_lazily_what_the_in_memory_reader_reads(tmp_path):
    tmp = _tmp(tmp_path)
    expected_chunks = ((16, 16, 5), (12, 12, 12, 5), (20, 20, 5))
    for label, path, keys, fmt in _formats(tmp):
        ref = _reference(path, keys)
        assert np.array_equal(ref, VOL), label
        for chunks in (None, 16, CHUNKS):
            arr, info = lazy.open_volume(path, chunks=chunks, **keys)
            assert info.format == fmt, label
            assert (arr.shape, arr.dtype) == (ref.shape, ref.dtype), label
            got = arr.compute(scheduler="threads")
            assert got.dtype == ref.dtype and np.array_equal(got, ref), (label, chunks)
            if chunks == CHUNKS:
                assert arr.chunks == expected_chunks, label
            if chunks == 16:
                assert arr.chunksize == (16, 16, 16), label
        if label == "tiff contiguous":
            assert info.offset is not None      # memory-mapped, not decoded page by page
        if label == "tiff zlib":
            assert info.offset is None


def test_default_chunks_follow_the_rule(tmp_path, monkeypatch):
    tmp = _tmp(tmp_path)
    monkeypatch.setattr(lazy, "TARGET_BYTES", 8192)     # 4096 voxels of uint16: a 16³ cube
    expected = {"npy C": (16, 16, 16), "npy Fortran": (8, 8, 8), "raw little": (16, 16, 16),
                "raw big": (8, 8, 8), "tiff contiguous": (16, 16, 16),
                "tiff zlib": (2, 41, 45), "tiff slices": (2, 41, 45),      # 2 planes: 7380 B
                "hdf5 chunked": (8, 41, 45),          # its storage chunk, larger than 8192 B
                "hdf5 named": (16, 16, 16), "zarr array": (10, 20, 16), "zarr group": (9, 9, 9),
                "zarr folder not named .zarr": (20, 20, 20)}
    for label, path, keys, _ in _formats(tmp):
        arr, info = lazy.open_volume(path, **keys)
        paged = info.offset is None and info.format.startswith("tiff")
        assert arr.chunksize == expected[label] == lazy.choose_chunks(
            info.shape, info.dtype, planes_contiguous=paged, stored=info.chunks), label
        assert np.array_equal(arr.compute(scheduler="threads"), VOL), label


def test_chunk_rule():
    # powers of two holding at most 64 MiB: 256 for 1- to 4-byte voxels, 128 for 8-byte
    for dtype, side in (("uint8", 256), ("uint16", 256), ("float32", 256), ("float64", 128)):
        assert lazy.choose_chunks((1000, 1000, 1000), dtype) == (side,) * 3
    assert lazy.choose_chunks((1000, 1000, 1000), "uint8", target_bytes=8 << 20) == (128,) * 3
    # an axis smaller than the cube is whole, the others keep doubling
    assert lazy.choose_chunks((50, 4000, 4000), "uint16") == (50, 512, 512)
    assert lazy.choose_chunks((37, 41, 45), "uint16") == (37, 41, 45)
    # whole planes: 64 MiB / (2000·2000·2 B) = 8.4 → 8 planes; a larger plane alone
    assert lazy.choose_chunks((1000, 2000, 2000), "uint16", planes_contiguous=True) == (
        8, 2000, 2000)
    assert lazy.choose_chunks((100, 8000, 8000), "uint16", planes_contiguous=True) == (
        1, 8000, 8000)
    # stored chunks: every side a multiple of them (planes stored one by one act like pages)
    assert lazy.choose_chunks((1000, 1000, 1000), "uint16", stored=(64, 64, 64)) == (256,) * 3
    assert lazy.choose_chunks((1000, 2000, 2000), "uint16", stored=(1, 2000, 2000)) == (
        8, 2000, 2000)
    assert lazy.choose_chunks((999, 999, 999), "uint8", stored=(10, 10, 30)) == (160, 160, 480)
    # the bound is a bound: never more than target_bytes unless the start is larger
    rng = np.random.default_rng(1)
    for _ in range(50):
        shape = tuple(int(s) for s in rng.integers(1, 5000, 3))
        itemsize = int(rng.choice([1, 2, 4, 8]))
        target = int(rng.integers(1, 1 << 28))
        sides = lazy.choose_chunks(shape, f"u{itemsize}", target_bytes=target)
        assert all(1 <= c <= s for c, s in zip(sides, shape, strict=True))
        assert np.prod(sides) * itemsize <= max(target, itemsize)
        # one more doubling of every axis not yet whole would exceed the bound
        grown = [min(2 * c, s) for c, s in zip(sides, shape, strict=True)]
        assert grown == list(sides) or np.prod(grown) * itemsize > target
    for bad, match in (({"shape": (10, 10)}, r"^shape: expected three positive integers"),
                       ({"dtype": "nonsense"}, r"^dtype: expected a numpy dtype"),
                       ({"target_bytes": 0}, r"^target_bytes: expected a positive number"),
                       ({"stored": (0, 1, 1)}, r"^stored: expected three positive storage")):
        keys = {"shape": (10, 10, 10), "dtype": "u1"} | bad
        with pytest.raises(ValueError, match=match):
            lazy.choose_chunks(keys.pop("shape"), keys.pop("dtype"), **keys)
    for chunks in (0, (16, 16), (16, 0, 16), "16", 2.5, True):
        with pytest.raises(ValueError, match=r"^chunks: expected a positive cube side or three "):
            lazy._chunks_of(chunks, (10, 10, 10))


def test_a_large_file_opens_without_reading_and_its_graph_holds_no_voxels(tmp_path):
    import cloudpickle
    import h5py
    import tifffile
    import zarr

    tmp = _tmp(tmp_path)
    big = (1024, 1024, 2048)                 # 2 GiB of uint8, sparse: no disk space used
    marks = np.arange(1, 201, dtype=np.uint8)
    where = (700, 300, 800)
    flat = np.ravel_multi_index(where, big)
    with open(tmp / "big.raw", "wb") as fh:
        fh.truncate(int(np.prod(big)))
        fh.seek(flat)
        fh.write(marks.tobytes())
    with open(tmp / "big.npy", "wb") as fh:
        np.lib.format.write_array_header_1_0(
            fh, {"descr": "|u1", "fortran_order": False, "shape": big})
        header = fh.tell()
    os.truncate(tmp / "big.npy", header + int(np.prod(big)))
    tifffile.memmap(tmp / "big.tif", shape=(128, 4096, 4096), dtype=np.uint8)   # 2 GiB
    with h5py.File(tmp / "big.h5", "w") as fh:                   # contiguous, not allocated
        fh.create_dataset("v", shape=big, dtype="u1")
    zarr.open_array(str(tmp / "big.zarr"), mode="w", shape=big, chunks=(128, 128, 128),
                    dtype="u1")
    files = ((tmp / "big.raw", {"shape": big, "dtype": "uint8"}), (tmp / "big.npy", {}),
             (tmp / "big.tif", {}), (tmp / "big.h5", {}), (tmp / "big.zarr", {}))
    for path, keys in files:
        before = _bytes_read()
        arr, info = lazy.open_volume(path, chunks=128, **keys)
        assert _bytes_read() - before < 1 << 20, path.name      # headers only
        assert info.nbytes == 2 << 30 and arr.nbytes == 2 << 30
        graph = dict(arr.__dask_graph__())
        n = arr.npartitions
        assert n == 1024 and len(graph) >= n
        # a graph that held the voxels would weigh 2 GiB; paths and offsets weigh ~200 B a chunk
        assert len(pickle.dumps(graph)) < 1024 * n + 8192, path.name
        entry = graph[(arr.name, 0, 2, 1)]
        assert len(cloudpickle.dumps(entry)) < 1024, path.name
        assert max(len(cloudpickle.dumps(v)) for v in graph.values()) < 16384, path.name
    arr, _ = lazy.open_volume(tmp / "big.raw", shape=big, dtype="uint8", chunks=(128, 128, 256))
    block = arr.blocks[5, 2, 3].compute(scheduler="threads")    # holds voxel (700, 300, 800)
    local = (where[0] - 640, where[1] - 256, where[2] - 768)
    assert np.array_equal(block[local[0], local[1], local[2]:local[2] + 200], marks)
    assert int(block.astype(np.int64).sum()) == int(marks.astype(np.int64).sum())


def test_a_file_changed_after_opening_is_refused(tmp_path):
    tmp = _tmp(tmp_path)
    VOL.tofile(tmp / "v.raw")
    arr, _ = lazy.open_volume(tmp / "v.raw", shape=VOL.shape, dtype="uint16", chunks=CHUNKS)
    with open(tmp / "v.raw", "ab") as fh:
        fh.write(b"\0\0")
    with pytest.raises(ValueError, match=r"^path: expected the volume data the probe found, "
                       r"found .*v.raw changed since it was probed \(size and modification"):
        arr.compute(scheduler="threads")


# ----------------------------------------------------------------------------- probe refusals


def _refused(path, match, **keys):
    """The probe, the in-memory reader and the lazy reader refuse with the same message."""
    with pytest.raises(ValueError, match=match) as probe:
        io.probe_volume(path, **keys)
    key, _, rest = str(probe.value).partition(": ")
    assert key in ("path", "shape", "dtype", "offset", "dataset", "content")
    assert rest.startswith("expected ") and ", found " in rest
    if "content" not in keys:
        with pytest.raises(ValueError) as reader:
            io.read_volume(path, **keys)
        assert str(reader.value) == str(probe.value)
    with pytest.raises(ValueError) as opened:
        lazy.open_volume(path, **keys)
    assert str(opened.value) == str(probe.value)


def test_hdf5_refusals(tmp_path):
    import h5py

    tmp = _tmp(tmp_path)
    small = VOL[:5, :7, :9]
    with h5py.File(tmp / "two.h5", "w") as fh:
        fh["a"] = small
        fh["g/b"] = small
        fh["flat"] = small[0]
    _refused(tmp / "two.h5", r"^dataset: expected the name of the volume's array \(dataset = '' "
             r"takes the one 3-D array, and .*two.h5 does not hold exactly one\), found the "
             r"arrays 'a' \(5, 7, 9\), 'flat' \(7, 9\), 'g/b' \(5, 7, 9\)$")
    _refused(tmp / "two.h5", r"^dataset: expected the name of an array in .*two.h5, found 'c', "
             r"but it holds the arrays 'a' \(5, 7, 9\), 'flat'", dataset="c")
    _refused(tmp / "two.h5", r"^dataset: .*found 'g', but it holds", dataset="g")   # a group
    _refused(tmp / "two.h5", r"^shape: expected a 3-D volume, found shape \(7, 9\) \(one 2-D "
             r"image\) in dataset 'flat' of .*two.h5$", dataset="flat")
    assert io.probe_volume(tmp / "two.h5", dataset="/g/b").dataset == "g/b"
    with h5py.File(tmp / "flat.h5", "w") as fh:
        fh["only"] = small[0]
    _refused(tmp / "flat.h5", r"^shape: expected a 3-D volume, found shape \(7, 9\) \(one 2-D "
             r"image\) in dataset 'only' of .*flat.h5$")
    with h5py.File(tmp / "thin.h5", "w") as fh:
        fh["v"] = small[:1]
        fh["mask"] = small > 500
        fh["f16"] = small.astype(np.float16)
    _refused(tmp / "thin.h5", r"^shape: expected at least 2 voxels along every axis \(P, M, N\), "
             r"found shape \(1, 7, 9\) \(a single plane or line of voxels\) in dataset 'v' of ",
             dataset="v")
    _refused(tmp / "thin.h5", r"^dtype: expected integer or floating grey values .*, found bool "
             r"\(a mask, not grey values\) in dataset 'mask'", dataset="mask")
    _refused(tmp / "thin.h5", r"^dtype: expected integer labels .* for content = 'labels', found "
             r"float16 in dataset 'f16'", dataset="f16", content="labels")
    _refused(tmp / "two.h5", r"^dtype: expected uint8 \(as stated\), found dataset 'a' of "
             r".*two.h5 holds uint16$", dataset="a", dtype="uint8")
    _refused(tmp / "two.h5", r"^shape: expected \(5, 7, 8\), found dataset 'a' of .*two.h5 has "
             r"shape \(5, 7, 9\)", dataset="a", shape=(5, 7, 8))
    _refused(tmp / "two.h5", r"^offset: expected 0 for an HDF5 file \(its header locates the "
             r"data; offset is for raw files\), found 4$", dataset="a", offset=4)
    with h5py.File(tmp / "blosc.h5", "w") as fh:        # a filter this installation lacks
        fh.create_dataset("v", shape=(4, 4, 4), dtype="u1", chunks=(4, 4, 4), compression=32001,
                          allow_unknown_filter=True)
    assert not h5py.h5z.filter_avail(32001)
    _refused(tmp / "blosc.h5", r"^path: expected an HDF5 filter this installation decodes, "
             r"found filter 32001 .* of dataset 'v' in .*blosc.h5$")
    (tmp / "noise.h5").write_bytes(np.random.default_rng(0).bytes(512))
    _refused(tmp / "noise.h5", r"^path: expected a readable HDF5 file, found .*noise.h5 is not a "
             r"readable HDF5 file")
    np.save(tmp / "v.npy", small)
    _refused(tmp / "v.npy", r"^dataset: expected '' for a .npy file \(only HDF5 files and zarr "
             r"groups hold named arrays\), found 'a'$", dataset="a")
    _refused(tmp / "v.npy", r"^dataset: expected the name of an array in the file \(a str, '' = "
             r"none\), found 3$", dataset=3)


def test_zarr_refusals_and_a_zarr_folder_is_not_a_slice_folder(tmp_path):
    import tifffile
    import zarr

    tmp = _tmp(tmp_path)
    small = VOL[:5, :7, :9]

    def array(name, values):
        z = zarr.open_array(str(tmp / name), mode="w", shape=values.shape, dtype=values.dtype,
                            chunks=(2,) * values.ndim)
        z[...] = values
        return tmp / name

    _refused(array("flat.zarr", small[0]), r"^shape: expected a 3-D volume, found shape "
             r"\(7, 9\) \(one 2-D image\) in .*flat.zarr$")
    _refused(array("thin.zarr", small[:, :1]), r"^shape: expected at least 2 voxels along every "
             r"axis \(P, M, N\), found shape \(5, 1, 9\)")
    _refused(array("v.zarr", small), r"^dtype: expected int16 \(as stated\), found .*v.zarr holds "
             r"uint16$", dtype="int16")
    _refused(tmp / "v.zarr", r"^dataset: expected '' for .*v.zarr, a zarr array \(only a group "
             r"holds named arrays\), found 'grey'$", dataset="grey")
    _refused(array("float.zarr", small.astype(np.float32)), r"^dtype: expected integer labels",
             content="labels")
    group = zarr.open_group(str(tmp / "g.zarr"), mode="w")
    _zarr_member(group, "x", small, (2, 2, 2))
    _zarr_member(group.create_group("sub"), "y", small, (2, 2, 2))
    _refused(tmp / "g.zarr", r"^dataset: expected the name of the volume's array .*, found the "
             r"arrays 'x' \(5, 7, 9\), 'sub/y' \(5, 7, 9\)$")
    _refused(tmp / "g.zarr", r"^dataset: expected the name of an array in .*g.zarr, found 'z'",
             dataset="z")
    assert np.array_equal(io.read_volume(tmp / "g.zarr", dataset="sub/y"), small)
    (tmp / "empty.zarr").mkdir()
    _refused(tmp / "empty.zarr", r"^path: expected a readable zarr array or group, found "
             r".*empty.zarr \(")
    _refused(tmp / "v.zarr", r"^offset: expected 0 for a zarr store", offset=8)
    # TIFF slices in a folder named *.zarr, or beside zarr metadata, are not a slice folder
    (tmp / "slices.zarr").mkdir()
    for k, plane in enumerate(small):
        tifffile.imwrite(tmp / "slices.zarr" / f"s{k}.tif", plane)
    _refused(tmp / "slices.zarr", r"^path: expected a readable zarr array or group")
    (tmp / "slices").mkdir()
    for k, plane in enumerate(small):
        tifffile.imwrite(tmp / "slices" / f"s{k}.tif", plane)
    assert io.probe_volume(tmp / "slices").format == "tiff_slices"
    (tmp / "slices" / ".zgroup").write_text('{"zarr_format": 2}')
    _refused(tmp / "slices", r"^dataset: expected the name of the volume's array .*, found no "
             r"array$")                    # a zarr group that holds no array


# ----------------------------------------------------------------------------- conversion


def _attrs(store):
    import zarr

    return dict(zarr.open(str(store), mode="r").attrs)


def test_conversion_round_trips_exactly(tmp_path, capsys):
    import zarr

    tmp = _tmp(tmp_path)
    formats = {label: (path, keys) for label, path, keys, _ in _formats(tmp)}
    for label in ("raw big", "npy Fortran", "tiff zlib", "tiff slices", "hdf5 chunked",
                  "zarr group"):
        path, keys = formats[label]
        ref = _reference(path, keys)
        dst = tmp / f"{label.replace(' ', '_')}.zarr"
        info = lazy.convert_to_zarr(path, dst, chunks=CHUNKS, attrs={"voxel_size": 1.4e-6},
                                    **keys)
        assert (info.path, info.format, info.shape) == (str(dst), "zarr", VOL.shape), label
        assert info.chunks == CHUNKS and zarr.open(str(dst), mode="r").chunks == CHUNKS
        assert info.dtype == ref.dtype.newbyteorder("=") and info.dtype.isnative
        back = io.read_volume(dst)
        assert back.dtype == info.dtype and np.array_equal(back, ref), label
        arr, _ = lazy.open_volume(dst)           # default: multiples of the stored chunks
        assert arr.chunksize == VOL.shape and np.array_equal(arr.compute(scheduler="threads"), ref)
        attrs = _attrs(dst)
        assert attrs["voxel_size"] == 1.4e-6
        assert attrs[lazy.MARKER]["source"] == os.path.abspath(path)
        probed = io.probe_volume(path, **keys)
        assert attrs[lazy.MARKER] | {"source": None, "version": None} == {
            "source": None, "format": probed.format, "dataset": probed.dataset, "axes": "zyx",
            "content": "grey", "source_dtype": ref.dtype.str, "version": None}
    # default chunks: a volume smaller than the cube is one chunk; axes and content recorded
    capsys.readouterr()
    info = lazy.convert_to_zarr(tmp / "c.npy", tmp / "default.zarr", axes="xzy", progress=True)
    assert "100% Completed" in capsys.readouterr().out
    assert info.chunks == VOL.shape and info.axes == "xzy"
    assert _attrs(tmp / "default.zarr")[lazy.MARKER]["axes"] == "xzy"
    assert not [p for p in tmp.iterdir() if ".partial-" in p.name or ".old-" in p.name]


def test_conversion_never_writes_over_what_it_did_not_write(tmp_path):
    import zarr

    tmp = _tmp(tmp_path)
    np.save(tmp / "v.npy", VOL)
    np.save(tmp / "w.npy", VOL[::-1])
    mine = tmp / "mine.zarr"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep me")
    foreign = zarr.open_array(str(tmp / "foreign.zarr"), mode="w", shape=(4, 4, 4), dtype="u1")
    foreign[...] = 7
    (tmp / "link.zarr").symlink_to(mine)

    def listing():
        return sorted((p.relative_to(tmp).as_posix(), p.stat().st_size if p.is_file() else 0)
                      for p in tmp.rglob("*"))

    before = listing()
    for dst, overwrite, match in (
            (tmp / "out.zr", False, r"^dst: expected a path ending in \.zarr .*found .*out.zr$"),
            (tmp / ".zarr", False, r"^dst: expected a path ending in \.zarr"),
            (tmp / "missing" / "x.zarr", False, r"^dst: expected a path in an existing folder, "
             r"found .*missing is not a folder$"),
            (mine, False, r"^dst: expected a path where nothing exists yet .*, found "
             r".*mine.zarr exists$"),
            (mine, True, r"^dst: expected a zarr store written by convert_to_zarr \(attribute "
             r"'fenicsvoid'\) for overwrite = True, found .*mine.zarr, which is not one: left "
             r"untouched$"),
            (tmp / "foreign.zarr", True, r"^dst: expected a zarr store written by "
             r"convert_to_zarr .*foreign.zarr, which is not one"),
            (tmp / "link.zarr", True, r"^dst: expected a zarr store written by convert_to_zarr "
             r".*link.zarr, which is not one")):
        with pytest.raises(ValueError, match=match):
            lazy.convert_to_zarr(tmp / "v.npy", dst, overwrite=overwrite)
    for attrs, match in (({"fenicsvoid": 1}, r"^attrs: expected keys other than 'fenicsvoid'"),
                         ({"h": float("nan")}, r"^attrs: expected a dict of JSON values"),
                         ({"h": object()}, r"^attrs: expected a dict of JSON values"),
                         ([("h", 1)], r"^attrs: expected a dict of JSON values")):
        with pytest.raises(ValueError, match=match):
            lazy.convert_to_zarr(tmp / "v.npy", tmp / "new.zarr", attrs=attrs)
    assert listing() == before
    assert (mine / "notes.txt").read_text() == "keep me"
    assert np.all(zarr.open(str(tmp / "foreign.zarr"), mode="r")[...] == 7)
    # its own store: refused without overwrite, replaced with it, nothing left beside
    own = tmp / "own.zarr"
    lazy.convert_to_zarr(tmp / "v.npy", own, chunks=16)
    with pytest.raises(ValueError, match=r"^dst: expected a path where nothing exists yet"):
        lazy.convert_to_zarr(tmp / "w.npy", own)
    assert np.array_equal(io.read_volume(own), VOL)
    info = lazy.convert_to_zarr(tmp / "w.npy", own, chunks=CHUNKS, overwrite=True)
    assert info.chunks == CHUNKS and np.array_equal(io.read_volume(own), VOL[::-1])
    assert _attrs(own)[lazy.MARKER]["source"] == os.path.abspath(tmp / "w.npy")
    assert sorted(p.name for p in tmp.iterdir()) == [
        "foreign.zarr", "link.zarr", "mine.zarr", "own.zarr", "v.npy", "w.npy"]


def test_a_failed_conversion_leaves_nothing(tmp_path, monkeypatch):
    import tifffile

    tmp = _tmp(tmp_path)
    folder = tmp / "slices"
    folder.mkdir()
    for k, plane in enumerate(VOL):
        tifffile.imwrite(folder / f"slice_{k:04d}.tif", plane)
    VOL.tofile(tmp / "v.raw")
    before = sorted(p.name for p in tmp.iterdir())
    real_probe = io.probe_volume

    def probe_then_corrupt(path, **keys):
        info = real_probe(path, **keys)
        if info.format == "tiff_slices":                     # the last slice breaks after it
            Path(info.files[-1]).write_bytes(b"II*\0" + b"\xff" * 60)
        return info

    monkeypatch.setattr(io, "probe_volume", probe_then_corrupt)
    with pytest.raises(ValueError, match=r"^path: expected the volume data the probe found, "
                       r"found .*slice_0036.tif changed since it was probed"):
        lazy.convert_to_zarr(folder, tmp / "slices.zarr", chunks=8)
    monkeypatch.setattr(io, "probe_volume", real_probe)
    assert sorted(p.name for p in tmp.iterdir()) == before

    real_write = lazy._write_block
    for error in (RuntimeError("disk full"), KeyboardInterrupt()):
        calls = []

        def failing(block, store, block_info=None, error=error, calls=calls):
            calls.append(store)
            if len(calls) > 3:                           # after some chunks are written
                raise error
            return real_write(block, store, block_info=block_info)

        monkeypatch.setattr(lazy, "_write_block", failing)
        with pytest.raises(type(error)):
            lazy.convert_to_zarr(tmp / "v.raw", tmp / "raw.zarr", chunks=8, shape=VOL.shape,
                                 dtype="uint16")
        assert len(calls) > 3 and Path(calls[0]).parent == tmp
        assert Path(calls[0]).name.startswith("raw.zarr.partial-")     # a sibling of dst
        assert sorted(p.name for p in tmp.iterdir()) == before
    monkeypatch.setattr(lazy, "_write_block", real_write)


def test_a_late_chunk_writer_takes_back_what_it_wrote(tmp_path, monkeypatch):
    import zarr

    tmp = _tmp(tmp_path)
    store = tmp / "late.zarr.partial-test"
    ones = np.ones((2, 2, 2), np.uint8)
    where = {0: {"array-location": [(0, 2), (0, 2), (0, 2)]}}
    zarr.open_array(str(store), mode="w", shape=(4, 4, 4), chunks=(2, 2, 2), dtype="u1")
    assert lazy._write_block(ones, str(store), block_info=where).sum() == 1
    assert np.array_equal(zarr.open(str(store), mode="r")[...] == 1,
                          np.pad(ones, ((0, 2),) * 3).astype(bool))
    # discarded while the writer wrote: it finds the metadata gone and deletes the folder
    real_open = zarr.open_array

    def open_then_discard(path, **keys):
        target = real_open(path, **keys)
        for name in (".zarray", "zarr.json"):
            if (store / name).exists():
                (store / name).unlink()
        return target

    monkeypatch.setattr(zarr, "open_array", open_then_discard)
    lazy._write_block(ones, str(store), block_info=where)
    assert not store.exists()
    # discarded before the writer started: it cannot open the store and writes nothing
    monkeypatch.setattr(zarr, "open_array", real_open)
    with pytest.raises((ValueError, OSError, KeyError)):
        lazy._write_block(ones, str(store), block_info=where)
    assert not store.exists() and list(tmp.iterdir()) == []


# ----------------------------------------------------------------------------- dask cluster


@pytest.fixture(scope="module")
def client():
    import distributed

    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       dashboard_address=None)
    client = distributed.Client(cluster)
    yield client
    client.close()
    cluster.close()


@pytest.mark.skip_in_parallel
def test_every_format_computes_on_a_distributed_cluster(tmp_path, client):
    import distributed

    assert distributed.default_client() is client
    exact_sum = int(VOL.astype(np.int64).sum())
    for label, path, keys, _ in _formats(tmp_path):
        arr, _ = lazy.open_volume(path, chunks=CHUNKS, **keys)
        assert int(arr.astype(np.int64).sum().compute()) == exact_sum, label
        block = arr.blocks[1, 2, 0].compute()
        assert block.dtype == arr.dtype and np.array_equal(block, VOL[16:32, 24:36, :20]), label


@pytest.mark.skip_in_parallel
def test_conversion_on_a_distributed_cluster(tmp_path, client):
    formats = {label: (path, keys) for label, path, keys, _ in _formats(tmp_path)}
    for label in ("raw big", "tiff slices", "hdf5 chunked"):
        path, keys = formats[label]
        dst = tmp_path / f"{label.replace(' ', '_')}.zarr"
        info = lazy.convert_to_zarr(path, dst, chunks=CHUNKS, **keys)
        assert info.chunks == CHUNKS
        assert np.array_equal(io.read_volume(dst), io.read_volume(path, **keys)), label
    assert not [p for p in tmp_path.iterdir() if ".partial-" in p.name]


def test_the_convert_command(tmp_path, capsys):
    """``fenicsvoid convert``: a store equal to the source, then a refusal in one line (exit 2)
    that leaves the existing store as it was."""
    from fenicsvoid import cli

    tmp = _tmp(tmp_path)
    src = tmp / "scan.npy"
    values = np.random.default_rng(5).integers(0, 255, (20, 17, 13), dtype=np.uint8)
    np.save(src, values)
    dst = tmp / "scan.zarr"
    assert cli.main(["convert", str(src), str(dst), "--chunks", "8", "--voxel-size", "1.4e-6",
                     "-q"]) == 0
    arr, info = lazy.open_volume(dst)
    np.testing.assert_array_equal(arr.compute(), values)
    assert info.chunks == (8, 8, 8)
    assert _attrs(dst)["voxel_size"] == 1.4e-6
    before = sorted(p.name for p in dst.rglob("*"))
    capsys.readouterr()
    assert cli.main(["convert", str(src), str(dst), "-q"]) == 2
    err = capsys.readouterr().err
    if MPI.COMM_WORLD.rank == 0:  # the one line comes from rank 0
        assert err.count("\n") == 1 and "exists" in err
    assert sorted(p.name for p in dst.rglob("*")) == before
