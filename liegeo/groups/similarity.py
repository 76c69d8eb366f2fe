"""The similarity groups Sim(2) and Sim(3): rotation, isotropic scale and translation.

Elements are homogeneous matrices ``X = [[s R, t], [0, 1]]``, shape
``(..., n+1, n+1)``, with ``R ∈ SO(n)``, scale ``s > 0`` and ``t ∈ Rⁿ``; they
map a point ``x`` to ``s R x + t``. Lie-algebra coordinates are
``(w…, σ, u…)`` — rotation first, then the log-scale σ, then the translation
(Sim(2): ``(θ, σ, ux, uy)``, Sim(3): ``(w1, w2, w3, σ, u1, u2, u3)``) — and
``hat(w, σ, u) = [[hat(w) + σ I, u], [0, 0]]``.

As in :mod:`liegeo.groups.rigid`, two exponentials live here:

* :meth:`~_Similarity.exp` / :meth:`~_Similarity.log` are the **group
  exponential** (MATH.md §6): ``exp(hat(w, σ, u)) = [[e^σ exp(w), V u], [0, 1]]``
  with ``V = ∫₀¹ e^{τσ} exp(τ hat(w)) dτ = A I + B W + C W²`` (Sophus'
  ``calcW`` in ``sim_details.hpp``, written once here for n = 2 and 3 by
  :func:`_sim_coefficients`).
* :meth:`~_Similarity.exp_at` / :meth:`~_Similarity.log_at`, hence
  ``distance``, ``geodesic``, ``mean`` and the optimiser, use the **product
  geometry** SO(n) × R₊ × Rⁿ, the SE(n) metric (10) with the log-scale added:
  ``d(X1, X2)² = ‖log(R1ᵀR2)‖_F² + n (log s2/s1)² + ‖t2 − t1‖²/L²``.
  The rotation and the log-scale weights are those of the Frobenius norm of
  the linear block ``hat(w) + σ I`` (``‖hat(w)‖_F² + n σ²``): on the linear
  part it is the bi-invariant metric of the rotation-and-scaling group. **choice**:
  the left-invariant metric ``‖log(X1⁻¹X2)‖`` of the group exponential is not
  used, because its one-parameter subgroups are not its geodesics and
  ``‖log(X1⁻¹X2)‖`` is then not a distance (no triangle inequality); the
  product metric is a Riemannian distance whose geodesics are the steps
  ``exp_at`` and which, as for SE(n), treats translation like the register's
  search units (L = 1 there). It is invariant under left multiplication by
  rigid motions and under right multiplication by rotations and scalings
  (not under left scaling, which scales translations, nor under right
  translation).
"""

from __future__ import annotations

import math
from abc import abstractmethod

import numpy as np
from numpy.typing import ArrayLike

from liegeo.errors import NotInGroupError
from liegeo.groups.base import CHECK_TOL, Array, LieGroup, as_rng, fast_members
from liegeo.groups.rotations import (
    KARCHER_MAXITER,
    KARCHER_TOL,
    SO2,
    SO3,
    _check_kind,
    _check_points,
    _hat_so2,
    _hat_so3,
    _is_rotation_fast,
    _norm3,
    _project_so,
    _raise_if_not_rotation,
    _raise_if_not_skew,
    _rotation_mean,
    _sinc,
    _swap,
    _vee_so2,
    _vee_so3,
    _weights,
)

#: Below this modulus of ``λ = σ + iθ`` the coefficients A, B, C of V come
#: from their power series (no 0/0 at σ = 0 or θ = 0, no cancellation near
#: λ = 0). Above it the closed forms lose at most a few ulp (checked against
#: 80-digit arithmetic on a grid of σ ∈ [−30, 30], θ ∈ [0, π]: MATH.md §6).
SERIES_RADIUS = 1.0

#: Terms of the power series used for ``|λ| ≤`` :data:`SERIES_RADIUS`: the
#: first omitted term of C is below ``k²|λ|^(k−2)/(k+1)! < 1e-18`` at k = 22.
SERIES_TERMS = 22


# ------------------------------------------------------------------ kernels
def _sim_coefficients(sigma: Array, theta: Array) -> tuple[Array, Array, Array]:
    """Coefficients of ``V = ∫₀¹ e^{τσ} exp(τW) dτ = A I + B W + C W²``, ``θ = |w|``.

    ``A = (e^σ − 1)/σ``, ``B = (1/θ)∫ e^{τσ} sin τθ dτ``,
    ``C = (1/θ²)∫ e^{τσ} (1 − cos τθ) dτ``, valid for n = 2 and n = 3 (in
    the plane ``W² = −θ² I``). With ``λ = σ + iθ`` and ``z = (e^λ − 1)/λ``,
    ``B = Im z/θ`` and ``C = (A − Re z)/θ²``; both are written without the
    division by θ (MATH.md §6):

    * ``B = (σ e^σ sinc θ + 1 − e^σ cos θ)/(σ² + θ²)``,
    * ``C = (σ e^σ sinc²(θ/2)/2 + A − e^σ sinc θ)/(σ² + θ²)``,

    and for ``|λ| ≤`` :data:`SERIES_RADIUS` from ``z = Σ λᵏ/(k+1)!`` by the
    real recurrence ``λᵏ = Pₖ + iθQₖ``, ``(σᵏ − Pₖ) = θ²Rₖ``:
    ``A = Σ σᵏ/(k+1)!``, ``B = Σ Qₖ/(k+1)!``, ``C = Σ Rₖ/(k+1)!``.

    Parameters
    ----------
    sigma, theta : array, shape ``(...)``
        Log-scale and rotation angle (θ ≥ 0; a sign is ignored: A, B, C are even in θ).

    Returns
    -------
    A, B, C : arrays of shape ``(...)``
    """
    sigma, theta = np.broadcast_arrays(np.asarray(sigma, float), np.abs(np.asarray(theta, float)))
    small = np.hypot(sigma, theta) <= SERIES_RADIUS
    # series on the small arguments (0 elsewhere, where its value is discarded)
    s, t2 = np.where(small, sigma, 0.0), np.where(small, theta, 0.0) ** 2
    P, Q, R, S = np.ones_like(s), np.zeros_like(s), np.zeros_like(s), np.ones_like(s)
    A_s, B_s, C_s = np.zeros_like(s), np.zeros_like(s), np.zeros_like(s)
    f = 1.0
    for k in range(SERIES_TERMS):
        f /= k + 1
        A_s += f * S
        B_s += f * Q
        C_s += f * R
        P, Q, R, S = s * P - t2 * Q, P + s * Q, s * R + Q, s * S
    # closed forms on the large arguments (σ = 2 elsewhere, where the value is discarded)
    s, t = np.where(small, 2.0, sigma), np.where(small, 0.0, theta)
    E = np.exp(s)
    A_c = np.divide(np.expm1(s), s, out=np.ones_like(s), where=s != 0.0)
    sinc, sinc_half = _sinc(t), _sinc(0.5 * t)
    rho2 = s * s + t * t
    e_cos_m1 = np.expm1(s) * np.cos(t) - 0.5 * (t * sinc_half) ** 2     # e^σ cos θ − 1
    B_c = (s * E * sinc - e_cos_m1) / rho2
    C_c = (0.5 * s * E * sinc_half ** 2 + A_c - E * sinc) / rho2
    return (np.where(small, A_s, A_c), np.where(small, B_s, B_c), np.where(small, C_s, C_c))


def _sim_inverse_coefficients(A: Array, B: Array, C: Array,
                              theta: Array) -> tuple[Array, Array, Array]:
    """Coefficients of ``V⁻¹ = α I + β W + γ W²`` from those of V (MATH.md §6).

    V acts as A on the rotation axis and as the complex number
    ``z = (A − Cθ²) + iBθ`` in the plane of rotation, so
    ``α = 1/A``, ``β = −B/|z|²``, ``γ = (B² − C Re z)/(A |z|²)``: no division
    by θ. ``z ≠ 0`` for θ < 2π or σ ≠ 0, so V is invertible on the image of log.
    """
    re = A - C * theta * theta
    im = B * theta
    z2 = re * re + im * im
    return 1.0 / A, -B / z2, (B * B - C * re) / (A * z2)


def _apply(W: Array, a: Array, b: Array, c: Array, x: Array) -> Array:
    """``(a I + b W + c W²) x``, ``W`` ``(..., n, n)``, ``x`` ``(..., n)``."""
    Wx = (W @ x[..., None])[..., 0]
    WWx = (W @ Wx[..., None])[..., 0]
    return a[..., None] * x + b[..., None] * Wx + c[..., None] * WWx


def _assemble(M: Array, t: Array) -> Array:
    """Homogeneous matrices ``[[M, t], [0, 1]]`` (broadcasting M and t)."""
    n = t.shape[-1]
    batch = np.broadcast_shapes(M.shape[:-2], t.shape[:-1])
    X = np.zeros(batch + (n + 1, n + 1))
    X[..., :n, :n] = M
    X[..., :n, n] = t
    X[..., n, n] = 1.0
    return X


def _is_similarity_fast(T: list, tol: float) -> bool:
    """One 3×3 or 4×4 ``T`` (nested lists) passing :meth:`_Similarity.check`: last row
    ``[0, …, 0, 1]`` to ``tol``, a non-zero linear block M and ``M/s`` a rotation
    (:func:`_is_rotation_fast`) with ``s = ‖M‖_F/√n``; False for NaN/inf."""
    *rows, last = T
    n = len(rows)
    if not (max(abs(c) for c in last[:n]) <= tol and abs(last[n] - 1.0) <= tol
            and math.isfinite(sum(r[n] for r in rows))):
        return False
    s = math.sqrt(sum(c * c for r in rows for c in r[:n]) / n)
    if not (s > 0.0 and math.isfinite(s)):
        return False
    return _is_rotation_fast([[c / s for c in r[:n]] for r in rows], tol)


def _scale_of(M: Array) -> Array:
    """Scale ``s = ‖M‖_F/√n`` of linear blocks ``M = s R`` ``(..., n, n)``, shape ``(...)``."""
    return np.sqrt(np.sum(M * M, axis=(-2, -1)) / M.shape[-1])


# ------------------------------------------------------------------- groups
class _Similarity(LieGroup):
    """What Sim(2) and Sim(3) share (module docstring): group exp, product geometry."""

    rot: SO2 | SO3
    n: int
    has_translation = True
    view = None
    #: Names (with units) of the rotation chart's coordinates.
    _rot_names: tuple[str, ...]

    def __init__(self, length_scale: float = 1.0) -> None:
        L = float(length_scale)
        if not (math.isfinite(L) and L > 0.0):
            raise ValueError(f"{type(self).__name__}: length_scale must be a positive finite "
                             f"length (units of the translation), got {length_scale!r}")
        self.length_scale = L
        self.dim = self.rot.dim + 1 + self.n
        self.shape = (self.n + 1, self.n + 1)
        self.name = f"Sim{self.n}"
        #: Diagonal of the metric in coordinates: 2 per rotation, n for σ, 1/L² per translation.
        self._metric = np.r_[np.full(self.rot.dim, 2.0), float(self.n), np.full(self.n, L ** -2)]

    def __repr__(self) -> str:
        return f"{type(self).__name__}(length_scale={self.length_scale!r})"

    def _split(self, v: Array) -> tuple[Array, Array, Array]:
        k = self.rot.dim
        return v[..., :k], v[..., k], v[..., k + 1:]

    # ----------------------------------------------------------------- algebra
    def identity(self) -> Array:
        return np.eye(self.n + 1)

    def compose(self, a: ArrayLike, b: ArrayLike) -> Array:
        """Matrix product ``a @ b`` (apply ``b`` first), broadcasting; no re-projection."""
        return np.matmul(self._member(a), self._member(b), dtype=float)

    def inverse(self, a: ArrayLike) -> Array:
        """``[[Rᵀ/s, −Rᵀt/s], [0, 1]]``, computed as ``M⁻¹ = Mᵀ/s²`` for ``M = sR``."""
        a = np.asarray(self._member(a), dtype=float)
        n = self.n
        M = a[..., :n, :n]
        Minv = _swap(M) / (np.sum(M * M, axis=(-2, -1)) / n)[..., None, None]
        return _assemble(Minv, -(Minv @ a[..., :n, n, None])[..., 0])

    def hat(self, v: ArrayLike) -> Array:
        """``[[hat(w) + σ I, u], [0, 0]]`` ``(..., n+1, n+1)`` of ``v = (w, σ, u)``."""
        v = self._check_coords(v)
        w, sigma, u = self._split(v)
        n = self.n
        X = np.zeros(v.shape[:-1] + self.shape)
        X[..., :n, :n] = self._hat_rot(w) + sigma[..., None, None] * np.eye(n)
        X[..., :n, n] = u
        return X

    def vee(self, X: ArrayLike, tol: float = CHECK_TOL) -> Array:
        """Coordinates ``(w, σ, u)`` of ``X`` (inverse of :meth:`hat`): σ = tr(block)/n.

        Raises
        ------
        ValueError
            The linear block minus ``σ I`` is not skew, or the last row is not
            zero (max entry > ``tol · max(1, ‖X‖_F)``).
        """
        X = self._check_shape(X, "Lie-algebra matrix")
        n = self.n
        sigma = np.trace(X[..., :n, :n], axis1=-2, axis2=-1) / n
        K = X[..., :n, :n] - sigma[..., None, None] * np.eye(n)
        _raise_if_not_skew(self.name, K, tol)
        last = np.max(np.abs(X[..., n, :]))
        if last > tol * max(1.0, float(np.max(np.sqrt(np.sum(X * X, axis=(-2, -1)))))):
            raise ValueError(f"{self.name}: not in the Lie algebra: the last row must be zero, "
                             f"got max |entry| = {last:.3g}")
        return np.concatenate([self._vee_rot(K), sigma[..., None], X[..., :n, n]], axis=-1)

    def exp(self, v: ArrayLike) -> Array:
        """Group exponential ``[[e^σ exp(w), V(σ, w) u], [0, 1]]`` (MATH.md §6).

        This is *not* the step :meth:`exp_at` the optimiser takes.
        """
        v = self._check_coords(v)
        w, sigma, u = self._split(v)
        A, B, C = _sim_coefficients(sigma, self._angle(w))
        M = np.exp(sigma)[..., None, None] * self.rot._exp_kernel(w)
        return _assemble(M, _apply(self._hat_rot(w), A, B, C, u))

    def log(self, x: ArrayLike) -> Array:
        """Inverse of :meth:`exp`: ``(w, σ, V⁻¹ t)`` with ``σ = log s``, angle in [0, π].

        Validates ``x`` with :meth:`check` first (not on :attr:`unchecked`). At a
        rotation angle of exactly π both rotation vectors ±π·axis are logarithms; the
        one returned is the rotation group's (deterministic), with its own V⁻¹ t.
        """
        x = np.asarray(self._member(x), dtype=float)
        n = self.n
        M = x[..., :n, :n]
        s = _scale_of(M)
        w = self.rot._log_kernel(M / s[..., None, None])
        sigma = np.log(s)
        theta = self._angle(w)
        a, b, c = _sim_inverse_coefficients(*_sim_coefficients(sigma, theta), theta)
        u = _apply(self._hat_rot(w), a, b, c, x[..., :n, n])
        return np.concatenate([w, sigma[..., None], u], axis=-1)

    # ---------------------------------------------------------------- geometry
    def exp_at(self, base: ArrayLike, v: ArrayLike) -> Array:
        """Product-geometry step: ``[[s_b e^σ R_b exp(w), t_b + u], [0, 1]]``."""
        base = np.asarray(self._member(base), dtype=float)
        v = self._coords(v)
        w, sigma, u = self._split(v)
        n = self.n
        step = np.exp(sigma)[..., None, None] * self.rot._exp_kernel(w)
        return _assemble(base[..., :n, :n] @ step, base[..., :n, n] + u)

    def log_at(self, base: ArrayLike, x: ArrayLike) -> Array:
        """Inverse of :meth:`exp_at`: ``(log(R_bᵀ R_x), log(s_x/s_b), t_x − t_b)``."""
        base = np.asarray(self._member(base), dtype=float)
        x = np.asarray(self._member(x), dtype=float)
        n = self.n
        Mb, Mx = base[..., :n, :n], x[..., :n, :n]
        sb, sx = _scale_of(Mb), _scale_of(Mx)
        w = self.rot._log_kernel((_swap(Mb) @ Mx) / (sb * sx)[..., None, None])
        sigma = np.log(sx / sb)
        return np.concatenate([w, np.broadcast_to(sigma, w.shape[:-1])[..., None],
                               x[..., :n, n] - base[..., :n, n]], axis=-1)

    def norm(self, v: ArrayLike) -> Array:
        """``√(2|w|² + n σ² + |u|²/L²) = √(‖hat(w) + σI‖_F² + |u|²/L²)``.

        The inherited :meth:`distance` is then the product distance
        ``√(‖log(R_aᵀR_b)‖_F² + n log²(s_b/s_a) + ‖t_b − t_a‖²/L²)``.
        """
        v = np.asarray(v, dtype=float)
        return np.sqrt((v * v) @ self._metric)

    def mean(self, xs: ArrayLike, weights: ArrayLike | None = None,
             kind: str = "extrinsic", *, tol: float = KARCHER_TOL,
             maxiter: int = KARCHER_MAXITER) -> Array:
        """Mean similarity: rotation mean, geometric mean of the scales, mean translation.

        Parameters
        ----------
        xs : array, shape ``(N, n+1, n+1)``
        weights : array, shape ``(N,)``, optional
        kind : {"extrinsic", "intrinsic"}
            Kind of the rotation mean (see ``SO3.mean``: Moakher's projected
            mean or the Karcher mean). The scale and translation parts are
            the same for both kinds: ``exp(Σ wᵢ log sᵢ)`` and ``Σ wᵢ tᵢ``, the
            exact minimisers of the product metric's flat factors, so
            ``"intrinsic"`` is the Karcher mean of the product metric. The
            mean is equivariant under left multiplication by any similarity
            and under right multiplication by rotations and scalings.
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
        M = xs[:, :n, :n]
        s = _scale_of(M)
        R = _rotation_mean(self.rot, M / s[:, None, None], w, kind, tol, maxiter)
        return _assemble(np.exp(w @ np.log(s)) * R, w @ xs[:, :n, n])

    def project(self, m: ArrayLike) -> Array:
        """Nearest similarity: ``s R`` minimising ``‖M − s R‖_F`` for the linear block M.

        ``R`` is the nearest rotation to M (SVD, eq. 13) and ``s = tr(RᵀM)/n``
        (the optimal scale for that R, the mean of the singular values with
        the smallest one's sign flipped when det M < 0: Umeyama's scale); the
        translation column is kept and the last row reset to ``[0, …, 0, 1]``.

        Raises
        ------
        NotInGroupError
            Wrong shape or NaN/inf.
        ValueError
            ``tr(RᵀM) ≤ 0`` (e.g. M = 0 or a scaled reflection): no positive
            scale is nearest.
        """
        m = self._check_shape(m, "matrix")
        n = self.n
        M = m[..., :n, :n]
        R = _project_so(M)
        s = np.sum(R * M, axis=(-2, -1)) / n
        if np.any(~(s > 0.0)):
            raise ValueError(f"{self.name}.project: the linear block has no nearest similarity "
                             f"(optimal scale tr(RᵀM)/n = {float(np.min(s)):.3g} ≤ 0; is it zero "
                             "or a scaled reflection?)")
        return _assemble(s[..., None, None] * R, m[..., :n, n])

    def check(self, x: ArrayLike, tol: float = CHECK_TOL) -> Array:
        """Return ``x`` as a float array if it is a similarity (or a batch of them).

        The linear block M is divided by ``s = ‖M‖_F/√n`` and ``R = M/s`` must
        be a rotation within ``tol`` — a test relative to the scale.

        Raises
        ------
        NotInGroupError
            Wrong shape, NaN/inf, last row not ``[0, …, 0, 1]`` (max deviation
            > tol), a zero linear block, or ``M/s`` not a rotation.
        """
        if fast_members(x, self.shape, lambda e: _is_similarity_fast(e, tol)):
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
        M = x[..., :n, :n]
        s = _scale_of(M)
        if np.any(s == 0.0):
            raise NotInGroupError(f"{self.name}: not a group element: the linear block is zero "
                                  f"(scale 0){self._project_hint()}")
        _raise_if_not_rotation(self.name, M / s[..., None, None], tol, what="(M/s)",
                               hint=self._project_hint())
        return x

    def random(self, rng: int | np.random.Generator | None = None,
               scale: float = 1.0, size: int | None = None) -> Array:
        """Random similarities ``exp_at(I, scale·z)``, z standard normal: rotation
        ``exp(scale·z_w)``, scale ``e^(scale·z_σ)``, translation ``scale·L·z_u``."""
        if scale is None or not np.isfinite(scale):
            raise ValueError(f"{self.name}.random needs a finite scale: scales and translations "
                             "have no uniform distribution")
        rng = as_rng(rng)
        shape = (self.dim,) if size is None else (size, self.dim)
        z = scale * rng.standard_normal(shape)
        z[..., self.rot.dim + 1:] *= self.length_scale
        return self.exp_at(self.identity(), z)

    # ------------------------------------------------------ local coordinates
    def to_coords(self, x: ArrayLike, chart: str | None = None) -> Array:
        """The rotation chart's coordinates of R, then ``log s``, then the translation t."""
        self._chart(chart)
        x = self.check(x)
        n = self.n
        M = x[..., :n, :n]
        s = _scale_of(M)
        q = self.rot.to_coords(M / s[..., None, None])
        return np.concatenate([q, np.log(s)[..., None], x[..., :n, n]], axis=-1)

    def from_coords(self, q: ArrayLike, chart: str | None = None) -> Array:
        """Inverse of :meth:`to_coords`: ``[[e^σ R(q_rot), t], [0, 1]]``."""
        self._chart(chart)
        q = self._check_coords(q)
        q_rot, sigma, t = self._split(q)
        return _assemble(np.exp(sigma)[..., None, None] * self.rot.from_coords(q_rot), t)

    def coord_names(self, chart: str | None = None) -> tuple[str, ...]:
        """The rotation chart's names, ``log s`` (no unit), then ``t_x, t_y[, t_z]``."""
        self._chart(chart)
        return self._rot_names + ("$\\log s$",) + tuple(
            f"$t_{a}$ (length units)" for a in "xyz"[:self.n])

    @abstractmethod
    def _angle(self, w: Array) -> Array:
        """Rotation angle ``|w| ≥ 0`` of the rotation coordinates, shape ``(...)``."""


class Sim2(_Similarity):
    """Planar similarities Sim(2): 3×3 matrices ``[[s Rot(θ), t], [0, 1]]``, 4 coordinates.

    Coordinates ``(θ, σ, ux, uy)`` with ``s = e^σ``; chart
    ``"angle+log-scale+t"``: ``(θ, log s, tx, ty)``, θ ∈ (−π, π]. See the
    module docstring for the group exponential and the product metric.

    Parameters
    ----------
    length_scale : float
        L of the metric, in the units of the translation (as for SE(2)).

    Examples
    --------
    >>> import numpy as np
    >>> from liegeo import Sim2
    >>> g = Sim2()
    >>> x = g.from_coords([np.pi / 2, np.log(2.0), 1.0, 0.0])
    >>> np.round(x @ [1.0, 0.0, 1.0], 12) + 0.0   # (1, 0) ↦ 2·(0, 1) + (1, 0)
    array([1., 2., 1.])
    >>> round(float(g.distance(g.identity(), g.from_coords([0.0, 1.0, 0.0, 0.0])) ** 2), 12)
    2.0
    """

    rot = SO2()
    n = 2
    space_dim = 2
    charts = ("angle+log-scale+t",)
    _rot_names = ("θ (rad)",)
    _hat_rot = staticmethod(_hat_so2)
    _vee_rot = staticmethod(_vee_so2)

    def _angle(self, w: Array) -> Array:
        return np.abs(w[..., 0])


class Sim3(_Similarity):
    """Similarities Sim(3): 4×4 matrices ``[[s R, t], [0, 1]]``, 7 coordinates.

    Coordinates ``(w1, w2, w3, σ, u1, u2, u3)`` with ``s = e^σ``; chart
    ``"euler-zyx+log-scale+t"``: ``(ψ, θ, φ, log s, t1, t2, t3)`` with
    ``R = Rz(ψ) Ry(θ) Rx(φ)`` as in ``SO3``. See the module docstring for the
    group exponential and the product metric.

    Parameters
    ----------
    length_scale : float
        L of the metric, in the units of the translation (mm for images).

    Examples
    --------
    >>> import numpy as np
    >>> from liegeo import Sim3
    >>> g = Sim3()
    >>> v = np.array([0.0, 0.0, np.pi / 2, np.log(2.0), 1.0, 0.0, 0.0])
    >>> np.round(g.exp_at(g.identity(), v)[:3, 3], 12) + 0.0   # straight line
    array([1., 0., 0.])
    >>> round(float(np.linalg.det(g.exp(v)[:3, :3])), 12)       # s³
    8.0
    """

    rot = SO3()
    n = 3
    space_dim = 3
    charts = ("euler-zyx+log-scale+t",)
    _rot_names = ("ψ (rad)", "θ (rad)", "φ (rad)")
    _hat_rot = staticmethod(_hat_so3)
    _vee_rot = staticmethod(_vee_so3)

    def _angle(self, w: Array) -> Array:
        return _norm3(w)
