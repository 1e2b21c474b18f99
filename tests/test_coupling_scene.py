# SPDX-License-Identifier: MIT
"""The multiscale chain on an analytic deposition-like flow (spec 07 V10 smoke test, issue 6)."""

import tempfile
from pathlib import Path

from mpi4py import MPI

import numpy as np
import pytest

from fenicsvoid import output
from fenicsvoid.coupling import analytic_flows as af
from fenicsvoid.coupling import pressure_bounds as pb
from fenicsvoid.coupling import scene
from fenicsvoid.fibre import geometry

COARSE = geometry.MeshSizes(tip=0.05, surface=0.2, far=1.0, growth=0.3)


@pytest.fixture(scope="module")
def result():
    # stagnation flow turning a downward inflow at y = 9 mm onto +x (Zones 1 and 2 crossed)
    flow = af.LinearFlow.stagnation(24e-3 / 9e-3, ((0.3e-3, 9e-3), (5.38e-3, 9e-3)), 16.585e-3,
                                    capillary_entrance_y=7.54e-3, nozzle_exit_y=1.2e-3,
                                    bounds=((0.0, 1.0), (0.0, 1.0)), pressure=2e5,
                                    print_speed=0.1016)
    opts = scene.MultiscaleOptions(n_streamlines=6, initial_angles=5, domain_factor=4.0,
                                   fea_sizes=COARSE, critical_pressure=1.9e5)
    return scene.run_on_flow(flow, MPI.COMM_WORLD, opts, progress=False)


def test_summary_contract(result):
    r = result.results
    assert set(r) <= set(result.units)
    assert r["C_I"] == pytest.approx(0.012834, abs=5e-7)
    rows = r["streamlines"]
    assert [row["label"] for row in rows] == [f"psi{i}" for i in range(1, 7)] + ["psi_c"]
    assert r["global_p_fibre_min"] == min(row["p_fibre_min"] for row in rows)
    for row in rows:
        assert {"id", "residence_time", "p_fibre_min", "p_fibre_max", "x_at_min",
                "zone_at_min"} <= set(row)
        assert row["p_fibre_min"] < 2e5 < row["p_fibre_max"]   # around the gauge p_ψ
        assert 0.0 <= row["risk_fraction"] <= 1.0
    # the overall minimum at a tip (spec 07 §4, L4408) — except for θ0 = ±π/2: in this pure
    # extension u = (εx, −εy) those fibres sit on the unstable fixed point θ = π/2 (θ' = −κε sin 2θ)
    # and their minimum stays on the flanks, which face the stretching direction
    f = result.data["figure"]
    for h in f["jeffery"] + list(f["fea"].values()):
        for e in pb.extremes(h, f["by_label"][h.label]):
            assert e["tip_min"] == (abs(e["theta0"]) < 0.5 * np.pi - 1e-12)
    assert {row["model"] for row in rows} == {"fea"}        # FEA on every streamline
    assert r["jeffery_error_streamline"] in {row["label"] for row in rows}


def test_confinement_exacerbates_pressure(result):
    """FEA at m = 4 vs the dilute Jeffery path: larger |ΔP_min| (dissertation L4586)."""
    f = result.data["figure"]
    jef = {h.label: h for h in f["jeffery"]}
    for label, h in f["fea"].items():
        assert h.dp_min.min() < jef[label].dp_min.min() < 0


def test_write(result):
    if MPI.COMM_WORLD.rank != 0:
        return
    with tempfile.TemporaryDirectory() as tmp:
        with output.ResultsFolder(Path(tmp) / "out") as folder:
            result.write(folder)
        names = {p.name for p in (Path(tmp) / "out").iterdir()}
        assert {"streamlines.csv", "streamlines.npz", "bounds_psi4.csv", "streamlines.png",
                "pressure_bounds.png", "risk_map.png", "report.md"} <= names
        data, units = output.read_csv(Path(tmp) / "out" / "bounds_psi10.csv")
        assert units["dp_min_min"] == units["dp_min_mean"] == "Pa" and units["t"] == "s"
        assert np.all(data["dp_min_min"] <= data["dp_min_mean"])
        # the full table in streamlines.npz; this one is short: the CSV has every sample
        full, full_units = output.read_npz(Path(tmp) / "out" / "streamlines.npz")
        thin, thin_units = output.read_csv(Path(tmp) / "out" / "streamlines.csv")
        assert full_units == thin_units == scene.STREAMLINE_UNITS
        n = sum(len(ln.t) for ln in result.data["figure"]["lines"])
        assert len(full["t"]) == n and n <= scene.CSV_ROWS
        np.testing.assert_allclose(thin["p"], full["p"], rtol=1e-11)


def test_options_errors():
    with pytest.raises(ValueError, match="n_streamlines"):
        scene.MultiscaleOptions(n_streamlines=2)
    with pytest.raises(ValueError, match="domain_factor"):
        scene.MultiscaleOptions(domain_factor=1.5)
    with pytest.raises(ValueError, match="corner_radius"):
        scene.MultiscaleOptions(corner_radius=-0.1)


def test_corner_flags(result):
    """Spec 07 §1.7: minima within the corner radius of a singular point are flagged and the
    minimum without them is the minimum over the remaining nodes; no singular points → none."""
    r = result.results
    assert r["corner_points"] == [] and r["corner_flagged_streamlines"] == []
    assert r["global_p_fibre_min_outside_corners"] == r["global_p_fibre_min"]
    assert r["global_min_in_corner"] is False
    f = result.data["figure"]
    h = next(h for h in f["jeffery"] if h.label == "psi1")
    line = f["by_label"]["psi1"]
    plain = pb.streamline_summary(h, line)
    corner = np.array([plain["x_at_min"]]) + [[1e-5, 0.0]]      # 10 µm beside the minimum
    radius = 1e-4
    row = pb.streamline_summary(h, line, corners=corner, corner_radius=radius)
    assert row["p_fibre_min"] == plain["p_fibre_min"]          # the existing key is kept
    assert row["min_in_corner"] and row["corner_distance_at_min"] == pytest.approx(1e-5)
    far = np.linalg.norm(h.x - corner, axis=1) >= radius
    assert 0 < far.sum() < len(far) and row["corner_fraction"] == pytest.approx(1 - far.mean())
    assert row["p_fibre_min_outside_corners"] == h.p_min[:, far].min()
    assert row["p_fibre_min_outside_corners"] >= row["p_fibre_min"]   # (a flat plateau here)
    assert np.linalg.norm(np.subtract(row["x_at_min_outside_corners"], corner[0])) >= radius
    none = pb.streamline_summary(h, line, corners=corner, corner_radius=0.0)
    assert not none["min_in_corner"]
    assert none["p_fibre_min_outside_corners"] == plain["p_fibre_min"]


def test_shear_thinning_fibres_on_every_streamline():
    """A power-law melt: the FEA path from the response table on every streamline (issue 16).

    The stagnation flow is a pure extension of rate ε along every streamline, so the table
    needs one rate node, and the row of each streamline reports Jeffery's error against it.
    A power law lowers the magnitude of the fibre's suction at the same rate against the
    Newtonian melt of the same viscosity at that rate (Table 5.2: −2.83 at n = 0.2 against
    −7.65 at n = 1, per μ(γ̇)γ̇): the global minimum of n = 0.5 lies above the Newtonian one.
    """
    from fenicsvoid import rheology

    eps = 24e-3 / 9e-3
    flow = af.LinearFlow.stagnation(eps, ((0.3e-3, 9e-3), (5.38e-3, 9e-3)), 16.585e-3,
                                    capillary_entrance_y=7.54e-3, nozzle_exit_y=1.2e-3,
                                    bounds=((0.0, 1.0), (0.0, 1.0)), pressure=2e5,
                                    print_speed=0.1016)
    law = rheology.PowerLaw(817.0 * (2 * eps) ** 0.5, 0.5, 1e-6)   # μ(2ε) = 817 Pa s
    common = {"n_streamlines": 4, "initial_angles": 3, "domain_factor": 4.0,
              "fea_sizes": COARSE, "critical_pressure": 1.9e5}
    gnf = scene.run_on_flow(flow, MPI.COMM_WORLD, scene.MultiscaleOptions(
        law=law, table_angles=9, tip_error_estimate=True, **common), progress=False)
    newt = scene.run_on_flow(flow, MPI.COMM_WORLD, scene.MultiscaleOptions(**common),
                             progress=False)
    r = gnf.results
    assert {row["model"] for row in r["streamlines"]} == {"fea_gnf"}
    assert r["table_solves"] == 9 and r["fibre_fluid"].startswith("PowerLaw")
    for row in r["streamlines"]:
        assert row["jeffery_error"] is not None and row["jeffery_error"] >= 0
    assert newt.results["global_p_fibre_min"] < r["global_p_fibre_min"] < 2e5
    # the tip-error estimate starts from the table's own node of strongest suction: its first
    # rung is that node's minimum (the same mesh and law; SNES tolerance)
    tip = r["fea_tip_error"]
    assert tip["relative_error"] >= 0 and len(tip["p_min"]) == 3
    assert tip["p_min"][0] == pytest.approx(tip["table_p_min"], rel=1e-6) and tip["p_min"][0] < 0
    for row in r["streamlines"]:
        assert row["dp_min_error"] == pytest.approx(tip["relative_error"]
                                                    * abs(row["dp_min"]["min"]), rel=1e-12)
