"""A Nelder–Mead iteration on SO(3) or SE(3): the rotation-vector ball and frames.

Left: each rotation R drawn as its rotation vector ω = log R (MATH.md eq. 5),
a point of the ball of radius π. Antipodal points of the boundary sphere are
the same rotation (a half turn about a or about −a), so a geodesic that leaves
the ball comes back in at the opposite point; it is cut there and both ends
are marked with a hollow circle. Geodesics (eqs. 8–9) are drawn as curves:
``group.geodesic`` is sampled and each sample's log is taken.

Right, SO(3): the vertices before and after the step as coordinate frames
(x, y, z axes coloured vermillion, green, blue). SE(3): the translation parts
with the same simplex marks (the paper's product geometry moves them along
straight lines) and each vertex's frame drawn at its position.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from liegeo.groups import by_name
from liegeo.viz._base import (
    Embedding,
    Labels,
    Polylines,
    SimplexLayer,
    SimplexView,
    bounds,
    record_points,
    zoom_to,
)
from liegeo.viz.style import FRAME_COLORS, OKABE_ITO

#: Size of the 3-D boxes inside their axes: below 1 so the z-axis label stays in view.
BOX_ZOOM = 0.82

#: Spacing of the frames of SO(3) vertices along the x axis of the frame panel.
FRAME_SPACING = 2.6


def rotation_vectors(ms: np.ndarray) -> np.ndarray:
    """Rotation vectors ``(m, 3)`` (rad) of the rotation blocks of homogeneous ``(m, 4, 4)``."""
    ms = np.asarray(ms, dtype=float)
    return np.asarray(by_name("SO3").log(ms[..., :3, :3])).reshape(-1, 3)


def unwrap_near(w: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """Each rotation vector of ``w`` ``(m, 3)``, or its twin ``w − 2π w/|w|`` if nearer ``ref``.

    Both are the same rotation (a turn by θ about a is a turn by 2π − θ about −a), so a
    simplex that straddles the boundary of the π-ball is drawn in one piece, just outside
    the ball, instead of at two antipodal ends — what the zoom panel needs.
    """
    w = np.asarray(w, dtype=float)
    norm = np.linalg.norm(w, axis=1, keepdims=True)
    twin = w - 2 * np.pi * w / np.where(norm > 0, norm, 1.0)
    nearer = np.linalg.norm(twin - ref, axis=1) < np.linalg.norm(w - ref, axis=1)
    return np.where(nearer[:, None] & (norm > 0), twin, w)


class _Frames:
    """Coordinate frames as three line artists (one per axis colour)."""

    def __init__(self, ax: Axes):
        self.axes = [Polylines(ax, 3, color=c, lw=2.2) for c in FRAME_COLORS]

    def set(self, rotations: np.ndarray, origins: np.ndarray, length: float) -> None:
        """Draw frame ``i`` with axes ``length · rotations[i][:, j]`` from ``origins[i]``."""
        for j, artist in enumerate(self.axes):
            artist.set([np.vstack([o, o + length * R[:3, j]])
                        for R, o in zip(rotations, origins, strict=True)])


def _label_axes3d(ax: Axes, names: tuple[str, str, str]) -> None:
    for setlabel, name in zip((ax.set_xlabel, ax.set_ylabel, ax.set_zlabel), names, strict=True):
        setlabel(name, fontsize=9, labelpad=2)
    ax.tick_params(labelsize=7, pad=0)


class RotationSimplexView(SimplexView):
    """One iteration on SO(3) or SE(3) in the rotation-vector ball, with frames.

    Parameters
    ----------
    result : NelderMeadResult
        A run on ``SO3()`` or ``SE3()``.
    fig : Figure, optional
    """

    figsize = (15.0, 6.4)

    def __init__(self, result: Any, fig: Figure | None = None):
        super().__init__(result, fig)
        if self.group.space_dim != 3:
            raise ValueError(f"RotationSimplexView needs a group of rotations of space "
                             f"(SO3, SE3), got {self.group!r}")
        self.rigid = self.group.has_translation
        n1 = len(result.history[0].simplex_before)
        grid = self.figure.add_gridspec(1, 3, width_ratios=[1.0, 1.0, 0.9])
        self.ball = self.figure.add_subplot(grid[0], projection="3d")
        self.zoom = self.figure.add_subplot(grid[1], projection="3d")
        self.right = self.figure.add_subplot(grid[2], projection="3d")
        for ax in (self.ball, self.zoom):
            # draw in the order added (centroid and trials after the vertices), not by
            # depth: mplot3d's depth sort hid the centroid behind a vertex
            ax.computed_zorder = False
        self._draw_ball()
        ball = Embedding(self._rotation_vectors, 3, ball_radius=np.pi)
        self.ball_layer = SimplexLayer(self.ball, ball, self.group, self.chart, n1,
                                       labels=False)
        self._zoom_ref = np.zeros(3)
        self.layer = SimplexLayer(self.zoom, Embedding(self._unwrapped_vectors, 3), self.group,
                                  self.chart, n1)
        _label_axes3d(self.zoom, ("$ω_1$ (rad)", "$ω_2$ (rad)", "$ω_3$ (rad)"))
        self.zoom.set_box_aspect(None, zoom=BOX_ZOOM)
        self.zoom.set_title("zoom on this iteration (a point beyond π: its twin\n"
                            "ω − 2π ω/|ω|, the same rotation, nearer the centroid)", fontsize=10)
        self.frames = _Frames(self.right)
        if self.rigid:
            self._setup_translation_panel(n1)
        else:
            self._setup_frame_panel(n1)
        self.figure.legend(handles=self.ball_layer.legend_handles(), loc="outside lower center",
                           ncols=4, fontsize=8)
        self.show(0)

    def _rotation_vectors(self, xs: np.ndarray) -> np.ndarray:
        return rotation_vectors(self.group.matrix(np.asarray(xs)))

    def _unwrapped_vectors(self, xs: np.ndarray) -> np.ndarray:
        return unwrap_near(self._rotation_vectors(xs), self._zoom_ref)

    def _translations(self, xs: np.ndarray) -> np.ndarray:
        return self.group.matrix(np.asarray(xs))[..., :3, 3].reshape(-1, 3)

    def _draw_ball(self) -> None:
        ax = self.ball
        u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 25), np.linspace(0, np.pi, 13))
        ax.plot_wireframe(np.pi * np.cos(u) * np.sin(v), np.pi * np.sin(u) * np.sin(v),
                          np.pi * np.cos(v), color=OKABE_ITO["grey"], lw=0.3, alpha=0.5)
        for setlim in (ax.set_xlim, ax.set_ylim, ax.set_zlim):
            setlim(-np.pi, np.pi)
        ax.set_box_aspect((1, 1, 1), zoom=BOX_ZOOM)
        _label_axes3d(ax, ("$ω_1$ (rad)", "$ω_2$ (rad)", "$ω_3$ (rad)"))
        ax.set_title("rotation vectors ω = log R:\nthe ball of radius π", fontsize=10)

    def _setup_frame_panel(self, n1: int) -> None:
        ax = self.right
        self.origins = np.array([[FRAME_SPACING * i, 0.0, z] for z in (1.4, -1.4)
                                 for i in range(n1)])
        ax.set_xlim(-1.2, FRAME_SPACING * (n1 - 1) + 1.2)
        ax.set_ylim(-1.2, 1.2)
        ax.set_zlim(-2.6, 2.6)
        ax.set_box_aspect((FRAME_SPACING * (n1 - 1) + 2.4, 2.4, 5.2), zoom=BOX_ZOOM)
        ax.set_axis_off()
        ax.set_title("vertices as frames (axes x, y, z: vermillion, green, blue):\n"
                     "top row before the step, bottom row after", fontsize=10)
        self.frame_labels = Labels(self.right, 3, 2 * n1, fontsize=8, ha="center", va="top")

    def _setup_translation_panel(self, n1: int) -> None:
        ax = self.right
        _label_axes3d(ax, ("$t_1$ (length units)", "$t_2$ (length units)",
                           "$t_3$ (length units)"))
        ax.set_box_aspect(None, zoom=BOX_ZOOM)
        ax.set_title("translations (straight lines of the product\ngeometry), "
                     "each vertex's frame at its position\n"
                     "(frame axes x, y, z: vermillion, green, blue)", fontsize=10)
        self.translation_layer = SimplexLayer(
            ax, Embedding(self._translations, 3),
            self.group, self.chart, n1)

    def _draw(self, record: Any) -> None:
        self.ball_layer.show(record)
        self._zoom_ref = self._rotation_vectors(np.asarray(record.centroid)[None])[0]
        self.layer.show(record)
        zoom_to(self.zoom, self._unwrapped_vectors(record_points(record)))
        before = self.group.matrix(np.asarray(record.simplex_before))
        if self.rigid:
            self.translation_layer.show(record)
            t = self._translations(record_points(record))
            zoom_to(self.right, t)
            lo, hi = bounds(t)
            self.frames.set(before[:, :3, :3], before[:, :3, 3], 0.15 * float(np.max(hi - lo)))
        else:
            after = self.group.matrix(np.asarray(record.simplex))
            self.frames.set(np.concatenate([before, after]), self.origins, 1.0)
            fv = np.concatenate([record.fvals_before, record.fvals])
            n1 = len(before)
            names = [f"$x_{{{i % n1 + 1}}}$ f={f:.3g}" for i, f in enumerate(fv)]
            self.frame_labels.set(self.origins - [0.0, 0.0, 1.05], names)
        self.figure.suptitle(self.title(record), fontsize=12)
