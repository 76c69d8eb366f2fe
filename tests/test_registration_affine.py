"""``register(..., "affine")`` and ``liegeo register --group affine``: every orientation-preserving
affine map, and a warning naming ``affine`` when a volume-preserving group meets images that
differ in scale.

The truths are hand-made matrices (scipy's Rotation for their rotation part); the moving
images are the sample images resampled at ``truth⁻¹ y`` with scipy's ``map_coordinates``
(not liegeo's warp), and the error is computed here: the mean distance, over the head
voxels of the fixed image, between where the estimate and the truth send them.
"""

import json
import warnings

import numpy as np
import pytest
from PIL import Image as PILImage
from scipy.ndimage import map_coordinates
from scipy.spatial.transform import Rotation

from liegeo import data, register
from liegeo.__main__ import main
from liegeo.errors import ScaleDifferenceWarning
from liegeo.groups import by_name
from liegeo.image import Image
from liegeo.registration.check import _volume_preserving

#: The accuracy asked of a registration (mm, mean over the head), as for Sim(n)
#: (tests/test_registration_sim.py): measured 0.013 mm on the CT slice below and
#: 0.038 mm on the MNI crop (rigid+SL on the same pairs: 4.6 and 1.3 mm), so 0.1 mm is
#: ~3× the larger measurement and far below a volume left unfitted.
TARGET_MM = 0.1

#: Head voxels: CT above −500 HU, MRI above 20 (liegeo.cases.HEAD_THRESHOLD).
CT_HEAD, MRI_HEAD = -500.0, 20.0


def affine(rotation, linear, t):
    """``[[R · linear, t], [0, 1]]``."""
    d = len(t)
    a = np.eye(d + 1)
    a[:d, :d] = np.asarray(rotation) @ np.asarray(linear)
    a[:d, d] = t
    return a


def moved(image, truth):
    """``image`` resampled at ``truth⁻¹ y`` (``y`` centred mm on its own grid), cubic, the
    image's minimum outside: registering it to ``image`` should return ``truth``."""
    a = image.array
    s, c = np.asarray(image.spacing), (np.asarray(a.shape) - 1) / 2
    idx = np.indices(a.shape).reshape(a.ndim, -1)
    y = (idx - c[:, None]) * s[:, None]
    inv = np.linalg.inv(truth)
    x = inv[:-1, :-1] @ y + inv[:-1, -1:]
    out = map_coordinates(a, x / s[:, None] + c[:, None], order=3, mode="constant",
                          cval=float(a.min()))
    return Image(out.reshape(a.shape), image.spacing, "moving")


def mean_error(estimate, truth, image, threshold):
    """Mean distance (mm) between ``estimate · x`` and ``truth · x`` over the head voxels."""
    s, c = np.asarray(image.spacing), (np.asarray(image.shape) - 1) / 2
    x = (np.argwhere(image.array > threshold) - c) * s
    diff = np.asarray(estimate) - np.asarray(truth)
    return float(np.linalg.norm(x @ diff[:-1, :-1].T + diff[:-1, -1], axis=1).mean())


@pytest.fixture(scope="module")
def ct_affine():
    # 6°, scales 1.10 and 1.02 along the axes, a 4 % shear, (4, −3) mm: det 1.122
    R = Rotation.from_euler("z", 6.0, degrees=True).as_matrix()[:2, :2]
    truth = affine(R, [[1.10, 0.04], [0.0, 1.02]], [4.0, -3.0])
    fixed = data.ct_head()
    return fixed, moved(fixed, truth), truth


def test_the_affine_pipeline_recovers_a_volume_change_on_the_ct_slice(ct_affine):
    fixed, moving, truth = ct_affine
    assert mean_error(np.eye(3), truth, fixed, CT_HEAD) > 8.0     # far from the start
    res = register(fixed, moving, "affine", progress=False)
    assert res.converged, res.message
    assert res.groups == ["SE2", "Sim2", "SL2"]
    assert mean_error(res.matrix, truth, fixed, CT_HEAD) <= TARGET_MM
    # the volume change itself: 0.1 mm over a head of radius ~80 mm is ~0.1 % of scale,
    # so det (two scales) within 0.5 %
    assert np.linalg.det(res.matrix[:2, :2]) == pytest.approx(np.linalg.det(truth[:2, :2]),
                                                             rel=5e-3)


@pytest.mark.slow
def test_the_affine_pipeline_recovers_a_volume_change_in_3d():
    a = data.mri_t1("volume", 2)                                   # 98×116×94 at 2 mm
    fixed = Image(a.array[8:90, 8:108, 6:88], a.spacing, "fixed")  # 82×100×82, the head
    R = Rotation.from_euler("ZYX", [4.0, -3.0, 2.0], degrees=True).as_matrix()
    truth = affine(R, [[1.06, 0.03, 0.0], [0.0, 0.97, 0.02], [0.0, 0.0, 1.04]],
                   [3.0, -2.0, 4.0])                               # det 1.069
    res = register(fixed, moved(fixed, truth), "affine", progress=False)
    assert res.converged, res.message
    assert res.groups == ["SE3", "Sim3", "SL3"]
    assert mean_error(res.matrix, truth, fixed, MRI_HEAD) <= TARGET_MM


def test_only_volume_preserving_groups_are_checked_for_scale():
    # det exp(X) = exp(tr X): SO, SE, SL have traceless generators, Sim's log-scale has not
    assert all(_volume_preserving([by_name(n)]) for n in ("SO2", "SE2", "SL2", "SE3", "SL3"))
    assert not any(_volume_preserving([by_name(n)]) for n in ("Sim2", "Sim3"))
    assert not _volume_preserving([by_name("SE2"), by_name("Sim2"), by_name("SL2")])


def registration_warnings(fixed, moving, group):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = register(fixed, moving, group, progress=False)
    return res, [w.message for w in caught if issubclass(w.category, ScaleDifferenceWarning)]


@pytest.mark.parametrize("group", ["SE2", "rigid+SL"])
def test_a_scaled_pair_warns_naming_affine_a_rigid_pair_does_not(group):
    fixed = data.mri_t1("slice", 1)
    R = Rotation.from_euler("z", 5.0, degrees=True).as_matrix()[:2, :2]
    _, scaled = registration_warnings(fixed, moved(fixed, affine(R, 1.05 * np.eye(2),
                                                                 [3.0, -2.0])), group)
    assert len(scaled) == 1 and "'affine'" in str(scaled[0]), scaled
    assert scaled[0].scale > 1.0                    # the moving head is the larger
    res, none = registration_warnings(fixed, moved(fixed, affine(R, np.eye(2), [3.0, -2.0])),
                                      group)
    assert none == [] and res.converged


def test_the_command_line_fits_an_affine_map_and_warns_without_it(tmp_path, capsys):
    # two PNGs of the BrainWeb T1 slice (1 mm pixels), the second 6 % larger along its rows
    # and turned 3°; liegeo's matrix is in (row, column) mm about the array centres
    t1 = data.brainweb_t1()
    R = Rotation.from_euler("z", 3.0, degrees=True).as_matrix()[:2, :2]
    truth = affine(R, np.diag([1.06, 1.0]), [2.0, -1.5])
    paths = [str(tmp_path / "fixed.png"), str(tmp_path / "moving.png")]
    PILImage.fromarray(t1.array.astype(np.uint8)).save(paths[0])
    m = moved(t1, truth).array
    PILImage.fromarray(np.clip(np.rint(m), 0, 255).astype(np.uint8)).save(paths[1])
    assert main(["register", *paths, "--group", "affine", "--out", str(tmp_path / "a"),
                 "--quiet"]) == 0
    record = json.loads((tmp_path / "a" / "transform.json").read_text())
    assert record["group"] == "affine"
    # measured 0.0025 mm; 0.05 mm leaves room for the 8-bit rounding of the PNG on other
    # machines, while SE2's answer on the same files (below) is 2.7 mm off
    assert mean_error(record["liegeo_matrix"], truth, t1, MRI_HEAD) <= 0.05
    assert main(["register", *paths, "--out", str(tmp_path / "b"), "--quiet"]) == 0
    err = capsys.readouterr().err
    assert "differ in scale" in err and "'affine'" in err, err


def test_each_pipeline_makes_its_own_number_of_passes_unless_told(ct_affine):
    # rounds=None: PIPELINE_ROUNDS of the pipeline named (affine 6: after 3 it ended 0.67 mm
    # off, options.py); a number given is used as it is. One coarse level, few iterations:
    # only the plan is asserted here — the passes' accuracy is the test above.
    from liegeo.registration import PIPELINE_ROUNDS

    fixed, moving, _ = ct_affine
    quick = dict(levels=(4,), maxiter=3, progress=False, check_optimum=False)
    for name, stages in (("affine", 3), ("rigid+SL", 2)):
        res = register(fixed, moving, name, **quick)
        assert len(res.runs) == stages * PIPELINE_ROUNDS[name]
        assert len(register(fixed, moving, name, rounds=2, **quick).runs) == stages * 2
    assert PIPELINE_ROUNDS == {"rigid+SL": 3, "affine": 6}
