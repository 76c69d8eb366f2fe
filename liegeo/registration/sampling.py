"""Which fixed voxels the finest level of :func:`liegeo.register` draws its samples from.

A level's MI is computed over a fixed random subset of the fixed image's voxels
(:class:`~liegeo.mutual_information.MutualInformation`). Where that subset lies
decides how well its MI locates the pose: background voxels see almost nothing
of it, and inside the head the voxels on a slope of intensity see most of it (a
voxel in a flat region has the same value for every small motion). The finest
level therefore draws among the foreground's steeper voxels (Sabuncu & Ramadge,
"Gradient based nonuniform subsampling for information-theoretic alignment
methods", IEEE EMBS 2004, make the same choice); coarse levels, the starts and
the wrong-optimum check sample every voxel of the mask.
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from liegeo.image import Image
from liegeo.mutual_information import sample_count
from liegeo.registration.start import foreground

#: The choices of ``register(finest_samples=...)``: the foreground's steeper part
#: (:func:`steeper_part`), the whole foreground (:func:`liegeo.registration.start.foreground`),
#: or every voxel of the mask.
FINEST_SAMPLES = ("edges", "foreground", "all")

#: What ``register``, ``register_in_one_period`` and ``python -m liegeo register`` use
#: unless told: the steeper part (numbers at :data:`EDGE_FRACTION`).
DEFAULT_FINEST_SAMPLES = "edges"

#: The part of the foreground ``"edges"`` keeps: the voxels of the highest
#: intensity gradient. Mean error (mm) over subset seeds 0–9 at 2¹⁵ samples, the
#: whole foreground → its steeper half (→ its steepest quarter): T1/tissue crop 0.0259 → 0.0147
#: (0.0155), largest 0.042 → 0.020; MNI 2 mm volume 0.0049 → 0.0031 (0.0039); MNI
#: crop 0.0048 → 0.0028 (0.0022); CT slice 0.0022 → 0.0021; the same evaluations
#: (docs/PERFORMANCE.md §6b).
EDGE_FRACTION = 0.5

#: ``"edges"`` never keeps fewer voxels than this many times the samples drawn, and
#: does not narrow at all when the foreground has fewer: a subset that holds most
#: of its voxels measures the MI of fewer distinct voxels, not of better ones. So
#: 2-D slices keep their foreground (BrainWeb T1/PD, ~25 000 foreground voxels
#: for 2¹⁴ samples: narrowed to its steeper half, 0.028 → 0.040 mm).
EDGE_FLOOR = 2


def check_finest_samples(value: object) -> str:
    """``value`` if it is one of :data:`FINEST_SAMPLES`, else ``ValueError`` naming it."""
    if not isinstance(value, str) or value not in FINEST_SAMPLES:
        raise ValueError(f"finest_samples must be one of "
                         f"{', '.join(repr(k) for k in FINEST_SAMPLES)}, got {value!r}")
    return value


def squared_gradient(image: Image) -> NDArray[np.float32]:
    """‖∇I‖² per voxel (intensity per mm, squared): central differences, one-sided at
    the edges; NaN at and next to an invalid voxel (whose stored fill is no intensity).

    Examples
    --------
    >>> img = Image(np.outer(np.arange(4.0), np.ones(3)), spacing=(2.0, 1.0))
    >>> squared_gradient(img)[:, 0].tolist()          # slope 1 per 2 mm
    [0.25, 0.25, 0.25, 0.25]
    """
    a = np.array(image.array, dtype=np.float32)
    if image.valid is not None:
        a[~image.valid] = np.nan
    parts = np.gradient(a, *image.spacing)
    return sum(g * g for g in parts)


def steeper_part(image: Image, within: NDArray[np.bool_], keep: int) -> NDArray[np.bool_]:
    """The ``keep`` voxels of ``within`` of the highest :func:`squared_gradient` (ties at the
    threshold all kept; a NaN gradient counts as the lowest); ``within`` itself when it
    has no more than ``keep``."""
    total = int(within.sum())
    if keep >= total:
        return within
    g = squared_gradient(image)
    slope = np.where(within & np.isfinite(g), g, -np.inf).ravel()
    # the keep-th highest of within, found among every voxel: the others are -inf, below
    # all of within's (no copy of within's part: 20 of 60 ms on the 1.1 M-voxel crop)
    threshold = np.partition(slope, slope.size - keep)[slope.size - keep]
    return within & (slope.reshape(within.shape) >= threshold)


def finest_mask(mask: NDArray[np.bool_] | None, fixed: Image, how: str,
                sampling: float | int | None) -> NDArray[np.bool_] | None:
    """The voxels of ``fixed`` the finest level draws ``sampling`` samples from.

    ``"all"``: ``mask`` (``None``: every voxel). ``"foreground"``: ``mask`` narrowed to
    the voxels that carry mass (:func:`liegeo.registration.start.foreground`), or ``mask`` itself
    if none does. ``"edges"``: that foreground narrowed to its :data:`EDGE_FRACTION` of
    highest gradient, keeping at least :data:`EDGE_FLOOR` × the samples drawn.

    Parameters
    ----------
    mask : ndarray of bool, shape ``fixed.shape``, or None
    fixed : Image
    how : {"edges", "foreground", "all"}
    sampling : float, int or None
        As :class:`~liegeo.mutual_information.MutualInformation` takes it.

    Returns
    -------
    ndarray of bool, shape ``fixed.shape``, or None (every voxel)
    """
    how = check_finest_samples(how)
    if how == "all":
        return mask
    narrowed = foreground(fixed) if mask is None else foreground(fixed) & mask
    if not narrowed.any():
        return mask
    if how == "foreground":
        return narrowed
    total = int(narrowed.sum())
    keep = max(int(np.ceil(EDGE_FRACTION * total)), EDGE_FLOOR * sample_count(sampling, total))
    return steeper_part(fixed, narrowed, keep)


__all__: Sequence[str] = ["DEFAULT_FINEST_SAMPLES", "EDGE_FLOOR", "EDGE_FRACTION", "FINEST_SAMPLES",
                          "check_finest_samples", "finest_mask", "squared_gradient",
                          "steeper_part"]
