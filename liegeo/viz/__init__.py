"""Plots of Nelder–Mead runs on Lie groups and of image registrations (matplotlib).

One fixed colour and marker per operation everywhere (:mod:`liegeo.viz.style`,
Okabe–Ito palette). The simplex views draw one iteration of a run at a time
and are updated in place, which is what :class:`liegeo.widgets.SimplexPlayer`
steps through:

==============  ==========================  ==========================================
``group.view``  groups today                view
==============  ==========================  ==========================================
``"r2"``        ``Rn(2)``                   :class:`R2SimplexView` (contours of f)
``"planar"``    ``SO2``, ``SE2``, ``SL2``   :class:`PlanarSimplexView` (unit squares
                                            and the chart)
``"rotation"``  ``SO3``, ``SE3``            :class:`RotationSimplexView` (rotation-
                                            vector ball and frames)
==============  ==========================  ==========================================

A new group chooses its picture by setting ``view``; nothing here changes.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from liegeo.viz._base import SimplexView
from liegeo.viz.convergence import best_values, plot_convergence
from liegeo.viz.records import first_record, operation_counts
from liegeo.viz.registration_plots import (
    checkerboard,
    color_blend,
    mi_profile,
    plot_joint_histogram,
    plot_mi_profile,
    plot_overlays,
)
from liegeo.viz.simplex_planar import PlanarSimplexView
from liegeo.viz.simplex_r2 import R2SimplexView
from liegeo.viz.simplex_so3 import RotationSimplexView
from liegeo.viz.style import OPERATION_COLORS, OPERATION_LABELS, OPERATION_MARKERS

#: The simplex view of each value of a group's ``view`` attribute.
VIEWS: dict[str, type[SimplexView]] = {
    "planar": PlanarSimplexView, "rotation": RotationSimplexView, "r2": R2SimplexView,
}


def view_class(group: Any) -> type[SimplexView]:
    """The simplex view that draws runs on ``group``: the one its ``view`` attribute names.

    Raises
    ------
    ValueError
        The group has no picture (``view`` is ``None`` or not a key of :data:`VIEWS`).
    """
    kind = getattr(group, "view", None)
    if kind not in VIEWS:
        raise ValueError(f"no simplex view for {group!r} (its view is {kind!r}); views exist "
                         f"for groups whose view is one of {sorted(VIEWS)}, e.g. Rn(2), SE2(), "
                         "SL2(), SO3()")
    return VIEWS[kind]


def simplex_view(result: Any, f: Callable[[np.ndarray], float] | None = None,
                 fig: Figure | None = None) -> SimplexView:
    """The view of ``result``'s group, showing iteration 0.

    Parameters
    ----------
    result : NelderMeadResult
    f : callable, optional
        The objective; only the R² view uses it (contours).
    fig : Figure, optional
        Figure to draw into (size it with ``view_class(group).figsize``).
    """
    cls = view_class(result.group)
    if cls.uses_objective:
        return cls(result, f=f, fig=fig)
    return cls(result, fig=fig)


def plot_iteration(result: Any, iteration: int = 0,
                   f: Callable[[np.ndarray], float] | None = None) -> Figure:
    """A figure of one iteration of ``result`` (see the table above for the view per group).

    Parameters
    ----------
    result : NelderMeadResult
        A run on ``Rn(2)``, ``SO2``, ``SE2``, ``SL2``, ``SO3`` or ``SE3``.
    iteration : int
        0-based index into ``result.history``.
    f : callable, optional
        The objective; only the R² view uses it (contours).

    Returns
    -------
    Figure
        Not attached to pyplot (no figure pile-up); display it or ``savefig`` it.

    Raises
    ------
    ValueError
        No view for the group. ``IndexError``: ``iteration`` outside the history.
    """
    view = simplex_view(result, f=f)
    view.show(iteration)
    return view.figure


__all__ = [
    "OPERATION_COLORS",
    "OPERATION_LABELS",
    "OPERATION_MARKERS",
    "PlanarSimplexView",
    "R2SimplexView",
    "RotationSimplexView",
    "SimplexView",
    "VIEWS",
    "best_values",
    "checkerboard",
    "color_blend",
    "first_record",
    "mi_profile",
    "operation_counts",
    "plot_convergence",
    "plot_iteration",
    "plot_joint_histogram",
    "plot_mi_profile",
    "plot_overlays",
    "simplex_view",
    "view_class",
]
