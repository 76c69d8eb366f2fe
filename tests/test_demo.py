"""The headless demo, run whole through its command line in fast mode (LIEGEO_FAST=1)."""

import math
import os
import subprocess
import sys

import matplotlib.image
import numpy as np
import pytest

from liegeo.cases import registration_errors
from liegeo.image import Image


def test_python_m_liegeo_demo_runs_everything(tmp_path):
    out = tmp_path / "demo-output"
    env = {**os.environ, "LIEGEO_FAST": "1", "MPLBACKEND": "Agg"}
    proc = subprocess.run([sys.executable, "-m", "liegeo", "demo", "--out", str(out)],
                          capture_output=True, text=True, env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    # progress bars go to stderr and name the stages and the MI
    assert "SE2+SL2 geometric" in proc.stderr and "SE3+SL3 local" in proc.stderr
    assert "MI" in proc.stderr
    table = (out / "table.txt").read_text()
    assert table.strip() in proc.stdout
    rows = [line.split() for line in table.splitlines()[2:]]
    assert len(rows) == 4
    by_case = {}
    for r in rows:
        case = "CT" if r[0] == "CT" else "MRI"
        # columns: case words…, method, iter, evals, seconds, mean, max, angle, transl
        method, nit, nfev, seconds, mean_mm = r[-8], int(r[-7]), int(r[-6]), float(r[-5]), \
            float(r[-4])
        assert method in ("geometric", "local")
        assert nfev > nit > 0 and seconds > 0
        by_case.setdefault(case, []).append(mean_mm)
    # The CT case starts > 10 mm off and is solved to the full accuracy even in
    # fast mode; the fast MRI case (4096 samples, one coarse level, 40
    # iterations per run) only has to land within about a 2 mm voxel.
    assert max(by_case["CT"]) < 0.2
    assert max(by_case["MRI"]) < 2.0
    for k in (1, 2):
        for kind in ("overlay", "convergence"):
            png = out / f"case{k}_{kind}.png"
            assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
            assert png.stat().st_size > 20_000           # a drawn figure, not an empty canvas
            pixels = matplotlib.image.imread(png)[..., :3]
            # not blank: the same bar as tests/test_viz.py (a few % ink, pixel std > 0.05)
            assert np.mean(np.any(pixels < 0.9, axis=-1)) > 0.02 and pixels.std() > 0.05


def test_quiet_flag_silences_the_progress_bars(tmp_path, monkeypatch):
    from liegeo import demo

    calls = []
    monkeypatch.setattr(demo, "run", lambda out, fast, progress: calls.append((out, fast,
                                                                               progress)))
    assert demo.main(["demo", "--out", str(tmp_path), "--quiet", "--fast"]) == 0
    assert calls == [(str(tmp_path), True, False)]
    with pytest.raises(SystemExit):
        demo.main(["dance"])


def test_error_measures_on_known_differences():
    fixed = Image(np.ones((5, 7)), spacing=(1.0, 2.0))
    truth = np.eye(3)
    shifted = np.eye(3)
    shifted[:2, 2] = [0.3, -0.4]
    e = registration_errors(shifted, truth, fixed, threshold=0.0)
    # a pure translation moves every voxel by |t| = 0.5 mm
    assert e["mean_mm"] == pytest.approx(0.5) and e["max_mm"] == pytest.approx(0.5)
    assert e["translation_mm"] == pytest.approx(0.5) and e["angle_deg"] == pytest.approx(0.0)
    th = math.radians(1.0)
    rot = np.array([[math.cos(th), -math.sin(th), 0], [math.sin(th), math.cos(th), 0],
                    [0, 0, 1]])
    e = registration_errors(rot, truth, fixed, threshold=0.0)
    assert e["angle_deg"] == pytest.approx(1.0, abs=1e-9)
    # the farthest voxel centre is at (2, 6) mm: displaced by 2 sin(th/2)·|x|
    assert e["max_mm"] == pytest.approx(2 * math.sin(th / 2) * math.hypot(2.0, 6.0))
