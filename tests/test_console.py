# SPDX-License-Identifier: MIT
"""The command's console: library INFO records stay off the terminal, ``--log``, ``--version``,
``python -m fenicsvoid`` and help rendered for a terminal.

Each case runs in a fresh interpreter (the logging set-up is process-wide), without the
``OMPI_*``/``PMIX_*`` variables of a surrounding ``mpirun`` (a child is an MPI singleton).
"""

import os
import subprocess
import sys

import pytest

from fenicsvoid import __version__, console

# what setuptools does around each FFCx compilation: basicConfig(), root lowered to INFO
SETUPTOOLS_LIKE = """
import logging
logging.basicConfig()
logging.getLogger().setLevel(logging.INFO)
logging.info("running build_ext")
logging.getLogger("some.library").warning("a warning is kept")
"""


def _python(code, tmp_path, *args):
    env = {k: v for k, v in os.environ.items() if not k.startswith(("OMPI_", "PMIX_"))}
    env["XDG_CACHE_HOME"] = str(tmp_path / "cache")  # a fresh FFCx cache
    return subprocess.run([sys.executable, *args, *(["-c", code] if code else [])],
                          capture_output=True, text=True, env=env, cwd=tmp_path, timeout=600)


def test_without_the_handler_the_chatter_shows(tmp_path):
    """The control: the records the console must hide do reach stderr by default."""
    out = _python(SETUPTOOLS_LIKE, tmp_path)
    assert "running build_ext" in out.stderr
    assert "a warning is kept" in out.stderr


def test_console_hides_library_info_and_keeps_warnings(tmp_path):
    code = "from fenicsvoid import console; console.configure()\n" + SETUPTOOLS_LIKE
    out = _python(code, tmp_path)
    assert out.returncode == 0, out.stderr
    assert "running build_ext" not in out.stderr + out.stdout
    assert "some.library: WARNING: a warning is kept" in out.stderr
    quiet = _python(code.replace("configure()", "configure(quiet=True)"), tmp_path)
    assert quiet.stderr.strip() == ""


def test_log_file_keeps_every_record(tmp_path):
    code = ("from fenicsvoid import console; console.configure(log_file='run.log')\n"
            + SETUPTOOLS_LIKE)
    out = _python(code, tmp_path)
    assert "running build_ext" not in out.stderr
    text = (tmp_path / "run.log").read_text()
    assert "root INFO: running build_ext" in text
    assert "some.library WARNING: a warning is kept" in text


def test_a_fresh_form_compilation_prints_nothing(tmp_path):
    """A real FFCx JIT compilation into an empty cache, after :func:`console.configure`."""
    pytest.importorskip("dolfinx")
    code = """
from fenicsvoid import console; console.configure()
from mpi4py import MPI
import dolfinx.fem, dolfinx.mesh, ufl
from fenicsvoid import compat
m = dolfinx.mesh.create_unit_square(MPI.COMM_SELF, 2, 2)
V = compat.function_space(m, 1)
u, v = ufl.TrialFunction(V), ufl.TestFunction(V)
dolfinx.fem.form(ufl.inner(ufl.grad(u), ufl.grad(v)) * ufl.dx + 0.8125 * u * v * ufl.dx)
print("compiled")
"""
    out = _python(code, tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "compiled"
    assert any((tmp_path / "cache").rglob("*.so")), "nothing was compiled: the test proves nothing"
    assert "build_ext" not in out.stderr and "gcc" not in out.stderr, out.stderr[:2000]


LIBRARY_SCRIPT = """
import logging
import fenicsvoid
from mpi4py import MPI
import dolfinx.fem, dolfinx.mesh, ufl
from fenicsvoid import compat
m = dolfinx.mesh.create_unit_square(MPI.COMM_SELF, 2, 2)
V = compat.function_space(m, 1)
u, v = ufl.TrialFunction(V), ufl.TestFunction(V)
dolfinx.fem.form(ufl.inner(ufl.grad(u), ufl.grad(v)) * ufl.dx + 0.6875 * u * v * ufl.dx)
print("compiled", len(logging.getLogger().handlers))
logging.getLogger("some.library").warning("a warning is kept")
logging.basicConfig(level=logging.INFO)
logging.getLogger("user").info("the script's own logging works")
"""


def test_a_library_script_compiling_a_fresh_form_prints_nothing(tmp_path):
    """No console.configure(): FFCx's basicConfig at import and setuptools' INFO level are
    undone (:mod:`fenicsvoid.logsetup`); Python's default and a later basicConfig still work."""
    pytest.importorskip("dolfinx")
    out = _python(LIBRARY_SCRIPT, tmp_path)
    assert out.returncode == 0, out.stderr
    assert any((tmp_path / "cache").rglob("*.so")), "nothing was compiled: the test proves nothing"
    assert out.stdout.strip() == "compiled 0"
    assert "build_ext" not in out.stderr and "gcc" not in out.stderr, out.stderr[:2000]
    assert out.stderr.splitlines() == ["a warning is kept",
                                       "INFO:user:the script's own logging works"]


def test_a_script_that_configured_logging_keeps_its_handler(tmp_path):
    """Its handler stays. setuptools still lowers the root logger to INFO around a build: a
    level on the handler (as console.configure sets) is what keeps the build lines out."""
    pytest.importorskip("dolfinx")
    code = ("import logging, sys\n"
            "h = logging.StreamHandler(sys.stdout); h.setLevel(logging.WARNING)\n"
            "logging.basicConfig(handlers=[h], format='mine %(message)s')\n"
            + LIBRARY_SCRIPT)
    out = _python(code, tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.splitlines() == ["compiled 1", "mine a warning is kept"]


def test_version_and_module_entry_point(tmp_path):
    out = _python(None, tmp_path, "-m", "fenicsvoid", "--version")
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == f"fenicsvoid {__version__}"
    out = _python(None, tmp_path, "-m", "fenicsvoid", "--help")
    assert out.returncode == 0
    assert "``" not in out.stdout and ":func:" not in out.stdout
    assert "fenicsvoid run CASE [--out DIR]" in out.stdout
    assert "Exit status of run:" in out.stdout


def test_plain_renders_roles_and_literals():
    assert console.plain("see :func:`~fenicsvoid.a.b` and ``x = 1``") == \
        "see fenicsvoid.a.b and x = 1"
    assert console.plain(":class:`fenicsvoid.cases.CaseError`") == "fenicsvoid.cases.CaseError"


def test_headline_lines_format_units_and_leave_out_what_does_not_fit():
    summary = {"scene": "deposition", "bead_height": 0.00123456, "swell_ratio": 1.2,
               "pressure_drop": None, "mass_balance_error": 3e-5,
               "units": {"bead_height": "m", "swell_ratio": "", "mass_balance_error": ""}}
    assert console.headline_lines(summary) == ["bead_height = 0.001235 m", "swell_ratio = 1.2",
                                               "mass_balance_error = 3e-05"]
    micro = {"scene": "microct", "volume_fractions": {"matrix": 0.8, "fibre": 0.15,
                                                      "void": 0.05},
             "void_count": 12, "orientation_tensor": [[1, 0, 0], [0, 0, 0], [0, 0, 0]],
             "units": {"void_count": ""}}
    assert console.headline_lines(micro) == [
        "volume_fractions = matrix 0.8, fibre 0.15, void 0.05", "void_count = 12"]
    assert console.headline_lines({"scene": "nosuch", "x": 1}) == []


def test_every_scene_has_headlines_that_it_reports():
    """Each scene's headline keys are keys its package declares (a typo would print nothing)."""
    from pathlib import Path

    from fenicsvoid import cases

    assert set(console.HEADLINES) == set(cases.SCENES)
    root = Path(console.__file__).parent
    for scene, package in cases.SCENES.items():
        source = "\n".join(p.read_text() for p in (root / package.split(".")[1]).glob("*.py"))
        for key in console.HEADLINES[scene]:
            assert f'"{key}"' in source, f"{scene}: {key} is not a key of {package}"


def test_an_unwritable_log_file_is_one_line_and_exit_2(tmp_path):
    out = _python(None, tmp_path, "-m", "fenicsvoid", "--log", str(tmp_path / "no" / "x.log"),
                  "cases")
    assert out.returncode == 2
    assert out.stderr.strip().splitlines() == [
        f"fenicsvoid: error: --log {tmp_path / 'no' / 'x.log'}: No such file or directory"]
