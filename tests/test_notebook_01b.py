"""Notebook 01b (SL(2) and SL(3), the second session of 01): objectives first, thin cells, its
figures, and the numbers it prints checked against independent computations (closed forms).

The executed copy comes from tests/notebook_runner.py (one run per session).
"""

import re

import numpy as np
import pytest
from notebook_runner import PNG, cell, code_cells, count, course_outputs, executed, numbers, text

NAME = "01b_special_linear_and_charts.ipynb"


def _cell(marker: str):
    return cell(executed(NAME), marker)


def _stdout(marker: str) -> str:
    return text(_cell(marker))


@pytest.mark.slow
def test_notebook_01b_teaches_with_thin_cells_and_figures():
    nb = executed(NAME)
    course_outputs(nb)
    code = code_cells(nb)
    # no-log map, Fig. 1, out to 3, SL(3), Iwasawa, cube
    assert sum(count(c, PNG) for c in code) >= 6
    assert count(_cell("show(sl3_cube("), PNG) == 1, "the SL(3) cube is shown as a picture"
    for marker in ("paper_line.plot(", "plot_iwasawa_factors(q)"):
        assert count(_cell(marker), PNG) == 1, marker
    assert "NoRealLogError:" in _stdout("sl2.log(A)")


@pytest.mark.slow
def test_notebook_01b_no_log_region_counted_from_the_trace_formula():
    text = _stdout("sl2.try_log(A_grid)")
    assert "log fails exactly where tr A < −2: True" in text
    count = int(re.search(r"\((\d+) of (\d+) grid points\)", text).group(1))
    theta, a = np.meshgrid(np.linspace(-np.pi, np.pi, 201), np.linspace(-1.5, 1.5, 121))
    # on b = 0, tr(Rot(θ) diag(eᵃ, e⁻ᵃ)) = 2 cos θ cosh a; no grid point is within
    # rounding of the boundary except θ = ±π, a = 0 (tr = −2 exactly, −I, which has a log)
    assert count == np.count_nonzero(2 * np.cos(theta) * np.cosh(a) < -2)


@pytest.mark.slow
def test_notebook_01b_fig1_errors_are_near_machine_precision():
    sl2 = numbers(_stdout("study_sl2 = injectivity_study").split("largest error")[1])[0]
    sl3 = numbers(_stdout("study_sl3 = injectivity_study").split("largest error")[1])[0]
    # the paper's claim: near machine precision; 2×2 and 3×3 round trips of entries up
    # to e^1.5·(1 + 1.5) ≈ 11 lose a few hundred ulp at most
    assert sl2 < 1e-13 and sl3 < 1e-12
    far = _stdout("far = injectivity_study")
    assert int(re.search(r"out to 3: (\d+) of", far).group(1)) > 0


@pytest.mark.slow
def test_notebook_01b_exercise_shows_no_answer_before_a_prediction():
    """The starter holds ``...``: the check cell prints the reminder, not the verdicts."""
    from liegeo.lessons.exercises import NOT_YET
    assert _stdout("candidates = {").strip() == ""
    out = _stdout("membership, reasons = {}, {}")
    assert out.strip() == NOT_YET and "in SL(2)" not in out
