"""Paired statistics of the two methods over trials: medians, means, bootstrap CIs, Wilcoxon.

Every trial runs both methods on the same problem, so the comparison is
*paired*: the unit of evidence is the per-trial difference
``d_k = geometric_k − local_k`` (negative: the geometric method needs less).

Confidence intervals are **percentile bootstrap** intervals (Efron): the
trials are resampled with replacement :data:`N_BOOTSTRAP` times (pairs kept
together) from a seeded generator, so the same rows give the same interval.
The paired test is the Wilcoxon signed-rank test of ``scipy.stats.wilcoxon``
(two-sided; zero differences dropped, Wilcoxon's convention).

Example
-------
>>> import numpy as np
>>> p = paired(np.array([9., 10, 11, 12]), np.array([10., 12, 12, 15]))
>>> p.mean_difference, p.percent_saved_mean
(-1.75, 14.285714285714286)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: Bootstrap resamples per interval: 4000 puts the Monte-Carlo error of a 2.5 %
#: quantile well below the interval's own width for n ≥ 10 trials.
N_BOOTSTRAP = 4000

#: Nominal coverage of every interval.
CONFIDENCE = 0.95


@dataclass(frozen=True)
class Paired:
    """Paired comparison of one quantity (e.g. iterations) over ``n`` trials.

    Attributes
    ----------
    n : int
        Trials with a finite value for both methods.
    median_geometric, median_local, mean_geometric, mean_local : float
    mean_difference : float
        Mean of ``geometric − local`` (same unit as the quantity).
    ci_mean_difference : tuple of float
        Its 95 % percentile-bootstrap interval.
    median_difference : float
        Median of the per-trial differences.
    percent_saved_mean : float
        ``100 · (mean_local − mean_geometric) / mean_local``: the paper's "x % fewer"
        (Table I reports averages). Positive when the geometric method needs less.
    ci_percent_saved : tuple of float
        Its 95 % percentile-bootstrap interval (pairs resampled together).
    wilcoxon_p : float
        Two-sided Wilcoxon signed-rank p-value (1.0 when every difference is 0).
    """

    n: int
    median_geometric: float
    median_local: float
    mean_geometric: float
    mean_local: float
    mean_difference: float
    ci_mean_difference: tuple[float, float]
    median_difference: float
    percent_saved_mean: float
    ci_percent_saved: tuple[float, float]
    wilcoxon_p: float


def bootstrap_indices(n: int, n_boot: int = N_BOOTSTRAP, seed: int = 0) -> NDArray[np.intp]:
    """``(n_boot, n)`` indices of resampled trials, from ``numpy.random.default_rng(seed)``."""
    if n < 1:
        raise ValueError(f"need at least one trial to resample, got n={n}")
    return np.random.default_rng(seed).integers(0, n, size=(n_boot, n))


def percentile_interval(samples: ArrayLike, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """The ``(1 ± confidence)/2`` quantiles of bootstrap ``samples``."""
    tail = 100 * (1 - confidence) / 2
    lo, hi = np.percentile(np.asarray(samples, dtype=float), [tail, 100 - tail])
    return float(lo), float(hi)


def mean_difference_ci(geometric: ArrayLike, local: ArrayLike, n_boot: int = N_BOOTSTRAP,
                       seed: int = 0, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """Percentile-bootstrap interval of ``mean(geometric − local)`` over paired trials."""
    d = np.asarray(geometric, dtype=float) - np.asarray(local, dtype=float)
    idx = bootstrap_indices(len(d), n_boot, seed)
    return percentile_interval(d[idx].mean(axis=1), confidence)


def wilcoxon_p(geometric: ArrayLike, local: ArrayLike) -> float:
    """Two-sided Wilcoxon signed-rank p-value of the paired differences (1.0 if all are 0)."""
    from scipy.stats import wilcoxon

    d = np.asarray(geometric, dtype=float) - np.asarray(local, dtype=float)
    if not np.any(d != 0):
        return 1.0
    return float(wilcoxon(d, zero_method="wilcox", alternative="two-sided").pvalue)


def paired(geometric: ArrayLike, local: ArrayLike, n_boot: int = N_BOOTSTRAP,
           seed: int = 0) -> Paired:
    """All paired statistics of one quantity; trials where either value is not finite are dropped.

    Parameters
    ----------
    geometric, local : array_like, shape ``(n,)``
        The quantity per trial, trial ``k`` of both methods at index ``k``.
    n_boot : int
        Bootstrap resamples.
    seed : int
        Seed of the resampling (the same rows give the same intervals).
    """
    g, loc = np.asarray(geometric, dtype=float), np.asarray(local, dtype=float)
    if g.shape != loc.shape or g.ndim != 1:
        raise ValueError(f"need two 1-D arrays of one length, got {g.shape} and {loc.shape}")
    keep = np.isfinite(g) & np.isfinite(loc)
    g, loc = g[keep], loc[keep]
    if len(g) == 0:
        raise ValueError("no trial has a finite value for both methods")
    idx = bootstrap_indices(len(g), n_boot, seed)
    d = g - loc
    mg, ml = g[idx].mean(axis=1), loc[idx].mean(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        saved = 100 * (ml - mg) / ml
    mean_local = float(loc.mean())
    return Paired(
        n=len(g), median_geometric=float(np.median(g)), median_local=float(np.median(loc)),
        mean_geometric=float(g.mean()), mean_local=mean_local,
        mean_difference=float(d.mean()), ci_mean_difference=percentile_interval(d[idx].mean(1)),
        median_difference=float(np.median(d)),
        percent_saved_mean=(float(100 * (mean_local - g.mean()) / mean_local) if mean_local
                            else math.nan),
        ci_percent_saved=percentile_interval(saved[np.isfinite(saved)]) if np.isfinite(
            saved).any() else (math.nan, math.nan),
        wilcoxon_p=wilcoxon_p(g, loc))


def success_rate(successes: ArrayLike) -> tuple[float, tuple[float, float]]:
    """Fraction of successes and its 95 % Wilson score interval (exact enough for n ≥ 5)."""
    s = np.asarray(successes, dtype=bool)
    n = len(s)
    if n == 0:
        raise ValueError("no trials")
    p = float(s.mean())
    z = 1.959963984540054                      # the standard normal's 97.5 % quantile
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return p, (max(0.0, centre - half), min(1.0, centre + half))
