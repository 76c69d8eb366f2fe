"""One palette and one marker per Nelder–Mead operation, shared by every plot and widget.

The colours are the Okabe–Ito palette (Okabe & Ito 2008), which stays
distinguishable under the common colour-vision deficiencies; each operation
also has its own marker shape, so a plot printed in grey still reads.
"""

from __future__ import annotations

#: The Okabe–Ito colours by name (yellow is left out: it vanishes on white).
OKABE_ITO = {
    "black": "#000000",
    "orange": "#E69F00",
    "sky_blue": "#56B4E9",
    "bluish_green": "#009E73",
    "blue": "#0072B2",
    "vermillion": "#D55E00",
    "reddish_purple": "#CC79A7",
    "grey": "#999999",
}

#: One fixed colour per operation, used everywhere in liegeo.
OPERATION_COLORS = {
    "reflect": OKABE_ITO["blue"],
    "expand": OKABE_ITO["bluish_green"],
    "contract_outside": OKABE_ITO["orange"],
    "contract_inside": OKABE_ITO["reddish_purple"],
    "shrink": OKABE_ITO["vermillion"],
}

#: One fixed marker per operation (redundant with the colour, on purpose).
OPERATION_MARKERS = {
    "reflect": "o",
    "expand": "s",
    "contract_outside": "^",
    "contract_inside": "v",
    "shrink": "D",
}

#: Names a student reads in legends and labels.
OPERATION_LABELS = {
    "reflect": "reflection",
    "expand": "expansion",
    "contract_outside": "outside contraction",
    "contract_inside": "inside contraction",
    "shrink": "shrink",
}

#: Colours of the simplex itself, the centroid and the accepted point.
SIMPLEX_COLOR = OKABE_ITO["black"]
SIMPLEX_AFTER_COLOR = OKABE_ITO["grey"]
CENTROID_COLOR = OKABE_ITO["sky_blue"]
ACCEPTED_COLOR = OKABE_ITO["black"]

#: Colours of the x, y, z axes of a coordinate frame (the usual red/green/blue,
#: taken from the Okabe–Ito palette).
FRAME_COLORS = (OKABE_ITO["vermillion"], OKABE_ITO["bluish_green"], OKABE_ITO["blue"])

#: Line styles: geometric (Lie-group) runs solid, local-coordinate runs dashed.
RUN_LINESTYLES = {"geometric": "-", "local": "--"}
