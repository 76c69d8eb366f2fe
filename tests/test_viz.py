"""Plots of liegeo.viz: drawn data against independent references, PNGs not blank or clipped.

The runs are real :func:`liegeo.nelder_mead` runs, kept short (≤ 45
iterations). The references for what must be drawn are computed here without
liegeo: rotation vectors by ``scipy.spatial.transform.Rotation``, Iwasawa
coordinates by a QR decomposition, angles by ``atan2`` of matrix entries,
convergence curves by ``scipy.optimize.minimize(method="Nelder-Mead")``.
"""

import numpy as np
import pytest
from helpers import (
    GROUPS,
    assert_not_blank,
    assert_not_clipped,
    finite_rows,
    make_case_2d,
    make_registration,
    make_run,
    reference_coords,
    render,
    rosenbrock,
)
from matplotlib.figure import Figure
from mpl_toolkits.mplot3d.art3d import Text3D
from scipy.optimize import minimize

from liegeo import SO3, Image, Rn, nelder_mead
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


def coordinate_layer(view):
    """The SimplexLayer of the coordinate panel (chart, circle, R² plane or π-ball)."""
    return view.layer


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
        pairs = finite_rows(view.ball_layer.wraps.data()).reshape(-1, 2, 3)
        for exit_, entry in pairs:
            # both on the sphere of radius π and opposite: the same half-turn
            np.testing.assert_allclose(np.linalg.norm(exit_), np.pi, rtol=1e-12)
            np.testing.assert_allclose(entry, -exit_, atol=0.2)   # 0.2 rad: one sample step
        wrapped += len(pairs)
        for piece in np.split(view.ball_layer.edges.data(),
                              np.flatnonzero(np.isnan(view.ball_layer.edges.data()[:, 0]))):
            piece = finite_rows(piece)
            # no drawn segment jumps across the ball
            assert np.all(np.linalg.norm(np.diff(piece, axis=0), axis=1) < np.pi)
    assert wrapped > 0, "this run starts near the boundary: some geodesic must wrap"


def test_so3_zoom_panel_draws_a_boundary_crossing_in_one_zoomed_piece():
    """The zoom panel takes, of ω and its twin ω − 2π ω/|ω| (the same rotation, by scipy),
    the one nearer the centroid: a simplex across the boundary is one small piece."""
    from scipy.spatial.transform import Rotation

    from liegeo.viz.simplex_so3 import unwrap_near
    g = SO3()
    axis = np.array([0.6, 0.0, 0.8])
    target = g.exp(-2.6 * axis)
    result = nelder_mead(lambda R: float(g.distance(target, R) ** 2), g.exp(3.0 * axis), g,
                         steps=0.4, maxiter=15)
    view = simplex_view(result)
    crossing = 0
    for rec in result.history:
        view.show(rec.iteration)
        if len(finite_rows(view.ball_layer.wraps.data())):
            crossing += 1
            spans = [np.ptp(lim) for lim in (view.zoom.get_xlim(), view.zoom.get_ylim(),
                                             view.zoom.get_zlim())]
            # the simplex has sides of about 0.4 rad: a zoom box well inside the 2π ball
            assert max(spans) < 2.0, spans
        edges = finite_rows(view.layer.edges.data())
        assert np.all(np.linalg.norm(np.diff(edges, axis=0), axis=1) < np.pi)
    assert crossing > 0
    w = np.array([[0.0, 0.0, 3.1], [0.1, 0.0, 0.2]])
    got = unwrap_near(w, np.array([0.0, 0.0, -3.0]))
    np.testing.assert_allclose(got[1], w[1])                  # the nearer one is kept
    np.testing.assert_allclose(Rotation.from_rotvec(got).as_matrix(),
                               Rotation.from_rotvec(w).as_matrix(), atol=1e-12)
    assert got[0][2] < 0, "the twin of (0, 0, 3.1) is (0, 0, 3.1 − 2π)"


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


@pytest.mark.parametrize("rotvec_deg", [(0, 0, 0), (0, 0, 90), (90, 0, 0), (5, -8, 170)])
def test_volume_pictures_name_the_patient_sides_nibabel_names(rotvec_deg):
    """A volume's axis labels say which patient sides each array axis runs between; the
    reference is nibabel's aff2axcodes of the same orientation (RAS affine)."""
    from nibabel.orientations import aff2axcodes
    from scipy.spatial.transform import Rotation

    from liegeo.viz.registration_plots import label_image_axes

    ras = Rotation.from_rotvec(np.deg2rad(rotvec_deg)).as_matrix()
    lps = np.diag([-1.0, -1.0, 1.0]) @ ras
    towards = aff2axcodes(np.block([[ras, np.zeros((3, 1))], [np.zeros((1, 3)), 1.0]]))
    opposite = {"L": "R", "R": "L", "A": "P", "P": "A", "S": "I", "I": "S"}
    ax = Figure().add_subplot()
    label_image_axes(ax, Image(np.zeros((4, 5, 3)), direction=lps), "t")
    for label, k, arrow in ((ax.get_xlabel(), 1, "→"), (ax.get_ylabel(), 0, "↓")):
        end = label.split(": ")[1].replace("≈", "")
        assert end == f"{opposite[towards[k]]} {arrow} {towards[k]}", (label, towards)
    edge_letters = sorted(t.get_text().replace("≈", "") for t in ax.texts)
    assert edge_letters == sorted([towards[0], opposite[towards[0]], towards[1],
                                   opposite[towards[1]]])
    # a plane has no patient sides
    ax2 = Figure().add_subplot()
    label_image_axes(ax2, Image(np.zeros((4, 5))), "t")
    assert ax2.get_xlabel() == "axis 1 (mm)" and not ax2.texts


def test_overlays_show_the_start_given_and_the_mi_given():
    fixed, moving, *_ = make_case_2d()
    start = np.array([[1.0, 0.0, 2.0], [0.0, 1.0, -1.0], [0.0, 0.0, 1.0]])
    fig = plot_overlays(fixed, moving, np.eye(3), start=start, before="before (start: X)",
                        mi=(0.1234, 1.5678), mi_label="elsewhere")
    titles = [ax.get_title() for ax in fig.axes]
    assert sum("before (start: X)" in t for t in titles) == 3
    assert any("MI = 0.123 nats (elsewhere)" in t for t in titles)
    assert any("MI = 1.568 nats (elsewhere)" in t for t in titles)
    # the first row shows moving ∘ start: its blend differs from the identity's
    plain = plot_overlays(fixed, moving, np.eye(3))
    a, b = fig.axes[1].images[0].get_array(), plain.axes[1].images[0].get_array()
    assert np.abs(np.asarray(a, float) - np.asarray(b, float)).max() > 0.1
