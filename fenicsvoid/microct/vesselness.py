# SPDX-License-Identifier: MIT
"""Frangi's vesselness (S5 b of spec 03 §3) at the voxels where it is used.

The pipeline thresholds the vesselness of a fibre cluster inside the cluster only (Otsu on the
response inside the component, :func:`fenicsvoid.microct.features._frangi_fragments`), but
``skimage.filters.frangi`` computes the eigenvalues of the Hessian at every voxel of the padded
bounding box: at 256³ that eigen-decomposition was half of S5, and the cluster fills a fraction
of its box. :func:`frangi_at` evaluates the same filter at the voxels of a mask only: the
Hessian from scikit-image's own ``hessian_matrix`` (Gaussian smoothing needs the whole box),
its eigenvalues and the vesselness formula at the masked voxels.

The formula is that of the installed scikit-image, whose versions differ (both in use: Debian
12 ships 0.19, Debian 13 0.25):

* **0.19**: Hessian by finite differences of the Gaussian-smoothed image, scaled by σ²;
  eigenvalues sorted by magnitude, λ1 ≤ λ2 ≤ λ3 in ``|·|``; R_A = (λ2/λ3)², ``R_B = λ1²/|λ2λ3|``,
  S² = Σλ² (a zero denominator replaced by 1e-10); V = (1 − e^{−R_A/2α²}) e^{−R_B/2β²}
  (1 − e^{−S²/2γ²}) with α = β = 0.5, γ = 15, and V = 0 where max(λ2, λ3) > 0 (bright ridges).
* **≥ 0.20**: Hessian by Gaussian-derivative filters of the negated image (bright ridges are
  made dark), unscaled; λ2, λ3 clipped below at 1e-10; R_A = λ2/λ3, ``R_B = |λ1|/√(λ2λ3)``,
  S = √Σλ²; V = (1 − e^{−R_A²/2α²}) e^{−R_B²/2β²} (1 − e^{−S²/2γ²}) with γ = max S / 2 over the
  whole image at the first scale.

With 0.19 the Hessian is computed on the mask's bounding box only (:func:`_legacy_hessian`):
the Gaussian's three 1-D passes each cropped, after their pass, to the box and the two voxels
the nested finite differences reach beyond it; the same values bit for bit. The pipeline
pads a cluster by 3σ, so the box is about half of the padded crop.

The maximum over the scales is returned. The values equal scikit-image's at the masked voxels
(the same Hessian and the same batched ``eigvalsh``); with ≥ 0.20, γ comes from the Frobenius
norm of the Hessian over the image, which equals max √Σλ² up to rounding.
"""

import functools
import inspect

import numpy as np
from scipy import ndimage

__all__ = ["frangi_at"]

_ALPHA = _BETA = 0.5
_GAMMA_LEGACY = 15.0
_TINY = 1e-10


def _hessian(image, sigma, gaussian_derivatives):
    from skimage.feature import hessian_matrix

    if gaussian_derivatives:
        return hessian_matrix(image, sigma, mode="reflect", cval=0,
                              use_gaussian_derivatives=True)
    return hessian_matrix(image, sigma=sigma, order="rc", mode="reflect", cval=0)


def _legacy_hessian(image, sigma, box):
    """scikit-image 0.19's ``hessian_matrix(image, sigma, order="rc", mode="reflect")[k][box]``.

    The smoothing is ``ndimage.gaussian_filter``'s passes (axis 0, 1, 2, truncated at 4σ),
    each cropped after its pass to ``box`` widened by the 2 voxels of ``np.gradient`` applied
    twice (central differences; a one-sided difference only where the image itself ends, as
    in the whole filter). Elements in scikit-image's order.
    """
    from itertools import combinations_with_replacement

    reach = tuple(slice(max(0, b.start - 2), min(n, b.stop + 2))
                  for b, n in zip(box, image.shape, strict=True))
    from fenicsvoid.microct.metrics import cropped_gaussian

    smooth = cropped_gaussian(image, sigma, reach, mode="reflect")
    gradients = np.gradient(smooth)
    inner = tuple(slice(b.start - r.start, b.stop - r.start)
                  for b, r in zip(box, reach, strict=True))
    return [np.gradient(gradients[a0], axis=a1)[inner]
            for a0, a1 in combinations_with_replacement(reversed(range(image.ndim)), 2)]


@functools.lru_cache(maxsize=1)
def _gaussian_derivatives():
    """Whether the installed scikit-image's Frangi uses Gaussian derivatives (≥ 0.20)."""
    from skimage.feature import hessian_matrix

    return "use_gaussian_derivatives" in inspect.signature(hessian_matrix).parameters


def _eigenvalues(elements, mask, scale=1.0):
    """Eigenvalues (3, n) of ``scale``·H at the masked voxels, each column sorted by magnitude.

    The scale multiplies the masked entries only (the same products as scaling the whole
    arrays first, as scikit-image 0.19 does).
    """
    h = np.empty((int(mask.sum()), 3, 3), elements[0].dtype)
    for (row, col), e in zip(((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)), elements,
                             strict=True):
        h[:, row, col] = h[:, col, row] = e[mask] if scale == 1.0 else scale * e[mask]
    eig = np.linalg.eigvalsh(h)[..., ::-1].T  # decreasing, as scikit-image
    return np.take_along_axis(eig, np.abs(eig).argsort(axis=0), axis=0)


def frangi_at(image, mask, sigmas):
    """Frangi's vesselness of bright ridges in a 3-D ``image``, at the voxels of ``mask``.

    Equal to ``skimage.filters.frangi(image, sigmas=sigmas, black_ridges=False)[mask]`` (module
    docstring).

    Args:
        image: (P, M, N) float array.
        mask: (P, M, N) bool, where the response is wanted.
        sigmas: the Gaussian scales, voxels.

    Returns:
        1-D array of the response at ``mask``'s voxels (C order).
    """
    from skimage.util import img_as_float

    image = np.asarray(image)
    mask = np.asarray(mask, bool)
    if image.ndim != 3 or mask.shape != image.shape:
        raise ValueError(f"a 3-D image and a mask of its shape, got {image.shape} and "
                         f"{mask.shape}")
    sigmas = np.asarray(list(sigmas), float)
    if sigmas.size == 0 or np.any(sigmas < 0):
        raise ValueError(f"non-negative scales, got {sigmas.tolist()}")
    modern = _gaussian_derivatives()
    if modern:  # frangi ≥ 0.20 casts (integers are not rescaled)
        image = image.astype(np.float32 if image.dtype == np.float32 else float, copy=False)
    else:  # 0.19 rescales integers to [0, 1] or [-1, 1]
        image = img_as_float(image)
    best = np.zeros(int(mask.sum()), image.dtype)
    if best.size == 0:
        return best
    gamma = None if modern else _GAMMA_LEGACY
    box = ndimage.find_objects(mask.view(np.uint8))[0]
    dark = -image if modern else None  # ≥ 0.20 filters the negated image (bright ridges)
    for sigma in sigmas:
        if modern:
            elements = _hessian(dark, sigma, True)
            if gamma is None:  # max √Σλ² = max Frobenius norm, over the whole image
                frob = sum(e * e * (1 if k in (0, 3, 5) else 2) for k, e in enumerate(elements))
                gamma = float(np.sqrt(frob.max())) / 2 or 1.0
            lam = _eigenvalues(elements, mask)
            l1 = lam[0]
            l2, l3 = np.maximum(lam[1:], _TINY)
            r_a = l2 / l3
            r_b = np.abs(l1) / np.sqrt(l2 * l3)
            s = np.sqrt((lam ** 2).sum(0))
            vals = 1.0 - np.exp(-(r_a ** 2) / (2 * _ALPHA ** 2), dtype=image.dtype)
            vals *= np.exp(-(r_b ** 2) / (2 * _BETA ** 2), dtype=image.dtype)
            vals *= 1.0 - np.exp(-(s ** 2) / (2 * gamma ** 2), dtype=image.dtype)
        else:
            lam = _eigenvalues(_legacy_hessian(image, sigma, box), mask[box], sigma ** 2)
            l1, l2, l3 = lam
            r_a = np.divide(l2, np.where(l3 == 0, _TINY, l3)) ** 2
            blob = np.abs(l2 * l3) ** 0.5
            r_b = np.divide(l1, np.where(blob == 0, _TINY, blob)) ** 2
            r_g = l1 ** 2 + l2 ** 2 + l3 ** 2
            vals = ((1 - np.exp(-r_a / (2 * _ALPHA ** 2))) * np.exp(-r_b / (2 * _BETA ** 2))
                    * (1 - np.exp(-r_g / (2 * gamma ** 2))))
            vals[np.maximum(l2, l3) > 0] = 0  # not a bright ridge
        np.maximum(best, vals.astype(image.dtype, copy=False), out=best)
    return best
