"""The rigid motions SE(2) and SE(3) (MATH.md §1, paper eqs. (1), (9), (10), (13)).

Elements are homogeneous matrices ``T = [[R, p], [0, 1]]``, shape
``(..., n+1, n+1)``; Lie-algebra coordinates are ``(rotation…, translation…)``,
rotation first (SE(2): ``(θ, tx, ty)``; SE(3): ``(w1, w2, w3, t1, t2, t3)``).

Two different exponentials live here, and telling them apart is a teaching point:

* :meth:`~_SpecialEuclidean.exp` / :meth:`~_SpecialEuclidean.log` are the
  **group exponential** of SE(n) (twists): ``exp([[W, t], [0, 0]]) =
  [[exp(W), V t], [0, 1]]`` with ``V = I + ((1−cos θ)/θ²) W + ((θ−sin θ)/θ³) W²``
  (SE(3)); the curve ``exp(s·ξ)`` is a screw motion.
* :meth:`~_SpecialEuclidean.exp_at` / :meth:`~_SpecialEuclidean.log_at`,
  hence ``distance``, ``geodesic``, ``mean`` and the optimiser, use the
  paper's **product geometry** (eq. 9): the rotation moves along its SO(n)
  geodesic ``R_base exp(w)`` while the origin moves along the straight line
  ``p_base + v_p`` (``v_p`` in the fixed frame). Its distance is eq. (10),
  ``d(T1, T2)² = ‖log(R1ᵀR2)‖_F² + ‖p2 − p1‖²/L²``, with a length scale L (in
  the units of p, e.g. mm) that converts translation into radians. It is
  left-invariant, not right-invariant.

The two curves from the identity agree only when the rotation or the
translation is zero or when the translation lies along the rotation axis.
"""

from __future__ import annotations

import math
from abc import abstractmethod

import numpy as np
from numpy.typing import ArrayLike

from liegeo.errors import NotInGroupError
from liegeo.groups._kernels_rigid import (
    TAYLOR_ANGLE,  # noqa: F401  (re-exported: tests read the switch angle)
    _rigid2_curve,
    _rigid2_log_at,
    _rigid3_curve,
    _rigid3_log_at,
    _V_inv_se2,
    _V_inv_se3,
    _V_se2,
    _V_se3,
    euler_zyx_motion,
)
from liegeo.groups._kernels_rotations import (
    _hat_so2,
    _hat_so3,
    _vee_so2,
    _vee_so3,
)
from liegeo.groups._kernels_shared import (
    _swap,
)
from liegeo.groups.base import CHECK_TOL, Array, LieGroup, as_rng, fast_members
from liegeo.groups.rotations import (
    KARCHER_MAXITER,
    KARCHER_TOL,
    SO2,
    SO3,
    _check_kind,
    _check_points,
    _is_rotation_fast,
    _raise_if_not_rotation,
    _raise_if_not_skew,
    _rotation_mean,
    _weights,
)


def _is_motion_fast(T: list, tol: float) -> bool:
    """One 3×3 or 4×4 ``T`` (nested lists): last row ``[0, …, 0, 1]`` to ``tol`` and a
    rotation block (:func:`_is_rotation_fast`); False for NaN/inf."""
    *rows, last = T
    n = len(rows)
    if not (max(abs(c) for c in last[:n]) <= tol and abs(last[n] - 1.0) <= tol
            and math.isfinite(sum(r[n] for r in rows))):
        return False
    return _is_rotation_fast([r[:n] for r in rows], tol)


def _assemble(R: Array, p: Array) -> Array:
    """Homogeneous matrices ``[[R, p], [0, 1]]`` (broadcasting R and p)."""
    n = p.shape[-1]
    batch = R.shape[:-2]
    if batch != p.shape[:-1]:
        batch = np.broadcast_shapes(batch, p.shape[:-1])
    T = np.zeros(batch + (n + 1, n + 1))
    T[..., :n, :n] = R
    T[..., :n, n] = p
    T[..., n, n] = 1.0
    return T


class _SpecialEuclidean(LieGroup):
    """What SE(2) and SE(3) share: the product geometry SO(n) × Rⁿ of eq. (10)."""

    rot: SO2 | SO3
    n: int
    has_translation = True

    def __init__(self, length_scale: float = 1.0) -> None:
        L = float(length_scale)
        if not (math.isfinite(L) and L > 0.0):
            raise ValueError(f"{type(self).__name__}: length_scale must be a positive finite "
                             f"length (units of the translation), got {length_scale!r}")
        self.length_scale = L
        self.dim = self.rot.dim + self.n
        self.shape = (self.n + 1, self.n + 1)
        self.name = f"SE{self.n}"
        self.charts = self.rot.charts
        #: Diagonal of the metric (10) in coordinates: 2 per rotation, 1/L² per translation.
        self._metric = np.r_[np.full(self.rot.dim, 2.0), np.full(self.n, L ** -2)]

    def __repr__(self) -> str:
        return f"{type(self).__name__}(length_scale={self.length_scale!r})"

    # ----------------------------------------------------------------- algebra
    def identity(self) -> Array:
        return np.eye(self.n + 1)

    def compose(self, a: ArrayLike, b: ArrayLike) -> Array:
        """Matrix product ``a @ b`` (apply ``b`` first), broadcasting.

        As for SO(n), no re-projection: call :meth:`project` after long chains.
        """
        return np.matmul(self._member(a), self._member(b), dtype=float)

    def inverse(self, a: ArrayLike) -> Array:
        """``[[Rᵀ, −Rᵀp], [0, 1]]``."""
        a = np.asarray(self._member(a), dtype=float)
        n = self.n
        Rt = _swap(a[..., :n, :n])
        return _assemble(Rt, -(Rt @ a[..., :n, n, None])[..., 0])

    def hat(self, v: ArrayLike) -> Array:
        """Twist matrix ``[[hat(w), t], [0, 0]]`` ``(..., n+1, n+1)`` of ``v = (w, t)``."""
        v = self._check_coords(v)
        k, n = self.rot.dim, self.n
        X = np.zeros(v.shape[:-1] + self.shape)
        X[..., :n, :n] = self._hat_rot(v[..., :k])
        X[..., :n, n] = v[..., k:]
        return X

    def vee(self, X: ArrayLike, tol: float = CHECK_TOL) -> Array:
        """Coordinates ``(w, t)`` of the twist matrix ``X`` (inverse of :meth:`hat`).

        Raises
        ------
        ValueError
            The rotation block is not skew (see ``SO3.vee``) or the last row is
            not zero (max entry > ``tol · max(1, ‖X‖_F)``).
        """
        X = self._check_shape(X, "Lie-algebra matrix")
        n = self.n
        _raise_if_not_skew(self.name, X[..., :n, :n], tol)
        last = np.max(np.abs(X[..., n, :]))
        if last > tol * max(1.0, float(np.max(np.sqrt(np.sum(X * X, axis=(-2, -1)))))):
            raise ValueError(f"{self.name}: not in the Lie algebra: the last row of a twist "
                             f"must be zero, got max |entry| = {last:.3g}")
        return np.concatenate([self._vee_rot(X[..., :n, :n]), X[..., :n, n]], axis=-1)

    def exp(self, v: ArrayLike) -> Array:
        """Group exponential of the twist ``v = (w, t)``: ``[[exp(w), V(w) t], [0, 1]]``.

        This is *not* the step :meth:`exp_at` the optimiser takes (module docstring).
        """
        v = self._check_coords(v)
        k = self.rot.dim
        w, t = v[..., :k], v[..., k:]
        return _assemble(self.rot._exp_kernel(w), self._V(w, t))

    def log(self, x: ArrayLike) -> Array:
        """Inverse of :meth:`exp`: twist coordinates ``(w, V(w)⁻¹ p)``, angle in [0, π].

        Validates ``x`` with :meth:`check` first.
        """
        x = self._member(x)
        n = self.n
        w = self.rot._log_kernel(x[..., :n, :n])
        return np.concatenate([w, self._V_inv(w, x[..., :n, n])], axis=-1)

    # ---------------------------------------------------------------- geometry
    def exp_at(self, base: ArrayLike, v: ArrayLike) -> Array:
        """Product-geometry step (eq. 9): ``[[R_base exp(w), p_base + v_p], [0, 1]]``.

        Differs from ``base @ exp(v)`` (the group exponential) unless w = 0:
        the translation moves on a straight line in the fixed frame.
        """
        base = np.asarray(self._member(base), dtype=float)
        v = self._coords(v)
        k, n = self.rot.dim, self.n
        return _assemble(base[..., :n, :n] @ self.rot._exp_kernel(v[..., :k]),
                         base[..., :n, n] + v[..., k:])

    def log_at(self, base: ArrayLike, x: ArrayLike) -> Array:
        """Inverse of :meth:`exp_at`: ``(log(R_baseᵀ R_x), p_x − p_base)``.

        One compiled call (``_log_at_many``: :func:`_kernels_rigid._rigid2_log_at`,
        :func:`_kernels_rigid._rigid3_log_at`) for one ``base`` and ``x`` ``(n+1, n+1)`` or
        ``(B, n+1, n+1)`` (the optimiser's edges); the composition of the rotation log
        and the translation difference otherwise.
        """
        base = np.asarray(self._member(base), dtype=float)
        x = np.asarray(self._member(x), dtype=float)
        n = self.n
        if base.shape == (n + 1, n + 1) and x.ndim in (2, 3):
            out = self._log_at_many(np.ascontiguousarray(base),
                                    np.ascontiguousarray(x).reshape(-1, n + 1, n + 1))
            return out[0] if x.ndim == 2 else out
        w = self.rot._log_kernel(_swap(base[..., :n, :n]) @ x[..., :n, :n])
        return np.concatenate([w, x[..., :n, n] - base[..., :n, n]], axis=-1)

    def geodesic(self, a: ArrayLike, b: ArrayLike, t: ArrayLike) -> Array:
        """``exp_at(a, t · log_at(a, b))`` (the base class's curve; module docstring).

        For one ``a`` and ``b`` and ``t`` of at most one axis (the optimiser's trial
        points) one compiled call (``_curve_many``: :func:`_kernels_rigid._rigid2_curve`,
        :func:`_kernels_rigid._rigid3_curve`); otherwise the base class's composition of
        :meth:`log_at` and :meth:`exp_at`.
        """
        t = np.asarray(t, dtype=float)
        shape = (self.n + 1, self.n + 1)
        if np.shape(a) != shape or np.shape(b) != shape or t.ndim > 1:
            return super().geodesic(a, b, t)
        a, b = np.ascontiguousarray(a, dtype=float), np.ascontiguousarray(b, dtype=float)
        out = self._guarded(lambda: self._curve_many(a, b, np.atleast_1d(t)), a, b)
        return out[0] if t.ndim == 0 else out

    def norm(self, v: ArrayLike) -> Array:
        """``√(‖hat(w)‖_F² + ‖v_p‖²/L²) = √(2|w|² + |v_p|²/L²)`` (eq. 10).

        The inherited :meth:`distance` is then the left-invariant (10):
        ``√(‖log(R_aᵀR_b)‖_F² + ‖p_b − p_a‖²/L²)``.
        """
        v = np.asarray(v, dtype=float)
        return np.sqrt((v * v) @ self._metric)

    def mean(self, xs: ArrayLike, weights: ArrayLike | None = None,
             kind: str = "extrinsic", *, tol: float = KARCHER_TOL,
             maxiter: int = KARCHER_MAXITER) -> Array:
        """Mean of rigid motions: rotation mean × arithmetic translation mean (eq. 13).

        Parameters
        ----------
        xs : array, shape ``(N, n+1, n+1)``
        weights : array, shape ``(N,)``, optional
        kind : {"extrinsic", "intrinsic"}
            The kind of the rotation mean (see ``SO3.mean``). In the product
            geometry the intrinsic (Karcher) mean splits into the rotations'
            Karcher mean and the translations' arithmetic mean, so both kinds
            share the translation part; L plays no role.
        tol, maxiter
            Of the intrinsic rotation mean (see ``SO3.mean``).

        Returns
        -------
        array, shape ``(n+1, n+1)``
        """
        _check_kind(kind)
        xs = _check_points(self, xs)
        w = _weights(weights, len(xs))
        n = self.n
        R = _rotation_mean(self.rot, xs[:, :n, :n], w, kind,
                           tol, maxiter)
        return _assemble(R, w @ xs[:, :n, n])

    def project(self, m: ArrayLike) -> Array:
        """Nearest rotation of the rotation block (SVD, eq. 13), translation kept, last row
        reset to ``[0, …, 0, 1]``."""
        m = self._check_shape(m, "matrix")
        n = self.n
        return _assemble(self.rot.project(m[..., :n, :n]), m[..., :n, n])

    def check(self, x: ArrayLike, tol: float = CHECK_TOL) -> Array:
        """Return ``x`` as a float array if it is a rigid motion (or a batch of them).

        Raises
        ------
        NotInGroupError
            Wrong shape, NaN/inf, last row not ``[0, …, 0, 1]`` (max deviation
            > tol), or a rotation block that is not a rotation.
        """
        if fast_members(x, self.shape, lambda e: _is_motion_fast(e, tol)):
            return x
        x = self._check_shape(x)
        n = self.n
        last = np.zeros(n + 1)
        last[n] = 1.0
        dev = np.max(np.abs(x[..., n, :] - last))
        if dev > tol:
            raise NotInGroupError(
                f"{self.name}: not a group element: the last row deviates from "
                f"{[0] * n + [1]} by {dev:.3g} (max), exceeding tolerance {tol:.1g}"
                f"{self._project_hint()}")
        _raise_if_not_rotation(self.name, x[..., :n, :n], tol, hint=self._project_hint())
        return x

    def random(self, rng: int | np.random.Generator | None = None,
               scale: float = 1.0, size: int | None = None) -> Array:
        """Random motion(s): ``exp_at(I, scale·z)`` for standard normal z, i.e. rotation
        ``exp(scale·z_w)`` and translation ``scale·L·z_t`` (isotropic in the metric (10))."""
        if scale is None or not np.isfinite(scale):
            raise ValueError(f"{self.name}.random needs a finite scale: translations have no "
                             "uniform distribution")
        rng = as_rng(rng)
        shape = (self.dim,) if size is None else (size, self.dim)
        z = scale * rng.standard_normal(shape)
        z[..., self.rot.dim:] *= self.length_scale
        return self.exp_at(self.identity(), z)

    # ------------------------------------------------------ local coordinates
    def to_coords(self, x: ArrayLike, chart: str | None = None) -> Array:
        """Rotation chart coordinates (see the rotation group) followed by the translation."""
        chart = self._chart(chart)
        x = self._member(x)
        n = self.n
        return np.concatenate([self.rot.unchecked.to_coords(x[..., :n, :n], chart),
                               x[..., :n, n]], axis=-1)

    def from_coords(self, q: ArrayLike, chart: str | None = None) -> Array:
        """Inverse of :meth:`to_coords`."""
        chart = self._chart(chart)
        q = self._coords(q)
        if q.ndim == 1 and q.shape[0] == 6 and chart == "euler-zyx":   # SE(3): compiled
            return euler_zyx_motion(q)
        q = self._check_coords(q)
        k = self.rot.dim
        return _assemble(self.rot.unchecked.from_coords(q[..., :k], chart), q[..., k:])

    def coord_names(self, chart: str | None = None) -> tuple[str, ...]:
        """The rotation chart's names, then ``t_x, t_y[, t_z]`` in length units."""
        return self.rot.coord_names(self._chart(chart)) + tuple(
            f"$t_{a}$ (length units)" for a in "xyz"[:self.n])

    # ------------------------------------------------- group exponential's V
    @abstractmethod
    def _V(self, w: Array, t: Array) -> Array:
        """``V(w) t``: the translation of the group exponential of the twist ``(w, t)``."""

    @abstractmethod
    def _V_inv(self, w: Array, p: Array) -> Array:
        """``V(w)⁻¹ p``: the inverse of :meth:`_V` (angle ≤ π)."""


class SE2(_SpecialEuclidean):
    """Planar rigid motions SE(2): 3×3 homogeneous matrices, coordinates ``(θ, tx, ty)``.

    Chart ``"angle"``: ``(θ, tx, ty)`` with ``T = [[Rot(θ), (tx, ty)], [0, 1]]``,
    θ ∈ (−π, π]. See the module docstring for the two exponentials and the
    metric (10) with length scale ``length_scale``.

    Parameters
    ----------
    length_scale : float
        L of eq. (10), in the units of the translation: a shift by L is as far
        as a rotation by 1/√2 rad (Frobenius norm 1).

    Examples
    --------
    >>> import numpy as np
    >>> from liegeo import SE2
    >>> g = SE2(length_scale=10.0)
    >>> a, b = g.identity(), g.from_coords([0.0, 30.0, 40.0])
    >>> float(g.distance(a, b))      # 50 mm / 10 mm
    5.0
    """

    rot = SO2()
    n = 2
    space_dim = 2
    view = "planar"
    _hat_rot = staticmethod(_hat_so2)
    _vee_rot = staticmethod(_vee_so2)
    _log_at_many = staticmethod(_rigid2_log_at)
    _curve_many = staticmethod(_rigid2_curve)

    def _V(self, w: Array, t: Array) -> Array:
        return _V_se2(w, t)

    def _V_inv(self, w: Array, p: Array) -> Array:
        return _V_inv_se2(w, p)


class SE3(_SpecialEuclidean):
    """Rigid motions SE(3): 4×4 homogeneous matrices, coordinates ``(w1, w2, w3, t1, t2, t3)``.

    * ``exp`` / ``log``: the **group exponential** of SE(3) — the twist
      ``(w, t)`` maps to ``[[exp(w), V t], [0, 1]]``, ``V = I + ((1−cos θ)/θ²) W
      + ((θ−sin θ)/θ³) W²``, a screw motion.
    * ``exp_at`` / ``log_at`` / ``geodesic`` / ``distance`` / ``mean``: the
      paper's **product geometry** (eqs. 9–10) — rotation along its SO(3)
      geodesic, translation along a straight line. This differs from the group
      exponential: ``exp_at(I, v) != exp(v)`` whenever the rotation and the
      translation are both non-zero (and not parallel). The paper's Nelder–Mead
      uses the product geometry.
    * Chart ``"euler-zyx"``: ``(ψ, θ, φ, t1, t2, t3)``, rotation ``Rz(ψ) Ry(θ) Rx(φ)``
      as in ``SO3`` (scipy's ``from_euler("ZYX")``), then the translation.

    Parameters
    ----------
    length_scale : float
        L of eq. (10), in the units of the translation (mm for images).

    Examples
    --------
    >>> import numpy as np
    >>> from liegeo import SE3
    >>> g = SE3()
    >>> v = np.array([0.0, 0.0, np.pi / 2, 1.0, 0.0, 0.0])
    >>> np.round(g.exp_at(g.identity(), v)[:3, 3], 12) + 0.0   # straight line
    array([1., 0., 0.])
    >>> np.round(g.exp(v)[:3, 3], 12) + 0.0                     # screw: V t
    array([0.63661977, 0.63661977, 0.        ])
    """

    rot = SO3()
    n = 3
    space_dim = 3
    view = "rotation"
    _hat_rot = staticmethod(_hat_so3)
    _vee_rot = staticmethod(_vee_so3)
    _log_at_many = staticmethod(_rigid3_log_at)
    _curve_many = staticmethod(_rigid3_curve)

    def _V(self, w: Array, t: Array) -> Array:
        return _V_se3(w, t)

    def _V_inv(self, w: Array, p: Array) -> Array:
        return _V_inv_se3(w, p)
