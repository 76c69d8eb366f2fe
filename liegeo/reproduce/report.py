"""Markdown tables of the reproduction, from the CSVs alone: ``summary.md`` and its sections.

Everything here reads rows (:func:`liegeo.reproduce.results.read_rows`), so the
write-up can be regenerated from a finished — or partly finished — run.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from liegeo.reproduce import stats, verdicts
from liegeo.reproduce.results import pair_by_trial, pairs, select

#: Table I of the paper: percent saved by the geometric method (time, iterations).
PAPER_TABLE1 = verdicts.PAPER_TABLE1

#: Fig. 3 of the paper: the local method needed 86 % more iterations at the seam.
PAPER_SEAM_MORE = 86.0

QUANTITIES = {"nit": "iterations", "nfev": "evaluations", "seconds": "seconds"}


def _f(x: float, digits: int = 1) -> str:
    return "–" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{digits}f}"


def _ci(ci: tuple[float, float], digits: int = 1) -> str:
    return f"[{_f(ci[0], digits)}, {_f(ci[1], digits)}]"


def _p(p: float) -> str:
    return "–" if math.isnan(p) else (f"{p:.2g}" if p >= 1e-4 else "<1e-4")


def saved_with_ci(st, fmt: str = ".1f") -> str:
    """``"m % [lo, hi]"``: a paired result's mean percent saved and its 95 % interval."""
    lo, hi = st.ci_percent_saved
    return f"{st.percent_saved_mean:{fmt}} % [{lo:{fmt}}, {hi:{fmt}}]"


def _rate(rows: Sequence[dict]) -> str:
    if not rows:
        return "–"
    p, (lo, hi) = stats.success_rate([r["success"] for r in rows])
    return f"{100 * p:.0f} % [{100 * lo:.0f}, {100 * hi:.0f}]"


def table1_stats(rows: Sequence[dict], group: str, setting: str) -> dict:
    """Paired statistics (:class:`~liegeo.reproduce.stats.Paired`) per quantity of one cell,
    all its images' trials together (the per-image and pooled views: :func:`table1_markdown`)."""
    return {q: stats.paired(*pairs(rows, q, group=group, setting=setting))
            for q in QUANTITIES if select(rows, group=group, setting=setting)}


def _median(rows: Sequence[dict], key: str, digits: int = 3) -> str:
    return _f(float(np.median([r[key] for r in rows])), digits) if rows else "–"


def _g(rows: Sequence[dict], key: str) -> str:
    return f"{float(np.median([r[key] for r in rows])):.2g}" if rows else "–"


def per_image_markdown(rows: Sequence[dict]) -> str:
    """Table I per image: iterations (means, % saved [95 % CI], Wilcoxon p), success, error,
    final diameter of both methods."""
    from liegeo.reproduce.verdicts import SETTING_ORDER

    lines = ["| group | setting | image | n | mean it. geo | mean it. local | saved % [95 % CI]"
             " | Wilcoxon p | success geo / local | median error geo / local (mm) | median "
             "final diameter geo / local (mm) |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for group in PAPER_TABLE1:
        for setting in SETTING_ORDER:
            cell = select(rows, group=group, setting=setting)
            for image in dict.fromkeys(r["image"] for r in cell):
                part = select(cell, image=image)
                s = stats.paired(*pairs(part, "nit"))
                geo, loc = select(part, method="geometric"), select(part, method="local")
                lines.append(
                    f"| {group} | {setting} | {image} | {s.n} | {_f(s.mean_geometric)} | "
                    f"{_f(s.mean_local)} | {_f(s.percent_saved_mean)} {_ci(s.ci_percent_saved)}"
                    f" | {_p(s.wilcoxon_p)} | {_rate(geo)} / {_rate(loc)} | "
                    f"{_median(geo, 'error')} / {_median(loc, 'error')} | "
                    f"{_g(geo, 'final_diameter_mm')} / {_g(loc, 'final_diameter_mm')} |")
    return "\n".join(lines)


def pooled_markdown(rows: Sequence[dict]) -> str:
    """Table I pooled over images: per quantity the hierarchical-bootstrap % saved, the
    paper's number, the verdict and the smallest saving resolvable at 80 % power."""
    from liegeo.reproduce.phrases import say

    lines = ["| group | setting | quantity | images | n | mean geo | mean local | saved % pooled "
             "[95 % CI] | paper saved % | verdict | resolvable at 80 % power (points) |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for q, label in QUANTITIES.items():
        for v in verdicts.table1_verdicts(rows, q):
            p = v.pooled
            digits = 2 if q == "seconds" else 1
            lines.append(f"| {v.group} | {v.setting} | {label} | {p.n_images} | {p.n} | "
                         f"{_f(p.mean_geometric, digits)} | {_f(p.mean_local, digits)} | "
                         f"{_f(p.percent_saved_mean)} {_ci(p.ci_percent_saved)} | "
                         f"{_f(v.paper) if v.paper is not None else '–'} | "
                         f"{say('verdict.' + v.key)} | {_f(v.resolvable)} |")
    return "\n".join(lines)


def table1_markdown(rows: Sequence[dict]) -> str:
    """Table I: the pooled table, then the per-image table."""
    return pooled_markdown(rows) + "\n\n" + per_image_markdown(rows)


def _variant_row(label: str, chosen: Sequence[dict], reference: Sequence[dict] | None) -> str:
    nit = np.array([r["nit"] for r in chosen], float)
    more = "–"
    if reference is not None and chosen:
        loc, geo = pair_by_trial(chosen, reference, "nit")
        s = stats.paired(geo, loc)
        more = (f"{_f(100 * (s.mean_local - s.mean_geometric) / s.mean_geometric)} "
                f"(p = {_p(s.wilcoxon_p)})")
    return (f"| {label} | {len(chosen)} | {_f(np.median(nit) if len(nit) else math.nan)} | "
            f"{_f(nit.mean() if len(nit) else math.nan)} | {more} | {_rate(chosen)} |")


def singularities_markdown(rows: Sequence[dict]) -> str:
    """Fig. 3 / gimbal lock: iterations and success of each variant, % more than geometric."""
    head = ("| case | n | median iterations | mean iterations | % more iterations than "
            "geometric (mean; Wilcoxon p) | success [95 % CI] |\n|---|---|---|---|---|---|")
    lines = [head]
    cases = (("SL2", "wall", "SL(2), θ across 0 ≡ 2π from the identity (fails by construction)"),
             ("SL2", "near-seam", "SL(2), θ near 0 ≡ 2π, start on its side (paper's reading)"),
             ("SE3", "", "SE(3), pitch near ±90°"))
    for group, variant, label in cases:
        cell = select(rows, group=group, variant=variant)
        if not cell:
            continue
        geo = select(cell, method="geometric")
        lines.append(_variant_row(f"{label}: geometric", geo, None))
        for dom, what in (("unbounded", "local (chart as register has it)"),
                          ("one-period", "local, θ kept in [0, 2π)")):
            loc = select(cell, method="local", domain=dom)
            if loc:
                lines.append(_variant_row(f"{label}: {what}", loc, geo))
    return "\n".join(lines)


def sweep_markdown(rows: Sequence[dict]) -> str:
    """Per swept size: success of both methods; iterations compared over the trials both
    solve (mean saved, % saved [95 % CI], Wilcoxon p, Holm-adjusted p, verdict)."""
    from liegeo.reproduce.phrases import say

    head = ("| group | swept | size | n | success geo | success local | both succeed | "
            "iterations saved (local − geo) [95 % CI] | saved % [95 % CI] | Wilcoxon p | "
            "Holm p | verdict |\n|---|---|---|---|---|---|---|---|---|---|---|---|")
    lines = [head]
    for c in verdicts.sweep_cells(rows):
        part = select(rows, group=c.group, sweep=c.kind, size=c.size)
        s = c.paired
        words = {"both_fail": "both fail", "too_few": "too few solved by both"}
        compared = ("– | – | – | –" if s is None else
                    f"{_f(-s.mean_difference)} "
                    f"{_ci((-s.ci_mean_difference[1], -s.ci_mean_difference[0]))} | "
                    f"{_f(s.percent_saved_mean)} {_ci(s.ci_percent_saved)} | "
                    f"{_p(s.wilcoxon_p)} | {_p(c.p_holm)}")
        lines.append(f"| {c.group} | {c.kind} | {c.size:g} | {c.n} | "
                     f"{_rate(select(part, method='geometric'))} | "
                     f"{_rate(select(part, method='local'))} | {c.both} | {compared} | "
                     f"{words.get(c.key) or say('verdict.' + c.key)} |")
    return "\n".join(lines)


def injectivity_markdown(rows: Sequence[dict]) -> str:
    """Fig. 1: the largest round-trip error and the points with no real log, per group."""
    lines = ["| group | largest mean error | largest max error | points with no real log |",
             "|---|---|---|---|"]
    for group in sorted({r["group"] for r in rows}):
        part = select(rows, group=group)
        mean = max(float(r["mean_error"]) for r in part)
        worst = max(float(r["max_error"]) for r in part)
        fails = sum(int(r["failures"]) for r in part)
        lines.append(f"| {group} | {mean:.2e} | {worst:.2e} | {fails} |")
    return "\n".join(lines)


def why_markdown(rows: Sequence[dict]) -> str:
    """The why experiment: mean iterations of each method from each start simplex, per group."""
    lines = ["| group | n | geometric, own simplex | local, own (chart) simplex | geometric from "
             "the chart's simplex | local from the geometric simplex |",
             "|---|---|---|---|---|---|"]
    for group in PAPER_TABLE1:
        part = select(rows, group=group)
        if not part:
            continue
        means = []
        for method, variant in (("geometric", "own-simplex"), ("local", "own-simplex"),
                                ("geometric", "swapped-simplex"), ("local", "swapped-simplex")):
            nit = [r["nit"] for r in select(part, method=method, variant=variant)]
            means.append(_f(float(np.mean(nit))) if nit else "–")
        n = len(select(part, method="geometric", variant="own-simplex"))
        lines.append(f"| {group} | {n} | " + " | ".join(means) + " |")
    return "\n".join(lines)
