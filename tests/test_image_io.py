"""The Image type's validation and liegeo.load on every supported format."""

import shutil
import warnings

import nibabel
import numpy as np
import pydicom
import pytest
from PIL import Image as PILImage

from liegeo import data
from liegeo.image import Image, NonFiniteVoxelsWarning, as_image
from liegeo.io import ColourImageWarning, NotAnImageError, load
from liegeo.mutual_information import MutualInformation, mutual_information

CT_SMALL = pydicom.data.get_testdata_file("CT_small.dcm")


# ----------------------------------------------------------------- Image
def test_image_stores_float32_spacing_and_name():
    img = Image(np.arange(12, dtype=np.int16).reshape(3, 4), spacing=0.5, name="toy")
    assert img.array.dtype == np.float32
    assert img.spacing == (0.5, 0.5)
    assert img.valid is None
    assert img.extent_mm == (1.0, 1.5)
    grid = img.physical_grid()
    assert grid.shape == (3, 4, 2)
    # origin at the array centre (shape - 1) / 2, axis order kept
    np.testing.assert_allclose(grid[1, 0], [0.0, -0.75])
    assert not img.array.flags.writeable


def test_image_stores_a_fortran_ordered_array_and_mask_in_c_order():
    # a NIfTI file loads Fortran-ordered: the image holds the same voxels in C order
    a = np.asfortranarray(np.random.default_rng(0).random((4, 5, 6)))
    valid = np.asfortranarray(a > 0.1)
    img = Image(a, valid=valid)
    assert img.array.flags.c_contiguous and img.valid.flags.c_contiguous
    np.testing.assert_array_equal(img.array, a.astype(np.float32))
    np.testing.assert_array_equal(img.valid, valid)


def test_image_keeps_its_own_read_only_mask_so_its_intensity_range_stays_true():
    # intensity_range is computed once: that holds only because nothing can change the
    # voxels or the mask after the image is made (the caller's mask is copied, not shared)
    a = np.arange(20.0).reshape(4, 5)
    valid = a < 15
    img = Image(a, valid=valid)
    assert img.intensity_range() == (0.0, 14.0)
    valid[:] = True                                  # the caller's array, not the image's
    assert img.intensity_range() == (0.0, 14.0) and img.valid.sum() == 15
    with pytest.raises(ValueError, match="read-only"):
        img.valid[0, 0] = False
    with pytest.raises(ValueError, match="read-only"):
        img.array[3, 4] = 100.0


@pytest.mark.parametrize("spacing", [0.0, -1.0, (1.0, 0.0), (1.0, np.inf), (1.0, np.nan),
                                     (1.0, 2.0, 3.0)])
def test_zero_negative_or_non_finite_spacing_is_refused(spacing):
    with pytest.raises(ValueError, match="spacing"):
        Image(np.zeros((4, 4)), spacing=spacing, name="bad")


def test_non_finite_voxels_are_masked_with_a_warning():
    a = np.arange(16.0).reshape(4, 4)
    a[1, 2] = np.nan
    a[3, 3] = np.inf
    with pytest.warns(NonFiniteVoxelsWarning, match="2 of 16 voxels"):
        img = Image(a, name="holes")
    assert img.valid is not None and img.valid.sum() == 14
    assert not img.valid[1, 2] and not img.valid[3, 3]
    assert np.isfinite(img.array).all()
    with pytest.raises(ValueError, match="every voxel"):
        Image(np.full((3, 3), np.nan))


def test_constant_image_is_refused_for_mi():
    with pytest.raises(ValueError, match="constant"):
        Image(np.full((5, 5), 7.0), name="flat").intensity_range()


def test_wrong_dimension_and_as_image():
    with pytest.raises(ValueError, match="2-D or 3-D"):
        Image(np.zeros(5))
    with pytest.raises(ValueError, match="2-D or 3-D"):
        Image(np.zeros((2, 2, 2, 2)))
    img = as_image(np.zeros((3, 3)), spacing=(1.0, 2.0))
    assert img.spacing == (1.0, 2.0)
    assert as_image(img) is img
    with pytest.raises(ValueError, match="contradicts"):
        as_image(img, spacing=3.0)


# ------------------------------------------------------------------ load
def test_load_dicom_file_applies_rescale_and_spacing():
    img = load(CT_SMALL)
    ds = pydicom.dcmread(CT_SMALL)
    want = ds.pixel_array * float(ds.RescaleSlope) + float(ds.RescaleIntercept)
    np.testing.assert_array_equal(img.array, want.astype(np.float32))
    assert ds.RescaleIntercept == -1024                   # so the rescale really matters
    assert img.spacing == pytest.approx((0.661468, 0.661468))
    assert img.name == "CT_small.dcm"


def test_load_dicom_series_folder(tmp_path):
    positions = [10.0, 0.0, 5.0]                          # written out of order on purpose
    ds0 = pydicom.dcmread(CT_SMALL)
    for k, z in enumerate(positions):
        ds = pydicom.dcmread(CT_SMALL)
        ds.ImagePositionPatient = [0.0, 0.0, z]
        ds.ImageOrientationPatient = [1, 0, 0, 0, 1, 0]
        arr = ds0.pixel_array.copy()
        arr[0, 0] = k                                     # tag each slice
        ds.PixelData = arr.tobytes()
        ds.save_as(tmp_path / f"slice{k}.dcm")
    (tmp_path / "notes.txt").write_text("not dicom")
    vol = load(tmp_path)
    assert vol.shape == (3, 128, 128)
    assert vol.spacing == pytest.approx((5.0, 0.661468, 0.661468))
    # sorted by position 0, 5, 10 → files 1, 2, 0; rescale intercept -1024
    np.testing.assert_array_equal(vol.array[:, 0, 0], np.array([1, 2, 0]) - 1024.0)


def test_load_nifti_with_spacing_and_scaling(tmp_path):
    data = np.arange(4 * 5 * 6, dtype=np.int16).reshape(4, 5, 6)
    nii = nibabel.Nifti1Image(data, np.diag([2.0, 3.0, 4.0, 1.0]))
    nii.header.set_zooms((2.0, 3.0, 4.0))
    nii.header.set_slope_inter(0.5, 10.0)
    path = tmp_path / "vol.nii.gz"
    nibabel.save(nii, path)
    img = load(path)
    assert img.shape == (4, 5, 6)
    assert img.spacing == (2.0, 3.0, 4.0)
    np.testing.assert_allclose(img.array, data * 0.5 + 10.0)
    assert img.array.flags.c_contiguous          # nibabel's array is Fortran-ordered


@pytest.mark.parametrize("suffix", [".png", ".tif"])
def test_load_png_and_tiff(tmp_path, suffix):
    a = (np.arange(30 * 40) % 251).astype(np.uint8).reshape(30, 40)
    path = tmp_path / f"slice{suffix}"
    PILImage.fromarray(a).save(path)
    img = load(path, spacing=(0.8, 0.9))
    np.testing.assert_array_equal(img.array, a)
    assert img.spacing == (0.8, 0.9)
    rgb = tmp_path / f"rgb{suffix}"
    PILImage.fromarray(np.stack([a, a, a], -1)).save(rgb)
    with warnings.catch_warnings():
        warnings.simplefilter("error")                     # grey stored as RGB: nothing lost
        grey = load(rgb)
    np.testing.assert_array_equal(grey.array, a)
    assert grey.spacing == (1.0, 1.0)
    colour = tmp_path / f"colour{suffix}"
    PILImage.fromarray(np.stack([a, a // 2, a // 3], -1)).save(colour)
    with pytest.warns(ColourImageWarning, match="RGB colour image; registering its luminance"):
        lum = load(colour)
    np.testing.assert_allclose(lum.array, 0.299 * a + 0.587 * (a // 2) + 0.114 * (a // 3),
                               atol=1.0)                   # pillow rounds to 8 bits


def test_load_npy_without_pickle(tmp_path):
    np.save(tmp_path / "a.npy", np.ones((3, 4, 5)))
    assert load(tmp_path / "a.npy").shape == (3, 4, 5)
    np.save(tmp_path / "obj.npy", np.array([{"a": 1}], dtype=object), allow_pickle=True)
    with pytest.raises(NotAnImageError, match="could not be read"):
        load(tmp_path / "obj.npy")


def test_files_that_are_not_images_get_a_clear_error(tmp_path):
    txt = tmp_path / "notes.txt"
    txt.write_text("hello")
    with pytest.raises(NotAnImageError, match=r"expected one of .*\.nii\.gz"):
        load(txt)
    fake = tmp_path / "fake.dcm"
    fake.write_text("hello")
    with pytest.raises(NotAnImageError, match="could not be read"):
        load(fake)
    png = tmp_path / "broken.png"
    png.write_bytes(b"\x89PNG garbage")
    with pytest.raises(NotAnImageError):
        load(png)
    np.save(tmp_path / "line.npy", np.ones(5))
    with pytest.raises(NotAnImageError, match="2-D or 3-D"):
        load(tmp_path / "line.npy")
    with pytest.raises(FileNotFoundError):
        load(tmp_path / "missing.nii")
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(NotAnImageError, match="no DICOM"):
        load(empty)


def test_dicom_without_extension_is_recognised(tmp_path):
    target = tmp_path / "IM0001"
    shutil.copy(CT_SMALL, target)
    assert load(target).shape == (128, 128)


def test_load_nifti_with_a_leading_singleton_axis_keeps_the_right_spacing(tmp_path):
    # a one-slice NIfTI stored as (1, ny, nz): the 2-D image's spacing is (y, z)
    nii = nibabel.Nifti1Image(np.arange(12, dtype=np.float32).reshape(1, 3, 4),
                              np.diag([5.0, 0.7, 0.9, 1.0]))
    path = tmp_path / "one_slice.nii"
    nibabel.save(nii, path)
    img = load(path)
    assert img.shape == (3, 4)
    assert img.spacing == pytest.approx((0.7, 0.9))


def test_load_refuses_a_4d_nifti_series(tmp_path):
    nii = nibabel.Nifti1Image(np.zeros((4, 5, 6, 2), np.float32), np.eye(4))
    nibabel.save(nii, tmp_path / "fmri.nii.gz")
    with pytest.raises(NotAnImageError, match="expected a 2-D or 3-D"):
        load(tmp_path / "fmri.nii.gz")


def test_a_folder_with_one_dicom_file_loads_as_that_slice(tmp_path):
    shutil.copy(CT_SMALL, tmp_path / "only.dcm")
    img = load(tmp_path)
    np.testing.assert_array_equal(img.array, load(CT_SMALL).array)
    assert img.spacing == pytest.approx((0.661468, 0.661468))


def test_dicom_folders_mixing_series_or_repeating_a_slice_are_refused(tmp_path):
    from pydicom.uid import generate_uid

    mixed, repeated = tmp_path / "mixed", tmp_path / "repeated"
    mixed.mkdir()
    repeated.mkdir()
    for k in range(2):
        ds = pydicom.dcmread(CT_SMALL)
        ds.ImagePositionPatient = [0.0, 0.0, 0.0]        # both at one position
        ds.save_as(repeated / f"s{k}.dcm")
        ds.SeriesInstanceUID = generate_uid()            # and each its own series
        ds.save_as(mixed / f"s{k}.dcm")
    with pytest.raises(NotAnImageError, match="mixes 2 DICOM series"):
        load(mixed)
    with pytest.raises(NotAnImageError, match="share a position"):
        load(repeated)


# ------------------------------------------- placement in the world frame
def test_image_placement_defaults_and_validation():
    img = Image(np.zeros((3, 4, 5)), (1.0, 2.0, 3.0))      # the old two-argument call
    np.testing.assert_array_equal(img.direction, np.eye(3))
    assert img.origin == (0.0, 0.0, 0.0)
    assert not img.direction.flags.writeable
    turned = Image(np.zeros((3, 4)), direction=[[0, 1], [1, 0]], origin=(5.0, -2.0))
    assert turned.origin == (5.0, -2.0)
    copy = turned.with_array(np.ones((3, 4)))
    np.testing.assert_array_equal(copy.direction, turned.direction)
    assert copy.origin == turned.origin
    with pytest.raises(ValueError, match="unit vectors"):
        Image(np.zeros((3, 4)), direction=[[2.0, 0.0], [0.0, 1.0]])
    with pytest.raises(ValueError, match="singular"):
        Image(np.zeros((3, 4)), direction=[[1.0, 1.0], [0.0, 0.0]])
    with pytest.raises(ValueError, match="direction must be a finite 2×2"):
        Image(np.zeros((3, 4)), direction=np.eye(3))
    with pytest.raises(ValueError, match="origin"):
        Image(np.zeros((3, 4)), origin=(1.0, 2.0, 3.0))
    with pytest.raises(ValueError, match="with_array needs shape"):
        turned.with_array(np.ones((4, 3)))


def test_png_is_placed_as_itk_places_it(tmp_path):
    import SimpleITK as sitk

    from liegeo.world import index_to_world

    a = (np.arange(6 * 9) % 200).astype(np.uint8).reshape(6, 9)
    path = tmp_path / "plane.png"
    PILImage.fromarray(a).save(path)
    img = load(path)
    ref = sitk.ReadImage(str(path))                  # ITK's index is (column, row)
    for row, col in [(0, 0), (5, 0), (0, 8), (3, 4)]:
        ours = index_to_world(img) @ [row, col, 1.0]
        np.testing.assert_allclose(ours[:2], ref.TransformIndexToPhysicalPoint((col, row)))


# ------------------------------------- invalid voxels holding extreme values
def _masked_ct(fill: float) -> Image:
    ct = data.ct_head()
    a = ct.array.copy()
    valid = np.ones(a.shape, bool)
    valid[90:100, 95:105] = False                    # a block inside the head
    a[~valid] = fill
    return Image(a, ct.spacing, "masked", valid=valid)


def test_invalid_voxels_do_not_change_the_intensity_range():
    ct = data.ct_head()
    want = _masked_ct(0.0)
    valid_values = ct.array[want.valid]
    for fill in (1e6, -1e6):
        assert _masked_ct(fill).intensity_range() == (float(valid_values.min()),
                                                      float(valid_values.max()))


@pytest.mark.parametrize("order", [1, 3])
def test_invalid_voxels_holding_extremes_do_not_change_mi(order):
    ct = data.ct_head()
    shift = np.eye(3)
    shift[:2, 2] = [0.3, -0.45]                      # off the grid: interpolation matters
    ordinary, extreme = _masked_ct(0.0), _masked_ct(1e6)
    # as the moving image (interpolated) and as the fixed image (sampled)
    for fixed_a, fixed_b, moving_a, moving_b in [(ct, ct, ordinary, extreme),
                                                 (ordinary, extreme, ct, ct)]:
        mi_a = MutualInformation(fixed_a, moving_a, order=order, sampling=None)(shift)
        mi_b = MutualInformation(fixed_b, moving_b, order=order, sampling=None)(shift)
        assert mi_a == pytest.approx(mi_b, abs=1e-9)
    # the plain function too (no interpolation: the mask alone decides)
    assert mutual_information(ct, ordinary) == pytest.approx(mutual_information(ct, extreme),
                                                             abs=1e-12)


@pytest.mark.parametrize("fast", [False, True])
def test_invalid_moving_voxels_leave_the_histogram_like_invalid_fixed_ones(fast):
    # At the identity, a block marked invalid in the moving image must drop the same
    # voxel pairs as the same block marked invalid in the fixed image (which sampling
    # skips); the block holds neither image's extreme, so the bin ranges agree too.
    ct = data.ct_head()
    masked = _masked_ct(0.0)
    block = ct.array[~masked.valid]
    assert ct.array.min() < block.min() and block.max() < ct.array.max()
    masked_ct = Image(ct.array, ct.spacing, "masked", valid=masked.valid)
    a = MutualInformation(ct, masked_ct, order=1, sampling=None, fast=fast)(np.eye(3))
    b = MutualInformation(masked_ct, ct, order=1, sampling=None, fast=fast)(np.eye(3))
    everything = MutualInformation(ct, ct, order=1, sampling=None, fast=fast)(np.eye(3))
    assert a == pytest.approx(b, abs=1e-12)          # the same counts, summed in another order
    assert abs(a - everything) > 1e-6                # the block does change MI when it counts


# ------------------------------------------------------------ messages
def test_an_empty_dicom_file_says_it_is_empty_without_pydicom_advice(tmp_path):
    empty = tmp_path / "empty.dcm"
    empty.write_bytes(b"")
    with pytest.raises(NotAnImageError, match=r"is empty \(0 bytes\); expected") as info:
        load(empty)
    assert "force" not in str(info.value)
    junk = tmp_path / "junk.dcm"
    junk.write_bytes(b"not a dicom file at all" * 10)
    with pytest.raises(NotAnImageError, match="expected a DICOM image file") as info:
        load(junk)
    assert "force" not in str(info.value)


def test_a_truncated_nifti_says_truncated_not_wrong_extension(tmp_path):
    good = tmp_path / "good.nii.gz"
    nibabel.save(nibabel.Nifti1Image(np.random.default_rng(0).random((20, 20, 20)),
                                     np.eye(4)), good)
    cut = tmp_path / "cut.nii.gz"
    cut.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    with pytest.raises(NotAnImageError) as info:
        load(cut)
    message = str(info.value)
    assert "expected a complete NIfTI" in message and "truncated" in message
    assert "expected one of" not in message
    raw = tmp_path / "good.nii"                                # uncompressed, cut short
    nibabel.save(nibabel.load(good), raw)
    cut = tmp_path / "cut.nii"
    cut.write_bytes(raw.read_bytes()[: raw.stat().st_size // 2])
    with pytest.raises(NotAnImageError, match="truncated") as info:
        load(cut)
    assert "\n" not in str(info.value)                        # one line


def test_rgba_png_opaque_is_converted_with_a_warning_transparent_is_refused(tmp_path):
    a = (np.arange(20 * 30) % 250).astype(np.uint8).reshape(20, 30)
    rgba = np.stack([a, a // 2, a, np.full_like(a, 255)], -1)
    opaque = tmp_path / "opaque.png"
    PILImage.fromarray(rgba, "RGBA").save(opaque)
    with pytest.warns(ColourImageWarning, match="alpha channel is opaque everywhere"):
        np.testing.assert_array_equal(load(opaque).array,
                                      np.asarray(PILImage.open(opaque).convert("L")))
    rgba[:5, :5, 3] = 0
    holes = tmp_path / "holes.png"
    PILImage.fromarray(rgba, "RGBA").save(holes)
    with pytest.raises(NotAnImageError, match=r"RGBA with transparency \(25 of 600 pixels"):
        load(holes)
