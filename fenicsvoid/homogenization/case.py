# SPDX-License-Identifier: MIT
"""Case tables of ``scene = "rve"`` (issue 7, spec 04).

The tables: ``[microstructure]``, ``[generator]``, ``[materials]``, ``[solver]``, ``[output]``.

A voxel RVE from a labels file or the generator, one ``[materials.NAME]`` sub-table per phase,
the FE solver and the Mori–Tanaka comparison. ``[microstructure] closure`` is checked against
the registry of :mod:`fenicsvoid.orientation.closures` (3-D) when the case is loaded, not when
Mori–Tanaka runs after the FE solves. ``[solver] strain`` and ``delta_T`` are finite and
non-zero; densities and specific heats finite and ≥ 0 (the engine refuses NaN and inf).

Cross-table rules (:func:`check`): exactly one of a ``voxels`` file and a ``[generator]`` shape;
the voxels file is a readable 3-D integer array whose labels are all mapped
(:func:`load_rve_labels`); ``subvolumes`` leaves sub-cubes of at least 3 voxels; the FE
homogenization fits this machine's physical memory (:func:`fe_memory`: the displacement DOFs,
3 per node, one node per voxel for degree 1 and eight for degree 2 on the periodic voxel mesh,
at :data:`BYTES_PER_DOF`).
"""

import dataclasses
import math
from pathlib import Path

import numpy as np

from fenicsvoid.case_tables import OutputTable, check_memory, count_text
from fenicsvoid.cases import CaseError, Invalid, describe, field, library_error
from fenicsvoid.orientation import closures

__all__ = ["BYTES_PER_DOF", "TABLES", "RveGeneratorTable", "RveMaterialsTable",
           "RveMicrostructureTable", "RvePhaseTable", "RveSolverTable", "check", "fe_memory",
           "load_rve_labels"]

BYTES_PER_DOF = 4700
"""Peak resident memory per displacement DOF of the FE homogenization, summed over the ranks
(:data:`fenicsvoid.homogenization.periodic.UNSMOOTHED_MIN_DOFS`: 4.7 kB at 96³ with smoothed
GAMG, 3.0 kB at 128³ unsmoothed; the larger is used)."""

_RVE_PHASES = ("matrix", "fibre", "void")
"""Phase names of the rve scene (the micro-CT hand-over's label map, spec 03 §2)."""


@dataclasses.dataclass(frozen=True)
class RveMicrostructureTable:
    """``[microstructure]`` of the rve scene: the voxel labels and the Mori–Tanaka inputs.

    ``voxels`` is a file of integer labels (relative to the case file) in any format the
    micro-CT reader reads: ``.npy``, a multi-page ``.tif``/``.tiff``, a folder of TIFF slices,
    ``.h5``/``.hdf5`` or a zarr store (``dataset`` names its array when there are several; raw
    binary needs shape and dtype: convert it with ``fenicsvoid convert`` first). Empty means
    "use ``[generator]``". ``axes`` is the physical axis of each array axis
    (:func:`fenicsvoid.microct.io.parse_axes`): the default ``"xyz"`` is the hand-over's
    ``.npy``; a TIFF stack, slices along z, is ``"zyx"``. ``labels`` maps label values to
    phase names. ``orientation`` and
    ``aspect_ratio`` feed Mori–Tanaka; when not given they come from the hand-over's
    ``microstructure.json`` next to the labels, or from the generated fibres.
    ``subvolumes = n`` also solves the n³ sub-cubes for the RVE-size dispersion (spec 04 §2.12).
    """

    voxels: str = ""
    axes: str = "xyz"
    dataset: str = ""
    voxel_size: float = field(1.4e-6, unit="m")
    labels: tuple = field((("0", "matrix"), ("1", "fibre"), ("2", "void")), kind="options")
    void_free: bool = False
    mori_tanaka: bool = True
    closure: str = "HYB1"
    orientation: tuple | None = field(None, kind="mat3", unit="-")
    aspect_ratio: float = field(0.0, unit="-")
    aspect_ratio_shape: float = field(0.0, unit="-")
    subvolumes: int = field(1, unit="-")

    def __post_init__(self):
        if not (math.isfinite(self.voxel_size) and self.voxel_size > 0):
            raise Invalid("voxel_size", "a positive voxel size (m)", self.voxel_size)
        from fenicsvoid.microct.io import parse_axes

        try:
            parse_axes(self.axes)
        except ValueError:
            raise Invalid("axes", "a permutation of x, y, z such as \"xyz\" or \"zyx\" (a '-' "
                          "before an axis reverses it)", f"'{self.axes}'") from None
        seen = {}
        for key, name in self.labels:
            if not (isinstance(key, str) and key.lstrip("-").isdigit()):
                raise Invalid("labels", "integer label values as keys, e.g. { 0 = \"matrix\" }",
                              f"key '{key}'")
            if name not in _RVE_PHASES:
                raise Invalid(f"labels.{key}", f"one of {', '.join(_RVE_PHASES)}", f"'{name}'")
            seen[int(key)] = name
        if "matrix" not in seen.values():
            raise Invalid("labels", "a label mapped to \"matrix\"", describe(dict(self.labels)))
        if self.orientation is not None:
            a = np.array(self.orientation)
            if (np.abs(a - a.T).max() > 1e-10 or abs(np.trace(a) - 1) > 1e-6
                    or np.linalg.eigvalsh(a).min() < -1e-10):
                raise Invalid("orientation", "a symmetric positive semi-definite tensor with "
                              "trace 1", [list(r) for r in self.orientation])
        if self.aspect_ratio < 0 or self.aspect_ratio_shape < 0:
            raise Invalid("aspect_ratio", "a non-negative aspect ratio (0 = from the data)",
                          self.aspect_ratio)
        if self.subvolumes < 1:
            raise Invalid("subvolumes", "an integer ≥ 1", self.subvolumes)
        try:
            closures.closure(self.closure, dim=3)
        except ValueError as err:
            raise Invalid("closure", "a closure of fenicsvoid.orientation.closures defined in "
                          "3-D", str(err)) from None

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

    shape: tuple | None = field(None, kind="vector", unit="voxel")
    fibre_fraction: float = field(0.0665, unit="-")
    fibre_diameter: float = field(7.0e-6, unit="m")
    aspect_ratio: float = field(10.0, unit="-")
    aspect_ratio_shape: float = field(0.0, unit="-")
    max_length: float = field(0.0, unit="m")
    orientation: tuple = field(((1 / 3, 0.0, 0.0), (0.0, 1 / 3, 0.0), (0.0, 0.0, 1 / 3)),
                               kind="mat3", unit="-")
    void_fraction: float = field(0.0, unit="-")
    void_diameter: float = field(8.4e-6, unit="m")
    void_aspect_ratio: float = field(1.0, unit="-")
    void_tip_fraction: float = field(0.0, unit="-")
    seed: int = field(0, unit="-")
    max_attempts: int = field(20000, unit="-")

    def __post_init__(self):
        if self.shape is not None and (len(self.shape) != 3
                                       or any(v != int(v) or v < 3 for v in self.shape)):
            raise Invalid("shape", "three integers ≥ 3 [nx, ny, nz]", list(self.shape))
        if self.shape is not None:
            object.__setattr__(self, "shape", tuple(int(v) for v in self.shape))
        try:
            self.parameters(1.0)
        except ValueError as err:
            raise library_error(err) from None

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

    E: float = field(0.0, unit="Pa")
    nu: float = field(0.3, unit="-")
    axis: str = ""
    E_transverse: float = field(0.0, unit="Pa")
    G_axial: float = field(0.0, unit="Pa")
    nu_transverse: float = field(0.3, unit="-")
    cte: float = field(0.0, unit="1/K")
    cte_transverse: float | None = field(None, kind=float, unit="1/K")
    conductivity: float = field(0.0, unit="W/m/K")
    conductivity_transverse: float | None = field(None, kind=float, unit="W/m/K")
    density: float = field(0.0, unit="kg/m^3")
    specific_heat: float = field(0.0, unit="J/kg/K")

    def __post_init__(self):
        if self.axis not in ("", "x", "y", "z"):
            raise Invalid("axis", "'', 'x', 'y' or 'z'", f"'{self.axis}'")
        if self.E < 0 or not -1.0 < self.nu < 0.5:
            raise Invalid("E", "E ≥ 0 (Pa) and -1 < nu < 0.5", f"E = {self.E}, nu = {self.nu}")
        if self.axis and not (self.E > 0 and self.E_transverse > 0 and self.G_axial > 0):
            raise Invalid("E_transverse", "E, E_transverse and G_axial > 0 with an axis",
                          f"{self.E}, {self.E_transverse}, {self.G_axial}")
        for name in ("conductivity", "density", "specific_heat"):
            if not getattr(self, name) >= 0:
                raise Invalid(name, "a non-negative value", getattr(self, name))


@dataclasses.dataclass(frozen=True)
class RveMaterialsTable:
    """``[materials]``: one sub-table per phase (defaults: Table 4.1, T300 fibre / ABS matrix)."""

    matrix: RvePhaseTable = field(RvePhaseTable(E=2.55e9, nu=0.35, cte=90.1e-6,
                                                conductivity=0.175, density=1050.0,
                                                specific_heat=1865.0), kind=RvePhaseTable)
    fibre: RvePhaseTable = field(RvePhaseTable(E=230e9, nu=0.20, cte=-0.61e-6,
                                               conductivity=3.06, density=1760.0,
                                               specific_heat=777.0), kind=RvePhaseTable)
    void: RvePhaseTable = field(RvePhaseTable(), kind=RvePhaseTable)

    def __post_init__(self):
        for name in ("matrix", "fibre"):
            phase = getattr(self, name)
            if not (phase.E > 0 and phase.conductivity > 0):
                raise Invalid(f"{name}.E", "a solid phase with E > 0 and conductivity > 0",
                              f"E = {phase.E}, conductivity = {phase.conductivity}")


@dataclasses.dataclass(frozen=True)
class RveSolverTable:
    """``[solver]`` of the rve scene (spec 04 §2.4, §2.13, §7).

    ``rtol``: CG tolerance of the block CG over the load cases (1e-4 holds ``|ΔC_ij|`` ≤ 1e-6
    ``|C_ij|``: the moduli's error is quadratic in it, :func:`fenicsvoid.homogenization.periodic.
    block_cg`).
    """

    method: str = "auto"
    rtol: float = field(1e-4, unit="-")
    cell: str = "hexahedron"
    degree: int = field(1, unit="-")
    void_stiffness_ratio: float = field(1e-4, unit="-")
    strain: float = field(0.25, unit="-")
    delta_T: float = field(65.0, unit="K")
    petsc_options: tuple = field((), kind="options")

    def __post_init__(self):
        if self.method not in ("auto", "lu", "cg"):
            raise Invalid("method", "'auto', 'lu' or 'cg'", f"'{self.method}'")
        if not 0 < self.rtol < 1:
            raise Invalid("rtol", "a relative tolerance in (0, 1)", self.rtol)
        if self.cell not in ("hexahedron", "tetrahedron"):
            raise Invalid("cell", "'hexahedron' or 'tetrahedron'", f"'{self.cell}'")
        if self.degree not in (1, 2):
            raise Invalid("degree", "1 or 2", self.degree)
        if not 0 < self.void_stiffness_ratio < 1:
            raise Invalid("void_stiffness_ratio", "a ratio r in (0, 1) (E_void = r E_matrix)",
                          self.void_stiffness_ratio)
        if self.strain == 0:
            raise Invalid("strain", "a non-zero finite strain", self.strain)
        if self.delta_T == 0:
            raise Invalid("delta_T", "a non-zero finite temperature change (K)", self.delta_T)


TABLES = {"microstructure": RveMicrostructureTable, "generator": RveGeneratorTable,
          "materials": RveMaterialsTable, "solver": RveSolverTable, "output": OutputTable}
"""Tables of the rve scene; a table not listed is an error."""


def load_rve_labels(case):
    """The voxel labels of an rve case's ``[microstructure] voxels`` file.

    Args:
        case: a :class:`fenicsvoid.cases.Case` with ``scene = "rve"`` and a ``voxels`` path
            (relative to the case file).

    Returns:
        (nx, ny, nz) integer array, axis order x, y, z (``[microstructure] axes`` applied).

    Raises:
        CaseError: unreadable file, not a 3-D integer array, a side below 3 voxels, or labels
            missing from ``[microstructure] labels``.
    """
    from fenicsvoid.microct import io

    micro = case.microstructure
    path = Path(micro.voxels)
    if not path.is_absolute():
        path = Path(case.path).resolve().parent / path
    key = "[microstructure] voxels"
    try:
        labels = io.to_xyz(np.asarray(io.read_volume(path, dataset=micro.dataset)), micro.axes)
    except (OSError, ValueError) as err:
        raise CaseError(case.path, key, "a readable file of integer labels (.npy, .tif/.tiff, "
                        "a folder of TIFF slices, .h5/.hdf5 or zarr)",
                        f"{path}: {err}") from None
    if labels.ndim != 3 or not np.issubdtype(labels.dtype, np.integer) or min(labels.shape) < 3:
        raise CaseError(case.path, key, "a 3-D integer array (x, y, z) with sides ≥ 3",
                        f"shape {labels.shape}, dtype {labels.dtype}")
    unknown = sorted(set(np.unique(labels).tolist()) - set(case.microstructure.label_map))
    if unknown:
        raise CaseError(case.path, "[microstructure] labels", "every label value of the voxels "
                        "mapped to a phase", f"unmapped values {unknown[:10]}")
    return labels


def fe_memory(shape, degree):
    """``(dofs, bytes)`` of the FE homogenization of an RVE of ``shape`` voxels (estimate).

    Args:
        shape: (nx, ny, nz) voxels.
        degree: 1 or 2 (``[solver] degree``).

    Returns:
        The displacement DOFs (3 per node; nodes per voxel 1 or 8 on the periodic mesh) and
        their memory at :data:`BYTES_PER_DOF`.
    """
    dofs = 3 * math.prod(int(n) for n in shape) * (1 if degree == 1 else 8)
    return dofs, dofs * BYTES_PER_DOF


def check(case):
    """Cross-table rules of the rve scene (module docstring).

    Raises:
        CaseError: both or neither of a voxels file and a generator, an invalid voxels file,
            sub-cubes below 3 voxels, or an RVE beyond the physical memory.
    """
    micro, gen = case.microstructure, case.generator
    if bool(micro.voxels) == (gen.shape is not None):
        raise CaseError(case.path, "[microstructure] voxels", "either a voxels file or a "
                        "[generator] table with shape (one of the two)",
                        f"voxels = '{micro.voxels}', generator shape = {gen.shape}")
    shape = load_rve_labels(case).shape if micro.voxels else gen.shape
    if min(shape) // micro.subvolumes < 3:
        raise CaseError(case.path, "[microstructure] subvolumes", "sub-cubes of at least 3 "
                        f"voxels per side for a {list(shape)} RVE", micro.subvolumes)
    dofs, estimate = fe_memory(shape, case.solver.degree)
    key = "[microstructure] voxels" if micro.voxels else "[generator] shape"
    check_memory(case, key, estimate, f"{list(shape)} voxels, degree {case.solver.degree}: "
                 f"{count_text(dofs)} displacement DOFs × {BYTES_PER_DOF} B")
