# SPDX-License-Identifier: MIT
"""Free surface Γ3: kinematic iteration with spine-based mesh motion (spec 07 §1.4 FS1).

The flow is solved with Γ3 traction-free (σ·n = 0, the natural condition); the surface is then
moved so that it becomes the streamline through its pinned lip point, and the mesh follows. The
streamline is found from a stream function ψ (u = ∂ψ/∂y, v = −∂ψ/∂x; spec §1.4 "∇²ψ = −ω or
flux integration"), one of two (``iterate(stream=...)``):

* ``"flux"``: flux integration along the surface polyline itself,
  ψ(P_k) − ψ(lip) = ∫ u·n ds over the facets from the lip to vertex k
  (:func:`polyline_flux`, exact for the P2 trace). At its fixed point no surface facet
  carries flux but the one at the contact point: the top side's distributed leak is gone
  (measured on the bundled cases' mesh with the contact formulation below: 6.4e-4 of Q
  through the top side with the projection, 2.7e-5 with flux integration).
* ``"projection"`` (the default, and the scene's): the Neumann projection ``∫ ∇ψ·∇φ dx =
  ∫ (−v, u)·∇φ dx`` (P2, pinned at one point) evaluated at the vertices. ψ_h is not the
  stream function of u_h, so vertices on its contour still let u_h through the facets
  between them (± a few 1e-4 of Q per side). With the scene's contact patch these errors
  partly cancel the contact leak: on the bundled Newtonian case the leak is 3.3e-3 of Q with
  the projection and 4.2e-3 with flux integration, which puts all of it at the contact
  facet; flux integration is for the contact formulation below.

Each surface vertex moves along its spine by one linearised step towards the contour ψ =
ψ_lip of its side, under-relaxed by β:

* top side ``y = h(x)`` (vertical spines): ``Δy = β (ψ_lip − ψ)/u``;
* left side ``x = g(y)`` (horizontal spines): ``Δx = β (ψ − ψ_lip)/v``.

The mesh moves algebraically along the same spines: vertices right of the right lip and below
the capillary entrance (the bead; die swell: right of the die exit) are scaled in y by
``h_new(x)/h_old(x)`` — the nozzle's wide part above the capillary, which also lies right of
the lip's x, stays fixed; vertices
below the nozzle exit plane and left of the right lip are mapped in x linearly between the left
surface and the line x = D/2. No remeshing: the topology, the dofs and the compiled forms stay.

Choices the spec leaves open:

* Convergence (spec §1.4, adapted): the iteration stops at its fixed point, when the largest
  vertex move is below ``move_tolerance``·L (1e-4); a run that does not get there in
  ``max_iterations`` raises :class:`FreeSurfaceError` with the history. The kinematic residual
  ``sqrt(Σ (u·n)² ℓ / Σ |u|² ℓ)`` over the surface vertices (ℓ: the vertex's share of the
  surface length; lips and the contact point excluded) is recorded and compared with
  ``tolerance`` (1e-3) in ``History.converged_residual``, which the scene reports. At the
  fixed point it is a discretisation measure, not an iteration error: the vertices lie on the
  ψ contour and what remains comes from the vertices next to the singular points — the lips
  (stick–slip, spec §1.7) and the contact point, where the vertex-wise ``max |u·n|/|u|``
  (``residual_max``) stays at a few 1e-2 while the surface no longer moves. The same two
  measures without the vertices within ``exclude_radius`` (D/20) of the lips and the contact
  point are recorded as ``residual_outside`` / ``residual_max_outside`` (spec §1.7: report
  the singular points, do not hide them). The normal at a vertex is that of the quadratic
  through it and its two neighbours: the chord through the neighbours is only first order on
  the graded surface spacing and alone put ≈ 1 % into the residual of the left side.
  The spec's criterion (§1.4: ``max |u·n|/|u| < 1e-3``) is compared outside the disks
  (``converged_residual_outside``); the RMS over all vertices is ``converged_residual``.
  Measured (deposition, Newtonian, slip patch of 2 cells; ``scripts/bench_deposition.py``,
  MeshSizes scaled by f, β = 0.7, move tolerance 1e-4 D): max outside the disks 2.78e-3 /
  2.12e-3 / 1.59e-3 / 8.1e-4 at f = 3 / 2 / 1.5 / 1 (23.7k / 48.6k / 82k / 178k dofs), RMS
  outside 1.7e-3 / 6.7e-4 / 5.7e-4 / 4.5e-4, RMS with the disks 1.3e-2 / 1.1e-2 / 9.5e-3 /
  7.5e-3 (max 5.1e-2 … 3.2e-2: the singular points). These maxima are not converged in the
  iteration: the residual is a slope error, and a position tolerance of 1e-4 D leaves slopes
  of order 1e-4 D / h_surface ≈ 1e-2 on the finest surface spacing. On the bundled cases'
  mesh (f = 2 with the f = 1 surface size D/80, 57.5k dofs) the max outside the disks is
  2.1e-3 (β = 0.5) or 9.2e-4 (β = 0.7) at 1e-4 D, and both iterations reach the same fixed
  point at 1e-6 D (19 / 14 iterations): 1.53e-3, at the left side's vertices 0.14–0.24 mm from
  the contact point, ≤ 6.9e-4 on the top side. Outside larger disks (β = 0.5, 1e-5 D, max
  1.48e-3 at D/20): 9.7e-4 at D/16.7, 6.7e-4 at D/13.3, 4.5e-4 at D/10. So the contact region
  of the moving contact line reaches beyond D/20: on that mesh the spec's criterion holds
  outside D/16.7, not outside D/20 — reported, not met. The power law n = 0.45 on that mesh
  (β = 0.7, 1e-4 D): RMS 7.2e-4, max 2.0e-3, at the left side 0.18 mm from the contact point.
* Under-relaxation β = 0.5 (spec: 0.3–0.7) and a cap on each move of ``max_step``·D (0.05):
  robust against the large linearised steps next to the lips, where u → 0.
* The contact point of the left side with the moving substrate (a moving-contact-line
  singularity, spec §1.4) is placed where the chord from the last free vertex along that
  vertex's velocity meets y = 0 (a streamline extrapolation). With no slip up to the contact
  the melt there moves at V_s, so u·n = 0 would need a surface tangent to the substrate
  (a 180° contact angle) that a polyline with horizontal spines cannot represent; the flux
  through the last surface facet, ≈ V_s × the height of the last free vertex, is the whole
  mass-balance error (0.37 % of Q on the main-job mesh). The scene therefore puts a short
  Navier-slip patch on Γ4 next to the contact point (spec §1.4; default 2 contact cells, free
  slip, :mod:`fenicsvoid.deposition.problems`); sensitivity on the main-job mesh (patch 0 /
  2 / 10 cells): leak 0.375 / 0.330 / 0.259 % of Q, bead height 1.2045 / 1.2040 / 1.2031 mm,
  pressure drop 618.1 / 617.7 / 617.2 kPa, contact x −1.406 / −1.413 / −1.434 mm. The leak
  falls with the patch and with h_contact; it does not vanish because the patch is shorter
  than the region where the substrate drags the surface. Free vertices of the left side whose
  ``|v| < 0.05 |u|`` (surface nearly parallel to the horizontal spine) move with their upper
  neighbour.
* The top side's end on Γ5 is free; its height must come out ≈ h_b (reported).

Contact line, measured (issue 16; :mod:`fenicsvoid.deposition.flux` measures the flux through
cross-sections of the nozzle, the bead and the front region against Q, and the vertex-wise
max ``|u·n|/|u|`` outside D/50 of the lips and the contact point). With the 2-cell free-slip
patch the melt enters through the last facet of the left side: on the bundled cases' mesh
(57.5k dofs, Newtonian, β = 0.7) the front region gains, and every bead section carries,
4.1e-3 of Q too much (≈ V_s × the height of the last free vertex: the contact vertex moves at
≈ 0.9 V_s). Any path from the left lip to the substrate carries the same flux ψ_substrate −
ψ_lip (div u = 0, v = 0 on Γ4), so no placement of the vertices at a fixed flow changes the
total leak: it is a property of the flow at the contact, not of the iteration. The
formulation that holds mass there (``problems.deposition_flow(slip_length=ℓ_s,
contact_stagnation=True)``):

* the contact-line model: Navier slip with slip length ℓ_s on the whole of Γ4 (tangential
  traction −(μ_ref/ℓ_s)(u_x − V_s), v = 0) and u = 0 at the contact vertex (v = 0 on Γ4 and
  u·n = 0 on Γ3 at a corner whose angle is not 180°: with slip the melt stagnates at the
  contact line, which is at rest in the nozzle frame); the contact angle is free (the
  streamline rule above places the contact point);
* contact cells of h_corner/9 or finer (``MeshSizes.contact``, ``[solver] h_contact``; the
  leak is the contact facet's, and the horizontal spines stretch the last facets to ≈ 3×
  h_contact along the slanted surface), β = 0.35 (at β = 0.7 the contact point oscillates
  with growing amplitude once its cells are below ≈ D/600: the velocity of the last free
  vertex, next to the stagnation point, turns with the contact x) and moves to 1e-5 D (at
  1e-4 D the unconverged vertex positions still leave ≈ 1e-4 of Q).

Measured on the bundled cases' mesh (h_corner D/100, h_surface D/80, flux integration; the
largest flux error of the bead / front / nozzle sections, bead height mm, contact x mm,
pressure drop kPa):

===============================  ========================  ======  ======  =====
model, h_contact, β (Newtonian)  flux errors               h_exit  x_c     Δp
===============================  ========================  ======  ======  =====
patch 2 cells, D/300, 0.7        4.1e-3 / 4.0e-3 / 3.9e-5  1.2049  −1.422  620.6
ℓ_s = D/100, D/300, 0.7          5.5e-4 / 4.6e-4 / 3.9e-5  1.2007  −1.535  613.5
ℓ_s = 0.03 D, D/300, 0.7         4.4e-4 / 3.7e-4 / 3.9e-5  1.2005  −1.656  608.4
ℓ_s = D/10, D/300, 0.7           3.3e-4 / 2.4e-4 / 3.9e-5  1.2004  −2.070  602.1
ℓ_s = D/30, D/900, 0.35          6.9e-5 / 5.6e-5 / 3.5e-5  1.2001  −1.664  607.5
===============================  ========================  ======  ======  =====

The power law n = 0.45 (same mesh, ℓ_s = D/30, β 0.35): with contact cells D/900 3.2e-4 /
2.9e-4 / 6.3e-5 (h_exit 1.2004, x_c −1.709, Δp 838.1 kPa), with D/2640 (h_corner/26)
1.0e-4 / 6.0e-5 / 7.1e-5 (h_exit 1.2001, x_c −1.698, Δp 837.2 kPa, 74 s on 2 ranks): the
shear-thinning melt reaches the contact faster (``|u|`` ≈ 60 mm/s at the last free vertex against
≈ 30 for the Newtonian one) and needs the finer contact cells. The iteration is fragile in
the contact cell size: the Newtonian flow on D/2640 contact cells did not converge in 80
iterations at β = 0.35 (moves ≈ 1e-2 D), nor on the bench's f = 2 rung (h_surface D/40) with
D/2700 cells; the bench uses h_corner/9 (``scripts/bench_deposition.py``). The bundled cases'
mesh with the contact at D/2640 and h_surface D/120 (Newtonian, ℓ_s = D/30, 1e-5 D): lips D/1585,
β 0.35: 36 iterations, max ``|u·n|/|u|`` outside D/50 1.17e-3, sections ≤ 4.0e-5 of Q; lips D/2264,
β 0.35: 73 iterations, 1.01e-3, 4.0e-5; lips D/3170, β 0.25: 32 iterations, 9.8e-4, 3.6e-5
(Δp 603.9 / 603.7 / 603.6 kPa, contact x −1.6454 / −1.6448 / −1.6442 mm) — the bundled
Newtonian cases' settings.

Sensitivity to the slip length (``scripts/bench_deposition.py --quick``, ladder ``slip``: 29.8k
dofs, h_contact = h_corner/9 = D/600, β 0.35, 1e-5 D), ℓ_s = D/300 / D/100 / D/30 / D/10:
bead-section flux error 1.9e-4 / 1.3e-4 / 1.1e-4 / 7.3e-5, front 2.2 / 1.8 / 1.7 / 1.6e-4,
contact x −1.474 / −1.523 / −1.664 / −2.053 mm, pressure drop 614.7 / 612.2 / 606.6 / 601.2 kPa
(the patch: 619.2), bead height 1.2002–1.2001 mm. The contact point moves
upstream with ℓ_s (the melt slips further before the substrate drags it), the pressure drop
falls by 2 % over two decades of ℓ_s, the bead height does not move. ℓ_s → 0 with the stagnation
point is singular (u = 0 at the contact vertex next to a substrate moving at V_s); the no-slip
limit of the slip condition itself is tested on the FS0 shape
(``tests/test_deposition_contact.py``: ℓ_s = 1e-6 D reproduces no slip to 2e-7).

Sections that end at the left lip carry a further ≈ 3e-4 of Q on this mesh (3.3e-4 with the last
row; the FS0 shape, where u·n = 0 is imposed, has it too: Taylor–Hood's local divergence at the
stick–slip point). The vertex-wise max ``|u·n|/|u|`` outside D/50 is 1.3–2.4e-2 with any contact
model, at the third and fourth vertices from the left lip: the lip singularity, which the
contact model does not touch (outside D/20: 1.3–2.2e-3). Both are the lips' resolution: with the
slip formulation (ℓ_s = D/30, h_contact D/900, flux integration, β 0.35, 1e-5 D) and only the
lips refined, h_corner D/400 / D/800 / D/1600 give max ``|u·n|/|u|`` outside D/50 of 1.9e-3 / 1.4e-3
/ 1.2e-3 and lip-section flux errors 1.1e-4 / 8.3e-5 / 6.5e-5 (the pressure drop 605.0 / 604.3 /
603.9 kPa against 607.5 at D/100: the lip singularity's share), the largest residual then sits
0.18 mm down the left side, set by the D/80 surface facets. On the bench's ``fine`` rung
(``scripts/bench_deposition.py``: the bundled cases' bulk mesh, h_surface D/120, h_contact
D/2640; h_corner D/1600 Newtonian, D/3170 power law; 71.7k / 72.8k dofs, 24 / 80 s on 2 ranks)
every cross-section holds the inlet flux within 4.0e-5 (Newtonian) and 9.8e-5 (power law) of Q,
the bead height is 1.20002 / 1.20011 mm, and max ``|u·n|/|u|`` outside D/50 is 1.18e-3 (Newtonian:
at the left lip, 0.087 mm away) and 9.5e-4 (power law). The Newtonian iteration on the D/3170
lips did not converge in 80 steps.
Tried and dropped: a secant on the contact x driven by the left side's flux (with the contact
held, the last free vertex runs away: no surface of the lip's streamline ends there), and the
last free facet continued straight as the contact rule (it oscillated as the streamline rule
does at β = 0.7).
"""

import dataclasses

from mpi4py import MPI

import numpy as np

from fenicsvoid import compat, progress
from fenicsvoid.deposition import fields, geometry

__all__ = ["FreeSurfaceError", "Surface", "iterate", "polyline_flux", "stream_function",
           "surface_vertices"]


class FreeSurfaceError(RuntimeError):
    """The kinematic iteration did not converge; the message holds the history."""


@dataclasses.dataclass
class Surface:
    """One side of Γ3 as its ordered vertices.

    Attributes:
        name: "top" (y = h(x)) or "left" (x = g(y)).
        points: (k, 2) vertices from the pinned lip to the free end, mm.
    """

    name: str
    points: np.ndarray

    @property
    def spine(self):
        """Index of the moving coordinate: 1 (y) for the top side, 0 (x) for the left side."""
        return 1 if self.name == "top" else 0

    def normals(self):
        """Unit normals (k, 2) at the vertices.

        The normal of the quadratic through each vertex and its two neighbours (chord-length
        parameter; second order on non-uniform spacing); of the end chords at the ends.
        """
        P = self.points
        t = np.zeros_like(P)
        h1 = np.linalg.norm(P[1:-1] - P[:-2], axis=1)[:, None]
        h2 = np.linalg.norm(P[2:] - P[1:-1], axis=1)[:, None]
        t[1:-1] = (h2 ** 2 * (P[1:-1] - P[:-2]) + h1 ** 2 * (P[2:] - P[1:-1])) \
            / (h1 * h2 * (h1 + h2))
        t[0], t[-1] = P[1] - P[0], P[-1] - P[-2]
        t /= np.linalg.norm(t, axis=1)[:, None]
        return np.column_stack([-t[:, 1], t[:, 0]])


def surface_vertices(fmesh):
    """Coordinates of every vertex on Γ3 (facet tag FREE), on every rank, unique, mm (collective).

    Returns:
        (k, 2) array.
    """
    from dolfinx import fem

    mesh = fmesh.mesh
    S = compat.function_space(mesh, 1)
    ft = fmesh.facet_tags
    dofs = fem.locate_dofs_topological(S, 1, ft.indices[ft.values == geometry.FREE])
    x = S.tabulate_dof_coordinates()[dofs, :2]
    if len(x):
        # snap to the geometry nodes: the tabulated coordinates carry rounding of the map
        from scipy.spatial import cKDTree

        nodes = mesh.geometry.x[:, :2]
        _, nearest = cKDTree(nodes).query(x)
        x = nodes[nearest].copy()
    allx = np.vstack(mesh.comm.allgather(x))
    scale = max(np.abs(allx).max(), 1.0) if allx.size else 1.0
    _, index = np.unique(np.round(allx / scale, 12), axis=0, return_index=True)
    return allx[np.sort(index)]


def split_surface(vertices, fmesh):
    """Order Γ3's vertices into its sides (top; and left for the deposition), lips first."""
    kind = fmesh.kind
    if kind == "swell":
        v = vertices[np.argsort(vertices[:, 0])]
        return [Surface("top", v)]
    r = 0.5 * fmesh.params["capillary_width"]
    top = vertices[vertices[:, 0] > 0.0]
    left = vertices[vertices[:, 0] <= 0.0]
    top = top[np.argsort(top[:, 0])]
    left = left[np.argsort(-left[:, 1])]
    if abs(top[0, 0] - r) > 1e-9 * r or abs(left[0, 0] + r) > 1e-9 * r:
        raise RuntimeError("free surface: the surface vertices do not start at the lips "
                           f"({top[0]}, {left[0]})")
    return [Surface("top", top), Surface("left", left)]


def stream_function(flow, pin):
    """Stream function ψ (P2, mm²/s) of the flow's velocity, ψ(pin) = 0 (collective).

    Args:
        flow: solved :class:`fenicsvoid.deposition.stokes.StokesFlow`.
        pin: (2,) point, a mesh vertex.

    Returns:
        The Function ψ.
    """
    import ufl
    from dolfinx import fem
    from dolfinx.fem import petsc as fpetsc

    from fenicsvoid import solvers

    mesh = flow.mesh
    S = compat.function_space(mesh, 2)
    psi, phi = ufl.TrialFunction(S), ufl.TestFunction(S)
    u = flow.velocity()
    tol = 1e-9 * max(1.0, float(np.abs(pin).max()))
    dofs = fem.locate_dofs_geometrical(
        S, lambda x: np.hypot(x[0] - pin[0], x[1] - pin[1]) < tol)
    if mesh.comm.allreduce(len(dofs), op=MPI.SUM) == 0:
        raise RuntimeError(f"stream function: no dof at the pin point {pin}")
    zero = fem.Function(S)
    bc = fem.dirichletbc(zero, dofs)
    a = fem.form(ufl.inner(ufl.grad(psi), ufl.grad(phi)) * ufl.dx)
    L = fem.form(ufl.inner(ufl.as_vector([-u[1], u[0]]), ufl.grad(phi)) * ufl.dx)
    A = fpetsc.assemble_matrix(a, bcs=[bc])
    A.assemble()
    b = fpetsc.assemble_vector(L)
    fpetsc.apply_lifting(b, [a], [[bc]])
    from petsc4py import PETSc

    b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
    fpetsc.set_bc(b, [bc])
    out = fem.Function(S)
    ksp = solvers.linear_solver(A, mesh.comm, solvers.prefix("deposition", "streamfunction"))
    try:
        solvers.solve(ksp, b, compat.petsc_vector(out))
    finally:
        ksp.destroy()
        A.destroy()
        b.destroy()
    out.x.scatter_forward()
    return out


_GAUSS3 = np.polynomial.legendre.leggauss(3)


def polyline_flux(mesh, u, points):
    """Cumulative flux ∫ u·n ds along a polyline from its first vertex (collective).

    n is the right-hand normal of the traversal direction (the direction turned by −90°), so
    the value at vertex k is ψ(P_k) − ψ(P_0) for the stream function of spec 07 §1.4 (u =
    ∂ψ/∂y, v = −∂ψ/∂x): the "flux integration" stream function, evaluated on the discrete
    boundary itself. u·n is quadratic along a straight facet of the P2 field, and the
    3-point Gauss rule on each facet is exact for it.

    Args:
        mesh: the mesh of ``u``.
        u: the P2 velocity Function.
        points: (k, 2) polyline vertices (mesh vertices: the facets are mesh facets).

    Returns:
        (k,) array, 0 at the first vertex.
    """
    t, w = _GAUSS3
    a, b = points[:-1], points[1:]
    s = 0.5 * (t + 1.0)
    q = a[:, None, :] + s[None, :, None] * (b - a)[:, None, :]
    (uv,), found = fields.evaluate_functions(mesh, [u], q.reshape(-1, 2))
    if not found.all():
        raise RuntimeError(f"free surface: {int((~found).sum())} quadrature points of the "
                           "surface facets not located in the mesh")
    d = b - a
    normal = np.column_stack([d[:, 1], -d[:, 0]])
    uv = uv.reshape(len(a), len(t), 2)
    facet = 0.5 * np.einsum("j,kjc,kc->k", w, uv, normal)
    return np.concatenate([[0.0], np.cumsum(facet)])


def flux_scale(flow):
    """Q = ½ ∫ |u·n| ds over the whole boundary: the flux through the domain (collective).

    The compiled form is kept on the flow (its mesh moves in place, its topology does not).
    """
    import ufl
    from dolfinx import fem

    form = getattr(flow, "_flux_scale_form", None)
    if form is None:
        form = fem.form(abs(ufl.dot(flow.velocity(), flow.n)) * flow.ds)
        flow._flux_scale_form = form
    return 0.5 * float(flow.comm.allreduce(fem.assemble_scalar(form), op=MPI.SUM))


def kinematic_residual(surface, u, corners=None, radius=0.0):
    """The kinematic residuals of one side: vertex-wise maximum and length-weighted RMS.

    Largest |u·n|/|u| over the vertices with |u| > 1e-6 max|u| (lips and the contact point
    excluded), and ``sqrt(Σ (u·n)² ℓ / Σ |u|² ℓ)`` (module docstring). With ``corners``
    ((k, 2) points) and ``radius`` > 0, the vertices closer than ``radius`` to a corner are
    left out too (spec 07 §1.7: the measure outside the singular points).
    """
    n = surface.normals()
    speed = np.linalg.norm(u, axis=1)
    un = np.abs(np.sum(u * n, axis=1))
    ok = speed > 1e-6 * speed.max()
    ok[0] = False
    if surface.name == "left":
        ok[-1] = False  # the contact point: u = V_s e_x, the chord angle is the contact angle
    if corners is not None and radius > 0:
        dist = np.linalg.norm(surface.points[:, None, :] - np.asarray(corners)[None], axis=2)
        ok &= dist.min(axis=1) >= radius
    P = surface.points
    ell = np.zeros(len(P))
    seg = np.linalg.norm(np.diff(P, axis=0), axis=1)
    ell[:-1] += 0.5 * seg
    ell[1:] += 0.5 * seg
    rms = np.sqrt(np.sum(un[ok] ** 2 * ell[ok]) / np.sum(speed[ok] ** 2 * ell[ok]))
    return float(np.max(un[ok] / speed[ok])), float(rms)


def _interp(xq, xp, fp):
    """Piecewise-linear interpolation for increasing or decreasing xp (numpy)."""
    if xp[0] > xp[-1]:
        xp, fp = xp[::-1], fp[::-1]
    return np.interp(xq, xp, fp)


def move_mesh(fmesh, old, new):
    """Move the mesh vertices along the spines from the old to the new surfaces (module doc)."""
    x = fmesh.mesh.geometry.x
    for s_old, s_new in zip(old, new, strict=True):
        if s_old.name == "top":
            x0 = s_old.points[0, 0]
            # Only the bead under and right of the lip moves; the nozzle's wide part (right of
            # the lip's x, above the capillary entrance) is fixed geometry.
            sel = (x[:, 0] > x0) & (x[:, 1] < fmesh.params.get("capillary_entrance_y", np.inf))
            ratio = _interp(x[sel, 0], s_old.points[:, 0], s_new.points[:, 1]) / \
                _interp(x[sel, 0], s_old.points[:, 0], s_old.points[:, 1])
            x[sel, 1] *= ratio
        else:
            x_ref = 0.5 * fmesh.params["capillary_width"]
            y_lip = s_old.points[0, 1]
            sel = (x[:, 1] < y_lip) & (x[:, 0] < x_ref)
            y = x[sel, 1]
            g_old = _interp(y, s_old.points[:, 1], s_old.points[:, 0])
            g_new = _interp(y, s_old.points[:, 1], s_new.points[:, 0])
            x[sel, 0] = x_ref + (x[sel, 0] - x_ref) * (x_ref - g_new) / (x_ref - g_old)


HISTORY_UNITS = {
    "iteration": "", "kinematic_residual": "", "kinematic_residual_max": "", "max_move": "",
    "end_height": "m", "contact_x": "m", "contact_flux": "",
    "kinematic_residual_outside_corners": "", "kinematic_residual_max_outside_corners": "",
}
"""Units of the columns of :meth:`History.as_columns` (SI; lengths converted from mm)."""


@dataclasses.dataclass
class History:
    """Per-iteration record of the kinematic iteration.

    ``contact_flux``: the flux through the left side, ∫ u·n ds / Q (Q = :func:`flux_scale`),
    i.e. the contact point's leak (deposition only). ``end_height`` and ``contact_x`` are in the
    mesh's length unit (mm), ``move`` in units of the length scale; :meth:`as_columns` gives
    the record in SI.
    """

    residual_max: list = dataclasses.field(default_factory=list)
    residual: list = dataclasses.field(default_factory=list)
    move: list = dataclasses.field(default_factory=list)
    end_height: list = dataclasses.field(default_factory=list)
    contact_x: list = dataclasses.field(default_factory=list)
    residual_max_outside: list = dataclasses.field(default_factory=list)
    residual_outside: list = dataclasses.field(default_factory=list)
    contact_flux: list = dataclasses.field(default_factory=list)
    converged_residual: bool | None = None
    converged_residual_outside: bool | None = None

    def as_columns(self, *, length_unit=1e-3):
        """Columns for a CSV, SI: one row per iteration (units: :data:`HISTORY_UNITS`).

        ``iteration``; the kinematic residuals (RMS and max of ``u·n/|u|``, with and without
        the corner disks) and ``contact_flux`` (∫ u·n ds / Q), dimensionless; ``max_move``, the
        largest vertex move in units of the length scale (D or H), dimensionless; and the two
        lengths ``end_height`` (the top surface's height at its last vertex, Γ5) and
        ``contact_x`` (the contact point's x), which the iteration records in the mesh's unit
        (mm in the deposition and die-swell problems) and which are returned in m.

        Args:
            length_unit: metres per mesh length unit (1e-3: the solver works in mm).

        Returns:
            Ordered dict, column name → array (iterations,).
        """
        k = len(self.residual)
        cols = {"iteration": np.arange(1, k + 1), "kinematic_residual": self.residual,
                "kinematic_residual_max": self.residual_max, "max_move": self.move,
                "end_height": np.asarray(self.end_height, dtype=float) * length_unit}
        if self.contact_x:
            cols["contact_x"] = np.asarray(self.contact_x, dtype=float) * length_unit
        if self.contact_flux:
            cols["contact_flux"] = self.contact_flux
        if self.residual_outside:
            cols["kinematic_residual_outside_corners"] = self.residual_outside
            cols["kinematic_residual_max_outside_corners"] = self.residual_max_outside
        return cols


def iterate(flow, *, length_scale, relaxation=0.5, tolerance=1e-3, move_tolerance=1e-4,
            max_step=0.05, max_iterations=40, pin=None, fixed=False, on_step=None,
            exclude_radius=0.05, stream="projection"):
    """Kinematic free-surface iteration FS1 (or one FS0 solve with ``fixed=True``).

    Args:
        flow: :class:`fenicsvoid.deposition.stokes.StokesFlow` with Γ3 traction-free.
        length_scale: D (deposition) or H (die swell), mm: unit of the move tolerances.
        relaxation: β ∈ (0, 1].
        tolerance: compared, at the fixed point, with the length-weighted RMS of ``u·n/|u|`` over
            all free vertices (``History.converged_residual``) and with the spec's measure, the
            vertex-wise max ``|u·n|/|u|``, outside the corner disks
            (``History.converged_residual_outside``; module docstring).
        move_tolerance: on the largest vertex move, in units of ``length_scale``.
        max_step: cap on one vertex move, in units of ``length_scale``.
        max_iterations: before :class:`FreeSurfaceError`.
        pin: the point where ψ = 0 (default: the first side's lip).
        fixed: solve once on the current shape (FS0) and only report the residual.
        on_step: callback(iteration, history) after each step.
        exclude_radius: radius (units of ``length_scale``) of the disks around the lips and
            the contact point outside which the residual is also recorded
            (``History.residual_outside``); 0: not recorded.
        stream: the stream function the vertices are moved onto: ``"flux"`` (the cumulative
            flux through the surface polyline from its lip, :func:`polyline_flux`; its fixed
            point has no flux through any facet but the contact point's) or
            ``"projection"`` (the P2 projection :func:`stream_function`; module docstring).

    Returns:
        ``(surfaces, history)``: the converged sides (:class:`Surface`) and the :class:`History`.

    Raises:
        FreeSurfaceError: not converged in ``max_iterations`` (message with the history).
        SolverError: a flow solve failed.
    """
    if stream not in ("flux", "projection"):
        raise ValueError(f"stream: expected 'flux' or 'projection', found {stream!r}")
    history = History()
    options = dict(length_scale=length_scale, relaxation=relaxation, tolerance=tolerance,
                   move_tolerance=move_tolerance, max_step=max_step,
                   max_iterations=max_iterations, pin=pin, fixed=fixed, on_step=on_step,
                   exclude_radius=exclude_radius, stream=stream)
    return _kinematic_loop(flow, history, **options)


def _kinematic_loop(flow, history, *, length_scale, relaxation, tolerance, move_tolerance,
                    max_step, max_iterations, pin, fixed, on_step, exclude_radius, stream):
    """The FS1 iteration proper (:func:`iterate`), appending to ``history``."""
    fmesh = flow.fmesh
    surfaces = split_surface(surface_vertices(fmesh), fmesh)
    pin = surfaces[-1].points[0] if pin is None else np.asarray(pin, dtype=float)
    first = len(history.residual)
    for it in range(first + 1, first + max_iterations + 1):
        flow.solve(warm=it > 1)
        psi = stream_function(flow, pin) if stream == "projection" else None
        u_fn = flow.w.sub(0).collapse()
        new, worst, rms, move = [], 0.0, 0.0, 0.0
        worst_out, rms_out = 0.0, 0.0
        corners = np.vstack([fmesh.corners[:-1] if len(surfaces) > 1 else fmesh.corners]
                            + [sd.points[-1:] for sd in surfaces[1:]])
        for s in surfaces:
            evaluated = [u_fn] if psi is None else [u_fn, psi]
            values, found = fields.evaluate_functions(fmesh.mesh, evaluated, s.points)
            if not found.all():
                raise RuntimeError(f"free surface: vertices not located in the mesh: "
                                   f"{s.points[~found].tolist()}")
            uv = values[0]
            if psi is None:
                psi_v, target = polyline_flux(fmesh.mesh, u_fn, s.points), 0.0
            else:
                psi_v, target = values[1][:, 0], values[1][0, 0]
            res, r2 = kinematic_residual(s, uv)
            worst, rms = max(worst, res), max(rms, r2)
            if exclude_radius > 0:
                res, r2 = kinematic_residual(s, uv, corners, exclude_radius * length_scale)
                worst_out, rms_out = max(worst_out, res), max(rms_out, r2)
            if s.name == "top":
                speed = uv[:, 0]
                delta = (target - psi_v) / np.where(np.abs(speed) > 0, speed, np.inf)
            else:
                speed = uv[:, 1]
                delta = (psi_v - target) / np.where(np.abs(speed) > 0, speed, np.inf)
            delta[0] = 0.0
            if s.name == "left":
                weak = np.abs(uv[:, 1]) < 0.05 * np.linalg.norm(uv, axis=1)
                weak[0] = weak[-1] = False
                for k in range(1, len(delta) - 1):
                    if weak[k]:
                        delta[k] = delta[k - 1]
                # contact point: end of the chord from the last free vertex along its velocity
                # (streamline extrapolation to y = 0)
                P, uk = s.points[-2], uv[-2]
                slope = uk[0] / uk[1] if uk[1] < 0 else 0.0
                delta[-1] = (P[0] + delta[-2] - P[1] * slope) - s.points[-1, 0]
                flux_v = psi_v if psi is None else polyline_flux(fmesh.mesh, u_fn, s.points)
                history.contact_flux.append(float(flux_v[-1] - flux_v[0]) / flux_scale(flow))
            delta = relaxation * np.clip(delta, -max_step * length_scale,
                                         max_step * length_scale)
            points = s.points.copy()
            points[:, s.spine] += delta
            move = max(move, float(np.abs(delta).max()))
            new.append(Surface(s.name, points))
        history.residual_max.append(worst)
        history.residual.append(rms)
        if exclude_radius > 0:
            history.residual_max_outside.append(worst_out)
            history.residual_outside.append(rms_out)
        history.move.append(move / length_scale)
        history.end_height.append(float(surfaces[0].points[-1, 1]))
        if len(surfaces) > 1:
            history.contact_x.append(float(surfaces[1].points[-1, 0]))
        if on_step is not None:
            on_step(it, history)
        progress.log.info("free surface iteration %d: kinematic residual RMS %.2e, largest "
                          "move %.2e L", it, rms, move / length_scale)
        if fixed:
            return surfaces, history
        if move / length_scale < move_tolerance:
            history.converged_residual = rms < tolerance
            if exclude_radius > 0:
                history.converged_residual_outside = worst_out < tolerance
            return surfaces, history
        if not np.all(np.isfinite(move)):
            break
        move_mesh(fmesh, surfaces, new)
        flow.update_bcs()
        # the moved vertices themselves (exact mesh points, no rounding off the boundary)
        surfaces = split_surface(surface_vertices(fmesh), fmesh)
    rows = ", ".join(f"{r:.3g}/{m:.3g}" for r, m in zip(history.residual[first:],
                                                       history.move[first:], strict=True))
    raise FreeSurfaceError(f"free surface: not converged in {max_iterations} iterations "
                           f"(largest vertex move < {move_tolerance:g}·L not reached); "
                           f"kinematic residual/move history: {rows}")
