"""Mutual information against the definitions (eqs. 43–47), computed independently here."""

import math
import threading

import numpy as np
import pytest

from liegeo import data
from liegeo.cases import make_case
from liegeo.image import Image, NonFiniteVoxelsWarning
from liegeo.mutual_information import MutualInformation, entropies, mutual_information
from liegeo.warp import warp


def direct_mi(a, b, bins, range_a=None, range_b=None):
    """MI by the textbook formula Σ p(a,b) log(p(a,b) / (p(a) p(b))), histogram2d bins.

    Written without the library's code: explicit edges, np.histogram2d, a
    double loop over occupied cells. Also returns (H(A), H(B), H(A,B)).
    """
    a = np.asarray(a, float).ravel()
    b = np.asarray(b, float).ravel()
    ra = range_a or (a.min(), a.max())
    rb = range_b or (b.min(), b.max())
    # equal-width bins; histogram2d's last bin is closed, so the maximum counts
    ea = np.linspace(ra[0], ra[1], bins + 1)
    eb = np.linspace(rb[0], rb[1], bins + 1)
    a = np.clip(a, ra[0], ra[1])
    b = np.clip(b, rb[0], rb[1])
    joint, _, _ = np.histogram2d(a, b, bins=[ea, eb])
    p = joint / joint.sum()
    pa, pb = p.sum(axis=1), p.sum(axis=0)
    mi = 0.0
    for i in range(bins):
        for j in range(bins):
            if p[i, j] > 0:
                mi += p[i, j] * math.log(p[i, j] / (pa[i] * pb[j]))
    ha = -sum(x * math.log(x) for x in pa if x > 0)
    hb = -sum(x * math.log(x) for x in pb if x > 0)
    hab = -sum(x * math.log(x) for x in p.ravel() if x > 0)
    return mi, (ha, hb, hab)


@pytest.fixture(scope="module")
def ct():
    return data.ct_head()


def test_against_direct_definition_on_real_images(ct):
    rng = np.random.default_rng(1)
    other = ct.array[::-1] + rng.normal(0, 50, ct.shape)        # a related but different image
    for bins in (8, 32, 64):
        want, (ha, hb, hab) = direct_mi(ct.array, other, bins)
        # floating-point summation order differs: agreement to ~1e-12 relative
        assert mutual_information(ct, other, bins=bins) == pytest.approx(want, rel=1e-10)
        assert entropies(ct, other, bins=bins) == pytest.approx((ha, hb, hab), rel=1e-10)


def test_identical_images_mi_equals_entropy(ct):
    h_a, h_b, h_ab = entropies(ct, ct, bins=32)
    # identical images: a diagonal joint histogram, so H(A,B) = H(A) = H(B) exactly
    # up to rounding in the logarithms
    assert h_a == pytest.approx(h_b, abs=1e-12)
    assert h_ab == pytest.approx(h_a, abs=1e-12)
    assert mutual_information(ct, ct) == pytest.approx(h_a, abs=1e-12)
    assert mutual_information(ct, ct, normalized=True) == pytest.approx(2.0, abs=1e-12)


def test_independent_images_mi_is_only_the_finite_sample_bias():
    rng = np.random.default_rng(7)
    n, bins = 256 * 256, 16
    a, b = rng.random(n), rng.random(n)
    mi = mutual_information(a, b, bins=bins)
    # The plug-in estimate of MI of independent variables is 1/(2N) times a
    # chi-square with (bins-1)^2 degrees of freedom: mean (bins-1)^2/(2N) =
    # 0.0017 nats (the Miller–Madow bias), standard deviation
    # (bins-1)·sqrt(2)/(2N) = 0.00016. Allow 5 standard deviations.
    bias = (bins - 1) ** 2 / (2 * n)
    sigma = (bins - 1) * math.sqrt(2) / (2 * n)
    assert abs(mi - bias) < 5 * sigma
    nmi = mutual_information(a, b, bins=bins, normalized=True)
    # NMI = 1 + MI / H(A,B) with H(A,B) ≈ 2 log 16 = 5.5 nats
    assert nmi == pytest.approx(1 + mi / (2 * math.log(bins)), rel=1e-3)


def test_invariance_to_bijective_intensity_remaps():
    rng = np.random.default_rng(3)
    levels = 12
    a = rng.integers(0, levels, (100, 120)).astype(float)
    b = (a + rng.integers(0, 3, a.shape)) % levels         # dependent on a, not a function of it
    base = mutual_information(a, b, bins=levels)
    # a non-monotone bijection of the levels that keeps each level in its own bin
    perm = rng.permutation(levels)
    assert mutual_information(a, perm[b.astype(int)].astype(float), bins=levels) == \
        pytest.approx(base, abs=1e-12)
    # a decreasing affine remap of a continuous image reverses its bins exactly
    c = rng.random((100, 120))
    d = c + 0.3 * rng.random(c.shape)
    assert mutual_information(c, 7 - 3 * d, bins=20) == pytest.approx(
        mutual_information(c, d, bins=20), abs=1e-12)


def test_normalized_mi_against_definition(ct):
    other = np.sqrt(ct.array - ct.array.min())[:, ::-1]
    _, (ha, hb, hab) = direct_mi(ct.array, other, 32)
    assert mutual_information(ct, other, normalized=True) == pytest.approx((ha + hb) / hab,
                                                                           rel=1e-10)


def test_mask_and_non_finite_voxels_are_left_out(ct):
    rng = np.random.default_rng(0)
    b = ct.array + rng.normal(0, 100, ct.shape)
    mask = np.zeros(ct.shape, bool)
    mask[20:150, 30:180] = True
    want, _ = direct_mi(ct.array[mask], b[mask], 32)
    assert mutual_information(ct, b, mask=mask) == pytest.approx(want, rel=1e-10)
    b_nan = np.where(mask, b, np.nan)
    with pytest.warns(NonFiniteVoxelsWarning, match=f"{(~mask).sum()} of {mask.size}"):
        assert mutual_information(ct, b_nan) == pytest.approx(want, rel=1e-10)


def test_constant_image_and_bad_arguments_are_refused(ct):
    with pytest.raises(ValueError, match="constant"):
        mutual_information(ct, np.full(ct.shape, 3.0))
    with pytest.raises(ValueError, match="same shape"):
        mutual_information(ct, ct.array[:-1])
    with pytest.raises(ValueError, match="bins"):
        mutual_information(ct, ct, bins=1)
    with pytest.raises(ValueError, match="constant"):
        MutualInformation(ct, Image(np.ones((10, 10))))
    with pytest.raises(ValueError, match="3-D"):
        MutualInformation(ct, Image(np.ones((4, 4, 4))))


def test_evaluator_matches_direct_mi_of_the_warped_image(ct):
    th = np.deg2rad(7.0)
    t = np.array([[np.cos(th), -np.sin(th), 4.0], [np.sin(th), np.cos(th), -6.0], [0, 0, 1]])
    fixed, moving, truth = make_case(ct, t)
    mi = MutualInformation(fixed, moving, bins=32, order=1)
    probe = truth @ np.array([[1, 0, 3.0], [0, 1, -2.0], [0, 0, 1]])
    warped, inside = warp(moving, probe, order=1, reference=fixed)
    # the evaluator bins over each whole image's range, so give those to the reference
    want, _ = direct_mi(fixed.array[inside], warped.array[inside], 32,
                        range_a=(fixed.array.min(), fixed.array.max()),
                        range_b=(moving.array.min(), moving.array.max()))
    assert mi(probe) == pytest.approx(want, rel=1e-9)
    assert mi.overlap(probe) == pytest.approx(inside.mean(), abs=1e-12)
    # the truth is a sharp maximum: a 2 mm shift loses information
    assert mi(truth) > mi(probe) + 0.1


def test_evaluator_sampling_is_deterministic_and_zero_overlap_is_nan(ct):
    fixed, moving, truth = make_case(ct, np.eye(3))
    a = MutualInformation(fixed, moving, sampling=0.25, seed=5)
    b = MutualInformation(fixed, moving, sampling=0.25, seed=5)
    c = MutualInformation(fixed, moving, sampling=0.25, seed=6)
    assert a.n_samples == round(0.25 * ct.array.size)
    probe = np.array([[1, 0, 1.3], [0, 1, 0.4], [0, 0, 1]])
    assert a(probe) == b(probe)
    assert a(probe) != c(probe)
    far = np.array([[1, 0, 1e4], [0, 1, 0], [0, 0, 1]])
    assert math.isnan(a(far))
    assert a.overlap(far) == 0.0
    with pytest.raises(ValueError, match="sampling"):
        MutualInformation(fixed, moving, sampling=1.5)


@pytest.mark.parametrize("n, sizes", [(1, [1]), (8192, [8192]), (8193, [4096, 4097]),
                                      (16384, [8192] * 2), (24576, [6144] * 4),
                                      (32768, [8192] * 4), (40000, [6666, 6667, 6667] * 2)])
def test_the_samples_are_cut_into_an_even_number_of_slabs(n, sizes):
    # ⌈n / 2¹³⌉ contiguous slabs, one more when that is odd and above 1: two threads then
    # share them evenly (3·2¹³ as four slabs, not three).
    from liegeo.mutual_information import SLAB_SAMPLES, _slab_parts

    assert SLAB_SAMPLES == 2 ** 13
    parts = _slab_parts(n)
    assert [p.stop - p.start for p in parts] == sizes
    assert parts[0].start == 0 and parts[-1].stop == n
    assert all(a.stop == b.start for a, b in zip(parts[:-1], parts[1:], strict=True))


@pytest.mark.parametrize("threads", ["1", "2", "3"])
def test_threaded_slabs_give_the_same_histogram(ct, monkeypatch, threads):
    # Cutting the samples into slabs and running them on threads must not change a single
    # count, whichever threads the pool hands them to: the reference is one slab in the
    # calling thread (SLAB_SAMPLES above N). What is asserted is that property — the same
    # bits on 1, 2 and 3 threads, every sample in exactly one slab — never which pool
    # threads ran (on a loaded machine one pool thread may run every other run).
    import sys

    from liegeo import SE2

    module = sys.modules["liegeo.mutual_information"]
    fixed, moving, truth = make_case(ct, SE2().exp([0.14, 3.0, -2.0]))
    monkeypatch.setattr(module, "SLAB_SAMPLES", 10 ** 9)
    serial_eval = MutualInformation(fixed, moving, bins=32, order=3, fast=False)
    serial, serial_mi = serial_eval.joint(truth), serial_eval(truth)
    assert len(serial_eval._backend.parts) == 1
    monkeypatch.setattr(module, "SLAB_SAMPLES", 10_000)
    monkeypatch.setenv("LIEGEO_THREADS", threads)
    mi = MutualInformation(fixed, moving, bins=32, order=3, fast=False)  # backend cut here
    slabs, off_caller = [], []
    one_slab, caller = mi._backend.slab, threading.get_ident()

    def spy(m, part):
        slabs.append(part)
        off_caller.append(threading.get_ident() != caller)
        return one_slab(m, part)

    monkeypatch.setattr(mi._backend, "slab", spy)
    np.testing.assert_array_equal(mi.joint(truth), serial)
    assert mi.n_samples == 201 * 201
    assert len(slabs) == 6                 # ⌈40 401 / 10 000⌉ = 5 slabs, made even
    covered = np.zeros(mi.n_samples, int)  # every sample in exactly one slab
    for part in slabs:
        covered[part] += 1
    np.testing.assert_array_equal(covered, 1)
    # the slabs really were threaded when allowed: in_parallel gives the calling thread
    # the first run only, so some slab ran elsewhere (whichever pool thread took it)
    assert any(off_caller) == (threads != "1")
    assert mi(truth) == serial_mi


def test_the_sample_subset_is_numpy_s_choice_of_the_listed_voxels(monkeypatch):
    # The reference lists every eligible voxel and lets numpy choose among them
    # (np.sort(rng.choice(np.flatnonzero(keep), n, replace=False))); the evaluator draws
    # positions without listing them, mapped 777 voxels at a time: the same subset.
    import sys

    module = sys.modules["liegeo.mutual_information"]
    monkeypatch.setattr(module, "SUBSET_CHUNK", 777)
    rng = np.random.default_rng(1)
    for shape in ((50, 60), (30, 40, 20)):
        for fraction in (None, 0.3, 0.97):
            keep = None if fraction is None else rng.random(shape) < fraction
            flat = np.arange(np.prod(shape)) if keep is None else np.flatnonzero(keep)
            for sampling, seed in ((0.5, 0), (10, 3), (4096, 0), (None, 0), (10 ** 9, 2)):
                n = flat.size if sampling is None else min(
                    flat.size, sampling if isinstance(sampling, int) else round(0.5 * flat.size))
                expected = flat if n >= flat.size else np.sort(
                    np.random.default_rng(seed).choice(flat, size=n, replace=False))
                got = module._subset(keep, int(np.prod(shape)), sampling, seed)
                np.testing.assert_array_equal(got, expected)


@pytest.mark.parametrize("fast", [False, True])
def test_joints_of_many_matrices_are_each_matrix_s_joint(ct, fast):
    # The batched histograms (one compiled call with the fused backend) against joint()
    # of each matrix: the same counts, 2-D and 3-D, with a valid mask on the moving image.
    from liegeo.registration import downsample

    rng = np.random.default_rng(0)
    vol = downsample(data.mri_t1("volume", 2), 2)
    valid = rng.random(vol.shape) > 0.1
    for fixed, moving in ((ct, ct), (vol, Image(vol.array, vol.spacing, valid=valid))):
        d = fixed.ndim
        mi = MutualInformation(fixed, moving, bins=16, order=1, sampling=1024, fast=fast)
        Ts = np.repeat(np.eye(d + 1)[None], 40, axis=0)
        Ts[:, :d, d] = rng.normal(0, 30, (40, d))
        Ts[:, :d, :d] += rng.normal(0, 0.2, (40, d, d))
        np.testing.assert_array_equal(mi.joints(Ts), np.array([mi.joint(T) for T in Ts]))
    with pytest.raises(ValueError, match="homogeneous"):
        mi.joints(np.eye(4))
