"""Ranks that wait for rank 0 sleep instead of spinning a core (output.wait_for_root)."""

import time

from mpi4py import MPI

import pytest

from fenicsvoid import output

COMM = MPI.COMM_WORLD


def _busy(seconds):
    end = time.perf_counter() + seconds
    while time.perf_counter() < end:
        pass
    return "done"


def test_the_waiting_ranks_use_no_cpu_while_rank_0_computes():
    """Rank 0 computes for 0.6 s; a waiting rank spent that in a blocking broadcast, which
    busy-polls (0.28 s of CPU measured on a loaded 2-core machine, up to 0.6 s); now it sleeps
    between tests of a non-blocking barrier (a few ms)."""
    COMM.barrier()
    cpu = time.process_time()
    _, shared = output.compute_on_root(COMM, lambda: _busy(0.6))
    cpu = time.process_time() - cpu
    assert shared == "done"
    if COMM.rank > 0:
        assert cpu < 0.1, f"rank {COMM.rank} used {cpu:.2f} s of CPU while waiting"


def test_a_failure_on_rank_0_still_reaches_every_rank():
    def fail():
        raise ValueError("bad input on rank 0")

    with pytest.raises(RuntimeError, match="bad input on rank 0"):
        output.compute_on_root(COMM, fail)
