"""A compiled fused warp + interpolate + histogram kernel for :class:`MutualInformation`.

The readable reference is the numpy path of
:meth:`liegeo.mutual_information.MutualInformation.joint`: a matrix product
for the moving voxel indices ``j``, :func:`scipy.ndimage.map_coordinates`
for the values, :func:`~liegeo.mutual_information.bin_index` and one
``bincount``. It allocates several arrays of size N per call. On a dense
3-D volume that is 1.1–2.2× *slower* than SimpleITK's Mattes MI (see
``docs/PERFORMANCE.md``); a compiled kernel is kept only if it buys
≥ 2×, keeping the numpy path as the reference it is tested against
(``tests/test_fused_mi.py``). This module is that kernel.

Two loops over the sampled fixed points of a slab: the first finds each
point's moving value (steps 1–3), the second counts them (step 4); between
them only a float32 value and a flag per point are kept:

1. ``j = A p + b`` (the fixed→moving matrix in voxel units, as
   :func:`liegeo.warp.moving_indices`);
2. skip the point unless ``0 ≤ j ≤ shape − 1`` on every axis (up to
   :data:`liegeo.warp.EDGE_TOL`, then clamped into the grid), and — when the
   moving image has a ``valid`` mask — unless its nearest moving voxel
   (``rint(j)``) is valid (as ``MutualInformation._moving_indices``);
3. interpolate the spline coefficients: linear, or cubic B-spline with mirror
   boundaries — what ``map_coordinates(order, mode="mirror", prefilter=False)``
   computes — summed in float64 and rounded to float32 like
   ``map_coordinates``' float32 output. A sample whose taps all lie inside the
   grid (nearly all) takes a branch with no reflection and its weights in
   registers (1.3× faster cubic, 1.6× linear in 3-D than the general one),
   the cubic one compiled apart with one accumulator per tap of the last axis
   (:func:`_cubic_3d`, 1.5× faster again in 3-D, 1.1× in 2-D);
4. bin in float32 arithmetic exactly as ``bin_index`` does on that float32
   array (``(v − lo) · scale``, truncated, clipped) and count.

The two paths therefore agree except where float64 summation order (the
loops may reorder and fuse the taps' sums, :data:`FASTMATH`) moves a value
across a float32 rounding step that sits on a bin edge, or ``j`` lands
within rounding of the edge of the moving grid (BLAS versus scalar
arithmetic): a handful of voxels in a million, far below 1e-4 nats of MI.

Each slab's two loops run on one thread and release the GIL (``nogil=True``), so
:class:`~liegeo.mutual_information.MutualInformation` cuts the samples into
slabs of :data:`~liegeo.mutual_information.SLAB_SAMPLES` and runs them on two or more
threads, adding the histograms in slab order: on numba's own threads
(:meth:`FusedKernel.slab_joints`, ``prange`` over the slabs) where its threading layer
allows (:func:`native_ready`), else on liegeo's kept pool of Python threads. Both run the
same compiled loop per slab: the same bits. The pool hands each call to a sleeping thread
and waits for it to wake twice (~25 µs each on the project's 2-core VM), while numba's
OpenMP threads spin between calls: one finest 3-D evaluation (MNI crop, 3·2¹³ cubic Parzen
samples) 0.51 → 0.44 ms, a 2-D one (CT slice, 2¹⁴) 0.24 → 0.18 ms (an earlier
measurement, with a slower kernel and 2¹⁵ samples, had found ``prange`` no faster: 2.6
ms against 2.1–2.3 ms). Within a call the samples' values are computed first, shared out
over the threads whatever the slabs (a value is its own sample's), then the slabs are
counted: a single slab's values (a coarse level's 2¹³ samples) use both cores too, and
fewer slabs than threads are counted in runs of fixed bins (:func:`count_tasks`; a sample
adds only to its fixed bin's row, so each bin still adds its samples in their order: the
same bits; the MNI crop's coarse call 0.113 → 0.098 ms). The
pool stays for what numba may not run: its workqueue layer aborts on launches from two
threads at once, and a process forked after GNU OpenMP started is terminated on its first
launch. The compiled code is cached (``cache=True``) in ``__pycache__``, so the JIT cost
(a few seconds) is paid once per machine, not once per session.

The first loop also resamples a whole image on another grid: :func:`resample`
(``liegeo register``'s ``moving_resampled``), :func:`liegeo.warp.warp`'s array
computed in slabs of fixed rows on the process's threads.

numba is imported only when this module is, i.e. on the first fast call.
"""

from __future__ import annotations

import functools
import os
import threading

import numba
import numpy as np
from numba import njit, prange
from numba.extending import overload
from numpy.typing import ArrayLike, NDArray

from liegeo.image import Image, as_image
from liegeo.parallel import in_parallel, threads
from liegeo.validation import check_matrix, check_order, check_same_ndim
from liegeo.warp import EDGE_TOL, spline_coefficients


@njit(inline="always", cache=True)
def _mirror(i, n):
    """Index ``i`` reflected into ``0 … n − 1`` about the edge voxels (scipy's "mirror")."""
    if 0 <= i < n:
        return i
    if n == 1:
        return 0
    period = 2 * (n - 1)
    i = abs(i) % period
    return period - i if i >= n else i


@njit(inline="always", cache=True)
def _linear(t):
    """The two linear interpolation weights at fraction ``t`` ∈ [0, 1)."""
    return (1.0 - t, t)


@njit(inline="always", cache=True)
def _cubic(t):
    """The four cubic B-spline weights at fraction ``t`` ∈ [0, 1)."""
    s = 1.0 - t
    return (s * s * s / 6.0, (3.0 * t * t * t - 6.0 * t * t + 4.0) / 6.0,
            (-3.0 * t * t * t + 3.0 * t * t + 3.0 * t + 1.0) / 6.0, t * t * t / 6.0)


@njit(inline="always", cache=True)
def _weights(t, order, w):
    """Interpolation weights at fraction ``t`` into ``w``: linear (2) or cubic B-spline (4)."""
    if order == 1:
        w[0], w[1] = _linear(t)
    else:
        w[0], w[1], w[2], w[3] = _cubic(t)


@njit(inline="always", cache=True)
def _inside(f, order, n):
    """Whether the taps around ``floor(j) = f`` all lie in ``0 … n − 1`` (no reflection)."""
    start = f if order == 1 else f - 1
    return start >= 0 and start + order < n


@njit(inline="always", cache=True)
def _cubic_2d(c, i, j, w0, w1):
    """``Σ_a Σ_b w0[a] w1[b] c[i + a, j + b]`` over the 4 × 4 taps from ``(i, j)``, summed
    as :func:`_cubic_3d` does: ``Σ_b w1[b] (Σ_a w0[a] c[i + a, j + b])``."""
    r0 = r1 = r2 = r3 = 0.0
    for a in range(4):
        wa = w0[a]
        row = c[i + a]
        r0 += wa * row[j]
        r1 += wa * row[j + 1]
        r2 += wa * row[j + 2]
        r3 += wa * row[j + 3]
    return r0 * w1[0] + r1 * w1[1] + r2 * w1[2] + r3 * w1[3]


@njit(inline="always", cache=True)
def _cubic_3d(c, i, j, k, w0, w1, w2):
    """``Σ w0[a] w1[b] w2[e] c[i + a, j + b, k + e]`` over the 4³ taps from ``(i, j, k)``.

    Summed as ``Σ_e w2[e] (Σ_a Σ_b w0[a] w1[b] c[i + a, j + b, k + e])``: four
    independent accumulators, one per tap of the last (contiguous) axis, so the 64
    multiply-adds run as four chains instead of waiting on each row's and plane's sum
    (scalar code still: numba leaves LLVM's SLP vectoriser off, and turned on it
    changed values). MNI crop, 3·2¹³ samples, one thread: 0.94–0.98 ms → 0.88–0.89 ms
    against summing each row first, 0.64–0.65 ms with :func:`_cubic_values_3d`'s
    constant order; the same values to the bit on the MNI crop and a CT slice.
    """
    r0 = r1 = r2 = r3 = 0.0
    for a in range(4):
        for b in range(4):
            wab = w0[a] * w1[b]
            row = c[i + a, j + b]
            r0 += wab * row[k]
            r1 += wab * row[k + 1]
            r2 += wab * row[k + 2]
            r3 += wab * row[k + 3]
    return r0 * w2[0] + r1 * w2[1] + r2 * w2[2] + r3 * w2[3]


@njit(inline="always", cache=True)
def _interior_2d(c, i, j, w0, w1):
    """``Σ w0[a] Σ w1[b] c[i + a, j + b]``: taps from ``(i, j)``, weights as tuples."""
    v = 0.0
    for a in range(len(w0)):
        line = 0.0
        for b in range(len(w1)):
            line += w1[b] * c[i + a, j + b]
        v += w0[a] * line
    return v


@njit(inline="always", cache=True)
def _interior_3d(c, i, j, k, w0, w1, w2):
    """``Σ w0[a] Σ w1[b] Σ w2[e] c[i + a, j + b, k + e]``: taps from ``(i, j, k)``."""
    v = 0.0
    for a in range(len(w0)):
        plane = 0.0
        for b in range(len(w1)):
            line = 0.0
            for e in range(len(w2)):
                line += w2[e] * c[i + a, j + b, k + e]
            plane += w1[b] * line
        v += w0[a] * plane
    return v


@njit(inline="always", cache=True)
def _support(j, order, n, w, idx):
    """Weights ``w`` and mirrored voxel indices ``idx`` of the ``order + 1`` taps around ``j``.

    The cubic support starts one voxel before ``floor(j)``, the linear one at it.
    """
    f = int(np.floor(j))
    _weights(j - f, order, w)
    start = f if order == 1 else f - 1
    if start >= 0 and start + order < n:       # interior: no reflection needed
        for a in range(order + 1):
            idx[a] = start + a
    else:
        for a in range(order + 1):
            idx[a] = _mirror(start + a, n)


@njit(inline="always", cache=True)
def _sum_2d(coeffs, w0, w1, i0, i1, k):
    """``Σ w0[a] w1[c] coeffs[i0[a], i1[c]]`` over the ``k × k`` taps, in float64."""
    v = 0.0
    for a in range(k):
        for c in range(k):
            v += w0[a] * w1[c] * coeffs[i0[a], i1[c]]
    return v


@njit(inline="always", cache=True)
def _sum_3d(coeffs, w0, w1, w2, i0, i1, i2, k):
    """``Σ w0[a] w1[c] w2[e] coeffs[i0[a], i1[c], i2[e]]`` over the ``k³`` taps, in float64."""
    v = 0.0
    for a in range(k):
        for c in range(k):
            w01 = w0[a] * w1[c]
            for e in range(k):
                v += w01 * w2[e] * coeffs[i0[a], i1[c], i2[e]]
    return v


@njit(inline="always", cache=True)
def _clamp(j, n):
    """``j`` clamped to ``[0, n − 1]`` (as ``np.clip`` in :func:`liegeo.warp.moving_indices`)."""
    return min(max(j, 0.0), n - 1.0)


@njit(inline="always", cache=True)
def _bin(v, lo, scale, bins):
    """``bin_index`` of one value, in the same float32 arithmetic as on map_coordinates' output."""
    x = (np.float32(v) - lo) * scale          # float32 − float32, × float32: as numpy does
    if not x >= 0:                            # also catches NaN, which numpy's cast sends to 0
        return 0
    if x >= bins:
        return bins - 1
    return min(int(x), bins - 1)


@njit(inline="always", cache=True)
def _count(hist, row, v, lo, scale, bins, parzen):
    """Add one sample of moving value ``v`` to row ``row`` of the flat joint histogram.

    Plain: 1 to its bin (:func:`_bin`). Parzen: the cubic B-spline window
    ``β³(x − k − ½)`` at the bin coordinate ``x = (v − lo)·scale`` to the
    four bins ``k`` it reaches, those beyond either end added to the end bin
    (as ``parzen_weights`` does).
    """
    if not parzen:
        hist[row * bins + _bin(v, lo, scale, bins)] += 1.0
        return
    x = (np.float64(np.float32(v)) - lo) * scale
    if not x >= -2.0:                         # all four taps below bin 0 (also NaN)
        x = -2.0
    elif x > bins + 2.0:                      # all four above the last bin
        x = bins + 2.0
    u = x - 0.5
    f = int(np.floor(u))
    w = _cubic(u - f)
    for a in range(4):
        k = min(max(f - 1 + a, 0), bins - 1)
        hist[row * bins + k] += w[a]


#: LLVM's fast-math flags for the compiled loops: contract (fused multiply-add),
#: reassoc, nsz, arcp — the taps' float64 sums may be reordered, which moves a
#: value by ~1e-16 relative, far inside the float32 rounding that follows.
#: NaN and infinity keep their meaning (no ``nnan``/``ninf``): ``_bin`` and
#: ``_count`` test for NaN. One call of 2¹⁵ cubic Parzen samples in 3-D on one
#: thread (MNI crop, warm loop, median of 200): one fused loop 3.2–3.5 ms; the
#: values and the counting in two loops 2.9 ms; two loops with these flags
#: 2.2–2.5 ms. A whole MI call on two threads: 1.72 → 1.23 ms (linear, 2¹²
#: samples: 0.30 → 0.17 ms).
FASTMATH = {"contract", "reassoc", "nsz", "arcp"}


@njit(inline="always", cache=True)
def _values_2d_loop(coeffs, valid, use_valid, points, A, b, order, tol, values, inside):
    """Interpolated moving values at ``A p + b`` into ``values``; ``inside[p]`` whether counted.

    Inlined into the compiled loops :func:`_values_2d` and :func:`_cubic_values_2d`.
    """
    n0, n1 = coeffs.shape
    a00, a01, a10, a11, b0, b1 = A[0, 0], A[0, 1], A[1, 0], A[1, 1], b[0], b[1]
    w0, w1 = np.empty(4), np.empty(4)
    i0, i1 = np.empty(4, np.intp), np.empty(4, np.intp)
    for p in range(points.shape[1]):
        x, y = points[0, p], points[1, p]
        j0, j1 = a00 * x + a01 * y + b0, a10 * x + a11 * y + b1
        inside[p] = False
        if not (-tol <= j0 <= n0 - 1 + tol and -tol <= j1 <= n1 - 1 + tol):
            continue
        j0, j1 = _clamp(j0, n0), _clamp(j1, n1)
        if use_valid and not valid[int(np.rint(j0)), int(np.rint(j1))]:
            continue
        f0, f1 = int(np.floor(j0)), int(np.floor(j1))
        # weights as tuples, the tap counts constant per branch: LLVM unrolls the loops
        if not (_inside(f0, order, n0) and _inside(f1, order, n1)):
            _support(j0, order, n0, w0, i0)              # near an edge: mirrored taps
            _support(j1, order, n1, w1, i1)
            values[p] = _sum_2d(coeffs, w0, w1, i0, i1, order + 1)
        elif order == 3:
            values[p] = _cubic_2d(coeffs, f0 - 1, f1 - 1, _cubic(j0 - f0), _cubic(j1 - f1))
        else:
            values[p] = _interior_2d(coeffs, f0, f1, _linear(j0 - f0), _linear(j1 - f1))
        inside[p] = True


@njit(inline="always", cache=True)
def _values_3d_loop(coeffs, valid, use_valid, points, A, b, order, tol, values, inside):
    """:func:`_values_2d_loop` in 3-D."""
    n0, n1, n2 = coeffs.shape
    a00, a01, a02, a10, a11, a12 = A[0, 0], A[0, 1], A[0, 2], A[1, 0], A[1, 1], A[1, 2]
    a20, a21, a22, b0, b1, b2 = A[2, 0], A[2, 1], A[2, 2], b[0], b[1], b[2]
    w0, w1, w2 = np.empty(4), np.empty(4), np.empty(4)
    i0, i1, i2 = np.empty(4, np.intp), np.empty(4, np.intp), np.empty(4, np.intp)
    for p in range(points.shape[1]):
        x, y, z = points[0, p], points[1, p], points[2, p]
        j0 = a00 * x + a01 * y + a02 * z + b0
        j1 = a10 * x + a11 * y + a12 * z + b1
        j2 = a20 * x + a21 * y + a22 * z + b2
        inside[p] = False
        if not (-tol <= j0 <= n0 - 1 + tol and -tol <= j1 <= n1 - 1 + tol
                and -tol <= j2 <= n2 - 1 + tol):
            continue
        j0, j1, j2 = _clamp(j0, n0), _clamp(j1, n1), _clamp(j2, n2)
        if use_valid and not valid[int(np.rint(j0)), int(np.rint(j1)), int(np.rint(j2))]:
            continue
        f0, f1, f2 = int(np.floor(j0)), int(np.floor(j1)), int(np.floor(j2))
        if not (_inside(f0, order, n0) and _inside(f1, order, n1) and _inside(f2, order, n2)):
            _support(j0, order, n0, w0, i0)              # near an edge: mirrored taps
            _support(j1, order, n1, w1, i1)
            _support(j2, order, n2, w2, i2)
            values[p] = _sum_3d(coeffs, w0, w1, w2, i0, i1, i2, order + 1)
        elif order == 3:
            values[p] = _cubic_3d(coeffs, f0 - 1, f1 - 1, f2 - 1,
                                  _cubic(j0 - f0), _cubic(j1 - f1), _cubic(j2 - f2))
        else:
            values[p] = _interior_3d(coeffs, f0, f1, f2,
                                     _linear(j0 - f0), _linear(j1 - f1), _linear(j2 - f2))
        inside[p] = True


@njit(cache=True, nogil=True, fastmath=FASTMATH)
def _cubic_values_2d(coeffs, valid, use_valid, points, A, b, tol, values, inside):
    """:func:`_values_2d_loop`, cubic."""
    _values_2d_loop(coeffs, valid, use_valid, points, A, b, 3, tol, values, inside)


@njit(cache=True, nogil=True, fastmath=FASTMATH)
def _cubic_values_3d(coeffs, valid, use_valid, points, A, b, tol, values, inside):
    """:func:`_values_3d_loop`, cubic."""
    _values_3d_loop(coeffs, valid, use_valid, points, A, b, 3, tol, values, inside)


@njit(cache=True, nogil=True, fastmath=FASTMATH)
def _values_2d(coeffs, valid, use_valid, points, A, b, order, tol, values, inside):
    """:func:`_values_2d_loop`: cubic compiled with the order a constant, linear not.

    The cubic loop with the order a constant carries only its own code (3-D, MNI crop,
    3·2¹³ samples, one thread: 0.64–0.65 ms against 0.88–0.89 ms with the order an
    argument); the linear loop with its order a constant was *slower* (a CT slice,
    0.34 ms against 0.14 ms), so it keeps the order as an argument.
    """
    if order == 3:
        _cubic_values_2d(coeffs, valid, use_valid, points, A, b, tol, values, inside)
    else:
        _values_2d_loop(coeffs, valid, use_valid, points, A, b, order, tol, values, inside)


@njit(cache=True, nogil=True, fastmath=FASTMATH)
def _values_3d(coeffs, valid, use_valid, points, A, b, order, tol, values, inside):
    """:func:`_values_2d` in 3-D."""
    if order == 3:
        _cubic_values_3d(coeffs, valid, use_valid, points, A, b, tol, values, inside)
    else:
        _values_3d_loop(coeffs, valid, use_valid, points, A, b, order, tol, values, inside)


@njit(cache=True, nogil=True, fastmath=FASTMATH)
def _histogram(values, inside, fixed_bins, lo, scale, bins, parzen):
    """The flat joint histogram of the samples ``inside``: fixed bin × moving value."""
    hist = np.zeros(bins * bins)
    _count_rows(values, inside, fixed_bins, lo, scale, bins, parzen, 0, bins, hist)
    return hist


@njit(cache=True, nogil=True, fastmath=FASTMATH)
def _count_rows(values, inside, fixed_bins, lo, scale, bins, parzen, first, stop, hist):
    """Add the samples ``inside`` whose fixed bin is ``first … stop − 1`` to those rows of
    the flat ``hist`` (zeros there): each bin's sum in sample order, as in the whole count.
    Compiled on its own with :data:`FASTMATH` (not inlined): a caller compiled with other
    flags, as the ``prange`` loop of :func:`_slabs`, then gets the same bits."""
    for p in range(values.shape[0]):
        if inside[p] and first <= fixed_bins[p] < stop:
            _count(hist, fixed_bins[p], values[p], lo, scale, bins, parzen)


@njit(cache=True, nogil=True, fastmath=FASTMATH)
def _joints_2d(coeffs, valid, use_valid, points, As, bs, order, tol, fixed_bins, lo, scale,
               bins, parzen):
    """Flat joint histograms ``(m, bins²)`` of ``m`` transforms (``As (m, 2, 2)``,
    ``bs (m, 2)``): :func:`_values_2d` and :func:`_histogram`'s counting per transform,
    one call for all (a coarse grid of candidates: no Python per candidate)."""
    n = points.shape[1]
    hist = np.zeros((As.shape[0], bins * bins))
    values, inside = np.empty(n, np.float32), np.empty(n, np.bool_)
    for c in range(As.shape[0]):
        _values_2d(coeffs, valid, use_valid, points, As[c], bs[c], order, tol, values, inside)
        row = hist[c]
        for p in range(n):
            if inside[p]:
                _count(row, fixed_bins[p], values[p], lo, scale, bins, parzen)
    return hist


@njit(cache=True, nogil=True, fastmath=FASTMATH)
def _joints_3d(coeffs, valid, use_valid, points, As, bs, order, tol, fixed_bins, lo, scale,
               bins, parzen):
    """:func:`_joints_2d` in 3-D."""
    n = points.shape[1]
    hist = np.zeros((As.shape[0], bins * bins))
    values, inside = np.empty(n, np.float32), np.empty(n, np.bool_)
    for c in range(As.shape[0]):
        _values_3d(coeffs, valid, use_valid, points, As[c], bs[c], order, tol, values, inside)
        row = hist[c]
        for p in range(n):
            if inside[p]:
                _count(row, fixed_bins[p], values[p], lo, scale, bins, parzen)
    return hist


def _values_nd(coeffs, valid, use_valid, points, A, b, order, tol, values, inside):
    """:func:`_values_2d` or :func:`_values_3d`, chosen by ``coeffs.ndim`` when compiled."""
    raise NotImplementedError("compiled code only")


def _joints_nd(coeffs, valid, use_valid, points, As, bs, order, tol, fixed_bins, lo, scale,
               bins, parzen):
    """:func:`_joints_2d` or :func:`_joints_3d`, chosen by ``coeffs.ndim`` when compiled."""
    raise NotImplementedError("compiled code only")


@overload(_values_nd)
def _values_nd_typed(coeffs, valid, use_valid, points, A, b, order, tol, values, inside):
    loop = _values_3d if coeffs.ndim == 3 else _values_2d

    def run(coeffs, valid, use_valid, points, A, b, order, tol, values, inside):
        loop(coeffs, valid, use_valid, points, A, b, order, tol, values, inside)
    return run


@overload(_joints_nd)
def _joints_nd_typed(coeffs, valid, use_valid, points, As, bs, order, tol, fixed_bins, lo, scale,
                     bins, parzen):
    joints = _joints_3d if coeffs.ndim == 3 else _joints_2d

    def run(coeffs, valid, use_valid, points, As, bs, order, tol, fixed_bins, lo, scale, bins,
            parzen):
        return joints(coeffs, valid, use_valid, points, As, bs, order, tol, fixed_bins, lo,
                      scale, bins, parzen)
    return run


@njit(cache=True, nogil=True, parallel=True)
def _slabs(coeffs, valid, use_valid, points, A, b, order, tol, fixed_bins, lo, scale, bins,
           parzen, chunks, edges, rows, hists):
    """``hists[s]``: the flat joint histogram of the samples ``edges[s] … edges[s+1] − 1``,
    on numba's threads: first every sample's value, ``prange`` over the ``chunks`` of
    samples (each value is its own sample's: any cut gives the same numbers), then the
    counting, ``prange`` over the tasks ``rows[t] = (s, first, stop)``: slab ``s``'s
    samples of fixed bins ``first … stop − 1`` (:func:`count_tasks`) — the numbers one
    pool task per slab computes, since each bin still adds its samples in their order."""
    n = points.shape[1]
    values, inside = np.empty(n, np.float32), np.empty(n, np.bool_)
    for c in prange(chunks.size - 1):
        a, z = chunks[c], chunks[c + 1]
        _values_nd(coeffs, valid, use_valid, points[:, a:z], A, b, order, tol, values[a:z],
                   inside[a:z])
    for t in prange(rows.shape[0]):
        s, first, stop = rows[t, 0], rows[t, 1], rows[t, 2]
        a, z = edges[s], edges[s + 1]
        _count_rows(values[a:z], inside[a:z], fixed_bins[a:z], lo, scale, bins, parzen,
                    first, stop, hists[s])


@njit(cache=True, nogil=True, parallel=True)
def _split_joints(coeffs, valid, use_valid, points, As, bs, order, tol, fixed_bins, lo, scale,
                  bins, parzen, chunks):
    """:func:`_joints_2d`/:func:`_joints_3d` of the candidates ``chunks[c] … chunks[c+1] −
    1``, ``prange`` over the chunks: each candidate's histogram is its own (the same
    numbers)."""
    hist = np.empty((As.shape[0], bins * bins))
    for c in prange(chunks.size - 1):
        a, z = chunks[c], chunks[c + 1]
        hist[a:z] = _joints_nd(coeffs, valid, use_valid, points, As[a:z], bs[a:z], order, tol,
                               fixed_bins, lo, scale, bins, parzen)
    return hist


#: numba's threading layers whose loops may be launched from several Python threads at
#: once (numba's documentation: the workqueue layer may not).
THREADSAFE_LAYERS = ("omp", "tbb")

_NATIVE_LOCK = threading.Lock()
#: The process whose first launch chose numba's threading layer, and that layer.
_native: dict = {"pid": None, "layer": None}


def native_ready() -> bool:
    """Whether numba's own threads may run the slabs here: its threading layer is one of
    :data:`THREADSAFE_LAYERS` (or not chosen yet) and it was started in this process.

    A process forked after GNU OpenMP started cannot use it (numba terminates the child
    on its first launch: "fork() called from a process already using GNU OpenMP"), so a
    forked child of a process that registered uses liegeo's thread pool instead.
    """
    pid = _native["pid"]
    return pid is None or (pid == os.getpid() and _native["layer"] in THREADSAFE_LAYERS)


@functools.lru_cache(maxsize=64)
def _cuts(n: int, count: int) -> NDArray[np.int64]:
    """``0 = c₀ ≤ c₁ ≤ … ≤ c_count = n``: ``n`` items cut into ``count`` near-equal runs
    (kept per ``(n, count)``: ``np.linspace`` took ~10 µs a call, per evaluation)."""
    cuts = (np.arange(count + 1, dtype=np.int64) * n) // count
    cuts.flags.writeable = False
    return cuts


def count_tasks(fixed_bins: NDArray[np.intp], edges: NDArray[np.int64], bins: int,
                count: int) -> NDArray[np.int64]:
    """The counting tasks of :meth:`FusedKernel.slab_joints`, ``(t, 3)`` rows ``(slab, first
    fixed bin, stop)``: one per slab when there are at least ``count`` slabs, else each slab
    cut into ``ceil(count / slabs)`` runs of fixed bins holding about equal numbers of its
    samples. Any cut gives the same histograms.

    Example
    -------
    >>> count_tasks(np.array([0, 0, 1, 2, 3, 3]), np.array([0, 6]), 4, 2).tolist()
    [[0, 0, 2], [0, 2, 4]]
    """
    slabs = edges.size - 1
    parts = max(1, -(-count // slabs))
    rows = []
    for s in range(slabs):
        cum = np.bincount(fixed_bins[edges[s]:edges[s + 1]], minlength=bins).cumsum()
        cut = np.searchsorted(cum, cum[-1] * np.arange(1, parts) / parts) + 1
        stops = np.unique(np.concatenate([np.minimum(cut, bins), [bins]]))
        rows += [(s, a, z) for a, z in zip(np.concatenate([[0], stops[:-1]]), stops,
                                            strict=True)]
    return np.array(rows, np.int64)


def _launch(kernel, args: tuple, count: int):
    """``kernel(*args)`` on ``count`` of numba's threads; the first launch of the process
    under a lock (it chooses and starts the threading layer, which is then recorded)."""
    numba.set_num_threads(min(count, numba.config.NUMBA_NUM_THREADS))
    if _native["pid"] == os.getpid():
        return kernel(*args)
    with _NATIVE_LOCK:
        result = kernel(*args)
        _native["layer"], _native["pid"] = numba.threading_layer(), os.getpid()
    return result


class FusedKernel:
    """The fused kernel bound to one moving image and one histogram: what does not change
    between calls is converted once.

    Parameters
    ----------
    coeffs : ndarray of float32, the moving image's shape
        Interpolation coefficients (:func:`liegeo.warp.spline_coefficients`).
    spacing : sequence of float
        The moving image's voxel spacing (mm).
    valid : ndarray of bool or None
        The moving image's valid mask; a sample whose nearest moving voxel is
        invalid is left out.
    order : {1, 3}
    moving_range : (lo, hi)
        The moving image's intensity range, binned into ``bins`` equal bins.
    bins : int
    parzen : bool
        Spread each sample over the moving bins with the cubic B-spline
        window (:func:`liegeo.mutual_information.parzen_weights`) instead of
        counting it in one bin.
    """

    def __init__(self, coeffs: NDArray[np.float32], spacing, valid: NDArray | None, order: int,
                 moving_range: tuple[float, float], bins: int, parzen: bool):
        d = coeffs.ndim
        self.coeffs, self.order = coeffs, int(order)
        self.bins, self.parzen = int(bins), bool(parzen)
        self._scale = 1.0 / np.asarray(spacing, dtype=float)
        self._centre = (np.asarray(coeffs.shape) - 1) / 2
        self._use_valid = valid is not None
        self._valid = (np.ascontiguousarray(valid, dtype=np.bool_) if valid is not None
                       else np.ones((1,) * d, np.bool_))        # a stand-in, never read
        lo, hi = moving_range
        self._lo, self._bin_scale = np.float32(lo), np.float32(bins / (hi - lo))
        self._values = _values_3d if d == 3 else _values_2d

    def voxel_map(self, matrix: NDArray) -> tuple[NDArray, NDArray]:
        """``(A, b)`` with ``j = A p + b``: fixed mm → moving voxel indices.

        ``matrix`` is the fixed→moving homogeneous transform ``(d+1, d+1)`` in mm
        (already checked finite).
        """
        return _voxel_map(matrix, self._scale, self._centre)

    def joint(self, points: NDArray[np.float64], fixed_bins: NDArray[np.intp],
              voxels: tuple[NDArray, NDArray]) -> NDArray:
        """Joint histogram ``(bins, bins)`` of fixed bins and the warped moving image's bins.

        Parameters
        ----------
        points : ndarray, shape ``(d, N)``
            Physical coordinates (mm) of the sampled fixed voxels.
        fixed_bins : ndarray of int, shape ``(N,)``
            Their fixed-image bins.
        voxels : (ndarray ``(d, d)``, ndarray ``(d,)``)
            :meth:`voxel_map` of the fixed→moving transform.

        Returns
        -------
        ndarray, shape ``(bins, bins)``
            int64 counts over the samples that map inside (all zero for zero
            overlap); with ``parzen``, float64 window weights (each sample adds 1).
        """
        bins, n = self.bins, points.shape[1]
        values, inside = np.empty(n, np.float32), np.empty(n, np.bool_)
        self._values(self.coeffs, self._valid, self._use_valid, points, voxels[0], voxels[1],
                     self.order, EDGE_TOL, values, inside)
        hist = _histogram(values, inside, fixed_bins, self._lo, self._bin_scale, bins,
                          self.parzen).reshape(bins, bins)
        return hist if self.parzen else hist.astype(np.int64)   # whole counts: exact

    def slab_joints(self, points: NDArray[np.float64], fixed_bins: NDArray[np.intp],
                    edges: NDArray[np.int64], rows: NDArray[np.int64],
                    voxels: tuple[NDArray, NDArray], count: int) -> NDArray[np.float64]:
        """Flat joint histograms ``(m, bins²)`` of the ``m`` slabs ``edges[s] … edges[s+1]
        − 1`` of the samples, each the same numbers as :meth:`joint` of that slab (float64),
        computed by one compiled loop on ``count`` of numba's threads (call only where
        :func:`native_ready`); ``rows``: its counting tasks, :func:`count_tasks` of the
        samples for ``count`` (fewer slabs than threads are counted in runs of rows).

        Handing slabs to liegeo's thread pool costs a sleeping thread's wake-up twice per
        call (~25 µs each on the project's VM); numba's OpenMP threads spin between calls.
        """
        bins = self.bins
        hists = np.zeros((edges.size - 1, bins * bins))
        chunks = _cuts(points.shape[1], count)
        _launch(_slabs, (self.coeffs, self._valid, self._use_valid, points, voxels[0],
                         voxels[1], self.order, EDGE_TOL, fixed_bins, self._lo,
                         self._bin_scale, bins, self.parzen, chunks, edges, rows, hists), count)
        return hists

    def joints(self, points: NDArray[np.float64], fixed_bins: NDArray[np.intp],
               matrices: NDArray[np.float64]) -> NDArray[np.float64]:
        """Joint histograms ``(m, bins, bins)`` of ``m`` fixed→moving matrices
        ``(m, d+1, d+1)`` (mm, checked finite) in one compiled call, the candidates shared
        out over numba's threads where :func:`native_ready` (each one's numbers its own).

        Each is :meth:`joint`'s histogram of that matrix (float64; whole counts unless
        ``parzen``): a grid of candidates costs its samples' work, not a Python call each.
        """
        d = self.coeffs.ndim
        As = np.ascontiguousarray(matrices[:, :d, :d] * self._scale[None, :, None])
        bs = np.ascontiguousarray(matrices[:, :d, d] * self._scale + self._centre)
        args = (self.coeffs, self._valid, self._use_valid, np.ascontiguousarray(points), As, bs,
                self.order, EDGE_TOL, fixed_bins, self._lo, self._bin_scale, self.bins,
                self.parzen)
        count = min(threads(), len(As))
        if count < 2 or not native_ready():
            hist = (_joints_3d if d == 3 else _joints_2d)(*args)
        else:
            chunks = _cuts(len(As), count)
            hist = _launch(_split_joints, args + (chunks,), count)
        return hist.reshape(-1, self.bins, self.bins)


def _voxel_map(matrix: NDArray, scale: NDArray, centre: NDArray) -> tuple[NDArray, NDArray]:
    """``(A, b)`` with ``j = A p + b``: fixed mm → moving voxel indices of a moving grid of
    ``1 / spacing = scale`` and centre index ``centre`` (as :func:`liegeo.warp.moving_indices`)."""
    d = len(scale)
    return (np.ascontiguousarray(matrix[:d, :d] * scale[:, None]),
            np.ascontiguousarray(matrix[:d, d] * scale + centre))


#: Fixed voxels per slab of :func:`resample` (whole rows along axis 0, at least one row):
#: each slab's points take ``8·d`` bytes a voxel while it runs (a 27 M-voxel grid's would
#: be 650 MB at once), and a 1 M-voxel volume gives a dozen slabs or more to share
#: between the threads.
RESAMPLE_SLAB_VOXELS = 2 ** 16


def resample(image: Image, matrix: ArrayLike, reference: Image, order: int = 1,
             coefficients: NDArray | None = None, fill: float | None = None
             ) -> tuple[NDArray[np.float32], NDArray[np.bool_]]:
    """``image ∘ matrix`` on ``reference``'s grid: :func:`liegeo.warp.warp`'s array, compiled
    and on the process's threads.

    The fixed grid is cut into slabs of whole rows along axis 0 (about
    :data:`RESAMPLE_SLAB_VOXELS` voxels each; only one slab's points per thread
    exist at a time); each slab is one GIL-free call of the kernel's values loop,
    the slabs dealt in turn to :func:`liegeo.parallel.threads` threads. A voxel's
    value does not depend on the slabs or the threads.

    Parameters
    ----------
    image : Image
        The moving image.
    matrix : array_like, shape ``(d+1, d+1)``
        Fixed→moving homogeneous transform of centred coordinates (mm), as
        :func:`liegeo.warp.warp`.
    reference : Image
        The grid to resample on (the fixed image): same dimension ``d`` (2 or 3),
        any shape and spacing. Only its grid is read.
    order : {1, 3}
        Linear or cubic B-spline interpolation.
    coefficients : ndarray, shape ``image.shape``, optional
        ``spline_coefficients(image.interpolation_array(), order)`` when already at
        hand (e.g. :attr:`liegeo.mutual_information.MutualInformation.coefficients`);
        default: computed here.
    fill : float, optional
        Value at outside voxels (default: the image's minimum, as :func:`~liegeo.warp.warp`).

    Returns
    -------
    values : ndarray of float32, shape ``reference.shape``
        ``map_coordinates(coefficients, j, order, mode="mirror", prefilter=False)`` at
        the moving voxel indices ``j`` of every inside voxel, ``fill`` elsewhere: the
        array of ``warp(image, matrix, order, reference=reference)`` (interpolated also
        where ``image.valid`` is False), up to float64 summation order (a value may
        differ by a float32 rounding step, ~1e-7 relative).
    inside : ndarray of bool, shape ``reference.shape``
        ``True`` where ``matrix x`` lies inside the moving grid (up to
        :data:`~liegeo.warp.EDGE_TOL`); unlike ``warp``'s mask, ``image.valid`` is not
        applied.
    """
    order = check_order(order)
    image, reference = as_image(image), as_image(reference)
    d = check_same_ndim(reference, image)
    A, b = _voxel_map(check_matrix(matrix, d), 1.0 / np.asarray(image.spacing, dtype=float),
                      (np.asarray(image.shape) - 1) / 2)
    if coefficients is None:
        coefficients = spline_coefficients(image.interpolation_array(), order)
    elif np.shape(coefficients) != image.shape:
        raise ValueError(f"coefficients have shape {np.shape(coefficients)}, the image "
                         f"{image.shape}")
    coeffs = np.ascontiguousarray(coefficients, dtype=np.float32)   # one compiled signature
    values_loop = _values_3d if d == 3 else _values_2d
    no_mask = np.ones((1,) * d, np.bool_)                           # a stand-in, never read
    shape, spacing = reference.shape, reference.spacing
    values = np.full(shape, image.array.min() if fill is None else fill, np.float32)
    inside = np.empty(shape, np.bool_)
    flat_values, flat_inside = values.reshape(-1), inside.reshape(-1)
    row = int(np.prod(shape[1:]))
    rows = max(1, RESAMPLE_SLAB_VOXELS // row)
    slabs = [(a, min(a + rows, shape[0])) for a in range(0, shape[0], rows)]

    def run(part):
        for a, z in part:
            values_loop(coeffs, no_mask, False, _row_points(shape, spacing, a, z), A, b, order,
                        EDGE_TOL, flat_values[a * row:z * row], flat_inside[a * row:z * row])

    n = min(threads(), len(slabs))
    # slab k to task k mod n: an end of the grid that maps outside (cheap) is not one task's
    in_parallel([lambda part=slabs[k::n]: run(part) for k in range(n)])
    return values, inside


def _row_points(shape, spacing, a: int, z: int) -> NDArray[np.float64]:
    """Physical coordinates (mm) of rows ``a … z − 1`` along axis 0 of a grid, shape
    ``(d, (z − a)·prod(shape[1:]))``: those columns of
    :func:`liegeo.warp.voxel_points` ``(shape, spacing)``, the same numbers."""
    d = len(shape)
    points = np.empty((d, z - a, *shape[1:]))
    for k, n in enumerate(shape):                   # axis k's coordinates, broadcast
        x = ((np.arange(a, z) if k == 0 else np.arange(n)) - (n - 1) / 2) * spacing[k]
        points[k] = x.reshape([-1 if i == k else 1 for i in range(d)])
    return points.reshape(d, -1)


__all__ = ["RESAMPLE_SLAB_VOXELS", "THREADSAFE_LAYERS", "FusedKernel", "count_tasks",
           "native_ready", "resample"]
