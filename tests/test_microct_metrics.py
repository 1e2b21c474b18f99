# SPDX-License-Identifier: MIT
"""Spec 03 §7 V1–V4, V17, V19, V20 and the Eq. (3.5)–(3.6) tensors: analytic phantoms.

numpy-only: every rank runs the same computation.
"""

import math

import numpy as np
import pytest
from scipy import stats

from fenicsvoid.microct import analysis, metrics, synthetic

H = 1.4e-6
EPS = np.finfo(float).eps


def _single(mask):
    table = metrics.component_table(mask.astype(np.int32), spacing=H, marching_cubes=True)
    return {k: v[0] for k, v in table.items()}


@pytest.mark.parametrize("k", [1, 2, 5, 17])
def test_v1_cube_sphericity_is_pi_over_6_cubed_root(k):
    t = _single(synthetic.box(k, k, k))
    assert t["voxels"] == k ** 3 and t["faces"] == 6 * k * k
    assert t["sphericity"] == pytest.approx((math.pi / 6) ** (1 / 3), abs=1e-12)
    assert (math.pi / 6) ** (1 / 3) == pytest.approx(0.8060, abs=5e-5)


@pytest.mark.parametrize("a, b, c", [(2, 3, 4), (1, 5, 9), (7, 2, 3)])
def test_v1_box_volume_area_sphericity(a, b, c):
    t = _single(synthetic.box(a, b, c))
    V, A = a * b * c, 2 * (a * b + b * c + c * a)
    assert t["volume"] == pytest.approx(V * H ** 3, rel=1e-12)
    assert t["area"] == pytest.approx(A * H ** 2, rel=1e-12)
    assert t["sphericity"] == pytest.approx((36 * math.pi * V ** 2) ** (1 / 3) / A, rel=1e-12)


def test_boundary_faces_count_when_the_object_touches_the_volume_face():
    """l. 823 + spec 03 §4.4: the mask is padded, so faces on the ROI boundary count."""
    full = np.ones((3, 4, 5), np.int32)
    t = metrics.component_table(full, spacing=H)
    assert t["faces"][0] == 2 * (12 + 20 + 15) and t["touches_border"][0]


# spec 03 V2: face-count Φ, volume ratio and d_eq/2r of digital balls
BALLS = {5: (0.639, 0.984, 0.994), 10: (0.659, 0.995, 0.998), 20: (0.665, 0.997, 0.999),
         40: (0.666, 0.999, 1.000)}


@pytest.mark.parametrize("r", sorted(BALLS))
def test_v2_digital_ball_face_sphericity_tends_to_two_thirds(r):
    phi_ref, vol_ref, deq_ref = BALLS[r]
    t = _single(synthetic.ball(r))
    phi = t["sphericity"]
    assert abs(phi - 2 / 3) < (0.005 if r >= 20 else 0.04)          # V2 tolerances
    assert phi == pytest.approx(phi_ref, abs=1e-3)                  # the spec's 3 digits
    assert t["voxels"] / (4 * math.pi * r ** 3 / 3) == pytest.approx(vol_ref, abs=1e-3)
    assert t["equivalent_diameter"] / (2 * r * H) == pytest.approx(1.0, abs=0.01)
    assert t["equivalent_diameter"] / (2 * r * H) == pytest.approx(deq_ref, abs=1e-3)
    # V20: marching cubes on the binary ball is biased low too (documented, ≈ 0.91–0.92)
    assert 0.90 < t["sphericity_mc"] < 0.93


def test_v3_one_voxel_and_two_voxel_voids():
    lab = np.zeros((6, 6, 8), np.int32)
    lab[1, 1, 1] = 1
    lab[3, 3, 3:5] = 2
    t = metrics.component_table(lab, spacing=H)
    assert t["equivalent_diameter"][0] == pytest.approx((6 / math.pi) ** (1 / 3) * H, rel=1e-9)
    assert (6 / math.pi) ** (1 / 3) == pytest.approx(1.24, abs=5e-3)
    assert t["sphericity"][0] == pytest.approx(0.8060, abs=5e-5)
    assert t["sphericity"][1] == pytest.approx((36 * math.pi * 4) ** (1 / 3) / 10, rel=1e-9)
    assert t["sphericity"][1] == pytest.approx(0.768, abs=5e-4)


def test_v4_phase_fractions_exact_and_sum_to_one():
    rng = np.random.default_rng(4)
    lab = rng.choice(3, size=(17, 19, 23), p=[0.82, 0.07, 0.11]).astype(np.uint8)
    f = metrics.phase_fractions(lab)
    n = lab.size
    assert f["matrix"] == np.count_nonzero(lab == 0) / n
    assert f["fibre"] == np.count_nonzero(lab == 1) / n
    assert f["void"] == np.count_nonzero(lab == 2) / n
    assert f["matrix"] + f["fibre"] + f["void"] == pytest.approx(1.0, abs=4 * EPS)
    with pytest.raises(ValueError, match="labels: expected values 0, 1, 2"):
        metrics.phase_fractions(np.full((2, 2, 2), 3))


def test_orientation_tensor_length_weighting_v8_and_fourth_order_contraction():
    p = np.array([[1.0, 0, 0], [0, 0, 1.0]])
    a2, a4 = metrics.orientation_tensors(p, [2.0, 1.0])
    assert a2 == pytest.approx(np.diag([2 / 3, 0, 1 / 3]), abs=1e-15)
    assert np.einsum("ijkk->ij", a4) == pytest.approx(a2, abs=1e-15)   # a_ijkk = a_ij
    with pytest.raises(ValueError, match="lengths: expected 2 weights"):
        metrics.orientation_tensors(p, [1.0])


# spec 03 V17: Table 3.3/3.4 distributions with named parameters (A6)
V17 = [("gamma", stats.gamma(4.41, scale=6.22), {"shape": 4.41, "scale": 6.22}),
       ("weibull", stats.weibull_min(2.71, scale=32.27), {"shape": 2.71, "scale": 32.27}),
       ("lognormal", stats.lognorm(0.52, scale=math.exp(3.47)), {"mu": 3.47, "sigma": 0.52}),
       ("weibull", stats.weibull_min(5.51, scale=0.62), {"shape": 5.51, "scale": 0.62})]


@pytest.mark.parametrize("family, law, expected", V17, ids=lambda v: str(v)[:12])
def test_v17_mle_recovers_table_parameters(family, law, expected):
    x = law.rvs(size=2000, random_state=np.random.default_rng(17))
    fit = metrics.fit_distribution(x, family)
    for key, value in expected.items():
        # V17 "~5 % (stat.)": with N = 2000 the MLE standard error is ≤ 2 % for every
        # parameter here, so 5 % is > 2.5 SE
        assert fit[key] == pytest.approx(value, rel=0.05), key
    assert metrics.best_fit(x)["best"] == family


def test_v19_rve_partition_counts_and_voxel_weighted_fractions():
    rng = np.random.default_rng(19)
    lab = rng.choice(3, size=(250, 250, 250), p=[0.82, 0.07, 0.11]).astype(np.uint8)
    for m, side in ((5, 50), (3, 83), (2, 125)):
        blocks = analysis.partition(lab.shape, m)
        assert len(blocks) == m ** 3
        assert all(b[1][0].stop - b[1][0].start == side for b in blocks)
        used = lab[:m * side, :m * side, :m * side]
        for phase in (0, 1, 2):
            mean = np.mean([np.count_nonzero(lab[sl] == phase) / side ** 3 for _, sl in blocks])
            assert mean == pytest.approx(np.count_nonzero(used == phase) / used.size,
                                         abs=1e-14)
    assert blocks[1][0] == (0, 0, 1)  # C order, last index fastest
    with pytest.raises(ValueError, match="m: expected"):
        analysis.partition((10, 10, 10), 11)


def test_characteristic_block_prefers_fibre_fraction_then_orientation():
    rows = [{"d_fibre": 0.010, "d_p": 0.001}, {"d_fibre": -0.002, "d_p": 0.05},
            {"d_fibre": 0.004, "d_p": 0.002}, {"d_fibre": 0.3, "d_p": 0.0}]
    assert analysis.characteristic_block(rows, tie_tolerance=0.0) == 1
    assert analysis.characteristic_block(rows, tie_tolerance=0.005) == 2


@pytest.mark.parametrize("orientation", ["z", "isotropic", "xy"])
def test_structure_tensor_cross_check_matches_the_placed_fibres(orientation):
    """§4.6 cross-check: the structure-tensor a (volume-weighted, no skeletons) against the
    length-weighted a of the placed fibres (index frame). Both weight a fibre by its length
    (equal diameters), so they differ only where S is not rank-2 (tips, contacts): ≤ 0.02 on
    d_f = 5 voxels, L ≈ 20 d_f in a 96³ volume (≈ 50 fibres; measured ≤ 0.01; at 64³, ≈ 20
    fibres, one fibre's tips already move a_23 by 0.02)."""
    bead = synthetic.synthetic_bead(size=96, seed=1, orientation=orientation, void_fraction=0.0,
                                    noise=0.02, dtype="float32")
    a = metrics.structure_tensor_orientation(bead.grey, bead.labels == 1, slab=40)
    ref, _ = metrics.orientation_tensors(bead.fibre_table["direction"],
                                         bead.fibre_table["clipped_length"])
    np.testing.assert_allclose(a, a.T, atol=1e-12)
    assert np.trace(a) == pytest.approx(1.0, abs=1e-12)
    assert np.abs(a - ref).max() < 0.02
    whole = metrics.structure_tensor_orientation(bead.grey, bead.labels == 1, slab=96)
    np.testing.assert_allclose(a, whole, atol=1e-6)   # slabs with halos = one pass (float32)


def test_structure_tensor_in_the_physical_frame_and_pooled():
    """Through characterise: aligned with x (physical) → a_xx ≈ 1 whatever the array axes;
    pooling two ROIs gives their voxel-weighted mean; structure_rho = 0 turns it off."""
    bead = synthetic.synthetic_bead(size=48, seed=3, orientation="x", void_fraction=0.0,
                                    noise=0.0, aspect_ratio=6.0, fibre_fraction=0.05)
    ch = analysis.characterise(bead.labels, spacing=H)
    a = ch.metrics["orientation_tensor_structure"]
    assert a[0, 0] > 0.97
    half = analysis.characterise(bead.labels[:24], spacing=H)
    other = analysis.characterise(bead.labels[24:], spacing=H)
    pooled = analysis.metrics_from_tables(analysis.pool([half.tables, other.tables]))
    n1, n2 = (half.labels == 1).sum(), (other.labels == 1).sum()
    np.testing.assert_allclose(pooled["orientation_tensor_structure"],
                               (n1 * half.metrics["orientation_tensor_structure"]
                                + n2 * other.metrics["orientation_tensor_structure"]) / (n1 + n2),
                               rtol=1e-12)
    off = analysis.characterise(bead.labels, spacing=H,
                                params=analysis.PipelineParameters(structure_rho=0.0))
    assert np.isnan(off.metrics["orientation_tensor_structure"]).all()
    with pytest.raises(ValueError, match="structure_rho"):
        analysis.PipelineParameters(structure_rho=-1.0)
    with pytest.raises(ValueError, match="mask"):
        metrics.structure_tensor_orientation(np.zeros((4, 4, 4)), np.zeros((4, 4, 5), bool))


def test_marching_cubes_area_of_a_voxel_and_of_remembered_shapes():
    # one voxel at level 0.5: the octahedron with vertices at ±h/2 on the axes, area √3 h²
    h = 2.0e-6
    assert metrics.marching_cubes_area(np.ones((1, 1, 1), bool), spacing=h) == pytest.approx(
        math.sqrt(3) * h * h, rel=1e-12)
    # random small crops: the same number as computing the mesh, remembered or fresh
    rng = np.random.default_rng(3)
    for shape in ((2, 1, 1), (3, 4, 2), (5, 5, 5), (4, 4, 8)):  # the last is not remembered
        for _ in range(5):
            m = rng.random(shape) < 0.6
            first = metrics.marching_cubes_area(m, spacing=h)
            assert first == metrics._area(m, h) == metrics.marching_cubes_area(m, spacing=h)
    # the spacing is part of what is remembered
    m = np.ones((1, 1, 2), bool)
    assert metrics.marching_cubes_area(m, spacing=2 * h) == pytest.approx(
        4 * metrics.marching_cubes_area(m, spacing=h), rel=1e-12)


def test_smallest_eigenvector_against_lapack_and_at_multiple_eigenvalues():
    """The structure tensor's fibre axis (orientation.eigen.fast_smallest_eigenvector)."""
    from fenicsvoid.orientation.eigen import fast_smallest_eigenvector

    rng = np.random.default_rng(7)
    x = rng.normal(size=(5000, 3, 3))
    s = x @ x.transpose(0, 2, 1)
    s[:50] *= 1e-30  # tiny scales as well
    v = fast_smallest_eigenvector(s)
    lam, vec = np.linalg.eigh(s)
    np.testing.assert_allclose(np.linalg.norm(v, axis=1), 1.0, atol=1e-14)
    # the same axis where λ_min is simple (sign free), so the same p pᵀ
    simple = (lam[:, 1] - lam[:, 0]) > 1e-6 * lam[:, 2]
    assert simple.mean() > 0.99
    np.testing.assert_allclose(np.abs((v * vec[:, :, 0]).sum(axis=1))[simple], 1.0, atol=1e-9)
    # an eigenvector of λ_min always: S v = λ_min v
    res = np.einsum("nij,nj->ni", s, v) - lam[:, :1] * v
    assert np.all(np.linalg.norm(res, axis=1) <= 1e-9 * lam[:, 2])
    # multiple eigenvalues: a unit vector of the eigenspace of λ_min
    for d, space in (((1.0, 1.0, 2.0), (0, 1)), ((1.0, 2.0, 2.0), (0,)),
                     ((3.0, 3.0, 3.0), (0, 1, 2)), ((0.0, 0.0, 0.0), (0, 1, 2))):
        (u,) = fast_smallest_eigenvector(np.diag(d)[None])
        assert np.linalg.norm(u[list(space)]) == pytest.approx(1.0, abs=1e-12)


def test_integration_cropped_between_passes_is_scipys_gaussian_bit_for_bit():
    """S10's ρ-Gaussian with each pass cropped to the inner range of its axis: the values of
    the whole filter restricted to the inner box, exactly (float32 as in the pipeline)."""
    from scipy import ndimage

    rng = np.random.default_rng(3)
    x = rng.standard_normal((30, 26, 34)).astype(np.float32)
    for rho, inner in ((2.0, (slice(9, 21), slice(9, 17), slice(9, 25))),
                       (1.5, (slice(0, 30), slice(3, 26), slice(0, 7))),
                       (3.0, (slice(12, 13), slice(0, 26), slice(5, 29))),
                       (2.0, (slice(4, 20),))):  # the in-memory slabs: axis 0 only
        want = ndimage.gaussian_filter(x, rho, mode="nearest")[inner]
        got = metrics._integrate(x, rho, inner)
        assert got.dtype == want.dtype and np.array_equal(got, want)
