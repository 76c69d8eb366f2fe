"""Registration problems with exact ground truth, and how far an estimate is from it.

No real CT and MRI of one patient is available offline, so — like the paper's
own experiments — demos and tests move a real image by a known transform and
recover it: :func:`make_case` builds the pair, :func:`true_transform_2d` /
:func:`true_transform_3d` the known transforms used by the demo and the
notebooks, and :func:`registration_errors` measures an estimate in mm and
degrees.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import expm

from liegeo.groups.base import LieGroup
from liegeo.image import Image, as_image
from liegeo.warp import to_matrix, warp


def make_case(image: Image | ArrayLike,
              transform: ArrayLike | tuple[LieGroup, ArrayLike] | Sequence[tuple[LieGroup,
                                                                                  ArrayLike]],
              noise: float = 0.0, intensity_map: Callable[[NDArray], NDArray] | None = None,
              seed: int = 0, order: int = 3, spacing: float | Sequence[float] | None = None,
              other: Image | None = None) -> tuple[Image, Image, NDArray]:
    """Build ``(fixed, moving, truth)`` with ``moving(truth · x) = fixed(x)``.

    ``fixed`` is ``image`` itself; ``moving`` is ``image`` resampled at
    ``truth⁻¹ y`` (``moving(y) = image(truth⁻¹ y)``), so registering ``moving``
    to ``fixed`` should return ``truth`` (conventions: :mod:`liegeo.warp`).
    Parts of the moving grid that come from outside ``image`` are filled with
    the image's minimum intensity (the background: air in CT, 0 in MRI), as a
    scanner would see empty space.

    Parameters
    ----------
    image : Image or array_like
        Source image (plain arrays take ``spacing``, default 1 mm).
    transform : array_like ``(d+1, d+1)``, or ``(group, element)``, or a list of pairs
        The true fixed→moving transform (see :func:`liegeo.warp.to_matrix`).
    noise : float
        Standard deviation of independent Gaussian noise added to each image,
        as a fraction of the image's intensity range (0.01 = 1 %).
    intensity_map : callable, optional
        Applied to the moving image's intensities after resampling (e.g. a
        non-linear or inverting map, to simulate another modality).
    seed : int
        Seed of the noise.
    order : {1, 3}
        Interpolation used to make the moving image.
    other : Image, optional
        Make the moving image from this image instead — another contrast of
        the same anatomy on the same grid (e.g. :func:`liegeo.data.mri_tissue`
        for ``image = mri_t1()``): a multimodal case with exact ground truth.

    Returns
    -------
    fixed, moving : Image
        On the source grid, float32.
    truth : ndarray, shape ``(d+1, d+1)``
    """
    img = as_image(image, spacing)
    if isinstance(transform, tuple) and len(transform) == 2 and isinstance(transform[0],
                                                                           LieGroup):
        truth = to_matrix(*transform)
    elif isinstance(transform, list) and transform and isinstance(transform[0], tuple):
        truth = to_matrix(transform)
    else:
        truth = np.asarray(transform, dtype=float)
    d = img.ndim
    if truth.shape != (d + 1, d + 1):
        raise ValueError(f"a {d}-D image needs a {d + 1}×{d + 1} transform, got {truth.shape}")
    if noise < 0:
        raise ValueError(f"noise must be ≥ 0 (a fraction of the intensity range), got {noise!r}")
    source = img
    if other is not None:
        source = as_image(other)
        if source.shape != img.shape or not np.allclose(source.spacing, img.spacing):
            raise ValueError(f"other must share the image's grid {img.shape} at {img.spacing} "
                             f"mm, got {source.shape} at {source.spacing} mm")
    moving, _ = warp(source, np.linalg.inv(truth), order=order)
    moving_array = np.array(moving.array)
    fixed_array = np.array(img.array)
    if noise > 0:
        rng = np.random.default_rng(seed)
        for array, im in ((fixed_array, img), (moving_array, source)):
            lo, hi = im.intensity_range()
            array += rng.normal(0.0, noise * (hi - lo), array.shape).astype(np.float32)
    if intensity_map is not None:
        moving_array = np.asarray(intensity_map(moving_array), dtype=np.float32)
    fixed = Image(fixed_array, img.spacing, f"{img.name} fixed", valid=img.valid)
    moving = Image(moving_array, img.spacing, f"{source.name} moving")
    return fixed, moving, truth


#: Voxels brighter than this count as "the head" in the error measure:
#: CT above −500 HU (air is −1000), MRI above 20 (background 0).
HEAD_THRESHOLD = {"CT": -500.0, "MRI": 20.0}


def true_transform_2d(deg: float, mm: float, stretch_shear: NDArray) -> NDArray:
    """``[[R(deg) · A, t], [0, 1]]`` with ``|t| = mm`` along a diagonal and ``A = expm(X)``."""
    th = math.radians(deg)
    t = np.eye(3)
    t[:2, :2] = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]]) \
        @ expm(stretch_shear)
    t[:2, 2] = mm * np.array([math.cos(0.6), math.sin(0.6)])
    return t


def true_transform_3d(deg: float, mm: float, stretch_shear: NDArray) -> NDArray:
    """Rotation by ``deg`` about (1, 2, 2)/3, translation ``mm`` along (2, −1, 2)/3, then SL(3)."""
    from scipy.spatial.transform import Rotation  # 0.17 s to import: only when used

    t = np.eye(4)
    t[:3, :3] = Rotation.from_rotvec(math.radians(deg) * np.array([1, 2, 2]) / 3).as_matrix() \
        @ expm(stretch_shear)
    t[:3, 3] = mm * np.array([2, -1, 2]) / 3
    return t


def registration_errors(estimate: NDArray, truth: NDArray, fixed: Image, threshold: float) -> dict:
    """Errors of a fixed→moving matrix against the truth.

    ``mean_mm``: mean ‖(estimate − truth) x‖ over the head voxels; ``max_mm``
    its maximum; ``angle_deg``: the rotation angle of the polar (nearest
    rotation) factor of the linear part of ``truth⁻¹ · estimate``;
    ``translation_mm``: ‖t_est − t_true‖.
    """
    d = fixed.ndim
    idx = np.argwhere(fixed.array > threshold)
    x = (idx - (np.array(fixed.shape) - 1) / 2) * np.array(fixed.spacing)
    diff = (estimate[:d, :d] - truth[:d, :d]) @ x.T + (estimate[:d, d] - truth[:d, d])[:, None]
    dist = np.linalg.norm(diff, axis=0)
    u, _, vt = np.linalg.svd((np.linalg.inv(truth) @ estimate)[:d, :d])
    rot = u @ vt
    angle = math.degrees(math.acos(np.clip((np.trace(rot) - (d - 2)) / 2, -1.0, 1.0)))
    return {"mean_mm": float(dist.mean()), "max_mm": float(dist.max()), "angle_deg": angle,
            "translation_mm": float(np.linalg.norm(estimate[:d, d] - truth[:d, d]))}
