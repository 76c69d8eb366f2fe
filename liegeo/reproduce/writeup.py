"""``docs/REPRODUCTION.md``, generated from a run folder's CSVs and figures — never typed by hand.

``python -m liegeo.reproduce.writeup RUN_DIR [--doc docs/REPRODUCTION.md]
[--figures docs/figures/reproduction]`` copies the run's PNGs next to the
document and writes it: the paper's numbers quoted beside ours, with the
confidence intervals per image and pooled over images, a verdict per claim
computed from those intervals (:mod:`~liegeo.reproduce.verdicts`) in the words of
``phrases.toml``, and which experiments finished with how many trials.
"""

from __future__ import annotations

import argparse
import pathlib
import shutil
import sys

from liegeo.reproduce import report, stats, verdicts
from liegeo.reproduce.phrases import say
from liegeo.reproduce.results import read_rows, select
from liegeo.reproduce.summary import SECTIONS, finished, trials_of

#: The figures of the run, with their captions.
FIGURES = {"table1_images": "Table I per image (circles; filled: resolved) and pooled over the "
                            "images (diamonds, hierarchical bootstrap); dotted: the paper",
           "fig1": "Fig. 1 — exp/log round trips along 2000 lines in Iwasawa coordinates",
           "fig2": "Fig. 2 — SL(2) on the CT slice (ct_head): MI per iteration",
           "fig4": "Fig. 4 — SE(3) on the MRI crop (mri_t1_crop): MI per iteration",
           "fig5": "Fig. 5 — SL(3) on the MRI crop (mri_t1_crop): MI per iteration",
           "fig3": "Fig. 3 and gimbal lock — iterations near a chart singularity, and the "
                   "gimbal-lock errors",
           "sweep": "Sweep — iterations saved against the size of the misalignment"}


def table1_verdicts(rows: list[dict]) -> list[str]:
    """One bullet per (group, setting): pooled and per-image iterations, then the time."""
    from liegeo.reproduce.discussion import cell_bullet, verdict_words

    out = [cell_bullet(v) for v in verdicts.table1_verdicts(rows, "nit")]
    for v in verdicts.table1_verdicts(rows, "seconds"):
        lo, hi = v.pooled.ci_percent_saved
        out.append(say("table1.time_cell", group=v.group, setting=v.setting,
                       saved=v.pooled.percent_saved_mean, lo=lo, hi=hi, paper=v.paper,
                       verdict=verdict_words(v)))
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


def _setup(done: dict[str, list[dict]]) -> str:
    from liegeo.registration import (
        COARSE_BINS,
        DEFAULT_HISTOGRAM,
        DEFAULT_SAMPLES,
        DEFAULT_STEP,
        FINEST_BINS,
        XTOL_MM,
    )
    from liegeo.reproduce import draws, trials

    used = {}
    for rows in done.values():
        for r in rows:
            if "image" in r and "group" in r:
                used.setdefault(r["image"], set()).add(r["group"])
    images = "; ".join(f"`{name}` ({', '.join(sorted(groups))})"
                       for name, groups in used.items()) or "none"
    return "\n".join([
        say("conditions.images", images=images, success_voxels=trials.SUCCESS_VOXELS),
        say("conditions.transforms", rotation=draws.ROTATION_DEG,
            translation=draws.TRANSLATION_MM, sl2_angle=draws.SL2_ANGLE_DEG,
            stretch=draws.STRETCH),
        say("conditions.stopping", xtol=XTOL_MM, step=DEFAULT_STEP, samples2=DEFAULT_SAMPLES[2],
            samples3=DEFAULT_SAMPLES[3]),
        say("conditions.settings", histogram=DEFAULT_HISTOGRAM, coarse_bins=COARSE_BINS,
            finest2=FINEST_BINS[2], finest3=FINEST_BINS[3], long_xtol=trials.LONG_XTOL_MM,
            long_reason=trials.LONG_REASON),
        say("conditions.statistics", n_boot=stats.N_BOOTSTRAP)])


def _figure(name: str, figures: pathlib.Path, doc: pathlib.Path) -> str:
    path = figures / f"{name}.png"
    if not path.exists():
        return f"*({FIGURES[name]}: not drawn in this run.)*\n"
    rel = path.resolve().relative_to(doc.resolve().parent)
    return f"![{FIGURES[name]}]({rel.as_posix()})\n\n*{FIGURES[name]}.*\n"


def _representative(done: dict[str, list[dict]]) -> list[str]:
    from liegeo.reproduce.figures import PAPER_ITERATIONS, first_image, representative_trial

    rows = done.get("table1", [])
    out = []
    for group, fig in (("SL2", "Fig. 2"), ("SE3", "Fig. 4"), ("SL3", "Fig. 5")):
        part = first_image(select(rows, group=group, setting="paper"))
        if not part:
            continue
        k = representative_trial(part)
        nit = {r["method"]: r["nit"] for r in select(part, trial=k)}
        out.append(f"- {fig} ({group}): {PAPER_ITERATIONS[group]}; ours, representative trial "
                   f"{k} on {part[0]['image']}: geometric {nit['geometric']}, "
                   f"local {nit['local']} iterations.")
    return out


def document(run: pathlib.Path, doc: pathlib.Path, figures: pathlib.Path) -> str:
    """The text of REPRODUCTION.md for the run folder ``run``."""
    from liegeo.reproduce.discussion import discussion

    done = finished(run)
    if (run / "long_search.csv").exists():
        done["long_search"] = read_rows(run / "long_search.csv")
    parts = [say("doc.title") + "\n", say("doc.generated") + "\n", say("doc.claim") + "\n",
             "## What ran\n", _status(done, run) + "\n",
             "## Conditions\n", _setup(done) + "\n",
             "## Verdicts and why\n", discussion(done) + "\n"]
    if "table1" in done:
        parts += ["## Table I\n", "Paper (its Table I, averages over 50 trials): time saved "
                  "4.5 % (SE(3)), 16.4 % (SL(2)), 19.6 % (SL(3)); iterations saved 8.6 %, 16.9 %, "
                  "14.1 %. Ours, pooled over the images (hierarchical bootstrap), then per "
                  "image:\n", report.table1_markdown(done["table1"]) + "\n",
                  "\n".join(table1_verdicts(done["table1"])) + "\n",
                  _figure("table1_images", figures, doc),
                  "## Figs. 2, 4, 5 — convergence\n", "\n".join(_representative(done)) + "\n"]
        parts += [_figure(n, figures, doc) for n in ("fig2", "fig4", "fig5")]
    if "singularities" in done:
        parts += ["## Fig. 3 and gimbal lock\n",
                  report.singularities_markdown(done["singularities"]) + "\n",
                  _figure("fig3", figures, doc)]
    if "sweep" in done:
        parts += ["## Sweep — when does geometry pay?\n", report.sweep_markdown(done["sweep"])
                  + "\n", _figure("sweep", figures, doc)]
    if "why" in done:
        parts += [f"## {say('why.title')}\n", report.why_markdown(done["why"]) + "\n"]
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
