"""The kernels of SL(2) and SL(n): exp, log, square roots, Proposition 1 (private).

One equation per function, with the formula in its docstring, as
ModernRobotics writes ``MatrixExp3``: a student can put MATH.md and this file
side by side. Nothing here validates its input; the group classes in
:mod:`liegeo.groups` check membership first and then call these. Shared helpers
and the numba options: :mod:`liegeo.groups._kernels_shared`.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg

from liegeo.groups._kernels_rotations import _vee_so3
from liegeo.groups._kernels_shared import (
    Array,
    _batch3,
    _det,
    _eye,
    _fro,
    _inline,
    _jit,
    _lu_solve,
    _mm,
    _scaled_copy,
    _sumsq,
)

#: ``|δ|`` below which the SL(2) exp coefficients use their Taylor series; the
#: first omitted term is ``δ⁴/8! < 3e-21``.
EXP_SERIES_TOL = 1e-4
#: Relative size ``‖B − cI‖_F / |c|`` within which a 2×2 block with a double
#: negative eigenvalue ``c`` is taken to be the scalar matrix ``cI`` (which has
#: real logarithms) rather than a Jordan block or two distinct negative
#: eigenvalues (which have none): a few hundred rounding errors. The answer's
#: backward error is at most this.
NEG_SCALAR_TOL = 1e-12
#: Inverse scaling and squaring: square roots until ``‖A − I‖_F`` is below this;
#: the Gregory series then needs at most 17 terms (:func:`_log_near_identity`, ``‖Y‖ ≤ 1/3``),
#: ~1 µs compiled, against ~70 µs for one more square root (Denman–Beavers, numpy).
ISS_RADIUS = 0.5
#: Denman–Beavers iteration: once ``‖M − I‖_F`` is below this, one more step
#: (M → I quadratically) brings the square root to rounding level.
DB_TOL = 1e-9
DB_MAXITER = 60
#: A square root ``Y`` of ``A`` is accepted only if ``‖Y² − A‖_F ≤ SQRT_RESIDUAL_TOL ‖Y‖_F²``.
#: Rounding alone gives ~1e-16·‖Y‖²; the ≤ 7 roots of a log then add at most
#: ``2⁷ · 1e-12 ≈ 1e-10`` of backward error, the accuracy target of
#: the logs (MATH.md §2).
#: A root spoiled by an eigenvalue near −1 (Denman–Beavers inverts a nearly
#: singular ``(A + I)/2`` there) fails this test and goes to :func:`_logm_schur3`.
SQRT_RESIDUAL_TOL = 1e-12


# ---------------------------------------------------------- SL(2): exp, log
@_inline
def _exp_sl2_into(x00: float, x01: float, x10: float, x11: float, E: Array) -> None:
    """``E ← exp X = C(δ) I + S(δ) X`` (19) for one traceless ``X = [[x00, x01], [x10, x11]]``,
    ``δ = −det X``.

    ``X² = δ I``, so ``C = cosh √δ``, ``S = sinh √δ / √δ`` (δ > 0), ``cos``/``sin``
    of ``√−δ`` (δ < 0), and their Taylor series for ``|δ| < EXP_SERIES_TOL``
    (NaN: the trigonometric branch, NaN out).
    """
    d = -(x00 * x11 - x01 * x10)
    if abs(d) < EXP_SERIES_TOL:
        C = 1.0 + d * (1.0 / 2.0 + d * (1.0 / 24.0 + d / 720.0))
        S = 1.0 + d * (1.0 / 6.0 + d * (1.0 / 120.0 + d / 5040.0))
    elif d > 0.0:
        r = math.sqrt(d)
        C, S = math.cosh(r), math.sinh(r) / r
    else:
        r = math.sqrt(-d)
        C, S = math.cos(r), math.sin(r) / r
    E[0, 0], E[0, 1] = S * x00 + C, S * x01
    E[1, 0], E[1, 1] = S * x10, S * x11 + C


@_jit
def _exp_sl2_many(X: Array) -> Array:
    """``exp X[b]`` for traceless ``(B, 2, 2)`` (:func:`_exp_sl2_into`)."""
    out = np.empty_like(X)
    for b in range(X.shape[0]):
        x = X[b]
        _exp_sl2_into(x[0, 0], x[0, 1], x[1, 0], x[1, 1], out[b])
    return out


def _exp_sl2(X: Array) -> Array:
    """Closed form (19) of ``exp X`` for traceless ``(..., 2, 2)`` (:func:`_exp_sl2_into`)."""
    X = np.asarray(X, dtype=float)
    return _exp_sl2_many(_batch3(X)).reshape(X.shape)


_J2 = np.array([[0.0, -1.0], [1.0, 0.0]])


@_inline
def _log_2x2_into(b00: float, b01: float, b10: float, b11: float, unimodular: bool,
                  X: Array) -> bool:
    """``X ← log B`` for one 2×2 ``B`` with ``det B > 0``; False where there is no real log.

    With ``B = c I + N``, ``c = tr B / 2``, ``N = [[h, u], [l, −h]]`` (traceless,
    ``N² = q I``) and the discriminant ``q = h² + u l = c² − det B``::

        log B = ½ log(det B) I + f N,
        f = atan2(√−q, c) / √−q             q < 0: eigenvalues c ± i√−q (any c)
        f = atanh(√q / c) / √q               q ≥ 0, c > 0: eigenvalues c ± √q > 0

    (``atanh`` written as ``½ log(λ₊²/det B)`` when ``√q/c > ½``, where ``1 − √q/c``
    would cancel; ``f = 1/c`` at ``q = 0``). ``q`` is taken from the entries, not as
    ``c² − det B``: near ``B = ±√det·I`` (a rotation by ≈ π) the trace alone has lost
    the digits of ``sin`` that the off-diagonal entries still hold, and ``f`` is then
    exactly consistent with ``N``, so ``exp(log B) = B`` to rounding even where log is
    ill-conditioned (MATH.md §2). ``f N`` is formed from ``h, u, l``:
    ``f B − f c I`` would cancel.

    ``unimodular=True`` (SL(2)): ``det B = 1`` is taken as exact and the trace
    term dropped. Where the entries are large (``|c| ‖N‖_F > 2``) the computed
    det carries rounding of the size of the products of entries; ``c`` is then
    replaced by ``c* = ±√(1 + q)`` (``c*² − q = 1`` exactly), which moves B by
    ``|det − 1| / (2|c|)`` instead of the ``|det − 1| ‖N‖ / 2`` of the rescaling
    ``B / √det`` that the formula would otherwise imply.

    ``q ≥ 0, c ≤ 0`` (real eigenvalues ≤ 0) has no principal logarithm. Of
    those, the scalar ``B = c I`` (``c < 0``) has the real logarithms
    ``log|c| I ± π J``, ``J = [[0, −1], [1, 0]]``; ``+π J`` is returned (True).
    Any other such B has no real logarithm at all (Culver: its negative
    eigenvalues are distinct or form one Jordan block). Within
    :data:`NEG_SCALAR_TOL` of a negative scalar — where rounding decides
    whether the eigenvalues are complex or real, and the log of a complex pair
    would be any conjugate of ``πJ`` — ``log|c| I + π J`` is returned too, so
    that the answer near a half turn is the one of least norm, deterministically.
    Where False, ``X`` holds ``g I + 0·N`` (``g`` the trace term, 0 for a bad det).
    """
    c, h = 0.5 * (b00 + b11), 0.5 * (b00 - b11)
    u, l = b01, b10
    q = h * h + u * l
    size = math.sqrt(2.0 * h * h + u * u + l * l)                 # ‖N‖_F
    if c < 0.0 and size <= NEG_SCALAR_TOL * abs(c):              # near a negative scalar
        g = 0.0 if unimodular else math.log(-c)
        X[0, 0], X[0, 1], X[1, 0], X[1, 1] = g, -math.pi, math.pi, g
        return True
    if unimodular:
        det = 1.0
        if abs(c) * size > 2.0 and 1.0 + q > 0.0:
            c = math.copysign(math.sqrt(1.0 + q), c)
    else:
        det = b00 * b11 - u * l
    s = math.sqrt(abs(q))
    safe_det = det if det > 0.0 else 1.0
    ok = det > 0.0
    if q < 0.0:                                                  # elliptic
        f = math.atan2(s, c) / s
    elif c > 0.0:                                                # hyperbolic
        if not s > 0.0:
            f = 1.0 / c
        elif s / c <= 0.5:
            f = math.atanh(s / c) / s
        else:
            lam = c + s
            f = 0.5 * math.log(lam * lam / safe_det) / s
    else:                                                        # real eigenvalues ≤ 0 (or NaN)
        f, ok = 0.0, False
    g = 0.0 if unimodular else 0.5 * math.log(safe_det)
    X[0, 0], X[0, 1] = f * h + g, f * u
    X[1, 0], X[1, 1] = f * l, g - f * h
    return ok


@_jit
def _log_2x2_many(B: Array, unimodular: bool) -> tuple[Array, Array]:
    """``(log B[b], ok[b])`` for ``(N, 2, 2)`` (:func:`_log_2x2_into`)."""
    X = np.empty_like(B)
    ok = np.empty(B.shape[0], dtype=np.bool_)
    for b in range(B.shape[0]):
        m = B[b]
        ok[b] = _log_2x2_into(m[0, 0], m[0, 1], m[1, 0], m[1, 1], unimodular, X[b])
    return X, ok


def _log_2x2(B: Array, unimodular: bool = False) -> tuple[Array, Array]:
    """Real logarithm of 2×2 matrices ``(..., 2, 2)`` with ``det B > 0``: ``(X, ok)``,
    ``ok`` ``(...)`` False where there is none (compiled :func:`_log_2x2_into`)."""
    B = np.asarray(B, dtype=float)
    X, ok = _log_2x2_many(_batch3(B), unimodular)
    return X.reshape(B.shape), ok.reshape(B.shape[:-2])


def _near_negative_scalar(B: Array) -> Array:
    """``c < 0`` and ``‖B − c I‖_F ≤ NEG_SCALAR_TOL |c|``, ``c = tr B / 2`` (2×2 ``B``)."""
    c = 0.5 * (B[..., 0, 0] + B[..., 1, 1])
    h = 0.5 * (B[..., 0, 0] - B[..., 1, 1])
    size = np.sqrt(2.0 * h * h + B[..., 0, 1] ** 2 + B[..., 1, 0] ** 2)
    return (c < 0.0) & (size <= NEG_SCALAR_TOL * np.abs(c))


def _log_sl2(A: Array) -> tuple[Array, Array]:
    """``log A`` in sl(2) for ``det A = 1``: :func:`_log_2x2` with ``unimodular=True``."""
    return _log_2x2(A, unimodular=True)


@_jit
def _log_quotient_sl2_many(A: Array, B: Array) -> tuple[Array, Array, bool]:
    """``(log(A[i]⁻¹ B[i]), ok[i], all ok)`` for 2×2 ``A``, ``B`` (``Na`` or ``Nb`` 1 or equal):
    ``A⁻¹ = adj A / det A`` (closed form, no solve), then :func:`_log_2x2_into` (unimodular)."""
    N = max(A.shape[0], B.shape[0])
    X = np.empty((N, 2, 2))
    ok = np.empty(N, dtype=np.bool_)
    every = True
    for i in range(N):
        a, b = A[min(i, A.shape[0] - 1)], B[min(i, B.shape[0] - 1)]
        r = 1.0 / (a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0])
        i00, i01, i10, i11 = a[1, 1] * r, -a[0, 1] * r, -a[1, 0] * r, a[0, 0] * r
        ok[i] = _log_2x2_into(i00 * b[0, 0] + i01 * b[1, 0], i00 * b[0, 1] + i01 * b[1, 1],
                              i10 * b[0, 0] + i11 * b[1, 0], i10 * b[0, 1] + i11 * b[1, 1],
                              True, X[i])
        every = every and ok[i]
    return X, ok, every


@_jit
def _curve_sl2(a: Array, X: Array, t: Array) -> Array:
    """``a · exp(t_k X)`` for one 2×2 ``a`` and traceless ``X``, ``t`` ``(m,)``: ``(m, 2, 2)``
    (:func:`_exp_sl2_into`)."""
    out = np.empty((t.shape[0], 2, 2))
    E = np.empty((2, 2))
    for k in range(t.shape[0]):
        s = t[k]
        _exp_sl2_into(s * X[0, 0], s * X[0, 1], s * X[1, 0], s * X[1, 1], E)
        _mm(a, E, out[k])
    return out


# ------------------------------------------------ SL(n): expm, sqrtm, logm
#: ``1/k!``, k = 0 … 16: the Taylor coefficients of :func:`_expm_many`.
_TAYLOR = 1.0 / np.cumprod(np.concatenate([[1.0], np.arange(1.0, 17.0)]))


@_jit
def _expm_into(X: Array, P: Array, taylor: Array, Y: Array, T: Array) -> None:
    """``P ← exp X = (Tₘ(X / 2ˢ))^(2ˢ)`` for one n×n ``X``: scaling and squaring.

    ``s`` (the exponent of ``ρ = 2‖X‖_F = m 2ᵉ``, ``m ∈ [½, 1)``, when ``ρ > 1``) makes
    ``y = ‖X / 2ˢ‖_F ≤ 1/2``; the Taylor polynomial (coefficients ``taylor``) by Horner's
    rule, of the least degree m ≤ 16 whose tail bound ``y^(m+1)/(m+1)! / (1 − y/(m+2))``
    is below ``SERIES_TOL · y`` (:data:`SERIES_TOL`) — relative to ``y``, the size of
    the first-order term, not to the 1 of the diagonal, so that the off-diagonal
    entries of ``exp X ≈ I + X`` keep their relative accuracy however small (an
    absolute bound stopped at degree 0 for ``‖X‖ < 1e-17`` and returned exactly I for
    a 1e-20 shear). Degree 15 at ``y = 1/2`` (tail ``< 0.5¹⁶/16! ≈ 7e-19``); ~12 for
    the ‖X‖ ≈ 0.1 of a Nelder–Mead trial point. ``Y``, ``T``: n×n work arrays.
    """
    n = X.shape[0]
    rho = 2.0 * math.sqrt(_sumsq(X))
    scale = 2.0 ** -math.frexp(rho)[1] if rho > 1.0 else 1.0      # exact: a power of 2
    y = 0.5 * rho * scale                                           # ‖Y‖_F ≤ 1/2
    m, term = 0, y                      # degree m: tail ≤ y^(m+1)/(m+1)! / (1 − y/(m+2))
    while m < 16 and not term / (1.0 - y / (m + 2)) <= SERIES_TOL * y:   # NaN: degree 16
        m += 1
        term *= y / (m + 1)
    for i in range(n):
        for j in range(n):
            Y[i, j] = X[i, j] * scale
            P[i, j] = 0.0
        P[i, i] = taylor[m]
    for k in range(m - 1, -1, -1):
        _mm(Y, P, T)
        for i in range(n):
            for j in range(n):
                P[i, j] = T[i, j]
            P[i, i] += taylor[k]
    while scale < 1.0:
        _mm(P, P, T)
        _scaled_copy(T, P, 1.0)
        scale *= 2.0


@_jit
def _expm_many(X: Array, taylor: Array) -> Array:
    """``exp X[b]`` for each of ``(B, n, n)`` (:func:`_expm_into`)."""
    n = X.shape[1]
    out = np.empty_like(X)
    Y, T = np.empty((n, n)), np.empty((n, n))
    for b in range(X.shape[0]):
        _expm_into(X[b], out[b], taylor, Y, T)
    return out


@_jit
def _curve_points(a: Array, X: Array, t: Array, taylor: Array) -> Array:
    """``a · exp(t_k X)`` for one n×n ``a`` and ``X``, ``t`` ``(m,)``: ``(m, n, n)``."""
    n = X.shape[0]
    out = np.empty((t.shape[0], n, n))
    Z, E, Y, T = np.empty((n, n)), np.empty((n, n)), np.empty((n, n)), np.empty((n, n))
    for k in range(t.shape[0]):
        for i in range(n):
            for j in range(n):
                Z[i, j] = t[k] * X[i, j]
        _expm_into(Z, E, taylor, Y, T)
        _mm(a, E, out[k])
    return out


def _expm(X: Array) -> Array:
    """Matrix exponentials of ``(..., n, n)`` (compiled :func:`_expm_many`)."""
    X = np.asarray(X, dtype=float)
    return _expm_many(_batch3(X), _TAYLOR).reshape(X.shape)


def _inv_or_nan(M: Array) -> Array:
    """``M⁻¹`` of ``(B, n, n)``; NaN for the exactly singular ones instead of raising."""
    try:
        return np.linalg.inv(M)
    except np.linalg.LinAlgError:
        out = np.full_like(M, np.nan)
        for i, m in enumerate(M):
            try:
                out[i] = np.linalg.inv(m)
            except np.linalg.LinAlgError:
                pass
        return out


def _sqrtm_db(A: Array) -> tuple[Array, Array]:
    """Principal square roots of ``(B, n, n)``, Denman–Beavers product form: ``(Y, ok)``.

    ``Y ← Y (I + M⁻¹)/2``, ``M ← (I + (M + M⁻¹)/2)/2`` from ``Y = M = A``; Y → A^½
    as M → I. ``ok``: M reached I **and** ``‖Y² − A‖_F ≤ SQRT_RESIDUAL_TOL ‖Y‖_F²``
    — an eigenvalue near −1 makes the first ``M`` nearly singular, and the
    iteration may then "converge" to an inaccurate root, which only the
    residual reveals.
    """
    eye = _eye(A.shape[-1])
    M, Y = A, A
    err = _fro(M - eye)
    polished = False
    for _ in range(DB_MAXITER):
        if np.all(err <= DB_TOL):
            if polished:
                break
            polished = True          # one more step: the error squares to rounding level
        Minv = _inv_or_nan(M)
        Y = Y @ (0.5 * (eye + Minv))
        M = 0.5 * eye + 0.25 * (M + Minv)
        err = _fro(M - eye)
    ok = np.isfinite(err) & (err <= DB_TOL)
    residual = _fro(Y @ Y - A)
    return Y, ok & (residual <= SQRT_RESIDUAL_TOL * np.sum(Y * Y, axis=(-2, -1)))


#: Relative truncation error allowed in the series of :func:`_log_near_identity` and
#: :func:`_expm_into`:
#: below the rounding of the result (2⁻⁵³ ≈ 1.1e-16), so the series adds nothing to it.
SERIES_TOL = 1e-17


@_jit
def _log_near_identity(A: Array, X: Array, radius: float) -> bool:
    """``X ← log A`` if ``‖A − I‖_F ≤ radius`` (True), else False and ``X`` untouched.

    ``log(I + E) = 2 atanh(Y) = 2 Σⱼ Y²ʲ⁺¹/(2j + 1)``, ``Y = (2I + E)⁻¹ E`` (Gregory;
    E and Y commute). With ``‖E‖_F ≤ ISS_RADIUS``, ``‖Y‖ ≤ ‖E‖/(2 − ‖E‖) ≤ 1/3``: only
    odd powers, Horner's form in ``Y²``, truncated where the tail
    ``y²ᵐ⁺³/((2m + 3)(1 − y²))`` is below ``SERIES_TOL·y`` (≤ 17 terms at the radius,
    ~6 for the ‖E‖ ≈ 0.05 of a Nelder–Mead simplex). ``2I + E`` is within 1/2 of 2I:
    the solve is well-conditioned (κ ≤ 3).
    """
    n = A.shape[0]
    E = A.copy()
    for i in range(n):
        E[i, i] -= 1.0
    if not math.sqrt(_sumsq(E)) <= radius:        # NaN too
        return False
    M = E.copy()
    for i in range(n):
        M[i, i] += 2.0
    Y = _lu_solve(M, E, np.empty((n, n)))
    y = math.sqrt(_sumsq(Y))
    m = 0
    while y ** (2 * m + 2) / ((2 * m + 3) * (1.0 - y * y)) > SERIES_TOL:
        m += 1
    Y2, T = _mm(Y, Y, M), E                        # (M and E are free again)
    _scaled_copy(Y2, X, 0.0)
    for i in range(n):
        X[i, i] = 1.0 / (2 * m + 1)
    for j in range(m - 1, -1, -1):
        _mm(Y2, X, T)
        _scaled_copy(T, X, 1.0)
        for i in range(n):
            X[i, i] += 1.0 / (2 * j + 1)
    _mm(Y, X, T)
    _scaled_copy(T, X, 2.0)
    return True


@_jit
def _log_series_many(R: Array, radius: float) -> tuple[Array, Array, bool]:
    """``log R[b]`` where ``‖R[b] − I‖_F ≤ radius``: ``(X, done, all done)``, X zero elsewhere
    (:func:`_log_near_identity`)."""
    X = np.zeros_like(R)
    done = np.zeros(R.shape[0], dtype=np.bool_)
    every = True
    for b in range(R.shape[0]):
        done[b] = _log_near_identity(R[b], X[b], radius)
        every = every and done[b]
    return X, done, every


@_jit
def _log_quotient_many(A: Array, B: Array, radius: float) -> tuple[Array, bool]:
    """``log(A[i]⁻¹ B[i])`` (``Na`` or ``Nb`` 1 or equal) where all quotients are within
    ``radius`` of I: ``(X, True)``; ``(_, False)`` as soon as one is not."""
    N, n = max(A.shape[0], B.shape[0]), A.shape[1]
    X, Q = np.empty((N, n, n)), np.empty((n, n))
    for i in range(N):
        _lu_solve(A[min(i, A.shape[0] - 1)], B[min(i, B.shape[0] - 1)], Q)
        if not _log_near_identity(Q, X[i], radius):
            return X, False
    return X, True


def _logm_iss(A: Array) -> tuple[Array, Array]:
    """Principal log of ``(B, n, n)`` by inverse scaling and squaring (Higham): ``(X, ok)``.

    ``log A = 2ᵏ log(A^(1/2ᵏ))`` with ``k`` square roots (:func:`_sqrtm_db`) until
    ``‖A^(1/2ᵏ) − I‖_F ≤ ISS_RADIUS``, then the series :func:`_log_series_many`
    (compiled; near the identity, the optimiser's case, no root is taken). ``ok``
    False (``X`` zero) where a root failed its residual test (the caller decides what
    then). The square roots stay numpy: they run only far from the identity, where
    each costs ~70 µs anyway, and their residual test is what sends an eigenvalue
    near −1 to the real Schur form (:func:`_logm_schur3`).
    """
    X, done, near = _log_series_many(A, ISS_RADIUS)
    if near:
        return X, done
    ok = np.ones(len(A), dtype=bool)
    R = A.copy()
    k = np.zeros(len(A))
    todo = ~done
    while np.any(todo):
        idx = np.flatnonzero(todo)
        root, conv = _sqrtm_db(R[idx])
        R[idx] = root
        k[idx] += 1
        sub, close, _ = _log_series_many(_batch3(root), ISS_RADIUS)
        X[idx] = sub * 2.0 ** k[idx][:, None, None]          # exact: powers of 2
        ok[idx[~conv]] = False
        todo[idx] = conv & ~close & (k[idx] < 64)
        ok[idx[conv & ~close & (k[idx] >= 64)]] = False
    X[~ok] = 0.0
    return X, ok


def _schur_pair_first(A: Array) -> tuple[Array, Array, int]:
    """Real Schur form ``A = Q T Qᵀ`` with a complex pair or the negative real eigenvalues first."""
    T, Q, sdim = scipy.linalg.schur(A, output="real", sort=lambda re, im: (im != 0) | (re < 0))
    return T, Q, int(sdim)


def _schur_isolated_last(A: Array) -> tuple[Array, Array, int]:
    """Real Schur form of a 3×3 ``A`` with three positive real eigenvalues, the one
    farthest (in log) from the other two last; ``sdim`` 0 for any other spectrum.

    Parlett's equation for the coupling then divides by the largest available
    eigenvalue gap (:func:`_logm_schur3`).
    """
    lam = np.linalg.eigvals(A)
    if np.any(lam.imag != 0.0) or not np.all(lam.real > 0.0):
        return A, np.eye(3), 0
    loglam = np.log(lam.real)
    gaps = [min(abs(loglam[i] - loglam[j]) for j in range(3) if j != i) for i in range(3)]
    last = lam.real[int(np.argmax(gaps))]
    apart = 0.5 * min(abs(last - v) for v in lam.real if v != last) if max(gaps) > 0 else 0.0
    if not apart > 0.0:
        return A, np.eye(3), 0
    T, Q, sdim = scipy.linalg.schur(A, output="real", sort=lambda re, im: abs(re - last) > apart)
    return T, Q, int(sdim)


def _logm_schur3(A: Array) -> tuple[Array, bool]:
    """Real log of one 3×3 ``A`` (``det A > 0``) with an eigenvalue pair off the cluster at 1.

    ``A = Q T Qᵀ`` (real Schur), ``T = [[T₁₁, t₁₂], [0, t₂₂]]`` with ``T₁₁`` the 2×2
    block of a complex pair or of the two negative eigenvalues and ``t₂₂ > 0``::

        log T = [[L₁₁, L₁₂], [0, log t₂₂]],   L₁₁ = log T₁₁ (closed form, :func:`_log_2x2`),
        (T₁₁ − t₂₂ I) L₁₂ = (L₁₁ − log t₂₂ I) t₁₂   (Parlett: log T commutes with T).

    This is the path for eigenvalues near −1 (rotations by ≈ π and their
    conjugates), where square roots by Newton-type iterations lose accuracy.
    For a scalar negative block (``T₁₁ = −μ I``: a rotation by exactly π) the
    real logarithms are not unique; ``L₁₁ = log μ I ± π J`` in the orthonormal
    Schur basis is returned (for a rotation: ``±π·axis``, the two of least
    norm), the sign chosen so that the largest component of the rotation
    vector of ``(X − Xᵀ)/2`` is positive, as :func:`_log_so3` does at π.
    Three positive real eigenvalues (where square roots failed their residual
    test on a strongly non-normal matrix) take the same form with the most
    isolated eigenvalue as ``t₂₂`` (:func:`_schur_isolated_last`).
    Returns ``(X, False)`` if there is no real log (distinct negative
    eigenvalues, a negative Jordan block) or the form is not this one.
    """
    T, Q, sdim = _schur_pair_first(A)
    if sdim == 0:
        T, Q, sdim = _schur_isolated_last(A)
    if sdim != 2 or not T[2, 2] > 0.0:
        return np.zeros((3, 3)), False
    L11, ok = _log_2x2(T[:2, :2])
    if not ok:
        return np.zeros((3, 3)), False
    scalar = bool(_near_negative_scalar(T[:2, :2]))
    l22 = math.log(T[2, 2])
    X = np.zeros((3, 3))
    for sign in (1.0, -1.0):
        if sign < 0.0:
            L11 = L11 - 2.0 * np.pi * _J2
        L = np.zeros((3, 3))
        L[:2, :2] = L11
        L[2, 2] = l22
        L[:2, 2] = np.linalg.solve(T[:2, :2] - T[2, 2] * np.eye(2),
                                   (L11 - l22 * np.eye(2)) @ T[:2, 2])
        X = Q @ L @ Q.T
        w = _vee_so3(X - X.T)
        if not scalar or w[np.argmax(np.abs(w))] > 0.0:
            break
    return X, True


def _logm_real(A: Array) -> tuple[Array, Array]:
    """Real logarithm of ``(..., n, n)`` matrices with ``det > 0``: ``(X, ok)``.

    :func:`_logm_iss` first (every matrix whose eigenvalues stay away from the
    negative real axis, the identity's neighbourhood included); where a square
    root fails its residual test and ``n = 3``, :func:`_logm_schur3`. ``ok`` is
    False (``X`` zero) exactly where no real logarithm was found: a real
    eigenvalue ≤ 0 that is not a semisimple negative pair (MATH.md §2) — also one
    that only rounding made ≤ 0 (e.g. e⁻²¹ next to e¹⁸ in one matrix: its
    eigenvalues are not resolved in double precision).
    """
    n = A.shape[-1]
    batch = A.shape[:-2]
    R = _batch3(A)
    X, ok = _logm_iss(R)
    if n == 3 and not ok.all():
        for i in np.flatnonzero(~ok):
            X[i], ok[i] = _logm_schur3(R[i])
    return X.reshape(batch + (n, n)), ok.reshape(batch)


# ------------------------------------------------ SL(n): Proposition 1
@_jit
def _project_sl_many(M: Array) -> Array:
    """Nearest elements of SL(n) to ``(B, n, n)`` (Proposition 1, eqs. (20)–(23)).

    ``U S D Vᵀ`` from the SVD ``M = U Σ Vᵀ``, ``S = diag(1, …, 1, s)``,
    ``s = sign det(UVᵀ)``, ``D`` from :func:`_nearest_unimodular_diagonal`.
    """
    N, n = M.shape[0], M.shape[1]
    out = np.empty_like(M)
    for b in range(N):
        U, sig, Vt = np.linalg.svd(M[b])
        s = -1.0 if _det(U) * _det(Vt) < 0.0 else 1.0
        d = _nearest_unimodular_diagonal(sig, s)
        d[n - 1] *= s
        for i in range(n):
            for j in range(n):
                U[i, j] *= d[j]
        _mm(U, Vt, out[b])
    return out


@_inline
def _product(v: Array) -> float:
    """``Π v_i`` of a vector."""
    p = 1.0
    for x in v:
        p *= x
    return p


@_jit
def _nearest_unimodular_diagonal(sig: Array, s_last: float) -> Array:
    """Positive ``d`` with ``Π d = 1`` minimising ``Σ (σ_i − s_i d_i)²`` (Proposition 1).

    ``σ`` is sorted decreasingly, ``s = (1, …, 1, s_last)``. The stationarity
    conditions (21)–(23) ``d_i² − s_i σ_i d_i = λ`` define a curve; at a minimum
    at most the smallest coordinate is on the lower root (the Hessian of the
    Lagrangian must be positive on the constraint plane), so the curve is
    parametrised by ``x = d_n`` (:func:`_prop1_curve`). The constraint
    ``F(x) = log x + Σ log d_j = 0`` is solved for every root, and the root of
    least cost is returned.

    * ``F`` increases for ``x ≥ x* = max(0, s_n σ_n / 2)`` and ``F(1) ≥ 0``: one
      root in ``[x*, 1]``, found by safeguarded Newton (:func:`_prop1_root`).
    * On ``(0, x*)`` (only if ``s_n = +1``) ``F < log(Π σ / 2)``, so roots there
      exist only if ``Π σ > 2`` (far from the group); they are bracketed on a
      grid of 128 points and polished the same way (:func:`_prop1_roots_below`).
      ``F`` may have three roots (e.g. ``σ = (1.95, 1.95, 1.95)``), hence the
      comparison of costs.
    """
    n = len(sig)
    ds = np.empty(n - 1)
    x_star = max(0.0, 0.5 * s_last * sig[n - 1])
    candidates, count = np.empty(130), 0      # ≤ 1 root above x*, ≤ 129 below (grid)
    if x_star < 1.0:
        f_star = _prop1_curve(sig, s_last, x_star, ds)[0] if x_star > 0.0 else -math.inf
        if f_star < 0.0:
            candidates[0], count = _prop1_root(sig, s_last, x_star, 1.0, f_star, ds), 1
        elif f_star == 0.0:
            candidates[0], count = x_star, 1
    if s_last > 0 and _product(sig) > 2.0 and x_star > 0.0:
        count = _prop1_roots_below(sig, x_star, ds, candidates, count)
    best, best_cost = np.empty(n), math.inf
    for x in candidates[:count]:
        _prop1_curve(sig, s_last, x, ds)
        cost = (sig[n - 1] - s_last * x) ** 2
        for j in range(n - 1):
            cost += (sig[j] - ds[j]) ** 2
        if cost < best_cost:
            for j in range(n - 1):
                best[j] = ds[j]
            best[n - 1], best_cost = x, cost
    # Exact unit product: distribute the rounding of Π d over all coordinates.
    scale = _product(best) ** (-1.0 / n)
    for j in range(n):
        best[j] *= scale
    return best


@_jit
def _prop1_curve(sig: Array, s_last: float, x: float, ds: Array) -> tuple[float, float]:
    """``(F(x), F'(x))`` on the stationarity curve of Proposition 1, ``x = d_n``; ``ds`` ← d_j.

    ``λ = x² − s_n σ_n x`` and ``d_j = (σ_j + √(σ_j² − σ_n² + (2x − s_n σ_n)²)) / 2``,
    ``F(x) = log x + Σ log d_j``.
    """
    n = len(sig)
    last = sig[n - 1]
    dl = 2.0 * x - s_last * last
    F, dF = math.log(x), 1.0 / x
    for j in range(n - 1):
        r = math.sqrt(sig[j] * sig[j] - last * last + dl * dl)
        d = 0.5 * (sig[j] + r)
        ds[j] = d
        F += math.log(d)
        if r > 0.0:
            dF += dl / (r * d)
    return F, dF


@_jit
def _prop1_root(sig: Array, s_last: float, lo: float, hi: float, f_lo: float,
                ds: Array) -> float:
    """The root of ``F`` in the bracket ``[lo, hi]`` (``F(lo) = f_lo``): safeguarded Newton."""
    n = len(sig)
    det = _product(sig)
    x = min(max(sig[n - 1] / det ** (1.0 / n), lo), hi) if det > 0.0 else lo
    if not lo < x < hi:
        x = 0.5 * (lo + hi)
    for _ in range(200):
        F, dF = _prop1_curve(sig, s_last, x, ds)
        if F == 0.0:
            return x
        if (F < 0) == (f_lo < 0):
            lo = x
        else:
            hi = x
        step = F / dF if dF != 0.0 else 0.0
        if abs(step) <= 4e-16 * x:     # converged (before the bracket test: x may be lo)
            return x - step
        xn = x - step
        if not lo < xn < hi:
            xn = 0.5 * (lo + hi)
        if hi - lo <= 4e-16 * hi:
            return xn
        x = xn
    return x


@_jit
def _prop1_roots_below(sig: Array, x_star: float, ds: Array, roots: Array, count: int) -> int:
    """The roots of ``F`` on ``(0, x*)`` (``s_n = +1``): sign changes on a 128-point grid,
    each polished by :func:`_prop1_root`; written to ``roots[count:]``, the new count returned.
    """
    x_prev, f_prev = 0.0, -math.inf
    for i in range(1, 129):
        x = x_star * i / 128.0
        f = _prop1_curve(sig, 1.0, x, ds)[0]
        if (f_prev > 0.0) - (f_prev < 0.0) != (f > 0.0) - (f < 0.0):     # sign change
            roots[count] = x if f == 0.0 else _prop1_root(sig, 1.0, x_prev, x, f_prev, ds)
            count += 1
        x_prev, f_prev = x, f
    return count
