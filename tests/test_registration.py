"""Registration accuracy from known transforms on the sample images, and bad input.

The error measure is the issue's: the mean over the head (fixed intensity above
a threshold) of ‖T_est x − T_true x‖ in mm, computed here from the voxel grid
independently of the library.
"""

import math
import warnings

import numpy as np
import pytest
from helpers import assert_not_blank, assert_not_clipped, render
from scipy.linalg import expm
from scipy.spatial.transform import Rotation

from liegeo import data
from liegeo.cases import make_case
from liegeo.errors import NotInGroupError
from liegeo.groups import SE2, SO2, Rn
from liegeo.image import Image, NonFiniteVoxelsWarning
from liegeo.registration import RegistrationResult, register


def mean_displacement_error(est, truth, fixed, threshold):
    """Mean ‖(est − truth) x‖ (mm) over voxels x of ``fixed`` brighter than ``threshold``."""
    idx = np.argwhere(fixed.array > threshold)
    x = (idx - (np.array(fixed.shape) - 1) / 2) * np.array(fixed.spacing)
    d = len(fixed.shape)
    diff = (est[:d, :d] - truth[:d, :d]) @ x.T + (est[:d, d] - truth[:d, d])[:, None]
    return float(np.linalg.norm(diff, axis=0).mean())


def rigid_2d(deg, tx, ty):
    th = np.deg2rad(deg)
    return np.array([[np.cos(th), -np.sin(th), tx], [np.sin(th), np.cos(th), ty], [0, 0, 1]])


def rigid_3d(deg, axis, mm, direction):
    t = np.eye(4)
    t[:3, :3] = Rotation.from_rotvec(np.deg2rad(deg) * np.asarray(axis) / np.linalg.norm(axis)
                                     ).as_matrix()
    t[:3, 3] = mm * np.asarray(direction) / np.linalg.norm(direction)
    return t


HU_HEAD = -500          # CT voxels above this are head (air is −1000 HU)
MRI_BRAIN = 20          # MNI T1 voxels above this are brain (background 0)


@pytest.fixture(scope="module")
def ct_case():
    # 10° and 8 mm (along a diagonal) from the identity, as the issue asks
    return make_case(data.ct_head(), rigid_2d(10.0, 8 * math.cos(0.6), 8 * math.sin(0.6)))


@pytest.fixture(scope="module")
def mri_volume():
    return data.mri_t1("volume", 2)


@pytest.mark.parametrize("method", ["geometric", "local"])
def test_ct_se2_from_10_degrees_8_mm(ct_case, method):
    fixed, moving, truth = ct_case
    res = register(fixed, moving, "SE2", method=method, progress=False)
    err = mean_displacement_error(res.matrix, truth, fixed, HU_HEAD)
    assert err <= 0.1
    start = mean_displacement_error(np.eye(3), truth, fixed, HU_HEAD)
    assert start > 8                                  # the offset really was large
    assert res.groups == ["SE2"] and res.method == method
    assert res.nit == len(res.history) == len(res.mi)
    assert res.nfev > res.nit
    np.testing.assert_allclose(res.matrix, res.transform[0], atol=0)


@pytest.mark.parametrize("method", ["geometric", "local"])
def test_ct_rigid_plus_sl_with_stretch_and_shear(method):
    stretch_shear = expm(np.array([[0.04, 0.05], [0.01, -0.04]]))   # traceless: det 1
    truth = rigid_2d(6.0, 4.0, -3.0)
    truth[:2, :2] = truth[:2, :2] @ stretch_shear
    fixed, moving, truth = make_case(data.ct_head(), truth)
    res = register(fixed, moving, "rigid+SL", method=method, progress=False)
    assert res.groups == ["SE2", "SL2"]
    assert mean_displacement_error(res.matrix, truth, fixed, HU_HEAD) <= 0.2
    # the SL(2) factor has det 1 and the whole map is rigid @ SL
    assert np.linalg.det(res.transform[1]) == pytest.approx(1.0, abs=1e-9)
    composed = res.transform[0].copy()
    composed[:2, :2] = composed[:2, :2] @ res.transform[1]
    np.testing.assert_allclose(res.matrix, composed, atol=1e-12)


def test_any_registered_group_of_the_image_dimension_is_accepted_by_name_or_instance():
    # SO(2) has no special case in registration.py: it is found in the registry and
    # handled through its vocabulary (space_dim, matrix, from_matrix) only
    fixed, moving, truth = make_case(data.ct_head(), rigid_2d(4.0, 0.0, 0.0))
    for group in ("SO2", SO2(), SO2):
        res = register(fixed, moving, group, progress=False, levels=(2, 1))
        assert res.groups == ["SO2"] and res.transform[0].shape == (2, 2)
        assert mean_displacement_error(res.matrix, truth, fixed, HU_HEAD) <= 0.1


def test_sl2_alone_recovers_a_pure_deformation():
    a = expm(np.array([[0.03, -0.04], [0.02, -0.03]]))
    t = np.eye(3)
    t[:2, :2] = a
    fixed, moving, truth = make_case(data.ct_head(), t)
    res = register(fixed, moving, "SL2", method="local", progress=False)
    assert mean_displacement_error(res.matrix, truth, fixed, HU_HEAD) <= 0.1
    assert res.transform[0].shape == (2, 2)


@pytest.mark.parametrize("method", ["geometric", "local"])
def test_mri_se3_from_5_degrees_5_mm(mri_volume, method):
    truth = rigid_3d(5.0, [1, 2, 2], 5.0, [2, -1, 2])
    fixed, moving, truth = make_case(mri_volume, truth)
    res = register(fixed, moving, "SE3", method=method, progress=False, sampling=2 ** 15)
    assert res.runs[-1]["n_samples"] == 2 ** 15
    assert mean_displacement_error(res.matrix, truth, fixed, MRI_BRAIN) <= 0.2


@pytest.mark.parametrize("method", ["geometric", "local"])
def test_multimodal_t1_against_tissue_contrast(mri_volume, method):
    truth = rigid_3d(5.0, [-1, 1, 2], 5.0, [1, 1, -1])
    fixed, moving, truth = make_case(mri_volume, truth, other=data.mri_tissue("volume", 2),
                                     noise=0.01)
    res = register(fixed, moving, "SE3", method=method, progress=False)
    assert mean_displacement_error(res.matrix, truth, fixed, MRI_BRAIN) <= 0.3


@pytest.mark.parametrize("method", ["geometric", "local"])
def test_multimodal_slice(method):
    fixed, moving, truth = make_case(data.mri_t1("slice", 1), rigid_2d(-8.0, 5.0, -4.0),
                                     other=data.mri_tissue("slice", 1), noise=0.01)
    res = register(fixed, moving, "SE2", method=method, progress=False)
    assert mean_displacement_error(res.matrix, truth, fixed, MRI_BRAIN) <= 0.3


@pytest.mark.parametrize("method", ["geometric", "local"])
def test_multimodal_brainweb_t1_against_pd(method):
    # the classic MI pair (same anatomy, T1 and proton density), PD moved by 7° and 7.2 mm;
    # the BrainWeb background is 0 like the MNI one, so the same head threshold applies
    fixed, moving, truth = make_case(data.brainweb_t1(), rigid_2d(7.0, -4.0, 6.0),
                                     other=data.brainweb_pd(), noise=0.01)
    res = register(fixed, moving, "SE2", method=method, progress=False)
    assert mean_displacement_error(np.eye(3), truth, fixed, MRI_BRAIN) > 5
    assert mean_displacement_error(res.matrix, truth, fixed, MRI_BRAIN) <= 0.3


def test_non_finite_voxels_are_masked_and_registration_still_works(ct_case):
    fixed, moving, truth = ct_case
    holes = np.array(moving.array)
    holes[90:100, 40:60] = np.nan                      # a dropped-out patch inside the head
    with pytest.warns(NonFiniteVoxelsWarning):
        moving_nan = Image(holes, moving.spacing, "holes")
    res = register(fixed, moving_nan, "SE2", progress=False)
    assert mean_displacement_error(res.matrix, truth, fixed, HU_HEAD) <= 0.1


def test_zero_overlap_costs_inf_and_the_search_goes_on():
    ct = data.ct_head()
    fixed, moving, truth = make_case(ct, rigid_2d(0.0, 3.0, 0.0))
    # start 150 mm off along axis 0 (the image is 173 mm tall) with 1.5 L steps:
    # some start vertices and trial points see no overlap at all
    init = rigid_2d(0.0, 150.0, 0.0)
    res = register(fixed, moving, "SE2", init=init, steps=1.5, levels=(1,), progress=False,
                   maxiter=60)
    values = [t.f for rec in res.history for t in rec.trials]
    start_values = res.history[0].fvals_before
    assert math.inf in values or math.inf in list(start_values)
    assert np.isfinite(res.mi[-1])
    assert res.nit > 5


def test_bad_input_is_refused(ct_case, mri_volume):
    fixed, moving, _ = ct_case
    with pytest.raises(ValueError, match="2-D but moving image .* 3-D"):
        register(fixed, mri_volume, "SE2", progress=False)
    with pytest.raises(ValueError, match="SE3 acts on 3-D images but the images are 2-D"):
        register(fixed, moving, "SE3", progress=False)
    with pytest.raises(ValueError, match="unknown registration group 'Sim9'.*SE2.*rigid"):
        register(fixed, moving, "Sim9", progress=False)
    with pytest.raises(ValueError, match="R2 does not act on images"):
        register(fixed, moving, Rn(2), progress=False)
    with pytest.raises(ValueError, match="pass the group by name"):
        register(fixed, moving, SE2(length_scale=5.0), progress=False)
    with pytest.raises(NotInGroupError, match="SL2 has no translation part"):
        register(fixed, moving, "SL2", init=rigid_2d(0.0, 1.0, 0.0), progress=False)
    with pytest.raises(ValueError, match="method"):
        register(fixed, moving, "SE2", method="powell", progress=False)
    with pytest.raises(ValueError, match="constant"):
        register(fixed, np.full(fixed.shape, 5.0), "SE2", spacing=fixed.spacing, progress=False)
    with pytest.raises(ValueError, match="spacing"):
        register(fixed.array, moving.array, "SE2", spacing=0.0, progress=False)
    with pytest.raises(ValueError, match="levels"):
        register(fixed, moving, "SE2", levels=(0,), progress=False)
    # refused before the coarse level runs (which interpolates linearly whatever order says)
    with pytest.raises(ValueError, match="order must be 1"):
        register(fixed, moving, "SE2", order=2, progress=False)
    with pytest.raises(NotInGroupError, match="SE2"):
        register(fixed, moving, "SE2", init=np.diag([2.0, 1.0, 1.0]), progress=False)
    with pytest.raises(NotInGroupError, match="non-finite"):
        register(fixed, moving, "SE2", init=np.full((3, 3), np.nan), progress=False)
    with pytest.raises(ValueError, match="keeps no voxel"):
        register(fixed, moving, "SE2", sampling=0, progress=False)
    with pytest.raises(ValueError, match="mask has shape"):
        register(fixed, moving, "SE2", mask=np.ones((3, 3), bool), progress=False)
    with pytest.raises(ValueError, match="rounds"):
        register(fixed, moving, "rigid+SL", rounds=0, progress=False)


def test_progress_bar_shows_mi_and_diameter_and_can_be_silenced(ct_case, capsys):
    fixed, moving, _ = ct_case
    register(fixed, moving, "SE2", progress=True, levels=(4,), maxiter=5)
    err = capsys.readouterr().err
    assert "MI" in err and "diam" in err and "SE2" in err
    register(fixed, moving, "SE2", progress=False, levels=(4,), maxiter=5)
    captured = capsys.readouterr()
    assert captured.err == "" and captured.out == ""


def test_save_load_and_plot(ct_case, tmp_path, png_dir):
    fixed, moving, _ = ct_case
    res = register(fixed, moving, "rigid+SL", progress=False, levels=(4,), maxiter=15, rounds=2)
    path = tmp_path / "reg.npz"
    res.save(path)
    with pytest.raises(ValueError, match=".npz"):
        res.save(tmp_path / "reg.bin")
    back = RegistrationResult.load(path)
    np.testing.assert_array_equal(back.matrix, res.matrix)
    np.testing.assert_array_equal(back.mi, res.mi)
    assert back.groups == res.groups and back.nit == res.nit and back.nfev == res.nfev
    assert len(back.runs) == len(res.runs) == 4
    assert len(back.history) == res.nit
    np.testing.assert_array_equal(back.history[-1].simplex, res.history[-1].simplex)
    # history is in search units; to_mm converts a stage's element back
    np.testing.assert_allclose(res.to_mm(res.runs[0]["result"].x), res.runs[0]["result"].x
                               * np.array([[1, 1, res.length_scale]] * 2 + [[1, 1, 1]]),
                               atol=1e-12)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ax = res.plot()
    assert len(ax.lines) == 1 + (len(res.runs) - 1)     # MI curve + one line per run boundary
    pixels = render(ax.figure, png_dir / "registration_convergence.png")
    assert_not_blank(pixels)
    assert_not_clipped(ax.figure)
