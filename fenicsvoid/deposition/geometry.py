# SPDX-License-Identifier: MIT
"""Planar geometries of the deposition flow, meshed by gmsh on one rank (spec 07 §1.2, §9.5).

Three domains, all in millimetres in the deposition frame of spec 07 §9.5 (x along the
substrate, +x = substrate motion, y up, substrate at y = 0, nozzle axis x = 0):

* :func:`channel_mesh` — a straight channel ``[0, L] × [−W/2, W/2]`` (checks V1–V3).
* :func:`swell_mesh` — half of a planar slit die ``[−L_die, 0] × [0, H]`` followed by the free
  jet ``[0, L_jet] × [0, h(x)]`` (check V5); symmetry line y = 0.
* :func:`deposition_mesh` — inlet Γ1, straight inlet, 30° contraction, capillary, sharp
  zero-thickness lips at (∓D/2, H_g), the gap, and the bead on the substrate Γ4 up to the exit Γ5.

Boundary tags (facets): :data:`INLET` Γ1, :data:`WALL` Γ2, :data:`FREE` Γ3, :data:`SUBSTRATE`
Γ4, :data:`EXIT` Γ5, and for the checks :data:`SYMMETRY` and :data:`OUTLET`. Cells: :data:`FLUID`.

Choices the spec leaves open (all [CHOICE], recorded in every run's summary):

* Default dimensions are spec 07 §9.5, preset L ("level flow"): D = 3.17, H_g = 1.20,
  W_in = 5.08, L_in = 2 W_in, α = 30°, L_cap = 2 D, bead length 15 from the right lip. None of
  them is from the source papers (§9: not reachable).
* The free surface Γ3 has two parts, each a polyline through given points: the left (leading)
  side ``x = g(y)``, y ∈ [0, H_g], from the left lip down to the contact point with the
  substrate, and the right (top) side ``y = h(x)``, x ∈ [D/2, x_exit], from the right lip to
  the exit. The initial (FS0) shape is a vertical line below the left lip and the horizontal
  line y = h_b (a quarter ellipse from the lip to h_b when h_b ≠ H_g).
* Mesh size (gmsh background field): ``h_bulk`` in the gap and bead, growing linearly to
  ``4 h_bulk`` over the nozzle height above the capillary entrance (the developed inflow is
  exact for P2 there); ramps from ``h_corner`` at the lips and the contact point and from
  ``h_surface`` along Γ3, both growing at rate ``growth``. Spec §1.6 asks D/30 bulk and D/300
  at the corners; the defaults of :class:`MeshSizes` are the coarse CI values (D/40, D/200).
* First-order (straight) cells: the free surface is a polyline of mesh vertices, moved by
  :mod:`fenicsvoid.deposition.free_surface`.
"""

import dataclasses
import math

import numpy as np

from fenicsvoid import compat

__all__ = ["EXIT", "FLUID", "FREE", "INLET", "OUTLET", "SUBSTRATE", "SYMMETRY", "WALL",
           "FlowMesh", "MeshSizes", "NozzleGeometry", "channel_mesh", "deposition_mesh",
           "swell_mesh"]

FLUID = 1
"""Cell tag of the melt."""
INLET, WALL, FREE, SUBSTRATE, EXIT, SYMMETRY, OUTLET = 1, 2, 3, 4, 5, 6, 7
"""Facet tags: Γ1 inlet, Γ2 nozzle wall, Γ3 free surface, Γ4 substrate, Γ5 bead exit, symmetry
line and channel/jet outlet of the checks."""


@dataclasses.dataclass(frozen=True)
class NozzleGeometry:
    """Dimensions of the planar nozzle, gap and bead, in mm (spec 07 §9.5 defaults).

    Attributes:
        capillary_width: D, mm.
        gap: H_g, nozzle exit plane to substrate, mm.
        inlet_width: W_in, mm.
        inlet_length: L_in, straight inlet length, mm.
        contraction_angle: α, half-angle of the convergent zone, degrees.
        capillary_length: L_cap, mm.
        bead_length: right lip to Γ5, mm.
        bead_height: h_b = U_in W_in / V_s, the far-field bead thickness, mm.
    """

    capillary_width: float = 3.17
    gap: float = 1.20
    inlet_width: float = 5.08
    inlet_length: float = 10.16
    contraction_angle: float = 30.0
    capillary_length: float = 6.34
    bead_length: float = 15.0
    bead_height: float = 1.20

    def __post_init__(self):
        for name in ("capillary_width", "gap", "inlet_width", "inlet_length",
                     "capillary_length", "bead_length", "bead_height"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name}: expected a positive length (mm), found {value!r}")
        if not 0 < self.contraction_angle < 90:
            raise ValueError(f"contraction_angle: expected an angle in (0, 90) degrees, found "
                             f"{self.contraction_angle!r}")
        if not self.inlet_width >= self.capillary_width:
            raise ValueError(f"inlet_width: expected ≥ capillary_width = {self.capillary_width},"
                             f" found {self.inlet_width}")

    @property
    def contraction_length(self):
        """L_c = (W_in − D)/(2 tan α), mm."""
        return ((self.inlet_width - self.capillary_width)
                / (2.0 * math.tan(math.radians(self.contraction_angle))))

    @property
    def capillary_entrance_y(self):
        """Y of the capillary entrance (top of the straight capillary), mm."""
        return self.gap + self.capillary_length

    @property
    def contraction_top_y(self):
        """Y of the top of the convergent zone, mm."""
        return self.capillary_entrance_y + self.contraction_length

    @property
    def inlet_y(self):
        """Y of the inlet Γ1, mm."""
        return self.contraction_top_y + self.inlet_length

    @property
    def lips(self):
        """The lip points ((−D/2, H_g), (D/2, H_g)), mm."""
        r = 0.5 * self.capillary_width
        return np.array([[-r, self.gap], [r, self.gap]])

    @property
    def exit_x(self):
        """X of the bead exit Γ5, mm."""
        return 0.5 * self.capillary_width + self.bead_length

    def wall_x(self, y):
        """Half-width of the nozzle at height y ≥ H_g (mm), numpy."""
        y = np.asarray(y, dtype=float)
        r, R = 0.5 * self.capillary_width, 0.5 * self.inlet_width
        t = np.clip((y - self.capillary_entrance_y) / self.contraction_length, 0.0, 1.0)
        return r + (R - r) * t

    def initial_surfaces(self, n_left=12, n_top=60):
        """FS0 shape: left side (n_left+1, 2) lip → substrate, top side (n_top+1, 2) lip → Γ5.

        Left: the vertical line x = −D/2. Top: y = h_b; if h_b ≠ H_g a quarter ellipse from the
        lip to h_b over ``2 |h_b − H_g| + D/2``, then flat (spec §1.4 FS0).
        """
        r = 0.5 * self.capillary_width
        y = np.linspace(self.gap, 0.0, n_left + 1)
        left = np.column_stack([np.full_like(y, -r), y])
        # node spacing on the top side: finer near the lip
        s = np.linspace(0.0, 1.0, n_top + 1) ** 1.5
        x = r + s * self.bead_length
        h = np.full_like(x, self.bead_height)
        dh = self.bead_height - self.gap
        if dh != 0.0:
            ell = 2.0 * abs(dh) + r
            near = x - r < ell
            h[near] = self.gap + dh * np.sqrt(1.0 - (1.0 - (x[near] - r) / ell) ** 2)
        return left, np.column_stack([x, h])


@dataclasses.dataclass(frozen=True)
class MeshSizes:
    """Target element sizes, mm.

    Attributes:
        bulk: size in the gap, bead and capillary.
        corner: size at the lips and the contact point.
        surface: size along the free surface.
        growth: size increase per unit distance from a corner or the surface (> 0).
        far: size in the inlet region (default 4·bulk).
        contact: size at the contact point (default corner/3: the contact-line leakage
            of spec §1.4 scales with it).
    """

    bulk: float = 3.17 / 40
    corner: float = 3.17 / 200
    surface: float = 3.17 / 80
    growth: float = 0.25
    far: float | None = None
    contact: float | None = None

    def __post_init__(self):
        for name in ("bulk", "corner", "surface", "growth"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name}: expected a positive size (mm), found {value!r}")
        if not self.corner <= self.surface <= self.bulk:
            raise ValueError(f"mesh sizes: expected corner ≤ surface ≤ bulk, found "
                             f"{self.corner}, {self.surface}, {self.bulk}")

    def scaled(self, factor):
        """All sizes multiplied by ``factor`` (a mesh ladder)."""
        return dataclasses.replace(self, bulk=self.bulk * factor, corner=self.corner * factor,
                                   surface=self.surface * factor,
                                   far=None if self.far is None else self.far * factor,
                                   contact=None if self.contact is None
                                   else self.contact * factor)


@dataclasses.dataclass
class FlowMesh:
    """A distributed mesh with its tags and the key points of the geometry (mm).

    Attributes:
        mesh: the dolfinx mesh (coordinates in mm).
        cell_tags, facet_tags: dolfinx MeshTags.
        kind: "channel", "swell" or "deposition".
        params: dimensions (dict of floats, mm).
        corners: singular points (lips, contact point), (k, 2).
        n_cells: global number of cells.
    """

    mesh: object
    cell_tags: object
    facet_tags: object
    kind: str
    params: dict
    corners: np.ndarray
    n_cells: int


def _size_field(model, corner_points, surface_curves, sizes, *, far_above=None, far_length=1.0,
                contact_points=()):
    import gmsh

    field = model.mesh.field
    fields = []
    contact = sizes.contact if sizes.contact is not None else sizes.corner / 3
    for entities, h0, key in ((corner_points, sizes.corner, "PointsList"),
                              (list(contact_points), contact, "PointsList"),
                              (surface_curves, sizes.surface, "CurvesList")):
        if not entities:
            continue
        dist = field.add("Distance")
        field.setNumbers(dist, key, entities)
        if key == "CurvesList":
            compat.gmsh_distance_sampling(dist, 400)
        ramp = field.add("Threshold")
        field.setNumber(ramp, "InField", dist)
        field.setNumber(ramp, "SizeMin", h0)
        field.setNumber(ramp, "SizeMax", sizes.bulk)
        field.setNumber(ramp, "DistMin", 0.0)
        field.setNumber(ramp, "DistMax", (sizes.bulk - h0) / sizes.growth)
        fields.append(ramp)
    bulk = field.add("MathEval")
    far = sizes.far if sizes.far is not None else 4.0 * sizes.bulk
    if far_above is None:
        field.setString(bulk, "F", f"{sizes.bulk}")
    else:
        # bulk below far_above, growing linearly to `far` over far_length above it
        a = f"(y - {far_above})"
        field.setString(bulk, "F", f"{sizes.bulk} + ({far} - {sizes.bulk}) * "
                        f"min(1, ({a} + abs({a})) / (2 * {far_length}))")
    fields.append(bulk)
    smallest = field.add("Min")
    field.setNumbers(smallest, "FieldsList", fields)
    field.setAsBackgroundMesh(smallest)
    gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
    gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
    gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)


def _mesh(comm, name, build, rank=0):
    """Run ``build(model)`` with gmsh on ``rank``, mesh in 2D and distribute."""
    import gmsh

    from fenicsvoid import solvers

    compat.gmsh_initialize()
    error = None
    try:
        if comm.rank == rank:
            gmsh.option.setNumber("General.Terminal", 0)
            gmsh.model.add(name)
            try:
                build(gmsh.model)
                gmsh.model.mesh.generate(2)
            except Exception as exc:  # gmsh raises plain Exceptions
                error = f"gmsh could not mesh the {name} domain: {exc}"
        solvers.check_collective(comm, error)
        mesh, cell_tags, facet_tags = compat.model_to_mesh(gmsh.model, comm, rank, 2)
    finally:
        if comm.rank == rank:
            gmsh.model.remove()
        gmsh.finalize()
    return mesh, cell_tags, facet_tags, mesh.topology.index_map(2).size_global


def _polygon(geo, loops):
    """Add closed polylines: loops = [(points (k, 2), tags per edge (k,)), ...] in sequence.

    Returns the surface tag, {tag: [curves]} and the gmsh point tags in order.
    """
    pts, curves = [], {}
    xy = np.vstack([p for p, _ in loops])
    tags = np.concatenate([t for _, t in loops])
    for x, y in xy:
        pts.append(geo.addPoint(float(x), float(y), 0.0))
    lines = []
    for k in range(len(pts)):
        line = geo.addLine(pts[k], pts[(k + 1) % len(pts)])
        lines.append(line)
        curves.setdefault(int(tags[k]), []).append(line)
    loop = geo.addCurveLoop(lines)
    return geo.addPlaneSurface([loop]), curves, pts


def channel_mesh(comm, length, width, h):
    """Structured-free triangle mesh of the straight channel [0, L] × [−W/2, W/2] (mm).

    Tags: INLET (x = 0), OUTLET (x = L), WALL (y = ±W/2).

    Args:
        comm: communicator (collective).
        length: channel length, mm.
        width: channel width, mm.
        h: element size, mm.

    Returns:
        :class:`FlowMesh`.
    """
    corners = np.array([[0.0, -width / 2], [length, -width / 2], [length, width / 2],
                        [0.0, width / 2]])

    def build(model):
        geo = model.geo
        surface, curves, _ = _polygon(geo, [(corners, np.array([WALL, OUTLET, WALL, INLET]))])
        geo.synchronize()
        model.addPhysicalGroup(2, [surface], FLUID)
        for tag, lines in curves.items():
            model.addPhysicalGroup(1, lines, tag)
        import gmsh

        gmsh.option.setNumber("Mesh.MeshSizeMin", h)
        gmsh.option.setNumber("Mesh.MeshSizeMax", h)

    mesh, ct, ft, n = _mesh(comm, "channel", build)
    return FlowMesh(mesh, ct, ft, "channel", {"length": length, "width": width}, np.zeros((0, 2)),
                    int(n))


def swell_mesh(comm, half_width=1.0, die_length=5.0, jet_length=10.0, sizes=None, surface=None):
    """Half of a planar slit die and its free jet (check V5), mm.

    The die is ``[−L_die, 0] × [0, H]``, the jet ``[0, L_jet] × [0, h(x)]`` with the free surface
    through ``surface`` (points (k, 2) from (0, H) to (L_jet, h_end); default flat, h = H).
    Tags: INLET (x = −L_die), WALL (y = H, x < 0), FREE (jet surface), OUTLET (x = L_jet),
    SYMMETRY (y = 0).

    Args:
        comm: communicator (collective).
        half_width: H, mm.
        die_length: L_die, mm.
        jet_length: L_jet, mm.
        sizes: :class:`MeshSizes` (corner = at the die exit lip); default scaled to H.
        surface: free-surface points; default 61 points on y = H.

    Returns:
        :class:`FlowMesh` (corners: the lip).
    """
    H = float(half_width)
    if sizes is None:
        sizes = MeshSizes(bulk=H / 8, corner=H / 60, surface=H / 20, growth=0.25)
    if surface is None:
        s = np.linspace(0.0, 1.0, 61) ** 1.5
        surface = np.column_stack([s * jet_length, np.full_like(s, H)])
    surface = np.asarray(surface, dtype=float)

    def build(model):
        geo = model.geo
        bottom = np.array([[-die_length, 0.0], [jet_length, 0.0]])
        top = surface[::-1]                      # (L_jet, h_end) → (0, H)
        die = np.array([[-die_length, H]])
        points = np.vstack([bottom, top, die])
        tags = np.concatenate([[SYMMETRY, OUTLET], np.full(len(top) - 1, FREE), [WALL, INLET]])
        surf, curves, pts = _polygon(geo, [(points, tags)])
        geo.synchronize()
        model.addPhysicalGroup(2, [surf], FLUID)
        for tag, lines in curves.items():
            model.addPhysicalGroup(1, lines, tag)
        lip = pts[2 + len(top) - 1]
        _size_field(model, [lip], curves[FREE], sizes)

    mesh, ct, ft, n = _mesh(comm, "swell", build)
    return FlowMesh(mesh, ct, ft, "swell", {"half_width": H, "die_length": die_length,
                                           "jet_length": jet_length},
                    np.array([[0.0, H]]), int(n))


def deposition_mesh(comm, geometry=NozzleGeometry(), sizes=MeshSizes(), *, left=None, top=None):
    """The nozzle, gap and bead domain with tagged Γ1–Γ5 (spec 07 §1.2–1.3), mm.

    Args:
        comm: communicator (collective).
        geometry: :class:`NozzleGeometry`.
        sizes: :class:`MeshSizes`.
        left: left free-surface points (k, 2) from the left lip down to the contact point on
            y = 0; default :meth:`NozzleGeometry.initial_surfaces`.
        top: top free-surface points (k, 2) from the right lip to the exit x = exit_x.

    Returns:
        :class:`FlowMesh` (corners: left lip, right lip, contact point).

    Raises:
        ValueError: surface points that do not start at the lips or end on y = 0 / at Γ5.
    """
    g = geometry
    left0, top0 = g.initial_surfaces()
    left = left0 if left is None else np.asarray(left, dtype=float)
    top = top0 if top is None else np.asarray(top, dtype=float)
    lips = g.lips
    tol = 1e-9 * g.capillary_width
    if (np.linalg.norm(left[0] - lips[0]) > tol or abs(left[-1, 1]) > tol
            or np.linalg.norm(top[0] - lips[1]) > tol or abs(top[-1, 0] - g.exit_x) > tol):
        raise ValueError("free surface: expected the left side from the left lip to y = 0 and "
                         "the top side from the right lip to x = exit_x, found "
                         f"{left[0]}…{left[-1]} and {top[0]}…{top[-1]}")
    r, R = 0.5 * g.capillary_width, 0.5 * g.inlet_width
    yc, yt, y1 = g.capillary_entrance_y, g.contraction_top_y, g.inlet_y
    contact = left[-1]

    def build(model):
        geo = model.geo
        substrate = np.array([contact, [g.exit_x, 0.0]])
        top_rev = top[::-1]                                  # (exit_x, h_e) → right lip
        right_wall = np.array([[r, yc], [R, yt], [R, y1]])
        left_wall = np.array([[-R, y1], [-R, yt], [-r, yc]])
        left_surf = left[:-1]                                # left lip → above the contact
        points = np.vstack([substrate, top_rev, right_wall, left_wall, left_surf])
        tags = np.concatenate([[SUBSTRATE, EXIT], np.full(len(top_rev) - 1, FREE),
                               [WALL, WALL, WALL, INLET, WALL, WALL, WALL],
                               np.full(len(left_surf), FREE)])
        surf, curves, pts = _polygon(geo, [(points, tags)])
        geo.synchronize()
        model.addPhysicalGroup(2, [surf], FLUID)
        for tag, lines in curves.items():
            model.addPhysicalGroup(1, lines, tag)
        k_rlip = 2 + len(top_rev) - 1
        k_llip = k_rlip + 1 + 6
        _size_field(model, [pts[k_rlip], pts[k_llip]], curves[FREE], sizes,
                    far_above=yc, far_length=yt - yc + g.inlet_length, contact_points=[pts[0]])

    mesh, ct, ft, n = _mesh(comm, "deposition", build)
    params = dataclasses.asdict(g)
    params.update({"exit_x": g.exit_x, "inlet_y": y1, "capillary_entrance_y": yc,
                   "contraction_top_y": yt})
    return FlowMesh(mesh, ct, ft, "deposition", params,
                    np.vstack([lips, contact[None]]), int(n))
