"""Resampling an image by a transform: the coordinate convention of all of liegeo.

Convention (stated once, here; every other module refers to it)
----------------------------------------------------------------
* **Physical coordinates** of a voxel with array index ``i = (i0, i1[, i2])``
  are ``x = (i − (shape − 1)/2) · spacing``: they follow the array's axis
  order (axis 0 first), are in the units of ``spacing`` (mm), and have their
  origin at the array centre. Rotations and SL(n) deformations therefore act
  about the image centre.
* A transform ``T`` is a homogeneous ``(d+1)×(d+1)`` matrix ``[[A, t], [0, 1]]``
  that maps **fixed** coordinates to **moving** coordinates (``fixed_to_moving``):
  ``y = A x + t``.
* :func:`warp` returns ``moving∘T`` on a grid: ``warped(x) = moving(T x)``.
  Registration finds ``T`` with ``moving(T x) ≈ fixed(x)`` — the direction ITK
  uses. Example: ``T`` a translation by ``+spacing[0]`` along axis 0 gives
  ``warped[i0, i1] = moving[i0 + 1, i1]``: the content moves *up* one row
  (towards index 0).
* Grid points ``x`` whose image ``T x`` falls outside the moving image's
  voxel centres (``0 ≤ j ≤ shape − 1`` in moving indices, up to
  :data:`EDGE_TOL`) are **outside**: returned as a mask and left out of every
  histogram, never filled with 0.
* Composition: ``T1 @ T2`` applies ``T2`` first. :func:`to_matrix` accepts a
  list ``[(group, element), ...]`` and multiplies the matrices in the order
  written, so ``[(SE2(), R), (SL2(), A)]`` is ``R @ A``: the SL(2) deformation
  of the fixed coordinates, then the rigid map into the moving image — the
  shape of the paper's rigid-then-SL pipeline.

Interpolation is linear (``order=1``) or cubic B-spline (``order=3``, a close
equivalent of the paper's 6×6 cubic kernel with continuous second
derivatives); B-spline coefficients are computed once per image by
:func:`spline_coefficients`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from liegeo.groups.base import LieGroup
from liegeo.image import Image, as_image
from liegeo.validation import check_matrix, check_order

#: Tolerance (voxels) of the inside test ``0 ≤ j ≤ shape − 1``. ``(i − c)·s·(1/s) + c``
#: is not exactly ``i`` in floating point (−1.8e-15 for s = 0.8 at i = 0), so with no
#: tolerance the identity dropped a boundary face of the grid for spacings such as
#: 0.8, 0.9 or 1.1; 1e-9 voxel is 10⁴× that rounding for grids of 10⁴ voxels a side
#: and far below any physical displacement. Indices within it are clamped to the grid.
EDGE_TOL = 1e-9


def to_matrix(group: LieGroup | Sequence[tuple[LieGroup, ArrayLike]],
              element: ArrayLike | None = None) -> NDArray[np.float64]:
    """Homogeneous fixed→moving matrix of a group element, or of a chain of them.

    Parameters
    ----------
    group : LieGroup or sequence of (LieGroup, element)
        Any group acting on space (:attr:`~liegeo.groups.base.LieGroup.space_dim`);
        the matrix is :meth:`~liegeo.groups.base.LieGroup.matrix`. A sequence
        is composed as the product in the order written (the last one acts
        first), see the module docstring.
    element : array_like
        The group element (omit when ``group`` is a sequence).

    Returns
    -------
    ndarray, shape ``(d+1, d+1)``

    Examples
    --------
    >>> from liegeo import SL2
    >>> to_matrix(SL2(), [[2.0, 0.0], [0.0, 0.5]])
    array([[2. , 0. , 0. ],
           [0. , 0.5, 0. ],
           [0. , 0. , 1. ]])
    """
    if isinstance(group, LieGroup):
        return group.matrix(element)
    if element is not None:
        raise TypeError("pass either (group, element) or a sequence of (group, element)")
    pairs = list(group)
    if not pairs:
        raise ValueError("to_matrix needs at least one (group, element) pair")
    mats = [g.matrix(x) for g, x in pairs]
    if len({m.shape for m in mats}) != 1:
        raise ValueError(f"cannot compose transforms of different dimensions: "
                         f"{[m.shape for m in mats]}")
    out = mats[0]
    for m in mats[1:]:
        out = out @ m
    return out


def transform_matrix(transform, ndim: int) -> NDArray[np.float64]:
    """The homogeneous fixed→moving matrix of any of the transform forms :func:`warp` takes.

    Parameters
    ----------
    transform : one of
        * a homogeneous matrix, shape ``(ndim+1, ndim+1)``;
        * a linear map about the image centre, shape ``(ndim, ndim)`` (an
          SL(n) or SO(n) element);
        * a pair ``(group, element)`` or a sequence of such pairs (see
          :func:`to_matrix`);
        * a sequence of homogeneous matrices, multiplied in the order written.
    ndim : int
        The image dimension d.

    Returns
    -------
    ndarray, shape ``(ndim+1, ndim+1)``
    """
    if isinstance(transform, tuple) and len(transform) == 2 and isinstance(transform[0], LieGroup):
        return to_matrix(*transform)
    if isinstance(transform, Sequence) and transform and all(
            isinstance(t, tuple) and len(t) == 2 and isinstance(t[0], LieGroup) for t in transform):
        return to_matrix(transform)
    if isinstance(transform, Sequence) and transform and np.ndim(transform[0]) == 2:
        mats = [transform_matrix(np.asarray(t, dtype=float), ndim) for t in transform]
        return np.linalg.multi_dot(mats) if len(mats) > 1 else mats[0]
    m = np.asarray(transform, dtype=float)
    if m.shape == (ndim, ndim):
        linear = np.eye(ndim + 1)
        linear[:ndim, :ndim] = m
        return linear
    return m


def spline_coefficients(array: NDArray, order: int) -> NDArray[np.float32]:
    """Interpolation coefficients of ``array`` for :func:`scipy.ndimage.map_coordinates`.

    ``order=1``: the array itself (float32). ``order=3``: cubic B-spline
    coefficients with mirror boundaries, to be used with ``prefilter=False``
    and ``mode="mirror"`` — computed once per image instead of once per call
    (which would double the cost of every evaluation). They are
    :func:`scipy.ndimage.spline_filter`'s (float32 output) to the bit, from a compiled
    prefilter that runs many lines at once, on two threads
    (:mod:`liegeo._spline_prefilter`: the 128×128×70 MNI crop 27 → 3.3 ms), C-ordered
    (the compiled kernels' layout).
    """
    from liegeo._spline_prefilter import prefilter  # compiled: loaded on first use

    if check_order(order) == 1:
        return np.ascontiguousarray(array, dtype=np.float32)
    out = np.array(array, dtype=np.float32, order="C")
    prefilter(out)
    return out


def voxel_points(shape: Sequence[int], spacing: Sequence[float]) -> NDArray[np.float64]:
    """Physical coordinates (mm) of every voxel of a grid, shape ``(d, prod(shape))``."""
    idx = np.indices(shape).reshape(len(shape), -1)
    centre = (np.asarray(shape) - 1) / 2
    return (idx - centre[:, None]) * np.asarray(spacing, dtype=float)[:, None]


def moving_indices(points: NDArray, matrix: ArrayLike, shape: Sequence[int],
                   spacing: Sequence[float]) -> tuple[NDArray, NDArray[np.bool_]]:
    """Moving-image voxel indices of fixed physical points, and which lie inside.

    Parameters
    ----------
    points : ndarray, shape ``(d, N)``
        Fixed physical coordinates (mm).
    matrix : array_like, shape ``(d+1, d+1)``
        Fixed→moving homogeneous transform.
    shape, spacing : the moving image's grid.

    Returns
    -------
    j : ndarray, shape ``(d, N)``
        Fractional voxel indices ``T x / spacing + (shape − 1)/2``; inside
        points are clamped to ``[0, shape − 1]`` (they lie within
        :data:`EDGE_TOL` of it, so the clamp moves them by at most that),
        outside points are left where they map.
    inside : ndarray of bool, shape ``(N,)``
        ``−EDGE_TOL ≤ j ≤ shape − 1 + EDGE_TOL`` on every axis.
    """
    d = points.shape[0]
    m = check_matrix(matrix, d)
    scale = 1.0 / np.asarray(spacing, dtype=float)
    centre = (np.asarray(shape) - 1) / 2
    j = (m[:d, :d] * scale[:, None]) @ points + (m[:d, d] * scale + centre)[:, None]
    upper = np.asarray(shape)[:, None] - 1.0
    inside = np.all((j >= -EDGE_TOL) & (j <= upper + EDGE_TOL), axis=0)
    j[:, inside] = np.clip(j[:, inside], 0.0, upper)
    return j, inside


def warp(image: Image | ArrayLike, transform: ArrayLike | Sequence[ArrayLike], order: int = 1,
         spacing: float | Sequence[float] | None = None, reference: Image | None = None,
         fill: float | None = None, coefficients: NDArray | None = None
         ) -> tuple[Image, NDArray[np.bool_]]:
    """Resample ``image`` at ``T x`` for every grid point ``x``: ``warped(x) = image(T x)``.

    Parameters
    ----------
    image : Image or array_like
        The moving image (a plain array needs ``spacing``, default 1 mm).
    transform : array_like, shape ``(d+1, d+1)`` or ``(d, d)``, a ``(group, element)`` pair,
        or a sequence of matrices or pairs
        Fixed→moving transform (see :func:`transform_matrix`): a homogeneous
        matrix, a linear map about the centre (an SL(n)/SO(n) element), or a
        product, multiplied in the order written (the last acts first).
    order : {1, 3}
        Linear or cubic B-spline interpolation.
    spacing : float or sequence, optional
        Spacing of a plain-array ``image``.
    reference : Image, optional
        Grid to resample on (the fixed image); default the image's own grid.
    fill : float, optional
        Value written at outside voxels (default: the image's minimum). It is
        for display only: outside voxels are also marked invalid in the
        returned image, so :func:`liegeo.mutual_information` leaves them out.
    coefficients : ndarray, shape of the image, optional
        ``spline_coefficients(image.interpolation_array(), order)`` when already at
        hand (e.g. :attr:`liegeo.mutual_information.MutualInformation.coefficients`),
        so a cubic prefilter is not computed twice; default: computed here.

    Returns
    -------
    warped : Image
        On the reference grid, float32; ``warped.valid`` is the inside mask
        (``None`` if every voxel is inside).
    inside : ndarray of bool, shape of the reference grid
        ``True`` where ``T x`` lies inside the image.
    """
    from scipy.ndimage import map_coordinates

    order = check_order(order)
    img = as_image(image, spacing)
    ref = img if reference is None else as_image(reference)
    if ref.ndim != img.ndim:
        raise ValueError(f"reference grid is {ref.ndim}-D but the image is {img.ndim}-D")
    matrix = transform_matrix(transform, img.ndim)
    points = voxel_points(ref.shape, ref.spacing)
    j, inside = moving_indices(points, matrix, img.shape, img.spacing)
    out = np.full(points.shape[1], img.array.min() if fill is None else fill, np.float32)
    if coefficients is None:
        coefficients = spline_coefficients(img.interpolation_array(), order)  # invalid: filled
    elif np.shape(coefficients) != img.shape:
        raise ValueError(f"coefficients have shape {np.shape(coefficients)}, the image "
                         f"{img.shape}")
    out[inside] = map_coordinates(coefficients, j[:, inside], order=order, mode="mirror",
                                  prefilter=False)
    if img.valid is not None:
        near = np.rint(j[:, inside]).astype(np.intp)
        inside[np.flatnonzero(inside)[~img.valid[tuple(near)]]] = False
    inside = inside.reshape(ref.shape)
    warped = Image(out.reshape(ref.shape), ref.spacing, f"{img.name} warped", valid=inside,
                   direction=ref.direction, origin=ref.origin)     # on the reference's grid
    return warped, inside
