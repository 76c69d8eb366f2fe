"""Notebook 01 (groups and exponentials: SO(3) and SE(3)): objectives first, thin cells, its
figures, and the numbers it prints checked against independent computations (scipy, closed forms).

The executed copy comes from tests/notebook_runner.py (one run per session).
"""

import re

import numpy as np
import pytest
from notebook_runner import PNG, cell, code_cells, count, course_outputs, executed, numbers, text
from scipy.linalg import expm
from scipy.spatial.transform import Rotation

NAME = "01_groups_and_exponentials.ipynb"


def _cell(marker: str):
    return cell(executed(NAME), marker)


def _stdout(marker: str) -> str:
    return text(_cell(marker))


@pytest.mark.slow
def test_notebook_01_teaches_with_thin_cells_and_figures():
    nb = executed(NAME)
    course_outputs(nb)
    code = code_cells(nb)
    # near-π error plot, SE(3) paths
    assert sum(count(c, PNG) for c in code) >= 2
    for marker in ("eps / gaps**2", "screw[:, :3, 3].T"):
        assert count(_cell(marker), PNG) == 1, marker
    assert "NotInGroupError:" in _stdout("so3.check(R1 + 1e-3)")


@pytest.mark.slow
def test_notebook_01_log_near_pi_matches_the_exact_rotation_vector():
    text = _stdout('print("liegeo  :", so3.log(R))')
    liegeo = numbers(text.splitlines()[0])
    axis = np.array([1.0, 2.0, -0.5]) / np.linalg.norm([1.0, 2.0, -0.5])
    w = (np.pi - 1e-9) * axis
    # printed with numpy's default 8 decimals
    assert np.allclose(liegeo, w, rtol=0, atol=1e-8)
    assert np.allclose(liegeo, Rotation.from_rotvec(w).as_rotvec(), rtol=0, atol=1e-8)
    textbook = numbers(text.splitlines()[2])
    assert np.linalg.norm(np.array(textbook) - w) > 1e-3, "the textbook formula fails here"


@pytest.mark.slow
def test_notebook_01_screw_translation_is_scipy_expm_of_the_twist():
    lines = _stdout("screw[:, :3, 3].T").splitlines()
    screw = numbers(lines[1].split(":")[1])
    straight = numbers(lines[2].split(":")[1])
    twist = np.zeros((4, 4))
    twist[:3, :3] = [[0.0, -np.pi / 2, 0.0], [np.pi / 2, 0.0, 0.0], [0.0, 0.0, 0.0]]
    twist[:3, 3] = [40.0, 0.0, 10.0]
    # printed to 3 decimals (mm)
    assert np.allclose(screw, expm(twist)[:3, 3], rtol=0, atol=6e-4)
    assert np.allclose(straight, [40.0, 0.0, 10.0], rtol=0, atol=6e-4)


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
