"""Mutual-information image registration by Nelder–Mead on a Lie group (paper §IV, eq. 48).

:func:`register` is the front door (:mod:`~liegeo.registration.api`). The steps it runs,
one module each, imports going one way (each imports only those above it):

* :mod:`~liegeo.registration.options` — the defaults, each with the measurement behind it;
* :mod:`~liegeo.registration.pyramid` — :func:`downsample`, :func:`rms_radius` (the unit);
* :mod:`~liegeo.registration.scanner` — the moving image's axes in the fixed image's order;
* :mod:`~liegeo.registration.start` — start transforms from the images (moments, grids);
* :mod:`~liegeo.registration.sampling` — the voxels the finest level samples;
* :mod:`~liegeo.registration.plan` — the stages and levels, in order (:func:`make_plan`);
* :mod:`~liegeo.registration.result` — :class:`Run`, :class:`RegistrationResult`;
* :mod:`~liegeo.registration.problem` — the arguments checked, the MI of each level;
* :mod:`~liegeo.registration.check` — blind objective and wrong-optimum checks;
* :mod:`~liegeo.registration.progress`, :mod:`~liegeo.registration.solve` — the runs.
"""

from liegeo.registration.api import register
from liegeo.registration.check import (
    BLIND_MI_TOL,
    OPTIMUM_FACTOR,
    OPTIMUM_MARGIN,
    OPTIMUM_SAMPLES,
    OPTIMUM_STEPS,
    OPTIMUM_TURN_STEPS,
)
from liegeo.registration.options import (
    COARSE_BINS,
    COARSE_SAMPLES,
    COARSE_XTOL_VOXELS,
    DEFAULT_HISTOGRAM,
    DEFAULT_INIT,
    DEFAULT_SAMPLES,
    DEFAULT_STEP,
    FINE_STEP,
    FINEST_BINS,
    PIPELINE_ROUNDS,
    PIPELINES,
    REFINE_STEP,
    XTOL_MM,
)
from liegeo.registration.plan import Step, make_plan
from liegeo.registration.pyramid import downsample, rms_radius
from liegeo.registration.result import RegistrationResult, Run

__all__ = ["BLIND_MI_TOL", "COARSE_BINS", "COARSE_SAMPLES", "COARSE_XTOL_VOXELS",
           "DEFAULT_HISTOGRAM", "DEFAULT_INIT", "DEFAULT_SAMPLES", "DEFAULT_STEP", "FINEST_BINS",
           "FINE_STEP", "OPTIMUM_FACTOR", "OPTIMUM_MARGIN", "OPTIMUM_SAMPLES", "OPTIMUM_STEPS",
           "OPTIMUM_TURN_STEPS", "PIPELINE_ROUNDS", "PIPELINES", "REFINE_STEP", "XTOL_MM",
           "RegistrationResult", "Run", "Step", "downsample", "make_plan", "register", "rms_radius"]
