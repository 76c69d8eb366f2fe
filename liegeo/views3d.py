"""Interactive 3-D views with pyvista: SO(3) simplices, volumes, SL(3) cubes.

Every function draws into ``plotter`` (a new one from :func:`new_plotter` when
``None``) and returns it, so views can share one window or sit in subplots::

    pl = new_plotter(shape=(1, 2))
    so3_ball(simplex, plotter=pl)
    pl.subplot(0, 1)
    so3_frames(simplex, plotter=pl)
    show(pl)

In JupyterLab :func:`show` uses pyvista's interactive trame backend (rotate
with the mouse); with ``LIEGEO_FAST=1`` (tests, CI) it shows a static PNG.
Off screen, ``plotter.screenshot("view.png")`` saves a picture.

Colours are the Okabe–Ito palette, distinguishable with the common forms of
colour blindness.
"""

from __future__ import annotations

import contextlib
import io
import os
import pathlib
import tempfile
from collections.abc import Mapping, Sequence

import numpy as np
import pyvista as pv
from numpy.typing import ArrayLike

from liegeo._notebook_env import backend_3d
from liegeo.groups import by_name
from liegeo.groups.base import LieGroup
from liegeo.image import Image, as_image
from liegeo.viz.style import FRAME_COLORS, OKABE_ITO

#: Okabe–Ito colours (liegeo.viz.style), in the order vertices and curves are coloured.
PALETTE = tuple(OKABE_ITO[k] for k in ("blue", "orange", "bluish_green", "reddish_purple",
                                       "vermillion", "sky_blue", "black"))
#: Colours of the x, y and z axes of a coordinate frame, as in the matplotlib views.
AXIS_COLOURS = FRAME_COLORS

__all__ = ["new_plotter", "orthogonal_slices", "show", "sl3_cube", "so3_ball",
           "so3_frames", "volume_overlay"]


def new_plotter(shape: tuple[int, int] = (1, 1), off_screen: bool | None = None,
                window_size: tuple[int, int] = (900, 700)) -> pv.Plotter:
    """A pyvista Plotter with liegeo's look: white background, black text.

    Parameters
    ----------
    shape : (rows, columns)
        Subplot grid; select a cell with ``plotter.subplot(i, j)``.
    off_screen : bool or None
        Render without a window (tests); ``None`` follows ``pyvista.OFF_SCREEN``.
    window_size : (width, height)
        In pixels, the size of a screenshot.
    """
    theme = pv.themes.DocumentTheme()
    theme.font.color = "black"
    return pv.Plotter(shape=shape, off_screen=off_screen, theme=theme, border=False,
                      window_size=list(window_size))


def show(plotter: pv.Plotter, backend: str | None = None):
    """Show ``plotter`` in a notebook: ``"trame"`` (interactive) or ``"static"``.

    The interactive view also carries a still PNG of the same view in its output, for a
    page read without a kernel.

    The default is ``"static"`` under ``LIEGEO_FAST=1`` or when trame is not
    installed, and ``"trame"`` otherwise (``liegeo._notebook_env.backend_3d``).
    On Binder or JupyterHub the trame view goes through jupyter-server-proxy;
    ``binder/start`` sets ``PYVISTA_TRAME_SERVER_PROXY_PREFIX`` for that.
    """
    if backend is None:
        backend = backend_3d()[0]
    if backend == "static":
        return plotter.show(jupyter_backend=backend)
    # trame-pyvista loads trame-vtklocal, which downloads a VTK.wasm bundle at run
    # time unless VTK_WASM_DIR_OVERRIDE names a folder. liegeo's views never render
    # with VTK.wasm (server or vtk.js rendering), so an empty folder keeps them
    # offline; the override's "Using wasm_dir" message is silenced.
    wasm_dir = pathlib.Path(tempfile.gettempdir()) / "liegeo-no-vtk-wasm"
    wasm_dir.mkdir(exist_ok=True)
    os.environ.setdefault("VTK_WASM_DIR_OVERRIDE", str(wasm_dir))
    # A still of the same view travels with the interactive one (liegeo.widgets.with_still):
    # a page rendered from the executed notebook without a kernel shows the picture.
    from IPython.display import display

    from liegeo.widgets import with_still

    with contextlib.redirect_stdout(io.StringIO()):
        still = _png_bytes(plotter.screenshot(return_img=True))
        viewer = plotter.show(jupyter_backend=backend, return_viewer=True)
    display(with_still(viewer, still))


def _png_bytes(rgb: np.ndarray) -> bytes:
    """An RGB(A) screenshot array as PNG bytes."""
    import matplotlib.image

    buf = io.BytesIO()
    matplotlib.image.imsave(buf, np.asarray(rgb), format="png")
    return buf.getvalue()


def _plotter(plotter: pv.Plotter | None) -> pv.Plotter:
    return new_plotter() if plotter is None else plotter


def _key(pl: pv.Plotter, entries: Sequence[tuple[str, str]], top: bool = False) -> None:
    """A colour key as coloured lines of text, lower-left (or upper-left) corner."""
    for i, (text, colour) in enumerate(entries if top else reversed(entries)):
        y = 0.88 - 0.04 * i if top else 0.025 + 0.04 * i
        pl.add_text(text, position=(0.02, y), viewport=True, font_size=9, color=colour)


def _labels(labels: Sequence[str] | None, k: int) -> list[str]:
    if labels is None:
        return [f"x{i + 1}" for i in range(k)]
    if len(labels) != k:
        raise ValueError(f"got {len(labels)} labels for {k} elements")
    return list(labels)


def _rotations(group: LieGroup | None, rotations: ArrayLike) -> tuple[LieGroup, np.ndarray]:
    """Resolve the group (default SO(3)) and validate a stack of rotations ``(k, 3, 3)``."""
    group = by_name("SO3") if group is None else group
    R = group.check(rotations)
    if R.ndim == 2:
        R = R[None]
    if R.ndim != 3 or R.shape[1:] != (3, 3):
        raise ValueError(f"expected rotations of shape (k, 3, 3), got {np.shape(rotations)}")
    return group, R


# --------------------------------------------------------------- the π-ball
def _geodesic_pieces(group: LieGroup, a: np.ndarray, b: np.ndarray, n_samples: int,
                     n_bisect: int = 50) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """The geodesic from ``a`` to ``b`` in rotation-vector coordinates, cut at the boundary.

    Samples ``group.geodesic(a, b, t)`` and maps them by ``group.log``. Where
    the curve leaves the ball of radius π it re-enters at the antipodal point
    (the same rotation), so the rotation vector jumps by about 2π: the curve is
    cut there, each piece is extended to the sphere, and the exit points are
    returned (the entry point of each is its negative).

    Returns
    -------
    pieces : list of arrays (m_i, 3)
        Polylines inside the closed ball, in radians.
    exits : list of arrays (3,)
        Boundary points, of norm π, where the curve leaves the ball.
    """
    t = np.linspace(0.0, 1.0, n_samples)
    w = group.log(group.geodesic(a, b, t))
    # Inside the ball consecutive samples are less than π apart (a minimal
    # geodesic turns by at most π in total); across the boundary they jump by ~2π.
    jumps = np.flatnonzero(np.linalg.norm(np.diff(w, axis=0), axis=1) > np.pi)
    pieces, exits, start, entry = [], [], 0, None
    for i in jumps:
        lo, hi = t[i], t[i + 1]
        for _ in range(n_bisect):  # where does log stop agreeing with sample i?
            mid = 0.5 * (lo + hi)
            if np.dot(group.log(group.geodesic(a, b, mid)), w[i]) > 0:
                lo = mid
            else:
                hi = mid
        w_exit = group.log(group.geodesic(a, b, lo))
        w_exit = np.pi * w_exit / np.linalg.norm(w_exit)
        pieces.append(_join(entry, w[start:i + 1], w_exit))
        exits.append(w_exit)
        entry, start = -w_exit, i + 1
    pieces.append(_join(entry, w[start:], None))
    return pieces, exits


def _join(first: np.ndarray | None, middle: np.ndarray, last: np.ndarray | None) -> np.ndarray:
    """Stack ``first``, the rows of ``middle`` and ``last``, skipping repeated end points
    (a sample that falls exactly on the sphere equals the boundary point)."""
    rows = list(middle)
    if first is not None and not (rows and np.allclose(rows[0], first, rtol=0, atol=1e-12)):
        rows.insert(0, first)
    if last is not None and not np.allclose(rows[-1], last, rtol=0, atol=1e-12):
        rows.append(last)
    return np.array(rows)


def _ball_edges(pl: pv.Plotter, group: LieGroup, R: np.ndarray, n_samples: int,
               legend: list[tuple[str, str]], curve: bool) -> list[tuple[str, str]]:
    """Draw the geodesic between every pair of ``R`` (cut at the sphere); the new legend.

    ``curve``: the two elements are the ends of one curve (the key says "the
    geodesic"), not the vertices of a simplex ("edges").
    """
    crossed = False
    for i in range(len(R)):
        for j in range(i + 1, len(R)):
            pieces, exits = _geodesic_pieces(group, R[i], R[j], n_samples)
            for piece in pieces:
                pl.add_mesh(pv.lines_from_points(piece), color="#555555", line_width=3)
            for e in exits:
                crossed = True
                pl.add_mesh(pv.PolyData(np.array([e, -e])), color="#D55E00", point_size=11,
                            render_points_as_spheres=False)
    legend = [("grey line: the geodesic, Eq. (9)" if curve
               else "grey lines: geodesic edges, Eq. (9)", "#555555"), *legend]
    if crossed:
        legend.append((f"orange squares: {'the geodesic' if curve else 'an edge'} leaves "
                       "the ball and re-enters opposite (one rotation)", "#D55E00"))
    return legend


def _ball_vertices(pl: pv.Plotter, w: np.ndarray, names: list[str],
                   near_boundary: float) -> None:
    """Draw each rotation vector, and a faded twin across the sphere when near it."""
    for k, (wk, name) in enumerate(zip(w, names, strict=True)):
        colour = PALETTE[k % len(PALETTE)]
        pl.add_mesh(pv.Sphere(radius=0.12, center=wk), color=colour, smooth_shading=True)
        pl.add_point_labels(wk[None], [name], font_size=18, text_color=colour, shape=None,
                            show_points=False, always_visible=True)
        theta = np.linalg.norm(wk)
        if theta > np.pi - near_boundary:
            twin = wk - 2 * np.pi * wk / theta
            pl.add_mesh(pv.Sphere(radius=0.09, center=twin), color=colour, opacity=0.45)
            pl.add_point_labels(twin[None], [f"{name} (same rotation)"], font_size=14,
                                text_color=colour, shape=None, show_points=False,
                                always_visible=True)


def so3_ball(rotations: ArrayLike, *, group: LieGroup | None = None,
             plotter: pv.Plotter | None = None, labels: Sequence[str] | None = None,
             points: Mapping[str, ArrayLike] | None = None, edges: bool = True,
             n_samples: int = 60, near_boundary: float = 0.35,
             title: str | None = "SO(3) simplex in the rotation-vector ball") -> pv.Plotter:
    """Rotations as points in the ball of radius π, with the geodesic edges between them.

    A rotation ``R`` is drawn at its rotation vector ``w = group.log(R)``
    (axis × angle, radians, ‖w‖ ≤ π; Eq. (5)). The ball's boundary is glued
    to itself: ``w`` and ``−w`` with ‖w‖ = π are the same rotation. So an
    edge — the minimal geodesic of Eqs. (8)–(9), sampled with
    ``group.geodesic`` — that reaches the sphere continues from the antipodal
    point; both points are marked with a square. A vertex within
    ``near_boundary`` of the sphere is drawn a second time, faded, at
    ``w − 2π w/‖w‖`` (just outside the opposite side): the same rotation,
    rotated the other way round by 2π − θ.

    Parameters
    ----------
    rotations : array, shape (k, 3, 3)
        The elements, e.g. a Nelder–Mead simplex ordered best first (k = 4).
    group : LieGroup, optional
        Supplies ``log`` and ``geodesic``; default ``SO3()``.
    plotter : pyvista.Plotter, optional
        Draw into this plotter (its active subplot); default a new one.
    labels : sequence of k str, optional
        Vertex names; default ``x1 … xk``.
    points : mapping name → (3, 3) array, optional
        Extra labelled rotations drawn as diamonds, e.g. the centroid and a
        trial point of an iteration.
    edges : bool
        Draw the geodesic between every pair of vertices.
    n_samples : int
        Samples per geodesic edge.
    near_boundary : float
        Radians; vertices with π − ‖w‖ below this also get their faded copy.
    title : str or None
        Text at the top of the view.

    Returns
    -------
    pyvista.Plotter
    """
    group, R = _rotations(group, rotations)
    names = _labels(labels, len(R))
    pl = _plotter(plotter)
    w = np.atleast_2d(group.log(R))
    pl.add_mesh(pv.Sphere(radius=np.pi, theta_resolution=60, phi_resolution=60),
                color="#BBBBBB", opacity=0.12, smooth_shading=True)
    pl.add_mesh(pv.Sphere(radius=np.pi, theta_resolution=12, phi_resolution=12).extract_all_edges(),
                color="#999999", opacity=0.25, line_width=1)
    # Two elements are the ends of one curve, more are a simplex: the key says which.
    curve = len(R) == 2
    legend = [("spheres: the two ends at their rotation vectors" if curve
               else "spheres: vertices at their rotation vectors", "#333333")]
    if edges:
        legend = _ball_edges(pl, group, R, n_samples, legend, curve)
    _ball_vertices(pl, w, names, near_boundary)
    for name, rot in (points or {}).items():
        wk = group.log(group.check(rot))
        pl.add_mesh(pv.Sphere(radius=0.09, center=wk), color="black")
        # the label sits a little above its point, clear of a vertex's label at the same place
        pl.add_point_labels((wk + [0.0, 0.0, 0.45])[None], [name], font_size=16,
                            text_color="black", shape=None, show_points=False,
                            always_visible=True)
    if points:
        legend.append(("black: the labelled points", "black"))
    pl.show_grid(xtitle="w1 (rad)", ytitle="w2 (rad)", ztitle="w3 (rad)", font_size=12,
                 color="#444444", bounds=[-np.pi, np.pi] * 3)
    _key(pl, legend, top=True)
    if title:
        pl.add_text(title, position="upper_edge", font_size=12)
    pl.camera_position = [(12.0, -16.0, 9.0), (0.0, 0.0, 0.0), (0.0, 0.0, 1.0)]
    pl.camera.zoom(0.85)
    return pl


def so3_frames(rotations: ArrayLike, *, group: LieGroup | None = None,
               plotter: pv.Plotter | None = None, labels: Sequence[str] | None = None,
               spacing: float = 2.6,
               title: str | None = "Each vertex as a coordinate frame") -> pv.Plotter:
    """Rotations as coordinate frames: the columns of ``R`` as arrows, side by side.

    Frame ``k`` sits at ``(k · spacing, 0, 0)``; its x, y, z arrows are
    ``R[:, 0], R[:, 1], R[:, 2]`` (unit length), coloured vermillion, green
    and blue. A thin grey frame at each position shows the identity.

    Parameters
    ----------
    rotations : array, shape (k, 3, 3)
    group : LieGroup, optional
        Validates the rotations (``group.check``); default ``SO3()``.
    plotter, labels, title
        As in :func:`so3_ball`.
    spacing : float
        Distance between frame origins, in arrow lengths.

    Returns
    -------
    pyvista.Plotter
    """
    group, R = _rotations(group, rotations)
    names = _labels(labels, len(R))
    pl = _plotter(plotter)
    for k, (Rk, name) in enumerate(zip(R, names, strict=True)):
        origin = np.array([k * spacing, 0.0, 0.0])
        for axis in range(3):
            pl.add_mesh(pv.Line(origin, origin + np.eye(3)[axis]), color="#AAAAAA", line_width=1)
            pl.add_mesh(pv.Arrow(start=origin, direction=Rk[:, axis], scale=1.0,
                                 tip_length=0.25, tip_radius=0.08, shaft_radius=0.03),
                        color=AXIS_COLOURS[axis], smooth_shading=True)
        pl.add_point_labels((origin - [0.0, 0.0, 1.25])[None], [name], font_size=18,
                            text_color=PALETTE[k % len(PALETTE)], shape=None,
                            show_points=False, always_visible=True)
    _key(pl, [("x axis: R[:, 0]", AXIS_COLOURS[0]), ("y axis: R[:, 1]", AXIS_COLOURS[1]),
              ("z axis: R[:, 2]", AXIS_COLOURS[2]), ("thin grey: identity frame", "#777777")])
    if title:
        pl.add_text(title, position="upper_edge", font_size=12)
    centre = ((len(R) - 1) * spacing / 2, 0.0, 0.0)
    pl.camera_position = [(centre[0] + 2.0, -3.2 * max(len(R), 2) - 2.0, 2.5), centre,
                          (0.0, 0.0, 1.0)]
    pl.reset_camera()
    pl.camera.zoom(1.05)
    return pl


# ------------------------------------------------------------------ volumes
def _volume(volume: Image | ArrayLike, spacing: ArrayLike | None,
            what: str) -> tuple[np.ndarray, tuple[float, float, float]]:
    """The intensities and spacing (mm) of an :class:`~liegeo.image.Image` or a plain array.

    A plain array takes ``spacing`` (default 1 mm); an Image brings its own,
    which ``spacing`` must then agree with (:func:`liegeo.image.as_image`).
    """
    if isinstance(volume, Image):
        img = as_image(volume, spacing)
        vol, sp = img.array, img.spacing
    else:
        vol = np.asarray(volume)
        sp = (1.0, 1.0, 1.0) if spacing is None else spacing
    if vol.ndim != 3:
        raise ValueError(f"{what} must be a 3-D array (nx, ny, nz), got shape {vol.shape}")
    sp = np.asarray(sp, dtype=float)
    if sp.shape != (3,) or not np.all(sp > 0) or not np.all(np.isfinite(sp)):
        raise ValueError(f"spacing must be three positive voxel sizes in mm, got {spacing!r}")
    return vol, (float(sp[0]), float(sp[1]), float(sp[2]))


def _image_data(volume: np.ndarray, spacing: tuple[float, float, float],
                what: str) -> pv.ImageData:
    """A pyvista grid in liegeo's physical coordinates: origin at the volume centre."""
    vol = np.asarray(volume)
    sp = np.asarray(spacing, dtype=float)
    origin = -(np.asarray(vol.shape[:3]) - 1) / 2 * sp
    grid = pv.ImageData(dimensions=vol.shape[:3], spacing=tuple(sp), origin=tuple(origin))
    flat = vol.reshape(-1, 3, order="F") if vol.ndim == 4 else vol.ravel(order="F")
    grid.point_data[what] = flat
    return grid


def _window(volume: np.ndarray, percentiles: tuple[float, float]) -> np.ndarray:
    """Intensities mapped to [0, 1] between two percentiles (a display window)."""
    v = np.asarray(volume, dtype=float)
    if not np.all(np.isfinite(v)):
        raise ValueError("volume contains NaN or inf")
    lo, hi = np.percentile(v, percentiles)
    return np.clip((v - lo) / (hi - lo if hi > lo else 1.0), 0.0, 1.0)


#: A windowed intensity (0–1) that suits ``background=`` for MRI: the air around a head
#: is 0, tissue well above 0.02.
BACKGROUND = 0.02


def _slices(grid: pv.ImageData, x: float, y: float, z: float, level: str | None,
            background: float | None) -> pv.MultiBlock:
    """Three orthogonal slices; with ``background``, each without the cells whose ``level``
    (a point array, 0–1; for RGB the brightest channel) is below it, so that the black
    air around a head does not hide the other planes."""
    slices = grid.slice_orthogonal(x=x, y=y, z=z)
    if background is None:
        return slices
    kept = pv.MultiBlock()
    for block in slices:
        values = np.asarray(block.point_data[level], dtype=float)
        block.point_data["tissue"] = values.max(axis=1) / 255.0 if values.ndim == 2 else values
        cut = block.threshold(background, scalars="tissue", all_scalars=True)
        kept.append(cut if cut.n_cells else block)
    return kept


def _slice_labels(pl: pv.Plotter, grid: pv.ImageData, title: str | None) -> None:
    # three labels an axis, whole millimetres, on the furthest edges: the default five on
    # the outer edges overlapped at the corners
    pl.show_grid(xtitle="x (mm)", ytitle="y (mm)", ztitle="z (mm)", font_size=11,
                 color="#444444", n_xlabels=3, n_ylabels=3, n_zlabels=3, fmt="%.0f",
                 location="furthest")
    if title:
        pl.add_text(title, position="upper_edge", font_size=12)
    pl.camera_position = "iso"
    pl.camera.azimuth = -20.0
    pl.reset_camera()
    pl.camera.zoom(0.85)


def orthogonal_slices(volume: Image | ArrayLike, spacing: ArrayLike | None = None, *,
                      plotter: pv.Plotter | None = None, centre: ArrayLike | None = None,
                      cmap: str = "gray", percentiles: tuple[float, float] = (1.0, 99.0),
                      title: str | None = None, background: float | None = None) -> pv.Plotter:
    """Three orthogonal planes through a volume, in physical millimetres.

    Coordinates are liegeo's (:mod:`liegeo.warp`): array axis 0, 1, 2 is drawn
    along x, y, z, in mm, with the origin at the volume centre.

    Parameters
    ----------
    volume : Image or array, shape (nx, ny, nz)
        Intensities.
    spacing : (3,) floats, optional
        Voxel size along each axis, mm (default: the Image's own, or 1 mm).
    centre : (3,) floats, optional
        Voxel indices where the planes cross; default the middle.
    cmap : str
        Matplotlib colour map name.
    percentiles : (low, high)
        Display window: intensities below/above these percentiles saturate.
    plotter, title
        As in :func:`so3_ball`.
    background : float, optional
        Leave out the slices' cells whose windowed intensity (0–1) is below this
        (e.g. :data:`BACKGROUND`), so that air does not hide the other planes;
        default: draw the full planes.

    Returns
    -------
    pyvista.Plotter
    """
    vol, spacing = _volume(volume, spacing, "volume")
    grid = _image_data(_window(vol, percentiles), spacing, "intensity")
    pl = _plotter(plotter)
    x, y, z = _centre(vol.shape, spacing, centre)
    pl.add_mesh(_slices(grid, x, y, z, "intensity", background), scalars="intensity",
                cmap=cmap, clim=(0.0, 1.0), show_scalar_bar=False, lighting=False)
    pl.add_mesh(grid.outline(), color="#444444")
    _slice_labels(pl, grid, title)
    return pl


def _centre(shape: tuple[int, ...], spacing: ArrayLike,
            centre: ArrayLike | None) -> tuple[float, float, float]:
    """Physical position (mm, origin at the volume centre) of the voxel index ``centre``."""
    middle = (np.asarray(shape[:3]) - 1) / 2
    idx = middle if centre is None else np.asarray(centre, float)
    return tuple(float(c) for c in (idx - middle) * np.asarray(spacing, dtype=float))


def volume_overlay(fixed: Image | ArrayLike, moving: Image | ArrayLike,
                   spacing: ArrayLike | None = None,
                   *, plotter: pv.Plotter | None = None, centre: ArrayLike | None = None,
                   percentiles: tuple[float, float] = (1.0, 99.0),
                   title: str | None = "fixed (magenta) + moving (green)",
                   background: float | None = None) -> pv.Plotter:
    """Orthogonal slices of two volumes blended in colour: where aligned they turn grey.

    The fixed volume goes into the red and blue channels (magenta), the
    (registered, resampled) moving volume into green. Structures that
    coincide add up to grey/white; a misalignment shows as magenta and green
    fringes. Both volumes must be on the same grid — pass the moving image
    already warped onto the fixed grid.

    Parameters
    ----------
    fixed, moving : Image or arrays, shape (nx, ny, nz)
        Intensities on one grid (contrasts may differ; each is windowed alone).
    spacing : (3,) floats, optional
        Voxel size, mm (default: the fixed Image's own, or 1 mm).
    centre, percentiles, plotter, title, background
        As in :func:`orthogonal_slices` (``background``: of the brighter volume).

    Returns
    -------
    pyvista.Plotter
    """
    f, spacing = _volume(fixed, spacing, "fixed")
    m, moving_spacing = _volume(moving, spacing, "moving")
    if f.shape != m.shape or not np.allclose(moving_spacing, spacing):
        raise ValueError(f"fixed and moving must share one grid: shapes {f.shape} and {m.shape}, "
                         f"spacings {spacing} and {moving_spacing} mm")
    fw, mw = _window(f, percentiles), _window(m, percentiles)
    rgb = (255 * np.stack([fw, mw, fw], axis=-1)).astype(np.uint8)
    grid = _image_data(rgb, spacing, "rgb")
    pl = _plotter(plotter)
    x, y, z = _centre(f.shape, spacing, centre)
    pl.add_mesh(_slices(grid, x, y, z, "rgb", background), scalars="rgb", rgb=True,
                lighting=False)
    pl.add_mesh(grid.outline(), color="#444444")
    _slice_labels(pl, grid, title)
    return pl


# ----------------------------------------------------------------- SL(3)
def sl3_cube(A: ArrayLike, *, group: LieGroup | None = None, plotter: pv.Plotter | None = None,
             subdivisions: int = 2, title: str | None = None) -> pv.Plotter:
    """An SL(3) element as what it does to the unit cube.

    The cube ``[-1/2, 1/2]³`` (volume 1), with a grid on its faces, is mapped
    by ``x ↦ A x`` and drawn solid; the original stays as a wireframe. Since
    det A = 1 the deformed cube still has volume 1: SL(3) stretches and
    shears (Iwasawa A = K D N, Eqs. (14)–(16)) but never changes volume.

    Parameters
    ----------
    A : array, shape (3, 3)
        The element, validated by ``group.check``.
    group : LieGroup, optional
        Default ``SL3()``.
    subdivisions : int
        Grid lines per cube edge are ``2**subdivisions``.
    plotter : pyvista.Plotter, optional
    title : str, optional
        Default: the matrix and its determinant.

    Returns
    -------
    pyvista.Plotter
    """
    group = by_name("SL3") if group is None else group
    A = group.check(A)
    if A.shape != (3, 3):
        raise ValueError(f"sl3_cube draws one element of shape (3, 3), got {A.shape}")
    cube = pv.Box(bounds=(-0.5, 0.5, -0.5, 0.5, -0.5, 0.5), level=2**subdivisions - 1,
                  quads=True)
    moved = cube.copy()
    moved.points = cube.points @ A.T
    pl = _plotter(plotter)
    pl.add_mesh(cube, style="wireframe", color="#555555", line_width=1)
    pl.add_mesh(moved, color="#56B4E9", opacity=0.75, show_edges=True, edge_color="#0072B2",
                smooth_shading=False)
    _key(pl, [("grey wireframe: unit cube (identity)", "#555555"),
              ("blue solid: A · cube", "#0072B2")])
    if title is None:
        rows = "\n".join("  ".join(f"{v:6.3f}" for v in row) for row in A)
        title = f"A =\n{rows}\ndet A = {np.linalg.det(A):.4f}  (volume kept)"
    pl.add_text(title, position=(0.02, 0.8), viewport=True, font_size=10, font="courier")
    pl.show_grid(xtitle="x", ytitle="y", ztitle="z", font_size=11, color="#444444")
    pl.camera_position = "iso"
    pl.reset_camera()
    pl.camera.zoom(0.85)
    return pl
