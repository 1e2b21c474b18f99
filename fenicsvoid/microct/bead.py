# SPDX-License-Identifier: MIT
"""Bead-scale synthetic micro-CT volumes with exact truth, generated chunk by chunk.

A box cut from inside a printed bead (all material, no air), with prescribed gradients of void
fraction and fibre orientation across the bead section, so that block maps of a measured volume
have a known answer (spec 03 §6 A15). The object tables (fibres, voids) are built in memory;
the volume is only ever rasterised one chunk at a time, so 1000³–2000³ voxels (1–8 GB of
labels plus grey values) are written to a zarr store out of core through dask
(:func:`write_bead`), and :func:`block_truth` gives the exact per-block answer.

Frame and coordinates (spec 03 §1–2). Arrays are (P, M, N); ``axes`` maps them to the physical
frame (default ``"zyx"``: P along the print direction z, M along y normal to the bed, N along x
across the bead width). Object tables are in the array-index frame, in voxels, with voxel
centres at integer coordinates; the box is [−½, n − ½] along each axis (voxel faces). The bead
section is the x–y plane, with normalised coordinates ξ = 2u_x/W − 1 and η = 2u_y/H − 1, u the
distance (voxels) from the face the physical axis starts at, W and H the box width and height
in voxels; ξ, η ∈ [−1, 1] inside. The dissertation's regions (spec 03 §1, l. 785) sit at
I (ξ ≈ 0, η → −1, base), II (ξ ≈ η ≈ 0, centre), III (ξ → 1, η ≈ 0, free edge),
IV (ξ ≈ 0, η → 1, top).

Choices the spec leaves open:

* **Prescribed fields** (A15: the centre has the highest ϑ_v and the lowest a_zz, the edge the
  opposite). With ρ = min(1, √(ξ² + η²)) (the ellipse inscribed in the section; 1 outside it)
  and the smoothstep s(ρ) = 3ρ² − 2ρ³ (C¹, flat at the centre and at ρ = 1):
  ϑ_v(ξ, η) = ϑ_v,centre + (ϑ_v,edge − ϑ_v,centre)·s and a_zz(ξ, η) = a_zz,centre +
  (a_zz,edge − a_zz,centre)·s; the rest is split equally, a_xx = a_yy = (1 − a_zz)/2, and the
  off-diagonal components are zero. Outside the box the fields keep their value at ρ = 1.
  The fields do not depend on z. Fibre fraction is uniform (Table 3.2: 6.7–7.5 %).
* **Fibres** (§7): straight flat-ended cylinders of diameter d_f (voxels); a voxel is fibre when
  its centre lies within d_f/2 of the axis and its projection on the axis within the length
  (the :mod:`fenicsvoid.microct.synthetic` rule). l = r·d_f, r fixed or from the Weibull law
  (shape 1.65, scale 22.72, A7) truncated to [``aspect_ratio_min``, ``aspect_ratio_max``] and
  drawn by inverse CDF.
* **Placement.** Fibre centres form a stationary Poisson process of intensity
  λ = ϑ_f/(π(d_f/2)²·E[l]) (E[l] of the truncated law, exact through the incomplete gamma
  function), drawn in the box grown by l_max/2 plus a margin; a fibre is kept when its axis
  meets the box grown by the margin (d_f/2 plus the reach of a tip void), so fibres enter
  through the faces as in a cut and the fibre fraction is the same near the faces. Without
  ``non_overlap`` the Poisson draw is the fibre set. With it (default) the Poisson draw, then
  further candidates of the same law, are taken in turn unless their axis comes closer than
  d_f + ``gap`` to a taken one (a rejected fibre is thus redrawn: position, direction and
  length together), until the nominal volume in the box, Σ π(d_f/2)²·(axis length inside the
  box), reaches that of the Poisson draw (whose mean is ϑ_f·V); ``placement_tries``
  consecutive rejections raise RuntimeError. Candidates are tested in vectorised batches
  (against the taken fibres and against each other, then taken in order), which gives the
  same set as one by one. At ϑ_f = 7 % most candidates are rejected (≈ 88 % at the default
  law): the taken fibres are shorter than the law, and denser and more aligned where the
  prescribed orientation is aligned (a 128×256×256 box, seed 0: ϑ_f 0.065 at the centre and
  0.082 at the edge, a_zz 0.68 at the centre for a prescribed 0.525). The tables, not the
  laws, are the truth; ``non_overlap = False`` keeps the laws exactly. The non-overlap test
  uses a uniform hash grid of cubic cells of side ``hash_cell`` (default E[l]/2 + clearance):
  the axis bounding boxes grown by half the clearance are registered in every cell they
  meet, and a pair is tested (exact segment distance) only when its boxes overlap, found from
  the cell of the low corner of their intersection; two axes closer than the clearance have
  overlapping grown boxes, so no pair is missed, the result does not depend on ``hash_cell``,
  and the cost is O(n). Boxes, rather than centres in cells of the largest fibre length,
  keep the work per fibre bounded by the typical length: the Weibull tail (r up to 80,
  l = 400 voxels) would put ~27·λ·l_max³ ≈ 6·10⁴ fibres in the neighbourhood of each cell
  at ϑ_f = 7 %.
* **Directions** follow the local a_ij at the fibre centre, through
  :func:`fenicsvoid.microct.synthetic.sample_directions` (angular central Gaussian) at
  ``orientation_nodes`` tensors with a_zz evenly spaced between the centre and edge values; a
  fibre at profile value s draws from node ⌊s(K − 1)⌋ or the next one with linear weights.
  a_ij is linear in s and each node law has its node tensor as second moment, so the mixture's
  second moment is the prescribed tensor exactly (up to the sampler's fit); only K laws are
  fitted (about 0.4 s each).
* **Voids** (§7, Table 3.2): spheroids of equivalent diameter d from a log-normal law (median
  ``tip_void_diameter`` or ``matrix_void_diameter`` voxels, log-SD ``void_size_sigma``,
  truncated at ±3 log-SD) and axial/equatorial ratio ``void_aspect_ratio``. The void volume
  is budgeted from the field, as nominal volumes π d³/6: ∫ϑ_v dV over the box grown by the
  largest void extent, a share ``tip_void_fraction`` for tip voids, the rest for matrix voids.
  Tip voids sit just beyond a fibre end, centre 0.3 axial semi-axes past the tip on the axis,
  symmetry axis along the fibre (as :mod:`~fenicsvoid.microct.synthetic` does); each tip
  whose void centre lies in the grown box receives one with probability min(1, κ·w), with
  w = ϑ_v(centre)·V_b/n_b for the cube of side 64 voxels (volume V_b inside the grown box) that
  holds n_b such tips, and κ set so that the expected count fills the budget: the expected
  tip-void volume of a cube follows ∫ϑ_v over it whatever the local tip density.
  If all tips do not suffice, the shortfall goes to the matrix voids (the void-fraction map
  is kept, the tip share drops; ``stats`` records it). Matrix voids are a Poisson process of
  intensity ∝ ϑ_v (thinning), with the axis isotropic, whose centres keep d_f/2 + the void's
  largest semi-axis + ``void_gap`` from every fibre axis (rejected centres are redrawn). Voids
  overwrite matrix only; a voxel in several voids belongs to the first in the table (tip voids
  first, so a tip void merged with a matrix void counts as tip). Realised void fractions fall
  below the budget by the parts of voids inside fibres and overlaps between voids; the
  truth is the rasterised labels.
* **Rasterisation** (:func:`chunk_labels`): labels are a function of the voxel's global
  index only, so they do not depend on the chunking: every test is evaluated from global
  coordinates with the same element-wise arithmetic (no matrix products, whose summation
  order can vary), a fibre cut by a chunk border is the same on both sides, and overlaps are
  resolved by table order, not by drawing order. Objects are looked up through a uniform grid
  of their exact bounding boxes with cells of side ``chunk`` (the generation chunk then
  meets one cell). A fibre is evaluated in pieces along its axis, each in its own bounding box.
* **Grey rendering** (§7): :func:`fenicsvoid.microct.synthetic.render_grey` on each chunk,
  levels (void, matrix, fibre) = ``grey_levels``, Gaussian noise σ_n = ``noise``, cast to
  ``dtype``. No partial-volume blur and no outliers: a blur would need halos between chunks.
  The noise of a chunk is drawn from ``SeedSequence((seed, 0x67726579, p0, m0, n0, p1, m1,
  n1))`` with the chunk's global start and stop indices, so the grey volume is reproducible
  for a given ``seed`` and ``chunk`` and changes with the chunking (the labels do not).
* **Store** (:func:`write_bead`): a zarr group with arrays ``labels`` (uint8, 0 matrix /
  1 fibre / 2 void, spec 03 §2) and ``grey``, chunks ``chunk``³, the parameters, the realised
  phase counts and the placement statistics in the group's attributes, and ``truth.npz`` in the
  group's folder (fibre and void tables, the prescribed fields on the section). It is written
  in a hidden sibling folder renamed into place when every chunk is written; after a failure
  (every running chunk finished first) the sibling is removed. An existing ``dst`` is refused.
  Without a client the chunks run on dask's threaded scheduler on a pool of its own (one
  thread per core).
* **Block truth** (:func:`block_truth`): cubes of side ``block`` from the origin; the last,
  partial block along an axis is included (maps cover the whole box; each block's voxel count
  is returned). Phase fractions and the tip-void share (void voxels of tip voids / void voxels)
  are counted on the rasterised labels, chunk by chunk; the orientation tensor is Eq. (3.5)
  over the fibre axes clipped exactly to each block (weight = clipped length; fibres outside
  every block weigh nothing), in the physical frame; the prescribed fields are evaluated at the
  block centre. Empty ratios are NaN.
"""

import contextlib
import dataclasses
import functools
import json
import math
import os
import shutil
import uuid
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
from scipy import special

from fenicsvoid.microct import io, synthetic

__all__ = ["BeadScaleParameters", "BeadTables", "BlockTruth", "bead_tables", "block_truth",
           "chunk_labels", "chunk_regions", "clipped_orientation", "place_fibres", "place_voids",
           "rasterise_chunk", "read_truth", "section_coordinates", "target_fields", "write_bead"]

_GREY_STREAM = 0x67726579
"""Entropy word that separates the grey-noise streams from the placement streams."""

_TIP_OFFSET = 0.3
"""Tip-void centre beyond the fibre end, in axial semi-axes (as in synthetic)."""

_SIZE_TRUNCATION = 3.0
"""Void sizes: log-normal truncated at this many log-SD."""

_TIP_BIN = 64
"""Side (voxels) of the cubes over which the tip density is counted for the tip-void law."""

_MATRIX_VOID_TRIES = 1000
"""Matrix-void candidates per placed void (plus a constant) before the placement gives up."""

_GRID_LIMIT = 1 << 20
"""Largest number of cells per axis of a hash grid."""


def _meta(unit):
    return {"unit": unit}


@dataclasses.dataclass(frozen=True)
class BeadScaleParameters:
    """Parameters of a bead-scale synthetic volume (spec 03 §7, A15); lengths in voxels.

    Attributes:
        shape: (P, M, N) voxels.
        voxel_size: voxel side h, m (1.4 µm, spec 03 A1).
        axes: array-axes mapping (see :mod:`fenicsvoid.microct.io`).
        fibre_diameter: d_f, voxels (5 = 7.0 µm, l. 1022).
        aspect_ratio: fixed r = l/d_f; 0 draws r from the truncated Weibull law.
        aspect_ratio_shape, aspect_ratio_scale: Weibull shape and scale of r (A7).
        aspect_ratio_min, aspect_ratio_max: truncation of the Weibull law (r ≥ 1).
        fibre_fraction: target ϑ_f (uniform).
        non_overlap: reject fibres whose axes come closer than d_f + ``gap``.
        gap: axis clearance beyond d_f, voxels.
        placement_tries: consecutive rejected candidates before the placement gives up.
        hash_cell: non-overlap hash-grid cell side, voxels; 0 = E[l]/2 + d_f + ``gap``.
        void_fraction_centre, void_fraction_edge: prescribed ϑ_v at ρ = 0 and ρ ≥ 1.
        a_zz_centre, a_zz_edge: prescribed a_zz at ρ = 0 and ρ ≥ 1 (a_xx = a_yy).
        orientation_nodes: number K ≥ 2 of sampled direction laws along the a_zz range.
        tip_void_fraction: share of the void volume budget placed at fibre tips.
        tip_void_diameter: median equivalent diameter of tip voids, voxels (21 µm = 15).
        matrix_void_diameter: median equivalent diameter of matrix voids, voxels
            (3.4 µm = 2.4, Table 3.3).
        void_size_sigma: log-SD of the void diameters.
        void_aspect_ratio: spheroid axial/equatorial semi-axis ratio (1 = ball).
        void_gap: least distance between a matrix void and a fibre surface, voxels.
        grey_levels: grey values of (void, matrix, fibre) in [0, 1], increasing.
        noise: Gaussian σ_n, grey units (of the [0, 1] levels).
        dtype: grey dtype, ``"uint8"``, ``"uint16"`` or ``"float32"``.
        chunk: generation chunk side, voxels (also the zarr chunk).
        seed: RNG seed.
    """

    shape: tuple = (64, 48, 96)
    voxel_size: float = dataclasses.field(default=1.4e-6, metadata=_meta("m"))
    axes: str = "zyx"
    fibre_diameter: float = dataclasses.field(default=5.0, metadata=_meta("voxel"))
    aspect_ratio: float = 0.0
    aspect_ratio_shape: float = 1.65
    aspect_ratio_scale: float = 22.72
    aspect_ratio_min: float = 2.0
    aspect_ratio_max: float = 80.0
    fibre_fraction: float = 0.07
    non_overlap: bool = True
    gap: float = dataclasses.field(default=1.0, metadata=_meta("voxel"))
    placement_tries: int = 1000
    hash_cell: float = dataclasses.field(default=0.0, metadata=_meta("voxel"))
    void_fraction_centre: float = 0.12
    void_fraction_edge: float = 0.04
    a_zz_centre: float = 0.5
    a_zz_edge: float = 0.8
    orientation_nodes: int = 3
    tip_void_fraction: float = 0.9
    tip_void_diameter: float = dataclasses.field(default=15.0, metadata=_meta("voxel"))
    matrix_void_diameter: float = dataclasses.field(default=2.4, metadata=_meta("voxel"))
    void_size_sigma: float = 0.2
    void_aspect_ratio: float = 1.0
    void_gap: float = dataclasses.field(default=1.0, metadata=_meta("voxel"))
    grey_levels: tuple = synthetic.FIBRE_LEVELS
    noise: float = 0.02
    dtype: str = "uint8"
    chunk: int = 32
    seed: int = 0

    def __post_init__(self):
        shape = tuple(self.shape)
        if len(shape) != 3 or any(int(s) != s or s < io.MIN_SIDE for s in shape):
            raise ValueError(f"shape: expected three integers ≥ {io.MIN_SIDE} (P, M, N), found "
                             f"{self.shape}")
        object.__setattr__(self, "shape", tuple(int(s) for s in shape))
        io.parse_axes(self.axes)
        positive = ("voxel_size", "fibre_diameter", "aspect_ratio_shape", "aspect_ratio_scale",
                    "tip_void_diameter", "matrix_void_diameter", "void_aspect_ratio")
        for name in positive:
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name}: expected a positive number, found {value}")
        for name in ("gap", "hash_cell", "void_gap", "noise", "void_size_sigma",
                     "aspect_ratio"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name}: expected a finite number ≥ 0, found {value}")
        if not (1 <= self.aspect_ratio_min < self.aspect_ratio_max < math.inf):
            raise ValueError(f"aspect_ratio_max: expected 1 ≤ aspect_ratio_min < "
                             f"aspect_ratio_max, found {self.aspect_ratio_min}, "
                             f"{self.aspect_ratio_max}")
        for name in ("fibre_fraction", "void_fraction_centre", "void_fraction_edge"):
            value = getattr(self, name)
            if not 0 <= value < 0.5:
                raise ValueError(f"{name}: expected a fraction in [0, 0.5), found {value}")
        for name in ("a_zz_centre", "a_zz_edge", "tip_void_fraction"):
            value = getattr(self, name)
            if not 0 <= value <= 1:
                raise ValueError(f"{name}: expected a number in [0, 1], found {value}")
        for name, least in (("placement_tries", 1), ("orientation_nodes", 2), ("chunk", 8),
                            ("seed", 0)):
            value = getattr(self, name)
            if isinstance(value, bool) or int(value) != value or value < least:
                raise ValueError(f"{name}: expected an integer ≥ {least}, found {value}")
            object.__setattr__(self, name, int(value))
        levels = tuple(float(v) for v in self.grey_levels)
        if len(levels) != 3 or not 0 <= levels[0] < levels[1] < levels[2] <= 1:
            raise ValueError(f"grey_levels: expected (void, matrix, fibre) increasing in "
                             f"[0, 1], found {self.grey_levels}")
        object.__setattr__(self, "grey_levels", levels)
        if self.dtype not in ("uint8", "uint16", "float32"):
            raise ValueError(f"dtype: expected uint8, uint16 or float32, found {self.dtype!r}")
        object.__setattr__(self, "non_overlap", bool(self.non_overlap))

    def as_dict(self):
        """The parameters as JSON-ready data."""
        return json.loads(json.dumps(dataclasses.asdict(self)))

    @classmethod
    def from_dict(cls, data):
        """Inverse of :meth:`as_dict`."""
        data = dict(data)
        for name in ("shape", "grey_levels"):
            if name in data:
                data[name] = tuple(data[name])
        return cls(**data)


# ----------------------------------------------------------------------------- fields


def section_coordinates(params, points):
    """Normalised section coordinates (ξ, η) of index-frame points.

    Args:
        params: :class:`BeadScaleParameters`.
        points: (..., 3) index coordinates (p, m, n), voxels.

    Returns:
        ``(xi, eta)``, each (...): ξ = 2u_x/W − 1, η = 2u_y/H − 1 (−1 and 1 at the faces).
    """
    pts = np.asarray(points, float)
    axis_of, sign = io.parse_axes(params.axes)
    out = []
    for k in (0, 1):
        a = axis_of[k]
        u = (2.0 * pts[..., a] + 1.0) / params.shape[a] - 1.0
        out.append(u if sign[k] > 0 else -u)
    return out[0], out[1]


def _profile(xi, eta):
    rho = np.minimum(1.0, np.hypot(xi, eta))
    return rho * rho * (3.0 - 2.0 * rho)


def _void_field(params, s):
    return params.void_fraction_centre + (params.void_fraction_edge
                                          - params.void_fraction_centre) * s


def _a_zz_field(params, s):
    return params.a_zz_centre + (params.a_zz_edge - params.a_zz_centre) * s


def _physical_tensor(a_zz):
    a_zz = np.asarray(a_zz, float)
    out = np.zeros(a_zz.shape + (3, 3))
    out[..., 0, 0] = out[..., 1, 1] = 0.5 * (1.0 - a_zz)
    out[..., 2, 2] = a_zz
    return out


def target_fields(params, points):
    """Prescribed void fraction and orientation tensor at index-frame points (A15).

    Args:
        params: :class:`BeadScaleParameters`.
        points: (..., 3) index coordinates (p, m, n), voxels.

    Returns:
        ``(void_fraction, orientation)``: (...) and (..., 3, 3) in the physical frame
        (x, y, z), diagonal with a_xx = a_yy = (1 − a_zz)/2.
    """
    s = _profile(*section_coordinates(params, points))
    return _void_field(params, s), _physical_tensor(_a_zz_field(params, s))


def _section_field(params, margin=0):
    """Prescribed ϑ_v and a_zz on the section's voxel columns, grown by ``margin`` voxels.

    Returns:
        ``(void_fraction, a_zz)``, each (H + 2·margin, W + 2·margin), indexed by the array
        indices (from −margin) of the y and x axes.
    """
    axis_of, _ = io.parse_axes(params.axes)
    coords = []
    for k in (0, 1):
        n = params.shape[axis_of[k]]
        coords.append(np.arange(-margin, n + margin, dtype=float))
    points = np.zeros((coords[1].size, coords[0].size, 3))
    points[..., axis_of[0]] = coords[0][None, :]
    points[..., axis_of[1]] = coords[1][:, None]
    s = _profile(*section_coordinates(params, points))
    return _void_field(params, s), _a_zz_field(params, s)


def _field_sum(params, margin):
    """Σ ϑ_v over the voxels of the box grown by ``margin`` voxels on every side."""
    void, _ = _section_field(params, margin)
    axis_of, _ = io.parse_axes(params.axes)
    return float(void.sum()) * (params.shape[axis_of[2]] + 2 * margin)


# ----------------------------------------------------------------------------- laws


def _weibull_cdf(params, r):
    return -math.expm1(-(r / params.aspect_ratio_scale) ** params.aspect_ratio_shape)


def _mean_aspect_ratio(params):
    """E[r] of the fixed or truncated Weibull law (exact)."""
    if params.aspect_ratio > 0:
        return params.aspect_ratio
    k, lam = params.aspect_ratio_shape, params.aspect_ratio_scale
    s = 1.0 + 1.0 / k
    x_lo = (params.aspect_ratio_min / lam) ** k
    x_hi = (params.aspect_ratio_max / lam) ** k
    num = lam * special.gamma(s) * (special.gammainc(s, x_hi) - special.gammainc(s, x_lo))
    return float(num / (_weibull_cdf(params, params.aspect_ratio_max)
                        - _weibull_cdf(params, params.aspect_ratio_min)))


def _draw_aspect_ratios(params, n, rng):
    if params.aspect_ratio > 0:
        return np.full(n, float(params.aspect_ratio))
    u = rng.uniform(_weibull_cdf(params, params.aspect_ratio_min),
                    _weibull_cdf(params, params.aspect_ratio_max), n)
    r = params.aspect_ratio_scale * (-np.log1p(-u)) ** (1.0 / params.aspect_ratio_shape)
    return np.clip(r, params.aspect_ratio_min, params.aspect_ratio_max)


def _max_length(params):
    r = params.aspect_ratio if params.aspect_ratio > 0 else params.aspect_ratio_max
    return r * params.fibre_diameter


def _draw_void_diameters(median, sigma, n, rng):
    z = rng.standard_normal(n)
    bad = np.abs(z) > _SIZE_TRUNCATION
    while bad.any():
        z[bad] = rng.standard_normal(int(bad.sum()))
        bad = np.abs(z) > _SIZE_TRUNCATION
    return median * np.exp(sigma * z)


def _mean_void_volume(median, sigma):
    """E[π d³/6] of the truncated log-normal diameter law (exact)."""
    t, c = 3.0 * sigma, _SIZE_TRUNCATION
    ratio = (special.ndtr(c - t) - special.ndtr(-c - t)) / (special.ndtr(c) - special.ndtr(-c))
    return math.pi / 6.0 * median ** 3 * math.exp(0.5 * t * t) * ratio


def _semi_axes(params, d):
    """Axial and equatorial semi-axes of spheroids of equivalent diameter ``d``."""
    b = 0.5 * np.asarray(d, float) / params.void_aspect_ratio ** (1.0 / 3.0)
    return b * params.void_aspect_ratio, b


def _largest_semi_axis(params, median):
    if median <= 0:
        return 0.0
    a, b = _semi_axes(params, median * math.exp(params.void_size_sigma * _SIZE_TRUNCATION))
    return float(max(a, b))


def _tip_margin(params):
    """Voxels by which tip-void centres may lie outside the box and still reach it."""
    if params.tip_void_fraction == 0 or max(params.void_fraction_centre,
                                            params.void_fraction_edge) == 0:
        return 0
    return math.ceil(_largest_semi_axis(params, params.tip_void_diameter))


def _fibre_margin(params):
    """Fibres whose axis meets the box grown by this many voxels are kept."""
    a_max = _largest_semi_axis(params, params.tip_void_diameter) if _tip_margin(params) else 0
    return max(0.5 * params.fibre_diameter, _tip_margin(params) + _TIP_OFFSET * a_max) + 1.0


@functools.lru_cache(maxsize=8)
def _node_tensors(a_zz_centre, a_zz_edge, nodes, axes):
    R = io.rotation(axes)
    a = np.linspace(a_zz_centre, a_zz_edge, nodes)
    return tuple(R.T @ t @ R for t in _physical_tensor(a))


def _draw_directions(params, centres, rng):
    """Unit directions (n, 3), index frame, from the prescribed tensor at each centre."""
    n = len(centres)
    out = np.zeros((n, 3))
    if n == 0:
        return out
    K = params.orientation_nodes
    t = _profile(*section_coordinates(params, centres)) * (K - 1)
    lower = np.minimum(np.floor(t).astype(int), K - 2)
    node = lower + (rng.random(n) < t - lower)
    tensors = _node_tensors(params.a_zz_centre, params.a_zz_edge, K, params.axes)
    for k in range(K):
        idx = np.flatnonzero(node == k)
        if idx.size:
            out[idx] = synthetic.sample_directions(tensors[k], idx.size, rng)
    return out


# ----------------------------------------------------------------------------- geometry


def _clip_parameters(c, p, half, lo, hi):
    """Parameter range [t0, t1] of segments c + t·p, |t| ≤ half, inside the box [lo, hi].

    Args:
        c: (n, 3) centres.
        p: (n, 3) unit directions.
        half: (n,) half-lengths.
        lo: (3,) box corner.
        hi: (3,) opposite corner.

    Returns:
        ``(t0, t1)``, (n,) each; t1 < t0 where a segment misses the box.
    """
    t0 = -np.asarray(half, float).copy()
    t1 = np.asarray(half, float).copy()
    for k in range(3):
        pk, ck = p[:, k], c[:, k]
        flat = np.abs(pk) < 1e-12
        safe = np.where(flat, 1.0, pk)
        a, b = (lo[k] - ck) / safe, (hi[k] - ck) / safe
        t0 = np.where(flat, t0, np.maximum(t0, np.minimum(a, b)))
        t1 = np.where(flat, t1, np.minimum(t1, np.maximum(a, b)))
        t1 = np.where(flat & ((ck < lo[k]) | (ck > hi[k])), -np.inf, t1)
    return t0, t1


def _fibre_extent(p, half, radius):
    """Half-extents (n, 3) of the bounding boxes of flat-ended cylinders."""
    return np.abs(p) * half[:, None] + radius[:, None] * np.sqrt(np.clip(1.0 - p * p, 0, 1))


def _void_extent(axis, a, b):
    """Half-extents (n, 3) of the bounding boxes of spheroids."""
    return np.sqrt((a * a)[:, None] * axis * axis + (b * b)[:, None] * (1.0 - axis * axis))


def _point_segment_distance(x, q0, q1):
    d = q1 - q0
    dd = np.einsum("ij,ij->i", d, d)
    t = np.einsum("ij,ij->i", x - q0, d) / np.where(dd > 0, dd, 1.0)
    t = np.clip(t, 0.0, 1.0)
    return np.linalg.norm(x - q0 - t[:, None] * d, axis=1)


class _Grid:
    """Axis-aligned boxes registered in a uniform grid of cubic cells (compressed rows).

    Cell k along an axis covers [origin + k·cell, origin + (k + 1)·cell); coordinates outside
    the grid are clamped to its first or last cell, which keeps every overlap. A pair of
    overlapping boxes is reported once, from the cell of the low corner of their intersection
    (which both boxes meet), so no sort is needed to remove duplicates.
    """

    def __init__(self, lo, hi, *, cell, origin, dims):
        self.cell = float(cell)
        self.origin = np.asarray(origin, float)
        self.dims = np.asarray(dims, np.int64)
        self.lo = np.asarray(lo, float).reshape(-1, 3)
        self.hi = np.asarray(hi, float).reshape(-1, 3)
        owner, keys = self._cells(self.lo, self.hi)
        order = np.argsort(keys, kind="stable")
        self.ids = owner[order]
        self.keys, starts = np.unique(keys[order], return_index=True)
        self.starts = np.append(starts, len(order)).astype(np.int64)

    def _index(self, x):
        return np.clip(np.floor((x - self.origin) / self.cell), 0,
                       self.dims - 1).astype(np.int64)

    def _key(self, cell):
        return (cell[..., 0] * self.dims[1] + cell[..., 1]) * self.dims[2] + cell[..., 2]

    def _cells(self, lo, hi):
        a = self._index(lo)
        b = np.maximum(a, self._index(hi))
        size = b - a + 1
        count = size.prod(axis=1)
        owner = np.repeat(np.arange(len(lo), dtype=np.int64), count)
        k = np.arange(owner.size, dtype=np.int64) - np.repeat(np.cumsum(count) - count, count)
        s = size[owner]
        cell = a[owner] + np.stack([k // (s[:, 2] * s[:, 1]), (k // s[:, 2]) % s[:, 1],
                                    k % s[:, 2]], axis=1)
        return owner, self._key(cell)

    def overlaps(self, lo, hi):
        """Pairs (query, object) of overlapping closed boxes, each pair once.

        Args:
            lo: (m, 3) query box corners.
            hi: (m, 3) opposite corners.

        Returns:
            ``(query, object)`` int64 arrays.
        """
        lo = np.asarray(lo, float).reshape(-1, 3)
        hi = np.asarray(hi, float).reshape(-1, 3)
        if len(self.lo) == 0 or len(lo) == 0:
            return np.zeros(0, np.int64), np.zeros(0, np.int64)
        query, keys = self._cells(lo, hi)
        pos = np.minimum(np.searchsorted(self.keys, keys), len(self.keys) - 1)
        hit = self.keys[pos] == keys
        query, pos, keys = query[hit], pos[hit], keys[hit]
        count = self.starts[pos + 1] - self.starts[pos]
        q = np.repeat(query, count)
        first = np.repeat(self.starts[pos] - (np.cumsum(count) - count), count)
        obj = self.ids[first + np.arange(q.size, dtype=np.int64)]
        key = np.repeat(keys, count)
        low = np.maximum(lo[q], self.lo[obj])
        meet = np.all(low <= np.minimum(hi[q], self.hi[obj]), axis=1)
        meet &= self._key(self._index(low)) == key
        return q[meet], obj[meet]

    def query(self, lo, hi):
        """Sorted indices of the boxes that meet one box [lo, hi]."""
        return np.sort(self.overlaps(np.asarray(lo)[None], np.asarray(hi)[None])[1])


# ----------------------------------------------------------------------------- tables


@dataclasses.dataclass(frozen=True, eq=False)
class BeadTables:
    """The objects of a bead-scale volume, index frame, voxels.

    Attributes:
        shape: (P, M, N) of the volume.
        fibres: dict of arrays: ``centre`` (n, 3), ``direction`` (n, 3) unit, ``length`` (n,),
            ``diameter`` (n,).
        voids: dict of arrays: ``centre`` (m, 3), ``axis`` (m, 3) unit symmetry axis,
            ``semi_axes`` (m, 2) axial and equatorial, ``diameter`` (m,) equivalent (nominal),
            ``kind`` (m,) 0 tip / 1 matrix, ``fibre`` (m,) fibre row of a tip void (−1 else).
        index_cell: cell side of the chunk look-up grid, voxels (the generation chunk).
        stats: placement statistics (counts; nominal volumes in voxels).
    """

    shape: tuple
    fibres: dict
    voids: dict
    index_cell: int = 32
    stats: dict = dataclasses.field(default_factory=dict)

    def __getstate__(self):
        state = dict(self.__dict__)
        for cached in ("fibre_boxes", "void_boxes", "_fibre_grid", "_void_grid"):
            state.pop(cached, None)          # rebuilt where needed (a worker, say)
        return state

    def _box_grid(self, lo, hi):
        dims = [max(1, math.ceil(s / self.index_cell)) for s in self.shape]
        return _Grid(lo, hi, cell=self.index_cell, origin=(-0.5, -0.5, -0.5), dims=dims)

    @functools.cached_property
    def fibre_boxes(self):
        """Exact bounding boxes ``(lo, hi)`` of the fibres, (n, 3) each."""
        f = self.fibres
        ext = _fibre_extent(f["direction"], 0.5 * f["length"], 0.5 * f["diameter"])
        return f["centre"] - ext, f["centre"] + ext

    @functools.cached_property
    def void_boxes(self):
        """Exact bounding boxes ``(lo, hi)`` of the voids, (m, 3) each."""
        v = self.voids
        ext = _void_extent(v["axis"], v["semi_axes"][:, 0], v["semi_axes"][:, 1])
        return v["centre"] - ext, v["centre"] + ext

    @functools.cached_property
    def _fibre_grid(self):
        return self._box_grid(*self.fibre_boxes)

    @functools.cached_property
    def _void_grid(self):
        return self._box_grid(*self.void_boxes)

    def objects_in(self, lo, hi):
        """Rows of the fibres and voids whose bounding boxes meet the box [lo, hi].

        Args:
            lo: (3,) index coordinates of the lowest voxel centre of a region.
            hi: (3,) of the highest.

        Returns:
            ``(fibre_rows, void_rows)``, sorted int64 arrays.
        """
        return self._fibre_grid.query(lo, hi), self._void_grid.query(lo, hi)


def _fibre_candidates(params, rng, n, draw_lo, draw_hi, keep_lo, keep_hi):
    """Draw ``n`` candidate fibres in the draw box; keep those whose axis meets the keep box."""
    c = rng.uniform(draw_lo, draw_hi, (n, 3))
    L = _draw_aspect_ratios(params, n, rng) * params.fibre_diameter
    p = _draw_directions(params, c, rng)
    t0, t1 = _clip_parameters(c, p, 0.5 * L, keep_lo, keep_hi)
    keep = t1 >= t0
    c, p, L = c[keep], p[keep], L[keep]
    box_hi = np.asarray(params.shape, float) - 0.5
    b0, b1 = _clip_parameters(c, p, 0.5 * L, np.full(3, -0.5), box_hi)
    return c, p, L, np.maximum(b1 - b0, 0.0)


def _segment_pair_distances(p0, p1, q0, q1):
    """Shortest distances between segments [p0_i, p1_i] and [q0_i, q1_i] (n, 3) each."""
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a = np.einsum("ij,ij->i", d1, d1)
    e = np.einsum("ij,ij->i", d2, d2)
    b = np.einsum("ij,ij->i", d1, d2)
    c = np.einsum("ij,ij->i", d1, r)
    f = np.einsum("ij,ij->i", d2, r)
    denom = a * e - b * b
    ok = denom > 1e-12 * a * e
    s = np.where(ok, np.clip((b * f - c * e) / np.where(ok, denom, 1.0), 0.0, 1.0), 0.0)
    t = (b * s + f) / e
    t_clip = np.clip(t, 0.0, 1.0)
    s = np.where(t != t_clip, np.clip((b * t_clip - c) / a, 0.0, 1.0), s)
    gap = (p0 + s[:, None] * d1) - (q0 + t_clip[:, None] * d2)
    return np.sqrt(np.einsum("ij,ij->i", gap, gap))


def _conflicts(lo, hi, q0, q1, grid, other_q0, other_q1, clearance, *, later=False):
    """Pairs (i, j) of candidate i and object j of ``grid`` whose axes are too close.

    With ``later`` the candidates are the grid's own objects, and only pairs i > j are tested.

    Returns:
        ``(i, j, checks)``: the pairs and the number of segment distances evaluated.
    """
    i, j = grid.overlaps(lo, hi)
    if later:
        i, j = i[i > j], j[i > j]
    close = _segment_pair_distances(q0[i], q1[i], other_q0[j], other_q1[j]) < clearance
    return i[close], j[close], int(i.size)


def place_fibres(params, rng):
    """Place the fibres of a bead-scale volume (Poisson process, optional non-overlap).

    Non-overlap is random sequential addition in batches: the candidates of a batch are tested
    against the accepted fibres and against each other in one vectorised pass, then accepted
    in stream order unless they conflict with an accepted fibre or an earlier accepted
    candidate, which gives the same set as testing them one by one.

    Args:
        params: :class:`BeadScaleParameters`.
        rng: numpy Generator.

    Returns:
        ``(fibres, stats)``: the fibre table (see :class:`BeadTables`) and a dict with
        ``candidates`` (tested), ``rejected``, ``pair_checks`` (segment distances evaluated),
        ``nominal_target`` and ``nominal_placed`` (Σ π(d_f/2)²·axis length inside the box,
        voxels).

    Raises:
        RuntimeError: ``placement_tries`` consecutive candidates overlap accepted fibres.
    """
    d = params.fibre_diameter
    area = math.pi * 0.25 * d * d
    shape = np.asarray(params.shape, float)
    margin = _fibre_margin(params)
    keep_lo, keep_hi = np.full(3, -0.5 - margin), shape - 0.5 + margin
    reach = 0.5 * _max_length(params)
    draw_lo, draw_hi = keep_lo - reach, keep_hi + reach
    lam = params.fibre_fraction / (area * _mean_aspect_ratio(params) * d)
    n0 = int(rng.poisson(lam * float(np.prod(draw_hi - draw_lo))))
    c, p, L, inside = _fibre_candidates(params, rng, n0, draw_lo, draw_hi, keep_lo, keep_hi)
    target = area * float(inside.sum())
    stats = {"candidates": len(L), "rejected": 0, "pair_checks": 0,
             "nominal_target": target, "nominal_placed": target}
    if not params.non_overlap or len(L) == 0:
        return _fibre_table(params, c, p, L), stats
    n_kept = len(L)

    clearance = d + params.gap
    cell = params.hash_cell or (0.5 * _mean_aspect_ratio(params) * d + clearance)
    origin = keep_lo - 0.5 * clearance
    dims = np.minimum(np.ceil((keep_hi - keep_lo + clearance) / cell) + 1,
                      _GRID_LIMIT).astype(np.int64)
    accepted = {"c": np.zeros((0, 3)), "p": np.zeros((0, 3)), "L": np.zeros(0),
                "q0": np.zeros((0, 3)), "q1": np.zeros((0, 3)), "lo": np.zeros((0, 3)),
                "hi": np.zeros((0, 3))}
    placed, streak, candidates, rejected, checks = 0.0, 0, 0, 0, 0
    while True:
        q0 = c - p * (0.5 * L)[:, None]
        q1 = c + p * (0.5 * L)[:, None]
        lo = np.minimum(q0, q1) - 0.5 * clearance
        hi = np.maximum(q0, q1) + 0.5 * clearance
        grid = _Grid(accepted["lo"], accepted["hi"], cell=cell, origin=origin, dims=dims)
        i, _, n = _conflicts(lo, hi, q0, q1, grid, accepted["q0"], accepted["q1"], clearance)
        checks += n
        free = np.ones(len(L), bool)
        free[i] = False
        survivors = np.flatnonzero(free)
        own = _Grid(lo[survivors], hi[survivors], cell=cell, origin=origin, dims=dims)
        a, b, n = _conflicts(lo[survivors], hi[survivors], q0[survivors], q1[survivors], own,
                             q0[survivors], q1[survivors], clearance, later=True)
        checks += n
        order = np.argsort(a, kind="stable")
        a, b = a[order], b[order]
        starts = np.searchsorted(a, np.arange(survivors.size + 1))
        rank = np.full(len(L), -1)
        rank[survivors] = np.arange(survivors.size)
        taken = np.zeros(survivors.size, bool)
        chosen = []
        stop = len(L)
        for k in range(len(L)):
            s = rank[k]
            if s < 0 or taken[b[starts[s]:starts[s + 1]]].any():
                streak += 1
                rejected += 1
                if streak >= params.placement_tries:
                    raise RuntimeError(
                        f"fibre_fraction: cannot place more non-overlapping fibres after "
                        f"{len(accepted['L']) + len(chosen)} ({params.placement_tries} "
                        f"candidates in a row overlap; ϑ_f ≈ {placed / np.prod(shape):.4f} of "
                        f"{params.fibre_fraction}); lower fibre_fraction or gap, or set "
                        f"non_overlap = false")
                continue
            streak = 0
            taken[s] = True
            chosen.append(k)
            placed += area * inside[k]
            if placed >= target:
                stop = k + 1
                break
        candidates += stop
        chosen = np.asarray(chosen, np.int64)
        new = {"c": c, "p": p, "L": L, "q0": q0, "q1": q1, "lo": lo, "hi": hi}
        accepted = {key: np.concatenate([accepted[key], new[key][chosen]]) for key in accepted}
        if placed >= target:
            break
        # Next batch: about what the remaining volume needs at this batch's yield per tested
        # candidate, at most as many as accepted so far (conflicts within a batch stay few).
        gain = area * float(inside[chosen].sum()) / max(stop, 1)
        need = 1.25 * (target - placed) / max(gain, 1e-3 * area) + 64
        kept = min(max(need, 256.0), max(4096.0, float(len(accepted["L"]))))
        c, p, L, inside = _fibre_candidates(params, rng, math.ceil(kept * n0 / n_kept),
                                            draw_lo, draw_hi, keep_lo, keep_hi)
    stats.update(candidates=candidates, rejected=rejected, pair_checks=checks,
                 nominal_placed=placed)
    return _fibre_table(params, accepted["c"], accepted["p"], accepted["L"]), stats


def _fibre_table(params, c, p, L):
    return {"centre": np.asarray(c, float).reshape(-1, 3),
            "direction": np.asarray(p, float).reshape(-1, 3),
            "length": np.asarray(L, float).reshape(-1),
            "diameter": np.full(len(L), float(params.fibre_diameter))}


def _tip_scale(phi, n_target):
    """κ with Σ min(1, κ·φ) = n_target (inf when every tip with φ > 0 is needed)."""
    phi = np.sort(phi[phi > 0])[::-1]
    if n_target <= 0 or phi.size == 0:
        return 0.0
    if phi.size <= n_target:
        return math.inf
    tail = np.cumsum(phi[::-1])[::-1]            # tail[k] = Σ_{i ≥ k} φ_i
    k = np.arange(phi.size)
    kappa = (n_target - k) / tail
    ok = (kappa * phi <= 1.0) & ((k == 0) | (kappa * np.r_[np.inf, phi[:-1]] >= 1.0))
    return float(kappa[np.argmax(ok)])


def place_voids(params, fibres, rng):
    """Place tip and matrix voids by the prescribed void-fraction field.

    Args:
        params: :class:`BeadScaleParameters`.
        fibres: fibre table (see :class:`BeadTables`).
        rng: numpy Generator.

    Returns:
        ``(voids, stats)``: the void table (tip voids first) and a dict with the nominal
        budgets (voxels) ``tip_budget``, ``matrix_budget``, ``tip_shortfall`` (moved to the
        matrix voids) and the counts ``tip_voids``, ``matrix_voids``, ``matrix_candidates``.

    Raises:
        RuntimeError: the fibres leave no room for the matrix voids.
    """
    shape = np.asarray(params.shape, float)
    R = 0.5 * params.fibre_diameter
    tau = params.tip_void_fraction
    stats = {"tip_budget": 0.0, "matrix_budget": 0.0, "tip_shortfall": 0.0, "tip_voids": 0,
             "matrix_voids": 0, "matrix_candidates": 0}
    parts = []
    m_t = _tip_margin(params)
    shortfall = 0.0
    if m_t:
        budget = tau * _field_sum(params, m_t)
        stats["tip_budget"] = budget
        c, p, L = fibres["centre"], fibres["direction"], fibres["length"]
        ends = np.repeat([1.0, -1.0], len(L))
        which = np.tile(np.arange(len(L)), 2)
        d = _draw_void_diameters(params.tip_void_diameter, params.void_size_sigma, ends.size,
                                 rng)
        a, b = _semi_axes(params, d)
        pw = p[which]
        centre = c[which] + (ends * (0.5 * L[which] + _TIP_OFFSET * a))[:, None] * pw
        eligible = np.all((centre >= -0.5 - m_t) & (centre <= shape - 0.5 + m_t), axis=1)
        phi, _ = target_fields(params, centre)
        phi = np.where(eligible, phi, 0.0)
        # weight = field × bin volume / eligible tips in the bin: the expected void count of a
        # bin follows ∫ϑ_v over it, whatever the local tip density
        lo = -0.5 - m_t
        cube = np.floor((centre - lo) / _TIP_BIN).astype(np.int64)
        nbin = np.ceil((shape + 2 * m_t) / _TIP_BIN).astype(np.int64)
        key = np.where(eligible, (cube[:, 0] * nbin[1] + cube[:, 1]) * nbin[2] + cube[:, 2], -1)
        _, inverse, count = np.unique(key, return_inverse=True, return_counts=True)
        side = np.minimum(_TIP_BIN, shape + 2 * m_t - cube * _TIP_BIN)   # bins cut by the box
        weight = phi * np.prod(side, axis=1) / count[inverse]
        v_mean = _mean_void_volume(params.tip_void_diameter, params.void_size_sigma)
        n_target = budget / v_mean
        kappa = _tip_scale(weight, n_target)
        q = (np.minimum(1.0, weight * kappa) if math.isfinite(kappa)
             else (weight > 0).astype(float))
        chosen = rng.random(ends.size) < q
        shortfall = max(0.0, n_target - float(q.sum())) * v_mean
        stats["tip_shortfall"] = shortfall
        parts.append({"centre": centre[chosen], "axis": pw[chosen],
                      "semi_axes": np.stack([a[chosen], b[chosen]], axis=1),
                      "diameter": d[chosen], "kind": np.zeros(int(chosen.sum()), np.int8),
                      "fibre": which[chosen].astype(np.int64)})

    phi_max = max(params.void_fraction_centre, params.void_fraction_edge)
    m_m = math.ceil(_largest_semi_axis(params, params.matrix_void_diameter))
    if phi_max > 0 and (tau < 1 or shortfall > 0):
        budget = (1.0 - tau) * _field_sum(params, m_m) + shortfall
        stats["matrix_budget"] = budget
        n_target = int(rng.poisson(budget / _mean_void_volume(params.matrix_void_diameter,
                                                              params.void_size_sigma)))
        grid, q0, q1 = _fibre_clearance_grid(params, fibres, m_m)
        lo, hi = np.full(3, -0.5 - m_m), shape - 0.5 + m_m
        got, drawn = [], 0
        n_got = 0
        while n_got < n_target:
            if drawn > _MATRIX_VOID_TRIES * (n_target + 100):
                raise RuntimeError(f"void_fraction_centre: cannot place the matrix voids "
                                   f"({n_got} of {n_target} after {drawn} candidates); lower "
                                   f"fibre_fraction, void_gap or matrix_void_diameter")
            m = int(min(1 << 16, max(1024, 2 * (n_target - n_got))))
            drawn += m
            centre = rng.uniform(lo, hi, (m, 3))
            phi, _ = target_fields(params, centre)
            keep = rng.random(m) * phi_max < phi
            d = _draw_void_diameters(params.matrix_void_diameter, params.void_size_sigma, m,
                                     rng)
            axis = rng.standard_normal((m, 3))
            axis /= np.linalg.norm(axis, axis=1, keepdims=True)
            a, b = _semi_axes(params, d)
            clear = R + np.maximum(a, b) + params.void_gap
            idx = np.flatnonzero(keep)
            qi, fi = grid.overlaps(centre[idx] - clear[idx, None],
                                   centre[idx] + clear[idx, None])
            if qi.size:
                dist = _point_segment_distance(centre[idx[qi]], q0[fi], q1[fi])
                bad = np.zeros(idx.size, bool)
                bad[qi[dist < clear[idx[qi]]]] = True
                idx = idx[~bad]
            idx = idx[:n_target - n_got]
            n_got += idx.size
            got.append({"centre": centre[idx], "axis": axis[idx],
                        "semi_axes": np.stack([a[idx], b[idx]], axis=1), "diameter": d[idx],
                        "kind": np.ones(idx.size, np.int8),
                        "fibre": np.full(idx.size, -1, np.int64)})
        stats["matrix_candidates"] = drawn
        parts.extend(got)

    voids = {"centre": np.zeros((0, 3)), "axis": np.zeros((0, 3)),
             "semi_axes": np.zeros((0, 2)), "diameter": np.zeros(0),
             "kind": np.zeros(0, np.int8), "fibre": np.zeros(0, np.int64)}
    if parts:
        voids = {k: np.concatenate([part[k] for part in parts]) for k in voids}
    ext = _void_extent(voids["axis"], voids["semi_axes"][:, 0], voids["semi_axes"][:, 1])
    meets = np.all((voids["centre"] + ext >= 0) & (voids["centre"] - ext <= shape - 1), axis=1)
    voids = {k: v[meets] for k, v in voids.items()}
    stats["tip_voids"] = int((voids["kind"] == 0).sum())
    stats["matrix_voids"] = int((voids["kind"] == 1).sum())
    return voids, stats


def _fibre_clearance_grid(params, fibres, margin):
    """Grid of the fibre axes' bounding boxes (cells of 4·d_f) and the axis end points."""
    c, p, L = fibres["centre"], fibres["direction"], fibres["length"]
    q0 = c - p * (0.5 * L)[:, None]
    q1 = c + p * (0.5 * L)[:, None]
    cell = 4.0 * params.fibre_diameter
    grow = 0.5 * params.fibre_diameter + margin + params.void_gap + 1.0
    origin = np.full(3, -0.5 - grow)
    dims = np.minimum(np.ceil((np.asarray(params.shape) + 2 * grow) / cell) + 1,
                      _GRID_LIMIT).astype(np.int64)
    grid = _Grid(np.minimum(q0, q1), np.maximum(q0, q1), cell=cell, origin=origin, dims=dims)
    return grid, q0, q1


def bead_tables(params):
    """Fibre and void tables of a bead-scale volume (deterministic for ``params.seed``).

    Args:
        params: :class:`BeadScaleParameters`.

    Returns:
        :class:`BeadTables`.

    Raises:
        RuntimeError: the fibres or voids cannot be placed.
    """
    fibre_seq, void_seq = np.random.SeedSequence(params.seed).spawn(2)
    fibres, f_stats = place_fibres(params, np.random.default_rng(fibre_seq))
    voids, v_stats = place_voids(params, fibres, np.random.default_rng(void_seq))
    stats = {"fibres": len(fibres["length"])} | f_stats | v_stats
    return BeadTables(params.shape, fibres, voids, index_cell=params.chunk, stats=stats)


# ----------------------------------------------------------------------------- rasterisation


def chunk_regions(shape, chunk):
    """The chunks of a volume in C order.

    Args:
        shape: (P, M, N).
        chunk: chunk side, voxels.

    Returns:
        list of ``(slice, slice, slice)``; the last chunk along an axis may be shorter.
    """
    ranges = [[slice(s, min(s + chunk, n)) for s in range(0, n, chunk)] for n in shape]
    return [(a, b, c) for a in ranges[0] for b in ranges[1] for c in ranges[2]]


def _check_region(region, shape):
    """Normalise three unit-step slices inside ``shape`` (None = the whole axis)."""
    out = []
    good = isinstance(region, list | tuple) and len(region) == 3
    for s, n in zip(region if good else (), shape, strict=False):
        if not isinstance(s, slice) or s.step not in (None, 1):
            good = False
            break
        start = 0 if s.start is None else s.start
        stop = n if s.stop is None else s.stop
        if not (isinstance(start, int | np.integer) and isinstance(stop, int | np.integer)
                and 0 <= start < stop <= n):
            good = False
            break
        out.append(slice(int(start), int(stop)))
    if not good:
        raise ValueError(f"region: expected three non-empty unit-step slices inside {shape}, "
                         f"found {region!r}")
    return tuple(out)


def _raster_fibre(out, lo, hi, c, p, L, diameter):
    """OR one fibre into the boolean region ``out`` whose voxel centres span [lo, hi]."""
    R = 0.5 * diameter
    half = 0.5 * L
    pad = R + 1.0
    t0, t1 = _clip_parameters(c[None], p[None], np.array([half]), lo - pad, hi + pad)
    t0, t1 = float(t0[0]), float(t1[0])
    if t1 < t0:
        return
    # Pieces about one diameter across in the two axes the fibre leans towards (a fibre along
    # an index axis is one piece): sin is that of the angle to the nearest index axis.
    sin = math.sqrt(max(0.0, 1.0 - float(np.max(p * p))))
    piece = t1 - t0 if sin * (t1 - t0) <= diameter else diameter / sin
    n_pieces = max(1, math.ceil((t1 - t0) / piece))
    cross = R * np.sqrt(np.clip(1.0 - p * p, 0.0, 1.0))
    edges = np.linspace(t0, t1, n_pieces + 1)
    for k in range(n_pieces):
        ea, eb = c + edges[k] * p, c + edges[k + 1] * p
        blo = np.maximum(np.floor(np.minimum(ea, eb) - cross).astype(np.int64), lo)
        bhi = np.minimum(np.ceil(np.maximum(ea, eb) + cross).astype(np.int64), hi)
        if np.any(bhi < blo):
            continue
        dp = (np.arange(blo[0], bhi[0] + 1, dtype=float) - c[0])[:, None, None]
        dm = (np.arange(blo[1], bhi[1] + 1, dtype=float) - c[1])[None, :, None]
        dn = (np.arange(blo[2], bhi[2] + 1, dtype=float) - c[2])[None, None, :]
        t = dp * p[0] + dm * p[1] + dn * p[2]
        radial2 = dp * dp + dm * dm + dn * dn - t * t
        inside = (t >= -half) & (t <= half) & (radial2 <= R * R)
        view = out[blo[0] - lo[0]:bhi[0] - lo[0] + 1, blo[1] - lo[1]:bhi[1] - lo[1] + 1,
                   blo[2] - lo[2]:bhi[2] - lo[2] + 1]
        view |= inside


def _raster_void(out, lo, hi, row, c, axis, a, b, ext):
    """Write void id ``row + 1`` into the voxels of ``out`` inside the spheroid and still 0."""
    blo = np.maximum(np.floor(c - ext).astype(np.int64), lo)
    bhi = np.minimum(np.ceil(c + ext).astype(np.int64), hi)
    if np.any(bhi < blo):
        return
    dp = (np.arange(blo[0], bhi[0] + 1, dtype=float) - c[0])[:, None, None]
    dm = (np.arange(blo[1], bhi[1] + 1, dtype=float) - c[1])[None, :, None]
    dn = (np.arange(blo[2], bhi[2] + 1, dtype=float) - c[2])[None, None, :]
    t = dp * axis[0] + dm * axis[1] + dn * axis[2]
    radial2 = dp * dp + dm * dm + dn * dn - t * t
    inside = (t / a) ** 2 + radial2 / b ** 2 <= 1.0
    view = out[blo[0] - lo[0]:bhi[0] - lo[0] + 1, blo[1] - lo[1]:bhi[1] - lo[1] + 1,
               blo[2] - lo[2]:bhi[2] - lo[2] + 1]
    view[inside & (view == 0)] = row + 1


def chunk_labels(tables, region):
    """Labels and void ids of one region, rasterised from global coordinates.

    Args:
        tables: :class:`BeadTables`.
        region: three slices (P, M, N) inside ``tables.shape``.

    Returns:
        ``(labels, void_id)``: uint8 (0 matrix, 1 fibre, 2 void) and int32 (0 none, k + 1 for
        row k of ``tables.voids``; the first row among overlapping voids), each of the
        region's shape.

    Raises:
        ValueError: the region is not inside the volume.
    """
    region = _check_region(region, tables.shape)
    lo = np.array([s.start for s in region], np.int64)
    hi = np.array([s.stop - 1 for s in region], np.int64)
    size = tuple(int(v) for v in hi - lo + 1)
    fibre_rows, void_rows = tables.objects_in(lo, hi)
    fibre = np.zeros(size, bool)
    f = tables.fibres
    for j in fibre_rows:
        _raster_fibre(fibre, lo, hi, f["centre"][j], f["direction"][j], float(f["length"][j]),
                      float(f["diameter"][j]))
    void_id = np.zeros(size, np.int32)
    v = tables.voids
    if void_rows.size:
        vlo, vhi = tables.void_boxes
        ext = 0.5 * (vhi - vlo)
        for j in void_rows:
            _raster_void(void_id, lo, hi, int(j), v["centre"][j], v["axis"][j],
                         float(v["semi_axes"][j, 0]), float(v["semi_axes"][j, 1]), ext[j])
    void_id[fibre] = 0
    labels = np.where(fibre, np.uint8(1), np.where(void_id > 0, np.uint8(2), np.uint8(0)))
    return labels.astype(np.uint8, copy=False), void_id


def _chunk_seed(params, region):
    starts = [s.start for s in region]
    stops = [s.stop for s in region]
    return np.random.SeedSequence([params.seed, _GREY_STREAM, *starts, *stops])


def rasterise_chunk(params, tables, region):
    """Labels and grey values of one chunk (spec 03 §7 rendering, no blur).

    Args:
        params: :class:`BeadScaleParameters` (grey levels, noise, dtype, seed).
        tables: :class:`BeadTables`.
        region: three slices (P, M, N) inside the volume.

    Returns:
        ``(labels, grey)``: uint8 (0 matrix, 1 fibre, 2 void) and ``params.dtype``, each of the
        region's shape; the noise is seeded by the region's start and stop indices.
    """
    region = _check_region(region, tables.shape)
    labels, _ = chunk_labels(tables, region)
    rng = np.random.default_rng(_chunk_seed(params, region))
    grey = synthetic.render_grey(labels, levels=params.grey_levels, noise=params.noise,
                                 dtype=params.dtype, rng=rng)
    return labels, grey


# ----------------------------------------------------------------------------- dask


def _compute(collections, *, client, progress):
    """Compute dask collections; every chunk has finished or failed when this returns or raises."""
    if client is None:
        bar = contextlib.nullcontext()
        if progress:
            from dask.diagnostics import ProgressBar

            bar = ProgressBar()
        import dask

        with ThreadPoolExecutor(os.cpu_count() or 1) as pool, bar:
            return dask.compute(*collections, scheduler="threads", pool=pool)
    import distributed

    persisted = client.persist(list(collections))
    futures = distributed.futures_of(persisted)
    try:
        if progress:
            distributed.progress(futures)
        distributed.wait(futures)
        return tuple(client.gather(client.compute(persisted)))
    except BaseException:
        # on failure, stop what still runs; on success the futures are released with the
        # collections (cancelling them would cancel the same keys of a later, identical graph)
        client.cancel(futures)
        raise


def _tables_ref(tables, client):
    """The tables as one key of the graph (sent once to each worker that needs them).

    Not ``client.scatter``: a scattered future passed into ``map_blocks`` fails to serialise on
    distributed 2024 ("Error transitioning ... from waiting to processing").
    """
    import dask

    del client
    return dask.delayed(tables, name=f"bead-tables-{uuid.uuid4().hex}", traverse=False)


def _write_block(block, *, params, tables, store, block_info=None):
    (p0, p1), (m0, m1), (n0, n1) = block_info[0]["array-location"]
    region = (slice(p0, p1), slice(m0, m1), slice(n0, n1))
    labels, grey = rasterise_chunk(params, tables, region)
    import zarr

    zarr.open_array(os.path.join(store, "labels"), mode="r+")[region] = labels
    zarr.open_array(os.path.join(store, "grey"), mode="r+")[region] = grey
    return np.bincount(labels.ravel(), minlength=3).astype(np.int64).reshape(1, 1, 3)


def _truth_arrays(params, tables):
    void, a_zz = _section_field(params)
    out = {f"fibre_{k}": v for k, v in tables.fibres.items()}
    out |= {f"void_{k}": v for k, v in tables.voids.items()}
    out["target_void_fraction"] = void.astype(np.float32)
    out["target_a_zz"] = a_zz.astype(np.float32)
    return out


def _json_stats(stats):
    return {k: (int(v) if isinstance(v, int | np.integer) else float(v))
            for k, v in stats.items()}


def write_bead(params, dst, *, client=None, progress=False, tables=None):
    """Write a bead-scale volume and its truth to a zarr group, chunk by chunk, through dask.

    The group holds ``labels`` (uint8) and ``grey`` (``params.dtype``), chunks
    ``params.chunk``³, attributes ``bead_scale_parameters``, ``phase_voxels`` (matrix, fibre,
    void), ``placement`` and ``axes``, and ``truth.npz`` in its folder: ``fibre_*`` and
    ``void_*`` tables (index frame, voxels), ``target_void_fraction`` and ``target_a_zz`` on
    the section's voxel columns, (H, W) indexed by the array indices of the y and x axes.

    Args:
        params: :class:`BeadScaleParameters`.
        dst: folder to create (must not exist).
        client: ``distributed.Client``; None runs dask's threaded scheduler.
        progress: show a progress bar.
        tables: :class:`BeadTables` of ``params`` (generated when None).

    Returns:
        The :class:`BeadTables` written.

    Raises:
        ValueError: ``dst`` exists or its folder does not, or ``tables`` has another shape.
    """
    import dask.array as da
    import zarr

    dst = Path(dst)
    if dst.exists() or dst.is_symlink():
        raise ValueError(f"dst: expected a path that does not exist, found {dst}")
    if not dst.parent.is_dir():
        raise ValueError(f"dst: expected a path in an existing folder, found {dst}")
    tables = bead_tables(params) if tables is None else tables
    if tuple(tables.shape) != params.shape:
        raise ValueError(f"tables: expected tables of shape {params.shape}, found "
                         f"{tuple(tables.shape)}")
    tmp = dst.parent / f".{dst.name}.{uuid.uuid4().hex[:12]}.partial"
    chunks = (params.chunk,) * 3
    try:
        group = zarr.open_group(str(tmp), mode="w-")
        for name, dtype in (("labels", "uint8"), ("grey", params.dtype)):
            zarr.open_array(str(tmp / name), mode="w-", shape=params.shape, chunks=chunks,
                            dtype=dtype, fill_value=0)
        np.savez(tmp / "truth.npz", **_truth_arrays(params, tables))
        src = da.empty(params.shape, chunks=chunks, dtype=np.uint8)
        nb = src.numblocks
        counts = da.map_blocks(_write_block, src, params=params,
                               tables=_tables_ref(tables, client), store=str(tmp),
                               dtype=np.int64, chunks=((1,) * nb[0], (1,) * nb[1], (3,) * nb[2]),
                               meta=np.zeros((0, 0, 0), np.int64))
        (counts,) = _compute([counts], client=client, progress=progress)
        phase = counts.reshape(nb + (3,)).sum(axis=(0, 1, 2))
        group.attrs.update({"bead_scale_parameters": params.as_dict(),
                            "phase_voxels": [int(v) for v in phase],
                            "placement": _json_stats(tables.stats), "axes": params.axes,
                            "labels": "0 matrix, 1 fibre, 2 void"})
        if dst.exists() or dst.is_symlink():
            raise ValueError(f"dst: expected a path that does not exist, found {dst}")
        os.rename(tmp, dst)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return tables


def read_truth(dst):
    """Parameters and tables of a store written by :func:`write_bead`.

    Args:
        dst: the store's folder.

    Returns:
        ``(params, tables)``.
    """
    import zarr

    group = zarr.open_group(str(dst), mode="r")
    params = BeadScaleParameters.from_dict(group.attrs["bead_scale_parameters"])
    stats = dict(group.attrs["placement"])
    with np.load(Path(dst) / "truth.npz") as data:
        fibres = {k[6:]: data[k] for k in data.files if k.startswith("fibre_")}
        voids = {k[5:]: data[k] for k in data.files if k.startswith("void_")}
    return params, BeadTables(params.shape, fibres, voids, index_cell=params.chunk, stats=stats)


# ----------------------------------------------------------------------------- block truth


@dataclasses.dataclass
class BlockTruth:
    """Exact per-block values of a bead-scale volume; arrays on the block grid (bp, bm, bn).

    Attributes:
        block: block side, voxels.
        corner: (bp, bm, bn, 3) index of each block's first voxel.
        voxels: voxel count of each block (the last blocks along an axis may be partial).
        fibre_voxels, void_voxels, tip_void_voxels: label counts (tip: void voxels of tip
            voids).
        fibre_fraction, void_fraction: ϑ_f, ϑ_v (Eq. 3.1).
        tip_void_fraction: tip void voxels / void voxels (NaN without voids).
        fibre_length: Σ clipped axis length inside each block, voxels.
        orientation_tensor: (…, 3, 3) Eq. (3.5), physical frame (NaN without fibre length).
        target_void_fraction: prescribed ϑ_v at the block centre.
        target_orientation_tensor: (…, 3, 3) prescribed a_ij at the block centre, physical.
    """

    block: int
    corner: np.ndarray
    voxels: np.ndarray
    fibre_voxels: np.ndarray
    void_voxels: np.ndarray
    tip_void_voxels: np.ndarray
    fibre_fraction: np.ndarray
    void_fraction: np.ndarray
    tip_void_fraction: np.ndarray
    fibre_length: np.ndarray
    orientation_tensor: np.ndarray
    target_void_fraction: np.ndarray
    target_orientation_tensor: np.ndarray


def _block_counts(tables, region, block):
    labels, void_id = chunk_labels(tables, region)
    index = [np.arange(s.start, s.stop) // block for s in region]
    first = tuple(int(i[0]) for i in index)
    local = [i - i[0] for i in index]
    size = tuple(int(i[-1]) + 1 for i in local)
    flat = ((local[0][:, None, None] * size[1] + local[1][None, :, None]) * size[2]
            + local[2][None, None, :])
    tip_of = np.concatenate([[False], tables.voids["kind"] == 0])
    void = labels == 2
    masks = (labels == 1, void, void & tip_of[void_id])
    n = math.prod(size)
    counts = np.stack([np.bincount(flat[m], minlength=n) for m in masks]).reshape(3, *size)
    return first, counts


def clipped_orientation(tables, block):
    """Length-weighted index-frame Σ l p⊗p of the fibre axes clipped to each block (Eq. 3.5).

    Args:
        tables: :class:`BeadTables`.
        block: block side, voxels (partial last blocks included).

    Returns:
        ``(moment, length)``: (bp, bm, bn, 3, 3) Σ l_k p_k⊗p_k (index frame) and
        (bp, bm, bn) Σ l_k, voxels.
    """
    shape = np.asarray(tables.shape)
    nb = -(-shape // block)
    f = tables.fibres
    c, p, L = f["centre"], f["direction"], f["length"]
    t0, t1 = _clip_parameters(c, p, 0.5 * L, np.full(3, -0.5), shape - 0.5)
    keep = np.flatnonzero(t1 > t0)
    c, p, t0, t1 = c[keep], p[keep], t0[keep], t1[keep]
    owner, ts = [np.arange(keep.size), np.arange(keep.size)], [t0, t1]
    u0 = (c + t0[:, None] * p + 0.5) / block
    u1 = (c + t1[:, None] * p + 0.5) / block
    for k in range(3):
        lo = np.maximum(np.floor(np.minimum(u0[:, k], u1[:, k])) + 1, 1).astype(np.int64)
        hi = np.minimum(np.ceil(np.maximum(u0[:, k], u1[:, k])) - 1, nb[k] - 1).astype(np.int64)
        count = np.maximum(hi - lo + 1, 0)
        who = np.repeat(np.arange(keep.size), count)
        j = lo[who] + np.arange(who.size) - np.repeat(np.cumsum(count) - count, count)
        ts.append((j * block - 0.5 - c[who, k]) / p[who, k])
        owner.append(who)
    owner, ts = np.concatenate(owner), np.concatenate(ts)
    order = np.lexsort((ts, owner))
    owner, ts = owner[order], ts[order]
    same = owner[1:] == owner[:-1]
    who = owner[1:][same]
    seg = (ts[1:] - ts[:-1])[same]
    mid = 0.5 * (ts[1:] + ts[:-1])[same]
    point = c[who] + mid[:, None] * p[who]
    idx = np.clip(np.floor((point + 0.5) / block).astype(np.int64), 0, nb - 1)
    flat = (idx[:, 0] * nb[1] + idx[:, 1]) * nb[2] + idx[:, 2]
    n = int(np.prod(nb))
    length = np.bincount(flat, weights=seg, minlength=n)
    moment = np.zeros((n, 3, 3))
    for i in range(3):
        for j in range(i, 3):
            moment[:, i, j] = moment[:, j, i] = np.bincount(
                flat, weights=seg * p[who, i] * p[who, j], minlength=n)
    return moment.reshape(tuple(nb) + (3, 3)), length.reshape(tuple(nb))


def block_truth(params, tables, block, *, client=None, progress=False):
    """Exact block maps of a bead-scale volume (fractions, tip share, a_ij, targets).

    Args:
        params: :class:`BeadScaleParameters` (axes, fields, generation chunk).
        tables: :class:`BeadTables`.
        block: block side, voxels; the last, partial blocks are included.
        client: ``distributed.Client``; None runs dask's threaded scheduler.
        progress: show a progress bar.

    Returns:
        :class:`BlockTruth`.

    Raises:
        ValueError: ``block`` is not a positive integer.
    """
    import dask

    if isinstance(block, bool) or int(block) != block or block < 1:
        raise ValueError(f"block: expected a positive integer (voxels), found {block}")
    block = int(block)
    shape = np.asarray(params.shape)
    nb = tuple(int(v) for v in -(-shape // block))
    ref = _tables_ref(tables, client)
    count = dask.delayed(_block_counts, pure=True)
    parts = [count(ref, region, block) for region in chunk_regions(params.shape, params.chunk)]
    counts = np.zeros((3,) + nb, np.int64)
    for first, local in _compute(parts, client=client, progress=progress):
        counts[(slice(None),) + tuple(slice(f, f + s) for f, s in zip(first, local.shape[1:],
                                                                       strict=True))] += local
    corner = np.stack(np.meshgrid(*[np.arange(n) * block for n in nb], indexing="ij"), axis=-1)
    stop = np.minimum(corner + block, shape)
    voxels = np.prod(stop - corner, axis=-1)
    moment, length = clipped_orientation(tables, block)
    with np.errstate(invalid="ignore", divide="ignore"):
        a_index = moment / length[..., None, None]
        tip_share = counts[2] / counts[1]
    target_void, target_a = target_fields(params, 0.5 * (corner + stop - 1))
    return BlockTruth(block=block, corner=corner, voxels=voxels, fibre_voxels=counts[0],
                      void_voxels=counts[1], tip_void_voxels=counts[2],
                      fibre_fraction=counts[0] / voxels, void_fraction=counts[1] / voxels,
                      tip_void_fraction=tip_share, fibre_length=length,
                      orientation_tensor=io.index_to_physical(a_index, params.axes, order=2),
                      target_void_fraction=target_void, target_orientation_tensor=target_a)
