"""liegeo.lessons.exercises: a check cell prints the answer only after a prediction, and
judges the prediction against the computed value."""

import numpy as np
import pytest

from liegeo.lessons.exercises import NOT_YET, PREDICTION_RTOL, reveal, unanswered


def test_the_placeholder_hides_the_answer(capsys):
    assert reveal(..., 3.25, "the gap") is None
    assert capsys.readouterr().out.strip() == NOT_YET
    assert reveal({"a": 1.0, "b": ...}, {"a": 1.0, "b": 2.0}, "two") is None
    out = capsys.readouterr().out
    assert out.strip() == NOT_YET and "2.0" not in out
    assert unanswered([1, [2, ...]]) and not unanswered({"a": 1, "b": [2, 3]})


def test_a_prediction_is_judged_and_the_answer_shown(capsys):
    assert reveal(3.2, 3.25, "the gap") is True            # within 2 %
    assert "the gap: 3.25  (you: 3.2, right)" in capsys.readouterr().out
    assert reveal(3.25 * (1 + 3 * PREDICTION_RTOL), 3.25, "the gap") is False
    assert "not quite" in capsys.readouterr().out
    assert reveal(0.0, 1e-12, "a gap", atol=1e-9) is True     # "zero" predicted for rounding
    assert reveal([0, 0, -0.1], np.array([0.0, 0.0, -0.1]), "log R") is True
    assert reveal({"x": True, "y": False}, {"x": True, "y": True}, "invariant") is False
    out = capsys.readouterr().out
    assert "x: True  (you: True, right)" in out and "y: True  (you: False, not quite)" in out


def test_a_dict_prediction_must_answer_every_question():
    with pytest.raises(ValueError, match=r"predict one value for each of \['x', 'y'\]"):
        reveal({"x": True}, {"x": True, "y": True}, "invariant")
