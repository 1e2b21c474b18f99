# SPDX-License-Identifier: MIT
"""Lubrication flow of a centre-gated disk (spec 05 §4, B.6; (B.30)–(B.31)).

Melt enters between two parallel plates at the gate (the axis) and spreads radially. With the
plates at ``z = ±h`` (``h`` the half gap) and ``Q`` the volumetric flow rate, the lubrication
(Hele-Shaw) solution is

    v_r = ū (h/r) (1 − ζ²),   v_θ = v_z = 0,   ū = 3Q/(8πh²),   ζ = z/h        (B.30)

(``Q = ∫ 2πr v_r dz`` over the gap). In Cartesian components ``x = (x1, x2, x3)``,
``r = sqrt(x1² + x2²)``, ``z = x3``, the velocity gradient ``L_ij = ∂v_i/∂x_j`` is

    L_αβ = (ūh/r²)(1 − ζ²)(δ_αβ − 2 x_α x_β / r²),   L_α3 = −2ū ζ x_α / r²      (α, β = 1, 2)

and at a point of the plane ``x2 = 0`` (the frame of (B.31): x1 radial, x2 azimuthal, x3 across
the gap) the non-zero components are ``L11 = −L22 = −v_r/r`` and ``L13 = −2ūζ/r``, i.e. (B.31)
times ū/h. The flow is trace-free (incompressible) everywhere. On the centreline (ζ = 0) it is
planar extension, stretching along the azimuth x2; on the walls (ζ = ±1) it is simple shear in
the (x1, x3) plane; in between, both. ``γ̇_c = sqrt(2Γ:Γ)`` varies with the position, so the
pressure of a fibre is compared in p̄ = (p − p0)/(μγ̇_c) (B.50).

The driving pressure falls as ``dp/dr = μ ∂²v_r/∂z² = −2μū/(h r)``; the fibre sees it as its
local far-field pressure p0(r) (:func:`gap_pressure_drop`).
"""

import numpy as np

__all__ = ["gap_pressure_drop", "mean_velocity", "radial_velocity", "transit_time", "velocity",
           "velocity_gradient"]


def mean_velocity(flow_rate, half_gap):
    """ū = 3Q/(8πh²) of (B.30), m/s.

    Args:
        flow_rate: Q, m³/s.
        half_gap: h, m.
    """
    return 3.0 * flow_rate / (8.0 * np.pi * half_gap**2)


def radial_velocity(r, z, *, flow_rate, half_gap):
    """v_r = ū (h/r)(1 − (z/h)²) (B.30), m/s; r and z broadcast, m."""
    r = np.asarray(r, dtype=float)
    zeta = np.asarray(z, dtype=float) / half_gap
    return mean_velocity(flow_rate, half_gap) * half_gap / r * (1.0 - zeta**2)


def _split(x):
    x = np.asarray(x, dtype=float)
    if x.shape[-1:] != (3,):
        raise ValueError(f"x: expected points of shape (..., 3), found {x.shape}")
    r = np.hypot(x[..., 0], x[..., 1])
    if np.any(r == 0.0):
        raise ValueError("x: the gate axis r = 0 is singular (the lubrication flow starts at the "
                         "inlet radius)")
    return x, r


def velocity(x, *, flow_rate, half_gap):
    """Velocity (B.30) at Cartesian points ``x`` (..., 3), m → (..., 3), m/s."""
    x, r = _split(x)
    vr = radial_velocity(r, x[..., 2], flow_rate=flow_rate, half_gap=half_gap)
    v = np.zeros_like(x)
    v[..., 0] = vr * x[..., 0] / r
    v[..., 1] = vr * x[..., 1] / r
    return v


def velocity_gradient(x, *, flow_rate, half_gap):
    """``L_ij = ∂v_i/∂x_j`` of (B.30) at Cartesian points ``x`` (..., 3), m → (..., 3, 3), 1/s.

    (B.31) in the plane x2 = 0; the module docstring gives the general form.
    """
    x, r = _split(x)
    ubar = mean_velocity(flow_rate, half_gap)
    zeta = x[..., 2] / half_gap
    L = np.zeros(x.shape[:-1] + (3, 3))
    e = x[..., :2] / r[..., None]  # radial unit vector in the plane
    radial = ubar * half_gap / r**2 * (1.0 - zeta**2)
    L[..., :2, :2] = radial[..., None, None] * (np.eye(2) - 2.0 * e[..., :, None] * e[..., None, :])
    L[..., :2, 2] = (-2.0 * ubar * zeta / r)[..., None] * e
    return L


def transit_time(z, inlet_radius, outlet_radius, *, flow_rate, half_gap):
    """Time to be carried from the inlet to the outlet radius at height z, s (inf on a wall).

    ``r dr = ūh(1 − ζ²) dt`` gives ``t = (r2² − r1²)/(2ūh(1 − ζ²))``.
    """
    zeta = np.asarray(z, dtype=float) / half_gap
    speed = mean_velocity(flow_rate, half_gap) * half_gap * (1.0 - zeta**2)
    with np.errstate(divide="ignore"):
        return np.where(speed > 0.0, (outlet_radius**2 - inlet_radius**2) / (2.0 * speed), np.inf)


def gap_pressure_drop(r, inlet_radius, *, flow_rate, half_gap, viscosity):
    """Driving pressure ``p(r1) − p(r) = (2μū/h) ln(r/r1)`` of the lubrication flow, Pa."""
    ubar = mean_velocity(flow_rate, half_gap)
    return 2.0 * viscosity * ubar / half_gap * np.log(np.asarray(r, dtype=float) / inlet_radius)
