# SPDX-License-Identifier: MIT
"""Case tables of ``scene = "orientation"``.

The tables: ``[flow]``, ``[orientation]``, ``[time]``, ``[output]``.

* ``[flow]`` reads a flow type or a custom ``L`` as the shared table
  (:class:`fenicsvoid.case_tables.FlowTable`), or ``L_file`` (an (N, 3, 3) .npy relative to the
  case file, read and checked when the case is loaded by :func:`load_gradient_file`; it
  excludes ``type`` and ``L``).
* ``[orientation]``: model, closure, shape and the model's parameters, which are optional keys
  accepted only for the models that have them. The closure is checked against the registry of
  :mod:`fenicsvoid.orientation.closures` for the table's dimension (an ambiguous name such as
  ``HYBRID`` is refused there, with both meanings).
* ``[time]`` for the transient (``dt = 0``: DOP853, ``dt > 0``: RK4).

Cross-table rules (:func:`check`): an ``L_file`` is readable, (N, 3, 3) and finite; with
``dimension = 2`` an initial tensor lies in the flow–gradient plane ((X2, X3), or (x1, x2) with
``[flow] frame = "field"``); a fixed-step transient
(``transient = true``, ``dt > 0``) takes at most :data:`MAX_TRANSIENT_STEPS` steps
(``ceil(t_end/dt)``, as :func:`fenicsvoid.orientation.transient.rk4` counts them; the scene
integrates the transient of point 0 only, so the count does not grow with the points).
"""

import dataclasses
import difflib
import math
from pathlib import Path

import numpy as np

from fenicsvoid import kinematics
from fenicsvoid.case_tables import FlowTable, OutputTable, bytes_text, count_text
from fenicsvoid.cases import CaseError, Invalid, field, keyed_error

__all__ = ["BYTES_PER_STEP", "MAX_TRANSIENT_STEPS", "ORIENTATION_MODEL_KEYS", "TABLES",
           "OrientationFlowTable", "OrientationTable", "OrientationTimeTable", "check",
           "load_gradient_file"]

MAX_TRANSIENT_STEPS = 1_000_000
"""Fixed RK4 steps a transient may take: ≈ 0.5 GB of history at :data:`BYTES_PER_STEP`, and
already hours of model evaluations (17 ms a step for FT + IBOF in 3D)."""

BYTES_PER_STEP = 542
"""Peak bytes per RK4 step of the scene's transient (the step lists, the tensor history and
the CSV columns; tracemalloc over 3000 steps of FT + IBOF in 3D)."""


@dataclasses.dataclass(frozen=True)
class OrientationFlowTable(FlowTable):
    """``[flow]`` of the orientation scene: a type, a custom L, or ``L_file`` = an (N, 3, 3) .npy.

    ``frame`` (:data:`fenicsvoid.kinematics.FRAMES`) is the frame of the custom ``L``, of the
    gradients of ``L_file``, of ``[orientation] initial`` and of every tensor and direction the
    run reports: ``"dissertation"`` (default; shear ``v3 = γ̇ X2``) or ``"field"`` (shear
    ``v1 = γ̇ x2``, the frame of fiberoripy). A named flow type keeps its meaning in either.

    ``L_file`` (a path relative to the case file) holds one velocity gradient per material point
    (1/s); it excludes ``type`` and ``L``. The file itself is read and checked by
    :func:`load_gradient_file` when the case is loaded (shape, finite values).
    """

    type: str | None = field(None, kind=str)
    L_file: str | None = field(None, kind=str)

    def __post_init__(self):
        if self.L_file is not None:
            if self.type not in (None, "file"):
                raise Invalid("L_file", "either type or L_file, not both",
                              f"type = '{self.type}' and L_file")
            if self.L is not None:
                raise Invalid("L_file", "either L or L_file, not both", "both")
            if not self.L_file.endswith(".npy"):
                raise Invalid("L_file", "a .npy file holding an (N, 3, 3) array",
                              f"'{self.L_file}'")
            object.__setattr__(self, "type", "file")
            return
        if self.type == "file":
            raise Invalid("type", "L_file = '<file>.npy' with type = 'file'", "no L_file")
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
    aspect_ratio: float | None = field(None, kind=float, unit="-")
    shape_factor: float | None = field(None, kind=float, unit="-")
    initial: object = field("isotropic", kind="str_or_mat3", unit="-")
    transient: bool = False
    tolerance: float = field(1e-10, unit="-")
    max_iterations: int = 50
    C_I: float | None = field(None, kind=float, unit="-")
    k: float | None = field(None, kind=float, unit="-")
    alpha_R: float | None = field(None, kind=float, unit="-")
    beta_R: float | None = field(None, kind=float, unit="-")
    b: tuple | None = field(None, kind="vector", unit="-")
    C_M: float | None = field(None, kind=float, unit="-")
    iard_form: str | None = field(None, kind=str)
    Omega: float | None = field(None, kind=float, unit="-")
    w: float | None = field(None, kind=float, unit="-")
    D_z: float | None = field(None, kind=float, unit="-")
    n_hat: tuple | None = field(None, kind="vec3", unit="-")
    D_principal: tuple | None = field(None, kind="vector", unit="-")
    U0: float | None = field(None, kind=float, unit="-")

    def __post_init__(self):
        from fenicsvoid.orientation import closures, models

        if self.model not in models.MODELS:
            close = difflib.get_close_matches(self.model, list(models.MODELS), n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            raise Invalid("model", f"one of {', '.join(models.MODELS)}", f"'{self.model}'{hint}")
        if self.dimension not in (2, 3):
            raise Invalid("dimension", "2 or 3", self.dimension)
        try:
            closures.closure(self.closure, dim=self.dimension)
        except ValueError as err:
            raise Invalid("closure", f"a closure defined in {self.dimension}-D",
                          str(err)) from None
        if self.aspect_ratio is not None and self.shape_factor is not None:
            raise Invalid("shape_factor", "either aspect_ratio or shape_factor, not both", "both")
        if not (self.tolerance > 0 and math.isfinite(self.tolerance)):
            raise Invalid("tolerance", "a positive relative residual tolerance", self.tolerance)
        if self.max_iterations < 1:
            raise Invalid("max_iterations", "an integer ≥ 1", self.max_iterations)
        allowed = models.model_parameters(self.model)
        for key in ORIENTATION_MODEL_KEYS:
            if getattr(self, key) is not None and key not in allowed:
                raise Invalid(key, f"no '{key}' for model '{self.model}' (its parameters: "
                              f"{', '.join(allowed) or 'none'})", getattr(self, key))
        if isinstance(self.initial, str):
            if self.initial != "isotropic":
                raise Invalid("initial", "'isotropic' or a 3×3 orientation tensor",
                              f"'{self.initial}'")
        else:
            a0 = np.array(self.initial)
            lam = np.linalg.eigvalsh(0.5 * (a0 + a0.T))
            if (not np.allclose(a0, a0.T, atol=1e-12) or abs(np.trace(a0) - 1) > 1e-10
                    or lam.min() < -1e-12 or lam.max() > 1 + 1e-12):
                raise Invalid("initial", "a symmetric 3×3 tensor with unit trace and "
                              "eigenvalues in [0, 1]", [list(r) for r in self.initial])
        try:
            self.build_model()
        except ValueError as err:
            raise keyed_error(err, "a valid model parameter") from None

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

    t_end: float = field(0.0, unit="s")
    dt: float = field(0.0, unit="s")
    steady_tolerance: float = field(1e-8, unit="-")

    def __post_init__(self):
        if not (self.t_end >= 0 and math.isfinite(self.t_end)):
            raise Invalid("t_end", "a non-negative time (s; 0 = until steady)", self.t_end)
        if not (self.dt >= 0 and math.isfinite(self.dt)):
            raise Invalid("dt", "a non-negative step (s; 0 = adaptive DOP853)", self.dt)
        if self.dt > 0 and self.t_end == 0:
            raise Invalid("t_end", "a positive end time with a fixed step dt", self.t_end)
        if not self.steady_tolerance > 0:
            raise Invalid("steady_tolerance", "a positive tolerance", self.steady_tolerance)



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



TABLES = {"flow": OrientationFlowTable, "orientation": OrientationTable,
          "time": OrientationTimeTable, "output": OutputTable}
"""Tables of the orientation scene; a table not listed is an error."""


def check(case):
    """Cross-table rules of the orientation scene (module docstring).

    Raises:
        CaseError: an unreadable or invalid ``L_file``, a 2-D initial tensor out of plane, or a
            fixed-step transient beyond :data:`MAX_TRANSIENT_STEPS`.
    """
    if case.flow.type == "file":
        load_gradient_file(case)
    opts = case.orientation
    if opts.dimension == 2 and not isinstance(opts.initial, str):
        a0 = kinematics.from_frame(np.array(opts.initial), case.flow.frame)
        if np.abs(a0[0]).max() > 0 or abs(np.trace(a0[1:, 1:]) - 1) > 1e-10:
            plane = ("the (x1, x2) plane (zero third row and column)"
                     if case.flow.frame == "field"
                     else "the (X2, X3) plane (zero first row and column)")
            raise CaseError(case.path, "[orientation] initial", "for dimension = 2 a "
                            f"tensor in {plane}", [list(r) for r in opts.initial])
    tm = case.time
    if opts.transient and tm.dt > 0:
        ratio = tm.t_end / tm.dt
        steps = math.ceil(ratio - 1e-12) if math.isfinite(ratio) else math.inf
        if steps > MAX_TRANSIENT_STEPS:
            limit = bytes_text(MAX_TRANSIENT_STEPS * BYTES_PER_STEP)
            raise CaseError(case.path, "[time] dt", f"at most {MAX_TRANSIENT_STEPS} RK4 steps "
                            f"({limit} of history at {BYTES_PER_STEP} B per step; dt = 0 "
                            "integrates adaptively by DOP853)", f"dt = {tm.dt:.6g} s gives "
                            f"{count_text(steps)} steps over t_end = {tm.t_end:.6g} s (≈ "
                            f"{bytes_text(steps * BYTES_PER_STEP)} of history)")
