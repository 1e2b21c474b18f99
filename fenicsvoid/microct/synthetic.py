# SPDX-License-Identifier: MIT
"""Synthetic bead volumes with exact ground truth (spec 03 §7) and analytic phantoms.

Fibres are straight flat-ended cylinders: a voxel is fibre when its centre lies within d_f/2 of
the fibre axis and its projection on the axis within the fibre's length. Lengths are
l = r·d_f with r fixed or drawn from a Weibull law (shape 1.65, scale 22.72 by default: the
corrected Eq. (4.59), spec 03 §6 A7); directions follow a target second-order orientation
tensor. Voids are spheroids of three kinds, each overwriting matrix voxels only: (i) centred
just beyond a fibre tip, (ii) on a fibre flank away from both tips, (iii) in the matrix at
least ``gap`` voxels from every fibre.

Choices the spec leaves open:

* **Direction law.** The angular central Gaussian ``p = B^½g/|B^½g|`` (g standard normal) in the
  target tensor's principal frame, with B diagonal and fitted by a fixed-point iteration on a
  fixed-seed sample so that E[p_i²] equals the target eigenvalues. It reproduces isotropic
  (B = I), planar and aligned (zero eigenvalues) laws exactly; for other targets it matches
  the second moment only. The ground-truth tensor is the realised, length-weighted one of the
  placed fibres (clipped to the volume), not the target.
* **Placement.** Fibre centres are uniform in the volume (fibres may leave it and are clipped);
  a fibre whose axis comes closer than d_f + ``gap`` to an earlier one is redrawn — position,
  direction and length together (non-overlap by rejection; near jamming this favours short
  fibres, so the realised length distribution is the ground truth, not the drawn law) — and
  every ground-truth fibre is its own component with exactly known voxels. Fibres are added
  until the fibre fraction reaches its target; a target that cannot be reached in 2000 draws
  per fibre raises RuntimeError.
* **Voids.** Volume shares ``void_shares = (tip, flank, matrix)`` of the void fraction; each
  kind's equivalent diameters are lognormal with median ``*_void_diameter`` and log-SD
  ``void_size_sigma``; a tip void's centre is ``0.3`` of its radius beyond the tip on the axis
  and its symmetry axis along the fibre; the flank void's centre is at 0.8 of its radius outside
  the fibre surface. The contact classes of the ground truth are recomputed from the labels
  with the S8 rule (rasterisation and neighbouring voids may create or destroy contacts).
* **Grey rendering.** Levels (void, matrix, fibre) = (0.2, 0.5, 0.8), then Gaussian blur of
  σ_b voxels (partial volume), Gaussian noise σ_n, salt-and-pepper outliers (values 0 or 1),
  and a cast: uint8/uint16 scale [0, 1] to the full integer range (clipped), float32 is kept.
"""

import dataclasses
import functools
import math

import numpy as np
from scipy import ndimage

from fenicsvoid.microct import features
from fenicsvoid.microct.io import index_to_physical, rotation
from fenicsvoid.microct.parameters import BeadParameters, check_orientation_tensor

__all__ = ["FIBRE_LEVELS", "SyntheticBead", "ball", "box", "clip_segment", "cylinder_voxels",
           "fibre_volume", "place_fibres", "render_grey", "sample_directions", "segment_distances",
           "spheroid_voxels", "synthetic_bead", "truth_fibres"]

_PLACEMENT_TRIES = 2000
"""Random draws (position, direction, length) per fibre before the placement gives up."""

FIBRE_LEVELS = (0.2, 0.5, 0.8)
"""Grey levels of void, matrix and fibre (spec 03 §7)."""


# ----------------------------------------------------------------------------- phantoms


def ball(radius, *, pad=1):
    """Digital ball: voxels whose centre is within ``radius`` of the array centre (V2).

    Args:
        radius: voxels.
        pad: background voxels around it.

    Returns:
        boolean (n, n, n), n = 2⌊radius⌋ + 1 + 2·pad.
    """
    r = int(math.floor(radius))
    x = np.arange(-r - pad, r + pad + 1)
    return (x[:, None, None] ** 2 + x[None, :, None] ** 2 + x[None, None, :] ** 2) <= radius ** 2


def box(a, b, c, *, pad=1):
    """Axis-aligned a×b×c block of voxels with ``pad`` background around it (V1)."""
    out = np.zeros((a + 2 * pad, b + 2 * pad, c + 2 * pad), bool)
    out[pad:pad + a, pad:pad + b, pad:pad + c] = True
    return out


def cylinder_voxels(shape, centre, direction, length, diameter):
    """Flat indices of a flat-ended cylinder (index frame, voxels).

    Args:
        shape: volume shape (P, M, N).
        centre: axis mid-point (3,), index coordinates.
        direction: axis (3,), normalised here.
        length: voxels.
        diameter: voxels.

    Returns:
        int64 flat indices of the voxels whose centres are inside.
    """
    p = np.asarray(direction, float)
    p = p / np.linalg.norm(p)
    c = np.asarray(centre, float)
    R, half = diameter / 2.0, length / 2.0
    # The axis is cut into pieces about one diameter long; each piece is tested only in its own
    # bounding box (an oblique fibre's whole box is mostly empty). The pieces partition t, so
    # the index sets are disjoint and their union is the cylinder.
    n_pieces = max(1, math.ceil(length / max(diameter, 1.0)))
    edges = np.linspace(-half, half, n_pieces + 1)
    cross = R * np.sqrt(np.clip(1.0 - p ** 2, 0.0, 1.0)) + 1.0
    out = []
    for k in range(n_pieces):
        t_lo, t_hi = edges[k], edges[k + 1]
        mid = c + 0.5 * (t_lo + t_hi) * p
        ext = np.abs(p) * 0.5 * (t_hi - t_lo) + cross
        lo = np.maximum(np.floor(mid - ext).astype(int), 0)
        hi = np.minimum(np.ceil(mid + ext).astype(int) + 1, shape)
        if np.any(hi <= lo):
            continue
        grid = np.meshgrid(*[np.arange(a, b) for a, b in zip(lo, hi, strict=True)],
                           indexing="ij")
        d = np.stack(grid, axis=-1) - c
        t = d @ p
        radial = np.sum(d * d, axis=-1) - t * t
        last = k == n_pieces - 1
        inside = ((t >= t_lo) & ((t <= t_hi) if last else (t < t_hi)) & (radial <= R * R))
        out.append(np.ravel_multi_index(tuple(g[inside] for g in grid), shape))
    if not out:
        return np.zeros(0, np.int64)
    return np.concatenate(out).astype(np.int64, copy=False)


def spheroid_voxels(shape, centre, axis, semi_axial, semi_equatorial):
    """Flat indices of a spheroid (index frame, voxels)."""
    p = np.asarray(axis, float)
    p = p / np.linalg.norm(p)
    c = np.asarray(centre, float)
    ext = max(semi_axial, semi_equatorial) + 1.0
    lo = np.maximum(np.floor(c - ext).astype(int), 0)
    hi = np.minimum(np.ceil(c + ext).astype(int) + 1, shape)
    if np.any(hi <= lo):
        return np.zeros(0, np.int64)
    grid = np.meshgrid(*[np.arange(a, b) for a, b in zip(lo, hi, strict=True)], indexing="ij")
    d = np.stack(grid, axis=-1) - c
    t = d @ p
    radial2 = np.sum(d * d, axis=-1) - t * t
    inside = (t / semi_axial) ** 2 + radial2 / semi_equatorial ** 2 <= 1.0
    return np.ravel_multi_index(tuple(g[inside] for g in grid), shape)


def clip_segment(centre, direction, length, shape):
    """Clip a fibre axis to the volume box [−½, size − ½]³ (voxel faces).

    Returns:
        ``(t0, t1)`` parameters along the unit direction from the centre (t0 ≥ t1 if outside).
    """
    t0, t1 = -length / 2.0, length / 2.0
    for k in range(3):
        lo, hi = -0.5, shape[k] - 0.5
        if abs(direction[k]) < 1e-12:
            if not lo <= centre[k] <= hi:
                return 0.0, -1.0
            continue
        a, b = (lo - centre[k]) / direction[k], (hi - centre[k]) / direction[k]
        t0, t1 = max(t0, min(a, b)), min(t1, max(a, b))
    return t0, t1


def segment_distances(p0, p1, q0, q1):
    """Shortest distances between segment [p0, p1] and segments [q0_i, q1_i] (vectorised).

    Args:
        p0: (3,) first end of the segment.
        p1: (3,) second end.
        q0: (n, 3) first ends of the other segments.
        q1: (n, 3) second ends.

    Returns:
        (n,) distances.
    """
    d1 = p1 - p0
    d2 = q1 - q0
    r = p0 - q0
    a = d1 @ d1
    e = np.einsum("ij,ij->i", d2, d2)
    f = np.einsum("ij,ij->i", d2, r)
    c = r @ d1
    b = d2 @ d1
    denom = a * e - b * b
    s = np.where(denom > 1e-12, np.clip((b * f - c * e) / np.where(denom > 1e-12, denom, 1.0),
                                        0.0, 1.0), 0.0)
    t = np.where(e > 1e-12, (b * s + f) / np.where(e > 1e-12, e, 1.0), 0.0)
    t_clip = np.clip(t, 0.0, 1.0)
    s = np.where(t != t_clip, np.clip((b * t_clip - c) / a, 0.0, 1.0), s)
    closest = (p0 + s[:, None] * d1) - (q0 + t_clip[:, None] * d2)
    return np.linalg.norm(closest, axis=1)


# ----------------------------------------------------------------------------- directions


@functools.lru_cache(maxsize=32)
def _acg_scales(key):
    a = np.array(key).reshape(3, 3)
    lam, vec = np.linalg.eigh(0.5 * (a + a.T))
    lam = np.clip(lam, 0.0, None)
    s = np.where(lam > 1e-12, 1.0, 0.0)
    g = np.random.default_rng(12345).standard_normal((200_000, 3))
    for _ in range(200):
        q2 = g ** 2 * s
        q2 /= np.sum(q2, axis=1, keepdims=True)
        m = q2.mean(axis=0)
        new = np.where(lam > 1e-12, s * lam / np.maximum(m, 1e-300), 0.0)
        new /= new.max()
        if np.allclose(new, s, rtol=1e-6):
            break
        s = new
    return np.sqrt(s), vec


def _direction_sampler(tensor):
    """A function ``rng -> (3,)`` drawing one direction as :func:`sample_directions` does."""
    a = np.array(check_orientation_tensor(tensor, name="tensor"))
    scale, vec = _acg_scales(tuple(np.round(a, 14).ravel()))

    def draw(rng):
        x = rng.standard_normal((1, 3)) * scale
        x /= np.linalg.norm(x, axis=1, keepdims=True)
        return (x @ vec.T)[0]

    return draw


def sample_directions(tensor, n, rng):
    """Unit directions whose second moment follows ``tensor`` (angular central Gaussian).

    Args:
        tensor: target a (3, 3), symmetric, unit trace, eigenvalues ≥ 0 (same frame as output).
        n: number of directions.
        rng: numpy Generator.

    Returns:
        (n, 3) unit vectors.

    Raises:
        ValueError: not a valid orientation tensor.
    """
    a = np.array(check_orientation_tensor(tensor, name="tensor"))
    scale, vec = _acg_scales(tuple(np.round(a, 14).ravel()))
    x = rng.standard_normal((n, 3)) * scale
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    return x @ vec.T


# ----------------------------------------------------------------------------- the bead


@dataclasses.dataclass
class SyntheticBead:
    """A generated volume and its ground truth.

    Attributes:
        labels: uint8 (P, M, N) ground-truth phases.
        grey: rendered grey values (P, M, N).
        truth: :class:`~fenicsvoid.microct.features.FibreSet` of the placed fibres (exact
            voxels, clipped axes as ends, one segment each).
        fibre_table: dict of arrays: ``centre`` (n, 3), ``direction`` (n, 3) (index frame),
            ``length`` (n,) voxels (drawn), ``clipped_length`` (n,) voxels.
        void_table: dict of arrays: ``kind`` (0 tip, 1 flank, 2 matrix), ``centre`` (n, 3),
            ``diameter`` (n,) voxels.
        parameters: the :class:`BeadParameters`.
    """

    labels: np.ndarray
    grey: np.ndarray
    truth: features.FibreSet
    fibre_table: dict
    void_table: dict
    parameters: BeadParameters

    @property
    def orientation_tensor(self):
        """Realised length-weighted a_ij of the fibres inside the volume, physical frame."""
        from fenicsvoid.microct.metrics import orientation_tensors

        a2, _ = orientation_tensors(self.fibre_table["direction"],
                                    self.fibre_table["clipped_length"])
        return index_to_physical(a2, self.parameters.axes, order=2)


def _draw_aspect_ratios(params, n, rng):
    if params.aspect_ratio > 0:
        return np.full(n, params.aspect_ratio)
    r = params.aspect_ratio_scale * rng.weibull(params.aspect_ratio_shape, n)
    bad = r < params.aspect_ratio_min
    while bad.any():
        r[bad] = params.aspect_ratio_scale * rng.weibull(params.aspect_ratio_shape, bad.sum())
        bad = r < params.aspect_ratio_min
    return r


def place_fibres(params, rng, *, shape=None, centres=None, directions=None, lengths=None):
    """Place non-overlapping fibres until ϑ_f is reached, or the given ones (index frame).

    Returns:
        ``(labels, fibre_id, table)``.
    """
    shape = tuple(shape) if shape is not None else (params.size,) * 3
    N3 = math.prod(shape)
    d_f = params.fibre_diameter / params.voxel_size
    labels = np.zeros(shape, np.uint8)
    fibre_id = np.zeros(shape, np.int32)
    R = rotation(params.axes)
    a_index = R.T @ np.asarray(params.orientation, float) @ R
    cs, ps, ls = [], [], []
    # Placed axes: end points, mid-points and half-lengths, in arrays grown by doubling.
    q0, q1, mids = np.zeros((64, 3)), np.zeros((64, 3)), np.zeros((64, 3))
    halves = np.zeros(64)
    n_placed = 0
    clearance = d_f + params.gap
    draw_direction = _direction_sampler(a_index) if centres is None else None
    count = 0
    given = centres is not None
    k_given = 0
    while True:
        if given:
            if k_given == len(centres):
                break
            c = np.asarray(centres[k_given], float)
            p = np.asarray(directions[k_given], float)
            p /= np.linalg.norm(p)
            L = float(lengths[k_given])
            k_given += 1
        else:
            if count >= params.fibre_fraction * N3:
                break
            for _ in range(_PLACEMENT_TRIES):
                if params.interior_margin > 0:
                    # Axis and length first, then the centre uniform over the box that keeps
                    # both ends at least interior_margin inside every face.
                    p = draw_direction(rng)
                    L = float(_draw_aspect_ratios(params, 1, rng)[0] * d_f)
                    lo = params.interior_margin + np.abs(p) * L / 2
                    hi = np.array(shape) - 1 - lo
                    if np.any(hi < lo):
                        continue
                    c = rng.uniform(lo, hi)
                else:
                    c = rng.uniform(-0.5, np.array(shape) - 0.5)
                    p = draw_direction(rng)
                    L = float(_draw_aspect_ratios(params, 1, rng)[0] * d_f)
                    t0, t1 = clip_segment(c, p, L, shape)
                    if t1 - t0 < 1.0:
                        continue
                # Exact pre-filter: segments whose mid-points are farther apart than the sum
                # of the half-lengths plus the clearance cannot come closer than the clearance.
                reach = halves[:n_placed] + (L / 2 + clearance)
                gap2 = np.sum((mids[:n_placed] - c) ** 2, axis=1)
                near = np.flatnonzero(gap2 < reach * reach)
                if near.size == 0 or segment_distances(c - p * L / 2, c + p * L / 2, q0[near],
                                                       q1[near]).min() >= clearance:
                    break
            else:
                raise RuntimeError(f"fibre_fraction: cannot place more non-overlapping fibres "
                                   f"after {len(cs)} (ϑ_f = {count / N3:.4f} of "
                                   f"{params.fibre_fraction}); lower the fraction or the gap")
        idx = cylinder_voxels(shape, c, p, L, d_f)
        idx = idx[labels.ravel()[idx] == 0]
        if idx.size == 0:
            continue
        labels.ravel()[idx] = 1
        fibre_id.ravel()[idx] = len(cs) + 1
        count += idx.size
        cs.append(c), ps.append(p), ls.append(L)
        if n_placed == len(halves):
            q0, q1, mids = (np.concatenate([a, np.zeros_like(a)]) for a in (q0, q1, mids))
            halves = np.concatenate([halves, np.zeros_like(halves)])
        q0[n_placed], q1[n_placed], mids[n_placed] = c - p * L / 2, c + p * L / 2, c
        halves[n_placed] = L / 2
        n_placed += 1
    cs = np.array(cs).reshape(-1, 3)
    ps = np.array(ps).reshape(-1, 3)
    ls = np.array(ls)
    clipped = np.array([max(0.0, np.subtract(*clip_segment(c, p, L, shape)[::-1]))
                        for c, p, L in zip(cs, ps, ls, strict=True)])
    return labels, fibre_id, {"centre": cs, "direction": ps, "length": ls,
                              "clipped_length": clipped}


def truth_fibres(fibre_id, table, shape):
    """Ground-truth :class:`~fenicsvoid.microct.features.FibreSet` from the placed fibres."""
    fibres = []
    for c, p, L in zip(table["centre"], table["direction"], table["length"], strict=True):
        t0, t1 = clip_segment(c, p, L, shape)
        ends = np.array([c + t0 * p, c + t1 * p])
        fibres.append(features.Fibre(skeleton=ends, ends=ends, direction=p,
                                     length=float(max(t1 - t0, 0.0)),
                                     segments=[(p, float(max(t1 - t0, 0.0)))]))
    features.finish_fibres(fibre_id, fibres)
    return features.FibreSet(fibre_id, fibres)


def _place_voids(params, labels, table, rng):
    shape = labels.shape
    N3 = labels.size
    d_f = params.fibre_diameter / params.voxel_size
    shares = np.asarray(params.void_shares) * params.void_fraction * N3
    medians = np.array([params.tip_void_diameter, params.flank_void_diameter,
                        params.matrix_void_diameter]) / params.voxel_size
    kinds, centres, diameters = [], [], []
    fibre_dist = ndimage.distance_transform_edt(labels != 1) if shares[2] > 0 else None
    n_fibres = len(table["length"])
    for kind in range(3):
        placed, tries = 0, 0
        while placed < shares[kind]:
            tries += 1
            if tries > 200 * (1 + len(kinds)) + 10_000:
                which = ("tip", "flank", "matrix")[kind]
                raise RuntimeError(f"void_fraction: cannot place the {which} voids ({placed} "
                                   f"of {shares[kind]:.0f} voxels)")
            d = medians[kind] * math.exp(params.void_size_sigma * rng.standard_normal())
            req = d / 2 / params.void_aspect_ratio ** (1 / 3)  # equatorial semi-axis
            ax_len = req * params.void_aspect_ratio
            if kind < 2:
                if n_fibres == 0:
                    raise RuntimeError("void_shares: tip and flank voids need fibres")
                k = int(rng.integers(n_fibres))
                c, p, L = table["centre"][k], table["direction"][k], table["length"][k]
                if kind == 0:
                    sgn = 1.0 if rng.random() < 0.5 else -1.0
                    centre = c + sgn * p * (L / 2 + 0.3 * ax_len)
                    axis = p
                else:
                    room = L / 2 - (req + 5.0 + 3.0)
                    if room <= 0:
                        continue
                    t = rng.uniform(-room, room)
                    u = np.cross(p, rng.standard_normal(3))
                    u /= np.linalg.norm(u)
                    centre = c + t * p + u * (d_f / 2 + 0.8 * req)
                    axis = p
            else:
                centre = rng.uniform(0, np.array(shape) - 1)
                q = tuple(np.rint(centre).astype(int))
                if fibre_dist[q] < max(req, ax_len) + params.gap + 1.0:
                    continue
                axis = rng.standard_normal(3)
            if np.any(centre < 0) or np.any(centre > np.array(shape) - 1):
                continue
            idx = spheroid_voxels(shape, centre, axis, ax_len, req)
            idx = idx[labels.ravel()[idx] == 0]
            if idx.size == 0:
                continue
            labels.ravel()[idx] = 2
            placed += idx.size
            kinds.append(kind), centres.append(centre), diameters.append(d)
    return {"kind": np.array(kinds, int), "centre": np.array(centres).reshape(-1, 3),
            "diameter": np.array(diameters)}


def render_grey(labels, *, levels=FIBRE_LEVELS, blur=0.0, noise=0.0, outliers=0.0,
                dtype="float32", rng=None):
    """Grey values of a label volume: levels, partial-volume blur, noise, outliers, cast.

    Args:
        labels: uint8 (P, M, N), 0 matrix / 1 fibre / 2 void.
        levels: grey levels of (void, matrix, fibre) in [0, 1].
        blur: Gaussian σ_b, voxels.
        noise: Gaussian σ_n, grey units.
        outliers: salt-and-pepper fraction.
        dtype: ``"uint8"``, ``"uint16"`` or ``"float32"``.
        rng: numpy Generator (needed with noise or outliers).

    Returns:
        Array (P, M, N) of ``dtype``.
    """
    lut = np.array([levels[1], levels[2], levels[0]], np.float32)
    g = lut[labels]
    if blur > 0:
        g = ndimage.gaussian_filter(g, blur, mode="nearest")
    if noise > 0:
        g += (noise * rng.standard_normal(g.shape)).astype(np.float32)
    if outliers > 0:
        hit = rng.random(g.shape) < outliers
        g[hit] = rng.integers(0, 2, hit.sum()).astype(np.float32)
    if dtype == "float32":
        return g
    top = 255 if dtype == "uint8" else 65535
    return np.clip(np.rint(g * top), 0, top).astype(dtype)


def synthetic_bead(params=None, **overrides):
    """Generate a bead ROI with its exact ground truth (spec 03 §7, V13/V18).

    Args:
        params: :class:`BeadParameters` (defaults if None).
        **overrides: fields of :class:`BeadParameters` to change.

    Returns:
        :class:`SyntheticBead`.

    Raises:
        RuntimeError: the target fractions cannot be reached.
    """
    params = dataclasses.replace(params or BeadParameters(), **overrides)
    rng = np.random.default_rng(params.seed)
    labels, fibre_id, table = place_fibres(params, rng)
    voids = _place_voids(params, labels, table, rng)
    truth = truth_fibres(fibre_id, table, labels.shape)
    grey = render_grey(labels, blur=params.blur, noise=params.noise, outliers=params.outliers,
                       dtype=params.dtype, rng=rng)
    return SyntheticBead(labels, grey, truth, table, voids, params)


def fibre_volume(shape, centres, directions, lengths, *, diameter=5.0, spacing=1.4e-6,
                 axes="zyx"):
    """Label volume of given fibres (index frame; for phantoms V6–V16) and its ground truth.

    Args:
        shape: (P, M, N).
        centres: (n, 3) axis mid-points, index coordinates.
        directions: (n, 3) axes, index frame.
        lengths: (n,) voxels.
        diameter: voxels.
        spacing: voxel size, m.
        axes: array-axes mapping.

    Returns:
        ``(labels, truth FibreSet, table)``.
    """
    size = int(max(shape))
    params = BeadParameters(size=size, voxel_size=spacing, fibre_diameter=diameter * spacing,
                            fibre_fraction=0.0, void_fraction=0.0, axes=axes)
    labels, fibre_id, table = place_fibres(params, None, shape=shape, centres=centres,
                                           directions=directions, lengths=lengths)
    return labels, truth_fibres(fibre_id, table, tuple(shape)), table
