"""Finding iterations in a Nelder–Mead history (for notebooks and exercises)."""

from __future__ import annotations

from collections import Counter
from typing import Any

from liegeo.history import OPERATIONS, IterationRecord


def first_record(result: Any, operation: str, start: int = 0) -> IterationRecord:
    """The first record at or after iteration ``start`` whose operation is ``operation``.

    Parameters
    ----------
    result : NelderMeadResult
        Or anything with a ``history`` list of :class:`~liegeo.history.IterationRecord`.
    operation : str
        One of ``"reflect"``, ``"expand"``, ``"contract_outside"``,
        ``"contract_inside"``, ``"shrink"``.
    start : int
        First iteration to look at.

    Raises
    ------
    ValueError
        Unknown operation name, or the run never did it (the message lists
        what the run did, so another start or objective can be chosen).

    Examples
    --------
    >>> rec = first_record(result, "shrink")  # doctest: +SKIP
    >>> rec.iteration, rec.decision           # doctest: +SKIP
    """
    if operation not in OPERATIONS:
        raise ValueError(f"unknown operation {operation!r}; choose one of {list(OPERATIONS)}")
    for record in result.history[start:]:
        if record.operation == operation:
            return record
    raise ValueError(f"no {operation!r} in iterations {start}..{len(result.history) - 1}; "
                     f"this run did {dict(operation_counts(result))}")


def operation_counts(result: Any) -> Counter:
    """How many iterations of ``result.history`` did each operation (all five keys)."""
    counts = Counter(dict.fromkeys(OPERATIONS, 0))
    counts.update(r.operation for r in result.history)
    return counts


#: Symbols of the trial points in :func:`plot_decision_values`.
_TRIAL_SYMBOLS = {"reflect": "x_r", "expand": "x_e", "contract_outside": "x_oc",
                  "contract_inside": "x_ic"}


def plot_decision_values(fvals: Any, f_reflect: float, second: Any = None) -> Any:
    """The values that decide a Nelder–Mead move, on one axis: a still picture of a question.

    The vertex values f(x_1) ≤ … ≤ f(x_{n+1}) are black ticks, f(x_r) a blue circle and,
    if given, the second trial point (expansion or contraction) an orange triangle; each
    is labelled with its value. Nothing says which move follows: that is the question.

    Parameters
    ----------
    fvals : array, shape ``(n + 1,)``
        Ordered vertex values.
    f_reflect : float
        f(x_r).
    second : Trial, optional
        The expansion or contraction tried after the reflection.

    Returns
    -------
    matplotlib.figure.Figure
    """
    import numpy as np
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from liegeo.viz.style import OKABE_ITO

    fvals = np.asarray(fvals, dtype=float)
    fig = Figure(figsize=(9.0, 2.8), dpi=90, layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    points = [(f"x_{i + 1}", v, "|", OKABE_ITO["black"], 0.0) for i, v in enumerate(fvals)]
    points.append(("x_r", float(f_reflect), "o", OKABE_ITO["blue"], 0.6))
    if second is not None:
        points.append((_TRIAL_SYMBOLS[second.name], float(second.f), "^",
                       OKABE_ITO["orange"], 1.2))
    finite = [v for _, v, *_ in points if np.isfinite(v)]
    span = (max(finite) - min(finite)) or 1.0
    for k, (name, value, marker, colour, y) in enumerate(points):
        v = value if np.isfinite(value) else max(finite) + 0.15 * span
        ax.plot([v], [y], marker, color=colour, ms=14 if marker == "|" else 9, mew=2)
        # vertex labels below their ticks, one row each (close values do not overlap);
        # in data coordinates, so they stay inside the axes
        ty = -0.3 - 0.3 * k if marker == "|" else y + 0.22
        ax.text(v, ty, f"f({name}) = {value:.4g}", ha="center", va="center", fontsize=8,
                color=colour)
    ax.set_xlim(min(finite) - 0.12 * span, max(finite) + 0.25 * span)
    ax.set_ylim(-0.45 - 0.3 * len(fvals), 1.65)
    ax.set_yticks([])
    ax.set_xlabel("function value f")
    for side in ("left", "right", "top"):
        ax.spines[side].set_visible(False)
    return fig
