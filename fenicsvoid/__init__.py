# SPDX-License-Identifier: MIT
"""fenicsvoid: where micro-voids start in extrusion-deposited short-fibre composites.

Scenes (one package each): ``jeffery`` (analytic rigid spheroid in linear Newtonian flow),
``orientation``, ``fibre``, ``deposition``, ``multiscale``, ``rve``, ``microct``.
"""

__version__ = "0.1.0"

from fenicsvoid import logsetup as _logsetup

_logsetup.install()  # FFCx's and setuptools' import-time logging set-up is undone
