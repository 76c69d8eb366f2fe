"""The peers' conventions in benchmarks/_peers.py (elastix, ANTs) and bench_peers.py's bookkeeping.

A peer's transform converted to liegeo's fixed→moving matrix must map points
as the truth does: checked piece by piece against independent references
(scipy's Rotation for ITK's Euler angles, liegeo's own physical grid for the
images' index→point maps) and end to end on an easy case. elastix and ANTs
are in the ``bench`` extra only: those tests skip without them (``make
test``); the bookkeeping tests run everywhere.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from liegeo.image import Image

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


def _volume():
    rng = np.random.default_rng(3)
    return Image(rng.random((5, 6, 7)).astype(np.float32), (0.5, 1.5, 2.0), "v")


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


# ---------------------------------------------------------------- elastix / ITK
def test_itk_image_puts_every_voxel_at_liegeo_s_physical_point(peers):
    itk = pytest.importorskip("itk")
    img = _volume()
    out = peers.itk_image(img)
    grid = img.physical_grid()
    for idx in [(0, 0, 0), (4, 5, 6), (1, 3, 2)]:
        # ITK indices are (x, y, z) = liegeo's array axes after the transpose
        p = out.TransformIndexToPhysicalPoint([int(i) for i in idx])
        np.testing.assert_allclose(list(p), grid[idx], atol=1e-12)
        assert out.GetPixel([int(i) for i in idx]) == img.array[idx]
    assert itk.size(out)[0] == img.shape[0]


def test_elastix_euler_matrix_matches_scipy_zxy_angles_about_the_centre(peers):
    pytest.importorskip("itk")
    angles = np.array([0.3, -0.2, 0.5])                   # about x, y, z (ITK's order)
    t, c = np.array([4.0, -2.0, 1.0]), np.array([10.0, 20.0, -5.0])
    m = peers.elastix_transform_matrix([*angles, *t], c)
    # ITK's Euler3DTransform (ComputeZYX off) is R = Rz · Rx · Ry: intrinsic "ZXY"
    R = Rotation.from_euler("ZXY", angles[[2, 0, 1]]).as_matrix()
    np.testing.assert_allclose(m[:3, :3], R, atol=1e-12)
    np.testing.assert_allclose(m[:3, 3], c + t - R @ c, atol=1e-12)
    m2 = peers.elastix_transform_matrix([0.4, 3.0, -1.0], [1.0, 2.0])
    c2, s2 = np.cos(0.4), np.sin(0.4)
    R2 = np.array([[c2, -s2], [s2, c2]])
    np.testing.assert_allclose(m2[:2, :2], R2, atol=1e-12)
    np.testing.assert_allclose(m2[:2, 2], [1.0, 2.0] + np.array([3.0, -1.0])
                               - R2 @ [1.0, 2.0], atol=1e-12)


# ------------------------------------------------------------------------ ANTs
def test_ants_image_puts_every_voxel_at_liegeo_s_physical_point(peers):
    ants = pytest.importorskip("ants")
    img = _volume()
    out = peers.ants_image(img)
    np.testing.assert_array_equal(out.numpy(), img.array)    # no transpose
    grid = img.physical_grid()
    for idx in [(0, 0, 0), (4, 5, 6), (1, 3, 2)]:
        p = ants.transform_index_to_physical_point(out, idx)
        np.testing.assert_allclose(p, grid[idx], atol=1e-6)  # ANTs reports float32 points


# ------------------------------------------------------------------ end to end
@pytest.fixture(scope="module")
def easy_case():
    # part of the same extra; looked up, not imported (test_bench_smoke checks that the
    # liegeo side of the benchmark imports no SimpleITK)
    if importlib.util.find_spec("SimpleITK") is None:
        pytest.skip("SimpleITK (bench extra) not installed")
    sys.path.insert(0, str(BENCH))
    br = _load("bench_registration")
    sys.path.remove(str(BENCH))
    return br, br.build_case("ct256")      # 10° and 8 mm on the 256² head CT


@pytest.mark.parametrize("tool", ["elastix_rigid", "ants_rigid"])
def test_a_peer_s_matrix_maps_points_like_the_truth(peers, easy_case, tool):
    pytest.importorskip("itk" if tool == "elastix_rigid" else "ants")
    br, case = easy_case
    out = getattr(peers, tool)(case.fixed, case.moving)
    # measured 0.005–0.008 mm for both; 0.1 mm is issue 4's 2-D accuracy target
    assert br.displacement_error(case, out["matrix"]) < 0.1
    # the other direction (moving→fixed) is far off at this truth: the test can fail
    assert br.displacement_error(case, np.linalg.inv(out["matrix"])) > 5.0


# ------------------------------------------------------------ smoke, liegeo only
def test_one_capture_run_and_the_report_without_peers(bp, tmp_path):
    row = bp._capture_one((bp.LIEGEO, 10.0, 3))
    assert row["error_mm"] < bp.SUCCESS_MM          # 10° and ≤ 30 mm: well inside capture
    part = {"command": "cmd", "date": "today", "loads": ("1", "2"), "minutes": 0.1,
            "rows": [row]}
    text = bp.section({"cores": 2}, None, part)
    assert "| liegeo default | 1/1 | " in text and "shared with other jobs" in text
    out = tmp_path / "P.md"
    bp.main(["--no-peers", "--parts", "", "--out", str(out)])
    assert "## 6. Against elastix and ANTs" in out.read_text()
