"""The cubic B-spline prefilter of :func:`liegeo.warp.spline_coefficients`, compiled (private).

The coefficients are :func:`scipy.ndimage.spline_filter`'s (``order=3``, ``mode="mirror"``,
float32 output) to the bit: the same 1-D passes along axis 0, 1, … in turn, and on each
line scipy's own arithmetic (``ni_splines.c``) in float64 — the gain, the causal sum with
its mirror start ``c₀ + zⁿ⁻¹ cₙ₋₁ + Σ zⁱ (cᵢ + zⁿ⁻¹ cₙ₋₁₋ᵢ)`` over ``1 − z²⁽ⁿ⁻¹⁾``, the
anticausal start and sweep — rounded to float32 after each pass. No ``fastmath``: fused or
reordered sums would not be the same numbers.

scipy filters one line at a time through a buffer: a recursion along the line, each step
waiting for the last. Here up to :data:`BLOCK` lines go through each step together (the
lines along the last axis read side by side, a transposed view), so the steps are vector
operations over the block. The blocks run on :func:`liegeo.parallel.in_parallel`'s
threads, the kernel releasing the GIL (``nogil=True``). Measured on the 128×128×70 MNI
crop (median of 9 alternated calls): 4.7 ms on one thread, 3.3 ms on two, against 27 ms
for ``spline_filter`` (on two threads, blocks of its lines: 17–19 ms). The compiled code
is cached (``cache=True``) in ``__pycache__``.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from liegeo.parallel import in_parallel, threads

#: The cubic B-spline's pole ``√3 − 2``, written as scipy.ndimage writes it.
POLE = -0.267949192431122706472553658494127633

#: Lines filtered together: a float64 work block of ``n × 256`` (256 kB for lines of 128
#: voxels) stays in the core's cache. Measured on one thread, the MNI crop's last axis
#: (16 384 lines of 70): 64 lines 1.8 ms, 256 1.3 ms, 1024 1.3 ms, all at once 2.5 ms.
BLOCK = 256


@njit(cache=True, nogil=True)
def _filter_lines(x, z_n_1):
    """Prefilter in place the lines ``x[a, :, b]`` of a float32 view ``(na, n, nb)`` (any
    strides), the ``nb`` lines of each ``a`` at once: scipy's ``_apply_filter`` with its
    mirror starts, each step over the ``nb`` lines. ``z_n_1 = POLE ** (n − 1)`` (libm's pow,
    as scipy's)."""
    z = POLE
    gain = (1.0 - z) * (1.0 - 1.0 / z)
    na, n, nb = x.shape
    c = np.empty((n, nb))
    for a in range(na):
        for i in range(n):
            for b in range(nb):
                c[i, b] = np.float64(x[a, i, b]) * gain
        for b in range(nb):
            c[0, b] = c[0, b] + z_n_1 * c[n - 1, b]
        z_i = z
        for i in range(1, n - 1):
            for b in range(nb):
                c[0, b] += z_i * (c[i, b] + z_n_1 * c[n - 1 - i, b])
            z_i *= z
        for b in range(nb):
            c[0, b] /= 1 - z_n_1 * z_n_1
        for i in range(1, n):
            for b in range(nb):
                c[i, b] += z * c[i - 1, b]
        for b in range(nb):
            c[n - 1, b] = (z * c[n - 2, b] + c[n - 1, b]) * z / (z * z - 1)
        for i in range(n - 2, -1, -1):
            for b in range(nb):
                c[i, b] = z * (c[i + 1, b] - c[i, b])
        for i in range(n):
            for b in range(nb):
                x[a, i, b] = np.float32(c[i, b])


def prefilter(out: NDArray[np.float32]) -> None:
    """Replace the C-ordered float32 array ``out`` by its cubic B-spline coefficients (mirror
    boundaries), axis by axis; an axis of one voxel is left as it is, as scipy leaves it."""
    for axis, n in enumerate(out.shape):
        if n < 2:
            continue
        # the lines along ``axis`` as x[a, :, b]: (before, n, after), or, for the last axis,
        # the lines side by side (1, n, lines) — views of ``out``, filtered in place
        lines = (out.reshape(-1, n).T[None] if axis == out.ndim - 1
                 else out.reshape(int(np.prod(out.shape[:axis])), n, -1))
        z_n_1 = math.pow(POLE, n - 1)
        in_parallel([functools.partial(_filter_lines, part, z_n_1)
                     for part in _blocks(lines)])


def _blocks(lines: NDArray) -> list[NDArray]:
    """Views of whole lines of ``lines`` ``(na, n, nb)``: ``nb`` cut into blocks of at most
    :data:`BLOCK`, ``na`` into :func:`~liegeo.parallel.threads` parts."""
    na, _, nb = lines.shape
    parts = min(threads(), na)
    a_edges = [na * p // parts for p in range(parts + 1)]
    return [lines[a0:a1, :, b0:b0 + BLOCK]
            for a0, a1 in zip(a_edges[:-1], a_edges[1:], strict=True)
            for b0 in range(0, nb, BLOCK)]
