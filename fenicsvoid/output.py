# SPDX-License-Identifier: MIT
"""Results folders: staged in the run's scratch folder, moved into place only on success.

A run produces ``summary.json`` (the case echoed, the versions used, the wall time and every
result with its unit), CSV histories and figures. :class:`ResultsFolder` is a context manager:
files go to a staging folder inside a hidden scratch folder beside the destination
(:mod:`fenicsvoid.scratch`); on a clean exit it replaces the destination by renames, on an
exception the staging folder is deleted and the destination is left as it was.

What a destination may be (:func:`check_destination`; ``--out`` of ``fenicsvoid run``):

* a new path (missing parents are created, as ``mkdir -p``), or an empty folder;
* a results folder fenicsvoid wrote: it holds the marker :data:`MARKER` (JSON: fenicsvoid
  version, scene, case file and the manifest of every file and folder written) and nothing
  outside that manifest. A file added later is the user's: the folder is refused, naming it.
  Files are recognised by name: a manifest file the user edited is replaced;
* with ``force``, an earlier results folder without a marker (it holds a ``summary.json`` with
  a ``"scene"`` key, as written before the marker existed).

Anything else is refused before any computation (:class:`DestinationError`): the working
folder or any parent of it, the folder holding the case file or any parent of it, the case
file itself, a folder of the user's that is not empty, a file, and a symbolic link to any of
these or to nothing. A symbolic link to an acceptable folder is followed: the folder it points to
is replaced and the link kept.

JSON has no infinities or NaN: non-finite numbers are written as ``null`` in results and as the
strings ``"inf"``/``"-inf"`` in the echoed case (where ``inf`` is a legal TOML value).

Tables (:meth:`ResultsFolder.write_csv`, read back by :func:`read_csv`) are comma-separated,
UTF-8, one header row and one row per sample, every value a float written with 12 significant
digits (``nan``/``inf`` as such; booleans and integer codes as 0, 1, ...). Every header cell
states its column's unit: ``name [unit]``, e.g. ``t [s]``, ``p_tip [Pa]``, ``phi_rate [rad/s]``,
and ``name [-]`` for a dimensionless column (a ratio, a count, an index or a code). ``name`` is
the bare column name (letters, digits, ``_``) that scripts index by; units are SI (the
micro-CT tables may also count voxels: ``voxel^2``), written as in ``summary.json``'s
``units`` (``1/s``, ``m^3``, ``Pa``). A table too large for text is written in full with
:meth:`ResultsFolder.write_npz` (compressed ``.npz``: one array per column and the JSON object
``units``, column → unit, ``""`` for dimensionless; :func:`read_npz`). Tables written before
units were stated have bare names in the header; :func:`read_csv` reads them too.
"""

import csv
import dataclasses
import json
import math
import os
import platform
import re
import shutil
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np


def _plain(value, *, infinite_as_string=False):
    """Convert numpy scalars/arrays, tuples and nested dicts into JSON-ready Python values."""
    if isinstance(value, dict):
        return {str(k): _plain(v, infinite_as_string=infinite_as_string) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, list | tuple):
        return [_plain(v, infinite_as_string=infinite_as_string) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        if infinite_as_string and not math.isnan(value):
            return "inf" if value > 0 else "-inf"
        return None
    return value


WAIT_POLL = 0.01
"""Seconds between the checks of a rank that waits for rank 0 (:func:`wait_for_root`)."""


def wait_for_root(comm):
    """Let the other ranks wait for rank 0 without spinning a core; rank 0 calls it when done.

    A blocking MPI call busy-polls (Open MPI's default): while rank 0 computes alone, every
    waiting rank took a core of its own, so a numpy-only scene ran about twice as slowly on 2
    ranks of a 2-core machine as on 1. Here the waiting ranks test a non-blocking barrier
    every :data:`WAIT_POLL` seconds and sleep in between; rank 0 enters the barrier when its
    work is done and the collective that follows finds everyone there. Collective.
    """
    if comm.size == 1:
        return
    request = comm.Ibarrier()
    if comm.rank == 0:
        request.Wait()
        return
    while not request.Test():
        time.sleep(WAIT_POLL)


def compute_on_root(comm, compute, *, shared=None):
    """Run a numpy-only computation on rank 0 and broadcast it (DESIGN.md, MPI).

    A failure on rank 0 (RuntimeError, ValueError, MemoryError, LinAlgError) is raised as a
    RuntimeError with its reason on every rank, so no rank waits for a broadcast that never comes.

    Args:
        comm: MPI communicator.
        compute: callable without arguments, run on rank 0 only.
        shared: maps the result to the part every rank receives (default: all of it), e.g. to
            keep large arrays for the files on rank 0.

    Returns:
        ``(result, shared_part)``: the full result on rank 0 (None elsewhere) and the broadcast
        part on every rank.

    Raises:
        RuntimeError: on every rank if ``compute`` failed on rank 0.
    """
    result, payload = None, None
    if comm.rank == 0:
        try:
            result = compute()
            payload = ("ok", result if shared is None else shared(result))
        except (RuntimeError, ValueError, MemoryError, np.linalg.LinAlgError) as exc:
            payload = ("error", f"{type(exc).__name__}: {exc}")
    wait_for_root(comm)
    status, data = comm.bcast(payload, root=0)
    if status == "error":
        raise RuntimeError(data)
    return result, data


def package_versions():
    """Versions of the interpreter and the numerical stack actually imported."""
    import scipy

    import fenicsvoid

    versions = {"fenicsvoid": fenicsvoid.__version__, "python": platform.python_version(),
                "numpy": np.__version__, "scipy": scipy.__version__}
    for name in ("dolfinx", "petsc4py", "mpi4py", "gmsh", "matplotlib"):
        try:
            module = __import__(name)
            versions[name] = getattr(module, "__version__", "unknown")
        except ImportError:
            versions[name] = None
    return versions


MARKER = ".fenicsvoid-results"
"""Marker file of a results folder written by fenicsvoid (JSON with the manifest)."""

EXPECTED = "a new folder, an empty folder or a results folder written by fenicsvoid"


@dataclasses.dataclass
class Result:
    """What every scene's ``run(case, comm)`` returns (DESIGN.md: one result type).

    Attributes:
        results: result name → value, the keys of ``summary.json`` (the public contract).
        units: result name → unit string ("" for dimensionless); every result has one.
        notes: remarks on how the case was read or solved, for ``summary.json``.
        data: what the scene's writer needs besides the results (histories, figure data,
            field folders, solver objects), by name; also read by Python drivers and tests.
        writer: ``writer(folder, result)`` writes the scene's files (CSV, figures, fields)
            into a :class:`ResultsFolder` on rank 0; None writes only ``summary.json``.
    """

    results: dict
    units: dict
    notes: list
    data: dict = dataclasses.field(default_factory=dict)
    writer: Callable | None = None

    def write(self, folder):
        """Write the scene's files into ``folder`` (a :class:`ResultsFolder`, rank 0)."""
        if self.writer is not None:
            self.writer(folder, self)


class DestinationError(ValueError):
    """A results destination fenicsvoid must not write to (``fenicsvoid run`` exits with 2).

    Args:
        out: the destination as given.
        expected: what a destination must be.
        found: what it is.
    """

    def __init__(self, out, expected, found):
        self.out, self.expected, self.found = str(out), expected, found
        super().__init__(f"--out {out}: expected {expected}, found {found}")


def _listing(names, limit=3):
    names = sorted(names)
    shown = ", ".join(names[:limit])
    return shown + (f" and {len(names) - limit} more" if len(names) > limit else "")


def _entries(folder):
    """Relative paths under ``folder`` (folders end in ``/``), symbolic links not followed."""
    stack = [(Path(folder), "")]
    while stack:
        path, prefix = stack.pop()
        with os.scandir(path) as it:
            for entry in it:
                rel = prefix + entry.name
                if entry.is_dir(follow_symlinks=False):
                    yield rel + "/"
                    stack.append((Path(entry.path), rel + "/"))
                else:
                    yield rel


def read_marker(folder):
    """The marker of a results folder fenicsvoid wrote (dict), or None if it has none."""
    try:
        marker = json.loads((Path(folder) / MARKER).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if (not isinstance(marker, dict) or not isinstance(marker.get("files"), list)
            or not all(isinstance(f, str) for f in marker["files"])):
        return None
    return marker


def _earlier_summary(folder):
    """True if ``folder/summary.json`` is a fenicsvoid summary (a JSON object with "scene")."""
    try:
        doc = json.loads((Path(folder) / "summary.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return isinstance(doc, dict) and "scene" in doc


def _protected(dest, case_file):
    """What ``dest`` is if it is a folder a run must never replace, else None."""
    try:
        cwd = Path.cwd().resolve()
    except OSError:
        cwd = None
    if cwd is not None:
        if dest == cwd:
            return f"the working folder {cwd}"
        if dest in cwd.parents:
            return f"{dest}, a parent of the working folder {cwd}"
    if case_file is not None and Path(case_file).exists():
        case_file = Path(case_file).resolve()
        if dest == case_file:
            return f"the case file {case_file}"
        if dest == case_file.parent:
            return f"the folder holding the case file ({dest})"
        if dest in case_file.parent.parents:
            return f"{dest}, a parent of the folder holding the case file {case_file}"
    return None


def check_destination(out, *, case_file=None, force=False):
    """Check that a run may write its results folder at ``out`` (nothing is written).

    Args:
        out: the destination as given (``--out``).
        case_file: the case file of the run (its folder and the parents are refused).
        force: also replace an earlier results folder without a marker.

    Returns:
        The destination with symbolic links resolved (the folder that will be replaced).

    Raises:
        DestinationError: the destination is one of those refused (module docstring).
    """
    raw = Path(out)
    link = raw.is_symlink()
    dest = raw.resolve()
    via = "a symbolic link to " if link else ""
    if link and not dest.exists():
        raise DestinationError(out, EXPECTED, f"a symbolic link to the missing {dest}")
    what = _protected(dest, case_file)
    if what is not None:
        raise DestinationError(out, EXPECTED, via + what)
    if not dest.exists():
        return dest
    if not dest.is_dir():
        raise DestinationError(out, EXPECTED, f"{via}a file ({dest})")
    try:
        if next(_entries(dest), None) is None:
            return dest
        marker = read_marker(dest)
        entries = set(_entries(dest)) if marker is not None else set()
    except OSError as err:
        raise DestinationError(out, "a folder that can be read",
                               f"{via}{err.filename}: {err.strerror}") from None
    if marker is not None:
        foreign = entries - set(marker["files"]) - {MARKER}
        if foreign:
            raise DestinationError(
                out, "a results folder holding only the files fenicsvoid wrote there",
                f"{via}{_listing(foreign)} added to it (not written by fenicsvoid: move "
                f"{'it' if len(foreign) == 1 else 'them'} away or choose another --out)")
    elif _earlier_summary(dest):
        if not force:
            raise DestinationError(
                out, f"{EXPECTED} (one carries the marker {MARKER})",
                f"{via}an earlier results folder without a marker: replace it with --force")
    else:
        names = [e.name + ("/" if e.is_dir(follow_symlinks=False) else "")
                 for e in os.scandir(dest)]
        raise DestinationError(out, EXPECTED,
                               f"{via}a folder that fenicsvoid did not write, holding "
                               f"{_listing(names)}")
    if not os.access(dest, os.W_OK | os.X_OK):
        raise DestinationError(out, "a results folder that can be replaced",
                               f"{via}a folder without write permission ({dest})")
    return dest


class ResultsFolder:
    """A destination folder filled atomically, never over anything fenicsvoid did not write.

    The destination is checked (:func:`check_destination`) on entry and again just before the
    swap; the files are staged in ``results/`` of the scratch folder; on success the marker is
    written, the old folder (if any) is moved into the scratch folder and the staged one renamed
    into place, with SIGINT/SIGTERM held (:func:`fenicsvoid.scratch.uninterrupted`).

    Args:
        destination: the folder the results end up in (created or replaced).
        scratch: the run's scratch folder (the CLI's); None makes one beside the destination and
            removes it at the end.
        scene: scene name, recorded in the marker.
        case_file: the case file, recorded in the marker; its folder is refused.
        force: replace an earlier results folder without a marker.

    Raises:
        DestinationError: on entry or at the swap, for a destination that is refused.

    Example:
        >>> with ResultsFolder("results/run") as out:   # doctest: +SKIP
        ...     out.write_json("summary.json", {...})
    """

    def __init__(self, destination, *, scratch=None, scene=None, case_file=None, force=False):
        self.out = destination
        self.destination = Path(destination).resolve()
        self.scratch = None if scratch is None else Path(scratch)
        self.scene, self.case_file, self.force = scene, case_file, force
        self.path = None
        self._own = None

    def _check(self):
        return check_destination(self.out, case_file=self.case_file, force=self.force)

    def __enter__(self):
        from fenicsvoid import scratch

        self.destination = self._check()
        base = self.scratch
        if base is None:
            try:
                self._own = scratch.Scratch(self.destination)
            except OSError as err:
                raise DestinationError(self.out, "a destination whose parent can be written",
                                       f"{err.filename}: {err.strerror}") from None
            base = self._own.path
        self.path = base / "results"
        self.path.mkdir()
        return self

    def __exit__(self, exc_type, exc, tb):
        committed = False
        try:
            if exc_type is None:
                self._commit()
                committed = True
        finally:
            if not committed and self.path is not None:
                shutil.rmtree(self.path, ignore_errors=True)
            if self._own is not None:
                self._own.remove(success=committed)
        return False

    def manifest(self):
        """Every file and folder staged so far (relative, folders ending in ``/``), sorted."""
        return sorted(set(_entries(self.path)) - {MARKER})

    def _commit(self):
        import fenicsvoid
        from fenicsvoid import scratch

        marker = {"fenicsvoid": fenicsvoid.__version__, "scene": self.scene,
                  "case_file": None if self.case_file is None else
                  str(Path(self.case_file).resolve() if Path(self.case_file).exists()
                      else self.case_file),
                  "files": self.manifest()}
        with open(self.path / MARKER, "w", encoding="utf-8") as f:
            json.dump(marker, f, indent=2)
            f.write("\n")
        dest = self._check()  # the user may have added a file since the run started
        old = self.path.parent / "old"
        scratch.check_interrupted()  # a signal a library swallowed: no commit after it
        with scratch.uninterrupted():
            moved = False
            if dest.exists():
                os.rename(dest, old)
                moved = True
            try:
                os.rename(self.path, dest)
            except OSError:
                if moved:
                    os.rename(old, dest)
                raise
        shutil.rmtree(old, ignore_errors=True)
        self.path = dest

    def file(self, name):
        """Path of a file inside the (temporary) folder."""
        return self.path / name

    def write_json(self, name, data):
        """Write JSON with non-finite numbers as null (see module docstring)."""
        with open(self.file(name), "w", encoding="utf-8") as f:
            json.dump(_plain(data), f, indent=2, allow_nan=False)
            f.write("\n")

    def write_csv(self, name, columns, units):
        """Write a table as CSV, every header cell ``name [unit]`` (module docstring).

        Args:
            name: file name inside the folder (may include a sub-folder that exists).
            columns: ordered dict of equal-length 1D columns, bare name → values (floats,
                integers or booleans).
            units: column name → unit string (``""`` for dimensionless, written ``[-]``);
                every column needs one, keys that are not columns are ignored.

        Raises:
            ValueError: a column without a unit, or a name or unit that the header cannot carry
                (a programming error in a scene).
        """
        names = list(columns)
        cells = _header_cells(name, names, units)
        data = np.column_stack([np.asarray(columns[n], dtype=float) for n in names])
        with open(self.file(name), "w", newline="", encoding="utf-8") as f:
            writer = csv.writer(f)
            writer.writerow(cells)
            writer.writerows([f"{v:.12g}" for v in row] for row in data)

    def write_npz(self, name, columns, units):
        """Write a table as compressed binary ``.npz``: one array per column and ``units``.

        ``units`` in the file is a JSON object (a 0-d string array), column → unit, ``""`` for
        dimensionless; :func:`read_npz` reads it back.

        Args:
            name: file name inside the folder, ending in ``.npz``.
            columns: ordered dict of equal-length 1D columns, bare name → values.
            units: column name → unit string, as for :meth:`write_csv`.

        Raises:
            ValueError: as :meth:`write_csv`, or a column named ``units``.
        """
        names = list(columns)
        _header_cells(name, names, units)
        if "units" in names:
            raise ValueError(f"{name}: a column may not be named 'units' (the units array)")
        arrays = {n: np.asarray(columns[n], dtype=float) for n in names}
        unit_map = {n: "" if units[n] == "-" else units[n] for n in names}
        np.savez_compressed(self.file(name), **arrays, units=np.array(json.dumps(unit_map)))


_NAME = re.compile(r"[A-Za-z0-9_]+")
_CELL = re.compile(r"(?P<name>[A-Za-z0-9_]+) \[(?P<unit>[^\[\]]+)\]")


def _header_cells(table, names, units):
    """The header cells ``name [unit]`` of a table, after checking names and units."""
    missing = [n for n in names if n not in units or units[n] is None]
    if missing:
        raise ValueError(f"{table}: columns without a unit: {missing}")
    bad = [n for n in names if not _NAME.fullmatch(str(n))]
    if bad:
        raise ValueError(f"{table}: column names must be letters, digits and '_': {bad}")
    bad = [n for n in names if not isinstance(units[n], str)
           or any(c in units[n] for c in "[],\n\r")]
    if bad:
        raise ValueError(f"{table}: units must be strings without brackets, commas or line "
                         f"breaks: {[(n, units[n]) for n in bad]}")
    return [f"{n} [{units[n] or '-'}]" for n in names]


def read_csv(path):
    """Read a table written by :meth:`ResultsFolder.write_csv` (module docstring).

    Args:
        path: the CSV file.

    Returns:
        ``(columns, units)``: bare column name → float array (n,), in file order, and bare
        column name → unit (``""`` for ``[-]``); ``units`` is None for a table written before
        units were stated (a header of bare names).

    Raises:
        ValueError: a header that mixes cells with and without units, a repeated column, or a
            row of the wrong length or with a value that is not a number.
    """
    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    if not rows:
        raise ValueError(f"{path}: expected a header row, found an empty file")
    header, body = rows[0], [r for r in rows[1:] if r]
    matches = [_CELL.fullmatch(cell) for cell in header]
    if all(matches):
        names = [m["name"] for m in matches]
        units = {m["name"]: "" if m["unit"] == "-" else m["unit"] for m in matches}
    elif not any(matches):
        names, units = [cell.strip() for cell in header], None
    else:
        raise ValueError(f"{path}: header cells without a unit beside cells with one: "
                         f"{[c for c, m in zip(header, matches, strict=True) if not m]}")
    if len(set(names)) != len(names):
        raise ValueError(f"{path}: repeated column names in the header {header}")
    bad = [k + 2 for k, r in enumerate(body) if len(r) != len(names)]
    if bad:
        raise ValueError(f"{path}: rows {bad[:5]} do not have {len(names)} values")
    try:
        data = np.array(body, dtype=float).reshape(len(body), len(names))
    except ValueError as err:
        raise ValueError(f"{path}: expected numbers in every row: {err}") from None
    return {n: data[:, j].copy() for j, n in enumerate(names)}, units


def read_npz(path):
    """Read a table written by :meth:`ResultsFolder.write_npz`.

    Args:
        path: the ``.npz`` file.

    Returns:
        ``(columns, units)`` as :func:`read_csv` (units never None).
    """
    with np.load(path, allow_pickle=False) as z:
        units = json.loads(str(z["units"]))
        columns = {n: z[n] for n in units}
    return columns, units


PARAVIEW_SUFFIXES = (".xdmf", ".vtu", ".vtp", ".vti", ".pvd", ".pvtu")
"""Files of a results folder that ParaView opens (the index lists them)."""

PARAVIEW_INDEX = "open_in_paraview.py"
"""The run's ParaView index: ``paraview --script=open_in_paraview.py`` (or ``pvpython``)."""


def write_paraview_index(folder):
    """Write :data:`PARAVIEW_INDEX` into a staged results folder if it holds ParaView files.

    The script opens every file of :data:`PARAVIEW_SUFFIXES` in the folder (sub-folders
    included, sorted) with ParaView's own reader choice (``OpenDataFile``), named by its path,
    shows it and resets the camera. Paths are relative to the script, so the folder can be
    moved or copied.

    Args:
        folder: a :class:`ResultsFolder` (inside its ``with``).

    Returns:
        The relative paths listed (empty: no script written).
    """
    root = Path(folder.path)
    files = sorted(str(p.relative_to(root)) for p in root.rglob("*")
                   if p.is_file() and p.suffix in PARAVIEW_SUFFIXES)
    if not files:
        return []
    listing = "".join(f"    {f!r},\n" for f in files)
    folder.file(PARAVIEW_INDEX).write_text(
        '"""Open this run\'s fields in ParaView: paraview --script=open_in_paraview.py"""\n\n'
        "import os\n\n"
        "from paraview.simple import (GetActiveViewOrCreate, OpenDataFile, RenameSource,\n"
        "                             Render, ResetCamera, Show)\n\n"
        "try:  # pvpython sets __file__; paraview --script may not: run it from this folder\n"
        "    HERE = os.path.dirname(os.path.abspath(__file__))\n"
        "except NameError:\n"
        "    HERE = os.getcwd()\n"
        f"FILES = [\n{listing}]\n\n"
        "view = GetActiveViewOrCreate(\"RenderView\")\n"
        "for name in FILES:\n"
        "    source = OpenDataFile(os.path.join(HERE, name))\n"
        "    RenameSource(name, source)\n"
        "    Show(source, view)\n"
        "ResetCamera(view)\n"
        "Render(view)\n", encoding="utf-8")
    return files


def summary(case, results, units, *, wall_time, notes=(), stage_times=None):
    """Assemble the ``summary.json`` document.

    Results sit at the top level under the names each scene's issue fixes (the public
    contract); ``units`` maps each result to its unit.

    Args:
        case: the validated :class:`fenicsvoid.cases.Case`.
        results: result name → value (numbers, arrays, None).
        units: result name → unit string ("" for dimensionless); every result needs one.
        wall_time: seconds for the run.
        notes: remarks on how the case was read or solved.
        stage_times: optional :class:`fenicsvoid.progress.StageTimes` of the run: written as
            ``stage_times`` (stage → s, rank 0's clock, in the order the stages began) and
            ``stage_counts`` (how often each was entered).

    Returns:
        The summary as a JSON-ready dict.

    Raises:
        ValueError: if a result has no unit (a programming error in a scene).
    """
    missing = sorted(set(results) - set(units))
    if missing:
        raise ValueError(f"results without a unit: {missing}")
    doc = {"scene": case.scene, "title": case.title}
    doc.update(_plain(results))
    doc["units"] = {k: units[k] for k in results}
    doc["wall_time"] = float(wall_time)
    if stage_times is not None:
        doc["stage_times"] = {k: float(v) for k, v in stage_times.times.items()}
        doc["stage_counts"] = dict(stage_times.counts)
    doc["notes"] = list(notes)
    doc["versions"] = package_versions()
    doc["case"] = _plain(case.as_dict(), infinite_as_string=True)
    doc["case_file"] = str(case.path)
    return doc
