# SPDX-License-Identifier: MIT
"""Closures A4(a), their exact derivatives dA4[E] and the eigen-derivatives (spec 06 §3–§5, §10.1).

Tolerances:

* exact identities (symmetry, contraction, covariance, exact limits) are checked to 1e-12, a
  few hundred ulps of the O(1) entries;
* derivatives are checked against central differences with h = 1e-6: truncation ~h²·|A'''| and
  round-off ~ε·|A|/h are both ≲1e-9 on the sampled states (eigenvalue gaps ≥ 0.05, so the
  eigenvector terms stay O(1/gap)), so the brief's relative bound 1e-6 has margin yet fails for
  any wrong term (errors O(1));
* published fitted values are rounded to four decimals in spec §5, so they are matched to 5e-5.
"""

import itertools
import warnings

import numpy as np
import pytest
from scipy.optimize import brentq

from fenicsvoid.orientation import _closure_tables as tables
from fenicsvoid.orientation import closures as cl
from fenicsvoid.orientation import eigen

EXACT = 1e-12
FD_H = 1e-6
FD_REL = 1e-6

CANONICAL = [
    "ISO", "LIN", "QDR", "HYB1", "HYB2", "SF2", "HL1", "HL2", "IBOF", "EBF-LIN", "ORS",
    "EBF-QDR", "NAT1", "ORF", "ORW", "NAT2", "ORW3", "WTZ", "LAR32", "VST", "FFLAR4", "LAR4",
]  # fmt: skip
PLANAR = {"ISO", "LIN", "QDR", "HYB1", "HYB2", "SF2"}
CASES = [(name, 3) for name in CANONICAL] + [(name, 2) for name in CANONICAL if name in PLANAR]
EIGEN_BASED = [name for name in CANONICAL if name.startswith("EBF-") or name in tables.ORTHOTROPIC]
NOT_NORMALISED = {"ISO", "HL1", "HL2"}
NOT_SYMMETRIC = {"QDR", "HYB1", "HYB2", "SF2", "HL1", "HL2"}


def _ids(cases):
    return [f"{name}-{dim}d" for name, dim in cases]


def _rotations(rng, n, d):
    q, r = np.linalg.qr(rng.normal(size=(n, d, d)))
    q = q * np.sign(np.diagonal(r, axis1=-2, axis2=-1))[:, None, :]
    q[np.linalg.det(q) < 0, :, 0] *= -1.0
    return q


def _states(rng, n, d, *, min_gap=0.05, min_eig=0.02):
    """Random physical a: eigenvalues in (0, 1), unit trace, gaps ≥ min_gap, random frame."""
    lam = np.empty((0, d))
    while len(lam) < n:
        trial = -np.sort(-rng.dirichlet(np.ones(d), size=4 * n), axis=1)
        ok = (np.min(-np.diff(trial, axis=1), axis=1) >= min_gap) & (trial[:, -1] >= min_eig)
        lam = np.concatenate([lam, trial[ok]])[:n]
    q = _rotations(rng, n, d)
    a = np.einsum("nij,nj,nkj->nik", q, lam, q)
    a = 0.5 * (a + np.swapaxes(a, -1, -2))
    a[:, -1, -1] = 1.0 - np.trace(a[:, :-1, :-1], axis1=1, axis2=2)
    return a


def _directions(rng, shape, d, *, trace_free=True):
    e = rng.normal(size=shape + (d, d))
    e = e + np.swapaxes(e, -1, -2)
    if trace_free:
        e = e - np.trace(e, axis1=-2, axis2=-1)[..., None, None] * np.eye(d) / d
    return e / np.linalg.norm(e, axis=(-2, -1), keepdims=True)


def _iso4(d):
    i = np.eye(d)
    s = (
        np.einsum("ij,kl->ijkl", i, i)
        + np.einsum("ik,jl->ijkl", i, i)
        + np.einsum("il,jk->ijkl", i, i)
    )
    return s / (d * (d + 2))


def _unchecked(clo, a):
    """A4 without the input checks (for FD steps that leave the unit-trace set)."""
    return clo._assemble(clo._parts(np.asarray(a, dtype=float)))


# ---------------------------------------------------------------------------------------------
# registry and interface
# ---------------------------------------------------------------------------------------------


def test_registry_lists_every_closure_of_the_spec():
    assert list(cl.CLOSURES) == CANONICAL
    assert set(cl.CODE_IDS) <= set(cl.CLOSURES)
    for name in CANONICAL:
        clo = cl.closure(name)
        assert isinstance(clo, cl.Closure)
        assert (clo.name, clo.dim) == (name, 3)
        assert clo.eigen_based == (name in EIGEN_BASED)
        assert clo.normalised == (name not in NOT_NORMALISED)
        assert clo.symmetric == (name not in NOT_SYMMETRIC)


def test_names_are_case_insensitive_and_aliases_resolve():
    assert cl.closure(" ibof ") == cl.closure("IBOF")
    assert cl.closure("hyb1").name == "HYB1"
    with pytest.raises(ValueError, match="'HYBRID' is ambiguous: HYB2 .* HYB1"):
        cl.closure("Hybrid")
    assert cl.closure("ort").name == "ORF"
    assert cl.closure("ORW2").name == "ORW"
    assert cl.closure("lin", dim=2) == cl.closure("LIN", dim=2, h1=1 / 24, h2=1 / 6)


def test_registry_errors_name_the_closure_or_parameter():
    with pytest.raises(ValueError, match="unknown closure 'ORL'"):
        cl.closure("ORL")
    with pytest.raises(ValueError, match="closure name must be a string"):
        cl.closure(3)
    with pytest.raises(ValueError, match="closure IBOF has no parameter 'h1'"):
        cl.closure("IBOF", h1=0.1)
    with pytest.raises(ValueError, match="closure ORF has no parameter 'a_f'"):
        cl.closure("ORF", a_f=1.0)
    with pytest.raises(ValueError, match="closure IBOF is defined only for dim = 3"):
        cl.closure("IBOF", dim=2)
    with pytest.raises(ValueError, match="closure HL2 is defined only for dim = 3"):
        cl.closure("hl2", dim=2)
    with pytest.raises(ValueError, match="dim must be 2 or 3"):
        cl.closure("LIN", dim=4)
    with pytest.raises(ValueError, match="closure LIN: h1 must be a finite number"):
        cl.closure("LIN", h1="0.1")
    with pytest.raises(ValueError, match="closure ORF: gap_tol must be ≥ 0"):
        cl.closure("ORF", gap_tol=-1.0)
    with pytest.raises(ValueError, match="closure VST: fd_step must be > 0"):
        cl.closure("VST", fd_step=0.0)


def test_table_constants_follow_the_dimension():
    assert cl.closure("LIN", dim=3).h1 == 1 / 35 and cl.closure("LIN", dim=3).h2 == 1 / 7
    assert cl.closure("LIN", dim=2).h1 == 1 / 24 and cl.closure("LIN", dim=2).h2 == 1 / 6
    assert (cl.closure("HYB1", dim=3).a_f, cl.closure("HYB1", dim=3).b_f) == (1.5, 0.5)
    assert (cl.closure("HYB1", dim=2).a_f, cl.closure("HYB1", dim=2).b_f) == (2.0, 1.0)


# ---------------------------------------------------------------------------------------------
# exact derivatives
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(("name", "dim"), CASES, ids=_ids(CASES))
def test_derivative_matches_central_differences(name, dim):
    rng = np.random.default_rng(20240611 + dim)
    clo = cl.closure(name, dim=dim)
    a = _states(rng, 40, dim)
    e = _directions(rng, (3, 40), dim)
    a4, da4 = clo.with_derivative(a, e)
    fd = (clo(a + FD_H * e) - clo(a - FD_H * e)) / (2 * FD_H)
    scale = max(1.0, float(np.max(np.abs(fd))))
    assert np.max(np.abs(da4 - fd)) <= FD_REL * scale
    np.testing.assert_array_equal(a4, clo(a))


@pytest.mark.parametrize(("name", "dim"), CASES, ids=_ids(CASES))
def test_derivative_is_exact_for_directions_with_a_trace(name, dim):
    # dA4[E] is the derivative of the closure as a function of all symmetric a.
    rng = np.random.default_rng(7)
    clo = cl.closure(name, dim=dim)
    a = _states(rng, 20, dim)
    e = _directions(rng, (20,), dim, trace_free=False)
    da4 = clo.derivative(a, e)
    fd = (_unchecked(clo, a + FD_H * e) - _unchecked(clo, a - FD_H * e)) / (2 * FD_H)
    assert np.max(np.abs(da4 - fd)) <= FD_REL * max(1.0, float(np.max(np.abs(fd))))


@pytest.mark.parametrize(("name", "dim"), CASES, ids=_ids(CASES))
def test_directions_broadcast_and_batch_equals_loop(name, dim):
    rng = np.random.default_rng(11)
    clo = cl.closure(name, dim=dim)
    a = _states(rng, 6, dim)
    basis = _directions(rng, (4,), dim)
    shared = clo.derivative(a, basis[:, None])  # (4, 1, d, d): the same directions everywhere
    every = np.ascontiguousarray(np.broadcast_to(basis[:, None], (4, 6, dim, dim)))
    full = clo.derivative(a, every)
    assert shared.shape == (4, 6) + (dim,) * 4
    np.testing.assert_allclose(shared, full, rtol=0, atol=EXACT)
    for n in range(6):
        a4_n, da4_n = clo.with_derivative(a[n], basis)  # one point, four directions
        assert da4_n.shape == (4,) + (dim,) * 4
        np.testing.assert_allclose(da4_n, shared[:, n], rtol=0, atol=EXACT)
        np.testing.assert_allclose(a4_n, clo(a)[n], rtol=0, atol=EXACT)
        np.testing.assert_allclose(clo.derivative(a[n], basis[0]), shared[0, n], atol=EXACT)
    grid = clo(a.reshape(2, 3, dim, dim))
    np.testing.assert_allclose(grid.reshape((6,) + (dim,) * 4), clo(a), rtol=0, atol=0)
    assert clo(a[:0]).shape == (0,) + (dim,) * 4


def test_large_batches_are_split_without_changing_results():
    rng = np.random.default_rng(3)
    clo = cl.closure("ORF")
    a = _states(rng, cl._CHUNK + 17, 3)
    e = _directions(rng, (2, 1), 3)
    a4, da4 = clo.with_derivative(a, e)
    tail = slice(cl._CHUNK - 3, None)
    a4_t, da4_t = clo.with_derivative(a[tail], e)
    np.testing.assert_allclose(a4[tail], a4_t, rtol=0, atol=EXACT)
    np.testing.assert_allclose(da4[:, tail], da4_t, rtol=0, atol=EXACT)


# ---------------------------------------------------------------------------------------------
# symmetry, normalisation, objectivity
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(("name", "dim"), CASES, ids=_ids(CASES))
def test_minor_and_major_symmetry(name, dim):
    rng = np.random.default_rng(5)
    clo = cl.closure(name, dim=dim)
    a = _states(rng, 10, dim)
    a4, da4 = clo.with_derivative(a, _directions(rng, (10,), dim))
    for t in (a4, da4):
        for perm in ((1, 0, 2, 3), (0, 1, 3, 2), (2, 3, 0, 1)):
            axes = (0,) + tuple(p + 1 for p in perm)
            np.testing.assert_allclose(np.transpose(t, axes), t, rtol=0, atol=EXACT)


@pytest.mark.parametrize(("name", "dim"), CASES, ids=_ids(CASES))
def test_full_symmetry_where_it_holds(name, dim):
    rng = np.random.default_rng(6)
    clo = cl.closure(name, dim=dim)
    a = _states(rng, 10, dim)
    a4, da4 = clo.with_derivative(a, _directions(rng, (10,), dim))
    worst = 0.0
    for perm in itertools.permutations(range(4)):
        axes = (0,) + tuple(p + 1 for p in perm)
        worst = max(worst, float(np.max(np.abs(np.transpose(a4, axes) - a4))))
        if clo.symmetric:
            np.testing.assert_allclose(np.transpose(da4, axes), da4, rtol=0, atol=EXACT)
    if clo.symmetric:
        assert worst <= EXACT
    else:  # QDR, HYB, SF2, HL1, HL2: a_ij a_kl-type terms are symmetric in pairs only
        assert worst > 1e-3


@pytest.mark.parametrize(("name", "dim"), CASES, ids=_ids(CASES))
def test_contraction(name, dim):
    rng = np.random.default_rng(8)
    clo = cl.closure(name, dim=dim)
    a = _states(rng, 20, dim)
    e = _directions(rng, (20,), dim)
    a4, da4 = clo.with_derivative(a, e)
    trace = np.einsum("...ijkk->...ij", a4)
    dtrace = np.einsum("...ijkk->...ij", da4)
    eye = np.eye(dim)
    if clo.normalised:  # a_ijkk = a_ij (spec §10.1: to 1e-12)
        np.testing.assert_allclose(trace, a, rtol=0, atol=EXACT)
        np.testing.assert_allclose(dtrace, e, rtol=0, atol=EXACT)
        return
    # the documented defects (module docstring): ISO δ/d, HL1 + (2/5)(1 − a:a)δ, HL2 + (2α/3)δ
    q = np.einsum("nij,nij->n", a, a)
    if name == "ISO":
        expected = np.broadcast_to(eye / dim, a.shape)
    elif name == "HL1":
        expected = a + 0.4 * (1.0 - q)[:, None, None] * eye
    else:
        alpha = np.exp(2.0 * (1.0 - 3.0 * q) / (1.0 - q))
        expected = a + (2.0 * alpha / 3.0)[:, None, None] * eye
    np.testing.assert_allclose(trace, expected, rtol=0, atol=EXACT)
    assert np.max(np.abs(trace - a)) > 1e-3


@pytest.mark.parametrize(("name", "dim"), CASES, ids=_ids(CASES))
def test_coordinate_covariance(name, dim):
    # A4(QaQᵀ) = Q⊗Q⊗Q⊗Q : A4(a) and the same for dA4 (spec §10.10): catches index bugs.
    rng = np.random.default_rng(9)
    clo = cl.closure(name, dim=dim)
    a = _states(rng, 10, dim)
    e = _directions(rng, (10,), dim)
    q = _rotations(rng, 10, dim)
    rot2 = lambda x: np.einsum("nip,npq,njq->nij", q, x, q)  # noqa: E731
    rot4 = lambda x: np.einsum("nip,njq,nkr,nls,npqrs->nijkl", q, q, q, q, x)  # noqa: E731
    a4, da4 = clo.with_derivative(a, e)
    b4, db4 = clo.with_derivative(rot2(a), rot2(e))
    np.testing.assert_allclose(b4, rot4(a4), rtol=0, atol=EXACT)
    np.testing.assert_allclose(db4, rot4(da4), rtol=0, atol=1e-10)


# ---------------------------------------------------------------------------------------------
# limits and published values (spec §5, §10.1)
# ---------------------------------------------------------------------------------------------

ISOTROPIC_EXACT = ["ISO", "LIN", "HYB1", "HYB2", "IBOF", "EBF-LIN", "ORS", "NAT1", "NAT2", "WTZ"]


@pytest.mark.parametrize("name", ISOTROPIC_EXACT)
def test_isotropic_limit_is_exact(name):
    clo = cl.closure(name)
    a4 = clo(np.eye(3) / 3)
    # WTZ's coefficients are printed to 10 decimals: its isotropic value is exact to ~3e-11.
    np.testing.assert_allclose(a4, _iso4(3), rtol=0, atol=1e-10 if name == "WTZ" else EXACT)
    assert a4[0, 0, 0, 0] == pytest.approx(1 / 5, abs=1e-10)
    assert a4[0, 0, 1, 1] == pytest.approx(1 / 15, abs=1e-10)


@pytest.mark.parametrize("name", ["ISO", "LIN", "HYB1", "HYB2"])
def test_planar_isotropic_limit_is_exact(name):
    a4 = cl.closure(name, dim=2)(np.eye(2) / 2)
    np.testing.assert_allclose(a4, _iso4(2), rtol=0, atol=EXACT)  # (1/8)(δδ + δδ + δδ)


UNIAXIAL_EXACT = [
    ("QDR", 3), ("HYB1", 3), ("HYB2", 3), ("SF2", 3), ("HL1", 3), ("HL2", 3), ("ORS", 3),
    ("NAT1", 3), ("NAT2", 3), ("EBF-QDR", 3), ("WTZ", 3),
    ("QDR", 2), ("HYB1", 2), ("HYB2", 2), ("SF2", 2),
]  # fmt: skip


@pytest.mark.parametrize(("name", "dim"), UNIAXIAL_EXACT, ids=_ids(UNIAXIAL_EXACT))
def test_uniaxial_limit_is_exact(name, dim):
    clo = cl.closure(name, dim=dim)
    p = np.eye(dim)[0]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the value itself needs no fallback
        a4 = clo(np.outer(p, p))
    # WTZ: Ā(1, 0) = (1, 1e-9, −4e-9) from its 10-decimal coefficients
    tol = 1e-8 if name == "WTZ" else EXACT
    np.testing.assert_allclose(a4, np.einsum("i,j,k,l->ijkl", p, p, p, p), rtol=0, atol=tol)


# spec §5 "order check": Ā at (Λ1, Λ2) = (1, 0) and (1/3, 1/3), printed to four decimals
PUBLISHED = {
    "ORF": ((0.9875, -0.0058, -0.0036), (0.2000, 0.2014, 0.2013)),
    "ORW": ((0.9998, -0.0002, 0.0), (0.1994, 0.2005, 0.2012)),
    "ORW3": ((1.0001, 0.0002, 0.0), None),
    "LAR32": ((1.0, 0.0, -0.0005), None),
    "FFLAR4": ((0.9949, -0.0047, -0.0003), None),
    "LAR4": ((1.0, -0.0001, -0.0001), (0.2002, 0.2031, 0.2041)),
    "VST": ((1.0, 0.0, -0.0001), None),
    "ORS": ((1.0, 0.0, 0.0), (0.2, 0.2, 0.2)),
    "NAT1": ((1.0, 0.0, 0.0), (0.2, 0.2, 0.2)),
    "NAT2": ((1.0, 0.0, 0.0), (0.2, 0.2, 0.2)),
    "WTZ": ((1.0, 0.0, 0.0), (0.2, 0.2, 0.2)),
    "EBF-QDR": ((1.0, 0.0, 0.0), (1 / 9, 1 / 9, 1 / 9)),
    "EBF-LIN": ((27 / 35, -3 / 35, -3 / 35), (0.2, 0.2, 0.2)),
}


@pytest.mark.parametrize("name", sorted(PUBLISHED))
def test_published_principal_values(name):
    clo = cl.closure(name)
    uniaxial, isotropic = PUBLISHED[name]
    np.testing.assert_allclose(clo.principal_values(1.0, 0.0), uniaxial, rtol=0, atol=5e-5)
    if isotropic is None:  # "all give ≈0.2" (spec §5)
        np.testing.assert_allclose(clo.principal_values(1 / 3, 1 / 3), 0.2, rtol=0, atol=5e-4)
    else:
        np.testing.assert_allclose(clo.principal_values(1 / 3, 1 / 3), isotropic, atol=5e-5)


def test_vst_is_evaluated_in_its_printed_order():
    # Read in binomial order the printed VST table gives Ā(1, 0) = (9.58, 2.56, 17.57) (spec §5).
    wrong = cl._bivariate(tables.VST_T.T, tables.binomial_terms(4), np.array(1.0), np.array(0.0))
    np.testing.assert_allclose(wrong[0], (9.58, 2.56, 17.57), rtol=0, atol=5e-3)
    # the code's map pt (binomial row k ← printed row pt[k]) gives the same closure
    binomial = tables.VST_T[np.array(tables.VST_BINOMIAL_ROWS) - 1].T
    rng = np.random.default_rng(2)
    lam = -np.sort(-rng.dirichlet(np.ones(3), size=50), axis=1)
    ours = cl.closure("VST").principal_values(lam[:, 0], lam[:, 1])
    theirs = cl._bivariate(binomial, tables.binomial_terms(4), lam[:, 0], lam[:, 1])[0]
    np.testing.assert_allclose(ours, theirs, rtol=0, atol=EXACT)


def test_ibof_published_values():
    clo = cl.closure("IBOF")
    iso = clo(np.eye(3) / 3)
    assert iso[0, 0, 0, 0] == pytest.approx(0.2000000, abs=5e-8)
    uni = clo(np.diag([1.0, 0.0, 0.0]))
    assert uni[0, 0, 0, 0] == pytest.approx(1.00031, abs=5e-6)  # spec §5 [derived]
    assert uni[1, 1, 1, 1] == pytest.approx(1.17e-4, abs=5e-7)


def test_ibof_coefficients_follow_eq_6_107():
    # β1, β2, β5 from β3, β4, β6 by Eq. 6.107, typed independently here.
    rng = np.random.default_rng(4)
    a = _states(rng, 5, 3)
    beta = cl.closure("IBOF").coefficients(a)
    ii = 0.5 * (1.0 - np.einsum("nij,nij->n", a, a))
    iii = np.linalg.det(a)
    b3, b4, b6 = beta[:, 2], beta[:, 3], beta[:, 5]
    b1 = (3 / 5) * (
        -1 / 7
        + (1 / 5) * b3 * (1 / 7 + (4 / 7) * ii + (8 / 3) * iii)
        - b4 * (1 / 5 - (8 / 15) * ii - (14 / 15) * iii)
        - b6 * (1 / 35 - (24 / 105) * iii - (4 / 35) * ii + (16 / 15) * ii * iii + (8 / 35) * ii**2)
    )
    b2 = (6 / 7) * (
        1
        - (1 / 5) * b3 * (1 + 4 * ii)
        + (7 / 5) * b4 * (1 / 6 - ii)
        - b6 * (-1 / 5 + (2 / 3) * iii + (4 / 5) * ii - (8 / 5) * ii**2)
    )
    b5 = -(4 / 5) * b3 - (7 / 5) * b4 - (6 / 5) * b6 * (1 - (4 / 3) * ii)
    np.testing.assert_allclose(beta[:, [0, 1, 4]], np.stack([b1, b2, b5], axis=1), rtol=1e-12)
    # β3 by Eq. 6.109 in Chung & Kwon's original term order: Table C.1 row k is original row
    # pv[k] (code map pv, spec §5)
    pv = np.array([1, 2, 4, 3, 6, 5, 9, 7, 8, 10, 14, 11, 12, 13, 15, 20, 16, 17, 18, 19, 21]) - 1
    original = np.empty(21)
    original[pv] = tables.IBOF_T[:, 0]
    powers = [
        (0, 0), (1, 0), (2, 0), (0, 1), (0, 2), (1, 1), (2, 1), (1, 2), (3, 0), (0, 3), (3, 1),
        (2, 2), (1, 3), (4, 0), (0, 4), (4, 1), (3, 2), (2, 3), (1, 4), (5, 0), (0, 5),
    ]  # fmt: skip
    b3_original = sum(c * ii**p * iii**q for c, (p, q) in zip(original, powers, strict=True))
    np.testing.assert_allclose(b3, b3_original, rtol=1e-10)


def test_general_linear_orthotropic_closure_is_lin():
    # The principal components of LIN are the C.2.1.1 general linear table: same tensor, and the
    # same derivative for trace-free E — an independent check of the orthotropic machinery.
    rng = np.random.default_rng(10)
    a = _states(rng, 20, 3)
    e = _directions(rng, (2, 20), 3)
    lin = cl.closure("LIN").with_derivative(a, e)
    ebf = cl.closure("EBF-LIN").with_derivative(a, e)
    np.testing.assert_allclose(ebf[0], lin[0], rtol=0, atol=EXACT)
    np.testing.assert_allclose(ebf[1], lin[1], rtol=0, atol=1e-10)


def test_hybrid_interpolates_between_lin_and_qdr():
    rng = np.random.default_rng(12)
    a = _states(rng, 8, 3)
    q = np.einsum("nij,nij->n", a, a)
    f = 1.5 * q - 0.5
    lin, qdr = cl.closure("LIN")(a), cl.closure("QDR")(a)
    mix = f[:, None, None, None, None] * qdr + (1 - f)[:, None, None, None, None] * lin
    np.testing.assert_allclose(cl.closure("HYB1")(a), mix, rtol=0, atol=EXACT)
    f2 = 1.0 - 27.0 * np.linalg.det(a)
    mix2 = f2[:, None, None, None, None] * qdr + (1 - f2)[:, None, None, None, None] * lin
    np.testing.assert_allclose(cl.closure("HYB2")(a), mix2, rtol=0, atol=EXACT)


@pytest.mark.parametrize("name", ["QDR", "SF2"])
def test_planar_closure_is_the_in_plane_block_of_the_3d_one(name):
    # QDR and SF2 have no dimensional constant: at a planar state (a_i3 = 0) the 2-D closure is
    # the in-plane block of the 3-D one, derivative included.
    rng = np.random.default_rng(13)
    a2 = _states(rng, 10, 2)
    e2 = _directions(rng, (10,), 2)
    a3 = np.zeros((10, 3, 3))
    e3 = np.zeros((10, 3, 3))
    a3[:, :2, :2], e3[:, :2, :2] = a2, e2
    f2 = cl.closure(name, dim=2).with_derivative(a2, e2)
    f3 = cl.closure(name, dim=3).with_derivative(a3, e3)
    block = (slice(None),) + (slice(0, 2),) * 4
    np.testing.assert_allclose(f3[0][block], f2[0], rtol=0, atol=EXACT)
    np.testing.assert_allclose(f3[1][block], f2[1], rtol=0, atol=EXACT)


def test_planar_lin_and_hybrid_at_planar_limits():
    lin = cl.closure("LIN", dim=2)
    np.testing.assert_allclose(lin(np.eye(2) / 2), cl.closure("ISO", dim=2)(np.eye(2) / 2))
    theta = 0.3
    p = np.array([np.cos(theta), np.sin(theta)])
    uni = np.einsum("i,j,k,l->ijkl", p, p, p, p)
    for name in ("HYB1", "HYB2"):
        np.testing.assert_allclose(cl.closure(name, dim=2)(np.outer(p, p)), uni, atol=EXACT)


# ---------------------------------------------------------------------------------------------
# repeated eigenvalues (spec §4)
# ---------------------------------------------------------------------------------------------

DEGENERATE = np.array(
    [
        np.diag([0.4, 0.4, 0.2]),  # Table 6.16 guess
        np.eye(3) / 3,  # isotropic
        np.diag([1.0, 0.0, 0.0]),  # exactly uniaxial
        np.diag([0.6, 0.2, 0.2]),
    ]
)


@pytest.mark.parametrize("name", EIGEN_BASED)
def test_repeated_eigenvalues_fall_back_to_flagged_finite_differences(name):
    clo = cl.closure(name)
    rng = np.random.default_rng(14)
    regular = _states(rng, 2, 3)
    a = np.concatenate([regular[:1], DEGENERATE, regular[1:]])
    e = _directions(rng, (3, 1), 3)
    info = clo.derivative_info(a, e)
    assert info.fallback.tolist() == [False, True, True, True, True, False]
    assert np.all(np.isfinite(info.a4)) and np.all(np.isfinite(info.da4))
    # flagged points carry the spec's central difference with h = fd_step / max|E|
    h = cl.FD_STEP / np.max(np.abs(e), axis=(-2, -1))  # (3, 1)
    step = h[..., None, None] * e
    fd = _unchecked(clo, a + step) - _unchecked(clo, a - step)
    fd /= 2 * h[..., None, None, None, None]
    # same formula, summed in another order: agreement to rounding of |A4|/h ~ 1e6 ε
    np.testing.assert_allclose(info.da4[:, 1:5], fd[:, 1:5], rtol=1e-8, atol=1e-8)
    # the others keep the analytic derivative
    np.testing.assert_allclose(info.da4[:, [0, 5]], clo.derivative(a[[0, 5]], e), atol=EXACT)
    with pytest.warns(cl.DegenerateSpectrumWarning, match=f"closure {name}: 4 of 6 points"):
        a4, da4 = clo.with_derivative(a, e)
    np.testing.assert_array_equal(da4, info.da4)
    with pytest.warns(cl.DegenerateSpectrumWarning, match="finite differences"):
        clo.derivative(DEGENERATE[0], e[0, 0])


@pytest.mark.parametrize("name", [n for n in CANONICAL if n not in EIGEN_BASED])
def test_closures_without_eigenvectors_are_smooth_at_repeated_eigenvalues(name):
    clo = cl.closure(name)
    rng = np.random.default_rng(15)
    e = _directions(rng, (2, 1), 3)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        info = clo.derivative_info(DEGENERATE, e)
        a4, da4 = clo.with_derivative(DEGENERATE, e)
    assert not info.fallback.any()
    assert np.all(np.isfinite(a4)) and np.all(np.isfinite(da4))
    # HL2 is defined for a:a ≤ 1 only, so no central difference exists at the uniaxial state
    keep = [0, 1, 3] if name == "HL2" else [0, 1, 2, 3]
    a, e = DEGENERATE[keep], e
    fd = (_unchecked(clo, a + FD_H * e) - _unchecked(clo, a - FD_H * e)) / (2 * FD_H)
    assert np.max(np.abs(da4[:, keep] - fd)) <= FD_REL * max(1.0, float(np.max(np.abs(fd))))


def test_nearly_repeated_eigenvalues_stay_analytic():
    clo = cl.closure("ORS", gap_tol=1e-9)
    q = _rotations(np.random.default_rng(16), 1, 3)[0]
    a = q @ np.diag([0.45, 0.45 - 1e-7, 0.1 + 1e-7]) @ q.T
    e = _directions(np.random.default_rng(17), (1,), 3)[0]
    info = clo.derivative_info(a, e)
    assert not info.fallback
    assert np.all(np.isfinite(info.da4))
    # ORS is transversely isotropic at Λ1 = Λ2, so its derivative stays O(1) there
    assert np.max(np.abs(info.da4)) < 10.0
    coarse = cl.closure("ORS", gap_tol=1e-3).derivative_info(a, e)
    assert coarse.fallback


# ---------------------------------------------------------------------------------------------
# input checks
# ---------------------------------------------------------------------------------------------


def test_bad_inputs_raise_naming_the_argument():
    clo = cl.closure("IBOF")
    a = np.diag([0.5, 0.3, 0.2])
    with pytest.raises(ValueError, match=r"a must have shape \(\.\.\., 3, 3\)"):
        clo(np.eye(2) / 2)
    with pytest.raises(ValueError, match="a must be symmetric"):
        clo(a + np.triu(np.full((3, 3), 1e-6), 1))
    with pytest.raises(ValueError, match="a must have unit trace"):
        clo(2.0 * a)
    with pytest.raises(ValueError, match="a must be finite"):
        clo(np.where(np.eye(3) > 0, np.nan, 0.0))
    with pytest.raises(ValueError, match=r"E must have shape \(\.\.\., 3, 3\)"):
        clo.derivative(a, np.zeros(3))
    with pytest.raises(ValueError, match="E must be symmetric"):
        clo.derivative(a, np.triu(np.ones((3, 3))))
    with pytest.raises(ValueError, match="does not broadcast"):
        clo.derivative(np.stack([a, a, a]), np.zeros((2, 3, 3)))
    with pytest.raises(ValueError, match="E must be finite"):
        clo.derivative(a, np.full((3, 3), np.inf))


def test_hl2_refuses_states_where_alpha_overflows():
    clo = cl.closure("HL2")
    with pytest.raises(ValueError, match="closure HL2 needs a:a ≤ 1"):
        clo(np.diag([1.2, -0.1, -0.1]))  # non-physical: a:a = 1.46
    assert np.all(np.isfinite(clo(np.diag([0.999, 0.001, 0.0]))))


def test_rational_closure_refuses_its_pole():
    # LAR32's Q3 vanishes inside the physical triangle near the uniaxial corner (Λ3 = 0 edge)
    clo = cl.closure("LAR32")
    q3 = lambda x: cl._bivariate(  # noqa: E731
        tables.LAR32_DEN_T.T, tables.binomial_terms(2), np.array(x), np.array(1.0 - x)
    )[0][2]
    root = brentq(q3, 0.99, 0.9999, xtol=1e-15)
    assert root == pytest.approx(0.99694, abs=1e-5)
    with pytest.raises(ValueError, match="closure LAR32: denominator"):
        clo(np.diag([root, 1.0 - root, 0.0]))
    assert np.all(np.isfinite(clo(np.diag([0.9, 0.1, 0.0]))))


# ---------------------------------------------------------------------------------------------
# eigen.py (spec §4, App. C.1)
# ---------------------------------------------------------------------------------------------


def _nelson(a, lam_k, phi_k, e):
    """Nelson's method (Eqs. C.17–C.19, K = a, M = I) with m = argmax|φ_k| (spec §4)."""
    d = a.shape[-1]
    m = int(np.argmax(np.abs(phi_k)))
    dlam = phi_k @ e @ phi_k
    sp = a - lam_k * np.eye(d)
    sp[m, :] = 0.0
    sp[:, m] = 0.0
    sp[m, m] = 1.0
    dqp = -(e - dlam * np.eye(d)) @ phi_k
    dqp[m] = 0.0
    v = np.linalg.solve(sp, dqp)
    return v - (phi_k @ v) * phi_k


@pytest.mark.parametrize("dim", [3, 2])
def test_eigen_derivatives_match_finite_differences_and_nelson(dim):
    rng = np.random.default_rng(18 + dim)
    a = _states(rng, 25, dim)
    e = _directions(rng, (25,), dim)
    lam, phi = eigen.sorted_eigh(a)
    assert np.all(np.diff(lam, axis=-1) <= 0.0)
    np.testing.assert_allclose(np.einsum("nik,nk,njk->nij", phi, lam, phi), a, atol=EXACT)
    der = eigen.eigen_derivatives(lam, phi, e)
    assert not der.degenerate.any()
    lp, pp = eigen.sorted_eigh(a + FD_H * e)
    lm, pm = eigen.sorted_eigh(a - FD_H * e)
    pp = pp * np.sign(np.einsum("nik,nik->nk", pp, phi))[:, None, :]  # align signs with φ
    pm = pm * np.sign(np.einsum("nik,nik->nk", pm, phi))[:, None, :]
    np.testing.assert_allclose(der.dlam, (lp - lm) / (2 * FD_H), rtol=0, atol=1e-8)
    np.testing.assert_allclose(der.dphi, (pp - pm) / (2 * FD_H), rtol=0, atol=1e-7)
    np.testing.assert_allclose(der.dphi, np.matmul(phi, der.omega), atol=EXACT)
    # the transposed order Ω_kl (spec §3) is wrong: it fails the same check
    wrong = np.matmul(phi, np.swapaxes(der.omega, -1, -2))
    assert np.max(np.abs(wrong - (pp - pm) / (2 * FD_H))) > 1e-2
    for n in range(5):
        for k in range(dim):
            ref = _nelson(a[n], lam[n, k], phi[n, :, k], e[n])
            np.testing.assert_allclose(der.dphi[n, :, k], ref, rtol=0, atol=1e-10)


def test_eigen_derivatives_flag_degenerate_pairs_without_nan():
    lam, phi = eigen.sorted_eigh(DEGENERATE)
    e = _directions(np.random.default_rng(19), (3, 1), 3)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        der = eigen.eigen_derivatives(lam, phi, e)
    assert der.degenerate.tolist() == [True, True, True, True]
    assert all(np.all(np.isfinite(x)) for x in der[:3])
    np.testing.assert_array_equal(der.omega[:, 0, 0, 1], 0.0)  # the (0.4, 0.4) pair of point 0
    np.testing.assert_array_equal(der.omega[:, 0, 1, 0], 0.0)
    np.testing.assert_allclose(eigen.eigenvalue_gap(lam), [0.0, 0.0, 0.0, 0.0], atol=EXACT)
    inv, flag = eigen.inverse_gaps(np.array([0.5, 0.3, 0.2]))
    assert not flag
    np.testing.assert_allclose(inv[0, 1], 1.0 / (0.3 - 0.5))
    assert inv[1, 0] == pytest.approx(1.0 / (0.5 - 0.3))
    assert np.all(np.diag(inv) == 0.0)


def test_eigen_inputs_are_checked():
    with pytest.raises(ValueError, match=r"a must have shape \(\.\.\., d, d\)"):
        eigen.sorted_eigh(np.zeros((3, 2)))
    with pytest.raises(ValueError, match="gap_tol must be ≥ 0"):
        eigen.inverse_gaps(np.array([0.5, 0.3, 0.2]), gap_tol=-1.0)
    lam, phi = eigen.sorted_eigh(np.diag([0.5, 0.3, 0.2]))
    with pytest.raises(ValueError, match="share the dimension"):
        eigen.eigen_derivatives(lam, phi, np.zeros((2, 2)))

