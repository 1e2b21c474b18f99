# SPDX-License-Identifier: MIT
"""Mass conservation at the contact line of the deposition flow (spec 07 §1.4, §7 V4), 2 ranks.

The measures of :mod:`fenicsvoid.deposition.flux` on exact cases, the cumulative surface flux of
:func:`fenicsvoid.deposition.free_surface.polyline_flux`, the Navier-slip substrate of
:func:`fenicsvoid.deposition.problems.deposition_flow` and its no-slip limit, and the FS1
contact-line formulation (Navier slip on Γ4, stagnation at the contact vertex, surface moved
onto the flux stream function) against the scene's contact patch, on a coarse mesh (≈ 2.4e4
dofs).
"""

import dataclasses

from mpi4py import MPI

import numpy as np
import pytest

from fenicsvoid import rheology
from fenicsvoid.deposition import fields, flux, free_surface, geometry, problems

U_IN, V_S = 24.0, 101.6          # mm/s (spec 07 §9.5)
MU = 817.0
COARSE = geometry.MeshSizes(bulk=0.24, corner=0.048, surface=0.12)   # mm, ≈ 2.3e4 dofs
G = geometry.NozzleGeometry()
Q = U_IN * G.inlet_width


def _fs0(**kwargs):
    fmesh = geometry.deposition_mesh(MPI.COMM_WORLD, G, COARSE)
    flow = problems.deposition_flow(fmesh, rheology.Newtonian(MU), U_IN, V_S,
                                    zero_penetration=True, **kwargs)
    flow.solve()
    return fmesh, flow


def _fs0_surfaces():
    left, top = G.initial_surfaces()
    return [free_surface.Surface("top", top), free_surface.Surface("left", left)]


@pytest.fixture(scope="module")
def fixed():
    """FS0 (u·n = 0 imposed on Γ3), no slip on Γ4."""
    return _fs0()


def test_polyline_flux_is_the_channel_flux():
    """Across a Poiseuille channel the cumulative flux from wall to wall is Q = U W exactly.

    The developed profile is quadratic, so P2 holds it to round-off and the facet rule of
    polyline_flux (3-point Gauss on a quadratic u·n) is exact: 1e-10 is round-off."""
    W, U = 2.0, 1.5
    fm = geometry.channel_mesh(MPI.COMM_WORLD, 4.0, W, 0.25)
    flow = problems.channel_flow(fm, rheology.Newtonian(1.0), U)
    flow.solve()
    u = flow.w.sub(0).collapse()
    y = np.linspace(-W / 2, W / 2, 9)               # bottom → top: right-hand normal +x
    for x0 in (0.0, 2.0, 4.0):
        F = free_surface.polyline_flux(fm.mesh, u, np.column_stack([0 * y + x0, y]))
        assert F[0] == 0.0
        assert F[-1] == pytest.approx(U * W, rel=1e-10)
        # and at every vertex the exact ψ(y) − ψ(−W/2) of the parabola
        s = y / (W / 2)
        exact = U * W / 2 * (1.5 * (1 + s) - 0.5 * (1 + s ** 3))
        np.testing.assert_allclose(F, exact, rtol=0, atol=1e-10 * U * W)


def test_section_fluxes_on_the_fixed_shape(fixed):
    """FS0 carries no flux through Γ3, so every cross-section carries Q (nozzle, bead) or 0
    (front): what remains is Taylor–Hood's local divergence (orthogonal to P1 only, not zero
    cell by cell). Measured on this mesh: nozzle ≤ 1.6e-5, bead ≤ 2.1e-5, front ≤ 7.5e-5 of
    Q, held to the issue's 1e-4; the sections that end at the left lip 2.7–3.3e-4: the lip's
    stick–slip singularity (spec §1.7) is where the cells lose mass, 1e-3 bounds it."""
    fmesh, flow = fixed
    out = flux.section_fluxes(flow, G, _fs0_surfaces(), Q)
    kinds = {r[0] for r in out["sections"]}
    assert kinds == {"nozzle", "bead", "front", "front_lip"}
    for kind in ("nozzle", "bead", "front"):
        assert out[f"max_error_{kind}"] < 1e-4, kind
    assert out["max_error_front_lip"] < 1e-3
    for kind, _, ratio, err in out["sections"]:
        expected = 0.0 if kind.startswith("front") else 1.0
        assert abs(ratio - expected) == pytest.approx(err, abs=1e-15)
    # the vertex-wise kinematic residual is 0 where u·n = 0 is imposed: the left side is
    # the straight line x = −D/2 with u_x = 0 on it, the top y = H_g with v = 0
    worst, _ = flux.kinematic_outside(flow, fmesh, _fs0_surfaces(), G.capillary_width / 50)
    assert worst < 1e-12


def test_navier_slip_has_the_no_slip_limit(fixed):
    """ℓ_s → 0 recovers the no-slip substrate; ℓ_s > 0 slips the melt on Γ4.

    The Navier condition adds μ/ℓ_s to the wall block: the slip velocity is O(ℓ_s) (the
    tangential traction over μ/ℓ_s), so at ℓ_s = 1e-6 D the fields differ from no slip by
    O(1e-6) of their scale (measured 2e-7 in the velocity and the pressure drop); 1e-5 bounds
    it. At ℓ_s = D/30 the melt under the nozzle slips by a visible fraction of V_s."""
    fmesh0, flow0 = fixed
    D = G.capillary_width
    u0, _ = flow0.split()
    p_in0 = flow0.integrate(flow0.pressure() * flow0.ds(geometry.INLET))
    probes = np.array([[-1.0, 1e-9], [0.0, 1e-9], [1.0, 1e-9], [0.0, 0.6], [3.0, 0.3]])
    (v0,), _ = fields.evaluate_functions(fmesh0.mesh, [u0], probes)
    for ell, bound in ((1e-6 * D, 1e-5), (D / 30, None)):
        fmesh, flow = _fs0(slip_length=ell)
        assert flow.navier_slip_length == ell
        u, _ = flow.split()
        (v,), _ = fields.evaluate_functions(fmesh.mesh, [u], probes)
        p_in = flow.integrate(flow.pressure() * flow.ds(geometry.INLET))
        # mass is exact either way (u·n = 0 on Γ3 and Γ4)
        assert flow.boundary_flux(geometry.EXIT) == pytest.approx(Q, rel=1e-12)
        if bound is not None:
            assert np.abs(v - v0).max() < bound * V_S
            assert p_in == pytest.approx(p_in0, rel=bound)
        else:
            # substrate velocity deficit under the left half of the gap (measured 22 % and
            # 8 % of V_s at x = −1, 0 mm)
            slip = V_S - v[:2, 0]
            assert np.all(slip > 5e-2 * V_S)
            assert abs(v[4, 0] - v0[4, 0]) < 1e-2 * V_S     # the bead's plug is untouched
            assert p_in < p_in0                             # slip lowers the drag


def test_contact_options_are_refused_when_inconsistent():
    fmesh = geometry.deposition_mesh(MPI.COMM_WORLD, G, COARSE)
    with pytest.raises(ValueError, match="slip_length: expected no contact_slip patch"):
        problems.deposition_flow(fmesh, rheology.Newtonian(MU), U_IN, V_S, slip_length=0.1,
                                 contact_slip=(0.02, 0.0))
    with pytest.raises(ValueError, match="slip_length: expected a positive length"):
        problems.deposition_flow(fmesh, rheology.Newtonian(MU), U_IN, V_S, slip_length=0.0)
    with pytest.raises(ValueError, match="contact_stagnation: expected slip at the contact"):
        problems.deposition_flow(fmesh, rheology.Newtonian(MU), U_IN, V_S,
                                 contact_stagnation=True)


def _fs1(sizes, relaxation, move_tolerance, stream, **kwargs):
    fmesh = geometry.deposition_mesh(MPI.COMM_WORLD, G, sizes)
    flow = problems.deposition_flow(fmesh, rheology.Newtonian(MU), U_IN, V_S, **kwargs)
    surfaces, history = free_surface.iterate(flow, length_scale=G.capillary_width,
                                             relaxation=relaxation, max_iterations=80,
                                             move_tolerance=move_tolerance, stream=stream)
    return fmesh, flow, surfaces, history


@pytest.fixture(scope="module")
def contact_line():
    """FS1 with Navier slip ℓ_s = D/30 on Γ4 and the contact vertex a stagnation point, contact
    cells h_corner/27, β = 0.35, moves to 1e-5 D (free_surface module docstring)."""
    sizes = dataclasses.replace(COARSE, contact=COARSE.corner / 27)
    return _fs1(sizes, 0.35, 1e-5, "flux", slip_length=G.capillary_width / 30,
                contact_stagnation=True)


def test_contact_line_stagnates_and_conserves_mass(contact_line):
    """The contact formulation holds mass at the cross-sections.

    Measured on this mesh: the left side leaks 1.3e-5 of Q; bead sections 2.5e-5, nozzle
    7.0e-5, held to the issue's 1e-4; the front sections 1.9e-4, held to 5e-4 (Taylor–Hood's
    local divergence in the front region's cells, 0.12 mm facets; 6e-5 on the bundled cases'
    mesh, free_surface module docstring). The contact vertex has u = 0. No surface facet but
    the contact facet carries flux (the flux stream function's fixed point): what remains is
    the last move, < 1e-5 D after the relaxation β = 0.35, times |u| ≲ 60 mm/s, ≈ 4.5e-5 Q
    (measured 1.9e-5 on the left side, 4e-6 on the top)."""
    fmesh, flow, surfaces, history = contact_line
    u = flow.w.sub(0).collapse()
    left = surfaces[1].points
    (uc,), found = fields.evaluate_functions(fmesh.mesh, [u], left[-1:])
    assert found.all() and np.abs(uc).max() < 1e-12
    F = free_surface.polyline_flux(fmesh.mesh, u, left)
    assert np.abs(F[:-1]).max() < 4.5e-5 * Q
    Ft = free_surface.polyline_flux(fmesh.mesh, u, surfaces[0].points)
    assert np.abs(Ft).max() < 4.5e-5 * Q
    # the history's contact flux is the left side's total, on the returned shape (its Q is
    # ½ ∫|u·n| over the boundary, equal to U_in W_in up to the leak itself)
    assert history.contact_flux[-1] == pytest.approx(F[-1] / Q, rel=1e-2)
    assert abs(F[-1]) < 1e-4 * Q
    out = flux.section_fluxes(flow, G, surfaces, Q)
    for kind in ("nozzle", "bead"):
        assert out[f"max_error_{kind}"] < 1e-4, kind
    assert out["max_error_front"] < 5e-4
    # the contact point sits on the substrate ahead of the left lip, the bead carries Q/V_s
    # (measured 1.2000 mm: 2e-5 off; the leak bounds it)
    assert left[-1, 1] == 0.0 and left[-1, 0] < -0.5 * G.capillary_width
    assert surfaces[0].points[-1, 1] == pytest.approx(G.bead_height, rel=1e-4)
    assert history.move[-1] < 1e-5


def test_contact_line_leaks_less_than_the_patch(contact_line):
    """The 2-cell free-slip patch without stagnation (the scene's default: projected ψ, β =
    0.7, 1e-4 D) lets ≈ V_s × the height of the last free vertex into the front region:
    measured 4.0e-3 of Q through the bead sections on this mesh, against 2.5e-5; a
    factor 10 is asserted."""
    _, flow, surfaces, _ = contact_line
    new = flux.section_fluxes(flow, G, surfaces, Q)["max_error_bead"]
    h = COARSE.corner / 3
    _, flow_p, surf_p, _ = _fs1(COARSE, 0.7, 1e-4, "projection", contact_slip=(2 * h, 0.0))
    old = flux.section_fluxes(flow_p, G, surf_p, Q)["max_error_bead"]
    assert new < old / 10
