# SPDX-License-Identifier: MIT
"""Progress output of the dask engine (compute.py) into a log: lines, not redrawn bars."""

import io

import dask.array as da
import pytest

from fenicsvoid.microct import compute


def test_a_bar_redrawn_into_a_log_becomes_a_few_lines(monkeypatch):
    log = io.StringIO()
    now = [0.0]
    monkeypatch.setattr(compute.time, "monotonic", lambda: now[0])
    console = compute._Throttled(log)
    for k in range(250):  # ten redraws a second for 25 s
        now[0] = k / 10
        console.write(f"\r[####    ] | {k // 3}% Completed | {now[0]:.1f} s")
    now[0] = 25.0
    console.write("\r[########] | 100% Completed | 25.0 s")
    console.write("\r[########] | 100% Completed | 25.0 s")  # the final redraw, twice
    console.write("\n")
    lines = log.getvalue().splitlines()
    assert [line.split("| ")[-1] for line in lines] == ["10.0 s", "20.0 s", "25.0 s"]
    assert "100%" in lines[-1]
    assert all("\r" not in line for line in lines)


def test_progress_of_the_synchronous_engine_into_a_log_ends_with_its_last_line(capsys):
    engine = compute.Engine(progress=True)
    with engine:
        (total,) = engine.compute(da.ones((64, 64), chunks=16).sum(), label="sum")
    assert total == 64 * 64
    out = capsys.readouterr().out.splitlines()
    # the label, then at most the final bar (dask shows none for a computation under 1 s)
    assert out[0] == "fenicsvoid: sum" and len(out) <= 2
    assert len(out) == 1 or "100%" in out[1]


def test_workers_keep_the_allocator_reusing_memory():
    """distributed's 64 kB trim threshold is raised, and an mmap threshold added (compute.py)."""
    default = {"MALLOC_TRIM_THRESHOLD_": 65536, "OMP_NUM_THREADS": 1}
    ours = {"MALLOC_TRIM_THRESHOLD_": 2 * 32 * 2 ** 20, "MALLOC_MMAP_THRESHOLD_": 32 * 2 ** 20,
            "OMP_NUM_THREADS": 1}
    assert compute.worker_environ(default, {}) == ours
    # distributed's default left in the environment by an earlier nanny is not the user's
    assert compute.worker_environ(default, {"MALLOC_TRIM_THRESHOLD_": "65536"}) == ours
    # the user's own settings stay, from the configuration or the environment
    mine = {"MALLOC_TRIM_THRESHOLD_": 10 ** 9, "MALLOC_MMAP_THRESHOLD_": 4096}
    assert compute.worker_environ(mine, {}) == mine
    env = compute.worker_environ(default, {"MALLOC_TRIM_THRESHOLD_": "123456789",
                                           "MALLOC_MMAP_THRESHOLD_": "4096"})
    assert (env["MALLOC_TRIM_THRESHOLD_"], env["MALLOC_MMAP_THRESHOLD_"]) == ("123456789",
                                                                              "4096")
    assert compute.worker_environ(None, {})["MALLOC_MMAP_THRESHOLD_"] == 32 * 2 ** 20


def _samplers():
    """distributed's statistical profiler threads running in this process."""
    import threading

    return sum(t.name == "Profile" and t.is_alive() for t in threading.enumerate())


def _profiling(dask_worker):
    """(profiler threads, whether the worker samples its tasks) in a worker."""
    return _samplers(), "profile" in dask_worker.periodic_callbacks


def test_local_cluster_profiler_off_unless_the_user_set_it():
    assert compute.local_cluster_config({}) == {"distributed.worker.profile.enabled": False}
    for value in ("True", "False"):
        env = {"DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED": value}
        assert compute.local_cluster_config(env) == {}


@pytest.mark.skip_in_parallel
def test_local_workers_start_with_the_allocator_settings():
    import os

    before = {k: os.environ.get(k) for k in ("MALLOC_MMAP_THRESHOLD_", "MALLOC_TRIM_THRESHOLD_")}
    for _ in range(2):  # the second cluster starts after the first's nannies changed os.environ
        samplers = _samplers()  # an earlier cluster's event loop may be sampled already
        with compute.Engine(workers=2) as engine:
            seen = engine.client.run(lambda: (os.environ.get("MALLOC_MMAP_THRESHOLD_"),
                                              os.environ.get("MALLOC_TRIM_THRESHOLD_")))
            profiling = engine.client.run(_profiling)
            started = _samplers() - samplers
        assert sorted(seen.values()) == [(str(32 * 2 ** 20), str(64 * 2 ** 20))] * 2
        # no statistical profiler in the workers, nor a new one in this process (scheduler,
        # nannies)
        assert list(profiling.values()) == [(0, False)] * 2
        assert started == 0
        assert {k: os.environ.get(k) for k in before} == before


def _held_on_worker(i):
    """How many task results this worker holds while task i runs (after a pause)."""
    import time

    import distributed
    import numpy as np

    time.sleep(0.05)  # the client has time to collect and release the earlier results
    return len(distributed.get_worker().data), np.full(1000, i)


def test_map_releases_each_result_once_collected(tmp_path):
    """Engine.map gathers results as tasks finish and releases them from the workers: a worker
    does not hold every earlier result until the whole map ends (at 2000³ the fragment results
    grew the workers to 2.8 GB). With the old gather-at-the-end, task k saw k results held."""
    pytest.importorskip("distributed")
    n = 40
    with compute.Engine(workers=2, local_directory=str(tmp_path)) as engine:
        out = engine.map(_held_on_worker, range(n), label="")
    held = [h for h, _ in out]
    assert [int(v[0]) for _, v in out] == list(range(n))  # results in item order
    assert max(held) <= 4, held
