"""One check per shared argument (bins, order, mask, levels, sampling), the same refusal
from every entry point that takes it (validation written once; by name, before any work)."""

import numpy as np
import pytest

from liegeo.groups import by_name
from liegeo.image import Image
from liegeo.mutual_information import MutualInformation, entropies, mutual_information
from liegeo.validation import (
    MAX_BINS,
    check_bins,
    check_levels,
    check_mask,
    check_order,
    check_sampling,
)
from liegeo.viz import mi_profile, plot_joint_histogram
from liegeo.warp import spline_coefficients, warp

RNG = np.random.default_rng(0)
A = Image(RNG.random((20, 24)), (1.0, 1.0))
B = Image(RNG.random((20, 24)), (1.0, 1.0))


@pytest.mark.parametrize("bad", [1, 0, -3, MAX_BINS + 1, 10 ** 6, 2.5, "32", True, None])
def test_bad_bins_are_named(bad):
    with pytest.raises(ValueError, match=f"bins must be an integer from 2 to {MAX_BINS}"):
        check_bins(bad)


def test_good_values_pass_through():
    assert check_bins(2) == 2 and check_bins(np.int64(64)) == 64 and check_bins(32.0) == 32
    assert check_order(1) == 1 and check_order(3) == 3
    assert check_mask(None, (2, 2)) is None
    assert check_mask([[1, 0], [0, 1]], (2, 2)).dtype == bool
    assert check_levels(None, [(64, 64)]) == (2, 1)
    assert check_levels([4, 2, 1], [(64, 64), (40, 50)]) == (4, 2, 1)
    assert check_sampling(0.5) == 0.5 and check_sampling(100) == 100


@pytest.mark.parametrize("bad", [0, 2, 5, "3", True, 3.5])
def test_bad_orders_are_named(bad):
    with pytest.raises(ValueError, match="order must be 1 .* or 3"):
        check_order(bad)


def test_bad_masks_levels_and_sampling_are_named():
    with pytest.raises(ValueError, match=r"mask has shape \(3,\), fixed image \(2, 2\)"):
        check_mask(np.ones(3, bool), (2, 2))
    with pytest.raises(ValueError, match="mask must be boolean"):
        check_mask(np.full((2, 2), 0.5), (2, 2))
    with pytest.raises(ValueError, match="levels must be a sequence"):
        check_levels(2, [(64, 64)])
    with pytest.raises(ValueError, match="levels must be positive"):
        check_levels((), [(64, 64)])
    with pytest.raises(ValueError, match=r"factor 16 leaves fewer than 8 voxels .*64.*is 9"):
        check_levels((16, 1), [(64, 64)])
    with pytest.raises(ValueError, match="keeps no voxel"):
        check_sampling(0)
    with pytest.raises(ValueError, match="fraction must be in"):
        check_sampling(1.5)


def test_every_entry_point_refuses_bins_and_order_the_same_way():
    se2 = by_name("SE2")
    entry_bins = [lambda b: MutualInformation(A, B, bins=b), lambda b: entropies(A, B, bins=b),
                  lambda b: mutual_information(A, B, bins=b),
                  lambda b: plot_joint_histogram(A, B, bins=b),
                  lambda b: mi_profile(A, B, se2, se2.identity(), 0, [0.0], bins=b)]
    for call in entry_bins:
        with pytest.raises(ValueError, match="bins must be an integer from 2 to 1024"):
            call(10 ** 6)
    entry_order = [lambda o: MutualInformation(A, B, order=o), lambda o: warp(A, np.eye(3), o),
                   lambda o: spline_coefficients(A.array, o),
                   lambda o: mi_profile(A, B, se2, se2.identity(), 0, [0.0], order=o)]
    for call in entry_order:
        with pytest.raises(ValueError, match="order must be 1"):
            call(2)
