# SPDX-License-Identifier: MIT
"""The command's console: which log records reach the terminal, and help text for a terminal.

Libraries log through the root logger. FFCx compiles each new form through setuptools, which
calls ``logging.basicConfig()`` and lowers the root logger to INFO while it builds: a first run
then printed every ``running build_ext`` and compiler line (44–124 lines per fresh cache).
:func:`configure` gives the root logger its handler first, so that ``basicConfig`` adds none,
and sets the level on the handler, where the root logger's level changes do not reach:
records below WARNING from other packages never print, whatever a library does to the
logger's level. ``--log FILE`` keeps every record (INFO and up, all packages) in a file.

fenicsvoid's own progress (:mod:`fenicsvoid.progress`: stages, their wall time, steps) goes
through the ``fenicsvoid`` logger at INFO and prints on rank 0 as ``fenicsvoid: ...`` on stderr;
``-q`` leaves warnings and errors only, ``-v`` adds fenicsvoid's debug records and ``-vv``
other packages' INFO records (the JIT's compiler lines among them). Results (the banner, the
headline values, where the results are) go to stdout.
"""

import contextlib
import logging
import re
import sys

__all__ = ["HEADLINES", "configure", "headline_lines", "plain", "shows_progress"]

_HANDLER_NAME = "fenicsvoid-console"

_LEVELS = {  # verbosity → (fenicsvoid's records, other packages' records) shown on the console
    -1: (logging.WARNING, logging.ERROR),
    0: (logging.INFO, logging.WARNING),
    1: (logging.DEBUG, logging.WARNING),
    2: (logging.DEBUG, logging.INFO),
}


def _rank():
    """This process's MPI rank if mpi4py is initialised (no MPI import here), else 0."""
    mpi = sys.modules.get("mpi4py.MPI")
    if mpi is not None:
        with contextlib.suppress(Exception):
            return mpi.COMM_WORLD.rank
    return 0


class _Levels(logging.Filter):
    """Console records: fenicsvoid's from ``own`` up, other packages' from ``other`` up.

    Below WARNING only rank 0 speaks (progress lines would repeat once per rank).
    """

    def __init__(self, own, other):
        super().__init__()
        self.own, self.other = own, other

    def filter(self, record):
        mine = record.name == "fenicsvoid" or record.name.startswith("fenicsvoid.")
        if record.levelno < (self.own if mine else self.other):
            return False
        return record.levelno >= logging.WARNING or _rank() == 0


class _Console(logging.StreamHandler):
    """A stream handler that writes to the current ``sys.stderr`` unless given a stream.

    A progress bar or a test may have replaced ``sys.stderr`` since the handler was made.
    """

    def __init__(self, stream=None):
        super().__init__(stream)
        self._fixed = stream

    @property
    def stream(self):
        return self._fixed if self._fixed is not None else sys.stderr

    @stream.setter
    def stream(self, value):
        self._fixed = value


def configure(*, quiet=False, verbose=0, log_file=None, stream=None):
    """Install the console handler on the root logger (idempotent).

    Args:
        quiet: warnings and errors of fenicsvoid only, errors of other packages (``-q``).
        verbose: 0: fenicsvoid's progress (INFO) and other packages' warnings; 1 (``-v``):
            fenicsvoid's debug records too; 2 (``-vv``): other packages' INFO records too.
        log_file: optional path: every record of INFO and above (DEBUG with ``verbose``),
            with time and logger name.
        stream: the console stream (default: the current ``sys.stderr``).

    Returns:
        The console handler.
    """
    root = logging.getLogger()
    for h in list(root.handlers):
        if h.get_name() in (_HANDLER_NAME, _HANDLER_NAME + "-file"):
            root.removeHandler(h)
            h.close()
    own, other = _LEVELS[-1 if quiet else min(max(int(verbose), 0), 2)]
    console = _Console(stream)
    console.set_name(_HANDLER_NAME)
    console.addFilter(_Levels(own, other))
    console.setFormatter(_Format())
    root.addHandler(console)
    project = logging.getLogger("fenicsvoid")
    project.setLevel(logging.DEBUG if verbose or log_file else own)
    if log_file:
        fh = logging.FileHandler(log_file, encoding="utf-8")
        fh.set_name(_HANDLER_NAME + "-file")
        fh.setLevel(logging.DEBUG if verbose else logging.INFO)
        fh.setFormatter(logging.Formatter("%(asctime)s %(name)s %(levelname)s: %(message)s"))
        root.addHandler(fh)
        root.setLevel(logging.INFO)  # the console handler's filter still decides what it shows
    return console


class _Format(logging.Formatter):
    """``fenicsvoid: message`` for the project's progress; ``name: LEVEL: message`` else."""

    def format(self, record):
        if record.levelno == logging.INFO and record.name.split(".")[0] == "fenicsvoid":
            return f"fenicsvoid: {record.getMessage()}"
        return f"{record.name}: {record.levelname}: {record.getMessage()}" + (
            "\n" + self.formatException(record.exc_info) if record.exc_info else "")


def shows_progress():
    """Whether the console shows fenicsvoid's INFO records on this rank (progress bars)."""
    for h in logging.getLogger().handlers:
        if h.get_name() == _HANDLER_NAME:
            levels = next((f for f in h.filters if isinstance(f, _Levels)), None)
            return levels is not None and levels.own <= logging.INFO and _rank() == 0
    return False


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
    "gated_disk": ("pbar_min_heights", "pbar_min_global", "pbar_min_least", "height_least"),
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
