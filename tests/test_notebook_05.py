"""Notebook 05 (registration on real images): objectives first, thin cells, figures, numbers.

The executed copy comes from tests/notebook_runner.py (one run per session, LIEGEO_FAST=1).
Printed numbers are checked against what holds without liegeo: I(A, A) = H(A) = H(A, A),
and the CT truth rebuilt with numpy/scipy from the transform the notebook states.
"""

import math
import re

import numpy as np
import pytest
from notebook_runner import PNG, WIDGET, code_cells, count, course_outputs, executed, text
from scipy.linalg import expm

NAME = "05_registration.ipynb"


def _text(nb):
    return text(code_cells(nb))


def _error_mm(text, label):
    m = re.search(re.escape(label) + r": \d+ iterations.*error mean (\d+\.\d+) mm", text)
    assert m, f"no error line for {label!r}"
    return float(m.group(1))


@pytest.mark.slow
def test_notebook_05_teaches_with_thin_cells_figures_and_an_explorer():
    nb = executed(NAME)
    outputs = course_outputs(nb)
    assert any("## Exercises" in c.source for c in nb.cells if c.cell_type == "markdown")
    assert "## References" in nb.cells[-1].source
    assert any("No real CT and MRI of the same patient" in c.source for c in nb.cells
               if c.cell_type == "markdown")
    images = count(outputs, PNG)
    # the four samples, two overlay figures, the MI profiles, two 3-D views
    assert images >= 6, f"expected at least 6 figures, got {images}"
    widgets = count(outputs, WIDGET)
    assert widgets >= 1, "the RegistrationExplorer is shown"


@pytest.mark.slow
def test_notebook_05_entropies_obey_the_identities_of_eqs_43_to_47():
    text = _text(executed(NAME))
    rows = re.findall(r"^(the image itself|rotated by 0.2 rad)\s*: H\(A\) = (\S+)  H\(B\) = (\S+)"
                      r"  H\(A,B\) = (\S+)  I = (\S+) nats  \(liegeo: (\S+)\)", text, flags=re.M)
    values = {name: [float(v.rstrip(")")) for v in vals] for name, *vals in rows}
    assert set(values) == {"the image itself", "rotated by 0.2 rad"}, text
    ha, hb, hab, mi, mi_liegeo = values["the image itself"]
    # I(A, A) = H(A) = H(A, A); the four printed decimals allow 1e-4
    assert hb == pytest.approx(ha, abs=1e-4) and hab == pytest.approx(ha, abs=1e-4)
    assert mi == pytest.approx(ha, abs=1e-4) and mi_liegeo == pytest.approx(mi, abs=1e-4)
    ha, hb, hab, mi, mi_liegeo = values["rotated by 0.2 rad"]
    assert mi == pytest.approx(ha + hb - hab, abs=3e-4)       # three rounded terms
    assert mi_liegeo == pytest.approx(mi, abs=1e-4)
    assert mi < values["the image itself"][3] / 2, "misalignment must lose information"


@pytest.mark.slow
def test_notebook_05_pipeline_recovers_the_stated_truth():
    text = _text(executed(NAME))
    th = math.radians(10.0)
    linear = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]]) @ expm(
        np.array([[0.04, 0.05], [0.01, -0.04]]))
    shift = 8.0 * np.array([math.cos(0.6), math.sin(0.6)])     # 8 mm along the diagonal at 0.6
    block = text[text.index("truth (fixed → moving, mm)"):]
    printed = np.reshape([float(v) for v in re.findall(r"-?\d+\.\d*", block)[:9]], (3, 3))
    np.testing.assert_allclose(printed[:2, :2], linear, atol=5e-5)   # printed to 4 decimals
    np.testing.assert_allclose(printed[:2, 2], shift, atol=5e-5)
    block = text[text.index("found (mm)"):]
    found = np.reshape([float(v) for v in re.findall(r"-?\d+\.\d*", block)[:9]], (3, 3))
    # 0.1 mm is an eighth of the 0.86 mm voxel; 1e-3 in the linear part moves the head's
    # edge (≈ 90 mm from the centre) by < 0.1 mm
    np.testing.assert_allclose(found[:2, 2], shift, atol=0.1)
    np.testing.assert_allclose(found[:2, :2], linear, atol=1e-3)


@pytest.mark.slow
def test_notebook_05_errors_in_mm():
    text = _text(executed(NAME))
    # a rigid motion cannot undo the 5 % stretch: millimetres off at the edge of the head
    assert _error_mm(text, "SE(2)") > 1.0
    assert _error_mm(text, "SE(2) → SL(2)") < 0.1              # an eighth of a voxel
    assert _error_mm(text, "SE(3) → SL(3)") < 0.5              # a quarter of a 2 mm voxel
    assert _error_mm(text, "T1 ← PD, SE(2)") < 0.2             # a fifth of a 1 mm voxel


def test_3d_views_of_notebook_05_leave_the_air_out():
    """The notebook's 3-D views pass background=BACKGROUND: no drawn point is air (both
    volumes below the threshold), while the full planes are mostly air around a head."""
    import pyvista as pv

    from liegeo import views3d
    from liegeo.views3d import BACKGROUND

    x, y, z = np.meshgrid(*[np.linspace(-1, 1, n) for n in (20, 22, 18)], indexing="ij")
    head = ((x**2 + y**2 + z**2) < 0.5) * (1.0 + x)            # a ball of tissue in air
    for background, air in ((None, True), (BACKGROUND, False)):
        pl = views3d.volume_overlay(head, head, spacing=(1.0, 1.0, 1.0), background=background)
        data = [a.mapper.dataset for a in pl.renderer.actors.values()
                if getattr(a, "mapper", None) is not None and hasattr(a.mapper, "dataset")]
        blocks = [b for d in data if isinstance(d, pv.MultiBlock) for b in d]
        rgb = np.concatenate([np.asarray(b.point_data["rgb"]) for b in blocks])
        assert np.any(rgb.max(axis=1) < BACKGROUND * 255) == air, background
        pl.close()


@pytest.mark.slow
def test_notebook_05_mi_jitters_on_the_slope_as_the_text_says():
    """Section 4 says some small steps of MI on the slope go the wrong way: the cell counts them."""
    from notebook_runner import cell
    out = text(cell(executed(NAME), "s_fine = np.linspace(0.1, 0.101"))
    m = re.search(r"MI falls by (\d\.\de-\d\d) nats per step on average; (\d+) of (\d+) "
                  r"steps go up", out)
    assert m, out
    assert int(m.group(2)) >= 1 and int(m.group(2)) < int(m.group(3)) / 2, "falls, with jitter"
