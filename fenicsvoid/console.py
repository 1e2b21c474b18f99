# SPDX-License-Identifier: MIT
"""The command's console: which log records reach the terminal, and help text for a terminal.

Libraries log through the root logger. FFCx compiles each new form through setuptools, which
calls ``logging.basicConfig()`` and lowers the root logger to INFO while it builds: a first run
then printed every ``running build_ext`` and compiler line (44–124 lines per fresh cache).
:func:`configure` gives the root logger its handler first, so that ``basicConfig`` adds none,
and sets the level on the handler, where the root logger's level changes do not reach:
records below WARNING from other packages never print, whatever a library does to the
logger's level. ``--log FILE`` keeps every record (INFO and up, all packages) in a file.
"""

import logging
import re
import sys

__all__ = ["HEADLINES", "configure", "headline_lines", "plain"]

_HANDLER_NAME = "fenicsvoid-console"


def configure(*, quiet=False, log_file=None, stream=None):
    """Install the console handler on the root logger (idempotent).

    Args:
        quiet: only errors from other packages (warnings too otherwise).
        log_file: optional path: every record of INFO and above, with time and logger name.
        stream: the console stream (default ``sys.stderr``).

    Returns:
        The console handler.
    """
    root = logging.getLogger()
    for h in list(root.handlers):
        if h.get_name() in (_HANDLER_NAME, _HANDLER_NAME + "-file"):
            root.removeHandler(h)
            h.close()
    console = logging.StreamHandler(stream or sys.stderr)
    console.set_name(_HANDLER_NAME)
    console.setLevel(logging.ERROR if quiet else logging.WARNING)
    console.setFormatter(logging.Formatter("%(name)s: %(levelname)s: %(message)s"))
    root.addHandler(console)
    if log_file:
        fh = logging.FileHandler(log_file, encoding="utf-8")
        fh.set_name(_HANDLER_NAME + "-file")
        fh.setLevel(logging.INFO)
        fh.setFormatter(logging.Formatter("%(asctime)s %(name)s %(levelname)s: %(message)s"))
        root.addHandler(fh)
        root.setLevel(logging.INFO)  # the console handler still shows WARNING and up only
    return console


_ROLE = re.compile(r":(?:func|class|mod|meth|attr|data|exc):`~?([^`]+)`")


def plain(text):
    """Render a docstring's reST for a terminal: no ``literal`` marks or roles."""
    text = _ROLE.sub(lambda m: m.group(1), text)
    return text.replace("``", "")


HEADLINES = {
    "jeffery": ("period", "stall_angle", "p_tip_min", "p_surface_min", "p_opt_min"),
    "fibre": ("period", "p_tip_min", "p_min_extrapolated", "tip_pressure_relative_error",
              "dofs"),
    "orientation": ("eigenvalues", "angle_in_plane", "converged", "n_converged", "a_mean"),
    "rve": ("magnitudes", "density", "dofs"),
    "microct": ("volume_fractions", "void_count", "fraction_void_volume_at_fibre_tips",
                "fibre_count", "fibre_aspect_ratio_mean"),
    "deposition": ("bead_height", "swell_ratio", "pressure_drop", "mass_balance_error"),
    "multiscale": ("global_p_fibre_min", "critical_pressure", "global_margin_min",
                   "risk_fraction"),
}
"""Scene → the summary.json keys a run prints at its end, with their units (those it has)."""


def _format(value):
    """A summary value on one line: 4 significant digits, short lists and flat dicts."""
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int | float):
        return f"{value:.4g}"
    if isinstance(value, str):
        return value
    if isinstance(value, dict):
        parts = [f"{k} {_format(v)}" for k, v in value.items()
                 if v is not None and not isinstance(v, dict | list)]
        return ", ".join(parts) if parts else None
    if isinstance(value, list | tuple):
        flat = [v for v in value if isinstance(v, int | float) and not isinstance(v, bool)]
        if value and len(flat) == len(value) and len(flat) <= 6:
            return "[" + ", ".join(f"{v:.4g}" for v in flat) + "]"
    return None


def headline_lines(summary):
    """The lines a run prints at its end: its scene's :data:`HEADLINES` keys with units.

    Keys missing from the summary or None (e.g. no stall) are left out, as are values too
    large for a line (matrices: see ``summary.json``).

    Args:
        summary: the ``summary.json`` document.

    Returns:
        list of ``"key = value unit"`` strings.
    """
    units = summary.get("units", {})
    lines = []
    for key in HEADLINES.get(summary.get("scene"), ()):
        if summary.get(key) is None:
            continue
        text = _format(summary[key])
        if text is None:
            continue
        unit = units.get(key, "")
        lines.append(f"{key} = {text}" + (f" {unit}" if unit and unit != "-" else ""))
    return lines
