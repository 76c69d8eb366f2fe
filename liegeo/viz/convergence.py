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
    result : NelderMeadResult or RegistrationResult
        A registration's Nelder–Mead runs (``result.runs``) are taken one
        after another: each run's start simplex appears at the iteration
        number where the previous run stopped. Evaluations a registration
        spent on start transforms it tried and did not keep (its ``nfev``
        beyond its runs') are counted first, so the last count is ``nfev``.

    Returns
    -------
    iterations : ndarray of int, shape ``(K + R,)``
        For each of the R runs: the iteration count at its start, then after
        each of its iterations (K iterations in all).
    evaluations : ndarray of int, shape ``(K + R,)``
        Function evaluations so far: n + 1 for a start simplex, then one per
        trial point of each iteration.
    best : ndarray, shape ``(K + R,)``
        f of the best vertex (``fvals[0]``) at the same moments.
    """
    runs = [run.result for run in result.runs] if hasattr(result, "runs") else [result]
    runs = [run for run in runs if run.history]
    if not runs:
        raise ValueError("the result has no iteration history")
    iterations, evaluations, best = [], [], []
    done_it = 0
    done_ev = result.nfev - sum(run.nfev for run in runs) if hasattr(result, "runs") else 0
    for run in runs:
        history = run.history
        trials = np.cumsum([len(r.trials) for r in history])
        evaluations.append(done_ev + len(history[0].fvals_before) + np.concatenate([[0], trials]))
        iterations.append(done_it + np.arange(len(history) + 1))
        best.append([history[0].fvals_before[0]] + [r.fvals[0] for r in history])
        done_it, done_ev = iterations[-1][-1], evaluations[-1][-1]
    return (np.concatenate(iterations), np.concatenate(evaluations),
            np.concatenate(best).astype(float))


def is_geometric(result: Any) -> bool:
    """True for a run on the group itself, False for the local-coordinate baseline.

    A NelderMeadResult in chart mode has ``chart`` set; a RegistrationResult
    says ``method="local"``.
    """
    return getattr(result, "chart", None) is None and getattr(result, "method", None) != "local"


def plot_convergence(runs: Mapping[str, Any], *, negate: bool = False,
                     ylabel: str = "best f (value at the best vertex $x_1$)",
                     fig: Figure | None = None) -> Figure:
    """Best value against iterations (left) and against evaluations (right).

    Geometric runs are drawn solid, local-coordinate runs (the paper's
    baseline, ``result.chart`` set) dashed, so the two kinds share one axis.

    Parameters
    ----------
    runs : mapping from label to NelderMeadResult or RegistrationResult
        Each run's curve gets the label in the legend.
    negate : bool
        Plot ``-f``: for mutual information, which the registration
        maximises by minimising ``-MI`` (then pass
        ``ylabel="mutual information (nats)"``).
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
                 "lw": 1.8, "label": label if label == kind else f"{label} ({kind})"}
        ax_it.plot(it, best, drawstyle="steps-post", **style)
        ax_ev.plot(ev, best, drawstyle="steps-post", **style)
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
