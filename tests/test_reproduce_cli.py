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
def all_loky2(tmp_path_factory):
    out = tmp_path_factory.mktemp("all_loky2")
    _run(out, "all", "--jobs", "2")
    return out


@pytest.fixture(scope="module")
def table1_sl2_loky1(tmp_path_factory):
    """``table1`` alone, SL(2) only, in one job (each trial's draw depends only on
    (seed, experiment, group, trial): the same SL(2) trials as every other run here)."""
    out = tmp_path_factory.mktemp("t1_loky1")
    _run(out, "table1", "--jobs", "1", "--groups", "SL2")
    return read_rows(out / "table1.csv"), out


def test_table1_rows_columns_and_summary(all_loky2, table1_sl2_loky1):
    rows = read_rows(all_loky2 / "table1.csv")
    assert set(REQUIRED) <= set(COLUMNS) == set(rows[0])
    # --trials 2, at least 2 per image: SL2 3 images × 2, SE3 and SL3 2 images × 2;
    # × 3 settings × 2 methods, both methods of every trial
    assert len(rows) == (6 + 4 + 4) * 3 * 2
    images = {g: {r["image"] for r in rows if r["group"] == g} for g in ("SE3", "SL2", "SL3")}
    assert images == {"SL2": {"ct_head", "ct_spine", "mr_small"},
                      "SE3": {"mri_t1_crop", "itk_t1_head"},
                      "SL3": {"mri_t1_crop", "itk_t1_head"}}
    assert {r["method"] for r in rows} == {"geometric", "local"}
    assert {r["setting"] for r in rows} == {"paper", "ours", "long"}
    for r in rows:
        assert r["nit"] > 0 and r["nfev"] >= r["nit"] and r["seconds"] > 0
        assert np.isfinite(r["error"]) and r["error"] < r["start_error"]
        assert 0 < r["final_diameter_mm"] < 1.0
    # the long setting stops later than the paper setting on every trial and method
    paper = {(r["group"], r["trial"], r["method"]): r["nit"] for r in rows
             if r["setting"] == "paper"}
    for r in rows:
        if r["setting"] == "long":
            assert r["nit"] > paper[(r["group"], r["trial"], r["method"])]
    summary = (all_loky2 / "summary.md").read_text()
    for paper in ("8.6", "16.9", "14.1", "4.5", "16.4", "19.6"):
        assert f"| {paper} |" in summary
    alone = (table1_sl2_loky1[1] / "summary.md").read_text()
    assert "Not (yet) run here: singularities, sweep, why, fig1" in alone


def test_table1_rows_equal_across_jobs_and_backends(all_loky2, table1_sl2_loky1, tmp_path):
    # the same SL(2) rows from loky with 2 jobs (inside `all`, whose table1 study has the
    # same specs), from loky with 1 job and from dask with 2 workers — `seconds` is
    # measured, left out (one group: the whole table again would add ~60 s a run)
    sl2 = [r for r in read_rows(all_loky2 / "table1.csv") if r["group"] == "SL2"]
    assert len(sl2) == 6 * 3 * 2
    assert _without_seconds(table1_sl2_loky1[0]) == _without_seconds(sl2)
    _run(tmp_path, "table1", "--jobs", "2", "--backend", "dask", "--groups", "SL2")
    assert _without_seconds(read_rows(tmp_path / "table1.csv")) == _without_seconds(sl2)


def test_all_writes_every_experiment_and_figure(all_loky2):
    for name in ("table1", "singularities", "sweep", "why", "fig1"):
        assert (all_loky2 / f"{name}.csv").exists(), name
    for fig in ("fig1", "fig2", "fig3", "fig4", "fig5", "sweep", "table1_images"):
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


def test_a_run_rewrites_its_summary_after_its_rounds(tmp_path, monkeypatch):
    """A long run's partial results (a minute apart by default; here 0 s): summary.md over
    the rows so far after each of fig2's 6 rounds, then the final one; with rounds quicker
    than the interval, the final one only."""
    from liegeo.reproduce import cli, summary

    written, write_summary = [], summary.write_summary

    def counted(folder):                # how many rows each summary was written over
        written.append(len(read_rows(folder / "fig2.csv")))
        return write_summary(folder)

    monkeypatch.setattr(cli, "PARTIAL_EVERY_S", 0)
    monkeypatch.setattr(summary, "write_summary", counted)
    _run(tmp_path, "fig2")
    rows = read_rows(tmp_path / "fig2.csv")
    assert len(written) == 7 and written[-2:] == [len(rows)] * 2
    assert written[:-1] == sorted(written[:-1]) and written[0] < len(rows)
    written.clear()                     # rounds quicker than the interval: the final one only
    monkeypatch.setattr(cli, "PARTIAL_EVERY_S", 3600)
    _run(tmp_path / "once", "fig2")
    assert written == [len(rows)]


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
    assert {r["variant"] for r in seam} == {"wall", "near-seam"}
    assert all(2 <= abs(r["truth_angle_deg"]) <= 12 for r in seam)      # draws.SEAM_ANGLE_DEG
    # the paper's reading: the truth below the seam, the start on its side of the wall
    near = [r for r in seam if r["variant"] == "near-seam"]
    assert all(r["truth_angle_deg"] < 0 for r in near)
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
    assert len(re.findall(r"\]\(figures/reproduction/", text)) == 7
    partial = tmp_path / "partial"
    shutil.copytree(all_loky2, partial)
    (partial / "sweep.csv").unlink()
    text = write_reproduction(partial, tmp_path / "p.md", tmp_path / "pfig").read_text()
    assert "`sweep` (Sweep): **not finished in this run**" in text
    assert "## Table I" in text and "## Sweep" not in text


def _slice_files(tmp_path):
    """A 2-D slice as an NPY and as a PNG: the MNI T1 template's axial slice (2 mm)."""
    from PIL import Image as PILImage

    from liegeo import data

    a = data.mri_t1("slice", 2).array
    npy = tmp_path / "some_slice.npy"
    np.save(npy, a.astype(np.float32))
    png = tmp_path / "my_scan.png"
    PILImage.fromarray(np.clip(a, 0, 255).astype(np.uint8)).save(png)
    return npy, png


def test_image_option_runs_both_methods_on_the_users_png_and_npy(tmp_path):
    npy, png = _slice_files(tmp_path)
    out = tmp_path / "run"
    assert liegeo_main(["reproduce", "table1", "--fast", "--trials", "2", "--groups", "SL2",
                        "--image", str(npy), "--image", str(png), "--out", str(out)]) == 0
    rows = read_rows(out / "table1.csv")
    assert {r["group"] for r in rows} == {"SL2"}
    assert {r["image"] for r in rows} == {"some_slice", "my_scan"}
    for image in ("some_slice", "my_scan"):
        mine = [r for r in rows if r["image"] == image]
        assert {r["method"] for r in mine} == {"geometric", "local"}
        assert all(r["success"] for r in mine)


def test_image_option_keeps_the_other_dimensions_defaults_and_refuses_bad_files(tmp_path):
    from liegeo.reproduce.experiments import RunOptions, images_of

    npy, _ = _slice_files(tmp_path)
    opts = RunOptions(images=(str(npy),))
    assert images_of(opts, 2) == [("some_slice", str(npy))]
    assert [name for name, _ in images_of(opts, 3)] == ["mri_t1_crop", "itk_t1_head"]
    bad = tmp_path / "notes.txt"
    bad.write_text("not an image")
    out = subprocess.run([sys.executable, "-m", "liegeo", "reproduce", "table1", "--image",
                          str(bad), "--out", str(tmp_path / "x")], capture_output=True,
                         text=True)
    assert out.returncode == 2 and "--image" in out.stderr


def test_one_stopping_metric_on_the_users_slice(tmp_path):
    """`--fast --trials 4 --groups SL2 --image some_slice.npy`: both methods' median final
    diameter (mm, the displacement metric) within a factor 1.3 of each other."""
    npy, _ = _slice_files(tmp_path)
    out = tmp_path / "run"
    assert liegeo_main(["reproduce", "table1", "--fast", "--trials", "4", "--groups", "SL2",
                        "--image", str(npy), "--out", str(out)]) == 0
    rows = read_rows(out / "table1.csv")
    assert {r["image"] for r in rows} == {"some_slice"} and len(rows) == 4 * 3 * 2
    for setting in ("paper", "ours", "long"):
        med = {m: np.median([r["final_diameter_mm"] for r in rows
                             if r["setting"] == setting and r["method"] == m])
               for m in ("geometric", "local")}
        # each run stops at its first simplex below xtol (a contraction or a shrink
        # earlier: within about a factor 2 below it), so one rule gives medians within 1.3;
        # measured 1.02 (paper), 1.09 (ours), 0.96 (long)
        assert 1 / 1.3 < med["geometric"] / med["local"] < 1.3, setting
