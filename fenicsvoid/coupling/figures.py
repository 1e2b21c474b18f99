# SPDX-License-Identifier: MIT
"""Figures of the multiscale scene (spec 07 §2.6, §4 Figs. 7.8–7.12, §8; issue 16).

:func:`write_figures` writes, from the scene's :class:`fenicsvoid.output.Result`:

* ``streamlines.png`` (:func:`streamlines_figure`): the streamlines over the flow, coloured by
  p_ψ (MPa);
* ``pressure_bounds.png`` (:func:`pressure_bounds_figure`): ΔP_min and ΔP_max against arc length
  on the feature streamlines ψ4, ψ10, ψ18 (as Figs. 7.8–7.12): mean, median and the min–max
  band over the initial angles, with the streamline's Zones 1–3 marked; a legend on every panel;
* ``risk_map.png`` (:func:`margin_map_figure`): the margin to nucleation ``p_tip − p_crit``
  (MPa, the worst initial angle at each node, :func:`fenicsvoid.coupling.pressure_bounds.
  node_margin`) along every streamline, on a diverging colormap centred at 0 (red: below
  p_crit), over the whole flow and, in a second panel, zoomed on the gap between the nozzle exit
  plane y = H_g and the substrate, x from −1.5 D to +2 D (the streamline minima lie there).

Inputs: ``result.data["figure"]`` holds ``lines`` (the streamlines that reached Γ5),
``jeffery`` (their Jeffery histories), ``fea`` (label → FEA history), ``feature`` (paper label →
label), ``by_label`` (label → streamline), ``critical_pressure`` (Pa gauge) and
``capillary_width`` (D, m); optionally ``histories`` (label → the history the summary uses, FEA
where it was run), used in preference to ``jeffery`` for the map and after ``fea`` for the
bounds, and ``gap`` (H_g, m). Without ``gap`` the exit plane is the height at which the
streamlines cross into the gap (their Zone 2, spec 07 §2.3); without either the zoom panel says
so. ``result.results["corner_points"]`` (the singular points, m), where present, is marked.

Choices: figures are :class:`matplotlib.figure.Figure` objects made without pyplot (no
backend is chosen here, no global figure state; the CLI sets the backend for interactive use).
Each figure function takes optional Axes (and ``path``: a PNG written when given, as in the
other scenes) and returns the Figure. The colour range of the map is
symmetric (0 is white, the two signs are comparable), ± the 99.5th percentile of ``|margin|`` over
the nodes: the corner singularities (spec 07 §1.7) would otherwise set it and wash out the rest.
"""

import numpy as np

from fenicsvoid.coupling import pressure_bounds as pb
from fenicsvoid.figures import new_figure, save

__all__ = ["margin_map_figure", "pressure_bounds_figure", "streamlines_figure",
           "write_figures"]

ZOOM_X = (-1.5, 2.0)
"""x range of the gap panel of the margin map, in units of D (nozzle axis x = 0)."""

ZOOM_STRETCH = 2.5
"""Vertical exaggeration of the gap panel (the gap is 3.5 D wide and 0.38 D high)."""

MARGIN_PERCENTILE = 99.5
"""The colour range of the margin map: ± this percentile of |p_tip − p_crit| over the nodes."""

DPI = 120
"""Resolution of the written PNG files."""


def _corners(ax, corners, scale=1e3):
    c = np.asarray(corners if corners is not None else (), dtype=float).reshape(-1, 2)
    if c.size:
        ax.plot(c[:, 0] * scale, c[:, 1] * scale, "kx", ms=6, mew=1.5,
                label="singular points (lips, contact point)")


def streamlines_figure(lines, *, ax=None, corners=None, path=None):
    """The streamlines over the flow, coloured by the macro pressure p_ψ (MPa).

    Args:
        lines: :class:`fenicsvoid.coupling.streamlines.Streamline` objects.
        ax: Axes to draw in (default: a new figure).
        path: PNG file to write (None: not written).
        corners: (k, 2) singular points, m, marked if given.

    Returns:
        The Figure.
    """
    from matplotlib.collections import LineCollection

    from fenicsvoid.figures import centred_norm

    fig, ax = new_figure(ax, (7, 6))
    lines = list(lines)
    if not lines:
        raise ValueError("lines: expected at least one streamline, found none")
    p = np.concatenate([ln.p for ln in lines]) * 1e-6
    norm = centred_norm(p)  # 0 white, 1–99 % of the samples: the lips are singular
    for ln in lines:
        xy = ln.x * 1e3
        seg = np.stack([xy[:-1], xy[1:]], axis=1)
        lc = LineCollection(seg, cmap="RdBu_r", norm=norm, lw=1.0)
        lc.set_array(0.5 * (ln.p[:-1] + ln.p[1:]) * 1e-6)
        ax.add_collection(lc)
    ax.autoscale()
    _corners(ax, corners)
    fig.colorbar(lc, ax=ax, label=r"$p_\psi$ (MPa, gauge)", extend="both")
    ax.plot([], [], color="0.4", lw=1, label=f"{len(lines)} streamlines (colour: $p_\\psi$)")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_title("streamlines")
    return save(fig, path, DPI)


def _bounds_history(fig_data, label):
    """The history of the bounds panel: FEA, then the chosen one, then Jeffery (or None)."""
    hist = fig_data.get("fea", {}).get(label)
    if hist is None:
        hist = (fig_data.get("histories") or {}).get(label)
    if hist is None:
        hist = next((h for h in fig_data.get("jeffery", ()) if h.label == label), None)
    return hist


def _zone_marks(ax, line):
    """Vertical lines at the arc length of Zones 1–3 of the streamline (spec 07 §2.3)."""
    for key, style in (("zone1", ":"), ("zone2", "-."), ("zone3", "--")):
        z = line.zones.get(key)
        if z is None:
            continue
        s = float(np.interp(z["t"], line.t, line.s)) * 1e3
        ax.axvline(s, color="0.4", lw=0.8, ls=style, label=key.replace("zone", "Zone "))


def pressure_bounds_figure(fig_data, *, axes=None, path=None):
    """ΔP_min / ΔP_max bounds against arc length on the feature streamlines (Figs. 7.8–7.12).

    Args:
        fig_data: ``result.data["figure"]`` (module docstring).
        axes: one Axes per feature streamline (default: a new figure, one row each).
        path: PNG file to write (None: not written).

    Returns:
        The Figure.
    """
    from matplotlib.figure import Figure

    feature = fig_data["feature"]
    if axes is None:
        fig = Figure(figsize=(9.5, 2.8 * len(feature)))
        axes = fig.subplots(len(feature), 1, sharex=True, squeeze=False)[:, 0]
    else:
        axes = np.atleast_1d(axes)
        fig = axes[0].figure
    for ax, (paper, label) in zip(axes, feature.items(), strict=True):
        hist = _bounds_history(fig_data, label)
        line = fig_data["by_label"].get(label)
        if hist is None or line is None:
            ax.plot([], [], " ", label=f"{paper} ({label}): not computed")
            ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7)
            continue
        s = line.s[hist.index] * 1e3
        for dp, name, color in ((hist.dp_min, "min", "C0"), (hist.dp_max, "max", "C3")):
            ax.fill_between(s, dp.min(axis=0) * 1e-6, dp.max(axis=0) * 1e-6, color=color,
                            alpha=0.25, lw=0, label=rf"$\Delta P_{{{name}}}$ min–max over "
                            r"$\theta_0$")
            ax.plot(s, dp.mean(axis=0) * 1e-6, color=color, lw=1,
                    label=rf"$\Delta P_{{{name}}}$ mean")
            ax.plot(s, np.median(dp, axis=0) * 1e-6, color=color, lw=1, ls="--",
                    label=rf"$\Delta P_{{{name}}}$ median")
        _zone_marks(ax, line)
        ax.axhline(0.0, color="k", lw=0.5)
        ax.set_ylabel(r"$\Delta P = p - p_\psi$ (MPa)")
        ax.set_title(f"{paper} ({label}, {hist.model}, {len(hist.theta0)} initial angles)",
                     fontsize=9)
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7)
    axes[-1].set_xlabel("arc length s (mm)")
    fig.tight_layout()
    return save(fig, path, DPI)


def _gap(fig_data):
    """H_g, m: ``fig_data["gap"]``, else the Zone-2 crossing height of the streamlines."""
    if fig_data.get("gap") is not None:
        return float(fig_data["gap"])
    ys = [ln.zones["zone2"]["x"][1] for ln in fig_data["lines"]
          if ln.zones.get("zone2") is not None]
    return float(np.median(ys)) if ys else None


def _margin_lines(ax, histories, critical_pressure, norm):
    from matplotlib.collections import LineCollection

    lc = None
    for hist in histories:
        m = pb.node_margin(hist, critical_pressure) * 1e-6
        xy = hist.x * 1e3
        seg = np.stack([xy[:-1], xy[1:]], axis=1)
        lc = LineCollection(seg, cmap="RdBu", norm=norm, lw=1.4)
        lc.set_array(np.minimum(m[:-1], m[1:]))
        ax.add_collection(lc)
    return lc


def margin_map_figure(histories, critical_pressure, *, capillary_width, gap=None, path=None,
                      corners=None, axes=None):
    """The margin to nucleation p_tip − p_crit over the nozzle and zoomed on the gap (MPa).

    Each streamline is drawn as segments coloured by the smaller of its end nodes' margins, the
    margin at a node being the minimum over the initial angles (the worst fibre). The colour
    range is ±:data:`MARGIN_PERCENTILE` of ``|margin|`` over all nodes, centred at 0; the few nodes
    beyond (the corner disks of spec 07 §1.7) saturate, shown by the colour bar's extensions.
    The gap panel exaggerates y by :data:`ZOOM_STRETCH`.

    Args:
        histories: fibre histories, one per streamline.
        critical_pressure: p_crit, Pa (macro gauge).
        capillary_width: D, m (the zoom range :data:`ZOOM_X`).
        gap: H_g, m (the exit plane; None: the gap panel says it is unknown).
        corners: (k, 2) singular points, m, marked if given.
        axes: two Axes, (whole flow, gap); default a new figure.
        path: PNG file to write (None: not written).

    Returns:
        The Figure.
    """
    from matplotlib.colors import CenteredNorm
    from matplotlib.figure import Figure

    histories = list(histories)
    if axes is None:
        fig = Figure(figsize=(10, 9.5), layout="constrained")
        axes = fig.subplots(2, 1, gridspec_kw={"height_ratios": (2.0, 1.0)})
    else:
        fig = axes[0].figure
    _, m = pb.margin_map(histories, critical_pressure)
    m = m * 1e-6
    half = float(np.percentile(np.abs(m), MARGIN_PERCENTILE)) if m.size else 0.0
    half = half if half > 0 else 1.0
    extend = ("min" if m.size and m.min() < -half else "neither", "max" if m.size and
              m.max() > half else "neither")
    extend = {("neither", "neither"): "neither", ("min", "neither"): "min",
              ("neither", "max"): "max", ("min", "max"): "both"}[extend]
    norm = CenteredNorm(vcenter=0.0, halfrange=half)
    pc = f"{critical_pressure * 1e-6:.4g} MPa"
    below = float(np.mean(m < 0)) if m.size else 0.0
    D = float(capillary_width)
    xr = np.array(ZOOM_X) * D * 1e3
    lc = None
    for k, ax in enumerate(axes):
        lc = _margin_lines(ax, histories, critical_pressure, norm)
        ax.plot([], [], color=(0.7, 0.1, 0.15), lw=1.6, label=r"$p_{tip} < p_{crit}$ (red)")
        ax.plot([], [], color=(0.1, 0.3, 0.6), lw=1.6, label=r"$p_{tip} > p_{crit}$ (blue)")
        _corners(ax, corners)
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("y (mm)")
        if k == 0:
            ax.autoscale()
            ax.set_aspect("equal")
            ax.set_title(f"margin $p_{{tip}} - p_{{crit}}$ (worst initial angle), $p_{{crit}}$ "
                         f"= {pc}: {below:.1%} of the nodes below", fontsize=10)
            if gap is not None:
                ax.plot([xr[0], xr[1], xr[1], xr[0], xr[0]],
                        [0, 0, gap * 1e3, gap * 1e3, 0], color="0.3", lw=0.8, ls="--",
                        label="gap panel")
            ax.legend(loc="upper right", fontsize=8)
            continue
        if gap is None:
            ax.set_title("gap: the exit-plane height is unknown (no streamline enters the "
                         "gap)", fontsize=10)
        else:
            ax.set_xlim(*xr)
            ax.set_ylim(0.0, gap * 1e3)
            ax.set_aspect(ZOOM_STRETCH)
            ax.set_title(f"gap: exit plane y = {gap * 1e3:.3g} mm to the substrate, x from "
                         f"{ZOOM_X[0]:g} D to {ZOOM_X[1]:g} D (y stretched {ZOOM_STRETCH:g}×)",
                         fontsize=10)
        ax.legend(loc="upper left", bbox_to_anchor=(0.0, -0.25), ncol=3, fontsize=8)
    if lc is not None:
        fig.colorbar(lc, ax=list(axes), extend=extend, shrink=0.6,
                     label=r"$p_{tip} - p_{crit}$ (MPa)")
    return save(fig, path, DPI)


def write_figures(folder, result):
    """Write ``streamlines.png``, ``pressure_bounds.png`` and ``risk_map.png`` (rank 0).

    Args:
        folder: a :class:`fenicsvoid.output.ResultsFolder` (or anything with ``file(name)``).
        result: the scene's :class:`fenicsvoid.output.Result` (module docstring).

    Returns:
        The paths written.
    """
    f = result.data["figure"]
    corners = result.results.get("corner_points")
    histories = f.get("histories")
    if histories:
        maps = [histories[ln.label] for ln in f["lines"] if ln.label in histories]
    else:
        maps = list(f["jeffery"])
    names = ("streamlines.png", "pressure_bounds.png", "risk_map.png")
    streamlines_figure(f["lines"], corners=corners, path=folder.file(names[0]))
    pressure_bounds_figure(f, path=folder.file(names[1]))
    margin_map_figure(maps, f["critical_pressure"], capillary_width=f["capillary_width"],
                      gap=_gap(f), corners=corners, path=folder.file(names[2]))
    return [folder.file(n) for n in names]
