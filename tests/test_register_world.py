"""One route: ``register(load(a), load(b))`` and ``liegeo register a b`` give the same answer in
the scanner's frame, whatever order the moving file stores its axes in.

The pair is built here with scipy alone from the MNI T1 head of liegeo.data: a fixed grid
and a moving grid whose array axes are permuted and one flipped (a reflection of the array
order; the same world positions) and turned 12° obliquely, the moving one showing the head
moved by a known rigid map of world (LPS) points. The references are that map and
SimpleITK, which reads the files and the ``.tfm`` on its own.
"""

import json

import numpy as np
import pytest
import SimpleITK as sitk
from helpers import grid_affine, resample_on_grid, write_nifti
from scipy.spatial.transform import Rotation

from liegeo import data, load, register
from liegeo.__main__ import main

#: NIfTI's RAS and ITK's LPS: x and y change sign.
F = np.diag([-1.0, -1.0, 1.0, 1.0])

#: Mean error over the head allowed for the known map: the command line's bar
#: (tests/test_cli_register.py); a captured registration of these 3 mm grids ends
#: within a few hundredths of a mm of the truth.
MEAN_ERROR_MM = 0.2

#: MNI T1 intensities (0–255) above this are head, not background.
HEAD = 30.0

#: The two routes run the same code on the same images with the same seeds, so they
#: agree to rounding (measured: bit for bit); 1e-9 mm leaves room for a different
#: order of floating-point sums between runs, nothing more.
SAME_MM = 1e-9


def write_lps_nifti(path, array, lps_grid):
    return write_nifti(path, array, F @ lps_grid)                # NIfTI stores RAS


@pytest.fixture(scope="module")
def permuted_pair(tmp_path_factory):
    """Fixed and moving NIfTI files (the moving one's axes permuted) and the true LPS map."""
    folder = tmp_path_factory.mktemp("permuted")
    src = data.mri_t1("volume", 2).array                         # whole head, 2 mm
    src_grid = grid_affine(np.eye(3), 2.0, src.shape, [0.0, 0.0, 0.0])
    head = np.array([0.0, 5.0, 0.0])
    truth = np.eye(4)                                            # 4.6° about the head, 6.2 mm
    truth[:3, :3] = Rotation.from_rotvec(np.deg2rad([2.0, 3.0, -2.5])).as_matrix()
    truth[:3, 3] = head - truth[:3, :3] @ head + [3.0, -4.0, 3.5]
    fixed_shape, moving_shape = (50, 58, 48), (52, 46, 56)
    fixed_grid = grid_affine(np.eye(3), 3.0, fixed_shape, head + [2.0, -1.0, 1.0])
    # array axis 0 along world z, axis 1 along −x, axis 2 along y (det −1: the array order
    # is a reflection of the fixed one's), all turned 12° about an oblique axis
    perm = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
    oblique = Rotation.from_rotvec(np.deg2rad(12.0) * np.array([0.6, 0.0, 0.8])).as_matrix()
    direction = oblique @ perm
    moving_grid = grid_affine(direction, (3.2, 3.0, 2.9), moving_shape, head + [-3.0, 2.0, 0.0])
    fixed = resample_on_grid(src, src_grid, fixed_grid, fixed_shape)
    # the head moved by `truth`: the moving voxel at world q shows the anatomy at truth⁻¹ q
    moving = resample_on_grid(src, src_grid, np.linalg.inv(truth) @ moving_grid, moving_shape)
    return (write_lps_nifti(folder / "fixed.nii.gz", fixed, fixed_grid),
            write_lps_nifti(folder / "moving.nii.gz", moving, moving_grid), truth)


def head_points_lps(fixed_path):
    """LPS positions of the fixed image's head voxels (every 5th), by SimpleITK."""
    img = sitk.ReadImage(fixed_path)
    kji = np.argwhere(sitk.GetArrayFromImage(img) > HEAD)[::5]
    return np.array([img.TransformIndexToPhysicalPoint([int(v) for v in p[::-1]])
                     for p in kji])


def mean_error(world, truth, points):
    """Mean distance (mm) between where ``world`` and ``truth`` send ``points`` (LPS)."""
    got = points @ world[:3, :3].T + world[:3, 3]
    return float(np.linalg.norm(got - (points @ truth[:3, :3].T + truth[:3, 3]), axis=1).mean())


@pytest.fixture(scope="module")
def both_routes(permuted_pair, tmp_path_factory):
    fixed_path, moving_path, truth = permuted_pair
    fixed, moving = load(fixed_path), load(moving_path)
    result = register(fixed, moving, "SE3", levels=(2, 1), progress=False)
    out = tmp_path_factory.mktemp("cli") / "result"
    assert main(["register", fixed_path, moving_path, "--levels", "2", "1", "--out", str(out),
                 "--quiet"]) == 0
    return result, fixed, moving, out, truth


@pytest.mark.slow
def test_the_python_route_is_right_in_the_scanner_frame_whatever_the_axis_order(
        both_routes, permuted_pair):
    result, fixed, moving, _, truth = both_routes
    assert np.linalg.det(moving.direction) * np.linalg.det(fixed.direction) < 0   # reflected
    assert result.converged, result.message
    assert result.reorder is not None and round(np.linalg.det(result.reorder)) == -1
    err = mean_error(result.to_world(fixed, moving), truth, head_points_lps(permuted_pair[0]))
    assert err <= MEAN_ERROR_MM, err


@pytest.mark.slow
def test_the_command_line_gives_the_python_route_s_matrix(both_routes, permuted_pair):
    result, fixed, moving, out, truth = both_routes
    record = json.loads((out / "transform.json").read_text())
    world = result.to_world(fixed, moving)
    np.testing.assert_allclose(record["liegeo_matrix"], result.matrix, rtol=0, atol=SAME_MM)
    np.testing.assert_allclose(record["world_matrix_lps"], world, rtol=0, atol=SAME_MM)
    assert record["start_used"] == result.init and record["init"] == ["shift", "moments"]
    np.testing.assert_allclose(record["start_matrix"], result.start, rtol=0, atol=SAME_MM)
    # SimpleITK reads the .tfm on its own: it maps head points as the known map does
    tfm = sitk.ReadTransform(str(out / "transform.tfm"))
    points = head_points_lps(permuted_pair[0])
    got = np.array([tfm.TransformPoint(p.tolist()) for p in points])
    err = np.linalg.norm(got - (points @ truth[:3, :3].T + truth[:3, 3]), axis=1).mean()
    assert err <= MEAN_ERROR_MM, err


def test_images_whose_axes_agree_are_not_reordered():
    # plain arrays (and images sharing their directions) search in their own coordinates
    a = data.mri_t1("slice", 2)
    result = register(a, a, "SE2", levels=(2,), progress=False, check_optimum=False)
    assert result.reorder is None and result.moving_axes == ((0, 1), (1, 1))
    assert result.init in ("shift", "moments")


def test_the_geometric_starts_read_the_files_orientation():
    # a 2-D slice and the same pixels placed turned by 20° and moved: "centre" turns the axes
    # as the files do, "scanner" takes world points to themselves, "shift" keeps the turn
    from liegeo.image import Image
    from liegeo.registration.start import initial_transform

    a = data.mri_t1("slice", 2)
    c, s = np.cos(np.deg2rad(20.0)), np.sin(np.deg2rad(20.0))
    turn = np.array([[c, -s], [s, c]])
    fixed = Image(a.array, a.spacing, direction=np.eye(2), origin=(-40.0, -50.0))
    moving = Image(a.array, a.spacing, direction=turn, origin=(10.0, -30.0))
    centre = initial_transform(fixed, moving, "centre")
    np.testing.assert_allclose(centre, np.block([[turn.T, np.zeros((2, 1))], [0, 0, 1]]),
                               atol=1e-12)
    # world p = origin + direction · (spacing · index); centred x = spacing · index − half
    half = (np.array(a.shape) - 1) / 2 * np.array(a.spacing)
    x_f = np.array([7.0, -12.0])
    p = np.array(fixed.origin) + x_f + half
    x_m = turn.T @ (p - np.array(moving.origin)) - half
    scanner = initial_transform(fixed, moving, "scanner")
    np.testing.assert_allclose(scanner[:2, :2] @ x_f + scanner[:2, 2], x_m, atol=1e-9)
    shift = initial_transform(fixed, moving, "shift")
    np.testing.assert_allclose(shift[:2, :2], turn.T, atol=1e-12)


@pytest.mark.slow
def test_the_reordering_is_saved_and_the_explorer_shows_the_moving_image_as_passed(
        both_routes, tmp_path):
    from liegeo.registration import RegistrationResult
    from liegeo.widgets import transforms_per_iteration

    result = both_routes[0]
    result.save(tmp_path / "r.npz")
    back = RegistrationResult.load(tmp_path / "r.npz")
    np.testing.assert_array_equal(back.reorder, result.reorder)
    np.testing.assert_array_equal(back.start, result.start)
    assert back.init == result.init and back.moving_axes == result.moving_axes
    # the matrices per iteration are in the moving image's own coordinates, as matrix is
    # (the last one is the final simplex's best vertex: the result, to rounding)
    np.testing.assert_allclose(transforms_per_iteration(result)[-1], result.matrix,
                               rtol=0, atol=1e-9)
