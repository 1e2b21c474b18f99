# SPDX-License-Identifier: MIT
"""Jeffery kinematics (spec 05 §2, §6, §8 J1–J2): closed forms vs RK4 vs DOP853, periods, stall."""

import dataclasses

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.spatial.transform import Rotation

from fenicsvoid import kinematics
from fenicsvoid.jeffery import orbits

EPS = np.finfo(float).eps
PRINTED_4 = 0.5e-4  # half a unit in the 4th decimal: the spec's printed values
J1_TOL = 1e-8  # spec 05 §8 J1: closed form vs integrators
R_E = 6.0
DEFAULT_START = (0.0, -np.pi / 2, 0.0)  # "along X2" (L2810)
TRAJECTORY_START = (np.pi / 3, 11 * np.pi / 24, 0.0)  # Fig. 5.8c,d


def flow(flow_type, ratio=1.0):
    return kinematics.velocity_gradient(flow_type, 1.0, ratio)


def wrap(x):
    """Angle difference modulo 2π, in (−π, π]."""
    return np.angle(np.exp(1j * np.asarray(x)))


# ---------------------------------------------------------------------------- shape


def test_shape_factor():
    assert orbits.shape_factor(6.0) == pytest.approx(35 / 37, rel=1e-15)  # 0.945946 (L2830)
    assert orbits.shape_factor(6.0) == pytest.approx(0.9459, abs=PRINTED_4)
    assert orbits.shape_factor(1.0) == 0.0
    assert orbits.shape_factor(0.5) == pytest.approx(-0.6, rel=1e-15)  # oblate: κ < 0
    np.testing.assert_allclose(orbits.shape_factor([2.0, 0.5]), [0.6, -0.6], rtol=1e-15)
    for bad in (0.0, -2.0, np.nan, np.inf):
        with pytest.raises(ValueError, match="aspect_ratio"):
            orbits.shape_factor(bad)


def test_shape_coefficients_cyclic():
    """(5.14) with (i, j, k) cyclic; a spheroid (r, 1, 1) has M = (0, −κ, κ)."""
    k = orbits.shape_factor(R_E)
    np.testing.assert_allclose(orbits.shape_coefficients(orbits.spheroid_semi_axes(R_E)),
                               [0.0, -k, k], atol=EPS)
    a = np.array([3.0, 2.0, 1.0])
    expected = [(4 - 1) / (4 + 1), (1 - 9) / (1 + 9), (9 - 4) / (9 + 4)]
    np.testing.assert_allclose(orbits.shape_coefficients(a), expected, rtol=1e-15)
    with pytest.raises(ValueError, match="semi_axes"):
        orbits.shape_coefficients([1.0, -1.0, 1.0])


# ---------------------------------------------------------------------------- rates


def test_vector_form_equals_angular_velocity():
    """ṗ = Ξp + κ(Γp − (p·Γp)p) equals ω × p with ω = Z Ψ̇ from (5.13), any L, any r."""
    rng = np.random.default_rng(0)
    Z = Rotation.random(20, random_state=1).as_matrix()
    L = rng.normal(size=(20, 3, 3))
    r = rng.uniform(0.2, 12.0, 20)
    omega = np.einsum("mij,mj->mi", Z, orbits.angular_velocity(L, Z, orbits.spheroid_semi_axes(r)))
    p = Z[:, :, 0]
    np.testing.assert_allclose(orbits.direction_rate(p, L, r), np.cross(omega, p), atol=1e-13)


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_triaxial_formula_with_the_symmetry_axis_on_each_local_axis(axis):
    """M_k cyclic: a spheroid described with its long axis on local x1, x2 or x3 moves the same.

    A non-cyclic (i < j) choice of M_k would flip the sign of one coefficient and fail here.
    """
    rng = np.random.default_rng(10 + axis)
    L = rng.normal(size=(3, 3))
    Z = Rotation.random(random_state=axis).as_matrix()
    for r in (4.0, 0.3):  # prolate and oblate
        semi = np.ones(3)
        semi[axis] = r
        p = Z[:, axis]
        omega = Z @ orbits.angular_velocity(L, Z, semi)
        np.testing.assert_allclose(np.cross(omega, p), orbits.direction_rate(p, L, r), atol=1e-13)


def test_triaxial_relabelling_invariance():
    """The same triaxial body with its axes relabelled (cyclically, or swapped with a sign)."""
    rng = np.random.default_rng(5)
    L = rng.normal(size=(3, 3))
    Z = Rotation.random(random_state=7).as_matrix()
    a = np.array([3.0, 1.5, 0.7])
    omega = Z @ orbits.angular_velocity(L, Z, a)
    cyclic = np.zeros((3, 3))
    for k, s in enumerate((1, 2, 0)):
        cyclic[s, k] = 1.0  # new local axis k = old axis s
    swap = np.array([[0.0, 1, 0], [1, 0, 0], [0, 0, -1]])
    for P, order in ((cyclic, [1, 2, 0]), (swap, [1, 0, 2])):
        assert np.linalg.det(P) == pytest.approx(1.0)
        Zp = Z @ P
        np.testing.assert_allclose(Zp @ orbits.angular_velocity(L, Zp, a[order]), omega,
                                   atol=1e-13)


def test_sphere_rotates_with_half_the_vorticity():
    rng = np.random.default_rng(2)
    L = rng.normal(size=(3, 3))
    Z = Rotation.random(5, random_state=3).as_matrix()
    omega = np.einsum("mij,mj->mi", Z, orbits.angular_velocity(L, Z, [1.0, 1.0, 1.0]))
    np.testing.assert_allclose(omega, np.broadcast_to(kinematics.half_vorticity_vector(L),
                                                      (5, 3)), atol=1e-14)
    # and φ̇ = γ̇/2 in simple shear (L2205), at any angle
    o = orbits.orbit(flow("SS"), 1.0, (0.3, 1.0, 0.0), 5.0, dt=0.05)
    np.testing.assert_allclose(o.angle_rates[:, 0], 0.5, atol=1e-14)
    np.testing.assert_allclose(o.angle_rates[:, 1], 0.0, atol=1e-14)


def test_fore_aft_symmetry():
    """p → −p gives ṗ → −ṗ; the body turned by π about local x3 (e1 → −e1) has the same ω."""
    rng = np.random.default_rng(3)
    L = rng.normal(size=(3, 3))
    Z = Rotation.random(random_state=4).as_matrix()
    p = Z[:, 0]
    np.testing.assert_allclose(orbits.direction_rate(-p, L, R_E), -orbits.direction_rate(p, L, R_E),
                               atol=1e-15)
    flip = kinematics.rotation_matrix(0.0, np.pi, 0.0)  # R3(π)
    semi = orbits.spheroid_semi_axes(R_E)
    np.testing.assert_allclose(Z @ flip @ orbits.angular_velocity(L, Z @ flip, semi),
                               Z @ orbits.angular_velocity(L, Z, semi), atol=1e-14)


@pytest.mark.parametrize("method", ["rk4", "ivp"])
def test_time_reversal(method):
    """Integrating with L and then with −L for the same time returns to the start."""
    L = kinematics.deviatoric(np.array([[0.1, 0.0, 0.2], [0.0, -0.3, 0.0], [0.0, 1.0, 0.2]]))
    Z0 = kinematics.rotation_matrix(*TRAJECTORY_START)
    semi = [R_E, 1.2, 0.9]  # triaxial: the reversal holds for any shape
    _, Z = orbits.integrate_rotation(L, Z0, 8.0, 800, semi_axes=semi, method=method)
    _, back = orbits.integrate_rotation(-L, Z[-1], 8.0, 800, semi_axes=semi, method=method)
    # RK4 at h = 0.01 s: O(h⁴) ~ 1e-10 per unit time; DOP853 at rtol 1e-12
    np.testing.assert_allclose(back[-1], Z0, atol=1e-8)
    np.testing.assert_allclose(np.swapaxes(Z, -1, -2) @ Z, np.broadcast_to(np.eye(3), Z.shape),
                               atol=1e-13)


def test_euler_rates_match_the_printed_rates_5_71():
    """Z_Θ⁻¹ Ψ̇ = (5.71) for the shear + extension family, out of plane."""
    rng = np.random.default_rng(4)
    k = orbits.shape_factor(R_E)
    for flow_type, ratio in (("SUA", 1.0), ("PST", 10.0), ("SBA", 1.0)):
        L = flow(flow_type, ratio)
        gamma, D, E1 = orbits.shear_extension_parameters(L)
        angles = np.stack([rng.uniform(-3, 3, 10), rng.uniform(0.2, 2.9, 10),
                           rng.uniform(-3, 3, 10)], axis=-1)
        Z = kinematics.rotation_matrix(*angles.T)
        rates = orbits.euler_rates(angles, orbits.angular_velocity(L, Z,
                                                                   orbits.spheroid_semi_axes(R_E)))
        phi, theta = angles[:, 0], angles[:, 1]
        c = np.cos(2 * phi) - D * np.sin(2 * phi)
        np.testing.assert_allclose(rates[:, 0], 0.5 * gamma * (1 + k * c), atol=1e-14)
        np.testing.assert_allclose(
            rates[:, 1],
            0.25 * k * (gamma * np.sin(2 * phi) + gamma * D * np.cos(2 * phi) - E1)
            * np.sin(2 * theta), atol=1e-14)
        np.testing.assert_allclose(rates[:, 2], -0.5 * k * gamma * c * np.cos(theta), atol=1e-14)
    with pytest.raises(ValueError, match="gimbal"):
        orbits.euler_rates([0.1, 0.0, 0.2], [0.1, 0.2, 0.3])


def test_planar_rate_equals_the_in_plane_3d_rate():
    """(B.15) Ψ̇3 = Ξ3 + κΓ12 with the in-plane deviator gives the 3D in-plane φ̇ (Fig. 5.9a)."""
    rng = np.random.default_rng(6)
    semi = orbits.spheroid_semi_axes(R_E)
    for flow_type, ratio in (("SS", 1), ("SUA", 1), ("PST", 10), ("SBA", 1), ("UA", 1)):
        L = flow(flow_type, ratio)
        phi = rng.uniform(-3, 3, 12)
        angles = np.stack([phi, np.full(12, np.pi / 2), np.zeros(12)], axis=-1)
        Z = kinematics.rotation_matrix(*angles.T)
        rate3d = orbits.euler_rates(angles, orbits.angular_velocity(L, Z, semi))[:, 0]
        rate2d = orbits.planar_angular_velocity(kinematics.in_plane_gradient(L), phi, R_E)
        np.testing.assert_allclose(rate2d, rate3d, atol=1e-14)


# ---------------------------------------------------------------------------- J1: periods


def test_simple_shear_period_38_7463():
    """(5.68) τ1 = 4π/(γ̇√(1−κ²)) = (2π/γ̇)(r + 1/r): 38.7463 s, half period 19.3732 s at r_e = 6."""
    assert abs(orbits.tumbling_period(R_E) - 38.7463) <= PRINTED_4
    assert abs(orbits.half_period(R_E) - 19.3732) <= PRINTED_4
    k = orbits.shape_factor(R_E)
    assert orbits.tumbling_period(R_E, 2.0) == pytest.approx(4 * np.pi / (2 * np.sqrt(1 - k * k)),
                                                             rel=1e-14)


@pytest.mark.parametrize("r", [1.0001, 2.0, 6.0, 10.0])
def test_period_closed_form_and_measured(r):
    expected = 2 * np.pi * (r + 1 / r)
    assert orbits.tumbling_period(r) == pytest.approx(expected, rel=1e-14)
    o = orbits.orbit(flow("SS"), r, (0.3, 1.0, 0.2), 1.0)
    assert o.regime == "tumbling" and o.period == pytest.approx(expected, rel=1e-14)
    # event location on the DOP853 solution (rtol 1e-12)
    measured = orbits.measured_period(flow("SS"), r, (0.3, 1.0, 0.2))
    assert measured == pytest.approx(expected, rel=J1_TOL)


@pytest.mark.parametrize("r", [1.0001, 2.0, 6.0, 10.0])
def test_closed_form_against_rk4_and_dop853(r):
    """J1: closed-form φ(t), θ(t), ψ(t) vs RK4 on Z (default dt = 0.01 s) and DOP853 on Z and p.

    Measured (max over one period): RK4 ≤ 5e-10 rad, DOP853 ≤ 2e-10 rad; the spec asks 1e-8.
    """
    L = flow("SS")
    start = (0.3, 1.0, 0.2)
    T = orbits.tumbling_period(r)
    closed = orbits.orbit(L, r, start, T, method="closed")
    assert closed.t[1] == pytest.approx(0.01, rel=1e-3)  # the default step at γ̇ = 1
    for method in ("rk4", "ivp"):
        num = orbits.orbit(L, r, start, T, method=method)
        assert num.method == method
        np.testing.assert_allclose(num.angles, closed.angles, rtol=0, atol=J1_TOL)
        np.testing.assert_allclose(num.angle_rates, closed.angle_rates, rtol=0, atol=J1_TOL)
        np.testing.assert_allclose(num.Z, closed.Z, rtol=0, atol=J1_TOL)
    sol = orbits.integrate_direction(L, r, closed.p[0], closed.t)
    np.testing.assert_allclose(sol.y.T, closed.p, rtol=0, atol=J1_TOL)
    # after one period p returns and φ has advanced 2π (θ, ψ periodic in simple shear)
    np.testing.assert_allclose(closed.p[-1], closed.p[0], atol=1e-12)
    assert closed.angles[-1, 0] - closed.angles[0, 0] == pytest.approx(2 * np.pi, abs=1e-12)


def test_closed_form_is_jeffery_5_65_to_5_66():
    """The printed simple-shear solution for φ0 = 0, with ς = tan θ0 (L2180–2190)."""
    k = orbits.shape_factor(R_E)
    t = np.linspace(0.0, 80.0, 801)
    theta0 = 0.8
    angles, _ = orbits.closed_form_angles(t, flow("SS"), R_E, (0.0, theta0, 0.0))
    tan_phi = np.sqrt((1 + k) / (1 - k)) * np.tan(0.5 * np.sqrt(1 - k * k) * t)
    np.testing.assert_allclose(wrap(2 * (np.arctan(tan_phi) - angles[:, 0])) / 2, 0.0,
                               atol=1e-12)
    tan_theta = np.tan(theta0) * np.sqrt(1 + k) / np.sqrt(k * np.cos(2 * angles[:, 0]) + 1)
    np.testing.assert_allclose(np.arctan(tan_theta), angles[:, 1], atol=1e-12)


@pytest.mark.parametrize(("flow_type", "ratio"), [("SS", 1), ("PST", 10), ("SUA", 10)])
@pytest.mark.parametrize("phi0", [0.0, 0.7])
def test_closed_form_is_5_73_5_75_5_76(flow_type, ratio, phi0):
    """The printed combined-flow solution (5.73), its φ0 = 0 form (5.75), and θ(t) (5.76)."""
    k = orbits.shape_factor(R_E)
    L = flow(flow_type, ratio)
    gamma, D, E1 = orbits.shear_extension_parameters(L)
    kk = np.sqrt(1 / k**2 - D**2 - 1)  # (5.74)
    t = np.linspace(0.0, 80.0, 801)
    theta0 = 1.0
    angles, _ = orbits.closed_form_angles(t, L, R_E, (phi0, theta0, 0.0))
    tan_phi = (kk * k / (k - 1)) * np.tan(
        np.arctan((D + (k - 1) / k * np.tan(phi0)) / kk) - 0.5 * kk * k * gamma * t
    ) - k / (k - 1) * D
    np.testing.assert_allclose(wrap(2 * (np.arctan(tan_phi) - angles[:, 0])) / 2, 0.0,
                               atol=1e-12)
    if phi0 == 0.0:
        tan_phi = -k / (k - 1) * (kk**2 + D**2) / (kk / np.tan(0.5 * kk * k * gamma * t[1:]) + D)
        np.testing.assert_allclose(wrap(2 * (np.arctan(tan_phi) - angles[1:, 0])) / 2, 0.0,
                                   atol=1e-12)

    def g(phi):
        return 1 / k + np.cos(2 * phi) - D * np.sin(2 * phi)

    tan_theta = np.sqrt(g(phi0) / g(angles[:, 0])) * np.tan(theta0) * np.exp(-k / 2 * E1 * t)
    np.testing.assert_allclose(np.arctan(tan_theta), angles[:, 1], atol=1e-12)


def test_orbit_constant_is_conserved_in_simple_shear():
    """ς² = (p2² + p3²/r_e²)/p1² (spec 05 §2.2, our axes) along RK4 orbits."""
    for theta0 in (0.3, 1.0, 1.4):
        o = orbits.orbit(flow("SS"), R_E, (0.2, theta0, 0.0), orbits.tumbling_period(R_E),
                         method="rk4")
        s = orbits.orbit_constant(o.p, R_E)
        np.testing.assert_allclose(s, s[0], rtol=J1_TOL)
        # (5.66) with φ0 = 0 would give ς = tan θ0; here φ0 = 0.2
        assert s[0] == pytest.approx(
            np.tan(theta0) * np.sqrt(np.cos(0.2) ** 2 + np.sin(0.2) ** 2 / R_E**2), rel=1e-14)
    assert orbits.orbit_constant([0.0, 1.0, 0.0], R_E) == np.inf  # in-plane


def test_simple_shear_rate_limits():
    """|θ̇| ≤ γ̇/4 and |ψ̇| ≤ γ̇/2 in simple shear (L2197–2205), approached for slender rods."""
    L = flow("SS")
    peak_nutation, peak_spin = 0.0, 0.0
    for r in (2.0, 6.0, 45.0):
        for theta0 in (0.05, np.arctan(1 / np.sqrt(2)), 1.0, 1.5):
            o = orbits.orbit(L, r, (0.0, theta0, 0.0), orbits.tumbling_period(r), n_steps=4000)
            assert np.all(np.abs(o.angle_rates[:, 1]) <= 0.25)
            assert np.all(np.abs(o.angle_rates[:, 2]) <= 0.5)
            assert np.all(o.angle_rates[:, 0] >= 0.0) and np.all(o.angle_rates[:, 0] <= 1.0)
            peak_nutation = max(peak_nutation, np.abs(o.angle_rates[:, 1]).max())
            peak_spin = max(peak_spin, np.abs(o.angle_rates[:, 2]).max())
    # r_e = 45 (κ = 0.999): ς = 1/√2 gives 0.2497, ς → 0 gives 0.4989
    assert peak_nutation > 0.249 and peak_spin > 0.498


# ---------------------------------------------------------------------------- §6 periods


@pytest.mark.parametrize(
    ("flow_type", "ratio", "expected"),
    [("SBA", 1.0, 19.3732), ("SBA", 10.0, 19.3732), ("PST", 10.0, 20.2538),
     ("SUA", 10.0, 40.0170)],
)
def test_combined_flow_half_periods_section_6(flow_type, ratio, expected):
    """§6 "Jeffery CMP" numbers are half periods τ^0.5 = 2π/(kκγ̇) (φ advancing π), not (5.80).

    Full periods (5.80) are twice these: 38.7463, 40.5076, 80.0340 s.
    """
    L = flow(flow_type, ratio)
    gamma, D, _ = orbits.shear_extension_parameters(L)
    assert abs(orbits.half_period(R_E, gamma, D) - expected) <= PRINTED_4
    o = orbits.orbit(L, R_E, DEFAULT_START, 1.0)
    assert o.regime == "tumbling"
    assert abs(o.half_period - expected) <= PRINTED_4
    assert o.period == pytest.approx(2 * o.half_period, rel=1e-15)
    # in-plane start: the measured time for φ to advance 2π (DOP853 events) is (5.80)
    assert orbits.measured_period(L, R_E, DEFAULT_START) == pytest.approx(o.period, rel=1e-9)
    # the limit-cycle period from the eigenvalues of Ξ + κΓ is the same
    assert orbits.classify(L, R_E).period == pytest.approx(o.period, rel=1e-12)


def test_half_period_is_the_time_for_phi_to_advance_pi():
    L = flow("PST", 10.0)
    o = orbits.orbit(L, R_E, DEFAULT_START, 20.2538 + 0.1, dt=0.01, method="closed")
    i = np.searchsorted(o.angles[:, 0], np.pi)
    t_pi = np.interp(np.pi, o.angles[i - 1:i + 1, 0], o.t[i - 1:i + 1])
    assert t_pi == pytest.approx(o.half_period, abs=1e-4)  # linear interpolation, Δt = 0.01


# ---------------------------------------------------------------------------- J2: stall


def test_stall_thresholds_8_75_and_2_9167():
    """(5.81) with |D|: SUA tumbles iff γ̇/ε̇ > 3κ/√(1−κ²), PST iff > κ/√(1−κ²) (L2830)."""
    assert orbits.critical_shear_to_extension("SUA", R_E) == pytest.approx(8.75, rel=1e-14)
    assert orbits.critical_shear_to_extension("PST", R_E) == pytest.approx(35 / 12, rel=1e-14)
    assert abs(orbits.critical_shear_to_extension("PST", R_E) - 2.9167) <= PRINTED_4
    for never in ("SS", "SBA", "STA"):
        assert orbits.critical_shear_to_extension(never, R_E) == 0.0
    with pytest.raises(ValueError, match="flow_type"):
        orbits.critical_shear_to_extension("UA", R_E)
    assert orbits.critical_D(R_E) == pytest.approx(12 / 35, rel=1e-14)
    for flow_type, critical in (("SUA", 8.75), ("PST", 35 / 12)):
        for ratio, stalled in ((critical * (1 - 1e-3), True), (critical * (1 + 1e-3), False)):
            L = flow(flow_type, ratio)
            D = orbits.shear_extension_parameters(L).D
            assert bool(orbits.stalls(R_E, D)) is stalled
            assert orbits.classify(L, R_E).kind == ("stall" if stalled else "tumbling")
    assert orbits.stalls(R_E, +0.5) and orbits.stalls(R_E, -0.5)  # |D|, not D


@pytest.mark.parametrize(("flow_type", "D", "expected"), [("SUA", -3.0, 1.5804),
                                                          ("PST", -1.0, 1.6003)])
def test_stall_angles(flow_type, D, expected):
    """cos(2φ_s + atan D) = −1/(κ√(1+D²)) = the eigenvector of Ξ+κΓ = Newton on (φ, θ)."""
    L = flow(flow_type)
    assert orbits.shear_extension_parameters(L).D == pytest.approx(D)
    phi_s = orbits.stall_angle(R_E, D)
    assert abs(phi_s - expected) <= PRINTED_4
    k = orbits.shape_factor(R_E)
    assert np.cos(2 * phi_s + np.arctan(D)) == pytest.approx(-1 / (k * np.sqrt(1 + D * D)),
                                                             rel=1e-13)
    regime = orbits.classify(L, R_E)
    assert regime.kind == "stall"
    phi_e, theta_e = kinematics.angles_from_direction(regime.stable_direction)
    assert phi_e == pytest.approx(phi_s, abs=1e-12) and theta_e == pytest.approx(np.pi / 2)
    phi_n, theta_n = orbits.stall_orientation_newton(L, R_E, (phi_s + 0.1, theta_e - 0.2))
    assert phi_n == pytest.approx(phi_s, abs=1e-10) and theta_n == pytest.approx(np.pi / 2,
                                                                                 abs=1e-10)
    o = orbits.orbit(L, R_E, DEFAULT_START, 20.0, dt=0.05)
    assert o.regime == "stall" and o.period is None
    assert o.stall_angle == pytest.approx(phi_s, abs=1e-14)
    # the angle reached by the trajectory is that root
    assert o.angles[-1, 0] == pytest.approx(phi_s, abs=1e-6)


def test_stall_eigenvector_sua():
    """SUA, γ̇/ε̇ = 1: λ = 1.8826, p = (0, −0.00955, 0.99995) (spec 05 §2.3)."""
    regime = orbits.classify(flow("SUA"), R_E)
    assert abs(regime.eigenvalues[0].real - 1.8826) <= PRINTED_4
    assert regime.eigenvalues[0].imag == 0.0
    np.testing.assert_allclose(regime.stable_direction, [0.0, -0.00955, 0.99995], atol=0.5e-5)
    M = orbits.jeffery_matrix(flow("SUA"), R_E)
    np.testing.assert_allclose(M @ regime.stable_direction,
                               regime.eigenvalues[0].real * regime.stable_direction, atol=1e-14)


def test_stall_angle_other_directions():
    """The first root ahead of φ0 in the direction of motion; time reversal picks the other root."""
    phi_s = orbits.stall_angle(R_E, -3.0)
    assert orbits.stall_angle(R_E, -3.0, phi0=phi_s + 0.3) == pytest.approx(phi_s)  # backwards
    assert orbits.stall_angle(R_E, -3.0, phi0=phi_s + np.pi - 0.1) == pytest.approx(phi_s + np.pi)
    reverse = orbits.stall_angle(R_E, -3.0, shear_rate=-1.0)  # L → −L: the unstable root of L
    k = orbits.shape_factor(R_E)
    assert np.cos(2 * reverse + np.arctan(-3.0)) == pytest.approx(-1 / (k * np.sqrt(10)),
                                                                  rel=1e-13)
    assert wrap(2 * (reverse - phi_s)) != pytest.approx(0.0, abs=1e-3)
    with pytest.raises(ValueError, match="D"):
        orbits.stall_angle(R_E, -0.1)


@pytest.mark.parametrize(("flow_type", "expected"), [("SUA", 4.012), ("PST", 10.129)])
def test_stall_times(flow_type, expected):
    """t_s: first |φ̇| < 1e-4 1/s from the default start (spec 05 §2.3): 4.012 / 10.129 s."""
    L = flow(flow_type)
    t_s = orbits.stall_time(L, R_E, DEFAULT_START)
    assert abs(t_s - expected) <= 1e-3
    o = orbits.orbit(L, R_E, DEFAULT_START)  # t_end = None: run to the stall
    assert o.stall_time == pytest.approx(t_s, rel=1e-12)
    assert o.stall_tolerance == orbits.DEFAULT_STALL_TOLERANCE == 1e-4
    assert o.t[-1] == pytest.approx(t_s, rel=1e-12)
    assert abs(o.angle_rates[-1, 0]) == pytest.approx(1e-4, rel=1e-3)
    # cross-check: the closed form's |φ̇(t)| = 1e-4, by a root finder

    def slow(t):
        _, rates = orbits.closed_form_angles([t], L, R_E, DEFAULT_START)
        return abs(rates[0, 0]) - 1e-4

    assert brentq(slow, 0.5 * t_s, 1.5 * t_s, xtol=1e-13) == pytest.approx(t_s, abs=1e-7)
    # the tolerance is configurable: a tighter criterion stalls later
    assert orbits.stall_time(L, R_E, DEFAULT_START, tolerance=1e-6) > t_s


def test_onset_angle_1_7359():
    """(5.83) mirrored: φ_onset = π − atan r_e for D < 0 (1.7359), atan r_e for D > 0."""
    assert abs(orbits.onset_angle(R_E) - 1.7359) <= PRINTED_4
    assert orbits.onset_angle(R_E) == pytest.approx(np.pi - np.arctan(R_E), rel=1e-15)
    assert orbits.onset_angle(R_E, +1.0) == pytest.approx(np.arctan(R_E), rel=1e-15)
    # the limit of the stall angle as |D| → |D|_c from above (√ approach: offset 1e-8 → ~1e-4)
    Dc = orbits.critical_D(R_E)
    assert orbits.stall_angle(R_E, -Dc * (1 + 1e-8)) == pytest.approx(orbits.onset_angle(R_E),
                                                                     abs=1e-3)
    assert orbits.orbit(flow("SUA"), R_E, t_end=1.0).onset_angle == pytest.approx(1.7359, abs=1e-4)
    with pytest.raises(ValueError, match="aspect_ratio"):
        orbits.onset_angle(1.0)


@pytest.mark.parametrize(
    ("flow_type", "expected"),
    [("SUA", (0.0, -0.00955, 0.99995)), ("PST", (1e-5, -0.02515, 0.99968)),
     ("SBA", (0.0, 0.08622, 0.99628))],
)
@pytest.mark.parametrize("method", ["closed", "rk4", "ivp"])
def test_trajectory_check_section_6(flow_type, expected, method):
    """§6: from φ0 = π/3, θ0 = 11π/24 (γ̇/ε̇ = 1, r_e = 6), p(t = 5) to the printed digits."""
    o = orbits.orbit(flow(flow_type), R_E, TRAJECTORY_START, 5.0, method=method)
    np.testing.assert_allclose(o.p[-1], expected, atol=0.5e-5)


# ---------------------------------------------------------------------------- any L


def _rotated(L, seed=11):
    Q = Rotation.random(random_state=seed).as_matrix()
    return Q, Q @ L @ Q.T


@pytest.mark.parametrize(("flow_type", "ratio"), [("SS", 1.0), ("PST", 10.0)])
def test_rotated_flows_outside_the_closed_form_family(flow_type, ratio):
    """A rotated family flow is not X1-decoupled: RK4 + measured period (events) vs (5.80)."""
    L0 = flow(flow_type, ratio)
    gamma, D, _ = orbits.shear_extension_parameters(L0)
    Q, L = _rotated(L0)
    assert orbits.shear_extension_parameters(L) is None
    with pytest.raises(ValueError, match="closed form"):
        orbits.orbit(L, R_E, DEFAULT_START, 1.0, method="closed")
    # start on the limit cycle (the rotated shear plane)
    phi0, theta0 = kinematics.angles_from_direction(Q @ [0.0, np.cos(0.4), np.sin(0.4)])
    o = orbits.orbit(L, R_E, (phi0, theta0, 0.0), 2.0)
    assert o.method == "rk4" and o.regime == "tumbling"
    assert o.period == pytest.approx(orbits.tumbling_period(R_E, gamma, D), rel=1e-9)
    # and the orientation is the rotated family solution
    ref = orbits.orbit(L0, R_E, (0.4, np.pi / 2, 0.0), 2.0)
    np.testing.assert_allclose(o.p, ref.p @ Q.T, atol=1e-9)


def test_rotated_stall_and_newton():
    L0 = flow("SUA")
    Q, L = _rotated(L0, seed=5)
    r0, r = orbits.classify(L0, R_E), orbits.classify(L, R_E)
    assert r.kind == "stall"
    np.testing.assert_allclose(np.abs(r.stable_direction), np.abs(Q @ r0.stable_direction),
                               atol=1e-12)
    phi, theta = kinematics.angles_from_direction(r.stable_direction)
    phi_n, theta_n = orbits.stall_orientation_newton(L, R_E, (phi + 0.05, theta - 0.05))
    assert phi_n == pytest.approx(phi, abs=1e-10) and theta_n == pytest.approx(theta, abs=1e-10)
    o = orbits.orbit(L, R_E, (0.3, 1.2, 0.0), 30.0, dt=0.02)
    np.testing.assert_allclose(o.p[-1], o.stable_direction, atol=1e-8)
    assert o.stall_time is not None and o.stall_time < 30.0
    assert o.stall_angle == pytest.approx(o.angles[-1, 0], abs=1e-8)


def test_general_flow_case_file():
    """The out-of-plane custom flow of cases/jeffery_custom.toml (eigenvalues all real: stalls)."""
    L = np.array([[0.1, 0.0, 0.2], [0.0, -0.3, 0.0], [0.0, 1.0, 0.2]])
    o = orbits.orbit(L, 10.0, TRAJECTORY_START, 30.0, dt=0.05)
    assert o.method == "rk4" and o.regime == "stall"
    assert np.all(np.abs(o.eigenvalues.imag) == 0.0)
    ivp = orbits.orbit(L, 10.0, TRAJECTORY_START, 30.0, dt=0.05, method="ivp")
    # RK4 with Δt = 0.05 s (strain step 0.05): O(Δt⁴) ≈ 1e-7
    np.testing.assert_allclose(o.Z, ivp.Z, atol=1e-6)
    # the fixed points are fixed
    for p in o.fixed_points:
        np.testing.assert_allclose(orbits.direction_rate(p, L, 10.0), 0.0, atol=1e-14)


# ---------------------------------------------------------------------------- 2D


@pytest.mark.parametrize(("flow_type", "ratio"), [("SS", 1), ("SUA", 1), ("PST", 10), ("UA", 1)])
@pytest.mark.parametrize("method", ["closed", "rk4", "ivp"])
def test_planar_ellipse_matches_3d_in_plane(flow_type, ratio, method):
    L = flow(flow_type, ratio)
    start = (0.2, -np.pi / 2, 0.0)
    o2 = orbits.orbit(L, R_E, start, 20.0, dt=0.01, method=method, planar=True)
    o3 = orbits.orbit(L, R_E, start, 20.0, dt=0.01, method="closed")
    assert o2.planar and o2.method == method
    np.testing.assert_allclose(o2.angles[:, 0], o3.angles[:, 0], atol=1e-8)
    np.testing.assert_allclose(o2.angle_rates[:, 0], o3.angle_rates[:, 0], atol=1e-8)
    assert np.all(o2.angles[:, 1] == -np.pi / 2) and np.all(o2.angle_rates[:, 1:] == 0.0)
    assert np.all(np.abs(o2.p[:, 0]) <= EPS)  # cos(−π/2) in floating point
    assert o2.regime == o3.regime
    for key in ("period", "stall_angle"):
        a, b = getattr(o2, key), getattr(o3, key)
        assert (a is None and b is None) or a == pytest.approx(b, rel=1e-12)
    assert o2.L[0].tolist() == [0.0, 0.0, 0.0] and np.trace(o2.L) == pytest.approx(0.0)


def test_planar_rotation_frame():
    phi = 0.7
    R = orbits.planar_rotation(phi)
    Z = kinematics.rotation_matrix(phi, np.pi / 2, 0.0)
    np.testing.assert_allclose(R, Z[1:, [0, 2]], atol=EPS)
    L2 = kinematics.in_plane_gradient(flow("PST"))
    G = kinematics.rate_of_strain(kinematics.local_gradient(L2, R))
    rate = 0.5 * (L2[1, 0] - L2[0, 1]) + orbits.shape_factor(R_E) * G[0, 1]
    assert orbits.planar_angular_velocity(L2, phi, R_E) == pytest.approx(rate, abs=1e-15)
    with pytest.raises(ValueError, match="angles0"):
        orbits.orbit(flow("SS"), R_E, (0.0, 1.0, 0.0), 1.0, planar=True)


# ---------------------------------------------------------------------------- API


def test_orbit_result_object():
    o = orbits.orbit(flow("SS"), R_E, DEFAULT_START, n_steps=200)
    M = 201
    assert o.t.shape == (M,) and o.t[-1] == pytest.approx(38.7463, abs=PRINTED_4)  # one period
    assert o.angles.shape == o.angle_rates.shape == o.angular_velocity.shape == o.p.shape == (M, 3)
    assert o.Z.shape == (M, 3, 3) and o.semi_axes.tolist() == [R_E, 1.0, 1.0]
    np.testing.assert_allclose(o.angles[0], DEFAULT_START, atol=0)
    np.testing.assert_allclose(o.p, o.Z[:, :, 0], atol=0)
    # in-plane tumbling is a rotation about X1: global ω = Z Ψ̇ = (φ̇, 0, 0)
    omega = np.einsum("mij,mj->mi", o.Z, o.angular_velocity)
    np.testing.assert_allclose(omega[:, 0], o.angle_rates[:, 0], atol=1e-14)
    np.testing.assert_allclose(omega[:, 1:], 0.0, atol=1e-14)
    with pytest.raises(dataclasses.FrozenInstanceError):
        o.period = 1.0
    with pytest.raises(ValueError):
        o.t[0] = 1.0
    assert o.shear_extension == (1.0, 0.0, 0.0)
    assert o.stall_angle is None and o.stall_time is None and o.stable_direction is None


def test_orbit_gamma_loc_for_the_pressure_module():
    """Γ_loc = Zᵀ Γ Z at every instant: its (1, 1) entry is p·Γ·p."""
    L = flow("PST")
    o = orbits.orbit(L, R_E, TRAJECTORY_START, 5.0, dt=0.1)
    G_loc = kinematics.local_gradient(kinematics.rate_of_strain(o.L), o.Z)
    np.testing.assert_allclose(G_loc[:, 0, 0], np.einsum("mi,ij,mj->m", o.p,
                                                         kinematics.rate_of_strain(L), o.p),
                               atol=1e-14)


def test_triaxial_orbit_has_no_summary():
    o = orbits.orbit(flow("SS"), semi_axes=(6.0, 2.0, 1.0), t_end=5.0, dt=0.05)
    assert o.method == "rk4" and o.regime is None and o.period is None
    ivp = orbits.orbit(flow("SS"), semi_axes=(6.0, 2.0, 1.0), t_end=5.0, dt=0.05, method="ivp")
    np.testing.assert_allclose(o.Z, ivp.Z, atol=1e-7)
    # a spheroid given by semi-axes is recognised and normalised
    s = orbits.orbit(flow("SS"), semi_axes=(12.0, 2.0, 2.0), t_end=5.0)
    assert s.regime == "tumbling" and s.semi_axes.tolist() == [6.0, 1.0, 1.0]


def test_rest_and_pure_extension():
    ta = orbits.orbit(flow("TA"), R_E, TRAJECTORY_START, 1.0)
    assert ta.regime == "rest" and np.all(ta.angle_rates == 0.0)
    ua = orbits.orbit(flow("UA"), R_E, (0.3, 1.0, 0.0), 20.0)
    assert ua.regime == "stall"
    np.testing.assert_allclose(ua.stable_direction, [0.0, 0.0, 1.0], atol=1e-14)
    np.testing.assert_allclose(ua.p[-1], [0.0, 0.0, 1.0], atol=1e-6)
    # UA from φ0 = 0 sits on an unstable fixed point: it stays there, stall time 0
    assert orbits.orbit(flow("UA"), R_E, DEFAULT_START, 1.0).stall_time == 0.0


def test_alignment_with_the_vorticity_axis():
    """E1 > 0 in the family: φ still turns (k² > 0) but p → X1, the largest real eigenvalue."""
    L = np.array([[0.2, 0.0, 0.0], [0.0, -0.1, 0.0], [0.0, 1.0, -0.1]])
    assert orbits.shear_extension_parameters(L).E1 == pytest.approx(0.6)
    o = orbits.orbit(L, R_E, (0.3, 1.2, 0.0), 60.0, dt=0.05)
    assert o.method == "closed" and o.regime == "stall"
    np.testing.assert_allclose(o.stable_direction, [1.0, 0.0, 0.0], atol=1e-14)
    assert o.stall_angle is None and o.stall_time is None and o.period is None
    # θ → 0 at the rate κ E1 / 2 of (5.76), while φ advances
    assert o.angles[-1, 1] < 0.01 and o.angles[-1, 0] > 2 * np.pi
    rk4 = orbits.orbit(L, R_E, (0.3, 1.2, 0.0), 60.0, dt=0.05, method="rk4")
    np.testing.assert_allclose(rk4.p, o.p, atol=1e-7)


def test_argument_errors():
    L = flow("SS")
    with pytest.raises(ValueError, match="aspect_ratio"):
        orbits.orbit(L, R_E, semi_axes=(6.0, 1.0, 1.0), t_end=1.0)
    with pytest.raises(ValueError, match="aspect_ratio"):
        orbits.orbit(L, t_end=1.0)
    with pytest.raises(ValueError, match="aspect_ratio"):
        orbits.orbit(L, -1.0, t_end=1.0)
    with pytest.raises(ValueError, match="method"):
        orbits.orbit(L, R_E, t_end=1.0, method="euler")
    with pytest.raises(ValueError, match="n_steps"):
        orbits.orbit(L, R_E, t_end=1.0, dt=0.1, n_steps=10)
    with pytest.raises(ValueError, match="dt"):
        orbits.orbit(L, R_E, t_end=1.0, dt=-0.1)
    with pytest.raises(ValueError, match="t_end"):
        orbits.orbit(L, R_E, t_end=0.0)
    with pytest.raises(ValueError, match="stall_tolerance"):
        orbits.orbit(L, R_E, t_end=1.0, stall_tolerance=0.0)
    with pytest.raises(ValueError, match="angles0"):
        orbits.orbit(L, R_E, (0.0, 4.0, 0.0), 1.0)
    with pytest.raises(ValueError, match="angles0"):
        orbits.orbit(L, R_E, (0.0, np.nan, 0.0), 1.0)
    with pytest.raises(ValueError, match="L"):
        orbits.orbit(np.eye(2), R_E, t_end=1.0)
    rest = orbits.orbit(flow("TA"), R_E)  # at rest: the automatic run length is 1 s
    assert rest.regime == "rest" and rest.t[-1] == 1.0
    with pytest.raises(ValueError, match="D"):
        orbits.tumbling_period(R_E, 1.0, -3.0)  # SUA stalls
    with pytest.raises(ValueError, match="does not tumble"):
        orbits.measured_period(flow("SUA"), R_E)
    with pytest.raises(ValueError, match="Z0"):
        orbits.integrate_rotation(L, 2 * np.eye(3), 1.0, 10, semi_axes=(6.0, 1.0, 1.0))
    with pytest.raises(ValueError, match="tolerance"):
        orbits.stall_time(flow("SUA"), R_E, tolerance=-1.0)
    with pytest.raises(RuntimeError, match="Newton"):
        orbits.stall_orientation_newton(flow("SS"), R_E, (0.3, 1.0), max_iter=3)
