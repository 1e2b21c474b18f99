# SPDX-License-Identifier: MIT
"""Case files: a bad input exits with status 2, one message naming file and key; nothing written."""

import math
import os
import subprocess
import sys
from pathlib import Path

from mpi4py import MPI

import numpy as np
import pytest

from fenicsvoid import cases, cli

REPO = Path(__file__).resolve().parent.parent

GOOD = """scene = "jeffery"
title = "t"
[flow]
type = "SS"
[particle]
aspect_ratio = 6.0
[time]
t_end = 1.0
dt = 0.1
"""

# (replacement of a GOOD line or an extra block, key named in the message, a word of the finding)
BAD = {
    "unknown_scene": ('scene = "jefery"', "scene", "'jefery'"),
    "planned_scene": ('scene = "deposition"', "scene", "planned"),
    "unknown_flow_type": ('type = "SHEAR"', "[flow] type", "'SHEAR'"),
    "zero_aspect_ratio": ("aspect_ratio = 0.0", "[particle] aspect_ratio", "0.0"),
    "negative_aspect_ratio": ("aspect_ratio = -2.0", "[particle] aspect_ratio", "-2.0"),
    "L_not_3x3": ('type = "custom"\nL = [[0.0, 1.0], [0.0, 0.0]]', "[flow] L", "[[0.0, 1.0]"),
    "L_ragged": ('type = "custom"\nL = [[0.0, 1.0, 0.0], [0.0, 0.0], [0, 0, 0]]', "[flow] L",
                 "array"),
    "L_not_trace_free": ('type = "custom"\nL = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]',
                         "[flow] L", "trace 3"),
    "custom_without_L": ('type = "custom"', "[flow] L", "no L"),
    "L_without_custom": ('type = "SS"\nL = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 1.0, 0.0]]',
                         "[flow] L", "an L"),
    "missing_scene": ("-scene", "scene", "missing"),
    "wrong_type_number": ("aspect_ratio = \"six\"", "[particle] aspect_ratio", "'six' (string)"),
    "wrong_type_bool": ("aspect_ratio = true", "[particle] aspect_ratio", "(boolean)"),
    "wrong_type_int": ("dt = 0.1\nn_steps = 1.5", "[time] n_steps", "1.5 (number)"),
    "unknown_key": ("aspect_ratio = 6.0\naspect_ration = 6.0", "[particle] aspect_ration",
                    "did you mean 'aspect_ratio'"),
    "unknown_table": ("[time]\nt_end = 1.0\ndt = 0.1\n[solverr]\nx = 1", "solverr", "unknown key"),
    "both_orientations": ("aspect_ratio = 6.0\norientation = [0.0, 1.0, 0.0]\n"
                          "direction = [1.0, 0.0, 0.0]", "[particle] direction", "both"),
    "zero_direction": ("aspect_ratio = 6.0\ndirection = [0.0, 0.0, 0.0]",
                       "[particle] direction", "[0.0, 0.0, 0.0]"),
    "non_newtonian_jeffery": ('dt = 0.1\n[fluid]\nmodel = "power_law"',
                              "[fluid] model", "'power_law'"),
    "negative_t_end": ("t_end = -1.0", "[time] t_end", "-1.0"),
    "toml_syntax": ("aspect_ratio = = 6", "TOML syntax", "Invalid"),
    "ellipse_out_of_plane": ('aspect_ratio = 6.0\nshape = "ellipse"\ndirection = [1.0, 1.0, 0.0]',
                             "[particle] direction", "theta = 0.785398"),
}


def _bad_text(name):
    new, _, _ = BAD[name]
    if new.startswith("-"):  # delete the line of that key
        return "".join(line + "\n" for line in GOOD.splitlines()
                       if line.split("=")[0].strip() != new[1:])
    first = new.split("\n")[0]
    key = first.split("=")[0].strip()
    lines = GOOD.splitlines()
    for i, line in enumerate(lines):
        if line.split("=")[0].strip() == key or line == key:
            lines[i] = new
            return "\n".join(lines) + "\n"
    return GOOD + new + "\n"


def _shared_tmp(tmp_path):
    """One temporary folder for all ranks (rank 0's)."""
    return Path(MPI.COMM_WORLD.bcast(str(tmp_path), root=0))


@pytest.mark.parametrize("name", sorted(BAD))
def test_bad_case_exits_2_with_one_message_and_writes_nothing(name, tmp_path, capsys):
    tmp = _shared_tmp(tmp_path)
    case_file = tmp / f"{name}.toml"
    if MPI.COMM_WORLD.rank == 0:
        case_file.write_text(_bad_text(name))
    MPI.COMM_WORLD.Barrier()
    out = tmp / "out"
    status = cli.main(["run", str(case_file), "--out", str(out)])
    err = capsys.readouterr().err.strip()
    _, key, found = BAD[name]
    assert status == 2
    if MPI.COMM_WORLD.rank > 0:  # the message comes from rank 0 alone
        assert err == ""
        return
    assert len(err.splitlines()) == 1, err
    assert str(case_file) in err and key in err and "expected" in err and found in err, err
    assert not out.exists()
    assert sorted(p.name for p in tmp.iterdir()) == [case_file.name]


def test_check_reports_valid_case(tmp_path, capsys):
    for path, scene, title in cases.bundled_cases():
        assert cli.main(["check", str(path)]) == 0, path
        assert title, f"{path.name} has no title"
    assert "valid jeffery case" in capsys.readouterr().out


def test_a_bundled_name_wins_over_a_folder_of_that_name(tmp_path, monkeypatch):
    """``fenicsvoid run jeffery_shear --out jeffery_shear`` twice: the folder is no case file."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "jeffery_shear").mkdir()
    assert cases.find_case("jeffery_shear") == cases.bundled_folder() / "jeffery_shear.toml"
    (tmp_path / "mine.toml").mkdir()  # not bundled: the path comes back, for load_case to refuse
    assert cases.find_case("mine.toml") == Path("mine.toml")
    (tmp_path / "jeffery_sua.toml").write_text('scene = "jeffery"\n')  # a file of the name wins
    assert cases.find_case("jeffery_sua.toml") == Path("jeffery_sua.toml")


def test_cases_lists_bundled_files(capsys):
    assert cli.main(["cases"]) == 0
    listed = capsys.readouterr().out
    for path in (REPO / "cases").glob("*.toml"):
        assert path.name in listed


def test_direction_is_normalised_and_gives_euler_angles():
    case = cases.parse_case({"scene": "jeffery", "particle": {"direction": [0.0, 3.0, 3.0]}})
    assert np.allclose(case.particle.direction, [0.0, 1 / math.sqrt(2), 1 / math.sqrt(2)])
    phi, theta, psi = case.particle.angles
    assert phi == pytest.approx(math.pi / 4) and theta == pytest.approx(math.pi / 2) and psi == 0


def test_default_orientation_is_along_X2():
    case = cases.parse_case({"scene": "jeffery"})
    assert case.particle.angles == (0.0, -math.pi / 2, 0.0)


@pytest.mark.parametrize("flow", ["TA", "STA"])
def test_compressible_flow_types_are_noted(flow):
    case = cases.parse_case({"scene": "jeffery", "flow": {"type": flow}})
    assert any("deviatoric" in note for note in case.flow.notes)
    assert np.trace(case.flow.velocity_gradient) == pytest.approx(3.0)


@pytest.mark.skip_in_parallel
def test_console_script_exit_status(tmp_path):
    """The installed ``fenicsvoid`` command returns 2 on a bad case (serial: a subprocess)."""
    bad = tmp_path / "bad.toml"
    bad.write_text('scene = "jeffery"\n[particle]\naspect_ratio = -1.0\n')
    env = {k: v for k, v in os.environ.items() if not k.startswith(("OMPI_", "PMIX_"))}
    command = Path(sys.executable).with_name("fenicsvoid")  # the venv's console script
    assert command.is_file(), "run the suite with the project's venv (make test)"
    proc = subprocess.run([str(command), "check", str(bad)],
                          capture_output=True, text=True, env=env, timeout=120)
    assert proc.returncode == 2
    assert "aspect_ratio" in proc.stderr and str(bad) in proc.stderr
