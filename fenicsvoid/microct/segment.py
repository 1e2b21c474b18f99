# SPDX-License-Identifier: MIT
"""S1 denoising and S3 three-phase segmentation of a grey-value volume (spec 03 §3).

Labels (uint8): **0 = matrix, 1 = fibre, 2 = void** (spec 03 §2). Grey values are never
rescaled: thresholds are in the volume's own units.

Choices the spec leaves open:

* **Histogram.** ``bins`` equal bins between the volume's minimum and maximum (for an integer
  volume whose range is smaller than ``bins``, one bin per integer). k-means and multi-Otsu
  both work on it, so thresholds are resolved to one bin width; a voxel is classed by which
  side of a threshold its value lies (``v < t1`` void, ``t1 ≤ v < t2`` matrix, ``v ≥ t2``
  fibre), which for k-means is "nearest centre".
* **Default classifier** ``"min_error"`` (not the dissertation's): k-means and multi-Otsu
  always make three classes, so a volume whose voids are a fraction of a per cent (a
  well-printed part), or absent, gets a "void" class cut out of the matrix peak (on an
  all-matrix histogram k-means puts ≈ 46 % of the voxels there, one giant void). Instead, the
  matrix is the dominant histogram peak, fitted as a Gaussian on its core (:func:`gaussian_peak`:
  weighted least squares of ln counts on a parabola within ±2σ, so voids and fibres, ≥ 6σ
  away in any volume a global threshold can segment, do not enter it). Voids are darker than
  the matrix and fibres brighter (spec 03 §1, Table 4.1; levels 0.2/0.5/0.8 in §7), so each
  phase is looked for on its own side (:func:`phase_evidence`): X = voxels beyond
  μ_m ∓ 4σ_m against the Gaussian tail λ there; present iff P(Poisson(λ) ≥ X) ≤ α = 1e-6 and
  X ≥ 2λ. The false-detection rate is α per phase and volume for a Gaussian matrix; the 2λ
  floor keeps a matrix tail up to twice the Gaussian (σ_m low by ln 2/16 ≈ 4 %) from being
  a phase. So the smallest phase found is ≈ 2·Q(4) = 6e-5 of the matrix (≈ 30 voxels at
  64³, the Poisson term dominating there); a smaller one is reported absent. A present
  phase is the Gaussian that, beside the fixed matrix Gaussian, best explains the counts
  beyond the cut (Poisson maximum likelihood, :func:`min_error_thresholds`); its threshold
  is the equal-density point of the two weighted Gaussians
  (Kittler–Illingworth's minimum-error, i.e. Bayes, threshold), moved away from the matrix
  where needed so that at most 0.05 matrix voxels are expected beyond it in the whole volume
  (a Neyman–Pearson bound: noise specks would be counted as voids), as long as that leaves
  98 % of the fitted phase beyond it. An absent phase has the threshold −inf (void) or +inf
  (fibre), fraction 0, centre NaN, and nothing is fitted.
  Considered and not taken: a 1-D Gaussian mixture with BIC over 1–3 components (EM spends
  a rare component on the matrix's shape when the matrix is not exactly Gaussian, and BIC's
  ln N penalty states no false-detection rate); ``skimage.filters`` (``threshold_multiotsu``,
  ``threshold_minimum``, ``threshold_li``) fixes the number of classes and has no presence
  test or Kittler–Illingworth threshold. Limits, measured on the synthetic volumes (spec 03
  §7): with contrast-to-noise Δ/σ_n ≥ 7.5 between neighbouring levels fractions are within
  2 % and void counts within 2 %. At Δ/σ_n = 6 no global threshold gives both: the full
  Neyman–Pearson bound would keep the counts and leave a fifth of the voids and fibres in the
  matrix, so the 98 % floor keeps the fraction and the threshold lets through noise specks
  (``expected_false`` of the result's ``detection``; the scene notes them) that the
  pipeline's ``min_void_voxels`` and ``min_fibre_voxels`` rules are for: fractions within
  2.2 %, and void counts within 1 % with ``min_void_voxels = 2`` (8–35 % too many with 1).
  Partial-volume blur of σ_b ≳ 0.7 voxel leaves a rare phase of small objects without a
  peak of its own: fractions are off by up to a third at σ_b = 1, or no grey value has more
  of the phase than of the matrix and a RuntimeError says so (k-means then makes a "void"
  class of 40–55 % of the volume). A matrix with heavier-than-Gaussian tails (streaks,
  rings) shows up as a phase; its evidence is in ``detection``. The matrix must be the most
  frequent grey value: a ROI mostly outside the bead (air) needs cropping or k-means.
* **k-means** (``imsegkmeans3``): 1-D Lloyd iterations on the weighted histogram from several
  starts (the 1/6, 1/2, 5/6 quantiles; k-means++ draws with a fixed seed), stopping when no
  centre moves by more than 1e-4 of the grey range; the start with the smallest within-class
  sum of squares wins. Multi-Otsu (``skimage.filters.threshold_multiotsu``) is the global
  optimum of the same objective on the same histogram.
* **Slabs.** Min/max, histogram and classification run over slabs of ``chunk`` planes, so a
  memory-mapped volume is never loaded whole; the output labels are uint8 (1 byte/voxel).
* **Outlier median** (S1): v is replaced by med₃ₓ₃ₓ₃(v) where ``|v − med| > τ``, τ defaulting to
  3·1.4826·MAD(v − med) (the MAD over the whole volume, from the histogram of ``|v − med|`` when
  the volume is processed in slabs). The 3×3×3 median is computed slab by slab with a one-plane
  halo, ``mode="nearest"`` at the faces.
"""

import dataclasses
import math

import numpy as np
from scipy import ndimage, optimize, stats

from fenicsvoid.microct.parameters import THRESHOLD_METHODS

__all__ = ["FIBRE", "MATRIX", "METHODS", "VOID", "Segmentation", "classify", "gaussian_peak",
           "histogram", "kmeans_centres", "median_denoise", "min_error_thresholds",
           "outlier_median", "phase_evidence", "segment_phases", "thresholds_from_histogram"]

VOID, MATRIX, FIBRE = 2, 0, 1
"""Phase labels of spec 03 §2."""

_CHUNK = 64


def _slabs(n, chunk):
    for start in range(0, n, chunk):
        yield start, min(start + chunk, n)


def _check_grey(volume):
    volume = np.asanyarray(volume)
    if volume.ndim != 3:
        raise ValueError(f"volume: expected a 3-D array (P, M, N), found shape {volume.shape}")
    if not (np.issubdtype(volume.dtype, np.integer) or np.issubdtype(volume.dtype, np.floating)):
        raise ValueError(f"volume: expected integer or floating grey values, found {volume.dtype}")
    return volume


def _median_slabs(volume, chunk):
    """3×3×3 median, slab by slab with a one-plane halo; same dtype as the input."""
    out = np.empty(volume.shape, dtype=volume.dtype)
    n = volume.shape[0]
    for a, b in _slabs(n, chunk):
        lo, hi = max(a - 1, 0), min(b + 1, n)
        med = ndimage.median_filter(np.asarray(volume[lo:hi]), size=3, mode="nearest")
        out[a:b] = med[a - lo:a - lo + (b - a)]
    return out


def median_denoise(volume, *, chunk=_CHUNK):
    """Plain 3×3×3 median filter (S1 option ``"median"``).

    Args:
        volume: grey values (P, M, N).
        chunk: planes per slab.

    Returns:
        Filtered array, same shape and dtype.
    """
    return _median_slabs(_check_grey(volume), chunk)


def outlier_median(volume, *, tau=0.0, chunk=_CHUNK):
    """Outlier median filter (S1): replace v by its 3×3×3 median where ``|v − med| > τ``.

    Args:
        volume: grey values (P, M, N).
        tau: threshold in grey units; 0 means 3·1.4826·MAD(v − med).
        chunk: planes per slab.

    Returns:
        ``(filtered, tau)``: array of the input's shape and dtype, and the τ used.

    Raises:
        ValueError: negative ``tau``.
    """
    volume = _check_grey(volume)
    if not tau >= 0:
        raise ValueError(f"tau: expected a threshold ≥ 0 (0 = automatic), found {tau}")
    med = _median_slabs(volume, chunk)
    if tau == 0:
        resid = np.empty(volume.shape, np.float32)
        for a, b in _slabs(volume.shape[0], chunk):
            resid[a:b] = np.asarray(volume[a:b], np.float32) - med[a:b]
        centre = float(np.median(resid))
        tau = 3.0 * 1.4826 * float(np.median(np.abs(resid - centre)))
        del resid
    out = np.empty(volume.shape, dtype=volume.dtype)
    for a, b in _slabs(volume.shape[0], chunk):
        v = np.asarray(volume[a:b])
        m = med[a:b]
        out[a:b] = np.where(np.abs(v.astype(np.float64) - m) > tau, m, v)
    return out, tau


def histogram(volume, *, bins=1024, chunk=_CHUNK):
    """Grey-value histogram accumulated over slabs.

    Args:
        volume: grey values (P, M, N).
        bins: number of bins (an integer volume with a smaller range gets one bin per value).
        chunk: planes per slab.

    Returns:
        ``(counts, edges)``: int64 (B,), float (B + 1,).
    """
    volume = _check_grey(volume)
    lo, hi = np.inf, -np.inf
    for a, b in _slabs(volume.shape[0], chunk):
        v = np.asarray(volume[a:b])
        lo, hi = min(lo, float(v.min())), max(hi, float(v.max()))
    if not np.isfinite(lo + hi):
        raise ValueError("volume: grey values must be finite (found NaN or inf)")
    if np.issubdtype(volume.dtype, np.integer) and hi - lo + 1 <= bins:
        edges = np.arange(lo - 0.5, hi + 1.0)
    else:
        if hi == lo:
            hi = lo + 1.0
        edges = np.linspace(lo, hi, bins + 1)
    counts = np.zeros(len(edges) - 1, np.int64)
    for a, b in _slabs(volume.shape[0], chunk):
        counts += np.histogram(np.asarray(volume[a:b]), bins=edges)[0]
    return counts, edges


def _lloyd(x, w, centres, tol):
    for _ in range(1000):
        t = 0.5 * (centres[1:] + centres[:-1])
        cls = np.searchsorted(t, x)
        new = centres.copy()
        for j in range(len(centres)):
            sel = cls == j
            if w[sel].sum() > 0:
                new[j] = np.average(x[sel], weights=w[sel])
        new.sort()
        if np.abs(new - centres).max() <= tol:
            centres = new
            break
        centres = new
    t = 0.5 * (centres[1:] + centres[:-1])
    cls = np.searchsorted(t, x)
    sse = float(np.sum(w * (x - centres[cls]) ** 2))
    return centres, sse


def kmeans_centres(counts, edges, *, k=3, restarts=5, seed=0):
    """1-D Lloyd k-means on a histogram (S3, ``imsegkmeans3``).

    Args:
        counts: histogram counts (B,).
        edges: bin edges (B + 1,), grey units.
        k: number of classes.
        restarts: k-means++ starts besides the quantile start.
        seed: RNG seed of the k-means++ starts.

    Returns:
        ``(centres, sse)``: sorted centres (k,) and the within-class sum of squares.

    Raises:
        ValueError: fewer occupied bins than classes.
    """
    x = 0.5 * (edges[1:] + edges[:-1])
    w = np.asarray(counts, float)
    occupied = w > 0
    if occupied.sum() < k:
        raise ValueError(f"counts: {occupied.sum()} occupied bins cannot give {k} classes")
    x, w = x[occupied], w[occupied]
    tol = 1e-4 * (edges[-1] - edges[0])
    cdf = np.cumsum(w) / w.sum()
    starts = [x[np.searchsorted(cdf, (2 * np.arange(k) + 1) / (2 * k))]]
    rng = np.random.default_rng(seed)
    for _ in range(restarts):
        c = [x[rng.choice(len(x), p=w / w.sum())]]
        for _ in range(k - 1):
            d2 = np.min((x[:, None] - np.array(c)[None]) ** 2, axis=1) * w
            c.append(x[rng.choice(len(x), p=d2 / d2.sum())] if d2.sum() > 0 else x[-1])
        starts.append(np.array(c))
    best = None
    for start in starts:
        centres, sse = _lloyd(x, w, np.sort(np.asarray(start, float)), tol)
        if best is None or sse < best[1]:
            best = (centres, sse)
    return best


def _half_max_sigma(x, c, i0):
    """σ from the half-maximum half-widths of the peak at bin ``i0`` (mean of both flanks)."""
    half = 0.5 * c[i0]
    below = np.flatnonzero(c[:i0 + 1] < half)
    above = np.flatnonzero(c[i0:] < half)
    widths = []
    if below.size:
        widths.append(x[i0] - x[below[-1]])
    if above.size:
        widths.append(x[i0 + above[0]] - x[i0])
    return (min(widths) if widths else x[-1] - x[0]) / math.sqrt(2.0 * math.log(2.0))


def gaussian_peak(counts, edges):
    """Mean, standard deviation and voxel count of the dominant Gaussian peak of a histogram.

    The log of a Gaussian is a parabola, so the peak is fitted by weighted least squares of
    ln c against a quadratic in the grey value (``numpy.polyfit``, weights √c: the Poisson
    variance of ln c is 1/c) over the bins within ±2σ of the current mean, starting from the
    histogram mode and the half-maximum half-width and repeated until the window stops
    moving. A pointwise fit is not biased by the window's truncation, and the window keeps the
    fit off the other phases (at ≥ 6σ for a volume that thresholds at all). A peak narrower
    than three bins (a noise-free level) falls back to the moments of the bins within two of
    the mode, with the variance of a uniform bin, w²/12, as a floor.

    Args:
        counts: histogram counts (B,).
        edges: bin edges (B + 1,), grey units, equal widths.

    Returns:
        ``(mean, sigma, voxels)``: grey units, grey units, the Gaussian's integral in voxels.

    Raises:
        ValueError: an empty histogram.
    """
    c = np.asarray(counts, float)
    if not c.sum() > 0:
        raise ValueError("counts: expected a histogram with at least one voxel")
    x = 0.5 * (edges[1:] + edges[:-1])
    w = float(edges[1] - edges[0])
    i0 = int(np.argmax(c))
    mu, sigma = float(x[i0]), max(_half_max_sigma(x, c, i0), w / math.sqrt(12.0))
    fitted = False
    for _ in range(50):
        sel = (np.abs(x - mu) <= 2.0 * sigma) & (c > 0)
        if sel.sum() < 3:
            break
        a2, a1, a0 = np.polyfit(x[sel] - mu, np.log(c[sel]), 2, w=np.sqrt(c[sel]))
        if not a2 < 0:
            break
        new_sigma = math.sqrt(-0.5 / a2)
        new_mu = mu - 0.5 * a1 / a2
        if not (x[0] <= new_mu <= x[-1]) or new_sigma < w / math.sqrt(12.0):
            break
        log_peak = a0 - 0.25 * a1 * a1 / a2
        fitted = True
        done = abs(new_mu - mu) <= 1e-3 * new_sigma and abs(new_sigma - sigma) <= 1e-3 * sigma
        mu, sigma = new_mu, new_sigma
        if done:
            break
    if fitted:
        voxels = math.exp(log_peak) * sigma * math.sqrt(2.0 * math.pi) / w
        return mu, sigma, voxels
    sel = np.abs(np.arange(c.size) - i0) <= 2
    mu = float(np.average(x[sel], weights=c[sel]))
    var = float(np.average((x[sel] - mu) ** 2, weights=c[sel]))
    return mu, math.sqrt(var + w * w / 12.0), float(c[sel].sum())


def _gauss_bins(edges, mean, sigma, voxels):
    """Expected counts of a Gaussian component in each bin."""
    return voxels * np.diff(stats.norm.cdf((edges - mean) / sigma))


def _equal_likelihood(m, p):
    """The grey value between the means where two weighted Gaussians have equal density.

    ``m`` and ``p`` are (mean, sigma, voxels) of the matrix and of a phase; the root of
    ln(n_m/σ_m) − (t − μ_m)²/2σ_m² = ln(n_p/σ_p) − (t − μ_p)²/2σ_p² between μ_p and μ_m
    (unique there when the phase dominates at its own mean), or None when the phase's density
    never exceeds the matrix's.
    """
    def g(t):
        return (math.log(m[2] / m[1]) - 0.5 * ((t - m[0]) / m[1]) ** 2
                - math.log(p[2] / p[1]) + 0.5 * ((t - p[0]) / p[1]) ** 2)

    if not (g(p[0]) < 0 < g(m[0])):
        return None
    return float(optimize.brentq(g, min(p[0], m[0]), max(p[0], m[0]), xtol=1e-12 * abs(m[1])))


def phase_evidence(counts, edges, *, k=4.0, alpha=1e-6):
    """Whether the histogram holds a void (dark) and a fibre (bright) phase beside the matrix.

    The matrix is the dominant peak (:func:`gaussian_peak`). On each side the voxels beyond
    μ_m ± kσ_m are counted (whole bins) and compared with the Gaussian matrix tail λ there. The
    phase is present when that count X is both improbable under the matrix alone,
    P(Poisson(λ) ≥ X) ≤ ``alpha``, and at least 2λ, so that a matrix tail up to twice the
    Gaussian's (σ_m under-estimated by ln 2/k² ≈ 4 % at k = 4, or a slightly heavy tail) is not
    a phase.

    Args:
        counts: histogram counts (B,).
        edges: bin edges (B + 1,), grey units, equal widths.
        k: the detection cut, in matrix standard deviations from the matrix mean.
        alpha: false-detection probability per phase for a Gaussian matrix.

    Returns:
        dict: ``matrix`` (``mean``, ``sigma``, ``voxels``) and, for ``void`` and ``fibre``,
        ``present``, ``observed`` and ``expected`` (voxels beyond the cut), ``p_value`` and
        ``cut`` (grey units).

    Raises:
        ValueError: non-positive ``k``, ``alpha`` outside (0, 1) or an empty histogram.
    """
    if not k > 0:
        raise ValueError(f"k: expected a positive number of standard deviations, found {k}")
    if not 0 < alpha < 1:
        raise ValueError(f"alpha: expected a probability in (0, 1), found {alpha}")
    c = np.asarray(counts, float)
    edges = np.asarray(edges, float)
    mu, sigma, n_m = gaussian_peak(c, edges)
    out = {"matrix": {"mean": mu, "sigma": sigma, "voxels": n_m}}
    for phase, sign in (("void", -1.0), ("fibre", 1.0)):
        cut = mu + sign * k * sigma
        side = _beyond(edges, cut, sign)
        observed = int(c[side].sum())
        edge = cut
        if side.any():
            edge = edges[1:][side].max() if sign < 0 else edges[:-1][side].min()
        lam = n_m * float(stats.norm.sf(sign * (edge - mu) / sigma))
        p_value = float(stats.poisson.sf(observed - 1, lam)) if observed else 1.0
        out[phase] = {"present": bool(observed > 0 and p_value <= alpha and observed >= 2 * lam),
                      "observed": observed, "expected": lam, "p_value": p_value, "cut": cut}
    return out


def _beyond(edges, cut, sign):
    """Bins wholly beyond ``cut`` on the dark (sign < 0) or bright (sign > 0) side."""
    return edges[1:] <= cut if sign < 0 else edges[:-1] >= cut


def _fit_component(counts, edges, matrix_counts, phase):
    """Poisson maximum-likelihood Gaussian of a phase beside the matrix's expected counts.

    Returns (mean, sigma, voxels) of the Gaussian that, added to ``matrix_counts``, maximises
    the Poisson likelihood of ``counts`` in these contiguous bins.
    """
    x = 0.5 * (edges[1:] + edges[:-1])
    width = float(edges[1] - edges[0])
    rest = np.clip(counts - matrix_counts, 0.0, None)
    n0 = float(rest.sum())
    mean0 = float(np.sum(rest * x) / n0)
    sd0 = math.sqrt(float(np.sum(rest * (x - mean0) ** 2) / n0) + width * width / 12.0)

    def nll(theta):
        mean, sd, n = theta[0] * sd0 + mean0, sd0 * math.exp(theta[1]), n0 * math.exp(theta[2])
        e = matrix_counts + n * np.diff(stats.norm.cdf((edges - mean) / sd))
        return float(np.sum(e - counts * np.log(np.maximum(e, 1e-300))))

    res = optimize.minimize(nll, np.zeros(3), method="Nelder-Mead",
                            options={"xatol": 1e-6, "fatol": 1e-9, "maxiter": 4000})
    if not res.success:
        raise RuntimeError(f"segmentation: the Gaussian fit of the {phase} phase beyond the "
                           f"detection cut did not converge ({res.message}); denoise the volume "
                           "([segmentation] denoise), or use method = 'kmeans' or 'multiotsu'")
    theta = res.x
    return (float(theta[0] * sd0 + mean0), float(sd0 * math.exp(theta[1])),
            float(n0 * math.exp(theta[2])))


def min_error_thresholds(counts, edges, evidence, *, false_voxels=0.05, keep=0.98):
    """Thresholds between the matrix and each present phase (S3, ``"min_error"``).

    A present phase is the Gaussian (mean, σ, voxel count) that, added to the matrix Gaussian
    held fixed, maximises the Poisson likelihood of the histogram's counts beyond the
    detection cut (Nelder–Mead from the moments of the counts in excess of the matrix's): the
    matrix tail is modelled there, not subtracted, so its Poisson noise does not inflate the
    phase's spread, and the part of the phase on the matrix side of the cut is accounted for.
    The threshold is where the two weighted Gaussians have equal density, the
    Bayes minimum-error point of Kittler & Illingworth (1986), moved away from the matrix if
    needed so that at most ``false_voxels`` matrix voxels are expected beyond it (a
    Neyman–Pearson bound on noise specks counted as voids or fibres), but never so far that
    less than ``keep`` of the fitted phase is left beyond it: where the grey levels are too
    noisy for both, the fraction is kept and the specks are for the pipeline's
    ``min_void_voxels``/``min_fibre_voxels`` rule (the expected count is returned). An absent
    phase gets −inf (void) or +inf (fibre) and no component.

    Args:
        counts: histogram counts (B,).
        edges: bin edges (B + 1,), grey units.
        evidence: :func:`phase_evidence` of this histogram.
        false_voxels: expected matrix voxels beyond a threshold, in the whole volume.
        keep: least share of the fitted phase the Neyman–Pearson move may leave beyond the
            threshold.

    Returns:
        ``evidence`` with, for ``void`` and ``fibre``, ``threshold``, the component's ``mean``,
        ``sigma``, ``voxels`` (NaN when absent), and the ``expected_missed`` phase voxels and
        ``expected_false`` matrix voxels of the threshold under the two Gaussians (0 when
        absent).

    Raises:
        ValueError: ``false_voxels`` not positive or ``keep`` outside (0.5, 1).
        RuntimeError: a present phase whose density nowhere exceeds the matrix's between the
            two means (it does not separate from the matrix by a global threshold).

    References:
        J. Kittler, J. Illingworth, Minimum error thresholding, Pattern Recognition 19 (1986)
        41–47, doi:10.1016/0031-3203(86)90030-0.
    """
    if not false_voxels > 0:
        raise ValueError(f"false_voxels: expected a positive voxel count, found {false_voxels}")
    if not 0.5 < keep < 1:
        raise ValueError(f"keep: expected a share in (0.5, 1), found {keep}")
    c = np.asarray(counts, float)
    edges = np.asarray(edges, float)
    m = evidence["matrix"]
    matrix = (m["mean"], m["sigma"], m["voxels"])
    mu, sigma, n_m = matrix
    expected = _gauss_bins(edges, *matrix)
    out = {"matrix": dict(m)}
    for phase, sign in (("void", -1.0), ("fibre", 1.0)):
        row = dict(evidence[phase])
        row.update({"threshold": sign * math.inf, "mean": math.nan, "sigma": math.nan,
                    "voxels": math.nan, "expected_missed": 0.0, "expected_false": 0.0})
        if row["present"]:
            side = _beyond(edges, row["cut"], sign)
            comp = _fit_component(c[side], edges[np.append(side, False) | np.append(False, side)],
                                  expected[side], phase)
            t = _equal_likelihood(matrix, comp)
            if t is None:
                raise RuntimeError(
                    f"segmentation: the {phase} voxels beyond {row['cut']:.6g} "
                    f"({row['observed']}, {row['expected']:.3g} expected from the matrix), "
                    f"fitted as a Gaussian (mean {comp[0]:.6g}, σ {comp[1]:.3g}) beside the "
                    f"matrix ({mu:.6g} ± {sigma:.3g}), outnumber it at no grey value: the "
                    "phase does not separate from the matrix by a global threshold (noise or "
                    "partial-volume blur too strong for its size); denoise the volume "
                    "([segmentation] denoise), or use method = 'kmeans' or 'multiotsu', which "
                    "make three classes whatever the histogram holds")
            # distances from the matrix mean towards the phase: Bayes point, Neyman–Pearson
            # bound, and the point that leaves ``keep`` of the phase beyond it
            d_bayes = sign * (t - mu)
            d_np = sigma * float(stats.norm.isf(min(false_voxels / n_m, 0.5)))
            d_keep = sign * (comp[0] - mu) - comp[1] * float(stats.norm.isf(1.0 - keep))
            t = mu + sign * max(d_bayes, min(d_np, d_keep))
            row.update({"threshold": t, "mean": comp[0], "sigma": comp[1], "voxels": comp[2],
                        "expected_missed": comp[2] * float(stats.norm.sf(sign * (comp[0] - t)
                                                                         / comp[1])),
                        "expected_false": n_m * float(stats.norm.sf(sign * (t - mu) / sigma))})
        out[phase] = row
    return out


METHODS = THRESHOLD_METHODS
"""S3 classifiers (:data:`fenicsvoid.microct.parameters.THRESHOLD_METHODS`)."""


@dataclasses.dataclass(frozen=True)
class Segmentation:
    """Result of :func:`segment_phases` (S3).

    Attributes:
        labels: uint8 (P, M, N), 0 matrix / 1 fibre / 2 void.
        thresholds: (t_void_matrix, t_matrix_fibre), grey units; −inf / +inf for an absent
            void / fibre phase (no voxel on that side).
        centres: class centres (void, matrix, fibre), grey units (class means for multi-Otsu,
            fitted Gaussian means for ``"min_error"``, NaN for an absent phase).
        method: one of :data:`METHODS`.
        present: (void present, fibre present); k-means and multi-Otsu always make three
            classes.
        detection: the histogram evidence of :func:`phase_evidence` for every method (so a
            k-means class without support in the histogram shows), with the components of
            :func:`min_error_thresholds` for ``"min_error"``.
    """

    labels: np.ndarray
    thresholds: tuple
    centres: tuple
    method: str
    present: tuple = (True, True)
    detection: dict = dataclasses.field(default_factory=dict)


def classify(volume, thresholds, *, chunk=_CHUNK):
    """Label voxels by two thresholds: v < t1 void, t1 ≤ v < t2 matrix, v ≥ t2 fibre.

    Args:
        volume: grey values (P, M, N).
        thresholds: (t1, t2), grey units, t1 < t2; t1 = −inf makes no void, t2 = +inf no fibre.
        chunk: planes per slab.

    Returns:
        uint8 labels (P, M, N).
    """
    t1, t2 = (float(t) for t in thresholds)
    if not t1 < t2:
        raise ValueError(f"thresholds: expected t1 < t2, found {thresholds}")
    labels = np.empty(volume.shape, np.uint8)
    for a, b in _slabs(volume.shape[0], chunk):
        v = np.asarray(volume[a:b])
        lab = np.full(v.shape, MATRIX, np.uint8)
        lab[v < t1] = VOID
        lab[v >= t2] = FIBRE
        labels[a:b] = lab
    return labels


def thresholds_from_histogram(counts, edges, *, method="min_error"):
    """Thresholds, centres, presence and detection of S3 from a histogram alone.

    The middle of :func:`segment_phases`, between its histogram and its classification; the
    chunked pipeline (:func:`fenicsvoid.microct.blockwise.segment_phases`) calls it on the
    histogram of the whole volume.

    Args:
        counts: histogram counts (B,).
        edges: bin edges (B + 1,), grey units.
        method: one of :data:`fenicsvoid.microct.METHODS`.

    Returns:
        ``(thresholds, centres, present, detection)`` as the fields of
        :class:`Segmentation`: (t1, t2) and (void, matrix, fibre)
        centres in grey units (floats), (void, fibre) presence, the histogram evidence.

    Raises:
        ValueError: unknown method, or fewer than three grey levels (k-means, multi-Otsu).
        RuntimeError: ``"min_error"`` finds a phase that does not separate from the matrix.
    """
    if method not in METHODS:
        raise ValueError(f"method: expected one of {', '.join(METHODS)}, "
                         f"found {method!r}")
    x = 0.5 * (edges[1:] + edges[:-1])
    detection = phase_evidence(counts, edges)
    present = (True, True)
    if method == "min_error":
        detection = min_error_thresholds(counts, edges, detection)
        thresholds = (detection["void"]["threshold"], detection["fibre"]["threshold"])
        centres = (detection["void"]["mean"], detection["matrix"]["mean"],
                   detection["fibre"]["mean"])
        present = (detection["void"]["present"], detection["fibre"]["present"])
    elif method == "kmeans":
        centres, _ = kmeans_centres(counts, edges)
        thresholds = 0.5 * (centres[1:] + centres[:-1])
    else:
        from skimage.filters import threshold_multiotsu

        if np.count_nonzero(counts) < 3:
            raise ValueError(f"volume: {np.count_nonzero(counts)} grey levels cannot give "
                             "three classes")
        thresholds = threshold_multiotsu(classes=3, hist=(counts, x))
        cls = np.searchsorted(thresholds, x, side="right")
        centres = np.array([np.average(x[cls == j], weights=counts[cls == j])
                            if counts[cls == j].sum() else np.nan for j in range(3)])
    return (tuple(float(t) for t in thresholds), tuple(float(c) for c in centres), present,
            detection)


def segment_phases(volume, *, method="min_error", bins=1024, chunk=_CHUNK):
    """Three-phase segmentation (S3): void (darkest), matrix, fibre (brightest).

    Args:
        volume: grey values (P, M, N), any numeric dtype, possibly memory-mapped.
        method: one of :data:`METHODS`.
        bins: histogram bins.
        chunk: planes per slab.

    Returns:
        :class:`Segmentation`.

    Raises:
        ValueError: unknown method, or a volume without three grey levels (k-means,
            multi-Otsu).
        RuntimeError: ``"min_error"`` finds a phase that does not separate from the matrix.
    """
    volume = _check_grey(volume)
    if method not in METHODS:
        raise ValueError(f"method: expected one of {', '.join(METHODS)}, found {method!r}")
    counts, edges = histogram(volume, bins=bins, chunk=chunk)
    thresholds, centres, present, detection = thresholds_from_histogram(counts, edges,
                                                                        method=method)
    labels = classify(volume, thresholds, chunk=chunk)
    return Segmentation(labels, thresholds, centres, method, present, detection)
