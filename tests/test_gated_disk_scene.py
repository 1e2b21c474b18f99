# SPDX-License-Identifier: MIT
"""The gated_disk scene end to end: case file → summary.json, tables, figures (B.6, L2854)."""

import json
import math
from pathlib import Path

from mpi4py import MPI

import numpy as np
import pytest

from fenicsvoid import cases, cli, output

CONTRACT = ("heights", "pbar_min_heights", "grid_pbar_min_heights", "p_min_heights",
            "pbar_min_centreline", "pbar_min_wall", "pbar_min_global", "pbar_min_least",
            "height_least", "trajectories", "dissertation")


def _run(tmp_path, data, name="case"):
    case = cases.parse_case(data, f"{name}.toml")
    out = Path(MPI.COMM_WORLD.bcast(str(tmp_path), root=0)) / name
    doc = cli.run_case(case, out, MPI.COMM_WORLD)
    return doc, out


def test_bundled_case_reproduces_l2854_with_the_h_inverse(tmp_path):
    doc, out = _run(tmp_path, cases.read_document(cases.find_case("gated_disk")), "disk")
    on_disk = json.loads((out / "summary.json").read_text())
    for key in CONTRACT:
        assert key in on_disk and key in on_disk["units"], key
    # the simple-shear tip minimum of r_e = 6 (spec 05 §3.3) on the walls and centreline
    assert on_disk["pbar_min_wall"] == pytest.approx(-15.53368, rel=1e-6)
    assert on_disk["pbar_min_centreline"] == pytest.approx(-15.53368, rel=1e-6)
    assert on_disk["pbar_min_global"] == pytest.approx(-15.53368, rel=1e-6)
    # the equibiaxial height: K/(2√3) with K = −2β0/β''0 = −31.0674
    assert on_disk["pbar_min_least"] == pytest.approx(-31.06736 / (2 * math.sqrt(3)), rel=1e-6)
    ours = on_disk["dissertation"]["ours_divided_by_h_mm"]
    published = on_disk["dissertation"]["published"]
    for key in published:
        assert ours[key] == pytest.approx(published[key], abs=0.005), key
    # the grid check never beats the exact minimum
    assert np.all(np.array(on_disk["grid_pbar_min_heights"])
                  >= np.array(on_disk["pbar_min_heights"]) - 1e-12)
    cols, units = output.read_csv(out / "map.csv")
    assert units["r"] == "m" and units["pbar_min"] == "" and len(cols["r"]) == 100 * 101
    # CSV cells carry 12 digits
    assert cols["pbar_min"].min() == pytest.approx(on_disk["pbar_min_global"], rel=1e-10)
    npz, _ = output.read_npz(out / "map.npz")
    np.testing.assert_allclose(npz["pbar_min"], cols["pbar_min"], rtol=1e-11)
    traj, _ = output.read_csv(out / "trajectories.csv")
    assert set(np.unique(traj["height"])) == {0.0, 0.25, 0.5, 1.0}
    carried = [t for t in on_disk["trajectories"] if t["height"] < 1.0]
    assert all(t["reached_outlet"] for t in carried)
    assert all(t["final_radius"] == pytest.approx(on_disk["outlet_radius"]) for t in carried)
    for png in ("map.png", "trajectories.png"):
        assert (out / png).stat().st_size > 10_000
    assert on_disk["conventions"]["frame"].startswith("Cartesian")


def test_oblate_particle_is_searched_at_its_rim(tmp_path):
    doc, out = _run(tmp_path, {
        "scene": "gated_disk",
        "disk": {"radial_points": 4, "height_points": 3, "heights": [0.0, 0.6],
                 "trajectory_points": 5},
        "particle": {"aspect_ratio": 0.2, "semi_minor": 20e-6},
        "output": {"figures": False}})
    assert doc["grid_pbar_min_heights"] is None and doc["tip_coefficient"] is None
    assert not (out / "grid.csv").exists()
    assert any("rim" in n for n in doc["notes"])
    # the centreline and the walls are both planar flows: the same minimum
    assert doc["pbar_min_centreline"] == pytest.approx(doc["pbar_min_wall"], rel=1e-9)


@pytest.mark.parametrize("tables,key", [
    ({"disk": {"inlet_radius": 0.05}}, "[disk] inlet_radius"),
    ({"disk": {"outlet_radius": 1e-3}}, "[disk] outlet_radius"),
    ({"particle": {"semi_minor": 1e-3}}, "[particle] semi_minor"),
    ({"particle": {"shape": "ellipse"}}, "[particle] shape"),
    ({"fluid": {"model": "power_law"}}, "[fluid] model"),
    ({"disk": {"heights": [0.5, 1.2]}}, "[disk] heights"),
    ({"disk": {"flow_rate": 0.0}}, "[disk] flow_rate"),
    ({"disk": {"radial_points": 3000, "grid_longitudes": 960}}, "[disk] grid_longitudes"),
])
def test_check_refuses_bad_input_before_any_computation(tables, key):
    with pytest.raises(cases.CaseError) as err:
        cases.parse_case({"scene": "gated_disk", **tables}, "bad.toml")
    assert err.value.key == key
