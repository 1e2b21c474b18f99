# SPDX-License-Identifier: MIT
"""Orientation-tensor models: the rate F(a) = Da/Dt and its exact directional derivative dF[E].

Spec 06 §2 (Eqs. 6.5–6.68) with the errata of §9. Every model evaluates, for N material points at
once, the rate ``F = Da/Dt`` of the second-order orientation tensor ``a`` (N, d, d) in a fixed
homogeneous flow ``L_ij = ∂v_i/∂x_j`` (N, d, d) or (d, d), and its directional derivative along
k directions ``E`` (k, N, d, d): ``dF[E] = lim (F(a + hE) − F(a))/h``. The flow is fixed, so
``dD = dW = dγ̇ = 0`` (spec 06 §2). With ``W = ½(L − Lᵀ)``, ``D = ½(L + Lᵀ)``, ``γ̇ = sqrt(2D:D)``:

* hydrodynamic (Jeffery) part, Eq. 6.10 with the sign of §9 A1:
  ``ȧ^HD = W·a − a·W + κ(D·a + a·D − 2A4:D)``;
* Folgar–Tucker / Advani–Tucker (FT), Eqs. 6.9–6.16: ``F = ȧ^HD + 2C_Iγ̇(δ − αa)``;
* SRF, Eq. 6.18: ``F = k F^FT``;
* RSC, Eqs. 6.19–6.26 (Λ in L4, and the factor 2 of §9 A3):
  ``F = F^FT − (1 − k)[2κ(L4 − M4:A4):D + 2C_Iγ̇(δ − αa)]``;
* RPR applied to any model X, Eqs. 6.27–6.37: ``F = F^X − Φ diag(λ̇^IOK) Φᵀ``,
  ``λ̇^IOK_k = α_R[λ̇_k − β_R(λ̇_k² + 2λ̇_lλ̇_m)]``, ``λ̇_k = φ_k·F^X·φ_k``;
* ARD family, Eqs. 6.38–6.58: ``F = ȧ^HD + γ̇[2C − 2tr(C)a − 5(C·a + a·C) + 10A4:C]`` with the
  diffusion tensors C of PT, iARD, pARD (``𝔻 = diag(1, Ω, 1 − Ω)``, §9 A4), WPT and Dz;
* MRD (Bakharev), Eqs. 6.43–6.45: ``F = ȧ^HD + γ̇[2C − 2tr(C)a]``, C of pARD form with
  ``diag(D1, D2, D3)``;
* NEM (Latz, Maier–Saupe), Eqs. 6.59–6.63: ``F = ȧ^HD + γ̇[C_I(δ − αa) + U0(a·a − A4:a)]``;
* ARD-RSC, Eqs. 6.64–6.68, in the expanded form of spec 06 §2.8 with
  ``Â = A4 + (1 − k)(L4 − M4:A4)``.

The 4th-order operators of RSC are applied in contracted form, never built:
``M4:X = Φ diag(φ_i·X·φ_i) Φᵀ`` and ``L4:X = Φ diag(Λ_i φ_i·X·φ_i) Φᵀ``, with ``a = Φ diag(Λ) Φᵀ``
(Λ descending). Their derivatives use ``dΛ_k = φ_k·E·φ_k`` and ``dΦ = ΦΩ``,
``Ω_lk = φ_l·E·φ_k/(Λ_k − Λ_l)`` (spec 06 §4, App. C.1).

Choices the spec leaves open (recorded here):

* **Dimension.** Every model is written for d = 3 (α = 3) and d = 2 (α = 2, planar; spec 06 §1)
  with ``δ = I_d``. The ARD coefficients (5, 10) are those of d = 3; for d = 2 they are (4, 8),
  i.e. ``(d + 2, 2(d + 2))``, derived from the rotary-diffusion operator
  ``∂ψ/∂t = ∂θ(γ̇ t·C·t ∂θψ)`` on the circle with the 2×2 Cayley–Hamilton identity. Both keep
  ``tr F = 0`` and reduce to ``2C_Iγ̇(δ − αa)`` for ``C = C_I δ``. pARD uses ``diag(1, Ω)`` and MRD
  ``diag(D1, D2)`` in 2-D; RPR in 2-D needs ``β_R = 0`` (the IOK pairing {k, l, m} is 3-D).
* **Defaults reduce to Jeffery.** Every parameter defaults to the value that switches its effect
  off: ``C_I = 0``, ``k = 1``, ``α_R = β_R = 0``, ``C_M = 0``, ``w = 0``, ``D_z = 1``,
  ``D_principal = (1, 1, 1)``, ``U0 = 0``, ``b = 0``; ``Ω = 1`` for pARD (only C_I switches it
  off). So each model at its defaults is the tensor Jeffery model, and with only ``C_I`` set
  iARD, WPT, Dz, MRD, RSC, SRF, X-RSC and X-RPR are FT. NEM with ``U0 = 0`` is FT with C_I/2
  (its IRD term is ``γ̇C_I``, not ``2γ̇C_I``; spec 06 §2.7).
* **iARD form.** ``iard_form = "DD"`` (default, Eq. 6.48: ``C_I(δ − 4C_M D·D/γ̇²)``), ``"LLt"``
  (Eq. 6.49: ``C_I(δ − C_M L·Lᵀ/(L:L))``) or ``"LtL"`` (the dissertation code's id 7.4, which
  builds L̃ from ``dU = Lᵀ``; spec 06 §9 A5).
* **Rates at rest.** Where ``γ̇ = 0`` (L = 0) the terms ``b4 D/γ̇``, ``b5 D·D/γ̇²`` and
  ``D·D/γ̇²`` are 0 (D = 0 there), not NaN.
* **Names.** ``"FT"``, ``"Jeffery"``, ``"SRF"``, ``"RSC"``, ``"PT"``, ``"iARD"``, ``"pARD"``,
  ``"WPT"``, ``"Dz"``, ``"MRD"``, ``"NEM"``; ``"<ARD>-RSC"`` for each ARD diffusion (PT, iARD,
  pARD, WPT, Dz) and ``"ARD-RSC"`` = ``"PT-RSC"`` (Phelps–Tucker's form); ``"<X>-RPR"`` for every
  other model X and ``"RPR"`` = ``"FT-RPR"`` (case study 2, Table 6.9).
* **Repeated eigenvalues.** Where two eigenvalues of a are closer than ``gap_tolerance``
  (default 1e-9, spec 06 §4) the eigen-derivatives are undefined; models that use them (RSC,
  RPR, pARD, MRD, X-RSC) then compute dF at that point by central differences of F with step
  ``1e-7`` and set the point's ``fallback`` flag, never NaN. Points where the closure itself fell
  back to finite differences are flagged the same way (the ``fallback`` mask of
  ``Closure.derivative_info``, used when the closure has it).
"""

from __future__ import annotations

import dataclasses
import inspect
import math

import numpy as np

from fenicsvoid.orientation import eigen

__all__ = ["COMMON_PARAMETERS", "DIFFUSIONS", "FD_STEP", "GAP_TOLERANCE", "MODELS", "ARD", "ARDRSC",
           "Diffusion", "Dz", "Flow", "FolgarTucker", "IsotropicARD", "Jeffery", "Linearisation",
           "MRD", "NEM", "OrientationModel", "PhelpsTucker", "PrincipalARD", "RPR", "RSC", "SRF",
           "Spectrum", "WangPhelpsTucker", "jeffery_vector_jacobian", "jeffery_vector_rate",
           "model", "model_parameters", "shape_factor_from_aspect_ratio", "spectrum"]

GAP_TOLERANCE = 1e-9
"""Eigenvalue gap below which eigen-derivatives are replaced by central differences (spec 06 §4)."""

FD_STEP = 1e-7
"""Step of the central-difference fallback at degenerate points."""


# --------------------------------------------------------------------------- helpers


def shape_factor_from_aspect_ratio(aspect_ratio):
    """Shape factor ``κ = (r_e² − 1)/(r_e² + 1)`` (Eq. 6.5).

    Args:
        aspect_ratio: r_e > 0 (dimensionless).

    Returns:
        κ ∈ (−1, 1).

    Raises:
        ValueError: if r_e is not a positive finite number.
    """
    r = float(aspect_ratio)
    if not (r > 0 and math.isfinite(r)):
        raise ValueError(f"aspect_ratio: expected a positive finite number, found {aspect_ratio!r}")
    return (r * r - 1.0) / (r * r + 1.0)


def _T(x):
    return np.swapaxes(x, -1, -2)


def _ddot4(A4, X):
    """``(A4:X)_ij = A_ijkl X_kl`` with broadcasting over leading axes (as a matrix product)."""
    d = X.shape[-1]
    A = A4.reshape(*A4.shape[:-4], d * d, d * d)
    x = X.reshape(*X.shape[:-2], d * d, 1)
    out = A @ x
    return out.reshape(*out.shape[:-2], d, d)


def _trace(X):
    return np.trace(X, axis1=-2, axis2=-1)


@dataclasses.dataclass(frozen=True)
class Flow:
    """A fixed homogeneous flow at N points: L, W = ½(L − Lᵀ), D = ½(L + Lᵀ), γ̇ = sqrt(2D:D).

    Attributes:
        L: velocity gradient L_ij = ∂v_i/∂x_j, shape (N, d, d) or (d, d), 1/s.
        W: vorticity tensor, same shape, 1/s.
        D: rate-of-strain tensor, same shape, 1/s.
        rate: γ̇, shape (N, 1, 1) or (1, 1) (ready to broadcast), 1/s.
    """

    L: np.ndarray
    W: np.ndarray
    D: np.ndarray
    rate: np.ndarray

    @classmethod
    def from_gradient(cls, L, dim):
        """Build the flow from L (…, d, d); raises ValueError on a wrong shape or non-finite L."""
        L = np.asarray(L, dtype=float)
        if L.ndim < 2 or L.shape[-2:] != (dim, dim):
            raise ValueError(f"L: expected shape (N, {dim}, {dim}) or ({dim}, {dim}), "
                             f"found {L.shape}")
        if not np.all(np.isfinite(L)):
            raise ValueError("L: expected finite values, found NaN or inf")
        D = 0.5 * (L + _T(L))
        W = 0.5 * (L - _T(L))
        rate = np.sqrt(2.0 * np.einsum("...ij,...ij->...", D, D))[..., None, None]
        return cls(L, W, D, rate)

    def take(self, index):
        """The flow at a subset of points (index into the leading axis; (d, d) flows are shared)."""
        if self.L.ndim == 2:
            return self
        return Flow(self.L[index], self.W[index], self.D[index], self.rate[index])


@dataclasses.dataclass
class Spectrum:
    """Eigen-decomposition ``a = Φ diag(Λ) Φᵀ`` (Λ descending) and its derivative along E.

    Attributes:
        values: Λ, shape (N, d).
        vectors: Φ, eigenvectors as columns, shape (N, d, d).
        dvalues: dΛ[E] = diag(Φᵀ E Φ), shape (k, N, d), or None.
        dvectors: dΦ[E] = ΦΩ, shape (k, N, d, d), or None.
        degenerate: points with an eigenvalue gap below the tolerance, shape (N,) bool.
    """

    values: np.ndarray
    vectors: np.ndarray
    dvalues: np.ndarray | None
    dvectors: np.ndarray | None
    degenerate: np.ndarray


def spectrum(a, E=None, *, gap_tolerance=GAP_TOLERANCE):
    """Eigenvalues/vectors of a (descending) and their directional derivatives (spec 06 §4).

    A thin adapter over :func:`fenicsvoid.orientation.eigen.sorted_eigh` and
    :func:`~fenicsvoid.orientation.eigen.eigen_derivatives`: ``dΛ_k = φ_k·E·φ_k`` (C.9) and
    ``dΦ = ΦΩ`` with ``Ω_lk = φ_l·E·φ_k/(Λ_k − Λ_l)`` (closed form of Nelson's method). Where a
    gap is below ``gap_tolerance`` Ω is 0 and the point is flagged ``degenerate`` (the models then
    fall back to central differences).

    Args:
        a: symmetric tensors, shape (N, d, d).
        E: directions, shape (k, N, d, d) (symmetric), or None.
        gap_tolerance: absolute eigenvalue gap treated as repeated.

    Returns:
        :class:`Spectrum`.
    """
    lam, phi = eigen.sorted_eigh(a)
    if E is None:
        d = lam.shape[-1]
        gap = np.where(np.eye(d, dtype=bool), np.inf, np.abs(lam[..., None, :] - lam[..., :, None]))
        return Spectrum(lam, phi, None, None, np.any(gap < gap_tolerance, axis=(-2, -1)))
    der = eigen.eigen_derivatives(lam, phi, E, gap_tol=gap_tolerance)
    return Spectrum(lam, phi, der.dlam, der.dphi, np.asarray(der.degenerate))


def _principal(phi, X):
    """``v_i = φ_i·X·φ_i`` (…, d) for eigenvectors Φ (N, d, d) and X (…, N, d, d)."""
    return np.einsum("...ji,...jk,...ki->...i", phi, X, phi)


def _assemble(phi, v):
    """``Φ diag(v) Φᵀ`` for Φ (N, d, d) and v (…, N, d)."""
    return (phi * v[..., None, :]) @ _T(phi)


def _assemble_derivative(phi, dphi, v, dv):
    """``d(Φ diag(v) Φᵀ) = dΦ diag(v)Φᵀ + Φ diag(v) dΦᵀ + Φ diag(dv) Φᵀ``."""
    t = (dphi * v[..., None, :]) @ _T(phi)
    return t + _T(t) + _assemble(phi, dv)


def _principal_derivative(phi, dphi, X, dX):
    """``d(φ_i·X·φ_i) = dφ_i·X·φ_i + φ_i·X·dφ_i + φ_i·dX·φ_i`` (k, N, d)."""
    return (np.einsum("...ji,...jk,...ki->...i", dphi, X, phi)
            + np.einsum("...ji,...jk,...ki->...i", phi, X, dphi) + _principal(phi, dX))


@dataclasses.dataclass
class Linearisation:
    """F(a), dF[E] and the per-point flag of a finite-difference fallback.

    Attributes:
        rate: F, shape (N, d, d), 1/s.
        derivative: dF[E], shape (k, N, d, d), 1/s.
        fallback: shape (N,) bool: dF at this point came from central differences (degenerate
            spectrum in the model, or the closure's own fallback).
    """

    rate: np.ndarray
    derivative: np.ndarray
    fallback: np.ndarray


class _State:
    """Lazily evaluated quantities shared by a model and the models it wraps."""

    def __init__(self, model, a, flow, E, E_shared=None):
        self.model, self.a, self.flow, self.E = model, a, flow, E
        self.E_shared = E_shared  # (k, d, d) when the same directions apply at every point
        self._A4 = self._dA4 = self._spec = None
        self._contracted = []
        self.closure_fallback = np.zeros(a.shape[0], dtype=bool)

    def contract(self, Z):
        """``(A4:Z, dA4[E]:Z)`` (dA4 part None without E), cached per Z object.

        Uses :meth:`Closure.contract` (no fourth-order array is formed) unless the full A4 was
        already needed, or the closure has no ``contract`` (then the full tensors are contracted).
        """
        for key, value in self._contracted:
            if key is Z:
                return value
        closure = self.model.closure
        if hasattr(closure, "contract") and self._A4 is None:
            E = self.E_shared if self.E_shared is not None else self.E
            out = closure.contract(self.a, Z, E)
            value = (out.az, out.daz)
            if E is not None:
                self.closure_fallback = self.closure_fallback | np.asarray(out.fallback, bool)
        else:
            value = (_ddot4(self.A4, Z), None if self.E is None else _ddot4(self.dA4, Z))
        self._contracted.append((Z, value))
        return value

    def _closure(self):
        closure = self.model.closure
        if self.E is None:
            self._A4 = closure(self.a)
        elif hasattr(closure, "derivative_info"):
            info = closure.derivative_info(self.a, self.E)
            self._A4, self._dA4 = info.a4, info.da4
            self.closure_fallback = np.asarray(info.fallback, dtype=bool).reshape(-1)
        else:
            self._A4, self._dA4 = closure.with_derivative(self.a, self.E)

    @property
    def A4(self):
        if self._A4 is None:
            self._closure()
        return self._A4

    @property
    def dA4(self):
        if self._A4 is None:
            self._closure()
        return self._dA4

    @property
    def spec(self):
        if self._spec is None:
            self._spec = spectrum(self.a, self.E, gap_tolerance=self.model.gap_tolerance)
        return self._spec

    @property
    def eye(self):
        return np.eye(self.a.shape[-1])


# --------------------------------------------------------------------------- base class


class OrientationModel:
    """Base class: a model evaluates F(a) and dF[E] for N points in a fixed flow.

    Args:
        closure: a :class:`fenicsvoid.orientation.closures.Closure` (``__call__`` and
            ``with_derivative``) of dimension ``dim``.
        shape_factor: κ (dimensionless); give this or ``aspect_ratio``.
        aspect_ratio: r_e, converted by :func:`shape_factor_from_aspect_ratio`.
        dim: 3 (α = 3, 5 unknowns) or 2 (planar, α = 2, 2 unknowns).
        gap_tolerance: eigenvalue gap treated as repeated (eigen-based models).
    """

    name = "model"
    uses_spectrum = False
    parameters: tuple = ()

    def __init__(self, closure, *, shape_factor=None, aspect_ratio=None, dim=3,
                 gap_tolerance=GAP_TOLERANCE):
        if dim not in (2, 3):
            raise ValueError(f"dim: expected 2 or 3, found {dim!r}")
        if closure is None or not callable(closure) or not hasattr(closure, "with_derivative"):
            raise ValueError(f"closure: expected a Closure object, found {closure!r}")
        cdim = getattr(closure, "dim", dim)
        if cdim != dim:
            raise ValueError(f"closure: expected a {dim}-D closure, found dim = {cdim}")
        if shape_factor is not None and aspect_ratio is not None:
            raise ValueError("shape_factor: give shape_factor or aspect_ratio, not both")
        if shape_factor is None:
            kappa = 1.0 if aspect_ratio is None else shape_factor_from_aspect_ratio(aspect_ratio)
        else:
            kappa = float(shape_factor)
            if not (-1.0 <= kappa <= 1.0):
                raise ValueError(f"shape_factor: expected κ in [-1, 1], found {shape_factor!r}")
        self.closure, self.kappa, self.dim = closure, kappa, dim
        self.alpha = float(dim)
        self.gap_tolerance = float(gap_tolerance)

    # public API ----------------------------------------------------------------------------
    def rate(self, a, L):
        """Orientation rate ``F = Da/Dt`` (spec 06 §2).

        Args:
            a: orientation tensors, shape (..., d, d) (symmetric, unit trace): one tensor
                (d, d), a list (N, d, d) or any grid of them.
            L: velocity gradient, shape (..., d, d), 1/s; its leading axes broadcast against
                ``a``'s (one (d, d) gradient for all tensors, or one per tensor).

        Returns:
            F, shape of the broadcast leading axes + (d, d), 1/s.
        """
        d = self.dim
        a = np.asarray(a, dtype=float)
        L = np.asarray(L, dtype=float)
        if a.ndim < 2 or a.shape[-2:] != (d, d):
            raise ValueError(f"a: expected shape (..., {d}, {d}), found {a.shape}")
        if L.ndim < 2 or L.shape[-2:] != (d, d):
            raise ValueError(f"L: expected shape (..., {d}, {d}), found {L.shape}")
        try:
            lead = np.broadcast_shapes(a.shape[:-2], L.shape[:-2])
        except ValueError:
            raise ValueError(f"L: leading axes {L.shape[:-2]} do not broadcast against a's "
                             f"{a.shape[:-2]}") from None
        flat_a = np.broadcast_to(a, (*lead, d, d)).reshape(-1, d, d)
        flat_L = L if L.ndim == 2 else np.broadcast_to(L, (*lead, d, d)).reshape(-1, d, d)
        a_, flow = self._inputs(flat_a, flat_L)
        return self._evaluate(_State(self, a_, flow, None))[0].reshape(*lead, d, d)

    def linearise(self, a, L, E):
        """F(a) and the exact directional derivative dF[E] (spec 06 §2).

        Args:
            a: orientation tensors, shape (N, d, d).
            L: velocity gradient, shape (N, d, d) or (d, d), 1/s.
            E: directions, shape (k, N, d, d) or (k, d, d) (symmetric, trace-free for the
                Newton unknowns of spec 06 §1).

        Returns:
            :class:`Linearisation` with F (N, d, d), dF (k, N, d, d) and the fallback flags (N,).
        """
        a, flow = self._inputs(a, L)
        E = np.asarray(E, dtype=float)
        shared = None
        if E.ndim == 3:
            shared = E
            E = np.broadcast_to(E[:, None], (E.shape[0], *a.shape))
        if E.ndim != 4 or E.shape[1:] != a.shape:
            raise ValueError(f"E: expected shape (k, {a.shape[0]}, {self.dim}, {self.dim}), "
                             f"found {E.shape}")
        state = _State(self, a, flow, np.ascontiguousarray(E), shared)
        F, dF = self._evaluate(state)
        fallback = state.closure_fallback.copy()
        if self.uses_spectrum:
            bad = state.spec.degenerate
            if np.any(bad):
                dF = np.array(dF, copy=True)
                dF[:, bad] = self._central_difference(a[bad], flow.take(bad), E[:, bad])
                fallback |= bad
        return Linearisation(F, dF, fallback)

    def __repr__(self):
        params = ", ".join(f"{p}={getattr(self, p)!r}" for p in self.parameters)
        cname = getattr(self.closure, "name", type(self.closure).__name__)
        return (f"{type(self).__name__}({self.name!r}, closure={cname!r}, kappa={self.kappa!r}, "
                f"dim={self.dim}{', ' if params else ''}{params})")

    # internals -----------------------------------------------------------------------------
    def _inputs(self, a, L):
        a = np.asarray(a, dtype=float)
        d = self.dim
        if a.ndim != 3 or a.shape[-2:] != (d, d):
            raise ValueError(f"a: expected shape (N, {d}, {d}), found {a.shape}")
        flow = Flow.from_gradient(L, d)
        if flow.L.ndim == 3 and flow.L.shape[0] != a.shape[0]:
            raise ValueError(f"L: expected {a.shape[0]} points to match a, found {flow.L.shape[0]}")
        if flow.L.ndim > 3:
            raise ValueError(f"L: expected shape (N, {d}, {d}) or ({d}, {d}), found {flow.L.shape}")
        return a, flow

    def _central_difference(self, a, flow, E):
        """dF[E] by central differences of F with step :data:`FD_STEP` (spec 06 §4)."""
        k, m = E.shape[:2]
        ap = (a[None] + FD_STEP * E).reshape(k * m, self.dim, self.dim)
        am = (a[None] - FD_STEP * E).reshape(k * m, self.dim, self.dim)
        Lk = flow.L if flow.L.ndim == 2 else np.broadcast_to(flow.L[None], (k, *flow.L.shape)
                                                              ).reshape(k * m, self.dim, self.dim)
        fp = self.rate(ap, Lk)
        fm = self.rate(am, Lk)
        return ((fp - fm) / (2 * FD_STEP)).reshape(k, m, self.dim, self.dim)

    def _evaluate(self, s):
        """Return (F, dF or None) for a :class:`_State`."""
        raise NotImplementedError

    def _hydrodynamic(self, s, A4=None, dA4=None):
        """``ȧ^HD = W·a − a·W + κ(D·a + a·D − 2A4:D)`` (Eq. 6.10, sign of §9 A1) and dHD."""
        W, D, a = s.flow.W, s.flow.D, s.a
        if A4 is None and dA4 is None:
            AD, dAD = s.contract(D)
        else:
            AD = _ddot4(s.A4 if A4 is None else A4, D)
            dAD = None if s.E is None else _ddot4(s.dA4 if dA4 is None else dA4, D)
        F = W @ a - a @ W + self.kappa * (D @ a + a @ D - 2.0 * AD)
        if s.E is None:
            return F, None
        E = s.E
        dF = W @ E - E @ W + self.kappa * (D @ E + E @ D - 2.0 * dAD)
        return F, dF

    def _isotropic_diffusion(self, s, C_I):
        """``ȧ^IRD = 2C_Iγ̇(δ − αa)`` (Eq. 6.11, D_r = C_Iγ̇) and its derivative ``−2αC_Iγ̇E``."""
        g = 2.0 * C_I * s.flow.rate
        F = g * (s.eye - self.alpha * s.a)
        return F, (None if s.E is None else -self.alpha * g * s.E)


def _check(name, value, ok, expected):
    if not ok:
        raise ValueError(f"{name}: expected {expected}, found {value!r}")


def _real(name, value, *, lo=-math.inf, hi=math.inf, lo_open=False, hi_open=False):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a real number, found {value!r}") from None
    ok = math.isfinite(v) and (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)
    lo_s = "(" if lo_open else "["
    hi_s = ")" if hi_open else "]"
    _check(name, value, ok, f"a finite number in {lo_s}{lo:g}, {hi:g}{hi_s}")
    return v


# --------------------------------------------------------------------------- the models


class Jeffery(OrientationModel):
    """Tensor Jeffery model (dilute), ``F = ȧ^HD`` (Eq. 6.10 with §9 A1)."""

    name = "Jeffery"

    def _evaluate(self, s):
        return self._hydrodynamic(s)


class FolgarTucker(OrientationModel):
    """Folgar–Tucker / Advani–Tucker, ``F = ȧ^HD + 2C_Iγ̇(δ − αa)`` (Eqs. 6.9–6.16).

    Args:
        closure, shape_factor, aspect_ratio, dim: see :class:`OrientationModel`.
        C_I: interaction coefficient ≥ 0 (dimensionless).
    """

    name = "FT"
    parameters = ("C_I",)

    def __init__(self, closure, *, C_I=0.0, **base):
        super().__init__(closure, **base)
        self.C_I = _real("C_I", C_I, lo=0.0)

    def _evaluate(self, s):
        F, dF = self._hydrodynamic(s)
        G, dG = self._isotropic_diffusion(s, self.C_I)
        return F + G, (None if dF is None else dF + dG)


class SRF(FolgarTucker):
    """Strain-reduction factor, ``F = k F^FT`` (Eq. 6.18; the text's κ, Table 6.9's ʂ).

    Args:
        C_I: interaction coefficient ≥ 0.
        k: strain-reduction factor in (0, 1].
    """

    name = "SRF"
    parameters = ("C_I", "k")

    def __init__(self, closure, *, C_I=0.0, k=1.0, **base):
        super().__init__(closure, C_I=C_I, **base)
        self.k = _real("k", k, lo=0.0, hi=1.0, lo_open=True)

    def _evaluate(self, s):
        F, dF = super()._evaluate(s)
        return self.k * F, (None if dF is None else self.k * dF)


class RSC(FolgarTucker):
    """Reduced strain closure, Eqs. 6.19–6.26 with the errata of §9 A3.

    ``F = F^FT − (1 − k)[2κ(L4 − M4:A4):D + 2C_Iγ̇(δ − αa)]``, with
    ``L4:X = Σ Λ_i φ_iφ_i (φ_i·X·φ_i)`` and ``(M4:A4):D = M4:(A4:D)``.

    Args:
        C_I: interaction coefficient ≥ 0.
        k: rate-reduction factor in (0, 1] (k = 1 is FT).
    """

    name = "RSC"
    uses_spectrum = True
    parameters = ("C_I", "k")

    def __init__(self, closure, *, C_I=0.0, k=1.0, **base):
        super().__init__(closure, C_I=C_I, **base)
        self.k = _real("k", k, lo=0.0, hi=1.0, lo_open=True)

    def _evaluate(self, s):
        F, dF = super()._evaluate(s)
        sp, D = s.spec, s.flow.D
        AD, dAD = s.contract(D)
        dv_D = _principal(sp.vectors, D)
        v_AD = _principal(sp.vectors, AD)
        w = sp.values * dv_D - v_AD  # principal values of (L4 − M4:A4):D
        G, dG = self._isotropic_diffusion(s, self.C_I)
        c = 1.0 - self.k
        F = F - c * (2.0 * self.kappa * _assemble(sp.vectors, w) + G)
        if s.E is None:
            return F, None
        ddv_D = _principal_derivative(sp.vectors, sp.dvectors, D, np.zeros_like(s.E))
        dv_AD = _principal_derivative(sp.vectors, sp.dvectors, AD, dAD)
        dw = sp.dvalues * dv_D + sp.values * ddv_D - dv_AD
        dcorr = _assemble_derivative(sp.vectors, sp.dvectors, w, dw)
        return F, dF - c * (2.0 * self.kappa * dcorr + dG)


class RPR(OrientationModel):
    """Retarding principal rate correction of any model X (Eqs. 6.27–6.37).

    ``F = F^X − Φ diag(λ̇^IOK) Φᵀ`` with Φ the eigenvectors of a, ``λ̇_k = φ_k·F^X·φ_k`` and
    ``λ̇^IOK_k = α_R[λ̇_k − β_R(λ̇_k² + 2λ̇_lλ̇_m)]`` (Eq. 6.32), derivative Eqs. 6.35–6.36.

    Args:
        base: the model X (an :class:`OrientationModel`); its closure, κ and dim are used.
        alpha_R: α_R in [0, 1) (0 = no correction).
        beta_R: β_R, finite (must be 0 for dim = 2).
    """

    uses_spectrum = True
    parameters = ("alpha_R", "beta_R")

    def __init__(self, base, *, alpha_R=0.0, beta_R=0.0):
        if not isinstance(base, OrientationModel):
            raise ValueError(f"base: expected an OrientationModel, found {base!r}")
        super().__init__(base.closure, shape_factor=base.kappa, dim=base.dim,
                         gap_tolerance=base.gap_tolerance)
        self.base = base
        self.alpha_R = _real("alpha_R", alpha_R, lo=0.0, hi=1.0, hi_open=True)
        self.beta_R = _real("beta_R", beta_R)
        if self.dim == 2 and self.beta_R != 0.0:
            raise ValueError(f"beta_R: expected 0 for a planar (dim = 2) model (the IOK pairing "
                             f"of Eq. 6.32 is 3-D), found {beta_R!r}")
        self.name = f"{base.name}-RPR"
        for p in base.parameters:
            setattr(self, p, getattr(base, p))
        self.parameters = (*base.parameters, "alpha_R", "beta_R")

    def _evaluate(self, s):
        FX, dF = self.base._evaluate(s)
        sp = s.spec
        lam = _principal(sp.vectors, FX)
        if self.dim == 3:
            lo, mo = np.roll(lam, 1, axis=-1), np.roll(lam, 2, axis=-1)
            iok = self.alpha_R * (lam - self.beta_R * (lam * lam + 2.0 * lo * mo))
        else:
            iok = self.alpha_R * lam
        F = FX - _assemble(sp.vectors, iok)
        if s.E is None:
            return F, None
        dlam = _principal_derivative(sp.vectors, sp.dvectors, FX, dF)
        if self.dim == 3:
            dlo, dmo = np.roll(dlam, 1, axis=-1), np.roll(dlam, 2, axis=-1)
            diok = self.alpha_R * (dlam - 2.0 * self.beta_R * (lam * dlam + dlo * mo + lo * dmo))
        else:
            diok = self.alpha_R * dlam
        return F, dF - _assemble_derivative(sp.vectors, sp.dvectors, iok, diok)


# ------------------------------------------------------------------ ARD diffusion tensors


class Diffusion:
    """A spatial diffusion tensor C(a) of the ARD family and its derivative dC[E] (Table §2.6)."""

    name = ""
    uses_spectrum = False
    parameters: tuple = ()

    def tensor(self, s):
        """Return (C, dC) for a :class:`_State`; dC is None when it vanishes or E is None."""
        raise NotImplementedError


def _safe_ratio(X, rate, power):
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(rate > 0, X / np.where(rate > 0, rate, 1.0) ** power, 0.0)


class PhelpsTucker(Diffusion):
    """PT: ``C = b1δ + b2a + b3a·a + (b4/γ̇)D + (b5/γ̇²)D·D`` (6.46).

    Derivative (6.47): ``dC = b2E + b3(E·a + a·E)``.

    Args:
        b: (b1, b2, b3, b4, b5), dimensionless.
    """

    name = "PT"
    parameters = ("b",)

    def __init__(self, *, b=(0.0, 0.0, 0.0, 0.0, 0.0)):
        b = tuple(b) if np.ndim(b) == 1 else b
        _check("b", b, isinstance(b, tuple | list) and len(b) == 5, "5 numbers (b1, ..., b5)")
        self.b = tuple(_real("b", v) for v in b)

    def tensor(self, s):
        """PT tensor and derivative (6.46/6.47)."""
        b1, b2, b3, b4, b5 = self.b
        a, D, g = s.a, s.flow.D, s.flow.rate
        C = (b1 * s.eye + b2 * a + b3 * (a @ a) + b4 * _safe_ratio(D, g, 1)
             + b5 * _safe_ratio(D @ D, g, 2))
        if s.E is None or (b2 == 0.0 and b3 == 0.0):
            return C, None
        E = s.E
        return C, b2 * E + b3 * (E @ a + a @ E)


class IsotropicARD(Diffusion):
    """iARD: ``C = C_I(δ − 4C_M D·D/γ̇²)`` (6.48), or ``C_I(δ − C_M L̃)`` with ``L̃`` of 6.49; dC = 0.

    Args:
        C_I: interaction coefficient ≥ 0.
        C_M: anisotropy coefficient (finite).
        iard_form: "DD" (6.48), "LLt" (6.49, ``L·Lᵀ/(L:L)``) or "LtL" (``Lᵀ·L/(L:L)``, the
            dissertation code's id 7.4; spec 06 §9 A5).
    """

    name = "iARD"
    parameters = ("C_I", "C_M", "iard_form")

    def __init__(self, *, C_I=0.0, C_M=0.0, iard_form="DD"):
        self.C_I = _real("C_I", C_I, lo=0.0)
        self.C_M = _real("C_M", C_M)
        _check("iard_form", iard_form, iard_form in ("DD", "LLt", "LtL"), "'DD', 'LLt' or 'LtL'")
        self.iard_form = iard_form

    def tensor(self, s):
        """The iARD tensor (6.48/6.49); dC = 0."""
        D, L, g = s.flow.D, s.flow.L, s.flow.rate
        if self.iard_form == "DD":
            Lt = 4.0 * _safe_ratio(D @ D, g, 2)
        else:
            M = L @ _T(L) if self.iard_form == "LLt" else _T(L) @ L
            LL = np.sqrt(np.einsum("...ij,...ij->...", L, L))[..., None, None]
            Lt = _safe_ratio(M, LL, 2)
        return self.C_I * (s.eye - self.C_M * Lt), None


class PrincipalARD(Diffusion):
    """pARD: ``C = C_I Φ 𝔻 Φᵀ``, ``𝔻 = diag(1, Ω, 1 − Ω)`` (6.51–6.53, §9 A4), derivative 6.53.

    In 2-D ``𝔻 = diag(1, Ω)``. Φ are the eigenvectors of a (descending Λ).

    Args:
        C_I: interaction coefficient ≥ 0.
        Omega: Ω in [0, 1].
    """

    name = "pARD"
    uses_spectrum = True
    parameters = ("C_I", "Omega")

    def __init__(self, *, C_I=0.0, Omega=1.0):
        self.C_I = _real("C_I", C_I, lo=0.0)
        self.Omega = _real("Omega", Omega, lo=0.0, hi=1.0)

    def _diagonal(self, dim):
        return (np.array([1.0, self.Omega, 1.0 - self.Omega]) if dim == 3
                else np.array([1.0, self.Omega]))

    def tensor(self, s):
        """The pARD tensor and its derivative (6.51–6.53)."""
        sp = s.spec
        v = self.C_I * self._diagonal(s.a.shape[-1])
        C = _assemble(sp.vectors, np.broadcast_to(v, sp.values.shape))
        if s.E is None:
            return C, None
        vk = np.broadcast_to(v, sp.dvalues.shape)
        return C, _assemble_derivative(sp.vectors, sp.dvectors, vk, np.zeros_like(vk))


class _MRDDiffusion(PrincipalARD):
    """MRD's diffusion tensor ``C = C_I Φ diag(D1, D2, D3) Φᵀ`` (Table 6.7 [code])."""

    name = "MRD"
    parameters = ("C_I", "D_principal")

    def __init__(self, *, C_I=0.0, D_principal=(1.0, 1.0, 1.0), dim=3):
        self.C_I = _real("C_I", C_I, lo=0.0)
        D_principal = tuple(np.atleast_1d(np.asarray(D_principal, dtype=float)).tolist())
        _check("D_principal", D_principal, len(D_principal) == dim, f"{dim} numbers")
        self.D_principal = tuple(_real("D_principal", v, lo=0.0) for v in D_principal)

    def _diagonal(self, dim):
        return np.array(self.D_principal)


class WangPhelpsTucker(Diffusion):
    """WPT: ``C = C_I((1 − w)δ + w a·a)`` (Eq. 6.54), ``dC = wC_I(E·a + a·E)`` (6.55/6.56, §9 A6).

    Args:
        C_I: interaction coefficient ≥ 0.
        w: weight in [0, 1].
    """

    name = "WPT"
    parameters = ("C_I", "w")

    def __init__(self, *, C_I=0.0, w=0.0):
        self.C_I = _real("C_I", C_I, lo=0.0)
        self.w = _real("w", w, lo=0.0, hi=1.0)

    def tensor(self, s):
        """WPT tensor and derivative (6.54–6.56)."""
        a = s.a
        C = self.C_I * ((1.0 - self.w) * s.eye + self.w * (a @ a))
        if s.E is None or self.w == 0.0:
            return C, None
        return C, self.w * self.C_I * (s.E @ a + a @ s.E)


class Dz(Diffusion):
    """Dz: ``C = C_I(δ − (1 − D_z) n̂n̂)`` (6.57/6.58), dC = 0.

    Args:
        C_I: interaction coefficient ≥ 0.
        D_z: out-of-plane diffusion ratio ≥ 0 (Table 6.7: 0.051; the code's 0.0051).
        n_hat: unit normal of the plane (normalised here), default e3 (2-D: e2).
    """

    name = "Dz"
    parameters = ("C_I", "D_z", "n_hat")

    def __init__(self, *, C_I=0.0, D_z=1.0, n_hat=None, dim=3):
        self.C_I = _real("C_I", C_I, lo=0.0)
        self.D_z = _real("D_z", D_z, lo=0.0)
        if n_hat is None:
            n_hat = np.eye(dim)[-1]
        n = np.asarray(n_hat, dtype=float)
        norm = float(np.linalg.norm(n)) if n.shape == (dim,) else 0.0
        _check("n_hat", n_hat, n.shape == (dim,) and np.all(np.isfinite(n)) and norm > 0,
               f"a non-zero {dim}-vector")
        self.n_hat = tuple((n / norm).tolist())

    def tensor(self, s):
        """Dz tensor (6.57); dC = 0."""
        n = np.array(self.n_hat)
        return self.C_I * (s.eye - (1.0 - self.D_z) * np.outer(n, n)), None


DIFFUSIONS = {"PT": PhelpsTucker, "iARD": IsotropicARD, "pARD": PrincipalARD,
              "WPT": WangPhelpsTucker, "Dz": Dz}
"""ARD diffusion tensors by name (spec 06 §2.6)."""


def _ard_coefficients(dim):
    """(5, 10) in 3-D, (4, 8) in 2-D: ``(d + 2, 2(d + 2))`` (module docstring)."""
    return float(dim + 2), float(2 * (dim + 2))


class ARD(OrientationModel):
    """Anisotropic rotary diffusion, Phelps–Tucker form (Eqs. 6.38–6.42).

    ``F = ȧ^HD + γ̇[2C − 2tr(C)a − 5(C·a + a·C) + 10A4:C]`` (2-D: 4 and 8), with
    ``dF = dHD + γ̇[2dC − 2tr(dC)a − 2tr(C)E − 5(dC·a + C·E + E·C + a·dC) + 10(dA4:C + A4:dC)]``.

    Args:
        diffusion: a :class:`Diffusion` (PT, iARD, pARD, WPT, Dz).
    """

    def __init__(self, closure, *, diffusion, **base):
        super().__init__(closure, **base)
        self.diffusion = diffusion
        self.name = diffusion.name
        self.uses_spectrum = diffusion.uses_spectrum
        for p in diffusion.parameters:
            setattr(self, p, getattr(diffusion, p))
        self.parameters = diffusion.parameters

    def _ard(self, s, C, dC, A4C, dA4C):
        """The ARD bracket and its derivative, given C, dC and (Â:C, d(Â:C))."""
        c5, c10 = _ard_coefficients(self.dim)
        a, g = s.a, s.flow.rate
        trC = _trace(C)[..., None, None]
        G = g * (2.0 * C - 2.0 * trC * a - c5 * (C @ a + a @ C) + c10 * A4C)
        if s.E is None:
            return G, None
        E = s.E
        dG = -2.0 * trC * E - c5 * (C @ E + E @ C) + c10 * dA4C
        if dC is not None:
            dG = dG + 2.0 * dC - 2.0 * _trace(dC)[..., None, None] * a - c5 * (dC @ a + a @ dC)
        return G, g * dG

    def _evaluate(self, s):
        F, dF = self._hydrodynamic(s)
        C, dC = self.diffusion.tensor(s)
        if s.E is None or dC is None:  # only A4:C and dA4:C (iARD, Dz; or no derivative)
            A4C, dA4C = s.contract(C)
        else:
            A4C = _ddot4(s.A4, C)
            dA4C = _ddot4(s.dA4, C) + _ddot4(s.A4, dC)
        G, dG = self._ard(s, C, dC, A4C, dA4C)
        return F + G, (None if dF is None else dF + dG)


class MRD(OrientationModel):
    """Moldflow rotational diffusion (mARD, Bakharev), Eqs. 6.43–6.45.

    ``F = ȧ^HD + γ̇[2C − 2tr(C)a]``, ``dF = dHD + γ̇[2dC − 2tr(dC)a − 2tr(C)E]``, with the
    pARD-form ``C = C_I Φ diag(D1, D2, D3) Φᵀ`` (Table 6.7 [code]).

    Args:
        C_I: interaction coefficient ≥ 0.
        D_principal: (D1, D2, D3) ≥ 0 (2-D: (D1, D2)); (1, 1, 1) is FT.
    """

    name = "MRD"
    uses_spectrum = True
    parameters = ("C_I", "D_principal")

    def __init__(self, closure, *, C_I=0.0, D_principal=None, **base):
        super().__init__(closure, **base)
        if D_principal is None:
            D_principal = (1.0,) * self.dim
        self.diffusion = _MRDDiffusion(C_I=C_I, D_principal=D_principal, dim=self.dim)
        self.C_I, self.D_principal = self.diffusion.C_I, self.diffusion.D_principal

    def _evaluate(self, s):
        F, dF = self._hydrodynamic(s)
        C, dC = self.diffusion.tensor(s)
        a, g = s.a, s.flow.rate
        trC = _trace(C)[..., None, None]
        F = F + g * (2.0 * C - 2.0 * trC * a)
        if s.E is None:
            return F, None
        dG = 2.0 * dC - 2.0 * _trace(dC)[..., None, None] * a - 2.0 * trC * s.E
        return F, dF + g * dG


class NEM(OrientationModel):
    """Latz / Maier–Saupe nematic model, Eqs. 6.59–6.63.

    ``F = ȧ^HD + γ̇[C_I(δ − αa) + U0(a·a − A4:a)]`` (IRD is γ̇C_I here; spec 06 §2.7) and
    ``dF = dHD + γ̇[−αC_I E + U0(E·a + a·E − dA4:a − A4:E)]``.

    Args:
        C_I: interaction coefficient ≥ 0.
        U0: nematic potential strength ≥ 0 (stability guide: U0 ≤ 4C_I in 2-D, U0 > 8C_I in 3-D).
    """

    name = "NEM"
    parameters = ("C_I", "U0")

    def __init__(self, closure, *, C_I=0.0, U0=0.0, **base):
        super().__init__(closure, **base)
        self.C_I = _real("C_I", C_I, lo=0.0)
        self.U0 = _real("U0", U0, lo=0.0)

    def _evaluate(self, s):
        F, dF = self._hydrodynamic(s)
        a, g, A4 = s.a, s.flow.rate, s.A4
        F = F + g * (self.C_I * (s.eye - self.alpha * a) + self.U0 * (a @ a - _ddot4(A4, a)))
        if s.E is None:
            return F, None
        E = s.E
        dG = -self.alpha * self.C_I * E + self.U0 * (E @ a + a @ E - _ddot4(s.dA4, a)
                                                     - _ddot4(A4, E))
        return F, dF + g * dG


class ARDRSC(ARD):
    """ARD with the reduced strain closure, spec 06 §2.8 (Eqs. 6.64–6.68), expanded form.

    ``F = W·a − a·W + κ(D·a + a·D − 2Â:D) + γ̇[2(C − (1 − k)M4:C) − 2k tr(C)a − 5(C·a + a·C)
    + 10Â:C]`` with ``Â:X = A4:X + (1 − k)(L4:X − M4:(A4:X))`` (2-D: 4 and 8).

    Args:
        diffusion: a :class:`Diffusion`.
        k: rate-reduction factor in (0, 1] (k = 1 is the ARD model).
    """

    uses_spectrum = True

    def __init__(self, closure, *, diffusion, k=1.0, **base):
        super().__init__(closure, diffusion=diffusion, **base)
        self.uses_spectrum = True
        self.k = _real("k", k, lo=0.0, hi=1.0, lo_open=True)
        self.name = f"{diffusion.name}-RSC"
        self.parameters = (*diffusion.parameters, "k")

    def _hat(self, s, X, dX):
        """``Â:X`` and its derivative for X (N, d, d) with derivative dX (k, N, d, d) or None."""
        sp, c = s.spec, 1.0 - self.k
        AX = _ddot4(s.A4, X)
        w = sp.values * _principal(sp.vectors, X) - _principal(sp.vectors, AX)
        H = AX + c * _assemble(sp.vectors, w)
        if s.E is None:
            return H, None
        dXk = np.zeros_like(s.E) if dX is None else dX
        dAX = _ddot4(s.dA4, X) + (0.0 if dX is None else _ddot4(s.A4, dX))
        dw = (sp.dvalues * _principal(sp.vectors, X)
              + sp.values * _principal_derivative(sp.vectors, sp.dvectors, X, dXk)
              - _principal_derivative(sp.vectors, sp.dvectors, AX, dAX))
        return H, dAX + c * _assemble_derivative(sp.vectors, sp.dvectors, w, dw)

    def _evaluate(self, s):
        sp, c, kap = s.spec, 1.0 - self.k, self.kappa
        W, D, a, g = s.flow.W, s.flow.D, s.a, s.flow.rate
        c5, c10 = _ard_coefficients(self.dim)
        C, dC = self.diffusion.tensor(s)
        HD, dHD = self._hat(s, D, None)
        HC, dHC = self._hat(s, C, dC)
        vC = _principal(sp.vectors, C)
        MC = _assemble(sp.vectors, vC)
        trC = _trace(C)[..., None, None]
        F = (W @ a - a @ W + kap * (D @ a + a @ D - 2.0 * HD)
             + g * (2.0 * (C - c * MC) - 2.0 * self.k * trC * a - c5 * (C @ a + a @ C)
                    + c10 * HC))
        if s.E is None:
            return F, None
        E = s.E
        dCk = np.zeros_like(E) if dC is None else dC
        dMC = _assemble_derivative(sp.vectors, sp.dvectors, vC,
                                   _principal_derivative(sp.vectors, sp.dvectors, C, dCk))
        dF = (W @ E - E @ W + kap * (D @ E + E @ D - 2.0 * dHD)
              + g * (2.0 * (dCk - c * dMC) - 2.0 * self.k * (_trace(dCk)[..., None, None] * a
                                                             + trC * E)
                     - c5 * (dCk @ a + C @ E + E @ C + a @ dCk) + c10 * dHC))
        return F, dF


# --------------------------------------------------------------------------- registry


def _ard_factory(diffusion_cls):
    def factory(closure, *, shape_factor=None, aspect_ratio=None, dim=3, **params):
        kwargs = dict(params)
        if diffusion_cls in (Dz,):
            kwargs["dim"] = dim
        return ARD(closure, diffusion=diffusion_cls(**kwargs), shape_factor=shape_factor,
                   aspect_ratio=aspect_ratio, dim=dim)
    factory.parameters = _signature_params(diffusion_cls)
    return factory


def _ard_rsc_factory(diffusion_cls):
    def factory(closure, *, shape_factor=None, aspect_ratio=None, dim=3, k=1.0, **params):
        kwargs = dict(params)
        if diffusion_cls in (Dz,):
            kwargs["dim"] = dim
        return ARDRSC(closure, diffusion=diffusion_cls(**kwargs), k=k,
                      shape_factor=shape_factor, aspect_ratio=aspect_ratio, dim=dim)
    factory.parameters = (*_signature_params(diffusion_cls), "k")
    return factory


def _signature_params(cls):
    return tuple(p for p in inspect.signature(cls).parameters
                 if p not in ("self", "closure", "base", "dim", "diffusion")
                 and inspect.signature(cls).parameters[p].kind == inspect.Parameter.KEYWORD_ONLY)


def _class_factory(cls):
    def factory(closure, **kwargs):
        return cls(closure, **kwargs)
    factory.parameters = _signature_params(cls)
    return factory


_BASE = {
    "Jeffery": _class_factory(Jeffery),
    "FT": _class_factory(FolgarTucker),
    "SRF": _class_factory(SRF),
    "RSC": _class_factory(RSC),
    "MRD": _class_factory(MRD),
    "NEM": _class_factory(NEM),
    **{name: _ard_factory(cls) for name, cls in DIFFUSIONS.items()},
    **{f"{name}-RSC": _ard_rsc_factory(cls) for name, cls in DIFFUSIONS.items()},
}
_BASE["ARD-RSC"] = _BASE["PT-RSC"]


def _rpr_factory(base_name):
    base_factory = _BASE[base_name]

    def factory(closure, *, alpha_R=0.0, beta_R=0.0, **kwargs):
        return RPR(base_factory(closure, **kwargs), alpha_R=alpha_R, beta_R=beta_R)
    factory.parameters = (*base_factory.parameters, "alpha_R", "beta_R")
    return factory


MODELS = dict(_BASE)
MODELS.update({f"{name}-RPR": _rpr_factory(name) for name in _BASE})
MODELS["RPR"] = MODELS["FT-RPR"]
"""Model name → factory ``(closure, *, shape_factor | aspect_ratio, dim, **parameters)``."""

COMMON_PARAMETERS = ("shape_factor", "aspect_ratio", "dim", "gap_tolerance")
"""Keyword arguments every model accepts besides its own parameters."""


def model_parameters(name):
    """The model's own parameter names (besides :data:`COMMON_PARAMETERS`).

    Raises:
        ValueError: unknown model name.
    """
    if name not in MODELS:
        raise ValueError(f"model: expected one of {', '.join(MODELS)}, found {name!r}")
    return tuple(MODELS[name].parameters)


def model(name, closure, **params):
    """Build an orientation model from the registry (spec 06 §2).

    Args:
        name: a key of :data:`MODELS` ("FT", "RSC", "iARD", "pARD-RPR", ...).
        closure: the closure object (:func:`fenicsvoid.orientation.closures.closure`).
        **params: ``shape_factor`` or ``aspect_ratio``, ``dim``, ``gap_tolerance`` and the
            model's own parameters (:func:`model_parameters`).

    Returns:
        An :class:`OrientationModel`.

    Raises:
        ValueError: unknown model, unknown parameter (named), or a parameter out of range.
    """
    allowed = model_parameters(name)
    for key in params:
        if key not in allowed and key not in COMMON_PARAMETERS:
            raise ValueError(f"{key}: not a parameter of model {name!r}; expected one of "
                             f"{', '.join((*allowed, *COMMON_PARAMETERS))}")
    gap = params.pop("gap_tolerance", GAP_TOLERANCE)
    m = MODELS[name](closure, **params)
    m.gap_tolerance = float(gap)
    if isinstance(m, RPR):
        m.base.gap_tolerance = float(gap)
    return m


# --------------------------------------------------------------------------- Jeffery vector


def jeffery_vector_rate(p, L, shape_factor):
    """Jeffery's equation for a unit axis p: ``ṗ = W·p + κ(D·p − (p·D·p)p)`` (Eqs. 6.5/6.7).

    Args:
        p: unit vectors, shape (..., 3).
        L: velocity gradient, shape (..., 3, 3), 1/s.
        shape_factor: κ.

    Returns:
        ṗ, shape (..., 3), 1/s.
    """
    p = np.asarray(p, dtype=float)
    L = np.asarray(L, dtype=float)
    W, D = 0.5 * (L - _T(L)), 0.5 * (L + _T(L))
    Dp = np.einsum("...ij,...j->...i", D, p)
    pDp = np.einsum("...i,...i->...", p, Dp)[..., None]
    return np.einsum("...ij,...j->...i", W, p) + shape_factor * (Dp - pDp * p)


def jeffery_vector_jacobian(p, L, shape_factor):
    """``J_mn = ∂ṗ_m/∂p_n = W_mn + κ[D_mn − 2(D·p)_n p_m − (p·D·p)δ_mn]`` (Eq. 6.8, D symmetric).

    Args:
        p: vectors, shape (..., 3).
        L: velocity gradient, shape (..., 3, 3), 1/s.
        shape_factor: κ.

    Returns:
        J, shape (..., 3, 3), 1/s (all three components independent; reduce by the chain rule).
    """
    p = np.asarray(p, dtype=float)
    L = np.asarray(L, dtype=float)
    W, D = 0.5 * (L - _T(L)), 0.5 * (L + _T(L))
    Dp = np.einsum("...ij,...j->...i", D, p)
    pDp = np.einsum("...i,...i->...", p, Dp)[..., None, None]
    return W + shape_factor * (D - 2.0 * np.einsum("...m,...n->...mn", p, Dp)
                               - pDp * np.eye(p.shape[-1]))
