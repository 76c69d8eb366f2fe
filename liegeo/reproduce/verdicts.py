"""The reproduction's decisions, computed from the rows: numbers and words kept apart.

Every decision the write-up states — "resolved", "depends on the image", which
mechanism the why experiment supports — is a function here of the CSV rows and
returns a small record of numbers and a *key* (a short code such as
``"saves"``); :mod:`liegeo.reproduce.phrases` turns keys and numbers into the
sentences of ``phrases.toml``, which a reader edits without reading this module.

Rules (stated here once; the template quotes them):

* A **paired** difference (one image, or one cell) is *resolved* when its 95 %
  bootstrap interval of the percent saved excludes 0 and the Wilcoxon p-value is
  below :data:`ALPHA` (the two can disagree on few trials).
* A **pooled** difference (over images) is resolved when its hierarchical-bootstrap
  interval (:func:`liegeo.reproduce.stats.pooled`) excludes 0.
* The verdict **depends on the image** when two images' paired verdicts are resolved
  in opposite directions, or two images' intervals do not overlap.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from liegeo.reproduce import stats
from liegeo.reproduce.results import pair_by_trial, pairs, select

#: Significance level of the Wilcoxon test that a resolved paired difference also needs.
ALPHA = 0.05

#: Table I of the paper: percent saved by the geometric method (time, iterations).
PAPER_TABLE1 = {"SE3": {"seconds": 4.5, "nit": 8.6}, "SL2": {"seconds": 16.4, "nit": 16.9},
                "SL3": {"seconds": 19.6, "nit": 14.1}}

#: The settings of Table I, in the order reported.
SETTING_ORDER = ("paper", "ours", "long")


def sign_paired(p: stats.Paired) -> int:
    """+1 / −1 when a paired percent saved is resolved above / below 0, else 0."""
    lo, hi = p.ci_percent_saved
    if math.isnan(lo) or p.wilcoxon_p >= ALPHA:
        return 0
    return 1 if lo > 0 else (-1 if hi < 0 else 0)


def sign_interval(ci: tuple[float, float]) -> int:
    """+1 / −1 when an interval lies above / below 0, else 0 (NaN: 0)."""
    lo, hi = ci
    if math.isnan(lo) or math.isnan(hi):
        return 0
    return 1 if lo > 0 else (-1 if hi < 0 else 0)


#: The words' keys of a sign.
SIGN_KEY = {1: "saves", -1: "costs", 0: "not_resolved"}


@dataclass(frozen=True)
class ImageResult:
    """One image's paired comparison in one (group, setting) cell."""

    image: str
    paired: stats.Paired
    sign: int


@dataclass(frozen=True)
class CellVerdict:
    """Table I's verdict of one (group, setting, quantity), per image and pooled.

    Attributes
    ----------
    group, setting, quantity : str
    images : list of ImageResult
    pooled : stats.Pooled
    key : str
        "saves", "costs", "not_resolved" (the pooled interval), or "depends_on_image".
    paper : float or None
        The paper's percent saved; ``paper_inside`` whether the pooled interval holds it.
    resolvable : float
        The smallest saving (percentage points) these trials resolve at 80 % power.
    """

    group: str
    setting: str
    quantity: str
    images: list[ImageResult]
    pooled: stats.Pooled
    key: str
    paper: float | None
    paper_inside: bool
    resolvable: float
    disagreeing: tuple[str, ...] = field(default=())


def depends_on_image(images: Sequence[ImageResult]) -> tuple[str, ...]:
    """The images whose verdicts disagree (:mod:`module rules <liegeo.reproduce.verdicts>`);
    empty when they agree."""
    for a in images:
        for b in images:
            if a.sign * b.sign < 0:
                return (a.image, b.image)
            if a.paired.ci_percent_saved[1] < b.paired.ci_percent_saved[0]:
                return (a.image, b.image)
    return ()


def cell_verdict(rows: Sequence[dict], group: str, setting: str,
                 quantity: str = "nit") -> CellVerdict | None:
    """The verdict of one Table I cell (None: no rows); images in order of appearance."""
    cell = select(rows, group=group, setting=setting)
    if not cell:
        return None
    names = list(dict.fromkeys(r["image"] for r in cell))
    by_image, images = {}, []
    for name in names:
        g, loc = pairs(cell, quantity, image=name)
        if len(g) == 0:
            continue
        by_image[name] = (g, loc)
        p = stats.paired(g, loc)
        images.append(ImageResult(name, p, sign_paired(p)))
    pooled = stats.pooled(by_image)
    disagree = depends_on_image(images) if len(images) > 1 else ()
    key = "depends_on_image" if disagree else SIGN_KEY[sign_interval(pooled.ci_percent_saved)]
    paper = PAPER_TABLE1.get(group, {}).get(quantity)
    lo, hi = pooled.ci_percent_saved
    return CellVerdict(group, setting, quantity, images, pooled, key, paper,
                       paper is not None and lo <= paper <= hi,
                       stats.smallest_resolvable(pooled.se_percent_saved), disagree)


def table1_verdicts(rows: Sequence[dict], quantity: str = "nit") -> list[CellVerdict]:
    """Every (group, setting) cell of Table I present in ``rows``, in the paper's order."""
    out = []
    for group in PAPER_TABLE1:
        for setting in SETTING_ORDER:
            v = cell_verdict(rows, group, setting, quantity)
            if v is not None:
                out.append(v)
    return out


def diameter_ratio(rows: Sequence[dict], group: str, setting: str) -> float:
    """Median ``final_diameter_mm`` of the geometric runs over the local runs' (NaN: none)."""
    cell = select(rows, group=group, setting=setting)
    med = {m: np.median([r["final_diameter_mm"] for r in select(cell, method=m)]
                        or [math.nan]) for m in ("geometric", "local")}
    return float(med["geometric"] / med["local"])


@dataclass(frozen=True)
class WhyVerdict:
    """The why experiment of one group: is the saving the start simplex's or the steps'?

    ``steps`` holds the paired comparisons geometric vs local from one simplex (the
    geometric one, then the chart's); ``simplex`` the same method from the geometric vs
    the chart's simplex (the geometric method, then the local one). ``key``:
    "no_saving" (nothing to explain: own-simplex comparison not resolved above 0),
    "simplex", "steps", "both" or "not_explained".
    """

    group: str
    own: stats.Paired
    steps: tuple[stats.Paired, stats.Paired]
    simplex: tuple[stats.Paired, stats.Paired]
    key: str


def _runs(rows, method, variant):
    return select(rows, method=method, variant=variant)


def why_verdict(rows: Sequence[dict], group: str) -> WhyVerdict | None:
    """The mechanism of one group's saving from the why rows (None: no rows)."""
    part = select(rows, group=group)
    if not part:
        return None
    g_own, l_own = _runs(part, "geometric", "own-simplex"), _runs(part, "local", "own-simplex")
    g_sw = _runs(part, "geometric", "swapped-simplex")   # geometric steps, chart's simplex
    l_sw = _runs(part, "local", "swapped-simplex")       # chart steps, geometric simplex

    def compare(a, b):
        return stats.paired(*pair_by_trial(a, b, "nit"))

    own = compare(g_own, l_own)
    steps = (compare(g_own, l_sw), compare(g_sw, l_own))
    simplex = (compare(g_own, g_sw), compare(l_sw, l_own))
    if sign_paired(own) <= 0:
        key = "no_saving"
    else:
        by_steps = any(sign_paired(s) > 0 for s in steps)
        by_simplex = any(sign_paired(s) > 0 for s in simplex)
        key = {(True, True): "both", (True, False): "steps", (False, True): "simplex",
               (False, False): "not_explained"}[(by_steps, by_simplex)]
    return WhyVerdict(group, own, steps, simplex, key)


def same_start_simplex(rows: Sequence[dict], group: str) -> bool:
    """True when every swapped run repeated its own-simplex run (same iterations and
    evaluations for both methods on every trial): the two start simplices coincide."""
    part = select(rows, group=group)
    own = {(r["trial"], r["method"]): (r["nit"], r["nfev"])
           for r in select(part, variant="own-simplex")}
    swapped = {(r["trial"], r["method"]): (r["nit"], r["nfev"])
               for r in select(part, variant="swapped-simplex")}
    return bool(own) and own == swapped


@dataclass(frozen=True)
class SweepCell:
    """One sweep cell: iterations compared over the trials both methods solved."""

    group: str
    kind: str
    size: float
    n: int
    both: int
    paired: stats.Paired | None
    p_holm: float
    key: str           # "saves", "costs", "not_resolved", "both_fail", "too_few"


#: A sweep cell is compared when at least this many trials were solved by both methods.
MIN_BOTH = 5


def sweep_cells(rows: Sequence[dict]) -> list[SweepCell]:
    """Every sweep cell, compared over both-succeed trials, Holm-corrected over the cells."""
    raw = []
    for group, kind in (("SE3", "rotation"), ("SL2", "rotation"), ("SL2", "stretch")):
        cell = select(rows, group=group, sweep=kind)
        for size in sorted({r["size"] for r in cell}):
            part = select(cell, size=size)
            geo, loc = select(part, method="geometric"), select(part, method="local")
            ok = {r["trial"] for r in geo if r["success"]} & {r["trial"] for r in loc
                                                              if r["success"]}
            n = len({r["trial"] for r in geo})
            p = None
            if len(ok) >= MIN_BOTH:
                p = stats.paired(*pair_by_trial([r for r in geo if r["trial"] in ok],
                                                [r for r in loc if r["trial"] in ok], "nit"))
            raw.append((group, kind, size, n, len(ok), p))
    tested = [i for i, c in enumerate(raw) if c[5] is not None]
    adjusted = dict(zip(tested, stats.holm([raw[i][5].wilcoxon_p for i in tested]),
                        strict=True))
    out = []
    for i, (group, kind, size, n, both, p) in enumerate(raw):
        if p is None:
            key, ph = ("both_fail" if both == 0 else "too_few"), math.nan
        else:
            ph = adjusted[i]
            key = SIGN_KEY[sign_interval(p.ci_percent_saved) if ph < ALPHA else 0]
        out.append(SweepCell(group, kind, size, n, both, p, ph, key))
    return out


#: The error thresholds (mm) at which gimbal-lock success is reported.
GIMBAL_THRESHOLDS_MM = (0.1, 0.5, 1.0)


def success_at(rows: Sequence[dict], thresholds: Sequence[float] = GIMBAL_THRESHOLDS_MM
               ) -> dict[float, tuple[float, tuple[float, float]]]:
    """Success rate (and Wilson interval) of ``rows`` at each error threshold (mm)."""
    return {t: stats.success_rate([r["error"] < t for r in rows]) for t in thresholds}
