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
from collections.abc import Sequence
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


@dataclass(frozen=True)
class Pooled:
    """Paired comparison pooled over images: estimate and hierarchical-bootstrap interval.

    Attributes
    ----------
    n_images, n : int
        Images and trials (with a finite value for both methods) pooled.
    mean_geometric, mean_local : float
        Means over all pooled trials.
    percent_saved_mean : float
        ``100 · (mean_local − mean_geometric) / mean_local`` over all pooled trials.
    ci_percent_saved : tuple of float
        Its 95 % hierarchical-bootstrap interval (:func:`hierarchical_indices`).
    se_percent_saved : float
        Standard deviation of the bootstrap replicates (the estimate's standard error).
    """

    n_images: int
    n: int
    mean_geometric: float
    mean_local: float
    percent_saved_mean: float
    ci_percent_saved: tuple[float, float]
    se_percent_saved: float


def hierarchical_indices(sizes: Sequence[int], n_boot: int = N_BOOTSTRAP,
                         seed: int = 0) -> list[list[tuple[int, NDArray[np.intp]]]]:
    """Two-stage resamples: images with replacement, then trials within each drawn image.

    Parameters
    ----------
    sizes : sequence of int
        Trials per image.
    n_boot : int
    seed : int

    Returns
    -------
    list
        ``n_boot`` resamples, each a list of ``(image index, trial indices)`` of the
        images drawn (as many as there are images), each with as many trials as it has.
    """
    if len(sizes) < 1 or min(sizes) < 1:
        raise ValueError(f"need at least one image with at least one trial, got {list(sizes)}")
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n_boot):
        images = rng.integers(0, len(sizes), size=len(sizes))
        out.append([(int(i), rng.integers(0, sizes[i], size=sizes[i])) for i in images])
    return out


def pooled(by_image: dict[str, tuple[ArrayLike, ArrayLike]], n_boot: int = N_BOOTSTRAP,
           seed: int = 0) -> Pooled:
    """Percent saved pooled over images, its interval from a hierarchical bootstrap.

    The images are a sample of the scans a reader might register, and trials a
    sample within each: each replicate draws as many images as there are, with
    replacement, then each drawn image's trials with replacement
    (:func:`hierarchical_indices`), and takes the percent saved of the pooled means.
    An image-to-image spread widens the interval; a single image reduces it to
    :func:`paired`'s trial bootstrap.

    Parameters
    ----------
    by_image : dict
        Image name → ``(geometric, local)`` values per trial, paired by index.
    n_boot, seed : int
    """
    pairs = []
    for g, loc in by_image.values():
        g, loc = np.asarray(g, dtype=float), np.asarray(loc, dtype=float)
        keep = np.isfinite(g) & np.isfinite(loc)
        if keep.any():
            pairs.append((g[keep], loc[keep]))
    if not pairs:
        raise ValueError("no image has a trial with a finite value for both methods")
    sums = np.array([[g.sum(), loc.sum(), len(g)] for g, loc in pairs])
    sg, sl, n = sums.sum(axis=0)
    reps = np.empty(n_boot)
    for b, draw in enumerate(hierarchical_indices([len(g) for g, _ in pairs], n_boot, seed)):
        tg = sum(pairs[i][0][idx].sum() for i, idx in draw)
        tl = sum(pairs[i][1][idx].sum() for i, idx in draw)
        reps[b] = 100 * (tl - tg) / tl if tl else math.nan
    reps = reps[np.isfinite(reps)]
    return Pooled(n_images=len(pairs), n=int(n), mean_geometric=float(sg / n),
                  mean_local=float(sl / n),
                  percent_saved_mean=float(100 * (sl - sg) / sl) if sl else math.nan,
                  ci_percent_saved=percentile_interval(reps) if len(reps) else (math.nan,) * 2,
                  se_percent_saved=float(np.std(reps, ddof=1)) if len(reps) > 1 else math.nan)


#: Power at which the smallest resolvable saving is stated.
POWER = 0.8


def smallest_resolvable(se: float, confidence: float = CONFIDENCE, power: float = POWER) -> float:
    """The smallest true saving (same unit as ``se``) resolved with probability ``power``.

    For an estimate with standard error ``se`` and a two-sided test at level
    ``1 − confidence``: ``(z_{1−α/2} + z_{power}) · se`` (normal approximation;
    2.80·se at 95 % and 80 %).
    """
    from scipy.stats import norm

    return float((norm.ppf(1 - (1 - confidence) / 2) + norm.ppf(power)) * se)


def holm(p_values: Sequence[float]) -> list[float]:
    """Holm's step-down adjusted p-values (family-wise error over the tests), in input order."""
    p = np.asarray(p_values, dtype=float)
    order = np.argsort(p)
    m = len(p)
    adjusted = np.empty(m)
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * p[i]))
        adjusted[i] = running
    return adjusted.tolist()
