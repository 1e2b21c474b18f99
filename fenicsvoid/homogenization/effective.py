# SPDX-License-Identifier: MIT
"""Post-processing of volume-averaged fields into effective properties (spec 04 §2.6–§2.12).

Everything here is plain numpy on already-averaged quantities, so the FE homogenisation
(:mod:`.elasticity`, :mod:`.conduction`) and the tests share it.

* :func:`fit_stiffness` — constrained least squares for ``C_eff`` (eqs. 4.8–4.18) with the fit
  quality ``R²`` per load case (eqs. 4.19–4.20), and the unconstrained ``C_full = sym(Ψ Ξ⁻¹)``.
* :func:`engineering_constants` (eq. 4.21) is :func:`.tensors.engineering_constants`.
* :func:`cte_from_stress` (eqs. 4.22–4.25), :func:`conductivity_from_flux` (eqs. 4.26–4.35).
* :func:`density`, :func:`specific_heat` (eqs. 4.52–4.53), :func:`scalar_magnitudes`
  (eqs. 4.54–4.58), :func:`dispersion`, :func:`relative_deviation`, :func:`orientation_deviation`
  (eqs. 4.60–4.61) and :func:`subvolumes` (the n³ partition of §2.1).

Choices the spec leaves open [impl], recorded here:

* KKT unknown ordering ``c = vec(C)`` column-major (``n = i + 6(j−1)``), ``P = D ⊗ I6`` with
  ``D = Ξ Ξᵀ``, ``b = vec(Ψ Ξᵀ)``; constraints: 15 symmetry rows then 12 orthotropy rows in the
  global frame (E21). The KKT matrix is solved with ``numpy.linalg.solve``; it is nonsingular for
  full-rank Ξ (27 independent constraints on 36 unknowns).
* ``R²`` uses the mean over the 6 stress components of each case (eq. 4.20); a case whose stress
  is constant over its components (e.g. a zero response) has an undefined ``R²`` and gets NaN.
* CTE: ``α̂ = −S σ̂ / ΔT`` with the fitted (orthotropic) compliance by default
  (``compliance="fitted"``), or with ``C_full`` (``"full"``); the Voigt result has engineering
  shear CTEs, the tensor form halves them.
* Conductivity ``κ̂ = −Q̂ Ĝ⁻¹``, symmetrised; the relative asymmetry
  ``‖κ − κᵀ‖_F / ‖κ‖_F`` is returned alongside.
* Void density 0 (spec §2.10 [impl]); specific heat both by volume (eq. 4.53 as printed) and by
  mass (E14).
* Dispersion ``ξ = σ/μ`` with the sample standard deviation, ``ddof = 1`` (E16).
* Principal direction of ``a`` for eq. 4.61: the eigenvector of the largest eigenvalue, sign-free
  (``|cos|``) (E16).
"""

import numpy as np

from fenicsvoid.homogenization.tensors import (
    compliance_voigt_to_tensor,
    engineering_constants,
    mandel_to_compliance_voigt,
    stiffness_voigt_to_tensor,
    voigt_to_mandel,
)

__all__ = ["fit_stiffness", "fit_stiffness_closed_form", "engineering_constants",
           "cte_from_stress", "conductivity_from_flux", "density", "specific_heat",
           "scalar_magnitudes", "dispersion", "relative_deviation", "orientation_deviation",
           "subvolumes", "constraint_matrix", "normalise_by_matrix", "levin_cte"]


def _f2(i, j):
    """Column-major unknown index of C_ij (0-based): eq. 4.12 ``n = i + 6(j − 1)``."""
    return i + 6 * j


def constraint_matrix():
    """Symmetry (15) and orthotropy (12) constraints ``X c = 0`` (eqs. 4.12–4.16), shape (27, 36).

    Rows 0–14: ``C_ij − C_ji = 0`` for ``i < j`` in the order of ``f3``; rows 15–26: ``C_ij = 0``
    for ``i = 1..3, j = 4..6`` and ``(4,5), (4,6), (5,6)`` (``f4``), global frame (E21).
    """
    X = np.zeros((27, 36))
    r = 0
    for i in range(6):
        for j in range(i + 1, 6):
            X[r, _f2(i, j)] = 1.0
            X[r, _f2(j, i)] = -1.0
            r += 1
    for i, j in [(i, j) for i in range(3) for j in range(3, 6)] + [(3, 4), (3, 5), (4, 5)]:
        X[r, _f2(i, j)] = 1.0
        r += 1
    return X


def fit_stiffness(stress, strain):
    """Orthotropic stiffness by constrained least squares (eqs. 4.8–4.20).

    Minimises ``‖Ψ − C Ξ‖_F²`` subject to ``C = Cᵀ`` and orthotropy in the global frame, by the
    KKT system ``[[P, Xᵀ], [X, 0]] [c; λ] = [b; 0]`` (eq. 4.18).

    Args:
        stress: ``Ψ``, column j = Voigt stress of load case j, shape ``(6, m)`` (Pa), ``m >= 6``.
        strain: ``Ξ``, column j = Voigt (engineering) strain of case j, shape ``(6, m)`` (1).

    Returns:
        dict with ``C`` (fitted, ``(6, 6)``, Pa), ``C_full`` (``sym(Ψ Ξ⁺)``, Pa; the
        least-squares unconstrained fit, ``= sym(Ψ Ξ⁻¹)`` for square Ξ), ``R2`` (``(m,)``,
        eq. 4.19–4.20), ``S`` (``inv(C)``, 1/Pa).

    Raises:
        ValueError: for bad shapes or a rank-deficient strain set.
    """
    Psi = np.asarray(stress, float)
    Xi = np.asarray(strain, float)
    if Psi.ndim != 2 or Psi.shape[0] != 6 or Psi.shape != Xi.shape or Psi.shape[1] < 6:
        raise ValueError(f"fit_stiffness: expected stress and strain of equal shape (6, m >= 6), "
                         f"found {Psi.shape} and {Xi.shape}")
    if np.linalg.matrix_rank(Xi) < 6:
        raise ValueError("fit_stiffness: expected 6 independent strain cases, found rank "
                         f"{np.linalg.matrix_rank(Xi)}")
    D = Xi @ Xi.T
    P = np.kron(D, np.eye(6))
    b = (Psi @ Xi.T).reshape(-1, order="F")
    X = constraint_matrix()
    K = np.block([[P, X.T], [X, np.zeros((27, 27))]])
    sol = np.linalg.solve(K, np.concatenate([b, np.zeros(27)]))
    C = sol[:36].reshape(6, 6, order="F")
    C = 0.5 * (C + C.T)
    full = Psi @ np.linalg.pinv(Xi)
    full = 0.5 * (full + full.T)
    pred = C @ Xi
    res = ((Psi - pred) ** 2).sum(axis=0)
    tot = ((Psi - Psi.mean(axis=0)) ** 2).sum(axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        R2 = np.where(tot > 0, 1.0 - res / np.where(tot > 0, tot, 1.0), np.nan)
    return {"C": C, "C_full": full, "R2": R2,
            "S": mandel_to_compliance_voigt(np.linalg.inv(voigt_to_mandel(C)))}


def fit_stiffness_closed_form(stress, eps):
    """Closed form of :func:`fit_stiffness` for ``Ξ = ε I`` (spec §2.6, unit test reference).

    ``C_ij = (Ψ_ij + Ψ_ji)/(2ε)`` on the 9 orthotropic entries, 0 elsewhere.

    Args:
        stress: ``Ψ``, shape ``(6, 6)`` (Pa).
        eps: the strain magnitude ε (1).

    Returns:
        ``C``, shape ``(6, 6)`` (Pa).
    """
    Psi = np.asarray(stress, float)
    C = (Psi + Psi.T) / (2.0 * eps)
    mask = np.zeros((6, 6), bool)
    mask[:3, :3] = True
    mask[3, 3] = mask[4, 4] = mask[5, 5] = True
    return np.where(mask, C, 0.0)


def cte_from_stress(stress, delta_T, C):
    """Effective CTE from the constrained thermal case: ``α̂ = −S σ̂ / ΔT`` (eqs. 4.22–4.25).

    Args:
        stress: averaged Voigt stress of the expansion case (ε̂ = 0), shape ``(6,)`` (Pa).
        delta_T: uniform temperature change (K), non-zero.
        C: the Voigt stiffness to invert (fitted or C_full), shape ``(6, 6)`` (Pa).

    Returns:
        ``(alpha_voigt, alpha_tensor)``: shape ``(6,)`` with engineering shear CTEs and the
        tensor, shape ``(3, 3)`` (1/K).

    Raises:
        ValueError: for ``delta_T == 0``.
    """
    from fenicsvoid.homogenization.tensors import strain_voigt_to_tensor

    if delta_T == 0:
        raise ValueError("cte_from_stress: expected delta_T != 0, found 0")
    S = mandel_to_compliance_voigt(np.linalg.inv(voigt_to_mandel(C)))
    a6 = -(S @ np.asarray(stress, float)) / delta_T
    return a6, strain_voigt_to_tensor(a6)


def conductivity_from_flux(flux, gradient):
    """Effective conductivity ``κ̂ = −Q̂ Ĝ⁻¹`` (eq. 4.35), symmetrised.

    Args:
        flux: ``Q̂``, column k = averaged heat flux of case k, shape ``(3, 3)`` (W/m²).
        gradient: ``Ĝ``, column k = averaged temperature gradient of case k, shape ``(3, 3)``
            (K/m).

    Returns:
        ``(kappa, asymmetry)``: symmetric ``(3, 3)`` (W/m/K) and ``‖κ − κᵀ‖_F / ‖κ‖_F``.
    """
    k = -np.asarray(flux, float) @ np.linalg.inv(np.asarray(gradient, float))
    asym = float(np.linalg.norm(k - k.T) / np.linalg.norm(k))
    return 0.5 * (k + k.T), asym


def _fractions(fractions, values, name):
    f = np.asarray(fractions, float)
    v = np.asarray(values, float)
    if f.shape != v.shape or f.ndim != 1:
        raise ValueError(f"{name}: expected fractions and values of equal 1-D shape, found "
                         f"{f.shape} and {v.shape}")
    if np.any(f < 0) or abs(f.sum() - 1.0) > 1e-8:
        raise ValueError(f"{name}: expected non-negative fractions summing to 1, found sum "
                         f"{f.sum()}")
    return f, v


def density(fractions, densities):
    """Rule of mixtures ``ρ̂ = Σ_r θ_r ρ_r`` (eq. 4.52).

    Args:
        fractions: volume fractions, shape ``(n,)`` (1), summing to 1.
        densities: phase densities, shape ``(n,)`` (kg/m³); 0 for voids.

    Returns:
        ``ρ̂`` (kg/m³).
    """
    f, r = _fractions(fractions, densities, "density")
    return float(f @ r)


def specific_heat(fractions, specific_heats, densities=None):
    """Specific heat by volume fraction (eq. 4.53 as printed) or by mass fraction (E14).

    Args:
        fractions: volume fractions, shape ``(n,)`` (1).
        specific_heats: phase ``c_p``, shape ``(n,)`` (J/kg/K).
        densities: if given, shape ``(n,)`` (kg/m³): return the mass-weighted
            ``Σ θ_r ρ_r c_r / ρ̂`` instead.

    Returns:
        ``ζ̂`` (J/kg/K).
    """
    f, c = _fractions(fractions, specific_heats, "specific_heat")
    if densities is None:
        return float(f @ c)
    f, r = _fractions(fractions, densities, "specific_heat")
    return float((f * r) @ c / (f @ r))


def scalar_magnitudes(C, alpha=None, kappa=None):
    """Scalar "magnitudes" of effective tensors (eqs. 4.54–4.58, spec §2.11).

    ``K_V = C_iijj/9``, ``1/K_R = S_iijj``, ``G_V = (C_ijij − C_iijj/3)/10``,
    ``1/G_R = (2/5)(S_ijij − S_iijj/3)`` (tensor components, ``S_2323 = S44/4``); Hill means ``K``,
    ``G``; ``1/E = 1/(3G) + 1/(9K)``, ``ν = (3K − 2G)/(6K + 2G)``; ``α = (α_a + α_b)/2`` with
    ``α_a = α_ii/3`` and ``α_b = C_iikl α_kl/(9K_V)`` (E6); ``κ = κ_ii/3``.

    Args:
        C: Voigt stiffness, shape ``(6, 6)`` (Pa).
        alpha: CTE tensor, shape ``(3, 3)`` (1/K), optional.
        kappa: conductivity tensor, shape ``(3, 3)`` (W/m/K), optional.

    Returns:
        dict with ``K_V, K_R, G_V, G_R, K, G, E, nu`` and, if given, ``alpha, alpha_a,
        alpha_b, kappa``.
    """
    C = np.asarray(C, float)
    Ct = stiffness_voigt_to_tensor(C)
    S = mandel_to_compliance_voigt(np.linalg.inv(voigt_to_mandel(C)))
    St = compliance_voigt_to_tensor(S)
    ciijj = np.einsum("iijj->", Ct)
    cijij = np.einsum("ijij->", Ct)
    siijj = np.einsum("iijj->", St)
    sijij = np.einsum("ijij->", St)
    KV, KR = ciijj / 9.0, 1.0 / siijj
    GV, GR = (cijij - ciijj / 3.0) / 10.0, 1.0 / (0.4 * (sijij - siijj / 3.0))
    K, G = 0.5 * (KV + KR), 0.5 * (GV + GR)
    out = {"K_V": KV, "K_R": KR, "G_V": GV, "G_R": GR, "K": K, "G": G,
           "E": 1.0 / (1.0 / (3 * G) + 1.0 / (9 * K)), "nu": (3 * K - 2 * G) / (6 * K + 2 * G)}
    if alpha is not None:
        a = np.asarray(alpha, float)
        aa = np.trace(a) / 3.0
        ab = np.einsum("iikl,kl->", Ct, a) / (9.0 * KV)
        out.update(alpha_a=aa, alpha_b=ab, alpha=0.5 * (aa + ab))
    if kappa is not None:
        out["kappa"] = np.trace(np.asarray(kappa, float)) / 3.0
    return {k: float(v) for k, v in out.items()}


def normalise_by_matrix(C, C_m):
    """The 9 orthotropic entries normalised by the matrix (spec §0), Table 4.3 order.

    ``C11/C11m, C22/C11m, C33/C11m | C44/Gm, C55/Gm, C66/Gm | C12/C12m, C13/C12m, C23/C12m``.

    Args:
        C: Voigt stiffness, shape ``(6, 6)`` (Pa).
        C_m: isotropic matrix Voigt stiffness, shape ``(6, 6)`` (Pa).

    Returns:
        array, shape ``(9,)`` (1).
    """
    C = np.asarray(C, float)
    C_m = np.asarray(C_m, float)
    return np.array([C[0, 0], C[1, 1], C[2, 2]] + [C[3, 3], C[4, 4], C[5, 5]]
                    + [C[0, 1], C[0, 2], C[1, 2]]) / np.array(
        [C_m[0, 0]] * 3 + [C_m[3, 3]] * 3 + [C_m[0, 1]] * 3)


def dispersion(values, ddof=1):
    """Dispersion ``ξ = σ/μ`` over realizations (spec §2.12, E16: sample std by default).

    Args:
        values: realizations, shape ``(n, ...)``; statistics over axis 0.
        ddof: delta degrees of freedom of the standard deviation.

    Returns:
        ``ξ`` (1), shape ``(...)``.

    Raises:
        ValueError: for fewer than ``ddof + 1`` realizations.
    """
    v = np.asarray(values, float)
    if v.shape[0] <= ddof:
        raise ValueError(f"dispersion: expected more than {ddof} realizations, found {v.shape[0]}")
    return np.std(v, axis=0, ddof=ddof) / np.mean(v, axis=0)


def relative_deviation(value, reference):
    """``dZ = (Z − Z_ref)/Z_ref`` (eq. 4.60)."""
    return (np.asarray(value, float) - reference) / reference


def orientation_deviation(a_instance, a_reference):
    """``dp = 1 − |p·p_ref|`` with p the principal direction of ``a`` (eq. 4.61, E16).

    Args:
        a_instance: orientation tensor(s), shape ``(..., 3, 3)``.
        a_reference: reference orientation tensor, shape ``(3, 3)``.

    Returns:
        ``(dp, dphi)``: shape ``(...)``; ``dphi`` in degrees.
    """
    p = np.linalg.eigh(np.asarray(a_instance, float))[1][..., :, -1]
    pr = np.linalg.eigh(np.asarray(a_reference, float))[1][:, -1]
    c = np.clip(np.abs(p @ pr), 0.0, 1.0)
    return 1.0 - c, np.degrees(np.arccos(c))


def subvolumes(labels, n):
    """Partition a voxel array into ``n³`` non-overlapping cubes (spec §2.1).

    The cube edge is ``m = min(shape) // n``; leftover layers at the high end of each axis are
    dropped (the text does not say which layer, E16).

    Args:
        labels: voxel array, shape ``(Nx, Ny, Nz)``.
        n: number of cubes per axis.

    Returns:
        list of ``n³`` views, each of shape ``(m, m, m)``, in C order of the cube index
        ``(i, j, k)``.

    Raises:
        ValueError: if the array is not 3-D or ``n`` is too large.
    """
    v = np.asarray(labels)
    if v.ndim != 3 or n < 1 or min(v.shape) // n < 1:
        raise ValueError(f"subvolumes: expected a 3-D array and 1 <= n <= min(shape), found "
                         f"shape {v.shape}, n={n}")
    m = min(v.shape) // n
    return [v[i * m:(i + 1) * m, j * m:(j + 1) * m, k * m:(k + 1) * m]
            for i in range(n) for j in range(n) for k in range(n)]


def levin_cte(fractions, bulk, cte, S_eff):
    """Levin's exact CTE of a two-phase composite of isotropic phases (spec §6 V4).

    ``α*_ij = ᾱ δ_ij + p (S*_ijkk − S̄_ijkk)`` with ``p = 3(α1 − α2)/(1/K1 − 1/K2)``,
    ``S̄_ijkk = (c1/(3K1) + c2/(3K2)) δ_ij`` and ``ᾱ = c1 α1 + c2 α2``.

    Args:
        fractions: ``(c1, c2)`` (1), summing to 1.
        bulk: ``(K1, K2)`` (Pa), different.
        cte: ``(α1, α2)`` (1/K).
        S_eff: effective Voigt compliance (engineering strains), shape ``(6, 6)`` (1/Pa).

    Returns:
        ``α*``, shape ``(3, 3)`` (1/K).

    Raises:
        ValueError: for equal bulk moduli (Levin's relation is then indeterminate).

    References:
        V. M. Levin, Mech. Solids 2 (1967) 58. B. W. Rosen, Z. Hashin, Int. J. Eng. Sci. 8 (1970)
        157, doi:10.1016/0020-7225(70)90066-2.
    """
    (c1, c2), (K1, K2), (a1, a2) = (np.asarray(x, float) for x in (fractions, bulk, cte))
    if abs(c1 + c2 - 1.0) > 1e-10:
        raise ValueError(f"levin_cte: expected fractions summing to 1, found {c1 + c2}")
    if K1 == K2:
        raise ValueError("levin_cte: expected different bulk moduli, found equal ones")
    p = 3.0 * (a1 - a2) / (1.0 / K1 - 1.0 / K2)
    St = compliance_voigt_to_tensor(np.asarray(S_eff, float))
    Sbar = (c1 / (3 * K1) + c2 / (3 * K2)) * np.eye(3)
    return (c1 * a1 + c2 * a2) * np.eye(3) + p * (np.einsum("ijkk->ij", St) - Sbar)
