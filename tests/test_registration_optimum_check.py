"""register's wrong-optimum check (WrongOptimumWarning), against known truth.

The crop cases' truths come from how the crops were cut (as in
tests/test_initialise.py), never from the code under test.
"""

import warnings

import numpy as np
import pytest

from liegeo import data, register
from liegeo.errors import WrongOptimumWarning
from liegeo.image import Image

#: A wrong optimum is tens of mm off; a captured registration ends within ~0.05 mm
#: (tests/test_initialise.py): 5 mm tells them apart by orders of magnitude.
WRONG_MM = 5.0
RIGHT_MM = 0.25


def _crop_case(a, s, start, size):
    """Fixed: the array less a 20-voxel border; moving: the crop; the truth's translation."""
    fz = tuple(n - 40 for n in a.shape)
    F = Image(a[20:20 + fz[0], 20:20 + fz[1]], s, "fixed")
    M = Image(a[start[0]:start[0] + size[0], start[1]:start[1] + size[1]], s, "moving crop")
    t = s * (np.subtract((20, 20), start) + (np.subtract(fz, 1) - np.subtract(size, 1)) / 2)
    return F, M, t


def _mri():
    return data.mri_t1("slice", 1).array, 1.0


def test_an_off_centre_crop_in_a_wrong_optimum_warns_and_is_not_converged():
    # plain bins: there this crop lands 42 mm off and the check sees it; the default
    # Parzen MI lands 5.6 mm off, too close for the check's coarse grid (issue 12 §6b)
    F, M, t = _crop_case(*_mri(), (0, 15), (104, 107))
    with pytest.warns(WrongOptimumWarning, match='init="search"'):
        res = register(F, M, "SE2", progress=False, histogram="plain")
    assert np.linalg.norm(res.matrix[:2, 2] - t) > WRONG_MM       # it did land wrong
    assert not res.converged
    assert "wrong optimum" in res.message
    # the remedy the warning names recovers the truth, and then nothing is reported
    with warnings.catch_warnings():
        warnings.simplefilter("error", WrongOptimumWarning)
        good = register(F, M, "SE2", init="search", progress=False)
    assert np.linalg.norm(good.matrix[:2, 2] - t) < RIGHT_MM
    assert good.converged


def _moved_ct():
    """The CT slice and a copy moved by 5° and (4, −3) mm (liegeo.warp)."""
    from liegeo import warp

    F = data.ct_head()
    a = np.radians(5.0)
    T = np.array([[np.cos(a), -np.sin(a), 4.0], [np.sin(a), np.cos(a), -3.0], [0, 0, 1]])
    M = warp(F, np.linalg.inv(T), fill=0.0)[0]
    return F, Image(M.array, F.spacing), T


def test_a_normal_case_does_not_warn_and_the_check_does_not_change_the_result():
    F, M, T = _moved_ct()
    with warnings.catch_warnings():
        warnings.simplefilter("error", WrongOptimumWarning)
        on = register(F, M, "SE2", progress=False)
    off = register(F, M, "SE2", progress=False, check_optimum=False)
    assert on.converged and off.converged
    np.testing.assert_array_equal(on.matrix, off.matrix)
    assert on.nfev == off.nfev and on.message == off.message
    np.testing.assert_allclose(on.matrix[:2, 2], T[:2, 2], atol=1.0)   # it is a real case


def test_check_off_keeps_the_wrong_optimum_silent():
    F, M, _ = _crop_case(*_mri(), (0, 15), (104, 107))
    with warnings.catch_warnings():
        warnings.simplefilter("error", WrongOptimumWarning)
        res = register(F, M, "SE2", progress=False, check_optimum=False)
    assert "wrong optimum" not in res.message


@pytest.mark.parametrize("bad", [None, 1, "yes", 0.0])
def test_check_optimum_must_be_a_bool(bad):
    F, M, _ = _moved_ct()
    with pytest.raises(ValueError, match="check_optimum"):
        register(F, M, "SE2", progress=False, check_optimum=bad)


def test_a_start_150_mm_off_that_ends_far_from_the_truth_warns():
    # a capped run from 150 mm off (the slice is 173 mm tall) ends where it overlaps the
    # moving image less than half as much as shifted points do: "cannot be ranked"
    F, M, T = _moved_ct()
    init = np.eye(3)
    init[0, 2] = 150.0
    with pytest.warns(WrongOptimumWarning, match="cannot be ranked"):
        res = register(F, M, "SE2", init=init, steps=1.5, levels=(1,), progress=False,
                       maxiter=60)
    assert np.linalg.norm(res.matrix[:2, 2] - T[:2, 2]) > WRONG_MM
    assert not res.converged

