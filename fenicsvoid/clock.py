# SPDX-License-Identifier: MIT
"""Wall, CPU and steal time of a timed section, for the benchmarks.

On a virtual machine the hypervisor may run other guests on this machine's cores: the time
those cores were runnable but not given to us is *steal* (the 8th field of the ``cpu`` line of
``/proc/stat``, in clock ticks). Under load it can be a fifth to a half of the wall time, so a
wall time alone is not reproducible; the CPU time of each process is, and the steal says how much
of the wall time the machine, not the code, took. ``Clock`` records all three::

    clock = Clock(comm)
    ...work...
    t = clock.stop()   # {"wall_time", "cpu_time", "steal_time"} (s; max over ranks, steal
                       # of the whole machine over the section, from rank 0)

Steal is ``None`` where ``/proc/stat`` does not exist or has no steal field.
"""

import os
import time

__all__ = ["Clock", "cpu_ticks", "steal_seconds"]


def cpu_ticks():
    """Machine-wide ``/proc/stat`` ``cpu`` line: (steal, total) clock ticks, or None.

    Total is the sum of the first eight fields (user … steal); divide by
    ``os.sysconf("SC_CLK_TCK")`` for seconds.
    """
    try:
        with open("/proc/stat") as f:
            fields = f.readline().split()
        values = [int(v) for v in fields[1:9]]
    except (OSError, ValueError):
        return None
    if fields[0] != "cpu" or len(values) < 8:
        return None
    return values[7], sum(values)


def steal_seconds():
    """Machine-wide steal time so far (s, summed over cores), or None if not available."""
    ticks = cpu_ticks()
    return None if ticks is None else ticks[0] / os.sysconf("SC_CLK_TCK")


class Clock:
    """Wall (``perf_counter``), CPU (``process_time``) and steal time since construction.

    Args:
        comm: an MPI communicator (times are reduced with MAX) or None (this process only).
    """

    def __init__(self, comm=None):
        self.comm = comm
        self._steal = steal_seconds()
        self._cpu = time.process_time()
        self._wall = time.perf_counter()

    def stop(self):
        """The times since construction (collective when a communicator was given)."""
        wall = time.perf_counter() - self._wall
        cpu = time.process_time() - self._cpu
        end = steal_seconds()
        steal = None if end is None or self._steal is None else end - self._steal
        if self.comm is not None:
            from mpi4py import MPI
            wall = self.comm.allreduce(wall, op=MPI.MAX)
            cpu = self.comm.allreduce(cpu, op=MPI.MAX)
            steal = self.comm.bcast(steal, root=0)
        return {"wall_time": wall, "cpu_time": cpu, "steal_time": steal}
