"""Smoke run of benchmarks/bench_registration.py, liegeo side only (no SimpleITK, no dipy).

The benchmark is a script, not a timed test: this only proves that its code
paths run and produce sensible numbers on a small case — the MI evaluation
timing, a whole registration in a subprocess with its peak memory, the
scipy Nelder–Mead contender on liegeo's MI, the profile, and the report.
SimpleITK and dipy are not installed by ``make test``, so nothing here may
import them (checked at the end).
"""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from liegeo.image import Image

BENCH = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_registration.py"


@pytest.fixture(scope="module")
def bench():
    spec = importlib.util.spec_from_file_location("bench_registration", BENCH)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module        # dataclasses look their module up there
    spec.loader.exec_module(module)
    yield module
    sys.modules.pop(spec.name, None)


@pytest.fixture(scope="module")
def case(bench):
    """A 96×96 CT crop (0.862 mm) moved by 4° and 3 mm: small enough for seconds."""
    img = bench.ct_slice_256()
    small = Image(img.array[80:176, 80:176], img.spacing, "ct96")
    fixed, moving, truth = bench.make_case(small, bench.rigid_matrix(2, 4.0, 3.0))
    return bench.Case("ct96", fixed, moving, truth, "test crop")


def test_truth_is_built_independently(bench):
    # The truth matrices come from scipy's Rotation, not from the code measured.
    m = bench.rigid_matrix(3, 5.0, 5.0)
    angle = np.degrees(np.arccos((np.trace(m[:3, :3]) - 1) / 2))
    assert angle == pytest.approx(5.0, abs=1e-12)  # float round-off of arccos near 1
    assert np.linalg.norm(m[:3, 3]) == pytest.approx(5.0, abs=1e-12)  # round-off only
    assert np.linalg.det(bench.stretch_shear_2d(0.04, 0.04)[:2, :2]) == pytest.approx(1.0)


def test_displacement_error_against_a_translation(bench, case):
    # A pure 0.5 mm translation error displaces every voxel by exactly 0.5 mm.
    off = case.truth.copy()
    off[:2, 2] += [0.3, 0.4]
    assert bench.displacement_error(case, off) == pytest.approx(0.5, abs=1e-9)


def test_mi_row_and_profile(bench, case):
    row = bench._mi_row(case, order=1, sampling=None, repeats=2, peers=False)
    assert set(row["results"]) == {"liegeo"}
    mi_identity, mi_truth = row["values"]["liegeo"]
    assert mi_truth > mi_identity + 0.2       # the evaluation peaks at the known pose
    assert 0 < row["results"]["liegeo"]["min"] <= row["results"]["liegeo"]["wall"]
    prof = bench.profile(case, order=3, sampling=None, repeats=1)
    assert "interpolate (map_coordinates)" in prof["stages"]
    assert "interpolate, prefilter every call" in prof["variants"]
    assert all(v[0] > 0 for v in prof["stages"].values())


def test_registrations_and_report(bench, case, tmp_path):
    # scipy's Nelder–Mead on liegeo's MI, in this process.
    scipy_run = bench.run_contender(case, "scipy Nelder-Mead")
    assert scipy_run["error_mm"] < 0.1      # the 2-D accuracy target: 0.1 mm
    # liegeo in a worker subprocess, as the benchmark runs it (peak memory included).
    path = bench.save_case(case, tmp_path)
    rows = bench.registrations({case.name: path}, [(case.name, "liegeo geometric")], repeats=1)
    (row,) = rows
    assert row["error_mm"] < 0.1            # the 2-D accuracy target: 0.1 mm
    assert row["nfev"] > 10
    assert row["rss_peak_mb"] >= row["rss_before_mb"] > 10
    mi_rows = [bench._mi_row(case, order=3, sampling=None, repeats=1, peers=False)]
    text = bench.report("cmd", {"cores": 2}, ("0", "0"), [case], mi_rows, rows, [], 1.0)
    assert "| ct96 | liegeo geometric | 1 |" in text
    assert "## 1. One MI evaluation" in text


def test_seeded_repeats_pass_their_index_to_liegeo_default(bench, case, tmp_path,
                                                           monkeypatch):
    # bench_peers' repeats draw liegeo's voxel subsets anew (seed k for run k); other
    # benchmarks keep register's default seed 0 in every repeat.
    real, given = bench.register, []

    def spy(*args, **kwargs):
        given.append(kwargs["seed"])
        return real(*args, **kwargs)

    monkeypatch.setattr(bench, "register", spy)
    bench.run_contender(case, "liegeo default", seed=7)
    bench.run_contender(case, "liegeo default")
    assert given == [7, 0]
    seen = []

    def fake(path, contender, warm=False, seed=0):
        seen.append(seed)
        return {"seconds": 1.0, "nfev": 1, "error_mm": 0.1, "rss_before_mb": 1.0,
                "rss_peak_mb": 1.0}

    monkeypatch.setattr(bench, "in_subprocess", fake)
    plan = [(case.name, "liegeo default")]
    bench.registrations({case.name: tmp_path}, plan, repeats=3, seeds=True)
    bench.registrations({case.name: tmp_path}, plan, repeats=2)
    assert seen == [0, 1, 2, 0, 0]


def test_main_writes_the_report(bench, tmp_path):
    # The command-line wiring: cases built, machine described, report written (no part run).
    out = tmp_path / "PERFORMANCE.md"
    bench.main(["--quick", "--no-peers", "--parts", "", "--out", str(out)])
    text = out.read_text()
    assert "Machine: cores" in text and "`crop`: MNI T1 crop 128×128×70" in text


def test_the_liegeo_side_imports_no_peer():
    # Checked in a fresh interpreter: this test process may hold SimpleITK already (the
    # world-coordinate tests use it as their independent reference).
    code = (f"import importlib.util, sys; spec = importlib.util.spec_from_file_location("
            f"'bench_registration', {str(BENCH)!r}); m = importlib.util.module_from_spec(spec); "
            "sys.modules[spec.name] = m; spec.loader.exec_module(m); "
            "m.main(['--quick', '--no-peers', '--parts', '', '--out', sys.argv[1]]); "
            "print(sorted(p for p in ('SimpleITK', 'dipy', 'itk', 'ants') if p in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code, "/dev/null"], capture_output=True,
                         text=True, check=True)
    assert out.stdout.strip().splitlines()[-1] == "[]"


def test_the_speculative_replay_evaluates_what_each_schedule_asks(bench, case):
    # bench_speculative replays a registration's finest level: today's schedule must
    # evaluate exactly the points the engine evaluated, in order; the speculative one the
    # reflection and the inside contraction of every iteration, then the other points
    spec = importlib.util.spec_from_file_location(
        "bench_speculative", BENCH.with_name("bench_speculative.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    cost, iterations = module.record_finest(case)
    assert cost is not None and len(iterations) > 5
    for names, points in iterations:
        assert names[0] == "reflect" and set(names) <= set(points)
        assert "contract_inside" in points
    calls = []
    counting = lambda x: calls.append(np.asarray(x).copy()) or cost(x)  # noqa: E731
    module.today(counting, iterations)
    assert len(calls) == sum(len(names) for names, _ in iterations)
    np.testing.assert_array_equal(calls[0], iterations[0][1]["reflect"])
    calls.clear()
    module.speculative(counting, iterations)
    extra = sum(n not in ("reflect", "contract_inside") for names, _ in iterations
                for n in names)
    assert len(calls) == 2 * len(iterations) + extra
    # record_finest checks its inside contraction against the engine's where it was tried:
    # the check must have had something to compare
    assert any("contract_inside" in names for names, _ in iterations)
