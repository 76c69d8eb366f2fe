"""Start transforms from the images alone (liegeo.registration.start), checked against known truth.

Every expected value here is built from how the test images were made
(known placements, known crops, known rotations), or from
``scipy.ndimage.center_of_mass`` — never from the code under test.
"""

import numpy as np
import pytest
from scipy import ndimage
from scipy.spatial.transform import Rotation

from liegeo import data, register, warp
from liegeo.data import _block_mean
from liegeo.image import Image, NonFiniteVoxelsWarning
from liegeo.registration import rms_radius
from liegeo.registration.start import (
    HOW,
    SHIFT_STEPS,
    foreground,
    image_moments,
    initial_transform,
    mass_threshold,
    principal_axis_rotations,
)

#: Accuracy asked of a registration that was captured: its own stopping
#: diameter is 0.005 mm and the CT/MRI cases here end within ~0.04 mm and
#: ~0.04°; a wrong optimum is tens of mm or degrees away, so these bounds
#: tell the two apart by orders of magnitude without being tight.
TRANSLATION_TOL_MM = 0.25
ANGLE_TOL_DEG = 0.25


def _rigid(R, t):
    d = len(R)
    T = np.eye(d + 1)
    T[:d, :d], T[:d, d] = R, t
    return T


def _rot2(deg):
    a = np.radians(deg)
    return np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])


def _errors(found, truth):
    """(rotation angle in degrees, translation norm in mm) of ``truth⁻¹ · found``."""
    E = np.linalg.inv(truth) @ found
    d = len(E) - 1
    angle = (np.degrees(abs(np.arctan2(E[1, 0], E[0, 0]))) if d == 2
             else np.degrees(Rotation.from_matrix(E[:3, :3]).magnitude()))
    return angle, float(np.linalg.norm(E[:d, d]))


def _blob(shape, rng):
    """A lopsided positive object (no symmetry), zero background."""
    a = np.zeros(shape)
    a[tuple(slice(2, n - 2) for n in shape)] = rng.random(tuple(n - 4 for n in shape)) + 0.5
    a[(slice(2, 5),) * len(shape)] += 3.0                   # a bright corner
    return a


# --------------------------------------------------------------- centres of mass
@pytest.mark.parametrize("spacing", [(1.0, 1.0), (0.5, 2.0), (0.7, 1.3, 2.0)])
def test_centre_of_mass_recovers_a_known_placement_exactly(spacing):
    rng = np.random.default_rng(3)
    d = len(spacing)
    obj = _blob((7, 9, 5)[:d], rng)
    fixed_shape, moving_shape = (40, 36, 30)[:d], (31, 44, 25)[:d]
    at_f, at_m = (3, 20, 11)[:d], (17, 6, 14)[:d]           # where the object sits (voxels)
    f, m = np.zeros(fixed_shape), np.zeros(moving_shape)
    f[tuple(slice(a, a + n) for a, n in zip(at_f, obj.shape, strict=True))] = obj
    m[tuple(slice(a, a + n) for a, n in zip(at_m, obj.shape, strict=True))] = obj
    F, M = Image(f, spacing), Image(m, spacing)
    T = initial_transform(F, M, "centre-of-mass")
    # fixed voxel i ↔ moving voxel i − at_f + at_m; in centred mm coordinates:
    truth = np.asarray(spacing) * (np.subtract(at_m, at_f) + (np.subtract(fixed_shape, 1)
                                                            - np.subtract(moving_shape, 1)) / 2)
    np.testing.assert_allclose(T[:d, :d], np.eye(d), atol=0)
    np.testing.assert_allclose(T[:d, d], truth, atol=1e-9)
    # the centre itself, against scipy's centre of mass (array indices → centred mm)
    c, _ = image_moments(F)
    ref = (np.array(ndimage.center_of_mass(f)) - (np.array(fixed_shape) - 1) / 2) * spacing
    np.testing.assert_allclose(c, ref, atol=1e-9)


def test_the_start_has_register_s_direction_warping_moving_onto_fixed():
    # warp(moving, T, reference=fixed) must give back the fixed image (liegeo.warp's convention)
    rng = np.random.default_rng(4)
    obj = _blob((9, 12), rng)
    f, m = np.zeros((40, 40)), np.zeros((50, 46))
    f[5:14, 20:32] = obj
    m[30:39, 4:16] = obj
    F, M = Image(f, (1.0, 2.0)), Image(m, (1.0, 2.0))
    T = initial_transform(F, M, "centre-of-mass")
    back, inside = warp(M, T, reference=F, fill=0.0)
    assert inside[5:14, 20:32].all()                          # the object lands inside
    np.testing.assert_allclose(back.array[inside], f[inside], atol=1e-5)  # whole voxels: exact
    wrong, _ = warp(M, np.linalg.inv(T), reference=F, fill=0.0)   # the other direction
    assert np.abs(wrong.array[7:12, 22:30] - obj[2:-2, 2:-2]).min() > 0.4   # misses it


def test_identity_and_centre_are_register_s_own_start():
    F = Image(np.random.default_rng(0).random((20, 30)), (1.0, 0.5))
    M = Image(np.random.default_rng(1).random((25, 18)), 2.0)
    for how in ("identity", "centre"):
        np.testing.assert_array_equal(initial_transform(F, M, how), np.eye(3))


# --------------------------------------------------------------- principal axes
@pytest.mark.parametrize("d", [2, 3])
def test_principal_axis_rotations_are_the_proper_sign_choices_and_contain_the_truth(d):
    A = np.diag([9.0, 4.0, 1.0][:d])                             # distinct moments
    R = Rotation.random(random_state=2).as_matrix() if d == 3 else _rot2(70)
    out = principal_axis_rotations(A, R @ A @ R.T)
    assert len(out) == 2 ** (d - 1)
    for Q in out:
        np.testing.assert_allclose(Q @ Q.T, np.eye(d), atol=1e-12)
        assert np.linalg.det(Q) == pytest.approx(1.0)
    assert min(np.abs(Q - R).max() for Q in out) < 1e-9


def _mri_slice_padded():
    img = data.mri_t1("slice", 2)
    return Image(np.pad(img.array, 20), img.spacing, "fixed")


@pytest.mark.parametrize("deg", [60, 75, 90, -80])
def test_moments_start_recovers_large_rotations_in_2d(deg):
    F = _mri_slice_padded()
    truth = _rigid(_rot2(deg), [6.0, -9.0])
    M = Image(warp(F, np.linalg.inv(truth), fill=0.0)[0].array, F.spacing, "moving")
    T0 = initial_transform(F, M, "moments")
    assert _errors(T0, truth)[0] < 10.0                       # the moments alone: close
    # ranked with the compiled kernel (register's choice): the same candidate, to the bit
    np.testing.assert_array_equal(initial_transform(F, M, "moments", fast=True), T0)
    res = register(F, M, "SE2", init=T0, progress=False)
    angle, shift = _errors(res.matrix, truth)
    assert angle < ANGLE_TOL_DEG and shift < TRANSLATION_TOL_MM


def test_plain_register_misses_the_minus_80_degree_case_the_moments_start_catches():
    F = _mri_slice_padded()
    truth = _rigid(_rot2(-80), [6.0, -9.0])
    M = Image(warp(F, np.linalg.inv(truth), fill=0.0)[0].array, F.spacing, "moving")
    # from the identity (register's default start is now the moments'); and it says so
    from liegeo.errors import WrongOptimumWarning

    with pytest.warns(WrongOptimumWarning):
        res = register(F, M, "SE2", init="identity", progress=False)
    angle, _ = _errors(res.matrix, truth)
    assert angle > 30.0                                       # measured: 87.7° off
    assert not res.converged


@pytest.mark.slow
@pytest.mark.parametrize("deg, seed", [(60, 0), (90, 1)])
def test_moments_start_recovers_large_rotations_in_3d(deg, seed):
    img = data.mri_t1("volume", 2)
    F = Image(np.pad(img.array, 12), img.spacing, "fixed")
    axis = np.random.default_rng(seed).normal(size=3)
    R = Rotation.from_rotvec(np.radians(deg) * axis / np.linalg.norm(axis)).as_matrix()
    truth = _rigid(R, [5.0, -4.0, 3.0])
    M = Image(warp(F, np.linalg.inv(truth), fill=0.0)[0].array, F.spacing, "moving")
    T0 = initial_transform(F, M, "moments")
    assert _errors(T0, truth)[0] < 15.0
    res = register(F, M, "SE3", init=T0, progress=False)
    angle, shift = _errors(res.matrix, truth)
    assert angle < ANGLE_TOL_DEG and shift < TRANSLATION_TOL_MM


# --------------------------------------------------------------- fields of view
def _ct_256():
    raw = data.ct_head(full=True)
    return _block_mean(raw.array, 2), 2 * raw.spacing[0]


def _crop_case(a, s, start, size):
    """Fixed: the array less a 20-voxel border; moving: the crop ``start``/``size``; truth."""
    fs, fz = (20, 20), tuple(n - 40 for n in a.shape)
    F = Image(a[20:20 + fz[0], 20:20 + fz[1]], s, "fixed")
    M = Image(a[start[0]:start[0] + size[0], start[1]:start[1] + size[1]], s, "moving crop")
    t = s * (np.subtract(fs, start) + (np.subtract(fz, 1) - np.subtract(size, 1)) / 2)
    return F, M, _rigid(np.eye(2), t)


def test_off_centre_crop_plain_register_lands_wrong_and_the_moments_start_recovers_it():
    a, s = _ct_256()
    F, M, truth = _crop_case(a, s, (103, 72), (150, 157))    # truth (−43.1, −19.4) mm
    from liegeo.errors import WrongOptimumWarning

    # plain-bin MI (histogram="plain"): from the identity it lands 19.5 mm off; the default
    # Parzen MI recovers this crop from the identity too (0.009 mm, docs/PERFORMANCE.md §6b)
    with pytest.warns(WrongOptimumWarning, match="no rotation"):          # and says so
        plain = register(F, M, "SE2", init="identity", progress=False,
                         histogram="plain").matrix
    assert _errors(plain, truth)[1] > 5.0                                    # 19.5 mm
    res = register(F, M, "SE2", init=initial_transform(F, M, "moments"), progress=False,
                   histogram="plain")
    angle, shift = _errors(res.matrix, truth)
    assert angle < ANGLE_TOL_DEG and shift < TRANSLATION_TOL_MM


# (source, crop start, crop size): the moments' centre of mass is biased by the
# crop in the first two (measured 24 and 11 mm off after registration), plain
# register fails on the last three; the search recovers all.
CROPS = [("ct", (8, 2), (138, 120)), ("mri", (2, 42), (90, 156)),
         ("mri", (0, 15), (104, 107)), ("mri", (52, 2), (104, 155)),
         ("ct", (103, 72), (150, 157))]


@pytest.mark.parametrize("source, start, size", CROPS)
def test_search_start_recovers_off_centre_crops(source, start, size):
    a, s = _ct_256() if source == "ct" else (data.mri_t1("slice", 1).array, 1.0)
    F, M, truth = _crop_case(a, s, start, size)
    res = register(F, M, "SE2", init=initial_transform(F, M, "search"), progress=False)
    angle, shift = _errors(res.matrix, truth)
    assert angle < ANGLE_TOL_DEG and shift < TRANSLATION_TOL_MM


def test_search_start_recovers_a_rotated_off_centre_crop():
    a, s = data.mri_t1("slice", 1).array, 1.0
    F, M0, crop = _crop_case(a, s, (30, 20), (130, 150))
    turn = _rigid(_rot2(70), [0.0, 0.0])                      # and turn the crop by 70°
    big = Image(np.pad(M0.array, 30), s)
    M = Image(warp(big, np.linalg.inv(turn), fill=0.0)[0].array, s, "turned crop")
    truth = turn @ crop
    res = register(F, M, "SE2", init=initial_transform(F, M, "search"), progress=False)
    angle, shift = _errors(res.matrix, truth)
    assert angle < ANGLE_TOL_DEG and shift < TRANSLATION_TOL_MM


# Off-centre crops the old default start ("identity", "moments": best first-level MI
# kept) registered wrong, measured: turned by −162° (42 mm off), by 159° (11 mm), and
# unturned 15 mm off (benchmarks/bench_initialise.py).
HARD_CROPS = [("mri", (0, 15), (104, 107)), ("mri", (2, 42), (90, 156)),
              ("ct", (8, 2), (159, 153))]


@pytest.mark.parametrize("source, start, size", HARD_CROPS)
def test_the_default_start_recovers_crops_the_old_default_missed(source, start, size):
    import warnings

    from liegeo.errors import WrongOptimumWarning

    a, s = _ct_256() if source == "ct" else (data.mri_t1("slice", 1).array, 1.0)
    F, M, truth = _crop_case(a, s, start, size)
    # the starts compared with the estimator they were measured with (plain bins: the
    # Parzen MI, register's default since, recovers some of these from the old start too)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", WrongOptimumWarning)
        old = register(F, M, "SE2", init=("identity", "moments"), progress=False,
                       histogram="plain")
    assert max(_errors(old.matrix, truth)) > 5.0              # the case is hard
    for histogram in ("plain", "parzen"):                       # the new start; the default
        with warnings.catch_warnings():
            warnings.simplefilter("error", WrongOptimumWarning)    # and nothing is reported
            res = register(F, M, "SE2", progress=False, histogram=histogram)
        angle, shift = _errors(res.matrix, truth)
        assert angle < ANGLE_TOL_DEG and shift < TRANSLATION_TOL_MM, histogram
        assert res.converged


@pytest.mark.parametrize("source, start, size", HARD_CROPS)
def test_shift_start_is_within_a_grid_cell_of_the_crop_s_translation(source, start, size):
    a, s = _ct_256() if source == "ct" else (data.mri_t1("slice", 1).array, 1.0)
    F, M, truth = _crop_case(a, s, start, size)
    T = initial_transform(F, M, "shift")
    np.testing.assert_array_equal(T[:2, :2], np.eye(2))       # a pure translation
    # the grid's points are L/k apart: the nearest is within half a cell's diagonal of
    # the truth; the one picked may be its neighbour (the coarse NMI is flat near the
    # peak), so within one and a half diagonals
    cell = rms_radius(F) / SHIFT_STEPS[2]
    assert np.linalg.norm(T[:2, 2] - truth[:2, 2]) < 1.5 * np.sqrt(2) * cell


@pytest.mark.parametrize("source, start, size", HARD_CROPS)
def test_refine_translation_climbs_towards_the_crop_s_translation(source, start, size):
    from liegeo.registration import downsample
    from liegeo.registration.start import (
        SHIFT_FACTOR,
        SHIFT_SAMPLES,
        coarse_factor,
        coarse_mi,
        refine_translation,
    )

    a, s = _ct_256() if source == "ct" else (data.mri_t1("slice", 1).array, 1.0)
    F, M, truth = _crop_case(a, s, start, size)
    T = initial_transform(F, M, "shift")
    f = coarse_factor(F, M, SHIFT_FACTOR)
    mi = coarse_mi(downsample(F, f), downsample(M, f), SHIFT_SAMPLES)
    step = rms_radius(F) / SHIFT_STEPS[2]
    U, _ = refine_translation(mi, T, step)
    np.testing.assert_array_equal(U[:2, :2], np.eye(2))
    before = np.linalg.norm(T[:2, 2] - truth[:2, 2])
    after = np.linalg.norm(U[:2, 2] - truth[:2, 2])
    # the last grid is step/4 ≈ 4.5 mm apart: its best point is within about that of the
    # truth (measured 1.7–2.6 mm, from 4.2–12.1 mm)
    assert after < min(before, step / 4)


def test_a_3d_off_centre_crop_the_old_default_turned_is_recovered_by_default():
    import warnings

    from liegeo.errors import WrongOptimumWarning

    a, s, b = data.mri_t1("volume", 2).array, 2.0, 6              # 98×116×94 at 2 mm
    fz = tuple(n - 2 * b for n in a.shape)
    F = Image(a[b:-b, b:-b, b:-b], s, "fixed")
    start, size = (41, 38, 41), (48, 57, 49)                      # bench_initialise 3-D crop
    M = Image(a[tuple(slice(o, o + n) for o, n in zip(start, size, strict=True))], s, "crop")
    truth = _rigid(np.eye(3), s * (b - np.array(start) + (np.subtract(fz, 1)
                                                           - np.subtract(size, 1)) / 2))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", WrongOptimumWarning)
        old = register(F, M, "SE3", init=("identity", "moments"), progress=False,
                       histogram="plain")                         # as measured (see above)
    assert _errors(old.matrix, truth)[0] > 90.0                   # measured: 137° off
    for histogram in ("plain", "parzen"):
        res = register(F, M, "SE3", progress=False, histogram=histogram)
        angle, shift = _errors(res.matrix, truth)
        assert angle < ANGLE_TOL_DEG and shift < TRANSLATION_TOL_MM, histogram


# --------------------------------------------------------------- bad input
def test_bad_input_is_refused_by_name():
    F = Image(np.random.default_rng(0).random((10, 10)))
    with pytest.raises(ValueError, match=r"how must be one of .*'moments'.*got 'pca'"):
        initial_transform(F, F, "pca")
    with pytest.raises(ValueError, match="2-D but moving image .* 3-D"):
        initial_transform(F, Image(np.ones((4, 4, 4)) + np.arange(4)), "moments")
    with pytest.raises(ValueError, match="constant"):
        initial_transform(F, Image(np.full((8, 8), 3.0), name="flat"), "centre-of-mass")
    assert set(HOW) == {"identity", "centre", "scanner", "centre-of-mass", "moments", "shift",
                        "search"}


@pytest.mark.slow
def test_search_start_recovers_a_turned_off_centre_crop_in_3d():
    a, s = data.mri_t1("volume", 2).array, 2.0                  # 98×116×94 at 2 mm
    F = Image(a[5:93, 8:108, 5:89], s, "fixed")
    start, size = (0, 30, 20), (70, 80, 70)
    crop = np.eye(4)
    crop[:3, 3] = s * (np.subtract((5, 8, 5), start)
                       + (np.subtract((88, 100, 84), 1) - np.subtract(size, 1)) / 2)
    axis = np.array([0.3, 0.8, -0.5])
    turn = _rigid(Rotation.from_rotvec(np.radians(50) * axis / np.linalg.norm(axis))
                  .as_matrix(), np.zeros(3))
    cropped = a[tuple(slice(b, b + n) for b, n in zip(start, size, strict=True))]
    M = Image(warp(Image(np.pad(cropped, 15), s), np.linalg.inv(turn), fill=0.0)[0].array, s)
    res = register(F, M, "SE3", init=initial_transform(F, M, "search"), progress=False)
    angle, shift = _errors(res.matrix, turn @ crop)
    assert angle < ANGLE_TOL_DEG and shift < TRANSLATION_TOL_MM


def test_mass_threshold_and_foreground_by_hand():
    # 90 background voxels at 0, 10 at 100, one NaN and one voxel masked invalid: the 1st
    # percentile of the valid values is 0, the threshold 0 + 5 % of (100 − 0) = 5.
    a = np.r_[np.zeros(90), np.full(10, 100.0)].reshape(10, 10)
    assert mass_threshold(Image(a)) == (0.0, 5.0)
    a[0, 0], a[9, 9] = np.nan, 100.0
    valid = np.isfinite(a)
    valid[9, 8] = False                                    # a bright voxel, but invalid
    with pytest.warns(NonFiniteVoxelsWarning, match="1 of 100"):
        image = Image(a, valid=valid)
    fg = foreground(image)
    expected = np.zeros((10, 10), bool)
    expected[9, :] = True
    expected[9, 8] = False
    np.testing.assert_array_equal(fg, expected)
    with pytest.raises(ValueError, match="constant"):
        foreground(Image(np.full((4, 4), 2.0), name="flat"))


def _brute_moments(image, k):
    """Centre and covariance (mm, mm²) by image_moments' definition, voxel by voxel: weights
    ``I − b`` at the valid voxels above ``t`` whose every index is a multiple of ``k``."""
    lo, t = mass_threshold(image)
    d = image.ndim
    idx = np.indices(image.shape).reshape(d, -1)
    valid = np.ones(image.array.size, bool) if image.valid is None else image.valid.ravel()
    a = image.array.ravel().astype(np.float64)
    read = np.all(idx % k == 0, axis=0) & valid & (a > t)
    w = np.where(read, a - lo, 0.0)
    x = (idx - (np.array(image.shape)[:, None] - 1) / 2) * np.array(image.spacing)[:, None]
    c = x @ w / w.sum()
    return c, ((x - c[:, None]) * w) @ (x - c[:, None]).T / w.sum()


@pytest.mark.parametrize("shape, spacing", [((17, 23), (0.7, 1.3)), ((23, 9), (1.0, 2.5)),
                                            ((13, 6, 10), (0.9, 1.7, 1.2)),
                                            ((7, 15, 11), (2.0, 1.0, 1.0))])
@pytest.mark.parametrize("k", [1, 2, 3])
def test_image_moments_are_the_voxel_by_voxel_weighted_moments(shape, spacing, k, monkeypatch):
    # a lopsided object (its axes not the grid's, its mass off-centre), dim voxels below
    # the threshold, invalid ones; MOMENT_VOXELS small enough to read every k-th voxel
    import liegeo.registration.start as start

    rng = np.random.default_rng(len(shape) + k)
    a = rng.random(shape) * 3.0
    a[tuple(slice(1, n // 2 + 1) for n in shape)] += 50.0 + 40.0 * rng.random()
    a[(slice(0, 3),) * len(shape)] += 120.0
    valid = rng.random(shape) > 0.1
    monkeypatch.setattr(start, "MOMENT_VOXELS", int(np.prod([-(-n // k) for n in shape])))
    for image in (Image(a, spacing), Image(a, spacing, valid=valid)):
        assert start._every_kth(image)[2] == k
        centre, cov = image_moments(image)
        ref_c, ref_cov = _brute_moments(image, k)
        # sums of ≤ 2000 float64 products in two orders: ~1e-13 of their size apart
        np.testing.assert_allclose(centre, ref_c, rtol=0, atol=1e-12 * np.abs(ref_c).max())
        np.testing.assert_allclose(cov, ref_cov, rtol=0, atol=1e-12 * np.abs(ref_cov).max())


def test_image_moments_refuses_an_image_whose_mass_it_does_not_read():
    # the only bright voxel has an odd index: reading every 2nd voxel finds no mass
    a = np.zeros((40, 40))
    a[5, 7] = 10.0
    import liegeo.registration.start as start

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(start, "MOMENT_VOXELS", 500)
        with pytest.raises(ValueError, match="no mass above its background"):
            image_moments(Image(a, name="dot"))


@pytest.mark.parametrize("fast", [True, False])
def test_scores_are_each_candidate_s_normalised_mi_and_refuse_small_overlaps(fast):
    # the grid of a "shift" start, ranked in one batch of joint histograms: each score is
    # (H(F) + H(M)) / H(F, M) of that candidate's own joint histogram (entropies from
    # scipy), -inf where it overlaps the moving image less than half the most any does
    from scipy.stats import entropy

    from liegeo.registration.start import _scores, coarse_mi

    rng = np.random.default_rng(11)
    a = ndimage.gaussian_filter(rng.random((48, 40, 36)), 2.0)
    F, M = Image(a, (1.0, 1.2, 1.5)), Image(np.roll(a, 3, axis=0), (1.0, 1.2, 1.5))
    mi = coarse_mi(F, M, 1024, fast=fast)
    candidates = []
    for t in (-50.0, -30.0, -8.0, 0.0, 4.0, 20.0, 45.0):
        T = np.eye(4)
        T[:3, 3] = (t, 0.3 * t, -0.2 * t)
        candidates.append(T)
    joints = [mi.joint(T) for T in candidates]
    overlap = np.array([j.sum() for j in joints])
    expected = [(entropy(j.sum(axis=1)) + entropy(j.sum(axis=0))) / entropy(j.ravel())
                if n >= 0.5 * overlap.max() else -np.inf
                for j, n in zip(joints, overlap, strict=True)]
    assert np.isinf(expected).any() and np.isfinite(expected).sum() >= 3
    # entropies of ≤ 16² bins summed in two orders: 1e-12 relative
    np.testing.assert_allclose(_scores(mi, candidates), expected, rtol=1e-12)


# --------------------------------------------------------------- turned crops
def _turned_crop(a, s, start, size, deg):
    """Fixed: the slice less a 20-voxel border; moving: the crop ``start``/``size``,
    zero-padded to hold its diagonal and turned by ``deg`` about its centre; the truth
    ``turn · crop`` (fixed → moving mm), from the crop's geometry and the turn alone."""
    F, M0, crop = _crop_case(a, s, start, size)
    pad = [int(np.ceil((np.hypot(*size) - n) / 2)) + 2 for n in size]
    big = Image(np.pad(M0.array, [(p, p) for p in pad]), s)     # same centre as the crop
    turn = _rigid(_rot2(deg), [0.0, 0.0])
    M = Image(warp(big, np.linalg.inv(turn), fill=0.0)[0].array, s, "turned crop")
    return F, M, turn @ crop


def _turned_crops(seed, count):
    """``count`` turned off-centre crops drawn with ``seed``: each side 60–75 % of the
    fixed slice's, anywhere in the slice, turned by 20–120° either way; CT and MRI slices
    in turn."""
    rng = np.random.default_rng(seed)
    sources = [_ct_256(), (data.mri_t1("slice", 1).array, 1.0)]
    out = []
    for k in range(count):
        a, s = sources[k % 2]
        fz = np.array(a.shape) - 40
        size = tuple(int(n) for n in rng.uniform(0.60, 0.75, size=2) * fz)
        start = tuple(int(rng.integers(0, n - m + 1)) for n, m in zip(a.shape, size,
                                                                      strict=True))
        deg = float(rng.uniform(20, 120) * rng.choice((-1, 1)))
        out.append((a, s, start, size, deg))
    return out


@pytest.mark.slow
def test_the_default_recovers_turned_off_centre_crops_and_warns_of_every_miss():
    # The target: at least 90 % recovered by register's default, and no wrong result
    # without a WrongOptimumWarning. Measured on the 48 of
    # benchmarks/bench_initialise.turned_scores: 46, the 2 others warned; on these 10,
    # drawn apart from those: 8 — a CT crop reaching past the fixed slice's edge (turned
    # −52°) and an MRI crop at the top (51°), where neither the coarse grid of turns nor
    # the search finds a point near the truth; 54 of 58 (93 %) in all. This asserts what
    # was measured on this draw (8 of 10), and every miss warned.
    import warnings

    from liegeo.errors import WrongOptimumWarning

    recovered, missed = 0, []
    for a, s, start, size, deg in _turned_crops(27, 10):
        F, M, truth = _turned_crop(a, s, start, size, deg)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            res = register(F, M, "SE2", progress=False)
        angle, shift = _errors(res.matrix, truth)
        warned = any(issubclass(w.category, WrongOptimumWarning) for w in caught)
        if angle < ANGLE_TOL_DEG and shift < TRANSLATION_TOL_MM:
            recovered += 1
            assert res.converged and not warned                     # right and silent
        else:
            missed.append((start, size, round(deg), round(angle), round(shift)))
            assert warned and not res.converged, (start, size, deg)  # wrong: it says so
    assert recovered >= 8, missed


def test_a_turned_crop_is_recovered_by_the_second_start_and_every_evaluation_counts():
    # A CT crop turned by 39°: the default start ends 41° off (measured), the check's
    # grid of turns finds a point 2 mm and 1° from the truth, and the second registration
    # from there ends at the truth; its evaluations and the first's are both in nfev.
    import warnings

    from liegeo.errors import WrongOptimumWarning

    a, s = _ct_256()
    F, M, truth = _turned_crop(a, s, (69, 25), (157, 155), 39.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", WrongOptimumWarning)
        first = register(F, M, "SE2", init=("shift", "moments"), progress=False)
    assert _errors(first.matrix, truth)[0] > 10.0                 # the start alone: wrong
    with warnings.catch_warnings():
        warnings.simplefilter("error", WrongOptimumWarning)
        res = register(F, M, "SE2", progress=False)
    angle, shift = _errors(res.matrix, truth)
    assert angle < ANGLE_TOL_DEG and shift < TRANSLATION_TOL_MM and res.converged
    assert res.nfev > sum(run.result.nfev for run in res.runs) + first.nfev // 2
