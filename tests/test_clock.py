# SPDX-License-Identifier: MIT
"""The benchmarks' clock: wall, CPU and steal time of a section (fenicsvoid.clock)."""

import time

from mpi4py import MPI

from fenicsvoid.clock import Clock, steal_seconds


def test_sleep_is_wall_time_not_cpu_time():
    clock = Clock(MPI.COMM_WORLD)
    time.sleep(0.2)
    t = clock.stop()
    assert set(t) == {"wall_time", "cpu_time", "steal_time"}
    assert t["wall_time"] >= 0.2
    assert 0.0 <= t["cpu_time"] < 0.1          # sleeping burns no CPU
    assert t["steal_time"] is None or t["steal_time"] >= 0.0
    # every rank reports the same reduced numbers
    assert MPI.COMM_WORLD.allgather(t) == [t] * MPI.COMM_WORLD.size


def test_busy_loop_is_cpu_time_and_steal_is_monotone():
    s0 = steal_seconds()
    clock = Clock()
    end = time.process_time() + 0.1
    while time.process_time() < end:
        pass
    t = clock.stop()
    assert t["cpu_time"] >= 0.1
    assert t["wall_time"] >= 0.1 - 1e-3
    if s0 is not None:
        assert steal_seconds() >= s0
