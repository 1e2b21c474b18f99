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
:mod:`~.bead` (bead-scale synthetic volumes with exact truth) and :mod:`~.wholebead` (the
scene's dask engine).
"""
