# SPDX-License-Identifier: MIT
"""Carreau–Yasuda (5.112) and Cross (Table 8.1) melts in planar Poiseuille flow (spec 07 §1.1,
§7 V2 generalised), 2 MPI ranks.

Reference: the generalised-Newtonian Poiseuille solution by quadrature. In a channel of half
width h the shear stress is linear, ``μ(γ̇) γ̇ = G s`` (G = |dp/dx|), so γ̇(s) follows from a
scalar root, ``u(s) = ∫_s^h γ̇(G t) dt`` and the mean ``U = (1/h) ∫_0^h t γ̇(G t) dt``; G is
found by matching U. Adaptive quadrature (scipy ``quad``), independent of the spline
profile that the solver uses as inflow data (:func:`stokes.developed_profile`). The FE profile
is sampled 1.5 W downstream of the inlet, where any inflow error has decayed.
"""

from mpi4py import MPI

import numpy as np
import pytest
from scipy import integrate, optimize

from fenicsvoid import rheology
from fenicsvoid.deposition import fields, geometry, problems, stokes

W, L, U = 2.0, 6.0, 1.0      # mm, mm, mm/s
H = W / 2


def _rate(law, stress):
    if stress == 0.0:
        return 0.0
    hi = 1.0
    while float(law.viscosity(hi)) * hi < stress:
        hi *= 10
    return optimize.brentq(lambda g: float(law.viscosity(g)) * g - stress, 0.0, hi,
                           xtol=1e-15, rtol=1e-14)


def _reference(law, mean=U, h=H):
    """(G, u(s)) of the GNF Poiseuille flow with mean velocity ``mean`` (quadrature)."""
    def mean_of(G):
        return integrate.quad(lambda t: t * _rate(law, G * t), 0.0, h, epsabs=0,
                              epsrel=1e-12)[0] / h

    G0 = 3.0 * float(law.viscosity(mean / h)) * mean / h ** 2
    lo, hi = G0, G0
    while mean_of(lo) > mean:
        lo /= 2
    while mean_of(hi) < mean:
        hi *= 2
    G = optimize.brentq(lambda G: mean_of(G) - mean, lo, hi, rtol=1e-13)

    def u(s):
        return np.array([integrate.quad(lambda t: _rate(law, G * t), abs(si), h, epsabs=0,
                                        epsrel=1e-12)[0] for si in np.atleast_1d(s)])

    return G, u


def _solve(law, h):
    fmesh = geometry.channel_mesh(MPI.COMM_WORLD, L, W, h)
    flow = problems.channel_flow(fmesh, law, U)
    flow.solve()
    u, p = flow.split()
    y = np.linspace(-H, H, 41)
    (uv,), found = fields.evaluate_functions(fmesh.mesh, [u],
                                             np.column_stack([np.full_like(y, 0.5 * L), y]))
    assert found.all()
    (pp,), _ = fields.evaluate_functions(fmesh.mesh, [p], np.array([[0.3 * L, 0.0],
                                                                      [0.7 * L, 0.0]]))
    return flow, y, uv, (pp[0, 0] - pp[1, 0]) / (0.4 * L)


CARREAU = rheology.Carreau(viscosity_zero=1.0e4, relaxation_time=2.0, power_index=0.45)
CROSS = rheology.Cross(viscosity_zero=1.0e4, critical_stress=1.0e4, power_index=0.45)


@pytest.mark.parametrize("law", [CARREAU, CROSS], ids=["carreau", "cross"])
def test_gnf_poiseuille_against_quadrature(law):
    """Carreau (λγ̇_w ≈ 9) and Cross (μ0γ̇_w/τ_c ≈ 4) at n = 0.45: the FE velocity profile and
    pressure gradient converge to the quadrature solution; the inflow data agree with it."""
    G, u_ref = _reference(law)
    # the solver's developed inflow profile (spline, 401 samples) against quadrature
    s = np.linspace(0.0, H, 21)
    inflow = stokes.developed_profile(law, U, H)(s)
    assert np.abs(inflow - u_ref(s)).max() < 1e-8 * U
    # the same balance gives the lubrication pressure gradient of the pressure budget
    assert stokes.developed_pressure_gradient(law, U, H) == pytest.approx(G, rel=1e-8)
    # the flow really is shear-thinning: the wall viscosity is well below μ0
    wall_rate = _rate(law, G * H)
    assert float(law.viscosity(wall_rate)) < 0.5 * law.viscosity_zero
    errors, grads = [], []
    for h in (0.4, 0.2):
        flow, y, uv, grad = _solve(law, h)
        assert flow.snes_iterations > 0
        errors.append(np.abs(uv[:, 0] - u_ref(y)).max())
        grads.append(grad)
        assert flow.boundary_flux(geometry.OUTLET) == pytest.approx(
            -flow.boundary_flux(geometry.INLET), rel=1e-10)
    # second order at least between the meshes (P2 velocity; the profile is smooth)
    assert errors[1] < 0.25 * errors[0]
    assert errors[1] < 1e-3 * U
    assert grads[1] == pytest.approx(G, rel=1e-3)


def test_carreau_small_relaxation_time_is_newtonian():
    """λ → 0: Carreau is the Newtonian μ0 — the exact parabola and dp/dx = −12 μ0 U/W² (V1)."""
    mu0 = 817.0
    law = rheology.Carreau(viscosity_zero=mu0, relaxation_time=1e-9, power_index=0.45)
    assert float(law.viscosity(10.0)) == pytest.approx(mu0, rel=1e-15)
    flow, y, uv, grad = _solve(law, 0.4)
    exact = 1.5 * U * (1 - (y / H) ** 2)
    assert np.abs(uv[:, 0] - exact).max() < 1e-9 * U
    assert grad == pytest.approx(12 * mu0 * U / W ** 2, rel=1e-9)
    # the general wall-stress balance recovers the same gradient, and so does the closed form
    assert stokes.developed_pressure_gradient(law, U, H) == pytest.approx(
        12 * mu0 * U / W ** 2, rel=1e-8)
    assert stokes.developed_pressure_gradient(rheology.Newtonian(mu0), U, H) == pytest.approx(
        12 * mu0 * U / W ** 2, rel=1e-15)


def test_cross_unit_index_is_newtonian_half():
    """n = 1: Cross μ = μ0/2 for every rate (the bracket is 1 + 1), so the flow is Newtonian."""
    mu0 = 817.0
    law = rheology.Cross(viscosity_zero=mu0, critical_stress=1.0e3, power_index=1.0)
    flow, y, uv, grad = _solve(law, 0.4)
    exact = 1.5 * U * (1 - (y / H) ** 2)
    assert np.abs(uv[:, 0] - exact).max() < 1e-9 * U
    assert grad == pytest.approx(12 * 0.5 * mu0 * U / W ** 2, rel=1e-9)
