"""Plots of liegeo.viz: drawn data against independent references, PNGs not blank or clipped.

The runs are real :func:`liegeo.nelder_mead` runs, kept short (≤ 45
iterations). The references for what must be drawn are computed here without
liegeo: rotation vectors by ``scipy.spatial.transform.Rotation``, Iwasawa
coordinates by a QR decomposition, angles by ``atan2`` of matrix entries,
convergence curves by ``scipy.optimize.minimize(method="Nelder-Mead")``.
"""

import functools

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.text import Text
from mpl_toolkits.mplot3d.art3d import Text3D
from mpl_toolkits.mplot3d.proj3d import proj_transform
from scipy.optimize import minimize
from scipy.spatial.transform import Rotation

from liegeo import SE2, SE3, SL2, SO2, SO3, Image, Rn, make_case, nelder_mead, register
from liegeo.history import OPERATIONS
from liegeo.viz import (
    checkerboard,
    color_blend,
    first_record,
    mi_profile,
    operation_counts,
    plot_convergence,
    plot_iteration,
    plot_joint_histogram,
    plot_mi_profile,
    plot_overlays,
    simplex_view,
)
from liegeo.viz.convergence import best_values
from liegeo.viz.style import OPERATION_COLORS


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


def coordinate_layer(view):
    """The SimplexLayer of the coordinate panel (chart, circle, R² plane or π-ball)."""
    return view.layer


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


# -------------------------------------------------------------------------- tests
@pytest.mark.parametrize("name", GROUPS)
def test_simplex_view_draws_the_vertices_where_the_references_put_them(name):
    result, f = make_run(name)
    view = simplex_view(result, f=f)
    for i in (0, len(result.history) // 2, len(result.history) - 1):
        view.show(i)
        rec = result.history[i]
        drawn = coordinate_layer(view).vertices.data()
        expected = reference_coords(name, rec.simplex_before)
        # 1e-9: the references use other algorithms (QR, quaternions) on the same matrices
        np.testing.assert_allclose(finite_rows(drawn), expected, atol=1e-9)


@pytest.mark.parametrize("name", GROUPS)
def test_every_trial_point_is_drawn_in_its_operations_artist(name):
    result, f = make_run(name)
    view = simplex_view(result, f=f)
    layer = coordinate_layer(view)
    for rec in result.history[:8]:
        view.show(rec.iteration)
        for op in OPERATIONS:
            points = [t.point for t in rec.trials if t.name == op]
            drawn = finite_rows(layer.trials[op].data())
            assert len(drawn) == len(points)
            if points:
                # 1e-9: independent reference on the same matrices, as above
                np.testing.assert_allclose(drawn, reference_coords(name, points), atol=1e-9)
            assert layer.trials[op].line.get_color() == OPERATION_COLORS[op]
        accepted = [t.point for t in rec.trials if t.accepted]
        np.testing.assert_allclose(finite_rows(layer.accepted.data()),
                                   reference_coords(name, accepted), atol=1e-9)


def test_r2_operation_ray_passes_through_the_centroid_and_the_worst_vertex():
    result, f = make_run("R2")
    view = simplex_view(result, f=f)
    rec = first_record(result, "contract_inside")
    view.show(rec.iteration)
    ray = finite_rows(view.layer.ray.data())
    c, w = rec.centroid, rec.simplex_before[-1]
    # every sample lies on the line through c and w (cross product ~ 0)
    d = w - c
    cross = (ray[:, 0] - c[0]) * d[1] - (ray[:, 1] - c[1]) * d[0]
    np.testing.assert_allclose(cross, 0.0, atol=1e-12)   # exact arithmetic up to rounding
    assert np.min(np.linalg.norm(ray - w, axis=1)) < 1e-12


def test_so3_geodesics_that_leave_the_ball_are_cut_at_antipodes():
    g = SO3()
    axis = np.array([0.6, 0.0, 0.8])
    target = g.exp(-2.6 * axis)     # 0.6π rad on the far side of the half-turn about axis
    result = nelder_mead(lambda R: float(g.distance(target, R) ** 2), g.exp(3.0 * axis), g,
                         steps=0.4, maxiter=15)
    view = simplex_view(result)
    wrapped = 0
    for rec in result.history:
        view.show(rec.iteration)
        pairs = finite_rows(view.layer.wraps.data()).reshape(-1, 2, 3)
        for exit_, entry in pairs:
            # both on the sphere of radius π and opposite: the same half-turn
            np.testing.assert_allclose(np.linalg.norm(exit_), np.pi, rtol=1e-12)
            np.testing.assert_allclose(entry, -exit_, atol=0.2)   # 0.2 rad: one sample step
        wrapped += len(pairs)
        for piece in np.split(view.layer.edges.data(),
                              np.flatnonzero(np.isnan(view.layer.edges.data()[:, 0]))):
            piece = finite_rows(piece)
            # no drawn segment jumps across the ball
            assert np.all(np.linalg.norm(np.diff(piece, axis=0), axis=1) < np.pi)
    assert wrapped > 0, "this run starts near the boundary: some geodesic must wrap"


@pytest.mark.parametrize("name", [*GROUPS, "R2-stair"])
def test_simplex_view_png_is_not_blank_and_not_clipped(name, png_dir):
    result, f = make_run(name)
    counts = operation_counts(result)
    op = "shrink" if counts["shrink"] else max(counts, key=counts.get)
    rec = first_record(result, op)
    fig = plot_iteration(result, rec.iteration, f=f)
    pixels = render(fig, png_dir / f"viz_simplex_{name}_{op}.png")
    assert_not_blank(pixels)
    assert_not_clipped(fig)


def test_first_record_finds_the_first_of_each_operation_and_explains_absence():
    result, _ = make_run("SO3")
    ops = [r.operation for r in result.history]
    for op in OPERATIONS:
        assert op in ops, f"the SO3 staircase run should show every operation, got {set(ops)}"
        assert first_record(result, op).iteration == ops.index(op)
    later = first_record(result, "reflect", start=ops.index("reflect") + 1)
    assert later.iteration == ops.index("reflect", ops.index("reflect") + 1)
    r2, _ = make_run("R2")
    assert operation_counts(r2)["shrink"] == 0   # Rosenbrock is smooth: contractions succeed
    with pytest.raises(ValueError, match="no 'shrink'"):
        first_record(r2, "shrink")
    with pytest.raises(ValueError, match="unknown operation"):
        first_record(result, "reflection")
    assert sum(operation_counts(result).values()) == len(result.history)


def test_best_values_match_scipy_nelder_mead_on_r2():
    simplex = np.array([[-1.2, 1.0], [-0.7, 1.0], [-1.2, 1.5]])
    ours = nelder_mead(rosenbrock, simplex[0], Rn(2), initial_simplex=simplex, maxiter=30,
                       xtol=0.0, ftol=0.0)
    seen = []
    # scipy counts its iterations from 1, so maxiter=31 runs 30 of them
    ref = minimize(rosenbrock, simplex[0], method="Nelder-Mead", callback=lambda xk: seen.append(
        rosenbrock(xk)), options={"initial_simplex": simplex, "maxiter": 31, "xatol": 0.0,
                                  "fatol": 0.0})
    it, ev, best = best_values(ours)
    np.testing.assert_array_equal(it, np.arange(31))
    # scipy takes the same steps on Rⁿ (MATH.md §3): the same values to rounding
    np.testing.assert_allclose(best[1:], seen, rtol=1e-12)
    assert ev[-1] == ref.nfev == ours.nfev


def test_convergence_plot_draws_geometric_solid_and_local_dashed(png_dir):
    geo, _ = make_run("SL2")
    loc, _ = make_run("SL2", chart="iwasawa")
    fig = plot_convergence({"SL(2)": geo, "Iwasawa coordinates": loc})
    ax_it, ax_ev = fig.axes[:2]
    styles = {line.get_label(): line.get_linestyle() for line in ax_it.lines}
    assert styles == {"SL(2) (geometric)": "-", "Iwasawa coordinates (local)": "--"}
    for line, run in zip(ax_ev.lines, (geo, loc), strict=True):
        np.testing.assert_array_equal(line.get_xdata(), best_values(run)[1])
        np.testing.assert_array_equal(line.get_ydata(), best_values(run)[2])
        assert line.get_xdata()[-1] == run.nfev
    pixels = render(fig, png_dir / "viz_convergence_sl2.png")
    assert_not_blank(pixels)
    assert_not_clipped(fig)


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


@pytest.fixture
def case():
    return make_case_2d()


@pytest.fixture
def registration():
    return make_registration()


def test_convergence_of_a_registration_counts_every_evaluation_of_every_run(registration,
                                                                            png_dir):
    fixed, moving, result = registration
    it, ev, best = best_values(result)
    assert len(it) == result.nit + len(result.runs)   # each run adds its start simplex
    assert it[-1] == result.nit and ev[-1] == result.nfev
    # after the last iteration of each run, -best is the MI the registration recorded
    ends = np.cumsum([len(run.result.history) for run in result.runs]) - 1
    np.testing.assert_array_equal(-best[ends + np.arange(1, len(ends) + 1)], result.mi[ends])
    fig = plot_convergence({"rigid+SL": result}, negate=True,
                           ylabel="mutual information (nats)")
    assert fig.axes[0].lines[0].get_label() == "rigid+SL (geometric)"
    pixels = render(fig, png_dir / "viz_convergence_registration.png")
    assert_not_blank(pixels)
    assert_not_clipped(fig)


def test_checkerboard_and_blend_take_the_right_tiles_and_channels():
    a = np.arange(64.0).reshape(8, 8)
    b = 100.0 - a
    cb = checkerboard(a, b, tiles=4)    # tiles of 2×2 pixels
    na = np.clip((a - np.percentile(a, 1)) / (np.percentile(a, 99) - np.percentile(a, 1)), 0, 1)
    nb = np.clip((b - np.percentile(b, 1)) / (np.percentile(b, 99) - np.percentile(b, 1)), 0, 1)
    np.testing.assert_allclose(cb[:2, :2], na[:2, :2])   # tile (0, 0): first image
    np.testing.assert_allclose(cb[:2, 2:4], nb[:2, 2:4])  # tile (0, 1): second image
    np.testing.assert_allclose(cb[2:4, 2:4], na[2:4, 2:4])
    rgb = color_blend(a, b)
    np.testing.assert_allclose(rgb[..., 0], na)
    np.testing.assert_allclose(rgb[..., 1], nb)
    np.testing.assert_allclose(rgb[..., 2], na)
    with pytest.raises(ValueError, match="differ in shape"):
        checkerboard(a, b[:4])


def test_joint_histogram_counts_every_masked_voxel_once():
    rng = np.random.default_rng(1)
    a, b = rng.random((30, 40)), rng.random((30, 40))
    mask = rng.random((30, 40)) < 0.7
    ax = plot_joint_histogram(a, b, bins=16, mask=mask)
    counts = np.expm1(ax.images[0].get_array())
    np.testing.assert_allclose(counts.sum(), mask.sum(), rtol=1e-12)   # log1p/expm1 round trip


def test_mi_profile_peaks_at_the_true_transform(case, png_dir):
    fixed, moving, g, truth, _ = case
    offsets = np.linspace(-6.0, 6.0, 13)   # translation t_x in mm, 1 mm apart
    mi = mi_profile(fixed, moving, g, truth, 1, offsets, bins=24)
    assert offsets[np.argmax(mi)] == 0.0
    ax = plot_mi_profile(offsets, mi, "$t_x$ offset from the truth (mm)", marks={"truth": 0.0})
    pixels = render(ax.figure, png_dir / "viz_mi_profile.png")
    assert_not_blank(pixels)
    assert_not_clipped(ax.figure)


def test_overlays_before_and_after(case, png_dir):
    fixed, moving, g, truth, matrix = case
    fig = plot_overlays(fixed, moving, matrix, bins=24)
    titles = [ax.get_title() for ax in fig.axes if "joint histogram" in ax.get_title()]
    assert [t.split(":")[0] for t in titles] == ["before (identity)", "after registration"]
    mis = [float(t.split("MI = ")[1].split()[0]) for t in titles]
    assert mis[1] > mis[0], f"MI after registration should be larger: {mis}"
    pixels = render(fig, png_dir / "viz_overlays.png")
    assert_not_blank(pixels)
    assert_not_clipped(fig)


def test_registration_plots_take_plain_arrays_with_spacing(case):
    fixed, moving, g, truth, matrix = case
    anisotropic = (0.7, 1.3)   # not 1 mm: a plain array without it would be misplaced
    f = Image(fixed.array, anisotropic, "f")
    m = Image(moving.array, anisotropic, "m")
    offsets = [-2.0, 0.0, 2.0]
    np.testing.assert_array_equal(mi_profile(f.array, m.array, g, truth, 1, offsets, bins=24,
                                             spacing=anisotropic),
                                  mi_profile(f, m, g, truth, 1, offsets, bins=24))
    by_image = plot_overlays(f, m, matrix, bins=24)
    by_array = plot_overlays(f.array, m.array, matrix, bins=24, spacing=anisotropic)
    for a, b in zip(by_image.axes, by_array.axes, strict=True):
        assert a.get_title() == b.get_title()          # the MI values are in the titles
    with pytest.raises(ValueError, match="differ in shape"):
        plot_joint_histogram(f.array, m.array[:-1])
    with pytest.raises(ValueError, match="mask has shape"):
        plot_joint_histogram(f.array, m.array, mask=np.ones((2, 2), bool))


SYMBOLS = {"reflect": "$x_r$", "expand": "$x_e$", "contract_outside": "$x_{oc}$",
           "contract_inside": "$x_{ic}$"}


@pytest.mark.parametrize("name", GROUPS)
def test_vertices_and_trial_points_are_labelled_where_they_are_drawn(name):
    result, f = make_run(name)
    view = simplex_view(result, f=f)
    for op in ("reflect", "shrink"):
        counts = operation_counts(result)
        if not counts[op]:
            continue
        rec = first_record(result, op)
        view.show(rec.iteration)
        shown = {}
        for t in view.layer.labels.texts:
            if t.get_visible():
                pos = t.get_position_3d() if isinstance(t, Text3D) else t.get_position()
                shown[t.get_text()] = np.asarray(pos, float)
        want = {f"$x_{{{i + 1}}}$": q for i, q in
                enumerate(reference_coords(name, rec.simplex_before))}
        vertex = 1
        for trial in rec.trials:
            if trial.name == "shrink":
                # the shrink trials move x_2, x_3, … towards x_1 in order (MATH.md §3 step 5)
                vertex += 1
                label = f"$x_{{{vertex}}}'$"
            else:
                label = SYMBOLS[trial.name]
            want[label] = reference_coords(name, [trial.point])[0]
        assert sorted(shown) == sorted(want), (op, sorted(shown))
        for label, q in want.items():
            # 1e-9: independent references on the same matrices, as above
            np.testing.assert_allclose(shown[label], q, atol=1e-9, err_msg=label)
