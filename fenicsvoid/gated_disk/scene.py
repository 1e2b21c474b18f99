# SPDX-License-Identifier: MIT
"""The ``scene = "gated_disk"`` driver: a fibre's surface pressure across a centre-gated disk (B.6).

The lubrication flow of :mod:`fenicsvoid.gated_disk.flow` and Jeffery's pressure of
:mod:`fenicsvoid.gated_disk.fibre_pressure`, in four results:

1. **The map**: the most negative surface pressure over the fibre's orientations,
   ``p̄_min(r, z)``, on ``radial_points × height_points`` positions of the (r, z) half section
   (``map.npz``/``map.csv``, ``map.png``), with the axis that reaches it.
2. **The heights** of ``[disk] heights`` at the outlet radius (the dissertation's L2854 reads its
   values there): ``pbar_min_heights`` exactly, and ``grid_pbar_min_heights`` by the
   dissertation's grid check (``radial_points`` radii × ``grid_longitudes`` ×
   ``grid_latitudes`` orientations at the tip, L2852; ``grid.csv``).
3. **The least negative height** at the outlet (``height_least``, ``pbar_min_least``), where the
   flow is locally equibiaxial, and the global minimum ``pbar_min_global`` (on the centreline
   and the walls, where the flow is planar).
4. **Trajectories** (its Fig. 5.28): a fibre released at the inlet radius with the axis of
   ``[particle] direction`` (or ``orientation``; default along x1, the radial direction), at
   each height, carried to the outlet (on a wall, where it is not carried, for the longest
   transit time of the other heights, or the centreline's) (``trajectories.csv``,
   ``trajectories.png``).

Choices the spec leaves open:

* **Frame**: Cartesian at the fibre's azimuth, x1 radial (outwards), x2 azimuthal, x3 across
  the gap (the frame of (B.31)); z = 0 is the mid-plane, z = h a wall. The flow is symmetric
  about the mid-plane, so heights are z/h ∈ [0, 1].
* **Normalisation**: p̄ = (p − p0)/(μγ̇_c) with the local γ̇_c (B.50), p0 the local far-field
  (lubrication) pressure; ``p_min_heights`` are ``p − p0`` in Pa with the case's μ and Q.
  The lubrication pressure itself falls by ``pressure_drop`` from the inlet to the outlet.
* **The published values** (L2854: −10.36 on the walls and centreline, −9.63 at X0_3 = 0.25)
  are ours divided by h in millimetres (1.5): (B.36) writes ``p = p0 + h⁻¹ ϖ·Д`` for a
  pressure that does not depend on the length scale. ``dissertation`` in the summary sets the
  two side by side at the case's outlet: the exact minimum on the walls and centreline, and the
  grid's at X0_3 = 0.25 (the dissertation's value comes from its grid: the exact minimum there
  is 0.2 % lower).
* An oblate particle (aspect_ratio < 1) is minimal at its rim, not its tip: the map is then
  searched point by point (:func:`fenicsvoid.jeffery.optimise.exact_minimum`, ~10 ms a point)
  and the grid check, a tip search, is left out (a note says so).
* The numpy computation runs on rank 0 and the result is broadcast (DESIGN.md, MPI).
"""

import numpy as np
from scipy.optimize import minimize_scalar

from fenicsvoid import kinematics, output, progress
from fenicsvoid.gated_disk import case as disk_case
from fenicsvoid.gated_disk import fibre_pressure as fp
from fenicsvoid.gated_disk import flow

__all__ = ["run"]

UNITS = {
    "heights": "-", "pbar_min_heights": "", "grid_pbar_min_heights": "", "p_min_heights": "Pa",
    "direction_heights": "", "pbar_min_centreline": "", "pbar_min_wall": "",
    "pbar_min_global": "", "pbar_min_least": "", "height_least": "-",
    "mean_velocity": "m/s", "inlet_radius": "m", "outlet_radius": "m",
    "pressure_drop": "Pa", "tip_coefficient": "", "shear_rate_outlet_wall": "1/s",
    "trajectories": "", "dissertation": "", "frame": "",
}

MAP_UNITS = {"r": "m", "z": "m", "height": "-", "pbar_min": "", "p_min": "Pa", "p1": "-",
             "p2": "-", "p3": "-", "rate": "1/s", "flow_type": "-"}
"""Columns of ``map.npz``/``map.csv``: position, the minimum over orientations, its axis, γ̇_c
and λ_max/γ̇_c."""

GRID_UNITS = {"height": "-", "r": "m", "pbar_grid": "", "pbar_exact": ""}
"""Columns of ``grid.csv``: the grid check against the exact minimum."""

TRAJECTORY_UNITS = {"height": "-", "t": "s", "r": "m", "p1": "-", "p2": "-", "p3": "-",
                    "pbar_tip": "", "pbar_min": ""}
"""Columns of ``trajectories.csv``."""

PUBLISHED = {"pbar_min_wall_centreline": -10.36, "grid_pbar_min_x3_0.25": -9.63}
"""L2854: the minimum on the walls and centreline, and at X0_3 = 0.25 (its grid, L2852)."""


def _axes(particle):
    return (particle.semi_major, particle.semi_minor, particle.semi_minor)


def _compute(case):
    """All results of the scene (rank 0)."""
    disk, particle = case.disk, case.particle
    r1, r2 = disk.radii
    h, q, mu = disk.half_gap, disk.flow_rate, case.fluid.viscosity
    axes = _axes(particle)
    upper = disk.integral_upper
    kw = {"flow_rate": q, "half_gap": h}
    prolate = axes[0] >= axes[1]
    notes = list(disk_case.notes(case))

    radii = np.linspace(r1, r2, disk.radial_points)
    zeta = np.linspace(0.0, 1.0, disk.height_points)
    R, Zt = np.meshgrid(radii, zeta, indexing="ij")
    with progress.stage("map of the minimum"):
        pmap = fp.minimum_map(R, Zt * h, axes, viscosity=mu, integral_upper=upper, **kw)
    heights = np.asarray(disk.heights, dtype=float)
    at_outlet = fp.minimum_map(np.full_like(heights, r2), heights * h, axes, viscosity=mu,
                               integral_upper=upper, **kw)
    # the least negative height at the outlet: the map's best, refined by a bounded search
    def negative(zt):
        return -float(fp.minimum_map(r2, zt * h, axes, integral_upper=upper, **kw).pbar)

    k = int(np.argmax(pmap.pbar[-1]))
    lo, hi = zeta[max(k - 1, 0)], zeta[min(k + 1, zeta.size - 1)]
    best = minimize_scalar(negative, bounds=(lo, hi), method="bounded",
                           options={"xatol": 1e-12})
    height_least, pbar_least = float(best.x), -float(best.fun)
    if pbar_least < pmap.pbar[-1, k]:
        height_least, pbar_least = float(zeta[k]), float(pmap.pbar[-1, k])

    grid_rows, grid_heights = None, None
    special = fp.minimum_map(np.array([r2, r2]), np.array([0.0, h]), axes, integral_upper=upper,
                             **kw).pbar
    dissertation = {"published": PUBLISHED, "h_mm": h * 1e3}
    if prolate:
        with progress.stage("grid check"):
            g, _ = fp.grid_minimum(radii[None, :], heights[:, None] * h, axes,
                                   n_phi=disk.grid_longitudes, n_theta=disk.grid_latitudes,
                                   integral_upper=upper, **kw)
            exact = fp.minimum_map(radii[None, :], heights[:, None] * h, axes,
                                   integral_upper=upper, **kw).pbar
        grid_heights = g[:, -1]
        grid_rows = {"height": np.repeat(heights, radii.size), "r": np.tile(radii, heights.size),
                     "pbar_grid": g.ravel(), "pbar_exact": exact.ravel()}
        g25, _ = fp.grid_minimum(r2, 0.25 * h, axes, n_phi=disk.grid_longitudes,
                                 n_theta=disk.grid_latitudes, integral_upper=upper, **kw)
        ours = [float(special[0]), float(g25)]
        dissertation.update({
            "ours": {"pbar_min_wall_centreline": ours[0], "grid_pbar_min_x3_0.25": ours[1]},
            "ours_divided_by_h_mm": {"pbar_min_wall_centreline": ours[0] / (h * 1e3),
                                     "grid_pbar_min_x3_0.25": ours[1] / (h * 1e3)},
        })
    else:
        notes.append("an oblate particle is minimal at its rim: the map is searched point by "
                     "point and the grid check (a search at the tip) is left out")

    p0 = _initial_direction(particle)
    transit = flow.transit_time(heights * h, r1, r2, **kw)
    finite = transit[np.isfinite(transit)]
    t_wall = float(finite.max()) if finite.size else float(flow.transit_time(0.0, r1, r2, **kw))
    paths = []
    with progress.stage("trajectories"):
        for zt, t in zip(heights, transit, strict=True):
            paths.append(fp.trajectory(zt * h, p0, axes, inlet_radius=r1, outlet_radius=r2,
                                       t_end=None if np.isfinite(t) else t_wall,
                                       n_points=disk.trajectory_points, integral_upper=upper,
                                       **kw))
    if np.any(~np.isfinite(transit)):
        notes.append(f"a fibre on a wall (z = h) is not carried (no slip): it turns in the wall "
                     f"shear at the inlet radius for {t_wall:.4g} s, the longest transit time of "
                     "the other heights (or the centreline's)")

    ubar = flow.mean_velocity(q, h)
    results = {
        "heights": heights,
        "pbar_min_heights": at_outlet.pbar,
        "grid_pbar_min_heights": grid_heights,
        "p_min_heights": at_outlet.pressure,
        "direction_heights": at_outlet.direction,
        "pbar_min_centreline": float(special[0]),
        "pbar_min_wall": float(special[1]),
        "pbar_min_global": float(min(pmap.pbar.min(), special.min())),
        "pbar_min_least": pbar_least,
        "height_least": height_least,
        "mean_velocity": ubar,
        "inlet_radius": r1,
        "outlet_radius": r2,
        "pressure_drop": float(flow.gap_pressure_drop(r2, r1, viscosity=mu, **kw)),
        "tip_coefficient": fp.tip_coefficient(axes, integral_upper=upper) if prolate else None,
        "shear_rate_outlet_wall": 2.0 * ubar / r2,
        "trajectories": [{
            "height": tr.z / h, "reached_outlet": tr.reached_outlet, "time": float(tr.t[-1]),
            "final_radius": float(tr.r[-1]), "final_direction": tr.direction[-1],
            "pbar_tip_final": float(tr.pbar_tip[-1]), "pbar_tip_min": float(tr.pbar_tip.min()),
            "r_pbar_tip_min": float(tr.r[int(np.argmin(tr.pbar_tip))]),
        } for tr in paths],
        "dissertation": dissertation,
        "frame": "x1 radial, x2 azimuthal, x3 across the gap (z = 0 mid-plane, z = h wall)",
    }
    columns = {"r": R.ravel(), "z": (Zt * h).ravel(), "height": Zt.ravel(),
               "pbar_min": pmap.pbar.ravel(), "p_min": pmap.pressure.ravel(),
               "p1": pmap.direction[..., 0].ravel(), "p2": pmap.direction[..., 1].ravel(),
               "p3": pmap.direction[..., 2].ravel(), "rate": pmap.rate.ravel(),
               "flow_type": pmap.flow_type.ravel()}
    traj = {"height": np.concatenate([np.full(tr.t.size, tr.z / h) for tr in paths]),
            "t": np.concatenate([tr.t for tr in paths]),
            "r": np.concatenate([tr.r for tr in paths]),
            **{f"p{i + 1}": np.concatenate([tr.direction[:, i] for tr in paths])
               for i in range(3)},
            "pbar_tip": np.concatenate([tr.pbar_tip for tr in paths]),
            "pbar_min": np.concatenate([tr.pbar_min for tr in paths])}
    data = {"map": columns, "map_shape": R.shape, "grid": grid_rows, "trajectories": traj,
            "paths": paths, "half_gap": h, "height_least": height_least}
    return results, data, notes


def _initial_direction(particle):
    """The trajectories' initial axis: ``direction``, or that of ``orientation``, else x1."""
    if particle.direction is not None:
        return np.array(particle.direction)
    if particle.orientation is not None:
        phi, theta, _ = particle.orientation
        return kinematics.direction(phi, theta)
    return np.array([1.0, 0.0, 0.0])


def _write(folder, result):
    """Write the map, grid check and trajectories (npz/CSV) and the figures (rank 0)."""
    data = result.data
    folder.write_npz("map.npz", data["map"], MAP_UNITS)
    folder.write_csv("map.csv", data["map"], MAP_UNITS)
    if data["grid"] is not None:
        folder.write_csv("grid.csv", data["grid"], GRID_UNITS)
    folder.write_csv("trajectories.csv", data["trajectories"], TRAJECTORY_UNITS)
    if data["figures"]:
        from fenicsvoid.gated_disk import figures

        figures.map_figure(data["map"], data["map_shape"], path=folder.file("map.png"),
                           height_least=data["height_least"])
        figures.trajectories_figure(data["paths"], data["half_gap"],
                                    path=folder.file("trajectories.png"))


def run(case, comm):
    """Run a gated_disk case (numpy on rank 0, broadcast to all ranks).

    Args:
        case: validated :class:`fenicsvoid.cases.Case` with ``scene = "gated_disk"``.
        comm: MPI communicator.

    Returns:
        :class:`fenicsvoid.output.Result`.

    Raises:
        RuntimeError: on every rank if the computation fails on rank 0.
    """
    with progress.stage("disk study"):
        _, (results, data, notes) = output.compute_on_root(comm, lambda: _compute(case))
    if np.isfinite(case.disk.integral_upper):
        notes.append(f"Jeffery's integrals truncated at {case.disk.integral_upper} (units of "
                     "b²), as the dissertation's code did: pressures are about 1 % high "
                     "(spec 05 §3.3)")
    data["figures"] = case.output.figures
    return output.Result(output._plain(results), {k: UNITS[k] for k in results}, notes, data,
                         _write)
