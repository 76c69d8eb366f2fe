"""``summary.md`` of a run folder: which experiments finished (how many trials), their tables."""

from __future__ import annotations

import pathlib

from liegeo.reproduce import report
from liegeo.reproduce.results import read_rows

#: The CSV of each section, its title and its table function.
SECTIONS = (
    ("table1", "Table I — iterations, evaluations and time, paired", report.table1_markdown),
    ("singularities", "Fig. 3 and gimbal lock — near a chart singularity",
     report.singularities_markdown),
    ("sweep", "Sweep — when does geometry pay?", report.sweep_markdown),
    ("why", "Why — the start simplex or the steps?", report.why_markdown),
    ("fig1", "Fig. 1 — injectivity of exp/log", report.injectivity_markdown),
)


def finished(out: pathlib.Path) -> dict[str, list[dict]]:
    """The rows of every experiment whose CSV exists in ``out``."""
    return {name: read_rows(out / f"{name}.csv") for name, _, _ in SECTIONS
            if (out / f"{name}.csv").exists()}


def trials_of(rows: list[dict]) -> str:
    """'n trials per group' (as run) of an experiment's rows."""
    if not rows or "method" not in rows[0]:
        return "no trials (not a registration study)"
    counts = {}
    for r in rows:
        counts.setdefault(r["group"], set()).add((r.get("sweep", ""), repr(r.get("size")),
                                                 r["trial"]))
    return ", ".join(f"{g}: {len(t)}" for g, t in counts.items()) + " trials"


def sections_markdown(done: dict[str, list[dict]], level: str = "##") -> str:
    """The tables of the finished experiments, each under a heading."""
    parts = []
    for name, title, table in SECTIONS:
        if name in done:
            parts.append(f"{level} {title}\n\n`{name}.csv`: {trials_of(done[name])}.\n\n"
                         f"{table(done[name])}\n")
    return "\n".join(parts)


def write_summary(out: str | pathlib.Path) -> pathlib.Path:
    """Write ``out/summary.md`` from the CSVs present there; return its path."""
    out = pathlib.Path(out)
    done = finished(out)
    missing = [name for name, _, _ in SECTIONS if name not in done]
    text = ("# Reproduction summary\n\n"
            "Percent saved = 100 · (mean local − mean geometric) / mean local (the paper's sense: "
            "positive when the geometric method needs less). Intervals are 95 % percentile-"
            "bootstrap intervals over paired trials (4000 resamples, seeded); p-values are "
            "two-sided Wilcoxon signed-rank tests; success intervals are Wilson intervals. "
            "`seconds` is measured wall-clock time (it varies run to run).\n\n"
            + (f"Not (yet) run here: {', '.join(missing)}.\n\n" if missing else "")
            + sections_markdown(done))
    path = out / "summary.md"
    path.write_text(text)
    return path
