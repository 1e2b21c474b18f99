# SPDX-License-Identifier: MIT
"""Jeffery's elliptic integrals Ч_j, Ч'_j, Ч''_j of an ellipsoid (spec 05 §3.2, (B.5)).

For semi-axes ``(a1, a2, a3)``, ``x_j = a_j² + λ`` and ``Δ(s)² = Π_k (a_k² + s)``::

    Ч_j(λ)   = ∫_λ^U ds / ((a_j² + s) Δ(s))         (Jeffery's α, β, γ)
    Ч'_j(λ)  = ∫_λ^U (a_j² + s) / Δ(s)³ ds           (α', β', γ')
    Ч''_j(λ) = ∫_λ^U s (a_j² + s) / Δ(s)³ ds          (α'', β'', γ'')

with ``U = ∞`` (exact theory) or a finite truncation (the dissertation's code, spec 05 §3.3).
``Ч'_1 = ∫ ds/((a2²+s)(a3²+s)Δ)`` is the form in Jeffery (1922).

Evaluation (choices the spec leaves open):

* ``Ч_j`` for every shape and every λ through Carlson's symmetric integral,
  ``Ч_j(λ) = (2/3) R_D(x_k, x_l, x_j)`` (``scipy.special.elliprd``); it is exact for λ > 0 too,
  because shifting λ only shifts the squared semi-axes. For a prolate spheroid with
  ``|x_d/x_e − 1| > 0.25`` the spec's closed form with ``N_a = (1−e²)/e³ (artanh e − e)`` is used
  instead (spec §3.2), with ``artanh e = arccosh(a_d/a_e)`` so that large aspect ratios keep
  full precision; Carlson is its independent check in the tests.
* ``Ч'_j, Ч''_j`` of a triaxial ellipsoid from Jeffery's partial fractions
  ``Ч'_j = (Ч_l − Ч_k)/(x_k − x_l)``, ``Ч''_j = (x_k Ч_k − x_l Ч_l)/(x_k − x_l)``; these lose
  ``log10(1/δ)`` digits when two axes differ by a relative ``δ``, so when ``0 < δ < 1e-3`` the
  constants are integrated by ``scipy.integrate.quad`` instead.
* Spheroids (two equal axes ``x_e``, a distinct one ``x_d``; any axis may be the distinct one):
  ``Ч_e = (2/Δ − Ч_d)/2`` from the identity below (prolate and near-sphere; for an oblate
  spheroid with ``x_d/x_e < 0.75``, where Ч_d ≈ 2/Δ and the identity cancels — 2e-14 at
  r_e = 1e-3 — Carlson's ``Ч_e = (2/3) R_D(x_d, x_e, x_e)`` instead), and the closed forms
  ``Ч'_e = (Ч_d − Ч_e)/(x_e − x_d)``,
  ``Ч''_e = (x_e Ч_e − x_d Ч_d)/(x_e − x_d)``,
  ``Ч'_d = (√x_d / x_e² − 1.5 Ч_e)/(2(x_d − x_e))`` (integration by parts, = the spec's α'_0) and
  ``Ч''_d = Ч_e − x_e Ч'_d``. Near the sphere (``|ε| = |x_d/x_e − 1| ≤ 0.25``), where these
  cancel, the binomial series ``∫_0^∞ (1+u)^−q (1+u+ε)^−p du = Σ_k C(−p,k) ε^k/(p+q+k−1)`` is
  summed to 48 terms (error < 0.25^48 ≈ 1e-29); at ε = 0 it is the sphere
  ``(2/3, 2/5, 4/15)·(a²)^(−3/2, −5/2, −3/2)``.
* Truncation: ``upper`` is given **in units of the smallest squared semi-axis**, i.e.
  ``U = upper · min_j a_j²``, so the truncated pressure stays size-independent like the exact
  one. ``upper = 300`` with ``(6, 1, 1)`` is the dissertation's ``Rinf = 50·max(a) = 300``
  (units b = 1); :func:`thesis_upper` gives that rule, ``50 a_max / a_min``, for any axes. A
  truncated integral is evaluated exactly as ``F(λ) − F(U)`` (``F`` the integral to ∞), since
  ``∫_λ^U = ∫_λ^∞ − ∫_U^∞``; ``method="quad"`` integrates it directly instead.
* λ may be negative down to (not including) ``−min a_j²``: that is the analytic continuation used
  for points just inside the ellipsoid by the optimiser (spec 05 §4; the dissertation's start
  point X0 = (5.85, 0.15, 0.15) is inside). Physical fields need λ ≥ 0.

Identities (tests): ``Σ_j Ч_j(0) = 2/(a1 a2 a3)`` (because ``Σ_j 1/(x_j+s) = 2 Δ'/Δ``);
``dЧ_j/dλ = −1/((a_j² + λ) Δ(λ))`` (Leibniz, (5.44)–(5.46)).

References:
    G. B. Jeffery, Proc. R. Soc. Lond. A 102 (1922) 161–179, doi:10.1098/rspa.1922.0078.
    B. C. Carlson, Numer. Algorithms 10 (1995) 13–26, doi:10.1007/BF02198293.
"""

from typing import NamedTuple

import numpy as np
from scipy.integrate import quad
from scipy.special import elliprd

__all__ = [
    "JefferyIntegrals",
    "chi",
    "chi_derivatives",
    "delta",
    "jeffery_integrals",
    "thesis_upper",
    "validate_axes",
]

_SERIES_EPS = 0.25  # |x_d/x_e − 1| at or below which the spheroid series is used
_SERIES_TERMS = 48
_NEAR_EQUAL = 1e-3  # relative axis difference below which triaxial partial fractions → quad
_QUAD_EPSREL = 1e-12


class JefferyIntegrals(NamedTuple):
    """Jeffery's integrals at one or more lower limits λ (B.5).

    Attributes:
        chi: ``Ч_j(λ)``, shape (..., 3), length^-3.
        chi1: ``Ч'_j(λ)``, shape (..., 3), length^-5.
        chi2: ``Ч''_j(λ)``, shape (..., 3), length^-3.
    """

    chi: np.ndarray
    chi1: np.ndarray
    chi2: np.ndarray


def validate_axes(axes):
    """Check and return semi-axes as a float array of shape (3,).

    Args:
        axes: semi-axes (a1, a2, a3), length units, all > 0 and finite.

    Raises:
        ValueError: if ``axes`` is not three positive finite numbers.
    """
    a = np.asarray(axes, dtype=float)
    if a.shape != (3,) or not np.all(np.isfinite(a)) or np.any(a <= 0.0):
        raise ValueError(
            f"axes: expected three positive finite semi-axes, found {np.asarray(axes).tolist()}"
        )
    return a


def thesis_upper(axes):
    """Truncation of the dissertation's code, ``Rinf = 50·max(a)`` in units of the minor axis.

    Returns ``upper`` for :func:`jeffery_integrals` (in units of ``min a_j²``): 300 for (6, 1, 1).

    Args:
        axes: semi-axes (3,), length.
    """
    a = validate_axes(axes)
    return 50.0 * a.max() / a.min()


def _check_upper(a, upper):
    upper = float(upper)
    if not upper > 0.0:
        raise ValueError(
            f"upper: expected a positive truncation (units of min a²) or inf, found {upper!r}"
        )
    return upper * np.min(a) ** 2  # absolute λ limit (inf stays inf)


def _check_lam(a, lam):
    lam = np.asarray(lam, dtype=float)
    if not np.all(np.isfinite(lam)) or np.any(lam <= -np.min(a) ** 2):
        raise ValueError(
            f"lam: expected finite λ > −min(a_j²) = {-np.min(a) ** 2:g}, found min {np.min(lam)!r}"
        )
    return lam


def delta(axes, lam):
    """``Δ(λ) = sqrt(Π_j (a_j² + λ))`` (5.4).

    Args:
        axes: semi-axes (3,), length.
        lam: λ, shape (...), length².

    Returns:
        Δ, shape (...), length³.
    """
    a = validate_axes(axes)
    lam = _check_lam(a, lam)
    return np.sqrt(np.prod(a**2 + lam[..., None], axis=-1))


# --------------------------------------------------------------------------- kernels
def _carlson_chi(x):
    """``Ч_j = (2/3) R_D(x_k, x_l, x_j)`` for squared (shifted) axes x (..., 3), to ∞."""
    return (2.0 / 3.0) * np.stack(
        [elliprd(x[..., 1], x[..., 2], x[..., 0]),
         elliprd(x[..., 2], x[..., 0], x[..., 1]),
         elliprd(x[..., 0], x[..., 1], x[..., 2])], axis=-1)


def _spheroid_pattern(a):
    """(distinct index, equal pair) if exactly two or three axes are equal, else None."""
    for d in range(3):
        e = [k for k in range(3) if k != d]
        if a[e[0]] == a[e[1]]:
            return d, e
    return None


def _binom_series(p):
    """Coefficients C(−p, k), k = 0 … _SERIES_TERMS−1."""
    k = np.arange(_SERIES_TERMS)
    c = np.ones(_SERIES_TERMS)
    c[1:] = np.cumprod((-p - k[:-1]) / (k[:-1] + 1.0))
    return c


def _spheroid_to_infinity(xd, xe):
    """Ч, Ч', Ч'' to ∞ for a spheroid with squared (shifted) axes x_d (distinct), x_e (pair).

    Args:
        xd: squared (shifted) distinct axis, shape (...).
        xe: squared (shifted) equal pair of axes, same shape.

    Returns:
        (chi_d, chi_e, chi1_d, chi1_e, chi2_d, chi2_e), each shape (...).
    """
    eps = xd / xe - 1.0
    series = np.abs(eps) <= _SERIES_EPS
    # Ч_d, Ч_e: spec closed form for prolate (away from the sphere), Carlson otherwise
    chi_d = (2.0 / 3.0) * elliprd(xe, xe, xd)
    prolate = (eps > _SERIES_EPS)
    if np.any(prolate):
        xdp, xep = xd[prolate], xe[prolate]
        r = np.sqrt(xdp / xep)  # aspect ratio; artanh e = arccosh r avoids 1 − e → 0
        e = np.sqrt(1.0 - xep / xdp)
        na = (xep / xdp) / e**3 * (np.arccosh(r) - e)
        chi_d[prolate] = 2.0 * na / (np.sqrt(xdp) * xep)
    chi_e = 0.5 * (2.0 / (np.sqrt(xd) * xe) - chi_d)  # Σ_j Ч_j = 2/Δ
    oblate = eps < -_SERIES_EPS
    if np.any(oblate):  # there Ч_d ≈ 2/Δ: the identity cancels, so Carlson directly
        chi_e[oblate] = (2.0 / 3.0) * elliprd(xd[oblate], xe[oblate], xe[oblate])
    # closed forms (valid away from the sphere)
    with np.errstate(divide="ignore", invalid="ignore"):
        chi1_e = (chi_d - chi_e) / (xe - xd)
        chi2_e = (xe * chi_e - xd * chi_d) / (xe - xd)
        chi1_d = (np.sqrt(xd) / xe**2 - 1.5 * chi_e) / (2.0 * (xd - xe))
    chi2_d = chi_e - xe * chi1_d
    if np.any(series):
        es, xs = eps[series], xe[series]
        pw = es[..., None] ** np.arange(_SERIES_TERMS)
        k = np.arange(_SERIES_TERMS)
        c_half, c_3half = _binom_series(0.5), _binom_series(1.5)
        w1 = 1.0 / (k + 2.5)
        w2 = 1.0 / (k + 1.5) - 1.0 / (k + 2.5)
        chi1_d[series] = xs**-2.5 * (pw @ (c_half * w1))
        chi1_e[series] = xs**-2.5 * (pw @ (c_3half * w1))
        chi2_d[series] = xs**-1.5 * (pw @ (c_half * w2))
        chi2_e[series] = xs**-1.5 * (pw @ (c_3half * w2))
    return chi_d, chi_e, chi1_d, chi1_e, chi2_d, chi2_e


def _closed_to_infinity(a, lam):
    """Ч, Ч', Ч'' from λ to ∞ in closed form / Carlson; shapes (..., 3). None if near-equal."""
    x = a**2 + lam[..., None]
    pattern = _spheroid_pattern(a)
    if pattern is not None:
        d, (e1, e2) = pattern
        cd, ce, c1d, c1e, c2d, c2e = (
            r.reshape(lam.shape) for r in _spheroid_to_infinity(
                x[..., d].ravel().copy(), x[..., e1].ravel().copy()))
        out = [np.empty(x.shape) for _ in range(3)]
        for arr, vd, ve in zip(out, (cd, c1d, c2d), (ce, c1e, c2e), strict=True):
            arr[..., d] = vd
            arr[..., e1] = ve
            arr[..., e2] = ve
        chi0, chi1_0, chi2_0 = out
    else:
        amax = np.max(a**2)
        for j in range(3):
            k, l_ = (j + 1) % 3, (j + 2) % 3
            if abs(a[k] ** 2 - a[l_] ** 2) < _NEAR_EQUAL * amax:
                return None
        chi0 = _carlson_chi(x)
        chi1_0 = np.empty_like(chi0)
        chi2_0 = np.empty_like(chi0)
        for j in range(3):
            k, l_ = (j + 1) % 3, (j + 2) % 3
            dx = x[..., k] - x[..., l_]
            chi1_0[..., j] = (chi0[..., l_] - chi0[..., k]) / dx
            chi2_0[..., j] = (x[..., k] * chi0[..., k] - x[..., l_] * chi0[..., l_]) / dx
    # the lower limit enters Ч'' through the weight s = t + λ (t from 0)
    chi2 = chi2_0 + lam[..., None] * chi1_0
    return JefferyIntegrals(chi0, chi1_0, chi2)


def _quad_integrals(a, lam, u):
    """Ч, Ч', Ч'' on [λ, U] by adaptive quadrature (epsrel 1e-12), one λ at a time."""
    x = a**2
    flat = lam.ravel()
    out = np.empty((3, flat.size, 3))

    def dlt(s):
        return np.sqrt((x[0] + s) * (x[1] + s) * (x[2] + s))

    for i, lo in enumerate(flat):
        if not u > lo:
            raise ValueError(f"upper: the truncation λ = {u:g} must exceed the lower limit {lo:g}")
        for j in range(3):
            kern = (lambda s, j=j: 1.0 / ((x[j] + s) * dlt(s)),
                    lambda s, j=j: (x[j] + s) / dlt(s) ** 3,
                    lambda s, j=j: s * (x[j] + s) / dlt(s) ** 3)
            for m, f in enumerate(kern):
                val, err = quad(f, lo, u, epsabs=0.0, epsrel=_QUAD_EPSREL, limit=400)
                if not np.isfinite(val) or err > 1e3 * _QUAD_EPSREL * abs(val):
                    raise RuntimeError(
                        f"quad: Jeffery integral {m} (j={j + 1}) did not converge at λ = {lo:g}: "
                        f"value {val!r}, error estimate {err!r}"
                    )
                out[m, i, j] = val
    shp = lam.shape + (3,)
    return JefferyIntegrals(out[0].reshape(shp), out[1].reshape(shp), out[2].reshape(shp))


# --------------------------------------------------------------------------- public API
def jeffery_integrals(axes, lam=0.0, *, upper=np.inf, method="auto"):
    """Jeffery's integrals Ч_j, Ч'_j, Ч''_j at lower limit λ (B.5; spec 05 §3.2–3.3).

    Args:
        axes: semi-axes (a1, a2, a3), shape (3,), length (> 0). The particle axis is a1.
        lam: lower limit λ, shape (...), length²; λ > −min a_j² (λ = 0: the constants Ч_j0).
        upper: truncation of the integrals in units of ``min a_j²`` (``np.inf``: exact;
            ``thesis_upper(axes)``, e.g. 300 for (6, 1, 1): the dissertation's code).
        method: ``"auto"`` (closed forms / Carlson, quadrature only for nearly equal triaxial
            axes) or ``"quad"`` (``scipy.integrate.quad``, epsrel 1e-12, for checks).

    Returns:
        :class:`JefferyIntegrals` with arrays of shape (..., 3).

    Raises:
        ValueError: bad axes, λ ≤ −min a², upper ≤ 0, upper ≤ λ, or unknown method.
    """
    a = validate_axes(axes)
    lam = _check_lam(a, lam)
    u = _check_upper(a, upper)
    if np.isfinite(u) and np.any(lam >= u):
        raise ValueError(f"lam: must be below the truncation U = {u:g}, found max {np.max(lam)!r}")
    if method not in ("auto", "quad"):
        raise ValueError(f"method: expected 'auto' or 'quad', found {method!r}")
    if method == "quad":
        return _quad_integrals(a, lam, u)
    full = _closed_to_infinity(a, lam)
    if full is None:
        return _quad_integrals(a, lam, u)
    if np.isfinite(u):
        tail = _closed_to_infinity(a, np.asarray(u))
        full = JefferyIntegrals(*(f - t for f, t in zip(full, tail, strict=True)))
    return full


def chi(axes, lam, *, upper=np.inf):
    """Jeffery's ``Ч_j(λ)`` only (what the field formula (5.51) needs), vectorised over λ.

    Args:
        axes: semi-axes (3,), length.
        lam: λ, shape (...), length², λ > −min a_j².
        upper: truncation in units of ``min a_j²`` (see :func:`jeffery_integrals`).

    Returns:
        ``Ч_j(λ)``, shape (..., 3), length^-3.
    """
    a = validate_axes(axes)
    lam = _check_lam(a, lam)
    u = _check_upper(a, upper)
    x = a**2 + lam[..., None]
    out = _carlson_chi(x)
    if np.isfinite(u):
        if np.any(lam >= u):
            raise ValueError(
                f"lam: must be below the truncation U = {u:g}, found max {np.max(lam)!r}"
            )
        out = out - _carlson_chi(a**2 + u)
    return out


def chi_derivatives(axes, lam):
    """First and second λ-derivatives of ``Ч_j(λ)`` (Leibniz rule, (5.44)–(5.46)).

    ``dЧ_j/dλ = −1/((a_j²+λ)Δ)`` and ``d²Ч_j/dλ² = [1/(a_j²+λ) + ½ Σ_k 1/(a_k²+λ)] /((a_j²+λ)Δ)``;
    both are independent of the truncation.

    Args:
        axes: semi-axes (3,), length.
        lam: λ, shape (...), length², λ > −min a_j².

    Returns:
        ``(d1, d2)``, each shape (..., 3).
    """
    a = validate_axes(axes)
    lam = _check_lam(a, lam)
    x = a**2 + lam[..., None]
    dl = np.sqrt(np.prod(x, axis=-1))[..., None]
    base = 1.0 / (x * dl)
    return -base, base * (1.0 / x + 0.5 * np.sum(1.0 / x, axis=-1, keepdims=True))
