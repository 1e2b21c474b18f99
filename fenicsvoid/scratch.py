# SPDX-License-Identifier: MIT
"""Scratch folders of a run, and signals: whatever a run writes on its way is gone on every exit.

A ``fenicsvoid run`` keeps everything it writes before the results are complete in one hidden
folder beside the destination, ``.<NAME>.fenicsvoid-scratch.<host>.<pid>.<random>`` (``NAME``
the destination's name, ``host`` and ``pid`` those of rank 0), holding a marker file
``.fenicsvoid-scratch`` (JSON: pid, host, the process start time, the destination). Inside it:
``fields/`` (files the scenes write collectively, e.g. XDMF/HDF5), ``results/`` (the staged
results folder) and, for the instant of the swap, ``old/`` (the results being replaced). It is
never in the system temporary folder, so the final move into place is one rename on one file
system.

Choices:

* Rank 0 creates the folder (and any missing parents of the destination) before the scene
  runs, and broadcasts its path: a destination whose parent cannot be written fails there,
  before any computation. Rank 0 removes it on every exit: success (after the rename of the
  staged results into place), an exception, SIGINT and SIGTERM. The other ranks write only into
  files rank 0 owns (collective HDF5), so they have nothing of their own; but a rank
  interrupted while the scene computes removes the folder too: rank 0 may be waiting for it in
  a collective and be killed there (seen under ``mpirun``: a SIGTERM while one rank initialised
  PETSc and the other still loaded it). Before the collective that ends the computation rank 0
  neither stages nor commits results, so that removal cannot meet a commit. No MPI call is made
  on the way out (a collective in a signal path deadlocks when a rank is already gone).
* SIGINT and SIGTERM are turned into :class:`Interrupted` (a ``BaseException``, so no
  ``except Exception`` swallows it) while :func:`handle_signals` is active. Inside
  :func:`uninterrupted` (the clean-up, the swap of the results into place) a signal is held and
  raised at its end, so no signal leaves the destination half replaced or the clean-up half
  done. The first signal is remembered (:func:`signal_received`): a library that turns the
  exception into its own (pybind11 into an ``ImportError`` during an import) or swallows it
  does not hide it, and no results are committed after it (:func:`check_interrupted`). Raised
  inside a finaliser (``__del__``, a weakref callback), where Python can only print it as
  "Exception ignored", the signal is sent again, to act where it can propagate.
  Python runs the handler between bytecodes: a signal that arrives inside a long compiled call
  (a factorisation, a gmsh mesh) acts when that call returns.
* Compiled extension modules are initialised with signals held (:class:`_HeldExtensionFinder`,
  active with the handlers): the initialisation of a nanobind module (dolfinx 0.9's ``cpp``)
  calls Python (``enum``) from C++ code that may not throw, so an :class:`Interrupted` raised
  there ends the process in ``std::terminate`` (SIGABRT, no clean-up: seen in about one
  SIGINT in twenty-five during ``import dolfinx`` on Debian 13). Held, the signal acts as soon
  as the module's initialisation returns, in Python.
* gmsh 4.8 sets SIGINT to its default action when imported and restores the handler it found
  then at every ``gmsh.finalize()``: ``fenicsvoid run`` imports it without that reset
  (:func:`import_gmsh`). gmsh 4.13 (Debian 13) sets SIGINT to its default action from
  ``gmsh.initialize()`` to ``gmsh.finalize()`` unless told ``interruptible=False``, which the
  mesh builders do (:func:`fenicsvoid.compat.gmsh_initialize`): a Ctrl-C while a mesh is
  generated then acts when gmsh returns, like any signal inside a compiled call.
* What nothing can clean up: SIGKILL. ``mpirun`` (Open MPI 4.1) answers SIGINT or SIGTERM by
  waiting ``odls_base_sigkill_timeout`` (default 1 s), sending SIGTERM to the ranks (SIGINT
  too arrives as SIGTERM), waiting that long again and sending SIGKILL: the ranks have 1 s.
  The removal takes milliseconds, but a rank inside a long compiled call, or waiting in a
  collective, is killed first (``mpirun --mca odls_base_sigkill_timeout 10`` gives more time).
  Such a folder keeps its recognisable name and marker: the next run to the same destination
  removes it (:func:`remove_stale`) when the marker names this host and a process that no
  longer exists (or a reused pid: a different start time). Nothing else is ever removed: the
  name pattern and a valid marker are both required.
* Scene functions called from Python without the CLI get no scratch folder; the fibre and
  deposition scenes then write their fields into a private temporary folder
  (:func:`field_folder`), moved into the results by ``Result.write`` or removed when the result
  is garbage-collected or at interpreter exit.
"""

import contextlib
import importlib.machinery
import json
import os
import re
import shutil
import signal
import socket
import sys
import tempfile
import threading
import time
import weakref
from pathlib import Path

MARKER = ".fenicsvoid-scratch"
"""Marker file inside every scratch folder fenicsvoid creates."""

_TAG = "fenicsvoid-scratch"
_NAME = re.compile(r"^\.(?P<name>.+)\.fenicsvoid-scratch\.(?P<host>[A-Za-z0-9-]+)\.(?P<pid>\d+)"
                   r"\.[A-Za-z0-9_]+$")
_SIGNALS = (signal.SIGINT, signal.SIGTERM)
_STEM = 80  # characters of the destination's name in the scratch name (names ≤ 255 bytes)


class Interrupted(BaseException):
    """SIGINT or SIGTERM received during a run.

    Args:
        signum: the signal number.
    """

    def __init__(self, signum):
        super().__init__(signum)
        self.signum = int(signum)

    @property
    def exit_status(self):
        """The shell's convention: 128 + the signal number (130 for SIGINT, 143 for SIGTERM)."""
        return 128 + self.signum


_state = {"installed": 0, "deferred": 0, "pending": None, "received": None}


def _on_signal(signum, frame):
    if not _state["installed"]:  # reinstalled by a library after the run: act as the default
        if signum == signal.SIGINT:
            raise KeyboardInterrupt
        signal.signal(signum, signal.SIG_DFL)
        os.kill(os.getpid(), signum)
        return
    _state["received"] = _state["received"] or signum
    if _state["deferred"]:
        _state["pending"] = signum
        return
    raise Interrupted(signum)


def signal_received():
    """The first SIGINT/SIGTERM received inside :func:`handle_signals` (its number), or None.

    A library may turn the :class:`Interrupted` raised inside it into another exception
    (pybind11 makes any error in a module's initialisation an ``ImportError``) or swallow it
    (matplotlib logs an error in its rc file and goes on): this tells that a signal came.
    """
    return _state["received"]


def check_interrupted():
    """Raise :class:`Interrupted` if a signal came, even if a library swallowed it.

    Only inside :func:`handle_signals`: a signal of an earlier block (an interrupted
    ``fenicsvoid`` command in the same interpreter) does not stop a later run called from
    Python, which has no handlers of ours.
    """
    if _state["installed"] and _state["received"] is not None:
        raise Interrupted(_state["received"])


def import_gmsh():
    """Import gmsh (if installed) without letting it reset SIGINT (module docstring).

    gmsh 4.8 runs ``oldsig = signal.signal(SIGINT, SIG_DFL)`` when imported and
    ``signal.signal(SIGINT, oldsig)`` in every ``gmsh.finalize()``. While it is imported here,
    ``signal.signal`` only reports the handler in place, so gmsh records the handler of
    :func:`handle_signals` (call it inside that block) and changes nothing.
    """
    if "gmsh" in sys.modules:
        return
    real = signal.signal
    signal.signal = lambda signum, handler: signal.getsignal(signum)
    try:
        import gmsh  # noqa: F401
    except Exception:  # no gmsh (or it cannot load): nothing to protect against
        pass
    finally:
        signal.signal = real


class _HeldExtensionLoader(importlib.machinery.ExtensionFileLoader):
    """An extension module's loader that holds SIGINT/SIGTERM while its C code runs."""

    def create_module(self, spec):
        with uninterrupted():
            return super().create_module(spec)

    def exec_module(self, module):
        with uninterrupted():
            super().exec_module(module)


class _HeldExtensionFinder:
    """A meta-path finder placed before the path finder.

    It gives extension modules the loader :class:`_HeldExtensionLoader`, every other module
    the path finder's own spec.
    """

    @staticmethod
    def find_spec(fullname, path=None, target=None):
        spec = importlib.machinery.PathFinder.find_spec(fullname, path, target)
        if spec is not None and type(spec.loader) is importlib.machinery.ExtensionFileLoader:
            spec.loader = _HeldExtensionLoader(spec.loader.name, spec.loader.path)
        return spec


def _install_finder():
    """Put :class:`_HeldExtensionFinder` before the path finder; returns whether it did."""
    if _HeldExtensionFinder in sys.meta_path:
        return False
    where = next((i for i, f in enumerate(sys.meta_path)
                  if f is importlib.machinery.PathFinder), len(sys.meta_path))
    sys.meta_path.insert(where, _HeldExtensionFinder)
    return True


@contextlib.contextmanager
def handle_signals():
    """Turn SIGINT and SIGTERM into :class:`Interrupted` inside the block.

    Compiled extension modules imported inside the block are initialised with the signals held
    (module docstring). The previous handlers are restored at the end. Outside the main thread
    (where Python cannot install handlers) the block runs unchanged.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {s: signal.getsignal(s) for s in _SIGNALS}
    previous_hook = sys.unraisablehook

    def unraisable(hook):
        if isinstance(hook.exc_value, Interrupted):  # raised in a finaliser: it cannot leave
            # there; send it again 10 ms later from a thread, for the main thread to act on
            # once out (signal.raise_signal or os.kill here would run the handler here)
            timer = threading.Timer(0.01, os.kill, args=(os.getpid(), hook.exc_value.signum))
            timer.daemon = True
            timer.start()
            return
        previous_hook(hook)

    for s in _SIGNALS:
        signal.signal(s, _on_signal)
    sys.unraisablehook = unraisable
    finder = _install_finder()
    _state.update(installed=_state["installed"] + 1, received=None, pending=None)
    try:
        yield
    finally:
        for s, handler in previous.items():  # None: a handler not set from Python
            signal.signal(s, signal.SIG_DFL if handler is None else handler)
        sys.unraisablehook = previous_hook
        if finder:
            with contextlib.suppress(ValueError):
                sys.meta_path.remove(_HeldExtensionFinder)
        _state["installed"] -= 1


@contextlib.contextmanager
def uninterrupted():
    """Hold SIGINT/SIGTERM (as installed by :func:`handle_signals`) until the block is done.

    Raises:
        Interrupted: at the end of the block, if a signal arrived inside it.
    """
    _state["deferred"] += 1
    try:
        yield
    finally:
        _state["deferred"] -= 1
        signum = _state["pending"]
        if not _state["deferred"] and signum is not None:
            _state["pending"] = None
            raise Interrupted(signum)


def _host():
    return re.sub(r"[^A-Za-z0-9-]", "-", socket.gethostname()) or "host"


def _start_time(pid):
    """Start time of a process in clock ticks since boot (Linux), or None where unknown."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    # the command name (field 2) may hold spaces and parentheses: split after its last ')'
    fields = stat[stat.rfind(")") + 2:].split()
    return int(fields[19]) if len(fields) > 19 else None


def _alive(pid, start):
    """True if process ``pid`` exists and, where known, started at ``start``."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass  # someone else's process: it exists
    now = _start_time(pid)
    return start is None or now is None or now == start


def _is_ours(path, name=None):
    """The marker of a scratch folder fenicsvoid created (dict), or None."""
    match = _NAME.match(path.name)
    if match is None or (name is not None and match["name"] != name) or path.is_symlink():
        return None
    try:
        marker = json.loads((path / MARKER).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if (not isinstance(marker, dict) or marker.get("tag") != _TAG
            or marker.get("pid") != int(match["pid"]) or marker.get("host") != match["host"]):
        return None
    return marker


def remove_stale(destination):
    """Remove scratch folders of ``destination`` left by a killed run on this host.

    Only folders that have the scratch name of this destination and a valid marker naming this
    host and a process that no longer exists are removed.

    Args:
        destination: the results folder (resolved).

    Returns:
        The folders removed.
    """
    destination = Path(destination)
    parent, host, removed = destination.parent, _host(), []
    try:
        entries = list(parent.iterdir())
    except OSError:
        return removed
    for path in entries:
        marker = _is_ours(path, destination.name[:_STEM])
        if marker is None or marker["host"] != host or marker["pid"] == os.getpid():
            continue
        if not _alive(marker["pid"], marker.get("start")):
            shutil.rmtree(path, ignore_errors=True)
            removed.append(path)
    return removed


class Scratch:
    """The scratch folder of one run, beside its destination (created on rank 0 only).

    Args:
        destination: the results folder (resolved); it is neither created nor touched here.

    Raises:
        OSError: the destination's parent cannot be created or written.
    """

    def __init__(self, destination):
        self.destination = Path(destination)
        parent = self.destination.parent
        self.created_parents, self.path = [], None
        try:
            missing = [p for p in (parent, *parent.parents) if not p.exists()]
            for p in reversed(missing):
                p.mkdir()  # as ``mkdir -p``, remembering what was made (removed on failure)
                self.created_parents.append(p)
            pid = os.getpid()
            stem = self.destination.name[:_STEM]
            try:
                self.path = Path(tempfile.mkdtemp(prefix=f".{stem}.{_TAG}.{_host()}.{pid}.",
                                                  dir=parent))
            except OSError as err:  # name the folder that cannot be written, not our name
                raise OSError(err.errno, err.strerror, str(parent)) from None
            marker = {"tag": _TAG, "pid": pid, "host": _host(), "start": _start_time(pid),
                      "destination": str(self.destination), "created": time.time()}
            (self.path / MARKER).write_text(json.dumps(marker) + "\n", encoding="utf-8")
        except BaseException:
            self.remove(success=False)
            raise

    def remove(self, *, success):
        """Remove the folder; after a failure also the parents it created (if still empty)."""
        remove_folder(self.path, self.created_parents, success=success)


def remove_folder(path, created_parents=(), *, success):
    """Remove a scratch folder and, after a failure, the empty parents made for the run.

    Args:
        path: the scratch folder (None: nothing to remove).
        created_parents: folders created for the destination, outermost first.
        success: the results are in place (the parents hold them: kept).
    """
    if path is not None:
        shutil.rmtree(path, ignore_errors=True)
    if not success:
        for p in reversed([Path(p) for p in created_parents]):
            with contextlib.suppress(OSError):
                p.rmdir()


def field_folder(comm, scratch=None):
    """A folder for files written collectively, the same path on every rank (rank 0 makes it).

    Args:
        comm: MPI communicator.
        scratch: the run's scratch folder (the CLI's), or None for a private temporary folder.

    Returns:
        ``(path, private)``: the folder, and whether it is a private temporary folder (then the
        caller ties its removal to its result with :func:`remove_with`).

    Raises:
        RuntimeError: on every rank, if rank 0 cannot create the folder.
    """
    payload = None
    if comm.rank == 0:
        try:
            if scratch is not None:
                payload = ("ok", tempfile.mkdtemp(prefix="fields.", dir=scratch))
            else:
                payload = ("ok", tempfile.mkdtemp(prefix="fenicsvoid_fields_"))
        except OSError as exc:
            payload = ("error", f"creating a folder for the field files failed: {exc}")
    status, value = comm.bcast(payload, root=0)
    if status == "error":
        raise RuntimeError(value)
    return Path(value), scratch is None


def remove_with(owner, path, comm):
    """Remove ``path`` (rank 0) when ``owner`` is garbage-collected or at interpreter exit."""
    if comm.rank == 0:
        weakref.finalize(owner, shutil.rmtree, str(path), True)


__all__ = ["MARKER", "Interrupted", "Scratch", "check_interrupted", "field_folder",
           "handle_signals", "import_gmsh", "remove_folder", "remove_stale", "remove_with",
           "signal_received", "uninterrupted"]
