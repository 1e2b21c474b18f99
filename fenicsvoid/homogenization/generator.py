# SPDX-License-Identifier: MIT
"""Periodic synthetic microstructures as voxel labels (issue 7, spec 04 §6 planning target).

Random sequential addition (RSA) of straight cylindrical fibres with a target volume fraction, an
aspect-ratio distribution and a second-order orientation tensor, wrapped periodically, then
spherical or spheroidal voids (some of them at fibre tips). Labels: 0 matrix, 1 fibre, 2 void, in
axis order x, y, z (``labels[ix, iy, iz]``), as the ``rve`` scene and the micro-CT hand-over use.
Also the analytic phantoms of the validation cases (laminate, square fibre prism, centred sphere).

Choices the spec leaves open (each is a parameter, recorded in the ``rve`` summary):

* **Overlap** is tested on voxels: a candidate fibre is rejected if any of its voxels is already
  fibre (no minimum gap); wrapping is by index modulo the RVE size, so a fibre crossing a face
  re-enters through the opposite one. Fibres are added until the voxel-counted fibre fraction
  reaches the target (the last fibre overshoots it by at most its own volume), or the attempts
  run out (then a RuntimeError says how far it got — no silent shortfall).
* **Orientation.** Directions are drawn from an angular central Gaussian ``p = Bg/|Bg|``,
  g ~ N(0, I), whose covariance is fixed-point-iterated in the eigenframe of the target a_ij
  until the Monte-Carlo second moment of the sample matches it (to ~1e-3); a_ij of the placed
  fibres is reported (length-weighted, eq. 3.5), since a finite sample and overlap rejection
  bias it.
* **Aspect ratio.** ``aspect_ratio_shape = 0`` gives every fibre ``aspect_ratio``; > 0 draws from
  the Weibull of eq. 4.59 with shape and scale (E8: shape 1.65, scale 22.72 for ROI-II), truncated
  to [1, ``max_length``/d]. ``max_length`` defaults to the smallest RVE edge: a longer fibre can
  overlap its own periodic image.
* **Voids** are spheroids with axis along the fibre (tip voids) or along a random direction;
  they take matrix voxels only. ``void_tip_fraction`` of the void count is centred at fibre tips
  (the dissertation's tip voids, spec 03).
"""

from dataclasses import asdict, dataclass

import numpy as np

__all__ = ["GeneratorParameters", "Microstructure", "generate", "laminate", "fibre_prism",
           "centred_sphere", "orientation_sampler"]

MATRIX, FIBRE, VOID = 0, 1, 2


@dataclass(frozen=True)
class GeneratorParameters:
    """Parameters of :func:`generate` (lengths in voxels unless stated).

    Attributes:
        shape: RVE size in voxels (nx, ny, nz).
        fibre_fraction: target fibre volume fraction θ_f (-).
        fibre_diameter: fibre diameter, voxels (7 µm / 1.4 µm = 5 in the text).
        aspect_ratio: fixed aspect ratio l/d, or the Weibull scale if ``aspect_ratio_shape > 0``.
        aspect_ratio_shape: Weibull shape (0 = fixed aspect ratio).
        max_length: longest fibre, voxels (0 = the smallest RVE edge).
        orientation: target second-order orientation tensor a_ij (3, 3), trace 1.
        void_fraction: target void volume fraction θ_v (-).
        void_diameter: void equivalent diameter, voxels.
        void_aspect_ratio: void spheroid aspect ratio (1 = sphere).
        void_tip_fraction: share of voids centred at fibre tips (0 … 1).
        seed: random seed.
        max_attempts: RSA attempts before giving up.
    """

    shape: tuple = (32, 32, 32)
    fibre_fraction: float = 0.0665
    fibre_diameter: float = 5.0
    aspect_ratio: float = 10.0
    aspect_ratio_shape: float = 0.0
    max_length: float = 0.0
    orientation: tuple = ((1 / 3, 0.0, 0.0), (0.0, 1 / 3, 0.0), (0.0, 0.0, 1 / 3))
    void_fraction: float = 0.0
    void_diameter: float = 6.0
    void_aspect_ratio: float = 1.0
    void_tip_fraction: float = 0.0
    seed: int = 0
    max_attempts: int = 20000

    def __post_init__(self):
        shape = tuple(int(v) for v in self.shape)
        if len(shape) != 3 or min(shape) < 3:
            raise ValueError(f"shape: expected three sizes ≥ 3 voxels, found {self.shape}")
        object.__setattr__(self, "shape", shape)
        for name in ("fibre_fraction", "void_fraction"):
            value = getattr(self, name)
            if not 0.0 <= value < 1.0:
                raise ValueError(f"{name}: expected a fraction in [0, 1), found {value}")
        if self.fibre_fraction + self.void_fraction >= 1.0:
            raise ValueError("fibre_fraction + void_fraction: expected < 1, found "
                             f"{self.fibre_fraction + self.void_fraction}")
        for name in ("fibre_diameter", "aspect_ratio", "void_diameter", "void_aspect_ratio"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name}: expected a positive number, found {getattr(self, name)}")
        if self.aspect_ratio_shape < 0 or self.max_length < 0:
            raise ValueError("aspect_ratio_shape and max_length: expected ≥ 0")
        if not 0.0 <= self.void_tip_fraction <= 1.0:
            raise ValueError(f"void_tip_fraction: expected 0 … 1, found {self.void_tip_fraction}")
        a = np.asarray(self.orientation, float)
        if a.shape != (3, 3) or not np.allclose(a, a.T, atol=1e-12) \
                or abs(np.trace(a) - 1) > 1e-6 or np.linalg.eigvalsh(a).min() < -1e-12:
            raise ValueError("orientation: expected a symmetric positive semi-definite 3×3 "
                             f"tensor with trace 1, found {a.tolist()}")
        if self.max_attempts < 1:
            raise ValueError(f"max_attempts: expected ≥ 1, found {self.max_attempts}")


@dataclass
class Microstructure:
    """A generated RVE.

    Attributes:
        labels: uint8 (nx, ny, nz), 0 matrix / 1 fibre / 2 void.
        fibres: (n, 7) rows [cx, cy, cz, px, py, pz, length] in voxels (centre, unit axis).
        volume_fractions: voxel-counted {"matrix", "fibre", "void"}.
        orientation_tensor: length-weighted a_ij of the placed fibres (eq. 3.5).
        aspect_ratio_mean: mean l/d of the placed fibres.
        attempts: RSA attempts used.
        parameters: the :class:`GeneratorParameters` as a dict.
    """

    labels: np.ndarray
    fibres: np.ndarray
    volume_fractions: dict
    orientation_tensor: np.ndarray
    aspect_ratio_mean: float
    attempts: int
    parameters: dict


def orientation_sampler(a, rng, *, iterations=30, samples=40000):
    """A sampler of unit vectors whose second moment ⟨pp⟩ is the orientation tensor ``a``.

    Angular central Gaussian with covariance Σ = R diag(σ) Rᵀ, R the eigenvectors of a; σ is
    fixed-point iterated, σ_i ← σ_i λ_i / m_i, with m_i the Monte-Carlo moments (fixed seed).

    Args:
        a: target orientation tensor (3, 3), trace 1.
        rng: ``numpy.random.Generator``.
        iterations: fixed-point iterations.
        samples: Monte-Carlo sample size of each iteration.

    Returns:
        callable n → (n, 3) unit vectors.
    """
    lam, R = np.linalg.eigh(np.asarray(a, float))
    lam = np.clip(lam, 1e-9, None)
    lam /= lam.sum()
    g = np.random.default_rng(12345).standard_normal((samples, 3))
    sigma = lam.copy()
    for _ in range(iterations):
        p = g * np.sqrt(sigma)
        p /= np.linalg.norm(p, axis=1, keepdims=True)
        m = (p ** 2).mean(axis=0)
        sigma = sigma * lam / m
        sigma /= sigma.sum()

    def draw(n):
        q = rng.standard_normal((n, 3)) * np.sqrt(sigma)
        q /= np.linalg.norm(q, axis=1, keepdims=True)
        return q @ R.T

    return draw


def _cylinder_voxels(centre, axis, length, radius, shape):
    """Periodically wrapped voxel indices (flat) whose centres lie in a cylinder."""
    half = 0.5 * length
    ends = np.array([centre - half * axis, centre + half * axis])
    lo = np.floor(ends.min(axis=0) - radius).astype(int)
    hi = np.ceil(ends.max(axis=0) + radius).astype(int)
    ax = [np.arange(lo[k], hi[k] + 1) for k in range(3)]
    X = np.stack(np.meshgrid(*ax, indexing="ij"), axis=-1).reshape(-1, 3)
    d = X + 0.5 - centre
    t = d @ axis
    radial = d - t[:, None] * axis
    inside = (np.abs(t) <= half) & (np.einsum("ij,ij->i", radial, radial) <= radius ** 2)
    idx = np.mod(X[inside], shape)
    return np.ravel_multi_index(idx.T, shape)


def _spheroid_voxels(centre, axis, a_ax, a_tr, shape):
    """Periodically wrapped voxel indices (flat) whose centres lie in a spheroid."""
    r = max(a_ax, a_tr)
    lo, hi = np.floor(centre - r).astype(int), np.ceil(centre + r).astype(int)
    ax = [np.arange(lo[k], hi[k] + 1) for k in range(3)]
    X = np.stack(np.meshgrid(*ax, indexing="ij"), axis=-1).reshape(-1, 3)
    d = X + 0.5 - centre
    t = d @ axis
    radial2 = np.einsum("ij,ij->i", d, d) - t ** 2
    inside = (t / a_ax) ** 2 + radial2 / a_tr ** 2 <= 1.0
    idx = np.mod(X[inside], shape)
    return np.ravel_multi_index(idx.T, shape)


def generate(params):
    """Generate a periodic fibre/void microstructure by RSA (module docstring).

    Args:
        params: :class:`GeneratorParameters`.

    Returns:
        :class:`Microstructure`.

    Raises:
        RuntimeError: the target fractions were not reached within ``max_attempts``.
    """
    p = params
    shape = np.array(p.shape)
    n_vox = int(np.prod(shape))
    rng = np.random.default_rng(p.seed)
    draw_direction = orientation_sampler(p.orientation, rng)
    labels = np.zeros(n_vox, dtype=np.uint8)
    max_len = p.max_length if p.max_length > 0 else float(shape.min())
    radius = 0.5 * p.fibre_diameter
    target_f = int(round(p.fibre_fraction * n_vox))
    fibres, n_f, attempts = [], 0, 0
    while n_f < target_f:
        if attempts >= p.max_attempts:
            raise RuntimeError(f"fibre RSA: reached θ_f = {n_f / n_vox:.4f} of "
                               f"{p.fibre_fraction} after {attempts} attempts (jammed: lower "
                               "the fraction or the aspect ratio, or raise max_attempts)")
        attempts += 1
        if p.aspect_ratio_shape > 0:
            ar = p.aspect_ratio * rng.weibull(p.aspect_ratio_shape)
        else:
            ar = p.aspect_ratio
        length = float(np.clip(ar * p.fibre_diameter, p.fibre_diameter, max_len))
        axis = draw_direction(1)[0]
        centre = rng.random(3) * shape
        vox = np.unique(_cylinder_voxels(centre, axis, length, radius, tuple(shape)))
        if vox.size == 0 or np.any(labels[vox] == FIBRE):
            continue
        labels[vox] = FIBRE
        n_f += vox.size
        fibres.append(np.concatenate([centre, axis, [length]]))
    fibres = np.array(fibres).reshape(-1, 7)
    target_v = int(round(p.void_fraction * n_vox))
    n_v = 0
    a_tr = 0.5 * p.void_diameter / p.void_aspect_ratio ** (1 / 3)  # equal-volume spheroid
    a_ax = a_tr * p.void_aspect_ratio
    void_attempts = 0
    while n_v < target_v:
        if void_attempts >= p.max_attempts:
            raise RuntimeError(f"void RSA: reached θ_v = {n_v / n_vox:.4f} of "
                               f"{p.void_fraction} after {void_attempts} attempts")
        void_attempts += 1
        at_tip = len(fibres) > 0 and rng.random() < p.void_tip_fraction
        if at_tip:
            f = fibres[rng.integers(len(fibres))]
            sign = 1.0 if rng.random() < 0.5 else -1.0
            axis = f[3:6]
            centre = f[:3] + sign * (0.5 * f[6] + a_ax) * axis
        else:
            axis = draw_direction(1)[0]
            centre = rng.random(3) * shape
        vox = np.unique(_spheroid_voxels(centre, axis, a_ax, a_tr, tuple(shape)))
        vox = vox[labels[vox] == MATRIX]
        if vox.size == 0:
            continue
        labels[vox] = VOID
        n_v += vox.size
    labels = labels.reshape(tuple(shape))
    counts = np.bincount(labels.ravel(), minlength=3) / n_vox
    if len(fibres):
        w = fibres[:, 6] / fibres[:, 6].sum()
        a2 = np.einsum("n,ni,nj->ij", w, fibres[:, 3:6], fibres[:, 3:6])
        ar_mean = float(np.mean(fibres[:, 6] / p.fibre_diameter))
    else:
        a2, ar_mean = np.full((3, 3), np.nan), float("nan")
    params_dict = asdict(p)
    return Microstructure(labels, fibres,
                          {"matrix": counts[0], "fibre": counts[1], "void": counts[2]},
                          a2, ar_mean, attempts + void_attempts, params_dict)


def laminate(shape, layers, *, axis=2):
    """Layers normal to ``axis`` on voxel planes (validation V3).

    Args:
        shape: (nx, ny, nz).
        layers: phase label of each plane along ``axis`` (length shape[axis]).
        axis: layer normal, 0/1/2.

    Returns:
        uint8 labels (nx, ny, nz).
    """
    layers = np.asarray(layers, dtype=np.uint8)
    if layers.size != shape[axis]:
        raise ValueError(f"layers: expected {shape[axis]} labels, found {layers.size}")
    view = [1, 1, 1]
    view[axis] = -1
    return np.broadcast_to(layers.reshape(view), tuple(shape)).copy()


def fibre_prism(shape, width, *, axis=0):
    """A square fibre prism of ``width`` voxels along ``axis``, centred (validation V6)."""
    labels = np.zeros(tuple(shape), dtype=np.uint8)
    sl = [slice(None)] * 3
    for k in range(3):
        if k != axis:
            start = (shape[k] - width) // 2
            sl[k] = slice(start, start + width)
    labels[tuple(sl)] = FIBRE
    return labels


def centred_sphere(n, fraction, *, label=FIBRE):
    """A sphere of volume fraction ``fraction`` centred in an n³ cube (V8–V10).

    Voxels whose centres lie inside the sphere of radius (3 c n³ / 4π)^(1/3).
    """
    r = (3.0 * fraction * n ** 3 / (4.0 * np.pi)) ** (1 / 3)
    c = (np.arange(n) + 0.5 - 0.5 * n)
    X, Y, Z = np.meshgrid(c, c, c, indexing="ij")
    labels = np.zeros((n, n, n), dtype=np.uint8)
    labels[X ** 2 + Y ** 2 + Z ** 2 <= r ** 2] = label
    return labels
