# SPDX-License-Identifier: MIT
"""The run contract of ``fenicsvoid run``: what ``--out`` may replace, exit status, signals.

The folder rules run ``fenicsvoid.cli.main`` in-process on every rank (a quick transient
orientation case), in a folder shared by the ranks, rank 0 comparing byte for byte every file
before and after. The signal tests start real runs of a coarse 2D fibre case that writes fields,
as subprocesses on rank 0 (a fresh MPI singleton: the ``OMPI_*``/``PMIX_*`` variables of the
test's own ``mpirun`` are removed), one under ``mpirun -n 2``, and kill them at chosen moments
found on the file system: the scratch folder has appeared (early), half a second later with no
field files yet (computing), the first staged result file has appeared (writing). Each child
gets its own ``TMPDIR``, so whatever it puts in "the system temporary folder" is seen there.
"""

import gc
import importlib.machinery
import importlib.util
import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from mpi4py import MPI

import pytest

from fenicsvoid import cli, output, scratch
from fenicsvoid.orientation import scene as orientation_scene

COMM = MPI.COMM_WORLD

CASE = """scene = "orientation"
title = "run contract: Folgar-Tucker transient"

[flow]
type = "SS"
shear_rate = 1.0

[orientation]
model = "FT"
closure = "IBOF"
C_I = 0.01
aspect_ratio = 6.0
initial = "isotropic"
transient = true

[time]
t_end = 1.0

[output]
figures = false
"""

FIBRE_CASE = """scene = "fibre"
title = "run contract: coarse 2D ellipse with fields"

[particle]
shape = "ellipse"
aspect_ratio = 3.0
semi_minor = 10e-6

[fluid]
model = "newtonian"
viscosity = 1.0

[solver]
domain_factor = 8.0
h_tip = 0.1
h_surface = 0.3
h_far = 2.0

[time]
t_end = 40.0             # s: 400 steps, far more than any kill needs (none runs to the end)

[output]
fields = true
"""

USER_FILES = {"notes.txt": b"my notes\n", "mine/data.csv": b"1,2,3\n",
              "inputs/sub/extra.dat": b"\x00\x01binary"}


def _shared(tmp_path):
    return Path(COMM.bcast(str(tmp_path), root=0))


def _snapshot(root):
    """Every entry under ``root``: files with their bytes, folders, symbolic links and targets."""
    out = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for name in dirnames + filenames:
            path = Path(dirpath) / name
            rel = path.relative_to(root).as_posix()
            if path.is_symlink():
                out[rel] = ("link", os.readlink(path))
            elif path.is_dir():
                out[rel] = ("dir",)
            else:
                out[rel] = ("file", path.read_bytes())
    return out


@pytest.fixture
def work(tmp_path, monkeypatch):
    """A working folder with user files, the case in ``inputs/sub/``; cwd on every rank."""
    root = _shared(tmp_path)
    cwd = root / "work"
    if COMM.rank == 0:
        for rel, data in USER_FILES.items():
            (cwd / rel).parent.mkdir(parents=True, exist_ok=True)
            (cwd / rel).write_bytes(data)
        (cwd / "inputs" / "sub" / "case.toml").write_text(CASE)
        (cwd / "here").symlink_to(".")
        (cwd / "to_inputs").symlink_to("inputs/sub")
        (cwd / "dangling").symlink_to("nowhere")
    COMM.barrier()
    monkeypatch.chdir(cwd)
    return root


@pytest.fixture
def scene_calls(monkeypatch):
    """Counts the orientation scene's runs (to show a refusal comes before any computation)."""
    calls = []
    real = orientation_scene.run

    def counted(case, comm):
        calls.append(case.scene)
        return real(case, comm)

    monkeypatch.setattr(orientation_scene, "run", counted)
    return calls


def _main(argv, capsys):
    """``cli.main`` on every rank; returns (status, stdout, stderr lines) of this rank."""
    status = cli.main(argv)
    COMM.barrier()
    captured = capsys.readouterr()
    return status, captured.out, captured.err.splitlines()


def _assert_one_line(err, pattern):
    """Rank 0 prints exactly one line matching ``pattern``; the other ranks print nothing."""
    if COMM.rank == 0:
        assert len(err) == 1 and re.fullmatch(pattern, err[0]), err
    else:
        assert err == []


CASE_ARG = "inputs/sub/case.toml"


@pytest.mark.parametrize(("out", "found"), [
    (".", "the working folder"),
    ("..", "a parent of the working folder"),
    ("/", "a parent of the working folder"),
    ("inputs/sub", "the folder holding the case file"),
    ("inputs", "a parent of the folder holding the case file"),
    (CASE_ARG, "the case file"),
    ("mine", "a folder that fenicsvoid did not write, holding data.csv"),
    ("notes.txt", "a file"),
    ("here", "a symbolic link to the working folder"),
    ("to_inputs", "a symbolic link to the folder holding the case file"),
    ("dangling", "a symbolic link to the missing"),
])
def test_out_that_fenicsvoid_did_not_write_is_refused_before_computing(work, capsys, scene_calls,
                                                                       out, found):
    before = _snapshot(work) if COMM.rank == 0 else None
    status, stdout, err = _main(["run", CASE_ARG, "--out", out], capsys)
    assert status == 2 and scene_calls == [] and stdout == ""
    _assert_one_line(err, rf"fenicsvoid: error: --out {re.escape(out)}: expected .+, found "
                          rf"(.+, )?{re.escape(found)}.*")
    if COMM.rank == 0:
        assert _snapshot(work) == before  # every user file byte-identical, nothing added


@pytest.mark.parametrize(("out", "found"), [
    ("/proc/self/fenicsvoid-out", "No such file or directory"),   # existing, not writable
    ("/proc/self/missing/fenicsvoid-out", "No such file or directory"),  # cannot be created
    ("notes.txt/results", "Not a directory"),                     # a file as the parent
])
def test_unwritable_parent_is_refused_before_computing(work, capsys, scene_calls, out, found):
    # root writes through chmod; these parents refuse root too (procfs, a regular file)
    before = _snapshot(work) if COMM.rank == 0 else None
    status, stdout, err = _main(["run", CASE_ARG, "--out", out], capsys)
    assert status == 2 and scene_calls == [] and stdout == ""
    _assert_one_line(err, rf"fenicsvoid: error: --out {re.escape(out)}: expected a destination "
                          rf"whose parent can be written, found .+: {found}")
    if COMM.rank == 0:
        assert _snapshot(work) == before


def _run_ok(argv, capsys):
    status, stdout, err = _main(argv, capsys)
    # stderr: the progress lines of the stages only (rank 0), no warning, no error
    progress_line = re.compile(r"fenicsvoid: [^:]+(?: …|: \d+\.\d s)$")
    assert status == 0 and all(progress_line.match(ln) for ln in err), err
    assert err == [] or COMM.rank == 0, err
    return stdout


def _results(folder):
    return sorted(p.name for p in Path(folder).iterdir())


def test_marked_results_folder_is_replaced_and_nothing_is_left_beside_it(work, capsys):
    _run_ok(["run", CASE_ARG, "--out", "res"], capsys)
    if COMM.rank == 0:
        marker = json.loads(Path("res", output.MARKER).read_text())
        assert marker["scene"] == "orientation" and marker["fenicsvoid"]
        assert marker["case_file"] == str((work / "work" / CASE_ARG).resolve())
        assert marker["files"] == ["history.csv", "summary.json"]
        assert _results("res") == sorted([output.MARKER, "history.csv", "summary.json"])
        Path("res/summary.json").write_text('{"scene": "edited"}')
    COMM.barrier()
    before = _snapshot(work) if COMM.rank == 0 else None
    _run_ok(["run", CASE_ARG, "--out", "res"], capsys)
    if COMM.rank == 0:
        assert json.loads(Path("res/summary.json").read_text())["scene"] == "orientation"
        after = _snapshot(work)
        changed = {k for k in before.keys() | after.keys() if before.get(k) != after.get(k)}
        # the edited summary rewritten; no scratch, nothing else changed or added
        assert changed == {"work/res/summary.json"}


@pytest.mark.parametrize("added", ["mine.txt", "sub/mine.txt"])
def test_marked_folder_with_a_file_the_user_added_is_refused(work, capsys, scene_calls, added):
    _run_ok(["run", CASE_ARG, "--out", "res"], capsys)
    if COMM.rank == 0:
        (Path("res") / added).parent.mkdir(exist_ok=True)
        (Path("res") / added).write_text("mine")
    COMM.barrier()
    before = _snapshot(work) if COMM.rank == 0 else None
    status, _, err = _main(["run", CASE_ARG, "--out", "res"], capsys)
    assert status == 2 and scene_calls == ["orientation"]  # the first run only
    _assert_one_line(err, rf"fenicsvoid: error: --out res: expected a results folder holding "
                          rf"only the files fenicsvoid wrote there, found .*{re.escape(added)}.*")
    if COMM.rank == 0:
        assert _snapshot(work) == before


def test_unmarked_earlier_results_need_force(work, capsys, scene_calls):
    old = {"summary.json": b'{"scene": "orientation", "title": "before the marker"}\n',
           "history.csv": b"t,a11\n0,0.3333\n"}
    if COMM.rank == 0:
        Path("old").mkdir()
        for name, data in old.items():
            Path("old", name).write_bytes(data)
    COMM.barrier()
    before = _snapshot(work) if COMM.rank == 0 else None
    status, _, err = _main(["run", CASE_ARG, "--out", "old"], capsys)
    assert status == 2 and scene_calls == []
    _assert_one_line(err, r"fenicsvoid: error: --out old: expected .+, found an earlier results "
                          r"folder without a marker: replace it with --force")
    if COMM.rank == 0:
        assert _snapshot(work) == before
    _run_ok(["run", CASE_ARG, "--out", "old", "--force"], capsys)
    if COMM.rank == 0:
        assert _results("old") == sorted([output.MARKER, "history.csv", "summary.json"])
        assert json.loads(Path("old/summary.json").read_text())["title"] != "before the marker"


def test_empty_folder_new_parents_and_default_out_are_used(work, capsys):
    if COMM.rank == 0:
        Path("empty").mkdir()
    COMM.barrier()
    _run_ok(["run", CASE_ARG, "--out", "empty"], capsys)
    _run_ok(["run", CASE_ARG, "--out", "new/deeper/res"], capsys)
    stdout = _run_ok(["run", CASE_ARG], capsys)
    if COMM.rank == 0:
        assert "results in results/case/" in stdout
        for folder in ("empty", "new/deeper/res", "results/case"):
            assert output.read_marker(folder)["files"] == ["history.csv", "summary.json"]
        assert _results("results") == ["case"] and _results("new/deeper") == ["res"]
        assert not [p for p in Path(".").iterdir() if "scratch" in p.name]


def test_numerical_failure_exits_3_keeping_earlier_results(work, capsys, monkeypatch):
    _run_ok(["run", CASE_ARG, "--out", "res"], capsys)
    COMM.barrier()
    before = _snapshot(work) if COMM.rank == 0 else None

    def fail(case, comm):
        raise RuntimeError("Newton did not converge (reason -3 after 50 iterations): "
                           "lower [time] dt")

    monkeypatch.setattr(orientation_scene, "run", fail)
    for out in ("res", "fresh/sub/res"):  # fresh/: parents made for the run are removed too
        status, _, err = _main(["run", CASE_ARG, "--out", out], capsys)
        assert status == 3
        _assert_one_line(err, r"fenicsvoid: run failed: Newton did not converge .+")
    if COMM.rank == 0:
        assert _snapshot(work) == before


def test_a_bug_shows_its_traceback_and_leaves_no_scratch(work, capsys, monkeypatch):
    def bug(case, comm):
        return {}["missing"]

    monkeypatch.setattr(orientation_scene, "run", bug)
    before = _snapshot(work) if COMM.rank == 0 else None
    with pytest.raises(KeyError):  # not caught: the console script prints it and exits with 1
        cli.main(["run", CASE_ARG, "--out", "res"])
    COMM.barrier()
    if COMM.rank == 0:
        assert _snapshot(work) == before


def test_check_keeps_its_exit_status(work, capsys):
    status, stdout, _ = _main(["check", CASE_ARG], capsys)
    assert status == 0 and "valid orientation case" in stdout
    if COMM.rank == 0:
        Path("bad.toml").write_text('scene = "orientation"\n[orientation]\nC_I = -1.0\n')
    COMM.barrier()
    status, _, err = _main(["check", "bad.toml"], capsys)
    assert status == 2
    _assert_one_line(err, r"fenicsvoid: error: bad.toml: .+: expected .+, found .+")


def _stale(parent, name, pid, *, start=None, host=None, marker=True):
    host = host or scratch._host()
    path = Path(tempfile.mkdtemp(prefix=f".{name}.fenicsvoid-scratch.{host}.{pid}.", dir=parent))
    (path / "fields.h5").write_bytes(b"partial")
    if marker:
        (path / scratch.MARKER).write_text(json.dumps(
            {"tag": "fenicsvoid-scratch", "pid": pid, "host": host, "start": start}))
    return path


def test_stale_scratch_of_a_dead_run_is_removed_and_nothing_else(work, capsys):
    if COMM.rank == 0:
        cwd = Path.cwd()
        dead_pid = int(Path("/proc/sys/kernel/pid_max").read_text()) + 1  # no process has it
        live = os.getppid()
        gone = [_stale(cwd, "res", dead_pid),
                _stale(cwd, "res", live, start=scratch._start_time(live) + 1)]  # pid reused
        kept = [_stale(cwd, "res", dead_pid, marker=False),       # name only: not proven ours
                _stale(cwd, "res", dead_pid, host="elsewhere"),    # another host's run
                _stale(cwd, "res", live, start=scratch._start_time(live)),  # still running
                _stale(cwd, "other", dead_pid)]                    # another destination's
        before = {p: _snapshot(p) for p in kept}
    COMM.barrier()
    _run_ok(["run", CASE_ARG, "--out", "res"], capsys)
    if COMM.rank == 0:
        assert not any(p.exists() for p in gone)
        assert {p: _snapshot(p) for p in kept} == before


def test_field_folder_of_a_python_driver_goes_with_its_result(tmp_path):
    root = _shared(tmp_path)

    class Owner:
        pass

    inside, private = scratch.field_folder(COMM, root)
    assert not private and inside.parent == root
    path, private = scratch.field_folder(COMM, None)
    assert private and path == Path(COMM.bcast(str(path), root=0))
    owner = Owner()
    scratch.remove_with(owner, path, COMM)
    if COMM.rank == 0:
        assert path.is_dir() and Path(tempfile.gettempdir()) in path.parents
    COMM.barrier()
    del owner
    gc.collect()
    if COMM.rank == 0:
        assert not path.exists()


# ---------------------------------------------------------------- signals (real processes)

FENICSVOID = Path(sys.executable).with_name("fenicsvoid")  # the venv's console script
OURS = ("fenicsvoid", ".fenicsvoid", "tmp")  # names fenicsvoid (or tempfile's default) makes


def _child_env(tmpdir, *, mpirun=False):
    env = {k: v for k, v in os.environ.items() if not k.startswith(("OMPI_", "PMIX_"))}
    env["TMPDIR"] = str(tmpdir)
    env["MPLBACKEND"] = "Agg"
    if mpirun:  # a fresh mpirun of our own, allowed as root like the suite's
        env.update(OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
                   OMPI_MCA_rmaps_base_oversubscribe="1")
    return env


def _previous_results(out):
    """A results folder of an earlier run, as fenicsvoid leaves it (marker and manifest)."""
    out.mkdir()
    (out / "summary.json").write_text('{"scene": "fibre", "title": "the earlier run"}\n')
    (out / "history.csv").write_text("t,phi\n0,0\n")
    (out / output.MARKER).write_text(json.dumps({"fenicsvoid": "0.1.0", "scene": "fibre",
                                                 "files": ["history.csv", "summary.json"]}))


def _wait_for(proc, parent, moment, timeout=300):
    """Poll the file system until ``moment`` of the run in ``parent/out`` is reached."""
    t0, seen = time.monotonic(), None
    while time.monotonic() - t0 < timeout:
        assert proc.poll() is None, f"the run ended ({proc.returncode}) before {moment}"
        found = sorted(parent.glob(".out.fenicsvoid-scratch.*"))
        if found:
            seen = seen or time.monotonic()
            staged = list((found[0] / "results").glob("*"))
            if moment == "early":
                return
            if moment == "computing" and time.monotonic() - seen > 0.5:
                assert not list(found[0].glob("fields.*/*")) and not staged, "too late"
                return
            if moment == "writing" and staged:
                return
        time.sleep(0.002)
    raise AssertionError(f"{moment} not reached in {timeout} s")


def _killed_run(tmp_path, signum, moment, *, mpirun=False):
    parent = tmp_path / "runs"
    parent.mkdir()
    (parent / "case.toml").write_text(FIBRE_CASE)
    _previous_results(parent / "out")
    before = _snapshot(parent)
    with tempfile.TemporaryDirectory(prefix="fvtmp") as tmpdir:  # short: Open MPI's sockets
        command = [str(FENICSVOID), "run", "case.toml", "--out", "out"]
        if mpirun:
            command = ["mpirun", "-n", "2", *command]
        proc = subprocess.Popen(command, cwd=parent, env=_child_env(tmpdir, mpirun=mpirun),
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            _wait_for(proc, parent, moment)
            proc.send_signal(signum)
            _, err = proc.communicate(timeout=120)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
        left = [n for n in os.listdir(tmpdir) if n.startswith(OURS)]
    assert _snapshot(parent) == before  # the earlier results intact, no scratch beside them
    assert left == []  # nothing in the child's system temporary folder
    return proc.returncode, err.splitlines()


@pytest.mark.skip_in_parallel
@pytest.mark.parametrize("moment", ["early", "computing", "writing"])
@pytest.mark.parametrize(("signum", "status", "line"), [
    (signal.SIGINT, 130, "fenicsvoid: interrupted"),
    (signal.SIGTERM, 143, "fenicsvoid: interrupted by SIGTERM"),
])
def test_signal_leaves_nothing_behind(tmp_path, moment, signum, status, line):
    returncode, err = _killed_run(tmp_path, signum, moment)
    # fenicsvoid's one line, last; a library interrupted inside may log its own complaint
    # (matplotlib: "Bad value in file ..." when its rc file is being read), never a traceback
    assert returncode == status and err[-1:] == [line], err
    assert not any("Traceback" in e for e in err), err


@pytest.mark.skip_in_parallel
def test_sigterm_to_mpirun_leaves_nothing_behind(tmp_path):
    # mpirun forwards SIGTERM to the ranks after odls_base_sigkill_timeout (1 s) and sends
    # SIGKILL 1 s later (scratch.py): the ranks clean up within that second unless one is
    # inside a compiled call that outlasts it (a factorisation while computing: seen once in
    # three runs on Debian 13's Open MPI), so only the early moment is deterministic here;
    # the serial runs cover computing and writing.
    returncode, err = _killed_run(tmp_path, signal.SIGTERM, "early", mpirun=True)
    # mpirun's own status is 1; the line comes from rank 0 unless rank 0 was killed waiting
    # for the other rank in a collective (that rank removed the folder: scratch.py)
    assert returncode != 0 and not any("Traceback" in e for e in err), err


def _unimported_extension():
    """A standard-library extension module this process has not imported (it is imported here)."""
    for name in ("xxlimited", "xxlimited_35", "_xxtestfuzz", "_lsprof", "_curses_panel", "_dbm",
                 "_testbuffer", "_zoneinfo", "_bz2", "_lzma"):
        spec = None if name in sys.modules else importlib.util.find_spec(name)
        if spec is not None and isinstance(spec.loader, importlib.machinery.ExtensionFileLoader):
            return name
    raise AssertionError("no unimported standard extension module found")


def test_a_signal_while_an_extension_module_initialises_acts_once_it_returns(monkeypatch):
    # a nanobind module's initialisation calls Python from C++ that may not throw: an exception
    # raised there ends the process in std::terminate, with no clean-up (scratch.py); held, the
    # signal acts once the initialisation has returned
    name = _unimported_extension()
    real, seen = importlib.machinery.ExtensionFileLoader.create_module, []

    def create_module(self, spec):
        signal.raise_signal(signal.SIGINT)  # runs the Python handler before returning
        seen.append("after the signal")
        module = real(self, spec)
        seen.append("initialised")
        return module

    monkeypatch.setattr(importlib.machinery.ExtensionFileLoader, "create_module", create_module)
    with scratch.handle_signals():
        with pytest.raises(scratch.Interrupted) as caught:
            importlib.import_module(name)
        assert scratch.signal_received() == signal.SIGINT
    assert caught.value.signum == signal.SIGINT and seen == ["after the signal", "initialised"]
    assert name not in sys.modules  # the import failed cleanly, in Python
    assert scratch._HeldExtensionFinder not in sys.meta_path  # only while the handlers are in
    monkeypatch.undo()
    importlib.import_module(name)  # and nothing of it is left half-done


def test_a_signal_of_an_earlier_command_does_not_stop_a_later_run(work, capsys, monkeypatch):
    # an interrupted command leaves its signal on record (main reads it after the block); a
    # run called from Python afterwards, without our handlers, is not refused for it (it was:
    # every later run_case in the interpreter failed on rank 0 while writing its results)
    def interrupted(args):
        signal.raise_signal(signal.SIGINT)

    with monkeypatch.context() as patch:
        patch.setattr(cli, "_dispatch", interrupted)
        assert cli.main(["run", CASE_ARG]) == 130
    assert scratch.signal_received() == signal.SIGINT
    doc = cli.run_case(cli.load_case(CASE_ARG), Path("later"), COMM)
    assert doc["scene"] == "orientation"
    if COMM.rank == 0:
        assert _results("later") == sorted([output.MARKER, "history.csv", "summary.json"])
