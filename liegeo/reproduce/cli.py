"""``python -m liegeo reproduce {table1,fig1,…,all}``: run the paper's experiments, write CSVs,
figures and ``summary.md`` under ``--out``.

The subcommand interface of ``liegeo.__main__``: :func:`add_parser` adds the
``reproduce`` subparser, :func:`main` runs it and returns the exit status.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import sys
import time

from liegeo.reproduce import experiments as ex
from liegeo.reproduce.results import read_curves, read_rows, select

#: What the command accepts: each experiment, "fig3" (= singularities), "all".
CHOICES = ("table1", "fig1", "fig2", "fig3", "fig4", "fig5", "singularities", "sweep", "why",
           "long-search", "all")

#: Seconds between the figures and summary.md a run rewrites after its rounds of trials
#: (4-6 s each time in fast mode: statistics and figures; the CSVs are rewritten every
#: round): a long run stopped early has them, a short one writes them once, at its end.
PARTIAL_EVERY_S = 60

#: Each convergence figure's group.
FIGURE_GROUP = {"fig2": "SL2", "fig4": "SE3", "fig5": "SL3"}


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``reproduce`` subcommand to an ``argparse`` subparsers object."""
    p = subparsers.add_parser(
        "reproduce", help="reproduce the paper's Section IV (Table I, Figs. 1-5) with statistics",
        description="Run the paper's experiments (Section IV: Table I, Figs. 1-5, the chart "
                    "singularities and a sweep over the misalignment) as MI registrations with "
                    "known truth; write one CSV per experiment, the figures and summary.md "
                    "under --out.")
    p.add_argument("experiment", choices=CHOICES,
                   help="what to run ('all': every experiment, then summary.md)")
    p.add_argument("--trials", type=int, default=50, help="trials per group (default 50)")
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 1,
                   help=f"parallel worker processes (default: the {os.cpu_count()} cores)")
    p.add_argument("--backend", choices=("loky", "dask"), default="loky",
                   help="joblib's loky processes (default) or a Dask cluster")
    p.add_argument("--scheduler", default=None,
                   help="address of an existing Dask scheduler, e.g. tcp://host:8786 "
                        "(default with --backend dask: a LocalCluster of --jobs workers)")
    p.add_argument("--fast", action="store_true", help="small images and sweeps (tests)")
    p.add_argument("--seed", type=int, default=0, help="seed of every draw (default 0)")
    p.add_argument("--out", type=pathlib.Path, default=pathlib.Path("reproduce-output"),
                   help="output folder (default reproduce-output/)")
    p.add_argument("--image", action="append", type=pathlib.Path, default=[], metavar="PATH",
                   help="run on your own scan (anything liegeo.load reads; repeat for "
                        "several): 2-D images replace the 2-D groups' default images, "
                        "volumes the 3-D groups'; the image column carries the file's stem")
    p.add_argument("--groups", nargs="+", choices=ex.TABLE1_GROUPS, default=list(ex.TABLE1_GROUPS),
                   metavar="GROUP", help="Table I groups to run (default: SE3 SL2 SL3)")
    return p


def draw(name: str, opts: ex.RunOptions) -> None:
    """Draw the figures of a study from its files in ``opts.out`` (after any round)."""
    from liegeo.reproduce import figures  # matplotlib: not for the other subcommands

    out = opts.out
    if name == "table1":
        figures.per_image(read_rows(out / "table1.csv"), out / "table1_images.png")
    if name in ("table1", *FIGURE_GROUP):
        for fig, group in FIGURE_GROUP.items():
            source = "table1" if name == "table1" else name
            if name not in ("table1", fig):
                continue
            rows = figures.first_image(select(read_rows(out / f"{source}.csv"), group=group,
                                              setting="paper"))
            if rows:
                figures.convergence(rows, read_curves(out / f"{source}_mi.npz", rows), group,
                                    out / f"{fig}.png")
    elif name == "singularities":
        rows = read_rows(out / "singularities.csv")
        t1 = out / "table1.csv"
        figures.singularities(rows, read_curves(out / "singularities_mi.npz", rows),
                              out / "fig3.png", read_rows(t1) if t1.exists() else ())
    elif name == "sweep":
        figures.sweep(read_rows(out / "sweep.csv"), out / "sweep.png")


def studies(name: str, opts: ex.RunOptions) -> list[ex.Study]:
    """The studies an experiment name runs ("all": every registration study, interleaved)."""
    if name in FIGURE_GROUP:
        return [ex.table1_study(opts, groups=(FIGURE_GROUP[name],), settings=("paper",),
                                name=name)]
    by_name = {"table1": ex.table1_study, "singularities": ex.singularities_study,
               "fig3": ex.singularities_study, "sweep": ex.sweep_study, "why": ex.why_study}
    if name == "all":
        chosen = [ex.table1_study(opts), ex.singularities_study(opts), ex.sweep_study(opts),
                  ex.why_study(opts)]
    else:
        chosen = [by_name[name](opts)] if name in by_name else []
    return [s for s in chosen if s.specs]


def _check_images(paths: list[pathlib.Path]) -> str | None:
    """Why the ``--image`` files cannot be used (None: every one loads, 2-D or 3-D)."""
    from liegeo.io import load

    for path in paths:
        try:
            image = load(path)
        except (OSError, ValueError) as err:
            return f"--image {path}: {err}"
        if image.ndim not in (2, 3):
            return f"--image {path}: a {image.ndim}-D image; need a 2-D slice or a 3-D volume"
    return None


def _print_long_search(rows: list[dict]) -> None:
    """Median iterations and convergences per tolerance of the long-setting search."""
    import statistics

    for xtol in sorted({r["xtol_mm"] for r in rows}, reverse=True):
        part = [r for r in rows if r["xtol_mm"] == xtol]
        print(f"xtol {xtol:g} mm: median {statistics.median(r['nit'] for r in part):g} "
              f"iterations, {sum(r['converged'] for r in part)}/{len(part)} converged")


def main(args: argparse.Namespace) -> int:
    """Run ``args.experiment`` (or all of them) and write ``summary.md``; 0 on success."""
    from liegeo.reproduce.summary import write_summary

    if args.trials < 2:
        print("reproduce: --trials must be at least 2 (paired statistics)", file=sys.stderr)
        return 2
    problem = _check_images(args.image)
    if problem:
        print(f"reproduce: {problem}", file=sys.stderr)
        return 2
    opts = ex.RunOptions(trials=args.trials, jobs=args.jobs, backend=args.backend,
                         scheduler=args.scheduler, fast=args.fast, seed=args.seed, out=args.out,
                         groups=tuple(dict.fromkeys(args.groups)),
                         images=tuple(str(p) for p in args.image))
    opts.out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    if args.experiment in ("fig1", "all"):
        from liegeo.reproduce import figures

        figures.injectivity(ex.injectivity(opts), opts.out / "fig1.png")
        write_summary(opts.out)

    written = [time.perf_counter()]

    def write_results(names: list[str]) -> None:
        for name in names:
            draw(name, opts)
        write_summary(opts.out)
        written[0] = time.perf_counter()

    def after_round(names: list[str]) -> None:
        if time.perf_counter() - written[0] >= PARTIAL_EVERY_S:
            write_results(names)          # a long run stopped early is usable

    if args.experiment in ("long-search", "all") and "SL2" in opts.groups:
        _print_long_search(ex.long_search(opts))
    work = studies(args.experiment, opts)
    if work:
        results = ex.run_studies(work, opts, after_round=after_round)
        write_results([name for name, rows in results.items() if rows])
    print(f"reproduce {args.experiment}: wrote {opts.out}/ in "
          f"{time.perf_counter() - start:.0f} s", file=sys.stderr)
    return 0

