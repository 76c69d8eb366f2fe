"""The pooled-over-images statistics: hierarchical bootstrap, power, Holm.

Known answers come from synthetic data drawn here (a common saving, or one that
differs between images) and from textbook formulas, not from the code under test.
"""

import numpy as np
import pytest

from liegeo.reproduce import stats


def _images(rng, n_images, n_trials, saving, spread):
    """Per image: local ~ N(100, 10), geometric = local·(1 − s_i/100) + N(0, 3),
    s_i = saving + spread·N(0, 1): a per-image saving around a population saving."""
    out = {}
    for i in range(n_images):
        local = rng.normal(100.0, 10.0, n_trials)
        s_i = saving + spread * rng.normal()
        out[f"im{i}"] = (local * (1 - s_i / 100) + rng.normal(0.0, 3.0, n_trials), local)
    return out


def test_hierarchical_interval_covers_a_common_saving_near_95_percent():
    # the reproduction's sizes: 3 images of ~17 trials, every image saving 5 %
    rng = np.random.default_rng(0)
    reps = 150
    hits = sum(lo <= 5.0 <= hi for lo, hi in (
        stats.pooled(_images(rng, 3, 17, 5.0, 0.0), n_boot=500, seed=r).ci_percent_saved
        for r in range(reps)))
    # 150 replications: the binomial SD of a 95 % coverage is 1.8 points; measured 96.5 %
    # at 200 replications (resampling both levels is slightly conservative); 89–100 %
    # admits 3 SD below 95 %. (With a per-image spread of 3 points the interval over 3
    # images covers only ~78 %: hence the "depends on the image" verdict, tested in
    # test_reproduce_verdicts.py.)
    assert 0.89 <= hits / reps <= 1.0


def test_an_image_to_image_spread_widens_the_pooled_interval():
    rng = np.random.default_rng(1)
    same = _images(rng, 3, 17, 5.0, 0.0)
    differ = {k: (g * (1 - 0.04 * (i - 1)), loc)               # images saving 1 %, 5 %, 9 %
              for i, (k, (g, loc)) in enumerate(same.items())}
    w_same = np.diff(stats.pooled(same, seed=0).ci_percent_saved)[0]
    w_differ = np.diff(stats.pooled(differ, seed=0).ci_percent_saved)[0]
    assert w_differ > 2 * w_same


def test_one_image_is_the_trial_bootstrap():
    rng = np.random.default_rng(2)
    g, loc = _images(rng, 1, 40, 5.0, 0.0)["im0"]
    p = stats.pooled({"only": (g, loc)}, seed=0)
    q = stats.paired(g, loc, seed=0)
    assert p.percent_saved_mean == pytest.approx(q.percent_saved_mean, rel=1e-12)
    # both resample the 40 trials: the intervals agree to Monte-Carlo error (4000 draws)
    assert np.allclose(p.ci_percent_saved, q.ci_percent_saved, atol=0.4)


def test_pooled_estimate_is_the_percent_saved_of_all_trials():
    by = {"a": ([9.0, 11.0], [10.0, 12.0]), "b": ([18.0], [20.0])}
    p = stats.pooled(by, n_boot=50)
    assert (p.n_images, p.n) == (2, 3)
    assert p.percent_saved_mean == pytest.approx(100 * (42 - 38) / 42)


def test_hierarchical_draws_keep_the_sizes():
    draws = stats.hierarchical_indices([3, 5], n_boot=20, seed=4)
    for draw in draws:
        assert len(draw) == 2
        assert all(len(idx) == (3, 5)[i] and idx.max() < (3, 5)[i] for i, idx in draw)
    with pytest.raises(ValueError, match="at least one"):
        stats.hierarchical_indices([3, 0])


def test_smallest_resolvable_saving_has_80_percent_power():
    # textbook: (1.95996 + 0.84162)·SE
    assert stats.smallest_resolvable(1.0) == pytest.approx(2.80158, abs=1e-5)
    # simulation: a true effect of that size, estimated with SE 1, is resolved 80 % of the time
    rng = np.random.default_rng(5)
    est = rng.normal(stats.smallest_resolvable(1.0), 1.0, 20000)
    # 20000 draws: SD of a proportion near 0.8 is 0.003; ±0.01
    assert np.mean(np.abs(est) > 1.959964) == pytest.approx(0.80, abs=0.01)


def test_holm_against_the_hand_computed_step_down():
    # sorted 0.01, 0.02, 0.04 × (3, 2, 1) = 0.03, 0.04, 0.04 (monotone), in input order
    assert stats.holm([0.04, 0.01, 0.02]) == pytest.approx([0.04, 0.03, 0.04])
    assert stats.holm([0.5, 0.9]) == pytest.approx([1.0, 1.0])
