# SPDX-License-Identifier: MIT
"""Fast residual and exact Jacobian of FT-family models and RSC in the Newton unknowns (spec 06 §1).

For the models whose rate is affine in ``a`` except for the closure term — tensor Jeffery, FT
(Eqs. 6.9–6.16) and SRF (Eq. 6.18, ``F = k F^FT``) —

``F(a) = c [W·a − a·W + κ(D·a + a·D) + 2C_Iγ̇(δ − αa) − 2κ A4:D]`` (c = 1, or k for SRF).

With ``a = a_c + Σ_s x_s E_s`` (``a_c = e_d e_d``, the basis E_s of spec 06 §1) the affine part
of the residual is ``r_lin + J_lin x`` with the flow-only ``J_lin[:, s] = vec(W·E_s − E_s·W
+ κ(D·E_s + E_s·D) − 2αC_Iγ̇E_s)`` and ``r_lin = vec(F_lin(a_c))``, computed once per point per
solve. Each Newton iteration then needs only the closure contracted with D and its derivative
along the n basis directions, ``A4:D`` and ``dA4[E_s]:D``, which
:meth:`fenicsvoid.orientation.closures.Closure.contract` gives without forming A4 or dA4:

``R = c (r_lin + J_lin x − 2κ vec(A4:D))``, ``J = c (J_lin − 2κ [vec(dA4[E_s]:D)]_s)``.

RSC (Eqs. 6.19–6.26) is :class:`ReducedRSC`: the same affine part with ``C_I → kC_I`` plus the
eigen-projected correction, differentiated in the principal frame (its docstring).

For closures in the basis ``(δ, a, a²)`` (β-form and IBOF) the rows of ``A4:D`` and
``dA4[E_s]:D`` come from :func:`fenicsvoid.orientation._abasis.contract_rows`, entry by entry on
one-dimensional arrays over blocks of points (no (N, 3, 3) temporaries; the zero entries of the
constant E_s and of a shared flow drop out); the others use ``Closure.contract``. RSC computes the
eigen-decomposition of a once per evaluation and hands it to the closure (``eig=``), so an
eigen-based closure does not repeat it.

These are the same R and exact J as ``model.rate``/``model.linearise`` (to rounding; the tests
compare both, and J with central differences); other models use the general path. Choices left
open: the closure's finite-difference fallback at repeated eigenvalues is passed through, flagged
the same way (``fallback``); RSC's own fallback at repeated eigenvalues of a is the model's
(central differences of R with ``FD_STEP``, flagged); nothing depends on how points are chunked.
Work is done component-major (arrays ``(…, d, d, n)``, points last), where numpy's element-wise
kernels run several times faster than on stacks of 3×3 matrices.
"""

from __future__ import annotations

import numpy as np

from fenicsvoid.orientation import _abasis, eigen
from fenicsvoid.orientation.models import FD_STEP, RSC, SRF, FolgarTucker, Jeffery, OrientationModel

__all__ = ["ReducedFT", "ReducedRSC"]


def _indices(dim):
    return ((0, 0, 0, 1, 1), (0, 1, 2, 1, 2)) if dim == 3 else ((0, 0), (0, 1))


def _basis(dim):
    i, j = _indices(dim)
    E = np.zeros((len(i), dim, dim))
    for s, (p, q) in enumerate(zip(i, j, strict=True)):
        E[s, p, q] += 1.0
        E[s, q, p] += 1.0
        if p == q:
            E[s, p, q] = 1.0
            E[s, -1, -1] = -1.0
    return E


def _affine_parts(model, L, rate, C_I):
    """``(J_lin, r_lin)`` of the affine part at flows L (…, d, d) with scalar rates ``rate``."""
    dim = model.dim
    D = 0.5 * (L + np.swapaxes(L, -1, -2))
    W = 0.5 * (L - np.swapaxes(L, -1, -2))
    rate = np.asarray(rate, dtype=float)
    kappa, alpha = model.kappa, model.alpha
    E = _basis(dim)
    i, j = _indices(dim)
    # W·E_s − E_s·W + κ(D·E_s + E_s·D), (…, s, d, d), by products with constant E_s
    WE = np.moveaxis(np.tensordot(W, E, axes=([-1], [1])), -2, -3)  # (…, s, i, k)
    DE = np.moveaxis(np.tensordot(D, E, axes=([-1], [1])), -2, -3)
    lin = WE + np.swapaxes(WE, -1, -2) + kappa * (DE + np.swapaxes(DE, -1, -2))  # (WE)ᵀ = −EW
    lin = lin - (2.0 * alpha * C_I) * rate[..., None, None, None] * E
    J_lin = np.swapaxes(lin[..., i, j], -1, -2)  # (…, n rows, n columns)
    a_c = np.zeros((dim, dim))
    a_c[-1, -1] = 1.0
    F_c = (W @ a_c - a_c @ W + kappa * (D @ a_c + a_c @ D)
           + (2.0 * C_I) * rate[..., None, None] * (np.eye(dim) - alpha * a_c))
    return J_lin, F_c[..., i, j]


class ReducedFT:
    """Residual and exact Jacobian of Jeffery/FT/SRF at N points in the Newton unknowns.

    Build with :meth:`build` (None for models outside the family). Per-point arrays are indexed
    with :meth:`take`, so a Newton solver can evaluate any subset of its points.

    Attributes:
        closure: the model's closure.
        kappa: shape factor κ.
        factor: c (1, or k for SRF).
        dim: 3 or 2.
        D: rate of strain (M, d, d) or (d, d) (shared), 1/s.
        J_lin: flow-only Jacobian part (M, n, n) or (n, n), 1/s.
        r_lin: affine residual at x = 0 (M, n) or (n,), 1/s.
    """

    def __init__(self, closure, kappa, factor, dim, D, J_lin, r_lin):
        self.closure, self.kappa, self.factor, self.dim = closure, kappa, factor, dim
        self.D, self.J_lin, self.r_lin = D, J_lin, r_lin
        self.E = _basis(dim)
        self._rows = tuple(zip(*_indices(dim), strict=True))
        self._fast = _abasis.supports(closure)

    @classmethod
    def build(cls, model, L):
        """The reduced system of ``model`` in the flow L ((N, d, d) or (d, d)), or None.

        Args:
            model: an :class:`~fenicsvoid.orientation.models.OrientationModel`.
            L: velocity gradient, 1/s.

        Returns:
            :class:`ReducedFT`, or None if the model is not Jeffery, FT or SRF (exact types; RSC
            and the others derive from FT but add terms) or its closure has no ``contract``.
        """
        if not isinstance(model, OrientationModel) or not hasattr(model.closure, "contract"):
            return None
        if type(model) is RSC and cls is ReducedFT:
            return ReducedRSC.build(model, L)
        if type(model) not in (Jeffery, FolgarTucker, SRF):
            return None
        return cls._affine_system(model, L, getattr(model, "C_I", 0.0))

    @classmethod
    def _affine_system(cls, model, L, C_I):
        dim = model.dim
        L = np.asarray(L, dtype=float)
        D = 0.5 * (L + np.swapaxes(L, -1, -2))
        rate = np.sqrt(2.0 * np.einsum("...ij,...ij->...", D, D))
        if L.ndim == 3:  # per point: J_lin and r_lin are linear in (L, γ̇), one table each
            J_t, r_t = _affine_parts(model, np.eye(dim * dim).reshape(-1, dim, dim), 0.0, C_I)
            J_g, r_g = _affine_parts(model, np.zeros((1, dim, dim)), 1.0, C_I)
            n = r_g.shape[-1]
            L9 = L.reshape(L.shape[0], dim * dim)
            J_lin = (L9 @ J_t.reshape(dim * dim, n * n)).reshape(-1, n, n)
            J_lin += rate[:, None, None] * J_g
            r_lin = L9 @ r_t + rate[:, None] * r_g
        else:
            J_lin, r_lin = _affine_parts(model, L, rate, C_I)
        factor = float(getattr(model, "k", 1.0)) if type(model) is SRF else 1.0
        out = cls(model.closure, model.kappa, factor, dim, D, J_lin, r_lin)
        out.model = model
        return out

    def take(self, index):
        """The system at a subset of points (shared flows stay shared)."""
        if self.D.ndim == 2:
            return self
        out = type(self)(self.closure, self.kappa, self.factor, self.dim, self.D[index],
                         self.J_lin[index], self.r_lin[index])
        out.model = self.model
        return out

    def _a(self, x):
        dim = self.dim
        i, j = _indices(dim)
        a = np.zeros((x.shape[0], dim, dim))
        a[:, i, j] = x
        a[:, j, i] = x
        a[:, -1, -1] = 1.0 - np.trace(a[:, :-1, :-1], axis1=-2, axis2=-1)
        return a

    def _affine(self, x):
        return self.r_lin + np.einsum("...ij,...j->...i", self.J_lin, x)

    def residual(self, x):
        """R(x), shape (M, n), 1/s."""
        if self._fast:
            az, _ = _abasis.contract_rows(self.closure, x, self.D, self.E, self._rows, False)
            R = self._affine(x)
            R -= (2.0 * self.kappa) * az
            return R if self.factor == 1.0 else self.factor * R
        i, j = _indices(self.dim)
        az = self.closure.contract(self._a(x), self.D).az
        return self.factor * (self._affine(x) - 2.0 * self.kappa * az[:, i, j])

    def linearise(self, x):
        """(R (M, n), exact J (M, n, n), fallback (M,)) at unknowns x (M, n)."""
        if self._fast:  # closures in (δ, a, a²): component-wise, no fallback
            az, daz = _abasis.contract_rows(self.closure, x, self.D, self.E, self._rows, True)
            R = self._affine(x)
            R -= (2.0 * self.kappa) * az
            daz *= -2.0 * self.kappa
            daz += self.J_lin
            if self.factor != 1.0:
                R *= self.factor
                daz *= self.factor
            return R, daz, np.zeros(x.shape[0], dtype=bool)
        i, j = _indices(self.dim)
        out = self.closure.contract(self._a(x), self.D, self.E)
        R = self.factor * (self._affine(x) - 2.0 * self.kappa * out.az[:, i, j])
        dJ = np.moveaxis(out.daz[:, :, i, j], 0, -1)  # (M, n rows, n directions)
        J = self.factor * (self.J_lin - 2.0 * self.kappa * dJ)
        return R, J, out.fallback


def _soa(x):
    return np.ascontiguousarray(np.moveaxis(x, 0, -1))


def _smat(X, Y):
    return np.einsum("...ijn,...jkn->...ikn", X, Y)


class ReducedRSC(ReducedFT):
    """The reduced system of RSC (Eqs. 6.19–6.26 with §9 A3), in the Newton unknowns.

    ``F = F^FT − (1 − k)[2κ Φ diag(w) Φᵀ + 2C_Iγ̇(δ − αa)]`` with
    ``w_i = Λ_i φ_i·D·φ_i − φ_i·(A4:D)·φ_i`` (``(L4 − M4:A4):D`` in contracted form, as
    :class:`~fenicsvoid.orientation.models.RSC`). The IRD terms combine to ``k·2C_Iγ̇(δ − αa)``,
    affine in a, so the affine part is FT's with ``C_I → kC_I``; the rest is
    ``−2κ A4:D − 2κ(1 − k) Φ diag(w) Φᵀ``. With ``Ẽ = ΦᵀEΦ``, ``dΛ_i = Ẽ_ii``,
    ``Ω_lm = Ẽ_lm/(Λ_m − Λ_l)`` (spec 06 §4) and ``X̃ = ΦᵀXΦ``:
    ``d(φ_i·X·φ_i) = 2Σ_l Ω_li X̃_li + (Φᵀ dX Φ)_ii`` and
    ``d(Φ diag(w) Φᵀ) = Φ M Φᵀ``, ``M_lm = Ω_lm (w_m − w_l)`` (l ≠ m), ``M_ii = dw_i``.
    Where two eigenvalues of a are closer than the model's ``gap_tolerance`` the Jacobian column
    comes from central differences of R with the model's step (``FD_STEP``) and the point is
    flagged, as the model itself does.
    """

    @classmethod
    def build(cls, model, L):
        """The reduced RSC system, or None if ``model`` is not an RSC with a contracting closure."""
        if type(model) is not RSC or not hasattr(model.closure, "contract"):
            return None
        return cls._affine_system(model, L, model.k * model.C_I)

    def _correction(self, a, az, with_derivative, daz=None, eig=None):
        """(P = Φ diag(w) Φᵀ (d, d, n), dP (k, d, d, n) or None, degenerate (n,))."""
        lam, phi = eigen.sorted_eigh(a) if eig is None else eig
        inv, _ = eigen.inverse_gaps(lam, gap_tol=self.model.gap_tolerance)
        degenerate = eigen.eigenvalue_gap(lam) < self.model.gap_tolerance
        P = _soa(phi)  # P[i, m] = Φ_im
        PT = np.swapaxes(P, 0, 1)
        D = self.D[..., None] if self.D.ndim == 2 else _soa(self.D)
        Dt = _smat(_smat(PT, D), P)  # Φᵀ D Φ
        At = _smat(_smat(PT, _soa(az)), P)  # Φᵀ (A4:D) Φ
        L = _soa(lam)  # (d, n)
        dD, dA = np.einsum("iin->in", Dt), np.einsum("iin->in", At)
        w = L * dD - dA
        Pw = _smat(P * w[None], PT)
        if not with_derivative:
            return Pw, None, degenerate
        d = self.dim
        k = self.E.shape[0]
        Et = np.zeros((k, d, d, P.shape[-1]))
        for s, e in enumerate(self.E):
            for p, q in zip(*np.nonzero(e), strict=True):
                Et[s] += e[p, q] * P[p][:, None] * P[q][None, :]  # (ΦᵀEΦ)_lm = Σ E_pq Φ_pl Φ_qm
        omega = Et * _soa(inv)[None]  # Ω_lm = Ẽ_lm/(Λ_m − Λ_l)
        dlam = np.einsum("kiin->kin", Et)
        dA_ii = np.einsum("jin,kjin->kin", P, _smat(daz, P))  # (Φᵀ dAD Φ)_ii
        dw = (dlam * dD + L * 2.0 * np.einsum("klin,lin->kin", omega, Dt)
              - 2.0 * np.einsum("klin,lin->kin", omega, At) - dA_ii)
        M = omega * (w[None, None, :, :] - w[None, :, None, :])  # Ω_lm (w_m − w_l)
        idx = np.arange(d)
        M[:, idx, idx] = dw
        dP = _smat(_smat(P, M), PT)
        return Pw, dP, degenerate

    def residual(self, x):
        """R(x), shape (M, n), 1/s."""
        i, j = _indices(self.dim)
        a = self._a(x)
        eig = eigen.sorted_eigh(a)  # one decomposition for the closure and the correction
        az = self.closure.contract(a, self.D, eig=eig).az
        Pw, _, _ = self._correction(a, az, False, eig=eig)
        c = 2.0 * self.kappa * (1.0 - self.model.k)
        return self._affine(x) - 2.0 * self.kappa * az[:, i, j] - c * np.moveaxis(Pw, -1, 0)[
            :, i, j]

    def linearise(self, x):
        """(R (M, n), exact J (M, n, n), fallback (M,)) at unknowns x (M, n)."""
        i, j = _indices(self.dim)
        a = self._a(x)
        eig = eigen.sorted_eigh(a)  # one decomposition for the closure and the correction
        out = self.closure.contract(a, self.D, self.E, eig=eig)
        daz = np.ascontiguousarray(np.moveaxis(out.daz, 1, -1))  # (k, d, d, n)
        Pw, dP, degenerate = self._correction(a, out.az, True, daz, eig=eig)
        c = 2.0 * self.kappa * (1.0 - self.model.k)
        R = (self._affine(x) - 2.0 * self.kappa * out.az[:, i, j]
             - c * np.moveaxis(Pw, -1, 0)[:, i, j])
        dJ = np.moveaxis(out.daz[:, :, i, j], 0, -1)
        dC = np.moveaxis(np.moveaxis(dP, -1, 1)[:, :, i, j], 0, -1)
        J = self.J_lin - 2.0 * self.kappa * dJ - c * dC
        fallback = np.asarray(out.fallback, dtype=bool).copy()
        if np.any(degenerate):  # the model's own treatment: central differences, flagged
            bad = np.flatnonzero(degenerate)
            sub = self.take(bad)
            for s in range(x.shape[1]):
                step = np.zeros((bad.size, x.shape[1]))
                step[:, s] = FD_STEP
                J[bad, :, s] = (sub.residual(x[bad] + step) - sub.residual(x[bad] - step)) / (
                    2.0 * FD_STEP)
            fallback |= degenerate
        return R, J, fallback
