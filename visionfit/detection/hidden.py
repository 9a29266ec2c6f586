"""Partly hidden ellipses: outlines that another object covers in part.

An ellipse that a nearer object overlaps shows only part of its outline, and its support
score (the supported fraction of the perimeter) can fall below ``min_score`` although a
person sees it at once: what is missing is exactly where the other object covers it. The
detector therefore accepts, on the image's own level of the pyramid, verified candidates down to
:data:`SEARCH_FRACTION` of ``min_score`` (:class:`HiddenSearch`; the candidates, their refits
and every other test are the same, so the detections at or above ``min_score`` are too). The detections
below ``min_score`` stay out of the pyramid (where they would explain edges and stand for
better detections of the coarser levels) and out of the others' way; one of them is kept
(:func:`with_hidden`) only when

- its visible support is strong and well spread: a score of at least
  :data:`HIDDEN_FRACTION` ``min_score`` (half the perimeter at the default), no unsupported
  stretch longer than half the perimeter (the support spans at least 180 degrees), and an
  RMS residual of at most :data:`HIDDEN_RMS` ``max_rms``;
- it is no small thing: a semi-minor axis of at least :data:`HIDDEN_AXIS` ``min_axis``
  (half the outline of a small ellipse is a short curved arc that many things have);
- its unsupported arc lies where other detections (the occluders) cover it, and that
  covered arc, counted as if it were supported, brings the score up to ``min_score``.
  An occluder counts only where the visible arc meets its outline (support within
  :data:`MEETING_DISTANCE` px of a crossing of the two outlines, at one end of the
  covered arc at least: the other end may be hidden by something else), when the hidden
  ellipse does not lie mostly inside it (at most :data:`MAX_INSIDE` of its outline), and
  when the two are not concentric (centres at least :data:`MIN_CENTRE_OFFSET` of the
  smaller semi-minor axis apart): an inner rim or a relief of a coin lies inside the coin,
  around its centre, and is no hidden ellipse; nor is a visible arc that runs along the
  occluder's own outline (more than :data:`MAX_SHARED` of the supporting points within
  :data:`SHARED_DISTANCE` px of it: a round end of an elongated blob, which its outline
  already explains).

Occluders are the other detections of the same search, hidden ones included: ellipses
that overlap each other (translucent shapes, a pile of coins) each cover a part of the
other. **The image's frame** is an occluder too: a coin or a wheel that runs out of the
picture shows only the part inside it, and a person sees it whole. The outline beyond the
frame (outside the pixels' extent) counts as covered when it is unsupported, at most
:data:`MAX_INSIDE` of the outline, and met by the visible support where the outline leaves
the picture (within :data:`MEETING_DISTANCE` px of a crossing, as for an occluder).

On the benchmark's overlapping family, the partly hidden ellipses that
``min_score=0.4`` finds show 50-66 % of their outline, lie 15-56 % inside their occluder,
with centres 0.6 or more of the smaller semi-minor axis apart; the false ones of the same
search (coins' inner rims and reliefs, at 2x-8x) lie 62-95 % inside it, or are concentric
with it (0.2-0.4), or are small (semi-minor axes of 4-7 px).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from scipy.spatial import cKDTree

from ..geometry.conics import Ellipse

__all__ = ["HIDDEN_AXIS", "HIDDEN_FRACTION", "HIDDEN_RMS", "LOW", "MAX_INSIDE", "MAX_SHARED", "MEETING_DISTANCE",
           "MIN_CENTRE_OFFSET", "SEARCH_FRACTION", "HiddenSearch", "beyond_frame", "covered_fraction", "with_hidden"]

#: Smallest score of a partly hidden ellipse, as a fraction of ``min_score``.
HIDDEN_FRACTION = 0.75

#: Smallest score searched for, as a fraction of ``min_score``.
SEARCH_FRACTION = 0.6

#: Largest RMS residual of a partly hidden ellipse, as a fraction of ``max_rms``.
HIDDEN_RMS = 0.6

#: Smallest semi-minor axis of a partly hidden ellipse, in units of ``min_axis``.
HIDDEN_AXIS = 2.0

#: Largest fraction of a hidden ellipse's outline inside its occluder.
MAX_INSIDE = 0.6

#: Smallest distance between the centres of a hidden ellipse and its occluder, as a
#: fraction of the smaller semi-minor axis.
MIN_CENTRE_OFFSET = 0.5

#: Largest fraction of a hidden ellipse's supporting points within :data:`SHARED_DISTANCE` px of
#: its occluder's outline: a visible arc that runs along it is that outline, not another object's.
MAX_SHARED = 0.25
SHARED_DISTANCE = 1.5

#: Largest distance (px, along the outline) between a crossing with an occluder's outline
#: and the visible support that meets it there.
MEETING_DISTANCE = 4.0

#: Appended to the ``source`` of the candidates that verification accepted only below the given
#: ``min_score`` (:class:`HiddenSearch` takes it off again).
LOW = " (below min_score)"

#: Points sampled along the outline (equal arc lengths).
SAMPLES = 360

#: An outline point is supported when a supporting edge point is this close (px), or within
#: this many times the points' mean spacing along the perimeter if that is larger.
SUPPORT_REACH = 1.5


class HiddenSearch:
    """The pyramid's ``detect`` stage (:class:`~visionfit.detection.pyramid.Stages`) with the
    image itself (the level that is ``gray``) accepting verified candidates down to
    :data:`SEARCH_FRACTION` of ``min_score`` (its candidates still dropped early, before
    their refits, by the pipeline's verification at half of ``cut_score``, the given
    ``min_score``, as always): the detections that verification accepted at ``min_score``
    and that keep it after their final fits go to the pyramid, as without the search; the
    others (their ``source`` marked :data:`LOW` by verification) to :attr:`candidates`.

    Parameters
    ----------
    detect_level : callable
        ``detect_level(image, q, explained)`` -> ``(edges, detections)`` of one level.
    gray : ndarray
        The image the pyramid starts from.
    """

    def __init__(self, detect_level, gray: np.ndarray):
        self.detect_level, self.gray, self.candidates = detect_level, gray, []

    def __call__(self, image: np.ndarray, q: dict, explained=None):
        if image is not self.gray:
            return self.detect_level(image, q, explained)
        low = {**q, "min_score": SEARCH_FRACTION * q["min_score"], "cut_score": q["min_score"]}
        edges, found = self.detect_level(image, low, explained)
        strong = [d for d in found if not d.source.endswith(LOW) and d.score >= q["min_score"]]
        kept = {id(d) for d in strong}
        self.candidates += [replace(d, source=d.source.removesuffix(LOW)) for d in found if id(d) not in kept]
        return edges, strong


def verified(ellipse: Ellipse, support, candidate, p: dict):
    """The pipeline's verification result ``(ellipse, support, candidate)`` of a candidate
    that passed its tests at ``p``, with the candidate's ``source`` marked :data:`LOW` when
    its score is under ``cut_score`` (the given ``min_score``; :class:`HiddenSearch`), or
    None for such a one too small to be a partly hidden ellipse (:data:`HIDDEN_AXIS`) or
    the occluder of one (a small low one is no object in front of a large one).

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> from visionfit.detection.candidates import Candidate
    >>> c = Candidate(Ellipse((0, 0), (30, 20), 0.0), 1, np.zeros(0, int), "arc")
    >>> p = {"min_score": 0.4, "cut_score": 0.66, "min_axis": 4.0}
    >>> verified(c.ellipse, SimpleNamespace(score=0.55), c, p)[2].source
    'arc (below min_score)'
    >>> verified(c.ellipse, SimpleNamespace(score=0.7), c, p)[2].source
    'arc'
    """
    if support.score >= p.get("cut_score", 0.0):
        return ellipse, support, candidate
    if ellipse.b < HIDDEN_AXIS * p["min_axis"]:
        return None
    return ellipse, support, replace(candidate, source=candidate.source + LOW)


def with_hidden(detections: list, candidates: list, p: dict, frame: tuple | None = None) -> list:
    """The ``detections`` that are not ``candidates``, and the candidates among them that are
    partly hidden ellipses (module docstring: some of the outline hidden, by other detections
    or by the edge of the image of shape ``frame`` when given, and the rest enough) and not
    another detection's duplicate (IoU over 0.8), in their order.

    Examples
    --------
    >>> import numpy as np, visionfit as vf
    >>> yy, xx = np.mgrid[0:200, 0:260]
    >>> img = np.full((200, 260), 120.0)
    >>> img[((xx - 100) / 50) ** 2 + ((yy - 100) / 40) ** 2 <= 1] = 40      # behind
    >>> img[((xx - 165) / 45) ** 2 + ((yy - 100) / 45) ** 2 <= 1] = 210     # in front
    >>> sorted(round(d.ellipse.a) for d in vf.detect(img.astype(np.uint8)))
    [45, 50]
    """
    floor, marked = HIDDEN_FRACTION * p["min_score"], {id(d) for d in candidates}
    outlines: dict = {}     # per eligible detection, its outline and which of it is supported (for _covered)
    low = [k for k, d in enumerate(detections) if id(d) in marked and d.score >= floor and _eligible(d, p, outlines)]
    if not low:
        return [d for d in detections if id(d) not in marked]
    centres = np.array([d.ellipse.center for d in detections])
    tree = cKDTree(centres)
    largest = max(d.ellipse.a for d in detections)
    kept = set()
    for k in low:
        d = detections[k]
        near = [detections[j] for j in tree.query_ball_point(centres[k], d.ellipse.a + largest) if j != k]
        same = _SameAs(d.ellipse, [o.ellipse for o in near])
        if any(id(o) not in marked and same(i) for i, o in enumerate(near)):
            continue
        covered = _covered(d.ellipse, d.points, [o.ellipse for i, o in enumerate(near) if not same(i)], outlines[id(d)],
                           frame)
        if covered > 0 and d.score + covered >= p["min_score"]:
            kept.add(k)
    return [d for k, d in enumerate(detections) if id(d) not in marked or k in kept]


def _eligible(d, p: dict, outlines: dict) -> bool:
    """Whether a low detection's support could be that of a partly hidden ellipse (size,
    residual, spread; module docstring); the outline and its support it looked at go to
    ``outlines[id(d)]``."""
    if d.ellipse.b < HIDDEN_AXIS * p["min_axis"] or not d.fit.rms_orthogonal <= HIDDEN_RMS * p["max_rms"]:
        return False
    outline = by_arc_length(d.ellipse, SAMPLES)
    outlines[id(d)] = outline, _supported(d.ellipse, d.points, outline)
    return _longest_run(~outlines[id(d)][1]) <= SAMPLES // 2


def covered_fraction(ellipse: Ellipse, points: np.ndarray, others: list[Ellipse]) -> float:
    """The fraction of the ellipse's outline that has no support from ``points`` and lies
    inside one of the ``others`` that may occlude it (module docstring).

    Examples
    --------
    >>> e = Ellipse((0, 0), (10, 10), 0.0)
    >>> seen = e.sample(200)[e.sample(200)[:, 0] < 5]        # the part left of x = 5
    >>> front = Ellipse((15, 0), (10, 10), 0.0)              # covers e's outline beyond x = 7.5
    >>> round(covered_fraction(e, seen, [front]), 2)
    0.23
    """
    return _covered(ellipse, points, [other for other in others if not _same(other, ellipse)])


def _covered(ellipse: Ellipse, points: np.ndarray, others: list[Ellipse], seen: tuple | None = None,
             frame: tuple | None = None) -> float:
    """:func:`covered_fraction` with ``others`` none of which is the same ellipse (:func:`_same`);
    ``seen``: the outline and which of it is supported, when the caller has them; the image's
    frame (of shape ``frame``, when given) is one more occluder."""
    outline = by_arc_length(ellipse, SAMPLES) if seen is None else seen[0]
    supported = _supported(ellipse, points, outline) if seen is None else seen[1]
    step = ellipse.perimeter / SAMPLES
    reach = max(1, math.ceil(MEETING_DISTANCE / step))
    covered = np.zeros(SAMPLES, dtype=bool) if frame is None else beyond_frame(outline, supported, frame, reach)
    for other in others:
        inside = other.contains(outline)
        hidden = inside & ~supported
        if not hidden.any() or inside.mean() > MAX_INSIDE:
            continue
        if math.dist(ellipse.center, other.center) < MIN_CENTRE_OFFSET * min(ellipse.b, other.b):
            continue
        if np.mean(other.distance(points) <= SHARED_DISTANCE) > MAX_SHARED:
            continue                                  # its visible arc is the occluder's own outline
        crossings = np.flatnonzero(inside != np.roll(inside, 1))
        window = np.arange(-reach - 1, reach + 1)
        if any(supported[(c + window) % SAMPLES].any() for c in crossings):
            covered |= hidden
    return float(covered.mean())


def beyond_frame(outline: np.ndarray, supported: np.ndarray, shape: tuple, reach: int = 1) -> np.ndarray:
    """Per outline point (equal arc lengths, in order), whether the image's frame hides it:
    it lies outside the extent of the pixels of an image of ``shape`` (x from -0.5 to
    width - 0.5, y likewise), is not ``supported``, at most :data:`MAX_INSIDE` of the outline
    lies outside, and supported points lie within ``reach`` samples of where it leaves the image.

    Examples
    --------
    >>> e = Ellipse((50, 90), (30, 30), 0.0)                  # runs out of the bottom of 100 rows
    >>> outline = by_arc_length(e, SAMPLES)
    >>> inside = outline[:, 1] <= 99.5
    >>> round(float(beyond_frame(outline, inside, (100, 120)).mean()), 2)
    0.4
    >>> float(beyond_frame(outline, inside & (outline[:, 1] < 80), (100, 120)).mean())   # support stops short
    0.0
    """
    h, w = shape[:2]
    outside = (outline[:, 0] < -0.5) | (outline[:, 0] > w - 0.5) | (outline[:, 1] < -0.5) | (outline[:, 1] > h - 0.5)
    hidden = outside & ~supported
    if not hidden.any() or outside.mean() > MAX_INSIDE:
        return np.zeros(len(outline), dtype=bool)
    window = np.arange(-reach - 1, reach + 1)
    crossings = np.flatnonzero(outside != np.roll(outside, 1))
    meets = any(supported[(c + window) % len(outline)].any() for c in crossings)
    return hidden if meets else np.zeros(len(outline), dtype=bool)


def _same(first: Ellipse, second: Ellipse) -> bool:
    """Whether two ellipses overlap by more than 0.8 (IoU; computed only for those close
    enough to: centres nearer than the smaller semi-minor axis, semi-major axes within a factor
    of 1.5, areas within one of 0.8, less a margin for the IoU's rounding: the IoU is at most
    the smaller area over the larger)."""
    if math.dist(first.center, second.center) >= min(first.b, second.b):
        return False
    if not 1 / 1.5 <= first.a / second.a <= 1.5:
        return False
    small, big = sorted((first.area, second.area))
    if small < (0.8 - _IOU_ROUNDING) * big:
        return False
    return first.iou(second) > 0.8


#: More than the rounding error of :meth:`~visionfit.geometry.conics.Ellipse.iou`.
_IOU_ROUNDING = 1e-6


class _SameAs:
    """``same(i)``: :func:`_same` of ``others[i]`` and ``ellipse``, computed once each."""

    def __init__(self, ellipse: Ellipse, others: list[Ellipse]):
        self.ellipse, self.others, self.verdicts = ellipse, others, {}

    def __call__(self, i: int) -> bool:
        if i not in self.verdicts:
            self.verdicts[i] = _same(self.others[i], self.ellipse)
        return self.verdicts[i]


def by_arc_length(ellipse: Ellipse, n: int) -> np.ndarray:
    """``n`` points on the ellipse at equal arc lengths, from parameter 0 on.

    Examples
    --------
    >>> (by_arc_length(Ellipse((0, 0), (2, 1), 0.0), 4).round(3) + 0.0).tolist()
    [[2.0, 0.0], [0.0, 1.0], [-2.0, 0.0], [0.0, -1.0]]
    """
    t = np.linspace(0.0, 2 * math.pi, 8 * n, endpoint=False)
    dense = ellipse.sample(8 * n)
    steps = np.hypot(*np.diff(np.vstack([dense, dense[:1]]), axis=0).T)
    length = np.concatenate([[0.0], np.cumsum(steps)])
    wanted = np.interp(np.arange(n) * length[-1] / n, length, np.append(t, 2 * math.pi))
    c, s = math.cos(ellipse.angle), math.sin(ellipse.angle)
    x, y = ellipse.a * np.cos(wanted), ellipse.b * np.sin(wanted)
    return np.column_stack([ellipse.center[0] + x * c - y * s, ellipse.center[1] + x * s + y * c])


def _supported(ellipse: Ellipse, points: np.ndarray, outline: np.ndarray | None = None) -> np.ndarray:
    """Per outline point (default :data:`SAMPLES` at equal arc lengths), whether a supporting
    point is near (:data:`SUPPORT_REACH`)."""
    outline = by_arc_length(ellipse, SAMPLES) if outline is None else outline
    if len(points) == 0:
        return np.zeros(len(outline), dtype=bool)
    reach = SUPPORT_REACH * max(1.0, ellipse.perimeter / len(points))
    return cKDTree(points).query(outline, distance_upper_bound=reach)[0] <= reach


def _longest_run(flags: np.ndarray) -> int:
    """The longest cyclic run of True."""
    if flags.all():
        return len(flags)
    start = int(np.argmin(flags))                      # a False: no run wraps past it
    rolled = np.roll(flags, -start)
    edges = np.diff(np.concatenate([[0], rolled.astype(np.int8), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    return int((ends - starts).max()) if len(starts) else 0
