"""Registration in the scanner's frame: the moving image's array axes put in the fixed one's order.

Two scans of one patient can be stored in different array orders (a DICOM series and a
NIfTI, say): the same world positions, the array axes permuted and flipped. In liegeo's
centred coordinates (:mod:`liegeo.warp`) the two images then differ by a permutation,
often a reflection, that no search on SE(n), SL(n), Sim(n) reaches from the identity.
:func:`liegeo.register` therefore searches with the moving image reordered by
:func:`liegeo.world.reorient_like` (no voxel moves in the world) and hands back its answer
in the moving image's own centred coordinates: with ``P`` the reordered → own map
(:func:`reorder_to_scanner`), the answer ``T_r`` of the search becomes ``P · T_r``, so
``warp(moving, result.matrix, reference=fixed)`` and ``result.to_world(fixed, moving)``
hold for the images as the caller passed them. Images whose axes already lie along the
same world directions (plain arrays: both the identity) are not reordered (``P = I``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from liegeo.image import Image
from liegeo.world import centred_to_world, reorient_like


def reorder_to_scanner(fixed: Image, moving: Image) -> tuple[Image, NDArray[np.float64]]:
    """``moving`` with its axes along ``fixed``'s, and the map back to its own coordinates.

    Parameters
    ----------
    fixed, moving : Image
        Of the same dimension ``d``; their ``direction`` decides the reordering.

    Returns
    -------
    moving : Image
        ``moving`` reordered (``moving`` itself when its axes already lie closest to
        ``fixed``'s in order and sign).
    P : ndarray, shape ``(d+1, d+1)``
        Centred coordinates (mm) of the reordered image → those of ``moving``: a signed
        permutation (``det P = ±1``) with no translation (both arrays share their centre).
    """
    reordered, _, _ = reorient_like(moving, fixed)
    if reordered is moving:
        return moving, np.eye(fixed.ndim + 1)
    P = np.linalg.solve(centred_to_world(moving), centred_to_world(reordered))
    return reordered, np.round(P)       # exactly ±1 and 0: float noise of the two inverses


def axes_of(P: NDArray) -> tuple[tuple[int, ...], tuple[int, ...]]:
    """The reordering :func:`reorder_to_scanner`'s ``P`` stands for, as
    :func:`liegeo.world.reorient_like` reports it: reordered axis ``k`` is the
    moving image's axis ``axes[k]``, flipped where ``signs[k] == -1``."""
    d = len(P) - 1
    axes = tuple(int(np.argmax(np.abs(P[:d, k]))) for k in range(d))
    return axes, tuple(int(np.sign(P[axes[k], k])) for k in range(d))
