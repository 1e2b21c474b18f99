# SPDX-License-Identifier: MIT
"""Case tables of ``scene = "multiscale"`` (spec 07 §2–4).

The deposition tables for the macro flow plus ``[multiscale]`` for the streamlines, the fibre
models and the void-nucleation risk.

Cross-table rules (:func:`check`):

* ``[fluid]``: any law of the deposition scene; the macro flow and the fibre models share it (a
  shear-thinning law runs the fibre FEA from the response table of
  :mod:`fenicsvoid.coupling.gnf_response`);
* the deposition scene's rules on the macro-flow tables
  (:func:`fenicsvoid.deposition.case.check_macro_flow`);
* the keys of the critical-pressure model (:meth:`MultiscaleTable._check_critical_pressure`,
  at build time): ``"given"`` takes ``critical_pressure`` only, ``"moisture"`` requires
  ``melt_temperature`` and ``moisture_activity`` (:mod:`fenicsvoid.coupling.nucleation`);
* a memory budget on the fibre histories (:data:`BYTES_PER_SAMPLE`,
  :data:`BYTES_PER_SAMPLE_ANGLE`): every rank holds all streamlines and, after the ensemble's
  all-gather, every fibre history, at most :data:`MAX_SAMPLES` + 1 samples each; the estimate
  for ``n_streamlines + 1`` streamlines × ``initial_angles`` must fit this machine's physical
  memory.
"""

import dataclasses
import math

from fenicsvoid.case_tables import FibreFluidTable, OutputTable, bytes_text, check_memory
from fenicsvoid.cases import Invalid, field
from fenicsvoid.coupling.nucleation import IF97_TEMPERATURE_RANGE, MODELS
from fenicsvoid.deposition.case import (
    DepositionFreeSurfaceTable,
    DepositionGeometryTable,
    DepositionSolverTable,
    check_macro_flow,
)

__all__ = ["BYTES_PER_SAMPLE", "BYTES_PER_SAMPLE_ANGLE", "DEFAULT_CRITICAL_PRESSURE", "MAX_SAMPLES",
           "TABLES", "MultiscaleTable", "check", "history_bytes"]

MAX_SAMPLES = 20000
"""Samples per streamline at most (``max_samples`` of
:func:`fenicsvoid.coupling.streamlines.streamlines`, the cap the scene runs with)."""

BYTES_PER_SAMPLE = 230
"""Peak bytes per streamline sample (x, u, L, p, γ̇, ...: tracemalloc, 9 streamlines of an
analytic stagnation flow, 1842 samples)."""

BYTES_PER_SAMPLE_ANGLE = 240
"""Bytes per sample and initial angle of the Jeffery fibre histories held by a rank: 80 kept,
the same again pickled and unpickled by the ensemble's all-gather (tracemalloc, 5–40 angles)."""

DEFAULT_CRITICAL_PRESSURE = -101325.0
"""``[multiscale] critical_pressure`` left out (model ``"given"``): absolute zero, Pa gauge."""


@dataclasses.dataclass(frozen=True)
class MultiscaleTable:
    """``[multiscale]``: streamlines, fibres along them and the risk map (spec 07 §2–4, §8).

    ``domain_factor = 0`` computes the dissertation's m from the effective-domain chain (C_I
    from Bay's correlation, the Folgar–Tucker in-plane angle, the FEA stall angle); a positive
    value is used as given.

    The critical pressure p_crit below which a fibre tip may nucleate a void
    (:mod:`fenicsvoid.coupling.nucleation`) comes from ``critical_pressure_model``:

    * ``"given"`` (default): ``critical_pressure``, the gauge pressure in Pa; left out, −101325
      Pa, absolute zero (the melt in tension), which the table then holds;
    * ``"moisture"``: the partial pressure of the dissolved moisture,
      ``moisture_activity · p_sat(melt_temperature) − p_atm`` (IAPWS-IF97 saturation line,
      nucleation Eq. N1), minus the Laplace term ``2 surface_tension / nucleus_radius`` when
      both are given. ``melt_temperature`` (K, 273.15–647.096) and ``moisture_activity``
      (0–1) are required; ``critical_pressure`` is then refused (it would not be read).

    The moisture keys are refused with ``"given"``.

    The fibre models (issue 16): ``feature_fea`` switches the confined FEA path on,
    ``fea_streamlines`` runs it on ``"all"`` streamlines or the ``"features"`` ψ4, ψc, ψ(N−3);
    a shear-thinning ``[fluid]`` law runs it from a response table of ``table_angles`` strain
    angles; ``tip_error_estimate`` adds the tip-refinement error of its strongest suction.
    ``compare_with`` names a sibling results folder (e.g. the other fluid's run) whose
    headline results ``report.md`` shows beside this run's.
    """

    n_streamlines: int = field(22, unit="-")
    initial_angles: int = field(13, unit="-")
    domain_factor: float = field(0.0, unit="-")
    volume_fraction: float = field(0.084, unit="-")
    aspect_ratio: float = field(6.0, unit="-")
    semi_major: float = field(42e-6, unit="m")
    feature_fea: bool = True
    critical_pressure: float | None = field(None, kind=float, unit="Pa")
    rtol: float = field(1e-8, unit="-")
    corner_radius: float = field(0.05, unit="D")
    critical_pressure_model: str = field("given", kind=str)
    melt_temperature: float | None = field(None, kind=float, unit="K")
    moisture_activity: float | None = field(None, kind=float, unit="-")
    surface_tension: float | None = field(None, kind=float, unit="N/m")
    nucleus_radius: float | None = field(None, kind=float, unit="m")
    fea_streamlines: str = field("all", kind=str)
    table_angles: int = field(33, unit="-")
    compare_with: str | None = field(None, kind=str)
    tip_error_estimate: bool = True

    def __post_init__(self):
        if self.fea_streamlines not in ("all", "features"):
            raise Invalid("fea_streamlines", "'all' (the FEA path on every streamline) or "
                          "'features' (ψ4, ψc, ψ(N−3))", f"'{self.fea_streamlines}'")
        if self.table_angles < 5:
            raise Invalid("table_angles", "an integer ≥ 5 (χ nodes of the shear-thinning "
                          "fibre's response table on [0, π/2])", self.table_angles)
        if self.compare_with is not None and (
                not self.compare_with or any(c in self.compare_with for c in "/\\")
                or self.compare_with in (".", "..")):
            raise Invalid("compare_with", "the name of a sibling results folder (no path)",
                          f"'{self.compare_with}'")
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
        self._check_critical_pressure()
        if not 0 < self.rtol < 1e-2:
            raise Invalid("rtol", "a relative tolerance in (0, 1e-2)", self.rtol)

    def _check_critical_pressure(self):
        """The keys of the p_crit model (class docstring; nucleation Eq. N1)."""
        moisture = ("melt_temperature", "moisture_activity", "surface_tension",
                    "nucleus_radius")
        model = self.critical_pressure_model
        if model not in MODELS:
            raise Invalid("critical_pressure_model", f"one of {', '.join(MODELS)}",
                          f"'{model}'")
        if model == "given":
            for key in moisture:
                if getattr(self, key) is not None:
                    raise Invalid(key, "no moisture-model key with critical_pressure_model = "
                                  "'given' (set critical_pressure_model = 'moisture')",
                                  getattr(self, key))
            if self.critical_pressure is None:
                object.__setattr__(self, "critical_pressure", DEFAULT_CRITICAL_PRESSURE)
            return
        if self.critical_pressure is not None:
            raise Invalid("critical_pressure", "no critical_pressure with "
                          "critical_pressure_model = 'moisture' (p_crit is computed from "
                          "melt_temperature and moisture_activity)", self.critical_pressure)
        lo, hi = IF97_TEMPERATURE_RANGE
        T = self.melt_temperature
        if T is None or not lo <= T <= hi:
            raise Invalid("melt_temperature", f"a melt temperature in [{lo}, {hi}] K (the "
                          "IAPWS-IF97 saturation line) for critical_pressure_model = "
                          "'moisture'", "nothing (missing key)" if T is None else T)
        a = self.moisture_activity
        if a is None or not 0 <= a <= 1:
            raise Invalid("moisture_activity", "a water activity in [0, 1] for "
                          "critical_pressure_model = 'moisture'",
                          "nothing (missing key)" if a is None else a)
        sigma, r = self.surface_tension, self.nucleus_radius
        if (sigma is None) != (r is None):
            key = "nucleus_radius" if r is None else "surface_tension"
            raise Invalid(key, "both surface_tension (N/m) and nucleus_radius (m) for the "
                          "Laplace term, or neither", "nothing (missing key)")
        if sigma is not None and not sigma >= 0:
            raise Invalid("surface_tension", "a surface tension ≥ 0 (N/m)", sigma)
        if r is not None and not r > 0:
            raise Invalid("nucleus_radius", "a nucleus radius > 0 (m)", r)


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
        CaseError: a macro-flow rule of the deposition scene (the melt law's keys), or fibre
            histories beyond the physical memory.
    """
    check_macro_flow(case, "multiscale")
    m = case.multiscale
    per_line = (MAX_SAMPLES + 1) * (BYTES_PER_SAMPLE + m.initial_angles * BYTES_PER_SAMPLE_ANGLE)
    check_memory(case, "[multiscale] n_streamlines", history_bytes(m),
                 f"n_streamlines = {m.n_streamlines} (+ ψc) × initial_angles = "
                 f"{m.initial_angles}: up to {MAX_SAMPLES + 1} samples per streamline at "
                 f"{BYTES_PER_SAMPLE} B + {m.initial_angles} × {BYTES_PER_SAMPLE_ANGLE} B each "
                 f"({bytes_text(per_line)} per streamline, on every rank)")
