# SPDX-License-Identifier: MIT
"""Progress output of the dask engine (compute.py) into a log: lines, not redrawn bars."""

import io

import dask.array as da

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
