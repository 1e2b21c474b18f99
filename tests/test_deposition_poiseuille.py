# SPDX-License-Identifier: MIT
"""Planar Poiseuille in a straight channel (spec 07 §7 V1–V3), 2 MPI ranks."""

from mpi4py import MPI

import numpy as np
import pytest

from fenicsvoid import rheology
from fenicsvoid.deposition import fields, geometry, problems, stokes

W, L, U = 2.0, 6.0, 1.0      # mm, mm, mm/s


def _solve(law, h):
    fmesh = geometry.channel_mesh(MPI.COMM_WORLD, L, W, h)
    flow = problems.channel_flow(fmesh, law, U)
    flow.solve()
    return fmesh, flow


def _section_flux(fmesh, u, x0, n=3):
    """∫ u_x dy across x = x0 by n-point Gauss–Legendre on 40 sub-intervals."""
    s, w = np.polynomial.legendre.leggauss(n)
    edges = np.linspace(-W / 2, W / 2, 41)
    y = (0.5 * (edges[1:, None] + edges[:-1, None]) + 0.5 * np.diff(edges)[:, None] * s).ravel()
    wy = (0.5 * np.diff(edges)[:, None] * w).ravel()
    (uv,), found = fields.evaluate_functions(fmesh.mesh, [u], np.column_stack([0 * y + x0, y]))
    assert found.all()
    return float(wy @ uv[:, 0])


def test_newtonian_poiseuille_exact():
    """V1: P2/P1 reproduces u = 1.5 U (1 − (2s/W)²) and dp/dx = −12 μ U/W² to round-off."""
    mu = 817.0
    fmesh, flow = _solve(rheology.Newtonian(mu), 0.3)
    u, p = flow.split()
    y = np.linspace(-W / 2, W / 2, 17)
    pts = np.column_stack([np.full_like(y, 0.37 * L), y])
    (uv, pv), found = fields.evaluate_functions(fmesh.mesh, [u, p], pts)
    assert found.all()
    exact = 1.5 * U * (1 - (2 * y / W) ** 2)
    assert np.abs(uv[:, 0] - exact).max() < 1e-10 * U
    assert np.abs(uv[:, 1]).max() < 1e-10 * U
    (p2,), _ = fields.evaluate_functions(fmesh.mesh, [p], np.array([[0.2 * L, 0.1],
                                                                      [0.8 * L, -0.3]]))
    dpdx = (p2[1, 0] - p2[0, 0]) / (0.6 * L)
    assert dpdx == pytest.approx(-12 * mu * U / W ** 2, rel=1e-9)
    # V3: the same flux U W through the inlet, every section and the outlet
    Q = U * W
    assert -flow.boundary_flux(geometry.INLET) == pytest.approx(Q, rel=1e-12)
    assert flow.boundary_flux(geometry.OUTLET) == pytest.approx(Q, rel=1e-12)
    for x0 in (0.1 * L, 0.5 * L, 0.9 * L):
        assert _section_flux(fmesh, u, x0) == pytest.approx(Q, rel=1e-10)


def test_power_law_poiseuille_converges():
    """V2: n = 0.45 against the closed form; the error falls under refinement; SNES converges.

    u_max/U = (2n+1)/(n+1) = 1.310 and |dp/dx| = m ((2n+1)U/n)^n / h^(n+1). The regularisation
    γ̇_ε = 1e-3·(6U/W) changes the solution by far less than the discretisation error here.
    """
    n, m = 0.45, 1.03e4
    law = rheology.PowerLaw(m, n, 1e-3 * stokes.rate_scale(U, W))
    y = np.linspace(-W / 2, W / 2, 41)
    errors, grads = [], []
    for h in (0.4, 0.2):
        fmesh, flow = _solve(law, h)
        assert flow.snes_iterations > 0
        u, p = flow.split()
        pts = np.column_stack([np.full_like(y, 0.5 * L), y])
        (uv,), _ = fields.evaluate_functions(fmesh.mesh, [u], pts)
        errors.append(np.abs(uv[:, 0] - stokes.power_law_poiseuille(y, U, W / 2, n)).max())
        (pp,), _ = fields.evaluate_functions(fmesh.mesh, [p], np.array([[0.3 * L, 0.0],
                                                                          [0.7 * L, 0.0]]))
        grads.append((pp[0, 0] - pp[1, 0]) / (0.4 * L))
        flux_in, flux_out = -flow.boundary_flux(geometry.INLET), flow.boundary_flux(
            geometry.OUTLET)
        # Taylor–Hood: ∫ div u = 0 exactly (q = 1 is a P1 test function) → fluxes to round-off
        assert flux_out == pytest.approx(flux_in, rel=1e-10)
    # measured max errors 3.7e-3, 4.8e-4, 8.1e-5 U on h = 0.4, 0.2, 0.1 (rate ≈ 2.6–3): demand
    # at least second order (factor 4) between the two meshes here
    assert errors[1] < 0.25 * errors[0]
    assert errors[1] < 1e-3 * U
    exact = stokes.power_law_pressure_gradient(U, W / 2, n, m)
    assert grads[1] == pytest.approx(exact, rel=1e-3)   # measured 2.7e-4 on h = 0.2


def test_navier_slip_poiseuille_exact():
    """Navier slip on both walls (the contact-point patch's condition, spec 07 §1.4): with the
    wall stress τ_w = β u_w the developed flow is ``u = G (h² − s²)/(2μ) + G h/β`` with
    ``U = G h²/(3μ) + G h/β`` — a parabola, so P2/P1 reproduces it to round-off."""
    mu, beta = 817.0, 817.0 / 0.25          # Pa·s, Pa·s/mm: slip length μ/β = 0.25 mm
    h = W / 2
    G = U / (h ** 2 / (3 * mu) + h / beta)   # |dp/dx|, Pa/mm

    def exact(s):
        return G * (h ** 2 - s ** 2) / (2 * mu) + G * h / beta

    fmesh = geometry.channel_mesh(MPI.COMM_WORLD, L, W, 0.4)
    bcs = [stokes.DirichletData(geometry.INLET,
                                lambda x: np.vstack([exact(x[1]), 0.0 * x[1]])),
           stokes.DirichletData(geometry.WALL, 0.0, component=1),
           stokes.DirichletData(geometry.OUTLET, 0.0, component=1)]
    flow = stokes.StokesFlow(fmesh, rheology.Newtonian(mu), bcs,
                             slip=[stokes.NavierSlip(geometry.WALL, beta)])
    flow.solve()
    u, p = flow.split()
    y = np.linspace(-h, h, 17)
    (uv,), found = fields.evaluate_functions(fmesh.mesh, [u],
                                             np.column_stack([np.full_like(y, 0.63 * L), y]))
    assert found.all()
    assert np.abs(uv[:, 0] - exact(y)).max() < 1e-10 * U
    assert exact(h) == pytest.approx(3 / 7 * U, rel=1e-12)   # a real slip velocity
    (pp,), _ = fields.evaluate_functions(fmesh.mesh, [p], np.array([[0.2 * L, 0.3],
                                                                      [0.8 * L, -0.2]]))
    assert (pp[0, 0] - pp[1, 0]) / (0.6 * L) == pytest.approx(G, rel=1e-9)
