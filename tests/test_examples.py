# SPDX-License-Identifier: MIT
"""The literate examples in ``examples/``: each is a jupytext percent script that runs.

Every ``examples/*.py`` is parsed (both ranks): it opens with a markdown cell, holds code
cells, names the figures it writes in a module-level ``FIGURES`` list, and leaves the
Matplotlib backend alone. It is then run as a script in a fresh interpreter on rank 0 only
(an MPI singleton: the ``OMPI_*``/``PMIX_*`` variables of the suite's own ``mpirun`` are
removed), with ``MPLBACKEND=Agg`` and ``FENICSVOID_EXAMPLE_OUT`` in pytest's temporary folder,
which is also its working folder. The outcome is broadcast, so every rank asserts the same:
exit status 0, the promised figures written, nothing else written beside the output folder.
The examples under ``mpirun -n 2`` are run by hand (examples/README.md): a test does not start
an ``mpirun`` of its own.
"""

import ast
import os
import subprocess
import sys
import time
from pathlib import Path

from mpi4py import MPI

import pytest

EXAMPLES = sorted((Path(__file__).resolve().parent.parent / "examples").glob("*.py"))
TIMEOUT = 900  # s per example; each takes seconds to half a minute (examples/README.md)
MIN_PNG_BYTES = 5_000  # an empty Matplotlib canvas at these sizes is smaller


def _cells(text):
    """The kinds of the percent-format cells of a script, in order ("markdown" or "code").

    Lines before the first cell marker make a code cell of their own (as jupytext reads them).
    """
    kinds = []
    for line in text.splitlines():
        if line == "# %%" or line.startswith("# %% "):
            kinds.append("markdown" if line.startswith("# %% [markdown]") else "code")
        elif not kinds and line.strip():
            kinds.append("code")
    return kinds


def _figures(tree):
    """The module-level ``FIGURES = [...]`` of an example, or None."""
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(
                isinstance(t, ast.Name) and t.id == "FIGURES" for t in node.targets):
            return ast.literal_eval(node.value)
    return None


def test_there_is_an_example_per_scene():
    assert {p.stem for p in EXAMPLES} >= {
        "jeffery_orbit", "orientation_steady_state", "fibre_in_shear_2d", "rve_homogenisation",
        "microct_synthetic_bead", "deposition_free_surface", "multiscale_void_risk"}


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_example_is_a_literate_script(path):
    text = path.read_text(encoding="utf-8")
    kinds = _cells(text)
    assert kinds and kinds[0] == "markdown", "the first cell is the markdown introduction"
    assert "markdown" in kinds and "code" in kinds
    figures = _figures(ast.parse(text))
    assert figures and all(isinstance(f, str) and f.endswith(".png") for f in figures)
    assert "matplotlib.use" not in text and "pyplot" not in text
    assert "FENICSVOID_EXAMPLE_OUT" in text


def _run(path, folder):
    """Run one example in ``folder`` (rank 0); its exit status, output tail and files."""
    out = folder / "out"
    env = {k: v for k, v in os.environ.items() if not k.startswith(("OMPI_", "PMIX_"))}
    env.update(MPLBACKEND="Agg", FENICSVOID_EXAMPLE_OUT=str(out))
    try:
        proc = subprocess.run([sys.executable, str(path)], cwd=folder, env=env, text=True,
                              capture_output=True, timeout=TIMEOUT)
        status, log = proc.returncode, (proc.stdout + proc.stderr)[-6000:]
    except subprocess.TimeoutExpired as exc:
        status, log = None, f"timed out after {exc.timeout} s"
    files = {p.name: p.stat().st_size for p in out.iterdir()} if out.is_dir() else {}
    stray = sorted(p.name for p in folder.iterdir() if p != out)
    return {"status": status, "log": log, "files": files, "stray": stray}


def _on_root(comm, compute):
    """``compute()`` on rank 0, broadcast; the other ranks wait without spinning.

    A blocking broadcast busy-waits, taking a core from the example on a 2-core machine: they
    poll a non-blocking barrier instead.
    """
    value = compute() if comm.rank == 0 else None
    request = comm.Ibarrier()
    while not request.Test():
        time.sleep(0.05)
    return comm.bcast(value, root=0)


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_example_runs_and_writes_its_figures(path, tmp_path):
    comm = MPI.COMM_WORLD
    outcome = _on_root(comm, lambda: _run(path, tmp_path))
    assert outcome["status"] == 0, outcome["log"]
    for name in _figures(ast.parse(path.read_text(encoding="utf-8"))):
        assert outcome["files"].get(name, 0) > MIN_PNG_BYTES, (name, outcome["files"])
    assert outcome["stray"] == [], "written outside FENICSVOID_EXAMPLE_OUT"
