"""The :class:`Image` type: a 2-D or 3-D array with its voxel spacing, placement and a name.

Every image function in liegeo accepts either an :class:`Image` or a plain
numpy array together with ``spacing=`` (:func:`as_image` does the conversion).
Physical coordinates and the direction of transforms are documented once, in
:mod:`liegeo.warp`; the image's placement in the scanner's world frame
(``direction``, ``origin``) and every conversion to and from it, in
:mod:`liegeo.world`.
"""

from __future__ import annotations

import functools
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray


class NonFiniteVoxelsWarning(UserWarning):
    """Some voxels were NaN or inf; they are masked out (never used by MI)."""


@dataclass(frozen=True, eq=False)
class Image:
    """A 2-D or 3-D image: intensities, voxel spacing (mm), placement in the world, a name.

    Parameters
    ----------
    array : array_like, shape ``(n0, n1)`` or ``(n0, n1, n2)``
        Intensities (Hounsfield units for CT, arbitrary units for MRI). Stored
        as float32 in C order (a NIfTI file's Fortran-ordered array is reordered once,
        here, not strided through by every pass over it). NaN or inf voxels are
        replaced by the smallest finite intensity, left out of :attr:`valid`, and
        reported with a :class:`NonFiniteVoxelsWarning`.
    spacing : float or sequence of float, default 1.0
        Voxel size in mm along each array axis (a scalar applies to every
        axis). Must be positive and finite.
    name : str, default ""
        Shown in plots, tables and error messages.
    valid : array_like of bool, optional
        ``False`` at voxels to leave out of every histogram (stored in C order too).
    direction : array_like, shape ``(d, d)``, optional
        World direction of each array axis, as columns (unit vectors; the
        voxel size is ``spacing``). Default the identity: array axis k along
        world axis k. For volumes the world frame is LPS (see
        :mod:`liegeo.world`).
    origin : sequence of float, optional
        World position (mm) of the centre of voxel ``(0, …, 0)``; default 0.

    Attributes
    ----------
    valid : ndarray of bool, same shape as ``array``, read-only, or None
        ``False`` where the input voxel was not finite; ``None`` when every
        voxel is finite (the common case, so no mask is carried around).
    direction : ndarray, shape ``(d, d)``, read-only
    origin : tuple of float

    ``world = origin + direction · (spacing · index)`` (:func:`liegeo.world.index_to_world`).

    Examples
    --------
    >>> img = Image(np.zeros((4, 5)), spacing=(0.5, 2.0), name="toy")
    >>> img.shape, img.spacing, img.extent_mm
    ((4, 5), (0.5, 2.0), (1.5, 8.0))
    """

    array: NDArray[np.float32]
    spacing: tuple[float, ...] = 1.0
    name: str = ""
    valid: NDArray[np.bool_] | None = field(default=None, repr=False)
    direction: NDArray[np.float64] | None = field(default=None, repr=False)
    origin: tuple[float, ...] | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        try:
            a = np.array(self.array, dtype=np.float32, order="C")
        except (TypeError, ValueError) as err:
            raise TypeError(f"image {self.name!r}: intensities are not numeric ({err})") from err
        if a.ndim not in (2, 3):
            raise ValueError(f"image {self.name!r}: expected a 2-D or 3-D array, "
                             f"got shape {a.shape}")
        if min(a.shape) < 2:
            raise ValueError(f"image {self.name!r}: every axis needs at least 2 voxels, "
                             f"got shape {a.shape}")
        spacing = _check_spacing(self.spacing, a.ndim, self.name)
        finite = np.isfinite(a)
        valid = self.valid
        if valid is not None:
            valid = np.array(valid, dtype=bool, order="C")        # its own copy
            if valid.shape != a.shape:
                raise ValueError(f"image {self.name!r}: valid mask has shape {valid.shape}, "
                                 f"image has shape {a.shape}")
        if not finite.all():
            bad = int(a.size - np.count_nonzero(finite))
            if not finite.any():
                raise ValueError(f"image {self.name!r}: every voxel is NaN or inf")
            warnings.warn(f"image {self.name!r}: {bad} of {a.size} voxels are NaN or inf; "
                          "they are masked out of every histogram", NonFiniteVoxelsWarning,
                          stacklevel=3)
            a[~finite] = a[finite].min()
            valid = finite if valid is None else valid & finite
        if valid is not None and valid.all():
            valid = None
        a.setflags(write=False)
        if valid is not None:
            valid.setflags(write=False)
        direction, origin = _check_placement(self.direction, self.origin, a.ndim, self.name)
        object.__setattr__(self, "direction", direction)
        object.__setattr__(self, "origin", origin)
        object.__setattr__(self, "array", a)
        object.__setattr__(self, "spacing", spacing)
        object.__setattr__(self, "valid", valid)

    # ------------------------------------------------------------ properties
    @property
    def shape(self) -> tuple[int, ...]:
        """Array shape (voxels per axis)."""
        return self.array.shape

    @property
    def ndim(self) -> int:
        """2 for a slice, 3 for a volume."""
        return self.array.ndim

    @property
    def extent_mm(self) -> tuple[float, ...]:
        """Distance in mm between the centres of the first and last voxel, per axis."""
        return tuple(float((n - 1) * s) for n, s in zip(self.shape, self.spacing, strict=True))

    def physical_grid(self) -> NDArray[np.float64]:
        """Physical coordinates (mm) of every voxel centre, shape ``shape + (ndim,)``.

        The origin is the array centre ``(shape - 1) / 2`` (see :mod:`liegeo.warp`).
        """
        axes = [(np.arange(n) - (n - 1) / 2) * s for n, s in zip(self.shape, self.spacing,
                                                                  strict=True)]
        return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)

    def intensity_range(self) -> tuple[float, float]:
        """(min, max) over the valid voxels, refusing a constant image.

        Raises
        ------
        ValueError
            All valid voxels have the same intensity: its histogram has a single
            occupied bin, so mutual information carries no information.
        """
        lo, hi = self._extremes
        if not hi > lo:
            raise ValueError(f"image {self.name!r} is constant ({lo:g} everywhere it is valid); "
                             "mutual information carries no information about its alignment")
        return lo, hi

    @functools.cached_property
    def _extremes(self) -> tuple[float, float]:
        # computed once: the array and the mask are the image's own read-only copies
        # (a 27 M-voxel volume's min and max take 9 ms, asked for several times a registration)
        values = self.array if self.valid is None else self.array[self.valid]
        return float(values.min()), float(values.max())

    def interpolation_array(self) -> NDArray[np.float32]:
        """The intensities to interpolate: invalid voxels set to the smallest valid intensity.

        Interpolation near an invalid voxel mixes its value into valid
        neighbours (a cubic B-spline's prefilter, into every voxel a little),
        so whatever an invalid voxel holds would leak into mutual information.
        Filling it with a value computed from the valid voxels alone makes
        every result independent of it. Without invalid voxels: :attr:`array`.
        """
        if self.valid is None:
            return self.array
        filled = np.where(self.valid, self.array, self.array[self.valid].min())
        filled.setflags(write=False)
        return filled

    def with_array(self, array: ArrayLike, name: str | None = None) -> Image:
        """A new image on the same grid: same spacing, direction and origin (and ``name``
        unless given); ``array`` must have the same shape."""
        if np.shape(array) != self.shape:
            raise ValueError(f"image {self.name!r}: with_array needs shape {self.shape}, "
                             f"got {np.shape(array)}")
        return Image(array, self.spacing, self.name if name is None else name,
                     direction=self.direction, origin=self.origin)


#: Tolerance on the length of a direction column: NIfTI's qform is stored in
#: float32 (about 1e-7 relative), DICOM cosines with ~6 decimals; a column
#: further than this from unit length means the caller mixed spacing into it.
UNIT_TOLERANCE = 1e-3


def _check_placement(direction: ArrayLike | None, origin: Sequence[float] | None, ndim: int,
                     name: str) -> tuple[NDArray[np.float64], tuple[float, ...]]:
    """Validate direction cosines and origin; return a read-only matrix and a tuple."""
    if direction is None:
        m = np.eye(ndim)
    else:
        m = np.array(direction, dtype=float)
        if m.shape != (ndim, ndim) or not np.all(np.isfinite(m)):
            raise ValueError(f"image {name!r}: direction must be a finite {ndim}×{ndim} matrix "
                             f"(unit columns), got {np.asarray(direction).tolist()}")
        norms = np.linalg.norm(m, axis=0)
        if np.any(np.abs(norms - 1) > UNIT_TOLERANCE):
            raise ValueError(f"image {name!r}: direction columns must be unit vectors (the "
                             f"voxel size goes in spacing), got lengths {norms.tolist()}")
        m = m / norms
        if abs(np.linalg.det(m)) < 1e-6:
            raise ValueError(f"image {name!r}: direction is singular (two array axes along "
                             f"one line): {m.tolist()}")
    m.setflags(write=False)
    try:
        o = np.broadcast_to(np.asarray(0.0 if origin is None else origin, dtype=float), (ndim,))
    except (TypeError, ValueError) as err:
        raise ValueError(f"image {name!r}: origin must be {ndim} numbers (mm), "
                         f"got {origin!r}") from err
    if not np.all(np.isfinite(o)):
        raise ValueError(f"image {name!r}: origin must be finite, got {origin!r}")
    return m, tuple(float(v) for v in o)


def _check_spacing(spacing: float | Sequence[float], ndim: int, name: str) -> tuple[float, ...]:
    """Validate a voxel spacing and return one float per axis."""
    try:
        s = np.broadcast_to(np.asarray(spacing, dtype=float), (ndim,))
    except (TypeError, ValueError) as err:
        raise ValueError(f"image {name!r}: spacing must be a number or {ndim} numbers, "
                         f"got {spacing!r}") from err
    if not np.all(np.isfinite(s)) or np.any(s <= 0):
        raise ValueError(f"image {name!r}: spacing must be positive and finite (mm per voxel), "
                         f"got {tuple(np.asarray(spacing, dtype=float).ravel())}")
    return tuple(float(v) for v in s)


def as_image(image: Image | ArrayLike, spacing: float | Sequence[float] | None = None,
             name: str = "") -> Image:
    """Return ``image`` as an :class:`Image`.

    Parameters
    ----------
    image : Image or array_like, shape ``(n0, n1)`` or ``(n0, n1, n2)``
    spacing : float or sequence of float, optional
        Voxel size in mm for a plain array (default 1 mm). For an
        :class:`Image` it must be omitted or agree with the image's own.
    name : str
        Name for a plain array.
    """
    if isinstance(image, Image):
        if spacing is not None:
            given = _check_spacing(spacing, image.ndim, image.name)
            if not np.allclose(given, image.spacing):
                raise ValueError(f"image {image.name!r} has spacing {image.spacing} mm; "
                                 f"spacing={given} contradicts it")
        return image
    return Image(image, 1.0 if spacing is None else spacing, name)
