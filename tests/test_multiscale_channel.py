# SPDX-License-Identifier: MIT
"""The multiscale chain against a known answer: a straight planar Poiseuille channel.

Every stage of :func:`fenicsvoid.coupling.scene.run_on_flow` has a closed form in plane
Poiseuille flow (spec 07 §7 V1), so the chain is checked end to end against numbers computed here
from the formulas, not from the functions under test:

* streamlines (spec 07 §2.1–2.3, V6a): straight lines ``y = y_i`` with the flux fraction
  ``(i − 0.5)/N`` between ``y_i`` and the left wall ``y = W`` (Γ1 is numbered from the left wall
  looking downstream), the cubic ``F(η) = 3η² − 2η³`` inverted in closed form; travel time
  ``length/u(y_i)``; ``L = [[0, γ̇], [0, 0]]`` with ``γ̇ = du/dy``; ``p = p_in − 12 μ U x/W²``;
* the fibre angle (spec 07 V8): ``θ' = −(γ̇/2)(1 − κ cos 2θ)`` (θ CCW from the flow direction,
  ``u_x = γ̇ y``), solved by ``tan θ = tan(χ)/r_e``, ``χ = χ0 − γ̇ t/(r_e + 1/r_e)``;
* the surface pressure (spec 05 §3.6, (B.6)–(B.14)): with ``n = (cos ψ, sin ψ)`` the outward
  normal in the fibre frame, ``p − p_ψ = μ(C − A cos 2ψ − B sin 2ψ)``, ``C = Γ11 (b² − a²)/(ab)``,
  ``A = Γ11 (a + b)²/(ab)``, ``B = 2 Γ12 (a + b)²/(a² + b²)``, so the extremes over the surface
  are ``μ(C ∓ hypot(A, B))`` and the tip value ``μ(C − A) = −μ(1 + r_e)γ̇ sin 2θ``, with the local
  rate of strain ``Γ11 = (γ̇/2) sin 2θ``, ``Γ12 = (γ̇/2) cos 2θ``.

The channel (W = 1 mm, U = 10 mm/s, 10 mm long, μ = 817 Pa·s): the wall-most streamlines carry
γ̇ = ∓33.5 1/s for 0.97 s, 32 strains, more than the half period π(r_e + 1/r_e) = 19.4 strains,
so every fibre passes the stretching axis, where the tip pressure is −(1 + r_e)μ|γ̇| = −7 μ|γ̇|.
The macro pressure drop (0.98 MPa) is of the order of the fibre disturbance (0.19 MPa on the
wall-most streamline), so the global minimum is set by both.

Choices: N = 4 flux seeds (the smallest of ``run_on_flow``; its feature streamlines ψ4, ψc, ψ1
are then the two wall-most and the centreline), the 5 initial angles of ``initial_angles = 5``;
the FEA path is checked on the histories of the ``run_on_flow`` call with the FEA (one mesh
build per rank for the whole file), at R = 40a (domain factor m = 80, R = m a/2).
"""

import math

from mpi4py import MPI

import numpy as np
import pytest

from fenicsvoid.coupling import analytic_flows as af
from fenicsvoid.coupling import jeffery2d, scene
from fenicsvoid.coupling import streamlines as sl
from fenicsvoid.fibre import geometry

WIDTH, MEAN_U, LENGTH, MU, P_IN = 1e-3, 1e-2, 10e-3, 817.0, 1e6
N_LINES = 4                     # the smallest N of run_on_flow: ψ1, ψ4, ψc are its features
R_E, SEMI_MAJOR = 6.0, 42e-6
A_AX, B_AX = SEMI_MAJOR, SEMI_MAJOR / R_E
KAPPA = (R_E ** 2 - 1) / (R_E ** 2 + 1)
THETA0 = np.linspace(-0.5 * np.pi, 0.5 * np.pi, 5)   # = run_on_flow's initial_angles = 5
GRADIENT = -12.0 * MU * MEAN_U / WIDTH ** 2           # dp/dx (spec 07 V1), Pa/m
CRITICAL = -6e4                                       # p_c of the risk check, Pa
# RK4 on the sampling grid (γ̇Δt ≤ 0.02, spec 07 §2.2): measured max |θ − θ_exact| = 6.0e-9 rad
# on the wall-most streamline (32 strains), 9.6e-8 rad with twice the step (ratio 16 = 2⁴: the
# truncation error of RK4, nothing else); the bound is twice the measured doubled-step error
THETA_TOL = 2e-7
# the slopes of the closed-form extremes and tip pressure (module docstring) in θ are bounded by
# μ(|C'| + |(A', B')|) ≤ μ|γ̇|[(a² − b²) + (a + b)²]/(ab) = 2(1 + r_e)μ|γ̇|: the pressure
# tolerance THETA_SLOPE μ|γ̇| THETA_TOL follows from THETA_TOL
THETA_SLOPE = 2.0 * (1.0 + R_E)
# FEA at R = 40 a (domain_factor m = 80) with tip 0.025 b, surface 0.1 b, far 3 b, growth 0.3.
# Measured against the closed forms over 721 orientations in simple shear:
#   relative θ' error (largest at θ = 0, where θ' is smallest): 7.8e-2 / 2.0e-2 / 5.7e-3 at
#   R/a = 10 / 20 / 40 — the (a/R)² confinement, mesh-independent (5.9e-3, 5.7e-3, 5.6e-3 for
#   tips 0.05 b, 0.025 b, 0.0125 b at R/a = 40);
#   surface extremes, error / 7μγ̇: 1.4e-2 / 4.5e-3 / 6.2e-3 at R/a = 10 / 20 / 40 (tip 0.025 b),
#   2.4e-2 / 6.2e-3 / 2.5e-3 for tips 0.05 b / 0.025 b / 0.0125 b at R/a = 40 (the P1 pressure at
#   the tip caps); spec 07 V8 asks for "within ~1 %".
FEA_SIZES = geometry.MeshSizes(tip=0.025, surface=0.1, far=3.0, growth=0.3)
FEA_RADIUS = 40.0
FEA_RATE_TOL = 1e-2
FEA_PRESSURE_TOL = 1e-2         # × (1 + r_e) μ|γ̇|


# ------------------------------------------------------------------- closed forms (spec)
def seed_height(fraction):
    """y of the streamline with flux fraction f between y and the left wall y = W.

    The flux fraction below η = y/W is F(η) = 3η² − 2η³; with s = 2η − 1, F = 1 − f reads
    s³ − 3s + 2(1 − 2f) = 0, whose root in [−1, 1] is s = 2 sin(asin(1 − 2f)/3).
    """
    s = 2.0 * np.sin(np.arcsin(1.0 - 2.0 * np.asarray(fraction)) / 3.0)
    return 0.5 * WIDTH * (1.0 + s)


def velocity(y):
    """u_x(y) = 6U η(1 − η), η = y/W (spec 07 V1)."""
    eta = np.asarray(y) / WIDTH
    return 6.0 * MEAN_U * eta * (1.0 - eta)


def shear(y):
    """γ̇ = du_x/dy = 6U(1 − 2η)/W."""
    return 6.0 * MEAN_U * (1.0 - 2.0 * np.asarray(y) / WIDTH) / WIDTH


def jeffery_angle(theta0, rate, t):
    """Closed-form 2D Jeffery orbit (A, K) in simple shear u_x = γ̇ y (spec 07 V8), continuous."""
    chi0 = np.arctan2(R_E * np.sin(theta0), np.cos(theta0))
    chi = chi0[:, None] - rate * np.asarray(t)[None, :] / (R_E + 1.0 / R_E)
    theta = np.arctan2(np.sin(chi), R_E * np.cos(chi))       # branch of θ0 at t = 0
    return np.unwrap(theta, axis=1)


def jeffery_phase(theta):
    """χ = atan2(r_e sin θ, cos θ), unwrapped in time: dχ/dt = −γ̇/(r_e + 1/r_e) exactly."""
    return np.unwrap(np.arctan2(R_E * np.sin(theta), np.cos(theta)), axis=-1)


def jeffery_rate(theta, rate):
    """θ' = −(γ̇/2)(1 − κ cos 2θ) (spec 07 V8)."""
    return -0.5 * rate * (1.0 - KAPPA * np.cos(2.0 * theta))


def _coefficients(theta, rate):
    g11, g12 = 0.5 * rate * np.sin(2.0 * theta), 0.5 * rate * np.cos(2.0 * theta)
    a, b = A_AX, B_AX
    C = g11 * (b * b - a * a) / (a * b)
    A = g11 * (a + b) ** 2 / (a * b)
    B = 2.0 * g12 * (a + b) ** 2 / (a * a + b * b)
    return C, A, B


def surface_pressure(theta, rate):
    """Exact (min, max, tip) of p − p_ψ over the ellipse surface (spec 05 §3.6), Pa."""
    C, A, B = _coefficients(theta, rate)
    return MU * (C - np.hypot(A, B)), MU * (C + np.hypot(A, B)), MU * (C - A)


def extreme_at_tip(theta, rate, *, minimum=True):
    """Whether the surface minimum (maximum) lies in the tip region |x1| ≥ 0.95 a.

    ``p − p_ψ = μ(C − H cos(2ψ − β))``, ``β = atan2(B, A)``: the minimum has 2ψ = β, the maximum
    2ψ = β + π; the point of normal angle ψ has ``x1 = a² cos ψ/sqrt(a² cos²ψ + b² sin²ψ)``.
    """
    _, A, B = _coefficients(theta, rate)
    psi = 0.5 * (np.arctan2(B, A) + (0.0 if minimum else np.pi))
    c, s = np.cos(psi), np.sin(psi)
    return A_AX * np.abs(c) / np.sqrt((A_AX * c) ** 2 + (B_AX * s) ** 2) >= 0.95


def expected_histories(line):
    """(θ, p_min, p_max, p_tip) (A, K) of the closed forms at the streamline's samples."""
    rate = shear(line.x[0, 1])
    theta = jeffery_angle(THETA0, rate, line.t)
    p_psi = P_IN + GRADIENT * velocity(line.x[0, 1]) * line.t
    dmin, dmax, dtip = surface_pressure(theta, rate)
    return theta, p_psi + dmin, p_psi + dmax, p_psi + dtip


def full_turn(line):
    """|γ̇| T ≥ π(r_e + 1/r_e): every orbit passes every angle, both axes included (V8)."""
    return abs(shear(line.x[0, 1])) * line.t[-1] >= np.pi * (R_E + 1.0 / R_E)


def wrapped(d):
    """Angle differences modulo π (a fibre has no preferred end)."""
    return d - np.pi * np.round(d / np.pi)


def pressure_tolerance(rate):
    """Pressure tolerance of the Jeffery path: the slope bound times THETA_TOL, plus rounding."""
    return THETA_SLOPE * MU * abs(rate) * THETA_TOL + 1e-12 * P_IN


# ------------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def flow():
    return af.PoiseuilleChannel(WIDTH, MEAN_U, LENGTH, viscosity=MU, inlet_pressure=P_IN,
                                comm=MPI.COMM_WORLD)


@pytest.fixture(scope="module")
def lines(flow):
    return sl.streamlines(flow, N_LINES)


def _run(flow, **kw):
    opts = scene.MultiscaleOptions(n_streamlines=N_LINES, initial_angles=len(THETA0),
                                   viscosity=MU, domain_factor=FEA_RADIUS / 0.5,
                                   aspect_ratio=R_E, semi_major=SEMI_MAJOR, fea_sizes=FEA_SIZES,
                                   critical_pressure=CRITICAL, **kw)
    return scene.run_on_flow(flow, MPI.COMM_WORLD, opts, progress=False)


@pytest.fixture(scope="module")
def run_jeffery(flow):
    return _run(flow, feature_fea=False)


@pytest.fixture(scope="module")
def run_fea(flow):
    """The chain with the Newtonian FEA on the feature streamlines ψ1, ψ4 (wall-most) and ψc."""
    return _run(flow, feature_fea=True, fea_streamlines="features")


# ------------------------------------------------------------------- 1. streamlines
@pytest.mark.parametrize("n", [N_LINES, 7])
def test_streamlines_are_the_poiseuille_lines(flow, n):
    """Straight lines at the equal-flux heights, time = length/u, constant exact L, linear p."""
    got = sl.streamlines(flow, n)
    fractions = (np.arange(1, n + 1) - 0.5) / n
    assert [ln.label for ln in got] == [f"psi{i}" for i in range(1, n + 1)] + ["psi_c"]
    for line, f in zip(got, list(fractions) + [0.5], strict=True):
        y = seed_height(f)
        rate = float(shear(y))
        assert line.status == "exit"
        # the Newton inversion of the Gauss–Legendre flux (exact for the parabola): rounding
        assert line.flux_fraction == pytest.approx(f, abs=1e-14)
        # u_y ≡ 0: every Dormand–Prince stage keeps y; the seed is the closed-form height
        np.testing.assert_allclose(line.x[:, 1], y, rtol=0, atol=1e-13 * WIDTH)
        # constant u along a straight line: each DP5 step is exact (zero error estimate) and the
        # exit is located by 60 bisections of the last step, so time and x are exact to rounding
        # (far inside the integrator's rtol = 1e-8)
        T = LENGTH / velocity(y)
        assert line.residence_time == pytest.approx(T, rel=1e-12)
        assert line.t[0] == 0.0 and line.t[-1] == pytest.approx(T, rel=1e-12)
        np.testing.assert_allclose(line.x[:, 0], velocity(y) * line.t, rtol=1e-12,
                                   atol=1e-15 * LENGTH)
        np.testing.assert_allclose(line.u[:, 0], velocity(y), rtol=1e-12)
        np.testing.assert_array_equal(line.u[:, 1], 0.0)
        np.testing.assert_allclose(line.s, line.x[:, 0], rtol=1e-12, atol=1e-15 * LENGTH)
        # L = [[0, γ̇], [0, 0]] at every sample, γ̇ = du/dy (signed; negative above the axis)
        rounding = 1e-12 * 6 * MEAN_U / WIDTH
        L_exact = np.array([[0.0, rate], [0.0, 0.0]])
        np.testing.assert_allclose(line.L, np.broadcast_to(L_exact, line.L.shape), rtol=0,
                                   atol=rounding)
        np.testing.assert_allclose(line.gamma_dot, abs(rate), rtol=0, atol=rounding)
        # simple shear has ξ = 0 (γ̇ = ω); undefined (NaN) where L = 0 (the centreline)
        if abs(rate) > rounding:
            np.testing.assert_allclose(line.xi, 0.0, atol=1e-12)
        else:
            assert np.all(np.isnan(line.xi))
        # p = p_in + (dp/dx) x, dp/dx = −12 μU/W² (V1)
        np.testing.assert_allclose(line.p, P_IN + GRADIENT * line.x[:, 0], rtol=1e-12)
        # the sampling step of spec 07 §2.2: Δt_out ≤ 0.02/‖L‖, and ≥ 200 intervals
        assert line.dt_out <= min(0.02 / max(abs(rate), 1e-300), T / 200) * (1 + 1e-12)
        # no nozzle levels in a channel: no zone crossings (documented: None)
        assert line.zones == {"zone1": None, "zone2": None, "zone3": None}
        assert set(line.zone) == {"capillary"}


# ------------------------------------------------------------------- 2. Jeffery path
def test_jeffery_path_is_the_closed_form_orbit(lines):
    """θ(t) = the 2D Jeffery orbit; surface extremes = (B.6) at the fibre's angle; p_ψ gauge."""
    for line in lines:
        rate = float(shear(line.x[0, 1]))
        hist = jeffery2d.along_streamline(line, theta0=THETA0, viscosity=MU,
                                          aspect_ratio=R_E, semi_major=SEMI_MAJOR)
        theta, p_min, p_max, p_tip = expected_histories(line)
        np.testing.assert_array_equal(hist.t, line.t)
        np.testing.assert_allclose(hist.p_stream, P_IN + GRADIENT * line.x[:, 0], rtol=1e-12)
        assert np.max(np.abs(wrapped(hist.theta - theta))) <= THETA_TOL
        np.testing.assert_allclose(hist.theta_rate, jeffery_rate(hist.theta, rate), rtol=1e-12,
                                   atol=1e-12 * abs(rate))
        # extremes at the path's own angle: two evaluations of one closed form (an eigen-
        # decomposition there, hypot here) agree to rounding of the (1 + r_e)μ|γ̇| scale
        scale = (1 + R_E) * MU * abs(rate)
        d_min, d_max, d_tip = surface_pressure(hist.theta, rate)
        for got, want in ((hist.dp_min, d_min), (hist.dp_max, d_max),
                          (hist.p_tip - hist.p_stream, d_tip)):
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * scale + 1e-12)
        # and along the exact orbit: the angle error times the largest slope of the extremes
        for got, want in ((hist.p_min, p_min), (hist.p_max, p_max), (hist.p_tip, p_tip)):
            np.testing.assert_allclose(got, want, rtol=0, atol=pressure_tolerance(rate))
        if rate == 0.0:                         # ψc: L = 0, no rotation, no disturbance
            np.testing.assert_array_equal(hist.theta, np.repeat(THETA0[:, None], len(line.t), 1))
            np.testing.assert_array_equal(hist.dp_min, 0.0)
            continue
        # where the surface extremes are: the tip region of the closed form (|x1| ≥ 0.95 a)
        np.testing.assert_array_equal(hist.min_at_tip, extreme_at_tip(hist.theta, rate))
        np.testing.assert_array_equal(hist.max_at_tip,
                                      extreme_at_tip(hist.theta, rate, minimum=False))
        if not full_turn(line):
            continue
        # on a full turn every orbit passes the stretching axis θ = sign(γ̇)π/4 (mod π): the
        # overall minimum is the tip value −(1 + r_e)μ|γ̇| (spec 05 §3.6), missed by the node
        # spacing only: the nearest node is within δ = |γ̇|Δt/4 of the axis (θ' = −γ̇/2 there)
        # and p_min is convex there, so the node minimum lies in [p(axis), p(axis ± δ)]
        axis = math.copysign(0.25 * np.pi, rate)
        delta = 0.25 * abs(rate) * line.dt_out
        worst = max(surface_pressure(np.array(axis + s * delta), rate)[0] for s in (-1, 1))
        overall = hist.dp_min.min(axis=1)
        assert np.all(overall >= -scale * (1 + 1e-12)) and np.all(overall <= worst)
        # ... and the overall maximum +(1 + r_e)μ|γ̇| at the compression axis (p_max(θ + π/2)
        # = −p_min(θ))
        overall = hist.dp_max.max(axis=1)
        assert np.all(overall <= scale * (1 + 1e-12)) and np.all(overall >= -worst)
        k = np.argmin(hist.dp_min, axis=1)
        assert hist.min_at_tip[np.arange(len(THETA0)), k].all()


def test_jeffery_path_error_is_the_rk4_truncation(lines):
    """Doubling the RK4 step multiplies the angle error by 2⁴ (the orbit itself is exact)."""
    line = lines[0]
    rate = float(shear(line.x[0, 1]))
    err = []
    for stride in (1, 2):
        hist = jeffery2d.along_streamline(line, theta0=THETA0, viscosity=MU, stride=stride)
        err.append(np.max(np.abs(wrapped(hist.theta - jeffery_angle(THETA0, rate, hist.t)))))
    # measured 15.98 at γ̇Δt = 0.02: the asymptotic ratio 16 within 10 %
    assert err[1] / err[0] == pytest.approx(16.0, rel=0.1)


# ------------------------------------------------------------------- 3. FEA path
def test_fea_path_at_a_large_domain_is_jeffery(run_fea):
    """Newtonian FEA at R = 40a against the same closed forms (confinement + mesh, measured)."""
    fig = run_fea.data["figure"]
    hists, by_label = fig["fea"], fig["by_label"]
    assert sorted(hists) == sorted(["psi1", f"psi{N_LINES}", "psi_c"])
    for label, hist in hists.items():
        line = by_label[label]
        # the dissertation's domain factor m = 80 is the circle R = m a/2 = 40a
        assert hist.model == "fea" and hist.info["radius_factor"] == FEA_RADIUS
        np.testing.assert_allclose(hist.p_stream, P_IN + GRADIENT * line.x[:, 0], rtol=1e-12)
        rate = float(shear(line.x[0, 1]))
        if rate == 0.0:                         # ψc: zero far field → exact rest
            np.testing.assert_array_equal(hist.theta, np.repeat(THETA0[:, None], len(line.t), 1))
            np.testing.assert_allclose(hist.dp_min, 0.0, atol=1e-12 * MU * 6 * MEAN_U / WIDTH)
            continue
        assert full_turn(line)
        # θ' at the FEA's own angle within FEA_RATE_TOL of Jeffery's, relative, pointwise
        want = jeffery_rate(hist.theta, rate)
        assert np.max(np.abs(hist.theta_rate / want - 1.0)) <= FEA_RATE_TOL
        # hence (dχ/dθ depends on θ only) χ' = χ'_J (1 + e), |e| ≤ FEA_RATE_TOL: the Jeffery
        # phase drifts by at most FEA_RATE_TOL |γ̇| t/(r_e + 1/r_e) (+ the RK4 error); measured
        # 5.7e-3 of that scale
        drift = jeffery_phase(hist.theta) - jeffery_phase(jeffery_angle(THETA0, rate, hist.t))
        bound = FEA_RATE_TOL * abs(rate) * hist.t / (R_E + 1.0 / R_E) + 10 * THETA_TOL
        assert np.all(np.abs(drift) <= bound[None, :])
        # surface extremes and tip pressure at the FEA's own angle: within FEA_PRESSURE_TOL of
        # (1 + r_e)μ|γ̇| (measured 6.2e-3, see FEA_PRESSURE_TOL)
        scale = (1 + R_E) * MU * abs(rate)
        d_min, d_max, d_tip = surface_pressure(hist.theta, rate)
        for got, want in ((hist.dp_min, d_min), (hist.dp_max, d_max),
                          (hist.p_tip - hist.p_stream, d_tip)):
            assert np.max(np.abs(got - want)) <= FEA_PRESSURE_TOL * scale
        # the overall extremes of every orbit: ∓(1 + r_e)μ|γ̇| at the tips (spec 05 §3.6)
        np.testing.assert_allclose(hist.dp_min.min(axis=1), -scale, rtol=FEA_PRESSURE_TOL)
        np.testing.assert_allclose(hist.dp_max.max(axis=1), scale, rtol=FEA_PRESSURE_TOL)
        k = np.argmin(hist.dp_min, axis=1)
        assert hist.min_at_tip[np.arange(len(THETA0)), k].all()
        # the centre moves with the streamline (central symmetry): computed translation ≈ 0
        assert hist.info["max_translation"] < 1e-3 * SEMI_MAJOR


# ------------------------------------------------------------------- 4. run_on_flow
def _expected_rows(lines):
    """Per-streamline summary numbers from the closed forms at the streamlines' samples."""
    rows = {}
    for line in lines:
        rate = float(shear(line.x[0, 1]))
        theta, p_min, p_max, p_tip = expected_histories(line)
        j, k = np.unravel_index(int(np.argmin(p_min)), p_min.shape)
        p_psi = P_IN + GRADIENT * velocity(line.x[0, 1]) * line.t
        dp_min, dp_max = p_min - p_psi, p_max - p_psi
        kmin, kmax = np.argmin(dp_min, axis=1), np.argmax(dp_max, axis=1)
        cols = np.arange(len(THETA0))
        rows[line.label] = {
            "p_fibre_min": p_min[j, k], "p_fibre_max": p_max.max(),
            "x_at_min": [velocity(line.x[0, 1]) * line.t[k], line.x[0, 1]],
            "theta0_at_min": THETA0[j], "residence_time": LENGTH / velocity(line.x[0, 1]),
            "dp_min": dp_min.min(axis=1), "dp_max": dp_max.max(axis=1),
            "min_at_tips": bool(extreme_at_tip(theta[cols, kmin], rate).all()),
            "max_at_tips": bool(extreme_at_tip(theta[cols, kmax], rate, minimum=False).all()),
            "risk": float(np.mean((p_tip < CRITICAL).any(axis=1))), "rate": rate,
            "risk_margin": float(np.min(np.abs(p_tip - CRITICAL)))}
    return rows


def _check_common(r, lines):
    """The summary contract that holds for either fibre model in a channel."""
    assert r["domain_factor"] == FEA_RADIUS / 0.5 and r["theta_FT"] is None
    rows = r["streamlines"]
    assert [row["label"] for row in rows] == [ln.label for ln in lines]
    for row, line in zip(rows, lines, strict=True):
        assert row["residence_time"] == pytest.approx(LENGTH / velocity(line.x[0, 1]), rel=1e-12)
        assert row["zone_at_min"] == "capillary"
        # no Zone 1 / Zone 2 in a channel: Loc. 1 and Loc. 2 windows do not exist (None)
        assert row["loc1"] is None and row["loc2"] is None
        # no singular points: nothing flagged, the minimum outside the corners is the minimum
        assert row["min_in_corner"] is False
        assert row["p_fibre_min_outside_corners"] == row["p_fibre_min"]
    assert r["corner_points"] == [] and r["corner_flagged_streamlines"] == []
    assert r["global_min_in_corner"] is False
    assert r["global_p_fibre_min"] == min(row["p_fibre_min"] for row in rows)
    assert r["global_p_fibre_min_outside_corners"] == r["global_p_fibre_min"]
    # the two wall-most streamlines are mirror images (y → W − y, γ̇ → −γ̇, θ → −θ, the θ0 set
    # is symmetric): the global minimum is on one of them, whichever rounding (or, for the FEA,
    # the mesh's asymmetry) prefers
    assert r["global_min_streamline"] in ("psi1", f"psi{N_LINES}")
    best = {row["label"]: row for row in rows}[r["global_min_streamline"]]
    assert r["global_min_x"] == best["x_at_min"] and r["global_min_zone"] == "capillary"
    return {row["label"]: row for row in rows}


def test_run_on_flow_jeffery_reproduces_the_closed_forms(run_jeffery, lines):
    """run_on_flow, Jeffery path only: every summary number is the closed-form one."""
    r = run_jeffery.results
    got = _check_common(r, lines)
    want = _expected_rows(lines)
    for label, row in got.items():
        w = want[label]
        tol = pressure_tolerance(w["rate"])
        assert row["model"] == "jeffery"
        assert row["p_fibre_min"] == pytest.approx(w["p_fibre_min"], abs=tol)
        assert row["p_fibre_max"] == pytest.approx(w["p_fibre_max"], abs=tol)
        np.testing.assert_allclose(row["x_at_min"], w["x_at_min"], rtol=1e-12)
        assert row["theta0_at_min"] == w["theta0_at_min"]
        for key in ("dp_min", "dp_max"):
            stats = {"mean": np.mean(w[key]), "median": np.median(w[key]),
                     "min": np.min(w[key]), "max": np.max(w[key])}
            for name, value in stats.items():
                assert row[key][name] == pytest.approx(value, abs=tol)
        if w["rate"] != 0.0:                    # the location is undefined where p ≡ p_ψ
            assert row["min_at_tips"] == w["min_at_tips"]
            assert row["max_at_tips"] == w["max_at_tips"]
        # void risk: p_tip = p_ψ − (1 + r_e)μγ̇ sin 2θ below p_c at some node; no closed-form
        # value lies within the pressure tolerance of p_c, so the count is exact
        assert w["risk_margin"] > 1e3 * tol
        assert row["risk_fraction"] == w["risk"]
    assert r["risk_fraction"] == pytest.approx(np.mean([w["risk"] for w in want.values()]),
                                               rel=1e-15)
    assert 0.0 < r["risk_fraction"] < 1.0
    # the macro drop of 0.98 MPa over the channel ends equal on all streamlines, and the
    # wall-most fibres set the minimum, 1.06e5 Pa below the next streamline's (closed forms)
    wall = want["psi1"]
    others = [w["p_fibre_min"] for label, w in want.items()
              if label not in ("psi1", f"psi{N_LINES}")]
    assert wall["p_fibre_min"] < min(others) - 1e5
    assert r["global_p_fibre_min"] == pytest.approx(wall["p_fibre_min"],
                                                    abs=pressure_tolerance(wall["rate"]))
    assert r["fea_dofs"] is None and r["fea_time"] == 0.0


def test_run_on_flow_fea_reproduces_the_fea_path_and_jeffery(run_fea, lines):
    """run_on_flow with the FEA on the features: FEA rows from the FEA path, near Jeffery."""
    r = run_fea.results
    got = _check_common(r, lines)
    hists = run_fea.data["figure"]["fea"]
    assert r["fea_dofs"] == hists["psi1"].info["dofs"] > 0
    models = {label: row["model"] for label, row in got.items()}
    assert models == {"psi1": "fea", "psi2": "jeffery", "psi3": "jeffery",
                      f"psi{N_LINES}": "fea", "psi_c": "fea"}
    # the FEA rows summarise the FEA histories (checked against Jeffery in test 3)
    for label, hist in hists.items():
        row = got[label]
        k = np.unravel_index(int(np.argmin(hist.p_min)), hist.p_min.shape)[1]
        assert row["p_fibre_min"] == hist.p_min.min()
        assert row["p_fibre_max"] == hist.p_max.max()
        assert row["x_at_min"] == hist.x[k].tolist()
        assert row["dp_min"]["min"] == hist.dp_min.min(axis=1).min()
    # the Jeffery rows are the closed forms, as without FEA
    want = _expected_rows(lines)
    for label in ("psi2", "psi3"):
        assert got[label]["p_fibre_min"] == pytest.approx(
            want[label]["p_fibre_min"], abs=pressure_tolerance(want[label]["rate"]))
    # the FEA minimum on the wall-most streamlines is the Jeffery closed form to the FEA's
    # accuracy: FEA_PRESSURE_TOL (1 + r_e)μ|γ̇| for the disturbance, plus the phase drift, which
    # moves the passage of the stretching axis by at most FEA_RATE_TOL t and so the macro
    # pressure there by at most FEA_RATE_TOL |dp/dx| length (11.7 kPa; measured: the FEA minima
    # lie 2.15 kPa (ψ1) and 2.18 kPa (ψ4) below the closed form's −104.76 kPa)
    for label in ("psi1", f"psi{N_LINES}"):
        w = want[label]
        scale = (1 + R_E) * MU * abs(w["rate"])
        tol = FEA_PRESSURE_TOL * scale + FEA_RATE_TOL * abs(GRADIENT) * LENGTH
        assert got[label]["p_fibre_min"] == pytest.approx(w["p_fibre_min"], abs=tol)
        assert got[label]["dp_min"]["min"] == pytest.approx(-scale, rel=FEA_PRESSURE_TOL)
    assert r["global_p_fibre_min"] == pytest.approx(want["psi1"]["p_fibre_min"],
                                                    abs=FEA_PRESSURE_TOL * (1 + R_E) * MU
                                                    * abs(want["psi1"]["rate"])
                                                    + FEA_RATE_TOL * abs(GRADIENT) * LENGTH)
