"""Letter bowls on one line of text: a row of similar, embedded ellipses is not ellipses.

A line of text has too few bowls ('o', 'e', 'a', 'g', 'd' ...) for the crowd rule of
:mod:`~visionfit.detection.embedded` (it needs :data:`~visionfit.detection.embedded.CROWD`
similar ones in the whole image), but the bowls it has share what makes a line of text:
the same letter height and a common baseline, one after the other along the line. A
**row** is a chain of detections, each within :data:`ROW_GAP` semi-minor axes of the next
along the row's direction and side by side (at least the sum of their semi-minor axes apart
along it: letters do not overlap), whose centres differ in height by at most
:data:`ROW_OFFSET` of their semi-minor axes and whose semi-minor axes agree within a factor
:data:`ROW_SIZE` (a 'g' and an 'a' of one font). A row of at least :data:`ROW_CROWD`
detections at as many distinct places (the two edges of one drawn outline are one place) of
which fewer than :data:`~visionfit.detection.embedded.ISOLATED_SHARE` are isolated (the test
of :func:`~visionfit.detection.embedded.embedding`: the outline closes on itself, nothing
unexplained inside it) is a line of glyphs, and all its members are removed. A row of dots,
coins or washers stands alone and stays, and so does a row of fewer than
:data:`ROW_CROWD`. Rows are looked for along directions :data:`ROW_ANGLE_STEP` degrees
apart: the image's rows and its columns (text turned a quarter turn: the side of a box, a
book's spine, as common in photographs as level text). Each pair of similar neighbours is
tried only along the directions within the angle its height tolerance subtends at its
distance. Slanted rows are not looked for: tried in 2-degree steps, they removed nothing
on the benchmark, but on scikit-image's ``binary_blobs`` they took 7 of 14 detections,
round lobes of similar size that, with every direction allowed, line up in fours somewhere
within the reach of :data:`ROW_GAP` by chance.

It imports the detection room's counters, embedded and final_corrections modules.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from .counters import without_counters
from .embedded import SAMPLE, glyphs, isolation, without_glyph_crowds
from .final_corrections import spread

__all__ = ["ROW_ANGLE_STEP", "ROW_CROWD", "ROW_GAP", "ROW_OFFSET", "ROW_SIZE", "text_rows", "without_letters", "without_text_rows"]

#: Smallest number of detections that make a row.
ROW_CROWD = 4

#: Neighbours on a row are at most this many semi-minor axes apart (the larger of the two).
ROW_GAP = 12.0

#: Their centres differ in height by at most this share of their mean semi-minor axis.
ROW_OFFSET = 0.75

#: Their semi-minor axes agree within this factor.
ROW_SIZE = 1.5

#: Rows are looked for along directions this many degrees apart (0: the image's rows, 90 its columns).
ROW_ANGLE_STEP = 90.0


def without_letters(detections: list, gray: np.ndarray, sigma: float) -> list:
    """The detections less glyph crowds (:func:`~visionfit.detection.embedded.without_glyph_crowds`),
    then text rows (:func:`without_text_rows`), each detection's isolation tested once for both
    while the first removes nothing, then the loops of single glyphs
    (:func:`~visionfit.detection.counters.without_counters`).

    Examples
    --------
    >>> import cv2
    >>> from visionfit import detect
    >>> line = np.full((80, 620), 230, np.uint8)
    >>> _ = cv2.putText(line, "Region-based segmentation", (10, 55), cv2.FONT_HERSHEY_SIMPLEX, 1.0, 20, 1, cv2.LINE_AA)
    >>> detect(cv2.GaussianBlur(line, (0, 0), 0.8))      # no letter bowls
    []
    """
    isolated = isolation(detections, gray, sigma)
    kept = without_glyph_crowds(detections, gray, sigma, isolated)
    kept = without_text_rows(kept, gray, sigma, isolated if len(kept) == len(detections) else None)
    return without_counters(kept, gray)


def without_text_rows(detections: list, gray: np.ndarray, sigma: float, isolated=None) -> list:
    """The detections less the members of rows of similar, mostly embedded ones (``isolated``:
    their :func:`~visionfit.detection.embedded.isolation`, made here when not given).

    Examples
    --------
    >>> import numpy as np
    >>> from visionfit import detect
    >>> img = np.full((60, 240), 200.0)
    >>> yy, xx = np.mgrid[0:60, 0:240]
    >>> for cx in range(30, 240, 40):
    ...     img[np.hypot(xx - cx, yy - 30) <= 8] = 40.0
    >>> len(detect(img))      # a row of isolated dots stays
    6
    """
    rows = text_rows(detections)
    if not rows:
        return detections
    isolated = isolation(detections, gray, sigma) if isolated is None else isolated
    removed: set = set()
    for row in rows:
        if glyphs(spread(row, SAMPLE), isolated):
            removed.update(int(k) for k in row)
    return [d for k, d in enumerate(detections) if k not in removed]


def text_rows(detections: list) -> list:
    """Index arrays of the rows (see the module text) of at least :data:`ROW_CROWD` detections.

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> from visionfit import Ellipse
    >>> dets = [SimpleNamespace(ellipse=Ellipse((20.0 * k, 50.0 + k % 2), (6, 5), 0)) for k in range(5)]
    >>> [r.tolist() for r in text_rows(dets)]
    [[0, 1, 2, 3, 4]]
    """
    if len(detections) < ROW_CROWD:
        return []
    centres = np.array([d.ellipse.center for d in detections], dtype=float).reshape(-1, 2)
    b = np.array([d.ellipse.b for d in detections], dtype=float)
    found = cKDTree(centres).query_ball_point(centres, ROW_GAP * b)
    i = np.repeat(np.arange(len(found)), [len(f) for f in found])
    j = np.concatenate([np.asarray(f, dtype=np.intp) for f in found])
    pair = (i != j) & (np.maximum(b[i], b[j]) <= ROW_SIZE * np.minimum(b[i], b[j]))
    i, j = np.unique(np.sort(np.column_stack([i[pair], j[pair]]), axis=1), axis=0).T.reshape(2, -1)
    rows: list = []
    seen: set = set()
    for step, pi, pj in _pairs_by_direction(centres, b, i, j):
        angle = math.radians(step * ROW_ANGLE_STEP)
        along = centres @ np.array([math.cos(angle), math.sin(angle)])
        linked = _neighbours(centres, b, pi, pj, angle)
        for row in _rows_of(pi[linked], pj[linked], len(b)):
            if _places(along[row], b[row]) >= ROW_CROWD and (key := tuple(row.tolist())) not in seen:
                seen.add(key)
                rows.append(row)
    return rows


def _pairs_by_direction(centres: np.ndarray, b: np.ndarray, i: np.ndarray, j: np.ndarray):
    """Per direction (its index, a multiple of :data:`ROW_ANGLE_STEP` degrees, 0 the image's
    rows) the pairs i, j whose line may lie within :data:`ROW_OFFSET` of it: those whose
    joining direction differs from it by at most the angle that offset subtends at their
    distance. Directions with fewer than ``ROW_CROWD - 1`` such pairs are left out."""
    d = centres[j] - centres[i]
    dist = np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-9)
    theta = np.degrees(np.arctan2(d[:, 1], d[:, 0])) % 180.0
    spread = np.degrees(np.arcsin(np.minimum(1.0, ROW_OFFSET * 0.5 * (b[i] + b[j]) / dist)))
    lo, hi = np.ceil((theta - spread) / ROW_ANGLE_STEP), np.floor((theta + spread) / ROW_ANGLE_STEP)
    counts = (hi - lo + 1).astype(np.intp)
    owner = np.repeat(np.arange(len(i)), counts)
    steps = (np.repeat(lo.astype(np.intp), counts) + np.arange(len(owner)) - np.repeat(np.cumsum(counts) - counts, counts))
    steps %= round(180.0 / ROW_ANGLE_STEP)
    order = np.argsort(steps, kind="stable")
    steps, owner = steps[order], owner[order]
    bounds = np.flatnonzero(np.diff(steps)) + 1
    for group in np.split(np.arange(len(steps)), bounds):
        if len(group) >= ROW_CROWD - 1:
            yield int(steps[group[0]]), i[owner[group]], j[owner[group]]


def _rows_of(i: np.ndarray, j: np.ndarray, n: int) -> list:
    """Index arrays of the connected groups of at least :data:`ROW_CROWD` of ``n`` nodes joined by the pairs i, j."""
    if len(i) < ROW_CROWD - 1:
        return []
    graph = coo_matrix((np.ones(len(i)), (i, j)), shape=(n, n))
    count, labels = connected_components(graph, directed=False)
    sizes = np.bincount(labels, minlength=count)
    return [np.flatnonzero(labels == lab) for lab in np.flatnonzero(sizes >= ROW_CROWD)]


def _places(x: np.ndarray, b: np.ndarray) -> int:
    """How many distinct places along the row the centres take: steps of at least the
    smallest semi-minor axis between neighbours in order."""
    return 1 + int(np.count_nonzero(np.diff(np.sort(x)) >= b.min()))


def _neighbours(centres: np.ndarray, b: np.ndarray, i: np.ndarray, j: np.ndarray, angle: float = 0.0) -> np.ndarray:
    """Whether the detections i and j (index arrays, of similar size: :func:`text_rows` pairs only
    those) are next to each other on a line of text running in the direction ``angle`` (radians;
    0 along the image's rows)."""
    d = centres[j] - centres[i]
    c, s = math.cos(angle), math.sin(angle)
    level = np.abs(c * d[:, 1] - s * d[:, 0]) <= ROW_OFFSET * 0.5 * (b[i] + b[j])
    dx = np.abs(c * d[:, 0] + s * d[:, 1])
    apart = (dx <= ROW_GAP * np.maximum(b[i], b[j])) & (dx >= b[i] + b[j])
    return level & apart
