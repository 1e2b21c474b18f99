# SPDX-License-Identifier: MIT
"""Case tables of ``scene = "multiscale"`` (spec 07 §2–4).

The deposition tables for the macro flow plus ``[multiscale]`` for the streamlines, the fibre
models and the void-nucleation risk.

Cross-table rules (:func:`check`):

* ``[fluid] model = "newtonian"``: the multiscale chain of this version drives the fibre models
  with a Newtonian macro flow (a shear-thinning melt runs as ``scene = "deposition"``), and
  ``[fluid] viscosity`` must be given (the fibre pressures in Pa are the answer; no default
  viscosity for a melt);
* the deposition scene's rules on the macro-flow tables
  (:func:`fenicsvoid.deposition.case.check_macro_flow`);
* a memory budget on the fibre histories (:data:`BYTES_PER_SAMPLE`,
  :data:`BYTES_PER_SAMPLE_ANGLE`): every rank holds all streamlines and, after the ensemble's
  all-gather, every fibre history, at most :data:`MAX_SAMPLES` + 1 samples each; the estimate
  for ``n_streamlines + 1`` streamlines × ``initial_angles`` must fit this machine's physical
  memory.
"""

import dataclasses
import math

from fenicsvoid.case_tables import FibreFluidTable, OutputTable, bytes_text, check_memory
from fenicsvoid.cases import CaseError, Invalid, field
from fenicsvoid.deposition.case import (
    DepositionFreeSurfaceTable,
    DepositionGeometryTable,
    DepositionSolverTable,
    check_macro_flow,
)

MAX_SAMPLES = 20000
"""Samples per streamline at most (``max_samples`` of
:func:`fenicsvoid.coupling.streamlines.streamlines`, the cap the scene runs with)."""

BYTES_PER_SAMPLE = 230
"""Peak bytes per streamline sample (x, u, L, p, γ̇, ...: tracemalloc, 9 streamlines of an
analytic stagnation flow, 1842 samples)."""

BYTES_PER_SAMPLE_ANGLE = 240
"""Bytes per sample and initial angle of the Jeffery fibre histories held by a rank: 80 kept,
the same again pickled and unpickled by the ensemble's all-gather (tracemalloc, 5–40 angles)."""


@dataclasses.dataclass(frozen=True)
class MultiscaleTable:
    """``[multiscale]``: streamlines, fibres along them and the risk map (spec 07 §2–4, §8).

    ``domain_factor = 0`` computes the dissertation's m from the effective-domain chain (C_I
    from Bay's correlation, the Folgar–Tucker in-plane angle, the FEA stall angle); a positive
    value is used as given. ``critical_pressure`` is the gauge pressure (Pa) below which a
    fibre tip may nucleate a void; the default −101325 Pa is absolute zero (the melt in
    tension), a user would give e.g. the vapour pressure of dissolved moisture minus the
    ambient pressure.
    """

    n_streamlines: int = field(22, unit="-")
    initial_angles: int = field(13, unit="-")
    domain_factor: float = field(0.0, unit="-")
    volume_fraction: float = field(0.084, unit="-")
    aspect_ratio: float = field(6.0, unit="-")
    semi_major: float = field(42e-6, unit="m")
    feature_fea: bool = True
    critical_pressure: float = field(-101325.0, unit="Pa")
    rtol: float = field(1e-8, unit="-")
    corner_radius: float = field(0.05, unit="D")

    def __post_init__(self):
        if not (math.isfinite(self.corner_radius) and self.corner_radius >= 0):
            raise Invalid("corner_radius", "a non-negative radius in units of D (spec 07 §1.7)",
                          self.corner_radius)
        if self.n_streamlines < 4:
            raise Invalid("n_streamlines", "an integer ≥ 4 (ψ4 is a feature streamline)",
                          self.n_streamlines)
        if self.initial_angles < 1:
            raise Invalid("initial_angles", "an integer ≥ 1", self.initial_angles)
        if self.domain_factor != 0 and not self.domain_factor > 2:
            raise Invalid("domain_factor", "0 (computed) or m > 2 (the FEA domain R = m a/2 "
                          "must hold the fibre: R > a)", self.domain_factor)
        if not 0 < self.volume_fraction < 0.5:
            raise Invalid("volume_fraction", "a fibre volume fraction in (0, 0.5)",
                          self.volume_fraction)
        if not self.aspect_ratio > 1:
            raise Invalid("aspect_ratio", "r_e > 1 (a prolate fibre)", self.aspect_ratio)
        if not (self.semi_major > 0 and math.isfinite(self.semi_major)):
            raise Invalid("semi_major", "a positive half-length a (m)", self.semi_major)
        if not math.isfinite(self.critical_pressure):
            raise Invalid("critical_pressure", "a finite gauge pressure (Pa)",
                          self.critical_pressure)
        if not 0 < self.rtol < 1e-2:
            raise Invalid("rtol", "a relative tolerance in (0, 1e-2)", self.rtol)


TABLES = {"geometry": DepositionGeometryTable, "fluid": FibreFluidTable,
          "solver": DepositionSolverTable, "free_surface": DepositionFreeSurfaceTable,
          "multiscale": MultiscaleTable, "output": OutputTable}
"""Tables of the multiscale scene; a table not listed is an error."""


def history_bytes(multiscale):
    """Upper estimate of the bytes of streamlines and fibre histories one rank holds.

    Args:
        multiscale: the ``[multiscale]`` table.

    Returns:
        ``(n_streamlines + 1)·(MAX_SAMPLES + 1)·(BYTES_PER_SAMPLE + initial_angles·
        BYTES_PER_SAMPLE_ANGLE)`` (the centreline ψc is the extra streamline).
    """
    lines = multiscale.n_streamlines + 1
    return lines * (MAX_SAMPLES + 1) * (BYTES_PER_SAMPLE
                                         + multiscale.initial_angles * BYTES_PER_SAMPLE_ANGLE)


def check(case):
    """Cross-table rules of the multiscale scene (module docstring).

    Raises:
        CaseError: a fluid model other than ``newtonian``, a missing viscosity, a macro-flow
            rule of the deposition scene, or fibre histories beyond the physical memory.
    """
    if case.fluid.model != "newtonian":
        raise CaseError(case.path, "[fluid] model", "'newtonian' (the multiscale chain of this "
                        "version drives the fibre models with a Newtonian macro flow; run "
                        "scene = 'deposition' for a shear-thinning melt)", f"'{case.fluid.model}'")
    check_macro_flow(case, "multiscale")
    m = case.multiscale
    per_line = (MAX_SAMPLES + 1) * (BYTES_PER_SAMPLE + m.initial_angles * BYTES_PER_SAMPLE_ANGLE)
    check_memory(case, "[multiscale] n_streamlines", history_bytes(m),
                 f"n_streamlines = {m.n_streamlines} (+ ψc) × initial_angles = "
                 f"{m.initial_angles}: up to {MAX_SAMPLES + 1} samples per streamline at "
                 f"{BYTES_PER_SAMPLE} B + {m.initial_angles} × {BYTES_PER_SAMPLE_ANGLE} B each "
                 f"({bytes_text(per_line)} per streamline, on every rank)")
