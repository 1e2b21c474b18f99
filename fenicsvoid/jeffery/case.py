# SPDX-License-Identifier: MIT
"""Case tables of ``scene = "jeffery"``.

The shared flow, particle, fluid, time and output tables and ``[jeffery]`` (options of the
analytic scene).

Cross-table rules (:func:`check`): Jeffery's solution is Newtonian, so ``[fluid] model`` must be
``newtonian``; a 2D ellipse must lie in the (X2, X3) flow plane, and the flow must have shear
or strain in that plane (BA and TA have none). ``[jeffery] integral_upper``
is the one key of the case files where ``inf`` is a value (the exact integrals; 300 reproduces
the dissertation's truncation).
"""

import dataclasses
import math

import numpy as np

from fenicsvoid import kinematics
from fenicsvoid.case_tables import FlowTable, FluidTable, OutputTable, ParticleTable, TimeTable
from fenicsvoid.cases import CaseError, Invalid, field


@dataclasses.dataclass(frozen=True)
class JefferyTable:
    """``[jeffery]``: options of the analytic scene."""

    method: str = "auto"
    integral_upper: float = field(math.inf, unit="b", infinite=True)
    optimise: bool = True
    surface_points: int = field(64, unit="-")

    def __post_init__(self):
        if self.method not in ("auto", "closed", "rk4", "ivp"):
            raise Invalid("method", "one of auto, closed, rk4, ivp", f"'{self.method}'")
        if not self.integral_upper > 0:
            raise Invalid("integral_upper", "a positive bound or inf", self.integral_upper)
        if self.surface_points < 8:
            raise Invalid("surface_points", "an integer ≥ 8", self.surface_points)


TABLES = {"flow": FlowTable, "particle": ParticleTable, "fluid": FluidTable, "time": TimeTable,
          "jeffery": JefferyTable, "output": OutputTable}
"""Tables of the jeffery scene; a table not listed is an error."""


def check(case):
    """Cross-table rules of the jeffery scene (module docstring).

    Raises:
        CaseError: a non-Newtonian fluid, an ellipse out of the flow plane, or a flow
            without in-plane deviator for the ellipse (BA, TA).
    """
    if case.fluid.model != "newtonian":
        raise CaseError(case.path, "[fluid] model", "'newtonian' (Jeffery's solution is "
                        "Newtonian; shear-thinning needs scene = 'fibre')", f"'{case.fluid.model}'")
    if case.particle.shape == "ellipse":
        theta = case.particle.angles[1]
        if abs(math.cos(theta)) > 1e-12:
            key = "direction" if case.particle.direction is not None else "orientation"
            raise CaseError(case.path, f"[particle] {key}", "an axis in the (X2, X3) flow plane "
                            "for the 2D ellipse (theta = ±pi/2, i.e. p1 = 0)",
                            f"theta = {theta:.6g} rad")
        if not np.any(kinematics.in_plane_gradient(case.flow.velocity_gradient)):
            raise CaseError(case.path, "[flow] type", "a flow with shear or strain in the "
                            "(X2, X3) plane for the 2D ellipse (it sees only the in-plane "
                            "deviator of L, spec 05 §9)", f"'{case.flow.type}' (in-plane "
                            "deviator 0)")
