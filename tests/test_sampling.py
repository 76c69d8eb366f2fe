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
