# SPDX-License-Identifier: MIT
"""Jeffery's pressure around and on a rigid, torque-free ellipsoid (spec 05 §3).

Field (5.1), (5.22)–(5.24): ``p − p0 = 2μ ϖ·Д`` with the coefficient vector
``ϖ = [A, B, C, F+F', G+G', H+H']`` (B.4) and ``Д = [Ω11, Ω22, Ω33, Ω23, Ω13, Ω12]``, where
(5.47), (5.49), (5.51) give ``Ω_ij = 2Ч_j(λ)δ_ij − 4 P2 q_i q_j / Δ(λ)``, ``q_j = X_j/(a_j²+λ)``,
``1/P2 = Σ q_j²`` and λ(X) is the largest root of ``Σ X_j²/(a_j²+λ) = 1`` (5.5).
Surface (spec §3.3, λ = 0): ``Д = 2 diag(Ч_0) − (4/(a1 a2 a3)) n⊗n`` with n the unit outward
normal, i.e. ``p_s − p0 = 4μ Σ_j Ч_j0 Λ_jj − (8μ/(a1 a2 a3)) n·Λ_s·n``.

Everything is in the particle frame (local x1 = particle axis, semi-axes (a1, a2, a3) = (a, b, b)
for a spheroid) and takes the *local* velocity gradient ``L_loc = Zᵀ L Z`` (5.9).

Choices the spec leaves open, recorded here:

* Torque-free particle: ``Ξ_k − Ψ̇_k = −M_k D_k`` ((5.13)–(5.14), cyclic (i, j, k)), so
  ``F+F' = k1 Γ23`` with ``k1 = [(Ч_2+Ч_3) − (a2²−a3²) M_1 Ч'_1] / (2 Ч'_1 (a2² Ч_2 + a3² Ч_3))``
  and cyclically; the pressure depends on Γ_loc only, and no 0/0 arises for equal axes.
* Only the symmetric, trace-free part of ``L_loc`` enters the pressure (incompressible Jeffery
  theory; the dissertation's code subtracts tr/3, spec 05 §1). The normalising rate
  ``γ̇_c = sqrt(2Γ:Γ)`` of ``p̄ = (p − p0)/(μ γ̇_c)`` (5.126) uses the *full* Γ
  (Table 5.3 STA = SS/√7), see :func:`pressure_scale`.
* Surface extrema (:func:`surface_pressure_extrema`): the first surface term is the same at every
  surface point and the Gauss map of an ellipsoid covers every unit normal once, so the extrema of
  ``n·Λ_s·n`` over the surface are exactly the eigenvalues of the symmetric 3×3 matrix ``Λ_s``.
  This replaces a parametric grid plus local optimisation (which the benchmark keeps as the peer)
  by one batched ``eigh``: exact, and microseconds per instant. Both ±n give the same pressure
  (fore–aft symmetry); the reported point has its first non-zero normal component > 0.
* λ(X) (:func:`ellipsoidal_lambda`), robust for any axis ratios and any distance: with
  ``t = λ + a_min²`` and ``b_j = a_j² − a_min² ≥ 0``, (5.5) reads ``S(t) = Σ X_j²/(b_j + t) = 1``
  (the shift keeps ``a_j² + λ = b_j + t`` exact even where λ → −a_min²). ``S`` is convex and
  decreasing, and ``G = 1/S − 1`` is concave and increasing (a "parallel sum" of the linear
  ``(b_j + t)/X_j²``), so Newton's method on G converges monotonically from any point left of
  the root, and the zero of a tangent of G at *any* t is such a point. The start is the largest
  of ``|X|² − b_max``, ``max_j (X_j² − b_j)`` and the tangent zero at λ = 0 (which is exact to
  first order near the surface). It stops when ``S − 1 ≤ 4ε`` or the step is below one ulp of
  t, i.e. at the rounding floor of (5.5) itself (the old rule, a step relative to a_min², could
  not be met near the tips of a long fibre, where λ is ill-conditioned by a factor a_max²/a_min²:
  "Newton did not converge" at r_e = 30, 44, 45, 100). Measured over 2e5 random points on and
  outside ellipsoids with ratios 1e-3 … 1e3: at most 12 iterations (mean < 1), ``|S − 1| ≤ 6ε``;
  the returned λ must satisfy ``|S − 1| ≤ 16ε`` or a RuntimeError says so. Interior points
  (the optimiser's analytic continuation) are accepted while ``|S − 1| ≤ 1e-8`` in the λ form.
* The field formula is written once (:func:`_laplace_hessian`, :func:`_coefficients`) and runs on
  numpy arrays and on the forward-AD type of :mod:`fenicsvoid.jeffery._taylor`; that is how
  :mod:`fenicsvoid.jeffery.optimise` gets the exact gradient and Hessian.
* Points "on" the surface: ``|Σ X_j²/a_j² − 1| ≤ surface_tol`` (default 1e-9). The field formula
  accepts points down to ``Σ X_j²/a_j² ≥ 1 − surface_tol`` and then uses the (tiny, negative)
  analytic continuation of λ; farther inside it raises.
* ``integral_upper`` (``np.inf`` or e.g. 300) is passed to
  :func:`fenicsvoid.jeffery.integrals.jeffery_integrals` as ``upper`` (units of min a_j²): 300 for
  (6, 1, 1) reproduces the dissertation's Table 5.3 (spec 05 §3.3, erratum 2).

References:
    G. B. Jeffery, Proc. R. Soc. Lond. A 102 (1922) 161–179, doi:10.1098/rspa.1922.0078.
"""

from typing import NamedTuple

import numpy as np

from fenicsvoid.jeffery import _taylor as ad
from fenicsvoid.jeffery.integrals import (
    chi,
    chi_derivatives,
    jeffery_integrals,
    validate_axes,
)

__all__ = [
    "EllipseExtrema",
    "SurfaceExtrema",
    "coefficient_matrix",
    "ellipse_pressure_extrema",
    "ellipse_surface_pressure",
    "ellipsoidal_lambda",
    "field_pressure",
    "pressure_coefficients",
    "pressure_scale",
    "spheroid_tip_pressure",
    "surface_pressure",
    "surface_pressure_extrema",
    "tip_pressure",
]

_SURFACE_TOL = 1e-9
_EPS = np.finfo(float).eps
_LAMBDA_MAXIT = 100
_LAMBDA_STOP = 4  # S − 1 (units of eps) at which λ counts as converged
_LAMBDA_ACCEPT = 16  # accepted |S − 1| (units of eps) of the returned λ on or outside
_LAMBDA_INSIDE = 1e-8  # accepted |S − 1| of the analytic continuation inside (optimiser only)


# --------------------------------------------------------------------------- validation
def _check_gradient(L, d=3, name="L_loc"):
    L = np.asarray(L, dtype=float)
    if L.ndim < 2 or L.shape[-2:] != (d, d):
        raise ValueError(f"{name}: expected shape (..., {d}, {d}), found {L.shape}")
    if not np.all(np.isfinite(L)):
        raise ValueError(f"{name}: expected finite entries")
    return L


def _check_viscosity(mu):
    mu = float(mu)
    if not (mu > 0.0 and np.isfinite(mu)):
        raise ValueError(f"viscosity: expected a positive finite viscosity (Pa·s), found {mu!r}")
    return mu


def _check_points(points, d=3):
    X = np.asarray(points, dtype=float)
    if X.ndim != 2 or X.shape[1] != d:
        raise ValueError(f"points: expected shape (N, {d}), found {X.shape}")
    if not np.all(np.isfinite(X)):
        raise ValueError("points: expected finite coordinates")
    return X


def _strain6(L_loc):
    """(G11, G22, G33, G23, G13, G12) of the symmetric trace-free part of L_loc, (..., 6)."""
    G = 0.5 * (L_loc + np.swapaxes(L_loc, -1, -2))
    G = G - np.trace(G, axis1=-2, axis2=-1)[..., None, None] / 3.0 * np.eye(3)
    return np.stack([G[..., 0, 0], G[..., 1, 1], G[..., 2, 2],
                     G[..., 1, 2], G[..., 0, 2], G[..., 0, 1]], axis=-1)


# --------------------------------------------------------------------------- coefficients
def coefficient_matrix(axes, *, integral_upper=np.inf):
    """Linear map ``ϖ = W g`` from ``g = (Γ11, Γ22, Γ33, Γ23, Γ13, Γ12)`` to ϖ (B.4, (5.22)).

    ``A = [2Ч''_1Γ11 − Ч''_2Γ22 − Ч''_3Γ33]/(6S)``, ``S = Ч''_2Ч''_3 + Ч''_3Ч''_1 + Ч''_1Ч''_2``,
    B and C cyclically; ``F+F' = k_1 Γ23`` etc. for a torque-free particle (module notes).

    Args:
        axes: semi-axes (a1, a2, a3), shape (3,), length.
        integral_upper: truncation of Jeffery's integrals (units of min a_j²; ``np.inf`` exact).

    Returns:
        W, shape (6, 6), length³ (ϖ has units of length³ × Γ).
    """
    a = validate_axes(axes)
    c, c1, c2 = jeffery_integrals(a, 0.0, upper=integral_upper)
    a2 = a**2
    s = c2[1] * c2[2] + c2[2] * c2[0] + c2[0] * c2[1]
    W = np.zeros((6, 6))
    for i in range(3):
        for j in range(3):
            W[i, j] = (2.0 * c2[i] if i == j else -c2[j]) / (6.0 * s)
    for k, (i, j) in enumerate(((1, 2), (2, 0), (0, 1))):
        m_k = (a2[i] - a2[j]) / (a2[i] + a2[j])  # (5.14), cyclic (i, j, k)
        num = (c[i] + c[j]) - (a2[i] - a2[j]) * m_k * c1[k]
        W[3 + k, 3 + k] = num / (2.0 * c1[k] * (a2[i] * c[i] + a2[j] * c[j]))
    return W


def _coefficients(g, W):
    """ϖ_n = Σ_m W_nm g_m for a 6-sequence g of arrays or Taylor numbers (generic)."""
    out = []
    for n in range(6):
        terms = [W[n, m] * g[m] for m in range(6) if W[n, m] != 0.0]
        acc = terms[0]
        for t in terms[1:]:
            acc = acc + t
        out.append(acc)
    return out


def pressure_coefficients(L_loc, axes, *, integral_upper=np.inf):
    """Jeffery's pressure coefficients ``ϖ = [A, B, C, F+F', G+G', H+H']`` (B.4, (5.22)).

    Args:
        L_loc: local velocity gradient (or rate of strain), shape (..., 3, 3), 1/s; only its
            symmetric trace-free part is used (torque-free particle).
        axes: semi-axes (a1, a2, a3), shape (3,), length.
        integral_upper: truncation of Jeffery's integrals (units of min a_j²).

    Returns:
        ϖ, shape (..., 6), length³/s.
    """
    L_loc = _check_gradient(L_loc)
    W = coefficient_matrix(axes, integral_upper=integral_upper)
    return np.einsum("nm,...m->...n", W, _strain6(L_loc))


def pressure_scale(L, *, viscosity=1.0):
    """Pressure scale ``μ γ̇_c``, ``γ̇_c = sqrt(2Γ:Γ)`` of the *full* Γ (5.126; spec 05 §1).

    Divide ``p − p0`` by it to get p̄. Γ:Γ is frame-invariant, so L may be global or local.

    Args:
        L: velocity gradient, shape (..., 3, 3) (or (..., 2, 2)), 1/s.
        viscosity: μ, Pa·s.

    Returns:
        μ γ̇_c, shape (...), Pa.

    Raises:
        ValueError: if γ̇_c = 0 (p̄ undefined).
    """
    L = np.asarray(L, dtype=float)
    if L.ndim < 2 or L.shape[-1] != L.shape[-2]:
        raise ValueError(f"L: expected shape (..., d, d), found {L.shape}")
    mu = _check_viscosity(viscosity)
    G = 0.5 * (L + np.swapaxes(L, -1, -2))
    rate = np.sqrt(2.0 * np.einsum("...ij,...ij->...", G, G))
    if np.any(rate == 0.0):
        raise ValueError("L: the strain rate γ̇_c is zero, so p̄ = (p − p0)/(μ γ̇_c) is undefined")
    return mu * rate


def _rate_scale(L, mu):
    """``μ γ̇_c`` of the full Γ like :func:`pressure_scale`, but 0 (not an error) for γ̇_c = 0."""
    G = 0.5 * (L + np.swapaxes(L, -1, -2))
    return mu * np.sqrt(2.0 * np.einsum("...ij,...ij->...", G, G))


# --------------------------------------------------------------------------- λ(X)
def _lambda_residual(X, lam, a2):
    """``f = Σ X_j²/(a_j²+λ) − 1`` and ``f' = −Σ X_j²/(a_j²+λ)²`` (5.5); generic."""
    f, fp = -1.0, 0.0
    for j in range(3):
        r = X[j] / (a2[j] + lam)
        f = f + X[j] * r
        fp = fp - r * r
    return f, fp


def _lambda_newton_step(X, lam, a2):
    """One Newton step for λ(X) (generic: arrays or Taylor numbers)."""
    f, fp = _lambda_residual(X, lam, a2)
    return lam - f / fp


def _lambda_solve(X, a2):
    """Largest root λ > −min a_j² of (5.5) and the iterations it took; floats, X (..., 3).

    Newton's method on the concave increasing ``G(t) = 1/S(t) − 1`` in the shifted variable
    ``t = λ + a_min²``, with ``S(t) = Σ X_j²/(b_j + t)``, ``b_j = a_j² − a_min² ≥ 0`` (module
    notes), started at the largest of the lower bounds below, so that the iterates increase
    monotonically to the root. Interior points (``Σ X²/a² < 1``) get the analytic continuation
    ``λ ∈ (−a_min², 0)``.

    Returns:
        ``(lam, iterations)``: λ, shape (...), length²; Newton iterations per point, shape (...).

    Raises:
        ValueError: at the centre, for |X|² beyond float64, or for an interior point so deep
            that (5.5) has no root λ > −a_min² (representable in floats).
        RuntimeError: if the iteration does not reach the rounding floor of (5.5).
    """
    X = np.asarray(X, dtype=float)
    shape = X.shape[:-1]
    with np.errstate(over="ignore"):  # reported just below
        x2 = X.reshape(-1, 3) ** 2
        r2 = np.sum(x2, axis=1)
    a2 = np.asarray(a2, dtype=float)
    amin = float(np.min(a2))
    b = a2 - amin  # exactly 0 on the smallest axis (or axes)
    if not np.all(np.isfinite(r2)):
        raise ValueError("points: |X|² overflows float64, so λ(X) ≈ |X|² is not representable")
    if np.any(r2 == 0.0):
        raise ValueError("points: λ is undefined at the centre X = 0")

    def s_and_slope(x2, t):
        q = x2 / (b + t[:, None])
        return np.sum(q, axis=1), np.sum(q / (b + t[:, None]), axis=1)  # S and −dS/dt

    # lower bounds of the root: S(t) ≥ |X|²/(b_max + t) and S(t) ≥ X_j²/(b_j + t) for every j,
    # and the zero of the tangent of the concave G at λ = 0 (from either side of the root)
    s0, d0 = s_and_slope(x2, np.full(r2.shape, amin))
    outside = s0 >= 1.0
    lo = np.maximum.reduce([r2 - np.max(b), np.max(x2 - b, axis=1), amin + s0 * (s0 - 1.0) / d0])
    if np.any(lo <= 0.0):
        # only inside with X_j = 0 on every smallest axis: then S(0+) = Σ_{b_j>0} X_j²/b_j and
        # S(t) ≥ S(0+) b/(b + t) with b the smallest positive b_j
        k = lo <= 0.0
        pos = b > 0.0
        sb = np.sum(x2[k][:, pos] / b[pos], axis=1)
        if np.any(sb <= 1.0):
            raise ValueError("points: no root λ > −min a_j² of (5.5); the point is too deep "
                             "inside the ellipsoid")
        lo[k] = np.min(b[pos]) * (sb - 1.0)
    t = lo
    iterations = np.zeros(r2.shape, dtype=int)
    active = np.arange(r2.size)
    for _ in range(_LAMBDA_MAXIT):
        s, d = s_and_slope(x2[active], t[active])
        step = s * (s - 1.0) / d  # −G/G′ ≥ 0 left of the root
        # at the root up to rounding: S − 1 at its floor, or a step below one ulp of t
        going = (s - 1.0 > _LAMBDA_STOP * _EPS) & (step > _EPS * t[active])
        active = active[going]
        if active.size == 0:
            break
        t[active] = t[active] + step[going]
        iterations[active] += 1
    else:
        raise RuntimeError(
            f"ellipsoidal_lambda: Newton did not reach the rounding floor of (5.5) in "
            f"{_LAMBDA_MAXIT} iterations at {active.size} point(s), e.g. X = "
            f"{X.reshape(-1, 3)[active[0]].tolist()} with a² = {a2.tolist()}; this is a bug: "
            "report the point"
        )
    lam = t - amin
    valid = lam > -amin
    resid = np.full(r2.shape, np.inf)
    resid[valid] = np.abs(np.sum(x2[valid] / (a2 + lam[valid, None]), axis=1) - 1.0)
    # inside, a_min² + λ = t loses the digits of a_min² once t ≪ a_min² (near a pole of the
    # smallest axis): the continuation is accepted while (5.5) still holds to 1e-8
    if np.any(~outside & (resid > _LAMBDA_INSIDE)):
        raise ValueError("points: the root λ of (5.5) is too close to −min a_j² to represent; "
                         "the point is too deep inside the ellipsoid")
    bad = outside & (resid > _LAMBDA_ACCEPT * _EPS)
    if np.any(bad):
        k = int(np.flatnonzero(bad)[0])
        raise RuntimeError(
            f"ellipsoidal_lambda: residual {resid[k]:.3e} of (5.5) above {_LAMBDA_ACCEPT}·eps at "
            f"X = {X.reshape(-1, 3)[k].tolist()} with a² = {a2.tolist()}; this is a bug: report "
            "the point"
        )
    return lam.reshape(shape), iterations.reshape(shape)


def _lambda_root(X, a2):
    """λ of :func:`_lambda_solve` only (floats, X shape (..., 3); interior points allowed)."""
    return _lambda_solve(X, a2)[0]


def ellipsoidal_lambda(points, axes, *, surface_tol=_SURFACE_TOL):
    """Ellipsoidal coordinate λ(X) ≥ 0: largest root of ``Σ X_j²/(a_j²+λ) = 1`` (5.5).

    Solved to the rounding floor of (5.5) for any axis ratios and distances (module notes).
    Limits (tests): ``λ = 0`` on the surface and ``λ P ≈ 1 − 1/s²`` for ``X = s X_s`` near it
    (``P = Σ X_s,j²/a_j⁴``); far away, with ``R = |X|``, ``w_j = X_j²/R²``,
    ``m = Σ w_j a_j²`` and ``μ_k = Σ w_j (a_j² − m)^k``,
    ``λ = R² − m + μ2/R² − μ3/R⁴ + (μ4 − 2μ2²)/R⁶ + O(R⁻⁸)``; a sphere gives ``λ = R² − a²``.

    Args:
        points: local coordinates X, shape (N, 3), length; on or outside the ellipsoid.
        axes: semi-axes (3,), length.
        surface_tol: points with ``Σ X²/a² ≥ 1 − surface_tol`` count as on the surface.

    Returns:
        λ, shape (N,), length² (≥ −surface_tol·a_max² on the surface).

    Raises:
        ValueError: for a point inside the ellipsoid, at the centre, or beyond float64.
        RuntimeError: if the root is not found to the rounding floor (a bug).
    """
    a = validate_axes(axes)
    X = _check_points(points)
    _check_outside(X, a, surface_tol)
    return _lambda_root(X, a**2)


def _check_outside(X, a, surface_tol):
    with np.errstate(over="ignore"):  # an overflow counts as outside; λ then refuses it
        s = np.sum((X / a) ** 2, axis=-1)
    if np.any(s < 1.0 - surface_tol):
        k = int(np.argmin(s))
        raise ValueError(
            f"points: the field formula needs λ(X) ≥ 0 (on or outside the ellipsoid); point {k} "
            f"{X[k].tolist()} is inside (Σ X²/a² = {s[k]:.6g})"
        )
    return s


# --------------------------------------------------------------------------- field formula
def _laplace_hessian(X, lam, chi_lam, a2):
    """``Д = [Ω11, Ω22, Ω33, Ω23, Ω13, Ω12]`` (5.23)–(5.24) via (5.47), (5.49), (5.51).

    Generic: ``X`` (3 components), ``lam`` and ``chi_lam`` (3 components, ``Ч_j(λ)``) may be
    numpy arrays or Taylor numbers. ``∂_jλ = 2 P2 q_j`` with ``q_j = X_j/(a_j²+λ)`` (5.49), so the
    second term of (5.51) is ``∂_iλ ∂_jλ/(P2 Δ) = 4 P2 q_i q_j / Δ``.
    """
    d = [a2[j] + lam for j in range(3)]
    q = [X[j] / d[j] for j in range(3)]
    inv_p2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2]  # 1/P^(2) (5.47)
    w = 4.0 / (inv_p2 * ad.sqrt(d[0] * d[1] * d[2]))  # 4 P2/Δ, Δ from (5.4)
    return (2.0 * chi_lam[0] - w * (q[0] * q[0]), 2.0 * chi_lam[1] - w * (q[1] * q[1]),
            2.0 * chi_lam[2] - w * (q[2] * q[2]), -w * (q[1] * q[2]), -w * (q[0] * q[2]),
            -w * (q[0] * q[1]))


def _chi_of_lambda(lam, a, integral_upper):
    """``Ч_j(λ)`` as 3 components, Taylor-aware through the chain rule (closed-form dЧ/dλ)."""
    lv = ad.value(lam)
    c = chi(a, lv, upper=integral_upper)
    if not isinstance(lam, ad.Taylor):
        return [c[..., j] for j in range(3)]
    d1, d2 = chi_derivatives(a, lv)
    return [ad.apply(lam, c[..., j], d1[..., j], d2[..., j]) for j in range(3)]


def _pressure_kernel(varpi, dh, mu):
    """``p − p0 = 2μ Σ_n ϖ_n Д_n`` (5.1), (5.22); generic."""
    acc = varpi[0] * dh[0]
    for n in range(1, 6):
        acc = acc + varpi[n] * dh[n]
    return 2.0 * mu * acc


def field_pressure(points, L_loc, axes, *, viscosity=1.0, integral_upper=np.inf,
                   surface_tol=_SURFACE_TOL):
    """Jeffery's pressure ``p − p0`` at points on or outside the ellipsoid (5.1), (5.51).

    Args:
        points: local coordinates X, shape (N, 3), length, with λ(X) ≥ 0.
        L_loc: local velocity gradient, shape (..., 3, 3), 1/s (symmetric trace-free part used).
        axes: semi-axes (a1, a2, a3), shape (3,), length.
        viscosity: μ, Pa·s.
        integral_upper: truncation of Jeffery's integrals (units of min a_j²; ``np.inf`` exact).
        surface_tol: tolerance of the "on the surface" test.

    Returns:
        p − p0, shape (..., N), Pa (for μ in Pa·s and L in 1/s).

    Raises:
        ValueError: bad shapes, a point inside the ellipsoid, or λ beyond the truncation.
    """
    a = validate_axes(axes)
    X = _check_points(points)
    L_loc = _check_gradient(L_loc)
    mu = _check_viscosity(viscosity)
    _check_outside(X, a, surface_tol)
    a2 = a**2
    lam = _lambda_root(X, a2)
    comps = [X[:, j] for j in range(3)]
    dh = np.stack(_laplace_hessian(comps, lam, _chi_of_lambda(lam, a, integral_upper), a2),
                  axis=-1)  # (N, 6)
    varpi = pressure_coefficients(L_loc, a, integral_upper=integral_upper)  # (..., 6)
    return 2.0 * mu * (varpi @ dh.T)


# --------------------------------------------------------------------------- surface formula
def _surface_normals(X, a, surface_tol):
    s = np.sum((X / a) ** 2, axis=-1)
    if np.any(np.abs(s - 1.0) > surface_tol):
        k = int(np.argmax(np.abs(s - 1.0)))
        raise ValueError(
            f"points: expected points on the ellipsoid surface (|Σ X²/a² − 1| ≤ {surface_tol:g}); "
            f"point {k} {X[k].tolist()} has Σ X²/a² = {s[k]:.12g}"
        )
    q = X / a**2
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def _surface_parts(L_loc, a, mu, integral_upper):
    """Constant term ``4μ Σ Ч_j0 Λ_jj`` (...,) and ``Λ_s`` (..., 3, 3) of the surface formula."""
    c0 = jeffery_integrals(a, 0.0, upper=integral_upper).chi
    varpi = pressure_coefficients(L_loc, a, integral_upper=integral_upper)
    const = 4.0 * mu * np.einsum("j,...j->...", c0, varpi[..., :3])
    lam_s = np.empty(varpi.shape[:-1] + (3, 3))
    for j in range(3):
        lam_s[..., j, j] = varpi[..., j]
    lam_s[..., 1, 2] = lam_s[..., 2, 1] = 0.5 * varpi[..., 3]
    lam_s[..., 0, 2] = lam_s[..., 2, 0] = 0.5 * varpi[..., 4]
    lam_s[..., 0, 1] = lam_s[..., 1, 0] = 0.5 * varpi[..., 5]
    return const, lam_s


def surface_pressure(points, L_loc, axes, *, viscosity=1.0, integral_upper=np.inf,
                     surface_tol=_SURFACE_TOL):
    """Jeffery's surface pressure ``p_s − p0`` (spec 05 §3.3).

    ``p_s − p0 = 4μ Σ_j Ч_j0 Λ_jj − (8μ/(a1 a2 a3)) n·Λ_s·n``, n the unit outward normal. It is the
    field formula at λ = 0, without the root solve: N points × M instants cost one (M, 6)×(6, N)
    product.

    Args:
        points: local surface points X, shape (N, 3), length (``Σ X²/a² = 1``).
        L_loc: local velocity gradient, shape (..., 3, 3), 1/s (symmetric trace-free part used).
        axes: semi-axes (3,), length.
        viscosity: μ, Pa·s.
        integral_upper: truncation of Jeffery's integrals (units of min a_j²).
        surface_tol: tolerance of the surface test.

    Returns:
        p_s − p0, shape (..., N), Pa.

    Raises:
        ValueError: bad shapes or a point off the surface.
    """
    a = validate_axes(axes)
    X = _check_points(points)
    L_loc = _check_gradient(L_loc)
    mu = _check_viscosity(viscosity)
    n = _surface_normals(X, a, surface_tol)
    c0 = jeffery_integrals(a, 0.0, upper=integral_upper).chi
    nn = np.stack([n[:, 0] ** 2, n[:, 1] ** 2, n[:, 2] ** 2, n[:, 1] * n[:, 2],
                   n[:, 0] * n[:, 2], n[:, 0] * n[:, 1]], axis=-1)
    # Д at λ = 0: 2 diag(Ч_0) − (4/(a1 a2 a3)) n⊗n, in the order of (5.24)
    dh = np.concatenate([2.0 * c0, np.zeros(3)]) - (4.0 / np.prod(a)) * nn
    varpi = pressure_coefficients(L_loc, a, integral_upper=integral_upper)
    return 2.0 * mu * (varpi @ dh.T)


def tip_pressure(L_loc, axes, *, viscosity=1.0, integral_upper=np.inf):
    """Surface pressure at the tips ``X = ±a1 e1`` (n = ±e1), spec 05 §3.3.

    Args:
        L_loc: local velocity gradient, shape (..., 3, 3), 1/s.
        axes: semi-axes (3,), length.
        viscosity: μ, Pa·s.
        integral_upper: truncation (units of min a_j²).

    Returns:
        p_tip − p0, shape (...), Pa.
    """
    a = validate_axes(axes)
    L_loc = _check_gradient(L_loc)
    mu = _check_viscosity(viscosity)
    const, lam_s = _surface_parts(L_loc, a, mu, integral_upper)
    return const - 8.0 * mu / np.prod(a) * lam_s[..., 0, 0]


def spheroid_tip_pressure(L_loc, axes, *, viscosity=1.0):
    """Closed-form tip pressure of a spheroid, ``p_tip − p0 = −2μ(β0/β''0)(p·Γ·p)`` (spec §3.3).

    ``p·Γ·p = Γ_loc,11`` of the trace-free Γ. Exact theory (integrals to ∞) only; for the
    truncated constants use :func:`tip_pressure`.

    Args:
        L_loc: local velocity gradient, shape (..., 3, 3), 1/s.
        axes: semi-axes (a, b, b): the two transverse axes must be equal.
        viscosity: μ, Pa·s.

    Returns:
        p_tip − p0, shape (...), Pa.

    Raises:
        ValueError: if ``axes[1] != axes[2]``.
    """
    a = validate_axes(axes)
    if a[1] != a[2]:
        raise ValueError(f"axes: the closed form needs a spheroid (a, b, b), found {a.tolist()}")
    L_loc = _check_gradient(L_loc)
    mu = _check_viscosity(viscosity)
    ints = jeffery_integrals(a)
    return -2.0 * mu * ints.chi[1] / ints.chi2[1] * _strain6(L_loc)[..., 0]


class SurfaceExtrema(NamedTuple):
    """Extremes of the surface pressure at each instant (:func:`surface_pressure_extrema`).

    Attributes:
        p_min, p_max, p_tip: ``p − p0`` (Pa), shape (...).
        x_min, x_max: local surface points (length), shape (..., 3).
        scale: ``μ γ̇_c`` (Pa), shape (...); ``p̄ = p/scale``. It is 0 for a gradient without
            strain (e.g. the deviator of TA, where p ≡ p0), and then the p̄ properties raise.
    """

    p_min: np.ndarray
    x_min: np.ndarray
    p_max: np.ndarray
    x_max: np.ndarray
    p_tip: np.ndarray
    scale: np.ndarray

    def _normalised(self, p):
        if np.any(self.scale == 0.0):
            raise ValueError("L_loc: the strain rate γ̇_c is zero, so p̄ = (p − p0)/(μ γ̇_c) is "
                             "undefined")
        return p / self.scale

    @property
    def pbar_min(self):
        """Normalised minimum ``(p_min − p0)/(μ γ̇_c)``."""
        return self._normalised(self.p_min)

    @property
    def pbar_max(self):
        """Normalised maximum."""
        return self._normalised(self.p_max)

    @property
    def pbar_tip(self):
        """Normalised tip pressure."""
        return self._normalised(self.p_tip)


def _point_from_normal(n, a):
    """Surface point with outward normal n: ``X_j = a_j² n_j / sqrt(Σ a_k² n_k²)``; sign fixed."""
    first = np.argmax(np.abs(n) > 1e-12, axis=-1)
    sign = np.sign(np.take_along_axis(n, first[..., None], axis=-1))
    n = n * np.where(sign == 0.0, 1.0, sign)
    return a**2 * n / np.sqrt(np.sum((a * n) ** 2, axis=-1, keepdims=True))


def surface_pressure_extrema(L_loc, axes, *, viscosity=1.0, integral_upper=np.inf):
    """Minimum, maximum and tip value of the surface pressure, for a batch of instants.

    Exact: the extrema of ``n·Λ_s·n`` over unit normals are the eigenvalues of ``Λ_s`` (module
    notes), so ``p_min = c − (8μ/(a1a2a3)) λ_max(Λ_s)`` at the point whose normal is the
    eigenvector. One batched 3×3 ``eigh`` per call.

    Args:
        L_loc: local velocity gradients, shape (..., 3, 3), 1/s (e.g. one per time step).
        axes: semi-axes (3,), length.
        viscosity: μ, Pa·s.
        integral_upper: truncation (units of min a_j²).

    Returns:
        :class:`SurfaceExtrema`; ``scale`` uses the full Γ of ``L_loc``.
    """
    a = validate_axes(axes)
    L_loc = _check_gradient(L_loc)
    mu = _check_viscosity(viscosity)
    const, lam_s = _surface_parts(L_loc, a, mu, integral_upper)
    w, v = np.linalg.eigh(lam_s)
    k = 8.0 * mu / np.prod(a)
    return SurfaceExtrema(
        p_min=const - k * w[..., 2], x_min=_point_from_normal(v[..., :, 2], a),
        p_max=const - k * w[..., 0], x_max=_point_from_normal(v[..., :, 0], a),
        p_tip=const - k * lam_s[..., 0, 0], scale=_rate_scale(L_loc, mu),
    )


# --------------------------------------------------------------------------- 2D ellipse
def _check_axes2(axes):
    a = np.asarray(axes, dtype=float)
    if a.shape != (2,) or not np.all(np.isfinite(a)) or np.any(a <= 0.0):
        raise ValueError(
            "axes: expected two positive finite semi-axes (a, b), "
            f"found {np.asarray(axes).tolist()}"
        )
    return a


def _ellipse_form(L_loc, a):
    """Constant c (...) and form Q (..., 2, 2) with ``p − p0 = μ(c − nᵀQn)`` (spec §3.6)."""
    G = 0.5 * (L_loc + np.swapaxes(L_loc, -1, -2))
    G = G - 0.5 * np.trace(G, axis1=-2, axis2=-1)[..., None, None] * np.eye(2)
    aa, bb = a
    g11, g12 = G[..., 0, 0], G[..., 0, 1]
    c = g11 * (bb**2 - aa**2) / (aa * bb)
    Q = np.empty(G.shape)
    Q[..., 0, 0] = g11 * (aa + bb) ** 2 / (aa * bb)
    Q[..., 1, 1] = -Q[..., 0, 0]
    Q[..., 0, 1] = Q[..., 1, 0] = 2.0 * g12 * (aa + bb) ** 2 / (aa**2 + bb**2)
    return c, Q


def ellipse_surface_pressure(points, L_loc, axes, *, viscosity=1.0, surface_tol=_SURFACE_TOL):
    """Surface pressure of a torque-free ellipse in a 2D linear flow (spec 05 §3.6, (B.6)–(B.14)).

    ``p − p0 = μ{Γ11[(b²−a²) − (a+b)²(n1²−n2²)]/(ab) − 4Γ12 (a+b)² n1 n2/(a²+b²)}`` in the local
    frame (axis along y1), Γ the trace-free part of sym(L_loc). Circle: ``−4μ n·Γ·n``.

    Args:
        points: local surface points, shape (N, 2), length (``(y1/a)² + (y2/b)² = 1``).
        L_loc: local 2D velocity gradient, shape (..., 2, 2), 1/s.
        axes: semi-axes (a, b), length.
        viscosity: μ, Pa·s.
        surface_tol: tolerance of the surface test.

    Returns:
        p − p0, shape (..., N), Pa.
    """
    a = _check_axes2(axes)
    X = _check_points(points, d=2)
    L_loc = _check_gradient(L_loc, d=2)
    mu = _check_viscosity(viscosity)
    s = np.sum((X / a) ** 2, axis=-1)
    if np.any(np.abs(s - 1.0) > surface_tol):
        k = int(np.argmax(np.abs(s - 1.0)))
        raise ValueError(
            f"points: point {k} {X[k].tolist()} is not on the ellipse (Σ = {s[k]:.12g})"
        )
    q = X / a**2
    n = q / np.linalg.norm(q, axis=-1, keepdims=True)
    c, Q = _ellipse_form(L_loc, a)
    return mu * (c[..., None] - np.einsum("ni,...ij,nj->...n", n, Q, n))


class EllipseExtrema(NamedTuple):
    """Extremes of the 2D surface pressure (:func:`ellipse_pressure_extrema`).

    Attributes:
        p_min, p_max, p_tip: ``p − p0`` (Pa), shape (...).
        x_min, x_max: local surface points (length), shape (..., 2).
        scale: ``μ γ̇_c`` (Pa) of the full 2D Γ; ``p̄ = p/scale`` (0 for a gradient without
            strain, where p ≡ p0).
    """

    p_min: np.ndarray
    x_min: np.ndarray
    p_max: np.ndarray
    x_max: np.ndarray
    p_tip: np.ndarray
    scale: np.ndarray


def ellipse_pressure_extrema(L_loc, axes, *, viscosity=1.0):
    """Minimum, maximum and tip surface pressure of the 2D ellipse (spec §3.6), batched.

    Args:
        L_loc: local 2D velocity gradients, shape (..., 2, 2), 1/s.
        axes: semi-axes (a, b), length.
        viscosity: μ, Pa·s.

    Returns:
        :class:`EllipseExtrema`.
    """
    a = _check_axes2(axes)
    L_loc = _check_gradient(L_loc, d=2)
    mu = _check_viscosity(viscosity)
    c, Q = _ellipse_form(L_loc, a)
    w, v = np.linalg.eigh(Q)
    return EllipseExtrema(
        p_min=mu * (c - w[..., 1]), x_min=_point_from_normal(v[..., :, 1], a),
        p_max=mu * (c - w[..., 0]), x_max=_point_from_normal(v[..., :, 0], a),
        p_tip=mu * (c - Q[..., 0, 0]), scale=_rate_scale(L_loc, mu),
    )
