"""The image pyramid and the search's length unit: :func:`downsample` (Gaussian-smoothed,
centre-preserving) and :func:`rms_radius` (``L``, the fixed image's RMS radius in mm).
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numpy.typing import NDArray

from liegeo.image import Image
from liegeo.parallel import in_parallel


def rms_radius(image: Image) -> float:
    """RMS distance (mm) of the voxel centres from the image centre: the search's length unit.

    Parameters
    ----------
    image : Image
        2-D or 3-D, spacing in mm.

    Returns
    -------
    float
        ``sqrt(Σ_axes (n² − 1)/12 · s²)`` in mm (the RMS of a uniform grid of ``n``
        points ``s`` apart, summed over the axes).
    """
    var = [((n * n - 1) / 12.0) * s * s for n, s in zip(image.shape, image.spacing, strict=True)]
    return float(math.sqrt(sum(var)))


def _scale(d: int, L: float) -> NDArray:
    s = np.full(d + 1, L)
    s[d] = 1.0
    return np.diag(s)


def downsample(image: Image, factor: int) -> Image:
    """Gaussian-smoothed image on a grid ``factor`` times coarser, with the same centre.

    The coarse voxel centres are fine voxel centres (every ``factor``-th one,
    counted from the centre), so physical coordinates are unchanged; the
    smoothing (σ = factor/2 voxels) avoids aliasing. A coarse voxel is valid
    when its nearest fine voxel is.

    Smoothing and linear resampling are both separable, so they run axis by
    axis, each axis subsampled right after its 1-D Gaussian: the result of
    ``gaussian_filter`` then ``map_coordinates(order=1)`` on the coarse grid,
    up to float32 rounding, 2.2–2.4× faster on the 3-D MRI images (×2 and ×4).

    Parameters
    ----------
    image : Image
        Shape ``(n0, n1[, n2])``, spacing ``s`` in mm.
    factor : int
        Downsampling factor ≥ 1 (1 returns ``image`` itself).

    Returns
    -------
    Image
        Shape ``((n − 1) // factor + 1)`` per axis, spacing ``factor · s`` mm.
    """
    from scipy.ndimage import gaussian_filter1d

    if factor == 1:
        return image
    coarse, valid = image.array, image.valid
    for axis, n in enumerate(image.shape):
        m = (n - 1) // factor + 1
        start = ((n - 1) - (m - 1) * factor) / 2     # a whole or a half voxel
        coarse = _every(gaussian_filter1d(coarse, factor / 2, axis=axis, mode="nearest"),
                        axis, start, factor, m)
        if valid is not None:                        # nearest fine voxel: round half to even
            valid = valid.take(np.rint(start + factor * np.arange(m)).astype(np.intp), axis)
    return Image(coarse, tuple(s * factor for s in image.spacing),
                 f"{image.name} /{factor}", valid=valid)


def _downsample_both(fixed: Image, moving: Image, factor: int) -> list[Image]:
    """``[downsample(fixed, factor), downsample(moving, factor)]``, on two threads."""
    return in_parallel([functools.partial(downsample, image, factor)
                        for image in (fixed, moving)])


def _every(a: NDArray, axis: int, start: float, step: int, count: int) -> NDArray:
    """``a`` linearly interpolated along ``axis`` at ``start + step·k``, ``k < count``;
    ``start`` is whole (a plain take) or half (the mean of the two neighbours)."""
    first = int(start)
    take = a.take(first + step * np.arange(count), axis)
    if start == first:
        return take
    # the smoothing has made the two neighbours nearly equal
    return 0.5 * (take + a.take(first + 1 + step * np.arange(count), axis))



def _downsample_mask(mask: NDArray | None, fixed: Image, factor: int) -> NDArray | None:
    if mask is None:
        return None
    if factor == 1:
        return mask
    coarse = downsample(Image(mask.astype(np.float32), fixed.spacing), factor)
    return coarse.array > 0.5
