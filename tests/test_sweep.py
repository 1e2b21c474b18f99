"""``--set KEY=VALUE`` and ensembles over several values (fenicsvoid.sweep, the CLI)."""

import csv
import json
import re
from pathlib import Path

from mpi4py import MPI

import pytest

from fenicsvoid import cases, cli, console, output, sweep
from fenicsvoid.orientation import scene as orientation_scene

COMM = MPI.COMM_WORLD


@pytest.mark.parametrize("text, key, values", [
    ("orientation.C_I=0.01", "orientation.C_I", [0.01]),
    ("orientation.C_I = 0.001, 0.01,0.1", "orientation.C_I", [0.001, 0.01, 0.1]),
    ("flow.type=SS", "flow.type", ["SS"]),  # a bare word is a string
    ('flow.type="SS","PST"', "flow.type", ["SS", "PST"]),
    ('title="a, b"', "title", ["a, b"]),  # a comma inside quotes
    ("output.figures=false", "output.figures", [False]),
    ("materials.fibre.E=2.3e11,2.4e11", "materials.fibre.E", [2.3e11, 2.4e11]),
    ("m.a=[[1.0, 0.0], [0.0, 1.0]],[[2, 0], [0, 2]]", "m.a",
     [[[1.0, 0.0], [0.0, 1.0]], [[2, 0], [0, 2]]]),  # commas inside brackets
    ("m.t={ x = 1, y = 2 }", "m.t", [{"x": 1, "y": 2}]),
])
def test_settings_are_read_as_toml_values(text, key, values):
    s = sweep.parse_setting(text)
    assert s.key == key and s.values == values


@pytest.mark.parametrize("text", ["orientation.C_I", "=1", "a..b=1", "1a=2", "a=", "a=1,,2",
                                  "a=[1, 2", "a=1.2.3", 'a="open'])
def test_unreadable_settings_are_refused(text):
    with pytest.raises(ValueError):
        sweep.parse_setting(text)


def test_apply_creates_tables_and_refuses_to_turn_a_value_into_a_table():
    doc = {"flow": {"type": "SS"}, "title": "t"}
    sweep.apply(doc, "output.figures", False)
    sweep.apply(doc, "flow.shear_rate", 2.0)
    assert doc == {"flow": {"type": "SS", "shear_rate": 2.0}, "title": "t",
                   "output": {"figures": False}}
    with pytest.raises(ValueError, match="title is a value"):
        sweep.apply(doc, "title.x", 1)
    with pytest.raises(ValueError, match="flow is a table"):
        sweep.apply(doc, "flow", 1)


def test_members_are_the_grid_with_the_first_key_slowest():
    grid = sweep.members([sweep.Setting("a", [1, 2]), sweep.Setting("b", ["x", "y", "z"])])
    assert grid == [{"a": 1, "b": "x"}, {"a": 1, "b": "y"}, {"a": 1, "b": "z"},
                    {"a": 2, "b": "x"}, {"a": 2, "b": "y"}, {"a": 2, "b": "z"}]
    with pytest.raises(ValueError, match="more than once"):
        sweep.members([sweep.Setting("a", [1, 2]), sweep.Setting("a", [3, 4])])


def test_member_names_are_folder_names():
    name = sweep.member_name(7, {"t.title": "a/b c", "x.C_I": 1e-3, "x.v": [1, 2]},
                             ["t.title", "x.C_I", "x.v"])
    assert name == "007_title=a-b-c_C_I=0.001_v=-1-2-"
    assert "/" not in name and len(sweep.member_name(1, {"k": "x" * 500}, ["k"])) <= 96


# --- through the command --------------------------------------------------------------------

CASE = cases.bundled_folder() / "orientation_ft_shear.toml"


@pytest.fixture
def work(tmp_path_factory, monkeypatch):
    """A folder shared by the ranks, holding the bundled orientation case; the working folder."""
    path = tmp_path_factory.mktemp("sweep") if COMM.rank == 0 else None
    folder = Path(COMM.bcast(str(path) if path else None, root=0))
    if COMM.rank == 0:
        (folder / "case.toml").write_text(CASE.read_text())
    COMM.barrier()
    monkeypatch.chdir(folder)
    return folder


def _main(argv, capsys):
    status = cli.main(argv)
    out = capsys.readouterr()
    console.configure()
    return status, out.out, out.err


def _edited(work, name, key, value):
    """The case file with one ``[orientation]`` key's line rewritten by hand."""
    text, n = re.subn(rf"^{key} = .*$", f"{key} = {value!r}", CASE.read_text(), flags=re.M)
    assert n == 1
    if COMM.rank == 0:
        (work / name).write_text(text)
    COMM.barrier()
    return work / name


def test_one_set_value_is_the_case_file_with_that_value(work, capsys):
    status, _, _ = _main(["run", "case.toml", "--set", "orientation.C_I=0.05", "--out", "set",
                          "-q"], capsys)
    assert status == 0
    edited = _edited(work, "edited.toml", "C_I", 0.05)
    assert _main(["run", str(edited), "--out", "edited", "-q"], capsys)[0] == 0
    a = json.loads(Path("set/summary.json").read_text())
    b = json.loads(Path("edited/summary.json").read_text())
    assert a["set"] == {"orientation.C_I": 0.05} and "set" not in b
    assert a["case"]["orientation"]["C_I"] == 0.05
    assert a["eigenvalues"] == b["eigenvalues"] and a["a_steady"] == b["a_steady"]  # bit for bit


def test_an_ensemble_runs_every_member_on_subcommunicators(work, capsys):
    values = [0.001, 0.01, 0.1]
    argv = ["run", "case.toml", "--set", "orientation.C_I=" + ",".join(map(str, values)),
            "--set", "orientation.aspect_ratio=6", "--out", "ens"]
    status, stdout, _ = _main(argv, capsys)
    assert status == 0
    if COMM.rank == 0:
        groups = min(COMM.size, len(values))
        assert f"ensemble of 3 orientation runs (orientation.C_I) on {groups} group" in stdout
    names = [f"00{i}_C_I={v:g}" for i, v in enumerate(values)]
    marker = output.read_marker("ens")
    assert marker["scene"] == "ensemble"
    assert {"ensemble.csv", "ensemble.json", *(n + "/" for n in names)} <= set(marker["files"])
    table = list(csv.DictReader(Path("ens/ensemble.csv").open()))
    assert [r["member"] for r in table] == names
    assert [float(r["orientation.C_I"]) for r in table] == values
    assert all(r["status"] == "ok" for r in table) and "angle_in_plane [rad]" in table[0]
    doc = json.loads(Path("ens/ensemble.json").read_text())
    assert doc["varied"] == ["orientation.C_I"] and doc["set"] == {
        "orientation.aspect_ratio": 6}
    # every member is the run of the case with its value, bit for bit
    for name, value, row in zip(names, values, table, strict=True):
        member = json.loads(Path("ens", name, "summary.json").read_text())
        assert member["set"] == {"orientation.aspect_ratio": 6, "orientation.C_I": value}
        single = cases.parse_case({**cases.read_document(CASE),
                                   "orientation": {**cases.read_document(CASE)["orientation"],
                                                   "C_I": value, "aspect_ratio": 6}}, CASE)
        expect = orientation_scene.run(single, COMM).results
        assert member["eigenvalues"] == pytest.approx(expect["eigenvalues"], rel=0, abs=0)
        assert float(row["eigenvalues_1 [-]"]) == pytest.approx(expect["eigenvalues"][0],
                                                            rel=1e-11)
    # physics across the members: stronger interaction, less alignment (Folgar–Tucker)
    lam1 = [float(r["eigenvalues_1 [-]"]) for r in table]
    assert lam1[0] > lam1[1] > lam1[2]
    # nothing beside the results; a second run replaces the ensemble folder it wrote
    if COMM.rank == 0:
        assert sorted(p.name for p in work.iterdir()) == ["case.toml", "ens"]
    assert _main([*argv, "-q"], capsys)[0] == 0


def test_a_failed_member_is_a_row_and_the_others_still_run(work, capsys, monkeypatch):
    real = orientation_scene.run

    def failing(case, comm):
        if case.orientation.C_I == 0.01:
            raise RuntimeError("Newton diverged (test)")
        return real(case, comm)

    monkeypatch.setattr(orientation_scene, "run", failing)
    status, _, err = _main(["run", "case.toml", "--set", "orientation.C_I=0.001,0.01,0.1",
                            "--out", "ens", "-q"], capsys)
    assert status == 3
    if COMM.rank == 0:
        assert err.strip() == ("fenicsvoid: run failed: 1 of 3 ensemble members failed (their "
                               "reasons in ens/ensemble.csv)")
    table = list(csv.DictReader(Path("ens/ensemble.csv").open()))
    assert [r["status"] for r in table] == ["ok", "failed: Newton diverged (test)", "ok"]
    assert Path("ens/000_C_I=0.001/summary.json").is_file()
    assert not Path("ens/001_C_I=0.01").exists()


@pytest.mark.parametrize("argv, found", [
    (["--set", "orientation.C_I=0.01,-1"], "[orientation] C_I"),
    (["--set", "orientation.C_I=0.01,0.1", "--set", "orientation.C_I=1"], "--set"),
    (["--set", "orientation.C_I"], "--set orientation.C_I"),
    (["--set", "orientation.nonsense=1,2"], "nonsense"),
    (["--set", "title.x=1,2"], "--set title.x"),
])
def test_a_bad_member_is_refused_before_anything_runs(work, capsys, monkeypatch, argv, found):
    calls = []
    monkeypatch.setattr(orientation_scene, "run", lambda *a: calls.append(a))
    for command in (["run", "case.toml", "--out", "ens"], ["check", "case.toml"]):
        status, stdout, err = _main([*command, *argv], capsys)
        assert status == 2 and calls == [] and stdout == ""
        if COMM.rank == 0:
            assert err.startswith("fenicsvoid: error: ") and found in err, err
            assert len(err.strip().splitlines()) == 1
        assert not Path("ens").exists()


def test_check_validates_every_member(work, capsys):
    status, stdout, _ = _main(["check", "case.toml", "--set", "orientation.C_I=0.001,0.01",
                               "--set", "orientation.aspect_ratio=6,20"], capsys)
    assert status == 0
    if COMM.rank == 0:
        assert "4 ensemble members valid" in stdout


def test_an_ensemble_never_replaces_a_folder_of_the_user(work, capsys):
    if COMM.rank == 0:
        Path("mine").mkdir()
        Path("mine/notes.txt").write_text("keep")
    COMM.barrier()
    status, _, err = _main(["run", "case.toml", "--set", "orientation.C_I=0.001,0.01",
                            "--out", "mine"], capsys)
    assert status == 2
    assert Path("mine/notes.txt").read_text() == "keep"
    assert sorted(p.name for p in Path("mine").iterdir()) == ["notes.txt"]
