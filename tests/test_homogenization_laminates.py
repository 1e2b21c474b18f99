# SPDX-License-Identifier: MIT
"""The laminate's closed forms (spec 04 V3) against independent limits.

Identical layers give the phase back; the normal axis is a relabelling of axes; isotropic
layers give Backus's moduli (normal P-wave and shear moduli in series, in-plane shear in
parallel, C11 = ⟨M − λ²/M⟩ + ⟨λ/M⟩²/⟨1/M⟩); the result is symmetric and positive definite and
lies between the Reuss and Voigt averages. (The FE reproduction is test_homogenization_fea.)
"""

import numpy as np
import pytest

from fenicsvoid.homogenization import bounds, tensors
from fenicsvoid.homogenization.laminates import laminate_conductivity, laminate_stiffness

pytestmark = pytest.mark.skip_in_parallel

C_M = tensors.isotropic_stiffness(2.55e9, 0.35)
C_F = tensors.transversely_isotropic_stiffness(230e9, 15e9, 24e9, 0.2, 0.3, axis=0)
C_ISO_F = tensors.isotropic_stiffness(70e9, 0.22)


def _lame(C):
    return C[0, 1], C[3, 3]  # λ, μ


def test_identical_layers_are_the_phase():
    np.testing.assert_allclose(laminate_stiffness([0.3, 0.7], [C_F, C_F]), C_F, rtol=1e-12)


@pytest.mark.parametrize("normal, perm", [(0, (2, 1, 0)), (1, (0, 2, 1))])
def test_the_normal_axis_is_a_relabelling(normal, perm):
    """Layers normal to x_a are layers normal to x3 with the axes a and 3 exchanged."""
    # the Voigt permutation of an axis exchange: diagonal indices follow the axes, shears the
    # pairs of axes
    pair = {frozenset((1, 2)): 3, frozenset((0, 2)): 4, frozenset((0, 1)): 5}
    index = list(perm) + [pair[frozenset((perm[i], perm[j]))]
                          for i, j in ((1, 2), (0, 2), (0, 1))]
    swap = lambda C: np.asarray(C)[np.ix_(index, index)]  # noqa: E731
    c = [0.25, 0.75]
    got = laminate_stiffness(c, [C_M, C_F], normal=normal)
    ref = swap(laminate_stiffness(c, [swap(C_M), swap(C_F)], normal=2))
    np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())


def test_isotropic_layers_give_backus_moduli():
    c = np.array([0.4, 0.6])
    lam, mu = np.array([_lame(C_M), _lame(C_ISO_F)]).T
    M = lam + 2 * mu
    got = laminate_stiffness(c, [C_M, C_ISO_F])
    assert got[2, 2] == pytest.approx(1 / (c @ (1 / M)), rel=1e-12)
    assert got[3, 3] == pytest.approx(1 / (c @ (1 / mu)), rel=1e-12)
    assert got[4, 4] == pytest.approx(1 / (c @ (1 / mu)), rel=1e-12)
    assert got[5, 5] == pytest.approx(c @ mu, rel=1e-12)
    c11 = c @ (M - lam ** 2 / M) + (c @ (lam / M)) ** 2 / (c @ (1 / M))
    assert got[0, 0] == pytest.approx(c11, rel=1e-12)
    assert got[1, 1] == pytest.approx(c11, rel=1e-12)
    assert got[0, 2] == pytest.approx((c @ (lam / M)) / (c @ (1 / M)), rel=1e-12)


def test_symmetric_positive_and_between_reuss_and_voigt():
    c = [0.2, 0.5, 0.3]
    phases = [C_M, C_F, C_ISO_F]
    got = laminate_stiffness(c, phases, normal=1)
    np.testing.assert_allclose(got, got.T, rtol=1e-12, atol=1e-9)
    assert np.linalg.eigvalsh(got).min() > 0
    voigt, reuss = bounds.voigt_reuss(c, phases)
    # in Mandel form, C_Reuss ≤ C* ≤ C_Voigt in the order of quadratic forms
    m = tensors.voigt_to_mandel
    assert np.linalg.eigvalsh(m(voigt) - m(got)).min() > -1e-6 * np.abs(voigt).max()
    assert np.linalg.eigvalsh(m(got) - m(reuss)).min() > -1e-6 * np.abs(voigt).max()


def test_conductivity_parallel_and_series():
    k = laminate_conductivity([0.25, 0.75], [0.17, 7.0], normal=0)
    assert k[1, 1] == k[2, 2] == pytest.approx(0.25 * 0.17 + 0.75 * 7.0, rel=1e-14)
    assert k[0, 0] == pytest.approx(1 / (0.25 / 0.17 + 0.75 / 7.0), rel=1e-14)
    assert laminate_conductivity([0.5, 0.5], [0.0, 1.0])[2, 2] == 0.0


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="summing to 1"):
        laminate_stiffness([0.3, 0.3], [C_M, C_F])
    with pytest.raises(ValueError, match="normal"):
        laminate_stiffness([0.5, 0.5], [C_M, C_F], normal=3)
    with pytest.raises(ValueError, match="one per phase"):
        laminate_conductivity([1.0], [0.1, 0.2])
