"""The known transforms of the reproduction are drawn from the stated ranges, away from (or,
for the singularity study, at) the charts' singularities — checked with scipy's Rotation and a
QR (Iwasawa) decomposition, not with liegeo's charts — and each trial's draw depends only on
(seed, experiment, group, trial)."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from liegeo.reproduce import draws
from liegeo.reproduce.experiments import RunOptions, singularity_specs, table1_specs
from liegeo.reproduce.trials import truth_angle_deg


def _iwasawa(a2):
    """θ (deg), stretch a, shear b of a 2×2 matrix K·diag(eᵃ, e⁻ᵃ)·[[1, b], [0, 1]] by QR."""
    q, r = np.linalg.qr(a2)
    s = np.sign(np.diag(r))
    q, r = q * s, (r.T * s).T
    return math.degrees(math.atan2(q[1, 0], q[0, 0])), math.log(r[0, 0]), r[0, 1] / r[0, 0]


def _rngs(n=40):
    return [draws.trial_rng(0, "test", "G", k) for k in range(n)]


def test_se3_draws_are_rigid_and_in_range():
    for rng in _rngs():
        m = draws.draw_se3(rng)
        rot = Rotation.from_matrix(m[:3, :3])
        assert np.allclose(m[:3, :3].T @ m[:3, :3], np.eye(3), atol=1e-12)
        assert draws.ROTATION_DEG[0] - 1e-9 <= np.degrees(rot.magnitude()) <= \
            draws.ROTATION_DEG[1] + 1e-9
        assert draws.TRANSLATION_MM[0] <= np.linalg.norm(m[:3, 3]) <= draws.TRANSLATION_MM[1]
        # away from gimbal lock: |pitch| ≤ the rotation angle ≤ 12°
        assert abs(rot.as_euler("ZYX", degrees=True)[1]) <= draws.ROTATION_DEG[1] + 1e-9


def test_sl2_draws_have_unit_determinant_and_iwasawa_coordinates_in_range():
    for rng in _rngs():
        m = draws.draw_sl2(rng)
        assert np.linalg.det(m[:2, :2]) == pytest.approx(1.0, abs=1e-12)
        theta, a, b = _iwasawa(m[:2, :2])
        assert draws.SL2_ANGLE_DEG[0] <= theta <= draws.SL2_ANGLE_DEG[1]   # away from θ ≡ 0
        for v in (a, b):
            assert draws.STRETCH[0] - 1e-12 <= abs(v) <= draws.STRETCH[1] + 1e-12
        assert theta == pytest.approx(truth_angle_deg(m), abs=1e-9)


def test_seam_draws_straddle_zero():
    thetas = [_iwasawa(draws.draw_sl2(rng, angle_deg=draws.SEAM_ANGLE_DEG,
                                      signed_angle=True)[:2, :2])[0] for rng in _rngs()]
    assert all(draws.SEAM_ANGLE_DEG[0] <= abs(t) <= draws.SEAM_ANGLE_DEG[1] for t in thetas)
    assert min(thetas) < 0 < max(thetas)


def test_sl3_draws_have_unit_determinant_and_a_moderate_rotation():
    for rng in _rngs():
        m = draws.draw_sl3(rng)
        assert np.linalg.det(m[:3, :3]) == pytest.approx(1.0, abs=1e-12)
        assert np.all(m[:3, 3] == 0)
        # the orthogonal QR factor: a rotation of at most ~12° plus what the shear adds
        assert truth_angle_deg(m) < draws.ROTATION_DEG[1] + 10


def test_gimbal_draws_put_truth_and_start_near_pitch_90():
    for rng in _rngs():
        truth, start = draws.draw_gimbal(rng)
        pitch = Rotation.from_matrix(truth[:3, :3]).as_euler("ZYX", degrees=True)[1]
        assert 90 - draws.GIMBAL_MARGIN_DEG <= abs(pitch) <= 90
        offset = Rotation.from_matrix(start[:3, :3] @ truth[:3, :3].T).magnitude()
        assert 2 - 1e-9 <= np.degrees(offset) <= 5 + 1e-9
        start_pitch = Rotation.from_matrix(start[:3, :3]).as_euler("ZYX", degrees=True)[1]
        assert abs(start_pitch) > 90 - draws.GIMBAL_MARGIN_DEG - 5 - 1e-9


def test_draws_depend_only_on_seed_experiment_group_and_trial():
    a = draws.draw_se3(draws.trial_rng(3, "table1", "SE3", 7))
    np.testing.assert_array_equal(a, draws.draw_se3(draws.trial_rng(3, "table1", "SE3", 7)))
    for other in ((4, "table1", "SE3", 7), (3, "sweep", "SE3", 7), (3, "table1", "SL3", 7),
                  (3, "table1", "SE3", 8)):
        assert not np.array_equal(a, draws.draw_se3(draws.trial_rng(*other)))


def test_specs_pair_both_methods_and_settings_and_do_not_depend_on_the_trial_count():
    few, many = table1_specs(RunOptions(trials=2)), table1_specs(RunOptions(trials=7))
    # at least 2 trials per image: SL2 3 images, SE3 and SL3 2; × 3 settings × 2 methods
    assert len(few) == (6 + 4 + 4) * 3 * 2
    by_trial = {}
    for s in few:
        by_trial.setdefault((s.group, s.trial), set()).add((s.truth, s.seed))
    assert all(len(v) == 1 for v in by_trial.values())      # one truth and sample per trial
    assert set(few) <= set(many)
    assert {s.truth for s in table1_specs(RunOptions(trials=2, seed=1))}.isdisjoint(
        {s.truth for s in few})
    sing = singularity_specs(RunOptions(trials=2))
    assert sorted({(s.group, s.method, s.domain) for s in sing}) == [
        ("SE3", "geometric", "unbounded"), ("SE3", "local", "unbounded"),
        ("SL2", "geometric", "unbounded"), ("SL2", "local", "one-period"),
        ("SL2", "local", "unbounded")]
    assert all(s.init is not None for s in sing if s.group == "SE3")
    assert all((s.init is None) == (s.variant == "wall") for s in sing if s.group == "SL2")


def test_near_seam_draws_put_truth_and_start_on_one_side_of_the_wall():
    for rng in _rngs():
        truth, start = draws.draw_near_seam(rng)
        th, a, b = _iwasawa(truth[:2, :2])
        th0, a0, b0 = _iwasawa(start[:2, :2])
        assert -12 <= th <= -2                               # SEAM_ANGLE_DEG below the seam
        assert 5 <= th - th0 <= 10 and a0 == pytest.approx(0, abs=1e-12)   # start below it
        assert 0.02 <= abs(a) <= 0.08 and 0.02 <= abs(b) <= 0.08
