"""Geometric Nelder–Mead (MATH.md §3, the paper's section III), written once for every group.

The engine only asks the group the questions of the :class:`~liegeo.groups.base.LieGroup`
vocabulary — ``mean`` (the centroid), ``geodesic`` (the trial points),
``exp_at`` / ``log_at`` (the shrink, the start simplex), ``norm`` (the
diameter) — and never which group it is on. On :class:`~liegeo.Rn` those
questions have the answers of vector arithmetic, so the engine *is* the
classical algorithm of ``scipy.optimize.minimize(method="Nelder-Mead")`` and
takes exactly its steps; with ``chart=...`` the same engine runs on ``Rn(dim)``
over a chart's coordinates, which is the paper's baseline.

Reading the code: :func:`nelder_mead` validates its arguments into one
:class:`NelderMeadOptions` and builds the start simplex; ``_Run.loop`` asks
:func:`_stop_test` whether to stop, then calls :func:`_iterate` — one iteration as
scipy's ``_minimize_neldermead`` writes it, with the trial points named
``x_r, x_e, x_oc, x_ic`` — and keeps its :class:`~liegeo.history.IterationRecord`,
whose sentence :func:`liegeo.history.explain` writes from the record's numbers.

One iteration (MATH.md §3, the paper's section III): order the n + 1
vertices, f(x_1) ≤ … ≤ f(x_{n+1}); take the centroid c = mean(x_1 … x_n)
(the group's extrinsic mean, eqs. (13), (27)); evaluate trial points on
the geodesic from c away from the worst vertex,
``p(t) = group.geodesic(c, x_{n+1}, -t)`` = c·exp(−t·log(c⁻¹x_{n+1})) —
reflection x_r = p(α), expansion x_e = p(αγ), outside contraction
x_oc = p(αβ), inside contraction x_ic = p(−β) — and accept one by the
classical rules; otherwise shrink, ``x_i ← exp_at(x_1, δ·log_at(x_1, x_i))``
(the geodesic from x_1 towards x_i at δ). The comparisons, the
tie-breaking of the ordering (``np.argsort``) and the counting of
evaluations are those of scipy's ``_minimize_neldermead``, so on ``Rn``
both take the same steps to the bit. The inner loop calls ``group.unchecked``
(the user's inputs are checked once, at the start); the result names the
user's group.

The objective ``f(x)`` receives a copy of a group element and must return
one real number: a Python ``float`` or ``int``, a numpy real scalar, or a real
array of size 1. Anything else — ``str``, ``bytes``, ``None``, ``bool``,
``complex``, arrays of another size — is refused with a ``TypeError`` naming
the returned type (a ``bool`` too: a comparison returned where a cost was
meant). NaN and ±inf are treated as ``+inf`` (a point where f is undefined is
never preferred) and recorded as ``+inf``.

The default start steps are ``h_k = DEFAULT_STEP/‖e_k‖`` (radians, millimetres,
stretch, shear per coordinate), so that every start edge has the same length
in the metric of the searched space (the group's; Euclidean in chart mode).

Chart mode (``chart=...``, the paper's baseline) runs the same engine on
``Rn(dim)`` minimising ``q ↦ f(group.from_coords(q, chart))`` from
``group.to_coords(x0)``. Every point in the result and its history is
converted back to a group element; ``xtol`` and the diameter are then
Euclidean distances between coordinate vectors.

The collapse test: the simplex counts as collapsed when its vertices are
numerically affinely dependent, i.e. the smallest singular value of the n×n
matrix of tangent coordinates ``log_at(x_1, x_i)`` is below ``collapse_tol``
times the largest. A ``callback`` raising ``StopIteration`` ends the run with
``message="callback: ..."``; a KeyboardInterrupt (a student pressing stop in
Jupyter) returns the best simplex of the last completed iteration instead of
raising.

Example
-------
>>> import numpy as np
>>> from liegeo import Rn, nelder_mead
>>> res = nelder_mead(lambda x: np.sum((x - 1.0) ** 2), np.zeros(2), Rn(2), steps=0.5)
>>> res.converged, np.allclose(res.x, 1.0, atol=1e-5)
(True, True)
"""

from __future__ import annotations

import math
import numbers
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from liegeo.groups import Rn, by_name, from_repr
from liegeo.groups._kernels_shared import _det
from liegeo.groups.base import Array, LieGroup
from liegeo.history import (
    IterationRecord,
    Trial,
    pack_history,
    read_npz,
    unpack_history,
    write_npz,
)

#: Length, in the metric of the searched space, of each edge of the default start simplex.
DEFAULT_STEP = 0.1

#: The ``message`` of a run a KeyboardInterrupt stopped (Ctrl-C, a notebook's stop button),
#: exactly: the layers above stop their own work on it.
INTERRUPTED_MESSAGE = "interrupted"


@dataclass
class NelderMeadResult:
    """Outcome of :func:`nelder_mead`.

    Attributes
    ----------
    x : array, shape ``group.shape``
        Best vertex found (a group element, also in chart mode).
    fun : float
        ``f(x)``.
    nit : int
        Number of completed iterations (``len(history)``). scipy's ``nit`` counts
        one more, because scipy starts its counter at 1.
    nfev : int
        Number of calls of ``f``, the n + 1 start vertices included.
    converged : bool
        True when ``xtol`` or ``ftol`` stopped the run at a finite f(x_1) with at
        least one other vertex finite.
    message : str
        Why the run stopped. It starts with the name of what fired:
        ``"xtol"``, ``"ftol"``, ``"maxiter"``, ``"maxfev"``, ``"collapsed"``,
        ``"callback"``, ``"interrupted"`` (exactly), ``"nonfinite"`` (the
        simplex met xtol or ftol but f was never finite, or was finite at
        x_1 alone, every other vertex NaN or ±inf: the simplex only shrank
        onto x_1, nothing was shown to be minimal there), or ``"error"`` on
        the partial result attached to an exception.
    simplex : array, shape ``(n + 1,) + group.shape``
        Final vertices, best first.
    fvals : array, shape ``(n + 1,)``
        Their function values.
    history : list of IterationRecord
        One record per completed iteration (see :mod:`liegeo.history`).
    group : LieGroup
        The group searched.
    chart : str or None
        The chart of a chart-mode run (the classical baseline), None for the
        geometric algorithm.
    restarts : int
        How many times ``restart=True`` rebuilt a collapsed simplex.
    """

    x: Array
    fun: float
    nit: int
    nfev: int
    converged: bool
    message: str
    simplex: Array
    fvals: Array
    history: list[IterationRecord] = field(default_factory=list)
    group: LieGroup | None = None
    chart: str | None = None
    restarts: int = 0

    def save(self, path: str | os.PathLike) -> None:
        """Write the result and its whole history to one ``.npz`` file (no pickle).

        Arrays are stored as numpy arrays; the scalars, the message, the chart
        and ``repr(group)`` as a JSON header. Read back with :meth:`load`.
        """
        arrays = {"x": np.asarray(self.x, dtype=float), "fun": np.array(float(self.fun)),
                  "simplex": np.asarray(self.simplex, dtype=float),
                  "fvals": np.asarray(self.fvals, dtype=float), **pack_history(self.history)}
        meta = {"kind": "NelderMeadResult", "nit": int(self.nit), "nfev": int(self.nfev),
                "converged": bool(self.converged), "message": self.message,
                "group": repr(self.group), "chart": self.chart, "restarts": int(self.restarts)}
        write_npz(path, arrays, meta)

    @classmethod
    def load(cls, path: str | os.PathLike) -> NelderMeadResult:
        """Read a result written by :meth:`save` (``np.load(..., allow_pickle=False)``).

        The group is rebuilt from its ``repr`` (e.g. ``"SE3(length_scale=10.0)"``)
        by :func:`liegeo.groups.from_repr`, which passes the registered class the
        repr's literal arguments only; nothing in the file is executed.
        """
        arrays, meta = read_npz(path)
        if meta.get("kind") != "NelderMeadResult":
            raise ValueError(f"{os.fspath(path)!r} does not hold a NelderMeadResult")
        return cls(x=arrays["x"], fun=float(arrays["fun"]), nit=meta["nit"], nfev=meta["nfev"],
                   converged=meta["converged"], message=meta["message"],
                   simplex=arrays["simplex"], fvals=arrays["fvals"],
                   history=unpack_history(arrays), group=from_repr(meta["group"]),
                   chart=meta["chart"], restarts=meta["restarts"])


def _number(name: str, value: object) -> float:
    """``value`` as a float, refusing what is not a real number (bools included)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a real number, got {type(value).__name__} {value!r:.40}")
    return float(value)


@dataclass(frozen=True)
class NelderMeadOptions:
    """Every setting of one :func:`nelder_mead` run, in one place, validated once.

    Build it with :meth:`for_dimension` (which applies scipy's default caps and
    Gao–Han's adaptive coefficients); constructing it directly validates too.

    Attributes
    ----------
    alpha, gamma, beta, delta : float
        Reflection α > 0, expansion γ > 1, contraction 0 < β < 1, shrink
        0 < δ < 1 (scipy's ρ, χ, ψ, σ).
    xtol, ftol : float
        Stop when ``max_i d(x_1, x_i) < xtol`` or ``f(x_{n+1}) − f(x_1) < ftol``.
    maxiter, maxfev : int or math.inf
        Caps on iterations and on calls of f.
    restart : bool
        Rebuild a collapsed simplex instead of stopping.
    collapse_tol : float
        Singular-value ratio below which the simplex counts as collapsed.
    """

    alpha: float = 1.0
    gamma: float = 2.0
    beta: float = 0.5
    delta: float = 0.5
    xtol: float = 1e-6
    ftol: float = 0.0
    maxiter: float = math.inf
    maxfev: float = math.inf
    restart: bool = False
    collapse_tol: float = 1e-10

    def __post_init__(self) -> None:
        a, g, b, d = (_number(k, getattr(self, k)) for k in ("alpha", "gamma", "beta", "delta"))
        for name, ok, rule in (("alpha", a > 0, "> 0"), ("gamma", g > 1, "> 1"),
                               ("beta", 0 < b < 1, "in (0, 1)"),
                               ("delta", 0 < d < 1, "in (0, 1)")):
            if not ok:
                raise ValueError(f"{name} must be {rule}, got {getattr(self, name)!r}")
        for name in ("xtol", "ftol", "collapse_tol"):
            if not _number(name, getattr(self, name)) >= 0:
                raise ValueError(f"{name} must be a non-negative number, "
                                 f"got {getattr(self, name)!r}")
        for name in ("maxiter", "maxfev"):
            value = getattr(self, name)
            whole = (isinstance(value, numbers.Integral) and not isinstance(value, bool)
                     or isinstance(value, float) and (value.is_integer() or value == math.inf))
            if not (whole and value >= 0):
                raise ValueError(f"{name} must be a non-negative integer, got {value!r}")

    @classmethod
    def for_dimension(cls, n: int, *, adaptive: bool = False, maxiter: int | None = None,
                      maxfev: int | None = None, **options) -> NelderMeadOptions:
        """Options for an n-dimensional search with scipy's rules for the defaults.

        Caps: both ``200·n`` if neither is given, else the missing one unlimited.
        ``adaptive=True`` sets Gao & Han's (2012) α = 1, γ = 1 + 2/n,
        β = 3/4 − 1/(2n), δ = 1 − 1/n; the four coefficients must then be left out
        (or at their defaults).
        """
        if adaptive:
            if any(options.pop(k, v) != v for k, v in (("alpha", 1.0), ("gamma", 2.0),
                                                         ("beta", 0.5), ("delta", 0.5))):
                raise ValueError("adaptive=True sets alpha, gamma, beta, delta itself; "
                                 "leave them at their defaults")
            dim = float(n)
            options.update(alpha=1.0, gamma=1 + 2 / dim, beta=0.75 - 1 / (2 * dim),
                           delta=1 - 1 / dim)
        if maxiter is None and maxfev is None:
            maxiter = maxfev = 200 * n
        return cls(maxiter=math.inf if maxiter is None else maxiter,
                   maxfev=math.inf if maxfev is None else maxfev, **options)

    @property
    def trial_parameters(self) -> Array:
        """``t`` of x_r, x_e, x_oc, x_ic on ``geodesic(c, x_w, t)`` = p(−t).

        p(α), p(αγ), p(αβ), p(−β) of MATH.md §3 (scipy's xr, xe, xc, xcc).
        """
        a, g, b = self.alpha, self.gamma, self.beta
        return np.array([-a, -(a * g), -(a * b), b])


class _BudgetExhausted(Exception):
    """Internal: the next call of f would exceed ``maxfev``."""


def nelder_mead(
    f: Callable[[Array], float], x0: ArrayLike, group: LieGroup | str | type[LieGroup],
    steps: ArrayLike | None = None, *, chart: str | None = None, alpha: float = 1.0,
    gamma: float = 2.0, beta: float = 0.5, delta: float = 0.5, xtol: float = 1e-6,
    ftol: float = 0.0, maxiter: int | None = None, maxfev: int | None = None,
    initial_simplex: ArrayLike | None = None, adaptive: bool = False,
    callback: Callable[[IterationRecord], object] | None = None, restart: bool = False,
    collapse_tol: float = 1e-10, diameter: Callable[[Array], float] | None = None,
) -> NelderMeadResult:
    """Minimise ``f`` over a Lie group by the geometric Nelder–Mead simplex search.

    Iteration, objective and chart mode: the module docstring, MATH.md §3; on ``Rn``: scipy's.

    Parameters
    ----------
    f : callable
        ``f(x) -> float`` for a group element ``x`` of shape ``group.shape`` (a
        copy): one real number; other types raise ``TypeError``; NaN and ±inf
        count (and are recorded) as ``+inf``.
    x0 : array, shape ``group.shape``
        Start element, validated by ``group.check``.
    group : LieGroup, group class or str
        The group searched (``Rn(n)``: the classical algorithm); a class or a name
        of :data:`liegeo.groups.GROUPS` is made by :func:`liegeo.groups.by_name`.
    steps : float or array of shape ``(group.dim,)``, optional
        Start-simplex steps h_k per Lie-algebra (or chart) coordinate: the simplex
        is x0 and ``exp_at(x0, h_k e_k)``. Default: every start edge has length
        :data:`DEFAULT_STEP` in the metric of the searched space.
    chart : str, optional
        Run the classical algorithm on this chart's coordinates (the paper's baseline);
        results are still group elements, ``xtol`` is then Euclidean.
    alpha, gamma, beta, delta : float
        Reflection α > 0, expansion γ > 1, contraction 0 < β < 1, shrink
        0 < δ < 1 (scipy's ρ, χ, ψ, σ). Defaults are the paper's 1, 2, 1/2, 1/2.
    xtol, ftol : float
        Stop when the diameter ``max_i d(x_1, x_i) < xtol`` (the paper's test) or
        ``f(x_{n+1}) − f(x_1) < ftol`` (default 0: off).
    diameter : callable, optional
        ``diameter(E) -> float`` of the elements ``E``, shape ``(dim + 1,) + group.shape``,
        best first, replaces ``max_i d(x_1, x_i)`` in the xtol test (both methods alike).
    maxiter, maxfev : int, optional
        Caps on iterations and on calls of f: both ``200·dim`` if neither is given
        (scipy's rule), else the other unlimited. An iteration that would exceed
        ``maxfev`` is abandoned, as in scipy.
    initial_simplex : array, shape ``(dim + 1,) + group.shape``, optional
        Start vertices (group elements); overrides ``x0`` and ``steps``.
    adaptive : bool
        Gao & Han's (2012) dimension-dependent coefficients, as scipy's.
    callback : callable, optional
        ``callback(record)`` after every iteration; ``StopIteration`` stops the run.
    restart : bool
        Rebuild a collapsed simplex around x_1 with the start offsets and go on.
    collapse_tol : float
        Collapsed: smallest/largest singular value of ``log_at(x_1, x_i)`` below
        this (0: off; scipy has no such test).

    Returns
    -------
    NelderMeadResult
        Also after a KeyboardInterrupt (``"interrupted"``); not converged if f was never finite.

    Raises
    ------
    NotInGroupError
        ``x0`` or a vertex of ``initial_simplex`` is not in the group.
    TypeError, ValueError
        A bad group, f, callback, return value of f, step, coefficient,
        tolerance, cap or chart; a degenerate start simplex.
    Exception
        Whatever ``f`` or ``callback`` raised, the result so far as ``err.partial_result``.
    """
    group = _checked_call(group, f, callback, chart)
    options = NelderMeadOptions.for_dimension(
        group.dim, adaptive=adaptive, maxiter=maxiter, maxfev=maxfev, alpha=alpha,
        gamma=gamma, beta=beta, delta=delta, xtol=xtol, ftol=ftol, restart=bool(restart),
        collapse_tol=collapse_tol)
    space = group if chart is None else Rn(group.dim)
    vertices, offsets = _start_simplex(group, space, chart, x0, steps, initial_simplex,
                                       options.collapse_tol)
    return _Run(f, group, space, chart, options, callback, diameter).search(vertices, offsets)


def _checked_call(group: object, f: object, callback: object, chart: str | None) -> LieGroup:
    """The group of a :func:`nelder_mead` call, after refusing a bad f, callback or chart."""
    group = _as_group(group)
    if not callable(f):
        raise TypeError(f"f must be callable (the objective), got {type(f).__name__}")
    if callback is not None and not callable(callback):
        raise TypeError(f"callback must be callable, got {type(callback).__name__}")
    if chart is not None and chart not in group.charts:
        raise ValueError(f"{group.name} has no chart {chart!r}; choose one of "
                         f"{list(group.charts)} (or chart=None for the geometric search)")
    return group


def _as_group(group: object) -> LieGroup:
    """``group`` as a LieGroup instance; a class or a name goes through the registry."""
    try:
        return by_name(group)
    except (TypeError, ValueError) as err:
        if isinstance(group, type) and issubclass(group, LieGroup):
            why = (f"the class {group.__name__} cannot be made without arguments ({err}); "
                   f"pass an instance such as Rn(2)")
        else:
            why = str(err)
        raise type(err)(f"nelder_mead: group must be a LieGroup such as SO3() or Rn(2), a group "
                        f"class such as SO3, or a name such as 'SO3'; got {group!r:.60}: "
                        f"{why}") from err


def _start_simplex(group, space, chart, x0, steps, initial_simplex, collapse_tol):
    """Start vertices (working points of ``space``) and their offsets ``log_at(v_0, v_k)``."""
    n = group.dim
    x0 = group.check(x0)
    if x0.shape != group.shape:
        raise ValueError(f"x0 must be one element of shape {group.shape}, got {x0.shape}")
    if initial_simplex is None:
        offsets = np.diag(_steps(space, steps))
        start = space.check(x0 if chart is None else group.to_coords(x0, chart))
        vertices = np.concatenate([start[None], space.exp_at(start, offsets)])
    else:
        if steps is not None:
            raise ValueError("give steps or initial_simplex, not both")
        sim = group.check(initial_simplex)
        if sim.shape != (n + 1,) + group.shape:
            raise ValueError(f"initial_simplex must have shape {(n + 1,) + group.shape}, "
                             f"got {sim.shape}")
        vertices = sim if chart is None else np.stack([group.to_coords(v, chart) for v in sim])
        offsets = space.log_at(vertices[0], vertices[1:])
    _, ratio = _shape_of(space, space.log_at(vertices[0], vertices[1:]))
    if not ratio >= max(collapse_tol, np.finfo(float).eps):
        raise ValueError(f"the start simplex is degenerate: its edge vectors are affinely "
                         f"dependent (smallest/largest singular value {ratio:.3g})")
    return vertices, offsets


def _steps(space, steps):
    """Start-simplex steps as a vector of length ``space.dim``."""
    if steps is None:
        return DEFAULT_STEP / space.norm(np.eye(space.dim))
    h = np.asarray(steps, dtype=float)
    if h.ndim == 0:
        h = np.full(space.dim, float(h))
    if h.shape != (space.dim,):
        raise ValueError(f"steps must be a scalar or have shape ({space.dim},), got {h.shape}")
    if not np.all(np.isfinite(h)) or np.any(h == 0):
        raise ValueError(f"steps must be finite and non-zero, got {h}")
    return h


def _shape_of(space, edges):
    """Diameter ``max_i ‖e_i‖`` and singular-value ratio of the edge vectors ``e_i``.

    ``edges`` are the tangent coordinates ``log_at(x_1, x_i)``, i = 2 … n+1, so the
    diameter is ``max_i d(x_1, x_i)`` in the metric of ``space.norm``.
    """
    return float(np.max(space.norm(edges))), _shape_of_ratio(edges)


def _collapse_ratio(edges: Array, collapse_tol: float) -> float:
    """The singular-value ratio of ``edges`` (n×n) where the collapse test needs it.

    ``σ_n/σ_1 ≥ |det E| / σ_1ⁿ ≥ |det E| / ‖E‖_Fⁿ`` (since ``|det E| = Π σ_i ≤
    σ_n σ_1ⁿ⁻¹``). When that bound — one LU (compiled, ~0.5 µs), against ~7 µs for an
    SVD — is at least twice ``collapse_tol``, the test cannot fire and the bound is
    returned; otherwise the exact ratio (the margin 2 covers the rounding of the
    determinant, relative ~n·ε·κ, far below 1 wherever the bound reaches 2e-10).
    """
    flat = edges.ravel()
    size = float(flat @ flat) ** (0.5 * len(edges))
    if size > 0.0:
        bound = abs(_det(np.ascontiguousarray(edges))) / size
        if bound >= 2.0 * collapse_tol:          # False for NaN: then the exact ratio
            return bound
    return _shape_of_ratio(edges)


def _shape_of_ratio(edges: Array) -> float:
    sv = np.linalg.svd(edges, compute_uv=False)
    return float(sv[-1] / sv[0]) if sv[0] > 0 else 0.0


def _real(out: object) -> float:
    """f's return value as a float; what is not one real number is refused by its type."""
    if type(out) is float:                          # the hot path
        return out
    if isinstance(out, numbers.Real) and not isinstance(out, (bool, np.bool_)):
        return float(out)                           # int, np.float64, np.int64, Fraction …
    if isinstance(out, np.ndarray) and out.size == 1 and out.dtype.kind in "iuf":
        return float(out.reshape(()))
    hint = {str: "convert it with float(...) if it holds a number",
            bytes: "convert it with float(...) if it holds a number",
            type(None): "did f forget to return its value?",
            bool: "a comparison was returned where a cost was meant",
            np.bool_: "a comparison was returned where a cost was meant",
            complex: "take .real or abs(...) of it",
            np.ndarray: "return one number, e.g. float(np.sum(...))"}
    kind = next((v for k, v in hint.items() if isinstance(out, k)),
                "return one real number, e.g. a float")
    shape = f" of shape {out.shape}, dtype {out.dtype}" if isinstance(out, np.ndarray) else ""
    raise TypeError(f"f must return a real number, got {type(out).__name__}{shape} "
                    f"{out!r:.60} ({kind})")


class _Stop(NamedTuple):
    """Why a run stops: the test that fired, the message, whether it converged."""

    name: str
    message: str
    converged: bool


def _stop_test(o: NelderMeadOptions, diameter: float, ratio: float, fvals: Array, nfev: int,
               nit: int) -> _Stop | None:
    """The stop tests (MATH.md §3 step 6) on the sorted simplex, first to fire wins; None: go on.

    xtol and ftol are convergence only where f(x_1) is finite: the best vertex
    is the best value ever seen, so an infinite f(x_1) means f was never finite
    (NaN and ±inf count as +inf) and the simplex merely shrank.
    """
    spread = float(fvals[-1]) - float(fvals[0])
    if diameter < o.xtol:
        stop = _Stop("xtol", f"xtol: max_i d(x_1, x_i) = {diameter:.3g} < xtol = {o.xtol:.3g}",
                     True)
    elif spread < o.ftol:
        stop = _Stop("ftol", f"ftol: f(x_{len(fvals)}) - f(x_1) = {spread:.3g} < "
                     f"ftol = {o.ftol:.3g}", True)
    elif nfev >= o.maxfev:
        stop = _Stop("maxfev", _maxfev_message(nfev), False)
    elif nit >= o.maxiter:
        stop = _Stop("maxiter", f"maxiter: {nit} iterations reached", False)
    elif ratio < o.collapse_tol:
        stop = _Stop("collapsed", f"collapsed: the vertices are affinely dependent "
                     f"(smallest/largest singular value of log_at(x_1, x_i) = {ratio:.3g} < "
                     f"collapse_tol = {o.collapse_tol:.3g})", False)
    else:
        return None
    if math.isfinite(fvals[0]) or nfev == 0:
        if stop.converged and len(fvals) > 1 and np.isinf(fvals[1:]).all():
            # only x_1 was ever finite among the vertices: shrinking onto it says nothing
            # about f near x_1 (f may have turned NaN there), so it is no minimum
            return _Stop("nonfinite", f"nonfinite: every vertex but x_1 has f NaN or ±inf "
                         f"(f(x_1) = {float(fvals[0]):.6g}), so the simplex only shrank onto "
                         f"x_1 until {stop.message}; x_1 is not a minimum that was found", False)
        return stop
    never = f"f was never finite: all {nfev} values were NaN or ±inf"
    if stop.converged:
        return _Stop("nonfinite", f"nonfinite: {never}, so nothing was minimised (the simplex "
                     f"shrank until {stop.message})", False)
    return stop._replace(message=f"{stop.message}; {never}")


def _maxfev_message(nfev: int) -> str:
    return f"maxfev: {nfev} function evaluations reached"


class _Run:
    """State of one search: the sorted simplex, the counts, the history.

    The simplex is held three ways, sorted best first: ``X`` the working points
    (group elements, or chart coordinates in chart mode), ``E`` the group
    elements, ``F`` the values. Every call of the searched space in the inner
    loop goes through the one attribute :attr:`g`; chart mode also calls
    ``group.from_coords`` (coordinates in, an element out).
    """

    def __init__(self, f, group, space, chart, options, callback, metric=None):
        self.f, self.group, self.chart, self.o, self.callback = f, group, chart, options, callback
        self.metric = metric          # diameter of the elements, or None: max_i d(x_1, x_i)
        self.g = space.unchecked      # inputs were checked once, in _start_simplex
        if chart is not None:
            self.element = self._from_chart
            self.unchecked_group = group.unchecked
        self.t = options.trial_parameters
        self.nfev, self.restarts = 0, 0
        self.history: list[IterationRecord] = []
        self.X = self.E = self.F = self.edges = None     # read by result() at any moment
        #: max_i d(x_1, x_i); the edges' singular-value ratio, or (see _collapse_ratio) a
        #: lower bound of it that already clears collapse_tol
        self.diameter, self.ratio = math.inf, 1.0

    def value(self, e):
        """f at the group element ``e`` as the algorithm uses it; counts the call."""
        if self.nfev >= self.o.maxfev:
            raise _BudgetExhausted
        self.nfev += 1
        value = _real(self.f(e.copy()))      # whatever f raises propagates unchanged
        return value if math.isfinite(value) else math.inf

    def element(self, p):
        """The group element of the working point ``p`` (replaced in chart mode, see init)."""
        return p

    def _from_chart(self, p):
        return self.unchecked_group.from_coords(p, self.chart)   # p comes from the engine

    def evaluate(self, p):
        """(f value, group element) of the working point ``p``."""
        e = self.element(p)
        return self.value(e), e

    def evaluate_all(self, points):
        """f values and elements of several working points, evaluated in order."""
        E = np.stack([self.element(p) for p in points])
        return np.array([self.value(e) for e in E]), E

    def result(self, message, converged=False):
        return NelderMeadResult(
            x=self.E[0], fun=float(self.F[0]), nit=len(self.history), nfev=self.nfev,
            converged=converged, message=message, simplex=self.E, fvals=self.F,
            history=self.history, group=self.group, chart=self.chart, restarts=self.restarts)

    def set_simplex(self, X, E, F, order=None, edges=None):
        """Sort by f (``np.argsort``, scipy's ties) and measure; ``edges`` if already known."""
        order = F.argsort() if order is None else order
        self.X, self.F = X[order], F[order]
        self.E = self.X if self.chart is None else E[order]    # the elements are the points
        self.edges = self.g.log_at(self.X[0], self.X[1:]) if edges is None else edges
        # the exact diameter of _shape_of (or the caller's metric of the elements); the
        # ratio exact where the collapse test needs it
        self.diameter = (float(self.g.norm(self.edges).max()) if self.metric is None
                         else float(self.metric(self.E)))
        self.ratio = _collapse_ratio(self.edges, self.o.collapse_tol)

    def start(self, vertices):
        """Evaluate and sort the start vertices (unevaluated ones keep f = inf)."""
        E = np.stack([self.element(v) for v in vertices])
        F = np.full(len(vertices), math.inf)
        self.X, self.E, self.F = vertices, E, F
        try:
            for i in range(len(vertices)):
                F[i] = self.value(E[i])
        except _BudgetExhausted:
            pass
        finally:
            self.set_simplex(vertices, E, F)

    def search(self, vertices, offsets):
        """The whole run; the result, also after an interrupt; f's errors carry it."""
        try:
            self.start(vertices)
            message, converged = self.loop(offsets)
        except KeyboardInterrupt:
            message, converged = INTERRUPTED_MESSAGE, False
        except Exception as err:
            err.partial_result = self.result(f"error: {type(err).__name__}: {err}")
            raise
        if self.restarts and message != INTERRUPTED_MESSAGE:
            message += f" (after {self.restarts} restart{'s' if self.restarts > 1 else ''})"
        return self.result(message, converged)

    def loop(self, offsets):
        """Iterate until a stop test fires: (message, converged)."""
        since_restart = 0
        while True:
            stop = _stop_test(self.o, self.diameter, self.ratio, self.F, self.nfev,
                              len(self.history))
            rebuild = (stop is not None and stop.name == "collapsed" and self.o.restart
                       and since_restart > 0)
            if stop is not None and not rebuild:
                return stop.message, stop.converged
            try:
                if rebuild:                   # collapsed: rebuild around x_1 and go on
                    self.restart(offsets)
                    since_restart = 0
                    continue
                record = _iterate(self)
            except _BudgetExhausted:
                return _maxfev_message(self.nfev), False
            self.history.append(record)
            since_restart += 1
            if self.callback is not None:
                try:
                    self.callback(record)
                except StopIteration as stop:
                    return f"callback: stopped after iteration {record.iteration}" + (
                        f" ({stop})" if str(stop) else ""), False

    def restart(self, offsets):
        """Replace x_2 … x_{n+1} by ``exp_at(x_1, offsets)``: the start simplex's shape."""
        X, E, F = self.X, self.E, self.F
        rebuilt = self.g.exp_at(X[0], offsets)
        F_s, E_s = self.evaluate_all(rebuilt)
        self.set_simplex(np.concatenate([X[:1], rebuilt]), np.concatenate([E[:1], E_s]),
                         np.concatenate([F[:1], F_s]))
        self.restarts += 1

    def replace_worst(self, x, e, v):
        """Put the accepted trial point in x_w's place and re-sort.

        When x_1 keeps its place only the edge to the new vertex is new, so the
        other tangent coordinates ``log_at(x_1, x_i)`` are reused.
        """
        X, F = self.X.copy(), self.F.copy()
        X[-1], F[-1] = x, v
        if self.chart is None:
            E = X
        else:
            E = self.E.copy()
            E[-1] = e
        order = F.argsort()      # np.argsort without its Python wrapper
        edges = None
        if order[0] == 0:                 # edges[i − 1] = log_at(x_1, X[i]), re-sorted
            edges = np.concatenate([self.edges[:-1], self.g.log_at(X[0], x[None])])
            edges = edges[order[1:] - 1]
        self.set_simplex(X, E, F, order, edges)


def _iterate(run: _Run) -> IterationRecord:
    """One iteration, MATH.md §3 steps 2–5, written as scipy's ``_minimize_neldermead``."""
    g, X, E, F = run.g, run.X, run.E, run.F
    f_1, f_n, f_w = float(F[0]), float(F[-2]), float(F[-1])
    c = g.mean(X[:-1])                                    # centroid of the n best
    x_r, x_e, x_oc, x_ic = g.geodesic(c, X[-1], run.t)    # p(α), p(αγ), p(αβ), p(−β)
    f_r, e_r = run.evaluate(x_r)
    trials = [("reflect", e_r, f_r)]
    new = None                          # (point, element, value) replacing x_w
    if f_r < f_1:
        f_e, e_e = run.evaluate(x_e)
        trials.append(("expand", e_e, f_e))
        if f_e < f_r:
            operation, new = "expand", (x_e, e_e, f_e)
        else:
            operation, new = "reflect", (x_r, e_r, f_r)
    elif f_r < f_n:
        operation, new = "reflect", (x_r, e_r, f_r)
    elif f_r < f_w:
        f_oc, e_oc = run.evaluate(x_oc)
        trials.append(("contract_outside", e_oc, f_oc))
        if f_oc <= f_r:
            operation, new = "contract_outside", (x_oc, e_oc, f_oc)
        else:
            operation = "shrink"
    else:
        f_ic, e_ic = run.evaluate(x_ic)
        trials.append(("contract_inside", e_ic, f_ic))
        if f_ic < f_w:
            operation, new = "contract_inside", (x_ic, e_ic, f_ic)
        else:
            operation = "shrink"

    if new is None:                     # shrink towards the best vertex
        shrunk = g.exp_at(X[0], run.o.delta * g.log_at(X[0], X[1:]))
        F_s, E_s = run.evaluate_all(shrunk)
        trials += [("shrink", e, float(v)) for e, v in zip(E_s, F_s, strict=True)]
        run.set_simplex(np.concatenate([X[:1], shrunk]), np.concatenate([E[:1], E_s]),
                         np.concatenate([F[:1], F_s]))
    else:
        run.replace_worst(*new)
    trials = [Trial(name, e, v, name == operation) for name, e, v in trials]
    return IterationRecord(
        iteration=len(run.history), simplex_before=E, fvals_before=F,
        centroid=run.element(c), operation=operation, trials=trials,
        simplex=run.E, fvals=run.F,
        diameter=run.diameter)
