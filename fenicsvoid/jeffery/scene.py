# SPDX-License-Identifier: MIT
"""The ``scene = "jeffery"`` driver: orbit, surface pressure along it, and the pressure optimum.

A rigid spheroid (3D) or ellipse (2D, spec 05 §3.6) in a homogeneous Newtonian flow (spec 05
§2–4): :func:`fenicsvoid.jeffery.orbits.orbit` gives the orientation history, the surface
pressure extremes are evaluated at every output instant (exact: one batched eigenproblem per
instant), and :func:`fenicsvoid.jeffery.optimise.exact_minimum` finds the most negative
surface pressure over surface point × orientation.

Choices the spec leaves open:

* Pressures in ``summary.json`` are absolute, ``p = p0 + (p − p0)`` with p0 the case's
  ``[fluid] reference_pressure`` (the far-field pressure, default 0); the normalised values
  ``pbar_* = (p − p0)/(μ γ̇_c)`` (5.126) sit beside them.
* ``p_tip_*`` is the pressure at the particle tips X = ±a e1 (equal by fore–aft symmetry).
* **Frame.** The orbit is computed in the dissertation frame (spec 05 §1). With ``[flow] frame
  = "field"`` (``v1 = γ̇ x2``) the custom L and ``[particle] direction`` are read in the field
  frame and ``principal_direction``, ``stable_direction`` and ``p_opt_direction`` reported in
  it (``frame`` in the summary). Euler angles (``[particle] orientation``, the history,
  ``p_opt_orientation``) are those of spec 05 §1 in the dissertation frame; the in-plane
  angles are measured in the flow–gradient plane as before, and surface points in the
  particle's own frame.
* The optimum is global over orientations in 3D (``p_opt_*``); the dissertation constrained
  θ = −π/2 (in-plane), which coincides for the eight flow types of spec 05 §1 and a prolate
  spheroid. It is found by the exact reduction of
  :func:`~fenicsvoid.jeffery.optimise.exact_minimum` (trace inequality over orientations, a
  one-dimensional search over the surface normal) rather than by the spec's local
  ``trust-constr`` optimiser (:func:`~fenicsvoid.jeffery.optimise.minimise_pressure`, kept in
  the library with its tests): the local optimiser is started from a handful of points and, for
  oblate particles, converges to the symmetric stationary orientation with the disc normal on
  the vorticity axis (where the Euler angles also lock) instead of the rim minimum — for
  r_e = 1e-3 in simple shear −850 μγ̇ against the global −1062 μγ̇, which the orbit itself
  reaches. ``p_opt_iterations`` counts the normals evaluated by that search.
  ``p_opt_analytic`` is the closed-form tip value −2μ(β0/β''0)λ_max (spec 05 §4), the global
  minimum of a prolate spheroid only; an oblate one gets a note.
* Final comparison: the optimum can never be above a surface value the orbit has seen; if the
  search ever ended above the orbit's minimum (beyond rounding), the orbit's point is reported
  instead, with a note saying so.
* In 2D the optimum is over the in-plane angle, found by a bounded scalar minimisation of the
  exact extreme, with the same final comparison.
* The numpy computation runs on rank 0 and the result is broadcast (DESIGN.md, MPI).
"""

import dataclasses
import math

import numpy as np
from scipy import optimize

from fenicsvoid import kinematics, output, progress
from fenicsvoid.jeffery import orbits, pressure
from fenicsvoid.jeffery.optimise import analytic_minimum, exact_minimum

__all__ = ["run"]

UNITS = {
    "period": "s", "half_period": "s", "stall_angle": "rad", "stall_time": "s",
    "onset_angle": "rad", "regime": "", "stable_direction": "", "flow_type_number": "",
    "shear_rate_c": "1/s", "aspect_ratio": "", "shape_factor": "",
    "p_tip_min": "Pa", "p_tip_max": "Pa", "p_surface_min": "Pa", "p_surface_max": "Pa",
    "t_p_surface_min": "s", "x_p_surface_min": "m",
    "pbar_tip_min": "", "pbar_tip_max": "", "pbar_surface_min": "", "pbar_surface_max": "",
    "p_opt_min": "Pa", "pbar_opt_min": "", "p_opt_orientation": "rad", "p_opt_location": "m",
    "p_opt_direction": "", "p_opt_analytic": "Pa", "p_opt_iterations": "", "frame": "",
    "steps": "", "method": "", "principal_rates": "1/s", "principal_direction": "",
    "principal_angle": "rad",
}

HISTORY_UNITS = {
    "t": "s", "phi": "rad", "theta": "rad", "psi": "rad",
    "phi_rate": "rad/s", "theta_rate": "rad/s", "psi_rate": "rad/s",
    "p_tip": "Pa", "p_min": "Pa", "p_max": "Pa", "pbar_tip": "", "pbar_min": "", "pbar_max": "",
}
"""Units of the ``history.csv`` columns: Euler angles and their rates (spec 05 §1), absolute
pressures and ``pbar_* = (p − p0)/(μ γ̇_c)`` (5.126), dimensionless."""


@dataclasses.dataclass
class PressureHistory:
    """Surface-pressure extremes at each output instant, ``p − p0`` in Pa."""

    tip: np.ndarray
    minimum: np.ndarray
    maximum: np.ndarray
    x_min: np.ndarray
    scale: np.ndarray


def orbit_pressure(orb, axes, *, viscosity, integral_upper=math.inf):
    """Surface-pressure extremes along an orbit (spec 05 §3.3, §3.6).

    Args:
        orb: :class:`fenicsvoid.jeffery.orbits.Orbit`.
        axes: semi-axes (a, b, b) (3D) or (a, b) (2D), m.
        viscosity: μ, Pa·s.
        integral_upper: truncation of Jeffery's integrals (3D only; inf = exact).

    Returns:
        :class:`PressureHistory` of M instants; ``x_min`` local points (M, 3) or (M, 2), m.
    """
    if orb.planar:
        L2 = kinematics.in_plane_gradient(orb.L)
        L_loc = kinematics.local_gradient(L2, orbits.planar_rotation(orb.angles[:, 0]))
        ext = pressure.ellipse_pressure_extrema(L_loc, axes, viscosity=viscosity)
    else:
        L_loc = kinematics.local_gradient(orb.L, orb.Z)
        ext = pressure.surface_pressure_extrema(L_loc, axes, viscosity=viscosity,
                                                integral_upper=integral_upper)
    return PressureHistory(ext.p_tip, ext.p_min, ext.p_max, ext.x_min, ext.scale)


def _planar_optimum(L, axes, viscosity):
    """Most negative 2D surface pressure over the in-plane angle (exact extreme, bounded search)."""
    L2 = kinematics.in_plane_gradient(L)

    def p_min(phi):
        L_loc = kinematics.local_gradient(L2, orbits.planar_rotation(phi))
        return float(pressure.ellipse_pressure_extrema(L_loc, axes, viscosity=viscosity).p_min)

    grid = np.linspace(0.0, math.pi, 73)
    k = int(np.argmin([p_min(phi) for phi in grid]))
    res = optimize.minimize_scalar(p_min, bounds=(grid[max(k - 1, 0)], grid[min(k + 1, 72)]),
                                   method="bounded", options={"xatol": 1e-10})
    L_loc = kinematics.local_gradient(L2, orbits.planar_rotation(res.x))
    ext = pressure.ellipse_pressure_extrema(L_loc, axes, viscosity=viscosity)
    return res.x, ext


def _compute(case):
    """All results of the scene (rank 0)."""
    flow, particle, fluid, tm, opts = case.flow, case.particle, case.fluid, case.time, case.jeffery
    L = flow.velocity_gradient
    planar = particle.shape == "ellipse"
    r_e, b, mu, p0 = particle.aspect_ratio, particle.semi_minor, fluid.viscosity, \
        fluid.reference_pressure
    steps = {"n_steps": tm.n_steps} if tm.n_steps else {"dt": tm.dt} if tm.dt else {}
    orb = orbits.orbit(L, r_e, particle.angles_in(flow.frame), tm.t_end or None,
                       method=opts.method, planar=planar, stall_tolerance=tm.stall_tolerance,
                       **steps)
    axes = np.array([r_e * b, b] if planar else [r_e * b, b, b])
    hist = orbit_pressure(orb, axes, viscosity=mu, integral_upper=opts.integral_upper)
    # normalising rate: the full Γ (TA/STA), in-plane for the ellipse
    rate = float(kinematics.scalar_rate(kinematics.in_plane_gradient(L) if planar else L))
    scale = mu * rate
    k_min = int(np.argmin(hist.minimum))
    # principal strain-rate directions (B.5); the stretching one carries the tip minimum (B.28)
    rates, vectors = kinematics.principal_directions(kinematics.deviatoric(L))
    stretch = vectors[:, -1] * (1.0 if vectors[2, -1] >= 0 else -1.0)
    res = {
        "period": orb.period, "half_period": orb.half_period, "stall_angle": orb.stall_angle,
        "stall_time": orb.stall_time, "onset_angle": orb.onset_angle, "regime": orb.regime,
        "stable_direction": orb.stable_direction,
        "flow_type_number": float(kinematics.flow_type_number(L)),
        "shear_rate_c": rate, "aspect_ratio": r_e, "shape_factor": orbits.shape_factor(r_e),
        "p_tip_min": p0 + hist.tip.min(), "p_tip_max": p0 + hist.tip.max(),
        "p_surface_min": p0 + hist.minimum.min(), "p_surface_max": p0 + hist.maximum.max(),
        "t_p_surface_min": orb.t[k_min], "x_p_surface_min": hist.x_min[k_min],
        "pbar_tip_min": hist.tip.min() / scale, "pbar_tip_max": hist.tip.max() / scale,
        "pbar_surface_min": hist.minimum.min() / scale,
        "pbar_surface_max": hist.maximum.max() / scale,
        "steps": len(orb.t) - 1, "method": orb.method,
        "principal_rates": rates, "principal_direction": stretch,
        "principal_angle": float(np.mod(np.arctan2(stretch[2], stretch[1]), math.pi)),
    }
    notes = []
    if opts.optimise:
        res.update(_optimum(L, axes, b, mu, p0, planar, opts.integral_upper, notes))
        _check_against_orbit(res, orb, hist, k_min, p0, notes)
        res["pbar_opt_min"] = (res["p_opt_min"] - p0) / scale
    # directions in the case's frame (Euler angles and the in-plane angle stay as defined)
    for key in ("stable_direction", "principal_direction", "p_opt_direction"):
        if res.get(key) is not None:
            res[key] = kinematics.to_frame(np.asarray(res[key], float), flow.frame, order=1)
    res["frame"] = flow.frame
    history = {
        "t": orb.t, "phi": orb.angles[:, 0], "theta": orb.angles[:, 1], "psi": orb.angles[:, 2],
        "phi_rate": orb.angle_rates[:, 0], "theta_rate": orb.angle_rates[:, 1],
        "psi_rate": orb.angle_rates[:, 2],
        "p_tip": p0 + hist.tip, "p_min": p0 + hist.minimum, "p_max": p0 + hist.maximum,
        "pbar_tip": hist.tip / scale, "pbar_min": hist.minimum / scale,
        "pbar_max": hist.maximum / scale,
    }
    snapshot = {"L_loc": (kinematics.local_gradient(kinematics.in_plane_gradient(orb.L),
                                                    orbits.planar_rotation(orb.angles[k_min, 0]))
                          if planar else kinematics.local_gradient(orb.L, orb.Z[k_min])),
                "t": float(orb.t[k_min]), "axes": axes, "viscosity": mu, "p0": p0,
                "planar": planar, "integral_upper": opts.integral_upper, "scale": scale}
    return res, history, snapshot, notes


def _optimum(L, axes, b, mu, p0, planar, integral_upper, notes):
    """``p_opt_*``: the most negative surface pressure over surface point × orientation."""
    if planar:
        phi, ext = _planar_optimum(L, axes, mu)
        return {"p_opt_min": p0 + float(ext.p_min),
                "p_opt_orientation": [float(phi), -math.pi / 2, 0.0],
                "p_opt_location": ext.x_min, "p_opt_iterations": None,
                "p_opt_direction": [0.0, math.cos(phi), math.sin(phi)], "p_opt_analytic": None}
    best = exact_minimum(L, axes / b, viscosity=mu, integral_upper=integral_upper)
    tip = analytic_minimum(L, axes / b, viscosity=mu)
    if axes[0] < axes[1] and tip.pressure > best.pressure:
        notes.append("oblate spheroid: the minimum surface pressure sits off the axis (at the "
                     "rim for a thin disc); p_opt_analytic is the closed-form value on the axis "
                     "(the centre of the flat face, spec 05 §4), not the global minimum")
    return {"p_opt_min": p0 + best.pressure, "p_opt_orientation": best.angles,
            "p_opt_location": best.point * b, "p_opt_direction": best.direction,
            "p_opt_iterations": best.n_evaluations, "p_opt_analytic": p0 + tip.pressure}


def _check_against_orbit(res, orb, hist, k_min, p0, notes):
    """Final comparison: the global optimum is never above a surface value the orbit has seen.

    The orbit's minimum is exact at each instant (one eigenproblem), and the optimum is a
    minimum over all orientations, so ``p_opt ≤ p_surface`` holds up to rounding (64 ε of the
    pressure). Should the search ever end above that, the orbit's point is reported with a note.
    """
    seen = float(hist.minimum[k_min])
    found = res["p_opt_min"] - p0
    if seen >= found - 64.0 * np.finfo(float).eps * max(abs(seen), abs(found)):
        return
    notes.append(f"the optimum search ended at p - p0 = {found:.9g} Pa, above the orbit's surface "
                 f"minimum {seen:.9g} Pa at t = {orb.t[k_min]:.6g} s: the orbit's point is "
                 "reported as p_opt")
    res.update({"p_opt_min": p0 + seen, "p_opt_orientation": orb.angles[k_min],
                "p_opt_location": hist.x_min[k_min], "p_opt_direction": orb.p[k_min],
                "p_opt_iterations": None})


def _write(folder, result):
    """Write the CSV history and the figures into a :class:`ResultsFolder` (rank 0).

    ``history.csv``: one row per output instant, the columns of :data:`HISTORY_UNITS`.
    """
    data = result.data
    folder.write_csv("history.csv", data["history"], HISTORY_UNITS)
    if data["figures"]:
        from fenicsvoid.jeffery import figures

        figures.history_figure(data["history"], folder.file("history.png"),
                               stall_angle=result.results["stall_angle"])
        figures.surface_pressure_figure(data["snapshot"], folder.file("surface_pressure.png"))


def run(case, comm):
    """Run a Jeffery case (numpy on rank 0, broadcast to all ranks).

    Args:
        case: validated :class:`fenicsvoid.cases.Case` with ``scene = "jeffery"``.
        comm: MPI communicator.

    Returns:
        :class:`fenicsvoid.output.Result`.

    Raises:
        RuntimeError: on every rank if the computation fails on rank 0.
    """
    with progress.stage("orbit and surface pressure"):
        _, (res, history, snapshot, found) = output.compute_on_root(comm,
                                                                    lambda: _compute(case))
    notes = list(case.flow.notes) + found
    if math.isfinite(case.jeffery.integral_upper):
        notes.append(f"Jeffery's integrals truncated at {case.jeffery.integral_upper} (units of "
                     "b²), as the dissertation's code did: pressures are about 1 % high "
                     "(spec 05 §3.3)")
    units = {k: UNITS[k] for k in res}
    return output.Result(output._plain(res), units, notes,
                         {"history": history, "snapshot": snapshot,
                          "figures": case.output.figures}, _write)
