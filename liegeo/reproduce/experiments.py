"""The experiments of the paper's Section IV, each as specs → trials → CSV (+ MI curves).

Every study draws its trials' transforms in this process (seeded per trial,
:func:`~liegeo.reproduce.draws.trial_rng`) as a list of specs; :func:`run_studies`
runs several studies *interleaved*, in rounds of trials, and rewrites each
study's ``<out>/<name>.csv`` (and ``<name>_mi.npz``) after every round — so a
run stopped early leaves every study with its first trials complete, both
methods of a trial always together. Rows are kept in spec order, so the files
do not depend on the backend or the number of jobs.

* :func:`table1` — SE(3) and SL(3) on the MRI crop, SL(2) on the CT slice,
  both settings, both methods (Table I; its curves give Figs. 2, 4, 5).
* :func:`singularities` — SL(2) with θ at the 0 ≡ 2π seam (geometric; local as
  register has it; local with θ kept in [0, 2π), Fig. 3), SE(3) at gimbal lock.
* :func:`sweep` — iterations against the misalignment: rotation 5°→90°
  (SE(3), SL(2)), SL(2) stretch.
* :func:`injectivity` — Fig. 1 for SL(2) and SL(3) (no registration).
"""

from __future__ import annotations

import math
import pathlib
from dataclasses import dataclass

import numpy as np

from liegeo.reproduce import draws
from liegeo.reproduce.backends import pool
from liegeo.reproduce.results import write_curves, write_rows
from liegeo.reproduce.trials import SETTINGS, TrialSpec, flat, run_trial

#: Table I's groups, in the paper's order.
TABLE1_GROUPS = ("SE3", "SL2", "SL3")

#: Misalignment sizes of the sweep: rotation (degrees) and SL(2) stretch (log factor).
SWEEP_ROTATION_DEG = (5.0, 15.0, 30.0, 45.0, 60.0, 90.0)
SWEEP_STRETCH = (0.05, 0.1, 0.2, 0.3, 0.4)

#: The sweep runs this fraction of ``--trials`` per size (at least 2): 10 per size
#: at the default 50 keeps the whole sweep near the cost of Table I's SE(3).
SWEEP_TRIAL_FRACTION = 1 / 5

#: Setting of the singularity and sweep studies: the paper's (one level, so the
#: one-period chart of Fig. 3 applies, and no coarse level hides the chart).
STUDY_SETTING = "paper"

METHODS = ("geometric", "local")


@dataclass(frozen=True)
class RunOptions:
    """The command line's options (see :mod:`liegeo.reproduce.cli`)."""

    trials: int = 50
    jobs: int = 1
    backend: str = "loky"
    scheduler: str | None = None
    fast: bool = False
    seed: int = 0
    out: pathlib.Path = pathlib.Path("reproduce-output")


#: A run is split into this many rounds (at most one per trial): after each, every
#: study's CSV holds its finished trials.
ROUNDS = 16


@dataclass
class Study:
    """One experiment's specs: ``n_trials`` per cell, written to ``<name>.csv``."""

    name: str
    specs: list[TrialSpec]
    n_trials: int
    curves: bool = True


def _round_of(spec: TrialSpec, study: Study, rounds: int) -> int:
    return min(rounds - 1, spec.trial * rounds // study.n_trials)


def _write(study: Study, rows: dict[int, dict], opts: RunOptions) -> None:
    done = [rows[i] for i in sorted(rows)]
    write_rows(opts.out / f"{study.name}.csv", done)
    if study.curves:
        write_curves(opts.out / f"{study.name}_mi.npz", done)


def run_studies(studies: list[Study], opts: RunOptions, rounds: int = ROUNDS,
                after_round=None) -> dict[str, list[dict]]:
    """Run the studies interleaved in rounds of trials; rewrite their files after every round.

    Round ``r`` holds, of every study, the trials ``k`` with ``k·rounds // n_trials == r``
    (both methods and settings of a trial together). ``after_round(names)`` is called
    after each round with the names of the studies that have rows.

    Returns
    -------
    dict
        Study name → its rows, in spec order.
    """
    rounds = max(1, min(rounds, max(s.n_trials for s in studies)))
    results: dict[str, dict[int, dict]] = {s.name: {} for s in studies}
    with pool(opts.jobs, opts.backend, opts.scheduler) as run:
        for r in range(rounds):
            todo = [(s, i) for s in studies for i, spec in enumerate(s.specs)
                    if _round_of(spec, s, rounds) == r]
            if not todo:
                continue
            names = sorted({s.name for s, _ in todo})
            rows = run(run_trial, [s.specs[i] for s, i in todo],
                       desc=f"round {r + 1}/{rounds} ({', '.join(names)})")
            for (s, i), row in zip(todo, rows, strict=True):
                results[s.name][i] = row
            for s in studies:
                if s.name in names:
                    _write(s, results[s.name], opts)
            if after_round is not None:
                after_round([s.name for s in studies if results[s.name]])
    return {name: [rows[i] for i in sorted(rows)] for name, rows in results.items()}


def _sample_seed(opts: RunOptions, trial: int) -> int:
    """The voxel-sample seed of a trial (both methods share it)."""
    return (opts.seed * 100_003 + trial) % 2 ** 31


def table1_specs(opts: RunOptions, groups=TABLE1_GROUPS, settings=tuple(SETTINGS),
                 experiment: str = "table1") -> list[TrialSpec]:
    """Table I: per group ``opts.trials`` truths, each run in every setting by both methods."""
    specs = []
    for group in groups:
        for k in range(opts.trials):
            truth = draws.draw_table1(group, draws.trial_rng(opts.seed, "table1", group, k))
            for setting in settings:
                specs += [TrialSpec(experiment, group, setting, m, k, flat(truth),
                                    seed=_sample_seed(opts, k), fast=opts.fast) for m in METHODS]
    return specs


def table1_study(opts: RunOptions, groups=TABLE1_GROUPS, settings=tuple(SETTINGS),
                 name: str = "table1") -> Study:
    """Table I (or the part of it a figure needs) as a :class:`Study` named ``name``."""
    return Study(name, table1_specs(opts, groups, settings, name), opts.trials)


def table1(opts: RunOptions, groups=TABLE1_GROUPS, settings=tuple(SETTINGS),
           name: str = "table1") -> list[dict]:
    """Run Table I (or a part); write ``<name>.csv``, ``<name>_mi.npz``; return the rows."""
    return run_studies([table1_study(opts, groups, settings, name)], opts)[name]


def singularity_specs(opts: RunOptions) -> list[TrialSpec]:
    """SL(2) at the θ seam (three variants) and SE(3) at gimbal lock (two), ``opts.trials`` each."""
    specs = []
    for k in range(opts.trials):
        truth = draws.draw_sl2(draws.trial_rng(opts.seed, "seam", "SL2", k),
                               angle_deg=draws.SEAM_ANGLE_DEG, signed_angle=True)
        common = dict(experiment="singularities", group="SL2", setting=STUDY_SETTING, trial=k,
                      truth=flat(truth), seed=_sample_seed(opts, k), fast=opts.fast)
        specs += [TrialSpec(method=m, **common) for m in METHODS]
        specs.append(TrialSpec(method="local", domain="one-period", **common))
    for k in range(opts.trials):
        truth, start = draws.draw_gimbal(draws.trial_rng(opts.seed, "gimbal", "SE3", k))
        specs += [TrialSpec("singularities", "SE3", STUDY_SETTING, m, k, flat(truth),
                            init=flat(start), seed=_sample_seed(opts, k), fast=opts.fast)
                  for m in METHODS]
    return specs


def singularities_study(opts: RunOptions) -> Study:
    """The singularity study as a :class:`Study`."""
    return Study("singularities", singularity_specs(opts), opts.trials)


def singularities(opts: RunOptions) -> list[dict]:
    """Run the singularity study; write ``singularities.csv`` and its curves; return the rows."""
    return run_studies([singularities_study(opts)], opts)["singularities"]


def _sweep_truth(kind: str, group: str, size: float, rng: np.random.Generator) -> np.ndarray:
    if group == "SE3":
        return draws.draw_se3(rng, rotation_deg=(size, size))
    if kind == "rotation":
        return draws.draw_sl2(rng, angle_deg=(size, size))
    theta = rng.uniform(*draws.SL2_ANGLE_DEG)
    b = float(draws._signed(rng, draws.STRETCH))
    return draws.iwasawa_2d(math.radians(theta), size * rng.choice([-1.0, 1.0]), b)


def sweep_specs(opts: RunOptions) -> list[TrialSpec]:
    """Per (group, swept quantity, size): ``max(2, trials/5)`` truths, both methods."""
    n = sweep_trials(opts)
    rotation = SWEEP_ROTATION_DEG[::5] if opts.fast else SWEEP_ROTATION_DEG
    stretch = SWEEP_STRETCH[::4] if opts.fast else SWEEP_STRETCH
    plan = [("SE3", "rotation", rotation), ("SL2", "rotation", rotation),
            ("SL2", "stretch", stretch)]
    specs = []
    for group, kind, sizes in plan:
        for size in sizes:
            for k in range(n):
                rng = draws.trial_rng(opts.seed, f"sweep-{kind}-{size}", group, k)
                truth = _sweep_truth(kind, group, size, rng)
                specs += [TrialSpec("sweep", group, STUDY_SETTING, m, k, flat(truth),
                                    seed=_sample_seed(opts, k), fast=opts.fast, sweep=kind,
                                    size=float(size)) for m in METHODS]
    return specs


def sweep_trials(opts: RunOptions) -> int:
    """Trials per (group, swept quantity, size)."""
    return max(2, round(opts.trials * SWEEP_TRIAL_FRACTION))


def sweep_study(opts: RunOptions) -> Study:
    """The sweep as a :class:`Study` (no MI curves kept)."""
    return Study("sweep", sweep_specs(opts), sweep_trials(opts), curves=False)


def sweep(opts: RunOptions) -> list[dict]:
    """Run the sweep; write ``sweep.csv``; return the rows."""
    return run_studies([sweep_study(opts)], opts)["sweep"]


#: Fig. 1's lines per group (full run), the paper's 2000 (SL(3): 5 s on one core).
INJECTIVITY_LINES = {"SL2": 2000, "SL3": 2000}


def injectivity(opts: RunOptions) -> dict:
    """Fig. 1 for SL(2) and SL(3); write ``fig1.csv`` (mean/max error per t); return the studies."""
    from liegeo.groups import injectivity_study

    studies, rows = {}, []
    for group, lines in INJECTIVITY_LINES.items():
        r = injectivity_study(group, n_lines=20 if opts.fast else lines, seed=opts.seed)
        studies[group] = r
        rows += [{"group": group, "t": float(t), "mean_error": float(m), "max_error": float(x),
                  "failures": int(np.sum(r.failed[:, i]))}
                 for i, (t, m, x) in enumerate(zip(r.t, r.mean_error, r.max_error, strict=True))]
    write_rows(opts.out / "fig1.csv", rows, columns=("group", "t", "mean_error", "max_error",
                                                     "failures"))
    return studies
