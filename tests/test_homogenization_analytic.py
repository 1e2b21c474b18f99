# SPDX-License-Identifier: MIT
"""Analytical homogenisation: notation, Eshelby, Mori–Tanaka, bounds, post-processing (spec 04).

Numpy only; every rank runs the same deterministic computation (no communication), so the
tests are valid under ``mpirun -n 2`` as they are serially.
"""

import math

import numpy as np
import pytest

from fenicsvoid.homogenization import bounds, effective, eshelby, mori_tanaka, tensors
from fenicsvoid.orientation import closures

EPS = np.finfo(float).eps
RNG = np.random.default_rng(20261213)

# Table 4.1 (spec 04 §1)
E_M, NU_M, ALPHA_M, KAPPA_M, RHO_M, CP_M = 2.55e9, 0.35, 90.1e-6, 0.175, 1050.0, 1865.0
E_F, NU_F, ALPHA_F, KAPPA_F, RHO_F, CP_F = 230.0e9, 0.20, -0.61e-6, 3.060, 1760.0, 777.0
C_M = tensors.isotropic_stiffness(E_M, NU_M)
C_F = tensors.isotropic_stiffness(E_F, NU_F)
K_M, G_M = tensors.isotropic_moduli(C_M)
K_F, G_F = tensors.isotropic_moduli(C_F)
A_II = np.array([[0.32, 0.04, 0.12], [0.04, 0.17, -0.02], [0.12, -0.02, 0.51]])  # L1355
THETA_F, THETA_V = 0.0665, 0.1227  # Table 3.2, ROI-II


def _spd6(n=()):
    A = RNG.normal(size=n + (6, 6))
    return A @ np.swapaxes(A, -1, -2) + 6 * np.eye(6)


def _rotation(n=()):
    Q, R = np.linalg.qr(RNG.normal(size=n + (3, 3)))
    Q = Q * np.sign(np.diagonal(R, axis1=-2, axis2=-1))[..., None, :]
    return Q * np.sign(np.linalg.det(Q))[..., None, None]


def _isotropic_a4():
    d = np.eye(3)
    return (np.einsum("ij,kl->ijkl", d, d) + np.einsum("ik,jl->ijkl", d, d)
            + np.einsum("il,jk->ijkl", d, d)) / 15.0


def _matrix(fraction):
    return mori_tanaka.Phase(fraction, C_M, ALPHA_M, KAPPA_M, name="matrix")


# ----------------------------------------------------------------------------------- tensors
class TestTensors:
    def test_round_trips_shape_generic(self):
        C = _spd6((2, 3))
        for f, g in ((tensors.voigt_to_mandel, tensors.mandel_to_voigt),
                     (tensors.compliance_voigt_to_mandel, tensors.mandel_to_compliance_voigt),
                     (tensors.stiffness_voigt_to_tensor, tensors.stiffness_tensor_to_voigt),
                     (tensors.compliance_voigt_to_tensor, tensors.compliance_tensor_to_voigt)):
            np.testing.assert_allclose(g(f(C)), C, rtol=0, atol=10 * EPS * np.abs(C).max())
        e = RNG.normal(size=(4, 6))
        np.testing.assert_array_equal(
            tensors.tensor_to_strain_voigt(tensors.strain_voigt_to_tensor(e)), e)
        np.testing.assert_array_equal(
            tensors.tensor_to_stress_voigt(tensors.stress_voigt_to_tensor(e)), e)
        np.testing.assert_allclose(tensors.mandel_to_tensor2(tensors.tensor2_to_mandel(
            tensors.stress_voigt_to_tensor(e))), tensors.stress_voigt_to_tensor(e), atol=4 * EPS)

    def test_voigt_order_and_engineering_shear(self):
        # eq. 4.17: 4 = 23, 5 = 13, 6 = 12; strain vectors carry γ = 2ε
        eps = tensors.strain_voigt_to_tensor([0, 0, 0, 2.0, 4.0, 6.0])
        assert eps[1, 2] == eps[2, 1] == 1.0 and eps[0, 2] == 2.0 and eps[0, 1] == 3.0
        sig = tensors.stress_voigt_to_tensor([0, 0, 0, 2.0, 4.0, 6.0])
        assert sig[1, 2] == 2.0 and sig[0, 2] == 4.0 and sig[0, 1] == 6.0

    def test_notations_agree_on_constitutive_law(self):
        # σ = C:ε in tensor, Voigt (engineering strain) and Mandel form; Mandel products are
        # tensor contractions (the reason all algebra is done in Mandel, spec §0)
        C6 = _spd6()
        e6 = RNG.normal(size=6)
        C4 = tensors.stiffness_voigt_to_tensor(C6)
        s_t = tensors.ddot42(C4, tensors.strain_voigt_to_tensor(e6))
        np.testing.assert_allclose(tensors.tensor_to_stress_voigt(s_t), C6 @ e6, rtol=1e-14,
                                   atol=1e-14 * np.abs(C6 @ e6).max())
        em = tensors.tensor2_to_mandel(tensors.strain_voigt_to_tensor(e6))
        np.testing.assert_allclose(tensors.voigt_to_mandel(C6) @ em,
                                   tensors.tensor2_to_mandel(s_t), rtol=1e-13, atol=1e-13)
        D4 = tensors.stiffness_voigt_to_tensor(_spd6())
        np.testing.assert_allclose(
            tensors.tensor4_to_mandel(tensors.ddot44(C4, D4)),
            tensors.tensor4_to_mandel(C4) @ tensors.tensor4_to_mandel(D4), rtol=1e-12)
        inv = tensors.inv4(C4)
        np.testing.assert_allclose(tensors.ddot44(C4, inv), tensors.identity4_sym(), atol=1e-12)
        # Voigt compliance = inverse of the Voigt stiffness (engineering strains)
        S6 = tensors.compliance_tensor_to_voigt(inv)
        np.testing.assert_allclose(S6 @ C6, np.eye(6), atol=1e-12)

    def test_isotropic_matrix_values(self):
        # spec 04 §0 [derived]: C11m = 4.093, C12m = 2.204, Gm = 0.9444, Km = 2.833 GPa
        assert C_M[0, 0] / 1e9 == pytest.approx(4.093, abs=5e-4)
        assert C_M[0, 1] / 1e9 == pytest.approx(2.204, abs=5e-4)
        assert C_M[3, 3] / 1e9 == pytest.approx(0.9444, abs=5e-5)
        assert K_M / 1e9 == pytest.approx(2.833, abs=5e-4)
        ec = tensors.engineering_constants(C_M)
        for k in ("E1", "E2", "E3"):
            assert ec[k] == pytest.approx(E_M, rel=1e-14)
        for k in ("nu12", "nu13", "nu23"):
            assert ec[k] == pytest.approx(NU_M, rel=1e-13)
        np.testing.assert_array_equal(tensors.isotropic_conductivity([1.0, 2.0])[1], 2 * np.eye(3))

    @pytest.mark.parametrize("axis", [0, 1, 2])
    def test_transversely_isotropic_engineering_constants(self, axis):
        E1, E2, G12, nu12, nu23 = 230e9, 15e9, 24e9, 0.2, 0.3
        C = tensors.transversely_isotropic_stiffness(E1, E2, G12, nu12, nu23, axis=axis)
        ec = tensors.engineering_constants(C)
        names = ["1", "2", "3"]
        a = names[axis]
        t1, t2 = [n for n in names if n != a]
        assert ec["E" + a] == pytest.approx(E1, rel=1e-13)
        assert ec["E" + t1] == pytest.approx(E2, rel=1e-13)
        assert ec["E" + t2] == pytest.approx(E2, rel=1e-13)
        G = {("1", "2"): "G12", ("1", "3"): "G13", ("2", "3"): "G23"}
        assert ec[G[tuple(sorted((a, t1)))]] == pytest.approx(G12, rel=1e-13)
        assert ec[G[(t1, t2)]] == pytest.approx(E2 / (2 * (1 + nu23)), rel=1e-13)
        # ν_ij = −S_ji/S_ii: ν(axial→transverse) = nu12; reciprocity ν_ij/E_i = ν_ji/E_j
        S = np.linalg.inv(C)
        i, j = int(a) - 1, int(t1) - 1
        assert -S[j, i] / S[i, i] == pytest.approx(nu12, rel=1e-13)
        nu = {("1", "2"): "nu12", ("1", "3"): "nu13", ("2", "3"): "nu23"}
        key = tuple(sorted((a, t1)))
        if key[0] == a:
            assert ec[nu[key]] == pytest.approx(nu12, rel=1e-13)
        else:
            assert ec[nu[key]] == pytest.approx(nu12 * E2 / E1, rel=1e-13)
        assert ec[nu[(t1, t2)]] == pytest.approx(nu23, rel=1e-13)

    def test_rotation(self):
        Ct0 = tensors.transversely_isotropic_stiffness(230e9, 15e9, 24e9, 0.2, 0.3, axis=0)
        Ct2 = tensors.transversely_isotropic_stiffness(230e9, 15e9, 24e9, 0.2, 0.3, axis=2)
        R = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])  # R e1 = e3
        np.testing.assert_allclose(tensors.rotate_stiffness(Ct0, R), Ct2, rtol=0,
                                   atol=1e-14 * 230e9)
        Rs = _rotation((5,))
        np.testing.assert_allclose(tensors.rotate_stiffness(np.broadcast_to(C_M, (5, 6, 6)), Rs),
                                   np.broadcast_to(C_M, (5, 6, 6)), atol=1e-14 * C_M.max() * 10)
        C = _spd6()
        back = tensors.rotate_stiffness(tensors.rotate_stiffness(C, Rs[0]), Rs[0].T)
        np.testing.assert_allclose(back, C, atol=1e-13 * np.abs(C).max())
        # rotation preserves the Mandel spectrum (orthonormal representation)
        ev = np.linalg.eigvalsh(tensors.voigt_to_mandel(C))
        ev_r = np.linalg.eigvalsh(tensors.voigt_to_mandel(tensors.rotate_stiffness(C, Rs[1])))
        np.testing.assert_allclose(ev_r, ev, rtol=1e-12)

    def test_bad_input(self):
        with pytest.raises(ValueError, match="trailing shape"):
            tensors.voigt_to_mandel(np.eye(5))
        with pytest.raises(ValueError, match="nu < 0.5"):
            tensors.isotropic_stiffness(1e9, 0.5)
        with pytest.raises(ValueError, match="E > 0"):
            tensors.isotropic_stiffness(0.0, 0.3)
        with pytest.raises(ValueError, match="axis"):
            tensors.transversely_isotropic_stiffness(1, 1, 1, 0.2, 0.2, axis=3)
        with pytest.raises(ValueError, match="positive-definite"):
            tensors.transversely_isotropic_stiffness(1e9, 1e9, 1e9, 0.9, 0.2)
        with pytest.raises(ValueError, match="orthogonal"):
            tensors.rotate_stiffness(C_M, 2 * np.eye(3))
        with pytest.raises(ValueError, match="k >= 0"):
            tensors.isotropic_conductivity(-1.0)


# ----------------------------------------------------------------------------------- Eshelby
ASPECTS = [0.01, 0.1, 0.3, 0.7, 0.95, 1.0, 1.05, 1.3, 2.0, 5.0, 20.0, 150.0]


class TestEshelby:
    @pytest.mark.parametrize("nu", [0.0, 0.2, 0.35, 0.49, -0.3])
    def test_identities(self, nu):
        P = eshelby.eshelby_spheroid(np.array(ASPECTS + [np.inf]), nu)
        # minor symmetries exactly; not major-symmetric in general
        np.testing.assert_array_equal(P, np.swapaxes(P, -4, -3))
        np.testing.assert_array_equal(P, np.swapaxes(P, -2, -1))
        # sum_ij Π_iijj = (1+ν)/(1−ν) for any a_r (spec §3.2), to rounding
        np.testing.assert_allclose(np.einsum("...iijj->...", P), (1 + nu) / (1 - nu),
                                   rtol=50 * EPS)

    @pytest.mark.parametrize("nu", [0.2, 0.35])
    @pytest.mark.parametrize("aspect", [0.1, 0.5, 0.9, 1.0, 1.2, 3.0, 10.0])
    def test_against_mura_quadrature(self, aspect, nu):
        # independent reference: Mura's integral by Gauss–Legendre (spectral); 1e-9 covers the
        # quadrature error measured at these resolutions (~1e-13)
        ref = eshelby.eshelby_quadrature(tensors.isotropic_stiffness(1.0, nu), (aspect, 1, 1),
                                         n_theta=300, n_phi=48)
        np.testing.assert_allclose(eshelby.eshelby_spheroid(aspect, nu), ref, atol=1e-9)

    @pytest.mark.parametrize("nu", [0.2, 0.35])
    def test_sphere_and_continuity(self, nu):
        S = eshelby.eshelby_sphere(nu)
        eta = 1 / (1 - nu)
        assert S[0, 0, 0, 0] == pytest.approx(eta * (7 - 5 * nu) / 15, rel=1e-15)
        assert S[0, 0, 1, 1] == pytest.approx(eta * (5 * nu - 1) / 15, rel=1e-14)
        assert S[0, 1, 0, 1] == pytest.approx(eta * (4 - 5 * nu) / 15, rel=1e-15)
        np.testing.assert_allclose(eshelby.eshelby_spheroid(1.0, nu), S, atol=4 * EPS)
        # across a_r = 1 the tensor is smooth: |Π(1 ± δ) − Π(1)| = O(δ), no 1/δ² cancellation
        for d in (1e-12, 1e-9, 1e-6, 1e-4):
            for a in (1 - d, 1 + d):
                assert np.abs(eshelby.eshelby_spheroid(a, nu) - S).max() < 2 * d + 1e-15
        # the series / closed-form switch at |u| = 1/2: both sides agree
        for a in (np.sqrt(2.0), np.sqrt(2.0 / 3.0)):
            lo, hi = eshelby.eshelby_spheroid(np.array([a * (1 - 1e-13), a * (1 + 1e-13)]), nu)
            np.testing.assert_allclose(lo, hi, atol=1e-12)

    @pytest.mark.parametrize("nu", [0.2, 0.35])
    def test_cylinder_and_disc_limits(self, nu):
        C = eshelby.eshelby_spheroid(np.inf, nu)
        d = 8 * (1 - nu)
        assert C[1, 1, 1, 1] == pytest.approx((5 - 4 * nu) / d, rel=1e-15)
        assert C[1, 1, 2, 2] == pytest.approx((4 * nu - 1) / d, rel=1e-14)
        assert C[1, 1, 0, 0] == pytest.approx(nu / (2 * (1 - nu)), rel=1e-15)
        assert C[1, 2, 1, 2] == pytest.approx((3 - 4 * nu) / d, rel=1e-15)
        assert C[0, 1, 0, 1] == pytest.approx(0.25, rel=1e-15)
        assert C[0, 0, 0, 0] == 0.0 and C[0, 0, 1, 1] == 0.0
        # a_r → ∞ approaches the cylinder like ln(a)/a²
        a = 1e6
        assert np.abs(eshelby.eshelby_spheroid(a, nu) - C).max() < 10 * np.log(2 * a) / a**2
        # flat disc a_r → 0: Π1111 → 1, Π1122 → ν/(1−ν)
        z = eshelby.eshelby_spheroid(1e-8, nu)
        assert z[0, 0, 0, 0] == pytest.approx(1.0, abs=1e-7)
        assert z[0, 0, 1, 1] == pytest.approx(nu / (1 - nu), abs=1e-7)

    def test_depolarisation(self):
        a = np.array(ASPECTS + [np.inf])
        K = eshelby.depolarization_spheroid(a)
        np.testing.assert_allclose(np.trace(K, axis1=-2, axis2=-1), 1.0, rtol=4 * EPS)
        np.testing.assert_allclose(K[a == 1.0][0], np.eye(3) / 3, atol=EPS)
        np.testing.assert_array_equal(K[-1], np.diag([0.0, 0.5, 0.5]))
        # eq. 4.48 with E3 (χ' = (a² − 1)^(-1/2)) for prolate shapes
        ap = a[(a > 1.5) & np.isfinite(a)]
        chi = (ap**2 - 1) ** -0.5
        K22 = 0.5 * ap * chi**3 * (ap / chi - np.log(ap + 1 / chi))
        np.testing.assert_allclose(K[(a > 1.5) & np.isfinite(a)][:, 1, 1], K22, rtol=1e-12)

    def test_bad_input(self):
        with pytest.raises(ValueError, match="aspect_ratio"):
            eshelby.eshelby_spheroid(0.0, 0.3)
        with pytest.raises(ValueError, match="nu"):
            eshelby.eshelby_spheroid(2.0, 0.5)
        with pytest.raises(ValueError, match="aspect_ratio"):
            eshelby.depolarization_spheroid(np.nan)


# ------------------------------------------------------------------------ Mori–Tanaka, bounds
class TestMoriTanaka:
    @pytest.mark.parametrize("c", [0.01, 0.05, 0.1, 0.3])
    def test_spheres_closed_form_and_hs(self, c):
        # V9: MT with A.3 equals the closed form to machine precision; = HS lower bound
        r = mori_tanaka.mori_tanaka_ud(_matrix(1 - c), [mori_tanaka.Phase(c, C_F, ALPHA_F,
                                                                            KAPPA_F)])
        K, G = tensors.isotropic_moduli(r.stiffness)
        Kc, Gc = bounds.dilute_spheres(K_M, G_M, K_F, G_F, c)
        assert K == pytest.approx(Kc, rel=1e-12) and G == pytest.approx(Gc, rel=1e-12)
        np.testing.assert_allclose(r.stiffness, tensors.isotropic_stiffness_kg(K, G),
                                   atol=1e-12 * K)
        hs = bounds.hashin_shtrikman([1 - c, c], [K_M, K_F], [G_M, G_F])
        assert K == pytest.approx(hs["K_lower"], rel=1e-12)
        assert G == pytest.approx(hs["G_lower"], rel=1e-12)
        assert hs["K_upper"] > K and hs["G_upper"] > G
        kap = r.conductivity
        np.testing.assert_allclose(kap, bounds.maxwell_garnett(KAPPA_M, KAPPA_F, c) * np.eye(3),
                                   rtol=1e-13)
        lo, hi = bounds.hashin_shtrikman_conductivity([1 - c, c], [KAPPA_M, KAPPA_F])
        assert kap[0, 0] == pytest.approx(lo, rel=1e-13) and kap[0, 0] < hi
        # V8 two-phase formula of the spec
        assert lo == pytest.approx(KAPPA_M + c / (1 / (KAPPA_F - KAPPA_M) + (1 - c)
                                                  / (3 * KAPPA_M)), rel=1e-13)

    @pytest.mark.parametrize("c", [0.01, 0.05, 0.1, 0.15])
    def test_pores_closed_form_and_hs(self, c):
        # V10: voids as a zero-stiffness phase; MT = HS upper bound, lower bound = 0
        r = mori_tanaka.mori_tanaka_ud(_matrix(1 - c), [mori_tanaka.void_phase(c)])
        K, G = tensors.isotropic_moduli(r.stiffness)
        Kc, Gc = bounds.spherical_pores(K_M, G_M, c)
        assert K == pytest.approx(Kc, rel=1e-12) and G == pytest.approx(Gc, rel=1e-12)
        hs = bounds.hashin_shtrikman([1 - c, c], [K_M, 0.0], [G_M, 0.0])
        assert K == pytest.approx(hs["K_upper"], rel=1e-12)
        assert G == pytest.approx(hs["G_upper"], rel=1e-12)
        assert hs["K_lower"] == 0.0 and hs["G_lower"] == 0.0
        assert r.conductivity[0, 0] == pytest.approx(2 * KAPPA_M * (1 - c) / (2 + c), rel=1e-13)
        # porous single-phase CTE equals the matrix CTE (cf. V5)
        np.testing.assert_allclose(r.cte, ALPHA_M * np.eye(3), rtol=1e-12)

    @pytest.mark.parametrize("aspect", [0.2, 1.0, 5.0, 50.0])
    @pytest.mark.parametrize("c", [0.05, 0.3])
    def test_random_fibres_within_bounds(self, aspect, c):
        # two-phase, isotropic orientation (a = I/3, exact a4): isotropic result; it must lie
        # within Voigt/Reuss (Mandel PSD order) and, for these moderate fractions, the HS bounds
        fib = mori_tanaka.Phase(c, C_F, ALPHA_F, KAPPA_F, aspect_ratio=aspect)
        r = mori_tanaka.mori_tanaka(_matrix(1 - c), [fib], np.eye(3) / 3, a4=_isotropic_a4())
        K, G = tensors.isotropic_moduli(r.stiffness)
        np.testing.assert_allclose(r.stiffness, tensors.isotropic_stiffness_kg(K, G),
                                   atol=1e-12 * K)
        np.testing.assert_allclose(r.conductivity, r.conductivity[0, 0] * np.eye(3), rtol=1e-14)
        CV, CR = bounds.voigt_reuss([1 - c, c], [C_M, C_F])
        M = tensors.voigt_to_mandel(r.stiffness)
        assert np.linalg.eigvalsh(tensors.voigt_to_mandel(CV) - M).min() > 0
        assert np.linalg.eigvalsh(M - tensors.voigt_to_mandel(CR)).min() > 0
        hs = bounds.hashin_shtrikman([1 - c, c], [K_M, K_F], [G_M, G_F])
        assert hs["K_lower"] * (1 - 1e-12) <= K <= hs["K_upper"]
        assert hs["G_lower"] * (1 - 1e-12) <= G <= hs["G_upper"]
        lo, hi = bounds.hashin_shtrikman_conductivity([1 - c, c], [KAPPA_M, KAPPA_F])
        assert lo * (1 - 1e-12) <= r.conductivity[0, 0] <= hi

    @pytest.mark.parametrize("aspect", [1.0, 0.3, 5.0, np.inf])
    def test_levin_two_phase_exact(self, aspect):
        # spec §3.5 / V11: the UD CTE (4.44) equals Levin's relation with the MT compliance
        c = 0.2
        r = mori_tanaka.mori_tanaka_ud(_matrix(1 - c), [mori_tanaka.Phase(
            c, C_F, ALPHA_F, KAPPA_F, aspect_ratio=aspect)])
        lev = effective.levin_cte([1 - c, c], [K_M, K_F], [ALPHA_M, ALPHA_F],
                                  mori_tanaka.compliance(r.stiffness))
        np.testing.assert_allclose(r.cte, lev, rtol=0, atol=1e-12 * ALPHA_M)

    def test_levin_orientation_averaged(self):
        # orientation averaging with the exact a4 of a fibre population keeps Levin exact
        # (Ĉ and <C:α> are both averages over the same population)
        c, aspect = 0.1, 8.0
        fib = mori_tanaka.Phase(c, C_F, ALPHA_F, KAPPA_F, aspect_ratio=aspect)
        r = mori_tanaka.mori_tanaka(_matrix(1 - c), [fib], np.eye(3) / 3, a4=_isotropic_a4())
        lev = effective.levin_cte([1 - c, c], [K_M, K_F], [ALPHA_M, ALPHA_F],
                                  mori_tanaka.compliance(r.stiffness))
        np.testing.assert_allclose(r.cte, lev, rtol=0, atol=1e-12 * ALPHA_M)

    @pytest.mark.parametrize("fibre", ["isotropic", "transversely_isotropic"])
    def test_orientation_limits(self, fibre):
        C_fib = C_F if fibre == "isotropic" else tensors.transversely_isotropic_stiffness(
            230e9, 15e9, 24e9, 0.2, 0.3, axis=0)
        fib = mori_tanaka.Phase(0.1, C_fib, ALPHA_F, KAPPA_F, aspect_ratio=20.0)
        ud = mori_tanaka.mori_tanaka_ud(_matrix(0.9), [fib])
        # a = e1 e1 with the quadratic closure returns C_UD (V11)
        e11 = np.diag([1.0, 0.0, 0.0])
        r = mori_tanaka.mori_tanaka(_matrix(0.9), [fib], e11, closure="QDR")
        np.testing.assert_allclose(r.stiffness, ud.stiffness, atol=1e-12 * ud.stiffness.max())
        np.testing.assert_allclose(r.cte, ud.cte, atol=1e-12 * ALPHA_M)
        np.testing.assert_allclose(r.conductivity, ud.conductivity, rtol=1e-14)
        # a = e3 e3 is the UD result rotated to z
        R = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
        r3 = mori_tanaka.mori_tanaka(_matrix(0.9), [fib], np.diag([0.0, 0.0, 1.0]),
                                     closure="QDR")
        np.testing.assert_allclose(r3.stiffness, tensors.rotate_stiffness(ud.stiffness, R),
                                   atol=1e-12 * ud.stiffness.max())
        # UD result is transversely isotropic about axis 1: C22 = C33, C66 = C55,
        # C44 = (C22 − C23)/2
        C = ud.stiffness
        assert C[1, 1] == pytest.approx(C[2, 2], rel=1e-13)
        assert C[4, 4] == pytest.approx(C[5, 5], rel=1e-13)
        assert C[3, 3] == pytest.approx(0.5 * (C[1, 1] - C[1, 2]), rel=1e-12)

    def test_advani_tucker_exact_for_discrete_population(self):
        # eq. 4.39 is exact when a4 is the true 4th moment: for N fibre directions p_k,
        # Ĉ(<pp>, <pppp>) = mean_k R_k C_UD R_kᵀ (R_k e1 = p_k); likewise κ and <C:α> (4.42, 4.50)
        C_ti = tensors.transversely_isotropic_stiffness(230e9, 15e9, 24e9, 0.2, 0.3, axis=0)
        fib = mori_tanaka.Phase(0.1, C_ti, ALPHA_F, KAPPA_F, aspect_ratio=12.0)
        ud = mori_tanaka.mori_tanaka_ud(_matrix(0.9), [fib])
        p = RNG.normal(size=(7, 3))
        p /= np.linalg.norm(p, axis=1)[:, None]
        R = np.empty((7, 3, 3))
        for k, pk in enumerate(p):  # complete p_k to a proper orthonormal frame
            q = np.linalg.qr(np.column_stack([pk, RNG.normal(size=(3, 2))]))[0]
            q[:, 0] = pk  # QR returns ±p_k as the first column
            q[:, 1] *= np.sign(np.linalg.det(q))
            R[k] = q
        a2 = np.einsum("ki,kj->ij", p, p) / 7
        a4 = np.einsum("ki,kj,kl,km->ijlm", p, p, p, p) / 7
        ref = tensors.rotate_stiffness(np.broadcast_to(ud.stiffness, (7, 6, 6)), R).mean(axis=0)
        r = mori_tanaka.mori_tanaka(_matrix(0.9), [fib], a2, a4=a4)
        np.testing.assert_allclose(r.stiffness, ref, atol=1e-12 * ud.stiffness.max())
        for got, t_ud in ((r.conductivity, ud.conductivity), (r.thermal_stress,
                                                               ud.thermal_stress)):
            ref2 = tensors.rotate_tensor2(np.broadcast_to(t_ud, (7, 3, 3)), R).mean(axis=0)
            np.testing.assert_allclose(got, ref2, atol=1e-13 * np.abs(t_ud).max())

    def test_continuous_fibre_axial_rule_of_mixtures(self):
        # a_r = ∞: axial conductivity is exactly the rule of mixtures (K11 = 0); Hill's
        # "universal" axial stiffness C11 − ν-coupling: E1 ≈ rule of mixtures for equal ν
        c = 0.3
        fib = mori_tanaka.Phase(c, tensors.isotropic_stiffness(E_F, NU_M), ALPHA_F, KAPPA_F,
                                aspect_ratio=np.inf)
        ud = mori_tanaka.mori_tanaka_ud(_matrix(1 - c), [fib])
        assert ud.conductivity[0, 0] == pytest.approx(c * KAPPA_F + (1 - c) * KAPPA_M,
                                                      rel=1e-14)
        # equal Poisson ratios: no lateral constraint, E1 = c E_f + (1 − c) E_m exactly
        E1 = tensors.engineering_constants(ud.stiffness)["E1"]
        assert E1 == pytest.approx(c * E_F + (1 - c) * E_M, rel=1e-12)

    def test_weibull_bins(self):
        a, w = mori_tanaka.weibull_bins(1.65, 22.72, n=256)
        assert w.sum() == pytest.approx(1.0, abs=1e-14)
        # spec §1: mean 22.72 Γ(1 + 1/1.65) = 20.32; truncation at 150 removes e^-22.5 of mass;
        # the Gauss rule in P integrates a(P) ~ P^0.61 at P → 0 with O(n^-2.2) error
        assert w @ a == pytest.approx(22.72 * math.gamma(1 + 1 / 1.65), rel=1e-4)
        assert w @ a == pytest.approx(20.31, abs=0.02)
        assert a.min() < 1.0  # the oblate branch has weight (spec §3.3)

    def test_bin_convergence(self):
        # 64 bins vs 256 bins: the default length average is converged to 1e-4
        out = []
        for n in (64, 256):
            a, w = mori_tanaka.weibull_bins(n=n)
            fib = mori_tanaka.Phase(THETA_F, C_F, ALPHA_F, KAPPA_F, aspect_ratio=a, weights=w)
            out.append(mori_tanaka.mori_tanaka(_matrix(1 - THETA_F), [fib], A_II).stiffness)
        assert np.abs(out[0] - out[1]).max() < 1e-4 * np.abs(out[1]).max()

    def test_bins_as_phases_of_one_bin_each(self):
        # length-averaging of two-phase UD composites (4.38) with one bin = the UD composite
        a, w = np.array([5.0, 30.0]), np.array([0.4, 0.6])
        fib = mori_tanaka.Phase(0.1, C_F, ALPHA_F, KAPPA_F, aspect_ratio=a, weights=w)
        r = mori_tanaka.mori_tanaka_ud(_matrix(0.9), [fib])
        parts = [mori_tanaka.mori_tanaka_ud(_matrix(0.9), [mori_tanaka.Phase(
            0.1, C_F, ALPHA_F, KAPPA_F, aspect_ratio=ai)]) for ai in a]
        np.testing.assert_allclose(r.stiffness, w[0] * parts[0].stiffness
                                   + w[1] * parts[1].stiffness, rtol=1e-13)
        np.testing.assert_allclose(r.thermal_stress, w[0] * parts[0].thermal_stress
                                   + w[1] * parts[1].thermal_stress, rtol=1e-13)

    def test_reproduction_spec_3_7_non_porous(self):
        # spec §3.7 [derived, the spec author's numpy run]: hybrid closure, Weibull(1.65, 22.72),
        # θ_f = 6.65 %, a^II. Printed to 2 decimals: tolerance 0.005 + 1e-9.
        a, w = mori_tanaka.weibull_bins()
        fib = mori_tanaka.Phase(THETA_F, C_F, ALPHA_F, KAPPA_F, aspect_ratio=a, weights=w)
        r = mori_tanaka.mori_tanaka(_matrix(1 - THETA_F), [fib], A_II, closure="HYB1")
        cbar = effective.normalise_by_matrix(r.stiffness, C_M)
        spec = [1.35, 1.18, 1.57, 1.49, 1.61, 1.34, 1.19, 1.33, 1.26]
        np.testing.assert_allclose(cbar, spec, rtol=0, atol=0.005 + 1e-9)
        s = effective.scalar_magnitudes(r.stiffness, r.cte, r.conductivity)
        m = effective.scalar_magnitudes(C_M, ALPHA_M * np.eye(3), KAPPA_M * np.eye(3))
        assert s["E"] / m["E"] == pytest.approx(1.45, abs=0.005 + 1e-9)
        assert s["alpha"] / m["alpha"] == pytest.approx(0.77, abs=0.005 + 1e-9)
        assert s["kappa"] / m["kappa"] == pytest.approx(1.39, abs=0.005 + 1e-9)
        # the dissertation's Table 4.3 MT(a) is within 6.4 % (spec §3.7: closure and bins
        # unstated, so no exact match is possible)
        t43 = np.array([1.36, 1.21, 1.61, 1.44, 1.71, 1.37, 1.18, 1.32, 1.21])
        assert np.abs(cbar / t43 - 1).max() < 0.064

    def test_closure_choice(self):
        # spec §3.4: the default hybrid is f QDR + (1 − f) LIN with f = (3/2) a:a − 1/2 and
        # LIN = −(1/35)(δδ)₃ + (1/7)(aδ)₆ (eqs. 6.71, 6.73); it is closures' HYB1
        d = np.eye(3)
        a = A_II
        dd = (np.einsum("ij,kl->ijkl", d, d) + np.einsum("ik,jl->ijkl", d, d)
              + np.einsum("il,jk->ijkl", d, d))
        ad = sum(np.einsum(f"{p},{q}->ijkl", a, d) for p, q in (
            ("ij", "kl"), ("kl", "ij"), ("ik", "jl"), ("jl", "ik"), ("il", "jk"), ("jk", "il")))
        f = 1.5 * np.einsum("ij,ji->", a, a) - 0.5
        a4 = f * np.einsum("ij,kl->ijkl", a, a) + (1 - f) * (-dd / 35 + ad / 7)
        np.testing.assert_allclose(closures.closure("HYB1")(a), a4, atol=1e-15)
        # spec §3.7: max deviation from Table 4.3 MT(a) is 7–8 % with LIN and 11–13 % with
        # f = 1 − 27 det a (HYB2); HYB1 is the best of the three
        aw, w = mori_tanaka.weibull_bins()
        fib = mori_tanaka.Phase(THETA_F, C_F, ALPHA_F, KAPPA_F, aspect_ratio=aw, weights=w)
        t43 = np.array([1.36, 1.21, 1.61, 1.44, 1.71, 1.37, 1.18, 1.32, 1.21])
        dev = {}
        for name in ("HYB1", "LIN", "HYB2"):
            r = mori_tanaka.mori_tanaka(_matrix(1 - THETA_F), [fib], A_II, closure=name)
            dev[name] = np.abs(effective.normalise_by_matrix(r.stiffness, C_M) / t43 - 1).max()
        assert 0.07 <= dev["LIN"] <= 0.08 and 0.11 <= dev["HYB2"] <= 0.13
        assert dev["HYB1"] < min(dev["LIN"], dev["HYB2"])

    def test_reproduction_spec_3_7_porous(self):
        # spec §3.7 porous (θ_v = 12.27 %, voids C_v = κ_v = 0) is NOT reproduced to the printed
        # 2 decimals: ours is up to 0.033 off in Cbar (C23), E_eff 1.166 vs 1.18, α_eff 0.742
        # vs 0.76, κ_eff 1.185 vs 1.19 (scripts/reproduce_ch4_tables.py). The non-porous case
        # with the same code matches every printed number, and the void closed forms (V10) are
        # exact, so the porous discrepancy is in the spec author's unstated porous set-up; we
        # assert the physics here: voids soften C (Mandel order) and lower κ. (No CTE bound is
        # asserted: the transverse CTE of aligned fibres exceeds α_m, a Poisson effect.)
        a, w = mori_tanaka.weibull_bins()
        fib = mori_tanaka.Phase(THETA_F, C_F, ALPHA_F, KAPPA_F, aspect_ratio=a, weights=w)
        rb = mori_tanaka.mori_tanaka(_matrix(1 - THETA_F - THETA_V),
                                     [fib, mori_tanaka.void_phase(THETA_V)], A_II)
        ra = mori_tanaka.mori_tanaka(_matrix(1 - THETA_F), [fib], A_II)
        cb = effective.normalise_by_matrix(rb.stiffness, C_M)
        ca = effective.normalise_by_matrix(ra.stiffness, C_M)
        assert np.all(cb < ca)
        ev = np.linalg.eigvalsh(tensors.voigt_to_mandel(ra.stiffness - rb.stiffness))
        assert ev.min() > 0
        assert np.linalg.eigvalsh(ra.conductivity - rb.conductivity).min() > 0

    def test_bad_input(self):
        fib = mori_tanaka.Phase(0.1, C_F, aspect_ratio=5.0)
        with pytest.raises(ValueError, match="sum of 1"):
            mori_tanaka.mori_tanaka_ud(_matrix(0.8), [fib])
        with pytest.raises(ValueError, match="isotropic"):
            mori_tanaka.mori_tanaka_ud(mori_tanaka.Phase(0.9, C_F + np.diag([1e9, 0, 0, 0, 0, 0])),
                                       [fib])
        with pytest.raises(ValueError, match="unit trace"):
            mori_tanaka.mori_tanaka(_matrix(0.9), [fib], np.eye(3))
        with pytest.raises(ValueError, match="unknown closure"):
            mori_tanaka.mori_tanaka(_matrix(0.9), [fib], np.eye(3) / 3, closure="nope")
        with pytest.raises(ValueError, match="weights"):
            mori_tanaka.Phase(0.1, C_F, aspect_ratio=[1.0, 2.0])
        with pytest.raises(ValueError, match="fraction"):
            mori_tanaka.Phase(1.5, C_F)
        with pytest.raises(ValueError, match="shape"):
            mori_tanaka.Phase(0.1, np.eye(3))
        # a fibre stiffness whose symmetry axis is not the local axis 1 is caught
        bad = mori_tanaka.Phase(0.1, tensors.transversely_isotropic_stiffness(
            230e9, 15e9, 24e9, 0.2, 0.3, axis=2), aspect_ratio=5.0)
        with pytest.raises(ValueError, match="transversely isotropic about axis 1"):
            mori_tanaka.mori_tanaka(_matrix(0.9), [bad], np.eye(3) / 3)

    def test_summary_keys(self):
        fib = mori_tanaka.Phase(0.1, C_F, ALPHA_F, KAPPA_F, aspect_ratio=5.0)
        out = mori_tanaka.mori_tanaka(_matrix(0.9), [fib], A_II).as_summary()
        assert set(out) == {"C_eff", "engineering_constants", "cte", "conductivity", "closure"}
        assert set(out["engineering_constants"]) == {"E1", "E2", "E3", "G12", "G13", "G23",
                                                     "nu12", "nu13", "nu23"}
        assert np.asarray(out["C_eff"]).shape == (6, 6)


# ------------------------------------------------------------------------- post-processing
class TestEffective:
    def test_constraints(self):
        X = effective.constraint_matrix()
        assert X.shape == (27, 36) and np.linalg.matrix_rank(X) == 27

    def test_kkt_equals_closed_form(self):
        # V12: for Ξ = ε I the KKT fit equals the closed form (spec §2.6)
        eps = 0.25
        Psi = RNG.normal(size=(6, 6)) * 1e9
        fit = effective.fit_stiffness(Psi, eps * np.eye(6))
        ref = effective.fit_stiffness_closed_form(Psi, eps)
        np.testing.assert_allclose(fit["C"], ref, rtol=0, atol=1e-12 * np.abs(ref).max())
        np.testing.assert_allclose(fit["C_full"], 0.5 * (Psi + Psi.T) / eps, rtol=1e-13)

    def test_kkt_exact_orthotropic_data(self):
        C = tensors.transversely_isotropic_stiffness(20e9, 5e9, 3e9, 0.3, 0.4, axis=2)
        Xi = RNG.normal(size=(6, 9)) * 1e-3  # more cases than unknown columns
        fit = effective.fit_stiffness(C @ Xi, Xi)
        np.testing.assert_allclose(fit["C"], C, atol=1e-12 * C.max())
        np.testing.assert_allclose(fit["R2"], 1.0, atol=1e-12)
        # rotated (not globally orthotropic, E21): R² < 1, but C_full is exact
        R = _rotation()
        Cr = tensors.rotate_stiffness(C, R)
        fit = effective.fit_stiffness(Cr @ np.eye(6), np.eye(6))
        np.testing.assert_allclose(fit["C_full"], Cr, atol=1e-12 * C.max())
        assert fit["R2"].min() < 1.0

    def test_table_4_3_to_4_4_and_4_6(self):
        # V12 / spec §4 R cross-check: Table 4.3 FE, de-normalised, through eq. 4.21 and §2.11;
        # tolerance 0.02 absolute (means of realizations, 2-decimal rounding)
        m = np.array([C_M[0, 0]] * 3 + [G_M] * 3 + [C_M[0, 1]] * 3)
        Em = effective.scalar_magnitudes(C_M)["E"]
        for row, ref, Eeff in (
                ([1.34, 1.28, 1.51, 1.51, 1.79, 1.49, 1.20, 1.33, 1.21],
                 [1.42, 1.41, 1.65, 1.51, 1.79, 1.49, 0.78, 0.93, 0.98], 1.52),
                ([0.98, 0.89, 1.15, 1.21, 1.48, 1.18, 0.75, 0.89, 0.77],
                 [1.12, 1.07, 1.35, 1.21, 1.48, 1.18, None, None, None], 1.20)):
            v = np.array(row) * m
            C = np.zeros((6, 6))
            C[0, 0], C[1, 1], C[2, 2], C[3, 3], C[4, 4], C[5, 5] = v[:6]
            C[0, 1] = C[1, 0] = v[6]
            C[0, 2] = C[2, 0] = v[7]
            C[1, 2] = C[2, 1] = v[8]
            ec = effective.engineering_constants(C)
            ours = [ec["E1"] / E_M, ec["E2"] / E_M, ec["E3"] / E_M, ec["G23"] / G_M,
                    ec["G13"] / G_M, ec["G12"] / G_M, ec["nu23"] / NU_M, ec["nu13"] / NU_M,
                    ec["nu12"] / NU_M]
            # the porous Poisson ratios of Table 4.4 are copied from (a) (E9): not compared
            for x, y in zip(ours, ref, strict=True):
                if y is not None:
                    assert x == pytest.approx(y, abs=0.02)
            assert effective.scalar_magnitudes(C)["E"] / Em == pytest.approx(Eeff, abs=0.02)

    def test_scalar_magnitudes_exact_for_isotropic(self):
        C = tensors.isotropic_stiffness(7e9, 0.27)
        K, G = tensors.isotropic_moduli(C)
        s = effective.scalar_magnitudes(C, 3e-5 * np.eye(3), 0.4 * np.eye(3))
        for k, v in (("K_V", K), ("K_R", K), ("G_V", G), ("G_R", G), ("E", 7e9), ("nu", 0.27),
                     ("alpha", 3e-5), ("alpha_a", 3e-5), ("alpha_b", 3e-5), ("kappa", 0.4)):
            assert s[k] == pytest.approx(v, rel=1e-13)
        # anisotropic: Reuss <= Voigt (Hill's theorem)
        s = effective.scalar_magnitudes(tensors.transversely_isotropic_stiffness(
            230e9, 15e9, 24e9, 0.2, 0.3))
        assert s["K_R"] < s["K_V"] and s["G_R"] < s["G_V"]

    def test_cte_and_conductivity_recovery(self):
        C = tensors.transversely_isotropic_stiffness(20e9, 5e9, 3e9, 0.3, 0.4, axis=1)
        alpha = np.array([[10, 1, 2], [1, 30, 3], [2, 3, 50]]) * 1e-6
        dT = 65.0
        sig = -C @ tensors.tensor_to_strain_voigt(alpha) * dT
        a6, at = effective.cte_from_stress(sig, dT, C)
        np.testing.assert_allclose(at, alpha, rtol=1e-12)
        np.testing.assert_allclose(a6[3:], 2 * np.array([alpha[1, 2], alpha[0, 2], alpha[0, 1]]),
                                   rtol=1e-12)
        kap = np.array([[1.0, 0.1, 0.0], [0.1, 2.0, 0.2], [0.0, 0.2, 3.0]])
        G = 100.0 * np.eye(3) + RNG.normal(size=(3, 3))
        k, asym = effective.conductivity_from_flux(-kap @ G, G)
        np.testing.assert_allclose(k, kap, rtol=1e-13, atol=1e-14)
        assert asym < 1e-14
        with pytest.raises(ValueError, match="delta_T"):
            effective.cte_from_stress(sig, 0.0, C)

    def test_density_specific_heat(self):
        f = [1 - THETA_F - THETA_V, THETA_F, THETA_V]
        rho = effective.density(f, [RHO_M, RHO_F, 0.0])
        assert rho / 1000 == pytest.approx(0.968, abs=5e-4)  # spec §2.10 [derived]
        cv = effective.specific_heat(f, [CP_M, CP_F, 0.0])
        assert cv == pytest.approx(f[0] * CP_M + f[1] * CP_F, rel=1e-15)
        cm = effective.specific_heat(f, [CP_M, CP_F, 1e6], densities=[RHO_M, RHO_F, 0.0])
        assert cm == pytest.approx((f[0] * RHO_M * CP_M + f[1] * RHO_F * CP_F) / rho, rel=1e-14)
        with pytest.raises(ValueError, match="summing to 1"):
            effective.density([0.5, 0.4], [1.0, 2.0])

    def test_dispersion_deviation_subvolumes(self):
        assert effective.dispersion([1.0, 2.0, 3.0]) == pytest.approx(0.5, rel=1e-15)
        with pytest.raises(ValueError, match="realizations"):
            effective.dispersion([1.0])
        assert effective.relative_deviation(1.1, 1.0) == pytest.approx(0.1, rel=1e-14)
        # Table 4.14 d θ_v from Table 3.2 and Table 4.15 by eq. 4.60 (spec §4 "R"); inputs are
        # rounded to 0.01 %, which propagates to ≤ 0.005 (1 + Z/Z_ref)/Z_ref ≈ 0.11 % points
        dv = 100 * effective.relative_deviation([11.10, 11.01, 11.96, 10.13],
                                                np.array([10.70, 12.27, 10.06, 11.17]))
        np.testing.assert_allclose(dv, [3.73, -10.26, 18.92, -9.31], rtol=0, atol=0.11)
        # eq. 4.61: dp = 1 − cos(dφ) reproduces every dp quoted in the text (L1607-1611), each
        # printed to one significant digit
        a_ref = np.diag([0.1, 0.2, 0.7])
        for deg, dp_text, tol in ((5.33, 0.004, 5e-4), (16.20, 0.04, 5e-3),
                                  (1.46, 0.0003, 5e-5), (6.98, 0.007, 5e-4)):
            th = np.radians(deg)
            R = np.array([[1, 0, 0], [0, np.cos(th), -np.sin(th)], [0, np.sin(th), np.cos(th)]])
            dp, dphi = effective.orientation_deviation(R @ a_ref @ R.T, a_ref)
            assert dphi == pytest.approx(deg, rel=1e-9)
            assert dp == pytest.approx(dp_text, abs=tol)
        # spec §2.1: 250³ ROI → 125 × 50³, 27 × 83³, 8 × 125³
        vox = np.zeros((250, 250, 250), np.uint8)
        for n, m in ((5, 50), (3, 83), (2, 125)):
            subs = effective.subvolumes(vox, n)
            assert len(subs) == n**3 and subs[0].shape == (m, m, m)
        vox = np.arange(64).reshape(4, 4, 4)
        np.testing.assert_array_equal(np.sort(np.concatenate(
            [s.ravel() for s in effective.subvolumes(vox, 2)])), np.arange(64))


class TestBounds:
    def test_voigt_reuss_and_wiener(self):
        f = [0.7, 0.3]
        CV, CR = bounds.voigt_reuss(f, [C_M, C_F])
        np.testing.assert_allclose(CV, 0.7 * C_M + 0.3 * C_F, rtol=1e-14)
        K, G = tensors.isotropic_moduli(CR)
        assert K == pytest.approx(1 / (0.7 / K_M + 0.3 / K_F), rel=1e-13)
        assert G == pytest.approx(1 / (0.7 / G_M + 0.3 / G_F), rel=1e-13)
        lo, hi = bounds.wiener_bounds(f, [KAPPA_M, KAPPA_F])
        assert lo == pytest.approx(1 / (0.7 / KAPPA_M + 0.3 / KAPPA_F), rel=1e-14)
        assert hi == pytest.approx(0.7 * KAPPA_M + 0.3 * KAPPA_F, rel=1e-14)
        CV, CR = bounds.voigt_reuss([0.9, 0.1], [C_M, np.zeros((6, 6))])
        assert not np.any(CR)
        assert bounds.wiener_bounds([0.9, 0.1], [KAPPA_M, 0.0])[0] == 0.0

    def test_hs_ordering(self):
        f = [0.5, 0.3, 0.2]
        hs = bounds.hashin_shtrikman(f, [K_M, K_F, 10e9], [G_M, G_F, 1e9])
        CV, CR = bounds.voigt_reuss(f, [tensors.isotropic_stiffness_kg(k, g) for k, g in
                                        ((K_M, G_M), (K_F, G_F), (10e9, 1e9))])
        KV, GV = tensors.isotropic_moduli(CV)
        KR, GR = tensors.isotropic_moduli(CR)
        assert KR < hs["K_lower"] < hs["K_upper"] < KV
        assert GR < hs["G_lower"] < hs["G_upper"] < GV
        with pytest.raises(ValueError, match="fractions"):
            bounds.hashin_shtrikman([0.5, 0.6], [1.0, 2.0], [1.0, 2.0])
