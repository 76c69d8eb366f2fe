"""The classical picture: a Nelder–Mead iteration on R² over the contours of f."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from liegeo.viz._base import Embedding, SimplexLayer, SimplexView, all_points, bounds

#: Number of contour levels: enough to show a curved valley, few enough to read.
CONTOUR_LEVELS = 18


class R2SimplexView(SimplexView):
    """One iteration on R²: contours of ``f``, the simplex, centroid and trial points.

    Every trial point of the iteration is drawn in its operation's colour and
    labelled x_r, x_e, x_oc, x_ic (or x_i' for shrunk vertices); the accepted
    point is ringed; the dotted line is the line from the centroid through the
    worst vertex on which the reflection, expansion and both contractions lie
    (MATH.md §3, step 2: c + t (c − x_w)).

    Parameters
    ----------
    result : NelderMeadResult
        A run on ``Rn(2)``.
    f : callable, optional
        The objective, ``f(x) -> float`` for ``x`` of shape ``(2,)``; if given,
        its contours (levels at quantiles of f over the plotted box, so that a
        narrow valley shows) are drawn under the simplex.
    fig : Figure, optional
    grid : int
        Contour grid points per axis (``f`` is called grid² times, once).

    Examples
    --------
    >>> view = R2SimplexView(result, f=rosenbrock)   # doctest: +SKIP
    >>> view.show(3); view.figure.savefig("step3.png")  # doctest: +SKIP
    """

    figsize = (9.5, 6.5)

    def __init__(self, result: Any, f: Callable[[np.ndarray], float] | None = None,
                 fig: Figure | None = None, grid: int = 80):
        super().__init__(result, fig)
        if self.group.shape != (2,):
            raise ValueError(f"R2SimplexView needs a run on Rn(2), got {self.group!r}")
        self.ax = self.figure.add_subplot()
        lo, hi = bounds(all_points(result))
        self.ax.set_xlim(lo[0], hi[0])
        self.ax.set_ylim(lo[1], hi[1])
        self.ax.set_xlabel("$x_1$ (dimensionless)")
        self.ax.set_ylabel("$x_2$ (dimensionless)")
        if f is not None:
            self._contours(f, lo, hi, grid)
        self.layer = SimplexLayer(self.ax, Embedding(lambda x: np.asarray(x).reshape(-1, 2), 2),
                                  self.group, self.chart, len(result.history[0].simplex_before))
        self.figure.legend(handles=self.layer.legend_handles(), loc="outside right upper",
                           fontsize=9)
        self.show(0)

    def _contours(self, f: Callable[[np.ndarray], float], lo: np.ndarray, hi: np.ndarray,
                  grid: int) -> None:
        x = np.linspace(lo[0], hi[0], grid)
        y = np.linspace(lo[1], hi[1], grid)
        X, Y = np.meshgrid(x, y)
        Z = np.array([f(np.array([a, b])) for a, b in zip(X.ravel(), Y.ravel(), strict=True)],
                     dtype=float).reshape(X.shape)
        finite = Z[np.isfinite(Z)]
        levels = np.unique(np.quantile(finite, np.linspace(0.0, 1.0, CONTOUR_LEVELS)))
        cs = self.ax.contourf(X, Y, Z, levels=levels, cmap="Greys", alpha=0.35)
        self.ax.contour(X, Y, Z, levels=levels, colors="0.45", linewidths=0.5)
        cb = self.figure.colorbar(cs, ax=self.ax, shrink=0.85, pad=0.02, format="%.3g")
        cb.set_label("f(x)")
        cb.ax.tick_params(labelsize=8)

    def _draw(self, record: Any) -> None:
        self.layer.show(record)
        self.ax.set_title(self.title(record), fontsize=11)
