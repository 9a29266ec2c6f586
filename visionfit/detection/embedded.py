"""Repeated embedded shapes: the letter bowls of text are not ellipses.

A letter's bowl or counter ('e', 'a', 'o', 'd', 'g', ...) is ellipse-shaped enough at
small sizes to pass every test of a single detection: its outline is supported all round,
fits within a fraction of a pixel and has a sharp edge. A person still does not call it
an ellipse, for two reasons taken together:

* **Embedded**: the outline is not a shape of its own. Its edge continues into the rest
  of the glyph (the stem of 'a' or 'd', the tail of 'g', the notch and bar of 'e': edge
  points connected to the ellipse's support, one chain of edge pixels, that leave the
  ellipse), or it encloses an edge nothing explains (the counter of 'a', 'e' or 'o');
  either :data:`JOINED` of its perimeter or more (:func:`embedding`). A dot of a
  calibration grid, a coin among coins or a hole in a plate is *isolated*: its edge
  closes on itself, and what touches or fills it is other detected ellipses (edges within
  :data:`EXPLAINED` of another detection are explained and do not count) or the inner
  side of a ring (an inner edge parallel to the outline all round, see :func:`_parallel`).
* **Repeated**: text is many copies of a few glyphs, so the bowls come in crowds of
  near-identical ellipses (both semi-axes within a factor ``1 +`` :data:`SIMILAR`), at least :data:`CROWD`
  of them in one image; a few similar objects joined to their surroundings are a scene
  (the capacitors of a circuit board, a cluster of overlapping discs).

A crowd of at least :data:`CROWD` similar detections in which fewer than
:data:`ISOLATED_SHARE` are isolated is a pattern of glyphs, and all its members are
removed (the share is measured on at most :data:`SAMPLE` members). An embedded ellipse
that is not one of a crowd (a pupil against its eyelids, a wheel against its fork) is
kept, and so is every crowd whose members mostly stand alone (dot grids, coins, rings).

The test is scale-free: each crowd member is looked at in a window of :data:`WINDOW`
semi-major axes around it, reduced (area averaging) so that its semi-minor axis is at most
:data:`REFERENCE_AXIS` pixels, on the Canny edges of that window at a quarter and a half
of the member's own edge strength, with ``detect``'s sigma; the joined length is in units
of the perimeter. At that reduced size a glyph's stem is as wide as its bowl, while the
fine relief of a large object (the face of a coin, joined to its rim at full size) is
averaged away. Only crowd members are looked at, so images without crowds cost nothing,
and each is looked at once for this rule and the text rows' (:mod:`~visionfit.detection.text_lines`).
On the benchmark's text pages the stage removes 666 of 683 detections (the rest are
closed blobs of blurred small letters); it removes none of the detections of the other
families or of ``data.coins()`` at 0.25x-8x. A crowd of ten or more similar ellipses that
each enclose undetected structure or join other contour (buttons whose holes are too
small to be detected, say) is taken for text: that is the rule's price.

It imports the detection room's edges and plausibility modules, the geometry room's Ellipse and the
package's array helpers.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from scipy.spatial import cKDTree

from .._arrays import median
from ..geometry.conics import Ellipse
from .edges import gradient, magnitude, thresholded_points
from .plausibility import sampled

__all__ = ["CROWD", "ISOLATED_SHARE", "SIMILAR", "embedding", "glyphs", "isolation", "without_glyph_crowds"]

#: Smallest number of similar detections that make a crowd.
CROWD = 10

#: Detections are similar when both semi-axes agree within a factor of one plus this.
SIMILAR = 0.1

#: A crowd with a smaller share of isolated members is removed.
ISOLATED_SHARE = 0.5

#: Edges inside an ellipse in this share of the sectors around it, at depths varying by
#: at most this share of their mean, are the inner side of a ring, not a letter's counter.
RING_COVERAGE = 0.75
RING_SPREAD = 0.25

#: The isolated share of a crowd is measured on about this many of its members at most
#: (see :func:`_crowd_samples`).
SAMPLE = 32

#: The test looks at an ellipse in a window reduced so that its semi-minor axis is at most
#: this many pixels: the size of the small letters of text, where a glyph's stem or tail
#: is as wide as its bowl, while the fine relief of a larger object (the face of a coin)
#: is averaged away, as it is for a person looking at the ellipse as a whole.
REFERENCE_AXIS = 8.0

#: Edge points this far (pixels) from the ellipse are off it.
OFF = 1.5

#: Edge points this close (pixels) to another detection are explained by it.
EXPLAINED = 1.5

#: The window reaches this many semi-major axes from the centre.
WINDOW = 2.0

#: Unexplained off-ellipse edge connected to the support, in perimeters, that makes an
#: outline embedded.
JOINED = 0.1


def without_glyph_crowds(detections: list, gray: np.ndarray, sigma: float, isolated=None) -> list:
    """The detections less the members of crowds of similar, mostly embedded ones
    (``isolated``: their :func:`isolation`, made here when not given).

    Examples
    --------
    >>> import numpy as np
    >>> from visionfit import detect
    >>> img = np.full((120, 200), 200.0)
    >>> yy, xx = np.mgrid[0:120, 0:200]
    >>> for cx in range(20, 200, 30):
    ...     for cy in range(20, 120, 30):
    ...         img[np.hypot(xx - cx, yy - cy) <= 7] = 40.0
    >>> len(detect(img))      # a grid of isolated dots stays
    24
    """
    if len(detections) < CROWD:
        return detections
    samples = _crowd_samples(np.array([d.ellipse.semi_axes for d in detections]))
    if all(sample is None for sample in samples):
        return detections
    isolated = isolation(detections, gray, sigma) if isolated is None else isolated
    removed = {k for k, sample in enumerate(samples) if sample is not None and glyphs(sample, isolated)}
    return [d for k, d in enumerate(detections) if k not in removed]


def isolation(detections: list, gray: np.ndarray, sigma: float):
    """A function of a detection's index: whether it is isolated (not embedded among the
    others, see :func:`embedding`), computed once per detection when first asked."""
    boxes = _boxes(detections)
    cache: dict = {}

    def isolated(j: int) -> bool:
        if j not in cache:
            near = [detections[i].ellipse for i in _meeting(boxes, detections[j].ellipse) if i != j]
            cache[j] = not _embedding(detections[j], near, gray, sigma)["embedded"]
        return cache[j]

    return isolated


def glyphs(sample: np.ndarray, isolated) -> bool:
    """Whether fewer than :data:`ISOLATED_SHARE` of a crowd's sample are isolated, looking at
    its members only until that is decided."""
    needed = ISOLATED_SHARE * len(sample)
    alone = 0
    for seen, j in enumerate(sample):
        alone += isolated(int(j))
        if alone >= needed:
            return False
        if alone + len(sample) - seen - 1 < needed:
            return True
    return True


def _crowd_samples(axes: np.ndarray) -> list:
    """Per detection, None when fewer than :data:`CROWD` detections (itself included) are
    similar to it (both semi-axes within a factor ``1 + SIMILAR``), else some of those: at
    most about :data:`SAMPLE`, the ones whose rank in the order of sizes is a multiple of
    a power of two, so that the crowds of similar detections share their samples."""
    logs = np.log(axes)
    radius = math.log1p(SIMILAR)
    counts = cKDTree(logs).query_ball_point(logs, radius, p=np.inf, return_length=True)
    rank = np.empty(len(axes), dtype=np.intp)
    rank[np.argsort(axes[:, 0], kind="stable")] = np.arange(len(axes))
    steps = np.left_shift(1, np.maximum(0, np.ceil(np.log2(np.maximum(counts, 1) / SAMPLE))).astype(int))
    out: list = [None] * len(axes)
    for step in np.unique(steps[counts >= CROWD]):
        members = np.flatnonzero(rank % step == 0)
        ask = np.flatnonzero((counts >= CROWD) & (steps == step))
        found = cKDTree(logs[members]).query_ball_point(logs[ask], radius, p=np.inf)
        for k, hits in zip(ask, found):
            out[k] = members[np.sort(hits)] if hits else np.array([k])
    return out


def _boxes(detections: list) -> np.ndarray:
    """(K, 4) bounding squares of the detections: x and y of the centre less and plus ``a``."""
    c = np.array([d.ellipse.center for d in detections], dtype=float).reshape(-1, 2)
    a = np.array([d.ellipse.a for d in detections], dtype=float)
    return np.column_stack([c[:, 0] - a, c[:, 1] - a, c[:, 0] + a, c[:, 1] + a])


def _meeting(boxes: np.ndarray, e) -> np.ndarray:
    """Indices of the boxes that meet the window of ellipse ``e`` (see :func:`_window`)."""
    reach = WINDOW * e.a + 4
    x, y = e.center
    return np.flatnonzero((boxes[:, 2] >= x - reach) & (boxes[:, 0] <= x + reach)
                          & (boxes[:, 3] >= y - reach) & (boxes[:, 1] <= y + reach))


def embedding(detection, detections: list, gray: np.ndarray, sigma: float) -> dict:
    """How far a detection's outline is embedded in other contour (see the module text).

    Returns the unexplained off-ellipse edge connected to its support (``joined``) and
    inside it (``inner``), in perimeters, in the reduced window, and whether the outline
    counts as embedded (either at least :data:`JOINED`).

    Examples
    --------
    >>> import numpy as np
    >>> from visionfit import detect
    >>> yy, xx = np.mgrid[0:80, 0:80]
    >>> img = np.where(np.hypot(xx - 40, yy - 40) <= 10, 40.0, 200.0)
    >>> dets = detect(img)
    >>> embedding(dets[0], dets, img.astype(np.float32), 1.0)["embedded"]
    False
    """
    others = [d for d in detections if d is not detection]
    near = [others[k].ellipse for k in _meeting(_boxes(others), detection.ellipse)] if others else []
    return _embedding(detection, near, gray, sigma)


def _embedding(detection, near: list, gray: np.ndarray, sigma: float) -> dict:
    """:func:`embedding` given the other detections' ellipses that meet its window (``near``)."""
    x0, y0, crop = _window(gray, detection.ellipse)
    none = {"joined": 0.0, "inner": 0.0, "embedded": False}
    if crop is None:
        return none
    f = max(1.0, detection.ellipse.b / REFERENCE_AXIS)
    if f > 1.0:
        crop = cv2.resize(crop, (max(8, round(crop.shape[1] / f)), max(8, round(crop.shape[0] / f))),
                          interpolation=cv2.INTER_AREA)
    e = _local(detection.ellipse, x0, y0, f)
    gx, gy = gradient(crop, sigma)
    mag = magnitude(gx, gy)
    own = _strength(mag, e)
    if not own > 0:
        return none
    pixels, points = thresholded_points(gx, gy, 0.25 * own, 0.5 * own, mag)
    if len(points) == 0:
        return none
    px, py = points[:, 0], points[:, 1]
    dist, u, v = _signed_distance(e, px, py)
    explained = _explained(near, px, py, x0, y0, f)
    half_width = 0.5 * (detection.width or 0.0) / f      # a stroke's own two edges
    off = (np.abs(dist) > OFF + half_width) & ~explained
    support = np.abs(dist) <= 1.0 + half_width
    joined = np.count_nonzero(off & _connected(pixels, gx.shape, support)) / e.perimeter
    inside = off & (dist < 0)
    ring = _parallel(u[inside], v[inside], dist[inside])
    inner = 0.0 if ring else np.count_nonzero(inside) / e.perimeter
    return {"joined": joined, "inner": inner, "embedded": bool(joined >= JOINED or inner >= JOINED)}


def _explained(ellipses: list, x: np.ndarray, y: np.ndarray, x0: int, y0: int, f: float) -> np.ndarray:
    """Per point (in the window at ``x0, y0`` reduced ``f`` times, see :func:`_local`), whether it lies
    within :data:`EXPLAINED` of one of the ellipses (in the image's pixels)."""
    if not ellipses:
        return np.zeros(len(x), dtype=bool)
    table = np.array([(*_local_parts(e, x0, y0, f), math.cos(e.angle), math.sin(e.angle)) for e in ellipses])
    cx, cy, a, b, ca, sa = (table[:, j:j + 1] for j in range(6))
    return (np.abs(_first_order_distance(cx, cy, a, b, ca, sa, x, y)[0]) <= EXPLAINED).any(axis=0)


def _parallel(u: np.ndarray, v: np.ndarray, dist: np.ndarray) -> bool:
    """Whether edge points inside an ellipse (``u``, ``v``: their coordinates in its frame, in
    units of its semi-axes; ``dist``: their signed distances) are the inner side of a ring: in
    at least :data:`RING_COVERAGE` of 16 sectors around it, at depths that vary by at most
    :data:`RING_SPREAD` of their mean or a pixel."""
    if len(dist) == 0:
        return False
    t = np.arctan2(v, u)
    sector = ((t + math.pi) / (2 * math.pi) * 16).astype(int) % 16
    depths = [median(dist[sector == k]) for k in np.unique(sector)]
    return len(depths) >= RING_COVERAGE * 16 and np.ptp(depths) <= max(1.0, -RING_SPREAD * np.mean(depths))


def _local(e, x0: int, y0: int, f: float) -> Ellipse:
    """The ellipse in the pixels of the window at ``x0, y0`` reduced ``f`` times."""
    cx, cy, a, b = _local_parts(e, x0, y0, f)
    return Ellipse._trusted((cx, cy), (a, b), e.angle)


def _local_parts(e, x0: int, y0: int, f: float) -> tuple[float, float, float, float]:
    """Centre x, y and semi-axes of :func:`_local`."""
    return (e.center[0] - x0 + 0.5) / f - 0.5, (e.center[1] - y0 + 0.5) / f - 0.5, e.a / f, e.b / f


def _window(gray: np.ndarray, e):
    """(x0, y0, crop) of the gray image within :data:`WINDOW` semi-major axes of the
    centre (plus the smoothing's margin), or crop None when it is too small."""
    h, w = gray.shape[:2]
    reach = WINDOW * e.a + 4
    x0, x1 = max(0, int(e.center[0] - reach)), min(w, math.ceil(e.center[0] + reach) + 1)
    y0, y1 = max(0, int(e.center[1] - reach)), min(h, math.ceil(e.center[1] + reach) + 1)
    if x1 - x0 < 8 or y1 - y0 < 8:
        return x0, y0, None
    crop = gray[y0:y1, x0:x1]
    return x0, y0, np.ascontiguousarray(crop if crop.ndim == 2 else crop.mean(axis=2), dtype=np.float32)


def _strength(mag: np.ndarray, e) -> float:
    """Median gradient magnitude on the ellipse, the largest within a pixel across it."""
    return median(np.max(sampled(mag, e, (-1.0, -0.5, 0.0, 0.5, 1.0)), axis=0))


def _signed_distance(e, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Signed distance (pixels, negative inside) of points to an ellipse, to first order (see
    :func:`_first_order_distance`), and the points' coordinates in its frame in units of its
    semi-axes."""
    return _first_order_distance(e.center[0], e.center[1], e.a, e.b, math.cos(e.angle), math.sin(e.angle), x, y)


def _first_order_distance(cx, cy, a, b, ca, sa, x, y) -> tuple:
    """``F / |grad F|`` of ``F = u^2 + v^2 - 1``, ``(u, v)`` the points ``(x, y)`` in the frame of
    the ellipse (centre ``cx, cy``, semi-axes ``a, b``, cosine and sine ``ca, sa`` of its angle)
    in units of its semi-axes, and ``u``, ``v``: exact on the ellipse, and within a few
    percent at the distances of a pixel or two that it decides. Parameters broadcast."""
    dx, dy = x - cx, y - cy
    u, v = (ca * dx + sa * dy) / a, (-sa * dx + ca * dy) / b
    return (u * u + v * v - 1) / (2 * np.sqrt((u / a) ** 2 + (v / b) ** 2) + 1e-12), u, v


def _connected(pixels: np.ndarray, shape: tuple[int, int], seeds: np.ndarray) -> np.ndarray:
    """Per edge pixel (rows of ``pixels``, x y, in an image of ``shape``), whether it is 8-connected
    through edge pixels to a seed's."""
    if not seeds.any():
        return np.zeros(len(pixels), dtype=bool)
    flat = pixels[:, 1] * shape[1] + pixels[:, 0]
    mask = np.zeros(shape, np.uint8)
    mask.ravel()[flat] = 1
    count, labels = cv2.connectedComponents(mask, connectivity=8)
    own = labels.ravel().take(flat)
    reached = np.zeros(count, dtype=bool)
    reached[own[seeds]] = True
    return reached[own]
