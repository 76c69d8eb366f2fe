"""Helpers for notebooks 01 and 02: a naive log to compare against, unit-square pictures,
polyline lengths.

Everything here is for teaching: the library's own numerics live in
:mod:`liegeo.groups`. :func:`naive_log_so3` is deliberately the textbook formula
(5), so that notebook 01 can show where it loses its digits.
"""

from __future__ import annotations

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from numpy.typing import ArrayLike, NDArray

from liegeo.groups.base import LieGroup
from liegeo.viz.simplex_planar import act

__all__ = ["draw_unit_square", "naive_log_so3", "plot_iwasawa_factors", "polyline_length"]

#: Corners of the unit square ``[-1/2, 1/2]²`` (area 1), closed polygon.
SQUARE = np.array([[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5], [-0.5, -0.5]])
#: The "hand", centre to the middle of the right edge: shows the rotation angle.
HAND = np.array([[0.0, 0.0], [0.5, 0.0]])


def naive_log_so3(R: ArrayLike) -> NDArray[np.float64]:
    """Rotation vector of ``R`` by the textbook formula (5), *without* care near π.

    ``θ = arccos((tr R − 1)/2)``, ``w = θ/(2 sin θ) · vee(R − Rᵀ)``. Near
    θ = π, arccos is ill-conditioned (θ off by about ``ε / (π − θ)``), so
    ``sin θ ≈ π − θ`` has relative error about ``ε / (π − θ)²`` and the whole
    rotation vector with it; ``R − Rᵀ`` (size ``2 sin θ`` from entries of
    size 1) adds a smaller ``ε / (π − θ)``. At θ = π it is 0/0. Compare with
    ``SO3().log`` (quaternion route).

    Parameters
    ----------
    R : array, shape (3, 3)
        A rotation matrix (not checked).

    Returns
    -------
    array, shape (3,)
        Radians; meaningless within ~1e-8 of θ = π (``arccos`` near −1 has
        lost half the digits, and ``sin θ`` with them).

    Examples
    --------
    >>> import numpy as np
    >>> from liegeo import SO3
    >>> np.round(naive_log_so3(SO3().exp([0.3, -0.2, 0.1])), 12)
    array([ 0.3, -0.2,  0.1])
    """
    R = np.asarray(R, dtype=float)
    theta = np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0))
    skew = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if theta == 0.0:
        return 0.5 * skew
    return theta / (2.0 * np.sin(theta)) * skew


def draw_unit_square(ax: Axes, A: ArrayLike, color: str = "#0072B2", label: str | None = None,
                     grid: int = 5) -> Axes:
    """Draw the image ``A · square`` of the unit square ``[-1/2, 1/2]²`` with a grid.

    The original square is drawn dashed grey for reference; the image in
    ``color`` with ``grid − 2`` inner grid lines each way and a thick "hand"
    from the centre to the middle of the right edge (it shows the rotation).

    Parameters
    ----------
    ax : matplotlib Axes
    A : array, shape (2, 2) or (3, 3)
        A linear map of the plane (SL(2), SO(2)) or a homogeneous SE(2) matrix.
    color : str
    label : str, optional
        Legend entry of the outline.
    grid : int
        Grid lines per direction, edges included.

    Returns
    -------
    matplotlib Axes
        ``ax``; the first line added is the reference square, the second the
        image outline (its data are ``SQUARE @ A[:2, :2].T``).
    """
    A = np.asarray(A, dtype=float)
    if A.shape == (2, 2):                      # a linear map: act() takes homogeneous 3×3
        A = np.block([[A, np.zeros((2, 1))], [np.zeros((1, 2)), np.ones((1, 1))]])
    ax.plot(SQUARE[:, 0], SQUARE[:, 1], color="0.6", lw=0.9, ls="--")
    out = act(A, SQUARE)
    ax.plot(out[:, 0], out[:, 1], color=color, lw=1.8, label=label)
    for u in np.linspace(-0.5, 0.5, grid)[1:-1]:
        for seg in (np.array([[u, -0.5], [u, 0.5]]), np.array([[-0.5, u], [0.5, u]])):
            s = act(A, seg)
            ax.plot(s[:, 0], s[:, 1], color=color, lw=0.5, alpha=0.6)
    h = act(A, HAND)
    ax.plot(h[:, 0], h[:, 1], color="#D55E00", lw=2.6, solid_capstyle="round")
    ax.set_aspect("equal")
    return ax


def plot_iwasawa_factors(q: ArrayLike, lim: float = 1.6) -> Figure:
    """What the Iwasawa coordinates ``(θ, a, b)`` of SL(2) do to the unit square.

    ``A = K(θ) D(a) N(b)`` (eqs. 14–16) acts on the square right to left, so
    the panels show the shear ``N``, then the stretch ``D N``, then the
    rotation ``K D N = A``. Every image has area 1 (det = 1).

    Parameters
    ----------
    q : array, shape (3,)
        ``(θ rad, a log-stretch, b shear)``.
    lim : float
        Half-width of each panel, plane units.

    Returns
    -------
    matplotlib Figure
        Three axes, titled by the factor shown.
    """
    th, a, b = np.asarray(q, dtype=float)
    N = np.array([[1.0, b], [0.0, 1.0]])
    D = np.diag([np.exp(a), np.exp(-a)])
    K = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    fig, axes = _row_of_panels(3)
    steps = [(N, f"N: shear b = {b:g}"), (D @ N, f"D N: stretch a = {a:g} (×e^±a)"),
             (K @ D @ N, f"K D N = A: rotate θ = {th:g} rad")]
    for ax, (M, title) in zip(axes, steps, strict=True):
        draw_unit_square(ax, M)
        ax.set_title(title, fontsize=10)
        ax.set_xlim(-lim, lim)
        ax.set_ylim(-lim, lim)
        ax.set_xlabel("x (plane units)")
    axes[0].set_ylabel("y (plane units)")
    return fig


def _row_of_panels(n: int) -> tuple[Figure, np.ndarray]:
    """A row of ``n`` square panels (a new figure, constrained layout)."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, n, figsize=(3.4 * n, 3.6), layout="constrained")
    return fig, np.atleast_1d(axes)


def polyline_length(group: LieGroup, xs: ArrayLike) -> float:
    """Length of the curve through the samples ``xs``: ``Σ_k group.distance(x_k, x_{k+1})``.

    For densely sampled curves this approximates the curve's length in the
    group's left-invariant metric (each short step is nearly a geodesic), so
    it can measure the length of *any* curve, e.g. the paper's subgroup curve
    and the Riemannian geodesic of SL(2) in notebook 02.

    Parameters
    ----------
    group : LieGroup
    xs : array, shape (m,) + group.shape
        Samples along the curve, in order, m ≥ 2.

    Returns
    -------
    float
        In the units of ``group.distance``.
    """
    xs = np.asarray(xs, dtype=float)
    if len(xs) < 2:
        raise ValueError(f"polyline_length needs at least 2 samples, got {len(xs)}")
    return float(np.sum(group.distance(xs[:-1], xs[1:])))
