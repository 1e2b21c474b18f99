# SPDX-License-Identifier: MIT
"""Orientation models (spec 06 §2): exact directional derivatives, identities and reductions."""

import math
import zlib

import numpy as np
import pytest

from fenicsvoid.orientation import models
from fenicsvoid.orientation.newton import basis

try:  # the closure registry (spec 06 §3); the private closures below always run
    from fenicsvoid.orientation import closures as _closures
    REGISTRY = sorted(_closures.CLOSURES)
except ImportError:  # pragma: no cover - closures not available
    _closures, REGISTRY = None, []


# ----------------------------------------------------------------- private reference closures


def _outer(x, y):
    return np.einsum("...ij,...kl->...ijkl", x, y)


class _Quadratic:
    """QDR (Eq. 6.69/6.70), written independently of the library's closures."""

    name = "QDR*"

    def __init__(self, dim=3):
        self.dim = dim

    def __call__(self, a):
        return _outer(a, a)

    def derivative(self, a, E):
        return _outer(E, a) + _outer(a, E)

    def with_derivative(self, a, E):
        return self(a), self.derivative(a, E)


class _Linear:
    """LIN (Eq. 6.71, Table 6.1)."""

    name = "LIN*"

    def __init__(self, dim=3):
        self.dim = dim
        self.h1, self.h2 = (1 / 35, 1 / 7) if dim == 3 else (1 / 24, 1 / 6)

    def _sym(self, x):
        d = np.eye(self.dim)
        return (np.einsum("...ij,kl->...ijkl", x, d) + np.einsum("...ik,jl->...ijkl", x, d)
                + np.einsum("...il,jk->...ijkl", x, d) + np.einsum("ij,...kl->...ijkl", d, x)
                + np.einsum("ik,...jl->...ijkl", d, x) + np.einsum("il,...jk->...ijkl", d, x))

    def __call__(self, a):
        d = np.eye(self.dim)
        iso = (np.einsum("ij,kl->ijkl", d, d) + np.einsum("ik,jl->ijkl", d, d)
               + np.einsum("il,jk->ijkl", d, d))
        return -self.h1 * iso + self.h2 * self._sym(a)

    def derivative(self, a, E):
        return self.h2 * self._sym(E)

    def with_derivative(self, a, E):
        return self(a), self.derivative(a, E)


class _Hybrid:
    """HYB1 (Eqs. 6.73–6.77, Table 6.2): f·QDR + (1 − f)·LIN, f = a_f a:a − b_f."""

    name = "HYB1*"

    def __init__(self, dim=3):
        self.dim = dim
        self.q, self.lin = _Quadratic(dim), _Linear(dim)
        self.af, self.bf = (1.5, 0.5) if dim == 3 else (2.0, 1.0)

    def __call__(self, a):
        f = (self.af * np.einsum("...ij,...ij->...", a, a) - self.bf)[..., None, None, None, None]
        return f * self.q(a) + (1 - f) * self.lin(a)

    def with_derivative(self, a, E):
        f = (self.af * np.einsum("...ij,...ij->...", a, a) - self.bf)[..., None, None, None, None]
        df = (2 * self.af * np.einsum("...ij,...ij->...", a, E))[..., None, None, None, None]
        Q, Lin = self.q(a), self.lin(a)
        dA = f * self.q.derivative(a, E) + (1 - f) * self.lin.derivative(a, E) + df * (Q - Lin)
        return f * Q + (1 - f) * Lin, dA

    def derivative(self, a, E):
        return self.with_derivative(a, E)[1]


PRIVATE = {"QDR*": _Quadratic, "LIN*": _Linear, "HYB1*": _Hybrid}


def make_closure(name, dim=3):
    if name in PRIVATE:
        return PRIVATE[name](dim)
    return _closures.closure(name, dim=dim)


def planar_registry():
    out = []
    for name in REGISTRY:
        try:
            _closures.closure(name, dim=2)
        except (ValueError, NotImplementedError, TypeError):
            continue
        out.append(name)
    return out


# ----------------------------------------------------------------- parameters of every model

# Table 6.7 / §8 values where published, otherwise values of the same magnitude.
PARAMS3 = {
    "Jeffery": {},
    "FT": {"C_I": 0.0311},
    "SRF": {"C_I": 0.01, "k": 0.1},
    "RSC": {"C_I": 0.01, "k": 0.1},
    "PT": {"b": (1.924e-4, 58.39e-4, 400e-4, 0.1168e-4, 0.5e-4)},
    "iARD": {"C_I": 0.0562, "C_M": 0.9977},
    "pARD": {"C_I": 0.0169, "Omega": 0.9868},
    "WPT": {"C_I": 0.0504, "w": 0.995},
    "Dz": {"C_I": 0.0258, "D_z": 0.051, "n_hat": (0.2, 0.1, 1.0)},
    "MRD": {"C_I": 0.0198, "D_principal": (1.0, 0.7946, 0.012)},
    "NEM": {"C_I": 0.063, "U0": 0.01},
    "ARD-RSC": {"b": (3.842e-4, -1.786e-3, 5.25e-2, 1.168e-5, -5e-4), "k": 1 / 30},
    "pARD-RSC": {"C_I": 0.027, "Omega": 0.95, "k": 0.8},
    "iARD-RSC": {"C_I": 0.0165, "C_M": 0.999, "k": 0.3},
    "WPT-RSC": {"C_I": 0.05, "w": 0.5, "k": 0.4},
    "Dz-RSC": {"C_I": 0.0258, "D_z": 0.051, "k": 0.4},
    "iARD-RPR": {"C_I": 0.063, "C_M": 0.995, "alpha_R": 0.2, "beta_R": 0.01},
    "pARD-RPR": {"C_I": 0.0165, "Omega": 0.988, "alpha_R": 0.965, "beta_R": 0.01},
    "RPR": {"C_I": 0.01, "alpha_R": 0.9, "beta_R": 0.05},
    "NEM-RPR": {"C_I": 0.01, "U0": 0.063, "alpha_R": 0.5, "beta_R": 0.02},
    "MRD-RPR": {"C_I": 0.0198, "D_principal": (1.0, 0.7946, 0.012), "alpha_R": 0.5},
    "iARD-LLt": {"C_I": 0.063, "C_M": 0.995, "iard_form": "LLt"},
}


def build(name, closure, dim=3, **extra):
    params = dict(PARAMS3[name], **extra)
    model_name = "iARD" if name == "iARD-LLt" else name
    if dim == 2:
        if "D_principal" in params:
            params["D_principal"] = params["D_principal"][:2]
        if "beta_R" in params:
            params["beta_R"] = 0.0
        if "n_hat" in params:
            params["n_hat"] = (0.3, 1.0)
    return models.model(model_name, closure, dim=dim, **params)


def random_orientation(rng, n, dim=3, min_gap=0.04):
    """Physical tensors in a random frame, with a Dirichlet spectrum whose eigenvalue gaps are
    at least ``min_gap`` (central differences with h = 1e-6 lose accuracy as h²/gap³)."""
    lam = np.empty((0, dim))
    while lam.shape[0] < n:
        x = np.sort(rng.dirichlet(np.ones(dim), size=4 * n), axis=-1)[:, ::-1]
        lam = np.concatenate([lam, x[np.all(-np.diff(x, axis=-1) > min_gap, axis=-1)]])
    lam = lam[:n]
    q, _ = np.linalg.qr(rng.normal(size=(n, dim, dim)))
    return np.einsum("nij,nj,nkj->nik", q, lam, q)


def random_gradient(rng, n, dim=3):
    L = rng.normal(size=(n, dim, dim))
    return L - np.trace(L, axis1=1, axis2=2)[:, None, None] / dim * np.eye(dim)


def central_difference(model, a, L, E, h=1e-6):
    return np.array([(model.rate(a + h * Es, L) - model.rate(a - h * Es, L)) / (2 * h)
                     for Es in E])


def relative_error(x, ref):
    return np.abs(x - ref).max() / max(np.abs(ref).max(), 1e-300)


# ----------------------------------------------------------------- exact derivatives


# central differences with h = 1e-6 carry ~h²|F'''| + eps|F|/h ≈ 1e-10 relative: 1e-6 is the
# issue's bound, far above that floor
FD_TOL = 1e-6


@pytest.mark.parametrize("closure_name", [*PRIVATE, *REGISTRY])
@pytest.mark.parametrize("name", list(PARAMS3))
def test_exact_derivative_matches_central_differences_3d(name, closure_name):
    rng = np.random.default_rng(zlib.crc32(f"{name}/{closure_name}".encode()))
    closure = make_closure(closure_name)
    model = build(name, closure)
    a = random_orientation(rng, 4)
    L = random_gradient(rng, 4)
    E = basis(3)
    lin = model.linearise(a, L, E)
    assert not lin.fallback.any()
    assert relative_error(lin.derivative, central_difference(model, a, L, E)) < FD_TOL
    np.testing.assert_allclose(lin.rate, model.rate(a, L), rtol=0, atol=1e-14)


@pytest.mark.parametrize("closure_name", [*PRIVATE, *planar_registry()])
@pytest.mark.parametrize("name", [n for n in PARAMS3 if n != "Dz-RSC"])
def test_exact_derivative_matches_central_differences_2d(name, closure_name):
    rng = np.random.default_rng(7)
    closure = make_closure(closure_name, dim=2)
    model = build(name, closure, dim=2)
    a = random_orientation(rng, 4, 2)
    L = random_gradient(rng, 4, 2)
    E = basis(2)
    lin = model.linearise(a, L, E)
    assert relative_error(lin.derivative, central_difference(model, a, L, E)) < FD_TOL


@pytest.mark.parametrize("dim", [3, 2])
@pytest.mark.parametrize("name", list(PARAMS3))
def test_rate_is_symmetric_and_trace_free(name, dim):
    """tr F = 0 for closures with a_iikl = a_kl (spec 06 §1, §10 item 11)."""
    rng = np.random.default_rng(3)
    model = build(name, _Hybrid(dim), dim=dim)
    F = model.rate(random_orientation(rng, 5, dim), random_gradient(rng, 5, dim))
    np.testing.assert_allclose(F, np.swapaxes(F, 1, 2), atol=1e-14)
    np.testing.assert_allclose(np.trace(F, axis1=1, axis2=2), 0.0, atol=1e-14)


def test_derivative_along_a_shared_direction_and_general_E():
    """E of shape (k, d, d) is shared by all points; a non-trace-free E is differentiated too."""
    rng = np.random.default_rng(11)
    model = build("pARD-RPR", _Quadratic())
    a, L = random_orientation(rng, 3), random_gradient(rng, 3)
    E = rng.normal(size=(2, 3, 3))
    E = E + np.swapaxes(E, 1, 2)
    lin = model.linearise(a, L, E)
    fd = central_difference(model, a, L, np.broadcast_to(E[:, None], (2, 3, 3, 3)))
    assert lin.derivative.shape == (2, 3, 3, 3)
    assert relative_error(lin.derivative, fd) < FD_TOL


# ----------------------------------------------------------------- identities (STYLE §10)


@pytest.mark.parametrize("name", [n for n in models.MODELS])
def test_every_model_at_default_parameters_is_jeffery(name):
    rng = np.random.default_rng(5)
    closure = _Hybrid()
    a, L = random_orientation(rng, 6), random_gradient(rng, 6)
    ref = models.model("Jeffery", closure, shape_factor=0.9).rate(a, L)
    got = models.model(name, closure, shape_factor=0.9).rate(a, L)
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-15)


FT_REDUCTIONS = [
    ("SRF", {}), ("RSC", {}), ("iARD", {}), ("WPT", {}), ("Dz", {}), ("MRD", {}),
    ("RPR", {}), ("iARD-RSC", {}), ("WPT-RSC", {}), ("Dz-RSC", {}), ("iARD-RPR", {}),
    ("RSC-RPR", {}), ("SRF-RPR", {}), ("iARD", {"iard_form": "LLt"}),
]


@pytest.mark.parametrize("dim", [3, 2])
@pytest.mark.parametrize(("name", "extra"), FT_REDUCTIONS)
def test_models_with_only_C_I_set_are_folgar_tucker(name, extra, dim):
    rng = np.random.default_rng(6)
    closure = _Hybrid(dim)
    a, L = random_orientation(rng, 6, dim), random_gradient(rng, 6, dim)
    ref = models.model("FT", closure, C_I=0.02, dim=dim).rate(a, L)
    got = models.model(name, closure, C_I=0.02, dim=dim, **extra).rate(a, L)
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-15)


@pytest.mark.parametrize("dim", [3, 2])
def test_pt_nem_and_ard_rsc_reductions(dim):
    rng = np.random.default_rng(8)
    closure = _Hybrid(dim)
    a, L = random_orientation(rng, 6, dim), random_gradient(rng, 6, dim)
    ft = models.model("FT", closure, C_I=0.02, dim=dim).rate(a, L)
    pt = models.model("PT", closure, b=(0.02, 0, 0, 0, 0), dim=dim).rate(a, L)
    nem = models.model("NEM", closure, C_I=0.04, dim=dim).rate(a, L)  # IRD is γ̇C_I (§2.7)
    ardrsc = models.model("ARD-RSC", closure, b=(0.02, 0, 0, 0, 0), k=1.0, dim=dim).rate(a, L)
    for got in (pt, nem, ardrsc):
        np.testing.assert_allclose(got, ft, rtol=0, atol=1e-15)
    params = {"C_I": 0.02, "Omega": 0.7}
    pard = models.model("pARD", closure, dim=dim, **params).rate(a, L)
    pard_rsc = models.model("pARD-RSC", closure, k=1.0, dim=dim, **params).rate(a, L)
    np.testing.assert_allclose(pard_rsc, pard, rtol=0, atol=1e-15)


def _explicit_principal_tensors(a):
    lam, phi = np.linalg.eigh(a)
    lam, phi = lam[:, ::-1], phi[:, :, ::-1]
    p4 = np.einsum("nai,nbi,nci,ndi->niabcd", phi, phi, phi, phi)
    return lam, phi, np.einsum("ni,niabcd->nabcd", lam, p4), p4.sum(axis=1)


def test_rsc_is_the_literal_eq_6_20_with_explicit_L4_and_M4():
    rng = np.random.default_rng(9)
    closure = _Hybrid()
    a, L = random_orientation(rng, 5), random_gradient(rng, 5)
    kappa, C_I, k = 0.95, 0.01, 0.2
    lam, phi, L4, M4 = _explicit_principal_tensors(a)
    A4 = closure(a)
    D = 0.5 * (L + np.swapaxes(L, 1, 2))
    gd = np.sqrt(2 * np.einsum("nij,nij->n", D, D))[:, None, None]
    ft = models.model("FT", closure, C_I=C_I, shape_factor=kappa).rate(a, L)
    MA = np.einsum("zijmn,zmnkl->zijkl", M4, A4)
    ird = 2 * C_I * gd * (np.eye(3) - 3 * a)
    ref = ft - (1 - k) * (2 * kappa * np.einsum("nijkl,nkl->nij", L4 - MA, D) + ird)
    got = models.model("RSC", closure, C_I=C_I, k=k, shape_factor=kappa).rate(a, L)
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-14)
    # §2.9: RSC = F^FT − (1 − k) M4:F^FT
    np.testing.assert_allclose(got, ft - (1 - k) * np.einsum("nijkl,nkl->nij", M4, ft),
                               atol=1e-14)


def test_rpr_is_the_literal_eq_6_32():
    rng = np.random.default_rng(10)
    closure = _Quadratic()
    a, L = random_orientation(rng, 5), random_gradient(rng, 5)
    al, be = 0.6, 0.3
    base = models.model("NEM", closure, C_I=0.02, U0=0.05)
    FX = base.rate(a, L)
    lam, phi, _, M4 = _explicit_principal_tensors(a)
    ld = np.einsum("nik,nij,njk->nk", phi, FX, phi)
    iok = np.empty_like(ld)
    for kk, (ll, mm) in enumerate(((1, 2), (0, 2), (0, 1))):
        iok[:, kk] = al * (ld[:, kk] - be * (ld[:, kk] ** 2 + 2 * ld[:, ll] * ld[:, mm]))
    ref = FX - np.einsum("nik,nk,njk->nij", phi, iok, phi)
    got = models.model("NEM-RPR", closure, C_I=0.02, U0=0.05, alpha_R=al, beta_R=be).rate(a, L)
    np.testing.assert_allclose(got, ref, atol=1e-14)
    # β = 0: F^X − α M4:F^X (§2.9)
    got0 = models.model("NEM-RPR", closure, C_I=0.02, U0=0.05, alpha_R=al).rate(a, L)
    np.testing.assert_allclose(got0, FX - al * np.einsum("nijkl,nkl->nij", M4, FX), atol=1e-14)


def test_pard_and_mrd_diffusion_tensors_follow_the_eigenframe():
    rng = np.random.default_rng(12)
    closure = _Quadratic()
    a, L = random_orientation(rng, 4), random_gradient(rng, 4)
    lam, phi, _, _ = _explicit_principal_tensors(a)
    C_I, Om = 0.02, 0.8
    C = C_I * np.einsum("nik,k,njk->nij", phi, np.array([1, Om, 1 - Om]), phi)
    jeff = models.model("Jeffery", closure).rate(a, L)
    D = 0.5 * (L + np.swapaxes(L, 1, 2))
    gd = np.sqrt(2 * np.einsum("nij,nij->n", D, D))[:, None, None]
    trC = np.trace(C, axis1=1, axis2=2)[:, None, None]
    ard = gd * (2 * C - 2 * trC * a - 5 * (C @ a + a @ C)
                + 10 * np.einsum("nijkl,nkl->nij", closure(a), C))
    got = models.model("pARD", closure, C_I=C_I, Omega=Om).rate(a, L)
    np.testing.assert_allclose(got, jeff + ard, atol=1e-14)
    Cm = C_I * np.einsum("nik,k,njk->nij", phi, np.array([1.0, 0.5, 0.1]), phi)
    mrd = jeff + gd * (2 * Cm - 2 * np.trace(Cm, axis1=1, axis2=2)[:, None, None] * a)
    got = models.model("MRD", closure, C_I=C_I, D_principal=(1.0, 0.5, 0.1)).rate(a, L)
    np.testing.assert_allclose(got, mrd, atol=1e-14)


def test_planar_ard_coefficients_against_rotary_diffusion_on_the_circle():
    """The 2-D ARD bracket γ̇[2C − 2tr(C)a − 4(C·a + a·C) + 8A4:C] (module docstring) equals
    ⟨∂θ(t·C·t ∂θ(pp))⟩ for a smooth ψ(θ), with the exact fourth moment as the closure."""
    theta = np.linspace(0, 2 * np.pi, 4096, endpoint=False)
    psi = np.exp(1.3 * np.cos(2 * (theta - 0.4)) + 0.4 * np.sin(4 * theta))
    psi /= psi.mean()
    p = np.stack([np.cos(theta), np.sin(theta)], -1)
    t = np.stack([-np.sin(theta), np.cos(theta)], -1)
    a = np.einsum("q,qi,qj->ij", psi, p, p) / theta.size
    A4 = np.einsum("q,qi,qj,qk,ql->ijkl", psi, p, p, p, p) / theta.size

    class Exact:
        dim, name = 2, "exact-moment"

        def __call__(self, x):
            return np.broadcast_to(A4, (*x.shape[:-2], 2, 2, 2, 2))

        def with_derivative(self, x, E):
            return self(x), np.zeros((*E.shape[:-2], 2, 2, 2, 2))

    b = (0.011, 0.023, 0.031, 0.0, 0.0)
    C = b[0] * np.eye(2) + b[1] * a + b[2] * a @ a
    c = np.einsum("qi,ij,qj->q", t, C, t)
    dc = -2 * np.einsum("qi,ij,qj->q", p, C, t)
    df = np.einsum("qi,qj->qij", t, p) + np.einsum("qi,qj->qij", p, t)
    d2f = 2 * (np.einsum("qi,qj->qij", t, t) - np.einsum("qi,qj->qij", p, p))
    ref = np.einsum("q,qij->ij", psi, dc[:, None, None] * df + c[:, None, None] * d2f)
    ref /= theta.size
    L = np.array([[0.0, 1.0], [0.0, 0.0]])  # γ̇ = 1
    closure = Exact()
    got = (models.model("PT", closure, b=b, dim=2).rate(a[None], L)
           - models.model("Jeffery", closure, dim=2).rate(a[None], L))[0]
    np.testing.assert_allclose(got, ref, atol=1e-13)


@pytest.mark.parametrize("name", list(PARAMS3))
def test_batch_equals_loop(name):
    rng = np.random.default_rng(13)
    model = build(name, _Hybrid())
    a, L = random_orientation(rng, 4), random_gradient(rng, 4)
    E = basis(3)
    lin = model.linearise(a, L, E)
    for i in range(4):
        one = model.linearise(a[i:i + 1], L[i], E)
        np.testing.assert_allclose(one.rate[0], lin.rate[i], atol=1e-15)
        np.testing.assert_allclose(one.derivative[:, 0], lin.derivative[:, i], atol=1e-13)


@pytest.mark.parametrize("name", list(PARAMS3))
def test_rates_are_objective_under_rotation(name):
    """Spec 06 §10 item 10: F(QaQᵀ; QLQᵀ) = Q F(a; L) Qᵀ (n̂ of Dz rotated too)."""
    rng = np.random.default_rng(14)
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    a, L = random_orientation(rng, 3), random_gradient(rng, 3)
    extra = {}
    if "n_hat" in PARAMS3[name] or name == "Dz-RSC":
        n = np.array(PARAMS3[name].get("n_hat", (0.0, 0.0, 1.0)))
        extra = {"n_hat": tuple(Q @ n)}
    model = build(name, _Hybrid())
    rotated = build(name, _Hybrid(), **extra)
    F = model.rate(a, L)
    Fr = rotated.rate(Q @ a @ Q.T, Q @ L @ Q.T)
    np.testing.assert_allclose(Fr, Q @ F @ Q.T, atol=1e-13)


# ----------------------------------------------------------------- degenerate spectra


@pytest.mark.parametrize("name", ["RSC", "pARD", "MRD", "RPR", "pARD-RSC"])
def test_degenerate_spectrum_falls_back_to_differences_and_flags(name):
    closure = _Quadratic()
    model = build(name, closure)
    a = np.array([np.eye(3) / 3, np.diag([0.4, 0.4, 0.2]), np.diag([0.6, 0.3, 0.1])])
    L = np.zeros((3, 3))
    L[0, 1] = 1.0
    lin = model.linearise(a, L, basis(3))
    assert np.all(np.isfinite(lin.derivative))
    assert lin.fallback.tolist() == [True, True, False]


# ----------------------------------------------------------------- Jeffery vector (spec 06 §2.1)


def test_jeffery_vector_rate_is_tangent_and_its_jacobian_exact():
    rng = np.random.default_rng(15)
    p = rng.normal(size=(5, 3))
    p /= np.linalg.norm(p, axis=1, keepdims=True)
    L = random_gradient(rng, 5)
    pd = models.jeffery_vector_rate(p, L, 0.8)
    np.testing.assert_allclose(np.einsum("ni,ni->n", p, pd), 0.0, atol=1e-14)
    J = models.jeffery_vector_jacobian(p, L, 0.8)
    h = 1e-6
    fd = np.stack([(models.jeffery_vector_rate(p + h * e, L, 0.8)
                    - models.jeffery_vector_rate(p - h * e, L, 0.8)) / (2 * h)
                   for e in np.eye(3)], axis=-1)
    assert relative_error(J, fd) < FD_TOL


# ----------------------------------------------------------------- validation


def test_shape_factor_from_aspect_ratio():
    assert models.shape_factor_from_aspect_ratio(6.0) == pytest.approx(35 / 37)
    m = models.model("FT", _Quadratic(), aspect_ratio=6.0)
    assert m.kappa == pytest.approx(0.945945945945946)
    assert models.model("FT", _Quadratic()).kappa == 1.0


@pytest.mark.parametrize(("name", "params", "match"), [
    ("FT", {"k": 0.1}, "k: not a parameter of model 'FT'"),
    ("FT", {"C_I": -0.1}, "C_I"),
    ("RSC", {"k": 0.0}, "k"),
    ("RPR", {"alpha_R": 1.0}, "alpha_R"),
    ("pARD", {"Omega": 1.5}, "Omega"),
    ("PT", {"b": (1, 2, 3)}, "b"),
    ("iARD", {"iard_form": "XX"}, "iard_form"),
    ("Dz", {"n_hat": (0, 0, 0)}, "n_hat"),
    ("MRD", {"D_principal": (1, 1)}, "D_principal"),
    ("FT", {"shape_factor": 1.5}, "shape_factor"),
    ("FT", {"shape_factor": 0.5, "aspect_ratio": 3.0}, "shape_factor"),
    ("FT", {"aspect_ratio": -2.0}, "aspect_ratio"),
    ("NoSuchModel", {}, "model"),
])
def test_invalid_parameters_raise_naming_the_parameter(name, params, match):
    with pytest.raises(ValueError, match=match):
        models.model(name, _Quadratic(), **params)


def test_planar_rpr_needs_beta_zero_and_shapes_are_checked():
    with pytest.raises(ValueError, match="beta_R"):
        models.model("RPR", _Quadratic(2), dim=2, alpha_R=0.5, beta_R=0.1)
    with pytest.raises(ValueError, match="closure"):
        models.model("FT", _Quadratic(3), dim=2)
    m = models.model("FT", _Quadratic())
    with pytest.raises(ValueError, match="a: expected shape"):
        m.rate(np.eye(2) / 2, np.zeros((3, 3)))
    with pytest.raises(ValueError, match="a: expected shape"):
        m.rate(np.ones(3) / 3, np.zeros((3, 3)))
    with pytest.raises(ValueError, match="L: expected"):
        m.rate(np.eye(3)[None] / 3, np.zeros((2, 2)))
    with pytest.raises(ValueError, match="do not broadcast"):
        m.rate(np.broadcast_to(np.eye(3) / 3, (4, 3, 3)), np.zeros((5, 3, 3)))
    with pytest.raises(ValueError, match="E: expected"):
        m.linearise(np.eye(3)[None] / 3, np.zeros((3, 3)), np.zeros((5, 2, 3, 3)))
    assert math.isclose(m.kappa, 1.0)


@pytest.mark.parametrize("name", ["FT", "RSC", "ARD-RSC"])
def test_rate_broadcasts_over_leading_axes(name):
    """One (3, 3) tensor, a grid of them, one gradient for all or one per tensor: each equals
    the rate of the flat (N, 3, 3) list."""
    rng = np.random.default_rng(31)
    extra = {"ARD-RSC": {"b": (0.02, 0, 0, 0, 0), "k": 0.5}, "RSC": {"C_I": 0.01, "k": 0.3},
             "FT": {"C_I": 0.01}}[name]
    m = models.model(name, make_closure("IBOF"), **extra)
    a = random_orientation(rng, 20, 3).reshape(4, 5, 3, 3)
    L = random_gradient(rng, 5, 3)
    got = m.rate(a, L[None])  # (4, 5) tensors, gradients along the second axis
    flat = m.rate(a.reshape(-1, 3, 3), np.broadcast_to(L, (4, 5, 3, 3)).reshape(-1, 3, 3))
    assert got.shape == (4, 5, 3, 3)
    np.testing.assert_array_equal(got, flat.reshape(4, 5, 3, 3))
    one = m.rate(a[2, 3], L[3])  # a batch of one: products summed in another order, ~1e-15
    assert one.shape == (3, 3)
    np.testing.assert_allclose(one, flat[13], rtol=0, atol=1e-13)
    shared = m.rate(a, L[0])  # one gradient for every tensor
    np.testing.assert_array_equal(shared, m.rate(a.reshape(-1, 3, 3), L[0]).reshape(4, 5, 3, 3))
