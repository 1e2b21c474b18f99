# SPDX-License-Identifier: MIT
"""Two-step Mori–Tanaka–Benveniste homogenisation of short-fibre composites (spec 04 §3).

Step 1 (unidirectional, eqs. 4.36–4.37, 4.44, 4.46–4.47): every inclusion phase ``p`` (fibre
spheroids along local axis 1, spherical voids, ...) gets the dilute strain concentration
``B_p = [I4 + Π_p : (C_m⁻¹ : C_p − I4)]⁻¹`` with the Eshelby tensor ``Π_p`` of
:mod:`.eshelby` in the matrix ν_m, and

    B̃ = θ_m I4 + Σ_p θ_p B_p,   C_UD = [θ_m C_m + Σ_p θ_p C_p : B_p] : B̃⁻¹.

Step 1b (length averaging, eq. 4.38, 4.45, 4.49): ``C = Σ_n w_n C_UD(a_r^n)``, and the same bins
and weights for ``[C:α]`` and κ. Step 2 (orientation averaging, eqs. 4.39–4.40, 4.42–4.43,
4.50–4.51): Advani–Tucker with a second-order tensor ``a`` and a closure ``a4(a)`` from
:mod:`fenicsvoid.orientation.closures`; then ``Ĉ : α̂ = ⟨C:α⟩`` (4.41).

All tensor algebra is done in Mandel notation (6×6, orthonormal basis, spec 04 §0); inputs and
outputs are Voigt matrices (Pa) and 3×3 tensors.

Choices the spec leaves open [impl], recorded here:

* **Thermal stress of the UD composite** (eq. 4.44). With ``β_r = C_r : α_r`` the code uses
  ``β_UD = Σ_r θ_r β_r : A_r`` with the MT strain concentration ``A_r = B_r : B̃⁻¹``, i.e.
  ``β_UD,ij = [θ_m β_m + Σ_p θ_p β_p : B_p]_kl (B̃⁻¹)_klij`` — the bracket contracted on its first
  index pair with B̃⁻¹ (spec: "B̃⁻ᵀ applied to the bracket"). This is the Benveniste–Dvorak form
  of Levin's theorem; for two phases it equals Levin's exact relation with the MT compliance to
  machine precision (tested). The spec's literal ``C_p:B_p:α_p`` (B_p contracted with α_p on
  its right) differs from it for non-spherical inclusions and does not satisfy Levin; it is
  not used.
* **Voids** are a zero-stiffness, zero-conductivity phase (spec §3.1 [impl]); their CTE is
  irrelevant (``β_v = 0``). Spherical, ``a_r = 1``.
* **Closure** default ``"HYB1"``, the text's hybrid ``f = (3/2) a:a − 1/2`` (spec §3.4, which
  reproduces Table 4.3 best, §3.7).
* **Length bins** (spec §3.3): :func:`weibull_bins` integrates the corrected Weibull law
  (shape 1.65, scale 22.72, errata E8) by Gauss–Legendre quadrature in the probability variable
  ``P ∈ (0, F(a_max)]``, ``a_max = 150`` by default, the weights renormalised to sum 1. The
  oblate part ``a_r < 1`` is kept (spec: it has weight there). 64 points are converged to
  better than 1e-4 relative in ``Ĉ`` (tested against 256).
* The matrix must be isotropic (the Eshelby tensor of :mod:`.eshelby` assumes it); its ν is
  taken from the bulk and shear moduli of ``C_m``. Fibres may be transversely isotropic about
  their local axis 1.
* The orientation average returns the full (generally anisotropic) ``Ĉ``; the caller reports the
  9 orthotropic entries. It requires ``C_UD`` transversely isotropic about axis 1 (checked to
  1e-8), which holds for an isotropic matrix, spheres and aligned spheroids whose own stiffness
  is isotropic or transversely isotropic about axis 1.
* Length bins (eq. 4.38) are per phase: each bin is one UD composite holding the *whole* phase
  fraction at that aspect ratio, and the results are averaged with the bin weights. If several
  phases carry bins, the UD composite is evaluated on the Cartesian product of their bins with
  product weights (at most 3 such phases). Treating the bins instead as separate phases of one
  multiphase MT changes ``Ĉ`` of ROI-II by < 0.5 % and is not what the spec's §3.7 run did
  (it matches the per-bin form to the printed digits).
* Reproduction (spec §3.7, ``scripts/reproduce_ch4_tables.py``): the non-porous ROI-II case
  reproduces every printed number of the spec (9 Cbar entries, Ebar 1.45, αbar 0.77, κbar 1.39)
  to 2 decimals. The porous case does not: Cbar is up to 0.033 off (C13, C23), Ebar 1.166 vs
  1.18, αbar 0.742 vs 0.76, κbar 1.185 vs 1.19. The spec does not state how its porous run
  differs; none of these variants reproduces all of its porous numbers: bins as phases, a
  porous-matrix two-step, void fractions 10.5–12.3 %, θ_f per solid volume, θ_m = 1 − θ_f.
  The void closed forms (V10) hold to 1e-12, so the zero-stiffness void phase itself is right.
"""

import dataclasses

import numpy as np

from fenicsvoid.homogenization import eshelby as _esh
from fenicsvoid.homogenization.tensors import (
    isotropic_moduli,
    isotropic_stiffness_kg,
    mandel_to_compliance_voigt,
    mandel_to_tensor2,
    mandel_to_voigt,
    stiffness_tensor_to_voigt,
    tensor2_to_mandel,
    tensor4_to_mandel,
    voigt_to_mandel,
)
from fenicsvoid.orientation import closures as _closures

_I6 = np.eye(6)


@dataclasses.dataclass(frozen=True)
class Phase:
    """One phase of a Mori–Tanaka composite, in its local frame (axis 1 = spheroid axis).

    Attributes:
        fraction: volume fraction θ (1).
        stiffness: Voigt stiffness, shape ``(6, 6)`` (Pa); zeros for a void.
        cte: thermal expansion, scalar or ``(3, 3)`` (1/K).
        conductivity: thermal conductivity, scalar or ``(3, 3)`` (W/m/K).
        aspect_ratio: spheroid aspect ratio ``a_r`` (1; ``inf`` = continuous fibre), or an array
            of length-bin aspect ratios (then :attr:`weights` too). Ignored for the matrix.
        weights: length-bin weights (sum 1), same shape as ``aspect_ratio`` (eq. 4.38).
        name: label.
    """

    fraction: float
    stiffness: np.ndarray
    cte: object = 0.0
    conductivity: object = 0.0
    aspect_ratio: object = 1.0
    weights: object = None
    name: str = ""

    def __post_init__(self):
        if not (0.0 <= float(self.fraction) <= 1.0):
            raise ValueError(f"Phase {self.name!r} fraction: expected 0 <= θ <= 1, "
                             f"found {self.fraction}")
        C = np.asarray(self.stiffness, float)
        if C.shape != (6, 6):
            raise ValueError(f"Phase {self.name!r} stiffness: expected shape (6, 6), "
                             f"found {C.shape}")
        if np.abs(C - C.T).max() > 1e-10 * max(1.0, np.abs(C).max()):
            raise ValueError(f"Phase {self.name!r} stiffness: expected a symmetric matrix")
        object.__setattr__(self, "stiffness", C)
        object.__setattr__(self, "cte", _as_tensor2(self.cte, f"Phase {self.name!r} cte"))
        object.__setattr__(self, "conductivity",
                           _as_tensor2(self.conductivity, f"Phase {self.name!r} conductivity"))
        a = np.atleast_1d(np.asarray(self.aspect_ratio, float))
        if np.any(~(a > 0)):
            raise ValueError(f"Phase {self.name!r} aspect_ratio: expected > 0, found {a}")
        if self.weights is None:
            if a.size != 1:
                raise ValueError(f"Phase {self.name!r} weights: expected weights for "
                                 f"{a.size} aspect-ratio bins, found None")
            w = np.ones(1)
        else:
            w = np.atleast_1d(np.asarray(self.weights, float))
            if w.shape != a.shape or np.any(w < 0) or abs(w.sum() - 1.0) > 1e-10:
                raise ValueError(f"Phase {self.name!r} weights: expected non-negative weights "
                                 f"of shape {a.shape} summing to 1, found shape {w.shape}, "
                                 f"sum {w.sum()}")
        object.__setattr__(self, "aspect_ratio", a)
        object.__setattr__(self, "weights", w)


def _as_tensor2(x, name):
    x = np.asarray(x, float)
    if x.ndim == 0:
        return x * np.eye(3)
    if x.shape != (3, 3):
        raise ValueError(f"{name}: expected a scalar or shape (3, 3), found {x.shape}")
    return 0.5 * (x + x.T)


def matrix_poisson(C6):
    """Poisson ratio of an isotropic Voigt stiffness, checking isotropy.

    Args:
        C6: Voigt stiffness, shape ``(6, 6)`` (Pa).

    Returns:
        ``ν = (3K − 2G)/(2(3K + G))`` (1).

    Raises:
        ValueError: if ``C6`` is not isotropic to 1e-10 relative.
    """
    K, G = isotropic_moduli(C6)
    if np.abs(isotropic_stiffness_kg(K, G) - C6).max() > 1e-10 * np.abs(C6).max():
        raise ValueError("matrix stiffness: expected an isotropic matrix (Eshelby tensor of an "
                         "isotropic medium), found an anisotropic one")
    return float((3 * K - 2 * G) / (2 * (3 * K + G)))


def dilute_strain_concentration(C_m, C_p, eshelby):
    """Dilute strain concentration ``B_p = [I4 + Π : (C_m⁻¹ : C_p − I4)]⁻¹`` (eq. 4.37).

    Args:
        C_m: matrix Mandel stiffness, shape ``(6, 6)`` (Pa).
        C_p: inclusion Mandel stiffness, shape ``(..., 6, 6)`` (Pa); zero for a void.
        eshelby: Mandel Eshelby matrix ``Π``, shape ``(..., 6, 6)`` (1).

    Returns:
        Mandel ``B_p``, shape ``(..., 6, 6)`` (1).
    """
    Sm = np.linalg.inv(C_m)
    return np.linalg.inv(_I6 + eshelby @ (Sm @ C_p - _I6))


def _ud_mandel(matrix, inclusions, nu_m):
    """UD MT in Mandel form, vectorised over the length bins of every phase (outer product)."""
    Cm = voigt_to_mandel(matrix.stiffness)
    km = matrix.conductivity
    bm = Cm @ tensor2_to_mandel(matrix.cte)
    th_m = matrix.fraction
    # each phase contributes arrays over its bins; the UD composite of eq. 4.38 is evaluated on
    # the Cartesian product of the phases' bins (a phase with one bin broadcasts).
    multi = [p for p in inclusions if p.aspect_ratio.size > 1]
    if len(multi) > 3:
        raise ValueError(f"inclusions: at most 3 phases with aspect-ratio bins (their Cartesian "
                         f"product is evaluated), found {len(multi)}")
    axes = np.meshgrid(*[np.arange(p.aspect_ratio.size) for p in multi], indexing="ij")
    shape = axes[0].shape if axes else ()
    it = iter(axes)
    grids = [next(it) if p.aspect_ratio.size > 1 else np.zeros(shape, dtype=int)
             for p in inclusions]
    w = np.ones(shape)
    Bt = th_m * np.broadcast_to(_I6, shape + (6, 6)).copy()
    num = th_m * np.broadcast_to(Cm, shape + (6, 6)).copy()
    beta = th_m * np.broadcast_to(bm, shape + (6,)).copy()
    At = th_m * np.broadcast_to(np.eye(3), shape + (3, 3)).copy()
    knum = th_m * np.broadcast_to(km, shape + (3, 3)).copy()
    kinv_m = np.linalg.inv(km)
    for p, g in zip(inclusions, grids, strict=True):
        ar = p.aspect_ratio[g]
        w = w * p.weights[g]
        Cp = voigt_to_mandel(p.stiffness)
        Pi = tensor4_to_mandel(_esh.eshelby_spheroid(ar, nu_m))
        B = dilute_strain_concentration(Cm, Cp, Pi)
        Bt += p.fraction * B
        num += p.fraction * (Cp @ B)
        bp = Cp @ tensor2_to_mandel(p.cte)
        beta += p.fraction * np.einsum("k,...kl->...l", bp, B)
        Kd = _esh.depolarization_spheroid(ar)
        A = np.linalg.inv(np.eye(3) + Kd @ (kinv_m @ p.conductivity - np.eye(3)))
        At += p.fraction * A
        knum += p.fraction * (p.conductivity @ A)
    Bt_inv = np.linalg.inv(Bt)
    C = num @ Bt_inv
    beta = np.einsum("...k,...kl->...l", beta, Bt_inv)
    kap = knum @ np.linalg.inv(At)
    return C, beta, kap, w


@dataclasses.dataclass(frozen=True)
class UDResult:
    """Unidirectional (length-averaged) Mori–Tanaka result, local frame (axis 1 = fibre axis).

    Attributes:
        stiffness: Voigt ``C_UD``, shape ``(6, 6)`` (Pa), eqs. 4.36–4.38.
        thermal_stress: ``[C:α]_UD``, shape ``(3, 3)`` (Pa/K), eqs. 4.44–4.45.
        conductivity: ``κ_UD``, shape ``(3, 3)`` (W/m/K), eqs. 4.47, 4.49.
        cte: ``α_UD = C_UD⁻¹ : [C:α]_UD``, shape ``(3, 3)`` (1/K).
    """

    stiffness: np.ndarray
    thermal_stress: np.ndarray
    conductivity: np.ndarray
    cte: np.ndarray


def mori_tanaka_ud(matrix, inclusions):
    """Multiphase unidirectional Mori–Tanaka, length-averaged (eqs. 4.36–4.38, 4.44–4.49).

    Args:
        matrix: the matrix :class:`Phase` (isotropic; its ``aspect_ratio`` is ignored).
        inclusions: sequence of inclusion :class:`Phase` objects, aligned with local axis 1;
            a phase with several aspect-ratio bins is length-averaged (eq. 4.38).

    Returns:
        :class:`UDResult`.

    Raises:
        ValueError: if the fractions do not sum to 1 (1e-10) or the matrix is anisotropic.
    """
    inclusions = list(inclusions)
    total = matrix.fraction + sum(p.fraction for p in inclusions)
    if abs(total - 1.0) > 1e-10:
        raise ValueError(f"volume fractions: expected a sum of 1, found {total!r}")
    nu_m = matrix_poisson(matrix.stiffness)
    C, beta, kap, w = _ud_mandel(matrix, inclusions, nu_m)
    w = w.reshape(-1)
    Cm = np.einsum("n,nij->ij", w, C.reshape(-1, 6, 6))
    bm = np.einsum("n,ni->i", w, beta.reshape(-1, 6))
    km = np.einsum("n,nij->ij", w, kap.reshape(-1, 3, 3))
    Cm = 0.5 * (Cm + Cm.T)
    alpha = mandel_to_tensor2(np.linalg.solve(Cm, bm))
    return UDResult(stiffness=mandel_to_voigt(Cm), thermal_stress=mandel_to_tensor2(bm),
                    conductivity=0.5 * (km + km.T), cte=alpha)


def advani_tucker_coefficients(C6):
    """Invariants ``b1..b5`` of a transversely isotropic (axis 1) Voigt stiffness (eq. 4.40).

    ``b1 = C11 + C22 − 2C12 − 4C66``, ``b2 = C12 − C23``, ``b3 = C66 + (C23 − C22)/2``,
    ``b4 = C23``, ``b5 = (C22 − C23)/2``.

    Args:
        C6: Voigt stiffness, shape ``(..., 6, 6)`` (Pa).

    Returns:
        ``(b1, b2, b3, b4, b5)`` (Pa), each of shape ``(...)``.
    """
    C = np.asarray(C6, float)
    C11, C22, C12, C23, C66 = (C[..., 0, 0], C[..., 1, 1], C[..., 0, 1], C[..., 1, 2],
                               C[..., 5, 5])
    return (C11 + C22 - 2 * C12 - 4 * C66, C12 - C23, C66 + 0.5 * (C23 - C22), C23,
            0.5 * (C22 - C23))


def _check_a2(a2):
    a2 = np.asarray(a2, float)
    if a2.shape[-2:] != (3, 3):
        raise ValueError(f"a2: expected shape (..., 3, 3), found {a2.shape}")
    if np.abs(a2 - np.swapaxes(a2, -1, -2)).max() > 1e-10:
        raise ValueError("a2: expected a symmetric orientation tensor")
    tr = np.trace(a2, axis1=-2, axis2=-1)
    if np.abs(tr - 1).max() > 1e-8:
        raise ValueError(f"a2: expected unit trace, found {tr}")
    ev = np.linalg.eigvalsh(a2)
    if ev.min() < -1e-10:
        raise ValueError(f"a2: expected eigenvalues in [0, 1], found {ev}")
    return a2


def _check_transversely_isotropic(C6, rtol=1e-8):
    """Raise unless C6 is transversely isotropic about axis 1 (Voigt, relative to max|C|)."""
    C = np.asarray(C6, float)
    if C.shape != (6, 6):
        raise ValueError(f"C6_ud: expected shape (6, 6), found {C.shape}")
    ti = C.copy()
    ti[[0, 0, 1, 2, 1, 2, 3, 4, 5], [1, 2, 0, 0, 2, 1, 3, 4, 5]] = 0.0
    ti[np.diag_indices(3)] = 0.0
    err = max(abs(C[1, 1] - C[2, 2]), abs(C[0, 1] - C[0, 2]), abs(C[4, 4] - C[5, 5]),
              abs(C[3, 3] - 0.5 * (C[1, 1] - C[1, 2])), np.abs(ti).max())
    if err > rtol * np.abs(C).max():
        raise ValueError("C6_ud: expected a stiffness transversely isotropic about axis 1 "
                         f"(fibre axis), found a deviation of {err / np.abs(C).max():.2e} "
                         "relative")


def orientation_average_stiffness(C6_ud, a2, a4):
    """Advani–Tucker orientation average of a transversely isotropic stiffness (eq. 4.39).

    ``Ĉ_ijkl = b1 a_ijkl + b2 (a_ij δ_kl + a_kl δ_ij) + b3 (a_ik δ_jl + a_il δ_jk + a_jk δ_il +
    a_jl δ_ik) + b4 δ_ij δ_kl + b5 (δ_ik δ_jl + δ_il δ_jk)``.

    Args:
        C6_ud: UD Voigt stiffness, transversely isotropic about axis 1, shape ``(6, 6)`` (Pa).
        a2: orientation tensor, shape ``(..., 3, 3)`` (1).
        a4: fourth-order orientation tensor, shape ``(..., 3, 3, 3, 3)`` (1).

    Returns:
        Voigt ``Ĉ``, shape ``(..., 6, 6)`` (Pa).
    """
    _check_transversely_isotropic(C6_ud)
    b1, b2, b3, b4, b5 = advani_tucker_coefficients(C6_ud)
    d = np.eye(3)
    a2 = np.asarray(a2, float)
    a4 = np.asarray(a4, float)
    T = (b1 * a4
         + b2 * (np.einsum("...ij,kl->...ijkl", a2, d) + np.einsum("ij,...kl->...ijkl", d, a2))
         + b3 * (np.einsum("...ik,jl->...ijkl", a2, d) + np.einsum("...il,jk->...ijkl", a2, d)
                 + np.einsum("...jk,il->...ijkl", a2, d) + np.einsum("...jl,ik->...ijkl", a2, d))
         + b4 * np.einsum("ij,kl->ijkl", d, d)
         + b5 * (np.einsum("ik,jl->ijkl", d, d) + np.einsum("il,jk->ijkl", d, d)))
    return stiffness_tensor_to_voigt(T)


def orientation_average_tensor2(t_ud, a2):
    """Orientation average of a transversely isotropic 2nd-order tensor (eqs. 4.42–4.43, 4.50).

    ``⟨t⟩ = (t11 − t22) a + t22 I``.

    Args:
        t_ud: tensor, transversely isotropic about axis 1, shape ``(3, 3)``.
        a2: orientation tensor, shape ``(..., 3, 3)`` (1).

    Returns:
        Averaged tensor, shape ``(..., 3, 3)``.
    """
    t_ud = np.asarray(t_ud, float)
    return (t_ud[0, 0] - t_ud[1, 1]) * np.asarray(a2, float) + t_ud[1, 1] * np.eye(3)


@dataclasses.dataclass(frozen=True)
class MTResult:
    """Orientation-averaged Mori–Tanaka result (global frame).

    Attributes:
        stiffness: Voigt ``Ĉ``, shape ``(..., 6, 6)`` (Pa), eq. 4.39.
        cte: ``α̂`` tensor, shape ``(..., 3, 3)`` (1/K), eq. 4.41.
        conductivity: ``κ̂``, shape ``(..., 3, 3)`` (W/m/K), eq. 4.50.
        thermal_stress: ``⟨C:α⟩``, shape ``(..., 3, 3)`` (Pa/K), eq. 4.42.
        ud: the :class:`UDResult` it was averaged from.
        closure: name of the closure used.
    """

    stiffness: np.ndarray
    cte: np.ndarray
    conductivity: np.ndarray
    thermal_stress: np.ndarray
    ud: UDResult
    closure: str

    def as_summary(self):
        """The ``summary.json`` keys of issue 7 (SI units, nested lists).

        Returns:
            dict with ``C_eff`` (6×6, Pa), ``engineering_constants`` (eq. 4.21), ``cte`` (3×3,
            1/K), ``conductivity`` (3×3, W/m/K) and ``closure``.
        """
        from fenicsvoid.homogenization.tensors import engineering_constants

        C = np.asarray(self.stiffness)
        if C.ndim != 2:
            raise ValueError(f"as_summary: expected a single result, found shape {C.shape}")
        return {"C_eff": C.tolist(), "engineering_constants": engineering_constants(C),
                "cte": np.asarray(self.cte).tolist(),
                "conductivity": np.asarray(self.conductivity).tolist(), "closure": self.closure}


def mori_tanaka(matrix, inclusions, a2, *, closure="HYB1", a4=None):
    """Two-step Mori–Tanaka–Benveniste: UD + length bins, then orientation averaging (§3).

    Args:
        matrix: the matrix :class:`Phase` (isotropic).
        inclusions: inclusion :class:`Phase` objects (local axis 1); voids as zero-stiffness
            spheres.
        a2: fibre orientation tensor (length-weighted, eq. 3.5), shape ``(..., 3, 3)`` (1).
        closure: closure name of :func:`fenicsvoid.orientation.closures.closure`, used when
            ``a4`` is not given.
        a4: the fourth-order orientation tensor, shape ``(..., 3, 3, 3, 3)``; overrides
            ``closure``.

    Returns:
        :class:`MTResult`.

    Raises:
        ValueError: for an invalid ``a2``, unknown closure or inconsistent phases.
    """
    a2 = _check_a2(a2)
    if a4 is None:
        a4 = _closures.closure(closure)(a2)
        name = closure
    else:
        a4 = np.asarray(a4, float)
        if a4.shape != a2.shape[:-2] + (3, 3, 3, 3):
            raise ValueError(f"a4: expected shape {a2.shape[:-2] + (3, 3, 3, 3)}, "
                             f"found {a4.shape}")
        name = "given"
    ud = mori_tanaka_ud(matrix, inclusions)
    C = orientation_average_stiffness(ud.stiffness, a2, a4)
    beta = orientation_average_tensor2(ud.thermal_stress, a2)
    kap = orientation_average_tensor2(ud.conductivity, a2)
    Cm = voigt_to_mandel(C)
    alpha = mandel_to_tensor2(np.linalg.solve(Cm, tensor2_to_mandel(beta)[..., None])[..., 0])
    return MTResult(stiffness=C, cte=alpha, conductivity=kap, thermal_stress=beta, ud=ud,
                    closure=name)


def weibull_bins(shape=1.65, scale=22.72, *, n=64, a_max=150.0, a_min=0.0):
    """Length (aspect-ratio) bins of a Weibull law by quadrature in probability (spec §3.3).

    ``F(a) = 1 − exp(−(a/scale)^shape)``; Gauss–Legendre nodes ``P_k`` on ``(F(a_min), F(a_max))``
    mapped to ``a_k = F⁻¹(P_k)``; the weights are normalised to sum 1 (eq. 4.38 truncated).

    Args:
        shape: Weibull shape (1); 1.65 for ROI-II (errata E8: the text swaps the labels).
        scale: Weibull scale (1); 22.72 for ROI-II.
        n: number of bins.
        a_max: upper truncation (1).
        a_min: lower truncation (1).

    Returns:
        ``(aspect_ratios, weights)``, each of shape ``(n,)``.

    Raises:
        ValueError: for non-positive shape/scale, ``n < 1`` or ``a_min >= a_max``.
    """
    if shape <= 0 or scale <= 0:
        raise ValueError(f"weibull_bins: expected shape, scale > 0, found {shape}, {scale}")
    if n < 1 or not (0 <= a_min < a_max):
        raise ValueError(f"weibull_bins: expected n >= 1 and 0 <= a_min < a_max, found n={n}, "
                         f"a_min={a_min}, a_max={a_max}")
    F0, F1 = (-np.expm1(-((x / scale) ** shape)) for x in (a_min, a_max))
    x, w = np.polynomial.legendre.leggauss(n)
    P = F0 + (F1 - F0) * 0.5 * (x + 1)
    a = scale * (-np.log1p(-P)) ** (1.0 / shape)
    return a, w / w.sum()


def void_phase(fraction, name="void"):
    """A spherical void phase (zero stiffness, CTE and conductivity; spec §3.1 [impl]).

    Args:
        fraction: void volume fraction (1).
        name: label.

    Returns:
        :class:`Phase`.
    """
    return Phase(fraction=fraction, stiffness=np.zeros((6, 6)), cte=0.0, conductivity=0.0,
                 aspect_ratio=1.0, name=name)


def compliance(C6):
    """Voigt compliance ``S = C⁻¹`` computed through Mandel (well conditioned).

    Args:
        C6: Voigt stiffness, shape ``(..., 6, 6)`` (Pa).

    Returns:
        Voigt compliance (engineering strains), shape ``(..., 6, 6)`` (1/Pa).
    """
    return mandel_to_compliance_voigt(np.linalg.inv(voigt_to_mandel(C6)))


__all__ = ["Phase", "UDResult", "MTResult", "mori_tanaka_ud", "mori_tanaka", "weibull_bins",
           "void_phase", "orientation_average_stiffness", "orientation_average_tensor2",
           "advani_tucker_coefficients", "dilute_strain_concentration", "matrix_poisson",
           "compliance"]
