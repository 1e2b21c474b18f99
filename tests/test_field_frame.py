"""The field's frame (v1 = γ̇ x2) at the boundary: kinematics, the orientation scene, fiberoripy.

Reference values of fiberoripy 1.4.0 (https://github.com/nilsmeyerkit/fiberoripy), computed by

    solve_ivp(fiberoripy.orientation.integrate_ori_ode, (0, t_end), (I/3).ravel(),
              method="DOP853", rtol=1e-12, atol=1e-14,
              args=(L, lambda a: compute_closure(a, closure), ode, kwargs))

with ``L(t) = [[0, 1, 0], [0, 0, 0], [0, 0, 0]]`` (simple shear v1 = x2, 1/s), ξ = (r² − 1)/(r² + 1)
for r = 6; rows (a11, a12, a22, a33) at t = 1, 5, 20 s. When fiberoripy is installed (it is a pure
Python package; ``make install`` puts it in the venv) the same call is also made live.
"""

import math

from mpi4py import MPI

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from fenicsvoid import cases, kinematics
from fenicsvoid.orientation import closures, models, transient
from fenicsvoid.orientation import scene as orientation_scene

COMM = MPI.COMM_WORLD
XI = (6.0 ** 2 - 1) / (6.0 ** 2 + 1)
SHEAR = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])  # fiberoripy's
TIMES = [1.0, 5.0, 20.0]
FIBEROROPY = {  # (model, our closure, fiberoripy's closure, params): rows (a11, a12, a22, a33)
    ("FT", "IBOF", "IBOF", 0.01): [
        [0.4187596084533, 0.1496108228233, 0.2694818866144, 0.3117585049323],
        [0.7311283347708, 0.1119082603079, 0.06915083746923, 0.19972082776],
        [0.6908094636886, 0.05195422617113, 0.1033923785527, 0.2057981577587]],
    ("FT", "QDR", "QUADRATIC", 0.0): [  # Jeffery's equation: FT with C_I = 0
        [0.4919839485836, 0.2391175923071, 0.2507480815592, 0.2572679698572],
        [0.928672537127, 0.1395183953981, 0.02343073409827, 0.04789672877472],
        [0.4060434235285, 0.1757660435673, 0.2954842452865, 0.298472331185]],
}
STEADY_FT_IBOF = [0.6963913663619, 0.04712240497418, 0.1002131722136, 0.2033954614244]
"""fiberoripy's FT + IBOF (C_I = 0.01, r = 6) at t = 3000 s (|da/dt| < 1.1e-14)."""


def _rows(a):
    return np.stack([a[..., 0, 0], a[..., 0, 1], a[..., 1, 1], a[..., 2, 2]], axis=-1)


# --- kinematics ------------------------------------------------------------------------------

def test_the_field_frame_is_a_proper_rotation_of_the_dissertation_frame():
    R = kinematics.FIELD_ROTATION
    assert np.array_equal(R @ R.T, np.eye(3)) and np.linalg.det(R) == pytest.approx(1.0)
    L = kinematics.velocity_gradient("SS", 2.0, frame="field")
    assert np.array_equal(L, 2.0 * SHEAR)  # v1 = γ̇ x2
    # vorticity about −x3, as for v1 = γ̇ x2 (ω = curl v = −γ̇ e3); ½ curl v
    assert np.array_equal(kinematics.half_vorticity_vector(L), [0.0, 0.0, -1.0])
    # the flow axis carries the extension of SUA in either frame
    assert kinematics.velocity_gradient("SUA", 1.0, frame="field")[0, 0] == 2.0
    assert kinematics.velocity_gradient("SUA", 1.0)[2, 2] == 2.0


@pytest.mark.parametrize("flow", kinematics.FLOW_TYPES)
def test_every_named_flow_is_the_same_flow_in_both_frames(flow):
    diss = kinematics.velocity_gradient(flow, 1.5, 4.0)
    field = kinematics.velocity_gradient(flow, 1.5, 4.0, frame="field")
    assert np.array_equal(kinematics.from_frame(field, "field"), diss)
    assert np.array_equal(kinematics.to_frame(diss, "field"), field)
    # invariants: rates and the flow-type number do not depend on the frame
    assert kinematics.scalar_rate(field) == kinematics.scalar_rate(diss)
    assert kinematics.vorticity_rate(field) == kinematics.vorticity_rate(diss)


def test_frames_round_trip_vectors_and_tensors_exactly():
    rng = np.random.default_rng(3)
    T, v = rng.standard_normal((5, 3, 3)), rng.standard_normal((5, 3))
    for frame in kinematics.FRAMES:
        assert np.array_equal(kinematics.from_frame(kinematics.to_frame(T, frame), frame), T)
        assert np.array_equal(kinematics.from_frame(kinematics.to_frame(v, frame, order=1),
                                                    frame, order=1), v)
    R = kinematics.FIELD_ROTATION
    assert np.allclose(kinematics.to_frame(T, "field"), R @ T @ R.T, rtol=0, atol=0)
    with pytest.raises(ValueError, match="frame"):
        kinematics.to_frame(T, "lab")


# --- a fiberoripy-style call -----------------------------------------------------------------

@pytest.mark.parametrize("key", list(FIBEROROPY))
def test_a_fiberoripy_style_call_gives_fiberoripys_result(key):
    """Our transient with fiberoripy's L(t) (a callable, field frame), closure and ξ."""
    name, closure, _, c_i = key
    model = models.model(name, closures.closure(closure), shape_factor=XI, C_I=c_i)
    tr = transient.integrate(model, lambda t: SHEAR, np.eye(3) / 3, 20.0, rtol=1e-12,
                             atol=1e-14, steady_tol=None, t_eval=TIMES)
    # two DOP853 runs at rtol 1e-12 of the same ODE: agreement to ~1e-12 (measured 1.6e-13)
    assert np.abs(_rows(tr.a[:, 0]) - np.array(FIBEROROPY[key])).max() < 2e-12


def test_fiberoripy_itself_when_installed():
    fop = pytest.importorskip("fiberoripy.orientation",
                              reason="fiberoripy is not installed (make install adds it)")
    from fiberoripy.closures import compute_closure

    for (name, closure, theirs, c_i), rows in FIBEROROPY.items():
        ode = fop.folgar_tucker_ode if c_i > 0 else fop.jeffery_ode
        kwargs = {"xi": XI, "Ci": c_i} if c_i > 0 else {"xi": XI}
        sol = solve_ivp(fop.integrate_ori_ode, (0.0, 20.0), (np.eye(3) / 3).ravel(),
                        t_eval=TIMES, method="DOP853", rtol=1e-12, atol=1e-14,
                        args=(lambda t: SHEAR, lambda a, c=theirs: compute_closure(a, c), ode,
                              kwargs))
        live = _rows(sol.y.T.reshape(-1, 3, 3))
        assert np.abs(live - np.array(rows)).max() < 1e-11, (name, closure)


# --- the orientation scene with [flow] frame -------------------------------------------------

BASE = cases.bundled_folder() / "orientation_ft_shear.toml"


def _case(**flow):
    doc = cases.read_document(BASE)
    doc["flow"] = {**doc["flow"], **flow}
    return cases.parse_case(doc, BASE)


def _run(case):
    return orientation_scene.run(case, COMM).results


def test_the_scene_in_the_field_frame_reports_the_same_state_rotated():
    diss, field = _run(_case()), _run(_case(frame="field"))
    R = kinematics.FIELD_ROTATION
    a_d, a_f = np.array(diss["a_steady"]), np.array(field["a_steady"])
    assert np.array_equal(a_f, R @ a_d @ R.T)
    assert field["frame"] == "field" and diss["frame"] == "dissertation"
    assert field["eigenvalues"] == diss["eigenvalues"]
    assert field["angle_in_plane"] == diss["angle_in_plane"]
    # spec 06 §9 A1: for v1 = γ̇ x2 the FT steady state has a11 largest and a12 > 0
    assert np.argmax(np.diag(a_f)) == 0 and a_f[0, 1] > 0
    p = np.array(field["principal_direction"])
    assert p[0] > 0 and math.atan2(p[1], p[0]) == pytest.approx(field["angle_in_plane"],
                                                                abs=1e-15)


def test_fiberoripys_shear_pasted_as_a_custom_L_is_simple_shear():
    """The user who pastes fiberoripy's L with frame = "field" gets the SS result."""
    custom = _run(_case(type="custom", L=SHEAR.tolist(), frame="field"))
    named = _run(_case(frame="field"))
    assert np.allclose(custom["a_steady"], named["a_steady"], rtol=0, atol=1e-14)
    # and fiberoripy's long-time state, to the Newton tolerance
    model_rows = _rows(np.array(custom["a_steady"]))
    assert np.abs(model_rows - STEADY_FT_IBOF).max() < 1e-9
    # Without the key the tensor is the same (the models are covariant: a comes back in the
    # coordinates of L), but what depends on the frame is wrong: the in-plane angle is taken
    # in the (X2, X3) plane, where this flow has no flow axis (p3 = 0: the fold gives π/2).
    other = _run(_case(type="custom", L=SHEAR.tolist()))
    assert np.allclose(other["a_steady"], custom["a_steady"], rtol=0, atol=1e-13)
    a = np.array(custom["a_steady"])  # a13 = a23 = 0: the angle of the (x1, x2) block's axis
    assert custom["angle_in_plane"] == pytest.approx(0.5 * math.atan2(2 * a[0, 1],
                                                                      a[0, 0] - a[1, 1]),
                                                     rel=1e-12)
    assert other["angle_in_plane"] == pytest.approx(math.pi / 2, abs=1e-12)


def test_a_planar_initial_tensor_lies_in_the_flow_gradient_plane_of_its_frame():
    doc = cases.read_document(BASE)
    doc["flow"]["frame"] = "field"
    doc["orientation"].update(dimension=2, closure="QDR", initial=[[0.5, 0.0, 0.0], [0.0, 0.5, 0.0],
                                                     [0.0, 0.0, 0.0]])
    case = cases.parse_case(doc, BASE)  # (x1, x2): accepted
    res = _run(case)
    a = np.array(res["a_steady"])
    assert np.array_equal(a[2], np.zeros(3)) and a[0, 0] > a[1, 1] > 0
    doc["flow"]["frame"] = "dissertation"
    with pytest.raises(cases.CaseError, match="X2, X3"):
        cases.parse_case(doc, BASE)
    doc["flow"]["frame"] = "lab"
    with pytest.raises(cases.CaseError, match="frame"):
        cases.parse_case(doc, BASE)


# --- jeffery and fibre with [flow] frame -----------------------------------------------------

JEFFERY = cases.bundled_folder() / "jeffery_shear.toml"


def _jeffery(flow, particle):
    doc = cases.read_document(JEFFERY)
    doc["flow"] = {**doc["flow"], **flow}
    doc["particle"] = {k: v for k, v in doc.get("particle", {}).items()
                       if k not in ("orientation", "direction")} | particle
    doc.setdefault("output", {})["figures"] = False
    from fenicsvoid.jeffery import scene as jeffery_scene

    return jeffery_scene.run(cases.parse_case(doc, JEFFERY), COMM).results


def test_a_jeffery_orbit_in_the_field_frame_is_the_same_orbit():
    """fiberoripy's shear pasted with frame = "field" and a start along its gradient axis x2
    is the bundled shear from X2: the same period and tip pressures; directions rotated."""
    field = _jeffery({"type": "custom", "L": SHEAR.tolist(), "frame": "field"},
                     {"direction": [0.3, 1.0, 0.2]})
    # the same start in the dissertation frame: X = Rᵀ x
    p = kinematics.from_frame(np.array([0.3, 1.0, 0.2]), "field", order=1)
    diss = _jeffery({"type": "SS", "shear_rate": 1.0}, {"direction": p.tolist()})
    for key in ("period", "half_period", "p_tip_min", "p_tip_max", "p_surface_min"):
        assert field[key] == pytest.approx(diss[key], rel=1e-12, abs=1e-12), key
    R = kinematics.FIELD_ROTATION
    assert np.allclose(field["principal_direction"], R @ np.array(diss["principal_direction"]),
                       rtol=0, atol=1e-15)
    assert field["frame"] == "field" and diss["frame"] == "dissertation"
    # the stretching direction of v1 = γ̇ x2 is (1, 1, 0)/√2 in the field frame
    assert np.allclose(np.abs(field["principal_direction"]), [2 ** -0.5, 2 ** -0.5, 0.0],
                       atol=1e-12)


def test_a_planar_particle_lies_in_the_flow_gradient_plane_of_its_frame():
    doc = cases.read_document(JEFFERY)
    doc["flow"]["frame"] = "field"
    doc["particle"] = {"shape": "ellipse", "aspect_ratio": 6.0, "direction": [1.0, 0.0, 0.0]}
    cases.parse_case(doc, JEFFERY)  # along the field's flow axis x1: in the plane
    doc["particle"]["direction"] = [0.0, 0.0, 1.0]  # the field's vorticity axis
    with pytest.raises(cases.CaseError, match=r"\(x1, x2\) flow plane"):
        cases.parse_case(doc, JEFFERY)
