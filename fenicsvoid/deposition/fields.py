# SPDX-License-Identifier: MIT
"""Parallel-safe point evaluation of the macro flow, and the macro-flow interface (spec 07 §2.3).

:class:`MacroFlow` is the object the coupling module (streamlines, micro model) consumes. It works
in SI units in the deposition frame of spec 07 §9.5; internally the solution is in mm, mm/s, Pa.

Interface (duck-typed, shared with the analytic flows of :mod:`fenicsvoid.coupling`):
``comm``; ``evaluate(points) -> (u, grad_u, p, found)`` (collective, same points on every rank,
identical results on every rank); ``zone(points)`` (geometric, not collective); ``inlet``,
``exit_x``, ``print_speed``, ``capillary_entrance_y``, ``nozzle_exit_y``.

Choices the spec leaves open:

* ∇u is the L2 projection of the P2 velocity gradient onto continuous P1 (spec §2.3), one
  scalar projection per component on one factorised mass matrix
  (``fenicsvoid_deposition_projection_``); the raw (discontinuous P1) gradient is available with
  ``projected=False``.
* A point found on several ranks (a shared facet or a ghost cell) is evaluated by the lowest
  rank that holds it; the values are then summed over the ranks (one allreduce per field).
* The zones are geometric (point in the domain polygon and its y-level): "inlet" above the top of
  the convergent zone, "convergent" down to the capillary entrance, "capillary" down to the
  nozzle exit plane, "gap" below the exit plane for x ≤ D/2 (under and left of the nozzle),
  "bead" for x > D/2 (downstream of the right lip), "outside" otherwise.
"""

from mpi4py import MPI
from petsc4py import PETSc

import numpy as np

from fenicsvoid import compat, solvers

__all__ = ["MacroFlow", "evaluate_functions", "project_gradient"]

MM = 1e-3
"""Metres per millimetre."""


def evaluate_functions(mesh, functions, points):
    """Values of dolfinx Functions at points given on every rank (collective).

    Args:
        mesh: the mesh the functions live on (coordinates in the points' unit).
        functions: list of Functions.
        points: (n, 2) or (n, 3) array, identical on every rank.

    Returns:
        ``(values, found)``: list of (n, value_size) arrays (NaN where not found) and an (n,)
        bool array, identical on every rank.
    """
    comm = mesh.comm
    points = np.atleast_2d(np.asarray(points, dtype=float))
    n = len(points)
    p3 = np.zeros((n, 3))
    p3[:, :points.shape[1]] = points[:, :3]
    cells = compat.colliding_cells(mesh, p3) if n else np.zeros(0, dtype=np.int32)
    rank, size = comm.rank, comm.size
    owner = np.where(cells >= 0, rank, size).astype(np.int64)
    if size > 1:
        comm.Allreduce(MPI.IN_PLACE, owner, op=MPI.MIN)
    mine = np.flatnonzero(owner == rank)
    found = owner < size
    out = []
    for f in functions:
        vs = int(np.prod(f.ufl_shape)) if f.ufl_shape else 1
        values = np.zeros((n, vs))
        if mine.size:
            values[mine] = np.asarray(f.eval(p3[mine], cells[mine])).reshape(len(mine), vs)
        if size > 1:
            comm.Allreduce(MPI.IN_PLACE, values, op=MPI.SUM)
        values[~found] = np.nan
        out.append(values)
    return out, found


def project_gradient(u, options=None):
    """L2 projection of ∇u onto continuous P1, component by component (spec 07 §2.3).

    Args:
        u: a 2D vector Function (P2).
        options: PETSc options of the mass-matrix solve (``fenicsvoid_deposition_projection_``).

    Returns:
        2×2 nested list of scalar P1 Functions, ``G[i][j] = ∂u_i/∂x_j``.
    """
    import ufl
    from dolfinx import fem
    from dolfinx.fem import petsc as fpetsc

    mesh = u.function_space.mesh
    S = compat.function_space(mesh, 1)
    phi, psi = ufl.TrialFunction(S), ufl.TestFunction(S)
    M = fpetsc.assemble_matrix(fem.form(phi * psi * ufl.dx))
    M.assemble()
    ksp = solvers.linear_solver(M, mesh.comm, solvers.prefix("deposition", "projection"),
                                options)
    G = [[None, None], [None, None]]
    try:
        for i in range(2):
            for j in range(2):
                b = fpetsc.assemble_vector(fem.form(u[i].dx(j) * psi * ufl.dx))
                b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
                g = fem.Function(S)
                solvers.solve(ksp, b, compat.petsc_vector(g))
                g.x.scatter_forward()
                b.destroy()
                G[i][j] = g
    finally:
        ksp.destroy()
        M.destroy()
    return G


class MacroFlow:
    """The computed deposition flow behind the macro-flow interface (module docstring).

    Args:
        flow: the solved :class:`fenicsvoid.deposition.stokes.StokesFlow` (mm, mm/s, Pa).
        geometry: :class:`fenicsvoid.deposition.geometry.NozzleGeometry` (mm).
        boundary: the domain boundary polygon (k, 2), mm, counter-clockwise (for :meth:`zone`).
        print_speed: V_s, m/s.
        projected: use the P1-projected gradient (default) or the raw P2 gradient.
    """

    def __init__(self, flow, geometry, boundary, print_speed, *, projected=True):
        from dolfinx import fem

        self.comm = flow.comm
        self._flow = flow
        self._geometry = g = geometry
        self._mesh = flow.mesh
        self._u, self._p = flow.split()
        if projected:
            self._G = project_gradient(self._u)
        else:
            T = compat.function_space(self._mesh, 1, family="DG")
            self._G = [[None, None], [None, None]]
            for i in range(2):
                for j in range(2):
                    gij = fem.Function(T)
                    expr = compat.interpolation_expression(self._u[i].dx(j), T)
                    gij.interpolate(expr)
                    self._G[i][j] = gij
        self._boundary = np.asarray(boundary, dtype=float)
        r, R = 0.5 * g.capillary_width, 0.5 * g.inlet_width
        self.inlet = ((-R * MM, g.inlet_y * MM), (R * MM, g.inlet_y * MM))
        self.exit_x = g.exit_x * MM
        self.print_speed = float(print_speed)
        self.capillary_entrance_y = g.capillary_entrance_y * MM
        self.nozzle_exit_y = g.gap * MM
        self.contraction_top_y = g.contraction_top_y * MM
        self._r = r

    def evaluate(self, points):
        """U (n, 2) m/s, ∇u (n, 2, 2) 1/s, p (n,) Pa and found (n,) at points in m (collective).

        Args:
            points: (n, 2) array in m, the same on every rank.

        Returns:
            ``(u, grad_u, p, found)``, identical on every rank; NaN where not found.
        """
        pts = np.atleast_2d(np.asarray(points, dtype=float)) / MM
        funcs = [self._u, self._p] + [self._G[i][j] for i in range(2) for j in range(2)]
        values, found = evaluate_functions(self._mesh, funcs, pts)
        u = values[0] * MM
        p = values[1][:, 0]
        grad = np.stack([v[:, 0] for v in values[2:]], axis=1).reshape(len(pts), 2, 2)
        return u, grad, p, found

    def zone(self, points):
        """Geometric zone of each point (m): inlet, convergent, capillary, gap, bead, outside.

        Not collective (a point-in-polygon test on the boundary every rank holds).
        """
        from matplotlib.path import Path

        pts = np.atleast_2d(np.asarray(points, dtype=float)) / MM
        inside = Path(self._boundary).contains_points(pts, radius=-1e-9) | \
            Path(self._boundary).contains_points(pts, radius=1e-9)
        g = self._geometry
        x, y = pts[:, 0], pts[:, 1]
        zone = np.full(len(pts), "outside", dtype=object)
        zone[inside & (y >= g.contraction_top_y)] = "inlet"
        zone[inside & (y < g.contraction_top_y) & (y >= g.capillary_entrance_y)] = "convergent"
        zone[inside & (y < g.capillary_entrance_y) & (y >= g.gap)] = "capillary"
        below = inside & (y < g.gap)
        zone[below & (x <= self._r)] = "gap"
        zone[inside & (x > self._r) & (y < g.capillary_entrance_y)] = "bead"
        return zone.astype(str)
