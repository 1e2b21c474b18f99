# SPDX-License-Identifier: MIT
"""Sphinx configuration: the API reference of fenicsvoid, built from its docstrings.

Build, warnings as errors:
``python -m sphinx -b html -W --keep-going -j 1 docs docs/_build/html``.
The per-module pages are generated at build time by autosummary into ``docs/generated/`` (not
committed) from the module lists in ``api.rst``.
"""

import sys
from pathlib import Path

# The package is installed in editable mode in .venv; the path also covers a plain checkout.
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import fenicsvoid  # noqa: E402

project = "fenicsvoid"
author = "fenicsvoid contributors"
copyright = "fenicsvoid contributors, MIT licence"
version = fenicsvoid.__version__
release = fenicsvoid.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
]

templates_path = ["_templates"]
exclude_patterns = ["_build"]
root_doc = "index"

# Google-style docstrings only.
napoleon_google_docstring = True
napoleon_numpy_docstring = False

# One page per module, written by autosummary into generated/ (see .gitignore); the templates
# are in _templates/autosummary/ (a package page holds its docstring only).
autosummary_generate = True
autosummary_imported_members = False

# Undocumented members are left out. The key is omitted rather than set to False: autodoc reads
# any value of a flag option as "on" (Sphinx 5.3), so ``"undoc-members": False`` would add every
# undocumented member, e.g. each dataclass field beside its entry in the class's ``Attributes:``
# section (a duplicate object description).
autodoc_default_options = {"members": True, "show-inheritance": True}
autodoc_member_order = "bysource"
autodoc_typehints = "signature"

# Roles to private or not-documented targets stay plain text.
nitpicky = False

html_theme = "alabaster"
html_title = f"fenicsvoid {release}"
html_theme_options = {"description": "Micro-voids in extrusion-deposited short-fibre composites"}


def _skip_namedtuple_aliases(app, what, name, obj, skip, options):
    """Leave out the generated ``Alias for field number N`` entries of NamedTuple fields.

    The fields are described by the ``Attributes:`` section of the class's docstring; autodoc's
    entries for the generated field accessors would describe each of them a second time.
    """
    if type(obj).__name__ == "_tuplegetter" and str(obj.__doc__).startswith("Alias for field"):
        return True
    return None


def setup(app):
    """Connect the member filter."""
    app.connect("autodoc-skip-member", _skip_namedtuple_aliases)
