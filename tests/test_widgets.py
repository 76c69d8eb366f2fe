"""liegeo.widgets driven headlessly, as a student would: slider, buttons, play.

``button.click()`` fires ``on_click`` synchronously and setting ``slider.value``
fires the observers (PRACTICE.md), so every check reads widget state and the
data of the figure's artists. The runs come from tests/helpers.py; the drawn
positions are checked against the same independent references.
"""

import pathlib
import subprocess
import sys
import textwrap

import matplotlib.pyplot as plt
import matplotlib.text
import numpy as np
import pytest
from helpers import (
    GROUPS,
    assert_not_blank,
    assert_not_clipped,
    finite_rows,
    make_registration,
    make_run,
    reference_coords,
)

from liegeo import SE2
from liegeo.viz import first_record
from liegeo.widgets import (
    NEXT_MOVES,
    PredictStep,
    RegistrationExplorer,
    SimplexPlayer,
    html_text,
    move_after_reflection,
    transforms_per_iteration,
)


def drawn_vertices(player):
    return finite_rows(player.view.layer.vertices.data())


def shown_pixels(player):
    """RGB pixels in [0, 1] of the PNG the widget shows (the figure as last redrawn)."""
    import io

    import matplotlib.image

    return matplotlib.image.imread(io.BytesIO(player.canvas._image.value), format="png")[..., :3]


@pytest.mark.parametrize("name", GROUPS)
def test_player_steps_change_label_and_figure_without_new_figures(name):
    result, f = make_run(name)
    figures = plt.get_fignums()
    player = SimplexPlayer(result, f=f)
    assert player.slider.min == 0 and player.slider.max == len(result.history) - 1
    history = result.history

    def check_shows(i):
        assert player.slider.value == i
        assert history[i].decision in player.label.value
        assert f"Iteration {i} (of 0–{len(history) - 1})" in player.label.value
        # 1e-9: independent references (QR, scipy Rotation) on the same matrices
        np.testing.assert_allclose(drawn_vertices(player),
                                   reference_coords(name, history[i].simplex_before), atol=1e-9)

    check_shows(0)
    png0 = player.canvas._image.value
    player.step_button.click()
    check_shows(1)
    assert player.canvas._image.value != png0, "the picture must be re-rendered"
    player.step_button.click()
    check_shows(2)
    player.back_button.click()
    check_shows(1)
    player.slider.value = len(history) - 1
    check_shows(len(history) - 1)
    # the layout is frozen at iteration 0: the last one must still fit and show something
    assert_not_blank(shown_pixels(player))
    assert_not_clipped(player.figure)
    player.step_button.click()                      # past the end: stays on the last one
    check_shows(len(history) - 1)
    player.slider.value = 0
    player.back_button.click()                      # before the start: stays on 0
    check_shows(0)
    player.play.value = 3                           # the Play widget drives the slider
    check_shows(3)
    assert plt.get_fignums() == figures, "stepping must not create figures"


def test_player_label_differs_between_iterations_with_different_operations():
    result, f = make_run("SL2")
    player = SimplexPlayer(result, f=f)
    i = first_record(result, "shrink").iteration
    j = first_record(result, "expand").iteration
    player.slider.value = i
    shrink_label = player.label.value
    trial_artist = player.view.layer.trials["shrink"]
    assert len(finite_rows(trial_artist.data())) == 3      # n = 3 shrunk vertices on SL(2)
    player.slider.value = j
    assert player.label.value != shrink_label
    assert "expansion" in player.label.value and "shrink" in shrink_label
    assert len(finite_rows(trial_artist.data())) == 0       # no shrink points drawn any more


def test_player_works_in_chart_mode():
    result, f = make_run("SO3", chart="euler-zyx")
    assert result.chart == "euler-zyx"
    player = SimplexPlayer(result, f=f)
    player.step_button.click()
    assert "local coordinates (euler-zyx)" in player.figure._suptitle.get_text()
    np.testing.assert_allclose(drawn_vertices(player),
                               reference_coords("SO3", result.history[1].simplex_before),
                               atol=1e-9)   # independent reference, as above


def test_player_refuses_an_unsupported_group_and_an_empty_history():
    from liegeo import Rn, nelder_mead

    r3 = nelder_mead(lambda x: float(np.sum(x ** 2)), np.ones(3), Rn(3), maxiter=3)
    with pytest.raises(ValueError, match="no simplex view for Rn"):
        SimplexPlayer(r3)
    done = nelder_mead(lambda x: 0.0, np.zeros(2), Rn(2), maxiter=0)
    with pytest.raises(ValueError, match="non-empty history"):
        SimplexPlayer(done)


def test_player_with_ipympl_shows_the_canvas_widget_and_keeps_one_figure():
    # in a fresh interpreter: the backend is chosen before pyplot is imported
    script = textwrap.dedent("""
        import matplotlib
        matplotlib.use("module://ipympl.backend_nbagg")
        import matplotlib.pyplot as plt
        from ipympl.backend_nbagg import Canvas
        from helpers import make_run
        from liegeo.widgets import SimplexPlayer
        result, _ = make_run("SO3")
        player = SimplexPlayer(result)
        assert isinstance(player.canvas.children[0], Canvas)
        assert player.canvas.children[0] is player.figure.canvas
        figures = plt.get_fignums()
        before = player.view.layer.vertices.data().copy()
        player.step_button.click()
        assert plt.get_fignums() == figures == [player.figure.number]
        assert result.history[1].decision in player.label.value
        assert player.view.layer.vertices.data().shape != before.shape or not (
            player.view.layer.vertices.data() == before).all()
        print("ok")
    """)
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         cwd=pathlib.Path(__file__).parent, timeout=120)
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr


def test_html_text_escapes_tags_but_keeps_spaced_inequalities_verbatim():
    assert html_text("f(x_r)=0.8 < f(x_1)=0.9 & so") == "f(x_r)=0.8 < f(x_1)=0.9 &amp; so"
    assert html_text("<script>") == "&lt;script>"


def test_predict_step_checks_the_move_after_the_reflection():
    result, _ = make_run("SL2")
    for op in ("reflect", "expand", "contract_outside", "contract_inside", "shrink"):
        rec = first_record(result, op)
        exercise = PredictStep(rec)
        fr, f1, fn, fw = (rec.trials[0].f, rec.fvals_before[0], rec.fvals_before[-2],
                          rec.fvals_before[-1])
        # the rules of MATH.md §3, written out here independently of the optimiser
        expected = ("expand" if fr < f1 else "reflect" if fr < fn else
                    "contract_outside" if fr < fw else "contract_inside")
        assert move_after_reflection(rec) == expected
        assert exercise.answer.value == ""
        wrong = next(k for k in NEXT_MOVES if k != expected)
        exercise.choice.value = wrong
        exercise.check_button.click()
        assert exercise.answer.value.startswith("<b>Not quite")
        exercise.choice.value = expected
        exercise.check_button.click()
        assert exercise.answer.value.startswith("<b>Right")
        assert rec.decision in exercise.answer.value


def test_transforms_per_iteration_end_at_the_result_matrix():
    fixed, moving, result = make_registration()
    mats = transforms_per_iteration(result)
    assert len(mats) == len(result.history) == len(result.mi)
    # products of the same matrices in the same order: equal to rounding
    np.testing.assert_allclose(mats[-1], result.matrix, atol=1e-9)
    first_rigid = result.runs[0].result.history[0].simplex[0]
    np.testing.assert_allclose(mats[0], result.to_mm(first_rigid), atol=1e-12)
    assert isinstance(result.runs[0].result.group, SE2)


def test_registration_explorer_slider_moves_image_marker_and_label(png_dir):
    fixed, moving, result = make_registration()
    figures = plt.get_fignums()
    explorer = RegistrationExplorer(result, fixed, moving)
    first_blend = explorer.blend.get_array().copy()
    assert "MI = " in explorer.label.value
    last = len(result.history) - 1
    explorer.slider.value = last
    assert explorer.marker.get_xdata()[0] == last
    assert explorer.marker.get_ydata()[0] == result.mi[last]
    assert f"Iteration {last} (of 0–{last})" in explorer.label.value
    assert f"{result.matrix[0, 2]:9.4f}" in explorer.label.value
    assert not np.allclose(explorer.blend.get_array(), first_blend), "the overlay must change"
    explorer.back_button.click()
    assert explorer.slider.value == last - 1
    assert plt.get_fignums() == figures
    assert_not_blank(shown_pixels(explorer))
    assert_not_clipped(explorer.figure)
    with open(png_dir / "widgets_registration_explorer.png", "wb") as fh:
        fh.write(explorer.canvas._image.value)


def test_registration_explorer_takes_plain_arrays_with_spacing():
    fixed, moving, result = make_registration()
    by_image = RegistrationExplorer(result, fixed, moving)
    by_array = RegistrationExplorer(result, fixed.array, moving.array, spacing=fixed.spacing)
    for explorer in (by_image, by_array):
        explorer.slider.value = len(result.history) - 1
    np.testing.assert_array_equal(by_array.blend.get_array(), by_image.blend.get_array())
    with pytest.raises(ValueError, match="2-D images but the fixed image is 3-D"):
        RegistrationExplorer(result, np.zeros((4, 5, 6)), np.ones((4, 5, 6)))


# ---------------------------------------------------------------- still pictures
def _still(widget):
    """The image/png of the widget's MIME bundle, decoded to RGB pixels in [0, 1]."""
    import base64
    import io

    import matplotlib.image

    bundle = widget._repr_mimebundle_()
    assert "application/vnd.jupyter.widget-view+json" in bundle, "still the live widget"
    png = base64.b64decode(bundle["image/png"])
    assert png.startswith(b"\x89PNG"), "a PNG"
    return matplotlib.image.imread(io.BytesIO(png), format="png")[..., :3]


def test_player_still_picture_is_the_shown_frame_under_its_label(png_dir):
    result, f = make_run("SO3")
    player = SimplexPlayer(result, f=None)
    player.go(2)
    still = _still(player)
    assert_not_blank(still)
    frame = shown_pixels(player)                   # the frame the widget shows
    # the still is that frame with a caption above it: as wide, a little taller
    assert still.shape[1] >= frame.shape[1] - 2 and still.shape[0] > frame.shape[0]
    assert player.slider.value == 2, "drawing the still leaves the player where it was"
    assert np.array_equal(shown_pixels(player), frame)
    import matplotlib.image
    matplotlib.image.imsave(png_dir / "still_player_so3.png", still)


def test_registration_explorer_still_is_a_strip_of_start_middle_end(png_dir):
    fixed, moving, result = make_registration()
    explorer = RegistrationExplorer(result, fixed, moving)
    assert explorer.still_iterations() == [0, explorer.slider.max // 2, explorer.slider.max]
    still = _still(explorer)
    assert_not_blank(still)
    one = shown_pixels(explorer)
    assert still.shape[0] > 3 * one.shape[0], "three frames, one under the other"
    import matplotlib.image
    matplotlib.image.imsave(png_dir / "still_explorer.png", still)


def test_predict_step_still_shows_the_values_not_the_answer(png_dir):
    result, _ = make_run("SO3")
    rec = result.history[3]
    exercise = PredictStep(rec)
    still = _still(exercise)
    assert_not_blank(still)
    assert exercise.answer.value == "", "drawing the still answers nothing"
    from liegeo.viz.records import plot_decision_values
    fig = plot_decision_values(rec.fvals_before, rec.trials[0].f)
    texts = [t.get_text() for t in fig.findobj(matplotlib.text.Text)]
    for i, v in enumerate(rec.fvals_before):
        assert f"f(x_{i + 1}) = {v:.4g}" in texts
    assert f"f(x_r) = {rec.trials[0].f:.4g}" in texts
    assert not any(word in " ".join(texts) for word in ("accept", "shrink", "try", "Why"))
    fig.canvas.draw()                              # lay it out as savefig does
    assert_not_clipped(fig)


def test_the_angle_slider_still_follows_the_slider():
    from liegeo.lessons.start_here import angle_slider
    box = angle_slider(0.5)
    first = _still(box)
    box.children[0].value = -2.0
    assert not np.array_equal(first, _still(box)), "the picture is drawn at the slider's angle"
