# SPDX-License-Identifier: MIT
"""The jeffery scene end to end: case file → summary.json, CSV, figures (spec 05 §8 values)."""

import json
import math
from pathlib import Path

from mpi4py import MPI

import pytest

from fenicsvoid import cases, cli, output

REPO = Path(__file__).resolve().parent.parent
CONTRACT = ("period", "stall_angle", "stall_time", "p_tip_min", "p_tip_max", "p_surface_min",
            "p_surface_max", "p_opt_min", "p_opt_orientation", "p_opt_location",
            "flow_type_number")


def _shared_tmp(tmp_path):
    return Path(MPI.COMM_WORLD.bcast(str(tmp_path), root=0))


def _run(tmp_path, data, name="case"):
    case = cases.parse_case(data, f"{name}.toml")
    out = _shared_tmp(tmp_path) / name
    doc = cli.run_case(case, out, MPI.COMM_WORLD)
    return doc, out


def test_shear_case_summary_history_and_figures(tmp_path):
    doc, out = _run(tmp_path, {"scene": "jeffery", "time": {"t_end": 38.7463, "dt": 0.05}})
    on_disk = json.loads((out / "summary.json").read_text())
    assert on_disk["period"] == pytest.approx(doc["period"])
    for key in CONTRACT:
        assert key in on_disk and key in on_disk["units"], key
    # spec 05 §2.2 / §3.3: period (2π/γ̇)(r_e + 1/r_e), exact tip pressure −15.5337 μγ̇
    assert on_disk["period"] == pytest.approx(2 * math.pi * (6 + 1 / 6), rel=1e-12)
    assert on_disk["stall_angle"] is None and on_disk["stall_time"] is None
    # dt = 0.05 samples φ = π/4 to within Δφ ≈ 0.03, where p_tip ∝ sin 2φ: relative error ≤ Δφ²
    assert on_disk["p_tip_min"] == pytest.approx(-15.5337, rel=2e-3)
    # the optimiser is not bound to the samples: exact to its tolerance
    assert on_disk["p_opt_min"] == pytest.approx(-15.53368, rel=1e-5)
    assert on_disk["flow_type_number"] == pytest.approx(0.0, abs=1e-15)
    assert on_disk["case"]["jeffery"]["integral_upper"] == "inf"
    assert on_disk["versions"]["numpy"] and on_disk["wall_time"] > 0
    assert on_disk["units"]["p_tip_min"] == "Pa" and on_disk["units"]["period"] == "s"
    cols, units = output.read_csv(out / "history.csv")
    assert len(cols["t"]) == on_disk["steps"] + 1
    assert {"t", "phi", "theta", "psi", "phi_rate", "p_tip", "p_min", "p_max"} <= set(cols)
    assert units["t"] == "s" and units["p_tip"] == "Pa" and units["pbar_tip"] == ""
    assert cols["p_tip"].min() == pytest.approx(on_disk["p_tip_min"])
    for png in ("history.png", "surface_pressure.png"):
        assert (out / png).stat().st_size > 10_000


def test_sua_stalls_at_the_spec_angle_and_time(tmp_path):
    doc, _ = _run(tmp_path, {"scene": "jeffery", "flow": {"type": "SUA"},
                             "time": {"t_end": 8.0, "dt": 0.02}, "output": {"figures": False}})
    assert doc["period"] is None
    assert doc["stall_angle"] == pytest.approx(1.5804, abs=1e-4)  # spec 05 §2.3
    assert doc["stall_time"] == pytest.approx(4.012, abs=1e-3)    # |φ̇| < 1e-4 criterion
    assert doc["flow_type_number"] == pytest.approx(0.5657, abs=1e-4)  # Table 5.1
    assert doc["principal_angle"] == pytest.approx(1.4099, abs=1e-4)  # Table 5.3 φ_prin
    # Table 5.3, exact integrals: −17.9322 at the optimum
    assert doc["pbar_opt_min"] == pytest.approx(-17.9322, abs=1e-4)


def test_truncated_integrals_reproduce_table_5_3(tmp_path):
    doc, _ = _run(tmp_path, {"scene": "jeffery", "jeffery": {"integral_upper": 300.0},
                             "time": {"t_end": 20.0, "dt": 0.05}, "output": {"figures": False}})
    assert doc["pbar_opt_min"] == pytest.approx(-15.7059, rel=1.5e-3)  # spec 05 §3.3: ≤ 0.15 %
    assert any("truncated" in note for note in doc["notes"])


def test_sta_is_made_deviatoric_and_noted(tmp_path):
    doc, _ = _run(tmp_path, {"scene": "jeffery", "flow": {"type": "STA"},
                             "time": {"t_end": 40.0}, "output": {"figures": False}})
    assert any("deviatoric" in note for note in doc["notes"])
    # STA ≡ SS for kinematics; γ̇_c of the full Γ is √7 (Table 5.3: −5.8712 = −15.5337/√7)
    assert doc["period"] == pytest.approx(2 * math.pi * (6 + 1 / 6), rel=1e-12)
    assert doc["pbar_opt_min"] == pytest.approx(-5.8712, abs=1e-4)


def test_ellipse_2d_extremes(tmp_path):
    doc, _ = _run(tmp_path, {"scene": "jeffery", "particle": {"shape": "ellipse"},
                             "time": {"t_end": 20.0, "dt": 0.05}, "output": {"figures": False}})
    assert doc["p_opt_min"] == pytest.approx(-7.0, rel=1e-9)      # spec 05 §3.6: −(1 + r_e)
    assert doc["p_surface_max"] == pytest.approx(7.0, rel=1e-3)   # compression-axis tip
    assert doc["period"] == pytest.approx(2 * math.pi * (6 + 1 / 6), rel=1e-12)


def test_failed_write_keeps_previous_results(tmp_path, monkeypatch):
    """A failure while writing leaves the earlier results folder untouched and no temporaries."""
    data = {"scene": "jeffery", "time": {"t_end": 1.0, "dt": 0.1}, "output": {"figures": False}}
    doc, out = _run(tmp_path, data)
    before = (out / "summary.json").read_text()
    from fenicsvoid.jeffery import scene

    def broken(folder, result):
        folder.write_csv("history.csv", result.data["history"], scene.HISTORY_UNITS)
        raise OSError("disk full")

    monkeypatch.setattr(scene, "_write", broken)
    with pytest.raises(RuntimeError, match="disk full"):
        _run(tmp_path, {**data, "time": {"t_end": 2.0, "dt": 0.1}})
    # every rank raises once rank 0 has broadcast the failure; rank 0 then removes the scratch
    # folder on its way out: the other ranks look once it has (a loaded machine lost this race)
    MPI.COMM_WORLD.barrier()
    assert (out / "summary.json").read_text() == before
    assert sorted(p.name for p in out.parent.iterdir()) == ["case"]


@pytest.mark.parametrize("path", sorted((REPO / "cases").glob("jeffery*.toml")),
                         ids=lambda p: p.stem)
def test_bundled_jeffery_cases_run(path, tmp_path):
    case = cases.load_case(path)
    out = _shared_tmp(tmp_path) / path.stem
    doc = cli.run_case(case, out, MPI.COMM_WORLD)
    assert (out / "summary.json").is_file() and doc["p_surface_min"] < 0
