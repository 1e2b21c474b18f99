# SPDX-License-Identifier: MIT
"""The XDMF + HDF5 cell grids of the micro-CT outputs, read back by VTK's XDMF reader.

(Where the VTK build has no XDMF module, Debian 13's, the reader tests skip and the layout
test checks the files themselves.)

VTK's ``vtkXdmfReader`` is the reader ParaView's "XDMF Reader" wraps: what it returns is
what a ParaView user sees. Each cell must land at its physical position (x fastest, origin
and spacing in m), scalars and 3×3 tensors alike, on uniform and on partial-block grids.
Serial (a file writer): rank 0 only.
"""

import numpy as np
import pytest

from fenicsvoid.microct import io, maps
from fenicsvoid.microct.xdmf import CellGrid

pytestmark = pytest.mark.skip_in_parallel


def _vtk_read(path):
    # Debian 13's VTK 9.3 Python build has no XDMF module: there the layout test below stands
    reader_module = pytest.importorskip("vtkmodules.vtkIOXdmf2",
                                        reason="this VTK build has no XDMF reader")
    from vtkmodules.util.numpy_support import vtk_to_numpy

    vtkXdmfReader = reader_module.vtkXdmfReader

    reader = vtkXdmfReader()
    reader.SetFileName(str(path))
    reader.Update()
    out = reader.GetOutputDataObject(0)
    cells = out.GetCellData()
    arrays = {cells.GetArrayName(k): vtk_to_numpy(cells.GetArray(k))
              for k in range(cells.GetNumberOfArrays())}
    return out, arrays


def _dims(out):
    """Cells per axis of VTK's structured grid."""
    return tuple(d - 1 for d in out.GetDimensions())


def _cell(out, x):
    """The cell id of VTK's grid that holds the point x (m), from the grid VTK built."""
    from vtkmodules.util.numpy_support import vtk_to_numpy

    if out.GetClassName() == "vtkImageData":
        ijk = np.floor((np.asarray(x) - out.GetOrigin()) / out.GetSpacing()).astype(int)
    else:
        nodes = [vtk_to_numpy(c) for c in (out.GetXCoordinates(), out.GetYCoordinates(),
                                           out.GetZCoordinates())]
        ijk = np.array([np.searchsorted(v, c, side="right") - 1
                        for v, c in zip(nodes, x, strict=True)])
    n = _dims(out)
    assert np.all((ijk >= 0) & (ijk < n)), (x, ijk)
    return int(ijk[0] + n[0] * (ijk[1] + n[1] * ijk[2]))


def test_uniform_grid_cells_sit_at_their_physical_place(tmp_path):
    rng = np.random.default_rng(0)
    cells = (5, 3, 4)
    origin, spacing = (1e-6, -2e-6, 3e-6), (2e-6, 3e-6, 4e-6)
    labels = rng.integers(0, 3, cells).astype(np.uint8)
    field = rng.normal(size=cells)
    tensor = rng.normal(size=cells + (3, 3))
    with CellGrid(tmp_path / "g.xdmf", "g", cells, origin=origin, spacing=spacing) as grid:
        grid.cell_data("labels", labels)
        grid.cell_data("field", field, unit="m")
        grid.cell_data("tensor", tensor)
    out, arrays = _vtk_read(tmp_path / "g.xdmf")
    assert out.GetClassName() == "vtkImageData"
    np.testing.assert_allclose(out.GetOrigin(), origin, rtol=1e-12)
    np.testing.assert_allclose(out.GetSpacing(), spacing, rtol=1e-12)
    assert _dims(out) == cells
    assert arrays["labels"].dtype == np.uint8
    for ix, iy, iz in [(0, 0, 0), (4, 0, 0), (0, 2, 0), (0, 0, 3), (3, 1, 2)]:
        centre = np.array(origin) + (np.array([ix, iy, iz]) + 0.5) * np.array(spacing)
        k = _cell(out, centre)
        assert arrays["labels"][k] == labels[ix, iy, iz]
        assert arrays["field"][k] == field[ix, iy, iz]
        np.testing.assert_array_equal(arrays["tensor"][k], tensor[ix, iy, iz].ravel())


def test_the_files_say_what_a_reader_needs(tmp_path):
    """Without a reader: the XML names the grid, the dimensions in z, y, x order, the
    geometry and each attribute's type, and the HDF5 holds [iz, iy, ix] (x fastest)."""
    import xml.etree.ElementTree as ET

    import h5py

    cells = (4, 3, 2)
    values = np.arange(24, dtype=np.int32).reshape(cells)
    tensor = np.arange(24 * 9, dtype=np.float64).reshape(cells + (3, 3))
    with CellGrid(tmp_path / "g.xdmf", "g", cells, origin=(1.0, 2.0, 3.0),
                  spacing=(0.1, 0.2, 0.3)) as grid:
        grid.cell_data("v", values)
        grid.cell_data("t", tensor)
    root = ET.parse(tmp_path / "g.xdmf").getroot()
    topo = root.find(".//Topology")
    assert topo.get("TopologyType") == "3DCoRectMesh" and topo.get("Dimensions") == "3 4 5"
    items = {i.get("Name"): i.text.split() for i in root.findall(".//Geometry/DataItem")}
    assert [float(x) for x in items["Origin"]] == [3.0, 2.0, 1.0]
    assert [float(x) for x in items["Spacing"]] == [0.3, 0.2, 0.1]
    attrs = {a.get("Name"): a for a in root.findall(".//Attribute")}
    v_item, t_item = attrs["v"].find("DataItem"), attrs["t"].find("DataItem")
    assert (v_item.get("NumberType"), v_item.get("Precision")) == ("Int", "4")
    assert attrs["t"].get("AttributeType") == "Tensor" and t_item.get("Dimensions") == "2 3 4 9"
    with h5py.File(tmp_path / "g.h5", "r") as f:
        v, t = f["v"][...], f["t"][...]
    for ix, iy, iz in np.ndindex(cells):
        assert v[iz, iy, ix] == values[ix, iy, iz]
        np.testing.assert_array_equal(t[iz, iy, ix], tensor[ix, iy, iz].ravel())


def test_partial_blocks_are_a_rectilinear_grid(tmp_path):
    nodes = [np.array([0.0, 1.0, 2.0, 2.5]), np.array([0.0, 2.0]), np.array([0.0, 1.0, 1.5])]
    values = np.arange(6, dtype=np.int32).reshape(3, 1, 2)
    with CellGrid(tmp_path / "r.xdmf", "r", (3, 1, 2), nodes=nodes) as grid:
        grid.cell_data("v", values)
    out, arrays = _vtk_read(tmp_path / "r.xdmf")
    assert out.GetClassName() == "vtkRectilinearGrid"
    np.testing.assert_allclose(out.GetBounds(), [0, 2.5, 0, 2.0, 0, 1.5])
    assert arrays["v"][_cell(out, (2.2, 1.0, 1.2))] == values[2, 0, 1]
    assert arrays["v"][_cell(out, (0.5, 1.0, 0.5))] == values[0, 0, 0]


def test_a_failed_write_leaves_no_file(tmp_path):
    with pytest.raises(ValueError, match=r"v: expected an array of shape \(2, 2, 2\)"):
        with CellGrid(tmp_path / "f.xdmf", "f", (2, 2, 2), spacing=(1.0, 1.0, 1.0)) as grid:
            grid.cell_data("v", np.zeros((2, 2, 3)))
    with pytest.raises(ValueError, match="b: expected one of the types"):
        with CellGrid(tmp_path / "f.xdmf", "f", (2, 2, 2), spacing=(1.0, 1.0, 1.0)) as grid:
            grid.cell_data("b", np.zeros((2, 2, 2), bool))
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(ValueError, match="ending in .xdmf"):
        CellGrid(tmp_path / "f.vtk", "f", (1, 1, 1), spacing=(1.0, 1.0, 1.0))


@pytest.mark.parametrize("axes", ["zyx", "xyz", "-zyx"])
def test_a_ct_volume_opens_in_the_physical_frame(tmp_path, axes):
    """io.write_volume_xdmf: array axes ``axes`` → ParaView's x, y, z, spacing h."""
    volume = np.arange(2 * 3 * 4, dtype=np.int32).reshape(2, 3, 4)
    h = 1.4e-6
    xdmf, _ = io.write_volume_xdmf({"v": volume}, tmp_path / "v.xdmf", spacing=h, axes=axes)
    out, arrays = _vtk_read(xdmf)
    xyz = io.to_xyz(volume, axes)
    assert _dims(out) == xyz.shape
    np.testing.assert_allclose(out.GetSpacing(), (h, h, h))
    for index in np.ndindex(xyz.shape):
        assert arrays["v"][_cell(out, (np.array(index) + 0.5) * h)] == xyz[index]


def test_block_maps_open_at_their_blocks(tmp_path):
    """maps.write_xdmf: a map of partial blocks and one of full blocks, values per block."""
    labels_all = np.random.default_rng(3).choice(np.uint8([0, 1, 2]), (24, 24, 24),
                                                 p=[0.8, 0.1, 0.1])
    for shape, block in (((24, 24, 24), 8), ((24, 24, 20), 8)):
        labels = labels_all[:shape[0], :shape[1], :shape[2]]
        m = maps.block_maps(labels, spacing=1.4e-6, block=block)
        xdmf, _, _ = maps.write_xdmf(m, tmp_path / f"m{shape[2]}.xdmf")
        out, arrays = _vtk_read(xdmf)
        xyz = maps._xyz(m.void_fraction, m.axes)
        assert _dims(out) == xyz.shape
        d = block * 1.4e-6
        for index in np.ndindex(xyz.shape):
            centre = (np.array(index) + 0.5) * d
            centre = np.minimum(centre, np.array(out.GetBounds())[1::2] * (1 - 1e-9))
            assert arrays["void_fraction"][_cell(out, centre)] == xyz[index]
