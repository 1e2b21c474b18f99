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

__all__ = ["configure", "plain"]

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
