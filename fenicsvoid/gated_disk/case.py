# SPDX-License-Identifier: MIT
"""Case tables of ``scene = "gated_disk"`` (spec 05 §4, B.6).

``[disk]`` holds the geometry and flow rate of the centre-gated disk and the resolution of the
study; ``[particle]`` the fibre (a spheroid: ``aspect_ratio``, ``semi_minor``, and the initial
axis of its trajectories as ``direction`` or ``orientation``); ``[fluid]`` the Newtonian melt
(``viscosity``); ``[output]`` the figures.

Cross-table rules (:func:`check`): Jeffery's solution is Newtonian and 3D (``[fluid] model =
"newtonian"``, ``[particle] shape = "spheroid"``); the inlet radius lies below the outlet radius;
the fibre must be small beside the gap, since the lubrication flow is taken as homogeneous over
its length: ``a < h`` is required, and a fibre longer than a tenth of the half gap gets a note.
The heights are fractions of the half gap in [0, 1] (the flow is symmetric about the mid-plane).
"""

import dataclasses
import math

from fenicsvoid.case_tables import FluidTable, OutputTable, ParticleTable
from fenicsvoid.cases import CaseError, Invalid, field

__all__ = ["MAX_POINTS", "TABLES", "DiskTable", "check"]

MAX_POINTS = 2_000_000
"""Radial × height points of the map, or radial points × grid orientations of the grid check,
a case may ask for (≈ 0.2 GB of intermediate arrays at 100 B per point)."""


@dataclasses.dataclass(frozen=True)
class DiskTable:
    """``[disk]``: the centre-gated disk of B.6 (L2852 values by default) and the study's grids.

    ``inlet_radius`` and ``outlet_radius`` default to ``h`` and ``30h`` (L2852); ``heights`` are
    ``z/h`` of the reported heights and trajectories (L2854: 0, 0.25, 0.5, 1). The map has
    ``radial_points × height_points`` positions; the dissertation's grid check minimises the tip
    pressure over ``grid_longitudes × grid_latitudes`` orientations at ``radial_points`` radii
    (L2852: 100 × 96 × 48).
    """

    half_gap: float = field(1.5e-3, unit="m")
    inlet_radius: float | None = field(None, kind=float, unit="m")
    outlet_radius: float | None = field(None, kind=float, unit="m")
    flow_rate: float = field(1e-6, unit="m3/s")
    heights: tuple = field((0.0, 0.25, 0.5, 1.0), kind="vector", unit="-")
    radial_points: int = field(100, unit="-")
    height_points: int = field(101, unit="-")
    grid_longitudes: int = field(96, unit="-")
    grid_latitudes: int = field(48, unit="-")
    trajectory_points: int = field(401, unit="-")
    integral_upper: float = field(math.inf, unit="b", infinite=True)

    def __post_init__(self):
        for key in ("half_gap", "flow_rate"):
            value = getattr(self, key)
            if not value > 0:
                raise Invalid(key, "a positive number", value)
        for key in ("inlet_radius", "outlet_radius"):
            value = getattr(self, key)
            if value is not None and not value > 0:
                raise Invalid(key, "a positive radius (m)", value)
        for i, z in enumerate(self.heights):
            if not 0.0 <= z <= 1.0:
                raise Invalid("heights", "fractions z/h in [0, 1] (0: mid-plane, 1: wall)",
                              f"{z} (entry [{i}])")
        for key, low in (("radial_points", 2), ("height_points", 2), ("grid_longitudes", 4),
                         ("grid_latitudes", 2), ("trajectory_points", 2)):
            value = getattr(self, key)
            if value < low:
                raise Invalid(key, f"an integer ≥ {low}", value)
        if not self.integral_upper > 0:
            raise Invalid("integral_upper", "a positive bound or inf", self.integral_upper)

    @property
    def radii(self):
        """(r1, r2), m."""
        r1 = self.half_gap if self.inlet_radius is None else self.inlet_radius
        r2 = 30.0 * self.half_gap if self.outlet_radius is None else self.outlet_radius
        return r1, r2


TABLES = {"disk": DiskTable, "particle": ParticleTable, "fluid": FluidTable,
          "output": OutputTable}
"""Tables of the gated_disk scene; a table not listed is an error."""


def check(case):
    """Cross-table rules of the gated_disk scene (module docstring).

    Raises:
        CaseError: a non-Newtonian fluid, a 2D particle, r1 ≥ r2, a fibre as long as the half
            gap, or grids above :data:`MAX_POINTS`.
    """
    disk, particle = case.disk, case.particle
    if case.fluid.model != "newtonian":
        raise CaseError(case.path, "[fluid] model", "'newtonian' (Jeffery's solution is "
                        "Newtonian)", f"'{case.fluid.model}'")
    if particle.shape != "spheroid":
        raise CaseError(case.path, "[particle] shape", "'spheroid' (Jeffery's solution in the "
                        "disk's 3D flow)", f"'{particle.shape}'")
    r1, r2 = disk.radii
    if not r1 < r2:
        key = "[disk] inlet_radius" if disk.inlet_radius is not None else "[disk] outlet_radius"
        raise CaseError(case.path, key, "inlet_radius < outlet_radius (defaults h and 30h)",
                        f"inlet {r1:.6g} m, outlet {r2:.6g} m")
    a = max(particle.semi_major, particle.semi_minor)
    if not a < disk.half_gap:
        raise CaseError(case.path, "[particle] semi_minor", "a fibre smaller than the half gap "
                        "(Jeffery's solution needs the flow homogeneous over the fibre)",
                        f"largest semi-axis {a:.6g} m, half gap {disk.half_gap:.6g} m")
    if not a < r1:
        raise CaseError(case.path, "[disk] inlet_radius", "an inlet radius above the fibre's "
                        "largest semi-axis", f"{r1:.6g} m, semi-axis {a:.6g} m")
    for key, points in (("[disk] height_points", disk.radial_points * disk.height_points),
                        ("[disk] grid_longitudes",
                         disk.radial_points * disk.grid_longitudes * (disk.grid_latitudes + 1))):
        if points > MAX_POINTS:
            raise CaseError(case.path, key, f"at most {MAX_POINTS} points of the map or the grid "
                            "check", f"{points}")


def notes(case):
    """Remarks the summary carries about the case (a long fibre beside the gap)."""
    a = max(case.particle.semi_major, case.particle.semi_minor)
    if a > 0.1 * case.disk.half_gap:
        return [f"the fibre's semi-axis {a:.3g} m is more than a tenth of the half gap "
                f"{case.disk.half_gap:.3g} m: the flow varies over its length, which Jeffery's "
                "homogeneous solution ignores"]
    return []
