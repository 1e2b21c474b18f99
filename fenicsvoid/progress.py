# SPDX-License-Identifier: MIT
"""Progress of a run: its stages with their wall time, and the steps within a stage.

A scene marks what takes time::

    from fenicsvoid import progress

    with progress.stage("elastic load cases"):
        for case in progress.steps(load_cases, "load case"):
            ...

Both speak through the ``fenicsvoid`` logger at INFO (:mod:`fenicsvoid.console` decides what
reaches the terminal: rank 0 only, ``-q`` silences them, ``--log FILE`` keeps them). On a
terminal :func:`steps` draws a bar (``rich``) that disappears when the stage ends; into a file
or a pipe it writes one line per step, at most one every :data:`LOG_EVERY` seconds (and the
last). A stage that ends writes ``name: 12.3 s``.

:func:`recording` collects the stages' wall times (this process's clock, seconds) for
``summary.json`` (``stage_times``): ``{name: seconds}`` in the order the stages began; a stage
entered again (one per sub-volume, say) adds to its time and its count (``stage_counts``).
Nested stages are named ``outer / inner``. Stages are not collective: no MPI call is made, so
an exception or a signal inside one leaves every rank free to unwind.
"""

import contextlib
import logging
import sys
import time

__all__ = ["LOG_EVERY", "Every", "StageTimes", "recording", "stage", "steps"]

log = logging.getLogger("fenicsvoid")

LOG_EVERY = 10.0
"""Seconds between step lines when the console is not a terminal."""


class Every:
    """A throttle for progress lines inside a loop: true at most once every ``seconds``.

    ``tick = Every(); ... if tick(): log.info(...)``
    """

    def __init__(self, seconds=LOG_EVERY):
        self.seconds, self.last = seconds, time.monotonic()

    def __call__(self):
        """True if ``seconds`` have passed since the last true (or since construction)."""
        now = time.monotonic()
        if now - self.last >= self.seconds:
            self.last = now
            return True
        return False


class StageTimes:
    """Wall time and count per stage name, in the order the stages began."""

    def __init__(self):
        self.times, self.counts = {}, {}

    def begin(self, name):
        """Register a stage as begun (its place in the order)."""
        self.times.setdefault(name, 0.0)
        self.counts.setdefault(name, 0)

    def add(self, name, seconds):
        """Add one entry of ``seconds`` to a begun stage."""
        self.times[name] += seconds
        self.counts[name] += 1


_active = []  # StageTimes being recorded (innermost last)
_names = []  # names of the stages entered, outermost first


@contextlib.contextmanager
def recording():
    """Collect the wall time of every :func:`stage` entered inside (yields :class:`StageTimes`)."""
    times = StageTimes()
    _active.append(times)
    try:
        yield times
    finally:
        _active.remove(times)


@contextlib.contextmanager
def stage(name):
    """A stage of a run: logged when it begins and ends (with its wall time), and recorded.

    A stage that raises is recorded too (the time until the exception), and its end is not
    logged as done.
    """
    full = " / ".join([*_names, name])
    log.info("%s …", full)
    _names.append(name)
    for times in _active:
        times.begin(full)
    start = time.perf_counter()
    ok = False
    try:
        yield
        ok = True
    finally:
        seconds = time.perf_counter() - start
        _names.pop()
        for times in _active:
            times.add(full, seconds)
        if ok:
            log.info("%s: %.1f s", full, seconds)


def _terminal():
    """A progress bar is drawn: stderr is a terminal and the console shows INFO records."""
    from fenicsvoid import console

    return console.shows_progress() and sys.stderr.isatty()


def steps(iterable, label, *, total=None):
    """Iterate with progress: a bar on a terminal, a line per step (at most every 10 s) otherwise.

    Args:
        iterable: the steps.
        label: what a step is (``"load case"``).
        total: number of steps (default ``len(iterable)`` if it has one).

    Yields:
        The items of ``iterable``.
    """
    if total is None:
        try:
            total = len(iterable)
        except TypeError:
            total = None
    if _terminal():
        yield from _bar(iterable, label, total)
        return
    start = last = time.monotonic()
    done = 0
    for item in iterable:
        yield item
        done += 1
        now = time.monotonic()
        if now - last >= LOG_EVERY or done == total:
            last = now
            of = f"/{total}" if total is not None else ""
            log.info("%s %d%s done, %.0f s", label, done, of, now - start)


def _bar(iterable, label, total):
    from rich import progress as bars
    from rich.console import Console

    columns = [bars.TextColumn(label), bars.BarColumn(), bars.MofNCompleteColumn(),
               bars.TimeElapsedColumn()]
    with bars.Progress(*columns, console=Console(file=sys.stderr), transient=True) as bar:
        task = bar.add_task(label, total=total)
        for item in iterable:
            yield item
            bar.advance(task)
