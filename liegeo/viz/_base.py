"""Shared machinery of the simplex views: updatable artists and the record geometry.

Every simplex view draws one :class:`~liegeo.history.IterationRecord` at a
time into artists created once; :meth:`SimplexView.show` only changes their
data (``set_data``/``set_data_3d``/``set_position``), so a player can step
through a run without creating or clearing anything.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.transforms import ScaledTranslation

from liegeo.history import OPERATIONS
from liegeo.viz.style import (
    ACCEPTED_COLOR,
    CENTROID_COLOR,
    OPERATION_COLORS,
    OPERATION_LABELS,
    OPERATION_MARKERS,
    SIMPLEX_AFTER_COLOR,
    SIMPLEX_COLOR,
)

#: Samples per geodesic segment: enough for a smooth curve at the sizes drawn.
GEODESIC_SAMPLES = 41

#: Math-text names of the trial points (MATH.md §3 notation).
TRIAL_SYMBOLS = {"reflect": "x_r", "expand": "x_e", "contract_outside": "x_{oc}",
                 "contract_inside": "x_{ic}"}


def path(group: Any, chart: str | None, a: np.ndarray, b: np.ndarray,
         s: np.ndarray) -> np.ndarray:
    """Points of the curve the optimiser moves along from ``a`` (s=0) to ``b`` (s=1).

    The geometric algorithm moves along ``group.geodesic``; the paper's
    baseline (``chart`` given) moves along straight lines in local coordinates.

    Returns
    -------
    array, shape ``(len(s),) + group.shape``
    """
    s = np.asarray(s, dtype=float)
    if chart is None:
        return group.geodesic(a, b, s)
    qa = group.to_coords(a, chart)
    qb = group.to_coords(b, chart)
    return group.from_coords((1.0 - s)[:, None] * qa + s[:, None] * qb, chart)


class Polylines:
    """One line artist holding many polylines separated by NaN rows (2-D or 3-D axes)."""

    def __init__(self, ax: Axes, k: int, **style: Any):
        self.k = k
        empty = [[] for _ in range(k)]
        (self.line,) = ax.plot(*empty, **style)

    def set(self, polylines: Sequence[np.ndarray]) -> None:
        """Show ``polylines``, each an array ``(m, k)``; an empty list hides the artist."""
        pieces = []
        for p in polylines:
            pieces += [np.asarray(p, dtype=float).reshape(-1, self.k), np.full((1, self.k), np.nan)]
        xyz = np.concatenate(pieces) if pieces else np.zeros((0, self.k))
        if self.k == 3:
            self.line.set_data_3d(xyz[:, 0], xyz[:, 1], xyz[:, 2])
        else:
            self.line.set_data(xyz[:, 0], xyz[:, 1])

    def data(self) -> np.ndarray:
        """The drawn vertices, shape ``(m, k)`` (NaN rows separate the polylines)."""
        if self.k == 3:
            return np.column_stack(self.line.get_data_3d())
        return np.column_stack(self.line.get_data())


class Labels:
    """A fixed pool of text artists; :meth:`set` shows as many as needed, hides the rest."""

    def __init__(self, ax: Axes, k: int, size: int, **style: Any):
        self.k = k
        origin = (0.0,) * k
        # a few points up and right of the marker, whatever the data scale (in 3-D too:
        # a label drawn on its point hid the centroid's marker behind it)
        style.setdefault("transform", ax.transData + ScaledTranslation(
            5 / 72, 4 / 72, ax.figure.dpi_scale_trans))
        self.texts = [ax.text(*origin, "", **style) for _ in range(size)]

    def set(self, positions: np.ndarray, strings: Sequence[str]) -> None:
        """Place ``strings[i]`` at ``positions[i]`` (shape ``(m, k)``)."""
        if len(strings) > len(self.texts):
            raise ValueError(f"{len(strings)} labels, only {len(self.texts)} text slots")
        for i, text in enumerate(self.texts):
            if i < len(strings):
                if self.k == 3:
                    text.set_position_3d(positions[i])
                else:
                    text.set_position(positions[i])
                text.set_text(strings[i])
                text.set_visible(True)
            else:
                text.set_text("")
                text.set_visible(False)


class Embedding:
    """How group elements are drawn as points of a 2-D or 3-D coordinate space.

    Parameters
    ----------
    coords : callable
        Elements ``(m,) + shape`` → coordinates ``(m, k)``.
    k : int
        2 or 3.
    periodic : sequence of int
        Coordinates that wrap at ±π (an angle): a curve jumping by more than π
        in one of them is broken there instead of drawn across the plot.
    ball_radius : float or None
        For the rotation-vector ball: a curve whose coordinates jump by more
        than the radius leaves through the boundary sphere and comes back in at
        the antipode; it is broken there and both ends are pushed onto the
        sphere (see :meth:`split`).
    """

    def __init__(self, coords: Callable[[np.ndarray], np.ndarray], k: int,
                 periodic: Sequence[int] = (), ball_radius: float | None = None):
        self.coords = coords
        self.k = k
        self.periodic = tuple(periodic)
        self.ball_radius = ball_radius

    def split(self, q: np.ndarray) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """Cut the sampled curve ``q`` (shape ``(m, k)``) where it wraps.

        Returns
        -------
        pieces : list of arrays ``(m_i, k)``
        wraps : list of arrays ``(2, k)``
            For each cut, the exit point and the re-entry point, which are the
            same group element (antipodes on the sphere of radius π).
        """
        step = np.diff(q, axis=0)
        jump = np.zeros(len(step), dtype=bool)
        for j in self.periodic:
            jump |= np.abs(step[:, j]) > np.pi
        if self.ball_radius is not None:
            jump |= np.linalg.norm(step, axis=1) > self.ball_radius
        cuts = np.flatnonzero(jump)
        pieces, wraps, start = [], [], 0
        for c in cuts:
            before, after = q[c], q[c + 1]
            if self.ball_radius is not None:
                r = self.ball_radius
                before = r * before / np.linalg.norm(before)
                after = r * after / np.linalg.norm(after)
                pieces.append(np.vstack([q[start:c + 1], before]))
                wraps.append(np.vstack([before, after]))
                q = q.copy()
                q[c] = after
            else:
                pieces.append(q[start:c + 1])
            start = c + 1 if self.ball_radius is None else c
        pieces.append(q[start:])
        return pieces, wraps


class SimplexLayer:
    """Draws one iteration record into one axes under an :class:`Embedding`.

    What is drawn (one fixed colour per operation, see :mod:`liegeo.viz.style`):
    the simplex before the step (black, vertices labelled x₁ … best first, edges
    as the curves the optimiser uses), the simplex after (grey dashed), the
    centroid, the curve from the centroid through the worst vertex on which all
    trial points of a reflection/expansion/contraction lie, every trial point
    (coloured and marked by operation, labelled x_r, x_e, x_oc, x_ic), the
    shrink curves x₁ → xᵢ, and a ring around each accepted point.

    Parameters
    ----------
    ax : Axes
        2-D or 3-D, matching ``embedding.k``.
    embedding : Embedding
    group : LieGroup
    chart : str or None
        The run's chart (straight lines in it) or None (group geodesics).
    n_vertices : int
        n + 1, the size of the simplex (sizes the pool of text labels).
    labels : bool
        Write x₁ …, x_r, x_e, x_oc, x_ic, x_i' next to the points.
    """

    def __init__(self, ax: Axes, embedding: Embedding, group: Any, chart: str | None,
                 n_vertices: int, labels: bool = True):
        self.ax, self.emb, self.group, self.chart = ax, embedding, group, chart
        k = embedding.k
        self.s = np.linspace(0.0, 1.0, GEODESIC_SAMPLES)
        self.after = Polylines(ax, k, color=SIMPLEX_AFTER_COLOR, lw=1.2, ls="--",
                               label="simplex after the step")
        self.edges = Polylines(ax, k, color=SIMPLEX_COLOR, lw=1.6, label="simplex before the step")
        self.vertices = Polylines(ax, k, color=SIMPLEX_COLOR, ls="none", marker="o", ms=6)
        self.ray = Polylines(ax, k, color=CENTROID_COLOR, lw=1.4, ls=":",
                             label="curve centroid → worst, extended")
        self.shrink_paths = Polylines(ax, k, color=OPERATION_COLORS["shrink"], lw=1.2, ls=":")
        self.centroid = Polylines(ax, k, color=CENTROID_COLOR, ls="none", marker="X", ms=10,
                                  mec="black", mew=0.6, label="centroid of the best n")
        self.trials = {op: Polylines(ax, k, ls="none", color=OPERATION_COLORS[op],
                                     marker=OPERATION_MARKERS[op], ms=8, mec="black", mew=0.5,
                                     label=f"trial: {OPERATION_LABELS[op]}")
                       for op in OPERATIONS}
        self.accepted = Polylines(ax, k, ls="none", marker="o", ms=16, mfc="none",
                                  mec=ACCEPTED_COLOR, mew=1.8, label="accepted point")
        self.wraps = Polylines(ax, k, ls="none", marker="o", ms=7, mfc="white",
                               mec=OPERATION_COLORS["shrink"], mew=1.2,
                               label="boundary exit = re-entry (antipodes, same rotation)")
        self.show_labels = labels
        n_labels = 2 * n_vertices + 4
        self.labels = Labels(ax, k, n_labels, fontsize=10, ha="left", va="bottom",
                             clip_on=True)

    def legend_handles(self) -> list[Line2D]:
        """Artists to put in a legend (one entry per kind of mark)."""
        handles = [self.edges.line, self.after.line, self.centroid.line, self.ray.line]
        handles += [self.trials[op].line for op in OPERATIONS]
        handles.append(self.accepted.line)
        if self.emb.ball_radius is not None:
            handles.append(self.wraps.line)
        return handles

    def _curve(self, a: np.ndarray, b: np.ndarray, wraps: list[np.ndarray]) -> list[np.ndarray]:
        q = self.emb.coords(path(self.group, self.chart, a, b, self.s))
        pieces, w = self.emb.split(q)
        wraps.extend(w)
        return pieces

    def show(self, record: Any) -> None:
        """Redraw the artists for ``record`` (an IterationRecord)."""
        xs = np.asarray(record.simplex_before)
        n1 = len(xs)
        wraps: list[np.ndarray] = []
        edges = []
        for i in range(n1):
            for j in range(i + 1, n1):
                edges += self._curve(xs[i], xs[j], wraps)
        self.edges.set(edges)
        after = np.asarray(record.simplex)
        self.after.set([p for i in range(n1) for j in range(i + 1, n1)
                        for p in self._curve(after[i], after[j], wraps)])
        qv = self.emb.coords(xs)
        self.vertices.set([qv])
        c = np.asarray(record.centroid)
        self.centroid.set([self.emb.coords(c[None])])
        ray, shrink = [], []
        label_pos, label_txt = [], []
        label_pos += list(qv)
        label_txt += [f"$x_{{{i + 1}}}$" for i in range(n1)]
        points: dict[str, list[np.ndarray]] = {op: [] for op in OPERATIONS}
        accepted = []
        shrink_index = 1
        for trial in record.trials:
            p = np.asarray(trial.point)
            qp = self.emb.coords(p[None])[0]
            points[trial.name].append(qp)
            if trial.accepted:
                accepted.append(qp)
            if trial.name == "shrink":
                # the k-th shrink trial is vertex x_{k+1} moved towards x_1 (MATH.md §3 step 5)
                shrink_index += 1
                shrink += self._curve(xs[0], xs[shrink_index - 1], wraps)
                label_pos.append(qp)
                label_txt.append(f"$x_{{{shrink_index}}}'$")
            else:
                ray += self._curve(c, p, wraps)
                label_pos.append(qp)
                label_txt.append(f"${TRIAL_SYMBOLS[trial.name]}$")
        if any(t.name != "shrink" for t in record.trials):
            ray += self._curve(c, xs[-1], wraps)
        self.ray.set(ray)
        self.shrink_paths.set(shrink)
        for op in OPERATIONS:
            self.trials[op].set([np.array(points[op]).reshape(-1, self.emb.k)])
        self.accepted.set([np.array(accepted).reshape(-1, self.emb.k)])
        self.wraps.set([w for w in wraps])
        if self.show_labels:
            self.labels.set(np.array(label_pos).reshape(-1, self.emb.k), label_txt)


def bounds(points: np.ndarray, pad: float = 0.08) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper corners, shape ``(k,)``, of the box around ``points`` ``(m, k)``."""
    lo, hi = np.nanmin(points, axis=0), np.nanmax(points, axis=0)
    span = np.where(hi - lo > 0, hi - lo, 1.0)
    return lo - pad * span, hi + pad * span


def record_points(record: Any) -> np.ndarray:
    """Every element of one record (simplex before/after, centroid, trials)."""
    pts = [np.asarray(record.simplex_before), np.asarray(record.simplex),
           np.asarray(record.centroid)[None]]
    pts += [np.asarray(t.point)[None] for t in record.trials]
    return np.concatenate(pts)


def all_points(result: Any) -> np.ndarray:
    """Every element that appears in the history, shape ``(m,) + group.shape``."""
    return np.concatenate([record_points(rec) for rec in result.history])


#: Smallest side of a zoomed box: below it the tick labels would need many digits.
MIN_ZOOM_SPAN = 1e-3


def zoom_to(ax: Axes, q: np.ndarray, pad: float = 0.15) -> None:
    """Set the limits of a 3-D ``ax`` to the box around the points ``q`` ``(m, 3)``."""
    lo, hi = bounds(q, pad)
    mid, half = (lo + hi) / 2, np.maximum((hi - lo) / 2, MIN_ZOOM_SPAN / 2)
    lo, hi = mid - half, mid + half
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])


class SimplexView(ABC):
    """A figure that shows one iteration of a Nelder–Mead run at a time.

    Parameters
    ----------
    result : NelderMeadResult
        A run with a non-empty ``history``.
    fig : Figure, optional
        Figure to draw into (a new one, not registered with pyplot, by default).

    Attributes
    ----------
    figure : Figure
    iteration : int
        The record shown now.
    """

    #: Figure size in inches when the view makes its own figure.
    figsize: tuple[float, float] = (9.0, 6.0)
    #: Whether the view takes the objective ``f`` (to draw its contours).
    uses_objective: bool = False

    def __init__(self, result: Any, fig: Figure | None = None):
        if not result.history:
            raise ValueError("this result has no iteration history to show "
                             f"(nit={result.nit}, message={result.message!r})")
        self.result = result
        self.group = result.group
        self.chart = result.chart
        self.figure = fig if fig is not None else Figure(figsize=self.figsize,
                                                         layout="constrained")
        self.iteration = -1

    def show(self, iteration: int) -> None:
        """Draw record ``iteration`` of ``result.history`` (artists updated in place)."""
        n = len(self.result.history)
        if not 0 <= iteration < n:
            raise IndexError(f"iteration {iteration} out of range 0..{n - 1}")
        self.iteration = int(iteration)
        self._draw(self.result.history[iteration])

    @abstractmethod
    def _draw(self, record: Any) -> None:
        """Update the artists for ``record``."""

    def title(self, record: Any) -> str:
        """Short figure title: the iteration and its operation."""
        op = OPERATION_LABELS[record.operation]
        mode = f"local coordinates ({self.chart})" if self.chart else "geometric"
        return (f"{self.group.name}, {mode}: iteration {record.iteration} of "
                f"{len(self.result.history)}: {op}")
