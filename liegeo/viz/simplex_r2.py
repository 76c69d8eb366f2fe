"""The classical picture: a Nelder–Mead iteration on R² over the contours of f."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from liegeo.viz._base import (
    Embedding,
    Polylines,
    SimplexLayer,
    SimplexView,
    all_points,
    bounds,
    record_points,
)
from liegeo.viz.style import OKABE_ITO

#: Number of contour levels: enough to show a curved valley, few enough to read.
CONTOUR_LEVELS = 18

#: Margin around the current iteration's points in the zoomed panel (fraction of their span).
ZOOM_PAD = 0.25


def _plane(x: np.ndarray) -> np.ndarray:
    return np.asarray(x).reshape(-1, 2)


class R2SimplexView(SimplexView):
    """One iteration on R²: contours of ``f``, the simplex, centroid and trial points.

    Two panels: the whole run (every point of the history fits; the simplex
    of the iteration and a box around it) and a zoom on that box. Every trial
    point of the iteration is drawn in its operation's colour and labelled
    x_r, x_e, x_oc, x_ic (or x_i' for shrunk vertices); the accepted point is
    ringed; the dotted line is the line from the centroid through the worst
    vertex on which the reflection, expansion and both contractions lie
    (MATH.md §3, step 2: c + t (c − x_w)).

    Parameters
    ----------
    result : NelderMeadResult
        A run on ``Rn(2)``.
    f : callable, optional
        The objective, ``f(x) -> float`` for ``x`` of shape ``(2,)``; if given,
        its contours (levels at quantiles of f over the plotted box, so that a
        narrow valley shows) are drawn under the simplex. The zoomed panel's
        contours are recomputed at every step (its only artists that are
        replaced rather than updated).
    fig : Figure, optional
    grid : int
        Contour grid points per axis (``f`` is called grid² times per panel).

    Examples
    --------
    >>> view = R2SimplexView(result, f=rosenbrock)   # doctest: +SKIP
    >>> view.show(3); view.figure.savefig("step3.png")  # doctest: +SKIP
    """

    figsize = (13.0, 6.0)
    uses_objective = True

    def __init__(self, result: Any, f: Callable[[np.ndarray], float] | None = None,
                 fig: Figure | None = None, grid: int = 60):
        super().__init__(result, fig)
        if self.group.shape != (2,):
            raise ValueError(f"R2SimplexView needs a run on Rn(2), got {self.group!r}")
        self.f, self.grid = f, grid
        self.overview, self.ax = self.figure.subplots(1, 2)
        lo, hi = bounds(all_points(result))
        self.overview.set_xlim(lo[0], hi[0])
        self.overview.set_ylim(lo[1], hi[1])
        self.overview.set_title("the whole run (box: the zoom on the right)", fontsize=10)
        self.zoom_contours: list[Any] = []
        if f is not None:
            filled, _ = self._contours(self.overview, lo, hi)
            cb = self.figure.colorbar(filled, ax=self.overview, shrink=0.85, pad=0.02,
                                      format="%.3g")
            cb.set_label("f(x)")
            cb.ax.tick_params(labelsize=8)
        for ax in (self.overview, self.ax):
            ax.set_xlabel("$x_1$ (dimensionless)")
            ax.set_ylabel("$x_2$ (dimensionless)")
        n1 = len(result.history[0].simplex_before)
        self.overview_layer = SimplexLayer(self.overview, Embedding(_plane, 2), self.group,
                                           self.chart, n1, labels=False)
        self.box = Polylines(self.overview, 2, color=OKABE_ITO["vermillion"], lw=1.0)
        self.layer = SimplexLayer(self.ax, Embedding(_plane, 2), self.group, self.chart, n1)
        self.figure.legend(handles=self.layer.legend_handles(), loc="outside right upper",
                           fontsize=9)
        self.show(0)

    def _contours(self, ax: Axes, lo: np.ndarray, hi: np.ndarray) -> tuple[Any, Any]:
        """Filled contours and contour lines of f over the box [lo, hi]."""
        x = np.linspace(lo[0], hi[0], self.grid)
        y = np.linspace(lo[1], hi[1], self.grid)
        X, Y = np.meshgrid(x, y)
        Z = np.array([self.f(np.array([a, b])) for a, b in zip(X.ravel(), Y.ravel(),
                                                                strict=True)],
                     dtype=float).reshape(X.shape)
        finite = Z[np.isfinite(Z)]
        levels = np.unique(np.quantile(finite, np.linspace(0.0, 1.0, CONTOUR_LEVELS)))
        if len(levels) < 2:   # f constant over the box: one flat colour, no lines
            levels = np.array([levels[0] - 0.5, levels[0] + 0.5])
        filled = ax.contourf(X, Y, Z, levels=levels, cmap="Greys", alpha=0.35, zorder=0)
        lines = ax.contour(X, Y, Z, levels=levels, colors="0.45", linewidths=0.5, zorder=0)
        return filled, lines

    def _draw(self, record: Any) -> None:
        self.overview_layer.show(record)
        self.layer.show(record)
        lo, hi = bounds(_plane(record_points(record)), ZOOM_PAD)
        self.ax.set_xlim(lo[0], hi[0])
        self.ax.set_ylim(lo[1], hi[1])
        self.box.set([np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]],
                                [lo[0], hi[1]], [lo[0], lo[1]]])])
        if self.f is not None:
            for artist in self.zoom_contours:
                artist.remove()
            self.zoom_contours = list(self._contours(self.ax, lo, hi))
        self.ax.set_title(self.title(record), fontsize=10)
