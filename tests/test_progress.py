"""Progress of a run (fenicsvoid.progress) and what the console shows of it (console, -v/-q)."""

import io
import json
import logging
from pathlib import Path

from mpi4py import MPI

import pytest

from fenicsvoid import cases, cli, console, progress


@pytest.fixture
def stream():
    """A console configured onto a string buffer (default verbosity); restored afterwards."""
    buf = io.StringIO()
    console.configure(stream=buf)
    yield buf
    console.configure()


def _lines(buf):
    return [ln for ln in buf.getvalue().splitlines() if ln]


def test_stages_are_recorded_in_the_order_they_began_and_summed_when_repeated():
    with progress.recording() as times:
        with progress.stage("outer"):
            with progress.stage("inner"):
                pass
            for _ in range(3):
                with progress.stage("repeated"):
                    pass
        with progress.stage("second"):
            pass
    assert list(times.times) == ["outer", "outer / inner", "outer / repeated", "second"]
    assert times.counts == {"outer": 1, "outer / inner": 1, "outer / repeated": 3, "second": 1}
    assert all(t >= 0 for t in times.times.values())
    # nested time is part of its parent's
    assert times.times["outer"] >= times.times["outer / inner"] + times.times["outer / repeated"]


def test_a_stage_that_raises_is_recorded_but_not_logged_as_done(stream):
    with progress.recording() as times, pytest.raises(ValueError):
        with progress.stage("failing"):
            raise ValueError("boom")
    assert times.counts == {"failing": 1}
    lines = _lines(stream)
    if MPI.COMM_WORLD.rank == 0:
        assert lines == ["fenicsvoid: failing …"]
    else:
        assert lines == []  # progress lines: rank 0 only
    # outside a recording nothing is kept, and the stage names start afresh
    with progress.recording() as times:
        with progress.stage("next"):
            pass
    assert list(times.times) == ["next"]


def test_steps_write_a_line_per_step_without_a_terminal_and_throttle_them(stream, monkeypatch):
    monkeypatch.setattr(progress, "LOG_EVERY", 0.0)
    assert list(progress.steps(range(4), "load case")) == [0, 1, 2, 3]
    monkeypatch.setattr(progress, "LOG_EVERY", 1e6)
    assert list(progress.steps(iter(range(5)), "chunk", total=5)) == [0, 1, 2, 3, 4]
    lines = _lines(stream)
    if MPI.COMM_WORLD.rank == 0:
        assert [ln.rsplit(",", 1)[0] for ln in lines] == [
            "fenicsvoid: load case 1/4 done", "fenicsvoid: load case 2/4 done",
            "fenicsvoid: load case 3/4 done", "fenicsvoid: load case 4/4 done",
            "fenicsvoid: chunk 5/5 done"]  # throttled: the last line only
    else:
        assert lines == []


@pytest.mark.parametrize("verbosity, own_info, own_debug, other_info, own_warning", [
    ({"quiet": True}, False, False, False, True),
    ({}, True, False, False, True),
    ({"verbose": 1}, True, True, False, True),
    ({"verbose": 2}, True, True, True, True),
])
def test_console_levels(verbosity, own_info, own_debug, other_info, own_warning):
    buf = io.StringIO()
    try:
        console.configure(stream=buf, **verbosity)
        mine, other = logging.getLogger("fenicsvoid.test"), logging.getLogger("setuptools")
        other.setLevel(logging.INFO)  # what setuptools does to itself while FFCx compiles
        mine.info("own info")
        mine.debug("own debug")
        mine.warning("own warning")
        other.info("running build_ext")
        other.error("other error")
    finally:
        other.setLevel(logging.NOTSET)
        console.configure()
    text = buf.getvalue()
    rank0 = MPI.COMM_WORLD.rank == 0
    assert ("fenicsvoid: own info" in text) is (own_info and rank0)
    assert ("own debug" in text) is (own_debug and rank0)
    assert ("running build_ext" in text) is (other_info and rank0)
    assert ("fenicsvoid.test: WARNING: own warning" in text) is own_warning  # every rank
    assert "setuptools: ERROR: other error" in text
    assert console.shows_progress() is rank0  # the restored default console


def test_the_console_writes_to_the_current_stderr(capsys):
    console.configure()
    logging.getLogger("fenicsvoid").warning("to the captured stderr")
    assert "to the captured stderr" in capsys.readouterr().err


@pytest.fixture
def orientation_case(tmp_path_factory):
    """The bundled orientation case, in one folder for all ranks (rank 0 writes it)."""
    path = tmp_path_factory.mktemp("progress") if MPI.COMM_WORLD.rank == 0 else None
    folder = Path(MPI.COMM_WORLD.bcast(str(path) if path else None, root=0))
    if MPI.COMM_WORLD.rank == 0:
        bundled = cases.bundled_folder() / "orientation_ft_shear.toml"
        (folder / "case.toml").write_text(bundled.read_text())
    MPI.COMM_WORLD.Barrier()
    return folder


def _run(argv, capsys):
    status = cli.main(argv)
    out = capsys.readouterr()
    console.configure()
    return status, out.out, out.err


def test_a_run_prints_and_records_its_stages(orientation_case, capsys):
    case, out = orientation_case / "case.toml", orientation_case / "out"
    status, stdout, stderr = _run(["run", str(case), "--out", str(out), "--force"], capsys)
    assert status == 0
    doc = json.loads((out / "summary.json").read_text())
    assert list(doc["stage_times"]) == ["orientation"] and doc["stage_counts"] == {
        "orientation": 1}
    assert 0 <= doc["stage_times"]["orientation"] <= doc["wall_time"]
    if MPI.COMM_WORLD.rank == 0:
        assert "fenicsvoid: orientation …" in stderr and "fenicsvoid: orientation: " in stderr
        assert "results in" in stdout and "eigenvalues = [" in stdout
    else:
        assert stdout == "" and stderr == ""


@pytest.mark.parametrize("where", ["before", "after"])
def test_quiet_runs_print_nothing(orientation_case, capsys, where):
    case, out = orientation_case / "case.toml", orientation_case / f"quiet_{where}"
    argv = ["run", str(case), "--out", str(out)]
    argv = ["-q", *argv] if where == "before" else [*argv, "-q"]
    status, stdout, stderr = _run(argv, capsys)
    assert status == 0 and stdout == "" and stderr == ""
    assert (out / "summary.json").is_file()


def test_verbose_before_the_command_is_kept_by_it():
    parsed = []

    def record(args):
        parsed.append((args.verbose, args.quiet, args.log))
        return 0

    original = cli._cmd_cases
    try:
        cli._cmd_cases = record  # the parser takes the function at build time
        assert cli.main(["-v", "cases"]) == 0
        assert cli.main(["cases", "-vv"]) == 0
        assert cli.main(["cases"]) == 0
        assert cli.main(["-v", "cases", "-v", "-q"]) == 0  # before and after: they add up
    finally:
        cli._cmd_cases = original
        console.configure()
    assert parsed == [(1, False, None), (2, False, None), (0, False, None), (2, True, None)]


def test_the_terminal_bar_yields_every_step_and_logs_no_lines(stream, monkeypatch, capsys):
    monkeypatch.setattr(progress, "_terminal", lambda: True)
    items = list(progress.steps((k * k for k in range(6)), "step", total=6))
    assert items == [0, 1, 4, 9, 16, 25]
    assert _lines(stream) == []  # the bar, not log lines (it is transient: nothing stays)
