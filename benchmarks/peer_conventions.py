"""Self-check of the peers' conventions, run by ``bench_peers.py`` before it measures anything.

A peer's transform converted to liegeo's fixed→moving matrix must map points
as the truth does. elastix and ANTs are in the ``bench`` extra only, so these
checks live with the benchmark (which needs the peers anyway) instead of in
``make test``, where they could only be skipped: each is checked against an
independent reference (scipy's Rotation for ITK's Euler angles, liegeo's own
physical grid for the images' index→point maps) and end to end on an easy
case. Run alone: ``.venv/bin/python benchmarks/peer_conventions.py``.
"""

from __future__ import annotations

import _peers
import bench_registration as br
import numpy as np
from scipy.spatial.transform import Rotation

from liegeo.image import Image


def _volume() -> Image:
    rng = np.random.default_rng(3)
    return Image(rng.random((5, 6, 7)).astype(np.float32), (0.5, 1.5, 2.0), "v")


def check_itk_image() -> None:
    """Every voxel of ``_peers.itk_image`` sits at liegeo's physical point, with its value."""
    import itk

    img = _volume()
    out = _peers.itk_image(img)
    grid = img.physical_grid()
    for idx in [(0, 0, 0), (4, 5, 6), (1, 3, 2)]:
        # ITK indices are (x, y, z) = liegeo's array axes after the transpose
        p = out.TransformIndexToPhysicalPoint([int(i) for i in idx])
        np.testing.assert_allclose(list(p), grid[idx], atol=1e-12)
        assert out.GetPixel([int(i) for i in idx]) == img.array[idx]
    assert itk.size(out)[0] == img.shape[0]


def check_elastix_euler() -> None:
    """elastix's Euler parameters about its centre give scipy's intrinsic ZXY rotation."""
    angles = np.array([0.3, -0.2, 0.5])                   # about x, y, z (ITK's order)
    t, c = np.array([4.0, -2.0, 1.0]), np.array([10.0, 20.0, -5.0])
    m = _peers.elastix_transform_matrix([*angles, *t], c)
    # ITK's Euler3DTransform (ComputeZYX off) is R = Rz · Rx · Ry: intrinsic "ZXY"
    R = Rotation.from_euler("ZXY", angles[[2, 0, 1]]).as_matrix()
    np.testing.assert_allclose(m[:3, :3], R, atol=1e-12)
    np.testing.assert_allclose(m[:3, 3], c + t - R @ c, atol=1e-12)
    m2 = _peers.elastix_transform_matrix([0.4, 3.0, -1.0], [1.0, 2.0])
    c2, s2 = np.cos(0.4), np.sin(0.4)
    R2 = np.array([[c2, -s2], [s2, c2]])
    np.testing.assert_allclose(m2[:2, :2], R2, atol=1e-12)
    np.testing.assert_allclose(m2[:2, 2], [1.0, 2.0] + np.array([3.0, -1.0])
                               - R2 @ [1.0, 2.0], atol=1e-12)


def check_ants_image() -> None:
    """Every voxel of ``_peers.ants_image`` sits at liegeo's physical point (no transpose)."""
    import ants

    img = _volume()
    out = _peers.ants_image(img)
    np.testing.assert_array_equal(out.numpy(), img.array)
    grid = img.physical_grid()
    for idx in [(0, 0, 0), (4, 5, 6), (1, 3, 2)]:
        p = ants.transform_index_to_physical_point(out, idx)
        np.testing.assert_allclose(p, grid[idx], atol=1e-6)  # ANTs reports float32 points


def check_end_to_end() -> None:
    """On an easy case each peer's matrix maps points like the truth, and its inverse does not."""
    case = br.build_case("ct256")      # 10° and 8 mm on the 256² head CT
    for tool in ("elastix_rigid", "ants_rigid"):
        out = getattr(_peers, tool)(case.fixed, case.moving)
        # measured 0.005–0.008 mm for both; 0.1 mm is the registration tests' 2-D accuracy
        # target
        assert br.displacement_error(case, out["matrix"]) < 0.1, tool
        # the other direction (moving→fixed) is far off at this truth: the check can fail
        assert br.displacement_error(case, np.linalg.inv(out["matrix"])) > 5.0, tool


def check_all() -> None:
    """Every check above; raises AssertionError naming the first broken convention."""
    for check in (check_itk_image, check_elastix_euler, check_ants_image, check_end_to_end):
        check()


if __name__ == "__main__":
    check_all()
    print("peer conventions: all checks passed")
