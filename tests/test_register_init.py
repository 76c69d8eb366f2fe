"""register(init=...) by name, the default start, and moments that ignore a ringing background.

Expected values come from how the images were made (known rotations,
placements) or from scipy (``ndimage.center_of_mass``), not from the code
under test; ``initial_transform`` is liegeo.registration.start's own public function,
tested against known truth in tests/test_initialise.py, and here only the
wiring of ``register`` to it is checked.
"""

import numpy as np
import pytest
from scipy import ndimage

from liegeo import data, register, warp
from liegeo.errors import WrongOptimumWarning
from liegeo.image import Image
from liegeo.registration import DEFAULT_INIT
from liegeo.registration.start import HOW, image_moments, initial_transform


def _rot2(deg):
    a = np.radians(deg)
    return np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])


def _case(deg, shift):
    """The MNI T1 2 mm slice padded by 20 voxels, and itself turned by ``deg`` and moved."""
    img = data.mri_t1("slice", 2)
    F = Image(np.pad(img.array, 20), img.spacing, "fixed")
    truth = np.eye(3)
    truth[:2, :2], truth[:2, 2] = _rot2(deg), shift
    M = Image(warp(F, np.linalg.inv(truth), fill=0.0)[0].array, F.spacing, "moving")
    return F, M, truth


def _angle_deg(found, truth):
    E = np.linalg.inv(truth) @ found
    return abs(np.degrees(np.arctan2(E[1, 0], E[0, 0])))


# A start simplex of 1e-9 search units is blind by design (one MI at every vertex): the
# warning it raises is register telling the truth, not what these tests check.
# With no iteration the result is the start itself, not an optimum: the check may rightly
# find a better point near it (WrongOptimumWarning); that is not what is tested here either.
@pytest.mark.filterwarnings("ignore::liegeo.errors.BlindObjectiveWarning")
@pytest.mark.filterwarnings("ignore::liegeo.errors.WrongOptimumWarning")
@pytest.mark.parametrize("how", HOW[:5])
def test_an_init_name_starts_where_initial_transform_says(how):
    F, M, _ = _case(30, [4.0, -6.0])
    # no iteration and a start simplex of 1e-9 search units (L ≈ 0.1 m: 1e-7 mm, 1e-9 rad):
    # the answer, the best vertex, is the start to within that
    res = register(F, M, "SE2", init=how, levels=(1,), maxiter=0, steps=1e-9, progress=False)
    np.testing.assert_allclose(res.matrix, initial_transform(F, M, how), atol=1e-6)


@pytest.mark.filterwarnings("ignore::liegeo.errors.BlindObjectiveWarning")
def test_the_default_runs_the_first_level_from_each_default_start_and_keeps_the_best():
    F, M, truth = _case(30, [4.0, -6.0])
    assert DEFAULT_INIT == ("shift", "moments")
    res = register(F, M, "SE2", levels=(1,), maxiter=0, steps=1e-9, progress=False)
    # the moments' start is the one near the truth (30° away from the identity)
    np.testing.assert_allclose(res.matrix, initial_transform(F, M, "moments"), atol=1e-6)
    assert _angle_deg(res.matrix, truth) < 5 < _angle_deg(np.eye(3), truth)
    # both runs' evaluations are counted: 2 × (dim + 1) start vertices
    assert res.nfev == 2 * res.runs[0].result.nfev == 8
    assert len(res.runs) == 1


# the identity start alone ends at a lower optimum (its result turned finds more MI),
# which register rightly warns of;
# the test is about which of the two starts is kept
@pytest.mark.filterwarnings("ignore::liegeo.errors.WrongOptimumWarning")
def test_a_tuple_of_names_keeps_the_start_of_highest_mi():
    F, M, _ = _case(30, [4.0, -6.0])
    one = register(F, M, "SE2", init="moments", levels=(1,), progress=False)
    both = register(F, M, "SE2", init=("identity", "moments"), levels=(1,), progress=False)
    alone = register(F, M, "SE2", init="identity", levels=(1,), progress=False)
    assert both.mi[-1] == max(one.mi[-1], alone.mi[-1])
    assert both.nfev == one.nfev + alone.nfev


# maxiter=0 with a 1e-9 simplex: every vertex has the same MI, which register rightly warns of
@pytest.mark.filterwarnings("ignore::liegeo.errors.BlindObjectiveWarning")
def test_a_group_without_translation_starts_at_the_identity_by_default():
    F, M, _ = _case(30, [0.0, 0.0])
    res = register(F, M, "SL2", levels=(1,), maxiter=0, steps=1e-9, progress=False)
    np.testing.assert_allclose(res.matrix, np.eye(3), atol=1e-8)


def test_the_default_recovers_a_turn_the_identity_start_misses():
    F, M, truth = _case(-80, [6.0, -9.0])
    # from the identity: measured 87.7° off (tests/test_initialise.py), and warned
    with pytest.warns(WrongOptimumWarning):
        far = register(F, M, "SE2", init="identity", progress=False)
    assert _angle_deg(far.matrix, truth) > 30
    found = register(F, M, "SE2", progress=False).matrix
    # a captured run ends within ~0.04°; a wrong optimum is tens of degrees away
    assert _angle_deg(found, truth) < 0.25
    assert np.linalg.norm(found[:2, 2] - truth[:2, 2]) < 0.25


def test_an_unknown_init_name_is_refused_by_name():
    F, M, _ = _case(0, [0.0, 0.0])
    with pytest.raises(ValueError, match=r"init must be a \(3, 3\) matrix or one of "
                                         r"'identity'.*'search', got 'moment'"):
        register(F, M, "SE2", init="moment", progress=False)


def test_moments_ignore_a_background_that_rings_below_zero():
    # a bright object on 0, then a quarter of the background pushed down by up to
    # 4 % of the range (as a cubic resampling's ringing does: the MNI T1 turned by 90°
    # had 24 % of its voxels below 0): with weights ``I − min`` the whole background weighs
    rng = np.random.default_rng(5)
    a = np.zeros((60, 50))
    a[10:25, 30:45] = 1.0 + rng.random((15, 15))
    ringing = a.copy()
    background = (a == 0) & (rng.random(a.shape) < 0.25)
    ringing[background] = -0.08 * rng.random(background.sum())
    spacing = (1.0, 2.0)
    ref = (np.array(ndimage.center_of_mass(a)) - (np.array(a.shape) - 1) / 2) * spacing
    centre, _ = image_moments(Image(ringing, spacing))
    # the object's own centre of mass (scipy, clean image): only the object weighs; the
    # weights are I − b with b the 1st percentile (−0.08 here) instead of I: measured
    # 0.002 mm off (the naive centre: 9.6 mm)
    np.testing.assert_allclose(centre, ref, atol=0.1)
    naive = (np.array(ndimage.center_of_mass(ringing - ringing.min()))
             - (np.array(a.shape) - 1) / 2) * spacing
    assert np.abs(naive - ref).max() > 2.0           # what the minimum as background gives


def test_the_default_start_ranks_its_candidates_with_the_finest_level_s_kernel(monkeypatch):
    # the shift and moments starts rank their candidates with the compiled MI kernel when
    # the finest level uses it (loaded anyway), and numpy when called alone
    import liegeo.registration.start as start

    seen = {}
    coarse_mi, candidate_mi = start.coarse_mi, start._candidate_mi

    def spy_coarse(*args, fast=False, **kw):
        seen["shift"] = fast
        return coarse_mi(*args, fast=fast, **kw)

    def spy_candidate(fixed, moving, fast):
        seen["moments"] = fast
        return candidate_mi(fixed, moving, fast)

    monkeypatch.setattr(start, "coarse_mi", spy_coarse)
    monkeypatch.setattr(start, "_candidate_mi", spy_candidate)
    F, M, _ = _case(20, (4.0, -3.0))
    register(F, M, "SE2", progress=False, check_optimum=False)
    assert seen == {"shift": True, "moments": True}
    initial_transform(F, M, "moments")
    assert seen["moments"] is False


# the identity start alone ends at a lower optimum, which register rightly warns of
@pytest.mark.filterwarnings("ignore::liegeo.errors.WrongOptimumWarning")
def test_the_starts_run_one_after_the_other_or_side_by_side_to_the_same_bits(monkeypatch):
    # When one evaluation already spreads over numba's threads (MutualInformation.threaded)
    # the first level's runs go one after the other, else side by side on the pool; each
    # is the run it would be alone, so the result is the same bits either way.
    import importlib

    from liegeo.mutual_information import MutualInformation

    solve = importlib.import_module("liegeo.registration.solve")
    monkeypatch.setenv("LIEGEO_THREADS", "2")
    F, M, _ = _case(30, [4.0, -6.0])
    calls = []
    in_parallel = solve.in_parallel
    monkeypatch.setattr(solve, "in_parallel",
                        lambda tasks: calls.append(len(tasks)) or in_parallel(tasks))
    out = {}
    for threaded in (True, False):
        monkeypatch.setattr(MutualInformation, "threaded", property(lambda _, t=threaded: t))
        calls.clear()
        out[threaded] = register(F, M, "SE2", init=("identity", "moments"), progress=False)
        assert calls == ([] if threaded else [2])           # the schedule taken
    np.testing.assert_array_equal(out[True].matrix, out[False].matrix)
    assert out[True].nfev == out[False].nfev
