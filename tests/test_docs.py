# SPDX-License-Identifier: MIT
"""The Sphinx API reference (docs/) builds from the docstrings with warnings as errors.

The build runs in a fresh interpreter without the ``OMPI_*``/``PMIX_*`` variables of a
surrounding ``mpirun`` (a child is an MPI singleton), on a copy of docs/ so that the autosummary
pages it generates stay out of the working tree.
"""

import os
import pkgutil
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import fenicsvoid

pytest.importorskip("sphinx")

REPO = Path(__file__).resolve().parents[1]
DOCS = REPO / "docs"


def _public_modules():
    """Every public module of the package (no component starting with an underscore)."""
    return sorted(info.name for info in pkgutil.walk_packages(fenicsvoid.__path__, "fenicsvoid.")
                  if not any(part.startswith("_") for part in info.name.split(".")))


def test_api_lists_every_public_module():
    listed = set(re.findall(r"^ {3}(fenicsvoid(?:\.\w+)+)$", (DOCS / "api.rst").read_text(),
                            re.MULTILINE))
    assert [name for name in _public_modules() if name not in listed] == []
    assert sorted(listed - set(_public_modules())) == []


@pytest.mark.skip_in_parallel
def test_docs_build_without_warnings(tmp_path):
    source = tmp_path / "docs"
    shutil.copytree(DOCS, source, ignore=shutil.ignore_patterns("_build", "generated"))
    out = tmp_path / "html"
    env = {k: v for k, v in os.environ.items() if not k.startswith(("OMPI_", "PMIX_"))}
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(REPO), env.get("PYTHONPATH")]))
    env["MPLBACKEND"] = "Agg"
    proc = subprocess.run(
        [sys.executable, "-m", "sphinx", "-b", "html", "-W", "--keep-going", "-j", "1", "-q",
         "-d", str(tmp_path / "doctrees"), str(source), str(out)],
        cwd=REPO, env=env, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-5000:]
    generated = out / "generated"
    page = (generated / "fenicsvoid.orientation.models.html").read_text(encoding="utf-8")
    assert "rate" in page
    assert 'id="fenicsvoid.orientation.models.model"' in page
    for module in ("fenicsvoid.cases", "fenicsvoid.jeffery.orbits", "fenicsvoid.microct.io",
                   "fenicsvoid.homogenization.mori_tanaka", "fenicsvoid.coupling.scene"):
        assert f'id="module-{module}"' in (generated / f"{module}.html").read_text("utf-8")
    # a package page holds its docstring only: the lazy re-exports are not described twice
    package = (generated / "fenicsvoid.orientation.html").read_text(encoding="utf-8")
    assert 'id="fenicsvoid.orientation.model"' not in package
    assert (out / "index.html").is_file()
