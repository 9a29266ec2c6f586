"""Scale-free detection: the same detector on every level of an image pyramid, each ellipse
refined down to the finest level whose edges still support it.

A detector tuned in pixels works for a band of sizes and edge widths: smoothing of one
pixel, arcs cut on polygons with a tolerance of 0.75 px, support within a pixel. An
ellipse four times as large with edges four times as blurred (the same picture at 4x)
falls outside that band: its edges, wider than the smoothing, break into wiggling
pieces and nothing proposes it. Halving the image brings every size and edge width
back into the band at some level, so the detector runs unchanged, with the same
parameters in the pixels of each level, on the image and on its halvings (2x2 means)
down to :data:`MIN_LEVEL_SIDE`; level ``L`` sees the ellipses whose semi-minor axis is at
least ``min_axis`` of its own pixels, ``2^L min_axis`` of the image's. The levels cost
4/3 of the image's own level in all, so time stays linear in pixels.

An ellipse found at level ``L`` is then verified and refitted on level ``L - 1`` with
the ellipse carried over as the candidate, and so on down while the finer level
supports it: on sharp edges it reaches the image itself and has the accuracy of a
detection there; on blurred ones it stops at the finest level where its edges are
still found. Where the finer level does not support it, its edges are either blurred
there (wider than :data:`SHARP_BLUR` at its level: the finer level cannot see them) or
the ellipse is an artefact of the averaging (letters merged into blobs, texture smoothed
into a ring): only the first kind is kept. An ellipse smaller every way than a few
times the width of its own edges (:data:`BLUR_RATIO`) is a blob of blur, not an ellipse, at any level (the
tiny "ellipses" of an upscaled photograph's noise); the rule is the same at every level
because both sizes are measured in the pixels of that level. Detections of one ellipse
from several levels are merged, the one refined to the finest level kept.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace
from typing import NamedTuple

import cv2
import numpy as np
from scipy.spatial import cKDTree

from ..geometry.conics import Ellipse

#: The pyramid halves the image while the halved image's smaller side is at least this.
MIN_LEVEL_SIDE = 128

#: The smallest semi-minor axis (pixels of a level) a coarse level looks for: the detector's
#: default ``min_axis``; smaller ellipses are the finer levels' to find.
SMALLEST_AXIS = 4.0

#: A detection the level below does not confirm is kept when its edges are seen there at
#: twice the tolerance and it is at least this well supported on its own level.
WELL_SUPPORTED = 0.8

#: Images of at most this many pixels are also searched doubled in size, for the ellipses
#: near the smallest size the detector finds (a small image costs little even doubled).
UPSAMPLE_PIXELS = 1 << 16

#: An ellipse whose semi-minor axis is below this many times the width (Gaussian standard
#: deviation) of its edges, and whose semi-major axis is below :data:`BLOB_LENGTH_RATIO` times
#: it, is rejected: a blob of blur is small every way, while a long thin ellipse (200 x 3 px)
#: has edges as wide as its semi-minor axis allows and is no blob.
BLUR_RATIO = 2.5

#: See :data:`BLUR_RATIO`.
BLOB_LENGTH_RATIO = 10.0

#: Edges at most this wide (pixels of their level: a sharp step gives about 1.2 at the
#: default smoothing) are found there; wider ones break into pieces.
SHARP_BLUR = 1.5


def halvings(gray: np.ndarray) -> list[np.ndarray]:
    """The image and its successive halvings (means of 2x2 pixels; an odd last row or column
    is dropped) while the smaller side stays at least :data:`MIN_LEVEL_SIDE`.

    Examples
    --------
    >>> [g.shape for g in halvings(np.zeros((600, 801), np.float32))]
    [(600, 801), (300, 400), (150, 200)]
    """
    levels = [gray]
    while min(levels[-1].shape[:2]) // 2 >= MIN_LEVEL_SIDE:
        g = levels[-1]
        h, w = g.shape[:2]
        levels.append(cv2.resize(g[:h - h % 2, :w - w % 2], (w // 2, h // 2), interpolation=cv2.INTER_AREA))
    return levels


def scaled_ellipse(ellipse: Ellipse, factor: float) -> Ellipse:
    """The ellipse in the pixels of an image ``factor`` times as large (pixel centres at
    integers: ``x' = (x + 0.5) factor - 0.5``).

    Examples
    --------
    >>> scaled_ellipse(Ellipse((1.5, 0.5), (2, 1), 0.25), 2).center
    (3.5, 1.5)
    """
    cx, cy = ellipse.center
    return Ellipse(((cx + 0.5) * factor - 0.5, (cy + 0.5) * factor - 0.5),
                   (ellipse.a * factor, ellipse.b * factor), ellipse.angle)


def scaled_points(points: np.ndarray, factor: float) -> np.ndarray:
    """Points in the pixels of an image ``factor`` times as large (as :func:`scaled_ellipse`)."""
    return (np.asarray(points, dtype=float) + 0.5) * factor - 0.5


def level_parameters(p: dict, level: int, shape: tuple[int, int]) -> dict:
    """The detector's parameters at a level (negative: the image enlarged): the same numbers
    in the level's pixels, except the axis range, which is in the image's pixels: ``max_axis``
    (default the image's larger side) and ``min_axis``, which on the coarse levels stays at
    least :data:`SMALLEST_AXIS` pixels of the level (or the given ``min_axis``, if smaller)."""
    q = dict(p)
    largest = float(max(shape)) if p["max_axis"] is None else p["max_axis"]
    q["min_axis"] = max(p["min_axis"] / 2.0**level, min(p["min_axis"], SMALLEST_AXIS))
    q["max_axis"] = max(largest / 2**level, q["min_axis"])
    return q


def sharp(blur: float) -> bool:
    """Whether edges of this width are found on their level."""
    return blur <= SHARP_BLUR


def blob_of_blur(ellipse: Ellipse, blur: float) -> bool:
    """Whether an ellipse is small every way for the width of its edges (:data:`BLUR_RATIO`)."""
    return not (ellipse.b >= BLUR_RATIO * blur or ellipse.a >= BLOB_LENGTH_RATIO * blur)


def median_blurs(edges, point_sets: list[np.ndarray]) -> list[float]:
    """Per point set, the median edge width at the edge pixels nearest to its points (inf
    where there is none within the edge map's reach), all sets at once."""
    if not point_sets:
        return []
    if edges.blur is None or len(edges) == 0:
        return [math.inf] * len(point_sets)
    counts = np.array([len(pts) for pts in point_sets])
    pts = np.concatenate(point_sets)
    h, w = edges.shape
    ids = edges.nearest_ids(np.clip(np.rint(pts[:, 1]), 0, h - 1), np.clip(np.rint(pts[:, 0]), 0, w - 1))
    widths = np.where(ids >= 0, edges.blur[np.maximum(ids, 0)], np.inf)
    owner = np.repeat(np.arange(len(counts)), counts)
    ordered = widths[np.lexsort((widths, owner))]
    start = np.concatenate([[0], np.cumsum(counts)[:-1]])
    last = len(ordered) - 1
    low = ordered[np.minimum(start + np.maximum(counts - 1, 0) // 2, last)]
    high = ordered[np.minimum(start + counts // 2, last)]
    return np.where(counts > 0, 0.5 * (low + high), np.inf).tolist()


def merged(entries: list[tuple], max_iou: float, tolerance: float = 0.0) -> list[tuple]:
    """Entries ``(rank, detection, ...)`` (all in the same pixels) with one of each set of the
    same polarity that overlap by more than ``max_iou`` or whose outlines are everywhere within
    ``tolerance`` of each other (the same edge points support both: two fits of one thin
    ellipse can overlap by less than ``max_iou``): the lowest rank first, then the highest score.

    Centres are looked up in a k-d tree: only detections whose centres are closer than the
    smaller semi-minor axis are compared (two ellipses overlapping by more than 0.5 are).
    """
    entries = sorted(entries, key=lambda e: (e[0], -e[1].score))
    if len(entries) < 2:
        return entries
    centres = np.array([e[1].ellipse.center for e in entries])
    tree = cKDTree(centres)
    largest_b = max(e[1].ellipse.b for e in entries)
    dropped = np.zeros(len(entries), dtype=bool)
    for k, (_, d, *_) in enumerate(entries):
        if dropped[k]:
            continue
        for j in tree.query_ball_point(centres[k], min(d.ellipse.b, largest_b)):
            if j > k and not dropped[j] and _same(d, entries[j][1], max_iou, tolerance):
                dropped[j] = True
    return [e for e, gone in zip(entries, dropped) if not gone]


def _same(first, second, max_iou: float, tolerance: float = 0.0) -> bool:
    if first.polarity != second.polarity:
        return False
    e, f = first.ellipse, second.ellipse
    if math.dist(e.center, f.center) >= min(e.b, f.b):
        return False
    if tolerance > 0 and radial_gap(e, f) <= tolerance:
        return True
    small, big = sorted((e.area, f.area))
    return small > max_iou * big and overlap(e, f) > max_iou


#: Rays of :func:`overlap`.
_RAYS = np.linspace(0.0, 2 * math.pi, 96, endpoint=False)


def overlap(first: Ellipse, second: Ellipse) -> float:
    """Intersection over union of two ellipses that both contain the first one's centre, from
    their radii along 96 rays from it (both are star-shaped about it: the areas are
    ``integral r^2 / 2 dt``); within about 1e-3 of the exact IoU for ellipses this alike.

    Examples
    --------
    >>> e = Ellipse((10, 10), (5, 3), 0.2)
    >>> round(overlap(e, Ellipse((10.2, 10), (5, 3), 0.2)), 2) == round(e.iou(Ellipse((10.2, 10), (5, 3), 0.2)), 2)
    True
    """
    r1, r2 = (_radii(e, first.center) for e in (first, second))
    return float(np.sum(np.minimum(r1, r2) ** 2) / np.sum(np.maximum(r1, r2) ** 2))


def radial_gap(first: Ellipse, second: Ellipse) -> float:
    """Largest difference of the two ellipses' radii along the rays of :func:`overlap` from the
    first one's centre (at least their largest normal distance apart).

    Examples
    --------
    >>> round(radial_gap(Ellipse((10, 10), (50, 3), 0.2), Ellipse((10, 10), (50.5, 3), 0.2)), 1)
    0.5
    """
    return float(np.max(np.abs(_radii(first, first.center) - _radii(second, first.center))))


def _radii(ellipse: Ellipse, origin) -> np.ndarray:
    """Distance from ``origin`` (inside the ellipse) to its boundary along each of :data:`_RAYS`."""
    c, s = math.cos(ellipse.angle), math.sin(ellipse.angle)
    ox, oy = origin[0] - ellipse.center[0], origin[1] - ellipse.center[1]
    px, py = (c * ox + s * oy) / ellipse.a, (-s * ox + c * oy) / ellipse.b
    dx, dy = np.cos(_RAYS - ellipse.angle) / ellipse.a, np.sin(_RAYS - ellipse.angle) / ellipse.b
    qa, qb, qc = dx * dx + dy * dy, px * dx + py * dy, px * px + py * py - 1.0
    return (-qb + np.sqrt(np.maximum(qb * qb - qa * qc, 0.0))) / qa


class Stages(NamedTuple):
    """What the pyramid needs of the single-image detector.

    ``detect(gray, q, explained)`` gives ``(edges, detections)`` of one level with parameters
    ``q``, proposing no ellipse from the edges at the pixels ``explained`` (a boolean image,
    or None); ``refine(seeds, edges, q)`` gives, per seed ``(ellipse, polarity, source)``,
    the detection it becomes on that edge map, or None; ``loose_scores(seeds, edges, q)``
    the share of each seed's perimeter with edge points within twice the tolerance;
    ``rescale(detection, factor)`` moves a detection into the pixels of an image ``factor``
    times as large.
    """

    detect: Callable
    refine: Callable
    loose_scores: Callable
    rescale: Callable


def detect_levels(gray: np.ndarray, p: dict, stages: Stages) -> list:
    """The detections of every level (see the module docstring), in the image's pixels."""
    maps, at = [], []
    for level, image in enumerate(halvings(gray)):
        q = level_parameters(p, level, gray.shape[:2])
        if level and q["max_axis"] <= q["min_axis"]:
            break       # no ellipse in the axis range is large enough for this level
        edges, found = stages.detect(image, q, _explained(at, level, image.shape[:2]))
        maps.append((edges, q))
        at.append(_not_blobs(edges, found))
    final = _refined_down(maps, at, stages, p) + [(0, d, b, 1) for _, d, b in at[0]]
    if gray.shape[0] * gray.shape[1] <= UPSAMPLE_PIXELS:
        final += _doubled(gray, p, stages.detect, at)
    final = [(rank, stages.rescale(d, f) if f != 1 else d, b, f) for rank, d, b, f in final]
    return [d for _, d, _, _ in merged(final, p["duplicate_iou"], p["tolerance"])]


def _not_blobs(edges, found: list) -> list[tuple]:
    """Entries (0, detection, edge width) of the detections that are not blobs of blur."""
    blurs = median_blurs(edges, [d.points for d in found])
    return [(0, d, b) for d, b in zip(found, blurs) if not blob_of_blur(d.ellipse, b)]


def _refined_down(maps: list, at: list[list], stages: Stages, p: dict) -> list[tuple]:
    """Every detection of a level above the image's carried down while the level below
    supports it (``at`` grows as they arrive); returns the entries (level, detection, edge
    width, factor to the image) of those that stop above the image while the level below
    still sees their edges (within twice the tolerance), or sees them too blurred."""
    final = []
    for level in range(len(maps) - 1, 0, -1):
        current = [e for e in merged(at[level], p["duplicate_iou"])
                   if not _found_below(e[1], at[level - 1], p["duplicate_iou"])]
        if not current:
            continue
        edges, q = maps[level - 1]
        seeds = [(scaled_ellipse(d.ellipse, 2), d.polarity, d.source) for _, d, _ in current]
        refined = stages.refine(seeds, edges, q)
        failed = [k for k, r in enumerate(refined) if r is None]
        loose = dict(zip(failed, stages.loose_scores([seeds[k] for k in failed], edges, q)))
        fine = dict(zip(failed, median_blurs(edges, [scaled_points(current[k][1].points, 2) for k in failed])))
        done = [k for k, r in enumerate(refined) if r is not None]
        at[level - 1] += [(0, refined[k], b) for k, b in zip(done, median_blurs(edges, [refined[k].points for k in done]))]
        final += [(level, current[k][1], current[k][2], 2**level) for k in failed
                  if _still_seen(current[k][1], loose[k], p) or not sharp(fine[k])]
    return final


def _still_seen(detection, loose_score: float, p: dict) -> bool:
    """Whether the level below sees a well supported detection's edges, if not within the
    tolerance (an outline less regular than an ellipse at that level's finer pixels)."""
    return loose_score >= p["min_score"] and detection.score >= WELL_SUPPORTED


def _doubled(gray: np.ndarray, p: dict, detect_level, at: list[list]) -> list[tuple]:
    """Entries (rank 0.5, detection, edge width, factor 1/2) of the ellipses found on the image
    doubled in size (bilinear) that the levels ``at`` missed, with ``min_axis`` doubled too."""
    doubled = cv2.resize(gray, None, fx=2, fy=2, interpolation=cv2.INTER_LINEAR)
    q = level_parameters(p, -1, gray.shape[:2])
    edges, found = detect_level(doubled, q, _explained(at, -1, doubled.shape[:2]))
    return [(0.5, d, b, 0.5) for _, d, b in _not_blobs(edges, found)]


def _found_below(detection, finer: list[tuple], max_iou: float) -> bool:
    """Whether the level below found the detection (in this level's pixels) itself."""
    seed = replace(detection, ellipse=scaled_ellipse(detection.ellipse, 2))
    return any(_same(seed, d, max_iou) for _, d, _ in finer
               if math.dist(d.ellipse.center, seed.ellipse.center) < seed.ellipse.b)


def _explained(at: list[list], level: int, shape: tuple[int, int]):
    """The pixels of ``level`` (of ``shape``) within a pixel of the supporting points of the
    detections of the levels ``at`` (None when there are none): their edges are explained
    already, and ``level`` proposes only ellipses the others missed."""
    sets = [scaled_points(d.points, 0.5 ** (level - j)) for j, entries in enumerate(at) for _, d, _ in entries]
    if not sets:
        return None
    pts = np.rint(np.concatenate(sets)).astype(np.intp)
    h, w = shape
    pts = pts[(pts[:, 0] >= 0) & (pts[:, 0] < w) & (pts[:, 1] >= 0) & (pts[:, 1] < h)]
    mask = np.zeros(shape, np.uint8)
    mask[pts[:, 1], pts[:, 0]] = 1
    return cv2.dilate(mask, np.ones((3, 3), np.uint8)).astype(bool)
