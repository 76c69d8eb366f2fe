"""A DICOM series as one volume, where its slices truly are: :func:`stack_series`.

A series is a set of 2-D slices, each with its own ImagePositionPatient (IPP,
the world position of its first pixel, LPS mm) and ImageOrientationPatient
(IOP: the directions along a row and down a column). Stacking them into an
array with one slice step assumes the positions are evenly spaced along the
slice normal. Three things break that, and each is handled here:

* **missing slices**: a gap of a whole number of steps;
* **uneven spacing**: gaps that are not whole numbers of one step;
* **gantry tilt**: slice positions that move along a line that is not the
  normal (CT acquired with a tilted gantry), so each slice is shifted in its
  own plane against the previous one.

In each case the volume is resampled onto a uniform orthogonal grid through
the first slice — array axes along the normal, down the columns, along the
rows; slice step the median step along the normal — by linear interpolation
between the slices at their true positions (each slice shifted in its plane
by its true offset), with a warning naming the problem
(:mod:`liegeo.errors`). Grid voxels that no slice covers (the corners a tilt
uncovers) are marked invalid, left out of every histogram. Series that are not
one volume (slices of different orientation, pixel spacing or size) are
refused with the reason.
"""

from __future__ import annotations

import warnings

import numpy as np

from liegeo.errors import NotAnImageError

#: A series is irregular when stacking it with one even step would put some slice
#: further than this fraction of a step from its true position along the normal
#: (DICOM positions are written to ~1e-3 mm or finer; a tenth of a step is well
#: above that and below what a registration would notice as a shift).
STEP_TOLERANCE = 0.1

#: A gap is a run of missing slices when it is within this fraction of a step of a
#: whole number (≥ 2) of median steps.
WHOLE_STEPS_TOLERANCE = 0.1

#: A series is tilted when some slice's position lies further than this fraction of
#: the (smaller) pixel spacing off the line through the first slice along the normal.
TILT_TOLERANCE = 0.1

#: Largest difference between two slices' direction cosines (IOP) or relative
#: difference of their pixel spacings for them to count as one volume: DICOM writes
#: cosines with ~6 decimals.
SAME_PLANE_TOLERANCE = 1e-4


def stack_series(datasets: list, where: str, hu) -> tuple[np.ndarray, dict]:
    """The slices of one series as a volume (slice, row, column) with its placement.

    Parameters
    ----------
    datasets : list of pydicom Dataset
        Two or more slices of one series, in any order.
    where : str
        The folder, for messages.
    hu : callable
        Dataset → float32 pixel array, shape ``(rows, columns)`` (rescale applied).

    Returns
    -------
    array : ndarray, shape ``(n_slices, rows, columns)``, float32
    geometry : dict
        ``spacing`` (mm: slice step, row spacing, column spacing), ``direction``
        (columns: normal, down a column, along a row; LPS), ``origin`` (the first
        slice's IPP) and, when some grid voxels lie outside every slice, ``valid``.

    Raises
    ------
    NotAnImageError
        Slices of different orientation, pixel spacing or size, or two at one position.

    Warns
    -----
    MissingSliceWarning, UnevenSliceSpacingWarning, GantryTiltWarning
        The series was resampled onto a uniform grid; the message says why.
    """
    along_row, down_column, pixel = _common_plane(datasets, where)
    normal = np.cross(along_row, down_column)
    positions = np.array([[float(v) for v in ds.get("ImagePositionPatient", [0, 0, i])]
                          for i, ds in enumerate(datasets)])
    z_all = (positions - positions[0]) @ normal
    order = np.argsort(z_all, kind="stable")
    datasets, positions = [datasets[i] for i in order], positions[order]
    relative = positions - positions[0]
    z = relative @ normal                                   # mm along the normal
    steps = np.diff(z)
    if np.any(steps <= SAME_PLANE_TOLERANCE * max(pixel)):
        raise NotAnImageError(f"folder {where!r}: two slices share a position")
    offsets = relative - np.outer(z, normal)                # in-plane, off the normal line
    shifts = np.column_stack([offsets @ down_column / pixel[0], offsets @ along_row / pixel[1]])
    even = (z[-1] - z[0]) / (len(z) - 1)
    uneven = np.max(np.abs(z - even * np.arange(len(z)))) > STEP_TOLERANCE * even
    tilted = np.max(np.abs(shifts)) > TILT_TOLERANCE
    slices = [hu(ds) for ds in datasets]
    direction = np.column_stack([normal, down_column, along_row])
    geometry = {"direction": direction, "origin": tuple(positions[0])}
    if not uneven and not tilted:
        return np.stack(slices), {"spacing": (float(even), *pixel), **geometry}
    step = float(np.median(steps))
    _warn(where, z, steps, step, shifts, pixel, uneven, tilted)
    array = _resample(slices, z, shifts if tilted else None, step)
    geometry["spacing"] = (step, *pixel)
    finite = np.isfinite(array)
    if not finite.all():
        array[~finite] = array[finite].min()
        geometry["valid"] = finite
    return array, geometry


def pixel_spacing(ds) -> tuple[float, float]:
    """(row spacing, column spacing) in mm: DICOM's PixelSpacing is [between rows, between
    columns], i.e. (array axis 0, array axis 1) — the order liegeo's spacing uses."""
    row, col = (float(v) for v in ds.get("PixelSpacing", (1.0, 1.0)))
    return row, col


def _common_plane(datasets: list, where: str) -> tuple[np.ndarray, np.ndarray, tuple]:
    """(along a row, down a column, (row spacing, column spacing)) shared by every slice."""
    first = datasets[0]
    orient = np.asarray(first.get("ImageOrientationPatient", [1, 0, 0, 0, 1, 0]), float)
    pixel = pixel_spacing(first)
    size = (first.get("Rows"), first.get("Columns"))
    for ds in datasets[1:]:
        other = np.asarray(ds.get("ImageOrientationPatient", [1, 0, 0, 0, 1, 0]), float)
        if np.max(np.abs(other - orient)) > SAME_PLANE_TOLERANCE:
            raise NotAnImageError(
                f"folder {where!r}: the slices are not parallel (ImageOrientationPatient "
                f"{orient.round(6).tolist()} and {other.round(6).tolist()}), so they are not "
                "one volume; put each stack in its own folder")
        spacing = pixel_spacing(ds)
        if not np.allclose(spacing, pixel, rtol=SAME_PLANE_TOLERANCE, atol=0):
            raise NotAnImageError(f"folder {where!r}: the slices have different pixel "
                                  f"spacings ({pixel} and {spacing} mm), so they are not one "
                                  "volume")
        if (ds.get("Rows"), ds.get("Columns")) != size:
            raise NotAnImageError(f"folder {where!r}: the slices have different sizes "
                                  f"({size} and {(ds.get('Rows'), ds.get('Columns'))} pixels)")
    along_row, down_column = orient[:3], orient[3:]
    along_row, down_column = (along_row / np.linalg.norm(along_row),
                              down_column / np.linalg.norm(down_column))
    return along_row, down_column, pixel


def _warn(where, z, steps, step, shifts, pixel, uneven, tilted) -> None:
    """One warning per problem found, naming it and what :func:`stack_series` did."""
    from liegeo.errors import GantryTiltWarning, MissingSliceWarning, UnevenSliceSpacingWarning

    grid = (f"resampled onto a uniform grid of {int(round(z[-1] / step)) + 1} slices "
            f"{step:.4g} mm apart through the slices' true positions")
    if uneven:
        ratio = steps / step
        whole = np.rint(ratio)
        if np.all(np.abs(ratio - whole) < WHOLE_STEPS_TOLERANCE) and whole.max() >= 2:
            gaps = [f"{z[k]:.4g}–{z[k + 1]:.4g} mm" for k in np.flatnonzero(whole >= 2)]
            warnings.warn(f"DICOM series {where!r}: {int((whole - 1).sum())} slice(s) missing "
                          f"(gaps at {', '.join(gaps)} along the normal from the first slice, "
                          f"steps {step:.4g} mm elsewhere); {grid}, the missing planes "
                          "interpolated from their neighbours", MissingSliceWarning, stacklevel=5)
        else:
            warnings.warn(f"DICOM series {where!r}: uneven slice spacing (steps "
                          f"{steps.min():.4g} to {steps.max():.4g} mm along the normal); {grid}",
                          UnevenSliceSpacingWarning, stacklevel=5)
    if tilted:
        k = int(np.argmax(np.abs(shifts).max(axis=1)))
        offset_mm = float(np.hypot(*(shifts[k] * pixel)))
        angle = np.degrees(np.arctan2(offset_mm, z[k] - z[0]))
        warnings.warn(f"DICOM series {where!r}: gantry tilt, the slice positions do not lie "
                      f"along the slice normal (slice {k + 1} is {offset_mm:.3g} mm off it, "
                      f"{angle:.2f}°); each slice shifted in its plane to its true position and "
                      f"{grid}; voxels no slice covers are left out", GantryTiltWarning,
                      stacklevel=5)


def _resample(slices: list, z: np.ndarray, shifts: np.ndarray | None, step: float) -> np.ndarray:
    """Planes ``j · step`` along the normal, each interpolated linearly between the two slices
    around it, every slice first shifted in its plane by ``shifts`` (pixels; NaN outside)."""
    from scipy import ndimage

    def placed(k: int) -> np.ndarray:
        if shifts is None or not np.any(shifts[k]):
            return np.asarray(slices[k], dtype=np.float64)
        return ndimage.shift(np.asarray(slices[k], dtype=np.float64), shifts[k], order=1,
                             mode="constant", cval=np.nan, prefilter=False)

    n = int(np.floor(z[-1] / step + STEP_TOLERANCE)) + 1
    out = np.empty((n, *np.shape(slices[0])), np.float32)
    for j in range(n):
        position = min(j * step, z[-1])
        k = min(int(np.searchsorted(z, position, side="right")) - 1, len(z) - 2)
        w = (position - z[k]) / (z[k + 1] - z[k])
        plane = placed(k) if w < 1 else placed(k + 1)
        if 0 < w < 1:
            plane = (1 - w) * plane + w * placed(k + 1)
        out[j] = plane
    return out
