# SPDX-License-Identifier: MIT
"""The exact effective properties of a laminate (spec 04 §6 V3).

Layers of volume fractions ``c_r`` with a common normal: across the layers the traction
(σ_N) and along them the in-plane strain (ε_T) are continuous, so both are uniform, and the
effective stiffness follows in closed form from the phases' anisotropic stiffnesses, with
``N`` the Voigt components of the normal (σ_nn and the two shears that involve n) and ``T``
the other three:

* ``C*_NN = ⟨C_NN⁻¹⟩⁻¹``,
* ``C*_TN = ⟨C_TN C_NN⁻¹⟩ C*_NN``,
* ``C*_TT = ⟨C_TT⟩ − ⟨C_TN C_NN⁻¹ C_NT⟩ + ⟨C_TN C_NN⁻¹⟩ C*_NN ⟨C_NN⁻¹ C_NT⟩``.

Conduction: the in-plane conductivity is the arithmetic mean (parallel), the normal one the
harmonic mean (series), for isotropic phases. The voxel FE reproduces all of it to solver
tolerance when the interfaces lie on voxel planes (trilinear hexahedra and both tetrahedral
orders represent the piecewise-linear solution): the verification case V3, and the stress field
of the rve scene's ParaView output is this uniform σ_N.

Voigt order 11, 22, 33, 23, 13, 12 with engineering shear strains (the project's order,
:mod:`fenicsvoid.homogenization.tensors`); the formulae hold in it as they stand.
"""

import numpy as np

__all__ = ["laminate_conductivity", "laminate_stiffness"]

_SHEARS = {(1, 2): 3, (0, 2): 4, (0, 1): 5}
"""Voigt index of the shear component of each axis pair."""


def _normal_components(normal):
    if normal not in (0, 1, 2):
        raise ValueError(f"normal: expected the axis 0, 1 or 2, found {normal!r}")
    N = [normal] + [k for pair, k in sorted(_SHEARS.items(), key=lambda x: x[1])
                    if normal in pair]
    return N, [k for k in range(6) if k not in N]


def _fractions(fractions, n):
    c = np.asarray(fractions, float).ravel()
    if c.size != n:
        raise ValueError(f"fractions: expected one per phase ({n}), found {c.size}")
    if np.any(c < 0) or not np.isclose(c.sum(), 1.0, rtol=0, atol=1e-12):
        raise ValueError(f"fractions: expected non-negative fractions summing to 1, found {c}")
    return c


def laminate_stiffness(fractions, stiffnesses, *, normal=2):
    """Effective Voigt stiffness (6, 6) of a laminate (spec 04 V3).

    Args:
        fractions: (n,) volume fractions of the phases, summing to 1.
        stiffnesses: n Voigt stiffnesses (6, 6), any anisotropy.
        normal: the layers' normal axis (0, 1, 2).

    Returns:
        (6, 6) symmetric effective stiffness, in the phases' unit.

    Raises:
        ValueError: fractions that do not sum to 1 or are negative, the wrong number of
            stiffnesses, or a normal axis that is not 0, 1 or 2.
    """
    C = [np.asarray(s, float) for s in stiffnesses]
    if any(s.shape != (6, 6) for s in C):
        raise ValueError("stiffnesses: expected (6, 6) Voigt matrices")
    c = _fractions(fractions, len(C))
    N, T = _normal_components(normal)

    def avg(items):
        return sum(w * x for w, x in zip(c, items, strict=True))

    inv_nn = [np.linalg.inv(s[np.ix_(N, N)]) for s in C]
    C_NN = np.linalg.inv(avg(inv_nn))
    tn_inv = avg([s[np.ix_(T, N)] @ i for s, i in zip(C, inv_nn, strict=True)])
    inv_nt = avg([i @ s[np.ix_(N, T)] for s, i in zip(C, inv_nn, strict=True)])
    C_TT = (avg([s[np.ix_(T, T)] for s in C])
            - avg([s[np.ix_(T, N)] @ i @ s[np.ix_(N, T)] for s, i in zip(C, inv_nn, strict=True)])
            + tn_inv @ C_NN @ inv_nt)
    out = np.zeros((6, 6))
    out[np.ix_(N, N)] = C_NN
    out[np.ix_(T, N)] = tn_inv @ C_NN
    out[np.ix_(N, T)] = C_NN @ inv_nt
    out[np.ix_(T, T)] = C_TT
    return out


def laminate_conductivity(fractions, conductivities, *, normal=2):
    """Effective conductivity tensor (3, 3) of a laminate of isotropic phases.

    Args:
        fractions: (n,) volume fractions, summing to 1.
        conductivities: (n,) conductivities κ_r ≥ 0 (a zero one makes the normal value 0).
        normal: the layers' normal axis.

    Returns:
        Diagonal (3, 3): ⟨κ⟩ in the plane, ⟨1/κ⟩⁻¹ along the normal.
    """
    k = np.asarray(conductivities, float).ravel()
    c = _fractions(fractions, k.size)
    _normal_components(normal)
    if np.any(k < 0):
        raise ValueError(f"conductivities: expected non-negative values, found {k}")
    series = 0.0 if np.any((k == 0) & (c > 0)) else 1.0 / float(c[c > 0] @ (1.0 / k[c > 0]))
    out = np.diag(np.full(3, float(c @ k)))
    out[normal, normal] = series
    return out
