"""``python -m liegeo register-many``: a CSV of pairs in, ``register``'s folders and one summary
row per pair out; resumable; the same rows on loky and on Dask.

The reference for a pair's folder is ``python -m liegeo register`` itself, run here on the
same files; the pairs are small PNGs of an analytic scene (Gaussian blobs) moved by known
rigid maps, so every run takes a fraction of a second.
"""

import csv
import json
import pathlib
import shutil

import numpy as np
import pytest
from PIL import Image as PILImage

from liegeo import cli_batch
from liegeo.__main__ import main

#: Register's options for every run here: one level (the 48×48 images need no pyramid).
FAST = ["--levels", "1", "--quiet"]

#: The files ``register --out`` writes for a 2-D pair.
FILES = ["history.npz", "history.run0.npz", "moving_resampled.png", "overlay.png",
         "transform.json", "transform.tfm"]


def _scene(rows, cols):
    rng = np.random.default_rng(0)
    centres, widths = rng.uniform(8, 40, (8, 2)), rng.uniform(3, 7, 8)
    heights = rng.uniform(80, 200, 8)
    v = sum(h * np.exp(-((rows - a) ** 2 + (cols - b) ** 2) / (2 * w ** 2))
            for (a, b), w, h in zip(centres, widths, heights, strict=True))
    return np.clip(v, 0, 255).astype(np.uint8)


@pytest.fixture(scope="module")
def pairs_csv(tmp_path_factory):
    """pairs.csv: a (3°, 1.8 mm), bad (its moving file missing), b (−4°, 2.2 mm)."""
    folder = tmp_path_factory.mktemp("pairs")
    n = 48
    r, q = np.mgrid[0:n, 0:n].astype(float)
    PILImage.fromarray(_scene(r, q)).save(folder / "fixed.png")
    c = (n - 1) / 2
    for name, deg, (t0, t1) in (("a", 3.0, (1.5, -1.0)), ("b", -4.0, (-1.0, 2.0))):
        s, k = np.sin(np.radians(deg)), np.cos(np.radians(deg))
        PILImage.fromarray(_scene(k * (r - c) - s * (q - c) + c - t0,
                                  s * (r - c) + k * (q - c) + c - t1)).save(folder / f"{name}.png")
    path = folder / "pairs.csv"
    path.write_text("fixed,moving,name,group\nfixed.png,a.png,a,control\n"
                    "fixed.png,missing.png,bad,control\nfixed.png,b.png,b,patient\n")
    return path


def rows_of(out):
    with open(out / "summary.csv", newline="") as f:
        return list(csv.DictReader(f))


def without_times(rows):
    return [{k: v for k, v in row.items() if k != "seconds"} for row in rows]


@pytest.fixture(scope="module")
def first_run(pairs_csv, tmp_path_factory):
    out = tmp_path_factory.mktemp("batch") / "out"
    status = main(["register-many", str(pairs_csv), "--out", str(out), "--jobs", "1", *FAST])
    return status, out


def test_a_bad_pair_is_its_row_s_error_and_the_others_complete(first_run):
    status, out = first_run
    assert status == 1                                   # one pair failed
    rows = rows_of(out)
    assert list(rows[0]) == list(cli_batch.COLUMNS)
    assert [(r["name"], r["group"]) for r in rows] == [("a", "control"), ("bad", "control"),
                                                       ("b", "patient")]
    bad = rows[1]
    assert "MOVING" in bad["error"] and "missing.png" in bad["error"]
    assert all(bad[c] == "" for c in ("mi_before", "mi_after", "iterations", "converged"))
    assert not (out / "bad").exists()
    for row in (rows[0], rows[2]):
        assert row["error"] == "" and row["converged"] == "True"
        assert float(row["mi_after"]) > float(row["mi_before"]) and int(row["iterations"]) > 5
        assert sorted(f.name for f in (out / row["name"]).iterdir()) == FILES
        record = json.loads((out / row["name"] / "transform.json").read_text())
        # the row is transform.json's numbers, not a second measurement
        assert (repr(record["mi_before"]), repr(record["mi_after"]), str(record["iterations"])
                ) == (row["mi_before"], row["mi_after"], row["iterations"])
    assert sorted(f.name for f in out.iterdir()) == ["a", "b", "register-many.json",
                                                     "summary.csv"]    # no staging left


def test_a_pair_s_folder_is_what_register_writes(first_run, pairs_csv, tmp_path):
    _, out = first_run
    folder = pairs_csv.parent
    assert main(["register", str(folder / "fixed.png"), str(folder / "a.png"),
                 "--out", str(tmp_path / "a"), *FAST]) == 0
    ours = json.loads((out / "a" / "transform.json").read_text())
    theirs = json.loads((tmp_path / "a" / "transform.json").read_text())
    assert sorted(f.name for f in (tmp_path / "a").iterdir()) == FILES
    assert ours.pop("seconds") > 0 and theirs.pop("seconds") > 0
    # wall-clock seconds per step, as "seconds": the same steps, not the same times
    assert ours.pop("timings_s").keys() == theirs.pop("timings_s").keys()
    assert ours == theirs                                # every matrix, MI, option, path
    np.testing.assert_array_equal(np.asarray(PILImage.open(out / "a" / "moving_resampled.png")),
                                  np.asarray(PILImage.open(tmp_path / "a" /
                                                           "moving_resampled.png")))


def test_without_a_terminal_each_pair_is_one_line(pairs_csv, tmp_path, capsys):
    assert main(["register-many", str(pairs_csv), "--out", str(tmp_path / "o"), "--jobs", "1",
                 "--levels", "1"]) == 1
    err = capsys.readouterr().err.splitlines()
    pairs = [e for e in err if e.startswith("liegeo register-many: [")]
    assert [e.split("] ")[1].split(":")[0] for e in pairs] == ["a", "bad", "b"]
    assert "[2/3] bad: error: MOVING" in pairs[1]
    assert "MI" in pairs[0] and "iterations" in pairs[0]


def _spy_on_pairs(monkeypatch, fail_on=None):
    """Record the pairs run_pair is asked for (this process: --jobs 1); optionally stop the
    batch (KeyboardInterrupt) when it reaches ``fail_on``."""
    from liegeo import cli_register

    asked, real = [], cli_register.run_pair

    def spy(args):
        name = pathlib.Path(args.out).name
        if name == fail_on:
            raise KeyboardInterrupt
        asked.append(name)
        return real(args)

    monkeypatch.setattr(cli_register, "run_pair", spy)
    return asked


def test_a_rerun_registers_only_what_is_missing(first_run, pairs_csv, tmp_path, monkeypatch):
    out = tmp_path / "out"
    shutil.copytree(first_run[1], out)
    stamps = {f.name: f.stat().st_mtime_ns for f in (out / "a").iterdir()}
    before = rows_of(out)
    shutil.rmtree(out / "b")
    asked = _spy_on_pairs(monkeypatch)
    args = ["register-many", str(pairs_csv), "--out", str(out), "--jobs", "1", *FAST]
    assert main(args) == 1
    assert asked == ["bad", "b"]                # b deleted; bad failed before, so tried again
    assert {f.name: f.stat().st_mtime_ns for f in (out / "a").iterdir()} == stamps
    assert rows_of(out)[0] == before[0]                           # a's row kept as it was
    assert without_times(rows_of(out)) == without_times(before)   # b's recomputed alike
    asked.clear()
    assert main(args) == 1
    assert asked == ["bad"]                                       # nothing else left to do
    # a pair whose moving file is now another one is not complete any more
    other = pairs_csv.parent / "other.csv"
    other.write_text(pairs_csv.read_text().replace("a.png,a", "b.png,a"))
    asked.clear()
    assert main(["register-many", str(other), "--out", str(out), "--jobs", "1", *FAST]) == 1
    assert asked == ["a", "bad"]


def test_a_batch_stopped_half_way_loses_only_the_pair_in_flight(pairs_csv, tmp_path,
                                                                 monkeypatch):
    out = tmp_path / "out"
    _spy_on_pairs(monkeypatch, fail_on="b")
    with pytest.raises(KeyboardInterrupt):
        main(["register-many", str(pairs_csv), "--out", str(out), "--jobs", "1", *FAST])
    assert [r["name"] for r in rows_of(out)] == ["a", "bad"]     # written as each ended
    assert not (out / "b").exists() and not list(out.glob(".*"))
    monkeypatch.undo()
    asked = _spy_on_pairs(monkeypatch)
    assert main(["register-many", str(pairs_csv), "--out", str(out), "--jobs", "1",
                 *FAST]) == 1
    assert asked == ["bad", "b"]


def test_loky_processes_and_dask_give_the_same_rows(first_run, pairs_csv, tmp_path):
    pytest.importorskip("distributed")
    expected = without_times(rows_of(first_run[1]))      # loky, one job, in this process
    for backend, name in (("loky", "processes"), ("dask", "dask")):
        out = tmp_path / name
        assert main(["register-many", str(pairs_csv), "--out", str(out), "--jobs", "2",
                     "--backend", backend, *FAST]) == 1
        assert without_times(rows_of(out)) == expected, backend
        record = json.loads((out / "b" / "transform.json").read_text())
        first = json.loads((first_run[1] / "b" / "transform.json").read_text())
        assert record["liegeo_matrix"] == first["liegeo_matrix"], backend     # the same bits


def test_an_existing_dask_scheduler_with_two_threads_a_worker_gives_the_same_rows(
        first_run, pairs_csv, tmp_path):
    distributed = pytest.importorskip("distributed")
    expected = without_times(rows_of(first_run[1]))
    # a worker of two threads in this process: two pairs may start at once there
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  dashboard_address=None) as cluster:
        out = tmp_path / "o"
        assert main(["register-many", str(pairs_csv), "--out", str(out), "--backend", "dask",
                     "--scheduler", cluster.scheduler_address, *FAST]) == 1
    assert without_times(rows_of(out)) == expected


# ------------------------------------------------------------------ refusals
def test_another_run_s_options_are_refused(first_run, pairs_csv, capsys):
    status = main(["register-many", str(pairs_csv), "--out", str(first_run[1]), "--jobs", "1",
                   "--levels", "2", "1", "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 1 and len(err) == 1 and "other options (levels)" in err[0]


@pytest.mark.parametrize("text, message", [
    ("fixed,moved\na.png,b.png\n", "header must name the columns fixed, moving"),
    ("fixed,moving,site\na.png,b.png,x\n", "header must name"),
    ("fixed,moving\n", "lists no pair"),
    ("", "is empty"),
    ("fixed,moving\na.png,\n", "line 2 has no moving path"),
    ("fixed,moving\na.png,x/b.png\nc.png,y/b.png\n", "names must be unique"),
    ("fixed,moving,name\na.png,b.png,../up\n", "not a plain folder name"),
    ("fixed,moving,name\na.png,b.png,summary.csv\n", "not a plain folder name"),
])
def test_a_malformed_pairs_csv_is_one_line(tmp_path, capsys, text, message):
    path = tmp_path / "pairs.csv"
    path.write_text(text)
    assert main(["register-many", str(path), "--out", str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err


def test_names_default_to_the_moving_file_and_paths_to_the_csv_s_folder(tmp_path):
    (tmp_path / "pairs.csv").write_text(
        "moving,fixed\nsub-01/T1w.nii.gz,template.nii.gz\n/data/sub-02_T1w.nii,t.nii\n")
    a, b = cli_batch.read_pairs(tmp_path / "pairs.csv")
    assert (a.name, a.fixed, a.moving, a.group) == (
        "T1w", str(tmp_path / "template.nii.gz"), str(tmp_path / "sub-01" / "T1w.nii.gz"), "")
    assert (b.name, b.moving) == ("sub-02_T1w", "/data/sub-02_T1w.nii")


def test_the_command_is_listed_and_a_missing_out_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as info:
        main(["register-many", "pairs.csv"])
    assert info.value.code == 2 and "--out" in capsys.readouterr().err
    with pytest.raises(SystemExit) as info:
        main(["--help"])
    assert info.value.code == 0 and "register-many" in capsys.readouterr().out


def test_a_pair_s_warnings_are_its_row_s_warning_as_register_prints_them(pairs_csv, tmp_path,
                                                                       capsys):
    # pair a as NPY files, the moving one with two NaN voxels: loading it warns (they
    # are masked out), and that is all that goes wrong
    for name, source in (("fixed.npy", "fixed.png"), ("holes.npy", "a.png")):
        array = np.asarray(PILImage.open(pairs_csv.parent / source), dtype=float)
        array[0, :2] = np.nan if name == "holes.npy" else array[0, :2]
        np.save(tmp_path / name, array)
    (tmp_path / "pairs.csv").write_text("fixed,moving\nfixed.npy,holes.npy\n")
    assert main(["register-many", str(tmp_path / "pairs.csv"), "--out", str(tmp_path / "o"),
                 "--jobs", "1", *FAST]) == 0
    (row,) = rows_of(tmp_path / "o")
    assert row["name"] == "holes" and row["error"] == "" and row["converged"] == "True"
    capsys.readouterr()
    assert main(["register", str(tmp_path / "fixed.npy"), str(tmp_path / "holes.npy"),
                 "--out", str(tmp_path / "r"), *FAST]) == 0
    printed = [e.split("warning: ", 1)[1] for e in capsys.readouterr().err.splitlines()
               if e.startswith("liegeo register: warning: ")]
    assert printed and "2 of" in row["warning"] and row["warning"] == " | ".join(printed)
