# SPDX-License-Identifier: MIT
"""Command line: ``fenicsvoid run CASE [--out DIR] [--force]``, ``cases [--path]``, ``check CASE``.

CASE is a TOML case file, or the name of a case shipped with fenicsvoid (``fenicsvoid cases``
lists them; ``fenicsvoid run jeffery_shear``); a file of that name in the working folder wins.

``--set KEY=VALUE`` (``run`` and ``check``, repeatable) sets a key of the case for this run
before it is checked: ``--set orientation.C_I=0.001``. Several values, ``--set
orientation.C_I=0.001,0.01,0.1``, run an ensemble: one member per combination of the values,
spread over MPI sub-communicators, each member a results folder inside ``--out`` beside the
table ``ensemble.csv`` (:mod:`fenicsvoid.sweep`).

``fenicsvoid convert VOLUME STORE.zarr`` writes a micro-CT volume of any format (``.npy``, raw,
TIFF, a folder of TIFF slices, HDF5, zarr) into a chunked zarr store, out of core
(:func:`fenicsvoid.microct.lazy.convert_to_zarr`), so that the next runs start from it: exit 0,
or 2 with one line for a volume or store it refuses (nothing is left behind).

Exit status of ``run``:

* 0: success; the results folder is in place.
* 2: input that cannot be run, found before any computation: an invalid case file
  (:class:`fenicsvoid.cases.CaseError`) or a refused ``--out``
  (:class:`fenicsvoid.output.DestinationError`: the working folder or a parent of it, the case
  file's folder or a parent of it, the case file, a folder or file fenicsvoid did not write, a
  destination whose parent cannot be created or written). One line, nothing written.
* 3: a numerical failure (a ``RuntimeError`` from a scene or solver, or the results could not be
  written): one line ``fenicsvoid: run failed: ...``; an earlier result in ``DIR`` is kept.
* 130 / 143: interrupted by SIGINT (Ctrl-C) / SIGTERM: one line, the scratch folder removed.
* 1: a bug (any other exception): its traceback is shown.

``check`` exits with 0 for a valid case and 2 otherwise. Everything a run writes before it
succeeds lives in one hidden scratch folder beside the destination (:mod:`fenicsvoid.scratch`),
removed on every exit; the results are staged there and renamed into place (the marker and the
rules of :mod:`fenicsvoid.output`). ``--out`` defaults to ``results/<case file stem>`` and obeys
the same rules.

Under ``mpirun`` every rank runs the scene (dolfinx scenes are collective); rank 0 checks the
destination, owns the scratch folder, writes, and prints the one-line messages (every failure
is raised on every rank; a bug shows its traceback on the rank where it happened). MPI and
numpy are imported once the signal handlers are in place (Open MPI's start-up alone takes about
half a second), so an early Ctrl-C too ends with one line.
"""

import argparse
import contextlib
import importlib
import inspect
import signal
import sys
import time
from pathlib import Path

from fenicsvoid import cases, conventions, progress, scratch

SCENE_MODULES = {scene: cases.scene_module_name(scene) for scene in cases.SCENES}
"""Scene name → module exposing ``run(case, comm) -> Result`` (from :data:`cases.SCENES`)."""


def _cmd_cases(args):
    if args.path:
        print(cases.bundled_folder())
        return 0
    rows = cases.bundled_cases()
    width = max((len(p.name) for p, _, _ in rows), default=0)
    for path, scene, title in rows:
        print(f"{path.name:<{width}}  {scene:<10}  {title}")
    return 0


def load_case(path, values=None):
    """Read and check a case file on rank 0 and hand the case to every rank.

    The checks may read more than the case file (a micro-CT volume is streamed once,
    :mod:`fenicsvoid.microct.case`): one rank does it. Under ``mpirun`` every rank gets the
    same :class:`fenicsvoid.cases.Case` or raises the same :class:`fenicsvoid.cases.CaseError`.

    Args:
        path: the case file.
        values: optional ``{dotted key: value}`` set before the check (``--set``,
            :mod:`fenicsvoid.sweep`).
    """
    from mpi4py import MPI

    from fenicsvoid import sweep

    def unreadable(exc):
        return cases.CaseError(path, "file", "a case file and input files that can be read",
                               f"{exc.filename}: {exc.strerror}")

    return _on_root(MPI.COMM_WORLD, lambda: sweep.case_with(path, values or {}),
                    os_error=unreadable)


def _settings(args, path):
    """The ``--set`` arguments: (keys with one value, the ensemble's members or None).

    Raises:
        CaseError: a ``--set`` that cannot be read (exit status 2, before any computation).
    """
    from fenicsvoid import sweep

    settings = []
    for text in args.settings:
        try:
            settings.append(sweep.parse_setting(text))
        except ValueError as err:
            raise cases.CaseError(path, f"--set {text}", "KEY=VALUE or KEY=V1,V2,... with "
                                  "TOML values", str(err)) from None
    twice = sweep.repeated_keys(settings)
    if twice:
        raise cases.CaseError(path, "--set", "each key once", f"{', '.join(twice)} more than "
                              "once (give its values together: KEY=V1,V2)")
    fixed = {s.key: s.values[0] for s in settings if len(s.values) == 1}
    several = [s for s in settings if len(s.values) > 1]
    grid = sweep.members(several) if several else None
    return fixed, grid


def _cmd_check(args):
    path = cases.find_case(args.case)
    fixed, grid = _settings(args, path)
    if grid is None:
        case = load_case(path, fixed)
        print(f"{args.case}: valid {case.scene} case: {case.title}")
        return 0
    for values in grid:
        case = load_case(path, {**fixed, **values})
    print(f"{args.case}: valid {case.scene} case: {case.title}; {len(grid)} ensemble members "
          "valid")
    return 0


def _cmd_convert(args):
    from fenicsvoid.microct import lazy

    keys = {"byte_order": args.byte_order, "offset": args.offset, "axes": args.axes,
            "content": args.content, "dataset": args.dataset}
    if args.shape:
        keys["shape"] = tuple(args.shape)
    if args.dtype:
        keys["dtype"] = args.dtype
    chunks = None if not args.chunks else (args.chunks[0] if len(args.chunks) == 1
                                          else tuple(args.chunks))
    attrs = {"voxel_size": args.voxel_size} if args.voxel_size else None
    try:
        info = lazy.convert_to_zarr(args.volume, args.store, chunks=chunks, attrs=attrs,
                                    progress=not args.quiet, **keys)
    except ValueError as err:
        _say(f"convert refused: {err}")
        return 2
    print(f"fenicsvoid: {args.store}: {' × '.join(map(str, info.shape))} {info.dtype} voxels "
          f"in chunks of {' × '.join(map(str, info.chunks))}", flush=True)
    return 0


class PeerFailure(Exception):
    """A bug on rank 0 while the other ranks waited: its traceback is shown on rank 0."""


def _on_root(comm, work, *, os_error):
    """Run ``work()`` on rank 0 and hand its outcome to every rank (no rank left waiting).

    Args:
        comm: MPI communicator.
        work: callable without arguments, run on rank 0.
        os_error: maps an ``OSError`` of ``work`` to the exception every rank raises.

    Returns:
        What ``work`` returned (on every rank).

    Raises:
        DestinationError, CaseError: on every rank, if ``work`` raised one.
        RuntimeError: on every rank, if ``work`` raised one.
        Exception: ``os_error(exc)`` on every rank for an ``OSError``; for any other exception
            (a bug) the exception itself on rank 0 and :class:`PeerFailure` on the others.
    """
    from fenicsvoid import output

    payload, failure = None, None
    if comm.rank == 0:
        try:
            payload = ("ok", work())
        except output.DestinationError as exc:
            payload = ("destination", (exc.out, exc.expected, exc.found))
        except cases.CaseError as exc:
            payload = ("case", (exc.file, exc.key, exc.expected, exc.found))
        except OSError as exc:
            payload = ("os", exc)
        except RuntimeError as exc:
            payload = ("runtime", str(exc))
        except Exception as exc:  # a bug: the others must not wait for a broadcast
            failure = exc
            payload = ("bug", f"{type(exc).__name__}: {exc}")
    output.wait_for_root(comm)  # the others sleep meanwhile instead of spinning a core
    status, value = comm.bcast(payload, root=0)
    if status == "ok":
        return value
    if status == "destination":
        raise output.DestinationError(*value)
    if status == "case":
        raise cases.CaseError(*value)
    if status == "os":
        raise os_error(value)
    if status == "runtime":
        raise RuntimeError(value)
    if failure is not None:
        raise failure
    raise PeerFailure(f"rank 0 failed: {value}")


def run_case(case, out, comm, *, force=False, banner=None, quiet=False, settings=None):
    """Run a validated case and write its results folder (rank 0 writes).

    The destination is checked and the scratch folder created beside it before the scene runs;
    the scratch folder is removed on every exit (exceptions, SIGINT/SIGTERM under
    :func:`fenicsvoid.scratch.handle_signals`), without an MPI call on the way out: by rank 0,
    and by any rank interrupted while the scene computes (rank 0 may then be waiting for it in
    a collective, to be killed there by ``mpirun``).

    Args:
        case: a :class:`fenicsvoid.cases.Case`.
        out: destination folder (:func:`fenicsvoid.output.check_destination`).
        comm: MPI communicator the scene runs on.
        force: replace an earlier results folder that has no marker.
        banner: a line printed (rank 0) once the destination is accepted.
        quiet: no banner.
        settings: the ``--set`` keys this case was made with (``{key: value}``), recorded in
            ``summary.json`` as ``set``.

    Returns:
        The summary dict (on every rank).

    Raises:
        DestinationError: ``out`` is refused, before any computation (on every rank).
        RuntimeError: the scene failed, or the results could not be written (on every rank).
    """
    from mpi4py import MPI

    from fenicsvoid import output

    run_scratch = None

    def prepare():
        nonlocal run_scratch
        dest = output.check_destination(out, case_file=case.path, force=force)
        scratch.remove_stale(dest)
        run_scratch = scratch.Scratch(dest)
        return str(run_scratch.path), [str(p) for p in run_scratch.created_parents]

    def unwritable(exc):
        return output.DestinationError(out, "a destination whose parent can be written",
                                       f"{exc.filename}: {exc.strerror}")

    committed = computing = False
    try:
        # Every rank must know the scratch folder before rank 0 goes on without it: rank 0
        # creates it only once all ranks are here, and signals wait until each rank holds it.
        with scratch.uninterrupted():
            comm.barrier()
            path, created = _on_root(comm, prepare, os_error=unwritable)
            path = Path(path)
            computing = True  # until every rank has left the scene: the allreduce below
        if banner is not None and comm.rank == 0 and not quiet:
            print(banner, flush=True)
        scene = importlib.import_module(SCENE_MODULES[case.scene])
        start = time.perf_counter()
        # scenes that write files collectively (fields) keep them in the run's scratch folder
        extra = {"scratch": path} if "scratch" in inspect.signature(scene.run).parameters else {}
        with progress.recording() as stages:
            result = scene.run(case, comm, **extra)
        wall = comm.allreduce(time.perf_counter() - start, op=MPI.MAX)
        computing = False
        stages = comm.bcast(stages, root=0)  # rank 0's clock on every rank (one summary)
        doc = output.summary(case, result.results, result.units, wall_time=wall,
                             notes=result.notes, stage_times=stages)
        if settings:
            doc["set"] = dict(settings)
        doc["conventions"] = conventions.of_case(case)

        def write():
            with output.ResultsFolder(out, scratch=path, scene=case.scene,
                                      case_file=case.path, force=force) as folder:
                result.write(folder)
                output.write_paraview_index(folder)
                folder.write_json("summary.json", doc)

        def failed(exc):
            return RuntimeError(f"writing the results to {out} failed: {exc}")

        _on_root(comm, write, os_error=failed)
        committed = True
    except BaseException:
        if comm.rank > 0 and computing and scratch.signal_received() is not None:
            # rank 0 may wait in a collective for this rank and be killed there: remove its
            # folder from here too (before that allreduce rank 0 neither stages nor commits)
            with scratch.uninterrupted():
                scratch.remove_folder(path, created, success=False)
        raise
    finally:
        if run_scratch is not None:  # rank 0; no collective here (signal path)
            with scratch.uninterrupted():
                run_scratch.remove(success=committed)
    return doc


def _cmd_run(args):
    from mpi4py import MPI

    scratch.import_gmsh()  # before a scene does, so that Ctrl-C stays handled (scratch.py)
    path = cases.find_case(args.case)
    fixed, grid = _settings(args, path)
    comm = MPI.COMM_WORLD
    out = Path(args.out) if args.out else Path("results") / path.stem
    if grid is not None:
        return _run_ensemble(args, path, fixed, grid, out, comm)
    case = load_case(path, fixed)
    doc = run_case(case, out, comm, force=args.force, quiet=args.quiet, settings=fixed,
                   banner=f"fenicsvoid: {case.scene} — {case.title or path.name}")
    if comm.rank == 0 and not args.quiet:
        from fenicsvoid import console

        for line in console.headline_lines(doc):
            print(f"fenicsvoid:   {line}", flush=True)
        print(f"fenicsvoid: done in {doc['wall_time']:.2f} s; results in {out}/", flush=True)
    return 0


def _run_ensemble(args, path, fixed, grid, out, comm):
    from fenicsvoid import sweep

    table, failed = sweep.run_ensemble(path, fixed, grid, out, comm, force=args.force,
                                       quiet=args.quiet)
    if comm.rank == 0 and not args.quiet:
        print(f"fenicsvoid: {len(table) - failed} of {len(table)} members done; table in "
              f"{out}/ensemble.csv", flush=True)
    if failed:
        _say(f"run failed: {failed} of {len(table)} ensemble members failed (their reasons "
             f"in {out}/ensemble.csv)")
        return 3
    return 0


def main(argv=None):
    """Entry point of the ``fenicsvoid`` command (returns the exit status, module docstring)."""
    from fenicsvoid import __version__, console

    first, _, rest = __doc__.partition("\n")
    parser = argparse.ArgumentParser(prog="fenicsvoid", description=console.plain(first),
                                     epilog=console.plain(rest.strip()),
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"fenicsvoid {__version__}")
    # -v/-q/--log before or after the command: the command's copies go to their own names
    # and are added to the top level's below (-v run x -v is -vv)
    common = argparse.ArgumentParser(add_help=False)
    for where, prefix in ((parser, ""), (common, "command_")):
        where.add_argument("--log", metavar="FILE", dest=f"{prefix}log", default=None,
                           help="also write every log record (INFO and up, all packages) to "
                                "FILE")
        where.add_argument("-v", "--verbose", action="count", dest=f"{prefix}verbose",
                           default=0, help="more output: -v fenicsvoid's debug lines, -vv "
                                           "other packages' INFO lines too")
        where.add_argument("-q", "--quiet", action="store_true", dest=f"{prefix}quiet",
                           default=False,
                           help="warnings and errors only: no progress, no results lines")
    set_help = ("set a case key for this run (dotted: orientation.C_I=0.01; TOML values); "
                "several values (KEY=V1,V2,...) run an ensemble, one member per combination")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("run", help="run a case file", parents=[common])
    p.add_argument("case", help="case file (TOML), or the name of a bundled case")
    p.add_argument("--out", help="results folder (default results/<case name>)")
    p.add_argument("--force", action="store_true",
                   help="replace an earlier results folder that has no marker")
    p.add_argument("--set", action="append", default=[], dest="settings",
                   metavar="KEY=VALUE", help=set_help)
    p.set_defaults(func=_cmd_run)
    p = sub.add_parser("cases", help="list the bundled case files", parents=[common])
    p.add_argument("--path", action="store_true", help="print the folder that holds them")
    p.set_defaults(func=_cmd_cases)
    p = sub.add_parser("check", help="validate a case file without running it",
                       parents=[common])
    p.add_argument("case", help="case file (TOML), or the name of a bundled case")
    p.add_argument("--set", action="append", default=[], dest="settings",
                   metavar="KEY=VALUE", help=set_help)
    p.set_defaults(func=_cmd_check)
    p = sub.add_parser("convert", help="write a micro-CT volume into a chunked zarr store",
                       parents=[common])
    p.add_argument("volume", help=".npy, raw, .tif/.tiff, a folder of TIFF slices, .h5, .zarr")
    p.add_argument("store", help="the zarr store to create (a new folder ending in .zarr)")
    p.add_argument("--shape", type=int, nargs=3, metavar=("P", "M", "N"),
                   help="planes, rows, columns (raw files)")
    p.add_argument("--dtype", default="", help="voxel type (raw files), e.g. uint16")
    p.add_argument("--byte-order", default="little", choices=("little", "big"))
    p.add_argument("--offset", type=int, default=0, help="header bytes (raw files)")
    p.add_argument("--axes", default="zyx", help="physical axis of each array axis")
    p.add_argument("--content", default="grey", choices=("grey", "labels"))
    p.add_argument("--dataset", default="", help="dataset of an HDF5 file or zarr group")
    p.add_argument("--chunks", type=int, nargs="+", metavar="C",
                   help="chunk side, or three sides (default: 256³-voxel-class cubes)")
    p.add_argument("--voxel-size", type=float, default=0.0, help="voxel size in m (stored)")
    p.set_defaults(func=_cmd_convert)
    args = parser.parse_args(argv)
    args.verbose += getattr(args, "command_verbose", 0)
    args.quiet = args.quiet or getattr(args, "command_quiet", False)
    args.log = getattr(args, "command_log", None) or args.log
    try:
        console.configure(quiet=args.quiet, verbose=args.verbose, log_file=args.log)
    except OSError as err:  # before any computation: one line, as for a refused --out
        _say(f"error: --log {args.log}: {err.strerror or err}")
        return 2
    try:
        with scratch.handle_signals():
            status = _dispatch(args)
    except BaseException as err:
        signum = scratch.signal_received()
        if signum is None and isinstance(err, KeyboardInterrupt):
            signum = signal.SIGINT  # a Ctrl-C before the handlers were installed
        if signum is None:
            raise  # a bug: its traceback, exit status 1
        _say("interrupted" if signum == signal.SIGINT else "interrupted by SIGTERM")
        return 128 + signum
    if scratch.signal_received() is not None:  # swallowed by a library on the way
        _say("interrupted" if scratch.signal_received() == signal.SIGINT
             else "interrupted by SIGTERM")
        return 128 + scratch.signal_received()
    return status


def _dispatch(args):
    """Run a command; the exit status of an expected failure, after its one line."""
    from mpi4py import MPI  # noqa: F401  (MPI_Init once Ctrl-C is handled)

    from fenicsvoid import output

    try:
        return args.func(args)
    except (cases.CaseError, output.DestinationError, RuntimeError, PeerFailure) as err:
        if scratch.signal_received() is not None:
            raise  # a signal a library turned into this on its way out
        if isinstance(err, PeerFailure):
            return 1
        if isinstance(err, RuntimeError):
            _say(f"run failed: {err}")
            return 3
        _say(f"error: {err}")
        return 2


def _say(message):
    """One line on stderr, from rank 0 only (no MPI call: this runs in signal paths too)."""
    rank = 0
    mpi = sys.modules.get("mpi4py.MPI")
    if mpi is not None:
        with contextlib.suppress(Exception):
            rank = mpi.COMM_WORLD.rank
    if rank == 0:
        print(f"fenicsvoid: {message}", file=sys.stderr, flush=True)


if __name__ == "__main__":
    sys.exit(main())
