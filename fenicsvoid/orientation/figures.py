# SPDX-License-Identifier: MIT
"""Figures of the orientation scene: the transient against Newton, and a field's steady states.

Each function draws on a :class:`matplotlib.figure.Figure` made without pyplot
(:mod:`fenicsvoid.figures`), on the caller's Axes when given, and returns the Figure.
"""

import numpy as np

__all__ = ["history_figure", "points_figure"]

_PAIRS = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))


def history_figure(history, path=None, *, title="", ax=None):
    """a_ij(t) of the transient (solid) approaching the Newton steady values (dashed).

    Drawn on a :class:`matplotlib.figure.Figure` made without pyplot (:mod:`fenicsvoid.figures`).

    Args:
        history: the scene's history columns (t, a11 … a33) and ``_newton`` (3, 3).
        path: PNG file to write (None: not written).
        title: axes title.
        ax: Axes to draw in (default: a new figure).

    Returns:
        The Figure.
    """
    from fenicsvoid.figures import finish, new_figure, save

    owned = ax is None
    fig, ax = new_figure(ax, (7.5, 4.8))
    t = np.asarray(history["t"])
    an = history["_newton"]
    for n, (i, j) in enumerate(_PAIRS):
        key = f"a{i + 1}{j + 1}"
        color = f"C{n}"
        ax.plot(t, history[key], color=color, label=f"$a_{{{i + 1}{j + 1}}}$")
        ax.axhline(an[i, j], color=color, ls="--", lw=0.8)
    ax.set_xscale("symlog", linthresh=max(t[-1] * 1e-3, 1e-12))
    ax.set_xlim(0.0, max(t[-1], 1e-12))
    ax.set_xlabel("t (s)")
    ax.set_ylabel("orientation tensor component")
    ax.set_title(title or "transient (solid) and Newton steady state (dashed)")
    ax.legend(loc="best", ncol=3)
    ax.grid(alpha=0.3)
    finish(fig, owned)
    return save(fig, path, 120)


def points_figure(points, path=None, *, title="", axes=None):
    """The steady states of a field (``L_file``), one point per material point.

    Top: the eigenvalues λ1 ≥ λ2 ≥ λ3 of each steady a (1 = aligned, 1/3 = isotropic).
    Bottom: the largest real part of the Jacobian's eigenvalues (< 0: a stable steady state),
    with the points that did not converge marked and named by their status
    (:data:`fenicsvoid.orientation.newton.STATUSES`).

    Args:
        points: the columns of ``points.csv`` (``point``, ``lambda1..3``, ``growth_rate``,
            ``status_code``).
        path: PNG file to write (None: not written).
        title: figure title (a new figure only).
        axes: two Axes (eigenvalues, growth rate); default a new figure.

    Returns:
        The Figure.
    """
    from fenicsvoid.figures import finish, new_axes, save
    from fenicsvoid.orientation.newton import STATUSES

    owned = axes is None
    fig, (top, bottom) = new_axes(axes, (2, 1), (8.0, 6.0), sharex=True)
    x = np.asarray(points["point"])
    marker = "o" if len(x) <= 200 else "."
    for k in (1, 2, 3):
        top.plot(x, points[f"lambda{k}"], marker, ms=3, ls="none", color=f"C{k - 1}",
                 label=f"$\\lambda_{k}$")
    top.axhline(1.0 / 3.0, color="0.5", lw=0.8, ls=":", label="isotropic (1/3)")
    top.set_ylim(-0.02, 1.22)  # room for the legend above the aligned limit
    top.set_yticks(np.linspace(0.0, 1.0, 6))
    top.set_xlabel("point")
    top.set_ylabel("eigenvalue of steady a")
    top.legend(loc="upper center", ncol=4)
    top.grid(alpha=0.3)
    rate = np.asarray(points["growth_rate"], float)
    code = np.asarray(points["status_code"]).astype(int)
    ok = code == STATUSES.index("converged")
    bottom.plot(x[ok], rate[ok], marker, ms=3, ls="none", color="C0", label="converged")
    for c in sorted(set(code[~ok].tolist())):
        sel = code == c
        shown = np.where(np.isfinite(rate[sel]), rate[sel], 0.0)
        bottom.plot(x[sel], shown, "x", color="C3" if c != 1 else "C1",
                    label=f"{STATUSES[c]} ({int(sel.sum())})")
    bottom.axhline(0.0, color="k", lw=0.8)
    bottom.set_yscale("symlog", linthresh=max(float(np.nanmax(np.abs(rate))) * 1e-3, 1e-12)
                      if np.isfinite(rate).any() and np.nanmax(np.abs(rate)) > 0 else 1.0)
    bottom.set_xlabel("point")
    bottom.set_ylabel("growth rate (1/s)")
    bottom.legend(loc="best")
    bottom.grid(alpha=0.3)
    if owned:
        top.set_title("steady orientation at each point (growth rate < 0: stable)")
    finish(fig, owned, title=title)
    return save(fig, path, 120)
