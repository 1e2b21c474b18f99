# SPDX-License-Identifier: MIT
"""Case tables that several scenes read.

The tables: ``[flow]``, ``[particle]``, ``[fluid]``, ``[time]``, ``[output]``.

Built and checked by the engine of :mod:`fenicsvoid.cases` (every number finite, unknown keys
refused); each scene's ``case.py`` lists which of these it reads.

Choices the design leaves open:

* The particle orientation is either Euler angles ``orientation = [phi, theta, psi]`` (rad,
  spec 05 §1) or an axis ``direction = [p1, p2, p3]`` (normalised on input, ψ = 0); giving both
  is an error. The default is the dissertation's start "along X2": (0, −π/2, 0) (L2810).
* A custom velocity gradient ``L`` must be trace-free to :data:`TRACE_TOLERANCE`·max|L_ij|; the
  TA/STA types are not, and are made deviatoric for the physics (spec 05 §1), which the summary
  notes.
* ``[fluid]`` of the fibre, deposition and multiscale scenes (:class:`FibreFluidTable`) is
  derived from the registry :data:`fenicsvoid.rheology.LAWS`: its keys are the union of the
  laws' keys, a key is accepted only for the laws that have it, and defaults and units are the
  registry's. A law with a power index takes 0 < n ≤ 1 only: the scenes' continuation in n
  runs from the Newtonian solution down to shear-thinning, and n > 1 (shear-thickening) is not
  supported by the fibre, deposition and multiscale scenes.
* ``[fluid]`` of the Jeffery scene (:class:`FluidTable`) names a model of the same registry and
  a viscosity; the scene refuses every model but ``newtonian`` (Jeffery's solution is
  Newtonian).
* The deposition and multiscale scenes require the material parameters of the melt's law
  (:data:`MELT_LAW_KEYS`, :func:`require_melt_law`): their pressures (Pa) are the answer, and
  the registry's defaults (μ = 1 Pa s, n = 1) describe no polymer melt. The keys left to their
  defaults there are a numerical choice (the power-law regularisation) or part of the law's
  definition (Carreau's μ∞ = 0 and a = 2, Cross's shift factor α_T = 1 at the reference
  temperature). The Jeffery and fibre scenes keep the defaults: their summaries report the
  normalised pressures p̄ = (p − p0)/(μ γ̇_c) beside the absolute ones.
* Budgets (scene case modules): a run whose step count or memory estimate exceeds a limit is
  refused when the case is read, with the number; memory limits compare with the physical
  memory of the machine that reads the case (:func:`physical_memory`).
"""

import dataclasses
import difflib
import math
import os

import numpy as np

from fenicsvoid import kinematics, rheology
from fenicsvoid.cases import CaseError, Invalid, field, keyed_error

TRACE_TOLERANCE = 1e-10
"""Relative tolerance on tr(L) for a custom velocity gradient (incompressible melt)."""


@dataclasses.dataclass(frozen=True)
class FlowTable:
    """``[flow]``: a homogeneous flow, by type (spec 05 §1) or a custom L_ij = ∂v_i/∂x_j.

    ``frame`` (:data:`fenicsvoid.kinematics.FRAMES`): the frame of the custom ``L``, of
    ``[particle] direction`` and of the directions and tensors a run reports:
    ``"dissertation"`` (default; shear ``v3 = γ̇ X2``) or ``"field"`` (``v1 = γ̇ x2``, as in
    fiberoripy). Euler angles (``[particle] orientation`` and the histories) are always those
    of spec 05 §1 in the dissertation frame.
    """

    type: str = "SS"
    shear_rate: float = field(1.0, unit="1/s")
    shear_to_extension: float = field(1.0, unit="-")
    L: tuple | None = field(None, kind="mat3", unit="1/s")
    frame: str = field("dissertation", kind=str)

    def __post_init__(self):
        if self.frame not in kinematics.FRAMES:
            close = difflib.get_close_matches(self.frame, kinematics.FRAMES, n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            raise Invalid("frame", f"one of {', '.join(kinematics.FRAMES)}",
                          f"'{self.frame}'{hint}")
        kinds = (*kinematics.FLOW_TYPES, "custom")
        if self.type not in kinds:
            close = difflib.get_close_matches(self.type, kinds, n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            raise Invalid("type", f"one of {', '.join(kinds)}", f"'{self.type}'{hint}")
        if not self.shear_rate > 0:
            raise Invalid("shear_rate", "a positive rate (1/s)", self.shear_rate)
        if not self.shear_to_extension > 0:
            raise Invalid("shear_to_extension", "a positive ratio", self.shear_to_extension)
        if self.type == "custom":
            if self.L is None:
                raise Invalid("L", "a 3×3 velocity gradient with type = 'custom'", "no L")
            L = np.array(self.L)
            scale = np.abs(L).max()
            if scale == 0.0:
                raise Invalid("L", "a non-zero velocity gradient", "L = 0")
            if abs(np.trace(L)) > TRACE_TOLERANCE * scale:
                raise Invalid("L", "a trace-free gradient (incompressible melt: "
                              "L11 + L22 + L33 = 0)", f"trace {np.trace(L):.6g}")
        elif self.L is not None:
            raise Invalid("L", f"no L with type = '{self.type}' (L is read with type = 'custom')",
                          "an L")

    @property
    def velocity_gradient(self):
        """The full L (3, 3), 1/s, in the dissertation frame the scenes compute in.

        Not trace-free for TA/STA. A custom ``L`` is given in ``frame`` and rotated from it
        (:func:`fenicsvoid.kinematics.from_frame`); a named type is the same flow in either.
        """
        if self.type == "custom":
            return kinematics.from_frame(np.array(self.L), self.frame)
        return kinematics.velocity_gradient(self.type, self.shear_rate, self.shear_to_extension)

    @property
    def notes(self):
        """Remarks the summary should carry about how the flow was read."""
        if self.type in ("TA", "STA"):
            return [f"flow type {self.type} is not trace-free: its deviatoric part is used for the "
                    "kinematics and the pressure, the full rate of strain for the normalising "
                    "rate gamma_c (spec 05 §1)"]
        return []


PARTICLE_SHAPES = ("spheroid", "ellipse", "cylinder")
"""Values of ``[particle] shape``; the cylinder is the fibre scene's."""


@dataclasses.dataclass(frozen=True)
class ParticleTable:
    """``[particle]``: a rigid particle with its initial orientation.

    ``shape``: ``"spheroid"`` (3D), ``"ellipse"`` (2D) or ``"cylinder"`` (the fibre scene; 3D,
    or its 2D section, a rectangle, with ``[solver] dimension = 2``): ``aspect_ratio`` is then
    length/diameter (spec 05 §5: r_c), ``semi_minor`` the radius and ``fillet_radius`` r_κ the
    radius of the rounded end edges (0 < r_κ ≤ semi_minor; semi_minor gives hemispherical ends;
    the dissertation's r̄_κ = r_κ/diameter ∈ [0.05, 0.5]).
    """

    shape: str = "spheroid"
    aspect_ratio: float = field(6.0, unit="-")
    semi_minor: float = field(10e-6, unit="m")
    orientation: tuple | None = field(None, kind="vec3", unit="rad")
    direction: tuple | None = field(None, kind="vec3", unit="-")
    fillet_radius: float | None = field(None, kind=float, unit="m")

    def __post_init__(self):
        if self.shape not in PARTICLE_SHAPES:
            close = difflib.get_close_matches(self.shape, PARTICLE_SHAPES, n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            raise Invalid("shape", f"one of {', '.join(PARTICLE_SHAPES)}", f"'{self.shape}'{hint}")
        if not (self.aspect_ratio > 0 and math.isfinite(self.aspect_ratio)):
            raise Invalid("aspect_ratio", "a positive finite number", self.aspect_ratio)
        if not (self.semi_minor > 0 and math.isfinite(self.semi_minor)):
            raise Invalid("semi_minor", "a positive length (m)", self.semi_minor)
        if self.shape == "cylinder":
            rho = self.fillet_radius
            if rho is None:
                raise Invalid("fillet_radius", "the radius r_κ of the cylinder's rounded end "
                              "edges (m), 0 < r_κ ≤ semi_minor (semi_minor: hemispherical ends)",
                              "nothing (missing key)")
            if not 0.0 < rho <= self.semi_minor * (1 + 1e-12):
                raise Invalid("fillet_radius", f"0 < r_κ ≤ semi_minor = {self.semi_minor:g} m",
                              f"{rho:g} m")
            if not self.semi_major > rho * (1 + 1e-9):
                raise Invalid("aspect_ratio", "a cylinder longer than its rounded ends "
                              "(aspect_ratio·semi_minor > fillet_radius)",
                              f"{self.aspect_ratio:g} (half-length {self.semi_major:g} m, "
                              f"r_κ {rho:g} m)")
        elif self.fillet_radius is not None:
            raise Invalid("fillet_radius", "no fillet_radius with shape = "
                          f"'{self.shape}' (it is the cylinder's)", f"{self.fillet_radius:g} m")
        if self.orientation is not None and self.direction is not None:
            raise Invalid("direction", "either orientation or direction, not both", "both")
        if self.direction is not None:
            p = np.array(self.direction)
            if not np.linalg.norm(p) > 0:
                raise Invalid("direction", "a non-zero axis", list(self.direction))
            object.__setattr__(self, "direction", tuple((p / np.linalg.norm(p)).tolist()))

    @property
    def angles(self):
        """Initial Euler angles (φ, θ, ψ), rad, ``direction`` in the dissertation frame.

        A case in another frame uses :meth:`angles_in` with its ``[flow] frame``.
        """
        return self.angles_in("dissertation")

    def angles_in(self, frame):
        """Initial Euler angles (φ, θ, ψ), rad, with ``direction`` given in ``frame``.

        ``orientation`` (Euler angles) is always in the dissertation frame (spec 05 §1).
        """
        if self.orientation is not None:
            return self.orientation
        if self.direction is not None:
            p = kinematics.from_frame(np.array(self.direction), frame, order=1)
            phi, theta = kinematics.angles_from_direction(p)
            return (float(phi), float(theta), 0.0)
        return (0.0, -math.pi / 2, 0.0)

    @property
    def semi_major(self):
        """Semi-major axis a = r_e·b (m)."""
        return self.aspect_ratio * self.semi_minor


@dataclasses.dataclass(frozen=True)
class FluidTable:
    """``[fluid]`` of the Jeffery scene: a model of :data:`fenicsvoid.rheology.LAWS` and μ.

    The scene's cross-table rules refuse every model but ``newtonian``.
    """

    model: str = "newtonian"
    viscosity: float = field(1.0, unit="Pa s")
    reference_pressure: float = field(0.0, unit="Pa")

    def __post_init__(self):
        if self.model not in rheology.LAWS:
            raise Invalid("model", f"one of {', '.join(rheology.LAWS)}", f"'{self.model}'")
        if not (self.viscosity > 0 and math.isfinite(self.viscosity)):
            raise Invalid("viscosity", "a positive viscosity (Pa s)", self.viscosity)


SHEAR_THINNING = ("0 < n ≤ 1 (shear-thinning; n > 1 (shear-thickening) is not supported by the "
                  "fibre, deposition and multiscale scenes)")
"""What ``[fluid] power_index`` must be (module docstring)."""


def _law_fields():
    """The dataclass fields of every key of :data:`fenicsvoid.rheology.LAWS`, in first-seen order.

    A key that several laws share must have one unit in all of them.
    """
    units = {}
    for name, law in rheology.LAWS.items():
        for key in law.keys:
            if units.setdefault(key.name, key.unit) != key.unit:
                raise TypeError(f"rheology.LAWS: key {key.name!r} of {name!r} has unit "
                                f"{key.unit!r}, another law gives {units[key.name]!r}")
    return [(key, float | None, field(None, kind=float, unit=unit)) for key, unit in units.items()]


def _law_keys_doc():
    lines = ["Keys per model (default, unit):", ""]
    for name, law in rheology.LAWS.items():
        keys = ", ".join(f"``{k.name}`` ({k.default:g}{' ' + k.unit if k.unit != '-' else ''}"
                         f"{' × γ̇_c' if k.per_rate else ''})" for k in law.keys)
        lines.append(f"* ``{name}``: {keys}")
    return "\n    ".join(lines)


_FluidKeys = dataclasses.make_dataclass(
    "_FluidKeys",
    [("model", str, dataclasses.field(default="newtonian")),
     ("reference_pressure", float, field(0.0, unit="Pa")), *_law_fields()],
    frozen=True)


@dataclasses.dataclass(frozen=True)
class FibreFluidTable(_FluidKeys):
    """``[fluid]`` of the fibre, deposition and multiscale scenes: a viscosity law.

    The keys, defaults and units come from :data:`fenicsvoid.rheology.LAWS`: only the keys of the
    chosen model are accepted, the others are errors; a key left out takes the registry's
    default (the echoed case shows it as null). A law with a power index takes 0 < n ≤ 1: n > 1
    (shear-thickening) is refused, since the scenes' continuation in n runs from the Newtonian
    solution down to shear-thinning only.

    """

    def __post_init__(self):
        if self.model not in rheology.LAWS:
            close = difflib.get_close_matches(self.model, list(rheology.LAWS), n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            raise Invalid("model", f"one of {', '.join(rheology.LAWS)}", f"'{self.model}'{hint}")
        spec = rheology.LAWS[self.model]
        allowed = spec.key_names
        for key in self.law_keys():
            if getattr(self, key) is not None and key not in allowed:
                raise Invalid(key, f"no '{key}' for model '{self.model}' (its keys: "
                              f"{', '.join(allowed)})", getattr(self, key))
        if spec.has_power_index and self.power_index is not None and self.power_index > 1:
            raise Invalid("power_index", SHEAR_THINNING, self.power_index)
        try:
            self.law(1.0)
        except ValueError as err:
            raise keyed_error(err, "a valid rheology parameter") from None

    @classmethod
    def law_keys(cls):
        """Every law key of the table (the union over :data:`fenicsvoid.rheology.LAWS`)."""
        return tuple(f.name for f in dataclasses.fields(cls)
                     if f.name not in ("model", "reference_pressure"))

    def value(self, key):
        """The value of a key of the chosen law, its registry default when left out."""
        spec = rheology.LAWS[self.model]
        if key not in spec.key_names:
            raise KeyError(f"model '{self.model}' has no key '{key}'")
        given = getattr(self, key)
        return next(k.default for k in spec.keys if k.name == key) if given is None else given

    def law(self, shear_rate):
        """The :class:`fenicsvoid.rheology.ViscosityModel`; γ̇_ε = regularisation·shear_rate."""
        spec = rheology.LAWS[self.model]
        return spec.build({k: getattr(self, k) for k in spec.key_names}, shear_rate)


FibreFluidTable.__doc__ = FibreFluidTable.__doc__.rstrip() + "\n\n    " + _law_keys_doc() + "\n"


@dataclasses.dataclass(frozen=True)
class TimeTable:
    """``[time]``: the run length and step; t_end = 0 means "one period, or until it stalls"."""

    t_end: float = field(0.0, unit="s")
    dt: float = field(0.0, unit="s")
    n_steps: int = field(0, unit="-")
    stall_tolerance: float = field(1e-4, unit="1/s")

    def __post_init__(self):
        if self.t_end < 0:
            raise Invalid("t_end", "a non-negative time (s; 0 = automatic)", self.t_end)
        if self.dt < 0:
            raise Invalid("dt", "a non-negative step (s; 0 = automatic)", self.dt)
        if self.n_steps < 0:
            raise Invalid("n_steps", "a non-negative number of steps", self.n_steps)
        if self.dt > 0 and self.n_steps > 0:
            raise Invalid("n_steps", "either dt or n_steps, not both", "both")
        if not self.stall_tolerance > 0:
            raise Invalid("stall_tolerance", "a positive rate (1/s)", self.stall_tolerance)


@dataclasses.dataclass(frozen=True)
class OutputTable:
    """``[output]``: what to write besides summary.json and the CSV history."""

    figures: bool = True
    fields: bool = False


MELT_LAW_KEYS = {
    "newtonian": (("viscosity", "the melt's viscosity μ (Pa s)"),),
    "power_law": (("consistency", "the melt's consistency m (Pa s^n)"),
                  ("power_index", "the melt's power-law index n (0 < n ≤ 1)")),
    "carreau": (("viscosity", "the melt's zero-shear viscosity μ0 (Pa s)"),
                ("relaxation_time", "the melt's relaxation time λ (s)"),
                ("power_index", "the melt's power-law index n (0 < n ≤ 1)")),
    "cross": (("viscosity", "the melt's zero-shear viscosity μ0 (Pa s)"),
              ("critical_stress", "the melt's critical stress τ* (Pa)"),
              ("power_index", "the melt's power-law index n (0 < n ≤ 1)")),
}
"""``[fluid]`` keys the deposition and multiscale scenes require, per model of
:data:`fenicsvoid.rheology.LAWS`, with what each holds (module docstring)."""


def require_melt_law(case, scene):
    """Refuse a ``[fluid]`` table that leaves a material parameter of the melt's law out.

    Args:
        case: a :class:`fenicsvoid.cases.Case` whose ``fluid`` is a :class:`FibreFluidTable`.
        scene: the scene's name (for the message).

    Raises:
        CaseError: ``[fluid] <key>`` of :data:`MELT_LAW_KEYS` not given.
    """
    fluid = case.fluid
    for key, what in MELT_LAW_KEYS[fluid.model]:
        if getattr(fluid, key) is None:
            raise CaseError(case.path, f"[fluid] {key}", f"{what} for model = '{fluid.model}' "
                            f"(the {scene} scene reports the melt's pressures in Pa and has no "
                            "default for the melt's law)", "nothing (missing key)")


def physical_memory():
    """Bytes of physical memory of this machine (``os.sysconf``), or None where unknown."""
    try:
        pages, size = os.sysconf("SC_PHYS_PAGES"), os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, OSError, ValueError):
        return None
    return pages * size if pages > 0 and size > 0 else None


def bytes_text(n):
    """A byte count for messages, e.g. ``'1.4 GiB'``."""
    n = float(n)
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if n < 1024 or unit == "PiB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.3g} {unit}"
        n /= 1024
    return f"{n:.3g} PiB"  # pragma: no cover (the loop returns)


def count_text(n):
    """A step or DOF count for messages: exact below 1e9, else three digits (``'2.00e+13'``)."""
    if not math.isfinite(n):
        return "infinitely many"
    return str(int(n)) if n < 1e9 else f"{float(n):.2e}"


def check_memory(case, key, estimate, what):
    """Refuse a case whose memory estimate exceeds this machine's physical memory.

    Args:
        case: the :class:`fenicsvoid.cases.Case`.
        key: the case key that sets the size, e.g. ``"[generator] shape"``.
        estimate: bytes the run would need.
        what: how the estimate was made, e.g. ``"shape [64, 64, 64]: 786432 DOFs × 4.7 kB"``.

    Raises:
        CaseError: ``estimate`` above :func:`physical_memory` (never where it is unknown).
    """
    total = physical_memory()
    if total is not None and estimate > total:
        raise CaseError(case.path, key, f"a run that fits this machine's "
                        f"{bytes_text(total)} of physical memory",
                        f"{what} ≈ {bytes_text(estimate)}")
