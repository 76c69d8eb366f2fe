"""The rotation groups SO(2) and SO(3) (MATH.md §1, paper eqs. (4)–(9), (11)–(13)).

Elements are rotation matrices, shape ``(..., n, n)``; Lie-algebra coordinates
are the rotation angle θ (SO(2), shape ``(..., 1)``) or the rotation vector
``w = θ·axis`` (SO(3), shape ``(..., 3)``), so ``exp(hat(w)) = R``.

The numerics, shared with :mod:`liegeo.groups.rigid`:

* **exp**, Rodrigues' formula (4) in half-angle form,
  ``exp(W) = cos θ I + (sin θ/θ) W + ((1 − cos θ)/θ²) w wᵀ`` with
  ``sin θ/θ = sinc(θ/2) cos(θ/2)`` and ``(1 − cos θ)/θ² = sinc(θ/2)²/2``,
  ``sinc(h) = sin h / h``. Neither coefficient has a cancellation, and
  ``sinc`` is evaluated as ``sin(h)/h`` (exactly 1 at ``h = 0``), which is
  accurate to a few ulp for every ``h``: this replaces the Taylor branch of
  the textbook formula, without the branch (tested down to θ = 1e-300; norms by ``hypot``, so
  the squares cannot underflow).
* **log**, eq. (5) by the quaternion route (as ``scipy.spatial.transform``):
  the largest pivot of the 4×4 matrix ``4 q qᵀ`` built linearly from R gives
  a well-conditioned quaternion ``(v, s)``, then ``θ = 2·atan2(|v|, s)`` and
  ``w = θ v/|v|``. This is accurate near the identity *and* near θ = π, where
  the textbook ``θ/(2 sin θ)(R − Rᵀ)`` loses all digits. At θ = π exactly the
  two answers ±π·axis are equally valid; the one returned is deterministic:
  the axis component of the largest pivot is positive.
* **projection** onto SO(n) by the SVD, ``U diag(1, …, det(UVᵀ)) Vᵀ`` (eq. 13);
  the extrinsic mean (Moakher) projects the arithmetic mean of the matrices.

Every public method checks that its elements are rotations (``check``, ~1 µs
for one matrix by the fast path :func:`_is_rotation_fast`); ``SO3().unchecked``
skips that for the optimiser's inner loop (:attr:`LieGroup.unchecked`).
"""

from __future__ import annotations

import warnings

import numpy as np
from numpy.typing import ArrayLike

from liegeo.errors import NotInGroupError
from liegeo.groups._kernels_rotations import (
    _exp_so2,
    _exp_so3,
    _hat_so2,
    _hat_so3,
    _log_so2,
    _log_so3,
    _project_so,
    _vee_so2,
    _vee_so3,
    euler_zyx_angles,
    euler_zyx_matrix,
)
from liegeo.groups._kernels_shared import (  # noqa: F401  (re-exported for similarity.py)
    _norm3,
    _sinc,
    _swap,
)
from liegeo.groups.base import CHECK_TOL, Array, LieGroup, as_rng, fast_members

#: ``cos(pitch)`` below which the ZYX Euler chart is in gimbal lock: yaw and
#: roll then turn about the same axis and only their sum/difference is defined.
GIMBAL_TOL = 1e-7

#: Default tolerance (radians) of the Karcher-mean iteration: the length of
#: the last correction step. The step is computed from logs accurate to
#: ~1e-16, so 1e-12 is reached in a few iterations for any well-posed data.
KARCHER_TOL = 1e-12
KARCHER_MAXITER = 100


def _rotation_defects(R: Array) -> tuple[Array, Array]:
    """``‖RᵀR − I‖_F`` and ``det R`` of a batch of square matrices."""
    n = R.shape[-1]
    E = _swap(R) @ R - np.eye(n)
    return np.sqrt(np.sum(E * E, axis=(-2, -1))), np.linalg.det(R)


def _is_rotation_fast(R: list, tol: float) -> bool:
    """``‖RᵀR − I‖_F ≤ tol`` and ``det R > 0`` for one 2×2 or 3×3 ``R`` as nested lists.

    Python floats: ~1 µs, where the numpy route (:func:`_rotation_defects`) takes
    ~12 µs for one small matrix. False for NaN/inf (every comparison fails);
    the caller then runs the full check, which names the defect.
    """
    if len(R) == 2:
        (a, b), (c, d) = R
        n0, n1, p01 = a * a + c * c - 1.0, b * b + d * d - 1.0, a * b + c * d
        return n0 * n0 + n1 * n1 + 2.0 * p01 * p01 <= tol * tol and a * d - b * c > 0.0
    (a, b, c), (d, e, f), (g, h, i) = R
    n0, n1, n2 = a * a + d * d + g * g - 1.0, b * b + e * e + h * h - 1.0, \
        c * c + f * f + i * i - 1.0
    p01, p02, p12 = a * b + d * e + g * h, a * c + d * f + g * i, b * c + e * f + h * i
    err2 = n0 * n0 + n1 * n1 + n2 * n2 + 2.0 * (p01 * p01 + p02 * p02 + p12 * p12)
    det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    return err2 <= tol * tol and det > 0.0


def _raise_if_not_rotation(name: str, R: Array, tol: float, what: str = "R",
                           hint: str = "") -> None:
    """Raise :class:`NotInGroupError` naming ``name`` if any matrix of ``R`` is not a rotation.

    ``hint`` closes the message (e.g. "; SO3().project(x) gives the nearest element").
    """
    orth, det = _rotation_defects(R)
    batch = R.ndim > 2

    def where(i: int) -> str:
        index = tuple(int(j) for j in np.unravel_index(i, orth.shape))
        return f" (element {index} of the batch)" if batch else ""

    i = int(np.argmax(orth))
    if orth.flat[i] > tol:
        raise NotInGroupError(
            f"{name}: not a group element: ‖{what}ᵀ{what} − I‖_F = {orth.flat[i]:.3g} exceeds "
            f"tolerance {tol:.1g}{where(i)}{hint}")
    i = int(np.argmin(det))
    if det.flat[i] < 0.0:
        raise NotInGroupError(
            f"{name}: not a group element: det {what} = {det.flat[i]:.3g} < 0, a reflection "
            f"rather than a rotation{where(i)}{hint}")


def _raise_if_not_skew(name: str, W: Array, tol: float) -> None:
    """Raise ValueError naming ``name`` if the square matrices ``W`` are not skew-symmetric."""
    S = W + _swap(W)
    sym = np.sqrt(np.sum(S * S, axis=(-2, -1)))
    size = np.sqrt(np.sum(W * W, axis=(-2, -1)))
    if np.any(sym > tol * np.maximum(1.0, size)):
        raise ValueError(f"{name}: not in the Lie algebra: ‖X + Xᵀ‖_F = {np.max(sym):.3g} "
                         f"exceeds tolerance {tol:.1g} (the rotation block must be skew)")


def _weights(weights: ArrayLike | None, N: int) -> Array:
    """Normalised weights ``(N,)`` (uniform if ``None``), with a clear error."""
    if weights is None:
        return np.full(N, 1.0 / N)
    w = np.asarray(weights, dtype=float)
    if w.shape != (N,):
        raise ValueError(f"weights must have shape ({N},) like the points, got {w.shape}")
    if not np.all(np.isfinite(w)) or np.any(w < 0) or not np.sum(w) > 0:
        raise ValueError(f"weights must be finite, non-negative and not all zero, got {w}")
    return w / np.sum(w)


def _check_kind(kind: str) -> None:
    if kind not in ("extrinsic", "intrinsic"):
        raise ValueError(f"kind must be 'extrinsic' or 'intrinsic', got {kind!r}")


def _check_points(group: LieGroup, xs: ArrayLike) -> Array:
    """``xs`` as a float array ``(N,) + group.shape``, N ≥ 1, of group elements, or raise.

    On the :attr:`~LieGroup.unchecked` view only the conversion to an array.
    """
    if group._trusted:
        return np.asarray(xs, dtype=float)
    xs = group._check_shape(xs, "points")
    if xs.ndim != len(group.shape) + 1 or len(xs) == 0:
        raise NotInGroupError(f"{group.name}.mean needs points of shape (N, "
                              f"{', '.join(map(str, group.shape))}) with N >= 1, got {xs.shape}")
    return group.check(xs)


def _rotation_mean(group: _SpecialOrthogonal, Rs: Array, w: Array, kind: str,
                   tol: float, maxiter: int) -> Array:
    """Extrinsic (eq. 13) or Karcher mean of the rotations ``Rs`` ``(N, n, n)``, weights ``w``.

    The Karcher iteration ``R ← R exp(Σ wᵢ log(Rᵀ Rᵢ))`` starts at the
    extrinsic mean and stops when the step is shorter than ``tol``; after
    ``maxiter`` steps it warns and returns the last iterate.
    """
    N, n = Rs.shape[0], Rs.shape[-1]
    mean = _project_so((w @ Rs.reshape(N, n * n)).reshape(n, n))
    if kind == "extrinsic":
        return mean
    size = np.inf
    for _ in range(maxiter):
        step = w @ group._log_kernel(_swap(mean) @ Rs)
        mean = mean @ group._exp_kernel(step)
        size = float(np.sqrt(step @ step))
        if size <= tol:
            return mean
    warnings.warn(f"{group.name}.mean(kind='intrinsic'): the Karcher iteration did not "
                  f"converge in {maxiter} steps (last step {size:.3g} rad > tol {tol:.1g}); "
                  "the points may be spread too widely for a unique mean",
                  RuntimeWarning, stacklevel=3)
    return mean


# ------------------------------------------------------------------- groups
class _SpecialOrthogonal(LieGroup):
    """What SO(2) and SO(3) share: the bi-invariant metric ``‖log(R1ᵀR2)‖_F``.

    Subclasses set ``n``, ``dim``, ``charts`` and the four kernels.
    """

    n: int
    _exp_kernel = staticmethod(_exp_so3)
    _log_kernel = staticmethod(_log_so3)
    _hat_kernel = staticmethod(_hat_so3)
    _vee_kernel = staticmethod(_vee_so3)

    def __init__(self) -> None:
        self.shape = (self.n, self.n)
        self.name = f"SO{self.n}"
        #: Diagonal of the metric in coordinates: ‖hat(v)‖_F² = 2|v|².
        self._metric = np.full(self.dim, 2.0)

    # ----------------------------------------------------------------- algebra
    def identity(self) -> Array:
        return np.eye(self.n)

    def compose(self, a: ArrayLike, b: ArrayLike) -> Array:
        """Matrix product ``a @ b``, broadcasting over leading dimensions.

        No re-projection: each product adds ~1e-16 to ``‖RᵀR − I‖``, so a chain
        of k products drifts by about ``k·1e-16`` (10,000 products: ~1e-13).
        Call :meth:`project` on the result of a long chain (every few thousand
        products, or once at the end) to return to the group to ~1e-15; it
        moves the matrix only by its own drift.
        """
        return np.matmul(self._member(a), self._member(b), dtype=float)

    def inverse(self, a: ArrayLike) -> Array:
        """Transpose ``aᵀ`` (a new array)."""
        return np.ascontiguousarray(_swap(np.asarray(self._member(a), dtype=float)))

    def hat(self, v: ArrayLike) -> Array:
        """Skew matrix ``(..., n, n)`` of the coordinates ``v`` ``(..., dim)`` (eq. 7)."""
        return self._hat_kernel(self._check_coords(v))

    def vee(self, X: ArrayLike, tol: float = CHECK_TOL) -> Array:
        """Coordinates ``(..., dim)`` of the skew matrix ``X`` (lower-triangle entries).

        Raises
        ------
        ValueError
            If ``‖X + Xᵀ‖_F`` exceeds ``tol · max(1, ‖X‖_F)``: ``X`` is not in so(n).
        """
        X = self._check_shape(X, "Lie-algebra matrix")
        _raise_if_not_skew(self.name, X, tol)
        return self._vee_kernel(X)

    def exp(self, v: ArrayLike) -> Array:
        """Rotation(s) ``exp(hat(v))``, shape ``(..., n, n)`` (eq. 4)."""
        return self._exp_kernel(self._check_coords(v))

    def log(self, x: ArrayLike) -> Array:
        """Coordinates ``(..., dim)`` of the principal logarithm, angle in [0, π] (eq. 5).

        Validates ``x`` with :meth:`check` first.
        """
        return self._log_kernel(self._member(x))

    # ---------------------------------------------------------------- geometry
    def exp_at(self, base: ArrayLike, v: ArrayLike) -> Array:
        """``base · exp(v)`` — the geodesic step of the bi-invariant metric (eq. 9)."""
        return np.matmul(self._member(base), self._exp_kernel(self._coords(v)))

    def log_at(self, base: ArrayLike, x: ArrayLike) -> Array:
        """``log(baseᵀ x)``, the inverse of :meth:`exp_at` (eqs. 8–9)."""
        base, x = self._member(base), self._member(x)
        return self._log_kernel(np.matmul(_swap(np.asarray(base, dtype=float)), x))

    def norm(self, v: ArrayLike) -> Array:
        """``‖hat(v)‖_F = √2 |v|``: √2 times the rotation angle (eq. 6).

        The inherited :meth:`distance` is then the bi-invariant
        ``‖log(aᵀ b)‖_F = √2 · angle(aᵀ b)``, in [0, √2 π].
        """
        v = np.asarray(v, dtype=float)
        return np.sqrt((v * v) @ self._metric)

    def mean(self, xs: ArrayLike, weights: ArrayLike | None = None,
             kind: str = "extrinsic", *, tol: float = KARCHER_TOL,
             maxiter: int = KARCHER_MAXITER) -> Array:
        """Mean rotation of ``xs``, shape ``(N, n, n)``.

        Parameters
        ----------
        xs : array, shape ``(N, n, n)``
            Rotations (checked with :meth:`check`, except on :attr:`unchecked`).
        weights : array, shape ``(N,)``, optional
            Non-negative weights (uniform by default).
        kind : {"extrinsic", "intrinsic"}
            ``"extrinsic"``: Moakher's mean (eqs. 11–13), the projection of
            ``Σ wᵢ Rᵢ`` onto SO(n), which minimises ``Σ wᵢ ‖R − Rᵢ‖_F²``
            (equal to ``scipy``'s ``Rotation.mean``). Unique unless that sum
            is rank-deficient (points spread over more than a half turn).
            ``"intrinsic"``: the Karcher mean, minimiser of ``Σ wᵢ d(R, Rᵢ)²``,
            by the fixed-point iteration ``R ← R exp(Σ wᵢ log(Rᵀ Rᵢ))``
            started at the extrinsic mean (unique and convergent when the
            points lie in a ball of radius π/2).
        tol : float
            Intrinsic only: stop when the correction step is shorter (radians).
        maxiter : int
            Intrinsic only: iteration cap; reaching it warns (RuntimeWarning)
            and returns the last iterate.

        Returns
        -------
        array, shape ``(n, n)``
        """
        _check_kind(kind)
        xs = _check_points(self, xs)
        return _rotation_mean(self, xs, _weights(weights, len(xs)), kind, tol, maxiter)

    def project(self, m: ArrayLike) -> Array:
        """Nearest rotation(s) to the matrices ``m`` ``(..., n, n)``, Frobenius norm (eq. 13)."""
        return _project_so(self._check_shape(m, "matrix"))

    def check(self, x: ArrayLike, tol: float = CHECK_TOL) -> Array:
        """Return ``x`` as a float array if it is a rotation (or a batch of them).

        Raises
        ------
        NotInGroupError
            Wrong shape, NaN/inf, ``‖RᵀR − I‖_F > tol``, or ``det R < 0``
            (a reflection); the message names the defect and its size.
        """
        if fast_members(x, self.shape, lambda e: _is_rotation_fast(e, tol)):
            return x
        x = self._check_shape(x)
        _raise_if_not_rotation(self.name, x, tol, hint=self._project_hint())
        return x

    def random(self, rng: int | np.random.Generator | None = None,
               scale: float | None = 1.0, size: int | None = None) -> Array:
        """Random rotation(s), shape ``(n, n)`` or ``(size, n, n)``.

        ``scale`` finite: ``exp(scale · z)`` with standard normal coordinates
        z (concentrated around the identity). ``scale=None`` or ``inf``: the
        uniform (Haar) distribution, as the projection onto SO(n) of a matrix
        with standard normal entries — Haar because that projection commutes
        with left rotations and the Gaussian is rotation invariant.
        """
        rng = as_rng(rng)
        if scale is not None and np.isnan(scale):
            raise ValueError(f"{self.name}.random: scale must be a number, None or inf, got nan")
        if scale is not None and np.isfinite(scale):
            return super().random(rng, scale, size)
        shape = self.shape if size is None else (size,) + self.shape
        return _project_so(rng.standard_normal(shape))


class SO2(_SpecialOrthogonal):
    """The planar rotations SO(2): 2×2 rotation matrices, one coordinate θ.

    Coordinates have shape ``(..., 1)``: ``exp([θ]) = [[cos θ, −sin θ],
    [sin θ, cos θ]]``; ``log`` returns θ ∈ (−π, π]. The chart ``"angle"`` is
    the same θ. The distance is ``√2 |θ₂ − θ₁|`` (angle difference wrapped
    to [0, π]), the Frobenius norm of ``log(R1ᵀR2)``.

    Examples
    --------
    >>> import numpy as np
    >>> from liegeo import SO2
    >>> g = SO2()
    >>> float(g.log(g.exp([3.0]) @ g.exp([1.0]))[0])  # 4 rad wraps to 4 − 2π
    -2.2831853071795867
    """

    n = 2
    dim = 1
    charts = ("angle",)
    space_dim = 2
    view = "planar"
    _exp_kernel = staticmethod(_exp_so2)
    _log_kernel = staticmethod(_log_so2)
    _hat_kernel = staticmethod(_hat_so2)
    _vee_kernel = staticmethod(_vee_so2)

    def to_coords(self, x: ArrayLike, chart: str | None = None) -> Array:
        """The angle θ ∈ (−π, π] of ``x``, shape ``(..., 1)``."""
        self._chart(chart)
        return _log_so2(self.check(x))

    def from_coords(self, q: ArrayLike, chart: str | None = None) -> Array:
        """The rotation by the angle ``q`` ``(..., 1)`` (any real θ)."""
        self._chart(chart)
        return _exp_so2(self._check_coords(q))

    def coord_names(self, chart: str | None = None) -> tuple[str, ...]:
        """``("θ (rad)",)``."""
        self._chart(chart)
        return ("θ (rad)",)


class SO3(_SpecialOrthogonal):
    """The 3-D rotations SO(3): 3×3 rotation matrices, rotation-vector coordinates.

    ``exp(w)`` rotates by ``|w|`` radians about ``w/|w|`` (Rodrigues, eq. 4);
    ``log`` returns the rotation vector with angle in [0, π] (eq. 5), accurate
    near the identity and near π (see the module docstring for how). The
    distance ``‖log(R1ᵀR2)‖_F = √2·angle`` is bi-invariant (eq. 6).

    Chart ``"euler-zyx"``: ``q = (ψ, θ, φ)`` with ``R = Rz(ψ) Ry(θ) Rx(φ)``
    (yaw about z, then pitch about the new y, then roll about the newest x:
    intrinsic z-y'-x'', scipy's ``Rotation.from_euler("ZYX", q)``), with
    ψ, φ ∈ (−π, π] and θ ∈ [−π/2, π/2]. At θ = ±π/2 (gimbal lock) only
    ψ ∓ φ is defined; :meth:`to_coords` then sets φ = 0 and warns.

    Examples
    --------
    >>> import numpy as np
    >>> from liegeo import SO3
    >>> g = SO3()
    >>> R = g.exp([0.0, 0.0, np.pi / 2])          # quarter turn about z
    >>> np.round(R @ [1.0, 0.0, 0.0], 12) + 0.0
    array([0., 1., 0.])
    >>> float(g.distance(g.identity(), R) / np.sqrt(2))  # the angle
    1.5707963267948966
    """

    n = 3
    dim = 3
    charts = ("euler-zyx",)
    space_dim = 3
    view = "rotation"

    def to_coords(self, x: ArrayLike, chart: str | None = None) -> Array:
        """ZYX Euler angles ``(ψ, θ, φ)`` of ``x``, shape ``(..., 3)``, radians.

        Warns (UserWarning) at gimbal lock, ``cos θ < GIMBAL_TOL``, where φ is set to 0.
        """
        self._chart(chart)
        R = self._member(x)
        if R.ndim == 2:                      # one element: compiled, unless at gimbal lock
            angles, cos_pitch = euler_zyx_angles(np.ascontiguousarray(R, dtype=float))
            if cos_pitch >= GIMBAL_TOL:
                return angles
        cos_pitch = np.hypot(R[..., 0, 0], R[..., 1, 0])
        pitch = np.arctan2(-R[..., 2, 0], cos_pitch)
        locked = cos_pitch < GIMBAL_TOL
        yaw = np.where(locked, np.arctan2(-R[..., 0, 1], R[..., 1, 1]),
                       np.arctan2(R[..., 1, 0], R[..., 0, 0]))
        roll = np.where(locked, 0.0, np.arctan2(R[..., 2, 1], R[..., 2, 2]))
        if np.any(locked):
            warnings.warn("SO3 euler-zyx chart: gimbal lock (pitch = ±π/2): yaw and roll "
                          "turn about the same axis, roll set to 0", UserWarning, stacklevel=2)
        return np.stack([yaw, pitch, roll], axis=-1)

    def from_coords(self, q: ArrayLike, chart: str | None = None) -> Array:
        """Rotation ``Rz(ψ) Ry(θ) Rx(φ)`` of the Euler angles ``q = (ψ, θ, φ)`` ``(..., 3)``."""
        self._chart(chart)
        q = self._coords(q)
        if q.ndim == 1 and q.shape[0] == 3:          # one element: compiled
            return euler_zyx_matrix(q)
        q = self._check_coords(q)
        cz, cy, cx = np.cos(q[..., 0]), np.cos(q[..., 1]), np.cos(q[..., 2])
        sz, sy, sx = np.sin(q[..., 0]), np.sin(q[..., 1]), np.sin(q[..., 2])
        R = np.empty(q.shape[:-1] + (3, 3))
        R[..., 0, 0], R[..., 0, 1], R[..., 0, 2] = cz * cy, cz * sy * sx - sz * cx, \
            cz * sy * cx + sz * sx
        R[..., 1, 0], R[..., 1, 1], R[..., 1, 2] = sz * cy, sz * sy * sx + cz * cx, \
            sz * sy * cx - cz * sx
        R[..., 2, 0], R[..., 2, 1], R[..., 2, 2] = -sy, cy * sx, cy * cx
        return R

    def coord_names(self, chart: str | None = None) -> tuple[str, ...]:
        """``("ψ (rad)", "θ (rad)", "φ (rad)")``: yaw, pitch and roll of the ZYX chart."""
        self._chart(chart)
        return ("ψ (rad)", "θ (rad)", "φ (rad)")
