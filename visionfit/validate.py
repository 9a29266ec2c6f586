"""Validation of an ellipse against the edge map.

The ellipse is sampled at least once per pixel of arc length. A sample is
*supported* when an edge point lies within ``tolerance`` pixels of it across the
curve (and within one pixel along it) and that point's gradient agrees with the
ellipse's normal: within ``angle_tolerance`` and with the ellipse's polarity
(gradient pointing out of a dark ellipse, into a bright one). The score is the
supported fraction of the perimeter; the angular coverage is the fraction of
the ellipse's sectors that have support at all. Support only counts in runs of
at least ``min_run`` pixels of perimeter (gaps of up to ``GAP`` samples bridged):
scattered texture edges that happen to touch an ellipse here and there do not
make it an ellipse. Lookups go through the edge map's nearest-edge-point map
(one probe per sample for tolerances up to a pixel, three along the normal
beyond), vectorised over samples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .edges import EdgeMap
from .ellipse import Ellipse

#: Sectors (equal parameter ranges) counted for angular coverage.
SECTORS = 24
#: Unsupported gaps of at most this many samples (about a pixel each) do not break a run.
GAP = 2
#: Default shortest run of support that counts, pixels of perimeter.
MIN_RUN = 10.0


@dataclass
class Support:
    """How well an ellipse is backed by the edge map.

    ``score`` is the supported fraction of the perimeter, ``coverage`` the fraction
    of sectors with support, ``ids`` the supporting edge points, ``supported`` and
    ``weights`` the per-sample support and arc-length weight.
    """

    score: float
    coverage: float
    ids: np.ndarray
    supported: np.ndarray
    weights: np.ndarray


def _samples(ellipse: Ellipse):
    """Sample parameters, points, outward unit normals and arc-length weights."""
    a, b = ellipse.semi_axes
    m = max(24, int(math.ceil(2 * math.pi * a)))
    t = np.linspace(0.0, 2 * math.pi, m, endpoint=False)
    c, s = np.cos(t), np.sin(t)
    rot = ellipse._rotation()
    pts = np.column_stack([a * c, b * s]) @ rot.T + np.asarray(ellipse.center)
    normal = np.column_stack([b * c, a * s])
    speed = np.hypot(normal[:, 0], normal[:, 1])
    normal = (normal / speed[:, None]) @ rot.T
    return t, pts, normal, speed


#: Probes per sample, as offsets along the ellipse normal in pixels, by tolerance.
_PROBES = {1: np.array([0.0]), 2: np.array([-1.0, 0.0, 1.0])}


def support(ellipse: Ellipse, polarity: int, edges: EdgeMap, tolerance: float = 1.0,
            angle_tolerance: float = math.radians(20.0), min_run: float = MIN_RUN) -> Support:
    """Perimeter support of ``ellipse`` in ``edges`` (see the module docstring).

    ``polarity`` is +1 for an ellipse darker than its surroundings (gradients
    point out of it), -1 for a brighter one, 0 to accept either.

    Examples
    --------
    >>> import numpy as np
    >>> from visionfit.edges import detect_edges
    >>> yy, xx = np.mgrid[0:80, 0:80]
    >>> img = (255 * ((xx - 40.0) ** 2 + (yy - 40.0) ** 2 <= 400)).astype(np.float32)
    >>> s = support(Ellipse((40, 40), (20, 20), 0), -1, detect_edges(img))
    >>> s.score > 0.95, s.coverage
    (True, 1.0)
    """
    t, pts, normal, speed = _samples(ellipse)
    h, w = edges.shape
    probes = _PROBES[1 if tolerance <= 1.0 else 2]
    at = pts[:, None, :] + probes[None, :, None] * normal[:, None, :]
    px = np.clip(np.rint(at[..., 0]).astype(np.intp), 0, w - 1)
    py = np.clip(np.rint(at[..., 1]).astype(np.intp), 0, h - 1)
    ids = edges.nearest[py, px]
    row, col = np.nonzero(ids >= 0)
    eid = ids[row, col]
    delta = edges.points[eid] - pts[row]
    n = normal[row]
    across = np.abs(delta[:, 0] * n[:, 0] + delta[:, 1] * n[:, 1])
    along = np.abs(delta[:, 0] * n[:, 1] - delta[:, 1] * n[:, 0])
    cosine = np.sum(edges.normals[eid] * n, axis=1)
    agree = (np.abs(cosine) if polarity == 0 else polarity * cosine) >= math.cos(angle_tolerance)
    ok = (across <= tolerance) & (along <= 1.0) & agree
    supported = np.zeros(len(t), dtype=bool)
    supported[row[ok]] = True
    supported &= _in_long_runs(supported, speed * (2 * math.pi / len(t)), min_run)
    score = float(np.sum(speed[supported]) / np.sum(speed))
    sector = (np.arange(len(t)) * SECTORS) // len(t)
    hits = np.bincount(sector, weights=supported, minlength=SECTORS)
    sizes = np.bincount(sector, minlength=SECTORS)
    coverage = float(np.mean(hits >= np.maximum(1, sizes // 3)))
    ids = np.unique(eid[ok & supported[row]])
    return Support(score=score, coverage=coverage, ids=ids, supported=supported, weights=speed)


def _in_long_runs(supported: np.ndarray, lengths: np.ndarray, min_run: float) -> np.ndarray:
    """Samples in cyclic runs of support (gaps up to GAP bridged) at least min_run long."""
    if supported.all() or not supported.any():
        return supported.copy()
    before = np.zeros_like(supported)
    after = np.zeros_like(supported)
    for k in range(1, GAP + 1):
        before |= np.roll(supported, k)
        after |= np.roll(supported, -k)
    bridged = supported | (before & after)
    if bridged.all():
        return supported.copy()
    start = int(np.flatnonzero(~bridged)[0])
    rolled = np.roll(bridged, -start)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], rolled.view(np.int8), [0]])))
    starts, ends = edges[::2], edges[1::2]
    cumulative = np.concatenate([[0.0], np.cumsum(np.roll(lengths, -start))])
    long_run = cumulative[ends] - cumulative[starts] >= min_run
    run_of = np.cumsum(np.isin(np.arange(len(rolled)), starts)) - 1
    keep = rolled & long_run[np.maximum(run_of, 0)]
    return np.roll(keep, start)
