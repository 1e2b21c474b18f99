# SPDX-License-Identifier: MIT
"""S1, S3 and S4 of spec 03 §3 chunk by chunk on dask arrays, equal to the in-memory functions.

Every function here gives exactly what its in-memory counterpart gives on the computed array:
:func:`histogram` and :func:`segment_phases` as :func:`fenicsvoid.microct.segment.histogram`
and :func:`~fenicsvoid.microct.segment.segment_phases`, :func:`median_denoise` and
:func:`outlier_median` as the S1 filters of :mod:`fenicsvoid.microct.segment`, :func:`label` as
:func:`fenicsvoid.microct.features.label_components` (numbering included), :func:`objects` as
``np.bincount`` and ``scipy.ndimage.find_objects``. Arrays are (P, M, N) = (plane, row, column);
phase labels 0 matrix, 1 fibre, 2 void (spec 03 §2). Only small reductions (extrema,
histograms, equivalence pairs, per-component minima and boxes) reach the calling process; a
voxel array is never gathered.

Choices the spec leaves open:

* **Chunks** are the input's own. Results are lazy dask arrays where the in-memory function
  returns an array; what a later step needs (extrema, histograms, τ, the component graph) is
  computed at once through ``compute``: any function taking dask collections and returning a
  tuple of results, by default ``dask.compute`` (a registered default ``distributed.Client``
  if there is one, else dask's threaded scheduler). Nothing is persisted, so a lazy result
  recomputes its inputs when computed: the input graph must be deterministic.
* **Histogram** (S3). The edge rule of :func:`fenicsvoid.microct.segment.histogram` depends on
  the volume's minimum, maximum and dtype only, so the edges are that function's on the
  two-voxel volume {min, max} (one reduction for both extrema, which also refuses NaN and inf
  with the same message); the counts are ``dask.array.histogram`` with those edges, a
  per-chunk ``np.histogram`` summed: counts with given edges add up over chunks, the last
  bin closed on the right in each chunk as in the whole.
* **Segmentation** (S3) always thresholds the histogram of the whole volume, never a chunk's, so
  a phase means the same grey values everywhere. ``segment.segment_phases`` builds its
  histogram and classifies inside one call; its middle, from a histogram to thresholds, centres
  and detection, is :func:`fenicsvoid.microct.segment.thresholds_from_histogram`, which both
  call (here on the histogram of the whole volume), and each chunk is labelled by
  :func:`~fenicsvoid.microct.segment.classify`. The result is a
  :class:`fenicsvoid.microct.segment.Segmentation` whose ``labels`` is a lazy uint8 dask
  array.
* **3×3×3 median** (S1): ``map_overlap`` with a one-voxel halo and dask's ``"nearest"``
  boundary (the volume's faces padded by their own values), ``scipy.ndimage.median_filter``
  with ``mode="nearest"`` on the chunk plus halo, halo trimmed. Each voxel's median sees the
  same 27 values as on the whole volume with scipy's ``"nearest"`` extension, so it is equal.
* **Automatic τ** (S1, τ = 3·1.4826·MAD(v − med)) needs two global medians: of the float32
  residual r = v − med (as ``segment.outlier_median`` stores it) and of ``|r − median(r)|``. Both
  are exact. For integer grey values of magnitude ≤ 2²⁴ and a range of at most 2¹⁷ − 1 (uint8,
  uint16) r is an integer in [min − max, max − min], exact in float32: one pass counts every
  integer value (``dask.array.histogram`` with half-integer edges), and both medians, the
  deviations included, follow from those counts. Otherwise (float volumes, wide integers) each
  median is an exact selection: a 16 384-bin histogram of the values inside the interval known
  to hold the wanted rank, in float64 (where comparisons with float32 values are exact),
  narrowed to the bin holding it until at most 65 536 values are left, which are gathered and
  sorted, or all left are equal. The residual's range costs one pass, the deviations' is known
  from it; each median then takes two passes on the synthetic volumes (one histogram, one
  gathering) and a few more only where many values lie within 1/16 384² of the range of each
  other; every pass recomputes the median filter. An even count takes the mean of the two
  middle values in float32, as ``np.median`` of a float32 array does.
* **Components** (S4): one pass over the mask, then a lazy relabelling. (1) Each chunk is labelled
  by ``scipy.ndimage.label`` with the structure of :func:`fenicsvoid.microct.features.structure`,
  its labels made unique over the volume ((local − 1)·n_chunks + chunk + 1, int64) and reduced to
  its six border planes and the smallest global flat index of each label (its first voxel in the
  chunk's raster order is also its first in the volume's), with each label's voxel count and box,
  which :func:`label_boxes` reduces onto the components (no further pass for the objects). (2) For
  every two chunks one grid step apart (a face, an edge or a corner: the 3, 9 or 13 steps that 6-,
  18- or 26-connectivity can cross), the first chunk's last plane along the step's first axis is
  compared with the second's first plane at every offset of the structure that crosses that border;
  labelled neighbours give an equivalence pair. Two neighbouring voxels in different chunks always
  cross the border along that axis, so no pair is missed. Only the pairs and the per-label
  reductions reach the calling process, where the equivalence graph (one node per chunk label) is
  solved by ``scipy.sparse.csgraph.connected_components``. (3) ``scipy.ndimage.label`` numbers
  components in the raster (C) order of their first voxel (checked on random volumes in the tests),
  so a component's number is the rank of its smallest flat index. The chunks are labelled again when
  the result is computed (the first pass's labels are not kept) and mapped through a lookup table
  (``map_blocks``; the table is one ``dask.delayed`` argument, sent once to each worker). Labels are
  int32 as in ``features.label_components``, int64 from 2³¹ components on.
* **Objects.** :func:`objects` (and :func:`boxes`, the same as arrays) returns sizes of length
  n + 1 and n boxes, ``None`` for a label with no voxel: ``np.bincount(lab.ravel(),
  minlength=n + 1)`` and
  ``ndimage.find_objects(lab, max_label=n)`` (for :func:`label`'s output, whose labels are
  exactly 1..n, the plain ``np.bincount`` and ``find_objects``).
"""

import dask
import dask.array as da
import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from fenicsvoid.microct import features, segment

__all__ = ["boxes", "histogram", "label", "label_boxes", "median_denoise", "objects",
           "outlier_median", "segment_phases"]

_SELECT_BINS = 16384
_SELECT_LIMIT = 65536
_FLOAT32_EXACT = 2 ** 24
_COUNT_BINS = 2 ** 18


def _compute(compute, *collections):
    return tuple((compute or dask.compute)(*collections))


def _as_dask(array, key):
    array = array if isinstance(array, da.Array) else da.asarray(array)
    if array.ndim != 3:
        raise ValueError(f"{key}: expected a 3-D array (P, M, N), found shape {array.shape}")
    return array


def _check_grey(volume):
    volume = _as_dask(volume, "volume")
    if not (np.issubdtype(volume.dtype, np.integer) or np.issubdtype(volume.dtype, np.floating)):
        raise ValueError(f"volume: expected integer or floating grey values, found {volume.dtype}")
    return volume


def _extrema(volume, compute):
    lo, hi = _compute(compute, volume.min(), volume.max())
    return np.asarray(lo, volume.dtype), np.asarray(hi, volume.dtype)


def histogram(volume, *, bins=1024, compute=None):
    """Grey-value histogram of a chunked volume (S3), equal to ``segment.histogram``.

    Args:
        volume: grey values (P, M, N), a dask array (or an array-like, wrapped).
        bins: number of bins (an integer volume with a smaller range gets one bin per value).
        compute: computes dask collections into a tuple (default ``dask.compute``).

    Returns:
        ``(counts, edges)``: int64 (B,), float (B + 1,), grey units.

    Raises:
        ValueError: not 3-D, not integer or floating, or a value that is not finite.
    """
    volume = _check_grey(volume)
    lo, hi = _extrema(volume, compute)
    _, edges = segment.histogram(np.stack([lo, hi]).reshape(1, 1, 2), bins=bins)
    (counts,) = _compute(compute, da.histogram(volume, bins=edges)[0])
    return np.asarray(counts, np.int64), edges


def segment_phases(volume, *, method="min_error", bins=1024, compute=None):
    """Three-phase segmentation (S3) of a chunked volume on its global histogram.

    Args:
        volume: grey values (P, M, N), a dask array (or an array-like, wrapped).
        method: one of :data:`fenicsvoid.microct.segment.METHODS`.
        bins: histogram bins.
        compute: computes dask collections into a tuple (default ``dask.compute``).

    Returns:
        :class:`fenicsvoid.microct.segment.Segmentation` equal to
        ``segment.segment_phases(np.asarray(volume))``, with ``labels`` a lazy uint8 dask
        array of the volume's chunks.

    Raises:
        ValueError: not 3-D or not numeric, unknown method, or a volume without three grey
            levels (k-means, multi-Otsu).
        RuntimeError: ``"min_error"`` finds a phase that does not separate from the matrix.
    """
    volume = _check_grey(volume)
    if method not in segment.METHODS:
        raise ValueError(f"method: expected one of {', '.join(segment.METHODS)}, "
                         f"found {method!r}")
    counts, edges = histogram(volume, bins=bins, compute=compute)
    thresholds, centres, present, detection = segment.thresholds_from_histogram(
        counts, edges, method=method)
    segment.classify(np.empty((0, 0, 0), volume.dtype), thresholds)  # refuses t1 ≥ t2 now
    labels = volume.map_blocks(segment.classify, thresholds, dtype=np.uint8,
                               meta=np.empty((0, 0, 0), np.uint8))
    return segment.Segmentation(labels, thresholds, centres, method, present, detection)


def _median_chunk(block):
    return ndimage.median_filter(block, size=3, mode="nearest")


def _median(volume):
    return volume.map_overlap(_median_chunk, depth=1, boundary="nearest", dtype=volume.dtype,
                              meta=np.empty((0, 0, 0), volume.dtype))


def median_denoise(volume):
    """Plain 3×3×3 median filter (S1 option ``"median"``) of a chunked volume.

    Args:
        volume: grey values (P, M, N), a dask array (or an array-like, wrapped).

    Returns:
        Lazy dask array of the input's shape, chunks and dtype, equal to
        ``segment.median_denoise``.

    Raises:
        ValueError: a volume that is not 3-D or not numeric.
    """
    return _median(_check_grey(volume))


def _residual(block, med):
    # as segment.outlier_median: float32 grey minus the median, stored as float32
    return (np.asarray(block, np.float32) - med).astype(np.float32, copy=False)


def _replace(block, med, tau):
    return np.where(np.abs(block.astype(np.float64) - med) > tau, med, block)


def _np_median(values):
    """``np.median`` of a float32 array whose middle value(s) are ``values``."""
    return float(np.median(np.asarray(values, np.float32)))


def _middle_ranks(n):
    return (n // 2,) if n % 2 else (n // 2 - 1, n // 2)


def _median_of_counts(values, counts):
    """Median of the multiset {values[i] repeated counts[i]} (values sorted, float32)."""
    cum = np.cumsum(counts)
    picks = np.searchsorted(cum, _middle_ranks(int(cum[-1])), side="right")
    return _np_median(values[picks])


def _integer_tau(resid, lo, hi, compute):
    """3·1.4826·MAD of integer-valued residuals, from their exact counts (one pass)."""
    span = float(hi) - float(lo)
    edges = np.arange(-span - 0.5, span + 1.0)
    (counts,) = _compute(compute, da.histogram(resid, bins=edges)[0])
    values = np.arange(-span, span + 1.0).astype(np.float32)[counts > 0]
    counts = np.asarray(counts[counts > 0], np.int64)
    centre = _median_of_counts(values, counts)
    dev = np.abs(values - centre)
    dev_values, inverse = np.unique(dev, return_inverse=True)
    dev_counts = np.zeros(dev_values.size, np.int64)
    np.add.at(dev_counts, inverse, counts)
    return 3.0 * 1.4826 * _median_of_counts(dev_values, dev_counts)


def _interval_mask(x, a, b, closed):
    return (x >= a) & ((x <= b) if closed else (x < b))


def _interval_counts(block, a, b, closed, bins):
    x = np.asarray(block, np.float64)
    x = x[_interval_mask(x, a, b, closed)]
    return np.histogram(x, bins=np.linspace(a, b, bins + 1))[0].reshape(1, 1, 1, bins)


def _interval_extremes(block, a, b, closed):
    x = np.asarray(block, np.float64)
    x = x[_interval_mask(x, a, b, closed)]
    return np.array([x.min(), -x.max()] if x.size else [np.inf, np.inf]).reshape(1, 1, 1, 2)


def _interval_values(block, a, b, closed):
    x = np.asarray(block, np.float64).ravel()
    return _object_block(x[_interval_mask(x, a, b, closed)])


def _order_statistics(x, ranks, compute, *, bounds, bins=_SELECT_BINS, limit=_SELECT_LIMIT):
    """Exact values at 0-based ranks of the sorted elements of a dask array (float64).

    Each rank keeps an interval [a, b) (or [a, b] at the top) holding it, its rank inside and
    the count there, starting from ``bounds`` (a closed interval holding every value). Every
    pass histograms the crowded intervals and gathers the values of the others, in float64,
    where comparisons with float32 and integer values are exact.
    """
    state = {r: (float(bounds[0]), float(bounds[1]), True, r, x.size) for r in ranks}
    found = {}
    while state:
        keys = sorted({s[:3] for s in state.values()})
        groups = []
        for a, b, closed in keys:
            if any(s[:3] == (a, b, closed) and s[4] <= limit for s in state.values()):
                groups.append((_per_chunk(x, _interval_values, a, b, closed),))
            else:
                counts = x.map_blocks(_interval_counts, a, b, closed, bins, dtype=np.int64,
                                      chunks=(1, 1, 1, bins), new_axis=3)
                ext = x.map_blocks(_interval_extremes, a, b, closed, dtype=np.float64,
                                   chunks=(1, 1, 1, 2), new_axis=3)
                groups.append((counts.sum(axis=(0, 1, 2)), ext.min(axis=(0, 1, 2))))
        flat = _compute(compute, *[t for group in groups for t in group])
        results, i = {}, 0
        for key, group in zip(keys, groups, strict=True):
            results[key] = flat[i:i + len(group)]
            i += len(group)
        for r, (a, b, closed, k, n) in list(state.items()):
            res = results[(a, b, closed)]
            del state[r]
            if n <= limit:
                found[r] = float(np.sort(np.concatenate(list(np.asarray(res[0]).ravel())))[k])
                continue
            counts, (vmin, neg_vmax) = res
            if vmin == -neg_vmax:
                found[r] = float(vmin)
                continue
            cum = np.cumsum(counts)
            j = int(np.searchsorted(cum, k, side="right"))
            edges = np.linspace(a, b, bins + 1)
            state[r] = (float(edges[j]), float(edges[j + 1]), closed and j == bins - 1,
                        k - (int(cum[j - 1]) if j else 0), int(counts[j]))
    return [found[r] for r in ranks]


def _deviation(block, centre):
    return np.abs(block - centre)


def outlier_median(volume, *, tau=0.0, compute=None):
    """Outlier median filter (S1) of a chunked volume: v → med₃ₓ₃ₓ₃(v) where ``|v − med| > τ``.

    Args:
        volume: grey values (P, M, N), a dask array (or an array-like, wrapped).
        tau: threshold in grey units; 0 means 3·1.4826·MAD(v − med) over the whole volume,
            computed exactly (see the module notes).
        compute: computes dask collections into a tuple (default ``dask.compute``).

    Returns:
        ``(filtered, tau)``: a lazy dask array of the input's shape, chunks and dtype, and the
        τ used; equal to ``segment.outlier_median``.

    Raises:
        ValueError: negative ``tau``, or a volume that is not 3-D or not numeric.
    """
    volume = _check_grey(volume)
    if not tau >= 0:
        raise ValueError(f"tau: expected a threshold ≥ 0 (0 = automatic), found {tau}")
    med = _median(volume)
    if tau == 0:
        resid = da.map_blocks(_residual, volume, med, dtype=np.float32,
                              meta=np.empty((0, 0, 0), np.float32))
        lo, hi = (None, None)
        if np.issubdtype(volume.dtype, np.integer):
            lo, hi = _extrema(volume, compute)
        if (lo is not None and max(abs(int(lo)), abs(int(hi))) <= _FLOAT32_EXACT
                and 2 * (int(hi) - int(lo)) + 1 <= _COUNT_BINS):
            tau = _integer_tau(resid, lo, hi, compute)
        else:
            lo, hi = _compute(compute, resid.min(), resid.max())
            centre = _np_median(_order_statistics(resid, _middle_ranks(resid.size), compute,
                                                  bounds=(lo, hi)))
            dev = resid.map_blocks(_deviation, centre, dtype=np.float32,
                                   meta=np.empty((0, 0, 0), np.float32))
            top = _deviation(np.array([lo, hi], np.float32), centre).max()
            tau = 3.0 * 1.4826 * _np_median(_order_statistics(dev, _middle_ranks(dev.size),
                                                              compute, bounds=(0.0, top)))
    out = da.map_blocks(_replace, volume, med, tau, dtype=volume.dtype,
                        meta=np.empty((0, 0, 0), volume.dtype))
    return out, tau


def _object_block(value):
    out = np.empty((1, 1, 1), object)
    out[0, 0, 0] = value
    return out


def _per_chunk(darr, func, *args, **kwargs):
    """``func(block, *args)`` for every chunk, gathered as an object array of the block grid."""
    return darr.map_blocks(func, *args, chunks=(1, 1, 1), dtype=object,
                           meta=np.empty((0, 0, 0), object), **kwargs)


def _block_index(block_info):
    info = block_info[0]
    return int(np.ravel_multi_index(info["chunk-location"], info["num-chunks"]))


def _local_objects(lab, k):
    """Voxel counts, inclusive index bounds (3, k) and first flat index of labels 1..k.

    ``lab`` is ``ndimage.label``'s output, whose labels are numbered in the raster order of
    their first voxel: the first index of each label is where the running maximum of the
    non-zero values grows. Boxes from ``ndimage.find_objects`` (one pass in C).
    """
    flat = lab.ravel()
    sizes = np.bincount(flat, minlength=k + 1)[1:].astype(np.int64)
    boxes = ndimage.find_objects(lab, max_label=k)
    lows = np.array([[s.start for s in box] for box in boxes], np.int64).reshape(-1, 3).T
    highs = np.array([[s.stop - 1 for s in box] for box in boxes], np.int64).reshape(-1, 3).T
    nz = np.flatnonzero(flat)
    values = flat[nz]
    grows = np.r_[True, values[1:] > np.maximum.accumulate(values)[:-1]] if nz.size else \
        np.zeros(0, bool)
    return sizes, lows, highs, nz[grows]


def _chunk_pass(block, structure, block_info=None):
    """Pass 1 of :func:`label` on one chunk.

    Returns the smallest global flat index, voxel count and inclusive box (global indices) of
    each chunk label, in label order, the six border planes (first and last along P, M, N)
    with the labels made unique over the volume, (local − 1)·n_chunks + chunk + 1, int64, and
    the chunk's origin.
    """
    info = block_info[0]
    lab, k = ndimage.label(np.asarray(block, bool), structure=structure, output=np.int32)
    n_chunks = int(np.prod(info["num-chunks"]))
    b = _block_index(block_info)
    origin = np.array([start for start, _ in info["array-location"]], np.int64)
    sizes, lows, highs, first = _local_objects(lab, k)
    index = tuple(c + o for c, o in zip(np.unravel_index(first, lab.shape), origin,
                                        strict=True))

    def code(plane):
        plane = plane.astype(np.int64)
        return np.where(plane > 0, (plane - 1) * n_chunks + b + 1, 0)

    faces = [code(np.take(lab, [end], axis=axis))
             for axis in range(3) for end in (0, lab.shape[axis] - 1)]
    return _object_block({"minima": np.ravel_multi_index(index, info["shape"]).astype(np.int64),
                          "sizes": sizes, "lows": lows + origin[:, None],
                          "highs": highs + origin[:, None], "zeros": int(lab.size - sizes.sum()),
                          "faces": faces, "origin": origin})


def _summary_objects(summary):
    d = summary[0, 0, 0]
    return _object_block({k: d[k] for k in ("minima", "sizes", "lows", "highs", "zeros")})


def _summary_face(summary, index):
    return _object_block((summary[0, 0, 0]["faces"][index], summary[0, 0, 0]["origin"]))


def _face_pairs(lab_a, origin_a, lab_b, origin_b, offsets):
    """Label pairs (a, b) of voxels of two border planes that are neighbours (b − a ∈ offsets)."""
    shape_a, shape_b = np.array(lab_a.shape), np.array(lab_b.shape)
    found = [np.empty((0, 2), np.int64)]
    for o in offsets:
        lo = np.maximum(origin_a, origin_b - o)
        hi = np.minimum(origin_a + shape_a, origin_b + shape_b - o)
        if np.any(hi <= lo):
            continue
        sa = tuple(slice(int(p - q), int(r - q))
                   for p, r, q in zip(lo, hi, origin_a, strict=True))
        sb = tuple(slice(int(p + d - q), int(r + d - q))
                   for p, r, d, q in zip(lo, hi, o, origin_b, strict=True))
        x, y = lab_a[sa].ravel(), lab_b[sb].ravel()
        keep = (x > 0) & (y > 0)
        found.append(np.stack([x[keep], y[keep]], axis=1))
    return np.unique(np.concatenate(found), axis=0)


def _step_pairs(last_a, first_b, axis, offsets):
    """Equivalence pairs of a chunk A and its neighbour B one grid step away.

    The step's first non-zero component (+1) is along ``axis``: A's last plane along it is
    compared with B's first.
    """
    (face_a, origin_a), (face_b, origin_b) = last_a[0, 0, 0], first_b[0, 0, 0]
    origin_a = origin_a.copy()
    origin_a[axis] = origin_b[axis] - 1
    return _object_block(_face_pairs(face_a, origin_a, face_b, origin_b, offsets))


def _steps(offsets):
    """Chunk-grid steps (first non-zero component +1) across which voxels can be neighbours."""
    steps = []
    for step in np.ndindex(3, 3, 3):
        step = np.array(step) - 1
        moved = np.flatnonzero(step)
        if moved.size and step[moved[0]] > 0 and any(np.all(o[moved] == step[moved])
                                                     for o in offsets):
            steps.append(step)
    return steps


def _relabel_chunk(block, structure, starts, final, block_info=None):
    lab, _ = ndimage.label(np.asarray(block, bool), structure=structure, output=np.int32)
    b = _block_index(block_info)
    lut = np.concatenate([np.zeros(1, final.dtype), final[starts[b]:starts[b + 1]]])
    return lut[lab]


def label(mask, *, connectivity=26, compute=None):
    """Connected components (S4, ``bwlabeln``) of a chunked mask, across chunk borders.

    Args:
        mask: boolean (P, M, N), a dask array (or an array-like, wrapped); non-zero is True.
        connectivity: 6, 18 or 26.
        compute: computes dask collections into a tuple (default ``dask.compute``).

    Returns:
        ``(labels, n)``: a lazy dask array (P, M, N) of the mask's chunks, int32 (int64 from
        2³¹ components on), labels 1..n numbered as ``features.label_components`` numbers
        them (by first voxel in C order), 0 outside the mask; and n.

    Raises:
        ValueError: not 3-D, or a connectivity other than 6, 18, 26.
    """
    labels, n, _ = _label(mask, connectivity, compute, False)
    return labels, n


def label_boxes(mask, *, connectivity=26, compute=None):
    """:func:`label` and, from the same pass, :func:`boxes` of the labels it returns.

    Each chunk's labels bring their voxel counts and boxes to the equivalence solve, where
    they are reduced onto the components: no pass over the labels is needed for them.

    Returns:
        ``(labels, n, sizes, lo, hi)``: as :func:`label`, then as :func:`boxes`.
    """
    labels, n, (sizes, lo, hi) = _label(mask, connectivity, compute, True)
    return labels, n, sizes, lo, hi


def _label(mask, connectivity, compute, want_boxes):
    mask = _as_dask(mask, "mask")
    structure = features.structure(connectivity)
    offsets = np.argwhere(structure) - 1
    offsets = offsets[np.any(offsets != 0, axis=1)]
    summary = _per_chunk(mask, _chunk_pass, structure)
    faces = [summary.map_blocks(_summary_face, i, dtype=object, meta=np.empty((0, 0, 0), object))
             for i in range(6)]
    grid = summary.shape
    pair_arrays = []
    for step in _steps(offsets):
        sa = tuple(slice(max(0, -d), g - max(0, d)) for d, g in zip(step, grid, strict=True))
        sb = tuple(slice(max(0, d), g - max(0, -d)) for d, g in zip(step, grid, strict=True))
        if all(x.stop > x.start for x in sa):
            moved = step != 0
            axis = int(np.flatnonzero(moved)[0])
            pair_arrays.append(da.map_blocks(
                _step_pairs, faces[2 * axis + 1][sa], faces[2 * axis][sb], axis,
                offsets[np.all(offsets[:, moved] == step[moved], axis=1)],
                dtype=object, meta=np.empty((0, 0, 0), object)))
    chunks, *pairs = _compute(compute, summary.map_blocks(_summary_objects, dtype=object,
                                                          meta=np.empty((0, 0, 0), object)),
                              *pair_arrays)
    chunks = list(np.asarray(chunks).ravel())
    minima = [c["minima"] for c in chunks]
    n_chunks = len(minima)
    starts = np.concatenate([[0], np.cumsum([m.size for m in minima])]).astype(np.int64)
    total = int(starts[-1])
    n, final = 0, np.zeros(0, np.int64)
    if total:
        pairs = np.concatenate([np.empty((0, 2), np.int64)]
                               + [p for arr in pairs for p in np.asarray(arr).ravel()]) - 1
        nodes = np.unique(starts[pairs % n_chunks] + pairs // n_chunks, axis=0)
        graph = coo_matrix((np.ones(len(nodes), np.int8), (nodes[:, 0], nodes[:, 1])),
                           shape=(total, total))
        n, comp = connected_components(graph, directed=False)
        first = np.full(n, np.iinfo(np.int64).max, np.int64)
        np.minimum.at(first, comp, np.concatenate(minima))
        rank = np.empty(n, np.int64)
        rank[np.argsort(first)] = np.arange(1, n + 1)
        final = rank[comp]
    dtype = np.int32 if n <= np.iinfo(np.int32).max else np.int64
    labels = mask.map_blocks(_relabel_chunk, structure, dask.delayed(starts),
                             dask.delayed(final.astype(dtype)), dtype=dtype,
                             meta=np.empty((0, 0, 0), dtype))
    found = None
    if want_boxes:
        sizes = np.zeros(n + 1, np.int64)
        np.add.at(sizes, final, np.concatenate([c["sizes"] for c in chunks]))
        sizes[0] = sum(c["zeros"] for c in chunks)
        lo = np.full((3, n + 1), np.iinfo(np.int64).max, np.int64)
        hi = np.full((3, n + 1), -2, np.int64)
        for d in range(3):
            np.minimum.at(lo[d], final, np.concatenate([c["lows"][d] for c in chunks]))
            np.maximum.at(hi[d], final, np.concatenate([c["highs"][d] for c in chunks]))
        found = (sizes, lo[:, 1:].T.copy(), hi[:, 1:].T + 1)
    return labels, int(n), found


def _chunk_objects(block, block_info=None):
    """Per chunk: labels present, voxel counts, index minima and maxima (3, k), value range."""
    lab = np.asarray(block)
    origin = [start for start, _ in block_info[0]["array-location"]]
    flat = lab.ravel()
    nz = np.flatnonzero(flat)
    order = np.argsort(flat[nz], kind="stable")
    values = flat[nz][order]
    starts = np.flatnonzero(np.r_[True, values[1:] != values[:-1]]) if values.size else nz[:0]
    coords = np.unravel_index(nz[order], lab.shape)
    lows = np.zeros((3, starts.size), np.int64)
    highs = np.zeros((3, starts.size), np.int64)
    if starts.size:
        for d in range(3):
            lows[d] = np.minimum.reduceat(coords[d], starts) + origin[d]
            highs[d] = np.maximum.reduceat(coords[d], starts) + origin[d]
    sizes = np.diff(np.r_[starts, values.size]).astype(np.int64)
    span = (int(flat.min()), int(flat.max())) if flat.size else (0, 0)
    return _object_block((values[starts].astype(np.int64), sizes, lows, highs,
                          flat.size - nz.size, span))


def boxes(labels, n, *, compute=None):
    """Voxel counts and bounding boxes of labels 1..n of a chunked label volume, as arrays.

    The array form of :func:`objects`: a volume of millions of objects keeps three integers
    a corner instead of a tuple of three slices per object.

    Args:
        labels: integer (P, M, N), a dask array (or an array-like, wrapped), values 0..n.
        n: the largest label.
        compute: computes dask collections into a tuple (default ``dask.compute``).

    Returns:
        ``(sizes, lo, hi)``: int64 (n + 1,) voxel counts (``sizes[0]`` the background), equal
        to ``np.bincount(labels.ravel(), minlength=n + 1)``; int64 (n, 3) inclusive lower and
        exclusive upper corners of label k in row k - 1 (P, M, N), ``-1`` for an empty label.

    Raises:
        ValueError: not 3-D, not integer, a negative or non-integer ``n``, or a value
            outside 0..n.
    """
    labels = _as_dask(labels, "labels")
    if not np.issubdtype(labels.dtype, np.integer):
        raise ValueError(f"labels: expected integer labels, found {labels.dtype}")
    if not (isinstance(n, int | np.integer) and n >= 0):
        raise ValueError(f"n: expected an integer label count ≥ 0, found {n!r}")
    n = int(n)
    (results,) = _compute(compute, _per_chunk(labels, _chunk_objects))
    results = list(np.asarray(results).ravel())
    lo = min(r[5][0] for r in results)
    hi = max(r[5][1] for r in results)
    if lo < 0 or hi > n:
        raise ValueError(f"labels: expected values in 0..{n}, found {lo}..{hi}")
    sizes = np.zeros(n + 1, np.int64)
    low = np.full((3, n + 1), np.iinfo(np.int64).max, np.int64)
    high = np.full((3, n + 1), -2, np.int64)
    for values, counts, lows, highs, zeros, _ in results:
        sizes[0] += zeros
        np.add.at(sizes, values, counts)
        for d in range(3):
            np.minimum.at(low[d], values, lows[d])
            np.maximum.at(high[d], values, highs[d])
    empty = sizes[1:] == 0
    low, high = low[:, 1:].T.copy(), high[:, 1:].T + 1
    low[empty] = -1
    high[empty] = -1
    return sizes, low, high


def objects(labels, n, *, compute=None):
    """Voxel counts and bounding boxes of labels 1..n of a chunked label volume.

    Args:
        labels: integer (P, M, N), a dask array (or an array-like, wrapped), values 0..n.
        n: the largest label.
        compute: computes dask collections into a tuple (default ``dask.compute``).

    Returns:
        ``(sizes, slices)``: int64 (n + 1,) voxel counts (``sizes[0]`` the background), equal
        to ``np.bincount(labels.ravel(), minlength=n + 1)``; a list of n tuples of three
        slices (P, M, N) or ``None`` for an empty label, equal to
        ``scipy.ndimage.find_objects(labels, max_label=n)``. :func:`boxes` gives the same
        as arrays.

    Raises:
        ValueError: not 3-D, not integer, a negative or non-integer ``n``, or a value
            outside 0..n.
    """
    sizes, low, high = boxes(labels, n, compute=compute)
    slices = [tuple(slice(int(a), int(b)) for a, b in zip(lo, hi, strict=True))
              if size else None for size, lo, hi in zip(sizes[1:], low, high, strict=True)]
    return sizes, slices
