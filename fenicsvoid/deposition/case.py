# SPDX-License-Identifier: MIT
"""Case tables of ``scene = "deposition"`` (spec 07 §1, §9.5).

The tables: ``[geometry]``, ``[fluid]``, ``[solver]``, ``[free_surface]``, ``[output]``.

``[fluid]`` is a viscosity law of :data:`fenicsvoid.rheology.LAWS`
(:class:`fenicsvoid.case_tables.FibreFluidTable`; shear-thinning, 0 < n ≤ 1). The multiscale
scene reads the same ``[geometry]``, ``[solver]`` and ``[free_surface]`` tables for its macro
flow. The mass balance is checked within ``[geometry]``.

Cross-table rules (:func:`check`, and :func:`check_macro_flow` for the multiscale scene too):

* the melt's law is given, not defaulted: ``[fluid]`` must hold the keys of
  :data:`fenicsvoid.case_tables.MELT_LAW_KEYS` for its model (``viscosity`` for
  ``newtonian``; ``consistency`` and ``power_index`` for ``power_law``; ``viscosity``,
  ``relaxation_time`` and ``power_index`` for ``carreau``; ``viscosity``, ``critical_stress``
  and ``power_index`` for ``cross``): the scene's pressures in Pa are its answer;
* the mesh sizes, defaults filled in (:meth:`DepositionSolverTable.mesh_sizes`), are those the
  mesher accepts (:class:`fenicsvoid.deposition.geometry.MeshSizes`: h_corner ≤ h_surface ≤
  h_bulk);
* ``[free_surface] mode = "fixed"`` (FS0, zero penetration on the initial shape) needs the
  level flow h_b = H_g (``[geometry] bead_height`` from the mass balance equal to ``gap``, to
  1e-9), as :func:`fenicsvoid.deposition.problems.deposition_flow` does.
"""

import dataclasses
import math

from fenicsvoid.case_tables import FibreFluidTable, OutputTable, require_melt_law
from fenicsvoid.cases import CaseError, Invalid, field, library_error

__all__ = ["LEVEL_TOLERANCE", "MM", "TABLES", "DepositionFreeSurfaceTable",
           "DepositionGeometryTable", "DepositionSolverTable", "check", "check_macro_flow"]

MM = 1e-3
"""The deposition geometry and mesh are built in mm (:mod:`fenicsvoid.deposition.geometry`)."""

LEVEL_TOLERANCE = 1e-9
"""Relative ``|h_b − H_g|`` of a level flow (the FS0 test of ``problems.deposition_flow``)."""

_SIZE_KEYS = {"bulk": "h_bulk", "corner": "h_corner", "surface": "h_surface", "growth": "growth",
              "contact": "h_contact"}
"""MeshSizes field → ``[solver]`` key."""


@dataclasses.dataclass(frozen=True)
class DepositionGeometryTable:
    """``[geometry]`` of the deposition scene: nozzle, gap, bead and process speeds (SI).

    Defaults: spec 07 §9.5, preset L (level flow). ``bead_height = 0`` takes the far-field bead
    thickness from the mass balance ``h_b = U_in W_in / V_s``; a given ``bead_height`` must
    satisfy it to 1e-6 (relative), else the case is refused with the numbers.
    """

    capillary_width: float = field(3.17e-3, unit="m")
    gap: float = field(1.20e-3, unit="m")
    inlet_width: float = field(5.08e-3, unit="m")
    inlet_length: float = field(10.16e-3, unit="m")
    contraction_angle: float = field(30.0, unit="deg")
    capillary_length: float = field(6.34e-3, unit="m")
    bead_length: float = field(15.0e-3, unit="m")
    bead_height: float = field(0.0, unit="m")
    inlet_speed: float = field(0.024, unit="m/s")
    print_speed: float = field(0.1016, unit="m/s")

    def __post_init__(self):
        for key in ("capillary_width", "gap", "inlet_width", "inlet_length", "capillary_length",
                    "bead_length", "inlet_speed", "print_speed"):
            value = getattr(self, key)
            if not (math.isfinite(value) and value > 0):
                raise Invalid(key, "a positive number (SI)", value)
        if not 0 < self.contraction_angle < 90:
            raise Invalid("contraction_angle", "a half-angle in (0, 90) degrees",
                          self.contraction_angle)
        if not self.inlet_width >= self.capillary_width:
            raise Invalid("inlet_width", f"≥ capillary_width = {self.capillary_width} m",
                          self.inlet_width)
        if not (math.isfinite(self.bead_height) and self.bead_height >= 0):
            raise Invalid("bead_height", "a bead thickness ≥ 0 m (0 = from the mass balance)",
                          self.bead_height)
        q_in = self.inlet_speed * self.inlet_width
        if self.bead_height > 0:
            q_out = self.print_speed * self.bead_height
            if abs(q_out - q_in) > 1e-6 * q_in:
                raise Invalid("bead_height", "the mass balance U_in·W_in = V_s·h_b (spec 07 "
                              f"§1.2): h_b = {q_in / self.print_speed:.6g} m for U_in = "
                               f"{self.inlet_speed:g} m/s, W_in = {self.inlet_width:g} m, V_s = "
                               f"{self.print_speed:g} m/s",
                               f"h_b = {self.bead_height:g} m, i.e. V_s·h_b = {q_out:.6g} m²/s "
                               f"≠ U_in·W_in = {q_in:.6g} m²/s")
        else:
            object.__setattr__(self, "bead_height", q_in / self.print_speed)


@dataclasses.dataclass(frozen=True)
class DepositionSolverTable:
    """``[solver]`` of the deposition scene: mesh sizes (m; 0 = default) and PETSc options.

    Defaults (:class:`fenicsvoid.deposition.geometry.MeshSizes`): h_bulk = D/40,
    h_corner = D/200 at the lips, h_contact = h_corner/3 at the contact point,
    h_surface = D/80 along Γ3, growth 0.25. ``petsc``/``snes`` are option tables for
    ``fenicsvoid_deposition_stokes_`` and ``fenicsvoid_deposition_snes_``.
    """

    h_bulk: float = field(0.0, unit="m")
    h_corner: float = field(0.0, unit="m")
    h_contact: float = field(0.0, unit="m")
    h_surface: float = field(0.0, unit="m")
    growth: float = field(0.0, unit="-")
    quadrature_degree: int = 4
    continuation_step: float = field(0.2, unit="-")
    petsc: tuple = field((), kind="options")
    snes: tuple = field((), kind="options")

    def __post_init__(self):
        for key in ("h_bulk", "h_corner", "h_contact", "h_surface", "growth"):
            value = getattr(self, key)
            if not (math.isfinite(value) and value >= 0):
                raise Invalid(key, "a non-negative number (0 = default)", value)
        if not 1 <= self.quadrature_degree <= 12:
            raise Invalid("quadrature_degree", "an integer in [1, 12]", self.quadrature_degree)
        if not 0 < self.continuation_step <= 1:
            raise Invalid("continuation_step", "a step in (0, 1]", self.continuation_step)

    def size_values(self, capillary_width):
        """MeshSizes field → (size in mm, given by the case) with the defaults filled in.

        Args:
            capillary_width: D, m.

        Returns:
            dict over ``bulk``, ``corner``, ``surface``, ``growth``, ``contact`` (contact None
            when not given: the mesher's h_corner/3).
        """
        D = capillary_width / MM
        defaults = {"bulk": D / 40, "corner": D / 200, "surface": D / 80, "growth": 0.25,
                    "contact": None}
        out = {}
        for name, key in _SIZE_KEYS.items():
            value = getattr(self, key)
            if value:
                out[name] = (value if name == "growth" else value / MM, True)
            else:
                out[name] = (defaults[name], False)
        return out

    def mesh_sizes(self, capillary_width):
        """The :class:`fenicsvoid.deposition.geometry.MeshSizes` (mm) of the run.

        The defaults of the class docstring (D/40, D/200, D/80, growth 0.25, contact corner/3)
        for the keys left at 0.

        Args:
            capillary_width: D, m.

        Raises:
            ValueError: sizes the mesher refuses (its message, in mm).
        """
        from fenicsvoid.deposition.geometry import MeshSizes

        return MeshSizes(**{name: value for name, (value, _) in
                            self.size_values(capillary_width).items()})


@dataclasses.dataclass(frozen=True)
class DepositionFreeSurfaceTable:
    """``[free_surface]`` of the deposition scene (spec 07 §1.4).

    ``mode = "computed"`` runs the kinematic iteration FS1; ``"fixed"`` solves once on the FS0
    shape (level flow only) with u·n = 0 and free slip on Γ3 (zero penetration).
    ``move_tolerance`` and ``max_step`` are in units of D.
    ``contact_slip_cells``: length of the Navier-slip patch on Γ4 next to the left contact
    point, in contact-point cells (h_contact; 0 = no slip up to the contact point);
    ``contact_friction``: its friction β in units of μ_ref/(patch length) (0 = free slip).
    ``exclude_radius`` (units of D): the kinematic residual is also reported outside disks of
    that radius around the lips and the contact point (spec 07 §1.7).

    ``contact_model`` (issue 16): ``"patch"`` — no slip on Γ4 but the patch above (the
    surface leaks ≈ V_s × the height of its last free vertex); ``"navier"`` — Navier slip of
    length ``slip_length`` (units of D, default 1/30) on the whole substrate with the melt at
    rest at the contact vertex, free contact angle (:mod:`fenicsvoid.deposition.free_surface`,
    "Contact line"). ``stream``: the stream function the surface is moved onto, ``"flux"``
    (integrated along the surface; the default with ``"navier"``) or ``"projection"`` (the
    default with ``"patch"``).
    """

    mode: str = "computed"
    relaxation: float = field(0.5, unit="-")
    tolerance: float = field(1e-3, unit="-")
    move_tolerance: float = field(1e-4, unit="D")
    max_step: float = field(0.05, unit="D")
    max_iterations: int = 60
    contact_slip_cells: float = field(2.0, unit="h_contact")
    contact_friction: float = field(0.0, unit="-")
    exclude_radius: float = field(0.05, unit="D")
    contact_model: str = field("patch", kind=str)
    slip_length: float | None = field(None, kind=float, unit="D")
    stream: str | None = field(None, kind=str)

    def __post_init__(self):
        if self.contact_model not in ("patch", "navier"):
            raise Invalid("contact_model", "'patch' or 'navier'", f"'{self.contact_model}'")
        if self.slip_length is not None:
            if self.contact_model != "navier":
                raise Invalid("slip_length", "no slip_length with contact_model = 'patch' (the "
                              "patch has contact_slip_cells; set contact_model = 'navier')",
                              self.slip_length)
            if not (math.isfinite(self.slip_length) and self.slip_length > 0):
                raise Invalid("slip_length", "a positive slip length in units of D",
                              self.slip_length)
        if self.stream is not None and self.stream not in ("flux", "projection"):
            raise Invalid("stream", "'flux' or 'projection'", f"'{self.stream}'")
        if self.mode not in ("computed", "fixed"):
            raise Invalid("mode", "'computed' or 'fixed'", f"'{self.mode}'")
        if not 0 < self.relaxation <= 1:
            raise Invalid("relaxation", "β in (0, 1]", self.relaxation)
        for key in ("tolerance", "move_tolerance", "max_step"):
            if not getattr(self, key) > 0:
                raise Invalid(key, "a positive number", getattr(self, key))
        if self.max_iterations < 1:
            raise Invalid("max_iterations", "an integer ≥ 1", self.max_iterations)
        for key in ("contact_slip_cells", "contact_friction", "exclude_radius"):
            if not getattr(self, key) >= 0:
                raise Invalid(key, "a number ≥ 0", getattr(self, key))


TABLES = {"geometry": DepositionGeometryTable, "fluid": FibreFluidTable,
          "solver": DepositionSolverTable, "free_surface": DepositionFreeSurfaceTable,
          "output": OutputTable}
"""Tables of the deposition scene; a table not listed is an error."""


def _check_mesh_sizes(case):
    """The mesh sizes with their defaults, refused as the mesher would (module docstring)."""
    sizes = case.solver.size_values(case.geometry.capillary_width)
    order = ("corner", "surface", "bulk")
    for small, large in zip(order[:-1], order[1:], strict=True):
        (h_small, given_small), (h_large, _) = sizes[small], sizes[large]
        if h_small > h_large:
            key = _SIZE_KEYS[small] if given_small else _SIZE_KEYS[large]
            found = ", ".join(f"{_SIZE_KEYS[n]} = {sizes[n][0] * MM:.6g} m"
                              f"{'' if sizes[n][1] else ' (default)'}" for n in order)
            raise CaseError(case.path, f"[solver] {key}", "h_corner ≤ h_surface ≤ h_bulk (m; "
                            "0 = the defaults D/200, D/80, D/40)", found)
    try:
        case.solver.mesh_sizes(case.geometry.capillary_width)
    except ValueError as err:
        bad = library_error(err)
        raise CaseError(case.path, f"[solver] {_SIZE_KEYS.get(bad.key, bad.key)}",
                        bad.expected, bad.found) from None


def _check_fixed_shape(case):
    """FS0 needs the level flow h_b = H_g (module docstring)."""
    g = case.geometry
    if case.free_surface.mode == "fixed" and abs(g.bead_height - g.gap) > LEVEL_TOLERANCE * g.gap:
        raise CaseError(case.path, "[free_surface] mode", "'computed', or 'fixed' only for the "
                        f"level flow h_b = gap = {g.gap:g} m (FS0 keeps the initial shape "
                        "with zero penetration)", f"'fixed' with h_b = U_in·W_in/V_s = "
                        f"{g.bead_height:.6g} m ≠ gap = {g.gap:g} m")


def check_macro_flow(case, scene):
    """The rules on the macro-flow tables, shared with the multiscale scene.

    Args:
        case: a deposition or multiscale :class:`fenicsvoid.cases.Case`.
        scene: the scene's name (for the messages).

    Raises:
        CaseError: a missing law parameter, mesh sizes the mesher refuses, or FS0 on a flow
            that is not level.
    """
    require_melt_law(case, scene)
    _check_mesh_sizes(case)
    _check_fixed_shape(case)


def check(case):
    """Cross-table rules of the deposition scene (module docstring).

    Raises:
        CaseError: see :func:`check_macro_flow`.
    """
    check_macro_flow(case, "deposition")
