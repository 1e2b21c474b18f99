# SPDX-License-Identifier: MIT
"""Every difference between dolfinx 0.5 (Debian 12) and 0.9 (Debian 13), in one place.

No other module branches on a dolfinx version: they call the functions here. dolfinx is imported
lazily, so the numpy-only scenes (Jeffery, orientation) run without it.

Differences handled:

* function spaces: 0.5 ``fem.FunctionSpace``/``fem.VectorFunctionSpace`` with ("CG", k);
  0.9 ``fem.functionspace(mesh, ("Lagrange", k, shape))``.
* mixed (Taylor–Hood) spaces: 0.5 ``ufl.MixedElement``; 0.9 ``basix.ufl.mixed_element``.
* a Function's PETSc vector: 0.5 ``u.vector``; 0.9 ``u.x.petsc_vec``.
* ``gmshio.model_to_mesh``: a tuple on 0.5/0.9, a ``MeshData`` later.
* gmsh (4.8 with 0.5, 4.13 with 0.9): the Distance field's ``NumPointsPerCurve`` became
  ``Sampling``; 4.13's ``initialize`` sets SIGINT to its default action until ``finalize``
  unless ``interruptible=False``, which 4.8 does not take (:func:`gmsh_initialize`).
* dofmaps (RVE): 0.5 ``V.dofmap.list`` is an ``AdjacencyList`` (``.array``), 0.9 a 2-D array
  (:func:`cell_dofs`); the element degree is ``ufl_element().degree()`` or a property.
* dolfinx_mpc 0.5.0 / 0.9: ``backsubstitution`` takes the PETSc vector / the Function
  (:func:`mpc_backsubstitution`); the rest of the MPC API used by the RVE is the same.
* point location (deposition): 0.5 ``geometry.BoundingBoxTree`` + ``compute_collisions``,
  0.9 ``geometry.bb_tree`` + ``compute_collisions_points`` (:func:`colliding_cells`).
* interpolation points of an element: a method on 0.5, a property on 0.9
  (:func:`interpolation_expression`).
"""

import functools


@functools.cache
def dolfinx_version():
    """The installed dolfinx version as a tuple of ints, e.g. (0, 5, 2); None without dolfinx."""
    try:
        import dolfinx
    except ImportError:
        return None
    return tuple(int(part) for part in dolfinx.__version__.split(".")[:3] if part.isdigit())


def _require(minimum=(0, 5, 0)):
    version = dolfinx_version()
    if version is None:
        raise RuntimeError("dolfinx is not installed: run `make install` (Debian's "
                           "python3-dolfinx-real) and use the project's .venv")
    if version < minimum:
        raise RuntimeError(f"dolfinx {version} is older than the supported {minimum}")
    return version


def function_space(mesh, degree, *, shape=None, family="Lagrange"):
    """A continuous Lagrange function space, scalar or with a value shape.

    Args:
        mesh: a dolfinx mesh.
        degree: polynomial degree.
        shape: value shape, e.g. ``(gdim,)`` for a vector space; None for scalars.
        family: element family ("Lagrange" is "CG" on 0.5).

    Returns:
        The ``dolfinx.fem.FunctionSpace``.
    """
    version = _require()
    from dolfinx import fem

    if version >= (0, 8, 0):
        element = (family, degree) if shape is None else (family, degree, tuple(shape))
        return fem.functionspace(mesh, element)
    family = "CG" if family == "Lagrange" else family
    if shape is None:
        return fem.FunctionSpace(mesh, (family, degree))
    if len(shape) != 1:
        raise NotImplementedError("tensor-valued spaces on dolfinx 0.5 are not needed yet")
    return fem.VectorFunctionSpace(mesh, (family, degree), dim=shape[0])


def taylor_hood_space(mesh, degree=2):
    """Mixed Taylor–Hood space: vector Lagrange of ``degree`` × scalar Lagrange of ``degree − 1``.

    0.5: ``ufl.MixedElement`` of ``ufl.VectorElement``/``ufl.FiniteElement`` in
    ``fem.FunctionSpace``; 0.9: ``basix.ufl.mixed_element`` in ``fem.functionspace``.

    Args:
        mesh: a dolfinx mesh.
        degree: velocity degree (≥ 2).

    Returns:
        The mixed ``FunctionSpace`` (sub 0 velocity, sub 1 pressure).
    """
    version = _require()
    from dolfinx import fem

    gdim = mesh.geometry.dim
    if version >= (0, 8, 0):
        import basix.ufl

        cell = mesh.topology.cell_name()
        P2 = basix.ufl.element("Lagrange", cell, degree, shape=(gdim,))
        P1 = basix.ufl.element("Lagrange", cell, degree - 1)
        return fem.functionspace(mesh, basix.ufl.mixed_element([P2, P1]))
    import ufl

    cell = mesh.ufl_cell()
    P2 = ufl.VectorElement("Lagrange", cell, degree, dim=gdim)
    P1 = ufl.FiniteElement("Lagrange", cell, degree - 1)
    return fem.FunctionSpace(mesh, ufl.MixedElement([P2, P1]))


def petsc_vector(function):
    """The PETSc vector wrapping a Function's dofs (0.5 ``.vector``, 0.9 ``.x.petsc_vec``)."""
    if _require() >= (0, 8, 0):
        return function.x.petsc_vec
    return function.vector


def model_to_mesh(model, comm, rank, gdim):
    """Distribute a gmsh model: ``(mesh, cell_tags, facet_tags)``.

    0.5 and 0.9 both return the tuple from ``dolfinx.io.gmshio.model_to_mesh``; later versions
    return a ``MeshData`` object, unpacked here.
    """
    _require()
    from dolfinx.io import gmshio

    data = gmshio.model_to_mesh(model, comm, rank, gdim=gdim)
    if isinstance(data, tuple):
        return data[0], data[1], data[2]
    return data.mesh, data.cell_tags, data.facet_tags


def gmsh_initialize():
    """Start a gmsh session that leaves SIGINT to Python.

    A Ctrl-C while meshing is then an exception the run cleans up after, not the default action
    that ends the process. gmsh ≥ 4.11 takes ``interruptible=False``; gmsh 4.8 has no such
    argument (its reset of SIGINT at import is undone by :func:`fenicsvoid.scratch.import_gmsh`).
    """
    import inspect

    import gmsh

    if "interruptible" in inspect.signature(gmsh.initialize).parameters:
        gmsh.initialize(interruptible=False)
    else:
        gmsh.initialize()


def gmsh_distance_sampling(field, samples):
    """Set the sampling of a gmsh ``Distance`` field.

    gmsh 4.8 (Debian 12, with dolfinx 0.5) calls it ``NumPointsPerCurve``, gmsh ≥ 4.11 (Debian
    13, with dolfinx 0.9) ``Sampling``.
    """
    import gmsh

    for name in ("Sampling", "NumPointsPerCurve"):
        try:
            gmsh.model.mesh.field.setNumber(field, name, samples)
            return
        except Exception:  # gmsh raises a plain Exception for an unknown option
            continue
    raise RuntimeError("gmsh: the Distance field accepts neither 'Sampling' nor "
                       "'NumPointsPerCurve'")


def skeletonize_3d(mask):
    """3-D Lee thinning of a boolean volume, as a boolean volume.

    scikit-image < 0.22 has it as ``morphology.skeletonize_3d`` (its ``skeletonize`` thins a
    3-D array wrongly there: 0.19, Debian 12); later versions fold it into ``skeletonize``
    (0.25, Debian 13, has no ``skeletonize_3d``).
    """
    import numpy as np
    import skimage
    from skimage import morphology

    version = tuple(int(p) for p in skimage.__version__.split(".")[:2] if p.isdigit())
    if version < (0, 22):
        return morphology.skeletonize_3d(np.ascontiguousarray(mask, dtype=bool)) > 0
    return morphology.skeletonize(np.ascontiguousarray(mask, dtype=bool)) > 0


# ---- RVE homogenization (issue 7): dofmaps, element degree, dolfinx_mpc 0.5.0 / 0.9 ----------


def cell_dofs(V):
    """The dofmap as an array (n_local_cells, dofs_per_cell) of local (block) dof indices.

    0.5: ``V.dofmap.list`` is an ``AdjacencyList_int32`` (``.array`` flat); 0.9: a 2-D array.
    """
    import numpy as np

    _require()
    dofs = V.dofmap.list
    flat = np.asarray(dofs.array if hasattr(dofs, "array") else dofs)
    return flat.reshape(-1, V.dofmap.dof_layout.num_dofs)


def element_degree(V):
    """Polynomial degree of a Lagrange space (0.5 ``ufl_element().degree()``; 0.9 basix)."""
    _require()
    degree = V.ufl_element().degree
    return int(degree() if callable(degree) else degree)


def mpc_backsubstitution(mpc, u):
    """Set the slave dofs of Function ``u`` from its masters (dolfinx_mpc, mandatory after a solve).

    dolfinx_mpc 0.5.0 takes the PETSc vector; 0.9 takes the Function (and scatters forward).
    """
    if _require() >= (0, 8, 0):
        mpc.backsubstitution(u)
    else:
        mpc.backsubstitution(u.vector)
    u.x.scatter_forward()


def colliding_cells(mesh, points):
    """For each point, one local cell containing it, or −1 (this rank's part of the mesh).

    0.5: ``geometry.BoundingBoxTree`` + ``compute_collisions``; 0.9: ``bb_tree`` +
    ``compute_collisions_points``; both then ``compute_colliding_cells`` (exact test).

    Args:
        mesh: a dolfinx mesh.
        points: (n, 3) float array.

    Returns:
        (n,) int32 array of local cell indices (owned or ghost), −1 where not found.
    """
    import numpy as np
    from dolfinx import geometry

    version = _require()
    points = np.ascontiguousarray(points, dtype=np.float64)
    tdim = mesh.topology.dim
    if version >= (0, 8, 0):
        tree = geometry.bb_tree(mesh, tdim)
        candidates = geometry.compute_collisions_points(tree, points)
    else:
        tree = geometry.BoundingBoxTree(mesh, tdim)
        candidates = geometry.compute_collisions(tree, points)
    colliding = geometry.compute_colliding_cells(mesh, candidates, points)
    cells = np.full(len(points), -1, dtype=np.int32)
    for k in range(len(points)):
        links = colliding.links(k)
        if len(links):
            cells[k] = links[0]
    return cells


def interpolation_expression(expr, space):
    """A ``fem.Expression`` of a UFL expression at the interpolation points of ``space``.

    0.5: ``V.element.interpolation_points()`` is a method; 0.9: a property.
    """
    _require()
    from dolfinx import fem

    points = space.element.interpolation_points
    return fem.Expression(expr, points() if callable(points) else points)
