# SPDX-License-Identifier: MIT
"""Component-wise ``A4:Z`` and its Jacobian in the Newton unknowns, for closures in ``(δ, a, a²)``.

The β-form closures (Eq. 6.78: ISO, LIN, QDR, HYB1/2, SF2, HL1, HL2) and IBOF (Eq. 6.104) are
``A4 = Σ_rs Bo_rs U_r⊗U_s + Bc_rs(U_r,ik U_s,jl + U_r,il U_s,jk)`` over ``U = (δ, a, a²)`` with
coefficients that depend on a only through scalar invariants q_j
(:mod:`fenicsvoid.orientation.closures`, "Representation"). For symmetric Z
(:meth:`~fenicsvoid.orientation.closures.Closure.contract`):

``A4:Z = Σ_r c_r U_r + 2 Σ_rs Bc_rs U_r Z U_s``, ``c_r = Σ_s Bo_rs (U_s:Z)``, and along E

``d(A4:Z)[E] = c_1 E + c_2(Ea + aE) + (Z:E) Vo_1 + ((aZ + Za):E) Vo_2
+ 2(E Y_1 + Y_1ᵀE + aEY_2 + Y_2ᵀEa) + Σ_j (G_j:E) Q_j``

with ``Vo_r = Σ_s Bo_rs U_s``, ``Y_2 = Σ_s Bc_2s Z U_s``, ``Y_1 = Σ_s Bc_1s Z U_s + aY_2``,
``dq_j = G_j:E`` and ``Q_j`` the contraction with ``(Bo, Bc) → (∂Bo/∂q_j, ∂Bc/∂q_j)``
(the product rule with ``dU = (0, E, Ea + aE)``, Eqs. 6.79 and 6.106).

Here this is evaluated for the n Newton directions E_s of spec 06 §1 and only for the n rows of
the residual, entry by entry on one-dimensional arrays over the points (structure of arrays):
each entry is a short sum of products, the constant directions E_s (two or three non-zero
entries) and constant entries of a shared flow Z (e.g. the zeros of simple shear) are Python
numbers that drop out of the sums before any array is touched, and every temporary is one array
of a block's points. Points are processed in blocks of :data:`BLOCK` (speed only: a block's
arrays stay in cache and below the allocator's threshold for fresh memory maps; the results do
not depend on it). The result equals ``Closure.contract`` to rounding (tests).

IBOF's β3, β4, β6 (Eq. 6.109) and their partials (Eq. 6.111 with the erratum of spec 06 §3) are
one matrix product of a constant (9, 21) table, built once at import, with the 21 monomials
``II^(i−j) III^j``; β1, β2, β5 follow from Eq. 6.107. The other β-form closures take their
coefficients from the closure's own ``_parts``.
"""

from __future__ import annotations

import numpy as np

from fenicsvoid.orientation import _closure_tables as _tables
from fenicsvoid.orientation import closures as _cl

__all__ = ["BLOCK", "contract_rows", "evaluate", "supports"]

#: Points per block of the component-wise evaluation (speed only; a power of two ≥ 256).
BLOCK = 4096


# ------------------------------------------------------------------------ lazy scalar algebra
# An entry is a Python float (a constant shared by all points of the block, exact zeros
# included) or a one-dimensional array over the block's points.


def _mul(x, y):
    if type(x) is float:
        if x == 0.0:
            return 0.0
        if x == 1.0:
            return y
    if type(y) is float:
        if y == 0.0:
            return 0.0
        if y == 1.0:
            return x
    return x * y


def _sum(*terms):
    """Sum of entries; arrays are accumulated in place into one fresh array."""
    acc, owned = 0.0, False
    for t in terms:
        if type(t) is float:
            if t == 0.0:
                continue
            if type(acc) is float:
                acc = acc + t
            elif owned:
                acc += t
            else:
                acc, owned = acc + t, True
        elif type(acc) is float:
            if acc == 0.0:
                acc, owned = t, False
            else:
                acc, owned = t + acc, True
        elif owned:
            acc += t
        else:
            acc, owned = acc + t, True
    return acc


def _dot(xs, ys):
    return _sum(*[_mul(x, y) for x, y in zip(xs, ys, strict=True)])


def _matmul(A, B, symmetric=False):
    d = len(A)
    cols = [[B[k][j] for k in range(d)] for j in range(d)]
    if not symmetric:
        return [[_dot(A[i], cols[j]) for j in range(d)] for i in range(d)]
    C = [[0.0] * d for _ in range(d)]
    for i in range(d):
        for j in range(i, d):
            C[i][j] = C[j][i] = _dot(A[i], cols[j])
    return C


def _T(A):
    d = len(A)
    return [[A[j][i] for j in range(d)] for i in range(d)]


def _lin(coeffs, mats, symmetric=False):
    """``Σ_k c_k M_k`` entry by entry."""
    d = len(mats[0])
    out = [[0.0] * d for _ in range(d)]
    for i in range(d):
        for j in range(i if symmetric else 0, d):
            out[i][j] = _sum(*[_mul(c, M[i][j]) for c, M in zip(coeffs, mats, strict=True)])
            if symmetric:
                out[j][i] = out[i][j]
    return out


def _ddot(A, B):
    d = len(A)
    return _sum(*[_mul(A[i][j], B[i][j]) for i in range(d) for j in range(d)])


def _sym_part2(A):
    """``A + Aᵀ``."""
    d = len(A)
    out = [[0.0] * d for _ in range(d)]
    for i in range(d):
        for j in range(i, d):
            out[i][j] = out[j][i] = _sum(A[i][j], A[j][i])
    return out


def _const(M):
    return [[float(v) for v in row] for row in np.asarray(M, dtype=float)]


# ------------------------------------------------------------------------------ the kernel


class _Coefficients:
    """Bo, Bc ``(d, d)`` entry lists, and per invariant ``(dBo_j, dBc_j, G_j)``."""

    __slots__ = ("Bo", "Bc", "invariants")

    def __init__(self, Bo, Bc, invariants):
        self.Bo, self.Bc, self.invariants = Bo, Bc, invariants


def _contract(P, B, rows):
    """Rows of ``A4:Z = Σ_r c_r U_r + 2 Σ_rs Bc_rs U_r Z U_s`` from :func:`_products`.

    Returns the entries at ``rows`` and ``c_r = Σ_s Bo_rs (U_s:Z)``.
    """
    t, U, UZU = P["t"], P["U"], P["UZU"]
    c = [_dot(B.Bo[r], t) for r in range(3)]
    # 2 Σ_rs Bc_rs U_r Z U_s = Σ_{r≤s} w_rs Bc_rs S_rs with S_rr = U_rZU_r (w = 2) and
    # S_rs = U_rZU_s + U_sZU_r (r < s, w = 2 as well, the pair counted once)
    wb = {rs: _mul(2.0, B.Bc[rs[0]][rs[1]]) for rs in UZU}
    out = []
    for i, j in rows:
        terms = [_mul(c[r], U[r][i][j]) for r in range(3)]
        terms += [_mul(wb[rs], S[i][j]) for rs, S in UZU.items()]
        out.append(_sum(*terms))
    return out, c


def _products(a, a2, Z):
    """``U_s:Z``, ``Z U_s`` and the symmetric ``U_r Z U_s + U_s Z U_r`` (r < s), ``U_r Z U_r``."""
    d = len(a)
    eye = _const(np.eye(d))
    U = [eye, a, a2]
    ZA = _matmul(Z, a)
    ZA2 = _matmul(ZA, a)  # Z a², as (Z a) a
    AZA = _matmul(a, ZA, symmetric=True)
    AZA2 = _matmul(AZA, a)  # a Z a²
    A2ZA2 = _matmul(a, AZA2, symmetric=True)
    S01 = _sym_part2(ZA)  # aZ + Za
    UZU = {(0, 0): Z, (0, 1): S01, (0, 2): _sym_part2(ZA2), (1, 1): AZA,
           (1, 2): _sym_part2(AZA2), (2, 2): A2ZA2}
    t = [_sum(*[Z[i][i] for i in range(d)]), _ddot(a, Z), _ddot(a2, Z)]
    return {"U": U, "t": t, "ZU": [Z, ZA, ZA2], "UZU": UZU, "S2": S01}


def evaluate(a, Z, coeffs, directions, rows, jacobian):
    """Rows of ``A4:Z`` and, if asked, of ``d(A4:Z)[E_s]`` for constant directions E_s.

    Args:
        a: orientation tensor entries ``a[i][j]`` (arrays over a block's points).
        Z: entries of the symmetric Z (arrays, or floats where shared by the block).
        coeffs: :class:`_Coefficients` at a.
        directions: constant directions E_s as float entry lists.
        rows: the ``(i, j)`` entries wanted.
        jacobian: also return the derivative entries.

    Returns:
        ``(az, daz)``: ``az[r]`` the entry rows[r] of A4:Z; ``daz[r][s]`` that of
        ``dA4[E_s]:Z`` (None without jacobian). Entries are arrays or floats.
    """
    a2 = _matmul(a, a, symmetric=True)
    P = _products(a, a2, Z)
    az, c = _contract(P, coeffs, rows)
    if not jacobian:
        return az, None
    B = coeffs
    U = P["U"]
    Vo1 = _lin(B.Bo[1], U, True)
    Vo2 = _lin(B.Bo[2], U, True)
    ZU = P["ZU"]
    Y2 = _lin([_mul(2.0, b) for b in B.Bc[2]], ZU)  # 2 Y_2
    Y1 = _lin([_mul(2.0, b) for b in B.Bc[1]] + [1.0], ZU + [_matmul(a, Y2)])  # 2 Y_1
    S2 = P["S2"]
    Q = [(_contract(P, _Coefficients(dBo, dBc, None), rows)[0], G)
         for dBo, dBc, G in B.invariants]
    daz = [[None] * len(directions) for _ in rows]
    for s, E in enumerate(directions):
        EY1 = _matmul(E, Y1)
        aE = _matmul(a, E)
        aEY2 = _matmul(aE, Y2)
        Ea = _matmul(E, a)
        scalars = [(_ddot(Z, E), Vo1), (_ddot(S2, E), Vo2)]
        ranks = [(_ddot(G, E), Qj) for Qj, G in Q]
        for r, (i, j) in enumerate(rows):
            terms = [_mul(c[1], E[i][j]), _mul(c[2], _sum(Ea[i][j], Ea[j][i])),
                     EY1[i][j], EY1[j][i], aEY2[i][j], aEY2[j][i]]
            terms += [_mul(x, M[i][j]) for x, M in scalars]
            terms += [_mul(x, Qj[r]) for x, Qj in ranks]
            daz[r][s] = _sum(*terms)
    return az, daz


# ---------------------------------------------------------------------- closure coefficients


def _ibof_table():
    """(9, 21) table: rows (β3, β4, β6) × (value, ∂/∂II, ∂/∂III) on the monomials II^p III^q."""
    terms = _cl._IBOF_TERMS
    index = {t: k for k, t in enumerate(terms)}
    C = np.asarray(_tables.IBOF_T, dtype=float)  # (21, 3): row k ↔ terms[k]
    table = np.zeros((9, len(terms)))
    for k, (p, q) in enumerate(terms):
        for m in range(3):
            table[3 * m, k] += C[k, m]
            if p > 0:
                table[3 * m + 1, index[(p - 1, q)]] += p * C[k, m]
            if q > 0:
                table[3 * m + 2, index[(p, q - 1)]] += q * C[k, m]
    return table, terms


_IBOF_TABLE, _IBOF_MONOMIALS = _ibof_table()


def _adjugate(a):
    d = len(a)
    if d == 2:
        return [[a[1][1], _mul(-1.0, a[0][1])], [_mul(-1.0, a[0][1]), a[0][0]]]
    m = [[0.0] * 3 for _ in range(3)]

    def cof(i, j, k, l):  # noqa: E741
        return _sum(_mul(a[i][j], a[k][l]), _mul(-1.0, _mul(a[i][l], a[k][j])))

    m[0][0] = cof(1, 1, 2, 2)
    m[1][1] = cof(0, 0, 2, 2)
    m[2][2] = cof(0, 0, 1, 1)
    m[0][1] = m[1][0] = cof(0, 2, 2, 1)  # a02 a21 − a01 a22
    m[0][2] = m[2][0] = cof(0, 1, 1, 2)  # a01 a12 − a02 a11
    m[1][2] = m[2][1] = cof(0, 2, 1, 0)  # a02 a10 − a00 a12
    return m


def _ibof_coefficients(a, work):
    """:class:`_Coefficients` of IBOF (Eqs. 6.104–6.112) from the entries of a."""
    tr = _sum(a[0][0], a[1][1], a[2][2])
    ii = _mul(0.5, _sum(_mul(tr, tr), _mul(-1.0, _ddot(a, a))))  # ½(tr²a − a:a)
    adj = _adjugate(a)
    iii = _dot(a[0], [adj[0][0], adj[1][0], adj[2][0]])  # det a
    n = np.shape(ii)[0]
    mono = work[: len(_IBOF_MONOMIALS), :n]
    pw_i, pw_j = [1.0, ii], [1.0, iii]
    for _ in range(4):
        pw_i.append(pw_i[-1] * ii)
        pw_j.append(pw_j[-1] * iii)
    for k, (p, q) in enumerate(_IBOF_MONOMIALS):
        v = _mul(pw_i[p], pw_j[q])
        mono[k] = v
    free = _IBOF_TABLE @ mono  # (9, n)
    b3, b4, b6 = free[0], free[3], free[6]
    values, partials = _cl._ibof_dependent_terms(b3, b4, b6, ii, iii)
    d_free = [(free[3 * m + 1], free[3 * m + 2]) for m in range(3)]  # ∂(β3, β4, β6)/∂(II, III)
    d_dep = []
    for row in partials:  # total ∂(β1, β2, β5)/∂(II, III) through β3, β4, β6
        d_dep.append(tuple(_sum(*[_mul(row[m], d_free[m][q]) for m in range(3)], row[3 + q])
                           for q in range(2)))
    beta = (values[0], values[1], b3, b4, values[2], b6)
    dbeta = (d_dep[0], d_dep[1], d_free[0], d_free[1], d_dep[2], d_free[2])

    def B(v):  # β1..β6 → B over (δ, a, a²) of A4 = Σ B_rs S(U_r⊗U_s), /3 (Bo = Bc = B/3)
        b01, b02, b12 = _mul(1 / 6, v[1]), _mul(1 / 6, v[3]), _mul(1 / 6, v[4])
        return [[_mul(1 / 3, v[0]), b01, b02], [b01, _mul(1 / 3, v[2]), b12],
                [b02, b12, _mul(1 / 3, v[5])]]

    Bo = B(beta)
    eye = _const(np.eye(3))
    G_ii = [[_sum(_mul(tr, eye[i][j]), _mul(-1.0, a[i][j])) for j in range(3)] for i in range(3)]
    invariants = []
    for q, G in ((0, G_ii), (1, adj)):
        dB = B([db[q] for db in dbeta])
        invariants.append((dB, dB, G))
    return _Coefficients(Bo, Bo, invariants)


def _parts_coefficients(closure, a_pm):
    """:class:`_Coefficients` from the closure's ``_parts`` at point-major ``a`` (n, d, d)."""
    parts = closure._parts(a_pm)
    lay = closure._layout
    d = lay.d

    def entries(M):  # (n, 3, 3) → entry lists (contiguous arrays)
        return [[np.ascontiguousarray(M[:, r, s]) for s in range(3)] for r in range(3)]

    Bo = entries(parts.Bo)
    Bc = Bo if parts.Bc is None else entries(parts.Bc)
    invariants = []
    if parts.dBo is not None:
        dBc_all = parts.dBo if parts.dBc is None else parts.dBc
        for j in range(parts.dBo.shape[1]):
            g = parts.grads[:, j] / lay.weight  # Voigt, unweighted
            G = [[np.ascontiguousarray(g[:, lay.voigt[p, q]]) for q in range(d)]
                 for p in range(d)]
            invariants.append((entries(parts.dBo[:, j]), entries(dBc_all[:, j]), G))
    return _Coefficients(Bo, Bc, invariants)


def supports(closure):
    """True for closures in the ``(δ, a, a²)`` basis (β-form and IBOF)."""
    return bool(getattr(closure, "_a_basis", False))


def contract_rows(closure, x, Z, directions, rows, jacobian):
    """Rows of ``A4:Z`` (M, n) and ``[dA4[E_s]:Z]`` (M, n, n) at Newton unknowns x (M, n).

    Args:
        closure: a closure with :func:`supports` true.
        x: unknowns of spec 06 §1, shape (M, n) (``a_dd = 1 − Σ a_ii``).
        Z: symmetric tensors (M, d, d) or (d, d) (shared).
        directions: the n constant directions E_s, (n, d, d).
        rows: the n ``(i, j)`` entries of the unknowns.
        jacobian: also return the derivative rows.

    Returns:
        ``(az (M, n), daz (M, n rows, n directions) or None)``.

    Raises:
        ValueError: as the closure (non-finite a, or outside the closure's domain).
    """
    M, n = x.shape
    d = directions.shape[-1]
    if not np.all(np.isfinite(x)):
        raise ValueError(f"a must be finite; it contains NaN or inf (closure {closure.name})")
    dirs = [_const(E) for E in directions]
    az = np.empty((M, n))
    daz = np.empty((M, n, n)) if jacobian else None
    ibof = isinstance(closure, _cl.IBOFClosure)
    work = np.empty((len(_IBOF_MONOMIALS), min(BLOCK, max(M, 1)))) if ibof else None
    Z = np.asarray(Z, dtype=float)
    shared = Z.ndim == 2
    for start in range(0, M, BLOCK):
        sl = slice(start, min(start + BLOCK, M))
        xb = np.ascontiguousarray(x[sl].T)
        a = [[0.0] * d for _ in range(d)]
        for r, (i, j) in enumerate(rows):
            a[i][j] = a[j][i] = xb[r]
        a[d - 1][d - 1] = 1.0 - _sum(*[a[i][i] for i in range(d - 1)])
        if shared:
            Zb = _const(Z)
        else:
            Zb = [[None] * d for _ in range(d)]
            for i in range(d):
                for j in range(i, d):
                    col = Z[sl, i, j]
                    v = float(col[0]) if col.size and np.all(col == col[0]) else \
                        np.ascontiguousarray(col)
                    Zb[i][j] = Zb[j][i] = v
        if ibof:
            coeffs = _ibof_coefficients(a, work)
        else:
            a_pm = np.zeros((xb.shape[1], d, d))
            for i in range(d):
                for j in range(d):
                    a_pm[:, i, j] = a[i][j]
            coeffs = _parts_coefficients(closure, a_pm)
        vals, ders = evaluate(a, Zb, coeffs, dirs, rows, jacobian)
        for r in range(n):
            az[sl, r] = vals[r]
            if jacobian:
                for s in range(n):
                    daz[sl, r, s] = ders[r][s]
    return az, daz
