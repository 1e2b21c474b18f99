# SPDX-License-Identifier: MIT
"""Closure approximations ``A4(a)`` with exact directional derivatives ``dA4[E]`` (spec 06 §3–§5).

A closure maps the second-order orientation tensor ``a`` (symmetric, unit trace, shape
``(..., d, d)``) to an approximation of the fourth-order tensor ``a_ijkl``, shape
``(..., d, d, d, d)``. Every closure here also gives the exact directional derivative
``dA4[E] = d/dt A4(a + tE)|_{t=0}`` for symmetric E by the analytic chain rule, which the Newton
solver needs for its Jacobian (spec §1: ``J[:, s] = vec5(dF[E_s])``).

Closures (registry :data:`CLOSURES`; names are case-insensitive, :data:`ALIASES` maps the other
names of the spec, :data:`AMBIGUOUS` refuses names that mean different closures in different
codes):

=========  =================================================  ======  =====  =====  ======
name       formula (spec eq.)                                 dim     sym.   norm.  eigen
=========  =================================================  ======  =====  =====  ======
ISO        β1 = β2 = 1/15 (3-D), 1/8 (2-D) (Table 6.3)        3, 2    yes    no     no
LIN        −h1(δδ)₃ + h2(aδ)₆ (6.71, Table 6.1)               3, 2    yes    yes    no
QDR        a⊗a (6.69)                                         3, 2    no     yes    no
HYB1       f QDR + (1−f) LIN, f = a_f a:a − b_f (6.73–6.75)   3, 2    no     yes    no
HYB2       same, f = 1 − α^α det a (6.76/6.77)                3, 2    no     yes    no
SF2        β5 = β6 = 1, β8 = −2/⟨a²⟩ (Table 6.3)              3, 2    no     yes    no
HL1        β3 = 2/5, β5 = −1/5, β6 = 3/5, β7 = −2/5           3       no     no     no
HL2        α-weighted form of Table 6.3, (6.80/6.81)          3       no     no     no
IBOF       Σ β_m S(·⊗·) (6.104–6.112, Table C.1)              3       yes    yes    no
EBF-LIN    general linear orthotropic (C.2.1.1)               3       yes    yes    yes
ORS        Cintra–Tucker smooth (C.2.1.1)                     3       yes    yes    yes
EBF-QDR    general quadratic orthotropic (C.2.1.2)            3       yes    yes    yes
NAT1       Kuzmin natural, exact midpoint fit (C.2.1.2)       3       yes    yes    yes
ORF        Cintra–Tucker fitted (= ORT) (C.2.1.2)             3       yes    yes    yes
ORW        Chung–Kwon (= ORW2) (C.2.1.2)                      3       yes    yes    yes
NAT2       natural, extended quadratic fit (C.2.1.3)          3       yes    yes    yes
ORW3       Chung–Kwon cubic (C.2.1.3)                         3       yes    yes    yes
WTZ        Wetzel rational ellipsoid, N3/Q2 (6.96, C.2.1.3)   3       yes    yes    yes
LAR32      Mullens rational, N3/Q2 (C.2.1.3)                  3       yes    yes    yes
VST        Verweyst quartic EBOF (C.2.1.3)                    3       yes    yes    yes
FFLAR4     Mullens quartic (C.2.1.3)                          3       yes    yes    yes
LAR4       Mullens quartic (C.2.1.3)                          3       yes    yes    yes
=========  =================================================  ======  =====  =====  ======

"sym." is full (24-permutation) symmetry of ``a_ijkl``; every closure has the minor and major
symmetries ``a_ijkl = a_jikl = a_ijlk = a_klij``. "norm." is the normalisation
``a_ijkk = a_ij`` (for unit trace). "eigen" marks closures built on the eigen-decomposition.
Not implementable from the text (spec §3): ORL, the original Verleye–Dupret natural closure,
neural-network closures and Jack's sixth-order IBOF.

Other names (every alias, in one table; the README repeats it):

==========  ===========  ===============================================================
name        closure      meaning and source
==========  ===========  ===============================================================
ORT         ORF          Cintra–Tucker orthotropic fitted; "ORT" in the dissertation's
                         Tables 6.5/6.15 and its code (id −2.1), spec 06 §3
ORW2        ORW          Chung–Kwon's orthotropic closure, quadratic fit (ORW3 is the
                         cubic one), spec 06 §3
HYBRID      refused      ambiguous: HYB2 (f = 1 − 27 det a) is Advani–Tucker's (1990)
                         hybrid and fiberoripy's ``"HYBRID"``; HYB1 (f = (3/2) a:a − 1/2,
                         Eq. 6.75) was this project's earlier ``"HYBRID"``. Name HYB1 or
                         HYB2.
==========  ===========  ===============================================================

Representation. Every closure is written as
``A4 = Σ_rs Bo_rs U_r⊗U_s + Bc_rs (U_r,ik U_s,jl + U_r,il U_s,jk)`` over three symmetric basis
tensors ``U_r`` — ``(δ, a, a²)`` for the Hinch–Leal β-form (Eq. 6.78), HYB and IBOF, and the
eigenprojectors ``(φ1φ1, φ2φ2, φ3φ3)`` for the orthotropic closures — with symmetric coefficient
matrices ``Bo``, ``Bc`` that depend on ``a`` only through scalar invariants ``q_j`` (a:a, det a,
II, III, or Λ1, Λ2, Λ3). The full symmetrisation (Eq. 6.105) of symmetric X, Y is
``S(X⊗Y) = (1/6)(X_ijY_kl + X_ikY_jl + X_ilY_jk + X_klY_ij + X_jlY_ik + X_jkY_il)``, i.e.
``Bo = Bc = B/3`` for ``A4 = Σ B_rs S(U_r⊗U_s)``. An orthotropic tensor is
``Σ_m Ā_m φ_m⊗⁴ + 6 Σ_{m<n} Ā_(mn) S(φ_mφ_m ⊗ φ_nφ_n)`` with ``Ā_(23) = Ā44``, ``Ā_(13) = Ā55``,
``Ā_(12) = Ā66`` (Eqs. 6.83/6.90): this is Eq. 6.88 (``a_ijkl = Φ_imΦ_jnΦ_kpΦ_lq ā_mnpq``)
without rotating a 3⁴ array. The product rule then gives
``dA4[E] = Σ_j dq_j ∂A4/∂q_j + Σ_r (terms bilinear in dU_r and Bo U, Bc U)``, which is linear in
``vec(E)``: each point gets its Jacobian ``∂A_V/∂vec(E)`` (6 × 21 in 3-D, over the independent
components of the minor- and major-symmetric tensor), built once and applied to every direction.
Only the final scatter writes the ``d⁴`` components. Points are processed in blocks of
:data:`_CHUNK` so that the work stays in cache; directions given once for all points (E of shape
``(k, 1, d, d)``) are applied by one matrix product per block.

Choices the spec leaves open, and errata (spec §9), recorded here:

* **Input checks.** ``a`` must have shape ``(..., d, d)``, be finite, symmetric to
  :data:`SYMMETRY_TOL` (absolute) and have unit trace to :data:`TRACE_TOL`. Eigenvalues are not
  required to lie in [0, 1]: Newton iterates may leave the physical set and the solver, not the
  closure, reports that (spec §6 step 3). Two closures need a bound because their formula is
  singular outside it, and raise ``ValueError`` there: HL2 needs ``a:a ≤ 1 + 1e-12`` (α of
  Eq. 6.80 overflows for ``a:a > 1``, which only non-physical a reach), and the rational
  closures need every denominator ``|Q_k(Λ1, Λ2)| ≥ 1e-12``. E must be finite and symmetric to
  :data:`SYMMETRY_TOL` relative to ``max(1, max|E|)``; it need not be trace-free.
* **Derivative for any symmetric E.** The closures are functions of all symmetric a (through
  ``tr a``, ``a:a``, ``det a``, the eigenvalues), and ``dA4[E]`` is exact for every symmetric E.
  Where the spec writes a formula valid for trace-free E only, the general one is used, which
  agrees with it for ``tr E = 0``: IBOF ``dII = tr a tr E − a:E`` (spec: ``−a:E``) and
  ``dIII = adj(a):E``; the orthotropic normalisation uses the actual ``Λ3`` of ``a`` and
  ``dΛ3 = φ3·E·φ3`` (spec: ``dΛ3 = −dΛ1 − dΛ2``); ``Ā_k`` are the fits ``F_k(Λ1, Λ2)``.
* **Directions.** ``E`` broadcasts against ``a`` by numpy rules, so ``E`` of shape
  ``(k, ..., d, d)`` with ``a`` of shape ``(..., d, d)`` gives ``dA4`` of shape
  ``(k, ..., d, d, d, d)``; everything that depends on ``a`` alone is computed once.
* **Repeated eigenvalues** (spec §4). For the orthotropic closures a point is degenerate when two
  eigenvalues are closer than ``gap_tol`` (default :data:`~fenicsvoid.orientation.eigen.GAP_TOL`
  = 1e-9). There ``dA4[E]`` is computed by central finite differences,
  ``(A4(a + hE) − A4(a − hE))/(2h)`` with ``h = fd_step/max|E|`` (default :data:`FD_STEP` =
  1e-6, as the spec's FD check), and the point is flagged: :meth:`Closure.derivative_info`
  returns the boolean mask ``fallback`` (batch shape of ``a``), and
  :meth:`Closure.with_derivative`/:meth:`Closure.derivative` emit a
  :class:`DegenerateSpectrumWarning` naming the count. Values are always finite. The tensor
  itself is evaluated as usual there; for the fitted closures it then depends on which
  eigenvectors ``eigh`` returns inside the degenerate space (the fits are not transversely
  isotropic at ``Λ1 = Λ2`` or ``Λ2 = Λ3``), and the FD derivative can be large: it is a
  flagged surrogate, not a derivative (none exists). Perturbing guesses off degeneracy is the
  Newton solver's job (spec §4). ISO, LIN, QDR, HYB, SF2, HL1, HL2 and IBOF need no
  eigen-decomposition and never fall back.
* **Eigenvector derivative.** ``dΦ = ΦΩ`` with ``Ω_lk = φ_l·E·φ_k/(Λ_k − Λ_l)`` (spec §4, the
  order the spec checked against FD; :mod:`fenicsvoid.orientation.eigen`), giving
  ``d(φ_mφ_m) = dφ_m φ_m + φ_m dφ_m = Σ_{l≠m} Ω_lm (φ_lφ_m + φ_mφ_l)``; it is applied pairwise
  (``Ω_ml = −Ω_lm``), with the ``1/(Λ_m − Λ_l)`` of
  :func:`~fenicsvoid.orientation.eigen.inverse_gaps`.
* **IBOF errata** (spec §3, §9 A6). ``∂β1/∂II`` uses ``+8/15 β4`` (Eq. 6.108 prints ``−β4``);
  ``∂β/∂III`` uses ``j II^(i−j) III^(j−1)`` (Eq. 6.111 prints ``II^(i−j−1)``). Both follow from
  differentiating Eq. 6.107 and Eq. 6.109 directly, which is what the code does; Table C.1 is in
  the binomial order of ``II^(i−j) III^j``.
* **VST ordering** (spec §9 A7). The table is printed in Verweyst's term order and is evaluated
  with those exponents (uniaxial Ā ≈ (1, 0, −1e-4); read in binomial order it would give
  (9.58, 2.56, 17.57)).
* **LIN derivative.** Eq. 6.72 has index typos; ``dA4`` is the h2 term of Eq. 6.71 with
  ``a → E``.
* **HYB2** uses ``α^α`` with α = 3 (27) in 3-D and α = 2 (4) in 2-D (Eq. 6.76).
* **HL2 at uniaxial states.** ``α = exp(2(1−3⟨a²⟩)/(1−⟨a²⟩)) → 0`` as ``⟨a²⟩ → 1⁻``; α and
  ``dα = −4α/(1−⟨a²⟩)² d⟨a²⟩`` are set to 0 for ``1 − ⟨a²⟩ ≤ 1e-150`` (their limits) instead of
  evaluating 0/0.
* **Planar closures** (``dim = 2``) are those whose constants the spec gives in 2-D (Tables 6.1,
  6.2: LIN, HYB1, and HYB2 through α = 2) or that contain no dimensional constant (QDR, SF2),
  plus ISO with the exact planar isotropic tensor ``(1/8)(δδ + δδ + δδ)`` (the unique isotropic
  fourth-order tensor with unit double trace in 2-D; LIN 2-D gives the same tensor at
  ``a = I/2``). HL1, HL2 (3-D isotropic-average constants), IBOF (a 3-D fit in II, III) and every
  orthotropic closure (fits in the 3-D eigenvalues) are 3-D only: ``dim = 2`` raises
  ``ValueError``.
* **Not normalised / not symmetric.** ISO gives ``a_ijkk = δ_ij/d``, HL1
  ``a_ij + (2/5)(1 − a:a) δ_ij`` and HL2 ``a_ij + (2α/3) δ_ij``; the extra terms vanish in
  ``A4:D`` for trace-free D, so they keep ``tr F = 0`` in the FT-type models, but not in
  ``A4:a`` (NEM). QDR, HYB, SF2, HL1 and HL2 are not fully symmetric (spec §3 lists SF2, HL1,
  HL2; QDR ``a_ij a_kl`` and the hybrids that contain it are not either): use them inside
  contractions, as printed. SF2 does satisfy ``a_ijkk = a_ij``.
* **LAR32 pole.** Its third denominator changes sign inside the physical triangle, near the
  uniaxial corner (``Q3(1, 0) = −0.0011``; ``Q3 = 0`` crosses the edges ``Λ3 = 0`` at
  ``Λ1 = 0.99694`` and ``Λ2 = Λ3`` at ``Λ1 = 0.99827``), so ``Ā33`` has a pole there; the closure
  raises only where ``|Q| < 1e-12``.

References:
    S. G. Advani, C. L. Tucker III, J. Rheol. 31 (1987) 751, doi:10.1122/1.549945 (QDR, LIN, HYB).
    S. G. Advani, C. L. Tucker III, J. Rheol. 34 (1990) 367 (β-form, HYB2).
    E. J. Hinch, L. G. Leal, J. Fluid Mech. 76 (1976) 187 (SF2, HL1, HL2).
    J. S. Cintra, C. L. Tucker III, J. Rheol. 39 (1995) 1095, doi:10.1122/1.550630 (ORS, ORF).
    D. H. Chung, T. H. Kwon, Polym. Compos. 22 (2001) 636, doi:10.1002/pc.10566 (ORW, ORW3).
    D. H. Chung, T. H. Kwon, J. Rheol. 46 (2002) 169, doi:10.1122/1.1423312 (IBOF).
    Dissertation App. C.2 for NAT1/NAT2 (Kuzmin), WTZ (Wetzel), LAR32/FFLAR4/LAR4 (Mullens) and
    VST (Verweyst).
"""

import abc
import dataclasses
import inspect
import itertools
import math
import warnings
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from fenicsvoid.orientation import _closure_tables as _tables
from fenicsvoid.orientation.eigen import GAP_TOL, eigenvalue_gap, inverse_gaps, sorted_eigh

__all__ = ["ALIASES", "AMBIGUOUS", "CLOSURES", "CODE_IDS", "FD_STEP", "SYMMETRY_TOL", "TRACE_TOL",
           "BetaFormClosure", "Closure", "ClosureContraction", "ClosureDerivative",
           "DegenerateSpectrumWarning", "IBOFClosure", "OrthotropicClosure", "closure"]

#: Largest accepted ``max|a − aᵀ|`` (absolute; entries of a are O(1)).
SYMMETRY_TOL = 1e-10
#: Largest accepted ``|tr a − 1|``.
TRACE_TOL = 1e-6
#: Step of the finite-difference fallback at repeated eigenvalues, relative to ``max|E|``.
FD_STEP = 1e-6
#: Smallest accepted ``|Q_k|`` of a rational closure.
_DENOMINATOR_TOL = 1e-12
#: HL2 accepts ``a:a ≤ 1 + _HL2_TOL``.
_HL2_TOL = 1e-12


class DegenerateSpectrumWarning(RuntimeWarning):
    """Some points had repeated eigenvalues; their ``dA4`` came from finite differences."""


class ClosureDerivative(NamedTuple):
    """A closure, its directional derivative and the fallback mask (spec §4).

    Attributes:
        a4: ``A4(a)``, shape ``(..., d, d, d, d)`` (batch shape of a).
        da4: ``dA4[E]``, shape ``(B..., d, d, d, d)`` with ``B`` the broadcast batch shape of a
            and E.
        fallback: True at points (batch shape of a) whose ``da4`` was computed by central finite
            differences because two eigenvalues coincided; always False for closures that need
            no eigen-decomposition.
    """

    a4: np.ndarray
    da4: np.ndarray
    fallback: np.ndarray


class ClosureContraction(NamedTuple):
    """A closure contracted with a symmetric tensor Z, and its directional derivative.

    Attributes:
        az: ``(A4:Z)_ij = a_ijkl Z_kl``, shape ``(n, d, d)``.
        daz: ``(dA4[E]:Z)_ij``, shape ``(k, n, d, d)``, or None when no E was given.
        fallback: True at points whose ``daz`` came from central finite differences (repeated
            eigenvalues, as :attr:`ClosureDerivative.fallback`), shape ``(n,)``.
    """

    az: np.ndarray
    daz: np.ndarray | None
    fallback: np.ndarray


class _Layout:
    """Voigt index tables for one dimension d (pairs ``(i, j)``, ``i ≤ j``)."""

    def __init__(self, d):
        if d == 3:
            pairs = [(0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1)]
        else:
            pairs = [(0, 0), (1, 1), (0, 1)]
        m = len(pairs)
        voigt = np.empty((d, d), dtype=np.intp)
        for p, (i, j) in enumerate(pairs):
            voigt[i, j] = voigt[j, i] = p
        self.d, self.m = d, m
        self.pi = np.array([i for i, _ in pairs], dtype=np.intp)
        self.pj = np.array([j for _, j in pairs], dtype=np.intp)
        self.weight = np.array([1.0 if i == j else 2.0 for i, j in pairs])
        upper = [(p, q) for p in range(m) for q in range(p, m)]
        position = {pq: n for n, pq in enumerate(upper)}
        # A_V[p, q] = Zo[p, q] + Zc[v(i_p k_q), v(j_p l_q)] + Zc[v(i_p l_q), v(j_p k_q)]
        self.zo = np.array([p * m + q for p, q in upper], dtype=np.intp)
        zc1, zc2 = [], []
        for p, q in upper:
            (i, j), (k, l) = pairs[p], pairs[q]  # noqa: E741
            zc1.append(voigt[i, k] * m + voigt[j, l])
            zc2.append(voigt[i, l] * m + voigt[j, k])
        self.zc1 = np.array(zc1, dtype=np.intp)
        self.zc2 = np.array(zc2, dtype=np.intp)
        full = []
        for i, j, k, l in itertools.product(range(d), repeat=4):  # noqa: E741
            p, q = voigt[i, j], voigt[k, l]
            full.append(position[(min(p, q), max(p, q))])
        self.full = np.array(full, dtype=np.intp)
        nu = len(upper)
        self.nu = nu
        # symmetric basis E_p with vec(E_p) = unit vector p
        basis = np.zeros((m, d, d))
        for p, (i, j) in enumerate(pairs):
            basis[p, i, j] = basis[p, j, i] = 1.0
        self.basis = basis
        self.voigt = voigt
        # doubled bilinear maps: Ô(X, Y) + Ô(Y, X) and Ĉ(X, Y) + Ĉ(Y, X), as [b, (a, n)]
        mo2 = np.zeros((m, m, nu))
        mc2 = np.zeros((m, m, nu))
        for n in range(nu):
            for target, flat in ((mo2, self.zo[n]), (mc2, self.zc1[n]), (mc2, self.zc2[n])):
                a_, b_ = divmod(int(flat), m)
                target[a_, b_, n] += 1.0
                target[b_, a_, n] += 1.0
        self.mo2 = mo2.reshape(m, m * nu)
        self.mc2 = mc2.reshape(m, m * nu)
        self.m2 = self.mo2 + self.mc2
        # unique(Zo, Zc) = Zo·RO + Zc·RC as (m·m, nu) selection matrices
        self.ro = np.zeros((m * m, nu))
        self.rc = np.zeros((m * m, nu))
        for n in range(nu):
            self.ro[self.zo[n], n] += 1.0
            self.rc[self.zc1[n], n] += 1.0
            self.rc[self.zc2[n], n] += 1.0
        self.r = self.ro + self.rc
        # the same selection applied to Z + Zᵀ, as one matrix on Z
        self.r2 = self.r + self.r[np.arange(m * m).reshape(m, m).T.reshape(-1)]
        # vec(E_p a + a E_p) = Σ_c vec(a)_c LA[c, (p, b)]
        la = np.zeros((m, m, m))
        for c in range(m):
            g = basis[:, None] @ basis[c] + basis[c] @ basis[:, None]  # (m, 1, d, d)
            la[c] = g[:, 0, self.pi, self.pj]
        self.la = la.reshape(m, m * m)

    def vec(self, x):
        """Voigt vector ``(..., m)`` of symmetric ``(..., d, d)`` (upper triangle)."""
        return x[..., self.pi, self.pj]

    def kernel(self, vo, vc):
        """``K[a, n] = Σ_b MO2[a, b, n] vo_b + MC2[a, b, n] vc_b``, shape ``(..., m, nu)``.

        ``vc is None`` means ``vc = vo`` (fully symmetric closures).
        """
        k = _mm(vo, self.m2) if vc is None else _mm(vo, self.mo2) + _mm(vc, self.mc2)
        return k.reshape(k.shape[:-1] + (self.m, self.nu))

    def lat(self, av):
        """``L_aᵀ`` with ``L_a vec(E) = vec(Ea + aE)``, shape ``(..., m, m)`` ([p, b])."""
        out = _mm(av, self.la)
        return out.reshape(out.shape[:-1] + (self.m, self.m))


def _powers(x, n):
    """``x^0 … x^(n−1)`` stacked on a new last axis (repeated products, not ``pow``)."""
    out = np.empty(x.shape + (n,))
    out[..., 0] = 1.0
    for i in range(1, n):
        out[..., i] = out[..., i - 1] * x
    return out


def _bivariate(coeffs, terms, x, y):
    """``F_k = Σ_j c_kj x^p_j y^q_j`` and its partials ``∂F/∂x``, ``∂F/∂y``.

    Args:
        coeffs: Coefficients, shape ``(K, n_terms)``.
        terms: Exponents ``(p_j, q_j)`` of every column.
        x: First argument, shape ``(...)``.
        y: Second argument, same shape.

    Returns:
        ``(F, F_x, F_y)``, each of shape ``(..., K)``. The derivative of ``x^p y^q`` is
        ``p x^(p−1) y^q`` and ``q x^p y^(q−1)`` (cf. Eqs. 6.95 and 6.111 with its erratum).
    """
    coeffs = np.asarray(coeffs, dtype=float)
    n = max(max(t) for t in terms) + 1
    grid = np.zeros((n, n, coeffs.shape[0]))
    for j, (p, q) in enumerate(terms):
        grid[p, q] += coeffs[:, j]
    grid = grid.reshape(n, -1)
    xp, yp = _powers(x, n), _powers(y, n)
    dxp = np.zeros_like(xp)
    dyp = np.zeros_like(yp)
    dxp[..., 1:] = xp[..., :-1] * np.arange(1, n)
    dyp[..., 1:] = yp[..., :-1] * np.arange(1, n)
    shape = x.shape + (n, coeffs.shape[0])
    tx = _mm(xp, grid).reshape(shape)  # Σ_p c[p, q] x^p
    tdx = _mm(dxp, grid).reshape(shape)
    f = np.matmul(yp[..., None, :], tx)[..., 0, :]
    fx = np.matmul(yp[..., None, :], tdx)[..., 0, :]
    fy = np.matmul(dyp[..., None, :], tx)[..., 0, :]
    return f, fx, fy


def _linear(x, T):
    """``Σ_b x[..., b] T[b, ...]`` for a constant table T, as one matrix product."""
    out = _mm(x, T.reshape(T.shape[0], -1))
    return out.reshape(x.shape[:-1] + T.shape[1:])


#: Points per block: the work on a block stays in cache (speed only; results do not depend on it).
_CHUNK = 2048


def _chunks(n):
    """Slices of at most :data:`_CHUNK` points covering ``range(n)``."""
    return [slice(i, min(i + _CHUNK, n)) for i in range(0, n, _CHUNK)] or [slice(0, 0)]


def _z(U, V):
    """``Uᵀ V`` flattened to ``(..., m·m)``."""
    z = np.matmul(np.swapaxes(U, -1, -2), V)
    return z.reshape(z.shape[:-2] + (z.shape[-1] * z.shape[-2],))


def _mm(x, M):
    """``x (..., p) @ M (p, q)`` as one matrix product over all leading axes."""
    out = np.reshape(x, (-1, x.shape[-1])) @ M
    return out.reshape(x.shape[:-1] + (M.shape[-1],))


_LAYOUTS = {2: _Layout(2), 3: _Layout(3)}


#: Points per block of :meth:`Closure.contract` (component-major arrays of this many points stay
#: in the 4 MiB L2 cache; speed only).
_CONTRACT_CHUNK = 8192


def _soa(x):
    """Point-major ``(n, ...)`` → component-major ``(..., n)`` (contiguous)."""
    return np.ascontiguousarray(np.moveaxis(x, 0, -1))


def _smat(X, Y):
    """Matrix product over the two axes before the last of component-major arrays.

    ``X (..., d, d, n)``, ``Y (..., d, d, n)`` (n may be 1 in one of them) → ``(..., d, d, n)``.
    """
    return np.einsum("...ijn,...jkn->...ikn", X, Y)


def _sT(X):
    """Transpose of component-major matrices ``(..., d, d, n)``."""
    return np.swapaxes(X, -3, -2)


def _sddot(X, Z):
    """``X:Z`` of component-major matrices, ``(..., d, d, n)`` with ``(d, d, n)`` → ``(..., n)``."""
    return np.einsum("...ijn,ijn->...n", X, Z)


class _Parts(NamedTuple):
    """Per-point ingredients of ``A4 = Σ Bo U⊗U + Bc cross(U, U)`` and of its derivative.

    ``U`` (..., r, m) Voigt basis tensors; ``Bo``, ``Bc`` (..., r, r) symmetric coefficients
    (``Bc is None`` means ``Bc = Bo``); ``dBo``, ``dBc`` (..., J, r, r) their partial
    derivatives with respect to the J scalar invariants ``q_j`` (``None``: constant);
    ``grads`` (..., J, m) the weighted Voigt gradients with ``dq_j[E] = grads_j · vec(E)``;
    ``cache`` is closure-specific.
    """

    U: np.ndarray
    Bo: np.ndarray
    Bc: np.ndarray | None
    dBo: np.ndarray | None
    dBc: np.ndarray | None
    grads: np.ndarray | None
    cache: dict


@dataclasses.dataclass(frozen=True)
class Closure(abc.ABC):
    """A closure approximation ``a ↦ A4(a)`` with its exact directional derivative.

    Create closures with :func:`closure` (or a factory of :data:`CLOSURES`), not directly.

    Attributes:
        name: Canonical closure name (see :data:`CLOSURES`).
        dim: 3 for 3-D orientation (``a`` is ``(..., 3, 3)``) or 2 for planar (``(..., 2, 2)``).
    """

    name: str
    dim: int

    #: Full 24-permutation symmetry of ``a_ijkl``.
    symmetric = True
    #: ``a_ijkk = a_ij`` for unit-trace a.
    normalised = True
    #: Built on the eigen-decomposition of a (may use the FD fallback, spec §4).
    eigen_based = False
    #: The basis of :class:`_Parts` is ``U = (δ, a, a²)`` (β-form and IBOF closures).
    _a_basis = False

    # -- public interface -------------------------------------------------------------------

    def __call__(self, a):
        """Evaluate the closure.

        Args:
            a: Orientation tensors, symmetric with unit trace, shape ``(..., d, d)``
                (dimensionless).

        Returns:
            ``A4(a)``, shape ``(..., d, d, d, d)``.

        Raises:
            ValueError: If ``a`` has the wrong shape, is not finite, symmetric or of unit trace,
                or lies where the closure's formula is singular (HL2, rational closures).
        """
        a = self._check_a(a)
        d = self.dim
        flat = a.reshape((-1, d, d))
        out = np.empty((flat.shape[0], d**4))
        for s in _chunks(flat.shape[0]):
            self._expand(self._values(self._parts(flat[s])), out=out[s])
        return out.reshape(a.shape[:-2] + (d,) * 4)

    def derivative(self, a, E):
        """Directional derivative ``dA4[E]`` (spec §3).

        Args:
            a: Orientation tensors, shape ``(..., d, d)``.
            E: Symmetric directions (trace-free in use, any symmetric E allowed), shape
                broadcastable against ``a``, e.g. ``(k, ..., d, d)`` for k directions.

        Returns:
            ``dA4[E]``, shape ``(B..., d, d, d, d)`` with ``B`` the broadcast batch shape.

        Raises:
            ValueError: As :meth:`__call__`, or if E has the wrong shape or is not symmetric.

        Warns:
            DegenerateSpectrumWarning: If the finite-difference fallback was used at some points
                (see :meth:`derivative_info` for the mask).
        """
        info = self.derivative_info(a, E)
        self._warn_fallback(info.fallback)
        return info.da4

    def with_derivative(self, a, E):
        """``(A4(a), dA4[E])``, sharing the work on ``a`` (spec §3).

        Args:
            a: Orientation tensors, shape ``(..., d, d)``.
            E: Symmetric directions, shape broadcastable against ``a``; ``(k, ..., d, d)``
                gives k directions per point.

        Returns:
            ``(a4, da4)`` of shapes ``(..., d, d, d, d)`` and ``(B..., d, d, d, d)``.

        Raises:
            ValueError: As :meth:`derivative`.

        Warns:
            DegenerateSpectrumWarning: If the finite-difference fallback was used.
        """
        info = self.derivative_info(a, E)
        self._warn_fallback(info.fallback)
        return info.a4, info.da4

    def derivative_info(self, a, E):
        """``A4``, ``dA4[E]`` and the mask of points that used the FD fallback (spec §4).

        Same as :meth:`with_derivative` but returns the per-point ``fallback`` mask instead of
        warning. If E's batch enlarges the axes of a (e.g. a ``(1, d, d)``, E ``(N, d, d)``), a
        is broadcast to that batch first. Directions shared by all points are fastest passed
        once, as ``E[:, None]`` of shape ``(k, 1, d, d)``.

        Args:
            a: Orientation tensors, shape ``(..., d, d)``.
            E: Symmetric directions, shape broadcastable against ``a``.

        Returns:
            :class:`ClosureDerivative`.

        Raises:
            ValueError: As :meth:`derivative`.
        """
        a = self._check_a(a)
        E = self._check_E(E, a)
        d, lay = self.dim, self._layout
        # points = batch of a; directions = the leading axes E adds (broadcasting)
        a_batch = a.shape[:-2]
        out_batch = np.broadcast_shapes(a_batch, E.shape[:-2])
        if out_batch[len(out_batch) - len(a_batch) :] != a_batch:
            a = np.broadcast_to(a, out_batch + (d, d))
            a_batch = out_batch
        lead = out_batch[: len(out_batch) - len(a_batch)]
        n, k = math.prod(a_batch), math.prod(lead)
        a_flat = a.reshape((n, d, d))
        e_flat = np.broadcast_to(E, out_batch + (d, d)).reshape((k, n, d, d))
        a4 = np.empty((n, d**4))
        da4 = np.empty((k, n, d**4))
        fallback = np.zeros(n, dtype=bool)
        # the same directions at every point (e.g. E of shape (k, 1, d, d)): one product per block
        shared = n == 1 or (
            n > 1 and (e_flat.strides[1] == 0 or bool(np.all(e_flat == e_flat[:, :1])))
        )
        ev_shared = lay.vec(e_flat[:, 0]) if shared else None
        for s in _chunks(n):
            parts = self._parts(a_flat[s])
            self._expand(self._values(parts), out=a4[s])
            jac = self._jacobian(parts)  # (c, m, nu): ∂A_V/∂vec(E)
            if shared:
                dv = np.tensordot(ev_shared, jac, axes=([1], [1]))
            else:
                dv = np.matmul(lay.vec(e_flat[:, s])[..., None, :], jac)[..., 0, :]
            for i in range(k):  # contiguous targets: unbuffered take
                self._expand(dv[i], out=da4[i, s])
            flag = self._degenerate(parts)
            if np.any(flag):
                fallback[s] = flag
                block = da4[:, s]
                block[:, flag] = self._finite_difference(a_flat[s][flag], e_flat[:, s][:, flag])
        shape = (d,) * 4
        return ClosureDerivative(
            a4.reshape(a_batch + shape), da4.reshape(out_batch + shape), fallback.reshape(a_batch)
        )

    def contract(self, a, Z, E=None, *, eig=None):
        """``A4:Z`` and ``dA4[E]:Z`` without forming the fourth-order tensors (spec 06 §2, §3).

        The orientation models use the closure only in contractions with a symmetric second-order
        tensor (``A4:D`` in Eq. 6.10, ``A4:C`` in 6.38, ``A4:a`` in 6.59), so the Newton Jacobian
        needs ``dA4[E_s]:D``, not ``dA4``. With ``A4 = Σ_rs Bo_rs U_r⊗U_s + Bc_rs(U_r,ik U_s,jl
        + U_r,il U_s,jk)`` (module docstring) and symmetric Z:
        ``A4:Z = Σ_r U_r (V_r:Z) + 2 Σ_rs Bc_rs U_r Z U_s`` with ``V_r = Σ_s Bo_rs U_s``, and
        ``d(A4:Z) = Σ_j dq_j Q_j + Σ_r [dU_r (V_r:Z) + (dU_r:Z) V_r] + 2(M + Mᵀ)``,
        ``M = Σ_r dU_r Z Vc_r``, ``Vc_r = Σ_s Bc_rs U_s``, ``Q_j`` the contraction with
        ``(Bo, Bc) → (∂Bo/∂q_j, ∂Bc/∂q_j)``. Equal to ``_ddot(derivative(a, E), Z)`` to
        rounding; where :meth:`derivative_info` falls back to finite differences so does this
        (central differences of ``A4:Z`` with the same step), with the same mask.

        Args:
            a: Orientation tensors, shape ``(n, d, d)`` (or ``(d, d)``).
            Z: Symmetric tensors, shape ``(n, d, d)`` or ``(d, d)`` (shared).
            E: None, or symmetric directions ``(k, d, d)`` (shared by all points) or
                ``(k, n, d, d)``.
            eig: optional ``(lam (n, d), phi (n, d, d))`` of :func:`sorted_eigh` at a, for the
                eigen-based closures (a caller that needs the spectrum itself, e.g. the RSC
                model, computes it once); ignored by the others.

        Returns:
            :class:`ClosureContraction` (``az`` (n, d, d), ``daz`` (k, n, d, d) or None).

        Raises:
            ValueError: As :meth:`derivative`.
        """
        d = self.dim
        a = self._check_a(a)
        if a.ndim == 2:
            a = a[None]
        if a.ndim != 3:
            raise ValueError(f"a must have shape (n, {d}, {d}) for contract; got {a.shape}")
        n = a.shape[0]
        Z = np.asarray(Z, dtype=float)
        if Z.shape not in ((d, d), (n, d, d)):
            raise ValueError(f"Z must have shape ({d}, {d}) or ({n}, {d}, {d}); got {Z.shape}")
        Zs = Z[..., None] if Z.ndim == 2 else _soa(Z)
        Es = None
        if E is not None:
            E = np.asarray(E, dtype=float)
            self._check_E(E[:, None] if E.ndim == 3 else E, a)
            if E.ndim == 3:
                Es = E[..., None]
            elif E.ndim == 4 and E.shape[1:] == (n, d, d):
                Es = np.ascontiguousarray(np.moveaxis(E, 1, -1))
            else:
                raise ValueError(f"E must have shape (k, {d}, {d}) or (k, {n}, {d}, {d}); got "
                                 f"{E.shape}")
        az = np.empty((d, d, n))
        daz = None if Es is None else np.empty((Es.shape[0], d, d, n))
        fallback = np.zeros(n, dtype=bool)
        for s0 in range(0, max(n, 1), _CONTRACT_CHUNK):
            s = slice(s0, min(s0 + _CONTRACT_CHUNK, n))
            z = Zs if Zs.shape[-1] == 1 else Zs[..., s]
            e = None if Es is None else (Es if Es.shape[-1] == 1 else Es[..., s])
            out = self._contract_soa(a[s], z, e,
                                     None if eig is None else (eig[0][s], eig[1][s]))
            az[..., s] = out.az
            if daz is not None:
                daz[..., s] = out.daz
            fallback[s] = out.fallback
        return ClosureContraction(
            np.moveaxis(az, -1, 0), None if daz is None else np.moveaxis(daz, -1, 1), fallback
        )

    def _contract_soa(self, a, Z, E, eig=None):
        """:meth:`contract` on one block, component-major.

        Args:
            a: checked tensors ``(n, d, d)`` (point-major).
            Z: ``(d, d, n)`` or ``(d, d, 1)``.
            E: None, ``(k, d, d, n)`` or ``(k, d, d, 1)``.
            eig: None, or the block's ``(lam, phi)`` (eigen-based closures only).

        Returns:
            :class:`ClosureContraction` with ``az (d, d, n)``, ``daz (k, d, d, n)`` (or None).
        """
        parts = self._parts(a, eig=eig) if eig is not None and self.eigen_based else self._parts(a)
        shared = None
        if E is None or E.shape[-1] == 1:
            shared = self._contract_shared(parts, Z, None if E is None else E[..., 0])
        az, daz = self._contract_parts(parts, Z, E) if shared is None else shared
        flag = np.zeros(a.shape[0], dtype=bool)
        if E is not None:
            flag = np.asarray(self._degenerate(parts), dtype=bool).reshape(-1)
            if np.any(flag):
                z = Z if Z.shape[-1] == 1 else Z[..., flag]
                e = E if E.shape[-1] == 1 else E[..., flag]
                daz[..., flag] = self._contract_fd(a[flag], z, e)
        return ClosureContraction(az, daz, flag)

    def _contract_shared(self, parts, Z, E):
        """``(A4:Z, d(A4:Z)[E])`` for directions shared by all points, or None (general path).

        Z ``(d, d, n|1)``, E None or constant ``(k, d, d)``; component-major results.
        """
        return _contract_a_basis(parts, Z, E) if self._a_basis else None

    def _contract_fd(self, a, Z, E):
        """Central differences of ``A4:Z`` along E with the step of :meth:`_finite_difference`.

        Shapes as :meth:`_contract_soa` (component-major); returns ``(k, d, d, m)``.
        """
        h = getattr(self, "fd_step", FD_STEP)
        e = np.broadcast_to(E, E.shape[:-1] + (a.shape[0],))
        scale = np.max(np.abs(e), axis=(1, 2))  # (k, m)
        live = scale > 0.0
        step = np.where(live, h / np.where(live, scale, 1.0), 0.0)
        out = np.empty(e.shape)
        for i in range(e.shape[0]):
            de = np.moveaxis(e[i] * step[i], -1, 0)  # (m, d, d)
            plus, _ = self._contract_parts(self._parts(a + de), Z, None)
            minus, _ = self._contract_parts(self._parts(a - de), Z, None)
            inv = np.where(live[i], 0.5 / np.where(live[i], step[i], 1.0), 0.0)
            out[i] = (plus - minus) * inv
        return out

    def _contract_parts(self, parts, Z, E):
        """``(A4:Z, dA4[E]:Z)`` component-major from :class:`_Parts` (see :meth:`contract`)."""
        lay = self._layout
        U = _soa(parts.U[..., lay.voigt])  # (r, d, d, n)
        Bo = _soa(parts.Bo)  # (r, r, n)
        Bc = Bo if parts.Bc is None else _soa(parts.Bc)
        Zn = np.broadcast_to(Z, U.shape[1:])
        UZ = _sddot(U, Zn)  # U_s:Z (r, n)
        ZU = np.einsum("ijn,rjkn->rikn", Zn, U)  # Z U_s
        P = np.einsum("rijn,sjkn->rsikn", U, ZU)  # U_r Z U_s (r, r, d, d, n)
        cZ = np.einsum("rsn,sn->rn", Bo, UZ)  # V_r:Z
        az = np.einsum("rijn,rn->ijn", U, cZ) + 2.0 * np.einsum("rsn,rsijn->ijn", Bc, P)
        if E is None:
            return az, None
        Vo = np.einsum("rsn,sijn->rijn", Bo, U)
        ZVc = np.einsum("rsn,sijn->rijn", Bc, ZU)  # Z Vc_r
        daz = self._contract_basis(parts, U, Vo, cZ, ZVc, Zn, E)
        if parts.dBo is not None:
            dBo = _soa(parts.dBo)  # (J, r, r, n)
            dBc = dBo if parts.dBc is None else _soa(parts.dBc)
            Q = np.einsum("jrsn,rikn,sn->jikn", dBo, U, UZ) + 2.0 * np.einsum(
                "jrsn,rsikn->jikn", dBc, P
            )
            grads = _soa(parts.grads)  # (J, m, n): dq_j = grads_j · vec(E)
            vec_e = E[:, lay.pi, lay.pj]  # (k, m, n|1)
            dq = np.einsum("jmn,kmn->kjn", grads, vec_e)
            daz = daz + np.einsum("kjn,jiln->kiln", dq, Q)
        return az, daz

    def _contract_basis(self, parts, U, Vo, cZ, ZVc, Z, E):
        """``Σ_r [dU_r (V_r:Z) + (dU_r:Z) V_r] + 2(M + Mᵀ)``, ``M = Σ_r dU_r Z Vc_r``.

        Component-major: U, Vo, ZVc ``(r, d, d, n)``, cZ ``(r, n)``, Z ``(d, d, n)``, E
        ``(k, d, d, n|1)``; returns ``(k, d, d, n)``. This default is for the basis
        ``U = (δ, a, a²)`` with ``dU = (0, E, Ea + aE)`` (β-form and IBOF closures).
        """
        a = U[1]
        aE = np.einsum("ijn,kjln->kiln", a, E)
        dU2 = aE + _sT(aE)  # d(a²) = Ea + aE
        t2 = (E * cZ[1] + dU2 * cZ[2] + _sddot(E, Z)[:, None, None] * Vo[1]
              + _sddot(dU2, Z)[:, None, None] * Vo[2])
        m = np.einsum("kijn,jln->kiln", E, ZVc[1] + _smat(a, ZVc[2])) + _smat(aE, ZVc[2])
        return t2 + 2.0 * (m + _sT(m))

    # -- per-closure ingredients ------------------------------------------------------------

    @abc.abstractmethod
    def _parts(self, a):
        """Return :class:`_Parts` for checked ``a``."""

    @abc.abstractmethod
    def _basis_jacobian(self, parts, vo, vc):
        """``Σ_r (∂vec U_r/∂vec E)ᵀ K_r`` with ``K_r`` from ``vo, vc``, as ``(base, left, right)``.

        ``vo = Bo U`` and ``vc = Bc U`` (``vc is None`` when ``Bc = Bo``), shape ``(..., r, m)``.
        The basis part is ``base + left @ right`` (``left``/``right`` may be None), shapes
        ``(..., m, nu)``, ``(..., m, x)``, ``(..., x, nu)``.
        """

    def _degenerate(self, parts):
        """Mask of points whose analytic derivative is not defined (batch shape of a)."""
        return np.zeros(parts.U.shape[:-2], dtype=bool)

    # -- assembly ---------------------------------------------------------------------------

    @property
    def _layout(self):
        return _LAYOUTS[self.dim]

    def _values(self, parts):
        """Independent components ``(..., nu)`` of ``A4`` from :class:`_Parts`."""
        zo = _z(parts.U, np.matmul(parts.Bo, parts.U))
        if parts.Bc is None:
            return _mm(zo, self._layout.r)
        zc = _z(parts.U, np.matmul(parts.Bc, parts.U))
        return _mm(zo, self._layout.ro) + _mm(zc, self._layout.rc)

    def _assemble(self, parts):
        """``A4`` from :class:`_Parts`, shape ``(..., d, d, d, d)``."""
        return self._expand(self._values(parts))

    def _jacobian(self, parts):
        """Per-point Jacobian ``∂A_V/∂vec(E)``, shape ``(..., m, nu)`` (product rule).

        ``dA = Σ_j dq_j T_j + Σ_r [Ô(dU_r, Vo_r) + Ô(Vo_r, dU_r) + Ĉ(dU_r, Vc_r) + Ĉ(Vc_r, dU_r)]``
        with ``T_j = Σ_rs ∂Bo_rs/∂q_j Ô(U_r, U_s) + ∂Bc_rs/∂q_j Ĉ(U_r, U_s)``; every term is
        linear in ``vec(E)``, so the Jacobian is built once per point and applied to any number
        of directions.
        """
        vo = np.matmul(parts.Bo, parts.U)
        vc = None if parts.Bc is None else np.matmul(parts.Bc, parts.U)
        base, left, right = self._basis_jacobian(parts, vo, vc)
        lefts = [] if left is None else [left]
        rights = [] if right is None else [right]
        if parts.dBo is not None:
            u = parts.U[..., None, :, :]
            t = self._values(parts._replace(U=u, Bo=parts.dBo, Bc=parts.dBc))  # (..., J, nu)
            lefts.append(np.swapaxes(parts.grads, -1, -2))  # (..., m, J): dq_j = g_j · vec(E)
            rights.append(t)
        if not lefts:
            return base
        left = lefts[0] if len(lefts) == 1 else np.concatenate(lefts, axis=-1)
        right = rights[0] if len(rights) == 1 else np.concatenate(rights, axis=-2)
        product = np.matmul(left, right)
        return product if base is None else base + product

    def _expand(self, unique, out=None):
        """Full tensor from its independent components ``(..., nu)``.

        Returns ``(..., d, d, d, d)``, or writes ``(..., d⁴)`` into ``out``.
        """
        if out is not None:
            return np.take(unique, self._layout.full, axis=-1, out=out, mode="clip")
        full = np.take(unique, self._layout.full, axis=-1)
        return full.reshape(unique.shape[:-1] + (self.dim,) * 4)

    def _finite_difference(self, a, E):
        """Central differences ``(A4(a + hE) − A4(a − hE))/(2h)``, ``h = fd_step/max|E|``.

        Args:
            a: Points, shape ``(M, d, d)``.
            E: Directions, shape ``(k, M, d, d)``.

        Returns:
            ``(k, M, d⁴)``.
        """
        d = self.dim
        h = getattr(self, "fd_step", FD_STEP)
        scale = np.max(np.abs(E), axis=(-2, -1))
        live = scale > 0.0
        step = np.where(live, h / np.where(live, scale, 1.0), 0.0)[..., None, None]
        plus = self._values(self._parts((a + step * E).reshape((-1, d, d))))
        minus = self._values(self._parts((a - step * E).reshape((-1, d, d))))
        inv = np.where(live, 0.5 / np.where(live, step[..., 0, 0], 1.0), 0.0).reshape(-1, 1)
        diff = self._expand((plus - minus) * inv, out=np.empty((plus.shape[0], d**4)))
        return diff.reshape(E.shape[:-2] + (d**4,))

    def _warn_fallback(self, fallback):
        count = int(np.count_nonzero(fallback))
        if count:
            warnings.warn(
                f"closure {self.name}: {count} of {fallback.size} points have repeated "
                f"eigenvalues (gap < {getattr(self, 'gap_tol', GAP_TOL):g}); their dA4 was "
                "computed by central finite differences. Use derivative_info() for the mask.",
                DegenerateSpectrumWarning,
                stacklevel=3,
            )

    # -- input checks -----------------------------------------------------------------------

    def _check_a(self, a):
        d = self.dim
        a = np.asarray(a, dtype=float)
        if a.ndim < 2 or a.shape[-2:] != (d, d):
            raise ValueError(
                f"a must have shape (..., {d}, {d}) for the {d}-D closure {self.name}; "
                f"got shape {a.shape}"
            )
        if a.size == 0:
            return a
        if not np.all(np.isfinite(a)):
            raise ValueError(f"a must be finite; it contains NaN or inf (closure {self.name})")
        iu, ju = np.triu_indices(d, 1)
        asym = float(np.max(np.abs(a[..., iu, ju] - a[..., ju, iu])))
        if asym > SYMMETRY_TOL:
            raise ValueError(
                f"a must be symmetric (max|a - aᵀ| ≤ {SYMMETRY_TOL:g}); found {asym:.3g}"
            )
        trace = float(np.max(np.abs(np.trace(a, axis1=-2, axis2=-1) - 1.0)))
        if trace > TRACE_TOL:
            raise ValueError(
                f"a must have unit trace (|tr a - 1| ≤ {TRACE_TOL:g}); found |tr a - 1| = "
                f"{trace:.3g}"
            )
        return a

    def _check_E(self, E, a):
        d = self.dim
        E = np.asarray(E, dtype=float)
        if E.ndim < 2 or E.shape[-2:] != (d, d):
            raise ValueError(f"E must have shape (..., {d}, {d}); got shape {E.shape}")
        try:
            np.broadcast_shapes(E.shape[:-2], a.shape[:-2])
        except ValueError:
            raise ValueError(
                f"E of shape {E.shape} does not broadcast against a of shape {a.shape}"
            ) from None
        if E.size == 0:
            return E
        # check each stored value once (broadcast views repeat them along stride-0 axes)
        stored = E[tuple(slice(0, 1) if st == 0 else slice(None) for st in E.strides)]
        if not np.all(np.isfinite(stored)):
            raise ValueError("E must be finite; it contains NaN or inf")
        iu, ju = np.triu_indices(d, 1)
        asym = float(np.max(np.abs(stored[..., iu, ju] - stored[..., ju, iu])))
        scale = max(1.0, float(np.max(np.abs(stored))))
        if asym > SYMMETRY_TOL * scale:
            raise ValueError(
                f"E must be symmetric (max|E - Eᵀ| ≤ {SYMMETRY_TOL:g}·max(1, max|E|)); "
                f"found {asym:.3g}"
            )
        return E


def _rank_one_terms(E):
    """Non-zero entries ``(p, q, E_pq)`` of each constant direction ``E (k, d, d)``."""
    return [[(int(p), int(q), float(e[p, q])) for p, q in zip(*np.nonzero(e), strict=True)]
            for e in E]


def _contract_a_basis(parts, Z, E):
    """:meth:`Closure.contract` for ``U = (δ, a, a²)`` and directions shared by all points.

    Component-major: Z ``(d, d, n|1)``, E None or constant ``(k, d, d)``; returns
    ``(A4:Z (d, d, n), d(A4:Z)[E] (k, d, d, n) or None)``. The formula of :meth:`Closure.contract`
    with ``dU = (0, E, Ea + aE)`` is regrouped as
    ``d(A4:Z)[E] = (V_1:Z) E + X + Xᵀ + (Z:E) Vo_1 + ((aZ + Za):E) Vo_2 + Σ_j (G_j:E) Q_j`` with
    ``X = (V_2:Z) E a + 2 E Y_1 + 2 a E Y_2``, ``Y_1 = Z Vc_1 + a Z Vc_2``, ``Y_2 = Z Vc_2``;
    the products with the constant E are applied entry by entry (``E = Σ E_pq e_p e_qᵀ``), so
    each direction costs a few element-wise operations and no matrix product.
    """
    lay = _LAYOUTS[3 if parts.U.shape[-1] == 6 else 2]
    d = lay.d
    A = _soa(parts.cache["a"])  # (d, d, n)
    n = A.shape[-1]
    A2 = _soa(parts.U[:, 2][:, lay.voigt])  # a² (as computed by the closure)
    Zn = np.broadcast_to(Z, (d, d, n))
    Bo = _soa(parts.Bo)
    Bc = Bo if parts.Bc is None else _soa(parts.Bc)
    ZA = _smat(Zn, A)
    ZA2 = _smat(ZA, A)
    AZA = _smat(A, ZA)
    AZA2 = _smat(AZA, A)
    A2ZA2 = _smat(A, AZA2)
    sym = (Zn, ZA + _sT(ZA), ZA2 + _sT(ZA2), AZA, AZA2 + _sT(AZA2), A2ZA2)  # Σ over (r, s), (s, r)
    pairs = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))
    trZ = np.trace(Zn, axis1=0, axis2=1)
    UZ = np.stack([trZ, _sddot(A, Zn), _sddot(A2, Zn)])  # U_s:Z (3, n)
    eye = np.eye(d)[..., None]

    def contraction(bo, bc):
        """``Σ_r U_r (Σ_s bo_rs U_s:Z) + 2 Σ_rs bc_rs U_r Z U_s`` for (3, 3, n) coefficients."""
        c = np.einsum("rsn,sn->rn", bo, UZ)
        out = c[0] * eye + c[1] * A + c[2] * A2
        for (r, t), m in zip(pairs, sym, strict=True):
            out = out + (2.0 * bc[r, t]) * m
        return out, c

    az, cZ = contraction(Bo, Bc)
    if E is None:
        return az, None
    Vo1 = Bo[1, 0] * eye + Bo[1, 1] * A + Bo[1, 2] * A2
    Vo2 = Bo[2, 0] * eye + Bo[2, 1] * A + Bo[2, 2] * A2
    ZVc1 = Bc[1, 0] * Zn + Bc[1, 1] * ZA + Bc[1, 2] * ZA2
    Y2 = Bc[2, 0] * Zn + Bc[2, 1] * ZA + Bc[2, 2] * ZA2  # Z Vc_2
    Y1 = ZVc1 + _smat(A, Y2)
    S2 = ZA + _sT(ZA)  # aZ + Za
    Q = []
    if parts.dBo is not None:
        dBo = _soa(parts.dBo)
        dBc = dBo if parts.dBc is None else _soa(parts.dBc)
        Q = [contraction(dBo[j], dBc[j])[0] for j in range(dBo.shape[0])]
        dq = np.einsum("jmn,km->kjn", _soa(parts.grads), E[:, lay.pi, lay.pj])
    out = np.empty((E.shape[0], d, d, n))
    for k, terms in enumerate(_rank_one_terms(E)):
        X = np.zeros((d, d, n))
        ez = np.zeros(n)
        es = np.zeros(n)
        for p, q, c in terms:
            X[p] += (c * cZ[2]) * A[q] + (2.0 * c) * Y1[q]
            X += (2.0 * c) * A[:, p, None] * Y2[None, q]
            ez += c * Zn[p, q]
            es += c * S2[p, q]
        o = X + _sT(X) + ez * Vo1 + es * Vo2 + cZ[1] * E[k][..., None]
        for j, Qj in enumerate(Q):
            o += dq[k, j] * Qj
        out[k] = o
    return az, out


# =============================================================================================
# Hinch–Leal β-form (Eq. 6.78): ISO, LIN, QDR, HYB1, HYB2, SF2, HL1, HL2
# =============================================================================================

# β (8,) → Bo, Bc over the basis (δ, a, a²):
#   Bo = [[β1, β3, β7], [β3, β5, 0], [β7, 0, β8]],  Bc = [[β2, β4, 0], [β4, β6, 0], [0, 0, 0]].
_BETA_TO_BO = np.zeros((8, 3, 3))
_BETA_TO_BC = np.zeros((8, 3, 3))
for _b, _r, _s in ((0, 0, 0), (2, 0, 1), (2, 1, 0), (4, 1, 1), (6, 0, 2), (6, 2, 0), (7, 2, 2)):
    _BETA_TO_BO[_b, _r, _s] = 1.0
for _b, _r, _s in ((1, 0, 0), (3, 0, 1), (3, 1, 0), (5, 1, 1)):
    _BETA_TO_BC[_b, _r, _s] = 1.0


def _beta_lin(h1, h2):
    """β of LIN (Eq. 6.71): ``β1 = β2 = −h1``, ``β3 = β4 = h2``."""
    return np.array([-h1, -h1, h2, h2, 0.0, 0.0, 0.0, 0.0])


_BETA_QDR = np.array([0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
_BETA_HL1 = np.array([0.0, 0.0, 2 / 5, 0.0, -1 / 5, 3 / 5, -2 / 5, 0.0])
#: Table 6.1 (h1, h2) and Table 6.2 (a_f, b_f) by dimension.
_LIN_CONSTANTS = {3: (1 / 35, 1 / 7), 2: (1 / 24, 1 / 6)}
_HYB_CONSTANTS = {3: (3 / 2, 1 / 2), 2: (2.0, 1.0)}


def _basis_a(lay, a):
    """Voigt vectors of ``(δ, a, a²)``, shape ``(..., 3, m)``, and ``a²``."""
    a2 = np.matmul(a, a)
    eye = np.broadcast_to(lay.vec(np.eye(lay.d)), a.shape[:-2] + (lay.m,))
    return np.stack([eye, lay.vec(a), lay.vec(a2)], axis=-2), a2


def _jacobian_a_basis(lay, a, vo, vc):
    """Basis part of the Jacobian for ``U = (δ, a, a²)``: ``d(δ, a, a²)[E] = (0, E, Ea + aE)``.

    Returns ``(K_1, L_aᵀ, K_2)``: the part is ``K_1 + L_aᵀ K_2`` with ``L_a vec(E) = vec(Ea + aE)``.
    """
    k1 = lay.kernel(vo[..., 1, :], None if vc is None else vc[..., 1, :])
    k2 = lay.kernel(vo[..., 2, :], None if vc is None else vc[..., 2, :])
    return k1, lay.lat(lay.vec(a)), k2


def _adjugate(a):
    """Adjugate (transposed cofactor matrix) of symmetric ``(..., d, d)``, d = 2 or 3."""
    if a.shape[-1] == 2:
        out = np.empty_like(a)
        out[..., 0, 0] = a[..., 1, 1]
        out[..., 1, 1] = a[..., 0, 0]
        out[..., 0, 1] = out[..., 1, 0] = -0.5 * (a[..., 0, 1] + a[..., 1, 0])
        return out
    a00, a11, a22 = a[..., 0, 0], a[..., 1, 1], a[..., 2, 2]
    a01 = 0.5 * (a[..., 0, 1] + a[..., 1, 0])
    a02 = 0.5 * (a[..., 0, 2] + a[..., 2, 0])
    a12 = 0.5 * (a[..., 1, 2] + a[..., 2, 1])
    out = np.empty_like(a)
    out[..., 0, 0] = a11 * a22 - a12 * a12
    out[..., 1, 1] = a00 * a22 - a02 * a02
    out[..., 2, 2] = a00 * a11 - a01 * a01
    out[..., 0, 1] = out[..., 1, 0] = a02 * a12 - a01 * a22
    out[..., 0, 2] = out[..., 2, 0] = a01 * a12 - a02 * a11
    out[..., 1, 2] = out[..., 2, 1] = a01 * a02 - a00 * a12
    return out


def _det(a, adj):
    """``det a`` from the adjugate (first-row expansion)."""
    return np.einsum("...j,...j->...", a[..., 0, :], adj[..., :, 0])


@dataclasses.dataclass(frozen=True)
class BetaFormClosure(Closure):
    """Closures of the Hinch–Leal β-form, Eq. 6.78 (ISO, LIN, QDR, HYB1, HYB2, SF2, HL1, HL2).

    ``a_ijkl = β1 δ_ijδ_kl + β2(δ_ikδ_jl + δ_ilδ_jk) + β3(δ_ij a_kl + a_ij δ_kl)
    + β4(a_ikδ_jl + a_jlδ_ik + a_ilδ_jk + a_jkδ_il) + β5 a_ij a_kl + β6(a_ik a_jl + a_il a_jk)
    + β7(δ_ij (a²)_kl + (a²)_ij δ_kl) + β8 (a²)_ij (a²)_kl``, derivative Eq. 6.79.

    Attributes:
        name: One of ISO, LIN, QDR, HYB1, HYB2, SF2, HL1, HL2.
        dim: 3 or 2 (HL1 and HL2: 3 only).
        h1: LIN constant (Table 6.1); also in the LIN part of HYB1/HYB2 (None otherwise).
        h2: LIN constant (Table 6.1), as h1.
        a_f: HYB1 weight ``f = a_f a:a − b_f`` (Table 6.2; None for the others).
        b_f: HYB1 constant, as a_f.
    """

    _a_basis = True

    h1: float | None = None
    h2: float | None = None
    a_f: float | None = None
    b_f: float | None = None

    @property
    def symmetric(self):
        """Full symmetry holds for ISO and LIN only."""
        return self.name in ("ISO", "LIN")

    @property
    def normalised(self):
        """``a_ijkk = a_ij`` fails for ISO, HL1 and HL2."""
        return self.name not in ("ISO", "HL1", "HL2")

    def _betas(self, a, a2):
        """β (..., 8) and, per invariant j, ``(∂β/∂q_j (..., 8), G_j (..., d, d))``."""
        batch = a.shape[:-2]
        name, d = self.name, self.dim
        if name == "ISO":
            c = 1.0 / (d * (d + 2))
            return np.broadcast_to(np.array([c, c, 0, 0, 0, 0, 0, 0.0]), batch + (8,)), []
        if name == "LIN":
            return np.broadcast_to(_beta_lin(self.h1, self.h2), batch + (8,)), []
        if name == "QDR":
            return np.broadcast_to(_BETA_QDR, batch + (8,)), []
        if name == "HL1":
            return np.broadcast_to(_BETA_HL1, batch + (8,)), []
        q = np.einsum("...ij,...ij->...", a, a)  # ⟨a²⟩ = a:a, d⟨a²⟩ = 2a:E
        if name in ("HYB1", "HYB2"):
            lin, qdr = _beta_lin(self.h1, self.h2), _BETA_QDR
            if name == "HYB1":  # Eq. 6.75
                f = self.a_f * q - self.b_f
                df, grad = self.a_f, 2.0 * a
            else:  # Eq. 6.76/6.77
                adj = _adjugate(a)
                c = float(d**d)
                f = 1.0 - c * _det(a, adj)
                df, grad = -c, adj
            beta = f[..., None] * qdr + (1.0 - f[..., None]) * lin
            dbeta = np.broadcast_to(df * (qdr - lin), batch + (8,))
            return beta, [(dbeta, grad)]
        # SF2 and HL2: β8 = −2/⟨a²⟩ (⟨a²⟩ ≥ 1/d > 0 for unit trace).
        beta = np.zeros(batch + (8,))
        dbeta = np.zeros(batch + (8,))
        beta[..., 4] = beta[..., 5] = 1.0
        beta[..., 7] = -2.0 / q
        dbeta[..., 7] = 2.0 / q**2
        if name == "HL2":  # Eq. 6.80/6.81
            if np.any(q > 1.0 + _HL2_TOL):
                raise ValueError(
                    f"closure HL2 needs a:a ≤ 1 (eigenvalues of a in [0, 1]); found a:a = "
                    f"{float(np.max(q)):.6g} in a"
                )
            t = 1.0 - q
            live = t > 1e-150
            ts = np.where(live, t, 1.0)
            with np.errstate(under="ignore"):
                alpha = np.where(live, np.exp(2.0 * (1.0 - 3.0 * q) / ts), 0.0)
                dalpha = np.where(live, -4.0 * alpha / ts**2, 0.0)
            c = np.array([26 / 315, 26 / 315, 16 / 63, -4 / 21])
            beta[..., :4] = alpha[..., None] * c
            dbeta[..., :4] = dalpha[..., None] * c
        return beta, [(dbeta, 2.0 * a)]

    def _parts(self, a):
        lay = self._layout
        U, a2 = _basis_a(lay, a)
        beta, invariants = self._betas(a, a2)
        Bo = _linear(beta, _BETA_TO_BO)
        Bc = _linear(beta, _BETA_TO_BC)
        if invariants:
            db = np.stack([g for g, _ in invariants], axis=-2)
            dBo = _linear(db, _BETA_TO_BO)
            dBc = _linear(db, _BETA_TO_BC)
            grads = np.stack([lay.vec(G) for _, G in invariants], axis=-2) * lay.weight
        else:
            dBo = dBc = grads = None
        return _Parts(U, Bo, Bc, dBo, dBc, grads, {"a": a})

    def _basis_jacobian(self, parts, vo, vc):
        return _jacobian_a_basis(self._layout, parts.cache["a"], vo, vc)


# =============================================================================================
# IBOF (Eqs. 6.104–6.112, Table C.1)
# =============================================================================================

_IBOF_TERMS = _tables.binomial_terms(5)  # exponents of II^(i−j) III^j, k = j + i(i+1)/2


def _ibof_dependent_terms(b3, b4, b6, ii, iii):
    """β1, β2, β5 (Eq. 6.107) and their partials holding β3, β4, β6 fixed, unstacked.

    Returns:
        ``([β1, β2, β5], [d1, d2, d5])``: each ``d`` lists the partials ``∂/∂β3, ∂/∂β4, ∂/∂β6,
        ∂/∂II, ∂/∂III`` (arrays, or floats where constant).
    """
    g1 = 1 / 7 + 4 / 7 * ii + 8 / 3 * iii
    g2 = 1 / 5 - 8 / 15 * ii - 14 / 15 * iii
    g3 = 1 / 35 - 4 / 35 * ii - 24 / 105 * iii + 16 / 15 * ii * iii + 8 / 35 * ii**2
    beta1 = 3 / 5 * (-1 / 7 + 1 / 5 * b3 * g1 - b4 * g2 - b6 * g3)
    h1 = 1 + 4 * ii
    h2 = 1 / 6 - ii
    h3 = -1 / 5 + 4 / 5 * ii + 2 / 3 * iii - 8 / 5 * ii**2
    beta2 = 6 / 7 * (1 - 1 / 5 * b3 * h1 + 7 / 5 * b4 * h2 - b6 * h3)
    k6 = 1 - 4 / 3 * ii
    beta5 = -4 / 5 * b3 - 7 / 5 * b4 - 6 / 5 * b6 * k6
    # Eq. 6.108 with the spec's erratum: +8/15 β4 in ∂β1/∂II.
    d1 = [
        3 / 5 * 1 / 5 * g1,
        -3 / 5 * g2,
        -3 / 5 * g3,
        3 / 5 * (4 / 35 * b3 + 8 / 15 * b4 + b6 * (4 / 35 - 16 / 35 * ii - 16 / 15 * iii)),
        3 / 5 * (8 / 15 * b3 + 14 / 15 * b4 + b6 * (24 / 105 - 16 / 15 * ii)),
    ]
    d2 = [
        -6 / 7 * 1 / 5 * h1,
        6 / 7 * 7 / 5 * h2,
        -6 / 7 * h3,
        -6 / 7 * 1 / 5 * (4 * b3 + 7 * b4 + b6 * (4 - 16 * ii)),
        -6 / 7 * 2 / 3 * b6,
    ]
    d5 = [-4 / 5, -7 / 5, -6 / 5 * k6, 8 / 5 * b6, 0.0]
    return [beta1, beta2, beta5], [d1, d2, d5]


def _ibof_dependent(b3, b4, b6, ii, iii):
    """β1, β2, β5 (Eq. 6.107) and their partials holding β3, β4, β6 fixed.

    Returns:
        ``(β1, β2, β5)`` and the partials ``∂/∂β3, ∂/∂β4, ∂/∂β6, ∂/∂II, ∂/∂III`` of each, as
        arrays stacked ``(..., 3)`` and ``(..., 3, 5)``.
    """
    (beta1, beta2, beta5), rows = _ibof_dependent_terms(b3, b4, b6, ii, iii)
    zero = np.zeros_like(ii)
    values = np.stack([beta1, beta2, beta5], axis=-1)
    partials = np.stack(
        [np.stack(np.broadcast_arrays(*[v + zero for v in row]), axis=-1) for row in rows],
        axis=-2,
    )
    return values, partials


# β (β1..β6) → B over (δ, a, a²) with A4 = Σ B_rs S(U_r⊗U_s):
#   B = [[β1, β2/2, β4/2], [β2/2, β3, β5/2], [β4/2, β5/2, β6]].
_IBOF_TO_B = np.zeros((6, 3, 3))
for _b, _r, _s, _c in (
    (0, 0, 0, 1.0), (1, 0, 1, 0.5), (1, 1, 0, 0.5), (2, 1, 1, 1.0),
    (3, 0, 2, 0.5), (3, 2, 0, 0.5), (4, 1, 2, 0.5), (4, 2, 1, 0.5), (5, 2, 2, 1.0),
):  # fmt: skip
    _IBOF_TO_B[_b, _r, _s] = _c


@dataclasses.dataclass(frozen=True)
class IBOFClosure(Closure):
    """Invariant-based optimal fitting closure of Chung & Kwon (Eqs. 6.104–6.112, Table C.1).

    ``A4 = β1 S(δ⊗δ) + β2 S(δ⊗a) + β3 S(a⊗a) + β4 S(δ⊗a²) + β5 S(a⊗a²) + β6 S(a²⊗a²)`` with
    ``β3, β4, β6`` fifth-order polynomials in ``II = ½(tr²a − tr a²)`` and ``III = det a``
    (Eq. 6.109) and ``β1, β2, β5`` from Eq. 6.107. 3-D only.
    """

    _a_basis = True

    def _parts(self, a):
        lay = self._layout
        U, a2 = _basis_a(lay, a)
        adj = _adjugate(a)
        tr = np.trace(a, axis1=-2, axis2=-1)
        ii = 0.5 * (tr**2 - np.einsum("...ij,...ij->...", a, a))
        iii = _det(a, adj)
        # β3, β4, β6 (Eq. 6.109) and their partials (Eq. 6.111 with the III^(j−1) erratum)
        free, free_ii, free_iii = _bivariate(_tables.IBOF_T.T, _IBOF_TERMS, ii, iii)
        b3, b4, b6 = free[..., 0], free[..., 1], free[..., 2]
        dep, dpart = _ibof_dependent(b3, b4, b6, ii, iii)
        betas = np.stack([dep[..., 0], dep[..., 1], b3, b4, dep[..., 2], b6], axis=-1)
        # total partials of (β1, β2, β5) w.r.t. II and III through β3, β4, β6
        d_free = np.stack([free_ii, free_iii], axis=-1)  # (..., 3 free, 2 invariants)
        d_dep = np.matmul(dpart[..., :3], d_free) + dpart[..., 3:]
        d_betas = np.stack(
            [d_dep[..., 0, :], d_dep[..., 1, :], d_free[..., 0, :], d_free[..., 1, :],
             d_dep[..., 2, :], d_free[..., 2, :]],
            axis=-2,
        )  # fmt: skip  # (..., 6, 2)
        B = _linear(betas, _IBOF_TO_B / 3.0)
        dB = _linear(np.swapaxes(d_betas, -1, -2), _IBOF_TO_B / 3.0)
        eye = np.eye(3)
        grads = np.stack([lay.vec(tr[..., None, None] * eye - a), lay.vec(adj)], axis=-2)
        return _Parts(U, B, None, dB, None, grads * lay.weight, {"a": a})

    def _basis_jacobian(self, parts, vo, vc):
        return _jacobian_a_basis(self._layout, parts.cache["a"], vo, vc)

    def coefficients(self, a):
        """``(β1, …, β6)`` of Eq. 6.104 at ``a``, shape ``(..., 6)``.

        Args:
            a: Orientation tensors, shape ``(..., 3, 3)``.

        Returns:
            The six IBOF coefficients.
        """
        parts = self._parts(self._check_a(a))
        B = 3.0 * parts.Bo
        return np.stack(
            [B[..., 0, 0], 2 * B[..., 0, 1], B[..., 1, 1], 2 * B[..., 0, 2], 2 * B[..., 1, 2],
             B[..., 2, 2]],
            axis=-1,
        )  # fmt: skip


# =============================================================================================
# Orthotropic (EBF / EBOF) closures (Eqs. 6.82–6.98, App. C.2)
# =============================================================================================

# Normalisation (Eq. 6.91): [Ā44, Ā55, Ā66] = ß⁻¹ (Λ − Ā_diag), ß⁻¹ = ½[[-1,1,1],[1,-1,1],[1,1,-1]].
_BETA_INV = 0.5 * np.array([[-1.0, 1.0, 1.0], [1.0, -1.0, 1.0], [1.0, 1.0, -1.0]])
# (Ā11, Ā22, Ā33, Ā44, Ā55, Ā66) → B over (φ1φ1, φ2φ2, φ3φ3) with A4 = Σ B_rs S(P_r⊗P_s):
# B = [[Ā11, 3Ā66, 3Ā55], [3Ā66, Ā22, 3Ā44], [3Ā55, 3Ā44, Ā33]].
_ORTHO_TO_B = np.zeros((6, 3, 3))
for _b, _r, _s, _c in (
    (0, 0, 0, 1.0), (1, 1, 1, 1.0), (2, 2, 2, 1.0), (3, 1, 2, 3.0), (3, 2, 1, 3.0),
    (4, 0, 2, 3.0), (4, 2, 0, 3.0), (5, 0, 1, 3.0), (5, 1, 0, 3.0),
):  # fmt: skip
    _ORTHO_TO_B[_b, _r, _s] = _c


_PAIRS_L = np.array([0, 0, 1], dtype=np.intp)  # eigenvector pairs (l, m), l < m
_PAIRS_M = np.array([1, 2, 2], dtype=np.intp)


@dataclasses.dataclass(frozen=True)
class OrthotropicClosure(Closure):
    """Eigenvalue-based orthotropic fitted closure (EBF/EBOF; Eqs. 6.82–6.98, App. C.2).

    ``Ā_kk = F_k(Λ1, Λ2)`` (polynomial, Eq. 6.93, or rational ``N_k/Q_k``, Eq. 6.96) for
    ``k = 1, 2, 3``; ``[Ā44, Ā55, Ā66] = ß⁻¹(Λ − Ā_diag)`` (Eq. 6.91); the principal-frame
    tensor rotated back with the eigenvectors (Eq. 6.88). Derivative Eqs. 6.89, 6.94, 6.97, 6.98
    with ``dΦ = ΦΩ`` (spec §4). 3-D only.

    Attributes:
        name: Table name (a key of ``_closure_tables.ORTHOTROPIC``).
        dim: 3.
        gap_tol: Eigenvalue gap below which a point uses the FD fallback.
        fd_step: Relative step of the FD fallback.
    """

    gap_tol: float = GAP_TOL
    fd_step: float = FD_STEP

    eigen_based = True

    @property
    def table(self):
        """The coefficient table (numerator, exponents, optional denominator)."""
        return _tables.ORTHOTROPIC[self.name]

    def principal_values(self, lam1, lam2):
        """``(Ā11, Ā22, Ā33)`` of the fit at the two largest eigenvalues (Eq. 6.92).

        Args:
            lam1: Largest eigenvalue Λ1, any shape.
            lam2: Second eigenvalue Λ2, same shape.

        Returns:
            Array of shape ``(..., 3)``.

        Raises:
            ValueError: If a rational closure's denominator vanishes.
        """
        l1, l2 = np.broadcast_arrays(np.asarray(lam1, float), np.asarray(lam2, float))
        return self._principal(l1, l2)[0]

    def _principal(self, l1, l2):
        """``Ā_kk`` and partials w.r.t. Λ1, Λ2, each ``(..., 3)``."""
        tab = self.table
        f, f1, f2 = _bivariate(tab["numerator"], tab["terms"], l1, l2)  # Eqs. 6.93–6.95
        if tab["denominator"] is None:
            return f, f1, f2
        g, g1, g2 = _bivariate(tab["denominator"], tab["denominator_terms"], l1, l2)
        small = np.abs(g) < _DENOMINATOR_TOL
        if np.any(small):
            i = np.flatnonzero(np.any(small, axis=-1))[0]
            raise ValueError(
                f"closure {self.name}: denominator Q_k(Λ1, Λ2) vanishes at Λ1 = "
                f"{l1.flat[i]:.6g}, Λ2 = {l2.flat[i]:.6g} of a (pole of the fit, Eq. 6.96)"
            )
        return f / g, (f1 * g - f * g1) / g**2, (f2 * g - f * g2) / g**2  # Eq. 6.97

    def _parts(self, a, eig=None):
        lam, phi = sorted_eigh(a) if eig is None else eig
        abar, d1, d2 = self._principal(lam[..., 0], lam[..., 1])
        shear = (lam - abar) @ _BETA_INV.T  # Ā44, Ā55, Ā66
        # partials of (Ā11..Ā66) w.r.t. (Λ1, Λ2, Λ3): (..., 6, 3)
        dab = np.stack([d1, d2, np.zeros_like(d1)], axis=-1)  # (..., 3, 3): ∂Ā_k/∂Λ_j
        dshear = np.matmul(_BETA_INV, np.eye(3) - dab)
        comps = np.concatenate([abar, shear], axis=-1)
        dcomps = np.concatenate([dab, dshear], axis=-2)
        B = _linear(comps, _ORTHO_TO_B / 3.0)
        dB = _linear(np.swapaxes(dcomps, -1, -2), _ORTHO_TO_B / 3.0)
        lay = self._layout
        phit = np.swapaxes(phi, -1, -2)  # rows φ_m
        U = phit[..., lay.pi] * phit[..., lay.pj]  # (..., 3, 6): Voigt of φ_mφ_m
        # dΛ_j = φ_j·E·φ_j = (φ_jφ_j):E
        return _Parts(U, B, None, dB, None, U * lay.weight, {"lam": lam, "phit": phit})

    def _basis_jacobian(self, parts, vo, vc):
        """Eigenprojector part (spec §4): ``d(φ_mφ_m) = Σ_{l≠m} Ω_lm (φ_lφ_m + φ_mφ_l)``.

        With ``Ω_lm = φ_l·E·φ_m/(Λ_m − Λ_l) = ½ H_lm:E/(Λ_m − Λ_l)``, ``H_lm = φ_lφ_m + φ_mφ_l``
        and ``Ω_ml = −Ω_lm``, the pair ``{l, m}`` contributes
        ``Ω_lm [bil(H_lm, V_m) − bil(H_lm, V_l)]``; degenerate pairs get 0 (then the point
        falls back to finite differences).
        """
        lay = self._layout
        inv, _ = inverse_gaps(parts.cache["lam"], gap_tol=self.gap_tol)  # inv[l, m] = 1/(Λ_m−Λ_l)
        phit = parts.cache["phit"]
        ls, ms = _PAIRS_L, _PAIRS_M
        fl, fm = phit[..., ls, :], phit[..., ms, :]  # (..., 3 pairs, 3)
        h = fl[..., lay.pi] * fm[..., lay.pj] + fm[..., lay.pi] * fl[..., lay.pj]  # H_lm (Voigt)
        y = vo[..., ms, :] - vo[..., ls, :]
        zs = h[..., :, None] * y[..., None, :]
        zs = zs.reshape(zs.shape[:-2] + (lay.m * lay.m,))
        b = _mm(zs, lay.r2)  # (..., 3 pairs, nu): bil(H_lm, V_m − V_l), i.e. of H⊗Y + Y⊗H
        coef = (0.5 * inv[..., ls, ms])[..., None] * h * lay.weight  # Ω_lm = coef · vec(E)
        return None, np.swapaxes(coef, -1, -2), b

    def _degenerate(self, parts):
        return eigenvalue_gap(parts.cache["lam"]) < self.gap_tol

    def _contract_shared(self, parts, Z, E):
        """:meth:`Closure.contract` in the principal frame, for directions shared by all points.

        With ``U_r = φ_rφ_r``, ``Z̃ = ΦᵀZΦ`` and ``B = Bo`` (= Bc here):
        ``A4:Z = Φ K Φᵀ``, ``K = diag(B diag(Z̃)) + 2 B∘Z̃`` (∘ element-wise). Along E, with
        ``Ẽ = ΦᵀEΦ``, ``dΛ = diag(Ẽ)``, ``Ω_lm = Ẽ_lm/(Λ_m − Λ_l)`` (spec §4, ``dΦ = ΦΩ``,
        Ω antisymmetric) and ``dZ̃ = Z̃Ω − ΩZ̃``:
        ``d(A4:Z) = Φ (ΩK − KΩ + dK) Φᵀ``,
        ``dK = diag(dB diag(Z̃) + B diag(dZ̃)) + 2(dB∘Z̃ + B∘dZ̃)``, ``dB = Σ_j ∂B/∂Λ_j dΛ_j``.
        Every step is a 3×3 operation per point in the principal frame; degenerate pairs have
        Ω = 0 (those points fall back to finite differences in the caller).
        """
        P = _soa(np.swapaxes(parts.cache["phit"], -1, -2))  # P[i, m] = Φ_im = (φ_m)_i
        PT = _sT(P)
        n = P.shape[-1]
        Zt = _smat(_smat(PT, np.broadcast_to(Z, (3, 3, n))), P)
        B = _soa(parts.Bo)
        diag = np.einsum("iin->in", Zt)
        idx = np.arange(3)
        K = 2.0 * B * Zt
        K[idx, idx] += np.einsum("rsn,sn->rn", B, diag)
        az = _smat(_smat(P, K), PT)
        if E is None:
            return az, None
        Et = np.zeros((E.shape[0], 3, 3, n))
        for k, terms in enumerate(_rank_one_terms(E)):
            for p, q, c in terms:
                Et[k] += c * P[p][:, None] * P[q][None, :]  # Ẽ_lm = Σ E_pq Φ_pl Φ_qm
        inv, _ = inverse_gaps(parts.cache["lam"], gap_tol=self.gap_tol)
        om = Et * _soa(inv)
        dB = np.einsum("jrsn,kjn->krsn", _soa(parts.dBo), np.einsum("kjjn->kjn", Et))
        dZt = _smat(Zt, om) - _smat(om, Zt)
        dK = 2.0 * (dB * Zt + B * dZt)
        dK[:, idx, idx] += (np.einsum("krsn,sn->krn", dB, diag)
                            + np.einsum("rsn,ksn->krn", B, np.einsum("kiin->kin", dZt)))
        M = _smat(om, K) - _smat(K, om) + dK
        return az, _smat(_smat(P, M), PT)

    def _contract_basis(self, parts, U, Vo, cZ, ZVc, Z, E):
        """Eigenprojector part of :meth:`Closure.contract` (spec §4, as :meth:`_basis_jacobian`).

        ``dP_m = Σ_{l≠m} Ω_lm H_lm`` with ``Ω_lm = ½ H_lm:E/(Λ_m − Λ_l)``, ``Ω_ml = −Ω_lm``, so
        ``Σ_r dU_r Y_r = Σ_{pairs l<m} Ω_lm H_lm (Y_m − Y_l)`` for any per-projector Y: three
        products per block, whatever the number of directions.
        """
        inv, _ = inverse_gaps(parts.cache["lam"], gap_tol=self.gap_tol)
        phi = _soa(parts.cache["phit"])  # (3 [m], 3 [i], n): row m is φ_m
        ls, ms = _PAIRS_L, _PAIRS_M
        fl, fm = phi[ls], phi[ms]  # (3 pairs, d, n)
        h = fl[:, :, None] * fm[:, None, :] + fm[:, :, None] * fl[:, None, :]  # H_lm (p, d, d, n)
        omega = 0.5 * np.einsum("pijn,kijn->kpn", h, E) * _soa(inv[..., ls, ms])  # (k, p, n)
        y = _smat(h, ZVc[ms] - ZVc[ls])  # H_lm Z (Vc_m − Vc_l)
        t = h * (cZ[ms] - cZ[ls])[:, None, None] + _sddot(h, Z)[:, None, None] * (Vo[ms] - Vo[ls])
        m = np.einsum("kpn,pijn->kijn", omega, y)
        return np.einsum("kpn,pijn->kijn", omega, t) + 2.0 * (m + _sT(m))


# =============================================================================================
# Registry
# =============================================================================================


def _check_dim(name, dim, planar):
    if isinstance(dim, bool) or dim not in (2, 3):
        raise ValueError(f"dim must be 2 or 3; got {dim!r}")
    if dim == 2 and not planar:
        raise ValueError(f"closure {name} is defined only for dim = 3 (3-D); got dim = 2")


def _check_number(closure_name, key, value, *, positive=False, nonnegative=False):
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ValueError(f"closure {closure_name}: {key} must be a finite number; got {value!r}")
    if positive and not value > 0:
        raise ValueError(f"closure {closure_name}: {key} must be > 0; got {value!r}")
    if nonnegative and not value >= 0:
        raise ValueError(f"closure {closure_name}: {key} must be ≥ 0; got {value!r}")
    return float(value)


def _beta_factory(name, planar):
    def factory(dim=3):
        _check_dim(name, dim, planar)
        return BetaFormClosure(name, dim)

    factory.__doc__ = f"{name} closure (β-form, Eq. 6.78); dim = {'2 or 3' if planar else '3'}."
    return factory


def _lin(dim=3, *, h1=None, h2=None):
    """LIN closure (Eq. 6.71); h1, h2 default to Table 6.1 for the dimension."""
    _check_dim("LIN", dim, True)
    h1d, h2d = _LIN_CONSTANTS[dim]
    h1 = h1d if h1 is None else _check_number("LIN", "h1", h1)
    h2 = h2d if h2 is None else _check_number("LIN", "h2", h2)
    return BetaFormClosure("LIN", dim, h1=h1, h2=h2)


def _hyb1(dim=3, *, a_f=None, b_f=None):
    """HYB1 closure (Eqs. 6.73–6.75); a_f, b_f default to Table 6.2 for the dimension."""
    _check_dim("HYB1", dim, True)
    afd, bfd = _HYB_CONSTANTS[dim]
    a_f = afd if a_f is None else _check_number("HYB1", "a_f", a_f)
    b_f = bfd if b_f is None else _check_number("HYB1", "b_f", b_f)
    h1, h2 = _LIN_CONSTANTS[dim]
    return BetaFormClosure("HYB1", dim, h1=h1, h2=h2, a_f=a_f, b_f=b_f)


def _hyb2(dim=3):
    """HYB2 closure (Eqs. 6.73, 6.76, 6.77), ``f = 1 − α^α det a``."""
    _check_dim("HYB2", dim, True)
    h1, h2 = _LIN_CONSTANTS[dim]
    return BetaFormClosure("HYB2", dim, h1=h1, h2=h2)


def _ibof(dim=3):
    """IBOF closure (Eqs. 6.104–6.112, Table C.1); 3-D only."""
    _check_dim("IBOF", dim, False)
    return IBOFClosure("IBOF", dim)


def _orthotropic_factory(name):
    def factory(dim=3, *, gap_tol=GAP_TOL, fd_step=FD_STEP):
        _check_dim(name, dim, False)
        gap_tol = _check_number(name, "gap_tol", gap_tol, nonnegative=True)
        fd_step = _check_number(name, "fd_step", fd_step, positive=True)
        return OrthotropicClosure(name, dim, gap_tol=gap_tol, fd_step=fd_step)

    factory.__doc__ = f"{name} orthotropic closure (App. C.2); 3-D only."
    return factory


#: Registry: canonical name → factory ``(dim=3, **params) -> Closure``.
CLOSURES: dict[str, Callable[..., Closure]] = {
    "ISO": _beta_factory("ISO", True),
    "LIN": _lin,
    "QDR": _beta_factory("QDR", True),
    "HYB1": _hyb1,
    "HYB2": _hyb2,
    "SF2": _beta_factory("SF2", True),
    "HL1": _beta_factory("HL1", False),
    "HL2": _beta_factory("HL2", False),
    "IBOF": _ibof,
    **{name: _orthotropic_factory(name) for name in _tables.ORTHOTROPIC},
}

#: Other names used in spec 06 and the code, mapped to the canonical names (module docstring).
ALIASES = {"ORT": "ORF", "ORW2": "ORW"}

#: Names that mean different closures in different codes: refused with both meanings, so that
#: a case ported from another code does not silently get another closure.
AMBIGUOUS = {
    "HYBRID": "'HYBRID' is ambiguous: HYB2 is Advani–Tucker's hybrid f = 1 − 27 det a "
              "(fiberoripy's 'HYBRID'), HYB1 is f = (3/2) a:a − 1/2 (this project's earlier "
              "'HYBRID')",
}

#: Closure ids of the author's MATLAB code (spec §8) — for reproducing its tables.
CODE_IDS = {
    "HYB1": 1.1, "HYB2": 1.2, "ISO": 2.1, "LIN": 2.2, "QDR": 2.3, "SF2": 2.4, "HL1": 2.5,
    "HL2": 2.6, "IBOF": 3.0, "ORS": -1.1, "ORF": -2.1, "NAT1": -2.3, "ORW": -2.4, "NAT2": -3.1,
    "WTZ": -3.2, "LAR32": -3.3, "ORW3": -3.4, "VST": -4.1, "FFLAR4": -4.2, "LAR4": -4.3,
}  # fmt: skip


def closure(name, *, dim=3, **params):
    """Build a closure from the registry (spec 06 §3).

    Args:
        name: Closure name, case-insensitive: a key of :data:`CLOSURES` or :data:`ALIASES`.
        dim: 3 (``a`` is ``(..., 3, 3)``) or 2 (planar, ``(..., 2, 2)``).
        **params: Closure parameters: ``h1``, ``h2`` (LIN); ``a_f``, ``b_f`` (HYB1);
            ``gap_tol``, ``fd_step`` (orthotropic closures).

    Returns:
        The :class:`Closure`.

    Raises:
        ValueError: Naming the closure or parameter if the name is unknown or ambiguous
            (:data:`AMBIGUOUS`), a parameter is unknown, a value is invalid, or the closure is
            not defined for ``dim``.
    """
    if not isinstance(name, str):
        raise ValueError(f"closure name must be a string; got {name!r}")
    key = name.strip().upper()
    if key in AMBIGUOUS:
        raise ValueError(AMBIGUOUS[key])
    key = ALIASES.get(key, key)
    if key not in CLOSURES:
        known = ", ".join([*CLOSURES, *ALIASES])
        raise ValueError(f"unknown closure {name!r}; known closures: {known}")
    factory = CLOSURES[key]
    allowed = [p for p in inspect.signature(factory).parameters if p != "dim"]
    for p in params:
        if p not in allowed:
            have = ", ".join(allowed) if allowed else "none"
            raise ValueError(f"closure {key} has no parameter {p!r}; its parameters: {have}")
    return factory(dim=dim, **params)
