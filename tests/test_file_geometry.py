"""Files as they come: NIfTI with trailing singleton axes or without orientation, DICOM
series with missing slices, uneven spacing or gantry tilt — each checked against
SimpleITK's (and nibabel's) reading of files the tests write.

The DICOM series hold intensities that are an affine function of (slice, row, column)
of each file, hence of the world position; the reference function is fitted to
SimpleITK's reading of every single file (its pixels and their world points), so
"the loaded volume holds, at each voxel's world position, what the files say is
there" is checked without liegeo's geometry on the reference side.
"""

import warnings

import nibabel
import numpy as np
import pydicom
import pytest
import SimpleITK as sitk
from nibabel.affines import apply_affine
from pydicom.uid import ExplicitVRLittleEndian, generate_uid
from scipy.spatial.transform import Rotation

from liegeo.errors import (
    FileGeometryWarning,
    GantryTiltWarning,
    MissingSliceWarning,
    NoOrientationWarning,
    UnevenSliceSpacingWarning,
)
from liegeo.io import NotAnImageError, load
from liegeo.world import index_to_world, world_transform, write_itk_transform

CT_SMALL = pydicom.data.get_testdata_file("CT_small.dcm")

#: NIfTI stores the affine in float32 (~1e-7 relative of coordinates up to ~200 mm,
#: ~2e-5 mm) and DICOM positions as decimal strings; 1e-3 mm is far below a voxel.
WORLD_TOL_MM = 1e-3

#: Intensities are float32 in liegeo (~6e-5 relative of values below 1000 HU) and
#: linear interpolation of an affine function is exact up to rounding: 1e-3 HU.
VALUE_TOL = 1e-3

#: RAS (NIfTI) to LPS (ITK): x and y change sign (written out, not liegeo's constant).
FLIP = np.diag([-1.0, -1.0, 1.0, 1.0])


def world_points(image, idx):
    """World points (mm) of integer indices ``(n, 3)`` by the image's own geometry."""
    a = index_to_world(image)
    return idx @ a[:3, :3].T + a[:3, 3]


def sitk_points(ref, idx):
    return np.array([ref.TransformIndexToPhysicalPoint([int(v) for v in i]) for i in idx])


def random_indices(shape, n=60, seed=0):
    return np.random.default_rng(seed).integers(0, np.asarray(shape), size=(n, len(shape)))


def oblique(rotvec_deg, spacing, origin):
    a = np.eye(4)
    a[:3, :3] = Rotation.from_rotvec(np.deg2rad(rotvec_deg)).as_matrix() * np.asarray(spacing)
    a[:3, 3] = origin
    return a


# ----------------------------------------------------------------- NIfTI
def test_nifti_with_a_trailing_singleton_axis_keeps_its_placement(tmp_path):
    """(X, Y, Z, 1) as converters write it: it used to lose orientation and origin."""
    affine = oblique([12.0, -20.0, 35.0], (1.3, 0.8, 2.5), (-40.0, 17.0, 63.0))
    array = np.random.default_rng(1).random((9, 11, 7, 1)).astype(np.float32)
    nii = nibabel.Nifti1Image(array, affine)
    nii.set_qform(affine, code="scanner")
    nii.set_sform(affine, code="scanner")
    path = tmp_path / "converted.nii.gz"
    nibabel.save(nii, path)
    img = load(path)
    assert img.shape == (9, 11, 7)
    idx = random_indices(img.shape)
    ours = world_points(img, idx)
    np.testing.assert_allclose(ours, apply_affine(FLIP @ nibabel.load(path).affine, idx),
                               atol=WORLD_TOL_MM)
    ref = sitk.ReadImage(str(path))                     # SimpleITK reads it as 3-D
    assert ref.GetDimension() == 3
    np.testing.assert_allclose(ours, sitk_points(ref, idx), atol=WORLD_TOL_MM)


def write_unoriented(path, shape, zooms, seed=0):
    nii = nibabel.Nifti1Image(np.random.default_rng(seed).random(shape).astype(np.float32),
                              np.diag([*zooms, 1.0]))
    nii.set_qform(None, code=0)
    nii.set_sform(None, code=0)
    nibabel.save(nii, path)
    assert nibabel.load(path).header["qform_code"] == 0 == nibabel.load(path).header["sform_code"]
    return path


def test_nifti_without_orientation_warns_and_is_placed_as_simpleitk_places_it(tmp_path):
    path = write_unoriented(tmp_path / "bare.nii", (9, 11, 7), (1.3, 0.8, 2.5))
    with pytest.warns(NoOrientationWarning, match=r"qform_code and sform_code are both 0"):
        img = load(path)
    ref = sitk.ReadImage(str(path))
    idx = random_indices(img.shape, seed=2)
    np.testing.assert_allclose(world_points(img, idx), sitk_points(ref, idx), atol=WORLD_TOL_MM)
    assert img.spacing == pytest.approx(ref.GetSpacing(), abs=1e-6)
    # nibabel's affine for such a file (ANALYZE-style: x flipped, centred) is not ITK's
    nib = apply_affine(FLIP @ nibabel.load(path).affine, idx)
    assert np.max(np.abs(nib - sitk_points(ref, idx))) > 1.0


def test_the_tfm_of_two_unoriented_niftis_is_right_in_simpleitk(tmp_path):
    """A known fixed→moving map in liegeo's centred coordinates, written as .tfm: SimpleITK,
    reading the two files itself, must send fixed voxel i's world point to the world point
    of the moving position the map gives (computed in index space, no world involved)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NoOrientationWarning)
        fixed = load(write_unoriented(tmp_path / "f.nii", (9, 11, 7), (1.3, 0.8, 2.5)))
        moving = load(write_unoriented(tmp_path / "m.nii", (12, 8, 10), (0.9, 1.1, 2.0), 1))
    t = np.eye(4)
    t[:3, :3] = Rotation.from_rotvec([0.1, -0.2, 0.15]).as_matrix()
    t[:3, 3] = [3.0, -2.0, 5.0]
    tfm = sitk.ReadTransform(str(write_itk_transform(tmp_path / "t.tfm",
                                                     world_transform(t, fixed, moving))))
    f_ref, m_ref = sitk.ReadImage(str(tmp_path / "f.nii")), sitk.ReadImage(str(tmp_path / "m.nii"))
    idx = random_indices(fixed.shape, n=20, seed=3)
    sf, sm = np.asarray(fixed.spacing), np.asarray(moving.spacing)
    centred_f = (idx - (np.asarray(fixed.shape) - 1) / 2) * sf
    centred_m = centred_f @ t[:3, :3].T + t[:3, 3]
    moving_index = centred_m / sm + (np.asarray(moving.shape) - 1) / 2
    expected = np.array([m_ref.TransformContinuousIndexToPhysicalPoint(list(map(float, j)))
                         for j in moving_index])
    got = np.array([tfm.TransformPoint(p) for p in sitk_points(f_ref, idx)])
    np.testing.assert_allclose(got, expected, atol=WORLD_TOL_MM)


# ----------------------------------------------------------------- DICOM
#: The slices' content: A · t + B · row + C · column (integers, stored exactly in int16),
#: t the slice's position along its stack in steps.
A, B, C = 10, 2, 3


def write_series(folder, t_values, step=2.5, tilt_deg=0.0, pixel=(0.5, 0.8)):
    """One series of the sample CT's header, oblique, files shuffled: slice k at
    ``origin + t_k · step · s`` where s is the normal turned by ``tilt_deg`` towards the
    column direction (a gantry tilt)."""
    folder.mkdir()
    rot = Rotation.from_rotvec(np.deg2rad([20.0, -10.0, 30.0])).as_matrix()
    along_row, down_column = rot[:, 0], rot[:, 1]
    normal = np.cross(along_row, down_column)
    tilt = np.deg2rad(tilt_deg)
    s = np.cos(tilt) * normal + np.sin(tilt) * down_column
    origin = np.array([-30.0, 12.5, 80.0])
    series = generate_uid()
    rows, cols = np.meshgrid(np.arange(128), np.arange(128), indexing="ij")
    order = np.random.default_rng(5).permutation(len(t_values))
    for n, k in enumerate(order):
        ds = pydicom.dcmread(CT_SMALL)
        ds.file_meta.TransferSyntaxUID = ExplicitVRLittleEndian
        ds.SeriesInstanceUID, ds.SOPInstanceUID = series, generate_uid()
        ds.InstanceNumber = int(k) + 1
        ds.ImageOrientationPatient = [float(v) for v in (*along_row, *down_column)]
        ds.ImagePositionPatient = [float(v) for v in origin + t_values[k] * step * s]
        ds.PixelSpacing = [float(v) for v in pixel]
        ds.SliceThickness = step
        stored = np.rint(A * t_values[k]) + B * rows + C * cols
        ds.PixelData = stored.astype(np.int16).tobytes()
        ds.save_as(folder / f"im{n}.dcm", enforce_file_format=True)
    return folder


def truth_from_simpleitk(folder):
    """The affine intensity function of the world point, fitted to SimpleITK's reading of each
    file on its own (pixels and their world points): ``p ↦ [p, 1] @ coef``."""
    points, values = [], []
    for f in sorted(folder.iterdir()):
        ref = sitk.ReadImage(str(f))                       # one slice: (column, row, 0)
        pixels = sitk.GetArrayFromImage(ref)[0]
        for r, c in [(0, 0), (127, 0), (0, 127), (64, 31), (127, 127)]:
            points.append(ref.TransformIndexToPhysicalPoint((c, r, 0)))
            values.append(float(pixels[r, c]))
    design = np.column_stack([np.asarray(points), np.ones(len(points))])
    coef, *_ = np.linalg.lstsq(design, np.asarray(values), rcond=None)
    assert np.max(np.abs(design @ coef - values)) < VALUE_TOL     # it is affine
    return coef


def assert_holds_what_the_files_say(img, folder):
    coef = truth_from_simpleitk(folder)
    idx = np.argwhere(np.ones(img.shape, bool))
    valid = idx if img.valid is None else idx[img.valid.ravel()]
    expected = np.column_stack([world_points(img, valid), np.ones(len(valid))]) @ coef
    np.testing.assert_allclose(img.array[tuple(valid.T)], expected, atol=VALUE_TOL)
    # an orthogonal grid: the voxel axes are perpendicular in the world
    np.testing.assert_allclose(img.direction.T @ img.direction, np.eye(3), atol=1e-9)


def test_a_regular_series_is_read_as_simpleitk_reads_it_without_a_warning(tmp_path):
    folder = write_series(tmp_path / "ct", np.arange(6.0))
    with warnings.catch_warnings():
        warnings.simplefilter("error", FileGeometryWarning)
        img = load(folder)
    reader = sitk.ImageSeriesReader()
    reader.SetFileNames(reader.GetGDCMSeriesFileNames(str(folder)))
    ref = reader.Execute()
    np.testing.assert_array_equal(img.array, sitk.GetArrayFromImage(ref))
    idx = random_indices(img.shape, seed=4)
    np.testing.assert_allclose(world_points(img, idx), sitk_points(ref, idx[:, ::-1]),
                               atol=WORLD_TOL_MM)
    assert_holds_what_the_files_say(img, folder)


def test_a_series_with_a_missing_slice_is_resampled_at_the_true_positions(tmp_path):
    """Slice 4 of 0..9 is absent. Stacked as it was, slices 5..9 sat one step off their
    ImagePositionPatient; now the grid has all ten planes, the fifth interpolated."""
    folder = write_series(tmp_path / "gap", np.array([0, 1, 2, 3, 5, 6, 7, 8, 9], float))
    with pytest.warns(MissingSliceWarning, match=r"1 slice\(s\) missing.*7\.5–12\.5 mm"):
        img = load(folder)
    assert img.shape == (10, 128, 128) and img.valid is None
    assert img.spacing == pytest.approx((2.5, 0.5, 0.8))
    assert_holds_what_the_files_say(img, folder)


def test_an_unevenly_spaced_series_is_resampled_at_the_true_positions(tmp_path):
    folder = write_series(tmp_path / "uneven", np.array([0, 1, 2, 3.6, 4.6, 5.6, 7.0]))
    with pytest.warns(UnevenSliceSpacingWarning, match=r"uneven slice spacing .*2\.5 to 4 mm"):
        img = load(folder)
    assert img.spacing[0] == pytest.approx(2.5)          # the median step
    assert img.shape[0] == 8                             # 0 … 17.5 mm in 2.5 mm steps
    assert_holds_what_the_files_say(img, folder)


def test_a_tilted_series_is_resampled_onto_an_orthogonal_grid(tmp_path):
    """Positions move along a line 15° off the normal (the slices shear); SimpleITK's series
    reader puts them along the normal at |step| apart instead."""
    folder = write_series(tmp_path / "tilt", np.arange(8.0), tilt_deg=15.0)
    with pytest.warns(GantryTiltWarning, match=r"gantry tilt.*15\.00°"):
        img = load(folder)
    assert img.spacing[0] == pytest.approx(2.5 * np.cos(np.deg2rad(15.0)))
    assert img.valid is not None and 0.5 < img.valid.mean() < 1   # sheared corners uncovered
    assert_holds_what_the_files_say(img, folder)


def test_slices_that_are_not_one_volume_are_refused(tmp_path):
    folder = write_series(tmp_path / "mixed", np.arange(3.0))
    f = sorted(folder.iterdir())[0]
    ds = pydicom.dcmread(f)
    ds.ImageOrientationPatient = [1.0, 0.0, 0.0, 0.0, 0.0, -1.0]      # a coronal slice
    ds.save_as(f, enforce_file_format=True)
    with pytest.raises(NotAnImageError, match="not parallel"):
        load(folder)
