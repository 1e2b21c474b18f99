# SPDX-License-Identifier: MIT
"""The deposition scene end to end (spec 07 §7 V4), and its case-file checks, 2 MPI ranks."""

import json
from pathlib import Path

from mpi4py import MPI

import numpy as np
import pytest

from fenicsvoid import cases, cli

CONTRACT = ("bead_height", "swell_ratio", "pressure_drop", "max_shear_rate",
            "mass_balance_error", "free_surface_iterations", "kinematic_residual", "dofs")
COARSE = {"h_bulk": 2.4e-4, "h_corner": 4.8e-5, "h_surface": 1.2e-4}   # ≈ 2e4 dofs


def _case(mode, **geometry):
    data = {"scene": "deposition", "title": f"coarse {mode}",
            "geometry": dict(geometry), "fluid": {"model": "newtonian", "viscosity": 817.0},
            "solver": dict(COARSE), "free_surface": {"mode": mode, "relaxation": 0.7},
            "output": {"figures": mode == "computed", "fields": mode == "fixed"}}
    return cases.parse_case(data, "<test>")


def _shared_tmp(tmp_path):
    return Path(MPI.COMM_WORLD.bcast(str(tmp_path), root=0))


def test_mass_balance_is_checked_on_input():
    with pytest.raises(cases.CaseError, match=r"\[geometry\] bead_height: expected the mass "
                       r"balance U_in·W_in = V_s·h_b .*found h_b = 0.0015 m"):
        _case("fixed", bead_height=1.5e-3)
    case = _case("fixed")
    assert case.geometry.bead_height == pytest.approx(0.024 * 5.08e-3 / 0.1016, rel=1e-12)
    with pytest.raises(cases.CaseError, match=r"\[free_surface\] mode: expected 'computed' or "
                       r"'fixed'"):
        cases.parse_case({"scene": "deposition", "free_surface": {"mode": "guess"}}, "<t>")


def test_bad_case_file_exits_2(tmp_path):
    path = _shared_tmp(tmp_path) / "bad.toml"
    if MPI.COMM_WORLD.rank == 0:
        path.write_text('scene = "deposition"\n[geometry]\nbead_height = 2e-3\n')
    MPI.COMM_WORLD.Barrier()
    assert cli.main(["check", str(path)]) == 2


def test_fixed_shape_run(tmp_path):
    """FS0: zero penetration on the prescribed shape; the bead carries Q exactly."""
    out = _shared_tmp(tmp_path) / "fs0"
    doc = cli.run_case(_case("fixed"), out, MPI.COMM_WORLD)
    assert doc["mass_balance_error"] < 1e-12
    assert abs(doc["free_surface_leak"]) < 1e-10
    assert doc["free_surface_iterations"] == 1
    assert doc["bead_height"] == pytest.approx(1.2e-3, rel=1e-12)
    if MPI.COMM_WORLD.rank == 0:
        assert (out / "fields.xdmf").is_file()
    # the stages of the run, with rank 0's times (the same document on every rank)
    assert list(doc["stage_times"]) == ["mesh and Stokes problem",
                                        "Stokes solve on the fixed surface", "results"]
    assert sum(doc["stage_times"].values()) <= doc["wall_time"]
    assert MPI.COMM_WORLD.allgather(doc["stage_times"]) == [doc["stage_times"]] * (
        MPI.COMM_WORLD.size)


def test_computed_free_surface_run(tmp_path):
    """FS1 on a coarse mesh: contract keys, mass balance, plug-flow bead height ≈ h_b."""
    out = _shared_tmp(tmp_path) / "fs1"
    cli.run_case(_case("computed"), out, MPI.COMM_WORLD)
    doc = json.loads((out / "summary.json").read_text())
    for key in CONTRACT:
        assert key in doc and key in doc["units"], key
    # the computed bead height at Γ5 equals Q/V_s up to the contact-line leakage, which is
    # O(h_contact) (free_surface docstring): with the default 2-cell Navier-slip patch at the
    # contact point measured 0.33 % on the case file's mesh (h_contact = D/300) and 0.39 % on
    # this one (D/200, ≈ 2.3e4 dofs); 2 % bounds it
    assert doc["mass_balance_error"] < 2e-2
    assert doc["bead_height"] == pytest.approx(1.2e-3, rel=2e-2)
    assert abs(doc["free_surface_leak"]) == pytest.approx(doc["mass_balance_error"], abs=1e-6)
    assert doc["free_surface_iterations"] > 1
    # the contact point's Navier-slip patch: 2 contact cells (h_contact = h_corner/3)
    assert doc["contact_slip_length"] == pytest.approx(2 * COARSE["h_corner"] / 3, rel=1e-12)
    # the kinematic residual lives at the singular points (spec 07 §1.7): without the D/20
    # disks around the lips and the contact point the RMS drops by an order of magnitude
    # (measured 1.33e-2 → 1.68e-3 here; 1.05e-2 → 6.4e-4 on the case file's mesh, below the
    # 1e-3 tolerance)
    assert doc["kinematic_residual_outside_corners"] < 0.2 * doc["kinematic_residual"]
    assert doc["kinematic_residual_outside_corners"] < 2e-3
    assert doc["kinematic_residual_max_outside_corners"] < doc["kinematic_residual_max"]
    # the pressure budget adds up (fenicsvoid.deposition.pressure)
    parts = sum(doc[f"pressure_drop_{k}"] for k in ("inlet", "contraction", "capillary", "gap"))
    assert parts == pytest.approx(doc["pressure_drop"], rel=1e-3)
    # the top surface bulges above the bead only mildly (level-flow preset): measured 1.03
    assert 1.0 <= doc["swell_ratio"] < 1.1
    assert doc["pressure_drop"] > 0
    assert doc["max_shear_rate"] > doc["max_shear_rate_outside_corners"] > 0
    if MPI.COMM_WORLD.rank == 0:
        for name in ("velocity.png", "shear_rate.png", "pressure.png",
                     "velocity_profiles.png", "free_surface_history.csv"):
            assert (out / name).is_file(), name


def test_free_surface_moves_only_the_bead_and_gap():
    """FS1 moves vertices along spines in the gap and the bead only: the inlet Γ1 stays the
    straight line y = inlet_y and every vertex above the capillary entrance keeps its place
    (the nozzle's wide part lies right of the lip's x too; moving it distorted Γ1 and changed
    the pressure drop by 5 %)."""
    from fenicsvoid.deposition import geometry
    from fenicsvoid.deposition import scene as deposition

    case = _case("computed")
    _, fmesh0, _, _, _ = deposition.build(case, MPI.COMM_WORLD)
    before = fmesh0.mesh.geometry.x.copy()
    sol = deposition.solve(case, MPI.COMM_WORLD)
    assert len(sol.history.residual) > 1
    x = sol.fmesh.mesh.geometry.x
    params = sol.fmesh.params
    comm = MPI.COMM_WORLD

    def upper(coords):   # every vertex above the capillary entrance, all ranks, sorted
        pts = np.vstack(comm.allgather(coords[coords[:, 1] >= params["capillary_entrance_y"]]))
        return np.unique(pts, axis=0)

    ref, got = upper(before), upper(x)
    assert len(ref) > 100
    np.testing.assert_array_equal(got, ref)
    inlet = sol.fmesh.facet_tags.find(geometry.INLET)
    mesh = sol.fmesh.mesh
    mesh.topology.create_connectivity(1, 0)
    f2v = mesh.topology.connectivity(1, 0)
    nodes = np.unique(np.concatenate([f2v.links(f) for f in inlet])) if inlet.size else []
    if len(nodes):
        np.testing.assert_allclose(x[nodes, 1], params["inlet_y"], rtol=0, atol=1e-12)


def test_contact_model_keys_are_checked():
    base = {"scene": "deposition"}
    for fs, match in (({"contact_model": "wet"}, r"contact_model: expected 'patch' or "
                       r"'navier'"),
                      ({"slip_length": 0.03}, r"slip_length: expected no slip_length with "
                       r"contact_model = 'patch'"),
                      ({"contact_model": "navier", "slip_length": -1.0},
                       r"slip_length: expected a positive slip length"),
                      ({"stream": "guess"}, r"stream: expected 'flux' or 'projection'")):
        with pytest.raises(cases.CaseError, match=rf"\[free_surface\] {match}"):
            cases.parse_case({**base, "free_surface": fs}, "<t>")


def test_navier_contact_holds_mass(tmp_path):
    """``contact_model = "navier"`` (issue 16): every cross-section carries the inlet flux.

    With the 2-cell patch the surface leaks ≈ V_s × the height of its last free vertex
    (3.3e-3 of Q on the bundled mesh, measured); with Navier slip (ℓ_s = D/30) and the melt at
    rest at the contact vertex, flux-integrated surface and contact cells h_corner/9 the
    sections of this coarse mesh carry Q within 1.8e-4 (bench_deposition --quick, ℓ_s = D/30:
    1.1e-4 on the bead), so 3e-4 bounds it; the patch run above leaks 3.9e-3.
    """
    out = _shared_tmp(tmp_path) / "navier"
    solver = dict(COARSE, h_contact=COARSE["h_corner"] / 9)
    data = {"scene": "deposition", "title": "coarse navier",
            "fluid": {"model": "newtonian", "viscosity": 817.0}, "solver": solver,
            "free_surface": {"mode": "computed", "contact_model": "navier", "relaxation": 0.35,
                             "move_tolerance": 1e-5, "max_iterations": 80},
            "output": {"figures": False, "fields": False}}
    doc = cli.run_case(cases.parse_case(data, "<test>"), out, MPI.COMM_WORLD)
    assert doc["contact_model"] == "navier" and doc["surface_stream"] == "flux"
    assert doc["navier_slip_length"] == pytest.approx(3.17e-3 / 30, rel=1e-12)
    # measured here: nozzle 7.4e-5, bead 1.8e-4, front 1.1e-4 (the patch: 3.9e-3 through the
    # front); the sections ending at the left lip carry its discretisation error (7.3e-4 here,
    # 1.8e-5 with the bundled cases' D/1600 lips), not the contact's: not bounded here
    for kind in ("nozzle", "bead", "front"):
        assert doc[f"section_flux_error_{kind}"] < 3e-4, kind
    assert doc["mass_balance_error"] < 3e-4
    assert doc["bead_height"] == pytest.approx(1.2e-3, rel=3e-4)
