"""Notebook 06 (registration error) and its solutions: what they print, checked independently.

The executed copies come from tests/notebook_runner.py (one run per session, LIEGEO_FAST=1).
Fitzpatrick, West & Maurer's prediction is written out again here from the paper's formula (not
liegeo.landmarks), the MI registrations are held to a fraction of a voxel, and Umeyama's scale and
the error of a rigid fit to a stretched truth are checked against closed forms.
"""

import re

import numpy as np
import pytest
from notebook_runner import PNG, cell, code_cells, count, course_outputs, executed, text
from scipy.linalg import expm
from scipy.ndimage import binary_fill_holes
from scipy.spatial.transform import Rotation

from liegeo import data

NAME = "06_registration_errors.ipynb"
SOLUTIONS = "solutions/06_solutions.ipynb"
#: Notebook 05's truth, which section 5 and exercise 3 register: 10°, 8 mm along
#: (cos 0.6, sin 0.6), and the SL(2) part expm(X) after the rotation.
_TH = np.radians(10.0)
TRUTH05 = np.eye(3)
TRUTH05[:2, :2] = np.array([[np.cos(_TH), -np.sin(_TH)], [np.sin(_TH), np.cos(_TH)]]) @ expm(
    np.array([[0.04, 0.05], [0.01, -0.04]]))
TRUTH05[:2, 2] = 8.0 * np.array([np.cos(0.6), np.sin(0.6)])


def _rows(out, label):
    """(predicted, simulated) pairs of the lines 'label … predicted P mm, simulated S mm'."""
    found = re.findall(re.escape(label) + r".*?predicted (\d+\.\d+) mm, simulated (\d+\.\d+) mm",
                       out)
    assert found, f"no {label!r} lines in:\n{out}"
    return np.array(found, dtype=float)


def _fitzpatrick_rms(fiducials, targets, fle2):
    """√⟨TRE²⟩ by the paper's formula, principal axes from numpy's SVD (not liegeo)."""
    c = fiducials.mean(axis=0)
    x, r = fiducials - c, np.atleast_2d(targets) - c
    n, d = fiducials.shape
    if d == 2:
        ratio = np.sum(r ** 2, axis=1) / np.mean(np.sum(x ** 2, axis=1))
    else:
        axes = np.linalg.svd(x)[2]                       # rows: principal directions
        dist2 = lambda p: np.sum(p ** 2, axis=1)[:, None] - (p @ axes.T) ** 2   # noqa: E731
        ratio = np.sum(dist2(r) / dist2(x).mean(axis=0), axis=1)
    return np.sqrt(fle2 / n * (1 + ratio / d))


@pytest.mark.slow
def test_notebook_06_teaches_with_thin_cells_figures_and_exercises():
    nb = executed(NAME)
    outputs = course_outputs(nb)
    assert count(outputs, PNG) >= 3, "TRE maps, FRE vs TRE, the MI TRE maps"
    markdown = "\n".join(c.source for c in nb.cells if c.cell_type == "markdown")
    assert "## Exercises" in markdown and "## References" in nb.cells[-1].source
    assert "Fitzpatrick" in nb.cells[-1].source and "S. Lee, M. Choi, H. Kim" in markdown


@pytest.mark.slow
def test_notebook_06_point_registration_matches_scipy():
    out = text(cell(executed(NAME), "Rotation.align_vectors"))
    assert float(re.search(r"R_scipy\| = (\S+)", out).group(1)) < 1e-12   # rounding only
    # the markers are located to 1 mm: the rotation is found to a fraction of a degree
    assert float(re.search(r"rotation found (\S+)°", out).group(1)) == pytest.approx(10, abs=1)


@pytest.mark.slow
def test_notebook_06_fitzpatrick_predictions_and_the_monte_carlo_agree():
    nb = executed(NAME)
    out3 = text(cell(nb, "fiducials3 = "))
    rows3 = _rows(out3, "target")
    fid3 = np.random.default_rng(1).normal(0.0, 1.0, (8, 3)) * [70.0, 90.0, 60.0]
    targets3 = np.array([[0, 0, 0], [0, 0, 80.0], [60.0, 60.0, 0], [-40.0, 100.0, 50.0]])
    # the printed prediction is the paper's formula (3 printed decimals)
    np.testing.assert_allclose(rows3[:, 0], _fitzpatrick_rms(fid3, targets3, 2.0), atol=6e-4)
    # the simulation: TRE² has a ~3 % standard error with 1000 trials, its root half that;
    # 8 % is five of those, plus the formula's first-order error (FLE 1 mm vs a 60–90 mm spread)
    np.testing.assert_allclose(rows3[:, 1], rows3[:, 0], rtol=0.08)
    fre = _rows(out3, "RMS FRE")[0]
    assert fre[0] == pytest.approx(np.sqrt((1 - 2 / 8) * 2.0), abs=6e-4)  # (1 − 2/N) FLE²
    assert fre[1] == pytest.approx(fre[0], rel=0.05)     # FRE² over 8×3 coordinates: tighter
    rows2 = _rows(text(cell(nb, "targets2 = ")), "target")
    np.testing.assert_allclose(rows2[:, 1], rows2[:, 0], rtol=0.08)
    corr = float(re.search(r"correlation of FRE and TRE over \d+ registrations: (\S+)",
                           text(code_cells(nb))).group(1))
    assert abs(corr) < 0.15, "uncorrelated: 1000 trials give a standard error of ~0.03"


@pytest.mark.slow
def test_notebook_06_mi_registrations_are_far_below_a_voxel():
    out = text(cell(executed(NAME), 'for method in ("geometric", "local")'))
    means = dict(re.findall(r"^(\w+)\s*: \d+ MI evaluations; TRE over the head: mean (\S+) mm",
                            out, flags=re.M))
    assert set(means) == {"geometric", "local"}, out
    # 0.1 mm is an eighth of the 0.86 mm voxel (the bound of tests/test_notebook_05.py)
    assert all(float(v) < 0.1 for v in means.values()), means


@pytest.mark.slow
def test_06_solutions_scale_one_sided_markers_and_the_rigid_model():
    nb = executed(SOLUTIONS)
    out = text(cell(nb, "y_scaled = 1.05"))
    assert "your scale: 1.0500, point_register's: 1.0500" in out   # exact points, exact scale
    assert "point_register(scale=True): True" in out
    out = text(cell(nb, "front = lm.skin_markers"))
    mine, simulated, around = (float(v) for v in re.search(
        r"your prediction (\S+) mm, simulated (\S+) mm \(markers all around: (\S+) mm",
        out).groups())
    assert simulated == pytest.approx(mine, rel=0.08)           # as for the notebook above
    assert mine > 1.5 * around, "markers on one side: the back of the head is worse"
    out = text(cell(nb, "rigid_only = register"))
    rigid_mean = float(re.search(r"SE\(2\) only: +TRE over the head mean (\S+) mm", out).group(1))
    pipeline_mean = float(re.search(r"rigid \+ SL\(2\): TRE over the head mean (\S+) mm",
                                    out).group(1))
    # the best rigid approximation of the truth over the head in least squares, by scipy: MI's
    # rigid optimum is another one, but both leave the 5 % stretch unexplained, so the mean
    # errors are of one size (a factor 2 either way)
    ct = data.ct_head()
    x = ct.physical_grid()[binary_fill_holes(ct.array > -500)]
    y = x @ TRUTH05[:2, :2].T + TRUTH05[:2, 2]
    pad = lambda p: np.c_[p, np.zeros(len(p))]         # noqa: E731
    R = Rotation.align_vectors(pad(y - y.mean(0)), pad(x - x.mean(0)))[0].as_matrix()[:2, :2]
    best = np.linalg.norm((x - x.mean(0)) @ R.T + y.mean(0) - y, axis=1).mean()
    assert 0.5 * best < rigid_mean < 2 * best, (rigid_mean, best)
    assert rigid_mean > 50 * pipeline_mean
    assert count(cell(nb, "TRE of SE(2) only"), PNG) == 1
