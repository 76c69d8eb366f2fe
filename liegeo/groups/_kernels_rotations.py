"""The kernels of SO(2) and SO(3): hat/vee, Rodrigues, the logs, the projection (private).

One equation per function, with the formula in its docstring, as
ModernRobotics writes ``MatrixExp3``: a student can put MATH.md and this file
side by side. Nothing here validates its input; the group classes in
:mod:`liegeo.groups` check membership first and then call these. Shared helpers
and the numba options: :mod:`liegeo.groups._kernels_shared`.
"""

from __future__ import annotations

import math

import numpy as np

from liegeo.groups._kernels_shared import Array, _batch3, _det, _inline, _jit, _mm


# --------------------------------------------------------------- so(2), so(3)
def _hat_so3(w: Array) -> Array:
    """``[w]× = [[0, −w₃, w₂], [w₃, 0, −w₁], [−w₂, w₁, 0]]`` (eq. 7).

    ``w`` ``(..., 3)`` → ``(..., 3, 3)``; ``[w]× v = w × v``.
    """
    W = np.zeros(w.shape[:-1] + (3, 3))
    W[..., 0, 1], W[..., 0, 2], W[..., 1, 2] = -w[..., 2], w[..., 1], -w[..., 0]
    W[..., 1, 0], W[..., 2, 0], W[..., 2, 1] = w[..., 2], -w[..., 1], w[..., 0]
    return W


def _vee_so3(X: Array) -> Array:
    """``(X₂₁, X₀₂, X₁₀)``: the vector of a skew matrix (inverse of :func:`_hat_so3`)."""
    return np.stack([X[..., 2, 1], X[..., 0, 2], X[..., 1, 0]], axis=-1)


def _hat_so2(theta: Array) -> Array:
    """``θ J = [[0, −θ], [θ, 0]]``, ``(..., 1)`` → ``(..., 2, 2)``."""
    t = theta[..., 0]
    z = np.zeros_like(t)
    return np.stack([np.stack([z, -t], -1), np.stack([t, z], -1)], -2)


def _vee_so2(X: Array) -> Array:
    """``(X₁₀,)``: the angle of ``θ J`` (inverse of :func:`_hat_so2`)."""
    return X[..., 1, 0][..., None]


# ------------------------------------------------------------ SO(3) exp, log
@_inline
def _rodrigues(x: float, y: float, z: float, R: Array) -> None:
    """``R ← exp [w]×`` for ``w = (x, y, z)``: Rodrigues (4), half-angle form,
    ``R = cos θ I + a [w]× + b w wᵀ``, ``θ = |w|``.

    ``a = sin θ/θ = sinc(θ/2) cos(θ/2)``, ``b = (1 − cos θ)/θ² = sinc(θ/2)²/2``:
    no cancellation in either coefficient, no Taylor branch (``sinc(0) = 1`` exactly).
    ``θ = hypot(hypot(w₀, w₁), w₂)``: no underflow of the squares down to 1e-300.
    """
    h = 0.5 * math.hypot(math.hypot(x, y), z)
    sh = math.sin(h) / h if h != 0.0 else 1.0
    a = sh * math.cos(h)
    b = 0.5 * sh * sh
    c = math.cos(2.0 * h)
    bx, by, bz = b * x, b * y, b * z
    R[0, 0], R[0, 1], R[0, 2] = c + bx * x, bx * y - a * z, bx * z + a * y
    R[1, 0], R[1, 1], R[1, 2] = bx * y + a * z, c + by * y, by * z - a * x
    R[2, 0], R[2, 1], R[2, 2] = bx * z - a * y, by * z + a * x, c + bz * z


@_jit
def _exp_so3_many(w: Array) -> Array:
    """Rotation matrices ``(B, 3, 3)`` of the rotation vectors ``(B, 3)`` (:func:`_rodrigues`)."""
    out = np.empty((w.shape[0], 3, 3))
    for i in range(w.shape[0]):
        _rodrigues(w[i, 0], w[i, 1], w[i, 2], out[i])
    return out


def _exp_so3(w: Array) -> Array:
    """Rotation matrices ``(..., 3, 3)`` of the rotation vectors ``w`` ``(..., 3)`` (eq. 4)."""
    w = np.ascontiguousarray(w, dtype=np.float64)
    return _exp_so3_many(w.reshape(-1, 3)).reshape(w.shape + (3,))


@_inline
def _rotation_vector(R: Array) -> tuple[float, float, float]:
    """The rotation vector, angle in [0, π], of one rotation ``R`` ``(3, 3)``: quaternion
    route (5), ``w = 2 atan2(|v|, s) v/|v|`` for the quaternion ``(v, s)`` of R.

    ``K = 4 q qᵀ`` (q = (x, y, z, s)) is linear in R; its column with the
    largest diagonal entry (the first largest of R₀₀, R₁₁, R₂₂, tr R) is
    ``4 q_k q`` with ``|q_k| ≥ 1/2``, so q comes without cancellation for every
    rotation. The sign with s ≥ 0 gives θ ∈ [0, π]; at θ = π (s = 0) the
    pivot's component stays positive, so the answer is deterministic.
    """
    r00, r01, r02 = R[0, 0], R[0, 1], R[0, 2]
    r10, r11, r12 = R[1, 0], R[1, 1], R[1, 2]
    r20, r21, r22 = R[2, 0], R[2, 1], R[2, 2]
    tr = r00 + r11 + r22
    ax, ay, az = r21 - r12, r02 - r20, r10 - r01
    if r00 >= r11 and r00 >= r22 and r00 >= tr:
        x, y, z, s = 1.0 + 2.0 * r00 - tr, r01 + r10, r02 + r20, ax
    elif r11 >= r22 and r11 >= tr:
        x, y, z, s = r01 + r10, 1.0 + 2.0 * r11 - tr, r12 + r21, ay
    elif r22 >= tr:
        x, y, z, s = r02 + r20, r12 + r21, 1.0 + 2.0 * r22 - tr, az
    else:
        x, y, z, s = ax, ay, az, 1.0 + tr
    if s < 0.0:
        x, y, z, s = -x, -y, -z, -s
    nv = math.hypot(math.hypot(x, y), z)
    f = 2.0 * math.atan2(nv, s) / nv if nv > 0.0 else 0.0
    return f * x, f * y, f * z


@_jit
def _log_so3_many(R: Array) -> Array:
    """Rotation vectors ``(B, 3)`` of the rotations ``(B, 3, 3)`` (:func:`_rotation_vector`)."""
    out = np.empty((R.shape[0], 3))
    for i in range(R.shape[0]):
        out[i, 0], out[i, 1], out[i, 2] = _rotation_vector(R[i])
    return out



def _log_so3(R: Array) -> Array:
    """Rotation vectors ``(..., 3)``, angle in [0, π], of rotations ``(..., 3, 3)`` (eq. 5)."""
    R = np.ascontiguousarray(R, dtype=np.float64)
    return _log_so3_many(R.reshape(-1, 3, 3)).reshape(R.shape[:-1])


# ------------------------------------------------------------ SO(2) exp, log
@_jit
def _exp_so2_many(theta: Array) -> Array:
    """``Rot(θ) = [[cos θ, −sin θ], [sin θ, cos θ]]``, ``(B,)`` → ``(B, 2, 2)``."""
    out = np.empty((theta.shape[0], 2, 2))
    for i in range(theta.shape[0]):
        c, s = math.cos(theta[i]), math.sin(theta[i])
        out[i, 0, 0], out[i, 0, 1], out[i, 1, 0], out[i, 1, 1] = c, -s, s, c
    return out


def _exp_so2(theta: Array) -> Array:
    """Rotation matrices ``(..., 2, 2)`` of the angles ``theta`` ``(..., 1)``."""
    theta = np.ascontiguousarray(theta, dtype=np.float64)
    return _exp_so2_many(theta.reshape(-1)).reshape(theta.shape[:-1] + (2, 2))


def _log_so2(R: Array) -> Array:
    """``θ = atan2((R₁₀ − R₀₁)/2, (R₀₀ + R₁₁)/2) ∈ (−π, π]``, ``(..., 2, 2)`` → ``(..., 1)``.

    ``+ 0.0`` turns a ``-0.0`` sine into ``+0.0``, so the half turn gives π, not −π.
    """
    R = np.asarray(R, dtype=float)
    return np.arctan2(0.5 * (R[..., 1, 0] - R[..., 0, 1]) + 0.0,
                      0.5 * (R[..., 0, 0] + R[..., 1, 1]))[..., None]


@_inline
def _angle_of_quotient(a: Array, b: Array) -> float:
    """``log(R_aᵀ R_b)`` of the 2×2 rotation blocks of ``a``, ``b``: the formula of
    :func:`_log_so2` (``+ 0.0``: the half turn gives π, not −π)."""
    q00 = a[0, 0] * b[0, 0] + a[1, 0] * b[1, 0]
    q01 = a[0, 0] * b[0, 1] + a[1, 0] * b[1, 1]
    q10 = a[0, 1] * b[0, 0] + a[1, 1] * b[1, 0]
    q11 = a[0, 1] * b[0, 1] + a[1, 1] * b[1, 1]
    return math.atan2(0.5 * (q10 - q01) + 0.0, 0.5 * (q00 + q11))



@_jit
def _project_so_many(M: Array) -> Array:
    """Nearest rotations to ``(B, n, n)`` (eq. 13): ``U diag(1, …, 1, det(UVᵀ)) Vᵀ``, M = UΣVᵀ.

    Written ``UVᵀ − 2 uₙ vₙᵀ [if det(UVᵀ) < 0]``: orthogonal to ~1e-15 whatever ``M`` is.
    """
    N, n = M.shape[0], M.shape[1]
    out = np.empty_like(M)
    for b in range(N):
        U, _, Vt = np.linalg.svd(M[b])
        R = _mm(U, Vt, out[b])
        if _det(R) < 0.0:
            for i in range(n):
                for j in range(n):
                    R[i, j] -= 2.0 * U[i, n - 1] * Vt[n - 1, j]
    return out


def _project_so(m: Array) -> Array:
    """Nearest rotations ``(..., n, n)`` to the matrices ``m`` (:func:`_project_so_many`)."""
    m = np.asarray(m, dtype=float)
    return _project_so_many(_batch3(m)).reshape(m.shape)


# ------------------------------------------- the Euler z-y-x chart, one element
# The local method converts every trial point from chart coordinates (the paper's
# baseline): compiled like the group operations, so that a time comparison of the two
# methods does not measure numpy's per-call cost (benchmarks/bench_iteration_overhead.py).
@_jit
def euler_zyx_matrix(q: Array) -> Array:
    """``Rz(ψ) Ry(θ) Rx(φ)`` of ``q = (ψ, θ, φ, …)`` (its first three entries), 3×3."""
    cz, cy, cx = math.cos(q[0]), math.cos(q[1]), math.cos(q[2])
    sz, sy, sx = math.sin(q[0]), math.sin(q[1]), math.sin(q[2])
    R = np.empty((3, 3))
    R[0, 0], R[0, 1], R[0, 2] = cz * cy, cz * sy * sx - sz * cx, cz * sy * cx + sz * sx
    R[1, 0], R[1, 1], R[1, 2] = sz * cy, sz * sy * sx + cz * cx, sz * sy * cx - cz * sx
    R[2, 0], R[2, 1], R[2, 2] = -sy, cy * sx, cy * cx
    return R


@_jit
def euler_zyx_angles(R: Array) -> tuple[Array, float]:
    """``((ψ, θ, φ), cos θ)`` of one rotation ``R``: θ = atan2(−R₂₀, hypot(R₀₀, R₁₀)),
    ψ = atan2(R₁₀, R₀₀), φ = atan2(R₂₁, R₂₂) (valid away from gimbal lock, cos θ > 0)."""
    out = np.empty(3)
    cos_pitch = math.hypot(R[0, 0], R[1, 0])
    out[0] = math.atan2(R[1, 0], R[0, 0])
    out[1] = math.atan2(-R[2, 0], cos_pitch)
    out[2] = math.atan2(R[2, 1], R[2, 2])
    return out, cos_pitch
