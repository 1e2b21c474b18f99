# SPDX-License-Identifier: MIT
"""Micro-CT characterisation of printed beads (spec 03): read, segment, measure, hand over.

Modules: :mod:`~fenicsvoid.microct.io` (readers, axis mapping), :mod:`~.segment` (S1, S3),
:mod:`~.features` (S4–S8: fibres, stitching, tips, void classes), :mod:`~.metrics`
(Eqs. 3.1–3.6, fits), :mod:`~.analysis` (one ROI or sub-volume, pooling, RVE partition),
:mod:`~.synthetic` (beads with ground truth, phantoms), :mod:`~.handover` (files for the ``rve``
scene), :mod:`~.parameters` (every pipeline default), :mod:`~.figures`, :mod:`~.render` and
:mod:`~.scene` (``scene = "microct"``).

Out of core, on dask: :mod:`~.lazy` (every format as a lazy array; conversion to zarr),
:mod:`~.compute` (the dask client: local cluster, a scheduler's address, or synchronous),
:mod:`~.blockwise` (S1, S3, S4 chunk by chunk), :mod:`~.outofcore` (S4–S10 on a volume larger
than memory), :mod:`~.maps` (block maps across a whole bead, ROIs I–IV, representative size),
:mod:`~.bead` (bead-scale synthetic volumes with exact truth), :mod:`~.wholebead` (the
scene's dask engine) and :mod:`~.xdmf` (cell data on a grid for ParaView).

The public functions, classes and constants of the package's modules are also available at package
level, imported on first use (e.g. ``fenicsvoid.microct.segment_phases``).
"""

from fenicsvoid._exports import lazy_exports

# Submodule → the public names it exports here: the union of the ``__all__`` of the submodules
# other than scene, case and figures (PEP 562 lazy re-export: importing the package imports
# no submodule, hence none of dolfinx, petsc4py, gmsh, dask or matplotlib).
# Name collisions (kept: the module of the core algorithm; the other stays reachable
# through its module):
# * histogram, median_denoise, outlier_median, segment_phases: segment (in memory, the
#   reference S1/S3) over blockwise (the same results chunk by chunk on dask arrays), e.g.
#   ``fenicsvoid.microct.blockwise.segment_phases``;
# * place_fibres: synthetic (the ROI generator of spec 03 §7) over bead (bead-scale
#   volumes, built on synthetic): ``fenicsvoid.microct.bead.place_fibres``.
# maps has no ``__all__`` yet, so nothing of it is exported here (``fenicsvoid.microct.maps``
# still loads on first use).
_MODULES = {
    "analysis": ("Characterisation", "characterise", "characteristic_block", "deviations",
        "fibre_tables", "metrics_from_tables", "partition", "pool", "sub_volumes"),
    "bead": ("BeadScaleParameters", "BeadTables", "BlockTruth", "bead_tables", "block_truth",
        "chunk_labels", "chunk_regions", "clipped_orientation", "place_voids", "rasterise_chunk",
        "read_truth", "section_coordinates", "target_fields", "write_bead"),
    "blockwise": ("boxes", "label", "label_boxes", "objects"),
    "compute": ("Engine", "default_workers", "local_cluster_config", "worker_environ"),
    "features": ("CATEGORIES", "Fibre", "FibreSet", "Fragment", "Tips", "VoidClasses",
        "assign_fibre_voxels", "axis_points", "chain_fibres", "classify_voids", "detect_fibres",
        "dilate", "end_tip", "fibre_chains", "fibres_of_components", "finish_fibres", "free_ends",
        "label_components", "nearest_skeleton_fibre", "principal_axis", "skeleton_by_component",
        "spectral_segments", "split_at_branches", "straight_segments", "structure", "tip_box",
        "tip_regions", "whole_tip"),
    "handover": ("LABELS", "read_handover", "write_handover"),
    "io": ("CHUNK_BYTES", "FORMATS", "GREY_DTYPES", "LABEL_VALUES", "MIN_SIDE", "PHYSICAL",
        "STORED_SLAB_BYTES", "THREE_CLASS_METHODS", "VolumeInfo", "VolumeStats", "check_rois",
        "check_spacing", "from_xyz", "index_to_physical", "parse_axes", "probe_volume", "read_npy",
        "read_raw", "read_tiff", "read_volume", "rotation", "scan_volume", "to_xyz",
        "write_volume_xdmf"),
    "lazy": ("MARKER", "TARGET_BYTES", "choose_chunks", "convert_to_zarr", "open_volume"),
    "maps": ("BlockMaps", "NOISE_MAPS", "ROI_NAMES", "RepresentativeSize", "UNITS", "block_maps",
        "fibre_midpoints", "load_maps", "map_noise", "maps_figure", "pick_rois", "pooled_values",
        "representative_size", "roi_values", "section_maps", "tables_for_maps", "write_xdmf"),
    "metrics": ("FITS", "PHASES", "best_fit", "component_table", "cropped_gaussian",
        "equivalent_diameter", "face_counts", "fd_histogram", "fit_distribution",
        "marching_cubes_area", "orientation_tensors", "pdf", "phase_fractions",
        "principal_direction", "sphericity", "structure_orientation_sum",
        "structure_tensor_orientation"),
    "outofcore": ("ChunkedCharacterisation", "characterise_chunked"),
    "parameters": ("DENOISE", "FIBRE_INTENSITY", "NAMED_ORIENTATIONS", "SEGMENT_SPLITS",
        "THRESHOLD_METHODS", "TIP_REGIONS", "BeadParameters", "PipelineParameters",
        "check_orientation_tensor"),
    "render": ("CLASS_COLOURS", "render_phases"),
    "segment": ("FIBRE", "MATRIX", "METHODS", "VOID", "Segmentation", "classify", "gaussian_peak",
        "histogram", "kmeans_centres", "median_denoise", "min_error_thresholds", "outlier_median",
        "phase_evidence", "segment_phases", "thresholds_from_histogram"),
    "synthetic": ("FIBRE_LEVELS", "SyntheticBead", "ball", "box", "clip_segment", "cylinder_voxels",
        "fibre_volume", "place_fibres", "render_grey", "sample_directions", "segment_distances",
        "spheroid_voxels", "synthetic_bead", "truth_fibres"),
    "vesselness": ("frangi_at",),
    "wholebead": ("compute_scene", "default_sizes"),
    "xdmf": ("CellGrid", "NUMBER_TYPES"),
}
_SUBMODULES = ("analysis", "bead", "blockwise", "case", "compute", "features", "figures",
               "handover", "io", "lazy", "maps", "metrics", "outofcore", "parameters", "render",
               "scene", "segment", "synthetic", "vesselness", "wholebead", "xdmf")
"""Submodules, also imported on first attribute access (``fenicsvoid.microct.analysis``)."""

__all__, _EXPORTS, __getattr__, __dir__ = lazy_exports(__name__, _MODULES, _SUBMODULES)
