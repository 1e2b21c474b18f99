# SPDX-License-Identifier: MIT
"""Deposition domain with the fixed FS0 shape (spec 07 §1.4, §7 V4), and the macro-flow
interface used by the coupling (spec 07 §2.3), 2 MPI ranks."""

from mpi4py import MPI

import numpy as np
import pytest

from fenicsvoid import rheology
from fenicsvoid.deposition import fields, geometry, problems, scene

U_IN, V_S = 24.0, 101.6          # mm/s (spec 07 §9.5)


@pytest.fixture(scope="module")
def fs0():
    """Newtonian flow on the FS0 shape, coarse mesh (≈ 2e4 dofs)."""
    g = geometry.NozzleGeometry()
    sizes = geometry.MeshSizes().scaled(3.0)
    fmesh = geometry.deposition_mesh(MPI.COMM_WORLD, g, sizes)
    flow = problems.deposition_flow(fmesh, rheology.Newtonian(817.0), U_IN, V_S,
                                    zero_penetration=True)
    flow.solve()
    return g, fmesh, flow


def test_mass_balance(fs0):
    """Q = U_in W_in enters Γ1 (developed profile, exact in P2) and V_s h_b leaves Γ5."""
    g, _, flow = fs0
    Q = U_IN * g.inlet_width
    assert Q == pytest.approx(V_S * g.bead_height, rel=1e-12)   # the preset satisfies it
    assert -flow.boundary_flux(geometry.INLET) == pytest.approx(Q, rel=1e-12)
    assert flow.boundary_flux(geometry.EXIT) == pytest.approx(Q, rel=1e-12)
    # zero penetration on Γ3 and ∫ div u = 0 (q = 1 in P1): nothing else crosses the boundary
    assert abs(flow.boundary_flux(geometry.FREE)) < 1e-10 * Q


def test_bead_plug_flow(fs0):
    """Far downstream (10 h_b from the right lip) the bead is a rigid plug at V_s, p ≈ 0."""
    g, fmesh, flow = fs0
    u, p = flow.split()
    x0 = 0.5 * g.capillary_width + 10 * g.bead_height
    y = np.linspace(0.0, g.bead_height, 11)
    (uv, pv), found = fields.evaluate_functions(fmesh.mesh, [u, p],
                                                np.column_stack([0 * y + x0, y]))
    assert found.all()
    assert np.abs(uv[:, 0] - V_S).max() < 1e-3 * V_S
    assert np.abs(uv[:, 1]).max() < 1e-3 * V_S
    p_in = flow.integrate(flow.pressure() * flow.ds(geometry.INLET)) / g.inlet_width
    assert p_in > 0
    assert np.abs(pv).max() < 1e-3 * p_in


def test_macro_flow_interface(fs0):
    """evaluate(): SI units, identical on every rank, NaN outside; grad u trace-free; zones."""
    g, fmesh, flow = fs0
    left, top = g.initial_surfaces()
    sol = scene.Solution(fmesh, flow, g, [free_surface_side("top", top),
                                          free_surface_side("left", left)], None, U_IN, V_S)
    macro = scene.macro_flow(sol)
    mm = 1e-3
    pts = np.array([[0.0, 15.0], [0.0, 8.5], [0.3, 4.0], [-1.0, 0.6], [10.0, 0.6],
                    [5.0, 5.0]]) * mm
    u, grad, p, found = macro.evaluate(pts)
    assert found.tolist() == [True, True, True, True, True, False]
    assert np.isnan(u[-1]).all() and np.isnan(p[-1])
    # the developed inflow: u = −1.5 U_in at the inlet centre (mm/s → m/s)
    assert u[0] == pytest.approx([0.0, -1.5 * U_IN * mm], abs=1e-3 * U_IN * mm)
    # the bead plug: u = V_s, ∇u ≈ 0
    assert u[4] == pytest.approx([V_S * mm, 0.0], abs=1e-3 * V_S * mm)
    # trace-free up to discretisation: |tr L| ≪ |L| where the flow deforms
    rate = np.linalg.norm(grad[:4], axis=(1, 2))
    assert np.all(np.abs(np.trace(grad[:4], axis1=1, axis2=2)) < 2e-2 * rate)
    # developed capillary flow at (0.3, 6.0) mm: ∂v/∂x = 12 Ū x/D² (Ū = Q/D), the P1-projected
    # and the raw (DG1) P2 gradient alike. Not lower: the antisymmetric disturbance of the
    # substrate drag decays slowly up the capillary (measured: the profile at y = 4 mm is
    # still 3 % off the parabola, at 6 mm 0.1 %); 2 % allows the contraction 1.5 mm above
    probe = np.array([[0.3e-3, 6.0e-3]])
    dvdx = 12 * (U_IN * g.inlet_width / g.capillary_width) * 0.3 / g.capillary_width ** 2
    raw = scene.macro_flow(sol, projected=False).evaluate(probe)[1][0]
    for G in (macro.evaluate(probe)[1][0], raw):
        assert G[1, 0] == pytest.approx(dvdx, rel=2e-2)
        assert abs(G[0, 1]) < 2e-2 * dvdx
    same = MPI.COMM_WORLD.allgather((u[:5].tobytes(), grad[:5].tobytes(), p[:5].tobytes()))
    assert all(s == same[0] for s in same)
    assert macro.zone(pts).tolist() == ["inlet", "convergent", "capillary", "gap", "bead",
                                        "outside"]
    assert macro.exit_x == pytest.approx(g.exit_x * mm)
    assert macro.inlet == ((-g.inlet_width / 2 * mm, g.inlet_y * mm),
                           (g.inlet_width / 2 * mm, g.inlet_y * mm))
    assert macro.print_speed == pytest.approx(V_S * mm)
    assert macro.nozzle_exit_y == pytest.approx(g.gap * mm)
    assert macro.capillary_entrance_y == pytest.approx(g.capillary_entrance_y * mm)


def free_surface_side(name, points):
    from fenicsvoid.deposition import free_surface

    return free_surface.Surface(name, points)


def test_pressure_drop_budget(fs0):
    """Where the nozzle's pressure drop goes (:mod:`fenicsvoid.deposition.pressure`).

    The lubrication estimate of spec 07 §9.3 (inlet 0.093 + contraction 0.031 + capillary
    0.238 ≈ 0.36 MPa) covers the nozzle down to its exit plane only and puts p = 0 there. The
    FE pressure at the exit plane is not 0: it is the gap's share, the pressure that turns the
    melt through 90° onto the substrate and drags it out under the right lip. A lubrication
    model of the gap (substrate at V_s, the lips' plane a stationary lid, the flux fed in
    uniformly over the width D and leaving as the plug V_s H_g at the right lip) gives the
    mean exit-plane pressure ``μ V_s D / H_g²`` = 0.18 MPa; the FE value is 1.3 times that
    (the lid is in truth the moving melt). The sections themselves carry their lubrication
    gradients where the flow is developed; the capillary's extra ≈ 10 % comes from its two
    ends (the substrate's disturbance reaches about one D up the capillary).
    """
    from fenicsvoid.deposition import pressure

    g, fmesh, flow = fs0
    mu, Q = 817.0, U_IN * g.inlet_width
    law = rheology.Newtonian(mu)
    lub = pressure.lubrication_drops(g, law, Q)
    for name, spec in (("inlet", 0.093e6), ("contraction", 0.031e6), ("capillary", 0.238e6)):
        assert abs(lub[name] - spec) <= 0.5e3, name       # spec digits (kPa rounding)
    assert sum(lub.values()) == pytest.approx(0.36e6, abs=5e3)
    budget = pressure.budget(flow, g, law, Q)
    p_in = flow.integrate(flow.pressure() * flow.ds(geometry.INLET)) / g.inlet_width
    # the sections add up to the reported pressure drop (the Γ1 mean)
    assert sum(fe for fe, _ in budget.values()) == pytest.approx(p_in, rel=1e-3)
    # developed flow: the FE axial gradients equal 12 μ Q / w³ in the middle of the straight
    # inlet and of the capillary
    _, p = flow.split()
    for y0, y1, w in ((g.contraction_top_y + 0.4 * g.inlet_length,
                       g.contraction_top_y + 0.6 * g.inlet_length, g.inlet_width),
                      (g.gap + 0.55 * g.capillary_length, g.gap + 0.7 * g.capillary_length,
                       g.capillary_width)):
        (pv,), found = fields.evaluate_functions(fmesh.mesh, [p], np.array([[0.0, y0],
                                                                            [0.0, y1]]))
        assert found.all()
        assert (pv[1, 0] - pv[0, 0]) / (y1 - y0) == pytest.approx(
            12 * mu * Q / w ** 3, rel=1e-2)
    # section drops: the inlet within 5 % (the contraction's upstream influence), the
    # capillary above its lubrication value by its end effects but within 15 %
    fe_in, lub_in = budget["inlet"]
    assert fe_in == pytest.approx(lub_in, rel=5e-2)
    fe_cap, lub_cap = budget["capillary"]
    assert lub_cap < fe_cap < 1.15 * lub_cap
    # the gap's share is the exit-plane pressure, of the order of the gap lubrication model
    fe_gap, _ = budget["gap"]
    model = mu * V_S * g.capillary_width / g.gap ** 2
    assert 1.0 < fe_gap / model < 1.5
    # and it is what separates the FE total from the 0.36 MPa nozzle estimate: without it the
    # FE sections are within 12 % of the lubrication sum
    assert p_in - fe_gap == pytest.approx(sum(lub.values()), rel=0.12)
