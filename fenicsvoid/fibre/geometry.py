# SPDX-License-Identifier: MIT
"""Meshes of one particle at the centre of a finite fluid domain, particle frame (spec 05 §5).

2D: an ellipse with semi-axes (a, b) along (x1, x2) in a disk of radius R. 3D: a prolate
spheroid (a, b, b) along x1 in a ball of radius R. R = m·a with the domain factor m (spec: m = 10).
The mesh is built once, by gmsh on one rank, and distributed with ``model_to_mesh``; the flow,
not the mesh, rotates with the particle.

Choices the spec leaves open (spec 05 §5 [CHOICE], §10 lessons):

* 2D uses gmsh's built-in kernel: four ellipse arcs meeting at the tips (±a, 0) and flanks
  (0, ±b), and four circle arcs of the far field through (±R, 0), (0, ±R); the tips and the far
  point (R, 0) (the pressure pin) are mesh vertices. 3D uses OpenCASCADE: a unit sphere turned so
  that its poles lie on x1, dilated to (a, b, b) and cut from the ball, so the tips (±a, 0, 0)
  are the poles, hence vertices; the far pole (0, 0, R) is a vertex too.
* Mesh size: the minimum of two linear ramps, ``h_surface + g·d_particle`` and
  ``h_tip + g_t·d_tips`` (d = distance; g = ``growth``, g_t = ``tip_growth``, default g),
  capped at ``h_far`` up to the distance
  ``a`` from the particle, beyond which the cap grows linearly to ``h_outer`` at the far field
  (default ``max(h_far, R/8)``). §10: the accuracy is set by how fast the mesh coarsens near the
  particle, so the near cap should be about a.
* Geometry order 2 by default (``setOrder(2)``): mid-edge nodes lie on the true ellipse or
  spheroid, so the P2 velocity sees the curved tip (§10: "tips as curved P2 geometry").
* Cylinder (spec §5 "Cylinder", :func:`cylinder_in_ball`): an OCC cylinder along x1 whose end
  edges are filleted with r_κ (``occ.fillet``), or, for r_κ = radius (r̄_κ = 0.5), a cylinder
  fused with two hemispheres whose poles are turned onto x1. Flat end faces get the tip points
  (±L/2, 0, 0) embedded as vertices. Known defect: with geometry order 2 the filleted ends
  (torus patches) give an inconsistent curved surface (the divergence-theorem volumes
  ∮x1n1 and ∮(x2n2 + x3n3)/2 differ by 4 % at h = 0.2 H1, r̄_κ = 0.1, while order 1 is
  consistent); the hemispherical ends are exact to 7e-5. Use ``order=1`` for filleted ends
  until this is resolved.
* 2D cylinder (:func:`cylinder_in_disk`): the rectangle ``|x1| ≤ a, |x2| ≤ b`` with its corners
  rounded to r_κ (straight lines and quarter circles of the built-in kernel; r_κ = b gives
  semicircular ends). The end centres (±a, 0) are vertices, and the tip ramp of the size field
  is measured from the rounded corners, where the pressure is extreme.
* Physical tags: cells :data:`FLUID`; facets :data:`PARTICLE` and :data:`FAR_FIELD`.
"""

import dataclasses
import math

import numpy as np

from fenicsvoid import compat

__all__ = ["FAR_FIELD", "FLUID", "PARTICLE", "MeshSizes", "ParticleMesh", "cylinder_in_ball",
           "cylinder_in_disk", "ellipse_in_disk", "outline_2d", "particle_mesh",
           "spheroid_in_ball"]

FLUID = 1
"""Cell tag of the fluid."""
PARTICLE = 2
"""Facet tag of the particle surface."""
FAR_FIELD = 3
"""Facet tag of the outer boundary."""


@dataclasses.dataclass(frozen=True)
class MeshSizes:
    """Target element sizes in units of the semi-minor axis b.

    Attributes:
        tip: size at the tips (±a e1).
        surface: size on the rest of the particle surface.
        far: cap on the size (reached near the particle at rate ``growth``).
        growth: size increase per unit distance (dimensionless), > 0.
        outer: size at the far-field boundary; None for ``max(far, R/8)``.
        samples: points per curve (2D) for gmsh's distance field.
        tip_growth: growth of the ramp from the tips (None: ``growth``); a slower one spends
            elements on the tip caps only (spec 05 §10: the tip pressure needs them).
    """

    tip: float = 0.1
    surface: float = 0.25
    far: float = 6.0
    growth: float = 0.3
    outer: float | None = None
    samples: int = 400
    tip_growth: float | None = None

    def __post_init__(self):
        for name in ("tip", "surface", "far", "growth"):
            value = getattr(self, name)
            if not (value > 0 and math.isfinite(value)):
                raise ValueError(f"{name}: expected a positive size, found {value!r}")
        if self.tip_growth is not None and not (self.tip_growth > 0
                                                and math.isfinite(self.tip_growth)):
            raise ValueError(f"tip_growth: expected a positive growth, found {self.tip_growth!r}")
        if self.outer is not None and not self.outer >= self.far:
            raise ValueError(f"outer: expected a size ≥ far = {self.far}, found {self.outer}")
        if not self.tip <= self.surface <= self.far:
            raise ValueError(f"mesh sizes: expected tip ≤ surface ≤ far, found {self.tip}, "
                             f"{self.surface}, {self.far}")


@dataclasses.dataclass
class ParticleMesh:
    """A distributed mesh of the particle-frame domain with its tags and key points.

    Attributes:
        mesh: the dolfinx mesh (coordinates in m or any consistent length).
        cell_tags, facet_tags: dolfinx MeshTags (:data:`FLUID`; :data:`PARTICLE`,
            :data:`FAR_FIELD`).
        semi_axes: (a, b) or (a, b, b).
        radius: R of the outer boundary.
        tips: the tip points (2, gdim).
        pin: the far-field point where the pressure is pinned (gdim,).
        n_cells: global number of cells.
        shape: ``"ellipsoid"`` (ellipse or spheroid) or ``"cylinder"``.
        sizes: the :class:`MeshSizes` it was built with (None if built elsewhere); the tip
            refinement ladder of :mod:`fenicsvoid.fibre.convergence` starts from them.
        order: the geometry order it was built with (1 or 2).
    """

    mesh: object
    cell_tags: object
    facet_tags: object
    semi_axes: tuple
    radius: float
    tips: np.ndarray
    pin: np.ndarray
    n_cells: int
    shape: str = "ellipsoid"
    sizes: MeshSizes | None = None
    order: int = 2

    @property
    def dim(self):
        """Spatial dimension (2 or 3)."""
        return self.mesh.geometry.dim


def _size_field(model, particle_entities, tip_points, a, b, R, sizes, dim, tip_curves=None):
    """Min of linear size ramps from the particle and from its tips, capped at h_far.

    ``tip_curves`` (2D: curves, 3D: surfaces) replace the tip points as the entities the tip
    ramp is measured from: a cylinder's filleted edges, where its pressure is extreme.
    """
    field = model.mesh.field
    h = {k: getattr(sizes, k) * b for k in ("tip", "surface", "far")}
    h_outer = max(h["far"], R / 8.0) if sizes.outer is None else sizes.outer * b
    dist_p = field.add("Distance")
    if dim == 2:
        field.setNumbers(dist_p, "CurvesList", particle_entities)
        compat.gmsh_distance_sampling(dist_p, sizes.samples)
    else:
        field.setNumbers(dist_p, "SurfacesList", particle_entities)
        compat.gmsh_distance_sampling(dist_p, max(40, int(4 * a / (sizes.surface * b))))
    dist_t = field.add("Distance")
    if tip_curves is None:
        field.setNumbers(dist_t, "PointsList", tip_points)
    else:
        field.setNumbers(dist_t, "CurvesList" if dim == 2 else "SurfacesList", tip_curves)
        compat.gmsh_distance_sampling(dist_t, sizes.samples if dim == 2 else
                                      max(40, int(4 * b / (sizes.tip * b))))
    def threshold(dist, h0, d0, g):
        """h0 up to the distance d0, then h0 + g·(d − d0) up to h_outer."""
        ramp = field.add("Threshold")
        field.setNumber(ramp, "InField", dist)
        field.setNumber(ramp, "SizeMin", h0)
        field.setNumber(ramp, "SizeMax", h_outer)
        field.setNumber(ramp, "DistMin", d0)
        field.setNumber(ramp, "DistMax", d0 + (h_outer - h0) / g)
        return ramp

    g, g_t = sizes.growth, sizes.growth if sizes.tip_growth is None else sizes.tip_growth
    ramps = [threshold(dist_p, h["surface"], 0.0, g), threshold(dist_t, h["tip"], 0.0, g_t)]
    if g_t < g and h["tip"] < h["surface"]:
        # a slow tip ramp only until it reaches h_surface (at d1), then the growth g:
        # max(h_tip + g_t·d, h_surface + g·(d − d1)), so it does not fill the whole domain
        d1 = (h["surface"] - h["tip"]) / g_t
        fast = threshold(dist_t, h["tip"], d1 - (h["surface"] - h["tip"]) / g, g)
        both = field.add("Max")
        field.setNumbers(both, "FieldsList", [ramps[1], fast])
        ramps[1] = both
    cap = field.add("Threshold")
    field.setNumber(cap, "InField", dist_p)
    field.setNumber(cap, "SizeMin", h["far"])
    field.setNumber(cap, "SizeMax", h_outer)
    field.setNumber(cap, "DistMin", a)
    field.setNumber(cap, "DistMax", max(R - a, 1.01 * a))
    ramps.append(cap)
    smallest = field.add("Min")
    field.setNumbers(smallest, "FieldsList", ramps)
    field.setAsBackgroundMesh(smallest)
    import gmsh

    gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
    gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
    gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)


def _disk_around(model, centre, R, particle):
    """The fluid disk of radius R with the particle's closed curve loop cut out (2D).

    Built-in kernel; the far circle is four arcs about the point ``centre``; physical groups
    :data:`FLUID`, :data:`PARTICLE` and :data:`FAR_FIELD`.
    """
    geo = model.geo
    far = [geo.addPoint(R, 0.0, 0.0), geo.addPoint(0.0, R, 0.0), geo.addPoint(-R, 0.0, 0.0),
           geo.addPoint(0.0, -R, 0.0)]
    outer = [geo.addCircleArc(far[k], centre, far[(k + 1) % 4]) for k in range(4)]
    surface = geo.addPlaneSurface([geo.addCurveLoop(outer), geo.addCurveLoop(particle)])
    geo.synchronize()
    model.addPhysicalGroup(2, [surface], FLUID)
    model.addPhysicalGroup(1, particle, PARTICLE)
    model.addPhysicalGroup(1, outer, FAR_FIELD)


def _build_2d(model, a, b, R, sizes):
    geo = model.geo
    c = geo.addPoint(0.0, 0.0, 0.0)
    tip_p, tip_m = geo.addPoint(a, 0.0, 0.0), geo.addPoint(-a, 0.0, 0.0)
    up, down = geo.addPoint(0.0, b, 0.0), geo.addPoint(0.0, -b, 0.0)
    arcs = [geo.addEllipseArc(tip_p, c, tip_p, up), geo.addEllipseArc(up, c, tip_p, tip_m),
            geo.addEllipseArc(tip_m, c, tip_p, down), geo.addEllipseArc(down, c, tip_p, tip_p)]
    _disk_around(model, c, R, arcs)
    _size_field(model, arcs, [tip_p, tip_m], a, b, R, sizes, 2)


def _build_2d_cylinder(model, a, b, R, sizes, fillet):
    """2D: a rectangle ``|x1| ≤ a, |x2| ≤ b`` with corners rounded to the radius ρ = ``fillet``.

    The boundary, from the tip (a, 0) counter-clockwise: the end segment, a quarter arc about
    (a − ρ, b − ρ), the flank, and so on; for ρ = b the end segments vanish (a stadium) and the
    arcs meet at the tips. The tips (±a, 0) are vertices; the tip ramp of the size field is
    measured from the four arcs.
    """
    geo = model.geo
    c = geo.addPoint(0.0, 0.0, 0.0)
    flat = fillet < b * (1 - 1e-9)
    e = b - fillet  # half-length of an end segment
    f = a - fillet  # half-length of a flank
    tip_p, tip_m = geo.addPoint(a, 0.0, 0.0), geo.addPoint(-a, 0.0, 0.0)
    curves, arcs = [], []
    for sx, tip in ((1.0, tip_p), (-1.0, tip_m)):
        # from this tip round the end with x1 = sx·a, in the sense of x2 = sx·(+)
        sy = sx
        start = geo.addPoint(sx * a, sy * e, 0.0) if flat else tip
        if flat:
            curves.append(geo.addLine(tip, start))
        centre = geo.addPoint(sx * f, sy * e, 0.0)
        top = geo.addPoint(sx * f, sy * b, 0.0)
        arcs.append(geo.addCircleArc(start, centre, top))
        curves.append(arcs[-1])
        top_other = geo.addPoint(-sx * f, sy * b, 0.0)
        curves.append(geo.addLine(top, top_other))
        centre_other = geo.addPoint(-sx * f, sy * e, 0.0)
        other_tip = tip_m if sx > 0 else tip_p
        end_other = geo.addPoint(-sx * a, sy * e, 0.0) if flat else other_tip
        arcs.append(geo.addCircleArc(top_other, centre_other, end_other))
        curves.append(arcs[-1])
        if flat:
            curves.append(geo.addLine(end_other, other_tip))
    _disk_around(model, c, R, curves)
    _size_field(model, curves, [tip_p, tip_m], a, b, R, sizes, 2, tip_curves=arcs)


def _min_triangle_quality(model):
    """The least 4√3·area/Σ edge² of the 2D mesh's triangles (1 equilateral, 0 flat)."""
    _, tags, nodes = model.mesh.getElements(2)
    tri = np.asarray(nodes[0], dtype=np.int64).reshape(-1, 3)
    node_tags, coords, _ = model.mesh.getNodes()
    where = np.empty(int(node_tags.max()) + 1, dtype=np.int64)
    where[node_tags.astype(np.int64)] = np.arange(len(node_tags))
    x = coords.reshape(-1, 3)[:, :2][where[tri]]  # (n, 3, 2)
    e = x[:, [1, 2, 0]] - x
    area = 0.5 * np.abs(e[:, 0, 0] * e[:, 1, 1] - e[:, 0, 1] * e[:, 1, 0])
    return float(np.min(4.0 * np.sqrt(3.0) * area / np.sum(e**2, axis=(1, 2))))


MIN_TRIANGLE_QUALITY = 1e-3
"""A 2D mesh with a triangle below this quality (4√3·area/Σ edge²) is refused: a flat
triangle of boundary nodes leaves Taylor–Hood's pressure undetermined there. gmsh's default
(Frontal-Delaunay) makes such triangles of three nodes of a cylinder's end segment next to a
small corner (r_κ = 0.025b at h_tip = r_κ/16: two of zero area, and a singular LU)."""


def _pole_sphere(occ, x, r):
    """OCC sphere of radius r centred at (x, 0, 0), its poles turned onto the x1 axis."""
    s = occ.addSphere(0.0, 0.0, 0.0, r)
    occ.rotate([(3, s)], 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, math.pi / 2)  # poles z → x1
    occ.translate([(3, s)], x, 0.0, 0.0)
    return s


def _cylinder_body(model, h, r, fillet):
    """OCC cylinder along x1, |x1| ≤ h, radius r, with filleted or hemispherical ends."""
    occ = model.occ
    if fillet >= r * (1 - 1e-9):  # r̄_κ = 0.5: hemispherical ends (poles on x1 are vertices)
        cyl = occ.addCylinder(-(h - r), 0.0, 0.0, 2 * (h - r), 0.0, 0.0, r)
        body, _ = occ.fuse([(3, cyl)], [(3, _pole_sphere(occ, h - r, r)),
                                        (3, _pole_sphere(occ, -(h - r), r))])
        occ.synchronize()
        return body, False
    cyl = occ.addCylinder(-h, 0.0, 0.0, 2 * h, 0.0, 0.0, r)
    occ.synchronize()
    faces = model.getBoundary([(3, cyl)], oriented=False)
    edges = {abs(t) for _, t in model.getBoundary(faces, combined=False, oriented=False)}
    ends = [t for t in sorted(edges) if _flat_in_x1(model, 1, t, h)]
    body = occ.fillet([cyl], ends, [fillet])
    occ.synchronize()
    return body, True


def _flat_in_x1(model, dim, tag, h):
    """True if the entity lies in a plane x1 = ±h (an end circle or end face)."""
    x0, _, _, x1, _, _ = model.getBoundingBox(dim, tag)
    return abs(x1 - x0) < 1e-6 * h and abs(abs(x0) - h) < 1e-6 * h


def _build_3d(model, a, b, R, sizes, shape="spheroid", fillet=0.0):
    occ = model.occ
    ball = occ.addSphere(0.0, 0.0, 0.0, R)
    embed = False
    if shape == "cylinder":
        body, embed = _cylinder_body(model, a, b, fillet)
    else:
        sph = occ.addSphere(0.0, 0.0, 0.0, 1.0)
        occ.rotate([(3, sph)], 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, math.pi / 2)  # poles z → x1
        occ.dilate([(3, sph)], 0.0, 0.0, 0.0, a, b, b)
        body = [(3, sph)]
    fluid, _ = occ.cut([(3, ball)], body)
    occ.synchronize()
    if embed:
        # flat ends: the tip points (±a, 0, 0) are made vertices of the end faces
        faces = [t for _, t in model.getBoundary(fluid, oriented=False)
                 if _flat_in_x1(model, 2, t, a)]
        for sign in (1.0, -1.0):
            point = occ.addPoint(sign * a, 0.0, 0.0)
            occ.synchronize()
            face = [t for t in faces if model.getBoundingBox(2, t)[0] * sign > 0]
            model.mesh.embed(0, [point], 2, face[0])
    volume = fluid[0][1]
    surfaces = model.getBoundary([(3, volume)], oriented=False)
    particle, outer = [], []
    for _, tag in surfaces:
        bbox = model.getBoundingBox(2, tag)
        (particle if max(abs(v) for v in bbox) < 0.5 * (a + R) else outer).append(tag)
    tips = []
    for _, tag in sorted(set(model.getEntities(0))):
        x = model.getValue(0, tag, [])
        if abs(abs(x[0]) - a) < 1e-8 * a and abs(x[1]) + abs(x[2]) < 1e-8 * a:
            tips.append(tag)
    if len(tips) != 2:
        raise RuntimeError(f"gmsh: expected the two particle tips as vertices, found {len(tips)}")
    model.addPhysicalGroup(3, [volume], FLUID)
    model.addPhysicalGroup(2, particle, PARTICLE)
    model.addPhysicalGroup(2, outer, FAR_FIELD)
    _size_field(model, particle, tips, a, b, R, sizes, 3)


def particle_mesh(comm, semi_axes, radius, sizes=MeshSizes(), *, order=2, rank=0,
                  shape="spheroid", fillet=0.0):
    """Build the particle-frame mesh with gmsh on ``rank`` and distribute it over ``comm``.

    Args:
        comm: MPI communicator (collective).
        semi_axes: (a, b) for the 2D ellipse or cylinder or (a, b, b) for the 3D spheroid or
            cylinder (a = half-length, b = radius or half-height), length.
        radius: outer radius R > a, same length unit.
        sizes: :class:`MeshSizes` in units of b.
        order: geometry order (1 straight, 2 curved P2 cells).
        rank: the rank that runs gmsh.
        shape: ``"spheroid"`` (the ellipse in 2D) or ``"cylinder"`` (in 2D a rectangle with
            rounded corners).
        fillet: cylinder edge-fillet radius r_κ (0 < r_κ ≤ b; r_κ = b: hemispherical ends).

    Returns:
        :class:`ParticleMesh`.

    Raises:
        ValueError: invalid sizes; RuntimeError: gmsh failed (on every rank).
    """
    import gmsh

    from fenicsvoid import solvers

    semi_axes = tuple(float(s) for s in semi_axes)
    dim = len(semi_axes)
    if dim not in (2, 3) or (dim == 3 and semi_axes[1] != semi_axes[2]):
        raise ValueError(f"semi_axes: expected (a, b) or (a, b, b), found {semi_axes}")
    a, b = semi_axes[0], semi_axes[1]
    if not (a >= b > 0 and radius > a):
        raise ValueError(f"geometry: expected a ≥ b > 0 and R > a, found a = {a}, b = {b}, "
                         f"R = {radius}")
    if order not in (1, 2):
        raise ValueError(f"order: expected 1 or 2, found {order}")
    if shape not in ("spheroid", "cylinder"):
        raise ValueError(f"shape: expected 'spheroid' or 'cylinder', found {shape!r}")
    if shape == "cylinder" and not (0 < fillet <= b and a > fillet):
        raise ValueError(f"fillet: expected 0 < r_κ ≤ b = {b} (and < a), found {fillet}")
    compat.gmsh_initialize()  # this builder owns the gmsh session (4.8 cannot query it)
    error = None
    try:
        if comm.rank == rank:
            gmsh.option.setNumber("General.Terminal", 0)
            gmsh.model.add(f"particle{dim}d")
            try:
                if dim == 2 and shape == "cylinder":
                    _build_2d_cylinder(gmsh.model, a, b, radius, sizes, fillet)
                elif dim == 2:
                    _build_2d(gmsh.model, a, b, radius, sizes)
                else:
                    _build_3d(gmsh.model, a, b, radius, sizes, shape, fillet)
                gmsh.model.mesh.generate(dim)
                if dim == 2:
                    worst = _min_triangle_quality(gmsh.model)
                    if worst < MIN_TRIANGLE_QUALITY:
                        raise RuntimeError(f"a triangle of quality {worst:.3g} (flat; below "
                                           f"{MIN_TRIANGLE_QUALITY:g}): change h_tip or growth")
                if order == 2:
                    gmsh.model.mesh.setOrder(2)
            except Exception as exc:  # gmsh raises plain Exceptions
                error = f"gmsh could not mesh the particle domain: {exc}"
        solvers.check_collective(comm, error)
        mesh, cell_tags, facet_tags = compat.model_to_mesh(gmsh.model, comm, rank, dim)
    finally:
        if comm.rank == rank:
            gmsh.model.remove()
        gmsh.finalize()
    tdim = mesh.topology.dim
    n_cells = mesh.topology.index_map(tdim).size_global
    tips = np.zeros((2, dim))
    tips[:, 0] = (a, -a)
    pin = np.zeros(dim)
    pin[0 if dim == 2 else 2] = radius
    return ParticleMesh(mesh, cell_tags, facet_tags, semi_axes, float(radius), tips, pin,
                        int(n_cells), "cylinder" if shape == "cylinder" else "ellipsoid",
                        sizes, order)


def outline_2d(a, b, fillet=None, n=400):
    """Closed boundary points (n, 2) of the 2D particle, for figures.

    The ellipse (a, b), or with ``fillet`` the rectangle ``|x1| ≤ a, |x2| ≤ b`` with its corners
    rounded to that radius.
    """
    if fillet is None:
        s = np.linspace(0.0, 2.0 * np.pi, n)
        return np.column_stack([a * np.cos(s), b * np.sin(s)])
    k = max(2, n // 4)
    pieces = []
    for sx, sy, start in ((1, 1, 0.0), (-1, 1, 0.5 * np.pi), (-1, -1, np.pi),
                          (1, -1, 1.5 * np.pi)):
        s = np.linspace(start, start + 0.5 * np.pi, k)
        pieces.append(np.column_stack([sx * (a - fillet) + fillet * np.cos(s),
                                       sy * (b - fillet) + fillet * np.sin(s)]))
    ring = np.concatenate(pieces)
    return np.concatenate([ring, ring[:1]])


def ellipse_in_disk(comm, a, b, radius, sizes=MeshSizes(), *, order=2):
    """2D: :func:`particle_mesh` for the ellipse (a, b) in a disk of radius R."""
    return particle_mesh(comm, (a, b), radius, sizes, order=order)


def cylinder_in_disk(comm, length, diameter, fillet, radius, sizes=MeshSizes(), *, order=2):
    """2D: a rectangle (the section of a cylinder) with rounded corners in a disk of radius R.

    Args:
        comm: MPI communicator (collective).
        length: end-to-end length 2a (tip to tip), length.
        diameter: H1 = 2b, same unit.
        fillet: corner radius r_κ (0 < r_κ ≤ H1/2; H1/2: semicircular ends), same unit.
        radius: outer radius R > length/2.
        sizes: :class:`MeshSizes` in units of H1/2; ``tip`` is the size on the rounded corners.
        order: geometry order.

    Returns:
        :class:`ParticleMesh` with ``semi_axes = (length/2, H1/2)``; the end centres (±a, 0) are
        mesh vertices.
    """
    return particle_mesh(comm, (0.5 * length, 0.5 * diameter), radius, sizes, order=order,
                         shape="cylinder", fillet=fillet)


def spheroid_in_ball(comm, a, b, radius, sizes=MeshSizes(), *, order=2):
    """3D: :func:`particle_mesh` for the prolate spheroid (a, b, b) in a ball of radius R."""
    return particle_mesh(comm, (a, b, b), radius, sizes, order=order)


def cylinder_in_ball(comm, length, diameter, fillet, radius, sizes=MeshSizes(), *, order=2):
    """3D: a cylinder along x1 with rounded end edges in a ball of radius R (spec 05 §5).

    Spec §5 "Cylinder": diameter H1, edge fillet r_κ = r̄_κ H1 with r̄_κ ∈ [0.05, 0.5]
    (0.5 = hemispherical ends), aspect r_c = length / H1; the domain "10 times the cylinder
    length" is read as R = 10 × half-length (spec [CHOICE]), chosen by the caller.

    Args:
        comm: MPI communicator (collective).
        length: end-to-end length (tip to tip), length.
        diameter: H1, same unit.
        fillet: r_κ (0 < r_κ ≤ H1/2), same unit.
        radius: outer radius R > length/2.
        sizes: :class:`MeshSizes` in units of the radius H1/2.
        order: geometry order.

    Returns:
        :class:`ParticleMesh` with ``semi_axes = (length/2, H1/2, H1/2)``; the tips (end-face
        centres, or hemisphere poles) are mesh vertices.
    """
    return particle_mesh(comm, (0.5 * length, 0.5 * diameter, 0.5 * diameter), radius, sizes,
                         order=order, shape="cylinder", fillet=fillet)
