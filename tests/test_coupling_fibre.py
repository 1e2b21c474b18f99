# SPDX-License-Identifier: MIT
"""FEA fibre path along streamlines and the effective-domain chain (spec 07 §2.4, §3, V8, V9)."""

import math

from mpi4py import MPI

import numpy as np
import pytest

from fenicsvoid import rheology
from fenicsvoid.coupling import analytic_flows as af
from fenicsvoid.coupling import effective_domain as ed
from fenicsvoid.coupling import fibre_fem, jeffery2d
from fenicsvoid.coupling import streamlines as sl
from fenicsvoid.fibre import geometry
from fenicsvoid.jeffery import orbits

R_E = 6.0
PERIOD = 2 * math.pi * (R_E + 1 / R_E)
COARSE_NEAR = geometry.MeshSizes(tip=0.05, surface=0.2, far=1.0, growth=0.3)


@pytest.fixture(scope="module")
def dilute():
    # large domain R = 40a: 2D confinement decays as (a/R)², −0.5 % on θ' (fibre scene notes);
    # the fibre scene's 2D sizes (tip 0.025 b): the P1 tip pressure needs them (tip 0.05 b: −2.4 %)
    return fibre_fem.FibreFEA(MPI.COMM_WORLD, radius_factor=40.0)


def _shear_line(periods):
    y = 0.5
    flow = af.LinearFlow.simple_shear(1.0, ((0.0, 2 * y), (0.0, 0.0)), periods * PERIOD * y)
    return sl.streamlines(flow, 1, rtol=1e-12, atol=1e-14)[-1]


def test_dilute_fea_matches_jeffery_in_shear(dilute):
    """Newtonian dilute limit: FEA θ'(θ) and pressure extremes agree with Jeffery (V8)."""
    line = _shear_line(0.5)
    theta0 = np.array([-1.0, 0.0, 0.5])
    fea = dilute.along_streamline(line, theta0=theta0, viscosity=817.0)
    jef = jeffery2d.along_streamline(line, theta0=theta0, viscosity=817.0)
    # θ' at the FEA's own orientations vs Jeffery's (B.15): spec V8 "within ~1 %"
    rate_j = orbits.planar_angular_velocity(np.array([[0.0, 1.0], [0.0, 0.0]]), fea.theta, R_E)
    assert np.max(np.abs(fea.theta_rate - rate_j)) <= 1e-2 * np.max(np.abs(rate_j))
    # overall extremes over the orbit: FEA within 1 % of Jeffery's ∓7 μγ̇ (V8; measured 0.15 %)
    np.testing.assert_allclose(fea.dp_min.min(axis=1), jef.dp_min.min(axis=1), rtol=1e-2)
    np.testing.assert_allclose(fea.dp_max.max(axis=1), jef.dp_max.max(axis=1), rtol=1e-2)
    # the overall surface minimum of each orbit is at a tip (spec 07 §4, L4408)
    k = np.argmin(fea.p_min, axis=1)
    assert fea.min_at_tip[np.arange(3), k].all()
    # the fibre centre stays on the streamline: computed translation ≈ 0 (central symmetry)
    assert fea.info["max_translation"] < 1e-3 * dilute.a


def test_dilute_fea_matches_jeffery_in_extension(dilute):
    """Stagnation streamline (L varies along the path in time only via x): same alignment."""
    flow = af.LinearFlow.stagnation(1.0, ((0.2, 1.0), (1.2, 1.0)), 5.0,
                                    bounds=((0.0, 100.0), (0.0, 10.0)))
    line = sl.streamlines(flow, 3)[-1]
    theta0 = np.array([-1.2, 0.3, 1.0])
    fea = dilute.along_streamline(line, theta0=theta0, viscosity=1.0)
    jef = jeffery2d.along_streamline(line, theta0=theta0, viscosity=1.0)
    # same ODE up to the O((a/R)²) confinement: angle histories within 1 % of their range
    assert np.max(np.abs(fea.theta - jef.theta)) <= 1e-2 * np.ptp(jef.theta)
    np.testing.assert_allclose(fea.dp_min[:, -1], jef.dp_min[:, -1], rtol=1e-2)


def test_gnf_with_n_equal_one_is_the_superposition():
    """The outer Newton with a power law of n = 1 reproduces the Newtonian superposition."""
    fea = fibre_fem.FibreFEA(MPI.COMM_WORLD, radius_factor=2.0, sizes=COARSE_NEAR)
    line = _shear_line(0.05)
    theta0 = np.array([0.3])
    newt = fea.along_streamline(line, theta0=theta0, viscosity=817.0, stride=100)
    gnf = fea.along_streamline_gnf(line, rheology.PowerLaw(consistency=817.0, power_index=1.0),
                                   theta0=theta0, stride=100)
    # linear problem: SNES converges in one step to its tolerance; torque tolerance 1e-8
    np.testing.assert_allclose(gnf.theta, newt.theta, atol=1e-8)
    np.testing.assert_allclose(gnf.dp_min, newt.dp_min, rtol=1e-6)
    np.testing.assert_allclose(gnf.p_tip, newt.p_tip, rtol=1e-6, atol=1e-6 * 817.0)


def test_effective_domain_reference_fits():
    """Eqs. 7.7–7.9 as published (spec 07 §3 checks [DER])."""
    C_I = ed.interaction_coefficient(0.084, 6.0)
    assert C_I == pytest.approx(0.012834, abs=5e-7)            # Bay (D.56)
    assert ed.domain_factor_fit(C_I) == pytest.approx(4.08, abs=5e-3)
    assert ed.domain_factor_fit(0.0) == pytest.approx(5.35, abs=5e-3)
    np.testing.assert_allclose(ed.domain_factor_fit([0.005, 0.01, 0.02, 0.03, 0.04, 0.05]),
                               [4.82, 4.34, 3.48, 2.74, 2.07, 1.41], atol=5e-3)
    assert ed.stall_angle_fit(4.0) == pytest.approx(0.1272, abs=5e-5)
    assert ed.steady_angle_fit(C_I) == pytest.approx(0.1202, abs=5e-4)
    # the orientation Newton (planar, VST, D_r = 2 C_I γ̇) within 10 % of Eq. 7.8 (spec 07 §3)
    assert ed.steady_angle(C_I) == pytest.approx(ed.steady_angle_fit(C_I), rel=0.1)


def test_effective_domain_chain_reproduces_m_about_4():
    """The chain C_I → θ_FT → θ_s(m) (FEA) → m gives m ≈ 4 for C_I = 0.0128 (V9)."""
    res = ed.effective_domain(MPI.COMM_WORLD, sizes=COARSE_NEAR)
    # FEA stall angles against Eq. 7.7 at m = 3, 4: within 3 % (our values: −1.3 %, +1.6 %;
    # coarse vs fine mesh changes them by < 3e-4 relative; 7.7 is a fit of unknown residual)
    np.testing.assert_allclose(res["theta_s"][:2], res["theta_s_fit"][:2], rtol=3e-2)
    # the text rounds m = 4.08 to 4: |m − 4.08| < 0.1 is that rounding
    assert res["domain_factor"] == pytest.approx(4.08, abs=0.1)
    # with R = m a (the text's definition) the FEA fibre no longer stalls at m = 3
    fea = fibre_fem.FibreFEA(MPI.COMM_WORLD, radius_factor=3.0, sizes=COARSE_NEAR)
    assert ed.stall_angle(fea) is None


def test_effective_domain_errors():
    with pytest.raises(ValueError, match="at least two"):
        ed.match_domain_factor([4.0], [0.1], 0.1)
    with pytest.raises(ValueError, match="not reached"):
        ed.match_domain_factor([3.0, 4.0, 5.0], [0.2, 0.13, 0.05], 0.5)
    with pytest.raises(ValueError, match="radius_factor"):
        fibre_fem.FibreFEA(MPI.COMM_WORLD, radius_factor=0.5)


def test_homogeneous_streamline_reproduces_the_fibre_scene_orbit():
    """Constant L along a streamline: the FEA path equals the fibre scene's RK4 orbit.

    The fibre scene's simple shear v3 = γ̇ X2 is the macro flow u_y = γ̇ x in our frame
    (frames.to_fibre_plane); same superposition, same RK4 step → equal to rounding.
    """
    from fenicsvoid import kinematics
    from fenicsvoid.fibre import motion

    fea = fibre_fem.FibreFEA(MPI.COMM_WORLD, radius_factor=2.0, sizes=COARSE_NEAR)
    L_ss = kinematics.in_plane_gradient(kinematics.velocity_gradient("SS"))
    flow = af.LinearFlow(L_ss, ((1.0, 0.0), (0.0, 0.0)), 10.0)
    seeds = sl.seed_inlet(flow, 1, centreline=False)
    T = 10.0
    line = sl.sample(flow, seeds, sl.trace(flow, seeds.points, t_max=T), dt_out=0.1)[0]
    np.testing.assert_allclose(line.L, np.broadcast_to(L_ss, line.L.shape), atol=1e-15)
    hist = fea.along_streamline(line, theta0=[0.4], viscosity=1.0)
    dt = line.t[1] - line.t[0]

    def rate(phi):
        L_loc = kinematics.local_gradient(L_ss, orbits.planar_rotation(phi))
        return fea.sup.velocity(L_loc)[2], {}

    orb = motion.integrate(rate, 0.4, dt=dt, t_end=T, stall_tolerance=1e-12)
    np.testing.assert_allclose(orb.t, hist.t, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(hist.theta[0], orb.phi, atol=1e-12)
    # surface pressure at the end: the fibre module's own extremes of the superposed solution
    L_end = kinematics.local_gradient(L_ss, orbits.planar_rotation(orb.phi[-1]))
    ext = fea.problem.extremes(fea.sup.surface_pressure(L_end))
    assert hist.dp_min[0, -1] == pytest.approx(ext["min"], rel=1e-10)
    assert hist.dp_max[0, -1] == pytest.approx(ext["max"], rel=1e-10)


def test_shear_thinning_homogeneous_streamline_is_the_fibre_scene_run():
    """n = 0.5, constant L along a straight streamline: the shear-thinning FEA path (outer Newton
    at every RK4 stage, Newtonian-shifted warm start; measured 41 outer iterations for 17 stage
    solves over four steps, i.e. the predictor lands within one Newton step) equals the fibre
    scene's shear-thinning run with the same L, mesh and RK4 step (plain warm start) to solver
    tolerance; two steps here (four took 74 s on 2 ranks)."""
    from fenicsvoid import cases, kinematics
    from fenicsvoid.fibre import scene as fibre_scene

    case = cases.parse_case({
        "scene": "fibre", "title": "n = 0.5 reference",
        "particle": {"shape": "ellipse", "aspect_ratio": R_E, "semi_minor": 7e-6,
                     "orientation": [0.4, -math.pi / 2, 0.0]},
        "fluid": {"model": "power_law", "consistency": 1.0e4, "power_index": 0.5},
        "solver": {"domain_factor": 2.0, "h_tip": COARSE_NEAR.tip,
                   "h_surface": COARSE_NEAR.surface, "h_far": COARSE_NEAR.far,
                   "growth": COARSE_NEAR.growth},
        "time": {"t_end": 1.0, "dt": 0.5}, "output": {"figures": False}}, "<test>")
    ref = fibre_scene.run(case, MPI.COMM_WORLD)
    law = fibre_scene.setup(case).law.law          # the scene's power law (its regularisation)
    fea = fibre_fem.FibreFEA(MPI.COMM_WORLD, radius_factor=2.0, sizes=COARSE_NEAR,
                             semi_major=R_E * 7e-6)
    L_ss = kinematics.in_plane_gradient(kinematics.velocity_gradient("SS"))
    flow = af.LinearFlow(L_ss, ((1.0, 0.0), (0.0, 0.0)), 10.0)
    seeds = sl.seed_inlet(flow, 1, centreline=False)
    line = sl.sample(flow, seeds, sl.trace(flow, seeds.points, t_max=1.0), dt_out=0.1)[0]
    assert np.mean(line.gamma_dot) == pytest.approx(1.0, rel=1e-12)   # γ̇_ref = the scene's γ̇_c
    stride = int(round(0.5 / (line.t[1] - line.t[0])))                 # the scene's dt = 0.5
    hist = fea.along_streamline_gnf(line, law, theta0=[0.4], stride=stride)
    h = ref.data["history"]
    np.testing.assert_allclose(hist.t, h["t"], rtol=1e-12, atol=1e-12)
    # torque tolerance 1e-8 μ γ̇ a² on both runs: θ' agrees to ~1e-8, θ to ~1e-8 after the steps
    np.testing.assert_allclose(hist.theta[0], h["phi"], atol=1e-7)
    np.testing.assert_allclose(hist.theta_rate[0], h["phi_rate"], atol=1e-7)
    # surface pressures: the same converged fields (SNES rtol 1e-10) → relative 1e-6
    np.testing.assert_allclose(hist.p_min[0], h["p_min"], rtol=1e-6)
    np.testing.assert_allclose(hist.p_max[0], h["p_max"], rtol=1e-6)
    # and the law was really shear-thinning: θ' is close to the Newtonian one in 2D
    # (dissertation L4494–4512) but the pressure scale is not μ_ref γ̇ of a Newtonian fluid
    newt = fea.along_streamline(line, theta0=[0.4], viscosity=law.reference_viscosity(1.0),
                                stride=stride)
    assert np.max(np.abs(hist.p_min[0] - newt.p_min[0])) > 1e-2 * np.max(np.abs(newt.p_min))
