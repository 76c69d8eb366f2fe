"""One registration trial: a known transform, one method, one setting — and its CSV row.

A :class:`TrialSpec` holds everything a trial needs, so a trial is a pure
function of its spec (:func:`run_trial`): it gives the same row in any
process, on any backend, in any order — except ``seconds``, which is measured.
Both methods of a trial share the image, the truth, the start, the steps, the
stopping diameter (:mod:`liegeo.registration.stopping`'s displacement in mm, one metric for
both), the voxel sample and the objective; only ``method`` differs.

Settings (:data:`SETTINGS`):

* ``paper`` — one resolution level, cubic B-spline interpolation (the paper's
  cubic kernel), MI from the normalised joint histogram (the paper's estimator,
  ``histogram="plain"``), the paper's stopping rule *max_i d(x_1, x_i) < ε* with
  register's ε (the paper's value is lost in its text).
* ``ours`` — register's default pyramid (levels 2, 1; the coarse level linear) and
  its default MI estimator (``DEFAULT_HISTOGRAM``, the Parzen window).
* ``long`` — the paper's, with the stopping tolerance tightened once
  (:data:`LONG_XTOL_MM`), towards the paper's iteration counts.

In all, register's wrong-optimum check is off: it is no part of the search, costs
the same for both methods, and would only dilute the measured difference in seconds.

All use register's default voxel sample (:data:`~liegeo.registration.DEFAULT_SAMPLES`), its steps
and its iteration cap: the paper probably used all voxels, which here would
make the 3-D trials 30× dearer without changing what is compared.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from liegeo.registration import DEFAULT_HISTOGRAM

#: Stopping diameter (mm, :mod:`liegeo.registration.stopping`'s displacement) of the
#: ``long`` setting: the paper's setting with the tolerance tightened once, to approach the
#: paper's Fig. 2 count (≈ 300 iterations of the local method on the CT slice). The search
#: (``python -m liegeo reproduce long-search``: local method, ``ct_head``, paper setting,
#: Table I's first 5 truths) gave median iterations 60 at 1e-3 mm, 68 at 1e-4, 77 at 1e-6,
#: 84 at 1e-8, 90 at 1e-10, 97 at 1e-12, 104 at 1e-14; at 1e-15 mm 3 of 5 runs stopped
#: collapsed, not converged (the vertices differ by rounding). About 3.5 iterations per
#: decade: no tolerance above the floating-point floor reaches 300, so ``long`` takes
#: 1e-12 mm, two decades above the floor.
LONG_XTOL_MM = 1e-12

#: Why ``long`` stops where it does, for the write-up.
LONG_REASON = ("the tolerance search under *Verdicts* shows that no tolerance above the "
               "floating-point floor reaches the paper's ≈ 300 iterations, so the setting "
               "stops two decades above that floor")

#: The settings compared: register() options of each (``"ours"``: register's
#: defaults, whose finest level in 3-D has :data:`~liegeo.registration.FINEST_BINS` bins
#: and samples the steeper half of the fixed image's foreground; ``"long"``: the paper's
#: with :data:`LONG_XTOL_MM`).
_PAPER = {"levels": (1,), "order": 3, "histogram": "plain", "bins": 32, "finest_samples": "all"}
SETTINGS = {"paper": _PAPER,
            "ours": {"levels": None, "order": 3, "histogram": DEFAULT_HISTOGRAM},
            "long": {**_PAPER, "xtol_mm": LONG_XTOL_MM}}

#: The real scans each image dimension is registered on by default (:mod:`liegeo.data`;
#: provenance and licences in docs/DATA.md): three 2-D scans for SL(2) — the paper's kind
#: of CT slice, a CT slice through the spine, an MR slice — and two volumes for SE(3) and
#: SL(3) — the MNI T1 template's crop (the paper's size) and a single subject's T1 head.
#: Trial ``k`` of a group runs on image ``k mod len(images)``.
DEFAULT_IMAGES = {2: ("ct_head", "ct_spine", "mr_small"), 3: ("mri_t1_crop", "itk_t1_head")}

#: The errors' foreground threshold of the two images the paper's sizes come from (HU,
#: T1 units; :data:`liegeo.cases.HEAD_THRESHOLD`); every other image uses
#: :func:`liegeo.registration.start.mass_threshold`'s threshold, the voxels register samples.
ERROR_THRESHOLD = {"ct_head": -500.0, "mri_t1_crop": 20.0}

#: Fast mode (tests, notebooks) shrinks every image by an integer factor so that its
#: longest side is about this many voxels (CT 201² → 67², MRI 128×128×70 → 32×32×18).
FAST_SIZE = {2: 64, 3: 32}

#: Fast mode's stopping diameter (mm): 1/80 of its 4 mm MRI voxels, ten times
#: register's default, so that a smoke run of every experiment takes seconds.
FAST_XTOL_MM = 0.05

#: A registration succeeds when its mean displacement error is below this
#: fraction of the image's (smallest) voxel size.
SUCCESS_VOXELS = 0.5

#: Columns of every CSV, in order (``seconds`` is the one measured column).
COLUMNS = ("experiment", "group", "setting", "method", "domain", "variant", "image", "trial",
           "sweep", "size", "truth_angle_deg", "nit", "nfev", "seconds", "error", "converged",
           "success", "start_error", "final_diameter_mm")


@dataclass(frozen=True)
class TrialSpec:
    """Everything one (trial, method) run needs.

    Attributes
    ----------
    experiment : str
        "table1", "singularities", "sweep", "why".
    group : str
        "SE3", "SL2", "SL3".
    setting : str
        A key of :data:`SETTINGS`.
    method : {"geometric", "local"}
    trial : int
    truth : tuple of float
        The fixed→moving transform (mm), flattened ``(d+1)²``.
    init : tuple of float or None
        Start transform (mm), flattened; None: the identity.
    seed : int
        Seed of the voxel sample (shared by both methods of a trial).
    fast : bool
        Shrink the images (:data:`FAST_SIZE`).
    domain : {"unbounded", "one-period"}
        The local chart as register has it, or with θ kept in [0, 2π) (Fig. 3).
    sweep, size : str, float
        The swept quantity and its value (sweep only; "" and NaN otherwise).
    image : str
        The image's short name: a :mod:`liegeo.data` sample, or a user file's stem.
    image_path : str
        The user's file (anything :func:`liegeo.load` reads); "" for a sample.
    variant : str
        What else differs within an experiment: Fig. 3's "wall" (truth across the
        seam) or "near-seam" (the paper's reading), the why experiment's "own-simplex"
        or "swapped-simplex"; "" otherwise.
    """

    experiment: str
    group: str
    setting: str
    method: str
    trial: int
    truth: tuple[float, ...]
    init: tuple[float, ...] | None = None
    seed: int = 0
    fast: bool = False
    domain: str = "unbounded"
    sweep: str = ""
    size: float = math.nan
    image: str = "ct_head"
    image_path: str = ""
    variant: str = ""


#: The kinds of registration this process has already run once, untimed (:func:`run_trial`):
#: a process's first registration of a kind loads (or, on a fresh machine, compiles) its
#: numba kernels and chart conversions — 6–15 s on a fresh machine against 0.1–1 s for the
#: registration itself (2026-12-24) — and that cost fell on whichever trial a worker ran
#: first, the geometric or the local one.
_WARMED: set[tuple] = set()


def _kind(spec: TrialSpec) -> tuple:
    """What decides which compiled code a trial's registration runs: everything in its
    spec but the image's content, the truth, the start and the seed."""
    return (spec.group, spec.setting, spec.method, spec.domain, spec.variant, spec.fast)


def _square(flat: tuple[float, ...]) -> NDArray:
    n = math.isqrt(len(flat))
    return np.asarray(flat, dtype=float).reshape(n, n)


def flat(matrix: NDArray) -> tuple[float, ...]:
    """A matrix as the tuple a :class:`TrialSpec` holds."""
    return tuple(float(v) for v in np.asarray(matrix).ravel())


def group_ndim(group: str) -> int:
    """The dimension of the images a group acts on (asked of the group)."""
    from liegeo.groups import by_name

    return int(by_name(group).space_dim)


def fast_factor(shape: tuple[int, ...]) -> int:
    """Fast mode's downsampling factor of an image of ``shape`` (:data:`FAST_SIZE`)."""
    return max(1, round(max(shape) / FAST_SIZE[len(shape)]))


@functools.lru_cache(maxsize=8)
def source_image(name: str, fast: bool, path: str = ""):
    """``(image, foreground threshold)`` of a sample (:data:`DEFAULT_IMAGES`) or a user file.

    Parameters
    ----------
    name : str
        A :func:`liegeo.data.sample` name ("ct_head", "mri_t1_crop", …); ignored when
        ``path`` is given (the file's stem names it).
    fast : bool
        Downsample by :func:`fast_factor`.
    path : str
        A user's 2-D or 3-D image file, read by :func:`liegeo.load`.
    """
    from liegeo import data
    from liegeo.io import load
    from liegeo.registration import downsample
    from liegeo.registration.start import mass_threshold

    image = load(path) if path else data.sample(name)
    if fast:
        image = downsample(image, fast_factor(image.shape))
    threshold = ERROR_THRESHOLD.get(name) if not path else None
    return image, (mass_threshold(image)[1] if threshold is None else threshold)


@functools.lru_cache(maxsize=2)
def _case(name: str, path: str, fast: bool, truth: tuple[float, ...]):
    from liegeo.cases import make_case

    image, _ = source_image(name, fast, path)
    return make_case(image, _square(truth))


def truth_angle_deg(truth: NDArray) -> float:
    """Rotation angle (degrees) of the orthogonal factor K of the truth's linear part ``K·(D N)``.

    2-D: the signed Iwasawa θ in (−180°, 180°]; 3-D: the (unsigned) rotation angle of K.
    """
    d = len(truth) - 1
    q, r = np.linalg.qr(truth[:d, :d])
    q = q * np.sign(np.diag(r))                # the QR with a positive-diagonal R: A = K·(DN)
    if d == 2:
        return math.degrees(math.atan2(q[1, 0], q[0, 0]))
    return math.degrees(math.acos(np.clip((np.trace(q) - 1) / 2, -1.0, 1.0)))


def _setting_options(setting: str, fast: bool) -> dict:
    options = dict(SETTINGS[setting])
    if fast:
        options["xtol_mm"] = FAST_XTOL_MM if setting != "long" else options["xtol_mm"]
    return options


def _options(spec: TrialSpec) -> dict:
    return _setting_options(spec.setting, spec.fast)


def stopping_tolerance_mm(setting: str, fast: bool = False) -> float:
    """The stopping diameter (mm) both methods share in ``setting`` (``fast``: the smoke
    test's looser one, except in ``long``): the setting's ``xtol_mm``, else register's."""
    from liegeo.registration.options import XTOL_MM

    if setting not in SETTINGS:
        raise ValueError(f"unknown setting {setting!r}; expected one of {sorted(SETTINGS)}")
    return float(_setting_options(setting, fast).get("xtol_mm", XTOL_MM))


def _register(spec: TrialSpec, fixed, moving, start: NDArray, xtol_mm: float | None = None):
    """The registration of one spec: register, the one-period chart or a chosen simplex
    (``xtol_mm``: another stopping tolerance than the setting's)."""
    from liegeo.experiments import register_from_simplex, register_in_one_period
    from liegeo.registration import register

    options = _options(spec)
    if xtol_mm is not None:
        options["xtol_mm"] = xtol_mm
    one_level = {k: options.get(k) for k in ("order", "xtol_mm", "histogram", "bins",
                                             "finest_samples")}
    if spec.domain == "one-period":
        if spec.method != "local" or options["levels"] != (1,):
            raise ValueError("the one-period chart is for the local method, one level")
        return register_in_one_period(fixed, moving, spec.group, seed=spec.seed, init=start,
                                      **one_level)
    if spec.domain != "unbounded":
        raise ValueError(f"domain must be 'unbounded' or 'one-period', got {spec.domain!r}")
    if spec.variant in ("own-simplex", "swapped-simplex"):
        return register_from_simplex(fixed, moving, spec.group, method=spec.method,
                                     swapped=spec.variant == "swapped-simplex", init=start,
                                     seed=spec.seed, **one_level)
    return register(fixed, moving, spec.group, method=spec.method, init=start, seed=spec.seed,
                    progress=False, check_optimum=False, **options)


def final_simplex_mm(res) -> list[NDArray]:
    """The final simplex's vertex maps (mm), best first, of a register or one-level result."""
    if hasattr(res, "final_simplex_mm"):
        return res.final_simplex_mm()
    run = res.runs[-1]
    return [res.to_mm(v, run.stage) for v in run.result.simplex]


def final_diameter_mm(res, fixed) -> float:
    """The final simplex's diameter: :mod:`liegeo.registration.stopping`'s displacement (mm)
    over the fixed image's foreground (:func:`liegeo.registration.start.foreground`), for
    every method."""
    from liegeo.registration.start import foreground
    from liegeo.registration.stopping import DisplacementDiameter, foreground_moment

    metric = DisplacementDiameter(foreground_moment(foreground(fixed), fixed.spacing),
                                  lambda m: m)
    return metric(np.stack(final_simplex_mm(res)))


def run_trial(spec: TrialSpec) -> dict:
    """Run one registration; return its CSV row (:data:`COLUMNS`) plus ``"mi"`` (the MI curve).

    ``error`` is :func:`liegeo.cases.registration_errors`' mean displacement
    error (mm) over the head voxels; ``start_error`` the same for the start;
    ``converged`` says every Nelder–Mead run met its stopping diameter (not a cap);
    ``final_diameter_mm`` is :func:`final_diameter_mm`. A process's first trial of each
    kind (:func:`_kind`) registers once untimed first, so that ``seconds`` holds no
    first-call cost.
    """
    from liegeo.cases import registration_errors

    fixed, moving, truth = _case(spec.image, spec.image_path, spec.fast, spec.truth)
    _, threshold = source_image(spec.image, spec.fast, spec.image_path)
    # The start is always explicit (the identity unless the trial gives one), so the
    # paper's comparison does not follow register's default start (the image moments).
    start = np.eye(len(truth)) if spec.init is None else _square(spec.init)
    if _kind(spec) not in _WARMED:             # first-call costs out of ``seconds``
        _register(spec, fixed, moving, start)
        _WARMED.add(_kind(spec))
    res = _register(spec, fixed, moving, start)
    error = registration_errors(res.matrix, truth, fixed, threshold)["mean_mm"]
    start_error = registration_errors(start, truth, fixed, threshold)["mean_mm"]
    row = {"experiment": spec.experiment, "group": spec.group, "setting": spec.setting,
           "method": spec.method, "domain": spec.domain, "variant": spec.variant,
           "image": spec.image, "trial": spec.trial, "sweep": spec.sweep, "size": spec.size,
           "truth_angle_deg": truth_angle_deg(truth), "nit": int(res.nit), "nfev": int(res.nfev),
           "seconds": float(res.seconds), "error": float(error), "converged": bool(res.converged),
           "success": bool(error < SUCCESS_VOXELS * min(fixed.spacing)),
           "start_error": float(start_error), "final_diameter_mm": final_diameter_mm(res, fixed)}
    return {**row, "mi": np.asarray(res.mi, dtype=float)}
