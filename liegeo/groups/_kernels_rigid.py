"""The kernels of SE(2) and SE(3): the log at a point, the geodesic, V and V⁻¹ (private).

One equation per function, with the formula in its docstring, as
ModernRobotics writes ``MatrixExp3``: a student can put MATH.md and this file
side by side. Nothing here validates its input; the group classes in
:mod:`liegeo.groups` check membership first and then call these. Shared helpers
and the numba options: :mod:`liegeo.groups._kernels_shared`.
"""

from __future__ import annotations

import math

import numpy as np

from liegeo.groups._kernels_rotations import (
    _angle_of_quotient,
    _hat_so3,
    _rodrigues,
    _rotation_vector,
    euler_zyx_matrix,
)
from liegeo.groups._kernels_shared import Array, _jit, _sinc


@_jit
def _rigid3_log_at(a: Array, X: Array) -> Array:
    """``(log(R_aᵀ R_x), p_x − p_a)`` for one 4×4 ``a`` and ``X`` ``(B, 4, 4)``: ``(B, 6)``."""
    out = np.empty((X.shape[0], 6))
    Q = np.empty((3, 3))
    for k in range(X.shape[0]):
        b = X[k]
        for i in range(3):
            for j in range(3):
                Q[i, j] = a[0, i] * b[0, j] + a[1, i] * b[1, j] + a[2, i] * b[2, j]
            out[k, 3 + i] = b[i, 3] - a[i, 3]
        out[k, 0], out[k, 1], out[k, 2] = _rotation_vector(Q)
    return out


@_jit
def _rigid3_curve(a: Array, b: Array, t: Array) -> Array:
    """The SE(3) product-geometry curve from ``a`` to ``b`` (4×4) at ``t`` ``(m,)``:
    ``[[R_a exp(t w), p_a + t (p_b − p_a)], [0, 1]]``, ``w = log(R_aᵀ R_b)`` (eq. 9):
    ``exp_at(a, t · log_at(a, b))`` in one call. ``(m, 4, 4)``.
    """
    Q, E = np.empty((3, 3)), np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            Q[i, j] = a[0, i] * b[0, j] + a[1, i] * b[1, j] + a[2, i] * b[2, j]
    x, y, z = _rotation_vector(Q)
    out = np.zeros((t.shape[0], 4, 4))
    for k in range(t.shape[0]):
        s = t[k]
        _rodrigues(s * x, s * y, s * z, E)
        T = out[k]
        for i in range(3):
            for j in range(3):
                T[i, j] = a[i, 0] * E[0, j] + a[i, 1] * E[1, j] + a[i, 2] * E[2, j]
            T[i, 3] = a[i, 3] + s * (b[i, 3] - a[i, 3])
        T[3, 3] = 1.0
    return out



@_jit
def _rigid2_log_at(a: Array, X: Array) -> Array:
    """``(log(R_aᵀ R_x), p_x − p_a)`` for one 3×3 ``a`` and ``X`` ``(B, 3, 3)``: ``(B, 3)``."""
    out = np.empty((X.shape[0], 3))
    for k in range(X.shape[0]):
        b = X[k]
        out[k, 0] = _angle_of_quotient(a, b)
        out[k, 1], out[k, 2] = b[0, 2] - a[0, 2], b[1, 2] - a[1, 2]
    return out


@_jit
def _rigid2_curve(a: Array, b: Array, t: Array) -> Array:
    """The SE(2) product-geometry curve from ``a`` to ``b`` (3×3) at ``t`` ``(m,)``:
    ``[[R_a Rot(t θ), p_a + t (p_b − p_a)], [0, 1]]``, ``θ = log(R_aᵀ R_b)`` (eq. 9). ``(m, 3, 3)``.
    """
    theta = _angle_of_quotient(a, b)
    out = np.zeros((t.shape[0], 3, 3))
    for k in range(t.shape[0]):
        s = t[k]
        c, n = math.cos(s * theta), math.sin(s * theta)
        T = out[k]
        for i in range(2):
            T[i, 0] = a[i, 0] * c + a[i, 1] * n
            T[i, 1] = a[i, 1] * c - a[i, 0] * n
            T[i, 2] = a[i, 2] + s * (b[i, 2] - a[i, 2])
        T[2, 2] = 1.0
    return out



# ---------------------------------------------------------- SE(2), SE(3): V
def _series(theta2: Array, c0: float, c2: float, c4: float) -> Array:
    """Even power series ``c0 + c2 θ² + c4 θ⁴`` in ``theta2 = θ²``."""
    return c0 + theta2 * (c2 + theta2 * c4)


#: Below this rotation angle (rad) the coefficients of ``V`` and ``V⁻¹`` that
#: have a cancellation, ``(θ − sin θ)/θ³`` and ``(1 − (θ/2)cot(θ/2))/θ²``, are
#: taken from their Taylor series to θ⁴; the first omitted term is below
#: 1e-17 relative there. Above it, the cancellation costs ~eps/θ² in the
#: coefficient, which multiplies W² ~ θ², so V is accurate to ~eps either way.
TAYLOR_ANGLE = 1e-2


def _V_se2(w: Array, t: Array) -> Array:
    """``V t = (sin θ/θ) t + ((1 − cos θ)/θ) J t`` (SE(2) group exponential)."""
    h = 0.5 * w[..., 0]
    sh = _sinc(h)
    Jt = np.stack([-t[..., 1], t[..., 0]], axis=-1)
    return (sh * np.cos(h))[..., None] * t + (h * sh * sh)[..., None] * Jt


def _V_inv_se2(w: Array, p: Array) -> Array:
    """``V⁻¹ p = (θ/2) cot(θ/2) p − (θ/2) J p``."""
    h = 0.5 * w[..., 0]
    Jp = np.stack([-p[..., 1], p[..., 0]], axis=-1)
    return (np.cos(h) / _sinc(h))[..., None] * p - h[..., None] * Jp


def _V_se3(w: Array, t: Array) -> Array:
    """``V t = t + b (w × t) + c w × (w × t)``, ``b = (1 − cos θ)/θ²``, ``c = (θ − sin θ)/θ³``."""
    th2 = np.sum(w * w, axis=-1)
    theta = np.sqrt(th2)
    sh = _sinc(0.5 * theta)
    b = 0.5 * sh * sh
    small = theta < TAYLOR_ANGLE
    safe = np.where(small, 1.0, theta)
    c = np.where(small, _series(th2, 1 / 6, -1 / 120, 1 / 5040),
                 (safe - np.sin(safe)) / safe ** 3)
    W = _hat_so3(w)                             # w × · as a matrix (np.cross is ~2× slower)
    Wt = (W @ t[..., None])[..., 0]
    return t + b[..., None] * Wt + c[..., None] * (W @ Wt[..., None])[..., 0]


def _V_inv_se3(w: Array, p: Array) -> Array:
    """``V⁻¹ p = p − ½ w × p + d w × (w × p)``, ``d = (1 − (θ/2)cot(θ/2))/θ²``."""
    th2 = np.sum(w * w, axis=-1)
    theta = np.sqrt(th2)
    small = theta < TAYLOR_ANGLE
    safe = np.where(small, 1.0, theta)
    h = 0.5 * safe
    d = np.where(small, _series(th2, 1 / 12, 1 / 720, 1 / 30240),
                 (1.0 - h * np.cos(h) / np.sin(h)) / safe ** 2)
    W = _hat_so3(w)
    Wp = (W @ p[..., None])[..., 0]
    return p - 0.5 * Wp + d[..., None] * (W @ Wp[..., None])[..., 0]


@_jit
def euler_zyx_motion(q: Array) -> Array:
    """``[[Rz(ψ) Ry(θ) Rx(φ), t], [0, 1]]`` of the SE(3) chart ``q = (ψ, θ, φ, t1, t2, t3)``
    (one element, compiled for the local method's trial points), 4×4."""
    T = np.zeros((4, 4))
    T[:3, :3] = euler_zyx_matrix(q)
    T[0, 3], T[1, 3], T[2, 3], T[3, 3] = q[3], q[4], q[5], 1.0
    return T
