# SPDX-License-Identifier: MIT
"""Maps of the microstructure over a whole bead: the metrics of spec 03 §4 per block.

The dissertation samples a bead section with four 250³ ROIs (spec 03 §1 "ROI positions",
l. 785). Here the whole volume is cut into cubic blocks and every block gets the phase
fractions (§4.1, Eq. 3.1), the length-weighted orientation tensor (§4.6, Eq. 3.5), the
tip-void fraction ϑ_vt (§4.2) and the void size and sphericity means (§4.3–4.4, Eqs. 3.3–3.4).
:func:`block_maps` builds the maps from a label volume (numpy, or dask for volumes larger than
memory) and per-void / per-segment tables (:func:`tables_for_maps` makes them from
:func:`fenicsvoid.microct.analysis.characterise`); :func:`write_xdmf` writes files ParaView
opens; :func:`maps_figure` draws the maps over the bead section; :func:`pick_rois` places the
four ROIs of the dissertation by position and :func:`roi_values` reads the maps there;
:func:`representative_size` finds the block size at which block-to-block scatter falls below
a tolerance.

Choices the spec leaves open:

* **Blocks.** Cubes of ``block`` voxels from index 0 along every array axis; the grid is
  ⌈P/block⌉ × ⌈M/block⌉ × ⌈N/block⌉ in the array order (P, M, N). Partial blocks at the high
  faces are kept, each with its own voxel count (``voxels``), so that every voxel is in
  exactly one block and voxel-weighted means of the block fractions are the whole-volume
  fractions (as V19 of spec 03 §7 for the RVE partition). They hold fewer voxels and are
  noisier; :func:`map_noise` leaves them out.
* **Counting** (§4.1). Fractions are exact voxel counts over block voxels. A numpy array, a
  memory map, or any array that slices into numpy (a zarr or h5py array) is read in slabs of
  planes; a dask array chunk by chunk, and the chunk grid need not align with the block grid:
  each chunk of ``Array.to_delayed()`` goes through one ``dask.delayed`` call that returns the
  fibre and void voxel counts of the part of every block the chunk meets, and the parts are
  summed into the block grid after ``dask.compute`` (on the active distributed ``Client``, or
  dask's default scheduler without one). The volume is never materialised; what comes back is
  the size of the block grid. Labels outside 0, 1, 2 are refused.
* **Assignment of objects to blocks.** A skeleton segment belongs to the block of its
  midpoint, a void to the block of its centroid (index coordinates; voxel i spans
  [i − ½, i + ½), so block b spans [b·block − ½, (b + 1)·block − ½)); points outside the
  volume (a clipped fibre axis may end on a face) go to the nearest block. A void or a
  segment is counted whole in one block: a void larger than a block adds its whole volume
  there, so void maps are meaningful for blocks larger than the voids (d_vf ≈ 30 µm ≈ 21
  voxels in the dissertation).
* **Per-block metrics.** ``orientation_tensor`` = Σ l p⊗p / Σ l over the block's segments
  (Eq. 3.5, physical frame, trace 1); ``tip_void_fraction`` = V_vt/V_v over the block's voids
  (category 1 of :data:`fenicsvoid.microct.features.CATEGORIES`); ``void_diameter_mean`` and
  ``void_sphericity_mean`` are number means (as ``analysis.metrics_from_tables``). A block
  without segments or voids has NaN there (null in JSON), never 0. Maps from a table that was
  not given are None (not measured).
* **Positions.** Physical coordinates (x, y, z) in m put the volume in
  [0, X·h] × [0, Y·h] × [0, Z·h]: the voxel of index i along the array axis of physical axis k
  is centred at (i + ½)·h when the axis runs towards +k, at (S − i − ½)·h when it runs
  towards −k (``"-x"`` in ``axes``), S its side. This is the order of
  :func:`fenicsvoid.microct.io.to_xyz`, whose index 0 is the low end of every physical axis.
  ``centres`` are the centres of the blocks' voxel ranges.
* **Files.** :func:`write_xdmf` writes the block grid in the physical order: every map goes
  through :func:`~fenicsvoid.microct.io.to_xyz` (tensors component by component) and is
  stored as ``[iz, iy, ix]`` (XDMF's C order, x fastest). A grid without partial blocks is a
  ``3DCoRectMesh`` with ``ORIGIN_DXDYDZ`` (origin 0, spacing block·h, both in the order
  z, y, x as XDMF reads them); a grid with partial blocks cannot be one (its last cells are
  smaller), so it is a ``3DRectMesh`` with ``VXVYVZ`` node coordinates. Lengths in m. The
  orientation tensor is a ``Tensor`` attribute (9 components, row-major xx, xy, …, zz).
  The ``.npz`` beside it holds the :class:`BlockMaps` fields in the array block order
  (P, M, N); :func:`load_maps` reads it back.
* **Pooling** (figures, ROIs). Maps are pooled over several blocks as the whole set would be
  measured: fractions by voxel counts, the tensor by segment length, ϑ_vt by void volume, the
  void means by void count. The figure pools along z (the print direction, the bead axis).
* **ROI positions** (§1: I near the bead base, II at the centre, III near the free surface at
  the side, IV near the upper surface; coordinates not given): I is at low y, x centred;
  II centred in x and y; III at high x, y centred; IV at high y, x centred; all centred along
  z. "Low" and "high" are one ``margin`` (default ⌊size/4⌋ voxels) from the faces, in the
  physical sense of ``axes``; a size that does not fit with its margins is refused. A ROI's
  values pool the blocks whose centres lie in the ROI.
* **Representative size.** The noise of a scalar map is the RMS over the full blocks of
  r = v − (mean of the face neighbours), scaled by 1/√(1 + 1/(2k)), divided by the global
  value (the whole-volume fraction, or the map pooled over all blocks). Only the k axes along
  which both face neighbours are full blocks with a finite value enter (k = 0: the block is
  left out), so r is exactly 0 for any field that is affine in the block index (a smooth
  gradient across the bead is physics, not noise) and, for blocks with independent scatter
  of standard deviation σ, E[r²]/(1 + 1/(2k)) = σ²: the noise is σ/global, which falls like
  block^(−3/2) for a Poisson field. For the fractions r is computed from the integer counts,
  so an affine field gives exactly 0. The representative size is the smallest size tried at
  which the noise of both the void and the fibre fraction is below ``tolerance``; None if no
  size reaches it, or if the noise cannot be measured (fewer than three full blocks along
  every axis).
"""

import dataclasses
import math

import numpy as np

from fenicsvoid.microct import features, metrics
from fenicsvoid.microct.io import check_spacing, parse_axes, to_xyz

__all__ = ["BlockMaps", "NOISE_MAPS", "ROI_NAMES", "RepresentativeSize", "UNITS", "block_maps",
           "fibre_midpoints", "load_maps", "map_noise", "maps_figure", "pick_rois", "pooled_values",
           "representative_size", "roi_values", "section_maps", "tables_for_maps", "write_xdmf"]

_SLAB_VOXELS = 1 << 20
"""Voxels per slab when a numpy volume is counted (bounded temporary memory)."""

ROI_NAMES = ("I", "II", "III", "IV")
"""The four ROIs of the dissertation (spec 03 §1)."""

UNITS = {"voxels": "voxel", "void_fraction": "-", "fibre_fraction": "-",
         "orientation_tensor": "-", "segment_length": "m", "segment_count": "-",
         "tip_void_fraction": "-", "void_volume": "m^3", "tip_void_volume": "m^3",
         "void_count": "-", "void_diameter_mean": "m", "void_sphericity_mean": "-"}
"""Units of the per-block maps written to files."""

NOISE_MAPS = ("void_fraction", "fibre_fraction", "tip_void_fraction", "void_diameter_mean",
              "void_sphericity_mean", "a_xx", "a_yy", "a_zz")
"""Scalar maps whose block-to-block noise :func:`map_noise` measures."""


@dataclasses.dataclass
class BlockMaps:
    """Per-block metrics of a volume; grids (BP, BM, BN) in the array block order.

    Attributes:
        shape: (P, M, N) of the volume, voxels.
        block: block side, voxels.
        spacing: voxel size h, m.
        axes: array-axes mapping (see :mod:`fenicsvoid.microct.io`).
        voxels: int64 (BP, BM, BN) voxels per block (fewer in partial blocks).
        phase_voxels: int64 (BP, BM, BN, 3) matrix, fibre and void voxels.
        void_fraction: (BP, BM, BN) ϑ_v (Eq. 3.1).
        fibre_fraction: (BP, BM, BN) ϑ_f (Eq. 3.1).
        centres: (BP, BM, BN, 3) block centres (x, y, z), m.
        orientation_tensor: (BP, BM, BN, 3, 3) a_ij (Eq. 3.5, physical frame), NaN without
            segments; None without a segment table.
        segment_length: (BP, BM, BN) Σ l of the block's segments, m; None without a table.
        segment_count: int64 (BP, BM, BN); None without a segment table.
        void_count: int64 (BP, BM, BN); None without a void table.
        void_volume: (BP, BM, BN) V_v of the block's voids, m³; None without a void table.
        tip_void_volume: (BP, BM, BN) V_vt, m³; None without a void table.
        tip_void_fraction: (BP, BM, BN) ϑ_vt = V_vt/V_v, NaN without voids.
        void_diameter_mean: (BP, BM, BN) number mean of d_v (Eq. 3.3), m; NaN without voids.
        void_sphericity_mean: (BP, BM, BN) number mean of Φ (Eq. 3.4); NaN without voids.
    """

    shape: tuple
    block: int
    spacing: float
    axes: str
    voxels: np.ndarray
    phase_voxels: np.ndarray
    void_fraction: np.ndarray
    fibre_fraction: np.ndarray
    centres: np.ndarray
    orientation_tensor: np.ndarray = None
    segment_length: np.ndarray = None
    segment_count: np.ndarray = None
    void_count: np.ndarray = None
    void_volume: np.ndarray = None
    tip_void_volume: np.ndarray = None
    tip_void_fraction: np.ndarray = None
    void_diameter_mean: np.ndarray = None
    void_sphericity_mean: np.ndarray = None

    @property
    def grid(self):
        """(BP, BM, BN): blocks along each array axis."""
        return tuple(int(s) for s in self.voxels.shape)

    @property
    def has_segments(self):
        """Whether the maps hold the orientation tensor."""
        return self.orientation_tensor is not None

    @property
    def has_voids(self):
        """Whether the maps hold the void statistics."""
        return self.void_count is not None

    def scalar(self, name):
        """One scalar map (BP, BM, BN) by name, ``a_xx`` … ``a_zz`` for tensor components.

        Args:
            name: a field of :data:`UNITS` other than the tensor, or ``a_ij`` (i ≤ j).

        Returns:
            The (BP, BM, BN) array.

        Raises:
            ValueError: unknown name, or a map that was not measured.
        """
        comp = {"a_xx": (0, 0), "a_yy": (1, 1), "a_zz": (2, 2), "a_xy": (0, 1),
                "a_xz": (0, 2), "a_yz": (1, 2)}
        if name in comp:
            if not self.has_segments:
                raise ValueError(f"name: expected a measured map, found {name!r} (no segments)")
            return self.orientation_tensor[(...,) + comp[name]]
        if name not in UNITS or name == "orientation_tensor":
            raise ValueError(f"name: expected one of {', '.join(NOISE_MAPS)}, found {name!r}")
        value = getattr(self, name)
        if value is None:
            raise ValueError(f"name: expected a measured map, found {name!r} (no table)")
        return value


# ----------------------------------------------------------------------------- validation


def _check_block(block, key="block"):
    if (isinstance(block, bool) or not isinstance(block, int | np.integer | float)
            or not math.isfinite(block) or block != int(block) or block < 1):
        raise ValueError(f"{key}: expected a positive integer side in voxels, found {block!r}")
    return int(block)


def _check_labels(labels):
    shape = tuple(int(s) for s in getattr(labels, "shape", ()))
    if len(shape) != 3:
        raise ValueError(f"labels: expected a 3-D array (P, M, N), found shape {shape}")
    dtype = np.dtype(labels.dtype)
    if not np.issubdtype(dtype, np.integer):
        raise ValueError(f"labels: expected integer labels 0, 1, 2, found dtype {dtype}")
    if min(shape) < 1:
        raise ValueError(f"labels: expected a non-empty volume, found shape {shape}")
    return shape


def _column(table, key, name, shape, *, dtype=float):
    if key not in table:
        raise ValueError(f"{name}: expected a key {key!r}, found keys {sorted(table)}")
    a = np.asarray(table[key], dtype=dtype)
    if a.ndim == 1 and len(shape) == 2 and a.size == 0:
        a = a.reshape(0, 3)
    if a.shape[1:] != shape[1:] or a.ndim != len(shape):
        raise ValueError(f"{name}: expected {key!r} of shape {('n',) + shape[1:]}, found "
                         f"{a.shape}")
    if dtype is float and not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: expected finite values in {key!r}, found NaN or inf")
    return a


def _check_voids(voids):
    if not isinstance(voids, dict):
        raise ValueError(f"voids: expected a dict of arrays, found {type(voids).__name__}")
    out = {"centroid": _column(voids, "centroid", "voids", (0, 3))}
    for key in ("volume", "equivalent_diameter", "sphericity"):
        out[key] = _column(voids, key, "voids", (0,))
    out["category"] = _column(voids, "category", "voids", (0,), dtype=np.int64)
    n = out["centroid"].shape[0]
    for key, a in out.items():
        if a.shape[0] != n:
            raise ValueError(f"voids: expected {n} rows in {key!r} (as 'centroid'), found "
                             f"{a.shape[0]}")
    if np.any(out["volume"] < 0):
        raise ValueError("voids: expected non-negative 'volume', found negative values")
    if out["category"].size and (out["category"].min() < 0 or out["category"].max() > 2):
        raise ValueError(f"voids: expected 'category' 0 matrix, 1 tip, 2 fibre-not-tip, found "
                         f"values {sorted(set(out['category'].tolist()) - {0, 1, 2})}")
    return out


def _check_segments(segments):
    if not isinstance(segments, dict):
        raise ValueError(f"segments: expected a dict of arrays, found "
                         f"{type(segments).__name__}")
    out = {"midpoint": _column(segments, "midpoint", "segments", (0, 3)),
           "direction": _column(segments, "direction", "segments", (0, 3)),
           "length": _column(segments, "length", "segments", (0,))}
    n = out["midpoint"].shape[0]
    for key, a in out.items():
        if a.shape[0] != n:
            raise ValueError(f"segments: expected {n} rows in {key!r} (as 'midpoint'), found "
                             f"{a.shape[0]}")
    if np.any(out["length"] < 0):
        raise ValueError("segments: expected non-negative 'length', found negative values")
    norm = np.linalg.norm(out["direction"], axis=1)
    if np.any(norm == 0):
        raise ValueError("segments: expected non-zero 'direction' vectors, found zero rows")
    out["direction"] = out["direction"] / norm[:, None]
    return out


# ----------------------------------------------------------------------------- counting


def _grid_shape(shape, block):
    return tuple(-(-s // block) for s in shape)


def _chunk_counts(chunk, offset, blocks):
    """Fibre and void voxels of the blocks a chunk meets, for every block side of ``blocks``.

    One reduction over the chunk's voxels onto the cells cut by every side's block edges
    (the union of the edges), then, per side, sums of those cells: the representative-size
    study reads each chunk once for all its sides.

    Args:
        chunk: integer labels (p, m, n), a piece of the volume.
        offset: (3,) index of the chunk's first voxel in the volume.
        blocks: block sides, voxels.

    Returns:
        ``(per_side, low, high)``: for each side ``(first, counts)``, the block index (3,) of
        the chunk's first voxel and int64 counts (bp, bm, bn, 2) of labels 1 and 2 in the
        blocks met; and the chunk's smallest and largest label.
    """
    chunk = np.asarray(chunk)
    offset = [int(o) for o in offset]
    cells = []
    for o, n in zip(offset, chunk.shape, strict=True):
        edges = [np.arange((o // b + 1) * b, o + n, b) for b in blocks]
        cells.append((np.unique(np.concatenate([[o]] + edges)) - o).astype(np.intp))
    base = np.empty(tuple(len(c) for c in cells) + (2,), np.int64)
    for j, phase in enumerate((1, 2)):
        c = np.add.reduceat(chunk == phase, cells[0], axis=0, dtype=np.int64)
        c = np.add.reduceat(c, cells[1], axis=1)
        base[..., j] = np.add.reduceat(c, cells[2], axis=2)
    per_side = []
    for b in blocks:
        c = base
        for axis, (o, e) in enumerate(zip(offset, cells, strict=True)):
            owner = (o + e) // b  # the block of each cell, non-decreasing
            c = np.add.reduceat(c, np.flatnonzero(np.r_[True, owner[1:] != owner[:-1]]),
                                axis=axis)
        per_side.append((tuple(o // b for o in offset), c))
    return per_side, int(chunk.min()), int(chunk.max())


def _is_dask(labels):
    return type(labels).__module__.split(".")[0] == "dask"


def _phase_counts(labels, shape, blocks):
    """int64 (BP, BM, BN, 3) matrix/fibre/void voxels per block, and the blocks' voxels.

    For each side of ``blocks``, from one pass over the volume (numpy or dask labels).
    """
    blocks = tuple(int(b) for b in blocks)
    if _is_dask(labels):
        import dask

        offsets = [np.concatenate([[0], np.cumsum(c)[:-1]]) for c in labels.chunks]
        parts = labels.to_delayed()
        calls = [dask.delayed(_chunk_counts)(parts[idx], tuple(int(offsets[a][i])
                                                               for a, i in enumerate(idx)),
                                             blocks)
                 for idx in np.ndindex(*parts.shape)]
        results = dask.compute(*calls)
    else:
        plane = shape[1] * shape[2]
        step = max(1, _SLAB_VOXELS // max(plane, 1))
        results = [_chunk_counts(labels[p:p + step], (p, 0, 0), blocks)
                   for p in range(0, shape[0], step)]
    low = min(r[1] for r in results)
    high = max(r[2] for r in results)
    if low < 0 or high > 2:
        raise ValueError(f"labels: expected values 0 (matrix), 1 (fibre), 2 (void), found "
                         f"values from {low} to {high}")
    out = []
    for k, block in enumerate(blocks):
        counts = np.zeros(_grid_shape(shape, block) + (3,), np.int64)
        for per_side, _, _ in results:
            first, c = per_side[k]
            sl = tuple(slice(f, f + n) for f, n in zip(first, c.shape[:3], strict=True))
            counts[sl + (slice(1, 3),)] += c
        voxels = _block_voxels(shape, block)
        counts[..., 0] = voxels - counts[..., 1] - counts[..., 2]
        out.append((counts, voxels))
    return out


def _block_voxels(shape, block):
    sides = [np.minimum(block, s - np.arange(0, s, block)) for s in shape]
    return (sides[0][:, None, None] * sides[1][None, :, None]
            * sides[2][None, None, :]).astype(np.int64)


def _block_of(points, shape, block):
    """Flat block index of index-frame points (n, 3); points outside go to the edge block."""
    grid = _grid_shape(shape, block)
    b = np.floor((np.asarray(points, float).reshape(-1, 3) + 0.5) / block).astype(np.int64)
    b = np.clip(b, 0, np.array(grid) - 1)
    return np.ravel_multi_index(tuple(b.T), grid) if b.size else np.zeros(0, np.int64)


def _positions(index, shape, axes, h):
    """Index-frame points (..., 3) → physical positions (x, y, z), m (module docstring)."""
    axis_of, sign = parse_axes(axes)
    u = np.asarray(index, float)
    out = np.empty(u.shape)
    for k in range(3):
        a = axis_of[k]
        i = u[..., a] if sign[k] > 0 else shape[a] - 1 - u[..., a]
        out[..., k] = (i + 0.5) * h
    return out


def _ratio(num, den):
    num = np.asarray(num, float)
    den = np.asarray(den, float)
    safe = np.where(den > 0, den, 1.0)
    if num.ndim > den.ndim:
        safe = safe.reshape(safe.shape + (1,) * (num.ndim - den.ndim))
        ok = (den > 0).reshape(safe.shape)
    else:
        ok = den > 0
    return np.where(ok, num / safe, np.nan)


# ----------------------------------------------------------------------------- maps


def block_maps(labels, *, block, spacing, axes="zyx", voids=None, segments=None):
    """Per-block phase fractions, orientation tensor and void statistics of a volume.

    Eq. (3.1) per block from exact voxel counts; Eq. (3.5) over the segments whose midpoint is
    in the block; ϑ_vt (§4.2) and the means of Eqs. (3.3)–(3.4) over the voids whose centroid
    is in the block (module docstring for the rules).

    Args:
        labels: integer labels (P, M, N), 0 matrix / 1 fibre / 2 void; a numpy array (or
            memory map) or a dask array of any chunks.
        block: block side, voxels (partial blocks at the high faces are kept).
        spacing: voxel size h, m.
        axes: array-axes mapping (see :mod:`fenicsvoid.microct.io`).
        voids: dict of arrays over the n voids: ``centroid`` (n, 3) index coordinates,
            ``volume`` (n,) m³, ``equivalent_diameter`` (n,) m, ``sphericity`` (n,),
            ``category`` (n,) 0 matrix, 1 tip, 2 fibre-not-tip; None leaves the void maps
            out.
        segments: dict of arrays over the n skeleton segments: ``midpoint`` (n, 3) index
            coordinates, ``direction`` (n, 3) physical-frame vectors (normalised here),
            ``length`` (n,) m; None leaves the orientation map out.

    Returns:
        :class:`BlockMaps`.

    Raises:
        ValueError: bad labels, block, spacing, axes or tables.
    """
    h = check_spacing(spacing)
    parse_axes(axes)
    block = _check_block(block)
    shape = _check_labels(labels)
    voids = None if voids is None else _check_voids(voids)
    segments = None if segments is None else _check_segments(segments)
    return _block_maps(shape, block, h, axes, voids, segments,
                       _phase_counts(labels, shape, (block,))[0])


def _block_maps(shape, block, h, axes, voids, segments, phase_counts):
    """:func:`block_maps` of checked arguments and the blocks' phase counts."""
    counts, voxels = phase_counts
    grid = voxels.shape
    nb = voxels.size
    lo = [np.arange(0, s, block) for s in shape]
    mid = np.stack(np.meshgrid(*[a + (np.minimum(a + block, s) - 1 - a) / 2.0
                                 for a, s in zip(lo, shape, strict=True)], indexing="ij"),
                   axis=-1)
    out = BlockMaps(shape=shape, block=block, spacing=h, axes=axes, voxels=voxels,
                    phase_voxels=counts, void_fraction=_ratio(counts[..., 2], voxels),
                    fibre_fraction=_ratio(counts[..., 1], voxels),
                    centres=_positions(mid, shape, axes, h))
    if segments is not None:
        b = _block_of(segments["midpoint"], shape, block)
        w, p = segments["length"], segments["direction"]
        length = np.bincount(b, weights=w, minlength=nb)
        tensor = np.empty((nb, 3, 3))
        for i in range(3):
            for j in range(i, 3):
                tensor[:, i, j] = tensor[:, j, i] = np.bincount(b, weights=w * p[:, i] * p[:, j],
                                                                minlength=nb)
        out.segment_length = length.reshape(grid)
        out.segment_count = np.bincount(b, minlength=nb).astype(np.int64).reshape(grid)
        out.orientation_tensor = _ratio(tensor.reshape(grid + (3, 3)), out.segment_length)
    if voids is not None:
        b = _block_of(voids["centroid"], shape, block)
        vol = voids["volume"]
        tip = np.where(voids["category"] == 1, vol, 0.0)
        out.void_count = np.bincount(b, minlength=nb).astype(np.int64).reshape(grid)
        out.void_volume = np.bincount(b, weights=vol, minlength=nb).reshape(grid)
        out.tip_void_volume = np.bincount(b, weights=tip, minlength=nb).reshape(grid)
        out.tip_void_fraction = _ratio(out.tip_void_volume, out.void_volume)
        out.void_diameter_mean = _ratio(
            np.bincount(b, weights=voids["equivalent_diameter"], minlength=nb).reshape(grid),
            out.void_count)
        out.void_sphericity_mean = _ratio(
            np.bincount(b, weights=voids["sphericity"], minlength=nb).reshape(grid),
            out.void_count)
    return out


def _additive(maps):
    """Per-block sums from which every map is a ratio (the pooling of the module docstring)."""
    add = {"voxels": maps.voxels, "fibre": maps.phase_voxels[..., 1],
           "void": maps.phase_voxels[..., 2]}
    if maps.has_segments:
        L = maps.segment_length
        add["length"] = L
        add["tensor"] = np.where(L[..., None, None] > 0,
                                 np.nan_to_num(maps.orientation_tensor) * L[..., None, None], 0.0)
    if maps.has_voids:
        n = maps.void_count
        add.update({"void_count": n, "void_volume": maps.void_volume,
                    "tip_volume": maps.tip_void_volume,
                    "diameter": np.where(n > 0, np.nan_to_num(maps.void_diameter_mean) * n, 0.0),
                    "sphericity": np.where(n > 0, np.nan_to_num(maps.void_sphericity_mean) * n,
                                           0.0)})
    return add


def _pooled(add):
    """Maps from summed additive quantities (any common shape)."""
    out = {"voxels": add["voxels"], "void_fraction": _ratio(add["void"], add["voxels"]),
           "fibre_fraction": _ratio(add["fibre"], add["voxels"])}
    if "length" in add:
        out["orientation_tensor"] = _ratio(add["tensor"], add["length"])
        out["segment_length"] = add["length"]
    if "void_count" in add:
        out.update({"void_count": add["void_count"], "void_volume": add["void_volume"],
                    "tip_void_fraction": _ratio(add["tip_volume"], add["void_volume"]),
                    "void_diameter_mean": _ratio(add["diameter"], add["void_count"]),
                    "void_sphericity_mean": _ratio(add["sphericity"], add["void_count"])})
    return out


def pooled_values(maps, mask=None):
    """The maps pooled over a set of blocks, as that set measured as one region would give.

    Fractions pool by voxel counts, the tensor by segment length, ϑ_vt by void volume, the void
    means by void count (exact up to rounding).

    Args:
        maps: :class:`BlockMaps`.
        mask: bool (BP, BM, BN), the blocks pooled; None: all of them.

    Returns:
        dict: ``voxels``, ``blocks``, ``void_fraction``, ``fibre_fraction`` and, where measured,
        ``orientation_tensor`` (3, 3), ``segment_length`` (m), ``void_count``,
        ``void_volume`` (m³), ``tip_void_fraction``, ``void_diameter_mean`` (m),
        ``void_sphericity_mean``; NaN for an empty set.

    Raises:
        ValueError: a mask of another shape than the block grid.
    """
    mask = np.ones(maps.grid, bool) if mask is None else np.asarray(mask, bool)
    if mask.shape != maps.grid:
        raise ValueError(f"mask: expected shape {maps.grid}, found {mask.shape}")
    add = {k: v[mask].sum(axis=0) for k, v in _additive(maps).items()}
    out = {k: (v.item() if np.ndim(v) == 0 else v) for k, v in _pooled(add).items()}
    out["blocks"] = int(mask.sum())
    return out


# ----------------------------------------------------------------------------- tables


def fibre_midpoints(fibre, params, d_f):
    """Midpoints (index frame) of a fibre's orientation segments, in ``fibre.segments`` order."""
    if params.segment_split == "spectral":
        pieces = features.spectral_segments(fibre.skeleton, tol=params.straight_tol,
                                            width=params.spectral_width * d_f, midpoints=True)
    else:
        pieces = features.straight_segments(fibre.skeleton, tol=params.straight_tol,
                                            midpoints=True)
    given = fibre.segments
    same = len(pieces) == len(given) and all(
        math.isclose(lp, lg, rel_tol=1e-9, abs_tol=1e-9)
        and abs(abs(float(np.dot(pp, pg))) - 1.0) < 1e-9
        for (pp, lp, _), (pg, lg) in zip(pieces, given, strict=False))
    if same:
        return [m for _, _, m in pieces]
    if len(given) == 1:
        # One segment that is not the split of the skeleton (e.g. a ground-truth fibre, whose
        # skeleton is its two clipped axis ends): the centre of the skeleton's extent along it.
        p = np.asarray(given[0][0], float)
        pts = np.asarray(fibre.skeleton, float)
        c = pts.mean(axis=0)
        t = (pts - c) @ p
        return [c + 0.5 * (t.min() + t.max()) * p]
    raise ValueError(f"characterisation: expected fibre segments that are the "
                     f"{params.segment_split!r} split of each fibre's skeleton, found "
                     f"{len(given)} segments against {len(pieces)} pieces")


def tables_for_maps(characterisation):
    """The void and segment tables of :func:`block_maps` from an in-memory characterisation.

    Void centroids come from :func:`fenicsvoid.microct.metrics.component_table` of the void
    labels; volumes, diameters, sphericities and categories from the characterisation's void
    table (the same components, in the same order). The characterisation keeps each
    segment's direction and length but not its position, so the midpoints are recomputed by
    splitting each fibre's skeleton again as :func:`~fenicsvoid.microct.features.detect_fibres`
    did (``segment_split`` and ``straight_tol`` of its parameters): midpoint = centre of the
    piece's projection extent on its principal axis. The recomputed directions and lengths are
    checked against the stored ones; a fibre with one given segment that is not the split of
    its skeleton (a ground-truth fibre) has the centre of its skeleton's extent.

    Args:
        characterisation: :class:`fenicsvoid.microct.analysis.Characterisation`.

    Returns:
        ``(voids, segments)``: dicts for :func:`block_maps`, directions in the physical frame,
        lengths in m, volumes in m³, midpoints and centroids in index coordinates.

    Raises:
        ValueError: segments that are not the split of the fibres' skeletons.
    """
    ch = characterisation
    h = ch.spacing
    table = ch.tables["voids"]
    comp = metrics.component_table(ch.voids.void_label, spacing=h)
    if comp["volume"].size != table["volume"].size:
        raise ValueError(f"characterisation: expected {table['volume'].size} void components, "
                         f"found {comp['volume'].size}")
    voids = {"centroid": comp["centroid"].reshape(-1, 3), "volume": table["volume"],
             "equivalent_diameter": table["equivalent_diameter"],
             "sphericity": table["sphericity"], "category": table["category"]}
    d_f = ch.params.fibre_diameter_voxels(h)
    mids = [m for f in ch.fibres.fibres if f.voxels > 0
            for m in fibre_midpoints(f, ch.params, d_f)]
    seg = ch.tables["segments"]
    if len(mids) != seg["length"].size:
        raise ValueError(f"characterisation: expected {seg['length'].size} segment midpoints, "
                         f"found {len(mids)}")
    segments = {"midpoint": np.array(mids, float).reshape(-1, 3),
                "direction": seg["direction"].reshape(-1, 3), "length": seg["length"]}
    return voids, segments


# ----------------------------------------------------------------------------- files


def _nodes(maps, k):
    """Node coordinates (m) of the block grid along physical axis k, increasing."""
    axis_of, sign = parse_axes(maps.axes)
    a = axis_of[k]
    S = maps.shape[a]
    bounds = np.minimum(np.arange(maps.grid[a] + 1) * maps.block, S)
    if sign[k] < 0:
        bounds = S - bounds[::-1]
    return bounds * maps.spacing


def _xyz(a, axes):
    """A (BP, BM, BN, ...) grid array in the order (X, Y, Z, ...) via io.to_xyz."""
    a = np.asarray(a)
    if a.ndim == 3:
        return np.ascontiguousarray(to_xyz(a, axes))
    tail = a.shape[3:]
    flat = a.reshape(a.shape[:3] + (-1,))
    comps = [to_xyz(flat[..., i], axes) for i in range(flat.shape[-1])]
    return np.stack(comps, axis=-1).reshape(comps[0].shape + tail)


_FIELDS = ("voxels", "void_fraction", "fibre_fraction", "orientation_tensor", "segment_length",
           "segment_count", "tip_void_fraction", "void_count", "void_volume",
           "tip_void_volume", "void_diameter_mean", "void_sphericity_mean")


def write_xdmf(maps, path):
    """Write the maps as an XDMF file with its data in HDF5 beside it, and a ``.npz``.

    Every map is a cell attribute of a block grid in the physical frame (x, y, z), lengths in
    m (module docstring: ``3DCoRectMesh`` + ``ORIGIN_DXDYDZ`` for a grid of full blocks,
    ``3DRectMesh`` + ``VXVYVZ`` with partial blocks).

    Args:
        maps: :class:`BlockMaps`.
        path: the ``.xdmf`` file; the HDF5 (``.h5``) and ``.npz`` files take its stem.

    Returns:
        ``(xdmf, h5, npz)`` paths.

    Raises:
        ValueError: a path that does not end in ``.xdmf``.
    """
    from fenicsvoid.microct.xdmf import CellGrid

    nodes = [_nodes(maps, k) for k in range(3)]
    cells = [len(v) - 1 for v in nodes]
    if all(maps.shape[a] % maps.block == 0 for a in range(3)):
        d = maps.block * maps.spacing
        grid = CellGrid(path, "block_maps", cells, origin=[v[0] for v in nodes],
                        spacing=(d, d, d))
    else:
        grid = CellGrid(path, "block_maps", cells, nodes=nodes)
    path, npz_path = grid.path, grid.path.with_suffix(".npz")
    with grid:
        for name in _FIELDS:
            value = getattr(maps, name)
            if value is not None:
                grid.cell_data(name, _xyz(value, maps.axes), unit=UNITS[name])
        grid.h5.attrs["block"] = maps.block
        grid.h5.attrs["spacing"] = maps.spacing
        grid.h5.attrs["axes"] = maps.axes
        grid.h5.attrs["shape"] = np.asarray(maps.shape, np.int64)
    save = {k: getattr(maps, k) for k in ("voxels", "phase_voxels", "void_fraction",
                                          "fibre_fraction", "centres") + _FIELDS
            if getattr(maps, k) is not None}
    np.savez(npz_path, shape=np.asarray(maps.shape, np.int64), block=maps.block,
             spacing=maps.spacing, axes=np.str_(maps.axes), **save)
    return path, grid.h5_path, npz_path


def load_maps(path):
    """Read the ``.npz`` of :func:`write_xdmf` back into a :class:`BlockMaps`.

    Args:
        path: the ``.npz`` file.

    Returns:
        :class:`BlockMaps` equal to the one written.
    """
    with np.load(path, allow_pickle=False) as data:
        kw = {k: data[k] for k in data.files if k not in ("shape", "block", "spacing", "axes")}
        return BlockMaps(shape=tuple(int(s) for s in data["shape"]), block=int(data["block"]),
                         spacing=float(data["spacing"]), axes=str(data["axes"]), **kw)


# ----------------------------------------------------------------------------- ROIs


def pick_rois(shape, *, axes="zyx", size, margin=None):
    """Corners of the four ROIs of the dissertation, placed by position in the bead section.

    Spec 03 §1 "ROI positions": I near the bead base (y low, x centred), II at the centre,
    III near the free surface at the side (x high, y centred), IV near the upper surface
    (y high, x centred); every ROI centred along z (the bead axis).

    Args:
        shape: (P, M, N) of the volume.
        axes: array-axes mapping.
        size: ROI side, voxels.
        margin: distance of "low" and "high" ROIs from the faces, voxels (default ⌊size/4⌋).

    Returns:
        dict name (I–IV) → corner (p, m, n), array indices.

    Raises:
        ValueError: a size or margin that does not fit (size + 2·margin > a side).
    """
    axis_of, sign = parse_axes(axes)
    shape = tuple(int(s) for s in shape)
    if len(shape) != 3:
        raise ValueError(f"shape: expected (P, M, N), found {shape}")
    size = _check_block(size, "roi_size")
    margin = size // 4 if margin is None else margin
    if (isinstance(margin, bool) or not isinstance(margin, int | np.integer) or margin < 0):
        raise ValueError(f"margin: expected a non-negative integer in voxels, found {margin!r}")
    margin = int(margin)
    for a in range(3):
        if size + 2 * margin > shape[a]:
            raise ValueError(f"roi_size: expected size + 2·margin ≤ every side of {shape}, "
                             f"found {size} + 2·{margin} = {size + 2 * margin} > {shape[a]} "
                             f"along axis {a} ({'PMN'[a]})")

    def corner(k, where):
        a = axis_of[k]
        S = shape[a]
        if where == "centre":
            return (S - size) // 2
        low = where == "low"
        if (sign[k] > 0) == low:
            return margin
        return S - margin - size

    places = {"I": ("centre", "low"), "II": ("centre", "centre"), "III": ("high", "centre"),
              "IV": ("centre", "high")}
    out = {}
    for name, (wx, wy) in places.items():
        c = [0, 0, 0]
        c[axis_of[0]] = corner(0, wx)
        c[axis_of[1]] = corner(1, wy)
        c[axis_of[2]] = corner(2, "centre")
        out[name] = tuple(int(v) for v in c)
    return out


def _roi_mask(maps, corner, size):
    """Blocks whose centres lie in the ROI's voxel range [c − ½, c + size − ½)."""
    lo = [np.arange(0, s, maps.block) for s in maps.shape]
    mids = [a + (np.minimum(a + maps.block, s) - 1 - a) / 2.0
            for a, s in zip(lo, maps.shape, strict=True)]
    inside = [(m >= c - 0.5) & (m < c + size - 0.5) for m, c in zip(mids, corner, strict=True)]
    return inside[0][:, None, None] & inside[1][None, :, None] & inside[2][None, None, :]


def roi_values(maps, corners, size):
    """The maps pooled over the blocks inside each ROI (see :func:`pooled_values`).

    Args:
        maps: :class:`BlockMaps`.
        corners: dict name → corner (p, m, n), e.g. from :func:`pick_rois`.
        size: ROI side, voxels.

    Returns:
        dict name → :func:`pooled_values` of the blocks whose centres lie in the ROI
        (``blocks`` = 0 and NaN values if none does).

    Raises:
        ValueError: a corner that is not three indices or a bad size.
    """
    size = _check_block(size, "roi_size")
    out = {}
    for name, c in corners.items():
        c = tuple(c)
        if len(c) != 3:
            raise ValueError(f"corners: expected (p, m, n) for {name}, found {c}")
        out[name] = pooled_values(maps, _roi_mask(maps, c, size))
    return out


# ----------------------------------------------------------------------------- figures


_PANELS = (("void_fraction", "void fraction ϑ_v", "–", 1.0),
           ("fibre_fraction", "fibre fraction ϑ_f", "–", 1.0),
           ("a_zz", "orientation a_zz", "–", 1.0),
           ("tip_void_fraction", "tip-void fraction ϑ_vt", "–", 1.0),
           ("void_diameter_mean", "void diameter d_v (number mean)", "µm", 1e6),
           ("void_sphericity_mean", "void sphericity Φ (number mean)", "–", 1.0))


def section_maps(maps):
    """The maps pooled along z (the print direction) over the bead section.

    Args:
        maps: :class:`BlockMaps`.

    Returns:
        ``(x_nodes, y_nodes, values)``: node coordinates (m), and dict name → (X, Y) arrays
        (``a_xx`` … ``a_zz`` for the tensor) in the order of :func:`fenicsvoid.microct.io.to_xyz`.
    """
    add = {k: _xyz(v, maps.axes).sum(axis=2) for k, v in _additive(maps).items()}
    pooled = _pooled(add)
    if "orientation_tensor" in pooled:
        a = pooled.pop("orientation_tensor")
        for i, c in enumerate("xyz"):
            pooled[f"a_{c}{c}"] = a[..., i, i]
    return _nodes(maps, 0), _nodes(maps, 1), pooled


def maps_figure(maps, path=None, *, rois=None, roi_size=None, title="", axes=None):
    """Six maps over the bead section (x horizontal, y vertical), pooled along z.

    Panels: ϑ_v, ϑ_f, a_zz, ϑ_vt, void diameter (µm) and sphericity, in mm with equal aspect;
    ROIs drawn as squares labelled with their names. Drawn on a
    :class:`matplotlib.figure.Figure` made without pyplot (:mod:`fenicsvoid.figures`).

    Args:
        maps: :class:`BlockMaps`.
        path: image file to write (None: not saved).
        rois: dict name → corner (p, m, n), e.g. from :func:`pick_rois`.
        roi_size: ROI side, voxels (needed with ``rois``).
        title: figure title (a new figure only).
        axes: six Axes in the order of the panels (a 2 × 3 array in row-major order will do);
            default a new figure.

    Returns:
        The ``matplotlib.figure.Figure``.
    """
    from matplotlib.patches import Rectangle

    from fenicsvoid.figures import finish, new_axes, save

    if rois and roi_size is None:
        raise ValueError("roi_size: expected the ROI side in voxels with rois, found None")
    x, y, values = section_maps(maps)
    xm, ym = x * 1e3, y * 1e3
    axis_of, sign = parse_axes(maps.axes)
    fig, axs = new_axes(axes, (2, 3), (15, 9.2))
    for ax, (name, label, unit, scale) in zip(axs, _PANELS, strict=True):
        ax.set_aspect("equal")
        ax.set_xlim(xm[0], xm[-1])
        ax.set_ylim(ym[0], ym[-1])
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("y (mm)")
        ax.set_title(label)
        if name not in values:
            ax.text(0.5, 0.5, "not measured", ha="center", va="center", transform=ax.transAxes)
            continue
        img = np.ma.masked_invalid(np.asarray(values[name], float) * scale)
        mesh = ax.pcolormesh(xm, ym, img.T, shading="flat", cmap="viridis")
        fig.colorbar(mesh, ax=ax, label=f"{label.split(' (')[0]} ({unit})")
        for roi, corner in (rois or {}).items():
            lo = []
            for k in range(2):
                a = axis_of[k]
                c = corner[a] if sign[k] > 0 else maps.shape[a] - corner[a] - roi_size
                lo.append(c * maps.spacing * 1e3)
            side = roi_size * maps.spacing * 1e3
            ax.add_patch(Rectangle(lo, side, side, fill=False, edgecolor="red", linewidth=1.5))
            ax.text(lo[0] + side / 2, lo[1] + side / 2, roi, color="red", ha="center",
                    va="center", fontsize=11, fontweight="bold")
    finish(fig, axes is None,
           title=title or f"block maps ({maps.block}³ voxels, averaged along z)")
    return save(fig, path, 110)


# ----------------------------------------------------------------------------- noise


def _residual_noise(values, scale=1.0):
    """RMS of the neighbour residual of a full-block grid (see the module docstring).

    Args:
        values: (nb0, nb1, nb2) map on full blocks (int counts or floats, NaN = missing).
        scale: divides the residual (the block voxels for counts).

    Returns:
        The RMS, NaN when no block has an axis with two finite neighbours.
    """
    v = np.asarray(values)
    integer = np.issubdtype(v.dtype, np.integer)
    finite = np.ones(v.shape, bool) if integer else np.isfinite(v)
    w = v if integer else np.where(finite, v, 0.0)
    k = np.zeros(v.shape, np.int64)
    nsum = np.zeros(v.shape, v.dtype if integer else float)
    for a in range(3):
        n = v.shape[a]
        if n < 3:
            continue
        inner = [slice(None)] * 3
        inner[a] = slice(1, n - 1)
        prev, nxt = list(inner), list(inner)
        prev[a], nxt[a] = slice(0, n - 2), slice(2, n)
        inner, prev, nxt = tuple(inner), tuple(prev), tuple(nxt)
        ok = finite[inner] & finite[prev] & finite[nxt]
        k[inner] += ok
        nsum[inner] += np.where(ok, w[prev] + w[nxt], 0)
    use = (k > 0) & finite
    if not use.any():
        return math.nan
    kk = k[use]
    num = 2 * kk * w[use] - nsum[use]                  # exact for integer counts
    r = num.astype(float) / (2.0 * kk * scale)
    return float(np.sqrt(np.mean(r * r / (1.0 + 1.0 / (2.0 * kk)))))


def map_noise(maps, names=NOISE_MAPS):
    """Block-to-block noise of scalar maps: neighbour-residual RMS over the global value.

    The full blocks only; the residual of a block is its value minus the mean of its face
    neighbours along the axes where both are full blocks with finite values (module
    docstring), so an affine field has noise 0 and independent block scatter σ gives σ/global.

    Args:
        maps: :class:`BlockMaps`.
        names: maps to measure (of :data:`NOISE_MAPS`); those not measured are left out.

    Returns:
        dict name → noise (dimensionless), NaN where it cannot be measured or the global value
        is 0.
    """
    full = tuple(s // maps.block for s in maps.shape)
    sub = tuple(slice(0, n) for n in full)
    glob = pooled_values(maps)
    out = {}
    for name in names:
        if name in ("void_fraction", "fibre_fraction"):
            j = 2 if name == "void_fraction" else 1
            g = glob[name]
            rms = _residual_noise(maps.phase_voxels[sub + (j,)], scale=float(maps.block) ** 3)
        elif name.startswith("a_"):
            if not maps.has_segments:
                continue
            i = "xyz".index(name[2])
            g = glob["orientation_tensor"][i, i]
            rms = _residual_noise(maps.scalar(name)[sub])
        else:
            if not maps.has_voids:
                continue
            g = glob[name]
            rms = _residual_noise(maps.scalar(name)[sub])
        out[name] = rms / abs(g) if (math.isfinite(g) and g != 0) else math.nan
    return out


@dataclasses.dataclass
class RepresentativeSize:
    """Block maps and their noise over a ladder of block sizes.

    Attributes:
        sizes: block sides tried, voxels (ascending).
        maps: :class:`BlockMaps` per size.
        noise: dict name → (len(sizes),) noise of that map (see :func:`map_noise`).
        size: the representative block side, voxels, or None.
        tolerance: the noise bound used.
    """

    sizes: tuple
    maps: list
    noise: dict
    size: int = None
    tolerance: float = 0.1


def representative_size(labels, *, sizes, spacing, axes="zyx", voids=None, segments=None,
                        tolerance=0.1):
    """The smallest block size whose void and fibre fraction maps are quieter than a bound.

    Criterion: the noise of :func:`map_noise` (block-to-block scatter relative to the global
    value, insensitive to an affine gradient across the bead) of both ϑ_v and ϑ_f is below
    ``tolerance``. For a Poisson field the noise falls like block^(−3/2). The phases of
    every side are counted in one pass over the volume.

    Args:
        labels: integer labels (P, M, N), numpy or dask (as :func:`block_maps`).
        sizes: block sides to try, voxels.
        spacing: voxel size h, m.
        axes: array-axes mapping.
        voids: void table (see :func:`block_maps`), or None.
        segments: segment table (see :func:`block_maps`), or None.
        tolerance: the noise bound, relative (0.1 = 10 %).

    Returns:
        :class:`RepresentativeSize`.

    Raises:
        ValueError: empty sizes, a non-positive tolerance, or the errors of :func:`block_maps`.
    """
    sizes = tuple(sorted({_check_block(s, "sizes") for s in sizes}))
    if not sizes:
        raise ValueError("sizes: expected at least one block side, found none")
    if not (isinstance(tolerance, int | float) and math.isfinite(tolerance) and tolerance > 0):
        raise ValueError(f"tolerance: expected a positive relative noise, found {tolerance!r}")
    h = check_spacing(spacing)
    parse_axes(axes)
    shape = _check_labels(labels)
    voids = None if voids is None else _check_voids(voids)
    segments = None if segments is None else _check_segments(segments)
    all_maps, rows = [], []
    for s, counts in zip(sizes, _phase_counts(labels, shape, sizes), strict=True):  # one pass
        m = _block_maps(shape, s, h, axes, voids, segments, counts)
        all_maps.append(m)
        rows.append(map_noise(m))
    noise = {name: np.array([r.get(name, math.nan) for r in rows]) for name in NOISE_MAPS
             if any(name in r for r in rows)}
    ok = (noise["void_fraction"] < tolerance) & (noise["fibre_fraction"] < tolerance)
    size = sizes[int(np.argmax(ok))] if ok.any() else None
    return RepresentativeSize(sizes, all_maps, noise, size, float(tolerance))
