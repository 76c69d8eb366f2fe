"""One registration trial: a known transform, one method, one setting — and its CSV row.

A :class:`TrialSpec` holds everything a trial needs, so a trial is a pure
function of its spec (:func:`run_trial`): it gives the same row in any
process, on any backend, in any order — except ``seconds``, which is measured.
Both methods of a trial share the truth, the start, the steps, the stopping
diameter, the voxel sample and the objective; only ``method`` differs.

Settings (:data:`SETTINGS`):

* ``paper`` — one resolution level, cubic B-spline interpolation (the paper's
  cubic kernel), MI from the normalised joint histogram (the paper's estimator,
  ``histogram="plain"``), the paper's stopping rule *max_i d(x_1, x_i) < ε* with
  register's ε (the paper's value is lost in its text).
* ``ours`` — register's default pyramid (levels 2, 1; the coarse level linear) and
  its default MI estimator (``DEFAULT_HISTOGRAM``, the Parzen window).

In both, register's wrong-optimum check is off: it is no part of the search, costs
the same for both methods, and would only dilute the measured difference in seconds.

Both use register's default voxel sample (2¹⁴ in 2-D, 3·2¹³ in 3-D), its steps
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

#: The two settings compared: register() options of each (``"ours"``: register's
#: defaults, whose finest level in 3-D has :data:`~liegeo.registration.FINEST_BINS` bins
#: and samples the steeper half of the fixed image's foreground).
SETTINGS = {"paper": {"levels": (1,), "order": 3, "histogram": "plain", "bins": 32,
                      "finest_samples": "all"},
            "ours": {"levels": None, "order": 3, "histogram": DEFAULT_HISTOGRAM}}

#: The image each group is registered on (the paper's: CT slice for SL(2), MRI for 3-D).
IMAGE_OF_GROUP = {"SE3": "mri", "SL3": "mri", "SL2": "ct", "SE2": "ct"}

#: Fast mode (tests, notebooks) shrinks the images by these factors: CT 201² → 67²,
#: MRI 128×128×70 → 32×32×18, so a trial takes a fraction of a second.
FAST_FACTOR = {"ct": 3, "mri": 4}

#: Fast mode's stopping diameter (mm): 1/80 of its 4 mm MRI voxels, ten times
#: register's default, so that a smoke run of every experiment takes seconds.
FAST_XTOL_MM = 0.05

#: A registration succeeds when its mean displacement error is below this
#: fraction of the image's (smallest) voxel size.
SUCCESS_VOXELS = 0.5

#: Columns of every CSV, in order (``seconds`` is the one measured column).
COLUMNS = ("experiment", "group", "setting", "method", "domain", "trial", "sweep", "size",
           "truth_angle_deg", "nit", "nfev", "seconds", "error", "converged", "success",
           "start_error")


@dataclass(frozen=True)
class TrialSpec:
    """Everything one (trial, method) run needs.

    Attributes
    ----------
    experiment : str
        "table1", "singularities", "sweep".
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
        Shrink the images (:data:`FAST_FACTOR`).
    domain : {"unbounded", "one-period"}
        The local chart as register has it, or with θ kept in [0, 2π) (Fig. 3).
    sweep, size : str, float
        The swept quantity and its value (sweep only; "" and NaN otherwise).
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


def _square(flat: tuple[float, ...]) -> NDArray:
    n = math.isqrt(len(flat))
    return np.asarray(flat, dtype=float).reshape(n, n)


def flat(matrix: NDArray) -> tuple[float, ...]:
    """A matrix as the tuple a :class:`TrialSpec` holds."""
    return tuple(float(v) for v in np.asarray(matrix).ravel())


@functools.lru_cache(maxsize=4)
def source_image(kind: str, fast: bool):
    """``(image, head threshold)`` of "ct" (201×201 slice) or "mri" (128×128×70 crop)."""
    from liegeo import data
    from liegeo.cases import HEAD_THRESHOLD
    from liegeo.registration import downsample

    if kind == "ct":
        image, threshold = data.ct_head(), HEAD_THRESHOLD["CT"]
    elif kind == "mri":
        image, threshold = data.mri_t1("crop", resolution=1), HEAD_THRESHOLD["MRI"]
    else:
        raise ValueError(f"image kind must be 'ct' or 'mri', got {kind!r}")
    return (downsample(image, FAST_FACTOR[kind]) if fast else image), threshold


@functools.lru_cache(maxsize=2)
def _case(kind: str, fast: bool, truth: tuple[float, ...]):
    from liegeo.cases import make_case

    image, _ = source_image(kind, fast)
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


def run_trial(spec: TrialSpec) -> dict:
    """Run one registration; return its CSV row (:data:`COLUMNS`) plus ``"mi"`` (the MI curve).

    ``error`` is :func:`liegeo.cases.registration_errors`' mean displacement
    error (mm) over the head voxels; ``start_error`` the same for the start;
    ``converged`` says every Nelder–Mead run met its stopping diameter (not a cap).
    """
    from liegeo.cases import registration_errors
    from liegeo.experiments import register_in_one_period
    from liegeo.registration import register

    kind = IMAGE_OF_GROUP[spec.group]
    fixed, moving, truth = _case(kind, spec.fast, spec.truth)
    _, threshold = source_image(kind, spec.fast)
    options = dict(SETTINGS[spec.setting])
    if spec.fast:
        options["xtol_mm"] = FAST_XTOL_MM
    init = None if spec.init is None else _square(spec.init)
    # The start is always explicit (the identity unless the trial gives one), so the
    # paper's comparison does not follow register's default start (moments).
    start = np.eye(len(truth)) if init is None else init
    if spec.domain == "one-period":
        if spec.method != "local" or options["levels"] != (1,) or init is not None:
            raise ValueError("the one-period chart is for the local method, paper setting, "
                             "identity start")
        res = register_in_one_period(fixed, moving, spec.group, order=options["order"],
                                     seed=spec.seed, xtol_mm=options.get("xtol_mm"),
                                     histogram=options["histogram"], bins=options["bins"],
                                     finest_samples=options["finest_samples"])
        converged = res.converged
    elif spec.domain == "unbounded":
        res = register(fixed, moving, spec.group, method=spec.method, init=start,
                       seed=spec.seed, progress=False, check_optimum=False, **options)
        converged = res.converged
    else:
        raise ValueError(f"domain must be 'unbounded' or 'one-period', got {spec.domain!r}")
    error = registration_errors(res.matrix, truth, fixed, threshold)["mean_mm"]
    start_error = registration_errors(start, truth, fixed, threshold)["mean_mm"]
    row = {"experiment": spec.experiment, "group": spec.group, "setting": spec.setting,
           "method": spec.method, "domain": spec.domain, "trial": spec.trial,
           "sweep": spec.sweep, "size": spec.size,
           "truth_angle_deg": truth_angle_deg(truth), "nit": int(res.nit), "nfev": int(res.nfev),
           "seconds": float(res.seconds), "error": float(error), "converged": bool(converged),
           "success": bool(error < SUCCESS_VOXELS * min(fixed.spacing)),
           "start_error": float(start_error)}
    return {**row, "mi": np.asarray(res.mi, dtype=float)}
