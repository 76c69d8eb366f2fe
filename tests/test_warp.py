"""The coordinate convention of liegeo.warp, checked on exact voxel permutations."""

import numpy as np
import pytest

from liegeo import NotInGroupError, data
from liegeo.cases import make_case
from liegeo.groups.euclidean import Rn
from liegeo.groups.rigid import SE2, SE3
from liegeo.groups.special_linear import SL2
from liegeo.image import Image
from liegeo.mutual_information import mutual_information
from liegeo.warp import spline_coefficients, to_matrix, warp


def translation(*t):
    m = np.eye(len(t) + 1)
    m[:-1, -1] = t
    return m


@pytest.fixture(scope="module")
def img():
    rng = np.random.default_rng(0)
    return Image(rng.random((21, 21)), spacing=(0.5, 0.5), name="noise")


@pytest.mark.parametrize("order", [1, 3])
def test_identity_reproduces_the_image(img, order):
    out, inside = warp(img, np.eye(3), order=order)
    assert inside.all()
    # float32 storage: ~1e-7 relative; the cubic spline interpolates its
    # samples exactly, so only the prefilter's rounding (~1e-6) remains
    np.testing.assert_allclose(out.array, img.array, atol=1e-5)


def test_translation_by_one_voxel_along_axis_0_moves_content_up(img):
    # T = +1 voxel (0.5 mm) along axis 0: warped(x) = img(x + e0), i.e.
    # warped[i0, i1] = img[i0 + 1, i1] — as documented in liegeo.warp
    out, inside = warp(img, translation(0.5, 0.0), order=1)
    np.testing.assert_allclose(out.array[:-1], img.array[1:], atol=1e-6)
    assert inside[:-1].all() and not inside[-1].any()
    assert out.valid is not None and not out.valid[-1].any()


def test_rotation_by_90_degrees_about_the_centre_is_a_voxel_permutation(img):
    quarter = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    out, inside = warp(img, quarter, order=3)
    # warped(x0, x1) = img(-x1, x0): warped[i, j] = img[n-1-j, i] = rot90(img, -1)
    assert inside.all()
    np.testing.assert_allclose(out.array, np.rot90(img.array, -1), atol=1e-5)


def test_composition_of_warps_is_the_matrix_product(img):
    a = translation(1.0, -1.5)           # 2 and 3 voxels: exact with linear interpolation
    b = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    once, in_once = warp(img, a @ b, order=1)
    twice, in_twice = warp(warp(img, a, order=1)[0], b, order=1)
    # warp(warp(I, A), B)(x) = warp(I, A)(B x) = I(A B x)
    np.testing.assert_allclose(once.array[in_once], twice.array[in_once], atol=1e-6)
    seq, in_seq = warp(img, [a, b], order=1)
    np.testing.assert_array_equal(seq.array, once.array)
    np.testing.assert_array_equal(in_seq, in_once)


def test_outside_voxels_are_masked_not_zero_filled(img):
    shift = translation(5 * 0.5, 0.0)                      # five rows leave the image
    out, inside = warp(img, shift, order=1, fill=0.0)
    assert inside.sum() == 16 * 21
    # the warped image's own mask makes MI use only the inside rows
    ref = img.array
    assert mutual_information(ref, out, bins=8) == pytest.approx(
        mutual_information(ref[:16], img.array[5:], bins=8), abs=1e-12)


def test_non_uniform_spacing_and_a_different_reference_grid():
    moving = Image(np.arange(6 * 8, dtype=float).reshape(6, 8), spacing=(2.0, 1.0))
    ref = Image(np.zeros((3, 4)), spacing=(4.0, 2.0))
    out, inside = warp(moving, np.eye(3), reference=ref)
    # the reference's voxel centres sit at moving indices 0.5 + 2k (axis 0)
    # and 0.5 + 2k (axis 1): bilinear means of 2×2 blocks
    want = moving.array.reshape(3, 2, 4, 2).mean(axis=(1, 3))
    assert inside.all()
    np.testing.assert_allclose(out.array, want, atol=1e-5)


def test_3d_translation_follows_the_axis_order():
    rng = np.random.default_rng(2)
    vol = Image(rng.random((6, 7, 8)), spacing=(1.0, 2.0, 3.0))
    out, inside = warp(vol, translation(0.0, 0.0, 3.0))
    np.testing.assert_allclose(out.array[:, :, :-1], vol.array[:, :, 1:], atol=1e-6)
    assert not inside[:, :, -1].any()


def test_bad_transforms_are_refused(img):
    with pytest.raises(ValueError, match="3×3"):
        warp(img, np.eye(4))
    with pytest.raises(ValueError, match="NaN"):
        warp(img, np.full((3, 3), np.nan))
    with pytest.raises(ValueError, match="order"):
        warp(img, np.eye(3), order=2)


def test_make_case_moving_at_truth_equals_fixed():
    ct = data.ct_head()
    th = np.deg2rad(10.0)
    truth = np.array([[np.cos(th), -np.sin(th), 8.0], [np.sin(th), np.cos(th), 0.0], [0, 0, 1]])
    fixed, moving, t = make_case(ct, truth)
    np.testing.assert_array_equal(t, truth)
    back, inside = warp(moving, truth, order=3, reference=fixed)
    # two cubic resamplings of a CT with sharp bone edges: the typical voxel
    # agrees to a few HU, edges to ~100 HU; compare the median and the bulk
    err = np.abs(back.array - fixed.array)[inside]
    assert np.median(err) < 5.0
    assert np.percentile(err, 90) < 60.0
    # and the identity is clearly not aligned
    assert np.median(np.abs(moving.array - fixed.array)) > 5 * np.median(err)


def test_to_matrix_of_group_elements():
    se2, sl2 = SE2(), SL2()
    r = se2.exp([0.3, 2.0, -1.0])
    a = sl2.exp([0.1, 0.2, -0.1])
    np.testing.assert_allclose(to_matrix(se2, r), r, atol=0)
    m = np.eye(3)
    m[:2, :2] = a
    np.testing.assert_allclose(to_matrix(sl2, a), m, atol=0)
    np.testing.assert_allclose(to_matrix([(se2, r), (sl2, a)]), r @ m, atol=1e-15)
    with pytest.raises(ValueError, match="dimensions"):
        to_matrix([(se2, r), (SE3(), np.eye(4))])
    with pytest.raises(ValueError, match="R2 elements do not act on space"):
        to_matrix(Rn(2), np.zeros(2))


def test_make_case_noise_intensity_map_and_other_contrast():
    t1 = data.mri_t1("slice", 2)
    shift = translation(4.0, -2.0)                    # whole voxels (2 mm spacing): exact
    fixed, moving, truth = make_case(t1, shift, order=1)
    # noise: independent Gaussian of the stated fraction of the intensity range
    nf, nm, _ = make_case(t1, shift, noise=0.02, seed=3, order=1)
    lo, hi = t1.intensity_range()
    for clean, noisy in ((fixed, nf), (moving, nm)):
        resid = (noisy.array - clean.array).ravel()
        # 11 368 voxels: the sample std scatters by sigma/sqrt(2N) = 0.7 %, so 3 % is > 4 sigma
        assert resid.std() == pytest.approx(0.02 * (hi - lo), rel=0.03)
    assert abs(np.corrcoef((nf.array - fixed.array).ravel(),
                           (nm.array - moving.array).ravel())[0, 1]) < 0.05
    # intensity_map acts on the moving image only
    _, inverted, _ = make_case(t1, shift, intensity_map=lambda v: 300.0 - v, order=1)
    np.testing.assert_allclose(inverted.array, 300.0 - moving.array, atol=1e-4)
    # other: the moving image comes from the second contrast, same geometry
    tissue = data.mri_tissue("slice", 2)
    _, other, _ = make_case(t1, shift, other=tissue, order=1)
    back, inside = warp(other, truth, order=1)
    np.testing.assert_allclose(back.array[inside], tissue.array[inside], atol=1e-3)
    with pytest.raises(ValueError, match="grid"):
        make_case(t1, shift, other=data.mri_tissue("slice", 1))
    with pytest.raises(ValueError, match="3×3"):
        make_case(t1, np.eye(4))


def _scipy_reference(moving, matrix, ref_shape, ref_spacing, order):
    """warped(x) = moving(T x) by scipy.ndimage.affine_transform, in voxel indices.

    Written from the convention alone: with x = (i − c_f)·s_f and
    j = (A x + t)/s_m + c_m, the index map is j = M i + offset with
    M = diag(1/s_m) A diag(s_f) and offset = diag(1/s_m)(t − A s_f c_f) + c_m.
    """
    from scipy.ndimage import affine_transform

    d = len(ref_shape)
    s_f, s_m = np.asarray(ref_spacing, float), np.asarray(moving.spacing, float)
    c_f, c_m = (np.asarray(ref_shape) - 1) / 2, (np.asarray(moving.shape) - 1) / 2
    A, t = matrix[:d, :d], matrix[:d, d]
    M = np.diag(1 / s_m) @ A @ np.diag(s_f)
    offset = (t - A @ (s_f * c_f)) / s_m + c_m
    return affine_transform(np.asarray(moving.array, float), M, offset=offset,
                            output_shape=tuple(ref_shape), order=order, mode="mirror")


@pytest.mark.parametrize("order", [1, 3])
def test_3d_rigid_times_sl3_matches_scipy_affine_transform(order):
    from liegeo.groups.special_linear import SL3

    rng = np.random.default_rng(4)
    moving = Image(rng.random((14, 12, 10)), spacing=(1.0, 1.5, 2.0), name="noise3")
    ref = Image(np.zeros((11, 13, 9)), spacing=(1.2, 1.1, 1.8))
    se3, sl3 = SE3(), SL3()
    rigid = se3.exp([0.2, -0.15, 0.3, 1.5, -2.0, 0.7])
    deform = sl3.exp([0.1, -0.05, 0.08, 0.06, -0.04, 0.05, -0.03, 0.02])
    matrix = to_matrix([(se3, rigid), (sl3, deform)])
    out, inside = warp(moving, [to_matrix(se3, rigid), to_matrix(sl3, deform)], order=order,
                       reference=ref)
    want = _scipy_reference(moving, matrix, ref.shape, ref.spacing, order)
    assert 0.3 < inside.mean() < 1.0          # a real mix of inside and outside voxels
    # float32 storage of the image and of the spline coefficients: ~1e-6 relative
    np.testing.assert_allclose(out.array[inside], want[inside], atol=1e-5)
    # outside means T x beyond the moving voxel centres, computed here independently
    j = np.stack(np.meshgrid(*[np.arange(n) for n in ref.shape], indexing="ij"), -1)
    x = (j - (np.array(ref.shape) - 1) / 2) * np.array(ref.spacing)
    y = x @ matrix[:3, :3].T + matrix[:3, 3]
    idx = y / np.array(moving.spacing) + (np.array(moving.shape) - 1) / 2
    np.testing.assert_array_equal(inside, np.all((idx >= 0) & (idx <= np.array(moving.shape)
                                                               - 1), axis=-1))


def test_2d_sl2_deformation_matches_scipy_affine_transform():
    rng = np.random.default_rng(5)
    moving = Image(rng.random((25, 19)), spacing=(0.8, 1.3), name="noise2")
    sl2 = SL2()
    matrix = to_matrix(sl2, sl2.from_coords([0.4, 0.2, -0.3]))
    out, inside = warp(moving, matrix, order=3)
    want = _scipy_reference(moving, matrix, moving.shape, moving.spacing, 3)
    assert 0.3 < inside.mean() < 1.0
    # float32 storage, as above
    np.testing.assert_allclose(out.array[inside], want[inside], atol=1e-5)


def test_make_case_refuses_bad_noise_and_non_group_transforms():
    from liegeo.errors import NotInGroupError

    img = Image(np.random.default_rng(6).random((12, 14)), spacing=1.0)
    with pytest.raises(ValueError, match="noise must be ≥ 0"):
        make_case(img, np.eye(3), noise=-0.1)
    with pytest.raises(NotInGroupError, match="SE2"):
        make_case(img, (SE2(), np.diag([2.0, 1.0, 1.0])))
    with pytest.raises(NotInGroupError, match="SL2"):
        make_case(img, [(SE2(), np.eye(3)), (SL2(), np.diag([2.0, 2.0]))])
    with pytest.raises(ValueError, match="NaN"):
        make_case(img, np.full((3, 3), np.nan))


def test_group_elements_pairs_and_compositions_are_accepted_directly(img):
    # The SL(2) element as a 2×2 linear map, as a (group, element) pair and as its
    # homogeneous matrix are the same warp; a chain of pairs is the matrix product
    # (the reference is scipy's affine_transform of that product, as above).
    sl2, se2 = SL2(), SE2()
    A = sl2.from_coords([0.3, 0.1, -0.2])
    R = se2.exp([0.2, 1.0, -0.5])
    by_matrix, _ = warp(img, to_matrix(sl2, A))
    for form in (A, (sl2, A), [to_matrix(sl2, A)]):
        out, _ = warp(img, form)
        np.testing.assert_array_equal(out.array, by_matrix.array)
    chain, inside = warp(img, [(se2, R), (sl2, A)], order=3)
    want = _scipy_reference(img, R @ to_matrix(sl2, A), img.shape, img.spacing, 3)
    assert inside.mean() > 0.3
    np.testing.assert_allclose(chain.array[inside], want[inside], atol=1e-5)  # float32 storage
    with pytest.raises(NotInGroupError):
        warp(img, (sl2, 2 * A))  # det 4: not in SL(2)


@pytest.mark.parametrize("spacing", [0.7, 0.8, 0.9, 1.1])
def test_the_identity_warp_keeps_every_voxel(spacing):
    # a regression: the inside test had no tolerance and dropped a boundary face
    a = np.random.default_rng(2).random((64, 64)).astype(np.float32)
    img = Image(a, (spacing, spacing))
    out, inside = warp(img, np.eye(3), order=1)
    assert inside.all() and out.valid is None
    np.testing.assert_array_equal(out.array, a)      # linear interpolation at the nodes


@pytest.mark.parametrize("order", [1, 3])
def test_precomputed_coefficients_give_the_same_warp(order):
    """``coefficients`` (e.g. a MutualInformation's) replace the prefilter, nothing else:
    the warp is bit-identical, with an invalid mask too (its filled voxels are in them)."""
    from scipy.ndimage import spline_filter

    from liegeo.mutual_information import MutualInformation

    rng = np.random.default_rng(3)
    valid = np.ones((12, 13, 9), bool)
    valid[:2] = False
    moving = Image(rng.random((12, 13, 9)), spacing=(1.0, 0.8, 1.5), valid=valid)
    fixed = Image(rng.random((10, 11, 8)), spacing=(1.1, 0.9, 1.4))
    mi = MutualInformation(fixed, moving, bins=8, order=order)
    filled = moving.interpolation_array()
    # the reference prefilter, scipy's own (order 1 interpolates the samples themselves)
    expected = filled if order == 1 else spline_filter(filled, 3, mode="mirror",
                                                       output=np.float32)
    np.testing.assert_array_equal(mi.coefficients, expected)
    matrix = translation(0.7, -0.4, 0.3)
    c, s = np.cos(0.2), np.sin(0.2)
    matrix[:2, :2] = [[c, -s], [s, c]]              # and a rotation: off-grid everywhere
    plain, inside = warp(moving, matrix, order=order, reference=fixed)
    shared, inside2 = warp(moving, matrix, order=order, reference=fixed,
                           coefficients=mi.coefficients)
    np.testing.assert_array_equal(shared.array, plain.array)
    np.testing.assert_array_equal(inside2, inside)
    with pytest.raises(ValueError, match="coefficients have shape"):
        warp(moving, matrix, order=order, reference=fixed, coefficients=expected[1:])


@pytest.mark.parametrize("threads", ["1", "2", "3"])
@pytest.mark.parametrize("shape", [(7, 9), (40, 2), (300, 5), (1, 9), (13, 6, 10), (3, 17, 5),
                                   (2, 2, 9), (20, 30, 9), (5, 1, 7)])
def test_cubic_coefficients_are_scipys_spline_filter_to_the_bit(shape, threads, monkeypatch):
    """The compiled prefilter computes scipy's numbers, in scipy's order, many lines at a
    time: equal to the bit (a pass out of order, along a wrong axis, a mirror start or a
    block of lines cut wrong changes its voxels), for blocks of lines shorter and longer
    than one block, axes of one voxel (left as they are), any number of threads."""
    from scipy.ndimage import spline_filter

    monkeypatch.setenv("LIEGEO_THREADS", threads)
    a = np.random.default_rng(len(shape)).normal(100.0, 30.0, shape)
    expected = spline_filter(a.astype(np.float32), 3, mode="mirror", output=np.float32)
    for array in (a, np.asfortranarray(a), a.astype(np.float32)):   # as a NIfTI file loads
        got = spline_coefficients(array, 3)
        assert got.dtype == np.float32 and got.flags.c_contiguous
        np.testing.assert_array_equal(got, expected)
