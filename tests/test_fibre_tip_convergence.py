# SPDX-License-Identifier: MIT
"""The tip-refinement error estimate (:mod:`fenicsvoid.fibre.convergence`) and Table 5.2.

Richardson's formulas are checked on exact power series, the ladder and the solution transfer
on their contracts, and the estimate on Table 5.2 (spec 05 §6; 2D, SS, r_e = 6, m = 1 Pa·s^n,
R = 10a, φ = 0.7762 rad counter-clockwise = the thesis's −0.7762 clockwise).
"""

import dataclasses
from pathlib import Path

from mpi4py import MPI

import numpy as np
import pytest

from fenicsvoid import cases, kinematics, rheology
from fenicsvoid.fibre import case as fibre_case
from fenicsvoid.fibre import convergence, geometry, stokes
from fenicsvoid.jeffery import orbits, pressure

REPO = Path(__file__).resolve().parent.parent


@pytest.mark.parametrize("order", [0.5, 1.0, 2.0])
def test_richardson_recovers_a_power_series(order):
    """v(h) = v∞ + C h^p on h = 1, 1/2, 1/4: order and limit exact to rounding."""
    h = np.array([1.0, 0.5, 0.25])
    values = -3.0 + 0.4 * h**order
    r = convergence.richardson(values)
    assert r.asymptotic
    assert r.order == pytest.approx(order, rel=1e-12)
    assert r.extrapolated == pytest.approx(-3.0, abs=1e-12)
    assert r.error == pytest.approx(0.4, rel=1e-12)  # |v0 − v∞| = C h0^p
    assert r.extrapolated_error == pytest.approx(0.4 * 0.25**order, rel=1e-12)


def test_richardson_claims_no_order_at_the_noise_level():
    """Differences of opposite sign (the n = 1 ladder: −7.0945, −7.0947, −7.0945): no order,
    the finest value and the largest spread to it."""
    r = convergence.richardson([-7.0945, -7.0947, -7.0945])
    assert not r.asymptotic and r.order is None
    assert r.extrapolated == -7.0945
    assert r.extrapolated_error == pytest.approx(2e-4, rel=1e-9)
    # an order above the accepted range (differences falling 32×) is not claimed either
    assert convergence.richardson([1.0, 1.0 + 2**-5, 1.0 + 2**-5 + 2**-10]).order is None
    with pytest.raises(ValueError, match="three finite"):
        convergence.richardson([1.0, np.nan, 2.0])
    with pytest.raises(ValueError, match="ratio"):
        convergence.richardson([1.0, 2.0, 3.0], ratio=1.0)


def test_tip_ladder_halves_the_tip_zone_sizes():
    sizes = geometry.MeshSizes(tip=0.025, surface=0.1, far=3.0, growth=0.2)
    fine = convergence.tip_refined(sizes, 4.0)
    assert (fine.tip, fine.tip_growth) == (0.025 / 4, 0.2 / 4)
    assert (fine.surface, fine.far, fine.growth) == (0.1, 3.0, 0.2)
    with pytest.raises(ValueError, match="factor"):
        convergence.tip_refined(sizes, 0.5)
    with pytest.raises(ValueError, match="h_tip < h_surface"):
        convergence.tip_refined(geometry.MeshSizes(tip=0.1, surface=0.1), 2.0)


def test_transfer_between_meshes_is_exact_for_linear_fields():
    """P1 and P2 dofs of a linear field: the piecewise-linear interpolant reproduces it."""
    comm = MPI.COMM_WORLD
    coarse = geometry.MeshSizes(tip=0.1, surface=0.3, far=2.0, growth=0.5)
    problems = [stokes.StokesProblem(geometry.ellipse_in_disk(comm, 3.0, 1.0, 9.0, s))
                for s in (coarse, convergence.tip_refined(coarse, 2.0))]
    src, dst = problems
    from dolfinx import fem

    w = fem.Function(src.W)
    A = np.array([[0.3, -1.2], [0.7, 0.4]])
    for space, to_w, field in ((src.V, src.V_to_W, lambda x: A @ x[:2]),
                               (src.Q, src.Q_to_W, lambda x: 2.0 + x[0] - 0.5 * x[1])):
        f = fem.Function(space)
        f.interpolate(field)
        w.x.array[np.asarray(to_w)] = f.x.array
    out = convergence.transfer(src, w, dst)
    x = dst.Q.tabulate_dof_coordinates()[:, :2]
    p = out.x.array[np.asarray(dst.Q_to_W)]
    # inside the source's hull (all but points on the curved boundaries): rounding only
    inside = (np.linalg.norm(x, axis=1) < 8.5) & (np.sum(x**2 / [9.0, 1.0], axis=1) > 1.3)
    np.testing.assert_allclose(p[inside], 2.0 + x[inside, 0] - 0.5 * x[inside, 1], atol=1e-10)


def test_case_option_is_on_in_2d_and_off_in_3d_by_default():
    """Left out, the key is null and the scene decides by dimension (fibre.case docstring)."""
    assert fibre_case.FibreSolverTable().tip_error_estimate is None


@pytest.fixture(scope="module")
def table52():
    """R = 10a (Table 5.2) with the 2D default sizes (tip 0.025b, surface 0.1b, far 3b,
    growth 0.2): the ladder tip 0.025 → 0.00625b at tip growth 0.2 → 0.05 (25k–106k DOFs).
    A coarser base (tip 0.05b, surface 0.2b, growth 0.3) is not in the asymptotic range at
    n = 0.2 (differences −0.072, −0.127: growing) and spreads by 0.17 at n = 1."""
    sizes = geometry.MeshSizes(tip=0.025, surface=0.1, far=3.0, growth=0.2)
    pm = geometry.ellipse_in_disk(MPI.COMM_WORLD, 6.0, 1.0, 60.0, sizes)
    problem = stokes.StokesProblem(pm)
    L2 = kinematics.in_plane_gradient(kinematics.velocity_gradient("SS"))
    return problem, stokes.Superposition(problem), kinematics.local_gradient(
        L2, orbits.planar_rotation(0.7762))


def test_table_5_2_newtonian_is_mesh_converged(table52):
    """n = 1: the ladder agrees to the noise level; the limit is Jeffery's −6.9989 plus the
    R = 10a confinement (+1.4 %, spec 05 §8 F2: within 3 %); MATLAB's −7.65 is 9 % below the
    exact value (spec 05 §7.13) and lies outside the estimate."""
    problem, sup, L_loc = table52
    est = convergence.estimate(problem, L_loc, superposition=sup)
    r = est.p_min
    jeffery = pressure.ellipse_pressure_extrema(L_loc, (6.0, 1.0)).p_tip
    assert r.extrapolated == pytest.approx(jeffery, rel=3e-2)
    assert r.extrapolated_error < 2e-3 * abs(r.extrapolated)
    assert abs(r.extrapolated + 7.65) > 10 * r.extrapolated_error
    assert est.d_min[-1] < 1e-9  # the Newtonian minimum is the tip vertex
    assert est.snes_iterations == 0


def test_table_5_2_power_law_02_within_the_mesh_converged_value(table52):
    """n = 0.2: Table 5.2's −2.83 (MATLAB) and −3.01 (COMSOL) against the extrapolated limit.

    The ladder converges from above at an order below 1 (the cusp of the suction at the
    near-stagnation tip, module docstring of fenicsvoid.fibre.convergence); the estimated
    error of the coarse base value covers its distance to the limit, and the extrapolated
    value lies within the MATLAB–COMSOL spread widened by its own estimated error.
    """
    problem, sup, L_loc = table52
    law = stokes.ScaledLaw(rheology.PowerLaw(1.0, 0.2, 1e-3), 1.0)
    gnf = stokes.NonlinearStokes(problem, sup, law)
    est = convergence.estimate(problem, L_loc, nonlinear=gnf)
    r = est.p_min
    assert r.asymptotic and 0.3 < r.order < 2.0
    assert r.values[0] > r.values[1] > r.values[2]  # monotone, from above
    lo, hi = -3.01 - r.extrapolated_error, -2.83 + r.extrapolated_error
    assert lo <= r.extrapolated <= hi
    # the minimum stays off the tip on every rung (physics, not mesh)
    assert all(0.01 < d < 0.06 for d in est.d_min)


def test_scene_reports_the_estimate_of_its_minimum():
    """``[solver] tip_error_estimate = true``: the ladder starts from the run's own minimum
    (the same solution, so the same value to rounding) and the summary carries the estimate
    with units; off (the 3D default), the keys are null."""
    from fenicsvoid.fibre import scene

    case = cases.load_case(REPO / "cases" / "fibre_power_law_2d.toml")
    law = type(case.fluid)()  # the registry default: Newtonian, 1 Pa s
    solver = dataclasses.replace(case.solver, tip_error_estimate=True)
    time = dataclasses.replace(case.time, t_end=0.1, dt=0.1)
    case = dataclasses.replace(case, tables=dict(case.tables, fluid=law, solver=solver,
                                                 time=time))
    res = scene.run(case, MPI.COMM_WORLD)
    out, units = res.results, res.units
    assert out["tip_error_estimate"] is True
    for key in ("p_min_extrapolated", "p_min_extrapolated_error", "tip_pressure_error",
                "tip_convergence_p_min", "tip_convergence_h_tip", "tip_estimate_time"):
        assert out[key] is not None and key in units, key
    assert out["tip_convergence_p_min"][0] == pytest.approx(out["p_surface_min"], abs=1e-9)
    assert out["tip_pressure_error"] == pytest.approx(
        abs(out["p_surface_min"] - out["p_min_extrapolated"]), rel=1e-9)
    assert out["tip_convergence_h_tip"] == pytest.approx([0.025e-5 * f for f in (1, 0.5, 0.25)])
    off = scene.run(dataclasses.replace(case, tables=dict(
        case.tables, solver=dataclasses.replace(solver, tip_error_estimate=False))),
        MPI.COMM_WORLD).results
    assert off["tip_error_estimate"] is False and off["p_min_extrapolated"] is None
