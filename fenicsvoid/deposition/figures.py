# SPDX-License-Identifier: MIT
"""Figures of the deposition scene (matplotlib, rank 0).

* ``velocity.png``: ``|u|`` with streamlines (matplotlib ``streamplot`` on a sampled grid);
* ``shear_rate.png``: γ̇ (log colour scale: the lips are singular, spec 07 §1.7);
* ``pressure.png``: p, on a diverging map with 0 white over the 1–99 % range of the vertex
  values (the lips are singular: beyond it the colour bar's ends);
* ``velocity_profiles.png``: the axial velocity across nozzle sections, with the developed
  Newtonian and power-law (n = 0.45) profiles at the same mean (spec 07 Fig. 7.1b; the
  computed curve is the case's rheology). The computed Newtonian-vs-shear-thinning comparison
  is drawn by ``scripts/bench_deposition.py``.

Lengths are shown in mm, speeds in mm/s. The figures are :class:`matplotlib.figure.Figure`
objects made without pyplot (:mod:`fenicsvoid.figures`): each function takes optional Axes,
returns its Figure(s) and writes PNG files when given a folder or path.
"""

import numpy as np

from fenicsvoid.figures import centred_norm, finish, new_axes, new_figure, save

DPI = 130
"""Resolution of the written PNG files."""

FIELD_FILES = ("velocity.png", "shear_rate.png", "pressure.png")
"""The files of :func:`field_figures`, in the order of its figures."""


def _outline(ax, data):
    for pts in data["surfaces"]:
        ax.plot(pts[:, 0], pts[:, 1], "w-", lw=0.8)


def field_figures(data, folder=None, *, axes=None):
    """``|u|`` with streamlines, γ̇ (log scale) and p over the flow, one figure each.

    Args:
        data: the scene's figure data (``x``, ``tri``, ``u``, ``rate``, ``p``, ``grid``,
            ``surfaces``, ``nozzle``, ``model``).
        folder: a :class:`fenicsvoid.output.ResultsFolder` (anything with ``file(name)``) to
            write :data:`FIELD_FILES` into; None: not written.
        axes: three Axes, (velocity, shear rate, pressure); default one new figure each. Each
            file holds the figure of its Axes.

    Returns:
        The three Figures, in the order of :data:`FIELD_FILES` (the figure of each Axes).
    """
    from matplotlib import colors
    from matplotlib.tri import Triangulation

    X, T = data["x"], data["tri"]
    tri = Triangulation(X[:, 0], X[:, 1], T)
    speed = np.linalg.norm(data["u"], axis=1)
    xs, ys, gu, gv = data["grid"]
    nz = data["nozzle"]
    window = (-nz["capillary_width"], nz["capillary_width"] / 2 + nz["bead_length"], 0.0,
              nz["gap"] + nz["capillary_length"])
    items = [(speed, "|u| (mm/s)", None),
             (np.maximum(data["rate"], 1e-3), r"$\dot\gamma$ (1/s)", "log"),
             (data["p"] * 1e-6, "p (MPa)", "centred")]
    given = [None] * len(items) if axes is None else new_axes(axes, (len(items),))[1]
    figs = []
    for name, (values, label, scale), ax in zip(FIELD_FILES, items, given, strict=True):
        fig, ax = new_figure(ax, (11, 4.2))
        cmap, extend = "viridis", "neither"
        if scale == "log":
            norm = colors.LogNorm(vmin=max(values.min(), 1e-2), vmax=values.max())
        elif scale == "centred":  # the lips are singular: 1–99 % of the vertices, 0 white
            norm, cmap, extend = centred_norm(values), "RdBu_r", "both"
        else:
            norm = None
        cs = ax.tripcolor(tri, values, shading="gouraud", cmap=cmap, norm=norm)
        fig.colorbar(cs, ax=ax, label=label, extend=extend)
        if name == "velocity.png":
            gu_m = np.ma.masked_invalid(gu)
            gv_m = np.ma.masked_invalid(gv)
            ax.streamplot(xs, ys, gu_m, gv_m, color="w", linewidth=0.5, density=1.6,
                          arrowsize=0.6)
        _outline(ax, data)
        ax.set_xlim(window[0], window[1])
        ax.set_ylim(window[2], window[3])
        ax.set_aspect("equal")
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("y (mm)")
        ax.set_title(f"{label} — {data['model']}")
        finish(fig, axes is None)
        figs.append(save(fig, None if folder is None else folder.file(name), DPI))
    return figs


def profile_figure(data, path=None, *, others=(), axes=None):
    """Axial velocity across nozzle sections (computed) with developed reference profiles.

    Args:
        data: the scene's figure data (``sections``, ``nozzle``, ``inlet_speed``, ``model``).
        path: PNG file (None: not written).
        others: extra (label, sections) pairs to overlay (e.g. a Newtonian run).
        axes: one Axes per section, in the order of ``data["sections"]``; default a new
            figure, one column each.

    Returns:
        The Figure.
    """
    from fenicsvoid.deposition import stokes

    nz = data["nozzle"]
    Q = data["inlet_speed"] * nz["inlet_width"]
    owned = axes is None
    fig, axes = new_axes(axes, (1, len(data["sections"])), (13, 3.6), sharey=False)
    for ax, (name, (x, v)) in zip(axes, data["sections"].items(), strict=True):
        ax.plot(x, v, "C0-", label=f"FE {data['model']}")
        for k, (label, sec) in enumerate(others):
            ax.plot(sec[name][0], sec[name][1], f"C{k + 1}-", label=f"FE {label}")
        half = 0.5 * (x[-1] - x[0])
        s = np.linspace(-half, half, 101)
        mean = Q / (2 * half)
        for n, style in ((1.0, "k--"), (0.45, "k:")):
            ax.plot(s, stokes.power_law_poiseuille(s, mean, half, n), style, lw=0.8,
                    label=f"developed n = {n:g}")
        ax.set_title(name)
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("−v (mm/s)")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    finish(fig, owned)
    return save(fig, path, DPI)
