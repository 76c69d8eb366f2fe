"""``python -m liegeo register``: own scans in, files other tools open out.

The reference is SimpleITK (reading the images, the .tfm and resampling with
it) and a pair of NIfTI files built here with scipy alone: the MNI T1 head of
liegeo.data sampled on two grids with different oblique orientations, voxel
sizes and origins, the moving one showing the head moved by a known rigid map
of world (scanner) coordinates.
"""

import json
import subprocess
import sys

import nibabel
import numpy as np
import pytest
import SimpleITK as sitk
from helpers import grid_affine, resample_on_grid, write_nifti
from PIL import Image as PILImage
from scipy.ndimage import map_coordinates
from scipy.spatial.transform import Rotation

from liegeo import data
from liegeo.__main__ import build_parser, main
from liegeo.registration import RegistrationResult

#: NIfTI's RAS and ITK's LPS: x and y change sign.
F = np.diag([-1.0, -1.0, 1.0, 1.0])

#: The accuracy required of the registration: mean error over the head.
MEAN_ERROR_MM = 0.2

#: MNI T1 intensities (0-255) above this are head, not background.
HEAD = 30.0


def oblique_affine(rotvec_deg, spacing, shape, centre):
    """RAS voxel→world affine of a grid of ``shape`` whose centre is at ``centre`` (mm)."""
    return grid_affine(Rotation.from_rotvec(np.deg2rad(rotvec_deg)).as_matrix(), spacing, shape,
                       centre)


@pytest.fixture(scope="module")
def oblique_pair(tmp_path_factory):
    """Fixed and moving NIfTI files and the true fixed→moving world map (RAS)."""
    folder = tmp_path_factory.mktemp("pair")
    src = data.mri_t1("volume", 2).array                       # whole head, 2 mm
    src_affine = np.diag([2.0, 2.0, 2.0, 1.0])
    src_affine[:3, 3] = -(np.asarray(src.shape) - 1)            # centred on the array
    head = np.array([0.0, 5.0, 0.0])
    truth = np.eye(4)                                           # 5.4° about the head, 7.7 mm
    truth[:3, :3] = Rotation.from_rotvec(np.deg2rad([3.0, -4.0, 2.0])).as_matrix()
    truth[:3, 3] = head - truth[:3, :3] @ head + [4.0, -3.0, 5.0]
    fixed_shape, moving_shape = (62, 74, 64), (68, 70, 62)
    fixed_affine = oblique_affine([10.0, 0.0, 5.0], (3.0, 3.0, 3.0), fixed_shape,
                                  head + [3.0, -2.0, 1.0])
    moving_affine = oblique_affine([-8.0, 12.0, 0.0], (2.8, 3.2, 3.0), moving_shape,
                                   head + [-5.0, 4.0, 2.0])
    fixed = resample_on_grid(src, src_affine, fixed_affine, fixed_shape)
    # the head moved by `truth`: the moving voxel at world q shows the anatomy at truth⁻¹ q
    moving = resample_on_grid(src, src_affine, np.linalg.inv(truth) @ moving_affine, moving_shape)
    return (write_nifti(folder / "fixed.nii.gz", fixed, fixed_affine),
            write_nifti(folder / "moving.nii.gz", moving, moving_affine), truth)


@pytest.fixture(scope="module")
def registered(oblique_pair, tmp_path_factory):
    fixed, moving, truth = oblique_pair
    out = tmp_path_factory.mktemp("run") / "result"
    import contextlib
    import io

    stdout = io.StringIO()
    with contextlib.redirect_stdout(stdout):
        status = main(["register", fixed, moving, "--out", str(out), "--quiet"])
    return status, stdout.getvalue(), out, fixed, moving, F @ truth @ F


def head_points_lps(fixed_path):
    """LPS positions of the fixed image's head voxels (every 5th), by SimpleITK."""
    img = sitk.ReadImage(fixed_path)
    kji = np.argwhere(sitk.GetArrayFromImage(img) > HEAD)[::5]
    return np.array([img.TransformIndexToPhysicalPoint([int(v) for v in p[::-1]])
                     for p in kji])


def blob_pair(folder, truth):
    """Two small oblique NIfTI grids of one analytic scene (twelve Gaussian blobs, RAS mm),
    the moving one showing it moved by ``truth`` (RAS): sampled, never resampled."""
    rng = np.random.default_rng(0)
    centres, widths = rng.uniform(-12, 12, (12, 3)), rng.uniform(3, 6, 12)
    heights = rng.uniform(50, 100, 12)
    paths = []
    for name, rotvec, spacing, shape, centre, anatomy in (
            ("fixed", [20, -10, 35], (1.5, 1.6, 1.8), (22, 20, 18), [1, -2, 0.5], np.eye(4)),
            ("moving", [-15, 25, 5], (1.7, 1.5, 1.6), (20, 22, 19), [-1, 1, 2],
             np.linalg.inv(truth))):
        affine = oblique_affine(rotvec, spacing, shape, centre)
        to_scene = anatomy @ affine        # the moving voxel at world q shows truth⁻¹ q
        world = to_scene[:3, :3] @ np.indices(shape).reshape(3, -1) + to_scene[:3, 3:]
        d2 = ((world[None] - centres[:, :, None]) ** 2).sum(axis=1)
        values = (heights[:, None] * np.exp(-d2 / (2 * widths[:, None] ** 2))).sum(axis=0)
        paths.append(write_nifti(folder / f"{name}.nii.gz",
                                 values.reshape(shape).astype(np.float32), affine))
    return paths


def test_the_ras_matrix_is_the_lps_one_seen_from_both_sides(tmp_path, capsys):
    # RAS = F·LPS·F: fixed points come in as RAS (F to LPS), moving points go out as RAS
    # (F back). Converting one side only (F·LPS) flips the rotation block's first two rows.
    truth = np.eye(4)                                      # 7.1° and 3.9 mm, RAS
    truth[:3, :3] = Rotation.from_rotvec(np.deg2rad([4.0, -3.0, 5.0])).as_matrix()
    truth[:3, 3] = [2.0, -3.0, 1.5]
    fixed, moving = blob_pair(tmp_path, truth)
    out = tmp_path / "out"
    assert main(["register", fixed, moving, "--init", "scanner", "--levels", "1",
                 "--out", str(out), "--quiet"]) == 0
    record = json.loads((out / "transform.json").read_text())
    lps, ras = np.array(record["world_matrix_lps"]), np.array(record["world_matrix_ras"])
    np.testing.assert_allclose(ras, F @ lps @ F, rtol=0, atol=1e-12)   # one product apart
    # and each is the hand-made truth in its frame: this smooth pair registers to ~0.01 mm
    # and 1e-3 in the rotation block (measured); 0.1 mm and 0.005 leave room for rounding
    # elsewhere, while a one-sided conversion is ≈ 2 off in four rotation entries
    for got, want in ((ras, truth), (lps, F @ truth @ F)):
        np.testing.assert_allclose(got[:3, :3], want[:3, :3], atol=5e-3)
        np.testing.assert_allclose(got[:3, 3], want[:3, 3], atol=0.1)
        np.testing.assert_array_equal(got[3], [0.0, 0.0, 0.0, 1.0])
    tfm = sitk.AffineTransform(sitk.ReadTransform(str(out / "transform.tfm")))
    np.testing.assert_allclose(np.reshape(tfm.GetMatrix(), (3, 3)), lps[:3, :3], atol=1e-12)
    np.testing.assert_allclose(tfm.GetTranslation(), lps[:3, 3], atol=1e-12)


@pytest.mark.slow
def test_the_tfm_maps_fixed_lps_points_as_the_true_map_does(registered):
    status, stdout, out, fixed, _, truth_lps = registered
    assert status == 0
    tfm = sitk.ReadTransform(str(out / "transform.tfm"))
    p = head_points_lps(fixed)
    assert len(p) > 5000
    got = np.array([tfm.TransformPoint(x.tolist()) for x in p])
    err = np.linalg.norm(got - (p @ truth_lps[:3, :3].T + truth_lps[:3, 3]), axis=1)
    assert err.mean() <= MEAN_ERROR_MM, (err.mean(), err.max())
    assert "MI" in stdout and "iterations" in stdout and "transform.tfm" in stdout


@pytest.mark.slow
def test_simpleitk_resampling_with_the_tfm_lines_up_as_the_truth_does(registered):
    _, _, out, fixed, moving, truth_lps = registered
    f, m = sitk.ReadImage(fixed, sitk.sitkFloat32), sitk.ReadImage(moving, sitk.sitkFloat32)
    true_tfm = sitk.AffineTransform(3)
    true_tfm.SetMatrix(truth_lps[:3, :3].ravel().tolist())
    true_tfm.SetTranslation(truth_lps[:3, 3].tolist())
    ours = sitk.ReadTransform(str(out / "transform.tfm"))
    a = sitk.GetArrayFromImage(f)
    head = a > HEAD

    def mismatch(tfm):
        r = sitk.GetArrayFromImage(sitk.Resample(m, f, tfm, sitk.sitkLinear, 0.0))
        return float(np.mean(np.abs(r[head] - a[head])))

    with_truth, with_ours = mismatch(true_tfm), mismatch(ours)
    unregistered = mismatch(sitk.AffineTransform(3))
    # the residual with the truth is interpolation (the pair was resampled from one
    # source); ours within 1 % of it (measured 6.367 vs 6.365, 38.6 unregistered)
    assert with_ours <= 1.01 * with_truth, (with_ours, with_truth, unregistered)
    assert unregistered > 3 * with_truth                  # so the comparison means something


@pytest.mark.slow
def test_the_other_outputs_open_in_other_tools(registered):
    _, _, out, fixed, _, truth_lps = registered
    assert sorted(f.name for f in out.iterdir() if ".run" not in f.name) == [
        "history.npz", "moving_resampled.nii.gz", "overlay.png", "transform.json",
        "transform.tfm"]
    record = json.loads((out / "transform.json").read_text())
    assert record["group"] == "SE3" and record["method"] == "geometric"
    assert record["mi_after"] > record["mi_before"]
    assert record["versions"]["liegeo"] and record["versions"]["numpy"]
    lps, ras = np.array(record["world_matrix_lps"]), np.array(record["world_matrix_ras"])
    np.testing.assert_allclose(ras, F @ lps @ F)
    tfm = sitk.AffineTransform(sitk.ReadTransform(str(out / "transform.tfm")))
    np.testing.assert_allclose(np.reshape(tfm.GetMatrix(), (3, 3)), lps[:3, :3], atol=1e-12)
    # the resampled moving image has the fixed image's grid and lines up with it
    res, ref = nibabel.load(out / "moving_resampled.nii.gz"), nibabel.load(fixed)
    np.testing.assert_allclose(res.affine, ref.affine, atol=1e-4)
    a, b = ref.get_fdata(), res.get_fdata()
    head = a > HEAD
    assert np.corrcoef(a[head], b[head])[0, 1] > 0.98
    loaded = RegistrationResult.load(out / "history.npz")
    assert loaded.nit == record["iterations"]
    with PILImage.open(out / "overlay.png") as png:
        assert png.size[0] > 500 and png.size[1] > 300
    assert not list(out.parent.glob(".result.partial-*"))          # no staging left


# ------------------------------------------------------------------ 2-D
@pytest.fixture(scope="module")
def png_pair(tmp_path_factory):
    """BrainWeb T1 and PD slices; the PD moved by 4° and (3, −2) mm in ITK's plane."""
    folder = tmp_path_factory.mktemp("png")
    t1, pd = data.brainweb_t1(), data.brainweb_pd()
    truth = np.eye(3)                                     # on (x, y) = (column, row), mm
    c = (np.array(pd.shape[::-1]) - 1) / 2
    truth[:2, :2] = Rotation.from_euler("z", 4, degrees=True).as_matrix()[:2, :2]
    truth[:2, 2] = c - truth[:2, :2] @ c + [3.0, -2.0]
    rows, cols = np.indices(pd.shape).reshape(2, -1)
    # moving pixel at q shows the anatomy at truth⁻¹ q
    x = np.linalg.inv(truth) @ np.vstack([cols, rows, np.ones_like(rows)])
    moved = map_coordinates(pd.array, [x[1], x[0]], order=3, mode="constant").reshape(pd.shape)
    PILImage.fromarray(t1.array.astype(np.uint8)).save(folder / "t1.png")
    PILImage.fromarray(np.clip(np.rint(moved), 0, 255).astype(np.uint8)).save(folder / "pd.png")
    return str(folder / "t1.png"), str(folder / "pd.png"), truth


@pytest.mark.parametrize("init", ["centre", "moments"])
def test_two_pngs_register_and_the_2d_tfm_maps_as_itk_sees_them(png_pair, tmp_path, capsys,
                                                                 init):
    fixed, moving, truth = png_pair
    out = tmp_path / "r2"
    assert main(["register", fixed, moving, "--init", init, "--out", str(out), "--quiet"]) == 0
    record = json.loads((out / "transform.json").read_text())
    assert record["init"] == init and record["finest_samples"] == "edges"
    tfm = sitk.ReadTransform(str(out / "transform.tfm"))
    img = sitk.ReadImage(fixed)
    yx = np.argwhere(sitk.GetArrayFromImage(img) > HEAD)[::5]
    p = np.array([img.TransformIndexToPhysicalPoint([int(v) for v in q[::-1]]) for q in yx])
    got = np.array([tfm.TransformPoint(q.tolist()) for q in p])
    err = np.linalg.norm(got - (p @ truth[:2, :2].T + truth[:2, 2]), axis=1)
    # the bar for volumes also holds on 1 mm pixels (measured 0.085 mm)
    assert err.mean() <= MEAN_ERROR_MM, err.mean()
    with PILImage.open(out / "moving_resampled.png") as png:
        assert png.size == PILImage.open(fixed).size


# ----------------------------------------------------------- failures
def run_failing(argv, capsys):
    status = main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    return status, err


def test_a_missing_file_is_one_line_and_status_1(tmp_path, capsys, png_pair):
    status, err = run_failing(["register", str(tmp_path / "nope.nii.gz"), png_pair[1],
                               "--out", str(tmp_path / "o"), "--quiet"], capsys)
    assert status == 1 and len(err) == 1
    assert err[0].startswith("liegeo register: error: FIXED: no file or folder at")
    assert not (tmp_path / "o").exists()


def test_an_unreadable_file_is_one_line_and_status_1(tmp_path, capsys, png_pair):
    bad = tmp_path / "bad.nii.gz"
    bad.write_bytes(b"\x1f\x8b garbage, not a NIfTI")
    status, err = run_failing(["register", png_pair[0], str(bad), "--out", str(tmp_path / "o"),
                               "--quiet"], capsys)
    assert status == 1 and len(err) == 1
    assert "MOVING:" in err[0] and "expected a complete NIfTI" in err[0]
    assert not (tmp_path / "o").exists()


def test_images_of_different_dimension_are_refused(tmp_path, capsys, png_pair, oblique_pair):
    status, err = run_failing(["register", oblique_pair[0], png_pair[1], "--out",
                               str(tmp_path / "o"), "--quiet"], capsys)
    assert status == 1 and len(err) == 1
    assert "FIXED is 3-D (62, 74, 64) but MOVING is 2-D" in err[0]


def test_images_that_do_not_overlap_are_refused(tmp_path, capsys, oblique_pair):
    far = tmp_path / "far.nii.gz"
    img = nibabel.load(oblique_pair[1])
    shifted = img.affine.copy()
    shifted[:3, 3] += [5000.0, 0.0, 0.0]                   # 5 m away in the scanner
    write_nifti(far, np.asarray(img.dataobj, dtype=np.float32), shifted)
    status, err = run_failing(["register", oblique_pair[0], str(far), "--init", "scanner",
                               "--out", str(tmp_path / "o"), "--quiet"], capsys)
    assert status == 1 and len(err) == 1
    assert "do not overlap at the start (--init scanner)" in err[0]
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("option, message", [
    (["--group", "NoSuchGroup"], "unknown registration group"),
    (["--bins", "1"], "bins must be an integer"),
    (["--levels", "0"], "levels must be positive"),
])
def test_options_register_refuses_are_one_line(tmp_path, capsys, png_pair, option, message):
    status, err = run_failing(["register", *png_pair[:2], *option, "--out",
                               str(tmp_path / "o"), "--quiet"], capsys)
    assert status == 1 and len(err) == 1 and message in err[0], err


def test_init_choices_are_register_s():
    from liegeo.cli_register import INITS
    from liegeo.registration.start import HOW

    assert sorted(INITS) == sorted(HOW)
    assert build_parser().parse_args(["register", "a", "b"]).init is None   # register's default
    for how in HOW:
        assert build_parser().parse_args(["register", "a", "b", "--init", how]).init == how
    with pytest.raises(SystemExit) as info:
        build_parser().parse_args(["register", "a", "b", "--init", "sideways"])
    assert info.value.code == 2


def test_a_failure_while_writing_leaves_the_output_folder_as_it_was(tmp_path, capsys,
                                                                   png_pair, monkeypatch):
    import liegeo.io

    out = tmp_path / "o"
    out.mkdir()
    (out / "keep.txt").write_text("mine")

    def disk_full(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(liegeo.io, "save", disk_full)
    status, err = run_failing(["register", *png_pair[:2], "--out", str(out), "--quiet"],
                              capsys)
    assert status == 1 and len(err) == 1 and "No space left on device" in err[0]
    assert sorted(f.name for f in out.iterdir()) == ["keep.txt"]
    assert sorted(f.name for f in tmp_path.iterdir()) == ["o"]       # no staging folder left
    file_out = tmp_path / "o" / "keep.txt"
    status, err = run_failing(["register", *png_pair[:2], "--out", str(file_out), "--quiet"],
                              capsys)
    assert status == 1 and "is a file; expected a folder" in err[0]


# ------------------------------------------------------------- help
def test_version_and_help_explain_every_option_without_markup():
    version = subprocess.run([sys.executable, "-m", "liegeo", "--version"], capture_output=True,
                             text=True, check=True)
    from liegeo import __version__

    assert version.stdout.strip() == f"liegeo {__version__}"
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    texts = [parser.format_help()]
    for name, command in sub.choices.items():
        texts.append(command.format_help())
        for action in command._actions:
            assert action.help, f"{name}: {action.dest} has no help"
    for text in texts:
        assert "``" not in text and "`" not in text and ":mod:" not in text
    register_help = sub.choices["register"].format_help()
    for option in ("--group", "--method", "--levels", "--bins", "--init", "--out", "--samples",
                   "--finest-samples", "--quiet", "transform.tfm", "3D Slicer"):
        assert option in register_help


def test_a_usage_error_exits_2_from_the_command_line():
    run = subprocess.run([sys.executable, "-m", "liegeo", "register", "only-one"],
                         capture_output=True, text=True)
    assert run.returncode == 2 and "MOVING" in run.stderr


def test_the_console_script_and_python_m_work_from_the_clone_s_parent_folder(tmp_path):
    """A clone is a folder named liegeo/ without __init__.py; from its parent, Python took
    it for an empty namespace package before setuptools' editable import hook was asked,
    and `python -m liegeo` failed ("cannot import name '__version__'"). The console
    script does not put the current folder on sys.path; `make` installs liegeo in
    setuptools' compat mode (a path entry, which a regular package wins over)."""
    import pathlib
    import tomllib

    root = pathlib.Path(__file__).resolve().parent.parent
    scripts = tomllib.loads((root / "pyproject.toml").read_text())["project"]["scripts"]
    assert scripts == {"liegeo": "liegeo.__main__:console"}
    clone = tmp_path / "liegeo"                        # what `git clone …/liegeo` makes
    (clone / "docs").mkdir(parents=True)
    (clone / "README.md").write_text("a clone\n")
    script = tmp_path / "bin" / "liegeo"               # what pip writes for that entry
    script.parent.mkdir()
    script.write_text("import sys\nfrom liegeo.__main__ import console\nsys.exit(console())\n")
    for argv in ([sys.executable, str(script)], [sys.executable, "-m", "liegeo"]):
        run = subprocess.run([*argv, "register", "--help"], cwd=tmp_path, capture_output=True,
                             text=True)
        assert run.returncode == 0, run.stderr
        prog = "liegeo" if argv[1] == str(script) else "python -m liegeo"
        assert run.stdout.startswith(f"usage: {prog} register")


def test_the_command_leaves_at_once_with_its_status_and_everything_written(tmp_path, png_pair):
    """`register` ends with os._exit (the interpreter's teardown took ~1 s): the summary on a
    pipe, every output and the exit status must still be there."""
    out = tmp_path / "r"
    run = subprocess.run([sys.executable, "-m", "liegeo", "register", *png_pair[:2], "--out",
                          str(out), "--quiet"], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert run.stdout.startswith("registered pd.png to t1.png") and "wrote " in run.stdout
    assert json.loads((out / "transform.json").read_text())["iterations"] > 0
    assert sitk.ReadTransform(str(out / "transform.tfm")) is not None
    failed = subprocess.run([sys.executable, "-m", "liegeo", "register", str(tmp_path / "no"),
                             png_pair[1], "--out", str(tmp_path / "x")], capture_output=True,
                            text=True)
    assert failed.returncode == 1 and failed.stderr.startswith("liegeo register: error: FIXED")


# ------------------------------------------- a DICOM series against a NIfTI
def write_as_dicom_series(nifti_path, folder):
    """A NIfTI volume as a DICOM series: columns along i, rows along j, one slice per k.

    The series' array order (slice, row, column) = (k, j, i) is the NIfTI's reversed,
    so the registration must reorder the axes; intensities as int16 × RescaleSlope 0.1.
    """
    import pydicom
    from pydicom.uid import ExplicitVRLittleEndian, generate_uid

    folder.mkdir()
    nii = nibabel.load(nifti_path)
    vol = np.asarray(nii.dataobj, dtype=np.float32)
    lps = F @ nii.affine                                       # voxel (i, j, k) → LPS
    spacing = np.linalg.norm(lps[:3, :3], axis=0)
    along_row, down_column = lps[:3, 0] / spacing[0], lps[:3, 1] / spacing[1]
    series = generate_uid()
    for k in range(vol.shape[2]):
        ds = pydicom.dcmread(pydicom.data.get_testdata_file("CT_small.dcm"))
        ds.file_meta.TransferSyntaxUID = ExplicitVRLittleEndian
        ds.SeriesInstanceUID, ds.SOPInstanceUID = series, generate_uid()
        pixels = np.rint(vol[:, :, k].T * 10).astype(np.int16)    # (rows j, columns i)
        ds.Rows, ds.Columns = pixels.shape
        ds.BitsAllocated, ds.BitsStored, ds.HighBit, ds.PixelRepresentation = 16, 16, 15, 1
        ds.RescaleSlope, ds.RescaleIntercept = 0.1, 0.0
        ds.PixelSpacing = [float(spacing[1]), float(spacing[0])]   # [row, column] spacing
        ds.SliceThickness = float(spacing[2])
        ds.ImageOrientationPatient = [float(v) for v in (*along_row, *down_column)]
        ds.ImagePositionPatient = [float(v) for v in lps[:3, :3] @ [0, 0, k] + lps[:3, 3]]
        ds.InstanceNumber = k + 1
        ds.PixelData = pixels.tobytes()
        ds.save_as(folder / f"{(k * 37) % 101:03d}.dcm", enforce_file_format=True)
    return str(folder)


@pytest.mark.slow
def test_a_dicom_series_registers_to_a_nifti_in_scanner_space(oblique_pair, tmp_path):
    fixed, moving, truth = oblique_pair
    series = write_as_dicom_series(moving, tmp_path / "series")
    reader = sitk.ImageSeriesReader()
    reader.SetFileNames(reader.GetGDCMSeriesFileNames(series))
    ref, nii = reader.Execute(), sitk.ReadImage(moving)        # the same scanner geometry
    for index in [(0, 0, 0), (67, 69, 61), (10, 50, 30)]:
        np.testing.assert_allclose(ref.TransformIndexToPhysicalPoint(index),
                                   nii.TransformIndexToPhysicalPoint(index), atol=1e-3)
    out = tmp_path / "r"
    assert main(["register", fixed, series, "--out", str(out), "--quiet"]) == 0
    record = json.loads((out / "transform.json").read_text())
    assert record["moving_axes"]["axes"] == [2, 1, 0]          # the series' order reversed
    tfm = sitk.ReadTransform(str(out / "transform.tfm"))
    p = head_points_lps(fixed)
    truth_lps = F @ truth @ F
    got = np.array([tfm.TransformPoint(x.tolist()) for x in p])
    err = np.linalg.norm(got - (p @ truth_lps[:3, :3].T + truth_lps[:3, 3]), axis=1)
    assert err.mean() <= MEAN_ERROR_MM, err.mean()


@pytest.mark.slow
def test_a_second_run_into_the_same_folder_needs_overwrite_then_replaces_the_first(
        tmp_path, png_pair, capsys):
    out = tmp_path / "o"
    assert main(["register", *png_pair[:2], "--levels", "4", "2", "1", "--out", str(out),
                 "--quiet"]) == 0
    assert len(list(out.glob("history.run*.npz"))) == 3
    before = {f.name: f.read_bytes() for f in out.iterdir()}
    capsys.readouterr()
    status, err = run_failing(["register", *png_pair[:2], "--levels", "2", "--out", str(out),
                               "--quiet"], capsys)
    assert status == 1 and len(err) == 1
    assert "already holds results (history.npz, " in err[0] and "--overwrite" in err[0]
    assert {f.name: f.read_bytes() for f in out.iterdir()} == before      # nothing touched
    assert main(["register", *png_pair[:2], "--levels", "2", "--out", str(out), "--quiet",
                 "--overwrite"]) == 0
    assert [f.name for f in out.glob("history.run*.npz")] == ["history.run0.npz"]
    assert RegistrationResult.load(out / "history.npz").runs[0].factor == 2
    assert json.loads((out / "transform.json").read_text())["levels"] == [2]


def test_finest_samples_reach_register_and_the_record(tmp_path, png_pair, monkeypatch):
    module = sys.modules["liegeo.registration"]
    asked, real = [], module.register

    def spy(*args, **kwargs):
        asked.append(kwargs["finest_samples"])
        return real(*args, **kwargs)

    monkeypatch.setattr(module, "register", spy)
    out = tmp_path / "f"
    assert main(["register", *png_pair[:2], "--levels", "2", "--finest-samples", "all",
                 "--out", str(out), "--quiet"]) == 0
    assert asked == ["all"]
    assert json.loads((out / "transform.json").read_text())["finest_samples"] == "all"
    with pytest.raises(SystemExit):
        build_parser().parse_args(["register", "a", "b", "--finest-samples", "edge"])


# ------------------------------------------------ large volumes, in pieces
def test_resampling_slab_by_slab_equals_one_warp(monkeypatch):
    from liegeo import cli_register, fused_mi
    from liegeo.image import Image
    from liegeo.warp import warp

    rng = np.random.default_rng(0)
    fixed = Image(np.zeros((11, 6, 5)), (1.5, 1.0, 2.0))
    moving = Image(rng.random((9, 8, 7)), (1.2, 0.9, 1.7))
    t = np.eye(4)
    t[:3, :3] = Rotation.from_rotvec([0.1, -0.2, 0.15]).as_matrix()
    t[:3, 3] = [0.7, -1.1, 0.4]
    whole = warp(moving, t, order=3, reference=fixed)[0].array
    monkeypatch.setattr(fused_mi, "RESAMPLE_SLAB_VOXELS", 2 * 6 * 5)   # 2-row slabs, a 1-row last
    np.testing.assert_allclose(cli_register._resample(moving, t, fixed), whole, atol=1e-5)


def test_an_off_centre_crop_warns_with_the_command_line_remedy_and_shift_recovers_it(
        tmp_path, capsys):
    # the MNI slice less a 20-pixel border, and a 104×107 crop of it at (0, 15): from the
    # files' centres (--init centre) the search ends tens of mm off (measured 68 mm);
    # --init shift, the remedy the warning names (and part of the default), lands on the
    # crop's own translation
    a = np.clip(data.mri_t1("slice", 1).array, 0, 255).astype(np.uint8)
    PILImage.fromarray(a[20:-20, 20:-20]).save(tmp_path / "fixed.png")
    PILImage.fromarray(a[0:104, 15:122]).save(tmp_path / "crop.png")
    fz = np.subtract(a.shape, 40)
    t = np.subtract((20, 20), (0, 15)) + (fz - 1) / 2 - (np.subtract((104, 107), 1)) / 2
    files = [str(tmp_path / "fixed.png"), str(tmp_path / "crop.png")]
    status, err = run_failing(["register", *files, "--init", "centre", "--out",
                               str(tmp_path / "a"), "--quiet"], capsys)
    assert status == 0
    assert any("wrong optimum?" in e and "try --init shift" in e for e in err), err
    assert not any(".start" in e for e in err)            # the library's remedy, not ours
    # and the warning is right: the result is far from the crop's own translation (a
    # wrong optimum is tens of mm off; a captured run within 0.25 mm, as below)
    wrong = np.array(json.loads((tmp_path / "a" / "transform.json").read_text())
                     ["liegeo_matrix"])
    assert np.linalg.norm(wrong[:2, 2] - t) > 5.0, (wrong, t)
    for init in (["--init", "shift"], []):               # the remedy, and the default
        out = tmp_path / f"b{len(init)}"
        status, err = run_failing(["register", *files, *init, "--out", str(out), "--quiet"],
                                  capsys)
        assert status == 0 and not any("wrong optimum?" in e for e in err), err
        m = np.array(json.loads((out / "transform.json").read_text())["liegeo_matrix"])
        # liegeo's matrix: array axes (row, column), mm about the array centres (1 mm pixels);
        # 0.25 mm: a captured 2-D registration ends within ~0.05 mm (tests/test_initialise.py)
        assert np.linalg.norm(m[:2, 2] - t) < 0.25, (init, m, t)
        assert abs(np.degrees(np.arctan2(m[1, 0], m[0, 0]))) < 0.5


def test_summary_json_and_overlay_show_one_mi_and_the_start_used(tmp_path, png_pair, capsys,
                                                                 monkeypatch):
    """The summary line, transform.json and overlay.png show the same MI (the summary's
    estimate); the progress bar's (the optimised objective) is recorded under its own
    name; the overlay's first row is the start --init chose, named so."""
    import re

    import liegeo.quicklook as quicklook

    shown, real = [], quicklook.save_overlay

    def spy(*args, **kwargs):
        shown.append({**kwargs, "start": args[3]})
        return real(*args, **kwargs)

    monkeypatch.setattr(quicklook, "save_overlay", spy)
    out = tmp_path / "mi"
    assert main(["register", *png_pair[:2], "--init", "moments", "--out", str(out),
                 "--quiet"]) == 0
    summary = capsys.readouterr().out
    record = json.loads((out / "transform.json").read_text())
    before, after = (float(v) for v in re.search(r"MI (\S+) -> (\S+) nats", summary).groups())
    assert (before, after) == (round(record["mi_before"], 3), round(record["mi_after"], 3))
    assert shown[0]["mi"] == (record["mi_before"], record["mi_after"])
    assert shown[0]["before"] == "before (start: moments)"
    np.testing.assert_array_equal(shown[0]["start"], record["start_matrix"])
    assert not np.allclose(record["start_matrix"], np.eye(3))       # a real start, not I
    finest = RegistrationResult.load(out / "history.npz").runs[-1].result
    assert record["mi_optimised"] == -finest.fun
    assert f"{-finest.fun:.3f} at the end" in summary
    assert "progress bar" in record["mi_optimised_on"]
