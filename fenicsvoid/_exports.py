# SPDX-License-Identifier: MIT
"""Lazy package-level re-exports (PEP 562), shared by the subpackages' ``__init__`` files.

Importing a subpackage imports none of its submodules, hence none of dolfinx, petsc4py, gmsh,
dask or matplotlib; a public name is imported from its submodule on first use.
"""

import importlib
import sys

__all__ = ["lazy_exports"]


def lazy_exports(package, modules, submodules):
    """``__all__``, the name → submodule map, ``__getattr__`` and ``__dir__`` of a package.

    Args:
        package: the package's ``__name__``.
        modules: submodule → the public names it exports at package level.
        submodules: every submodule, also imported on first attribute access.

    Returns:
        ``(__all__, exports, __getattr__, __dir__)``.

    Raises:
        ImportError: a name listed under two submodules, or a name that is also a submodule's
            (never shadowed silently).
    """
    exports = {name: module for module, names in modules.items() for name in names}
    if len(exports) != sum(map(len, modules.values())):
        raise ImportError(f"{package}: a public name is listed under two submodules")
    shadowed = sorted(set(exports) & set(submodules))
    if shadowed:  # importing the submodule would rebind the package attribute to it
        raise ImportError(f"{package}: public names that are also submodules: {shadowed}")
    names = sorted(exports)

    def __getattr__(name):
        """A public name or a submodule, imported on first use (PEP 562)."""
        module = exports.get(name)
        if module is not None:
            value = getattr(importlib.import_module(f"{package}.{module}"), name)
            vars(sys.modules[package])[name] = value  # later lookups skip __getattr__
            return value
        if name in submodules:
            return importlib.import_module(f"{package}.{name}")
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    def __dir__():
        """The public names, the submodules and the module's globals, sorted."""
        return sorted({*names, *submodules, *vars(sys.modules[package])})

    return names, exports, __getattr__, __dir__
