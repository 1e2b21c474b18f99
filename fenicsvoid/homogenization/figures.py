# SPDX-License-Identifier: MIT
"""Figures of the ``rve`` scene: microstructure, a stress slice, FEA vs Mori–Tanaka bars.

The 3D microstructure written to a file is drawn by pyvista in a child process
(:mod:`fenicsvoid.viz`: VTK and dolfinx do not share a process safely); when that fails, and
always on caller Axes or without a file, the figure is three orthogonal mid-plane slices drawn
with matplotlib, and its title says so. The matplotlib figures are
:class:`matplotlib.figure.Figure` objects made without pyplot (:mod:`fenicsvoid.figures`): each
function takes optional Axes, returns the Figure and writes a PNG when given a path.
"""

import sys

import numpy as np

from fenicsvoid.figures import finish, new_axes, new_figure, save

_COLOURS = {"matrix": "#d9d9d9", "fibre": "#1f4e9c", "void": "#d62728"}

DPI = 120
"""Resolution of the written PNG files."""


def microstructure_figure(phases, names, path=None, *, axes=None):
    """The labelled RVE: pyvista voxels (fibres, voids) or matplotlib mid-slices.

    Pyvista is tried only for a file without caller Axes; otherwise (or when it fails) the
    three mid-plane slices are drawn with matplotlib.

    Args:
        phases: phase indices (nx, ny, nz).
        names: phase name of each index.
        path: PNG file (None: not written).
        axes: three Axes for the slices normal to x, y and z; default a new figure.

    Returns:
        The Figure of the slices, or None when pyvista drew the picture into ``path``.
    """
    from fenicsvoid import viz

    note = ""
    if axes is None and path is not None:
        arrays = {"phases": np.asarray(phases, np.uint8), "names": np.array(names)}
        if viz.run_in_child("fenicsvoid.homogenization.figures", arrays, path):
            return None
        note = " — matplotlib fallback (pyvista unavailable)"
    return _slices(phases, names, path, note=note, axes=axes)


def _slices(phases, names, path=None, *, note="", axes=None):
    """Three mid-plane slices of the phases (``axes``: three, or None for a new figure)."""
    from matplotlib.colors import ListedColormap

    phases = np.asarray(phases)
    fig, panels = new_axes(axes, (1, 3), (12, 4.2))
    cmap = ListedColormap([_COLOURS.get(n, "k") for n in names])
    for k, (ax, label) in enumerate(zip(panels, "xyz", strict=True)):
        sl = np.take(phases, phases.shape[k] // 2, axis=k)
        ax.imshow(sl.T, origin="lower", cmap=cmap, vmin=-0.5, vmax=len(names) - 0.5,
                  interpolation="nearest")
        u, v = (c for c in "xyz" if c != label)
        ax.set_title(f"mid-plane normal to {label}")
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_xlabel(f"{u} (voxels)")
        ax.set_ylabel(f"{v} (voxels)")
    finish(fig, axes is None,
           title="RVE phases (" + ", ".join(f"{n}: {c}" for n, c in
                                            zip(names, ("grey", "blue", "red"), strict=False))
           + ")" + note)
    if axes is None:  # again: the square images move the x labels (one pass clips them)
        fig.tight_layout()
    return save(fig, path, DPI)


def stress_slice_figure(von_mises, phases, path=None, *, axis=2, ax=None, names=None,
                        strain=None):
    """Von Mises stress of load case 11 on the mid-plane normal to ``axis``, with phase outlines.

    Args:
        von_mises: cell-averaged von Mises stress per voxel (nx, ny, nz), Pa.
        phases: phase indices (nx, ny, nz).
        path: PNG file (None: not written).
        axis: slice normal.
        ax: Axes to draw in (default: a new figure).
        names: phase names by index (for the outlines' legend; default "phase i").
        strain: the load case's macroscopic strain ε̂11 (``[solver] strain``), for the label.

    Returns:
        The Figure.
    """
    from matplotlib.lines import Line2D

    owned = ax is None
    fig, ax = new_figure(ax, (6, 5))
    k = phases.shape[axis] // 2
    s = np.take(von_mises, k, axis=axis) / 1e6
    p = np.take(phases, k, axis=axis)
    im = ax.imshow(s.T, origin="lower", cmap="inferno", interpolation="nearest")
    names = list(names) if names is not None else [f"phase {i}" for i in range(p.max() + 1)]
    styles = [("w", "-"), ("c", "--"), ("lime", ":")]
    handles = []
    for index in range(1, int(p.max()) + 1):  # one outline per inclusion phase (not index 0)
        mask = p == index
        if not mask.any() or mask.all():
            continue
        color, style = styles[(index - 1) % len(styles)]
        ax.contour(mask.T.astype(float), levels=[0.5], colors=color, linewidths=0.8,
                   linestyles=style)
        handles.append(Line2D([], [], color=color, ls=style, lw=0.8,
                              label=names[index] if index < len(names) else f"phase {index}"))
    if handles:
        ax.legend(handles=handles, loc="upper right", fontsize=8, framealpha=0.6,
                  title="outline", title_fontsize=8)
    load = "load case 11" + (f", ε̂11 = {strain:g}" if strain is not None else "")
    fig.colorbar(im, ax=ax, label=f"von Mises stress (MPa), {load}")
    u, v = (c for i, c in enumerate("xyz") if i != axis)
    ax.set_xlabel(f"{u} (voxels)")
    ax.set_ylabel(f"{v} (voxels)")
    ax.set_title(f"stress slice, plane {'xyz'[axis]} = {k} voxels")
    finish(fig, owned)
    return save(fig, path, DPI)


def comparison_figure(fe, mt, path=None, *, ax=None):
    """Bar chart of matrix-normalised FE and Mori–Tanaka results (Table 4.3/4.6/4.9/4.12 style).

    Args:
        fe: the FE ``normalised`` dict of the summary.
        mt: the Mori–Tanaka ``normalised`` dict.
        path: PNG file (None: not written).
        ax: Axes to draw in (default: a new figure).

    Returns:
        The Figure.
    """
    owned = ax is None
    fig, ax = new_figure(ax, (10, 4))
    labels = ["C11", "C22", "C33", "C44", "C55", "C66", "C12", "C13", "C23", "E_eff",
              "α_eff", "κ_eff"]
    fe_v = list(fe["C_eff"]) + [fe["E_eff"], fe["alpha_eff"], fe["kappa_eff"]]
    mt_v = list(mt["C_eff"]) + [mt["E_eff"], mt["alpha_eff"], mt["kappa_eff"]]
    x = np.arange(len(labels))
    ax.bar(x - 0.2, fe_v, 0.4, label="FE (periodic RVE)")
    ax.bar(x + 0.2, mt_v, 0.4, label="Mori–Tanaka")
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set_xticks(x)
    ax.set_xticklabels(labels)
    ax.set_xlabel("effective property")
    ax.set_ylabel("normalised by the matrix")
    # above the axes: inside, it covered the tallest bars (C11 or κ_eff)
    ax.legend(loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=2, frameon=False)
    finish(fig, owned)
    return save(fig, path, DPI)


def _draw(data, path):
    """Pyvista child: fibre and void voxels as surfaces, the RVE box as an outline."""
    import pyvista as pv

    d = np.load(data)
    phases, names = d["phases"], [str(n) for n in d["names"]]
    grid = pv.ImageData(dimensions=np.array(phases.shape) + 1) if hasattr(pv, "ImageData") \
        else pv.UniformGrid(dimensions=np.array(phases.shape) + 1)
    grid.cell_data["phase"] = phases.ravel(order="F")
    plotter = pv.Plotter(off_screen=True, window_size=(900, 800))
    plotter.add_mesh(grid.outline(), color="k")
    for i, name in enumerate(names):
        if name == "matrix" or not np.any(phases == i):
            continue
        part = grid.threshold([i - 0.5, i + 0.5], scalars="phase")
        plotter.add_mesh(part.extract_surface(), color=_COLOURS.get(name, "g"),
                         opacity=1.0 if name == "fibre" else 0.7, label=name)
    plotter.add_legend()
    plotter.add_axes()
    plotter.camera_position = "iso"
    plotter.screenshot(str(path))
    plotter.close()


if __name__ == "__main__":
    _draw(sys.argv[1], sys.argv[2])
