# SPDX-License-Identifier: MIT
"""Off-screen 3D view of fibres and voids with pyvista, drawn in a child process.

The same arrangement as :mod:`fenicsvoid.viz` (a clean interpreter, off-screen or under
``xvfb-run``, abandoned after a timeout): ``python -m fenicsvoid.microct.render DATA.npz
OUT.png``. :func:`render_phases` returns False when pyvista cannot render, and the caller draws
the matplotlib fallback (:func:`fenicsvoid.microct.figures.phases_3d_fallback`).

The picture: fibres as a grey iso-surface, voids coloured by class (tip blue, fibre-not-tip
orange, matrix red), in the physical frame (x, y, z) with the voxel size as spacing.
"""

import sys

import numpy as np

from fenicsvoid import viz

__all__ = ["CLASS_COLOURS", "render_phases"]

CLASS_COLOURS = {1: ("fibre", "lightgrey"), 2: ("void at tip", "royalblue"),
                 3: ("void on fibre, not tip", "darkorange"), 4: ("void in matrix", "crimson")}
"""Category volume value → (legend, colour)."""


def render_phases(categories_xyz, path, *, spacing, title="", timeout=180):
    """Draw fibres and classified voids off-screen in a child process.

    Args:
        categories_xyz: uint8 (X, Y, Z) category volume in axis order x, y, z (values of
            :data:`CLASS_COLOURS`, 0 matrix).
        path: PNG to write.
        spacing: voxel size, m (axes are drawn in µm).
        title: text in the picture.
        timeout: seconds before the child is abandoned.

    Returns:
        True if the PNG was written.
    """
    arrays = {"cat": np.asarray(categories_xyz, np.uint8), "spacing": np.array(spacing * 1e6),
              "title": title}
    return viz.run_in_child("fenicsvoid.microct.render", arrays, path, timeout=timeout)


def _draw(data, path):
    import pyvista as pv

    d = np.load(data)
    cat = d["cat"]
    h = float(d["spacing"])
    grid_cls = getattr(pv, "ImageData", None) or pv.UniformGrid
    plotter = pv.Plotter(off_screen=True, window_size=(1000, 900))
    for value, (label, colour) in CLASS_COLOURS.items():
        mask = (cat == value).astype(np.float32)
        if not mask.any():
            continue
        grid = grid_cls(dimensions=np.array(mask.shape) + 2, spacing=(h, h, h))
        grid.point_data["m"] = np.pad(mask, 1).ravel(order="F")
        surf = grid.contour([0.5], scalars="m")
        if surf.n_points:
            plotter.add_mesh(surf, color=colour, opacity=0.35 if value == 1 else 1.0,
                             label=label, smooth_shading=True)
    plotter.add_legend(bcolor="white", size=(0.42, 0.16))
    plotter.show_bounds(xtitle="x (µm)", ytitle="y (µm)", ztitle="z (µm)", font_size=8)
    plotter.add_text(str(d["title"]), font_size=9)
    plotter.camera_position = "iso"
    plotter.screenshot(str(path))
    plotter.close()


if __name__ == "__main__":
    _draw(sys.argv[1], sys.argv[2])
