"""Pictures of registration error: TRE maps over the field of view, FRE against TRE.

Maps are drawn on the fixed grid with array axis 0 down and axis 1 across (as
``imshow`` shows an image), in mm; fiducials are given in :mod:`liegeo.warp`
coordinates (mm, origin at the image centre) and drawn at the same place.
"""

from __future__ import annotations

import numpy as np
from matplotlib.axes import Axes
from numpy.typing import ArrayLike

from liegeo.image import Image
from liegeo.viz.style import OKABE_ITO

#: The colour map of TRE maps: perceptually uniform, readable in grey.
TRE_CMAP = "viridis"


def _extent(image: Image) -> list[float]:
    """imshow's extent so that a voxel centre sits at its mm coordinates (axis 1 across)."""
    (h0, h1) = (np.asarray(image.shape) - 1) / 2 * np.asarray(image.spacing)
    s0, s1 = np.asarray(image.spacing) / 2
    return [-h1 - s1, h1 + s1, h0 + s0, -h0 - s0]


def plot_tre_map(ax: Axes, image: Image, tre_mm: ArrayLike, title: str,
                 fiducials: ArrayLike | None = None, head: ArrayLike | None = None,
                 vmax: float | None = None):
    """Draw a TRE map (mm) on ``ax``, with the head's outline and the fiducials.

    Parameters
    ----------
    ax : matplotlib Axes
    image : Image, 2-D
        The fixed image the map is on (its grid and spacing).
    tre_mm : array_like, shape ``image.shape``
        TRE (or RMS TRE) at every voxel centre, mm.
    title : str
    fiducials : array_like, shape ``(N, 2)``, optional
        Marker positions (mm), drawn as white-edged crosses.
    head : array_like of bool, shape ``image.shape``, optional
        Voxels of the head: its outline is drawn.
    vmax : float, optional
        Top of the colour scale (mm); default the map's maximum. Share it between panels
        that are compared.

    Returns
    -------
    matplotlib.image.AxesImage
        For a colour bar (``fig.colorbar(im, ax=...)``).
    """
    tre_mm = np.asarray(tre_mm, dtype=float)
    if tre_mm.shape != image.shape or image.ndim != 2:
        raise ValueError(f"a 2-D map of shape {image.shape} is needed, got {tre_mm.shape}")
    extent = _extent(image)
    im = ax.imshow(tre_mm, cmap=TRE_CMAP, vmin=0.0, vmax=vmax, extent=extent)
    if head is not None:
        rows, cols = ((np.arange(n) - (n - 1) / 2) * s for n, s in zip(image.shape,
                                                                       image.spacing,
                                                                       strict=True))
        ax.contour(cols, rows, np.asarray(head, float), levels=[0.5], colors="white",
                   linewidths=0.8)
    if fiducials is not None:
        f = np.asarray(fiducials, dtype=float)
        ax.plot(f[:, 1], f[:, 0], "P", ms=9, color=OKABE_ITO["vermillion"],
                markeredgecolor="white", label="fiducials")
    ax.set(xlabel="mm (array axis 1)", ylabel="mm (array axis 0)")
    ax.set_title(title, fontsize=10)
    return im


def plot_fre_vs_tre(ax: Axes, fre_mm: ArrayLike, tre_mm: ArrayLike, target: str) -> float:
    """Scatter every trial's FRE against its TRE at one target; returns their correlation."""
    fre_mm, tre_mm = np.asarray(fre_mm, float), np.asarray(tre_mm, float)
    if fre_mm.shape != tre_mm.shape or fre_mm.ndim != 1:
        raise ValueError(f"one FRE and one TRE per trial, got {fre_mm.shape}, {tre_mm.shape}")
    r = float(np.corrcoef(fre_mm, tre_mm)[0, 1])
    ax.plot(fre_mm, tre_mm, ".", ms=3, alpha=0.5, color=OKABE_ITO["blue"])
    ax.set(xlabel="FRE (mm)", ylabel=f"TRE at {target} (mm)")
    ax.set_title(f"one point per simulated registration: correlation {r:.2f}", fontsize=10)
    return r
