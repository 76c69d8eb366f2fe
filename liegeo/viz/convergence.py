"""Convergence curves: the best value against iterations and against evaluations."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from liegeo.viz.style import OKABE_ITO, RUN_LINESTYLES

#: Colours of successive runs (Okabe–Ito order, black last).
RUN_COLORS = tuple(OKABE_ITO[k] for k in ("blue", "vermillion", "bluish_green", "orange",
                                          "reddish_purple", "sky_blue", "black"))


def best_values(result: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per iteration: number, evaluations used so far, best function value.

    Parameters
    ----------
    result : NelderMeadResult
        Or any object whose ``history`` is a list of IterationRecord.

    Returns
    -------
    iterations : ndarray of int, shape ``(K + 1,)``
        0 (the start simplex), 1, …, K.
    evaluations : ndarray of int, shape ``(K + 1,)``
        Function evaluations after each iteration: the n + 1 of the start
        simplex, then one per trial point of each iteration.
    best : ndarray, shape ``(K + 1,)``
        f of the best vertex, ``fvals[0]``, after each iteration (the first
        entry is the start simplex's best).
    """
    history = result.history
    if not history:
        raise ValueError("the result has no iteration history")
    n1 = len(history[0].fvals_before)
    iterations = np.arange(len(history) + 1)
    evaluations = n1 + np.concatenate([[0], np.cumsum([len(r.trials) for r in history])])
    best = np.array([history[0].fvals_before[0]] + [r.fvals[0] for r in history], dtype=float)
    return iterations, evaluations, best


def is_geometric(result: Any) -> bool:
    """True for a run on the group itself, False for the local-coordinate baseline."""
    return getattr(result, "chart", None) is None


def plot_convergence(runs: Mapping[str, Any], *, negate: bool = False,
                     ylabel: str = "best f (value at the best vertex $x_1$)",
                     fig: Figure | None = None) -> Figure:
    """Best value against iterations (left) and against evaluations (right).

    Geometric runs are drawn solid, local-coordinate runs (the paper's
    baseline, ``result.chart`` set) dashed, so the two kinds share one axis.

    Parameters
    ----------
    runs : mapping from label to NelderMeadResult
        Each run's curve gets the label in the legend.
    negate : bool
        Plot ``-f``: for mutual information, which the registration
        maximises by minimising ``-MI``.
    ylabel : str
        Name and unit of the plotted value.
    fig : Figure, optional

    Returns
    -------
    Figure
    """
    if not runs:
        raise ValueError("plot_convergence needs at least one run")
    fig = fig if fig is not None else Figure(figsize=(11.0, 4.5), layout="constrained")
    ax_it, ax_ev = fig.subplots(1, 2, sharey=True)
    curves = []
    for k, (label, result) in enumerate(runs.items()):
        it, ev, best = best_values(result)
        best = -best if negate else best
        kind = "geometric" if is_geometric(result) else "local"
        style = {"color": RUN_COLORS[k % len(RUN_COLORS)], "ls": RUN_LINESTYLES[kind],
                 "lw": 1.8, "label": f"{label} ({kind})"}
        ax_it.plot(it, best, **style)
        ax_ev.plot(ev, best, **style)
        curves.append(best)
    values = np.concatenate(curves)
    if not negate and np.all(values > 0) and values.max() / values.min() > 100:
        ax_it.set_yscale("log")
    ax_it.set_xlabel("iteration")
    ax_ev.set_xlabel("function evaluations")
    ax_it.set_ylabel(ylabel)
    ax_it.set_title("against iterations", fontsize=10)
    ax_ev.set_title("against function evaluations", fontsize=10)
    for ax in (ax_it, ax_ev):
        ax.grid(True, lw=0.4, alpha=0.5)
    ax_ev.legend(fontsize=9, loc="best")
    fig.suptitle("Convergence: solid = geometric (on the group), dashed = local coordinates",
                 fontsize=11)
    return fig
