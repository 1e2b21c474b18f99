# SPDX-License-Identifier: MIT
"""Figures of the fibre scene: histories against Jeffery, pressure around the particle.

The 2D field and the 3D surface pressure are drawn with matplotlib on rank 0, on
:class:`matplotlib.figure.Figure` objects made without pyplot (:mod:`fenicsvoid.figures`):
each function takes optional Axes, returns the Figure and writes a PNG when given a path.
"""

import numpy as np

from fenicsvoid.figures import finish, new_axes, new_figure, save

DPI = 130
"""Resolution of the written PNG files."""


def history_figure(history, path=None, *, stall_angle=None, axes=None):
    """Angles, φ̇ and normalised surface-pressure extremes against time, with Jeffery's values.

    Args:
        history: the scene's history columns.
        path: PNG file to write (None: not written).
        stall_angle: φ_s (rad), drawn dashed when the particle stalls.
        axes: three Axes, (angles, φ̇, pressures); default a new figure.

    Returns:
        The Figure.
    """
    fig, (ax1, ax2, ax3) = new_axes(axes, (3, 1), (7.5, 8.5), sharex=True)
    t = np.asarray(history["t"])
    for key, label in (("phi", r"$\phi$"), ("theta", r"$\theta$"), ("psi", r"$\psi$")):
        ax1.plot(t, history[key], label=label)
    if stall_angle is not None:
        ax1.axhline(stall_angle, color="k", ls="--", lw=0.8, label=r"$\phi_s$")
    ax1.set_ylabel("Euler angle (rad)")
    ax1.legend(loc="best", ncol=4)
    ax2.plot(t, history["phi_rate"], label="FEA")
    if "jeffery_phi_rate" in history:
        ax2.plot(t, history["jeffery_phi_rate"], "k--", lw=0.8, label="Jeffery")
    ax2.set_ylabel(r"$\dot\phi$ (rad/s)")
    ax2.legend(loc="best")
    ax3.plot(t, history["pbar_tip"], label="tip")
    ax3.plot(t, history["pbar_min"], label="surface min")
    ax3.plot(t, history["pbar_max"], label="surface max")
    if "jeffery_pbar_tip" in history:
        ax3.plot(t, history["jeffery_pbar_tip"], "k--", lw=0.8, label="Jeffery tip")
    ax3.set_ylabel(r"$(p - p_0)/(\mu_{ref} \dot\gamma_c)$")
    ax3.legend(loc="best", ncol=3)
    for ax in (ax1, ax2, ax3):
        ax.set_xlabel("t (s)")
        ax.grid(alpha=0.3)
    finish(fig, axes is None, title="FEA orbit and surface pressure")
    return save(fig, path, DPI)


def pressure_figure(data, path=None, *, ax=None):
    """Pressure around the particle (2D) or on its surface (3D) at the instant of the minimum.

    Args:
        data: dict with ``field`` (2D: points (N, 2) m, p (N,) Pa) or ``surface`` (3D: points
            (N, 3) m, p (N,) Pa), ``scale`` (Pa), ``axes`` (a, b) m, ``t`` (s) and optionally
            ``outline`` (2D: the particle's boundary points (n, 2) m; default the ellipse).
        path: PNG file to write (None: not written).
        ax: Axes to draw in (default: a new figure).

    Returns:
        The Figure.
    """
    import matplotlib.tri as mtri

    owned = ax is None
    fig, ax = new_figure(ax, (8, 4.5))
    a, b = data["axes"]
    if "field" in data:
        x, p = data["field"]
        keep = np.max(np.abs(x), axis=1) < 2.0 * a
        x, p = x[keep], p[keep] / data["scale"]
        from matplotlib.path import Path

        outline = data.get("outline")
        if outline is None:
            s = np.linspace(0, 2 * np.pi, 400)
            outline = np.column_stack([a * np.cos(s), b * np.sin(s)])
        tri = mtri.Triangulation(x[:, 0], x[:, 1])
        centres = x[tri.triangles].mean(axis=1)
        tri.set_mask(Path(outline).contains_points(centres))
        lim = np.percentile(np.abs(p), 99.5)
        cs = ax.tricontourf(tri, p, levels=41, cmap="coolwarm", vmin=-lim, vmax=lim)
        ax.fill(outline[:, 0], outline[:, 1], color="0.7")
        ax.set_aspect("equal")
        ax.set_xlim(-1.6 * a, 1.6 * a)
        ax.set_ylim(-0.8 * a, 0.8 * a)
        fig.colorbar(cs, ax=ax, label=r"$(p - p_0)/(\mu_{ref}\dot\gamma_c)$")
        ax.set_xlabel("x1 (m, particle frame)")
        ax.set_ylabel("x2 (m)")
    else:
        # the surface unrolled: axial position against the azimuth about the particle axis
        x, p = data["surface"]
        s1 = x[:, 0] / a
        radius = np.hypot(x[:, 1], x[:, 2])
        azimuth = np.degrees(np.arctan2(x[:, 2], x[:, 1]))
        # periodic in the azimuth: copies of a band on either side close the seam
        band = np.abs(azimuth) > 150.0
        s1 = np.concatenate([s1, s1[band]])
        radius = np.concatenate([radius, radius[band]])
        azimuth = np.concatenate([azimuth, azimuth[band] - 360.0 * np.sign(azimuth[band])])
        p = np.concatenate([p, p[band]]) / data["scale"]
        # triangulated on the unrolled surface (arc length r·azimuth), drawn against the angle
        unrolled = mtri.Triangulation(s1 * a, radius * np.radians(azimuth))
        tri = mtri.Triangulation(s1, azimuth, unrolled.triangles)
        lim = np.abs(p).max()
        cs = ax.tricontourf(tri, p, levels=41, cmap="coolwarm", vmin=-lim, vmax=lim)
        ax.set_xlim(-1.0, 1.0)
        ax.set_ylim(-180.0, 180.0)
        ax.set_xlabel("x1 / a (particle frame; tips at ±1)")
        ax.set_ylabel("azimuth about x1 from x2 (deg)")
        fig.colorbar(cs, ax=ax, label=r"$(p - p_0)/(\mu_{ref}\dot\gamma_c)$")
    ax.set_title(f"pressure at t = {data['t']:.3g} s (surface minimum)")
    finish(fig, owned)
    return save(fig, path, DPI)
