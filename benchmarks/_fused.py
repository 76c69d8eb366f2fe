"""Prototype, for measurement only: a compiled fused transform + interpolate + histogram kernel.

Issue 6 allows a compiled kernel (e.g. numba) only if it buys ≥ 2× over the
readable numpy path; this module exists to measure that. It is not part of
liegeo and numba is not a dependency: :func:`make` raises ImportError without
numba, and the benchmark then skips the variant.

One pass over the sampled fixed points: map each point to moving voxel
indices (``j = A p + b``), skip it when outside ``0 ≤ j ≤ shape − 1``,
interpolate the moving image's coefficients (linear, or cubic B-spline with
mirror boundaries — what ``map_coordinates(mode="mirror", prefilter=False)``
computes), bin the value and count it into a per-thread joint histogram.
Nothing of size N is allocated per call. Points are split into ``prange``
chunks (numba's threads release the GIL).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

CHUNKS = 64


@njit(inline="always")
def _mirror(i: int, n: int) -> int:
    if i < 0:
        return -i
    if i > n - 1:
        return 2 * (n - 1) - i
    return i


@njit(inline="always")
def _weights(t: float, order: int, w: np.ndarray) -> None:
    if order == 1:
        w[0] = 1.0 - t
        w[1] = t
    else:
        s = 1.0 - t
        w[0] = s * s * s / 6.0
        w[1] = (3.0 * t * t * t - 6.0 * t * t + 4.0) / 6.0
        w[2] = (-3.0 * t * t * t + 3.0 * t * t + 3.0 * t + 1.0) / 6.0
        w[3] = t * t * t / 6.0


@njit(parallel=True, cache=False)
def _joint_3d(coeffs, points, fixed_bins, A, b, order, lo, scale, bins):
    n0, n1, n2 = coeffs.shape
    npts = points.shape[1]
    hist = np.zeros((CHUNKS, bins * bins), np.int64)
    k = order + 1
    first = 0 if order == 1 else -1
    step = (npts + CHUNKS - 1) // CHUNKS
    for c in prange(CHUNKS):
        w0 = np.empty(4)
        w1 = np.empty(4)
        w2 = np.empty(4)
        for p in range(c * step, min(npts, (c + 1) * step)):
            x, y, z = points[0, p], points[1, p], points[2, p]
            j0 = A[0, 0] * x + A[0, 1] * y + A[0, 2] * z + b[0]
            j1 = A[1, 0] * x + A[1, 1] * y + A[1, 2] * z + b[1]
            j2 = A[2, 0] * x + A[2, 1] * y + A[2, 2] * z + b[2]
            if not (0.0 <= j0 <= n0 - 1 and 0.0 <= j1 <= n1 - 1 and 0.0 <= j2 <= n2 - 1):
                continue
            f0, f1, f2 = int(np.floor(j0)), int(np.floor(j1)), int(np.floor(j2))
            _weights(j0 - f0, order, w0)
            _weights(j1 - f1, order, w1)
            _weights(j2 - f2, order, w2)
            v = 0.0
            for a in range(k):
                i0 = _mirror(f0 + first + a, n0)
                for bb in range(k):
                    i1 = _mirror(f1 + first + bb, n1)
                    wab = w0[a] * w1[bb]
                    for cc in range(k):
                        v += wab * w2[cc] * coeffs[i0, i1, _mirror(f2 + first + cc, n2)]
            ib = int((v - lo) * scale)
            ib = min(max(ib, 0), bins - 1)
            hist[c, fixed_bins[p] * bins + ib] += 1
    return hist.sum(axis=0)


@njit(parallel=True, cache=False)
def _joint_2d(coeffs, points, fixed_bins, A, b, order, lo, scale, bins):
    n0, n1 = coeffs.shape
    npts = points.shape[1]
    hist = np.zeros((CHUNKS, bins * bins), np.int64)
    k = order + 1
    first = 0 if order == 1 else -1
    step = (npts + CHUNKS - 1) // CHUNKS
    for c in prange(CHUNKS):
        w0 = np.empty(4)
        w1 = np.empty(4)
        for p in range(c * step, min(npts, (c + 1) * step)):
            x, y = points[0, p], points[1, p]
            j0 = A[0, 0] * x + A[0, 1] * y + b[0]
            j1 = A[1, 0] * x + A[1, 1] * y + b[1]
            if not (0.0 <= j0 <= n0 - 1 and 0.0 <= j1 <= n1 - 1):
                continue
            f0, f1 = int(np.floor(j0)), int(np.floor(j1))
            _weights(j0 - f0, order, w0)
            _weights(j1 - f1, order, w1)
            v = 0.0
            for a in range(k):
                i0 = _mirror(f0 + first + a, n0)
                for bb in range(k):
                    v += w0[a] * w1[bb] * coeffs[i0, _mirror(f1 + first + bb, n1)]
            ib = int((v - lo) * scale)
            ib = min(max(ib, 0), bins - 1)
            hist[c, fixed_bins[p] * bins + ib] += 1
    return hist.sum(axis=0)


def _entropy(counts: np.ndarray) -> float:
    c = counts[counts > 0].astype(float)
    n = c.sum()
    return float(np.log(n) - np.dot(c, np.log(c)) / n)


def make(mi, matrix: np.ndarray):
    """A function of no arguments computing ``mi(matrix)`` with the fused kernel.

    Checked once against liegeo's value: the two agree to 1e-4 nats (a few
    interpolated values may land in the neighbouring bin, since the kernel
    sums in float64 where map_coordinates' output is float32).
    """
    d = mi.ndim
    mv = mi.moving
    scale = 1.0 / np.asarray(mv.spacing, dtype=float)
    centre = (np.asarray(mv.shape) - 1) / 2
    A = np.ascontiguousarray(matrix[:d, :d] * scale[:, None])
    b = matrix[:d, d] * scale + centre
    points = np.ascontiguousarray(mi.points)
    lo, hi = mi.moving_range
    kernel = _joint_3d if d == 3 else _joint_2d
    coeffs = np.ascontiguousarray(mi._coeffs)
    fixed_bins = np.ascontiguousarray(mi.fixed_bins)

    def run() -> float:
        joint = kernel(coeffs, points, fixed_bins, A, b, mi.order, lo, mi.bins / (hi - lo),
                       mi.bins).reshape(mi.bins, mi.bins)
        return _entropy(joint.sum(axis=1)) + _entropy(joint.sum(axis=0)) - _entropy(joint)

    got, want = run(), mi(matrix)
    # 1e-4 nats: see the docstring (bin flips of float32 vs float64 interpolation).
    if abs(got - want) > 1e-4:
        raise AssertionError(f"fused kernel MI {got} differs from liegeo's {want}")
    return run
