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
from liegeo.warp import warp

__all__ = [
    "Image",
    "LieGroup",
    "NoRealLogError",
    "NotInGroupError",
    "Rn",
    "data",
    "load",
    "make_case",
    "mutual_information",
    "warp",
]
__version__ = "0.1.0"
