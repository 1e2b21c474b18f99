# SPDX-License-Identifier: MIT
"""Fibre-interaction helpers: Bay's C_I correlation and the steady in-plane angle θ(C_I).

Spec 07 §3 (dissertation L4268–4360, D.56) and spec 06 §8 "Ch. 7 use":

* Bay's correlation (D.56): ``C_I = 0.0184 exp(−0.7148 ϑ_f r_e)`` with ϑ_f the fibre volume
  fraction and r_e the aspect ratio (8.4 vol %, r_e = 6 → 0.012834).
* The steady Folgar–Tucker (Advani–Tucker) tensor in simple shear ``u1 = γ̇X2`` has a principal
  direction at the angle θ from the flow axis X1 towards the gradient axis X2; the dissertation
  fitted (Eq. 7.8) ``θ = π/2 − 1.57 + 11.4C_I − 183.5C_I² + 1773.4C_I³ − 6680.1C_I⁴`` (rad).
  :func:`steady_angle` computes θ from the Newton steady state (spec 06 §6) and
  :func:`steady_angle_fit` evaluates Eq. 7.8.

Choices the spec leaves open (recorded here):

* **Which FT reproduces Eq. 7.8.** Spec 07 §3 [CMP] found Eq. 7.8 consistent with a planar
  (α = 2) model with the VST closure whose rotary diffusion is ``D_r = 2C_Iγ̇`` (the text's
  ``gd`` taken from ``Γ = L + Lᵀ``, twice the shear rate). That is the default here:
  ``planar=True``, ``rate_factor=2`` (``C_I`` enters the model as ``rate_factor·C_I``),
  ``closure="VST"``, κ = 0.9459 (r_e = 6). The 3-D option (``planar=False``, α = 3, the full
  3-D closure) and ``rate_factor=1`` are available for comparison.
* **Planar model with a 3-D fitted closure.** The fitted closures exist in 3-D only; the planar
  model evaluates them at the embedded tensor ``[[a11, a12, 0], [a12, a22, 0], [0, 0, 0]]``
  (``Λ3 = 0``) and uses the in-plane block ``A_ijkl``, i, j, k, l ∈ {1, 2}, and its exact
  derivative (:class:`EmbeddedClosure`).
* θ is folded into (−π/2, π/2].
"""

from __future__ import annotations

import math

import numpy as np

from fenicsvoid.orientation import closures as _closures
from fenicsvoid.orientation import models as _models
from fenicsvoid.orientation.newton import steady_state

__all__ = ["R_E_CH7", "EmbeddedClosure", "bay_interaction_coefficient", "steady_angle",
           "steady_angle_fit"]

R_E_CH7 = 6.0
"""Aspect ratio of the Chapter 7 material point (spec 07 §3)."""

_FIT_78 = (math.pi / 2 - 1.57, 11.4, -183.5, 1773.4, -6680.1)


def bay_interaction_coefficient(volume_fraction, aspect_ratio):
    """Bay's correlation ``C_I = 0.0184 exp(−0.7148 ϑ_f r_e)`` (D.56).

    Args:
        volume_fraction: fibre volume fraction ϑ_f in [0, 1] (not percent).
        aspect_ratio: fibre aspect ratio r_e > 0.

    Returns:
        C_I (dimensionless).

    Raises:
        ValueError: volume fraction outside [0, 1] or a non-positive aspect ratio.

    References:
        R. S. Bay, PhD thesis, University of Illinois at Urbana-Champaign (1991).
    """
    phi, r = float(volume_fraction), float(aspect_ratio)
    if not (0.0 <= phi <= 1.0):
        raise ValueError(f"volume_fraction: expected a fraction in [0, 1], "
                         f"found {volume_fraction!r}")
    if not (r > 0 and math.isfinite(r)):
        raise ValueError(f"aspect_ratio: expected a positive finite number, found {aspect_ratio!r}")
    return 0.0184 * math.exp(-0.7148 * phi * r)


def steady_angle_fit(C_I):
    """The dissertation's fit of θ against C_I, Eq. 7.8 (rad).

    Args:
        C_I: interaction coefficient(s), array-like; the fit was made for C_I ∈ [0, ~0.05].

    Returns:
        θ, same shape as C_I, rad.
    """
    c = np.asarray(C_I, dtype=float)
    return sum(coef * c ** n for n, coef in enumerate(_FIT_78))


class EmbeddedClosure:
    """A 3-D closure used by a planar model: A4 of the embedded tensor, in-plane block.

    Args:
        closure: a 3-D closure (:func:`fenicsvoid.orientation.closures.closure`).
    """

    dim = 2

    def __init__(self, closure):
        if getattr(closure, "dim", 3) != 3:
            raise ValueError(f"closure: expected a 3-D closure, found dim = {closure.dim}")
        self.base = closure
        self.name = f"{getattr(closure, 'name', 'closure')}@plane"

    @staticmethod
    def _embed(x):
        out = np.zeros((*x.shape[:-2], 3, 3))
        out[..., :2, :2] = x
        return out

    def __call__(self, a):
        """In-plane block of ``A4`` at the embedded tensor, shape (..., 2, 2, 2, 2)."""
        return self.base(self._embed(np.asarray(a, dtype=float)))[..., :2, :2, :2, :2]

    def derivative_info(self, a, E):
        """``A4``, ``dA4[E]`` (in-plane blocks) and the closure's fallback mask."""
        a3 = self._embed(np.asarray(a, dtype=float))
        E3 = self._embed(np.asarray(E, dtype=float))
        if hasattr(self.base, "derivative_info"):
            info = self.base.derivative_info(a3, E3)
            a4, da4, fb = info.a4, info.da4, info.fallback
        else:
            (a4, da4), fb = self.base.with_derivative(a3, E3), np.zeros(a3.shape[:-2], bool)
        s = (Ellipsis, slice(0, 2), slice(0, 2), slice(0, 2), slice(0, 2))
        return _closures.ClosureDerivative(a4[s], da4[s], fb)

    def with_derivative(self, a, E):
        """``(A4, dA4[E])`` in-plane blocks."""
        info = self.derivative_info(a, E)
        return info.a4, info.da4

    def derivative(self, a, E):
        """``dA4[E]`` in-plane block."""
        return self.derivative_info(a, E).da4


def steady_angle(C_I, *, closure="VST", aspect_ratio=R_E_CH7, planar=True, rate_factor=2.0,
                 tol=1e-12):
    """Computed steady in-plane angle θ(C_I) of the FT tensor in simple shear (spec 07 §3).

    The Folgar–Tucker model (spec 06 §2.2) with ``rate_factor·C_I`` in simple shear
    ``u1 = γ̇X2`` is solved by the batched Newton solver for all C_I at once; θ is the angle of
    the principal eigenvector from X1 towards X2 (module docstring for the defaults).

    Args:
        C_I: interaction coefficient(s) ≥ 0, array-like (shape (M,) or scalar).
        closure: closure name.
        aspect_ratio: r_e (κ = (r_e² − 1)/(r_e² + 1)).
        planar: planar model (α = 2, in-plane block of the 3-D closure) or 3-D (α = 3).
        rate_factor: the rotary diffusion is ``D_r = rate_factor·C_I·γ̇`` instead of FT's
            ``C_I·γ̇`` (2 matches Eq. 7.8).
        tol: Newton tolerance.

    Returns:
        θ (rad), same shape as C_I.

    Raises:
        ValueError: negative C_I or bad options.
        RuntimeError: if a steady state is not found (with the solver's reason).
    """
    c = np.atleast_1d(np.asarray(C_I, dtype=float))
    if np.any(~(c >= 0)):
        raise ValueError(f"C_I: expected non-negative values, found {C_I!r}")
    if not rate_factor > 0:
        raise ValueError(f"rate_factor: expected a positive factor, found {rate_factor!r}")
    base = _closures.closure(closure)
    cl = EmbeddedClosure(base) if planar else base
    dim = 2 if planar else 3
    L = np.zeros((dim, dim))
    L[0, 1] = 1.0
    theta = np.empty_like(c)
    for i, ci in enumerate(c):
        model = _models.model("FT", cl, C_I=rate_factor * ci, aspect_ratio=aspect_ratio, dim=dim)
        res = steady_state(model, L, tol=tol).raise_on_failure()
        lam, vec = np.linalg.eigh(res.a[0])
        p = vec[:, -1]
        ang = math.atan2(p[1], p[0])
        ang = ang - math.pi if ang > math.pi / 2 else ang + math.pi if ang <= -math.pi / 2 else ang
        theta[i] = ang
    return theta.reshape(np.shape(C_I)) if np.ndim(C_I) else float(theta[0])
