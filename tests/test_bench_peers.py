"""bench_peers.py's bookkeeping and the peer-free parts of benchmarks/_peers.py.

The conventions that need elastix or ANTs (``bench`` extra only) are checked by
``benchmarks/peer_conventions.py``, which ``bench_peers.py`` runs before it
measures: under ``make test`` they could only be skipped.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"


def _load(name):
    spec = importlib.util.spec_from_file_location(name, BENCH / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module        # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def peers():
    sys.path.insert(0, str(BENCH))
    yield _load("_peers")
    sys.path.remove(str(BENCH))


@pytest.fixture(scope="module")
def bp():
    sys.path.insert(0, str(BENCH))
    yield _load("bench_peers")
    sys.path.remove(str(BENCH))


# ------------------------------------------------------------- no peer needed
def test_matrix_from_points_reads_an_affine_map(peers):
    A = np.array([[1.0, 2.0, 0.5], [0.0, -1.0, 3.0], [2.0, 0.0, 1.0]])
    t = np.array([4.0, -5.0, 6.0])
    m = peers.matrix_from_points(lambda x: A @ np.asarray(x) + t, 3)
    np.testing.assert_allclose(m[:3, :3], A, atol=1e-15)   # exact arithmetic on 0/1 points
    np.testing.assert_allclose(m[:3, 3], t, atol=1e-15)
    np.testing.assert_array_equal(m[3], [0, 0, 0, 1])


def test_capture_truths_are_seeded_and_of_the_asked_size(bp):
    for deg in (10, 45, 90):
        m = bp.capture_truth(deg, 7)
        np.testing.assert_array_equal(m, bp.capture_truth(deg, 7))
        angle = Rotation.from_matrix(m[:3, :3]).magnitude()
        assert np.degrees(angle) == pytest.approx(deg, abs=1e-9)   # round-off only
        assert 0.0 <= np.linalg.norm(m[:3, 3]) <= bp.CAPTURE_MAX_MM
    assert not np.allclose(bp.capture_truth(45, 1), bp.capture_truth(45, 2))


def test_success_table_counts_errors_below_one_mm(bp):
    rows = [{"contender": "a", "degrees": 10, "error_mm": e} for e in (0.01, 0.99, 1.0, 40.0)]
    rows += [{"contender": "a", "degrees": 20, "error_mm": 0.5}]
    assert bp.success_table(rows) == {"a": {10: (2, 4), 20: (1, 1)}}


def test_the_section_replaces_only_its_own_text(bp, tmp_path):
    path = tmp_path / "P.md"
    path.write_text("# head\n\nkeep me\n")
    bp.write_section(path, f"{bp.BEGIN}\nfirst\n{bp.END}\n")
    path.write_text(path.read_text() + "\n## 7. someone else's\n")
    bp.write_section(path, f"{bp.BEGIN}\nsecond\n{bp.END}\n")
    text = path.read_text()
    assert "keep me" in text and "someone else's" in text and "second" in text
    assert "first" not in text and text.count(bp.BEGIN) == 1


# ------------------------------------------------------------ smoke, liegeo only
def test_one_capture_run_and_the_report_without_peers(bp, tmp_path):
    row = bp._capture_one((bp.LIEGEO, 10.0, 3))
    assert row["error_mm"] < bp.SUCCESS_MM          # 10° and ≤ 30 mm: well inside capture
    part = {"command": "cmd", "date": "today", "loads": ("1", "2"), "minutes": 0.1,
            "rows": [row]}
    text = bp.section({"cores": 2}, None, part)
    assert "| liegeo default | 1/1 | " in text and "may use both cores" in text
    out = tmp_path / "P.md"
    bp.main(["--no-peers", "--parts", "", "--out", str(out)])
    assert "## 6. Against elastix and ANTs" in out.read_text()


def test_speed_verdicts_judge_time_and_error_against_their_thresholds(bp):
    """Each speed target fires on its own threshold: the ratio and the error slack."""
    el = {"seconds": 1.0, "error_mm": 0.010}
    an = {"seconds": 3.0, "error_mm": 0.008}
    line = bp._speed_line("crop", {"seconds": 0.30, "error_mm": 0.0079}, el, an)
    assert "0.30× elastix" in line and line.count("met") == 3 and "not met" not in line
    # 0.34× misses the third, not the half; an error 0.0101 > elastix's misses the half too
    slow = bp._speed_line("crop", {"seconds": 0.34, "error_mm": 0.0101}, el, an)
    assert "≤ 0.5× elastix at equal or better error: not met" in slow
    assert "best of elastix and ANTs + 0.002 mm: not met" in slow
    # within the slack of the best (ANTs' 0.008 + 0.002) but worse than ANTs
    close = bp._speed_line("crop", {"seconds": 0.30, "error_mm": 0.0100}, el, an)
    assert "+ 0.002 mm: met" in close and "error ≤ ANTs: not met" in close
    # the big case has no ANTs row: its ratio target is 0.3
    big = bp._speed_line("head27m", {"seconds": 0.31, "error_mm": 0.001}, el, None)
    assert "≤ 0.3× elastix at an error ≤ elastix + 0.002 mm: not met" in big
    assert "ANTs" not in big


def test_an_unknown_capture_contender_is_refused_by_name_before_any_run(bp, capsys):
    # a name not in the capture's list used to reach a worker and end in a KeyError
    with pytest.raises(SystemExit) as stop:
        bp.main(["--parts", "2", "--contenders", "liegeo", "--out", "none"])
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert "no contender 'liegeo'" in err and "liegeo default" in err
