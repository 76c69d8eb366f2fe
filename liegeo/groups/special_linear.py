"""The special linear groups SL(2) and SL(3) (MATH.md §2, paper eqs. (14)–(27)).

SL(n) = {A : det A = 1} is the group of area- (volume-) preserving linear maps:
the affine part of an image registration once rotation, stretch and shear are
all allowed. Elements are ``(..., n, n)`` matrices.

Lie-algebra coordinates
-----------------------
sl(n) is the space of traceless matrices. The basis is chosen so that each
coordinate is one thing a student can see — a rotation, a stretch or a
symmetric shear — and the Nelder–Mead start simplex (steps along the basis
directions) moves along exactly those:

The course writes these coordinates ``v`` and keeps the letters θ, a, b (a1, a2,
b1, b2, b3 on SL(3)) for the Iwasawa chart, a different set of numbers.

* SL(2), ``v = (v1, v2, v3)``::

      hat(v) = v1 [[0, -1], [1, 0]]  +  v2 [[1, 0], [0, -1]]  +  v3 [[0, 1], [1, 0]]
             = [[v2, v3 - v1], [v3 + v1, -v2]]

  ``v1`` is a rotation angle in radians (``exp = Rot(v1)``), ``v2`` a logarithmic
  stretch (``exp = diag(e^v2, e^-v2)``), ``v3`` a symmetric shear (``exp`` stretches
  by ``e^±v3`` along the diagonals). The three basis matrices are orthogonal
  with Frobenius norm √2, so ``norm(v) = ‖hat(v)‖_F = √2 ‖v‖``.
* SL(3), ``v = (v1, …, v8)``::

      hat(v) = hat_so3(v1, v2, v3) + diag(v4, v5, -v4 - v5) + S(v6, v7, v8),
      S(s) = [[0, s1, s2], [s1, 0, s3], [s2, s3, 0]]

  ``(v1, v2, v3)`` is a rotation vector (radians), ``v4, v5`` the logarithmic
  stretches of the first two axes (the third takes up the volume), ``v6, v7, v8``
  symmetric shears of the axis pairs (x,y), (x,z), (y,z). The layout mirrors the
  Iwasawa chart (rotation, stretch, shear).

Numerics
--------
* SL(2) ``exp``: the closed form (19) with ``X² = δ I``, ``δ = −det X``; the
  cosh/cos coefficients switch to their Taylor series for ``|δ| < 1e-4``.
* SL(2) ``log``: its analytic inverse (MATH.md §2, :func:`_kernels_special_linear._log_2x2`): with
  ``A = cI + N`` and the discriminant ``q = h² + u l`` taken from the entries (not
  ``c² − 1`` from the trace, which loses sin² near a half turn),
  ``log A = f N``, ``f = atan2(√−q, c)/√−q`` or ``atanh(√q/c)/√q``. A real log
  exists iff ``q < 0`` or ``c > 0``, or ``A = −I`` (``log(−I) = (π, 0, 0)``, also
  returned within ``NEG_SCALAR_TOL`` of −I); otherwise :class:`NoRealLogError`.
* SL(3) ``exp``: scaling and squaring of a Taylor polynomial, compiled
  (:func:`_expm`; the tests compare with ``scipy.linalg.expm``), its truncation
  relative to the first-order term (a 1e-20 shear is kept). ``log``:
  inverse scaling and squaring — Denman–Beavers square roots (numpy) until
  ``‖A − I‖_F ≤ ISS_RADIUS``, each accepted only if its residual ``‖Y² − A‖``
  is at rounding level, then the Gregory series (compiled; near the identity,
  the optimiser's case, it is all there is, and ``log(a⁻¹ b)`` is one compiled
  call with the solve); where a root fails (an
  eigenvalue pair near −1: rotations by ≈ π and their conjugates) the real
  Schur form and the closed-form 2×2 log (:func:`_kernels_special_linear._logm_schur3`). A
  rotation by exactly π gets the real log ±π·axis; a matrix without any real
  logarithm (distinct negative eigenvalues, a negative Jordan block) raises
  :class:`NoRealLogError` with that reason. Three positive eigenvalues of a
  strongly non-normal matrix (where a root misses its residual test) take the
  same Schur route, the most isolated eigenvalue last. Matrix-level backward
  error ≤ 1e-10 relative up to π − 1e-9 (tests/test_group_edges.py, against
  scipy); the coordinates lose more where exp is ill-conditioned at the log, and
  ``log`` refuses them (:class:`LogPrecisionError`) beyond :data:`LOG_COORDS_TOL`
  (MATH.md §2).
* ``project(m, method="optimal")`` solves Proposition 1 (20)–(23) exactly, compiled
  (SVD and root finding); see :func:`_kernels_special_linear._nearest_unimodular_diagonal`.
  ``method="normalize"`` is (24)–(25).
* ``check``: ``|det − 1| ≤ tol · max(1, ‖A‖_F ‖cof A‖_F / n)``, relative to the
  entries (see :meth:`_SpecialLinear.check`).

Every public method checks membership (NotInGroupError naming the defect and
pointing to ``project``); ``SL3().unchecked`` skips that for trusted elements.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from liegeo.errors import LogPrecisionError, NoRealLogError
from liegeo.groups._kernels_rotations import (  # noqa: F401  (constants re-exported)
    _exp_so3,
    _hat_so3,
    _log_so3,
    _vee_so3,
)
from liegeo.groups._kernels_shared import (
    _batch3,
    _broadcast3,
    _fro,
    _left_divide,
    _solve_many,
    _swap,
)
from liegeo.groups._kernels_special_linear import (  # noqa: F401  (constants re-exported)
    _TAYLOR,
    DB_MAXITER,
    DB_TOL,
    EXP_SERIES_TOL,
    ISS_RADIUS,
    NEG_SCALAR_TOL,
    SQRT_RESIDUAL_TOL,
    _curve_points,
    _curve_sl2,
    _exp_sl2,
    _expm,
    _log_quotient_many,
    _log_quotient_sl2_many,
    _log_sl2,
    _logm_real,
    _project_sl_many,
)
from liegeo.groups.base import CHECK_TOL, Array, LieGroup, fast_members
from liegeo.groups.rotations import _check_points

#: Shooting for the Riemannian geodesic succeeds when ``‖A(1) − A2‖_F`` is below this.
SHOOTING_TOL = 1e-10

#: ``log`` refuses (LogPrecisionError) coordinates ``v`` whose round trip
#: ``‖exp(hat v) − A‖_F / ‖A‖_F`` exceeds this. The matrix-level logarithm meets 1e-10
#: (measured ≤ 3.8e-12 over 20000 exp(v), v ~ N(0, 3²) per coordinate, on SL(3)), but
#: rounding its coordinates is amplified by exp's condition number at log A: of those
#: 20000, 1339 round trips exceed 1e-10, 29 exceed 1e-6 (up to 1.4e-4). Below 1e-6 the
#: coordinates still pin A to six digits (1e-4 mm across a 100 mm field); above it they
#: may not name a matrix near A at all (MATH.md §2's SL(2) example: 111 where A has 1).
LOG_COORDS_TOL = 1e-6

#: Coordinates of a logarithm ``X`` with ``‖X‖_F`` above this are checked by a round trip
#: (one exp). Below it they need none: rounding them moves X by ≤ 1e-16 ‖X‖_F, which
#: moves exp X by at most ``e^‖X‖`` times that, < 3e-14 at 4 — the 1e-10 of MATH.md §2
#: holds there without a check (every simplex of the optimiser, the injectivity study out
#: to 1.5 per coordinate). Above it a strongly stretched conjugate of a rotation by nearly π
#: can have a log whose coordinates lose it: θ and b of SL(2) are then two numbers of
#: 1.6e6 whose sum must hold a 3e-6 (the MATH.md §2 example).
COORDS_CHECK_NORM = 4.0


def _cofactor(A: Array) -> Array:
    """Cofactor matrices ``cof A = det(A) A⁻ᵀ`` of ``(..., n, n)``, without an inverse for n ≤ 3.

    n = 2: ``[[d, −c], [−b, a]]``; n = 3: rows ``a₁ × a₂, a₂ × a₀, a₀ × a₁`` (rows aᵢ of A).
    """
    n = A.shape[-1]
    if n == 2:
        return np.stack([np.stack([A[..., 1, 1], -A[..., 1, 0]], -1),
                         np.stack([-A[..., 0, 1], A[..., 0, 0]], -1)], -2)
    if n == 3:
        r0, r1, r2 = A[..., 0, :], A[..., 1, :], A[..., 2, :]
        return np.stack([np.cross(r1, r2), np.cross(r2, r0), np.cross(r0, r1)], -2)
    return np.linalg.det(A)[..., None, None] * _swap(np.linalg.inv(A))


def _is_unimodular_fast(A: list, tol: float) -> bool:
    """The test of ``check`` for one 2×2 or 3×3 ``A`` as nested lists (~1 µs).

    False for NaN/inf (or entries beyond 1e150): the caller runs the full check.
    """
    if len(A) == 2:
        (a, b), (c, d) = A
        f2 = a * a + b * b + c * c + d * d               # ‖A‖_F² = ‖cof A‖_F² for n = 2
        return f2 < math.inf and abs(a * d - b * c - 1.0) <= tol * max(1.0, f2 / 2.0)
    (a, b, c), (d, e, f), (g, h, i) = A
    c0, c1, c2 = e * i - f * h, f * g - d * i, d * h - e * g          # cofactors of row 0
    c3, c4, c5 = h * c - i * b, i * a - g * c, g * b - h * a          # row 1
    c6, c7, c8 = b * f - c * e, c * d - a * f, a * e - b * d          # row 2
    f2 = a * a + b * b + c * c + d * d + e * e + f * f + g * g + h * h + i * i
    g2 = (c0 * c0 + c1 * c1 + c2 * c2 + c3 * c3 + c4 * c4 + c5 * c5
          + c6 * c6 + c7 * c7 + c8 * c8)
    det = a * c0 + b * c1 + c * c2
    return f2 * g2 < math.inf and abs(det - 1.0) <= tol * max(1.0, (f2 * g2) ** 0.5 / 3.0)


class ShootingError(ValueError):
    """Shooting for the Riemannian geodesic (MATH.md §2) did not reach the end point.

    Attributes
    ----------
    residual : float
        ``‖A(1) − A2‖_F`` of the best initial velocity found.
    """

    def __init__(self, message: str, residual: float):
        super().__init__(message)
        self.residual = residual


# ------------------------------------------------------------------ the groups
class _SpecialLinear(LieGroup):
    """Shared implementation of SL(n); subclasses fix ``n`` and the sl(n) basis."""

    charts = ("iwasawa",)
    n: int

    def __init__(self) -> None:
        n = self.n
        self.dim = n * n - 1
        self.shape = (n, n)
        self.name = f"SL{n}"
        H = self._hat(np.eye(self.dim)).reshape(self.dim, n * n)
        #: Gram matrix ``tr(hat(e_i)ᵀ hat(e_j))`` of the basis: ``‖hat(v)‖_F² = vᵀ G v``.
        self._gram = H @ H.T

    # ----------------------------------------------------------------- algebra
    def identity(self) -> Array:
        return np.eye(self.n)

    def compose(self, a: ArrayLike, b: ArrayLike) -> Array:
        """Matrix product ``a @ b``, broadcasting."""
        return np.matmul(self._member(a), self._member(b), dtype=float)

    def inverse(self, a: ArrayLike) -> Array:
        """Matrix inverse ``a⁻¹`` (the adjugate, since det a = 1)."""
        return np.linalg.inv(np.asarray(self._member(a), dtype=float))

    def hat(self, v: ArrayLike) -> Array:
        """Traceless matrix ``(..., n, n)`` of the coordinates ``v`` (basis: module docstring)."""
        return self._hat(self._check_coords(v))

    def norm(self, v: ArrayLike) -> Array:
        """``‖hat(v)‖_F = √(vᵀ G v)`` with the basis' Gram matrix ``G`` (MATH.md eqs. 6, 10).

        The coordinates are not re-checked on the unchecked view.
        """
        v = self._coords(v)
        return np.sqrt(np.add.reduce((v @ self._gram) * v, axis=-1))

    def vee(self, X: ArrayLike, tol: float = CHECK_TOL) -> Array:
        """Coordinates ``(..., dim)`` of the traceless matrix ``X``.

        Raises
        ------
        ValueError
            If ``|tr X|`` exceeds ``tol · max(1, ‖X‖_F)``: ``X`` is not in sl(n).
        """
        X = self._check_shape(X, "Lie-algebra element")
        tr = np.abs(np.trace(X, axis1=-2, axis2=-1))
        if np.any(tr > tol * np.maximum(1.0, _fro(X))):
            raise ValueError(f"{self.name}: not in sl({self.n}): |trace| = {np.max(tr):.3g} "
                             f"exceeds tolerance {tol:.1g}")
        return self._vee(X)

    def exp(self, v: ArrayLike) -> Array:
        """Group exponential of the coordinates ``v`` ``(..., dim)``: matrices ``(..., n, n)``.

        SL(2): the closed form (19); SL(3): scaling and squaring (module docstring).
        """
        return self._exp(self._hat(self._check_coords(v)))

    def log(self, x: ArrayLike) -> Array:
        """Coordinates ``(..., dim)`` of the principal logarithm of ``x`` ``(..., n, n)``.

        SL(2): the analytic inverse of (19); SL(3): inverse scaling and squaring.

        Raises
        ------
        NotInGroupError
            ``x`` has the wrong shape, non-finite entries or ``|det − 1| > CHECK_TOL``.
        NoRealLogError
            ``x`` has no real (principal) logarithm; the message says how many
            of the batch and gives the first one's trace.
        LogPrecisionError
            The logarithm exists but its coordinates cannot carry it in double
            precision: ``exp(hat v)`` would miss ``x`` by more than
            :data:`LOG_COORDS_TOL` (relative).
        """
        x = self._member(x)
        X = self._log_or_raise(x)
        v, carried = self._coords_of_log(X, x, np.ones(x.shape[:-2], dtype=bool))
        if not carried.all():
            bad = np.flatnonzero(~carried.ravel())
            size = float(_fro(X.reshape(-1, self.n, self.n)[bad[0]]))
            raise LogPrecisionError(
                f"{self.name}: {len(bad)} of {carried.size} matrices have a real logarithm "
                f"whose coordinates cannot carry it in double precision (first: index "
                f"{bad[0]}, ‖log A‖_F = {size:.3g}; exp of the rounded coordinates misses A by "
                f"more than {LOG_COORDS_TOL:g} relative): e.g. a strongly stretched conjugate "
                "of a rotation by nearly π; work with the matrices there (distance, geodesic)")
        return v

    def try_log(self, x: ArrayLike) -> tuple[Array, Array]:
        """Logarithm that reports failures element by element instead of raising.

        For studies over many matrices (:func:`liegeo.injectivity_study`).

        Returns
        -------
        v : array ``(..., dim)``
            Coordinates of ``log x``; NaN where there is no real logarithm, or where
            its coordinates cannot carry it (:meth:`log` raises LogPrecisionError).
        ok : bool array ``(...)``
            False exactly where ``v`` is NaN.
        """
        x = self._member(x)
        X, ok = self._log_matrix(x)
        v, carried = self._coords_of_log(X, x, ok)
        ok = ok & carried
        v[~ok] = np.nan
        return v, ok

    def _coords_of_log(self, X: Array, A: Array, ok: Array) -> tuple[Array, Array]:
        """``(vee(X), carried)``: ``carried`` False where ``‖X‖_F > COORDS_CHECK_NORM``
        (and ``ok``) and ``exp(hat(vee X))`` misses ``A`` by more than ``LOG_COORDS_TOL``
        (relative)."""
        v = self._vee(X)
        carried = np.ones(np.shape(ok), dtype=bool)
        big = np.asarray(ok) & (_fro(X) > COORDS_CHECK_NORM)
        if np.any(big):
            As = A.reshape(-1, self.n, self.n)
            idx = np.flatnonzero(big.ravel())
            err = _fro(self._exp(self._hat(v.reshape(-1, self.dim)[idx])) - As[idx]) / _fro(As[idx])
            flat = carried.reshape(-1)
            flat[idx] = err <= LOG_COORDS_TOL
            carried = flat.reshape(np.shape(ok))
        return v, carried

    def _log_or_raise(self, A: Array) -> Array:
        X, ok = self._log_matrix(A)
        self._raise_if_no_log(A, ok)
        return X

    def _raise_if_no_log(self, A: Array, ok: Array) -> None:
        """NoRealLogError naming the first ``A`` ``(..., n, n)`` where ``ok`` is False."""
        if not np.asarray(ok).all():
            bad = np.flatnonzero(~np.asarray(ok).ravel())
            first = A.reshape(-1, self.n, self.n)[bad[0]]
            raise NoRealLogError(
                f"{self.name}: {len(bad)} of {np.size(ok)} matrices have no real logarithm "
                f"(first: index {bad[0]}, eigenvalues {np.round(np.linalg.eigvals(first), 6)}): "
                "real eigenvalues ≤ 0 that are not one negative value with a 2-D eigenspace "
                f"(such as −I); exp is not surjective on {self.name} (MATH.md §2)")

    # --------------------------------------------------------------- geometry
    def exp_at(self, base: ArrayLike, v: ArrayLike) -> Array:
        """One-parameter-subgroup step ``base · exp(v)`` (the paper's SL(n) move)."""
        return np.matmul(self._member(base), self._exp(self._hat(self._coords(v))))

    def log_at(self, base: ArrayLike, x: ArrayLike) -> Array:
        """Direction ``log(base⁻¹ x)`` from ``base`` to ``x``; may raise NoRealLogError."""
        base, x = self._member(base), self._member(x)
        return self._vee(self._log_quotient(base, x))

    def distance(self, a: ArrayLike, b: ArrayLike) -> Array:
        """``‖log(a⁻¹ b)‖_F`` (MATH.md §2, **choice**).

        The length of the one-parameter-subgroup curve from ``a`` to ``b`` in the
        left-invariant metric ``⟨X, Y⟩ = tr(XᵀY)``. It is symmetric and
        left-invariant, but **not a true metric** far from the identity: the
        triangle inequality can fail, and it is undefined (NoRealLogError) where
        ``a⁻¹b`` has no real logarithm. The paper needs it only for the
        Nelder–Mead stopping test, near the identity. The Riemannian distance
        is :meth:`riemannian_distance`.

        ``a``, ``b``: ``(..., n, n)``; returns ``(...)``. A non-member raises
        NotInGroupError (not on :attr:`unchecked`).
        """
        return self._guarded(lambda: _fro(self._log_quotient(a, b)), a, b)

    def geodesic(self, a: ArrayLike, b: ArrayLike, t: ArrayLike,
                 kind: str = "subgroup") -> Array:
        """Point(s) at ``t`` on a curve from ``a`` (t = 0) to ``b`` (t = 1).

        Parameters
        ----------
        a, b : array ``(n, n)``
        t : float or array ``(m,)``
            Curve parameter; values outside [0, 1] extrapolate.
        kind : {"subgroup", "riemannian"}
            ``"subgroup"``: the paper's curve ``a · exp(t log(a⁻¹ b))`` (eqs. 17–18
            near the identity). ``"riemannian"``: the geodesic of the
            left-invariant metric, ``a · expm(t Xᵀ) · expm(t (X − Xᵀ))``, with the
            initial velocity ``X`` found by shooting (:meth:`riemannian_log`).

        Returns
        -------
        array ``(n, n)`` or ``(m, n, n)``
        """
        t = np.asarray(t, dtype=float)
        a = np.asarray(a, dtype=float)
        if kind == "subgroup":
            return self._guarded(lambda: self._curve(a, self._log_quotient(a, b), t), a, b)
        if kind == "riemannian":
            X = self.hat(self.riemannian_log(a, b))
            return _riemannian_curve(a, X, t)
        raise ValueError(f"kind must be 'subgroup' or 'riemannian', got {kind!r}")

    def riemannian_log(self, a: ArrayLike, b: ArrayLike, tol: float = SHOOTING_TOL) -> Array:
        """Initial velocity ``v`` (coordinates) of the Riemannian geodesic from ``a`` to ``b``.

        Solves ``expm(Xᵀ) expm(X − Xᵀ) = a⁻¹ b`` for ``X = hat(v)`` by
        Levenberg–Marquardt, started from the subgroup direction
        ``log(a⁻¹ b)`` (or 0 if that has no real log). The geodesic found is
        the one continued from the subgroup curve; the boundary-value problem
        can have several solutions (appendix I) and this one is the minimal
        one near the identity, not necessarily far from it.

        Raises
        ------
        ShootingError
            If ``‖A(1) − b‖_F > tol`` after the solve; carries the residual.
        """
        a = self._member(a)
        b = self._member(b)
        B = _left_divide(a, b)
        X0, ok = self._log_matrix(B)
        v0 = self._vee(X0) if ok else np.zeros(self.dim)

        def residual(v: Array) -> Array:
            X = self._hat(v)
            return (_expm(X.T) @ _expm(X - X.T) - B).ravel()

        import scipy.optimize  # 0.2 s to import, for this rare fallback only

        sol = scipy.optimize.least_squares(residual, v0, method="lm", xtol=1e-14,
                                           ftol=1e-14, gtol=1e-14)
        res = float(np.linalg.norm(residual(sol.x)))
        if not res <= tol:
            raise ShootingError(f"{self.name}: shooting for the Riemannian geodesic did not "
                                f"converge: ‖A(1) − b‖_F = {res:.3g} > {tol:.1g}", res)
        return sol.x

    def riemannian_distance(self, a: ArrayLike, b: ArrayLike) -> float:
        """Length ``‖X‖_F`` of the Riemannian geodesic found by :meth:`riemannian_log`.

        The speed ``‖A⁻¹ Ȧ‖`` is constant along a geodesic, so the length is the
        norm of its initial velocity. Raises :class:`ShootingError` like
        :meth:`riemannian_log`.
        """
        return float(_fro(self.hat(self.riemannian_log(a, b))))

    def mean(self, xs: ArrayLike, weights: ArrayLike | None = None,
             kind: str = "extrinsic", method: str = "optimal") -> Array:
        """Extrinsic mean (27): the projection of the weighted arithmetic mean.

        Parameters
        ----------
        xs : array ``(N, n, n)``
        weights : array ``(N,)``, optional
            Non-negative, not all zero; normalised here.
        kind : {"extrinsic"}
            SL(n) has no bi-invariant metric; only the paper's extrinsic mean
            is offered.
        method : {"optimal", "normalize"}
            Projection used, see :meth:`project`.

        Notes
        -----
        The mean is equivariant under left translation by a rotation
        (``mean(Q xs) = Q mean(xs)``, Q ∈ SO(n): the Frobenius distance is
        invariant under rotations), but **not** under a general left
        translation by ``g ∈ SL(n)``: ``g`` distorts the Frobenius distance.
        """
        if kind != "extrinsic":
            raise ValueError(f"{self.name} offers only kind='extrinsic' (eq. 27), got {kind!r}")
        xs = _check_points(self, xs)
        if weights is None:
            M = np.add.reduce(xs) / len(xs)
        else:
            w = np.asarray(weights, dtype=float)
            if w.shape != xs.shape[:1] or np.any(w < 0) or not np.sum(w) > 0:
                raise ValueError(f"{self.name}: weights must be {xs.shape[:1]} non-negative, "
                                 f"not all zero; got {w}")
            M = np.tensordot(w / np.sum(w), xs, axes=1)
        return self._project(M, method)

    def project(self, m: ArrayLike, method: str = "optimal") -> Array:
        """Nearest element of SL(n) to the matrices ``m`` ``(..., n, n)``.

        Parameters
        ----------
        m : array ``(..., n, n)``
        method : {"optimal", "normalize"}
            ``"optimal"``: Proposition 1 (20)–(23), the nearest matrix in
            Frobenius norm, for any ``m`` (``det m`` of either sign, even 0):
            ``U S D Vᵀ`` from the SVD ``m = U Σ Vᵀ``,
            ``S = diag(1, …, 1, sign det(UVᵀ))``, D positive diagonal with
            det 1 minimising ``Σ (σ_i − s_i d_i)²``. ~5 µs for 3×3 (compiled).
            ``"normalize"``: the cheap projection (24)–(25) ``m / det(m)^(1/n)``,
            close to optimal only when ``det m ≈ 1``; needs ``det m > 0``.

        Notes
        -----
        Products of elements drift off the group by rounding (``det`` by
        ~1e-16 a product); projecting after each product, even with the cheap
        ``"normalize"``, keeps ``|det − 1|`` at rounding level indefinitely
        (tested over 10,000 chained products).

        Raises
        ------
        ValueError
            ``method="normalize"`` and ``det m ≤ 0``, or an unknown method.
        """
        return self._project(self._check_shape(m, "matrix"), method)

    def _project(self, m: Array, method: str) -> Array:
        if method == "normalize":
            det = np.linalg.det(m)
            if np.any(det <= 0):
                raise ValueError(f"{self.name}: method='normalize' needs det > 0, got det = "
                                 f"{np.min(det):.3g}; use method='optimal'")
            return m / (det ** (1.0 / self.n))[..., None, None]
        if method != "optimal":
            raise ValueError(f"method must be 'optimal' or 'normalize', got {method!r}")
        return _project_sl_many(_batch3(m)).reshape(m.shape)

    def check(self, x: ArrayLike, tol: float = CHECK_TOL) -> Array:
        """Validate ``x`` ``(..., n, n)``: shape, finite entries, det x = 1 to ``tol`` (relative).

        The test is ``|det x − 1| ≤ tol · max(1, ‖x‖_F ‖cof x‖_F / n)``: to first
        order ``|det x − 1| / ‖cof x‖_F`` is the distance of ``x`` to the surface
        ``det = 1`` (``cof x`` is the gradient of det), so this says "within
        ``tol`` of SL(n) relative to the size ``‖x‖_F`` of the entries". For
        rotations and every element with ``‖x‖_F ‖x⁻¹‖_F = n`` the scale is 1
        (the plain ``|det − 1| ≤ tol``); an element with large entries (a long
        shear from the Iwasawa chart), whose det carries rounding errors of
        the size of its products of entries, is not refused for them.
        """
        if fast_members(x, self.shape, lambda e: _is_unimodular_fast(e, tol)):
            return x
        x = self._check_shape(x)
        dev = np.abs(np.linalg.det(x) - 1.0)
        scale = np.maximum(1.0, _fro(x) * _fro(_cofactor(x)) / self.n)
        if np.any(dev > tol * scale):
            i = int(np.argmax(dev / scale))
            self._fail("|det − 1|", float(dev.flat[i]), tol * float(scale.flat[i]))
        return x

    # -------------------------------------------------- per-n implementations
    def _log_quotient(self, a: Array, b: Array) -> Array:
        """``log(a⁻¹ b)`` as matrices ``(..., n, n)``; NoRealLogError where there is none."""
        return self._log_or_raise(_left_divide(a, b))

    def _curve(self, a: Array, X: Array, t: Array) -> Array:
        """``a · exp(t X)``: ``(n, n)`` or ``(m, n, n)`` for ``t`` ``()`` or ``(m,)``."""
        return np.matmul(a, self._exp(t[..., None, None] * X))

    def _hat(self, v: Array) -> Array:
        raise NotImplementedError

    def _vee(self, X: Array) -> Array:
        raise NotImplementedError

    def _exp(self, X: Array) -> Array:
        raise NotImplementedError

    def _log_matrix(self, A: Array) -> tuple[Array, Array]:
        raise NotImplementedError


def _riemannian_curve(a: Array, X: Array, t: Array) -> Array:
    """``a · expm(t Xᵀ) · expm(t (X − Xᵀ))`` (MATH.md §2, **beyond**) for ``t`` ``(...)``."""
    tt = t[..., None, None]
    return a @ _expm(tt * X.T) @ _expm(tt * (X - X.T))


#: The 4×3 map ``vee(X) = X.ravel() @ dual`` of SL(2) (entries ±½, 0: exact products).
_SL2_DUAL = 0.5 * np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 1.0], [1.0, 0.0, 1.0],
                            [0.0, -1.0, 0.0]])


class SL2(_SpecialLinear):
    """SL(2): area-preserving linear maps of the plane (dim 3).

    Lie-algebra coordinates ``v = (v1, v2, v3)``: rotation (rad), log-stretch,
    symmetric shear; see the module docstring. Chart ``"iwasawa"``, ``q = (θ, a, b)``:
    ``A = Rot(θ) · diag(eᵃ, e⁻ᵃ) · [[1, b], [0, 1]]`` (eqs. 14–16).

    Examples
    --------
    >>> import numpy as np
    >>> from liegeo import SL2
    >>> g = SL2()
    >>> np.round(g.exp([np.pi / 2, 0.0, 0.0]), 12) + 0.0
    array([[ 0., -1.],
           [ 1.,  0.]])
    >>> g.log(-np.eye(2))
    array([3.14159265, 0.        , 0.        ])
    """

    n = 2
    space_dim = 2
    view = "planar"

    def _hat(self, v: Array) -> Array:
        th, a, b = v[..., 0], v[..., 1], v[..., 2]
        X = np.empty(v.shape[:-1] + (2, 2))
        X[..., 0, 0], X[..., 0, 1] = a, b - th
        X[..., 1, 0], X[..., 1, 1] = b + th, -a
        return X

    def _vee(self, X: Array) -> Array:
        """``½ (X₁₀ − X₀₁, X₀₀ − X₁₁, X₀₁ + X₁₀)`` as one product with :data:`_SL2_DUAL`."""
        return X.reshape(X.shape[:-2] + (4,)) @ _SL2_DUAL

    def _exp(self, X: Array) -> Array:
        return _exp_sl2(X)

    def _log_matrix(self, A: Array) -> tuple[Array, Array]:
        return _log_sl2(A)

    def _log_quotient(self, a: Array, b: Array) -> Array:
        """``log(a⁻¹ b)``: one compiled call (adjugate and closed-form log,
        :func:`_log_quotient_sl2_many`)."""
        a3, b3, shape = _broadcast3(a, b)
        X, ok, every = _log_quotient_sl2_many(a3, b3)
        if not every:
            self._raise_if_no_log(_solve_many(a3, b3), ok)
        return X.reshape(shape)

    def _curve(self, a: Array, X: Array, t: Array) -> Array:
        """``a · exp(t X)``, one compiled call (:func:`_curve_sl2`) for one ``a`` and ``X``
        and ``t`` of at most one axis (the optimiser's trial points)."""
        if a.ndim != 2 or X.ndim != 2 or t.ndim > 1:
            return super()._curve(a, X, t)
        out = _curve_sl2(np.ascontiguousarray(a, dtype=float),
                         np.ascontiguousarray(X, dtype=float),
                         np.atleast_1d(np.asarray(t, dtype=float)))
        return out[0] if t.ndim == 0 else out

    def from_coords(self, q: ArrayLike, chart: str | None = None) -> Array:
        """Iwasawa element ``Rot(θ) diag(eᵃ, e⁻ᵃ) [[1, b], [0, 1]]`` of ``q = (θ, a, b)``."""
        self._chart(chart)
        q = self._check_coords(q)
        th, a, b = q[..., 0], q[..., 1], q[..., 2]
        c, s, e = np.cos(th), np.sin(th), np.exp(a)
        A = np.empty(q.shape[:-1] + (2, 2))
        A[..., 0, 0], A[..., 1, 0] = c * e, s * e
        A[..., 0, 1] = c * e * b - s / e
        A[..., 1, 1] = s * e * b + c / e
        return A

    def to_coords(self, x: ArrayLike, chart: str | None = None) -> Array:
        """Iwasawa coordinates ``(θ, a, b)``, ``θ ∈ (−π, π]``, of ``x`` (QR, positive diagonal)."""
        self._chart(chart)
        x = self.check(x)
        th = np.arctan2(x[..., 1, 0], x[..., 0, 0])
        r11 = np.hypot(x[..., 0, 0], x[..., 1, 0])
        r12 = np.cos(th) * x[..., 0, 1] + np.sin(th) * x[..., 1, 1]
        return np.stack([th, np.log(r11), r12 / r11], axis=-1)

    def coord_names(self, chart: str | None = None) -> tuple[str, ...]:
        """``("θ (rad)", "a (log-stretch)", "b (shear)")`` of the Iwasawa chart."""
        self._chart(chart)
        return ("θ (rad)", "a (log-stretch)", "b (shear)")


def _sl3_basis() -> Array:
    """The eight basis matrices of sl(3) (module docstring): rotations, stretches, shears."""
    B = np.zeros((8, 3, 3))
    B[:3] = _hat_so3(np.eye(3))
    B[3, 0, 0], B[3, 2, 2] = 1.0, -1.0
    B[4, 1, 1], B[4, 2, 2] = 1.0, -1.0
    for k, (i, j) in enumerate(((0, 1), (0, 2), (1, 2))):
        B[5 + k, i, j] = B[5 + k, j, i] = 1.0
    return B


def _sl3_dual() -> Array:
    """The 9×8 map ``vee(X) = X.ravel() @ dual``: ``w = vee_so3((X − Xᵀ)/2)``,
    ``aᵢ = Xᵢᵢ − tr X / 3`` (i = 0, 1), ``s = (Xᵢⱼ + Xⱼᵢ)/2`` — it inverts ``hat`` on
    traceless X and drops a trace."""
    D = np.zeros((3, 3, 8))
    for k, (i, j) in enumerate(((2, 1), (0, 2), (1, 0))):
        D[i, j, k], D[j, i, k] = 0.5, -0.5
    for k in (3, 4):
        D[k - 3, k - 3, k] = 1.0
        for i in range(3):
            D[i, i, k] -= 1.0 / 3.0
    for k, (i, j) in enumerate(((0, 1), (0, 2), (1, 2))):
        D[i, j, 5 + k] = D[j, i, 5 + k] = 0.5
    return D.reshape(9, 8)


#: sl(3) basis ``(8, 3, 3)`` and its dual ``(9, 8)`` (see :func:`_sl3_dual`).
_SL3_BASIS = _sl3_basis()
_SL3_DUAL = _sl3_dual()


class SL3(_SpecialLinear):
    """SL(3): volume-preserving linear maps of space (dim 8).

    Lie-algebra coordinates ``v = (v1, …, v8)``: rotation vector (rad),
    log-stretches, symmetric shears; see the module docstring. Chart
    ``"iwasawa"``: ``A = exp(hat_so3(w)) · diag(e^a1, e^a2, e^(−a1−a2)) · N(b)``,
    ``N(b) = [[1, b1, b2], [0, 1, b3], [0, 0, 1]]``, coordinates
    ``(w1, w2, w3, a1, a2, b1, b2, b3)``.
    """

    n = 3
    space_dim = 3

    def _hat(self, v: Array) -> Array:
        """``hat(v) = Σₖ vₖ Bₖ`` with the basis ``Bₖ = _SL3_BASIS[k]`` (one matrix product)."""
        return (v @ _SL3_BASIS.reshape(8, 9)).reshape(v.shape[:-1] + (3, 3))

    def _vee(self, X: Array) -> Array:
        """Coordinates of the traceless part of ``X``: the dual basis applied (one product)."""
        return X.reshape(X.shape[:-2] + (9,)) @ _SL3_DUAL

    def _exp(self, X: Array) -> Array:
        return _expm(X)

    def _log_matrix(self, A: Array) -> tuple[Array, Array]:
        return _logm_real(A)

    def _log_quotient(self, a: Array, b: Array) -> Array:
        """``log(a⁻¹ b)``: one compiled call (solve and series, :func:`_log_quotient_many`)
        when every quotient is within ``ISS_RADIUS`` of I (the optimiser's case); the
        general :func:`_logm_real` otherwise."""
        a3, b3, shape = _broadcast3(a, b)
        X, near = _log_quotient_many(a3, b3, ISS_RADIUS)
        if not near:
            X = self._log_or_raise(_solve_many(a3, b3))
        return X.reshape(shape)

    def _curve(self, a: Array, X: Array, t: Array) -> Array:
        """``a · exp(t X)``, one compiled call (:func:`_curve_points`) for one ``a`` and
        ``X`` and ``t`` of at most one axis (the optimiser's trial points)."""
        if a.ndim != 2 or X.ndim != 2 or t.ndim > 1:
            return super()._curve(a, X, t)
        out = _curve_points(np.ascontiguousarray(a), X, np.atleast_1d(t), _TAYLOR)
        return out[0] if t.ndim == 0 else out

    def from_coords(self, q: ArrayLike, chart: str | None = None) -> Array:
        """Iwasawa element ``K D N`` of ``q = (w1, w2, w3, a1, a2, b1, b2, b3)``."""
        self._chart(chart)
        q = self._check_coords(q)
        K = _exp_so3(q[..., :3])
        d = np.exp(np.stack([q[..., 3], q[..., 4], -q[..., 3] - q[..., 4]], axis=-1))
        N = np.broadcast_to(np.eye(3), q.shape[:-1] + (3, 3)).copy()
        N[..., 0, 1], N[..., 0, 2], N[..., 1, 2] = q[..., 5], q[..., 6], q[..., 7]
        return K @ (d[..., :, None] * N)

    def to_coords(self, x: ArrayLike, chart: str | None = None) -> Array:
        """Iwasawa coordinates of ``x``: QR with positive diagonal, K → rotation vector."""
        self._chart(chart)
        x = self.check(x)
        Q, R = np.linalg.qr(x)
        sgn = np.where(np.diagonal(R, axis1=-2, axis2=-1) < 0, -1.0, 1.0)
        K = Q * sgn[..., None, :]
        R = sgn[..., :, None] * R
        r = np.diagonal(R, axis1=-2, axis2=-1)
        w = _log_so3(K)
        return np.concatenate([w, np.stack([
            np.log(r[..., 0]), np.log(r[..., 1]), R[..., 0, 1] / r[..., 0],
            R[..., 0, 2] / r[..., 0], R[..., 1, 2] / r[..., 1]], axis=-1)], axis=-1)

    def coord_names(self, chart: str | None = None) -> tuple[str, ...]:
        """Rotation vector (rad), two log-stretches, three shears of the Iwasawa chart."""
        self._chart(chart)
        return ("$w_1$ (rad)", "$w_2$ (rad)", "$w_3$ (rad)", "$a_1$ (log-stretch)",
                "$a_2$ (log-stretch)", "$b_1$ (shear)", "$b_2$ (shear)", "$b_3$ (shear)")
