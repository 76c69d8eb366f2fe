"""The one stopping metric: RMS displacement (mm) over the foreground, the same for both methods."""

import numpy as np
import pytest
from scipy.linalg import expm

from liegeo import SE3, SL2, nelder_mead
from liegeo.registration.stopping import DisplacementDiameter, foreground_moment, rms_displacement


def _brute_rms(a, b, mask, spacing):
    """Mean over the voxels of ‖(a − b)[x; 1]‖², square-rooted: the definition, voxel by voxel."""
    idx = np.argwhere(mask)
    x = (idx - (np.array(mask.shape) - 1) / 2) * np.array(spacing)
    h = np.hstack([x, np.ones((len(x), 1))])
    return float(np.sqrt(np.mean(np.sum(((a - b) @ h.T) ** 2, axis=0))))


def _random_affine(rng, d):
    m = np.eye(d + 1)
    m[:d, :d] = expm(0.1 * rng.normal(size=(d, d)))
    m[:d, d] = rng.normal(size=d)
    return m


@pytest.mark.parametrize("shape, spacing", [((17, 23), (0.7, 1.3)), ((9, 11, 7), (2.0, 2.0, 3.0))])
def test_rms_displacement_is_the_voxel_average(shape, spacing):
    rng = np.random.default_rng(1)
    mask = rng.random(shape) > 0.4
    d = len(shape)
    a, b = _random_affine(rng, d), _random_affine(rng, d)
    got = float(rms_displacement(a, b, foreground_moment(mask, spacing)))
    # the same sum in another order: agreement to rounding (values of a few mm)
    assert got == pytest.approx(_brute_rms(a, b, mask, spacing), rel=1e-12)


def test_diameter_is_the_largest_displacement_from_the_best_vertex_with_the_fixed_factors():
    rng = np.random.default_rng(2)
    mask = rng.random((12, 10, 8)) > 0.5
    spacing = (1.0, 1.5, 2.0)
    left, right = _random_affine(rng, 3), _random_affine(rng, 3)
    verts = np.stack([_random_affine(rng, 3) for _ in range(5)])
    dia = DisplacementDiameter(foreground_moment(mask, spacing), lambda e: e, left, right)
    want = max(_brute_rms(left @ verts[0] @ right, left @ v @ right, mask, spacing)
               for v in verts[1:])
    assert dia(verts) == pytest.approx(want, rel=1e-12)


def _brute_moment(mask, spacing):
    """``mean [x; 1][x; 1]ᵀ`` over the mask's voxels, from their coordinates one by one."""
    idx = np.argwhere(mask)
    x = (idx - (np.array(mask.shape) - 1) / 2) * np.array(spacing)
    h = np.hstack([x, np.ones((len(x), 1))])
    return h.T @ h / len(h)


@pytest.mark.parametrize("shape, spacing", [
    ((17, 23), (0.7, 1.3)), ((23, 17), (1.0, 2.5)), ((1, 9), (1.0, 1.0)),
    ((9, 11, 7), (2.0, 2.0, 3.0)), ((13, 6, 10), (0.9, 1.7, 1.2)), ((8, 8, 8), (1.0, 1.0, 1.0)),
    ((5, 1, 12), (1.0, 3.0, 0.5))])
@pytest.mark.parametrize("fill", [0.03, 0.6])
def test_foreground_moment_is_the_voxel_average(shape, spacing, fill):
    # masks with no symmetry (random, sparse and dense, off-centre): a projection over a
    # wrong axis or a pair's indices swapped change the cross moments and the means
    rng = np.random.default_rng(len(shape) * 100 + int(100 * fill))
    mask = rng.random(shape) < fill * np.linspace(0.2, 1.8, shape[-1])
    mask.flat[rng.integers(mask.size)] = True                   # never empty
    got, want = foreground_moment(mask, spacing), _brute_moment(mask, spacing)
    # the brute force sums ≤ 2000 products of a few mm² in float64 (relative error
    # ≲ 2000 · 2⁻⁵³ ≈ 2e-13 of the largest entry); the projections are exact integers
    # rounded once: 1e-12 of the largest entry covers both
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * np.abs(want).max())
    assert got[-1, -1] == 1.0


def test_foreground_moment_of_one_voxel_is_its_outer_product():
    mask = np.zeros((6, 9, 4), bool)
    mask[1, 7, 3] = True
    x = np.array([(1 - 2.5) * 0.5, (7 - 4.0) * 2.0, (3 - 1.5) * 1.5, 1.0])
    np.testing.assert_allclose(foreground_moment(mask, (0.5, 2.0, 1.5)), np.outer(x, x),
                               rtol=1e-15)


def test_refuses_an_empty_mask_and_a_wrong_spacing():
    with pytest.raises(ValueError, match="no voxel"):
        foreground_moment(np.zeros((3, 3), bool), (1.0, 1.0))
    with pytest.raises(ValueError, match="spacing"):
        foreground_moment(np.ones((3, 3), bool), (1.0,))
    with pytest.raises(ValueError, match="2-D or 3-D"):
        foreground_moment(np.ones(5, bool), (1.0,))


def _sl2_mm(e):
    m = np.eye(3)
    m[:2, :2] = e
    return m


def _final_diameters(metric, xtol):
    """Median final diameter (mm, in the displacement metric) per method over 15 targets."""
    g = SL2()
    dia = DisplacementDiameter(foreground_moment(np.ones((41, 41), bool), (1.0, 1.0)), _sl2_mm)
    out = {}
    for method in ("geometric", "local"):
        final = []
        for k in range(15):
            target = g.random(np.random.default_rng(k), 0.3)

            def f(x, target=target):
                return float(np.sum((x - target) ** 2))

            res = nelder_mead(f, g.identity(), g, 0.08, xtol=xtol, diameter=metric,
                              chart=None if method == "geometric" else g.charts[0])
            assert res.converged
            final.append(dia(res.simplex))
            if metric is not None:           # stopped at the first simplex below xtol
                assert final[-1] < xtol
                assert res.history[-2].diameter >= xtol
        out[method] = float(np.median(final))
    return out, dia


def test_one_metric_stops_both_methods_at_one_size_where_the_old_rule_did_not():
    # the old rule: the group's Frobenius metric (√2·|v| on SL(2)) against chart coordinates
    old, dia = _final_diameters(None, 1e-3)
    # the new rule: both simplices measured as displacements, one tolerance in mm
    new, _ = _final_diameters(dia, 1e-3 * 16.7)
    # Measured: old geometric/local 0.80, new 1.04 (medians over the 15 targets). A run stops
    # at its first simplex below xtol, a contraction or shrink earlier: each final diameter
    # lies in about (xtol/2, xtol), so equal rules give medians within ~15 % of each other.
    assert not 1 / 1.15 < old["geometric"] / old["local"] < 1.15
    assert 1 / 1.15 < new["geometric"] / new["local"] < 1.15


def test_a_metric_applies_to_the_group_elements_in_chart_mode_too():
    g = SE3()
    seen = []

    def metric(elements):
        seen.append(np.asarray(elements).shape)
        return 1.0                               # never below xtol: the cap stops the run

    nelder_mead(lambda x: float(np.sum(x ** 2)), g.identity(), g, 0.1, chart=g.charts[0],
                diameter=metric, maxiter=3)
    assert seen and all(s == (7, 4, 4) for s in seen)


@pytest.mark.parametrize("method", ["geometric", "local"])
def test_register_stops_both_methods_below_xtol_in_millimetres(method):
    from liegeo import data, make_case, register
    from liegeo.registration import downsample
    from liegeo.registration.start import foreground

    ct = downsample(data.ct_head(), 3)
    truth = np.eye(3)
    truth[:2, :2] = SL2().exp([0.06, 0.03, -0.02])
    fixed, moving, _ = make_case(ct, truth)
    res = register(fixed, moving, "SL2", method=method, levels=(1,), init=np.eye(3),
                   xtol_mm=0.01, progress=False, check_optimum=False)
    run = res.runs[-1]
    maps = np.stack([res.to_mm(v, run.stage) for v in run.result.simplex])
    moment = foreground_moment(foreground(fixed), fixed.spacing)
    final = float(np.max(rms_displacement(maps[1:], maps[0], moment)))
    assert res.converged and final < 0.01
    assert run.result.history[-2].diameter >= 0.01    # the first simplex below xtol stopped it
