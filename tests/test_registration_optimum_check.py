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


#: The default start before the "shift" grid: it lands these crops in wrong optima,
#: so they exercise the check (the default itself now recovers them).
OLD_DEFAULT = ("identity", "moments")


def _angle_deg(m):
    return abs(np.degrees(np.arctan2(m[1, 0], m[0, 0])))


def test_an_off_centre_crop_in_a_wrong_optimum_warns_and_is_not_converged():
    # plain bins: there this crop lands 42 mm off and the check sees it; the default
    # Parzen MI lands 5.6 mm off, too close for the check's coarse grid (docs/PERFORMANCE.md §6b)
    F, M, t = _crop_case(*_mri(), (0, 15), (104, 107))
    with pytest.warns(WrongOptimumWarning, match="init=<this warning's .start>") as caught:
        res = register(F, M, "SE2", init=OLD_DEFAULT, progress=False, histogram="plain")
    assert np.linalg.norm(res.matrix[:2, 2] - t) > WRONG_MM       # it did land wrong
    assert not res.converged
    assert "wrong optimum" in res.message
    # the remedy the warning names recovers the truth, and then nothing is reported
    start = _better_start(caught)
    with warnings.catch_warnings():
        warnings.simplefilter("error", WrongOptimumWarning)
        good = register(F, M, "SE2", init=start, progress=False)
    assert np.linalg.norm(good.matrix[:2, 2] - t) < RIGHT_MM
    assert good.converged


def _better_start(caught):
    """The ``.start`` of the one WrongOptimumWarning caught, checked for shape."""
    (w,) = [c.message for c in caught if isinstance(c.message, WrongOptimumWarning)]
    assert w.start.shape == (3, 3) and np.all(np.isfinite(w.start))
    return w.start


# Crops the old default left turned by 159° (MRI) and by −50° (CT), measured: a
# grid of shifts of the result cannot undo a turn, and these were silent before the
# unrotated grid (benchmarks/bench_optimum_check.py).
TURNED = [("mri", (2, 42), (90, 156)), ("ct", (112, 123), (120, 127))]


def _ct_256():
    from liegeo.data import _block_mean

    raw = data.ct_head(full=True)
    return _block_mean(raw.array, 2), 2 * raw.spacing[0]


@pytest.mark.parametrize("source, start, size", TURNED)
def test_a_turned_wrong_optimum_warns(source, start, size):
    F, M, t = _crop_case(*(_mri() if source == "mri" else _ct_256()), start, size)
    with pytest.warns(WrongOptimumWarning, match="with no rotation") as caught:
        res = register(F, M, "SE2", init=OLD_DEFAULT, progress=False)
    # the truth is a pure translation (a crop): the result is turned away from it
    assert _angle_deg(res.matrix) > 30.0
    assert not res.converged and "wrong optimum" in res.message
    # registered again from the point the check found: the truth, no warning
    with warnings.catch_warnings():
        warnings.simplefilter("error", WrongOptimumWarning)
        good = register(F, M, "SE2", init=_better_start(caught), progress=False)
    assert np.linalg.norm(good.matrix[:2, 2] - t) < RIGHT_MM and _angle_deg(good.matrix) < 0.5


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
    F, M, t = _crop_case(*_mri(), (0, 15), (104, 107))
    with warnings.catch_warnings():
        warnings.simplefilter("error", WrongOptimumWarning)
        res = register(F, M, "SE2", init=OLD_DEFAULT, progress=False, check_optimum=False)
    assert np.linalg.norm(res.matrix[:2, 2] - t) > WRONG_MM       # wrong, yet silent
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



def test_a_turned_crop_left_upside_down_warns():
    # a crop of the MNI slice turned by 70°: the shift and moments starts end turned by
    # 180° from the truth (measured 179.6°: the principal axes' sign), where neither shifts of the
    # result nor the unrotated grid beat it, only the result turned back by 180°
    from liegeo import warp

    F, M0, t = _crop_case(*_mri(), (30, 20), (130, 150))
    a = np.radians(70.0)
    turn = np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0, 0, 1]])
    big = Image(np.pad(M0.array, 30), 1.0)
    M = Image(warp(big, np.linalg.inv(turn), fill=0.0)[0].array, 1.0, "turned crop")
    crop = np.eye(3)
    crop[:2, 2] = t
    # the default start before the check's grid of turns, named: with init not given,
    # register now starts again from the check's point and recovers this crop (below)
    with pytest.warns(WrongOptimumWarning, match="turned by 180°") as caught:
        res = register(F, M, "SE2", init=("shift", "moments"), progress=False)
    assert _angle_deg(np.linalg.inv(turn @ crop) @ res.matrix) > 150.0     # upside down
    assert not res.converged
    # from the point the check found (the result turned back): the truth
    good = register(F, M, "SE2", init=_better_start(caught), progress=False)
    assert np.linalg.norm(good.matrix[:2, 2] - (turn @ crop)[:2, 2]) < RIGHT_MM
    assert _angle_deg(np.linalg.inv(turn @ crop) @ good.matrix) < 0.5


def test_an_ordinary_case_never_runs_the_grid_of_turns(monkeypatch):
    # The CT slice moved by 5° and (4, −3) mm beats the unrotated and half-turn grids by
    # far more than the gate (measured 0.32 NMI against 0.05): the grid of turns, the
    # check's costly part, is not run, so ordinary registrations do not pay for it.
    import sys

    module = sys.modules["liegeo.registration.check"]

    def refuse(*args):
        raise AssertionError("the grid of turns ran on an ordinary case")

    monkeypatch.setattr(module, "_rotated", refuse)
    F, M, T = _moved_ct()
    with warnings.catch_warnings():
        warnings.simplefilter("error", WrongOptimumWarning)
        res = register(F, M, "SE2", progress=False)
    np.testing.assert_allclose(res.matrix[:2, 2], T[:2, 2], atol=1.0)


def test_a_turned_crop_from_an_explicit_start_warns_with_a_point_near_the_truth():
    # A CT crop turned by 39° registered from the shift and moments starts (named: no
    # second start) ends 41° off; only the grid of turns sees it, and the point it names
    # is within a few mm and degrees of the truth (measured 2 mm, 1°).
    from liegeo import warp
    from liegeo.data import _block_mean

    raw = data.ct_head(full=True)
    a, s = _block_mean(raw.array, 2), 2 * raw.spacing[0]
    start, size = (69, 25), (157, 155)
    F, M0, t = _crop_case(a, s, start, size)
    pad = [int(np.ceil((np.hypot(*size) - n) / 2)) + 2 for n in size]
    big = Image(np.pad(M0.array, [(p, p) for p in pad]), s)
    c, sn = np.cos(np.radians(39.0)), np.sin(np.radians(39.0))
    turn = np.array([[c, -sn, 0.0], [sn, c, 0.0], [0, 0, 1]])
    M = Image(warp(big, np.linalg.inv(turn), fill=0.0)[0].array, s)
    crop = np.eye(3)
    crop[:2, 2] = t
    truth = turn @ crop
    with pytest.warns(WrongOptimumWarning, match="turned by") as caught:
        res = register(F, M, "SE2", init=("shift", "moments"), progress=False)
    assert _angle_deg(np.linalg.inv(truth) @ res.matrix) > 10.0 and not res.converged
    E = np.linalg.inv(truth) @ _better_start(caught)
    # a coarse grid on ×4 images (7 mm voxels): within a voxel and 5° of the truth
    assert np.linalg.norm(E[:2, 2]) < 7.0 and _angle_deg(E) < 5.0
