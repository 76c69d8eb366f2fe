"""The compiled fused MI kernel (liegeo.fused_mi) against the readable numpy path, and its
whole-image resampling against liegeo.warp.warp (at the end).

The numpy path of ``MutualInformation`` (``fast=False``) is the reference. The
kernel bins in the same float32 arithmetic on the same float32-rounded value,
so the two joint histograms are expected to be *identical*; they may differ
only where a different float64 summation order (or BLAS versus scalar
arithmetic for ``j = A p + b``) moves a value by ~1e-16 relative across a
float32 rounding step that sits on a bin edge, or moves ``j`` across the edge
of the moving grid. Such a voxel is ~1e-7 likely, so on these ~10⁴-voxel
cases at most one voxel may land elsewhere: an L1 difference of the counts ≤ 2
(one count out of a cell, one into another) and totals differing by ≤ 1. One
voxel out of N ≥ 9 000 in a neighbouring cell moves MI by about
|log(c₁/c₂)|/N ≲ 1e-4 nats, hence that tolerance on MI.
"""

import numpy as np
import pytest
from helpers import turn_about_axis_0_1
from scipy.ndimage import gaussian_filter

from liegeo import fused_mi
from liegeo.fused_mi import resample
from liegeo.image import Image
from liegeo.mutual_information import FUSED_SAMPLES, MutualInformation
from liegeo.warp import spline_coefficients, warp


def _smooth(shape, seed):
    rng = np.random.default_rng(seed)
    return gaussian_filter(rng.random(shape), 1.5) * 1000.0


def _images(d):
    """Fixed and moving images with different grids and spacings, and a moving valid mask."""
    if d == 2:
        fixed = Image(_smooth((96, 96), 0), spacing=(1.0, 1.2))
        arr = _smooth((90, 100), 1)
    else:
        fixed = Image(_smooth((24, 22, 20), 0), spacing=(1.0, 1.1, 1.3))
        arr = _smooth((23, 24, 19), 1)
    moving = Image(arr, spacing=(1.1,) * d)
    valid = np.ones(arr.shape, bool)
    valid[tuple(slice(2, 9) for _ in range(d))] = False      # a block of invalid voxels
    masked = Image(arr, spacing=(1.1,) * d, valid=valid)
    return fixed, moving, masked


def _pair(fixed, moving, **kw):
    return (MutualInformation(fixed, moving, bins=32, fast=False, **kw),
            MutualInformation(fixed, moving, bins=32, fast=True, **kw))


def _agree(ref, fu, matrix):
    a, b = ref.joint(matrix), fu.joint(matrix)
    assert a.shape == b.shape == (32, 32)
    assert int(np.abs(a.astype(np.int64) - b).sum()) <= 2
    assert abs(int(a.sum()) - int(b.sum())) <= 1
    return a, b


@pytest.mark.parametrize("d", [2, 3])
@pytest.mark.parametrize("order", [1, 3])
def test_fused_joint_histogram_equals_the_numpy_one(d, order):
    fixed, moving, masked = _images(d)
    for mov in (moving, masked):
        ref, fu = _pair(fixed, mov, order=order)
        assert not ref.uses_fused and fu.uses_fused
        for matrix in (np.eye(d + 1),                                 # borders: mirror taps
                       turn_about_axis_0_1(d, 0.15, [1.5] * d),                   # small motion
                       turn_about_axis_0_1(d, 0.3, [9.0] + [0.0] * (d - 1))):     # partial overlap
            a, _ = _agree(ref, fu, matrix)
            assert a.sum() > 0
            assert abs(ref(matrix) - fu(matrix)) <= 1e-4
        if mov is masked:        # the valid mask really left voxels out of both
            part = turn_about_axis_0_1(d, 0.0, [0.0] * d)
            full = MutualInformation(fixed, moving, bins=32, order=order, fast=True)
            assert fu.joint(part).sum() < full.joint(part).sum()


@pytest.mark.parametrize("d", [2, 3])
def test_partial_overlap_and_sampling(d):
    fixed, moving, _ = _images(d)
    ref, fu = _pair(fixed, moving, order=3, sampling=0.5, seed=3)
    matrix = turn_about_axis_0_1(d, -0.2, [-12.0] + [4.0] * (d - 1))
    assert 0.1 < ref.overlap(matrix) < 0.9
    _agree(ref, fu, matrix)
    assert abs(ref(matrix) - fu(matrix)) <= 1e-4


@pytest.mark.parametrize("d", [2, 3])
@pytest.mark.parametrize("order", [1, 3])
def test_zero_overlap_gives_nan_on_both_paths(d, order):
    fixed, moving, _ = _images(d)
    ref, fu = _pair(fixed, moving, order=order)
    far = turn_about_axis_0_1(d, 0.0, [500.0] * d)
    assert fu.joint(far).sum() == 0 == ref.joint(far).sum()
    assert np.isnan(fu(far)) and np.isnan(ref(far))
    with pytest.raises(ValueError, match="empty overlap"):
        fu.entropies(far)


def test_mirror_boundary_on_a_two_voxel_axis():
    # cubic taps reach two voxels past a 2-voxel axis: the general reflection
    fixed = Image(_smooth((40, 40), 4))
    moving = Image(_smooth((2, 40), 5), spacing=(19.5, 1.0))
    ref, fu = _pair(fixed, moving, order=3)
    for matrix in (np.eye(3), turn_about_axis_0_1(2, 0.05, [0.3, -0.7])):
        _agree(ref, fu, matrix)


def test_bad_matrices_are_refused_by_the_fast_path_too():
    fixed, moving, _ = _images(2)
    fu = MutualInformation(fixed, moving, fast=True)
    with pytest.raises(ValueError, match="NaN or inf"):
        fu(np.full((3, 3), np.nan))
    with pytest.raises(ValueError, match="homogeneous"):
        fu(np.eye(4))


def test_fast_none_picks_the_fused_kernel_from_the_documented_threshold():
    assert FUSED_SAMPLES == 2 ** 12                       # the number the docstring gives
    fixed, moving, _ = _images(2)                         # 9 216 fixed voxels
    assert MutualInformation(fixed, moving).uses_fused
    assert MutualInformation(fixed, moving, sampling=FUSED_SAMPLES).uses_fused
    assert not MutualInformation(fixed, moving, sampling=FUSED_SAMPLES - 1).uses_fused
    assert MutualInformation(fixed, moving, sampling=100, fast=True).uses_fused
    assert not MutualInformation(fixed, moving, fast=False).uses_fused
    with pytest.raises(ValueError, match="fast must be"):
        MutualInformation(fixed, moving, fast="yes")


@pytest.mark.parametrize("d", [2, 3])
def test_threaded_slabs_of_the_fused_kernel_count_the_same(d, monkeypatch):
    # Samples run as slabs of SLAB_SAMPLES on up to LIEGEO_THREADS threads; the counts must
    # be those of one pass (integer histograms: exactly equal), with the moving valid mask
    # honoured. Parzen weights are float sums added slab by slab in slab order: the same
    # bits on any number of threads (so a registration's path does not depend on the
    # machine's cores), and within float64 rounding (1e-12 of a count) of one pass.
    import sys

    module = sys.modules["liegeo.mutual_information"]
    fixed, _, masked = _images(d)
    monkeypatch.setattr(module, "SLAB_SAMPLES", 10 ** 9)
    one = {h: MutualInformation(fixed, masked, bins=32, order=3, fast=True, histogram=h)
           for h in ("plain", "parzen")}
    monkeypatch.setattr(module, "SLAB_SAMPLES", 1000)
    slabs = {h: MutualInformation(fixed, masked, bins=32, order=3, fast=True, histogram=h)
             for h in ("plain", "parzen")}
    n = slabs["plain"].n_samples
    assert len(one["plain"]._backend.slabs) == 1
    assert n == {2: 96 * 96, 3: 24 * 22 * 20}[d]
    assert len(slabs["plain"]._backend.slabs) == {2: 10, 3: 12}[d]   # ⌈n / 1000⌉, made even
    assert sum(p.shape[1] for p, _ in slabs["plain"]._backend.slabs) == n
    for matrix in (np.eye(d + 1), turn_about_axis_0_1(d, 0.3, [9.0] + [0.0] * (d - 1))):
        by_threads = {}
        for count in ("1", "2", "3"):
            monkeypatch.setenv("LIEGEO_THREADS", count)
            np.testing.assert_array_equal(slabs["plain"].joint(matrix),
                                          one["plain"].joint(matrix))
            by_threads[count] = slabs["parzen"].joint(matrix)
        assert all(np.array_equal(h, by_threads["1"]) for h in by_threads.values())
        np.testing.assert_allclose(by_threads["1"], one["parzen"].joint(matrix),
                                   rtol=0, atol=1e-12)


def _pool_only(monkeypatch):
    """Make native_ready() false: the slabs go to liegeo's thread pool."""
    monkeypatch.setitem(fused_mi._native, "pid", -1)


@pytest.mark.parametrize("d", [2, 3])
def test_numba_threads_and_the_pool_give_the_same_bits(d, monkeypatch):
    # On two or more threads the slabs run on numba's own (OpenMP) threads when its layer
    # allows; the pool's path is the reference: per slab the same compiled loop, the
    # histograms added in slab order, so the same bits — integer counts and Parzen sums,
    # linear and cubic, with the moving valid mask — or registration paths would depend
    # on which path a process took. A grid of candidates (joints) is shared out by
    # candidate: each one's histogram the same as on one thread.
    import sys

    module = sys.modules["liegeo.mutual_information"]
    monkeypatch.setattr(module, "SLAB_SAMPLES", 1000)             # many slabs
    monkeypatch.setenv("LIEGEO_THREADS", "2")
    fixed, _, masked = _images(d)
    matrices = (np.eye(d + 1), turn_about_axis_0_1(d, 0.3, [9.0] + [0.0] * (d - 1)))
    calls = []
    slab_joints = fused_mi.FusedKernel.slab_joints
    monkeypatch.setattr(fused_mi.FusedKernel, "slab_joints",
                        lambda self, *a: calls.append(1) or slab_joints(self, *a))
    for h in ("plain", "parzen"):
        for order in (1, 3):
            mi = MutualInformation(fixed, masked, bins=32, order=order, fast=True, histogram=h)
            native = [mi.joint(m) for m in matrices] + [mi.joints(np.stack(matrices * 3))]
            with monkeypatch.context() as m:
                _pool_only(m)
                pool = [mi.joint(T) for T in matrices] + [mi.joints(np.stack(matrices * 3))]
            for a, b in zip(native, pool, strict=True):
                assert a.dtype == b.dtype
                np.testing.assert_array_equal(a, b)
    if fused_mi.native_ready():            # a layer that may not run them: the pool only
        assert len(calls) == 2 * 2 * len(matrices)


@pytest.mark.parametrize("d", [2, 3])
def test_fewer_slabs_than_threads_are_counted_in_runs_of_fixed_bins(d, monkeypatch):
    # A single slab on two or three of numba's threads: its counting is cut by fixed bins
    # (count_tasks), each bin still adding its samples in their order, so the histogram is
    # the same bits as on one thread — plain and Parzen, linear and cubic, valid mask.
    import sys

    monkeypatch.setattr(sys.modules["liegeo.mutual_information"], "SLAB_SAMPLES", 10 ** 9)
    fixed, _, masked = _images(d)
    matrix = turn_about_axis_0_1(d, 0.3, [9.0] + [0.0] * (d - 1))
    tasks = []
    slab_joints = fused_mi.FusedKernel.slab_joints
    monkeypatch.setattr(fused_mi.FusedKernel, "slab_joints", lambda self, p, f, e, rows, *a:
                        tasks.append(len(rows)) or slab_joints(self, p, f, e, rows, *a))
    for h in ("plain", "parzen"):
        for order in (1, 3):
            mi = MutualInformation(fixed, masked, bins=32, order=order, fast=True, histogram=h)
            assert len(mi._backend.slabs) == 1
            monkeypatch.setenv("LIEGEO_THREADS", "1")
            one = mi.joint(matrix)
            assert one.sum() > 0.25 * mi.n_samples   # a real histogram (3-D: ~half overlap)
            for count in ("2", "3"):
                monkeypatch.setenv("LIEGEO_THREADS", count)
                np.testing.assert_array_equal(mi.joint(matrix), one)
    if fused_mi.native_ready():            # a layer that may not run them: the pool only
        assert tasks == [2, 3] * 4


def test_count_tasks_cut_a_slab_into_runs_of_fixed_bins_of_about_equal_samples():
    bins, n = 32, 5000
    fixed_bins = np.minimum(np.random.default_rng(0).geometric(0.15, n) - 1, bins - 1)
    heaviest = np.bincount(fixed_bins).max()               # bin 0: ~750 samples
    for count in (1, 2, 3, 4, 8):
        rows = fused_mi.count_tasks(fixed_bins, np.array([0, n]), bins, count)
        assert np.all(rows[:, 0] == 0)
        assert rows[0, 1] == 0 and rows[-1, 2] == bins      # the rows in order, each once
        np.testing.assert_array_equal(rows[1:, 1], rows[:-1, 2])
        assert np.all(rows[:, 2] > rows[:, 1]) and 1 <= len(rows) <= count
        sizes = [np.count_nonzero((fixed_bins >= a) & (fixed_bins < z)) for _, a, z in rows]
        assert max(sizes) <= n / count + heaviest          # a share, plus the bin it cuts in
    # as many slabs as threads or more: one task a slab, all of its rows
    rows = fused_mi.count_tasks(fixed_bins, np.array([0, 2500, n]), bins, 2)
    np.testing.assert_array_equal(rows, [[0, 0, bins], [1, 0, bins]])


def test_no_numba_threads_where_they_may_not_run(monkeypatch):
    # The workqueue layer aborts on launches from two threads at once, and a child forked
    # after GNU OpenMP started is terminated on its first launch: neither may get the slabs.
    import os

    monkeypatch.setenv("LIEGEO_THREADS", "2")
    fixed, moving, _ = _images(3)
    mi = MutualInformation(fixed, moving, bins=32, order=3, fast=True)   # every voxel
    assert len(mi._backend.slabs) == 2
    reference = mi.joint(np.eye(4))

    def refuse(*_):
        raise AssertionError("numba's threads used where they may not run")

    monkeypatch.setattr(fused_mi.FusedKernel, "slab_joints", refuse)
    for state in ({"pid": os.getpid(), "layer": "workqueue"},     # the unsafe layer
                  {"pid": -1, "layer": "omp"}):                 # started by a parent
        monkeypatch.setattr(fused_mi, "_native", state)
        assert not fused_mi.native_ready()
        np.testing.assert_array_equal(mi.joint(np.eye(4)), reference)


def _joint_in_child(args):
    fixed, moving = args
    mi = MutualInformation(fixed, moving, bins=32, order=3, fast=True)   # two slabs
    return mi.joint(np.eye(4))


def test_a_forked_child_of_a_process_that_used_numba_threads_still_computes(monkeypatch):
    # Linux's default start method forks; numba terminates a forked child on its first
    # OpenMP launch if the parent had started OpenMP ("fork() called from a process
    # already using GNU OpenMP"). Such a child must take the pool's path: without the
    # check the worker dies and the result never comes (the timeout fails the test).
    import multiprocessing

    monkeypatch.setenv("LIEGEO_THREADS", "2")
    fixed, moving, _ = _images(3)
    import os

    parent = _joint_in_child((fixed, moving))                 # starts numba's threads here
    if fused_mi._native["layer"] in fused_mi.THREADSAFE_LAYERS:
        assert fused_mi._native["pid"] == os.getpid()
    with multiprocessing.get_context("fork").Pool(1) as pool:
        child = pool.apply_async(_joint_in_child, ((fixed, moving),)).get(timeout=120)
    np.testing.assert_array_equal(child, parent)


@pytest.mark.parametrize("spacing", [0.7, 0.8, 0.9, 1.1])
@pytest.mark.parametrize("shape", [(64, 64), (201, 201), (30, 31, 32)])
@pytest.mark.parametrize("order", [1, 3])
def test_the_identity_keeps_every_voxel_on_both_paths(shape, spacing, order):
    # a regression: (i − c)·s·(1/s) + c is −1.8e-15 for s = 0.8, which dropped a boundary
    # face of the grid at the identity. Independent count: every voxel maps to itself,
    # so the joint histogram holds all voxels, and moving = fixed puts each one on the
    # diagonal, in the bin counted here by numpy's histogram of the fixed image alone.
    a = np.random.default_rng(1).random(shape).astype(np.float32)
    img = Image(a, tuple(spacing * (1 + 0.1 * k) for k in range(len(shape))))
    bins = 16
    expected = np.histogram(a, bins=bins, range=(float(a.min()), float(a.max())))[0]
    joints = []
    for fast in (False, True):
        mi = MutualInformation(img, img, bins=bins, order=order, fast=fast)
        joint = mi.joint(np.eye(len(shape) + 1))
        assert joint.sum() == a.size
        assert mi.overlap(np.eye(len(shape) + 1)) == 1.0
        joints.append(joint)
    np.testing.assert_array_equal(joints[0], joints[1])          # count for count
    # np.histogram's edges and bin_index differ by rounding at bin edges only: a handful
    np.testing.assert_allclose(joints[0].sum(axis=1), expected, atol=3)
    off_diagonal = joints[0].sum() - np.trace(joints[0])
    assert off_diagonal <= (3 if order == 3 else 0)   # cubic: float32 rounding at bin edges


# ------------------------------------------------ resample: whole images, in slabs
def _resample_case(d):
    """A random moving image on a grid of another shape and non-power-of-2 spacings than
    the fixed grid, and a turn + shift that maps part of the fixed grid outside it."""
    rng = np.random.default_rng(7 + d)
    fixed = Image(np.zeros((23, 19, 17)[:d]), (1.3, 0.7, 1.9)[:d])
    moving = Image(rng.random((21, 24, 15)[:d]) * 300.0 - 40.0, (1.1, 0.9, 1.7)[:d])
    return fixed, moving, turn_about_axis_0_1(d, 0.3, [6.0, -4.5, 2.5][:d])


def _close_to_warp(values, reference, inside):
    """``values`` equal to ``warp``'s array ``reference`` up to float32 rounding.

    Both sum the same taps in float64 and round once to float32; the kernel may reorder
    the sums and fuse multiply-adds (FASTMATH), and computes ``j = A p + b`` in scalar
    rather than BLAS arithmetic. Either moves the float64 value by ~1e-13 relative at
    most, which changes the float32 result by one rounding step (≤ 6e-8 of the value)
    only when it lies that close to a rounding midpoint: ~1e-6 likely per voxel, so at
    most a handful of these ~10⁴ voxels, each by ~1e-7 of the range. Bounded here at
    1e-5 of the range and 3 voxels; linear instead of cubic interpolation, or a slab
    left out, moves thousands of voxels by a good part of the range.
    """
    diff = np.abs(values[inside].astype(float) - reference[inside])
    span = float(reference[inside].max() - reference[inside].min())
    assert diff.max() <= 1e-5 * span, diff.max()
    assert np.count_nonzero(diff) <= 3


@pytest.mark.parametrize("d", [2, 3])
@pytest.mark.parametrize("order", [1, 3])
def test_resample_equals_warps_array_slab_by_slab(d, order, monkeypatch):
    fixed, moving, matrix = _resample_case(d)
    row = int(np.prod(fixed.shape[1:]))
    monkeypatch.setattr(fused_mi, "RESAMPLE_SLAB_VOXELS", 4 * row)    # 23 rows: 5 of 4, 1 of 3
    warped, warp_inside = warp(moving, matrix, order=order, reference=fixed)
    for coefficients in (None, spline_coefficients(moving.array, order)):
        values, inside = resample(moving, matrix, fixed, order=order, coefficients=coefficients)
        assert values.dtype == np.float32 and values.shape == inside.shape == fixed.shape
        np.testing.assert_array_equal(inside, warp_inside)
        assert 0.2 < inside.mean() < 0.9                 # both the fill and values tested
        _close_to_warp(values, warped.array, inside)
        assert np.all(values[~inside] == np.float32(moving.array.min()))   # warp's fill
        assert np.all(warped.array[~inside] == values[~inside])


@pytest.mark.parametrize("d", [2, 3])
def test_resample_interpolates_where_the_moving_mask_is_invalid_as_warps_array(d):
    # warp interpolates everywhere inside and applies the moving valid mask to its mask
    # only; resample returns the same array and the geometric inside mask
    fixed, moving, matrix = _resample_case(d)
    valid = np.ones(moving.shape, bool)
    valid[tuple(slice(3, 10) for _ in range(d))] = False
    masked = Image(moving.array, moving.spacing, valid=valid)
    warped, warp_inside = warp(masked, matrix, order=3, reference=fixed)
    values, inside = resample(masked, matrix, fixed, order=3, fill=-99.0)
    assert np.all(inside >= warp_inside) and np.any(inside & ~warp_inside)
    np.testing.assert_array_equal(inside, warp(moving, matrix, reference=fixed)[1])
    _close_to_warp(values, warped.array, inside)
    assert np.all(values[~inside] == -99.0)


@pytest.mark.parametrize("d", [2, 3])
def test_resample_gives_the_same_bits_on_one_two_and_three_threads(d, monkeypatch):
    # each slab one kernel call; a voxel's value depends on neither the slabs nor the
    # threads that ran them. The slabs cover the rows once each and hold at most
    # RESAMPLE_SLAB_VOXELS voxels (whole rows, at least one): bounded memory.
    fixed, moving, matrix = _resample_case(d)
    row = int(np.prod(fixed.shape[1:]))
    real, seen = fused_mi._row_points, []

    def spy(shape, spacing, a, z):
        seen.append((a, z))
        return real(shape, spacing, a, z)

    monkeypatch.setattr(fused_mi, "_row_points", spy)
    results = {}
    for slab_rows in (1, 3, 100):
        monkeypatch.setattr(fused_mi, "RESAMPLE_SLAB_VOXELS", slab_rows * row + row // 2)
        for count in ("1", "2", "3"):
            monkeypatch.setenv("LIEGEO_THREADS", count)
            seen.clear()
            results[slab_rows, count] = resample(moving, matrix, fixed, order=3)
            assert sorted(seen) == [(a, min(a + slab_rows, fixed.shape[0]))
                                    for a in range(0, fixed.shape[0], slab_rows)]
    first = results[1, "1"]
    for values, inside in results.values():
        np.testing.assert_array_equal(values, first[0])
        np.testing.assert_array_equal(inside, first[1])


def test_resample_refuses_bad_arguments_by_name():
    fixed, moving, matrix = _resample_case(2)
    with pytest.raises(ValueError, match="homogeneous 3×3"):
        resample(moving, np.eye(4), fixed)
    with pytest.raises(ValueError, match="NaN or inf"):
        resample(moving, np.full((3, 3), np.nan), fixed)
    with pytest.raises(ValueError, match="order must be"):
        resample(moving, matrix, fixed, order=2)
    with pytest.raises(ValueError, match="is 3-D but moving"):
        resample(moving, matrix, Image(np.zeros((4, 4, 4))))
    with pytest.raises(ValueError, match="coefficients have shape"):
        resample(moving, matrix, fixed, coefficients=np.zeros((3, 3), np.float32))


def test_threaded_means_numba_threads_with_a_slab_for_each(monkeypatch):
    # register runs the first level's starts one after the other only when one call keeps
    # every thread busy: numba's threads (where they may run) and a slab per thread.
    import sys

    module = sys.modules["liegeo.mutual_information"]
    monkeypatch.setenv("LIEGEO_THREADS", "2")
    fixed, moving, _ = _images(3)
    monkeypatch.setattr(module, "SLAB_SAMPLES", 10 ** 9)
    one = MutualInformation(fixed, moving, bins=32, fast=True)
    monkeypatch.setattr(module, "SLAB_SAMPLES", 1000)
    many = MutualInformation(fixed, moving, bins=32, fast=True)
    assert (len(one._backend.slabs), len(many._backend.slabs)) == (1, 12)
    assert not one.threaded
    assert many.threaded == fused_mi.native_ready()
    assert not MutualInformation(fixed, moving, bins=32, fast=False).threaded
    with monkeypatch.context() as m:
        _pool_only(m)
        assert not many.threaded
    monkeypatch.setenv("LIEGEO_THREADS", "1")
    assert not many.threaded
