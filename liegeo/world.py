"""Scanner (world) coordinates: the one place where liegeo meets the patient's frame.

Three coordinate systems appear, each named once here:

* **voxel indices** ``i = (i0, i1[, i2])`` in the image array's axis order;
* liegeo's **centred coordinates** ``x = (i − (shape − 1)/2) · spacing`` (mm,
  array axis order, origin at the array centre), in which every registration
  runs (:mod:`liegeo.warp`);
* **world coordinates** ``p = origin + direction · (spacing · i)`` (mm): for
  volumes the patient frame **LPS** of DICOM and ITK (x towards the patient's
  left, y towards posterior, z towards superior); for 2-D images the plane of
  the file (for PNG/TIFF ITK's: x along the columns, y along the rows).

An :class:`~liegeo.image.Image` carries ``direction`` (its columns are the
world directions of the array axes, unit vectors) and ``origin`` (the world
position of voxel 0). NIfTI affines map voxel indices to **RAS**; the
conversion is ``F · A`` with ``F = diag(−1, −1, 1, 1)`` (:data:`RAS_TO_LPS`).

A registration's answer ``T`` maps fixed centred coordinates to moving centred
coordinates. In the world it is ``W = C_moving · T · C_fixed⁻¹``
(:func:`world_transform`), where ``C`` is an image's centred→world map
(:func:`centred_to_world`); ``W`` maps **fixed world points to moving world
points**, the direction of ITK's transforms, so it is written unchanged as an
ITK ``.tfm`` file (:func:`write_itk_transform`) that SimpleITK and 3D Slicer
read.
"""

from __future__ import annotations

import itertools
import os
import pathlib

import numpy as np
from numpy.typing import ArrayLike, NDArray

from liegeo.image import Image

#: RAS (NIfTI) ↔ LPS (DICOM, ITK) for homogeneous 3-D points: x and y change sign.
#: It is its own inverse, so a map W in RAS is ``F @ W @ F`` in LPS and back.
RAS_TO_LPS = np.diag([-1.0, -1.0, 1.0, 1.0])


# ----------------------------------------------------------- image geometry
def index_to_world(image: Image) -> NDArray[np.float64]:
    """Homogeneous map from voxel indices to world coordinates, shape ``(d+1, d+1)``.

    ``[[direction · diag(spacing), origin], [0, 1]]``: column k is the world step
    (mm) of one voxel along array axis k.
    """
    d = image.ndim
    m = np.eye(d + 1)
    m[:d, :d] = image.direction * np.asarray(image.spacing)[None, :]
    m[:d, d] = image.origin
    return m


def centred_to_world(image: Image) -> NDArray[np.float64]:
    """Homogeneous map from liegeo's centred coordinates (mm) to world coordinates (mm).

    ``[[direction, direction · (spacing · centre) + origin], [0, 1]]`` with
    ``centre = (shape − 1)/2``; its linear part is the direction matrix because
    both coordinate systems are in millimetres.
    """
    d = image.ndim
    centre = (np.asarray(image.shape) - 1) / 2 * np.asarray(image.spacing)
    m = np.eye(d + 1)
    m[:d, :d] = image.direction
    m[:d, d] = image.direction @ centre + np.asarray(image.origin)
    return m


def world_centre(image: Image) -> NDArray[np.float64]:
    """World position (mm) of the array centre, shape ``(d,)``."""
    return centred_to_world(image)[:-1, -1]


def geometry_from_affine(affine: ArrayLike) -> dict:
    """Spacing, direction and origin of an index→world map (the inverse of :func:`index_to_world`).

    Parameters
    ----------
    affine : array_like, shape ``(d+1, d+1)``
        Voxel index → world (same frame in, same frame out: pass LPS to get LPS).

    Returns
    -------
    dict
        ``spacing`` (tuple, mm: the column norms), ``direction`` (``(d, d)``, unit
        columns), ``origin`` (tuple, mm) — keyword arguments for
        :class:`~liegeo.image.Image`.

    Raises
    ------
    ValueError
        Not a finite homogeneous matrix, or a singular linear part (a voxel
        axis of zero length, or two axes along the same line).
    """
    a = np.asarray(affine, dtype=float)
    d = a.shape[0] - 1
    if a.shape != (d + 1, d + 1) or d not in (2, 3) or not np.all(np.isfinite(a)):
        raise ValueError(f"expected a finite homogeneous 3×3 or 4×4 voxel-to-world matrix, "
                         f"got {a.tolist()}")
    linear = a[:d, :d]
    spacing = np.linalg.norm(linear, axis=0)
    if np.any(spacing == 0) or abs(np.linalg.det(linear / spacing)) < 1e-6:
        raise ValueError(f"the voxel-to-world matrix is singular: {a.tolist()}")
    return {"spacing": tuple(float(s) for s in spacing), "direction": linear / spacing,
            "origin": tuple(float(o) for o in a[:d, d])}


def nifti_affine(image: Image) -> NDArray[np.float64]:
    """The NIfTI (RAS) voxel→world affine of a 3-D image, shape ``(4, 4)``."""
    if image.ndim != 3:
        raise ValueError(f"a NIfTI affine needs a 3-D image, {image.name!r} is {image.ndim}-D")
    return RAS_TO_LPS @ index_to_world(image)


# ------------------------------------------------------------- transforms
def world_transform(matrix: ArrayLike, fixed: Image, moving: Image) -> NDArray[np.float64]:
    """Fixed→moving map in world coordinates from one in centred coordinates.

    Parameters
    ----------
    matrix : array_like, shape ``(d+1, d+1)``
        Fixed→moving map in centred coordinates (``RegistrationResult.matrix``).
    fixed, moving : Image
        The images it was found on (their direction and origin matter).

    Returns
    -------
    ndarray, shape ``(d+1, d+1)``
        ``W = C_moving · T · C_fixed⁻¹``: fixed world point → moving world point
        (LPS for volumes).
    """
    t = _check_matrix(matrix, fixed, moving)
    return centred_to_world(moving) @ t @ np.linalg.inv(centred_to_world(fixed))


def centred_transform(world: ArrayLike, fixed: Image, moving: Image) -> NDArray[np.float64]:
    """The inverse of :func:`world_transform`: ``T = C_moving⁻¹ · W · C_fixed``."""
    w = _check_matrix(world, fixed, moving)
    return np.linalg.inv(centred_to_world(moving)) @ w @ centred_to_world(fixed)


def _check_matrix(matrix: ArrayLike, fixed: Image, moving: Image) -> NDArray:
    if fixed.ndim != moving.ndim:
        raise ValueError(f"fixed image {fixed.name!r} is {fixed.ndim}-D but moving image "
                         f"{moving.name!r} is {moving.ndim}-D")
    m = np.asarray(matrix, dtype=float)
    d = fixed.ndim
    if m.shape != (d + 1, d + 1) or not np.all(np.isfinite(m)):
        raise ValueError(f"expected a finite homogeneous {d + 1}×{d + 1} matrix for {d}-D "
                         f"images, got shape {m.shape}")
    return m


def nearest_rotation(a: ArrayLike) -> NDArray[np.float64]:
    """The rotation closest to ``a`` in the Frobenius norm (polar factor, via the SVD).

    Raises ``ValueError`` when ``a`` reverses orientation (det < 0): no
    rotation is near a reflection.
    """
    u, _, vt = np.linalg.svd(np.asarray(a, dtype=float))
    r = u @ vt
    if np.linalg.det(r) < 0:
        raise ValueError("the two images' axes differ by a reflection; reorient the moving "
                         "image first (liegeo.world.reorient_like)")
    return r


def scanner_start(fixed: Image, moving: Image, how: str = "centre") -> NDArray[np.float64]:
    """A start transform (centred coordinates) from the scanner geometry of both images.

    Starts from the images' contents (centre of mass, moments, a coarse search) are
    :func:`liegeo.registration.start.initial_transform`'s; this one reads only the files' geometry.

    Parameters
    ----------
    fixed, moving : Image
    how : {"centre", "identity"}
        ``"centre"``: the array centres coincide, the axes take the
        orientation the files give them (their rotation, nearest to
        ``direction_m⁻¹ · direction_f``) — for two axis-aligned images that is
        the identity (``register``'s ``init="centre"``, the centre of its default
        ``"shift"`` grid). ``"identity"``: the world frames are trusted as they are
        (the images are shown where the scanner put them, as a viewer overlays
        them: ``register``'s ``init="scanner"``).

    Returns
    -------
    ndarray, shape ``(d+1, d+1)``
        A rigid motion (rotation part made exactly orthonormal).
    """
    d = fixed.ndim
    if how == "identity":
        t = centred_transform(np.eye(d + 1), fixed, moving)
    elif how == "centre":
        t = np.eye(d + 1)
        t[:d, :d] = np.linalg.solve(moving.direction, fixed.direction)
    else:
        raise ValueError(f"how must be 'centre' or 'identity', got {how!r}")
    t[:d, :d] = nearest_rotation(t[:d, :d])
    return t


def reorient_like(moving: Image, fixed: Image) -> tuple[Image, tuple[int, ...], tuple[int, ...]]:
    """``moving`` with its array axes permuted and flipped to lie closest to ``fixed``'s.

    The world position of every voxel is unchanged; only the array order is.
    Two scans of one patient stored in different orders (a DICOM series and a
    NIfTI, say) then differ by a small rotation in centred coordinates, which
    a search on SE(n) or SL(n) can reach — a reflection it never could.

    Returns
    -------
    image : Image
        ``moving`` reordered (``moving`` itself when nothing changes).
    axes : tuple of int
        New axis k is old axis ``axes[k]`` ...
    signs : tuple of int
        ... flipped where ``signs[k] == -1``.
    """
    d = fixed.ndim
    q = moving.direction.T @ fixed.direction          # q[i, k] = cos(moving axis i, fixed axis k)
    axes = max(itertools.permutations(range(d)),
               key=lambda p: sum(abs(q[p[k], k]) for k in range(d)))
    signs = tuple(1 if q[axes[k], k] >= 0 else -1 for k in range(d))
    if axes == tuple(range(d)) and all(s == 1 for s in signs):
        return moving, axes, signs
    flips = [k for k in range(d) if signs[k] < 0]

    def reorder(a: NDArray) -> NDArray:
        return np.flip(np.transpose(a, axes), axis=flips) if flips else np.transpose(a, axes)

    # new index j ↦ old index i: i[axes[k]] = j[k] or n − 1 − j[k]
    n_new = [moving.shape[a] for a in axes]
    new_to_old = np.zeros((d + 1, d + 1))
    new_to_old[d, d] = 1.0
    for k in range(d):
        new_to_old[axes[k], k] = signs[k]
        new_to_old[axes[k], d] = 0.0 if signs[k] > 0 else n_new[k] - 1
    geometry = geometry_from_affine(index_to_world(moving) @ new_to_old)
    valid = None if moving.valid is None else reorder(moving.valid)
    out = Image(reorder(moving.array), name=moving.name, valid=valid, **geometry)
    return out, tuple(axes), signs


# ------------------------------------------------------------- ITK files
def write_itk_transform(path: str | os.PathLike, world: ArrayLike) -> pathlib.Path:
    """Write a fixed→moving world map as an ITK text transform (``.tfm``).

    Parameters
    ----------
    path : path ending in ``.tfm`` or ``.txt``
    world : array_like, shape ``(3, 3)`` or ``(4, 4)``
        Homogeneous map from fixed world points to moving world points (LPS
        for volumes), e.g. :func:`world_transform`'s.

    The file holds one ``AffineTransform_double_D_D`` with centre 0, whose
    ``Parameters`` are the matrix (row by row) then the translation — the
    format ``SimpleITK.ReadTransform``, ITK and 3D Slicer read. In Slicer it
    is the transform "from parent" that resamples the moving image onto the
    fixed one (apply it to the moving volume, then harden or resample).
    """
    w = np.asarray(world, dtype=float)
    d = w.shape[0] - 1
    if w.shape != (d + 1, d + 1) or d not in (2, 3) or not np.all(np.isfinite(w)):
        raise ValueError(f"expected a finite homogeneous 3×3 or 4×4 matrix, got shape {w.shape}")
    if not np.allclose(w[d], np.eye(d + 1)[d]):
        raise ValueError(f"the last row of a homogeneous matrix must be 0 … 0 1, got {w[d]}")
    params = [*w[:d, :d].ravel(), *w[:d, d]]
    text = ("#Insight Transform File V1.0\n#Transform 0\n"
            f"Transform: AffineTransform_double_{d}_{d}\n"
            f"Parameters: {' '.join(repr(float(v)) for v in params)}\n"
            f"FixedParameters: {' '.join(['0'] * d)}\n")
    p = pathlib.Path(path)
    p.write_text(text)
    return p
