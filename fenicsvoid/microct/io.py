# SPDX-License-Identifier: MIT
"""Volume readers (S0) with a header probe and a value scan, and the array-to-physical axes.

Arrays are ``(P, M, N)`` = (plane, row, column) inside the library (STYLE §14). ``axes`` names
the physical axis of each array axis, e.g. ``"zyx"`` (the default: planes along the print
direction z, rows along y, columns along x, spec 03 §2); a ``-`` before a letter means the
index runs towards the negative physical axis (``"z-xy"``). Every reported vector or tensor is
in the physical (x, y, z) frame; :func:`to_xyz` and :func:`from_xyz` convert whole volumes (the
hand-over ``labels.npy`` of the ``rve`` scene is in axis order x, y, z), and
:func:`index_to_physical` converts vectors and tensors. This is the only place the mapping is
written.

Checking a volume before any computation is two steps. :func:`probe_volume` reads headers only
(the ``.npy`` header, the TIFF page directories, the raw file size) and returns a
:class:`VolumeInfo`; every reader calls it first, so a file the probe accepts is one the reader
loads, and the other way round. :func:`scan_volume` then streams the voxels once, in bounded
memory, for what only the values tell (NaN, a constant volume, labels outside 0, 1, 2).
:func:`check_rois` places the ROIs in the probed shape. Each refusal is a ``ValueError``
"key: expected X, found Y", ``key`` one of the ``[volume]`` keys (``path``, ``shape``, ``dtype``,
``byte_order``, ``offset``, ``axes``, ``content``, ``roi_size``, ``roi_corners``).

Choices the spec leaves open:

* Readers never rescale intensities (spec 03 §2) and never load more than asked: ``.npy`` and
  raw files are memory-mapped, an uncompressed contiguous TIFF too; a TIFF-slice folder or a
  compressed TIFF is read page by page into one preallocated array. A 1000³ uint16 volume is
  2 GB, so it fits the 24 GiB machine either way, and the segmentation works on it in slabs
  (:mod:`fenicsvoid.microct.segment`).
* Format by name: ``.npy``; ``.tif``/``.tiff`` (a multi-page file); ``.h5``/``.hdf5`` (an
  HDF5 file); a folder named ``*.zarr``, or holding zarr metadata (``.zarray``, ``.zgroup``
  or ``zarr.json``), is a zarr store; any other folder is one of TIFF slices, whatever its
  name, except ``*.npy``; anything else is raw binary with ``shape`` and ``dtype``. A path
  written with a trailing ``/`` must be a folder. ``offset`` belongs to raw files (the other
  formats locate their data themselves): non-zero elsewhere is refused, and so is a ``shape``
  or ``dtype`` that the file's header contradicts (byte order aside).
* HDF5 and zarr hold named arrays: ``dataset`` names the volume's (an HDF5 dataset path such
  as ``"scan/grey"``; the array's path in a zarr group, ``""`` for a zarr array at the top).
  With ``dataset = ""`` the volume is the one 3-D array of the file or group (searched
  through every subgroup), or its only array whatever its shape (then refused by the shape
  rules); otherwise the probe refuses with the list of arrays found and their shapes. The
  other formats hold one volume: a non-empty ``dataset`` is refused there, as ``offset`` is.
  Only metadata is read (h5py's dataset shape, dtype and filter pipeline; zarr's array
  metadata). An HDF5 dataset needs every filter of its pipeline available in this
  installation (``h5py.h5z.filter_avail``), as a TIFF needs its codec; a zarr store must open
  with the installed zarr (its codecs are checked as it opens). HDF5 and zarr volumes are
  read through h5py and zarr (never memory-mapped, ``offset`` is None); ``chunks`` records
  their storage chunks.
* A raw file must hold exactly ``offset + prod(shape)·itemsize`` bytes; otherwise it is refused
  with both numbers (a header is declared with ``offset``; a trailer is not accepted silently).
  A ``.npy`` must hold at least its header plus its data (``np.save`` writes nothing after it).
* A multi-page TIFF is one plane per page, in file order: every page must be one 2-D grey image
  (one sample per pixel, no RGB) of the first page's shape and dtype, its strips or tiles
  inside the file, in a compression this installation decodes, and the page chain unbroken (a
  file cut short is refused, not read as fewer planes). A file of several series (pages written
  one by one) is read as all its pages; a hyperstack (channels or time points besides z) is not
  3-D and is refused.
* A TIFF-slice folder is the sorted list of ``*.tif``/``*.tiff`` files in it, in natural order
  (``slice_2`` before ``slice_10``); every slice must be one 2-D grey page of the first slice's
  shape and dtype; the names must differ only in their last number, and the numbers must run
  without gaps or repeats (a missing slice would shift every plane after it).
* Not 3-D is refused, including a trailing axis of length 1 and colour channels: the message
  says which; the fix (``volume[..., 0]``) is the user's choice, not a silent squeeze.
* Every axis needs at least :data:`MIN_SIDE` voxels: the structure-tensor orientation
  (spec 03 §4.6) differentiates the volume along each axis with ``np.gradient``, which needs
  two samples; a single plane fails there.
* Grey values are any integer type (8 to 64 bit) or float32/float64; float16 and long double
  are refused because S1's 3×3×3 median (``scipy.ndimage``) does not support them; bool,
  complex, object, string, datetime and structured types are not grey values. Labels
  (``content = "labels"``) are integers 0 matrix, 1 fibre, 2 void (spec 03 §2).
* Value rules (:func:`scan_volume`): a float volume must be finite everywhere; a grey volume
  must not be constant, nor any ROI of it (S3 segments each ROI alone): a constant scan is a
  failed export, with nothing to segment, even where S3's ``min_error`` would call it all
  matrix. For the classifiers that always make three classes (k-means, multi-Otsu) each ROI
  needs three distinct values and, with ``bins``, three occupied bins of S3's histogram, as
  they do. A label volume may hold any mix of 0, 1, 2, one phase alone included (an
  all-matrix ROI is a valid, empty result).
* Voxels are isotropic (the dissertation's case); ``spacing`` is one positive length in m.
"""

import contextlib
import dataclasses
import logging
import math
import os
import re
import stat
from pathlib import Path

import numpy as np

from fenicsvoid.microct.parameters import THRESHOLD_METHODS

__all__ = ["CHUNK_BYTES", "FORMATS", "GREY_DTYPES", "LABEL_VALUES", "MIN_SIDE", "PHYSICAL",
           "STORED_SLAB_BYTES", "THREE_CLASS_METHODS", "VolumeInfo", "VolumeStats", "check_rois",
           "check_spacing", "from_xyz", "index_to_physical", "parse_axes", "probe_volume",
           "read_npy", "read_raw", "read_tiff", "read_volume", "rotation", "scan_volume", "to_xyz",
           "write_volume_xdmf"]

PHYSICAL = ("x", "y", "z")
"""The physical frame of spec 03 §2: z print direction, y normal to the bed, x bead width."""

_AXES_RE = re.compile(r"^(-?[xyz])(-?[xyz])(-?[xyz])$")


def check_spacing(spacing):
    """Validate a voxel size.

    Args:
        spacing: voxel side, m (one number: voxels are isotropic).

    Returns:
        The spacing as a float.

    Raises:
        ValueError: not a positive finite number, or three different numbers.
    """
    if isinstance(spacing, list | tuple | np.ndarray):
        values = np.asarray(spacing, dtype=float).ravel()
        if values.size != 3 or not np.allclose(values, values[0], rtol=1e-12):
            raise ValueError(f"spacing: expected one voxel size in m (isotropic voxels), found "
                             f"{list(values)}; resample anisotropic volumes first")
        spacing = values[0]
    if isinstance(spacing, bool) or not isinstance(spacing, int | float | np.number):
        raise ValueError(f"spacing: expected a voxel size in m, found {spacing!r}")
    spacing = float(spacing)
    if not (math.isfinite(spacing) and spacing > 0):
        raise ValueError(f"spacing: expected a positive finite voxel size in m, found {spacing}")
    return spacing


def parse_axes(axes):
    """Parse an axis mapping into a permutation and signs.

    Args:
        axes: three letters x, y, z in array-axis order, each optionally preceded by ``-``
            (e.g. ``"zyx"``), or a sequence of three such strings.

    Returns:
        ``(axis_of, sign)``: ``axis_of[k]`` is the array axis holding physical axis k
        (x, y, z), ``sign[k]`` ±1 its direction.

    Raises:
        ValueError: not a permutation of x, y, z.
    """
    text = "".join(axes) if isinstance(axes, list | tuple) else axes
    match = _AXES_RE.match(text) if isinstance(text, str) else None
    if match is None or sorted(g[-1] for g in match.groups()) != list(PHYSICAL):
        raise ValueError(f"axes: expected a permutation of x, y, z such as 'zyx' (a '-' "
                         f"before a letter flips it), found {axes!r}")
    groups = match.groups()
    axis_of = tuple(next(i for i, g in enumerate(groups) if g[-1] == name) for name in PHYSICAL)
    sign = tuple(-1 if groups[i].startswith("-") else 1 for i in axis_of)
    return axis_of, sign


def rotation(axes):
    """The matrix R with ``v_phys = R @ v_index`` for the mapping ``axes``.

    Args:
        axes: see :func:`parse_axes`.

    Returns:
        (3, 3) signed permutation matrix.
    """
    axis_of, sign = parse_axes(axes)
    R = np.zeros((3, 3))
    for k in range(3):
        R[k, axis_of[k]] = sign[k]
    return R


def index_to_physical(values, axes, *, order=1):
    """Express index-frame vectors (order 1) or tensors (order 2 or 4) in the (x, y, z) frame.

    Args:
        values: array (..., 3), (..., 3, 3) or (..., 3, 3, 3, 3) in the array-index frame
            (p, m, n).
        axes: see :func:`parse_axes`.
        order: tensor order, 1, 2 or 4.

    Returns:
        The same array in the physical frame.
    """
    from fenicsvoid.kinematics import rotate

    return rotate(rotation(axes), values, order=order)


def to_xyz(volume, axes):
    """Reorder a (P, M, N) volume into axis order x, y, z (the ``rve`` hand-over order).

    Args:
        volume: array (P, M, N) with the physical axes ``axes``.
        axes: see :func:`parse_axes`.

    Returns:
        A view ``out[ix, iy, iz]`` (index increasing along +x, +y, +z).
    """
    axis_of, sign = parse_axes(axes)
    out = np.transpose(volume, axis_of)
    flips = tuple(k for k in range(3) if sign[k] < 0)
    return np.flip(out, flips) if flips else out


def from_xyz(volume_xyz, axes):
    """Inverse of :func:`to_xyz`: an x, y, z-ordered volume back to (P, M, N) with ``axes``."""
    axis_of, sign = parse_axes(axes)
    flips = tuple(k for k in range(3) if sign[k] < 0)
    vol = np.flip(volume_xyz, flips) if flips else volume_xyz
    return np.transpose(vol, np.argsort(axis_of))


# ----------------------------------------------------------------------------- probe

MIN_SIDE = 2
"""Fewest voxels along every array axis (and of an ROI side) that S1–S10 accept: the
structure-tensor orientation (spec 03 §4.6) takes ``np.gradient`` along each axis."""

GREY_DTYPES = ("int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64",
               "float32", "float64")
"""Voxel types a grey volume may have (any byte order); labels take the integer ones."""

LABEL_VALUES = (0, 1, 2)
"""The values of a label volume: 0 matrix, 1 fibre, 2 void (spec 03 §2)."""

CHUNK_BYTES = 2 << 20
"""Default slab size of :func:`scan_volume`, bytes: small enough to stay in cache between the
passes over a slab (minimum, then maximum), measured fastest among 0.25–64 MiB."""

STORED_SLAB_BYTES = 256 << 20
"""The largest slab of whole planes read from a chunked HDF5/zarr array to decode each of its
chunks once (a slab as deep as a chunk); beyond it, thinner slabs decode a chunk again each."""

FORMATS = {"npy": "a .npy file", "raw": "a raw file", "tiff": "a multi-page TIFF",
           "tiff_slices": "a folder of TIFF slices", "hdf5": "an HDF5 file",
           "zarr": "a zarr store"}
"""The volume formats of :func:`probe_volume`, by :attr:`VolumeInfo.format`."""

THREE_CLASS_METHODS = ("kmeans", "multiotsu")
"""S3 classifiers that make three classes whatever the histogram, and so refuse one with
fewer than three occupied bins (``segment.kmeans_centres``, ``threshold_multiotsu``)."""

_ROMAN = ("I", "II", "III", "IV", "V", "VI", "VII", "VIII", "IX", "X")


def _fail(key, expected, found):
    """The library's input error, "key: expected X, found Y" (the case layer adds the file)."""
    return ValueError(f"{key}: expected {expected}, found {found}")


@dataclasses.dataclass(frozen=True)
class VolumeInfo:
    """What :func:`probe_volume` learns from a volume's headers (no voxel is read).

    Attributes:
        path: the file or folder.
        format: one of :data:`FORMATS`.
        shape: (P, M, N), the array the readers return (planes, rows, columns); ``axes`` does
            not reorder the data, it names the physical axis of each array axis (see
            :attr:`shape_xyz`). ROI corners index this shape.
        dtype: voxel type as stored, byte order included (what the readers return).
        nbytes: bytes of voxel data, prod(shape)·itemsize.
        axes: the axis mapping (see :func:`parse_axes`).
        content: ``"grey"`` or ``"labels"``.
        offset: byte offset of the voxel data when they are one contiguous block of the file
            (``.npy``, raw, an uncompressed contiguous TIFF), else None.
        order: ``"C"``, or ``"F"`` for a Fortran-ordered ``.npy`` (the order of that block).
        files: the slice files in plane order (``tiff_slices``), else ().
        dataset: the volume's array inside the file (``hdf5``: the dataset path; ``zarr``: the
            array's path in the group, ``""`` for an array at the top), else ``""``.
        chunks: the storage chunks (P, M, N) of a chunked HDF5 dataset or a zarr array, else ().
    """

    path: str
    format: str
    shape: tuple
    dtype: np.dtype
    nbytes: int
    axes: str = "zyx"
    content: str = "grey"
    offset: int | None = None
    order: str = "C"
    files: tuple = ()
    dataset: str = ""
    chunks: tuple = ()

    @property
    def shape_xyz(self):
        """Voxels along the physical axes x, y, z."""
        axis_of, _ = parse_axes(self.axes)
        return tuple(self.shape[a] for a in axis_of)


def probe_volume(path, *, shape=None, dtype=None, byte_order="little", offset=0, axes="zyx",
                 content="grey", dataset=""):
    """Describe a volume file from its headers alone and refuse anything S0–S10 would refuse.

    The keys are those of the ``[volume]`` table. The format follows the name (see the module
    notes): ``.npy`` (its header, read with :func:`numpy.lib.format.read_magic` and
    ``read_array_header_*``), ``.tif``/``.tiff`` (every page directory, through
    ``tifffile.TiffFile``, no pixel decoded), ``.h5``/``.hdf5`` (h5py's dataset metadata), a
    zarr store (its array metadata), another folder (every slice's directory) or raw binary
    (the file size). The cost is a few kB of reads per file or TIFF page, whatever the
    volume's size: well under a millisecond for ``.npy`` and raw, about 0.3 ms per TIFF page or
    slice file (0.2–0.7 s for 1000 of them).

    Args:
        path: file or folder (a ``str`` ending in ``/`` must be a folder).
        shape: (P, M, N) for a raw file; for the other formats, if given, the shape the file
            must have.
        dtype: numpy dtype name for a raw file (``""`` = not given); for the other formats, if
            given, the dtype the file must have (byte order aside).
        byte_order: ``"little"`` or ``"big"``, raw files only.
        offset: header bytes before the data, raw files only (0 for the other formats).
        axes: array-axes mapping (see :func:`parse_axes`).
        content: ``"grey"`` (grey values to segment) or ``"labels"`` (0, 1, 2).
        dataset: the volume's array in an HDF5 file or a zarr group (``""`` = the one 3-D
            array there); ``""`` for the other formats.

    Returns:
        :class:`VolumeInfo`.

    Raises:
        ValueError: "key: expected X, found Y" for a missing, unreadable, special, empty or
            corrupt file, a folder where a file is expected or the reverse, a truncated file,
            not 3-D, fewer than :data:`MIN_SIDE` voxels along an axis, a voxel type that is not
            grey values (or integer labels), a raw size that does not match, a stated shape or
            dtype the header contradicts, a bad ``axes`` or ``content``, a ``dataset`` the file
            does not hold (or any for a format without named arrays), an HDF5 filter this
            installation lacks.
    """
    return _probe(path, None, shape=shape, dtype=dtype, byte_order=byte_order, offset=offset,
                  axes=axes, content=content, dataset=dataset)


def _probe(path, kind, *, shape=None, dtype=None, byte_order="little", offset=0, axes="zyx",
           content="grey", dataset=""):
    """:func:`probe_volume` with the format forced (``kind``) or taken from the name (None)."""
    parse_axes(axes)
    if content not in ("grey", "labels"):
        raise _fail("content", "'grey' or 'labels'", repr(content))
    if not isinstance(dataset, str):
        raise _fail("dataset", "the name of an array in the file (a str, '' = none)",
                    repr(dataset))
    if isinstance(offset, bool) or not isinstance(offset, int | np.integer) or offset < 0:
        raise _fail("offset", "a non-negative byte count", repr(offset))
    offset = int(offset)
    stated_shape = None if shape is None else _stated_shape(shape)
    stated_dtype = None if dtype is None or (isinstance(dtype, str) and not dtype) \
        else _stated_dtype(dtype)
    text = os.fspath(path)
    path = Path(path)
    kind = _format_of(path, text, kind)
    if dataset and kind not in ("hdf5", "zarr"):
        raise _fail("dataset", f"'' for {FORMATS[kind]} (only HDF5 files and zarr groups hold "
                    "named arrays)", repr(dataset))
    if kind == "raw":
        if stated_shape is None or stated_dtype is None:
            raise _fail("shape", "shape = [P, M, N] and dtype, since a raw volume needs shape "
                        "and dtype (its name is not .npy or .tif/.tiff, nor a folder)",
                        f"shape = {shape}, dtype = {dtype!r} for {path.name}")
        return _probe_raw(path, stated_shape, stated_dtype, byte_order, offset, axes, content)
    if offset != 0:
        raise _fail("offset", f"0 for {FORMATS[kind]} (its header locates the data; offset is "
                    "for raw files)", offset)
    name, chunks = "", ()
    if kind == "npy":
        vol_shape, dt, data_offset, order, size = _npy_header(path)
        files = ()
    elif kind == "tiff":
        n_pages, page_shape, dt, data_offset = _tiff_header(path, path.name)
        vol_shape, order, files, size = (n_pages, *page_shape), "C", (), None
    elif kind in ("hdf5", "zarr"):
        header = _hdf5_header if kind == "hdf5" else _zarr_header
        vol_shape, dt, name, chunks = header(path, dataset)
        data_offset, order, files, size = None, "C", (), None
    else:
        vol_shape, dt, files = _slices_header(path)
        data_offset, order, size = None, "C", None
    source = str(path) if not name else f"dataset '{name}' of {path}"
    _check_ndim(vol_shape, source)
    if stated_shape is not None and stated_shape != tuple(vol_shape):
        raise _fail("shape", f"{stated_shape}", f"{source} has shape {tuple(vol_shape)}, but the "
                    f"case gives shape = {list(stated_shape)}")
    if stated_dtype is not None and stated_dtype.newbyteorder("=") != dt.newbyteorder("="):
        raise _fail("dtype", f"{stated_dtype.name} (as stated)", f"{source} holds {dt.name}")
    _check_voxel_type(dt, content, source)
    _check_sides(vol_shape, source)
    nbytes = math.prod(vol_shape) * dt.itemsize
    if kind == "npy" and size < data_offset + nbytes:
        raise _fail("path", f"{data_offset + nbytes} bytes (a {data_offset} B header and "
                    f"{nbytes} B of {dt.name} for shape {tuple(vol_shape)})",
                    f"{source} holds {size} bytes: the file is truncated")
    return VolumeInfo(str(path), kind, tuple(int(s) for s in vol_shape), dt, nbytes, axes,
                      content, data_offset, order, tuple(str(f) for f in files), name,
                      tuple(int(c) for c in chunks))


def _stated_shape(shape):
    try:
        values = tuple(shape)
    except TypeError:
        values = ()
    if len(values) != 3 or not all(
            not isinstance(s, bool) and isinstance(s, int | float | np.number)
            and math.isfinite(s) and s == int(s) and s >= 1 for s in values):
        raise _fail("shape", "three positive integers (P, M, N)", f"{shape}")
    return tuple(int(s) for s in values)


def _stated_dtype(dtype):
    try:
        return np.dtype(dtype)
    except (TypeError, ValueError):
        raise _fail("dtype", "a numpy dtype name such as 'uint16'", repr(dtype)) from None


def _format_of(path, text, kind):
    """The format of ``path`` (see the module notes), after it is found to exist and be usable."""
    if not path.exists():
        found = (f"{path} is a broken symbolic link" if path.is_symlink()
                 else f"{path} does not exist")
        raise _fail("path", "an existing volume file or folder", found)
    if path.is_dir():
        if kind in ("npy", "raw", "tiff", "hdf5") or (kind is None
                                                       and path.suffix.lower() == ".npy"):
            raise _fail("path", FORMATS[kind or "npy"], f"{path} is a folder")
        if kind is None and _is_zarr(path):
            return "zarr"
        return kind or "tiff_slices"
    if kind in ("tiff_slices", "zarr") or text.endswith(("/", os.sep)):
        raise _fail("path", FORMATS[kind or "tiff_slices"], f"{path} is a file")
    mode = path.stat().st_mode
    if not stat.S_ISREG(mode):
        what = ("a named pipe" if stat.S_ISFIFO(mode) else "a socket" if stat.S_ISSOCK(mode)
                else "a device" if stat.S_ISCHR(mode) or stat.S_ISBLK(mode) else "not a file")
        raise _fail("path", "a regular file or a folder", f"{path} is {what}")
    if path.stat().st_size == 0:
        raise _fail("path", "a volume file", f"{path} is empty (0 bytes)")
    if kind is not None:
        return kind
    suffix = path.suffix.lower()
    return {".npy": "npy", ".tif": "tiff", ".tiff": "tiff", ".h5": "hdf5",
            ".hdf5": "hdf5"}.get(suffix, "raw")


def _is_zarr(folder):
    """A zarr store: named ``*.zarr`` or holding zarr 2 or 3 metadata at its top."""
    return folder.suffix.lower() == ".zarr" or any(
        (folder / name).is_file() for name in (".zarray", ".zgroup", "zarr.json"))


def _open(path, buffering=-1):
    try:
        return open(path, "rb", buffering=buffering)
    except OSError as err:
        raise _fail("path", "a readable file", f"{path} ({err.strerror or err})") from None


def _check_ndim(shape, source):
    shape = tuple(shape)
    if len(shape) == 3:
        return
    hint = ""
    if len(shape) == 2:
        hint = " (one 2-D image)"
    elif len(shape) == 4 and shape[-1] == 1:
        hint = " (a trailing axis of length 1: save volume[..., 0])"
    elif len(shape) == 4 and shape[-1] in (3, 4):
        hint = " (colour channels? save one grey channel)"
    raise _fail("shape", "a 3-D volume", f"shape {shape}{hint} in {source}")


def _check_sides(shape, source):
    if min(shape) < MIN_SIDE:
        what = "an empty volume" if min(shape) == 0 else "a single plane or line of voxels"
        raise _fail("shape", f"at least {MIN_SIDE} voxels along every axis (P, M, N)",
                    f"shape {tuple(shape)} ({what}) in {source}")


def _describe_dtype(dt):
    if dt.hasobject:
        return "object (Python objects; volume files are never unpickled)"
    if dt.names is not None:
        return f"the structured dtype {dt}"
    if dt.subdtype is not None:
        return f"the sub-array dtype {dt}"
    if dt.kind == "b":
        return "bool (a mask, not grey values)"
    if dt.kind == "c":
        return f"{dt.name} (complex)"
    if dt.kind == "f":
        return f"{dt.name} (S1's median filter does not support it: convert to float32)"
    return dt.name


def _check_voxel_type(dt, content, source):
    if content == "labels":
        if dt.kind not in "iu":
            raise _fail("dtype", "integer labels 0 (matrix), 1 (fibre), 2 (void) for content = "
                        "'labels'", f"{_describe_dtype(dt) if dt.kind != 'f' else dt.name} "
                        f"in {source}")
    elif dt.newbyteorder("=").name not in GREY_DTYPES or dt.names is not None:
        raise _fail("dtype", f"integer or floating grey values ({', '.join(GREY_DTYPES)})",
                    f"{_describe_dtype(dt)} in {source}")


def _probe_raw(path, shape, dt, byte_order, offset, axes, content):
    if byte_order not in ("little", "big"):
        raise _fail("byte_order", "'little' or 'big'", repr(byte_order))
    dt = dt.newbyteorder("<" if byte_order == "little" else ">")
    source = str(path)
    _check_voxel_type(dt, content, source)
    _check_sides(shape, source)
    nbytes = math.prod(shape) * dt.itemsize
    size = path.stat().st_size
    expected = offset + nbytes
    if size != expected:
        key = "offset" if offset and size == nbytes else "shape"
        diff = size - expected
        raise _fail(key, "a raw file of offset + P·M·N·itemsize bytes",
                    f"{source} holds {size} bytes, but shape {shape} of {dt.name} "
                    f"({dt.itemsize} B) after an offset of {offset} B needs {expected} bytes "
                    f"({abs(diff)} {'too many' if diff > 0 else 'missing'})")
    _open(path).close()
    return VolumeInfo(source, "raw", shape, dt, nbytes, axes, content, offset, "C", ())


def _npy_header(path):
    """(shape, dtype, data offset, order, file size) from a ``.npy`` header."""
    fmt = np.lib.format
    with _open(path) as fh:
        try:
            version = fmt.read_magic(fh)
            if version == (1, 0):
                shape, fortran, dt = fmt.read_array_header_1_0(fh)
            elif version == (2, 0):
                shape, fortran, dt = fmt.read_array_header_2_0(fh)
            else:  # 3.0 (utf-8 field names) has no public reader; others are refused there
                shape, fortran, dt = fmt._read_array_header(fh, version)
        except (ValueError, OSError, TypeError, SyntaxError) as err:
            raise _fail("path", "a .npy file with a valid header",
                        f"{path}: {err}") from None
        return tuple(shape), dt, fh.tell(), "F" if fortran else "C", os.fstat(fh.fileno()).st_size


def _select_array(source, dataset, found):
    """The name of the volume among ``found`` (name → shape) of an HDF5 file or zarr group."""
    listing = ", ".join(f"'{n}' {tuple(int(d) for d in shp)}" for n, shp in found.items())
    listing = f"the arrays {listing}" if found else "no array"
    if dataset:
        name = dataset.strip("/")
        if name not in found:
            raise _fail("dataset", f"the name of an array in {source}",
                        f"{dataset!r}, but it holds {listing}")
        return name
    volumes = [n for n, shp in found.items() if len(shp) == 3]
    if len(volumes) == 1:
        return volumes[0]
    if not volumes and len(found) == 1:
        return next(iter(found))        # the only array: the shape rules say what is wrong
    raise _fail("dataset", f"the name of the volume's array (dataset = '' takes the one 3-D "
                f"array, and {source} does not hold exactly one)", f"{listing}")


def _hdf5_header(path, dataset):
    """(shape, dtype, dataset name, storage chunks) of an HDF5 volume; no voxel is read."""
    import h5py

    _open(path).close()
    try:
        fh = h5py.File(path, "r")
    except OSError as err:
        raise _fail("path", "a readable HDF5 file", f"{path} is not a readable HDF5 file "
                    f"({err})") from None
    with fh:
        found = {}

        def visit(name, node):
            if isinstance(node, h5py.Dataset):
                found[name] = node.shape

        fh.visititems(visit)
        name = _select_array(path, dataset, found)
        data = fh[name]
        plist = data.id.get_create_plist()
        for k in range(plist.get_nfilters()):
            code, _, _, label = plist.get_filter(k)
            if not h5py.h5z.filter_avail(code):
                label = label.decode(errors="replace") if isinstance(label, bytes) else label
                raise _fail("path", "an HDF5 filter this installation decodes",
                            f"filter {code} ({label}) of dataset '{name}' in {path}")
        return tuple(data.shape), data.dtype, name, tuple(data.chunks or ())


def _zarr_arrays(group, prefix=""):
    """Name → array of every array in a zarr group and its subgroups (zarr 2 and 3)."""
    out = {prefix + name: array for name, array in group.arrays()}
    for name, sub in group.groups():
        out.update(_zarr_arrays(sub, f"{prefix}{name}/"))
    return out


def _zarr_header(path, dataset):
    """(shape, dtype, array path, storage chunks) of a zarr volume; only metadata is read."""
    import zarr

    try:
        node = zarr.open(str(path), mode="r")
    except Exception as err:  # zarr 2 and 3 raise several types for a missing or bad store
        raise _fail("path", "a readable zarr array or group", f"{path} ({type(err).__name__}: "
                    f"{err})") from None
    if isinstance(node, zarr.Array):
        if dataset:
            raise _fail("dataset", f"'' for {path}, a zarr array (only a group holds named "
                        "arrays)", repr(dataset))
        name = ""
    else:
        found = _zarr_arrays(node)
        name = _select_array(path, dataset, {n: a.shape for n, a in found.items()})
        node = found[name]
    return tuple(node.shape), np.dtype(node.dtype), name, tuple(node.chunks)


@contextlib.contextmanager
def _tiff_log():
    """Collect tifffile's logged warnings (it logs, not raises, a broken page chain)."""
    records = []
    handler = logging.Handler(logging.WARNING)
    handler.emit = records.append
    logger = logging.getLogger("tifffile")
    logger.addHandler(handler)
    try:
        yield records
    finally:
        logger.removeHandler(handler)


def _tiff_header(path, name):
    """(pages, page shape, stored dtype, contiguous data offset or None) of a TIFF file.

    Every page directory is read and checked (see the module notes); no pixel is decoded.
    """
    import tifffile

    with _open(path) as fh, _tiff_log() as log:
        size = os.fstat(fh.fileno()).st_size
        try:
            with tifffile.TiffFile(fh) as tif:
                tif.pages.cache = True      # parse each directory once (pages, then series)
                tif.pages.useframes = False
                pages = list(tif.pages)
                layouts = _tiff_layouts(tif, pages, tifffile)
                byteorder = tif.byteorder
        except Exception as err:  # tifffile raises several types for a corrupt file
            raise _fail("path", "a readable TIFF", f"{path} is not a readable TIFF "
                        f"({type(err).__name__}: {err})") from None
        broken = [r.getMessage() for r in log if r.getMessage().startswith("<tifffile.TiffPages")]
    if broken:
        raise _fail("path", "a readable TIFF", f"{path} is not a readable TIFF (its page chain "
                    f"is broken: {broken[0]}; truncated or corrupt)")
    if not pages:
        raise _fail("path", "a TIFF with at least one page", f"no page in {path}")
    first = pages[0]
    for k, page in enumerate(pages):
        where = f"page {k} of {name}" if len(pages) > 1 else name
        _check_page(page, where, size, tifffile)
        if page.shape != first.shape:
            raise _fail("shape", f"every page of shape {first.shape} like page 0 (one plane per "
                        "page)", f"page {k} of shape {page.shape} in {path}")
        if page.dtype != first.dtype:
            raise _fail("dtype", f"every page of dtype {first.dtype} like page 0",
                        f"page {k} of dtype {page.dtype} in {path}")
    for shape, axes in layouts:
        if len(shape) > 3:
            raise _fail("shape", "a 3-D volume", f"shape {shape} (axes {axes}: a hyperstack; "
                        f"save one channel and time point) in {path}")
    dt = first.dtype
    if dt.itemsize > 1:
        dt = dt.newbyteorder(byteorder)
    plane = math.prod(first.shape) * dt.itemsize
    start = first.dataoffsets[0]
    contiguous = all(bool(getattr(p, "is_final", False)) and p.dataoffsets[0] == start + k * plane
                     for k, p in enumerate(pages))
    return len(pages), tuple(first.shape), dt, (int(start) if contiguous else None)


def _tiff_layouts(tif, pages, tifffile):
    """(shape, axes) of each image series of a TIFF, length-1 axes dropped.

    A file tifffile wrote page by page holds each series' shape in the JSON description of
    its first page, read here directly: building ``TiffFile.series`` for it costs time
    quadratic in the number of pages (2 s for 1000).
    """
    parse = getattr(tifffile, "shaped_description_metadata", None)
    if tif.is_shaped and parse is not None:
        out = []
        for page in pages:
            description = getattr(page, "shaped_description", None)
            if description is not None:
                shape = parse(description).get("shape", ())
                out.append((tuple(int(n) for n in shape if int(n) != 1), "?"))
        return out
    return [(tuple(s.shape), s.axes) for s in tif.series]   # tifffile squeezes them


def _check_page(page, where, size, tifffile):
    if page.samplesperpixel != 1:
        kind = getattr(page.photometric, "name", page.photometric)
        raise _fail("dtype", "one grey sample per pixel", f"{page.samplesperpixel} samples per "
                    f"pixel ({kind}) in {where}")
    if page.imagedepth != 1 or len(page.shape) != 2:
        raise _fail("shape", "2-D TIFF pages (one plane each)", f"page shape {page.shape} in "
                    f"{where}")
    if page.dtype is None:
        raise _fail("dtype", "a numeric TIFF sample format", f"{page.bitspersample} bits per "
                    f"sample, sample format {page.sampleformat} in {where}")
    for table, value in ((tifffile.TIFF.DECOMPRESSORS, page.compression),
                         (tifffile.TIFF.UNPREDICTORS, page.predictor)):
        try:
            table[value]
        except KeyError as err:
            raise _fail("path", "a TIFF compression this installation decodes",
                        f"{getattr(value, 'name', value)} in {where} ({err.args[0]})") from None
    ends = [int(o) + int(c) for o, c in zip(page.dataoffsets, page.databytecounts, strict=True)]
    if not ends:
        raise _fail("path", "TIFF pages with image data", f"no data offsets in {where}")
    if max(ends) > size:
        raise _fail("path", f"the image data of {where} inside the file",
                    f"data up to byte {max(ends)} in a file of {size} bytes (truncated)")


_SLICE_NAME = re.compile(r"^(.*?)(\d+)(\D*)$")


def _slices_header(folder):
    """(shape, dtype, files) of a TIFF-slice folder; every slice's directory is checked."""
    try:
        entries = [p for p in folder.iterdir() if p.suffix.lower() in (".tif", ".tiff")]
    except OSError as err:
        raise _fail("path", "a readable folder", f"{folder} ({err.strerror or err})") from None
    files = sorted(entries, key=_natural_key)
    if not files:
        raise _fail("path", "a folder of .tif/.tiff slices", f"no .tif/.tiff file in {folder}")
    page_shape, dt = None, None
    for f in files:
        if not f.is_file():
            raise _fail("path", "slice files", f"{f.name} in {folder} is not a file")
        pages, shape, sdt, _ = _tiff_header(f, f.name)
        if pages != 1:
            raise _fail("shape", "one 2-D image per slice file", f"{pages} pages in {f.name} "
                        f"in {folder}")
        if page_shape is None:
            page_shape, dt = shape, sdt
        elif shape != page_shape or sdt != dt:
            raise _fail("shape" if shape != page_shape else "dtype",
                        f"every slice of shape {page_shape} and dtype {dt.name} like "
                        f"{files[0].name}", f"slice {f.name} has shape {shape} and dtype "
                        f"{sdt.name}")
    _check_numbering(files, folder)
    return (len(files), *page_shape), dt, files


def _check_numbering(files, folder):
    """Slice names alike but for their last number, which runs without gaps or repeats."""
    parts = []
    for f in files:
        match = _SLICE_NAME.match(f.name)
        if match is None:
            raise _fail("path", "slice files numbered in plane order (e.g. slice_0001.tif)",
                        f"{f.name} without a number in {folder}")
        parts.append((match.group(1), match.group(3), int(match.group(2))))
    names = [p[:2] for p in parts]
    template = max(names, key=names.count)      # the name most slices share
    for f, name in zip(files, names, strict=True):
        if name != template:
            raise _fail("path", f"slice files named alike, {template[0]}<number>{template[1]}",
                        f"the odd file {f.name} in {folder}")
    numbers = [p[2] for p in parts]
    for k in range(1, len(numbers)):
        if numbers[k] == numbers[k - 1]:
            raise _fail("path", "one slice file per number", f"{files[k - 1].name} and "
                        f"{files[k].name} in {folder}")
        if numbers[k] != numbers[k - 1] + 1:
            missing = list(range(numbers[k - 1] + 1, numbers[k]))
            shown = ", ".join(str(n) for n in missing[:5]) + (", ..." if len(missing) > 5 else "")
            raise _fail("path", f"consecutive slice numbers {numbers[0]}..{numbers[-1]} (planes "
                        "are stacked in name order)", f"{len(missing)} missing between "
                        f"{files[k - 1].name} and {files[k].name} (number {shown}) in {folder}")


# ----------------------------------------------------------------------------- ROIs


def check_rois(shape, roi_size=0, roi_corners=()):
    """Place the ROIs of S2 in a volume of ``shape`` (the ``[volume]`` ROI keys).

    ``roi_size = 0`` is the whole volume, one ROI named I; otherwise one cube of side
    ``roi_size`` per corner (array indices), named I, II, III, ..., and without corners one cube
    at [0, 0, 0] (as the scene does).

    Args:
        shape: (P, M, N), e.g. :attr:`VolumeInfo.shape`.
        roi_size: cube side, voxels (0 = whole volume).
        roi_corners: sequence of (p, m, n) lower corners.

    Returns:
        tuple of ``(name, slices)``, ``slices`` three ``slice`` objects into the volume.

    Raises:
        ValueError: "key: expected X, found Y" for a negative or non-integer side, a side below
            :data:`MIN_SIDE`, corners without a side, a corner that is not three non-negative
            integers, or a cube that leaves the volume (corner + roi_size > shape on an axis).
    """
    shape = tuple(int(s) for s in shape)

    def integer(v):
        return (not isinstance(v, bool) and isinstance(v, int | float | np.number)
                and math.isfinite(v) and v == int(v))

    if not integer(roi_size) or roi_size < 0:
        raise _fail("roi_size", "a non-negative integer side in voxels (0 = the whole volume)",
                    repr(roi_size))
    roi_size = int(roi_size)
    corners = [tuple(c) if isinstance(c, list | tuple | np.ndarray) else (c,)
               for c in roi_corners]
    if roi_size == 0:
        if corners:
            raise _fail("roi_corners", "no corners with roi_size = 0 (the whole volume is the "
                        "ROI)", f"{len(corners)} corners")
        return (("I", tuple(slice(0, s) for s in shape)),)
    if roi_size < MIN_SIDE:
        raise _fail("roi_size", f"a side of at least {MIN_SIDE} voxels (or 0)", roi_size)
    out = []
    for k, corner in enumerate(corners or [(0, 0, 0)]):
        if len(corner) != 3 or not all(integer(c) and c >= 0 for c in corner):
            raise _fail("roi_corners", "non-negative integer indices [p, m, n]", list(corner))
        corner = tuple(int(c) for c in corner)
        for axis in range(3):
            if corner[axis] + roi_size > shape[axis]:
                raise _fail("roi_corners" if corners else "roi_size",
                            f"cubes inside the volume of shape {shape} (corner + roi_size ≤ "
                            "shape on every axis)", f"the cube of side {roi_size} at "
                            f"{list(corner)} ends at {corner[axis] + roi_size} > {shape[axis]} "
                            f"along axis {axis} ({'PMN'[axis]})")
        name = _ROMAN[k] if k < len(_ROMAN) else str(k + 1)
        out.append((name, tuple(slice(c, c + roi_size) for c in corner)))
    return tuple(out)


# ----------------------------------------------------------------------------- scan


@dataclasses.dataclass(frozen=True)
class VolumeStats:
    """What :func:`scan_volume` found in a volume that passed.

    Attributes:
        info: the :class:`VolumeInfo` of the probe.
        minimum, maximum: the extreme voxel values (grey units, or labels).
        rois: ``(name, minimum, maximum)`` of each ROI that S3 segments (grey content; the
            whole volume is ROI I when ``roi_size = 0``); () for labels.
    """

    info: VolumeInfo
    minimum: float
    maximum: float
    rois: tuple = ()


def _read_exact(fh, view, source):
    done = 0
    while done < len(view):
        got = fh.readinto(view[done:])
        if not got:
            raise _fail("path", "the volume data the header announces", f"{source} ends early "
                        "(it changed since it was probed)")
        done += got


def _slabs(info, chunk_bytes):
    """Yield ``(axis, start, block)``: the voxels ``start:start + len`` along ``axis``.

    A contiguous block (npy, raw, contiguous TIFF) is read in slabs of whole planes, about
    ``chunk_bytes`` (one plane at least) into one reused buffer, along the slowest axis of its
    order (0 for C, 2 for F); a TIFF page by page, a folder slice by slice. Values are in
    native byte order. Each block is valid until the next one is yielded.
    """
    native = info.dtype.newbyteorder("=")
    if info.offset is not None:
        axis = 2 if info.order == "F" else 0
        count = info.shape[axis]
        plane = info.nbytes // count
        per = max(1, min(count, chunk_bytes // plane))
        buf = np.empty(per * plane, np.uint8)
        with _open(info.path, buffering=0) as fh:
            fh.seek(info.offset)
            for start in range(0, count, per):
                n = min(per, count - start)
                _read_exact(fh, memoryview(buf)[:n * plane], info.path)
                values = buf[:n * plane].view(info.dtype)
                if not info.dtype.isnative:
                    values = values.byteswap(inplace=True).view(native)
                block_shape = list(info.shape)
                block_shape[axis] = n
                yield axis, start, values.reshape(block_shape, order=info.order)
        return
    if info.format in ("hdf5", "zarr"):
        count = info.shape[0]
        plane = info.nbytes // count
        per = max(1, min(count, chunk_bytes // plane))
        with _stored_array(info) as data:
            depth = (getattr(data, "chunks", None) or (0,))[0]
            if depth and per < depth and depth * plane <= STORED_SLAB_BYTES:
                per = depth  # a slab thinner than a chunk decodes each chunk many times
            for start in range(0, count, per):
                yield 0, start, np.asarray(data[start:start + per], native)
        return
    import tifffile

    if info.format == "tiff":
        with _tiff_log(), tifffile.TiffFile(info.path) as tif:
            for k, page in enumerate(tif.pages):
                yield 0, k, np.asarray(page.asarray(), native)[None]
        return
    for k, name in enumerate(info.files):
        with _tiff_log(), tifffile.TiffFile(name) as tif:
            yield 0, k, np.asarray(tif.pages[0].asarray(), native)[None]


@contextlib.contextmanager
def _stored_array(info):
    """The probed HDF5 dataset or zarr array of ``info``, open for reading (nothing read yet)."""
    if info.format == "hdf5":
        import h5py

        with h5py.File(info.path, "r") as fh:
            yield fh[info.dataset]
        return
    import zarr

    node = zarr.open(info.path, mode="r")
    yield node[info.dataset] if info.dataset else node


class _Region:
    """Running extremes and a count of distinct values (up to three) of one ROI."""

    def __init__(self, name, slices):
        self.name, self.slices = name, slices
        self.lo = self.hi = None
        self.ends = set()      # distinct values seen, while no slab had an interior value
        self.three = False     # three distinct values or more seen

    def part(self, axis, start, block):
        """This region's part of a block, or None."""
        sl = list(self.slices)
        a = max(sl[axis].start, start)
        b = min(sl[axis].stop, start + block.shape[axis])
        if a >= b:
            return None
        sl[axis] = slice(a - start, b - start)
        return block[tuple(sl)]

    def update(self, values, lo, hi):
        self.lo = lo if self.lo is None else min(self.lo, lo)
        self.hi = hi if self.hi is None else max(self.hi, hi)
        if self.three:
            return
        # a slab with a value strictly between its extremes has three; otherwise its distinct
        # values are exactly its two extremes, and their union over the slabs is the region's
        if lo < hi and np.any((values > lo) & (values < hi)):
            self.three = True
        else:
            self.ends.update((lo.item(), hi.item()))
            self.three = len(self.ends) >= 3

    @property
    def levels(self):
        return 3 if self.three else len(self.ends)

    def describe(self, info, rois):
        if len(rois) == 1 and rois[0][1] == tuple(slice(0, s) for s in info.shape):
            return info.path
        corner = [s.start for s in self.slices]
        side = self.slices[0].stop - self.slices[0].start
        return f"ROI {self.name} (corner {corner}, side {side}) of {info.path}"


class _Offenders:
    """Voxels a rule refuses: how many, the first in file order, and how many share its value."""

    def __init__(self, order):
        self.order, self.count, self.nan, self.first, self.where, self.same = order, 0, 0, None, \
            None, 0

    def add(self, bad, block, axis, start):
        n = int(np.count_nonzero(bad))
        if not n:
            return
        self.count += n
        if block.dtype.kind == "f":
            self.nan += int(np.count_nonzero(np.isnan(block)))
        if self.first is None:
            flat = int(np.argmax(bad.ravel(order=self.order)))
            local = np.unravel_index(flat, bad.shape, order=self.order)
            self.first = block[local].item()
            where = [int(i) for i in local]
            where[axis] += start
            self.where = where
        if isinstance(self.first, float) and math.isnan(self.first):
            self.same += int(np.count_nonzero(np.isnan(block)))
        else:
            self.same += int(np.count_nonzero(block == self.first))


def scan_volume(path, *, shape=None, dtype=None, byte_order="little", offset=0, axes="zyx",
                content="grey", roi_size=0, roi_corners=(), method=None, bins=None,
                chunk_bytes=CHUNK_BYTES, dataset=""):
    """Refuse the voxel values S1–S10 cannot work with, streaming the volume once.

    After :func:`probe_volume` (same keys) and :func:`check_rois`, the voxels are read once,
    slab by slab (``chunk_bytes`` per slab, or one plane if larger; a TIFF page by page; an
    HDF5 or zarr array in slabs of whole planes as deep as its chunks where that slab is at most
    :data:`STORED_SLAB_BYTES`, so each storage chunk is decoded once: at 1000³ in 128³ zarr
    chunks, 2 MiB slabs decoded each chunk 64 times and the check took a minute), so the
    memory is a few slabs whatever the volume's size. Each slab costs a minimum and a
    maximum; the rest only where they signal something. Refused:

    * a float volume with NaN or ±inf anywhere;
    * ``content = "labels"`` with a value outside :data:`LABEL_VALUES`;
    * a constant grey volume, or constant ROI when ``roi_size > 0`` (S3 segments each ROI on
      its own): nothing to segment;
    * for ``method`` in :data:`THREE_CLASS_METHODS`: an ROI with fewer than three distinct
      values (two: a mask), and with ``bins`` (``[segmentation] bins``) one whose values fill
      fewer than three bins of S3's histogram (the equal bins between its minimum and maximum,
      or one per integer). This takes a second pass that stops at the first value in an inner
      bin (for a scanned volume, within its first slab).

    Whether S1 filtering would merge grey levels is not predicted (the rules apply to the
    volume as stored). So ``check`` costs one read of the volume. Measured on 512 MiB files
    (uint16 raw, float32 ``.npy``; 2-core AMD EPYC shared with other jobs, default slabs):
    2.3–3.0 GB/s from the page cache (numpy's own ``memmap.min()`` and ``.max()`` on the same
    file: 3.3 GB/s), 1.2–1.8 GB/s with the file evicted from it, 1.1 GB/s for big-endian data
    (byte swap); the histogram pass adds nothing measurable; traced memory peaks at 6 MiB. A
    compressed or page-by-page TIFF runs at about 0.3 GB/s (one tifffile decode per page).

    Args:
        path: file or folder, as :func:`probe_volume`.
        shape: as :func:`probe_volume`.
        dtype: as :func:`probe_volume`.
        byte_order: as :func:`probe_volume`.
        offset: as :func:`probe_volume`.
        axes: as :func:`probe_volume`.
        content: as :func:`probe_volume`; ``"labels"`` skips the grey-level rules.
        roi_size: as :func:`check_rois`.
        roi_corners: as :func:`check_rois`.
        method: S3's classifier (``[segmentation] method``), one of the parameters'
            ``THRESHOLD_METHODS``, or None (only the constant rule).
        bins: S3's histogram bins, or None to skip the histogram rule.
        chunk_bytes: slab size, bytes.
        dataset: as :func:`probe_volume`.

    Returns:
        :class:`VolumeStats`.

    Raises:
        ValueError: "key: expected X, found Y" for every problem of :func:`probe_volume` and
            :func:`check_rois`, and ``content: ...`` for a value rule above, naming the first
            offending voxel [p, m, n] in file order and how many voxels offend.
    """
    info = probe_volume(path, shape=shape, dtype=dtype, byte_order=byte_order, offset=offset,
                        axes=axes, content=content, dataset=dataset)
    rois = check_rois(info.shape, roi_size, roi_corners)
    if isinstance(chunk_bytes, bool) or not isinstance(chunk_bytes, int) or chunk_bytes < 1:
        raise ValueError(f"chunk_bytes: expected a positive byte count, found {chunk_bytes!r}")
    if bins is not None and (isinstance(bins, bool) or not isinstance(bins, int) or bins < 1):
        raise ValueError(f"bins: expected a positive number of histogram bins, found {bins!r}")
    if method is not None and method not in THRESHOLD_METHODS:
        raise ValueError(f"method: expected one of {', '.join(THRESHOLD_METHODS)}, found "
                         f"{method!r}")
    three = method in THREE_CLASS_METHODS
    labels = content == "labels"
    floating = info.dtype.kind == "f"
    regions = [] if labels else [_Region(name, sl) for name, sl in rois]
    whole = len(rois) == 1 and rois[0][1] == tuple(slice(0, s) for s in info.shape)
    bad = _Offenders(info.order)
    lo = hi = None
    for axis, start, block in _slabs(info, chunk_bytes):
        b_lo, b_hi = block.min(), block.max()
        if floating and not (math.isfinite(b_lo) and math.isfinite(b_hi)):
            bad.add(~np.isfinite(block), block, axis, start)
            continue    # refused at the end; the count goes on
        if labels and (b_lo < LABEL_VALUES[0] or b_hi > LABEL_VALUES[-1]):
            bad.add((block < LABEL_VALUES[0]) | (block > LABEL_VALUES[-1]), block, axis, start)
        lo = b_lo if lo is None else min(lo, b_lo)
        hi = b_hi if hi is None else max(hi, b_hi)
        for region in regions:
            if whole:
                region.update(block, b_lo, b_hi)
                continue
            part = region.part(axis, start, block)
            if part is not None:
                region.update(part, part.min(), part.max())
    if bad.count and floating:
        raise _fail("content", "finite grey values", f"{bad.nan} NaN and {bad.count - bad.nan} "
                    f"infinite voxels in {info.path}, the first at [p, m, n] = {bad.where} "
                    f"({bad.first})")
    if bad.count:
        raise _fail("content", "labels 0 (matrix), 1 (fibre), 2 (void) for content = 'labels'",
                    f"the value {bad.first} at [p, m, n] = {bad.where} (the first in file "
                    f"order; {bad.same} voxels hold it, {bad.count} in all are outside 0, 1, 2) "
                    f"in {info.path}")
    for region in regions:
        values = sorted(region.ends)
        if region.levels == 1:
            raise _fail("content", "grey values that vary (a constant volume has nothing to "
                        "segment)", f"the one value {values[0]} in every voxel of "
                        f"{region.describe(info, rois)}")
        if three and region.levels == 2:
            raise _fail("content", f"at least three grey values for method = '{method}' (it "
                        "makes three classes)", f"only the values {values[0]} and {values[1]} "
                        "(a mask? a segmented volume is content = 'labels' with 0, 1, 2) in "
                        f"{region.describe(info, rois)}")
    if three and bins is not None and regions:
        _check_bins(info, rois, regions, method, bins, chunk_bytes)
    return VolumeStats(info, lo.item(), hi.item(),
                       tuple((r.name, r.lo.item(), r.hi.item()) for r in regions))


def _check_bins(info, rois, regions, method, bins, chunk_bytes):
    """Three occupied bins of S3's histogram (segment.histogram) in every region."""
    pending = []
    for region in regions:
        lo, hi = float(region.lo), float(region.hi)
        if info.dtype.kind in "iu" and hi - lo + 1 <= bins:
            continue    # one bin per integer: occupied bins = distinct values ≥ 3
        edges = np.linspace(lo, hi, bins + 1)
        # bin 0 holds the minimum, the last bin the maximum; a third needs an inner value,
        # edges[1] ≤ v < edges[-2], compared in float64 as np.histogram does
        pending.append((region, np.array([edges[1]]), np.array([edges[-2]])))
    if bins >= 3 and pending:
        slabs = _slabs(info, chunk_bytes)
        try:
            for axis, start, block in slabs:
                for item in list(pending):
                    part = item[0].part(axis, start, block)
                    if part is not None and np.any((part >= item[1]) & (part < item[2])):
                        pending.remove(item)
                if not pending:
                    break
        finally:
            slabs.close()
    if pending:
        region = pending[0][0]
        raise _fail("content", f"at least three occupied bins of S3's {bins}-bin grey histogram "
                    f"for method = '{method}'",
                    f"values only in its first and last bins (range {region.lo.item()} to "
                    f"{region.hi.item()}) in {region.describe(info, rois)}")


# ----------------------------------------------------------------------------- readers


def _load(info, mmap):
    """The voxels of a probed volume: memory-mapped or read whole, never rescaled."""
    if info.format in ("hdf5", "zarr"):
        with _stored_array(info) as data:
            return np.asarray(data[...], info.dtype)
    if info.offset is not None:
        if mmap:
            return np.memmap(info.path, dtype=info.dtype, mode="r", offset=info.offset,
                             shape=info.shape, order=info.order)
        count = math.prod(info.shape)
        return np.fromfile(info.path, dtype=info.dtype, count=count,
                           offset=info.offset).reshape(info.shape, order=info.order)
    out = np.empty(info.shape, info.dtype)
    for _, k, plane in _slabs(info, CHUNK_BYTES):
        out[k] = plane[0]
    return out


def read_npy(path, *, mmap=True):
    """Read a ``.npy`` volume, memory-mapped by default.

    Args:
        path: the file.
        mmap: map the file read-only instead of loading it.

    Returns:
        Array (P, M, N) in the file's dtype.

    Raises:
        ValueError: what :func:`probe_volume` refuses.
    """
    return _load(_probe(path, "npy"), mmap)


def read_raw(path, *, shape, dtype, byte_order="little", offset=0, mmap=True):
    """Read a headerless binary volume (``np.memmap``/``np.fromfile``).

    Args:
        path: the file.
        shape: (P, M, N) voxels, C order (the last index fastest).
        dtype: numpy dtype name, e.g. ``"uint16"``.
        byte_order: ``"little"`` or ``"big"`` (ignored for one-byte types).
        offset: header bytes to skip.
        mmap: map the file read-only instead of loading it.

    Returns:
        Array (P, M, N).

    Raises:
        ValueError: bad shape/dtype/byte order, or a file size that does not match the shape
            (the message gives the expected and the actual byte counts).
    """
    return _load(_probe(path, "raw", shape=shape, dtype=dtype, byte_order=byte_order,
                        offset=offset), mmap)


def read_tiff(path, *, mmap=True):
    """Read a multi-page TIFF (pages = planes) or a folder of single-slice TIFFs (tifffile).

    Args:
        path: a ``.tif``/``.tiff`` file or a folder of slices.
        mmap: memory-map an uncompressed contiguous file.

    Returns:
        Array (P, M, N).

    Raises:
        ValueError: what :func:`probe_volume` refuses (unreadable file, no slices, pages or
            slices of different shape/dtype, gaps in the slice numbers, ...).
    """
    path = Path(path)
    return _load(_probe(path, "tiff_slices" if path.is_dir() else "tiff"), mmap)


def _natural_key(path):
    return [int(t) if t.isdigit() else t.lower() for t in re.split(r"(\d+)", path.name)]


def read_volume(path, *, shape=None, dtype=None, byte_order="little", offset=0, mmap=True,
                dataset=""):
    """Read a grey-value or label volume by its file type (S0).

    :func:`probe_volume` first (so the reader refuses exactly what the probe refuses), then
    ``.npy`` → :func:`read_npy`; ``.tif``/``.tiff`` or a folder → :func:`read_tiff`; an HDF5
    file or a zarr store → its array read whole through h5py or zarr (``np.asarray``, never
    memory-mapped); anything else is raw binary and needs ``shape`` and ``dtype``
    (:func:`read_raw`). :mod:`fenicsvoid.microct.lazy` reads the same formats out of core.

    Args:
        path: file or folder.
        shape: (P, M, N) for raw files; for other types, if given, the shape the file must have.
        dtype: numpy dtype name for raw files; for other types, if given, the file's dtype.
        byte_order: raw files only.
        offset: raw files only, header bytes.
        mmap: memory-map where the format allows.
        dataset: the volume's array in an HDF5 file or a zarr group (see :func:`probe_volume`).

    Returns:
        Array (P, M, N), never rescaled.

    Raises:
        ValueError: what :func:`probe_volume` refuses.
    """
    return _load(probe_volume(path, shape=shape, dtype=dtype, byte_order=byte_order,
                              offset=offset, dataset=dataset), mmap)


def write_volume_xdmf(volumes, path, *, spacing, axes="zyx"):
    """Voxel volumes as one image for ParaView: an XDMF file with its data in HDF5 beside it.

    The grid is a ``3DCoRectMesh`` of the voxels in the physical frame (x, y, z), origin 0,
    spacing h in m, every volume a cell attribute: each goes through :func:`to_xyz` and is
    stored as ``[iz, iy, ix]`` (XDMF's order, x fastest), as the block maps of
    :func:`fenicsvoid.microct.maps.write_xdmf` are.

    Args:
        volumes: name → integer or float array (P, M, N), all of one shape, array axes
            ``axes``.
        path: the ``.xdmf`` file; the ``.h5`` takes its stem.
        spacing: voxel side, m.
        axes: physical axis of each array axis (:func:`parse_axes`).

    Returns:
        ``(xdmf, h5)`` paths.

    Raises:
        ValueError: no volumes, shapes that differ, a type XDMF cannot name, or a path that
            does not end in ``.xdmf``.
    """
    from fenicsvoid.microct.xdmf import CellGrid

    if not volumes:
        raise ValueError("volumes: expected at least one volume, found none")
    shapes = {name: np.shape(v) for name, v in volumes.items()}
    if len(set(shapes.values())) != 1 or len(next(iter(shapes.values()))) != 3:
        raise ValueError(f"volumes: expected 3-D volumes of one shape, found {shapes}")
    h = check_spacing(spacing)
    cells = to_xyz(np.empty(next(iter(shapes.values())), np.uint8), axes).shape
    grid = CellGrid(path, "voxels", cells, spacing=(h, h, h))
    with grid:
        for name, volume in volumes.items():
            grid.cell_data(name, to_xyz(np.asarray(volume), axes), compress=True)
        grid.h5.attrs["spacing"] = h
        grid.h5.attrs["axes"] = axes
    return grid.path, grid.h5_path
