"""The B-spline Parzen-window joint histogram (``histogram="parzen"``).

Three independent ties:

* the numpy reference (``fast=False``) against a brute force written here: a
  Python loop over the samples that interpolates the moving image bilinearly
  by hand and adds the cubic B-spline ``β³(x − k − ½)``, written piecewise
  from its definition, to every bin ``k`` of an extended range, folding the
  out-of-range bins into the end bins;
* the fused kernel (``fast=True``) against the numpy reference (the same
  tolerances as ``tests/test_fused_mi.py``, for the same reasons);
* the reason for the estimator: along a sweep of tiny translations the
  plain-bin MI jumps (a staircase) and the Parzen MI does not.
"""

import numpy as np
import pytest
from helpers import turn_about_axis_0_1
from scipy.ndimage import gaussian_filter

from liegeo.image import Image
from liegeo.mutual_information import MutualInformation, parzen_weights
from liegeo.registration import register


def _beta3(s: float) -> float:
    """The cubic B-spline, from its piecewise definition."""
    s = abs(s)
    if s < 1.0:
        return 2.0 / 3.0 - s * s + s ** 3 / 2.0
    if s < 2.0:
        return (2.0 - s) ** 3 / 6.0
    return 0.0


def _bilinear(a: np.ndarray, j0: float, j1: float) -> float:
    i0, i1 = min(int(np.floor(j0)), a.shape[0] - 2), min(int(np.floor(j1)), a.shape[1] - 2)
    t0, t1 = j0 - i0, j1 - i1
    return ((1 - t0) * (1 - t1) * a[i0, i1] + t0 * (1 - t1) * a[i0 + 1, i1]
            + (1 - t0) * t1 * a[i0, i1 + 1] + t0 * t1 * a[i0 + 1, i1 + 1])


def _brute_force_joint(fixed: Image, moving: Image, matrix: np.ndarray, bins: int):
    """Parzen joint histogram by explicit loops (every fixed voxel, linear interpolation)."""
    f, m = fixed.array.astype(float), moving.array.astype(float)
    flo, fhi = f.min(), f.max()
    mlo, mhi = m.min(), m.max()
    cf = (np.array(f.shape) - 1) / 2
    cm = (np.array(m.shape) - 1) / 2
    hist = np.zeros((bins, bins))
    for i in range(f.shape[0]):
        for k in range(f.shape[1]):
            p = (np.array([i, k]) - cf) * fixed.spacing
            y = matrix[:2, :2] @ p + matrix[:2, 2]
            j = y / np.array(moving.spacing) + cm
            if not (0 <= j[0] <= m.shape[0] - 1 and 0 <= j[1] <= m.shape[1] - 1):
                continue
            a = min(int((f[i, k] - flo) * bins / (fhi - flo)), bins - 1)
            x = (_bilinear(m, *j) - mlo) * bins / (mhi - mlo)
            for b in range(-4, bins + 4):
                hist[a, min(max(b, 0), bins - 1)] += _beta3(x - b - 0.5)
    return hist


def _smooth(shape, seed, sigma=1.5):
    return gaussian_filter(np.random.default_rng(seed).random(shape), sigma) * 1000.0


def test_parzen_weights_are_a_partition_of_unity_and_match_the_definition():
    v = np.array([-50.0, 0.0, 3.3, 17.5, 50.0, 99.9, 100.0, 180.0, np.nan])
    idx, w = parzen_weights(v, 0.0, 100.0, 10)
    assert idx.shape == w.shape == (4, v.size)
    np.testing.assert_allclose(w.sum(axis=0), 1.0, atol=1e-12)
    assert idx.min() >= 0 and idx.max() <= 9
    x = 3.3 * 10 / 100.0                                   # bin coordinate of 3.3
    for b in range(10):                                    # every bin against β³ itself
        want = sum(_beta3(x - k - 0.5) for k in range(-4, 14) if min(max(k, 0), 9) == b)
        assert w[:, 2][idx[:, 2] == b].sum() == pytest.approx(want, abs=1e-6)
    assert np.all(idx[:, 0] == 0) and np.all(idx[:, 7] == 9)   # far outside: the end bins


@pytest.mark.parametrize("matrix", [np.eye(3), turn_about_axis_0_1(2, 0.2, [0.7, -1.3]),
                                    turn_about_axis_0_1(2, -0.4, [3.0, 1.0])])
def test_numpy_reference_equals_a_brute_force_loop(matrix):
    fixed = Image(_smooth((9, 10), 0, 1.0), spacing=(1.0, 1.2))
    moving = Image(_smooth((11, 9), 1, 1.0), spacing=(1.1, 1.0))
    bins = 6
    mi = MutualInformation(fixed, moving, bins=bins, order=1, fast=False, histogram="parzen")
    got = mi.joint(matrix)
    want = _brute_force_joint(fixed, moving, matrix, bins)
    assert want.sum() > 20                                # a real overlap
    # The library rounds each value, the range's lo and bins/(hi − lo) to float32: the bin
    # coordinate x (≤ 6) moves by ≲ 2e-6, a weight by ≤ max|β³'|·2e-6 = 1e-6, and a cell
    # sums ≤ 60 samples: ≤ 6e-5. A wrong window (bin centres off by ½, linear instead of
    # cubic) moves cells by ~0.1.
    np.testing.assert_allclose(got, want, atol=6e-5)


def _pair(fixed, moving, **kw):
    return (MutualInformation(fixed, moving, bins=32, fast=False, histogram="parzen", **kw),
            MutualInformation(fixed, moving, bins=32, fast=True, histogram="parzen", **kw))


@pytest.mark.parametrize("d", [2, 3])
@pytest.mark.parametrize("order", [1, 3])
def test_fused_parzen_histogram_equals_the_numpy_one(d, order):
    shape_f, shape_m = ((96, 96), (90, 100)) if d == 2 else ((24, 22, 20), (23, 24, 19))
    fixed = Image(_smooth(shape_f, 0), spacing=(1.0, 1.2, 1.3)[:d])
    arr = _smooth(shape_m, 1)
    valid = np.ones(arr.shape, bool)
    valid[tuple(slice(2, 9) for _ in range(d))] = False
    for moving in (Image(arr, spacing=(1.1,) * d), Image(arr, spacing=(1.1,) * d, valid=valid)):
        ref, fu = _pair(fixed, moving, order=order)
        assert not ref.uses_fused and fu.uses_fused
        for matrix in (np.eye(d + 1), turn_about_axis_0_1(d, 0.15, [1.5] * d),
                       turn_about_axis_0_1(d, 0.3, [9.0] + [0.0] * (d - 1))):
            a, b = ref.joint(matrix), fu.joint(matrix)
            assert a.dtype == b.dtype == np.float64 and a.sum() > 1000
            # as test_fused_mi: at most one sample may fall on the other side of the grid
            # edge (weight 1 out of a row, ≤ 1 into another), the rest differ by rounding
            assert np.abs(a - b).sum() <= 2.0 and abs(a.sum() - b.sum()) <= 1.0
            assert abs(ref(matrix) - fu(matrix)) <= 1e-4


def test_parzen_mi_is_smooth_in_the_pose_where_plain_bins_make_a_staircase():
    fixed = Image(_smooth((64, 64), 2, 2.0))
    moving = Image(_smooth((64, 64), 2, 2.0))
    shifts = np.linspace(0.30, 0.32, 41)                  # 0.0005 mm steps
    curves = {}
    for histogram in ("plain", "parzen"):
        mi = MutualInformation(fixed, moving, bins=32, order=3, histogram=histogram)
        curves[histogram] = np.array([mi(turn_about_axis_0_1(2, 0.0, [s, 0.0])) for s in shifts])
    # a C¹ curve sampled at step h: second differences ~h² f'' ≪ first differences ~h f'
    # (here f' ≠ 0: 0.3 mm off the optimum). A staircase: second differences as large as
    # the jumps themselves.
    for histogram, y in curves.items():
        d1, d2 = np.abs(np.diff(y)), np.abs(np.diff(y, 2))
        ratio = d2.max() / d1.mean()
        if histogram == "parzen":
            assert np.all(np.diff(y) < 0) and ratio < 0.05   # monotone, nearly straight
        else:
            assert ratio > 1.0                               # jumps: not smooth


def test_register_takes_the_estimator_by_name():
    fixed = Image(_smooth((80, 80), 3, 2.5), spacing=(1.0, 1.0))
    truth = turn_about_axis_0_1(2, np.deg2rad(3.0), [1.5, -1.0])
    from liegeo.cases import make_case

    fixed, moving, truth = make_case(fixed, truth)
    r = register(fixed, moving, "SE2", histogram="parzen", progress=False, levels=(1,),
                 check_optimum=False)
    assert np.abs(r.matrix - truth).max() < 0.05          # recovered (mm, and rotation)
    with pytest.raises(ValueError, match="histogram must be"):
        register(fixed, moving, "SE2", histogram="mattes", progress=False)
    with pytest.raises(ValueError, match="histogram must be"):
        MutualInformation(fixed, moving, histogram=None)


def test_make_plan_shrinks_only_a_finest_level_that_follows_a_coarser_one():
    from liegeo.registration import make_plan

    two = make_plan(1, (2, 1), 0.08, fine=0.25)
    assert [p.steps for p in two] == pytest.approx([0.08, 0.04 * 0.25])
    one = make_plan(1, (1,), 0.08, fine=0.25)             # a single level starts wide
    assert [p.steps for p in one] == pytest.approx([0.08])
