"""`python -m liegeo reproduce … --fast --trials 2`: every experiment runs, writes what it says;
the rows do not depend on the backend or the number of jobs (except the measured `seconds`).

Fast mode shrinks the images (CT 67², MRI 32×32×18), so each run takes seconds.
"""

import re
import subprocess
import sys

import numpy as np
import pytest
from matplotlib.image import imread

from liegeo.__main__ import main as liegeo_main
from liegeo.reproduce.results import read_rows
from liegeo.reproduce.trials import COLUMNS

REQUIRED = ("group", "method", "trial", "nit", "nfev", "seconds", "error", "converged")


def _run(tmp, *args):
    assert liegeo_main(["reproduce", *args, "--fast", "--trials", "2", "--out", str(tmp)]) == 0


def _without_seconds(rows):
    return [{k: v for k, v in r.items() if k != "seconds"} for r in rows]


def _assert_picture(path):
    """A PNG that is not blank: several distinct grey levels over a sizeable area."""
    img = imread(path)[..., :3].mean(axis=2)
    assert img.shape[0] > 200 and img.shape[1] > 300
    assert img.std() > 0.03 and len(np.unique(np.round(img, 2))) > 10, path


@pytest.fixture(scope="module")
def table1_loky1(tmp_path_factory):
    out = tmp_path_factory.mktemp("t1_loky1")
    _run(out, "table1", "--jobs", "1")
    return read_rows(out / "table1.csv"), out


def test_table1_rows_columns_and_summary(table1_loky1):
    rows, out = table1_loky1
    assert set(REQUIRED) <= set(COLUMNS) == set(rows[0])
    # 3 groups × 2 settings × 2 trials × 2 methods, both methods of every trial
    assert len(rows) == 24
    assert {r["group"] for r in rows} == {"SE3", "SL2", "SL3"}
    assert {r["method"] for r in rows} == {"geometric", "local"}
    assert {r["setting"] for r in rows} == {"paper", "ours"}
    for r in rows:
        assert r["nit"] > 0 and r["nfev"] >= r["nit"] and r["seconds"] > 0
        assert np.isfinite(r["error"]) and r["error"] < r["start_error"]
    summary = (out / "summary.md").read_text()
    for paper in ("8.6", "16.9", "14.1", "4.5", "16.4", "19.6"):
        assert f"| {paper} |" in summary
    assert "Not (yet) run here: singularities, sweep, fig1" in summary


@pytest.fixture(scope="module")
def all_loky2(tmp_path_factory):
    out = tmp_path_factory.mktemp("all_loky2")
    _run(out, "all", "--jobs", "2")
    return out


def test_table1_rows_equal_across_jobs_and_backends(table1_loky1, all_loky2, tmp_path):
    rows, _ = table1_loky1
    _run(tmp_path, "table1", "--jobs", "2", "--backend", "dask")
    # the same rows from dask with 2 workers, from loky with 2 jobs (inside `all`, whose
    # table1 study has the same specs), and from 1 job — `seconds` is measured, left out
    for other in (tmp_path / "table1.csv", all_loky2 / "table1.csv"):
        assert _without_seconds(read_rows(other)) == _without_seconds(rows), other


def test_all_writes_every_experiment_and_figure(all_loky2):
    for name in ("table1", "singularities", "sweep", "fig1"):
        assert (all_loky2 / f"{name}.csv").exists(), name
    for fig in ("fig1", "fig2", "fig3", "fig4", "fig5", "sweep"):
        _assert_picture(all_loky2 / f"{fig}.png")
    summary = (all_loky2 / "summary.md").read_text()
    assert "Not (yet) run here" not in summary and "## Sweep" in summary
    sweep = read_rows(all_loky2 / "sweep.csv")
    assert {(r["group"], r["sweep"]) for r in sweep} == {("SE3", "rotation"),
                                                         ("SL2", "rotation"), ("SL2", "stretch")}
    # the swept rotation is the truth's rotation angle (independently: QR's orthogonal factor)
    for r in sweep:
        if r["sweep"] == "rotation":
            assert abs(r["truth_angle_deg"]) == pytest.approx(r["size"], abs=1e-6)


@pytest.mark.parametrize("name,group", [("fig2", "SL2"), ("fig4", "SE3"), ("fig5", "SL3")])
def test_convergence_figures_alone(tmp_path, name, group):
    _run(tmp_path, name)
    rows = read_rows(tmp_path / f"{name}.csv")
    assert {r["group"] for r in rows} == {group} and {r["setting"] for r in rows} == {"paper"}
    _assert_picture(tmp_path / f"{name}.png")


def test_fig1_injectivity(tmp_path):
    _run(tmp_path, "fig1")
    rows = read_rows(tmp_path / "fig1.csv")
    assert {r["group"] for r in rows} == {"SL2", "SL3"}
    # |t| ≤ 1.5: the paper's finding, round trips at machine precision
    assert max(float(r["max_error"]) for r in rows) < 1e-12
    _assert_picture(tmp_path / "fig1.png")


def test_singularities_alone_draws_fig3(tmp_path):
    _run(tmp_path, "fig3")
    rows = read_rows(tmp_path / "singularities.csv")
    seam = [r for r in rows if r["group"] == "SL2"]
    assert sorted({(r["method"], r["domain"]) for r in seam}) == [
        ("geometric", "unbounded"), ("local", "one-period"), ("local", "unbounded")]
    assert all(2 <= abs(r["truth_angle_deg"]) <= 12 for r in seam)      # draws.SEAM_ANGLE_DEG
    gimbal = [r for r in rows if r["group"] == "SE3"]
    assert len(gimbal) == 4
    _assert_picture(tmp_path / "fig3.png")


def test_module_entry_point_and_bad_arguments(tmp_path):
    py = sys.executable
    out = subprocess.run([py, "-m", "liegeo", "reproduce", "table1", "--trials", "1",
                          "--out", str(tmp_path)], capture_output=True, text=True)
    assert out.returncode == 2 and "at least 2" in out.stderr
    out = subprocess.run([py, "-m", "liegeo", "reproduce", "table9"], capture_output=True,
                         text=True)
    assert out.returncode == 2 and "invalid choice" in out.stderr


def test_writeup_from_a_finished_and_from_a_partial_run(all_loky2, tmp_path):
    import shutil

    from liegeo.reproduce.writeup import write_reproduction

    doc = write_reproduction(all_loky2, tmp_path / "docs" / "REPRODUCTION.md",
                             tmp_path / "docs" / "figures" / "reproduction")
    text = doc.read_text()
    for quoted in ("4.5 / 16.4 / 19.6 %", "8.6 / 16.9 / 14.1 %", "86 %", "256 vs 305"):
        assert quoted in text
    assert "not finished" not in text and "Section IV" in text
    for link in re.findall(r"\]\((figures/reproduction/[^)]+\.png)\)", text):
        assert (doc.parent / link).exists(), link
    assert len(re.findall(r"\]\(figures/reproduction/", text)) == 6
    partial = tmp_path / "partial"
    shutil.copytree(all_loky2, partial)
    (partial / "sweep.csv").unlink()
    text = write_reproduction(partial, tmp_path / "p.md", tmp_path / "pfig").read_text()
    assert "`sweep` (Sweep): **not finished in this run**" in text
    assert "## Table I" in text and "## Sweep" not in text
