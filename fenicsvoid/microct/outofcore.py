# SPDX-License-Identifier: MIT
"""S4–S10 of spec 03 §3 chunk by chunk: a label volume larger than memory characterised on dask.

:func:`characterise_chunked` gives the tables of :func:`fenicsvoid.microct.analysis.characterise`
(so the same :func:`~fenicsvoid.microct.analysis.metrics_from_tables`) for a label volume held
as a dask array, never holding the volume, nor any full-size intermediate, in one process.
On a volume that fits it reproduces the in-memory pipeline: labels of every component, fibres,
tips and voids in the same order, every count exactly, every metric to rounding (the
reductions are summed chunk by chunk, so a mean may differ in its last bits).

How (the in-memory pipeline is object-based, so is this one):

* The volume and every full-size intermediate (fibre components, ``fibre_id``, void labels,
  the tip mask) live as zarr arrays in a scratch folder (the run's, removed on every exit),
  chunked like the volume. Connected components across chunk borders, in the numbering of
  ``scipy.ndimage.label``, come from :func:`fenicsvoid.microct.blockwise.label`, their sizes
  and bounding boxes from :func:`~fenicsvoid.microct.blockwise.objects`.
* **Per-object steps** (S5 a–d fragments of each fibre component, S5 g end extension, S5 f
  assembly of each chain of stitched fragments into a fibre, S6 fibre volume and fragment
  aspect ratio, S7 tip regions, the marching-cubes area of each void) run
  the in-memory functions of :mod:`fenicsvoid.microct.features` and
  :mod:`fenicsvoid.microct.metrics` on the object's own crop, read from the zarr store: the
  same input, so the same output. Objects are batched by the chunk that holds their bounding
  box's low corner; a batch reads the union of its objects' boxes once.
* **Global steps on small tables** (S5 e stitching across components, hence across chunks)
  run on the client with the in-memory code on a table of the fragments' axes and ends; the
  fragments' skeleton points, the end extensions' voxels and the fibres' skeletons go to
  part files in the scratch folder, which the tasks of S5 f–h read. The merging of
  overlapping fragments, within one component, runs in the fragment tasks.
* **Per-chunk steps** (S5 h voxel assignment to the nearest skeleton voxel, S8 contact by
  dilation, the voxel-face areas, the phase counts, the structure tensor) read the chunk with
  the halo the operation needs (none for S5 h, which first finds the component of every
  skeleton voxel in a pass over the chunks, then gives a component of one fibre to that fibre
  and splits a shared one by a k-d tree of its whole skeleton, queried at the chunk's voxels;
  ``contact_gap`` voxels for S8; one voxel for the faces; ``4(σ + ρ) + 2`` for the structure
  tensor), so each voxel sees what it sees in the whole volume, and write only their own
  chunk (no two tasks write one zarr chunk). What a chunk returns is about the objects it
  holds (their labels and partial sums), never a table over every object of the volume.
* ``fibre_intensity = "grey"`` reads the grey volume's crop for each cluster.

Memory: a task holds its chunk (or its batch's region) and a few int32 copies of it; the client
holds the object tables (a fragment's axis and ends, a fibre's ends and segments, a tip's row,
a void's sums) — O(number of objects) and a few hundred bytes each, never a voxel list.
"""

import dataclasses
import functools
import math
import os

import numpy as np

from fenicsvoid.microct import analysis, blockwise, features, maps, metrics
from fenicsvoid.microct.io import check_spacing, index_to_physical, parse_axes
from fenicsvoid.microct.parameters import PipelineParameters

__all__ = ["ChunkedCharacterisation", "characterise_chunked"]


@dataclasses.dataclass
class ChunkedCharacterisation:
    """What :func:`characterise_chunked` measured.

    Attributes:
        tables: as :attr:`fenicsvoid.microct.analysis.Characterisation.tables`.
        spacing: voxel size, m.
        axes: array-axes mapping.
        params: the pipeline parameters.
        shape: (P, M, N).
        stores: zarr paths of ``labels``, ``fibre_component``, ``fibre_id``, ``void_label``
            (in the scratch folder).
        void_centroid: (n_voids, 3) index coordinates of each void's centroid.
        segment_midpoint: (n_segments, 3) index coordinates of each orientation segment's
            midpoint (the order of ``tables["segments"]``).
        fibres: the :class:`~fenicsvoid.microct.features.Fibre` list (ends, segments,
            volumes; ``skeleton`` is None: the skeleton points of a bead-scale volume would
            be the largest table the command holds, and no later step reads them).
    """

    tables: dict
    spacing: float
    axes: str
    params: PipelineParameters
    shape: tuple
    stores: dict
    void_centroid: np.ndarray
    segment_midpoint: np.ndarray
    fibres: list

    @property
    def metrics(self):
        """The metrics of spec 03 §4 (:func:`~fenicsvoid.microct.analysis.metrics_from_tables`)."""
        if "_metrics" not in self.__dict__:
            self.__dict__["_metrics"] = analysis.metrics_from_tables(self.tables)
        return self.__dict__["_metrics"]


# ----------------------------------------------------------------------------- geometry helpers

def _chunk_slices(chunks):
    """Every chunk of a dask chunk tuple as a tuple of slices, in C order."""
    bounds = [np.concatenate([[0], np.cumsum(c)]) for c in chunks]
    out = []
    for i in range(len(chunks[0])):
        for j in range(len(chunks[1])):
            for k in range(len(chunks[2])):
                out.append(tuple(slice(int(b[n]), int(b[n + 1]))
                                 for b, n in zip(bounds, (i, j, k), strict=True)))
    return out


def _chunk_index(points, bounds):
    """Flat C-order chunk index of integer points (n, 3) under chunk ``bounds``."""
    idx = [np.searchsorted(b[1:], points[:, a], side="right") for a, b in enumerate(bounds)]
    dims = [len(b) - 1 for b in bounds]
    return np.ravel_multi_index(idx, dims)


def _union(boxes):
    """Bounding box (lo, hi) of boxes given as (lo (n, 3), hi (n, 3)), hi exclusive."""
    lo, hi = boxes
    return np.min(lo, axis=0), np.max(hi, axis=0)


def _slices(lo, hi):
    return tuple(slice(int(a), int(b)) for a, b in zip(lo, hi, strict=True))


def _read(path, lo, hi):
    import zarr

    return np.asarray(zarr.open(str(path), mode="r")[_slices(lo, hi)])


def _batches(lo, bounds, hi=None, *, limit=4096):
    """Group objects by the chunk holding their box's low corner (at most ``limit`` each).

    With the boxes' high corners ``hi``, a group is split further so that the union of its
    boxes, which its task reads at once, stays within twice the chunk's volume (or one box):
    long objects starting in one chunk would otherwise make the task read far beyond it.
    """
    if not len(lo):
        return []
    lo = np.asarray(lo)
    key = _chunk_index(lo, bounds)
    order = np.argsort(key, kind="stable")
    groups = np.split(order, np.flatnonzero(np.diff(key[order])) + 1)
    out = []
    chunk_voxels = np.prod([np.max(np.diff(b)) for b in bounds])
    for g in groups:
        if hi is None:
            out.extend(g[i:i + limit] for i in range(0, len(g), limit))
            continue
        hi_ = np.asarray(hi)
        current, blo, bhi = [], None, None
        for i in g:
            nlo = lo[i] if blo is None else np.minimum(blo, lo[i])
            nhi = hi_[i] if bhi is None else np.maximum(bhi, hi_[i])
            if current and (np.prod(nhi - nlo) > 2 * chunk_voxels or len(current) >= limit):
                out.append(np.array(current))
                current, nlo, nhi = [], lo[i], hi_[i]
            current.append(i)
            blo, bhi = nlo, nhi
        out.append(np.array(current))
    return out


@dataclasses.dataclass(frozen=True)
class _Boxes:
    """A batch of objects as arrays: ids (k,), box corners lo and hi (k, 3), hi exclusive.

    One pickle per batch instead of a tuple per object: distributed walks every nested tuple
    of a task's arguments, which took 13 s on the client for the 586k voids of 1000³.
    Iterating gives ``(id, (lo, hi))``.
    """

    ids: np.ndarray
    lo: np.ndarray
    hi: np.ndarray

    @classmethod
    def take(cls, ids, lo, hi, rows):
        """The objects ``rows`` of the arrays ``ids``, ``lo``, ``hi``.

        Arrays, not lists: converting a list of all objects for every batch made the
        submission quadratic in the number of objects (4.7M voids at 2000³).
        """
        for name, arr in (("ids", ids), ("lo", lo), ("hi", hi)):
            if not isinstance(arr, np.ndarray):
                raise TypeError(f"_Boxes.take: {name} must be an array, not {type(arr)}")
        return cls(ids[rows].astype(np.int64, copy=False), lo[rows], hi[rows])

    def __iter__(self):
        return zip(self.ids.tolist(), zip(self.lo, self.hi, strict=True), strict=True)

    def union(self):
        """The bounding box (lo, hi) of the batch."""
        return _union((self.lo, self.hi))


class _Window:
    """A crop that answers global indices (``shape`` is the whole volume's), for S5 g."""

    def __init__(self, crop, lo, shape):
        self.crop, self.lo, self.shape = crop, np.asarray(lo), tuple(shape)

    def __getitem__(self, index):
        return self.crop[tuple(np.asarray(index) - self.lo)]


# ----------------------------------------------------------------------------- per-object tasks

def _fragments_task(args):
    """S5 a–d and the overlap merge of S5 e on a batch of fibre components.

    As :func:`features.detect_fibres` and :func:`features._merge_overlaps` (which works within
    one component, so here). The fragments' voxels go to the batch's file ``path`` (one
    (n, 3) float64 array, the fragments one after another); the client gets the rows of
    :class:`_FragmentTable`: what S5 e's stitch and the free ends read, not the voxels
    (≈ 1.7 GB of skeleton points held on the client at 2000³ otherwise).

    Returns:
        ``(columns, clusters, merges)``: ``columns`` the dict of :meth:`_FragmentTable.columns`
        for this batch's fragments (components in the batch's order, each component's
        fragments in the in-memory order).
    """
    comp_path, grey_path, items, params, d_f, path = args
    lo, hi = items.union()
    comp = _read(comp_path, lo, hi)
    grey = None if grey_path is None else _read(grey_path, lo, hi)
    frags, clusters, merges = [], 0, 0
    for c, (blo, bhi) in items:
        local = _slices(np.asarray(blo) - lo, np.asarray(bhi) - lo)
        crop = comp[local] == c
        g = None if grey is None else grey[local]
        segs, cluster = features._component_fragments(crop, g, params, d_f)
        offset = np.asarray(blo)
        if not segs:
            segs = [features.axis_points(np.argwhere(crop))]
        # each fragment's axis here, not on the client (11 s of serial work at 1000³)
        merged, m = features._merge_overlaps([features.Fragment(s + offset, c) for s in segs],
                                             params, d_f)
        frags.extend(merged)
        clusters += bool(cluster)
        merges += m
    sizes = np.array([len(f.coords) for f in frags], np.int64)
    stop = np.cumsum(sizes)
    np.save(path, np.vstack([np.asarray(f.coords, float) for f in frags]))
    return _FragmentTable.columns(frags, stop - sizes, stop), clusters, merges


class _FragmentTable:
    """The fragments of S5 as arrays on the client (what S5 e–g read), their voxels on disk.

    ``table[i]`` is a view with the attributes of :class:`features.Fragment` that
    :func:`features._stitch`, :func:`features.fibre_chains` and the free ends read
    (``component``, ``centre``, ``direction``, ``ends``, ``outward``), not ``coords``: those
    are rows ``start[i]:stop[i]`` of the part file ``part[i]`` (:func:`_part_path`).
    """

    NAMES = ("component", "centre", "direction", "ends", "part", "start", "stop")

    def __init__(self, **columns):
        for name in self.NAMES:
            setattr(self, name, columns[name])

    @staticmethod
    def columns(frags, start, stop):
        """The columns of a list of :class:`features.Fragment` (``part``: by concatenate)."""
        n = len(frags)
        return {"component": np.array([f.component for f in frags], np.int64),
                "centre": np.array([f.centre for f in frags], float).reshape(n, 3),
                "direction": np.array([f.direction for f in frags], float).reshape(n, 3),
                "ends": np.array([f.ends for f in frags], float).reshape(n, 2, 3),
                "part": np.full(n, -1, np.int64),
                "start": np.asarray(start, np.int64), "stop": np.asarray(stop, np.int64)}

    @classmethod
    def concatenate(cls, parts):
        """One table from ``[(part index, columns)]``, ordered by component (stable)."""
        cols = {name: np.concatenate([c[name] if name != "part" else np.full(len(c["start"]), k)
                                      for k, c in parts])
                for name in cls.NAMES} if parts else cls.columns([], [], [])
        order = np.argsort(cols["component"], kind="stable")
        return cls(**{name: arr[order] for name, arr in cols.items()})

    def __len__(self):
        return len(self.component)

    def __getitem__(self, i):
        return _FragmentView(self, int(i))

    def __iter__(self):
        return (self[i] for i in range(len(self)))


class _FragmentView:
    """Row ``i`` of a :class:`_FragmentTable`, read as a :class:`features.Fragment`."""

    __slots__ = ("centre", "component", "direction", "ends")

    def __init__(self, table, i):
        self.component = int(table.component[i])
        self.centre, self.direction, self.ends = table.centre[i], table.direction[i], table.ends[i]

    def outward(self, end):
        """As :meth:`features.Fragment.outward`."""
        return -self.direction if end == 0 else self.direction


@dataclasses.dataclass(frozen=True)
class _Coords:
    """A fragment's voxels for :func:`features.chain_fibres` (it reads ``coords`` only)."""

    coords: np.ndarray


def _part_path(folder, kind, k):
    """The scratch file of part ``k`` of the S5 fragments (``kind`` "fragments") or ends."""
    return os.path.join(str(folder), f"s5_{kind}_{int(k):06d}.npy")


class _Parts:
    """Rows of the S5 part files, each file opened (memory-mapped) once."""

    def __init__(self, folder, kind):
        self.folder, self.kind, self.open = folder, kind, {}

    def rows(self, k, start, stop):
        k = int(k)
        if k not in self.open:
            self.open[k] = np.load(_part_path(self.folder, self.kind, k), mmap_mode="r")
        return np.array(self.open[k][start:stop])


CHAIN_BATCH = 2048
"""Chains per task of S5 f–g (:func:`_chain_task`)."""


def _chain_jobs(table, chains, extended, params, d_f, folder, shape, bounds):
    """The chains of :func:`features.fibre_chains` in batches, each with what it needs.

    A batch holds consecutive chains (so the fibres keep :func:`features.chain_fibres`'s
    order), the file rows of their fragments, their joined ends and gap fills, the S5 g end
    point and file rows of each free end, and the index of its first fibre.
    ``extended`` is ``(end (2n, 3), part, start, stop (2n,))`` by key ``2·fragment + end``.
    """
    groups, used_ends, fills = chains
    roots = list(groups)
    end, epart, estart, estop = extended
    for a in range(0, len(roots), CHAIN_BATCH):
        sub = {r: groups[r] for r in roots[a:a + CHAIN_BATCH]}
        members = np.array([i for m in sub.values() for i in m], np.int64)
        keys = np.concatenate([2 * members, 2 * members + 1])
        used = {int(x) for x in keys if int(x) in used_ends}
        free = np.array(sorted(set(keys.tolist()) - used), np.int64)
        frag_rows = {int(i): (int(table.part[i]), int(table.start[i]), int(table.stop[i]))
                     for i in members}
        ext_rows = {int(x): (end[x], int(epart[x]), int(estart[x]), int(estop[x]))
                    for x in free}
        yield ((sub, used, {r: fills[r] for r in sub if r in fills}), frag_rows, ext_rows,
               params, d_f, str(folder), a, shape, bounds)


def _chain_task(args):
    """S5 f–g of a batch of chains (:func:`features.chain_fibres`) and each fibre's map points.

    Reads its fragments' voxels and free ends' added voxels from the S5 part files, writes
    the fibres' skeleton voxels (rounded, inside the volume, with the 1-based fibre index) as
    S5 h buckets to its own file (:func:`_save_buckets`, merged by :func:`_merge_buckets`),
    and returns ``[(fibre without skeleton, its segments' midpoints)]``
    (:func:`maps.fibre_midpoints`: both split the skeleton, which was 40 s of serial work on
    the client at 1000³).
    """
    chains, frag_rows, ext_rows, params, d_f, folder, first, shape, bounds = args
    frag_parts, end_parts = _Parts(folder, "fragments"), _Parts(folder, "ends")
    fragments = {i: _Coords(frag_parts.rows(*rows)) for i, rows in frag_rows.items()}

    def extend(i, e):
        end, k, start, stop = ext_rows[2 * i + e]
        return end, (end_parts.rows(k, start, stop) if stop > start
                     else np.zeros((0, 3), np.int64))

    fibres = features.chain_fibres(fragments, chains, extend, params, d_f)
    out, skel_q, skel_k = [], [np.zeros((0, 3), np.int64)], [np.zeros(0, np.int64)]
    for k, f in enumerate(fibres, start=first + 1):
        out.append((f, maps.fibre_midpoints(f, params, d_f)))
        q = np.rint(f.skeleton).astype(np.int64)
        q = q[np.all((q >= 0) & (q < np.array(shape)), axis=1)]
        skel_q.append(q), skel_k.append(np.full(len(q), k))
        f.skeleton = None  # on disk (the buckets): ~0.5 GB per 1e9 voxels on the client
    _save_buckets(_part_path(folder, "skeleton", first), np.vstack(skel_q),
                  np.concatenate(skel_k), bounds)
    return out


def _extend_task(args):
    """S5 g for a batch of free ends, on a window of the labels around them.

    Writes the ends' added voxels to the part file ``path`` (one (m, 3) int64 array, the ends
    one after another) and returns ``(keys, end points (k, 3), start, stop)``: the client
    holds four arrays, not a voxel list per end (≈ 1M free ends at 2000³).
    """
    labels_path, keys, pts, outward, cap, shape, path = args
    reach = int(cap) + 2
    lo = np.maximum(np.floor(pts.min(axis=0)).astype(int) - reach, 0)
    hi = np.minimum(np.ceil(pts.max(axis=0)).astype(int) + reach + 1, shape)
    window = _Window(_read(labels_path, lo, hi) == 1, lo, shape)
    ends, added = np.empty((len(keys), 3)), []
    for j, (p, u) in enumerate(zip(pts, outward, strict=True)):
        ends[j], a = features._extend(p, u, window, cap)
        added.append(np.array(a, dtype=np.int64).reshape(-1, 3))
    sizes = np.array([len(a) for a in added], np.int64)
    stop = np.cumsum(sizes)
    np.save(path, np.vstack(added) if added else np.zeros((0, 3), np.int64))
    return keys, ends, stop - sizes, stop


def _finish_task(args):
    """S6 volume, fragment aspect ratio and box of a batch of fibres (``finish_fibres``)."""
    fid_path, items = args
    lo, hi = items.union()
    fid = _read(fid_path, lo, hi)
    out = []
    for k, (blo, bhi) in items:
        local = _slices(np.asarray(blo) - lo, np.asarray(bhi) - lo)
        coords = np.argwhere(fid[local] == k + 1) + np.asarray(blo)
        _, _, lam = features.principal_axis(coords)
        ar = math.sqrt(lam[-1] / lam[0]) if lam[0] > 1e-12 else math.inf
        out.append((k, int(len(coords)), ar, np.column_stack([coords.min(axis=0),
                                                               coords.max(axis=0)])))
    return out


def _tips_task(args):
    """S7 tip regions of a batch of fibres (as :func:`features.tip_regions`, per fibre).

    The voxels of the batch's valid tip regions go to ``out_path`` as int32 rows (x, y, z of
    the voxel, global; the tip's row in this batch), never to the client, which would hold
    every tip's voxels at once (about 1 GB at 1000³, 8 at 2000³). Returns ``(rows, box)``:
    ``(fibre, end, whole, valid)`` per tip, and the box ``(lo, hi)`` of the written voxels
    (None: none written).
    """
    fid_path, labels_path, items, params, shape, out_path = args
    shape = np.asarray(shape)
    los, his = [], []
    for _, whole, ends, bbox in items:
        if whole:
            los.append(bbox[:, 0]), his.append(bbox[:, 1] + 1)
        for e in ends:
            blo, bhi = features.tip_box(e, params.tip_radius, shape)
            los.append(blo), his.append(bhi)
    lo, hi = _union((np.array(los), np.array(his)))
    fid = _read(fid_path, lo, hi)
    lab = _read(labels_path, lo, hi) if params.tip_region == "phase" else None
    out, voxels, local = [], [], []
    for k, whole, ends, bbox in items:
        if whole:
            found = [(np.full(3, np.nan), True,
                      *features.whole_tip(k, bbox, fid, params, shape, lo))]
        else:
            found = [(np.asarray(e, float), False,
                      *features.end_tip(k, e, fid, lab, params, shape, lo)) for e in ends]
        for end, is_whole, valid, flat in found:
            if valid and len(flat):
                voxels.append(flat)
                local.append(np.full(len(flat), len(out), np.int32))
            out.append((k, end, is_whole, valid))
    if not voxels:
        return out, None
    coords = np.column_stack(np.unravel_index(np.concatenate(voxels), shape)).astype(np.int32)
    np.save(out_path, np.column_stack([coords, np.concatenate(local)]))
    return out, (coords.min(axis=0), coords.max(axis=0) + 1)


def _mc_task(args):
    """Marching-cubes area of a batch of voids (as :func:`metrics.component_table`)."""
    vlab_path, items, h = args
    lo, hi = items.union()
    vlab = _read(vlab_path, lo, hi)
    return [(j, metrics.marching_cubes_area(
        vlab[_slices(np.asarray(blo) - lo, np.asarray(bhi) - lo)] == j + 1, spacing=h))
        for j, (blo, bhi) in items]


# ----------------------------------------------------------------------------- per-chunk tasks

def _skeleton_chunk(args):
    """The skeleton voxels of one chunk with their component (S5 h, first pass).

    One row per voxel with the largest fibre index where several fibres meet (as the
    in-memory skeleton's last write), only voxels of a component (label > 0).
    """
    comp_path, skel_path, bounds, chunk = args
    clo = np.array([s.start for s in chunk])
    chi = np.array([s.stop for s in chunk])
    rows = _load_buckets(skel_path, clo, chi, bounds)
    if not len(rows):
        return np.zeros((0, 5), np.int64)
    comp = _read(comp_path, clo, chi)
    q, k = rows[:, :3], rows[:, 3]
    c_of = comp[tuple((q - clo).T)].astype(np.int64)
    keep = c_of > 0
    q, k, c_of = q[keep], k[keep], c_of[keep]
    lin = np.ravel_multi_index(tuple(q.T), [int(b[-1]) for b in bounds])
    order = np.lexsort((k, lin))
    lin = lin[order]
    last = order[np.r_[lin[1:] != lin[:-1], True]] if len(lin) else order
    return np.column_stack([q[last], k[last], c_of[last]])


def _assign_chunk(args):
    """S5 h on one chunk: each component voxel to its nearest skeleton voxel's fibre.

    As :func:`features.assign_fibre_voxels`: the components of one fibre from the lookup
    ``single``, the shared ones by :func:`features.nearest_skeleton_fibre` at the chunk's
    voxels, against the component's whole skeleton (``rows``/``offsets`` of
    :func:`features.skeleton_by_component`).
    """
    comp_path, lut_path, chunk = args
    clo = np.array([s.start for s in chunk])
    chi = np.array([s.stop for s in chunk])
    comp = _read(comp_path, clo, chi)
    single = np.load(lut_path + "_single.npy", mmap_mode="r")
    offsets = np.load(lut_path + "_offsets.npy", mmap_mode="r")
    out = np.asarray(single[comp.ravel()], np.int32).reshape(comp.shape)
    shared = np.asarray(offsets[1:] > offsets[:-1])[comp]
    if not shared.any():
        return chunk, out
    rows = np.load(lut_path + "_rows.npy", mmap_mode="r")
    local = np.argwhere(shared)
    labels = comp[shared]
    order = np.argsort(labels, kind="stable")  # C order kept within a component
    local, labels = local[order], labels[order]
    starts = np.flatnonzero(np.r_[True, labels[1:] != labels[:-1]])
    for a, b in zip(starts, np.r_[starts[1:], len(labels)], strict=True):
        c = int(labels[a])
        fid = features.nearest_skeleton_fibre(local[a:b] + clo,
                                              np.asarray(rows[offsets[c]:offsets[c + 1]]))
        out[tuple(local[a:b].T)] = fid
    return chunk, out


def _halo(chunk, depth, shape):
    lo = np.array([max(s.start - depth, 0) for s in chunk])
    hi = np.array([min(s.stop + depth, n) for s, n in zip(chunk, shape, strict=True)])
    inner = _slices(np.array([s.start for s in chunk]) - lo,
                    np.array([s.stop for s in chunk]) - lo)
    return lo, hi, inner


STRUCTURE_BLOCK = 256
"""Side (voxels) of the blocks S10 works on: whole chunks grouped to about this side. Its halo
of 4(σ + ρ) + 2 = 14 voxels is 81 % of a 128³ chunk's volume and 37 % of a 256³ block's; a
block holds about eight float32 copies of itself (≈ 0.7 GB at 284³)."""


def grouped_chunks(chunks, side):
    """Chunks merged in runs of ``max(1, round(side / first chunk))`` along each axis.

    Args:
        chunks: a dask chunks tuple.
        side: the wanted block side, voxels.

    Returns:
        The coarser chunks tuple (its blocks are unions of whole chunks).
    """
    out = []
    for c in chunks:
        k = max(1, int(round(side / max(int(c[0]), 1))))
        out.append(tuple(int(sum(c[i:i + k])) for i in range(0, len(c), k)))
    return tuple(out)


def _map_halo(engine, func, paths, depth, chunks, args, label):
    """``func(*blocks, chunk, *args)`` for every chunk, each block its chunk plus ``depth``.

    Each task reads its own box (the chunk and its halo, clipped at the volume's faces, as a
    crop of the whole volume is) from the zarr stores at ``paths``: a task holds its box and
    never a neighbour's whole chunk, so memory does not grow with the volume. The stores'
    chunks are smaller than the pipeline's (:func:`storage_chunk`), so a halo costs the
    decoding of a thin shell of small chunks, not of 26 whole neighbours.
    """
    shape = tuple(int(sum(c)) for c in chunks)
    return engine.map(_Halo(func, tuple(map(str, paths)), int(depth), shape, args),
                      _chunk_slices(chunks), label=label)


@dataclasses.dataclass(frozen=True)
class _Halo:
    """Picklable ``chunk -> func(*boxes, chunk, *args)`` for :func:`_map_halo`."""

    func: object
    paths: tuple
    depth: int
    shape: tuple
    args: tuple

    def __call__(self, chunk):
        lo, hi, _ = _halo(chunk, self.depth, self.shape)
        boxes = [_read(p, lo, hi) for p in self.paths]
        return self.func(*boxes, chunk, *self.args)


def _lookup(path, block):
    """``table[block]`` with the table of a .npy file (memory-mapped)."""
    return np.asarray(np.load(path, mmap_mode="r")[block.ravel()]).reshape(block.shape)


def _present(labels):
    """The labels > 0 among ``labels``, sorted (a chunk's share of a per-object table)."""
    u = np.unique(labels)
    return u[u > 0]


def _contacts_chunk(vlab, fid, tips, chunk, tip_index, shape, gap):
    """S8 on one chunk: void labels near the analysed fibres and the valid tips; tips near voids.

    Each as the labels concerned (not a table over every void: the chunks' results together
    are then as large as the voids, not as voids × chunks). Dilation by ``gap`` steps of the
    3×3×3 cube needs a halo of ``gap`` voxels (the blocks carry it); outside the volume the
    masks are empty (scipy's ``border_value = 0``).
    """
    _, _, inner = _halo(chunk, gap, shape)
    v = vlab[inner]
    near_fibre = features.dilate(fid > 0, gap)[inner]
    near_tip = features.dilate(tips > 0, gap)[inner]
    near_void = features.dilate(vlab > 0, gap)[inner]
    t_fibre, t_tip = (_present(v[near]) for near in (near_fibre, near_tip))
    clo = np.array([s.start for s in chunk])
    chi = np.array([s.stop for s in chunk])
    rows = _tip_rows(tip_index, clo, chi)
    hit = near_void[tuple((rows[:, :3] - clo).T)]
    touched = np.unique(rows[hit, 3])
    return t_fibre, t_tip, touched


def _tip_rows(index_path, clo, chi):
    """The tip voxels inside the box [clo, chi): rows (x, y, z, tip id), ids 1-based.

    ``index_path`` (:func:`_save_tip_index`) lists the S7 batch files with the box of their
    voxels and the global id of each batch row; only the files whose box meets this one are
    read.
    """
    index = np.load(index_path)
    lo, hi = index["lo"], index["hi"]
    meet = np.flatnonzero(np.all(lo < chi, axis=1) & np.all(hi > clo, axis=1))
    rows = [np.zeros((0, 4), np.int64)]
    folder = os.path.dirname(index_path)
    for i in meet:
        q = np.load(os.path.join(folder, f"{index['batch'][i]}.npy")).astype(np.int64)
        q = q[np.all((q[:, :3] >= clo) & (q[:, :3] < chi), axis=1)]
        ids = np.load(os.path.join(folder, f"{index['batch'][i]}_ids.npy"))
        q[:, 3] = ids[q[:, 3]]
        rows.append(q)
    return np.vstack(rows)


def _tip_mask_chunk(args):
    """The tip mask of one chunk: a valid tip's id (1-based, the highest where tips overlap).

    Only ``> 0`` is used (the union of the valid tip regions, ``Tips.mask``); which tip a
    voxel belongs to is read from the tip rows themselves (:func:`_tip_rows`).
    """
    index_path, chunk = args
    clo = np.array([s.start for s in chunk])
    chi = np.array([s.stop for s in chunk])
    out = np.zeros(tuple(chi - clo), np.int32)
    rows = _tip_rows(index_path, clo, chi)
    np.maximum.at(out, tuple((rows[:, :3] - clo).T), rows[:, 3].astype(np.int32))
    return chunk, out


def _faces_chunk(vl_halo, labels_halo, chunk, shape):
    """Voxel faces, border contact, voxel-index sums and phase counts on one chunk.

    A face is counted by the chunk that holds the voxel on its low side (or, on the volume's
    low faces, by the chunk there), as :func:`metrics.face_counts` on the zero-padded volume.
    The blocks carry a one-voxel halo; the low one is not used.
    """
    lo, _, inner = _halo(chunk, 1, shape)
    shape = np.asarray(shape)
    clo = np.array([s.start for s in chunk])
    chi = np.array([s.stop for s in chunk])
    vl = vl_halo[tuple(slice(int(a), None) for a in clo - lo)]
    pad = [(1 if clo[a] == 0 else 0, 1 if chi[a] == shape[a] else 0) for a in range(3)]
    lab = np.pad(vl, pad)
    pairs = []
    # the chunk's voxels inside the padded array
    start = np.array([p[0] for p in pad])
    stop = start + (chi - clo)
    for axis in range(3):
        sel = [slice(int(a), int(b)) for a, b in zip(start, stop, strict=True)]
        first = slice(int(start[axis] - pad[axis][0]), int(stop[axis]))
        a_sel = list(sel)
        b_sel = list(sel)
        a_sel[axis] = first
        b_sel[axis] = slice(first.start + 1, first.stop + 1)
        a, b = lab[tuple(a_sel)], lab[tuple(b_sel)]
        diff = a != b
        pairs += [a[diff].ravel(), b[diff].ravel()]
    ids, counts = np.unique(np.concatenate(pairs), return_counts=True)
    faces = (ids[ids > 0], counts[ids > 0])
    own = vl[_slices(np.zeros(3, int), chi - clo)]
    border = []
    for axis in range(3):
        if clo[axis] == 0:
            border.append(np.take(own, 0, axis=axis).ravel())
        if chi[axis] == shape[axis]:
            border.append(np.take(own, -1, axis=axis).ravel())
    border = _present(np.concatenate(border)) if border else np.zeros(0, own.dtype)
    flat = own.ravel()
    nz = np.flatnonzero(flat)
    where = np.unravel_index(nz, own.shape)
    ids, inverse = np.unique(flat[nz], return_inverse=True)
    sums = (ids, np.column_stack([np.bincount(inverse, weights=where[a] + clo[a],
                                              minlength=ids.size) for a in range(3)]))
    phases = np.bincount(labels_halo[inner].ravel(), minlength=3)[:3]
    return faces, border, sums, phases


def _structure_halo(sigma, rho):
    """Halo of the structure tensor: both Gaussians' reach and the gradient's voxel.

    scipy truncates a Gaussian at 4σ; as the in-memory slabs
    (:func:`metrics.structure_tensor_orientation`).
    """
    return int(math.ceil(4.0 * (sigma + rho))) + 2


def _structure_chunk(lab, grey, chunk, shape, sigma, rho):
    """The structure-tensor orientation sum of one chunk (as the in-memory slabs)."""
    _, _, inner = _halo(chunk, _structure_halo(sigma, rho), shape)
    image = grey if grey is not None else (lab == 1)
    return metrics.structure_orientation_sum(image, lab[inner] == 1, inner, sigma, rho)


def _structure_labels_chunk(lab, chunk, shape, sigma, rho):
    """:func:`_structure_chunk` of a label volume without grey values (the fibre indicator)."""
    return _structure_chunk(lab, None, chunk, shape, sigma, rho)


# ----------------------------------------------------------------------------- the pipeline

def storage_chunk(side, *, most=32):
    """The zarr chunk side of an intermediate store.

    The largest divisor of the pipeline's chunk side ``side`` that is at most ``most``, so
    that no two pipeline chunks write one zarr chunk, and a crop or a halo decodes little
    beyond itself.
    """
    side = int(side)
    for k in range(-(-side // most), side + 1):
        if side % k == 0:
            return side // k
    return 1


def _storage(chunks):
    return tuple(storage_chunk(c) for c in chunks)


def _store(engine, darr, path, label):
    """:meth:`Engine.store` into zarr chunks of :func:`storage_chunk` (lazily re-read)."""
    return engine.store(darr, path, label=label,
                        zarr_chunks=_storage(c[0] for c in darr.chunks))


def _write_chunks(engine, path, shape, chunks, dtype, tasks, func, label):
    """Create a zarr array and fill it chunk by chunk from ``func(task) -> (slices, block)``."""
    import zarr

    zarr.open(str(path), mode="w-", shape=tuple(shape), chunks=_storage(chunks), dtype=dtype)
    engine.map(_Writer(str(path), func), tasks, label=label)
    return str(path)


def _save_buckets(path, coords, values, bounds):
    """Rows (coords (n, 3) int, values (n,) int) sorted by chunk, with per-chunk offsets."""
    coords = np.asarray(coords, np.int64).reshape(-1, 3)
    values = np.asarray(values, np.int64).reshape(-1)
    key = _chunk_index(coords, bounds) if len(coords) else np.zeros(0, np.int64)
    order = np.argsort(key, kind="stable")
    n_chunks = int(np.prod([len(b) - 1 for b in bounds]))
    offsets = np.searchsorted(key[order], np.arange(n_chunks + 1))
    np.save(path, np.column_stack([coords[order], values[order]]))
    np.save(path.replace(".npy", "_offsets.npy"), offsets)
    return path


def _merge_buckets(path, parts, bounds):
    """One bucket file (:func:`_save_buckets`) from several, rows of each chunk in part order.

    Streamed chunk by chunk into a memory-mapped file; the parts are removed.
    """
    n_chunks = int(np.prod([len(b) - 1 for b in bounds]))
    opened = [(np.load(p, mmap_mode="r"), np.load(p.replace(".npy", "_offsets.npy")))
              for p in parts]
    total = sum(len(d) for d, _ in opened)
    # (an empty memory map cannot be made)
    out = (np.lib.format.open_memmap(path, mode="w+", dtype=np.int64, shape=(total, 4))
           if total else np.zeros((0, 4), np.int64))
    offsets = np.zeros(n_chunks + 1, np.int64)
    row = 0
    for key in range(n_chunks):
        for data, off in opened:
            block = data[off[key]:off[key + 1]]
            out[row:row + len(block)] = block
            row += len(block)
        offsets[key + 1] = row
    if total:
        out.flush()
    else:
        np.save(path, out)
    del out, opened
    np.save(path.replace(".npy", "_offsets.npy"), offsets)
    for p in parts:
        os.remove(p), os.remove(p.replace(".npy", "_offsets.npy"))
    return path


def _load_buckets(path, lo, hi, bounds):
    """The rows of :func:`_save_buckets` inside the box [lo, hi)."""
    data = np.load(path, mmap_mode="r")
    offsets = np.load(path.replace(".npy", "_offsets.npy"))
    ranges = [np.arange(np.searchsorted(b[1:], a, side="right"),
                        np.searchsorted(b[1:], c - 1, side="right") + 1)
              for b, a, c in zip(bounds, lo, hi, strict=True)]
    dims = [len(b) - 1 for b in bounds]
    keys = np.ravel_multi_index(np.meshgrid(*ranges, indexing="ij"), dims).ravel()
    rows = [np.asarray(data[offsets[k]:offsets[k + 1]]) for k in np.sort(keys)]
    rows = np.vstack(rows) if rows else np.zeros((0, 4), np.int64)
    inside = np.all((rows[:, :3] >= lo) & (rows[:, :3] < hi), axis=1)
    return rows[inside]


@dataclasses.dataclass(frozen=True)
class _Writer:
    """Picklable ``task -> write func(task)'s block into its chunk`` (one chunk per task)."""

    path: str
    func: object

    def __call__(self, task):
        import zarr

        chunk, block = self.func(task)
        zarr.open(str(self.path), mode="r+")[chunk] = block


def characterise_chunked(labels, *, spacing, scratch, axes="zyx", params=None, grey=None,
                         engine=None):
    """Characterise a segmented volume chunk by chunk (S4–S10), as :func:`analysis.characterise`.

    Args:
        labels: dask array (P, M, N) of labels 0 matrix / 1 fibre / 2 void (any integer type),
            or a numpy array (wrapped with 64³ chunks).
        spacing: voxel size, m.
        scratch: a folder for the zarr intermediates (created if missing; the caller removes
            it, e.g. the run's scratch).
        axes: array-axes mapping (see :mod:`fenicsvoid.microct.io`).
        params: :class:`PipelineParameters` (defaults if None).
        grey: optional dask/numpy grey volume of the same shape and chunks (needed for
            ``fibre_intensity = "grey"`` and the structure tensor of grey data).
        engine: :class:`fenicsvoid.microct.compute.Engine` (default: the synchronous
            scheduler).

    Returns:
        :class:`ChunkedCharacterisation`.

    Raises:
        ValueError: bad labels, spacing or axes.
    """
    import dask.array as da

    from fenicsvoid.microct.compute import Engine

    h = check_spacing(spacing)
    parse_axes(axes)
    params = params or PipelineParameters()
    engine = engine or Engine()
    if not isinstance(labels, da.Array):
        labels = da.from_array(np.asarray(labels), chunks=64)
    if labels.ndim != 3:
        raise ValueError(f"labels: expected a 3-D array (P, M, N), found shape {labels.shape}")
    if not np.issubdtype(labels.dtype, np.integer):
        raise ValueError("labels: expected integer labels 0 (matrix), 1 (fibre), 2 (void)")
    os.makedirs(scratch, exist_ok=True)
    store = {name: os.path.join(str(scratch), f"{name}.zarr")
             for name in ("labels", "grey", "fibre_component", "fibre_id", "void_label",
                          "tips")}
    shape = tuple(int(s) for s in labels.shape)
    chunks = tuple(int(c[0]) for c in labels.chunks)
    lab = _store(engine, labels.astype(np.uint8), store["labels"], "S3 labels")
    lo_hi = engine.compute(lab.min(), lab.max())
    if lo_hi[0] < 0 or lo_hi[1] > 2:
        raise ValueError("labels: expected integer labels 0 (matrix), 1 (fibre), 2 (void)")
    grey_path = None
    if grey is not None:
        if not isinstance(grey, da.Array):
            grey = da.from_array(np.asarray(grey), chunks=lab.chunks)
        _store(engine, grey.rechunk(lab.chunks), store["grey"], "grey")
        grey_path = store["grey"]
    bounds = [np.concatenate([[0], np.cumsum(c)]) for c in lab.chunks]
    tasks_chunks = _chunk_slices(lab.chunks)
    d_f = params.fibre_diameter_voxels(h)

    # S4: fibre components across chunks, their sizes and boxes
    comp, n, sizes, c_lo, c_hi = blockwise.label_boxes(lab == 1,
                                                       connectivity=params.connectivity,
                                                       compute=engine.compute)
    comp = _store(engine, comp.astype(np.int32), store["fibre_component"],
                  "S4 fibre components")
    comps = np.flatnonzero((sizes[1:] > 0) & (sizes[1:] >= params.min_fibre_voxels)) + 1
    box_lo, box_hi = c_lo[comps - 1], c_hi[comps - 1]
    del sizes, c_lo, c_hi

    # S5 a–d and the overlap merge per component; voxels to part files, the table here
    batches = _batches(box_lo, bounds, box_hi)
    results = engine.map(_fragments_task, [
        (store["fibre_component"], grey_path if params.fibre_intensity == "grey" else None,
         _Boxes.take(comps, box_lo, box_hi, b), params, d_f,
         _part_path(scratch, "fragments", k)) for k, b in enumerate(batches)],
        label="S5 fibre fragments")
    table = _FragmentTable.concatenate([(k, cols) for k, (cols, _, _) in enumerate(results)])
    clusters = sum(r[1] for r in results)
    merges = sum(r[2] for r in results)
    n_fragment_parts = len(batches)
    del results, batches

    # S5 e on the client: stitch (across components, hence chunks)
    parent, joins, find = features._stitch(table, params, d_f)
    chains = features.fibre_chains(table, joins, find)
    del parent

    # S5 g: extension of every free end, batched by the chunk of the end point
    cap = params.extension_cap * d_f
    free = np.array(features.free_ends(chains), np.int64).reshape(-1, 2)
    keys = 2 * free[:, 0] + free[:, 1]
    ends_pts = table.ends[free[:, 0], free[:, 1]]
    outward = np.where(free[:, 1:] == 0, -1.0, 1.0) * table.direction[free[:, 0]]
    corner = np.clip(np.floor(ends_pts).astype(int), 0, np.array(shape) - 1)
    ext_batches = _batches(corner, bounds)
    ext = engine.map(_extend_task, [
        (store["labels"], keys[b], ends_pts[b], outward[b], cap, shape,
         _part_path(scratch, "ends", k)) for k, b in enumerate(ext_batches)],
        label="S5 end extension")
    n_end_parts, n2 = len(ext_batches), 2 * len(table)
    extended = (np.full((n2, 3), np.nan), np.full(n2, -1, np.int64), np.zeros(n2, np.int64),
                np.zeros(n2, np.int64))
    for k, (kk, end, start, stop) in enumerate(ext):
        extended[0][kk], extended[1][kk] = end, k
        extended[2][kk], extended[3][kk] = start, stop
    del ext, ext_batches, free, keys, ends_pts, outward, corner
    chained = engine.map(_chain_task, list(_chain_jobs(table, chains, extended, params, d_f,
                                                       scratch, shape, bounds)),
                         label="S5 fibre chains")
    fibres = [f for batch in chained for f, _ in batch]
    midpoints = [m for batch in chained for _, m in batch]
    del chained, extended, chains, table
    for kind, count in (("fragments", n_fragment_parts), ("ends", n_end_parts)):
        for k in range(count):
            os.remove(_part_path(scratch, kind, k))

    # S5 h: fibre_id chunk by chunk
    skel_path = _merge_buckets(os.path.join(str(scratch), "skeleton.npy"),
                               [_part_path(scratch, "skeleton", a)
                                for a in range(0, len(fibres), CHAIN_BATCH)], bounds)
    met = engine.map(_skeleton_chunk, [(store["fibre_component"], skel_path, bounds, ch)
                                       for ch in tasks_chunks], label="S5 skeleton components")
    met = np.vstack(met) if met else np.zeros((0, 5), np.int64)
    single, _ = features.fibres_of_components(met[:, 4], met[:, 3], n)
    rows, offsets = features.skeleton_by_component(met[:, :3], met[:, 3], met[:, 4])
    offsets = np.concatenate([offsets, np.full(n + 2 - len(offsets), offsets[-1])])
    lut_path = os.path.join(str(scratch), "skeleton_components")
    for name, arr in (("single", single), ("offsets", offsets), ("rows", rows)):
        np.save(f"{lut_path}_{name}.npy", arr)
    del met, rows
    _write_chunks(engine, store["fibre_id"], shape, chunks, np.int32,
                  [(store["fibre_component"], lut_path, ch) for ch in tasks_chunks],
                  _assign_chunk, "S5 fibre voxels")

    # S6: each fibre's volume, fragment aspect ratio and box (boxes from per-chunk extremes)
    nf = len(fibres)
    if nf:
        fid = da.from_zarr(store["fibre_id"], chunks=lab.chunks)
        fsizes, flo, fhi = blockwise.boxes(fid, nf, compute=engine.compute)
        present = fsizes[1:] > 0
        have = np.flatnonzero(present)
        flo, fhi = flo[have], fhi[have]
        fin = engine.map(_finish_task, [
            (store["fibre_id"], _Boxes.take(have, flo, fhi, b))
            for b in _batches(flo, bounds, fhi)], label="S6 fibre volumes")
        for batch in fin:
            for k, voxels, ar, bbox in batch:
                fibres[k].voxels = voxels
                fibres[k].fragment_aspect_ratio = ar
                fibres[k].bbox = bbox
        for k in range(nf):
            if not present[k]:
                fibres[k].voxels = 0
                fibres[k].fragment_aspect_ratio = math.nan

    # S7: tip regions, per fibre in fibre order
    tip_items = []
    for k, f in enumerate(fibres):
        if f.voxels == 0:
            continue
        whole = f.fragment_aspect_ratio < params.aspect_ratio_min
        tip_items.append((k, whole, f.ends if not whole else np.zeros((0, 3)), f.bbox))
    t_lo = np.array([it[3][:, 0] for it in tip_items], int).reshape(-1, 3)
    tip_dir = os.path.join(str(scratch), "tips")
    os.makedirs(tip_dir, exist_ok=True)
    tip_batches = _batches(t_lo, bounds)
    tip_res = engine.map(_tips_task, [
        (store["fibre_id"], store["labels"], [tip_items[j] for j in b], params, shape,
         os.path.join(tip_dir, f"{i}.npy")) for i, b in enumerate(tip_batches)],
        label="S7 tip regions")
    order = {it[0]: i for i, it in enumerate(tip_items)}
    per_fibre = {}
    boxes = {}  # batch → box of its valid tip voxels
    for i, (batch, box) in enumerate(tip_res):
        for j, row in enumerate(batch):
            per_fibre.setdefault(row[0], []).append((row, i, j))
        if box is not None:
            boxes[i] = box
    rows = [r for k in sorted(per_fibre, key=order.get) for r in per_fibre[k]]
    tip_fibre = np.array([r[0] for r, _, _ in rows], int)
    tip_whole = np.array([r[2] for r, _, _ in rows], bool)
    tip_valid = np.array([r[3] for r, _, _ in rows], bool)
    n_tips = len(rows)
    # the global id (1-based, fibre order) of every batch row, for the batch files' readers
    ids = {i: np.zeros(len(tip_res[i][0]), np.int64) for i in boxes}
    for t, (_, i, j) in enumerate(rows):
        if i in ids:
            ids[i][j] = t + 1
    for i, a in ids.items():
        np.save(os.path.join(tip_dir, f"{i}_ids.npy"), a)
    tip_index = os.path.join(tip_dir, "index.npz")
    batch_ids = np.array(sorted(boxes), np.int64)
    np.savez(tip_index, batch=batch_ids,
             lo=np.array([boxes[i][0] for i in batch_ids], np.int64).reshape(-1, 3),
             hi=np.array([boxes[i][1] for i in batch_ids], np.int64).reshape(-1, 3))
    del tip_res, per_fibre, rows, tip_items, order, tip_batches, ids, boxes
    _write_chunks(engine, store["tips"], shape, chunks, np.int32,
                  [(tip_index, ch) for ch in tasks_chunks], _tip_mask_chunk, "S7 tip mask")

    # S8: void components (min_void_voxels), contacts
    vlab, nv, vsizes, vlo, vhi = blockwise.label_boxes(lab == 2,
                                                       connectivity=params.connectivity,
                                                       compute=engine.compute)
    if params.min_void_voxels > 1 and nv:
        keep = vsizes >= params.min_void_voxels
        keep[0] = False
        remap = np.zeros(nv + 1, np.int32)
        remap[keep] = np.arange(1, keep.sum() + 1)
        remap_path = os.path.join(str(scratch), "void_remap.npy")
        np.save(remap_path, remap)  # read by each block, not copied into every task
        vlab = vlab.map_blocks(functools.partial(_lookup, remap_path), dtype=np.int32)
        kept = keep[1:]
        vsizes = np.concatenate([[vsizes[0] + vsizes[1:][~kept].sum()], vsizes[1:][kept]])
        vlo, vhi = vlo[kept], vhi[kept]
        nv = int(keep.sum())
    vlab = _store(engine, vlab.astype(np.int32), store["void_label"], "S8 void components")
    contacts = _map_halo(engine, _contacts_chunk,
                         [store["void_label"], store["fibre_id"], store["tips"]],
                         params.contact_gap, lab.chunks,
                         (tip_index, shape, params.contact_gap), "S8 contacts")
    touches_fibre = np.zeros(nv, bool)
    touches_tip = np.zeros(nv, bool)
    tip_touched = np.zeros(n_tips, bool)
    for t_f, t_t, touched in contacts:
        touches_fibre[t_f - 1] = True
        touches_tip[t_t - 1] = True
        tip_touched[touched[touched > 0] - 1] = True
    tip_touched &= tip_valid
    category = np.where(touches_tip, 1, np.where(touches_fibre, 2, 0))

    # S9: the void table (faces, border contact, centroids, phase counts), chunk by chunk
    parts = _map_halo(engine, _faces_chunk, [store["void_label"], store["labels"]], 1,
                      lab.chunks, (shape,), "S9 void faces")
    faces = np.zeros(nv + 1, np.int64)
    border = np.zeros(nv + 1, bool)
    sums = np.zeros((nv + 1, 3))
    for (f_ids, f_counts), b_ids, (s_ids, s_vals), _ in parts:  # in chunk order
        np.add.at(faces, f_ids, f_counts)
        border[b_ids] = True
        np.add.at(sums, s_ids, s_vals)
    faces, border, sums = faces[1:], border[1:], sums[1:]
    phase_voxels = sum(p[3] for p in parts)
    del parts, contacts
    voxels = np.asarray(vsizes[1:nv + 1], np.int64)
    centroid = sums / np.maximum(voxels, 1)[:, None] if nv else np.zeros((0, 3))
    volume = voxels * h ** 3
    area = faces * h ** 2
    mc = np.full(nv, np.nan)
    if params.sphericity_mc and nv:
        have = np.flatnonzero(vsizes[1:nv + 1] > 0)
        vlo, vhi = vlo[have], vhi[have]
        res = engine.map(_mc_task, [
            (store["void_label"], _Boxes.take(have, vlo, vhi, b), h)
            for b in _batches(vlo, bounds, vhi)], label="S9 void surfaces")
        for batch in res:
            for j, a in batch:
                mc[j] = a
        mc = metrics.sphericity(volume, mc)
    comp_table = {"voxels": voxels, "volume": volume, "faces": faces, "area": area,
                  "equivalent_diameter": metrics.equivalent_diameter(volume),
                  "sphericity": metrics.sphericity(volume, area) if nv else np.zeros(0),
                  "sphericity_mc": mc, "touches_border": border,
                  "category": category, "touches_fibre": touches_fibre,
                  "touches_tip": touches_tip}

    # S10 tables, as analysis._tables
    fibre_tab, segments = analysis.fibre_tables(fibres, tip_fibre, tip_touched, h, axes)
    tables = {"phase_voxels": phase_voxels, "voxel_volume": h ** 3, "voids": comp_table,
              "fibres": fibre_tab, "segments": segments,
              "tips": {"count": int(tip_fibre.size), "valid": int(tip_valid.sum()),
                       "touched": int(tip_touched.sum()), "whole": int(tip_whole.sum())},
              "clusters": int(clusters), "stitches": len(joins), "merges": int(merges)}
    n_fibre = int(phase_voxels[1])
    if params.structure_rho > 0 and n_fibre:
        halo = _structure_halo(params.structure_sigma, params.structure_rho)
        paths = [store["labels"]] + ([grey_path] if grey_path else [])
        func = _structure_chunk if grey_path else _structure_labels_chunk
        acc = _map_halo(engine, func, paths, halo, grouped_chunks(lab.chunks, STRUCTURE_BLOCK),
                        (shape, params.structure_sigma, params.structure_rho),
                        "S10 structure tensor")
        total = sum(a for a, _ in acc)
        count = sum(c for _, c in acc)
        a_st = total / count if count else np.full((3, 3), np.nan)
        tables["structure"] = {"tensor_sum": index_to_physical(a_st, axes, order=2) * n_fibre,
                               "voxels": n_fibre}
    mids = [m for f, fm in zip(fibres, midpoints, strict=True) if f.voxels > 0 for m in fm]
    return ChunkedCharacterisation(tables, h, axes, params, shape, store, centroid,
                                   np.array(mids, float).reshape(-1, 3), fibres)
