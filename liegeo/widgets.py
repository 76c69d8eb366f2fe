"""Notebook widgets: step through a Nelder–Mead run, predict its next step.

:class:`SimplexPlayer` shows one iteration of a run at a time with the
views of :mod:`liegeo.viz`. There is exactly one figure; stepping changes
the data of its artists and redraws it (no flicker, no pile of figures):

* with ``%matplotlib widget`` (ipympl) the figure's own canvas widget is
  shown and redrawn with ``draw_idle``;
* otherwise (the inline backend, or no kernel at all) the figure is not
  registered with pyplot and is rendered to PNG into an ``Image`` widget
  whenever the iteration changes.

Everything is driven from the kernel (``widgets.link``, ``observe``,
``on_click``), so the widgets also work, and are tested, without a browser.

**A still picture for a page without a kernel.** Every widget here is a
:class:`StillPicture`: the output it leaves in the notebook carries, beside the
widget view, an ``image/png`` of what it shows — the current frame of a player, a
strip of the key frames of a registration, the values of a prediction exercise. A
live JupyterLab shows the widget (its renderer outranks a PNG); a page rendered from
the executed notebook without the widget state (nbconvert, nbviewer, a PDF, a site)
falls back to the picture.
"""

from __future__ import annotations

import base64
import functools
import html
import io
import re
import textwrap
from collections.abc import Callable
from typing import Any

import ipywidgets as widgets
import matplotlib
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from liegeo.image import as_image
from liegeo.viz import checkerboard, color_blend, simplex_view, view_class
from liegeo.viz.registration_plots import image_extent, label_image_axes
from liegeo.viz.style import OKABE_ITO, OPERATION_COLORS, OPERATION_LABELS
from liegeo.warp import warp

#: Resolution of the PNG shown when ipympl is not active.
PNG_DPI = 90

#: Characters per line of a still picture's caption (the label, wrapped): about the width
#: of a 12-inch frame at 9 pt.
CAPTION_WIDTH = 120


def plain_text(markup: str) -> str:
    """The text of a label's HTML: line breaks kept, tags dropped, entities decoded."""
    text = re.sub(r"<br\s*/?>|</?pre>", "\n", markup)
    return html.unescape(re.sub(r"<[^>]+>", "", text)).strip()


def figure_png(figure: Figure, dpi: float | str = "figure") -> bytes:
    """``figure`` rendered to PNG bytes (whatever its canvas: Agg or ipympl)."""
    buf = io.BytesIO()
    figure.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()


def frame_strip(frames: list[bytes], captions: list[str]) -> bytes:
    """Frames (PNG bytes) stacked top to bottom, each under its caption, as one PNG.

    Parameters
    ----------
    frames : list of bytes
        PNG images, drawn at their own resolution (:data:`PNG_DPI`).
    captions : list of str
        One per frame, wrapped to :data:`CAPTION_WIDTH` characters.
    """
    import matplotlib.image as mpimg

    images = [mpimg.imread(io.BytesIO(f), format="png") for f in frames]
    wrapped = [textwrap.fill(c, CAPTION_WIDTH) for c in captions]
    width = max(im.shape[1] for im in images) / PNG_DPI
    heights = [im.shape[0] / PNG_DPI + 0.2 * (w.count("\n") + 1) + 0.1
               for im, w in zip(images, wrapped, strict=True)]
    fig = Figure(figsize=(width, sum(heights)), dpi=PNG_DPI, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(len(images), 1, gridspec_kw={"height_ratios": heights}, squeeze=False)
    for ax, im, caption in zip(axes[:, 0], images, wrapped, strict=True):
        ax.imshow(im, interpolation="none")
        ax.set_axis_off()
        ax.set_title(caption, fontsize=9, loc="left")
    return figure_png(fig)


class StillPicture:
    """Mixin for a widget whose notebook output also carries a still PNG.

    The widget's MIME bundle gets an ``image/png`` entry from :meth:`still_png`,
    computed when the widget is displayed; see the module docstring for who shows
    which. Subclasses implement :meth:`still_png`.
    """

    def still_png(self) -> bytes:
        """The picture (PNG bytes) a reader without a kernel sees."""
        raise NotImplementedError

    def _repr_mimebundle_(self, **kwargs: Any) -> Any:
        return _add_png(super()._repr_mimebundle_(**kwargs), self.still_png())


def _add_png(bundle: Any, png: bytes) -> Any:
    """A widget's MIME bundle (a dict, or a ``(data, metadata)`` pair) with ``png`` added."""
    if bundle is None:
        return None
    data = bundle[0] if isinstance(bundle, tuple) else bundle
    data = dict(data, **{"image/png": base64.b64encode(png).decode("ascii")})
    return (data, *bundle[1:]) if isinstance(bundle, tuple) else data


def with_still(widget: Any, png: bytes) -> Any:
    """``widget`` (made elsewhere: pyvista's trame viewer) with ``png`` added to its MIME bundle.

    The same fallback as :class:`StillPicture` for a widget whose class liegeo does not own.
    """
    original = widget._repr_mimebundle_

    def bundle(**kwargs: Any) -> Any:
        return _add_png(original(**kwargs), png)

    widget._repr_mimebundle_ = bundle
    return widget


class StillBox(StillPicture, widgets.VBox):
    """A ``VBox`` whose still picture is drawn by a callable.

    Parameters
    ----------
    children : list of Widget
    still : callable
        ``still() -> bytes``: the PNG, drawn for the widgets' current values.
    """

    def __init__(self, children: list, still: Callable[[], bytes]):
        self._still = still
        super().__init__(children)

    def still_png(self) -> bytes:
        return self._still()


def ipympl_active() -> bool:
    """True when matplotlib's backend is ipympl (``%matplotlib widget``)."""
    backend = matplotlib.get_backend().lower()
    return "ipympl" in backend or backend == "widget"


def html_text(text: str) -> str:
    """``text`` made safe for an HTML widget while staying readable as the source.

    Only ``&`` and a ``<`` that could start a tag are escaped; the decision
    texts of the optimiser write their inequalities as ``a < b`` with spaces,
    which HTML shows as written, so they stay verbatim substrings.
    """
    return re.sub(r"<(?=\S)", "&lt;", text.replace("&", "&amp;"))


class FigureWidget(widgets.Box):
    """One matplotlib figure shown in a widget, redrawn in place by :meth:`redraw`.

    Parameters
    ----------
    figsize : (float, float)
        Inches.

    Attributes
    ----------
    figure : Figure
    """

    def __init__(self, figsize: tuple[float, float]):
        if ipympl_active():
            import matplotlib.pyplot as plt

            with plt.ioff():
                self.figure = plt.figure(figsize=figsize, layout="constrained")
            canvas = self.figure.canvas
            canvas.header_visible = False
            canvas.toolbar_position = "right"
            self._image = None
            super().__init__([canvas])
        else:
            self.figure = Figure(figsize=figsize, dpi=PNG_DPI, layout="constrained")
            FigureCanvasAgg(self.figure)
            self._image = widgets.Image(format="png")
            super().__init__([self._image])

    def freeze_layout(self) -> None:
        """Lay the figure out once (constrained layout) and keep that layout.

        Stepping then moves no axes (no jitter as tick labels change), and a
        zoomed axis with long tick labels cannot make the layout collapse.
        """
        engine = self.figure.get_layout_engine()
        if engine is not None:
            engine.execute(self.figure)
            self.figure.set_layout_engine("none")

    def redraw(self) -> None:
        """Redraw the figure after its artists changed."""
        if self._image is None:
            self.figure.canvas.draw_idle()
        else:
            buf = io.BytesIO()
            self.figure.savefig(buf, format="png", dpi="figure")
            self._image.value = buf.getvalue()


class _IterationPlayer(StillPicture, widgets.VBox):
    """Play / step back / step forward / slider over iterations, a label and one figure.

    Subclasses draw iteration ``i`` in :meth:`_show` and describe it in
    :meth:`describe`; this class keeps the controls and the redraw. Its still
    picture is the frames of :meth:`still_iterations`, each under its label.
    """

    def __init__(self, n_iterations: int, figsize: tuple[float, float], interval: int):
        last = n_iterations - 1
        self.canvas = FigureWidget(figsize)
        self.figure = self.canvas.figure
        self.slider = widgets.IntSlider(value=0, min=0, max=last, description="iteration",
                                        continuous_update=False,
                                        layout=widgets.Layout(width="45%"))
        self.play = widgets.Play(value=0, min=0, max=last, interval=interval,
                                 description="play")
        self.link = widgets.link((self.play, "value"), (self.slider, "value"))
        self.back_button = widgets.Button(description="step back", icon="step-backward",
                                          tooltip="previous iteration")
        self.step_button = widgets.Button(description="step forward", icon="step-forward",
                                          tooltip="next iteration")
        self.back_button.on_click(lambda _: self.go(self.slider.value - 1))
        self.step_button.on_click(lambda _: self.go(self.slider.value + 1))
        self.label = widgets.HTML(layout=widgets.Layout(width="100%"))
        self.slider.observe(self._on_slider, names="value")
        controls = widgets.HBox([self.play, self.back_button, self.step_button, self.slider])
        super().__init__([self.canvas, self.label, controls])

    def go(self, iteration: int) -> None:
        """Show ``iteration`` (clipped to the run)."""
        self.slider.value = int(np.clip(iteration, self.slider.min, self.slider.max))

    def _on_slider(self, change: dict) -> None:
        self._update()

    def _update(self) -> None:
        i = self.slider.value
        self._show(i)
        self.label.value = self.describe(i)
        self.canvas.redraw()

    def _start(self) -> None:
        """Draw iteration 0 and fix the layout (called once the subclass built its artists)."""
        self._show(0)
        self.canvas.freeze_layout()
        self._update()

    def _show(self, i: int) -> None:
        raise NotImplementedError

    def describe(self, i: int) -> str:
        """HTML of the label for iteration ``i``."""
        raise NotImplementedError

    def still_iterations(self) -> list[int]:
        """The iterations of the still picture: the one shown."""
        return [self.slider.value]

    def caption(self, i: int) -> str:
        """The still picture's caption of iteration ``i``: the label as plain text."""
        return plain_text(self.describe(i))

    def still_png(self) -> bytes:
        """The frames of :meth:`still_iterations`, top to bottom, each under its caption."""
        shown = self.slider.value
        frames = []
        for i in self.still_iterations():
            self._show(i)
            frames.append(figure_png(self.figure))
        self._show(shown)
        return frame_strip(frames, [self.caption(i) for i in self.still_iterations()])


class SimplexPlayer(_IterationPlayer):
    """Step through a Nelder–Mead run, one iteration at a time, with the reason for each step.

    Works for runs on ``Rn(2)``, ``SO2``, ``SE2``, ``SL2``, ``SO3`` and ``SE3``
    (the views of :mod:`liegeo.viz`), geometric or in local coordinates.

    Parameters
    ----------
    result : NelderMeadResult
        A run with a non-empty history.
    f : callable, optional
        The objective (R² only: its contours are drawn).
    interval : int
        Milliseconds between frames of the Play button.

    Attributes
    ----------
    slider : IntSlider
        The iteration shown (0-based); set ``value`` to jump.
    play : Play
        Animates the slider (linked to it in the kernel).
    step_button, back_button : Button
        One iteration forward / back.
    label : HTML
        The iteration, its operation and the inequality that decided it
        (the record's ``decision`` text with the numbers).
    figure : Figure
        The one figure, whose artists are updated at each step.
    view : liegeo.viz.SimplexView

    Examples
    --------
    >>> result = nelder_mead(f, x0, SL2())      # doctest: +SKIP
    >>> SimplexPlayer(result)                   # doctest: +SKIP
    """

    def __init__(self, result: Any, f: Callable[[np.ndarray], float] | None = None,
                 interval: int = 900):
        if not result.history:
            raise ValueError("SimplexPlayer needs a result with a non-empty history "
                             f"(nit={result.nit}, message={result.message!r})")
        self.result = result
        super().__init__(len(result.history), view_class(result.group).figsize, interval)
        self.view = simplex_view(result, f=f, fig=self.figure)
        self._start()

    def _show(self, i: int) -> None:
        self.view.show(i)

    def describe(self, i: int) -> str:
        """HTML of the label: iteration, operation (in its colour) and the decision."""
        record = self.result.history[i]
        op = record.operation
        return (f"<b>Iteration {record.iteration} (of 0–{len(self.result.history) - 1}): "
                f"<span style='color:{OPERATION_COLORS[op]}'>{OPERATION_LABELS[op]}</span></b>"
                f" (simplex diameter after: {record.diameter:.3g})<br>"
                f"Why: {html_text(record.decision)}")


def transforms_per_iteration(result: Any) -> list[np.ndarray]:
    """The whole fixed→moving matrix (mm) after every iteration of a registration.

    For each :class:`~liegeo.registration.Run` of ``result.runs`` (in order), the running stage
    takes its best vertex after the iteration and every other stage its
    latest answer (the identity before its first run), multiplied in the
    order of ``result.groups`` — as :func:`liegeo.register` composes them — after the
    reordering of the moving image's axes (``result.reorder``, when the search made one).

    Parameters
    ----------
    result : RegistrationResult

    Returns
    -------
    list of ndarray ``(d+1, d+1)``, one per entry of ``result.history``
    """
    d = len(result.matrix) - 1
    current = [np.eye(d + 1) for _ in result.groups]
    out = []
    # the search's moving axes → the moving image's own (RegistrationResult.reorder)
    own = np.eye(d + 1) if getattr(result, "reorder", None) is None else result.reorder
    for run in result.runs:
        for record in run.result.history:
            mats = [own, *current]
            mats[1 + run.stage] = result.to_mm(record.simplex[0], run.stage)
            out.append(functools.reduce(np.matmul, mats))
        current[run.stage] = result.to_mm(run.result.x, run.stage)
    return out


class RegistrationExplorer(_IterationPlayer):
    """Slide through a registration: the moving image over the fixed one, the MI curve.

    Left: colour blend (fixed magenta, registered moving green; grey where
    they agree); middle: checkerboard of the two; right: MI of the best
    vertex per iteration with a marker at the shown one (dashed lines
    separate the Nelder–Mead runs: stages and pyramid levels). The label shows
    the stage and the whole fixed→moving matrix (mm) at that iteration.

    Parameters
    ----------
    result : RegistrationResult
        From :func:`liegeo.register`.
    fixed, moving : Image or array
        The images that were registered (volumes are shown by their middle
        slice along the last axis).
    interval : int
        Milliseconds between frames of the Play button.
    spacing : float or sequence of float, optional
        Voxel size (mm) of plain-array images — the one given to
        :func:`liegeo.register`, since the matrices are in mm.

    Attributes
    ----------
    slider, play, step_button, back_button, label, figure
        As in :class:`SimplexPlayer`.
    matrices : list of ndarray
        The transform after each iteration (:func:`transforms_per_iteration`).
    """

    def __init__(self, result: Any, fixed: Any, moving: Any, interval: int = 300,
                 spacing: float | tuple[float, ...] | None = None):
        if not result.history:
            raise ValueError("RegistrationExplorer needs a result with a non-empty history")
        fixed, moving = as_image(fixed, spacing, "fixed"), as_image(moving, spacing, "moving")
        if fixed.ndim != len(result.matrix) - 1:
            raise ValueError(f"the result maps {len(result.matrix) - 1}-D images but the fixed "
                             f"image is {fixed.ndim}-D")
        self.result, self.fixed, self.moving = result, fixed, moving
        self.matrices = transforms_per_iteration(result)
        self.stages = [f"{run.group} (downsampled ×{run.factor})"
                       for run in result.runs for _ in range(run.nit)]
        super().__init__(len(result.history), (13.0, 4.6), interval)
        ax_blend, ax_board, ax_mi = self.figure.subplots(
            1, 3, gridspec_kw={"width_ratios": [1, 1, 1.25]})
        warped = self._warped(0)
        extent = image_extent(fixed)
        self.blend = ax_blend.imshow(color_blend(fixed, warped), extent=extent)
        label_image_axes(ax_blend, fixed, "fixed (magenta) and moving (green)")
        self.board = ax_board.imshow(checkerboard(fixed, warped), cmap="gray", extent=extent)
        label_image_axes(ax_board, fixed, "checkerboard fixed / moving")
        it = np.arange(len(result.mi))
        ax_mi.plot(it, result.mi, color=OKABE_ITO["blue"], lw=1.5, label="MI of the best vertex")
        for k in result.boundaries():
            ax_mi.axvline(k - 0.5, color=OKABE_ITO["grey"], lw=0.8, ls="--")
        (self.marker,) = ax_mi.plot([0], [result.mi[0]], "o", ms=9, color=OKABE_ITO["vermillion"],
                                    label="shown iteration")
        ax_mi.set_xlabel("iteration (all runs in order)")
        ax_mi.set_ylabel("mutual information (nats)")
        ax_mi.set_title("MI per iteration (dashed: next run)", fontsize=10)
        ax_mi.grid(True, lw=0.4, alpha=0.5)
        ax_mi.legend(fontsize=8, loc="best")      # re-placed at each draw: the marker moves
        self._start()

    def _warped(self, i: int) -> Any:
        warped, _ = warp(self.moving, self.matrices[i], order=1, reference=self.fixed)
        return warped

    def _show(self, i: int) -> None:
        warped = self._warped(i)
        self.blend.set_data(color_blend(self.fixed, warped))
        self.board.set_data(checkerboard(self.fixed, warped))
        self.marker.set_data([i], [self.result.mi[i]])

    def still_iterations(self) -> list[int]:
        """Start, halfway and end of the registration (the shown one if it is another)."""
        last = self.slider.max
        return sorted({0, last // 2, last, self.slider.value})

    def caption(self, i: int) -> str:
        """Iteration, stage and MI (the matrix is left to the live label)."""
        return (f"Iteration {i} (of 0–{self.slider.max}), stage {self.stages[i]}: "
                f"MI = {self.result.mi[i]:.4f} nats")

    def describe(self, i: int) -> str:
        """HTML of the label: iteration, stage, MI and the matrix."""
        rows = "\n".join("  ".join(f"{v:9.4f}" for v in row) for row in self.matrices[i])
        return (f"<b>Iteration {i} (of 0–{len(self.result.history) - 1})</b>, stage "
                f"{self.stages[i]}: MI = {self.result.mi[i]:.4f} nats. "
                f"Fixed→moving matrix (mm):<pre>{rows}</pre>")


#: The four possible moves once f(x_r) is known (MATH.md §3, steps 2–4).
NEXT_MOVES = {
    "reflect": "accept the reflection x_r",
    "expand": "try the expansion x_e",
    "contract_outside": "try the outside contraction x_oc",
    "contract_inside": "try the inside contraction x_ic",
}


def move_after_reflection(record: Any) -> str:
    """What the iteration did once it knew f(x_r): a key of :data:`NEXT_MOVES`.

    It is the name of the second trial point if there is one (expansion or a
    contraction was tried), else ``"reflect"`` (the reflection was accepted).
    """
    trials = record.trials
    if not trials or trials[0].name != "reflect":
        raise ValueError(f"iteration {record.iteration} does not start with a reflection")
    return trials[1].name if len(trials) > 1 else "reflect"


class PredictStep(StillPicture, widgets.VBox):
    """Exercise: given f at the vertices and at x_r, predict the algorithm's next move.

    The student sees the ordered function values f(x_1) ≤ … ≤ f(x_{n+1}) and
    the value at the reflected point, chooses one of the four moves of
    :data:`NEXT_MOVES`, and presses "check": the answer says right or wrong,
    quotes the deciding inequality and names the operation the iteration
    finally did. With ``stage="final"`` the question also gives f at the
    second trial point (the expansion or contraction tried) and asks which of
    the five operations the iteration did in the end — the only way to ask
    for a shrink. The "Why:" line stays hidden until "check" is pressed.

    Parameters
    ----------
    record : IterationRecord
        The iteration to predict.
    stage : {"next", "final"}
        Ask for the move after the reflection, or for the operation done.

    Attributes
    ----------
    choice : Dropdown
        The student's answer.
    check_button : Button
    answer : HTML
        Empty until "check" is pressed.

    The still picture puts the question's values on one axis (no answer in it).
    """

    def __init__(self, record: Any, stage: str = "next"):
        if stage not in ("next", "final"):
            raise ValueError(f"stage must be 'next' or 'final', got {stage!r}")
        self.record, self.stage = record, stage
        self.correct = move_after_reflection(record) if stage == "next" else record.operation
        fv = ", ".join(f"f(x<sub>{i + 1}</sub>) = {v:.4g}"
                       for i, v in enumerate(record.fvals_before))
        ask = "What does the algorithm do next?"
        moves = NEXT_MOVES
        if stage == "final":
            second = record.trials[1] if len(record.trials) > 1 else None
            ask = ((f"It then tried the {OPERATION_LABELS[second.name]}: f = {second.f:.4g}. "
                    if second is not None else "It tried nothing else. ")
                   + "Which operation did the iteration do in the end?")
            moves = OPERATION_LABELS
        self.question = widgets.HTML(
            f"<b>Iteration {record.iteration}.</b> Ordered vertices: {fv}.<br>"
            f"The reflected point has f(x<sub>r</sub>) = {record.trials[0].f:.4g}. {ask}")
        self.choice = widgets.Dropdown(options=[(text, key) for key, text in moves.items()],
                                       description="next move", style={"description_width":
                                                                       "initial"})
        self.check_button = widgets.Button(description="check", icon="check")
        self.answer = widgets.HTML("")
        self.check_button.on_click(self._check)
        super().__init__([self.question, widgets.HBox([self.choice, self.check_button]),
                          self.answer])

    def _check(self, _: Any) -> None:
        verdict = "Right" if self.choice.value == self.correct else "Not quite"
        did = (NEXT_MOVES if self.stage == "next" else OPERATION_LABELS)[self.correct]
        self.answer.value = (f"<b>{verdict}:</b> it does <i>{did}</i>. "
                             f"Why: {html_text(self.record.decision)}.<br>"
                             f"In the end this iteration was a "
                             f"<b>{OPERATION_LABELS[self.record.operation]}</b>.")

    def still_png(self) -> bytes:
        """The question's function values on one axis: what a reader without a kernel needs."""
        from liegeo.viz.records import plot_decision_values

        second = self.record.trials[1] if self.stage == "final" and len(self.record.trials) > 1 \
            else None
        fig = plot_decision_values(self.record.fvals_before, self.record.trials[0].f, second)
        fig.suptitle(plain_text(self.question.value.split("<br>")[0]) + " "
                     + ("Which operation did it do in the end?" if self.stage == "final"
                        else "What does the algorithm do next?"), fontsize=9)
        return figure_png(fig)
