"""liegeo.landmarks against independent references.

Point-based registration against scipy's ``Rotation.align_vectors`` (a quaternion
method, not an SVD); Fitzpatrick, West & Maurer's expected FRE² and TRE² against a
Monte-Carlo simulation written here with scipy's fit; the TRE map against the
displacement worked out by hand.
"""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from liegeo import Image
from liegeo.landmarks import (
    apply,
    expected_fre2,
    expected_tre2,
    fre,
    point_register,
    simulate,
    tre,
    tre_map,
)

RNG = np.random.default_rng(7)


def _rigid(d, rng):
    T = np.eye(d + 1)
    if d == 3:
        T[:3, :3] = Rotation.random(random_state=rng.integers(1 << 30)).as_matrix()
    else:
        a = rng.uniform(-np.pi, np.pi)
        T[:2, :2] = [[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]
    T[:d, d] = rng.normal(0, 10, d)
    return T


def _scipy_fit(x, y):
    """Rigid fit by scipy: rotation of the centred points (align_vectors), then the shift."""
    d = x.shape[1]
    pad = (lambda p: np.c_[p, np.zeros(len(p))]) if d == 2 else (lambda p: p)
    rot = Rotation.align_vectors(pad(y - y.mean(0)), pad(x - x.mean(0)))[0].as_matrix()[:d, :d]
    T = np.eye(d + 1)
    T[:d, :d] = rot
    T[:d, d] = y.mean(0) - rot @ x.mean(0)
    return T


@pytest.mark.parametrize("d", [2, 3])
def test_point_register_agrees_with_scipy_align_vectors_on_noisy_points(d):
    for _ in range(5):
        x = RNG.normal(0, 40, (8, d))
        y = apply(_rigid(d, RNG), x) + RNG.normal(0, 1.0, (8, d))
        # both are the exact least-squares optimum; 1e-9 covers the two methods' rounding
        np.testing.assert_allclose(point_register(x, y), _scipy_fit(x, y), atol=1e-9)


@pytest.mark.parametrize("d", [2, 3])
def test_point_register_recovers_an_exact_motion_and_a_similarity(d):
    x = RNG.normal(0, 30, (6, d))
    T = _rigid(d, RNG)
    np.testing.assert_allclose(point_register(x, apply(T, x)), T, atol=1e-10)
    S = T.copy()
    S[:d, :d] *= 1.3
    np.testing.assert_allclose(point_register(x, apply(S, x), scale=True), S, atol=1e-10)
    assert fre(T, x, apply(T, x)) == pytest.approx(0.0, abs=1e-12)


def test_point_register_never_returns_a_reflection():
    x = RNG.normal(0, 30, (6, 3))
    y = x * [1, 1, -1]                           # the mirror image: best orthogonal map is det −1
    R = point_register(x, y)[:3, :3]
    assert np.linalg.det(R) == pytest.approx(1.0)
    np.testing.assert_allclose(R, _scipy_fit(x, y)[:3, :3], atol=1e-9)


def test_bad_input_is_refused_by_name():
    with pytest.raises(ValueError, match="shape"):
        point_register(np.zeros(3), np.zeros(3))
    with pytest.raises(ValueError, match="4 fixed points but 3"):
        point_register(np.ones((4, 2)), np.ones((3, 2)))
    with pytest.raises(ValueError, match="collinear"):
        line = np.outer(np.arange(5.0), [1, 2, 3])
        point_register(line, line)
    with pytest.raises(ValueError, match="fle2"):
        expected_tre2(np.eye(3), np.zeros((1, 3)), -1.0)


def _monte_carlo(x, targets, fle_rms, trials, rng):
    """TRE² per target and FRE², with their standard errors, by scipy's fit."""
    d = x.shape[1]
    sigma = fle_rms / np.sqrt(d)
    tre2, fre2 = np.empty((trials, len(targets))), np.empty(trials)
    for i in range(trials):
        xn, yn = x + rng.normal(0, sigma, x.shape), x + rng.normal(0, sigma, x.shape)
        T = _scipy_fit(xn, yn)
        moved = targets @ T[:d, :d].T + T[:d, d]
        tre2[i] = np.sum((moved - targets) ** 2, axis=1)
        fre2[i] = np.mean(np.sum((xn @ T[:d, :d].T + T[:d, d] - yn) ** 2, axis=1))
    se = lambda a: a.std(axis=0) / np.sqrt(trials)          # noqa: E731
    return tre2.mean(0), se(tre2), fre2.mean(), se(fre2)


@pytest.mark.parametrize("d", [2, 3])
def test_fitzpatrick_formulas_match_a_monte_carlo_simulation(d):
    rng = np.random.default_rng(3)
    x = rng.normal(0, 1, (6, d)) * ([60, 30, 15][:d])      # an anisotropic configuration
    targets = np.r_[np.zeros((1, d)), rng.normal(0, 80, (4, d))]
    fle_rms = 1.0
    tre2, tre_se, fre2, fre_se = _monte_carlo(x, targets, fle_rms, 3000, rng)
    fle2 = 2 * fle_rms ** 2                      # noise in both point sets
    # five standard errors of the simulation, plus 2 % for the first-order approximation
    # (FLE is 1 mm against fiducials spread over 15–60 mm: the neglected terms are ~ 1 %)
    expected = expected_tre2(x, targets, fle2)
    assert np.all(np.abs(tre2 - expected) < 5 * tre_se + 0.02 * expected), (tre2, expected)
    assert abs(fre2 - expected_fre2(len(x), d, fle2)) < 5 * fre_se + 0.02 * fle2
    # the module's own simulation (point_register, not scipy) agrees too
    sim = simulate(x, targets, np.eye(d + 1), fle_rms, 3000, seed=1)
    assert sim["fle2"] == fle2
    assert np.all(np.abs(sim["tre2"] - expected) < 5 * tre_se + 0.02 * expected)


def test_expected_tre2_is_fle2_over_n_at_the_centroid_and_grows_off_axis():
    x = np.array([[50.0, 0, 0], [-50, 0, 0], [0, 30, 0], [0, -30, 0], [0, 0, 10], [0, 0, -10]])
    # at the centroid every d_k is 0: only the translation part, FLE²/N
    assert expected_tre2(x, np.zeros((1, 3)), 6.0)[0] == pytest.approx(1.0)
    # at (0, 0, 100): d = 100 from the x and y axes, 0 from z; f_x² = (2·900 + 2·100)/6 etc.
    fx2 = (2 * 30 ** 2 + 2 * 10 ** 2) / 6
    fy2 = (2 * 50 ** 2 + 2 * 10 ** 2) / 6
    by_hand = 1.0 * (1 + (100 ** 2 / fx2 + 100 ** 2 / fy2) / 3)
    assert expected_tre2(x, [[0, 0, 100.0]], 6.0)[0] == pytest.approx(by_hand)


def test_tre_map_is_the_displacement_at_every_voxel_centre():
    img = Image(np.zeros((5, 7)), spacing=(2.0, 1.0))
    shift = np.eye(3)
    shift[:2, 2] = [3.0, 4.0]
    np.testing.assert_allclose(tre_map(shift, np.eye(3), img), 5.0)
    turn = np.eye(3)
    turn[:2, :2] = [[0, -1], [1, 0]]             # 90° about the centre: |T x − x| = √2 |x|
    m = tre_map(turn, np.eye(3), img)
    corner = np.hypot(2 * 2.0, 3 * 1.0)          # voxel (0, 0) is 2 rows and 3 columns out
    assert m[0, 0] == pytest.approx(np.sqrt(2) * corner)
    assert m[2, 3] == pytest.approx(0.0)
    np.testing.assert_allclose(tre(turn, np.eye(3), [[1.0, 0.0]]), [np.sqrt(2)])
