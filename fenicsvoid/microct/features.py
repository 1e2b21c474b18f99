# SPDX-License-Identifier: MIT
"""Fibres, tips and void classes: S4–S8 of spec 03 §3.

Coordinates here are array indices (p, m, n) in voxels; :mod:`fenicsvoid.microct.analysis`
converts directions to the physical frame and lengths to m.

Choices the spec leaves open (spec 03 §6 A4, A5, A13):

* **Which components go through Frangi.** A fibre component whose raw Lee skeleton, split at
  branch voxels and with spurs shorter than ``min_branch`` pruned, is a single segment and
  whose volume is at most ``cluster_factor``·π(d_f/2)²·(extent + d_f) (Lee thinning stops about
  d_f/2 short of each end) is a pristine fibre; only
  the others ("fibre clusters", l. 729) are filtered (S5 a–c). This keeps the Hessian off the
  ~90 % of components that need no separation and is the reason a 250³ ROI takes seconds.
* **Cluster intensity** (S5 a, "slightly adjusting the cluster's intensity", unspecified): by
  default the Euclidean distance transform of the component (noise-free, largest on the fibre
  axes, dips at contact necks); ``fibre_intensity = "grey"`` contrast-stretches the grey values
  inside the component to [0, 1] as spec 03 §3 suggests for grey input. Grey values carry
  no neck between two parallel fibres in line contact unless the scan's partial-volume
  blur makes one; a synthetic blurred render has none, and such a pair stays one fibre
  with ``"grey"`` (two with the distance transform), which is why it is not the default.
* **Frangi** (``skimage.filters.frangi(black_ridges=False)``, scales ``frangi_sigmas``) on the
  component's bounding box with a margin of 3·max σ, evaluated inside the component only
  (:func:`fenicsvoid.microct.vesselness.frangi_at`, the same values); the response there is
  thresholded by Otsu; the vessels are skeletonised (S5 c, 3-D Lee thinning,
  :func:`fenicsvoid.compat.skeletonize_3d`).
* **Segments** (S5 d): skeleton voxels with more than two 26-neighbours are branch voxels; they
  are removed and the rest labelled (26-connectivity); segments shorter than ``min_branch``
  voxels are dropped. A component left without a segment (a blob, or an empty Lee skeleton)
  is one fragment: points at unit steps along the principal axis of its voxels.
* **Overlapping duplicates** (before S5 e): Frangi on a noisy cluster can leave one fibre as
  two parallel ridges a voxel or two apart, or as collinear pieces that overlap along the
  axis (seen with scikit-image 0.25). Two fragments of one component are one piece of fibre
  when their directions differ by at most ``stitch_angle``, every point of the shorter one
  lies within ``stitch_offset``·d_f of the longer one's axis (inside its tube: two fibres in
  line contact are d_f apart), and their projections on that axis overlap by more than one
  voxel (less is an end-to-end gap for the stitching). They are merged into one fragment:
  the longer one's points plus the shorter one's points beyond its extent; repeated until no
  pair qualifies.
* **Stitching** (S5 e), over all fragments of the volume (a fibre cut by a gap spans two
  components): fragment ends within ``stitch_gap``·d_f are candidates when their directions
  differ by at most ``stitch_angle`` and each end lies within ``stitch_offset``·d_f of the
  other fragment's axis, and the ends face each other (the join does not run back into either
  fragment by more than one voxel). Pairs are joined greedily by increasing gap, each end at
  most once, never closing a loop; the gap is filled with the voxels of the straight line
  between the ends (the skeleton only: the labels are not changed).
* **Ends and extension** (S5 f–g): a fibre is a chain of fragments with two free ends, each at
  the extreme projection of its fragment on the fragment's axis. Each free end is marched
  outwards along the axis in unit steps until two consecutive rounded points are not
  fibre-phase voxels (a single noise hole does not stop it), for at most
  ``extension_cap``·d_f voxels; the end is the last fibre voxel reached.
* **Geometry** (S6, A13): p = principal eigenvector of the covariance of the fibre's skeleton
  voxels; l = extent of their projections on p + 1 voxel; V from the ``fibre_id`` volume
  (every fibre voxel of a component goes to the nearest skeleton voxel of that component,
  ``distance_transform_edt(return_indices=True)``); d = 2√(V/(πl)); r = l/d; fragment aspect
  ratio √(λ_max/λ_min) of the covariance of the fibre's volume voxels.
* **Orientation segments** (§4.6): each fibre's skeleton, ordered along p, is split
  recursively at its point farthest from the fitted line while that distance exceeds
  ``straight_tol`` (a Douglas–Peucker split); each piece contributes (p, l) as above.
  ``segment_split = "spectral"`` uses spectral clustering instead (the dissertation's
  ``spectralcluster``, k not given): Gaussian affinity of the skeleton points with width
  ``spectral_width``·d_f, symmetric normalised Laplacian, the k eigenvectors of its
  smallest eigenvalues (dense ``scipy.linalg.eigh`` up to 400 points, ``eigsh`` above),
  rows normalised, ``kmeans2`` (seeded, k-means++); k is the smallest number of clusters
  whose pieces are all straight within ``straight_tol``, as for the default split.
* **Tips** (S7, A5): T_e = voxels of the same fibre within ``tip_radius`` of the end point
  (``tip_region = "phase"``: of the fibre phase; ``"ball"``: the whole ball). A fibre whose
  fragment aspect ratio is below ``aspect_ratio_min`` is one tip as a whole. A tip is excluded
  when its end point's index is closer than ``border`` to a face (index < border or
  > size − 1 − border); a whole-fragment tip when any of its voxels is.
* **Contact** (S8): a void touches a set when the set, dilated ``contact_gap`` times with the
  3×3×3 cube (26-neighbourhood), meets it. Voids smaller than ``min_void_voxels`` are left out
  of the void statistics (they stay in the phase fractions).
"""

import dataclasses
import math

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

from fenicsvoid import compat
from fenicsvoid.microct.parameters import PipelineParameters

__all__ = ["CATEGORIES", "Fibre", "FibreSet", "Fragment", "Tips", "VoidClasses",
           "assign_fibre_voxels", "axis_points", "chain_fibres", "classify_voids", "detect_fibres",
           "dilate", "end_tip", "fibre_chains", "fibres_of_components", "finish_fibres",
           "free_ends", "label_components", "nearest_skeleton_fibre", "principal_axis",
           "skeleton_by_component", "spectral_segments", "split_at_branches", "straight_segments",
           "structure", "tip_box", "tip_regions", "whole_tip"]

_CUBE = np.ones((3, 3, 3), bool)


def structure(connectivity):
    """Neighbourhood for 6, 18 or 26 connectivity (3-D)."""
    rank = {6: 1, 18: 2, 26: 3}.get(connectivity)
    if rank is None:
        raise ValueError(f"connectivity: expected 6, 18 or 26, found {connectivity}")
    return ndimage.generate_binary_structure(3, rank)


def label_components(mask, *, connectivity=26):
    """Connected components of a mask (S4, ``bwlabeln``).

    Args:
        mask: boolean (P, M, N).
        connectivity: 6, 18 or 26.

    Returns:
        ``(labels, n)``: int32 labels 1..n.
    """
    lab, n = ndimage.label(np.asarray(mask, bool), structure=structure(connectivity),
                           output=np.int32)
    return lab, int(n)


def principal_axis(coords):
    """Centre, unit principal direction and eigenvalues of a point cloud's covariance.

    Args:
        coords: (n, 3) points.

    Returns:
        ``(centre (3,), direction (3,), eigenvalues ascending (3,))``.
    """
    x = np.asarray(coords, float).reshape(-1, 3)
    c = x.mean(axis=0)
    if len(x) < 2:
        return c, np.array([0.0, 0.0, 1.0]), np.zeros(3)
    cov = np.cov(x.T, bias=True)
    lam, vec = np.linalg.eigh(cov)
    return c, vec[:, -1], lam


def axis_points(coords):
    """Points at unit steps along the principal axis of a voxel cloud, over its extent.

    Stands in for the skeleton of a component without one (a blob, or a Lee thinning that
    leaves nothing; scikit-image 0.19 does this for some prisms that span the crop).
    """
    c, p, _ = principal_axis(coords)
    t = (np.asarray(coords, float) - c) @ p
    steps = np.arange(math.floor(t.min()), math.ceil(t.max()) + 1.0)
    steps = np.clip(steps, t.min(), t.max())
    return c[None] + steps[:, None] * p[None]


_STEPS = np.array([(a, b, c) for a in (-1, 0, 1) for b in (-1, 0, 1) for c in (-1, 0, 1)
                   if (a, b, c) != (0, 0, 0)])
"""The 26 neighbour offsets."""


def _neighbours(lin, steps):
    """(n, 26) positions in the sorted ``lin`` of each voxel's neighbours, and which exist."""
    nb = lin[:, None] + steps[None, :]
    pos = np.minimum(np.searchsorted(lin, nb), len(lin) - 1)
    return pos, lin[pos] == nb


def split_at_branches(skel, *, min_branch=3):
    """Split a skeleton into segments at branch voxels (S5 d).

    A branch voxel has more than two of its 26 neighbours in the skeleton; the segments are
    the 26-connected pieces of the rest, numbered by their first voxel in C order, each in C
    order (as ``ndimage.label`` numbers them). Computed on the skeleton's voxels, not on the
    crop: a cluster's skeleton is a few hundred voxels in a box of millions.

    Args:
        skel: boolean skeleton (P, M, N).
        min_branch: segments with fewer voxels are dropped.

    Returns:
        list of int arrays (n_i, 3) of voxel indices, one per segment.
    """
    from scipy import sparse
    from scipy.sparse import csgraph

    pts = np.argwhere(np.asarray(skel, bool))
    if not len(pts):
        return []
    dims = np.array(pts.max(axis=0)) + 3  # padded by one: a neighbour never wraps
    lin = np.ravel_multi_index(tuple((pts + 1).T), dims)  # sorted (C order)
    steps = np.ravel_multi_index(tuple((_STEPS + 1).T), dims) - np.ravel_multi_index(
        (1, 1, 1), dims)
    _, hit = _neighbours(lin, steps)
    rest = np.flatnonzero(hit.sum(axis=1) <= 2)
    if not rest.size:
        return []
    pos, hit = _neighbours(lin[rest], steps)
    graph = sparse.coo_matrix((np.ones(int(hit.sum()), np.int8),
                               (np.repeat(np.arange(rest.size), hit.sum(axis=1)), pos[hit])),
                              shape=(rest.size, rest.size))
    n, lab = csgraph.connected_components(graph, directed=False)
    first = np.full(n, rest.size)
    np.minimum.at(first, lab, np.arange(rest.size))
    rank = np.empty(n, np.int64)
    rank[np.argsort(first)] = np.arange(n)
    lab = rank[lab]
    order = np.argsort(lab, kind="stable")
    pieces = np.split(pts[rest][order], np.cumsum(np.bincount(lab, minlength=n))[:-1])
    return [p for p in pieces if len(p) >= min_branch]


@dataclasses.dataclass
class Fragment:
    """A straight-ish skeleton piece: voxels, axis and its two end points (index frame)."""

    coords: np.ndarray
    component: int
    centre: np.ndarray = None
    direction: np.ndarray = None
    ends: np.ndarray = None

    def __post_init__(self):
        self.centre, self.direction, _ = principal_axis(self.coords)
        t = (self.coords - self.centre) @ self.direction
        self.ends = np.array([self.centre + t.min() * self.direction,
                              self.centre + t.max() * self.direction])

    def outward(self, end):
        """Unit vector pointing out of the fragment at end 0 or 1."""
        return -self.direction if end == 0 else self.direction


@dataclasses.dataclass
class Fibre:
    """One fibre (a chain of stitched fragments), index frame, lengths in voxels.

    Attributes:
        skeleton: (n, 3) skeleton points (fragments, gap fills, extensions).
        ends: (2, 3) end points after extension.
        direction: unit principal direction (3,).
        length: l, voxels (projection extent + 1).
        segments: list of (direction (3,), length) for the orientation tensor.
        fragments: number of fragments stitched into it.
        voxels: fibre volume, voxels (from ``fibre_id``).
        fragment_aspect_ratio: √(λ_max/λ_min) of its voxel covariance.
        bbox: (3, 2) inclusive index bounds of its voxels.
    """

    skeleton: np.ndarray
    ends: np.ndarray
    direction: np.ndarray
    length: float
    segments: list
    fragments: int = 1
    voxels: int = 0
    fragment_aspect_ratio: float = math.inf
    bbox: np.ndarray = None

    @property
    def diameter(self):
        """D = 2√(V/(πl)), voxels (S6)."""
        return 2.0 * math.sqrt(self.voxels / (math.pi * self.length)) if self.voxels else 0.0

    @property
    def aspect_ratio(self):
        """R = l/d (S6)."""
        d = self.diameter
        return self.length / d if d > 0 else math.nan


@dataclasses.dataclass
class FibreSet:
    """Detected (or ground-truth) fibres of a volume.

    Attributes:
        fibre_id: int32 (P, M, N), fibre index + 1 on fibre voxels that belong to an analysed
            fibre, 0 elsewhere.
        fibres: list of :class:`Fibre`.
        clusters: number of components that went through Frangi.
        stitches: number of joins made.
        merges: number of overlapping collinear fragments merged before stitching.
    """

    fibre_id: np.ndarray
    fibres: list
    clusters: int = 0
    stitches: int = 0
    merges: int = 0


def _line_voxels(a, b):
    n = int(math.ceil(np.abs(b - a).max())) + 1
    pts = np.rint(a[None] + np.linspace(0.0, 1.0, n)[:, None] * (b - a)[None]).astype(int)
    return np.unique(pts, axis=0)


def _piece(points):
    """Direction, length, deviation and midpoint of one straight piece."""
    c, p, _ = principal_axis(points)
    t = (points - c) @ p
    r = points - c - t[:, None] * p[None]
    return (p, float(t.max() - t.min() + 1.0), float(np.linalg.norm(r, axis=1).max()),
            c + 0.5 * (t.min() + t.max()) * p)


def spectral_segments(points, *, tol=1.0, width=5.0, min_points=3, seed=0, midpoints=False):
    """Split a skeleton into straight pieces by spectral clustering (§4.6 option).

    Args:
        points: (n, 3) skeleton points, voxels.
        tol: largest allowed distance of a point from its piece's fitted line, voxels.
        width: Gaussian affinity width s, voxels (W_ij = exp(−|x_i − x_j|²/(2 s²))).
        min_points: smallest piece; k never exceeds n / min_points.
        seed: seed of the k-means initialisation.
        midpoints: also return each piece's midpoint (as :func:`straight_segments`).

    Returns:
        list of (direction (3,), length) as :func:`straight_segments`.

    References:
        Ng, Jordan, Weiss (2001), On spectral clustering: analysis and an algorithm, NIPS 14.
    """
    from scipy.cluster.vq import kmeans2
    from scipy.linalg import eigh
    from scipy.sparse.linalg import eigsh

    pts = np.asarray(points, float)
    whole = _piece(pts)
    n = len(pts)
    k_max = n // min_points
    if whole[2] <= tol or k_max < 2:
        return [_entry(whole, midpoints)]
    d2 = np.sum((pts[:, None] - pts[None]) ** 2, axis=-1)
    W = np.exp(-d2 / (2.0 * width * width))
    np.fill_diagonal(W, 0.0)
    dinv = 1.0 / np.sqrt(W.sum(axis=1))
    M = dinv[:, None] * W * dinv[None]            # I − L_sym: largest eigenvalues wanted
    k_eig = min(k_max, n - 1)
    if n <= 400:
        lam, vec = eigh(M, subset_by_index=[n - k_eig, n - 1])
    else:
        lam, vec = eigsh(M, k=k_eig, which="LA")
    vec = vec[:, np.argsort(-lam)]                 # smallest Laplacian eigenvalues first
    rng = np.random.default_rng(seed)
    pieces = [whole]
    for k in range(2, k_max + 1):
        emb = vec[:, :k] / np.linalg.norm(vec[:, :k], axis=1, keepdims=True)
        _, lab = kmeans2(emb, k, minit="++", seed=rng)
        groups = [pts[lab == j] for j in range(k) if np.count_nonzero(lab == j) >= 2]
        pieces = [_piece(g) for g in groups]
        if all(piece[2] <= tol for piece in pieces):
            break
    return [_entry(piece, midpoints) for piece in pieces]


def _entry(piece, midpoints):
    p, length, _, mid = piece
    return (p, length, mid) if midpoints else (p, length)


def straight_segments(points, *, tol=1.0, min_points=3, midpoints=False):
    """Split an ordered-along-its-axis point set into straight pieces (§4.6 default).

    Args:
        points: (n, 3) skeleton points.
        tol: largest allowed distance of a point from its piece's fitted line, voxels.
        min_points: pieces with fewer points are not split further.
        midpoints: also return each piece's midpoint, the centre of its projection extent on
            its direction (index frame; the position of the segment in block maps).

    Returns:
        list of (direction (3,), length) with length = projection extent + 1 (voxels), or of
        (direction, length, midpoint (3,)) with ``midpoints``.
    """
    pts = np.asarray(points, float)
    c, p, _ = principal_axis(pts)
    t = (pts - c) @ p
    order = np.argsort(t)
    pts, t = pts[order], t[order]
    r = pts - c - t[:, None] * p[None]
    dist = np.linalg.norm(r, axis=1)
    if len(pts) < 2 * min_points or dist.max() <= tol:
        length = float(t[-1] - t[0] + 1.0)
        return [(p, length, c + 0.5 * (t[0] + t[-1]) * p) if midpoints else (p, length)]
    k = int(np.argmax(dist))
    k = min(max(k, min_points), len(pts) - min_points)
    return (straight_segments(pts[:k], tol=tol, min_points=min_points, midpoints=midpoints)
            + straight_segments(pts[k:], tol=tol, min_points=min_points, midpoints=midpoints))


def _inside_distance(mask):
    """``distance_transform_edt`` of ``mask`` with background all around it, on its own box.

    Equal to the transform of ``mask`` padded by any margin of background, at every voxel of
    the box: the nearest background voxel outside the box is one step beyond a face, in the
    one-voxel layer kept here. On a cluster's box padded by 3σ the transform had twice the
    voxels (a fifth of S5's time at 1000³).
    """
    return ndimage.distance_transform_edt(np.pad(mask, 1))[1:-1, 1:-1, 1:-1]


def _frangi_fragments(mask, grey, params, d_f):
    """S5 a–d on one cluster crop: intensity, Frangi, Otsu, skeleton, segments."""
    from skimage.filters import threshold_otsu

    from fenicsvoid.microct.vesselness import frangi_at

    margin = int(math.ceil(3 * max(params.frangi_sigmas)))
    pad = np.pad(mask, margin)
    if params.fibre_intensity == "grey" and grey is not None:
        g = np.pad(np.asarray(grey, float), margin)
        lo, hi = g[pad].min(), g[pad].max()
        intensity = np.where(pad, (g - lo) / (hi - lo) if hi > lo else 1.0, 0.0)
    else:
        intensity = np.pad(_inside_distance(mask), margin)
    inside = frangi_at(intensity, pad, params.frangi_sigmas)
    vessels = pad.copy()
    if inside.size and np.ptp(inside) > 0:
        vessels[pad] = inside > threshold_otsu(inside)
    skel = compat.skeletonize_3d(vessels)
    segs = split_at_branches(skel, min_branch=params.min_branch)
    return [s - margin for s in segs]


def _component_fragments(comp_mask, grey, params, d_f):
    """Fragments of one component crop; whether it was treated as a cluster."""
    skel = compat.skeletonize_3d(np.pad(comp_mask, 1))[1:-1, 1:-1, 1:-1]
    segs = split_at_branches(skel, min_branch=params.min_branch)
    if not segs:  # a blob, or a thinning that removed everything: the component's axis
        return [axis_points(np.argwhere(comp_mask))], False
    if len(segs) == 1:
        c, p, _ = principal_axis(segs[0])
        t = (segs[0] - c) @ p
        extent = t.max() - t.min() + 1.0
        if comp_mask.sum() <= params.cluster_factor * math.pi * (d_f / 2) ** 2 * (extent + d_f):
            return segs, False
    if comp_mask.sum() > 2 * math.pi * (d_f / 2) ** 3:  # large enough to hold a tube
        segs = _frangi_fragments(comp_mask, grey, params, d_f) or segs
    return segs, True


def _merge_overlaps(fragments, params, d_f):
    """Merge overlapping collinear fragments of one component (see the module notes).

    Returns:
        ``(fragments, merges)``: the new list (order of first appearance kept) and the number
        of merges made.
    """
    cos_max = math.cos(math.radians(params.stitch_angle))
    offset_max = params.stitch_offset * d_f
    by_component = {}
    for f in fragments:
        by_component.setdefault(f.component, []).append(f)
    out, merges = [], 0
    for comp_frags in by_component.values():
        frags = list(comp_frags)
        merged = True
        while merged and len(frags) > 1:
            merged = False
            extent = [np.ptp((f.coords - f.centre) @ f.direction) for f in frags]
            order = np.argsort(extent)[::-1]
            for ii, i in enumerate(order):
                long_ = frags[i]
                t_long = (long_.coords - long_.centre) @ long_.direction
                for j in order[ii + 1:]:
                    short = frags[j]
                    if abs(long_.direction @ short.direction) < cos_max:
                        continue
                    r = short.coords - long_.centre
                    t = r @ long_.direction
                    lateral = np.linalg.norm(r - t[:, None] * long_.direction, axis=1)
                    if lateral.max() > offset_max:
                        continue
                    if min(t.max(), t_long.max()) - max(t.min(), t_long.min()) <= 1.0:
                        continue
                    beyond = (t < t_long.min()) | (t > t_long.max())
                    coords = np.vstack([long_.coords, short.coords[beyond]])
                    frags[i] = Fragment(coords, long_.component)
                    del frags[j]
                    merges += 1
                    merged = True
                    break
                if merged:
                    break
        out.extend(frags)
    return out, merges


def _stitch(fragments, params, d_f):
    """Greedy joins of fragment ends (S5 e); returns union-find parents and joins."""
    n = len(fragments)
    parent = list(range(n))

    def find(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    joins = []
    if n < 2:
        return parent, joins, find
    ends = np.array([f.ends[e] for f in fragments for e in (0, 1)])
    tree = cKDTree(ends)
    cos_max = math.cos(math.radians(params.stitch_angle))
    offset_max = params.stitch_offset * d_f
    candidates = []
    for a, b in tree.query_pairs(params.stitch_gap * d_f):
        i, ei, j, ej = a // 2, a % 2, b // 2, b % 2
        if i == j:
            continue
        fi, fj = fragments[i], fragments[j]
        if abs(fi.direction @ fj.direction) < cos_max:
            continue
        gap = ends[b] - ends[a]
        if gap @ fi.outward(ei) < -1.0 or -gap @ fj.outward(ej) < -1.0:
            continue

        def lateral(point, frag):
            r = point - frag.centre
            return np.linalg.norm(r - (r @ frag.direction) * frag.direction)

        if max(lateral(ends[b], fi), lateral(ends[a], fj)) > offset_max:
            continue
        candidates.append((float(np.linalg.norm(gap)), a, b))
    used = set()
    for _, a, b in sorted(candidates):
        if a in used or b in used:
            continue
        ri, rj = find(a // 2), find(b // 2)
        if ri == rj:
            continue
        parent[ri] = rj
        used.update((a, b))
        joins.append((a, b))
    return parent, joins, find


def _extend(point, outward, fibre_mask, cap):
    """March from an end along ``outward`` while the next voxel is fibre (S5 g)."""
    shape = np.array(fibre_mask.shape)
    added = []
    end = point
    misses = 0
    for s in range(1, int(cap) + 1):
        q = np.rint(point + s * outward).astype(int)
        if np.any(q < 0) or np.any(q >= shape):
            break
        if not fibre_mask[tuple(q)]:
            misses += 1
            if misses == 2:
                break
            continue
        misses = 0
        added.append(q)
        end = point + s * outward
    return end, added


def detect_fibres(labels, *, spacing, params=None, grey=None):
    """Individual fibres from a label volume (S4–S6, spec 03 §3).

    Args:
        labels: uint8 (P, M, N), 0 matrix / 1 fibre / 2 void.
        spacing: voxel size, m (d_f in voxels = ``params.fibre_diameter/spacing``).
        params: :class:`~fenicsvoid.microct.parameters.PipelineParameters` (defaults if None).
        grey: optional grey values (P, M, N) for ``fibre_intensity = "grey"``.

    Returns:
        :class:`FibreSet`.
    """
    params = params or PipelineParameters()
    d_f = params.fibre_diameter_voxels(spacing)
    fibre_mask = np.asarray(labels) == 1
    comp, n = label_components(fibre_mask, connectivity=params.connectivity)
    fragments, clusters = [], 0
    slices = ndimage.find_objects(comp)
    sizes = np.bincount(comp.ravel(), minlength=n + 1)
    for c, sl in enumerate(slices, start=1):
        if sl is None or sizes[c] < params.min_fibre_voxels:
            continue
        crop = comp[sl] == c
        g = None if grey is None else np.asarray(grey[sl])
        segs, cluster = _component_fragments(crop, g, params, d_f)
        clusters += cluster
        offset = np.array([s.start for s in sl])
        if not segs:
            segs = [axis_points(np.argwhere(crop))]
        fragments.extend(Fragment(s + offset, c) for s in segs)
    fragments, merges = _merge_overlaps(fragments, params, d_f)
    parent, joins, find = _stitch(fragments, params, d_f)
    chains = fibre_chains(fragments, joins, find)
    cap = params.extension_cap * d_f

    def extend(i, e):
        frag = fragments[i]
        return _extend(frag.ends[e], frag.outward(e), fibre_mask, cap)

    fibres = chain_fibres(fragments, chains, extend, params, d_f)
    fibre_id = assign_fibre_voxels(comp, fibres, slices)
    finish_fibres(fibre_id, fibres)
    return FibreSet(fibre_id, fibres, clusters=clusters, stitches=len(joins), merges=merges)


def fibre_chains(fragments, joins, find):
    """The stitched chains of fragments (S5 e): ``(groups, used_ends, fills)``.

    ``groups`` maps a chain's root to its fragment indices, ``used_ends`` holds the joined
    ends (2·fragment + end), ``fills`` the voxels of the straight gap between joined ends.
    """
    groups = {}
    for i in range(len(fragments)):
        groups.setdefault(find(i), []).append(i)
    used_ends = {a for pair in joins for a in pair}
    fills = {}
    for a, b in joins:
        ea = fragments[a // 2].ends[a % 2]
        eb = fragments[b // 2].ends[b % 2]
        fills.setdefault(find(a // 2), []).append(_line_voxels(ea, eb))
    return groups, used_ends, fills


def free_ends(chains):
    """``(fragment, end)`` of every free end of the chains, in the order of :func:`chain_fibres`."""
    groups, used_ends, _ = chains
    return [(i, e) for members in groups.values() for i in members for e in (0, 1)
            if 2 * i + e not in used_ends]


def chain_fibres(fragments, chains, extend, params, d_f):
    """One :class:`Fibre` per chain (S5 f–g, S6 axis and length).

    Args:
        fragments: the fragments.
        chains: :func:`fibre_chains`.
        extend: ``(fragment, end) -> (end point, added voxels)``, the S5 g march of a free end
            (:func:`_extend` on the fibre phase).
        params: pipeline parameters.
        d_f: fibre diameter, voxels.

    Returns:
        list of :class:`Fibre` (volumes not yet filled: :func:`finish_fibres`).
    """
    groups, used_ends, fills = chains
    fibres = []
    for root, members in groups.items():
        pts = [fragments[i].coords for i in members] + fills.get(root, [])
        ends = []
        for i in members:
            for e in (0, 1):
                if 2 * i + e in used_ends:
                    continue
                end, added = extend(i, e)
                ends.append(end)
                if len(added):  # a list of voxels, or their (k, 3) array (out of core)
                    pts.append(np.asarray(added))
        skeleton = np.unique(np.vstack(pts).astype(float), axis=0)
        skeleton = np.vstack([skeleton] + [e[None] for e in ends])
        c, p, _ = principal_axis(skeleton)
        t = (skeleton - c) @ p
        fibres.append(Fibre(skeleton=skeleton, ends=np.array(ends).reshape(-1, 3),
                            direction=p, length=float(t.max() - t.min() + 1.0),
                            segments=_segments(skeleton, params, d_f),
                            fragments=len(members)))
    return fibres


def _segments(skeleton, params, d_f):
    if params.segment_split == "spectral":
        return spectral_segments(skeleton, tol=params.straight_tol,
                                 width=params.spectral_width * d_f)
    return straight_segments(skeleton, tol=params.straight_tol)


def fibres_of_components(component, fibre, n_components):
    """Which components hold the skeleton voxels of one fibre only, and which of several.

    Args:
        component: (n,) component label (> 0) of each skeleton voxel.
        fibre: (n,) fibre index (1-based) of each voxel (the largest where several coincide).
        n_components: the largest component label.

    Returns:
        ``(single, multi)``: an int32 lookup ``single[c]`` = the one fibre of component ``c``
        (0 where it has none or several; ``single[0]`` = 0), and the sorted labels of the
        components with several.
    """
    component = np.asarray(component, np.int64)
    fibre = np.asarray(fibre, np.int64)
    lo = np.full(n_components + 1, np.iinfo(np.int64).max)
    hi = np.zeros(n_components + 1, np.int64)
    np.minimum.at(lo, component, fibre)
    np.maximum.at(hi, component, fibre)
    single = np.where((hi > 0) & (lo == hi), hi, 0).astype(np.int32)
    single[0] = 0
    return single, np.flatnonzero((hi > 0) & (lo != hi))


def skeleton_by_component(points, fibre, component):
    """The skeleton voxels of the shared components, grouped by component (S5 h).

    Args:
        points: (n, 3) int global voxel coordinates of the skeleton, one row per voxel.
        fibre: (n,) its fibre index (1-based).
        component: (n,) its component label (> 0).

    Returns:
        ``(rows, offsets)``: int64 rows (x, y, z, fibre) of the components holding several
        fibres, by component and within one in C order of the volume, and ``offsets`` with
        the rows of component ``c`` at ``rows[offsets[c]:offsets[c + 1]]`` (empty for the
        others); ``len(offsets)`` = the largest label + 2.
    """
    points = np.asarray(points, np.int64).reshape(-1, 3)
    fibre = np.asarray(fibre, np.int64).reshape(-1)
    component = np.asarray(component, np.int64).reshape(-1)
    n_comp = int(component.max()) if component.size else 0
    _, multi = fibres_of_components(component, fibre, n_comp)
    shared = np.zeros(n_comp + 1, bool)
    shared[multi] = True
    keep = shared[component]
    points, fibre, component = points[keep], fibre[keep], component[keep]
    order = np.lexsort((points[:, 2], points[:, 1], points[:, 0], component))
    rows = np.column_stack([points[order], fibre[order]])
    offsets = np.searchsorted(component[order], np.arange(n_comp + 2))
    return rows, offsets


def nearest_skeleton_fibre(voxels, skeleton):
    """The fibre of the nearest skeleton voxel of each voxel of a shared component (S5 h).

    A k-d tree of the component's skeleton voxels (in the order of
    :func:`skeleton_by_component`, so that ties go the same way wherever the component is
    solved, whole or chunk by chunk), queried at the voxels: the cost goes with the voxels,
    not with the component's bounding box (a cluster of crossing fibres fills 0.2–1 % of it).

    Args:
        voxels: (m, 3) int global coordinates.
        skeleton: (n, 4) rows (x, y, z, fibre) of the component, n ≥ 1.

    Returns:
        (m,) int32 fibre indices.
    """
    skeleton = np.asarray(skeleton)
    tree = cKDTree(skeleton[:, :3].astype(float))
    _, j = tree.query(np.asarray(voxels, float).reshape(-1, 3))
    return skeleton[j, 3].astype(np.int32)


def assign_fibre_voxels(comp, fibres, slices):
    """Give every voxel of a component to its nearest skeleton voxel's fibre (S5 h).

    A component whose skeleton voxels belong to one fibre is that fibre whole; a component
    shared by several fibres is split by the nearest skeleton voxel
    (:func:`nearest_skeleton_fibre`).

    Args:
        comp: int32 component labels (P, M, N).
        fibres: list of :class:`Fibre`.
        slices: ``ndimage.find_objects(comp)``.

    Returns:
        int32 ``fibre_id`` (P, M, N).
    """
    skel = np.zeros(comp.shape, np.int32)
    shape = np.array(comp.shape)
    for k, f in enumerate(fibres, start=1):
        q = np.rint(f.skeleton).astype(int)
        q = q[np.all((q >= 0) & (q < shape), axis=1)]
        q = q[comp[tuple(q.T)] > 0]
        skel[tuple(q.T)] = k
    at = np.nonzero(skel)
    single, _ = fibres_of_components(comp[at], skel[at], len(slices))
    fibre_id = single[comp]
    rows, offsets = skeleton_by_component(np.column_stack(at), skel[at], comp[at])
    for c in np.flatnonzero(np.diff(offsets)):
        sl = slices[c - 1]
        local = np.argwhere(comp[sl] == c)
        voxels = local + np.array([x.start for x in sl])
        out = fibre_id[sl]
        out[tuple(local.T)] = nearest_skeleton_fibre(voxels, rows[offsets[c]:offsets[c + 1]])
    return fibre_id


def finish_fibres(fibre_id, fibres):
    """Fill each fibre's volume, fragment aspect ratio and bounding box from ``fibre_id``."""
    n = len(fibres)
    if n == 0:
        return
    flat = fibre_id.ravel()
    order = np.argsort(flat, kind="stable")
    counts = np.bincount(flat, minlength=n + 1)
    starts = np.concatenate([[0], np.cumsum(counts)])
    for k, f in enumerate(fibres, start=1):
        idx = order[starts[k]:starts[k + 1]]
        f.voxels = int(idx.size)
        if idx.size == 0:
            f.fragment_aspect_ratio = math.nan
            continue
        coords = np.column_stack(np.unravel_index(idx, fibre_id.shape))
        _, _, lam = principal_axis(coords)
        f.fragment_aspect_ratio = (math.sqrt(lam[-1] / lam[0]) if lam[0] > 1e-12 else math.inf)
        f.bbox = np.column_stack([coords.min(axis=0), coords.max(axis=0)])


@dataclasses.dataclass
class Tips:
    """Tip regions (S7) and which of them a void touches (S8).

    Attributes:
        fibre: fibre index (0-based) of each tip.
        point: (n, 3) end point (NaN for a whole-fragment tip).
        whole: the tip is the whole fragment (AR < ``aspect_ratio_min``).
        valid: not excluded by the border rule.
        voxels: flat indices of each tip region's voxels.
        mask: boolean (P, M, N), union of the valid tip regions.
    """

    fibre: np.ndarray
    point: np.ndarray
    whole: np.ndarray
    valid: np.ndarray
    voxels: list
    mask: np.ndarray


def tip_regions(labels, fibre_set, *, params=None):
    """Tip regions of every fibre end, with border exclusion (S7).

    Args:
        labels: uint8 (P, M, N).
        fibre_set: :class:`FibreSet` (detected or ground truth).
        params: pipeline parameters.

    Returns:
        :class:`Tips`.
    """
    params = params or PipelineParameters()
    shape = labels.shape
    fid = fibre_set.fibre_id
    fib, pts, whole, valid, voxels = [], [], [], [], []
    mask = np.zeros(shape, bool)
    for k, f in enumerate(fibre_set.fibres):
        if f.voxels == 0:
            continue
        if f.fragment_aspect_ratio < params.aspect_ratio_min:
            tips = [(np.full(3, np.nan), True, *whole_tip(k, f.bbox, fid, params, shape))]
        else:
            tips = [(e, False, *end_tip(k, e, fid, labels, params, shape)) for e in f.ends]
        for point, is_whole, ok, idx in tips:
            fib.append(k), pts.append(point), whole.append(is_whole)
            valid.append(ok), voxels.append(idx)
            if ok:
                mask.ravel()[idx] = True
    return Tips(np.array(fib, int), np.array(pts, float).reshape(-1, 3), np.array(whole, bool),
                np.array(valid, bool), voxels, mask)


def _inside_border(lo, hi, params, shape):
    """The border rule of S7: indices lo…hi at least ``border`` from every face."""
    return bool(np.all(np.asarray(lo) >= params.border)
                and np.all(np.asarray(hi) <= np.asarray(shape) - 1 - params.border))


def whole_tip(k, bbox, fid, params, shape, origin=(0, 0, 0)):
    """S7 for a fibre that is one tip as a whole: ``(valid, flat indices of its voxels)``.

    Args:
        k: fibre index (0-based; ``fid`` holds k + 1).
        bbox: (3, 2) inclusive index box of the fibre's voxels.
        fid: ``fibre_id`` of the volume, or of a region of it starting at ``origin`` that holds
            the box.
        params: pipeline parameters.
        shape: the whole volume's shape.
        origin: index of ``fid[0, 0, 0]`` in the volume.
    """
    lo, hi = bbox[:, 0], bbox[:, 1] + 1
    origin = np.asarray(origin)
    sl = tuple(slice(int(a), int(b)) for a, b in zip(lo - origin, hi - origin, strict=True))
    local = np.argwhere(fid[sl] == k + 1) + lo
    return (_inside_border(bbox[:, 0], bbox[:, 1], params, shape),
            np.ravel_multi_index(tuple(local.T), tuple(shape)))


def tip_box(end, radius, shape):
    """The index box ``(lo, hi)`` (hi exclusive) that holds the tip ball of an end point."""
    q, ri = np.rint(end).astype(int), int(math.ceil(radius))
    return np.maximum(q - ri, 0), np.minimum(q + ri + 1, np.asarray(shape))


def end_tip(k, end, fid, labels, params, shape, origin=(0, 0, 0)):
    """S7 tip region of fibre ``k``'s end point ``end``: ``(valid, flat indices)``.

    The voxels within ``tip_radius`` of the end of the fibre (``tip_region = "fibre"``), of the
    fibre phase (``"phase"``) or all of them (``"ball"``). ``fid`` and ``labels`` are the
    volume's, or a region of it starting at ``origin`` that holds the ball (``labels`` is read
    for ``"phase"`` only); ``shape`` is the whole volume's.
    """
    shape, origin = np.asarray(shape), np.asarray(origin)
    r = params.tip_radius
    q = np.rint(end).astype(int)
    lo, hi = tip_box(end, r, shape)
    sl = tuple(slice(int(a), int(b)) for a, b in zip(lo - origin, hi - origin, strict=True))
    grid = np.stack(np.meshgrid(*[np.arange(a, b) for a, b in zip(lo, hi, strict=True)],
                                indexing="ij"), axis=-1)
    ball = np.sum((grid - end) ** 2, axis=-1) <= r * r
    if params.tip_region == "fibre":
        sel = ball & (fid[sl] == k + 1)
    elif params.tip_region == "phase":
        sel = ball & (labels[sl] == 1)
    else:
        sel = ball
    return (_inside_border(q, q, params, shape),
            np.ravel_multi_index(tuple(grid[sel].T), tuple(shape)))


def dilate(mask, gap):
    """Dilation by ``gap`` steps of the 3×3×3 cube (26-neighbourhood), ``gap`` ≥ 1.

    ``gap`` steps of the cube are one step of the (2·gap + 1)³ box, which separates into a
    running maximum along each axis (outside the array is empty): the same voxels as
    ``ndimage.binary_dilation(mask, _CUBE, iterations=gap)`` in a few passes of linear cost
    (3× faster at gap 1 and more at larger gaps).
    """
    out = np.asarray(mask, bool).view(np.uint8)
    for axis in range(out.ndim):
        out = ndimage.maximum_filter1d(out, 2 * int(gap) + 1, axis=axis, mode="constant",
                                       cval=0)
    return out.view(bool)


@dataclasses.dataclass
class VoidClasses:
    """Void components and their contact classes (S8).

    Attributes:
        void_label: int32 (P, M, N) void components 1..n (after ``min_void_voxels``).
        touches_fibre, touches_tip: bool (n,).
        category: (n,) 0 isolated in matrix, 1 touching a tip, 2 touching fibre, not a tip.
        tip_touched: bool per tip of the :class:`Tips` (valid tips only can be True).
    """

    void_label: np.ndarray
    touches_fibre: np.ndarray
    touches_tip: np.ndarray
    category: np.ndarray
    tip_touched: np.ndarray

    @property
    def n(self):
        """Number of void components."""
        return int(self.touches_fibre.size)


CATEGORIES = ("matrix", "tip", "fibre_not_tip")
"""Void categories of Fig. 3.6, indexed by :attr:`VoidClasses.category`."""


def classify_voids(labels, tips, *, params=None, fibre_mask=None):
    """Void components by contact with fibres and fibre tips (S8, Fig. 3.6).

    Args:
        labels: uint8 (P, M, N).
        tips: :class:`Tips`.
        params: pipeline parameters.
        fibre_mask: the fibres a void can touch (default: the fibre phase); the analysis passes
            the analysed fibres, ``fibre_id > 0``, so specks below ``min_fibre_voxels`` are not
            contacts.

    Returns:
        :class:`VoidClasses`.
    """
    params = params or PipelineParameters()
    void_mask = np.asarray(labels) == 2
    vlab, n = label_components(void_mask, connectivity=params.connectivity)
    if params.min_void_voxels > 1 and n:
        sizes = np.bincount(vlab.ravel(), minlength=n + 1)
        keep = sizes >= params.min_void_voxels
        keep[0] = False
        remap = np.zeros(n + 1, np.int32)
        remap[keep] = np.arange(1, keep.sum() + 1)
        vlab = remap[vlab]
        n = int(keep.sum())
    if fibre_mask is None:
        fibre_mask = np.asarray(labels) == 1
    near_fibre = dilate(fibre_mask, params.contact_gap)
    near_tip = dilate(tips.mask, params.contact_gap)
    touches_fibre = np.bincount(vlab[near_fibre], minlength=n + 1)[1:] > 0
    touches_tip = np.bincount(vlab[near_tip], minlength=n + 1)[1:] > 0
    category = np.where(touches_tip, 1, np.where(touches_fibre, 2, 0))
    near_void = dilate(vlab > 0, params.contact_gap).ravel()
    tip_touched = np.array([bool(v and near_void[idx].any())
                            for v, idx in zip(tips.valid, tips.voxels, strict=True)], bool)
    return VoidClasses(vlab, touches_fibre, touches_tip, category, tip_touched)
