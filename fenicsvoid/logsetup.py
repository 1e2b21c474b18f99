# SPDX-License-Identifier: MIT
"""Undo the logging set-up that FFCx and setuptools make when they are imported.

FFCx's ``__init__`` (0.5–0.7) calls ``logging.basicConfig()``: the root logger gets a stderr
handler. setuptools, which FFCx's JIT uses through cffi, configures the root logger on import
as well, and lowers its level to INFO around each build. Together, a script that compiles one
form into an empty cache printed every ``running build_ext`` and compiler line on stderr
(8 lines for the smallest form, 44–124 for a scene), although the script never asked for
logging.

:func:`install` adds an import hook (PEP 451) that runs once per module in :data:`MODULES`: it
lets the module import as usual, then removes the root handlers the import added and restores
the root logger's level. A program that configured logging itself keeps its handlers (the
import's ``basicConfig`` did nothing then); one that did not is left with Python's default
(warnings and errors on stderr), and can still call ``logging.basicConfig`` later. The
command's own console (:mod:`fenicsvoid.console`) is unaffected.

Left as it is: setuptools still lowers the root logger to INFO around each build, so a
program's own root handler without a level of its own shows the build lines; a level on the
handler keeps them out (as :func:`fenicsvoid.console.configure` does). The hook acts on
imports after ``import fenicsvoid``: a script that imports dolfinx first has FFCx's handler
already (import fenicsvoid first, or call :func:`fenicsvoid.console.configure`).
"""

import importlib.abc
import logging
import sys

__all__ = ["MODULES", "install"]

MODULES = ("ffcx", "setuptools")
"""The modules whose import-time logging set-up is undone."""


class _UndoImportLogging(importlib.abc.MetaPathFinder):
    """A finder that wraps the loader of :data:`MODULES`, then steps aside."""

    def find_spec(self, name, path=None, target=None):
        if name not in MODULES:
            return None
        for finder in sys.meta_path:
            if finder is self or not hasattr(finder, "find_spec"):
                continue
            spec = finder.find_spec(name, path, target)
            if spec is not None:
                break
        else:
            return None
        loader = spec.loader
        if loader is None or not hasattr(loader, "exec_module"):
            return spec
        run = loader.exec_module

        def exec_module(module):
            root = logging.getLogger()
            handlers, level = list(root.handlers), root.level
            try:
                run(module)
            finally:
                for handler in list(root.handlers):
                    if handler not in handlers:
                        root.removeHandler(handler)
                root.setLevel(level)

        loader.exec_module = exec_module  # this spec's own loader instance
        return spec


def install():
    """Add the hook to ``sys.meta_path`` (idempotent; nothing to do for a module imported)."""
    if not any(isinstance(f, _UndoImportLogging) for f in sys.meta_path):
        sys.meta_path.insert(0, _UndoImportLogging())
