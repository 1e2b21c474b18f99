# SPDX-License-Identifier: MIT
"""Every flow type in every scene that reads ``[flow]``: jeffery, orientation, fibre (spec 05 §1).

Each case is a dict through :func:`fenicsvoid.cases.parse_case` and the scene's
``run(case, MPI.COMM_WORLD)``. The physics is checked per flow against references computed here
from the flow's own L (``L_ij = ∂v_i/∂x_j``, shear ``L32 = γ̇``: flow X3, gradient X2,
vorticity X1; :mod:`fenicsvoid.kinematics`), so a scene that ran a different flow than the case
asks for fails:

* jeffery: the period of the tumbling flows against (5.68)/(5.80), the stall angle and time of
  SUA/PST against spec 05 §2.3, the stall direction against the eigenvector of Ξ + κΓ, which
  for the irrotational UA is the stretching eigenvector of D; a general L against an
  independent integration of ``ṗ = Mp − (p·Mp)p``.
* orientation: the steady tensor has unit trace and zeroes the model's rate F(a) (evaluated
  here with a model built independently), with the symmetries of each flow.
* fibre: the FEA angular velocity against Jeffery's (5.13)/(B.15) at the FEA orientations, on
  coarse meshes (tolerances measured, reasons at the constants); 2D refuses flows out of the
  (X2, X3) plane.

Custom L equal to a named flow's L gives the named flow's results to rounding; TA and STA are
the deviatoric rest and SS with the full Γ's γ̇_c (spec 05 §1).
"""

import dataclasses
import functools
import math

from mpi4py import MPI

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from fenicsvoid import cases, kinematics
from fenicsvoid.fibre import scene as fibre_scene
from fenicsvoid.jeffery import scene as jeffery_scene
from fenicsvoid.orientation import closures, models
from fenicsvoid.orientation import scene as orientation_scene

COMM = MPI.COMM_WORLD
R_E = 6.0
KAPPA = (R_E**2 - 1) / (R_E**2 + 1)  # 35/37 (L2189)
START = (math.pi / 3, 11 * math.pi / 24, 0.0)  # out of plane, spec 05 §6 (Fig. 5.8c,d)
TRACE_FREE = ("SS", "SUA", "UA", "BA", "PST", "SBA")  # the named flows a custom L can equal
NON_PLANAR = ("SUA", "UA", "BA", "PST", "SBA")  # ε̇1 ≠ 0: a flow through the (X2, X3) plane
MIX_3D = [[0.2, 0.5, -0.1], [-0.3, -0.5, 0.4], [0.6, 0.2, 0.3]]  # rotation + strain, tr = 0
MIX_2D = [[0.0, 0.0, 0.0], [0.0, 0.4, -0.3], [0.0, 0.9, -0.4]]  # the same, in (X2, X3)
SHEAR_X1 = [[0.0, 1.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]  # v1 = γ̇ X2: not in the plane
PRINTED_4 = 0.5e-4  # half a unit in the last digit of a value printed with 4 decimals
TIMINGS = ("factor_time", "solve_time", "orbit_time", "tip_estimate_time")


def _named(flow_type, ratio=1.0):
    return {"type": flow_type, "shear_to_extension": ratio}


def _custom(L):
    return {"type": "custom", "L": [list(map(float, row)) for row in np.asarray(L)]}


def _deviatoric(flow):
    """The L a scene should see: the deviatoric velocity gradient of a flow table dict."""
    if flow["type"] == "custom":
        return kinematics.deviatoric(np.array(flow["L"]))
    return kinematics.velocity_gradient(flow["type"], 1.0, flow.get("shear_to_extension", 1.0),
                                        deviatoric=True)


def _jeffery_matrix(L, kappa=KAPPA):
    """``M = Ξ + κΓ`` (spec 05 §2.1 vector form ``ṗ = Mp − (p·Mp)p``)."""
    return kinematics.vorticity(L) + kappa * kinematics.rate_of_strain(L)


def _stable_eigenvector(M):
    lam, vec = np.linalg.eig(M)
    k = int(np.argmax(lam.real))
    assert abs(lam[k].imag) < 1e-12
    v = np.real(vec[:, k])
    return v / np.linalg.norm(v)


def _assert_same(a, b, *, rtol, atol=0.0, skip=(), where="result"):
    """Equal results: numbers to ``rtol``/``atol``, everything else exactly."""
    if isinstance(a, dict):
        assert set(a) == set(b), where
        for key in a:
            if key not in skip:
                _assert_same(a[key], b[key], rtol=rtol, atol=atol, where=f"{where}[{key}]")
    elif isinstance(a, str) or a is None or isinstance(a, bool):
        assert a == b, where
    else:
        np.testing.assert_allclose(np.asarray(a, dtype=float), np.asarray(b, dtype=float),
                                   rtol=rtol, atol=atol, err_msg=where)


# ------------------------------------------------------------------------------ jeffery


def _jeffery(flow, *, shape="spheroid", angles=START, t_end=12.0, n_steps=None):
    data = {"scene": "jeffery", "flow": flow,
            "particle": {"shape": shape, "aspect_ratio": R_E, "orientation": list(angles)},
            "time": {"t_end": t_end, **({"n_steps": n_steps} if n_steps else {})},
            "jeffery": {"optimise": False}, "output": {"figures": False}}
    return jeffery_scene.run(cases.parse_case(data), COMM)


@pytest.mark.parametrize("flow_type", ["UA", "BA", "TA"])
def test_jeffery_automatic_run_length_from_a_fixed_line(flow_type):
    """``t_end = 0`` from the default start along X2, which is on a fixed line of UA and BA
    (p = e2 is an eigenvector of Γ, Ξ = 0: ṗ = κ(Γp − (p·Γp)p) = 0) and at rest in TA (Γ = 0).

    The stall time is then 0, and the automatic run length is 10 units of strain (1 s at rest):
    the orientation must stay e2 to rounding over the whole run.
    """
    data = {"scene": "jeffery", "flow": _named(flow_type),
            "particle": {"aspect_ratio": R_E}, "jeffery": {"optimise": False},
            "output": {"figures": False}}
    run = jeffery_scene.run(cases.parse_case(data), COMM)
    t = run.data["history"]["t"]
    rate = kinematics.scalar_rate(_deviatoric(_named(flow_type)))
    assert t[-1] == pytest.approx(10.0 / rate if rate > 0 else 1.0, rel=1e-12)
    p = kinematics.direction(run.data["history"]["phi"], run.data["history"]["theta"])
    np.testing.assert_allclose(np.abs(p[:, 1]), 1.0, atol=1e-12)


def _period_5_80(L, kappa=KAPPA):
    """Full period ``4π/(kκγ̇)``, ``k = sqrt(1/κ² − D² − 1)``, ``D = (ε̇2 − ε̇3)/γ̇`` (5.74, 5.80)."""
    gamma = L[2, 1]
    D = (L[1, 1] - L[2, 2]) / gamma
    return 4 * math.pi / (math.sqrt(1 / kappa**2 - D**2 - 1) * kappa * gamma)


@pytest.mark.parametrize("flow_type, ratio", [("SS", 1.0), ("SBA", 1.0), ("SBA", 10.0),
                                              ("STA", 1.0), ("SUA", 10.0), ("PST", 10.0)])
def test_jeffery_tumbling_period(flow_type, ratio):
    """Tumbling flows: period (5.80); D = 0 (SS, SBA, STA) is (5.68), 38.7463 s at r_e = 6.

    SUA tumbles at γ̇/ε̇ > 8.75 and PST at > 2.92 (spec 05 §2.3), so both do at 10. The φ
    equation of the family is decoupled from θ, so the period holds from the tilted start.
    """
    flow = _named(flow_type, ratio)
    res = _jeffery(flow, n_steps=20).results
    assert res["regime"] == "tumbling" and res["stall_angle"] is None
    # closed form (5.80), evaluated in floating point on both sides
    assert res["period"] == pytest.approx(_period_5_80(_deviatoric(flow)), rel=1e-12)
    assert res["half_period"] == pytest.approx(0.5 * res["period"], rel=1e-12)
    if flow_type not in ("SUA", "PST"):
        assert res["period"] == pytest.approx(38.7463, abs=PRINTED_4)


@pytest.mark.parametrize("flow_type, stall_angle, stall_time", [("SUA", 1.5804, 4.012),
                                                                 ("PST", 1.6003, 10.129)])
def test_jeffery_sheared_extension_stalls_on_the_jeffery_eigenvector(flow_type, stall_angle,
                                                                      stall_time):
    """SUA/PST at γ̇/ε̇ = 1 from the start along X2: φ_s and t_s of spec 05 §2.3.

    t_s (|φ̇| < 1e-4 1/s) is printed to 1e-3 s; the stable direction is the eigenvector of
    ``Ξ + κΓ`` with the largest (real) eigenvalue (spec 05 §2.3), to rounding.
    """
    flow = _named(flow_type)
    res = _jeffery(flow, angles=(0.0, -math.pi / 2, 0.0), n_steps=20).results
    assert res["regime"] == "stall" and res["period"] is None
    assert res["stall_angle"] == pytest.approx(stall_angle, abs=PRINTED_4)
    assert res["stall_time"] == pytest.approx(stall_time, abs=0.5e-3)
    p_s = _stable_eigenvector(_jeffery_matrix(_deviatoric(flow)))
    assert abs(np.dot(res["stable_direction"], p_s)) == pytest.approx(1.0, abs=1e-12)


def test_jeffery_uniaxial_stalls_on_the_stretching_axis():
    """UA has no vorticity: the stall direction is D's stretching eigenvector X3, for any κ.

    From the tilted start the other components decay as exp(−3κε̇t): below 1e-14 at t = 12 s.
    """
    run = _jeffery(_named("UA"), n_steps=20)
    res = run.results
    rates, vectors = np.linalg.eigh(kinematics.rate_of_strain(_deviatoric(_named("UA"))))
    stretch = vectors[:, -1]
    assert rates[-1] > rates[-2]
    assert res["regime"] == "stall"
    assert abs(np.dot(res["stable_direction"], stretch)) == pytest.approx(1.0, abs=1e-12)
    p_end = kinematics.direction(run.data["history"]["phi"][-1], run.data["history"]["theta"][-1])
    assert abs(np.dot(p_end, stretch)) == pytest.approx(1.0, abs=1e-12)
    assert math.remainder(res["stall_angle"] - math.pi / 2, math.pi) == pytest.approx(0, abs=1e-12)


def test_jeffery_biaxial_flattens_into_the_stretching_plane():
    """BA: the two stretching eigenvalues of D are equal (X2, X3), a plane of fixed points.

    No single stable direction; φ keeps its start (Γ22 = Γ33 turns p in θ only) and
    p1 = cos θ decays as exp(−3κε̇t), to 1e-15 by 12 s; the closed form's θ carries rounding
    (cos θ = 6e-14 measured), hence 1e-12.
    """
    run = _jeffery(_named("BA"), n_steps=20)
    assert run.results["regime"] == "stall" and run.results["stable_direction"] is None
    np.testing.assert_allclose(run.data["history"]["phi"], START[0], atol=1e-14)
    assert abs(math.cos(run.data["history"]["theta"][-1])) < 1e-12


def test_jeffery_sta_is_ss_normalised_by_the_full_rate():
    """STA = SS + ε̇I: the same orbit and pressures, p̄ over γ̇_c = √7 (spec 05 §1, Table 5.3)."""
    ss, sta = _jeffery(_named("SS"), n_steps=20), _jeffery(_named("STA"), n_steps=20)
    assert sta.results["shear_rate_c"] == pytest.approx(math.sqrt(7.0), rel=1e-15)
    assert ss.results["shear_rate_c"] == 1.0
    for key in ("phi", "theta", "psi", "p_tip", "p_min", "p_max"):
        np.testing.assert_allclose(sta.data["history"][key], ss.data["history"][key],
                                   rtol=1e-12, atol=1e-12)
    for key in ("pbar_tip", "pbar_min", "pbar_max"):
        np.testing.assert_allclose(sta.data["history"][key] * math.sqrt(7.0),
                                   ss.data["history"][key],
                                   rtol=1e-12, atol=1e-12)
    assert any("STA is not trace-free" in n for n in sta.notes)


@pytest.mark.parametrize("flow_type", TRACE_FREE)
def test_jeffery_custom_equals_named(flow_type):
    named = _jeffery(_named(flow_type), n_steps=20)
    custom = _jeffery(_custom(kinematics.velocity_gradient(flow_type)), n_steps=20)
    # the same L array through the same code: equal but for rounding
    _assert_same(named.results, custom.results, rtol=1e-12, atol=1e-13)
    _assert_same(named.data["history"], custom.data["history"], rtol=1e-12, atol=1e-13)


def test_jeffery_custom_rotation_strain_mix_follows_the_ode():
    """A non-symmetric L with all components: p(t) against DOP853 on ṗ = Mp − (p·Mp)p here.

    M has one real eigenvalue above a complex pair, so it stalls on that eigenvector. The scene's
    RK4 at its default step (0.01/s) stays below 1e-9 over 12 s; the reference is DOP853 at
    rtol = atol = 1e-13.
    """
    run = _jeffery(_custom(MIX_3D))
    M = _jeffery_matrix(kinematics.deviatoric(np.array(MIX_3D)))

    def rhs(_, p):
        return M @ p - (p @ M @ p) * p

    t = run.data["history"]["t"]
    ref = solve_ivp(rhs, (0.0, t[-1]), kinematics.direction(START[0], START[1]),
                    method="DOP853", t_eval=t, rtol=1e-13, atol=1e-13)
    p = kinematics.direction(run.data["history"]["phi"], run.data["history"]["theta"])
    np.testing.assert_allclose(p, ref.y.T, atol=1e-9)
    assert run.results["regime"] == "stall"
    assert abs(np.dot(run.results["stable_direction"], _stable_eigenvector(M))) == pytest.approx(
        1.0, abs=1e-12)


@pytest.mark.parametrize("flow", [_named("SS"), _custom(MIX_2D)], ids=["SS", "custom"])
def test_jeffery_ellipse_period(flow):
    """2D ellipse in a planar flow: ``φ̇ = A + B cos(2φ + δ)`` (B.15), period ``2π/sqrt(A² − B²)``.

    A = Ξ3 and B = κ sqrt(Γ12² + ((Γ22 − Γ11)/2)²) of the (X2, X3) block.
    """
    L2 = _deviatoric(flow)[1:, 1:]
    G = kinematics.rate_of_strain(L2)
    A = 0.5 * (L2[1, 0] - L2[0, 1])
    B = KAPPA * math.hypot(G[0, 1], 0.5 * (G[1, 1] - G[0, 0]))
    res = _jeffery(flow, shape="ellipse", angles=(0.3, -math.pi / 2, 0.0), n_steps=20).results
    assert res["regime"] == "tumbling"
    assert res["period"] == pytest.approx(2 * math.pi / math.sqrt(A**2 - B**2), rel=1e-12)


# -------------------------------------------------------------------------- orientation

ORIENTATION = {"model": "FT", "closure": "IBOF", "C_I": 0.01, "aspect_ratio": R_E}
NEWTON_TOL = 1e-10  # the scene's default: ‖R‖₂ ≤ tol·max(γ̇, ω), R the 5 unknowns' residual
TA_INITIAL = [[0.2, 0.0, 0.0], [0.0, 0.3, 0.1], [0.0, 0.1, 0.5]]


def test_named_deviator_is_exact():
    """TA's deviator is 0 and STA's is SS exactly, for any γ̇/ε̇ (tr/3 of the full L is not)."""
    for ratio in (1.0, 3.0, 10.0):
        assert not np.any(kinematics.velocity_gradient("TA", 1.0, ratio, deviatoric=True))
        np.testing.assert_array_equal(kinematics.velocity_gradient("STA", 2.0, ratio,
                                                                   deviatoric=True),
                                      kinematics.velocity_gradient("SS", 2.0))
    full = kinematics.velocity_gradient("TA", 1.0, 10.0)
    assert np.any(kinematics.deviatoric(full))  # the rounding residue the flag avoids
    assert kinematics.is_planar(np.zeros((3, 3)))
    assert kinematics.is_planar(kinematics.velocity_gradient("SS"))
    assert not np.any(kinematics.is_planar(np.stack([kinematics.velocity_gradient(t)
                                                     for t in NON_PLANAR])))


def test_orientation_ta_is_rest_for_any_ratio():
    """TA at γ̇/ε̇ = 10: the deviator is exactly 0, so the flow is at rest (spec 06 §9 A2)."""
    data = {"scene": "orientation", "flow": _named("TA", 10.0),
            "orientation": dict(ORIENTATION, initial=TA_INITIAL), "output": {"figures": False}}
    res = orientation_scene.run(cases.parse_case(data), COMM).results
    assert res["shear_rate_c"] == 0.0 and res["newton_iterations"] == 0
    assert res["reason"] == "flow at rest: every a is a steady state"
    np.testing.assert_allclose(res["a_steady"], TA_INITIAL, atol=1e-15)


@functools.cache
def _orientation_run(key):
    name, dim = key
    flow = {"mix": _custom(MIX_3D), "mix2": _custom(MIX_2D)}.get(name) or _named(name)
    opts = dict(ORIENTATION, dimension=dim)
    if dim == 2:
        opts["closure"] = "HYB1"
    if flow["type"] == "TA":  # any tensor is steady: give a non-degenerate one
        opts["initial"] = TA_INITIAL
    data = {"scene": "orientation", "flow": flow, "orientation": opts,
            "output": {"figures": False}}
    return flow, orientation_scene.run(cases.parse_case(data), COMM)


def _independent_residual(flow, a, dim):
    """F(a) of FT with a model built here, and the Newton scale max(γ̇, ω) of its L."""
    closure = closures.closure("IBOF" if dim == 3 else "HYB1", dim=dim)
    model = models.model("FT", closure, C_I=0.01, aspect_ratio=R_E, dim=dim)
    L = _deviatoric(flow)
    L = kinematics.in_plane_gradient(L) if dim == 2 else L
    a = a if dim == 3 else a[1:, 1:]
    F = model.rate(a[None], L)[0]
    return F, max(kinematics.scalar_rate(L), kinematics.vorticity_rate(L))


@pytest.mark.parametrize("flow_key", [*kinematics.FLOW_TYPES, "mix"])
def test_orientation_steady_state(flow_key):
    """Unit trace, symmetric, 0 ≤ λ ≤ 1, F(a) = 0 (spec 06 §6), and each flow's symmetry.

    ‖F‖_F ≤ √3 ‖R‖₂ (F33 = −F11 − F22, off-diagonals twice) bounds the full rate by the
    Newton criterion. Stalling flows: the principal direction is near Jeffery's stable
    direction; FT's diffusion (C_I = 0.01) tilts it by 2.7e-3 rad (custom L) and 3e-3 (SUA,
    PST) measured, hence 1e-2.
    """
    flow, run = _orientation_run((flow_key, 3))
    res = run.results
    a = np.array(res["a_steady"])
    assert res["converged"] is True
    assert np.trace(a) == pytest.approx(1.0, abs=1e-13)
    np.testing.assert_allclose(a, a.T, atol=1e-15)
    lam = np.linalg.eigvalsh(a)
    assert lam.min() >= -1e-14 and lam.max() <= 1 + 1e-14
    F, scale = _independent_residual(flow, a, 3)
    assert np.linalg.norm(F) <= math.sqrt(3) * NEWTON_TOL * scale
    p = np.array(res["principal_direction"])
    L = _deviatoric(flow)
    if flow_key == "TA":  # L_dev = 0: every tensor is steady (spec 06 §9 A2)
        assert scale == 0.0 and not np.any(F)
        np.testing.assert_allclose(a, TA_INITIAL, atol=1e-15)
    elif flow_key == "UA":  # axisymmetric about the stretching axis X3
        assert abs(p[2]) == pytest.approx(1.0, abs=1e-12)
        assert a[0, 0] == pytest.approx(a[1, 1], abs=1e-12)
    elif flow_key == "BA":  # axisymmetric about the compression axis X1
        assert a[1, 1] == pytest.approx(a[2, 2], abs=1e-12)
        assert a[0, 0] < 0.1 * a[1, 1]
    elif flow_key in ("SUA", "PST", "mix"):
        p_s = _stable_eigenvector(_jeffery_matrix(L))
        assert math.acos(min(1.0, abs(np.dot(p, p_s)))) < 1e-2
    if flow_key in ("TA", "STA"):
        assert any("not trace-free: its deviatoric part is used" in n for n in run.notes)
    if flow_key == "STA":  # its deviator is SS
        np.testing.assert_allclose(a, _orientation_run(("SS", 3))[1].results["a_steady"],
                                   rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("flow_type", TRACE_FREE)
def test_orientation_custom_equals_named(flow_type):
    named = _orientation_run((flow_type, 3))[1]
    data = {"scene": "orientation", "flow": _custom(kinematics.velocity_gradient(flow_type)),
            "orientation": dict(ORIENTATION, dimension=3), "output": {"figures": False}}
    custom = orientation_scene.run(cases.parse_case(data), COMM)
    _assert_same(named.results, custom.results, rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("flow_key", ["SS", "mix2"])
def test_orientation_planar_steady_state(flow_key):
    flow, run = _orientation_run((flow_key, 2))
    a = np.array(run.results["a_steady"])
    assert run.results["converged"] is True and not np.any(a[0]) and not np.any(a[:, 0])
    assert np.trace(a) == pytest.approx(1.0, abs=1e-13)
    F, scale = _independent_residual(flow, a, 2)
    # 2 unknowns (a11, a12 of the plane): ‖F‖_F ≤ √3 ‖R‖₂ as in 3D (F22 = −F11)
    assert np.linalg.norm(F) <= math.sqrt(3) * NEWTON_TOL * scale


# -------------------------------------------------------------------------------- fibre

# 2D: r_e = 6 ellipse in a disk R = 10a, 6.5k DOFs (about a second on 2 ranks). Measured
# max_t |φ̇ − φ̇_J| / max_t |φ̇_J| = 2.1e-3 (SS) and 3.3e-3 (MIX_2D); it falls to 5.8e-4 /
# 1.0e-3 at R = 20a and 2.5e-4 / 4.1e-4 at 40a but not with a finer mesh at R = 10a (2.0e-3 /
# 3.2e-3 at half the sizes): the 2D confinement O((a/R)²) sets it. Bound: 1.5× the larger.
FIBRE_2D = {"domain_factor": 10.0, "h_tip": 0.2, "h_surface": 0.5, "h_far": 3.0, "growth": 0.5}
RATE_TOL_2D = 5e-3
PHI0_2D = 0.3
# 3D: r_e = 2 spheroid in a ball R = 4a, 12k DOFs (a few seconds on 2 ranks). Measured
# max_t ‖Ψ̇ − Ψ̇_J‖ / max_t ‖Ψ̇_J‖ = 2.7e-2 (SUA) and 1.6e-2 (MIX_3D), halved at R = 6a (1.4e-2 /
# 7.8e-3, 27k DOFs): confinement O((a/R)³) dominates. Bound 1.5× the larger (the gmsh versions
# of Debian 12 and 13 mesh the 3D ball differently, tests/test_fibre_scene.py).
FIBRE_3D = {"domain_factor": 4.0, "h_tip": 0.2, "h_surface": 0.5, "h_far": 2.0, "growth": 0.6}
RATE_TOL_3D = 4e-2
R_E_3D = 2.0
# Two runs of the same mesh and matrix: parallel MUMPS sums in a run-dependent order; measured
# differences ~1e-13 relative.
SAME_RUN = 1e-10


def _fibre_case(flow, dim, *, p0=0.0):
    particle = ({"shape": "ellipse", "aspect_ratio": R_E, "semi_minor": 1e-5,
                 "orientation": [PHI0_2D, -math.pi / 2, 0.0]} if dim == 2 else
                {"shape": "spheroid", "aspect_ratio": R_E_3D, "semi_minor": 1e-5,
                 "orientation": list(START)})
    return {"scene": "fibre", "flow": flow, "particle": particle,
            "fluid": {"model": "newtonian", "viscosity": 2.0, "reference_pressure": p0},
            "solver": FIBRE_2D if dim == 2 else FIBRE_3D,
            "time": {"t_end": 2.0, "n_steps": 4}, "output": {"figures": False}}


@functools.cache
def _fibre_run(key):
    name, dim = key
    flow = {"mix2": _custom(MIX_2D), "mix": _custom(MIX_3D),
            "custom-SS": _custom(kinematics.velocity_gradient("SS"))}.get(name) or _named(name)
    return flow, fibre_scene.run(cases.parse_case(_fibre_case(flow, dim, p0=1e5)), COMM)


def _planar_rate(L, phi, kappa=KAPPA):
    """(B.15) in the (y1, y2) = (X2, X3) plane: ``φ̇ = Ξ3 + κ(½(Γ22 − Γ11) sin 2φ + Γ12 cos 2φ)``."""
    L2 = L[1:, 1:]
    G = kinematics.rate_of_strain(L2)
    xi3 = 0.5 * (L2[1, 0] - L2[0, 1])
    return xi3 + kappa * (0.5 * (G[1, 1] - G[0, 0]) * np.sin(2 * phi) + G[0, 1] * np.cos(2 * phi))


def _spheroid_rate(L, Z, kappa):
    """(5.13) for a spheroid: ``Ψ̇ = Ξ_vec(L_loc) + (0, −κΓ31, κΓ12)`` of ``L_loc = Zᵀ L Z``."""
    L_loc = kinematics.local_gradient(L, Z)
    G = kinematics.rate_of_strain(L_loc)
    extra = np.stack([np.zeros(len(Z)), -kappa * G[:, 2, 0], kappa * G[:, 0, 1]], axis=-1)
    return kinematics.half_vorticity_vector(L_loc) + extra


@pytest.mark.parametrize("name", ["SS", "mix2"])
def test_fibre_2d_rotation_rate_against_jeffery(name):
    flow, run = _fibre_run((name, 2))
    h = run.data["history"]
    L = _deviatoric(flow)
    jeffery = _planar_rate(L, h["phi"])
    diff = np.max(np.abs(h["phi_rate"] - jeffery)) / np.max(np.abs(jeffery))
    assert diff < RATE_TOL_2D
    assert run.results["jeffery_rate_difference"] == pytest.approx(diff, rel=1e-6)
    if name != "SS":  # the bound tells the flows apart: simple shear's rate is far off
        shear = _planar_rate(kinematics.velocity_gradient("SS"), h["phi"])
        assert np.max(np.abs(h["phi_rate"] - shear)) / np.max(np.abs(jeffery)) > 100 * diff


def test_fibre_2d_custom_equals_named():
    _, named = _fibre_run(("SS", 2))
    _, custom = _fibre_run(("custom-SS", 2))
    _assert_same(named.results, custom.results, rtol=SAME_RUN, atol=1e-12, skip=TIMINGS)
    _assert_same(named.data["history"], custom.data["history"], rtol=SAME_RUN, atol=1e-12)


def test_fibre_2d_sta_is_ss_normalised_by_the_full_rate():
    """STA drives the FEA by its deviator SS; γ̇_c = √7 of the full Γ scales p̄ (spec 05 §1)."""
    _, ss = _fibre_run(("custom-SS", 2))
    _, sta = _fibre_run(("STA", 2))
    assert sta.results["shear_rate_c"] == pytest.approx(math.sqrt(7.0), rel=1e-15)
    for key in ("phi", "phi_rate", "p_tip", "p_min", "p_max", "jeffery_phi_rate"):
        np.testing.assert_allclose(sta.data["history"][key], ss.data["history"][key],
                                   rtol=SAME_RUN, atol=1e-12)
    for key in ("pbar_tip", "pbar_min", "pbar_max"):
        np.testing.assert_allclose(sta.data["history"][key] * math.sqrt(7.0),
                                   ss.data["history"][key],
                                   rtol=SAME_RUN, atol=1e-12)
    assert sta.results["jeffery_rate_difference"] == pytest.approx(
        ss.results["jeffery_rate_difference"], rel=1e-6)


def test_fibre_2d_ta_is_rest():
    """TA = ε̇I: its deviator is 0, so the ellipse stays and p = p0 (γ̇_c = √6 ε̇ of the full Γ)."""
    _, run = _fibre_run(("TA", 2))
    res, h = run.results, run.data["history"]
    assert res["shear_rate_c"] == pytest.approx(math.sqrt(6.0), rel=1e-15)
    assert not np.any(h["phi_rate"]) and np.all(h["phi"] == PHI0_2D)
    assert res["p_surface_min"] == res["p_surface_max"] == 1e5
    assert res["stall_time"] == 0.0 and res["stall_angle"] == PHI0_2D
    assert res["jeffery_rate_difference"] == 0.0 and res["period"] is None
    assert any("at rest" in n for n in run.notes)


@pytest.mark.parametrize("flow", [_named(t) for t in NON_PLANAR] + [_custom(SHEAR_X1)],
                         ids=[*NON_PLANAR, "custom"])
def test_fibre_2d_refuses_a_flow_out_of_the_plane(flow):
    """The 2D ellipse lies in (X2, X3): a flow with X1 components is refused before any mesh."""
    L = _deviatoric(flow)
    i, j = next((i, j) for i in range(3) for j in range(3) if (i == 0 or j == 0) and L[i, j])
    key = "L" if flow["type"] == "custom" else "type"
    with pytest.raises(ValueError, match=rf"\[flow\] {key}: expected a flow in the \(X2, X3\) "
                       rf"plane.*found .* L{i + 1}{j + 1} = {L[i, j]:g} "):
        fibre_scene.run(cases.parse_case(_fibre_case(flow, 2)), COMM)


def test_fibre_scene_refuses_a_non_planar_2d_flow_without_the_case_rule():
    """The scene's own check (second line of defence): a case built past the case rules."""
    case = cases.parse_case(_fibre_case(_named("PST"), 3))
    particle = dataclasses.replace(case.particle, shape="ellipse", orientation=(0.0, 0.0, 0.0))
    case = dataclasses.replace(case, tables=dict(case.tables, particle=particle))
    with pytest.raises(ValueError, match=r"\[flow\] type: expected a flow in the \(X2, X3\) "
                       r"plane.*found type = 'PST' with L11 = -1 1/s"):
        fibre_scene.run(case, COMM)


@pytest.mark.parametrize("dim", [2, 3])
def test_fibre_refuses_a_rigid_rotation(dim):
    """Γ = 0 leaves no γ̇_c to scale by (a rigid rotation turns the particle with the fluid)."""
    rotation = [[0.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]
    with pytest.raises(ValueError, match=r"\[flow\] L: expected a flow with a rate of strain"):
        fibre_scene.run(cases.parse_case(_fibre_case(_custom(rotation), dim)), COMM)


@pytest.mark.parametrize("name", ["SUA", "mix"])
def test_fibre_3d_angular_velocity_against_jeffery(name):
    """SUA (ε̇1 ≠ 0, stalls) and a general L: the FEA Ψ̇ against (5.13) at the FEA orientations."""
    flow, run = _fibre_run((name, 3))
    h = run.data["history"]
    Z = kinematics.rotation_matrix(h["phi"], h["theta"], h["psi"])
    kappa = (R_E_3D**2 - 1) / (R_E_3D**2 + 1)
    omega = np.column_stack([h["omega1"], h["omega2"], h["omega3"]])
    jeffery = _spheroid_rate(_deviatoric(flow), Z, kappa)
    amplitude = np.max(np.linalg.norm(jeffery, axis=1))
    diff = np.max(np.linalg.norm(omega - jeffery, axis=1)) / amplitude
    assert diff < RATE_TOL_3D
    assert run.results["jeffery_rate_difference"] == pytest.approx(diff, rel=1e-6)
    shear = _spheroid_rate(kinematics.velocity_gradient("SS"), Z, kappa)
    assert np.max(np.linalg.norm(omega - shear, axis=1)) / amplitude > 10 * diff
