"""Where labels go: beside their curve, on no other curve, centre mark or label.

An :class:`Occupancy` mask records every pixel already covered (curves with their
outline, centre marks, labels placed so far); :func:`place_label` tries positions
all round a curve and takes the first with nothing under it, or else the least
covered one.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

FONT = cv2.FONT_HERSHEY_SIMPLEX
_SHIFT = 4
_FIX = 1 << _SHIFT
#: Directions tried around an ellipse, from the top clockwise (in image axes, y down).
_DIRECTIONS = 16


#: Coordinates are clipped to this many pixels from the origin, so that their fixed-point
#: values fit OpenCV's 32-bit integers; only curves far beyond any image are affected.
_REACH = 1e7


def fixed(points) -> np.ndarray:
    """Points as OpenCV's fixed-point integers (4 fractional bits), clipped to +-10^7 pixels."""
    return np.round(np.clip(np.asarray(points, dtype=np.float64), -_REACH, _REACH) * _FIX).astype(np.int32)


class Occupancy:
    """A mask of the pixels already covered by curves, marks and labels."""

    def __init__(self, shape):
        self.mask = np.zeros(shape[:2], np.uint8)

    def add_polyline(self, pts, closed: bool, width: int) -> None:
        cv2.polylines(self.mask, [fixed(pts)], closed, 1, max(1, width), cv2.LINE_8, _SHIFT)

    def add_segment(self, a, b, width: int) -> None:
        cv2.line(self.mask, tuple(fixed(a)), tuple(fixed(b)), 1, max(1, width), cv2.LINE_8, _SHIFT)

    def add_box(self, box) -> None:
        x0, y0, x1, y1 = self._clipped(box)
        self.mask[y0:y1, x0:x1] = 1

    def cost(self, box) -> int:
        """Covered pixels inside the box, plus the box's area outside the image."""
        x0, y0, x1, y1 = self._clipped(box)
        outside = (box[2] - box[0]) * (box[3] - box[1]) - max(0, x1 - x0) * max(0, y1 - y0)
        return int(self.mask[y0:y1, x0:x1].sum()) + int(outside)

    def _clipped(self, box):
        h, w = self.mask.shape
        x0, y0, x1, y1 = (round(v) for v in box)
        return min(max(x0, 0), w), min(max(y0, 0), h), min(max(x1, 0), w), min(max(y1, 0), h)


def text_box(text: str, scale: float, thickness: int) -> tuple[int, int, int]:
    """(width, height above the baseline, depth below it) of the text, outline included."""
    (w, h), base = cv2.getTextSize(text, FONT, scale, thickness + 2)
    return w + 2, h + 2, base + 2


def ellipse_candidates(ellipse, gap: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """(point just outside the curve, outward unit normal) all round the ellipse, the top first."""
    out = []
    for k in range(_DIRECTIONS):
        theta = -math.pi / 2 + 2 * math.pi * k / _DIRECTIONS
        t = _parameter_towards(ellipse, theta)
        p = ellipse.point_at(np.array([t]))[0]
        normal = _normal(ellipse, t)
        out.append((p + gap * normal, normal))
    return out


def point_candidates(point, gap: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """(point, direction) for a label beside one point, eight ways round it."""
    p = np.asarray(point, dtype=float)
    dirs = [(0, -1), (1, -1), (1, 0), (1, 1), (0, 1), (-1, 1), (-1, 0), (-1, -1)]
    return [(p + gap * np.array(d) / math.hypot(*d), np.array(d) / math.hypot(*d)) for d in dirs]


def _parameter_towards(ellipse, theta: float) -> float:
    """The parameter t of the ellipse's point in image direction ``theta`` from its centre."""
    rel = theta - ellipse.angle
    return math.atan2(ellipse.a * math.sin(rel), ellipse.b * math.cos(rel))


def _normal(ellipse, t: float) -> np.ndarray:
    c, s = math.cos(ellipse.angle), math.sin(ellipse.angle)
    local = np.array([ellipse.b * math.cos(t), ellipse.a * math.sin(t)])
    n = np.array([c * local[0] - s * local[1], s * local[0] + c * local[1]])
    return n / np.linalg.norm(n)


def place_label(occupancy: Occupancy, size: tuple[int, int, int], candidates):
    """The text origin (x, baseline y) and box of the least covered candidate position, or
    None when no candidate is on the image.

    Each candidate is (point, outward direction): the box is put on the outward side of
    the point, so that it does not cover the curve it names.
    """
    w, h, depth = size
    height, width = occupancy.mask.shape
    best = None
    for point, direction in candidates:
        if not (-w <= point[0] <= width + w and -h - depth <= point[1] <= height + h + depth):
            continue
        x0 = point[0] if direction[0] > 0.3 else (point[0] - w if direction[0] < -0.3 else point[0] - w / 2)
        y0 = point[1] if direction[1] > 0.3 else (point[1] - h - depth if direction[1] < -0.3
                                                 else point[1] - (h + depth) / 2)
        box = (round(x0), round(y0), round(x0) + w, round(y0) + h + depth)
        cost = occupancy.cost(box)
        if best is None or cost < best[0]:
            best = (cost, box)
        if cost == 0:
            break
    if best is None:
        return None
    box = best[1]
    return box[0] + 1, box[1] + h, box
