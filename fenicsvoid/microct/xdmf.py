# SPDX-License-Identifier: MIT
"""Cell data on a structured grid in the physical frame, as XDMF 3 + HDF5 for ParaView.

One writer for the voxel volumes (:func:`fenicsvoid.microct.io.write_volume_xdmf`) and the
block maps (:func:`fenicsvoid.microct.maps.write_xdmf`). The grid is either a
``3DCoRectMesh`` with ``ORIGIN_DXDYDZ`` geometry (uniform cells) or a ``3DRectMesh`` with
``VXVYVZ`` (node coordinates per axis, for grids whose last blocks are partial). Cell arrays
are given in the order (x, y, z, ...) and stored as ``[iz, iy, ix, ...]``: XDMF lists the
slowest axis first, so x runs fastest, as VTK's images do. A (x, y, z, 3, 3) array is a
``Tensor`` attribute (9 components, row-major); everything else is ``Scalar``. The
``NumberType`` and ``Precision`` of each item are those of its HDF5 dataset.
"""

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

__all__ = ["CellGrid", "NUMBER_TYPES"]

NUMBER_TYPES = {np.dtype(np.uint8): ("UChar", "1"), np.dtype(np.int8): ("Char", "1"),
                np.dtype(np.int32): ("Int", "4"), np.dtype(np.uint32): ("UInt", "4"),
                np.dtype(np.int64): ("Int", "8"), np.dtype(np.float32): ("Float", "4"),
                np.dtype(np.float64): ("Float", "8")}
"""The array types an XDMF ``DataItem`` names: dtype → (``NumberType``, ``Precision``)."""


def _number(dtype, name):
    dtype = np.dtype(dtype)
    if dtype not in NUMBER_TYPES:
        raise ValueError(f"{name}: expected one of the types "
                         f"{sorted(str(t) for t in NUMBER_TYPES)}, found {dtype}")
    return NUMBER_TYPES[dtype]


class CellGrid:
    """An XDMF file being written: one uniform grid and its cell attributes in one HDF5 file.

    Use as a context manager; the XML is written when the block ends without an error (and
    neither file is left behind when it raises).

    Args:
        path: the ``.xdmf`` file; the ``.h5`` takes its stem.
        name: the grid's name.
        cells: (nx, ny, nz), cells per physical axis.
        origin, spacing: the grid's low corner and cell sides (x, y, z), m; or
        nodes: three increasing arrays of node coordinates (x, y, z), m.

    Raises:
        ValueError: a path that does not end in ``.xdmf``, or nodes that do not match
            ``cells``.
    """

    def __init__(self, path, name, cells, *, origin=None, spacing=None, nodes=None):
        self.path = Path(path)
        if self.path.suffix != ".xdmf":
            raise ValueError(f"path: expected a file name ending in .xdmf, found "
                             f"{self.path.name!r}")
        if (nodes is None) == (spacing is None):
            raise ValueError("CellGrid: give either origin and spacing or nodes")
        self.h5_path = self.path.with_suffix(".h5")
        self.cells = tuple(int(c) for c in cells)
        if nodes is not None and tuple(len(v) - 1 for v in nodes) != self.cells:
            raise ValueError(f"nodes: expected {[c + 1 for c in self.cells]} coordinates per "
                             f"axis, found {[len(v) for v in nodes]}")
        self._origin, self._spacing, self._nodes = origin, spacing, nodes
        nx, ny, nz = self.cells
        self._zyx = f"{nz} {ny} {nx}"
        self.root = ET.Element("Xdmf", Version="3.0")
        self.grid = ET.SubElement(ET.SubElement(self.root, "Domain"), "Grid", Name=name,
                                  GridType="Uniform")
        self.h5 = None

    def __enter__(self):
        import h5py

        self.h5 = h5py.File(self.h5_path, "w")
        nodes_zyx = f"{self.cells[2] + 1} {self.cells[1] + 1} {self.cells[0] + 1}"
        if self._nodes is None:
            ET.SubElement(self.grid, "Topology", TopologyType="3DCoRectMesh",
                          Dimensions=nodes_zyx)
            geometry = ET.SubElement(self.grid, "Geometry", GeometryType="ORIGIN_DXDYDZ")
            origin = (0.0, 0.0, 0.0) if self._origin is None else self._origin
            # ORIGIN_DXDYDZ lists z, y, x like the dimensions
            for label, values in (("Origin", origin), ("Spacing", self._spacing)):
                item = ET.SubElement(geometry, "DataItem", Name=label, Dimensions="3",
                                     NumberType="Float", Precision="8", Format="XML")
                item.text = " ".join(repr(float(v)) for v in values[::-1])
        else:
            ET.SubElement(self.grid, "Topology", TopologyType="3DRectMesh",
                          Dimensions=nodes_zyx)
            geometry = ET.SubElement(self.grid, "Geometry", GeometryType="VXVYVZ")
            for axis, values in zip("xyz", self._nodes, strict=True):
                data = np.asarray(values, np.float64)
                self.h5.create_dataset(f"geometry/{axis}", data=data)
                self._item(geometry, f"geometry/{axis}", str(len(data)), data.dtype)
        return self

    def _item(self, parent, dataset, dims, dtype):
        number, precision = _number(dtype, dataset)
        item = ET.SubElement(parent, "DataItem", Dimensions=dims, NumberType=number,
                             Precision=precision, Format="HDF")
        item.text = f"{self.h5_path.name}:/{dataset}"
        return item

    def cell_data(self, name, values, *, compress=False, unit=None):
        """Add a cell attribute from an array (nx, ny, nz) or (nx, ny, nz, 3, 3), x first.

        Returns:
            The HDF5 dataset (to add attributes to).

        Raises:
            ValueError: the wrong shape, or a type XDMF cannot name.
        """
        values = np.asarray(values)
        if values.shape[:3] != self.cells or values.shape[3:] not in ((), (3, 3)):
            raise ValueError(f"{name}: expected an array of shape {self.cells} or "
                             f"{self.cells + (3, 3)}, found {values.shape}")
        tensor = values.ndim == 5
        data = np.ascontiguousarray(np.transpose(values, (2, 1, 0) + tuple(range(3, values.ndim))))
        if tensor:
            data = data.reshape(data.shape[:3] + (9,))
        _number(data.dtype, name)
        extra = {"compression": "gzip", "compression_opts": 1} if compress else {}
        dataset = self.h5.create_dataset(name, data=data, **extra)
        if unit is not None:
            dataset.attrs["unit"] = unit
        attribute = ET.SubElement(self.grid, "Attribute", Name=name,
                                  AttributeType="Tensor" if tensor else "Scalar", Center="Cell")
        self._item(attribute, name, self._zyx + (" 9" if tensor else ""), data.dtype)
        return dataset

    def __exit__(self, kind, error, trace):
        self.h5.close()
        if kind is not None:
            self.h5_path.unlink(missing_ok=True)
            return False
        ET.indent(self.root)
        self.path.write_text('<?xml version="1.0" ?>\n'
                             + ET.tostring(self.root, encoding="unicode") + "\n")
        return False
