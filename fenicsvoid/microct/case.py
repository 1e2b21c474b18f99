# SPDX-License-Identifier: MIT
"""Case tables of ``scene = "microct"``.

The tables: ``[volume]``, ``[synthetic]``, ``[segmentation]``, ``[output]``.

``[synthetic]`` and ``[segmentation]`` take their keys and defaults from
:mod:`fenicsvoid.microct.parameters` (the Python API holds the defaults). Cross-table rules
(:func:`check`): a ``[volume] path`` excludes a ``[synthetic]`` table, and a raw volume (not
.npy, .tif/.tiff or a folder of slices) needs ``shape`` and ``dtype``.
"""

import dataclasses
import math
from pathlib import Path

from fenicsvoid.case_tables import OutputTable
from fenicsvoid.cases import CaseError, Invalid, field, library_error
from fenicsvoid.microct import parameters as microct_parameters


@dataclasses.dataclass(frozen=True)
class MicroctVolumeTable:
    """``[volume]`` of the microct scene: a volume file, its voxel size, axes and ROIs.

    ``path`` (relative to the case file) is a ``.npy``, a ``.tif``/``.tiff`` (multi-page) or a
    folder of TIFF slices, or raw binary with ``shape`` and ``dtype``; empty means "use
    ``[synthetic]``". ``content = "labels"`` reads a volume already segmented (0 matrix,
    1 fibre, 2 void). ``roi_size = 0`` analyses the whole volume as one ROI; otherwise one cube
    of that side per ``roi_corners`` entry (array indices), named I, II, III, ...
    """

    path: str = ""
    voxel_size: float = field(1.4e-6, unit="m")
    shape: tuple | None = field(None, kind="vector", unit="voxel")
    dtype: str = ""
    byte_order: str = "little"
    offset: int = field(0, unit="byte")
    axes: str = "zyx"
    content: str = "grey"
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


# RVE scene tables
# ``scene = "rve"`` (issue 7, spec 04): a voxel RVE from a labels file or the generator, one


TABLES = {"volume": MicroctVolumeTable, "synthetic": MicroctSyntheticTable,
          "segmentation": MicroctSegmentationTable, "output": OutputTable}
"""Tables of the microct scene; a table not listed is an error."""


def check(case):
    """Cross-table rules of the microct scene (module docstring).

    Raises:
        CaseError: both a volume and a synthetic bead, or a raw volume without shape/dtype.
    """
    if case.volume.path and case.synthetic != MicroctSyntheticTable():
        raise CaseError(case.path, "[synthetic]", "either [volume] path or [synthetic], "
                        "not both", f"path = '{case.volume.path}' and a [synthetic] table")
    if (case.volume.path
            and not case.volume.path.lower().endswith((".npy", ".tif", ".tiff"))
            and (case.volume.shape is None or not case.volume.dtype)
            and not (Path(case.path).resolve().parent / case.volume.path).is_dir()):
        raise CaseError(case.path, "[volume] shape", "shape and dtype for a raw volume",
                        f"shape = {case.volume.shape}, dtype = '{case.volume.dtype}'")
