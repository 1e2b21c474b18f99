# SPDX-License-Identifier: MIT
"""Command line: ``fenicsvoid run CASE.toml [--out DIR]``, ``cases``, ``check CASE.toml``.

Exit status: 0 on success, 2 for a case file that cannot be run (nothing is written), 1 when a
solver fails (the temporary results folder is removed; an earlier result in ``DIR`` is kept).
Under ``mpirun`` every rank runs the scene (dolfinx scenes are collective); rank 0 writes.
"""

import argparse
import importlib
import inspect
import sys
import time
from pathlib import Path

from mpi4py import MPI

from fenicsvoid import cases, output

SCENE_MODULES = {"jeffery": "fenicsvoid.jeffery.scene",
                 "orientation": "fenicsvoid.orientation.scene",
                 "fibre": "fenicsvoid.fibre.scene",
                 "microct": "fenicsvoid.microct.scene",
                 "rve": "fenicsvoid.homogenization.scene",
                 "deposition": "fenicsvoid.deposition.scene",
                 "multiscale": "fenicsvoid.coupling.scene"}
"""Scene name → module exposing ``run(case, comm) -> Result``."""


def _cmd_cases(args):
    rows = cases.bundled_cases()
    width = max((len(p.name) for p, _, _ in rows), default=0)
    for path, scene, title in rows:
        print(f"{path.name:<{width}}  {scene:<10}  {title}")
    return 0


def _cmd_check(args):
    case = cases.load_case(args.case)
    print(f"{args.case}: valid {case.scene} case: {case.title}")
    return 0


def run_case(case, out, comm):
    """Run a validated case and write its results folder (rank 0).

    Args:
        case: a :class:`fenicsvoid.cases.Case`.
        out: destination folder.
        comm: MPI communicator the scene runs on.

    Returns:
        The summary dict (on every rank).
    """
    scene = importlib.import_module(SCENE_MODULES[case.scene])
    start = time.perf_counter()
    # a scene whose run() takes ``out`` keeps its scratch files next to the results folder
    extra = {"out": out} if "out" in inspect.signature(scene.run).parameters else {}
    result = scene.run(case, comm, **extra)
    wall = comm.allreduce(time.perf_counter() - start, op=MPI.MAX)
    doc = output.summary(case, result.results, result.units, wall_time=wall, notes=result.notes)
    error = None
    if comm.rank == 0:
        try:
            with output.ResultsFolder(out) as folder:
                result.write(folder)
                folder.write_json("summary.json", doc)
        except Exception as exc:  # report on every rank, then fail everywhere
            error = f"{type(exc).__name__}: {exc}"
    error = comm.bcast(error, root=0)
    if error is not None:
        raise RuntimeError(f"writing the results to {out} failed: {error}")
    return doc


def _cmd_run(args):
    case = cases.load_case(args.case)
    comm = MPI.COMM_WORLD
    out = Path(args.out) if args.out else Path("results") / Path(args.case).stem
    if comm.rank == 0:
        print(f"fenicsvoid: {case.scene} — {case.title or Path(args.case).name}", flush=True)
    doc = run_case(case, out, comm)
    if comm.rank == 0:
        print(f"fenicsvoid: done in {doc['wall_time']:.2f} s; results in {out}/", flush=True)
    return 0


def main(argv=None):
    """Entry point of the ``fenicsvoid`` command."""
    parser = argparse.ArgumentParser(prog="fenicsvoid", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("run", help="run a case file")
    p.add_argument("case", help="case file (TOML)")
    p.add_argument("--out", help="results folder (default results/<case name>)")
    p.set_defaults(func=_cmd_run)
    p = sub.add_parser("cases", help="list the bundled case files")
    p.set_defaults(func=_cmd_cases)
    p = sub.add_parser("check", help="validate a case file without running it")
    p.add_argument("case", help="case file (TOML)")
    p.set_defaults(func=_cmd_check)
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except cases.CaseError as err:
        print(f"fenicsvoid: error: {err}", file=sys.stderr)
        return 2
    except RuntimeError as err:
        print(f"fenicsvoid: run failed: {err}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
