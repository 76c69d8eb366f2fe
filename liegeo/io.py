"""Reading a user's own images: :func:`load`.

Supported: a DICOM file or a folder holding one DICOM series (pydicom; rescale
slope/intercept applied, so CT comes out in Hounsfield units), NIfTI
(``.nii``/``.nii.gz``, nibabel), PNG/TIFF (pillow; colour is converted to
grey) and NPY (``allow_pickle=False``). Arrays keep the file's axis order;
the spacing in mm comes from the file where the format has one (1 mm for
PNG/TIFF/NPY unless ``spacing=`` is given).
"""

from __future__ import annotations

import pathlib
from collections.abc import Sequence

import numpy as np

from liegeo.image import Image

#: File-name endings :func:`load` understands, for the error message.
SUPPORTED = (".dcm (or a folder of DICOM files)", ".nii", ".nii.gz", ".png", ".tif",
             ".tiff", ".npy")


class NotAnImageError(ValueError):
    """The path is not an image file of a format :func:`load` reads."""


def load(path: str | pathlib.Path, spacing: float | Sequence[float] | None = None,
         name: str | None = None) -> Image:
    """Read a 2-D or 3-D image from ``path``.

    Parameters
    ----------
    path : str or Path
        A DICOM file or a folder of one DICOM series, a NIfTI, PNG, TIFF or
        NPY file.
    spacing : float or sequence of float, optional
        Voxel size in mm, overriding the file's (required knowledge for
        PNG/TIFF/NPY, which carry none; they default to 1 mm).
    name : str, optional
        Defaults to the file name.

    Returns
    -------
    Image
        float32 intensities (DICOM: ``stored * RescaleSlope + RescaleIntercept``).

    Raises
    ------
    FileNotFoundError
        Nothing at ``path``.
    NotAnImageError
        Unknown extension, or the file does not decode as the format its
        extension claims; the message lists what is expected.
    """
    p = pathlib.Path(path)
    if not p.exists():
        raise FileNotFoundError(f"no file or folder at {str(p)!r}")
    label = name if name is not None else p.name
    lower = p.name.lower()
    try:
        if p.is_dir():
            array, file_spacing = _read_dicom_series(p)
        elif lower.endswith((".nii", ".nii.gz")):
            array, file_spacing = _read_nifti(p)
        elif lower.endswith((".png", ".tif", ".tiff")):
            array, file_spacing = _read_pillow(p)
        elif lower.endswith(".npy"):
            array, file_spacing = np.load(p, allow_pickle=False), None
        elif lower.endswith(".dcm") or _has_dicom_preamble(p):
            array, file_spacing = _read_dicom_file(p)
        else:
            raise NotAnImageError(f"{str(p)!r} is not an image liegeo can read; "
                                  f"expected one of {', '.join(SUPPORTED)}")
    except NotAnImageError:
        raise
    except Exception as err:  # the readers raise many types; report them uniformly
        raise NotAnImageError(f"{str(p)!r} could not be read as an image ({type(err).__name__}: "
                              f"{err}); expected one of {', '.join(SUPPORTED)}") from err
    array = np.squeeze(np.asarray(array))
    if array.ndim not in (2, 3) or not np.issubdtype(array.dtype, np.number):
        raise NotAnImageError(f"{str(p)!r} holds a {array.dtype} array of shape {array.shape}; "
                              "expected a 2-D or 3-D numeric image")
    use = spacing if spacing is not None else (file_spacing if file_spacing is not None else 1.0)
    return Image(array, use, label)


def _has_dicom_preamble(p: pathlib.Path) -> bool:
    """True when the file has the ``DICM`` marker at byte 128 (DICOM without extension)."""
    with open(p, "rb") as fh:
        head = fh.read(132)
    return len(head) == 132 and head[128:] == b"DICM"


def _dicom_hu(ds) -> np.ndarray:
    """Pixel data of one dataset with the modality rescale applied (float32)."""
    from pydicom.pixels import apply_rescale

    return np.asarray(apply_rescale(ds.pixel_array, ds), dtype=np.float32)


def _read_dicom_file(p: pathlib.Path) -> tuple[np.ndarray, tuple[float, ...] | None]:
    import pydicom

    ds = pydicom.dcmread(p)
    array = _dicom_hu(ds)
    row, col = (float(v) for v in ds.get("PixelSpacing", (1.0, 1.0)))
    if array.ndim == 2:
        return array, (row, col)
    slice_mm = float(ds.get("SpacingBetweenSlices", ds.get("SliceThickness", 1.0)))
    return array, (slice_mm, row, col)


def _read_dicom_series(folder: pathlib.Path) -> tuple[np.ndarray, tuple[float, ...]]:
    """Stack the slices of one series, sorted along the slice normal.

    The array axes are (slice, row, column); the slice spacing is the median
    distance between consecutive slice positions.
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
    orient = np.asarray(datasets[0].get("ImageOrientationPatient", [1, 0, 0, 0, 1, 0]), float)
    normal = np.cross(orient[:3], orient[3:])
    pos = np.array([float(np.dot(normal, ds.get("ImagePositionPatient", [0, 0, i])))
                    for i, ds in enumerate(datasets)])
    order = np.argsort(pos)
    array = np.stack([_dicom_hu(datasets[i]) for i in order])
    steps = np.diff(pos[order])
    if np.any(steps <= 0):
        raise NotAnImageError(f"folder {str(folder)!r}: two slices share a position")
    row, col = (float(v) for v in datasets[0].get("PixelSpacing", (1.0, 1.0)))
    return array, (float(np.median(steps)), row, col)


def _read_nifti(p: pathlib.Path) -> tuple[np.ndarray, tuple[float, ...]]:
    import nibabel

    img = nibabel.load(p)
    array = img.get_fdata(dtype=np.float32)  # applies scl_slope / scl_inter
    # keep the voxel sizes of the axes that survive load()'s squeeze, wherever
    # the singleton axes are (a (1, ny, nz) file is a 2-D image in y, z)
    zooms = tuple(float(z) for n, z in zip(array.shape, img.header.get_zooms(), strict=False)
                  if n != 1)
    return array, zooms


def _read_pillow(p: pathlib.Path) -> tuple[np.ndarray, None]:
    from PIL import Image as PILImage

    with PILImage.open(p) as im:
        if im.mode in ("RGB", "RGBA", "P", "LA", "CMYK"):
            im = im.convert("L")
        return np.asarray(im), None
