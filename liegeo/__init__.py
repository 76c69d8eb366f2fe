"""liegeo — geometric optimisation on Lie groups, and its use in image registration.

A teaching toolkit after Lee, Choi, Kim & Park, *Geometric Direct Search
Algorithms for Image Registration* (IEEE TIP 16(9), 2007). Data flows
group → optimiser → registration → plots/widgets → notebooks.
"""

from liegeo.errors import NoRealLogError, NotInGroupError
from liegeo.groups import LieGroup, Rn

# -- groups (more names are added here by each module as it lands) --
from liegeo import data
from liegeo.cases import make_case
from liegeo.image import Image
from liegeo.io import load
from liegeo.mutual_information import mutual_information
from liegeo.registration import RegistrationResult, register
from liegeo.warp import warp
from liegeo.groups.injectivity import InjectivityResult, injectivity_study
from liegeo.groups.special_linear import SL2, SL3, ShootingError
from liegeo.history import IterationRecord, Trial
from liegeo.nelder_mead import NelderMeadResult, nelder_mead
from liegeo.groups.rigid import SE2, SE3
from liegeo.groups.rotations import SO2, SO3

__all__ = [
    "Image",
    "InjectivityResult",
    "IterationRecord",
    "LieGroup",
    "NelderMeadResult",
    "NoRealLogError",
    "NotInGroupError",
    "RegistrationResult",
    "Rn",
    "SE2",
    "SE3",
    "SL2",
    "SL3",
    "SO2",
    "SO3",
    "ShootingError",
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
