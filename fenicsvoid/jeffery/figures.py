# SPDX-License-Identifier: MIT
"""Figures of the Jeffery scene: orbit and pressure histories, surface pressure at the minimum.

The figures are :class:`matplotlib.figure.Figure` objects made without pyplot
(:mod:`fenicsvoid.figures`); each function takes optional Axes, returns the Figure and writes a
PNG when given a path. The 3D surface picture written to a file uses pyvista off-screen when it
can render (OSMesa/EGL without a display), and falls back to matplotlib's 3D axes otherwise; the
fallback is reported on stdout.
"""

import numpy as np

from fenicsvoid import viz
from fenicsvoid.figures import finish, new_axes, new_figure, save
from fenicsvoid.jeffery import pressure

DPI = 130
"""Resolution of the written PNG files."""

PBAR_LABEL = r"$(p-p_0)/(\mu\dot\gamma_c)$"
"""Axis and colour-bar label of the normalised pressure."""


def history_figure(history, path=None, *, stall_angle=None, axes=None):
    """Euler angles and normalised surface-pressure extremes against time.

    Args:
        history: the scene's history columns (t, phi, theta, psi, pbar_tip, pbar_min, pbar_max).
        path: PNG file to write (None: not written).
        stall_angle: φ_s (rad), drawn as a dashed line when the particle stalls.
        axes: two Axes, (angles, pressures); default a new figure.

    Returns:
        The Figure.
    """
    fig, (ax1, ax2) = new_axes(axes, (2, 1), (7.5, 6.5), sharex=True)
    t = np.asarray(history["t"])
    for key, label in (("phi", r"$\phi$"), ("theta", r"$\theta$"), ("psi", r"$\psi$")):
        ax1.plot(t, history[key], label=label)
    if stall_angle is not None:
        ax1.axhline(stall_angle, color="k", ls="--", lw=0.8, label=r"$\phi_s$")
    ax1.set_ylabel("Euler angle (rad)")
    ax1.legend(loc="best", ncol=4)
    ax2.plot(t, history["pbar_tip"], label="tip")
    ax2.plot(t, history["pbar_min"], label="surface min")
    ax2.plot(t, history["pbar_max"], label="surface max")
    ax2.set_ylabel(r"$(p - p_0)/(\mu \dot\gamma_c)$")
    ax2.legend(loc="best", ncol=3)
    for ax in (ax1, ax2):
        ax.set_xlabel("t (s)")
        ax.grid(alpha=0.3)
    finish(fig, axes is None, title="Jeffery orbit and surface pressure")
    return save(fig, path, DPI)


def _ellipsoid_grid(axes, n_u=121, n_v=61):
    """Surface points of an ellipsoid on a (u, v) grid, shape (n_v, n_u, 3) and flattened."""
    u = np.linspace(0.0, 2.0 * np.pi, n_u)
    v = np.linspace(0.0, np.pi, n_v)
    uu, vv = np.meshgrid(u, v)
    X = np.stack([axes[0] * np.cos(vv), axes[1] * np.sin(vv) * np.cos(uu),
                  axes[2] * np.sin(vv) * np.sin(uu)], axis=-1)
    return X


def surface_pressure_figure(snapshot, path=None, *, axes=None):
    """Surface pressure on the particle at the instant of the run's minimum.

    A planar particle is drawn by :func:`_ellipse_figure` (two panels). A 3D one written to a
    file without caller Axes is drawn by pyvista when it can render (then no Figure exists and
    None is returned); otherwise, and always with ``axes`` or without ``path``, by
    :func:`_matplotlib_surface` on a 3D Axes.

    Args:
        snapshot: dict with ``L_loc``, ``axes`` (m), ``viscosity``, ``scale`` (μ γ̇_c, Pa),
            ``planar``, ``integral_upper`` and ``t``.
        path: PNG file to write (None: not written).
        axes: planar: two Axes, (the ellipse coloured by the pressure, the pressure against the
            parametric angle); 3D: one Axes with ``projection="3d"`` (bare or in a sequence);
            default a new figure.

    Returns:
        The Figure, or None when pyvista drew the picture into ``path``.
    """
    semi = np.asarray(snapshot["axes"])
    b = semi[1]
    if snapshot["planar"]:
        return _ellipse_figure(snapshot, semi, path, axes=axes)
    X = _ellipsoid_grid(semi)
    pts = X.reshape(-1, 3)
    # project round-off back onto the surface
    pts = pts / np.sqrt(np.sum((pts / semi) ** 2, axis=-1, keepdims=True))
    pbar = pressure.surface_pressure(pts, snapshot["L_loc"], semi,
                                     viscosity=snapshot["viscosity"],
                                     integral_upper=snapshot["integral_upper"]) / snapshot["scale"]
    title = f"(p - p0)/(mu gamma_c) at t = {snapshot['t']:.3g} s, particle frame, units of b"
    grid, values = X / b, pbar.reshape(X.shape[:2])
    if axes is None and path is not None:
        if viz.render_surface(grid, values, path, title=title, scalar_label="pbar"):
            return None
        print("fenicsvoid: pyvista could not render; surface figure drawn with matplotlib",
              flush=True)
    ax = None
    if axes is not None:
        (ax,) = np.asarray(axes, dtype=object).ravel()
    return _matplotlib_surface(grid, values, title, path, ax=ax)


def _matplotlib_surface(X, values, title, path=None, *, ax=None):
    """The surface coloured by the pressure on a 3D Axes (``ax``: default a new figure)."""
    from matplotlib import cm, colors

    fig, ax = new_figure(ax, (9, 5), projection="3d")
    norm = colors.Normalize(values.min(), values.max())
    ax.plot_surface(X[..., 0], X[..., 1], X[..., 2], facecolors=cm.coolwarm(norm(values)),
                    rstride=1, cstride=1, linewidth=0, antialiased=False, shade=False)
    ax.set_box_aspect(np.ptp(X.reshape(-1, 3), axis=0))
    fig.colorbar(cm.ScalarMappable(norm=norm, cmap="coolwarm"), ax=ax, shrink=0.6,
                 label=PBAR_LABEL)
    ax.set_xlabel("x1 / b (particle axis)")
    ax.set_ylabel("x2 / b")
    ax.set_zlabel("x3 / b")
    ax.set_title(title, fontsize=9)
    return save(fig, path, DPI)


def _ellipse_figure(snapshot, semi, path=None, *, axes=None):
    """The planar particle's pressure: ellipse map and profile (``axes``: two, or None)."""
    fig, (ax1, ax2) = new_axes(axes, (1, 2), (11, 4))
    s = np.linspace(0.0, 2.0 * np.pi, 721)
    pts = np.stack([semi[0] * np.cos(s), semi[1] * np.sin(s)], axis=-1)
    pbar = pressure.ellipse_surface_pressure(pts, snapshot["L_loc"], semi,
                                             viscosity=snapshot["viscosity"]) / snapshot["scale"]
    sc = ax1.scatter(pts[:, 0] / semi[1], pts[:, 1] / semi[1], c=pbar, cmap="coolwarm", s=6)
    ax1.set_aspect("equal")
    ax1.set_xlabel("x1 / b (particle axis)")
    ax1.set_ylabel("x2 / b")
    fig.colorbar(sc, ax=ax1, label=PBAR_LABEL)
    ax2.plot(s, pbar)
    ax2.set_xlabel("parametric angle s (rad), tip at 0 and pi")
    ax2.set_ylabel(PBAR_LABEL)
    ax2.grid(alpha=0.3)
    finish(fig, axes is None, title=f"2D ellipse surface pressure at t = {snapshot['t']:.3g} s")
    return save(fig, path, DPI)
