# SPDX-License-Identifier: MIT
"""One ROI or sub-volume characterised: S4–S10 of spec 03 and the nine metrics of §4.

:func:`characterise` runs fibre detection (or takes a given, e.g. ground-truth, fibre set),
tip regions, void classification and the component measurements, and keeps the per-void,
per-fibre and per-segment tables. :func:`metrics_from_tables` turns tables into metrics, so the
same code serves one ROI, a sub-volume, and several ROIs pooled (:func:`pool`).

Choices the spec leaves open:

* All outputs are in SI units and the physical frame (x, y, z) (spec 03 §2): lengths in m,
  volumes m³, tensors rotated from the array-index frame with ``axes``.
* ``void_equivalent_diameter_mean`` and ``void_sphericity_mean`` are number-weighted means over
  **all** void components (after ``min_void_voxels``), the sphericity on the dissertation's
  voxel-face scale (a digital ball → 2/3). Class means d_vf, d_vm, Φ_vf, Φ_vm follow §4.3–4.4;
  d_vf/Φ_vf take the union of the tip and fibre-not-tip classes (A11), the tip class alone is
  reported too.
* ``fraction_void_volume_at_fibre_tips`` is ϑ_vt = V_vt/V_v (§4.2) with V_v the volume of the
  voids analysed; fractions of an empty class are NaN (null in JSON), not 0. Likewise
  ϑ_ft = V_ft/V_f with V_f the volume of the fibres analysed (components of at least
  ``min_fibre_voxels``; with the default 1 this is the whole fibre phase).
* ``fibre_aspect_ratio_mean`` is the number mean of r_k = l_k/d_k over the detected fibres; the
  volume-weighted mean and the weight-based distribution {w, r} of §8.5 are reported beside it.
* The orientation tensor averages straight skeleton segments weighted by length (Eq. 3.5), its
  4th-order moment directly (Eq. 3.6).
* Fits (§4.5) take the d_vf list in µm, as the dissertation's tables do.
* ``orientation_tensor_structure`` (not the dissertation's) is the structure-tensor
  cross-check of Eqs. (3.5)–(3.6): volume-weighted over the fibre phase, from the grey
  volume when given, else from the fibre indicator (``structure_rho = 0``: off, NaN).
"""

import dataclasses
import math

import numpy as np

from fenicsvoid.microct import features, metrics
from fenicsvoid.microct.io import check_spacing, index_to_physical, parse_axes
from fenicsvoid.microct.parameters import PipelineParameters

__all__ = ["Characterisation", "characterise", "characteristic_block", "deviations", "fibre_tables",
           "metrics_from_tables", "partition", "pool", "sub_volumes"]


@dataclasses.dataclass
class Characterisation:
    """Everything measured on one label volume.

    Attributes:
        labels: uint8 (P, M, N).
        spacing: voxel size, m.
        axes: array-axes mapping.
        params: :class:`PipelineParameters` used.
        fibres: :class:`~fenicsvoid.microct.features.FibreSet`.
        tips: :class:`~fenicsvoid.microct.features.Tips`.
        voids: :class:`~fenicsvoid.microct.features.VoidClasses`.
        tables: per-void, per-fibre and per-segment tables (SI, physical frame).
    """

    labels: np.ndarray
    spacing: float
    axes: str
    params: PipelineParameters
    fibres: features.FibreSet
    tips: features.Tips
    voids: features.VoidClasses
    tables: dict

    @property
    def metrics(self):
        """The metrics of spec 03 §4 (computed on first use, then cached)."""
        if "_metrics" not in self.__dict__:
            self.__dict__["_metrics"] = metrics_from_tables(self.tables)
        return self.__dict__["_metrics"]

    def category_volume(self):
        """uint8 (P, M, N): 0 matrix, 1 fibre, 2 tip void, 3 fibre-not-tip void, 4 matrix void."""
        out = np.where(self.labels == 1, 1, 0).astype(np.uint8)
        vl = self.voids.void_label
        lut = np.zeros(self.voids.n + 1, np.uint8)
        lut[1:] = np.array([4, 2, 3], np.uint8)[self.voids.category]
        sel = vl > 0
        out[sel] = lut[vl[sel]]
        return out


def characterise(labels, *, spacing, axes="zyx", params=None, grey=None, fibres=None):
    """Characterise a segmented volume (S4–S10).

    Args:
        labels: integer labels (P, M, N), 0 matrix / 1 fibre / 2 void.
        spacing: voxel size, m.
        axes: array-axes mapping (see :mod:`fenicsvoid.microct.io`).
        params: :class:`PipelineParameters` (defaults if None).
        grey: grey values (P, M, N) for ``fibre_intensity = "grey"``.
        fibres: a :class:`~fenicsvoid.microct.features.FibreSet` to use instead of detecting
            fibres (e.g. the ground truth of a synthetic volume).

    Returns:
        :class:`Characterisation`.

    Raises:
        ValueError: bad labels, spacing or axes.
    """
    h = check_spacing(spacing)
    parse_axes(axes)
    params = params or PipelineParameters()
    labels = np.asarray(labels)
    if labels.ndim != 3:
        raise ValueError(f"labels: expected a 3-D array (P, M, N), found shape {labels.shape}")
    if not np.issubdtype(labels.dtype, np.integer) or labels.min() < 0 or labels.max() > 2:
        raise ValueError("labels: expected integer labels 0 (matrix), 1 (fibre), 2 (void)")
    labels = np.ascontiguousarray(labels, dtype=np.uint8)
    if fibres is None:
        fibres = features.detect_fibres(labels, spacing=h, params=params, grey=grey)
    tips = features.tip_regions(labels, fibres, params=params)
    voids = features.classify_voids(labels, tips, params=params,
                                    fibre_mask=fibres.fibre_id > 0)
    tables = _tables(labels, h, axes, params, fibres, tips, voids)
    n_fibre = int(tables["phase_voxels"][1])
    if params.structure_rho > 0 and n_fibre:
        mask = labels == 1
        image = grey if grey is not None else mask
        a_st = metrics.structure_tensor_orientation(image, mask, sigma=params.structure_sigma,
                                                    rho=params.structure_rho)
        tables["structure"] = {"tensor_sum": index_to_physical(a_st, axes, order=2) * n_fibre,
                               "voxels": n_fibre}
    return Characterisation(labels, h, axes, params, fibres, tips, voids, tables)


def _tables(labels, h, axes, params, fibres, tips, voids):
    comp = metrics.component_table(voids.void_label, spacing=h,
                                   marching_cubes=params.sphericity_mc)
    comp.pop("centroid")
    comp.update({"category": voids.category, "touches_fibre": voids.touches_fibre,
                 "touches_tip": voids.touches_tip})
    fibre_tab, segments = fibre_tables(fibres.fibres, tips.fibre, voids.tip_touched, h, axes)
    counts = np.bincount(labels.ravel(), minlength=3)[:3]
    return {"phase_voxels": counts, "voxel_volume": h ** 3, "voids": comp, "fibres": fibre_tab,
            "segments": segments,
            "tips": {"count": int(tips.fibre.size), "valid": int(tips.valid.sum()),
                     "touched": int(voids.tip_touched.sum()), "whole": int(tips.whole.sum())},
            "clusters": int(fibres.clusters), "stitches": int(fibres.stitches),
            "merges": int(fibres.merges)}


def fibre_tables(fibres, tip_fibre, tip_touched, h, axes):
    """The per-fibre and per-segment tables (SI, physical frame) of a fibre list.

    Args:
        fibres: list of :class:`~fenicsvoid.microct.features.Fibre`.
        tip_fibre: fibre index of each tip.
        tip_touched: whether a void touches each tip.
        h: voxel size, m.
        axes: array-axes mapping.

    Returns:
        ``(fibres table, segments table)``.
    """
    nf = len(fibres)
    has_tip_void = np.zeros(nf, bool)
    if np.size(tip_fibre):
        np.logical_or.at(has_tip_void, tip_fibre, tip_touched)
    fibre_tab = {
        "length": np.array([f.length for f in fibres]) * h,
        "diameter": np.array([f.diameter for f in fibres]) * h,
        "aspect_ratio": np.array([f.aspect_ratio for f in fibres]),
        "volume": np.array([f.voxels for f in fibres], float) * h ** 3,
        "fragment_aspect_ratio": np.array([f.fragment_aspect_ratio for f in fibres]),
        "fragments": np.array([f.fragments for f in fibres], int),
        "has_tip_void": has_tip_void,
        "direction": index_to_physical(np.array([f.direction for f in fibres]).reshape(-1, 3),
                                       axes),
    }
    seg_p = [p for f in fibres if f.voxels > 0 for p, _ in f.segments]
    seg_l = [length for f in fibres if f.voxels > 0 for _, length in f.segments]
    segments = {"direction": index_to_physical(np.array(seg_p).reshape(-1, 3), axes),
                "length": np.array(seg_l, float) * h}
    return fibre_tab, segments


def pool(tables_list):
    """Concatenate the tables of several ROIs (for pooled metrics)."""
    out = {"phase_voxels": sum(t["phase_voxels"] for t in tables_list),
           "voxel_volume": tables_list[0]["voxel_volume"]}
    for group in ("voids", "fibres", "segments"):
        out[group] = {k: np.concatenate([t[group][k] for t in tables_list])
                      for k in tables_list[0][group]}
    out["tips"] = {k: sum(t["tips"][k] for t in tables_list) for k in tables_list[0]["tips"]}
    for k in ("clusters", "stitches", "merges"):
        out[k] = sum(t.get(k, 0) for t in tables_list)
    if all("structure" in t for t in tables_list):
        out["structure"] = {k: sum(t["structure"][k] for t in tables_list)
                            for k in ("tensor_sum", "voxels")}
    return out


def _mean(x):
    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    return float(x.mean()) if x.size else math.nan


def _ratio(a, b):
    return float(a / b) if b > 0 else math.nan


def metrics_from_tables(tables):
    """The metrics of spec 03 §4 from per-void/fibre/segment tables.

    Args:
        tables: ``Characterisation.tables`` or :func:`pool` of several.

    Returns:
        dict of metrics (SI units, physical frame); see the scene's ``UNITS``.
    """
    counts = np.asarray(tables["phase_voxels"], float)
    total = counts.sum()
    v, f, s = tables["voids"], tables["fibres"], tables["segments"]
    vol = v["volume"]
    cat = v["category"]
    V_v = vol.sum()
    tip, fnt, mat = cat == 1, cat == 2, cat == 0
    contact = tip | fnt
    a2, a4 = metrics.orientation_tensors(s["direction"], s["length"])
    if np.all(np.isfinite(a2)):
        lam, vec = np.linalg.eigh(a2)
        lam, vec = lam[::-1], vec[:, ::-1]
        p_hat = metrics.principal_direction(a2)
    else:
        lam, vec, p_hat = np.full(3, np.nan), np.full((3, 3), np.nan), np.full(3, np.nan)
    # V_f of Eq. (3.2) over the fibres analysed, as V_v is over the voids analysed: specks
    # below min_fibre_voxels are neither fibres nor contacts, so not in the denominator.
    V_f = f["volume"].sum()
    d_um = v["equivalent_diameter"] * 1e6
    ar = f["aspect_ratio"]
    w_ar = f["volume"]
    ok = np.isfinite(ar) & (w_ar > 0)
    if ok.any():
        hist, edges = metrics.fd_histogram(ar[ok], weights=w_ar[ok])
        w = hist / hist.sum()
        r_mid = 0.5 * (edges[1:] + edges[:-1])
        ar_weighted = float(np.average(ar[ok], weights=w_ar[ok]))
    else:
        w, r_mid, ar_weighted = np.zeros(0), np.zeros(0), math.nan
    pz2 = s["direction"][:, 2] ** 2 if s["direction"].size else np.zeros(0)
    out = {
        "volume_fractions": {"matrix": counts[0] / total, "fibre": counts[1] / total,
                             "void": counts[2] / total},
        "void_count": int(vol.size),
        "void_equivalent_diameter_mean": _mean(v["equivalent_diameter"]),
        "void_sphericity_mean": _mean(v["sphericity"]),
        "void_sphericity_mc_mean": _mean(v["sphericity_mc"]),
        "fraction_void_volume_at_fibre_tips": _ratio(vol[tip].sum(), V_v),
        "orientation_tensor": a2,
        "fibre_count": int(f["length"].size),
        "fibre_aspect_ratio_mean": _mean(ar),
        "void_count_by_class": {"tip": int(tip.sum()), "fibre_not_tip": int(fnt.sum()),
                                "matrix": int(mat.sum())},
        "theta_vf": _ratio(vol[contact].sum(), V_v),
        "theta_vm": _ratio(vol[mat].sum(), V_v),
        "theta_vt": _ratio(vol[tip].sum(), V_v),
        "theta_ft": _ratio(f["volume"][f["has_tip_void"]].sum(), V_f),
        "theta_ft_count": _ratio(f["has_tip_void"].sum(), f["has_tip_void"].size),
        "d_vf": _mean(v["equivalent_diameter"][contact]),
        "d_vm": _mean(v["equivalent_diameter"][mat]),
        "d_vt": _mean(v["equivalent_diameter"][tip]),
        "d_vf_volume_weighted": (float(np.average(v["equivalent_diameter"][contact],
                                                  weights=vol[contact]))
                                 if contact.any() else math.nan),
        "d_vm_volume_weighted": (float(np.average(v["equivalent_diameter"][mat],
                                                  weights=vol[mat])) if mat.any() else math.nan),
        "phi_vf": _mean(v["sphericity"][contact]),
        "phi_vm": _mean(v["sphericity"][mat]),
        "phi_vf_mc": _mean(v["sphericity_mc"][contact]),
        "phi_vm_mc": _mean(v["sphericity_mc"][mat]),
        "void_count_touching_border": int(v["touches_border"].sum()),
        "void_equivalent_diameter_mean_interior": _mean(
            v["equivalent_diameter"][~v["touches_border"]]),
        "orientation_diagonal": np.diag(a2) if np.all(np.isfinite(a2)) else np.full(3, np.nan),
        "orientation_eigenvalues": lam,
        "orientation_eigenvectors": vec,
        "orientation_tensor_4": a4,
        "principal_direction": p_hat,
        "segment_count": int(s["length"].size),
        "fibre_length_mean": _mean(f["length"]),
        "fibre_diameter_mean": _mean(f["diameter"]),
        "fibre_aspect_ratio_weighted_mean": ar_weighted,
        "aspect_ratio_distribution": {"r": r_mid, "w": w},
        "d_vf_fits": metrics.best_fit(d_um[contact]),
        "phi_vf_fit": metrics.fit_distribution(v["sphericity"][contact], "weibull"),
        "tips": dict(tables["tips"]),
        "fibre_clusters": tables["clusters"],
        "fibre_stitches": tables["stitches"],
        "fibre_merges": tables.get("merges", 0),
        "pz2_mean": _mean(pz2),
    }
    st = tables.get("structure")
    out["orientation_tensor_structure"] = (st["tensor_sum"] / st["voxels"] if st
                                           else np.full((3, 3), np.nan))
    return out


# ----------------------------------------------------------------------------- sub-volumes


def partition(shape, m):
    """Non-overlapping m³ cubes of a cubic ROI (spec 03 §8.7).

    The side is ⌊n/m⌋; the slab left over (e.g. one voxel for 3 × 83 of 250) is dropped at the
    high end. Blocks are numbered in C order over (i, j, k) (the last fastest).

    Args:
        shape: (P, M, N) of the ROI.
        m: divisions per axis.

    Returns:
        list of ``((i, j, k), slices)``.

    Raises:
        ValueError: m < 1 or m larger than the smallest side.
    """
    m = int(m)
    if m < 1 or m > min(shape):
        raise ValueError(f"m: expected 1 ≤ m ≤ {min(shape)}, found {m}")
    sides = [s // m for s in shape]
    out = []
    for i in range(m):
        for j in range(m):
            for k in range(m):
                out.append(((i, j, k), tuple(slice(b * n, (b + 1) * n)
                                             for b, n in zip((i, j, k), sides, strict=True))))
    return out


def deviations(sub, roi):
    """δZ = (Z_RVE − Z_ROI)/Z_ROI for ϑ_f, ϑ_v (Eq. 4.60) and δp, δφ (Eq. 4.61).

    Args:
        sub: metrics of the sub-volume.
        roi: metrics of the ROI.

    Returns:
        dict ``d_fibre``, ``d_void`` (relative), ``d_p`` (``1 − |p̂·p̂_ROI|``), ``d_phi`` (rad).
    """
    fs, fr = sub["volume_fractions"], roi["volume_fractions"]
    dp = 1.0 - abs(float(np.dot(sub["principal_direction"], roi["principal_direction"])))
    dp = dp if math.isfinite(dp) else math.nan
    return {"d_fibre": _ratio(fs["fibre"] - fr["fibre"], fr["fibre"]) if fr["fibre"] else math.nan,
            "d_void": _ratio(fs["void"] - fr["void"], fr["void"]) if fr["void"] else math.nan,
            "d_p": dp, "d_phi": math.acos(min(1.0, max(-1.0, 1.0 - dp))) if math.isfinite(dp)
            else math.nan}


def characteristic_block(rows, *, tie_tolerance=0.005):
    """The characteristic sub-volume (§8.8): least ``|δϑ_f|``, then least δp among near-ties.

    Args:
        rows: list of dicts with ``d_fibre`` and ``d_p``.
        tie_tolerance: ``|δϑ_f|`` within this of the least counts as a tie.

    Returns:
        Index into ``rows`` (None if no row has finite δϑ_f).
    """
    df = np.array([abs(r["d_fibre"]) for r in rows], float)
    if not np.isfinite(df).any():
        return None
    best = np.nanmin(df)
    ties = [i for i in range(len(rows)) if np.isfinite(df[i]) and df[i] <= best + tie_tolerance]
    dp = [rows[i]["d_p"] if math.isfinite(rows[i]["d_p"]) else math.inf for i in ties]
    return ties[int(np.argmin(dp))]


def sub_volumes(labels, roi_metrics, *, spacing, axes, params, m):
    """Characterise every m³ sub-volume of a ROI (fibres re-detected on the crop, §8.7).

    Returns:
        list of dicts: ``block`` (i, j, k), ``corner``, ``size``, the sub-volume metrics
        (fractions, orientation, aspect ratio) and the deviations from the ROI.
    """
    rows = []
    for block, sl in partition(labels.shape, m):
        ch = characterise(labels[sl], spacing=spacing, axes=axes,
                          params=dataclasses.replace(params, sphericity_mc=False,
                                                     structure_rho=0.0))
        mt = ch.metrics
        row = {"block": block, "corner": [s.start for s in sl], "size": sl[0].stop - sl[0].start,
               "volume_fractions": mt["volume_fractions"], "void_count": mt["void_count"],
               "orientation_tensor": mt["orientation_tensor"],
               "principal_direction": mt["principal_direction"],
               "fibre_count": mt["fibre_count"],
               "fibre_aspect_ratio_mean": mt["fibre_aspect_ratio_mean"],
               "fibre_aspect_ratio_weighted_mean": mt["fibre_aspect_ratio_weighted_mean"],
               "theta_vt": mt["theta_vt"]}
        row.update(deviations(mt, roi_metrics))
        rows.append(row)
    return rows
