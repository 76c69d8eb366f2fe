"""Registration accuracy from known transforms on the sample images, and bad input.

The error measure is the required one: the mean over the head (fixed intensity above
a threshold) of ‖T_est x − T_true x‖ in mm, computed here from the voxel grid
independently of the library.
"""

import io
import math
import re
import sys
import warnings

import numpy as np
import pytest
from helpers import assert_not_blank, assert_not_clipped, render
from scipy.linalg import expm
from scipy.spatial.transform import Rotation

from liegeo import data
from liegeo.cases import make_case
from liegeo.errors import BlindObjectiveWarning, NotInGroupError, WrongOptimumWarning
from liegeo.groups import SE2, SO2, Rn
from liegeo.image import Image, NonFiniteVoxelsWarning
from liegeo.registration import (
    REFINE_STEP,
    RegistrationResult,
    downsample,
    make_plan,
    register,
    rms_radius,
)


def mean_displacement_error(est, truth, fixed, threshold):
    """Mean ‖(est − truth) x‖ (mm) over voxels x of ``fixed`` brighter than ``threshold``."""
    idx = np.argwhere(fixed.array > threshold)
    x = (idx - (np.array(fixed.shape) - 1) / 2) * np.array(fixed.spacing)
    d = len(fixed.shape)
    diff = (est[:d, :d] - truth[:d, :d]) @ x.T + (est[:d, d] - truth[:d, d])[:, None]
    return float(np.linalg.norm(diff, axis=0).mean())


def rigid_2d(deg, tx, ty):
    th = np.deg2rad(deg)
    return np.array([[np.cos(th), -np.sin(th), tx], [np.sin(th), np.cos(th), ty], [0, 0, 1]])


def rigid_3d(deg, axis, mm, direction):
    t = np.eye(4)
    t[:3, :3] = Rotation.from_rotvec(np.deg2rad(deg) * np.asarray(axis) / np.linalg.norm(axis)
                                     ).as_matrix()
    t[:3, 3] = mm * np.asarray(direction) / np.linalg.norm(direction)
    return t


HU_HEAD = -500          # CT voxels above this are head (air is −1000 HU)
MRI_BRAIN = 20          # MNI T1 voxels above this are brain (background 0)


@pytest.fixture(scope="module")
def ct_case():
    # 10° and 8 mm (along a diagonal) from the identity, the required test case
    return make_case(data.ct_head(), rigid_2d(10.0, 8 * math.cos(0.6), 8 * math.sin(0.6)))


@pytest.fixture(scope="module")
def mri_volume():
    return data.mri_t1("volume", 2)


@pytest.mark.parametrize("method", ["geometric", "local"])
def test_ct_se2_from_10_degrees_8_mm(ct_case, method):
    fixed, moving, truth = ct_case
    res = register(fixed, moving, "SE2", method=method, progress=False)
    err = mean_displacement_error(res.matrix, truth, fixed, HU_HEAD)
    assert err <= 0.1
    start = mean_displacement_error(np.eye(3), truth, fixed, HU_HEAD)
    assert start > 8                                  # the offset really was large
    assert res.groups == ["SE2"] and res.method == method
    assert res.nit == len(res.history) == len(res.mi)
    assert res.nfev > res.nit
    np.testing.assert_allclose(res.matrix, res.transform[0], atol=0)


@pytest.mark.parametrize("histogram", [None, "plain", "parzen"])
def test_every_level_uses_the_estimator_asked_for(ct_case, histogram, monkeypatch):
    # The finest level's MI is built before the first level runs (the translation grid
    # asks it which kernel to load): it must still be built with register's estimator.
    import sys

    from liegeo.registration import DEFAULT_HISTOGRAM

    module = sys.modules["liegeo.registration.problem"]   # where the MI is built
    built = []
    real = module.MutualInformation

    def spy(*args, **kwargs):
        built.append(kwargs["histogram"])
        return real(*args, **kwargs)

    monkeypatch.setattr(module, "MutualInformation", spy)
    fixed, moving, _ = ct_case
    kw = {} if histogram is None else {"histogram": histogram}
    register(fixed, moving, "SE2", progress=False, **kw)
    assert built == [histogram or DEFAULT_HISTOGRAM] * 2       # the two levels


@pytest.mark.parametrize("bins", [None, 48])
def test_every_level_uses_the_bins_asked_for_and_the_runs_record_them(ct_case, mri_volume,
                                                                       bins, monkeypatch):
    # Default: 32 bins on the coarse level, FINEST_BINS[d] at the finest (3-D: 96); a
    # given number holds on every level.
    import sys

    from liegeo.registration import COARSE_BINS, FINEST_BINS

    assert COARSE_BINS == 32 and FINEST_BINS == {2: 32, 3: 96}    # as the comment says
    module = sys.modules["liegeo.registration.problem"]   # where the MI is built
    built = []
    real = module.MutualInformation

    def spy(*args, **kwargs):
        built.append((args[0].shape, kwargs["bins"]))
        return real(*args, **kwargs)

    monkeypatch.setattr(module, "MutualInformation", spy)
    fixed3, moving3, _ = make_case(mri_volume, rigid_3d(3.0, [1, 2, 2], 2.0, [2, -1, 2]))
    for fixed, moving in (ct_case[:2], (fixed3, moving3)):
        built.clear()
        res = register(fixed, moving, f"SE{fixed.ndim}", progress=False, bins=bins,
                       xtol_mm=0.05)
        coarse, finest = ((COARSE_BINS, FINEST_BINS[fixed.ndim]) if bins is None
                          else (bins, bins))
        half = tuple(-(-s // 2) for s in fixed.shape)            # the ×2 level's shape
        assert sorted(built) == sorted([(half, coarse), (fixed.shape, finest)])
        assert [run.bins for run in res.runs] == [coarse, finest]


def _steeper_half_by_sorting(image, within, samples):
    # An independent reference for finest_samples="edges": the gradient by shifted
    # slices (one-sided at the ends, as np.gradient), the voxels ranked by a full sort.
    a = np.asarray(image.array, float)
    sq = np.zeros(a.shape)
    for axis, h in enumerate(image.spacing):
        b = np.moveaxis(a, axis, 0)
        g = np.empty_like(b)
        g[1:-1] = (b[2:] - b[:-2]) / (2 * h)
        g[0], g[-1] = (b[1] - b[0]) / h, (b[-1] - b[-2]) / h
        sq += np.moveaxis(g, 0, axis) ** 2
    total = int(within.sum())
    keep = max(-(-total // 2), 2 * samples)
    if keep >= total:
        return within
    order = np.argsort(-sq[within], kind="stable")
    chosen = np.zeros(total, bool)
    chosen[order[:keep]] = True
    out = np.zeros(a.shape, bool)
    out[within] = chosen
    return out


@pytest.mark.parametrize("how", ["edges", "foreground", "all", None])
def test_the_finest_level_samples_what_finest_samples_asks_under_the_default_start(
        ct_case, how, monkeypatch):
    # The finest MI is built before the first level runs (the translation grid asks it
    # which kernel to load): it must still be built with the samples asked for. The
    # coarse level samples as before: every voxel, or the mask. None: the default.
    import sys

    from liegeo.registration.start import foreground as carries_mass

    module = sys.modules["liegeo.registration.problem"]   # where the MI is built
    masks = {}
    real = module.MutualInformation

    def spy(*args, **kwargs):
        masks[args[0].shape] = kwargs["mask"]
        return real(*args, **kwargs)

    monkeypatch.setattr(module, "MutualInformation", spy)
    fixed, moving, _ = ct_case
    user = np.zeros(fixed.shape, bool)
    user[20:180, 10:190] = True
    samples = 2000                   # 2 × 2000 is far below half the head: "edges" narrows
    kw = {} if how is None else {"finest_samples": how}
    for mask in (None, user):
        masks.clear()
        res = register(fixed, moving, "SE2", progress=False, mask=mask, xtol_mm=0.05,
                       sampling=samples, **kw)
        half = tuple(-(-s // 2) for s in fixed.shape)
        assert (masks[half] is None) == (mask is None)                # coarse: as before
        assert res.runs[-1].n_samples == samples
        if how == "all":
            assert masks[fixed.shape] is mask
            continue
        head = carries_mass(fixed) if mask is None else carries_mass(fixed) & mask
        assert 0.3 < head.mean() < 0.9               # the CT slice: a fifth or more is air
        expected = head if how == "foreground" else _steeper_half_by_sorting(fixed, head,
                                                                              samples)
        if how != "foreground":
            assert expected.sum() == -(-head.sum() // 2)
        np.testing.assert_array_equal(masks[fixed.shape], expected)


def test_finest_samples_keep_the_foreground_when_the_edges_would_be_too_few(ct_case):
    # 2¹⁴ samples on the 201×201 CT slice: twice that is more than its foreground.
    from liegeo.registration.sampling import finest_mask
    from liegeo.registration.start import foreground as carries_mass

    fixed, _, _ = ct_case
    head = carries_mass(fixed)
    assert 2 * 2 ** 14 >= head.sum()
    np.testing.assert_array_equal(finest_mask(None, fixed, "edges", 2 ** 14), head)
    # a fraction counts in the foreground: 0.3 of it, twice that is more than half
    narrowed = finest_mask(None, fixed, "edges", 0.3)
    assert narrowed.sum() == 2 * round(0.3 * head.sum())
    np.testing.assert_array_equal(narrowed, _steeper_half_by_sorting(
        fixed, head, round(0.3 * head.sum())))


def test_a_mask_with_no_foreground_is_sampled_as_given(ct_case):
    # A mask over background only: the finest level falls back to the mask itself.
    from liegeo.registration.sampling import finest_mask
    from liegeo.registration.start import foreground as carries_mass

    fixed, _, _ = ct_case
    background = ~carries_mass(fixed)
    for how in ("edges", "foreground", "all"):
        assert finest_mask(background, fixed, how, 100) is background
    np.testing.assert_array_equal(finest_mask(None, fixed, "foreground", 100),
                                  carries_mass(fixed))
    for bad in ("yes", True, None):
        with pytest.raises(ValueError, match="finest_samples must be one of 'edges', "):
            register(fixed, fixed, "SE2", progress=False, finest_samples=bad)


def test_a_registration_is_the_same_on_one_thread_and_on_several(ct_case, monkeypatch):
    # The default start runs the first level from two starts at once and each evaluation
    # spreads its sample slabs over the threads; the result must not depend on how many
    # threads there are: the same matrix to the bit, the same evaluations, the same path.
    fixed, moving, _ = ct_case
    runs = {}
    for count in ("1", "2", "3"):
        monkeypatch.setenv("LIEGEO_THREADS", count)
        runs[count] = register(fixed, moving, "SE2", progress=False)
    one = runs["1"]
    assert one.nfev > sum(run.result.nfev for run in one.runs)   # a second start ran too
    assert one.runs[-1].n_samples > 8192                          # in several slabs
    for res in runs.values():
        np.testing.assert_array_equal(res.matrix, one.matrix)
        assert res.nfev == one.nfev and np.array_equal(res.mi, one.mi)


@pytest.mark.parametrize("method", ["geometric", "local"])
def test_ct_rigid_plus_sl_with_stretch_and_shear(method):
    stretch_shear = expm(np.array([[0.04, 0.05], [0.01, -0.04]]))   # traceless: det 1
    truth = rigid_2d(6.0, 4.0, -3.0)
    truth[:2, :2] = truth[:2, :2] @ stretch_shear
    fixed, moving, truth = make_case(data.ct_head(), truth)
    res = register(fixed, moving, "rigid+SL", method=method, progress=False)
    assert res.groups == ["SE2", "SL2"]
    # measured: 0.40 (geometric) / 0.64 mm (local) after one pass, 0.021–0.025 mm after
    # two or three; 0.1 mm tells one pass from more, not two from three (same accuracy):
    assert mean_displacement_error(res.matrix, truth, fixed, HU_HEAD) <= 0.1
    # so the plan is counted: 2 stages × 2 levels, then 2 refinement passes of both
    # stages at the finest level with a quarter of the step (rounds=3 by default)
    assert [(r.group, r.factor) for r in res.runs] == [
        ("SE2", 2), ("SE2", 1), ("SL2", 2), ("SL2", 1)] + [("SE2", 1), ("SL2", 1)] * 2
    assert res.converged
    # the SL(2) factor has det 1 and the whole map is rigid @ SL
    assert np.linalg.det(res.transform[1]) == pytest.approx(1.0, abs=1e-9)
    composed = res.transform[0].copy()
    composed[:2, :2] = composed[:2, :2] @ res.transform[1]
    np.testing.assert_allclose(res.matrix, composed, atol=1e-12)


def test_any_registered_group_of_the_image_dimension_is_accepted_by_name_or_instance():
    # SO(2) has no special case in liegeo/registration/: it is found in the registry and
    # handled through its vocabulary (space_dim, matrix, from_matrix) only
    fixed, moving, truth = make_case(data.ct_head(), rigid_2d(4.0, 0.0, 0.0))
    for group in ("SO2", SO2(), SO2):
        res = register(fixed, moving, group, progress=False, levels=(2, 1))
        assert res.groups == ["SO2"] and res.transform[0].shape == (2, 2)
        assert mean_displacement_error(res.matrix, truth, fixed, HU_HEAD) <= 0.1


def test_sl2_alone_recovers_a_pure_deformation():
    a = expm(np.array([[0.03, -0.04], [0.02, -0.03]]))
    t = np.eye(3)
    t[:2, :2] = a
    fixed, moving, truth = make_case(data.ct_head(), t)
    res = register(fixed, moving, "SL2", method="local", progress=False)
    assert mean_displacement_error(res.matrix, truth, fixed, HU_HEAD) <= 0.1
    assert res.transform[0].shape == (2, 2)


@pytest.mark.parametrize("method", ["geometric", "local"])
def test_mri_se3_from_5_degrees_5_mm(mri_volume, method):
    truth = rigid_3d(5.0, [1, 2, 2], 5.0, [2, -1, 2])
    fixed, moving, truth = make_case(mri_volume, truth)
    res = register(fixed, moving, "SE3", method=method, progress=False, sampling=2 ** 15)
    assert res.runs[-1].n_samples == 2 ** 15
    assert mean_displacement_error(res.matrix, truth, fixed, MRI_BRAIN) <= 0.2


@pytest.mark.parametrize("method", ["geometric", "local"])
def test_multimodal_t1_against_tissue_contrast(mri_volume, method):
    truth = rigid_3d(5.0, [-1, 1, 2], 5.0, [1, 1, -1])
    fixed, moving, truth = make_case(mri_volume, truth, other=data.mri_tissue("volume", 2),
                                     noise=0.01)
    res = register(fixed, moving, "SE3", method=method, progress=False)
    assert mean_displacement_error(res.matrix, truth, fixed, MRI_BRAIN) <= 0.3


@pytest.mark.parametrize("method", ["geometric", "local"])
def test_multimodal_slice(method):
    fixed, moving, truth = make_case(data.mri_t1("slice", 1), rigid_2d(-8.0, 5.0, -4.0),
                                     other=data.mri_tissue("slice", 1), noise=0.01)
    res = register(fixed, moving, "SE2", method=method, progress=False)
    assert mean_displacement_error(res.matrix, truth, fixed, MRI_BRAIN) <= 0.3


@pytest.mark.parametrize("method", ["geometric", "local"])
def test_multimodal_brainweb_t1_against_pd(method):
    # the classic MI pair (same anatomy, T1 and proton density), PD moved by 7° and 7.2 mm;
    # the BrainWeb background is 0 like the MNI one, so the same head threshold applies
    fixed, moving, truth = make_case(data.brainweb_t1(), rigid_2d(7.0, -4.0, 6.0),
                                     other=data.brainweb_pd(), noise=0.01)
    res = register(fixed, moving, "SE2", method=method, progress=False)
    assert mean_displacement_error(np.eye(3), truth, fixed, MRI_BRAIN) > 5
    assert mean_displacement_error(res.matrix, truth, fixed, MRI_BRAIN) <= 0.3


def test_non_finite_voxels_are_masked_and_registration_still_works(ct_case):
    fixed, moving, truth = ct_case
    holes = np.array(moving.array)
    holes[90:100, 40:60] = np.nan                      # a dropped-out patch inside the head
    with pytest.warns(NonFiniteVoxelsWarning):
        moving_nan = Image(holes, moving.spacing, "holes")
    res = register(fixed, moving_nan, "SE2", progress=False)
    assert mean_displacement_error(res.matrix, truth, fixed, HU_HEAD) <= 0.1


def test_zero_overlap_costs_inf_and_the_search_goes_on():
    ct = data.ct_head()
    fixed, moving, truth = make_case(ct, rigid_2d(0.0, 3.0, 0.0))
    # start 150 mm off along axis 0 (the image is 173 mm tall) with 1.5 L steps:
    # some start vertices and trial points see no overlap at all
    init = rigid_2d(0.0, 150.0, 0.0)
    # capped at 60 iterations it ends far off, and the wrong-optimum check says so
    # (tests/test_registration_optimum_check.py tests that warning)
    with pytest.warns(WrongOptimumWarning):
        res = register(fixed, moving, "SE2", init=init, steps=1.5, levels=(1,),
                       progress=False, maxiter=60)
    # the warning is right: the truth is 3 mm along axis 0, the result far off (measured 152 mm)
    assert np.linalg.norm(res.matrix[:2, 2] - truth[:2, 2]) > 5.0
    values = [t.f for rec in res.history for t in rec.trials]
    start_values = res.history[0].fvals_before
    assert math.inf in values or math.inf in list(start_values)
    assert np.isfinite(res.mi[-1])
    assert res.nit > 5


def test_bad_input_is_refused(ct_case, mri_volume):
    fixed, moving, _ = ct_case
    with pytest.raises(ValueError, match="2-D but moving image .* 3-D"):
        register(fixed, mri_volume, "SE2", progress=False)
    with pytest.raises(ValueError, match="SE3 acts on 3-D images but the images are 2-D"):
        register(fixed, moving, "SE3", progress=False)
    with pytest.raises(ValueError, match="unknown registration group 'Sim9'.*SE2.*rigid"):
        register(fixed, moving, "Sim9", progress=False)
    with pytest.raises(ValueError, match="R2 does not act on images"):
        register(fixed, moving, Rn(2), progress=False)
    with pytest.raises(ValueError, match="pass the group by name"):
        register(fixed, moving, SE2(length_scale=5.0), progress=False)
    with pytest.raises(NotInGroupError, match="SL2 has no translation part"):
        register(fixed, moving, "SL2", init=rigid_2d(0.0, 1.0, 0.0), progress=False)
    with pytest.raises(ValueError, match="method"):
        register(fixed, moving, "SE2", method="powell", progress=False)
    with pytest.raises(ValueError, match="constant"):
        register(fixed, np.full(fixed.shape, 5.0), "SE2", spacing=fixed.spacing, progress=False)
    with pytest.raises(ValueError, match="spacing"):
        register(fixed.array, moving.array, "SE2", spacing=0.0, progress=False)
    with pytest.raises(ValueError, match="levels"):
        register(fixed, moving, "SE2", levels=(0,), progress=False)
    # refused before the coarse level runs (which interpolates linearly whatever order says)
    with pytest.raises(ValueError, match="order must be 1"):
        register(fixed, moving, "SE2", order=2, progress=False)
    with pytest.raises(NotInGroupError, match="SE2"):
        register(fixed, moving, "SE2", init=np.diag([2.0, 1.0, 1.0]), progress=False)
    with pytest.raises(NotInGroupError, match="non-finite"):
        register(fixed, moving, "SE2", init=np.full((3, 3), np.nan), progress=False)
    with pytest.raises(ValueError, match="keeps no voxel"):
        register(fixed, moving, "SE2", sampling=0, progress=False)
    with pytest.raises(ValueError, match="mask has shape"):
        register(fixed, moving, "SE2", mask=np.ones((3, 3), bool), progress=False)
    with pytest.raises(ValueError, match="rounds"):
        register(fixed, moving, "rigid+SL", rounds=0, progress=False)


def test_progress_bar_shows_mi_and_diameter_and_can_be_silenced(ct_case, capsys):
    fixed, moving, _ = ct_case
    register(fixed, moving, "SE2", progress=True, levels=(4,), maxiter=5)
    err = capsys.readouterr().err
    assert "MI" in err and "diam" in err and "SE2" in err
    register(fixed, moving, "SE2", progress=False, levels=(4,), maxiter=5)
    captured = capsys.readouterr()
    assert captured.err == "" and captured.out == ""


def test_save_load_and_plot(ct_case, tmp_path, png_dir):
    fixed, moving, _ = ct_case
    res = register(fixed, moving, "rigid+SL", progress=False, levels=(4,), maxiter=15, rounds=2)
    path = tmp_path / "reg.npz"
    res.save(path)
    with pytest.raises(ValueError, match=".npz"):
        res.save(tmp_path / "reg.bin")
    back = RegistrationResult.load(path)
    np.testing.assert_array_equal(back.matrix, res.matrix)
    np.testing.assert_array_equal(back.mi, res.mi)
    assert back.groups == res.groups and back.nit == res.nit and back.nfev == res.nfev
    assert len(back.runs) == len(res.runs) == 4
    assert [r.meta() for r in back.runs] == [r.meta() for r in res.runs]
    assert back.boundaries() == res.boundaries() == [sum(r.nit for r in res.runs[:k])
                                                      for k in range(1, 4)]
    assert (back.converged, back.message) == (res.converged, res.message)
    assert len(back.history) == res.nit
    np.testing.assert_array_equal(back.history[-1].simplex, res.history[-1].simplex)
    # history is in search units; to_mm converts a stage's element back
    np.testing.assert_allclose(res.to_mm(res.runs[0].result.x), res.runs[0].result.x
                               * np.array([[1, 1, res.length_scale]] * 2 + [[1, 1, 1]]),
                               atol=1e-12)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ax = res.plot()
    assert len(ax.lines) == 1 + (len(res.runs) - 1)     # MI curve + one line per run boundary
    pixels = render(ax.figure, png_dir / "registration_convergence.png")
    assert_not_blank(pixels)
    assert_not_clipped(ax.figure)


def test_make_plan_orders_stages_levels_and_refinements():
    plan = make_plan(2, (4, 2, 1), 0.08, rounds=3)
    assert [(p.stage, p.factor, p.finest) for p in plan] == [
        (0, 4, False), (0, 2, False), (0, 1, True), (1, 4, False), (1, 2, False),
        (1, 1, True), (0, 1, True), (1, 1, True), (0, 1, True), (1, 1, True)]
    # coarse steps scale with factor / levels[0]; refinements take REFINE_STEP of the step
    np.testing.assert_allclose([p.steps for p in plan],
                               [0.08, 0.04, 0.02] * 2 + [0.08 * REFINE_STEP] * 4)
    assert [(p.stage, p.factor) for p in make_plan(1, (2, 1), 0.1, rounds=3)] == [(0, 2),
                                                                                (0, 1)]


def test_rms_radius_against_brute_force_over_voxel_centres():
    for shape, spacing in [((7, 10), (0.8, 1.3)), ((4, 5, 6), (2.0, 0.5, 1.1)),
                           ((201, 201), (0.86, 0.86))]:
        img = Image(np.random.default_rng(0).random(shape), spacing)
        # every voxel centre in mm from the array centre, independently of liegeo
        axes = [(np.arange(n) - (n - 1) / 2) * s for n, s in zip(shape, spacing, strict=True)]
        grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(shape))
        brute = math.sqrt(np.mean(np.sum(grid ** 2, axis=1)))
        assert rms_radius(img) == pytest.approx(brute, rel=1e-12)


@pytest.mark.parametrize("shape,factor", [((40, 42), 2), ((39, 30), 3), ((24, 26, 28), 2),
                                          ((48, 33), 4)])
def test_downsample_puts_coarse_centres_on_fine_centres(shape, factor):
    # An image whose value is the physical coordinate (mm) along one axis: linear, so the
    # Gaussian smoothing keeps it away from the edges and linear interpolation is exact.
    # Each coarse voxel centre, at its position in liegeo's centred convention with the
    # coarse spacing, must read its own position — for even sizes too, where the coarse
    # centres fall halfway between fine ones (a half-voxel shift would be caught: 0.35 mm).
    spacing = tuple(0.7 + 0.2 * k for k in range(len(shape)))
    coarse_shape = tuple((n - 1) // factor + 1 for n in shape)
    for axis in range(len(shape)):
        n, s = shape[axis], spacing[axis]
        ramp = (np.arange(n) - (n - 1) / 2) * s
        a = np.broadcast_to(ramp.reshape([-1 if k == axis else 1 for k in range(len(shape))]),
                            shape).astype(np.float64)
        small = downsample(Image(a, spacing), factor)
        assert small.shape == coarse_shape
        assert small.spacing == pytest.approx(tuple(factor * t for t in spacing))
        m = coarse_shape[axis]
        expected = (np.arange(m) - (m - 1) / 2) * factor * s       # coarse centres, mm
        line = np.moveaxis(small.array, axis, 0)[(slice(None),) + (0,) * (len(shape) - 1)]
        # the smoothing (σ = factor/2 voxels, truncated at 4σ) pads with the edge value:
        # compare coarse voxels more than 2·factor + 1 fine voxels from either end
        fine = expected / s + (n - 1) / 2
        interior = (fine > 2 * factor + 1) & (fine < n - 2 - 2 * factor)
        assert interior.sum() >= 3
        # float32 storage of values up to ~30 mm: 1e-5 mm
        np.testing.assert_allclose(line[interior], expected[interior], rtol=0, atol=1e-5)


@pytest.mark.parametrize("shape,factor", [((40, 42), 2), ((39, 30), 3), ((24, 26, 29), 2),
                                          ((33, 20, 27), 4)])
def test_downsample_is_the_full_gaussian_then_linear_resampling(shape, factor):
    # downsample smooths and resamples axis by axis; the reference is scipy's whole-image
    # gaussian_filter (σ = factor/2, mode "nearest") then map_coordinates(order=1) at the
    # coarse centres (whole or half fine voxels), and the valid mask read at the nearest
    # fine voxel. Both compute in float32 storage: agreement to a few float32 ulps of the
    # range (1e-6 relative), the mask exactly.
    from scipy.ndimage import gaussian_filter, map_coordinates

    rng = np.random.default_rng(len(shape) + factor)
    a = rng.random(shape).astype(np.float32) * 100.0
    valid = rng.random(shape) > 0.3
    small = downsample(Image(a, (0.9,) * len(shape), valid=valid), factor)
    coarse_shape = [(n - 1) // factor + 1 for n in shape]
    grids = np.meshgrid(*[((n - 1) - (m - 1) * factor) / 2 + factor * np.arange(m)
                          for n, m in zip(shape, coarse_shape, strict=True)], indexing="ij")
    expected = map_coordinates(gaussian_filter(a, factor / 2, mode="nearest"), grids,
                               order=1, mode="nearest")
    assert small.shape == tuple(coarse_shape) and small.array.dtype == np.float32
    np.testing.assert_allclose(small.array, expected, rtol=0, atol=1e-6 * 100.0)
    np.testing.assert_array_equal(small.valid,
                                  valid[tuple(np.rint(g).astype(np.intp) for g in grids)])


def test_downsample_in_slabs_is_the_same_to_the_bit(monkeypatch):
    # Slabs of 1 and of 4 positions of the last axis (the last one shorter where 4 does not
    # divide it) against one slab (the whole image): every line's Gaussian lies in one
    # slab, so the numbers are the same operations, equal to the bit, with and without a
    # valid mask, 2-D and 3-D, whole and half-voxel starts.
    module = sys.modules["liegeo.registration.pyramid"]
    rng = np.random.default_rng(8)
    for shape in ((17, 12), (11, 14, 9), (16, 9, 12)):
        a = (rng.random(shape) * 100).astype(np.float32)
        for valid in (None, rng.random(shape) > 0.2):
            image = Image(a, (0.9,) * len(shape), valid=valid)
            for factor in (2, 3, 4):
                monkeypatch.setattr(module, "SLAB_VOXELS", 10 ** 9)
                whole = downsample(image, factor)
                monkeypatch.setattr(module, "SLAB_VOXELS", 1)
                for columns in (1, 4):
                    monkeypatch.setattr(module, "SLAB_COLUMNS", columns)
                    slabs = downsample(image, factor)
                    np.testing.assert_array_equal(slabs.array, whole.array)
                    assert slabs.array.dtype == np.float32
                    if valid is not None:
                        np.testing.assert_array_equal(slabs.valid, whole.valid)


def test_bins_and_levels_are_refused_by_name_before_any_work(ct_case):
    fixed, moving, _ = ct_case
    with pytest.raises(ValueError, match=r"bins must be an integer from 2 to 1024.*1000000"):
        register(fixed, moving, "SE2", bins=10 ** 6, progress=False)
    with pytest.raises(ValueError, match="bins must be an integer"):
        register(fixed, moving, "SE2", bins=2.5, progress=False)
    small = Image(fixed.array[:16, :16], fixed.spacing)
    with pytest.raises(ValueError, match=r"levels=\(8,\): factor 8 leaves fewer than 8 voxels"
                                         r".*largest usable factor is 2"):
        register(small, small, "SE2", levels=(8,), progress=False)
    with pytest.raises(ValueError, match="levels must be positive"):
        register(fixed, moving, "SE2", levels=(2, 1.5), progress=False)
    with pytest.raises(ValueError, match="xtol_mm"):
        register(fixed, moving, "SE2", xtol_mm=0.0, progress=False)
    with pytest.raises(ValueError, match="maxiter"):
        register(fixed, moving, "SE2", maxiter=-1, progress=False)


def _blind(fixed, moving, **kw):
    with pytest.warns(BlindObjectiveWarning) as caught:
        res = register(fixed, moving, "SE2", progress=False, **kw)
    assert not res.converged and "blind objective" in res.message
    assert str(caught[0].message) == res.message
    return res


def test_spacings_that_cannot_be_compared_are_reported_not_converged():
    a = data.ct_head().array
    res = _blind(Image(a, (0.01, 0.01)), Image(a, (100.0, 100.0)))
    assert "0.01×0.01 mm" in res.message and "100×100 mm" in res.message
    # all samples fall within 0.03 of a moving voxel: plain bins see one value (MI 0
    # exactly); the Parzen window (the default) sees the cubic interpolation's tiny
    # variation, ~1e-8 nats: still the same at every vertex, still blind
    value = re.search(r"MI is (\S+) nats at every vertex", res.message)
    assert value is not None and 0.0 <= float(value.group(1)) < 1e-6
    plain = _blind(Image(a, (0.01, 0.01)), Image(a, (100.0, 100.0)), histogram="plain")
    assert "MI is 0 nats at every vertex" in plain.message
    assert len(res.runs) == 1                         # it stopped at the blind run


def test_no_overlap_at_the_start_simplex_is_reported_not_converged():
    ct = data.ct_head()
    far = rigid_2d(0.0, 1000.0, 0.0)                  # 1 m away: the image is 173 mm tall
    res = _blind(ct, ct, init=far)
    assert "no sampled fixed voxel maps into the moving image" in res.message
    assert not np.isfinite(res.history[0].fvals_before).any()


def test_mi_constant_across_the_start_simplex_is_reported_not_converged():
    # the moving image is two flat halves; the start simplex moves voxels by ≤ 0.015 voxel
    # (5e-4 search units, L ≈ 26 mm), so with linear interpolation every moving value stays
    # within 0.015 of 0 or 1 and no sampled voxel changes bin (bin width 1/32)
    # (the moving grid is larger, so no fixed voxel leaves it either)
    rng = np.random.default_rng(0)
    fixed = Image(rng.random((64, 64)), (1.0, 1.0))
    halves = np.zeros((80, 80))
    halves[40:] = 1.0
    # from the identity: the moments' default start would move off the flat halves' edge.
    # Plain bins: the staircase this blindness comes from (the default Parzen window sees
    # the 0.015 moves, so there the objective is not blind)
    res = _blind(fixed, Image(halves, (1.0, 1.0)), init="identity", steps=5e-4, levels=(1,),
                 order=1, histogram="plain")
    assert res.nit > 0
    assert "MI is" in res.message and "at every vertex" in res.message


def test_a_comparable_pair_is_not_called_blind(ct_case):
    fixed, moving, _ = ct_case
    with warnings.catch_warnings():
        warnings.simplefilter("error", BlindObjectiveWarning)
        res = register(fixed, moving, "SE2", progress=False, levels=(4,), maxiter=10)
    assert "blind" not in res.message


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def test_progress_is_one_line_per_run_off_a_terminal_and_a_bar_on_one(ct_case, monkeypatch,
                                                                      capsys):
    fixed, moving, _ = ct_case
    res = register(fixed, moving, "rigid+SL", progress=True, levels=(4, 2), maxiter=8,
                   rounds=2)
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == len(res.runs) == 6
    for line, run in zip(lines, res.runs, strict=True):
        assert line.startswith(f"SE2+SL2 geometric: {run.group} /{run.factor}: "
                               f"{run.nit} it,") and "MI" in line and "\r" not in line
    terminal = _Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    res = register(fixed, moving, "SE2", progress=True, levels=(4,), maxiter=8)
    out = terminal.getvalue()
    # tqdm redraws in place (rate-limited to 10 a second) and ends on the total
    assert out.count("\r") >= 2 and f"{res.nit}it" in out and out.count("\n") == 1
    assert "MI" in out and "diam" in out and "SE2 /4" in out


def test_a_keyboard_interrupt_stops_the_whole_registration_at_its_level(ct_case, monkeypatch):
    """Ctrl-C (a notebook's stop button) in one level's search ends the registration there,
    with that level's best simplex and the reason, instead of going on to the next level."""
    from liegeo.registration import solve

    fixed, moving, _ = ct_case

    def cost_then_interrupt(mi, *args):
        cost, calls = real_cost(mi, *args), []
        level = round(mi.fixed.spacing[0] / fixed.spacing[0])

        def interrupted_on_the_fifth_call_at_level_2(x):
            calls.append(x)
            if level == 2 and len(calls) == 5:
                raise KeyboardInterrupt
            return cost(x)
        return interrupted_on_the_fifth_call_at_level_2

    real_cost = solve._cost
    monkeypatch.setattr(solve, "_cost", cost_then_interrupt)
    res = register(fixed, moving, "SE2", levels=(4, 2, 1), progress=False)
    assert [run.factor for run in res.runs] == [4, 2]
    assert not res.converged and res.message == "SE2 ×2: interrupted"
    assert res.runs[-1].result.message == "interrupted"
