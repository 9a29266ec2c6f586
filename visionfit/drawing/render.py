"""Annotated images: ellipses (and other conics) drawn on the image they came from.

Curves are drawn anti-aliased at sub-pixel precision (OpenCV polylines with 4
fractional bits), in OpenCV's pixel convention: integer coordinates are pixel
centres, each over a dark outline so that it stays visible on any background.
Line width and font scale follow the image size. Labels are placed where they
cover no curve, centre mark or other label (:mod:`.labels`); legends are drawn by
:mod:`.legend`, inside the image or in a panel beside it.
"""

from __future__ import annotations

import math
import numbers
import os

import cv2
import numpy as np

from ..errors import DrawError
from ..geometry.conics import Ellipse
from ..geometry.hyperbola import hyperbola_branches
from ..io.images import read_image, to_rgb8
from .labels import (
    FONT,
    Occupancy,
    ellipse_candidates,
    fixed,
    place_label,
    point_candidates,
    text_box,
)
from .legend import draw_legend
from .palette import OUTLINE, PALETTE, parse_color

_SHIFT = 4
#: Largest line thickness and font scale accepted.
MAX_THICKNESS = 100
MAX_FONT_SCALE = 20.0


def style_for(shape) -> tuple[int, float]:
    """(line thickness, font scale) for an image of this shape."""
    size = min(shape[0], shape[1])
    return max(1, round(size / 400)), max(0.35, size / 900)


def ellipse_polyline(ellipse: Ellipse, max_segment: float = 1.5) -> np.ndarray:
    """Closed polyline of the ellipse whose chords are at most ``max_segment`` pixels."""
    n = int(np.clip(math.ceil(ellipse.perimeter / max_segment), 32, 20000))
    return ellipse.point_at(np.linspace(0.0, 2 * math.pi, n, endpoint=False))


def conic_polylines(conic, shape, max_segment: float = 1.5) -> list[np.ndarray]:
    """Polylines of a hyperbola's branches (clipped to the image) or of an ellipse."""
    kind = conic.kind
    if kind == "ellipse":
        return [ellipse_polyline(conic.to_ellipse(), max_segment)]
    if kind != "hyperbola":
        return []
    (cx, cy), (p, q), angle = conic.geometry
    reach = math.hypot(shape[0], shape[1]) + math.hypot(cx, cy)
    s_max = math.asinh(max(reach / max(q, 1e-12), 1.0))
    n = int(np.clip(reach / max_segment, 64, 20000))
    lines = []
    for pts in hyperbola_branches((cx, cy), (p, q), angle, np.linspace(-s_max, s_max, n)):
        keep = (np.abs(pts[:, 0]) < 4 * shape[1] + 10) & (np.abs(pts[:, 1]) < 4 * shape[0] + 10)
        if keep.sum() >= 2:
            lines.append(pts[keep])
    return lines


class Item:
    """What one thing to draw reduces to: an ellipse or conic, a label, points, a legend name.

    ``group`` is the legend entry (items of one group share a colour); ``color``
    fixes the colour instead of taking the next of the palette. ``named_by_legend``
    (default: when it has a group) leaves the label out when a legend is drawn.
    """

    def __init__(self, ellipse=None, conic=None, label="", points=None, group=None, color=None,
                 named_by_legend=None, edges=None):
        self.ellipse, self.conic, self.label, self.points = ellipse, conic, label, points
        self.edges = edges
        self.group, self.color = group, color
        self.named_by_legend = group is not None if named_by_legend is None else named_by_legend


def _is_detection(t) -> bool:
    return hasattr(t, "ellipse") and hasattr(t, "score") and not isinstance(t, type)


def _as_items(things) -> list[Item]:
    from ..cross_check import CrossCheck
    from ..fitting.registry import FitResult

    if things is None:
        raise DrawError("nothing to draw: got None; give ellipses, fit results, detections or a cross-check "
                        "(an empty list draws nothing)")
    if isinstance(things, (Ellipse, FitResult, CrossCheck)) or _is_detection(things):
        things = [things]
    elif isinstance(things, (str, bytes, dict)) or not hasattr(things, "__iter__"):
        raise DrawError(f"cannot draw a {type(things).__name__}: give ellipses, fit results, detections or a "
                        "cross-check, or a list of them")
    items = []
    for i, t in enumerate(things):
        if isinstance(t, Ellipse):
            items.append(Item(ellipse=t, label=str(i)))
        elif isinstance(t, FitResult):
            items.append(Item(ellipse=t.ellipse, conic=t.conic, label=t.method, group=t.method))
        elif isinstance(t, CrossCheck):
            items.extend(crosscheck_items(t))
        elif _is_detection(t) and isinstance(t.ellipse, Ellipse):
            items.append(_detection_item(t, i))
        else:
            raise DrawError(f"cannot draw a {type(t).__name__} (item {i}): give ellipses, fit results, detections "
                            "or a cross-check")
    return items


def _detection_item(detection, i: int) -> Item:
    """A detection labelled "id: score"; a stroke (with a ``width``) also "w" and its width,
    and its two edges."""
    width = getattr(detection, "width", None)
    label = f"{i}: {float(detection.score):.2f}" + ("" if width is None else f" w{float(width):.1f}")
    return Item(ellipse=detection.ellipse, label=label, points=getattr(detection, "points", None),
                edges=getattr(detection, "edges", None))


def crosscheck_items(check, agree_iou: float = 0.99) -> list[Item]:
    """The reference row, and every row whose ellipse differs from it (IoU below ``agree_iou``).

    The rows that agree with the reference are not drawn over it (they would hide
    each other); the reference's legend entry counts them.
    """
    ref = next((r for r in check.rows if r.name == check.reference), None)
    agreeing = [r for r in check.rows if r is not ref and r.ellipse is not None and r.iou is not None
                and r.iou >= agree_iou]
    items = []
    if ref is not None and ref.ellipse is not None:
        name = f"{ref.name} (ref)" + (f" and {len(agreeing)} within IoU {agree_iou:g}" if agreeing else "")
        items.append(Item(ellipse=ref.ellipse, label=ref.name, group=name))
    for r in check.rows:
        if r is not ref and r not in agreeing and r.ellipse is not None:
            items.append(Item(ellipse=r.ellipse, label=r.name, group=r.name))
    return items


def as_drawable_image(image) -> np.ndarray:
    """The image (a path, or an array of any numeric dtype) as an 8-bit RGB copy to draw on."""
    if isinstance(image, (str, os.PathLike)):
        image = read_image(image)
    if image is None:
        raise DrawError("no image: got None")
    if isinstance(image, (bytes, bytearray)):
        raise DrawError("got bytes; pass the image's path (as str or pathlib.Path) or an array")
    try:
        arr = np.asarray(image)
    except (TypeError, ValueError) as exc:
        raise DrawError(f"the image is not an array of numbers ({exc})") from None
    return to_rgb8(arr)


def _check_thickness(thickness):
    if thickness is None:
        return None
    if isinstance(thickness, bool) or not isinstance(thickness, numbers.Integral) \
            or not 1 <= thickness <= MAX_THICKNESS:
        raise DrawError(f"thickness must be a whole number of pixels from 1 to {MAX_THICKNESS}, got {thickness!r}")
    return int(thickness)


def _check_font_scale(scale):
    if scale is None:
        return None
    if isinstance(scale, bool) or not isinstance(scale, numbers.Real) or not 0 < scale <= MAX_FONT_SCALE:
        raise DrawError(f"font_scale must be a number above 0 and at most {MAX_FONT_SCALE:g}, got {scale!r}")
    return float(scale)


def _check_legend(legend):
    if legend not in (None, True, False, "outside"):
        raise DrawError(f"legend must be True, False, None (automatic) or 'outside', got {legend!r}")
    return legend


def render(image, things, *, labels: bool = True, centers: bool = False, axes: bool = False,
           points: bool = False, legend: bool | str | None = None, thickness: int | None = None,
           font_scale: float | None = None, color=None) -> np.ndarray:
    """Draw ellipses, fit results, detections or a cross-check on a copy of the image.

    Parameters
    ----------
    image : ndarray or path
        Gray (H, W), RGB (H, W, 3) or RGBA (H, W, 4), any numeric dtype (see :func:`to_rgb8`),
        or the path of an image file (read with :func:`visionfit.io.images.read_image`).
        Arrays are in RGB order, as everywhere in visionfit (scikit-image's order).
    things : Ellipse, FitResult, Detection, CrossCheck, or a sequence of them
        Detections are labelled "id: score"; fit results by their method; hyperbolas
        are drawn as their two branches. A cross-check draws its reference and the
        rows that differ from it (the others would coincide with it).
    labels, centers, axes : bool
        Draw labels, a centre cross, the two axes.
    points : bool
        Overlay each detection's supporting edge points.
    legend : bool, 'outside' or None
        A legend of colour to method: True inside the image (in its emptiest corner),
        ``"outside"`` in a panel to the right of the image (the result is wider), None
        (default) inside when several methods are drawn.
    thickness : int, optional
        Line thickness in pixels, 1 to 100; default from the image size (:func:`style_for`).
    font_scale : float, optional
        OpenCV font scale, above 0 and at most 20; default from the image size.
    color : name, '#rrggbb' or (R, G, B), optional
        One colour for everything instead of the palette; the names are those of
        :data:`visionfit.drawing.palette.COLOR_NAMES`.

    Returns
    -------
    ndarray
        An 8-bit RGB image of the input's height and width (wider with ``legend="outside"``).

    Raises
    ------
    DrawError
        For an image that cannot be drawn on, things that cannot be drawn, or a bad option.

    Examples
    --------
    >>> import numpy as np, visionfit as vf
    >>> out = render(np.zeros((120, 160), np.uint8), vf.Ellipse((80, 60), (50, 20), 0.3), centers=True)
    >>> out.shape, out.dtype.name, int(out[60, 80].max()) > 0
    ((120, 160, 3), 'uint8', True)
    """
    options = {"thickness": _check_thickness(thickness), "font_scale": _check_font_scale(font_scale),
               "color": None if color is None else parse_color(color), "legend": _check_legend(legend)}
    img = as_drawable_image(image)
    return draw_items(img, _as_items(things), labels=labels, centers=centers, axes=axes, points=points, **options)


def draw_items(img, items, *, labels=True, centers=False, axes=False, points=False, legend=None, thickness=None,
               font_scale=None, color=None, notes=()) -> np.ndarray:
    """Draw prepared :class:`Item` s on the RGB image ``img`` (changed in place and returned,
    or a wider copy with ``legend="outside"``); ``notes`` are extra legend lines of text."""
    auto_t, auto_s = style_for(img.shape)
    thickness, scale = thickness or auto_t, font_scale or auto_s
    colors = _colors(items, color)
    groups = list(dict.fromkeys(it.group for it in items if it.group is not None))
    show_legend = legend if legend is not None else len(groups) > 1
    if show_legend and not groups and not notes:
        raise DrawError("legend requested, but nothing drawn has a legend entry (fit results or a cross-check)")
    occupied = Occupancy(img.shape)
    anchors = [_draw_curves(img, it, colors[id(it)], thickness, occupied) for it in items]
    for it in items:
        if points and it.points is not None and len(it.points):
            _draw_points(img, it.points, colors[id(it)])
        if it.ellipse is not None and (centers or axes):
            _draw_marks(img, it.ellipse, colors[id(it)], thickness, centers, axes, occupied)
    if labels:
        text_t = max(1, thickness // 2)
        for it, anchor in zip(items, anchors):
            if it.label and anchor is not None and not (show_legend and it.named_by_legend):
                _put_label(img, it.label, anchor, colors[id(it)], scale, text_t, occupied)
    if show_legend:
        entries = [(g, next(colors[id(it)] for it in items if it.group == g)) for g in groups]
        img = draw_legend(img, entries + [(n, None) for n in notes], scale, max(1, thickness // 2),
                          outside=show_legend == "outside", occupied=occupied)
    return img


def _colors(items, color) -> dict:
    """The colour of each item, by ``id``: fixed, shared by its group, or the next of the palette."""
    by_key, out = {}, {}
    for i, it in enumerate(items):
        key = it.group if it.group is not None else ("item", i)
        if key not in by_key:
            by_key[key] = it.color or color or PALETTE[len(by_key) % len(PALETTE)]
        out[id(it)] = it.color or by_key[key]
    return out


def _draw_polyline(img, pts, color, thickness, closed):
    pts = [fixed(pts)]
    cv2.polylines(img, pts, closed, OUTLINE, thickness + 2, cv2.LINE_AA, _SHIFT)
    cv2.polylines(img, pts, closed, color, thickness, cv2.LINE_AA, _SHIFT)


def _draw_curves(img, item, color, thickness, occupied):
    """Draw the item's curve; return where its label goes (candidate positions) or None."""
    gap = thickness + 3
    if item.ellipse is not None:
        line = ellipse_polyline(item.ellipse)
        if item.edges is not None:
            _draw_edges(img, item.ellipse, item.edges, color, thickness)
        _draw_polyline(img, line, color, thickness, True)
        occupied.add_polyline(line, True, thickness + 2)
        return ellipse_candidates(item.ellipse, gap)
    lines = conic_polylines(item.conic, img.shape) if item.conic is not None else []
    for pl in lines:
        _draw_polyline(img, pl, color, thickness, False)
        occupied.add_polyline(pl, False, thickness + 2)
    inside = [pl[(pl[:, 0] >= 0) & (pl[:, 0] < img.shape[1]) & (pl[:, 1] >= 0) & (pl[:, 1] < img.shape[0])]
              for pl in lines]
    inside = [pl for pl in inside if len(pl)]
    return point_candidates(inside[0][len(inside[0]) // 2], gap) if inside else None


#: A stroke's edges are drawn (dashed, thin) only when they lie this many line
#: thicknesses or more from its centre line, where they do not merge with it.
EDGE_GAP = 2.0

#: Dash and gap lengths (px) of a stroke's edges.
DASH = (4.0, 3.0)


def _draw_edges(img, centre_line: Ellipse, edges, color, thickness):
    """A stroke's two edges as thin dashes, when they are far enough from its centre line to show."""
    if min(centre_line.b - edges[0].b, edges[1].b - centre_line.b) < EDGE_GAP * thickness:
        return
    for edge in edges:
        line = ellipse_polyline(edge, max_segment=1.0)
        steps = np.hypot(*np.diff(line, axis=0, append=line[:1]).T)
        phase = np.cumsum(steps) % sum(DASH) < DASH[0]
        starts = np.flatnonzero(phase & ~np.roll(phase, 1))
        ends = np.flatnonzero(phase & ~np.roll(phase, -1))
        if not len(starts):
            continue
        if ends[0] < starts[0]:
            ends = np.roll(ends, -1)
        dashes = [fixed(line[np.arange(a, b + 2) % len(line)]) for a, b in zip(starts, ends)]
        cv2.polylines(img, dashes, False, color, max(1, thickness // 2), cv2.LINE_AA, _SHIFT)


def _mark_radius(ellipse: Ellipse, thickness: int) -> float:
    """Half the length of a centre cross: small enough to leave a small ellipse visible."""
    return max(1.5, min(3 * thickness + 2, 0.4 * ellipse.b))


def _draw_marks(img, ellipse: Ellipse, color, thickness, center, axes, occupied):
    if axes:
        for t in (0.0, math.pi / 2):
            ends = ellipse.point_at(np.array([t, t + math.pi]))
            _draw_segment(img, ends[0], ends[1], color, max(1, thickness // 2))
    if center:
        r = _mark_radius(ellipse, thickness)
        width = max(1, min(thickness, int(r // 2)))
        cx, cy = ellipse.center
        for dx, dy in ((r, 0), (0, r)):
            a, b = (cx - dx, cy - dy), (cx + dx, cy + dy)
            _draw_segment(img, a, b, color, width)
            occupied.add_segment(a, b, width + 2)


def _draw_segment(img, a, b, color, width):
    a, b = tuple(fixed(a)), tuple(fixed(b))
    cv2.line(img, a, b, OUTLINE, width + 2, cv2.LINE_AA, _SHIFT)
    cv2.line(img, a, b, color, width, cv2.LINE_AA, _SHIFT)


_OUTLINE_OFFSETS = [(dx, dy) for dx in (-1, 0, 1) for dy in (-1, 0, 1) if dx or dy]


def _put_label(img, text, candidates, color, scale, thickness, occupied):
    placed = place_label(occupied, text_box(text, scale, thickness), candidates)
    if placed is None:    # the curve is nowhere near the image
        return
    x, y, box = placed
    occupied.add_box(box)
    # the outline is the text itself moved a pixel each way: a thicker stroke would also
    # advance each glyph further, and a long label's outline would drift off its text
    for dx, dy in _OUTLINE_OFFSETS:
        cv2.putText(img, text, (x + dx, y + dy), FONT, scale, OUTLINE, thickness, cv2.LINE_AA)
    cv2.putText(img, text, (x, y), FONT, scale, color, thickness, cv2.LINE_AA)


def _draw_points(img, pts, color):
    p = np.asarray(pts, dtype=float).reshape(-1, 2)
    p = np.round(p[np.isfinite(p).all(axis=1)]).astype(np.int64)
    ok = (p[:, 0] >= 0) & (p[:, 0] < img.shape[1]) & (p[:, 1] >= 0) & (p[:, 1] < img.shape[0])
    p = p[ok]
    img[p[:, 1], p[:, 0]] = (255 - np.asarray(color)) // 2 + 64
