# SPDX-License-Identifier: MIT
"""The fibre scene end to end, and Table 5.2 (spec 05 §8 F3)."""

import dataclasses
import json
from pathlib import Path

from mpi4py import MPI

import numpy as np
import pytest

from fenicsvoid import cases, cli, kinematics, output, rheology
from fenicsvoid.fibre import geometry, stokes
from fenicsvoid.jeffery import orbits, pressure

REPO = Path(__file__).resolve().parent.parent
CONTRACT = ("period", "half_period", "stall_angle", "stall_time", "p_tip_min", "p_tip_max",
            "p_surface_min", "p_surface_max", "dofs", "steps", "jeffery_rate_difference",
            "jeffery_tip_pressure_difference")


def _shared_tmp(tmp_path):
    return Path(MPI.COMM_WORLD.bcast(str(tmp_path), root=0))


def test_newtonian_2d_orbit_against_jeffery(tmp_path):
    case = cases.load_case(REPO / "cases" / "fibre_ellipse_2d.toml")
    tables = dict(case.tables, output=dataclasses.replace(case.output, fields=True))
    case = dataclasses.replace(case, tables=tables)
    out = _shared_tmp(tmp_path) / "run"
    doc = cli.run_case(case, out, MPI.COMM_WORLD)
    # fields written via a scratch folder next to the results folder, which is gone afterwards
    assert (out / "fields.xdmf").is_file() and (out / "fields.h5").is_file()
    assert not [p.name for p in out.parent.iterdir() if ".fields." in p.name]
    on_disk = json.loads((out / "summary.json").read_text())
    for key in CONTRACT:
        assert key in on_disk and key in on_disk["units"], key
    # R = 40a: confinement −0.5 % on φ̇(π/2) slows the slow phase; measured +0.25 %
    assert on_disk["period"] == pytest.approx(orbits.tumbling_period(6.0), rel=5e-3)
    assert on_disk["half_period"] == pytest.approx(0.5 * on_disk["period"], rel=1e-3)
    assert on_disk["stall_angle"] is None
    # amplitude-normalised differences (scene docstring): measured 1.4e-4 and 7.6e-4
    assert on_disk["jeffery_rate_difference"] < 2e-3
    assert on_disk["jeffery_tip_pressure_difference"] < 5e-3
    # tip pressure −(1 + r_e) μγ̇ (spec 05 §3.6), sampled at Δt = 0.1 near φ = π/4
    assert on_disk["p_tip_min"] == pytest.approx(-7.0, rel=5e-3)
    cols, units = output.read_csv(out / "history.csv")
    assert len(cols["t"]) == doc["steps"] + 1
    assert {"t", "phi", "phi_rate", "p_tip", "p_min", "p_max", "jeffery_phi_rate"} <= set(cols)
    assert units["phi_rate"] == units["jeffery_phi_rate"] == "rad/s" and units["p_tip"] == "Pa"
    for png in ("history.png", "pressure.png"):
        assert (out / png).stat().st_size > 10_000


SPHEROID_CASE = """scene = "fibre"
title = "3D spheroid r_e = 2, coarse mesh, Newtonian quarter orbit"
[particle]
shape = "spheroid"
aspect_ratio = 2.0
semi_minor = 10e-6
[fluid]
model = "newtonian"
viscosity = 1.0
[solver]
domain_factor = 5.0
h_tip = 0.05
h_surface = 0.3
h_far = 2.0
growth = 0.5
[time]
t_end = 4.0
n_steps = 16
"""


def test_newtonian_3d_scene_fitted_tips(tmp_path):
    """3D scene: tip pressures from the cap fit (fenicsvoid.fibre.tip) against Jeffery.

    Coarse r_e = 2 spheroid in R = 5a (30k DOFs): the differences include the confinement, and
    the two gmsh versions mesh it differently. Measured (Debian 12 / Debian 13): rate 0.67 /
    0.68 %; tip pressure, fit 2.6 / 5.6 % against the vertex values' 6.7 / 7.0 %; the two tips,
    equal by central symmetry, 3.6 / 3.3 % apart with the fit against 6.0 / 6.6 %.
    """
    root = _shared_tmp(tmp_path)
    path = root / "spheroid.toml"
    if MPI.COMM_WORLD.rank == 0:
        path.write_text(SPHEROID_CASE)
    MPI.COMM_WORLD.barrier()
    out = root / "run"
    cli.run_case(cases.load_case(path), out, MPI.COMM_WORLD)
    doc = json.loads((out / "summary.json").read_text())
    for key in CONTRACT + ("p_tip_vertex_min", "p_tip_vertex_max",
                           "jeffery_tip_pressure_vertex_difference"):
        assert key in doc and key in doc["units"], key
    assert doc["tip_pressure_method"] == "fit"
    assert doc["jeffery_rate_difference"] < 1.5e-2
    assert doc["jeffery_tip_pressure_difference"] < 8e-2
    assert doc["jeffery_tip_pressure_difference"] < doc["jeffery_tip_pressure_vertex_difference"]
    cols, _ = output.read_csv(out / "history.csv")
    scale = np.abs(cols["jeffery_p_tip"]).max()
    spread = np.abs(cols["p_tip"] - cols["p_tip_2"]).max() / scale
    assert spread < 5e-2
    for png in ("history.png", "pressure.png"):  # pressure: the unrolled surface map
        assert (out / png).stat().st_size > 10_000


def test_power_law_2d_scene_steps(tmp_path):
    case = cases.load_case(REPO / "cases" / "fibre_power_law_2d.toml")
    doc = cli.run_case(case, _shared_tmp(tmp_path) / "gnf", MPI.COMM_WORLD)
    assert doc["steps"] == 1 and doc["snes_iterations"] > 0
    assert doc["jeffery_rate_difference"] is None  # Newtonian runs only
    # 2D shear-thinning hardly changes the rate (L3167); the tip suction drops (Table 5.2)
    assert -7.5 < doc["p_tip_min"] < -2.0
    # the 2D default carries the tip error estimate: at n = 0.5 the tip-zone ladder converges
    # from above in the asymptotic range (measured −3.629, −3.743, −3.775 Pa: order 1.8), so
    # the extrapolated minimum is deeper than the mesh value by its estimated error
    assert doc["tip_error_estimate"] is True
    assert 0.3 < doc["tip_convergence_order"] < 4.0
    assert doc["p_min_extrapolated"] < doc["p_surface_min"]
    assert doc["tip_pressure_error"] == pytest.approx(
        doc["p_surface_min"] - doc["p_min_extrapolated"], rel=1e-9)
    assert doc["p_min_extrapolated_error"] < 0.5 * doc["tip_pressure_error"]


@pytest.fixture(scope="module")
def table52_problem():
    # tip b/80: converged for P_min (b/80 → b/160 changes the two tips' minima −2.83/−2.72 →
    # −2.81/−2.76 at n = 0.2, measured, i.e. ≤ 2.5 %)
    pm = geometry.ellipse_in_disk(MPI.COMM_WORLD, 6.0, 1.0, 60.0,
                                  geometry.MeshSizes(tip=0.0125, surface=0.1, far=3.0,
                                                     growth=0.2))
    problem = stokes.StokesProblem(pm)
    return problem, stokes.Superposition(problem)


@pytest.mark.parametrize("n", [1.0, 0.2])
def test_f3_table_5_2(table52_problem, n):
    """Table 5.2 (2D, SS, r_e = 6, m = 1, R = 10a, snapshot at the first P_min peak).

    The dissertation's φ0 = −0.7762 rad with φ̇0 = −0.5087 is clockwise-positive (5.93); in
    our counter-clockwise convention it is φ = +0.7762, φ̇ = +0.5087.

    n = 1: the table's −7.65 is 9 % below the exact 2D Jeffery value (spec 05 §7.13), so the
    reference is Jeffery, −6.9989/+1.1665 at this angle; R = 10a confinement makes |P_min|
    ~1.3 % larger (−7.09 measured), hence 3 % (spec 05 §8 F2). n = 0.2: directly against
    MATLAB's −2.83/1.11 within 6 %, the MATLAB–COMSOL spread of Table 5.2 (spec 05 §6, "max
    discrepancy about 6 %"; COMSOL −3.01/1.10). Measured P_min = −2.48, −2.64, −2.83, −2.81 at
    h_tip = b/20, b/40, b/80, b/160: the minimum sits next to the tip (≈ 0.03b from it), and
    the P1 value at the tip vertex itself stays at −2.37…−2.44 on every mesh. The tip is where
    the wall shear nearly vanishes at this angle, so the power-law viscosity peaks there (capped
    by the regularisation γ̇_ε) — our reading of that local dip [EST, not separately verified].
    The recovered pressure (:class:`stokes.SurfaceTraction`) oscillates by ±0.2 between vertex
    and mid-edge nodes in that layer at n = 0.2, so the P1 surface minimum is the one checked.
    """
    problem, sup = table52_problem
    L2 = kinematics.in_plane_gradient(kinematics.velocity_gradient("SS"))
    L_loc = kinematics.local_gradient(L2, orbits.planar_rotation(0.7762))
    Y = sup.velocity(L_loc)
    assert Y[2] == pytest.approx(0.5087, abs=1e-3)
    law = stokes.ScaledLaw(rheology.PowerLaw(1.0, n, 1e-3), 1.0)
    gnf = stokes.NonlinearStokes(problem, sup, law)
    omega, w, _ = gnf.solve(L_loc, [Y[2]])
    ext = problem.extremes(problem.surface_pressure(w) - problem.gauge(w))
    if n == 1.0:
        jeffery = pressure.ellipse_pressure_extrema(L_loc, (6.0, 1.0))
        assert jeffery.p_tip == pytest.approx(-6.9989, abs=1e-4)
        assert ext["min"] == pytest.approx(jeffery.p_tip, rel=3e-2)
        assert ext["max"] == pytest.approx(1.1665, rel=3e-2)
        rec = sup.surface.extremes(gnf.recovered_pressure(w))
        assert rec["min"] == pytest.approx(jeffery.p_tip, rel=3e-2)
    else:
        assert ext["min"] == pytest.approx(-2.83, rel=6e-2)
        assert ext["max"] == pytest.approx(1.11, rel=6e-2)
        # the minimum is at a tip (within the tip's curvature radius b²/a = b/6)
        assert abs(abs(ext["x_min"][0]) - 6.0) < 1.0 / 6.0
    assert omega[0] == pytest.approx(Y[2], rel=1e-3)  # 2D: rate nearly unchanged (L3167)
