"""Notebook 01 (groups and exponentials): objectives first, thin cells, its figures, and
the numbers it prints checked against independent computations (scipy, closed forms).

The executed copy comes from tests/notebook_runner.py (one run per session).
"""

import re

import numpy as np
import pytest
from notebook_runner import PNG, cell, code_cells, count, course_outputs, executed, text
from scipy.linalg import expm
from scipy.spatial.transform import Rotation

NAME = "01_groups_and_exponentials.ipynb"


def _cell(marker: str):
    return cell(executed(NAME), marker)


def _stdout(marker: str) -> str:
    return text(_cell(marker))


def _numbers(text: str) -> list[float]:
    return [float(x) for x in re.findall(r"[-+]?\d+\.\d*(?:e[-+]?\d+)?|[-+]?\d+e[-+]?\d+", text)]


@pytest.mark.slow
def test_notebook_01_teaches_with_thin_cells_and_figures():
    nb = executed(NAME)
    course_outputs(nb)
    code = code_cells(nb)
    # near-π error plot, SE(3) paths, no-log map, Fig. 1, out to 3, SL(3), Iwasawa, cube
    assert sum(count(c, PNG) for c in code) >= 8
    assert count(_cell("show(sl3_cube("), PNG) == 1, "the SL(3) cube is shown as a picture"
    for marker in ("eps / gaps**2", "screw[:, :3, 3].T", "paper_line.plot(",
                   "plot_iwasawa_factors(q)"):
        assert count(_cell(marker), PNG) == 1, marker
    assert "NoRealLogError:" in _stdout("sl2.log(A)")
    assert "NotInGroupError:" in _stdout("so3.check(R1 + 1e-3)")


@pytest.mark.slow
def test_notebook_01_log_near_pi_matches_the_exact_rotation_vector():
    text = _stdout('print("liegeo  :", so3.log(R))')
    liegeo = _numbers(text.splitlines()[0])
    axis = np.array([1.0, 2.0, -0.5]) / np.linalg.norm([1.0, 2.0, -0.5])
    w = (np.pi - 1e-9) * axis
    # printed with numpy's default 8 decimals
    assert np.allclose(liegeo, w, rtol=0, atol=1e-8)
    assert np.allclose(liegeo, Rotation.from_rotvec(w).as_rotvec(), rtol=0, atol=1e-8)
    textbook = _numbers(text.splitlines()[2])
    assert np.linalg.norm(np.array(textbook) - w) > 1e-3, "the textbook formula fails here"


@pytest.mark.slow
def test_notebook_01_screw_translation_is_scipy_expm_of_the_twist():
    lines = _stdout("screw[:, :3, 3].T").splitlines()
    screw = _numbers(lines[1].split(":")[1])
    straight = _numbers(lines[2].split(":")[1])
    twist = np.zeros((4, 4))
    twist[:3, :3] = [[0.0, -np.pi / 2, 0.0], [np.pi / 2, 0.0, 0.0], [0.0, 0.0, 0.0]]
    twist[:3, 3] = [40.0, 0.0, 10.0]
    # printed to 3 decimals (mm)
    assert np.allclose(screw, expm(twist)[:3, 3], rtol=0, atol=6e-4)
    assert np.allclose(straight, [40.0, 0.0, 10.0], rtol=0, atol=6e-4)


@pytest.mark.slow
def test_notebook_01_no_log_region_counted_from_the_trace_formula():
    text = _stdout("sl2.try_log(A_grid)")
    assert "log fails exactly where tr A < −2: True" in text
    count = int(re.search(r"\((\d+) of (\d+) grid points\)", text).group(1))
    theta, a = np.meshgrid(np.linspace(-np.pi, np.pi, 201), np.linspace(-1.5, 1.5, 121))
    # on b = 0, tr(Rot(θ) diag(eᵃ, e⁻ᵃ)) = 2 cos θ cosh a; no grid point is within
    # rounding of the boundary except θ = ±π, a = 0 (tr = −2 exactly, −I, which has a log)
    assert count == np.count_nonzero(2 * np.cos(theta) * np.cosh(a) < -2)


@pytest.mark.slow
def test_notebook_01_fig1_errors_are_near_machine_precision():
    sl2 = _numbers(_stdout("study_sl2 = injectivity_study").split("largest error")[1])[0]
    sl3 = _numbers(_stdout("study_sl3 = injectivity_study").split("largest error")[1])[0]
    # the paper's claim: near machine precision; 2×2 and 3×3 round trips of entries up
    # to e^1.5·(1 + 1.5) ≈ 11 lose a few hundred ulp at most
    assert sl2 < 1e-13 and sl3 < 1e-12
    far = _stdout("far = injectivity_study")
    assert int(re.search(r"out to 3: (\d+) of", far).group(1)) > 0


@pytest.mark.slow
def test_notebook_01_exercise_verdicts_follow_the_determinant():
    text = _stdout("candidates = {")
    matrices = {"rotation by 1 rad": [[np.cos(1), -np.sin(1)], [np.sin(1), np.cos(1)]],
                "diag(2, 0.5)": [[2, 0], [0, 0.5]], "reflection diag(1, −1)": [[1, 0], [0, -1]],
                "−I": [[-1, 0], [0, -1]], "[[1, 1], [1, 1]]": [[1, 1], [1, 1]],
                "[[2, 1], [1, 1]]": [[2, 1], [1, 1]],
                "shear [[1, 0.3], [0, 1]]": [[1, 0.3], [0, 1]]}
    for name, m in matrices.items():
        line = next(ln for ln in text.splitlines() if ln.startswith(name + " "))
        det = m[0][0] * m[1][1] - m[0][1] * m[1][0]
        inside = abs(det - 1) <= 1e-8            # CHECK_TOL, the tolerance of check()
        assert line.split(name, 1)[1].strip().startswith("in SL(2)" if inside else "not"), line


@pytest.mark.slow
def test_notebook_01_textbook_log_error_has_the_slope_the_text_states():
    text = _stdout("slope = np.polyfit(")
    slope = float(re.search(r"with p = (-?\d+\.\d+)", text).group(1))
    # independently: scipy's rotation matrices, the textbook formula (5) written here
    axis = np.array([1.0, 2.0, -0.5]) / np.linalg.norm([1.0, 2.0, -0.5])
    gaps = np.logspace(-1, -12, 45)
    fit = (gaps > 1e-7) & (gaps < 1e-3)
    errs = []
    for g in gaps[fit]:
        R = Rotation.from_rotvec((np.pi - g) * axis).as_matrix()
        th = np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1))
        w = th / (2 * np.sin(th)) * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0],
                                              R[1, 0] - R[0, 1]])
        errs.append(np.linalg.norm(w - (np.pi - g) * axis))
    ref = np.polyfit(np.log(gaps[fit]), np.log(errs), 1)[0]
    # rounding errors scatter the points by a factor of a few: a fitted slope over 4 decades
    # moves by ~0.1 between two implementations; the theory says −2 (the text)
    assert slope == pytest.approx(ref, abs=0.15)
    assert slope == pytest.approx(-2.0, abs=0.2)
    assert "largest liegeo error" in text
    assert float(re.search(r"largest liegeo error: (\S+) rad", text).group(1)) < 1e-14
