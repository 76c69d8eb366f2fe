"""The pyramid's compiled smoothing (private): a 1-D Gaussian along one axis, evaluated
only at the coarse positions :func:`liegeo.registration.pyramid.downsample` keeps.

``gaussian_filter1d(a, σ, axis, mode="nearest")`` followed by a take (or, at half-voxel
positions, the mean of the two neighbours) is one correlation with a fixed kernel per
kept position: taps ``p − r … p + r`` (``p + r + 1`` at a half position) with the
Gaussian's weights (their two shifted copies averaged), indices clamped into the line as
``mode="nearest"`` pads. Summed in float64 as scipy's ``correlate1d`` does, rounded once
to the output's dtype. Computing only the kept positions does 1/factor of scipy's work
along the axis, and the kernel releases the GIL, so the two images of a pyramid level
really are smoothed on two cores (scipy's ``gaussian_filter1d`` gained nothing from a
second thread: two calls at once on the MNI crop took 20.5 ms, one after the other 17.5 ms).
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

#: scipy's ``gaussian_filter1d`` default: the kernel reaches ``truncate · σ`` voxels.
TRUNCATE = 4.0


def gaussian_taps(sigma: float, half: bool) -> tuple[int, NDArray[np.float64]]:
    """``(r, w)``: the taps of a kept position ``p`` are ``p − r + t``, weights ``w[t]``.

    ``w`` is scipy's normalised Gaussian of radius ``r = int(TRUNCATE·σ + 0.5)``
    (``scipy.ndimage._filters._gaussian_kernel1d``); at a half position (``half``, the
    mean of positions ``p`` and ``p + 1``) the average of it and its copy shifted by one.
    """
    r = int(TRUNCATE * sigma + 0.5)
    x = np.arange(-r, r + 1, dtype=float)
    w = np.exp(-0.5 / sigma ** 2 * x ** 2)
    w /= w.sum()
    if half:
        w = 0.5 * (np.append(w, 0.0) + np.insert(w, 0, 0.0))
    return r, w


def smooth_every(a: NDArray, axis: int, start: float, step: int, count: int) -> NDArray:
    """``a`` smoothed along ``axis`` by a Gaussian of σ = ``step``/2 voxels (edges padded
    with the edge value) and read at ``start + step·k``, ``k < count`` (``start`` whole or
    half); shape of ``a`` with ``count`` along ``axis``, dtype of ``a`` (float32 stays)."""
    first = int(start)
    r, w = gaussian_taps(step / 2, start != first)
    shape = list(a.shape)
    shape[axis] = count
    out = np.empty(shape, a.dtype if a.dtype == np.float32 else np.float64)
    a3, out3, k = (a, out, axis) if a.ndim == 3 else (a[None], out[None], axis + 1)
    _correlate_every(a3, k, first - r, step, w, out3)
    return out


@njit(cache=True, nogil=True)
def _clamp(i, n):
    return 0 if i < 0 else (n - 1 if i > n - 1 else i)


@njit(cache=True, nogil=True)
def _correlate_every(src, axis, offset, step, w, out):
    """``out[…, i, …] = Σ_t w[t] · src[…, clamp(offset + step·i + t), …]`` along ``axis``
    of 3-D arrays (any strides), float64 sums."""
    n0, n1, n2 = src.shape
    n = src.shape[axis]
    taps = w.size
    if axis == 0:
        acc = np.empty((n1, n2))
        for i in range(out.shape[0]):
            acc[:] = 0.0
            for t in range(taps):
                j, wt = _clamp(offset + step * i + t, n), w[t]
                for b in range(n1):
                    for c in range(n2):
                        acc[b, c] += wt * src[j, b, c]
            for b in range(n1):
                for c in range(n2):
                    out[i, b, c] = acc[b, c]
    elif axis == 1:
        acc = np.empty(n2)
        for a in range(n0):
            for i in range(out.shape[1]):
                acc[:] = 0.0
                for t in range(taps):
                    j, wt = _clamp(offset + step * i + t, n), w[t]
                    for c in range(n2):
                        acc[c] += wt * src[a, j, c]
                for c in range(n2):
                    out[a, i, c] = acc[c]
    else:
        for a in range(n0):
            for b in range(n1):
                for i in range(out.shape[2]):
                    s = 0.0
                    for t in range(taps):
                        s += w[t] * src[a, b, _clamp(offset + step * i + t, n)]
                    out[a, b, i] = s
