# SPDX-License-Identifier: MIT
"""Centre-gated disk (spec 05 §4, B.6): the lubrication flow and the fibre's tip pressure in it."""

import numpy as np
import pytest
from scipy.integrate import quad

from fenicsvoid.gated_disk import fibre_pressure as fp
from fenicsvoid.gated_disk import flow
from fenicsvoid.jeffery import orbits, pressure
from fenicsvoid.jeffery.integrals import jeffery_integrals, thesis_upper
from fenicsvoid.jeffery.optimise import exact_minimum

H = 1.5e-3       # half gap of L2852, m
Q = 2e-6         # flow rate, m³/s
FIBRE = (60e-6, 10e-6, 10e-6)   # r_e = 6 (spec 05 §4: 60 µm × 10 µm)
KW = {"flow_rate": Q, "half_gap": H}


def test_flow_carries_the_flow_rate_at_every_radius():
    for r in (H, 7.3 * H, 30 * H):
        flux, _ = quad(lambda z: 2 * np.pi * r * flow.radial_velocity(r, z, **KW), -H, H)
        assert flux == pytest.approx(Q, rel=1e-12)


def test_velocity_gradient_is_the_derivative_of_the_velocity():
    rng = np.random.default_rng(3)
    x = np.column_stack([rng.uniform(-30, 30, 20) * H, rng.uniform(-30, 30, 20) * H,
                         rng.uniform(-1, 1, 20) * H])
    L = flow.velocity_gradient(x, **KW)
    step = 1e-6 * H
    for j in range(3):
        dx = np.zeros(3)
        dx[j] = step
        fd = (flow.velocity(x + dx, **KW) - flow.velocity(x - dx, **KW)) / (2 * step)
        np.testing.assert_allclose(L[:, :, j], fd, rtol=1e-6, atol=1e-9 * np.abs(L).max())
    np.testing.assert_allclose(np.trace(L, axis1=1, axis2=2), 0.0, atol=1e-14 * np.abs(L).max())


def test_velocity_gradient_in_the_plane_x2_0_is_b31():
    r, zeta = 12.0 * H, 0.75
    L = flow.velocity_gradient(np.array([r, 0.0, zeta * H]), **KW)
    ubar = flow.mean_velocity(Q, H)
    vr = ubar * H / r * (1 - zeta**2)
    expected = np.zeros((3, 3))
    expected[0, 0], expected[1, 1], expected[0, 2] = -vr / r, vr / r, -2 * ubar * zeta / r
    np.testing.assert_allclose(L, expected, rtol=1e-13, atol=1e-18)
    # in (B.31)'s units (ū/h): L11 = −X_r⁻²(1 − X_3²), L13 = −2X_3/X_r
    X_r = r / H
    assert L[0, 0] * H / ubar == pytest.approx(-(1 - zeta**2) / X_r**2, rel=1e-13)
    assert L[0, 2] * H / ubar == pytest.approx(-2 * zeta / X_r, rel=1e-13)


def test_transit_time_matches_the_trajectory():
    z = 0.3 * H
    tr = fp.trajectory(z, (1.0, 0.2, 0.3), FIBRE, inlet_radius=H, outlet_radius=10 * H, **KW)
    assert tr.reached_outlet
    assert tr.t[-1] == pytest.approx(flow.transit_time(z, H, 10 * H, **KW), rel=1e-8)
    ubar = flow.mean_velocity(Q, H)
    np.testing.assert_allclose(tr.r**2, H**2 + 2 * ubar * H * (1 - 0.09) * tr.t, rtol=1e-8)
    np.testing.assert_allclose(np.linalg.norm(tr.direction, axis=1), 1.0, rtol=1e-12)


@pytest.mark.parametrize("upper", [np.inf, "thesis"])
def test_tip_pressure_is_K_times_the_axial_strain(upper):
    upper = thesis_upper(FIBRE) if upper == "thesis" else upper
    K = fp.tip_coefficient(FIBRE, integral_upper=upper)
    if np.isinf(upper):
        ints = jeffery_integrals(np.array(FIBRE))
        assert K == pytest.approx(-2 * ints.chi[1] / ints.chi2[1], rel=1e-12)
    rng = np.random.default_rng(5)
    L = rng.normal(size=(12, 3, 3))
    L -= np.trace(L, axis1=1, axis2=2)[:, None, None] / 3 * np.eye(3)
    tip = pressure.tip_pressure(L, FIBRE, integral_upper=upper)
    np.testing.assert_allclose(tip, K * L[:, 0, 0], rtol=1e-11, atol=1e-12 * abs(K))


@pytest.mark.parametrize("axes,upper", [(FIBRE, np.inf), (FIBRE, "thesis"),
                                         ((5e-6, 10e-6, 10e-6), np.inf)])
def test_minimum_map_is_the_global_minimum(axes, upper):
    upper = thesis_upper(axes) if upper == "thesis" else upper
    rng = np.random.default_rng(11)
    r = rng.uniform(1, 30, 6) * H
    z = rng.uniform(-1, 1, 6) * H
    m = fp.minimum_map(r, z, axes, viscosity=2.5, integral_upper=upper, **KW)
    for k in range(6):
        L = flow.velocity_gradient(np.array([r[k], 0.0, z[k]]), **KW)
        best = exact_minimum(L, axes, viscosity=2.5, integral_upper=upper)
        assert m.pbar[k] == pytest.approx(best.pbar, rel=1e-9)
        assert m.pressure[k] == pytest.approx(best.pressure, rel=1e-9)
        if axes[0] > axes[1]:
            assert abs(m.direction[k] @ best.direction) == pytest.approx(1.0, abs=1e-7)


def test_centreline_and_walls_are_planar_flows_with_the_shear_flow_minimum():
    L_ss = np.zeros((3, 3))
    L_ss[2, 1] = 1.0
    ss = exact_minimum(L_ss, FIBRE).pbar
    for r in (H, 4 * H, 30 * H):
        m = fp.minimum_map(r, np.array([-H, 0.0, H]), FIBRE, **KW)
        np.testing.assert_allclose(m.pbar, ss, rtol=1e-12)
        np.testing.assert_allclose(m.flow_type, 0.5, rtol=1e-12)
    # the centreline stretches along the azimuth; the walls at 45° in the (r, z) plane
    m = fp.minimum_map(30 * H, np.array([0.0, H]), FIBRE, **KW)
    np.testing.assert_allclose(np.abs(m.direction[0]), [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(np.abs(m.direction[1]), [0.5**0.5, 0, 0.5**0.5], atol=1e-12)


def test_least_negative_height_is_equibiaxial():
    r = 30 * H
    # (1 − ζ²)h/(ζ r) = 1/√2 → ζ² + (r/(√2 h))ζ − 1 = 0
    c = r / (np.sqrt(2) * H)
    zeta = (-c + np.sqrt(c * c + 4)) / 2
    m = fp.minimum_map(r, zeta * H, FIBRE, **KW)
    assert float(m.flow_type) == pytest.approx(1 / (2 * np.sqrt(3)), rel=1e-12)
    grid = fp.minimum_map(r, np.linspace(0, 1, 2001) * H, FIBRE, **KW)
    assert grid.flow_type.min() >= 1 / (2 * np.sqrt(3)) * (1 - 1e-12)
    # the least negative minimum over the height: a kink (two eigenvalues cross), so the grid
    # approaches it linearly from below
    assert float(m.pbar) >= grid.pbar.max()
    assert float(m.pbar) == pytest.approx(grid.pbar.max(), rel=1e-3)
    assert float(m.pbar) == pytest.approx(fp.tip_coefficient(FIBRE) / (2 * np.sqrt(3)), rel=1e-12)


def test_published_b6_values_with_the_h_inverse_of_b36():
    """L2854: −10.36 at the walls and centreline, −9.63 at X_3 = 0.25 (the grid of L2852).

    The published values are ours divided by h = 1.5 (mm): (B.36) multiplies the pressure by
    h⁻¹ although p̄ is already dimensionless (a fibre's Jeffery pressure does not depend on its
    size). Without that factor the disk's minimum is the simple-shear one, −15.534 for r_e = 6.
    """
    h_mm = 1.5
    r = np.linspace(1, 30, 100) * H
    wall = fp.minimum_map(r[-1], H, FIBRE, **KW).pbar
    centre = fp.minimum_map(r[-1], 0.0, FIBRE, **KW).pbar
    grid, _ = fp.grid_minimum(r, 0.25 * H, FIBRE, **KW)
    assert float(wall) / h_mm == pytest.approx(-10.36, abs=0.005)
    assert float(centre) / h_mm == pytest.approx(-10.36, abs=0.005)
    assert float(grid[-1]) / h_mm == pytest.approx(-9.63, abs=0.005)
    # the exact optimum at X_3 = 0.25 is 0.2 % below the grid's
    exact = float(fp.minimum_map(r[-1], 0.25 * H, FIBRE, **KW).pbar)
    assert exact < grid[-1] and exact / h_mm == pytest.approx(-9.654, abs=0.001)


def test_grid_minimum_converges_to_the_optimum_from_above():
    r, z = np.array([3 * H, 17 * H]), np.array([0.4 * H, 0.8 * H])
    exact = fp.minimum_map(r, z, FIBRE, **KW).pbar
    errors = []
    for n in (12, 24, 48, 96):
        g, p = fp.grid_minimum(r, z, FIBRE, n_phi=2 * n, n_theta=n, **KW)
        assert np.all(g >= exact - 1e-12)
        errors.append(np.max(g - exact))
    # the tip pressure is quadratic about its minimum: the error falls ~4× per halving
    assert errors[-1] < errors[0] / 20
    assert errors[-1] < 5e-3 * abs(exact).max()


def test_wall_fibre_follows_jefferys_shear_orbit():
    """On the wall the fibre is not carried: it turns in the wall's simple shear."""
    r1 = 2 * H
    p0 = np.array([0.3, 0.4, 0.5])
    tr = fp.trajectory(H, p0, FIBRE, inlet_radius=r1, outlet_radius=30 * H, t_end=0.02,
                       n_points=41, **KW)
    assert not tr.reached_outlet
    np.testing.assert_allclose(tr.r, r1, rtol=0, atol=0)
    L = flow.velocity_gradient(np.array([r1, 0.0, H]), **KW)
    ref = orbits.integrate_direction(L, 6.0, p0, tr.t).y.T
    np.testing.assert_allclose(tr.direction, ref, atol=1e-8)
    with pytest.raises(ValueError, match="wall"):
        fp.trajectory(H, p0, FIBRE, inlet_radius=r1, outlet_radius=30 * H, **KW)


def test_centreline_fibre_turns_by_the_closed_form_of_planar_extension():
    """On the centreline Γ = e(r)·diag(−1, 1, 0) and Ξ = 0, with the strain ∫e dt = ln(r/r1):
    ``p ∝ (p1 e^(−κε), p2 e^(κε), p3)``; the axis turns towards the azimuth and its tip pressure
    towards the minimum, which it never passes."""
    p0 = np.array([1.0, 0.05, 0.2])
    tr = fp.trajectory(0.0, p0, FIBRE, inlet_radius=H, outlet_radius=30 * H, **KW)
    assert tr.reached_outlet and tr.r[-1] == pytest.approx(30 * H, rel=1e-10)
    kappa = orbits.shape_factor(6.0)
    strain = np.log(tr.r / H)[:, None]
    expected = p0 / np.linalg.norm(p0) * np.exp(kappa * strain * np.array([-1.0, 1.0, 0.0]))
    expected /= np.linalg.norm(expected, axis=1, keepdims=True)
    np.testing.assert_allclose(tr.direction, expected, atol=1e-8)
    assert np.all(tr.pbar_tip >= tr.pbar_min - 1e-12)
    assert np.all(np.diff(tr.pbar_tip) < 0)
