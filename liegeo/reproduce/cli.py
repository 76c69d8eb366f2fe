"""``python -m liegeo reproduce {table1,fig1,…,all}``: run the paper's experiments, write CSVs,
figures and ``summary.md`` under ``--out``.

The subcommand interface of ``liegeo.__main__``: :func:`add_parser` adds the
``reproduce`` subparser, :func:`main` runs it and returns the exit status.
"""

from __future__ import annotations

import argparse
import pathlib
import sys
import time

from liegeo.reproduce import experiments as ex
from liegeo.reproduce import figures
from liegeo.reproduce.results import read_curves, read_rows, select

#: The experiments, in the order ``all`` runs them ("singularities" draws Fig. 3).
EXPERIMENTS = ("table1", "fig2", "fig4", "fig5", "fig1", "singularities", "sweep")

#: What the command accepts: each experiment, "fig3" (= singularities), "all".
CHOICES = ("table1", "fig1", "fig2", "fig3", "fig4", "fig5", "singularities", "sweep", "all")

#: Each convergence figure's group.
FIGURE_GROUP = {"fig2": "SL2", "fig4": "SE3", "fig5": "SL3"}


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``reproduce`` subcommand to an ``argparse`` subparsers object."""
    p = subparsers.add_parser(
        "reproduce", help="reproduce the paper's Section IV (Table I, Figs. 1-5) with statistics",
        description=__doc__.split("\n\n")[0])
    p.add_argument("experiment", choices=CHOICES,
                   help="what to run ('all': every experiment, then summary.md)")
    p.add_argument("--trials", type=int, default=50, help="trials per group (default 50)")
    p.add_argument("--jobs", type=int, default=1, help="parallel worker processes (default 1)")
    p.add_argument("--backend", choices=("loky", "dask"), default="loky",
                   help="joblib's loky processes (default) or a Dask cluster")
    p.add_argument("--scheduler", default=None,
                   help="address of an existing Dask scheduler, e.g. tcp://host:8786 "
                        "(default with --backend dask: a LocalCluster of --jobs workers)")
    p.add_argument("--fast", action="store_true", help="small images and sweeps (tests)")
    p.add_argument("--seed", type=int, default=0, help="seed of every draw (default 0)")
    p.add_argument("--out", type=pathlib.Path, default=pathlib.Path("reproduce-output"),
                   help="output folder (default reproduce-output/)")
    return p


def _convergence(opts: ex.RunOptions, name: str, table1_rows: list[dict] | None) -> None:
    group = FIGURE_GROUP[name]
    if table1_rows is None:                   # alone: run the group's Table I trials
        ex.table1(opts, groups=(group,), settings=("paper",), name=name)
        source = name
    else:
        source = "table1"
    rows = select(read_rows(opts.out / f"{source}.csv"), group=group, setting="paper")
    figures.convergence(rows, read_curves(opts.out / f"{source}_mi.npz", rows), group,
                        opts.out / f"{name}.png")


def run(name: str, opts: ex.RunOptions, done: set[str]) -> None:
    """Run one experiment (reusing what ``done`` already produced in ``opts.out``)."""
    if name == "table1":
        ex.table1(opts)
    elif name in FIGURE_GROUP:
        _convergence(opts, name, [] if "table1" in done else None)
    elif name == "fig1":
        figures.injectivity(ex.injectivity(opts), opts.out / "fig1.png")
    elif name in ("singularities", "fig3"):
        if "singularities" not in done:
            ex.singularities(opts)
        rows = read_rows(opts.out / "singularities.csv")
        t1 = opts.out / "table1.csv"
        figures.singularities(rows, read_curves(opts.out / "singularities_mi.npz", rows),
                              opts.out / "fig3.png", read_rows(t1) if t1.exists() else ())
        done.add("singularities")
    elif name == "sweep":
        ex.sweep(opts)
        figures.sweep(read_rows(opts.out / "sweep.csv"), opts.out / "sweep.png")
    else:
        raise ValueError(f"unknown experiment {name!r}")
    done.add(name)


def main(args: argparse.Namespace) -> int:
    """Run ``args.experiment`` (or all of them) and write ``summary.md``; 0 on success."""
    from liegeo.reproduce.summary import write_summary

    if args.trials < 2:
        print("reproduce: --trials must be at least 2 (paired statistics)", file=sys.stderr)
        return 2
    opts = ex.RunOptions(trials=args.trials, jobs=args.jobs, backend=args.backend,
                         scheduler=args.scheduler, fast=args.fast, seed=args.seed, out=args.out)
    opts.out.mkdir(parents=True, exist_ok=True)
    names = EXPERIMENTS if args.experiment == "all" else (args.experiment,)
    done: set[str] = set()
    start = time.perf_counter()
    for name in names:
        t0 = time.perf_counter()
        run(name, opts, done)
        print(f"reproduce {name}: done in {time.perf_counter() - t0:.0f} s", file=sys.stderr,
              flush=True)
        write_summary(opts.out)               # after each experiment: a partial run is usable
    print(f"reproduce: wrote {opts.out}/ in {time.perf_counter() - start:.0f} s",
          file=sys.stderr)
    return 0


def standalone(argv: list[str] | None = None) -> int:
    """``python -m liegeo.reproduce ...`` without the ``liegeo`` command's other subcommands."""
    parser = argparse.ArgumentParser(prog="python -m liegeo")
    add_parser(parser.add_subparsers(dest="command", required=True))
    return main(parser.parse_args(argv))
