# SPDX-License-Identifier: MIT
"""Rigorous bounds and dilute closed forms for isotropic phases (spec 04 §3.1, §6 V7–V10).

* Voigt ``⟨C⟩`` and Reuss ``⟨S⟩⁻¹`` (any anisotropic phases, Mandel algebra), and the
  Wiener bounds ``⟨1/κ⟩⁻¹ ≤ κ ≤ ⟨κ⟩`` of conduction.
* Hashin–Shtrikman bounds of a statistically isotropic mixture of isotropic phases (Walpole's
  multiphase form): ``K_HS = [Σ θ_r/(K_r + 4G*/3)]⁻¹ − 4G*/3`` and
  ``G_HS = [Σ θ_r/(G_r + ζ*)]⁻¹ − ζ*`` with ``ζ(K, G) = (G/6)(9K + 8G)/(K + 2G)``, ``G* = G_min``,
  ``ζ* = ζ(K_min, G_min)`` for the lower and ``G_max``, ``ζ(K_max, G_max)`` for the upper bound;
  conduction ``κ_HS = [Σ θ_r/(κ_r + 2κ*)]⁻¹ − 2κ*`` with ``κ* = κ_min`` / ``κ_max`` (V8).
* Dilute spheres (V9) and spherical pores (V10): the two-phase Mori–Tanaka closed forms, which
  equal the HS lower bound for a stiff inclusion and the HS upper bound for pores.

Choices the spec leaves open [impl]:

* Walpole's form uses ``K_max`` and ``G_max`` independently (valid when the phases are not
  "well ordered"); for well-ordered phases it is the classical HS bound.
* Zero-stiffness or zero-conductivity phases are allowed: the lower bounds are then 0 (evaluated
  without division by zero).

References:
    Z. Hashin, S. Shtrikman, J. Mech. Phys. Solids 11 (1963) 127, doi:10.1016/0022-5096(63)90060-7.
    L. J. Walpole, J. Mech. Phys. Solids 14 (1966) 151, doi:10.1016/0022-5096(66)90035-4.
"""

import numpy as np

from fenicsvoid.homogenization.tensors import (
    mandel_to_compliance_voigt,
    mandel_to_voigt,
    voigt_to_mandel,
)


def _fractions(fractions, n=None):
    f = np.asarray(fractions, float)
    if f.ndim != 1 or np.any(f < 0) or abs(f.sum() - 1.0) > 1e-10:
        raise ValueError(f"fractions: expected non-negative 1-D fractions summing to 1, found {f}")
    if n is not None and f.size != n:
        raise ValueError(f"fractions: expected {n} values, found {f.size}")
    return f


def voigt_reuss(fractions, stiffnesses):
    """Voigt and Reuss bounds ``(⟨C⟩, ⟨S⟩⁻¹)`` (V7).

    Args:
        fractions: volume fractions, shape ``(n,)`` (1), summing to 1.
        stiffnesses: phase Voigt stiffnesses, shape ``(n, 6, 6)`` (Pa), positive definite where
            the fraction is non-zero (a zero-stiffness phase makes the Reuss bound 0).

    Returns:
        ``(C_voigt, C_reuss)``, each of shape ``(6, 6)`` (Pa).
    """
    C = np.asarray(stiffnesses, float)
    f = _fractions(fractions, C.shape[0])
    M = voigt_to_mandel(C)
    CV = np.einsum("n,nij->ij", f, M)
    if np.any((np.linalg.eigvalsh(M).min(axis=-1) <= 0) & (f > 0)):
        CR = np.zeros((6, 6))
    else:
        SR = np.einsum("n,nij->ij", f, np.linalg.inv(M))
        CR = np.linalg.inv(SR)
    return mandel_to_voigt(CV), mandel_to_voigt(CR)


def compliance_voigt_reuss(fractions, stiffnesses):
    """``(⟨C⟩⁻¹, ⟨S⟩)`` as Voigt compliances (1/Pa), for the compliance form of V7."""
    CV, CR = voigt_reuss(fractions, stiffnesses)
    inv = lambda C: mandel_to_compliance_voigt(np.linalg.inv(voigt_to_mandel(C)))  # noqa: E731
    return inv(CV), (inv(CR) if np.any(CR) else np.full((6, 6), np.inf))


def wiener_bounds(fractions, conductivities):
    """Wiener bounds ``(⟨1/κ⟩⁻¹, ⟨κ⟩)`` of isotropic phases (V7).

    Args:
        fractions: shape ``(n,)`` (1).
        conductivities: shape ``(n,)`` (W/m/K), ``>= 0``.

    Returns:
        ``(lower, upper)`` (W/m/K).
    """
    k = np.asarray(conductivities, float)
    f = _fractions(fractions, k.size)
    upper = float(f @ k)
    return _harmonic_shift(f, k, 0.0), upper   # the harmonic mean ⟨1/κ⟩⁻¹


def _harmonic_shift(f, x, s):
    """[Σ f/(x + s)]⁻¹ − s, with terms x + s = 0 (void, s = 0) giving 0."""
    d = x + s
    if np.any((d <= 0) & (f > 0)):
        return 0.0 - s if s > 0 else 0.0
    return float(1.0 / (f @ (1.0 / np.where(d > 0, d, 1.0))) - s)


def _zeta(K, G):
    return 0.0 if G == 0 else G / 6.0 * (9 * K + 8 * G) / (K + 2 * G)


def hashin_shtrikman(fractions, bulk, shear):
    """Hashin–Shtrikman–Walpole bounds of isotropic phases (spec §3.1, V7).

    Args:
        fractions: volume fractions, shape ``(n,)`` (1).
        bulk: bulk moduli ``K_r``, shape ``(n,)`` (Pa), ``>= 0``.
        shear: shear moduli ``G_r``, shape ``(n,)`` (Pa), ``>= 0``.

    Returns:
        dict with ``K_lower, K_upper, G_lower, G_upper`` (Pa).
    """
    K = np.asarray(bulk, float)
    G = np.asarray(shear, float)
    f = _fractions(fractions, K.size)
    if K.shape != G.shape or np.any(K < 0) or np.any(G < 0):
        raise ValueError(f"hashin_shtrikman: expected non-negative K, G of equal shape, found "
                         f"{K}, {G}")
    act = f > 0
    Gmin, Gmax, Kmin, Kmax = G[act].min(), G[act].max(), K[act].min(), K[act].max()
    return {"K_lower": _harmonic_shift(f, K, 4 * Gmin / 3),
            "K_upper": _harmonic_shift(f, K, 4 * Gmax / 3),
            "G_lower": _harmonic_shift(f, G, _zeta(Kmin, Gmin)),
            "G_upper": _harmonic_shift(f, G, _zeta(Kmax, Gmax))}


def hashin_shtrikman_conductivity(fractions, conductivities):
    """Hashin–Shtrikman conductivity bounds of isotropic phases (V8).

    Args:
        fractions: shape ``(n,)`` (1).
        conductivities: shape ``(n,)`` (W/m/K), ``>= 0``.

    Returns:
        ``(lower, upper)`` (W/m/K).
    """
    k = np.asarray(conductivities, float)
    f = _fractions(fractions, k.size)
    act = f > 0
    return (_harmonic_shift(f, k, 2 * k[act].min()), _harmonic_shift(f, k, 2 * k[act].max()))


def dilute_spheres(K_m, G_m, K_i, G_i, c):
    """Mori–Tanaka bulk and shear moduli of spheres (V9; = eqs. 4.36–4.37 with A.3).

    Formulas: ``K = K_m + c(K_i − K_m)/(1 + (1−c)(K_i − K_m)/(K_m + 4G_m/3))``,
    ``G = G_m + c(G_i − G_m)/(1 + (1−c)(G_i − G_m)/(G_m + f_m))``,
    ``f_m = G_m(9K_m + 8G_m)/(6(K_m + 2G_m))``.

    Args:
        K_m: matrix bulk modulus (Pa).
        G_m: matrix shear modulus (Pa).
        K_i: sphere bulk modulus (Pa), ``>= 0``.
        G_i: sphere shear modulus (Pa), ``>= 0``.
        c: sphere volume fraction (1), shape ``(...)``.

    Returns:
        ``(K, G)`` (Pa).
    """
    c = np.asarray(c, float)
    fm = G_m * (9 * K_m + 8 * G_m) / (6 * (K_m + 2 * G_m))
    K = K_m + c * (K_i - K_m) / (1 + (1 - c) * (K_i - K_m) / (K_m + 4 * G_m / 3))
    G = G_m + c * (G_i - G_m) / (1 + (1 - c) * (G_i - G_m) / (G_m + fm))
    return K, G


def spherical_pores(K_m, G_m, c):
    """Mori–Tanaka moduli of spherical pores (V10).

    ``K = 4G_mK_m(1−c)/(4G_m + 3cK_m)``; G of :func:`dilute_spheres` with ``K_i = G_i = 0``.

    Args:
        K_m: matrix bulk modulus (Pa).
        G_m: matrix shear modulus (Pa).
        c: porosity (1).

    Returns:
        ``(K, G)`` (Pa).
    """
    c = np.asarray(c, float)
    K = 4 * G_m * K_m * (1 - c) / (4 * G_m + 3 * c * K_m)
    _, G = dilute_spheres(K_m, G_m, 0.0, 0.0, c)
    return K, G


def maxwell_garnett(k_m, k_i, c):
    """Maxwell-Garnett (= MT sphere) conductivity (V9, V10).

    ``κ = κ_m[κ_i + 2κ_m + 2c(κ_i − κ_m)]/[κ_i + 2κ_m − c(κ_i − κ_m)]``; pores (``κ_i = 0``,
    V10): ``2κ_m(1−c)/(2+c)``.

    Args:
        k_m: matrix conductivity (W/m/K).
        k_i: sphere conductivity (W/m/K), ``>= 0``.
        c: sphere volume fraction (1).

    Returns:
        ``κ`` (W/m/K).
    """
    c = np.asarray(c, float)
    return k_m * (k_i + 2 * k_m + 2 * c * (k_i - k_m)) / (k_i + 2 * k_m - c * (k_i - k_m))


__all__ = ["voigt_reuss", "compliance_voigt_reuss", "wiener_bounds", "hashin_shtrikman",
           "hashin_shtrikman_conductivity", "dilute_spheres", "spherical_pores",
           "maxwell_garnett"]
