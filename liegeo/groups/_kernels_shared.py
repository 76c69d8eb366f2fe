"""The numerical helpers every group's kernels share (private): small-matrix
products, the LU solve and determinant, batching, and the numba options.

Nothing here validates its input. The small-matrix kernels of the optimiser's inner loop
are compiled with numba (``_many``: a loop over a batch ``(B, …)`` written as the formula
for one element, so a batch and its elements give the same bits); one such call costs
~1 µs against ~1–10 µs for each numpy call of a chain (docs/PERFORMANCE.md §5). Each
family's kernels live beside its group: :mod:`liegeo.groups._kernels_rotations`,
:mod:`liegeo.groups._kernels_rigid`, :mod:`liegeo.groups._kernels_special_linear`.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

# ------------------------------------------------------------------ helpers
def _swap(a: Array) -> Array:
    """Transpose ``aᵀ`` of the last two axes (a view)."""
    return np.swapaxes(a, -1, -2)


def _eye(n: int) -> Array:
    """The n×n identity, read-only and made once (``np.eye`` costs ~1 µs a call)."""
    eye = _EYES.get(n)
    if eye is None:
        eye = _EYES[n] = np.eye(n)
        eye.flags.writeable = False
    return eye


_EYES: dict[int, Array] = {}


def _fro(a: Array) -> Array:
    """Frobenius norm ``‖a‖_F`` over the last two axes (``add.reduce``: no Python wrapper)."""
    return np.sqrt(np.add.reduce(a * a, axis=(-2, -1)))


def _norm3(v: Array) -> Array:
    """``|v| = hypot(hypot(v₀, v₁), v₂)`` over the last axis: no underflow of the
    squares for vectors as small as 1e-300 (rotation vectors near 0)."""
    return np.hypot(np.hypot(v[..., 0], v[..., 1]), v[..., 2])


def _sinc(h: Array) -> Array:
    """``sinc(h) = sin(h)/h``, 1 at ``h = 0`` (accurate to a few ulp for all h)."""
    return np.divide(np.sin(h), h, out=np.ones_like(h), where=h != 0)


# ------------------------------------------------ compiled small-matrix kernels
# A 3×3 product, solve or SVD costs ~1–10 µs as a numpy call (its Python wrapper and
# dispatch), ~0.05–2 µs compiled: the optimiser's inner loop makes a few dozen of them
# per iteration (docs/PERFORMANCE.md §5b). The kernels below take C-contiguous float64
# batches ``(B, n, n)`` (so numba compiles one specialisation each) and are cached in
# ``__pycache__`` (numba falls back to a user cache directory where that is read-only).
_jit = numba.njit(cache=True, error_model="numpy", nogil=True)
#: For the few-line helpers called in the kernels' inner loops (a call costs more than them).
_inline = numba.njit(cache=True, error_model="numpy", nogil=True, inline="always")


@_inline
def _mm(A: Array, B: Array, C: Array) -> Array:
    """``C ← A @ B`` for n×n matrices, ``C`` distinct from both (loops, no allocation:
    BLAS's call overhead and a new array each cost more than the work here)."""
    n = A.shape[0]
    for i in range(n):
        for j in range(n):
            s = 0.0
            for k in range(n):
                s += A[i, k] * B[k, j]
            C[i, j] = s
    return C


@_inline
def _scaled_copy(src: Array, dst: Array, scale: float) -> None:
    """``dst ← scale · src`` (n×n; explicit loops compile in a fraction of the time of an
    array assignment, which pulls in numba's whole broadcasting machinery)."""
    for i in range(src.shape[0]):
        for j in range(src.shape[1]):
            dst[i, j] = scale * src[i, j]


@_inline
def _sumsq(A: Array) -> float:
    """``‖A‖_F²`` of one matrix (no temporary)."""
    s = 0.0
    for v in A.flat:
        s += v * v
    return s


@_inline
def _pivot_row(L: Array, c: int) -> int:
    """Partial pivoting: the row ``p ≥ c`` of largest ``|L[p, c]|`` (the first of ties)."""
    p = c
    for r in range(c + 1, L.shape[0]):
        if abs(L[r, c]) > abs(L[p, c]):
            p = r
    return p


@_jit
def _lu_solve(A: Array, B: Array, X: Array) -> Array:
    """``X ← A⁻¹ B`` for one n×n ``A`` by Gaussian elimination with partial pivoting
    (``X`` distinct from ``A``; it may be ``B``).

    A singular ``A`` gives inf/NaN entries (``error_model="numpy"``), not an exception.
    """
    n = A.shape[0]
    L = A.copy()
    _scaled_copy(B, X, 1.0)
    for c in range(n):
        p = _pivot_row(L, c)
        if p != c:
            for j in range(n):
                L[c, j], L[p, j] = L[p, j], L[c, j]
                X[c, j], X[p, j] = X[p, j], X[c, j]
        for r in range(c + 1, n):
            f = L[r, c] / L[c, c]
            for j in range(c + 1, n):
                L[r, j] -= f * L[c, j]
            for j in range(n):
                X[r, j] -= f * X[c, j]
    for c in range(n - 1, -1, -1):
        for j in range(n):
            s = X[c, j]
            for k in range(c + 1, n):
                s -= L[c, k] * X[k, j]
            X[c, j] = s / L[c, c]
    return X


@_jit
def _det(A: Array) -> float:
    """``det A`` of one n×n matrix: the product of the pivots of partial-pivoting elimination."""
    n = A.shape[0]
    L = A.copy()
    det = 1.0
    for c in range(n):
        p = _pivot_row(L, c)
        if p != c:
            det = -det
            for j in range(n):
                L[c, j], L[p, j] = L[p, j], L[c, j]
        det *= L[c, c]
        if L[c, c] == 0.0:
            return 0.0
        for r in range(c + 1, n):
            f = L[r, c] / L[c, c]
            for j in range(c + 1, n):
                L[r, j] -= f * L[c, j]
    return det


@_jit
def _solve_many(A: Array, B: Array) -> Array:
    """``A[i]⁻¹ B[i]`` for ``(Na, n, n)`` and ``(Nb, n, n)``, ``Na`` or ``Nb`` 1 or equal."""
    N = max(A.shape[0], B.shape[0])
    out = np.empty((N, A.shape[1], A.shape[2]))
    for i in range(N):
        _lu_solve(A[min(i, A.shape[0] - 1)], B[min(i, B.shape[0] - 1)], out[i])
    return out


def _batch3(x: Array) -> Array:
    """``x`` ``(..., n, n)`` as a C-contiguous float64 ``(B, n, n)`` (a view where it can be)."""
    x = np.ascontiguousarray(x, dtype=np.float64)
    return x.reshape((-1,) + x.shape[-2:])


def _broadcast3(a: Array, b: Array) -> tuple[Array, Array, tuple[int, ...]]:
    """``a``, ``b`` ``(..., n, n)`` as ``(Na, n, n)``, ``(Nb, n, n)`` with ``Na``, ``Nb`` 1 or
    equal (what the ``_many`` kernels of two arguments take), and their broadcast shape."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.ndim == 2 or b.ndim == 2 or a.shape == b.shape:
        shape = a.shape if a.ndim >= b.ndim else b.shape
    else:                                   # a general broadcast: copy both to its shape
        shape = np.broadcast_shapes(a.shape, b.shape)
        a, b = np.broadcast_to(a, shape), np.broadcast_to(b, shape)
    return _batch3(a), _batch3(b), shape


def _left_divide(a: Array, b: Array) -> Array:
    """``a⁻¹ b`` for ``(..., n, n)`` matrices, broadcasting like ``np.linalg.solve``."""
    a3, b3, shape = _broadcast3(a, b)
    return _solve_many(a3, b3).reshape(shape)
