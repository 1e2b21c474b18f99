# SPDX-License-Identifier: MIT
"""Streamline seeding, integration, sampling and zones on analytic flows (spec 07 §2, V6, V7)."""

import math

import numpy as np
import pytest

from fenicsvoid.coupling import analytic_flows as af
from fenicsvoid.coupling import streamlines as sl

# tight tolerances for the exactness checks: DP5(4) local error ~ atol + rtol|y| per step
TIGHT = {"rtol": 1e-11, "atol": 1e-13}


@pytest.fixture(scope="module")
def channel():
    # spec 07 §9.5 preset L: W_in = 5.08 mm, U_in = 24 mm/s, μ = 817 Pa·s; length 20 mm
    return af.PoiseuilleChannel(5.08e-3, 0.024, 0.02, viscosity=817.0, inlet_pressure=3e5)


@pytest.fixture(scope="module")
def stagnation():
    # u = (εx, −εy): a downward inflow at y = 2 mm turned onto +x, exit at x = 5 mm
    return af.LinearFlow.stagnation(2.0, ((0.5e-3, 2e-3), (1.5e-3, 2e-3)), 5e-3,
                                    capillary_entrance_y=1e-3, nozzle_exit_y=0.5e-3,
                                    bounds=((0.0, 1.0), (0.0, 1.0)), print_speed=0.01)


def test_seeds_at_equal_flux_fractions(channel):
    seeds = sl.seed_inlet(channel, 22)
    Q = channel.flux_below(channel.width)
    assert seeds.flux == pytest.approx(Q, rel=1e-13)  # GL-8 is exact for the parabola
    # Γ1 runs from the left wall (y = W) to the right wall (y = 0): q(s) = Q − ψ(y)
    q = Q - channel.flux_below(seeds.points[:22, 1])
    np.testing.assert_allclose(q / Q, (np.arange(1, 23) - 0.5) / 22, atol=1e-14)
    assert seeds.labels[-1] == "psi_c" and seeds.ids[-1] == 0
    assert seeds.points[-1, 1] == pytest.approx(0.5 * channel.width, rel=1e-15)
    assert seeds.fractions[-1] == pytest.approx(0.5, abs=1e-14)
    # symmetric seeds mirror each other; ψ18 is the mirror of ψ4 for N = 22 (spec 07 §2.1)
    np.testing.assert_allclose(seeds.points[:22, 1] + seeds.points[21::-1, 1], channel.width,
                               rtol=1e-13)
    assert sl.feature_labels(22) == {"psi4": "psi4", "psi10": "psi_c", "psi18": "psi19"}


def test_poiseuille_straight_lines_and_residence_time(channel):
    """V6a: straight lines, time = L/u(s) to 1e-8 (spec 07 §7)."""
    lines = sl.streamlines(channel, 22, **TIGHT)
    for line in lines:
        y0 = line.x[0, 1]
        assert line.status == "exit"
        assert line.residence_time == pytest.approx(channel.length / channel.velocity(y0),
                                                    rel=1e-8)
        np.testing.assert_allclose(line.x[:, 1], y0, atol=1e-12 * channel.width)
        assert line.x[-1, 0] == pytest.approx(channel.length, rel=1e-14)
        # the sampled pressure is the channel pressure at the sample points; L trace-free
        np.testing.assert_allclose(line.p, channel.inlet_pressure
                                   + channel.pressure_gradient * line.x[:, 0], rtol=1e-12)
        np.testing.assert_allclose(np.trace(line.L, axis1=1, axis2=2), 0.0, atol=1e-15)
        # arc length = length (|u| constant: the trapezoidal rule is exact)
        assert line.s[-1] == pytest.approx(channel.length, rel=1e-8)
        # sampling step: Δt_out ≤ 0.02/max|L| (spec 07 §2.2) unless capped at 200 samples
        rate = abs(channel.shear_rate(y0))
        assert line.dt_out <= max(0.02 / max(rate, 1e-300), line.residence_time / 200) * (1 + 1e-12)


def test_poiseuille_flux_between_adjacent_seeds_conserved(channel):
    """V6c: the flux between adjacent streamlines at the exit section equals Q/N."""
    lines = sl.streamlines(channel, 10, centreline=False, **TIGHT)
    Q = channel.flux_below(channel.width)
    y_end = np.array([ln.x[-1, 1] for ln in lines])
    # flux between the exit points of streamlines i and i+1 across x = exit_x (seeds run from
    # y = W down, so the segment normal of flux_across points upstream: sign −1)
    between = [sl.flux_across(channel, (channel.length, y_end[i]),
                              (channel.length, y_end[i + 1])) for i in range(9)]
    np.testing.assert_allclose(between, -Q / 10, rtol=1e-12)


def test_solid_rotation_closed_circles():
    """V6a: rigid rotation: closed circles of period 2π/ω to 1e-8 (spec 07 §7)."""
    omega = 3.0
    flow = af.SolidRotation(omega, 1.0)
    seeds = sl.seed_inlet(flow, 5, centreline=False)
    period = 2 * math.pi / omega
    trajs = sl.trace(flow, seeds.points, t_max=period, **TIGHT)
    for x0, tr in zip(seeds.points, trajs, strict=True):
        r0 = np.linalg.norm(x0)
        assert tr.status == "t_max" and tr.t_end == pytest.approx(period, rel=1e-15)
        assert np.linalg.norm(tr.x_end - x0) <= 1e-8 * r0
        t = np.linspace(0, period, 101)
        np.testing.assert_allclose(np.linalg.norm(tr(t), axis=1), r0, rtol=1e-9)
        # exact position at a quarter period, from the dense output
        exact = r0 * np.array([math.cos(omega * period / 4), math.sin(omega * period / 4)])
        np.testing.assert_allclose(tr(period / 4)[0], exact, atol=1e-9 * r0)


def test_stagnation_stream_function_exit_time_and_zones(stagnation):
    """V6b: ψ = εxy constant along the path; exact exit and zone-crossing times."""
    eps = 2.0
    lines = sl.streamlines(stagnation, 6, **TIGHT)
    for line in lines:
        x0, y0 = line.x[0]
        psi = eps * line.x[:, 0] * line.x[:, 1]
        assert np.ptp(psi) <= 1e-8 * eps * x0 * y0
        assert line.residence_time == pytest.approx(math.log(5e-3 / x0) / eps, rel=1e-9)
        z1 = line.zones["zone1"]
        assert z1["t"] == pytest.approx(math.log(y0 / 1e-3) / eps, rel=1e-9)
        t2 = math.log(y0 / 0.5e-3) / eps
        if t2 < line.residence_time:
            assert line.zones["zone2"]["t"] == pytest.approx(t2, rel=1e-9)
        else:
            assert line.zones["zone2"] is None
        assert line.zones["zone3"] is None  # u_x grows without bound: never the print speed
        # flow type: pure extension (ξ = 1), γ̇ = sqrt(2D:D) = 2ε
        np.testing.assert_allclose(line.xi, 1.0, atol=1e-15)
        np.testing.assert_allclose(line.gamma_dot, 2 * eps, rtol=1e-14)


def test_stagnation_flux_between_streamlines_at_exit(stagnation):
    """V6c: flux between adjacent seeds across the exit section x = exit_x equals Q/N."""
    N = 6
    lines = sl.streamlines(stagnation, N, centreline=False, **TIGHT)
    seeds = sl.seed_inlet(stagnation, N, centreline=False)
    y = [ln.x[-1, 1] for ln in lines]
    between = [sl.flux_across(stagnation, (5e-3, y[i + 1]), (5e-3, y[i])) for i in range(N - 1)]
    np.testing.assert_allclose(np.abs(between), seeds.flux / N, rtol=1e-8)


def test_half_tolerance_rerun_agrees(stagnation):
    """V6d: RK45 and a rerun at half the tolerances agree within the tolerance."""
    a = sl.streamlines(stagnation, 3, rtol=1e-8, atol=1e-12)
    b = sl.streamlines(stagnation, 3, rtol=5e-9, atol=5e-13)
    for la, lb in zip(a, b, strict=True):
        assert la.residence_time == pytest.approx(lb.residence_time, rel=1e-7)


def test_flow_type_shear_and_rotation():
    """ξ = 0 in simple shear, −1 in rigid rotation (B.16, spec 07 §5 item 12)."""
    shear = af.LinearFlow.simple_shear(1.0, ((0.0, 1.0), (0.0, 0.2)), 3.0)
    line = sl.streamlines(shear, 1, centreline=False)[0]
    np.testing.assert_allclose(line.xi, 0.0, atol=1e-15)
    np.testing.assert_allclose(line.gamma_dot, 1.0, rtol=1e-15)
    rot = af.SolidRotation(1.0, 1.0)
    seeds = sl.seed_inlet(rot, 1, centreline=False)
    lr = sl.sample(rot, seeds, sl.trace(rot, seeds.points, t_max=1.0))[0]
    np.testing.assert_allclose(lr.xi, -1.0, atol=1e-15)


def test_errors():
    shear = af.LinearFlow.simple_shear(1.0, ((0.0, 1.0), (0.0, 0.2)), 3.0)
    with pytest.raises(ValueError, match="n: expected a positive"):
        sl.seed_inlet(shear, 0)
    still = af.LinearFlow(np.zeros((2, 2)), ((0.0, 1.0), (0.0, 0.0)), 1.0)
    with pytest.raises(ValueError, match="net flux"):
        sl.seed_inlet(still, 3)
    with pytest.raises(ValueError, match="trace-free"):
        af.LinearFlow(np.eye(2), ((0.0, 1.0), (0.0, 0.0)), 1.0)
    # a shear flow cut off at x = 1 before the exit x = 3: the streamlines leave the domain
    cut = af.LinearFlow.simple_shear(1.0, ((0.0, 1.0), (0.0, 0.2)), 3.0,
                                     bounds=((0.0, 1.0), (0.0, 2.0)))
    with pytest.raises(RuntimeError, match="did not reach the exit"):
        sl.streamlines(cut, 2)


def test_exit_on_the_domain_boundary():
    """A flow undefined beyond Γ5 (as an FE flow): the path still ends on x = exit_x."""
    # simple shear u_x = γ̇ y defined for x ≤ 3 only; exit at x = 3 (the domain's edge)
    flow = af.LinearFlow.simple_shear(2.0, ((0.0, 1.0), (0.0, 0.2)), 3.0,
                                      bounds=((0.0, 3.0), (0.0, 2.0)))
    atol = 1e-9
    for line in sl.streamlines(flow, 3, atol=atol):
        y0 = line.x[0, 1]
        assert line.status == "exit"
        assert line.x[-1, 0] == 3.0
        # the closing Euler step covers at most atol: time error ≤ atol/u
        assert abs(line.residence_time - 3.0 / (2.0 * y0)) <= 2 * atol / (2.0 * y0)
