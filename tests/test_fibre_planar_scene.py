# SPDX-License-Identifier: MIT
"""The fibre scene with ``[solver] orbit = "planar"`` against its RK4 orbit and Jeffery.

The planar orbit (fenicsvoid.fibre.planar) replaces four solves per RK4 step by the rate at
N angles: on the same mesh it must give the RK4 half period (to RK4's own error), Jeffery's
where the flow is Newtonian (to the confinement's), the stall of SUA, and refuse what is not
planar. Coarse meshes: the heavy rungs are in scripts/bench_fibre.py.
"""

import json
import math
from pathlib import Path

from mpi4py import MPI

import pytest

from fenicsvoid import cases, cli, output
from fenicsvoid.fibre import motion
from fenicsvoid.jeffery import orbits

ELLIPSE = """scene = "fibre"
title = "2D ellipse r_e = 6, coarse"
[particle]
shape = "ellipse"
aspect_ratio = 6.0
semi_minor = 10e-6
[fluid]
{fluid}
[solver]
domain_factor = 10.0
h_tip = 0.1
h_surface = 0.3
h_far = 3.0
{solver}
[time]
{time}
"""

SPHEROID = """scene = "fibre"
title = "3D spheroid r_e = 2, coarse"
[flow]
type = "{flow}"
shear_to_extension = 1.0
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
orbit = "planar"
planar_nodes = 8
"""

NEWTONIAN = 'model = "newtonian"\nviscosity = 1.0'
POWER_LAW = 'model = "power_law"\nconsistency = 1.0\npower_index = 0.5'


def _shared(tmp_path):
    return Path(MPI.COMM_WORLD.bcast(str(tmp_path), root=0))


def _run(tmp_path, name, text):
    root = _shared(tmp_path)
    path = root / f"{name}.toml"
    if MPI.COMM_WORLD.rank == 0:
        path.write_text(text)
    MPI.COMM_WORLD.barrier()
    cli.run_case(cases.load_case(path), root / name, MPI.COMM_WORLD)
    return json.loads((root / name / "summary.json").read_text())


def test_2d_newtonian_planar_half_period_is_the_rk4_one(tmp_path):
    """Linear in L, the rate of a centrally symmetric body has the harmonics 0 and 2φ only
    (Bretherton): 8 angles hold it to rounding, confinement included. RK4 over the same half
    period in 24 steps (Δt ≈ 0.8/γ̇) differs by its own error, that of RK4 on Jeffery's rate
    at that step (6e-4), which the planar orbit does not have."""
    planar = _run(tmp_path, "planar", ELLIPSE.format(
        fluid=NEWTONIAN, solver='orbit = "planar"\nplanar_nodes = 8\nplanar_tolerance = 1e-10',
        time=""))
    assert planar["orbit"] == "planar" and planar["planar_converged"]
    assert planar["planar_nodes"] == 8 and planar["planar_rate_error"] < 1e-12
    assert planar["planar_off_plane"] == 0.0
    assert planar["period"] == pytest.approx(2 * planar["half_period"], rel=1e-12)
    assert planar["steps"] == planar["planar_nodes"] - 1
    t_end, steps = planar["half_period"] * 1.02, 24
    rk4 = _run(tmp_path, "rk4", ELLIPSE.format(fluid=NEWTONIAN, solver="",
                                               time=f"t_end = {t_end!r}\nn_steps = {steps}"))
    assert rk4["orbit"] == "rk4" and rk4["planar_nodes"] is None
    kappa, exact = 35.0 / 37.0, orbits.half_period(6.0)
    jeffery = motion.integrate(lambda p: (0.5 * (1 + kappa * math.cos(2 * p)), {}), 0.0,
                               dt=1.02 * exact / steps, t_end=1.02 * exact,
                               stall_tolerance=1e-9)
    rk4_error = abs(jeffery.half_period / exact - 1)
    assert planar["half_period"] == pytest.approx(rk4["half_period"], rel=2 * rk4_error + 1e-6)
    # the summary's period difference is the RK4 half period's (the run stops after it)
    assert planar["jeffery_period_difference"] == pytest.approx(
        rk4["half_period"] / exact - 1, abs=2 * rk4_error + 1e-6)


def test_2d_shear_thinning_planar_node_times_are_the_rk4_ones(tmp_path):
    """n = 0.5: the rate has higher harmonics (64 angles for a 3e-6 estimate, measured); at
    8 angles the node times carry the interpolant's error. RK4 (fine steps) run to the time
    of the node at φ = π/4 must arrive there, within that error."""
    planar = _run(tmp_path, "planar", ELLIPSE.format(
        fluid=POWER_LAW, solver='orbit = "planar"\nplanar_nodes = 8\nplanar_max_nodes = 8',
        time=""))
    assert planar["planar_nodes"] == 8 and planar["snes_iterations"] > 0
    error = planar["planar_rate_error"]
    assert 0 < error < 0.05
    cols, _ = output.read_csv(_shared(tmp_path) / "planar" / "history.csv")
    t_node, phi_node = float(cols["t"][2]), float(cols["phi"][2])
    assert phi_node == pytest.approx(math.pi / 4, abs=1e-12)
    _run(tmp_path, "rk4", ELLIPSE.format(fluid=POWER_LAW, solver="",
                                         time=f"t_end = {t_node!r}\nn_steps = 6"))
    rk4, _ = output.read_csv(_shared(tmp_path) / "rk4" / "history.csv")
    assert rk4["t"][-1] == pytest.approx(t_node, rel=1e-12)
    # φ(t) from the interpolant: its time error over [0, π/4] is at most the relative rate
    # error times the time taken, so φ is off by at most error · φ̇_max · t_node
    assert abs(rk4["phi"][-1] - phi_node) < error * t_node + 1e-4


def test_3d_planar_newtonian_tumbling_and_stall(tmp_path):
    """SS tumbles with Jeffery's period (r_e = 2: confinement and mesh ~1 %); SUA at
    γ̇/ε̇ = 1 stalls at Jeffery's angle; the coarse mesh's asymmetry turns it off the plane
    by little."""
    ss = _run(tmp_path, "ss", SPHEROID.format(flow="SS"))
    assert ss["dimension"] == 3 and ss["stall_time"] is None
    assert ss["half_period"] == pytest.approx(orbits.half_period(2.0), rel=2e-2)
    assert ss["planar_off_plane"] < 1e-2
    sua = _run(tmp_path, "sua", SPHEROID.format(flow="SUA"))
    assert sua["half_period"] is None
    D = -3.0  # SUA at γ̇/ε̇ = 1 (spec 05 §2.3)
    assert sua["stall_angle"] == pytest.approx(orbits.stall_angle(2.0, D), abs=1e-2)


def test_planar_is_refused_where_the_orbit_leaves_the_plane(tmp_path):
    root = _shared(tmp_path)
    text = SPHEROID.format(flow="SS").replace('[particle]\n',
                                              '[particle]\norientation = [0.3, -1.2, 0.0]\n')
    path = root / "tilted.toml"
    if MPI.COMM_WORLD.rank == 0:
        path.write_text(text)
    MPI.COMM_WORLD.barrier()
    with pytest.raises(cases.CaseError, match=r"\[solver\] orbit: expected 'rk4' here"):
        cases.load_case(path)
    bad = text.replace("planar_nodes = 8", "planar_nodes = 6\nplanar_max_nodes = 40")
    if MPI.COMM_WORLD.rank == 0:
        path.write_text(bad)
    MPI.COMM_WORLD.barrier()
    with pytest.raises(cases.CaseError, match=r"\[solver\] planar_max_nodes"):
        cases.load_case(path)
