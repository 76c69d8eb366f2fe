"""Reading a user's own images: :func:`load`.

Supported: a DICOM file or a folder holding one DICOM series (pydicom; rescale
slope/intercept applied, so CT comes out in Hounsfield units), NIfTI
(``.nii``/``.nii.gz``, nibabel), PNG/TIFF (pillow; colour is converted to
grey with a warning) and NPY (``allow_pickle=False``). Arrays keep the file's
axis order; the spacing in mm comes from the file where the format has one
(1 mm for PNG/TIFF/NPY unless ``spacing=`` is given).

The image's placement in the scanner's frame (:mod:`liegeo.world`) comes from
the file too: the NIfTI affine (sform or qform, as nibabel resolves them)
turned from RAS into LPS (trailing axes of length 1, as in (X, Y, Z, 1), are
dropped with the geometry kept; a file with neither qform nor sform is placed
as ITK places it, with a warning); a DICOM series' ImagePositionPatient and
ImageOrientationPatient (missing slices, uneven spacing and gantry tilt are
resampled onto a uniform grid, with a warning: :mod:`liegeo.dicom_series`).
PNG/TIFF take ITK's convention (world x along the
columns, y along the rows, origin 0), so that a transform written for them
means the same in SimpleITK and 3D Slicer; NPY and single DICOM slices are
axis-aligned (array axis k along world axis k) at origin 0.
"""

from __future__ import annotations

import os
import pathlib
import re
import warnings
from collections.abc import Sequence

import numpy as np

from liegeo.dicom_series import pixel_spacing as _pixel_spacing
from liegeo.dicom_series import stack_series
from liegeo.errors import NotAnImageError
from liegeo.image import Image

#: File-name endings :func:`load` understands, for the error message.
SUPPORTED = (".dcm (or a folder of DICOM files)", ".nii", ".nii.gz", ".png", ".tif",
             ".tiff", ".npy")


class ColourImageWarning(UserWarning):
    """A colour PNG/TIFF was converted to grey (luminance) before registration."""


#: What each reader expects, for the messages when a file does not decode.
_EXPECTED = {"dicom": "a DICOM image file (the 'DICM' marker at byte 128, then the data set)",
             "nifti": "a complete NIfTI-1 or NIfTI-2 file (a 348- or 540-byte header, then "
                      "the voxels; .nii.gz gzip-compressed)",
             "pillow": "a PNG or TIFF image", "npy": "a numpy .npy array of numbers"}


def load(path: str | pathlib.Path, spacing: float | Sequence[float] | None = None,
         name: str | None = None) -> Image:
    """Read a 2-D or 3-D image from ``path``, with its placement in the scanner's frame.

    Parameters
    ----------
    path : str or Path
        A DICOM file or a folder of one DICOM series, a NIfTI, PNG, TIFF or
        NPY file.
    spacing : float or sequence of float, optional
        Voxel size in mm, overriding the file's (required knowledge for
        PNG/TIFF/NPY, which carry none; they default to 1 mm). The file's
        direction and origin are kept.
    name : str, optional
        Defaults to the file name.

    Returns
    -------
    Image
        float32 intensities (DICOM: ``stored * RescaleSlope + RescaleIntercept``),
        ``spacing``, ``direction`` and ``origin`` (LPS for volumes, see
        :mod:`liegeo.world`).

    Raises
    ------
    FileNotFoundError
        Nothing at ``path``.
    NotAnImageError
        Unknown extension, an empty or damaged file, or a file that does not
        decode as the format its extension claims; the message says what was
        expected and what was found.

    Warns
    -----
    ColourImageWarning
        A colour PNG/TIFF (RGB, palette, or RGBA opaque everywhere) whose
        channels differ is converted to its luminance (grey stored as colour
        is converted silently: nothing is lost).
    NoOrientationWarning
        A NIfTI with qform and sform codes 0, placed as ITK places it.
    MissingSliceWarning, UnevenSliceSpacingWarning, GantryTiltWarning
        A DICOM series resampled onto a uniform grid (:mod:`liegeo.dicom_series`).
    """
    p = pathlib.Path(path)
    if not p.exists():
        raise FileNotFoundError(f"no file or folder at {str(p)!r}")
    label = name if name is not None else p.name
    lower = p.name.lower()
    if p.is_dir():
        kind, reader = "dicom", _read_dicom_series
    elif lower.endswith((".nii", ".nii.gz")):
        kind, reader = "nifti", _read_nifti
    elif lower.endswith((".png", ".tif", ".tiff")):
        kind, reader = "pillow", _read_pillow
    elif lower.endswith(".npy"):
        kind, reader = "npy", _read_npy
    elif lower.endswith(".dcm") or _has_dicom_preamble(p):
        kind, reader = "dicom", _read_dicom_file
    else:
        raise NotAnImageError(f"{str(p)!r} is not an image liegeo can read; "
                              f"expected one of {', '.join(SUPPORTED)}")
    if p.is_file() and p.stat().st_size == 0:
        raise NotAnImageError(f"{str(p)!r} is empty (0 bytes); expected {_EXPECTED[kind]}")
    try:
        array, geometry = reader(p)
    except NotAnImageError:
        raise
    except Exception as err:  # the readers raise many types; report them uniformly
        raise NotAnImageError(f"{str(p)!r} could not be read: expected {_EXPECTED[kind]}, "
                              f"found {_what_went_wrong(err)}") from err
    return _image(p, array, geometry, spacing, label)


def _image(p: pathlib.Path, array: np.ndarray, geometry: dict,
           spacing: float | Sequence[float] | None, label: str) -> Image:
    """The :class:`Image` of a reader's array and geometry (axes of length 1 dropped)."""
    array = np.squeeze(np.asarray(array))
    if array.ndim not in (2, 3) or not np.issubdtype(array.dtype, np.number):
        raise NotAnImageError(f"{str(p)!r} holds a {array.dtype} array of shape {array.shape}; "
                              "expected a 2-D or 3-D numeric image")
    valid = geometry.pop("valid", None)         # voxels the file does not cover
    if valid is not None and np.shape(valid) != array.shape:
        valid = None
    # a reader's geometry for axes that the squeeze removed does not apply
    geometry = {k: v for k, v in geometry.items() if len(v) == array.ndim}
    if spacing is not None:
        geometry["spacing"] = spacing
    return Image(array, name=label, valid=valid, **{"spacing": 1.0, **geometry})


def _what_went_wrong(err: Exception) -> str:
    """The reader's complaint, without advice that does not apply to :func:`load`."""
    text = " ".join(str(err).replace("Use force=True to force reading.", "").split())
    short = re.search(r"expected \d+ bytes, got \d+", text.lower())   # nibabel, uncompressed
    if isinstance(err, EOFError) or short or "end-of-stream" in text or "truncated" in text.lower():
        return f"a file that ends too early, truncated or damaged ({type(err).__name__}: {text})"
    return f"{type(err).__name__}: {text}"


def _has_dicom_preamble(p: pathlib.Path) -> bool:
    """True when the file has the ``DICM`` marker at byte 128 (DICOM without extension)."""
    with open(p, "rb") as fh:
        head = fh.read(132)
    return len(head) == 132 and head[128:] == b"DICM"


def _dicom_hu(ds) -> np.ndarray:
    """Pixel data of one dataset with the modality rescale applied (float32)."""
    from pydicom.pixels import apply_rescale

    return np.asarray(apply_rescale(ds.pixel_array, ds), dtype=np.float32)


def _read_dicom_file(p: pathlib.Path) -> tuple[np.ndarray, dict]:
    import pydicom

    ds = pydicom.dcmread(p)
    array = _dicom_hu(ds)
    row, col = _pixel_spacing(ds)
    if array.ndim == 2:
        return array, {"spacing": (row, col)}
    slice_mm = float(ds.get("SpacingBetweenSlices", ds.get("SliceThickness", 1.0)))
    return array, {"spacing": (slice_mm, row, col)}


def _read_dicom_series(folder: pathlib.Path) -> tuple[np.ndarray, dict]:
    """Stack the slices of one series, sorted along the slice normal.

    The array axes are (slice, row, column). World (LPS) geometry: array axis 2
    (along a row, column index growing) points along the first triple of
    ImageOrientationPatient, axis 1 (down the rows) along the second, axis 0
    along their cross product (the slice normal); the origin is the first
    slice's ImagePositionPatient. Missing slices, uneven spacing and gantry
    tilt are found and resampled away with a warning
    (:func:`liegeo.dicom_series.stack_series`).
    """
    import pydicom

    datasets = []
    for f in sorted(folder.iterdir()):
        if f.is_file():
            try:
                datasets.append(pydicom.dcmread(f))
            except pydicom.errors.InvalidDicomError:
                continue
    datasets = [ds for ds in datasets if "PixelData" in ds]
    if not datasets:
        raise NotAnImageError(f"folder {str(folder)!r} holds no DICOM image files")
    series = {ds.get("SeriesInstanceUID") for ds in datasets}
    if len(series) > 1:
        raise NotAnImageError(f"folder {str(folder)!r} mixes {len(series)} DICOM series; "
                              "put one series per folder")
    if len(datasets) == 1:
        return _read_dicom_file(pathlib.Path(datasets[0].filename))
    return stack_series(datasets, str(folder), _dicom_hu)


def _read_nifti(p: pathlib.Path) -> tuple[np.ndarray, dict]:
    import nibabel

    from liegeo.world import RAS_TO_LPS, geometry_from_affine

    img = nibabel.load(p)
    array = img.get_fdata(dtype=np.float32)  # applies scl_slope / scl_inter
    while array.ndim > 3 and array.shape[-1] == 1:   # (X, Y, Z, 1): converters write them
        array = array[..., 0]
    if array.ndim == 3 and 1 not in array.shape:
        header = img.header
        if int(header["qform_code"]) == 0 and int(header["sform_code"]) == 0:
            return array, _unoriented_nifti_geometry(p, header)
        # img.affine: the sform if its code is set, else the qform (nibabel's choice)
        return array, geometry_from_affine(RAS_TO_LPS @ img.affine)
    # keep the voxel sizes of the axes that survive load()'s squeeze, wherever
    # the singleton axes are (a (1, ny, nz) file is a 2-D image in y, z); its
    # 3-D placement has no 2-D equivalent, so it is axis-aligned
    zooms = tuple(float(z) for n, z in zip(array.shape, img.header.get_zooms(), strict=False)
                  if n != 1)
    return array, {"spacing": zooms}


def _unoriented_nifti_geometry(p: pathlib.Path, header) -> dict:
    """ITK's placement of a NIfTI whose qform and sform codes are both 0, with a warning.

    ITK (SimpleITK, 3D Slicer) reads such a file at origin 0, with the voxel sizes
    of ``pixdim`` and the identity direction in LPS; nibabel's ``affine`` is an
    ANALYZE-style centred one with x flipped instead. A ``.tfm`` is read by ITK,
    so ITK's reading is the one that makes it right.
    """
    from liegeo.errors import NoOrientationWarning

    zooms = tuple(abs(float(z)) for z in header.get_zooms()[:3])
    warnings.warn(f"{str(p)!r} has no orientation (NIfTI qform_code and sform_code are both "
                  "0): placed as ITK and 3D Slicer place it, origin 0, voxel sizes "
                  f"{zooms} mm from pixdim, array axes along L, P, S; where it lay in the "
                  "scanner is unknown", NoOrientationWarning,
                  stacklevel=4)
    return {"spacing": zooms, "direction": np.eye(3), "origin": (0.0, 0.0, 0.0)}


def _read_npy(p: pathlib.Path) -> tuple[np.ndarray, dict]:
    return np.load(p, allow_pickle=False), {}


#: ITK's placement of a PNG/TIFF in (row, column) array order: world x along
#: the columns (array axis 1), world y down the rows (array axis 0).
_PLANE_DIRECTION = np.array([[0.0, 1.0], [1.0, 0.0]])


def _read_pillow(p: pathlib.Path) -> tuple[np.ndarray, dict]:
    from PIL import Image as PILImage

    with PILImage.open(p) as im:
        if "A" in im.getbands():
            alpha = np.asarray(im.getchannel("A"))
            if alpha.min() < alpha.max() or alpha.min() == 0:
                raise NotAnImageError(
                    f"{str(p)!r} is {im.mode} with transparency ({int((alpha < 255).sum())} "
                    f"of {alpha.size} pixels not opaque); expected a grey-level image. What "
                    "lies under transparent pixels is unknown, so liegeo will not guess: save "
                    "the image without its alpha channel")
        if im.mode == "LA":                                  # grey, opaque alpha: no loss
            im = im.convert("L")
        if im.mode in ("RGB", "RGBA", "P", "PA", "CMYK", "YCbCr"):
            rgb = np.asarray(im.convert("RGB"))
            if not (np.array_equal(rgb[..., 0], rgb[..., 1])
                    and np.array_equal(rgb[..., 1], rgb[..., 2])):   # grey stored as colour
                warnings.warn(f"{str(p)!r} is a {im.mode} colour image; registering its "
                              "luminance (0.299 R + 0.587 G + 0.114 B)" +
                              (", the alpha channel is opaque everywhere"
                               if "A" in im.getbands() else ""), ColourImageWarning,
                              stacklevel=4)
            im = im.convert("L")
        array = np.asarray(im)
    return array, {"direction": _PLANE_DIRECTION} if array.ndim == 2 else {}


def save(image: Image, path: str | os.PathLike) -> pathlib.Path:
    """Write ``image`` where other tools read it with its placement: NIfTI or PNG.

    Parameters
    ----------
    image : Image
    path : path ending in ``.nii``/``.nii.gz`` (3-D: float32 voxels, the affine of
        :func:`liegeo.world.nifti_affine` as both sform and qform, code "scanner")
        or ``.png`` (2-D: intensities scaled linearly from the image's range to
        0–255, 8 bits; the placement is not stored, as PNG has none).

    Returns
    -------
    Path
    """
    p = pathlib.Path(path)
    lower = p.name.lower()
    if lower.endswith((".nii", ".nii.gz")):
        import nibabel

        from liegeo.world import nifti_affine

        affine = nifti_affine(image)
        nii = nibabel.Nifti1Image(np.asarray(image.array, dtype=np.float32), affine)
        nii.set_sform(affine, code="scanner")
        nii.set_qform(affine, code="scanner")
        nibabel.save(nii, p)
    elif lower.endswith(".png"):
        from PIL import Image as PILImage

        if image.ndim != 2:
            raise ValueError(f"a PNG holds a 2-D image; {image.name!r} is {image.ndim}-D")
        lo, hi = float(image.array.min()), float(image.array.max())
        scaled = (image.array - lo) / (hi - lo) * 255 if hi > lo else np.zeros(image.shape)
        PILImage.fromarray(np.rint(scaled).astype(np.uint8)).save(p)
    else:
        raise ValueError(f"save writes .nii, .nii.gz or .png, got {str(p)!r}")
    return p
