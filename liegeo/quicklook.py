"""The command line's ``overlay.png``, drawn with Pillow and numpy alone (no matplotlib).

Importing matplotlib and laying out its text cost the command 0.5-1.3 s, more than the
registration of a 1 M-voxel pair; this module draws the same quick look in a few tens
of milliseconds. The notebooks keep :func:`liegeo.viz.plot_overlays` (matplotlib).

The picture: a title; then for each plane shown (a 2-D image: itself; a volume: the
middle slice across each array axis, named by the anatomical plane it is closest to)
four panels — the start actually used ("before") as a checkerboard of fixed and moving
and as a colour overlay (fixed magenta, moving green), then the result ("after") the
same way — with the patient sides at the edges of a volume's panels; under them the
joint histograms of the pictured voxels, before and after, as log-count grey images.

Conventions as in :mod:`liegeo.warp`: a transform is the fixed→moving homogeneous
matrix ``T`` (mm, centred array coordinates); the moving image shown is
``moving(T x)`` on the fixed grid. Panels show array axis ``i`` down and ``j`` across
(``i < j``, the two axes of the plane), scaled so that one pixel is the same
number of mm in every panel and direction.
"""

from __future__ import annotations

import functools
import pathlib

import numpy as np
from numpy.typing import ArrayLike, NDArray
from PIL import Image as PILImage
from PIL import ImageDraw, ImageFont

from liegeo.fused_mi import resample
from liegeo.image import Image

#: Percentiles mapped to black and white: robust to a few hot voxels (as the notebooks'
#: :data:`liegeo.viz.registration_plots.DISPLAY_PERCENTILES`).
DISPLAY_PERCENTILES = (1.0, 99.0)

#: Pixels of a panel's longer side in mm (the largest plane's): 2-D images get one
#: row, volumes three rows; either PNG stays near 1000-1300 px wide.
PANEL_PX = {2: 300, 3: 240}

#: Font sizes (px) of Pillow's built-in scalable font (Pillow ≥ 10.1): title, column
#: headers, the rest. 14 px is the smallest that stays legible at 100 % zoom.
FONT_PX = {"title": 18, "header": 16, "text": 14}

#: Space (px) around and between the blocks of the picture.
GAP = 10

#: Side (px) of each joint-histogram image.
HISTOGRAM_PX = 160

#: Colours (RGB): background, text, the patient-side letters and their box, the frame
#: of a histogram (its empty bins are white like the background).
BACKGROUND, INK, LETTER, LETTER_BOX = (255, 255, 255), (0, 0, 0), (255, 255, 0), (0, 0, 0)
FRAME = (128, 128, 128)

#: LPS world axes (:mod:`liegeo.world`): the patient side each points to, the opposite
#: one, and the anatomical plane across it.
_TOWARDS, _FROM = ("L", "P", "S"), ("R", "A", "I")
_PLANES = ("sagittal", "coronal", "axial")


def anatomical_direction(direction_column: ArrayLike) -> tuple[str, str]:
    """(from, towards) letters of an array axis of a volume whose world frame is LPS.

    Parameters
    ----------
    direction_column : array_like, shape ``(3,)``
        The axis' unit direction in LPS (a column of ``Image.direction``).

    Returns
    -------
    tuple of str
        e.g. ``("R", "L")`` for an axis pointing to the patient's left; the
        letters of the closest world axis, marked ``≈`` when the axis is more
        than 18° off it (cosine below 0.95: an oblique scan).
    """
    v = np.asarray(direction_column, dtype=float)
    k = int(np.argmax(np.abs(v)))
    ends = (_FROM[k], _TOWARDS[k]) if v[k] > 0 else (_TOWARDS[k], _FROM[k])
    if abs(v[k]) < 0.95:
        ends = tuple(f"≈{e}" for e in ends)
    return ends


#: How each plane is shown (radiological convention): the LPS axis and sign that point up
#: on the screen, and those that point right — sagittal: superior up, posterior right
#: (anterior on the viewer's left); coronal: superior up, the patient's left on the
#: viewer's right; axial: anterior up, the patient's left on the viewer's right.
SCREEN = {"sagittal": ((2, 1), (1, 1)), "coronal": ((2, 1), (0, 1)), "axial": ((1, -1), (0, 1))}


def shown_axes(fixed: Image, k: int, name: str) -> tuple[int, bool, int, bool]:
    """``(down, flip_down, across, flip_across)``: the array axes of the plane across axis
    ``k`` shown down and across the screen, and whether each is reversed, so that the
    plane ``name`` is shown as :data:`SCREEN` says (the in-plane axis closest to the
    screen's up direction goes down the rows)."""
    (up_axis, up_sign), (right_axis, right_sign) = SCREEN[name]
    i, j = [axis for axis in range(3) if axis != k]
    down = max((i, j), key=lambda a: abs(fixed.direction[up_axis, a]))
    across = j if down == i else i
    # rows grow downwards: reversed when the index grows towards the screen's top
    flip_down = bool(fixed.direction[up_axis, down] * up_sign > 0)
    flip_across = bool(fixed.direction[right_axis, across] * right_sign < 0)
    return down, flip_down, across, flip_across


def shown(a: NDArray, fixed: Image, k: int, name: str) -> NDArray:
    """The slice ``a`` (shape ``(n_i, n_j)``, ``i < j`` the axes other than ``k``) as it
    is shown on the screen (:func:`shown_axes`)."""
    down, flip_down, _, flip_across = shown_axes(fixed, k, name)
    first = min(axis for axis in range(3) if axis != k)
    out = a if down == first else a.T
    return out[::-1 if flip_down else 1, ::-1 if flip_across else 1]


def _ends(fixed: Image, axis: int, flip: bool) -> tuple[str, str]:
    """The patient sides (first, last) of an axis as shown, reversed or not."""
    ends = anatomical_direction(fixed.direction[:, axis])
    return ends[::-1] if flip else ends


def grey(a: NDArray) -> NDArray[np.float64]:
    """``a`` windowed to its :data:`DISPLAY_PERCENTILES`, in [0, 1]."""
    lo, hi = np.percentile(a, DISPLAY_PERCENTILES)
    return np.clip((a - lo) / (hi - lo if hi > lo else 1.0), 0.0, 1.0)


def checkerboard_tiles(shape: tuple[int, int], tiles: int = 8) -> NDArray[np.bool_]:
    """True where a checkerboard of ``tiles`` square tiles along the longer side shows
    the first image (the tile at the top left), shape ``shape``."""
    i, j = np.indices(shape)
    side = max(1, int(np.ceil(max(shape) / tiles)))
    return ((i // side) + (j // side)) % 2 == 0


def plane_slices(fixed: Image, moving: Image, matrix: ArrayLike
                 ) -> list[tuple[str, int, NDArray, NDArray, NDArray]]:
    """The planes shown of ``fixed`` and of ``moving`` moved by ``matrix`` (linear).

    Returns
    -------
    list of (name, axis, fixed_slice, moving_slice, inside)
        A 2-D image: one entry, itself (``axis`` −1). A volume: one per array axis
        ``k``, its middle slice ``n_k // 2`` across that axis, named by the anatomical
        plane closest to it; only a 3-slice slab around it is resampled (an Image needs
        two voxels per axis), as its own image centred elsewhere: its centred coordinates
        are the full image's minus ``shift`` (mm, axis ``k``), so it is warped by
        ``matrix · translation(shift)``. Slices have shape ``(n_i, n_j)``,
        ``i < j`` the other two axes; ``inside`` marks the samples that map inside the
        moving grid. Resampled with the compiled kernel
        (:func:`liegeo.fused_mi.resample`): ``warp``'s scipy would add 0.35 s of imports
        (scipy.ndimage and scipy.linalg) to the command line.
    """
    matrix = np.asarray(matrix, dtype=float)
    if fixed.ndim == 2:
        values, inside = resample(moving, matrix, fixed, order=1)
        return [("", -1, np.asarray(fixed.array, float), values, inside)]
    out = []
    for k in range(3):
        n, mid = fixed.shape[k], fixed.shape[k] // 2
        width = min(n, 3)
        lo = min(max(mid - 1, 0), n - width)
        shift = np.eye(4)
        shift[k, 3] = ((2 * lo + width - 1) / 2 - (n - 1) / 2) * fixed.spacing[k]
        slab_shape = list(fixed.shape)
        slab_shape[k] = width
        slab = Image(np.zeros(slab_shape, np.float32), fixed.spacing)
        values, inside = resample(moving, matrix @ shift, slab, order=1)
        at = [slice(None)] * 3
        at[k] = mid - lo
        full = [slice(None)] * 3
        full[k] = mid
        name = _PLANES[int(np.argmax(np.abs(fixed.direction[:, k])))]
        out.append((name, k, np.asarray(fixed.array[tuple(full)], float),
                    values[tuple(at)], inside[tuple(at)]))
    return out


@functools.cache
def _font(kind: str) -> ImageFont.FreeTypeFont:
    return ImageFont.load_default(size=FONT_PX[kind])


def _ascii(text: str) -> str:
    """The built-in font has no ≈ or arrows: their ASCII stand-ins."""
    return text.replace("≈", "~").replace("→", "->").replace("↓", "v")


def _wrap(text: str, kind: str, width: int) -> list[str]:
    """``text`` broken at spaces into lines no wider than ``width`` px (a longer word
    stays whole on its own line)."""
    font, lines = _font(kind), []
    for paragraph in _ascii(text).split("\n"):
        line = ""
        for word in paragraph.split(" "):
            trial = f"{line} {word}" if line else word
            if line and font.getlength(trial) > width:
                lines.append(line)
                line = word
            else:
                line = trial
        lines.append(line)
    return lines


def _line_px(kind: str) -> int:
    return FONT_PX[kind] + 6


def _text(draw: ImageDraw.ImageDraw, xy: tuple[int, int], lines: list[str], kind: str,
          width: int | None = None) -> tuple[int, int, int, int]:
    """Draw ``lines`` from ``xy`` down (centred in ``width`` px if given); their box."""
    x, y = xy
    for k, line in enumerate(lines):
        dx = 0 if width is None else (width - int(_font(kind).getlength(line))) // 2
        draw.text((x + dx, y + k * _line_px(kind)), line, font=_font(kind), fill=INK)
    return (x, y, x + (width or max(int(_font(kind).getlength(s)) for s in lines)),
            y + len(lines) * _line_px(kind))


def _panels(fixed: Image, planes: list, scale: float, tiles: int) -> list[tuple]:
    """(checkerboard, colour overlay) RGB pictures of each plane, ``scale`` px per mm."""
    out = []
    for name, k, a, b, _ in planes:
        if k < 0:
            i, j = 0, 1
        else:
            i, _, j, _ = shown_axes(fixed, k, name)
            a, b = shown(a, fixed, k, name), shown(b, fixed, k, name)
        size = (max(8, round(a.shape[1] * fixed.spacing[j] * scale)),
                max(8, round(a.shape[0] * fixed.spacing[i] * scale)))
        ga, gb = grey(a), grey(b)
        board = np.where(checkerboard_tiles(a.shape, tiles), ga, gb)
        pictures = (np.repeat(board[..., None], 3, axis=-1), np.stack([ga, gb, ga], axis=-1))
        out.append(tuple(PILImage.fromarray(np.round(255 * p).astype(np.uint8), "RGB")
                         .resize(size, PILImage.Resampling.NEAREST) for p in pictures))
    return out


def _histogram(a: NDArray, b: NDArray, inside: NDArray, bins: int) -> PILImage.Image:
    """log(1 + count) of the joint histogram, fixed across, moving up, darker = more."""
    keep = inside & np.isfinite(a) & np.isfinite(b)
    h, _, _ = np.histogram2d(a[keep], b[keep], bins=bins)
    shade = np.log1p(h.T[::-1])
    shade = 1.0 - shade / (shade.max() if shade.max() > 0 else 1.0)
    return (PILImage.fromarray(np.round(255 * shade).astype(np.uint8), "L").convert("RGB")
            .resize((HISTOGRAM_PX, HISTOGRAM_PX), PILImage.Resampling.NEAREST))


def _letters(draw: ImageDraw.ImageDraw, box: tuple[int, int, int, int],
             down: tuple[str, str], across: tuple[str, str]) -> None:
    """The patient sides at the four edges of a panel, yellow on black."""
    x0, y0, x1, y1 = box
    font = _font("text")
    xm, ym = (x0 + x1) // 2, (y0 + y1) // 2
    for text, (x, y), anchor in ((across[0], (x0 + 2, ym), "lm"), (across[1], (x1 - 2, ym), "rm"),
                                 (down[0], (xm, y0 + 2), "mt"), (down[1], (xm, y1 - 2), "mb")):
        text = _ascii(text)
        draw.rectangle(draw.textbbox((x, y), text, font=font, anchor=anchor), fill=LETTER_BOX)
        draw.text((x, y), text, font=font, fill=LETTER, anchor=anchor)


def _row_label(fixed: Image, name: str, k: int) -> str:
    """What a row shows: the plane and the two array axes, with their patient sides."""
    if k < 0:
        (n0, n1), (s0, s1) = fixed.shape, fixed.spacing
        return f"down: axis 0, across: axis 1 ({n0 * s0:.0f} x {n1 * s1:.0f} mm)"
    down, flip_down, across, flip_across = shown_axes(fixed, k, name)
    sides = [_ends(fixed, down, flip_down), _ends(fixed, across, flip_across)]
    way = [" (reversed)" if f else "" for f in (flip_down, flip_across)]
    return (f"{name}: slice {fixed.shape[k] // 2} of {fixed.shape[k]} across axis {k}; "
            f"down: axis {down}{way[0]} {sides[0][0]} -> {sides[0][1]}, "
            f"across: axis {across}{way[1]} {sides[1][0]} -> {sides[1][1]}")


def draw_overlay(fixed: Image, moving: Image, start: ArrayLike, matrix: ArrayLike, *,
                 before: str, after: str = "after", mi: tuple[float, float] | None = None,
                 mi_label: str = "", title: str = "", bins: int = 32, tiles: int = 8
                 ) -> tuple[PILImage.Image, dict]:
    """The quick look at a registration: before and after, every plane, as one RGB image.

    Parameters
    ----------
    fixed, moving : Image, both 2-D or both 3-D (a volume's world frame LPS)
    start, matrix : array, shape ``(d+1, d+1)``
        The fixed→moving matrices (mm) shown as "before" (the start the search used)
        and "after" (its result).
    before, after : str
        The names of the two halves, e.g. ``"before (start: centre)"``.
    mi : (float, float), optional
        MI (nats) before and after as measured elsewhere, shown in the headers with
        ``mi_label`` (how it was measured).
    title : str
        The first lines (wrapped to the picture's width; ``\\n`` breaks a line).
    bins : int
        Joint-histogram bins per image.
    tiles : int
        Checkerboard tiles along the longer side of each slice.

    Returns
    -------
    PIL.Image.Image, mode ``"RGB"``
    dict
        Where things are, ``(x0, y0, x1, y1)`` px (``x1``, ``y1`` excluded):
        ``("panel", half, row, kind)`` with half 0 before / 1 after, kind
        ``"checkerboard"`` or ``"overlay"``; ``("histogram", half)``; and the text
        blocks ``("title",)``, ``("header", half)``, ``("column", half, kind)``,
        ``("row", row)``, ``("histogram_label", half)``.
    """
    halves = [plane_slices(fixed, moving, m) for m in (start, matrix)]
    mm = [max(fixed.shape[a] * fixed.spacing[a] for a in range(fixed.ndim) if a != k)
          for _, k, *_ in halves[0]]
    scale = PANEL_PX[fixed.ndim] / max(mm)
    pictures = [_panels(fixed, planes, scale, tiles) for planes in halves]
    kinds = ("checkerboard", "overlay")
    cw, group, width, lines, row_px, height = _layout(fixed, halves[0], pictures[0], before,
                                                      after, mi, mi_label, title, bins)
    canvas = PILImage.new("RGB", (width, height), BACKGROUND)
    draw = ImageDraw.Draw(canvas)
    where = {}
    y = GAP
    if lines["title"]:
        where[("title",)] = _text(draw, (GAP, y), lines["title"], "title")
        y = where[("title",)][3]
    y += GAP
    x_half = [GAP, GAP + group + 2 * GAP]
    y = _draw_headers(draw, where, lines, x_half, y, cw)
    for r, (row_lines, px) in enumerate(zip(lines["rows"], row_px, strict=True)):
        where[("row", r)] = _text(draw, (GAP, y), row_lines, "text")
        y = where[("row", r)][3] + GAP // 2
        for h in (0, 1):
            for c, kind in enumerate(kinds):
                picture = pictures[h][r][c]
                x = x_half[h] + c * (cw + GAP) + (cw - picture.size[0]) // 2
                box = (x, y + (px - picture.size[1]) // 2)
                canvas.paste(picture, box)
                box = (*box, box[0] + picture.size[0], box[1] + picture.size[1])
                where[("panel", h, r, kind)] = box
                name, k = halves[h][r][:2]
                if k >= 0:
                    down, flip_down, across, flip_across = shown_axes(fixed, k, name)
                    _letters(draw, box, _ends(fixed, down, flip_down),
                             _ends(fixed, across, flip_across))
        y += px + GAP
    for h in (0, 1):
        _, _, a, b, inside = _concatenated(halves[h])
        canvas.paste(_histogram(a, b, inside, bins), (x_half[h], y))
        where[("histogram", h)] = (x_half[h], y, x_half[h] + HISTOGRAM_PX, y + HISTOGRAM_PX)
        draw.rectangle((x_half[h] - 1, y - 1, x_half[h] + HISTOGRAM_PX, y + HISTOGRAM_PX),
                       outline=FRAME)
        where[("histogram_label", h)] = _text(draw, (x_half[h] + HISTOGRAM_PX + GAP, y),
                                              lines["histogram"], "text")
    return canvas, where


def _layout(fixed: Image, planes: list, pictures: list, before: str, after: str,
            mi: tuple[float, float] | None, mi_label: str, title: str, bins: int) -> tuple:
    """Column width, half width, picture width, the wrapped text blocks, each row's
    panel height and the picture's height (px) of :func:`draw_overlay`."""
    columns = ("checkerboard fixed / moving", "fixed magenta, moving green")
    cw = max(max(p.size[0] for row in pictures for p in row),
             max(int(_font("text").getlength(c)) for c in columns) + 4)
    group = 2 * cw + GAP
    width = 2 * group + 4 * GAP
    heads = [f"{name}, MI {mi[h]:.3f} nats" + (f" ({mi_label})" if mi_label else "")
             if mi is not None else name for h, name in enumerate((before, after))]
    lines = {"title": _wrap(title, "title", width - 2 * GAP) if title else [],
             "heads": [_wrap(t, "header", group) for t in heads],
             "columns": [_wrap(c, "text", cw) for c in columns],
             "rows": [_wrap(_row_label(fixed, name, k), "text", width - 2 * GAP)
                      for name, k, *_ in planes],
             "histogram": _wrap(f"joint histogram of the pictured voxels, {bins} bins, "
                                "log(1 + count), darker = more: fixed intensity across "
                                "(low -> high), moving up", "text", group - HISTOGRAM_PX - GAP)}
    row_px = [max(p.size[1] for p in row) for row in pictures]
    height = (GAP + len(lines["title"]) * _line_px("title") + GAP
              + max(len(h) for h in lines["heads"]) * _line_px("header")
              + max(len(c) for c in lines["columns"]) * _line_px("text")
              + sum(len(r) * _line_px("text") + GAP // 2 + px + GAP
                    for r, px in zip(lines["rows"], row_px, strict=True))
              + max(HISTOGRAM_PX, len(lines["histogram"]) * _line_px("text")) + 2 * GAP)
    return cw, group, width, lines, row_px, height


def _draw_headers(draw: ImageDraw.ImageDraw, where: dict, lines: dict, x_half: list[int],
                  y: int, cw: int) -> int:
    """The two halves' headers and their column names, from ``y`` down; the y below."""
    y_columns = y + max(len(h) for h in lines["heads"]) * _line_px("header")
    for h in (0, 1):
        where[("header", h)] = _text(draw, (x_half[h], y), lines["heads"][h], "header",
                                     2 * cw + GAP)
        for c, kind in enumerate(("checkerboard", "overlay")):
            where[("column", h, kind)] = _text(draw, (x_half[h] + c * (cw + GAP), y_columns),
                                               lines["columns"][c], "text", cw)
    return y_columns + max(len(c) for c in lines["columns"]) * _line_px("text")


def _concatenated(planes: list) -> tuple:
    """The pictured voxels of every plane, flattened together (for one histogram)."""
    return ("", -1, *(np.concatenate([p[n].ravel() for p in planes]) for n in (2, 3, 4)))


def save_overlay(path: str | pathlib.Path, fixed: Image, moving: Image, start: ArrayLike,
                 matrix: ArrayLike, compress_level: int = 1, **labels) -> dict:
    """:func:`draw_overlay` written as a PNG (zlib level ``compress_level``); its layout."""
    canvas, where = draw_overlay(fixed, moving, start, matrix, **labels)
    canvas.save(path, compress_level=compress_level)
    return where
