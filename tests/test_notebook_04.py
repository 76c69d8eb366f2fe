"""Notebook 04 (geometric vs local coordinates): objectives first, thin cells, figures, numbers.

The executed copy comes from tests/notebook_runner.py (one run per session, LIEGEO_FAST=1).
The printed numbers are checked against what is known without liegeo: the seam's target
angle and wall, the shape of the gimbal-lock curve the text describes, and the SE(2) truth
rebuilt with plain numpy from the notebook's seed.
"""

import math
import re

import numpy as np
import pytest
from notebook_runner import PNG, code_cells, count, course_outputs, executed, text


def _text(nb):
    return text(code_cells(nb))


@pytest.mark.slow
def test_notebook_04_teaches_with_thin_cells_and_figures():
    nb = executed("04_geometric_vs_local.ipynb")
    outputs = course_outputs(nb)
    assert "Exercises" in nb.cells[-1].source
    images = count(outputs, PNG)
    assert images >= 4, f"expected 3 convergence plots and the gimbal curve: {images}"
    text = _text(nb)
    for paper in ("8.6%", "16.9%", "14.1%", "4.5%", "16.4%", "19.6%"):
        assert paper in text, f"the paper's Table I value {paper} is not printed"


@pytest.mark.slow
def test_notebook_04_seam_reaches_the_target_or_stops_on_the_wall():
    text = _text(executed("04_geometric_vs_local.ipynb"))
    theta = dict(re.findall(r"^(SL\(2\)|R³, θ unbounded|R³, θ ∈ \[0, 2π\))\s+\d+ iterations, "
                            r"θ = ([+-]\d\.\d+) rad", text, flags=re.M))
    assert len(theta) == 3, text
    # the target is Rot(−0.1)·…; printed to 4 decimals
    assert float(theta["SL(2)"]) == pytest.approx(-0.1, abs=1e-4)
    assert float(theta["R³, θ unbounded"]) == pytest.approx(-0.1, abs=1e-4)
    assert float(theta["R³, θ ∈ [0, 2π)"]) == pytest.approx(0.0, abs=1e-4)


@pytest.mark.slow
def test_notebook_04_gimbal_lock_slows_only_the_euler_search():
    text = _text(executed("04_geometric_vs_local.ipynb"))
    rows = re.findall(r"^\s+(\d\.\d{3})\s+(\d+)\s+(\d+)$", text, flags=re.M)
    table = {float(p): (int(g), int(e)) for p, g, e in rows}
    assert set(table) >= {0.3, 1.565}, text
    # the text says: the Euler count grows towards π/2, the geometric count stays flat
    assert table[1.565][1] > 1.5 * table[0.3][1]
    assert table[1.565][0] < 1.3 * table[0.3][0]


@pytest.mark.slow
def test_notebook_04_registration_recovers_the_first_truth():
    text = _text(executed("04_geometric_vs_local.ipynb"))
    block = text[text.index("first SE(2) truth"):]
    numbers = [float(v) for v in re.findall(r"-?\d+\.\d*", block)]
    truth_printed, answer = np.reshape(numbers[:9], (3, 3)), np.reshape(numbers[9:18], (3, 3))
    rng = np.random.default_rng(4)               # the notebook's seed; first draws
    th, mm = math.radians(rng.uniform(-10, 10)), rng.uniform(2, 6)
    truth = np.array([[math.cos(th), -math.sin(th), mm * math.cos(0.6)],
                      [math.sin(th), math.cos(th), mm * math.sin(0.6)], [0, 0, 1]])
    np.testing.assert_allclose(truth_printed, truth, atol=5e-5)      # printed to 4 decimals
    # 0.1 mm: a seventeenth of the 1.7 mm voxel; rotation entries to 1e-3 (0.06°)
    np.testing.assert_allclose(answer[:2, 2], truth[:2, 2], atol=0.1)
    np.testing.assert_allclose(answer[:2, :2], truth[:2, :2], atol=1e-3)
