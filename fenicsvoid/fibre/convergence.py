# SPDX-License-Identifier: MIT
"""Estimated discretisation error of the surface-pressure minimum near the tips (spec 05 §5, §10).

The tip pressure is the quantity the single-fibre study is about (spec 05 §0, §10: "its
convergence under refinement is a required benchmark curve"). :func:`estimate` solves the same
torque-free problem on a ladder of tip-refined meshes and extrapolates the surface minimum and
the tip values by Richardson with the observed order (:func:`richardson`); the reported value
carries its estimated error.

Choices (spec 05 leaves the error control open):

* **Ladder** (:func:`tip_refined`): rung k divides both the tip size ``h_tip`` and the growth of
  the ramp from the tips (``tip_growth``, default ``growth``) by ``2**k``, every other size kept.
  Near the tips the element size ``h_tip + g_t·d`` is then halved at every distance d, a
  geometric family in the tip region (refining ``h_tip`` alone does not refine the point of the
  minimum, ~0.03b from the tip, where ``g_t·d`` dominates: measured at n = 0.2 the P_min of the
  h_tip-only ladder b/40 … b/640 wanders −2.64, −2.83, −2.78, −2.83, −2.84). The rest of the
  mesh (surface, far field, domain) is not refined: the estimate is of the tip-resolution
  error, the one that dominates at the default sizes; the confinement (R = m·a) is a modelling
  parameter, not a discretisation error.
* **Rungs**: the given mesh and two refinements (:data:`FACTORS`, ratio 2), three values
  ``v0, v1, v2``; observed order ``p = log2((v1 − v0)/(v2 − v1))``, extrapolated
  ``v∞ = v2 + (v2 − v1)/(2^p − 1)``; the estimated error of the given mesh's value is
  ``|v0 − v∞|``, that of the extrapolated value the last correction ``|v2 − v∞|``. If the two
  differences change sign (the noise level is reached, e.g. Newtonian: ±2e-4 of 7.09) or the
  order falls outside :data:`ORDER_RANGE`, no order is claimed (``order = None``,
  ``asymptotic = False``): the extrapolated value is then the finest one and its error the
  largest spread of the rungs to it; the caller reports the flag.
* **Warm start** of each rung: the previous rung's solution interpolated at the new mesh's
  dof points (scipy's piecewise-linear interpolant of the gathered dof values; the nearest
  value where a point lies outside the source's hull), and its angular velocity; the SNES
  falls back to its own continuation in n only if that start fails.

Measured (2D, SS γ̇ = 1 s⁻¹, r_e = 6, m = 1 Pa·s^n, R = 10a, Table 5.2 orientation
φ = 0.7762 rad, base sizes tip 0.025b, surface 0.1b, far 3b, growth 0.2; P1 surface minimum
against the tip-zone factor f = 1, √2, 2, 2√2, 4; 25k, 29k, 38k, 58k, 106k DOFs):

* n = 1: −7.0945, −, −7.0947, −, −7.0945 (converged to 3e-5; Jeffery unconfined −6.9989, the
  +1.4 % is the R = 10a confinement, spec 05 §8 F2).
* n = 0.5: −4.2203, −, −4.3315, −, −4.3813: order 1.16, v∞ = −4.422.
* n = 0.2: −2.6422, −2.6859, −2.7515, −2.7876, −2.8286: order 0.51 on the ratio-2 rungs,
  v∞ = −3.01 (COMSOL −3.01, MATLAB −2.83; Table 5.2); the √2 rungs scatter by ±0.02 about that
  curve (the minimum is sampled at vertices), which bounds how far the order can be trusted.
  The recovered pressure (:class:`fenicsvoid.fibre.stokes.SurfaceTraction`) converges from
  below, −3.296, −3.194, −3.102, −3.078, −3.014 (order 1.1 on the ratio-2 rungs, v∞ = −2.94):
  the two bracket the limit at −2.94 … −3.01.

**Why the minimum sits ~0.03b off the tip at n = 0.2 — physics, not mesh.** Its distance from
the tip does not follow the mesh: 0.0276, 0.0306, 0.0252, 0.0189, 0.0180b along the h_tip-only
ladder (h_tip = b/40 … b/640) and 0.027, 0.040, 0.027, 0.041, 0.035b along the tip-zone ladder
above (tip-zone sizes 0.025b … 0.006b), i.e. it stays at 0.02–0.04b while the local element size
shrinks 16×; the surface profile there is smooth (a W: at f = 2√2, p = −2.45 at the tip vertex,
−2.785 at 0.03b, −2.50 at 0.077b). Nor is it set by the viscosity regularisation: γ̇_ε = 1e-2,
1e-3, 1e-4 give P_min = −2.7528, −2.7515, −2.7514 at the same point (f = 2). At this orientation
(close to the stretching axis) the tip is almost a stagnation point of the flow relative to the
particle: the wall shear rate vanishes there and grows linearly along the surface, so the
power-law viscosity ``m γ̇^(n−1)`` peaks at the tip and the wall stresses scale as ``|s|^n``
(s the distance along the surface). The suction therefore has a cusp at the tip, weakest at the
tip itself (the tip vertex is a local maximum of p, −2.37…−2.45 on every mesh) and deepest where
the ``|s|^n`` fall meets the rise of the outer (Newtonian-like) profile: a fixed physical
distance, of the order of a fifth of the tip curvature radius b²/a = b/6. The same cusp limits
the convergence order (0.5 at n = 0.2, 1.2 at n = 0.5, against P2/P1's 2 for the smooth
Newtonian tip), which is why the default tip mesh is 8–14 % short of the limit at n = 0.2.
"""

import dataclasses
import math
import time

from mpi4py import MPI

import numpy as np

from fenicsvoid.fibre import geometry, stokes

__all__ = ["FACTORS", "ORDER_RANGE", "Richardson", "TipEstimate", "estimate", "richardson",
           "tip_refined", "transfer"]

FACTORS = (2.0, 4.0)
"""Tip-zone refinement factors of the two extra rungs (ratio 2 between rungs)."""

ORDER_RANGE = (0.3, 4.0)
"""Observed orders accepted for the extrapolation: below 0.3 the correction factor
1/(2^p − 1) exceeds 4 (the differences say little); above 4 the rungs are at the noise level
(P2/P1 gives at most 3 for a pressure)."""


def tip_refined(sizes, factor):
    """The mesh sizes with the tip zone refined by ``factor`` (module docstring, "Ladder").

    Args:
        sizes: :class:`fenicsvoid.fibre.geometry.MeshSizes` (units of b).
        factor: refinement factor ≥ 1 (h_tip and the tip-ramp growth divided by it).

    Returns:
        :class:`fenicsvoid.fibre.geometry.MeshSizes`.

    Raises:
        ValueError: factor < 1, or no tip zone to refine (h_tip = h_surface).
    """
    if not (factor >= 1.0 and math.isfinite(factor)):
        raise ValueError(f"refinement factor: expected a finite number ≥ 1, found {factor!r}")
    if not sizes.tip < sizes.surface:
        raise ValueError(f"mesh sizes: expected h_tip < h_surface for a tip zone to refine, "
                         f"found h_tip = {sizes.tip}, h_surface = {sizes.surface}")
    growth = sizes.growth if sizes.tip_growth is None else sizes.tip_growth
    return dataclasses.replace(sizes, tip=sizes.tip / factor, tip_growth=growth / factor)


@dataclasses.dataclass(frozen=True)
class Richardson:
    """Richardson extrapolation of a value on three rungs (coarse to fine).

    Attributes:
        values: the rung values (3,).
        ratio: refinement ratio between rungs.
        order: observed order, None when not claimed (``asymptotic`` False).
        extrapolated: v∞ (the finest value when not asymptotic).
        error: estimated error of ``values[0]``, ``|v0 − v∞|``.
        extrapolated_error: estimated error of ``extrapolated`` (``|v2 − v∞|``, or the largest
            spread of the rungs to v2 when not asymptotic).
        asymptotic: the differences keep their sign and the order is in :data:`ORDER_RANGE`.
    """

    values: tuple
    ratio: float
    order: float | None
    extrapolated: float
    error: float
    extrapolated_error: float
    asymptotic: bool


def richardson(values, ratio=2.0, *, orders=ORDER_RANGE):
    """Extrapolate three values of a refinement ladder with their observed order.

    Args:
        values: (v0, v1, v2), mesh sizes h, h/r, h/r² (coarse to fine).
        ratio: r > 1.
        orders: accepted range of the observed order.

    Returns:
        :class:`Richardson` (module docstring for the formulas and the non-asymptotic case).

    Raises:
        ValueError: not three finite values, or ratio ≤ 1.
    """
    v = np.asarray(values, dtype=float)
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise ValueError(f"values: expected three finite rung values, found {values!r}")
    if not ratio > 1:
        raise ValueError(f"ratio: expected a refinement ratio > 1, found {ratio!r}")
    d1, d2 = v[1] - v[0], v[2] - v[1]
    order = None
    if d1 * d2 > 0 and abs(d1) > abs(d2):
        order = math.log(d1 / d2) / math.log(ratio)
    if order is not None and orders[0] <= order <= orders[1]:
        limit = v[2] + d2 / (ratio**order - 1.0)
        return Richardson(tuple(v), ratio, order, float(limit), float(abs(v[0] - limit)),
                          float(abs(v[2] - limit)), True)
    spread = float(np.max(np.abs(v - v[2])))
    return Richardson(tuple(v), ratio, None, float(v[2]), float(abs(v[0] - v[2])), spread, False)


@dataclasses.dataclass(frozen=True)
class TipEstimate:
    """The surface-pressure extremes on the tip ladder and their extrapolation.

    Pressures in the units of the problem (non-dimensional μ_ref γ̇_c in the fibre scene),
    far-field-mean gauge; lengths in b.

    Attributes:
        h_tip: tip size of each rung (3,).
        dofs: DOFs of each rung (3,).
        seconds: wall time of each refined rung (mesh, unit solutions, solve), the given mesh 0.
        p_min: :class:`Richardson` of the P1 surface minimum.
        p_tip: :class:`Richardson` of the mean of the two tip-vertex values.
        p_max: the P1 surface maximum per rung (3,).
        d_min: distance of the minimum from the nearer tip per rung (3,).
        snes_iterations: SNES iterations of the refined rungs (0 when Newtonian).
    """

    h_tip: tuple
    dofs: tuple
    seconds: tuple
    p_min: Richardson
    p_tip: Richardson
    p_max: tuple
    d_min: tuple
    snes_iterations: int

    @property
    def seconds_total(self):
        """Wall time of the estimate (the refined rungs)."""
        return float(sum(self.seconds))


def transfer(source, w, target):
    """Interpolate a mixed solution between two meshes of the same domain (collective).

    Piecewise-linear interpolation (scipy) of the gathered owned dof values of the velocity
    and pressure at the target's dof points; nearest value outside the source's hull.

    Args:
        source: :class:`fenicsvoid.fibre.stokes.StokesProblem` of ``w``.
        w: a Function on ``source.W``.
        target: :class:`fenicsvoid.fibre.stokes.StokesProblem` on the other mesh.

    Returns:
        A Function on ``target.W``.
    """
    from dolfinx import fem
    from scipy.interpolate import LinearNDInterpolator, NearestNDInterpolator

    comm, dim = source.comm, source.dim
    out = fem.Function(target.W)
    pairs = ((source.V, source.V_to_W, target.V, target.V_to_W, dim),
             (source.Q, source.Q_to_W, target.Q, target.Q_to_W, 1))
    for space, to_w, t_space, t_to_w, bs in pairs:
        n = space.dofmap.index_map.size_local
        x = space.tabulate_dof_coordinates()[:n, :dim]
        values = w.x.array[np.asarray(to_w)[:n * bs]].reshape(n, bs)
        X = np.vstack(comm.allgather(x))
        F = np.vstack(comm.allgather(values))
        xt = t_space.tabulate_dof_coordinates()[:, :dim]
        f = LinearNDInterpolator(X, F)(xt)
        bad = np.any(np.isnan(f), axis=1)
        if bad.any():
            f[bad] = NearestNDInterpolator(X, F)(xt[bad])
        out.x.array[np.asarray(t_to_w)[:f.size]] = f.ravel()
    out.x.scatter_forward()
    return out


def _values(problem, p_surface, fit):
    ext = problem.extremes(p_surface)
    if fit:
        if ext["fit"] is None:
            raise RuntimeError(f"tip error estimate: no tip-cap fit on a rung of "
                               f"{problem.dofs} DOFs ({problem.tip_fit_note}); estimate the "
                               "vertex values (fit=False)")
        ext = ext["fit"]
    tips = problem.pmesh.tips
    d = float(np.min(np.linalg.norm(tips - ext["x_min"], axis=1)))
    return ext["min"], float(np.mean(ext["tips"])), ext["max"], d


def estimate(problem, L_loc, *, law=None, nonlinear=None, superposition=None, solution=None,
             omega=None, sizes=None, factors=FACTORS, linear_options=None, fit=False):
    """Tip-refinement error estimate of the surface-pressure minimum at one state (collective).

    Solves the torque-free problem in the far field ``L_loc`` on the given mesh (or takes its
    solution) and on two tip-refined meshes (:func:`tip_refined`), and extrapolates
    (:func:`richardson`). Newtonian: superposition on each rung; shear-thinning: the outer
    Newton of :class:`fenicsvoid.fibre.stokes.NonlinearStokes` with the given one's law,
    options and torque tolerance, warm-started from the previous rung (:func:`transfer`).

    Args:
        problem: :class:`fenicsvoid.fibre.stokes.StokesProblem` on the given mesh (lengths in
            b; an ellipse or spheroid whose tips are vertices).
        L_loc: trace-free local far-field gradient (d, d), non-dimensional.
        law: :class:`fenicsvoid.fibre.stokes.ScaledLaw` (None: that of ``nonlinear``, else
            Newtonian).
        nonlinear: the given mesh's :class:`~fenicsvoid.fibre.stokes.NonlinearStokes` (its law,
            SNES options, tolerance and superposition are reused).
        superposition: the given mesh's :class:`~fenicsvoid.fibre.stokes.Superposition`
            (built if needed and not in ``nonlinear``).
        solution: the converged solution on the given mesh (skips its solve); shear-thinning
            needs ``omega`` with it.
        omega: its angular velocity (2D (1,), 3D (3,)).
        sizes: the given mesh's :class:`~fenicsvoid.fibre.geometry.MeshSizes` (default
            ``problem.pmesh.sizes``).
        factors: the two refinement factors (ratio ``factors[1]/factors[0]`` =
            ``factors[0]``).
        linear_options: PETSc options of the refined rungs' unit-solution LU.
        fit: extremes of the surface values with each tip cap replaced by its fit
            (:meth:`fenicsvoid.fibre.tip.TipFit.smoothed`, as the 3D scene reports them)
            instead of the P1 vertex values.

    Returns:
        :class:`TipEstimate`.

    Raises:
        ValueError: no sizes, a cylinder, bad factors, a shear-thinning solution without omega.
        fenicsvoid.solvers.SolverError: a rung's nonlinear solve failed.
    """
    pm = problem.pmesh
    sizes = sizes if sizes is not None else pm.sizes
    if sizes is None:
        raise ValueError("sizes: expected the MeshSizes of the given mesh (it was built "
                         "without them), found None")
    if pm.shape != "ellipsoid":
        raise ValueError(f"particle: expected an ellipse or spheroid, found {pm.shape!r}")
    factors = tuple(float(f) for f in factors)
    if len(factors) != 2 or not math.isclose(factors[1], factors[0] ** 2, rel_tol=1e-12) \
            or not factors[0] > 1:
        raise ValueError(f"factors: expected (r, r²) with r > 1, found {factors}")
    if law is None and nonlinear is not None:
        law = nonlinear.law
    newtonian = law is None or law.newtonian
    if superposition is None and nonlinear is not None:
        superposition = nonlinear.sup
    if solution is not None and not newtonian and omega is None:
        raise ValueError("omega: expected the angular velocity of the given shear-thinning "
                         "solution, found None")
    comm = problem.comm
    L_loc = np.asarray(L_loc, dtype=float)
    rot = [2] if problem.dim == 2 else [3, 4, 5]
    snes_options = dict(nonlinear.options) if nonlinear is not None else None
    tolerance = nonlinear.torque_tolerance if nonlinear is not None else None
    step = nonlinear.continuation_step if nonlinear is not None else 0.2

    def solve(pr, sup, guess, omega0):
        """Surface pressure, solution and angular velocity on one rung; SNES iterations."""
        if newtonian:
            Y = sup.velocity(L_loc)
            return sup.surface_pressure(L_loc, Y), None, Y[rot], 0
        gnf = nonlinear if (nonlinear is not None and pr is problem) else \
            stokes.NonlinearStokes(pr, sup, law, options=snes_options,
                                   torque_tolerance=tolerance, continuation_step=step)
        before = gnf.snes_iterations
        om0 = omega0 if omega0 is not None else sup.velocity(L_loc)[rot]
        om, w, _ = gnf.solve(L_loc, np.atleast_1d(om0), guess)
        return pr.surface_pressure(w) - pr.gauge(w), w, om, gnf.snes_iterations - before

    # the given mesh
    if solution is not None:
        w, om = solution, omega
        p = problem.surface_pressure(w) - problem.gauge(w)
    else:
        if superposition is None:
            superposition = stokes.Superposition(problem, options=linear_options)
        p, w, om, _ = solve(problem, superposition, None, None)
    rows = [(_values(problem, p, fit), problem.dofs, 0.0)]
    quadrature = problem.dx.metadata().get("quadrature_degree", 4)
    source, iterations = problem, 0
    for f in factors:
        start = time.perf_counter()
        pm_f = geometry.particle_mesh(comm, pm.semi_axes, pm.radius, tip_refined(sizes, f),
                                      order=pm.order)
        pr_f = stokes.StokesProblem(pm_f, quadrature_degree=quadrature)
        sup_f = stokes.Superposition(pr_f, options=linear_options)
        guess = None if newtonian else transfer(source, w, pr_f)
        p, w, om, its = solve(pr_f, sup_f, guess, om)
        iterations += its
        source = pr_f
        rows.append((_values(pr_f, p, fit), pr_f.dofs, comm.allreduce(time.perf_counter() - start,
                                                                 op=MPI.MAX)))
    vals = np.array([r[0] for r in rows])
    ratio = factors[0]
    return TipEstimate(h_tip=(sizes.tip, *(sizes.tip / f for f in factors)),
                       dofs=tuple(int(r[1]) for r in rows),
                       seconds=tuple(float(r[2]) for r in rows),
                       p_min=richardson(vals[:, 0], ratio), p_tip=richardson(vals[:, 1], ratio),
                       p_max=tuple(float(v) for v in vals[:, 2]),
                       d_min=tuple(float(v) for v in vals[:, 3]), snes_iterations=iterations)
