"""Notebook 04 (geometric vs local, the paper's Section IV on MI registration): objectives first,
thin cells, figures, and printed numbers that obey what is known without liegeo.

The executed copy comes from tests/notebook_runner.py (one run per session, LIEGEO_FAST=1).
Checks: the paper's Table I values are printed by cells (not typed into the prose); the prose
cites Section IV and types no result of ours; Table I is a paired MI registration in three
settings on several real images per group, reported pooled and per image; at the θ seam, a truth
across the wall of the one-period chart is never recovered by it (a chart kept in [0, 2π) cannot
reach θ < 0 from θ = 0), and the paper's reading puts the truth below the seam; the why
experiment runs for every group.
"""

import re

import nbformat
import numpy as np
import pytest
from notebook_runner import (
    NOTEBOOK_DIR,
    PNG,
    code_cells,
    count,
    course_outputs,
    executed,
    text,
)

NAME = "04_geometric_vs_local.ipynb"

def _all_output(nb):
    out = []
    for c in code_cells(nb):
        for o in c.outputs:
            out.append(o.get("text", ""))
            out.append(o.get("data", {}).get("text/markdown", ""))
    return "\n".join(out)


@pytest.mark.slow
def test_notebook_04_teaches_with_thin_cells_and_figures():
    nb = executed(NAME)
    outputs = course_outputs(nb)
    last = nb.cells[-1].source
    assert last.rstrip().splitlines()[-1].startswith("* `docs/")
    assert "## References" in last and last.index("## References") > last.index("What to remember")
    # §1 toy convergence, trial curves, Fig. 4 and Fig. 3 pictures
    assert count(outputs, PNG) >= 4
    out = _all_output(nb)
    for paper in ("8.6%", "16.9%", "14.1%", "4.5%", "16.4%", "19.6%"):
        assert paper in out, f"the paper's Table I value {paper} is not printed"


@pytest.mark.slow
def test_notebook_04_cites_section_iv_and_types_no_result_numbers():
    nb = executed(NAME)
    prose = "\n".join(c.source for c in nb.cells if c.cell_type == "markdown")
    assert "Section IV" in prose and "Section V" not in prose.replace("Section IV", "")
    # no measured numbers in the prose: percentages only as the paper's, no decimals of ours
    for pct in re.findall(r"(\d+(?:\.\d+)?) ?%", prose):
        assert pct in ("86", "95"), f"a percentage typed into the text: {pct} %"
    assert not re.search(r"\b\d+\.\d+ ?(mm|s|iterations)\b", prose)


@pytest.mark.slow
def test_notebook_04_table1_is_paired_mi_registration_of_the_three_settings():
    out = _all_output(executed(NAME))
    for group in ("SE3", "SL2", "SL3"):
        least = 3 if group == "SL2" else 2           # real images per group, the required minimum
        for setting in ("paper", "ours", "long"):
            # the pooled table: group, setting, quantity, images, trials
            m = re.search(rf"^\| {group} \| {setting} \| iterations \| (\d+) \| (\d+) \|", out,
                          re.M)
            assert m and int(m.group(1)) >= least, (group, setting)
            # the per-image table: one row per image, at least 2 pairs each
            found = re.findall(rf"^\| {group} \| {setting} \| (\w+) \| (\d+) \|", out, re.M)
            per = [(im, n) for im, n in found if im not in ("iterations", "evaluations", "seconds")]
            assert len(per) == int(m.group(1)) and all(int(n) >= 2 for _, n in per), per
            assert sum(int(n) for _, n in per) == int(m.group(2))
    rows = re.findall(r"^(SE3|SL2|SL3)  (paper|ours|long)  (geometric|local)  (\d+)  (\d+)  (\d+)  "
                      r"(\d+\.\d+)  (True|False)$", text(code_cells(executed(NAME))), re.M)
    assert len(rows) == 8
    for _, _, _, _, nit, nfev, err, _ in rows:
        assert int(nfev) >= int(nit) > 0 and float(err) >= 0


@pytest.mark.slow
def test_notebook_04_seam_rows_obey_the_wall():
    out = text(code_cells(executed(NAME)))
    rows = re.findall(r"^\s+(\d+)\s+([+-]\d+\.\d+)\s+(geometric|local), θ (unbounded|one-period)"
                      r"\s+(\d+)\s+(\d+\.\d+)\s+(True|False)$", out, re.M)
    assert len(rows) == 6, out                       # 2 trials × 3 variants
    across = [r for r in rows if r[3] == "one-period" and float(r[1]) < 0]
    assert across, "seed 0 draws a trial across the seam; without one this test proves nothing"
    for _, theta, _method, domain, _, err, ok in rows:
        assert 2 <= abs(float(theta)) <= 12          # drawn in SEAM_ANGLE_DEG, either sign
        if domain == "one-period" and float(theta) < 0:
            # the truth is at θ ≡ 2π − |θ|, beyond the wall θ = 0 the search cannot cross:
            # its answer is off by about the rotation of |θ| at the image's edge (≥ 1 mm here)
            assert ok == "False" and float(err) > 0.5


def test_notebook_04_every_exercise_has_a_starter_cell():
    nb = nbformat.read(NOTEBOOK_DIR / NAME, as_version=4)
    start = next(i for i, c in enumerate(nb.cells) if "· Exercises" in c.source)
    exercises = [i for i, c in enumerate(nb.cells) if i >= start and c.cell_type == "markdown"
                 and re.search(r"^\*\*\d\.", c.source, re.M)]
    assert len(exercises) == 5
    for i in exercises:
        starter = nb.cells[i + 1]
        assert starter.cell_type == "code" and "your code here" in starter.source, i


@pytest.mark.slow
def test_notebook_04_discusses_gimbal_lock_with_the_chart_s_singular_values():
    nb = executed(NAME)
    out = _all_output(nb)
    assert "**Gimbal lock.**" in out, "the gimbal-lock paragraph is displayed"
    prose = "\n".join(c.source for c in nb.cells if c.cell_type == "markdown")
    assert "Gimbal lock, read from the chart" in prose
    lines = re.findall(r"^pitch\s+(\d+\.\d)°: singular values \[([^\]]+)\]; √\(1 ± sin θ\) = "
                       r"(\d\.\d+), (\d\.\d+)$", text(code_cells(nb)), re.M)
    assert len(lines) == 4
    for pitch, sv, plus, minus in lines:
        sv = np.array(sv.split(), float)
        s = np.sin(np.radians(float(pitch)))
        # the rotation block of the Euler z-y-x differential has singular values 1 and
        # √(1 ± sin θ) (derived by hand); printed to 4 decimals
        assert sv.max() == pytest.approx(np.sqrt(1 + s), abs=1e-4)
        assert sv.min() == pytest.approx(np.sqrt(1 - s), abs=1e-4)
        assert float(plus) == pytest.approx(np.sqrt(1 + s), abs=1e-4)
        assert float(minus) == pytest.approx(np.sqrt(1 - s), abs=1e-4)


@pytest.mark.slow
def test_notebook_04_long_cells_show_progress_with_the_time_left_as_text():
    """The experiment cells print a text bar (done/total, [elapsed<remaining]) on stdout: a
    reader sees progress and an estimate while a full-mode cell runs, and no widget is left
    without a picture on a page rendered without a kernel."""
    from notebook_runner import WIDGET, cell
    nb = executed(NAME)
    for marker in ("table1 = experiments.table1(OPTS)", "experiments.singularities(OPTS)"):
        c = cell(nb, marker)
        assert count(c, WIDGET) == 0, marker
        assert re.search(r"\d+/\d+ \[\d\d:\d\d<\d\d:\d\d", text(c)), (marker, text(c)[:300])


@pytest.mark.slow
def test_notebook_04_plan_prints_images_trials_and_one_tolerance_per_setting():
    out = text(code_cells(executed(NAME)))
    plan = re.findall(r"^(SE3|SL2|SL3): (\d+) trials over (\d+) images ([\w, ]+) \(trial k on "
                      r"image k mod (\d+)\)$", out, re.M)
    assert sorted(g for g, *_ in plan) == ["SE3", "SL2", "SL3"], out[:500]
    for group, n, k, names, mod in plan:
        assert int(k) == len(names.split(", ")) == int(mod) >= (3 if group == "SL2" else 2)
        assert int(n) >= 2 * int(k)                  # at least two pairs per image
    tol = dict(re.findall(r"^setting '(\w+)': both methods stop below a diameter of (\S+) mm$",
                          out, re.M))
    assert set(tol) == {"paper", "ours", "long"}
    # long is the paper's setting with the tolerance tightened; paper and ours share one
    assert float(tol["long"]) < float(tol["paper"]) == float(tol["ours"])


@pytest.mark.slow
def test_notebook_04_near_seam_rows_put_the_truth_below_the_seam():
    out = text(code_cells(executed(NAME)))
    rows = re.findall(r"^near-seam trial (\d+): true θ ([-+]\d+\.\d+)°, (geometric|local), θ "
                      r"(unbounded|one-period): (\d+) iterations, error (\d+\.\d+) mm, "
                      r"(True|False)$", out, re.M)
    assert len(rows) == 6, out                       # 2 trials × 3 variants
    for _, theta, *_ in rows:
        assert -12 <= float(theta) <= -2             # below 0 ≡ 2π, within SEAM_ANGLE_DEG
    assert {(m, d) for _, _, m, d, *_ in rows} == {("geometric", "unbounded"),
                                                  ("local", "unbounded"), ("local", "one-period")}


@pytest.mark.slow
def test_notebook_04_why_experiment_for_every_group():
    out = _all_output(executed(NAME))
    for group in ("SE3", "SL2", "SL3"):
        m = re.search(rf"^\| {group} \| (\d+) \| (\d+\.\d) \| (\d+\.\d) \| (\d+\.\d) \| "
                      rf"(\d+\.\d) \|$", out, re.M)
        assert m and int(m.group(1)) >= 2, group
    assert "**Why: the start simplex or the steps?**" in out
