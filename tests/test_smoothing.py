"""The pyramid's compiled smoothing against scipy's ``gaussian_filter1d`` and a take."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter1d

from liegeo.registration._smoothing import gaussian_taps, smooth_every


@pytest.mark.parametrize("sigma", [0.5, 0.7, 1.0, 1.5, 2.0])
def test_taps_are_scipys_impulse_response(sigma):
    # gaussian_filter1d of a unit impulse is its kernel (symmetric): the same weights
    r, w = gaussian_taps(sigma, half=False)
    impulse = np.zeros(4 * r + 3)
    impulse[2 * r + 1] = 1.0
    response = gaussian_filter1d(impulse, sigma, mode="constant")
    np.testing.assert_allclose(w, response[r + 1:3 * r + 2], rtol=0, atol=1e-15)
    assert w.sum() == pytest.approx(1.0, abs=1e-15)
    # the half-position taps: what they compute is tested below (the mean of two
    # neighbouring filtered values); here only their reach and total weight
    r_half, w_half = gaussian_taps(sigma, half=True)
    assert r_half == r and len(w_half) == len(w) + 1
    assert w_half.sum() == pytest.approx(1.0, abs=1e-15)


@pytest.mark.parametrize("shape", [(23, 18), (13, 17, 11)])
@pytest.mark.parametrize("step", [2, 3, 4])
def test_smooth_every_is_the_filter_then_the_take(shape, step):
    # float64 input: both sum the same float64 products (in another order), so they agree
    # to ~1e-15 of the values (1 here); every axis, whole and half starts, a strided view
    rng = np.random.default_rng(step + len(shape))
    a = rng.random(tuple(2 * n for n in shape))[tuple(slice(None, None, 2) for _ in shape)]
    for axis, n in enumerate(shape):
        m = (n - 1) // step + 1
        for start in (0.0, 0.5, 1.0, float((n - 1 - (m - 1) * step) / 2)):
            if start + step * (m - 1) + (1 if start % 1 else 0) > n - 1:
                continue
            g = gaussian_filter1d(a, step / 2, axis=axis, mode="nearest")
            first = int(start)
            ref = g.take(first + step * np.arange(m), axis)
            if start != first:
                ref = 0.5 * (ref + g.take(first + 1 + step * np.arange(m), axis))
            out = smooth_every(a, axis, start, step, m)
            assert out.shape == ref.shape and out.dtype == np.float64
            np.testing.assert_allclose(out, ref, rtol=0, atol=1e-13)


def test_float32_stays_float32_and_rounds_once():
    # float32 input: the sum in float64 rounded once, as scipy's correlate1d rounds its
    # output; scipy's half positions average two float32 values, so one float32 step
    # (6e-8 of values below 1) may separate the two
    rng = np.random.default_rng(3)
    a = rng.random((31, 20, 9)).astype(np.float32)
    out = smooth_every(a, 0, 0.5, 2, 15)
    g = gaussian_filter1d(a, 1.0, axis=0, mode="nearest")
    ref = 0.5 * (g[0:30:2] + g[1:31:2])
    assert out.dtype == np.float32
    np.testing.assert_allclose(out, ref, rtol=0, atol=1.2e-7)
