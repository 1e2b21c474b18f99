# SPDX-License-Identifier: MIT
"""Jeffery's (1922) Stokes velocity field around a rigid ellipsoid in a linear flow (spec 05 §3.5).

The particle is a rigid ellipsoid with semi-axes ``(a1, a2, a3)`` along the local axes (a spheroid
is ``(a, b, b)``, its axis along local x1), centred at the origin and rotating with angular
velocity ``Ψ̇`` in an unbounded Newtonian fluid whose far field is ``v∞ = L_loc X`` (5.6).
Everything is in the particle-local frame of spec 05 §1 (``L_loc = Zᵀ L Z``, (5.9));
``L_ij = ∂v_i/∂X_j``. The field (5.2) is the exact solution of the Stokes equations with no slip
``v = Ψ̇ × X`` on the surface (λ = 0) and ``v → L_loc X`` at infinity; its pressure is
``p = p0 + 2μ Λ_ij ∂i∂jΩ`` (5.1), (5.22)–(5.24), which :mod:`fenicsvoid.jeffery.pressure`
evaluates (``Λ`` is :attr:`VelocityCoefficients.Lambda`; its symmetric part gives ``ϖ``).

Representation (derivation in :func:`disturbance_velocity`, Notes)::

    v = L_loc X + [∇(X·Φ) − 2Φ] + Σ_j [R_j ∇χ_j + U_j ∇χ_j × e_j],   Φ = Λ ∇Ω,

with Jeffery's harmonic functions ``Ω`` (5.4), ``χ_j = Ч'_j(λ) X_k X_l`` (B.1) and the constants
``Λ`` (= ``[[A, H, G'], [H', B, F], [G, F', C]]``, (B.4)), ``(R, S, T)`` (B.2) and ``(U, V, W)``
(B.3). The first bracket is the Papkovich–Neuber form of ``Λ_kj X_k ∂i∂jΩ − Λ_ij ∂jΩ``; the
dissertation's code writes exactly this as ``HVx·Cofᵀ·X − Cof·GVx`` (spec §3.5).

Choices the spec leaves open:

* **Printed constants corrected.** (B.2) prints ``R = −Γ23/Ч''_10``; the boundary condition gives
  ``R = −Γ23/Ч'_10`` (Notes, condition (c)), which is also what the dissertation's code uses. The
  garbled term ``ε_ijk ∇_j Λ^II_km X_m`` of (5.2) is replaced by the curl ``∇ × (U_j χ_j e_j)``.
* **Angular velocity.** ``angular_velocity=None`` uses Jeffery's torque-free rate
  ``Ψ̇_k = Ξ_k + M_k D_k`` (5.13)–(5.14) with ``(i, j, k)`` cyclic; then ``F = F'``, ``G = G'``,
  ``H = H'`` and the field has no rotlet. A prescribed rate gives the exact field of a particle
  driven by an external torque (a rotlet ``∝ Λ − Λᵀ`` at infinity).
* **Trace.** ``L_loc`` must be trace-free to ``|tr L| ≤ 1e-10 ‖L‖_F`` (round-off of ``Zᵀ L Z``);
  its deviatoric part is then used everywhere, so the field is exactly solenoidal. TA/STA flows
  must be made deviatoric by the caller (spec 05 §1); a larger trace raises ``ValueError``.
* **Surface tolerance.** Points with ``Σ X_j²/a_j² ≥ 1 − 1e-10`` are accepted; those with
  ``Σ ≤ 1`` are *on* the surface (λ = 0). Points further inside raise ``ValueError``: the
  exterior solution does not continue to the particle's rigid-body motion inside.
* **λ(X).** The largest root of ``Σ X_j²/(a_j² + λ) = 1`` (5.5), by
  :func:`fenicsvoid.jeffery.pressure.ellipsoidal_lambda` (Newton's method on ``1/S − 1`` from
  a lower bound of the root, converged to the rounding floor of (5.5) for any axis ratios).
* **Integrals.** Always to λ = ∞: the exact field. The truncation of the dissertation's code
  (spec §3.3, ``jeffery.integral_upper``) is an error of that code, not part of Jeffery's
  solution, and is not offered for the velocity (it matters for Table 5.3's pressures only).
  Values from :func:`fenicsvoid.jeffery.integrals.jeffery_integrals`, vectorised over λ.
* **Units.** ``X`` and ``axes`` in one length unit (m), ``L_loc`` in 1/s, ``Ψ̇`` in rad/s; ``v``
  in length/s. The field does not depend on the viscosity.

References:
    G. B. Jeffery, The motion of ellipsoidal particles immersed in a viscous fluid, Proc. R. Soc.
    Lond. A 102 (1922) 161–179, doi:10.1098/rspa.1922.0078 (§2: the solution used here).
    S. Kim and S. J. Karrila, Microhydrodynamics: Principles and Selected Applications,
    Butterworth–Heinemann (1991) (Papkovich–Neuber representation; sphere in a linear flow).
"""

from typing import NamedTuple

import numpy as np

from fenicsvoid.jeffery.integrals import jeffery_integrals, validate_axes
from fenicsvoid.jeffery.pressure import ellipsoidal_lambda
from fenicsvoid.kinematics import half_vorticity_vector, rate_of_strain

__all__ = [
    "TRACE_RTOL",
    "SURFACE_RTOL",
    "VelocityCoefficients",
    "disturbance_velocity",
    "velocity",
    "velocity_coefficients",
]

TRACE_RTOL = 1e-10
"""Accepted ``|tr L_loc| / ‖L_loc‖_F`` (round-off of the frame rotation ``Zᵀ L Z``)."""

SURFACE_RTOL = 1e-10
"""Accepted ``1 − Σ X_j²/a_j²`` for points on the surface (round-off of surface sampling)."""

_CYCLIC = ((0, 1, 2), (1, 2, 0), (2, 0, 1))  # (j, k, l): (1, 2, 3) and its cyclic shifts


class VelocityCoefficients(NamedTuple):
    """Constants of Jeffery's velocity field, local frame (B.2)–(B.4).

    Attributes:
        Lambda: ``Λ = [[A, H, G'], [H', B, F], [G, F', C]]`` (B.4), shape (3, 3), length³/s;
            ``p = p0 + 2μ Λ_ij ∂i∂jΩ`` (5.1). Symmetric for a torque-free particle.
        R: ``(R, S, T)`` (B.2, corrected: ``R = −Γ23/Ч'_10``), shape (3,), length⁵/s.
        U: ``(U, V, W) = 2(a2²B − a3²C, a3²C − a1²A, a1²A − a2²B)`` (B.3), shape (3,),
            length⁵/s.
        angular_velocity: ``Ψ̇`` used, local components, shape (3,), rad/s.
    """

    Lambda: np.ndarray
    R: np.ndarray
    U: np.ndarray
    angular_velocity: np.ndarray


# --------------------------------------------------------------------------- validation
def _check_gradient(L_loc):
    """Deviatoric part of a 3×3 velocity gradient that is trace-free within TRACE_RTOL."""
    L = np.asarray(L_loc, dtype=float)
    if L.shape != (3, 3) or not np.all(np.isfinite(L)):
        raise ValueError(
            f"L_loc: expected a finite 3×3 velocity gradient, found shape {np.shape(L_loc)}"
        )
    tr = np.trace(L)
    if abs(tr) > TRACE_RTOL * np.linalg.norm(L):
        raise ValueError(
            f"L_loc: expected a trace-free velocity gradient (|tr L| ≤ {TRACE_RTOL:g}·‖L‖), "
            f"found tr L = {tr!r}; pass its deviatoric part (kinematics.deviatoric)"
        )
    return L - tr / 3.0 * np.eye(3)


def _check_angular_velocity(angular_velocity):
    w = np.asarray(angular_velocity, dtype=float)
    if w.shape != (3,) or not np.all(np.isfinite(w)):
        raise ValueError(
            f"angular_velocity: expected 3 finite local components (rad/s), found "
            f"{np.asarray(angular_velocity).tolist()}"
        )
    return w


def _check_points(X, a):
    """Points as (N, 3) with their leading shape; ValueError for points inside the particle."""
    X = np.asarray(X, dtype=float)
    if X.ndim < 1 or X.shape[-1] != 3 or not np.all(np.isfinite(X)):
        raise ValueError(f"X: expected finite points of shape (..., 3), found shape {X.shape}")
    pts = X.reshape(-1, 3)
    with np.errstate(over="ignore"):  # reported just below
        s0 = np.sum((pts / a) ** 2, axis=1)
    if not np.all(np.isfinite(s0)):
        raise ValueError("X: points so far away that Σ X_j²/a_j² overflows float64")
    inside = s0 < 1.0 - SURFACE_RTOL
    if np.any(inside):
        i = int(np.flatnonzero(inside)[0])
        raise ValueError(
            f"X: expected points outside or on the ellipsoid (Σ X_j²/a_j² ≥ 1 − {SURFACE_RTOL:g}), "
            f"found {int(inside.sum())} inside, e.g. X = {pts[i].tolist()} with Σ = {s0[i]!r}"
        )
    return pts, s0, X.shape[:-1]


# --------------------------------------------------------------------------- kinematics
def _jeffery_angular_velocity(L, a):
    """Torque-free rate ``Ψ̇_k = Ξ_k + M_k D_k`` (5.13)–(5.14), local frame, rad/s."""
    G = rate_of_strain(L)
    a2 = a**2
    rate = half_vorticity_vector(L)
    for j, k, l_ in _CYCLIC:
        # (5.14), (i, j, k) cyclic ↔ here (k, l, j): M_j = (a_k² − a_l²)/(a_k² + a_l²), D_j = Γ_kl
        rate[j] += (a2[k] - a2[l_]) / (a2[k] + a2[l_]) * G[k, l_]
    return rate


# --------------------------------------------------------------------------- public API
def velocity_coefficients(L_loc, axes, *, angular_velocity=None):
    """Constants Λ, (R, S, T), (U, V, W) of Jeffery's velocity field (B.2)–(B.4).

    With ``c = Ξ_vec − Ψ̇`` (local half-vorticity minus particle rate) and the constants
    ``Ч_j0, Ч'_j0, Ч''_j0`` (B.5) at λ = 0, for ``(j, k, l)`` = (1, 2, 3) and cyclic shifts:

    * ``Λ_jj = (2Ч''_j Γ_jj − Ч''_k Γ_kk − Ч''_l Γ_ll) / (6S)`` (A, B, C), with
      ``S = Ч''_1Ч''_2 + Ч''_2Ч''_3 + Ч''_3Ч''_1``;
    * ``Λ_kl = (Ч_k Γ_kl − a_l² Ч'_j c_j) / (2Ч'_j (a_k² Ч_k + a_l² Ч_l))`` (F, G, H) and
      ``Λ_lk = (Ч_l Γ_kl + a_k² Ч'_j c_j) / (same)`` (F', G', H');
    * ``R_j = −Γ_kl / Ч'_j`` and ``U_j = 2(a_k² Λ_kk − a_l² Λ_ll)``.

    Args:
        L_loc: velocity gradient ``L_ij = ∂v_i/∂X_j`` in the particle frame, shape (3, 3), 1/s;
            trace-free within :data:`TRACE_RTOL`.
        axes: semi-axes ``(a1, a2, a3)``, shape (3,), length.
        angular_velocity: particle rate ``Ψ̇`` (local components), shape (3,), rad/s; ``None``
            for Jeffery's torque-free rate (5.13)–(5.14).

    Returns:
        :class:`VelocityCoefficients`.

    Raises:
        ValueError: bad ``axes``, ``L_loc`` or ``angular_velocity``.
    """
    a = validate_axes(axes)
    L = _check_gradient(L_loc)
    rate = (
        _jeffery_angular_velocity(L, a)
        if angular_velocity is None
        else _check_angular_velocity(angular_velocity)
    )
    G = rate_of_strain(L)
    c = half_vorticity_vector(L) - rate
    k0 = jeffery_integrals(a, 0.0)
    chi, chi1, chi2 = (np.asarray(v, dtype=float).reshape(3) for v in k0)
    a2 = a**2
    s = chi2[1] * chi2[2] + chi2[2] * chi2[0] + chi2[0] * chi2[1]
    Lam = np.empty((3, 3))
    R = np.empty(3)
    for j, k, l_ in _CYCLIC:
        Lam[j, j] = (2.0 * chi2[j] * G[j, j] - chi2[k] * G[k, k] - chi2[l_] * G[l_, l_]) / (6.0 * s)
        den = 2.0 * chi1[j] * (a2[k] * chi[k] + a2[l_] * chi[l_])
        Lam[k, l_] = (chi[k] * G[k, l_] - a2[l_] * chi1[j] * c[j]) / den
        Lam[l_, k] = (chi[l_] * G[k, l_] + a2[k] * chi1[j] * c[j]) / den
        R[j] = -G[k, l_] / chi1[j]
    U = np.array([2.0 * (a2[k] * Lam[k, k] - a2[l_] * Lam[l_, l_]) for _, k, l_ in _CYCLIC])
    return VelocityCoefficients(Lam, R, U, rate)


def disturbance_velocity(X, L_loc, axes, *, angular_velocity=None):
    """Disturbance ``v − L_loc X`` of Jeffery's field around a rigid ellipsoid (5.2), (B.1)–(B.5).

    ``w = ∇(X·Φ) − 2Φ + Σ_j [R_j ∇χ_j + U_j ∇χ_j × e_j]`` with ``Φ = Λ∇Ω``, i.e.
    ``w_i = Λ_kj X_k ∂i∂jΩ − Λ_ij ∂jΩ + R_j ∂iχ_j − ε_imj U_j ∂mχ_j``, where (spec 05 §3.1)
    ``∂jΩ = 2 X_j Ч_j(λ)``, ``∂i∂jΩ = 2Ч_j δ_ij − 4 P2 X_i X_j / ((a_i²+λ)(a_j²+λ)Δ)``,
    ``∇χ_j = Ч'_j ∇(X_k X_l) − X_k X_l ∇λ / ((a_k²+λ)(a_l²+λ)Δ)``, ``∇λ = 2 P2 X/(a²+λ)``,
    ``1/P2 = Σ X_j²/(a_j²+λ)²`` (5.47)–(5.51), ``Δ² = Π(a_j²+λ)`` (5.4), λ = λ(X) (5.5).

    Args:
        X: points in the particle frame, shape (..., 3) (e.g. (N, 3)), length; outside or on
            the ellipsoid (:data:`SURFACE_RTOL`).
        L_loc: far-field velocity gradient in the particle frame, shape (3, 3), 1/s,
            trace-free within :data:`TRACE_RTOL`.
        axes: semi-axes ``(a1, a2, a3)``, shape (3,), length.
        angular_velocity: particle rate ``Ψ̇``, local components, shape (3,), rad/s; ``None``
            for Jeffery's torque-free rate (5.13)–(5.14).

    Returns:
        Disturbance velocity, shape (..., 3), length/s; on the surface it equals
        ``Ψ̇ × X − L_loc X``.

    Raises:
        ValueError: bad ``X`` (not (..., 3), not finite, inside the particle), ``L_loc``,
            ``axes`` or ``angular_velocity``.
        RuntimeError: if λ(X) does not converge or the result is not finite.

    Notes:
        *Stokes solutions used.* If ``Φ`` is a harmonic vector, ``w = ∇(X·Φ) − 2Φ`` solves
        ``μ∇²w = ∇p``, ``∇·w = 0`` with ``p = 2μ∇·Φ`` (Papkovich–Neuber); with ``Φ = Λ∇Ω``
        this is ``w_i = Λ_kj X_k ∂i∂jΩ − Λ_ij ∂jΩ`` with ``p = 2μ Λ_ij ∂i∂jΩ``, which is (5.1).
        For a harmonic ``h``, ``∇h`` and ``∇ × (h e_j) = ∇h × e_j`` are Stokes flows with zero
        pressure. ``Ω`` (5.4), hence ``∂jΩ``, and ``χ_j = X_k X_l Ч'_j(λ)`` (the exterior
        ellipsoidal harmonic that continues ``X_k X_l``) are harmonic outside the particle, so ``w``
        is an exact Stokes flow for any constants; the Papkovich–Neuber part decays like
        ``r⁻²`` and the ``χ`` part like ``r⁻⁴``, so ``w → 0``.

        *No slip at λ = 0.* There ``∇λ = 2√P2 n`` (n the unit normal, ``n_j = √P2 X_j/a_j²``),
        ``∂i∂jΩ = 2Ч_j0 δ_ij − (4/(a1a2a3)) n_i n_j`` and
        ``∇χ_j = Ч'_j0 ∇(X_kX_l) − 2 n_k n_l n /(√P2 a1a2a3)``. Every term of ``w`` is then
        linear in X except the ones ``∝ n_i Q_i(n)/√P2`` with ``Q_i`` quadratic in n, and such a
        term is linear in X only when ``Q_i = q_i Σ n_m²`` (then ``n_i q_i/√P2 = q_i X_i/a_i²``).
        Requiring that, and then ``w = Ψ̇ × X − Γ X − Ξ X`` for the linear terms, gives:

        (a) the ``n_k n_l`` terms, k ≠ l, cancel: ``R_j = −2(a_l² Λ_lk + a_k² Λ_kl)``;
        (b) the diagonal ``n_m²`` terms are equal: ``U_j = 2(a_k² Λ_kk − a_l² Λ_ll)`` (B.3),
            after which the normal term of component i is ``−(4/(a1a2a3)) Λ_ii X_i``;
        (c) the symmetric (k, l) part of the linear terms: ``R_j Ч'_j0 = −Γ_kl``, i.e.
            ``R_j = −Γ_kl/Ч'_j0`` (B.2 with Ч' for the printed Ч'');
        (d) the antisymmetric (k, l) part: ``2(Ч_k0 Λ_lk − Ч_l0 Λ_kl) = c_j`` with
            ``c = Ξ_vec − Ψ̇``; (a) with (c) and (d) are two linear equations for
            ``Λ_kl, Λ_lk`` whose solution is F, F' of (B.4);
        (e) the diagonal, for ``(i, k, l)`` cyclic (``U`` enters through ``∇χ × e``):
            ``−(4/(a1a2a3)) Λ_ii + U_l Ч'_l0 − U_k Ч'_k0 = −Γ_ii``; with (b) this 3×3 system
            (whose rows sum to ``Σ Λ_ii = 0``) is solved by A, B, C of (B.4).

        Jeffery's constants are thus the unique solution of the surface conditions within this
        representation; the tests check no slip to round-off for spheroids and triaxial shapes.

        *Torque.* At large r, ``Ω = −4/(3r) + O(r⁻³)`` and the first bracket tends to
        ``−4 X (X·Λ_s X)/r⁵ − (8/3) Λ_a X/r³`` (``Λ_s, Λ_a`` the symmetric and antisymmetric
        parts): a stresslet ``S = (32π/3) μ Λ_s`` and a rotlet. ``Λ_a = 0`` (F = F', …) is,
        with Jeffery's identity ``Ч'_j = (Ч_l − Ч_k)/(a_k² − a_l²)``, exactly the torque-free
        rate (5.13)–(5.14). Sphere (a = 1): ``Ч0 = 2/3, Ч'0 = 2/5, Ч''0 = 4/15``, so
        ``Λ = (5/8)Γ`` and ``w = −Γ X/r⁵ − (5/2)(1/r⁵ − 1/r⁷)(X·ΓX) X``, the classical result.
    """
    a = validate_axes(axes)
    pts, s0, shape = _check_points(X, a)
    coef = velocity_coefficients(L_loc, a, angular_velocity=angular_velocity)
    # λ(X) of (5.5), shared with the pressure; exactly 0 on the surface (no-slip to rounding)
    lam = np.where(s0 > 1.0, ellipsoidal_lambda(pts, a, surface_tol=SURFACE_RTOL), 0.0)
    w = _disturbance(pts, lam, a, coef)
    if not np.all(np.isfinite(w)):
        raise RuntimeError("disturbance_velocity: non-finite values (points too far for float64?)")
    return w.reshape(shape + (3,))


def _disturbance(pts, lam, a, coef):
    """The field of :func:`disturbance_velocity` for validated (N, 3) points with λ given."""
    ints = jeffery_integrals(a, lam)
    chi = np.asarray(ints.chi).reshape(-1, 3)
    chi1 = np.asarray(ints.chi1).reshape(-1, 3)
    x = a**2 + lam[:, None]  # a_j² + λ, (N, 3)
    dl = np.prod(np.sqrt(x), axis=1)  # Δ(λ) (5.4), as a product of roots: no early overflow
    y = pts / x  # X_j/(a_j² + λ)
    p2 = 1.0 / np.sum(y**2, axis=1)  # P2 (5.47)
    grad_lam = 2.0 * p2[:, None] * y  # ∇λ (5.49)
    grad_omega = 2.0 * pts * chi  # ∂jΩ
    hess_omega = 2.0 * chi[:, :, None] * np.eye(3) - (4.0 * p2 / dl)[:, None, None] * (
        y[:, :, None] * y[:, None, :]
    )  # ∂i∂jΩ (5.51)
    Lam = coef.Lambda
    # Papkovich–Neuber part ∇(X·Φ) − 2Φ, Φ = Λ∇Ω
    w = np.einsum("nij,nj->ni", hess_omega, pts @ Lam) - grad_omega @ Lam.T
    for j, k, l_ in _CYCLIC:
        grad_q = np.zeros_like(pts)  # ∇(X_k X_l)
        grad_q[:, k] = pts[:, l_]
        grad_q[:, l_] = pts[:, k]
        q = pts[:, k] * pts[:, l_]
        grad_chi = chi1[:, j, None] * grad_q - (q / (x[:, k] * x[:, l_] * dl))[:, None] * grad_lam
        e = np.zeros(3)
        e[j] = 1.0
        w += coef.R[j] * grad_chi + coef.U[j] * np.cross(grad_chi, e)
    return w


def velocity(X, L_loc, axes, *, angular_velocity=None):
    """Total fluid velocity ``v = L_loc X + w`` around a rigid ellipsoid (5.2), local frame.

    Args:
        X: points in the particle frame, shape (..., 3), length; outside or on the ellipsoid.
        L_loc: far-field velocity gradient in the particle frame, shape (3, 3), 1/s,
            trace-free within :data:`TRACE_RTOL` (its deviatoric part is used).
        axes: semi-axes ``(a1, a2, a3)``, shape (3,), length.
        angular_velocity: particle rate ``Ψ̇``, local components, shape (3,), rad/s; ``None``
            for Jeffery's torque-free rate (5.13)–(5.14).

    Returns:
        Velocity, shape (..., 3), length/s: ``Ψ̇ × X`` on the surface, ``→ L_loc X`` far away.

    Raises:
        ValueError: as :func:`disturbance_velocity`.
        RuntimeError: as :func:`disturbance_velocity`.
    """
    w = disturbance_velocity(X, L_loc, axes, angular_velocity=angular_velocity)
    L = _check_gradient(L_loc)
    return np.asarray(X, dtype=float) @ L.T + w
