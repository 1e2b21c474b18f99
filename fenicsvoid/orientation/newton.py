# SPDX-License-Identifier: MIT
"""Batched Newton steady state of an orientation model: F(a) = 0 for N points at once (spec 06 §6).

Unknowns (spec 06 §1): ``x = [a11, a12, a13, a22, a23]`` in 3-D (``a33 = 1 − a11 − a22``) and
``x = [a11, a12]`` in 2-D (``a22 = 1 − a11``). The residual is ``R = [F11, F12, F13, F22, F23]``
(2-D: ``[F11, F12]``) and the exact Jacobian is ``J[:, s] = vec(dF[E_s])`` along the symmetric,
trace-free basis ``E1 = e1e1 − e3e3, E2 = e1e2 + e2e1, E3 = e1e3 + e3e1, E4 = e2e2 − e3e3,
E5 = e2e3 + e3e2`` (2-D: ``e1e1 − e2e2, e1e2 + e2e1``), since ``∂a/∂x_s = E_s``.

The iteration, "Specified implementation" of spec 06 §6, for all points together:

1. ``R``, ``J`` for every active point (one call of :meth:`OrientationModel.linearise`);
2. converged where ``‖R‖₂ ≤ tol·s`` with ``s = max(γ̇, ω)`` of the point's flow
   (``γ̇ = sqrt(2D:D)``, ``ω = sqrt(2W:W)``);
3. ``Δx`` from one vectorised LU with partial pivoting over the (M, n, n) stack
   (:func:`batched_solve`, LAPACK's algorithm written over the point axis) with rows scaled to
   unit norm; where
   ``cond₂`` of that row-equilibrated J exceeds 1e12 the minimum-norm least-squares step
   (pseudo-inverse, singular values below ``1e-12 σ_max`` dropped) replaces it (a zero or
   non-finite row leaves the point where it is);
4. backtracking: the step is halved until ``‖R(x + tΔx)‖ < (1 − 1e-4 t)‖R(x)‖``, down to
   ``t_min = 1/64``; if even ``t_min`` fails, the ``t_min`` step is taken (and counted);
5. stop a point as ``stagnated`` when ``‖tΔx‖∞ < 1e-14`` with R above tolerance, ``diverged``
   when R or x is no longer finite, ``maxiter`` after ``max_iter`` iterations; a non-converged
   point whose last Jacobian had ``cond₂ > 1e12`` is reported ``singular``;
6. physicality at convergence: eigenvalues of a in ``[−1e-8, 1 + 1e-8]`` (symmetry and unit
   trace hold by construction of a from x), else ``nonphysical``.

Failed points are retried, the failed ones only, from (spec 06 §6 item 4): the Table-6.16-type
guess of :func:`table_6_16_guess`, the Jeffery blend of :func:`jeffery_blend_guess`, and
pseudo-transient continuation (fixed-step RK4 of the model's own ODE from the given guess, or
from the isotropic state when that guess is not physical, over ``continuation_strain`` strain
units, then Newton). Every attempt that failed is reported in the point's ``reason``.

Evaluation. Jeffery, FT and SRF are evaluated through
:class:`fenicsvoid.orientation.reduced.ReducedFT`: the flow-only part of J is built once per point
and per solve, and the closure enters only as ``A4:D`` and ``dA4[E_s]:D``
(:meth:`~fenicsvoid.orientation.closures.Closure.contract`, no fourth-order array is formed).
Every other model uses ``model.rate``/``model.linearise``. Both give the same R and exact J
(``reduced=False`` forces the general path; the tests compare them).

Choices the spec leaves open (recorded here):

* ``tol`` default 1e-10 (spec: ``tol_R``; 1e-6 mimics the paper); ``max_iter`` 50.
* An initial guess with (nearly) repeated eigenvalues (gap < 1e-8, e.g. ``I/3`` or the diagonal
  guesses of Table 6.16) is moved off the degeneracy by the convex blend
  ``(1 − 1e-6) a0 + 1e-6 Φ diag(0.5, 0.3, 0.2) Φᵀ`` (2-D: ``diag(0.6, 0.4)``) in a0's own
  eigenframe, which keeps it physical (spec 06 §4: "perturb initial guesses off degeneracy").
* ``L = 0``: R ≡ 0, every a is a steady state; the (perturbed) initial guess is returned as
  converged after 0 iterations, with the reason ``"flow at rest: every a is a steady state"``.
* Points are processed in chunks of ``chunk`` (default 8192) to bound the memory of the
  closure derivative (k·N·d⁴ numbers); inside a chunk the component-wise closure path works on
  blocks of :data:`fenicsvoid.orientation._abasis.BLOCK` points. While every point of a chunk is
  still active, the iteration works on the arrays themselves (no per-iteration copies).
* Eigenvalues for the degeneracy screen of the guesses, the physicality check and the
  stretching frame of :func:`table_6_16_guess` are computed in closed form
  (:func:`fenicsvoid.orientation.eigen.fast_eigvalsh`/``fast_eigh``; LAPACK at nearly repeated
  eigenvalues, where the degenerate guesses then get LAPACK's eigenvectors as before): one
  LAPACK call per point cost more than a Newton iteration at 1e5 points.
* ``jacobian = "fd"`` builds J by central differences of R with the step of spec 06 §10 item 2,
  ``h_s = 1e-6·max(|x_s|, 1e-3)`` (for the speed/accuracy benchmark).
* Multiple roots exist (HL2, spec 06 §8): the root reached depends on the guess; ``guess`` says
  which guess succeeded.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from fenicsvoid.orientation import eigen
from fenicsvoid.orientation.models import OrientationModel, spectrum
from fenicsvoid.orientation.reduced import ReducedFT

__all__ = ["GUESSES", "PAPER_AXES", "PHYSICAL_TOLERANCE", "SINGULAR_CONDITION", "STATUSES",
           "SteadyState", "basis", "batched_solve", "from_paper_frame", "from_unknowns",
           "jeffery_blend_guess", "jeffery_direction", "jeffery_vector_steady", "off_degeneracy",
           "steady_state", "table_6_16_guess", "to_paper_frame", "to_unknowns"]

PHYSICAL_TOLERANCE = 1e-8
"""Eigenvalues of a converged a must lie in [−tol, 1 + tol] (spec 06 §6 item 3)."""

SINGULAR_CONDITION = 1e12
"""cond₂(J) above which the least-squares step is used and a failure is called singular."""

STATUSES = ("converged", "nonphysical", "maxiter", "singular", "stagnated", "diverged")
"""Per-point outcomes; ``status_code`` indexes this tuple."""

GUESSES = ("given", "table_6_16", "jeffery_blend", "continuation")
"""Initial guesses in the order they are tried."""

_DEGENERATE_GUESS_GAP = 1e-8
_BLEND = 1e-6


def basis(dim):
    """Trace-free symmetric basis E_s with ``∂a/∂x_s = E_s`` (spec 06 §1), shape (n, d, d).

    Args:
        dim: 3 (n = 5) or 2 (n = 2).
    """
    if dim == 3:
        idx = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2))
    elif dim == 2:
        idx = ((0, 0), (0, 1))
    else:
        raise ValueError(f"dim: expected 2 or 3, found {dim!r}")
    E = np.zeros((len(idx), dim, dim))
    for s, (i, j) in enumerate(idx):
        E[s, i, j] += 1.0
        E[s, j, i] += 1.0
        if i == j:
            E[s, i, j] = 1.0
            E[s, -1, -1] = -1.0
    return E


def _indices(dim):
    return ((0, 0, 0, 1, 1), (0, 1, 2, 1, 2)) if dim == 3 else ((0, 0), (0, 1))


def to_unknowns(a):
    """Newton unknowns x of tensors a (spec 06 §1): (N, d, d) → (N, 5) or (N, 2)."""
    a = np.asarray(a, dtype=float)
    i, j = _indices(a.shape[-1])
    return a[..., i, j]


def from_unknowns(x, dim):
    """Tensors a from unknowns x (spec 06 §1): (N, n) → (N, d, d), symmetric with unit trace."""
    x = np.asarray(x, dtype=float)
    a = np.zeros((*x.shape[:-1], dim, dim))
    i, j = _indices(dim)
    a[..., i, j] = x
    a[..., j, i] = x
    a[..., -1, -1] = 1.0 - np.trace(a[..., :-1, :-1], axis1=-2, axis2=-1)
    return a


PAPER_AXES = (1, 2, 0)
"""Axis i of the *field frame* (``v1 = γ̇x2``: flow 1, gradient 2, vorticity 3;
:data:`fenicsvoid.kinematics.FRAMES`) is axis ``PAPER_AXES[i]`` of the frame of the Chapter 6
MATLAB code (spec 06 §9 A1), whose simple shear has vorticity axis 1, flow axis 2 and gradient
axis 3. Neither is the dissertation frame of spec 05 §1 (``v3 = γ̇X2``) in which the scenes
compute; the orientation functions themselves take L and a in any frame."""


def from_paper_frame(a):
    """A tensor (…, 3, 3) given in the Chapter 6 code's frame, in the field frame (spec 06 §9 A1).

    The code's labels map as: code A22 (flow) → field a11, code A33 (gradient) → field a22,
    code A11 (vorticity) → field a33, code A23 (flow–gradient) → field a12. For the scenes'
    dissertation frame follow with :func:`fenicsvoid.kinematics.from_frame` (``"field"``).
    """
    a = np.asarray(a, dtype=float)
    idx = np.array(PAPER_AXES)
    return a[..., idx[:, None], idx[None, :]]


def to_paper_frame(a):
    """Inverse of :func:`from_paper_frame`: a field-frame (…, 3, 3) tensor in the code's frame."""
    a = np.asarray(a, dtype=float)
    inv = np.argsort(PAPER_AXES)
    return a[..., inv[:, None], inv[None, :]]


def _flow_scale(L):
    D = 0.5 * (L + np.swapaxes(L, -1, -2))
    W = 0.5 * (L - np.swapaxes(L, -1, -2))
    g = np.sqrt(2.0 * np.einsum("...ij,...ij->...", D, D))
    w = np.sqrt(2.0 * np.einsum("...ij,...ij->...", W, W))
    return np.maximum(g, w)


def off_degeneracy(a, *, gap=_DEGENERATE_GUESS_GAP, weight=_BLEND):
    """Move tensors with (nearly) repeated eigenvalues off the degeneracy (module docstring).

    Args:
        a: tensors (N, d, d).
        gap: eigenvalue gap treated as repeated.
        weight: blend weight of the separating tensor.

    Returns:
        a copy of a in which the degenerate points are replaced by
        ``(1 − w)a + w Φ diag(t) Φᵀ`` (t distinct, unit sum).
    """
    a = np.array(a, dtype=float, copy=True)
    d = a.shape[-1]
    lam = eigen.fast_eigvalsh(a)  # screen; the few degenerate points get LAPACK's eigenvectors
    near = np.flatnonzero(np.min(lam[..., :-1] - lam[..., 1:], axis=-1) < 10.0 * gap)
    if near.size:
        sp = spectrum(a[near], gap_tolerance=gap)
        deg = near[sp.degenerate]
        if deg.size:
            t = np.array([0.5, 0.3, 0.2]) if d == 3 else np.array([0.6, 0.4])
            phi = sp.vectors[sp.degenerate]
            a[deg] = (1.0 - weight) * a[deg] + weight * (phi * t) @ np.swapaxes(phi, -1, -2)
    return a


def table_6_16_guess(L, dim=3):
    """Table-6.16-type initial guess built from the flow's principal stretching frame.

    The published guesses (Table 6.16) are diagonal in frames that do not match the flows as
    printed (spec 06 §9 A16). Here the principal rates ``d1 ≥ d2 ≥ d3`` and directions q_i of D
    classify the flow: one stretching direction (``d2 < −1e-3 d1``, uniaxial-like, Table (iii):
    0.80) → ``(0.80, 0.11, 0.09)``; planar (``|d2| ≤ 1e-3 d1``: shear, PST; Table (i)) →
    ``(0.55, 0.35, 0.10)``; two stretching directions (biaxial-like, Table (iv)) →
    ``(0.41, 0.39, 0.20)``; the weights are put on q1, q2, q3 and are distinct (off degeneracy).
    2-D: ``(0.7, 0.3)``. L = 0 gives the perturbed isotropic state.

    Args:
        L: velocity gradient (N, d, d) or (d, d), 1/s.
        dim: 3 or 2.

    Returns:
        a0, shape (N, d, d) (or (1, d, d) for a single L).
    """
    L = np.asarray(L, dtype=float)
    if L.ndim == 2:
        L = L[None]
    D = 0.5 * (L + np.swapaxes(L, -1, -2))
    if dim == 3:  # closed form, LAPACK at repeated rates (eigen.fast_eigh)
        rates, q = eigen.fast_eigh(D)
    else:
        rates, q = np.linalg.eigh(D)
        rates, q = rates[..., ::-1], q[..., ::-1]
    if dim == 2:
        w = np.broadcast_to(np.array([0.7, 0.3]), rates.shape).copy()
    else:
        d1 = np.maximum(rates[..., 0], 1e-300)
        r2 = rates[..., 1] / d1
        w = np.empty_like(rates)
        w[:] = (0.55, 0.35, 0.10)
        w[r2 < -1e-3] = (0.80, 0.11, 0.09)
        w[r2 > 1e-3] = (0.41, 0.39, 0.20)
    a0 = (q * w[..., None, :]) @ np.swapaxes(q, -1, -2)
    rest = np.all(rates == 0.0, axis=-1)
    if np.any(rest):
        a0[rest] = off_degeneracy(np.broadcast_to(np.eye(dim) / dim, (int(rest.sum()), dim, dim)))
    return 0.5 * (a0 + np.swapaxes(a0, -1, -2))


def jeffery_direction(L, shape_factor):
    """Stable Jeffery direction: the real eigenvector of ``B = W + κD`` (spec 06 §2.1 (b)).

    The unit eigenvector with the largest real eigenvalue among the real ones; ``p·W·p = 0``
    makes every fixed point of Jeffery's equation an eigenvector of B.

    Args:
        L: velocity gradient (N, d, d) or (d, d), 1/s.
        shape_factor: κ.

    Returns:
        p, shape (N, d), unit, sign fixed so that its largest component is positive.
    """
    L = np.asarray(L, dtype=float)
    if L.ndim == 2:
        L = L[None]
    B = 0.5 * (L - np.swapaxes(L, -1, -2)) + shape_factor * 0.5 * (L + np.swapaxes(L, -1, -2))
    lam, vec = np.linalg.eig(B)
    real = np.abs(lam.imag) <= 1e-12 * np.maximum(np.abs(lam).max(axis=-1, keepdims=True), 1e-300)
    key = np.where(real, lam.real, -np.inf)
    k = np.argmax(key, axis=-1)
    p = np.real(np.take_along_axis(vec, k[:, None, None], axis=-1)[..., 0])
    p /= np.linalg.norm(p, axis=-1, keepdims=True)
    sign = np.sign(np.take_along_axis(p, np.argmax(np.abs(p), axis=-1)[:, None], axis=-1))
    return p * sign


def jeffery_blend_guess(L, shape_factor, dim=3):
    """Initial guess ``0.7 pp + 0.3 I/d`` with p from :func:`jeffery_direction` (spec 06 §6).

    The blend has a repeated eigenvalue; it is moved off it by :func:`off_degeneracy`.

    Returns:
        a0, shape (N, d, d).
    """
    p = jeffery_direction(L, shape_factor)
    a0 = 0.7 * np.einsum("ni,nj->nij", p, p) + 0.3 * np.eye(dim) / dim
    return off_degeneracy(a0, gap=1e-3, weight=1e-3)


def jeffery_vector_steady(L, shape_factor, p0, *, tol=1e-12, max_iter=50):
    """Jeffery vector fixed point by Newton on (p2, p3) with ``p1 = +sqrt(1 − p2² − p3²)``.

    Spec 06 §2.1 (a): ``ṗ = W·p + κ(D·p − (p·D·p)p)`` (Eq. 6.5), Jacobian Eq. 6.8 reduced by the
    chain rule ``∂p1/∂p_k = −p_k/p1``; the residual is ``(ṗ2, ṗ3)``. Check against
    :func:`jeffery_direction` (spec 06 §2.1 (b)).

    Args:
        L: velocity gradient (3, 3), 1/s.
        shape_factor: κ.
        p0: starting direction (3,) with p0·e1 > 0.
        tol: tolerance on ‖(ṗ2, ṗ3)‖₂ relative to γ̇.
        max_iter: iteration cap.

    Returns:
        (p, iterations).

    Raises:
        RuntimeError: no convergence within max_iter, or p1 → 0 (the chart p1 > 0 fails).
    """
    from fenicsvoid.orientation.models import jeffery_vector_jacobian, jeffery_vector_rate

    L = np.asarray(L, dtype=float)
    p = np.asarray(p0, dtype=float) / np.linalg.norm(p0)
    if p[0] <= 0:
        raise ValueError(f"p0: expected p0·e1 > 0 (chart p1 = +sqrt(1 − p2² − p3²)), found {p0!r}")
    y = p[1:].copy()
    scale = max(float(_flow_scale(L)), 1e-300)
    for it in range(max_iter + 1):
        s = 1.0 - y @ y
        if not s > 1e-14:
            raise RuntimeError(f"Jeffery vector Newton left the chart p1 > 0 at iteration {it}")
        p = np.array([np.sqrt(s), *y])
        r = jeffery_vector_rate(p, L, shape_factor)[1:]
        if np.linalg.norm(r) <= tol * scale:
            return p, it
        J = jeffery_vector_jacobian(p, L, shape_factor)
        dp = np.vstack([-y / p[0], np.eye(2)])  # ∂p/∂(p2, p3), (3, 2)
        Jr = (J @ dp)[1:]
        y = y - np.linalg.solve(Jr, r)
    raise RuntimeError(f"Jeffery vector Newton: no convergence in {max_iter} iterations "
                       f"(|R| = {np.linalg.norm(r):.3e})")


@dataclasses.dataclass
class SteadyState:
    """Result of :func:`steady_state` for N points.

    Attributes:
        a: steady orientation tensors (N, d, d) (the last iterate where not converged).
        x: unknowns (N, n).
        status: per-point outcome, one of :data:`STATUSES`, shape (N,) str.
        converged: shape (N,) bool.
        iterations: Newton iterations of the attempt that produced ``a``, shape (N,) int.
        total_iterations: Newton iterations over all attempts, shape (N,) int.
        residual_norm: ‖R‖₂ at ``a`` (1/s), shape (N,).
        guess: which initial guess produced ``a`` (:data:`GUESSES`), shape (N,) str.
        fallback: a closure or model used its finite-difference fallback at this point during
            the final attempt, shape (N,) bool.
        line_search_failures: accepted t_min steps during the final attempt, shape (N,) int.
        reason: "" where converged, else why every attempt failed, shape (N,) object.
        residual_history: ‖R‖₂ per iteration of the first attempt, shape (K + 1, N), NaN after
            a point stopped; K is the largest number of iterations any point used in that
            attempt (rows after it would be all NaN and are not stored: 8 bytes per point and
            row matter at 1e6 points).
        growth_rate: largest real part of the eigenvalues of J at ``a`` (1/s), shape (N,):
            negative for a root that is stable under time integration, positive for one that a
            transient leaves (e.g. the HL2 root of spec 06 §8); NaN where not computed.
    """

    a: np.ndarray
    x: np.ndarray
    status: np.ndarray
    converged: np.ndarray
    iterations: np.ndarray
    total_iterations: np.ndarray
    residual_norm: np.ndarray
    guess: np.ndarray
    fallback: np.ndarray
    line_search_failures: np.ndarray
    reason: np.ndarray
    residual_history: np.ndarray
    growth_rate: np.ndarray

    @property
    def all_converged(self):
        """True when every point converged to a physical root."""
        return bool(np.all(self.converged))

    def raise_on_failure(self):
        """Raise RuntimeError listing the failed points and why (up to 10 of them)."""
        bad = np.flatnonzero(~self.converged)
        if bad.size:
            lines = [f"point {i}: {self.status[i]}: {self.reason[i]}" for i in bad[:10]]
            more = f" (and {bad.size - 10} more)" if bad.size > 10 else ""
            raise RuntimeError(f"Newton steady state failed at {bad.size} of {self.a.shape[0]} "
                               f"points{more}:\n" + "\n".join(lines))
        return self


def _raw_residual(model, x, L):
    return to_unknowns(model.rate(from_unknowns(x, model.dim), L))


def _raw_linearise(model, x, L, E, jacobian):
    a = from_unknowns(x, model.dim)
    if jacobian == "exact":
        lin = model.linearise(a, L, E)
        R = to_unknowns(lin.rate)
        J = np.moveaxis(to_unknowns(lin.derivative), 0, -1)
        return R, J, lin.fallback
    return _fd_linearise(lambda x_: _raw_residual(model, x_, L), x)


def _fd_linearise(residual, x):
    """R and the central-difference J (step of spec 06 §10 item 2) from a residual function."""
    R = residual(x)
    n = x.shape[-1]
    J = np.empty((*x.shape, n))
    h = 1e-6 * np.maximum(np.abs(x), 1e-3)
    for s in range(n):
        step = np.zeros_like(x)
        step[:, s] = h[:, s]
        J[:, :, s] = (residual(x + step) - residual(x - step)) / (2.0 * h[:, s, None])
    return R, J, np.zeros(x.shape[0], dtype=bool)


class _Evaluator:
    """R and (R, J, fallback) at any subset of one chunk's points (module docstring).

    Jeffery, FT and SRF use :class:`~fenicsvoid.orientation.reduced.ReducedFT` (the flow-only
    part of J built once per point, the closure only contracted with D); every other model goes
    through ``model.rate``/``model.linearise``. Both give the same R and exact J.
    """

    def __init__(self, model, L, jacobian, reduced=True, size=None):
        self.model, self.L, self.jacobian = model, L, jacobian
        self.E = basis(model.dim)
        self.system = ReducedFT.build(model, L) if reduced else None
        self.size = size

    def _all(self, idx):  # idx (sorted, unique) is every point: no copies of per-point data
        return idx is None or (self.size is not None and idx.size == self.size)

    def _sys(self, idx):
        return self.system if self._all(idx) else self.system.take(idx)

    def _L(self, idx):
        return self.L if self._all(idx) else _take(self.L, idx)

    def raw_residual(self, idx, x):
        if self.system is not None:
            return self._sys(idx).residual(x)
        return _raw_residual(self.model, x, self._L(idx))

    def raw_linearise(self, idx, x):
        if self.jacobian == "fd":
            return _fd_linearise(lambda x_: self.raw_residual(idx, x_), x)
        if self.system is not None:
            return self._sys(idx).linearise(x)
        return _raw_linearise(self.model, x, self._L(idx), self.E, "exact")

    def residual(self, idx, x):
        n = x.shape[-1]
        return _guarded(self.raw_residual, idx, x, lambda m: np.full((m, n), np.nan))

    def linearise(self, idx, x):
        """(R (M, n), J (M, n, n), fallback (M,)) at unknowns x (NaN where undefined)."""
        n = x.shape[-1]
        return _guarded(self.raw_linearise, idx, x,
                        lambda m: (np.full((m, n), np.nan), np.full((m, n, n), np.nan),
                                   np.zeros(m, dtype=bool)))


def _guarded(fn, idx, x, nan_result):
    """Evaluate ``fn(idx, x)`` on a batch, with NaN where a closure raises ValueError.

    A closure's formula can be undefined at a non-physical iterate (HL2 with a:a > 1, a pole of
    a rational closure). The batch is then split and NaN returned for the offending points, so
    that their step is rejected or the point is reported as diverged.
    """
    try:
        return fn(idx, x)
    except ValueError:
        M = x.shape[0]
        if M == 1:
            return nan_result(1)
        if idx is None:
            idx = np.arange(M)
        h = M // 2
        parts = [_guarded(fn, idx[sl], x[sl], nan_result) for sl in (slice(0, h), slice(h, M))]
        return tuple(np.concatenate(p) for p in zip(*parts, strict=True)) if isinstance(
            parts[0], tuple) else np.concatenate(parts)


def batched_solve(A, b):
    """Solve ``A x = b`` for a stack of small systems, with ``det A``, vectorised over the stack.

    Gaussian elimination with partial pivoting (the algorithm of LAPACK's getrf/getrs, which
    ``np.linalg.solve`` calls once per matrix), written over the point axis: for n ≤ 5 unknowns
    it is a few dozen whole-array operations instead of M small LAPACK calls, and the
    determinant (product of the pivots with the sign of the row swaps) comes for free.

    Args:
        A: matrices (M, n, n).
        b: right-hand sides (M, n).

    Returns:
        ``(x (M, n), det (M,))``; a zero pivot gives a non-finite x at that point (the caller
        screens singular points by det).
    """
    M, n = b.shape
    U = np.array(np.moveaxis(A, 0, -1), dtype=float, order="C")  # (n rows, n cols, M)
    y = np.array(b.T, dtype=float, order="C")  # (n, M)
    det = np.ones(M)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for k in range(n):
            best = np.abs(U[k, k])
            piv = np.full(M, k)
            for r in range(k + 1, n):
                v = np.abs(U[r, k])
                bigger = v > best
                piv[bigger] = r
                best = np.maximum(best, v)
            swap = np.flatnonzero(piv != k)
            if swap.size:
                p = piv[swap]
                row, rhs = U[k][:, swap], y[k, swap]
                U[k][:, swap] = U[p, :, swap].T
                U[p, :, swap] = row.T
                y[k, swap] = y[p, swap]
                y[p, swap] = rhs
                det[swap] *= -1.0
            det *= U[k, k]
            pivot = np.where(U[k, k] != 0.0, U[k, k], np.inf)  # zero pivot: no elimination
            for r in range(k + 1, n):
                f = U[r, k] / pivot
                U[r, k + 1:] -= f * U[k, k + 1:]
                y[r] -= f * y[k]
        x = np.empty_like(y)
        for k in range(n - 1, -1, -1):
            acc = y[k] - np.einsum("jm,jm->m", U[k, k + 1:], x[k + 1:]) if k < n - 1 else y[k]
            x[k] = acc / U[k, k]
    return x.T, det


def _solve(J, R):
    """Newton step ``J Δx = −R``; least-squares step where the row-equilibrated J is singular.

    Rows are scaled to unit norm (the same equations, better scaled). A cheap screen flags
    candidates by the Hadamard ratio ``|det J̃| < 1e-9`` of the scaled J̃ (for unit rows
    ``|det J̃| ≤ n^{n/2}/cond₂``, so every ``cond₂ > 1e12`` is caught); only those get an SVD.
    The step and det come from one vectorised LU (:func:`batched_solve`).
    """
    rows = np.linalg.norm(J, axis=-1)
    zero = ~(rows.min(axis=-1) > 0) | ~np.all(np.isfinite(J), axis=(-2, -1))
    safe = np.where(rows > 0, rows, 1.0)
    Jn = J / safe[..., None]
    Jn[zero] = np.eye(J.shape[-1])
    Rn = R / safe
    Rn[zero] = 0.0
    step, det = batched_solve(Jn, -Rn)
    suspect = ~(np.abs(det) >= 1e-9) | zero
    bad = zero.copy()
    if np.any(suspect & ~zero):
        s_idx = np.flatnonzero(suspect & ~zero)
        sv = np.linalg.svd(Jn[s_idx], compute_uv=False)
        with np.errstate(divide="ignore", invalid="ignore"):
            cond = np.where(sv[:, -1] > 0, sv[:, 0] / sv[:, -1], np.inf)
        bad[s_idx] = ~(cond <= SINGULAR_CONDITION)
    dx = np.zeros_like(R)
    good = ~bad
    dx[good] = step[good]
    ls = bad & ~zero
    if np.any(ls):
        pinv = np.linalg.pinv(Jn[ls], rcond=1e-12)
        dx[ls] = -np.einsum("mij,mj->mi", pinv, Rn[ls])
    return dx, bad


def _take(L, index):
    return L if L.ndim == 2 else L[index]


def _physical(x, dim):
    lam = eigen.fast_eigvalsh(from_unknowns(x, dim))
    return (lam.min(axis=-1) >= -PHYSICAL_TOLERANCE) & (lam.max(axis=-1) <= 1 + PHYSICAL_TOLERANCE)


def _newton(model, L, x0, *, tol, max_iter, line_search, jacobian, reduced=True):
    """Damped Newton for a batch; returns per-point arrays (see :func:`steady_state`)."""
    dim = model.dim
    M, n = x0.shape
    ev = _Evaluator(model, L, jacobian, reduced, size=M)
    scale = _flow_scale(L)
    scale = np.broadcast_to(scale, (M,)) if np.ndim(scale) == 0 else scale
    x = x0.copy()
    status = np.full(M, "", dtype=object)
    iters = np.zeros(M, dtype=int)
    ls_fail = np.zeros(M, dtype=int)
    fallback = np.zeros(M, dtype=bool)
    singular = np.zeros(M, dtype=bool)
    history = np.full((max_iter + 1, M), np.nan)
    rest = scale == 0.0
    R, J, fb = ev.linearise(None, x)
    fallback |= fb
    rn = np.linalg.norm(R, axis=-1)
    rn[~np.isfinite(rn)] = np.inf
    history[0] = rn
    have_J = np.ones(M, dtype=bool)
    status[rest] = "converged"
    done = rest.copy()  # status set (kept beside the strings: comparing them costs per point)
    for it in range(max_iter + 1):
        active = ~done
        conv = active & (rn <= tol * scale)
        status[conv] = "converged"
        div = active & ~np.isfinite(rn)
        status[div] = "diverged"
        done |= conv | div
        active = ~done
        if it == max_iter or not np.any(active):
            status[active] = "maxiter"
            break
        idx = np.flatnonzero(active)
        sel = slice(None) if idx.size == M else idx  # every point active: views, not copies
        need = idx[~have_J[idx]]
        if need.size:
            Rn, Jn, fb = ev.linearise(need, x[need])
            R[need], J[need] = Rn, Jn
            fallback[need] |= fb
        dx, bad = _solve(J[sel], R[sel])
        singular[sel] = bad
        t = np.ones(idx.size)
        x_new = x[sel] + dx
        R_new, J_new, fb_new = ev.linearise(idx, x_new)
        rn_new = np.linalg.norm(R_new, axis=-1)
        rn_new[~np.isfinite(rn_new)] = np.inf
        fresh = np.ones(idx.size, dtype=bool)  # J_new valid at x_new
        if line_search:
            reject = ~(rn_new < (1.0 - 1e-4 * t) * rn[idx])
            while np.any(reject) and t[reject].min() > 1.0 / 64.0:
                r = np.flatnonzero(reject)
                t[r] *= 0.5
                x_new[r] = x[idx[r]] + t[r, None] * dx[r]
                R_new[r] = ev.residual(idx[r], x_new[r])
                rn_r = np.linalg.norm(R_new[r], axis=-1)
                rn_r[~np.isfinite(rn_r)] = np.inf
                rn_new[r] = rn_r
                fresh[r] = False
                reject[r] = ~(rn_r < (1.0 - 1e-4 * t[r]) * rn[idx[r]])
            ls_fail[idx[reject]] += 1
        step = np.abs(x_new - x[sel]).max(axis=-1)
        if idx.size == M and fresh.all():  # the new arrays replace the old ones
            x, R, J = x_new, R_new, J_new
            fallback |= fb_new
        else:
            x[idx] = x_new
            R[idx] = R_new
            J[idx[fresh]] = J_new[fresh]
            fallback[idx[fresh]] |= fb_new[fresh]
        have_J[sel] = fresh
        rn[sel] = rn_new
        iters[sel] += 1
        history[it + 1, sel] = rn_new
        stag = (step < 1e-14) & ~(rn_new <= tol * scale[idx]) & np.isfinite(rn_new)
        status[idx[stag]] = "stagnated"
        done[idx[stag]] = True
    failed = status != "converged"
    status[failed & singular & (status != "diverged")] = "singular"
    conv = status == "converged"
    ok = np.ones(M, dtype=bool)
    ok[conv] = _physical(x[conv], dim)
    status[conv & ~ok] = "nonphysical"
    history = history[: int(iters.max(initial=0)) + 1]
    return x, status, iters, rn, fallback, ls_fail, history, rest


def _describe_failure(status, it, rn, x, dim):
    if status == "nonphysical":
        lam = np.linalg.eigvalsh(from_unknowns(x[None], dim))[0]
        return (f"nonphysical root after {it} iterations (eigenvalues "
                f"{', '.join(f'{v:.6g}' for v in lam[::-1])} outside [0, 1])")
    what = {"maxiter": "no convergence within the iteration cap",
            "singular": "singular Jacobian (cond > 1e12) without convergence",
            "stagnated": "stagnated (step < 1e-14) above the tolerance",
            "diverged": "diverged (non-finite residual, or the closure is undefined at the "
                        "iterate)"}[status]
    return f"{what} after {it} iterations, |R| = {rn:.3e}"


def _initial(a0, model, L, M):
    dim = model.dim
    if a0 is None:
        return table_6_16_guess(np.broadcast_to(L, (M, dim, dim)) if L.ndim == 2 else L, dim)
    if isinstance(a0, str):
        if a0 != "isotropic":
            raise ValueError(f"a0: expected None, 'isotropic' or tensors (N, {dim}, {dim}), "
                             f"found {a0!r}")
        return np.broadcast_to(np.eye(dim) / dim, (M, dim, dim)).copy()
    a0 = np.asarray(a0, dtype=float)
    if a0.shape == (dim, dim):
        a0 = np.broadcast_to(a0, (M, dim, dim)).copy()
    if a0.shape != (M, dim, dim) or not np.all(np.isfinite(a0)):
        raise ValueError(f"a0: expected finite tensors of shape ({M}, {dim}, {dim}) or "
                         f"({dim}, {dim}), found shape {a0.shape}")
    if not np.allclose(a0, np.swapaxes(a0, -1, -2), atol=1e-12):
        raise ValueError("a0: expected symmetric tensors")
    tr = np.trace(a0, axis1=-2, axis2=-1)
    if not np.allclose(tr, 1.0, atol=1e-10):
        raise ValueError(f"a0: expected unit trace, found traces in [{tr.min():.6g}, "
                         f"{tr.max():.6g}]")
    return a0


def _continuation_start(a0, dim):
    x = to_unknowns(a0)
    ok = _physical(x, dim)
    start = a0.copy()
    start[~ok] = np.eye(dim) / dim
    return off_degeneracy(start)


def steady_state(model, L, a0=None, *, tol=1e-10, max_iter=50, line_search=True, retries=True,
                 jacobian="exact", chunk=8192, continuation_strain=50.0, stability=True,
                 reduced=True):
    """Steady orientation tensors ``F(a) = 0`` for N points by batched damped Newton (spec 06 §6).

    Args:
        model: an :class:`~fenicsvoid.orientation.models.OrientationModel`.
        L: velocity gradient, (N, d, d) or (d, d) (shared by the N points), 1/s.
        a0: initial guess: None (the Table-6.16-type guess of :func:`table_6_16_guess`),
            ``"isotropic"``, or tensors (N, d, d) / (d, d), symmetric with unit trace.
        tol: convergence when ``‖R‖₂ ≤ tol·max(γ̇, ω)`` (dimensionless).
        max_iter: iteration cap per attempt.
        line_search: backtracking on ‖R‖ (module docstring, item 4).
        retries: retry failed points from the alternative guesses (module docstring).
        jacobian: "exact" (default) or "fd" (central differences, for benchmarks).
        chunk: points per batch.
        continuation_strain: strain units ``γ̇t`` of the continuation run (last retry).
        stability: compute ``growth_rate`` (eigenvalues of J) at the converged points.
        reduced: evaluate Jeffery/FT/SRF through
            :class:`~fenicsvoid.orientation.reduced.ReducedFT` (same R and J, faster); False
            forces ``model.rate``/``model.linearise`` (for comparison).

    Returns:
        :class:`SteadyState`. Failures are reported per point, not raised; call
        :meth:`SteadyState.raise_on_failure` to turn them into a RuntimeError.

    Raises:
        ValueError: inconsistent shapes, a non-physical-format a0, or a bad option.
    """
    if not isinstance(model, OrientationModel):
        raise ValueError(f"model: expected an OrientationModel, found {model!r}")
    if jacobian not in ("exact", "fd"):
        raise ValueError(f"jacobian: expected 'exact' or 'fd', found {jacobian!r}")
    if not (isinstance(max_iter, int) and max_iter >= 1):
        raise ValueError(f"max_iter: expected an integer ≥ 1, found {max_iter!r}")
    if not tol > 0:
        raise ValueError(f"tol: expected a positive tolerance, found {tol!r}")
    if not (isinstance(chunk, int) and chunk >= 1):
        raise ValueError(f"chunk: expected a positive integer, found {chunk!r}")
    dim = model.dim
    L = np.asarray(L, dtype=float)
    if L.shape[-2:] != (dim, dim) or L.ndim not in (2, 3):
        raise ValueError(f"L: expected shape (N, {dim}, {dim}) or ({dim}, {dim}), found {L.shape}")
    if not np.all(np.isfinite(L)):
        raise ValueError("L: expected finite values")
    if L.ndim == 3:
        M = L.shape[0]
    elif a0 is not None and not isinstance(a0, str) and np.ndim(a0) == 3:
        M = np.shape(a0)[0]
    else:
        M = 1
    a_init = off_degeneracy(_initial(a0, model, L, M))
    parts = []
    for start in range(0, max(M, 1), chunk):  # M = 0 (e.g. a rank's empty share): one empty chunk
        sl = slice(start, min(start + chunk, M))
        parts.append(_steady_chunk(model, _take(L, sl), a_init[sl], tol=tol, max_iter=max_iter,
                                   line_search=line_search, retries=retries, jacobian=jacobian,
                                   continuation_strain=continuation_strain,
                                   stability=stability, reduced=reduced))
    rows = max(p.residual_history.shape[0] for p in parts)
    for p in parts:  # chunks may have used different numbers of iterations: pad with NaN
        h = p.residual_history
        if h.shape[0] < rows:
            p.residual_history = np.vstack([h, np.full((rows - h.shape[0], h.shape[1]), np.nan)])
    fields = {f.name: np.concatenate([getattr(p, f.name) for p in parts],
                                     axis=1 if f.name == "residual_history" else 0)
              for f in dataclasses.fields(SteadyState)}
    return SteadyState(**fields)


def _steady_chunk(model, L, a0, *, tol, max_iter, line_search, retries, jacobian,
                  continuation_strain, stability, reduced):
    dim = model.dim
    M = a0.shape[0]
    x0 = to_unknowns(a0)
    x, status, iters, rn, fb, lsf, history, rest = _newton(
        model, L, x0, tol=tol, max_iter=max_iter, line_search=line_search, jacobian=jacobian,
        reduced=reduced)
    total = iters.copy()
    guess = np.full(M, "given", dtype=object)
    reason = np.full(M, "", dtype=object)
    reason[rest] = "flow at rest: every a is a steady state"
    for i in np.flatnonzero(status != "converged"):
        reason[i] = "given guess: " + _describe_failure(status[i], iters[i], rn[i], x[i], dim)
    if retries:
        for name in GUESSES[1:]:
            bad = np.flatnonzero(status != "converged")
            if bad.size == 0:
                break
            Lb = _take(L, bad)
            if name == "table_6_16":
                start = table_6_16_guess(np.broadcast_to(Lb, (bad.size, dim, dim))
                                         if Lb.ndim == 2 else Lb, dim)
            elif name == "jeffery_blend":
                start = jeffery_blend_guess(np.broadcast_to(Lb, (bad.size, dim, dim))
                                            if Lb.ndim == 2 else Lb, model.kappa, dim)
            else:
                from fenicsvoid.orientation.transient import rk4

                begin = _continuation_start(a0[bad], dim)
                scale = np.max(_flow_scale(Lb))
                t_end = continuation_strain / scale
                n_steps = int(np.ceil(continuation_strain / 0.1))
                start = rk4(model, Lb, begin, t_end, n_steps=n_steps, keep=False).a[-1]
            xr, sr, ir, rr, fr, lr, _, _ = _newton(model, Lb, to_unknowns(start), tol=tol,
                                                   max_iter=max_iter, line_search=line_search,
                                                   jacobian=jacobian, reduced=reduced)
            total[bad] += ir
            won = sr == "converged"
            for j, i in enumerate(bad):
                if won[j]:
                    x[i], status[i], iters[i], rn[i], fb[i], lsf[i] = (xr[j], sr[j], ir[j], rr[j],
                                                                       fr[j], lr[j])
                    guess[i] = name
                    reason[i] = ""
                else:
                    reason[i] += f"; {name}: " + _describe_failure(sr[j], ir[j], rr[j], xr[j], dim)
    growth = np.full(M, np.nan)
    conv = np.flatnonzero((status == "converged") & ~rest)
    if stability and conv.size:
        _, J, _ = _Evaluator(model, L, jacobian, reduced).linearise(conv, x[conv])
        ok = np.all(np.isfinite(J), axis=(-2, -1))
        growth[conv[ok]] = np.linalg.eigvals(J[ok]).real.max(axis=-1)
    return SteadyState(a=from_unknowns(x, dim), x=x, status=status.astype(str),
                       converged=status == "converged", iterations=iters, total_iterations=total,
                       residual_norm=rn, guess=guess.astype(str), fallback=fb,
                       line_search_failures=lsf, reason=reason, residual_history=history,
                       growth_rate=growth)
