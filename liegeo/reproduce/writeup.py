"""``docs/REPRODUCTION.md``, generated from a run folder's CSVs and figures — never typed by hand.

``python -m liegeo.reproduce.writeup RUN_DIR [--doc docs/REPRODUCTION.md]
[--figures docs/figures/reproduction]`` copies the run's PNGs next to the
document and writes it: the paper's numbers quoted beside ours, with the
confidence intervals, a verdict per claim computed from those intervals, and
which experiments finished with how many trials.
"""

from __future__ import annotations

import argparse
import math
import pathlib
import shutil
import sys

import numpy as np

from liegeo.reproduce import report, stats
from liegeo.reproduce.results import pair_by_trial, select
from liegeo.reproduce.summary import SECTIONS, finished, trials_of

#: The figures of the run, with their captions.
FIGURES = {"fig1": "Fig. 1 — exp/log round trips along 2000 lines in Iwasawa coordinates",
           "fig2": "Fig. 2 — SL(2) on the CT slice: MI per iteration",
           "fig4": "Fig. 4 — SE(3) on the MRI crop: MI per iteration",
           "fig5": "Fig. 5 — SL(3) on the MRI crop: MI per iteration",
           "fig3": "Fig. 3 and gimbal lock — iterations near a chart singularity",
           "sweep": "Sweep — iterations saved against the size of the misalignment"}


def verdict(paired, paper: float | None = None) -> str:
    """Words for a :class:`~liegeo.reproduce.stats.Paired` "percent saved": resolved above 0,
    below 0 (interval excludes 0 and Wilcoxon p < 0.05), or not resolved."""
    from liegeo.reproduce.discussion import _sign

    lo, hi = paired.ci_percent_saved
    if math.isnan(lo):
        return "not measurable"
    inside = paper is not None and lo <= paper <= hi
    sign = _sign(paired)
    if sign > 0:
        return "geometric saves" + ("" if paper is None else (
            ", as the paper" if inside else f"; the paper's {paper} % is outside the interval"))
    if sign < 0:
        return "**geometric costs more**" + (
            f", against the paper's {paper} % saving" if paper is not None else "")
    return "no difference resolved" + (
        "" if paper is None else f"; the paper's {paper} % is "
        + ("inside" if inside else "outside") + " the interval")


def table1_verdicts(rows: list[dict]) -> list[str]:
    """One bullet per (group, setting): iterations and time against the paper's Table I."""
    out = []
    for group, paper in report.PAPER_TABLE1.items():
        for setting in ("paper", "ours"):
            st = report.table1_stats(rows, group, setting)
            if not st:
                continue
            it, sec = st["nit"], st["seconds"]
            out.append(
                f"- **{group}, {setting} setting** (n = {it.n}): iterations saved "
                f"{report.saved_with_ci(it)} (paper {paper['nit']} %) — "
                f"{verdict(it, paper['nit'])} (p = {report._p(it.wilcoxon_p)}); time saved "
                f"{report.saved_with_ci(sec)} (paper {paper['seconds']} %) — "
                f"{verdict(sec, paper['seconds'])} (p = {report._p(sec.wilcoxon_p)}).")
    return out


def seam_verdicts(rows: list[dict]) -> list[str]:
    """Bullets for Fig. 3 (θ seam, split by the sign of the true θ) and gimbal lock."""
    out = []
    seam = select(rows, group="SL2")
    for sign, label in ((-1, "θ < 0 (across the seam from the start θ = 0)"),
                        (1, "θ > 0 (same side)")):
        part = [r for r in seam if np.sign(r["truth_angle_deg"]) == sign]
        if not part:
            continue
        geo = select(part, method="geometric")
        for dom in ("unbounded", "one-period"):
            loc = select(part, method="local", domain=dom)
            g, lo = pair_by_trial(geo, loc, "nit")
            gs, ls = pair_by_trial(geo, loc, "success")
            if len(g) == 0:
                continue
            out.append(f"- SL(2), {label}, local chart {dom}: n = {len(g)}, mean iterations "
                       f"geometric {g.mean():.1f} vs local {lo.mean():.1f}; success "
                       f"{100 * gs.mean():.0f} % vs {100 * ls.mean():.0f} %.")
    gimbal = select(rows, group="SE3")
    if gimbal:
        s = stats.paired(*pair_by_trial(select(gimbal, method="geometric"),
                                        select(gimbal, method="local"), "nit"))
        out.append(f"- SE(3) at pitch ≈ ±90° (n = {s.n}): mean iterations geometric "
                   f"{s.mean_geometric:.1f} vs local {s.mean_local:.1f}, saved "
                   f"{report.saved_with_ci(s)} — {verdict(s)} "
                   f"(Wilcoxon p = {report._p(s.wilcoxon_p)}).")
    return out


def sweep_verdicts(rows: list[dict]) -> list[str]:
    """One bullet per swept quantity: the sizes where the saving's interval excludes 0."""
    out = []
    for group, kind in (("SE3", "rotation"), ("SL2", "rotation"), ("SL2", "stretch")):
        cell = select(rows, group=group, sweep=kind)
        if not cell:
            continue
        words = []
        for size in sorted({r["size"] for r in cell}):
            g, loc = pair_by_trial(select(cell, size=size, method="geometric"),
                                   select(cell, size=size, method="local"), "nit")
            s = stats.paired(g, loc)
            words.append(f"{size:g}: {report.saved_with_ci(s, '+.0f')}")
        out.append(f"- {group}, {kind} (iterations saved, % [95 % CI]): " + "; ".join(words)
                   + ".")
    return out


def _status(done: dict[str, list[dict]], run: pathlib.Path) -> str:
    lines = []
    for name, title, _ in SECTIONS:
        state = (f"finished — {trials_of(done[name])}" if name in done
                 else "**not finished in this run** (no CSV)")
        lines.append(f"- `{name}` ({title.split(' — ')[0]}): {state}")
    pngs = sorted(p.stem for p in run.glob("*.png"))
    lines.append(f"- figures drawn: {', '.join(pngs) if pngs else 'none'}")
    return "\n".join(lines)


def _setup() -> str:
    from liegeo.registration import (
        COARSE_BINS,
        DEFAULT_HISTOGRAM,
        DEFAULT_SAMPLES,
        DEFAULT_STEP,
        FINEST_BINS,
        XTOL_MM,
    )
    from liegeo.reproduce import draws, experiments, trials

    return (
        "- Images: the 201×201 CT slice (0.862 mm pixels; SL(2)) and the 128×128×70 crop of "
        "the MNI T1 template (1 mm; SE(3), SL(3)) — the paper's sizes. Each trial moves the "
        "image by a known transform (`liegeo.make_case`) and registers it back; `error` is the "
        "mean displacement error over the head voxels (`registration_errors`, mm); a run "
        f"*succeeds* below {trials.SUCCESS_VOXELS} voxel.\n"
        f"- Transforms (`liegeo/reproduce/draws.py`): SE(3) rotation {draws.ROTATION_DEG}° "
        f"about a random axis and translation {draws.TRANSLATION_MM} mm; SL(2) θ "
        f"{draws.SL2_ANGLE_DEG}° (away from the θ ≡ 0 seam) with stretch and shear of magnitude "
        f"{draws.STRETCH}; SL(3) a rotation {draws.ROTATION_DEG}° times expm of a traceless "
        f"upper-triangular matrix with entries of magnitude {draws.STRETCH}. Away from chart "
        "singularities, as the paper's Table I trials.\n"
        "- Both methods of a trial start from the same point (the identity, or the stated "
        f"start), with the same steps ({DEFAULT_STEP} in search units), stopping rule "
        f"(simplex diameter below {XTOL_MM} mm-equivalent), iteration cap (200·dim per run), "
        f"voxel sample ({DEFAULT_SAMPLES[2]} pixels in 2-D, {DEFAULT_SAMPLES[3]} voxels in 3-D, "
        "the same sample for both) and objective (−MI; register's wrong-optimum "
        "check off). Only the method differs: "
        "`liegeo.register(..., method=\"geometric\")` or `method=\"local\"` (the classical "
        "Nelder–Mead on Euler z-y-x angles + translation, or Iwasawa coordinates).\n"
        "- Settings: **paper** — one resolution level, cubic B-spline interpolation (the "
        "paper's cubic kernel), MI from the normalised joint histogram (the paper's "
        "estimator, `histogram=\"plain\"`), 32 bins, its stopping rule max_i d(x_1, x_i) < ε "
        "(its ε is not in the text; we use register's); **ours** — register's default pyramid "
        f"(levels 2, 1), its default MI estimator (`histogram=\"{DEFAULT_HISTOGRAM}\"`, a cubic "
        f"B-spline Parzen window; docs/MATH.md §4), bins ({COARSE_BINS} on the coarse level, "
        f"{FINEST_BINS[2]} / {FINEST_BINS[3]} at the finest in 2-D / 3-D) and finest-level "
        "samples drawn from the steeper half of the fixed image's foreground "
        "(`finest_samples=\"edges\"`, liegeo.registration.sampling; the paper setting draws "
        "them from every voxel).\n"
        f"- Singularities and the sweep use the paper setting. The sweep runs "
        f"{experiments.SWEEP_TRIAL_FRACTION:.0%} of the trials per size.\n"
        "- Statistics: per trial the paired difference geometric − local; means and medians; "
        "\"saved %\" = 100·(mean local − mean geometric)/mean local, the paper's sense; 95 % "
        f"**percentile bootstrap** intervals ({stats.N_BOOTSTRAP} resamples of the trials, "
        "pairs kept together, seeded); two-sided Wilcoxon signed-rank tests "
        "(`scipy.stats.wilcoxon`); Wilson intervals for success rates. `seconds` is wall-clock "
        "time of each registration, measured while two trials ran at once on a shared 2-core "
        "machine: it is noisier than the counts.")


def _figure(name: str, figures: pathlib.Path, doc: pathlib.Path) -> str:
    path = figures / f"{name}.png"
    if not path.exists():
        return f"*({FIGURES[name]}: not drawn in this run.)*\n"
    rel = path.resolve().relative_to(doc.resolve().parent)
    return f"![{FIGURES[name]}]({rel.as_posix()})\n\n*{FIGURES[name]}.*\n"


def _representative(done: dict[str, list[dict]]) -> list[str]:
    from liegeo.reproduce.figures import PAPER_ITERATIONS, representative_trial

    rows = done.get("table1", [])
    out = []
    for group, fig in (("SL2", "Fig. 2"), ("SE3", "Fig. 4"), ("SL3", "Fig. 5")):
        part = select(rows, group=group, setting="paper")
        if not part:
            continue
        k = representative_trial(part)
        nit = {r["method"]: r["nit"] for r in select(part, trial=k)}
        out.append(f"- {fig} ({group}): {PAPER_ITERATIONS[group]}; ours, representative trial "
                   f"{k}: geometric {nit['geometric']}, local {nit['local']} iterations.")
    return out


def document(run: pathlib.Path, doc: pathlib.Path, figures: pathlib.Path) -> str:
    """The text of REPRODUCTION.md for the run folder ``run``."""
    from liegeo.reproduce.discussion import discussion

    done = finished(run)
    parts = [
        "# Reproducing Section IV of Lee, Choi, Kim & Park (2007) on MI registration\n",
        "*Generated by `python -m liegeo.reproduce.writeup` from the CSVs of "
        "`python -m liegeo reproduce all`; regenerate rather than edit.*\n",
        "The paper's claim (Section IV, Table I, Figs. 2–5): on real CT and MRI, geometric "
        "Nelder–Mead is **4.5 / 16.4 / 19.6 % faster** in time and needs **8.6 / 16.9 / 14.1 % "
        "fewer iterations** than the same algorithm on local coordinates, on SE(3) / SL(2) / "
        "SL(3) (\"more than 50 simulations\", away from singularities); single runs converge "
        "faster (Fig. 2: 256 vs 305 iterations; Fig. 4: 70 vs 78); near the angle seam of SL(2) "
        "the local method needs 130 iterations, \"86 % slower\" (Fig. 3). Below: the same "
        "experiments here, with the evidence.\n",
        "## What ran\n", _status(done, run) + "\n",
        "## Conditions\n", _setup() + "\n",
        "## Verdicts and why\n", discussion(done) + "\n"]
    if "table1" in done:
        parts += ["## Table I\n", "Paper (its Table I, averages over 50 trials): time saved "
                  "4.5 % (SE(3)), 16.4 % (SL(2)), 19.6 % (SL(3)); iterations saved 8.6 %, 16.9 %, "
                  "14.1 %. Ours:\n", report.table1_markdown(done["table1"]) + "\n",
                  "\n".join(table1_verdicts(done["table1"])) + "\n",
                  "## Figs. 2, 4, 5 — convergence\n", "\n".join(_representative(done)) + "\n"]
        parts += [_figure(n, figures, doc) for n in ("fig2", "fig4", "fig5")]
    if "singularities" in done:
        parts += ["## Fig. 3 and gimbal lock\n",
                  report.singularities_markdown(done["singularities"]) + "\n",
                  "\n".join(seam_verdicts(done["singularities"])) + "\n",
                  _figure("fig3", figures, doc)]
    if "sweep" in done:
        parts += ["## Sweep — when does geometry pay?\n", report.sweep_markdown(done["sweep"])
                  + "\n", "\n".join(sweep_verdicts(done["sweep"])) + "\n",
                  _figure("sweep", figures, doc)]
    if "fig1" in done:
        parts += ["## Fig. 1 — injectivity\n", "Paper: errors near machine precision out to "
                  "1.5 in Iwasawa coordinates (SL(2)). Ours:\n",
                  report.injectivity_markdown(done["fig1"]) + "\n", _figure("fig1", figures, doc)]
    return "\n".join(parts)


def write_reproduction(run: str | pathlib.Path, doc: str | pathlib.Path = "docs/REPRODUCTION.md",
                       figures: str | pathlib.Path = "docs/figures/reproduction") -> pathlib.Path:
    """Copy the run's PNGs to ``figures`` and write ``doc`` from its CSVs; return ``doc``."""
    run, doc, figures = pathlib.Path(run), pathlib.Path(doc), pathlib.Path(figures)
    figures.mkdir(parents=True, exist_ok=True)
    for png in run.glob("*.png"):
        shutil.copyfile(png, figures / png.name)
    doc.parent.mkdir(parents=True, exist_ok=True)
    doc.write_text(document(run, doc, figures))
    return doc


def main(argv: list[str] | None = None) -> int:
    """Command line of :func:`write_reproduction`."""
    p = argparse.ArgumentParser(prog="python -m liegeo.reproduce.writeup",
                                description=__doc__.split("\n\n")[0])
    p.add_argument("run", type=pathlib.Path, help="folder written by `liegeo reproduce`")
    p.add_argument("--doc", type=pathlib.Path, default=pathlib.Path("docs/REPRODUCTION.md"))
    p.add_argument("--figures", type=pathlib.Path,
                   default=pathlib.Path("docs/figures/reproduction"))
    args = p.parse_args(argv)
    if not args.run.is_dir():
        print(f"writeup: {args.run} is not a folder", file=sys.stderr)
        return 2
    print(write_reproduction(args.run, args.doc, args.figures))
    return 0


if __name__ == "__main__":
    sys.exit(main())
