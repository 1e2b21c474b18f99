# SPDX-License-Identifier: MIT
"""Figures of the microct scene (matplotlib): slices with the segmentation, histograms.

* :func:`slices_figure`: the three mid-planes (x–y, x–z, y–z) of the grey volume (or of the
  labels) with fibres and the three void classes overlaid (Fig. 3.7 style), in µm.
* :func:`histograms_figure`: d_vf and d_vm histograms with the Gamma/Weibull/lognormal fits
  (Figs. 3.14–3.15), Φ_vf with its Weibull fit, the weight-based aspect-ratio distribution and
  the per-segment p_z² (Fig. 3.17).
* :func:`phases_3d_fallback`: a matplotlib 3D scatter of fibre and void surface voxels, used when
  pyvista cannot render (:mod:`fenicsvoid.microct.render`).

The figures are :class:`matplotlib.figure.Figure` objects made without pyplot
(:mod:`fenicsvoid.figures`): each function takes optional Axes, returns the Figure and writes a
PNG when given a path. :func:`slices_figure` calls its Axes ``panels``: its ``axes`` is the
array-axes mapping of :mod:`fenicsvoid.microct.io`.
"""

import numpy as np

from fenicsvoid.figures import finish, new_axes, new_figure, save
from fenicsvoid.microct import metrics
from fenicsvoid.microct.io import to_xyz
from fenicsvoid.microct.render import CLASS_COLOURS


def slices_figure(background, categories, path=None, *, spacing, axes, title="", panels=None):
    """Three orthogonal mid-slices with the segmentation overlaid.

    Args:
        background: grey values or labels (P, M, N).
        categories: uint8 (P, M, N) from ``Characterisation.category_volume()``.
        path: PNG file (None: not written).
        spacing: voxel size, m.
        axes: array-axes mapping.
        title: figure title (a new figure only).
        panels: three matplotlib Axes, (x–y, x–z, y–z planes); default a new figure. The class
            legend is then drawn in the last one instead of below the panels.

    Returns:
        The Figure.
    """
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Rectangle

    owned = panels is None
    fig, axs = new_axes(panels, (1, 3), (15, 5.4))
    g = to_xyz(np.asarray(background, float), axes)
    c = to_xyz(categories, axes)
    cmap = ListedColormap([(0, 0, 0, 0)] + [CLASS_COLOURS[k][1] for k in (1, 2, 3, 4)])
    h = spacing * 1e6
    X, Y, Z = g.shape
    views = [("x–y plane (z mid)", g[:, :, Z // 2].T, c[:, :, Z // 2].T, X, Y, "x", "y"),
             ("x–z plane (y mid)", g[:, Y // 2, :].T, c[:, Y // 2, :].T, X, Z, "x", "z"),
             ("y–z plane (x mid)", g[X // 2, :, :].T, c[X // 2, :, :].T, Y, Z, "y", "z")]
    for ax, (name, img, cat, nu, nv, lu, lv) in zip(axs, views, strict=True):
        ext = (0, nu * h, 0, nv * h)
        ax.imshow(img, cmap="gray", origin="lower", extent=ext)
        ax.imshow(np.ma.masked_equal(cat, 0), cmap=cmap, vmin=0, vmax=4, origin="lower",
                  extent=ext, alpha=0.6, interpolation="nearest")
        ax.set_title(name)
        ax.set_xlabel(f"{lu} (µm)")
        ax.set_ylabel(f"{lv} (µm)")
    handles = [Rectangle((0, 0), 1, 1, color=CLASS_COLOURS[k][1]) for k in (1, 2, 3, 4)]
    names = [CLASS_COLOURS[k][0] for k in (1, 2, 3, 4)]
    if owned:
        fig.legend(handles, names, loc="lower center", ncol=4, bbox_to_anchor=(0.5, 0.0),
                   frameon=False)
    else:
        axs[-1].legend(handles, names, fontsize=7)
    finish(fig, owned, title=title, rect=(0, 0.09, 1, 0.95))  # room for the legend below
    return save(fig, path, 110)


def _hist_with_fits(ax, values, fits, xlabel, families):
    x = np.asarray(values, float)
    x = x[np.isfinite(x) & (x > 0)]
    if x.size == 0:
        ax.text(0.5, 0.5, "no data", ha="center", transform=ax.transAxes)
        ax.set_xlabel(xlabel)
        ax.set_ylabel("density")
        return
    counts, edges = metrics.fd_histogram(x)
    ax.hist(x, bins=edges, density=True, color="0.75", edgecolor="0.4")
    grid = np.linspace(max(edges[0], 1e-9), edges[-1], 300)
    for family in families:
        fit = fits.get(family) if isinstance(fits, dict) else None
        if fit is None:
            continue
        params = ", ".join(f"{k} {v:.3g}" for k, v in fit.items() if k not in ("loglik", "n"))
        best = " (best)" if fits.get("best") == family else ""
        ax.plot(grid, metrics.pdf(fit, family, grid), label=f"{family}{best}: {params}")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("density")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7)


def histograms_figure(tables, results, path=None, *, title="", axes=None):
    """Histograms of void size, sphericity, fibre aspect ratio and p_z², with fits.

    Args:
        tables: ``Characterisation.tables`` (or pooled tables).
        results: the metrics of those tables.
        path: PNG file (None: not written).
        title: figure title (a new figure only).
        axes: six Axes, (d_vf, d_vm, Φ_vf, aspect ratio, p_z², orientation tensor) (a 2 × 3
            array in row-major order will do); default a new figure.

    Returns:
        The Figure.
    """
    v = tables["voids"]
    cat = v["category"]
    d_um = v["equivalent_diameter"] * 1e6
    owned = axes is None
    fig, flat = new_axes(axes, (2, 3), (15, 8.5))
    axs = np.empty((2, 3), dtype=object)
    axs.ravel()[:] = flat
    _hist_with_fits(axs[0, 0], d_um[cat > 0], results["d_vf_fits"],
                    "d_vf: voids touching fibre, equivalent diameter (µm)",
                    metrics.FITS)
    _hist_with_fits(axs[0, 1], d_um[cat == 0], metrics.best_fit(d_um[cat == 0]),
                    "d_vm: voids in matrix, equivalent diameter (µm)", metrics.FITS)
    phi_fit = {"weibull": results["phi_vf_fit"], "best": "weibull"}
    _hist_with_fits(axs[0, 2], v["sphericity"][cat > 0], phi_fit,
                    "Φ_vf (voxel faces; a digital ball → 2/3)", ("weibull",))
    dist = results["aspect_ratio_distribution"]
    r, w = np.asarray(dist["r"]), np.asarray(dist["w"])
    ax = axs[1, 0]
    if r.size:
        width = np.diff(r).min() if r.size > 1 else 1.0
        ax.bar(r, w, width=width, color="0.7", edgecolor="0.3")
    ax.set_xlabel("fibre aspect ratio r = l/d")
    ax.set_ylabel("volume weight w")
    ax = axs[1, 1]
    p = tables["segments"]["direction"]
    if p.size:
        ax.hist(p[:, 2] ** 2, bins=np.linspace(0, 1, 21), weights=tables["segments"]["length"],
                color="0.7", edgecolor="0.3")
    ax.set_xlabel("p_z² per segment (length-weighted)")
    ax.set_ylabel("segment length (m)")
    ax = axs[1, 2]
    a = np.asarray(results["orientation_tensor"], float)
    ax.imshow(a, vmin=-0.5, vmax=1, cmap="RdBu_r")
    for i in range(3):
        for j in range(3):
            ax.text(j, i, f"{a[i, j]:.3f}", ha="center", va="center")
    ax.set_xticks(range(3), ["x", "y", "z"])
    ax.set_yticks(range(3), ["x", "y", "z"])
    ax.set_xlabel("j")
    ax.set_ylabel("i")
    ax.set_title("orientation tensor a_ij")
    finish(fig, owned, title=title, rect=(0, 0, 1, 0.96))
    return save(fig, path, 100)


def phases_3d_fallback(categories_xyz, path=None, *, spacing, title="", max_points=60_000,
                       ax=None):
    """Matplotlib 3D scatter of fibre and void boundary voxels (pyvista fallback).

    Args:
        categories_xyz: uint8 (X, Y, Z) category volume.
        path: PNG file (None: not written).
        spacing: voxel size, m.
        title: axes title.
        max_points: points drawn per class at most (evenly subsampled).
        ax: Axes with ``projection="3d"`` to draw in (default: a new figure).

    Returns:
        The Figure.
    """
    from scipy import ndimage

    fig, ax = new_figure(ax, (9, 8), projection="3d")
    h = spacing * 1e6
    for value, (label, colour) in CLASS_COLOURS.items():
        mask = categories_xyz == value
        edge = mask & ~ndimage.binary_erosion(mask)
        pts = np.argwhere(edge)
        if pts.size == 0:
            continue
        step = max(1, len(pts) // max_points)
        pts = pts[::step] * h
        ax.scatter(pts[:, 0], pts[:, 1], pts[:, 2], s=0.5, c=colour, label=label,
                   alpha=0.25 if value == 1 else 0.8)
    ax.set_xlabel("x (µm)")
    ax.set_ylabel("y (µm)")
    ax.set_zlabel("z (µm)")
    ax.legend(markerscale=10, fontsize=8)
    ax.set_title(title)
    return save(fig, path, 100)
