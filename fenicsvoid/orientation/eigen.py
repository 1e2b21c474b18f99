# SPDX-License-Identifier: MIT
"""Sorted eigen-decomposition of an orientation tensor and its exact derivatives (spec 06 §4).

For the symmetric ``a = Φ diag(Λ) Φᵀ`` (``K = a``, ``M = I``, ``dK = E``, ``dM = 0`` in the
notation of App. C.1) with unit eigenvectors (mass normalisation, Eq. C.14):

* ``dΛ_k = φ_k·E·φ_k`` (Eq. C.9);
* ``dφ_k = Σ_{l≠k} φ_l Ω_lk`` with ``Ω_lk = (φ_l·E·φ_k)/(Λ_k − Λ_l)`` for ``l ≠ k`` and
  ``Ω_kk = 0``, i.e. ``dΦ = ΦΩ``. This is the closed form of Nelson's method (Eqs. C.17–C.19);
  the index order of Ω matters (``Ω_lk``, row = the eigenvector that is added, column = the one
  that is differentiated).

Choices the spec leaves open (recorded here):

* **Order and signs.** ``np.linalg.eigh`` reversed, so ``Λ1 ≥ Λ2 ≥ Λ3`` and ``Φ[..., :, k]`` is
  φ_k (spec §4). Signs are those of LAPACK; every use is even in each φ_k.
* **Degenerate pairs.** A pair ``(k, l)`` is degenerate when ``|Λ_k − Λ_l| < gap_tol`` (default
  :data:`GAP_TOL` = 1e-9, the spec's "~1e-9"). There the eigenvector derivative does not exist
  (it depends on the direction E). :func:`eigen_derivatives` sets ``Ω_lk = Ω_kl = 0`` for such
  pairs — never dividing by the gap, so the result is finite — and reports every point that has
  one in ``degenerate``. The caller must not use ``dphi`` at those points as a derivative: the
  closures replace them by central finite differences and flag them (spec §4,
  :mod:`fenicsvoid.orientation.closures`).
* **E** need not be trace-free: the formulas hold for any symmetric E.
* :func:`inverse_gaps` gives the ``1/(Λ_k − Λ_l)`` table with the degenerate pairs zeroed, shared
  by :func:`eigen_derivatives` and the orthotropic closures, so both treat degeneracy alike.
  Nelson's method itself (``m = argmax|φ_k|``, spec §4) is the independent check in the tests.
"""

from typing import NamedTuple

import numpy as np

__all__ = ["FAST_EIGH_GAP", "GAP_TOL", "EigenDerivative", "eigen_derivatives", "eigenvalue_gap",
           "fast_eigh", "fast_eigvalsh", "fast_smallest_eigenvector", "inverse_gaps", "sorted_eigh"]

#: Eigenvalue gap below which a pair counts as repeated (spec §4, "``|λ_k − λ_l| < ~1e-9``").
GAP_TOL = 1e-9


def _as_square(x, name):
    """Return ``x`` as a float array of shape ``(..., d, d)``, or raise naming ``name``."""
    x = np.asarray(x, dtype=float)
    if x.ndim < 2 or x.shape[-1] != x.shape[-2]:
        raise ValueError(f"{name} must have shape (..., d, d); got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError(f"{name} must be finite; it contains NaN or inf")
    return x


def sorted_eigh(a):
    """Eigenvalues in descending order and the matching unit eigenvectors (spec 06 §4).

    Args:
        a: Symmetric tensors, shape ``(..., d, d)`` (only the lower triangle is read, as by
            ``np.linalg.eigh``).

    Returns:
        ``(lam, phi)``: eigenvalues ``Λ1 ≥ Λ2 ≥ …``, shape ``(..., d)``, and eigenvectors as
        columns, ``phi[..., :, k] = φ_k``, shape ``(..., d, d)``, orthonormal.

    Raises:
        ValueError: If ``a`` is not of shape ``(..., d, d)`` or not finite.
    """
    a = _as_square(a, "a")
    w, v = np.linalg.eigh(a)
    return np.ascontiguousarray(w[..., ::-1]), np.ascontiguousarray(v[..., ::-1])


def eigenvalue_gap(lam):
    """Smallest distance between two eigenvalues of each point.

    Args:
        lam: Eigenvalues sorted in descending order, shape ``(..., d)``.

    Returns:
        ``min_k (Λ_k − Λ_{k+1})``, shape ``(...)``.
    """
    lam = np.asarray(lam, dtype=float)
    return np.min(lam[..., :-1] - lam[..., 1:], axis=-1)


class EigenDerivative(NamedTuple):
    """Directional derivative of the sorted eigen-decomposition along E (App. C.1).

    Attributes:
        dlam: ``dΛ_k = φ_k·E·φ_k``, shape ``(..., d)`` (Eq. C.9).
        omega: ``Ω_lk = φ_l·E·φ_k / (Λ_k − Λ_l)``, ``Ω_kk = 0``, shape ``(..., d, d)``; zero for
            degenerate pairs.
        dphi: ``dΦ = ΦΩ``, shape ``(..., d, d)`` (columns ``dφ_k``).
        degenerate: True where a pair of eigenvalues is closer than ``gap_tol``; there ``omega``
            and ``dphi`` are not derivatives. Shape: the batch shape of ``lam``.
    """

    dlam: np.ndarray
    omega: np.ndarray
    dphi: np.ndarray
    degenerate: np.ndarray


def inverse_gaps(lam, *, gap_tol=GAP_TOL):
    """``1/(Λ_k − Λ_l)`` for every pair, zero where the pair is degenerate (spec §4).

    Args:
        lam: Eigenvalues in descending order, shape ``(..., d)``.
        gap_tol: Eigenvalue gap below which a pair is treated as degenerate.

    Returns:
        ``(inv, degenerate)``: ``inv[..., l, k] = 1/(Λ_k − Λ_l)`` for ``l ≠ k`` with
        ``|Λ_k − Λ_l| ≥ gap_tol`` and 0 otherwise (diagonal included), shape ``(..., d, d)``;
        ``degenerate`` is True where some pair is closer than ``gap_tol``, shape ``(...)``.

    Raises:
        ValueError: If ``gap_tol`` is negative.
    """
    if not gap_tol >= 0.0:
        raise ValueError(f"gap_tol must be ≥ 0; got {gap_tol}")
    lam = np.asarray(lam, dtype=float)
    d = lam.shape[-1]
    diff = lam[..., None, :] - lam[..., :, None]  # diff[l, k] = Λ_k − Λ_l
    off = ~np.eye(d, dtype=bool)
    resolved = (np.abs(diff) >= gap_tol) & off
    inv = np.where(resolved, 1.0 / np.where(resolved, diff, 1.0), 0.0)
    return inv, np.any(~resolved & off, axis=(-2, -1))


def eigen_derivatives(lam, phi, E, *, gap_tol=GAP_TOL):
    """Exact derivatives of sorted eigenvalues and eigenvectors along a direction E (spec §4).

    Args:
        lam: Eigenvalues in descending order, shape ``(..., d)`` (from :func:`sorted_eigh`).
        phi: Unit eigenvectors as columns, shape ``(..., d, d)``.
        E: Symmetric directions, shape ``(..., d, d)``; leading axes broadcast against those of
            ``lam`` (e.g. ``(k, N, d, d)`` for k directions at N points).
        gap_tol: Eigenvalue gap below which a pair is treated as degenerate.

    Returns:
        :class:`EigenDerivative` with the broadcast batch shape (``degenerate`` has the batch
        shape of ``lam``).

    Raises:
        ValueError: If the shapes do not match or ``gap_tol`` is negative.

    Notes:
        With ``Ẽ = ΦᵀEΦ`` (E in the principal frame), ``dΛ_k = Ẽ_kk`` and
        ``Ω_lk = Ẽ_lk/(Λ_k − Λ_l)``: differentiating ``aφ_k = Λ_kφ_k`` and projecting on φ_l gives
        ``(Λ_k − Λ_l) φ_l·dφ_k = φ_l·E·φ_k``, and ``φ_k·dφ_k = 0`` from ``|φ_k| = 1``.
    """
    lam = np.asarray(lam, dtype=float)
    phi = _as_square(phi, "phi")
    E = _as_square(E, "E")
    d = lam.shape[-1]
    if phi.shape[-1] != d or E.shape[-1] != d:
        raise ValueError(
            f"lam, phi and E must share the dimension d; got {lam.shape}, {phi.shape}, {E.shape}"
        )
    inv, degenerate = inverse_gaps(lam, gap_tol=gap_tol)
    et = np.matmul(np.matmul(np.swapaxes(phi, -1, -2), E), phi)  # Ẽ_lk = φ_l·E·φ_k
    dlam = np.diagonal(et, axis1=-2, axis2=-1).copy()
    omega = et * inv
    dphi = np.matmul(phi, omega)
    return EigenDerivative(dlam, omega, dphi, degenerate)


#: Relative eigenvalue gap below which :func:`fast_eigvalsh`/:func:`fast_eigh` hand a point to
#: LAPACK. Above it the closed-form eigenvalues are accurate to ~1e-13 and the cross-product
#: eigenvectors to ~1e-13/gap ≤ 1e-10 (enough for initial guesses, not for derivatives).
FAST_EIGH_GAP = 1e-3
# ... and the spread Λ1 − Λ3 below which a is isotropic to rounding (a − (tr a/3)I is then noise).
_FAST_EIGH_SPREAD = 1e-8


def fast_eigvalsh(a):
    """Eigenvalues of symmetric 3×3 or 2×2 tensors in closed form, descending, vectorised.

    3×3: the trigonometric solution of the characteristic cubic (Smith 1961): with
    ``q = tr a/3``, ``p = sqrt((a − qI):(a − qI)/6)``, ``r = det((a − qI)/p)/2`` and
    ``ϕ = arccos(r)/3``, ``Λ1 = q + 2p cos ϕ``, ``Λ3 = q + 2p cos(ϕ + 2π/3)``,
    ``Λ2 = 3q − Λ1 − Λ3`` (``p = 0`` gives ``Λ = q``). Through the characteristic polynomial a
    pair of nearly equal eigenvalues is only found to ``O(sqrt(ε) p)``, so points whose relative
    gap ``min(Λ_k − Λ_{k+1})/(Λ1 − Λ3)`` is below :data:`FAST_EIGH_GAP`, or whose spread
    ``Λ1 − Λ3`` is below 1e-8 max|Λ| (few in practice), are recomputed by
    ``np.linalg.eigvalsh``; elsewhere the error is ``≲ ε p/gap ≤ 1e-12 p``.
    2×2: ``q ± sqrt(((a11 − a22)/2)² + a12²)`` (exact to rounding). numpy's ``eigvalsh`` calls
    LAPACK once per matrix, which costs more than a Newton iteration at 1e5 points.

    Args:
        a: symmetric tensors (..., d, d), d = 2 or 3 (the lower triangle and diagonal are read).

    Returns:
        eigenvalues (..., d), ``Λ1 ≥ Λ2 ≥ …``.

    References:
        O. K. Smith, Commun. ACM 4 (1961) 168, doi:10.1145/355578.366316.
    """
    a = np.asarray(a, dtype=float)
    d = a.shape[-1]
    if d == 2:
        q = 0.5 * (a[..., 0, 0] + a[..., 1, 1])
        h = np.hypot(0.5 * (a[..., 0, 0] - a[..., 1, 1]), a[..., 1, 0])
        return np.stack([q + h, q - h], axis=-1)
    if d != 3:
        raise ValueError(f"fast_eigvalsh: expected 2×2 or 3×3 tensors, found shape {a.shape}")
    lam, slow = _closed_form_3x3(a)
    if np.any(slow):
        lam[slow] = np.linalg.eigvalsh(a[slow])[..., ::-1]
    return lam


def _closed_form_3x3(a):
    """Closed-form descending eigenvalues of symmetric 3×3 tensors, and where to use LAPACK.

    Returns ``(lam (..., 3), slow (...))``: ``slow`` marks the points whose relative gap is below
    :data:`FAST_EIGH_GAP` or that are nearly isotropic (see :func:`fast_eigvalsh`).
    """
    a00, a11, a22 = a[..., 0, 0], a[..., 1, 1], a[..., 2, 2]
    a01, a02, a12 = a[..., 1, 0], a[..., 2, 0], a[..., 2, 1]
    with np.errstate(invalid="ignore", divide="ignore"):
        lam = _cubic_eigenvalues(a00, a11, a22, a01, a02, a12)
        spread = lam[..., 0] - lam[..., 2]
        gap = np.minimum(lam[..., 0] - lam[..., 1], lam[..., 1] - lam[..., 2])
        slow = ~(gap > FAST_EIGH_GAP * spread) | ~(spread > _FAST_EIGH_SPREAD * np.abs(lam).max(-1))
    return lam, slow


def _cubic_eigenvalues(a00, a11, a22, a01, a02, a12):
    q = (a00 + a11 + a22) / 3.0
    b00, b11, b22 = a00 - q, a11 - q, a22 - q
    p2 = (b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * (a01 * a01 + a02 * a02 + a12 * a12)) / 6.0
    p = np.sqrt(p2)
    det = (b00 * (b11 * b22 - a12 * a12) - a01 * (a01 * b22 - a12 * a02)
           + a02 * (a01 * a12 - b11 * a02))
    live = p > 0.0
    ps = np.where(live, p, 1.0)
    r = np.clip(np.where(live, 0.5 * det / ps**3, 0.0), -1.0, 1.0)
    phi = np.arccos(r) / 3.0
    l1 = q + 2.0 * p * np.cos(phi)
    l3 = q + 2.0 * p * np.cos(phi + 2.0 * np.pi / 3.0)
    l2 = 3.0 * q - l1 - l3
    return np.stack([l1, l2, l3], axis=-1)


def _null_vector(a, lam):
    """Unit null vector of ``a − λI`` (3×3, simple λ): the largest cross product of two rows."""
    m = np.array(a, dtype=float, copy=True)
    idx = np.arange(3)
    m[..., idx, idx] -= lam[..., None]
    best = None
    norm = None
    for i, j in ((0, 1), (0, 2), (1, 2)):
        c = np.cross(m[..., i, :], m[..., j, :])
        n = np.einsum("...i,...i->...", c, c)
        if best is None:
            best, norm = c, n
        else:
            take = n > norm
            best = np.where(take[..., None], c, best)
            norm = np.where(take, n, norm)
    return best / np.sqrt(np.where(norm > 0.0, norm, 1.0))[..., None]


def fast_smallest_eigenvector(a):
    """Unit eigenvectors of the smallest eigenvalue of symmetric 3×3 tensors, vectorised.

    As φ_3 of :func:`fast_eigh` (the null vector of ``a − Λ3 I``), computing only that one;
    the points where Λ3 is not simple to :data:`FAST_EIGH_GAP` of the spread, or that are
    isotropic, take LAPACK's vector (:func:`sorted_eigh`). Sign free.

    Args:
        a: symmetric tensors (N, 3, 3).

    Returns:
        (N, 3) unit vectors.
    """
    a = np.asarray(a, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        lam = _cubic_eigenvalues(a[..., 0, 0], a[..., 1, 1], a[..., 2, 2], a[..., 1, 0],
                                 a[..., 2, 0], a[..., 2, 1])
        spread = lam[..., 0] - lam[..., 2]
        slow = (~(lam[..., 1] - lam[..., 2] > FAST_EIGH_GAP * spread)
                | ~(spread > _FAST_EIGH_SPREAD * np.abs(lam).max(-1)))
        v = _null_vector(a, lam[..., 2])
    if np.any(slow):
        v[slow] = sorted_eigh(a[slow])[1][..., :, 2]
    return v


def fast_eigh(a):
    """Sorted eigenvalues and unit eigenvectors of symmetric 3×3 tensors, vectorised.

    Eigenvalues by :func:`fast_eigvalsh`; the eigenvectors of the largest and smallest eigenvalue
    are the largest cross product of two rows of ``a − ΛI`` and the middle one their cross
    product. Points whose smallest eigenvalue gap is below :data:`FAST_EIGH_GAP` times the
    spread ``Λ1 − Λ3`` (or that are isotropic) go to ``np.linalg.eigh`` instead, so repeated
    eigenvalues get LAPACK's eigenvectors exactly as :func:`sorted_eigh` would give them. Signs
    may differ from LAPACK's elsewhere (every use in this package is even in each φ_k).

    Args:
        a: symmetric tensors (N, 3, 3).

    Returns:
        ``(lam (N, 3), phi (N, 3, 3))`` as :func:`sorted_eigh` (``phi[:, :, k] = φ_k``).
    """
    a = np.asarray(a, dtype=float)
    lam, slow = _closed_form_3x3(a)
    with np.errstate(invalid="ignore", divide="ignore"):
        v1 = _null_vector(a, lam[..., 0])
        v3 = _null_vector(a, lam[..., 2])
        v2 = np.cross(v3, v1)
        v2 /= np.linalg.norm(v2, axis=-1, keepdims=True)
    phi = np.stack([v1, v2, v3], axis=-1)
    if np.any(slow):
        ls, ps = sorted_eigh(a[slow])
        lam[slow], phi[slow] = ls, ps
    return lam, phi
