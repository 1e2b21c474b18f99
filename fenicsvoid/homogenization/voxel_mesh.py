# SPDX-License-Identifier: MIT
"""Labelled voxel array → distributed hexahedral (or tetrahedral) mesh with per-cell phases.

Spec 04 §2.1–2.2: one voxel = one trilinear brick (C3D8 → Lagrange Q1 on hexahedra, 2×2×2 Gauss),
one material per phase, perfect bonding. The mesh is ``dolfinx.mesh.create_box`` over the voxel
grid; the phase of each cell is read from its midpoint, ``labels[floor(xc), floor(yc),
floor(zc)]``, because the cell order changes with the partition (§2.1 [impl]).

Choices the spec leaves open:

* **Coordinates are scaled so the longest RVE edge is 1** (voxel edge h = 1/max(n_k)). Effective
  stiffness, CTE and conductivity are scale-free (strains, stresses and mean gradients do not
  depend on the length unit), so the physical ``voxel_size`` only enters lengths reported to the
  user. dolfinx_mpc 0.5.0's master search has absolute tolerances: with coordinates 0 … 24 its
  periodic constraint aborts on 2 ranks (``append_master_data: num_found == num_unique``), on the
  unit box it does not.
* The label array is given on every rank (it is small next to the mesh: 1 byte per cell) in axis
  order x, y, z (``labels[ix, iy, iz]``, issue 7); any integer values, mapped to phase indices
  0 … n−1 by the caller's phase list.
* ``cell = "tetrahedron"``: ``create_box`` splits each voxel into 6 tetrahedra; their
  centroids lie inside the voxel, so the same midpoint rule labels them.
"""

from dataclasses import dataclass

import numpy as np

__all__ = ["VoxelMesh", "voxel_mesh", "phase_indicators", "volume_fractions"]


@dataclass
class VoxelMesh:
    """A distributed voxel mesh with per-cell phases.

    Attributes:
        mesh: the ``dolfinx.mesh.Mesh`` (coordinates in units of the longest edge).
        shape: voxel counts (nx, ny, nz).
        h: voxel edge in mesh units, 1/max(shape).
        phase: phase index of every local cell (owned then ghost), int32, shape (n_local_cells,).
        n_phases: number of phases (indices 0 … n_phases − 1).
        cell_tags: ``MeshTags`` of the owned cells with value = phase index.
        voxel_size: physical voxel edge, m (for reporting only).
    """

    mesh: object
    shape: tuple
    h: float
    phase: np.ndarray
    n_phases: int
    cell_tags: object
    voxel_size: float

    @property
    def lengths(self):
        """RVE edge lengths in mesh units, shape (3,)."""
        return np.asarray(self.shape, dtype=float) * self.h

    @property
    def volume(self):
        """``|Ω|`` in mesh units³."""
        return float(np.prod(self.lengths))


def voxel_mesh(comm, phases, *, voxel_size=1.0, cell="hexahedron", n_phases=None):
    """Build the RVE mesh of a phase-index voxel array (spec 04 §2.1).

    Args:
        comm: MPI communicator the mesh is distributed over.
        phases: integer array, shape (nx, ny, nz), axis order x, y, z, values = phase index
            0 … n−1 (the same array on every rank).
        voxel_size: physical voxel edge, m (kept for reporting; the mesh is scaled to a unit
            longest edge).
        cell: "hexahedron" (default, Q1 bricks) or "tetrahedron" (6 per voxel).
        n_phases: number of phases (default max + 1; more allows absent phases).

    Returns:
        :class:`VoxelMesh`.

    Raises:
        ValueError: a non-3D or empty array, negative labels, an unknown cell type.
    """
    from dolfinx import mesh as dmesh

    phases = np.asarray(phases)
    if phases.ndim != 3 or min(phases.shape) < 1:
        raise ValueError(f"phases: expected a 3-D array (nx, ny, nz), found shape {phases.shape}")
    if not np.issubdtype(phases.dtype, np.integer):
        raise ValueError(f"phases: expected integer labels, found dtype {phases.dtype}")
    if phases.min() < 0:
        raise ValueError(f"phases: expected phase indices ≥ 0, found {phases.min()}")
    cell_types = {"hexahedron": dmesh.CellType.hexahedron,
                  "tetrahedron": dmesh.CellType.tetrahedron}
    if cell not in cell_types:
        raise ValueError(f"cell: expected 'hexahedron' or 'tetrahedron', found {cell!r}")
    shape = tuple(int(n) for n in phases.shape)
    h = 1.0 / max(shape)
    domain = dmesh.create_box(comm, [np.zeros(3), h * np.array(shape, dtype=float)], list(shape),
                              cell_types[cell])
    tdim = domain.topology.dim
    imap = domain.topology.index_map(tdim)
    n_local = imap.size_local + imap.num_ghosts
    cells = np.arange(n_local, dtype=np.int32)
    mid = dmesh.compute_midpoints(domain, tdim, cells)
    idx = np.floor(mid / h).astype(np.int64)
    for k in range(3):
        np.clip(idx[:, k], 0, shape[k] - 1, out=idx[:, k])
    phase = phases[idx[:, 0], idx[:, 1], idx[:, 2]].astype(np.int32)
    owned = cells[:imap.size_local]
    tags = dmesh.meshtags(domain, tdim, owned, phase[:imap.size_local])
    n_phases = max(int(phases.max()) + 1, n_phases or 0)  # the same array on every rank
    return VoxelMesh(domain, shape, h, phase, n_phases, tags, float(voxel_size))


def phase_indicators(vm):
    """One DG0 indicator Function per phase (1 in its cells, 0 elsewhere).

    Args:
        vm: :class:`VoxelMesh`.

    Returns:
        list of ``dolfinx.fem.Function`` (length ``vm.n_phases``).
    """
    from dolfinx import fem

    from fenicsvoid import compat

    Q = compat.function_space(vm.mesh, 0, family="DG")
    dofs = compat.cell_dofs(Q)[:, 0]  # DG0: one dof per local cell
    out = []
    for p in range(vm.n_phases):
        chi = fem.Function(Q)
        chi.x.array[dofs] = (vm.phase == p).astype(float)
        chi.x.scatter_forward()
        out.append(chi)
    return out


def volume_fractions(phases, n_phases=None):
    """Voxel-counted volume fraction of each phase (spec 04 V6: c = voxel-counted fraction).

    Args:
        phases: integer array of phase indices, any shape.
        n_phases: length of the result (default max + 1).

    Returns:
        (n_phases,) array summing to 1.
    """
    phases = np.asarray(phases).ravel()
    n = int(phases.max()) + 1 if n_phases is None else int(n_phases)
    return np.bincount(phases, minlength=n)[:n] / phases.size
