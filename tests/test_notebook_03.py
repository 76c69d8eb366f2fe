"""Notebook 03 (Nelder–Mead step by step): objectives first, thin cells, players and exercises.

The executed copy comes from tests/notebook_runner.py (one run per session).
"""

import pytest
from notebook_runner import PNG, WIDGET, code_cells, count, course_outputs, executed, text

from liegeo.history import OPERATIONS


@pytest.mark.slow
def test_notebook_03_teaches_with_thin_cells_and_widgets():
    nb = executed("03_nelder_mead_step_by_step.ipynb")
    outputs = course_outputs(nb)
    widgets, images = count(outputs, WIDGET), count(outputs, PNG)
    assert widgets >= 5, f"expected 3 players and 2 exercises, got {widgets} widgets"
    assert images >= 11, ("expected the five operations on SL(2) and on SO(3) and a "
                          f"convergence plot: {images}")
    assert "answer:" in text(code_cells(nb))
    # each of the five operations is found in the SL(2) and in the SO(3) history and
    # printed with its decision, one line per operation, before its picture
    for group in ("result_sl2", "result_so3"):
        cell = next(c for c in code_cells(nb) if c.source.startswith("for op in OPERATIONS")
                    and f"first_record({group}, op)" in c.source and "print(" in c.source)
        for op in OPERATIONS:
            assert f"{op:17s} first at iteration" in text(cell), (group, op)


def _cell03(marker):
    from notebook_runner import cell
    return cell(executed("03_nelder_mead_step_by_step.ipynb"), marker)


def _num(s, label):
    import re
    m = re.search(re.escape(label) + r"\s*([-+]?\d+\.?\d*(?:e[-+]?\d+)?)", s)
    assert m, (label, s)
    return float(m.group(1))


@pytest.mark.slow
def test_notebook_03_shrinks_are_real_decisions():
    out = text(_cell03("shrink_runs = {}"))
    for group in ("R2", "SO3"):
        line = next(ln for ln in out.splitlines() if ln.startswith(f"{group}: "))
        values = out.split(line, 1)[1].splitlines()[1]
        assert line.startswith(f"{group}: shrink — ") and line.endswith(": shrink")
        fw, foc, fic = (_num(values, k) for k in ("f(x_w) =", "f(x_oc) =", "f(x_ic) ="))
        # both contractions worse than the worst vertex: no tie decided it (4 decimals)
        assert foc > fw + 0.01 and fic > fw + 0.01, values
    assert count(_cell03("for run in shrink_runs.values()"), PNG) == 2


@pytest.mark.slow
def test_notebook_03_xtol_stop_above_the_minimum_and_the_restart():
    import numpy as np
    out = text(_cell03("stalled = nelder_mead("))
    assert out.startswith("xtol: ") and "| converged: True" in out
    assert _num(out, "f(x_1) =") > 0, "collapsed on a step above the minimum f = 0"
    off = float(out.split("f(x_1) = ")[1].split(", ")[1].split("°")[0])
    within = _num(out, "f = 0 everywhere within")
    assert within == pytest.approx(np.degrees(0.5), abs=0.05)     # d² < 1/2, d = √2·angle
    assert off > within
    assert "'shrink', 'shrink'" in out
    out = text(_cell03("restarted = nelder_mead("))
    assert _num(out, "f(x_1) =") == 0.0
    assert float(out.split("f(x_1) = 0.0, ")[1].split("°")[0]) < np.degrees(0.5)


@pytest.mark.slow
def test_notebook_03_se3_reflection_is_the_product_geodesic():
    import numpy as np
    from scipy.spatial.transform import Rotation
    out = text(_cell03("on_geodesic = np.allclose("))
    rows = {}
    for name in ("c  ", "x_w", "x_r"):
        line = next(ln for ln in out.splitlines() if ln.startswith(name + ":"))
        w, t = line.split("rotation vector [")[1].split("] rad, translation [")
        rows[name.strip()] = (np.array(w.split(), float), np.array(t.split("]")[0].split(), float))
    (wc, tc), (ww, tw), (wr, tr) = rows["c"], rows["x_w"], rows["x_r"]
    # printed to 6 decimals
    np.testing.assert_allclose(tr, 2 * tc - tw, atol=3e-6)
    Rc, Rw = Rotation.from_rotvec(wc), Rotation.from_rotvec(ww)
    expected = Rc * (Rc.inv() * Rw).inv()          # c · exp(−log(c⁻¹ x_w)) by scipy
    np.testing.assert_allclose(wr, expected.as_rotvec(), atol=1e-5)
    assert "on the SO(3) geodesic: True" in out and "(straight line): True" in out
    assert count(_cell03("plot_iteration(result_se3"), PNG) == 1


def _rule(fv, fr, second):
    """The Nelder–Mead decision (MATH.md §3), written out again: (next move, operation)."""
    f1, fn, fw = fv[0], fv[-2], fv[-1]
    if fr < f1:
        return "try the expansion x_e", "expansion" if second < fr else "reflection"
    if fr < fn:
        return "accept the reflection x_r", "reflection"
    if fr < fw:
        return ("try the outside contraction x_oc",
                "outside contraction" if second <= fr else "shrink")
    return "try the inside contraction x_ic", "inside contraction" if second < fw else "shrink"


@pytest.mark.slow
def test_notebook_03_prediction_answers_follow_from_the_printed_numbers():
    """After the 'try it first' line a cell prints the five answers; each follows from the
    values it prints by the rules written out again here (4 significant digits printed, and
    every decision of these runs is separated by more than that)."""
    import re
    nb = executed("03_nelder_mead_step_by_step.ipynb")
    i = next(k for k, c in enumerate(nb.cells) if c.cell_type == "markdown"
             and c.source.startswith("**Try it first.**"))
    assert "questions = [" in nb.cells[i + 1].source
    out = text(nb.cells[i + 1])
    blocks = re.findall(r"^(\d)\. iteration \d+: f\(x_1\.\.x_\d\) = ([^\n]*?), f\(x_r\) = "
                        r"([-\d.e+]+)(?:, then f\(\w+\) = ([-\d.e+]+))?\n\s+answer: ([^.]+)\.",
                        out, re.M)
    assert [b[0] for b in blocks] == ["1", "2", "3", "4", "5"], out
    finals = {"4", "5"}
    for k, fv, fr, second, answer in blocks:
        fv = [float(v) for v in fv.split(", ")]
        move, op = _rule(fv, float(fr), float(second) if second else float("nan"))
        assert answer == (op if k in finals else move), (k, answer, move, op)
    assert "answer: shrink" in out
