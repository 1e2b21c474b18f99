# SPDX-License-Identifier: MIT
"""The three flow problems of the deposition package, assembled from geometry + Stokes + BCs.

* :func:`channel_flow` — planar Poiseuille in a straight channel (checks V1–V3).
* :func:`swell_flow` — planar extrudate swell from a slit die (check V5).
* :func:`deposition_flow` — the nozzle, gap and bead on the moving substrate (spec 07 §1.3).

All in mm, mm/s, Pa (see :mod:`fenicsvoid.deposition.stokes`).

Boundary conditions (spec 07 §1.3): Γ1 the developed profile of the active law with the mean
``U_in`` (tangential velocity 0); Γ2 no slip; Γ3 traction-free; Γ4 and Γ5 ``u = (V_s, 0)``.
Checks: the channel outlet and the jet end have v = 0 and zero x-traction, the symmetry line
v = 0 and zero shear traction.

The contact line of the deposition (spec 07 §1.4 FS1, issue 16): either the scene's short
free-slip patch on Γ4 next to the contact point (``contact_slip``), or the contact-line model
that holds mass there: Navier slip with slip length ℓ_s on the whole of Γ4 (``slip_length``;
the friction μ_ref/ℓ_s with μ_ref the law at the reference rate 6 Q/D², so for a
shear-thinning melt ℓ_s is the slip length at that rate) and the contact vertex a stagnation
point (``contact_stagnation``). The contact angle is free: it comes out of the kinematic
iteration (:mod:`fenicsvoid.deposition.free_surface`, where the measurements are).
"""

import numpy as np

from fenicsvoid.deposition import geometry, stokes

__all__ = ["channel_flow", "deposition_flow", "swell_flow"]


def _inflow(law, mean, half_width, centre, axis):
    """Developed inflow u(s) along −e_y (axis 1, nozzle) or +e_x (axis 0, channel/die)."""
    profile = stokes.developed_profile(law, mean, half_width)

    def value(x):
        s = x[1 - axis] - centre
        u = profile(s)
        if axis == 0:
            return np.vstack([u, 0.0 * u])
        return np.vstack([0.0 * u, -u])

    return value


def channel_flow(fmesh, law, mean, **kwargs):
    """Stokes problem in the straight channel of :func:`geometry.channel_mesh`."""
    W = fmesh.params["width"]
    bcs = [stokes.DirichletData(geometry.INLET, _inflow(law, mean, W / 2, 0.0, 0)),
           stokes.DirichletData(geometry.WALL, (0.0, 0.0)),
           stokes.DirichletData(geometry.OUTLET, 0.0, component=1)]
    return stokes.StokesFlow(fmesh, law, bcs, rate_scale=stokes.rate_scale(mean, W), **kwargs)


def swell_flow(fmesh, law, mean, **kwargs):
    """Stokes problem of the half slit die + jet of :func:`geometry.swell_mesh`."""
    H = fmesh.params["half_width"]
    bcs = [stokes.DirichletData(geometry.INLET, _inflow(law, mean, H, 0.0, 0)),
           stokes.DirichletData(geometry.WALL, (0.0, 0.0)),
           stokes.DirichletData(geometry.SYMMETRY, 0.0, component=1),
           stokes.DirichletData(geometry.OUTLET, 0.0, component=1)]
    return stokes.StokesFlow(fmesh, law, bcs, rate_scale=stokes.rate_scale(mean, 2 * H),
                             **kwargs)


def deposition_flow(fmesh, law, inlet_speed, print_speed, *, zero_penetration=False,
                    contact_slip=None, slip_length=None, contact_stagnation=False, **kwargs):
    """Stokes problem of the nozzle + gap + bead of :func:`geometry.deposition_mesh`.

    Args:
        fmesh: the deposition :class:`geometry.FlowMesh` (mm).
        law: viscosity law (Pa·s).
        inlet_speed: U_in, mm/s.
        print_speed: V_s, mm/s.
        zero_penetration: FS0 of spec §1.4: u·n = 0 with free slip on Γ3 instead of the
            traction-free condition; needs the straight FS0 shape (level flow, h_b = H_g):
            u_x = 0 on the left side x = −D/2, v = 0 on the top y = H_g.
        contact_slip: None (no slip up to the contact point) or ``(length, friction)``: a
            Navier-slip patch on Γ4 of that length (mm) next to the left contact point, with
            v = 0 and the tangential traction ``−β (u_x − V_s)``, β = friction (Pa·s/mm;
            0 = free slip) (spec 07 §1.4 FS1: the moving-contact-line treatment).
        slip_length: None, or ℓ_s > 0 (mm): Navier slip on the whole of Γ4, v = 0 and the
            tangential traction ``−(μ_ref/ℓ_s) (u_x − V_s)`` (μ_ref: the law at the flow's
            reference rate 6 Q/D²); excludes ``contact_slip``.
        contact_stagnation: u = 0 at the contact vertex (the kinematic condition of both
            boundaries through it: v = 0 on Γ4, u·n = 0 on Γ3; with slip, the melt stagnates
            at a contact line at rest in the nozzle frame); needs ``slip_length`` or
            ``contact_slip``.
        **kwargs: passed to :class:`stokes.StokesFlow`.

    Raises:
        ValueError: ``zero_penetration`` without the level-flow FS0 shape; ``slip_length``
            not positive or with ``contact_slip``; ``contact_stagnation`` without slip.
    """
    W = fmesh.params["inlet_width"]
    D = fmesh.params["capillary_width"]
    bcs = [stokes.DirichletData(geometry.INLET, _inflow(law, inlet_speed, W / 2, 0.0, 1)),
           stokes.DirichletData(geometry.WALL, (0.0, 0.0)),
           stokes.DirichletData(geometry.EXIT, (print_speed, 0.0))]
    # typical rate: the capillary wall rate 6 Q/D²
    rate = stokes.rate_scale(inlet_speed * W / D, D)
    if contact_stagnation and slip_length is None and (contact_slip is None
                                                       or contact_slip[0] <= 0):
        raise ValueError("contact_stagnation: expected slip at the contact point (slip_length "
                         "or contact_slip), found a no-slip substrate (u = (V_s, 0) there)")
    if slip_length is not None:
        if not slip_length > 0:
            raise ValueError(f"slip_length: expected a positive length (mm), found {slip_length}")
        if contact_slip is not None and contact_slip[0] > 0:
            raise ValueError("slip_length: expected no contact_slip patch with Navier slip on "
                             f"the whole substrate, found contact_slip = {contact_slip}")
        bcs.append(stokes.DirichletData(geometry.SUBSTRATE, 0.0, component=1))
        kwargs["slip"] = [stokes.NavierSlip(geometry.SUBSTRATE,
                                            float(law.viscosity(rate)) / slip_length,
                                            (print_speed, 0.0))]
    elif contact_slip is None or contact_slip[0] <= 0:
        bcs.append(stokes.DirichletData(geometry.SUBSTRATE, (print_speed, 0.0)))
    else:
        length, friction = contact_slip
        x_end = float(fmesh.corners[2, 0]) + length

        def patch(x, x_end=x_end):
            return x[0] < x_end

        bcs += [stokes.DirichletData(geometry.SUBSTRATE, (print_speed, 0.0),
                                     where=lambda x, x_end=x_end: x[0] >= x_end),
                stokes.DirichletData(geometry.SUBSTRATE, 0.0, component=1, where=patch)]
        kwargs["slip"] = [stokes.NavierSlip(geometry.SUBSTRATE, friction, (print_speed, 0.0),
                                            where=patch)]
    if zero_penetration:
        H, h_b = fmesh.params["gap"], fmesh.params["bead_height"]
        if abs(h_b - H) > 1e-9 * H:
            raise ValueError(f"zero_penetration: expected the level-flow FS0 shape (h_b = H_g = "
                             f"{H} mm), found h_b = {h_b} mm")
        bcs += [stokes.DirichletData(geometry.FREE, 0.0, component=0,
                                     where=lambda x: x[0] < 0.0),
                stokes.DirichletData(geometry.FREE, 0.0, component=1,
                                     where=lambda x: x[0] > 0.0)]
        # every normal velocity is given: the gauge is p = 0 at the foot of Γ5 (the
        # stress-free plug of spec §1.3)
        kwargs.setdefault("pressure_pin", (fmesh.params["exit_x"], 0.0))
    flow = stokes.StokesFlow(fmesh, law, bcs, rate_scale=rate, **kwargs)
    flow.slip_length = 0.0 if contact_slip is None else float(max(contact_slip[0], 0.0))
    flow.navier_slip_length = 0.0 if slip_length is None else float(slip_length)
    flow.contact_stagnation = bool(contact_stagnation)
    if contact_stagnation:
        _pin_contact(flow, fmesh.corners[2])
    return flow


def _pin_contact(flow, point):
    """u_x = 0 at the contact vertex (v = 0 there already): appended to ``flow.bcs``.

    The dof is found once; the mesh moves but its topology does not, so the contact vertex
    stays the same dof.
    """
    from mpi4py import MPI

    from dolfinx import fem

    sub = flow.W.sub(0).sub(0)
    space = sub.collapse()[0]
    tol = 1e-9 * max(1.0, float(np.abs(point).max()))
    dofs = fem.locate_dofs_geometrical(
        (sub, space), lambda x: np.hypot(x[0] - point[0], x[1] - point[1]) < tol)
    if flow.comm.allreduce(len(dofs[0]), op=MPI.SUM) == 0:
        raise RuntimeError(f"contact stagnation: no velocity dof at the contact point {point}")
    flow.bcs.append(fem.dirichletbc(fem.Function(space), dofs, sub))
