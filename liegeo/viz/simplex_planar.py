"""A Nelder–Mead iteration on SO(2), SE(2) or SL(2), drawn as what each vertex does.

Left: every vertex of the simplex as the image of a unit square with a grid
under the transformation (so rotation, stretch, shear and translation are
seen), and a panel with the trial points of the iteration. Right: the vertices
as points in the group's chart — the angle on the unit circle for SO(2),
(θ, t_x, t_y) for SE(2), Iwasawa (θ, a, b) for SL(2), MATH.md eq. (11) — with
the curves the operation moved along.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from liegeo.history import OPERATIONS
from liegeo.viz._base import (
    Embedding,
    Polylines,
    SimplexLayer,
    SimplexView,
    all_points,
    bounds,
    record_points,
    zoom_to,
)
from liegeo.viz.style import (
    ACCEPTED_COLOR,
    OKABE_ITO,
    OPERATION_COLORS,
    OPERATION_LABELS,
    SIMPLEX_COLOR,
)

#: Grid lines per direction drawn inside the unit square.
GRID_LINES = 5


def _square_lines() -> list[np.ndarray]:
    """The unit square ``[-1/2, 1/2]²`` as polylines: outline first, then the grid."""
    u = np.linspace(-0.5, 0.5, GRID_LINES)
    outline = np.array([[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5], [-0.5, -0.5]])
    grid = [np.column_stack([np.full(2, x), [-0.5, 0.5]]) for x in u[1:-1]]
    grid += [np.column_stack([[-0.5, 0.5], np.full(2, y)]) for y in u[1:-1]]
    return [outline, *grid]


#: The "hand" from the centre to the middle of the right edge: shows the rotation
#: angle even where the square looks the same (a quarter turn).
HAND = np.array([[0.0, 0.0], [0.5, 0.0]])


def act(m: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Apply the homogeneous 3×3 matrix ``m`` (``group.matrix(x)``) to ``pts`` ``(k, 2)``."""
    m = np.asarray(m, dtype=float)
    return pts @ m[:2, :2].T + m[:2, 2]


class _SquarePanel:
    """A small axes showing one or more elements acting on the unit square."""

    def __init__(self, ax: Axes, lim: tuple[np.ndarray, np.ndarray]):
        self.ax = ax
        ax.set_aspect("equal")
        ax.set_xlim(lim[0][0], lim[1][0])
        ax.set_ylim(lim[0][1], lim[1][1])
        ax.tick_params(labelsize=7)
        ax.set_xlabel("x (plane units)", fontsize=7, labelpad=1)
        ax.set_ylabel("y (plane units)", fontsize=7, labelpad=1)
        ref = Polylines(ax, 2, color=OKABE_ITO["grey"], lw=0.8, ls="--")
        ref.set([_square_lines()[0]])
        self.grid = Polylines(ax, 2, color=SIMPLEX_COLOR, lw=0.5, alpha=0.6)
        self.outline = {op: Polylines(ax, 2, color=c, lw=1.8)
                        for op, c in [("vertex", SIMPLEX_COLOR), *OPERATION_COLORS.items()]}
        self.hand = {op: Polylines(ax, 2, color=c, lw=2.6, solid_capstyle="round")
                     for op, c in [("vertex", OKABE_ITO["vermillion"]),
                                   *OPERATION_COLORS.items()]}

    def set(self, items: list[tuple[str, np.ndarray]], grid: list[np.ndarray]) -> None:
        """Draw the outline and hand of each ``(kind, matrix)``; the grid of each of ``grid``.

        The matrices are homogeneous 3×3 (``group.matrix`` of the elements).
        """
        lines = _square_lines()
        for kind in self.outline:
            xs = [x for k, x in items if k == kind]
            self.outline[kind].set([act(x, lines[0]) for x in xs])
            self.hand[kind].set([act(x, HAND) for x in xs])
        self.grid.set([act(x, g) for x in grid for g in lines[1:]])


class PlanarSimplexView(SimplexView):
    """One iteration on SO(2), SE(2) or SL(2): squares on the left, chart on the right.

    Parameters
    ----------
    result : NelderMeadResult
        A run on ``SO2()``, ``SE2()`` or ``SL2()``.
    fig : Figure, optional

    Notes
    -----
    The grey dashed square is the identity. The thick coloured hand is the
    image of the segment from the centre to the middle of the right edge, so
    the rotation angle can be read off. In the "trial points" panel every
    trial point has the colour of its operation; the accepted one also shows
    its grid.
    """

    figsize = (14.0, 7.0)

    def __init__(self, result: Any, fig: Figure | None = None):
        super().__init__(result, fig)
        if self.group.space_dim != 2 or self.group.dim not in (1, 3):
            raise ValueError(f"PlanarSimplexView needs a group of plane transforms with 1 or 3 "
                             f"coordinates (SO2, SE2, SL2), got {self.group!r}")
        n1 = len(result.history[0].simplex_before)
        left, right = self.figure.subfigures(1, 2, width_ratios=[1.15, 1.0])
        ncols = min(3, n1 + 1)
        nrows = -(-(n1 + 1) // ncols)
        axes = left.subplots(nrows, ncols, squeeze=False).ravel()
        for ax in axes[n1 + 1:]:
            ax.set_axis_off()
        lim = self._square_limits()
        self.squares = [_SquarePanel(ax, lim) for ax in axes[:n1 + 1]]
        self.ax = right.add_subplot(projection=None if self.group.dim == 1 else "3d")
        self.layer = SimplexLayer(self.ax, self._embedding(), self.group, self.chart, n1)
        right.legend(handles=self.layer.legend_handles(), loc="outside lower center", ncols=2,
                     fontsize=8)
        self.show(0)

    def _square_limits(self) -> tuple[np.ndarray, np.ndarray]:
        lines = np.concatenate(_square_lines())
        pts = np.concatenate([act(m, lines) for m in self.group.matrix(all_points(self.result))])
        lo, hi = bounds(pts, pad=0.05)
        c, r = (lo + hi) / 2, np.max(hi - lo) / 2
        return c - r, c + r

    def _coords(self, xs: np.ndarray) -> np.ndarray:
        q = np.array([self.group.to_coords(x) for x in np.asarray(xs).reshape(
            (-1,) + self.group.shape)])
        if self.group.dim == 1:
            return np.column_stack([np.cos(q[:, 0]), np.sin(q[:, 0])])
        return q

    def _embedding(self) -> Embedding:
        ax = self.ax
        if self.group.dim == 1:
            t = np.linspace(0, 2 * np.pi, 200)
            ax.plot(np.cos(t), np.sin(t), color=OKABE_ITO["grey"], lw=0.8, zorder=0)
            ax.set_aspect("equal")
            ax.set_xlim(-1.35, 1.35)
            ax.set_ylim(-1.35, 1.35)
            ax.set_xlabel("cos θ")
            ax.set_ylabel("sin θ")
            ax.set_title("SO(2) is a circle: vertices at angle θ (rad)", fontsize=10)
            return Embedding(self._coords, 2)
        names = self.group.coord_names(self.chart)
        for setlabel, name in zip((ax.set_xlabel, ax.set_ylabel, ax.set_zlabel), names,
                                  strict=True):
            setlabel(name, fontsize=9)
        ax.tick_params(labelsize=7)
        ax.set_box_aspect(None, zoom=0.88)   # keeps the z-axis label in view
        ax.set_title(f"the vertices in the {self.group.charts[0]} chart "
                     "(zoomed to this iteration)", fontsize=10)
        return Embedding(self._coords, 3, periodic=(0,))

    def _draw(self, record: Any) -> None:
        xs = np.asarray(record.simplex_before)
        fv = np.asarray(record.fvals_before)
        for i, (panel, m) in enumerate(zip(self.squares[:-1], self.group.matrix(xs),
                                           strict=True)):
            panel.set([("vertex", m)], [m])
            rank = " (best)" if i == 0 else " (worst)" if i == len(xs) - 1 else ""
            panel.ax.set_title(f"$x_{{{i + 1}}}${rank}: f = {fv[i]:.4g}", fontsize=9)
        trial_panel = self.squares[-1]
        items = [(t.name, self.group.matrix(t.point)) for t in record.trials]
        accepted = [self.group.matrix(t.point) for t in record.trials if t.accepted]
        trial_panel.set(items, accepted)
        names = ", ".join(OPERATION_LABELS[op] for op in OPERATIONS
                          if any(t.name == op for t in record.trials))
        trial_panel.ax.set_title(f"trial points: {names}\n(grid: accepted)", fontsize=8,
                                 color=ACCEPTED_COLOR)
        self.layer.show(record)
        if self.group.dim > 1:
            zoom_to(self.ax, self._coords(record_points(record)))
        self.figure.suptitle(f"{self.title(record)}\nleft: each element acting on the unit "
                             "square (grey dashed: the identity); right: the same elements as "
                             "points", fontsize=11)
