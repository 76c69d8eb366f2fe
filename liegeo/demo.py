"""The headless main job: ``python -m liegeo demo`` (``make demo``).

Runs the paper's pipeline — rigid first, then SL(n) from the identity on the
rigidly aligned image — on real images moved by known transforms (exact
ground truth, since no real CT and MRI of one patient is available offline):

1. the 201×201 head CT slice: SE(2) → SL(2), from 10°, 8 mm and a stretch/shear;
2. the MRI volume (the paper-sized 128×128×70 crop of the MNI T1):
   SE(3) → SL(3), from 5°, 5 mm and a stretch/shear;

each with the geometric Nelder–Mead and with the paper's baseline (the
classical algorithm on local coordinates), same start and tolerances. It
prints a table (iterations, evaluations, seconds, error against the truth)
and writes before/after overlays and convergence plots to ``demo-output/``.
``LIEGEO_FAST=1`` runs the same steps on smaller problems (2 mm volume, fewer
samples and passes) for the tests.
"""

from __future__ import annotations

import argparse
import os
import pathlib
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from liegeo import data
from liegeo._notebook_env import fast_mode
from liegeo.cases import (
    HEAD_THRESHOLD,
    make_case,
    registration_errors,
    true_transform_2d,
    true_transform_3d,
)
from liegeo.image import Image
from liegeo.registration import register


@dataclass
class Case:
    """One demo problem: images, the true fixed→moving matrix, registration options."""

    name: str
    modality: str
    fixed: Image
    moving: Image
    truth: NDArray
    options: dict


def cases(fast: bool) -> list[Case]:
    """The two demo problems (smaller under ``fast``)."""
    ct = data.ct_head()
    x2 = np.array([[0.04, 0.05], [0.01, -0.04]])                       # traceless
    f2, m2, t2 = make_case(ct, true_transform_2d(10.0, 8.0, x2))
    volume = data.mri_t1("volume", 2) if fast else data.mri_t1("crop", 1)
    x3 = np.array([[0.03, 0.04, 0.0], [0.0, -0.02, 0.03], [0.01, 0.0, -0.01]])
    f3, m3, t3 = make_case(volume, true_transform_3d(5.0, 5.0, x3))
    opts2 = dict(levels=(4, 2), rounds=2, maxiter=40) if fast else {}
    opts3 = dict(sampling=4096, levels=(2,), rounds=1, maxiter=40) if fast else \
        dict(sampling=2 ** 15)
    return [Case("CT slice SE(2)→SL(2)", "CT", f2, m2, t2, opts2),
            Case("MRI volume SE(3)→SL(3)", "MRI", f3, m3, t3, opts3)]


def format_table(rows: list[dict]) -> str:
    """The demo's results as a fixed-width text table."""
    head = (f"{'case':<24} {'method':<10} {'iter':>5} {'evals':>6} {'seconds':>8} "
            f"{'mean err mm':>11} {'max err mm':>10} {'angle deg':>9} {'transl mm':>9}")
    lines = [head, "-" * len(head)]
    for r in rows:
        lines.append(f"{r['case']:<24} {r['method']:<10} {r['nit']:>5} {r['nfev']:>6} "
                     f"{r['seconds']:>8.2f} {r['mean_mm']:>11.4f} {r['max_mm']:>10.4f} "
                     f"{r['angle_deg']:>9.4f} {r['translation_mm']:>9.4f}")
    return "\n".join(lines)


def _warm_up(case: Case) -> None:
    """A few iterations of each method on the case, untimed: the first calls in a process
    load numba's compiled kernels (0.2–0.4 s), which would otherwise be charged to
    whichever method runs first."""
    for method in ("geometric", "local"):
        register(case.fixed, case.moving, "rigid+SL", method=method, progress=False,
                 **{**case.options, "maxiter": 3, "rounds": 1, "check_optimum": False})


def run(out_dir: str | os.PathLike = "demo-output", fast: bool | None = None,
        progress: bool = True) -> list[dict]:
    """Run the demo, print the table, write the figures; return the table rows.

    Parameters
    ----------
    out_dir : path
        Folder for ``table.txt`` and the PNG figures (created if missing).
    fast : bool, optional
        Small problems; default from ``LIEGEO_FAST``.
    progress : bool
        Show the registrations' progress bars.
    """
    from liegeo.viz import plot_convergence, plot_overlays

    fast = fast_mode() if fast is None else fast
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for k, case in enumerate(cases(fast), start=1):
        results = {}
        _warm_up(case)
        for method in ("geometric", "local"):
            res = register(case.fixed, case.moving, "rigid+SL", method=method,
                           progress=progress, **case.options)
            results[method] = res
            rows.append({"case": case.name, "method": method, "nit": res.nit, "nfev": res.nfev,
                         "seconds": res.seconds,
                         **registration_errors(res.matrix, case.truth, case.fixed,
                                  HEAD_THRESHOLD[case.modality])})
        fig = plot_overlays(case.fixed, case.moving, results["geometric"].matrix)
        fig.suptitle(f"{case.name}: before and after (geometric Nelder–Mead)")
        fig.savefig(out / f"case{k}_overlay.png", dpi=80)
        fig = plot_convergence(results, negate=True, ylabel="mutual information (nats)")
        fig.suptitle(f"{case.name}: solid = geometric, dashed = local coordinates "
                     "(MI jumps where a finer level or the next stage starts)")
        fig.savefig(out / f"case{k}_convergence.png", dpi=90)
    table = format_table(rows)
    print(table)
    (out / "table.txt").write_text(table + "\n")
    return rows


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``demo`` subcommand to an ``argparse`` subparsers object."""
    demo = subparsers.add_parser(
        "demo", help="run the headless registration demo",
        description="Run the paper's pipeline (rigid, then SL) with both Nelder-Mead methods on "
                    "a real CT slice and an MRI volume moved by known transforms; print a table "
                    "of errors against the truth and write overlays and convergence plots.")
    demo.add_argument("--out", default="demo-output", help="output folder (default demo-output)")
    demo.add_argument("--fast", action="store_true", default=None,
                      help="small problems (also LIEGEO_FAST=1)")
    demo.add_argument("--quiet", action="store_true", help="no progress bars")
    return demo


def main(args: argparse.Namespace | list[str] | None = None) -> int:
    """Command line: ``python -m liegeo demo [--out DIR] [--fast] [--quiet]``.

    ``args`` is what :func:`add_parser`'s parser produced, or (the older entry
    point) an argument list such as ``["demo", "--fast"]``.
    """
    if args is None or isinstance(args, list):
        parser = argparse.ArgumentParser(prog="python -m liegeo")
        add_parser(parser.add_subparsers(dest="command", required=True))
        args = parser.parse_args(args)
    run(args.out, fast=args.fast, progress=not args.quiet)
    return 0
