"""World (scanner) coordinates, checked against nibabel's and SimpleITK's own conversions.

SimpleITK reads NIfTI and DICOM itself (origin, spacing, direction in LPS)
and reads .tfm files, so it is an independent reference for every conversion
in liegeo.world; nibabel's ``apply_affine`` is the reference for NIfTI's RAS.
"""

import nibabel
import numpy as np
import pydicom
import pytest
import SimpleITK as sitk
from nibabel.affines import apply_affine
from pydicom.uid import ExplicitVRLittleEndian, generate_uid
from scipy.spatial.transform import Rotation

from liegeo.image import Image
from liegeo.io import load, save
from liegeo.warp import moving_indices, voxel_points
from liegeo.world import (
    RAS_TO_LPS,
    centred_to_world,
    centred_transform,
    index_to_world,
    reorient_like,
    scanner_start,
    world_transform,
    write_itk_transform,
)

CT_SMALL = pydicom.data.get_testdata_file("CT_small.dcm")

#: NIfTI stores the sform in float32 and SimpleITK may rebuild the matrix
#: from the float32 quaternion: ~1e-7 relative of coordinates up to ~200 mm
#: gives ~2e-5 mm; 1e-3 mm is still far below any voxel.
WORLD_TOL_MM = 1e-3


def oblique_affine(rotvec_deg, spacing, origin):
    """A RAS voxel→world affine: rotation (degrees, rotation vector), voxel sizes, origin."""
    a = np.eye(4)
    a[:3, :3] = Rotation.from_rotvec(np.deg2rad(rotvec_deg)).as_matrix() * np.asarray(spacing)
    a[:3, 3] = origin
    return a


def write_nifti(path, array, affine, sform=True):
    nii = nibabel.Nifti1Image(array.astype(np.float32), affine)
    nii.set_qform(affine, code="scanner")
    nii.set_sform(affine, code="scanner" if sform else "unknown")
    nibabel.save(nii, path)
    return path


def random_indices(shape, n=50, seed=0):
    rng = np.random.default_rng(seed)
    return rng.integers(0, np.asarray(shape), size=(n, len(shape)))


def liegeo_world(image, idx):
    """World points of integer indices ``(n, d)`` by liegeo.world, ``(n, d)``."""
    a = index_to_world(image)
    return idx @ a[:-1, :-1].T + a[:-1, -1]


# ----------------------------------------------------------------- NIfTI
@pytest.mark.parametrize("sform", [True, False], ids=["sform", "qform-only"])
def test_nifti_world_coordinates_agree_with_nibabel_and_simpleitk(tmp_path, sform):
    shape = (9, 11, 7)
    aff = oblique_affine([12.0, -20.0, 35.0], (1.3, 0.8, 2.5), (-40.0, 17.0, 63.0))
    path = write_nifti(tmp_path / "obl.nii.gz", np.random.default_rng(1).random(shape), aff,
                       sform=sform)
    img = load(path)
    idx = random_indices(shape)
    ours = liegeo_world(img, idx)
    ras = apply_affine(nibabel.load(path).affine, idx)            # nibabel's resolution
    np.testing.assert_allclose(ours, ras * [-1, -1, 1], atol=WORLD_TOL_MM)
    ref = sitk.ReadImage(str(path))
    lps = np.array([ref.TransformIndexToPhysicalPoint([int(v) for v in i]) for i in idx])
    np.testing.assert_allclose(ours, lps, atol=WORLD_TOL_MM)
    assert img.spacing == pytest.approx(ref.GetSpacing(), abs=1e-5)
    # the centred coordinates (liegeo.warp's convention) map to the same world points
    centred = (idx - (np.asarray(shape) - 1) / 2) * np.asarray(img.spacing)
    c = centred_to_world(img)
    np.testing.assert_allclose(centred @ c[:3, :3].T + c[:3, 3], lps, atol=WORLD_TOL_MM)


def test_saved_nifti_keeps_the_world_coordinates_simpleitk_sees(tmp_path):
    direction = Rotation.from_rotvec([0.3, -0.2, 0.5]).as_matrix()
    img = Image(np.random.default_rng(2).random((6, 8, 5)), (0.7, 1.1, 3.0),
                direction=direction, origin=(10.0, -25.0, 40.0))
    path = save(img, tmp_path / "out.nii.gz")
    ref = sitk.ReadImage(str(path))
    idx = random_indices(img.shape, seed=3)
    lps = np.array([ref.TransformIndexToPhysicalPoint([int(v) for v in i]) for i in idx])
    np.testing.assert_allclose(liegeo_world(img, idx), lps, atol=WORLD_TOL_MM)
    np.testing.assert_allclose(sitk.GetArrayFromImage(ref), img.array.transpose(2, 1, 0))


# ----------------------------------------------------------------- DICOM
def write_oblique_series(folder, n_slices=5, pixel_spacing=(0.5, 0.8), gap=2.5):
    """The sample CT as a series: oblique orientation, non-square pixels, slices shuffled."""
    folder.mkdir()
    rot = Rotation.from_rotvec(np.deg2rad([20.0, -10.0, 30.0])).as_matrix()
    along_row, down_column = rot[:, 0], rot[:, 1]
    normal = np.cross(along_row, down_column)
    origin = np.array([-30.0, 12.5, 80.0])
    base = pydicom.dcmread(CT_SMALL)
    series = generate_uid()
    order = [k for k in (3, 0, 4, 1, 2) if k < n_slices]       # file names not in order
    for n, k in enumerate(order):
        ds = pydicom.dcmread(CT_SMALL)
        ds.file_meta.TransferSyntaxUID = ExplicitVRLittleEndian
        ds.SeriesInstanceUID = series
        ds.SOPInstanceUID = generate_uid()
        ds.InstanceNumber = k + 1
        ds.ImageOrientationPatient = [float(v) for v in (*along_row, *down_column)]
        ds.ImagePositionPatient = [float(v) for v in origin + k * gap * normal]
        ds.PixelSpacing = [float(v) for v in pixel_spacing]
        ds.SliceThickness = gap
        arr = np.roll(base.pixel_array, 7 * k, axis=1).copy()      # each slice its own
        ds.PixelData = arr.tobytes()
        ds.save_as(folder / f"im{n}.dcm", enforce_file_format=True)
    return folder


def test_dicom_series_world_coordinates_agree_with_simpleitk(tmp_path):
    folder = write_oblique_series(tmp_path / "ct")
    img = load(folder)
    reader = sitk.ImageSeriesReader()
    reader.SetFileNames(reader.GetGDCMSeriesFileNames(str(folder)))
    ref = reader.Execute()
    # SimpleITK's index is (column, row, slice): liegeo's (slice, row, column) reversed
    np.testing.assert_array_equal(img.array, sitk.GetArrayFromImage(ref))
    assert img.spacing == pytest.approx(ref.GetSpacing()[::-1], abs=1e-4)
    idx = random_indices(img.shape, seed=4)
    lps = np.array([ref.TransformIndexToPhysicalPoint([int(v) for v in i[::-1]]) for i in idx])
    np.testing.assert_allclose(liegeo_world(img, idx), lps, atol=WORLD_TOL_MM)


def test_dicom_non_square_pixels_are_not_swapped(tmp_path):
    # PixelSpacing is [between rows, between columns] = (array axis 0, array axis 1)
    ds = pydicom.dcmread(CT_SMALL)
    ds.PixelSpacing = [0.5, 0.8]
    path = tmp_path / "rect.dcm"
    ds.save_as(path)
    img = load(path)
    ref = sitk.ReadImage(str(path))                  # spacing (column, row, slice)
    assert img.spacing == pytest.approx((ref.GetSpacing()[1], ref.GetSpacing()[0]))
    assert img.spacing == pytest.approx((0.5, 0.8))
    # and in a series: rows 0.5 mm apart, columns 0.8 mm apart
    vol = load(write_oblique_series(tmp_path / "series", n_slices=3))
    assert vol.spacing[1:] == pytest.approx((0.5, 0.8))
    world = index_to_world(vol)
    assert np.linalg.norm(world[:3, 1]) == pytest.approx(0.5)     # one row down
    assert np.linalg.norm(world[:3, 2]) == pytest.approx(0.8)     # one column across


# ----------------------------------------------------- transforms, .tfm
def two_oblique_images():
    rng = np.random.default_rng(5)
    fixed = Image(rng.random((10, 12, 8)), (1.2, 0.9, 2.0),
                  direction=Rotation.from_rotvec([0.2, 0.1, -0.3]).as_matrix(),
                  origin=(-50.0, 30.0, 10.0))
    moving = Image(rng.random((9, 14, 11)), (1.0, 1.5, 1.1),
                   direction=Rotation.from_rotvec([-0.1, 0.4, 0.2]).as_matrix(),
                   origin=(20.0, -5.0, 33.0))
    return fixed, moving


def sitk_image(img):
    """A SimpleITK image with ``img``'s geometry; its index (x, y, z) is liegeo's (0, 1, 2)."""
    ref = sitk.GetImageFromArray(np.ascontiguousarray(img.array.transpose(2, 1, 0)))
    ref.SetSpacing(img.spacing)
    ref.SetOrigin(img.origin)
    ref.SetDirection(img.direction.ravel().tolist())
    return ref


def test_world_transform_maps_fixed_points_where_the_warp_samples_the_moving_image():
    fixed, moving = two_oblique_images()
    t = np.eye(4)
    t[:3, :3] = Rotation.from_rotvec([0.05, -0.1, 0.08]).as_matrix()
    t[:3, 3] = [2.0, -3.0, 1.5]
    w = world_transform(t, fixed, moving)
    # liegeo.warp: fixed voxel i is resampled at moving (continuous) index j
    i = random_indices(fixed.shape, seed=6).T
    points = voxel_points(fixed.shape, fixed.spacing)[:, np.ravel_multi_index(i, fixed.shape)]
    j, _ = moving_indices(points, t, moving.shape, moving.spacing)
    f_ref, m_ref = sitk_image(fixed), sitk_image(moving)
    p = np.array([f_ref.TransformIndexToPhysicalPoint([int(v) for v in col]) for col in i.T])
    q = np.array([m_ref.TransformContinuousIndexToPhysicalPoint(col.tolist()) for col in j.T])
    np.testing.assert_allclose(p @ w[:3, :3].T + w[:3, 3], q, atol=1e-9)
    np.testing.assert_allclose(centred_transform(w, fixed, moving), t, atol=1e-12)


@pytest.mark.parametrize("d", [2, 3])
def test_itk_transform_file_is_read_by_simpleitk_as_the_same_map(tmp_path, d):
    rng = np.random.default_rng(7)
    w = np.eye(d + 1)
    w[:d, :d] = rng.normal(size=(d, d)) * 0.1 + np.eye(d)           # any affine map
    w[:d, d] = rng.normal(size=d) * 20
    path = write_itk_transform(tmp_path / "t.tfm", w)
    tf = sitk.ReadTransform(str(path))
    p = rng.normal(size=(20, d)) * 50
    got = np.array([tf.TransformPoint(x.tolist()) for x in p])
    np.testing.assert_allclose(got, p @ w[:d, :d].T + w[:d, d], atol=1e-9)
    with pytest.raises(ValueError, match="last row"):
        write_itk_transform(tmp_path / "bad.tfm", np.ones((d + 1, d + 1)))


def test_ras_and_lps_differ_by_the_sign_of_x_and_y():
    p = np.array([10.0, 20.0, 30.0, 1.0])
    np.testing.assert_array_equal(RAS_TO_LPS @ p, [-10.0, -20.0, 30.0, 1.0])
    np.testing.assert_array_equal(RAS_TO_LPS @ RAS_TO_LPS, np.eye(4))


def test_reorienting_keeps_every_voxel_where_it_was_in_the_world():
    fixed, _ = two_oblique_images()
    # a moving image stored the other way round: axes permuted and one flipped
    perm = fixed.direction[:, [2, 0, 1]] * [1, -1, 1]
    moving = Image(np.random.default_rng(8).random((5, 6, 7)), (2.0, 1.0, 3.0),
                   direction=perm, origin=(4.0, 5.0, 6.0))
    out, axes, signs = reorient_like(moving, fixed)
    assert (axes, signs) == ((1, 2, 0), (-1, 1, 1))
    np.testing.assert_allclose(out.direction.T @ fixed.direction, np.eye(3), atol=1e-12)
    # every new voxel holds the old voxel at the same world point
    a_old, a_new = index_to_world(moving), index_to_world(out)
    j = np.indices(out.shape).reshape(3, -1)
    world = a_new[:3, :3] @ j + a_new[:3, 3:]
    i = np.linalg.solve(a_old[:3, :3], world - a_old[:3, 3:])
    np.testing.assert_allclose(i, np.rint(i), atol=1e-9)
    i = np.rint(i).astype(int)
    np.testing.assert_array_equal(out.array[tuple(j)], moving.array[tuple(i)])
    same, axes, signs = reorient_like(fixed, fixed)
    assert same is fixed and axes == (0, 1, 2) and signs == (1, 1, 1)


def test_scanner_starts_centre_and_identity():
    fixed, moving = two_oblique_images()
    f_ref, m_ref = sitk_image(fixed), sitk_image(moving)
    centre_f = (np.asarray(fixed.shape) - 1) / 2
    # fixed points: the centre and one voxel along each axis from it (continuous indices)
    idx = np.vstack([centre_f, centre_f + np.eye(3)])
    p = np.array([f_ref.TransformContinuousIndexToPhysicalPoint(i.tolist()) for i in idx])
    centred = ((idx - centre_f) * np.asarray(fixed.spacing)).T

    def moving_world(t):
        j, _ = moving_indices(centred, t, moving.shape, moving.spacing)
        return np.array([m_ref.TransformContinuousIndexToPhysicalPoint(c.tolist())
                         for c in j.T])

    # identity: every fixed point lands on its own world position (SimpleITK's geometry)
    np.testing.assert_allclose(moving_world(scanner_start(fixed, moving, "identity")), p,
                               atol=1e-9)
    # centre: the fixed centre lands on the moving centre, and the world steps are kept
    # (a pure translation in the scanner's frame)
    q = moving_world(scanner_start(fixed, moving, "centre"))
    centre_m = (np.asarray(moving.shape) - 1) / 2
    np.testing.assert_allclose(q[0], m_ref.TransformContinuousIndexToPhysicalPoint(
        centre_m.tolist()), atol=1e-9)
    np.testing.assert_allclose(q[1:] - q[0], p[1:] - p[0], atol=1e-9)
    # two axis-aligned images: the identity, register's own default start
    a, b = Image(np.zeros((4, 5))), Image(np.zeros((6, 3)), 2.0, origin=(7.0, 1.0))
    np.testing.assert_array_equal(scanner_start(a, b, "centre"), np.eye(3))
    with pytest.raises(ValueError, match="how must be"):
        scanner_start(a, b, "moments")


def test_a_warped_image_sits_on_the_reference_grid_in_the_world():
    from liegeo.warp import warp

    fixed, moving = two_oblique_images()
    warped, _ = warp(moving, np.eye(4), reference=fixed)
    np.testing.assert_array_equal(index_to_world(warped), index_to_world(fixed))


def test_multiframe_dicom_slices_are_spaced_by_spacing_between_slices(tmp_path):
    # Overlapping slices (5 mm thick, 2.5 mm apart): the grid step is the spacing between
    # slices, not the thickness.
    ds = pydicom.dcmread(CT_SMALL)
    ds.file_meta.TransferSyntaxUID = ExplicitVRLittleEndian
    frames = np.stack([np.roll(ds.pixel_array, 5 * k, axis=1) for k in range(3)])
    ds.NumberOfFrames = 3
    ds.PixelData = frames.tobytes()
    ds.SliceThickness = 5.0
    ds.SpacingBetweenSlices = 2.5
    path = tmp_path / "frames.dcm"
    ds.save_as(path, enforce_file_format=True)
    img = load(path)
    assert img.shape == frames.shape
    assert img.spacing[0] == pytest.approx(2.5)
