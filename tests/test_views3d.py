"""The pyvista views: geometry they draw, checked against independent references,
and each view rendered off screen to test-output/*.png, not blank and not clipped."""

import os
import pathlib

import numpy as np
import pytest
import pyvista as pv
from scipy.linalg import expm
from scipy.spatial.transform import Rotation, Slerp

from liegeo import SL3, SO3, Image, NotInGroupError, views3d

pv.OFF_SCREEN = True

#: The simplex drawn in the ball: x2 and x3 are 2.96 and 2.97 rad rotations on
#: nearly opposite sides, so the x2–x3 edge crosses the boundary, and both get
#: their "same rotation" twin (within near_boundary of the sphere).
SIMPLEX_ROTVECS = np.array([[0.3, 0.2, 0.1], [2.9, 0.4, 0.4], [-2.8, 0.9, 0.3],
                            [0.5, -1.5, 1.0]])


def simplex() -> np.ndarray:
    return Rotation.from_rotvec(SIMPLEX_ROTVECS).as_matrix()


def render(pl: pv.Plotter, path) -> np.ndarray:
    """Screenshot ``pl`` to ``path``; assert it is not blank and nothing touches the border."""
    img = pl.screenshot(str(path), return_img=True)
    pl.close()
    assert path.stat().st_size > 0
    rgb = img[..., :3].astype(float)
    # A blank (one-colour) image has variance 0; a sparse line drawing on white
    # still has a standard deviation of tens of grey levels. 10 separates them.
    assert rgb.std() > 10, f"{path.name} looks blank (pixel std {rgb.std():.1f})"
    # Background is white; anti-aliasing leaves pale pixels near drawn things, so
    # a pixel counts as drawn when a channel is more than 30 grey levels below 255.
    drawn = (255 - rgb).max(axis=-1) > 30
    border = np.concatenate([drawn[:3].ravel(), drawn[-3:].ravel(),
                             drawn[:, :3].ravel(), drawn[:, -3:].ravel()])
    assert not border.any(), f"{path.name}: something is cut off at the image border"
    return img


def mesh_datasets(pl: pv.Plotter, renderer=None) -> list:
    ren = pl.renderer if renderer is None else renderer
    return [a.mapper.dataset for a in ren.actors.values()
            if getattr(a, "mapper", None) is not None and hasattr(a.mapper, "dataset")]


# ------------------------------------------------------- geometry of the ball
def test_geodesic_inside_the_ball_is_one_piece_from_log_a_to_log_b():
    a, b = Rotation.from_rotvec([[0.2, -0.1, 0.4], [1.0, 0.5, -0.3]]).as_matrix()
    pieces, exits = views3d._geodesic_pieces(SO3(), a, b, n_samples=30)
    assert exits == [] and len(pieces) == 1
    # Ends are the rotation vectors scipy gives (1e-12: both logs are accurate
    # to a few ulp of π away from θ = π).
    np.testing.assert_allclose(pieces[0][0], [0.2, -0.1, 0.4], atol=1e-12)
    np.testing.assert_allclose(pieces[0][-1], [1.0, 0.5, -0.3], atol=1e-12)
    # Every sample lies on scipy's slerp between a and b (same minimal geodesic).
    slerp = Slerp([0.0, 1.0], Rotation.from_matrix(np.stack([a, b])))
    ref = slerp(np.linspace(0.0, 1.0, 30)).as_rotvec()
    np.testing.assert_allclose(pieces[0], ref, atol=1e-12)  # same reason as above


def test_geodesic_through_the_boundary_jumps_to_the_antipode():
    # Rotations by ±2.8 rad about z: the short way between them passes through
    # the rotation by π about z, i.e. leaves the ball at +πz and comes back at −πz.
    a = Rotation.from_rotvec([0.0, 0.0, 2.8]).as_matrix()
    b = Rotation.from_rotvec([0.0, 0.0, -2.8]).as_matrix()
    pieces, exits = views3d._geodesic_pieces(SO3(), a, b, n_samples=41)
    assert len(pieces) == 2 and len(exits) == 1
    # The exit point is found by bisection to ~1e-15 in t; 1e-9 rad is loose for it.
    np.testing.assert_allclose(exits[0], [0.0, 0.0, np.pi], atol=1e-9)
    first, second = pieces
    np.testing.assert_allclose(first[0], [0, 0, 2.8], atol=1e-12)  # log accuracy
    np.testing.assert_allclose(second[-1], [0, 0, -2.8], atol=1e-12)
    np.testing.assert_allclose(second[0], [0, 0, -np.pi], atol=1e-9)  # bisection
    # Both pieces stay on the z axis inside the closed ball, monotone in z.
    for piece in pieces:
        np.testing.assert_allclose(piece[:, :2], 0.0, atol=1e-12)
        assert np.all(np.abs(piece[:, 2]) <= np.pi + 1e-12)
    assert np.all(np.diff(first[:, 2]) > 0) and np.all(np.diff(second[:, 2]) > 0)


# ----------------------------------------------------------------- renders
def test_so3_ball_png(png_dir):
    centroid = Rotation.from_matrix(simplex()[:3]).mean().as_matrix()
    pl = views3d.so3_ball(simplex(), points={"centroid": centroid})
    # The 4 vertices (plus 2 twins near the boundary) and the centroid are spheres
    # of radius ≤ 0.12 centred where scipy puts the rotation vectors.
    centres = [d.center for d in mesh_datasets(pl)
               if isinstance(d, pv.PolyData) and d.n_points > 100 and d.length < 0.5]
    expected = list(SIMPLEX_ROTVECS) + [Rotation.from_matrix(centroid).as_rotvec()]
    for w in expected:
        # sphere tessellation puts its bounding-box centre within 1e-6 of the centre
        assert min(np.linalg.norm(np.asarray(c) - w) for c in centres) < 1e-6
    twins = [w - 2 * np.pi * w / np.linalg.norm(w) for w in SIMPLEX_ROTVECS[1:3]]
    for w in twins:
        assert min(np.linalg.norm(np.asarray(c) - w) for c in centres) < 1e-6
    render(pl, png_dir / "views3d_so3_ball.png")


def test_so3_frames_png(png_dir):
    pl = views3d.so3_frames(simplex())
    # One arrow per column of each rotation: 12 arrows, each pointing along R[:, i].
    arrows = [d for d in mesh_datasets(pl) if isinstance(d, pv.PolyData) and d.n_cells > 20]
    assert len(arrows) == 12
    R = simplex()
    for k in range(4):
        for i in range(3):
            tip = arrows[3 * k + i].points[np.argmax(arrows[3 * k + i].points @ R[k][:, i])]
            origin = np.array([k * 2.6, 0.0, 0.0])
            # the tip of a unit arrow is at origin + R[:, i] (mesh float32: 1e-6)
            np.testing.assert_allclose(tip, origin + R[k][:, i], atol=1e-6)
    render(pl, png_dir / "views3d_so3_frames.png")


def test_ball_and_frames_share_one_window(png_dir):
    pl = views3d.new_plotter(shape=(1, 2), window_size=(1500, 650))
    assert views3d.so3_ball(simplex(), plotter=pl) is pl
    pl.subplot(0, 1)
    assert views3d.so3_frames(simplex(), plotter=pl) is pl
    render(pl, png_dir / "views3d_so3_ball_and_frames.png")


def test_sl3_cube_png_keeps_volume(png_dir):
    X = np.array([[0.25, 0.5, 0.1], [0.0, -0.15, 0.3], [0.2, 0.0, -0.1]])  # traceless
    A = expm(X)  # det = exp(tr X) = 1
    pl = views3d.sl3_cube(A, group=SL3())
    surfaces = [d for d in mesh_datasets(pl) if isinstance(d, pv.PolyData) and d.n_cells >= 6]
    unit, moved = surfaces
    # The deformed cube is A applied to the unit cube (float32 points: 1e-6) ...
    np.testing.assert_allclose(moved.points, unit.points @ A.T, atol=1e-6)
    # ... and encloses volume det A = 1, as SL(3) must (closed triangulated surface;
    # float32 points give ~1e-6 relative error in the divergence-theorem sum).
    assert moved.triangulate().volume == pytest.approx(1.0, rel=1e-5)
    assert unit.triangulate().volume == pytest.approx(1.0, rel=1e-5)
    render(pl, png_dir / "views3d_sl3_cube.png")


def _phantom(shape=(40, 48, 30)):
    x, y, z = np.meshgrid(*[np.arange(n, dtype=float) for n in shape], indexing="ij")
    c = [(n - 1) / 2 for n in shape]
    blob = np.exp(-(((x - c[0]) / 11) ** 2 + ((y - c[1]) / 14) ** 2 + ((z - c[2]) / 8) ** 2))
    return blob + 0.5 * (((x - c[0] - 6) ** 2 + (y - c[1]) ** 2 + (z - c[2]) ** 2) < 30)


def sliced(pl: pv.Plotter) -> pv.UnstructuredGrid:
    """The three orthogonal slices in the scene, merged into one mesh."""
    blocks = [d for d in mesh_datasets(pl) if isinstance(d, pv.MultiBlock)]
    assert len(blocks) == 1, "expected one MultiBlock of three slices"
    assert blocks[0].n_blocks == 3
    return blocks[0].combine()


def test_orthogonal_slices_png(png_dir):
    vol = _phantom()
    pl = views3d.orthogonal_slices(vol, spacing=(1.0, 0.8, 2.0), title="phantom volume")
    # The slices span the physical extent (n - 1) · spacing in mm on each axis,
    # centred on the volume centre as in liegeo.warp's convention (40×48×30 voxels).
    mesh = sliced(pl)
    np.testing.assert_allclose(mesh.bounds, [-19.5, 19.5, -18.8, 18.8, -29.0, 29.0],
                               atol=1e-6)  # float32
    # Windowed to [0, 1] between the 1st and 99th percentiles: the slices through
    # the centre hold the saturated brightest voxels and nearly black corners.
    values = mesh["intensity"]
    assert values.max() == 1.0 and 0.0 <= values.min() < 0.01
    render(pl, png_dir / "views3d_orthogonal_slices.png")


def test_volumes_given_as_images_bring_their_spacing_and_centred_coordinates():
    vol = _phantom((8, 9, 10))
    img = Image(vol, spacing=(2.0, 1.0, 0.5), name="phantom")
    pl = views3d.orthogonal_slices(img)
    # voxel centres at (i - (n - 1)/2) · spacing, the convention of liegeo.warp
    np.testing.assert_allclose(sliced(pl).bounds, [-7.0, 7.0, -4.0, 4.0, -2.25, 2.25],
                               atol=1e-6)  # float32
    pl.close()
    pl = views3d.volume_overlay(img, vol)      # a plain moving array takes the fixed spacing
    np.testing.assert_allclose(sliced(pl).bounds, [-7.0, 7.0, -4.0, 4.0, -2.25, 2.25],
                               atol=1e-6)  # float32
    pl.close()
    with pytest.raises(ValueError, match="contradicts"):
        views3d.orthogonal_slices(img, spacing=1.0)
    with pytest.raises(ValueError, match="contradicts"):
        views3d.volume_overlay(img, Image(vol, spacing=1.0))


def test_volume_overlay_is_grey_where_aligned(png_dir):
    vol = _phantom()
    same = views3d.volume_overlay(vol, vol, spacing=(1.0, 0.8, 2.0))
    colours = sliced(same)["rgb"].astype(int)
    # identical volumes: red = green = blue everywhere (exact, the same uint8 values)
    assert np.array_equal(colours[:, 0], colours[:, 1]) and np.array_equal(colours[:, 1],
                                                                           colours[:, 2])
    same.close()
    shifted = np.roll(vol, 5, axis=0)
    pl = views3d.volume_overlay(vol, shifted, spacing=(1.0, 0.8, 2.0))
    colours = sliced(pl)["rgb"].astype(int)
    # A 5-voxel shift of the bright ball (a step of a third of the window, ~85 grey
    # levels) leaves magenta (fixed only) and green (moving only) fringes > 50 levels.
    magenta = (colours[:, 0] - colours[:, 1] > 50)
    green = (colours[:, 1] - colours[:, 0] > 50)
    assert magenta.any() and green.any()
    assert np.array_equal(colours[:, 0], colours[:, 2])  # fixed drives red and blue alike
    render(pl, png_dir / "views3d_volume_overlay.png")


# ----------------------------------------------------------- bad input, show
def test_bad_inputs_raise_clear_errors():
    R = simplex()
    with pytest.raises(NotInGroupError, match="SO3"):
        views3d.so3_ball(R * 1.1)
    with pytest.raises(ValueError, match="2 labels for 4"):
        views3d.so3_frames(R, labels=["a", "b"])
    with pytest.raises(NotInGroupError, match="SL3"):
        views3d.sl3_cube(2 * np.eye(3))
    vol = _phantom((8, 9, 10))
    with pytest.raises(ValueError, match="share one grid"):
        views3d.volume_overlay(vol, vol[:-1])
    with pytest.raises(ValueError, match="spacing"):
        views3d.orthogonal_slices(vol, spacing=(1.0, 0.0, 1.0))
    with pytest.raises(ValueError, match="3-D array"):
        views3d.orthogonal_slices(vol[0])
    with pytest.raises(ValueError, match="NaN"):
        views3d.orthogonal_slices(np.full((4, 4, 4), np.nan))


def test_show_is_static_in_fast_mode_and_trame_otherwise(monkeypatch):
    import ipywidgets

    pl = views3d.new_plotter()
    seen = []

    def fake_show(jupyter_backend, return_viewer=False):
        seen.append(jupyter_backend)
        return ipywidgets.HTML("a viewer") if return_viewer else None

    monkeypatch.setattr(pl, "show", fake_show)
    monkeypatch.setenv("LIEGEO_FAST", "1")
    views3d.show(pl)
    monkeypatch.setenv("LIEGEO_FAST", "0")
    views3d.show(pl)
    views3d.show(pl, backend="client")
    assert seen == ["static", "trame", "client"]
    pl.close()


def test_interactive_show_keeps_trame_vtklocal_offline(monkeypatch):
    # trame-vtklocal downloads a VTK.wasm bundle at run time unless
    # VTK_WASM_DIR_OVERRIDE names an existing folder; show() must set one first.
    monkeypatch.delenv("VTK_WASM_DIR_OVERRIDE", raising=False)
    pl = views3d.new_plotter()
    seen = []

    def fake_show(jupyter_backend, return_viewer=False):
        import ipywidgets

        seen.append(os.environ.get("VTK_WASM_DIR_OVERRIDE"))
        return ipywidgets.HTML("a viewer")

    monkeypatch.setattr(pl, "show", fake_show)
    views3d.show(pl, backend="trame")
    assert seen[0] is not None and pathlib.Path(seen[0]).is_dir()
    pl.close()
