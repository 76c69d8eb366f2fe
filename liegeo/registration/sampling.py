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

#: :func:`squared_gradient` works on slabs of at most this many voxels (2²¹: 8 MB of
#: float32): on a 27 M-voxel volume its full-size temporaries (the float32 copy and
#: ``d`` partial derivatives, ~440 MB) were the largest part of a registration's peak
#: memory (benchmarks/bench_memory.py).
SLAB_VOXELS = 2 ** 18


def check_finest_samples(value: object) -> str:
    """``value`` if it is one of :data:`FINEST_SAMPLES`, else ``ValueError`` naming it."""
    if not isinstance(value, str) or value not in FINEST_SAMPLES:
        raise ValueError(f"finest_samples must be one of "
                         f"{', '.join(repr(k) for k in FINEST_SAMPLES)}, got {value!r}")
    return value


def squared_gradient(image: Image) -> NDArray[np.float32]:
    """‖∇I‖² per voxel (intensity per mm, squared): central differences, one-sided at
    the edges; NaN at and next to an invalid voxel (whose stored fill is no intensity).

    Computed over slabs along axis 0 of at most :data:`SLAB_VOXELS` voxels (each with
    its neighbouring rows), the same numbers as ``np.gradient`` of the whole image, with
    one float32 result instead of ``d + 2`` full-size arrays at once.

    Examples
    --------
    >>> img = Image(np.outer(np.arange(4.0), np.ones(3)), spacing=(2.0, 1.0))
    >>> squared_gradient(img)[:, 0].tolist()          # slope 1 per 2 mm
    [0.25, 0.25, 0.25, 0.25]
    """
    n = image.shape[0]
    out = np.empty(image.shape, np.float32)
    rows = max(1, SLAB_VOXELS * n // image.array.size)
    for lo in range(0, n, rows):
        hi = min(lo + rows, n)
        # the slab with a row either side (where there is one): its differences along
        # axis 0 are the whole image's, one-sided only at the image's own ends
        a0, a1 = max(lo - 1, 0), min(hi + 1, n)
        a = np.array(image.array[a0:a1], dtype=np.float32)
        if image.valid is not None:
            a[~image.valid[a0:a1]] = np.nan
        parts = np.gradient(a, *image.spacing)
        g = parts[0] * parts[0]
        for p in parts[1:]:
            g += p * p
        out[lo:hi] = g[lo - a0:lo - a0 + hi - lo]
    return out


def steeper_part(image: Image, within: NDArray[np.bool_], keep: int) -> NDArray[np.bool_]:
    """The ``keep`` voxels of ``within`` of the highest :func:`squared_gradient` (ties at the
    threshold all kept; a NaN gradient counts as the lowest); ``within`` itself when it
    has no more than ``keep``."""
    if keep >= np.count_nonzero(within):
        return within
    g = squared_gradient(image)
    # the keep-th highest of within's gradients (NaN the lowest), partitioned in place in
    # a copy of within's part only: no full-size copy besides the gradient itself
    part = g[within]
    part[np.isnan(part)] = -np.inf
    part.partition(part.size - keep)
    threshold = part[part.size - keep]
    if threshold == -np.inf:                 # keep reaches the NaN ones: all of within
        return within
    return within & (g >= threshold)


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
    total = int(np.count_nonzero(narrowed))
    keep = max(int(np.ceil(EDGE_FRACTION * total)), EDGE_FLOOR * sample_count(sampling, total))
    return steeper_part(fixed, narrowed, keep)


__all__: Sequence[str] = ["DEFAULT_FINEST_SAMPLES", "EDGE_FLOOR", "EDGE_FRACTION", "FINEST_SAMPLES",
                          "check_finest_samples", "finest_mask", "squared_gradient",
                          "steeper_part"]
