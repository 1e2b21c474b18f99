# SPDX-License-Identifier: MIT
"""Off-screen 3D pictures with pyvista, drawn in a child process.

VTK's OpenGL stack and dolfinx's libraries do not share one process safely (rendering after
``import dolfinx`` crashes VTK's OSMesa path on Debian 12), and a crash must not take a run with
it. So a picture is drawn by ``python -m fenicsvoid.viz DATA.npz OUT.png`` in a clean
interpreter — off-screen (OSMesa/EGL, PyPI's VTK) or, for a VTK built for X only (Debian's),
under ``xvfb-run``. :func:`render_surface` returns False when both fail (or pyvista is not
installed), and the caller draws a matplotlib fallback. The arrays reach the child in a
hidden temporary folder beside the picture (inside the staged results folder of a run, so a
killed run leaves nothing behind; not the system temporary folder).
"""

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np


def run_in_child(module, arrays, path, *, timeout=120):
    """Draw a picture with ``python -m MODULE DATA.npz PATH`` in a clean child interpreter.

    Tries off-screen first and, without a display, again under ``xvfb-run`` (a VTK built for X
    only). The module's ``__main__`` reads the arrays from the ``.npz`` and writes the PNG.

    Args:
        module: dotted module name with a ``__main__`` that draws.
        arrays: name → array (or string) saved to the ``.npz`` the child reads.
        path: PNG file to write.
        timeout: seconds before each attempt is abandoned.

    Returns:
        True if the PNG was written, False if every attempt failed (e.g. pyvista missing).
    """
    # the data file sits beside the picture (a results folder being staged), never in /tmp
    with tempfile.TemporaryDirectory(prefix=".fenicsvoid-viz.", dir=Path(path).parent) as tmp:
        data = Path(tmp) / "data.npz"
        np.savez_compressed(data, **{k: np.asarray(v) for k, v in arrays.items()})
        env = {k: v for k, v in os.environ.items() if not k.startswith(("OMPI_", "PMIX_"))}
        if not env.get("DISPLAY"):
            env.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkOSOpenGLRenderWindow")
        command = [sys.executable, "-m", module, str(data), str(path)]
        attempts = [command]
        if not env.get("DISPLAY") and shutil.which("xvfb-run"):
            attempts.append(["xvfb-run", "-a", *command])  # VTK built for X only (Debian's)
        for attempt in attempts:
            try:
                proc = subprocess.run(attempt, capture_output=True, text=True, env=env,
                                      timeout=timeout)
            except (OSError, subprocess.TimeoutExpired):
                continue
            if proc.returncode == 0 and Path(path).is_file():
                return True
    return False


def render_surface(X, values, path, *, title="", scalar_label="", timeout=120):
    """Draw a structured surface coloured by a scalar, off-screen, in a child process.

    Args:
        X: grid points, shape (n_v, n_u, 3).
        values: scalar per point, shape (n_v, n_u).
        path: PNG file to write.
        title: text drawn in the picture.
        scalar_label: colour-bar title.
        timeout: seconds before the child is abandoned.

    Returns:
        True if the PNG was written, False if pyvista could not render.
    """
    arrays = {"X": np.asarray(X, float), "values": np.asarray(values, float),
              "title": title, "label": scalar_label}
    return run_in_child("fenicsvoid.viz", arrays, path, timeout=timeout)


def diverging_colormap(values, name="coolwarm", n=256):
    """A colour map and range in which zero is the neutral colour (white for coolwarm).

    A plain diverging map puts its neutral colour at the middle of the range; for a suction
    of −15 beside an overpressure of +2 that is −6.5, and zero drowns in the red. Here the two
    halves are stretched separately (matplotlib's ``TwoSlopeNorm``) and sampled into a
    ``ListedColormap`` a VTK lookup table can take. A range of one sign gets the matching half.

    Args:
        values: the data.
        name: a diverging matplotlib colour map.
        n: colours sampled.

    Returns:
        ``(cmap, (vmin, vmax))``.
    """
    from matplotlib import colormaps, colors

    v = np.asarray(values, float)
    lo, hi = float(np.nanmin(v)), float(np.nanmax(v))
    base = colormaps[name]
    if lo < 0.0 < hi:
        norm = colors.TwoSlopeNorm(vcenter=0.0, vmin=lo, vmax=hi)
        return colors.ListedColormap(base(norm(np.linspace(lo, hi, n)))), (lo, hi)
    if hi <= 0.0:
        return colors.ListedColormap(base(np.linspace(0.0, 0.5, n))), (lo, min(hi, 0.0))
    return colors.ListedColormap(base(np.linspace(0.5, 1.0, n))), (max(lo, 0.0), hi)


def _draw(data, path):
    """Two views of the surface: the whole body and a close-up of its +x1 end (a fibre tip)."""
    import pyvista as pv

    d = np.load(data)
    X, values = d["X"], d["values"]
    cmap, clim = diverging_colormap(values)
    grid = pv.StructuredGrid(X[..., 0], X[..., 1], X[..., 2])
    grid.point_data["value"] = values.ravel(order="F")
    x_max = float(X[..., 0].max())
    plotter = pv.Plotter(off_screen=True, shape=(1, 2), window_size=(1400, 600))
    for col, (label, position, focus) in enumerate([
            ("whole particle", (0.4 * x_max, -1.6 * x_max, 0.9 * x_max), (0.0, 0.0, 0.0)),
            ("close-up of the x1 tip", (1.6 * x_max, -0.35 * x_max, 0.25 * x_max),
             (0.8 * x_max, 0.0, 0.0))]):
        plotter.subplot(0, col)
        plotter.add_mesh(grid.copy(), scalars="value", cmap=cmap, clim=clim,
                         smooth_shading=True, ambient=0.35, show_scalar_bar=col == 1,
                         scalar_bar_args={"title": str(d["label"]) + "\n", "vertical": True,
                                          "position_x": 0.86, "position_y": 0.12,
                                          "width": 0.07, "height": 0.76, "n_labels": 5,
                                          "fmt": "%.3g", "title_font_size": 16,
                                          "label_font_size": 13})
        plotter.camera_position = [position, focus, (0.0, 0.0, 1.0)]
        plotter.add_text(label, font_size=10)
        if col == 0:
            plotter.reset_camera()  # keep the direction, fit the whole body
            plotter.add_axes()
            plotter.add_text(str(d["title"]), position="lower_left", font_size=8)
    plotter.screenshot(str(path))
    plotter.close()


if __name__ == "__main__":
    _draw(sys.argv[1], sys.argv[2])
