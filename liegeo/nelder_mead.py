"""Geometric Nelder–Mead (MATH.md §3, the paper's section III), written once for every group.

The engine only asks the group the questions of the :class:`~liegeo.groups.base.LieGroup`
vocabulary — ``mean`` (the centroid), ``geodesic`` (the trial points),
``exp_at`` / ``log_at`` (the shrink, the start simplex), ``norm`` (the
diameter) — and never which group it is on. On :class:`~liegeo.Rn` those
questions have the answers of vector arithmetic, so the engine *is* the
classical algorithm of ``scipy.optimize.minimize(method="Nelder-Mead")`` and
takes exactly its steps; with ``chart=...`` the same engine runs on ``Rn(dim)``
over a chart's coordinates, which is the paper's baseline.

Example
-------
>>> import numpy as np
>>> from liegeo import Rn, nelder_mead
>>> res = nelder_mead(lambda x: np.sum((x - 1.0) ** 2), np.zeros(2), Rn(2), steps=0.5)
>>> res.converged, np.allclose(res.x, 1.0, atol=1e-5)
(True, True)
"""

from __future__ import annotations

import ast
import math
import os
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from liegeo.groups.base import Array, LieGroup
from liegeo.groups.euclidean import Rn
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
        True when ``xtol`` or ``ftol`` stopped the run.
    message : str
        Why the run stopped. It starts with the name of what fired:
        ``"xtol"``, ``"ftol"``, ``"maxiter"``, ``"maxfev"``, ``"collapsed"``,
        ``"callback"``, ``"interrupted"`` (exactly), or ``"error"`` on the
        partial result attached to an exception.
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
        by looking the class name up among the subclasses of ``LieGroup`` and
        passing it literal arguments only; nothing in the file is executed.
        """
        arrays, meta = read_npz(path)
        if meta.get("kind") != "NelderMeadResult":
            raise ValueError(f"{os.fspath(path)!r} does not hold a NelderMeadResult")
        return cls(x=arrays["x"], fun=float(arrays["fun"]), nit=meta["nit"], nfev=meta["nfev"],
                   converged=meta["converged"], message=meta["message"],
                   simplex=arrays["simplex"], fvals=arrays["fvals"],
                   history=unpack_history(arrays), group=_group_from_repr(meta["group"]),
                   chart=meta["chart"], restarts=meta["restarts"])


def _group_from_repr(text: str) -> LieGroup:
    """Rebuild a group from ``repr(group)`` without evaluating code."""
    try:
        call = ast.parse(text, mode="eval").body
        if not (isinstance(call, ast.Call) and isinstance(call.func, ast.Name)):
            raise ValueError("not a call")
        args = [ast.literal_eval(a) for a in call.args]
        kwargs = {k.arg: ast.literal_eval(k.value) for k in call.keywords}
    except (SyntaxError, ValueError) as err:
        raise ValueError(f"cannot rebuild a group from {text!r}") from err
    classes, todo = {}, [LieGroup]
    while todo:
        for sub in todo.pop().__subclasses__():
            classes.setdefault(sub.__name__, sub)
            todo.append(sub)
    if call.func.id not in classes:
        raise ValueError(f"no LieGroup subclass named {call.func.id!r} (from {text!r})")
    group = classes[call.func.id](*args, **kwargs)
    if repr(group) != text:
        raise ValueError(f"rebuilding {text!r} gave {group!r}")
    return group


class _BudgetExhausted(Exception):
    """Internal: the next call of f would exceed ``maxfev``."""


def nelder_mead(
    f: Callable[[Array], float],
    x0: ArrayLike,
    group: LieGroup,
    steps: ArrayLike | None = None,
    *,
    chart: str | None = None,
    alpha: float = 1.0,
    gamma: float = 2.0,
    beta: float = 0.5,
    delta: float = 0.5,
    xtol: float = 1e-6,
    ftol: float = 0.0,
    maxiter: int | None = None,
    maxfev: int | None = None,
    initial_simplex: ArrayLike | None = None,
    adaptive: bool = False,
    callback: Callable[[IterationRecord], object] | None = None,
    restart: bool = False,
    collapse_tol: float = 1e-10,
) -> NelderMeadResult:
    """Minimise ``f`` over a Lie group by the geometric Nelder–Mead simplex search.

    One iteration (MATH.md §3, the paper's section III): order the n + 1
    vertices, f(x_1) ≤ … ≤ f(x_{n+1}); take the centroid c = mean(x_1 … x_n)
    (the group's extrinsic mean, eqs. (13), (27)); evaluate trial points on
    the geodesic from c away from the worst vertex,
    ``p(t) = group.geodesic(c, x_{n+1}, -t)`` = c·exp(−t·log(c⁻¹x_{n+1})) —
    reflection p(α), expansion p(αγ), outside contraction p(αβ), inside
    contraction p(−β) — and accept one by the classical rules; otherwise
    shrink, ``x_i ← exp_at(x_1, δ·log_at(x_1, x_i))`` (the geodesic from x_1
    towards x_i at δ). The comparisons, the tie-breaking of the ordering
    (``np.argsort``) and the counting of evaluations are those of scipy's
    ``_minimize_neldermead``, so on ``Rn`` both take the same steps to the bit.

    Parameters
    ----------
    f : callable
        ``f(x) -> float`` for a group element ``x`` of shape ``group.shape``
        (it receives a copy). NaN and ±inf are treated as ``+inf`` (a point
        where f is undefined is never preferred) and recorded as ``+inf``.
    x0 : array, shape ``group.shape``
        Start element, validated by ``group.check``.
    group : LieGroup
        The group searched (``Rn(n)`` gives the classical algorithm).
    steps : float or array of shape ``(group.dim,)``, optional
        Start-simplex steps h_k, one per Lie-algebra coordinate (radians,
        millimetres, stretch, shear; in chart mode, one per chart coordinate).
        The simplex is x0 and ``exp_at(x0, h_k e_k)``, k = 1 … n. Default:
        h_k = 0.1/‖e_k‖, so that every start edge has length 0.1 in the metric
        of the searched space (the group's; Euclidean in chart mode).
    chart : str, optional
        Run the classical algorithm on this chart's coordinates instead (the
        paper's baseline): the same engine on ``Rn(dim)`` minimising
        ``q ↦ f(group.from_coords(q, chart))`` from ``group.to_coords(x0)``.
        Every point in the result and its history is converted back to a group
        element; ``xtol`` and the diameter are then Euclidean distances between
        coordinate vectors.
    alpha, gamma, beta, delta : float
        Reflection α > 0, expansion γ > 1, contraction 0 < β < 1, shrink
        0 < δ < 1 (scipy's ρ, χ, ψ, σ). Defaults are the paper's 1, 2, 1/2, 1/2.
    xtol : float
        Stop when the diameter ``max_i d(x_1, x_i) < xtol`` (the paper's test).
    ftol : float
        Also stop when ``f(x_{n+1}) − f(x_1) < ftol``; the default 0 turns this off.
    maxiter, maxfev : int, optional
        Caps on iterations and on calls of f. If neither is given both are
        ``200·dim`` (scipy's rule); if one is given the other is unlimited. An
        iteration that would exceed ``maxfev`` is abandoned (as in scipy): its
        calls are counted, the simplex stays as it was.
    initial_simplex : array, shape ``(dim + 1,) + group.shape``, optional
        Start vertices (group elements); overrides ``x0`` and ``steps``.
    adaptive : bool
        Use the dimension-dependent coefficients of Gao & Han (2012), as
        scipy's ``adaptive=True``: α = 1, γ = 1 + 2/n, β = 3/4 − 1/(2n),
        δ = 1 − 1/n. The four coefficients must then be left at their defaults.
    callback : callable, optional
        Called as ``callback(record)`` with the :class:`IterationRecord` after
        every iteration. Raising ``StopIteration`` stops the run
        (``message="callback: ..."``).
    restart : bool
        When the simplex collapses (see ``collapse_tol``), rebuild it around
        the best vertex with the original start offsets and continue, instead
        of stopping.
    collapse_tol : float
        The simplex counts as collapsed when its vertices are numerically
        affinely dependent: the smallest singular value of the n×n matrix of
        tangent coordinates ``log_at(x_1, x_i)`` is below ``collapse_tol``
        times the largest. 0 turns the test off (scipy has none).

    Returns
    -------
    NelderMeadResult
        With ``message="interrupted"`` when a KeyboardInterrupt (a student
        pressing stop in Jupyter) arrived: the best simplex of the last
        completed iteration is returned instead of raising.

    Raises
    ------
    NotInGroupError
        ``x0`` or a vertex of ``initial_simplex`` is not in the group.
    ValueError
        Bad steps, coefficients, tolerances, caps or chart; a degenerate start
        simplex.
    Exception
        Whatever ``f`` (or ``callback``) raised, unchanged, with the result so
        far attached as ``err.partial_result`` (a :class:`NelderMeadResult`
        whose message starts with ``"error"``).
    """
    n = group.dim
    if chart is not None and chart not in group.charts:
        raise ValueError(f"{group.name} has no chart {chart!r}; choose one of "
                         f"{list(group.charts)} (or chart=None for the geometric search)")
    space = group if chart is None else Rn(n)
    alpha, gamma, beta, delta = _coefficients(n, alpha, gamma, beta, delta, adaptive)
    for name, value in (("xtol", xtol), ("ftol", ftol), ("collapse_tol", collapse_tol)):
        if not value >= 0:
            raise ValueError(f"{name} must be a non-negative number, got {value!r}")
    maxiter, maxfev = _caps(n, maxiter, maxfev)
    if callback is not None and not callable(callback):
        raise TypeError(f"callback must be callable, got {type(callback).__name__}")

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

    if chart is None:
        def to_element(p):
            return p
    else:
        def to_element(p):
            return group.from_coords(p, chart)

    run = _Run(f, space, group, chart, to_element, maxfev)
    return run.search(vertices, offsets, (alpha, gamma, beta, delta), xtol, ftol, maxiter,
                      callback, restart, collapse_tol)


def _coefficients(n, alpha, gamma, beta, delta, adaptive):
    """Validated (α, γ, β, δ); Gao–Han's when ``adaptive``."""
    if adaptive:
        if (alpha, gamma, beta, delta) != (1.0, 2.0, 0.5, 0.5):
            raise ValueError("adaptive=True sets alpha, gamma, beta, delta itself; "
                             "leave them at their defaults")
        dim = float(n)
        return 1.0, 1 + 2 / dim, 0.75 - 1 / (2 * dim), 1 - 1 / dim
    checks = (("alpha", alpha, alpha > 0, "> 0"), ("gamma", gamma, gamma > 1, "> 1"),
              ("beta", beta, 0 < beta < 1, "in (0, 1)"),
              ("delta", delta, 0 < delta < 1, "in (0, 1)"))
    for name, value, ok, rule in checks:
        if not ok:
            raise ValueError(f"{name} must be {rule}, got {value!r}")
    return float(alpha), float(gamma), float(beta), float(delta)


def _caps(n, maxiter, maxfev):
    """scipy's defaults: both 200·n if neither is given, else the missing one unlimited."""
    if maxiter is None and maxfev is None:
        return 200 * n, 200 * n
    for name, value in (("maxiter", maxiter), ("maxfev", maxfev)):
        if value is not None and not (int(value) == value and value >= 0):
            raise ValueError(f"{name} must be a non-negative integer, got {value!r}")
    return (math.inf if maxiter is None else int(maxiter),
            math.inf if maxfev is None else int(maxfev))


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
    diameter = float(np.max(space.norm(edges)))
    sv = np.linalg.svd(edges, compute_uv=False)
    ratio = float(sv[-1] / sv[0]) if sv[0] > 0 else 0.0
    return diameter, ratio


def _g(value: float) -> str:
    return f"{value:.6g}"


class _Run:
    """State of one search; the hot path lives in :meth:`search`."""

    def __init__(self, f, space, group, chart, to_element, maxfev):
        self.f, self.space, self.group, self.chart = f, space, group, chart
        self.to_element, self.maxfev = to_element, maxfev
        self.nfev = 0
        self.history: list[IterationRecord] = []
        self.restarts = 0
        # The last consistent state (sorted), read by result() at any moment.
        self.X = self.E = self.F = None

    def value(self, e):
        """f at the group element ``e`` as the algorithm uses it; counts the call."""
        if self.nfev >= self.maxfev:
            raise _BudgetExhausted
        self.nfev += 1
        out = self.f(e.copy())       # whatever f raises propagates unchanged
        try:
            value = float(out)
        except (TypeError, ValueError) as err:
            raise ValueError(f"f must return a real number, got {type(out).__name__} "
                             f"{out!r:.60}") from err
        return value if math.isfinite(value) else math.inf

    def evaluate(self, p):
        """(f value, group element) of the working point ``p``."""
        e = self.to_element(p)
        return self.value(e), e

    def evaluate_all(self, points):
        """f values and elements of several working points, evaluated in order."""
        E = np.stack([self.to_element(p) for p in points])
        return np.array([self.value(e) for e in E]), E

    def result(self, message, converged=False):
        return NelderMeadResult(
            x=self.E[0], fun=float(self.F[0]), nit=len(self.history), nfev=self.nfev,
            converged=converged, message=message, simplex=self.E, fvals=self.F,
            history=self.history, group=self.group, chart=self.chart, restarts=self.restarts)

    def start(self, vertices):
        """Evaluate and sort the start vertices (unevaluated ones keep f = inf)."""
        E = np.stack([self.to_element(v) for v in vertices])
        F = np.full(len(vertices), math.inf)
        self.X, self.E, self.F = vertices, E, F
        try:
            for i in range(len(vertices)):
                F[i] = self.value(E[i])
        except _BudgetExhausted:
            pass
        finally:
            order = np.argsort(F)
            self.X, self.E, self.F = vertices[order], E[order], F[order]

    def search(self, vertices, offsets, coefs, xtol, ftol, maxiter, callback, restart,
               collapse_tol):
        try:
            self.start(vertices)
            message, converged = self.loop(offsets, coefs, xtol, ftol, maxiter, callback,
                                           restart, collapse_tol)
        except KeyboardInterrupt:
            message, converged = "interrupted", False
        except Exception as err:
            err.partial_result = self.result(f"error: {type(err).__name__}: {err}")
            raise
        if self.restarts and message != "interrupted":
            message += f" (after {self.restarts} restart{'s' if self.restarts > 1 else ''})"
        return self.result(message, converged)

    def loop(self, offsets, coefs, xtol, ftol, maxiter, callback, restart, collapse_tol):
        space, evaluate = self.space, self.evaluate
        alpha, gamma, beta, delta = coefs
        # Trial parameters of p(t) = geodesic(c, x_w, t): reflection, expansion,
        # outside and inside contraction (scipy's xr, xe, xc, xcc).
        t_trials = np.array([-alpha, -(alpha * gamma), -(alpha * beta), beta])
        n = space.dim
        last = f"x_{n + 1}"
        second = f"x_{n}"
        edges = space.log_at(self.X[0], self.X[1:])
        diameter, ratio = _shape_of(space, edges)
        since_restart = 0
        while True:
            X, E, F = self.X, self.E, self.F
            if diameter < xtol:
                return (f"xtol: max_i d(x_1, x_i) = {diameter:.3g} < xtol = {xtol:.3g}", True)
            spread = float(F[-1]) - float(F[0])
            if spread < ftol:
                return f"ftol: f({last}) - f(x_1) = {spread:.3g} < ftol = {ftol:.3g}", True
            if self.nfev >= self.maxfev:
                return f"maxfev: {self.nfev} function evaluations reached", False
            if len(self.history) >= maxiter:
                return f"maxiter: {len(self.history)} iterations reached", False
            if ratio < collapse_tol:
                why = (f"collapsed: the vertices are affinely dependent (smallest/largest "
                       f"singular value of log_at(x_1, x_i) = {ratio:.3g} < collapse_tol = "
                       f"{collapse_tol:.3g})")
                if not restart or since_restart == 0:
                    return why, False
                rebuilt = space.exp_at(X[0], offsets)
                try:
                    Fs, Es = self.evaluate_all(rebuilt)
                except _BudgetExhausted:
                    return f"maxfev: {self.nfev} function evaluations reached", False
                Xn = np.concatenate([X[:1], rebuilt])
                Fn = np.concatenate([F[:1], Fs])
                En = np.concatenate([E[:1], Es])
                order = np.argsort(Fn)
                self.X, self.E, self.F = Xn[order], En[order], Fn[order]
                self.restarts += 1
                since_restart = 0
                edges = space.log_at(self.X[0], self.X[1:])
                diameter, ratio = _shape_of(space, edges)
                continue

            try:
                centroid = space.mean(X[:-1])
                P = space.geodesic(centroid, X[-1], t_trials)
                f1, fn, fw = float(F[0]), float(F[-2]), float(F[-1])
                fr, er = evaluate(P[0])
                trials = [("reflect", er, fr)]
                shrink = False
                if fr < f1:
                    fe, ee = evaluate(P[1])
                    trials.append(("expand", ee, fe))
                    head = (f"f(x_r)={_g(fr)} < f(x_1)={_g(f1)}: the reflection beats the best "
                            f"vertex, so try expanding; ")
                    if fe < fr:
                        operation, accepted, new = "expand", 1, (P[1], ee, fe)
                        decision = head + f"f(x_e)={_g(fe)} < f(x_r)={_g(fr)}: accept x_e"
                    else:
                        operation, accepted, new = "reflect", 0, (P[0], er, fr)
                        decision = head + f"f(x_e)={_g(fe)} ≥ f(x_r)={_g(fr)}: keep x_r"
                elif fr < fn:
                    operation, accepted, new = "reflect", 0, (P[0], er, fr)
                    decision = (f"f(x_1)={_g(f1)} ≤ f(x_r)={_g(fr)} < f({second})={_g(fn)}: "
                                f"accept the reflection")
                elif fr < fw:
                    fc, ec = evaluate(P[2])
                    trials.append(("contract_outside", ec, fc))
                    head = (f"f({second})={_g(fn)} ≤ f(x_r)={_g(fr)} < f({last})={_g(fw)}: "
                            f"contract outside; ")
                    if fc <= fr:
                        operation, accepted, new = "contract_outside", 1, (P[2], ec, fc)
                        decision = head + f"f(x_oc)={_g(fc)} ≤ f(x_r)={_g(fr)}: accept x_oc"
                    else:
                        shrink = True
                        decision = head + f"f(x_oc)={_g(fc)} > f(x_r)={_g(fr)}: shrink"
                else:
                    fc, ec = evaluate(P[3])
                    trials.append(("contract_inside", ec, fc))
                    head = f"f(x_r)={_g(fr)} ≥ f({last})={_g(fw)}: contract inside; "
                    if fc < fw:
                        operation, accepted, new = "contract_inside", 1, (P[3], ec, fc)
                        decision = head + f"f(x_ic)={_g(fc)} < f({last})={_g(fw)}: accept x_ic"
                    else:
                        shrink = True
                        decision = head + f"f(x_ic)={_g(fc)} ≥ f({last})={_g(fw)}: shrink"

                if shrink:
                    operation, accepted = "shrink", None
                    shrunk = space.exp_at(X[0], delta * space.log_at(X[0], X[1:]))
                    Fs, Es = self.evaluate_all(shrunk)
                    trials.extend(("shrink", Es[i], float(Fs[i])) for i in range(n))
                    Xn = np.concatenate([X[:1], shrunk])
                    Fn = np.concatenate([F[:1], Fs])
                    En = np.concatenate([E[:1], Es])
                else:
                    Xn, Fn, En = X.copy(), F.copy(), E.copy()
                    Xn[-1], En[-1], Fn[-1] = new
            except _BudgetExhausted:
                return f"maxfev: {self.nfev} function evaluations reached", False

            order = np.argsort(Fn)
            Xn, En, Fn = Xn[order], En[order], Fn[order]
            if shrink or order[0] != 0:
                edges = space.log_at(Xn[0], Xn[1:])
            else:  # x_1 kept its place: only the edge to the new vertex is new
                edges = np.concatenate([np.zeros((1, n)), edges[:-1],
                                        space.log_at(X[0], new[0][None])])
                edges = edges[order][1:]
            diameter, ratio = _shape_of(space, edges)
            record = IterationRecord(
                iteration=len(self.history), simplex_before=E, fvals_before=F,
                centroid=self.to_element(centroid), operation=operation,
                trials=[Trial(name, point, value, i == accepted or name == "shrink")
                        for i, (name, point, value) in enumerate(trials)],
                decision=decision, simplex=En, fvals=Fn, diameter=diameter)
            self.X, self.E, self.F = Xn, En, Fn
            self.history.append(record)
            since_restart += 1
            if callback is not None:
                try:
                    callback(record)
                except StopIteration as stop:
                    return f"callback: stopped after iteration {record.iteration}" + (
                        f" ({stop})" if str(stop) else ""), False
