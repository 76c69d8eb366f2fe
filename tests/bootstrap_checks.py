"""Checks of a bootstrap on synthetic data: what it draws and how often its interval covers.

Imported as ``from bootstrap_checks import …`` (pytest puts tests/ on the path). The
checks take the resampler or the interval as a function, so any bootstrap of
liegeo.reproduce.stats — the trials' resampling today, a two-stage (groups, then
trials) resampling later — is tested with the same code:

* :func:`assert_frequencies` — observed counts of independent draws against the
  probabilities they should have (a two-sided chi-square bound: too uneven *and*
  too even both fail, so a resampling without replacement is caught too);
* :func:`coverage` and :func:`binomial_band` — the fraction of synthetic data sets
  whose interval contains the truth, and the band a correct interval's fraction
  lies in (the binomial spread of that many data sets).

Every bound is at 4 standard deviations (or the chi-square's 3e-5 tails): with
fixed seeds the tests are deterministic, and a correct bootstrap would fail one
only for about 1 seed in 16 000.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from scipy import stats as sps

#: Two-sided tail probability of the chi-square bounds (that of ±4 σ of a normal).
CHI2_TAIL = 2 * sps.norm.sf(4.0)

#: Width of a coverage band in binomial standard deviations.
SIGMAS = 4.0


def assert_frequencies(counts, probabilities, what: str = "draws") -> float:
    """Assert that ``counts`` of independent draws fit ``probabilities``; return the p-value.

    Parameters
    ----------
    counts : array_like, shape ``(k,)``
        How often each of ``k`` outcomes was drawn (every draw independent).
    probabilities : array_like, shape ``(k,)``
        Their probabilities (summing to 1; cells expected ≥ 5 times, the usual
        condition of the chi-square approximation, are asserted).
    what : str
        Named in the failure message.

    Fails when Pearson's statistic is outside the central ``1 − CHI2_TAIL`` of
    the chi-square law with ``k − 1`` degrees of freedom: an outcome drawn too
    often or too rarely (an index never drawn) lands above it, draws more even
    than chance (no replacement) below it.
    """
    counts = np.asarray(counts, dtype=float)
    p = np.asarray(probabilities, dtype=float)
    assert counts.shape == p.shape and math.isclose(p.sum(), 1.0), (counts.shape, p.shape)
    expected = counts.sum() * p
    assert expected.min() >= 5, f"too few {what} for the chi-square law: {expected.min():.1f}"
    statistic = float(np.sum((counts - expected) ** 2 / expected))
    law = sps.chi2(len(p) - 1)
    lo, hi = law.ppf(CHI2_TAIL / 2), law.isf(CHI2_TAIL / 2)
    assert lo <= statistic <= hi, (
        f"{what}: chi-square {statistic:.1f} outside [{lo:.1f}, {hi:.1f}] "
        f"(counts {counts[:8]}..., expected {expected[:8]}...)")
    return float(law.sf(statistic))


def coverage(interval: Callable[[object, int], tuple[float, float]],
             simulate: Callable[[np.random.Generator], object], truth: float,
             n_sets: int, seed: int = 0) -> float:
    """The fraction of ``n_sets`` synthetic data sets whose interval contains ``truth``.

    Parameters
    ----------
    interval : callable ``(data, k) -> (lo, hi)``
        The interval of data set ``k`` (``k`` also serves as its bootstrap seed).
    simulate : callable ``(rng) -> data``
        One data set from the generator ``numpy.random.default_rng([seed, k])``.
    truth : float
        The value every interval should contain (known: the data are simulated).
    """
    covered = 0
    for k in range(n_sets):
        lo, hi = interval(simulate(np.random.default_rng([seed, k])), k)
        covered += bool(lo <= truth <= hi)
    return covered / n_sets


def binomial_band(expected: float, n_sets: int, sigmas: float = SIGMAS) -> tuple[float, float]:
    """``expected ± sigmas`` binomial standard deviations of a fraction over ``n_sets``."""
    half = sigmas * math.sqrt(expected * (1 - expected) / n_sets)
    return expected - half, expected + half


def percentile_mean_coverage(n: int, confidence: float = 0.95) -> float:
    """Coverage of the percentile bootstrap's interval of a mean of ``n`` normal values.

    With many resamples it is ``mean ± z·s_n/√n`` (``z`` the normal quantile,
    ``s_n`` the standard deviation with divisor ``n``), so it covers with the
    probability ``P(|t_{n−1}| ≤ z·√((n−1)/n))`` of Student's law — below the
    nominal for small ``n`` (0.936 for n = 30), which the bands are centred on.
    """
    z = sps.norm.isf((1 - confidence) / 2)
    return float(1 - 2 * sps.t(n - 1).sf(z * math.sqrt((n - 1) / n)))
