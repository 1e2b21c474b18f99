# SPDX-License-Identifier: MIT
"""Hand-over files for the ``rve`` scene (spec 03 §8, issue 7 ``[microstructure]``).

One folder per ROI (or sub-volume) holds:

* ``labels.npy`` — uint8 phase labels in **axis order x, y, z** (``labels[ix, iy, iz]``),
  0 matrix / 1 fibre / 2 void, as the ``rve`` scene reads them (``voxels = "labels.npy"``);
* ``labels_nonporous.npy`` — the same with void voxels relabelled matrix (§8.2: how the
  dissertation built its non-porous RVEs is not stated; matrix fill is the assumption);
* ``fibre_id.npy``, ``void_id.npy`` — int32 component labels in the same axis order;
* ``microstructure.json`` — voxel size (m), the label map, the axis order, the fractions
  ϑ_m, ϑ_f, ϑ_v (Eq. 3.1), a_ij and a_ijkl (physical frame), p̂, the weight-based aspect-ratio
  distribution {r, w} (Σw = 1, w ∝ fibre volume) and its weighted mean (§8.3–8.6);
* ``microstructure.toml`` — the ``[microstructure]`` table of an ``rve`` case pointing at
  ``labels.npy``.

The volume → x, y, z reordering is :func:`fenicsvoid.microct.io.to_xyz` (the only place the
axis mapping is written); :func:`read_handover` inverts it.
"""

import json
from pathlib import Path

import numpy as np

from fenicsvoid.microct.io import from_xyz, to_xyz

__all__ = ["LABELS", "read_handover", "write_handover"]

LABELS = {0: "matrix", 1: "fibre", 2: "void"}
"""The label map of the hand-over (spec 03 §2, issue 7)."""


def _plain(value):
    from fenicsvoid.output import _plain as plain

    return plain(value)


def write_handover(folder, characterisation, *, name=""):
    """Write the hand-over files of one characterised volume.

    Args:
        folder: destination folder (created).
        characterisation: :class:`fenicsvoid.microct.analysis.Characterisation`.
        name: ROI or sub-volume name recorded in the JSON.

    Returns:
        The folder's path.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    ch = characterisation
    axes = ch.axes
    labels_xyz = np.ascontiguousarray(to_xyz(ch.labels, axes), dtype=np.uint8)
    np.save(folder / "labels.npy", labels_xyz)
    np.save(folder / "labels_nonporous.npy", np.where(labels_xyz == 2, 0, labels_xyz)
            .astype(np.uint8))
    np.save(folder / "fibre_id.npy", np.ascontiguousarray(to_xyz(ch.fibres.fibre_id, axes),
                                                          dtype=np.int32))
    np.save(folder / "void_id.npy", np.ascontiguousarray(to_xyz(ch.voids.void_label, axes),
                                                         dtype=np.int32))
    m = ch.metrics
    doc = {
        "name": name, "voxels": "labels.npy", "voxels_nonporous": "labels_nonporous.npy",
        "axis_order": "xyz", "source_axes": axes, "shape": list(labels_xyz.shape),
        "voxel_size": ch.spacing, "labels": {str(k): v for k, v in LABELS.items()},
        "volume_fractions": m["volume_fractions"],
        "orientation_tensor": m["orientation_tensor"],
        "orientation_tensor_4": m["orientation_tensor_4"],
        "principal_direction": m["principal_direction"],
        "aspect_ratio_distribution": m["aspect_ratio_distribution"],
        "aspect_ratio_weighted_mean": m["fibre_aspect_ratio_weighted_mean"],
        "fibre_count": m["fibre_count"], "void_count": m["void_count"],
        "units": {"voxel_size": "m", "volume_fractions": "", "orientation_tensor": ""},
        "parameters": ch.params.as_dict(),
    }
    (folder / "microstructure.json").write_text(json.dumps(_plain(doc), indent=2,
                                                           allow_nan=False) + "\n")
    (folder / "microstructure.toml").write_text(
        "# [microstructure] table of an rve case (issue 7); add [materials.*] tables\n"
        "[microstructure]\n"
        'voxels = "labels.npy"\n'
        f"voxel_size = {ch.spacing!r}\n"
        'labels = { 0 = "matrix", 1 = "fibre", 2 = "void" }\n')
    return folder


def read_handover(folder, *, axes=None):
    """Read a hand-over folder back.

    Args:
        folder: a folder written by :func:`write_handover`.
        axes: reorder the volumes into (P, M, N) with this mapping (default: the source axes
            recorded in the JSON); ``"xyz"`` keeps them in x, y, z order.

    Returns:
        dict: the JSON document plus ``labels``, ``labels_nonporous``, ``fibre_id``,
        ``void_id`` arrays.
    """
    folder = Path(folder)
    doc = json.loads((folder / "microstructure.json").read_text())
    axes = axes or doc["source_axes"]
    for key in ("labels", "labels_nonporous", "fibre_id", "void_id"):
        name = "labels.npy" if key == "labels" else f"{key}.npy"
        doc[key] = from_xyz(np.load(folder / name, allow_pickle=False), axes)
    return doc
