# SPDX-License-Identifier: MIT
"""The microct scene on a whole bead: S0–S11 chunk by chunk on dask, with maps across the bead.

``[compute] engine = "dask"`` (or ``"auto"`` for a volume larger than memory,
:func:`fenicsvoid.microct.case.engine`) runs the scene here instead of in memory:

* S0 the volume read lazily (:func:`fenicsvoid.microct.lazy.open_volume`; a synthetic bead is
  generated in memory and chunked), rechunked to cubes of ``[compute] chunk`` (0: the reader's
  rule);
* S1 the median filters and S3 the segmentation on the global histogram
  (:mod:`fenicsvoid.microct.blockwise`: the same thresholds as the whole volume in memory);
* S4–S10 on the whole volume (:func:`fenicsvoid.microct.outofcore.characterise_chunked`): the
  contract keys of the summary are the whole volume's;
* ``[maps] block > 0``: the maps of :mod:`fenicsvoid.microct.maps` over the whole volume, the
  representative block size over ``[maps] sizes``, and with ``[maps] roi_size > 0`` the ROIs
  I–IV picked by position, each characterised in memory as the in-memory scene characterises
  its ROIs (``rois``, ``rve``: the sub-volume study of spec 03 §8.7–8.8, and the hand-over
  folders for the ``rve`` scene).

The intermediates (zarr stores of the labels, components, ``fibre_id``, void labels; the
workers' spill) live in a folder of the run's scratch, removed when the results are computed
and on every exit. Progress: one line per stage and a bar over its chunks (``[compute]
progress``); the wall time of each stage is in ``compute.stage_times``.
"""

import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

__all__ = ["compute_scene", "default_sizes"]


def default_sizes(block, shape):
    """Block sides of the representative-size study: block·2^k, k = −2…2, in [8, min(shape)/2]."""
    out = [int(block * 2.0 ** k) for k in range(-2, 3)]
    return sorted({s for s in out if 8 <= s <= min(shape) // 2} | {int(block)})


def _open(case, chunk, work, engine):
    """The grey (or None) and label (or None) volumes as dask arrays, spacing, axes, bead."""
    import dask.array as da

    from fenicsvoid.microct import bead as mbead
    from fenicsvoid.microct import case as mcase
    from fenicsvoid.microct import lazy, synthetic

    vt = case.volume
    if case.bead.shape is not None:
        params = mbead.BeadScaleParameters(**{
            f: getattr(case.bead, f) for f in mbead.BeadScaleParameters.__dataclass_fields__})
        dst = work / "bead.zarr"
        mbead.write_bead(params, dst, client=engine.client, progress=engine.progress)
        grey = da.from_zarr(str(dst), component="grey")
        side = chunk or params.chunk
        grey = grey.rechunk(tuple(min(side, s) for s in grey.shape))
        return grey, None, params.voxel_size, params.axes, ("bead", params, dst)
    if not vt.path:
        params = case.synthetic
        bead = synthetic.synthetic_bead(synthetic.BeadParameters(
            **{f: getattr(params, f) for f in synthetic.BeadParameters.__dataclass_fields__}))
        side = chunk or lazy.choose_chunks(bead.grey.shape, bead.grey.dtype)
        return (da.from_array(bead.grey, chunks=side), None, params.voxel_size, params.axes,
                bead)
    arr, info = lazy.open_volume(mcase.volume_path(case), shape=vt.shape,
                                 dtype=vt.dtype or None, byte_order=vt.byte_order,
                                 offset=vt.offset, axes=vt.axes, content=vt.content,
                                 dataset=vt.dataset)
    cubes = (chunk,) * 3 if chunk else lazy.choose_chunks(info.shape, info.dtype)
    arr = arr.rechunk(tuple(min(c, s) for c, s in zip(cubes, info.shape, strict=True)))
    if vt.content == "labels":
        return None, arr, vt.voxel_size, vt.axes, None
    return arr, None, vt.voxel_size, vt.axes, None


class _Stages:
    """Wall time per stage, and one console line per stage."""

    def __init__(self, progress):
        self.progress, self.times, self._t = progress, {}, None

    def start(self, name):
        if self.progress:
            print(f"fenicsvoid: microct {name}", flush=True)
        self._name, self._t = name, time.perf_counter()

    def stop(self):
        self.times[self._name] = time.perf_counter() - self._t


def compute_scene(case, scratch=None):
    """The scene's results on the dask engine (rank 0): ``(results, notes, data for the files)``.

    Args:
        case: a microct :class:`fenicsvoid.cases.Case`.
        scratch: the run's scratch folder (None: a private temporary folder).

    Returns:
        ``(res, notes, data)``: the summary's results, notes, and what ``_write`` needs.
    """
    work = Path(tempfile.mkdtemp(prefix="microct.", dir=scratch))
    try:
        return _compute(case, work)
    finally:
        shutil.rmtree(work, ignore_errors=True)


def _compute(case, work):
    import dask.array as da
    import zarr

    from fenicsvoid.microct import blockwise, maps, outofcore, scene
    from fenicsvoid.microct import compute as cmp

    c, params, mt = case.compute, case.segmentation, case.maps
    stages = _Stages(c.progress)
    notes = []
    engine = cmp.Engine(workers=c.workers, threads_per_worker=c.threads_per_worker,
                        memory_limit=c.memory_limit, scheduler=c.scheduler,
                        local_directory=str(work / "dask"), progress=c.progress)
    with engine:
        if c.progress:
            print(f"fenicsvoid: microct on {engine.description}", flush=True)
        stages.start("S0 volume")
        grey, labels, h, axes, bead = _open(case, c.chunk, work, engine)
        shape = tuple(int(s) for s in (grey if grey is not None else labels).shape)
        stages.stop()
        tau, seg_info = None, {}
        if grey is not None:
            if params.denoise != "none":
                stages.start(f"S1 {params.denoise} filter")
                if params.denoise == "median":
                    grey = blockwise.median_denoise(grey)
                else:
                    grey, tau = blockwise.outlier_median(grey, tau=params.outlier_tau,
                                                         compute=engine.compute)
                grey = engine.store(grey, work / "grey_filtered.zarr", label="S1 filter")
                stages.stop()
            stages.start("S3 segmentation (global histogram)")
            seg = blockwise.segment_phases(grey, method=params.method, bins=params.bins,
                                           compute=engine.compute)
            labels = seg.labels
            seg_info["I"] = {"thresholds": seg.thresholds, "centres": seg.centres,
                             "method": seg.method,
                             "present": {"void": seg.present[0], "fibre": seg.present[1]},
                             "detection": seg.detection}
            notes.extend(scene._segmentation_notes("I", seg))
            stages.stop()
        stages.start("S4–S10 characterisation")
        use_grey = grey if (params.fibre_intensity == "grey" or params.structure_rho > 0) \
            else None
        ch = outofcore.characterise_chunked(labels, spacing=h, scratch=work / "pipeline",
                                            axes=axes, params=params, grey=use_grey,
                                            engine=engine)
        stages.stop()
        m = ch.metrics
        res = {k: m[k] for k in scene.ROI_KEYS}
        lab_z = da.from_zarr(ch.stores["labels"],
                             chunks=(grey if grey is not None else labels).chunks)
        maps_res, block_maps, rs, corners, heavy = None, None, None, {}, []
        per_roi, rve = {}, {}
        if mt.block:
            stages.start("maps")
            tab = ch.tables
            voids = {"centroid": ch.void_centroid, "volume": tab["voids"]["volume"],
                     "equivalent_diameter": tab["voids"]["equivalent_diameter"],
                     "sphericity": tab["voids"]["sphericity"],
                     "category": tab["voids"]["category"]}
            segments = {"midpoint": ch.segment_midpoint,
                        "direction": tab["segments"]["direction"],
                        "length": tab["segments"]["length"]}
            sizes = mt.sizes or tuple(default_sizes(mt.block, shape))
            rs = maps.representative_size(lab_z, sizes=sizes, spacing=h, axes=axes,
                                          voids=voids, segments=segments,
                                          tolerance=mt.tolerance)
            block_maps = rs.maps[rs.sizes.index(mt.block)] if mt.block in rs.sizes else \
                maps.block_maps(lab_z, block=mt.block, spacing=h, axes=axes, voids=voids,
                                segments=segments)
            maps_res = {
                "block": int(mt.block), "grid": list(block_maps.grid),
                "block_side": mt.block * h,
                "representative_size": rs.size,
                "representative_side": None if rs.size is None else rs.size * h,
                "criterion": (f"smallest block side at which the block-to-block noise of the "
                              f"void and fibre fractions (RMS of value − mean of its face "
                              f"neighbours, relative to the global value; "
                              f"fenicsvoid.microct.maps.map_noise) is below "
                              f"{mt.tolerance:g}"),
                "sizes": list(rs.sizes),
                "noise": {k: [None if not np.isfinite(v) else float(v) for v in vals]
                          for k, vals in rs.noise.items()},
                "whole": _plain_values(maps.pooled_values(block_maps)),
            }
            if rs.size is None:
                notes.append(f"maps: no block side of {list(rs.sizes)} voxels is "
                             f"representative (void and fibre fraction noise below "
                             f"{mt.tolerance:g}); try larger [maps] sizes")
            stages.stop()
        if mt.roi_size:
            stages.start("ROIs I–IV")
            corners = maps.pick_rois(shape, axes=axes, size=mt.roi_size)
            z = zarr.open(ch.stores["labels"], mode="r")
            values = maps.roi_values(block_maps, corners, mt.roi_size) if block_maps else {}
            for name, corner in corners.items():
                sl = tuple(slice(int(a), int(a) + mt.roi_size) for a in corner)
                lab = np.asarray(z[sl])
                roi_ch, per_roi[name], rve[name], blocks = scene.characterise_roi(
                    lab, spacing=h, axes=axes, params=params)
                per_roi[name]["corner"] = [int(a) for a in corner]
                if name in values:
                    per_roi[name]["map_values"] = _plain_values(values[name])
                heavy.append((name, sl, roi_ch, None, blocks))
            stages.stop()
        res.update({"rois": per_roi, "rve": rve, "segmentation": seg_info, "voxel_size": h,
                    "shape": list(shape), "axes": axes})
        if tau is not None:
            res["denoise_tau"] = tau
        if maps_res is not None:
            res["maps"] = maps_res
        res["compute"] = {"engine": "dask", "scheduler": engine.description,
                          "chunks": [int(x[0]) for x in lab_z.chunks],
                          "stage_times": {k: round(v, 3) for k, v in stages.times.items()}}
        notes.extend(scene._empty_set_notes(res))
        if isinstance(bead, tuple):
            res["truth"] = _bead_truth(bead, block_maps, ch, engine)
        elif bead is not None:
            notes.append("synthetic ground truth is reported by the in-memory engine only")
        notes.extend(scene.table_notes(ch.tables))
        central = np.asarray(zarr.open(ch.stores["labels"], mode="r")[shape[0] // 2])
        data = {"tables": ch.tables, "maps": block_maps, "representative": rs,
                "corners": corners, "roi_size": mt.roi_size, "heavy": heavy,
                "central_plane": central}
    return res, notes, data


def _bead_truth(bead, block_maps, ch, engine):
    """The generated bead's exact values beside the measured ones (whole volume and per block).

    Whole volume: the phase fractions of the true labels (exact counts). Per block (with
    ``[maps] block``): the largest and RMS differences of the measured maps from the exact
    block values of :func:`fenicsvoid.microct.bead.block_truth` (segmentation and detection
    errors), and the correlation of the measured void-fraction map with the true one.
    """
    import zarr

    from fenicsvoid.microct import bead as mbead

    _, params, dst = bead
    _, tables = mbead.read_truth(dst)
    labels = zarr.open(str(dst), mode="r")["labels"]
    counts = np.zeros(3, np.int64)
    for k in range(0, labels.shape[0], max(1, params.chunk)):
        counts += np.bincount(np.asarray(labels[k:k + params.chunk]).ravel(), minlength=3)[:3]
    total = counts.sum()
    measured = ch.metrics["volume_fractions"]
    out = {"volume_fractions": {"matrix": counts[0] / total, "fibre": counts[1] / total,
                                "void": counts[2] / total},
           "fibres_placed": int(len(tables.fibres["length"])),
           "voids_placed": int(len(tables.voids["centre"]) if "centre" in tables.voids else 0)}
    out["errors"] = {"volume_fractions": {k: measured[k] - out["volume_fractions"][k]
                                          for k in measured}}
    if block_maps is None:
        return out
    bt = mbead.block_truth(params, tables, block_maps.block, client=engine.client)
    maps_err = {}
    for name in ("void_fraction", "fibre_fraction"):
        d = np.asarray(getattr(block_maps, name), float) - np.asarray(getattr(bt, name), float)
        maps_err[name] = {"max": float(np.nanmax(np.abs(d))),
                          "rms": float(np.sqrt(np.nanmean(d ** 2)))}
    a, b = np.asarray(block_maps.void_fraction).ravel(), np.asarray(bt.void_fraction).ravel()
    out["maps"] = {"block": int(block_maps.block), "errors": maps_err,
                   "void_fraction_correlation": float(np.corrcoef(a, b)[0, 1])
                   if a.size > 1 and np.std(a) > 0 and np.std(b) > 0 else None,
                   "target_void_fraction_range": [float(np.nanmin(bt.target_void_fraction)),
                                                  float(np.nanmax(bt.target_void_fraction))]}
    return out


def _plain_values(values):
    out = {}
    for k, v in values.items():
        v = np.asarray(v)
        out[k] = v.tolist() if v.ndim else (None if v.dtype.kind == "f" and not np.isfinite(v)
                                            else v.item())
    return out


def write(folder, data, figures):
    """The whole-volume tables, the maps (XDMF/HDF5, npz), and their figures.

    The tables are those of the in-memory scene, with the same units
    (:func:`fenicsvoid.microct.scene.write_tables`).
    """
    from fenicsvoid.microct import maps
    from fenicsvoid.microct.scene import write_tables

    write_tables(folder, data["tables"])
    bm = data["maps"]
    if bm is not None:
        maps.write_xdmf(bm, folder.file("maps.xdmf"))
        if figures:
            maps.maps_figure(bm, folder.file("maps.png"), rois=data["corners"] or None,
                             roi_size=data["roi_size"] or None,
                             title=f"block {bm.block} voxels ({bm.block * bm.spacing * 1e6:.0f} "
                                   "µm), averaged along z")
            _noise_figure(data["representative"], folder.file("representative_size.png"))


def _noise_figure(rs, path=None, *, ax=None):
    """Noise of the fraction maps against the block side (log-log), the tolerance, the choice.

    Drawn on a :class:`matplotlib.figure.Figure` made without pyplot (:mod:`fenicsvoid.figures`).

    Args:
        rs: :class:`fenicsvoid.microct.maps.RepresentativeSize`.
        path: PNG file (None: not written).
        ax: Axes to draw in (default: a new figure).

    Returns:
        The Figure.
    """
    from fenicsvoid.figures import new_figure, save

    fig, ax = new_figure(ax, (5.5, 4.0), layout="constrained")
    side = np.array(rs.sizes, float)
    for name, label in (("void_fraction", "void fraction ϑ_v"),
                        ("fibre_fraction", "fibre fraction ϑ_f")):
        vals = np.asarray(rs.noise.get(name, np.full(len(side), np.nan)), float)
        ok = np.isfinite(vals) & (vals > 0)
        ax.loglog(side[ok], vals[ok], "o-", label=label)
    ax.axhline(rs.tolerance, color="k", ls="--", lw=0.8, label=f"tolerance {rs.tolerance:g}")
    if rs.size is not None:
        ax.axvline(rs.size, color="tab:red", ls=":", label=f"representative: {rs.size} voxels")
    ax.set_xlabel("block side (voxels)")
    ax.set_ylabel("block-to-block noise (relative)")
    ax.legend(fontsize=8)
    return save(fig, path, 120)
