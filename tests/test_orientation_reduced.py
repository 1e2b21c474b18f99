# SPDX-License-Identifier: MIT
"""The fast paths of the Newton steady state (spec 06 §1, §3, §6): contracted closure derivatives,
the reduced FT system and the vectorised LU.

Each fast path is an exact rearrangement of an existing, separately tested computation, so it is
compared with that computation to rounding:

* ``Closure.contract`` against the full ``A4`` and ``dA4[E]`` contracted with Z: relative 1e-12
  (sums of O(10) terms of O(1) entries; the orthotropic closures carry 1/gap ≤ 20 factors, which
  the observed differences, ≤ 4e-14, leave far below this);
* ``ReducedFT`` against ``model.rate``/``model.linearise``: relative 1e-12, and its J against
  central differences of its own R: relative 1e-6 (the issue's bound; truncation ~h² and
  round-off ~ε/h with h = 1e-6 are both ≲1e-9);
* ``batched_solve`` against LAPACK: error ≤ 1e-13·cond (backward-stable elimination);
* ``steady_state`` with and without the reduced system: the same status, iterations and roots to
  1e-12 (identical arithmetic up to the order of summation);
* the component-wise rows of ``A4:Z`` and ``dA4[E_s]:Z`` (closures in ``(δ, a, a²)``) against
  ``Closure.contract``: relative 1e-12, for any block size;
* the closed-form eigenvalues against LAPACK: 1e-12 (``O(ε p/gap)`` with the relative gap ≥ 1e-3
  there, LAPACK itself below it); the closed-form eigenvectors reconstruct a to 1e-12;
* the RSC system with one shared eigen-decomposition: bit-identical to the closure's own.
"""

import numpy as np
import pytest

from fenicsvoid.orientation import _abasis, eigen, models, newton
from fenicsvoid.orientation import closures as cl
from fenicsvoid.orientation.reduced import ReducedFT, ReducedRSC

REL = 1e-12
FD_REL = 1e-6

CANONICAL = list(cl.CLOSURES)
PLANAR = ["ISO", "LIN", "QDR", "HYB1", "HYB2", "SF2"]
CASES = [(name, 3) for name in CANONICAL] + [(name, 2) for name in PLANAR]


def _states(rng, n, d, min_gap=0.05):
    lam = np.empty((0, d))
    while len(lam) < n:
        trial = -np.sort(-rng.dirichlet(np.ones(d), size=4 * n), axis=1)
        ok = (np.min(-np.diff(trial, axis=1), axis=1) >= min_gap) & (trial[:, -1] >= 0.02)
        lam = np.concatenate([lam, trial[ok]])[:n]
    q, _ = np.linalg.qr(rng.normal(size=(n, d, d)))
    a = np.einsum("nij,nj,nkj->nik", q, lam, q)
    return 0.5 * (a + np.swapaxes(a, -1, -2))


def _sym(rng, shape, d):
    x = rng.normal(size=(*shape, d, d))
    return x + np.swapaxes(x, -1, -2)


def _traceless_flows(rng, n, d):
    L = rng.normal(size=(n, d, d))
    return L - np.trace(L, axis1=1, axis2=2)[:, None, None] * np.eye(d) / d


def _rel(x, ref):
    return np.abs(x - ref).max() / max(np.abs(ref).max(), 1.0)


@pytest.mark.parametrize(("name", "dim"), CASES, ids=[f"{n}-{d}d" for n, d in CASES])
def test_contract_equals_the_contracted_full_derivative(name, dim):
    rng = np.random.default_rng(11)
    clo = cl.closure(name, dim=dim)
    n = 40
    a = _states(rng, n, dim)
    Z = _sym(rng, (n,), dim)
    E = _sym(rng, (4, n), dim)
    Es = _sym(rng, (3,), dim)
    A4, dA4 = clo.with_derivative(a, E)
    _, dA4s = clo.with_derivative(a, Es[:, None])
    ref = np.einsum("nijkl,nkl->nij", A4, Z)
    per_point = clo.contract(a, Z, E)
    shared = clo.contract(a, Z, Es)
    assert _rel(per_point.az, ref) < REL and _rel(shared.az, ref) < REL
    assert _rel(per_point.daz, np.einsum("snijkl,nkl->snij", dA4, Z)) < REL
    assert _rel(shared.daz, np.einsum("snijkl,nkl->snij", dA4s, Z)) < REL
    assert not per_point.fallback.any() and not shared.fallback.any()
    # a shared Z and no directions
    only = clo.contract(a, Z[0])
    assert only.daz is None
    assert _rel(only.az, np.einsum("nijkl,kl->nij", A4, Z[0])) < REL


@pytest.mark.parametrize("name", ["ORF", "NAT1", "VST"])
def test_contract_falls_back_where_the_full_derivative_does(name):
    """At repeated eigenvalues both paths use central differences and flag the same points."""
    rng = np.random.default_rng(5)
    clo = cl.closure(name)
    a = _states(rng, 6, 3)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    a[2] = q @ np.diag([0.5, 0.25, 0.25]) @ q.T  # Λ2 = Λ3
    a[4] = q @ np.diag([0.4, 0.4, 0.2]) @ q.T  # Λ1 = Λ2
    D = _sym(rng, (), 3)
    E = newton.basis(3)
    info = clo.derivative_info(a, E[:, None])
    out = clo.contract(a, D, E)
    np.testing.assert_array_equal(out.fallback, info.fallback)
    assert out.fallback.tolist() == [False, False, True, False, True, False]
    ref = np.einsum("snijkl,kl->snij", info.da4, D)
    # the FD surrogates agree to their own truncation/round-off (~1e-9 of O(1) values); the
    # analytic points to rounding
    ok = ~out.fallback
    assert _rel(out.daz[:, ok], ref[:, ok]) < REL
    assert np.all(np.isfinite(out.daz))
    assert _rel(out.daz[:, ~ok], ref[:, ~ok]) < 1e-6


def test_contract_checks_its_inputs():
    clo = cl.closure("IBOF")
    a = np.eye(3)[None] / 3
    with pytest.raises(ValueError, match="Z must have shape"):
        clo.contract(a, np.zeros((2, 3, 3)))
    with pytest.raises(ValueError, match="E must have shape"):
        clo.contract(a, np.zeros((3, 3)), np.zeros((2, 4, 3, 3)))
    with pytest.raises(ValueError, match="symmetric"):
        clo.contract(a, np.zeros((3, 3)), np.triu(np.ones((3, 3)))[None])
    with pytest.raises(ValueError, match="unit trace"):
        clo.contract(np.eye(3)[None], np.zeros((3, 3)))


MODELS = [("FT", {"C_I": 0.03}), ("SRF", {"C_I": 0.02, "k": 0.3}), ("Jeffery", {})]
REDUCED_CASES = [(m, p, c, 3) for m, p in MODELS for c in ("IBOF", "ORF", "HYB2", "HL2", "VST",
                                                             "LIN")]
REDUCED_CASES += [(m, p, c, 2) for m, p in MODELS for c in ("HYB1", "QDR")]


@pytest.mark.parametrize(("mname", "params", "cname", "dim"), REDUCED_CASES,
                         ids=[f"{m}-{c}-{d}d" for m, _, c, d in REDUCED_CASES])
def test_reduced_system_equals_the_model_and_central_differences(mname, params, cname, dim):
    rng = np.random.default_rng(3)
    n = 30
    model = models.model(mname, cl.closure(cname, dim=dim), shape_factor=0.9, dim=dim, **params)
    a = _states(rng, n, dim)
    L = _traceless_flows(rng, n, dim)
    x = newton.to_unknowns(a)
    system = ReducedFT.build(model, L)
    R, J, fallback = system.linearise(x)
    lin = model.linearise(a, L, newton.basis(dim))
    assert _rel(R, newton.to_unknowns(lin.rate)) < REL
    assert _rel(J, np.moveaxis(newton.to_unknowns(lin.derivative), 0, -1)) < REL
    assert _rel(system.residual(x), R) < REL
    np.testing.assert_array_equal(fallback, lin.fallback)
    # the exact J against central differences of R with h = 1e-6 (as the model tests; the
    # relative step of spec 06 §10 can be 1e-9, where round-off ε|R|/h alone reaches 1e-7)
    h = 1e-6
    for s in range(x.shape[1]):
        step = np.zeros_like(x)
        step[:, s] = h
        fd = (system.residual(x + step) - system.residual(x - step)) / (2 * h)
        err = np.linalg.norm(J[:, :, s] - fd, axis=1) / np.maximum(np.linalg.norm(fd, axis=1), 1)
        assert err.max() < FD_REL
    # a shared flow and subsets
    one = ReducedFT.build(model, L[0])
    R1, J1, _ = one.linearise(x[:5])
    lin1 = model.linearise(a[:5], L[0], newton.basis(dim))
    assert _rel(J1, np.moveaxis(newton.to_unknowns(lin1.derivative), 0, -1)) < REL
    assert _rel(system.take(np.arange(3, 7)).residual(x[3:7]), R[3:7]) < REL


@pytest.mark.parametrize("cname", ["IBOF", "ORF", "NAT1", "HYB2"])
def test_reduced_rsc_equals_the_model_and_central_differences(cname):
    rng = np.random.default_rng(4)
    n = 30
    model = models.model("RSC", cl.closure(cname), shape_factor=0.9, C_I=0.02, k=0.2)
    a = _states(rng, n, 3)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    a[3] = q @ np.diag([0.5, 0.25, 0.25]) @ q.T  # repeated eigenvalues: flagged FD column
    L = _traceless_flows(rng, n, 3)
    x = newton.to_unknowns(a)
    system = ReducedFT.build(model, L)
    assert isinstance(system, ReducedRSC)
    R, J, fallback = system.linearise(x)
    lin = model.linearise(a, L, newton.basis(3))
    J_model = np.moveaxis(newton.to_unknowns(lin.derivative), 0, -1)
    np.testing.assert_array_equal(fallback, lin.fallback)
    assert fallback.tolist() == [i == 3 for i in range(n)]
    ok = ~fallback
    assert _rel(R[ok], newton.to_unknowns(lin.rate)[ok]) < REL
    assert _rel(system.residual(x), R) < REL
    assert _rel(J[ok], J_model[ok]) < REL
    # At Λ2 = Λ3 the RSC rate itself depends on which eigenvectors eigh returns inside the
    # degenerate plane (M4:X = Σ φ_iφ_i(φ_i·X·φ_i) is not invariant there), and that choice
    # depends on the rounding of a (a33 = 1 − a11 − a22 here): R and the flagged FD columns are
    # only required to be finite there.
    assert np.all(np.isfinite(R[~ok])) and np.all(np.isfinite(J[~ok]))
    h = 1e-6
    for s in range(5):
        step = np.zeros_like(x)
        step[:, s] = h
        fd = (system.residual(x + step) - system.residual(x - step)) / (2 * h)
        err = np.linalg.norm(J[ok, :, s] - fd[ok], axis=1) / np.maximum(
            np.linalg.norm(fd[ok], axis=1), 1)
        assert err.max() < FD_REL


def test_reduced_system_is_only_built_for_the_ft_family_and_rsc():
    clo = cl.closure("IBOF")
    L = np.zeros((3, 3))
    assert ReducedFT.build(models.model("FT-RPR", clo, C_I=0.01, alpha_R=0.9), L) is None
    assert ReducedFT.build(models.model("iARD", clo, C_I=0.01), L) is None
    assert ReducedFT.build(models.model("SRF", clo, C_I=0.01, k=0.5), L) is not None


@pytest.mark.parametrize(("cname", "mname", "params"), [
    ("IBOF", "FT", {"C_I": 0.01}), ("ORF", "SRF", {"C_I": 0.01, "k": 0.1}),
    ("HL2", "FT", {"C_I": 0.01}), ("ORF", "RSC", {"C_I": 0.01, "k": 0.1}),
])
def test_steady_state_is_the_same_with_and_without_the_reduced_system(cname, mname, params):
    model = models.model(mname, cl.closure(cname), **params)
    n = 60
    L = np.zeros((n, 3, 3))
    L[:, 0, 1] = 1.0
    eps = np.linspace(0.0, 0.1, n)
    L[:, 0, 0], L[:, 1, 1] = -eps, eps
    fast = newton.steady_state(model, L, chunk=25)
    slow = newton.steady_state(model, L, chunk=25, reduced=False)
    np.testing.assert_array_equal(fast.status, slow.status)
    np.testing.assert_array_equal(fast.iterations, slow.iterations)
    np.testing.assert_array_equal(fast.guess, slow.guess)
    assert np.abs(fast.a - slow.a).max() < REL
    assert fast.all_converged
    # history rows: one per iteration actually used (plus the initial residual)
    assert fast.residual_history.shape == (int(fast.iterations.max()) + 1, n)
    assert np.all(np.isfinite(fast.residual_history[0]))


@pytest.mark.parametrize("n", [5, 2, 1])
def test_batched_solve_equals_lapack_and_gives_the_determinant(n):
    rng = np.random.default_rng(7)
    A = rng.normal(size=(400, n, n))
    b = rng.normal(size=(400, n))
    A[:3] = np.triu(A[:3])[:, ::-1]  # rows in the wrong order: every step needs a swap
    x, det = newton.batched_solve(A, b)
    ref = np.linalg.solve(A, b[..., None])[..., 0]
    cond = np.linalg.cond(A)
    err = np.linalg.norm(x - ref, axis=1) / np.linalg.norm(ref, axis=1)
    assert np.all(err <= 1e-13 * cond)
    np.testing.assert_allclose(det, np.linalg.det(A), rtol=1e-12, atol=0)


def test_batched_solve_reports_singular_systems_by_a_zero_determinant():
    A = np.array([[[1.0, 2.0], [2.0, 4.0]], [[0.0, 0.0], [0.0, 1.0]], [[2.0, 0.0], [0.0, 4.0]]])
    x, det = newton.batched_solve(A, np.ones((3, 2)))
    assert det[0] == 0.0 and det[1] == 0.0 and det[2] == 8.0
    np.testing.assert_allclose(x[2], [0.5, 0.25], rtol=0, atol=1e-15)
    assert not np.all(np.isfinite(x[0])) and not np.all(np.isfinite(x[1]))


A_BASIS = [(n, 3) for n in CANONICAL if getattr(cl.closure(n), "_a_basis", False)] + [
    (n, 2) for n in PLANAR]


@pytest.mark.parametrize(("name", "dim"), A_BASIS, ids=[f"{n}-{d}d" for n, d in A_BASIS])
def test_component_rows_equal_the_contraction(name, dim, monkeypatch):
    rng = np.random.default_rng(12)
    clo = cl.closure(name, dim=dim)
    assert _abasis.supports(clo)
    n = 50
    a = _states(rng, n, dim)
    Z = _sym(rng, (n,), dim)
    Z[:, 0, -1] = Z[:, -1, 0] = 0.25  # an entry shared by every point is folded as a constant
    E = newton.basis(dim)
    i, j = newton._indices(dim)
    rows = tuple(zip(i, j, strict=True))
    x = newton.to_unknowns(a)
    for Zc in (Z, Z[0]):
        ref = clo.contract(a, Zc, E)
        for block in (16, _abasis.BLOCK):  # results do not depend on the block size
            monkeypatch.setattr(_abasis, "BLOCK", block)
            az, daz = _abasis.contract_rows(clo, x, Zc, E, rows, True)
            assert _rel(az, ref.az[:, i, j]) < REL
            assert _rel(daz, np.moveaxis(ref.daz[:, :, i, j], 0, -1)) < REL
            only, none = _abasis.contract_rows(clo, x, Zc, E, rows, False)
            assert none is None
            assert _rel(only, az) < REL
    with pytest.raises(ValueError, match="finite"):
        _abasis.contract_rows(clo, np.full_like(x, np.nan), Z, E, rows, True)
    assert not _abasis.supports(cl.closure("ORF"))


def test_closed_form_eigenvalues_and_vectors_equal_lapack():
    rng = np.random.default_rng(13)
    a = _states(rng, 400, 3, min_gap=0.0)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    for k, lam in enumerate(([0.8, 0.1, 0.1], [0.45, 0.45, 0.1], [1.0, 0.0, 0.0],
                             [1 / 3, 1 / 3, 1 / 3], [0.5, 0.5 - 1e-9, 1e-9])):
        a[k] = q @ np.diag(lam) @ q.T
    ref = np.linalg.eigvalsh(a)[:, ::-1]
    lam = eigen.fast_eigvalsh(a)
    assert np.abs(lam - ref).max() < 1e-12
    lam2, phi = eigen.fast_eigh(a)
    assert np.abs(lam2 - ref).max() < 1e-12
    assert np.abs(np.einsum("nik,nk,njk->nij", phi, lam2, phi) - a).max() < 1e-12
    assert np.abs(np.einsum("nki,nkj->nij", phi, phi) - np.eye(3)).max() < 1e-12
    # repeated eigenvalues: LAPACK's eigenvectors, as eigen.sorted_eigh
    _, phi_ref = eigen.sorted_eigh(a[:5])
    np.testing.assert_array_equal(phi[:5], phi_ref)
    a2 = _states(rng, 50, 2, min_gap=0.0)
    assert np.abs(eigen.fast_eigvalsh(a2) - np.linalg.eigvalsh(a2)[:, ::-1]).max() < 1e-15


@pytest.mark.parametrize("cname", ["ORF", "VST", "IBOF"])
def test_rsc_shares_one_eigen_decomposition_bit_for_bit(cname):
    rng = np.random.default_rng(14)
    clo = cl.closure(cname)
    a = _states(rng, 30, 3)
    D = _sym(rng, (30,), 3)
    E = newton.basis(3)
    own = clo.contract(a, D, E)
    shared = clo.contract(a, D, E, eig=eigen.sorted_eigh(a))
    np.testing.assert_array_equal(own.az, shared.az)
    np.testing.assert_array_equal(own.daz, shared.daz)
