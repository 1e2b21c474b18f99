# SPDX-License-Identifier: MIT
"""The wheel outside the repository: it ships the bundled cases, and a case runs by name.

The sources are copied to a temporary folder (a build writes ``build/`` and ``*.egg-info``
beside them), built offline into a wheel with the system's setuptools, installed non-editable
into a fresh venv that sees Debian's packages, and run there from a folder of its own.
"""

import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from fenicsvoid import cases

REPO = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.skip_in_parallel


def _env():
    env = {k: v for k, v in os.environ.items()
           if not k.startswith(("OMPI_", "PMIX_", "PYTHON"))}
    env.update(PIP_DISABLE_PIP_VERSION_CHECK="1", PIP_NO_INPUT="1")
    return env


def _run(argv, cwd, **kw):
    out = subprocess.run([str(a) for a in argv], cwd=cwd, capture_output=True, text=True,
                         env=_env(), timeout=600, **kw)
    assert out.returncode == 0, f"{argv}: {out.stdout[-2000:]}\n{out.stderr[-2000:]}"
    return out


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("wheel")
    src = tmp / "src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        if (REPO / name).exists():
            shutil.copy2(REPO / name, src / name)
    shutil.copytree(REPO / "fenicsvoid", src / "fenicsvoid",
                    ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
          "--no-index", "-w", tmp / "dist", src], cwd=tmp)
    (wheel,) = (tmp / "dist").glob("fenicsvoid-*.whl")
    venv = tmp / "venv"
    _run([sys.executable, "-m", "venv", "--system-site-packages", venv], cwd=tmp)
    _run([venv / "bin" / "python", "-m", "pip", "install", "--no-deps", "--no-index", wheel],
         cwd=tmp)
    work = tmp / "work"
    work.mkdir()
    return wheel, venv, work


def test_wheel_ships_every_bundled_case(installed):
    wheel, _, _ = installed
    names = set(zipfile.ZipFile(wheel).namelist())
    shipped = {n.rsplit("/", 1)[1] for n in names if n.startswith("fenicsvoid/case_files/")}
    expected = {p.name for p, _, _ in cases.bundled_cases()}
    assert len(expected) >= 10
    assert shipped == expected


def test_installed_command_lists_and_runs_a_case_by_name(installed):
    _, venv, work = installed
    exe = venv / "bin" / "fenicsvoid"
    where = _run([venv / "bin" / "python", "-c", "import fenicsvoid; print(fenicsvoid.__file__)"],
                 cwd=work).stdout.strip()
    assert Path(where).is_relative_to(venv), where  # the installed copy, not the repository
    folder = Path(_run([exe, "cases", "--path"], cwd=work).stdout.strip())
    assert folder.is_relative_to(venv) and (folder / "orientation_ft_shear.toml").is_file()
    listing = _run([exe, "cases"], cwd=work).stdout
    for path, _, _ in cases.bundled_cases():
        assert path.name in listing
    _run([exe, "check", "jeffery_shear"], cwd=work)
    out = _run([exe, "run", "orientation_ft_shear"], cwd=work).stdout
    assert "fenicsvoid:   converged = yes" in out  # the headline results close the run
    assert "angle_in_plane = " in out and " rad" in out
    summary = json.loads((work / "results" / "orientation_ft_shear" / "summary.json").read_text())
    assert summary["scene"] == "orientation"
    a = summary["a_steady"]  # a steady orientation tensor: unit trace
    assert summary["converged"] and abs(sum(a[i][i] for i in range(3)) - 1.0) < 1e-9
    mine = work / "orientation_ft_shear"  # a file of the name in the working folder wins
    mine.write_text((folder / "jeffery_shear.toml").read_text())
    out = _run([exe, "check", "orientation_ft_shear"], cwd=work).stdout
    assert "valid jeffery case" in out
