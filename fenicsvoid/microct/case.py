# SPDX-License-Identifier: MIT
"""Case tables of ``scene = "microct"``.

The tables: ``[volume]``, ``[synthetic]``, ``[segmentation]``, ``[compute]``, ``[maps]``,
``[output]``.

``[synthetic]`` and ``[segmentation]`` take their keys and defaults from
:mod:`fenicsvoid.microct.parameters` (the Python API holds the defaults). Cross-table rules
(:func:`check`):

* a ``[volume] path`` excludes a ``[synthetic]`` table, and a raw volume (not .npy,
  .tif/.tiff or a folder of slices) needs ``shape`` and ``dtype``;
* a volume file is checked as the pipeline will read it (:func:`check_volume`): its headers by
  :func:`fenicsvoid.microct.io.probe_volume`, the ROIs by :func:`fenicsvoid.microct.io.
  check_rois`, and its voxels by :func:`fenicsvoid.microct.io.scan_volume` with
  ``[segmentation] method`` and ``bins`` (one streamed read of the whole volume: NaN or inf,
  a constant volume or ROI, labels outside 0, 1, 2, too few grey levels for a three-class
  classifier); each refusal names its ``[volume]`` key;
* a synthetic bead (:func:`check_synthetic`): the ROIs placed in its ``size``³ cube; tip and
  flank voids (``void_shares``) need fibres (the generator raises otherwise); k-means and
  multi-Otsu need three grey levels, which a bead without noise, blur or outliers has only
  with both fibres and voids; and its generation and analysis fit this machine's physical
  memory at :data:`SYNTHETIC_BYTES_PER_VOXEL`.
"""

import dataclasses
import math
from pathlib import Path

from fenicsvoid.case_tables import OutputTable, check_memory, count_text
from fenicsvoid.cases import CaseError, Invalid, field, library_error
from fenicsvoid.microct import bead as microct_bead
from fenicsvoid.microct import parameters as microct_parameters
from fenicsvoid.microct import synthetic as microct_synthetic

__all__ = ["ENGINES", "MEMORY_BYTES_PER_VOXEL", "SYNTHETIC_BYTES_PER_VOXEL", "TABLES",
           "MicroctBeadTable", "MicroctComputeTable", "MicroctMapsTable",
           "MicroctSegmentationTable", "MicroctSyntheticTable", "MicroctVolumeTable", "check",
           "check_compute", "check_synthetic", "check_volume", "engine", "volume_path"]

SYNTHETIC_BYTES_PER_VOXEL = 80
"""Peak bytes per voxel of a synthetic bead run (generation, S1–S10 and the sub-volumes:
tracemalloc 79 B at 64³ and 58 B at 128³; resident memory grows by 56 B per voxel from 64³ to
160³)."""

_SEGMENTATION_KEYS = ("method", "bins")
"""Keys of :func:`fenicsvoid.microct.io.scan_volume` that come from ``[segmentation]``."""


@dataclasses.dataclass(frozen=True)
class MicroctVolumeTable:
    """``[volume]`` of the microct scene: a volume file, its voxel size, axes and ROIs.

    ``path`` (relative to the case file) is a ``.npy``, a ``.tif``/``.tiff`` (multi-page) or a
    folder of TIFF slices, an HDF5 file (``.h5``/``.hdf5``; ``dataset`` names the dataset when
    it holds several 3-D ones), a zarr store (a ``*.zarr`` folder, e.g. from ``fenicsvoid
    convert``; ``dataset`` names the array of a group), or raw binary with ``shape`` and
    ``dtype``; empty means "use ``[synthetic]``". ``content = "labels"`` reads a volume already
    segmented (0 matrix, 1 fibre, 2 void). ``roi_size = 0`` analyses the whole volume as one
    ROI; otherwise one cube of that side per ``roi_corners`` entry (array indices), named I,
    II, III, ...
    """

    path: str = ""
    voxel_size: float = field(1.4e-6, unit="m")
    shape: tuple | None = field(None, kind="vector", unit="voxel")
    dtype: str = ""
    byte_order: str = "little"
    offset: int = field(0, unit="byte")
    axes: str = "zyx"
    content: str = "grey"
    dataset: str = ""
    roi_size: int = field(0, unit="voxel")
    roi_corners: tuple = field((), kind="rows3", unit="voxel")

    def __post_init__(self):
        if not (math.isfinite(self.voxel_size) and self.voxel_size > 0):
            raise Invalid("voxel_size", "a positive voxel size (m)", self.voxel_size)
        if self.shape is not None:
            if len(self.shape) != 3 or any(v != int(v) or v < 1 for v in self.shape):
                raise Invalid("shape", "three positive integers [P, M, N]", list(self.shape))
            object.__setattr__(self, "shape", tuple(int(v) for v in self.shape))
        if self.byte_order not in ("little", "big"):
            raise Invalid("byte_order", "'little' or 'big'", f"'{self.byte_order}'")
        if self.offset < 0:
            raise Invalid("offset", "a non-negative byte count", self.offset)
        if self.content not in ("grey", "labels"):
            raise Invalid("content", "'grey' or 'labels'", f"'{self.content}'")
        try:
            microct_parameters._check_axes(self.axes)
        except ValueError as err:
            raise library_error(err) from None
        if self.roi_size < 0:
            raise Invalid("roi_size", "a non-negative side in voxels (0 = whole volume)",
                          self.roi_size)
        if self.roi_corners and self.roi_size == 0:
            raise Invalid("roi_corners", "roi_size > 0 with roi_corners", "roi_size = 0")
        for row in self.roi_corners:
            if any(v != int(v) or v < 0 for v in row):
                raise Invalid("roi_corners", "non-negative integer indices [p, m, n]",
                              list(row))
        object.__setattr__(self, "roi_corners",
                           tuple(tuple(int(v) for v in row) for row in self.roi_corners))


@dataclasses.dataclass(frozen=True)
class MicroctSyntheticTable(microct_parameters.BeadParameters):
    """``[synthetic]`` of the microct scene: a generated bead (spec 03 §7).

    Used without a ``[volume] path``; the keys and defaults are those of
    :class:`fenicsvoid.microct.parameters.BeadParameters`.
    """

    def __post_init__(self):
        try:
            super().__post_init__()
        except ValueError as err:
            raise library_error(err) from None


@dataclasses.dataclass(frozen=True)
class MicroctSegmentationTable(microct_parameters.PipelineParameters):
    """``[segmentation]`` of the microct scene: every choice of the pipeline S1–S10.

    The keys and defaults are those of :class:`fenicsvoid.microct.parameters.PipelineParameters`.
    """

    def __post_init__(self):
        try:
            super().__post_init__()
        except ValueError as err:
            raise library_error(err) from None


@dataclasses.dataclass(frozen=True)
class MicroctBeadTable(microct_bead.BeadScaleParameters):
    """``[bead]`` of the microct scene: a bead-scale synthetic volume with exact truth.

    ``shape = [P, M, N]`` generates it (:mod:`fenicsvoid.microct.bead`: gradients of void
    fraction and orientation across the bead section, written chunk by chunk) and runs the
    dask engine on it; without ``shape`` the table is not used. The other keys and their
    defaults are those of :class:`fenicsvoid.microct.bead.BeadScaleParameters`. The summary's
    ``truth`` compares the maps with the exact block values of the generated bead.
    """

    shape: tuple | None = field(None, kind="vector", unit="voxel")
    grey_levels: tuple = field(microct_synthetic.FIBRE_LEVELS, kind="vector", unit="grey")

    def __post_init__(self):
        if self.shape is None:
            return
        try:
            super().__post_init__()
        except ValueError as err:
            raise library_error(err) from None


ENGINES = ("auto", "memory", "dask")
"""``[compute] engine``: ``"memory"`` (numpy in one process), ``"dask"`` (chunk by chunk, out
of core) or ``"auto"`` (dask when the volume's in-memory working set would exceed half the
physical memory)."""

MEMORY_BYTES_PER_VOXEL = 60
"""Peak bytes per voxel of the in-memory pipeline on a volume file (the labels, fibre and void
label volumes, distance transforms; :data:`SYNTHETIC_BYTES_PER_VOXEL` less the generator):
the threshold of ``engine = "auto"``."""


@dataclasses.dataclass(frozen=True)
class MicroctComputeTable:
    """``[compute]`` of the microct scene: where the pipeline runs (:mod:`~.microct.compute`).

    ``engine`` is one of :data:`ENGINES`. With dask: ``scheduler`` the address of a running
    dask scheduler (``"tcp://host:port"``: a cluster from dask-jobqueue or dask-mpi runs the
    same case; its workers must see the results folder's file system), else ``workers`` local
    worker processes (0 = the cores this process may use) of ``threads_per_worker`` threads
    and ``memory_limit`` bytes each (0 = 80 % of the physical memory shared); ``chunk`` the
    chunk side in voxels (0 = the reader's rule, 256³-class cubes); ``progress`` a bar over
    the chunks of every stage on the console.
    """

    engine: str = "auto"
    workers: int = field(0, unit="-")
    threads_per_worker: int = field(1, unit="-")
    memory_limit: float = field(0.0, unit="byte")
    scheduler: str = ""
    chunk: int = field(0, unit="voxel")
    progress: bool = True

    def __post_init__(self):
        if self.engine not in ENGINES:
            raise Invalid("engine", " or ".join(f"'{e}'" for e in ENGINES), f"'{self.engine}'")
        if self.workers < 0:
            raise Invalid("workers", "a non-negative number of workers (0 = the cores)",
                          self.workers)
        if self.threads_per_worker < 1:
            raise Invalid("threads_per_worker", "an integer ≥ 1", self.threads_per_worker)
        if not (self.memory_limit >= 0 and math.isfinite(self.memory_limit)):
            raise Invalid("memory_limit", "bytes per worker ≥ 0 (0 = automatic)",
                          self.memory_limit)
        if self.scheduler and not self.scheduler.startswith(("tcp://", "tls://", "inproc://",
                                                             "ucx://", "ws://", "wss://")):
            raise Invalid("scheduler", "the address of a running dask scheduler, e.g. "
                          "'tcp://10.0.0.1:8786' (empty: a local cluster)",
                          f"'{self.scheduler}'")
        if self.chunk != 0 and self.chunk < 16:
            raise Invalid("chunk", "a chunk side ≥ 16 voxels (0 = automatic)", self.chunk)


@dataclasses.dataclass(frozen=True)
class MicroctMapsTable:
    """``[maps]`` of the microct scene: the microstructure over the whole volume, block by block.

    ``block`` the block side in voxels (0 = no maps); ``sizes`` the block sides of the
    representative-size study (empty: ``block``·2^k, k = −2 … 2, those between 8 voxels and
    half the volume's smallest side); the representative size is the smallest at which the
    block-to-block noise of the void and fibre fractions falls below ``tolerance``
    (:func:`fenicsvoid.microct.maps.representative_size`); ``roi_size`` > 0 picks the
    dissertation's ROIs I–IV (base, centre, free edge, top) of that side out of the volume by
    position (:func:`fenicsvoid.microct.maps.pick_rois`) and characterises each.
    """

    block: int = field(0, unit="voxel")
    sizes: tuple = field((), kind="vector_or_empty", unit="voxel")
    tolerance: float = field(0.1, unit="-")
    roi_size: int = field(0, unit="voxel")

    def __post_init__(self):
        if self.block < 0:
            raise Invalid("block", "a block side ≥ 0 voxels (0 = no maps)", self.block)
        if any(v != int(v) or v < 2 for v in self.sizes):
            raise Invalid("sizes", "block sides, integers ≥ 2 voxels", list(self.sizes))
        object.__setattr__(self, "sizes", tuple(int(v) for v in self.sizes))
        if self.sizes and not self.block:
            raise Invalid("sizes", "block > 0 with sizes", "block = 0")
        if not 0 < self.tolerance < 1:
            raise Invalid("tolerance", "a relative noise in (0, 1)", self.tolerance)
        if self.roi_size < 0:
            raise Invalid("roi_size", "an ROI side ≥ 0 voxels (0 = none)", self.roi_size)


# RVE scene tables
# ``scene = "rve"`` (issue 7, spec 04): a voxel RVE from a labels file or the generator, one


TABLES = {"volume": MicroctVolumeTable, "synthetic": MicroctSyntheticTable,
          "bead": MicroctBeadTable,
          "segmentation": MicroctSegmentationTable, "compute": MicroctComputeTable,
          "maps": MicroctMapsTable, "output": OutputTable}
"""Tables of the microct scene; a table not listed is an error."""


def volume_path(case):
    """The ``[volume] path`` of a case, relative to the case file's folder."""
    path = Path(case.volume.path)
    return path if path.is_absolute() else Path(case.path).resolve().parent / path


def _library_error(case, err, table="volume"):
    bad = library_error(err)
    table = "segmentation" if bad.key in _SEGMENTATION_KEYS else table
    return CaseError(case.path, f"[{table}] {bad.key}", bad.expected, bad.found)


def check_volume(case):
    """Probe and scan the case's volume file as the pipeline will read it (module docstring).

    Returns:
        The :class:`fenicsvoid.microct.io.VolumeStats` of the scan.

    Raises:
        CaseError: ``[volume] <key>`` for every refusal of the probe, the ROI check or the scan.
    """
    from fenicsvoid.microct import io

    v, seg = case.volume, case.segmentation
    try:
        return io.scan_volume(volume_path(case), shape=v.shape, dtype=v.dtype or None,
                              byte_order=v.byte_order, offset=v.offset, axes=v.axes,
                              content=v.content, dataset=v.dataset, roi_size=v.roi_size,
                              roi_corners=v.roi_corners, method=seg.method, bins=seg.bins)
    except ValueError as err:
        raise _library_error(case, err) from None


def check_synthetic(case):
    """The rules of a synthetic bead (module docstring).

    Raises:
        CaseError: ROIs outside the cube, tip or flank voids without fibres, fewer than three
            grey levels for a three-class classifier, or a bead beyond the physical memory.
    """
    from fenicsvoid.microct import io

    b, v = case.synthetic, case.volume
    try:
        io.check_rois((b.size,) * 3, v.roi_size, v.roi_corners)
    except ValueError as err:
        bad = library_error(err)
        raise CaseError(case.path, f"[volume] {bad.key}", bad.expected,
                        f"{bad.found} (the synthetic bead is [synthetic] size = {b.size} "
                        "voxels a side)") from None
    tip, flank, _ = b.void_shares
    if b.void_fraction > 0 and b.fibre_fraction == 0 and (tip > 0 or flank > 0):
        raise CaseError(case.path, "[synthetic] void_shares", "no tip or flank share without "
                        "fibres (tip and flank voids sit on fibres), e.g. [0, 0, 1]",
                        f"void_shares = {list(b.void_shares)} with fibre_fraction = 0")
    if (case.segmentation.method in ("kmeans", "multiotsu")
            and b.noise == 0 and b.blur == 0 and b.outliers == 0):
        levels = 1 + (b.fibre_fraction > 0) + (b.void_fraction > 0)
        if levels < 3:
            raise CaseError(case.path, "[segmentation] method", "'min_error' for a bead of "
                            f"fewer than three grey levels ('{case.segmentation.method}' makes "
                            "three classes), or noise, blur or both phases in [synthetic]",
                            f"'{case.segmentation.method}' on {levels} grey level"
                            f"{'s' if levels > 1 else ''} (fibre_fraction = "
                            f"{b.fibre_fraction:g}, void_fraction = {b.void_fraction:g}, no "
                            "noise, blur or outliers)")
    voxels = b.size ** 3
    check_memory(case, "[synthetic] size", voxels * SYNTHETIC_BYTES_PER_VOXEL,
                 f"size = {b.size}: {count_text(voxels)} voxels × {SYNTHETIC_BYTES_PER_VOXEL} B")


def check(case):
    """Cross-table rules of the microct scene (module docstring).

    Raises:
        CaseError: both a volume and a synthetic bead, a raw volume without shape/dtype, a
            volume file the pipeline cannot read or segment (:func:`check_volume`), or a
            synthetic bead it cannot generate (:func:`check_synthetic`).
    """
    if case.bead.shape is not None:
        if case.volume.path or case.synthetic != MicroctSyntheticTable():
            raise CaseError(case.path, "[bead] shape", "one volume: [bead] shape, [volume] path "
                            "or [synthetic]", "[bead] shape with "
                            + ("a [volume] path" if case.volume.path else "a [synthetic] table"))
        if case.compute.engine == "memory":
            raise CaseError(case.path, "[compute] engine", "'dask' or 'auto' for a [bead] "
                            "(it is generated and analysed chunk by chunk)", "'memory'")
        check_compute(case, case.bead.shape)
        return
    if case.volume.path and case.synthetic != MicroctSyntheticTable():
        raise CaseError(case.path, "[synthetic]", "either [volume] path or [synthetic], "
                        "not both", f"path = '{case.volume.path}' and a [synthetic] table")
    if (case.volume.path
            and not case.volume.path.lower().endswith((".npy", ".tif", ".tiff", ".h5", ".hdf5"))
            and (case.volume.shape is None or not case.volume.dtype)
            and not volume_path(case).is_dir()):
        raise CaseError(case.path, "[volume] shape", "shape and dtype for a raw volume",
                        f"shape = {case.volume.shape}, dtype = '{case.volume.dtype}'")
    if case.volume.path:
        stats = check_volume(case)
        shape = tuple(stats.info.shape) if hasattr(stats, "info") else None
    else:
        check_synthetic(case)
        shape = (case.synthetic.size,) * 3
    check_compute(case, shape)


def engine(case, shape):
    """The engine a case runs on: ``[compute] engine``, ``"auto"`` decided by the volume's size.

    ``"auto"`` is ``"dask"`` when :data:`MEMORY_BYTES_PER_VOXEL` × voxels exceeds half the
    physical memory (or the volume comes from a zarr store or HDF5 file, formats made for
    chunks), else ``"memory"``; a synthetic bead is always generated in memory.
    """
    from fenicsvoid.case_tables import physical_memory

    e = case.compute.engine
    if case.bead.shape is not None:
        return "dask"
    if e != "auto":
        return e
    if not case.volume.path:
        return "memory"
    if str(case.volume.path).lower().rstrip("/").endswith((".zarr", ".h5", ".hdf5")):
        return "dask"
    total = physical_memory()
    voxels = math.prod(shape) if shape else 0
    return "dask" if total and voxels * MEMORY_BYTES_PER_VOXEL > 0.5 * total else "memory"


def _axes(case):
    if case.bead.shape is not None:
        return case.bead.axes
    return case.volume.axes if case.volume.path else case.synthetic.axes


def check_compute(case, shape):
    """The rules of ``[compute]`` and ``[maps]`` against the volume's shape.

    Raises:
        CaseError: corner ROIs (``[volume] roi_size``) on the dask engine (its ROIs are picked
            from the maps: ``[maps] roi_size``), maps or ROIs that do not fit the volume.
    """
    from fenicsvoid.microct import maps

    m = case.maps
    if engine(case, shape) == "dask" and case.volume.roi_size:
        raise CaseError(case.path, "[volume] roi_size", "roi_size = 0 on the dask engine (it "
                        "analyses the whole volume; [maps] roi_size picks ROIs I–IV from it)",
                        f"roi_size = {case.volume.roi_size}")
    if shape is None:
        return
    if m.block and m.block > min(shape):
        raise CaseError(case.path, "[maps] block", f"a block side ≤ the volume's smallest side "
                        f"({min(shape)} voxels)", m.block)
    if m.roi_size:
        try:
            maps.pick_rois(shape, axes=_axes(case), size=m.roi_size)
        except ValueError as err:
            raise CaseError(case.path, "[maps] roi_size", "ROIs I–IV that fit the volume "
                            f"of shape {list(shape)}", str(err)) from None
