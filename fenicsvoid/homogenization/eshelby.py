# SPDX-License-Identifier: MIT
"""Eshelby and depolarisation tensors of spheroids in an isotropic matrix (spec 04 §3.2, App. A).

The inclusion is a spheroid with semi-axes ``(a_r, 1, 1)`` in its local frame: axis 1 (index 0)
is the symmetry axis, ``a_r > 1`` prolate (fibre), ``a_r = 1`` sphere, ``a_r < 1`` oblate,
``a_r = inf`` the continuous cylinder.

Appendix A as corrected by the spec (errata E1–E3): ``η = 1/(1−ν)``, ``χ = 1/(a_r² − 1)`` and
``ω = (1 + χ) + a_r (−χ)^{3/2} arccos a_r`` (``a_r < 1``), ``ω = (1 + χ) − a_r χ^{3/2} arccosh a_r``
(``a_r > 1``); ``ω`` is the classical ``g(a_r)``. The depolarisation tensor of conduction is
``K = diag(1 − ω, ω/2, ω/2)`` (eq. 4.48 with E3). Pi is called the "strain concentration" tensor in
the text; it is the Eshelby tensor (E17).

Choices the spec leaves open [impl], recorded here:

* **Conditioning near the sphere.** Every χ-term of A.1 has the form ``χ (c0 + c1 ω)`` with
  ``c0 + (2/3) c1 = 0``, i.e. it is a multiple of ``q = χ (ω − 2/3)``. The code evaluates A.1 in the
  algebraically identical form in ``(ω, q)`` and, for ``|u| < 1/2`` with ``u = 1 − 1/a_r²`` (i.e.
  ``0.816 < a_r < 1.414``), the convergent series ``ω = Σ_m 2u^m/((2m+1)(2m+3))`` and
  ``q = (1/a_r²) Σ_{m≥1} 2u^{m−1}/((2m+1)(2m+3))`` (from ``atanh(t)/t = Σ t^{2m}/(2m+1)``,
  ``t² = u``; the same series covers both branches). This removes the ``1/(a_r − 1)²``
  cancellation of the printed formula, so the tensor is smooth across ``a_r = 1`` to machine
  precision and equals A.3 exactly there; the spec's "use A.3 for ``|a_r − 1| < 1e-6``" is then
  unnecessary (A.3 is what the series returns at ``u = 0``).
* ``a_r = inf`` is accepted and gives the cylinder limit (``ω = 1``, ``q = 0``).
* :func:`eshelby_quadrature` integrates Mura's formula numerically for any (anisotropic)
  matrix; it is the independent reference of the tests and is not used by Mori–Tanaka.
"""

import numpy as np

from fenicsvoid.homogenization.tensors import (
    ddot44,
    inv4,
    stiffness_voigt_to_tensor,
)

__all__ = ["depolarization_spheroid", "eshelby_quadrature", "eshelby_sphere", "eshelby_spheroid",
           "hill_polarization", "shape_factors"]

_SERIES_U = 0.5
"""Use the series for ``|u| < _SERIES_U``; 60 terms reach ``0.5^60 ≈ 1e-18``."""
_SERIES_TERMS = 60


def _check_aspect(aspect_ratio):
    a = np.asarray(aspect_ratio, dtype=float)
    if np.any(~(a > 0)) or np.any(np.isnan(a)):
        raise ValueError(f"aspect_ratio: expected > 0 (inf allowed), found {aspect_ratio}")
    return a


def _check_nu(nu):
    nu = np.asarray(nu, dtype=float)
    if np.any((nu <= -1.0) | (nu >= 0.5)) or np.any(np.isnan(nu)):
        raise ValueError(f"nu: expected -1 < nu < 0.5, found {nu}")
    return nu


def shape_factors(aspect_ratio):
    """``ω = g(a_r)`` and ``q = χ (ω − 2/3)`` of a spheroid (Appendix A with E1, module notes).

    Args:
        aspect_ratio: ``a_r`` (1), shape ``(...)``; ``> 0``, ``inf`` allowed.

    Returns:
        ``(omega, q)``, each of shape ``(...)`` (1). Sphere: ``(2/3, 2/15)``; cylinder: ``(1, 0)``;
        flat disc (``a_r → 0``): ``(0, 2/3)``.

    Raises:
        ValueError: for ``a_r <= 0`` or NaN.
    """
    a = _check_aspect(aspect_ratio)
    a, = np.broadcast_arrays(a)
    omega = np.empty(a.shape)
    q = np.empty(a.shape)
    with np.errstate(divide="ignore", invalid="ignore"):
        u = 1.0 - 1.0 / a**2
    near = np.abs(u) < _SERIES_U
    inf = np.isinf(a)
    pro = (~near) & (a > 1) & ~inf
    obl = (~near) & (a < 1)
    # series (both branches)
    if np.any(near):
        un = u[near]
        m = np.arange(_SERIES_TERMS)
        coef = 2.0 / ((2 * m + 1) * (2 * m + 3))
        powers = un[..., None] ** m
        omega[near] = powers @ coef
        q[near] = (powers[..., :-1] @ coef[1:]) / a[near] ** 2
    if np.any(pro):
        ap = a[pro]
        chi = 1.0 / (ap**2 - 1.0)
        omega[pro] = (1 + chi) - ap * chi**1.5 * np.arccosh(ap)
        q[pro] = chi * (omega[pro] - 2.0 / 3.0)
    if np.any(obl):
        ao = a[obl]
        chi = 1.0 / (ao**2 - 1.0)
        omega[obl] = (1 + chi) + ao * (-chi) ** 1.5 * np.arccos(ao)
        q[obl] = chi * (omega[obl] - 2.0 / 3.0)
    omega[inf] = 1.0
    q[inf] = 0.0
    return omega, q


def eshelby_spheroid(aspect_ratio, nu):
    """Eshelby tensor ``Π_ijkl`` of a spheroid in an isotropic matrix (App. A.1–A.3, E1–E3).

    Components (local axes, 1 = symmetry axis), with ``η = 1/(1−ν)`` and ``(ω, q)`` of
    :func:`shape_factors` (algebraically identical to the corrected A.1)::

        Π1111 = η/2 [(4 − 2ν)(1 − ω) − 3q]
        Π1122 = Π1133 = η/4 [−(2 − 4ν)(1 − ω) + 3q]
        Π2222 = Π3333 = η/4 [3/2 + (1 − 2ν) ω − 9q/4]
        Π2233 = Π3322 = η/4 [1/2 − (1 − 2ν) ω − 3q/4]
        Π2211 = Π3311 = η/4 [−2 + (2 + 2ν) ω + 3q]
        Π2323 = η/4 [1/2 + (1 − 2ν) ω − 3q/4]
        Π1212 = Π1313 = η/4 [−2ν + (1 + ν) ω + 3q]

    with all minor-symmetric partners filled (E2); Π is not major-symmetric.

    Args:
        aspect_ratio: ``a_r`` (1), shape ``(...)``; ``> 0``, ``inf`` = cylinder.
        nu: matrix Poisson ratio (1), broadcast against ``aspect_ratio``.

    Returns:
        ``Π``, shape ``(..., 3, 3, 3, 3)`` (1).

    Raises:
        ValueError: for ``a_r <= 0`` or ``nu`` outside ``(-1, 1/2)``.
    """
    nu = _check_nu(nu)
    omega, q = shape_factors(aspect_ratio)
    omega, q, nu = np.broadcast_arrays(omega, q, nu)
    eta = 1.0 / (1.0 - nu)
    P = np.zeros(omega.shape + (3, 3, 3, 3))
    p1111 = 0.5 * eta * ((4 - 2 * nu) * (1 - omega) - 3 * q)
    p1122 = 0.25 * eta * (-(2 - 4 * nu) * (1 - omega) + 3 * q)
    p2222 = 0.25 * eta * (1.5 + (1 - 2 * nu) * omega - 2.25 * q)
    p2233 = 0.25 * eta * (0.5 - (1 - 2 * nu) * omega - 0.75 * q)
    p2211 = 0.25 * eta * (-2 + (2 + 2 * nu) * omega + 3 * q)
    p2323 = 0.25 * eta * (0.5 + (1 - 2 * nu) * omega - 0.75 * q)
    p1212 = 0.25 * eta * (-2 * nu + (1 + nu) * omega + 3 * q)
    P[..., 0, 0, 0, 0] = p1111
    P[..., 0, 0, 1, 1] = P[..., 0, 0, 2, 2] = p1122
    P[..., 1, 1, 1, 1] = P[..., 2, 2, 2, 2] = p2222
    P[..., 1, 1, 2, 2] = P[..., 2, 2, 1, 1] = p2233
    P[..., 1, 1, 0, 0] = P[..., 2, 2, 0, 0] = p2211
    for i, j, val in ((1, 2, p2323), (0, 1, p1212), (0, 2, p1212)):
        P[..., i, j, i, j] = P[..., j, i, j, i] = P[..., i, j, j, i] = P[..., j, i, i, j] = val
    return P


def eshelby_sphere(nu):
    """Eshelby tensor of a sphere (A.3).

    ``Π1111 = η(7−5ν)/15``, ``Π1122 = η(5ν−1)/15``,
    ``Π1212 = η(4−5ν)/15``, i.e. ``Π = 3K/(3K+4G) J + 6(K+2G)/(5(3K+4G)) K``.

    Args:
        nu: matrix Poisson ratio (1), shape ``(...)``.

    Returns:
        ``Π``, shape ``(..., 3, 3, 3, 3)`` (1).
    """
    nu = _check_nu(nu)
    eta = 1.0 / (1.0 - nu)
    d = np.eye(3)
    dd = np.einsum("ij,kl->ijkl", d, d)
    isym = 0.5 * (np.einsum("ik,jl->ijkl", d, d) + np.einsum("il,jk->ijkl", d, d))
    a = eta * (5 * nu - 1) / 15.0
    b = eta * (4 - 5 * nu) / 15.0
    return a[..., None, None, None, None] * dd + 2 * b[..., None, None, None, None] * isym


def depolarization_spheroid(aspect_ratio):
    """Depolarisation tensor of conduction ``K = diag(1 − ω, ω/2, ω/2)`` (eq. 4.48 with E3).

    ``K22 = K33 = ½ a χ'³ (a/χ' − ln(a + 1/χ'))`` with ``χ' = (a² − 1)^{-1/2}``, which equals
    ``ω/2``; ``tr K = 1``; sphere ``I/3``; cylinder ``diag(0, 1/2, 1/2)``.

    Args:
        aspect_ratio: ``a_r`` (1), shape ``(...)``.

    Returns:
        ``K``, shape ``(..., 3, 3)`` (1), local axes (1 = symmetry axis).
    """
    omega, _ = shape_factors(aspect_ratio)
    K = np.zeros(omega.shape + (3, 3))
    K[..., 0, 0] = 1.0 - omega
    K[..., 1, 1] = K[..., 2, 2] = 0.5 * omega
    return K


def _acoustic_gamma(C, n):
    """Γ_ijkl(n) = sym_(ij),(kl) n_j n_l N_ik, N = (C_ipkq n_p n_q)^-1; n shape (m, 3)."""
    A = np.einsum("ipkq,mp,mq->mik", C, n, n)
    N = np.linalg.inv(A)
    G = np.einsum("mik,mj,ml->mijkl", N, n, n)
    G = 0.5 * (G + np.swapaxes(G, 1, 2))
    G = 0.5 * (G + np.swapaxes(G, 3, 4))
    return G


def eshelby_quadrature(C6_matrix, semi_axes, *, n_theta=200, n_phi=64):
    """Eshelby tensor of an ellipsoid by quadrature of Mura's integral (reference, any matrix).

    ``P = (1/4π) ∫_{|ζ|=1} Γ(ξ) dS(ζ)`` with ``ξ_i = ζ_i / a_i`` (Hill's polarisation tensor,
    Mura 1987 eq. 11.41) and ``Π = P : C``. Gauss–Legendre in ``cos θ`` (axis 1 = polar axis) and
    the trapezoidal rule in φ (spectrally accurate for the periodic integrand).

    Args:
        C6_matrix: matrix Voigt stiffness, shape ``(6, 6)`` (Pa).
        semi_axes: ``(a1, a2, a3)`` (any length unit).
        n_theta: Gauss points in ``cos θ``.
        n_phi: points in φ.

    Returns:
        ``Π``, shape ``(3, 3, 3, 3)`` (1).

    References:
        T. Mura, *Micromechanics of Defects in Solids*, 2nd ed., Nijhoff (1987),
        doi:10.1007/978-94-009-3489-4.
    """
    C = stiffness_voigt_to_tensor(C6_matrix)
    ax = np.asarray(semi_axes, float)
    x, w = np.polynomial.legendre.leggauss(n_theta)
    phi = 2 * np.pi * np.arange(n_phi) / n_phi
    ct = np.repeat(x, n_phi)
    st = np.sqrt(1 - ct**2)
    ph = np.tile(phi, n_theta)
    wt = np.repeat(w, n_phi) * (2 * np.pi / n_phi)
    zeta = np.stack([ct, st * np.cos(ph), st * np.sin(ph)], axis=1)
    xi = zeta / ax
    P = np.einsum("m,mijkl->ijkl", wt, _acoustic_gamma(C, xi)) / (4 * np.pi)
    return ddot44(P, C)


def hill_polarization(eshelby, C_matrix):
    """Hill polarisation tensor ``P = Π : C_m^{-1}`` (symmetric).

    Args:
        eshelby: ``Π``, shape ``(..., 3, 3, 3, 3)``.
        C_matrix: matrix stiffness tensor, shape ``(..., 3, 3, 3, 3)`` (Pa).

    Returns:
        ``P``, shape ``(..., 3, 3, 3, 3)`` (1/Pa).
    """
    return ddot44(eshelby, inv4(C_matrix))
