"""Paired statistics of liegeo.reproduce.stats on synthetic inputs with known answers.

References are independent of the code under test: the true mean of the
simulated differences, hand-computed means, scipy's own Wilcoxon on its
documented example, and the Wilson interval's textbook formula values.
"""

import numpy as np
import pytest
from scipy import stats as sps

from liegeo.reproduce import stats


def test_paired_means_medians_and_percent_by_hand():
    geo, loc = np.array([9.0, 10, 11, 12]), np.array([10.0, 12, 12, 15])
    p = stats.paired(geo, loc)
    assert p.n == 4
    assert p.mean_geometric == 10.5 and p.mean_local == 12.25
    assert p.median_geometric == 10.5 and p.median_local == 12.0
    assert p.mean_difference == -1.75 and p.median_difference == -1.5
    assert p.percent_saved_mean == pytest.approx(100 * 1.75 / 12.25)
    lo, hi = p.ci_mean_difference
    # a bootstrap mean of the differences (−1, −2, −1, −3) lies between −3 and −1
    assert -3 <= lo <= p.mean_difference <= hi <= -1


def test_bootstrap_ci_covers_the_true_difference_at_its_nominal_rate():
    # 400 synthetic studies of 30 paired trials, true mean difference −5:
    # a 95 % interval must contain −5 in about 95 % of them. The percentile
    # bootstrap under-covers slightly at n = 30 (≈ 93–94 %); with 400 studies the
    # binomial standard error is 1.1 %, so [0.89, 0.99] is a ±4-sigma band.
    rng = np.random.default_rng(1)
    true = -5.0
    covered = 0
    for k in range(400):
        local = rng.normal(100, 10, 30)
        geo = local + true + rng.normal(0, 8, 30)
        lo, hi = stats.mean_difference_ci(geo, local, n_boot=1000, seed=k)
        covered += lo <= true <= hi
    assert 0.89 <= covered / 400 <= 0.99


def test_intervals_are_reproducible_from_the_seed():
    rng = np.random.default_rng(2)
    a, b = rng.normal(size=20), rng.normal(size=20)
    assert stats.mean_difference_ci(a, b, seed=3) == stats.mean_difference_ci(a, b, seed=3)
    assert stats.mean_difference_ci(a, b, seed=3) != stats.mean_difference_ci(a, b, seed=4)


def test_wilcoxon_detects_a_known_shift_and_not_its_absence():
    rng = np.random.default_rng(5)
    local = rng.normal(200, 30, 50)
    shifted = local - 10 + rng.normal(0, 8, 50)        # geometric 10 iterations fewer
    unshifted = local + rng.normal(0, 8, 50)           # no difference at all
    assert stats.paired(shifted, local).wilcoxon_p < 1e-6
    assert stats.paired(unshifted, local).wilcoxon_p > 0.05
    # the paired CI for the shift excludes 0 and contains −10
    lo, hi = stats.paired(shifted, local).ci_mean_difference
    assert hi < 0 and lo < -10 < hi


def test_wilcoxon_matches_scipy_documented_example_and_all_equal_is_p_one():
    # scipy.stats.wilcoxon's docstring example (Cushny & Peebles' differences)
    d = np.array([6, 8, 14, 16, 23, 24, 28, 29, 41, -48, 49, 56, 60, -67, 75])
    assert stats.wilcoxon_p(d, np.zeros_like(d)) == pytest.approx(
        sps.wilcoxon(d).pvalue)
    assert stats.wilcoxon_p([3, 4, 5], [3, 4, 5]) == 1.0


def test_non_finite_trials_are_dropped_and_bad_input_refused():
    p = stats.paired([1.0, np.nan, 3.0], [2.0, 2.0, np.inf])
    assert p.n == 1 and p.mean_difference == -1.0
    with pytest.raises(ValueError, match="one length"):
        stats.paired([1.0, 2.0], [1.0])
    with pytest.raises(ValueError, match="no trial"):
        stats.paired([np.nan], [1.0])


def test_wilson_interval_textbook_values():
    # Wilson score interval for 8 successes in 10 at 95 %: [0.490, 0.943] (Newcombe 1998, Table I)
    p, (lo, hi) = stats.success_rate([True] * 8 + [False] * 2)
    assert p == 0.8
    assert lo == pytest.approx(0.4902, abs=5e-4) and hi == pytest.approx(0.9433, abs=5e-4)
    p, (lo, hi) = stats.success_rate([True] * 5)
    assert p == 1.0 and hi == 1.0 and lo == pytest.approx(0.5655, abs=5e-4)
