# SPDX-License-Identifier: MIT
"""Assessment metrics of spec 03 §4: Eqs. (3.1)–(3.6) and the distribution fits.

All functions take label or mask volumes (P, M, N) and an explicit voxel size ``spacing`` (m);
vectors and tensors they return are in the frame they are given (the callers convert index
frame → physical frame with :func:`fenicsvoid.microct.io.index_to_physical`).

Choices the spec leaves open:

* **Voxel-face area** (Eq. 3.4, l. 823): faces between a component voxel and a 6-neighbour
  outside the component, with the volume padded by background, so faces on the ROI boundary
  count. On this scale a digital ball tends to Φ = 2/3 and any axis-aligned box of voxels has
  Φ = (π/6)^(1/3) (spec 03 §4.4 [DERIVED]).
* **Marching-cubes sphericity** (not the dissertation's): ``skimage.measure.marching_cubes`` on
  the zero-padded binary crop at level 0.5 and ``mesh_surface_area``; about 0.91–0.92 on binary
  balls of radius ≥ 5 (spec 03 V20), so it is not a "true" sphericity either. With the voxel
  volume V of Eq. 3.4 it exceeds 1 on voids of a few voxels (the level-0.5 surface encloses
  less than V: a single voxel gives an octahedron), so its mean over a population of small
  voids can be above 1. PoreSpy's ``regionprops_3D`` smooths the mask with a ball before
  marching cubes and gives another scale again (``scripts/bench_microct.py`` compares them).
* **Fits** (§4.5): Gamma, Weibull and lognormal with ``floc = 0`` by maximum likelihood
  (scipy.stats); the best has the largest log-likelihood (same parameter count ⇒ same as AIC).
  Parameters are stored by name (shape, scale, mu, sigma), never as α/β (A6). Fewer than 3
  distinct positive values give no fit (None), not an error.
* **Histograms** use Freedman–Diaconis bins (``numpy.histogram_bin_edges(..., "fd")``), at least
  one bin.
"""

import functools
import math
import warnings

import numpy as np
from scipy import ndimage, stats

from fenicsvoid.microct.io import check_spacing
from fenicsvoid.orientation.eigen import fast_smallest_eigenvector

__all__ = ["FITS", "PHASES", "best_fit", "component_table", "cropped_gaussian",
           "equivalent_diameter", "face_counts", "fd_histogram", "fit_distribution",
           "marching_cubes_area", "orientation_tensors", "pdf", "phase_fractions",
           "principal_direction", "sphericity", "structure_orientation_sum",
           "structure_tensor_orientation"]

PHASES = {"matrix": 0, "fibre": 1, "void": 2}
"""Phase name → label (spec 03 §2)."""


def phase_fractions(labels):
    """Volume fractions ϑ_p = V_p/V of the three phases (Eq. 3.1); they sum to 1 exactly.

    Args:
        labels: integer labels (P, M, N), 0 matrix / 1 fibre / 2 void.

    Returns:
        dict ``{"matrix", "fibre", "void"}`` → fraction in [0, 1].

    Raises:
        ValueError: labels outside {0, 1, 2}.
    """
    labels = np.asarray(labels)
    counts = np.bincount(labels.ravel().astype(np.intp, copy=False), minlength=3)
    if counts.size > 3:
        raise ValueError(f"labels: expected values 0, 1, 2, found up to {counts.size - 1}")
    total = labels.size
    return {name: counts[k] / total for name, k in PHASES.items()}


def face_counts(label_image):
    """Voxel faces of every component against anything outside it (Eq. 3.4, l. 823).

    Args:
        label_image: integer component labels (P, M, N), 0 = background.

    Returns:
        int64 array (n + 1,): entry j is the number of exposed faces of component j
        (entry 0 is meaningless), counting faces on the volume boundary.
    """
    lab = np.pad(np.asarray(label_image), 1)
    n = int(lab.max())
    faces = np.zeros(n + 1, np.int64)
    for axis in range(3):
        a = lab[(slice(None),) * axis + (slice(None, -1),)]
        b = lab[(slice(None),) * axis + (slice(1, None),)]
        diff = a != b
        faces += np.bincount(a[diff].ravel(), minlength=n + 1)
        faces += np.bincount(b[diff].ravel(), minlength=n + 1)
    faces[0] = 0
    return faces


def equivalent_diameter(volume):
    """Equivalent-sphere diameter d = (6V/π)^(1/3) (Eq. 3.3).

    Args:
        volume: component volume(s), any unit³ (m³ gives m).

    Returns:
        Diameter(s), same length unit.
    """
    return np.cbrt(6.0 * np.asarray(volume, float) / math.pi)


def sphericity(volume, area):
    """Wadell sphericity Φ = (36πV²)^(1/3)/A (Eq. 3.4).

    Args:
        volume: V, unit³.
        area: A, unit² (same length unit).

    Returns:
        Φ (dimensionless).

    Raises:
        ValueError: a non-positive area.
    """
    volume, area = np.asarray(volume, float), np.asarray(area, float)
    if np.any(area <= 0):
        raise ValueError("area: expected positive surface areas")
    return np.cbrt(36.0 * math.pi * volume ** 2) / area


_MC_MEMO_VOXELS = 125
"""Crops of at most this many voxels have their area remembered (:func:`marching_cubes_area`)."""


def marching_cubes_area(mask, *, spacing=1.0):
    """Surface area of a binary object by marching cubes at level 0.5 on a zero-padded crop.

    Most voids are a few voxels and their shapes repeat (at 256³ of a bead, 9428 of 9838
    voids fit in 125 voxels, in 2052 distinct shapes): the area of a small crop is computed
    once per shape and spacing and remembered (the same number, without the mesh).

    Args:
        mask: boolean (P, M, N).
        spacing: voxel size, m.

    Returns:
        Area, m².
    """
    h = check_spacing(spacing)
    mask = np.asarray(mask, bool)
    if mask.size <= _MC_MEMO_VOXELS:
        return _small_area(mask.shape, np.packbits(mask, axis=None).tobytes(), h)
    return _area(mask, h)


def _area(mask, h):
    from skimage import measure

    padded = np.pad(np.asarray(mask, np.float32), 1)
    verts, faces, _, _ = measure.marching_cubes(padded, level=0.5, spacing=(h, h, h))
    return float(measure.mesh_surface_area(verts, faces))


@functools.lru_cache(maxsize=1 << 16)
def _small_area(shape, bits, h):
    mask = np.unpackbits(np.frombuffer(bits, np.uint8), count=math.prod(shape))
    return _area(mask.reshape(shape).astype(bool), h)


def component_table(label_image, *, spacing, marching_cubes=False):
    """Volume, voxel-face area, sphericities and border contact of every component.

    Args:
        label_image: integer labels (P, M, N), components 1..n.
        spacing: voxel size, m.
        marching_cubes: also compute the marching-cubes sphericity.

    Returns:
        dict of arrays (n,): ``voxels``, ``volume`` (m³), ``faces``, ``area`` (m²),
        ``equivalent_diameter`` (m), ``sphericity`` (voxel faces, Eq. 3.4),
        ``sphericity_mc`` (NaN unless asked), ``touches_border`` (bool), ``centroid``
        (n, 3) index coordinates.
    """
    h = check_spacing(spacing)
    lab = np.asarray(label_image)
    n = int(lab.max()) if lab.size else 0
    voxels = np.bincount(lab.ravel(), minlength=n + 1)[1:].astype(np.int64)
    faces = face_counts(lab)[1:]
    volume = voxels * h ** 3
    area = faces * h ** 2
    border = np.zeros(n + 1, bool)
    for axis in range(3):
        for index in (0, -1):
            border[np.unique(np.take(lab, index, axis=axis))] = True
    index = np.arange(1, n + 1)
    centroid = (np.array(ndimage.center_of_mass(np.ones_like(lab, np.uint8), lab, index))
                .reshape(-1, 3) if n else np.zeros((0, 3)))
    mc = np.full(n, np.nan)
    if marching_cubes and n:
        for j, sl in enumerate(ndimage.find_objects(lab)):
            if sl is None:
                continue
            mc[j] = marching_cubes_area(lab[sl] == j + 1, spacing=h)
        mc = sphericity(volume, mc)
    return {"voxels": voxels, "volume": volume, "faces": faces, "area": area,
            "equivalent_diameter": equivalent_diameter(volume),
            "sphericity": sphericity(volume, area) if n else np.zeros(0),
            "sphericity_mc": mc, "touches_border": border[1:], "centroid": centroid}


def orientation_tensors(directions, lengths):
    """Length-weighted 2nd and 4th moments of fibre directions (Eqs. 3.5–3.6).

    a_ij = Σ l_k p_i p_j / Σ l_k, a_ijkl = Σ l_k p_i p_j p_k p_l / Σ l_k.

    Args:
        directions: unit vectors (n, 3) (sign irrelevant).
        lengths: weights l_k (n,), any length unit, ≥ 0 with a positive sum.

    Returns:
        ``(a2, a4)``: (3, 3) and (3, 3, 3, 3); NaN-filled when there are no segments.

    Raises:
        ValueError: mismatched shapes or negative lengths.
    """
    p = np.asarray(directions, float).reshape(-1, 3)
    w = np.asarray(lengths, float).ravel()
    if p.shape[0] != w.size:
        raise ValueError(f"lengths: expected {p.shape[0]} weights, found {w.size}")
    if np.any(w < 0):
        raise ValueError("lengths: expected non-negative weights")
    if w.size == 0 or w.sum() == 0:
        return np.full((3, 3), np.nan), np.full((3, 3, 3, 3), np.nan)
    p = p / np.linalg.norm(p, axis=1, keepdims=True)
    w = w / w.sum()
    a2 = np.einsum("k,ki,kj->ij", w, p, p)
    a4 = np.einsum("k,ki,kj,kl,km->ijlm", w, p, p, p, p)
    return a2, a4


def structure_tensor_orientation(image, mask, *, sigma=1.0, rho=2.0, slab=128):
    """Volume-weighted orientation tensor from the local structure tensor (a cross-check).

    Not in the dissertation (spec 03 §4.6): at every voxel of ``mask`` the fibre axis is the
    eigenvector of the *smallest* eigenvalue of the structure tensor
    S = G_ρ * (∇(G_σ * I) ⊗ ∇(G_σ * I)) (the grey value varies least along the fibre), and
    a_ij = ⟨p_i p_j⟩ over the masked voxels. It needs no skeleton, stitching or segmentation of
    single fibres, so it checks Eqs. (3.5)–(3.6) independently; it weights by volume, not by
    skeleton length, and is biased towards isotropy near tips and crossings, where S is not
    rank-2.

    Args:
        image: (P, M, N) grey volume, or the fibre indicator of a label volume.
        mask: (P, M, N) bool, the voxels averaged (the fibre phase).
        sigma: derivative (noise) scale σ, voxels.
        rho: integration scale ρ, voxels (≈ the fibre radius).
        slab: planes per chunk along axis 0 (memory: about 12 float32 copies of a slab).

    Returns:
        (3, 3) orientation tensor in the index frame; NaN-filled for an empty mask.

    Raises:
        ValueError: shapes differ or non-positive scales.
    """
    image = np.asarray(image)
    mask = np.asarray(mask, bool)
    if image.shape != mask.shape or image.ndim != 3:
        raise ValueError(f"mask: expected the shape of image {image.shape}, found {mask.shape}")
    if not (sigma > 0 and rho > 0 and slab >= 1):
        raise ValueError(f"sigma, rho: expected positive scales, found {sigma}, {rho}")
    halo = int(math.ceil(4.0 * (sigma + rho))) + 2
    acc, n = np.zeros((3, 3)), 0
    P = image.shape[0]
    for start in range(0, P, slab):
        stop = min(P, start + slab)
        if not mask[start:stop].any():
            continue
        lo, hi = max(0, start - halo), min(P, stop + halo)
        a, k = structure_orientation_sum(image[lo:hi], mask[start:stop],
                                         (slice(start - lo, stop - lo),), sigma, rho)
        acc += a
        n += k
    if n == 0:
        return np.full((3, 3), np.nan)
    return acc / n


def cropped_gaussian(image, sigma, keep, mode="nearest"):
    """``ndimage.gaussian_filter(image, sigma, mode=mode)[keep]``, cropped between passes.

    The filter is one 1-D pass per axis, in axis order, each along lines the others do not
    mix: after the pass along an axis only ``keep``'s range of that axis is kept. The same
    values bit for bit, with fewer outputs (10 % on a 256³ block with a 14-voxel halo).
    ``keep`` may name the leading axes only (the in-memory slabs crop axis 0).
    """
    keep = tuple(keep) + (slice(None),) * (image.ndim - len(keep))
    out = image
    for axis, k in enumerate(keep):
        out = ndimage.gaussian_filter1d(out, sigma, axis=axis, mode=mode)
        out = out[(slice(None),) * axis + (k,)]
    return out


def _integrate(product, rho, inner):
    """S10's ρ-Gaussian of a gradient product on ``inner`` (:func:`cropped_gaussian`)."""
    return cropped_gaussian(product, rho, inner)


def structure_orientation_sum(block, mask, inner, sigma, rho):
    """Σ p pᵀ of the structure tensor's fibre axes over the masked voxels of a block.

    The step that :func:`structure_tensor_orientation` makes per slab and the chunked
    pipeline per chunk: smoothing, gradient and integration on ``block`` (which holds the
    halo), the fibre axis (:func:`fenicsvoid.orientation.eigen.fast_smallest_eigenvector`, closed
    form) at the voxels of ``mask``, the part ``block[inner]`` without the halo.

    Args:
        block: grey (or indicator) values with the halo.
        mask: bool of ``block[inner]``'s shape.
        inner: tuple of slices of ``block``.
        sigma: derivative scale, voxels.
        rho: integration scale, voxels.

    Returns:
        ``(sum (3, 3), voxels)``.
    """
    m = np.asarray(mask, bool)
    if not m.any():
        return np.zeros((3, 3)), 0
    smooth = ndimage.gaussian_filter(np.asarray(block).astype(np.float32), sigma,
                                     mode="nearest")
    grad = np.gradient(smooth)
    S = np.empty((int(m.sum()), 3, 3))
    for i in range(3):
        for j in range(i, 3):
            sij = _integrate(grad[i] * grad[j], rho, inner)
            S[:, i, j] = S[:, j, i] = sij[m]
    p = fast_smallest_eigenvector(S)
    return p.T @ p, int(p.shape[0])


def principal_direction(a2):
    """Eigenvector of the largest eigenvalue of a (sign: largest component positive)."""
    lam, vec = np.linalg.eigh(np.asarray(a2, float))
    v = vec[:, -1]
    return v * (1.0 if v[np.argmax(np.abs(v))] >= 0 else -1.0)


def fd_histogram(values, *, weights=None):
    """Histogram with Freedman–Diaconis bins.

    Args:
        values: samples (n,).
        weights: optional weights (n,).

    Returns:
        ``(counts, edges)``; empty arrays for no samples.
    """
    x = np.asarray(values, float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return np.zeros(0), np.zeros(0)
    edges = np.histogram_bin_edges(x, bins="fd") if np.ptp(x) > 0 else np.array(
        [x[0] - 0.5, x[0] + 0.5])
    if len(edges) > 201:  # FD with heavy ties: cap at 200 bins
        edges = np.linspace(x.min(), x.max(), 201)
    return np.histogram(x, bins=edges, weights=weights)[0], edges


FITS = ("gamma", "weibull", "lognormal")
"""Candidate distributions of spec 03 §4.5."""


def fit_distribution(values, family):
    """Maximum-likelihood fit with location 0 (spec 03 §4.5), parameters by name (A6).

    Args:
        values: positive samples (n,).
        family: ``"gamma"`` (shape, scale), ``"weibull"`` (shape, scale) or ``"lognormal"``
            (mu, sigma of ln x).

    Returns:
        dict with the named parameters, ``loglik`` and ``n``; None with fewer than 3 distinct
        positive values.

    Raises:
        ValueError: unknown family.
    """
    if family not in FITS:
        raise ValueError(f"family: expected one of {', '.join(FITS)}, found {family!r}")
    x = np.asarray(values, float)
    x = x[np.isfinite(x) & (x > 0)]
    if np.unique(x).size < 3:
        return None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        if family == "gamma":
            shape, _, scale = stats.gamma.fit(x, floc=0)
            ll = stats.gamma.logpdf(x, shape, 0, scale).sum()
            out = {"shape": shape, "scale": scale}
        elif family == "weibull":
            shape, _, scale = stats.weibull_min.fit(x, floc=0)
            ll = stats.weibull_min.logpdf(x, shape, 0, scale).sum()
            out = {"shape": shape, "scale": scale}
        else:
            sigma, _, scale = stats.lognorm.fit(x, floc=0)
            ll = stats.lognorm.logpdf(x, sigma, 0, scale).sum()
            out = {"mu": math.log(scale), "sigma": sigma}
    out.update({"loglik": float(ll), "n": int(x.size)})
    return {k: float(v) if k != "n" else v for k, v in out.items()}


def best_fit(values):
    """Fit all of :data:`FITS` and name the best by log-likelihood (§4.5).

    Args:
        values: positive samples.

    Returns:
        dict ``{"best": name or None, "gamma": ..., "weibull": ..., "lognormal": ...}``.
    """
    fits = {family: fit_distribution(values, family) for family in FITS}
    scored = [(f["loglik"], k) for k, f in fits.items() if f is not None]
    fits["best"] = max(scored)[1] if scored else None
    return fits


def pdf(fit, family, x):
    """Density of a fit from :func:`fit_distribution` at x."""
    if family == "gamma":
        return stats.gamma.pdf(x, fit["shape"], 0, fit["scale"])
    if family == "weibull":
        return stats.weibull_min.pdf(x, fit["shape"], 0, fit["scale"])
    return stats.lognorm.pdf(x, fit["sigma"], 0, math.exp(fit["mu"]))
