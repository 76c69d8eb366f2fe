"""Rⁿ under addition: the flat group on which Nelder–Mead is the classical one."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from liegeo.groups.base import CHECK_TOL, Array, LieGroup


class Rn(LieGroup):
    """The vector space Rⁿ as a Lie group under addition.

    Elements and Lie-algebra coordinates are both vectors of shape ``(..., n)``;
    ``exp`` and ``log`` are the identity and ``exp_at(base, v) = base + v``.
    Running :func:`liegeo.nelder_mead` on ``Rn(n)`` is exactly the classical
    algorithm of ``scipy.optimize.minimize(method="Nelder-Mead")``.

    Parameters
    ----------
    n : int
        Dimension, at least 1.

    Examples
    --------
    >>> from liegeo import Rn
    >>> Rn(2).geodesic([0.0, 0.0], [2.0, 4.0], 0.5)
    array([1., 2.])
    """

    charts = ("cartesian",)

    def __init__(self, n: int):
        if int(n) != n or n < 1:
            raise ValueError(f"Rn needs a positive integer dimension, got {n!r}")
        self.dim = int(n)
        self.shape = (self.dim,)
        self.name = f"R{self.dim}"

    def __repr__(self) -> str:
        return f"Rn({self.dim})"

    def identity(self) -> Array:
        return np.zeros(self.dim)

    def compose(self, a: ArrayLike, b: ArrayLike) -> Array:
        return np.add(self._member(a), self._member(b), dtype=float)

    def inverse(self, a: ArrayLike) -> Array:
        return -np.asarray(self._member(a), dtype=float)

    def hat(self, v: ArrayLike) -> Array:
        return self._check_coords(v).copy()

    def vee(self, X: ArrayLike) -> Array:
        return self._check_coords(X).copy()

    def exp(self, v: ArrayLike) -> Array:
        return self._check_coords(v).copy()

    def log(self, x: ArrayLike) -> Array:
        return np.array(self._member(x), dtype=float)

    def exp_at(self, base: ArrayLike, v: ArrayLike) -> Array:
        return np.asarray(self._member(base), dtype=float) + self._coords(v)

    def log_at(self, base: ArrayLike, x: ArrayLike) -> Array:
        return (np.asarray(self._member(x), dtype=float)
                - np.asarray(self._member(base), dtype=float))

    def norm(self, v: ArrayLike) -> Array:
        return np.linalg.norm(np.asarray(v, dtype=float), axis=-1)

    def distance(self, a: ArrayLike, b: ArrayLike) -> Array:
        """Euclidean distance ``‖b − a‖``; NaN/inf or a wrong shape raise NotInGroupError."""
        return self._guarded(lambda: self.norm(self.log_at(a, b)), a, b)

    def geodesic(self, a: ArrayLike, b: ArrayLike, t: ArrayLike) -> Array:
        """Straight line ``(1 - t) a + t b``.

        Written in scipy's arithmetic form so that the Nelder–Mead trial points
        on Rⁿ agree with ``scipy.optimize`` to the last bit.
        """
        t = np.asarray(t, dtype=float)[..., None]
        return self._guarded(lambda: (1.0 - t) * np.asarray(a, dtype=float)
                             + t * np.asarray(b, dtype=float), a, b)

    def mean(self, xs: ArrayLike, weights: ArrayLike | None = None,
             kind: str = "extrinsic") -> Array:
        """Arithmetic mean; on a flat space the extrinsic and intrinsic means agree."""
        if kind not in ("extrinsic", "intrinsic"):
            raise ValueError(f"kind must be 'extrinsic' or 'intrinsic', got {kind!r}")
        xs = np.asarray(xs, dtype=float) if self._trusted else self._check_shape(xs, "points")
        if weights is None:
            return np.mean(xs, axis=0)
        return np.average(xs, axis=0, weights=np.asarray(weights, dtype=float))

    def project(self, m: ArrayLike) -> Array:
        return self._check_shape(m).copy()

    def check(self, x: ArrayLike, tol: float = CHECK_TOL) -> Array:
        """Every finite vector of shape ``(..., n)`` is an element (``tol`` is not used)."""
        return self._check_shape(x)

    def to_coords(self, x: ArrayLike, chart: str | None = None) -> Array:
        self._chart(chart)
        return self._check_shape(x).copy()

    def from_coords(self, q: ArrayLike, chart: str | None = None) -> Array:
        self._chart(chart)
        return self._check_shape(q).copy()

    @property
    def view(self) -> str | None:
        """``"r2"`` (contours in the plane) for Rn(2), else ``None``."""
        return "r2" if self.dim == 2 else None

    def coord_names(self, chart: str | None = None) -> tuple[str, ...]:
        """``("$x_1$", …, "$x_n$")`` (no units: those of the problem)."""
        self._chart(chart)
        return tuple(f"$x_{{{k + 1}}}$" for k in range(self.dim))
