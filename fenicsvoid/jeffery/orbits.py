# SPDX-License-Identifier: MIT
"""Jeffery kinematics of a rigid ellipsoid, spheroid or ellipse in a homogeneous flow (spec 05 §2).

The frame and flow conventions are those of :mod:`fenicsvoid.kinematics` (spec 05 §1):
``L_ij = ∂v_i/∂x_j``, shear ``L32 = γ̇``, ``X = Z x`` with ``Z = R1(φ) R3(θ) R1(ψ)``, particle axis
``p = Z e1``, local angular velocity ``Ψ̇`` with ``Z_Θ Θ̇ = Ψ̇`` and global ``ω = Z Ψ̇``.

Equations:

* Torque-free ellipsoid, semi-axes ``(a1, a2, a3)``: ``Ψ̇_k = Ξ_k^loc + M_k D_k`` (5.13), with
  ``(D1, D2, D3) = (Γ23, Γ31, Γ12)`` of ``L_loc = Zᵀ L Z`` and
  ``M_k = (a_i² − a_j²)/(a_i² + a_j²)``, ``(i, j, k)`` cyclic (5.14). Spheroid ``(r_e, 1, 1)``:
  ``M = (0, −κ, κ)``, ``κ = (r_e² − 1)/(r_e² + 1)``, and the vector form
  ``ṗ = Ξp + κ(Γp − (p·Γp)p) = Mp − (p·Mp)p`` with the Jeffery matrix ``M = Ξ + κΓ``.
* Rotation: ``Ż = [ω]× Z = Z [Ψ̇]×``.
* 2D ellipse in the (X2, X3) plane (:func:`fenicsvoid.kinematics.in_plane_gradient`):
  ``Ψ̇3 = Ξ3 + κ Γ12`` (B.15), which is ``φ̇``.
* Closed forms (5.65)–(5.80) for the shear + extension family (5.70).

Choices the spec leaves open (recorded here):

* **What is integrated.** The rotation Z (not the Euler angles, which lock at p ∥ X1), by
  classical RK4 with a fixed step, each step followed by one Newton–Schulz step
  ``Z ← Z(3I − ZᵀZ)/2`` towards the polar factor (re-orthonormalisation to rounding). The
  reference integrator is ``solve_ivp(method="DOP853", rtol=1e-12, atol=1e-12)`` on the same
  nine equations; its output is re-orthonormalised the same way. Summaries (stall time,
  measured period) use DOP853 with event location on the vector ODE for p.
* **Default step**: ``dt = 0.01 / s`` with ``s = max(γ̇_c, ω_c)`` of the L used (planar: the
  in-plane deviator), i.e. 100 steps per unit strain; RK4 then stays below 5e-10 rad over a
  simple-shear period for r_e ≤ 10 (spec J1 asks 1e-8). A given ``dt`` is shortened so that a
  whole number of steps ends exactly at ``t_end``.
* **Deviatoric L.** Kinematics use ``L − (tr L/3) I`` (spec 05 §1; the isotropic part does not
  turn a particle anyway). Planar runs use the in-plane deviator, embedded in 3×3 with a zero
  X1 row and column.
* **Closed form.** Available for a spheroid in any flow whose X1 direction is decoupled
  (``L12 = L13 = L21 = L31 = 0``): the spec's family (diagonal + L32) is the case ``L23 = 0``.
  Writing ``u = 2φ + δ`` the in-plane equation is ``u̇ = a + b cos u`` with ``a = L32 − L23``,
  ``b = κ sqrt((L23 + L32)² + (L22 − L33)²)``, ``δ = atan2(L22 − L33, L23 + L32)``; for the
  family ``a = γ̇``, ``b = κγ̇√(1+D²)``, ``δ = atan D`` (5.72). For a long fibre or a thin disc
  ``|κ| → 1`` and ``a ∓ b``, ``1 − κ²`` cancel (1 − κ from a rounded κ is off by ε r²/2:
  1e-10 at r = 1e3, and the SS period and φ(t) were 7e-12 and 4e-8 rad off); they are formed
  from ``1 − κ = 2/(r² + 1)`` and ``1 + κ = 2r²/(r² + 1)`` instead, which keeps the period to
  rounding and φ(t) to ``ε max(r, 1/r)`` for 1e-3 ≤ r ≤ 1e3. Tumbling (``b² < a²``,
  ``k² > 0``) uses the tangent solution (5.73)/(5.75) in an unwrapped form, stalling (``b² > a²``)
  the hyperbolic-tangent solution centred between the two fixed points of the basin of the start,
  and ``b² = a²`` the algebraic limit. θ follows from (5.76) written as
  ``ln(tan θ / tan θ0) = ½ ln(u̇0/u̇) − (κ/2) E1 t`` with ``E1 = 2L11 − L22 − L33``; ψ from
  (5.78), ``ψ̇ = (Ξ_vec,1 − φ̇) cos θ``, by composite 16-point Gauss–Legendre quadrature on
  sub-intervals of at most ``0.05/s`` (exact to rounding). Triaxial particles have no closed form.
* **Angles returned** are continuous in time (φ and ψ unwrapped), on the θ branch of the start
  (``(φ, θ, ψ) ~ (φ + π, −θ, ψ + π)``; θ0 ∈ [−π, 0) stays negative) and start at ``angles0``.
  At gimbal lock (``|sin θ| < 1e-12``) the Euler rates use the convention of
  :func:`fenicsvoid.kinematics.euler_angles`: ``φ̇ = 0``, ``ψ̇ = Ψ̇1``,
  ``θ̇ = sin ψ Ψ̇2 + cos ψ Ψ̇3``; :func:`euler_rates` itself refuses gimbal lock.
* **Regime** (spec 05 §2.3): the fixed points of p are the real unit eigenvectors of
  ``M = Ξ + κΓ``. If the eigenvalue with the largest real part is real, the particle stalls there
  (``"stall"``); if it belongs to a complex pair ``μ ± iν`` (ties with the real one count as
  tumbling, as in simple shear) it tumbles (``"tumbling"``) with limit-cycle period ``2π/ν``.
  ``L_dev = 0`` is ``"rest"``. Eigenvalues count as complex when ``|Im λ| > 1e-10 s``.
* **Periods.** The full period is the time for φ to advance 2π (p returns; (5.80)); the half
  period ``τ^0.5`` (Tables 5.5, 5.7, 5.8) is the time for φ to advance π, which is exactly half
  the full period for the closed-form family. Outside it, the period is measured on the ODE as
  the time between the first and third crossings of the plane that contains the rotation axis
  (the real eigenvector of M) and is normal to the start's component across that axis; the
  half period is then reported as half of it. A start on that axis (it only spins) gets the
  limit-cycle period ``2π/ν``.
* **Starts on a fixed point.** A start within rounding of a fixed point of φ (``|u̇0| ≤ 1e-13 s``,
  e.g. UA from φ0 = 0, which is exact but for the rounding of δ) is treated as at rest there.
* **Stall.** Stall angle: for the closed-form family the first root of
  ``cos(2φ_s + δ) = −a/b`` ahead of φ0 in the direction of motion (the robust form of (5.82));
  otherwise the φ of the stable eigenvector, signed as the limit of the trajectory, on the θ
  branch of the start and within π of φ0. Stall time: the first time ``|φ̇| < stall_tolerance``
  (default 1e-4 1/s, spec §2.3), located by a DOP853 event; 0 if the start is already that slow;
  ``None`` if not reached before the search horizon. Onset angle: the stall angle at ``k = 0``,
  ``π − atan r_e`` for D < 0 and ``atan r_e`` for D > 0 (prolate; (5.83) corrected, spec §2.3).
  A stall on X1 (alignment with the vorticity axis, e.g. E1 > 0 in the family, where φ keeps
  turning while θ → 0) has no stall angle; a plane of neutral fixed points (BA) has no single
  ``stable_direction``.
* **Triaxial ellipsoids** are integrated (RK4 or DOP853) but get no summary (regime, periods and
  stall are spheroid results): those fields are ``None``.
"""

import dataclasses
import math
from typing import NamedTuple

import numpy as np
from scipy.integrate import solve_ivp

from fenicsvoid import kinematics

__all__ = [
    "DEFAULT_STALL_TOLERANCE",
    "METHODS",
    "FlowRegime",
    "Orbit",
    "ShearExtension",
    "angular_velocity",
    "classify",
    "closed_form_angles",
    "critical_D",
    "critical_shear_to_extension",
    "direction_rate",
    "euler_rates",
    "half_period",
    "integrate_direction",
    "integrate_rotation",
    "jeffery_matrix",
    "measured_period",
    "onset_angle",
    "orbit",
    "orbit_constant",
    "planar_angular_velocity",
    "planar_rotation",
    "shape_coefficients",
    "shape_factor",
    "shear_extension_parameters",
    "spheroid_semi_axes",
    "stall_angle",
    "stall_orientation_newton",
    "stall_time",
    "stalls",
    "tumbling_period",
]

METHODS = ("auto", "closed", "rk4", "ivp")
"""Orientation integrators of :func:`orbit`: auto = closed form where it exists, else RK4."""

DEFAULT_STALL_TOLERANCE = 1e-4
"""Stall criterion ``|φ̇| < 1e-4`` 1/s (spec 05 §2.3: gives 4.012 s SUA, 10.129 s PST)."""

_IVP_RTOL = 1e-12
_IVP_ATOL = 1e-12
_STRAIN_PER_STEP = 0.01  # default RK4 step in units of 1/s (rate scale)
_FIXED_POINT_STRAIN = 10.0  # automatic run length (units of 1/rate) for a start on a fixed line
_GIMBAL = 1e-12  # |sin θ| below which Euler rates use the gimbal-lock convention
_COMPLEX = 1e-10  # |Im λ| / s above which an eigenvalue pair counts as complex
_DECOUPLED = 1e-12  # relative size of L12, L13, L21, L31 that still counts as zero
_GL_NODES, _GL_WEIGHTS = np.polynomial.legendre.leggauss(16)
_QUAD_STRAIN = 0.05  # Gauss–Legendre sub-interval length for ψ, in units of 1/s


# --------------------------------------------------------------------------------------------
# Shape
# --------------------------------------------------------------------------------------------


def shape_factor(aspect_ratio):
    """Jeffery's shape factor ``κ = (r² − 1)/(r² + 1)`` (L2189, spec 05 §1).

    Args:
        aspect_ratio: ``r = a/b`` (dimensionless), shape (...), > 0. ``r < 1`` is an oblate
            spheroid (disc, κ < 0); ``r = 1`` a sphere (κ = 0).

    Returns:
        κ, shape (...), in (−1, 1).

    Raises:
        ValueError: if any ratio is not a positive finite number.
    """
    r = np.asarray(aspect_ratio, dtype=float)
    if not np.all(np.isfinite(r)) or np.any(r <= 0.0):
        raise ValueError(f"aspect_ratio: expected a positive finite ratio a/b, found {r.tolist()}")
    return (r * r - 1.0) / (r * r + 1.0)


def spheroid_semi_axes(aspect_ratio):
    """Semi-axes ``(r, 1, 1)`` of a spheroid with its symmetry axis along local x1, shape (..., 3).

    Only ratios matter for the kinematics; the semi-minor axis is the unit.
    """
    r = np.asarray(aspect_ratio, dtype=float)
    shape_factor(r)  # validates
    return np.stack([r, np.ones_like(r), np.ones_like(r)], axis=-1)


def _semi_axes(semi_axes):
    a = np.asarray(semi_axes, dtype=float)
    if a.shape[-1:] != (3,) or not np.all(np.isfinite(a)) or np.any(a <= 0.0):
        found = np.asarray(semi_axes).tolist()
        raise ValueError(f"semi_axes: expected positive finite (a1, a2, a3), found {found}")
    return a


def shape_coefficients(semi_axes):
    """Coefficients ``M_k = (a_i² − a_j²)/(a_i² + a_j²)``, ``(i, j, k)`` cyclic (5.14).

    ``M1 = (a2² − a3²)/(a2² + a3²)``, ``M2 = (a3² − a1²)/(a3² + a1²)``,
    ``M3 = (a1² − a2²)/(a1² + a2²)``; a spheroid ``(r, 1, 1)`` gives ``(0, −κ, κ)``. (The text's
    "i ≠ j ≠ k" does not fix the sign; the cyclic order does, spec 05 §2.1.)

    Args:
        semi_axes: ``(a1, a2, a3)`` along local x1, x2, x3, shape (..., 3), any length unit.

    Returns:
        M, shape (..., 3), dimensionless.

    Raises:
        ValueError: if a semi-axis is not positive and finite.
    """
    a2 = _semi_axes(semi_axes) ** 2
    i, j = [1, 2, 0], [2, 0, 1]
    return (a2[..., i] - a2[..., j]) / (a2[..., i] + a2[..., j])


# --------------------------------------------------------------------------------------------
# Rates
# --------------------------------------------------------------------------------------------


def _gradient(L, name="L"):
    L = np.asarray(L, dtype=float)
    if L.shape[-2:] != (3, 3) or not np.all(np.isfinite(L)):
        raise ValueError(f"{name}: expected a finite (..., 3, 3) velocity gradient, found shape "
                         f"{L.shape}")
    return L


def angular_velocity(L, Z, semi_axes):
    """Local angular velocity ``Ψ̇_k = Ξ_k^loc + M_k D_k`` of a torque-free ellipsoid (5.13)–(5.14).

    ``Ξ^loc`` is the half-vorticity vector of ``L_loc = Zᵀ L Z`` (5.9) and
    ``(D1, D2, D3) = (Γ23, Γ31, Γ12)`` its rate of strain. The global angular velocity is
    ``ω = Z Ψ̇``.

    Args:
        L: velocity gradient, shape (..., 3, 3), 1/s (its isotropic part has no effect).
        Z: rotation local → global, shape (..., 3, 3).
        semi_axes: ``(a1, a2, a3)``, shape (..., 3).

    Returns:
        Ψ̇, shape (..., 3), rad/s, in local components.
    """
    Z = np.asarray(Z, dtype=float)
    return _angular_velocity(_gradient(L), Z, shape_coefficients(semi_axes))


def _angular_velocity(L, Z, coefficients):
    """(5.13) with precomputed ``M_k``."""
    L_loc = kinematics.local_gradient(L, Z)
    G = kinematics.rate_of_strain(L_loc)
    strain = np.stack([G[..., 1, 2], G[..., 2, 0], G[..., 0, 1]], axis=-1)
    return kinematics.half_vorticity_vector(L_loc) + coefficients * strain


def jeffery_matrix(L, aspect_ratio):
    """Jeffery matrix ``M = Ξ + κΓ`` of the deviatoric L, with ``ṗ = Mp − (p·Mp)p`` (spec 05 §2.3).

    Args:
        L: velocity gradient, shape (..., d, d) with d = 2 or 3, 1/s.
        aspect_ratio: r_e, shape broadcastable to (...).

    Returns:
        M, shape (..., d, d), 1/s.
    """
    L = kinematics.deviatoric(L)
    kappa = np.asarray(shape_factor(aspect_ratio))[..., None, None]
    return kinematics.vorticity(L) + kappa * kinematics.rate_of_strain(L)


def direction_rate(p, L, aspect_ratio):
    """Jeffery's equation for a spheroid's axis, ``ṗ = Ξp + κ(Γp − (p·Γp)p)`` (spec 05 §2.1).

    Equivalent to (5.13) with ``M = (0, −κ, κ)``; (B.17) prints ``−Ξ_ij ρ_j`` for the transposed L.

    Args:
        p: unit axis, shape (..., 3).
        L: velocity gradient, shape (..., 3, 3), 1/s.
        aspect_ratio: r_e, shape broadcastable to (...).

    Returns:
        ṗ, shape (..., 3), 1/s.
    """
    p = np.asarray(p, dtype=float)
    Mp = np.einsum("...ij,...j->...i", jeffery_matrix(_gradient(L), aspect_ratio), p)
    return Mp - np.einsum("...i,...i->...", p, Mp)[..., None] * p


def euler_rates(angles, angular_velocity):
    """Euler-angle rates ``Θ̇ = Z_Θ⁻¹ Ψ̇`` (5.15)–(5.16).

    Args:
        angles: (φ, θ, ψ), shape (..., 3), rad.
        angular_velocity: local Ψ̇, shape (..., 3), rad/s.

    Returns:
        (φ̇, θ̇, ψ̇), shape (..., 3), rad/s.

    Raises:
        ValueError: at gimbal lock, ``|sin θ| < 1e-12`` (det Z_Θ = −sin θ), where φ̇ and ψ̇ are
            not separately defined.
    """
    angles = np.asarray(angles, dtype=float)
    if np.any(np.abs(np.sin(angles[..., 1])) < _GIMBAL):
        raise ValueError("angles: gimbal lock (sin θ = 0, p ∥ X1): φ̇ and ψ̇ are not defined")
    return _euler_rates(angles, angular_velocity)


def _euler_rates(angles, rates):
    """Euler rates with the gimbal-lock convention φ̇ = 0 (see the module notes)."""
    angles = np.asarray(angles, dtype=float)
    rates = np.asarray(rates, dtype=float)
    theta, psi = angles[..., 1], angles[..., 2]
    locked = np.abs(np.sin(theta)) < _GIMBAL
    Zt = kinematics.euler_rate_matrix(np.where(locked, 0.5 * np.pi, theta), psi)
    out = np.linalg.solve(Zt, rates[..., None])[..., 0]
    if np.any(locked):
        sp, cp = np.sin(psi), np.cos(psi)
        held = np.stack(
            [np.zeros_like(sp), sp * rates[..., 1] + cp * rates[..., 2], rates[..., 0]], axis=-1
        )
        out = np.where(locked[..., None], held, out)
    return out


def planar_rotation(phi):
    """2D rotation ``[[cos φ, −sin φ], [sin φ, cos φ]]`` of an ellipse at angle φ, (..., 2, 2).

    Columns: the axis and the in-plane normal, in (y1, y2) = (X2, X3) coordinates of
    :func:`fenicsvoid.kinematics.in_plane_gradient`; the 2D local gradient is
    ``kinematics.local_gradient(L2, planar_rotation(phi))``.
    """
    phi = np.asarray(phi, dtype=float)
    c, s = np.cos(phi), np.sin(phi)
    return np.stack([np.stack([c, -s], axis=-1), np.stack([s, c], axis=-1)], axis=-2)


def planar_angular_velocity(L2, phi, aspect_ratio):
    """Angular velocity of a torque-free ellipse, ``Ψ̇3 = Ξ3 + κ Γ12`` (B.15), = φ̇.

    ``Γ12`` is the local (particle-frame) rate of strain, ``Ξ3 = ½(L2_21 − L2_12)``; (B.10)'s
    ``Γ = L + Lᵀ``, ``Ξ = [L + Lᵀ]`` are misprints for ``½(L ± Lᵀ)`` (spec 05 §2.3).

    Args:
        L2: in-plane gradient in (y1, y2) = (X2, X3), shape (..., 2, 2), 1/s, e.g.
            ``kinematics.in_plane_gradient(L)``; its trace is removed.
        phi: ellipse angle from y1 towards y2, shape (...), rad.
        aspect_ratio: a/b, shape broadcastable to (...).

    Returns:
        φ̇, shape (...), rad/s.
    """
    L2 = np.asarray(L2, dtype=float)
    if L2.shape[-2:] != (2, 2) or not np.all(np.isfinite(L2)):
        raise ValueError(f"L2: expected a finite (..., 2, 2) in-plane gradient, found {L2.shape}")
    L2 = kinematics.deviatoric(L2)
    G_loc = kinematics.rate_of_strain(kinematics.local_gradient(L2, planar_rotation(phi)))
    return 0.5 * (L2[..., 1, 0] - L2[..., 0, 1]) + shape_factor(aspect_ratio) * G_loc[..., 0, 1]


def orbit_constant(p, aspect_ratio):
    """Jeffery's orbit constant in simple shear, ``ς² = (p2² + p3²/r_e²)/p1²`` (spec 05 §2.2).

    Our axes (vorticity X1); (5.67) (Yamane) is written for another axis order. In-plane
    (p1 = 0) gives ς = ∞.

    Args:
        p: axis, shape (..., 3).
        aspect_ratio: r_e, broadcastable.

    Returns:
        ς ≥ 0, shape (...).
    """
    p = np.asarray(p, dtype=float)
    r = np.asarray(aspect_ratio, dtype=float)
    shape_factor(r)
    num = np.sqrt(p[..., 1] ** 2 + p[..., 2] ** 2 / r**2)
    with np.errstate(divide="ignore"):
        return np.where(p[..., 0] == 0.0, np.inf, num / np.abs(p[..., 0]))


# --------------------------------------------------------------------------------------------
# The shear + extension family and its closed forms
# --------------------------------------------------------------------------------------------


class ShearExtension(NamedTuple):
    """Parameters of a flow of the family (5.70), ``L = diag(ε̇1, ε̇2, ε̇3) + γ̇ e3⊗e2``."""

    shear_rate: float
    """γ̇ = L32 (1/s), non-zero (may be negative)."""
    D: float
    """D = (ε̇2 − ε̇3)/γ̇ (dimensionless)."""
    E1: float
    """E1 = 2ε̇1 − ε̇2 − ε̇3 (1/s)."""


def shear_extension_parameters(L, *, rtol=1e-12):
    """Recognise the shear + extension family (5.70) and return ``(γ̇, D, E1)``.

    The deviatoric part of L must be diagonal plus ``L32 = γ̇ ≠ 0`` (entries other than those
    below ``rtol·max|L|``). Pure extensions (γ̇ = 0) are not in the family, since D is undefined;
    :func:`closed_form_angles` still covers them.

    Args:
        L: velocity gradient, shape (3, 3), 1/s.
        rtol: relative size of an entry that counts as zero.

    Returns:
        :class:`ShearExtension` ``(shear_rate, D, E1)``, or None if L is not in the family.
    """
    L = kinematics.deviatoric(_gradient(L))
    if L.shape != (3, 3):
        raise ValueError(f"L: expected one (3, 3) gradient, found shape {L.shape}")
    scale = np.max(np.abs(L))
    if scale == 0.0:
        return None
    rest = L - np.diag(np.diag(L))
    gamma = rest[2, 1]
    rest[2, 1] = 0.0
    if np.max(np.abs(rest)) > rtol * scale or abs(gamma) <= rtol * scale:
        return None
    return ShearExtension(
        float(gamma), float((L[1, 1] - L[2, 2]) / gamma), float(2 * L[0, 0] - L[1, 1] - L[2, 2])
    )


def _one_minus_plus_kappa(aspect_ratio):
    """``(1 − κ, 1 + κ) = (2/(r² + 1), 2r²/(r² + 1))`` without the cancellation of ``1 ∓ κ``.

    ``1 − κ`` from a rounded κ has an absolute error of ε, i.e. a relative error ε r²/2 (1e-10
    at r = 1e3); written in r it keeps full precision over the whole range of r.
    """
    r = np.asarray(aspect_ratio, dtype=float)
    shape_factor(r)  # validates
    s = r + 1.0 / r
    return (2.0 / r) / s, (2.0 * r) / s


def _kk(aspect_ratio, D):
    """``|κ| k = sqrt(1 − κ²(1 + D²))`` squared, i.e. ``κ² k²`` (5.74); negative ⇔ stall.

    Evaluated as ``(1 − κ)(1 + κ) − κ² D²`` (:func:`_one_minus_plus_kappa`).
    """
    kappa = shape_factor(aspect_ratio)
    m, p = _one_minus_plus_kappa(aspect_ratio)
    return m * p - kappa**2 * np.asarray(D, dtype=float) ** 2


def stalls(aspect_ratio, D):
    """Stall criterion (5.81) with ``|D|``: ``k² ≤ 0`` ⇔ ``|D| ≥ sqrt(1 − κ²)/|κ|``.

    Args:
        aspect_ratio: r_e, shape (...).
        D: ``(ε̇2 − ε̇3)/γ̇``, shape (...).

    Returns:
        bool array, shape (...): True if the particle stalls, False if it tumbles.
    """
    return _kk(aspect_ratio, D) <= 0.0


def critical_D(aspect_ratio):
    """Stall threshold ``|D|_c = sqrt(1 − κ²)/|κ| = 2r/|r² − 1|`` (5.81); ∞ for a sphere."""
    kappa = np.abs(shape_factor(aspect_ratio))
    m, p = _one_minus_plus_kappa(aspect_ratio)
    with np.errstate(divide="ignore"):
        return np.sqrt(m * p) / kappa


def critical_shear_to_extension(flow_type, aspect_ratio):
    """Ratio γ̇/ε̇ below which a flow of spec 05 §1 stalls the particle (5.81).

    With ``D = −c ε̇/γ̇`` (``c = ε̇3 − ε̇2`` per unit ε̇) it tumbles iff
    ``γ̇/ε̇ > |c| |κ|/sqrt(1 − κ²)``: SUA ``3κ/√(1−κ²)`` = 8.75 and PST ``κ/√(1−κ²)`` = 2.9167 at
    r_e = 6 (L2830); 0 for SS, SBA and STA (D = 0: they never stall).

    Args:
        flow_type: a sheared type of :data:`fenicsvoid.kinematics.FLOW_TYPES`.
        aspect_ratio: r_e, > 0, ≠ 1 unless the flow has D = 0.

    Returns:
        The critical γ̇/ε̇ (dimensionless); float.

    Raises:
        ValueError: for a flow without shear (UA, BA, TA) or an unknown type.
    """
    L = kinematics.deviatoric(kinematics.velocity_gradient(flow_type, 1.0, 1.0))
    if L[2, 1] == 0.0:
        raise ValueError(f"flow_type: expected a sheared flow type, found {flow_type!r}")
    c = abs(L[2, 2] - L[1, 1])
    if c == 0.0:
        return 0.0
    return float(c / critical_D(aspect_ratio))


def tumbling_period(aspect_ratio, shear_rate=1.0, D=0.0):
    """Full tumbling period ``τ1 = 4π/(kκ|γ̇|)`` (5.80); simple shear ``(2π/γ̇)(r + 1/r)`` (5.68).

    The time for φ to advance 2π (p returns). ``kκ = sqrt(1 − κ²(1 + D²))``, so the sphere
    (κ = 0) gives 4π/γ̇.

    Args:
        aspect_ratio: r_e, shape (...).
        shear_rate: γ̇ (1/s), non-zero.
        D: ``(ε̇2 − ε̇3)/γ̇``, shape (...).

    Returns:
        τ1 (s), shape (...).

    Raises:
        ValueError: if the particle stalls (k² ≤ 0) or γ̇ = 0.
    """
    kk = _kk(aspect_ratio, D)
    if np.any(kk <= 0.0):
        raise ValueError(f"D: the particle stalls (k² ≤ 0, |D| ≥ √(1−κ²)/|κ|), found D = {D!r}")
    gamma = np.abs(np.asarray(shear_rate, dtype=float))
    if np.any(gamma == 0.0) or not np.all(np.isfinite(gamma)):
        raise ValueError(f"shear_rate: expected a non-zero finite rate, found {shear_rate!r}")
    return 4.0 * np.pi / (np.sqrt(kk) * gamma)


def half_period(aspect_ratio, shear_rate=1.0, D=0.0):
    """Half period ``τ^0.5 = 2π/(kκ|γ̇|)``: the time for φ to advance π (Tables 5.5, 5.7, 5.8).

    Same arguments and errors as :func:`tumbling_period`; r_e = 6, D = 0: 19.3732 s.
    """
    return 0.5 * tumbling_period(aspect_ratio, shear_rate, D)


class _InPlane(NamedTuple):
    """In-plane equation ``u̇ = a + b cos u``, ``u = 2φ + δ`` of an X1-decoupled spheroid flow."""

    a: float  # 2 Ξ_vec,1 = L32 − L23 (1/s)
    b: float  # κ R (1/s)
    R: float  # sqrt((L23 + L32)² + (L22 − L33)²) (1/s)
    delta: float  # atan2(L22 − L33, L23 + L32) (rad)
    E1: float  # 2 L11 − L22 − L33 (1/s)
    kappa: float
    P: float  # a + b, without cancellation (1/s)
    Q: float  # a − b, without cancellation (1/s); a² − b² = P Q


def _is_decoupled(L):
    scale = np.max(np.abs(L))
    off = np.abs(np.array([L[0, 1], L[0, 2], L[1, 0], L[2, 0]]))
    return scale == 0.0 or np.max(off) <= _DECOUPLED * scale


def _in_plane(L, aspect_ratio):
    """Coefficients of the in-plane equation for a 3×3 X1-decoupled L (deviatoric or not).

    ``a ± b = a ± κR`` cancel when ``|a| ≈ |κ|R`` with |κ| → 1 (simple shear of a long fibre or
    a thin disc: ``a − κR = (1 − κ)γ̇``); they are formed as ``(a ∓ R) ± (1 ∓ κ)R`` (κ ≥ 0) or
    ``(a ± R) ∓ (1 ± κ)R`` (κ < 0) with the accurate ``1 ∓ κ`` of :func:`_one_minus_plus_kappa`.
    """
    kappa = float(shape_factor(aspect_ratio))
    m, p = (float(x) for x in _one_minus_plus_kappa(aspect_ratio))
    shear, stretch = L[1, 2] + L[2, 1], L[1, 1] - L[2, 2]
    R = math.hypot(shear, stretch)
    a = float(L[2, 1] - L[1, 2])
    if kappa >= 0.0:  # κR = R − (1 − κ)R
        P, Q = (a + R) - m * R, (a - R) + m * R
    else:  # κR = −R + (1 + κ)R
        P, Q = (a - R) + p * R, (a + R) - p * R
    return _InPlane(
        a=a,
        b=float(kappa * R),
        R=float(R),
        delta=float(math.atan2(stretch, shear)),
        E1=float(2 * L[0, 0] - L[1, 1] - L[2, 2]),
        kappa=kappa,
        P=float(P),
        Q=float(Q),
    )


def _unwrapped_atan(chi, beta):
    """Continuous ``atan(β tan χ)`` (β > 0): ``χ + atan2((β−1) sin χ cos χ, cos²χ + β sin²χ)``."""
    s, c = np.sin(chi), np.cos(chi)
    return chi + np.arctan2((beta - 1.0) * s * c, c * c + beta * s * s)


def _log_sech2(X):
    """``ln sech² X`` without overflow."""
    ax = np.abs(X)
    return -2.0 * (ax + np.log1p(np.exp(-2.0 * ax)) - math.log(2.0))


def _at_fixed_point(a, b, u0):
    """Whether u0 is a fixed point of ``u̇ = a + b cos u``, up to rounding (``|u̇0| ≤ 1e-13 s``).

    Starts such as φ0 = 0 in UA sit exactly on a fixed point, but ``δ = atan2(·)`` carries a
    rounding error that an unstable fixed point would amplify; they are treated as at rest.
    """
    scale = max(abs(a), abs(b))
    return scale == 0.0 or abs(a + b * math.cos(u0)) <= 1e-13 * scale


def _phase(a, b, u0, t, pq=None):
    """Solve ``u̇ = a + b cos u``, ``u(0) = u0`` in closed form.

    ``pq``: ``(a + b, a − b)`` evaluated without cancellation (:func:`_in_plane`), else formed
    here.

    Returns:
        ``(u, rate_sign, log_rate, at_rest)``: u(t), the sign of u̇ (constant along the
        trajectory), ``ln|u̇|(t)`` (−inf where u̇ = 0) and whether u0 is a fixed point.
    """
    t = np.asarray(t, dtype=float)
    P, Q = (a + b, a - b) if pq is None else pq
    disc = P * Q
    if _at_fixed_point(a, b, u0):
        return np.full_like(t, u0), 0.0, np.full_like(t, -np.inf), True
    if b == 0.0:  # a sphere, or no in-plane strain: uniform rotation (a ≠ 0 here)
        return u0 + a * t, math.copysign(1.0, a), np.full_like(t, math.log(abs(a))), False
    if disc > 0.0:
        # tumbling, (5.73): tan(u/2) = β tan χ, χ̇ = sign(a) sqrt(a² − b²)/2
        beta = math.sqrt(P / Q)
        chi = _unwrapped_atan(0.5 * u0, 1.0 / beta) + 0.5 * math.copysign(math.sqrt(disc), a) * t
        u = 2.0 * _unwrapped_atan(chi, beta)
        log_rate = math.log(abs(P)) - np.log(np.cos(chi) ** 2 + beta**2 * np.sin(chi) ** 2)
        return u, math.copysign(1.0, a), log_rate, False
    # b² ≥ a²: fixed points where cos u = −a/b; centre c of the basin (0 or π mod 2π) of u0
    sigma = math.acos(max(-1.0, min(1.0, -a / b)))
    v = math.remainder(u0, 2.0 * math.pi)
    if abs(v) < sigma:
        c = u0 - v
    else:
        c = u0 - v + math.copysign(math.pi, v)
    P, Q = a + b * math.cos(c), a - b * math.cos(c)
    w0 = math.tan(0.5 * (u0 - c))
    if disc < 0.0 and abs(w0) >= math.sqrt(-P / Q):  # on a root up to rounding of tan
        return np.full_like(t, u0), 0.0, np.full_like(t, -np.inf), True
    if disc == 0.0:  # marginal: algebraic approach to the double root
        w = w0 + 0.5 * P * t
        log_rate = math.log(abs(P)) - np.log1p(w * w)
        return c + 2.0 * np.arctan(w), math.copysign(1.0, P), log_rate, False
    ws = math.sqrt(-P / Q)
    X = math.atanh(w0 / ws) - 0.5 * Q * ws * t
    w = ws * np.tanh(X)
    log_rate = math.log(abs(P)) + _log_sech2(X) - np.log1p(w * w)
    return c + 2.0 * np.arctan(w), math.copysign(1.0, P), log_rate, False


def _first_root(a, b, u0):
    """First fixed point of ``u̇ = a + b cos u`` reached from u0 (b² ≥ a²)."""
    if _at_fixed_point(a, b, u0):
        return u0
    sigma = math.acos(max(-1.0, min(1.0, -a / b)))
    rate0 = a + b * math.cos(u0)
    n = math.floor(u0 / (2.0 * math.pi))
    roots = np.array([s * sigma + 2.0 * math.pi * m for m in (n - 1, n, n + 1, n + 2)
                      for s in (-1.0, 1.0)])
    if rate0 > 0.0:
        return float(roots[roots >= u0].min())
    return float(roots[roots <= u0].max())


def _closed_form(params, angles0, t):
    """Closed-form angles and rates of an X1-decoupled spheroid flow (see module notes)."""
    phi0, theta0, psi0 = (float(x) for x in angles0)
    a, b, R, delta, E1, kappa = params[:6]
    pq = (params.P, params.Q)
    t = np.asarray(t, dtype=float)

    u0 = 2.0 * phi0 + delta
    log_rate0 = float(_phase(a, b, u0, np.zeros(1), pq)[2][0])
    s0, c0 = math.sin(theta0), math.cos(theta0)

    def evaluate(tt):
        u, sign, log_rate, at_rest = _phase(a, b, u0, tt, pq)
        phi = 0.5 * (u - delta)
        phidot = 0.5 * sign * np.exp(log_rate)
        # ln(tan θ / tan θ0) from (5.76); at a fixed point of φ its rate is constant
        if at_rest:
            Y = 0.5 * kappa * (R * math.sin(u0) - E1) * tt
        else:
            Y = 0.5 * (log_rate0 - log_rate) - 0.5 * kappa * E1 * tt
        Y = np.clip(Y, -1400.0, 1400.0)  # saturates long past θ → 0 or π/2, avoids inf·0
        theta = np.arctan2(s0 * np.exp(0.5 * Y), c0 * np.exp(-0.5 * Y))
        thetadot = 0.5 * np.sin(2.0 * theta) * 0.5 * kappa * (R * np.sin(u) - E1)
        psidot = (0.5 * a - phidot) * np.cos(theta)
        return phi, theta, phidot, thetadot, psidot

    phi, theta, phidot, thetadot, psidot = evaluate(t)
    psi = psi0 + _cumulative_quadrature(lambda tt: evaluate(tt)[4], t, _rate_of(params))
    return np.stack([phi, theta, psi], axis=-1), np.stack([phidot, thetadot, psidot], axis=-1)


def _rate_of(params):
    return max(abs(params.a), abs(params.b), abs(params.kappa * params.E1), 1e-300)


def _cumulative_quadrature(f, t, rate):
    """``∫_0^t f`` at the sorted times t (shape (M,)) by composite Gauss–Legendre quadrature."""
    edges = np.concatenate([[0.0], t])
    if np.any(np.diff(edges) < 0.0):
        raise ValueError("t: expected non-negative increasing times")
    h = _QUAD_STRAIN / rate
    counts = np.maximum(np.ceil(np.diff(edges) / h).astype(int), 1)
    starts = np.repeat(edges[:-1], counts)
    index = np.repeat(np.arange(len(t)), counts)
    offsets = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
    width = np.repeat(np.diff(edges) / counts, counts)
    lo = starts + offsets * width
    nodes = lo[:, None] + 0.5 * width[:, None] * (1.0 + _GL_NODES[None, :])
    values = f(nodes.ravel()).reshape(nodes.shape)
    pieces = 0.5 * width * (values @ _GL_WEIGHTS)
    return np.cumsum(np.bincount(index, weights=pieces, minlength=len(t)))


def closed_form_angles(t, L, aspect_ratio, angles0=(0.0, -0.5 * np.pi, 0.0)):
    """Closed-form Euler angles and rates of a spheroid (5.65)–(5.78).

    Valid for any flow whose X1 direction is decoupled (L12 = L13 = L21 = L31 = 0), which
    contains the spec's shear + extension family (5.70) and simple shear (5.65)–(5.66):
    ``φ̇ = (γ̇/2)[1 + κ(cos 2φ − D sin 2φ)]``,
    ``θ̇ = (κ/4)[γ̇ sin 2φ + γ̇D cos 2φ − E1] sin 2θ``, ``ψ̇ = (γ̇/2 − φ̇) cos θ`` (5.71); φ by
    (5.73) (tumbling) or its hyperbolic counterpart (stall), θ by (5.76), ψ by quadrature of
    (5.78). See the module notes for the unwrapped forms.

    Args:
        t: times, shape (M,), s, ≥ 0 and increasing.
        L: velocity gradient, shape (3, 3), 1/s.
        aspect_ratio: r_e > 0.
        angles0: (φ0, θ0, ψ0), rad.

    Returns:
        ``(angles, rates)``, each shape (M, 3): (φ, θ, ψ) in rad (φ and ψ continuous, θ on the
        branch of θ0) and their rates in rad/s.

    Raises:
        ValueError: if X1 is not decoupled in L, or for bad arguments.
    """
    L = kinematics.deviatoric(_gradient(L))
    if L.shape != (3, 3):
        raise ValueError(f"L: expected one (3, 3) gradient, found shape {L.shape}")
    if not _is_decoupled(L):
        raise ValueError("L: the closed form needs L12 = L13 = L21 = L31 = 0 (X1 decoupled)")
    t = np.atleast_1d(np.asarray(t, dtype=float))
    return _closed_form(_in_plane(L, aspect_ratio), _angles(angles0), t)


def stall_angle(aspect_ratio, D, phi0=0.0, *, shear_rate=1.0):
    """Stall angle from ``cos(2φ_s + atan D) = −1/(κ sqrt(1 + D²))`` (robust form of (5.82)).

    The first root ahead of φ0 in the direction of motion (the stable one). γ̇/ε̇ = 1, r_e = 6:
    SUA (D = −3) 1.5804, PST (D = −1) 1.6003 (spec 05 §2.3).

    Args:
        aspect_ratio: r_e.
        D: ``(ε̇2 − ε̇3)/γ̇``.
        phi0: start angle φ0 (rad).
        shear_rate: γ̇ (1/s), non-zero; its sign sets the direction of motion.

    Returns:
        φ_s (rad), float, within π of φ0.

    Raises:
        ValueError: if the particle tumbles (k² > 0).
    """
    if not stalls(aspect_ratio, D):
        raise ValueError(f"D: the particle tumbles (k² > 0) at D = {D!r}; no stall angle")
    gamma = float(shear_rate)
    if gamma == 0.0 or not math.isfinite(gamma):
        raise ValueError(f"shear_rate: expected a non-zero finite rate, found {shear_rate!r}")
    L = np.zeros((3, 3))
    L[2, 1], L[1, 1], L[2, 2] = gamma, 0.5 * D * gamma, -0.5 * D * gamma
    pl = _in_plane(L, aspect_ratio)
    u_s = _first_root(pl.a, pl.b, 2.0 * float(phi0) + pl.delta)
    return 0.5 * (u_s - pl.delta)


def onset_angle(aspect_ratio, D_sign=-1.0):
    """Stall angle at the onset ``k = 0`` (5.83, corrected: spec 05 §2.3).

    ``φ_onset = (u* − atan D_c)/2 (mod π)`` with ``D_c = sign·sqrt(1 − κ²)/|κ|`` and ``u* = π``
    (κ > 0) or 0 (κ < 0). Prolate: ``π − atan r_e`` for D < 0 (1.7359 at r_e = 6; the spec's
    flows) and ``atan r_e`` for D > 0 ((5.83) as printed, the mirrored convention).

    Args:
        aspect_ratio: r_e ≠ 1.
        D_sign: the sign of D (only the sign is used).

    Returns:
        φ_onset in [0, π), rad.

    Raises:
        ValueError: for a sphere (it never stalls) or D_sign = 0.
    """
    kappa = float(shape_factor(aspect_ratio))
    if kappa == 0.0:
        raise ValueError("aspect_ratio: a sphere (r = 1) never stalls; no onset angle")
    if not D_sign or not math.isfinite(D_sign):
        raise ValueError(f"D_sign: expected a non-zero sign, found {D_sign!r}")
    Dc = math.copysign(float(critical_D(aspect_ratio)), D_sign)
    u_star = math.pi if kappa > 0.0 else 0.0
    return (0.5 * (u_star - math.atan(Dc))) % math.pi


# --------------------------------------------------------------------------------------------
# Fixed points and regimes (any L)
# --------------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class FlowRegime:
    """Eigen-analysis of the Jeffery matrix ``M = Ξ + κΓ`` (spec 05 §2.3)."""

    kind: str
    """``"tumbling"``, ``"stall"`` or ``"rest"`` (deviatoric L = 0)."""
    eigenvalues: np.ndarray
    """Eigenvalues of M, shape (d,), complex, 1/s, sorted by decreasing real part."""
    fixed_points: np.ndarray
    """Real unit eigenvectors of M (fixed lines ±p), shape (K, 3); sign: largest ``|entry|`` > 0."""
    stable_direction: np.ndarray | None
    """Eigenvector of the largest real eigenvalue, shape (3,), if it stalls there; None if it
    tumbles, rests, or the largest eigenvalue is repeated (a plane of neutral fixed points)."""
    period: float | None
    """Limit-cycle period ``2π/ν`` of a complex pair ``μ ± iν`` (s) if it tumbles."""
    rotation_axis: np.ndarray | None
    """The real eigenvector the tumbling turns about (3,), if it tumbles."""


def _signed_unit(v):
    v = np.real(v)
    v = v / np.linalg.norm(v)
    return v if v[np.argmax(np.abs(v))] > 0 else -v


def classify(L, aspect_ratio, *, planar=False):
    """Tumbling or stall of a spheroid, from the eigenvalues of ``M = Ξ + κΓ`` (spec 05 §2.3).

    Fixed points of ``ṗ = Mp − (p·Mp)p`` are the real unit eigenvectors of M. The stable one
    belongs to the eigenvalue with the largest real part when that eigenvalue is real; if the
    largest real part belongs to a complex pair ``μ ± iν`` (or ties with the real eigenvalue, as
    in simple shear) the particle tumbles with limit-cycle period ``2π/ν``. SUA, γ̇/ε̇ = 1,
    r_e = 6: λ = 1.8826, p = (0, −0.00955, 0.99995).

    Args:
        L: velocity gradient, shape (3, 3), 1/s (deviatoric part used).
        aspect_ratio: r_e > 0.
        planar: use the 2D in-plane deviator (:func:`kinematics.in_plane_gradient`) and a 2×2 M;
            fixed points are embedded as (0, y1, y2).

    Returns:
        :class:`FlowRegime`.
    """
    L = kinematics.deviatoric(_gradient(L))
    if L.shape != (3, 3):
        raise ValueError(f"L: expected one (3, 3) gradient, found shape {L.shape}")
    M = jeffery_matrix(kinematics.in_plane_gradient(L) if planar else L, aspect_ratio)
    d = M.shape[-1]
    scale = max(kinematics.scalar_rate(L), kinematics.vorticity_rate(L))
    lam, vec = np.linalg.eig(M)
    order = np.argsort(-lam.real, kind="stable")
    lam, vec = lam[order], vec[:, order]
    if d == 2:
        vec = np.vstack([np.zeros((1, 2)), vec])
    if scale == 0.0:
        return FlowRegime("rest", lam, np.empty((0, 3)), None, None, None)
    real = np.abs(lam.imag) <= _COMPLEX * scale
    fixed = np.array([_signed_unit(vec[:, i]) for i in range(d) if real[i]]).reshape(-1, 3)
    tie = _COMPLEX * scale
    complex_idx = np.flatnonzero(~real)
    real_idx = np.flatnonzero(real)
    if complex_idx.size and (
        not real_idx.size or lam[complex_idx[0]].real >= lam[real_idx[0]].real - tie
    ):
        nu = abs(lam[complex_idx[0]].imag)
        axis = _signed_unit(vec[:, real_idx[0]]) if real_idx.size else np.array([1.0, 0.0, 0.0])
        return FlowRegime("tumbling", lam, fixed, None, float(2.0 * np.pi / nu), axis)
    top = lam[real_idx[0]].real
    repeated = real_idx.size > 1 and lam[real_idx[1]].real >= top - tie
    stable = None if repeated else _signed_unit(vec[:, real_idx[0]])
    return FlowRegime("stall", lam, fixed, stable, None, None)


def stall_orientation_newton(L, aspect_ratio, angles_guess, *, tol=1e-13, max_iter=50):
    """Fixed point (φ, θ) of Jeffery's equation by Newton's method (cross-check; (5.84), B.4).

    Solves ``R(φ, θ) = (e_θ·Mp, e_φ·Mp) = 0`` (the tangential components of ṗ; ``(θ̇, sin θ φ̇)``)
    with the exact Jacobian, ``e_θ = ∂p/∂θ``, ``e_φ = (0, −sin φ, cos φ)``. B.20's "Σρ_j = 1" is
    the normalisation ``|p| = 1``, built in here.

    Args:
        L: velocity gradient, shape (3, 3), 1/s.
        aspect_ratio: r_e.
        angles_guess: (φ, θ) or (φ, θ, ψ) start, rad.
        tol: convergence on ``|R| ≤ tol·s`` (s = rate scale of L).
        max_iter: iteration limit.

    Returns:
        ``(phi, theta)`` (rad) of a fixed point.

    Raises:
        RuntimeError: if Newton does not converge or its Jacobian is singular.
    """
    L = kinematics.deviatoric(_gradient(L))
    M = jeffery_matrix(L, aspect_ratio)
    scale = max(kinematics.scalar_rate(L), kinematics.vorticity_rate(L), 1e-300)
    phi, theta = (float(x) for x in np.asarray(angles_guess, dtype=float)[:2])
    for it in range(max_iter):
        sp, cp, st, ct = math.sin(phi), math.cos(phi), math.sin(theta), math.cos(theta)
        p = np.array([ct, st * cp, st * sp])
        e_t = np.array([-st, ct * cp, ct * sp])
        e_f = np.array([0.0, -sp, cp])
        e_r = np.array([0.0, cp, sp])
        Mp = M @ p
        res = np.array([e_t @ Mp, e_f @ Mp])
        if np.max(np.abs(res)) <= tol * scale:
            return phi, theta
        J = np.array([
            [ct * (e_f @ Mp) + st * (e_t @ M @ e_f), -(p @ Mp) + e_t @ M @ e_t],
            [-(e_r @ Mp) + st * (e_f @ M @ e_f), e_f @ M @ e_t],
        ])
        try:
            step = np.linalg.solve(J, res)
        except np.linalg.LinAlgError as err:
            raise RuntimeError(f"stall Newton: singular Jacobian at iteration {it}") from err
        phi, theta = phi - step[0], theta - step[1]
    raise RuntimeError(
        f"stall Newton: no convergence in {max_iter} iterations (|R| = {np.max(np.abs(res)):.3e})"
    )


# --------------------------------------------------------------------------------------------
# Integrators
# --------------------------------------------------------------------------------------------


_LEVI_CIVITA = np.zeros((3, 3, 3))
for _i, _j, _k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
    _LEVI_CIVITA[_i, _j, _k], _LEVI_CIVITA[_j, _i, _k] = 1.0, -1.0
_SKEW = -_LEVI_CIVITA.transpose(2, 0, 1).reshape(3, 9)  # w @ _SKEW = [w]× (row-major 3×3)
_CYCLIC_I, _CYCLIC_J = np.array([1, 2, 0]), np.array([2, 0, 1])
_CYCLIC_FLAT = 3 * _CYCLIC_I + _CYCLIC_J  # (D1, D2, D3) = (Γ23, Γ31, Γ12) in a raveled 3×3


_THREE_I = 3.0 * np.eye(3)


def _project(Z):
    """Re-orthonormalise near-rotations: one Newton–Schulz step towards the polar factor.

    ``Z ← Z (3I − ZᵀZ)/2``; for ``ZᵀZ = I + O(ε)`` the result is orthogonal to O(ε²), i.e. to
    rounding after an RK4 step (whose drift is O(h⁵)).
    """
    if Z.ndim == 2:  # np.dot is several times faster than matmul on one 3×3 matrix
        return 0.5 * Z.dot(_THREE_I - Z.T.dot(Z))
    return 0.5 * Z @ (_THREE_I - np.swapaxes(Z, -1, -2) @ Z)


def _rotation_rate(Z, G, xi, coefficients):
    """``Ż = Z [Ψ̇]×`` (= [ω]× Z) with Ψ̇ from (5.13): ``Ξ^loc = Zᵀ ξ``, ``D = (Zᵀ Γ Z)_{ij}``."""
    if Z.ndim == 2 and G.ndim == 2 and coefficients.ndim == 1:
        Zt = Z.T
        strain = Zt.dot(G).dot(Z).take(_CYCLIC_FLAT)
        rate = Zt.dot(xi) + coefficients * strain
        return Z.dot(rate.dot(_SKEW).reshape(3, 3))
    Zt = np.swapaxes(Z, -1, -2)
    strain = (Zt @ G @ Z)[..., _CYCLIC_I, _CYCLIC_J]
    rate = (Zt @ xi[..., None])[..., 0] + coefficients * strain
    return Z @ (rate @ _SKEW).reshape(rate.shape[:-1] + (3, 3))


def _rotation(Z0):
    Z0 = np.asarray(Z0, dtype=float)
    if Z0.shape[-2:] != (3, 3) or not np.all(np.isfinite(Z0)):
        raise ValueError(f"Z0: expected finite (..., 3, 3) rotations, found shape {Z0.shape}")
    eye = np.broadcast_to(np.eye(3), Z0.shape)
    if not np.allclose(np.swapaxes(Z0, -1, -2) @ Z0, eye, atol=1e-10) or np.any(
        np.linalg.det(Z0) <= 0.0
    ):
        raise ValueError("Z0: expected proper rotations (ZᵀZ = I, det Z = +1)")
    return Z0


def integrate_rotation(L, Z0, t_end, n_steps, *, semi_axes, method="rk4"):
    """Integrate ``Ż = [ω]× Z``, ``ω = Z Ψ̇(Z)`` (5.13) on a uniform time grid.

    ``"rk4"``: classical RK4 with step ``t_end/n_steps``, re-orthonormalised after every step
    (Newton–Schulz step towards the polar factor). ``"ivp"``: ``solve_ivp`` DOP853,
    rtol = atol = 1e-12, output re-orthonormalised.
    Broadcasts over the leading axes of L, Z0 and semi_axes (an ensemble is one call).

    Args:
        L: velocity gradient, shape (..., 3, 3), 1/s.
        Z0: initial rotations, shape (..., 3, 3).
        t_end: final time (s), > 0.
        n_steps: number of steps (≥ 1); the output has ``n_steps + 1`` times.
        semi_axes: ``(a1, a2, a3)``, shape (..., 3).
        method: ``"rk4"`` or ``"ivp"``.

    Returns:
        ``(t, Z)``: times (n_steps + 1,) in s and rotations (n_steps + 1, ..., 3, 3).

    Raises:
        ValueError: for bad arguments.
        RuntimeError: if solve_ivp fails.
    """
    L = _gradient(L)
    Z0 = _rotation(Z0)
    semi_axes = _semi_axes(semi_axes)
    t_end, n_steps = _time_grid_args(t_end, n_steps)
    t = np.linspace(0.0, t_end, n_steps + 1)
    shape = np.broadcast_shapes(L.shape, Z0.shape, semi_axes.shape[:-1] + (3, 3))
    Z = np.broadcast_to(Z0, shape).copy()
    coefficients = shape_coefficients(semi_axes)
    G, xi = kinematics.rate_of_strain(L), kinematics.half_vorticity_vector(L)

    def f(Zs):
        return _rotation_rate(Zs, G, xi, coefficients)

    if method == "rk4":
        h = t_end / n_steps
        out = np.empty((n_steps + 1,) + shape)
        out[0] = Z
        for n in range(n_steps):
            k1 = f(Z)
            k2 = f(Z + (0.5 * h) * k1)
            k3 = f(Z + (0.5 * h) * k2)
            k4 = f(Z + h * k3)
            Z = _project(Z + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4))
            out[n + 1] = Z
        return t, out
    if method == "ivp":
        def rhs(_, y):
            return f(y.reshape(shape)).ravel()

        sol = solve_ivp(rhs, (0.0, t_end), Z.ravel(), method="DOP853", t_eval=t,
                        rtol=_IVP_RTOL, atol=_IVP_ATOL)
        if not sol.success:
            raise RuntimeError(f"rotation ODE (DOP853) failed: {sol.message}")
        Zs = sol.y.T.reshape((n_steps + 1,) + shape)
        return t, _project(_project(Zs))
    raise ValueError(f"method: expected 'rk4' or 'ivp', found {method!r}")


def integrate_direction(L, aspect_ratio, p0, t, *, events=None):
    """Reference solution of the vector ODE ``ṗ = Mp − (p·Mp)p`` by DOP853 (rtol = atol = 1e-12).

    Args:
        L: velocity gradient, shape (3, 3), 1/s.
        aspect_ratio: r_e.
        p0: initial unit axis, shape (3,).
        t: output times, shape (M,), increasing from 0, s.
        events: optional solve_ivp event functions ``g(t, p)``.

    Returns:
        The ``solve_ivp`` solution (``sol.y.T`` is p at t, shape (M, 3)).

    Raises:
        RuntimeError: if the integration fails.
    """
    M = jeffery_matrix(_gradient(L), aspect_ratio)
    p0 = np.asarray(p0, dtype=float)
    p0 = p0 / np.linalg.norm(p0)
    t = np.atleast_1d(np.asarray(t, dtype=float))

    def rhs(_, p):
        Mp = M @ p
        return Mp - (p @ Mp) * p

    sol = solve_ivp(rhs, (0.0, float(t[-1])), p0, method="DOP853", t_eval=t, rtol=_IVP_RTOL,
                    atol=_IVP_ATOL, events=events)
    if not sol.success:
        raise RuntimeError(f"Jeffery ODE (DOP853) failed: {sol.message}")
    return sol


def _phi_rate(p, M):
    """φ̇ of p under ``ṗ = Mp − (p·Mp)p`` with ``φ = atan2(p3, p2)``."""
    Mp = M @ p
    pd = Mp - (p @ Mp) * p
    return (p[1] * pd[2] - p[2] * pd[1]) / (p[1] ** 2 + p[2] ** 2)


def _horizon(L, aspect_ratio, tolerance, regime):
    """Default search horizon (s) for stall times and measured periods."""
    scale = max(kinematics.scalar_rate(L), kinematics.vorticity_rate(L))
    base = 200.0 / scale
    if regime.kind == "tumbling":
        return max(base, 4.0 * regime.period)
    gaps = regime.eigenvalues[0].real - regime.eigenvalues[1:].real
    gap = gaps.min() if gaps.size else 0.0
    if gap <= 1e-8 * scale:
        return base
    return base + 20.0 * (math.log(scale / tolerance) + 1.0) / gap


def stall_time(L, aspect_ratio, angles0=(0.0, -0.5 * np.pi, 0.0), *,
               tolerance=DEFAULT_STALL_TOLERANCE, t_max=None, planar=False):
    """First time with ``|φ̇| < tolerance`` (spec 05 §2.3), by DOP853 event location.

    r_e = 6, γ̇/ε̇ = 1, default start: SUA 4.012 s, PST 10.129 s (``|φ̇| < 1e-4`` 1/s).

    Args:
        L: velocity gradient, shape (3, 3), 1/s.
        aspect_ratio: r_e.
        angles0: (φ0, θ0[, ψ0]), rad.
        tolerance: the stall criterion on ``|φ̇|`` (1/s), > 0.
        t_max: search horizon (s); default from the eigenvalue gap of M.
        planar: use the in-plane deviator (2D).

    Returns:
        t_s (s), 0.0 if ``|φ̇(0)|`` is already below the tolerance, or None if not reached by t_max.

    Raises:
        ValueError: for a non-positive tolerance or t_max.
        RuntimeError: if the integration fails.
    """
    if not (tolerance > 0 and math.isfinite(tolerance)):
        raise ValueError(f"tolerance: expected a positive rate (1/s), found {tolerance!r}")
    L = _flow(L, planar)
    regime = classify(L, aspect_ratio)
    if regime.kind == "rest":
        return 0.0
    angles0 = _angles(angles0)
    if t_max is None:
        t_max = _horizon(L, aspect_ratio, tolerance, regime)
    if not (t_max > 0 and math.isfinite(t_max)):
        raise ValueError(f"t_max: expected a positive time (s), found {t_max!r}")
    M = jeffery_matrix(L, aspect_ratio)
    p0 = kinematics.direction(angles0[0], angles0[1])
    if abs(_phi_rate(p0, M)) < tolerance:
        return 0.0

    def slow(_, p):
        return abs(_phi_rate(p, M)) - tolerance

    slow.terminal, slow.direction = True, -1
    sol = integrate_direction(L, aspect_ratio, p0, [float(t_max)], events=[slow])
    hits = sol.t_events[0]
    return float(hits[0]) if hits.size else None


def measured_period(L, aspect_ratio, angles0=(0.0, -0.5 * np.pi, 0.0), *, t_max=None,
                    planar=False):
    """Tumbling period measured on the ODE by event location (any L; spec 05 §2.3).

    The time between the first and third crossings of the plane that contains the rotation axis
    n (the real eigenvector of M) and is normal to ``p0 − (n·p0) n``. For the closed-form family
    this is the time for φ to advance 2π, i.e. (5.80); for other flows it is the first cycle
    from the start (the limit cycle has ``2π/ν``, :attr:`FlowRegime.period`).

    Args:
        L: velocity gradient, shape (3, 3), 1/s.
        aspect_ratio: r_e.
        angles0: (φ0, θ0[, ψ0]), rad.
        t_max: search horizon (s); default 4 limit-cycle periods (at least 200 strain units).
        planar: use the in-plane deviator (2D).

    Returns:
        The period (s), float.

    Raises:
        ValueError: if the particle does not tumble, or p0 lies on the rotation axis.
        RuntimeError: if three crossings are not found before t_max.
    """
    L = _flow(L, planar)
    regime = classify(L, aspect_ratio)
    if regime.kind != "tumbling":
        raise ValueError(f"L: the particle does not tumble ({regime.kind}); no period")
    angles0 = _angles(angles0)
    p0 = kinematics.direction(angles0[0], angles0[1])
    n = regime.rotation_axis
    normal = p0 - (n @ p0) * n
    if np.linalg.norm(normal) < 1e-9:
        raise ValueError("angles0: the start lies on the rotation axis; it spins without tumbling")
    normal /= np.linalg.norm(normal)

    def crossing(_, p):
        return p @ normal

    if t_max is None:
        t_max = _horizon(L, aspect_ratio, DEFAULT_STALL_TOLERANCE, regime)
    sol = integrate_direction(L, aspect_ratio, p0, [float(t_max)], events=[crossing])
    hits = sol.t_events[0]
    if hits.size < 3:
        raise RuntimeError(
            f"measured period: {hits.size} section crossings before t_max = {t_max:.6g} s"
        )
    return float(hits[2] - hits[0])


# --------------------------------------------------------------------------------------------
# The orbit of one particle
# --------------------------------------------------------------------------------------------


def _angles(angles0):
    a = np.asarray(angles0, dtype=float).ravel()
    if a.size == 2:
        a = np.append(a, 0.0)
    if a.size != 3 or not np.all(np.isfinite(a)):
        raise ValueError(f"angles0: expected finite (phi, theta, psi) in rad, found {angles0!r}")
    if not -np.pi <= a[1] <= np.pi:
        raise ValueError(f"angles0: expected theta in [-pi, pi], found {a[1]!r}")
    return a


def _flow(L, planar):
    """Deviatoric 3×3 L, or for planar runs the in-plane deviator embedded in 3×3."""
    L = kinematics.deviatoric(_gradient(L))
    if L.shape != (3, 3):
        raise ValueError(f"L: expected one (3, 3) gradient, found shape {L.shape}")
    if planar:
        out = np.zeros((3, 3))
        out[1:, 1:] = kinematics.in_plane_gradient(L)
        return out
    return L


def _time_grid_args(t_end, n_steps):
    if not (t_end is not None and t_end > 0 and math.isfinite(t_end)):
        raise ValueError(f"t_end: expected a positive finite time (s), found {t_end!r}")
    if isinstance(n_steps, bool) or int(n_steps) != n_steps or n_steps < 1:
        raise ValueError(f"n_steps: expected a positive integer, found {n_steps!r}")
    return float(t_end), int(n_steps)


def _continuous_angles(Z, angles0):
    """Euler angles of Z (M, 3, 3) on the θ branch of the start, φ and ψ unwrapped."""
    phi, theta, psi = kinematics.euler_angles(Z)
    if math.sin(angles0[1]) < 0.0:
        phi, theta, psi = phi + np.pi, -theta, psi + np.pi
    phi, psi = np.unwrap(phi), np.unwrap(psi)
    phi += 2.0 * np.pi * np.round((angles0[0] - phi[0]) / (2.0 * np.pi))
    psi += 2.0 * np.pi * np.round((angles0[2] - psi[0]) / (2.0 * np.pi))
    return np.stack([phi, theta, psi], axis=-1)


def _planar_rate(L2, aspect_ratio):
    """(B.15) expanded for scalar RK4: ``φ̇ = Ξ3 + κ(½(Γ22 − Γ11) sin 2φ + Γ12 cos 2φ)``."""
    G = kinematics.rate_of_strain(L2)
    xi3 = 0.5 * (L2[1, 0] - L2[0, 1])
    kappa = float(shape_factor(aspect_ratio))
    cs, cc = 0.5 * kappa * (G[1, 1] - G[0, 0]), kappa * G[0, 1]

    def rate(phi):
        return xi3 + cs * np.sin(2.0 * phi) + cc * np.cos(2.0 * phi)

    return rate


def _rk4_scalar(f, y0, t):
    h = t[1] - t[0]
    y = np.empty_like(t)
    y[0] = y0
    for n in range(len(t) - 1):
        k1 = f(y[n])
        k2 = f(y[n] + 0.5 * h * k1)
        k3 = f(y[n] + 0.5 * h * k2)
        k4 = f(y[n] + h * k3)
        y[n + 1] = y[n] + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return y


def _frozen(x):
    if isinstance(x, np.ndarray):
        x.setflags(write=False)
    return x


@dataclasses.dataclass(frozen=True)
class Orbit:
    """Orientation history of one particle and its kinematic summary (:func:`orbit`).

    Arrays are read-only. ``M`` is the number of output times.
    """

    t: np.ndarray
    """Times, shape (M,), s; uniform from 0 to t_end."""
    angles: np.ndarray
    """Euler angles (φ, θ, ψ), shape (M, 3), rad; continuous, on the θ branch of the start."""
    angle_rates: np.ndarray
    """(φ̇, θ̇, ψ̇), shape (M, 3), rad/s."""
    angular_velocity: np.ndarray
    """Local angular velocity Ψ̇, shape (M, 3), rad/s (global ω = Z Ψ̇)."""
    Z: np.ndarray
    """Rotations local → global, shape (M, 3, 3); ``Γ_loc = Zᵀ Γ Z``."""
    p: np.ndarray
    """Particle axis ``p = Z e1``, shape (M, 3)."""
    L: np.ndarray
    """The velocity gradient used, shape (3, 3), 1/s: deviatoric; planar: the in-plane deviator
    embedded with a zero X1 row and column."""
    semi_axes: np.ndarray
    """(a1, a2, a3) in units of the semi-minor axis, shape (3,)."""
    planar: bool
    """True for the 2D ellipse (B.15), in the (X2, X3) plane."""
    method: str
    """Integrator used: ``"closed"``, ``"rk4"`` or ``"ivp"``."""
    regime: str | None
    """``"tumbling"``, ``"stall"``, ``"rest"``; None for a triaxial ellipsoid."""
    period: float | None
    """Full period (s), φ advancing 2π; None unless it tumbles."""
    half_period: float | None
    """Half period τ^0.5 (s), φ advancing π; None unless it tumbles."""
    stall_angle: float | None
    """φ_s (rad), within π of φ0; None unless it stalls."""
    stall_time: float | None
    """First time with ``|φ̇| < stall_tolerance`` (s); None unless it stalls (or not reached)."""
    stall_tolerance: float
    """The stall criterion on ``|φ̇|`` (1/s)."""
    onset_angle: float | None
    """Stall angle at the onset k = 0 (rad) for the shear + extension family with D ≠ 0."""
    stable_direction: np.ndarray | None
    """Stable fixed point p_s, shape (3,), signed as the limit of the trajectory; None unless it
    stalls at a single direction."""
    fixed_points: np.ndarray | None
    """All fixed lines ±p (real unit eigenvectors of Ξ + κΓ), shape (K, 3)."""
    eigenvalues: np.ndarray | None
    """Eigenvalues of Ξ + κΓ (2 planar, 3 otherwise), complex, 1/s."""
    shear_extension: ShearExtension | None
    """``(γ̇, D, E1)`` if L is in the family (5.70), else None."""


def orbit(L, aspect_ratio=None, angles0=(0.0, -0.5 * np.pi, 0.0), t_end=None, *,
          semi_axes=None, n_steps=None, dt=None, method="auto", planar=False,
          stall_tolerance=DEFAULT_STALL_TOLERANCE):
    """Orientation of a rigid spheroid (or ellipsoid, or 2D ellipse) in a homogeneous flow.

    Integrates ``Ż = [ω]× Z`` with the Jeffery angular velocity (5.13) — by the closed form
    (5.65)–(5.78) where it exists, RK4 or DOP853 — and summarises the motion (spec 05 §2):
    period (5.80), stall angle (5.82), stall time, onset angle (5.83) and fixed points.

    Args:
        L: velocity gradient, shape (3, 3), 1/s (e.g. :func:`kinematics.velocity_gradient`);
            its deviatoric part is used.
        aspect_ratio: spheroid r_e = a/b > 0 (axis along local x1). Exactly one of
            aspect_ratio and semi_axes.
        angles0: initial Euler angles (φ0, θ0, ψ0), rad, θ0 ∈ [−π, π]; default "along X2"
            (0, −π/2, 0) (L2810).
        t_end: final time (s). None: one full period if it tumbles, the stall time if it stalls,
            ``10/max(γ̇_c, ω_c)`` if it starts on its fixed line or the flow is at rest (TA).
        semi_axes: triaxial ellipsoid (a1, a2, a3) instead of aspect_ratio (no summary).
        n_steps: number of steps; or
        dt: step (s), shortened to fit t_end; default ``0.01/max(γ̇_c, ω_c)``.
        method: ``"auto"`` (closed form if available, else RK4), ``"closed"``, ``"rk4"``,
            ``"ivp"``.
        planar: the 2D ellipse of (B.15) in the (X2, X3) plane, driven by the in-plane deviator
            of L; θ0 must be ±π/2 and ψ stays ψ0.
        stall_tolerance: stall criterion on ``|φ̇|`` (1/s), > 0.

    Returns:
        :class:`Orbit`.

    Raises:
        ValueError: for inconsistent or invalid arguments (named in the message).
        RuntimeError: if an integration fails.
    """
    L = _flow(L, planar)
    if (aspect_ratio is None) == (semi_axes is None):
        raise ValueError("aspect_ratio: give exactly one of aspect_ratio and semi_axes")
    if semi_axes is not None:
        axes = _semi_axes(semi_axes)
        if axes.shape != (3,):
            raise ValueError(f"semi_axes: expected one triple (a1, a2, a3), found {axes.shape}")
        spheroid = bool(np.isclose(axes[1], axes[2], rtol=1e-14, atol=0.0))
        if planar:
            raise ValueError("semi_axes: the planar (2D) mode takes an aspect_ratio")
        axes = axes / min(axes[1], axes[2]) if spheroid else axes
    else:
        axes = spheroid_semi_axes(float(aspect_ratio))
        spheroid = True
    r_e = float(axes[0] / axes[1]) if spheroid else None
    angles0 = _angles(angles0)
    if planar and abs(math.cos(angles0[1])) > 1e-12:
        raise ValueError(f"angles0: the planar mode needs theta = ±pi/2, found {angles0[1]!r}")
    if method not in METHODS:
        raise ValueError(f"method: expected one of {', '.join(METHODS)}, found {method!r}")
    if not (stall_tolerance > 0 and math.isfinite(stall_tolerance)):
        raise ValueError(f"stall_tolerance: expected a positive rate (1/s), found "
                         f"{stall_tolerance!r}")
    closed_ok = spheroid and _is_decoupled(L)
    if method == "closed" and not closed_ok:
        raise ValueError("method: the closed form needs a spheroid and L12 = L13 = L21 = L31 = 0")
    resolved = ("closed" if closed_ok else "rk4") if method == "auto" else method

    summary = _summary(L, r_e, angles0, planar, stall_tolerance, closed_ok) if spheroid else {}
    if t_end is None:
        kind = summary.get("regime")
        t_end = summary.get("period") if kind == "tumbling" else summary.get("stall_time")
        if (kind == "stall" and t_end == 0.0) or kind == "rest":
            # it starts on its fixed line (UA, BA along X2) or the deviator is zero (TA): a
            # horizon of _FIXED_POINT_STRAIN units of strain shows it stays (1 s without a rate)
            rate = max(kinematics.scalar_rate(L), kinematics.vorticity_rate(L))
            t_end = _FIXED_POINT_STRAIN / rate if rate > 0 else 1.0
        if not t_end:
            raise ValueError(f"t_end: no automatic run length for regime {kind!r}; give t_end")
    scale = max(kinematics.scalar_rate(L), kinematics.vorticity_rate(L))
    if not (t_end > 0 and math.isfinite(t_end)):
        raise ValueError(f"t_end: expected a positive finite time (s), found {t_end!r}")
    if n_steps is not None and dt is not None:
        raise ValueError("n_steps: give either n_steps or dt, not both")
    if n_steps is None:
        if dt is None:
            dt = _STRAIN_PER_STEP / scale if scale > 0 else t_end
        if not (dt > 0 and math.isfinite(dt)):
            raise ValueError(f"dt: expected a positive step (s), found {dt!r}")
        n_steps = max(1, math.ceil(t_end / dt - 1e-9))
    t_end, n_steps = _time_grid_args(t_end, n_steps)
    t = np.linspace(0.0, t_end, n_steps + 1)

    if resolved == "closed":
        angles, rates = _closed_form(_in_plane(L, r_e), angles0, t)
    elif planar:
        L2 = L[1:, 1:]
        rate = _planar_rate(L2, r_e)
        if resolved == "rk4":
            phi = _rk4_scalar(rate, angles0[0], t)
        else:
            sol = solve_ivp(lambda _, f: rate(f), (0.0, t_end), [angles0[0]], method="DOP853",
                            t_eval=t, rtol=_IVP_RTOL, atol=_IVP_ATOL)
            if not sol.success:
                raise RuntimeError(f"planar Jeffery ODE (DOP853) failed: {sol.message}")
            phi = sol.y[0]
        angles = np.stack([phi, np.zeros_like(t), np.zeros_like(t)], axis=-1)
        rates = np.zeros_like(angles)
        rates[:, 0] = planar_angular_velocity(L2, phi, r_e)
    else:
        Z0 = kinematics.rotation_matrix(*angles0)
        _, Z = integrate_rotation(L, Z0, t_end, n_steps, semi_axes=axes, method=resolved)
        angles = _continuous_angles(Z, angles0)
        omega = angular_velocity(L, Z, axes)
        rates = _euler_rates(angles, omega)
    if planar:  # the ellipse stays in the plane: θ = θ0 and ψ = ψ0 exactly
        angles[:, 1:] = angles0[1:]
        rates[:, 1:] = 0.0
    if resolved == "closed" or planar:
        Z = kinematics.rotation_matrix(angles[:, 0], angles[:, 1], angles[:, 2])
        omega = np.einsum("mij,mj->mi", kinematics.euler_rate_matrix(angles[:, 1], angles[:, 2]),
                          rates)

    fields = dict(
        t=t, angles=angles, angle_rates=rates, angular_velocity=omega, Z=Z, p=Z[:, :, 0].copy(),
        L=L, semi_axes=np.asarray(axes, dtype=float), planar=bool(planar), method=resolved,
        stall_tolerance=float(stall_tolerance),
    )
    for key in ("regime", "period", "half_period", "stall_angle", "stall_time", "onset_angle",
                "stable_direction", "fixed_points", "eigenvalues", "shear_extension"):
        fields[key] = summary.get(key)
    return Orbit(**{k: _frozen(v) for k, v in fields.items()})


def _summary(L, r_e, angles0, planar, tolerance, closed_ok):
    """Regime, periods, stall and onset of a spheroid (see module notes)."""
    regime = classify(L, r_e, planar=planar)
    family = shear_extension_parameters(L)
    out = {
        "regime": regime.kind,
        "fixed_points": regime.fixed_points,
        "eigenvalues": regime.eigenvalues,
        "shear_extension": family,
    }
    if family is not None and family.D != 0.0 and r_e != 1.0:
        out["onset_angle"] = onset_angle(r_e, family.D)
    pl = _in_plane(L, r_e) if closed_ok else None
    if regime.kind == "tumbling":
        if closed_ok:
            period = 4.0 * math.pi / math.sqrt(pl.P * pl.Q)
        else:
            try:
                period = measured_period(L, r_e, angles0)
            except ValueError:  # the start is on the rotation axis: spins, never crosses
                period = regime.period
        out["period"], out["half_period"] = period, 0.5 * period
    elif regime.kind == "stall":
        stable = None
        if regime.stable_direction is not None:
            stable = _trajectory_limit(jeffery_matrix(L, r_e), regime.stable_direction, angles0)
            out["stable_direction"] = stable
        if closed_ok and pl.b**2 >= pl.a**2:
            u_s = _first_root(pl.a, pl.b, 2.0 * angles0[0] + pl.delta)
            out["stall_angle"] = 0.5 * (u_s - pl.delta)
        elif not closed_ok and stable is not None and math.hypot(stable[1], stable[2]) > 1e-9:
            branch = -stable if math.sin(angles0[1]) < 0.0 else stable
            phi = math.atan2(branch[2], branch[1])
            out["stall_angle"] = phi + 2.0 * math.pi * round((angles0[0] - phi) / (2 * math.pi))
        # else: aligned with X1 (φ undefined there), or no single stable direction
        out["stall_time"] = stall_time(L, r_e, angles0, tolerance=tolerance)
    return out


def _trajectory_limit(M, v, angles0):
    """Sign the stable eigenvector v as the limit of ``normalise(exp(Mt) p0)``."""
    lam, V = np.linalg.eig(M)
    p0 = kinematics.direction(angles0[0], angles0[1])
    coeff = np.linalg.solve(V, p0.astype(complex))
    i = int(np.argmax(np.abs(V.conj().T @ v)))
    limit = np.real(coeff[i] * V[:, i])
    if np.linalg.norm(limit) == 0.0:
        return v
    return v if limit @ v >= 0.0 else -v
