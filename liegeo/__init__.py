"""liegeo — geometric optimisation on Lie groups, and its use in image registration.

A teaching toolkit after Lee, Choi, Kim & Park, *Geometric Direct Search
Algorithms for Image Registration* (IEEE TIP 16(9), 2007). Data flows
group → optimiser → registration → plots/widgets → notebooks.
"""

from liegeo.errors import NoRealLogError, NotInGroupError
from liegeo.groups import LieGroup, Rn

# -- groups (more names are added here by each module as it lands) --
from liegeo.history import IterationRecord, Trial
from liegeo.nelder_mead import NelderMeadResult, nelder_mead
from liegeo.groups.rotations import SO2, SO3

__all__ = [
    "IterationRecord",
    "LieGroup",
    "NelderMeadResult",
    "NoRealLogError",
    "NotInGroupError",
    "Rn",
    "SO2",
    "SO3",
    "Trial",
    "nelder_mead",
]
__version__ = "0.1.0"
