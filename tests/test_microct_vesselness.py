# SPDX-License-Identifier: MIT
"""Frangi's vesselness at masked voxels (vesselness.py) against scikit-image's whole filter."""

import numpy as np
import pytest
from scipy import ndimage
from skimage.filters import frangi

from fenicsvoid.microct.vesselness import frangi_at


def _tubes(shape=(36, 44, 52)):
    """Two crossing bright tubes (a fibre cluster) padded as the pipeline pads a crop."""
    z, y, x = np.mgrid[:shape[0], :shape[1], :shape[2]]
    mask = (y - 22) ** 2 + (x - 26) ** 2 < 16
    mask |= (z - 18) ** 2 + (y - 8 - 0.4 * x) ** 2 < 9
    return np.pad(mask, 6)


@pytest.mark.parametrize("sigmas", [[1.0, 2.0, 3.0], [1.5], [0.8, 2.4]])
def test_equals_scikit_image_inside_a_cluster(sigmas):
    mask = _tubes()
    image = ndimage.distance_transform_edt(mask)  # the pipeline's default cluster intensity
    expected = frangi(image, sigmas=sigmas, black_ridges=False)[mask]
    got = frangi_at(image, mask, sigmas)
    assert got.shape == (mask.sum(),) and got.max() > 0
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-15 * expected.max())


def test_equals_scikit_image_on_noise_and_a_sparse_mask():
    rng = np.random.default_rng(3)
    image = rng.random((20, 24, 28))
    mask = rng.random(image.shape) < 0.05
    expected = frangi(image, sigmas=[1, 2], black_ridges=False)[mask]
    np.testing.assert_allclose(frangi_at(image, mask, [1, 2]), expected, rtol=1e-12,
                               atol=1e-15 * expected.max())


def test_a_tube_responds_most_on_its_axis():
    z, y, x = np.mgrid[:30, :30, :40]
    r2 = (z - 15) ** 2 + (y - 15) ** 2
    mask = r2 < 25
    v = frangi_at(ndimage.distance_transform_edt(mask), mask, [1.0, 2.0])
    r2 = r2[mask]
    middle = (x[mask] > 8) & (x[mask] < 31)  # away from the flat ends
    assert v[middle & (r2 == 0)].min() > v[middle & (r2 >= 16)].max()


def test_empty_mask_and_bad_input():
    image = np.zeros((5, 6, 7))
    assert frangi_at(image, np.zeros(image.shape, bool), [1.0]).size == 0
    with pytest.raises(ValueError, match="3-D image"):
        frangi_at(np.zeros((5, 6)), np.zeros((5, 6), bool), [1.0])
    with pytest.raises(ValueError, match="3-D image"):
        frangi_at(image, np.zeros((5, 6, 8), bool), [1.0])
    with pytest.raises(ValueError, match="non-negative scales"):
        frangi_at(image, np.ones(image.shape, bool), [-1.0])
    with pytest.raises(ValueError, match="non-negative scales"):
        frangi_at(image, np.ones(image.shape, bool), [])


def _whole_hessian(image, sigma):
    """scikit-image 0.19's ``hessian_matrix(image, sigma, order="rc", mode="reflect")``.

    On 0.19 itself; on later versions (whose Frangi uses Gaussian derivatives instead) its
    0.19 formula: the smoothed image's nested ``np.gradient``.
    """
    from itertools import combinations_with_replacement

    from fenicsvoid.microct.vesselness import _gaussian_derivatives

    if not _gaussian_derivatives():
        from skimage.feature import hessian_matrix

        return hessian_matrix(image, sigma=sigma, order="rc", mode="reflect", cval=0)
    gradients = np.gradient(ndimage.gaussian_filter(image, sigma, mode="reflect", cval=0))
    return [np.gradient(gradients[a0], axis=a1)
            for a0, a1 in combinations_with_replacement(reversed(range(3)), 2)]


@pytest.mark.parametrize("box", [(slice(7, 20), slice(5, 30), slice(9, 31)),
                                 (slice(0, 3), slice(0, 33), slice(25, 40)),
                                 (slice(0, 27), slice(0, 33), slice(0, 40)),
                                 (slice(13, 14), slice(1, 2), slice(38, 40))])
def test_hessian_on_a_box_is_scikit_images_bit_for_bit(box):
    """The legacy Hessian smoothed with each pass cropped to the box + 2 voxels: the whole
    filter's values on the box, exactly, inside the image and where the box meets its faces."""
    from fenicsvoid.microct.vesselness import _legacy_hessian

    image = np.random.default_rng(5).random((27, 33, 40))
    for sigma in (0.8, 2.0, 3.0):
        want = [e[box] for e in _whole_hessian(image, sigma)]
        got = _legacy_hessian(image, sigma, box)
        assert len(got) == 6
        assert all(np.array_equal(g, w) for g, w in zip(got, want, strict=True))
