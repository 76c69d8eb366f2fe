"""Compiled chart conversions of one element: Euler z-y-x (SO(3), SE(3)) and Iwasawa (SL(2),
SL(3)), both directions (private).

The local method of :func:`liegeo.nelder_mead` (chart mode) converts every trial point
from chart coordinates to a group element; as numpy chains those conversions cost more
than the compiled group operations of the geometric method, so a time comparison of the
two methods would partly measure the implementation. These kernels are the group
classes' formulas (their docstrings there) for one coordinate vector or one matrix,
compiled like :mod:`liegeo.groups._kernels`; the classes call them for a single element
and keep numpy for batches. Nothing here validates its input.
"""

from __future__ import annotations

import math

import numba
import numpy as np

_jit = numba.njit(cache=True, error_model="numpy", nogil=True)

#: Rotation angle below which Rodrigues' coefficients use their Taylor series
#: (the first omitted terms are below 1e-20 relative).
SERIES_ANGLE = 1e-4

#: Below this ``cos(pitch)`` the Euler angles are at gimbal lock: the compiled inverse
#: declines (returns a flag) and the class's numpy path warns and sets the roll to 0.
GIMBAL_TOL = 1e-9


@_jit
def euler_zyx_matrix(q):
    """``Rz(ψ) Ry(θ) Rx(φ)`` of ``q = (ψ, θ, φ, …)`` (the first three entries), 3×3."""
    cz, cy, cx = math.cos(q[0]), math.cos(q[1]), math.cos(q[2])
    sz, sy, sx = math.sin(q[0]), math.sin(q[1]), math.sin(q[2])
    R = np.empty((3, 3))
    R[0, 0], R[0, 1], R[0, 2] = cz * cy, cz * sy * sx - sz * cx, cz * sy * cx + sz * sx
    R[1, 0], R[1, 1], R[1, 2] = sz * cy, sz * sy * sx + cz * cx, sz * sy * cx - cz * sx
    R[2, 0], R[2, 1], R[2, 2] = -sy, cy * sx, cy * cx
    return R


@_jit
def euler_zyx_motion(q):
    """``[[Rz(ψ) Ry(θ) Rx(φ), t], [0, 1]]`` of ``q = (ψ, θ, φ, t1, t2, t3)``, 4×4."""
    T = np.zeros((4, 4))
    T[:3, :3] = euler_zyx_matrix(q)
    T[0, 3], T[1, 3], T[2, 3], T[3, 3] = q[3], q[4], q[5], 1.0
    return T


@_jit
def euler_zyx_angles(R):
    """``((ψ, θ, φ), ok)`` of a rotation ``R``; ``ok`` False at gimbal lock (left to numpy)."""
    out = np.empty(3)
    cos_pitch = math.hypot(R[0, 0], R[1, 0])
    out[1] = math.atan2(-R[2, 0], cos_pitch)
    out[0] = math.atan2(R[1, 0], R[0, 0])
    out[2] = math.atan2(R[2, 1], R[2, 2])
    return out, cos_pitch >= GIMBAL_TOL


@_jit
def iwasawa2_matrix(q):
    """``Rot(θ) diag(eᵃ, e⁻ᵃ) [[1, b], [0, 1]]`` of ``q = (θ, a, b)``, 2×2."""
    c, s, e = math.cos(q[0]), math.sin(q[0]), math.exp(q[1])
    b = q[2]
    A = np.empty((2, 2))
    A[0, 0], A[1, 0] = c * e, s * e
    A[0, 1] = c * e * b - s / e
    A[1, 1] = s * e * b + c / e
    return A


@_jit
def iwasawa2_coords(A):
    """``(θ, a, b)``, ``θ ∈ (−π, π]``, of ``A`` ∈ SL(2) (QR with a positive diagonal)."""
    th = math.atan2(A[1, 0], A[0, 0])
    r11 = math.hypot(A[0, 0], A[1, 0])
    r12 = math.cos(th) * A[0, 1] + math.sin(th) * A[1, 1]
    out = np.empty(3)
    out[0], out[1], out[2] = th, math.log(r11), r12 / r11
    return out


@_jit
def _rodrigues(w):
    """``exp(hat(w))`` ∈ SO(3): ``I + sin|w|/|w| W + (1 − cos|w|)/|w|² W²``."""
    th2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2]
    th = math.sqrt(th2)
    if th < SERIES_ANGLE:
        a, b = 1.0 - th2 / 6.0, 0.5 - th2 / 24.0
    else:
        a, b = math.sin(th) / th, (1.0 - math.cos(th)) / th2
    W = np.zeros((3, 3))
    W[0, 1], W[0, 2], W[1, 2] = -w[2], w[1], -w[0]
    W[1, 0], W[2, 0], W[2, 1] = w[2], -w[1], w[0]
    return np.eye(3) + a * W + b * (W @ W)


@_jit
def iwasawa3_matrix(q):
    """``exp(hat(w)) · diag(e^a1, e^a2, e^(−a1−a2)) · N(b)`` of ``q = (w, a1, a2, b1, b2, b3)``,
    ``N(b)`` unit upper triangular with ``N01 = b1, N02 = b2, N12 = b3``; 3×3."""
    K = _rodrigues(q[:3])
    d0, d1, d2 = math.exp(q[3]), math.exp(q[4]), math.exp(-q[3] - q[4])
    DN = np.zeros((3, 3))
    DN[0, 0], DN[0, 1], DN[0, 2] = d0, d0 * q[5], d0 * q[6]
    DN[1, 1], DN[1, 2] = d1, d1 * q[7]
    DN[2, 2] = d2
    return K @ DN


@_jit
def iwasawa3_coords(A):
    """``(coords, ok)`` of ``A`` ∈ SL(3): Gram–Schmidt QR (positive diagonal, ``A = K R``),
    ``K`` → its rotation vector; ``ok`` False within 1e-6 rad of a half turn (left to numpy)."""
    K = np.empty((3, 3))
    R = np.zeros((3, 3))
    for j in range(3):
        v = A[:, j].copy()
        for i in range(j):
            R[i, j] = K[0, i] * A[0, j] + K[1, i] * A[1, j] + K[2, i] * A[2, j]
            v -= R[i, j] * K[:, i]
        R[j, j] = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
        K[:, j] = v / R[j, j]
    out = np.empty(8)
    c = min(1.0, max(-1.0, (K[0, 0] + K[1, 1] + K[2, 2] - 1.0) / 2.0))
    th = math.acos(c)
    ok = th < math.pi - 1e-6
    f = 0.5 + th * th / 12.0 if th < SERIES_ANGLE else th / (2.0 * math.sin(th))
    out[0], out[1], out[2] = f * (K[2, 1] - K[1, 2]), f * (K[0, 2] - K[2, 0]), f * (K[1, 0]
                                                                                   - K[0, 1])
    out[3], out[4] = math.log(R[0, 0]), math.log(R[1, 1])
    out[5], out[6], out[7] = R[0, 1] / R[0, 0], R[0, 2] / R[0, 0], R[1, 2] / R[1, 1]
    return out, ok
