"""liegeo — geometric optimisation on Lie groups, and its use in image registration.

A teaching toolkit after S. Lee, M. Choi, H. Kim & F. C. Park, *Geometric Direct
Search Algorithms for Image Registration* (IEEE TIP 16(9), 2215–2224, 2007). Data flows
group → optimiser → registration → plots/widgets → notebooks; see the
README's architecture section. ``liegeo.viz``, ``liegeo.widgets`` and
``liegeo.views3d`` are imported on demand (they load matplotlib,
ipywidgets and pyvista).
"""

from liegeo import data
from liegeo.cases import make_case
from liegeo.errors import LogPrecisionError, NoRealLogError, NotInGroupError
from liegeo.groups import (
    SE2,
    SE3,
    SL2,
    SL3,
    SO2,
    SO3,
    InjectivityResult,
    LieGroup,
    Rn,
    ShootingError,
    Sim2,
    Sim3,
    injectivity_study,
)
from liegeo.history import IterationRecord, Trial
from liegeo.image import Image
from liegeo.io import load
from liegeo.mutual_information import mutual_information
from liegeo.nelder_mead import NelderMeadResult, nelder_mead
from liegeo.registration import RegistrationResult, register
from liegeo.warp import warp

__all__ = [
    "SE2",
    "SE3",
    "SL2",
    "SL3",
    "SO2",
    "SO3",
    "Image",
    "InjectivityResult",
    "IterationRecord",
    "LieGroup",
    "LogPrecisionError",
    "NelderMeadResult",
    "NoRealLogError",
    "NotInGroupError",
    "RegistrationResult",
    "Rn",
    "ShootingError",
    "Sim2",
    "Sim3",
    "Trial",
    "data",
    "injectivity_study",
    "load",
    "make_case",
    "mutual_information",
    "nelder_mead",
    "register",
    "warp",
]
__version__ = "0.1.0"
