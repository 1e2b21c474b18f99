# SPDX-License-Identifier: MIT
"""Every choice of the micro-CT pipeline the dissertation leaves open, with its default.

Spec 03 §6 A4: the text gives no filter size, k-means options, Frangi scales, intensity
adjustment, stitching thresholds, extension cap, cluster count or connectivity. Each one is a
field of :class:`PipelineParameters`; the defaults are those of spec 03 §3, and every result
records the parameter set it was computed with. This module imports nothing heavy, so the case
reader can take its defaults from here (defaults live in the Python API only, STYLE §1).

Lengths are in voxels unless the name says otherwise (``fibre_diameter`` is in m, since the
voxel size is a property of the scan); ``stitch_gap``, ``stitch_offset`` and
``extension_cap`` are multiples of the fibre diameter d_f in voxels.
"""

import dataclasses
import math

__all__ = ["DENOISE", "FIBRE_INTENSITY", "NAMED_ORIENTATIONS", "SEGMENT_SPLITS",
           "THRESHOLD_METHODS", "TIP_REGIONS", "BeadParameters", "PipelineParameters",
           "check_orientation_tensor"]

DENOISE = ("none", "outlier_median", "median")
"""S1 options: off (default, the scan was filtered in reconstruction, l. 723), the outlier
median of spec 03 §3, or a plain 3×3×3 median."""

THRESHOLD_METHODS = ("min_error", "kmeans", "multiotsu")
"""S3 options: presence tests against the Gaussian matrix peak with minimum-error thresholds
(default: a rare or absent phase is not made a class of noise), 1-D Lloyd k-means on the
histogram (``imsegkmeans3``, the dissertation's) or multi-Otsu."""

FIBRE_INTENSITY = ("distance", "grey")
"""S5(a) options: Euclidean distance transform of the component, or contrast-stretched grey."""

SEGMENT_SPLITS = ("line", "spectral")
"""§4.6 options: recursive split at the farthest point from the fitted line (default), or
spectral clustering of the skeleton points (the dissertation's ``spectralcluster``)."""

TIP_REGIONS = ("fibre", "phase", "ball")
"""S7/A5 options: ball ∩ same fibre (default), ball ∩ fibre phase, the whole ball."""


def _meta(kind=None, unit=""):
    return {"kind": kind, "unit": unit}


@dataclasses.dataclass(frozen=True)
class PipelineParameters:
    """Parameters of S1–S10 (spec 03 §3–4); the defaults are the spec's.

    Attributes:
        denoise: S1, one of :data:`DENOISE`.
        outlier_tau: S1 outlier threshold τ in grey units; 0 means 3·1.4826·MAD(v − med).
        method: S3 classifier, one of :data:`THRESHOLD_METHODS`; the default is not the
            dissertation's k-means, which makes a void class of matrix noise when voids are
            rare or absent (:mod:`fenicsvoid.microct.segment`); on well-separated grey levels
            (the bundled case's) both give the same labels.
        bins: S3 histogram bins (≥ 1024 per spec 03 §3).
        connectivity: S4/S8 neighbourhood, 6, 18 or 26 (MATLAB ``bwlabeln`` default 26).
        fibre_diameter: d_f, m (7.0 µm, l. 1022).
        frangi_sigmas: S5(b) Hessian scales, voxels.
        fibre_intensity: S5(a), one of :data:`FIBRE_INTENSITY`.
        cluster_factor: a fibre component is a cluster (and goes through Frangi) when its raw
            skeleton branches or its volume exceeds this multiple of π(d_f/2)²·(extent + d_f).
        min_branch: S5(d) spurs shorter than this (voxels) are pruned.
        stitch_gap: S5(e) largest end gap, × d_f.
        stitch_angle: S5(e) largest angle between fragment directions, degrees.
        stitch_offset: S5(e) largest lateral offset of the axes, × d_f.
        extension_cap: S5(g) longest end extension, × d_f.
        straight_tol: §4.6 segment split tolerance (max distance from the fitted line), voxels.
        segment_split: §4.6 splitting of skeletons into straight segments, one of
            :data:`SEGMENT_SPLITS`.
        spectral_width: affinity width of the spectral split, × d_f.
        tip_radius: S7 r_tip, voxels (5, l. 737).
        border: S7 border exclusion, voxels (5, l. 741).
        aspect_ratio_min: S7 "AR < 3": a fragment below it is a tip as a whole.
        tip_region: S7/A5, one of :data:`TIP_REGIONS`.
        contact_gap: S8 dilation radius, voxels (1; 2 for blurred data, A5).
        min_void_voxels: A12 smallest void component kept (1 = no filter).
        min_fibre_voxels: smallest fibre component analysed (1 = no filter).
        sphericity_mc: also compute the marching-cubes sphericity (§4.4, not the dissertation's).
        structure_sigma, structure_rho: derivative and integration scales (voxels) of the
            structure-tensor orientation cross-check (§4.6, not the dissertation's);
            ``structure_rho = 0`` turns it off.
        rve_divisions: §8.7 sub-volume partitions m (m³ cubes each).
        tie_tolerance: §8.8 relative tie tolerance on ``|δϑ_f|`` for the characteristic RVE.
    """

    denoise: str = "none"
    outlier_tau: float = dataclasses.field(default=0.0, metadata=_meta(float, "grey"))
    method: str = "min_error"
    bins: int = 1024
    connectivity: int = 26
    fibre_diameter: float = dataclasses.field(default=7.0e-6, metadata=_meta(float, "m"))
    frangi_sigmas: tuple = dataclasses.field(default=(1.0, 1.5, 2.0),
                                             metadata=_meta("vector", "voxel"))
    fibre_intensity: str = "distance"
    cluster_factor: float = dataclasses.field(default=1.5, metadata=_meta(float, "-"))
    min_branch: int = 3
    stitch_gap: float = dataclasses.field(default=2.0, metadata=_meta(float, "d_f"))
    stitch_angle: float = dataclasses.field(default=15.0, metadata=_meta(float, "deg"))
    stitch_offset: float = dataclasses.field(default=0.5, metadata=_meta(float, "d_f"))
    extension_cap: float = dataclasses.field(default=2.0, metadata=_meta(float, "d_f"))
    straight_tol: float = dataclasses.field(default=1.0, metadata=_meta(float, "voxel"))
    segment_split: str = "line"
    spectral_width: float = dataclasses.field(default=1.0, metadata=_meta(float, "d_f"))
    tip_radius: float = dataclasses.field(default=5.0, metadata=_meta(float, "voxel"))
    border: int = 5
    aspect_ratio_min: float = dataclasses.field(default=3.0, metadata=_meta(float, "-"))
    tip_region: str = "fibre"
    contact_gap: int = 1
    min_void_voxels: int = 1
    min_fibre_voxels: int = 1
    sphericity_mc: bool = True
    structure_sigma: float = dataclasses.field(default=1.0, metadata=_meta(float, "voxel"))
    structure_rho: float = dataclasses.field(default=2.0, metadata=_meta(float, "voxel"))
    rve_divisions: tuple = dataclasses.field(default=(5.0, 3.0, 2.0),
                                             metadata=_meta("vector", "-"))
    tie_tolerance: float = dataclasses.field(default=0.005, metadata=_meta(float, "-"))

    def __post_init__(self):
        choices = {"denoise": DENOISE, "method": THRESHOLD_METHODS,
                   "fibre_intensity": FIBRE_INTENSITY, "tip_region": TIP_REGIONS,
                   "segment_split": SEGMENT_SPLITS}
        for name, allowed in choices.items():
            if getattr(self, name) not in allowed:
                raise ValueError(f"{name}: expected one of {', '.join(allowed)}, found "
                                 f"{getattr(self, name)!r}")
        if self.connectivity not in (6, 18, 26):
            raise ValueError(f"connectivity: expected 6, 18 or 26, found {self.connectivity}")
        if self.bins < 16:
            raise ValueError(f"bins: expected an integer ≥ 16, found {self.bins}")
        positive = ("fibre_diameter", "cluster_factor", "stitch_gap", "stitch_offset",
                    "extension_cap", "straight_tol", "tip_radius", "aspect_ratio_min",
                    "spectral_width")
        for name in positive:
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name}: expected a positive finite number, found {value}")
        if not (0 <= self.stitch_angle <= 90):
            raise ValueError(f"stitch_angle: expected an angle in [0, 90] degrees, found "
                             f"{self.stitch_angle}")
        if not (self.outlier_tau >= 0 and math.isfinite(self.outlier_tau)):
            raise ValueError(f"outlier_tau: expected a threshold ≥ 0 (0 = automatic), found "
                             f"{self.outlier_tau}")
        if not self.frangi_sigmas or min(self.frangi_sigmas) <= 0:
            raise ValueError(f"frangi_sigmas: expected positive scales (voxels), found "
                             f"{self.frangi_sigmas}")
        for name in ("min_branch", "border", "min_void_voxels", "min_fibre_voxels"):
            if getattr(self, name) < (0 if name == "border" else 1):
                raise ValueError(f"{name}: expected an integer ≥ {0 if name == 'border' else 1},"
                                 f" found {getattr(self, name)}")
        if not (math.isfinite(self.structure_sigma) and self.structure_sigma > 0
                and math.isfinite(self.structure_rho) and self.structure_rho >= 0):
            raise ValueError(f"structure_rho: expected structure_sigma > 0 and structure_rho "
                             f"≥ 0 (0 = off), found {self.structure_sigma}, "
                             f"{self.structure_rho}")
        if self.contact_gap < 1:
            raise ValueError(f"contact_gap: expected an integer ≥ 1, found {self.contact_gap}")
        divisions = tuple(self.rve_divisions)
        if not divisions or any(d != int(d) or d < 1 for d in divisions):
            raise ValueError(f"rve_divisions: expected positive integers, found {divisions}")
        object.__setattr__(self, "rve_divisions", tuple(float(d) for d in divisions))
        object.__setattr__(self, "frangi_sigmas", tuple(float(s) for s in self.frangi_sigmas))
        if not (0 <= self.tie_tolerance < 1):
            raise ValueError(f"tie_tolerance: expected a relative tolerance in [0, 1), found "
                             f"{self.tie_tolerance}")

    def fibre_diameter_voxels(self, spacing):
        """d_f in voxels for a voxel size ``spacing`` (m)."""
        return self.fibre_diameter / spacing

    def as_dict(self):
        """The parameter set as plain data (recorded with every result, A4)."""
        return dataclasses.asdict(self)


def check_orientation_tensor(tensor, *, name="orientation"):
    """Validate a second-order orientation tensor: symmetric 3×3, unit trace, eigenvalues ≥ 0.

    Returns:
        The tensor as a tuple of three row tuples.

    Raises:
        ValueError: naming ``name``.
    """
    rows = [list(map(float, r)) for r in tensor]
    if len(rows) != 3 or any(len(r) != 3 for r in rows):
        raise ValueError(f"{name}: expected a 3×3 orientation tensor, found {rows}")
    sym = all(abs(rows[i][j] - rows[j][i]) <= 1e-12 for i in range(3) for j in range(3))
    trace = rows[0][0] + rows[1][1] + rows[2][2]
    # eigenvalues ≥ 0 ⇔ principal minors ≥ 0 (symmetric matrix)
    minors = [rows[i][i] for i in range(3)]
    minors += [rows[i][i] * rows[j][j] - rows[i][j] ** 2 for i in range(3) for j in range(i + 1, 3)]
    det = (rows[0][0] * (rows[1][1] * rows[2][2] - rows[1][2] * rows[2][1])
           - rows[0][1] * (rows[1][0] * rows[2][2] - rows[1][2] * rows[2][0])
           + rows[0][2] * (rows[1][0] * rows[2][1] - rows[1][1] * rows[2][0]))
    if not sym or abs(trace - 1) > 1e-9 or min(minors) < -1e-12 or det < -1e-12:
        raise ValueError(f"{name}: expected a symmetric 3×3 tensor with unit trace and "
                         f"eigenvalues ≥ 0, found {rows}")
    return tuple(tuple(r) for r in rows)


def _diag(*values):
    return tuple(tuple(values[i] if i == j else 0.0 for j in range(3)) for i in range(3))


NAMED_ORIENTATIONS = {"isotropic": _diag(1 / 3, 1 / 3, 1 / 3), "x": _diag(1.0, 0.0, 0.0),
                      "y": _diag(0.0, 1.0, 0.0), "z": _diag(0.0, 0.0, 1.0),
                      "xy": _diag(0.5, 0.5, 0.0), "xz": _diag(0.5, 0.0, 0.5),
                      "yz": _diag(0.0, 0.5, 0.5)}
"""Orientation laws of the generator by name (physical frame)."""


def _check_axes(axes):
    letters = axes.replace("-", "") if isinstance(axes, str) else ""
    if sorted(letters) != ["x", "y", "z"] or len(axes) - len(letters) > 3 or "--" in axes \
            or axes.endswith("-"):
        raise ValueError(f"axes: expected a permutation of x, y, z such as 'zyx' (a '-' "
                         f"before a letter flips it), found {axes!r}")


@dataclasses.dataclass(frozen=True)
class BeadParameters:
    """Parameters of :func:`synthetic_bead` (spec 03 §7); lengths in m unless noted.

    Attributes:
        size: cube side, voxels.
        voxel_size: voxel side h, m.
        fibre_fraction: target ϑ_f.
        void_fraction: target ϑ_v.
        fibre_diameter: d_f, m.
        aspect_ratio: fixed r = l/d_f; 0 draws r from Weibull(shape, scale).
        aspect_ratio_shape, aspect_ratio_scale: the Weibull law (A7).
        aspect_ratio_min: draws below it are redrawn (r ≥ 1).
        orientation: target a_ij (3, 3) in the physical frame (x, y, z), or a name:
            ``"isotropic"`` (I/3), ``"x"``/``"y"``/``"z"`` (aligned), ``"xy"``/``"xz"``/``"yz"``
            (planar random); names are replaced by their tensor.
        axes: array-axes mapping (see :mod:`fenicsvoid.microct.io`).
        void_shares: volume shares (tip, flank, matrix) of the void fraction.
        tip_void_diameter, flank_void_diameter, matrix_void_diameter: median equivalent
            diameters, m.
        void_size_sigma: log-SD of the void diameters.
        void_aspect_ratio: spheroid axial/equatorial semi-axis ratio (1 = sphere).
        gap: least axis-to-axis clearance beyond d_f, and matrix-void clearance, voxels.
        interior_margin: 0 lets fibres leave through the faces (as in a cut ROI); > 0 keeps
            every fibre axis end at least this many voxels inside every face (a
            controlled scene, V13: no end near the S7 border rule).
        blur: partial-volume Gaussian σ_b, voxels.
        noise: Gaussian σ_n, grey units (levels 0.2/0.5/0.8).
        outliers: salt-and-pepper fraction.
        dtype: ``"uint8"``, ``"uint16"`` or ``"float32"``.
        seed: RNG seed.
    """

    size: int = 128
    voxel_size: float = dataclasses.field(default=1.4e-6, metadata=_meta(float, "m"))
    fibre_fraction: float = 0.07
    void_fraction: float = 0.11
    fibre_diameter: float = 7.0e-6
    aspect_ratio: float = 0.0
    aspect_ratio_shape: float = 1.65
    aspect_ratio_scale: float = 22.72
    aspect_ratio_min: float = 2.0
    orientation: object = dataclasses.field(default="isotropic", metadata=_meta("str_or_mat3"))
    axes: str = "zyx"
    void_shares: tuple = dataclasses.field(default=(0.90, 0.07, 0.03), metadata=_meta("vector"))
    tip_void_diameter: float = 21e-6
    flank_void_diameter: float = 8e-6
    matrix_void_diameter: float = 3.4e-6
    void_size_sigma: float = 0.2
    void_aspect_ratio: float = 1.0
    gap: float = 2.0
    interior_margin: float = 0.0
    blur: float = 0.0
    noise: float = 0.02
    outliers: float = 0.0
    dtype: str = "uint8"
    seed: int = 0

    def __post_init__(self):
        if self.size < 8:
            raise ValueError(f"size: expected at least 8 voxels, found {self.size}")
        for name in ("voxel_size", "fibre_diameter", "aspect_ratio_shape", "aspect_ratio_scale",
                     "tip_void_diameter", "flank_void_diameter", "matrix_void_diameter",
                     "void_aspect_ratio"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name}: expected a positive number, found {v}")
        for name in ("fibre_fraction", "void_fraction"):
            v = getattr(self, name)
            if not 0 <= v < 0.5:
                raise ValueError(f"{name}: expected a fraction in [0, 0.5), found {v}")
        shares = tuple(float(x) for x in self.void_shares)
        if len(shares) != 3 or min(shares) < 0 or abs(sum(shares) - 1) > 1e-9:
            raise ValueError(f"void_shares: expected three non-negative shares (tip, flank, "
                             f"matrix) summing to 1, found {tuple(self.void_shares)}")
        if self.aspect_ratio < 0 or self.aspect_ratio_min < 1:
            raise ValueError(f"aspect_ratio: expected ≥ 0 (0 = Weibull) with aspect_ratio_min "
                             f"≥ 1, found {self.aspect_ratio}, {self.aspect_ratio_min}")
        for name in ("gap", "interior_margin", "blur", "noise", "outliers",
                     "void_size_sigma"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"{name}: expected ≥ 0, found {getattr(self, name)}")
        if self.outliers >= 1:
            raise ValueError(f"outliers: expected a fraction < 1, found {self.outliers}")
        if self.dtype not in ("uint8", "uint16", "float32"):
            raise ValueError(f"dtype: expected uint8, uint16 or float32, found {self.dtype!r}")
        _check_axes(self.axes)
        if isinstance(self.orientation, str):
            if self.orientation not in NAMED_ORIENTATIONS:
                raise ValueError(f"orientation: expected a 3×3 tensor or one of "
                                 f"{', '.join(NAMED_ORIENTATIONS)}, found {self.orientation!r}")
            object.__setattr__(self, "orientation", NAMED_ORIENTATIONS[self.orientation])
        object.__setattr__(self, "orientation",
                           check_orientation_tensor(self.orientation, name="orientation"))
        object.__setattr__(self, "void_shares", shares)


