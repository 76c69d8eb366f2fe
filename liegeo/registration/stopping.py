"""One stopping metric for both methods: the simplex's diameter as a displacement in mm.

The geometric simplex measures its diameter in the group's metric (√2·‖v‖ on
SL(n), √(2‖w‖² + ‖t‖²) on SE(3)), the chart simplex in plain chart
coordinates, so one tolerance in "search units" stops the two at different
sizes. Here the diameter is the same function of the **group elements** for
both: the largest RMS displacement (mm), over the fixed image's foreground
voxels, between the map of the best vertex and the map of any other vertex,

    diameter = max_i sqrt( mean_x ‖(M_1 − M_i) x‖² ),   x over the foreground,

with ``M_i`` the homogeneous fixed→moving matrix (mm) of vertex ``i``. For
``D = M_1 − M_i`` and the foreground's second moment ``Σ = mean_x [x; 1][x; 1]ᵀ``
(homogeneous, mm, :func:`foreground_moment`) the mean is ``trace(D Σ Dᵀ)``: one
``(d+1)×(d+1)`` product per vertex, whatever the number of voxels.

Coordinates are :mod:`liegeo.warp`'s physical coordinates (origin at the array centre).

Example
-------
>>> import numpy as np
>>> moment = foreground_moment(np.ones((3, 3), bool), (1.0, 1.0))
>>> d = DisplacementDiameter(moment, lambda e: e)
>>> shift = np.eye(3); shift[0, 2] = 0.5
>>> round(d(np.stack([np.eye(3), shift, np.eye(3)])), 6)
0.5
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray


def foreground_moment(mask: ArrayLike, spacing: Sequence[float]) -> NDArray[np.float64]:
    """Second moment ``mean_x [x; 1][x; 1]ᵀ`` of the voxels of ``mask`` (mm, homogeneous).

    Parameters
    ----------
    mask : array_like of bool, shape ``(n0, n1[, n2])``
        The voxels over which displacements are averaged (e.g. the fixed image's
        foreground, :func:`liegeo.registration.start.foreground`).
    spacing : sequence of float, length d
        Voxel size (mm) per axis.

    Returns
    -------
    ndarray, shape ``(d+1, d+1)``
        Symmetric, positive semi-definite; the last entry is 1.

    Raises
    ------
    ValueError
        ``mask`` selects no voxel, is not 2-D or 3-D, or ``spacing`` does not match it.

    Notes
    -----
    The moments of a grid are separable (:func:`axis_sums`): ``Σ_x x_i x_j`` needs only
    the mask's counts per pair of indices ``(k_i, k_j)``, and ``Σ_x x_i``, ``Σ_x x_i²``
    only its counts per ``k_i``: no coordinate array of its voxels. In doubled centred
    indices ``2k − (n − 1)`` every sum is an exact integer; the result is rounded once.
    """
    m = np.asarray(mask, dtype=bool)
    d = m.ndim
    if d not in (2, 3) or len(spacing) != d:
        raise ValueError(f"spacing has {len(spacing)} entries for a {d}-D mask "
                         "(a 2-D or 3-D mask, one spacing per axis)")
    pairs, lines = axis_sums(m, np.int64)
    count = int(lines[0].sum())
    if count == 0:
        raise ValueError("the mask selects no voxel: no displacement to average")
    u = [np.arange(1 - n, n, 2, dtype=np.int64) for n in m.shape]   # 2k − (n − 1)
    sums = np.empty((d + 1, d + 1))
    for (i, j), counts in pairs.items():
        sums[i, j] = sums[j, i] = u[i] @ counts @ u[j]
    for i, line in enumerate(lines):
        sums[i, i] = (u[i] * u[i]) @ line
        sums[i, d] = sums[d, i] = u[i] @ line
    sums[d, d] = count
    half = np.append(0.5 * np.asarray(spacing, dtype=float), 1.0)   # doubled index → mm
    return sums * np.outer(half, half) / count


def axis_sums(weights: NDArray, dtype: type
              ) -> tuple[dict[tuple[int, int], NDArray], list[NDArray]]:
    """The sums of a 2-D or 3-D grid of weights over every axis but two, and but one.

    What the moments of the grid need: ``Σ_x w x_i x_j = Σ_{k, l} x_i(k) x_j(l) P_ij[k, l]``
    and ``Σ_x w x_i^p = Σ_k x_i(k)^p L_i[k]``. Each pair's sum is one pass over the
    weights (none in 2-D); the lines come from the pairs.

    Parameters
    ----------
    weights : ndarray, shape ``(n0, n1[, n2])``
        Per voxel (a boolean mask counts its voxels).
    dtype : numpy dtype
        Of the sums (``np.int64``: exact counts of a mask).

    Returns
    -------
    pairs : dict of (int, int) to ndarray
        ``(i, j) → P_ij``, shape ``(n_i, n_j)``, for each ``i < j``.
    lines : list of ndarray
        ``L_i``, shape ``(n_i,)``, for each axis ``i``.
    """
    d = weights.ndim
    pairs = {(i, j): weights.sum(axis=tuple(k for k in range(d) if k not in (i, j)),
                                 dtype=dtype)
             for i, j in itertools.combinations(range(d), 2)}
    # axis i's line from its pair with axis 0 (axis 0's from its pair with axis 1)
    lines = [pairs[0, 1].sum(axis=1) if i == 0 else pairs[0, i].sum(axis=0) for i in range(d)]
    return pairs, lines


def rms_displacement(a: ArrayLike, b: ArrayLike, moment: ArrayLike) -> NDArray[np.float64]:
    """RMS displacement (mm) between the maps ``a`` and ``b`` over the voxels of ``moment``.

    Parameters
    ----------
    a, b : array_like, shape ``(..., d+1, d+1)``
        Homogeneous matrices (mm), broadcast against each other.
    moment : array_like, shape ``(d+1, d+1)``
        :func:`foreground_moment`.

    Returns
    -------
    ndarray, shape ``(...)``
        ``sqrt(trace((a − b) Σ (a − b)ᵀ))``.
    """
    d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    sq = np.einsum("...ij,jk,...ik->...", d, np.asarray(moment, dtype=float), d)
    return np.sqrt(np.maximum(sq, 0.0))


class DisplacementDiameter:
    """``diameter(E)``: the largest RMS displacement (mm) between vertex 1's map and another's.

    Parameters
    ----------
    moment : array_like, shape ``(d+1, d+1)``
        :func:`foreground_moment` of the fixed image's foreground (mm).
    to_mm : callable
        ``to_mm(element) -> (d+1, d+1)`` homogeneous fixed→moving matrix (mm) of a
        group element (for registration: the element in search units, scaled).
    left, right : array_like, shape ``(d+1, d+1)``, optional
        Fixed factors of the whole map ``left · to_mm(e) · right`` (the other stages of a
        pipeline); default the identity.
    batched : bool
        ``to_mm`` takes the whole simplex ``(n, …)`` at once and returns ``(n, d+1, d+1)``.

    Notes
    -----
    ``(left A right − left B right) x = left (A − B) (right x)``, so ``right`` is
    folded into the moment (``right Σ rightᵀ``) and ``left`` applied to the difference.
    """

    def __init__(self, moment: ArrayLike, to_mm: Callable[[NDArray], NDArray],
                 left: ArrayLike | None = None, right: ArrayLike | None = None,
                 batched: bool = False):
        sigma = np.asarray(moment, dtype=float)
        if sigma.ndim != 2 or sigma.shape[0] != sigma.shape[1]:
            raise ValueError(f"moment must be a square (d+1)×(d+1) matrix, got {sigma.shape}")
        n = len(sigma)
        self.right = np.eye(n) if right is None else np.asarray(right, dtype=float)
        self.left = np.eye(n) if left is None else np.asarray(left, dtype=float)
        self.moment = self.right @ sigma @ self.right.T
        self.to_mm, self.batched = to_mm, batched

    def maps(self, elements: NDArray) -> NDArray[np.float64]:
        """``(n, d+1, d+1)``: ``left · to_mm(e)`` of every element (``right`` is in the moment)."""
        m = self.to_mm(elements) if self.batched else np.stack([self.to_mm(e) for e in elements])
        return np.einsum("ij,njk->nik", self.left, m)

    def __call__(self, elements: NDArray) -> float:
        """The diameter (mm) of the simplex ``elements`` (best vertex first)."""
        m = self.maps(elements)
        return float(np.max(rms_displacement(m[1:], m[0], self.moment)))
