"""Checks of the arguments that registration, mutual information, warp and the plots share.

Written once here so that ``bins=10**6`` or ``order=2`` is refused with the same
message, naming the argument and the allowed values, whichever function it was
given to — before any work is done.
"""

from __future__ import annotations

import numbers
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: Largest number of histogram bins per image. The joint histogram has bins²
#: counts (1024² int64 = 8 MB per call and per thread); with the ≤ 10⁶ voxels of
#: a scan most of them would be empty and the MI estimate meaningless long before.
MAX_BINS = 1024

#: Fewest voxels along any axis a pyramid level may leave: below this a coarse
#: image is a few smoothed blobs and MI over it has no informative optimum (a
#: 16² image at factor 8 is 2×2 voxels, and its "registration" stopped at once).
MIN_LEVEL_VOXELS = 8

#: Interpolation orders of the moving image: linear and cubic B-spline.
ORDERS = (1, 3)


def check_bins(bins: object) -> int:
    """``bins`` as an int in ``2 … MAX_BINS``, or ``ValueError`` naming ``bins``."""
    if isinstance(bins, bool) or not isinstance(bins, numbers.Real) or int(bins) != bins:
        raise ValueError(f"bins must be an integer from 2 to {MAX_BINS}, got {bins!r}")
    if not 2 <= bins <= MAX_BINS:
        raise ValueError(f"bins must be an integer from 2 to {MAX_BINS} (the joint histogram "
                         f"has bins² counts), got {bins!r}")
    return int(bins)


def check_order(order: object) -> int:
    """``order`` as 1 or 3, or ``ValueError`` naming ``order``."""
    if isinstance(order, bool) or order not in ORDERS:
        raise ValueError(f"order must be 1 (linear) or 3 (cubic B-spline), got {order!r}")
    return int(order)


def check_matrix(matrix: ArrayLike, ndim: int) -> NDArray[np.float64]:
    """``matrix`` as a finite homogeneous ``(ndim+1, ndim+1)`` float array, or ``ValueError``."""
    m = np.asarray(matrix, dtype=float)
    if m.shape != (ndim + 1, ndim + 1):
        raise ValueError(f"expected a homogeneous {ndim + 1}×{ndim + 1} matrix for a {ndim}-D "
                         f"image, got shape {m.shape}")
    if not np.all(np.isfinite(m)):
        raise ValueError("the transform matrix contains NaN or inf")
    return m


def check_mask(mask: ArrayLike | None, shape: Sequence[int],
               what: str = "fixed image") -> NDArray[np.bool_] | None:
    """``mask`` as a bool array of ``shape`` (``None`` stays ``None``), or ``ValueError``."""
    if mask is None:
        return None
    mask = np.asarray(mask)
    if mask.shape != tuple(shape):
        raise ValueError(f"mask has shape {mask.shape}, {what} {tuple(shape)}")
    if mask.dtype != bool:
        if not np.all(np.isin(mask, (0, 1))):
            raise ValueError("mask must be boolean (or 0/1), got values other than 0 and 1")
        mask = mask.astype(bool)
    return mask


def check_same_ndim(fixed, moving) -> int:
    """The common dimension of two images, or ``ValueError`` naming both."""
    if fixed.ndim != moving.ndim:
        raise ValueError(f"fixed image {fixed.name!r} is {fixed.ndim}-D but moving image "
                         f"{moving.name!r} is {moving.ndim}-D")
    return fixed.ndim


def check_levels(levels: Sequence[int] | None, shapes: Sequence[Sequence[int]],
                 default: tuple[int, ...] = (2, 1)) -> tuple[int, ...]:
    """Downsampling factors, coarse to fine, each leaving ≥ :data:`MIN_LEVEL_VOXELS` voxels
    along every axis of every image.

    Raises
    ------
    ValueError
        Not a sequence of positive integers, or a factor that would leave an
        image with fewer than :data:`MIN_LEVEL_VOXELS` voxels along an axis; the
        message names ``levels``.
    """
    if levels is None:
        levels = default
    if isinstance(levels, (int, np.integer)) or not isinstance(levels, Sequence | np.ndarray):
        raise ValueError(f"levels must be a sequence of downsampling factors such as (2, 1), "
                         f"got {levels!r}")
    if not len(levels) or any(isinstance(f, bool) or not isinstance(f, numbers.Integral)
                              or f < 1 for f in levels):
        raise ValueError(f"levels must be positive downsampling factors, got {levels!r}")
    levels = tuple(int(f) for f in levels)
    smallest = min(min(s) for s in shapes)
    need = min(MIN_LEVEL_VOXELS, smallest)       # an image this small runs at factor 1 only
    too_big = [f for f in levels if (smallest - 1) // f + 1 < need]
    if too_big:
        usable = max(f for f in range(1, smallest + 1) if (smallest - 1) // f + 1 >= need)
        raise ValueError(f"levels={levels!r}: factor {max(too_big)} leaves fewer than {need} "
                         f"voxels along the shortest image axis ({smallest} voxels); the "
                         f"largest usable factor is {usable}")
    return levels


def check_sampling(sampling: object) -> float | int | None:
    """``sampling`` as None, a fraction in (0, 1] or a count ≥ 1, or ``ValueError`` naming it."""
    if sampling is None:
        return None
    if isinstance(sampling, (bool, np.bool_)) or not isinstance(sampling, numbers.Real):
        raise ValueError(f"sampling must be None, a fraction in (0, 1] or a count, "
                         f"got {sampling!r}")
    if isinstance(sampling, numbers.Integral):
        if sampling < 1:
            raise ValueError(f"sampling={sampling!r} keeps no voxel")
        return int(sampling)
    if not 0 < sampling <= 1:
        raise ValueError(f"a sampling fraction must be in (0, 1], got {sampling!r}")
    return float(sampling)
