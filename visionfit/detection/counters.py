"""Counters: the hole of a single glyph is not an ellipse.

The loop of a '6', '8' or '9', the bowl of an 'a', 'e', 'd' or 'p' is round enough to pass
every test of one detection, on both of its edges: the hole (the glyph's *counter*) and the
outline of the ink around it. The crowd and row rules (:mod:`~visionfit.detection.embedded`,
:mod:`~visionfit.detection.text_lines`) remove such loops where text repeats them; a digit
alone in a cell of a grid, a word of a few letters, a brand name, are neither. What makes
a person read one of them as a glyph and not as an ellipse is its ink: a ring of ink **as
thick as the hole is wide** (strokes of a pen or a font, not the rim of an object), which
**goes on beyond the ring** as one piece (the tail of a '6', the other loop of an '8', the
stem of a 'd'). An 'o', an 'O' or a '0', whose ink is the ring alone, stays: it is an
ellipse. So does a washer, a drawn ring, a ring cut open (the ink does not go on), a rim in
a tyre and a drawn circle with a line attached (their ink is thin for the hole), a disc
on a line (no hole) and a coin among coins (the gaps around it are not one thickness).

:func:`glyph_loop` reads the gray image around a detection. The outline's gray step must be
crisp, as ink on paper is: the median levels 2 px inside and outside differ by at least
:data:`INK_CONTRAST` robust standard deviations of either (shading and texture are not ink).
The ink is the side of the step (split at the level midway) that forms the ring; both readings
are tried: the detection as the hole (ink outside) and as the ink's outer edge (ink inside, a
hole within it). Along the outline's normals (64 directions) the ink's thickness is its run
from 1 px off the outline. The ring is there when the ink starts at the outline and has ended
(paper, or the hole) 1.5 times the thickest ring away in at least half of the directions, at
least :data:`RING_SHARE` of the runs lie within half of their median ``t``, ``t`` is
:data:`HOLE_THICKNESS` (in the hole's semi-minor axes; the outer edge's: :data:`LOOP_THICKNESS`),
and the paper beyond the ring matches the hole's (:data:`SAME_PAPER`). The ring goes on when the
ink connected to it (8-connected, in a window of :data:`REACH` semi-major axes) stays inside the
window (ink that leaves it, other than at the image's border, is a region, not a mark) and has
at least :data:`BEYOND` ``t a`` pixels farther than ``t + max(1.5, t / 2)`` px from the hole
(1.5 px from the outer edge) and outside every other detection (two touching rings, the loops of
an '8', explain each other), and that ink is as wide as the ring (:data:`SAME_PEN`: a thin line
touching a thick ring is another object).

It imports the detection room's plausibility, the geometry room's Ellipse and the package's array helpers.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from .._arrays import median, row_medians
from ..geometry.conics import Ellipse
from .plausibility import sampled

__all__ = ["BEYOND", "HOLE_THICKNESS", "INK_CONTRAST", "LOOP_THICKNESS", "REACH", "RING_SHARE", "SAME_PAPER",
           "SAME_PEN", "glyph_loop", "without_counters"]

#: Share of the directions in which the ring's ink is within half of its median thickness.
RING_SHARE = 0.7

#: Ink thickness range around a hole, in the hole's semi-minor axes.
HOLE_THICKNESS = (0.5, 1.5)

#: Ink thickness range inside a loop's outer edge, in its semi-minor axes (a hole is left).
LOOP_THICKNESS = (0.25, 0.75)

#: Ink is crisp: the gray step across the outline is at least this many times the larger robust
#: spread (1.4826 MAD) of the levels on either side of it.
INK_CONTRAST = 4.0

#: The paper on the ring's two sides (the hole and beyond the ink) differs in gray level by at
#: most this share of the ink's contrast.
SAME_PAPER = 0.25

#: Ink beyond the ring that makes it a glyph, in units of thickness x semi-major axis.
BEYOND = 0.5

#: The ink beyond the ring is as thick as the ring (one pen): its mean width (from the mean
#: distance ``m`` of its pixels to the border of the ink, ``4 m - 2`` px: exact for straight
#: strokes of whole pixels) is within these factors of the ring's thickness; a thin line
#: across a thick ring is another object.
SAME_PEN = (0.55, 2.0)

#: The window around a detection reaches this many semi-major axes beyond it; ink that
#: leaves it (other than at the image's border) is a region, not a glyph.
REACH = 4.0

#: Distance (px) of the level samples from the outline, and the finest step of the thickness runs.
_LEVEL_OFFSET = 2.0
_STEP = 0.5

#: The runs are sampled in steps of the semi-minor axis over this (or of ``_STEP``, if more).
_STEPS_PER_AXIS = 16.0

#: Ink within this distance (px) of the ring's far side is the ring's own (its blurred edge).
_EDGE_MARGIN = 1.5


def without_counters(detections: list, gray: np.ndarray) -> list:
    """The detections that are not a glyph's loop (:func:`glyph_loop`) on ``gray`` (or on
    the first channel of a stack, as :func:`~visionfit.detection.color.edge_image` makes).

    Examples
    --------
    >>> import cv2
    >>> from visionfit import detect
    >>> cell = np.full((120, 120), 235, np.uint8)
    >>> _ = cv2.putText(cell, "6", (30, 95), cv2.FONT_HERSHEY_SIMPLEX, 2.5, 20, 7, cv2.LINE_AA)
    >>> detect(cell)             # the loop of a bold 6, on both its edges
    []
    """
    image = gray if gray.ndim == 2 else np.ascontiguousarray(gray[:, :, 0])     # one copy, not one per lookup
    ellipses = [d.ellipse for d in detections]
    return [d for k, d in enumerate(detections) if not glyph_loop(d.ellipse, image, ellipses[:k] + ellipses[k + 1:])]


def glyph_loop(ellipse: Ellipse, gray: np.ndarray, others=()) -> bool:
    """Whether ``ellipse`` is the hole of a glyph or the outer edge of its ink (module
    docstring); ink inside the ellipses ``others`` (the other detections) does not go on."""
    levels = sampled(gray, ellipse, (-_LEVEL_OFFSET, _LEVEL_OFFSET))
    inside, outside = row_medians(levels)
    spread = 1.4826 * row_medians(np.abs(levels - np.array([[inside], [outside]]))).max()
    if not abs(float(inside) - float(outside)) > max(INK_CONTRAST * spread, 1e-6 * max(abs(inside), abs(outside), 1.0)):
        return False
    level = 0.5 * (float(inside) + float(outside))
    for ink_inside in (False, True):
        ink_dark = bool(inside < outside) == ink_inside
        thickness = _ring_thickness(ellipse, gray, level, ink_dark, ink_inside)
        if thickness is not None and _same_paper(ellipse, gray, thickness, ink_inside, outside if ink_inside else inside) \
                and _ink_goes_on(ellipse, gray, level, ink_dark, ink_inside, thickness, others):
            return True
    return False


def _ring_thickness(ellipse: Ellipse, gray: np.ndarray, level: float, ink_dark: bool, ink_inside: bool) -> float | None:
    """The median thickness (px) of the ink (darker than ``level`` when ``ink_dark``) along the
    outline's normals on its ``ink_inside`` side, when it is one ring (:data:`RING_SHARE`,
    :data:`HOLE_THICKNESS` / :data:`LOOP_THICKNESS`); else None."""
    low, high = LOOP_THICKNESS if ink_inside else HOLE_THICKNESS
    deepest = (high * 1.5 + 0.1) * ellipse.b
    step = max(_STEP, ellipse.b / _STEPS_PER_AXIS)
    steps = 1.0 + step * np.arange(int(deepest / step) + 1)
    grows = -steps[steps < ellipse.b] if ink_inside else steps
    if grows.size < 2:
        return None
    # a ring starts at the outline and ends before the deepest step (paper there, or the hole)
    near, deep = np.mean((sampled(gray, ellipse, (grows[0], grows[-1])) < level) == ink_dark, axis=1)
    if near < 0.5 or deep >= 0.5:
        return None
    on = (sampled(gray, ellipse, tuple(grows)) < level) == ink_dark
    runs = np.where(on.all(axis=0), grows.size, np.argmin(on, axis=0))
    thickness_runs = 1.0 + step * runs
    thickness = median(thickness_runs)
    even = np.mean(np.abs(thickness_runs - thickness) <= 0.5 * thickness)
    if median(runs) >= grows.size or even < RING_SHARE:
        return None
    return thickness if low * ellipse.b <= thickness <= high * ellipse.b else None


def _same_paper(ellipse: Ellipse, gray: np.ndarray, thickness: float, ink_inside: bool, near_side: float) -> bool:
    """Whether the gray levels on the ring's two sides agree (:data:`SAME_PAPER`): ``near_side``,
    the outline's level on the paper's side, and the level beyond the ink."""
    sign = -1.0 if ink_inside else 1.0
    on_ink, far_side = row_medians(sampled(gray, ellipse, (sign * 0.5 * thickness, sign * (thickness + _LEVEL_OFFSET))))
    return abs(far_side - near_side) <= SAME_PAPER * abs(on_ink - near_side)


def _ink_goes_on(ellipse: Ellipse, gray: np.ndarray, level: float, ink_dark: bool, ink_inside: bool,
                 thickness: float, others) -> bool:
    """Whether the ink connected to the ring (in a window of :data:`REACH` semi-major axes)
    goes on beyond it as a mark of its own: not out of the window (other than at the image's
    border), not inside the ``others`` ellipses, as wide as the ring (:data:`SAME_PEN`)."""
    margin = _EDGE_MARGIN if ink_inside else max(_EDGE_MARGIN, 0.5 * thickness)
    far = (0.0 if ink_inside else thickness) + margin
    if not _ink_on(ellipse, gray, level, ink_dark, far + 1.0, thickness):
        return False        # nothing crosses a ring just beyond the ink's: it does not go on
    reach = REACH * ellipse.a + 2.0
    x0, y0 = (max(0, math.floor(c - reach)) for c in ellipse.center)
    x1 = min(gray.shape[1], math.ceil(ellipse.center[0] + reach) + 1)
    y1 = min(gray.shape[0], math.ceil(ellipse.center[1] + reach) + 1)
    ink = ((gray[y0:y1, x0:x1] < level) == ink_dark).astype(np.uint8)
    local = Ellipse((ellipse.center[0] - x0, ellipse.center[1] - y0), ellipse.semi_axes, ellipse.angle)
    count, labels, stats, _ = cv2.connectedComponentsWithStats(ink, connectivity=8)
    grow = (-1.0 if ink_inside else 1.0) * (1.0 + 0.5 * thickness)
    on = Ellipse(local.center, (local.a + grow, max(local.b + grow, 0.5)), local.angle).sample(64)
    columns = np.clip(np.rint(on[:, 0]).astype(np.intp), 0, ink.shape[1] - 1)
    rows = np.clip(np.rint(on[:, 1]).astype(np.intp), 0, ink.shape[0] - 1)
    on_ring = labels[rows, columns]
    on_ring = on_ring[on_ring > 0]
    if on_ring.size == 0:
        return False
    ring = np.bincount(on_ring, minlength=count).argmax()
    left, top, width, height = (int(v) for v in stats[ring, :4])
    leaves = (left == 0 < x0, top == 0 < y0, left + width == ink.shape[1] and x1 < gray.shape[1],
              top + height == ink.shape[0] and y1 < gray.shape[0])
    if any(leaves):
        return False
    # the mark alone, in its bounding box with a margin of one pixel of no ink all round
    mark = np.pad((labels[top:top + height, left:left + width] == ring).astype(np.uint8), 1)
    near = np.zeros(mark.shape, np.uint8)
    shift = (x0 + left - 1, y0 + top - 1)
    covers = [(ellipse, far)]
    covers += [(e, margin) for e in others if math.dist(e.center, ellipse.center) < reach + e.a]
    for e, by in covers:
        centre = tuple(round((v - origin) * 16) for v, origin in zip(e.center, shift))
        axes = tuple(round((v + by) * 16) for v in e.semi_axes)
        cv2.ellipse(near, centre, axes, math.degrees(e.angle), 0, 360, 1, -1, cv2.LINE_8, 4)
    beyond = (mark > 0) & (near == 0)
    if np.count_nonzero(beyond) < BEYOND * thickness * ellipse.a:
        return False
    pen = 4.0 * float(cv2.distanceTransform(mark, cv2.DIST_L2, 3)[beyond].mean()) - 2.0
    return SAME_PEN[0] * thickness <= pen <= SAME_PEN[1] * thickness


def _ink_on(ellipse: Ellipse, gray: np.ndarray, level: float, ink_dark: bool, grow: float, thickness: float) -> bool:
    """Whether any ink lies on the ellipse grown by ``grow`` px, looked at every quarter of
    ``thickness`` along it (the nearest pixels)."""
    axes = (ellipse.a + grow, max(ellipse.b + grow, 0.5))
    count = int(np.clip(2.0 * math.pi * axes[0] / max(0.25 * thickness, 0.5), 64, 4096))
    on = Ellipse(ellipse.center, axes, ellipse.angle).sample(count)
    columns, rows = (np.rint(on[:, k]).astype(np.intp) for k in (0, 1))
    inside = (columns >= 0) & (columns < gray.shape[1]) & (rows >= 0) & (rows < gray.shape[0])
    return bool(np.any((gray[rows[inside], columns[inside]] < level) == ink_dark))

