"""The paper's comparisons (Section IV, Table I): geometric Nelder–Mead against local coordinates.

The same engine, :func:`liegeo.nelder_mead`, runs on the group (the geometric
algorithm) and on the group's chart (``chart=``: the classical algorithm on
Euler angles / Iwasawa coordinates, the paper's baseline), from the same
start, with the same steps and tolerance. :func:`compare_methods` does this
over many random synthetic problems, :func:`compare_registrations` over
registrations of an image moved by known transforms; both return a
:class:`Comparison` (one :class:`Outcome` per trial and method, medians, the
percentage saved by the geometric method, a text table).

:func:`principal_domain` restricts a chart to one period of its angle, as a
chart must be to be injective (θ ∈ [0, 2π)); it reproduces the coordinate
singularity of the paper's Fig. 3, which the unbounded chart of
``nelder_mead(..., chart=...)`` does not have; :func:`register_in_one_period`
is :func:`liegeo.register`'s local method (one level, a linear group such as
SL(2)) with that chart.

Example
-------
>>> from liegeo import SL2
>>> cmp = compare_methods(SL2(), distance_problem, n_trials=3, steps=0.1)
>>> sorted(cmp.medians())
['geometric', 'local']
"""

from __future__ import annotations

import math
import statistics
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from liegeo.groups.base import LieGroup
from liegeo.nelder_mead import nelder_mead
from liegeo.registration.sampling import DEFAULT_FINEST_SAMPLES, finest_mask

#: The two methods compared, in table order.
METHODS = ("geometric", "local")


@dataclass
class Outcome:
    """One run of one method on one trial.

    Attributes
    ----------
    trial : int
        Index of the problem (both methods see the same problem).
    method : {"geometric", "local"}
    nit, nfev : int
        Nelder–Mead iterations and objective evaluations (all runs of a registration).
    seconds : float
        Wall-clock time of the run.
    error : float
        Distance of the answer from the truth: ``‖x − x*‖_F`` for
        :func:`compare_methods`, the mean displacement error (mm) over the
        object's voxels for :func:`compare_registrations`.
    success : bool
        ``error`` below the comparison's ``success_tol``.
    result : NelderMeadResult or RegistrationResult
        The run itself (for convergence plots).
    """

    trial: int
    method: str
    nit: int
    nfev: int
    seconds: float
    error: float
    success: bool
    result: Any = field(repr=False)


@dataclass
class Comparison:
    """Outcomes of both methods over a set of trials.

    Attributes
    ----------
    name : str
        What was compared, e.g. ``"SL2 distance²"``.
    outcomes : list of Outcome
        Trial by trial, geometric then local.
    error_unit : str
        Unit of :attr:`Outcome.error` (for the table).
    """

    name: str
    outcomes: list[Outcome]
    error_unit: str = ""

    def of(self, method: str) -> list[Outcome]:
        """The outcomes of one method, in trial order."""
        if method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {method!r}")
        return [o for o in self.outcomes if o.method == method]

    def medians(self) -> dict[str, dict[str, float]]:
        """Per method: median ``nit``, ``nfev``, ``seconds``, ``error`` and the success rate."""
        out = {}
        for method in METHODS:
            runs = self.of(method)
            out[method] = {key: float(statistics.median(getattr(o, key) for o in runs))
                           for key in ("nit", "nfev", "seconds", "error")}
            out[method]["success"] = sum(o.success for o in runs) / len(runs)
        return out

    def saving(self, key: str) -> float:
        """Percent of the local method's median ``key`` that the geometric method saves.

        ``100 · (local − geometric) / local`` on the medians: positive when the
        geometric method needs fewer iterations (``key="nit"``), evaluations
        (``"nfev"``) or seconds (``"seconds"``) — the sense of the paper's
        "x % faster", "x % fewer iterations" (Table I).
        """
        med = self.medians()
        local = med["local"][key]
        if local == 0:
            raise ValueError(f"the local method's median {key} is 0: no saving to express")
        return 100.0 * (local - med["geometric"][key]) / local

    def table(self) -> str:
        """Fixed-width text table of the medians and the savings."""
        med = self.medians()
        unit = f" ({self.error_unit})" if self.error_unit else ""
        head = (f"{self.name} — medians over {len(self.of('geometric'))} trials\n"
                f"{'method':<10} {'iterations':>10} {'evaluations':>11} {'seconds':>9} "
                f"{'error' + unit:>14} {'success':>8}")
        lines = [head]
        for method in METHODS:
            m = med[method]
            lines.append(f"{method:<10} {m['nit']:>10.1f} {m['nfev']:>11.1f} "
                         f"{m['seconds']:>9.4f} {m['error']:>14.2e} {m['success']:>8.0%}")
        lines.append(f"geometric saves {self.saving('nit'):.1f} % of the iterations, "
                     f"{self.saving('nfev'):.1f} % of the evaluations, "
                     f"{self.saving('seconds'):.1f} % of the time")
        return "\n".join(lines)

    def runs(self, trial: int) -> dict[str, Any]:
        """``{"geometric": result, "local": result}`` of one trial, for ``plot_convergence``."""
        found = {o.method: o.result for o in self.outcomes if o.trial == trial}
        if set(found) != set(METHODS):
            raise ValueError(f"no trial {trial} in this comparison")
        return found


@dataclass
class Problem:
    """A synthetic minimisation: objective, start and the true minimiser.

    Attributes
    ----------
    f : callable
        ``f(x) -> float`` on group elements.
    x0 : ndarray, shape ``group.shape``
        Start element.
    target : ndarray, shape ``group.shape``
        The minimiser, against which errors are measured.
    """

    f: Callable[[NDArray], float]
    x0: NDArray
    target: NDArray


def distance_problem(group: LieGroup, rng: np.random.Generator, scale: float = 0.3) -> Problem:
    """``f(x) = ‖x − x*‖²_F`` (squared Frobenius distance) from the identity.

    The target is ``group.random(rng, scale)`` (away from the chart's
    singularities for small ``scale``). The extrinsic distance favours
    neither method: it is not the metric the geometric method steps in.

    Parameters
    ----------
    group : LieGroup
    rng : numpy Generator
    scale : float
        Standard deviation of the target's Lie-algebra coordinates
        (radians, translation in units of ``length_scale``, stretch, shear).
    """
    target = group.random(rng, scale=scale)

    def f(x: NDArray) -> float:
        return float(np.sum((x - target) ** 2))

    return Problem(f, group.identity(), target)


def compare_methods(group: LieGroup,
                    make_problem: Callable[[LieGroup, np.random.Generator], Problem],
                    n_trials: int, *, seed: int = 0, steps: float | ArrayLike = 0.1,
                    success_tol: float = 1e-4, name: str | None = None,
                    **options: Any) -> Comparison:
    """Geometric Nelder–Mead against the classical algorithm on ``group.charts[0]``.

    Trial ``k`` builds ``make_problem(group, numpy.random.default_rng(seed + k))``
    and runs ``nelder_mead(f, x0, group, steps, chart=..., **options)`` with
    ``chart=None`` (geometric) and ``chart=group.charts[0]`` (local), timing each.

    Parameters
    ----------
    group : LieGroup
    make_problem : callable
        ``(group, rng) -> Problem``, e.g. :func:`distance_problem`.
    n_trials : int
    seed : int
    steps : float or array, shape ``(group.dim,)``
        Start-simplex steps, the same for both methods (the paper's h_k).
    success_tol : float
        A run succeeds when ``‖x − x*‖_F < success_tol``.
    name : str, optional
        For the table; default ``"<group> <make_problem>"``.
    **options
        Passed to :func:`liegeo.nelder_mead` (``xtol``, ``maxiter``, …).

    Returns
    -------
    Comparison
    """
    if n_trials < 1:
        raise ValueError(f"n_trials must be at least 1, got {n_trials!r}")
    outcomes = []
    for k in range(n_trials):
        problem = make_problem(group, np.random.default_rng(seed + k))
        for method in METHODS:
            chart = None if method == "geometric" else group.charts[0]
            start = time.perf_counter()
            res = nelder_mead(problem.f, problem.x0, group, steps, chart=chart, **options)
            seconds = time.perf_counter() - start
            error = float(np.linalg.norm(res.x - problem.target))
            outcomes.append(Outcome(k, method, res.nit, res.nfev, seconds, error,
                                    error < success_tol, res))
    return Comparison(name or f"{group.name} {getattr(make_problem, '__name__', 'problem')}",
                      outcomes)


def compare_registrations(image: Any, truths: Sequence[NDArray], group: str, *,
                          threshold: float, success_mm: float, name: str | None = None,
                          **options: Any) -> Comparison:
    """Register ``image`` moved by each known transform, with both methods.

    For each ``truth`` (fixed→moving, mm) :func:`liegeo.make_case` builds
    ``(fixed, moving)`` and :func:`liegeo.register` runs with
    ``method="geometric"`` and ``method="local"``, same options.

    Parameters
    ----------
    image : Image
        The real image moved (e.g. a downsampled CT slice).
    truths : sequence of ndarray ``(d+1, d+1)``
        The true transforms.
    group : str
        As in :func:`liegeo.register` (``"SE2"``, ``"SL2"``, ``"rigid+SL"``, …).
    threshold : float
        Voxels of ``image`` brighter than this are the object whose mean
        displacement error (mm) is the :attr:`Outcome.error`
        (:func:`liegeo.cases.registration_errors`), e.g. −500 HU for a CT head.
    success_mm : float
        A registration succeeds when that mean error is below it.
    name : str, optional
    **options
        Passed to :func:`liegeo.register` (``levels``, ``sampling``, ``maxiter``, …).

    Returns
    -------
    Comparison
        ``error`` in mm; ``nit``/``nfev`` of all levels and stages together.
    """
    from liegeo.cases import make_case, registration_errors
    from liegeo.registration import register

    options.setdefault("progress", False)
    outcomes = []
    for k, truth in enumerate(truths):
        fixed, moving, truth = make_case(image, np.asarray(truth, dtype=float))
        for method in METHODS:
            res = register(fixed, moving, group, method=method, **options)
            err = registration_errors(res.matrix, truth, fixed, threshold)["mean_mm"]
            outcomes.append(Outcome(k, method, res.nit, res.nfev, res.seconds, err,
                                    err < success_mm, res))
    return Comparison(name or f"{group} registration of {getattr(image, 'name', 'an image')}",
                      outcomes, error_unit="mm")


def principal_domain(f: Callable[[NDArray], float], group: LieGroup, chart: str, index: int,
                     lower: float = 0.0, upper: float = 2 * math.pi) -> Callable[[NDArray], float]:
    """``f`` on a chart whose coordinate ``index`` is kept in ``[lower, upper)``.

    A chart is one-to-one only on one period of an angle; with θ ∈ [0, 2π)
    (the paper's convention) the points θ = 0 and θ = 2π of the group are the
    two ends of an interval, far apart in coordinates. The returned objective
    on coordinates ``q`` (shape ``(group.dim,)``) is ``f(group.from_coords(q, chart))``
    inside the domain and ``+inf`` outside (a point that is not in the chart),
    so the classical algorithm, run on ``Rn(group.dim)`` with it, meets the
    coordinate singularity of the paper's Fig. 3.

    Parameters
    ----------
    f : callable
        Objective on group elements.
    group : LieGroup
    chart : str
        One of ``group.charts``.
    index : int
        The restricted coordinate (0: θ of SL(2)'s Iwasawa chart).
    lower, upper : float
        The domain of that coordinate.
    """
    if chart not in group.charts:
        raise ValueError(f"{group.name} has no chart {chart!r}; choose one of {list(group.charts)}")
    if not 0 <= index < group.dim:
        raise ValueError(f"index must be in 0..{group.dim - 1} for {group.name}, got {index!r}")
    if not lower < upper:
        raise ValueError(f"need lower < upper, got [{lower}, {upper})")

    def restricted(q: NDArray) -> float:
        if not lower <= q[index] < upper:
            return math.inf
        return f(group.from_coords(q, chart))

    return restricted


@dataclass
class PeriodResult:
    """Outcome of :func:`register_in_one_period` (the attributes of a RegistrationResult it has).

    Attributes
    ----------
    matrix : ndarray, shape ``(d+1, d+1)``
        The fixed→moving map found.
    nit, nfev : int
    seconds : float
    mi : ndarray, shape ``(nit,)``
        MI (nats) of the best vertex after every iteration.
    converged : bool
        The simplex diameter fell below the tolerance (not a cap).
    result : NelderMeadResult
        The run (chart coordinates or group elements, search units).
    to_mm : callable
        A vertex of ``result``'s simplex → its homogeneous matrix (mm).
    """

    matrix: NDArray
    nit: int
    nfev: int
    seconds: float
    mi: NDArray
    converged: bool
    result: Any = field(repr=False)
    to_mm: Callable[[NDArray], NDArray] | None = field(default=None, repr=False)

    def final_simplex_mm(self) -> list[NDArray]:
        """The homogeneous matrices (mm) of the final simplex's vertices, best first."""
        return [self.to_mm(v) for v in self.result.simplex]


def register_in_one_period(fixed: Any, moving: Any, group: str = "SL2", *, index: int = 0,
                           lower: float = 0.0, upper: float = 2 * math.pi,
                           bins: int | None = None, order: int = 3,
                           sampling: float | int | None = None, seed: int = 0,
                           steps: float | ArrayLike | None = None, xtol_mm: float | None = None,
                           maxiter: int | None = None, histogram: str | None = None,
                           finest_samples: str = DEFAULT_FINEST_SAMPLES,
                           init: ArrayLike | None = None) -> PeriodResult:
    """``register(fixed, moving, group, method="local", levels=(1,))``, the chart in one period.

    The same objective (−MI with the same voxel sample, bins, interpolation),
    start (the identity), steps and stopping diameter as :func:`liegeo.register`'s
    local method at one resolution level, but its chart coordinate ``index`` is
    kept in ``[lower, upper)`` by :func:`principal_domain`: the paper's Fig. 3
    setting, where θ = 0 and θ = 2π are the two ends of the chart. With
    ``lower=-inf, upper=inf`` it takes exactly register's steps (tested).

    Parameters
    ----------
    fixed, moving : Image
    group : str
        A group of ``d × d`` matrices acting linearly on the ``d``-D images
        ("SL2", "SL3"); groups with translations use search units (see
        :mod:`liegeo.registration`) and are refused.
    index, lower, upper : int, float, float
        The restricted chart coordinate and its domain (0, [0, 2π): SL(2)'s θ).
    init : array_like, shape ``(d, d)`` or ``(d+1, d+1)``, optional
        Start (default the identity); its restricted coordinate is wrapped into the domain.
    bins, order, sampling, seed, steps, xtol_mm, maxiter, histogram, finest_samples
        As in :func:`liegeo.register` at its finest level (``bins`` default its
        ``FINEST_BINS``, ``xtol_mm`` its ``XTOL_MM``, ``histogram`` its
        ``DEFAULT_HISTOGRAM``; ``finest_samples``:
        :func:`liegeo.registration.sampling.finest_mask`).

    Returns
    -------
    PeriodResult
    """
    from liegeo.groups import Rn, by_name
    from liegeo.image import as_image
    from liegeo.registration import DEFAULT_STEP, XTOL_MM

    fixed, moving = as_image(fixed), as_image(moving)
    g, d = by_name(group), fixed.ndim
    if tuple(g.shape) != (d, d):
        raise ValueError(f"{g.name} elements have shape {g.shape}; a {d}-D image needs a "
                         f"linear group of {d}×{d} matrices here")
    start = time.perf_counter()
    mi = _finest_mi(fixed, moving, bins, order, sampling, seed, histogram, finest_samples)

    def embed(a: NDArray) -> NDArray:
        m = np.eye(d + 1)
        m[:d, :d] = a
        return m

    def cost(a: NDArray) -> float:
        value = mi(embed(a))
        return math.inf if math.isnan(value) else -value

    chart = g.charts[0]
    f = principal_domain(cost, g, chart, index, lower, upper)

    def to_mm(q: NDArray) -> NDArray:
        return embed(g.from_coords(q, chart))

    q0 = g.to_coords(g.identity() if init is None else np.asarray(init, float)[:d, :d], chart)
    if math.isfinite(lower) and math.isfinite(upper):
        q0[index] = lower + (q0[index] - lower) % (upper - lower)
    res = nelder_mead(f, q0, Rn(g.dim), DEFAULT_STEP if steps is None else steps,
                      xtol=XTOL_MM if xtol_mm is None else xtol_mm, maxiter=maxiter,
                      diameter=_displacement(fixed, to_mm))
    return PeriodResult(to_mm(res.x), res.nit, res.nfev, time.perf_counter() - start,
                        np.array([-rec.fvals[0] for rec in res.history]), res.converged, res,
                        to_mm=to_mm)


def _displacement(fixed, to_mm):
    """register's stopping diameter on ``fixed`` (:mod:`liegeo.registration.stopping`)."""
    from liegeo.registration.start import foreground
    from liegeo.registration.stopping import DisplacementDiameter, foreground_moment

    return DisplacementDiameter(foreground_moment(foreground(fixed), fixed.spacing), to_mm)


def _finest_mi(fixed, moving, bins, order, sampling, seed, histogram, finest_samples):
    """The MI of register's finest level at one resolution level (its sample, bins, seed)."""
    from liegeo.mutual_information import MutualInformation
    from liegeo.registration import DEFAULT_HISTOGRAM, DEFAULT_SAMPLES, FINEST_BINS

    d = fixed.ndim
    # register() seeds level `factor` with seed + factor; one level: factor 1
    sampling = DEFAULT_SAMPLES[d] if sampling is None else sampling
    return MutualInformation(fixed, moving, bins=FINEST_BINS[d] if bins is None else bins,
                             order=order, sampling=sampling,
                             mask=finest_mask(None, fixed, finest_samples, sampling),
                             seed=seed + 1,
                             histogram=DEFAULT_HISTOGRAM if histogram is None else histogram)


def start_simplex(group: LieGroup, x0: NDArray, steps: float | ArrayLike, *, method: str,
                  swapped: bool = False) -> NDArray:
    """The start simplex (group elements, ``(dim + 1,) + group.shape``) of one method.

    ``method="geometric"``: ``x0`` and ``exp_at(x0, h_k e_k)`` (the group's own steps);
    ``"local"``: ``x0`` and ``from_coords(to_coords(x0) + h_k e_k)`` (the chart's). With
    ``swapped=True`` a method gets the *other* method's start simplex: the geometric
    vertices mapped into the chart for the local search, the chart's mapped onto the
    group for the geometric one.
    """
    h = np.broadcast_to(np.asarray(steps, dtype=float), (group.dim,))
    chart_simplex = (method == "local") != swapped
    if chart_simplex:
        chart = group.charts[0]
        q0 = group.to_coords(x0, chart)
        return np.stack([x0] + [group.from_coords(q0 + h[k] * e, chart)
                                for k, e in enumerate(np.eye(group.dim))])
    return np.stack([x0] + [group.exp_at(x0, h[k] * e) for k, e in enumerate(np.eye(group.dim))])


def register_from_simplex(fixed: Any, moving: Any, group: str, *, method: str,
                          swapped: bool = False, init: ArrayLike | None = None,
                          bins: int | None = None, order: int = 3,
                          sampling: float | int | None = None, seed: int = 0,
                          xtol_mm: float | None = None, maxiter: int | None = None,
                          histogram: str | None = None,
                          finest_samples: str = DEFAULT_FINEST_SAMPLES) -> PeriodResult:
    """One-level registration whose start simplex is its own or the other method's.

    The why experiment: the local search from the geometric start simplex's group
    elements (mapped into the chart), the geometric search from the chart's start
    simplex (mapped onto the group) — :func:`start_simplex`. Objective, sample,
    bins, steps (register's ``DEFAULT_STEP`` in search units) and stopping rule are
    register's finest level at one level; the diameter is :mod:`liegeo.registration.stopping`'s
    displacement (mm) over the fixed image's foreground, the same for both methods.

    Parameters
    ----------
    fixed, moving : Image
    group : str
        A single group acting on ``fixed.ndim``-D space ("SE3", "SL2", "SL3", …).
    method : {"geometric", "local"}
    swapped : bool
        Start from the other method's simplex.
    init : array_like ``(d+1, d+1)``, optional
        Start transform (mm); default the identity.
    bins, order, sampling, seed, xtol_mm, maxiter, histogram, finest_samples
        As :func:`register_in_one_period`.

    Returns
    -------
    PeriodResult
    """
    from liegeo.groups import by_name
    from liegeo.image import as_image
    from liegeo.registration import DEFAULT_STEP, XTOL_MM, rms_radius

    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    fixed, moving = as_image(fixed), as_image(moving)
    g, d, L = by_name(group), fixed.ndim, rms_radius(fixed)
    S, S_inv = np.diag([L] * d + [1.0]), np.diag([1.0 / L] * d + [1.0])
    t0 = time.perf_counter()
    mi = _finest_mi(fixed, moving, bins, order, sampling, seed, histogram, finest_samples)

    def to_mm(x: NDArray) -> NDArray:
        return S @ g.matrix(x, check=False) @ S_inv

    def cost(x: NDArray) -> float:
        value = mi(to_mm(x))
        return math.inf if math.isnan(value) else -value

    start = np.eye(d + 1) if init is None else np.asarray(init, dtype=float)
    x0 = g.from_matrix(S_inv @ start @ S)
    simplex = start_simplex(g, x0, DEFAULT_STEP, method=method, swapped=swapped)
    res = nelder_mead(cost, x0, g, initial_simplex=simplex, maxiter=maxiter,
                      chart=g.charts[0] if method == "local" else None,
                      xtol=XTOL_MM if xtol_mm is None else xtol_mm,
                      diameter=_displacement(fixed, to_mm))
    return PeriodResult(to_mm(res.x), res.nit, res.nfev, time.perf_counter() - t0,
                        np.array([-rec.fvals[0] for rec in res.history]), res.converged, res,
                        to_mm=to_mm)
