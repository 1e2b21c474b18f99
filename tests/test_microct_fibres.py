# SPDX-License-Identifier: MIT
"""Spec 03 §7 V6–V16: fibre detection, orientation, stitching, tips and void classes.

numpy-only: every rank runs the same computation (fixed seeds).
"""

import math

import numpy as np
import pytest

from fenicsvoid import compat
from fenicsvoid.microct import analysis, features, io, metrics, segment, synthetic
from fenicsvoid.microct.parameters import BeadParameters, PipelineParameters

H = 1.4e-6
P = PipelineParameters()   # d_f = 7 µm = 5 voxels at 1.4 µm


def _angle(p, q):
    return math.degrees(math.acos(min(1.0, abs(float(np.dot(p, q))))))


def _fibres(shape, centres, directions, lengths):
    lab, truth, _ = synthetic.fibre_volume(shape, centres, directions, lengths, diameter=5.0)
    return lab, truth, features.detect_fibres(lab, spacing=H, params=P)


def test_v6_single_cylinder_direction_error():
    rng = np.random.default_rng(6)
    errors = []
    for p in rng.standard_normal((20, 3)):
        p /= np.linalg.norm(p)
        _, _, fs = _fibres((112, 112, 112), [[55.5, 55.5, 55.5]], [p], [100.0])
        assert len(fs.fibres) == 1
        errors.append(_angle(fs.fibres[0].direction, p))
    assert max(errors) < 0.5       # V6 tolerance
    assert np.median(errors) < 0.05  # V6 expectation


@pytest.mark.parametrize("direction, raw_extent", [((0, 0, 1), 77.0),
                                                   ((1, 1, 1), 72.7)], ids=["x", "diagonal"])
def test_v12_raw_skeleton_is_short_and_extension_restores_the_length(direction, raw_extent):
    lab, truth, fs = _fibres((100, 100, 100), [[50, 50, 50]], [direction], [80.0])
    p = np.array(direction, float) / np.linalg.norm(direction)
    skel = np.argwhere(compat.skeletonize_3d(lab == 1))
    t = skel @ p
    assert t.max() - t.min() == pytest.approx(raw_extent, abs=2.0)     # V12 ± 2 voxels
    assert fs.fibres[0].length == pytest.approx(80.0, abs=2.0)         # after S5(g)


def test_v7_aligned_fibres_give_a11_one():
    centres = [[20, 20, 60], [20, 40, 60], [40, 20, 60], [40, 40, 60]]
    lab, _, fs = _fibres((60, 60, 120), centres, [[0, 0, 1]] * 4, [60.0, 80, 100, 40])
    ch = analysis.characterise(lab, spacing=H, axes="zyx", params=P)
    a = ch.metrics["orientation_tensor"]            # array axis n is physical x
    assert a == pytest.approx(np.diag([1.0, 0.0, 0.0]), abs=1e-3)
    assert ch.metrics["fibre_count"] == 4


def test_v8_length_weighting():
    lab, _, _ = _fibres((100, 100, 120), [[30, 50, 60], [70, 50, 60]], [[0, 0, 1], [1, 0, 0]],
                        [80.0, 40.0])
    a = analysis.characterise(lab, spacing=H, params=P).metrics["orientation_tensor"]
    assert a[0, 0] == pytest.approx(2 / 3, abs=1e-2)   # ∥x, length 2L
    assert a[2, 2] == pytest.approx(1 / 3, abs=1e-2)   # ∥z, length L


@pytest.mark.parametrize("theta_deg", [0.0, 30.0, 60.0])
def test_v9_fibres_in_the_xz_plane(theta_deg):
    th = math.radians(theta_deg)
    p_xyz = np.array([math.sin(th), 0.0, math.cos(th)])
    p_idx = p_xyz[[2, 1, 0]]                         # axes "zyx": index (z, y, x)
    lab, _, _ = _fibres((100, 60, 100), [[50, 15, 50], [50, 30, 50], [50, 45, 50]],
                        [p_idx] * 3, [70.0] * 3)
    a = analysis.characterise(lab, spacing=H, params=P).metrics["orientation_tensor"]
    assert a[2, 2] == pytest.approx(math.cos(th) ** 2, abs=1e-2)
    assert a[0, 0] == pytest.approx(math.sin(th) ** 2, abs=1e-2)
    assert a[0, 2] == pytest.approx(math.sin(th) * math.cos(th), abs=1e-2)
    assert a[1, 1] == pytest.approx(0.0, abs=1e-2)


@pytest.mark.parametrize("law, expected, sd_coeff", [
    ("isotropic", np.full(3, 1 / 3), 0.298),   # V10: SD(a_kk) = sqrt(4/45)/sqrt(n)
    ("xz", np.array([0.5, 0.0, 0.5]), 0.354)])  # V11: SD = 0.354/sqrt(n)
def test_v10_v11_random_fibres(law, expected, sd_coeff):
    bead = synthetic.synthetic_bead(BeadParameters(
        size=96, aspect_ratio=6.0, fibre_fraction=0.05, void_fraction=0.0, orientation=law,
        gap=1.0, noise=0.0, seed=10))
    ch = analysis.characterise(bead.labels, spacing=H, params=P)
    n = ch.metrics["fibre_count"]
    assert n == len(bead.fibre_table["length"])
    a = ch.metrics["orientation_tensor"]
    realised = bead.orientation_tensor
    # the estimator: within 3 SD of the law (fibres clipped at the faces weigh less, so the
    # equal-length SD is an approximation)
    sd = sd_coeff / math.sqrt(n)
    for k in range(3):
        if expected[k] > 0:
            assert abs(realised[k, k] - expected[k]) < 3 * sd
        else:
            assert abs(a[k, k]) < 1e-2                  # in-plane law: a_yy = 0 (V9 tol.)
    # the measurement against the placed fibres: PCA and the +1-voxel length bias of
    # short clipped fibres (r = 6, l = 30 voxels)
    assert np.abs(a - realised).max() < 0.02
    assert np.trace(a) == pytest.approx(1.0, abs=1e-12)
    assert np.linalg.eigvalsh(a).min() >= -1e-12


def test_v16_touching_parallel_fibres_are_separated():
    lab, _, fs = _fibres((40, 40, 120), [[20, 20, 60], [20, 25, 60]], [[0, 0, 1]] * 2,
                         [80.0, 80.0])
    assert len(features.label_components(lab == 1)[0].max(keepdims=True)) == 1
    assert features.label_components(lab == 1)[1] == 1       # one component ...
    assert len(fs.fibres) == 2 and fs.clusters == 1          # ... two fibres (Frangi)
    for f in fs.fibres:
        assert _angle(f.direction, [0, 0, 1]) < 0.5
        assert f.length == pytest.approx(80.0, abs=2.0)


def test_v16_x_crossing_gives_two_fibres_with_their_directions():
    lab, _, fs = _fibres((40, 120, 120), [[20, 60, 60]] * 2, [[0, 0, 1], [0, 1, 0]],
                         [80.0, 80.0])
    assert len(fs.fibres) == 2 and fs.stitches == 2
    dirs = sorted(np.argmax(np.abs(f.direction)) for f in fs.fibres)
    assert dirs == [1, 2]
    for f in fs.fibres:
        axis = np.eye(3)[np.argmax(np.abs(f.direction))]
        assert _angle(f.direction, axis) < 0.5
        assert f.length == pytest.approx(80.0, abs=2.0)
    a = analysis.characterise(lab, spacing=H, params=P).metrics["orientation_tensor"]
    assert a == pytest.approx(np.diag([0.5, 0.5, 0.0]), abs=1e-2)   # index (z,y,x) → x, y


def test_v16_x_crossing_on_grey_intensity_gives_the_same_fibres():
    """S5(a) with fibre_intensity = "grey" on a blurred (σ_b = 1), noisy (σ_n = 0.02) render:
    the crossing goes through Frangi on the stretched grey and gives the two fibres with the
    directions and lengths of the distance-transform route (±2 voxels as above)."""
    lab, _, _ = synthetic.fibre_volume((40, 120, 120), [[20, 60, 60]] * 2, [[0, 0, 1], [0, 1, 0]],
                                       [80.0, 80.0], diameter=5.0)
    grey = synthetic.render_grey(lab, blur=1.0, noise=0.02, dtype="float32",
                                 rng=np.random.default_rng(0))
    fs = features.detect_fibres(lab, spacing=H, params=PipelineParameters(
        fibre_intensity="grey"), grey=grey)
    assert len(fs.fibres) == 2 and fs.clusters == 1
    for f, axis in zip(sorted(fs.fibres, key=lambda f: np.argmax(np.abs(f.direction))),
                       np.eye(3)[1:], strict=True):
        assert _angle(f.direction, axis) < 0.5
        assert f.length == pytest.approx(80.0, abs=2.0)


@pytest.mark.parametrize("region, expected", [("fibre", "matrix"), ("phase", "matrix"),
                                              ("ball", "tip")])
def test_tip_region_choices_for_a_void_beyond_the_tip(region, expected):
    """A5: a void 2 voxels beyond a fibre end (beyond the contact gap of 1) but inside the tip
    ball (r_tip = 7): a tip void only when the tip region is the whole ball."""
    shape = (60, 60, 60)
    lab, _, _ = synthetic.fibre_volume(shape, [[30, 30, 20]], [[0, 0, 1]], [20.0], diameter=5.0)
    flat = lab.ravel()
    idx = synthetic.spheroid_voxels(shape, [30, 30, 34.5], [0, 0, 1], 2.0, 2.0)
    flat[idx[flat[idx] == 0]] = 2
    assert np.nonzero(lab == 2)[2].min() - np.nonzero(lab == 1)[2].max() == 3   # 2-voxel gap
    m = analysis.characterise(lab, spacing=H, params=PipelineParameters(
        tip_region=region, tip_radius=7.0)).metrics
    counts = {"tip": 0, "fibre_not_tip": 0, "matrix": 0}
    counts[expected] = 1
    assert m["void_count_by_class"] == counts


def test_v16_fibre_cut_by_a_two_voxel_gap_is_stitched():
    lab, _, _ = _fibres((40, 40, 120), [[20, 20, 60]], [[0, 0, 1]], [80.0])
    lab[:, :, 59:61] = 0
    assert features.label_components(lab == 1)[1] == 2
    fs = features.detect_fibres(lab, spacing=H, params=P)
    assert len(fs.fibres) == 1 and fs.stitches == 1
    assert fs.fibres[0].length == pytest.approx(80.0, abs=2.0)


def _line(x, y, z0, z1):
    z = np.arange(z0, z1 + 1, dtype=float)
    return np.column_stack([np.full_like(z, x), np.full_like(z, y), z])


def test_parallel_ridges_of_one_fibre_are_merged_before_stitching():
    """Frangi on a noisy cluster (scikit-image 0.25) left one fibre as a long ridge, two
    parallel 3-point ridges 2 voxels apart beyond its end and a collinear piece past them.
    Stitching alone joins the two twins side by side (their 2-voxel gap is the shortest)
    and the chain splits into two fibres; merged first, the twins are one piece and the
    chain is one fibre spanning all of them."""
    d_f = P.fibre_diameter_voxels(H)                       # 5 voxels
    pieces = [_line(20, 20, 30, 80), _line(19, 20, 26, 28), _line(21, 20, 26, 28),
              _line(21, 20, 12, 23)]
    frags = [features.Fragment(c, 1) for c in pieces]
    merged, merges = features._merge_overlaps(frags, P, d_f)
    assert merges == 1 and len(merged) == 3
    parent, joins, find = features._stitch(merged, P, d_f)
    assert len({find(i) for i in range(3)}) == 1 and len(joins) == 2
    _, joins_alone, find_alone = features._stitch(frags, P, d_f)
    assert len({find_alone(i) for i in range(4)}) == 2    # the defect the merge removes


def test_fibres_in_line_contact_and_end_to_end_pieces_are_not_merged():
    """Two parallel fibres in line contact (axes d_f apart) stay two; collinear pieces that
    do not overlap by more than a voxel are left to the stitching (they have a gap)."""
    d_f = P.fibre_diameter_voxels(H)
    def frags(a, b, component_b=1):
        return [features.Fragment(_line(*a), 1), features.Fragment(_line(*b), component_b)]

    assert features._merge_overlaps(frags((20, 20, 10, 60), (25, 20, 20, 70)), P, d_f)[1] == 0
    assert features._merge_overlaps(frags((20, 20, 10, 40), (20, 21, 41, 70)), P, d_f)[1] == 0
    other = frags((20, 20, 10, 60), (21, 20, 20, 40), component_b=2)
    assert features._merge_overlaps(other, P, d_f)[1] == 0   # another component


# ----------------------------------------------------------------------------- tips


def _tip_scene():
    """V13: four fibres, voids (i) at tips, (ii) on a flank, (iii) in the matrix; gaps ≥ 3."""
    shape = (96, 96, 96)
    centres = [[30, 30, 48], [66, 30, 48], [48, 70, 40], [48, 66, 70]]
    dirs = [[0, 0, 1], [0, 0.6, 0.8], [1, 0, 0], [0.6, 0.8, 0]]
    lengths = [60.0, 50.0, 50.0, 40.0]
    lab, truth, table = synthetic.fibre_volume(shape, centres, dirs, lengths, diameter=5.0)
    flat = lab.ravel()

    def void(centre, radius):
        idx = synthetic.spheroid_voxels(shape, centre, [0, 0, 1], radius, radius)
        idx = idx[flat[idx] == 0]
        flat[idx] = 2

    c0, p0 = table["centre"][0], table["direction"][0]
    void(c0 + p0 * (30 + 2.0), 5.0)          # (i) tip void at fibre 0, + end
    c1, p1 = table["centre"][1], table["direction"][1]
    void(c1 - p1 * (25 + 1.5), 4.0)          # (i) tip void at fibre 1, − end
    c2 = table["centre"][2]
    void(c2 + np.array([0, 2.5 + 3.0, 0]), 4.0)   # (ii) flank void, mid-length of fibre 2
    for c in ([12, 80, 12], [80, 12, 80], [50, 48, 20], [84, 84, 30]):
        void(np.array(c, float), 2.5)        # (iii) matrix voids, far from fibres
    return lab, truth


KEYS = ("theta_vm", "theta_vt", "theta_vf", "theta_ft", "theta_ft_count")


def test_v13_tip_scene_on_labels_equals_ground_truth():
    lab, truth = _tip_scene()
    got = analysis.characterise(lab, spacing=H, params=P).metrics
    ref = analysis.characterise(lab, spacing=H, params=P, fibres=truth).metrics
    for key in KEYS:
        assert got[key] == ref[key], key
    assert got["void_count_by_class"] == {"tip": 2, "fibre_not_tip": 1, "matrix": 4}
    assert got["theta_ft_count"] == 0.5
    assert got["theta_vt"] <= got["theta_vf"]


def test_v13_grey_tip_scene_within_one_point_of_its_labels():
    """V13 on grey, σ_n = 0.05 (k-means thresholds, 3σ from the levels): the contact fractions
    of the segmented grey volume within 1 point of those of its true labels (same pipeline).

    The tip scene of V13 (fibres with voids at tips, on flanks and in the matrix, gaps ≥ 3
    voxels) with realistic fractions (ϑ_f 4 %, ϑ_v 11 %): with the labelled tip scene's 0.5 %
    fibre and 0.1 % void, k-means and multi-Otsu both split the matrix peak (the global optimum
    of the SSE, a property of the criterion). Every fibre end lies ≥ 10 voxels inside the faces,
    so no end sits at the 5-voxel S7 border rule, where a sub-voxel shift by noise flips a tip
    (and a whole tip void) between classes — a discontinuity of the rule, not an error. Specks
    of 1–2 voxels created by 3σ noise (0.13 % of the matrix voxels each way) are left out by
    ``min_fibre_voxels = 10`` and ``min_void_voxels = 3``; ϑ_ft's V_f is over the fibres
    analysed, so the fibre specks do not dilute it (they cost 2 points before).

    The count-based ϑ_ft moves by 1/n for every fibre detected differently (2.2 points for the
    46 fibres here): the fibre count must be exact for it to hold to one point. On scikit-image
    0.25 one fibre of this scene leaves Frangi as parallel twin ridges beyond a long one, which
    stitching alone split into two fibres (47, ϑ_ft_count −1.8 points) until overlapping
    collinear fragments were merged first (46 on 0.19 and 0.25).
    """
    params = PipelineParameters(min_fibre_voxels=10, min_void_voxels=3)
    bead = synthetic.synthetic_bead(size=96, seed=13, noise=0.05, dtype="float32",
                                    interior_margin=10, aspect_ratio=8.0, fibre_fraction=0.04,
                                    gap=3.0)
    seg = segment.segment_phases(bead.grey, method="kmeans")
    got = analysis.characterise(seg.labels, spacing=H, params=params).metrics
    ref = analysis.characterise(bead.labels, spacing=H, params=params).metrics
    assert got["void_count_by_class"]["tip"] > 10 and got["theta_vm"] > 0.01  # all classes
    for key in KEYS:
        assert got[key] == pytest.approx(ref[key], abs=0.01), key
    assert got["fibre_count"] == ref["fibre_count"]


def test_interior_margin_keeps_every_fibre_end_inside():
    bead = synthetic.synthetic_bead(size=64, seed=2, interior_margin=6, aspect_ratio=6.0,
                                    fibre_fraction=0.03, void_fraction=0.0)
    t = bead.fibre_table
    ends = np.concatenate([t["centre"] - t["direction"] * t["length"][:, None] / 2,
                           t["centre"] + t["direction"] * t["length"][:, None] / 2])
    assert len(t["length"]) > 5
    assert ends.min() >= 6 and ends.max() <= 64 - 1 - 6
    np.testing.assert_allclose(t["clipped_length"], t["length"])   # nothing leaves the ROI
    assert bead.labels[[0, -1]].max() == 0 and bead.labels[:, [0, -1]].max() == 0


def test_v14_tip_at_the_roi_face_is_excluded():
    shape = (60, 60, 60)
    lab, _, table = synthetic.fibre_volume(shape, [[30, 30, 20]], [[0, 0, 1]], [40.0])
    assert lab[30, 30, 0] == 1                        # the fibre leaves through the face n = 0
    flat = lab.ravel()
    idx = synthetic.spheroid_voxels(shape, [30, 35.4, 3], [0, 0, 1], 3.0, 3.0)
    flat[idx[flat[idx] == 0]] = 2                     # void on the flank at the face end
    ch = analysis.characterise(lab, spacing=H, params=P)
    assert ch.tips.valid.sum() == 1 and not ch.tips.valid[np.argmin(ch.tips.point[:, 2])]
    assert ch.metrics["void_count_by_class"] == {"tip": 0, "fibre_not_tip": 1, "matrix": 0}


def test_v15_short_fragment_is_a_tip_as_a_whole():
    lab = np.zeros((40, 40, 40), np.uint8)
    lab[15:20, 15:20, 15:25] = 1                      # 5×5×10 voxels: AR_cov = 2
    lab[20:23, 16:19, 18:21] = 2                      # void on its flank (face contact)
    ch = analysis.characterise(lab, spacing=H, params=P)
    assert ch.tips.whole.tolist() == [True]
    assert ch.fibres.fibres[0].fragment_aspect_ratio == pytest.approx(
        math.sqrt((100 - 1) / 12 / ((25 - 1) / 12)), rel=1e-12)   # sqrt(var_10 / var_5)
    assert ch.metrics["void_count_by_class"] == {"tip": 1, "fibre_not_tip": 0, "matrix": 0}


def test_results_are_unchanged_by_a_90_degree_rotation_with_the_axes():
    lab, _ = _tip_scene()
    ch = analysis.characterise(lab, spacing=H, axes="zyx", params=P)
    rot = np.ascontiguousarray(np.rot90(lab, 1, axes=(1, 2)))   # new axis 1 = −x, axis 2 = y
    assert np.array_equal(io.to_xyz(rot, "z-xy"), io.to_xyz(lab, "zyx"))
    cr = analysis.characterise(rot, spacing=H, axes="z-xy", params=P)
    m, r = ch.metrics, cr.metrics
    for key in ("volume_fractions", "void_count", "void_count_by_class", "fibre_count"):
        assert m[key] == r[key], key
    for key in KEYS:
        assert m[key] == pytest.approx(r[key], abs=1e-12), key
    # skeletons of the rotated voxels are not bit-identical (Lee thinning visits in index
    # order): V6's 0.5° direction tolerance bounds the tensor difference by sin(1°) ≈ 0.02
    assert r["orientation_tensor"] == pytest.approx(m["orientation_tensor"], abs=0.02)


# ----------------------------------------------------------------------------- §4.6 segments


def test_spectral_split_of_straight_and_bent_skeletons():
    """§4.6 option: a straight skeleton stays one segment (exact direction and length); an
    L-shaped one (legs 30 along z and 24 along y) is cut into pieces straight within
    straight_tol whose length-weighted tensor is that of the legs, diag(0, 24, 30)/54, to
    within the one piece that may straddle the corner: straight within tol = 1 voxel, its legs
    u, v obey uv/√(u² + v²) ≲ 2, so it is ≲ 5.6 voxels long and moves a_ij by ≲ 5.6·½/54 =
    0.052 (measured: a 4.6-voxel piece at 27°, a_yz = 0.035)."""
    leg_z = np.array([[0.0, 0.0, z] for z in range(30)])
    leg_y = np.array([[0.0, y, 29.0] for y in range(1, 25)])
    [(p, length)] = features.spectral_segments(leg_z, width=5.0)
    assert abs(p[2]) == pytest.approx(1.0, abs=1e-12) and length == pytest.approx(30.0)
    pieces = features.spectral_segments(np.vstack([leg_z, leg_y]), tol=1.0, width=5.0)
    assert len(pieces) >= 2
    p = np.array([q for q, _ in pieces])
    w = np.array([length for _, length in pieces])
    a = np.einsum("k,ki,kj->ij", w / w.sum(), p, p)
    assert a == pytest.approx(np.diag([0.0, 24.0, 30.0]) / 54.0, abs=0.055)
    assert w.sum() == pytest.approx(54.0, rel=0.05)


def test_spectral_split_orientation_of_a_bead_matches_the_truth():
    """On a bead of near-straight fibres both splits give the placed fibres' tensor (the
    length-weighted a of the drawn axes) within 0.02 (measured 0.008 for both at 96³)."""
    bead = synthetic.synthetic_bead(size=96, seed=1, void_fraction=0.0)
    ref, _ = metrics.orientation_tensors(bead.fibre_table["direction"],
                                         bead.fibre_table["clipped_length"])
    ref = io.index_to_physical(ref, "zyx", order=2)
    params = PipelineParameters(segment_split="spectral", structure_rho=0.0)
    a = np.asarray(analysis.characterise(bead.labels, spacing=H, params=params)
                   .metrics["orientation_tensor"])
    assert np.abs(a - ref).max() < 0.02
    with pytest.raises(ValueError, match="segment_split"):
        PipelineParameters(segment_split="kmeans")


@pytest.mark.parametrize("gap", [1, 2, 3])
def test_dilation_by_the_box_is_the_iterated_cube(gap):
    from scipy import ndimage

    rng = np.random.default_rng(gap)
    for shape in ((1, 6, 7), (9, 5, 11), (23, 17, 30)):
        mask = rng.random(shape) < 0.03
        mask[0, 0, 0] = mask[-1, -1, -1] = True  # corners: nothing wraps or leaks
        want = ndimage.binary_dilation(mask, structure=np.ones((3, 3, 3), bool),
                                       iterations=gap)
        assert np.array_equal(features.dilate(mask, gap), want)


def test_a_shared_component_goes_to_the_nearest_skeleton_voxel():
    """S5 h: two crossing fibres in one component; one lone fibre whole to itself."""
    lab = np.zeros((30, 30, 40), np.uint8)
    lab[10:14, 5:25, 18:22] = 1   # along y
    lab[10:14, 13:17, 2:38] = 1   # along x, crossing it
    lab[22:26, 3:27, 5:9] = 1     # apart
    comp, _ = features.label_components(lab == 1, connectivity=26)
    from scipy import ndimage

    slices = ndimage.find_objects(comp)
    y = np.column_stack([np.full(20, 11.5), np.arange(5, 25), np.full(20, 19.5)])
    x = np.column_stack([np.full(36, 11.5), np.full(36, 14.5), np.arange(2, 38)])
    lone = np.column_stack([np.full(24, 23.5), np.arange(3, 27), np.full(24, 6.5)])
    from types import SimpleNamespace

    fibres = [SimpleNamespace(skeleton=s) for s in (y, x, lone)]  # S5 h reads the skeleton
    fid = features.assign_fibre_voxels(comp, fibres, slices)
    assert set(np.unique(fid[comp == comp[23, 10, 6]])) == {3}
    # brute force: the nearest rounded skeleton voxel (the later fibre where both coincide)
    skel = {}
    for k, s in enumerate((y, x), start=1):
        for q in np.rint(s).astype(int):
            if comp[tuple(q)] > 0:
                skel[tuple(q)] = k
    pts = np.array(list(skel))
    ks = np.array(list(skel.values()))
    vox = np.argwhere(comp == comp[11, 14, 3])
    d = ((vox[:, None, :] - pts[None, :, :]) ** 2).sum(-1)
    best = d.min(axis=1)
    got = fid[tuple(vox.T)]
    # the fibre given is one whose skeleton voxel is at the least distance
    assert all(best[i] == d[i][ks == got[i]].min() for i in range(len(vox)))
    assert np.count_nonzero(got == 1) > 200 and np.count_nonzero(got == 2) > 400


def test_skeleton_segments_are_the_labelled_pieces_between_branch_voxels():
    """split_at_branches on the skeleton's voxels equals the dense definition (ndimage)."""
    from scipy import ndimage

    cube = np.ones((3, 3, 3), bool)

    def dense(skel, min_branch):
        count = ndimage.convolve(skel.astype(np.uint8), cube.astype(np.uint8),
                                 mode="constant") - 1
        lab, n = ndimage.label(skel & ~(skel & (count > 2)), structure=cube)
        return [np.argwhere(lab == i) for i in range(1, n + 1)
                if np.count_nonzero(lab == i) >= min_branch]

    rng = np.random.default_rng(11)
    for _ in range(200):
        skel = rng.random(tuple(rng.integers(1, 13, 3))) < rng.uniform(0.01, 0.6)
        for min_branch in (1, 3):
            want = dense(skel, min_branch)
            got = features.split_at_branches(skel, min_branch=min_branch)
            assert len(got) == len(want)
            assert all(np.array_equal(g, w) for g, w in zip(got, want, strict=True))
    # a Y: three arms meet at branch voxels; the arms are the segments
    y = np.zeros((1, 21, 21), bool)
    y[0, 10, :11] = True
    y[0, 10 + np.arange(11), 10 + np.arange(11)] = True
    y[0, 10 - np.arange(11), 10 + np.arange(11)] = True
    assert len(features.split_at_branches(y)) == 3


def test_inside_distance_equals_the_transform_of_any_padding():
    """S5 b's distance intensity on the cluster's own box: the same values as on the box padded
    by 3σ of background (the nearest outside background is one step beyond a face)."""
    from scipy import ndimage

    rng = np.random.default_rng(7)
    for trial in range(30):
        shape = tuple(rng.integers(1, 14, 3))
        mask = rng.random(shape) < rng.uniform(0.3, 1.0)
        if trial % 5 == 0:
            mask[:] = True  # no background inside: the nearest is always beyond a face
        got = features._inside_distance(mask)
        for margin in (1, 2, 9):
            want = ndimage.distance_transform_edt(np.pad(mask, margin))
            inner = tuple(slice(margin, margin + s) for s in shape)
            assert np.array_equal(got, want[inner])
    full = np.ones((5, 7, 9), bool)  # distance to the nearest face, + 1
    idx = np.indices(full.shape)
    near = np.min([np.minimum(i + 1, n - i) for i, n in zip(idx, full.shape, strict=True)],
                  axis=0)
    assert np.array_equal(features._inside_distance(full), near.astype(float))
