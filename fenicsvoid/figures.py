# SPDX-License-Identifier: MIT
"""Shared helpers of the package's figure functions: Figures without pyplot, caller Axes.

Every figure function of the package draws on a :class:`matplotlib.figure.Figure` made directly:
it never selects a backend (``matplotlib.use``) and never imports pyplot, so it touches no global
figure state and needs no display (``Figure.savefig`` renders a PNG with Agg by itself). Each
takes optional Axes (``ax`` for one panel, ``axes`` for several, in the order it draws them) and
draws on them when given, returns the Figure it drew on, and writes a PNG only when given a
path. On a figure the caller made, the functions leave the layout and the figure title alone:
:func:`finish` calls ``suptitle`` and ``tight_layout`` only on figures the function created.
"""

import numpy as np

__all__ = ["centred_norm", "finish", "new_axes", "new_figure", "save"]


def new_figure(ax=None, figsize=None, *, projection=None, layout=None):
    """The Figure of the caller's ``ax``, or a new Figure with one Axes.

    Args:
        ax: the caller's Axes, or None for a new figure.
        figsize: size of a new figure, inches.
        projection: projection of the new Axes (``"3d"``); a given ``ax`` must have it.
        layout: layout engine of a new figure (e.g. ``"constrained"``).

    Returns:
        ``(figure, axes)``.

    Raises:
        ValueError: ``ax`` is not of the requested projection.
    """
    if ax is not None:
        if projection is not None and ax.name != projection:
            raise ValueError(f"ax: expected an Axes with projection {projection!r}, found a "
                             f"{ax.name!r} Axes")
        return ax.figure, ax
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout=layout)
    return fig, fig.add_subplot(projection=projection)


def new_axes(axes, shape, figsize=None, *, layout=None, **subplots_kw):
    """The Figure and Axes of a multi-panel figure: the caller's Axes, or a new grid.

    Args:
        axes: the caller's Axes (any sequence or array, taken in row-major order), or None.
        shape: ``(nrows, ncols)`` of a new grid; the number of Axes expected.
        figsize: size of a new figure, inches.
        layout: layout engine of a new figure.
        **subplots_kw: for :meth:`matplotlib.figure.Figure.subplots` (``sharex``, …) of a new
            grid.

    Returns:
        ``(figure, axes)``: the figure of the first Axes and the flat list of Axes.

    Raises:
        ValueError: the caller gave a different number of Axes.
    """
    n = int(np.prod(shape))
    if axes is None:
        from matplotlib.figure import Figure

        fig = Figure(figsize=figsize, layout=layout)
        return fig, list(fig.subplots(*shape, squeeze=False, **subplots_kw).ravel())
    flat = list(np.asarray(axes, dtype=object).ravel())
    if len(flat) != n:
        raise ValueError(f"axes: expected {n} Axes, found {len(flat)}")
    return flat[0].figure, flat


def finish(fig, owned, *, title=None, **tight_layout_kw):
    """Figure title and tight layout, on a figure the function created only.

    Args:
        fig: the Figure.
        owned: whether the figure function created it (no caller Axes).
        title: figure title (``suptitle``); None or empty: none.
        **tight_layout_kw: for :meth:`matplotlib.figure.Figure.tight_layout` (``rect``).
    """
    if not owned:
        return
    if title:
        fig.suptitle(title)
    fig.tight_layout(**tight_layout_kw)


def save(fig, path, dpi):
    """Write ``fig`` to ``path`` (a PNG) unless ``path`` is None.

    Args:
        fig: the Figure.
        path: file to write, or None.
        dpi: resolution.

    Returns:
        ``fig``.
    """
    if path is not None:
        fig.savefig(path, dpi=dpi)
    return fig


def centred_norm(values, *, percentiles=(1.0, 99.0)):
    """A colour norm with zero at the centre of a diverging map, over a robust range.

    Pressures near a singular corner reach values that would squeeze the rest of a field into
    one colour, and a plain diverging map puts its neutral colour mid-range, not at zero. The
    range here runs between two percentiles of the values (the colour bar should then be drawn
    with ``extend="both"``), and the two halves of the map are stretched separately
    (``TwoSlopeNorm``) so that zero is the neutral colour whatever the signs.

    Args:
        values: the data (NaN ignored).
        percentiles: the lower and upper percentile of the colour range.

    Returns:
        A :class:`matplotlib.colors.Normalize` (TwoSlopeNorm when the range spans zero).
    """
    from matplotlib import colors

    v = np.asarray(values, dtype=float)
    lo, hi = np.nanpercentile(v, percentiles)
    if not lo < hi:
        lo, hi = float(np.nanmin(v)), float(np.nanmax(v))
        if not lo < hi:
            lo, hi = lo - 1.0, hi + 1.0
    if lo < 0.0 < hi:
        return colors.TwoSlopeNorm(vcenter=0.0, vmin=lo, vmax=hi)
    return colors.Normalize(vmin=lo, vmax=hi)
