# SPDX-License-Identifier: MIT
"""The main job (``cases/lsam_multiscale.toml``) on its coarse rung against its converged answer.

The bundled case with every macro mesh size doubled (f = 2 of ``scripts/bench_multiscale.py
--refinement-study 2,1.41,1``, 28.9k dofs): the free surface with the Navier contact line,
22 + 1 streamlines, the confined FEA on every streamline × 13 angles, the effective domain
computed. Reference values: the bench's f = 1 rung (the bundled mesh, 72.8k dofs), whose
edge-streamline minima changed by ≤ 1.4 % from the f = 1.41 rung (ψ1 1.0 %, ψ2 0.9 %, ψ3 0.5 %,
ψ4 0.0 %, ψ22 1.4 %: converged to the issue's 3 %). Measured at f = 2 against f = 1: ψ1 0.2 %,
ψ2 3.7 %, ψ3 1.6 %, ψ4 0.6 %, ψ19–ψ21 ≤ 0.5 %, ψ22 0.8 %; the tolerance 5 % covers the coarse
rung's own discretisation error with that margin.
"""

import dataclasses
from pathlib import Path

from mpi4py import MPI

import pytest

from fenicsvoid import cases
from fenicsvoid.coupling import scene

CASE = Path(__file__).resolve().parents[1] / "cases" / "lsam_multiscale.toml"

CONVERGED = {   # MPa: bench_multiscale --refinement-study, f = 1 (bundled mesh), p_fibre_min
    "psi1": -1.940, "psi2": -1.033, "psi3": -0.818, "psi4": -0.869,
    "psi19": -0.938, "psi20": -1.076, "psi21": -1.358, "psi22": -2.365}
CONVERGED_OUTSIDE_CORNERS = -1.580   # MPa, global minimum outside the D/20 disks, f = 1
TOLERANCE = 0.05                     # module docstring


@pytest.fixture(scope="module")
def main_job():
    base = cases.load_case(CASE)
    keys = ("h_bulk", "h_corner", "h_surface", "h_contact")
    solver = dataclasses.replace(base.solver, **{k: 2.0 * getattr(base.solver, k) for k in keys})
    case = dataclasses.replace(base, tables=dict(base.tables, solver=solver))
    return scene.run(case, MPI.COMM_WORLD).results


def test_edge_streamlines_against_the_converged_rung(main_job):
    rows = {row["label"]: row for row in main_job["streamlines"]}
    for label, value in CONVERGED.items():
        assert rows[label]["p_fibre_min"] * 1e-6 == pytest.approx(value, rel=TOLERANCE), label
    assert main_job["global_p_fibre_min_outside_corners"] * 1e-6 == pytest.approx(
        CONVERGED_OUTSIDE_CORNERS, rel=TOLERANCE)
    # the worst fibres are at the edges and the right edge is the worst (f = 1: ψ22)
    assert main_job["global_min_streamline"] == "psi22"
    assert rows["psi_c"]["p_fibre_min"] > max(CONVERGED.values()) * 1e6


def test_the_macro_flow_holds_mass(main_job):
    """Navier contact line: every cross-section within 1e-3 of Q on this rung (measured 4.6e-4;
    3.6e-5 on the bundled mesh), the bead at the mass-balance height."""
    dep = main_job["deposition"]
    assert dep["contact_model"] == "navier"
    assert dep["section_flux_error_max"] < 1e-3
    assert dep["bead_height"] == pytest.approx(1.2e-3, rel=1e-3)
    assert {row["model"] for row in main_job["streamlines"]} == {"fea"}
