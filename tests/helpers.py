"""Helpers shared by test modules (imported as ``from helpers import …``; pytest puts
tests/ on the path). Test modules import from here or conftest.py, never from each other.

The Nelder–Mead runs on each group (:func:`make_run`), the independent references for
where their vertices are drawn (:func:`reference_coords`), the render checks of figures
and a small 2-D registration case, moved here from test_viz.py.
"""

import functools

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.text import Text
from mpl_toolkits.mplot3d.art3d import Text3D
from mpl_toolkits.mplot3d.proj3d import proj_transform
from scipy.spatial.transform import Rotation

from liegeo import SE2, SE3, SL2, SO2, SO3, Image, Rn, make_case, nelder_mead, register


def turn_about_axis_0_1(d, angle, shift):
    """The ``(d + 1)²`` homogeneous matrix turning by ``angle`` (rad) in the plane of axes 0, 1
    and shifting by ``shift`` (mm): a rigid transform for the MI tests."""
    m = np.eye(d + 1)
    c, s = np.cos(angle), np.sin(angle)
    m[:2, :2] = [[c, -s], [s, c]]
    m[:d, d] = shift
    return m


def rosenbrock(x):
    return float((1 - x[0]) ** 2 + 10 * (x[1] - x[0] ** 2) ** 2)


def staircase(distance_squared, levels):
    """A piecewise-constant objective (f rounded down to 1/levels), which makes shrinks happen."""
    return lambda x: float(np.floor(levels * distance_squared(x)) / levels)


@functools.cache
def make_run(name: str, chart: str | None = None):
    """(result, f) of a short run on the group ``name`` (cached: runs are shared by tests)."""
    if name == "R2":
        return nelder_mead(rosenbrock, np.array([-1.2, 1.0]), Rn(2), steps=0.5,
                           maxiter=40), rosenbrock
    if name == "R2-stair":
        f = staircase(lambda x: (x[0] - 1) ** 2 + 5 * (x[1] - 0.5) ** 2, 10)
        return nelder_mead(f, np.array([-1.2, 1.0]), Rn(2), steps=0.5, maxiter=30), f
    group = {"SO2": SO2, "SE2": SE2, "SL2": SL2, "SO3": SO3, "SE3": SE3}[name]()
    if name == "SL2":
        target = group.from_coords(np.array([0.8, 0.3, -0.5]))
        f = staircase(lambda A: np.sum((A - target) ** 2), 20)
        return nelder_mead(f, group.identity(), group, steps=0.4, chart=chart, maxiter=40), f
    if name == "SO3":
        target = group.exp(np.array([0.4, -0.9, 1.3]))
        f = staircase(lambda R: group.distance(target, R) ** 2, 10)
        start = group.exp(np.array([2.5, 0.5, -0.8]))
        return nelder_mead(f, start, group, steps=0.4, chart=chart, maxiter=45), f
    rng = np.random.default_rng(7)
    target = group.exp(rng.normal(size=group.dim))
    start = group.exp(rng.normal(size=group.dim))

    def f(x):
        return float(group.distance(target, x) ** 2)

    return nelder_mead(f, start, group, steps=0.5, chart=chart, maxiter=25), f


GROUPS = ["R2", "SO2", "SE2", "SL2", "SO3", "SE3"]


# --------------------------------------------------------- independent references
def iwasawa_qr(A):
    """(θ, a, b) of A = Rot(θ) diag(eᵃ, e⁻ᵃ) [[1, b], [0, 1]] from a QR decomposition."""
    Q, R = np.linalg.qr(A)
    s = np.sign(np.diag(R))
    Q, R = Q * s, s[:, None] * R
    return np.array([np.arctan2(Q[1, 0], Q[0, 0]), np.log(R[0, 0]), R[0, 1] / R[0, 0]])


def reference_coords(name, xs):
    """Where the vertices ``xs`` must be drawn in the coordinate panel of each view."""
    xs = np.asarray(xs)
    if name in ("R2", "R2-stair"):
        return xs
    if name == "SO2":
        return np.column_stack([xs[:, 0, 0], xs[:, 1, 0]])   # (cos θ, sin θ)
    if name == "SE2":
        return np.column_stack([np.arctan2(xs[:, 1, 0], xs[:, 0, 0]), xs[:, 0, 2], xs[:, 1, 2]])
    if name == "SL2":
        return np.array([iwasawa_qr(A) for A in xs])
    return Rotation.from_matrix(xs[:, :3, :3]).as_rotvec()   # SO3, SE3: the π-ball


def finite_rows(a):
    return a[np.all(np.isfinite(a), axis=1)]


# ------------------------------------------------------------------ render checks
def render(fig, path):
    """Draw ``fig`` with Agg, save it to ``path``; return the RGB pixels (h, w, 3) in [0, 1]."""
    FigureCanvasAgg(fig)
    fig.canvas.draw()
    fig.savefig(path, dpi=80)
    return np.asarray(fig.canvas.buffer_rgba())[..., :3] / 255.0


def assert_not_blank(pixels):
    # A blank or near-blank figure has almost no non-white pixels; every plot
    # here fills at least a few percent of the canvas with lines, text and images.
    ink = np.mean(np.any(pixels < 0.9, axis=-1))
    assert ink > 0.02, f"only {ink:.1%} of the pixels are not white"
    assert pixels.std() > 0.05, f"pixel standard deviation {pixels.std():.3f}: a flat image"


def assert_not_clipped(fig):
    """Every visible text outside the axes' clip boxes lies inside the figure (1 px slack)."""
    renderer = fig.canvas.get_renderer()
    box = fig.bbox
    for t in fig.findobj(Text):
        if not (t.get_visible() and t.get_text().strip()) or t.get_clip_on():
            continue   # clipped texts (labels at data points) are cut at their axes on purpose
        if isinstance(t, Text3D):
            # Text3D reports an unprojected extent: check its projected anchor instead
            ax = t.axes
            x, y, _ = proj_transform(*t.get_position_3d(), ax.get_proj())
            px, py = ax.transData.transform((x, y))
            assert box.x0 <= px <= box.x1 and box.y0 <= py <= box.y1, t.get_text()
            continue
        e = t.get_window_extent(renderer)
        # 1 pixel: rounding of the text extent at 80 dpi
        assert (e.x0 >= box.x0 - 1 and e.y0 >= box.y0 - 1 and e.x1 <= box.x1 + 1
                and e.y1 <= box.y1 + 1), f"text {t.get_text()!r} at {e} leaves the figure {box}"
    tight = fig.get_tightbbox(renderer)
    # 0.05 inch: 3-D panes and ticks may overhang by a few pixels without cutting text
    assert tight.x0 >= -0.05 and tight.y0 >= -0.05, f"content leaves the figure: {tight}"
    assert tight.x1 <= fig.get_figwidth() + 0.05 and tight.y1 <= fig.get_figheight() + 0.05


@functools.cache
def make_case_2d():
    """A smooth synthetic 2-D image and a copy moved by a known rigid motion."""
    y, x = np.mgrid[-40:40, -48:48] / 10.0
    a = np.exp(-((x - 1) ** 2 + y ** 2)) + 0.6 * np.exp(-((x + 2) ** 2 + (y - 1.5) ** 2) * 2)
    a += 0.3 * (np.abs(x) < 3) * (np.abs(y) < 2)
    img = Image(a.astype(np.float32), spacing=(1.0, 1.0), name="blobs")
    g = SE2()
    truth = g.from_coords([0.15, 3.0, -2.0])
    fixed, moving, matrix = make_case(img, (g, truth))
    return fixed, moving, g, truth, matrix


@functools.cache
def make_registration():
    """The rigid+SL pipeline on that case (8 Nelder–Mead runs, about a second)."""
    fixed, moving, *_ = make_case_2d()
    return fixed, moving, register(fixed, moving, "rigid+SL", progress=False, bins=24)


def resample_on_grid(src, src_grid, voxel_to_world, shape):
    """``src`` (voxel→world matrix ``src_grid``) at the world points of a grid of ``shape``
    (voxel→world ``voxel_to_world``), cubic, 0 outside; float32."""
    from scipy.ndimage import map_coordinates

    idx = np.indices(shape).reshape(3, -1)
    world = voxel_to_world[:3, :3] @ idx + voxel_to_world[:3, 3:]
    j = np.linalg.solve(src_grid[:3, :3], world - src_grid[:3, 3:])
    return map_coordinates(src, j, order=3, mode="constant").reshape(shape).astype(np.float32)


def grid_affine(direction, spacing, shape, centre):
    """Voxel→world matrix ``(4, 4)`` of a grid of ``shape`` with axes ``direction`` (3×3,
    columns), voxel size ``spacing`` (mm) and its centre at ``centre`` (mm)."""
    a = np.eye(4)
    a[:3, :3] = np.asarray(direction) * np.asarray(spacing)
    a[:3, 3] = np.asarray(centre) - a[:3, :3] @ ((np.asarray(shape) - 1) / 2)
    return a


def write_nifti(path, array, ras_affine):
    """``array`` as a NIfTI file with ``ras_affine`` as both its sform and qform; the path."""
    import nibabel

    nii = nibabel.Nifti1Image(array, ras_affine)
    nii.set_sform(ras_affine, code="scanner")
    nii.set_qform(ras_affine, code="scanner")
    nibabel.save(nii, path)
    return str(path)
