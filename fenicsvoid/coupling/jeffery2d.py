# SPDX-License-Identifier: MIT
"""The fast fibre path: 2D Jeffery orbit driven by L(t) along a streamline (spec 07 §2.4, B.2).

For every initial angle at once: ``θ' = Ξ3 + κ Γ12`` (B.15) of the local gradient
(:func:`fenicsvoid.jeffery.orbits.planar_angular_velocity`, written out in
:func:`angular_velocity` for the RK4 stages), advanced by the RK4 driver of
:mod:`fenicsvoid.coupling.frames`; the surface pressure is Jeffery's 2D ellipse pressure (B.6)
(:func:`fenicsvoid.jeffery.pressure.ellipse_pressure_extrema`, exact extremes over the surface)
with the streamline pressure p_ψ as gauge: ``p = p_ψ + p_Jeffery`` (spec 07 §2.4: the dilute,
m → ∞ reference; no interaction, no stall in simple shear). The fibre centre moves with the
streamline (one-way coupling, u_c = u_ψ).

Choices the spec leaves open:

* Viscosity: a number (Newtonian, Pa·s) or a viscosity law (:mod:`fenicsvoid.rheology`), then
  ``μ(γ̇_ψ(t))`` at the node (the Newtonian Jeffery pressure with the local macro viscosity — a
  quasi-Newtonian estimate; the FEA path is the shear-thinning model).
* Tip region: ``|x1| ≥ 0.95 a`` (:data:`fenicsvoid.coupling.frames.TIP_FRACTION`).
"""

import numpy as np

from fenicsvoid import kinematics
from fenicsvoid.coupling import frames
from fenicsvoid.jeffery import orbits, pressure

__all__ = ["FIBRE_CH7", "along_streamline", "angular_velocity"]

FIBRE_CH7 = {"semi_major": 42e-6, "aspect_ratio": 6.0}
"""The Chapter 7 fibre: half-length 42 µm, r_e = 6 (spec 07 §2.4, L4392)."""


def _viscosity(viscosity, rate):
    if hasattr(viscosity, "viscosity"):
        return viscosity.viscosity(rate)
    mu = float(viscosity)
    if not mu > 0:
        raise ValueError(f"viscosity: expected a positive viscosity (Pa·s), found {viscosity!r}")
    return np.full(np.shape(rate), mu)


def angular_velocity(L2, theta, kappa):
    """θ' = Ξ3 + κ Γ12_loc (B.15) written out for the RK4 stages (no validation, vectorised).

    With ``Γ = sym(L2)`` trace-free (g11 = −g22, g12): ``Γ12_loc = g12 cos 2θ − g11 sin 2θ``;
    the same value as :func:`fenicsvoid.jeffery.orbits.planar_angular_velocity` (tested), ~20×
    cheaper per call, which is what the fast path needs (4 calls per step).

    Args:
        L2: (..., 2, 2) trace-free in-plane gradients, 1/s.
        theta: (...) angles, rad.
        kappa: shape factor (r_e² − 1)/(r_e² + 1).

    Returns:
        θ' (...), rad/s.
    """
    g11 = 0.5 * (L2[..., 0, 0] - L2[..., 1, 1])
    g12 = 0.5 * (L2[..., 0, 1] + L2[..., 1, 0])
    two = 2.0 * theta
    return 0.5 * (L2[..., 1, 0] - L2[..., 0, 1]) + kappa * (g12 * np.cos(two) - g11 * np.sin(two))


def along_streamline(line, *, theta0=None, viscosity, aspect_ratio=6.0, semi_major=42e-6,
                     stride=1):
    """Jeffery 2D orbits and surface pressures of all initial angles along one streamline.

    Args:
        line: :class:`fenicsvoid.coupling.streamlines.Streamline`.
        theta0: (A,) initial angles (rad, CCW from x); default the 13 of spec 07 §2.5.
        viscosity: μ (Pa·s) or a viscosity law.
        aspect_ratio: r_e = a/b > 1.
        semi_major: a, m.
        stride: RK4 step in sampling intervals.

    Returns:
        :class:`fenicsvoid.coupling.frames.FibreHistory` with ``model = "jeffery"``.
    """
    theta0 = frames.default_initial_angles() if theta0 is None else np.atleast_1d(theta0)
    r_e = float(aspect_ratio)
    if not r_e > 1:
        raise ValueError(f"aspect_ratio: expected r_e > 1, found {aspect_ratio!r}")
    a = float(semi_major)
    axes = (a, a / r_e)
    path = frames.GradientPath(line.t, line.L)

    kappa = orbits.shape_factor(r_e)

    def rate(L2, theta):
        return angular_velocity(L2, theta, kappa)

    nodes, theta, theta_rate = frames.rk4_angles(rate, theta0, line.t, path, stride=stride)
    L2 = frames.to_fibre_plane(line.L[nodes])                      # (M, 2, 2)
    L_loc = kinematics.local_gradient(L2[None], orbits.planar_rotation(theta))  # (A, M, 2, 2)
    mu = _viscosity(viscosity, line.gamma_dot[nodes])[None, :]
    ext = pressure.ellipse_pressure_extrema(L_loc, axes, viscosity=1.0)
    p_stream = line.p[nodes]
    return frames.FibreHistory(
        label=line.label, model="jeffery", theta0=np.asarray(theta0, float), t=line.t[nodes],
        index=nodes, x=line.x[nodes], p_stream=p_stream, theta=theta, theta_rate=theta_rate,
        p_min=p_stream + mu * ext.p_min, p_max=p_stream + mu * ext.p_max,
        p_tip=p_stream + mu * ext.p_tip, x_min=ext.x_min, x_max=ext.x_max,
        min_at_tip=frames.at_tip(ext.x_min, a), max_at_tip=frames.at_tip(ext.x_max, a),
        semi_axes=axes, info={"aspect_ratio": r_e, "stride": stride})
