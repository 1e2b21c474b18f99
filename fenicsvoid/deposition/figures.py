# SPDX-License-Identifier: MIT
"""Figures of the deposition scene (matplotlib, Agg, rank 0).

* ``velocity.png``: |u| with streamlines (matplotlib ``streamplot`` on a sampled grid);
* ``shear_rate.png``: γ̇ (log colour scale: the lips are singular, spec 07 §1.7);
* ``pressure.png``: p;
* ``velocity_profiles.png``: the axial velocity across nozzle sections, with the developed
  Newtonian and power-law (n = 0.45) profiles at the same mean (spec 07 Fig. 7.1b; the
  computed curve is the case's rheology). The computed Newtonian-vs-shear-thinning comparison
  is drawn by ``scripts/bench_deposition.py``.

Lengths are shown in mm, speeds in mm/s.
"""

import numpy as np


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _outline(ax, data):
    for pts in data["surfaces"]:
        ax.plot(pts[:, 0], pts[:, 1], "w-", lw=0.8)


def field_figures(data, folder):
    """Write velocity.png, shear_rate.png and pressure.png into a results folder."""
    from matplotlib import colors
    from matplotlib.tri import Triangulation

    plt = _pyplot()
    X, T = data["x"], data["tri"]
    tri = Triangulation(X[:, 0], X[:, 1], T)
    speed = np.linalg.norm(data["u"], axis=1)
    xs, ys, gu, gv = data["grid"]
    nz = data["nozzle"]
    window = (-nz["capillary_width"], nz["capillary_width"] / 2 + nz["bead_length"], 0.0,
              nz["gap"] + nz["capillary_length"])
    items = [("velocity.png", speed, "|u| (mm/s)", None),
             ("shear_rate.png", np.maximum(data["rate"], 1e-3), r"$\dot\gamma$ (1/s)", "log"),
             ("pressure.png", data["p"] * 1e-6, "p (MPa)", None)]
    for name, values, label, scale in items:
        fig, ax = plt.subplots(figsize=(11, 4.2))
        norm = colors.LogNorm(vmin=max(values.min(), 1e-2), vmax=values.max()) \
            if scale == "log" else None
        cs = ax.tripcolor(tri, values, shading="gouraud", cmap="viridis", norm=norm)
        fig.colorbar(cs, ax=ax, label=label)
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
        fig.tight_layout()
        fig.savefig(folder.file(name), dpi=130)
        plt.close(fig)


def profile_figure(data, path, *, others=()):
    """Axial velocity across nozzle sections (computed) with developed reference profiles.

    Args:
        data: the scene's figure data (``sections``, ``nozzle``, ``inlet_speed``, ``model``).
        path: PNG file.
        others: extra (label, sections) pairs to overlay (e.g. a Newtonian run).
    """
    from fenicsvoid.deposition import stokes

    plt = _pyplot()
    nz = data["nozzle"]
    Q = data["inlet_speed"] * nz["inlet_width"]
    fig, axes = plt.subplots(1, len(data["sections"]), figsize=(13, 3.6), sharey=False)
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
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("−v (mm/s)")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
