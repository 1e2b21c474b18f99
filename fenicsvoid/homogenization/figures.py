# SPDX-License-Identifier: MIT
"""Figures of the ``rve`` scene: microstructure, a stress slice, FEA vs Mori–Tanaka bars.

The 3D microstructure is drawn by pyvista in a child process (:mod:`fenicsvoid.viz`: VTK and
dolfinx do not share a process safely); when that fails the figure is three orthogonal
mid-plane slices drawn with matplotlib, and its title says so.
"""

import sys

import numpy as np

_COLOURS = {"matrix": "#d9d9d9", "fibre": "#1f4e9c", "void": "#d62728"}


def microstructure_figure(phases, names, path):
    """The labelled RVE: pyvista voxels (fibres, voids) or matplotlib mid-slices.

    Args:
        phases: phase indices (nx, ny, nz).
        names: phase name of each index.
        path: PNG file.

    Returns:
        "pyvista" or "matplotlib" (what drew it).
    """
    from fenicsvoid import viz

    arrays = {"phases": np.asarray(phases, np.uint8), "names": np.array(names)}
    if viz.run_in_child("fenicsvoid.homogenization.figures", arrays, path):
        return "pyvista"
    _slices(phases, names, path)
    return "matplotlib"


def _slices(phases, names, path):
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt
    from matplotlib.colors import ListedColormap

    cmap = ListedColormap([_COLOURS.get(n, "k") for n in names])
    fig, axes = plt.subplots(1, 3, figsize=(12, 4.2))
    for k, (ax, label) in enumerate(zip(axes, ("x", "y", "z"), strict=True)):
        sl = np.take(phases, phases.shape[k] // 2, axis=k)
        ax.imshow(sl.T, origin="lower", cmap=cmap, vmin=-0.5, vmax=len(names) - 0.5,
                  interpolation="nearest")
        ax.set_title(f"mid-plane normal to {label}")
        ax.set_xticks([])
        ax.set_yticks([])
    fig.suptitle("RVE phases (" + ", ".join(f"{n}: {c}" for n, c in
                                             zip(names, ("grey", "blue", "red"), strict=False))
                 + ") — matplotlib fallback (pyvista unavailable)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def stress_slice_figure(von_mises, phases, path, *, axis=2):
    """Von Mises stress of load case 11 on the mid-plane normal to ``axis``, with phase outlines.

    Args:
        von_mises: cell-averaged von Mises stress per voxel (nx, ny, nz), Pa.
        phases: phase indices (nx, ny, nz).
        path: PNG file.
        axis: slice normal.
    """
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    k = phases.shape[axis] // 2
    s = np.take(von_mises, k, axis=axis) / 1e6
    p = np.take(phases, k, axis=axis)
    fig, ax = plt.subplots(figsize=(6, 5))
    im = ax.imshow(s.T, origin="lower", cmap="inferno", interpolation="nearest")
    if p.min() != p.max():  # phase outlines (none on a single-phase slice)
        ax.contour(p.T, levels=np.arange(p.min(), p.max()) + 0.5, colors="w", linewidths=0.6)
    fig.colorbar(im, ax=ax, label="von Mises stress, MPa (load case 11, ε = 0.25)")
    ax.set_title(f"stress slice, plane {'xyz'[axis]} = {k} voxels")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def comparison_figure(fe, mt, path):
    """Bar chart of matrix-normalised FE and Mori–Tanaka results (Table 4.3/4.6/4.9/4.12 style).

    Args:
        fe: the FE ``normalised`` dict of the summary.
        mt: the Mori–Tanaka ``normalised`` dict.
        path: PNG file.
    """
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    labels = ["C11", "C22", "C33", "C44", "C55", "C66", "C12", "C13", "C23", "E_eff",
              "α_eff", "κ_eff"]
    fe_v = list(fe["C_eff"]) + [fe["E_eff"], fe["alpha_eff"], fe["kappa_eff"]]
    mt_v = list(mt["C_eff"]) + [mt["E_eff"], mt["alpha_eff"], mt["kappa_eff"]]
    x = np.arange(len(labels))
    fig, ax = plt.subplots(figsize=(10, 4))
    ax.bar(x - 0.2, fe_v, 0.4, label="FE (periodic RVE)")
    ax.bar(x + 0.2, mt_v, 0.4, label="Mori–Tanaka")
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set_xticks(x)
    ax.set_xticklabels(labels)
    ax.set_ylabel("normalised by the matrix")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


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
