# SPDX-License-Identifier: MIT
"""Case files: TOML → validated, frozen dataclasses (the user contract of DESIGN.md).

A case file names its ``scene`` and holds one table per concern (``[flow]``, ``[particle]``,
``[fluid]``, ``[time]``, ...). Every key is checked here, before anything runs: an unknown key
(a likely typo), a missing key, a wrong type or a value outside its range raises
:class:`CaseError`, which names the file, the key, what was expected and what was found. The CLI
turns it into exit status 2 and writes nothing.

Choices the design leaves open:

* Integers are accepted where a real number is expected; booleans never are.
* Tables and keys a scene does not read are errors, not warnings: a misspelt key would otherwise
  silently fall back to its default.
* The particle orientation is either Euler angles ``orientation = [phi, theta, psi]`` (rad,
  spec 05 §1) or an axis ``direction = [p1, p2, p3]`` (normalised on input, ψ = 0); giving both
  is an error. The default is the dissertation's start "along X2": (0, −π/2, 0) (L2810).
* ``scene = "orientation"`` reads ``[flow]`` as above or ``L_file`` (an (N, 3, 3) .npy relative
  to the case file, checked when the case is loaded; it excludes ``type`` and ``L``), an
  ``[orientation]`` table whose model parameters are optional keys accepted only for the models
  that have them, and ``[time]`` for the transient (``dt = 0``: DOP853, ``dt > 0``: RK4).
* A custom velocity gradient ``L`` must be trace-free to ``1e-10·max|L_ij|``; the TA/STA types
  are not, and are made deviatoric for the physics (spec 05 §1), which the summary notes.
"""

import dataclasses
import difflib
import math
import tomllib
import typing
from pathlib import Path

import numpy as np

from fenicsvoid import kinematics
from fenicsvoid.microct import parameters as microct_parameters

SCENES_PLANNED = ("jeffery", "orientation", "fibre", "deposition", "multiscale", "rve", "microct")
"""Every scene of the design; :data:`SCENE_TABLES` lists those this version can run."""

TRACE_TOLERANCE = 1e-10
"""Relative tolerance on tr(L) for a custom velocity gradient (incompressible melt)."""


class CaseError(ValueError):
    """A case file that cannot be run, with file, key, expectation and finding."""

    def __init__(self, file, key, expected, found):
        self.file, self.key, self.expected, self.found = str(file), key, expected, found
        super().__init__(f"{self.file}: {key}: expected {expected}, found {found}")


class _Invalid(Exception):
    """Raised by a table's validation; the builder adds the file and the table name."""

    def __init__(self, key, expected, found):
        super().__init__(key)
        self.key, self.expected, self.found = key, expected, found


def _describe(value):
    """Short description of a TOML value for error messages."""
    kind = {bool: "boolean", int: "integer", float: "number", str: "string", list: "array",
            dict: "table"}.get(type(value), type(value).__name__)
    text = repr(value)
    if len(text) > 60:
        text = text[:57] + "..."
    return f"{text} ({kind})"


def _number(value, key):
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise _Invalid(key, "a number", _describe(value))
    return float(value)


def _convert(value, kind, key):
    """Convert a TOML value to the field's kind: float, int, bool, str, vec3, mat3."""
    if kind is float:
        return _number(value, key)
    if kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise _Invalid(key, "an integer", _describe(value))
        return value
    if kind is bool:
        if not isinstance(value, bool):
            raise _Invalid(key, "true or false", _describe(value))
        return value
    if kind is str:
        if not isinstance(value, str):
            raise _Invalid(key, "a string", _describe(value))
        return value
    if kind == "vec3":
        if not isinstance(value, list) or len(value) != 3:
            raise _Invalid(key, "an array of 3 numbers", _describe(value))
        return tuple(_number(v, key) for v in value)
    if kind == "vector":
        if not isinstance(value, list) or not value:
            raise _Invalid(key, "an array of numbers", _describe(value))
        return tuple(_number(v, key) for v in value)
    if kind == "str_or_mat3":
        if isinstance(value, str):
            return value
        return _convert(value, "mat3", key)
    if kind == "options":
        if not isinstance(value, dict) or not all(
                isinstance(v, str | int | float | bool) for v in value.values()):
            raise _Invalid(key, "a table of PETSc options (name = string, number or boolean)",
                           _describe(value))
        return tuple(sorted(value.items()))
    if kind == "rows3":
        if (not isinstance(value, list)
                or not all(isinstance(r, list) and len(r) == 3 for r in value)):
            raise _Invalid(key, "an array of [a, b, c] triples", _describe(value))
        return tuple(tuple(_number(v, key) for v in row) for row in value)
    if isinstance(kind, type) and dataclasses.is_dataclass(kind):  # a sub-table (rve materials)
        try:
            return _build(kind, value, file="", table=key)
        except CaseError as err:
            raise _Invalid(err.key.replace(f"[{key}] ", f"{key}.").replace(f"[{key}]", key),
                           err.expected, err.found) from None
    if kind == "mat3":
        if (not isinstance(value, list) or len(value) != 3
                or not all(isinstance(r, list) and len(r) == 3 for r in value)):
            raise _Invalid(key, "a 3×3 array of numbers [[..], [..], [..]]", _describe(value))
        return tuple(tuple(_number(v, key) for v in row) for row in value)
    raise TypeError(f"unknown field kind {kind!r}")  # programming error, not user input


def _field(default=dataclasses.MISSING, *, kind=None, unit=""):
    """A case-table field; ``kind`` overrides the annotation for vec3/mat3, ``unit`` documents."""
    return dataclasses.field(default=default, metadata={"kind": kind, "unit": unit})


def _build(cls, data, *, file, table):
    """Build the frozen dataclass ``cls`` from a TOML table, checking every key."""
    where = f"[{table}]"
    if not isinstance(data, dict):
        raise CaseError(file, where, "a table", _describe(data))
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    for key in data:
        if key not in fields:
            close = difflib.get_close_matches(key, fields, n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            raise CaseError(file, f"{where} {key}", f"one of the keys {', '.join(fields)}",
                            f"unknown key '{key}'{hint}")
    hints = typing.get_type_hints(cls)
    values = {}
    try:
        for name, f in fields.items():
            if name not in data:
                if f.default is dataclasses.MISSING:
                    raise _Invalid(name, "this key to be given", "nothing (missing key)")
                continue
            kind = f.metadata.get("kind") or hints[name]
            values[name] = _convert(data[name], kind, name)
        return cls(**values)
    except _Invalid as err:
        raise CaseError(file, f"{where} {err.key}", err.expected, err.found) from None


# --------------------------------------------------------------------------- tables


@dataclasses.dataclass(frozen=True)
class FlowTable:
    """``[flow]``: a homogeneous flow, by type (spec 05 §1) or a custom L_ij = ∂v_i/∂x_j."""

    type: str = "SS"
    shear_rate: float = _field(1.0, unit="1/s")
    shear_to_extension: float = _field(1.0, unit="-")
    L: tuple | None = _field(None, kind="mat3", unit="1/s")

    def __post_init__(self):
        kinds = (*kinematics.FLOW_TYPES, "custom")
        if self.type not in kinds:
            close = difflib.get_close_matches(self.type, kinds, n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            raise _Invalid("type", f"one of {', '.join(kinds)}", f"'{self.type}'{hint}")
        if not self.shear_rate > 0:
            raise _Invalid("shear_rate", "a positive rate (1/s)", self.shear_rate)
        if not self.shear_to_extension > 0:
            raise _Invalid("shear_to_extension", "a positive ratio", self.shear_to_extension)
        if self.type == "custom":
            if self.L is None:
                raise _Invalid("L", "a 3×3 velocity gradient with type = 'custom'", "no L")
            L = np.array(self.L)
            scale = np.abs(L).max()
            if scale == 0.0:
                raise _Invalid("L", "a non-zero velocity gradient", "L = 0")
            if abs(np.trace(L)) > TRACE_TOLERANCE * scale:
                raise _Invalid("L", "a trace-free gradient (incompressible melt: "
                               "L11 + L22 + L33 = 0)", f"trace {np.trace(L):.6g}")
        elif self.L is not None:
            raise _Invalid("L", f"no L with type = '{self.type}' (L is read with type = 'custom')",
                           "an L")

    @property
    def velocity_gradient(self):
        """The full L (3, 3), 1/s; not trace-free for TA/STA."""
        if self.type == "custom":
            return np.array(self.L)
        return kinematics.velocity_gradient(self.type, self.shear_rate, self.shear_to_extension)

    @property
    def notes(self):
        """Remarks the summary should carry about how the flow was read."""
        if self.type in ("TA", "STA"):
            return [f"flow type {self.type} is not trace-free: its deviatoric part is used for the "
                    "kinematics and the pressure, the full rate of strain for the normalising "
                    "rate gamma_c (spec 05 §1)"]
        return []


@dataclasses.dataclass(frozen=True)
class ParticleTable:
    """``[particle]``: a rigid spheroid (3D) or ellipse (2D) with its initial orientation."""

    shape: str = "spheroid"
    aspect_ratio: float = _field(6.0, unit="-")
    semi_minor: float = _field(10e-6, unit="m")
    orientation: tuple | None = _field(None, kind="vec3", unit="rad")
    direction: tuple | None = _field(None, kind="vec3", unit="-")

    def __post_init__(self):
        if self.shape not in ("spheroid", "ellipse"):
            raise _Invalid("shape", "'spheroid' or 'ellipse'", f"'{self.shape}'")
        if not (self.aspect_ratio > 0 and math.isfinite(self.aspect_ratio)):
            raise _Invalid("aspect_ratio", "a positive finite number", self.aspect_ratio)
        if not (self.semi_minor > 0 and math.isfinite(self.semi_minor)):
            raise _Invalid("semi_minor", "a positive length (m)", self.semi_minor)
        if self.orientation is not None and self.direction is not None:
            raise _Invalid("direction", "either orientation or direction, not both", "both")
        if self.direction is not None:
            p = np.array(self.direction)
            if not np.linalg.norm(p) > 0:
                raise _Invalid("direction", "a non-zero axis", list(self.direction))
            object.__setattr__(self, "direction", tuple((p / np.linalg.norm(p)).tolist()))

    @property
    def angles(self):
        """Initial Euler angles (φ, θ, ψ), rad (spec 05 §1)."""
        if self.orientation is not None:
            return self.orientation
        if self.direction is not None:
            phi, theta = kinematics.angles_from_direction(np.array(self.direction))
            return (float(phi), float(theta), 0.0)
        return (0.0, -math.pi / 2, 0.0)

    @property
    def semi_major(self):
        """Semi-major axis a = r_e·b (m)."""
        return self.aspect_ratio * self.semi_minor


@dataclasses.dataclass(frozen=True)
class FluidTable:
    """``[fluid]``: the melt. The Jeffery scene is Newtonian."""

    model: str = "newtonian"
    viscosity: float = _field(1.0, unit="Pa s")
    reference_pressure: float = _field(0.0, unit="Pa")

    def __post_init__(self):
        models = ("newtonian", "power_law", "carreau", "cross")
        if self.model not in models:
            raise _Invalid("model", f"one of {', '.join(models)}", f"'{self.model}'")
        if not (self.viscosity > 0 and math.isfinite(self.viscosity)):
            raise _Invalid("viscosity", "a positive viscosity (Pa s)", self.viscosity)


@dataclasses.dataclass(frozen=True)
class TimeTable:
    """``[time]``: the run length and step; t_end = 0 means "one period, or until it stalls"."""

    t_end: float = _field(0.0, unit="s")
    dt: float = _field(0.0, unit="s")
    n_steps: int = _field(0, unit="-")
    stall_tolerance: float = _field(1e-4, unit="1/s")

    def __post_init__(self):
        if self.t_end < 0:
            raise _Invalid("t_end", "a non-negative time (s; 0 = automatic)", self.t_end)
        if self.dt < 0:
            raise _Invalid("dt", "a non-negative step (s; 0 = automatic)", self.dt)
        if self.n_steps < 0:
            raise _Invalid("n_steps", "a non-negative number of steps", self.n_steps)
        if self.dt > 0 and self.n_steps > 0:
            raise _Invalid("n_steps", "either dt or n_steps, not both", "both")
        if not self.stall_tolerance > 0:
            raise _Invalid("stall_tolerance", "a positive rate (1/s)", self.stall_tolerance)


@dataclasses.dataclass(frozen=True)
class JefferyTable:
    """``[jeffery]``: options of the analytic scene."""

    method: str = "auto"
    integral_upper: float = _field(math.inf, unit="b")
    optimise: bool = True
    surface_points: int = _field(64, unit="-")

    def __post_init__(self):
        if self.method not in ("auto", "closed", "rk4", "ivp"):
            raise _Invalid("method", "one of auto, closed, rk4, ivp", f"'{self.method}'")
        if not self.integral_upper > 0:
            raise _Invalid("integral_upper", "a positive bound or inf", self.integral_upper)
        if self.surface_points < 8:
            raise _Invalid("surface_points", "an integer ≥ 8", self.surface_points)


@dataclasses.dataclass(frozen=True)
class OutputTable:
    """``[output]``: what to write besides summary.json and the CSV history."""

    figures: bool = True
    fields: bool = False


@dataclasses.dataclass(frozen=True)
class OrientationFlowTable(FlowTable):
    """``[flow]`` of the orientation scene: a type, a custom L, or ``L_file`` = an (N, 3, 3) .npy.

    ``L_file`` (a path relative to the case file) holds one velocity gradient per material point
    (1/s); it excludes ``type`` and ``L``. The file itself is read and checked by
    :func:`parse_case` (shape, finite values).
    """

    type: str | None = _field(None, kind=str)
    L_file: str | None = _field(None, kind=str)

    def __post_init__(self):
        if self.L_file is not None:
            if self.type not in (None, "file"):
                raise _Invalid("L_file", "either type or L_file, not both",
                               f"type = '{self.type}' and L_file")
            if self.L is not None:
                raise _Invalid("L_file", "either L or L_file, not both", "both")
            if not self.L_file.endswith(".npy"):
                raise _Invalid("L_file", "a .npy file holding an (N, 3, 3) array",
                               f"'{self.L_file}'")
            object.__setattr__(self, "type", "file")
            return
        if self.type == "file":
            raise _Invalid("type", "L_file = '<file>.npy' with type = 'file'", "no L_file")
        if self.type is None:
            object.__setattr__(self, "type", "SS")
        super().__post_init__()

    @property
    def velocity_gradient(self):
        """The full L (3, 3), 1/s (not for L_file, which the scene reads)."""
        if self.type == "file":
            raise ValueError("L_file: the scene reads the per-point gradients from the file")
        return super().velocity_gradient


ORIENTATION_MODEL_KEYS = ("C_I", "k", "alpha_R", "beta_R", "b", "C_M", "iard_form", "Omega",
                          "w", "D_z", "n_hat", "D_principal", "U0")
"""Model parameters the ``[orientation]`` table accepts (each only for the models that have it)."""


@dataclasses.dataclass(frozen=True)
class OrientationTable:
    """``[orientation]``: model, closure, shape, the model's parameters, guess and options.

    The model's own parameters (spec 06 §2) are optional keys; giving one the chosen model does
    not have is an error. Parameters left out take the library defaults (which switch their
    effect off, :mod:`fenicsvoid.orientation.models`), except ``C_I`` whose absence is kept as 0.
    """

    model: str = "FT"
    closure: str = "IBOF"
    dimension: int = 3
    aspect_ratio: float | None = _field(None, kind=float, unit="-")
    shape_factor: float | None = _field(None, kind=float, unit="-")
    initial: object = _field("isotropic", kind="str_or_mat3", unit="-")
    transient: bool = False
    tolerance: float = _field(1e-10, unit="-")
    max_iterations: int = 50
    C_I: float | None = _field(None, kind=float, unit="-")
    k: float | None = _field(None, kind=float, unit="-")
    alpha_R: float | None = _field(None, kind=float, unit="-")
    beta_R: float | None = _field(None, kind=float, unit="-")
    b: tuple | None = _field(None, kind="vector", unit="-")
    C_M: float | None = _field(None, kind=float, unit="-")
    iard_form: str | None = _field(None, kind=str)
    Omega: float | None = _field(None, kind=float, unit="-")
    w: float | None = _field(None, kind=float, unit="-")
    D_z: float | None = _field(None, kind=float, unit="-")
    n_hat: tuple | None = _field(None, kind="vec3", unit="-")
    D_principal: tuple | None = _field(None, kind="vector", unit="-")
    U0: float | None = _field(None, kind=float, unit="-")

    def __post_init__(self):
        from fenicsvoid.orientation import closures, models

        if self.model not in models.MODELS:
            close = difflib.get_close_matches(self.model, list(models.MODELS), n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            raise _Invalid("model", f"one of {', '.join(models.MODELS)}", f"'{self.model}'{hint}")
        if self.dimension not in (2, 3):
            raise _Invalid("dimension", "2 or 3", self.dimension)
        try:
            closures.closure(self.closure, dim=self.dimension)
        except ValueError as err:
            raise _Invalid("closure", f"a closure defined in {self.dimension}-D",
                           str(err)) from None
        if self.aspect_ratio is not None and self.shape_factor is not None:
            raise _Invalid("shape_factor", "either aspect_ratio or shape_factor, not both", "both")
        if not (self.tolerance > 0 and math.isfinite(self.tolerance)):
            raise _Invalid("tolerance", "a positive relative residual tolerance", self.tolerance)
        if self.max_iterations < 1:
            raise _Invalid("max_iterations", "an integer ≥ 1", self.max_iterations)
        allowed = models.model_parameters(self.model)
        for key in ORIENTATION_MODEL_KEYS:
            if getattr(self, key) is not None and key not in allowed:
                raise _Invalid(key, f"no '{key}' for model '{self.model}' (its parameters: "
                               f"{', '.join(allowed) or 'none'})", getattr(self, key))
        if isinstance(self.initial, str):
            if self.initial != "isotropic":
                raise _Invalid("initial", "'isotropic' or a 3×3 orientation tensor",
                               f"'{self.initial}'")
        else:
            a0 = np.array(self.initial)
            lam = np.linalg.eigvalsh(0.5 * (a0 + a0.T))
            if (not np.allclose(a0, a0.T, atol=1e-12) or abs(np.trace(a0) - 1) > 1e-10
                    or lam.min() < -1e-12 or lam.max() > 1 + 1e-12):
                raise _Invalid("initial", "a symmetric 3×3 tensor with unit trace and "
                               "eigenvalues in [0, 1]", [list(r) for r in self.initial])
        try:
            self.build_model()
        except ValueError as err:
            text = str(err)
            key = text.split(":", 1)[0] if ":" in text else "model"
            raise _Invalid(key, "a valid model parameter", text) from None

    @property
    def model_parameters(self):
        """The given model parameters as a dict (None values left out)."""
        out = {k: getattr(self, k) for k in ORIENTATION_MODEL_KEYS if getattr(self, k) is not None}
        return out

    def build_model(self):
        """The :class:`~fenicsvoid.orientation.models.OrientationModel` this table describes."""
        from fenicsvoid.orientation import closures, models

        shape = ({"shape_factor": self.shape_factor} if self.shape_factor is not None else
                 {"aspect_ratio": self.aspect_ratio} if self.aspect_ratio is not None else {})
        return models.model(self.model, closures.closure(self.closure, dim=self.dimension),
                            dim=self.dimension, **shape, **self.model_parameters)


@dataclasses.dataclass(frozen=True)
class OrientationTimeTable:
    """``[time]`` of the orientation scene: the transient (with ``transient = true``).

    ``t_end = 0`` runs until the steady-state event (``‖R‖ < steady_tolerance·γ̇``) or
    ``10⁴/γ̇``; ``dt = 0`` uses DOP853 (adaptive), ``dt > 0`` fixed-step RK4.
    """

    t_end: float = _field(0.0, unit="s")
    dt: float = _field(0.0, unit="s")
    steady_tolerance: float = _field(1e-8, unit="-")

    def __post_init__(self):
        if not (self.t_end >= 0 and math.isfinite(self.t_end)):
            raise _Invalid("t_end", "a non-negative time (s; 0 = until steady)", self.t_end)
        if not (self.dt >= 0 and math.isfinite(self.dt)):
            raise _Invalid("dt", "a non-negative step (s; 0 = adaptive DOP853)", self.dt)
        if self.dt > 0 and self.t_end == 0:
            raise _Invalid("t_end", "a positive end time with a fixed step dt", self.t_end)
        if not self.steady_tolerance > 0:
            raise _Invalid("steady_tolerance", "a positive tolerance", self.steady_tolerance)


FIBRE_FLUID_KEYS = {
    "newtonian": ("viscosity",),
    "power_law": ("consistency", "power_index", "regularisation"),
    "carreau": ("viscosity", "viscosity_infinity", "relaxation_time", "power_index",
                "yasuda_exponent"),
    "cross": ("viscosity", "critical_stress", "power_index", "shift_factor"),
}
"""Rheology keys of the fibre scene's ``[fluid]`` table, per model (spec 05 §5)."""


@dataclasses.dataclass(frozen=True)
class FibreFluidTable:
    """``[fluid]`` of the fibre scene: a viscosity law of :mod:`fenicsvoid.rheology`.

    Only the keys of the chosen model are accepted (:data:`FIBRE_FLUID_KEYS`); the others are
    errors. Defaults: ``viscosity = 1`` Pa s (μ0), ``consistency = 1`` Pa sⁿ, ``power_index = 1``,
    ``regularisation = 1e-3`` (γ̇_ε/γ̇_c, spec 05 §5), ``viscosity_infinity = 0``,
    ``relaxation_time = 1`` s, ``yasuda_exponent = 2``, ``critical_stress = 1`` Pa,
    ``shift_factor = 1``.
    """

    model: str = "newtonian"
    reference_pressure: float = _field(0.0, unit="Pa")
    viscosity: float | None = _field(None, kind=float, unit="Pa s")
    consistency: float | None = _field(None, kind=float, unit="Pa s^n")
    power_index: float | None = _field(None, kind=float, unit="-")
    regularisation: float | None = _field(None, kind=float, unit="-")
    viscosity_infinity: float | None = _field(None, kind=float, unit="Pa s")
    relaxation_time: float | None = _field(None, kind=float, unit="s")
    yasuda_exponent: float | None = _field(None, kind=float, unit="-")
    critical_stress: float | None = _field(None, kind=float, unit="Pa")
    shift_factor: float | None = _field(None, kind=float, unit="-")

    def __post_init__(self):
        if self.model not in FIBRE_FLUID_KEYS:
            raise _Invalid("model", f"one of {', '.join(FIBRE_FLUID_KEYS)}", f"'{self.model}'")
        allowed = FIBRE_FLUID_KEYS[self.model]
        for key in {k for keys in FIBRE_FLUID_KEYS.values() for k in keys}:
            if getattr(self, key) is not None and key not in allowed:
                raise _Invalid(key, f"no '{key}' for model '{self.model}' (its keys: "
                               f"{', '.join(allowed)})", getattr(self, key))
        try:
            self.law(1.0)
        except ValueError as err:
            text = str(err)
            key = text.split(":", 1)[0] if ":" in text else "model"
            key = {"regularisation_rate": "regularisation"}.get(key, key)
            raise _Invalid(key, "a valid rheology parameter", text) from None

    def law(self, shear_rate):
        """The :class:`fenicsvoid.rheology.ViscosityModel`; γ̇_ε = regularisation·shear_rate."""
        from fenicsvoid import rheology

        def get(key, default):
            value = getattr(self, key)
            return default if value is None else value

        if self.model == "newtonian":
            return rheology.Newtonian(get("viscosity", 1.0))
        if self.model == "power_law":
            return rheology.PowerLaw(get("consistency", 1.0), get("power_index", 1.0),
                                     get("regularisation", 1e-3) * shear_rate)
        if self.model == "carreau":
            return rheology.Carreau(get("viscosity", 1.0), get("viscosity_infinity", 0.0),
                                    get("relaxation_time", 1.0), get("power_index", 1.0),
                                    get("yasuda_exponent", 2.0))
        return rheology.Cross(get("viscosity", 1.0), get("critical_stress", 1.0),
                              get("power_index", 1.0), get("shift_factor", 1.0))


@dataclasses.dataclass(frozen=True)
class FibreSolverTable:
    """``[solver]`` of the fibre scene: dimension, domain, mesh (units of b), PETSc options.

    ``dimension = 0`` takes it from ``[particle] shape`` (ellipse 2, spheroid 3). A size or
    factor of 0 takes the scene's default for the dimension (:mod:`fenicsvoid.fibre.scene`).
    ``petsc`` and ``snes`` are tables of PETSc options (without prefix) for the linear Stokes
    solver (``fenicsvoid_fibre_stokes_``) and the nonlinear one (``fenicsvoid_fibre_snes_``).
    ``linear`` selects the Newtonian unit-solution solver: ``"lu"`` (default) or ``"iterative"``
    (MINRES + block AMG/pressure-mass preconditioner; ``"iterative-gamg"``, ``"iterative-hypre"``).
    """

    dimension: int = 0
    domain_factor: float = _field(0.0, unit="a")
    h_tip: float = _field(0.0, unit="b")
    h_surface: float = _field(0.0, unit="b")
    h_far: float = _field(0.0, unit="b")
    h_outer: float = _field(0.0, unit="b")
    growth: float = _field(0.0, unit="-")
    geometry_order: int = 2
    quadrature_degree: int = 4
    torque_tolerance: float = _field(1e-8, unit="-")
    continuation_step: float = _field(0.2, unit="-")
    petsc: tuple = _field((), kind="options")
    snes: tuple = _field((), kind="options")
    linear: str = "lu"

    def __post_init__(self):
        if self.linear not in ("lu", "iterative", "iterative-hypre", "iterative-gamg"):
            raise _Invalid("linear", "'lu', 'iterative', 'iterative-hypre' or 'iterative-gamg'",
                           self.linear)
        if self.dimension not in (0, 2, 3):
            raise _Invalid("dimension", "2, 3 or 0 (from [particle] shape)", self.dimension)
        for key in ("domain_factor", "h_tip", "h_surface", "h_far", "h_outer", "growth"):
            value = getattr(self, key)
            if not (value >= 0 and math.isfinite(value)):
                raise _Invalid(key, "a non-negative number (0 = default)", value)
        if 0 < self.domain_factor <= 1:
            raise _Invalid("domain_factor", "R/a > 1 (the particle must fit)", self.domain_factor)
        if self.geometry_order not in (1, 2):
            raise _Invalid("geometry_order", "1 or 2", self.geometry_order)
        if not 1 <= self.quadrature_degree <= 12:
            raise _Invalid("quadrature_degree", "an integer in [1, 12]", self.quadrature_degree)
        if not self.torque_tolerance > 0:
            raise _Invalid("torque_tolerance", "a positive tolerance", self.torque_tolerance)
        if not 0 < self.continuation_step <= 1:
            raise _Invalid("continuation_step", "a step in (0, 1]", self.continuation_step)


def _library_error(err):
    """Turn a library ValueError "key: expected X, found Y" into an _Invalid for that key."""
    text = str(err)
    key, _, rest = text.partition(": ")
    expected, _, found = rest.partition(", found ")
    return _Invalid(key, expected.removeprefix("expected ") or text, found or "")


@dataclasses.dataclass(frozen=True)
class MicroctVolumeTable:
    """``[volume]`` of the microct scene: a volume file, its voxel size, axes and ROIs.

    ``path`` (relative to the case file) is a ``.npy``, a ``.tif``/``.tiff`` (multi-page) or a
    folder of TIFF slices, or raw binary with ``shape`` and ``dtype``; empty means "use
    ``[synthetic]``". ``content = "labels"`` reads a volume already segmented (0 matrix,
    1 fibre, 2 void). ``roi_size = 0`` analyses the whole volume as one ROI; otherwise one cube
    of that side per ``roi_corners`` entry (array indices), named I, II, III, ...
    """

    path: str = ""
    voxel_size: float = _field(1.4e-6, unit="m")
    shape: tuple | None = _field(None, kind="vector", unit="voxel")
    dtype: str = ""
    byte_order: str = "little"
    offset: int = _field(0, unit="byte")
    axes: str = "zyx"
    content: str = "grey"
    roi_size: int = _field(0, unit="voxel")
    roi_corners: tuple = _field((), kind="rows3", unit="voxel")

    def __post_init__(self):
        if not (math.isfinite(self.voxel_size) and self.voxel_size > 0):
            raise _Invalid("voxel_size", "a positive voxel size (m)", self.voxel_size)
        if self.shape is not None:
            if len(self.shape) != 3 or any(v != int(v) or v < 1 for v in self.shape):
                raise _Invalid("shape", "three positive integers [P, M, N]", list(self.shape))
            object.__setattr__(self, "shape", tuple(int(v) for v in self.shape))
        if self.byte_order not in ("little", "big"):
            raise _Invalid("byte_order", "'little' or 'big'", f"'{self.byte_order}'")
        if self.offset < 0:
            raise _Invalid("offset", "a non-negative byte count", self.offset)
        if self.content not in ("grey", "labels"):
            raise _Invalid("content", "'grey' or 'labels'", f"'{self.content}'")
        try:
            microct_parameters._check_axes(self.axes)
        except ValueError as err:
            raise _library_error(err) from None
        if self.roi_size < 0:
            raise _Invalid("roi_size", "a non-negative side in voxels (0 = whole volume)",
                           self.roi_size)
        if self.roi_corners and self.roi_size == 0:
            raise _Invalid("roi_corners", "roi_size > 0 with roi_corners", "roi_size = 0")
        for row in self.roi_corners:
            if any(v != int(v) or v < 0 for v in row):
                raise _Invalid("roi_corners", "non-negative integer indices [p, m, n]",
                               list(row))
        object.__setattr__(self, "roi_corners",
                           tuple(tuple(int(v) for v in row) for row in self.roi_corners))


@dataclasses.dataclass(frozen=True)
class MicroctSyntheticTable(microct_parameters.BeadParameters):
    """``[synthetic]`` of the microct scene: a generated bead (spec 03 §7).

    Used without a ``[volume] path``; the keys and defaults are those of
    :class:`fenicsvoid.microct.parameters.BeadParameters`.
    """

    def __post_init__(self):
        try:
            super().__post_init__()
        except ValueError as err:
            raise _library_error(err) from None


@dataclasses.dataclass(frozen=True)
class MicroctSegmentationTable(microct_parameters.PipelineParameters):
    """``[segmentation]`` of the microct scene: every choice of the pipeline S1–S10.

    The keys and defaults are those of :class:`fenicsvoid.microct.parameters.PipelineParameters`.
    """

    def __post_init__(self):
        try:
            super().__post_init__()
        except ValueError as err:
            raise _library_error(err) from None


# RVE scene tables
# ``scene = "rve"`` (issue 7, spec 04): a voxel RVE from a labels file or the generator, one
# ``[materials.NAME]`` sub-table per phase, the FE solver and the Mori–Tanaka comparison.


_RVE_PHASES = ("matrix", "fibre", "void")
"""Phase names of the rve scene (the micro-CT hand-over's label map, spec 03 §2)."""


@dataclasses.dataclass(frozen=True)
class RveMicrostructureTable:
    """``[microstructure]`` of the rve scene: the voxel labels and the Mori–Tanaka inputs.

    ``voxels`` is an integer ``.npy`` in axis order x, y, z (relative to the case file); empty
    means "use ``[generator]``". ``labels`` maps label values to phase names. ``orientation`` and
    ``aspect_ratio`` feed Mori–Tanaka; when not given they come from the hand-over's
    ``microstructure.json`` next to the labels, or from the generated fibres.
    ``subvolumes = n`` also solves the n³ sub-cubes for the RVE-size dispersion (spec 04 §2.12).
    """

    voxels: str = ""
    voxel_size: float = _field(1.4e-6, unit="m")
    labels: tuple = _field((("0", "matrix"), ("1", "fibre"), ("2", "void")), kind="options")
    void_free: bool = False
    mori_tanaka: bool = True
    closure: str = "HYB1"
    orientation: tuple | None = _field(None, kind="mat3", unit="-")
    aspect_ratio: float = _field(0.0, unit="-")
    aspect_ratio_shape: float = _field(0.0, unit="-")
    subvolumes: int = _field(1, unit="-")

    def __post_init__(self):
        if not (math.isfinite(self.voxel_size) and self.voxel_size > 0):
            raise _Invalid("voxel_size", "a positive voxel size (m)", self.voxel_size)
        seen = {}
        for key, name in self.labels:
            if not (isinstance(key, str) and key.lstrip("-").isdigit()):
                raise _Invalid("labels", "integer label values as keys, e.g. { 0 = \"matrix\" }",
                               f"key '{key}'")
            if name not in _RVE_PHASES:
                raise _Invalid(f"labels.{key}", f"one of {', '.join(_RVE_PHASES)}", f"'{name}'")
            seen[int(key)] = name
        if "matrix" not in seen.values():
            raise _Invalid("labels", "a label mapped to \"matrix\"", _describe(dict(self.labels)))
        if self.orientation is not None:
            a = np.array(self.orientation)
            if (np.abs(a - a.T).max() > 1e-10 or abs(np.trace(a) - 1) > 1e-6
                    or np.linalg.eigvalsh(a).min() < -1e-10):
                raise _Invalid("orientation", "a symmetric positive semi-definite tensor with "
                               "trace 1", [list(r) for r in self.orientation])
        if self.aspect_ratio < 0 or self.aspect_ratio_shape < 0:
            raise _Invalid("aspect_ratio", "a non-negative aspect ratio (0 = from the data)",
                           self.aspect_ratio)
        if self.subvolumes < 1:
            raise _Invalid("subvolumes", "an integer ≥ 1", self.subvolumes)

    @property
    def label_map(self):
        """{label value: phase name}."""
        return {int(k): v for k, v in self.labels}


@dataclasses.dataclass(frozen=True)
class RveGeneratorTable:
    """``[generator]`` of the rve scene: a periodic RSA microstructure (lengths in m).

    Keys as :class:`fenicsvoid.homogenization.generator.GeneratorParameters`, with the fibre and
    void diameters and the longest fibre in metres (converted with ``[microstructure]
    voxel_size``). ``shape = []`` (default) means "no generator".
    """

    shape: tuple | None = _field(None, kind="vector", unit="voxel")
    fibre_fraction: float = _field(0.0665, unit="-")
    fibre_diameter: float = _field(7.0e-6, unit="m")
    aspect_ratio: float = _field(10.0, unit="-")
    aspect_ratio_shape: float = _field(0.0, unit="-")
    max_length: float = _field(0.0, unit="m")
    orientation: tuple = _field(((1 / 3, 0.0, 0.0), (0.0, 1 / 3, 0.0), (0.0, 0.0, 1 / 3)),
                                kind="mat3", unit="-")
    void_fraction: float = _field(0.0, unit="-")
    void_diameter: float = _field(8.4e-6, unit="m")
    void_aspect_ratio: float = _field(1.0, unit="-")
    void_tip_fraction: float = _field(0.0, unit="-")
    seed: int = _field(0, unit="-")
    max_attempts: int = _field(20000, unit="-")

    def __post_init__(self):
        if self.shape is not None and (len(self.shape) != 3
                                       or any(v != int(v) or v < 3 for v in self.shape)):
            raise _Invalid("shape", "three integers ≥ 3 [nx, ny, nz]", list(self.shape))
        if self.shape is not None:
            object.__setattr__(self, "shape", tuple(int(v) for v in self.shape))
        try:
            self.parameters(1.0)
        except ValueError as err:
            raise _library_error(err) from None

    def parameters(self, voxel_size):
        """The :class:`GeneratorParameters` for a voxel edge (m)."""
        from fenicsvoid.homogenization.generator import GeneratorParameters

        return GeneratorParameters(
            shape=self.shape or (32, 32, 32), fibre_fraction=self.fibre_fraction,
            fibre_diameter=self.fibre_diameter / voxel_size, aspect_ratio=self.aspect_ratio,
            aspect_ratio_shape=self.aspect_ratio_shape, max_length=self.max_length / voxel_size,
            orientation=self.orientation, void_fraction=self.void_fraction,
            void_diameter=self.void_diameter / voxel_size,
            void_aspect_ratio=self.void_aspect_ratio, void_tip_fraction=self.void_tip_fraction,
            seed=self.seed, max_attempts=self.max_attempts)


@dataclasses.dataclass(frozen=True)
class RvePhaseTable:
    """``[materials.NAME]``: one phase. Isotropic (E, nu) or, with ``axis``, transversely isotropic.

    For ``axis = "x" | "y" | "z"`` the stiffness is (E along the axis, E_transverse, G_axial,
    nu, nu_transverse) and ``cte``/``conductivity`` are the axial values with their
    ``*_transverse`` counterparts. The void phase needs no keys: it is the soft phase of spec 04
    §2.4 option A (``[solver] void_stiffness_ratio``), with density 0.
    """

    E: float = _field(0.0, unit="Pa")
    nu: float = _field(0.3, unit="-")
    axis: str = ""
    E_transverse: float = _field(0.0, unit="Pa")
    G_axial: float = _field(0.0, unit="Pa")
    nu_transverse: float = _field(0.3, unit="-")
    cte: float = _field(0.0, unit="1/K")
    cte_transverse: float | None = _field(None, kind=float, unit="1/K")
    conductivity: float = _field(0.0, unit="W/m/K")
    conductivity_transverse: float | None = _field(None, kind=float, unit="W/m/K")
    density: float = _field(0.0, unit="kg/m^3")
    specific_heat: float = _field(0.0, unit="J/kg/K")

    def __post_init__(self):
        if self.axis not in ("", "x", "y", "z"):
            raise _Invalid("axis", "'', 'x', 'y' or 'z'", f"'{self.axis}'")
        if self.E < 0 or not -1.0 < self.nu < 0.5:
            raise _Invalid("E", "E ≥ 0 (Pa) and -1 < nu < 0.5", f"E = {self.E}, nu = {self.nu}")
        if self.axis and not (self.E > 0 and self.E_transverse > 0 and self.G_axial > 0):
            raise _Invalid("E_transverse", "E, E_transverse and G_axial > 0 with an axis",
                           f"{self.E}, {self.E_transverse}, {self.G_axial}")
        for name in ("conductivity", "density", "specific_heat"):
            if getattr(self, name) < 0:
                raise _Invalid(name, "a non-negative value", getattr(self, name))


@dataclasses.dataclass(frozen=True)
class RveMaterialsTable:
    """``[materials]``: one sub-table per phase (defaults: Table 4.1, T300 fibre / ABS matrix)."""

    matrix: RvePhaseTable = _field(RvePhaseTable(E=2.55e9, nu=0.35, cte=90.1e-6,
                                                 conductivity=0.175, density=1050.0,
                                                 specific_heat=1865.0), kind=RvePhaseTable)
    fibre: RvePhaseTable = _field(RvePhaseTable(E=230e9, nu=0.20, cte=-0.61e-6,
                                                conductivity=3.06, density=1760.0,
                                                specific_heat=777.0), kind=RvePhaseTable)
    void: RvePhaseTable = _field(RvePhaseTable(), kind=RvePhaseTable)

    def __post_init__(self):
        for name in ("matrix", "fibre"):
            phase = getattr(self, name)
            if not (phase.E > 0 and phase.conductivity > 0):
                raise _Invalid(f"{name}.E", "a solid phase with E > 0 and conductivity > 0",
                               f"E = {phase.E}, conductivity = {phase.conductivity}")


@dataclasses.dataclass(frozen=True)
class RveSolverTable:
    """``[solver]`` of the rve scene (spec 04 §2.4, §2.13, §7).

    ``rtol``: CG tolerance of the block CG over the load cases (1e-4 holds |ΔC_ij| ≤ 1e-6
    |C_ij|: the moduli's error is quadratic in it, :func:`fenicsvoid.homogenization.periodic.
    block_cg`).
    """

    method: str = "auto"
    rtol: float = _field(1e-4, unit="-")
    cell: str = "hexahedron"
    degree: int = _field(1, unit="-")
    void_stiffness_ratio: float = _field(1e-4, unit="-")
    strain: float = _field(0.25, unit="-")
    delta_T: float = _field(65.0, unit="K")
    petsc_options: tuple = _field((), kind="options")

    def __post_init__(self):
        if self.method not in ("auto", "lu", "cg"):
            raise _Invalid("method", "'auto', 'lu' or 'cg'", f"'{self.method}'")
        if not 0 < self.rtol < 1:
            raise _Invalid("rtol", "a relative tolerance in (0, 1)", self.rtol)
        if self.cell not in ("hexahedron", "tetrahedron"):
            raise _Invalid("cell", "'hexahedron' or 'tetrahedron'", f"'{self.cell}'")
        if self.degree not in (1, 2):
            raise _Invalid("degree", "1 or 2", self.degree)
        if not 0 < self.void_stiffness_ratio < 1:
            raise _Invalid("void_stiffness_ratio", "a ratio r in (0, 1) (E_void = r E_matrix)",
                           self.void_stiffness_ratio)
        if self.strain == 0 or self.delta_T == 0:
            raise _Invalid("strain", "non-zero strain and delta_T",
                           f"strain = {self.strain}, delta_T = {self.delta_T}")


def load_rve_labels(case):
    """The voxel labels of an rve case's ``[microstructure] voxels`` file.

    Args:
        case: a :class:`Case` with ``scene = "rve"`` and a ``voxels`` path (relative to the case).

    Returns:
        (nx, ny, nz) integer array, axis order x, y, z.

    Raises:
        CaseError: unreadable file, not a 3-D integer array, a side below 3 voxels, or labels
            missing from ``[microstructure] labels``.
    """
    path = Path(case.microstructure.voxels)
    if not path.is_absolute():
        path = Path(case.path).resolve().parent / path
    key = "[microstructure] voxels"
    try:
        labels = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as err:
        raise CaseError(case.path, key, "a readable .npy file of integer labels",
                        f"{path}: {err}") from None
    if labels.ndim != 3 or not np.issubdtype(labels.dtype, np.integer) or min(labels.shape) < 3:
        raise CaseError(case.path, key, "a 3-D integer array (x, y, z) with sides ≥ 3",
                        f"shape {labels.shape}, dtype {labels.dtype}")
    unknown = sorted(set(np.unique(labels).tolist()) - set(case.microstructure.label_map))
    if unknown:
        raise CaseError(case.path, "[microstructure] labels", "every label value of the voxels "
                        "mapped to a phase", f"unmapped values {unknown[:10]}")
    return labels


def _rve_checks(case):
    """Cross-table rules of the rve scene."""
    micro, gen = case.microstructure, case.generator
    if bool(micro.voxels) == (gen.shape is not None):
        raise CaseError(case.path, "[microstructure] voxels", "either a voxels file or a "
                        "[generator] table with shape (one of the two)",
                        f"voxels = '{micro.voxels}', generator shape = {gen.shape}")
    shape = load_rve_labels(case).shape if micro.voxels else gen.shape
    if min(shape) // micro.subvolumes < 3:
        raise CaseError(case.path, "[microstructure] subvolumes", "sub-cubes of at least 3 "
                        f"voxels per side for a {list(shape)} RVE", micro.subvolumes)


# Deposition scene tables


@dataclasses.dataclass(frozen=True)
class DepositionGeometryTable:
    """``[geometry]`` of the deposition scene: nozzle, gap, bead and process speeds (SI).

    Defaults: spec 07 §9.5, preset L (level flow). ``bead_height = 0`` takes the far-field bead
    thickness from the mass balance ``h_b = U_in W_in / V_s``; a given ``bead_height`` must
    satisfy it to 1e-6 (relative), else the case is refused with the numbers.
    """

    capillary_width: float = _field(3.17e-3, unit="m")
    gap: float = _field(1.20e-3, unit="m")
    inlet_width: float = _field(5.08e-3, unit="m")
    inlet_length: float = _field(10.16e-3, unit="m")
    contraction_angle: float = _field(30.0, unit="deg")
    capillary_length: float = _field(6.34e-3, unit="m")
    bead_length: float = _field(15.0e-3, unit="m")
    bead_height: float = _field(0.0, unit="m")
    inlet_speed: float = _field(0.024, unit="m/s")
    print_speed: float = _field(0.1016, unit="m/s")

    def __post_init__(self):
        for key in ("capillary_width", "gap", "inlet_width", "inlet_length", "capillary_length",
                    "bead_length", "inlet_speed", "print_speed"):
            value = getattr(self, key)
            if not (math.isfinite(value) and value > 0):
                raise _Invalid(key, "a positive number (SI)", value)
        if not 0 < self.contraction_angle < 90:
            raise _Invalid("contraction_angle", "a half-angle in (0, 90) degrees",
                           self.contraction_angle)
        if not self.inlet_width >= self.capillary_width:
            raise _Invalid("inlet_width", f"≥ capillary_width = {self.capillary_width} m",
                           self.inlet_width)
        if not (math.isfinite(self.bead_height) and self.bead_height >= 0):
            raise _Invalid("bead_height", "a bead thickness ≥ 0 m (0 = from the mass balance)",
                           self.bead_height)
        q_in = self.inlet_speed * self.inlet_width
        if self.bead_height > 0:
            q_out = self.print_speed * self.bead_height
            if abs(q_out - q_in) > 1e-6 * q_in:
                raise _Invalid("bead_height", "the mass balance U_in·W_in = V_s·h_b (spec 07 "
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

    h_bulk: float = _field(0.0, unit="m")
    h_corner: float = _field(0.0, unit="m")
    h_contact: float = _field(0.0, unit="m")
    h_surface: float = _field(0.0, unit="m")
    growth: float = _field(0.0, unit="-")
    quadrature_degree: int = 4
    continuation_step: float = _field(0.2, unit="-")
    petsc: tuple = _field((), kind="options")
    snes: tuple = _field((), kind="options")

    def __post_init__(self):
        for key in ("h_bulk", "h_corner", "h_contact", "h_surface", "growth"):
            value = getattr(self, key)
            if not (math.isfinite(value) and value >= 0):
                raise _Invalid(key, "a non-negative number (0 = default)", value)
        if not 1 <= self.quadrature_degree <= 12:
            raise _Invalid("quadrature_degree", "an integer in [1, 12]", self.quadrature_degree)
        if not 0 < self.continuation_step <= 1:
            raise _Invalid("continuation_step", "a step in (0, 1]", self.continuation_step)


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
    """

    mode: str = "computed"
    relaxation: float = _field(0.5, unit="-")
    tolerance: float = _field(1e-3, unit="-")
    move_tolerance: float = _field(1e-4, unit="D")
    max_step: float = _field(0.05, unit="D")
    max_iterations: int = 60
    contact_slip_cells: float = _field(2.0, unit="h_contact")
    contact_friction: float = _field(0.0, unit="-")
    exclude_radius: float = _field(0.05, unit="D")

    def __post_init__(self):
        if self.mode not in ("computed", "fixed"):
            raise _Invalid("mode", "'computed' or 'fixed'", f"'{self.mode}'")
        if not 0 < self.relaxation <= 1:
            raise _Invalid("relaxation", "β in (0, 1]", self.relaxation)
        for key in ("tolerance", "move_tolerance", "max_step"):
            if not getattr(self, key) > 0:
                raise _Invalid(key, "a positive number", getattr(self, key))
        if self.max_iterations < 1:
            raise _Invalid("max_iterations", "an integer ≥ 1", self.max_iterations)
        for key in ("contact_slip_cells", "contact_friction", "exclude_radius"):
            if not getattr(self, key) >= 0:
                raise _Invalid(key, "a number ≥ 0", getattr(self, key))


# Multiscale scene tables
# ``scene = "multiscale"`` (issue 6, spec 07 §2–4): the deposition tables for the macro flow plus
# ``[multiscale]`` for the streamlines, the fibre models and the void-nucleation risk.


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

    n_streamlines: int = _field(22, unit="-")
    initial_angles: int = _field(13, unit="-")
    domain_factor: float = _field(0.0, unit="-")
    volume_fraction: float = _field(0.084, unit="-")
    aspect_ratio: float = _field(6.0, unit="-")
    semi_major: float = _field(42e-6, unit="m")
    feature_fea: bool = True
    critical_pressure: float = _field(-101325.0, unit="Pa")
    rtol: float = _field(1e-8, unit="-")
    corner_radius: float = _field(0.05, unit="D")

    def __post_init__(self):
        if not (math.isfinite(self.corner_radius) and self.corner_radius >= 0):
            raise _Invalid("corner_radius", "a non-negative radius in units of D (spec 07 §1.7)",
                           self.corner_radius)
        if self.n_streamlines < 4:
            raise _Invalid("n_streamlines", "an integer ≥ 4 (ψ4 is a feature streamline)",
                           self.n_streamlines)
        if self.initial_angles < 1:
            raise _Invalid("initial_angles", "an integer ≥ 1", self.initial_angles)
        if self.domain_factor != 0 and not self.domain_factor > 1:
            raise _Invalid("domain_factor", "0 (computed) or m > 1", self.domain_factor)
        if not 0 < self.volume_fraction < 0.5:
            raise _Invalid("volume_fraction", "a fibre volume fraction in (0, 0.5)",
                           self.volume_fraction)
        if not self.aspect_ratio > 1:
            raise _Invalid("aspect_ratio", "r_e > 1 (a prolate fibre)", self.aspect_ratio)
        if not (self.semi_major > 0 and math.isfinite(self.semi_major)):
            raise _Invalid("semi_major", "a positive half-length a (m)", self.semi_major)
        if not math.isfinite(self.critical_pressure):
            raise _Invalid("critical_pressure", "a finite gauge pressure (Pa)",
                           self.critical_pressure)
        if not 0 < self.rtol < 1e-2:
            raise _Invalid("rtol", "a relative tolerance in (0, 1e-2)", self.rtol)


SCENE_TABLES = {
    "jeffery": {"flow": FlowTable, "particle": ParticleTable, "fluid": FluidTable,
                "time": TimeTable, "jeffery": JefferyTable, "output": OutputTable},
    "fibre": {"flow": FlowTable, "particle": ParticleTable, "fluid": FibreFluidTable,
              "solver": FibreSolverTable, "time": TimeTable, "output": OutputTable},
    "orientation": {"flow": OrientationFlowTable, "orientation": OrientationTable,
                    "time": OrientationTimeTable, "output": OutputTable},
    "microct": {"volume": MicroctVolumeTable, "synthetic": MicroctSyntheticTable,
                "segmentation": MicroctSegmentationTable, "output": OutputTable},
    "rve": {"microstructure": RveMicrostructureTable, "generator": RveGeneratorTable,
            "materials": RveMaterialsTable, "solver": RveSolverTable, "output": OutputTable},
    "deposition": {"geometry": DepositionGeometryTable, "fluid": FibreFluidTable,
                   "solver": DepositionSolverTable, "free_surface": DepositionFreeSurfaceTable,
                   "output": OutputTable},
    "multiscale": {"geometry": DepositionGeometryTable, "fluid": FibreFluidTable,
                   "solver": DepositionSolverTable, "free_surface": DepositionFreeSurfaceTable,
                   "multiscale": MultiscaleTable, "output": OutputTable},
}
"""Tables each runnable scene reads; a table not listed is an error."""


@dataclasses.dataclass(frozen=True)
class Case:
    """A validated case: scene, title, one frozen table per concern, and the file it came from."""

    scene: str
    title: str
    tables: dict
    path: str

    def __getattr__(self, name):
        tables = self.__dict__.get("tables", {})
        if name in tables:
            return tables[name]
        raise AttributeError(name)

    def as_dict(self):
        """The case as plain data (defaults filled in), for the summary's echo."""
        out = {"scene": self.scene, "title": self.title}
        out.update({name: dataclasses.asdict(table) for name, table in self.tables.items()})
        return out


def load_gradient_file(case):
    """The per-point velocity gradients of an orientation case's ``[flow] L_file``.

    Args:
        case: a :class:`Case` whose ``[flow]`` has ``L_file`` (relative to the case file).

    Returns:
        (N, 3, 3) array, 1/s.

    Raises:
        CaseError: unreadable file, wrong shape or non-finite values.
    """
    path = Path(case.flow.L_file)
    if not path.is_absolute():
        path = Path(case.path).resolve().parent / path
    key = "[flow] L_file"
    try:
        L = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as err:
        raise CaseError(case.path, key, "a readable .npy file", f"{path}: {err}") from None
    if L.ndim == 2:
        L = L[None]
    if L.ndim != 3 or L.shape[1:] != (3, 3) or L.shape[0] == 0:
        raise CaseError(case.path, key, "an array of shape (N, 3, 3)", f"shape {L.shape}")
    if not np.issubdtype(L.dtype, np.number) or not np.all(np.isfinite(L)):
        raise CaseError(case.path, key, "finite numbers", "NaN, inf or non-numbers")
    return np.asarray(L, dtype=float)


def _scene_checks(case):
    """Cross-table rules of each scene."""
    if case.scene == "multiscale" and case.fluid.model != "newtonian":
        raise CaseError(case.path, "[fluid] model", "'newtonian' (the multiscale chain of this "
                        "version drives the fibre models with a Newtonian macro flow; run "
                        "scene = 'deposition' for a shear-thinning melt)", f"'{case.fluid.model}'")
    if case.scene == "rve":
        _rve_checks(case)
        return
    if case.scene == "microct":
        if case.volume.path and case.synthetic != MicroctSyntheticTable():
            raise CaseError(case.path, "[synthetic]", "either [volume] path or [synthetic], "
                            "not both", f"path = '{case.volume.path}' and a [synthetic] table")
        if (case.volume.path
                and not case.volume.path.lower().endswith((".npy", ".tif", ".tiff"))
                and (case.volume.shape is None or not case.volume.dtype)
                and not (Path(case.path).resolve().parent / case.volume.path).is_dir()):
            raise CaseError(case.path, "[volume] shape", "shape and dtype for a raw volume",
                            f"shape = {case.volume.shape}, dtype = '{case.volume.dtype}'")
        return
    if case.scene == "orientation":
        if case.flow.type == "file":
            load_gradient_file(case)
        opts = case.orientation
        if opts.dimension == 2 and not isinstance(opts.initial, str):
            a0 = np.array(opts.initial)
            if np.abs(a0[0]).max() > 0 or abs(np.trace(a0[1:, 1:]) - 1) > 1e-10:
                raise CaseError(case.path, "[orientation] initial", "for dimension = 2 a "
                                "tensor in the (X2, X3) plane (zero first row and column)",
                                [list(r) for r in opts.initial])
        return
    if case.scene == "fibre":
        dim = {"ellipse": 2, "spheroid": 3}[case.particle.shape]
        if case.solver.dimension not in (0, dim):
            raise CaseError(case.path, "[solver] dimension", f"{dim} for [particle] shape = "
                            f"'{case.particle.shape}' (or 0)", case.solver.dimension)
        return
    if case.scene == "jeffery" and case.fluid.model != "newtonian":
        raise CaseError(case.path, "[fluid] model", "'newtonian' (Jeffery's solution is "
                        "Newtonian; shear-thinning needs scene = 'fibre')", f"'{case.fluid.model}'")
    if case.scene == "jeffery" and case.particle.shape == "ellipse":
        theta = case.particle.angles[1]
        if abs(math.cos(theta)) > 1e-12:
            key = "direction" if case.particle.direction is not None else "orientation"
            raise CaseError(case.path, f"[particle] {key}", "an axis in the (X2, X3) flow plane "
                            "for the 2D ellipse (theta = ±pi/2, i.e. p1 = 0)",
                            f"theta = {theta:.6g} rad")


def parse_case(data, path="<case>"):
    """Validate a parsed TOML document into a :class:`Case`.

    Args:
        data: the TOML document as a dict.
        path: file name used in error messages.

    Returns:
        The validated case.

    Raises:
        CaseError: on the first problem found.
    """
    if "scene" not in data:
        raise CaseError(path, "scene", f"one of {', '.join(SCENE_TABLES)}", "nothing (missing key)")
    scene = data["scene"]
    if not isinstance(scene, str):
        raise CaseError(path, "scene", "a string", _describe(scene))
    if scene not in SCENE_TABLES:
        planned = " (planned, not in this version)" if scene in SCENES_PLANNED else ""
        raise CaseError(path, "scene", f"one of {', '.join(SCENE_TABLES)}", f"'{scene}'{planned}")
    title = data.get("title", "")
    if not isinstance(title, str):
        raise CaseError(path, "title", "a string", _describe(title))
    allowed = SCENE_TABLES[scene]
    for key in data:
        if key not in ("scene", "title", *allowed):
            close = difflib.get_close_matches(key, allowed, n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            raise CaseError(path, key, f"one of scene, title, {', '.join(allowed)} for scene "
                            f"'{scene}'", f"unknown key '{key}'{hint}")
    tables = {name: _build(cls, data.get(name, {}), file=path, table=name)
              for name, cls in allowed.items()}
    case = Case(scene=scene, title=title, tables=tables, path=str(path))
    _scene_checks(case)
    return case


def load_case(path):
    """Read and validate a case file.

    Args:
        path: a TOML case file.

    Returns:
        The validated :class:`Case`.

    Raises:
        CaseError: unreadable file, invalid TOML, or an invalid case.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as err:
        raise CaseError(path, "file", "a readable TOML case file", err.strerror) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise CaseError(path, "TOML syntax", "valid TOML", str(err)) from None
    return parse_case(data, path)


def bundled_cases():
    """The case files shipped in ``cases/``, as (path, scene, title), sorted by name."""
    root = Path(__file__).resolve().parent.parent / "cases"
    out = []
    for path in sorted(root.glob("*.toml")):
        try:
            data = tomllib.loads(path.read_text(encoding="utf-8"))
        except (OSError, tomllib.TOMLDecodeError):
            data = {}
        out.append((path, data.get("scene", "?"), data.get("title", "")))
    return out
