"""Letter bowls on one line of text: a row of similar, embedded ellipses is not ellipses.

A line of text has too few bowls ('o', 'e', 'a', 'g', 'd' ...) for the crowd rule of
:mod:`~visionfit.detection.embedded` (it needs :data:`~visionfit.detection.embedded.CROWD`
similar ones in the whole image), but the bowls it has share what makes a line of text:
the same letter height and a common baseline, one after the other along the line. A
**row** is a chain of detections, each within :data:`ROW_GAP` semi-minor axes of the next
along the image's rows and side by side (at least the sum of their semi-minor axes apart
along them: letters do not overlap), whose centres differ in height by at most
:data:`ROW_OFFSET` of their semi-minor axes and whose semi-minor axes agree within a factor
:data:`ROW_SIZE` (a 'g' and an 'a' of one font). A row of at least :data:`ROW_CROWD`
detections at as many distinct places (the two edges of one drawn outline are one place) of
which fewer than :data:`~visionfit.detection.embedded.ISOLATED_SHARE` are isolated (the test
of :func:`~visionfit.detection.embedded.embedding`: the outline closes on itself, nothing
unexplained inside it) is a line of glyphs, and all its members are removed. A row of dots,
coins or washers stands alone and stays, and so does a row of fewer than
:data:`ROW_CROWD`. Lines of text are taken along the image's rows (text turned by more
than a few degrees is not looked for).

It imports the detection room's embedded and final_corrections modules.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from .embedded import SAMPLE, glyphs, isolation, without_glyph_crowds
from .final_corrections import spread

__all__ = ["ROW_CROWD", "ROW_GAP", "ROW_OFFSET", "ROW_SIZE", "text_rows", "without_letters", "without_text_rows"]

#: Smallest number of detections that make a row.
ROW_CROWD = 4

#: Neighbours on a row are at most this many semi-minor axes apart (the larger of the two).
ROW_GAP = 12.0

#: Their centres differ in height by at most this share of their mean semi-minor axis.
ROW_OFFSET = 0.75

#: Their semi-minor axes agree within this factor.
ROW_SIZE = 1.5


def without_letters(detections: list, gray: np.ndarray, sigma: float) -> list:
    """The detections less glyph crowds (:func:`~visionfit.detection.embedded.without_glyph_crowds`)
    and then text rows (:func:`without_text_rows`), each detection's isolation tested once
    for both while the first removes nothing.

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
    return without_text_rows(kept, gray, sigma, isolated if len(kept) == len(detections) else None)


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
    keep = (i != j) & _neighbours(centres, b, i, j)
    n = len(detections)
    graph = coo_matrix((np.ones(np.count_nonzero(keep)), (i[keep], j[keep])), shape=(n, n))
    count, labels = connected_components(graph, directed=False)
    sizes = np.bincount(labels, minlength=count)
    rows = [np.flatnonzero(labels == lab) for lab in np.flatnonzero(sizes >= ROW_CROWD)]
    return [r for r in rows if _places(centres[r, 0], b[r]) >= ROW_CROWD]


def _places(x: np.ndarray, b: np.ndarray) -> int:
    """How many distinct places along the row the centres take: steps of at least the
    smallest semi-minor axis between neighbours in order."""
    return 1 + int(np.count_nonzero(np.diff(np.sort(x)) >= b.min()))


def _neighbours(centres: np.ndarray, b: np.ndarray, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """Whether the detections i and j (index arrays) are next to each other on a line of text."""
    size = np.maximum(b[i], b[j]) <= ROW_SIZE * np.minimum(b[i], b[j])
    level = np.abs(centres[i, 1] - centres[j, 1]) <= ROW_OFFSET * 0.5 * (b[i] + b[j])
    dx = np.abs(centres[i, 0] - centres[j, 0])
    apart = (dx <= ROW_GAP * np.maximum(b[i], b[j])) & (dx >= b[i] + b[j])
    return size & level & apart
