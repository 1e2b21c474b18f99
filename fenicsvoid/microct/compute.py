# SPDX-License-Identifier: MIT
"""Where the chunked micro-CT pipeline runs: dask's local cluster, a running scheduler, or threads.

Images larger than memory run on dask (DESIGN.md, MPI): :class:`Engine` is the one place the
pipeline meets it. It computes dask collections (with a progress bar over chunks on the
console), stores them into zarr, and maps a function over a list of independent items (the
per-object steps: fibre components, tips, voids).

Choices:

* ``[compute] scheduler = "tcp://host:port"``: the address of a running dask scheduler
  (``dask-scheduler``, dask-jobqueue, dask-mpi); only a client is opened and closed, the
  cluster is the user's. The workers must see the run's scratch folder (beside ``--out``):
  on a cluster that is a shared file system.
* Otherwise ``workers`` local worker processes (0 = the cores this process may use,
  ``os.sched_getaffinity``), ``threads_per_worker`` threads each (default 1: the per-object
  steps are Python loops holding the GIL) and ``memory_limit`` bytes per worker (0 = 80 % of
  the physical memory shared among the workers). Their spill folder is inside the run's
  scratch, so nothing is left behind on any exit.
* The local workers' allocator: distributed's nannies start workers with glibc's
  ``MALLOC_TRIM_THRESHOLD_`` = 64 kB, and setting any allocator parameter turns off glibc's
  sliding mmap threshold, so every allocation above 128 kB becomes a fresh mmap the kernel
  zero-fills on first touch. The per-object steps allocate thousands of crops of a few MB:
  at 512³ the two workers spent 113 s in the kernel against 25 s in one process, and each
  task ran 1.5–2× slower than there. :func:`worker_environ` sets the mmap threshold to
  32 MiB (glibc's own ceiling for the sliding threshold) and the trim threshold to 64 MiB
  (twice that, as glibc keeps them) unless the user's dask configuration sets them.
* The local cluster's statistical profiler is off (:func:`local_cluster_config`): every
  distributed server samples its event loop's stack every 10 ms, and every worker its task
  threads', each time taking the GIL. At 1000³ the sampler in this process (scheduler and
  nannies) used 8 % of its CPU while the pipeline's own serial steps waited for it, and 1.6 %
  of each worker's. ``DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED`` set in the environment
  is the user's choice and is kept (the dashboard's profile page needs it); a cluster given
  by ``scheduler`` is the user's and is not touched.
* ``workers = 1`` with ``threads_per_worker = 1``, or :class:`Engine` without a table, runs
  on dask's synchronous scheduler in this process (no cluster; the tests' reference).
* The client is dask's default while the engine is open (a dask computation anywhere in
  the pipeline runs on it); closing the engine restores the previous scheduler.
* Progress: with a client, :func:`distributed.progress` (a text bar on the console, one tick
  per task); without, :class:`dask.diagnostics.ProgressBar`. When the console is not a
  terminal (a log file, a pipe), a line every 10 s instead of a bar redrawn ten times a
  second; the bars' own update interval stays short (dask's waits for its next tick to
  finish, so a long interval delays every step). ``progress = false`` silences both.
"""

import contextlib
import dataclasses
import os
import sys
import time

import numpy as np

__all__ = ["Engine", "default_workers", "local_cluster_config", "worker_environ"]


def default_workers():
    """Cores this process may use (``os.sched_getaffinity``), at least 1."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


_MMAP_THRESHOLD = 32 * 2 ** 20
_TRIM_THRESHOLD = 2 * _MMAP_THRESHOLD
_DISTRIBUTED_TRIM_DEFAULT = 65536


def worker_environ(configured, environ=None):
    """The environment a local worker starts with: ``configured`` with the allocator settings.

    Args:
        configured: dask's ``distributed.nanny.pre-spawn-environ`` (a mapping).
        environ: this process's environment (default ``os.environ``), which distributed lets
            override the configuration; its allocator variables count as the user's own
            unless they hold distributed's default (which a nanny started earlier in this
            process leaves behind).

    Returns:
        A new dict: ``MALLOC_MMAP_THRESHOLD_`` added if set nowhere, ``MALLOC_TRIM_THRESHOLD_``
        set if absent or at distributed's default (module docstring); the rest kept.
    """
    environ = os.environ if environ is None else environ
    env = {k: environ.get(k, v) for k, v in dict(configured or {}).items()}
    env.setdefault("MALLOC_MMAP_THRESHOLD_",
                   environ.get("MALLOC_MMAP_THRESHOLD_", _MMAP_THRESHOLD))
    trim = environ.get("MALLOC_TRIM_THRESHOLD_", env.get("MALLOC_TRIM_THRESHOLD_"))
    if trim is None or int(trim) == _DISTRIBUTED_TRIM_DEFAULT:
        trim = _TRIM_THRESHOLD
    env["MALLOC_TRIM_THRESHOLD_"] = trim
    return env


_PROFILE_KEY = "distributed.worker.profile.enabled"
_PROFILE_ENV = "DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED"


def local_cluster_config(environ=None):
    """Dask settings of the local cluster's servers (module docstring): the profiler off.

    Args:
        environ: this process's environment (default ``os.environ``); the user's
            ``DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED`` there keeps the profiler as set.

    Returns:
        A dict for :func:`dask.config.set` (empty when the user chose).
    """
    environ = os.environ if environ is None else environ
    return {} if _PROFILE_ENV in environ else {_PROFILE_KEY: False}


@contextlib.contextmanager
def _worker_environ():
    """Start local workers with :func:`worker_environ` and :func:`local_cluster_config`.

    Set in dask's configuration and, as distributed lets this process's environment override
    it, in ``os.environ`` while they start (then restored); the nannies keep their copy for
    restarts.
    """
    import dask

    key = "distributed.nanny.pre-spawn-environ"
    env = worker_environ(dask.config.get(key, {}))
    saved = {k: os.environ.get(k) for k in env}
    os.environ.update({k: str(v) for k, v in env.items()})
    try:
        with dask.config.set({key: env, **local_cluster_config()}):
            yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _physical_memory():
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return 8 * 2 ** 30


@dataclasses.dataclass
class Engine:
    """A dask client (local cluster or a scheduler's address) or the synchronous scheduler.

    Attributes:
        workers: local worker processes (0 = :func:`default_workers`); ignored with
            ``scheduler``.
        threads_per_worker: threads per local worker.
        memory_limit: bytes per local worker (0 = 80 % of the physical memory / workers).
        scheduler: address of a running scheduler ("" = start a local cluster).
        local_directory: the workers' spill folder (inside the run's scratch).
        progress: print a progress bar for every computation.
    """

    workers: int = 1
    threads_per_worker: int = 1
    memory_limit: float = 0
    scheduler: str = ""
    local_directory: str | None = None
    progress: bool = False
    client: object = dataclasses.field(default=None, init=False, repr=False)
    _cluster: object = dataclasses.field(default=None, init=False, repr=False)

    def __enter__(self):
        """Start the client (or nothing, for the synchronous scheduler)."""
        if self.scheduler:
            import distributed

            self.client = distributed.Client(self.scheduler)
        elif self.n_workers > 1 or self.threads_per_worker > 1:
            import distributed

            n = self.n_workers
            limit = self.memory_limit or int(0.8 * _physical_memory() / n)
            with _worker_environ():
                self._cluster = distributed.LocalCluster(
                    n_workers=n, threads_per_worker=int(self.threads_per_worker),
                    processes=True, memory_limit=int(limit), dashboard_address=":0",
                    local_directory=self.local_directory, silence_logs=40)
            self.client = distributed.Client(self._cluster)
        return self

    def __exit__(self, *exc):
        """Close the client and the local cluster (never a scheduler given by address)."""
        for obj in (self.client, self._cluster):
            if obj is not None:
                with contextlib.suppress(Exception):
                    obj.close()
        self.client = self._cluster = None
        return False

    @property
    def n_workers(self):
        """Local worker processes."""
        return int(self.workers) if self.workers else default_workers()

    @property
    def description(self):
        """One line for the summary and the console."""
        if self.scheduler:
            return f"dask scheduler {self.scheduler}"
        if self.client is None:
            return "dask synchronous scheduler (one process)"
        return (f"dask local cluster: {self.n_workers} workers × {self.threads_per_worker} "
                "threads")

    def compute(self, *collections, label=""):
        """Compute dask collections (a tuple of results), with a progress bar if asked."""
        import dask

        if not collections:
            return ()
        if self.client is None:
            ctx = contextlib.nullcontext()
            if self.progress:
                from dask.diagnostics import ProgressBar

                ctx = ProgressBar(minimum=1.0, dt=0.1, out=_console())
                _say(label)
            with ctx:
                return dask.compute(*collections, scheduler="synchronous")
        futures = self.client.compute(list(collections))
        if self.progress:
            _say(label)
            _follow(futures, label)
        return tuple(self.client.gather(futures))

    def store(self, darr, path, *, label="", zarr_chunks=None):
        """Write a dask array into a new zarr array at ``path`` and return it, lazily re-read.

        Args:
            darr: the dask array.
            path: the zarr array to create (refused if it exists).
            label: the progress label.
            zarr_chunks: the zarr array's chunks, each dividing the dask chunks (no two blocks
                write one zarr chunk); default the dask chunks.

        Returns:
            The stored array, as a dask array of ``darr``'s chunks.
        """
        import dask.array as da
        import zarr

        chunks = zarr_chunks or tuple(int(c[0]) for c in darr.chunks)
        z = zarr.open(str(path), mode="w-", shape=darr.shape, dtype=darr.dtype, chunks=chunks)
        self.compute(da.store(darr, z, lock=False, compute=False), label=label)
        return da.from_zarr(str(path), chunks=darr.chunks)

    def map(self, func, items, *, label=""):
        """``[func(item) for item in items]`` on the workers (in order).

        Results are collected as the tasks finish, and each is released from its worker once
        collected. A worker then holds only the results not yet collected, not every result of
        the map until its last task ends. At 2000³ the fragment results grew the workers to
        2.8 GB that way. At most :data:`MAP_WINDOW_PER_THREAD` tasks per worker thread (and at
        least :data:`MAP_WINDOW_MIN`) are in flight at a time, refilled by half a window: the
        client holds the pickled arguments of the tasks in flight only.
        """
        items = list(items)
        if not items:
            return []
        if self.client is None:
            import dask

            tasks = [dask.delayed(func, pure=False)(it) for it in items]
            return list(self.compute(*tasks, label=label))
        import distributed

        # at most `window` tasks in flight: the client pickles an item when it submits it and
        # keeps those bytes until the task ends, so submitting all at once held a second copy
        # of every argument (the S5 chains carry the fragments' voxels: 2 GB more at 2000³)
        threads = sum(self.client.nthreads().values()) or 1
        window = max(MAP_WINDOW_MIN, MAP_WINDOW_PER_THREAD * threads)
        refill = max(1, window // 2)  # submitted together (one client.map: less overhead)
        results = [None] * len(items)
        progress = _Progress(len(items), label) if self.progress else None
        position = {}
        following = 0

        def submit(count):
            nonlocal following
            stop = min(following + count, len(items))
            futures = self.client.map(func, items[following:stop], pure=False)
            for i, future in enumerate(futures, start=following):
                position[future.key] = i
            following = stop
            return futures

        pending = distributed.as_completed(submit(window), with_results=True)
        for future, result in pending:
            results[position.pop(future.key)] = result
            future.release()  # the worker drops its copy now, not when the whole map ends
            if following < len(items) and len(position) <= window - refill:
                pending.update(submit(refill))
            if progress:
                progress.step()
        if progress:
            progress.close()
        return results


MAP_WINDOW_PER_THREAD = 16
"""Tasks of :meth:`Engine.map` in flight per worker thread: 3000 tasks of 0.5 ms on 2 workers
took 6.6 s at 16 (9.2 s all submitted at once, 9.5–11 s at 4); the next half-window is
submitted together when half of it has finished."""

MAP_WINDOW_MIN = 8
"""The least number of tasks of :meth:`Engine.map` in flight."""

_LOG_EVERY = 10.0
"""Seconds between progress lines when the console is not a terminal (a file, a pipe)."""


class _Throttled:
    """The console for :class:`dask.diagnostics.ProgressBar` when it is not a terminal.

    The bar redraws itself ten times a second with carriage returns; into a log that is a
    screenful of bars per second. Here it becomes one line every :data:`_LOG_EVERY` seconds
    and the last one (100 %).
    """

    def __init__(self, stream):
        self.stream, self._last, self._done = stream, time.monotonic(), False

    def write(self, text):
        line = text.strip("\r\n ")
        final = "100%" in line
        if line and not self._done and (final or time.monotonic() - self._last >= _LOG_EVERY):
            self._last, self._done = time.monotonic(), final
            self.stream.write(line + "\n")
            self.stream.flush()
        return len(text)

    def flush(self):
        self.stream.flush()


def _console():
    return sys.stdout if sys.stdout.isatty() else _Throttled(sys.stdout)


class _Progress:
    """Tasks done of a :meth:`Engine.map`: a line redrawn on a terminal, one per 10 s otherwise."""

    def __init__(self, n, label):
        self.n, self.label, self.done = n, label, 0
        self.start = self.last = time.monotonic()
        self.tty = sys.stdout.isatty()
        _say(label)

    def step(self):
        self.done += 1
        now = time.monotonic()
        if self.tty:
            if now - self.last >= 0.1 or self.done == self.n:
                self.last = now
                print(f"\r{self.label}: {self.done}/{self.n} tasks, {now - self.start:.0f} s",
                      end="", flush=True)
        elif now - self.last >= _LOG_EVERY and self.done < self.n:
            self.last = now
            print(f"fenicsvoid: {self.label}: {self.done}/{self.n} tasks, "
                  f"{now - self.start:.0f} s", flush=True)

    def close(self):
        if self.tty:
            print(flush=True)


def _follow(futures, label):
    """Wait for futures with progress: dask's bar on a terminal, a line per 10 s otherwise."""
    import distributed

    if sys.stdout.isatty():
        distributed.progress(futures)
        return
    n, done, start = len(futures), 0, time.monotonic()
    last = start
    for _ in distributed.as_completed(futures):
        done += 1
        now = time.monotonic()
        if now - last >= _LOG_EVERY and done < n:
            last = now
            print(f"fenicsvoid: {label}: {done}/{n} tasks, {now - start:.0f} s", flush=True)


def _say(label):
    if label:
        print(f"fenicsvoid: {label}", flush=True)


def chunk_shape(shape, chunk):
    """Chunks of side ``chunk`` (clipped to the shape), as a tuple for dask."""
    return tuple(int(min(chunk, s)) for s in shape)


def as_int(values):
    """Plain Python ints (for JSON) from an integer array."""
    return [int(v) for v in np.asarray(values).ravel()]
