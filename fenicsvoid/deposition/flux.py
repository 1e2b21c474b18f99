# SPDX-License-Identifier: MIT
"""Mass conservation and the kinematic condition of a solved deposition flow, measured.

Two measures of how well a computed free surface holds mass and the kinematic condition
(spec 07 §1.4, §7 V4):

* :func:`section_fluxes` — the flux ∫ u·n ds through cross-sections that cut the domain in
  two, relative to the inlet flux Q = U_in·W_in, against what mass conservation gives:

  - ``nozzle``: horizontal lines y = c across the whole nozzle (H_g < c < Γ1), downward flux
    Q;
  - ``bead``: vertical lines x = c from the substrate to the top free surface (D/2 < c <
    x_exit), flux Q;
  - ``front``: the melt under and ahead of the nozzle, cut by the polyline from the substrate
    at x = c (left surface < c < D/2) up to y = H_g/2 and along it to the left free surface;
    ``front_lip``: the same up to the lips' plane and along it to the left lip. What lies left
    of it is closed by the left free surface and the substrate: the flux through it is 0
    exactly, and whatever leaks through the left free surface (the contact point's leak,
    spec §1.4) shows here.

  The error of a section is ``|flux − expected| / Q``. The line integrals are composite
  Gauss–Legendre rules (4 points on each of ``segments`` equal pieces) of the P2 velocity,
  which is smooth inside a cell but not across cell edges: the pieces that straddle an edge
  are the only quadrature error (measured on a 2.3e4-dof FS0 mesh: doubling the pieces from
  200 changes the flux ratios by ≤ 3.3e-7).
* :func:`kinematic_outside` — the vertex-wise max ``|u·n|/|u|`` of the free-surface sides outside
  disks of a radius (default D/50) around the lips and the contact point (spec §1.4's
  criterion, spec §1.7's singular points left out), with the surface normals of
  :meth:`fenicsvoid.deposition.free_surface.Surface.normals`.
"""

import numpy as np

from fenicsvoid.deposition import fields

__all__ = ["kinematic_outside", "section_fluxes"]

_GAUSS = np.polynomial.legendre.leggauss(4)


def _line_flux(mesh, u, a, b, segments):
    """∫ u·n ds along the straight line a → b, n = the line's direction turned by −90°."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    t, w = _GAUSS
    s = (np.arange(segments)[:, None] + 0.5 * (t[None, :] + 1.0)) / segments
    pts = a[None] + s.reshape(-1, 1) * (b - a)[None]
    (uv,), found = fields.evaluate_functions(mesh, [u], pts)
    if not found.all():
        raise RuntimeError(f"section flux: {int((~found).sum())} quadrature points of the "
                           f"section {a.tolist()} → {b.tolist()} lie outside the mesh")
    d = b - a
    normal = np.array([d[1], -d[0]])           # |normal| = |d|: the Jacobian included
    weights = np.tile(0.5 * w / segments, segments)
    return float(np.sum(weights * (uv @ normal)))


def _interp(xq, xp, fp):
    if xp[0] > xp[-1]:
        xp, fp = xp[::-1], fp[::-1]
    return float(np.interp(xq, xp, fp))


def section_fluxes(flow, nozzle, surfaces, inlet_flux, *, counts=(8, 12, 6), segments=200):
    """Flux errors through the nozzle, bead and front cross-sections (module docstring).

    Collective.

    Args:
        flow: solved :class:`fenicsvoid.deposition.stokes.StokesFlow` (mm, mm/s).
        nozzle: its :class:`fenicsvoid.deposition.geometry.NozzleGeometry`.
        surfaces: the free-surface sides ``[top, left]`` (:class:`free_surface.Surface`).
        inlet_flux: Q, mm²/s.
        counts: number of sections of the nozzle, the bead and the front.
        segments: quadrature pieces per straight line.

    Returns:
        dict: ``"sections"`` a list of ``(kind, c, flux/Q, error)`` rows, ``"max_error"``
        over all of them and ``"max_error_<kind>"`` per kind.
    """
    g = nozzle
    u = flow.w.sub(0).collapse()
    mesh = flow.mesh
    top, left = surfaces[0].points, surfaces[1].points
    Q = float(inlet_flux)
    rows = []
    # nozzle: y = c across the nozzle, from the left wall to the right wall (downward normal)
    for c in np.linspace(g.gap, g.inlet_y, counts[0] + 2)[1:-1]:
        half = float(g.wall_x(c))
        flux = _line_flux(mesh, u, (-half, c), (half, c), segments)
        rows.append(("nozzle", float(c), flux / Q, abs(flux / Q - 1.0)))
    # bead: x = c from the substrate to the top surface (normal +x)
    x_right = 0.5 * g.capillary_width
    for c in x_right + (g.exit_x - x_right) * np.linspace(0.0, 1.0, counts[1] + 2)[1:-1] ** 1.5:
        h = _interp(c, top[:, 0], top[:, 1])
        flux = _line_flux(mesh, u, (c, 0.0), (c, h), segments)
        rows.append(("bead", float(c), flux / Q, abs(flux / Q - 1.0)))
    # front: (c, 0) → (c, y_f) → the left surface at y_f (y_f = H_g/2: "front"; y_f = H_g,
    # ending at the left lip: "front_lip"), normals +x then +y: out of the region below y_f
    # left of x = c, closed by the left free surface and the substrate
    x_contact = float(left[-1, 0])
    for kind, y_f in (("front", 0.5 * g.gap), ("front_lip", g.gap)):
        x_f = _interp(y_f, left[:, 1], left[:, 0])
        lo = max(x_contact, float(left[left[:, 1] <= y_f, 0].max()))
        for c in lo + (x_right - lo) * np.linspace(0.0, 1.0, counts[2] + 2)[1:-1]:
            flux = _line_flux(mesh, u, (c, 0.0), (c, y_f), segments)
            flux += _line_flux(mesh, u, (c, y_f), (x_f, y_f), segments)
            rows.append((kind, float(c), flux / Q, abs(flux / Q)))
    out = {"sections": rows, "max_error": max(r[3] for r in rows)}
    for kind in ("nozzle", "bead", "front", "front_lip"):
        out[f"max_error_{kind}"] = max(r[3] for r in rows if r[0] == kind)
    return out


def kinematic_outside(flow, fmesh, surfaces, radius):
    """Vertex-wise max ``|u·n|/|u|`` of the free-surface sides outside disks around the corners.

    Collective.

    Args:
        flow: solved :class:`fenicsvoid.deposition.stokes.StokesFlow`.
        fmesh: its :class:`fenicsvoid.deposition.geometry.FlowMesh`.
        surfaces: the sides (:class:`free_surface.Surface`), lips first.
        radius: of the disks around the lips and the contact point, mm.

    Returns:
        ``(max, where)``: the largest value and the vertex (2,) where it is.
    """
    u = flow.w.sub(0).collapse()
    corners = [fmesh.corners[:-1] if len(surfaces) > 1 else fmesh.corners]
    corners += [s.points[-1:] for s in surfaces[1:]]
    corners = np.vstack(corners)
    worst, where = 0.0, None
    for s in surfaces:
        (uv,), found = fields.evaluate_functions(fmesh.mesh, [u], s.points)
        if not found.all():
            raise RuntimeError("kinematic residual: free-surface vertices outside the mesh")
        n = s.normals()
        speed = np.linalg.norm(uv, axis=1)
        r = np.abs(np.sum(uv * n, axis=1)) / np.where(speed > 0, speed, np.inf)
        dist = np.linalg.norm(s.points[:, None, :] - corners[None], axis=2).min(axis=1)
        ok = (dist >= radius) & (speed > 1e-6 * speed.max())
        ok[0] = False
        if s.name == "left":
            ok[-1] = False
        if ok.any():
            k = int(np.argmax(np.where(ok, r, -1.0)))
            if r[k] > worst:
                worst, where = float(r[k]), s.points[k].copy()
    return worst, where
