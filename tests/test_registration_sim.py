"""register() on Sim(2) and Sim(3): a known similarity (rotation, 4–5 % scale, translation)
is recovered on the sample CT slice and the MRI volume to ≤ 0.1 mm mean displacement over
the head, by the geometric and the local (chart) Nelder–Mead alike.

The truths are built from scipy's Rotation (not from liegeo), and the error is
:func:`liegeo.cases.registration_errors` against that matrix."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from liegeo import Sim2, Sim3, data, register
from liegeo.cases import HEAD_THRESHOLD, make_case, registration_errors

#: The issue's accuracy target (mm, mean over the head voxels).
TARGET_MM = 0.1


def similarity(R, s, t):
    n = len(t)
    X = np.eye(n + 1)
    X[:n, :n] = s * np.asarray(R)
    X[:n, n] = t
    return X


@pytest.fixture(scope="module")
def ct_case():
    # 8°, 5 % larger, 6.4 mm: 10 mm mean displacement at the start
    R = Rotation.from_euler("z", 8.0, degrees=True).as_matrix()[:2, :2]
    return make_case(data.ct_head(), similarity(R, 1.05, [5.0, -4.0]))


@pytest.fixture(scope="module")
def mri_case():
    # 5.4° about a tilted axis, 4 % smaller, 5.4 mm: 7.8 mm mean displacement at the start
    R = Rotation.from_euler("ZYX", [4.0, -3.0, 2.0], degrees=True).as_matrix()
    return make_case(data.mri_t1("volume", 2), similarity(R, 0.96, [3.0, -2.0, 4.0]))


@pytest.mark.parametrize("method", ["geometric", "local"])
def test_ct_sim2_recovers_rotation_scale_and_translation(ct_case, method):
    fixed, moving, truth = ct_case
    start = registration_errors(np.eye(3), truth, fixed, HEAD_THRESHOLD["CT"])
    assert start["mean_mm"] > 8.0                     # the offset really was large
    res = register(fixed, moving, "Sim2", method=method, progress=False)
    err = registration_errors(res.matrix, truth, fixed, HEAD_THRESHOLD["CT"])
    assert err["mean_mm"] <= TARGET_MM
    assert res.groups == ["Sim2"] and res.method == method
    Sim2().check(res.transform[0])                   # a similarity in mm
    assert math.sqrt(np.linalg.det(res.matrix[:2, :2])) == pytest.approx(1.05, abs=1e-3)


@pytest.mark.parametrize("method", ["geometric", "local"])
def test_mri_sim3_recovers_rotation_scale_and_translation(mri_case, method):
    fixed, moving, truth = mri_case
    start = registration_errors(np.eye(4), truth, fixed, HEAD_THRESHOLD["MRI"])
    assert start["mean_mm"] > 6.0
    res = register(fixed, moving, "Sim3", method=method, progress=False)
    err = registration_errors(res.matrix, truth, fixed, HEAD_THRESHOLD["MRI"])
    assert err["mean_mm"] <= TARGET_MM
    assert res.groups == ["Sim3"]
    Sim3().check(res.transform[0])
    assert np.cbrt(np.linalg.det(res.matrix[:3, :3])) == pytest.approx(0.96, abs=1e-3)


# SE(2) cannot fit the scale: the wrong-optimum check finds a turned point that scores higher
# and warns of it. That warning is right to come; the distance is what is asserted here.
@pytest.mark.filterwarnings("ignore::liegeo.errors.WrongOptimumWarning")
def test_a_rigid_search_cannot_reach_a_scaled_truth(ct_case):
    """The Sim(2) result is not an accident of the image: SE(2) on the same case stays
    far from the truth, because 5 % of scale is out of its reach."""
    fixed, moving, truth = ct_case
    res = register(fixed, moving, "SE2", progress=False, levels=(2,))
    assert registration_errors(res.matrix, truth, fixed, HEAD_THRESHOLD["CT"])["mean_mm"] > 1.0
