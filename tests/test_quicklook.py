"""The command line's overlay.png drawn with Pillow (liegeo.quicklook): where each panel
is, that its pixels are the images' (windowed independently here), that its text is
drawn, nothing overlaps, and that the ``register`` command does not import matplotlib."""

import itertools
import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image as PILImage

from liegeo import quicklook
from liegeo.image import Image
from liegeo.warp import warp

ROOT = pathlib.Path(__file__).resolve().parent.parent
WHITE = np.array(quicklook.BACKGROUND)


def smooth(shape, seed):
    """A smooth random image (sums of a few broad Gaussians), so percentiles are distinct."""
    rng = np.random.default_rng(seed)
    grids = np.indices(shape, dtype=float)
    out = np.zeros(shape)
    for _ in range(6):
        centre = rng.uniform(0, shape)
        r2 = sum((g - c) ** 2 for g, c in zip(grids, centre, strict=True))
        out += rng.uniform(0.5, 2.0) * np.exp(-r2 / (2 * (0.2 * max(shape)) ** 2))
    return out


def window(a):
    """Independent of the module: 1st-99th percentiles to 0-255 grey."""
    lo, hi = np.percentile(a, [1, 99])
    return np.round(255 * np.clip((a - lo) / (hi - lo), 0, 1))


def draw(fixed, moving, start, matrix, **kw):
    canvas, where = quicklook.draw_overlay(fixed, moving, start, matrix, before="before (X)",
                                           mi=(0.25, 1.5), mi_label="test", title="a title",
                                           **kw)
    return np.asarray(canvas).astype(int), where


def test_a_plane_shows_the_checkerboard_and_overlay_of_its_images():
    # 50×60 at 1 mm: the largest side (60 mm) becomes PANEL_PX[2] = 300 px, 5 px a voxel
    fixed, moving = Image(smooth((50, 60), 0), 1.0), Image(smooth((50, 60), 1), 1.0)
    pixels, where = draw(fixed, moving, np.eye(3), np.eye(3))
    assert pixels.shape[2] == 3 and pixels.shape[1] >= 4 * 300
    side = 8                                         # ceil(60 / 8 tiles along the longer)
    r, c = np.indices((50, 60))
    first = ((r // side) + (c // side)) % 2 == 0     # the top-left tile is fixed
    a, b = window(fixed.array), window(moving.array)
    for half in (0, 1):                              # identity both: both halves the same
        x0, y0, x1, y1 = where[("panel", half, 0, "checkerboard")]
        assert (x1 - x0, y1 - y0) == (300, 250)
        board = pixels[y0 + 2:y1:5, x0 + 2:x1:5]      # the centre of each 5×5 voxel block
        # ±1 grey level: linear interpolation at voxel centres reproduces moving to ~1e-15
        np.testing.assert_allclose(board[..., 0], np.where(first, a, b), atol=1)
        assert (board[..., 0] == board[..., 1]).all() and (board[..., 1] == board[..., 2]).all()
        x0, y0, x1, y1 = where[("panel", half, 0, "overlay")]
        blend = pixels[y0 + 2:y1:5, x0 + 2:x1:5]
        np.testing.assert_allclose(blend[..., 0], a, atol=1)     # magenta: red and blue
        np.testing.assert_allclose(blend[..., 2], a, atol=1)
        np.testing.assert_allclose(blend[..., 1], b, atol=1)     # green


def test_the_after_half_shows_the_moving_image_moved_by_the_result():
    fixed = Image(smooth((50, 60), 2), 1.0)
    t = np.eye(3)
    t[:2, 2] = [3.0, -4.0]                           # whole voxels: linear = exact samples
    moving = Image(np.roll(fixed.array, (3, -4), axis=(0, 1)), 1.0)
    pixels, where = draw(fixed, moving, np.eye(3), t)
    moved = warp(moving, t, order=1, reference=fixed)[0].array   # liegeo.warp's own tests
    np.testing.assert_allclose(moved[5:-5, 5:-5], fixed.array[5:-5, 5:-5], atol=1e-12)
    x0, y0, x1, y1 = where[("panel", 1, 0, "overlay")]
    blend = pixels[y0 + 2:y1:5, x0 + 2:x1:5]
    np.testing.assert_allclose(blend[..., 1], window(moved), atol=1)   # moving moved by t
    x0, y0, x1, y1 = where[("panel", 0, 0, "overlay")]
    before = pixels[y0 + 2:y1:5, x0 + 2:x1:5][5:-5, 5:-5]
    assert np.abs(before[..., 1] - before[..., 0]).max() > 30          # and not before


def boxes_disjoint(boxes):
    for (n1, a), (n2, b) in itertools.combinations(boxes.items(), 2):
        apart = a[2] <= b[0] or b[2] <= a[0] or a[3] <= b[1] or b[3] <= a[1]
        assert apart, (n1, a, n2, b)


@pytest.mark.parametrize("shape, spacing", [((50, 60), (1.0, 1.0)),
                                            ((20, 24, 16), (1.0, 1.2, 2.0))])
def test_every_label_is_drawn_inside_the_picture_and_nothing_overlaps(shape, spacing):
    fixed = Image(smooth(shape, 3), spacing)
    pixels, where = draw(fixed, fixed, np.eye(len(shape) + 1), np.eye(len(shape) + 1))
    h, w = pixels.shape[:2]
    rows = 1 if len(shape) == 2 else 3
    assert sum(k[0] == "panel" for k in where) == 4 * rows
    for name, (x0, y0, x1, y1) in where.items():
        assert 0 <= x0 < x1 <= w and 0 <= y0 < y1 <= h, (name, (x0, y0, x1, y1), (w, h))
        if name[0] not in ("panel", "histogram"):               # text: some ink in its box
            assert (np.abs(pixels[y0:y1, x0:x1] - WHITE).sum(-1) > 200).sum() > 20, name
    boxes_disjoint(where)
    if len(shape) == 3:                              # patient sides: yellow at each edge
        x0, y0, x1, y1 = where[("panel", 0, 2, "checkerboard")]
        panel = pixels[y0:y1, x0:x1]
        yellow = (panel[..., 0] > 200) & (panel[..., 1] > 200) & (panel[..., 2] < 60)
        third_w, third_h = (x1 - x0) // 3, (y1 - y0) // 3
        edges = (yellow[:, :third_w], yellow[:, -third_w:], yellow[:third_h], yellow[-third_h:])
        assert all(edge.sum() > 5 for edge in edges)


def test_the_histogram_of_identical_images_is_dark_on_its_diagonal_only():
    fixed = Image(smooth((50, 60), 4), 1.0)
    pixels, where = draw(fixed, fixed, np.eye(3), np.eye(3), bins=16)
    x0, y0, x1, y1 = where[("histogram", 0)]
    cell = quicklook.HISTOGRAM_PX // 16
    grid = pixels[y0 + cell // 2:y1:cell, x0 + cell // 2:x1:cell, 0]   # one pixel a bin
    assert grid.shape == (16, 16)
    up = grid[::-1]                                  # moving up: row 0 is the top
    off = ~np.eye(16, dtype=bool)
    assert (up[off] == 255).all()                    # no voxel off the diagonal
    assert (np.diag(up) < 255).all() and up.min() == 0   # every bin used; the fullest black


def test_a_volume_shows_the_middle_slice_across_each_axis():
    rng = np.random.default_rng(1)
    moving = Image(rng.random((7, 8, 9)), (1.0, 1.1, 1.3))
    t = np.eye(4)
    t[:3, 3] = [0.3, 0.2, -0.4]
    for n in (9, 10):                                # odd and even last axes
        fixed = Image(rng.random((6, 7, n)), (1.2, 1.0, 1.1))
        full = warp(moving, t, reference=fixed)[0].array
        planes = quicklook.plane_slices(fixed, moving, t)
        assert [p[0] for p in planes] == ["sagittal", "coronal", "axial"]   # LPS identity
        for _, k, a, b, _ in planes:
            np.testing.assert_array_equal(a, np.take(fixed.array, fixed.shape[k] // 2, axis=k))
            np.testing.assert_allclose(b, np.take(full, fixed.shape[k] // 2, axis=k), atol=1e-6)


def test_anatomical_letters_follow_the_direction():
    assert quicklook.anatomical_direction([1, 0, 0]) == ("R", "L")
    assert quicklook.anatomical_direction([0, 0, -1]) == ("S", "I")
    assert quicklook.anatomical_direction([0, 0.8, 0.6]) == ("≈A", "≈P")


def test_the_register_command_does_not_import_matplotlib(tmp_path):
    a = np.round(255 * smooth((40, 44), 5) / smooth((40, 44), 5).max()).astype(np.uint8)
    PILImage.fromarray(a).save(tmp_path / "f.png")
    PILImage.fromarray(np.roll(a, (1, 2), axis=(0, 1))).save(tmp_path / "m.png")
    code = ("import sys; from liegeo.__main__ import main; "
            f"status = main(['register', {str(tmp_path / 'f.png')!r}, "
            f"{str(tmp_path / 'm.png')!r}, '--out', {str(tmp_path / 'out')!r}, '--quiet']); "
            "print(status, 'matplotlib' in sys.modules)")
    env = dict(os.environ, PYTHONPATH=str(ROOT), OPENBLAS_NUM_THREADS="1")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=env, timeout=300)
    assert out.stdout.split()[-2:] == ["0", "False"], (out.stdout, out.stderr)
    with PILImage.open(tmp_path / "out" / "overlay.png") as png:
        assert png.mode == "RGB" and png.size[0] > 1000


def test_each_plane_is_shown_as_a_radiologist_reads_it():
    # LPS identity: axis 0 → L, 1 → P, 2 → S. Sagittal (across 0): superior up, anterior
    # left; coronal (across 1): superior up, the patient's right on the viewer's left;
    # axial (across 2): anterior up, right on the left.
    fixed = Image(smooth((6, 7, 8), 7), 1.0)
    assert quicklook.shown_axes(fixed, 0, "sagittal") == (2, True, 1, False)
    assert quicklook.shown_axes(fixed, 1, "coronal") == (2, True, 0, False)
    assert quicklook.shown_axes(fixed, 2, "axial") == (1, False, 0, False)
    a = np.arange(7 * 8).reshape(7, 8)               # a sagittal slice: rows P, columns S
    np.testing.assert_array_equal(quicklook.shown(a, fixed, 0, "sagittal"), np.rot90(a))


def test_a_volume_stored_in_another_axis_order_looks_the_same():
    # The same anatomy stored with its axes permuted and one reversed (the direction says
    # so): every plane must be shown with the same pixels, as a viewer would show it.
    a = smooth((6, 7, 8), 8)
    lps = Image(a, (1.0, 1.2, 1.5))
    b = np.flip(np.transpose(a, (2, 0, 1)), axis=1)  # stored axes: S, R (flipped L), P
    direction = np.eye(3)[:, [2, 0, 1]]
    direction[:, 1] *= -1
    other = Image(b.copy(), (1.5, 1.0, 1.2), direction=direction)
    mid = {0: 3, 1: 3, 2: 4}                         # middle slices, the same in both
    pairs = {"sagittal": (0, 1), "coronal": (1, 2), "axial": (2, 0)}  # axis in lps, other
    for name, (k_lps, k_other) in pairs.items():
        here = quicklook.shown(np.take(a, mid[k_lps], axis=k_lps), lps, k_lps, name)
        slab = np.take(b, (b.shape[k_other] - 1 - mid[k_lps]) if k_other == 1 else
                       mid[k_lps], axis=k_other)
        there = quicklook.shown(slab, other, k_other, name)
        np.testing.assert_array_equal(here, there, err_msg=name)
