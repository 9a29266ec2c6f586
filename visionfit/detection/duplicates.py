"""Duplicate removal: of verified ellipses that are one, the best supported is kept.

Two verified ellipses of the same polarity are one when they share at least half of
the smaller one's supporting edge points, or when they are close (centres nearer
than the smaller semi-minor axis, semi-major axes within a factor of two) and
overlap by more than ``max_iou``. They are taken best first, each kept unless it
is one with an ellipse kept already.

Only pairs that can be one are ever compared, so the cost grows with the number of
ellipses, not its square: pairs that share edge points come from the supports'
(edge point, ellipse) incidences sorted by point, and close pairs from a
k-d tree of the centres (each ellipse's semi-minor axis as its search radius,
which contains every centre nearer than the smaller of the two).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree

from .._arrays import positions_in_segments
from ..geometry.conics import Ellipse

__all__ = ["without_duplicates"]


def without_duplicates(found: list[tuple], max_iou: float, n_points: int) -> list[tuple]:
    """The ``(ellipse, support, candidate)`` results that are not duplicates, best first.

    Parameters
    ----------
    found : list of tuple
        ``(ellipse, support, candidate)``: a verified ellipse, its
        :class:`~visionfit.detection.verification.Support` (``score``, ``ids``) and the
        candidate it came from (``polarity``).
    max_iou : float
        Close ellipses of the same polarity overlapping by more than this are one.
    n_points : int
        The number of edge points (the supports' ``ids`` are below it).

    Returns
    -------
    list of tuple
        The kept results by decreasing score (ties in their given order).

    Examples
    --------
    >>> from types import SimpleNamespace as NS
    >>> def result(ellipse, score, ids):
    ...     return (ellipse, NS(score=score, ids=np.array(ids)), NS(polarity=1))
    >>> one = result(Ellipse((10, 10), (5, 4), 0), 0.9, range(0, 20))
    >>> same = result(Ellipse((10.1, 10), (5, 4), 0), 0.95, range(15, 40))
    >>> other = result(Ellipse((40, 10), (5, 4), 0), 0.8, range(50, 70))
    >>> [r[1].score for r in without_duplicates([one, same, other], 0.9, 100)]
    [0.95, 0.8]
    """
    found = sorted(found, key=lambda f: -f[1].score)
    if len(found) < 2:
        return found
    partners = _partners(found, n_points)
    kept = np.zeros(len(found), dtype=bool)
    for j, (ellipse, support, cand) in enumerate(found):
        kept[j] = not any(_same(ellipse, support, found[i][0], found[i][1], shared, max_iou)
                          for i, shared in partners(j)
                          if i < j and kept[i] and found[i][2].polarity == cand.polarity)
    return [f for f, keep in zip(found, kept.tolist()) if keep]


def _partners(found: list[tuple], n_points: int):
    """A function of j giving the (i, shared points) of every result that could be one with
    result j: those sharing supporting points with it, and those whose centre is near."""
    first, second, counts = _sharing(found)
    order = np.argsort(first, kind="stable")
    bounds = np.searchsorted(first[order], np.arange(len(found) + 1)).tolist()
    others, shared = second[order].tolist(), counts[order].tolist()
    centres = np.array([e.center for e, _, _ in found], dtype=float)
    radii = np.array([e.b for e, _, _ in found], dtype=float)
    # a hair wider than the semi-minor axis, so that rounding in the tree loses no pair
    near = cKDTree(centres).query_ball_point(centres, radii * (1 + 1e-9) + 1e-9)

    def partners(j: int):
        lo, hi = bounds[j], bounds[j + 1]
        pairs = dict(zip(others[lo:hi], shared[lo:hi]))
        for i in near[j]:
            pairs.setdefault(i, 0)
        return pairs.items()

    return partners


def _sharing(found: list[tuple]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(i, j, shared) for every ordered pair of different results whose supports share
    ``shared`` > 0 edge points: the supports' (point, result) incidences sorted by point, each
    point's results paired among themselves, and the pairs counted."""
    sizes = [len(s.ids) for _, s, _ in found]
    owner = np.repeat(np.arange(len(found)), sizes)
    ids = np.concatenate([s.ids for _, s, _ in found]).astype(np.int64)
    order = np.argsort(ids, kind="stable")
    ids, owner = ids[order], owner[order]
    last = np.flatnonzero(np.append(ids[1:] != ids[:-1], True))     # each point's last incidence
    later = np.repeat(last, np.diff(np.append(-1, last))) - np.arange(ids.size)    # incidences after it
    one = np.repeat(np.arange(ids.size), later)
    other = one + 1 + positions_in_segments(later)
    a, b = owner[one], owner[other]
    keys, counts = np.unique(np.minimum(a, b) * len(found) + np.maximum(a, b), return_counts=True)
    lo, hi = keys // len(found), keys % len(found)
    return np.concatenate([lo, hi]), np.concatenate([hi, lo]), np.concatenate([counts, counts])


def _same(first: Ellipse, first_support, second: Ellipse, second_support, shared: int, max_iou: float) -> bool:
    """Whether two detections are one: ``shared`` supporting points are half the smaller
    support, or they are close and overlap by more than ``max_iou``."""
    if shared >= 0.5 * min(first_support.ids.size, second_support.ids.size):
        return True
    if not _near(first, second):
        return False
    small, big = sorted((first.area, second.area))
    # IoU <= (smaller area) / (larger area): the exact IoU only when that bound allows it
    return small > max_iou * big and first.iou(second) > max_iou


def _near(first: Ellipse, second: Ellipse) -> bool:
    """Whether the two could overlap much: similar size and centres closer than the smaller's minor axis."""
    return (math.dist(first.center, second.center) < min(first.b, second.b)
            and 0.5 < first.a / second.a < 2.0)
