# SPDX-License-Identifier: MIT
"""Jeffery analytics over the whole aspect-ratio range 1e-3 ≤ r_e ≤ 1e3 (spec 05 §2–§4).

The ellipsoidal coordinate λ(X) (5.5), Jeffery's integrals (§3.2) with their sphere, slender-body
and disc limits, the simple-shear period (5.68), the exact pressure optimum (§4) and the scene
end to end, for prolate and oblate particles (numpy only; the scene runs on rank 0).
"""

import math
import warnings

from mpi4py import MPI

import numpy as np
import pytest
from scipy.integrate import IntegrationWarning, quad

from fenicsvoid import cases
from fenicsvoid import kinematics as kin
from fenicsvoid.jeffery import orbits, scene
from fenicsvoid.jeffery.integrals import jeffery_integrals
from fenicsvoid.jeffery.optimise import analytic_minimum, exact_minimum, minimise_pressure
from fenicsvoid.jeffery.pressure import (
    _lambda_solve,
    ellipsoidal_lambda,
    surface_pressure,
    surface_pressure_extrema,
)

EPS = np.finfo(float).eps
RATIOS = [1e-3, 1e-2, 0.1, 1.0, 6.0, 30.0, 44.0, 45.0, 100.0, 1e3]
SCENE_RATIOS = [1e-3, 0.01, 0.1, 0.5, 1.0, 2.0, 6.0, 20.0, 30.0, 44.0, 45.0, 46.0, 100.0, 1e3]
FLOWS = (*kin.FLOW_TYPES, "custom")
# λ: S = Σ X_j²/(a_j² + λ) is a sum of three positive terms with three roundings each, and one
# ulp of λ moves S by at most ε S; so |S − 1| ≤ 8ε at the returned λ (measured: 6ε)
LAMBDA_RESIDUAL = 8 * EPS


def _shapes(r):
    """Prolate/oblate spheroid along x1, along x3, and a triaxial ellipsoid of the same span."""
    return [(r, 1.0, 1.0), (1.0, 1.0, r), (r, math.sqrt(r), 1.0)]


def _directions(rng, n):
    d = rng.normal(size=(n, 3))
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def _custom_gradient():
    L = np.random.default_rng(20240917).normal(size=(3, 3))
    return L - np.trace(L) / 3.0 * np.eye(3)


# --------------------------------------------------------------------------- λ(X), (5.5)
@pytest.mark.parametrize("r", RATIOS)
def test_lambda_residual_at_machine_precision(r):
    rng = np.random.default_rng(int(1e3 * r) % 2**32)
    for axes in _shapes(r):
        a = np.array(axes)
        n = 3000
        X = _directions(rng, n) * a  # on the surface, up to rounding on both sides
        s = np.ones((n, 1))
        s[n // 3: 2 * n // 3] = 1.0 + np.exp(rng.uniform(np.log(1e-12), np.log(1e-2), (n // 3, 1)))
        s[2 * n // 3:] = np.exp(rng.uniform(0.0, np.log(1e6), (n - 2 * n // 3, 1)))
        X = X * s
        lam, iterations = _lambda_solve(X, a**2)
        assert np.all(lam > -np.min(a) ** 2)
        resid = np.abs(np.sum(X**2 / (a**2 + lam[:, None]), axis=1) - 1.0)
        assert resid.max() <= LAMBDA_RESIDUAL, axes
        # Newton from a lower bound of the root converges quadratically (measured ≤ 12 steps)
        assert iterations.max() <= 20
        np.testing.assert_array_equal(ellipsoidal_lambda(X, a), lam)


@pytest.mark.parametrize("r", RATIOS)
def test_lambda_surface_limit(r):
    # s = 1 + h: (5.5) gives λ P = δ + O(δ² Q/P²), δ = 1 − 1/s², P = Σ X_j²/a_j⁴,
    # Q = Σ X_j²/a_j⁶ (X on the surface); on the surface itself λ P is rounding (≤ 8ε)
    rng = np.random.default_rng(7)
    for axes in _shapes(r):
        a = np.array(axes)
        X = _directions(rng, 500) * a
        X /= np.sqrt(np.sum((X / a) ** 2, axis=1, keepdims=True))
        P = np.sum(X**2 / a**4, axis=1)
        Q = np.sum(X**2 / a**6, axis=1)
        assert np.all(np.abs(ellipsoidal_lambda(X, a) * P) <= LAMBDA_RESIDUAL)
        delta = 1e-7 * np.minimum(1.0, P**2 / Q)
        s = 1.0 / np.sqrt(1.0 - delta)
        lam = ellipsoidal_lambda(X * s[:, None], a)
        bound = 2.0 * delta * Q / P**2 + 16.0 * EPS / delta  # second order + rounding of S
        assert np.all(np.abs(lam * P / delta - 1.0) <= bound), axes


@pytest.mark.parametrize("r", RATIOS)
def test_lambda_far_asymptote(r):
    # With w_j = X_j²/R², m = Σ w_j a_j², μ_k = Σ w_j (a_j² − m)^k, expanding (5.5) in 1/R²:
    #   λ = R² − m + μ2/R² − μ3/R⁴ + (μ4 − 2μ2²)/R⁶ + O(μ2 a_max⁶/R⁸)
    # (the leading correction is the w-weighted mean of a², not the plain mean). Measured
    # remainder ≤ 1.0 μ2 a_max⁶/R⁸ at R = 10 a_max; rounding of λ ≈ R² is a few ε R².
    rng = np.random.default_rng(11)
    for axes in _shapes(r):
        a = np.array(axes)
        a2 = a**2
        d = _directions(rng, 400)
        for f in (10.0, 20.0):
            R = f * a.max()
            lam = ellipsoidal_lambda(R * d, a)
            w = d**2
            m = w @ a2
            c = a2[None, :] - m[:, None]
            mu2, mu3, mu4 = (np.sum(w * c**k, axis=1) for k in (2, 3, 4))
            series = R**2 - m + mu2 / R**2 - mu3 / R**4 + (mu4 - 2.0 * mu2**2) / R**6
            bound = 2.0 * mu2 * a.max() ** 6 / R**8 + 16.0 * EPS * R**2
            assert np.all(np.abs(lam - series) <= bound), (axes, f)
            # the first two terms alone: error μ2/R² up to a relative O(a_max²/R²)
            first = lam - (R**2 - m)
            assert np.all(np.abs(first - mu2 / R**2) <= 2.0 * mu2 * a.max() ** 2 / R**4
                          + 16.0 * EPS * R**2)


def test_lambda_sphere_is_exact():
    rng = np.random.default_rng(3)
    for radius in (1e-3, 1.0, 1e3):
        X = _directions(rng, 300) * radius * np.exp(rng.uniform(0.0, np.log(1e4), (300, 1)))
        lam = ellipsoidal_lambda(X, (radius,) * 3)
        exact = np.sum(X**2, axis=1) - radius**2
        # |X|² and a² each carry one rounding of size ε|X|²
        np.testing.assert_allclose(lam, exact, rtol=0.0, atol=4 * EPS * np.sum(X**2, axis=1).max())


def test_lambda_rejects_invalid_points():
    a = np.array([1e3, 1.0, 1.0])
    with pytest.raises(ValueError, match="centre"):
        ellipsoidal_lambda(np.zeros((1, 3)), a, surface_tol=2.0)
    with pytest.raises(ValueError, match="inside"):
        ellipsoidal_lambda(np.array([[10.0, 0.0, 0.0]]), a)
    with pytest.raises(ValueError, match="overflows"):
        ellipsoidal_lambda(np.array([[1e200, 0.0, 0.0]]), a)
    with pytest.raises(ValueError, match="deep inside"):  # on the axis inside: no root
        _lambda_solve(np.array([[500.0, 0.0, 0.0]]), a**2)


# --------------------------------------------------------------------------- integrals (§3.2)
def _log_quad(axes):
    """Ч, Ч', Ч'' at λ = 0 by quadrature in s = e^w, split at the ln a_j² (an independent route
    that copes with any ratio of the axes)."""
    x = np.asarray(axes, dtype=float) ** 2
    cuts = np.unique(np.concatenate([[np.log(x).min() - 40.0], np.log(x),
                                     [np.log(x).max() + 40.0]]))
    out = np.zeros((3, 3))
    for j in range(3):
        kernels = (lambda s, j=j: 1.0 / ((x[j] + s) * np.sqrt(np.prod(x + s))),
                   lambda s, j=j: (x[j] + s) / np.sqrt(np.prod(x + s)) ** 3,
                   lambda s, j=j: s * (x[j] + s) / np.sqrt(np.prod(x + s)) ** 3)
        for m, f in enumerate(kernels):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", IntegrationWarning)  # rounding-level only
                out[m, j] = sum(quad(lambda w, f=f: f(np.exp(w)) * np.exp(w), lo, hi,
                                     epsabs=0.0, epsrel=1e-13, limit=200)[0]
                                for lo, hi in zip(cuts[:-1], cuts[1:], strict=True))
    return out


@pytest.mark.parametrize("r", [1e-3, 1e-2, 0.1, 0.5, 0.8, 1.0, 1.3, 2.0, 6.0, 45.0, 1e3])
def test_integrals_over_the_range(r):
    axes = (r, 1.0, 1.0)
    got = np.array(jeffery_integrals(axes))
    # quadrature asked for 1e-13; the closed forms are good to ~15ε over the range
    np.testing.assert_allclose(got, _log_quad(axes), rtol=2e-13, atol=0.0)
    np.testing.assert_allclose(got[0].sum(), 2.0 / r, rtol=8 * EPS)  # Σ Ч_j0 = 2/(a1a2a3)


def test_integral_limits_sphere_slender_disc():
    # sphere: (2/3, 2/5, 4/15)
    for got, exact in zip(jeffery_integrals((1.0,) * 3), (2 / 3, 2 / 5, 4 / 15), strict=True):
        np.testing.assert_allclose(got, exact, rtol=4 * EPS)
    # slender body, r → ∞ (b = 1): N_a = (ln 2r − 1)/r² (1 + O(ln r/r²)), so
    # −β0/β''0 = r²/(2 ln 2r − 3) (1 + O(1/r²)): the tip value p̄ of spec §3.3 in simple shear
    for r in (1e2, 1e3):
        c = jeffery_integrals((r, 1.0, 1.0))
        slender = r**2 / (2.0 * math.log(2.0 * r) - 3.0)
        assert c.chi[1] / c.chi2[1] == pytest.approx(slender, rel=10.0 / r**2)
    # thin disc (ε, 1, 1), ε → 0: (εα0, β0, εβ'0, β''0, α'0, α''0) → (2, π/2, 2, π/2, 3π/8, π/8);
    # the O(ε) corrections are −πε/2, −2ε, −3πε/2, −4ε, −2ε, O(ε²), all below 3ε relative
    for eps_ in (1e-2, 1e-3):
        c = jeffery_integrals((eps_, 1.0, 1.0))
        got = [eps_ * c.chi[0], c.chi[1], eps_ * c.chi1[1], c.chi2[1], c.chi1[0], c.chi2[0]]
        limit = [2.0, np.pi / 2, 2.0, np.pi / 2, 3 * np.pi / 8, np.pi / 8]
        np.testing.assert_allclose(got, limit, rtol=3 * eps_)


# --------------------------------------------------------------------------- kinematics (§2)
@pytest.mark.parametrize("r", SCENE_RATIOS)
def test_simple_shear_period_and_angle(r):
    gamma = 2.0
    L = kin.velocity_gradient("SS", gamma)
    period = 2.0 * np.pi * (r + 1.0 / r) / gamma  # (5.68)
    orb = orbits.orbit(L, r, (0.0, -np.pi / 2, 0.0), period, n_steps=40, method="closed")
    # 1 − κ and 1 + κ are formed from r (no cancellation): the period to rounding
    assert orb.period == pytest.approx(period, rel=4 * EPS)
    assert orbits.tumbling_period(r, gamma) == pytest.approx(period, rel=4 * EPS)
    # φ(t) = atan(r tan(ω t)), ω = γ̇ r/(r² + 1) (5.65) in unwrapped form; the closed form's
    # phase χ carries ε·π, amplified by dφ/dχ ≤ max(r, 1/r)
    w = gamma * r / (r * r + 1.0) * orb.t
    phi = w + np.arctan2((r - 1.0) * np.sin(w) * np.cos(w), np.cos(w) ** 2 + r * np.sin(w) ** 2)
    np.testing.assert_allclose(orb.angles[:, 0], phi, rtol=0.0,
                               atol=8 * np.pi * EPS * max(r, 1.0 / r) + 16 * EPS)


# --------------------------------------------------------------------------- optimum (§4)
@pytest.mark.parametrize("r", [1e-3, 0.1, 0.5, 1.0, 2.0, 45.0, 1e3])
@pytest.mark.parametrize("flow", ["SS", "SUA", "BA", "custom"])
def test_exact_minimum_bounds_every_orientation(r, flow):
    L = _custom_gradient() if flow == "custom" else kin.velocity_gradient(flow)
    a = np.array([r, 1.0, 1.0])
    best = exact_minimum(L, a)
    # the reported point and orientation carry the reported value
    Z = best.rotation
    L_loc = Z.T @ L @ Z
    p = surface_pressure(best.point[None], L_loc, a)[0]
    assert p == pytest.approx(best.pressure, rel=64 * EPS)
    assert np.all(best.point >= 0.0)
    # no orientation does better: 3000 random ones, each with its exact surface minimum
    rng = np.random.default_rng(5)
    q, rr = np.linalg.qr(rng.normal(size=(3000, 3, 3)))
    Zs = q * np.sign(np.diagonal(rr, axis1=-2, axis2=-1))[:, None, :]
    Zs[np.linalg.det(Zs) < 0] *= -1.0
    sampled = surface_pressure_extrema(np.swapaxes(Zs, -1, -2) @ L @ Zs, a).p_min
    assert sampled.min() >= best.pressure - 64 * EPS * abs(best.pressure)
    # prolate (and sphere): the global minimum is the tip shortcut of spec §4
    if r >= 1.0:
        assert best.pbar == pytest.approx(analytic_minimum(L, a).pbar, rel=64 * EPS)


def test_exact_minimum_truncated_table_5_3():
    # spec §3.3: with the dissertation's truncation U = 300 b², SS: Table 5.3 −15.7059 ± 0.15 %
    best = exact_minimum(kin.velocity_gradient("SS"), (6.0, 1.0, 1.0), integral_upper=300.0)
    assert best.pbar == pytest.approx(-15.7059, rel=1.5e-3)


@pytest.mark.parametrize("r", [0.5, 2.0])
def test_local_optimiser_never_beats_the_exact_minimum(r):
    # trust-constr (the spec's optimiser) is local: it may end above the global minimum, never
    # below it (beyond its tolerances: the barrier leaves ~1e-10 of p̄)
    L = kin.velocity_gradient("PST")
    a = (r, 1.0, 1.0)
    found = minimise_pressure(L, a, n_starts=2)
    best = exact_minimum(L, a)
    assert found.pbar >= best.pbar - 1e-9 * abs(best.pbar)
    if r > 1.0:
        assert found.pbar == pytest.approx(best.pbar, rel=1e-9)


# --------------------------------------------------------------------------- the scene
def _case(flow, r, shape="spheroid", orientation=None, **time):
    data = {"scene": "jeffery", "particle": {"shape": shape, "aspect_ratio": r},
            "flow": {"type": flow} if flow != "custom" else
            {"type": "custom", "L": _custom_gradient().tolist()},
            "time": time or {"t_end": 2.0, "n_steps": 8}, "output": {"figures": False}}
    data["particle"]["orientation"] = orientation or [
        0.3, -np.pi / 2 if shape == "ellipse" else -1.2, 0.4]
    return cases.parse_case(data, f"{flow}_{r:g}.toml")


def _check_optimum(doc, rel=64 * EPS):
    """p_opt_min is global: never above a surface value the orbit has seen (rounding only)."""
    assert doc["p_opt_min"] <= doc["p_surface_min"] + rel * abs(doc["p_surface_min"])
    assert not any("optimum search ended" in n for n in doc["notes"])


@pytest.mark.parametrize("flow", FLOWS)
def test_scene_over_the_range_3d(flow):
    for r in SCENE_RATIOS:
        res = scene.run(_case(flow, r), MPI.COMM_WORLD)
        doc = {**res.results, "notes": res.notes}
        _check_optimum(doc)
        assert all(np.isfinite(doc[k]) for k in ("p_tip_min", "p_surface_min", "p_surface_max",
                                                 "p_opt_min", "pbar_opt_min"))
        a = np.array([r, 1.0, 1.0]) * 10e-6
        x = np.asarray(doc["p_opt_location"])
        assert np.sum((x / a) ** 2) == pytest.approx(1.0, rel=8 * EPS)
        if flow == "TA":  # pure dilatation: p ≡ p0 (spec §3.3, Table 5.3 "0")
            assert doc["p_opt_min"] == 0.0 and doc["p_surface_min"] == 0.0
        elif r >= 1.0:  # prolate: the tip shortcut is the global minimum
            assert doc["p_opt_min"] == pytest.approx(doc["p_opt_analytic"], rel=64 * EPS)
        else:
            assert doc["p_opt_min"] <= doc["p_opt_analytic"]
        if flow == "SS":
            assert doc["period"] == pytest.approx(2 * np.pi * (r + 1 / r), rel=4 * EPS)


@pytest.mark.parametrize("flow", ["SS", "SUA", "UA", "PST", "SBA", "STA", "custom"])
def test_scene_over_the_range_ellipse(flow):
    for r in SCENE_RATIOS:
        res = scene.run(_case(flow, r, shape="ellipse"), MPI.COMM_WORLD)
        doc = {**res.results, "notes": res.notes}
        # the bounded scalar search stops at xatol 1e-10 rad: p̄ within ~1e-20 of its minimum
        _check_optimum(doc)
        if flow == "SS":  # spec §3.6: −(1 + r_e), and −(1 + 1/r_e) for the flat ellipse
            assert doc["pbar_opt_min"] == pytest.approx(-(1 + max(r, 1 / r)), rel=1e-12)


@pytest.mark.parametrize("flow", ["BA", "TA"])
def test_ellipse_without_in_plane_flow_is_refused(flow):
    with pytest.raises(cases.CaseError, match=r"\[flow\] type.*in-plane"):
        _case(flow, 6.0, shape="ellipse")


@pytest.mark.parametrize("r", [30.0, 44.0, 45.0, 100.0])
def test_sua_case_at_large_aspect_ratios(r):
    # the bundled SUA case (t_end = 20 s, dt = 0.02 s) with r_e changed: it stalls (SUA with
    # γ̇/ε̇ = 1 stalls for every r_e ≠ 1) and its optimum is the tip shortcut
    res = scene.run(_case("SUA", r, t_end=20.0, dt=0.02), MPI.COMM_WORLD).results
    assert res["regime"] == "stall" and res["steps"] == 1000
    assert res["p_opt_min"] == pytest.approx(res["p_opt_analytic"], rel=64 * EPS)
    assert res["p_opt_min"] <= res["p_surface_min"]


def test_thin_disc_orbit_meets_the_exact_minimum():
    # r_e = 1e-3 in simple shear: the global minimum (−1062.37 μγ̇, at the rim) is met when the
    # disc normal passes φ = 3π/4 in the shear plane (the disc then contains the stretching axis
    # and the vorticity axis); the former local optimiser reported −850 there, above the orbit.
    # From φ0 = 0.7 the disc gets there within 5 s (φ̇ = (1 + κ cos 2φ)/2 ≥ 0.4); dt = 0.005 s
    # samples φ to ≤ 5e-3 rad, so p_surface_min is within (Δφ)² ~ 3e-5 of the optimum.
    case = _case("SS", 1e-3, orientation=[0.7, -np.pi / 2, 0.0], t_end=5.0, dt=0.005)
    res = scene.run(case, MPI.COMM_WORLD)
    doc = {**res.results, "notes": res.notes}
    _check_optimum(doc)
    assert doc["pbar_opt_min"] == pytest.approx(-1062.3747513, rel=1e-9)
    assert doc["p_surface_min"] == pytest.approx(doc["p_opt_min"], rel=1e-4)
    assert any("oblate" in n for n in doc["notes"])
