"""Registration pictures: overlays before/after, the joint histogram, MI along a parameter.

Conventions as in :mod:`liegeo.warp`: a transform is the fixed→moving
homogeneous matrix ``T`` and the registered moving image is ``moving(T x)``
on the fixed grid. Volumes are shown by their middle slice along the last
array axis.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from numpy.typing import ArrayLike, NDArray

from liegeo.image import Image, as_image
from liegeo.mutual_information import mutual_information
from liegeo.quicklook import anatomical_direction
from liegeo.validation import check_bins, check_mask, check_order
from liegeo.viz.style import OKABE_ITO
from liegeo.warp import warp

#: Percentiles mapped to black and white for display: robust to a few hot voxels.
DISPLAY_PERCENTILES = (1.0, 99.0)


def display_slice(image: Image | ArrayLike) -> NDArray[np.float64]:
    """The 2-D picture shown of ``image``: itself, or a volume's middle last-axis slice."""
    a = np.asarray(image.array if isinstance(image, Image) else image, dtype=float)
    if a.ndim == 3:
        a = a[:, :, a.shape[2] // 2]
    if a.ndim != 2:
        raise ValueError(f"expected a 2-D or 3-D image, got shape {a.shape}")
    return a


def _normalise(a: NDArray) -> NDArray[np.float64]:
    lo, hi = np.percentile(a, DISPLAY_PERCENTILES)
    return np.clip((a - lo) / (hi - lo if hi > lo else 1.0), 0.0, 1.0)


def checkerboard(a: Image | ArrayLike, b: Image | ArrayLike, tiles: int = 8) -> NDArray:
    """Alternate square tiles of ``a`` and ``b``: edges straight across tile borders = aligned.

    Parameters
    ----------
    a, b : Image or array, same shape ``(n0, n1)`` (or volumes ``(n0, n1, n2)``, whose
        middle slice along the last axis is used)
        ``b`` already resampled on ``a``'s grid (e.g. by :func:`liegeo.warp`).
    tiles : int
        Tiles along the longer side.

    Returns
    -------
    ndarray, shape ``(n0, n1)``
        Grey values in [0, 1] (each image windowed to its 1st–99th percentiles).
    """
    a, b = _normalise(display_slice(a)), _normalise(display_slice(b))
    if a.shape != b.shape:
        raise ValueError(f"images differ in shape: {a.shape} vs {b.shape}")
    i, j = np.indices(a.shape)
    side = max(1, int(np.ceil(max(a.shape) / tiles)))
    return np.where(((i // side) + (j // side)) % 2 == 0, a, b)


def color_blend(a: Image | ArrayLike, b: Image | ArrayLike) -> NDArray:
    """``a`` in magenta, ``b`` in green: aligned structures look grey or white.

    Magenta/green is the pair that stays distinguishable for red–green
    colour-blind readers.

    Parameters
    ----------
    a, b : Image or array, same shape ``(n0, n1)`` (volumes: middle slice of the last axis)

    Returns
    -------
    ndarray, shape ``(n0, n1, 3)``
        RGB in [0, 1]: red = blue = ``a``, green = ``b`` (each windowed to its
        1st–99th percentiles).
    """
    a, b = _normalise(display_slice(a)), _normalise(display_slice(b))
    if a.shape != b.shape:
        raise ValueError(f"images differ in shape: {a.shape} vs {b.shape}")
    return np.stack([a, b, a], axis=-1)


def image_extent(image: Image | ArrayLike) -> list[float] | None:
    """imshow extent in mm (axis 1 across, axis 0 down), when the spacing is known."""
    if not isinstance(image, Image):
        return None
    (n0, n1), (s0, s1) = image.shape[:2], image.spacing[:2]
    return [-(n1 - 1) / 2 * s1, (n1 - 1) / 2 * s1, (n0 - 1) / 2 * s0, -(n0 - 1) / 2 * s0]


def label_image_axes(ax: Axes, image: Image | ArrayLike, title: str) -> None:
    """Title and axis labels of a picture of ``image`` (:func:`display_slice`'s).

    The axes are in mm for an :class:`Image`, in voxels for an array; a volume
    (LPS world frame) also gets the patient sides its array axes run between,
    written along the axis labels and at the picture's edges.
    """
    ax.set_title(title, fontsize=10)
    unit = "mm" if isinstance(image, Image) else "voxels"
    if not (isinstance(image, Image) and image.ndim == 3):
        ax.set_xlabel(f"axis 1 ({unit})")
        ax.set_ylabel(f"axis 0 ({unit})")
        return
    (left, right), (top, bottom) = (anatomical_direction(image.direction[:, k]) for k in (1, 0))
    ax.set_xlabel(f"axis 1 ({unit}): {left} → {right}")
    ax.set_ylabel(f"axis 0 ({unit}): {top} ↓ {bottom}")
    style = {"transform": ax.transAxes, "color": "yellow", "fontsize": 9, "fontweight": "bold",
             "bbox": {"facecolor": "black", "alpha": 0.6, "pad": 1.0, "linewidth": 0}}
    for x, y, text, ha, va in ((0.02, 0.5, left, "left", "center"),
                               (0.98, 0.5, right, "right", "center"),
                               (0.5, 0.98, top, "center", "top"),
                               (0.5, 0.02, bottom, "center", "bottom")):
        ax.text(x, y, text, ha=ha, va=va, **style)


def plot_joint_histogram(fixed: Image | ArrayLike, moving: Image | ArrayLike, bins: int = 32,
                         mask: ArrayLike | None = None, ax: Axes | None = None) -> Axes:
    """The joint intensity histogram of eqs. (44)–(47), log(1 + count) shaded.

    Parameters
    ----------
    fixed, moving : Image or array, same shape
        ``moving`` already resampled on the fixed grid.
    bins : int
        Bins per image (equal width over each image's range, as in
        :func:`liegeo.mutual_information`).
    mask : array of bool, optional
        Voxels to use (e.g. the inside mask returned by :func:`liegeo.warp`).
    ax : Axes, optional
    """
    a = np.asarray(fixed.array if isinstance(fixed, Image) else fixed, dtype=float)
    b = np.asarray(moving.array if isinstance(moving, Image) else moving, dtype=float)
    if a.shape != b.shape:
        raise ValueError(f"fixed and moving differ in shape: {a.shape} vs {b.shape} (resample "
                         "the moving image on the fixed grid first, e.g. with liegeo.warp)")
    bins = check_bins(bins)
    keep = check_mask(mask, a.shape, "images have shape")
    keep = np.ones(a.shape, bool) if keep is None else keep.copy()
    keep &= np.isfinite(a) & np.isfinite(b)
    if ax is None:
        ax = Figure(figsize=(4.5, 4.0), layout="constrained").add_subplot()
    h, xe, ye = np.histogram2d(a[keep], b[keep], bins=bins)
    im = ax.imshow(np.log1p(h.T), origin="lower", aspect="auto", cmap="Greys",
                   extent=[xe[0], xe[-1], ye[0], ye[-1]])
    cb = ax.figure.colorbar(im, ax=ax, shrink=0.8)
    cb.set_label("log(1 + voxel count)", fontsize=8)
    mi = mutual_information(a, b, bins=bins, mask=keep)
    ax.set_title(f"joint histogram, MI = {mi:.3f} nats", fontsize=10)
    ax.set_xlabel("fixed intensity (image units)")
    ax.set_ylabel("moving intensity (image units)")
    return ax


def plot_overlays(fixed: Image | ArrayLike, moving: Image | ArrayLike, transform: ArrayLike,
                  bins: int = 32, tiles: int = 8, fig: Figure | None = None,
                  spacing: float | Sequence[float] | None = None,
                  after: str = "after registration", start: ArrayLike | None = None,
                  before: str = "before (identity)",
                  mi: tuple[float, float] | None = None, mi_label: str = "") -> Figure:
    """Before (``start``) and after (``transform``): checkerboard, colour blend, joint histogram.

    Parameters
    ----------
    fixed, moving : Image or array, 2-D or 3-D (volumes: middle slice of the last axis)
    transform : array, shape ``(d+1, d+1)``
        Fixed→moving matrix found by the registration (e.g. ``result.matrix``), mm.
    bins : int
        Joint-histogram bins per image.
    tiles : int
        Checkerboard tiles along the longer side.
    fig : Figure, optional
    spacing : float or sequence of float, optional
        Voxel size (mm) of plain-array images, as given to :func:`liegeo.register`.
    after : str
        What the second row shows: say "moved by the true transform" when
        ``transform`` is the truth rather than a registration's result.
    start : array, shape ``(d+1, d+1)``, optional
        The matrix the first row shows (default the identity); name it in ``before``,
        e.g. ``"before (start: centre)"``.
    before : str
        What the first row shows.
    mi : (float, float), optional
        MI (nats) before and after, as measured elsewhere (e.g. the command line's
        summary): shown in the row titles, labelled by ``mi_label``; the joint
        histograms then show the pictured voxels without an MI of their own.
    mi_label : str
        How ``mi`` was measured, e.g. ``"2^18 voxels, 64 bins"``.

    Returns
    -------
    Figure
    """
    fixed, moving = as_image(fixed, spacing, "fixed"), as_image(moving, spacing, "moving")
    fig = fig if fig is not None else Figure(figsize=(13.0, 8.0), layout="constrained")
    axes = fig.subplots(2, 3)
    d = fixed.ndim
    first = np.eye(d + 1) if start is None else np.asarray(start, dtype=float)
    for i, (row, name, matrix) in enumerate(zip(axes, [before, after],
                                                [first, np.asarray(transform)], strict=True)):
        warped, inside = warp(moving, matrix, order=1, reference=fixed)
        extent = image_extent(fixed)
        row[0].imshow(checkerboard(fixed, warped, tiles), cmap="gray", extent=extent)
        label_image_axes(row[0], fixed, f"{name}:\ncheckerboard fixed / moving")
        row[1].imshow(color_blend(fixed, warped), extent=extent)
        label_image_axes(row[1], fixed, f"{name}:\nfixed magenta, moving green")
        plot_joint_histogram(fixed, warped, bins=bins, mask=inside, ax=row[2])
        if mi is None:
            row[2].set_title(f"{name}:\n" + row[2].get_title(), fontsize=10)
        else:
            row[2].set_title(f"{name}:\njoint histogram, MI = {mi[i]:.3f} nats"
                             + (f" ({mi_label})" if mi_label else ""), fontsize=10)
    fig.suptitle(f"{fixed.name or 'fixed'} vs {moving.name or 'moving'}", fontsize=12)
    return fig


def mi_profile(fixed: Image | ArrayLike, moving: Image | ArrayLike, group: Any,
               element: ArrayLike, k: int, offsets: Sequence[float], bins: int = 32,
               order: int = 1, spacing: float | Sequence[float] | None = None) -> NDArray:
    """MI of ``fixed`` and the moving image at ``exp_at(element, s·e_k)`` for each offset s.

    Parameters
    ----------
    fixed, moving : Image or array (plain arrays take ``spacing``, default 1 mm)
    group : LieGroup
        Any group acting on images (``space_dim`` set; its ``matrix`` is the warp).
    element : array, shape ``group.shape``
        Where the line is centred (e.g. the true transform, or the result).
    k : int
        Lie-algebra coordinate varied, ``0 ≤ k < group.dim`` (SE(n): rotation
        first, then translation in mm).
    offsets : sequence of float
        Values of that coordinate (rad, mm, or dimensionless for SL(n)).
    bins : int
    order : {1, 3}
        Interpolation of the warp.
    spacing : float or sequence of float, optional
        Voxel size (mm) of plain-array images.

    Returns
    -------
    ndarray, shape ``(len(offsets),)``
        Mutual information in nats.
    """
    if not 0 <= k < group.dim:
        raise ValueError(f"k must be in 0..{group.dim - 1} for {group.name}, got {k}")
    bins, order = check_bins(bins), check_order(order)
    fixed, moving = as_image(fixed, spacing, "fixed"), as_image(moving, spacing, "moving")
    e = np.zeros(group.dim)
    e[k] = 1.0
    out = []
    for s in offsets:
        x = group.exp_at(element, s * e)
        warped, inside = warp(moving, group.matrix(x), order=order, reference=fixed)
        out.append(mutual_information(fixed, warped, bins=bins, mask=inside))
    return np.array(out)


def plot_mi_profile(offsets: Sequence[float], mi: Sequence[float], xlabel: str,
                    marks: dict[str, float] | None = None, ax: Axes | None = None) -> Axes:
    """The MI landscape along one parameter, with optional marked positions.

    Parameters
    ----------
    offsets, mi : sequences of the same length
        From :func:`mi_profile`.
    xlabel : str
        The parameter and its unit, e.g. ``"θ offset (rad)"``.
    marks : dict from label to offset, optional
        Vertical lines, e.g. ``{"truth": 0.0, "found": 0.01}``.
    ax : Axes, optional
    """
    if ax is None:
        ax = Figure(figsize=(6.0, 4.0), layout="constrained").add_subplot()
    ax.plot(offsets, mi, color=OKABE_ITO["blue"], lw=1.8, marker=".", label="MI")
    colors = (OKABE_ITO["vermillion"], OKABE_ITO["bluish_green"], OKABE_ITO["orange"])
    styles = ("--", ":", "-.")
    for i, (name, at) in enumerate((marks or {}).items()):
        ax.axvline(at, color=colors[i % 3], ls=styles[i % 3], lw=1.5, label=name)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("mutual information (nats)")
    ax.set_title("MI along one parameter", fontsize=10)
    ax.grid(True, lw=0.4, alpha=0.5)
    ax.legend(fontsize=9)
    return ax
