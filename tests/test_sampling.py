"""liegeo.registration.sampling: the gradient, the steeper part of a region, the finest
level's voxels."""
import numpy as np
import pytest

from liegeo.image import Image
from liegeo.registration.sampling import check_finest_samples, squared_gradient, steeper_part


def test_squared_gradient_is_exact_on_a_quadratic_inside_and_one_sided_at_the_ends():
    # I = x² + 3y with spacing (0.5, 2) mm: ∂I/∂x = 2x exactly by central differences
    # inside; at the ends the one-sided difference of x² is 2x ∓ h.
    h0, h1 = 0.5, 2.0
    x = h0 * np.arange(7.0)
    y = h1 * np.arange(5.0)
    img = Image(x[:, None] ** 2 + 3 * y[None, :], spacing=(h0, h1))
    g = squared_gradient(img)
    dx = 2 * x
    dx[0], dx[-1] = 2 * x[0] + h0, 2 * x[-1] - h0
    np.testing.assert_allclose(g, (dx[:, None] ** 2 + 9) * np.ones((1, 5)), rtol=1e-6)
    assert g.dtype == np.float32 and g.shape == img.shape


def test_steeper_part_keeps_the_steepest_voxels_a_sort_would():
    rng = np.random.default_rng(3)
    img = Image(rng.random((12, 10, 9)), spacing=(1.0, 1.5, 2.0))
    within = rng.random(img.shape) < 0.7
    within[0] = False
    g = squared_gradient(img)
    for keep in (1, 17, int(within.sum()) - 1):
        expected = np.zeros(img.shape, bool)
        idx = np.flatnonzero(within)[np.argsort(-g[within])[:keep]]
        expected.flat[idx] = True
        np.testing.assert_array_equal(steeper_part(img, within, keep), expected)
    assert steeper_part(img, within, int(within.sum())) is within


def test_a_nan_gradient_counts_as_the_lowest():
    # A NaN voxel makes its four neighbours' gradients NaN: keeping all but four of the
    # finite voxels drops exactly those.
    a = np.random.default_rng(5).random((8, 8))
    a[3, 3] = np.nan
    with pytest.warns(Warning, match="1 of 64"):
        img = Image(a)
    within = np.isfinite(a)
    g = squared_gradient(img)
    assert np.isnan(g).sum() == 4          # its own central differences skip it
    kept = steeper_part(img, within, int(within.sum()) - 4)
    np.testing.assert_array_equal(kept, within & np.isfinite(g))


@pytest.mark.parametrize("bad", ["Edges", "", 1, None, ("edges",)])
def test_check_finest_samples_names_the_choices(bad):
    with pytest.raises(ValueError, match="finest_samples must be one of 'edges', "
                                         "'foreground', 'all', got"):
        check_finest_samples(bad)
    assert check_finest_samples("all") == "all"


def test_squared_gradient_in_slabs_is_the_whole_image_s_gradient_to_the_bit(monkeypatch):
    # Slabs of 37 voxels (rows of 3-7 voxels) against numpy's gradient of the whole
    # image: the same float32 operations per voxel, so equal to the bit, NaN included.
    import sys

    module = sys.modules["liegeo.registration.sampling"]
    rng = np.random.default_rng(5)
    for shape, spacing in (((13, 11, 7), (1.0, 0.5, 2.0)), ((9, 5), (0.7, 1.3))):
        a = (rng.random(shape) * 50).astype(np.float32)
        valid = rng.random(shape) > 0.05
        for image in (Image(a, spacing), Image(a, spacing, valid=valid)):
            ref = np.array(image.array, dtype=np.float32)
            if image.valid is not None:
                ref[~image.valid] = np.nan
            expected = sum(g * g for g in np.gradient(ref, *spacing))
            monkeypatch.setattr(module, "SLAB_VOXELS", 37)
            np.testing.assert_array_equal(squared_gradient(image), expected)
            monkeypatch.undo()


def test_steeper_part_keeps_every_voxel_of_within_when_keep_reaches_the_nan_ones():
    # 4 finite-gradient voxels of within and 3 NaN: keep 5 reaches a NaN one,
    # and then every voxel of within is kept (a NaN counts as the lowest, ties kept).
    a = np.arange(36, dtype=float).reshape(6, 6) ** 2
    valid = np.ones((6, 6), bool)
    valid[0, 0] = False                                 # NaN gradient at and next to it
    img = Image(a, valid=valid)
    g = squared_gradient(img)
    within = np.zeros((6, 6), bool)
    within[0, :2] = within[1, 0] = True                 # the 3 voxels of NaN gradient
    within[4:, 4:] = True                               # 4 finite ones
    assert int((within & np.isfinite(g)).sum()) == 4
    np.testing.assert_array_equal(steeper_part(img, within, 5), within)
    top = steeper_part(img, within, 4)
    np.testing.assert_array_equal(top, within & np.isfinite(g))
