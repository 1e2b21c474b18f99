# SPDX-License-Identifier: MIT
"""The ``scene = "microct"`` driver: a micro-CT volume (or a synthetic bead) → metrics, files.

S0 read (``[volume]``) or generate (``[synthetic]``), S1 denoise, S2 ROIs, S3 segmentation,
S4–S8 fibres, tips and void classes, S9–S10 metrics and fits, S11 export: ``summary.json``,
per-ROI hand-over folders for the ``rve`` scene (:mod:`fenicsvoid.microct.handover`), CSV tables
of voids, fibres, segments and sub-volumes, and figures.

Choices the spec leaves open:

* **ROIs.** ``roi_size = 0`` analyses the whole volume as one ROI named "I"; otherwise ROIs
  I, II, III, ... are the cubes at ``roi_corners``. Segmentation is done per ROI ("for each
  µ-CT dataset", l. 727), after S1 on the whole volume.
* **Summary.** The contract keys (``volume_fractions``, ``void_count``,
  ``void_equivalent_diameter_mean``, ``void_sphericity_mean``,
  ``fraction_void_volume_at_fibre_tips``, ``orientation_tensor``, ``fibre_count``,
  ``fibre_aspect_ratio_mean``) are pooled over all ROIs: voxel counts, void and fibre lists and
  skeleton segments concatenated (for one ROI, its own values). ``rois`` holds them per ROI with
  the other metrics of §4; ``rve`` the sub-volume statistics (§8.7–8.8); for a synthetic bead
  ``truth`` holds the same keys measured with the exact labels and fibres, and ``errors`` the
  differences measured − truth.
* **Segmentation record.** ``segmentation`` holds per ROI the thresholds (null for an absent
  phase), the class centres, which phases are present and the histogram evidence of
  :func:`fenicsvoid.microct.segment.phase_evidence`; a note names an absent phase, a k-means
  class the histogram does not support, and noise specks expected beyond a threshold.
  Without voids (fibres) the counts are 0 and every mean or fraction over the
  empty set is null, with a note naming them.
* **Synthetic truth.** The ground truth characterises the true labels with the placed fibres
  (exact voxels and axes) through the same tip and void code, so truth and measurement differ
  only by segmentation and fibre detection. Defined for ``roi_size = 0`` only.
* ``[output] fields = true`` also writes the label volume of every sub-volume (``rve_m<m>/``)
  and, for ParaView, every ROI's voxels as ``roi_<name>/volume.xdmf`` (+ ``.h5``; physical
  frame, m): ``labels`` (0 matrix, 1 fibre, 2 void), ``category`` (0 matrix, 1 fibre, 2 tip
  void, 3 fibre-not-tip void, 4 matrix void) and ``void_id`` (the void's row in
  ``voids.csv`` + 1; 0 outside voids).
* **Tables** (``voids.csv``, ``fibres.csv``, ``segments.csv``, ``rve_m<m>.csv``; every header
  cell ``name [unit]``, :mod:`fenicsvoid.output`): SI, the lengths and volumes already converted
  with the voxel size (m, m³), and ``faces`` (the void's exposed voxel faces) left a count of
  voxel faces, ``voxel^2`` (the code's area is faces·h²); the units are :data:`VOID_UNITS`,
  :data:`FIBRE_UNITS`, :data:`SEGMENT_UNITS`, :data:`RVE_UNITS`.
* The numpy computation runs on rank 0 and its results are broadcast (DESIGN.md, MPI); the
  arrays for the files stay on rank 0, which writes them.
"""

import dataclasses
import math
from pathlib import Path

import numpy as np

from fenicsvoid import output
from fenicsvoid.microct import analysis, io, segment, synthetic

__all__ = ["run"]

CONTRACT = ("volume_fractions", "void_count", "void_equivalent_diameter_mean",
            "void_sphericity_mean", "fraction_void_volume_at_fibre_tips", "orientation_tensor",
            "fibre_count", "fibre_aspect_ratio_mean")
"""The summary keys issue 8 fixes."""

ROI_KEYS = CONTRACT + (
    "void_count_by_class", "theta_vf", "theta_vm", "theta_vt", "theta_ft", "theta_ft_count",
    "d_vf", "d_vm", "d_vt", "d_vf_volume_weighted", "d_vm_volume_weighted", "phi_vf", "phi_vm",
    "phi_vf_mc", "phi_vm_mc", "void_sphericity_mc_mean", "void_count_touching_border",
    "orientation_diagonal", "orientation_eigenvalues", "orientation_eigenvectors",
    "orientation_tensor_4", "principal_direction", "segment_count", "fibre_length_mean",
    "fibre_diameter_mean", "fibre_aspect_ratio_weighted_mean", "aspect_ratio_distribution",
    "d_vf_fits", "phi_vf_fit", "tips", "fibre_clusters", "fibre_stitches",
    "orientation_tensor_structure", "fibre_merges")

UNITS = {
    "volume_fractions": "", "void_count": "", "void_equivalent_diameter_mean": "m",
    "void_sphericity_mean": "", "fraction_void_volume_at_fibre_tips": "",
    "orientation_tensor": "", "fibre_count": "", "fibre_aspect_ratio_mean": "",
    "void_count_by_class": "", "theta_vf": "", "theta_vm": "", "theta_vt": "", "theta_ft": "",
    "theta_ft_count": "", "d_vf": "m", "d_vm": "m", "d_vt": "m", "d_vf_volume_weighted": "m",
    "d_vm_volume_weighted": "m", "phi_vf": "", "phi_vm": "", "phi_vf_mc": "", "phi_vm_mc": "",
    "void_sphericity_mc_mean": "", "void_count_touching_border": "",
    "orientation_diagonal": "", "orientation_eigenvalues": "", "orientation_eigenvectors": "",
    "orientation_tensor_4": "", "principal_direction": "", "segment_count": "",
    "fibre_length_mean": "m", "fibre_diameter_mean": "m",
    "fibre_aspect_ratio_weighted_mean": "", "aspect_ratio_distribution": "",
    "d_vf_fits": "µm (scale), ln µm (mu)", "phi_vf_fit": "", "tips": "", "fibre_clusters": "",
    "fibre_stitches": "", "fibre_merges": "", "orientation_tensor_structure": "",
    "rois": "per ROI, units as the top-level keys", "rve": "per ROI and division m",
    "segmentation": "grey units", "voxel_size": "m", "shape": "voxel", "axes": "",
    "truth": "units as the top-level keys", "errors": "units as the top-level keys",
    "denoise_tau": "grey units",
    "maps": "block side in voxels and m, noise relative, map values as the top-level keys",
    "compute": "stage times in s",
}

_DIRECTION = {"px": "", "py": "", "pz": ""}

VOID_UNITS = {"volume_m3": "m^3", "faces": "voxel^2", "equivalent_diameter_m": "m",
              "sphericity": "", "sphericity_mc": "", "category": "", "touches_border": ""}
"""Units of ``voids.csv`` (one row per void): ``faces`` is the number of exposed voxel faces,
the surface area in voxel faces (area = faces·h², the voxel-face sphericity's Eq. 3.4);
``category`` the index into :data:`fenicsvoid.microct.features.CATEGORIES`;
``touches_border`` 0/1."""

FIBRE_UNITS = {"length_m": "m", "diameter_m": "m", "aspect_ratio": "", "volume_m3": "m^3",
               "has_tip_void": "", "fragments": "", **_DIRECTION}
"""Units of ``fibres.csv`` (one row per fibre): ``has_tip_void`` 0/1, ``fragments`` a count,
``px, py, pz`` the unit direction in the physical frame."""

SEGMENT_UNITS = {"length_m": "m", **_DIRECTION}
"""Units of ``segments.csv`` (one row per skeleton segment)."""

RVE_UNITS = {"i": "", "j": "", "k": "", "fibre": "", "void": "", "aspect_ratio_mean": "",
             "d_fibre": "", "d_void": "", "d_p": "", "d_phi_rad": "rad"}
"""Units of ``rve_m<m>.csv`` (one row per sub-volume): block indices, volume fractions, and the
deviations from the ROI (:func:`fenicsvoid.microct.analysis.deviations`: relative δϑ_f, δϑ_v,
δp = 1 − |p̂·p̂_ROI| and δφ)."""


CSV_ROWS = 200_000
"""Rows above which a table is written as ``.npz`` only (about 20 MB of CSV text)."""


def write_tables(folder, tables, prefix=""):
    """Write the void, fibre and segment tables of a characterisation.

    Each table is ``<name>.npz`` in full (:meth:`fenicsvoid.output.ResultsFolder.write_npz`:
    one array per column and their units; :func:`fenicsvoid.output.read_npz`), and also
    ``<name>.csv`` when it has at most :data:`CSV_ROWS` rows. A whole bead holds millions of
    voids (4.7M at 2000³): as text that is half a gigabyte, slow to write and to open.

    Args:
        folder: :class:`fenicsvoid.output.ResultsFolder`.
        tables: the ``tables`` of a :class:`fenicsvoid.microct.analysis.Characterisation`
            (SI: m, m³).
        prefix: sub-folder of the files, e.g. ``"roi_I/"`` (it must exist).

    Returns:
        The names of the tables written as ``.npz`` only.
    """
    v, f, s = tables["voids"], tables["fibres"], tables["segments"]
    direction = {"px": f["direction"][:, 0], "py": f["direction"][:, 1],
                 "pz": f["direction"][:, 2]}
    columns = {
        "voids": ({"volume_m3": v["volume"], "faces": v["faces"],
                   "equivalent_diameter_m": v["equivalent_diameter"],
                   "sphericity": v["sphericity"], "sphericity_mc": v["sphericity_mc"],
                   "category": v["category"], "touches_border": v["touches_border"]},
                  VOID_UNITS),
        "fibres": ({"length_m": f["length"], "diameter_m": f["diameter"],
                    "aspect_ratio": f["aspect_ratio"], "volume_m3": f["volume"],
                    "has_tip_void": f["has_tip_void"], "fragments": f["fragments"],
                    **direction}, FIBRE_UNITS),
        "segments": ({"length_m": s["length"], "px": s["direction"][:, 0],
                      "py": s["direction"][:, 1], "pz": s["direction"][:, 2]},
                     SEGMENT_UNITS),
    }
    binary_only = []
    for name, (cols, units) in columns.items():
        folder.write_npz(f"{prefix}{name}.npz", cols, units)
        if len(next(iter(cols.values()))) <= CSV_ROWS:
            folder.write_csv(f"{prefix}{name}.csv", cols, units)
        else:
            binary_only.append(name)
    return binary_only


def table_notes(tables, prefix=""):
    """The summary's note on the tables too long for CSV (:func:`write_tables`), or []."""
    long = {name: len(next(iter(tables[name].values()))) for name in ("voids", "fibres",
                                                                       "segments")}
    long = {k: n for k, n in long.items() if n > CSV_ROWS}
    if not long:
        return []
    listed = ", ".join(f"{prefix}{k}.npz ({n} rows)" for k, n in long.items())
    return [f"tables longer than {CSV_ROWS} rows are written as .npz only (output.read_npz): "
            f"{listed}"]


_ROMAN = ("I", "II", "III", "IV", "V", "VI", "VII", "VIII", "IX", "X")


def roi_slices(shape, *, size=0, corners=()):
    """ROI slices (S2): the whole volume, or cubes of ``size`` at ``corners``.

    Args:
        shape: volume shape (P, M, N).
        size: cube side, voxels (0 = whole volume).
        corners: (p, m, n) lower corners.

    Returns:
        list of (name, slices).

    Raises:
        ValueError: a cube that leaves the volume.
    """
    if size == 0:
        return [("I", tuple(slice(0, s) for s in shape))]
    out = []
    for k, corner in enumerate(corners or [(0, 0, 0)]):
        if any(c + size > s for c, s in zip(corner, shape, strict=True)):
            raise ValueError(f"roi_corners: the cube of side {size} at {list(corner)} leaves "
                             f"the volume of shape {tuple(shape)}")
        name = _ROMAN[k] if k < len(_ROMAN) else str(k + 1)
        out.append((name, tuple(slice(c, c + size) for c in corner)))
    return out


def _load(case):
    """Grey (or None), labels (or None), spacing, axes, bead (or None)."""
    vt = case.volume
    if not vt.path:
        params = dataclasses.replace(case.synthetic)
        bead = synthetic.synthetic_bead(synthetic.BeadParameters(
            **{f.name: getattr(params, f.name)
               for f in dataclasses.fields(synthetic.BeadParameters)}))
        return bead.grey, None, params.voxel_size, params.axes, bead
    path = Path(vt.path)
    if not path.is_absolute():
        path = Path(case.path).resolve().parent / path
    volume = io.read_volume(path, shape=vt.shape, dtype=vt.dtype or None,
                            byte_order=vt.byte_order, offset=vt.offset, dataset=vt.dataset)
    if vt.content == "labels":
        lab = np.asarray(volume)
        if not np.issubdtype(lab.dtype, np.integer) or lab.min() < 0 or lab.max() > 2:
            raise ValueError(f"path: {path} should hold labels 0, 1, 2 (content = 'labels'), "
                             f"found values {lab.min()}..{lab.max()}")
        return None, lab.astype(np.uint8), vt.voxel_size, vt.axes, None
    return volume, None, vt.voxel_size, vt.axes, None


def _select(m):
    return {k: m[k] for k in ROI_KEYS}


def _compute(case):
    """Everything of the scene (rank 0): results, tables and arrays for the files."""
    params = case.segmentation
    grey, labels, h, axes, bead = _load(case)
    notes = []
    tau = None
    if grey is not None and params.denoise != "none":
        if params.denoise == "median":
            grey = segment.median_denoise(grey)
        else:
            grey, tau = segment.outlier_median(grey, tau=params.outlier_tau)
    shape = (grey if grey is not None else labels).shape
    rois = roi_slices(shape, size=case.volume.roi_size, corners=case.volume.roi_corners)
    per_roi, seg_info, rve, heavy = {}, {}, {}, []
    for name, sl in rois:
        if labels is None:
            g = np.asarray(grey[sl])
            seg = segment.segment_phases(g, method=params.method, bins=params.bins)
            lab = seg.labels
            seg_info[name] = {"thresholds": seg.thresholds, "centres": seg.centres,
                              "method": seg.method,
                              "present": {"void": seg.present[0], "fibre": seg.present[1]},
                              "detection": seg.detection}
            notes.extend(_segmentation_notes(name, seg))
        else:
            g, lab = None, np.asarray(labels[sl])
        ch, per_roi[name], rve[name], blocks = characterise_roi(lab, spacing=h, axes=axes,
                                                                params=params, grey=g)
        heavy.append((name, sl, ch, g, blocks))
    pooled = analysis.metrics_from_tables(analysis.pool([x[2].tables for x in heavy])) \
        if len(heavy) > 1 else heavy[0][2].metrics
    res = {k: pooled[k] for k in ROI_KEYS}
    res.update({"rois": per_roi, "rve": rve, "segmentation": seg_info, "voxel_size": h,
                "shape": list(shape), "axes": axes})
    if tau is not None:
        res["denoise_tau"] = tau
    notes.extend(_empty_set_notes(res))
    if bead is not None:
        if case.volume.roi_size == 0:
            truth = analysis.characterise(bead.labels, spacing=h, axes=axes, params=params,
                                          fibres=bead.truth).metrics
            res["truth"] = {k: truth[k] for k in CONTRACT + ("theta_vf", "theta_vm", "theta_ft",
                                                             "theta_ft_count")}
            res["errors"] = {k: _difference(res[k], truth[k]) for k in res["truth"]}
        else:
            notes.append("synthetic ground truth is reported for roi_size = 0 only")
    return res, notes, heavy


def characterise_roi(lab, *, spacing, axes, params, grey=None):
    """One ROI: S4–S10 and its sub-volume study (spec 03 §8.7–8.8).

    Returns:
        ``(characterisation, ROI metrics (ROI_KEYS), rve entry per division, blocks)``.
    """
    h = spacing
    ch = analysis.characterise(lab, spacing=h, axes=axes, params=params, grey=grey)
    m = ch.metrics
    rve, blocks = {}, {}
    for mdiv in params.rve_divisions:
        mdiv = int(mdiv)
        if mdiv > min(lab.shape):
            continue
        rows = analysis.sub_volumes(lab, m, spacing=h, axes=axes, params=params, m=mdiv)
        best = analysis.characteristic_block(rows, tie_tolerance=params.tie_tolerance)
        ars = np.array([r["fibre_aspect_ratio_mean"] for r in rows], float)
        ars = ars[np.isfinite(ars)]
        rve[str(mdiv)] = {
            "side": rows[0]["size"], "blocks": len(rows),
            "characteristic_block": None if best is None else list(rows[best]["block"]),
            "characteristic": None if best is None else {
                k: rows[best][k] for k in ("d_fibre", "d_void", "d_p", "d_phi")},
            "aspect_ratio_mean": float(ars.mean()) if ars.size else math.nan,
            "aspect_ratio_cov": float(ars.std() / ars.mean()) if ars.size > 1 else math.nan,
            "fibre_fraction_mean": float(np.mean([r["volume_fractions"]["fibre"]
                                                  for r in rows])),
            "void_fraction_mean": float(np.mean([r["volume_fractions"]["void"]
                                                 for r in rows])),
        }
        blocks[mdiv] = rows
    return ch, _select(m), rve, blocks


def _segmentation_notes(name, seg):
    """Notes on the S3 segmentation of one ROI.

    An absent phase, a k-means or multi-Otsu class the histogram does not support, and a
    threshold beyond which the matrix is expected to put more than half a voxel (specks).
    """
    notes = []
    for k, phase in enumerate(("void", "fibre")):
        d = seg.detection[phase]
        evidence = (f"{d['observed']} voxels beyond the detection cut {d['cut']:.4g} where "
                    f"the Gaussian matrix predicts {d['expected']:.3g}")
        if not seg.present[k]:
            notes.append(f"ROI {name}: no {phase} phase ({evidence}): its threshold is null "
                         "and its fraction 0")
        elif not d["present"]:
            notes.append(f"ROI {name}: the {seg.method} {phase} class has no support in the "
                         f"histogram ({evidence}); method = 'min_error' reports the phase "
                         "absent")
        elif d.get("expected_false", 0) > 0.5:
            rule = "min_void_voxels" if phase == "void" else "min_fibre_voxels"
            notes.append(f"ROI {name}: the grey levels are too noisy for a global threshold "
                         f"to give both the {phase} fraction and its components: about "
                         f"{d['expected_false']:.0f} matrix voxels lie beyond the {phase} "
                         f"threshold as isolated specks; [segmentation] {rule} drops them")
    return notes


def _empty_set_notes(res):
    """Notes naming the metrics that are null because their set is empty."""
    notes = []
    if res["void_count"] == 0:
        notes.append("no voids: void_count = 0; the void means and the fractions of the void "
                     "volume (void_equivalent_diameter_mean, void_sphericity_mean, "
                     "fraction_void_volume_at_fibre_tips, theta_vf, theta_vm, theta_vt, d_v*, "
                     "phi_v*) are null, being undefined for an empty set")
    if res["fibre_count"] == 0:
        notes.append("no fibres: fibre_count = 0; the fibre means and the orientation tensors "
                     "(fibre_aspect_ratio_mean, fibre_length_mean, fibre_diameter_mean, "
                     "orientation_*, principal_direction, theta_ft) are null, being undefined "
                     "for an empty set")
    return notes


def _difference(a, b):
    if isinstance(a, dict):
        return {k: _difference(a[k], b[k]) for k in a}
    return np.asarray(a, float) - np.asarray(b, float)


def _write(folder, result):
    """Hand-over folders, CSV tables and figures into a :class:`ResultsFolder`."""
    from fenicsvoid.microct import figures, handover, render

    if "tables" in result.data:  # the dask engine's whole volume: tables, maps
        from fenicsvoid.microct import wholebead

        wholebead.write(folder, result.data, result.data["figures"])

    for name, sl, ch, grey, blocks in result.data["heavy"]:
        handover.write_handover(folder.file(f"roi_{name}"), ch, name=name)
        write_tables(folder, ch.tables, f"roi_{name}/")
        if result.data["fields"]:  # the ROI's voxels for ParaView (physical frame, m)
            io.write_volume_xdmf({"labels": ch.labels.astype(np.uint8),
                                  "category": ch.category_volume(),
                                  "void_id": ch.voids.void_label.astype(np.int32)},
                                 folder.file(f"roi_{name}/volume.xdmf"), spacing=ch.spacing,
                                 axes=ch.axes)
        for mdiv, rows in blocks.items():
            folder.write_csv(f"roi_{name}/rve_m{mdiv}.csv", {
                "i": [r["block"][0] for r in rows], "j": [r["block"][1] for r in rows],
                "k": [r["block"][2] for r in rows],
                "fibre": [r["volume_fractions"]["fibre"] for r in rows],
                "void": [r["volume_fractions"]["void"] for r in rows],
                "aspect_ratio_mean": [r["fibre_aspect_ratio_mean"] for r in rows],
                "d_fibre": [r["d_fibre"] for r in rows], "d_void": [r["d_void"] for r in rows],
                "d_p": [r["d_p"] for r in rows], "d_phi_rad": [r["d_phi"] for r in rows]},
                RVE_UNITS)
            if result.data["fields"]:
                for r, (_, bsl) in zip(rows, analysis.partition(ch.labels.shape, mdiv),
                                       strict=True):
                    sub = dataclasses.replace(ch, labels=ch.labels[bsl])
                    handover_dir = folder.file(f"roi_{name}/rve_m{mdiv}/"
                                               f"{r['block'][0]}_{r['block'][1]}_"
                                               f"{r['block'][2]}")
                    handover_dir.mkdir(parents=True, exist_ok=True)
                    np.save(handover_dir / "labels.npy",
                            np.ascontiguousarray(io.to_xyz(sub.labels, ch.axes)))
        if result.data["figures"]:
            cat = ch.category_volume()
            title = f"ROI {name}"
            figures.slices_figure(grey if grey is not None else ch.labels, cat,
                                  folder.file(f"slices_{name}.png"), spacing=ch.spacing,
                                  axes=ch.axes, title=title)
            figures.histograms_figure(ch.tables, ch.metrics,
                                      folder.file(f"histograms_{name}.png"), title=title)
            cat_xyz = io.to_xyz(cat, ch.axes)
            png = folder.file(f"view3d_{name}.png")
            if not render.render_phases(cat_xyz, png, spacing=ch.spacing, title=title):
                figures.phases_3d_fallback(cat_xyz, png, spacing=ch.spacing, title=title)


def _engine(case):
    """The engine of the run (:func:`fenicsvoid.microct.case.engine`), from the probed shape."""
    from fenicsvoid.microct import case as mcase

    vt = case.volume
    if case.bead.shape is not None:
        return "dask"
    if not vt.path:
        return mcase.engine(case, (case.synthetic.size,) * 3)
    info = io.probe_volume(mcase.volume_path(case), shape=vt.shape, dtype=vt.dtype or None,
                           byte_order=vt.byte_order, offset=vt.offset, axes=vt.axes,
                           content=vt.content, dataset=vt.dataset)
    return mcase.engine(case, info.shape)


def run(case, comm, scratch=None):
    """Run a microct case (numpy on rank 0, results broadcast to all ranks).

    On the dask engine (``[compute]``, :mod:`fenicsvoid.microct.wholebead`) rank 0 drives the
    dask cluster; the other ranks wait for its results.

    Args:
        case: validated :class:`fenicsvoid.cases.Case` with ``scene = "microct"``.
        comm: MPI communicator.
        scratch: the run's scratch folder (the dask engine's intermediates live there).

    Returns:
        :class:`Result` (the arrays for the files on rank 0 only).

    Raises:
        RuntimeError: on every rank if the computation fails on rank 0.
    """
    def work():
        if _engine(case) == "dask":
            from fenicsvoid.microct import wholebead

            res, notes, data = wholebead.compute_scene(case, scratch)
            return res, notes, data
        res, notes, heavy = _compute(case)
        return res, notes, {"heavy": heavy}

    full, (res, notes) = output.compute_on_root(
        comm, work, shared=lambda r: (output._plain(r[0]), r[1]))
    data = full[2] if full is not None else {"heavy": []}
    notes = list(notes) + [
        "void_sphericity_mean uses the voxel-face area of the dissertation (Eq. 3.4): a "
        "digital ball scores 2/3 and any voxel box 0.806 on this scale (spec 03 §4.4); "
        "void_sphericity_mc_mean is the marching-cubes value (≈ 0.91 for a ball)"]
    units = {k: UNITS.get(k, "") for k in res}
    data.update({"figures": case.output.figures, "fields": case.output.fields})
    return output.Result(res, units, notes, data, _write)
