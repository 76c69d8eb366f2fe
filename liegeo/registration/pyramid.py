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
    axis, each axis's 1-D Gaussian computed only at the positions it keeps
    (:mod:`liegeo.registration._smoothing`, compiled): the result of
    ``gaussian_filter`` then ``map_coordinates(order=1)`` on the coarse grid,
    up to float32 rounding.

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
    from liegeo.registration._smoothing import smooth_every

    if factor == 1:
        return image
    a, valid = image.array, image.valid
    steps = []                                       # (axis, coarse count, first position)
    for axis, n in enumerate(image.shape):
        m = (n - 1) // factor + 1
        steps.append((axis, m, ((n - 1) - (m - 1) * factor) / 2))   # a whole or half voxel
        if valid is not None:                        # nearest fine voxel: round half to even
            valid = valid.take(np.rint(steps[-1][2] + factor * np.arange(m)).astype(np.intp),
                               axis)
    # every axis but the last, slab by slab across the last (a line along those axes lies
    # in one slab: the same numbers as whole), then the last axis on the smaller result
    last = a.ndim - 1
    rows = max(SLAB_COLUMNS, SLAB_VOXELS * a.shape[last] // a.size)
    coarse = None
    for lo in range(0, a.shape[last], rows):
        part = np.ascontiguousarray(a[..., lo:lo + rows])     # see SLAB_COLUMNS
        for axis, m, start in steps[:-1]:
            part = smooth_every(part, axis, start, factor, m)
        if coarse is None:               # the dtype the filter gives (float32 for an Image)
            coarse = np.empty(part.shape[:-1] + (a.shape[last],), part.dtype)
        coarse[..., lo:lo + rows] = part
    axis, m, start = steps[-1]
    coarse = smooth_every(coarse, axis, start, factor, m)
    return Image(coarse, tuple(s * factor for s in image.spacing),
                 f"{image.name} /{factor}", valid=valid)


def _downsample_both(fixed: Image, moving: Image, factor: int) -> list[Image]:
    """``[downsample(fixed, factor), downsample(moving, factor)]``, on two threads."""
    return in_parallel([functools.partial(downsample, image, factor)
                        for image in (fixed, moving)])


#: :func:`downsample` smooths the axes but the last slab by slab (slabs of at most this
#: many voxels): each line's filter is the same whole or cut into slabs, so the result
#: is the same to the bit, and the first axis's result is never held whole (half of a
#: 27 M-voxel float32 volume, 55 MB, two at once when both images are downsampled on
#: two threads).
SLAB_VOXELS = 2 ** 18

#: … and at least this many positions of the last axis, copied into a contiguous slab
#: first: 16 float32 are a 64-byte cache line. The 384×384×186 head's slabs were
#: 384×384×1 views, every load a cache line for one value: its ×2 level took 0.95 s of
#: one core; 16-position views 0.32 s, copied 0.20 s (the ×4 level 0.78 → 0.23 → 0.14 s),
#: the same bits. 32 copied positions took 0.15 s but raised the registration's peak
#: memory from 2.77× to 2.91× the two images.
SLAB_COLUMNS = 16


def _downsample_mask(mask: NDArray | None, fixed: Image, factor: int) -> NDArray | None:
    if mask is None:
        return None
    if factor == 1:
        return mask
    coarse = downsample(Image(mask.astype(np.float32), fixed.spacing), factor)
    return coarse.array > 0.5
