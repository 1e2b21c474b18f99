# SPDX-License-Identifier: MIT
"""Out-of-core volumes (S0 for scans larger than memory): lazy dask arrays and zarr stores.

:func:`open_volume` returns a volume as a :class:`dask.array.Array` that reads nothing until it
is computed, for every format of :mod:`fenicsvoid.microct.io` (spec 03 §2 readers: ``.npy``,
raw, multi-page TIFF, TIFF-slice folder, and HDF5 and zarr). It calls
:func:`fenicsvoid.microct.io.probe_volume` first, so it refuses exactly what the probe and the
in-memory reader refuse, with the same message, and its values and dtype are those of
:func:`fenicsvoid.microct.io.read_volume` (never rescaled, byte order as stored).
:func:`convert_to_zarr` writes any of them into a chunked zarr store, the format the rest of a
dask pipeline reads fastest; :func:`choose_chunks` is the chunk rule of both. Arrays are
``(P, M, N)`` = (plane, row, column), as everywhere in :mod:`fenicsvoid.microct`.

Choices the spec leaves open:

* **How each format is read.** A volume whose voxels are one contiguous block of its file
  (``.npy`` in C or Fortran order, raw, an uncompressed contiguous TIFF:
  :attr:`~fenicsvoid.microct.io.VolumeInfo.offset` is set) is read region by region: each
  chunk maps the file by its path (``np.memmap`` at the probed offset) and copies out its own
  box. An HDF5 dataset is read the same way through h5py, each chunk opening the file by path
  (an open h5py dataset does not pickle, so it cannot reach a distributed worker). In both
  cases the dask graph holds one small reader (path, offset, shape, dtype, order, and the
  file's size and modification time, checked before every read and part of the graph's
  name) and one ``(reader, box)`` entry per chunk, whatever the volume's size, never the
  voxels (2 GiB in 1024 chunks pickles to 59 kB with dask 2022.12). A zarr array
  goes through :func:`dask.array.from_zarr` (a zarr array pickles as its store's path). A
  compressed or non-contiguous TIFF and a TIFF-slice folder are decoded page by page (a page
  cannot be read in parts): each chunk holds whole planes and decodes its own pages, opening
  the file (or its slice files, in the probed order
  :attr:`~fenicsvoid.microct.io.VolumeInfo.files`) by path; a multi-page TIFF walks its page
  chain from the file's start to the chunk's first page (a few µs per page directory).
* **Chunks** (:func:`choose_chunks`, ``chunks = None``). Every axis starts at one voxel, or at
  the storage chunk of an HDF5 dataset or zarr array (so that no storage chunk is decoded by
  two dask chunks), or at the whole plane for the page-by-page formats; then all axes shorter
  than the volume double together, each capped at the volume's side, as long as the chunk
  holds at most ``target_bytes`` (default :data:`TARGET_BYTES` = 64 MiB). With nothing stored
  this is the largest power-of-two cube that fits: side 256 for 1 to 4-byte voxels (256³ is
  16 MiB of uint8, 32 MiB of uint16, 64 MiB of float32) and 128 for 8-byte ones (16 MiB);
  the whole axis where the volume is smaller. Page-by-page formats get whole planes, the
  largest power-of-two count that fits (at least one plane); rechunking them to cubes, which
  holds a slab of planes as deep as the cube side, is left to the caller
  (:func:`convert_to_zarr` does it). A chunk larger than the volume along an axis is the whole
  axis. ``chunks`` may be one cube side or three sides (P, M, N); a user's chunks on a
  page-by-page format are read as slabs of ``chunks[0]`` whole planes and then split
  (``rechunk``), so that each page is decoded once.
* **Memory.** Nothing here loads a whole volume. Computing a block-format chunk holds that
  chunk (at most ``target_bytes`` by default); a page-by-page chunk holds its planes
  (k·M·N·itemsize, at most ``target_bytes`` unless one plane is larger).
  :func:`convert_to_zarr` adds, per chunk being written, its compressed copy (and a
  byte-swapped copy for big-endian data), and for a page-by-page source the slab of
  ``chunks[0]`` planes that the rechunk to cubes gathers (256 planes of a 4000² uint16 scan
  are 8 GB: pass smaller ``chunks`` there when memory is short).
* **Conversion** (:func:`convert_to_zarr`). The store is one zarr array at the top of a folder
  named ``*.zarr``, in the installed zarr's default format and compressor (zarr 2: format 2,
  Blosc-LZ4; zarr 3: format 3, Zstd), its chunks the ``chunks`` argument or
  :func:`choose_chunks` cubes, its values those of the source in native byte order. It is
  written into a sibling folder ``<dst>.partial-<random>`` and renamed into place once every
  chunk is written and its attributes are set, so a store at ``dst`` is always complete. On
  any exit before that (an exception, ``KeyboardInterrupt``, ``SystemExit``) the partial store
  is deleted: first its metadata, then the folder; a chunk writer that opened the store before
  the deletion and finds the metadata gone after writing deletes the folder again, so no late
  write survives (on dask's threaded scheduler the running writers are also waited for). A
  signal that kills the process without a Python exception leaves the partial folder, which
  never carries the name ``dst``. Nothing at ``dst`` is ever written over: an existing path is
  refused, and ``overwrite = True`` replaces only a zarr array whose attributes hold
  :data:`MARKER` (one this function wrote; it is moved aside, replaced, then deleted), never a
  folder, file or link of anyone else. Measured on a 512³ uint8 raw file (128 MiB, from the
  page cache, 2 cores shared with other jobs, zarr 2.13): opening takes 0.4 ms (5 ms the
  first time), the conversion 280–300 MB/s with the default 256³ chunks, 100 MB/s with 64³.
* **Attributes** of a converted store: :data:`MARKER` maps to the source's absolute path,
  format, dataset, axes, content and stored dtype (byte order included) and the fenicsvoid
  version; the caller's ``attrs`` (e.g. ``voxel_size``) sit beside it at the top level and
  must be JSON values (NaN and infinity refused).
* **Schedulers.** Everything runs on whatever scheduler is active: dask's threaded default
  (:func:`convert_to_zarr` then uses its own thread pool of dask's ``num_workers``, so that
  it can wait for running writers when it fails), or a :class:`distributed.Client` (its workers
  must see the same file system). ``progress = True`` shows
  :class:`dask.diagnostics.ProgressBar` on the console for the local schedulers; with a
  Client, progress is the caller's (``distributed.progress`` or the dashboard).
"""

import concurrent.futures
import contextlib
import json
import math
import os
import shutil
import uuid
from pathlib import Path

import numpy as np

from fenicsvoid import __version__
from fenicsvoid.microct import io

__all__ = ["MARKER", "TARGET_BYTES", "choose_chunks", "convert_to_zarr", "open_volume"]

TARGET_BYTES = 64 << 20
"""Default chunk size of :func:`choose_chunks`, bytes (an upper bound, not a target hit)."""

MARKER = "fenicsvoid"
"""Attribute that marks a zarr store written by :func:`convert_to_zarr`."""

_METADATA = (".zarray", "zarr.json")
"""Array metadata files of zarr formats 2 and 3."""


def _fail(key, expected, found):
    """The library's input error, "key: expected X, found Y"."""
    return ValueError(f"{key}: expected {expected}, found {found}")


def _positive_int(value):
    return (not isinstance(value, bool) and isinstance(value, int | np.integer)
            and int(value) >= 1)


def _sides(value, key, expected):
    """Three positive integers from ``value`` (a 3-sequence), else ValueError for ``key``."""
    try:
        sides = tuple(value)
    except TypeError:
        sides = ()
    if len(sides) != 3 or not all(_positive_int(s) for s in sides):
        raise _fail(key, expected, repr(value))
    return tuple(int(s) for s in sides)


def choose_chunks(shape, dtype, *, target_bytes=None, planes_contiguous=False, stored=None):
    """The dask chunk shape for a volume on this machine (see the module notes for the rule).

    Every axis starts at 1 voxel, at ``stored`` (storage chunks to align to), or at the whole
    plane (``planes_contiguous``); the axes not yet whole then double together, capped at the
    volume's sides, while the chunk holds at most ``target_bytes``. So with nothing stored the
    result is the largest power-of-two cube within ``target_bytes`` (the whole axis where the
    volume is smaller), and with ``planes_contiguous`` a power-of-two number of whole planes.

    Args:
        shape: (P, M, N) voxels.
        dtype: voxel type (its itemsize counts).
        target_bytes: most bytes per chunk, default :data:`TARGET_BYTES` (64 MiB); a starting
            chunk (one voxel, ``stored`` or a plane) that is larger is returned as it is.
        planes_contiguous: chunks of whole planes (M, N full), for formats decoded page by page
            (compressed TIFF, TIFF slices); a ``rechunk`` to cubes is the caller's.
        stored: (P, M, N) storage chunks of an HDF5 dataset or zarr array, or None: every chunk
            side is then a multiple of the stored one (or the volume's side).

    Returns:
        tuple (cP, cM, cN) of chunk sides, voxels.

    Raises:
        ValueError: ``shape`` or ``stored`` not three positive integers, an unknown ``dtype``,
            ``target_bytes`` not a positive integer.
    """
    shape = _sides(shape, "shape", "three positive integers (P, M, N)")
    try:
        itemsize = np.dtype(dtype).itemsize
    except (TypeError, ValueError):
        raise _fail("dtype", "a numpy dtype such as 'uint16'", repr(dtype)) from None
    target = TARGET_BYTES if target_bytes is None else target_bytes
    if not _positive_int(target):
        raise _fail("target_bytes", "a positive number of bytes", repr(target_bytes))
    side = [1, 1, 1]
    if stored is not None and len(stored):
        side = list(_sides(stored, "stored", "three positive storage chunk sides (P, M, N)"))
    if planes_contiguous:
        side[1:] = shape[1:]
    side = [min(c, s) for c, s in zip(side, shape, strict=True)]
    while True:
        grown = [min(2 * c, s) for c, s in zip(side, shape, strict=True)]
        if grown == side or math.prod(grown) * itemsize > target:
            return tuple(side)
        side = grown


def _chunks_of(chunks, shape):
    """User ``chunks`` (one cube side or three sides) as three sides capped at ``shape``."""
    expected = "a positive cube side or three positive chunk sides (P, M, N), in voxels"
    if _positive_int(chunks):
        sides = (int(chunks),) * 3
    elif isinstance(chunks, str | bytes):
        raise _fail("chunks", expected, repr(chunks))
    else:
        sides = _sides(chunks, "chunks", expected)
    return tuple(min(c, s) for c, s in zip(sides, shape, strict=True))


def _changed(path, err):
    """The error of a chunk whose file no longer holds what the probe found."""
    why = err if isinstance(err, str) else f"{type(err).__name__}: {err}"
    return _fail("path", "the volume data the probe found", f"{path} changed since it was probed "
                 f"({why})")


def _boxes(key):
    """``key`` (slices, as dask's getter passes them) as three slices."""
    key = key if isinstance(key, tuple) else (key,)
    key = key + (slice(None),) * (3 - len(key))
    if len(key) != 3 or not all(isinstance(k, slice) for k in key):
        raise TypeError(f"chunks are read with three slices, not {key!r}")
    return key


def _stamp(path):
    """(size, modification time in ns) of a file: what tells that it changed."""
    stat = os.stat(path)
    return stat.st_size, stat.st_mtime_ns


class _Source:
    """A volume read by path, chunk by chunk: what dask's ``from_array`` needs and no more.

    Each read first checks that the file's size and modification time are those seen when
    the array was opened.
    """

    ndim = 3

    def __init__(self, info):
        self.path, self.shape, self.dtype = info.path, info.shape, info.dtype
        self._stamp = _stamp(info.path)

    def __dask_tokenize__(self):
        return (type(self).__name__, self.path, self.shape, self.dtype.str, self._stamp,
                *self._key())

    def _key(self):
        return ()

    def _check(self, path=None, stamp=None):
        """Raise the ``path: ...`` error if the file changed since the array was opened."""
        path, stamp = (self.path, self._stamp) if path is None else (path, stamp)
        try:
            now = _stamp(path)
        except OSError as err:
            raise _changed(path, err) from None
        if now != stamp:
            raise _changed(path, f"size and modification time {now}, not {stamp}")


class _FileBlock(_Source):
    """A contiguous block of a file (``.npy``, raw, contiguous TIFF), read box by box."""

    def __init__(self, info):
        super().__init__(info)
        self.offset, self.order = info.offset, info.order

    def _key(self):
        return self.offset, self.order

    def __getitem__(self, key):
        self._check()
        try:
            mapped = np.memmap(self.path, dtype=self.dtype, mode="r", offset=self.offset,
                               shape=self.shape, order=self.order)
        except (OSError, ValueError) as err:
            raise _changed(self.path, err) from err
        return np.array(mapped[_boxes(key)])


class _Hdf5Dataset(_Source):
    """An HDF5 dataset, read box by box through h5py, the file opened by path per chunk."""

    def __init__(self, info):
        super().__init__(info)
        self.dataset = info.dataset

    def _key(self):
        return (self.dataset,)

    def __getitem__(self, key):
        import h5py

        key = _boxes(key)
        self._check()
        with h5py.File(self.path, "r") as fh:
            return np.asarray(fh[self.dataset][key], self.dtype)


class _Pages(_Source):
    """Planes decoded whole, page by page: a multi-page TIFF or a TIFF-slice folder."""

    def __init__(self, info):
        super().__init__(info)
        self.files = info.files
        self._stamps = tuple(_stamp(f) for f in info.files)

    def _key(self):
        return self.files, self._stamps

    def __getitem__(self, key):
        import tifffile

        planes, rows, columns = _boxes(key)
        index = range(*planes.indices(self.shape[0]))
        out = np.empty((len(index), *self.shape[1:]), self.dtype)
        name = self.path
        if not self.files:
            self._check()
        try:
            if self.files:
                for i, k in enumerate(index):
                    name = self.files[k]
                    self._check(name, self._stamps[k])
                    with tifffile.TiffFile(name) as tif:
                        out[i] = self._plane(tif.pages[0])
            else:
                with tifffile.TiffFile(name) as tif:
                    for i, k in enumerate(index):
                        out[i] = self._plane(tif.pages[k])
        except ValueError as err:
            if str(err).startswith("path: "):
                raise
            raise _changed(name, err) from err
        except Exception as err:  # tifffile raises several types for a changed file
            raise _changed(name, err) from err
        return out[:, rows, columns]

    def _plane(self, page):
        plane = page.asarray()
        if plane.shape != self.shape[1:]:
            raise ValueError(f"a page of shape {plane.shape}, not {self.shape[1:]}")
        return plane


def _paged(info):
    """Whether ``info`` is decoded page by page (no contiguous block, not HDF5 or zarr)."""
    return info.offset is None and info.format in ("tiff", "tiff_slices")


def _zarr_array(info):
    import zarr

    node = zarr.open(info.path, mode="r")
    return node[info.dataset] if info.dataset else node


def _lazy(info, sides):
    """The dask array of a probed volume, chunks ``sides`` (None: :func:`choose_chunks`)."""
    import dask.array as da

    meta = np.empty((0, 0, 0), info.dtype)
    if info.format == "zarr":
        chunks = sides or choose_chunks(info.shape, info.dtype, stored=info.chunks)
        return da.from_zarr(_zarr_array(info), chunks=chunks)
    if _paged(info):
        planes = sides[0] if sides else choose_chunks(info.shape, info.dtype,
                                                      planes_contiguous=True)[0]
        read = (planes, *info.shape[1:])
        arr = da.from_array(_Pages(info), chunks=read, lock=False, meta=meta)
        return arr.rechunk(sides) if sides and tuple(sides) != read else arr
    if info.format == "hdf5":
        source = _Hdf5Dataset(info)
        chunks = sides or choose_chunks(info.shape, info.dtype, stored=info.chunks)
    else:
        source = _FileBlock(info)
        chunks = sides or choose_chunks(info.shape, info.dtype)
    return da.from_array(source, chunks=chunks, lock=False, meta=meta)


def open_volume(path, *, shape=None, dtype=None, byte_order="little", offset=0, axes="zyx",
                content="grey", dataset="", chunks=None):
    """Open a volume as a lazy dask array (S0 out of core); no voxel is read until computed.

    The keys are those of :func:`fenicsvoid.microct.io.probe_volume`, which runs first (it
    reads headers only); how each format is read and chunked is in the module notes.

    Args:
        path: file or folder, as :func:`~fenicsvoid.microct.io.probe_volume`.
        shape: (P, M, N) for a raw file; otherwise, if given, the shape the file must have.
        dtype: numpy dtype name for a raw file; otherwise, if given, the file's dtype.
        byte_order: ``"little"`` or ``"big"``, raw files only.
        offset: header bytes before the data, raw files only.
        axes: array-axes mapping (see :func:`fenicsvoid.microct.io.parse_axes`).
        content: ``"grey"`` or ``"labels"``.
        dataset: the volume's array in an HDF5 file or a zarr group (``""`` = the one 3-D
            array there).
        chunks: None (:func:`choose_chunks`), one cube side, or (cP, cM, cN), in voxels; a
            side larger than the volume is the whole axis.

    Returns:
        ``(array, info)``: a dask array (P, M, N) of the stored dtype (byte order included),
        equal to :func:`fenicsvoid.microct.io.read_volume` of the same file when computed,
        and the probe's :class:`~fenicsvoid.microct.io.VolumeInfo`.

    Raises:
        ValueError: what :func:`~fenicsvoid.microct.io.probe_volume` refuses; bad ``chunks``.
            Computing a chunk raises ValueError ``path: ...`` if the file changed since.
    """
    info = io.probe_volume(path, shape=shape, dtype=dtype, byte_order=byte_order,
                           offset=offset, axes=axes, content=content, dataset=dataset)
    sides = None if chunks is None else _chunks_of(chunks, info.shape)
    return _lazy(info, sides), info


# ----------------------------------------------------------------------------- zarr stores


def _client():
    """The active distributed Client, or None."""
    try:
        from distributed import default_client
    except ImportError:
        return None
    try:
        return default_client()
    except ValueError:
        return None


def _has_metadata(store):
    return any(os.path.isfile(os.path.join(store, name)) for name in _METADATA)


def _discard(store):
    """Delete a partial store: its metadata first (chunk writers check it), then the folder."""
    for name in _METADATA:
        with contextlib.suppress(OSError):
            os.remove(os.path.join(store, name))
    shutil.rmtree(store, ignore_errors=True)


def _write_block(block, store, block_info=None):
    """Write one chunk into the partial store at ``store``; 1 when written.

    The store is opened by path (``mode="r+"``: it is never created here), so a writer that
    starts after the store was discarded fails; one that finds the metadata gone after its
    write discards the folder again.
    """
    import zarr

    box = tuple(slice(a, b) for a, b in block_info[0]["array-location"])
    if not _has_metadata(store):  # discarded: some zarr versions create the folder on open
        raise ValueError(f"store: expected the partial store {store}, found it discarded")
    target = zarr.open_array(store, mode="r+")
    target[box] = block
    if not _has_metadata(store):
        shutil.rmtree(store, ignore_errors=True)
    return np.ones((1, 1, 1), np.int64)


def _compute(collection, progress):
    """Compute on the active scheduler; on dask's threaded default with a pool of our own."""
    import dask
    from dask.diagnostics import ProgressBar
    from dask.system import CPU_COUNT

    client = _client()
    bar = ProgressBar() if progress and client is None else contextlib.nullcontext()
    with bar:
        if client is not None or dask.config.get("scheduler", None) is not None:
            return collection.compute()
        workers = dask.config.get("num_workers", None) or CPU_COUNT
        pool = concurrent.futures.ThreadPoolExecutor(workers)
        try:
            return collection.compute(scheduler="threads", pool=pool)
        finally:
            pool.shutdown(wait=True, cancel_futures=True)


def _user_attrs(attrs):
    if attrs is None:
        return {}
    expected = "a dict of JSON values with str keys (numbers, strings, lists, dicts)"
    if not isinstance(attrs, dict) or not all(isinstance(k, str) for k in attrs):
        raise _fail("attrs", expected, repr(attrs))
    if MARKER in attrs:
        raise _fail("attrs", f"keys other than '{MARKER}' (it marks the stores convert_to_zarr "
                    "writes)", f"'{MARKER}'")
    try:
        json.dumps(attrs, allow_nan=False)
    except (TypeError, ValueError) as err:
        raise _fail("attrs", expected, f"{attrs!r} ({err})") from None
    return dict(attrs)


def _own_store(dst):
    """Refuse unless ``dst`` is a zarr array this module wrote (never follows a link)."""
    import zarr

    refuse = _fail("dst", f"a zarr store written by convert_to_zarr (attribute '{MARKER}') "
                   "for overwrite = True", f"{dst}, which is not one: left untouched")
    if dst.is_symlink() or not dst.is_dir():
        raise refuse
    try:
        node = zarr.open(str(dst), mode="r")
        ours = isinstance(node, zarr.Array) and MARKER in dict(node.attrs)
    except Exception:  # zarr 2 and 3 raise several types for what is not a store
        ours = False
    if not ours:
        raise refuse


def _check_dst(dst, overwrite):
    try:
        text = os.fspath(dst)
    except TypeError:
        raise _fail("dst", "a path ending in .zarr", repr(dst)) from None
    path = Path(text)
    if not path.name.lower().endswith(".zarr") or path.name.lower() == ".zarr":
        raise _fail("dst", "a path ending in .zarr (a folder name such as volume.zarr)", text)
    if not path.parent.is_dir():
        raise _fail("dst", "a path in an existing folder", f"{path.parent} is not a folder")
    if os.path.lexists(path):
        if not overwrite:
            raise _fail("dst", "a path where nothing exists yet (a store is never written "
                        "over; overwrite = True replaces a store convert_to_zarr wrote)",
                        f"{path} exists")
        _own_store(path)
    return path


def _place(partial, dst, overwrite):
    """Rename the finished store into place, moving aside (then deleting) an own old one."""
    if not os.path.lexists(dst):
        os.rename(partial, dst)
        return
    if not overwrite:
        raise _fail("dst", "a path where nothing exists yet", f"{dst} appeared during the "
                    "conversion")
    _own_store(dst)
    old = dst.with_name(f"{dst.name}.old-{uuid.uuid4().hex[:12]}")
    os.rename(dst, old)
    try:
        os.rename(partial, dst)
    except BaseException:
        os.rename(old, dst)
        raise
    shutil.rmtree(old, ignore_errors=True)


def convert_to_zarr(path, dst, *, chunks=None, overwrite=False, attrs=None, progress=False,
                    **volume_keys):
    """Convert a volume of any format into a chunked zarr store, out of core.

    The source is probed and read lazily (:func:`open_volume`), rechunked to the store's
    chunks, and written chunk by chunk into ``<dst>.partial-<random>``, which is renamed to
    ``dst`` when complete (see the module notes for the guarantees, attributes and memory).

    Args:
        path: the source volume, as :func:`open_volume`.
        dst: the store to create, a folder path ending in ``.zarr`` in an existing folder.
        chunks: the store's chunks: None (:func:`choose_chunks` cubes), one cube side, or
            (cP, cM, cN), in voxels.
        overwrite: replace ``dst`` if it is a store this function wrote (never anything else).
        attrs: dict of JSON values stored in the store's attributes (e.g. ``voxel_size``).
        progress: show dask's console progress bar (local schedulers only).
        **volume_keys: the source's keys of :func:`open_volume` (``shape``, ``dtype``,
            ``byte_order``, ``offset``, ``axes``, ``content``, ``dataset``); an unknown key is
            a TypeError.

    Returns:
        :class:`~fenicsvoid.microct.io.VolumeInfo` of the written store (format ``"zarr"``,
        its shape, native dtype and ``chunks``), from :func:`~fenicsvoid.microct.io.
        probe_volume`.

    Raises:
        ValueError: ``dst`` not ending in ``.zarr``, in a missing folder, or existing (unless
            ``overwrite`` and it is an own store); bad ``chunks`` or ``attrs``; what
            :func:`open_volume` refuses; ``path: ...`` if the source changed since it was
            probed. Nothing is left behind on any error.
    """
    import zarr

    if not isinstance(overwrite, bool):
        raise _fail("overwrite", "True or False", repr(overwrite))
    dst = _check_dst(dst, overwrite)
    user = _user_attrs(attrs)
    info = io.probe_volume(path, **volume_keys)
    store_chunks = (choose_chunks(info.shape, info.dtype) if chunks is None
                    else _chunks_of(chunks, info.shape))
    source = _lazy(info, None if _paged(info) else store_chunks)
    if source.chunksize != store_chunks:
        source = source.rechunk(store_chunks)
    native = info.dtype.newbyteorder("=")
    if info.dtype != native:
        source = source.astype(native)
    record = dict(user)
    record[MARKER] = {"source": os.path.abspath(info.path), "format": info.format,
                      "dataset": info.dataset, "axes": info.axes, "content": info.content,
                      "source_dtype": info.dtype.str, "version": __version__}
    partial = str(dst.with_name(f"{dst.name}.partial-{uuid.uuid4().hex[:12]}"))
    os.mkdir(partial)       # the umask's permissions (a temporary folder's 0700 would stay)
    try:
        zarr.open_array(partial, mode="w", shape=info.shape, chunks=store_chunks, dtype=native)
        written = source.map_blocks(_write_block, partial, chunks=(1, 1, 1), dtype=np.int64,
                                    meta=np.empty((0, 0, 0), np.int64))
        count = int(_compute(written.sum(), progress))
        if count != math.prod(source.numblocks):
            raise RuntimeError(f"convert_to_zarr: {count} of {math.prod(source.numblocks)} "
                               f"chunks written to {partial}")
        zarr.open_array(partial, mode="r+").attrs.update(record)
        _place(partial, dst, overwrite)
    except BaseException:
        _discard(partial)
        raise
    return io.probe_volume(dst, axes=info.axes, content=info.content)
