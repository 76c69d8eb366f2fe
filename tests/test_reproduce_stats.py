"""Paired statistics of liegeo.reproduce.stats on synthetic inputs with known answers.

References are independent of the code under test: the true mean of the
simulated differences, hand-computed means, scipy's own Wilcoxon on its
documented example, and the Wilson interval's textbook formula values.
"""

import numpy as np
import pytest
from bootstrap_checks import assert_frequencies, binomial_band, coverage, percentile_mean_coverage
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


# ------------------------------------------------------------ the resampling itself
@pytest.mark.parametrize("n", [2, 7, 30])
def test_the_bootstrap_draws_every_trial_equally_often(n):
    # N_BOOTSTRAP resamples of n trials: n·N_BOOTSTRAP independent draws, each trial
    # with probability 1/n (a trial never drawn, e.g. indices from 0 … n−2, is far
    # outside the chi-square bound; so are draws more even than chance)
    for seed in (0, 1, 2):
        idx = stats.bootstrap_indices(n, seed=seed)
        assert idx.shape == (stats.N_BOOTSTRAP, n) and idx.dtype.kind == "i"
        assert idx.min() >= 0 and idx.max() <= n - 1
        assert_frequencies(np.bincount(idx.ravel(), minlength=n), np.full(n, 1 / n),
                           f"trials drawn, n={n}, seed={seed}")


@pytest.mark.parametrize("n", [7, 30])
def test_a_resample_holds_each_trial_a_binomial_number_of_times(n):
    # with replacement, a trial appears Binomial(n, 1/n) times in one resample (0 with
    # probability (1 − 1/n)ⁿ ≈ 37 %); a resampling without replacement (a permutation)
    # would hold every trial exactly once. One trial per resample (trial r mod n in
    # resample r) keeps the counts independent, as the chi-square law needs.
    idx = stats.bootstrap_indices(n, seed=3)
    rows = np.arange(len(idx))
    held = (idx == (rows % n)[:, None]).sum(axis=1)
    cells = np.minimum(held, 3)                                  # 0, 1, 2, ≥ 3 times
    pmf = sps.binom(n, 1 / n).pmf([0, 1, 2])
    assert_frequencies(np.bincount(cells, minlength=4), [*pmf, 1 - pmf.sum()],
                       f"times a trial is held, n={n}")


def test_one_trial_resamples_to_itself_and_no_trial_is_refused():
    np.testing.assert_array_equal(stats.bootstrap_indices(1, n_boot=5), np.zeros((5, 1)))
    with pytest.raises(ValueError, match="at least one trial"):
        stats.bootstrap_indices(0)


def test_pairs_are_resampled_together():
    # a constant difference (and a constant ratio) is the same in every resample of the
    # pairs: the intervals are that single value; resampling the two methods' trials
    # independently would spread them over the trials' own ±30 % range
    local = np.random.default_rng(4).uniform(70, 130, 25)
    p = stats.paired(local - 6.0, local)
    np.testing.assert_allclose(p.ci_mean_difference, (-6.0, -6.0), atol=1e-12)
    p = stats.paired(0.8 * local, local)
    np.testing.assert_allclose(p.ci_percent_saved, (20.0, 20.0), atol=1e-10)


# ------------------------------------------------------------ coverage of the intervals
#: Synthetic studies: TRIALS paired trials, the local method's values N(100, 10²) per
#: trial, the geometric one TRUE_DIFFERENCE lower plus N(0, 8²) noise.
TRIALS, TRUE_DIFFERENCE, STUDIES = 30, -5.0, 600


def _study(rng):
    local = rng.normal(100, 10, TRIALS)
    return local + TRUE_DIFFERENCE + rng.normal(0, 8, TRIALS), local


def _band():
    # the percentile interval of a mean of 30 normal values covers 93.6 % of the time
    # (Student's law; bootstrap_checks.percentile_mean_coverage); ± 4 binomial standard
    # deviations of 600 studies (1.0 % each) around it: [0.896, 0.976]. 1000 resamples
    # per interval move the 2.5 % quantiles by ~0.1 standard error, well inside that.
    return binomial_band(percentile_mean_coverage(TRIALS), STUDIES)


def test_the_mean_difference_interval_covers_at_its_rate():
    lo, hi = _band()
    rate = coverage(lambda d, k: stats.mean_difference_ci(*d, n_boot=1000, seed=k), _study,
                    TRUE_DIFFERENCE, STUDIES)
    assert lo <= rate <= hi, (rate, lo, hi)                     # measured 0.945
    rate = coverage(lambda d, k: stats.paired(*d, n_boot=1000, seed=k).ci_mean_difference,
                    _study, TRUE_DIFFERENCE, STUDIES, seed=1)
    assert lo <= rate <= hi, (rate, lo, hi)                     # measured 0.948


def test_the_percent_saved_interval_covers_at_its_rate():
    # 100·(mean_local − mean_geometric)/mean_local, truth 100·5/100 = 5 %: the local mean's
    # own spread (1.8 % of it over 30 trials) changes the ratio by ~2 % of its value, so
    # the interval is, to first order, the mean difference's rescaled, with its coverage
    lo, hi = _band()
    rate = coverage(lambda d, k: stats.paired(*d, n_boot=1000, seed=k).ci_percent_saved,
                    _study, -TRUE_DIFFERENCE, STUDIES, seed=2)
    assert lo <= rate <= hi, (rate, lo, hi)                     # measured 0.930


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
