"""The experiments of the paper's Section IV, each as specs → trials → CSV (+ MI curves).

Every study draws its trials' transforms in this process (seeded per trial,
:func:`~liegeo.reproduce.draws.trial_rng`) as a list of specs; :func:`run_studies`
runs several studies *interleaved*, in rounds of trials, and rewrites each
study's ``<out>/<name>.csv`` (and ``<name>_mi.npz``) after every round — so a
run stopped early leaves every study with its first trials complete, both
methods of a trial always together. Rows are kept in spec order, so the files
do not depend on the backend or the number of jobs.

* :func:`table1` — SE(3) and SL(3) on two real volumes, SL(2) on three real 2-D scans
  (trials split over the images), three settings, both methods (Table I; its curves
  give Figs. 2, 4, 5).
* :func:`singularities` — SL(2) with θ at the 0 ≡ 2π seam (geometric; local as
  register has it; local with θ kept in [0, 2π), Fig. 3), from the identity across the
  wall and in the paper's reading (truth and start on one side), SE(3) at gimbal lock.
* :func:`why_study` — both methods from their own and from the other's start simplex.
* :func:`sweep` — iterations against the misalignment: rotation 5°→90°
  (SE(3), SL(2)), SL(2) stretch.
* :func:`injectivity` — Fig. 1 for SL(2) and SL(3) (no registration).
"""

from __future__ import annotations

import functools
import math
import pathlib
from dataclasses import dataclass

import numpy as np

from liegeo.reproduce import draws
from liegeo.reproduce.backends import pool
from liegeo.reproduce.results import write_curves, write_rows
from liegeo.reproduce.trials import (
    DEFAULT_IMAGES,
    SETTINGS,
    TrialSpec,
    flat,
    group_ndim,
    run_trial,
)

#: Table I's groups, in the paper's order.
TABLE1_GROUPS = ("SE3", "SL2", "SL3")

#: Misalignment sizes of the sweep: rotation (degrees) and SL(2) stretch (log factor).
SWEEP_ROTATION_DEG = (5.0, 15.0, 30.0, 45.0, 60.0, 90.0)
SWEEP_STRETCH = (0.05, 0.1, 0.2, 0.3, 0.4)

#: The sweep runs this fraction of ``--trials`` per size (at least 2): 20 per size at the
#: default 50, so that each cell's comparison over the trials both methods solve has the
#: numbers a Holm-corrected test over the cells needs.
SWEEP_TRIAL_FRACTION = 2 / 5

#: Setting of the singularity and sweep studies: the paper's (one level, so the
#: one-period chart of Fig. 3 applies, and no coarse level hides the chart).
STUDY_SETTING = "paper"

METHODS = ("geometric", "local")


@dataclass(frozen=True)
class RunOptions:
    """The command line's options (see :mod:`liegeo.reproduce.cli`).

    ``groups``: the Table I groups run; ``images``: the user's image files (paths), which
    replace the default images of their dimension
    (:data:`~liegeo.reproduce.trials.DEFAULT_IMAGES`) for every study.
    """

    trials: int = 50
    jobs: int = 1
    backend: str = "loky"
    scheduler: str | None = None
    fast: bool = False
    seed: int = 0
    out: pathlib.Path = pathlib.Path("reproduce-output")
    groups: tuple[str, ...] = TABLE1_GROUPS
    images: tuple[str, ...] = ()


def image_name(path: str | pathlib.Path) -> str:
    """The ``image`` column of a user's file: its stem (``scan.nii.gz`` → ``scan``)."""
    name = pathlib.Path(path).name
    for ending in (".nii.gz", ".nii", ".npy", ".png", ".tiff", ".tif", ".dcm"):
        if name.lower().endswith(ending):
            return name[: -len(ending)]
    return name


@functools.lru_cache(maxsize=16)
def _ndim_of(path: str) -> int:
    from liegeo.io import load

    return load(path).ndim


def images_of(opts: RunOptions, ndim: int) -> list[tuple[str, str]]:
    """``[(name, path)]`` of the images of dimension ``ndim``: the user's files of that
    dimension if any were given, else the defaults (path "")."""
    mine = [(image_name(p), str(p)) for p in opts.images if _ndim_of(str(p)) == ndim]
    return mine or [(name, "") for name in DEFAULT_IMAGES[ndim]]


#: Each image of Table I gets at least this many trials (paired statistics per image need
#: two), so a group runs ``max(trials, MIN_TRIALS_PER_IMAGE · images)`` trials.
MIN_TRIALS_PER_IMAGE = 2


def table1_trials(opts: RunOptions, group: str) -> int:
    """Trials of ``group`` in Table I: ``opts.trials``, at least two per image."""
    return max(opts.trials, MIN_TRIALS_PER_IMAGE * len(images_of(opts, group_ndim(group))))


def image_of_trial(opts: RunOptions, group: str, k: int) -> tuple[str, str]:
    """The image of trial ``k`` of ``group``: trials go round the group's images in turn."""
    images = images_of(opts, group_ndim(group))
    return images[k % len(images)]


def first_image(opts: RunOptions, group: str) -> tuple[str, str]:
    """The image of the side studies (singularities, sweep, why): the dimension's first."""
    return images_of(opts, group_ndim(group))[0]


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


def table1_specs(opts: RunOptions, groups=None, settings=tuple(SETTINGS),
                 experiment: str = "table1") -> list[TrialSpec]:
    """Table I: per group ``opts.trials`` truths, each run in every setting by both methods,
    trial ``k`` on image ``k mod n_images`` (:func:`image_of_trial`)."""
    specs = []
    for group in opts.groups if groups is None else groups:
        for k in range(table1_trials(opts, group)):
            truth = draws.draw_table1(group, draws.trial_rng(opts.seed, "table1", group, k))
            name, path = image_of_trial(opts, group, k)
            for setting in settings:
                specs += [TrialSpec(experiment, group, setting, m, k, flat(truth),
                                    seed=_sample_seed(opts, k), fast=opts.fast, image=name,
                                    image_path=path) for m in METHODS]
    return specs


def table1_study(opts: RunOptions, groups=None, settings=tuple(SETTINGS),
                 name: str = "table1") -> Study:
    """Table I (or the part of it a figure needs) as a :class:`Study` named ``name``."""
    specs = table1_specs(opts, groups, settings, name)
    return Study(name, specs, max((s.trial + 1 for s in specs), default=1))


def table1(opts: RunOptions, groups=None, settings=tuple(SETTINGS),
           name: str = "table1") -> list[dict]:
    """Run Table I (or a part); write ``<name>.csv``, ``<name>_mi.npz``; return the rows."""
    return run_studies([table1_study(opts, groups, settings, name)], opts)[name]


def _seam_specs(opts: RunOptions) -> list[TrialSpec]:
    """SL(2) at the θ seam: the wall (identity start, truth on either side) and the paper's
    reading (truth below the seam, start further below), each by three variants."""
    specs = []
    name, path = first_image(opts, "SL2")
    for k in range(opts.trials):
        truth = draws.draw_sl2(draws.trial_rng(opts.seed, "seam", "SL2", k),
                               angle_deg=draws.SEAM_ANGLE_DEG, signed_angle=True)
        near, start = draws.draw_near_seam(draws.trial_rng(opts.seed, "near-seam", "SL2", k))
        for variant, t, init in (("wall", truth, None), ("near-seam", near, flat(start))):
            common = dict(experiment="singularities", group="SL2", setting=STUDY_SETTING,
                          trial=k, truth=flat(t), init=init, seed=_sample_seed(opts, k),
                          fast=opts.fast, image=name, image_path=path, variant=variant)
            specs += [TrialSpec(method=m, **common) for m in METHODS]
            specs.append(TrialSpec(method="local", domain="one-period", **common))
    return specs


def singularity_specs(opts: RunOptions) -> list[TrialSpec]:
    """SL(2) at the θ seam (:func:`_seam_specs`) and SE(3) at gimbal lock (two methods),
    ``opts.trials`` each, on the groups of ``opts.groups``."""
    specs = _seam_specs(opts) if "SL2" in opts.groups else []
    if "SE3" not in opts.groups:
        return specs
    name, path = first_image(opts, "SE3")
    for k in range(opts.trials):
        truth, start = draws.draw_gimbal(draws.trial_rng(opts.seed, "gimbal", "SE3", k))
        specs += [TrialSpec("singularities", "SE3", STUDY_SETTING, m, k, flat(truth),
                            init=flat(start), seed=_sample_seed(opts, k), fast=opts.fast,
                            image=name, image_path=path) for m in METHODS]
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
        if group not in opts.groups:
            continue
        name, path = first_image(opts, group)
        for size in sizes:
            for k in range(n):
                rng = draws.trial_rng(opts.seed, f"sweep-{kind}-{size}", group, k)
                truth = _sweep_truth(kind, group, size, rng)
                specs += [TrialSpec("sweep", group, STUDY_SETTING, m, k, flat(truth),
                                    seed=_sample_seed(opts, k), fast=opts.fast, sweep=kind,
                                    size=float(size), image=name, image_path=path)
                          for m in METHODS]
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


#: Groups of the why experiment (start simplex against steps): every Table I group.
WHY_GROUPS = TABLE1_GROUPS

#: The why experiment runs this fraction of ``--trials`` per group (at least 2): 20 at the
#: default 50, four runs each (two methods, own and swapped start simplex).
WHY_TRIAL_FRACTION = 2 / 5


def why_trials(opts: RunOptions) -> int:
    """Trials per group of the why experiment."""
    return max(2, round(opts.trials * WHY_TRIAL_FRACTION))


def why_specs(opts: RunOptions) -> list[TrialSpec]:
    """Per group: Table I's first truths, both methods from their own and the swapped start
    simplex (paper setting, one level, the dimension's first image)."""
    specs = []
    for group in [g for g in WHY_GROUPS if g in opts.groups]:
        name, path = first_image(opts, group)
        for k in range(why_trials(opts)):
            truth = draws.draw_table1(group, draws.trial_rng(opts.seed, "table1", group, k))
            specs += [TrialSpec("why", group, STUDY_SETTING, m, k, flat(truth),
                                seed=_sample_seed(opts, k), fast=opts.fast, image=name,
                                image_path=path, variant=v)
                      for v in ("own-simplex", "swapped-simplex") for m in METHODS]
    return specs


def why_study(opts: RunOptions) -> Study:
    """The why experiment as a :class:`Study` (no MI curves kept)."""
    return Study("why", why_specs(opts), why_trials(opts), curves=False)


def why(opts: RunOptions) -> list[dict]:
    """Run the why experiment; write ``why.csv``; return the rows."""
    return run_studies([why_study(opts)], opts)["why"]


#: Tolerances (mm) the long-setting search tries, loosest first.
LONG_SEARCH_XTOL_MM = tuple(10.0 ** -k for k in range(3, 16))

#: Trials of the long-setting search (Table I's first SL(2) truths, on the first 2-D image).
LONG_SEARCH_TRIALS = 5


def long_search(opts: RunOptions) -> list[dict]:
    """The search behind :data:`~liegeo.reproduce.trials.LONG_XTOL_MM`: the local method on
    SL(2), paper setting, the first 2-D image, at each tolerance of
    :data:`LONG_SEARCH_XTOL_MM`; writes ``long_search.csv`` (xtol_mm, trial, nit, converged)."""
    from liegeo.reproduce.trials import _case, _register

    name, path = first_image(opts, "SL2")
    rows = []
    for xtol in LONG_SEARCH_XTOL_MM:
        for k in range(LONG_SEARCH_TRIALS):
            truth = draws.draw_table1("SL2", draws.trial_rng(opts.seed, "table1", "SL2", k))
            spec = TrialSpec("long-search", "SL2", "paper", "local", k, flat(truth),
                             seed=_sample_seed(opts, k), fast=opts.fast, image=name,
                             image_path=path)
            fixed, moving, t = _case(name, path, opts.fast, spec.truth)
            res = _register(spec, fixed, moving, np.eye(len(t)), xtol_mm=xtol)
            rows.append({"xtol_mm": xtol, "trial": k, "nit": int(res.nit),
                         "converged": bool(res.converged)})
    write_rows(opts.out / "long_search.csv", rows, columns=("xtol_mm", "trial", "nit",
                                                            "converged"))
    return rows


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
