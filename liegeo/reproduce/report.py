"""Markdown tables of the reproduction, from the CSVs alone: ``summary.md`` and its sections.

Everything here reads rows (:func:`liegeo.reproduce.results.read_rows`), so the
write-up can be regenerated from a finished — or partly finished — run.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from liegeo.reproduce import stats
from liegeo.reproduce.results import pair_by_trial, pairs, select

#: Table I of the paper: percent saved by the geometric method (time, iterations).
PAPER_TABLE1 = {"SE3": {"seconds": 4.5, "nit": 8.6}, "SL2": {"seconds": 16.4, "nit": 16.9},
                "SL3": {"seconds": 19.6, "nit": 14.1}}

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
    """Paired statistics (:class:`~liegeo.reproduce.stats.Paired`) per quantity of one cell."""
    return {q: stats.paired(*pairs(rows, q, group=group, setting=setting))
            for q in QUANTITIES if select(rows, group=group, setting=setting)}


def table1_markdown(rows: Sequence[dict]) -> str:
    """Table I: per group and setting, means, medians, % saved [95 % CI], Wilcoxon p, success."""
    head = ("| group | setting | n | quantity | mean geo | mean local | median geo | median local "
            "| saved % (mean) [95 % CI] | paper saved % | Wilcoxon p |\n"
            "|---|---|---|---|---|---|---|---|---|---|---|")
    lines, ok = [head], []
    for group in PAPER_TABLE1:
        for setting in ("paper", "ours"):
            st = table1_stats(rows, group, setting)
            if not st:
                continue
            for q, label in QUANTITIES.items():
                s = st[q]
                paper = PAPER_TABLE1[group].get(q)
                digits = 2 if q == "seconds" else 1
                lines.append(f"| {group} | {setting} | {s.n} | {label} | "
                             f"{_f(s.mean_geometric, digits)} | {_f(s.mean_local, digits)} | "
                             f"{_f(s.median_geometric, digits)} | {_f(s.median_local, digits)} | "
                             f"{_f(s.percent_saved_mean)} {_ci(s.ci_percent_saved)} | "
                             f"{_f(paper) if paper is not None else '–'} | {_p(s.wilcoxon_p)} |")
            cell = select(rows, group=group, setting=setting)
            ok.append(f"| {group} | {setting} | {_rate(select(cell, method='geometric'))} | "
                      f"{_rate(select(cell, method='local'))} | "
                      f"{_f(np.median([r['error'] for r in select(cell, method='geometric')]), 3)}"
                      f" | {_f(np.median([r['error'] for r in select(cell, method='local')]), 3)}"
                      f" |")
    success = ("| group | setting | success geo [95 % CI] | success local | median error geo (mm)"
               " | median error local (mm) |\n|---|---|---|---|---|---|")
    return "\n".join(lines) + "\n\n" + "\n".join([success, *ok])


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
    for group, label in (("SL2", "SL(2), θ near 0 ≡ 2π"), ("SE3", "SE(3), pitch near ±90°")):
        cell = select(rows, group=group)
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


def _both(rows: Sequence[dict]) -> int:
    """Trials in which both methods succeeded."""
    g, loc = pairs(rows, "success")
    return int(np.sum((g > 0) & (loc > 0)))


def sweep_markdown(rows: Sequence[dict]) -> str:
    """Per swept size: iterations saved (mean, 95 % CI), % saved, success of both methods."""
    head = ("| group | swept | size | n | iterations saved (local − geo) [95 % CI] | saved % "
            "[95 % CI] | Wilcoxon p | success geo | success local | both succeed |\n"
            "|---|---|---|---|---|---|---|---|---|---|")
    lines = [head]
    for group, kind in (("SE3", "rotation"), ("SL2", "rotation"), ("SL2", "stretch")):
        cell = select(rows, group=group, sweep=kind)
        for size in sorted({r["size"] for r in cell}):
            part = select(cell, size=size)
            s = stats.paired(*pairs(part, "nit"))
            lines.append(f"| {group} | {kind} | {size:g} | {s.n} | {_f(-s.mean_difference)} "
                         f"{_ci((-s.ci_mean_difference[1], -s.ci_mean_difference[0]))} | "
                         f"{_f(s.percent_saved_mean)} {_ci(s.ci_percent_saved)} | "
                         f"{_p(s.wilcoxon_p)} | {_rate(select(part, method='geometric'))} | "
                         f"{_rate(select(part, method='local'))} | {_both(part)} |")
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
