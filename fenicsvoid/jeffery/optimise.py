# SPDX-License-Identifier: MIT
"""Minimum of Jeffery's surface pressure over surface point and orientation (spec 05 §4).

Objective (5.19): ``p(X, Θ) − p0 = 2μ ϖ(Γ_loc(Θ))·Д(X)`` with ``Γ_loc = Zᵀ Γ_dev Z``,
``Z = R1(φ) R3(θ) R1(ψ)`` (5.9)–(5.11), subject to the surface ``Σ X_j²/a_j² − 1 = 0`` (5.20).
Its exact gradient (5.26)–(5.27) and Hessian (5.28)–(5.29) come from second-order forward AD
(:mod:`fenicsvoid.jeffery._taylor`) run through the *same* field formula as
:func:`fenicsvoid.jeffery.pressure.field_pressure` (spec §4 [CHOICE]); λ(X) is converged in
floats and then refined by two Newton steps in AD arithmetic, which makes its first and second
derivatives exact (each step doubles the number of correct Taylor orders), and ``Ч_j(λ)`` enters
through the chain rule with ``dЧ_j/dλ = −1/((a_j²+λ)Δ)`` and its derivative.

Choices the spec leaves open, recorded here:

* Variables ``y = (φ, θ, ψ, X1, X2, X3)`` ([Θ; X], spec §4), angles in rad, X in the particle
  frame (length units of ``axes``). The objective scaled for the optimiser is ``p̄``.
* ``scipy.optimize.minimize(method="trust-constr")`` with the exact gradient and Hessian, the
  surface as a ``NonlinearConstraint`` (with its Hessian), bounds
  Θ ∈ [0, 2π] × [−π/2, π/2] × [0, 2π] and X ∈ [0, a1] × [0, a2] × [0, a3] (spec §4).
  In-plane (``in_plane=True``): the linear equality θ = −π/2, and θ's bound is dropped, since a
  bound that is active at the equality would leave the barrier method no strict interior.
* Iterates may step inside the ellipsoid (the dissertation's own start X0 = (5.85, 0.15, 0.15) is
  inside): there the objective is the analytic continuation of the field formula with the largest
  root λ ∈ (−min a_j², 0) of (5.5); on the surface it is the surface pressure.
* Multi-start: the dissertation's start Θ0 = (0, −π/2, 0), X0 = (0.975 a1, 0.15 a2, 0.15 a3)
  (= (5.85, 0.15, 0.15) for (6, 1, 1)), then starts with angles spread over the bounds (a fixed
  golden-ratio sequence, no RNG) and X alternately at X0 and spread over the surface. (Θ0 alone
  is a stationary point in φ for UA and BA, the in-plane maximum: Table 5.3's "no minimum".)
  Starts are nudged 1e-6 (of the bound range) inside the bounds. A start counts as converged
  when trust-constr reports status 1 or 2 and ``|Σ X²/a² − 1| ≤ 1e-8``; the best converged
  start wins; if none converges, ``RuntimeError``.
* The minimum sits on bounds (θ = ±π/2, X2 = X3 = 0 at the tip), which an interior-point method
  approaches only through its barrier sequence; ``initial_barrier_parameter = 1e-3`` (scipy's
  default 0.1) halves the iterations in the benchmark without changing the result. Bound-active
  variables end about 1e-6 from their bounds (p̄ then accurate to ~1e-10). With ``polish`` (the
  default) the best start is finished by an active-set step: variables within 1e-4 of a bound
  are fixed on it by linear equalities and trust-constr (now the barrier-free equality SQP)
  re-converges; the polished point is kept only if it converged, is feasible, stays within the
  bounds and is not worse. This takes p̄ to rounding level.
* The analytic shortcut (:func:`analytic_minimum`, spheroid and exact integrals): the minimum
  over orientations *at the tip* is at ``p = e_max(Γ_dev)``, ``p̄ = −2(β0/β''0) λ_max/γ̇_c``;
  in-plane, ``e_max`` of the (X2, X3) block of Γ_dev. It is the global minimum of a prolate
  spheroid (r_e ≥ 1), not of an oblate one, whose minimum sits off the axis (at the rim of a
  thin disc).
* The exact global minimum (:func:`exact_minimum`, any spheroid, prolate or oblate, exact or
  truncated integrals) needs no optimiser: for a fixed normal the surface pressure is linear in
  Γ_loc, von Neumann's trace inequality gives its minimum over all orientations in closed form,
  and the axial symmetry leaves one angle of the normal to search (grid + Brent). It costs
  ~10 ms and is certified global; :func:`minimise_pressure` is local. Its starts (the tip
  region, spread angles) suffice for prolate particles, but for an oblate one it converges to
  the symmetric stationary orientation with the disc normal on the vorticity axis (θ = 0, where
  the Euler angles also lock) — simple shear, r_e = 1e-3: p̄ = −850 against the global −1062 —
  or exhausts its iterations: in the [Θ; X] variables the rim of a thin disc is a ridge of
  curvature radius a1²/a2 (1e-6 a2 at r_e = 1e-3), where the objective is stiff in X. The
  jeffery scene therefore reports :func:`exact_minimum`.
"""

from typing import NamedTuple

import numpy as np
from scipy.optimize import Bounds, LinearConstraint, NonlinearConstraint, minimize, minimize_scalar

from fenicsvoid import kinematics
from fenicsvoid.jeffery import _taylor as ad
from fenicsvoid.jeffery.integrals import jeffery_integrals, validate_axes
from fenicsvoid.jeffery.pressure import (
    _check_viscosity,
    _chi_of_lambda,
    _coefficients,
    _lambda_newton_step,
    _lambda_root,
    _laplace_hessian,
    _pressure_kernel,
    coefficient_matrix,
    pressure_scale,
)

__all__ = [
    "AnalyticMinimum",
    "ExactMinimum",
    "PressureMinimum",
    "analytic_minimum",
    "canonical_start",
    "exact_minimum",
    "minimise_pressure",
    "pressure_objective",
    "pressure_value",
    "rotation_matrix_ad",
]

_FEASIBILITY_TOL = 1e-8  # |Σ X²/a² − 1| accepted at a converged start
_GOLDEN = 0.5 * (np.sqrt(5.0) - 1.0)
_EXACT_GRID = 181  # normal angles α ∈ [0, π/2] sampled by exact_minimum (0.5° apart)
_EXACT_REFINE = 3  # grid minima refined by a bounded Brent search
_EXACT_XATOL = 1e-13  # Brent tolerance on α (rad)


def _check_L(L):
    L = np.asarray(L, dtype=float)
    if L.shape[-2:] != (3, 3) or L.ndim != 2 or not np.all(np.isfinite(L)):
        raise ValueError(f"L: expected a finite (3, 3) velocity gradient, found shape {L.shape}")
    return L


def _deviatoric_strain(L):
    G = 0.5 * (L + L.T)
    return G - np.trace(G) / 3.0 * np.eye(3)


# R(α) = E + cos α · C + sin α · S for the active rotation about coordinate axis 0 or 2 (5.11)
_ROT_PARTS = {}
for _ax, (_i, _j) in ((0, (1, 2)), (2, (0, 1))):
    _E, _C, _S = np.zeros((3, 3)), np.zeros((3, 3)), np.zeros((3, 3))
    _E[_ax, _ax] = 1.0
    _C[_i, _i] = _C[_j, _j] = 1.0
    _S[_i, _j], _S[_j, _i] = -1.0, 1.0
    _ROT_PARTS[_ax] = (_E, _C, _S)


def _axis_rotation(angle, axis):
    """Active rotation about coordinate axis 0 or 2 (5.11); generic (array or Taylor)."""
    E, C, S = _ROT_PARTS[axis]
    if isinstance(angle, ad.Taylor):
        c, s = ad.cos(angle[..., None, None]), ad.sin(angle[..., None, None])
        return c * C + s * S + E
    angle = np.asarray(angle, dtype=float)[..., None, None]
    return np.cos(angle) * C + np.sin(angle) * S + E


def rotation_matrix_ad(phi, theta, psi):
    """``Z = R1(φ) R3(θ) R1(ψ)`` (5.10)–(5.11) for arrays or Taylor numbers.

    The same convention as :func:`fenicsvoid.kinematics.rotation_matrix`, written with the
    generic sin/cos of :mod:`fenicsvoid.jeffery._taylor` so that its derivatives with respect to
    Θ, (5.33)–(5.38), come out of the AD.

    Args:
        phi: first Euler angle (rad), shape (...) (array or Taylor number).
        theta: second Euler angle (rad).
        psi: third Euler angle (rad).

    Returns:
        Z, shape (..., 3, 3).
    """
    Z = ad.einsum("...ij,...jk->...ik", _axis_rotation(phi, 0), _axis_rotation(theta, 2))
    return ad.einsum("...ij,...jk->...ik", Z, _axis_rotation(psi, 0))


def _objective(y, G_dev, a, W, mu, integral_upper, *, derivatives):
    """P − p0 at y = (φ, θ, ψ, X1, X2, X3): a Taylor number, or a plain array of values.

    One formula for both: with ``derivatives`` the variables are Taylor numbers and λ gets two
    Newton steps in AD arithmetic (exact ∇λ, ∇∇λ); without, λ is the converged float root.
    """
    y = np.asarray(y, dtype=float)
    v = ad.variables(y) if derivatives else y
    Z = rotation_matrix_ad(v[..., 0], v[..., 1], v[..., 2])
    Gl = ad.einsum("...ji,...jk->...ik", Z, ad.einsum("jl,...lk->...jk", G_dev, Z))  # (5.9)
    g = [Gl[..., 0, 0], Gl[..., 1, 1], Gl[..., 2, 2], Gl[..., 1, 2], Gl[..., 0, 2], Gl[..., 0, 1]]
    varpi = _coefficients(g, W)  # (B.4), linear in Γ_loc
    X = [v[..., 3], v[..., 4], v[..., 5]]
    a2 = a**2
    lam = _lambda_root(y[..., 3:], a2)
    if derivatives:
        lam = ad.constant(lam, v.nvar)
        for _ in range(2):  # exact first and second derivatives of λ(X)
            lam = _lambda_newton_step(X, lam, a2)
    dh = _laplace_hessian(X, lam, _chi_of_lambda(lam, a, integral_upper), a2)
    return _pressure_kernel(varpi, dh, mu)


def _check_y(y):
    y = np.asarray(y, dtype=float)
    if y.shape[-1:] != (6,) or not np.all(np.isfinite(y)):
        raise ValueError(f"y: expected finite (..., 6) = (φ, θ, ψ, X1, X2, X3), found {y.shape}")
    return y


def pressure_objective(y, L, axes, *, viscosity=1.0, integral_upper=np.inf):
    """Jeffery's pressure ``p(X, Θ) − p0`` with its exact gradient and Hessian (5.19)–(5.29).

    Args:
        y: ``(φ, θ, ψ, X1, X2, X3)``, shape (..., 6); angles in rad, X local (length), with a
            root λ > −min a_j² of (5.5) (λ ≥ 0 outside; the analytic continuation just inside).
        L: global velocity gradient, shape (3, 3), 1/s (its symmetric trace-free part is used).
        axes: semi-axes (a1, a2, a3), shape (3,), length.
        viscosity: μ, Pa·s.
        integral_upper: truncation of Jeffery's integrals (units of min a_j²).

    Returns:
        ``(p, grad, hess)``: shapes (...), (..., 6), (..., 6, 6); Pa, Pa/[y], Pa/[y]².

    Raises:
        ValueError: bad shapes, or X so deep inside that (5.5) has no root λ > −min a_j².
    """
    a = validate_axes(axes)
    L = _check_L(L)
    y = _check_y(y)
    mu = _check_viscosity(viscosity)
    W = coefficient_matrix(a, integral_upper=integral_upper)
    t = _objective(y, _deviatoric_strain(L), a, W, mu, integral_upper, derivatives=True)
    return t.value, t.gradient, t.hessian


def pressure_value(y, L, axes, *, viscosity=1.0, integral_upper=np.inf):
    """The objective of :func:`pressure_objective` without derivatives (for derivative-free peers).

    Args:
        y: ``(φ, θ, ψ, X1, X2, X3)``, shape (..., 6).
        L: global velocity gradient, shape (3, 3), 1/s.
        axes: semi-axes (3,), length.
        viscosity: μ, Pa·s.
        integral_upper: truncation of Jeffery's integrals (units of min a_j²).

    Returns:
        p − p0, shape (...), Pa.
    """
    a = validate_axes(axes)
    L = _check_L(L)
    y = _check_y(y)
    mu = _check_viscosity(viscosity)
    W = coefficient_matrix(a, integral_upper=integral_upper)
    return _objective(y, _deviatoric_strain(L), a, W, mu, integral_upper, derivatives=False)


class PressureMinimum(NamedTuple):
    """Result of :func:`minimise_pressure`.

    Attributes:
        angles: (φ, θ, ψ), rad, shape (3,).
        point: X in the particle frame (length), shape (3,), on the surface.
        direction: particle axis ``p = Z e1`` (global), shape (3,).
        pressure: ``p − p0`` (Pa).
        pbar: ``(p − p0)/(μ γ̇_c)`` with the full Γ.
        constraint_violation: ``|Σ X²/a² − 1|`` at the result.
        n_iterations: trust-constr iterations of the best run.
        n_evaluations: objective evaluations over all starts.
        n_starts: number of starts; ``n_converged``: of which converged.
    """

    angles: np.ndarray
    point: np.ndarray
    direction: np.ndarray
    pressure: float
    pbar: float
    constraint_violation: float
    n_iterations: int
    n_evaluations: int
    n_starts: int
    n_converged: int


class AnalyticMinimum(NamedTuple):
    """Result of :func:`analytic_minimum` (spheroid, exact integrals).

    Attributes:
        angles: (φ, θ) of the axis, rad (θ ∈ [−π/2, 0], φ ∈ [0, 2π); θ = −π/2 in-plane).
        point: the tip (a1, 0, 0), local.
        direction: particle axis ``p = e_max``, global, shape (3,).
        rate: λ_max of Γ_dev (or of its (X2, X3) block), 1/s.
        pressure: ``p − p0 = −2μ(β0/β''0)λ_max`` (Pa).
        pbar: ``pressure/(μ γ̇_c)``.
    """

    angles: np.ndarray
    point: np.ndarray
    direction: np.ndarray
    rate: float
    pressure: float
    pbar: float


def _canonical_angles(p, in_plane):
    """(φ, θ) of ±p with θ ∈ [−π/2, 0] and φ ∈ [0, 2π) (fore–aft symmetry)."""
    p = p / np.linalg.norm(p)
    if in_plane or p[0] == 0.0:
        return np.array([np.mod(np.arctan2(p[2], p[1]), np.pi), -0.5 * np.pi])
    if p[0] < 0.0:
        p = -p
    theta = np.arccos(np.clip(p[0], -1.0, 1.0))  # ∈ [0, π/2]
    phi = np.arctan2(p[2], p[1])
    # (φ, θ) ~ (φ + π, −θ): report θ ≤ 0 as in the dissertation's θ0 = −π/2 convention
    return np.array([np.mod(phi + np.pi, 2.0 * np.pi), -theta])


def analytic_minimum(L, axes, *, in_plane=False, viscosity=1.0):
    """Global minimum of the surface pressure over orientations, in closed form (spec 05 §4).

    For a spheroid the tip pressure is ``−2μ(β0/β''0) p·Γ_dev·p`` (spec §3.3), minimal when the axis
    is the stretching eigenvector of Γ_dev: ``p̄ = −2(β0/β''0)λ_max/γ̇_c``. In-plane (axis in the
    (X2, X3) plane, θ = −π/2), λ_max of the 2×2 block ``[[Γ22, Γ23], [Γ32, Γ33]]`` of Γ_dev.

    Args:
        L: global velocity gradient, shape (3, 3), 1/s (TA/STA: deviator for the pressure, full Γ
            for γ̇_c).
        axes: semi-axes (a, b, b), length.
        in_plane: restrict the axis to the (X2, X3) plane.
        viscosity: μ, Pa·s.

    Returns:
        :class:`AnalyticMinimum`.

    Raises:
        ValueError: if the particle is not a spheroid (a, b, b).
    """
    a = validate_axes(axes)
    if a[1] != a[2]:
        raise ValueError(f"axes: the closed form needs a spheroid (a, b, b), found {a.tolist()}")
    L = _check_L(L)
    mu = _check_viscosity(viscosity)
    G = _deviatoric_strain(L)
    if in_plane:
        w, v = np.linalg.eigh(G[1:, 1:])
        rate, p = w[-1], np.concatenate([[0.0], v[:, -1]])
    else:
        w, v = np.linalg.eigh(G)
        rate, p = w[-1], v[:, -1]
    ints = jeffery_integrals(a)
    pres = -2.0 * mu * ints.chi[1] / ints.chi2[1] * rate
    return AnalyticMinimum(angles=_canonical_angles(p, in_plane), point=np.array([a[0], 0.0, 0.0]),
                           direction=p, rate=float(rate), pressure=float(pres),
                           pbar=float(pres / pressure_scale(L, viscosity=mu)))


class ExactMinimum(NamedTuple):
    """Result of :func:`exact_minimum` (spheroid; any integral truncation).

    Attributes:
        angles: (φ, θ, ψ) of the minimising orientation, rad (θ ∈ [0, π/2], φ, ψ ∈ [0, 2π)).
        rotation: Z (local → global), shape (3, 3).
        point: minimising surface point X (local, length units of ``axes``), shape (3,), X ≥ 0.
        normal: unit outward normal there (local), shape (3,).
        direction: particle axis ``p = Z e1`` (global), shape (3,).
        pressure: ``p − p0`` (Pa).
        pbar: ``pressure/(μ γ̇_c)`` with the full Γ.
        n_evaluations: number of normals at which the reduced objective was evaluated.
    """

    angles: np.ndarray
    rotation: np.ndarray
    point: np.ndarray
    normal: np.ndarray
    direction: np.ndarray
    pressure: float
    pbar: float
    n_evaluations: int


def _normal_forms(alpha, a, W, c0, mu):
    """Matrices B(n) with ``p_s − p0 = tr(B(n) Γ_loc)`` for ``n = (cos α, sin α, 0)``, (K, 3, 3).

    The surface formula (spec §3.3) is ``p_s − p0 = 2μ ϖ·Д(n)`` with ``ϖ = W g`` (B.4) and
    ``Д(n) = 2 diag(Ч_0) − (4/(a1a2a3)) n⊗n`` in the order of (5.24), so
    ``p = g·c``, ``c = 2μ Wᵀ Д(n)``, ``g = (Γ11, Γ22, Γ33, Γ23, Γ13, Γ12)``.
    """
    alpha = np.atleast_1d(np.asarray(alpha, dtype=float))
    n = np.stack([np.cos(alpha), np.sin(alpha), np.zeros_like(alpha)], axis=-1)
    nn = np.stack([n[:, 0] ** 2, n[:, 1] ** 2, n[:, 2] ** 2, n[:, 1] * n[:, 2],
                   n[:, 0] * n[:, 2], n[:, 0] * n[:, 1]], axis=-1)
    dh = np.concatenate([2.0 * c0, np.zeros(3)]) - (4.0 / np.prod(a)) * nn
    c = 2.0 * mu * dh @ W  # (K, 6) = 2μ Wᵀ Д
    B = np.empty((len(alpha), 3, 3))
    for i in range(3):
        B[:, i, i] = c[:, i]
    B[:, 1, 2] = B[:, 2, 1] = 0.5 * c[:, 3]
    B[:, 0, 2] = B[:, 2, 0] = 0.5 * c[:, 4]
    B[:, 0, 1] = B[:, 1, 0] = 0.5 * c[:, 5]
    return B, n


def exact_minimum(L, axes, *, viscosity=1.0, integral_upper=np.inf):
    """Global minimum of Jeffery's surface pressure over surface point and orientation, exactly.

    Three reductions (Notes) turn the six-variable problem (5.19)–(5.21) into a one-dimensional
    search over the polar angle α of the surface normal, which a 0.5° grid followed by bounded
    Brent searches (``xatol`` 1e-13 rad) around its best three minima settles to rounding:

    * the surface pressure is linear in Γ_loc for a fixed normal n:
      ``p_s − p0 = tr(B(n) Γ_loc)`` (spec §3.3 with (B.4));
    * over all orientations, ``Γ_loc = Zᵀ Γ_dev Z``, the minimum of ``tr(Z B Zᵀ Γ_dev)`` is
      ``Σ_i β_i γ_(4−i)`` (von Neumann's trace inequality for symmetric matrices: eigenvalues
      β of B ascending against γ of Γ_dev descending), reached by the rotation that maps the
      eigenvectors of B onto those of Γ_dev in reversed order (an eigenvector's sign is free,
      so det Z = +1 can always be had);
    * a spheroid ``(a, b, b)`` is symmetric about its axis and under ``n → −n``, and the
      eigenvalues of B do not change under ``n2 → −n2``, so ``n = (cos α, sin α, 0)`` with
      ``α ∈ [0, π/2]`` covers every normal (α = 0: the tip of a prolate spheroid, the centre of
      the flat face of an oblate one; α = π/2: the equator or rim).

    Unlike :func:`analytic_minimum` (the tip, which is the global minimum of a prolate spheroid
    only) this holds for oblate spheroids too, whose minimum sits at the rim. The integrals may
    be truncated (``integral_upper``), so the value bounds the scene's surface minima in both
    modes.

    Args:
        L: global velocity gradient, shape (3, 3), 1/s (its symmetric trace-free part is used).
        axes: semi-axes (a, b, b), shape (3,), length.
        viscosity: μ, Pa·s.
        integral_upper: truncation of Jeffery's integrals (units of min a_j²).

    Returns:
        :class:`ExactMinimum`.

    Raises:
        ValueError: if the particle is not a spheroid (a, b, b), or for bad arguments.
    """
    a = validate_axes(axes)
    if a[1] != a[2]:
        raise ValueError(
            f"axes: the exact reduction needs a spheroid (a, b, b), found {a.tolist()}"
        )
    L = _check_L(L)
    mu = _check_viscosity(viscosity)
    scale = float(pressure_scale(L, viscosity=mu))
    G = _deviatoric_strain(L)
    gam, V = np.linalg.eigh(G)  # ascending
    W = coefficient_matrix(a, integral_upper=integral_upper)
    c0 = jeffery_integrals(a, 0.0, upper=integral_upper).chi
    count = [0]

    def reduced(alpha):
        B, _ = _normal_forms(alpha, a, W, c0, mu)
        count[0] += B.shape[0]
        return np.linalg.eigvalsh(B) @ gam[::-1]

    grid = np.linspace(0.0, 0.5 * np.pi, _EXACT_GRID)
    values = reduced(grid)
    padded = np.concatenate([[np.inf], values, [np.inf]])
    local = np.flatnonzero((values <= padded[:-2]) & (values <= padded[2:]))
    best_alpha, best = grid[int(np.argmin(values))], float(np.min(values))
    for k in local[np.argsort(values[local])][:_EXACT_REFINE]:
        lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, _EXACT_GRID - 1)]
        res = minimize_scalar(lambda t: float(reduced(t)[0]), bounds=(lo, hi), method="bounded",
                              options={"xatol": _EXACT_XATOL})
        if res.fun < best:
            best_alpha, best = float(res.x), float(res.fun)
    B, n = _normal_forms(best_alpha, a, W, c0, mu)
    beta, U = np.linalg.eigh(B[0])
    Vr = V[:, ::-1].copy()
    Z = Vr @ U.T  # Z u_i = v_(4−i): Z B Zᵀ pairs β ascending with γ descending
    if np.linalg.det(Z) < 0.0:
        Vr[:, 0] = -Vr[:, 0]
        Z = Vr @ U.T
    Z, n = _proper_octant(Z, n[0])
    point = a**2 * n / np.sqrt(np.sum((a * n) ** 2))
    phi, theta, psi = kinematics.euler_angles(Z)
    pres = float(np.trace(B[0] @ (Z.T @ G @ Z)))  # = best, up to rounding
    return ExactMinimum(
        angles=np.array([np.mod(phi, 2.0 * np.pi), theta, np.mod(psi, 2.0 * np.pi)]),
        rotation=Z, point=point, normal=n, direction=Z[:, 0].copy(), pressure=pres,
        pbar=pres / scale, n_evaluations=int(count[0]),
    )


def _proper_octant(Z, x):
    """The same configuration with ``x ≥ 0`` and ``(Z e1)_1 ≥ 0`` where the symmetries allow.

    ``(Z, x) → (Z D, D x)`` with D = diag(±1), det D = +1, is the same particle (a symmetry of the
    ellipsoid), and ``x → −x`` has the same pressure (fore–aft symmetry); together they make
    x ≥ 0 componentwise. A remaining ``D = diag(−1, −1, 1)`` (p → −p, θ → π − θ) is applied
    when it keeps x ≥ 0 (x3 = 0 or x1 = x2 = 0).
    """
    s = np.where(x < 0.0, -1.0, 1.0)
    if np.prod(s) < 0.0:
        s = -s  # proper D; then D x ≤ 0 and the fore–aft symmetry flips it back
    Z, x = Z * s, np.abs(x)
    if Z[0, 0] < 0.0 and (x[2] == 0.0 or (x[0] == 0.0 and x[1] == 0.0)):
        Z = Z * np.array([-1.0, -1.0, 1.0])
    return Z, x


def canonical_start(Z, point, axes):
    """A start ``y = (φ, θ, ψ, X)`` for :func:`minimise_pressure` from an orientation and a point.

    Uses the particle's symmetries (:func:`_proper_octant`) to move X into the positive octant
    of the bounds (spec §4) without changing the pressure; θ ∈ [0, π] of
    :func:`fenicsvoid.kinematics.euler_angles` is kept when it exceeds the bound π/2 (the start
    is then clipped by the optimiser). The point is projected radially onto the surface.

    Args:
        Z: rotation local → global, shape (3, 3).
        point: local point, shape (3,), length.
        axes: semi-axes (3,), length.

    Returns:
        y, shape (6,).
    """
    a = validate_axes(axes)
    x = np.asarray(point, dtype=float)
    x = x / np.sqrt(np.sum((x / a) ** 2))
    Z, x = _proper_octant(np.asarray(Z, dtype=float), x)
    phi, theta, psi = kinematics.euler_angles(Z)
    return np.array([np.mod(phi, 2.0 * np.pi), theta, np.mod(psi, 2.0 * np.pi), *x])


def _default_starts(a, n_starts, in_plane):
    """Thesis start, then golden-ratio spread angles; X alternately near the tip and spread."""
    x_tip = np.array([0.975 * a[0], 0.15 * a[1], 0.15 * a[2]])  # (5.85, 0.15, 0.15) for (6, 1, 1)
    starts = [np.array([0.0, -0.5 * np.pi, 0.0, *x_tip])]
    for k in range(1, n_starts):
        t = np.mod(k * _GOLDEN * np.array([1.0, 2.0, 3.0, 5.0, 7.0]), 1.0)
        phi, psi = 2.0 * np.pi * t[0], 2.0 * np.pi * t[2]
        theta = -0.5 * np.pi if in_plane else np.pi * (t[1] - 0.5)
        if k % 2:
            x = x_tip
        else:  # octant direction (cos u, sin u cos v, sin u sin v) scaled onto the surface
            u, w = 0.5 * np.pi * t[3], 0.5 * np.pi * t[4]
            d = np.array([np.cos(u), np.sin(u) * np.cos(w), np.sin(u) * np.sin(w)])
            x = d / np.sqrt(np.sum((d / a) ** 2))
        starts.append(np.array([phi, theta, psi, *x]))
    return starts


def minimise_pressure(L, axes, *, in_plane=False, viscosity=1.0, integral_upper=np.inf,
                      starts=None, n_starts=6, gtol=1e-10, xtol=1e-12, barrier_tol=1e-10,
                      initial_barrier=1e-3, maxiter=500, polish=True):
    """Minimise Jeffery's surface pressure over surface point X and orientation Θ (spec 05 §4).

    ``scipy.optimize.minimize(method="trust-constr")`` on ``p̄(X, Θ)`` with the exact gradient
    and Hessian (:func:`pressure_objective`), the surface equality (5.20) (and θ = −π/2
    in-plane), the bounds of spec §4, and several starts (module notes). A local method: for
    a spheroid, :func:`exact_minimum` is the certified global minimum it may miss (oblate
    particles, module notes); :func:`canonical_start` turns a known orientation and point (an
    orbit's best instant, say) into a start.

    Args:
        L: global velocity gradient, shape (3, 3), 1/s.
        axes: semi-axes (a1, a2, a3), shape (3,), length.
        in_plane: keep the axis in the (X2, X3) plane (θ = −π/2).
        viscosity: μ, Pa·s.
        integral_upper: truncation of Jeffery's integrals (units of min a_j²).
        starts: optional starting points, shape (K, 6) = (φ, θ, ψ, X1, X2, X3).
        n_starts: number of default starts when ``starts`` is None (≥ 1).
        gtol: trust-constr gradient tolerance.
        xtol: trust-constr step tolerance.
        barrier_tol: trust-constr barrier tolerance.
        initial_barrier: trust-constr's ``initial_barrier_parameter`` (module notes).
        maxiter: iteration limit per start (a start that reaches it counts as not converged).
        polish: finish the best start with its nearly active bounds as equalities (notes).

    Returns:
        :class:`PressureMinimum` of the best converged start.

    Raises:
        ValueError: bad arguments; RuntimeError: no start converged.
    """
    a = validate_axes(axes)
    L = _check_L(L)
    mu = _check_viscosity(viscosity)
    scale = float(pressure_scale(L, viscosity=mu))
    G = _deviatoric_strain(L)
    W = coefficient_matrix(a, integral_upper=integral_upper)
    if starts is None:
        if int(n_starts) < 1:
            raise ValueError(f"n_starts: expected ≥ 1, found {n_starts!r}")
        starts = _default_starts(a, int(n_starts), in_plane)
    starts = np.atleast_2d(np.asarray(starts, dtype=float))
    if starts.shape[1] != 6 or not np.all(np.isfinite(starts)):
        raise ValueError(f"starts: expected finite shape (K, 6), found {starts.shape}")

    lo = np.array([0.0, -0.5 * np.pi, 0.0, 0.0, 0.0, 0.0])
    hi = np.array([2.0 * np.pi, 0.5 * np.pi, 2.0 * np.pi, *a])
    if in_plane:
        lo[1], hi[1] = -np.inf, np.inf
    bounds = Bounds(lo, hi)
    inv_a2 = 1.0 / a**2

    def surf(y):
        return np.array([np.sum(y[3:] ** 2 * inv_a2) - 1.0])

    def surf_jac(y):
        return np.concatenate([np.zeros(3), 2.0 * y[3:] * inv_a2])[None, :]

    def surf_hess(y, v):
        return np.diag(np.concatenate([np.zeros(3), 2.0 * v[0] * inv_a2]))

    constraints = [NonlinearConstraint(surf, 0.0, 0.0, jac=surf_jac, hess=surf_hess)]
    if in_plane:
        constraints.append(LinearConstraint(np.eye(6)[1:2], -0.5 * np.pi, -0.5 * np.pi))

    cache = {}
    count = [0]

    def evaluate(y):
        key = y.tobytes()
        if key not in cache:
            cache.clear()
            count[0] += 1
            t = _objective(y, G, a, W, mu, integral_upper, derivatives=True)
            cache[key] = (float(t.value) / scale, t.gradient / scale, t.hessian / scale)
        return cache[key]

    span = np.where(np.isfinite(hi - lo), hi - lo, 1.0)
    best, n_conv, failures = None, 0, []
    for y0 in starts:
        y0 = np.clip(y0, lo + 1e-6 * span, hi - 1e-6 * span)
        if in_plane:
            y0[1] = -0.5 * np.pi
        try:
            res = minimize(lambda y: evaluate(y)[0], y0, method="trust-constr",
                           jac=lambda y: evaluate(y)[1], hess=lambda y: evaluate(y)[2],
                           bounds=bounds, constraints=constraints,
                           options={"gtol": gtol, "xtol": xtol, "barrier_tol": barrier_tol,
                                    "initial_barrier_parameter": initial_barrier,
                                    "maxiter": int(maxiter)})
        except ValueError as err:  # an iterate stepped too deep inside the particle (no λ)
            failures.append(f"start {y0.tolist()}: {err}")
            continue
        viol = abs(surf(res.x)[0])
        if res.status in (1, 2) and viol <= _FEASIBILITY_TOL:
            n_conv += 1
            if best is None or res.fun < best.fun:
                best = res
        else:
            failures.append(f"status {res.status} ({res.message}), |h| = {viol:.2e}")
    if best is None:
        raise RuntimeError(
            f"minimise_pressure: none of {len(starts)} trust-constr starts converged: "
            + "; ".join(failures)
        )
    y, fun, nit = best.x, float(best.fun), int(best.nit)
    if polish:
        # active-set polish: bounds within 1e-4 of their range become equalities, and the
        # equality-constrained SQP of trust-constr converges from there without a barrier
        # (X_j = a_j is implied by the surface once the other X are 0: only lower X bounds)
        at_lo = np.isfinite(lo) & (y - lo < 1e-4 * span)
        at_hi = np.isfinite(hi) & (hi - y < 1e-4 * span) & (np.arange(6) < 3)
        active = at_lo | at_hi
        if np.any(active):
            y_s = np.where(at_lo, lo, np.where(at_hi, hi, y))
            fixed = LinearConstraint(np.eye(6)[active], y_s[active], y_s[active])
            try:
                res = minimize(lambda y: evaluate(y)[0], y_s, method="trust-constr",
                               jac=lambda y: evaluate(y)[1], hess=lambda y: evaluate(y)[2],
                               constraints=[*constraints, fixed],
                               options={"gtol": gtol, "xtol": xtol, "maxiter": int(maxiter)})
            except ValueError:
                res = None
            if (res is not None and res.status in (1, 2)
                    and abs(surf(res.x)[0]) <= _FEASIBILITY_TOL
                    and np.all(res.x >= lo - 1e-12 * span) and np.all(res.x <= hi + 1e-12 * span)
                    and res.fun <= fun):
                y, fun, nit = np.clip(res.x, lo, hi), float(res.fun), nit + int(res.nit)
    Z = rotation_matrix_ad(y[0], y[1], y[2])
    return PressureMinimum(
        angles=y[:3].copy(), point=y[3:].copy(), direction=np.asarray(Z)[:, 0],
        pressure=fun * scale, pbar=fun,
        constraint_violation=float(abs(surf(y)[0])), n_iterations=nit,
        n_evaluations=int(count[0]), n_starts=len(starts), n_converged=n_conv,
    )
