# SPDX-License-Identifier: MIT
"""Batched Newton steady state and time integration of orientation models (spec 06 §6, §7, §10)."""

import numpy as np
import pytest

from fenicsvoid.orientation import closures, models, newton, transient
from fenicsvoid.orientation.newton import from_paper_frame, steady_state

SHEAR = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])  # v1 = γ̇ x2, γ̇ = 1
# mixed shear/elongation of case study 2, L2 (γ̇/ε̇ = 10)
MIXED = np.array([[-0.1, 1.0, 0.0], [0.0, 0.1, 0.0], [0.0, 0.0, 0.0]])
CASE2_GUESS = from_paper_frame([[0.35, 0.0, 0.0], [0.0, 0.55, 0.10], [0.0, 0.10, 0.10]])
# |a_NR − a_ivp| ≤ ‖J⁻¹‖·‖R(a_ivp)‖ with ‖J⁻¹‖ ≲ 1/(0.06 γ̇) here: an event at ‖R‖ = 1e-11
# bounds the transient's distance to the root by ~2e-10, well inside the 1e-8 of the issue
IVP_STEADY = 1e-11


def ft(closure="IBOF", C_I=0.01, **kw):
    return models.model("FT", closures.closure(closure), C_I=C_I, **kw)


def test_ft_ibof_simple_shear_root_matches_the_spec_prototype():
    """Spec 06 §2.9 [derived]: a11 ≈ 0.7769, a12 ≈ 0.0862, a22 ≈ 0.0754, a13 = a23 = 0."""
    res = steady_state(ft(), SHEAR, CASE2_GUESS)
    assert res.all_converged and res.guess[0] == "given"
    a = res.a[0]
    np.testing.assert_allclose([a[0, 0], a[0, 1], a[1, 1]], [0.7769, 0.0862, 0.0754], atol=1e-4)
    assert abs(a[0, 2]) < 1e-14 and abs(a[1, 2]) < 1e-14
    assert res.iterations[0] <= 8  # spec 06 §10 item 7 (weak anchor)
    assert res.residual_norm[0] <= 1e-10
    assert res.growth_rate[0] < 0  # the root a transient reaches


@pytest.mark.parametrize(("name", "closure", "params", "L"), [
    ("FT", "IBOF", {"C_I": 0.01}, SHEAR),
    ("FT", "NAT1", {"C_I": 0.01}, MIXED),
    ("RSC", "ORF", {"C_I": 0.01, "k": 0.1}, SHEAR),
    ("iARD-RPR", "VST", {"C_I": 0.0165, "C_M": 0.999, "alpha_R": 0.965}, MIXED),
    ("pARD", "NAT2", {"C_I": 0.0169, "Omega": 0.9868}, SHEAR),
])
def test_newton_equals_the_long_time_solve_ivp_state(name, closure, params, L):
    model = models.model(name, closures.closure(closure), **params)
    res = steady_state(model, L, CASE2_GUESS)
    assert res.all_converged
    a_ref, t_ss = transient.long_time_state(model, L, CASE2_GUESS, 2e4, steady_tol=IVP_STEADY)
    assert np.abs(res.a - a_ref).max() < 1e-8
    assert res.growth_rate[0] < 0


@pytest.mark.parametrize("L", [SHEAR, MIXED], ids=["SS", "mixed"])
@pytest.mark.parametrize("closure", ["IBOF", "ORF"])
def test_srf_rsc_rpr_and_ard_rsc_share_the_base_root(closure, L):
    """Spec 06 §2.9 / §10 item 5: exact equalities of the roots."""
    cl = closures.closure(closure)
    base = steady_state(models.model("FT", cl, C_I=0.01), L, CASE2_GUESS)
    for name, params in [("SRF", {"C_I": 0.01, "k": 0.1}), ("RSC", {"C_I": 0.01, "k": 0.1}),
                         ("RPR", {"C_I": 0.01, "alpha_R": 0.9}),
                         ("ARD-RSC", {"b": (0.01, 0, 0, 0, 0), "k": 0.1})]:
        res = steady_state(models.model(name, cl, **params), L, CASE2_GUESS)
        assert res.all_converged, name
        assert np.abs(res.a - base.a).max() < 1e-8, name
    for name, params in [("pARD", {"C_I": 0.027, "Omega": 0.95}),
                         ("iARD", {"C_I": 0.063, "C_M": 0.995})]:
        ref = steady_state(models.model(name, cl, **params), L, CASE2_GUESS)
        for variant, extra in [(f"{name}-RSC", {"k": 0.3}), (f"{name}-RPR", {"alpha_R": 0.7})]:
            res = steady_state(models.model(variant, cl, **params, **extra), L, CASE2_GUESS)
            assert res.all_converged and np.abs(res.a - ref.a).max() < 1e-8, variant


def test_rpr_with_beta_keeps_the_base_root_as_a_root():
    cl = closures.closure("IBOF")
    base = steady_state(models.model("FT", cl, C_I=0.01), SHEAR, CASE2_GUESS)
    rpr = models.model("RPR", cl, C_I=0.01, alpha_R=0.9, beta_R=0.5)
    # F^X = 0 ⇒ λ̇ = 0 ⇒ λ̇^IOK = 0: the RPR residual is O(‖F^X‖) at the base root
    f_base = np.abs(models.model("FT", cl, C_I=0.01).rate(base.a, SHEAR)).max()
    assert np.abs(rpr.rate(base.a, SHEAR)).max() <= 4 * f_base + 1e-15


def test_hl2_has_the_two_published_steady_states():
    """Spec 06 §8: Newton from the case-2 guess gives (0.6103, 0.0206); the long time
    integration ends at (0.5759, 0.0467) (flow component, shear component). The first root is
    unstable out of the shear plane (growth rate > 0): a transient started with the code's
    1e-10 off-diagonals leaves it, which is the 'sudden transition' of Fig. 6.4."""
    model = ft("HL2")
    res = steady_state(model, SHEAR, CASE2_GUESS)
    assert res.all_converged
    np.testing.assert_allclose([res.a[0, 0, 0], res.a[0, 0, 1]], [0.6103, 0.0206], atol=5e-5)
    assert res.growth_rate[0] > 0.05
    start = CASE2_GUESS + 1e-10 * (np.ones((3, 3)) - np.eye(3)) * np.array(
        [[0, 0, 1], [0, 0, 1], [1, 1, 0]])
    a_rk, t_ss = transient.long_time_state(model, SHEAR, start, 6000.0)
    np.testing.assert_allclose([a_rk[0, 0, 0], a_rk[0, 0, 1]], [0.5759, 0.0467], atol=5e-5)
    assert t_ss > 100.0  # after the plateau
    second = steady_state(model, SHEAR, a_rk)
    assert second.all_converged and second.growth_rate[0] < 0
    assert np.abs(second.a - a_rk).max() < 1e-6


def test_convergence_is_quadratic():
    res = steady_state(ft("NAT1"), MIXED, CASE2_GUESS)
    r = res.residual_history[:, 0]
    r = r[np.isfinite(r)]
    assert res.iterations[0] <= 8 and r[-1] < 1e-10
    # e_{k+1}/e_k² once in the quadratic basin, above the rounding floor ~1e-15
    keep = (r[1:-1] < 1e-2) & (r[2:] > 1e-13)
    ratios = r[2:][keep] / r[1:-1][keep] ** 2
    assert ratios.size >= 2 and np.all(ratios < 50.0)


# Table 6.16 flows as printed (L12 = γ̇ is v1 = γ̇ x2), made traceless (spec 06 §9 A2), with the
# printed diagonal guesses; FT, C_I = 0.01, NAT1 as in the code
def _flow(kind, ratio):
    e = 1.0 / ratio
    L = {"SS": [[0, 1, 0], [0, 0, 0], [0, 0, 0]],
         "SUA": [[-e, 1, 0], [0, e, 0], [0, 0, 2 * e]],
         "UA": [[2 * e, 0, 0], [0, -e, 0], [0, 0, -e]],
         "BA": [[e, 0, 0], [0, e, 0], [0, 0, -2 * e]],
         "PST": [[-e, 1, 0], [0, e, 0], [0, 0, 0]],
         "SBA": [[e, 1, 0], [0, e, 0], [0, 0, -2 * e]],
         "TA": [[e, 0, 0], [0, e, 0], [0, 0, e]],
         "STA": [[e, 1, 0], [0, e, 0], [0, 0, e]]}[kind]
    L = np.array(L, dtype=float)
    return L - np.trace(L) / 3 * np.eye(3)


TABLE_6_16 = [
    ("SS", 1, (0.35, 0.55, 0.10)), ("SUA", 1, (0.70, 0.20, 0.10)),
    ("SUA", 10, (0.70, 0.20, 0.10)), ("UA", 1, (0.10, 0.10, 0.80)),
    ("BA", 1, (0.40, 0.40, 0.20)), ("PST", 10, (0.70, 0.20, 0.10)),
    ("PST", 1, (0.70, 0.20, 0.10)), ("SBA", 2, (0.20, 0.70, 0.10)),
    ("SBA", 5, (0.20, 0.70, 0.10)), ("TA", 1, (0.40, 0.40, 0.20)),
    ("STA", 2, (0.40, 0.40, 0.20)), ("STA", 5, (0.40, 0.40, 0.20)),
]


@pytest.mark.parametrize("closure", ["NAT1", "IBOF"])
def test_table_6_16_flows_and_guesses_converge_to_physical_stable_roots(closure):
    Ls = np.array([_flow(kind, ratio) for kind, ratio, _ in TABLE_6_16])
    guesses = np.array([np.diag(g) for _, _, g in TABLE_6_16])
    res = steady_state(ft(closure), Ls, guesses)
    assert res.all_converged, res.reason[~res.converged]
    lam = np.linalg.eigvalsh(res.a)
    assert lam.min() >= -1e-8 and lam.max() <= 1 + 1e-8
    rest = np.array([kind == "TA" for kind, _, _ in TABLE_6_16])
    assert "flow at rest" in res.reason[rest][0] and res.iterations[rest][0] == 0
    assert np.all(res.growth_rate[~rest] < 0)
    # batch = loop (spec 06 §10 item 11)
    for i in (0, 4, 7):
        one = steady_state(ft(closure), Ls[i], guesses[i])
        np.testing.assert_allclose(one.a[0], res.a[i], atol=1e-12)


def test_hard_states_near_isotropic_uniaxial_strong_elongation_and_large_C_I():
    UA = _flow("UA", 1)
    # exactly uniaxial: a = e1e1 is an exact steady state of Jeffery + QDR (spec 06 §10 item 4)
    e11 = np.diag([1.0, 0.0, 0.0])
    jq = models.model("Jeffery", closures.closure("QDR"))
    assert np.abs(jq.rate(e11[None], UA)).max() == 0.0
    res = steady_state(jq, UA, np.diag([0.9, 0.06, 0.04]))
    assert res.all_converged and res.a[0, 0, 0] == pytest.approx(1.0, abs=1e-8)
    # IBOF: approximately uniaxial (a1111 = 1.0003 at a = e1e1), strong elongation, C_I → 0
    res = steady_state(ft("IBOF", C_I=1e-4), UA, np.diag([0.9, 0.06, 0.04]))
    assert res.all_converged and res.a[0, 0, 0] > 0.99
    # near-isotropic guess, and large C_I (near-isotropic root)
    iso = np.eye(3) / 3 + 1e-9 * np.diag([1, -1, 0])
    for C_I in (0.01, 0.5, 5.0):
        res = steady_state(ft("IBOF", C_I=C_I), SHEAR, iso)
        assert res.all_converged, res.reason
    assert np.abs(res.a[0] - np.eye(3) / 3).max() < 0.02
    # eigen-based closure and model from the exactly isotropic guess (moved off degeneracy)
    res = steady_state(models.model("RSC", closures.closure("ORF"), C_I=0.01, k=0.1), SHEAR,
                       "isotropic")
    assert res.all_converged


def test_planar_models_converge_and_match_time_integration():
    L2 = SHEAR[:2, :2]
    for name in ("LIN", "HYB1", "QDR"):
        model = models.model("FT", closures.closure(name, dim=2), C_I=0.01, dim=2,
                             aspect_ratio=6.0)
        res = steady_state(model, L2)
        assert res.all_converged and res.x.shape == (1, 2) and res.growth_rate[0] < 0
    # the planar FT decays slowly (rate ~4C_Iγ̇): start the reference near the root
    a_ref, _ = transient.long_time_state(model, L2, 0.9 * res.a[0] + 0.05 * np.eye(2), 1e4,
                                         steady_tol=1e-11)
    assert np.abs(res.a - a_ref).max() < 1e-8


def test_random_physical_guesses_all_reach_the_root():
    rng = np.random.default_rng(2024)
    lam = rng.dirichlet(np.ones(3), size=200)
    q, _ = np.linalg.qr(rng.normal(size=(200, 3, 3)))
    a0 = np.einsum("nij,nj,nkj->nik", q, lam, q)
    res = steady_state(ft("IBOF"), SHEAR, a0)
    assert res.all_converged
    ref = steady_state(ft("IBOF"), SHEAR, CASE2_GUESS).a[0]
    assert np.abs(res.a - ref).max() < 1e-9


def test_root_is_covariant_under_rotation():
    rng = np.random.default_rng(3)
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    model = ft("IBOF")
    res = steady_state(model, MIXED, CASE2_GUESS)
    rot = steady_state(model, Q @ MIXED @ Q.T, Q @ CASE2_GUESS @ Q.T)
    np.testing.assert_allclose(rot.a[0], Q @ res.a[0] @ Q.T, atol=1e-10)


def test_finite_difference_jacobian_reaches_the_same_root():
    model = ft("NAT1")
    exact = steady_state(model, MIXED, CASE2_GUESS)
    fd = steady_state(model, MIXED, CASE2_GUESS, jacobian="fd")
    assert fd.all_converged and np.abs(fd.a - exact.a).max() < 1e-10


def test_failures_are_reported_per_point_with_reasons():
    model = ft("IBOF")
    Ls = np.array([SHEAR, MIXED])
    res = steady_state(model, Ls, CASE2_GUESS, max_iter=1, retries=False)
    assert res.status.tolist() == ["maxiter", "maxiter"] and not res.converged.any()
    assert "iteration cap" in res.reason[0] and "given guess" in res.reason[0]
    with pytest.raises(RuntimeError, match="failed at 2 of 2 points"):
        res.raise_on_failure()
    # ISO has a single, non-physical root in shear: every retry fails and says why
    iso = steady_state(models.model("FT", closures.closure("ISO"), C_I=0.01), SHEAR)
    assert iso.status[0] == "nonphysical"
    for name in newton.GUESSES:
        assert name.replace("given", "given guess") in iso.reason[0]
    # retries rescue points the given guess cannot
    bad = np.diag([1.6, -0.3, -0.3])
    res = steady_state(model, SHEAR, bad)
    assert res.all_converged


def test_flow_at_rest_returns_the_guess():
    res = steady_state(ft("IBOF"), np.zeros((3, 3)), CASE2_GUESS)
    assert res.all_converged and res.iterations[0] == 0
    assert "flow at rest" in res.reason[0]
    np.testing.assert_allclose(res.a[0], CASE2_GUESS, atol=1e-5)


def test_an_empty_batch_gives_empty_results():
    """A rank's share of a field split over MPI ranks can be empty (N = 1 on 2 ranks)."""
    res = steady_state(ft("IBOF"), np.zeros((0, 3, 3)) + SHEAR)
    assert res.a.shape == (0, 3, 3) and res.converged.shape == (0,)
    assert res.iterations.shape == (0,) and res.residual_history.shape[1] == 0
    one = steady_state(ft("IBOF"), SHEAR[None])
    assert one.all_converged and one.a.shape == (1, 3, 3)


def test_jeffery_vector_newton_equals_the_top_eigenvector():
    """Spec 06 §10 item 3: UA gives e1; Newton on (p2, p3) agrees with the closed form."""
    p_ua = newton.jeffery_direction(_flow("UA", 1), 1.0)[0]
    np.testing.assert_allclose(np.abs(p_ua), [1, 0, 0], atol=1e-14)
    L = MIXED  # κ = 1: B = L has the real in-plane eigenvalues ±0.1
    p_ref = newton.jeffery_direction(L, 1.0)[0]
    p_ref = p_ref * np.sign(p_ref[0])
    p, it = newton.jeffery_vector_steady(L, 1.0, p_ref + 0.05 * np.array([0, 1, 0]))
    np.testing.assert_allclose(p, p_ref, atol=1e-12)
    assert it <= 8


def test_invalid_arguments():
    model = ft("IBOF")
    with pytest.raises(ValueError, match="a0: expected unit trace"):
        steady_state(model, SHEAR, np.eye(3))
    with pytest.raises(ValueError, match="jacobian"):
        steady_state(model, SHEAR, jacobian="broyden")
    with pytest.raises(ValueError, match="L: expected"):
        steady_state(model, np.zeros((2, 2)))
    with pytest.raises(ValueError, match="dt"):
        transient.rk4(model, SHEAR, CASE2_GUESS, 1.0)


def test_rk4_and_dop853_agree_and_preserve_trace():
    model = ft("IBOF")
    rk = transient.rk4(model, SHEAR, CASE2_GUESS, 20.0, dt=0.25)
    ivp = transient.integrate(model, SHEAR, CASE2_GUESS, 20.0, steady_tol=None,
                              t_eval=np.array([20.0]))
    # RK4 global error ~ C (γ̇ dt)^4 ≈ 4e-3 C
    assert np.abs(rk.a[-1] - ivp.a[-1]).max() < 1e-4
    np.testing.assert_allclose(np.trace(rk.a, axis1=-2, axis2=-1), 1.0, atol=1e-14)
    assert not rk.steady and "t_end" in rk.message
    half = transient.rk4(model, SHEAR, CASE2_GUESS, 20.0, dt=0.5)
    err1 = np.abs(half.a[-1] - ivp.a[-1]).max()
    err2 = np.abs(rk.a[-1] - ivp.a[-1]).max()
    assert 10 < err1 / err2 < 22  # fourth order: 16


# ----------------------------------------------------------------- interaction (spec 07 §3)


def test_bay_correlation_and_eq_7_8_fit_values():
    from fenicsvoid.orientation import interaction

    assert interaction.bay_interaction_coefficient(0.084, 6.0) == pytest.approx(0.012834,
                                                                                 abs=1e-6)
    # spec 06 §8 [derived]: θ(0.01) = 0.0982, θ(0.0128) = 0.1202
    assert interaction.steady_angle_fit(0.01) == pytest.approx(0.0982, abs=1e-4)
    assert interaction.steady_angle_fit(0.0128) == pytest.approx(0.1202, abs=1e-4)
    with pytest.raises(ValueError, match="volume_fraction"):
        interaction.bay_interaction_coefficient(8.4, 6.0)


def test_computed_steady_angle_agrees_with_the_fit():
    """Spec 07 §3: the planar FT + VST steady state with D_r = 2C_Iγ̇ reproduces Eq. 7.8
    within 10 % over the fit's range; spec 06 §10 item 9: within 0.01 rad at 0.01 and 0.0128.
    The [CMP] values of spec 07 §3 (0.058/0.125/0.218, 3-D: 0.042/0.096/0.178) are matched."""
    from fenicsvoid.orientation import interaction

    c = np.array([0.005, 0.01, 0.0128, 0.02, 0.03, 0.04, 0.05])
    theta = interaction.steady_angle(c)
    fit = interaction.steady_angle_fit(c)
    assert np.all(np.abs(theta / fit - 1) < 0.10)
    assert np.all(np.abs(theta[1:3] - fit[1:3]) < 0.01)
    np.testing.assert_allclose(theta[[0, 2, 4]], [0.058, 0.125, 0.218], atol=6e-4)
    three_d = interaction.steady_angle([0.005, 0.0128, 0.03], planar=False, rate_factor=1.0)
    np.testing.assert_allclose(three_d, [0.042, 0.096, 0.178], atol=6e-4)
