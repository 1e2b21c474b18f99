# SPDX-License-Identifier: MIT
"""Jeffery's surface pressure on a fibre carried by the centre-gated disk flow (spec 05 §4, B.6).

A fibre of semi-axes (a, b, b) with ``a ≪ h`` sees the lubrication flow of
:mod:`fenicsvoid.gated_disk.flow` as homogeneous over its length: at its centre X0 the velocity
gradient ``L(X0)`` of (B.31) and Jeffery's solution (spec 05 §2–3) apply. The dissertation's
objective (B.36) adds X0 to the variables of (5.19) and bounds it by (B.32); the normaliser
γ̇_c(X0) then varies with the position (B.50)–(B.53).

Three facts reduce the optimisation to closed forms (each is checked in the tests against the
exact global search :func:`fenicsvoid.jeffery.optimise.exact_minimum`, which allows any
truncation of the integrals):

* The tip pressure of a spheroid depends on the flow only through the axial strain rate:
  ``p_tip − p0 = μ K (p·Γ·p)`` with a constant K < 0 of the shape (and of the truncation of
  Jeffery's integrals; K = −2β0/β''0 for the exact ones, spec 05 §3.3), since at the tip normal
  the surface form of §3.3 is diagonal, ``diag(k1, k2, k2)``, and Γ is trace-free.
* Over orientations its minimum is at the stretching eigenvector of Γ(X0):
  ``p̄_min(X0) = K λ_max(Γ)/γ̇_c`` (spec 05 §4, analytic shortcut). For a prolate spheroid it is
  the global minimum over the surface too; an oblate one is minimal at its rim, so it is
  searched point by point with :func:`~fenicsvoid.jeffery.optimise.exact_minimum`.
* ``λ_max/γ̇_c`` depends only on the type of the flow at X0, not on its magnitude: p̄_min is
  the same on the whole centreline (planar extension) and on both walls (simple shear), where
  ``λ_max/γ̇_c = 1/2``, and is larger (less negative) in between, where the flow mixes both.
  (B.32)'s bounds therefore hold the global minimum on their faces X0_3 = 0 and X0_3 = 1.

The dissertation's grid check (100 radii × 96 longitudes × 48 latitudes at the tip) is
:func:`grid_minimum`; the fibre's path through the disk (its Figs. 5.27–5.28) is
:func:`trajectory`: carried along its streamline (``z`` fixed, ``ṙ = v_r``) while its axis
follows Jeffery's equation ``ṗ = Ξp + κ(Γp − (p·Γp)p)`` in the local ``L(r, z)``.
"""

from typing import NamedTuple

import numpy as np
from scipy.integrate import solve_ivp

from fenicsvoid import kinematics
from fenicsvoid.gated_disk import flow
from fenicsvoid.jeffery import orbits, pressure
from fenicsvoid.jeffery.optimise import exact_minimum

__all__ = ["PressureMap", "Trajectory", "grid_minimum", "minimum_map", "tip_coefficient",
           "trajectory"]

_IVP_RTOL = 1e-10
_IVP_ATOL = 1e-12


def tip_coefficient(axes, *, integral_upper=np.inf):
    """K of ``p_tip − p0 = μ K (p·Γ·p)`` for a spheroid (a, b, b) (module docstring).

    Evaluated as the tip pressure (spec 05 §3.3) in a uniaxial extension along the axis,
    ``Γ_loc = diag(1, −½, −½)`` (p·Γ·p = 1), μ = 1.

    Args:
        axes: semi-axes (a, b, b), any length unit.
        integral_upper: truncation of Jeffery's integrals (units of b²; inf = exact).

    Returns:
        K (negative for a prolate spheroid).
    """
    L_loc = np.diag([1.0, -0.5, -0.5])
    return float(pressure.tip_pressure(L_loc, axes, integral_upper=integral_upper))


def _strain(L):
    """The trace-free Γ of L (the disk's L is trace-free already; kept for any L)."""
    return kinematics.rate_of_strain(kinematics.deviatoric(L))


_rate = kinematics.scalar_rate  # γ̇_c = sqrt(2Γ:Γ)


class PressureMap(NamedTuple):
    """:func:`minimum_map` at points (...) of the disk.

    Attributes:
        pbar: the minimum over surface point and orientation of ``(p − p0)/(μγ̇_c)``.
        pressure: the same minimum ``p − p0``, Pa (with the case's μ).
        direction: the fibre axis that reaches it (Cartesian, unit, a sign chosen with
            ``p1 ≥ 0``), shape (..., 3).
        rate: γ̇_c = sqrt(2Γ:Γ) at the point, 1/s.
        flow_type: ``λ_max/γ̇_c``: 1/2 on the centreline and walls (planar flows), down to
            1/(2√3) where the flow is locally equibiaxial (eigenvalues e, e, −2e: at
            ``(1 − ζ²)h/(ζ r) = 1/√2``), the least a trace-free Γ can have.
    """

    pbar: np.ndarray
    pressure: np.ndarray
    direction: np.ndarray
    rate: np.ndarray
    flow_type: np.ndarray


def minimum_map(r, z, axes, *, flow_rate, half_gap, viscosity=1.0, integral_upper=np.inf):
    """Most negative surface pressure of a fibre centred at (r, 0, z), over its orientations.

    Args:
        r: radial positions, m (broadcast with z).
        z: heights above the mid-plane, m (−h ≤ z ≤ h).
        axes: semi-axes (a, b, b) of the fibre, m.
        flow_rate: Q, m³/s.
        half_gap: h, m.
        viscosity: μ, Pa·s.
        integral_upper: truncation of Jeffery's integrals (units of b²).

    Returns:
        :class:`PressureMap` with the broadcast shape of r and z.
    """
    r, z = np.broadcast_arrays(np.asarray(r, dtype=float), np.asarray(z, dtype=float))
    x = np.stack([r, np.zeros_like(r), z], axis=-1)
    L = flow.velocity_gradient(x, flow_rate=flow_rate, half_gap=half_gap)
    rate = _rate(L)
    w, v = np.linalg.eigh(_strain(L))
    lam, direction = w[..., -1], v[..., :, -1]
    direction = np.where(direction[..., :1] < 0.0, -direction, direction)
    a = np.asarray(axes, dtype=float)
    if a[0] >= a[1]:  # prolate (or a sphere): the tip in the stretching direction
        pbar = tip_coefficient(a, integral_upper=integral_upper) * lam / rate
    else:  # oblate: the rim, point by point
        pbar = np.empty(r.shape)
        for k in np.ndindex(r.shape):
            best = exact_minimum(L[k], a, integral_upper=integral_upper)
            pbar[k] = best.pbar
            direction[k] = np.sign(best.direction[0] or 1.0) * best.direction
    return PressureMap(pbar, viscosity * rate * pbar, direction, rate, lam / rate)


def grid_minimum(r, z, axes, *, flow_rate, half_gap, n_phi=96, n_theta=48,
                 integral_upper=np.inf):
    """The dissertation's grid search (L2852): the tip p̄ minimised over an orientation grid.

    ``p = (sin θ cos φ, sin θ sin φ, cos θ)`` with ``φ = 2πk/n_phi`` (k < n_phi) and
    ``θ = πj/n_theta`` (j ≤ n_theta), at each position; the result is above the exact minimum
    of :func:`minimum_map` by the grid's resolution (zero where a grid direction is an
    eigenvector of Γ).

    Args:
        r: radial positions, m (broadcast with z).
        z: heights above the mid-plane, m.
        axes: semi-axes (a, b, b) of a prolate fibre, m.
        flow_rate: Q, m³/s.
        half_gap: h, m.
        n_phi: longitudes of the grid (L2852: 96).
        n_theta: latitudes of the grid (L2852: 48).
        integral_upper: truncation of Jeffery's integrals (units of b²).

    Returns:
        ``(pbar, direction)``: the grid minimum (shape of r and z) and its axis (..., 3).
    """
    r, z = np.broadcast_arrays(np.asarray(r, dtype=float), np.asarray(z, dtype=float))
    x = np.stack([r, np.zeros_like(r), z], axis=-1)
    L = flow.velocity_gradient(x, flow_rate=flow_rate, half_gap=half_gap)
    phi = 2.0 * np.pi * np.arange(n_phi) / n_phi
    theta = np.pi * np.arange(n_theta + 1) / n_theta
    T, P = np.meshgrid(theta, phi, indexing="ij")
    p = np.stack([np.sin(T) * np.cos(P), np.sin(T) * np.sin(P), np.cos(T)], axis=-1).reshape(-1, 3)
    K = tip_coefficient(axes, integral_upper=integral_upper)
    tip = K * np.einsum("ki,...ij,kj->...k", p, _strain(L), p)
    k = np.argmin(tip, axis=-1)
    best = np.take_along_axis(tip, k[..., None], axis=-1)[..., 0]
    return best / _rate(L), p[k]


class Trajectory(NamedTuple):
    """A fibre's path through the disk (:func:`trajectory`).

    Attributes:
        t: time, s (M,).
        r: radial position, m (M,).
        z: height (constant), m.
        direction: unit axis p(t), Cartesian (M, 3).
        pbar_tip: ``(p_tip − p0)/(μγ̇_c)`` of the fibre as oriented, (M,).
        pbar_min: the minimum over orientations at the same position (:func:`minimum_map`), (M,).
        reached_outlet: whether it got to the outlet radius within the time.
    """

    t: np.ndarray
    r: np.ndarray
    z: float
    direction: np.ndarray
    pbar_tip: np.ndarray
    pbar_min: np.ndarray
    reached_outlet: bool


def trajectory(z, direction0, axes, *, inlet_radius, outlet_radius, flow_rate, half_gap,
               t_end=None, n_points=401, integral_upper=np.inf):
    """Carry a fibre from the inlet radius along its streamline and turn it by Jeffery's equation.

    State ``(r, p)``: ``ṙ = v_r(r, z)`` (B.30) and ``ṗ = Ξp + κ(Γp − (p·Γp)p)`` with L(r, z)
    (spec 05 §2.1), DOP853 at rtol 1e-10, stopped at the outlet radius.

    Args:
        z: height, m (−h ≤ z ≤ h; on a wall the fibre is not carried and turns in place).
        direction0: initial axis (3,), normalised here.
        axes: semi-axes (a, b, b), m.
        inlet_radius: r1, where the fibre starts, m.
        outlet_radius: r2 > r1, where it stops, m.
        flow_rate: Q, m³/s.
        half_gap: h, m.
        t_end: time limit, s; None: the transit time at z (:func:`flow.transit_time`), which
            must then be finite.
        n_points: output instants up to the outlet or t_end, evenly spaced in r (in time for a
            fibre on a wall).
        integral_upper: truncation of Jeffery's integrals (units of b²).

    Returns:
        :class:`Trajectory`.

    Raises:
        ValueError: for a wall trajectory without t_end, or bad arguments.
        RuntimeError: if the integration fails.
    """
    a = np.asarray(axes, dtype=float)
    aspect = a[0] / a[1]
    p0 = np.asarray(direction0, dtype=float)
    if p0.shape != (3,) or not np.linalg.norm(p0) > 0:
        raise ValueError(f"direction0: expected a non-zero axis (3,), found {p0.tolist()}")
    p0 = p0 / np.linalg.norm(p0)
    transit = float(flow.transit_time(z, inlet_radius, outlet_radius, flow_rate=flow_rate,
                                      half_gap=half_gap))
    if t_end is None:
        if not np.isfinite(transit):
            raise ValueError("t_end: a fibre on a wall is not carried to the outlet; give a time")
        t_end = transit
    kw = {"flow_rate": flow_rate, "half_gap": half_gap}
    ubar = float(flow.mean_velocity(flow_rate, half_gap))
    zeta = z / half_gap
    kappa = float(orbits.shape_factor(aspect))
    carried = ubar * half_gap * (1.0 - zeta**2)   # r·ṙ, m²/s

    def rhs(_, y):
        # L at (r, 0, z): L11 = −e, L22 = e, L13 = −2ūζ/r = 2s (module flow); M = Ξ + κΓ
        r, p1, p2, p3 = y
        e, s = carried / (r * r), -ubar * zeta / r
        Mp1 = -kappa * e * p1 + (1.0 + kappa) * s * p3
        Mp2 = kappa * e * p2
        Mp3 = (kappa - 1.0) * s * p1
        pMp = p1 * Mp1 + p2 * Mp2 + p3 * Mp3
        return [carried / r, Mp1 - pMp * p1, Mp2 - pMp * p2, Mp3 - pMp * p3]

    def outlet(_, y):
        return y[0] - outlet_radius

    outlet.terminal = True
    outlet.direction = 1.0
    y0 = np.concatenate([[inlet_radius], p0])
    sol = solve_ivp(rhs, (0.0, float(t_end)), y0, method="DOP853", rtol=_IVP_RTOL,
                    atol=_IVP_ATOL, events=outlet, dense_output=True)
    if not sol.success:
        raise RuntimeError(f"disk trajectory (DOP853) failed: {sol.message}")
    t_stop = float(sol.t[-1])
    if carried > 0.0:  # evenly in r: r² = r1² + 2 r·ṙ t
        r_end = np.sqrt(inlet_radius**2 + 2.0 * carried * t_stop)
        t = (np.linspace(inlet_radius, r_end, n_points) ** 2 - inlet_radius**2) / (2.0 * carried)
        t[-1] = t_stop
    else:
        t = np.linspace(0.0, t_stop, n_points)
    y = sol.sol(t)
    r, p = np.minimum(y[0], outlet_radius), y[1:].T
    p = p / np.linalg.norm(p, axis=1, keepdims=True)
    x = np.stack([r, np.zeros_like(r), np.full_like(r, z)], axis=-1)
    L = flow.velocity_gradient(x, **kw)
    K = tip_coefficient(a, integral_upper=integral_upper)
    pbar_tip = K * np.einsum("ki,kij,kj->k", p, _strain(L), p) / _rate(L)
    best = minimum_map(r, np.full_like(r, z), a, integral_upper=integral_upper, **kw).pbar
    return Trajectory(t, r, float(z), p, pbar_tip, best, bool(sol.status == 1))
