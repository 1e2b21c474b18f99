# SPDX-License-Identifier: MIT
"""Planar orbits from the rate at N angles (fenicsvoid.fibre.planar) against exact orbits.

With Jeffery's rate as the "FEA" the planar method must give Jeffery's half period (5.80),
stall angle (5.82) and the times of the closed-form orbit, in 2D (φ) and 3D (rotations Z,
the local angular velocity of (5.13)); a rate with more harmonics than Jeffery's is refined
until its interpolant meets the tolerance, and the RK4 integrator of fenicsvoid.fibre.motion
agrees with it. No FEA here (the scene's planar runs are in test_fibre_planar_scene).
"""

import math

import numpy as np
import pytest

from fenicsvoid import kinematics
from fenicsvoid.fibre import motion, planar
from fenicsvoid.jeffery import orbits

pytestmark = pytest.mark.skip_in_parallel

R_E = 6.0
KAPPA = (R_E ** 2 - 1) / (R_E ** 2 + 1)


def _gradient(D=0.0, gamma=1.0):
    """Shear v3 = γ̇ X2 plus the extension with (ε̇2 − ε̇3)/γ̇ = D (spec 05 §2.3)."""
    L = np.zeros((3, 3))
    L[2, 1], L[1, 1], L[2, 2] = gamma, 0.5 * D * gamma, -0.5 * D * gamma
    return L


def _jeffery_3d(L, calls=None):
    axes = orbits.spheroid_semi_axes(R_E)

    def rate(Z):
        if calls is not None:
            calls.append(Z)
        return orbits.angular_velocity(L, Z, axes), {"n": len(calls or [])}
    return rate


def _jeffery_2d(D=0.0):
    def rate(phi):
        return 0.5 * (1 + KAPPA * (math.cos(2 * phi) - D * math.sin(2 * phi))), {}
    return rate


def test_a_trigonometric_polynomial_is_interpolated_exactly():
    f = lambda x: 0.3 + np.cos(2 * x) - 0.2 * np.sin(4 * x) + 0.05 * np.cos(6 * x)  # noqa
    for n, step in ((8, math.pi / 8), (8, -math.pi / 8), (16, math.pi / 16)):
        nodes = 0.4 + step * np.arange(n)
        s = planar.RateSeries(0.4, step, f(nodes))
        x = np.linspace(-2, 5, 301)
        np.testing.assert_allclose(s(x), f(x), atol=1e-13)
    # N = 4 holds the harmonics 0 and 2φ of Jeffery's rate but not 4φ: the estimate says so
    s = planar.RateSeries(0.0, math.pi / 8, f(math.pi / 8 * np.arange(8)))
    assert s.relative_error() > 1e-3


@pytest.mark.parametrize("D", [0.0, -0.1, 0.25])
def test_2d_tumbling_half_period_is_jefferys(D):
    orb, info = planar.planar_orbit(_jeffery_2d(D), 0.0, stall_tolerance=1e-4, nodes=4)
    # Jeffery's rate has the harmonics 0 and 2φ: N = 4 holds it, and the check against N/2
    # confirms it at N = 4 for cos 2φ alone, at N = 8 with the sin 2φ of an extension
    assert info.nodes == (4 if D == 0 else 8)
    assert info.rate_error < 1e-12 and info.converged
    assert orb.half_period == pytest.approx(orbits.half_period(R_E, 1.0, D), rel=1e-10)
    assert orb.period == pytest.approx(2 * orb.half_period)
    assert orb.stall_time is None and len(orb.t) == info.nodes
    # the node times are those of the closed-form orbit
    angles, _ = orbits.closed_form_angles(orb.t, _gradient(D), R_E,
                                          (0.0, -0.5 * math.pi, 0.0))
    np.testing.assert_allclose(orb.phi, angles[:, 0], atol=1e-8)


@pytest.mark.parametrize("D, phi0", [(-3.0, 0.0), (-1.0, 0.3), (-3.0, 2.0)])
def test_3d_stall_angle_and_time(D, phi0):
    """SUA (D = −3) and PST (D = −1) at γ̇/ε̇ = 1 stall (spec 05 §2.3)."""
    L = _gradient(D)
    calls = []
    Z0 = kinematics.rotation_matrix(phi0, -0.5 * math.pi, 0.0)
    orb, info = planar.planar_orbit(_jeffery_3d(L, calls), Z0, stall_tolerance=1e-4, nodes=4,
                                 phi0=phi0)
    assert info.off_plane < 1e-12 and info.nodes == 8 and len(calls) == 8
    assert orb.half_period is None
    exact = orbits.stall_angle(R_E, D, phi0)
    assert abs(orb.stall_angle - exact) < 1e-3  # |φ̇| = 1e-4 is reached ~1e-4 rad before it
    # RK4 with a fine step gives the same stall time (its own detection)
    rk = motion.integrate(_jeffery_3d(L), Z0, dt=0.01, t_end=40.0, stall_tolerance=1e-4,
                          stop_at_stall=True, phi0=phi0)
    assert orb.stall_time == pytest.approx(rk.stall_time, rel=1e-4)
    assert orb.stall_angle == pytest.approx(rk.stall_angle, abs=1e-5)
    assert np.all(np.diff(orb.t) > 0) and np.all(np.abs(orb.phi - phi0) < abs(exact - phi0))


def test_stall_time_of_the_tables_at_n_equal_1():
    """The |φ̇| < 1e-4 s⁻¹ criterion gives 4.012 s (SUA) and 10.129 s (PST) [CMP, spec §2.3]."""
    for D, expected in ((-3.0, 4.012), (-1.0, 10.129)):
        Z0 = kinematics.rotation_matrix(0.0, -0.5 * math.pi, 0.0)
        orb, _ = planar.planar_orbit(_jeffery_3d(_gradient(D)), Z0, stall_tolerance=1e-4, nodes=4,
                                  phi0=0.0)
        assert orb.stall_time == pytest.approx(expected, abs=1e-3)


def test_a_rate_with_higher_harmonics_is_refined_until_it_converges():
    """A sharper, shear-thinning-like rate: N doubles until the estimate meets the tolerance,
    and the half period converges to the quadrature of the exact rate."""
    calls = []

    def rate(phi):
        calls.append(phi)
        return 0.02 + 0.5 * (1 + math.cos(2 * phi)) ** 3, {}

    orb, info = planar.planar_orbit(rate, 0.0, stall_tolerance=1e-6, nodes=4, tolerance=1e-6,
                                 max_nodes=256)
    from scipy.integrate import quad
    exact = quad(lambda x: 1 / (0.02 + 0.5 * (1 + math.cos(2 * x)) ** 3), 0, math.pi,
                 limit=500, epsrel=1e-13)[0]
    assert info.converged and info.rate_error <= 1e-6 and info.nodes > 4
    assert len(calls) == info.nodes  # every node once, the refinements reuse the old ones
    assert orb.half_period == pytest.approx(exact, rel=1e-5)
    # a node limit below convergence is reported, not hidden
    _, capped = planar.planar_orbit(rate, 0.0, stall_tolerance=1e-6, nodes=4, tolerance=1e-6,
                                 max_nodes=8)
    assert not capped.converged and capped.nodes == 8 and capped.rate_error > 1e-6


def test_non_planar_orbits_are_named():
    Z0 = kinematics.rotation_matrix(0.0, -0.5 * math.pi, 0.0)
    assert planar.planar_reason(_gradient(-3.0), Z0) is None
    L = _gradient()
    L[0, 2] = 0.3
    assert "couples X1" in planar.planar_reason(L, Z0)
    tilted = kinematics.rotation_matrix(0.0, -0.4 * math.pi, 0.0)
    assert "out of the (X2, X3) plane" in planar.planar_reason(_gradient(), tilted)
    with pytest.raises(ValueError, match="even N"):
        planar.planar_orbit(_jeffery_2d(), 0.0, stall_tolerance=1e-4, nodes=5)
