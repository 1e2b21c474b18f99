# SPDX-License-Identifier: MIT
"""Tensor notation for homogenisation: Voigt at the edges, Mandel and tensors inside (spec 04 §0).

Conventions (normative, spec 04 §0 and eq. 4.17):

* Voigt order ``1=11, 2=22, 3=33, 4=23, 5=13, 6=12`` (:data:`VOIGT_PAIRS`).
* Voigt **stress** vectors hold ``(σ11, σ22, σ33, σ23, σ13, σ12)``; Voigt **strain** vectors hold
  engineering shears ``(ε11, ε22, ε33, γ23, γ13, γ12)`` with ``γij = 2 εij``. A Voigt stiffness
  ``C6`` maps the strain vector to the stress vector; a Voigt compliance ``S6 = inv(C6)`` maps back
  (so ``S44 = 1/G23``, eq. 4.21).
* Mandel vectors put ``√2`` on the shear components of both stress and strain; a Mandel 6×6 matrix
  is an orthonormal representation of a minor-symmetric 4th-order tensor: products and inverses
  of Mandel matrices are products and inverses of the tensors. ``M = W C6 W`` for stiffness and
  ``M = W⁻¹ S6 W⁻¹`` for compliance with ``W = diag(1, 1, 1, √2, √2, √2)``.
* Poisson ratios (eq. 4.21): ``ν_ij = −S_ji / S_ii``, i.e. ``ν_ij/E_i = ν_ji/E_j``.
* All functions are shape-generic over leading axes (``...``), einsum-based.

Choices the spec leaves open [impl]:

* :func:`transversely_isotropic_stiffness` takes the axial set ``(E1, E2, G12, ν12, ν23)`` with
  1 = the symmetry axis (fibre axis), ``ν12`` the axial-transverse Poisson ratio (transverse
  contraction under axial load) and ``G23 = E2 / (2 (1 + ν23))``; ``axis`` selects which global axis
  the local 1 direction is mapped to, by a cyclic (proper) permutation.
* :func:`rotate_stiffness` uses the active rotation ``C'_ijkl = R_ia R_jb R_kc R_ld C_abcd``: for a
  material whose local axis 1 is ``R e1`` in the global frame.
"""

import numpy as np

__all__ = ["VOIGT_INDEX", "VOIGT_PAIRS", "compliance_tensor_to_voigt", "compliance_voigt_to_mandel",
           "compliance_voigt_to_tensor", "ddot42", "ddot44", "engineering_constants", "identity2",
           "identity4_sym", "inv4", "isotropic_conductivity", "isotropic_moduli",
           "isotropic_stiffness", "isotropic_stiffness_kg", "isotropic_stiffness_lame",
           "mandel_to_compliance_voigt", "mandel_to_tensor2", "mandel_to_tensor4",
           "mandel_to_voigt", "projector_deviatoric", "projector_volumetric", "rotate_stiffness",
           "rotate_tensor2", "rotate_tensor4", "stiffness_tensor_to_voigt",
           "stiffness_voigt_to_tensor", "strain_voigt_to_tensor", "stress_voigt_to_tensor",
           "tensor2_to_mandel", "tensor4_to_mandel", "tensor_to_strain_voigt",
           "tensor_to_stress_voigt", "transversely_isotropic_stiffness", "voigt_to_mandel"]

VOIGT_PAIRS = ((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))
"""Index pairs of the Voigt order 11, 22, 33, 23, 13, 12 (eq. 4.17)."""

_SQ2 = np.sqrt(2.0)
_W = np.array([1.0, 1.0, 1.0, _SQ2, _SQ2, _SQ2])
"""Mandel weights per Voigt component."""

_I = np.array([p[0] for p in VOIGT_PAIRS])
_J = np.array([p[1] for p in VOIGT_PAIRS])

_VOIGT_INDEX = np.empty((3, 3), dtype=int)
for _a, (_i, _j) in enumerate(VOIGT_PAIRS):
    _VOIGT_INDEX[_i, _j] = _VOIGT_INDEX[_j, _i] = _a
VOIGT_INDEX = _VOIGT_INDEX
"""``VOIGT_INDEX[i, j]`` is the Voigt position (0..5) of the pair (i, j)."""


def _check_last(a, shape, name):
    a = np.asarray(a, dtype=float)
    if a.shape[a.ndim - len(shape):] != shape:
        raise ValueError(f"{name}: expected trailing shape {shape}, found {a.shape}")
    return a


# --------------------------------------------------------------------------- 6x6 conversions
def voigt_to_mandel(C6):
    """Voigt stiffness → Mandel matrix, ``M = W C6 W`` (spec 04 §0).

    Args:
        C6: Voigt stiffness (stress-from-engineering-strain), shape ``(..., 6, 6)``, any unit (Pa).

    Returns:
        Mandel matrix, shape ``(..., 6, 6)``, same unit.
    """
    C6 = _check_last(C6, (6, 6), "C6")
    return C6 * _W[:, None] * _W[None, :]


def mandel_to_voigt(M6):
    """Mandel matrix → Voigt stiffness, the inverse of :func:`voigt_to_mandel`.

    Args:
        M6: Mandel matrix, shape ``(..., 6, 6)`` (Pa).

    Returns:
        Voigt stiffness, shape ``(..., 6, 6)`` (Pa).
    """
    M6 = _check_last(M6, (6, 6), "M6")
    return M6 / (_W[:, None] * _W[None, :])


def compliance_voigt_to_mandel(S6):
    """Voigt compliance (engineering strain from stress) → Mandel, ``M = W⁻¹ S6 W⁻¹``.

    Args:
        S6: Voigt compliance, shape ``(..., 6, 6)`` (1/Pa).

    Returns:
        Mandel matrix, shape ``(..., 6, 6)`` (1/Pa).
    """
    S6 = _check_last(S6, (6, 6), "S6")
    return S6 / (_W[:, None] * _W[None, :])


def mandel_to_compliance_voigt(M6):
    """Mandel matrix → Voigt compliance, the inverse of :func:`compliance_voigt_to_mandel`.

    Args:
        M6: Mandel matrix, shape ``(..., 6, 6)`` (1/Pa).

    Returns:
        Voigt compliance, shape ``(..., 6, 6)`` (1/Pa).
    """
    M6 = _check_last(M6, (6, 6), "M6")
    return M6 * _W[:, None] * _W[None, :]


def tensor4_to_mandel(C):
    """Minor-symmetric 4th-order tensor → Mandel matrix ``M_ab = w_a w_b C_{i_a j_a k_b l_b}``.

    Args:
        C: tensor, shape ``(..., 3, 3, 3, 3)``.

    Returns:
        Mandel matrix, shape ``(..., 6, 6)``.
    """
    C = _check_last(C, (3, 3, 3, 3), "C")
    M = C[..., _I[:, None], _J[:, None], _I[None, :], _J[None, :]]
    return M * _W[:, None] * _W[None, :]


def mandel_to_tensor4(M6):
    """Mandel matrix → minor-symmetric 4th-order tensor, the inverse of :func:`tensor4_to_mandel`.

    Args:
        M6: Mandel matrix, shape ``(..., 6, 6)``.

    Returns:
        Tensor, shape ``(..., 3, 3, 3, 3)``.
    """
    M6 = _check_last(M6, (6, 6), "M6")
    V = M6 / (_W[:, None] * _W[None, :])
    a = VOIGT_INDEX
    return V[..., a[:, :, None, None], a[None, None, :, :]]


def stiffness_voigt_to_tensor(C6):
    """Voigt stiffness → ``C_ijkl``, shape ``(..., 3, 3, 3, 3)`` (eq. 4.17 ordering).

    Args:
        C6: Voigt stiffness, shape ``(..., 6, 6)`` (Pa).

    Returns:
        Stiffness tensor with minor symmetries, shape ``(..., 3, 3, 3, 3)`` (Pa).
    """
    C6 = _check_last(C6, (6, 6), "C6")
    a = VOIGT_INDEX
    return C6[..., a[:, :, None, None], a[None, None, :, :]]


def stiffness_tensor_to_voigt(C):
    """``C_ijkl`` → Voigt stiffness (the inverse of :func:`stiffness_voigt_to_tensor`).

    Args:
        C: stiffness tensor, shape ``(..., 3, 3, 3, 3)`` (Pa).

    Returns:
        Voigt stiffness, shape ``(..., 6, 6)`` (Pa).
    """
    C = _check_last(C, (3, 3, 3, 3), "C")
    return C[..., _I[:, None], _J[:, None], _I[None, :], _J[None, :]].copy()


def compliance_voigt_to_tensor(S6):
    """Voigt compliance (engineering strains) → ``S_ijkl`` (``S_2323 = S44/4``, spec 04 §2.11).

    Args:
        S6: Voigt compliance, shape ``(..., 6, 6)`` (1/Pa).

    Returns:
        Compliance tensor, shape ``(..., 3, 3, 3, 3)`` (1/Pa).
    """
    return mandel_to_tensor4(compliance_voigt_to_mandel(S6))


def compliance_tensor_to_voigt(S):
    """``S_ijkl`` → Voigt compliance (the inverse of :func:`compliance_voigt_to_tensor`).

    Args:
        S: compliance tensor, shape ``(..., 3, 3, 3, 3)`` (1/Pa).

    Returns:
        Voigt compliance, shape ``(..., 6, 6)`` (1/Pa).
    """
    return mandel_to_compliance_voigt(tensor4_to_mandel(S))


# --------------------------------------------------------------------------- vectors
def strain_voigt_to_tensor(e6):
    """Voigt strain (engineering shears γ = 2ε) → symmetric strain tensor.

    Args:
        e6: strain vector ``(ε11, ε22, ε33, γ23, γ13, γ12)``, shape ``(..., 6)`` (1).

    Returns:
        Strain tensor, shape ``(..., 3, 3)`` (1).
    """
    e6 = _check_last(e6, (6,), "e6")
    f = np.array([1.0, 1.0, 1.0, 0.5, 0.5, 0.5])
    return (e6 * f)[..., VOIGT_INDEX]


def tensor_to_strain_voigt(eps):
    """Strain tensor → Voigt strain with engineering shears (``γ23 = ε23 + ε32``).

    Args:
        eps: strain tensor, shape ``(..., 3, 3)`` (1); it is symmetrised.

    Returns:
        Strain vector, shape ``(..., 6)`` (1).
    """
    eps = _check_last(eps, (3, 3), "eps")
    s = 0.5 * (eps + np.swapaxes(eps, -1, -2))
    f = np.array([1.0, 1.0, 1.0, 2.0, 2.0, 2.0])
    return s[..., _I, _J] * f


def stress_voigt_to_tensor(s6):
    """Voigt stress ``(σ11, σ22, σ33, σ23, σ13, σ12)`` → symmetric stress tensor.

    Args:
        s6: stress vector, shape ``(..., 6)`` (Pa).

    Returns:
        Stress tensor, shape ``(..., 3, 3)`` (Pa).
    """
    s6 = _check_last(s6, (6,), "s6")
    return s6[..., VOIGT_INDEX]


def tensor_to_stress_voigt(sig):
    """Stress tensor → Voigt stress (the tensor is symmetrised).

    Args:
        sig: stress tensor, shape ``(..., 3, 3)`` (Pa).

    Returns:
        Stress vector, shape ``(..., 6)`` (Pa).
    """
    sig = _check_last(sig, (3, 3), "sig")
    s = 0.5 * (sig + np.swapaxes(sig, -1, -2))
    return s[..., _I, _J].copy()


def tensor2_to_mandel(t):
    """Symmetric 2nd-order tensor → Mandel vector ``(t11, t22, t33, √2 t23, √2 t13, √2 t12)``.

    Args:
        t: tensor, shape ``(..., 3, 3)``; it is symmetrised.

    Returns:
        Mandel vector, shape ``(..., 6)``.
    """
    t = _check_last(t, (3, 3), "t")
    s = 0.5 * (t + np.swapaxes(t, -1, -2))
    return s[..., _I, _J] * _W


def mandel_to_tensor2(m6):
    """Mandel vector → symmetric 2nd-order tensor (inverse of :func:`tensor2_to_mandel`).

    Args:
        m6: Mandel vector, shape ``(..., 6)``.

    Returns:
        Tensor, shape ``(..., 3, 3)``.
    """
    m6 = _check_last(m6, (6,), "m6")
    return (m6 / _W)[..., VOIGT_INDEX]


# --------------------------------------------------------------------------- identities
def identity2():
    """Second-order identity ``δ_ij``, shape ``(3, 3)``."""
    return np.eye(3)


def identity4_sym():
    """Symmetric 4th-order identity ``I_ijkl = (δik δjl + δil δjk)/2``, shape ``(3, 3, 3, 3)``."""
    d = np.eye(3)
    return 0.5 * (np.einsum("ik,jl->ijkl", d, d) + np.einsum("il,jk->ijkl", d, d))


def projector_volumetric():
    """Volumetric projector ``J_ijkl = δij δkl / 3``, shape ``(3, 3, 3, 3)``."""
    d = np.eye(3)
    return np.einsum("ij,kl->ijkl", d, d) / 3.0


def projector_deviatoric():
    """Deviatoric projector ``K = I_sym − J``, shape ``(3, 3, 3, 3)``."""
    return identity4_sym() - projector_volumetric()


def ddot44(A, B):
    """Double contraction ``(A:B)_ijkl = A_ijmn B_mnkl``; shapes ``(..., 3, 3, 3, 3)``."""
    return np.einsum("...ijmn,...mnkl->...ijkl", A, B)


def ddot42(A, b):
    """Double contraction ``(A:b)_ij = A_ijkl b_kl``; ``A (..., 3, 3, 3, 3)``, ``b (..., 3, 3)``."""
    return np.einsum("...ijkl,...kl->...ij", A, b)


def inv4(A):
    """Inverse of a minor-symmetric 4th-order tensor on the symmetric subspace (via Mandel).

    Args:
        A: tensor, shape ``(..., 3, 3, 3, 3)``.

    Returns:
        Inverse with ``A : inv4(A) = I_sym``, shape ``(..., 3, 3, 3, 3)``.
    """
    return mandel_to_tensor4(np.linalg.inv(tensor4_to_mandel(A)))


# --------------------------------------------------------------------------- material tensors
def isotropic_stiffness(E, nu):
    """Isotropic Voigt stiffness from Young's modulus and Poisson ratio.

    Args:
        E: Young's modulus, shape ``(...)`` (Pa).
        nu: Poisson ratio, shape ``(...)`` (1), ``-1 < nu < 0.5``.

    Returns:
        Voigt stiffness, shape ``(..., 6, 6)`` (Pa): ``C11 = λ + 2μ``, ``C12 = λ``, ``C44 = μ``.

    Raises:
        ValueError: for ``E <= 0`` or ``nu`` outside ``(-1, 0.5)``.
    """
    E = np.asarray(E, dtype=float)
    nu = np.asarray(nu, dtype=float)
    if np.any(E <= 0):
        raise ValueError(f"isotropic_stiffness: expected E > 0, found {E}")
    if np.any((nu <= -1.0) | (nu >= 0.5)):
        raise ValueError(f"isotropic_stiffness: expected -1 < nu < 0.5, found {nu}")
    lam = E * nu / ((1 + nu) * (1 - 2 * nu))
    mu = E / (2 * (1 + nu))
    return isotropic_stiffness_lame(lam, mu)


def isotropic_stiffness_lame(lam, mu):
    """Isotropic Voigt stiffness from the Lamé constants (no range check: zero is allowed, voids).

    Args:
        lam: first Lamé constant, shape ``(...)`` (Pa).
        mu: shear modulus, shape ``(...)`` (Pa).

    Returns:
        Voigt stiffness, shape ``(..., 6, 6)`` (Pa).
    """
    lam, mu = np.broadcast_arrays(np.asarray(lam, float), np.asarray(mu, float))
    C = np.zeros(lam.shape + (6, 6))
    C[..., :3, :3] = lam[..., None, None]
    for a in range(3):
        C[..., a, a] += 2 * mu
        C[..., 3 + a, 3 + a] = mu
    return C


def isotropic_stiffness_kg(K, G):
    """Isotropic Voigt stiffness from bulk and shear moduli.

    Args:
        K: bulk modulus, shape ``(...)`` (Pa).
        G: shear modulus, shape ``(...)`` (Pa).

    Returns:
        Voigt stiffness, shape ``(..., 6, 6)`` (Pa).
    """
    K = np.asarray(K, float)
    G = np.asarray(G, float)
    return isotropic_stiffness_lame(K - 2.0 * G / 3.0, G)


def isotropic_conductivity(k):
    """Isotropic conductivity tensor ``k δ_ij``.

    Args:
        k: conductivity, shape ``(...)`` (W/m/K), ``k >= 0``.

    Returns:
        Tensor, shape ``(..., 3, 3)`` (W/m/K).

    Raises:
        ValueError: for a negative conductivity.
    """
    k = np.asarray(k, dtype=float)
    if np.any(k < 0):
        raise ValueError(f"isotropic_conductivity: expected k >= 0, found {k}")
    return k[..., None, None] * np.eye(3)


def _axis_rotation(axis):
    """Proper cyclic permutation R with ``R e1 = e_axis``."""
    if axis not in (0, 1, 2):
        raise ValueError(f"axis: expected 0, 1 or 2, found {axis!r}")
    R = np.zeros((3, 3))
    for a in range(3):
        R[(a + axis) % 3, a] = 1.0
    return R


def transversely_isotropic_stiffness(E1, E2, G12, nu12, nu23, axis=0):
    """Transversely isotropic Voigt stiffness with symmetry axis ``axis`` (Pa).

    The local compliance (axis 1 = symmetry axis) is, with ``G23 = E2/(2(1+ν23))`` and
    ``ν_ij = −S_ji/S_ii`` (eq. 4.21)::

        S11 = 1/E1, S22 = S33 = 1/E2, S12 = S13 = −ν12/E1, S23 = −ν23/E2,
        S44 = 1/G23, S55 = S66 = 1/G12.

    Args:
        E1: axial Young's modulus, shape ``(...)`` (Pa).
        E2: transverse Young's modulus, shape ``(...)`` (Pa).
        G12: axial shear modulus, shape ``(...)`` (Pa).
        nu12: axial-transverse Poisson ratio (1).
        nu23: transverse Poisson ratio (1).
        axis: global axis (0, 1, 2) of the symmetry axis.

    Returns:
        Voigt stiffness, shape ``(..., 6, 6)`` (Pa).

    Raises:
        ValueError: for a non-positive-definite set of constants or a bad axis.
    """
    E1, E2, G12, nu12, nu23 = np.broadcast_arrays(*(np.asarray(v, float)
                                                    for v in (E1, E2, G12, nu12, nu23)))
    R = _axis_rotation(axis)
    if np.any(E1 <= 0) or np.any(E2 <= 0) or np.any(G12 <= 0):
        raise ValueError("transversely_isotropic_stiffness: expected E1, E2, G12 > 0, found "
                         f"{E1}, {E2}, {G12}")
    G23 = E2 / (2 * (1 + nu23))
    S = np.zeros(E1.shape + (6, 6))
    S[..., 0, 0] = 1 / E1
    S[..., 1, 1] = S[..., 2, 2] = 1 / E2
    S[..., 0, 1] = S[..., 1, 0] = S[..., 0, 2] = S[..., 2, 0] = -nu12 / E1
    S[..., 1, 2] = S[..., 2, 1] = -nu23 / E2
    S[..., 3, 3] = 1 / G23
    S[..., 4, 4] = S[..., 5, 5] = 1 / G12
    if np.any(np.linalg.eigvalsh(compliance_voigt_to_mandel(S)) <= 0):
        raise ValueError("transversely_isotropic_stiffness: expected a positive-definite "
                         f"compliance, found E1={E1}, E2={E2}, G12={G12}, nu12={nu12}, nu23={nu23}")
    return rotate_stiffness(np.linalg.inv(S), R)


def engineering_constants(C6):
    """Engineering constants of an (orthotropic) Voigt stiffness (eq. 4.21, spec 04 §2.7).

    ``S = inv(C6)``; ``E_i = 1/S_ii``, ``G23 = 1/S44``, ``G13 = 1/S55``, ``G12 = 1/S66``,
    ``ν_ij = −S_ji E_i``.

    Args:
        C6: Voigt stiffness, shape ``(..., 6, 6)`` (Pa).

    Returns:
        Dict with keys ``E1, E2, E3, G12, G13, G23`` (Pa) and ``nu12, nu13, nu23`` (1), each of
        shape ``(...)`` (floats for a single matrix).
    """
    C6 = _check_last(C6, (6, 6), "C6")
    S = np.linalg.inv(C6)
    E = [1.0 / S[..., i, i] for i in range(3)]
    out = {"E1": E[0], "E2": E[1], "E3": E[2],
           "G12": 1.0 / S[..., 5, 5], "G13": 1.0 / S[..., 4, 4], "G23": 1.0 / S[..., 3, 3],
           "nu12": -S[..., 1, 0] * E[0], "nu13": -S[..., 2, 0] * E[0],
           "nu23": -S[..., 2, 1] * E[1]}
    if C6.ndim == 2:
        out = {k: float(v) for k, v in out.items()}
    return out


def rotate_tensor4(C, R):
    """Active rotation of a 4th-order tensor ``C'_ijkl = R_ia R_jb R_kc R_ld C_abcd``.

    Args:
        C: tensor, shape ``(..., 3, 3, 3, 3)``.
        R: rotation matrices, shape ``(..., 3, 3)`` (broadcast against ``C``).

    Returns:
        Rotated tensor, shape ``(..., 3, 3, 3, 3)``.
    """
    return np.einsum("...ia,...jb,...kc,...ld,...abcd->...ijkl", R, R, R, R, C)


def rotate_tensor2(t, R):
    """Active rotation of a 2nd-order tensor ``t' = R t Rᵀ``; shapes ``(..., 3, 3)``."""
    return np.einsum("...ia,...jb,...ab->...ij", R, R, t)


def rotate_stiffness(C6, R):
    """Rotate a Voigt stiffness: ``C'_ijkl = R_ia R_jb R_kc R_ld C_abcd`` (active rotation).

    A material whose local axis 1 points along ``R e1`` in the global frame has global stiffness
    ``rotate_stiffness(C_local, R)``.

    Args:
        C6: Voigt stiffness, shape ``(..., 6, 6)`` (Pa).
        R: proper orthogonal matrices, shape ``(..., 3, 3)``.

    Returns:
        Rotated Voigt stiffness, shape ``(..., 6, 6)`` (Pa).

    Raises:
        ValueError: if ``R`` is not orthogonal to 1e-8.
    """
    R = _check_last(R, (3, 3), "R")
    err = np.abs(np.einsum("...ki,...kj->...ij", R, R) - np.eye(3)).max()
    if err > 1e-8:
        raise ValueError(f"rotate_stiffness: expected an orthogonal R, found |RᵀR − I| = {err:.3g}")
    return stiffness_tensor_to_voigt(rotate_tensor4(stiffness_voigt_to_tensor(C6), R))


def isotropic_moduli(C6):
    """Bulk and shear moduli of an isotropic Voigt stiffness (projection, exact if isotropic).

    Args:
        C6: Voigt stiffness, shape ``(..., 6, 6)`` (Pa).

    Returns:
        ``(K, G)`` with ``K = C_iijj/9`` and ``G = (C_ijij − C_iijj/3)/10`` (Pa), shape ``(...)``.
    """
    C = stiffness_voigt_to_tensor(C6)
    ciijj = np.einsum("...iijj->...", C)
    cijij = np.einsum("...ijij->...", C)
    return ciijj / 9.0, (cijij - ciijj / 3.0) / 10.0
