"""Helpers for notebook 00 (start here): the setup check and the pictures of the Lie-group primer.

Everything here is for teaching; the library's numerics live in :mod:`liegeo.groups`.

* :func:`versions` — the versions a lecturer asks for when something does not run.
* :func:`angle_slider` — an ipywidgets slider that shows the rotation exp(θ) as a matrix.
* :func:`plot_circle_primer` — SO(2) as the unit circle: its Lie algebra is the tangent
  line at the identity, ``exp`` wraps the line onto the circle, ``log`` unwraps it.
* :func:`plot_mean_leaves_the_group` — averaging two rotations as matrices leaves the
  group; projecting back gives the extrinsic mean (what the geometric Nelder–Mead does).
"""

from __future__ import annotations

import importlib.metadata
import platform

import numpy as np
from matplotlib.figure import Figure

__all__ = ["angle_slider", "plot_circle_primer", "plot_mean_leaves_the_group", "plot_rotation",
           "versions"]

#: Distributions whose versions the setup check reports (import name → distribution).
PACKAGES = {"liegeo": "liegeo", "numpy": "numpy", "scipy": "scipy", "matplotlib": "matplotlib",
            "ipywidgets": "ipywidgets", "pyvista": "pyvista", "vtk": "vtk",
            "jupyterlab": "jupyterlab", "trame": "trame"}


def versions() -> dict[str, str]:
    """Python's version and the installed version of each package of :data:`PACKAGES`.

    Returns
    -------
    dict name → version string
        ``"not installed"`` for a missing distribution (the check then says so
        instead of raising).
    """
    found = {"python": platform.python_version()}
    for name, dist in PACKAGES.items():
        try:
            found[name] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            found[name] = "not installed"
    return found


def _rotation_html(theta: float) -> str:
    c, s = np.cos(theta), np.sin(theta)
    return (f"θ = {theta:+.2f} rad: exp(θ) = [[{c:+.3f}, {-s:+.3f}], [{s:+.3f}, {c:+.3f}]],"
            f" det = {c * c + s * s:.3f}")


def angle_slider(theta: float = 0.5):
    """A slider for an angle θ and a line of text showing the rotation matrix exp(θ) of SO(2).

    Moving the slider (or setting ``box.children[0].value``) rewrites the text
    at once, in the kernel: the text is the widget's ``value``, so a test can
    read it without a browser.

    Parameters
    ----------
    theta : float
        Start angle, radians, within [−π, π].

    Returns
    -------
    liegeo.widgets.StillBox
        A ``VBox`` with ``children = (FloatSlider, HTML)``; its still picture (for a page
        without a kernel) is :func:`plot_rotation` at the slider's angle.
    """
    import ipywidgets as widgets

    from liegeo.widgets import StillBox, figure_png

    slider = widgets.FloatSlider(value=theta, min=-np.pi, max=np.pi, step=0.05,
                                 description="θ (rad)", continuous_update=True)
    text = widgets.HTML(_rotation_html(theta))
    slider.observe(lambda change: setattr(text, "value", _rotation_html(change["new"])),
                   names="value")
    return StillBox([slider, text], still=lambda: figure_png(plot_rotation(slider.value)))


def plot_rotation(theta: float) -> Figure:
    """The rotation exp(θ) of SO(2): the unit square and its image, and the matrix as text.

    Parameters
    ----------
    theta : float
        Angle, radians.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    fig = Figure(figsize=(6.0, 3.0), dpi=90, layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    c, s = np.cos(theta), np.sin(theta)
    square = np.array([[0, 1, 1, 0, 0], [0, 0, 1, 1, 0]], dtype=float)
    turned = np.array([[c, -s], [s, c]]) @ square
    ax.plot(*square, color="0.6", lw=1.5, ls="--", label="unit square")
    ax.plot(*turned, color="#0072B2", lw=2, label=f"turned by θ = {theta:+.2f} rad")
    ax.plot([0, c], [0, s], color="#D55E00", lw=2.5, label="first column (cos θ, sin θ)")
    ax.set(aspect="equal", xlim=(-1.6, 1.6), ylim=(-1.6, 1.6), title=_rotation_html(theta))
    ax.title.set_fontsize(8)
    ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.02, 0.5))
    return fig


def plot_circle_primer(thetas=(0.6, 1.6, 2.8, 4.2)) -> Figure:
    """SO(2) drawn as the unit circle, its Lie algebra as the tangent line at the identity.

    A rotation by θ is drawn as the point (cos θ, sin θ) (the first column of
    its matrix); the identity is (1, 0). The Lie algebra so(2) is the tangent
    line x = 1, a velocity θ drawn at (1, θ). ``exp`` rolls the line onto the
    circle without stretching it (arc length = θ); ``log`` unrolls it, but only
    onto (−π, π]: an angle beyond π comes back as θ − 2π.

    Parameters
    ----------
    thetas : sequence of float
        Velocities to map, radians.

    Returns
    -------
    matplotlib Figure
        One axes; each θ is a coloured pair: its point on the line and exp(θ) on
        the circle, joined by a dotted arc.
    """
    fig = Figure(figsize=(7.2, 4.6), layout="constrained")
    ax = fig.subplots()
    u = np.linspace(0.0, 2 * np.pi, 200)
    ax.plot(np.cos(u), np.sin(u), color="0.3", lw=2, label="the group SO(2): unit circle")
    ax.plot([1.0, 1.0], [-4.5, 4.5], color="#0072B2", lw=2,
            label="its Lie algebra so(2): tangent line at I")
    ax.plot(1.0, 0.0, "ko", ms=7)
    ax.annotate("identity I", (1.0, 0.0), xytext=(1.15, -0.35))
    colours = ("#E69F00", "#009E73", "#CC79A7", "#D55E00")
    for k, th in enumerate(thetas):
        col = colours[k % len(colours)]
        arc = np.linspace(0.0, th, 60)
        ax.plot(1.0, th, "s", color=col, ms=7)
        ax.plot(np.cos(arc), np.sin(arc), ":", color=col, lw=1.5)
        ax.plot(np.cos(th), np.sin(th), "o", color=col, ms=8)
        back = np.angle(np.exp(1j * th))
        ax.annotate(f"θ = {th:g} → exp → log = {back:.2f}", (1.0, th), xytext=(1.25, th - 0.1),
                    color=col, fontsize=9)
    ax.set(xlim=(-1.6, 4.6), ylim=(-1.6, 4.6), aspect="equal", xlabel="cos θ",
           ylabel="sin θ   (and θ on the tangent line)",
           title="exp rolls the line onto the circle; log unrolls it onto (−π, π]")
    ax.legend(loc="lower right", fontsize=8)
    return fig


def plot_mean_leaves_the_group(theta1: float = 0.3, theta2: float = 2.3) -> Figure:
    """Two rotations, their average as matrices (inside the circle) and its projection.

    ``(R₁ + R₂)/2`` is not a rotation: its first column lies inside the unit
    circle, at the chord's midpoint. Projecting it back (the nearest
    rotation, here simply normalising that column) gives the extrinsic mean,
    which for two rotations is the midpoint of the shorter arc — the point the
    geodesic reaches at t = ½.

    Parameters
    ----------
    theta1, theta2 : float
        The two angles, radians, less than π apart.

    Returns
    -------
    matplotlib Figure
    """
    fig = Figure(figsize=(5.2, 4.6), layout="constrained")
    ax = fig.subplots()
    u = np.linspace(0.0, 2 * np.pi, 200)
    ax.plot(np.cos(u), np.sin(u), color="0.3", lw=2)
    p1, p2 = (np.array([np.cos(t), np.sin(t)]) for t in (theta1, theta2))
    mid = (p1 + p2) / 2
    proj = mid / np.linalg.norm(mid)
    arc = np.linspace(theta1, theta2, 60)
    ax.plot(np.cos(arc), np.sin(arc), color="#009E73", lw=3, label="geodesic: the arc")
    ax.plot(*np.stack([p1, p2]).T, "--", color="0.5", label="straight line: leaves the group")
    ax.plot(*np.stack([p1, p2]).T, "ko", ms=7)
    ax.plot(*mid, "x", color="#D55E00", ms=10, mew=2, label="(R₁ + R₂)/2: not a rotation")
    ax.plot(*proj, "o", color="#0072B2", ms=9, label="projected back: the extrinsic mean")
    ax.annotate("", proj, mid, arrowprops={"arrowstyle": "->", "color": "#0072B2"})
    for p, name in ((p1, "R₁"), (p2, "R₂")):
        ax.annotate(name, p, xytext=1.12 * p - [0.05, 0.0])
    ax.set(xlim=(-1.4, 1.4), ylim=(-1.4, 1.4), aspect="equal", xlabel="cos θ", ylabel="sin θ",
           title="Averages leave the group; project them back")
    ax.legend(loc="lower left", fontsize=8)
    return fig
