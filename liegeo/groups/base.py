"""The vocabulary every group answers (the Manopt idea, see STYLE.md).

The optimiser, the plots and the experiments only ever call the methods of
:class:`LieGroup`; adding a group means writing one small subclass.

Conventions
-----------
* Elements are plain numpy arrays: matrices of shape ``(..., n, n)`` for the
  matrix groups (SE(n) as homogeneous matrices), vectors ``(..., n)`` for Rⁿ.
* Lie-algebra coordinates are vectors of length :attr:`LieGroup.dim`.
* Leading batch dimensions are supported by ``compose``, ``inverse``,
  ``hat``, ``vee``, ``exp``, ``log``, ``exp_at``, ``log_at`` and
  ``distance``.
* Every public method checks that the elements it is given are on the group
  (:meth:`LieGroup.check`, a few µs for one 3×3 or 4×4 element) and raises
  :class:`NotInGroupError` naming the defect. :attr:`LieGroup.unchecked` is
  the same group without those checks, for elements the group produced
  itself (the optimiser's inner loop).
"""

from __future__ import annotations

import copy
import math
from abc import ABC, abstractmethod

import numpy as np
from numpy.typing import ArrayLike, NDArray

from liegeo.errors import NotInGroupError

Array = NDArray[np.float64]

#: Default tolerance of :meth:`LieGroup.check` on the defining equations.
#: Loose enough for elements that went through a few hundred floating-point
#: compositions, tight enough that a visibly wrong matrix (error ~1e-3) fails.
CHECK_TOL = 1e-8


#: Largest batch whose membership :func:`fast_members` tests element by element in Python
#: (~1 µs an element; the vectorised numpy check costs ~10–80 µs whatever the batch).
FAST_CHECK_MAX = 32


def fast_members(x: object, shape: tuple[int, ...], test) -> bool:
    """True if ``x`` is a float64 array of one element of ``shape`` or a batch of at most
    :data:`FAST_CHECK_MAX`, each passing ``test`` (a function of nested lists of floats).

    The fast path of ``check``: False means only "not shown here", and the caller runs
    its full (vectorised) check, which names the defect.
    """
    k = len(shape)
    if not (type(x) is np.ndarray and x.dtype == np.float64 and x.ndim >= k
            and x.shape[x.ndim - k:] == shape):
        return False
    if x.ndim == k:
        return bool(test(x.tolist()))
    if x.size > FAST_CHECK_MAX * math.prod(shape):
        return False
    return all(test(e) for e in x.reshape((-1,) + shape).tolist())


def as_rng(rng: int | np.random.Generator | None) -> np.random.Generator:
    """Return a numpy ``Generator`` from a seed, a generator or ``None``."""
    return rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)


class LieGroup(ABC):
    """Abstract base of every group in liegeo.

    Subclasses set :attr:`name`, :attr:`dim`, :attr:`shape` (the shape of one
    element) and :attr:`charts`, and implement the abstract methods. The
    defaults here give the left-invariant one-parameter-subgroup geometry
    ``exp_at(base, v) = base · exp(v)``; groups with another metric (SE(n)'s
    product geometry, Rⁿ) override ``exp_at`` / ``log_at``.
    """

    name: str = "LieGroup"
    #: True on the view returned by :attr:`unchecked`: membership is not checked.
    _trusted: bool = False
    dim: int
    shape: tuple[int, ...]
    #: Names of the local-coordinate charts, the first is the default.
    charts: tuple[str, ...] = ()
    #: Dimension d of the space the elements act on as image transforms (2 or 3);
    #: ``None`` for a group that is not a group of image transforms (Rⁿ).
    space_dim: int | None = None
    #: Whether an element moves points by a translation too (then an element is
    #: its own ``(d+1, d+1)`` homogeneous matrix; otherwise it is a ``(d, d)``
    #: linear map about the image centre).
    has_translation: bool = False
    #: Which simplex picture draws a run on the group (:func:`liegeo.viz.view_class`):
    #: ``"planar"`` (unit squares and a 3-D chart), ``"rotation"`` (rotation-vector
    #: ball), ``"r2"`` (contours in the plane), or ``None`` (no picture).
    view: str | None = None

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"

    def __eq__(self, other: object) -> bool:
        return type(self) is type(other) and repr(self) == repr(other)

    def __hash__(self) -> int:
        return hash(repr(self))

    # ----------------------------------------------------------------- algebra
    @abstractmethod
    def identity(self) -> Array:
        """The identity element, shape :attr:`shape`."""

    @abstractmethod
    def compose(self, a: ArrayLike, b: ArrayLike) -> Array:
        """Group product ``a · b``, broadcasting over leading dimensions."""

    @abstractmethod
    def inverse(self, a: ArrayLike) -> Array:
        """Group inverse ``a⁻¹``."""

    @abstractmethod
    def hat(self, v: ArrayLike) -> Array:
        """Lie-algebra element of the coordinates ``v``, shape ``(..., dim)``."""

    @abstractmethod
    def vee(self, X: ArrayLike) -> Array:
        """Coordinates, shape ``(..., dim)``, of the Lie-algebra element ``X``."""

    @abstractmethod
    def exp(self, v: ArrayLike) -> Array:
        """Group exponential at the identity of the coordinates ``v``."""

    @abstractmethod
    def log(self, x: ArrayLike) -> Array:
        """Inverse of :meth:`exp`: coordinates ``(..., dim)`` of ``log x``."""

    # --------------------------------------------------------------- geometry
    def exp_at(self, base: ArrayLike, v: ArrayLike) -> Array:
        """Step from ``base`` along the coordinates ``v``: ``base · exp(v)``."""
        base = self._member(base)
        return self.unchecked.compose(base, self.exp(v))

    def log_at(self, base: ArrayLike, x: ArrayLike) -> Array:
        """Direction from ``base`` to ``x``: ``log(base⁻¹ · x)`` (inverse of exp_at)."""
        base, x = self._member(base), self._member(x)
        u = self.unchecked
        return u.log(u.compose(u.inverse(base), x))

    def norm(self, v: ArrayLike) -> Array:
        """Length of the tangent coordinates ``v`` in the group's metric.

        The default is the Frobenius norm of ``hat(v)`` (MATH.md eqs. 6, 10).
        """
        X = self.hat(v)
        return np.sqrt(np.sum(X * X, axis=(-2, -1)))

    def distance(self, a: ArrayLike, b: ArrayLike) -> Array:
        """Distance ``‖log_at(a, b)‖`` in the metric of :meth:`norm`.

        Raises :class:`NotInGroupError` if ``a`` or ``b`` is not on the group.
        """
        u = self.unchecked
        return self._guarded(lambda: u.norm(u.log_at(a, b)), a, b)

    def geodesic(self, a: ArrayLike, b: ArrayLike, t: ArrayLike) -> Array:
        """Point(s) ``exp_at(a, t · log_at(a, b))`` on the curve from ``a`` to ``b``.

        Parameters
        ----------
        a, b : array, shape :attr:`shape`
            End points (``t = 0`` and ``t = 1``).
        t : float or array of shape ``(m,)``
            Curve parameter; values outside [0, 1] extrapolate (the
            Nelder–Mead reflection uses ``t = -1``).

        Returns
        -------
        array, shape ``shape`` or ``(m,) + shape``

        Raises
        ------
        NotInGroupError
            ``a`` or ``b`` is not on the group (see :meth:`check`).
        """
        t = np.asarray(t, dtype=float)
        u = self.unchecked
        return self._guarded(lambda: u.exp_at(a, t[..., None] * u.log_at(a, b)), a, b)

    @abstractmethod
    def mean(self, xs: ArrayLike, weights: ArrayLike | None = None,
             kind: str = "extrinsic") -> Array:
        """Mean of the elements ``xs``, shape ``(N,) + shape``."""

    @abstractmethod
    def project(self, m: ArrayLike) -> Array:
        """Nearest element of the group to the array ``m``."""

    @abstractmethod
    def check(self, x: ArrayLike, tol: float = CHECK_TOL) -> Array:
        """Validate ``x`` as an element (or batch) and return it as a float array.

        Raises
        ------
        NotInGroupError
            Wrong shape, non-finite entries, or a defining equation violated
            by more than ``tol``; the message names the defect and its size.
        """

    def random(self, rng: int | np.random.Generator | None = None,
               scale: float = 1.0, size: int | None = None) -> Array:
        """Random element(s) ``exp(scale · z)``, ``z`` standard normal coordinates."""
        rng = as_rng(rng)
        shape = (self.dim,) if size is None else (size, self.dim)
        return self.exp(scale * rng.standard_normal(shape))

    # ------------------------------------------------------ local coordinates
    def to_coords(self, x: ArrayLike, chart: str | None = None) -> Array:
        """Local coordinates of ``x`` in ``chart`` (default: the first of :attr:`charts`)."""
        raise NotImplementedError(f"{self.name} has no local-coordinate chart")

    def from_coords(self, q: ArrayLike, chart: str | None = None) -> Array:
        """Element of the local coordinates ``q`` in ``chart``."""
        raise NotImplementedError(f"{self.name} has no local-coordinate chart")

    def coord_names(self, chart: str | None = None) -> tuple[str, ...]:
        """Labels, with units, of the coordinates of ``chart`` (length :attr:`dim`).

        The default numbers them ``q1, q2, …`` (no units); groups with a
        chart override it.
        """
        self._chart(chart)
        return tuple(f"q{k + 1}" for k in range(self.dim))

    # ------------------------------------------------------ acting on space
    def matrix(self, x: ArrayLike, check: bool = True) -> Array:
        """Homogeneous matrix of the element(s) ``x`` acting on space, ``(..., d+1, d+1)``.

        ``d`` is :attr:`space_dim`. An element with a translation part
        (:attr:`has_translation`) is its own homogeneous matrix; a linear
        element ``(..., d, d)`` is embedded as ``[[x, 0], [0, 1]]`` (a map
        about the image centre). This is the only place in liegeo that turns
        a group element into an image transform.

        ``check=False`` skips the membership test (~40–90 µs) for callers whose
        elements come out of the group's own operations, such as the
        registration cost evaluated thousands of times per run.

        Raises
        ------
        NotInGroupError
            ``x`` is not an element (see :meth:`check`).
        ValueError
            The group does not act on space (:attr:`space_dim` is ``None``).
        """
        d = self._space_dim()
        x = self.check(x) if check else np.asarray(x, dtype=float)
        if self.has_translation:
            return np.array(x, dtype=float)
        m = np.zeros(x.shape[:-2] + (d + 1, d + 1))
        m[..., :d, :d] = x
        m[..., d, d] = 1.0
        return m

    def from_matrix(self, m: ArrayLike, tol: float = CHECK_TOL) -> Array:
        """The element(s) whose :meth:`matrix` is ``m``, shape ``(..., d+1, d+1)``.

        A group without translation also accepts its own ``(..., d, d)``
        elements. ``tol`` bounds the homogeneous row and, for a group without
        translation, the translation column (absolute, in the units of ``m``).

        Raises
        ------
        NotInGroupError
            ``m`` has the wrong shape, a last row other than ``(0, …, 0, 1)``,
            a translation the group does not have, or its linear part is not
            in the group; the message names the defect.
        ValueError
            The group does not act on space (:attr:`space_dim` is ``None``).
        """
        d = self._space_dim()
        m = np.asarray(m, dtype=float)
        if not self.has_translation and m.shape[-2:] == (d, d):
            return self.check(m)
        if m.ndim < 2 or m.shape[-2:] != (d + 1, d + 1):
            raise NotInGroupError(f"{self.name}: expected a homogeneous matrix of shape "
                                  f"(..., {d + 1}, {d + 1}), got {m.shape}")
        if not np.all(np.isfinite(m)):
            bad = int(np.count_nonzero(~np.isfinite(m)))
            raise NotInGroupError(f"{self.name}: matrix has {bad} non-finite entr"
                                  f"{'y' if bad == 1 else 'ies'} (NaN or inf)")
        last = np.zeros(d + 1)
        last[d] = 1.0
        row = float(np.max(np.abs(m[..., d, :] - last), initial=0.0))
        if not row <= tol:
            self._fail("deviation of the last row from (0, …, 0, 1)", row, tol)
        if self.has_translation:
            return self.check(m)
        t = float(np.max(np.linalg.norm(m[..., :d, d], axis=-1), initial=0.0))
        if not t <= tol:
            raise NotInGroupError(f"{self.name} has no translation part, but the matrix "
                                  f"translates by {t:.3g} (tolerance {tol:.1g}); use a group "
                                  "with translations (e.g. the rigid motions)")
        return self.check(m[..., :d, :d])

    def _space_dim(self) -> int:
        if self.space_dim is None:
            raise ValueError(f"{self.name} elements do not act on space as image transforms "
                             "(space_dim is None)")
        return self.space_dim

    def _chart(self, chart: str | None) -> str:
        """Resolve ``chart`` to one of :attr:`charts`, with a clear error."""
        if chart is None:
            return self.charts[0]
        if chart not in self.charts:
            raise ValueError(f"{self.name} has no chart {chart!r}; "
                             f"choose one of {list(self.charts)}")
        return chart

    # ------------------------------------------------------------- validation
    def _check_shape(self, x: ArrayLike, what: str = "element") -> Array:
        """Return ``x`` as a float array of shape ``(..., *shape)`` or raise."""
        try:
            x = np.asarray(x, dtype=float)
        except (TypeError, ValueError) as err:
            raise NotInGroupError(f"{self.name}: {what} is not a numeric array ({err})") from err
        k = len(self.shape)
        if x.ndim < k or x.shape[x.ndim - k:] != self.shape:
            raise NotInGroupError(
                f"{self.name}: {what} must have shape (..., {', '.join(map(str, self.shape))}), "
                f"got {x.shape}")
        if not np.all(np.isfinite(x)):
            bad = int(np.count_nonzero(~np.isfinite(x)))
            raise NotInGroupError(f"{self.name}: {what} has {bad} non-finite entr"
                                  f"{'y' if bad == 1 else 'ies'} (NaN or inf)")
        return x

    def _check_coords(self, v: ArrayLike) -> Array:
        """Return Lie-algebra coordinates as a float array ``(..., dim)`` or raise."""
        v = np.asarray(v, dtype=float)
        if v.ndim < 1 or v.shape[-1] != self.dim:
            raise ValueError(f"{self.name}: coordinates must have shape (..., {self.dim}), "
                             f"got {v.shape}")
        if not np.all(np.isfinite(v)):
            raise ValueError(f"{self.name}: coordinates contain NaN or inf")
        return v

    @property
    def unchecked(self) -> LieGroup:
        """This group without membership checks, for elements it produced itself.

        The same object in every other respect — a shallow copy with the same
        class, attributes and methods (``compose``, ``inverse``, ``exp``, ``log``,
        ``exp_at``, ``log_at``, ``distance``, ``geodesic``, ``mean``, ``project``,
        ``norm``, …), equal to the group — whose public methods skip the
        membership tests (:meth:`check` still checks: it is asked for
        explicitly). An element that is not on the group gives a wrong answer
        here, silently: use it only for elements that came out of the group's
        own operations, as the Nelder–Mead inner loop does.

        Examples
        --------
        >>> from liegeo import SO3
        >>> g = SO3()
        >>> fast = g.unchecked
        >>> fast == g, fast.unchecked is fast, g.unchecked is fast
        (True, True, True)
        """
        view = self.__dict__.get("_unchecked_view")
        if view is None:
            view = copy.copy(self)
            view._trusted = True
            view.__dict__["_unchecked_view"] = view
            self.__dict__["_unchecked_view"] = view
        return view

    def _member(self, x: ArrayLike) -> Array:
        """``x`` after :meth:`check` (returned as it is on the :attr:`unchecked` view)."""
        return x if self._trusted else self.check(x)

    def _coords(self, v: ArrayLike) -> Array:
        """Tangent coordinates after :meth:`_check_coords` (as they are when unchecked)."""
        return np.asarray(v, dtype=float) if self._trusted else self._check_coords(v)

    def _guarded(self, compute, *elements: ArrayLike) -> Array:
        """``compute()`` after :meth:`check` of every one of ``elements``.

        On the :attr:`unchecked` view, just ``compute()``. A non-finite result
        from valid elements (a NaN/inf curve parameter) raises ``ValueError``
        instead of returning NaN.
        """
        if self._trusted:
            return compute()
        for x in elements:
            self.check(x)
        out = compute()
        if not np.isfinite(out).all():
            raise ValueError(f"{self.name}: NaN or inf from finite elements "
                             "(is a curve parameter t NaN or inf?)")
        return out

    def _project_hint(self) -> str:
        """The sentence that closes a membership error: where the nearest element is."""
        return f"; {self!r}.project(x) gives the nearest element"

    def _fail(self, defect: str, size: float, tol: float) -> None:
        """Raise the standard :class:`NotInGroupError` for a violated equation."""
        raise NotInGroupError(f"{self.name}: not a group element: {defect} = {size:.3g} "
                              f"exceeds tolerance {tol:.1g}{self._project_hint()}")
