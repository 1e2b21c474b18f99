# SPDX-License-Identifier: MIT
"""``scene = "multiscale"`` end to end on the FE deposition flow (spec 07 §7 V10), 2 MPI ranks.

Coarse fixed-shape (FS0) macro flow, 4 flux streamlines + ψc, 3 initial angles, m given (the
effective-domain chain has its own tests), the FEA path on every streamline.
"""

import json
from pathlib import Path

from mpi4py import MPI

import numpy as np
import pytest

from fenicsvoid import cases, cli

COARSE = {"h_bulk": 2.4e-4, "h_corner": 4.8e-5, "h_surface": 1.2e-4}
CONTRACT = ("C_I", "domain_factor", "global_p_fibre_min", "streamlines")
ROW = ("id", "residence_time", "p_fibre_min", "p_fibre_max", "x_at_min", "zone_at_min")


def _data(**multiscale):
    opts = {"n_streamlines": 4, "initial_angles": 3, "domain_factor": 4.0,
            "critical_pressure": -101325.0}
    opts.update(multiscale)
    return {"scene": "multiscale", "title": "coarse V10",
            "fluid": {"model": "newtonian", "viscosity": 817.0}, "solver": dict(COARSE),
            "free_surface": {"mode": "fixed"}, "multiscale": opts,
            "output": {"figures": True}}


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = Path(MPI.COMM_WORLD.bcast(str(tmp_path_factory.mktemp("ms")), root=0)) / "out"
    doc = cli.run_case(cases.parse_case(_data(), "<test>"), out, MPI.COMM_WORLD)
    return doc, out


def test_summary_contract_and_files(run):
    doc, out = run
    for key in CONTRACT:
        assert key in doc and key in doc["units"], key
    assert doc["C_I"] == pytest.approx(0.012834, abs=5e-7)       # Bay, ϑ_f 0.084, r_e 6
    assert doc["domain_factor"] == 4.0
    rows = doc["streamlines"]
    assert [r["label"] for r in rows] == ["psi1", "psi2", "psi3", "psi4", "psi_c"]
    # the confined FEA on every streamline (issue 16), Jeffery's fast path beside it
    assert {r["model"] for r in rows} == {"fea"}
    assert doc["fea_streamlines"] == [r["label"] for r in rows]
    for r in rows:
        assert r["jeffery_error"] >= 0 and r["jeffery_p_fibre_min"] < 0
    assert doc["jeffery_error_max"] == max(r["jeffery_error"] for r in rows)
    for r in rows:
        assert set(ROW) <= set(r)
        assert r["p_fibre_min"] < r["p_fibre_max"]
    assert doc["global_p_fibre_min"] == min(r["p_fibre_min"] for r in rows)
    # spec 07 §1.7: the lips (∓D/2, H_g) and the contact point are the singular points; the
    # global minimum without the nodes in their D/20 disks is the minimum of the rows' own
    corners = doc["corner_points"]
    assert len(corners) == 3 and doc["corner_radius"] == pytest.approx(3.17e-3 / 20, rel=1e-12)
    np.testing.assert_allclose(corners[:2], [[-1.585e-3, 1.2e-3], [1.585e-3, 1.2e-3]],
                               rtol=1e-9)
    assert corners[2][1] == pytest.approx(0.0, abs=1e-12)     # on the substrate
    outside = [r["p_fibre_min_outside_corners"] for r in rows]
    assert doc["global_p_fibre_min_outside_corners"] == min(outside)
    assert doc["global_p_fibre_min_outside_corners"] >= doc["global_p_fibre_min"]
    for r in rows:
        assert r["min_in_corner"] == (r["corner_distance_at_min"] < doc["corner_radius"])
        if not r["min_in_corner"]:
            assert r["p_fibre_min_outside_corners"] == r["p_fibre_min"]
    assert doc["corner_flagged_streamlines"] == [r["label"] for r in rows if r["min_in_corner"]]
    assert doc["deposition"]["mass_balance_error"] < 1e-12      # FS0 carries Q exactly
    assert doc["deposition"]["bead_height"] == pytest.approx(1.2e-3, rel=1e-12)
    if MPI.COMM_WORLD.rank == 0:
        on_disk = json.loads((out / "summary.json").read_text())
        assert on_disk["global_min_streamline"] == doc["global_min_streamline"]
        for name in ("report.md", "streamlines.csv", "streamlines.npz", "streamlines.png",
                     "pressure_bounds.png", "risk_map.png", "streamlines.vtu"):
            assert (out / name).stat().st_size > 0, name
        # the ParaView polylines: every sample a point, segments only within a streamline
        import meshio

        from fenicsvoid import output

        full = output.read_npz(out / "streamlines.npz")[0]
        vtu = meshio.read(out / "streamlines.vtu")
        assert np.array_equal(vtu.points[:, :2], np.column_stack([full["x"], full["y"]]))
        seg = vtu.cells_dict["line"]
        ids = vtu.point_data["id"]
        assert np.all(seg[:, 1] == seg[:, 0] + 1) and np.all(ids[seg[:, 0]] == ids[seg[:, 1]])
        n_lines = len(np.unique(full["id"]))
        assert len(seg) == len(full["id"]) - n_lines
        assert np.array_equal(vtu.point_data["p"], full["p"])


def test_the_dissertations_qualitative_findings(run):
    """Spec 07 §4: extremes at the fibre tips (L4408); the die-swell window (Loc. 2) found on
    every streamline; longer deposition time near the walls than on the centreline (L4366)."""
    doc, _ = run
    rows = {r["label"]: r for r in doc["streamlines"]}
    for r in rows.values():
        assert r["min_at_tips"] and r["max_at_tips"], r["label"]
        assert r["loc2"] is not None and r["loc2"]["dp_min"]["mean"] < 0, r["label"]
        assert r["zone_at_min"] in ("capillary", "gap", "bead", "convergent", "inlet")
    assert rows["psi1"]["residence_time"] > rows["psi_c"]["residence_time"]
    assert rows["psi4"]["residence_time"] > rows["psi_c"]["residence_time"]
    # the fibre feels a negative gauge pressure somewhere on every streamline (spec 07 §4)
    assert all(r["p_fibre_min"] < 0 for r in rows.values())


def test_case_rules_of_the_multiscale_tables():
    """A shear-thinning melt is accepted (issue 16: macro flow and fibres share the law); bad
    [multiscale] values are refused with their key."""
    data = _data()
    data["fluid"] = {"model": "power_law", "consistency": 1.03e4, "power_index": 0.45}
    assert cases.parse_case(data, "<test>").fluid.model == "power_law"
    for key, value, expected in (("fea_streamlines", "some", "'all'"),
                                 ("table_angles", 4, "an integer ≥ 5"),
                                 ("compare_with", "../x", "the name of a sibling")):
        with pytest.raises(cases.CaseError, match=rf"\[multiscale\] {key}: expected {expected}"):
            cases.parse_case(_data(**{key: value}), "<test>")
    with pytest.raises(cases.CaseError, match=r"\[multiscale\] domain_factor"):
        cases.parse_case(_data(domain_factor=0.5), "<test>")
    with pytest.raises(cases.CaseError, match=r"\[multiscale\] n_streamlines: expected an "
                       r"integer ≥ 4"):
        cases.parse_case(_data(n_streamlines=3), "<test>")


def test_bundled_main_job_is_valid():
    case = cases.load_case(Path(__file__).resolve().parents[1] / "cases" / "lsam_multiscale.toml")
    assert case.scene == "multiscale" and case.multiscale.n_streamlines == 22
    assert case.multiscale.initial_angles == 13 and case.multiscale.domain_factor == 0
