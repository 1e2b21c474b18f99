# SPDX-License-Identifier: MIT
"""Figures of the gated_disk scene: the pressure map over the disk's section, the trajectories.

Matplotlib figures made without pyplot (:mod:`fenicsvoid.figures`); each function takes optional
Axes, returns the Figure and writes a PNG when given a path.
"""

import numpy as np

from fenicsvoid.figures import finish, new_axes, new_figure, save

DPI = 130
"""Resolution of the written PNG files."""

PBAR_LABEL = r"$\min_{\mathbf{p}}\,(p-p_0)/(\mu\dot\gamma_c)$"
"""Colour-bar label of the map: the minimum over the fibre's orientations."""


def map_figure(columns, shape, path=None, *, height_least=None, axes=None):
    """p̄_min over the (r, z/h) half section, with the orientation that reaches it.

    Args:
        columns: the scene's map columns (r, height, pbar_min, p1, p3), flattened from ``shape``.
        shape: (radial points, height points).
        path: PNG file to write (None: not written).
        height_least: z/h of the least negative minimum at the outlet, drawn as a dashed line.
        axes: one Axes; default a new figure.

    Returns:
        The Figure.
    """
    fig, ax = new_figure(axes, (8.0, 4.2))
    r = np.asarray(columns["r"]).reshape(shape) * 1e3
    z = np.asarray(columns["height"]).reshape(shape)
    pbar = np.asarray(columns["pbar_min"]).reshape(shape)
    mesh = ax.pcolormesh(r, z, pbar, shading="gouraud", cmap="magma")
    fig.colorbar(mesh, ax=ax, label=PBAR_LABEL)
    # the optimal axis projected on the (r, z) plane, at its true angle (the axes are not to
    # scale): short strokes on a coarse sub-grid; an azimuthal axis is a dot
    step_r, step_z = max(1, shape[0] // 16), max(1, shape[1] // 8)
    sub = (slice(None, None, step_r), slice(None, None, step_z))
    p1 = np.asarray(columns["p1"]).reshape(shape)[sub]
    p3 = np.asarray(columns["p3"]).reshape(shape)[sub]
    ax.quiver(r[sub], z[sub], p1, p3, angles="uv", pivot="middle", headwidth=0, headlength=0,
              headaxislength=0, color="c", alpha=0.9, scale=30, width=0.003)
    if height_least is not None:
        ax.axhline(height_least, color="k", ls="--", lw=0.8,
                   label=f"least negative at the outlet, z/h = {height_least:.3g}")
        ax.legend(loc="upper right", fontsize=8)
    ax.set_xlabel("r (mm)")
    ax.set_ylabel("z/h (0: mid-plane, 1: wall)")
    ax.set_ylim(0.0, 1.0)
    finish(fig, axes is None, title="Centre-gated disk: most negative fibre surface pressure\n"
           "(strokes: the fibre axis in the (r, z) plane at its true angle; dots: azimuthal)")
    return save(fig, path, DPI)


def trajectories_figure(paths, half_gap, path=None, *, axes=None):
    """Tip pressure and axis components of the fibres carried through the disk, against r.

    Args:
        paths: :class:`fenicsvoid.gated_disk.fibre_pressure.Trajectory` objects.
        half_gap: h, m (labels z/h).
        path: PNG file to write (None: not written).
        axes: two Axes, (pressure, axis); default a new figure.

    Returns:
        The Figure.
    """
    fig, (ax1, ax2) = new_axes(axes, (2, 1), (7.5, 6.5), sharex=True)
    for k, tr in enumerate(paths):
        colour = f"C{k % 10}"
        label = f"z/h = {tr.z / half_gap:.3g}"
        x = tr.r * 1e3
        if np.ptp(x) == 0.0:  # on a wall: not carried; the range it sweeps while turning
            lo, hi = tr.pbar_tip.min(), tr.pbar_tip.max()
            ax1.errorbar([x[0]], [0.5 * (lo + hi)], yerr=[[0.5 * (hi - lo)]], fmt="none",
                         ecolor=colour, capsize=4, label=f"{label} (not carried: the range "
                         "while it turns)")
            continue
        ax1.plot(x, tr.pbar_tip, color=colour, label=label)
        ax1.plot(x, tr.pbar_min, color=colour, ls=":", lw=0.9)
        for i, ls in ((0, "-"), (1, "--"), (2, ":")):
            ax2.plot(x, tr.direction[:, i], color=colour, ls=ls)
    ax1.set_ylabel(r"tip $(p-p_0)/(\mu\dot\gamma_c)$ (dotted: best orientation)")
    ax1.legend(loc="best", fontsize=8)
    ax2.set_ylabel(r"axis $p_1$ (—), $p_2$ (– –), $p_3$ (··)")
    ax2.set_xlabel("r (mm)")
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
    finish(fig, axes is None, title="Fibres carried from the gate: tip pressure and axis")
    return save(fig, path, DPI)
