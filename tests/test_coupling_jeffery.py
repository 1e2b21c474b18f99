# SPDX-License-Identifier: MIT
"""The fast fibre path along streamlines: frame mapping (V8) and homogeneous-flow reproduction."""

import math

import numpy as np
import pytest

from fenicsvoid import kinematics
from fenicsvoid.coupling import analytic_flows as af
from fenicsvoid.coupling import frames, jeffery2d
from fenicsvoid.coupling import pressure_bounds as pb
from fenicsvoid.coupling import streamlines as sl
from fenicsvoid.jeffery import orbits, pressure
from fenicsvoid.jeffery import scene as jscene

R_E = 6.0
KAPPA = (R_E**2 - 1) / (R_E**2 + 1)
PERIOD = 2 * math.pi * (R_E + 1 / R_E)  # 38.75 s at γ̇ = 1 (spec 07 V8)


def _shear_line(rate=1.0, periods=1.0, y=0.5):
    # u_x = γ̇ y; the ψc streamline at height y runs x = 0 → exit_x in `periods` Jeffery periods
    exit_x = periods * PERIOD / rate * rate * y
    flow = af.LinearFlow.simple_shear(rate, ((0.0, 2 * y), (0.0, 0.0)), exit_x)
    return sl.streamlines(flow, 1, rtol=1e-12, atol=1e-14)[-1]


def test_frame_mapping_is_identity_in_the_plane():
    L = np.array([[0.3, 1.2], [-0.4, -0.1]])
    np.testing.assert_allclose(frames.to_fibre_plane(L), L - 0.1 * np.eye(2))
    with pytest.raises(ValueError, match="expected"):
        frames.to_fibre_plane(np.eye(3))


def test_stage_rate_equals_the_jeffery_module():
    rng = np.random.default_rng(7)
    L2 = frames.to_fibre_plane(rng.normal(size=(50, 2, 2)))
    theta = rng.uniform(-3, 3, size=50)
    np.testing.assert_allclose(jeffery2d.angular_velocity(L2, theta, KAPPA),
                               orbits.planar_angular_velocity(L2, theta, R_E),
                               rtol=1e-13, atol=1e-14)


def test_v8_simple_shear_rate_and_period():
    """Macro shear u_x = γ̇ y: θ' = −(γ̇/2)(1 − κ cos 2θ), period 38.75 s (spec 07 V8)."""
    assert PERIOD == pytest.approx(38.75, abs=5e-3)
    line = _shear_line()
    assert line.residence_time == pytest.approx(PERIOD, rel=1e-12)
    hist = jeffery2d.along_streamline(line, viscosity=817.0)
    assert len(hist.theta0) == 13
    np.testing.assert_allclose(hist.theta0[1] - hist.theta0[0], math.pi / 12)
    exact = -0.5 * (1 - KAPPA * np.cos(2 * hist.theta))
    np.testing.assert_allclose(hist.theta_rate, exact, atol=1e-14)
    # one period: every fibre turns by −2π (clockwise); RK4 at Δt = 0.02 s: error ~1e-9 rad
    np.testing.assert_allclose(hist.theta[:, -1] - hist.theta[:, 0], -2 * math.pi, atol=1e-7)


@pytest.mark.parametrize("y", [0.3e-3, 1.7e-3])
def test_straight_channel_reproduces_homogeneous_jeffery(y):
    """A Poiseuille streamline is homogeneous shear: orbit and pressure of the Jeffery scene."""
    ch = af.PoiseuilleChannel(2e-3, 0.02, 0.005, viscosity=817.0, inlet_pressure=2e5)
    seeds = sl.Seeds(np.array([[0.0, y]]), np.array([0.5]), np.array([1]), ("psi1",), 1.0,
                     np.array([1.0, 0.0]))
    line = sl.sample(ch, seeds, sl.trace(ch, seeds.points, rtol=1e-12, atol=1e-15))[0]
    theta0 = np.array([-1.2, 0.0, 0.4, 1.5])
    hist = jeffery2d.along_streamline(line, theta0=theta0, viscosity=817.0)
    g = float(ch.shear_rate(y))
    # the homogeneous flow in the fibre frame: L2 = [[0, γ̇], [0, 0]] in (X2, X3)
    L3 = np.zeros((3, 3))
    L3[1:, 1:] = frames.to_fibre_plane(line.L[0])
    assert L3[1, 2] == pytest.approx(g, rel=1e-14)
    for j, th0 in enumerate(theta0):
        orb = orbits.orbit(L3, R_E, (th0, 0.5 * math.pi, 0.0), line.t[-1], planar=True,
                           n_steps=len(line.t) - 1, method="closed")
        # RK4 at Δt = 0.02/γ̇ against the closed form: global error ≲ 1e-7 rad
        th_err = np.abs(hist.theta[j] - orb.angles[:, 0]).max()
        assert th_err < 1e-7
        ph = jscene.orbit_pressure(orb, (42e-6, 7e-6), viscosity=817.0)
        scale = 817.0 * abs(g)
        # |dp/dθ| ≤ 14 μγ̇ for r_e = 6 (p_tip = −2μ Γ11_loc (a + b)/b): the angle error bounds it
        tol = 14 * scale * th_err + 1e-9 * scale
        np.testing.assert_allclose(hist.dp_min[j], ph.minimum, rtol=0, atol=tol)
        np.testing.assert_allclose(hist.p_tip[j] - hist.p_stream, ph.tip, rtol=0, atol=tol)
    # the gauge is the channel pressure at the fibre centre
    np.testing.assert_allclose(hist.p_stream, ch.inlet_pressure + ch.pressure_gradient
                               * hist.x[:, 0], rtol=1e-12)


def test_extension_aligns_and_extremes_at_tips():
    """Stagnation streamline: fibres align with the stretching axis x, extremes at the tips."""
    flow = af.LinearFlow.stagnation(1.0, ((0.2, 1.0), (1.2, 1.0)), 20.0,
                                    bounds=((0.0, 100.0), (0.0, 10.0)))
    line = sl.streamlines(flow, 3)[-1]
    hist = jeffery2d.along_streamline(line, theta0=np.linspace(-1.4, 1.4, 7), viscosity=1.0)
    # θ' = −κ ε sin 2θ: tan θ = tan θ0 exp(−2κ ε t) (exact solution of the planar equation)
    expected = np.arctan(np.tan(hist.theta0)[:, None] * np.exp(-2 * KAPPA * hist.t[None, :]))
    np.testing.assert_allclose(hist.theta, expected, atol=1e-8)
    # aligned in extension: suction at the tips, the maximum on the flanks (local x1 = 0)
    assert hist.min_at_tip[:, -1].all()
    np.testing.assert_array_less(np.abs(hist.x_max[:, -1, 0]), 0.05 * 42e-6)
    # aligned fibre in ε along its axis: tip pressure from Jeffery's 2D formula (B.6)
    L_loc = np.diag([1.0, -1.0])
    tip = pressure.ellipse_pressure_extrema(L_loc, (42e-6, 7e-6)).p_tip
    # p_tip ∝ Γ11_loc = ε cos 2θ: relative deviation 1 − cos 2θ_end ≤ 2θ_end²
    assert tip == pytest.approx(-14.0, rel=1e-12)  # −2μ ε (a + b)/b, r_e = 6
    rel = 2 * np.max(hist.theta[:, -1] ** 2) + 1e-12
    np.testing.assert_allclose(hist.p_tip[:, -1] - hist.p_stream[-1], tip, rtol=rel)


def test_pressure_bounds_and_void_risk():
    """Bounds over angles, and the risk fraction for critical pressures inside the range."""
    line = _shear_line(periods=0.5)
    hist = jeffery2d.along_streamline(line, viscosity=1.0)
    ext = pb.extremes(hist, line)
    # simple shear: Jeffery min/max are ∓ the same magnitude, p_min = −7 μγ̇ for r_e = 6
    # (μ (a+b)²/(ab) · (1/2)·... at the stretching orientation θ = π/4; see pressure (B.6))
    L_loc = kinematics.local_gradient(np.array([[0.0, 1.0], [0.0, 0.0]]),
                                      orbits.planar_rotation(math.pi / 4))
    p_star = float(pressure.ellipse_pressure_extrema(L_loc, (6.0, 1.0)).p_min)
    assert min(e["dp_min"] for e in ext) == pytest.approx(p_star, rel=1e-6)
    assert all(e["tip_min"] for e in ext)
    stats = pb.aggregate([e["dp_min"] for e in ext])
    assert stats["min"] <= stats["median"] <= stats["max"]
    assert pb.void_risk(hist, line, -1e9)["fraction"] == 0.0
    assert pb.void_risk(hist, line, 1e9)["fraction"] == 1.0
    # a critical pressure between the angles' minimum tip pressures splits the set
    tip_min = hist.p_tip.min(axis=1)
    pc = 0.5 * (np.min(tip_min) + np.max(tip_min))
    risk = pb.void_risk(hist, line, pc)
    assert risk["fraction"] == pytest.approx(np.mean(tip_min < pc))
    first = [f for f in risk["first"] if f is not None]
    assert all(f["zone"] == "capillary" for f in first)
    summary = pb.streamline_summary(hist, line, critical_pressure=pc)
    assert summary["p_fibre_min"] == pytest.approx(min(e["p_min"] for e in ext))
    assert summary["zone_at_min"] == "capillary"
