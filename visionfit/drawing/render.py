"""Annotated images: ellipses (and other conics) drawn on the image they came from.

Curves are drawn anti-aliased at sub-pixel precision (OpenCV polylines with 4
fractional bits), in OpenCV's pixel convention: integer coordinates are pixel
centres. Line width and font scale follow the image size.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from ..errors import DrawError
from ..geometry.conics import Ellipse
from ..geometry.hyperbola import hyperbola_branches
from ..io.images import to_rgb8
from .palette import PALETTE

_SHIFT = 4
_FIX = 1 << _SHIFT


def style_for(shape) -> tuple[int, float]:
    """(line thickness, font scale) for an image of this shape."""
    size = min(shape[0], shape[1])
    return max(1, round(size / 400)), max(0.35, size / 900)


def _fixed(points) -> np.ndarray:
    return np.round(np.asarray(points, dtype=np.float64) * _FIX).astype(np.int32)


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


def _draw_polyline(img, pts, color, thickness, closed):
    cv2.polylines(img, [_fixed(pts)], closed, color, thickness, cv2.LINE_AA, _SHIFT)


def _draw_marks(img, ellipse: Ellipse, color, thickness, center, axes):
    if axes:
        for t in (0.0, math.pi / 2):
            ends = ellipse.point_at(np.array([t, t + math.pi]))
            cv2.line(img, tuple(_fixed(ends[0])), tuple(_fixed(ends[1])), color, max(1, thickness // 2),
                     cv2.LINE_AA, _SHIFT)
    if center:
        r = 3 * thickness + 2
        cx, cy = ellipse.center
        for d in ((r, 0), (0, r)):
            a = _fixed((cx - d[0], cy - d[1]))
            b = _fixed((cx + d[0], cy + d[1]))
            cv2.line(img, tuple(a), tuple(b), color, thickness, cv2.LINE_AA, _SHIFT)


def _put_label(img, text, anchor, color, scale, thickness, taken):
    """Write a label near ``anchor``, moved down past labels already placed (``taken`` boxes)."""
    (w, h), base = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, scale, thickness)
    x = int(np.clip(anchor[0], 2, max(2, img.shape[1] - w - 2)))
    y = int(np.clip(anchor[1], h + 2, max(h + 2, img.shape[0] - base - 2)))
    for _ in range(20):
        box = (x, y - h - 2, x + w, y + base + 2)
        if not any(box[0] < t[2] and t[0] < box[2] and box[1] < t[3] and t[1] < box[3] for t in taken):
            break
        y += h + base + 4
    taken.append((x, y - h - 2, x + w, y + base + 2))
    cv2.putText(img, text, (x, y), cv2.FONT_HERSHEY_SIMPLEX, scale, (0, 0, 0), thickness + 2, cv2.LINE_AA)
    cv2.putText(img, text, (x, y), cv2.FONT_HERSHEY_SIMPLEX, scale, color, thickness, cv2.LINE_AA)


def _draw_legend(img, entries, scale, thickness):
    pad = int(8 * scale) + 4
    sizes = [cv2.getTextSize(name, cv2.FONT_HERSHEY_SIMPLEX, scale, thickness)[0] for name, _ in entries]
    line_h = max(h for _, h in sizes) + pad
    swatch = 3 * line_h // 2
    width = swatch + max(w for w, _ in sizes) + 3 * pad
    height = line_h * len(entries) + pad
    x0, y0 = pad, pad
    roi = img[y0:y0 + height, x0:x0 + width]
    roi[:] = (0.35 * roi).astype(np.uint8)
    for i, (name, color) in enumerate(entries):
        y = y0 + pad + i * line_h + line_h // 2
        cv2.line(img, (x0 + pad, y), (x0 + pad + swatch, y), color, max(2, thickness + 1), cv2.LINE_AA)
        cv2.putText(img, name, (x0 + 2 * pad + swatch, y + line_h // 3), cv2.FONT_HERSHEY_SIMPLEX, scale,
                    (255, 255, 255), thickness, cv2.LINE_AA)


class _Item:
    """What one thing to draw reduces to: an ellipse or conic, a label, points, a legend name."""

    def __init__(self, ellipse=None, conic=None, label="", points=None, group=None):
        self.ellipse, self.conic, self.label, self.points, self.group = ellipse, conic, label, points, group


def _as_items(things) -> list[_Item]:
    from ..cross_check import CrossCheck
    from ..fitting.registry import FitResult

    if isinstance(things, (Ellipse, FitResult, CrossCheck)) or hasattr(things, "score"):
        things = [things]
    items = []
    for i, t in enumerate(things):
        if isinstance(t, Ellipse):
            items.append(_Item(ellipse=t, label=str(i)))
        elif isinstance(t, FitResult):
            items.append(_Item(ellipse=t.ellipse, conic=t.conic, label=t.method, group=t.method))
        elif isinstance(t, CrossCheck):
            items.extend(_Item(ellipse=r.ellipse, label=r.name, group=r.name) for r in t.rows if r.ellipse)
        elif hasattr(t, "ellipse") and hasattr(t, "score"):
            items.append(_Item(ellipse=t.ellipse, label=f"{i}: {t.score:.2f}", points=getattr(t, "points", None)))
        else:
            raise DrawError(f"cannot draw a {type(t).__name__}: give ellipses, fit results, detections or a cross-check")
    return items


def render(image, things, *, labels: bool = True, centers: bool = False, axes: bool = False,
           points: bool = False, legend: bool | None = None, thickness: int | None = None,
           font_scale: float | None = None, color=None) -> np.ndarray:
    """Draw ellipses, fit results, detections or a cross-check on a copy of the image.

    Parameters
    ----------
    image : ndarray
        Gray (H, W), RGB (H, W, 3) or RGBA (H, W, 4), any numeric dtype (see :func:`to_rgb8`).
        Arrays are in RGB order, as everywhere in visionfit (scikit-image's order).
    things : Ellipse, FitResult, Detection, CrossCheck, or a sequence of them
        Detections are labelled "id: score"; fit results by their method; hyperbolas
        are drawn as their two branches.
    labels, centers, axes : bool
        Draw labels, a centre cross, the two axes.
    points : bool
        Overlay each detection's supporting edge points.
    legend : bool, optional
        A legend of colour to method; by default shown when several methods are drawn.
    thickness, font_scale : optional
        Override the size-dependent defaults of :func:`style_for`.
    color : (R, G, B), optional
        One colour for everything instead of the palette.

    Returns
    -------
    ndarray
        An 8-bit RGB image of the input's height and width.

    Examples
    --------
    >>> import numpy as np, visionfit as vf
    >>> out = render(np.zeros((120, 160), np.uint8), vf.Ellipse((80, 60), (50, 20), 0.3), centers=True)
    >>> out.shape, out.dtype.name, int(out[60, 80].max()) > 0
    ((120, 160, 3), 'uint8', True)
    """
    img = to_rgb8(image)
    items = _as_items(things)
    auto_t, auto_s = style_for(img.shape)
    thickness = thickness or auto_t
    scale = font_scale or auto_s
    groups = list(dict.fromkeys(it.group for it in items if it.group is not None))
    colors, taken = {}, []
    for i, it in enumerate(items):
        key = it.group if it.group is not None else i
        colors.setdefault(key, color or PALETTE[len(colors) % len(PALETTE)])
        c = colors[key]
        if points and it.points is not None and len(it.points):
            _draw_points(img, it.points, c)
        if it.ellipse is not None:
            _draw_polyline(img, ellipse_polyline(it.ellipse), c, thickness, True)
            _draw_marks(img, it.ellipse, c, thickness, centers, axes)
            anchor = it.ellipse.point_at(np.array([-math.pi / 2]))[0] if it.ellipse else None
        else:
            lines = conic_polylines(it.conic, img.shape) if it.conic is not None else []
            for pl in lines:
                _draw_polyline(img, pl, c, thickness, False)
            anchor = lines[0][len(lines[0]) // 2] if lines else None
        if labels and it.label and anchor is not None and not (legend or (legend is None and len(groups) > 1)):
            _put_label(img, it.label, (anchor[0] + 4, anchor[1] - 4), c, scale, max(1, thickness // 2), taken)
    if legend or (legend is None and len(groups) > 1):
        _draw_legend(img, [(g, colors[g]) for g in groups], scale, max(1, thickness // 2))
    return img


def _draw_points(img, pts, color):
    p = np.round(np.asarray(pts, dtype=float)).astype(int)
    ok = (p[:, 0] >= 0) & (p[:, 0] < img.shape[1]) & (p[:, 1] >= 0) & (p[:, 1] < img.shape[0])
    p = p[ok]
    img[p[:, 1], p[:, 0]] = (255 - np.asarray(color)) // 2 + 64
