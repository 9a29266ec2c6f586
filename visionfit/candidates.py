"""Candidate ellipses: from single long arcs, and from pairs of arcs that belong together.

Two arcs can lie on one ellipse only if they have the same gradient polarity,
each lies on the concave side of the other, they turn enough together, they are no farther apart than the
largest allowed ellipse, and the ellipse fitted to their union passes close to
the points of both. Pairs are looked up among each arc's ``k`` nearest
neighbours (a k-d tree over the arcs' midpoints), never over all combinations:
with K arcs and N edge points the search costs O(K log K) for the tree and
O(k N) for the fits. Larger groups form later, when a candidate is validated
against the whole edge map and collects every edge point on its perimeter.

Candidate fits are direct (Fitzgibbon, through the registry's fitter) in
coordinates centred on the points and scaled to unit RMS radius.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from .algebraic import ALGEBRAIC_FITTERS
from .arcs import Arc
from .conic import Conic
from .edges import EdgeMap
from .ellipse import Ellipse
from .errors import ConicError, FitError
from .geometric import rms_radius

#: Smallest turn (radians) of a single arc that may propose an ellipse on its own.
MIN_SINGLE_TURN = np.deg2rad(75.0)
#: Smallest total turn (radians) of the two arcs of a pair: flatter pairs fix no ellipse.
MIN_PAIR_TURN = np.deg2rad(60.0)
#: Arcs of a pair must be among each other's this many nearest neighbours.
NEIGHBOURS = 8
#: Largest RMS Sampson distance (pixels) of a candidate's points to its ellipse.
MAX_CANDIDATE_RMS = 1.0


@dataclass
class Candidate:
    """An ellipse proposed by one arc or a group of arcs."""

    ellipse: Ellipse
    polarity: int
    ids: np.ndarray
    source: str


def direct_fit(points: np.ndarray):
    """Fitzgibbon fit in normalised coordinates: (Ellipse, RMS Sampson distance), or None.

    Examples
    --------
    >>> e, rms = direct_fit(Ellipse((5, 4), (3, 2), 0.5).sample(12))
    >>> [round(v, 6) for v in e.semi_axes], rms < 1e-9
    ([3.0, 2.0], True)
    """
    centroid = points.mean(axis=0)
    scale = rms_radius(points - centroid)
    if not scale > 0:
        return None
    q = (points - centroid) / scale
    try:
        coeffs = ALGEBRAIC_FITTERS["fitzgibbon"](q)
        conic = Conic.from_reference(coeffs, centroid, scale)
        ellipse = conic.to_ellipse()
    except (FitError, ConicError, np.linalg.LinAlgError, ValueError):
        return None
    return ellipse, scale * _rms_sampson(coeffs, q)


def _rms_sampson(coeffs, q) -> float:
    """RMS first-order (Sampson) distance of points q to the conic with these coefficients."""
    A, B, C, D, E, F = coeffs
    x, y = q[:, 0], q[:, 1]
    value = A * x * x + B * x * y + C * y * y + D * x + E * y + F
    gx, gy = 2 * A * x + B * y + D, B * x + 2 * C * y + E
    return float(np.sqrt(np.mean(value * value / np.maximum(gx * gx + gy * gy, 1e-300))))


def in_axis_range(ellipse: Ellipse, min_axis: float, max_axis: float) -> bool:
    """Whether the semi-minor axis is at least ``min_axis`` and the semi-major at most ``max_axis``."""
    return ellipse.b >= min_axis and ellipse.a <= max_axis


def from_single_arcs(edges: EdgeMap, arcs: list[Arc], min_axis: float, max_axis: float) -> list[Candidate]:
    """Candidates from arcs that turn at least :data:`MIN_SINGLE_TURN`, longest first.

    An arc whose points fit no ellipse well (it runs on into a crossing line, say)
    is tried again in pieces that each turn about :data:`MIN_SINGLE_TURN`.
    """
    out = []
    for arc in arcs:
        if arc.turn < MIN_SINGLE_TURN:
            continue
        cand = _arc_candidate(edges, arc.ids, arc.polarity, min_axis, max_axis)
        if cand is None and arc.turn >= 2 * MIN_SINGLE_TURN:
            pieces = np.array_split(arc.ids, min(4, int(arc.turn // MIN_SINGLE_TURN)))
            out += [c for c in (_arc_candidate(edges, ids, arc.polarity, min_axis, max_axis)
                                for ids in pieces) if c is not None]
        elif cand is not None:
            out.append(cand)
    out.sort(key=lambda c: -len(c.ids))
    return out


def _arc_candidate(edges, ids, polarity, min_axis, max_axis):
    fitted = direct_fit(edges.points[ids])
    if fitted is None:
        return None
    ellipse, rms = fitted
    if rms <= MAX_CANDIDATE_RMS and in_axis_range(ellipse, min_axis, max_axis):
        return Candidate(ellipse, polarity, ids, "arc")
    return None


def _arc_frames(edges, arcs):
    """Midpoint and unit direction towards the concave side of each arc."""
    mids = np.empty((len(arcs), 2))
    inward = np.empty((len(arcs), 2))
    for k, arc in enumerate(arcs):
        pts = edges.points[arc.ids]
        mid = pts[len(pts) // 2]
        chord_mid = 0.5 * (pts[0] + pts[-1])
        d = chord_mid - mid
        mids[k] = mid
        inward[k] = d / max(float(np.hypot(*d)), 1e-9)
    return mids, inward


def from_pairs(edges: EdgeMap, arcs: list[Arc], min_axis: float, max_axis: float) -> list[Candidate]:
    """Candidates from compatible pairs of arcs (see the module docstring), largest first."""
    if len(arcs) < 2:
        return []
    mids, inward = _arc_frames(edges, arcs)
    polarity = np.array([a.polarity for a in arcs])
    k = min(NEIGHBOURS + 1, len(arcs))
    dist, nbr = cKDTree(mids).query(mids, k=k, distance_upper_bound=2 * max_axis)
    out, seen = [], set()
    for i in range(len(arcs)):
        for d, j in zip(dist[i, 1:], nbr[i, 1:]):
            if not np.isfinite(d) or (min(i, j), max(i, j)) in seen:
                continue
            seen.add((min(i, j), max(i, j)))
            if polarity[i] != polarity[j] or arcs[i].turn + arcs[j].turn < MIN_PAIR_TURN \
                    or not _mutually_concave(mids, inward, i, j):
                continue
            cand = _pair_candidate(edges, arcs[i], arcs[j], min_axis, max_axis)
            if cand is not None:
                out.append(cand)
    out.sort(key=lambda c: -len(c.ids))
    return out


def _mutually_concave(mids, inward, i, j) -> bool:
    gap = mids[j] - mids[i]
    return float(gap @ inward[i]) > 0 and float(-gap @ inward[j]) > 0


def _pair_candidate(edges, first: Arc, second: Arc, min_axis, max_axis):
    ids = np.concatenate([first.ids, second.ids])
    fitted = direct_fit(edges.points[ids])
    if fitted is None:
        return None
    ellipse, rms = fitted
    if rms > MAX_CANDIDATE_RMS or not in_axis_range(ellipse, min_axis, max_axis):
        return None
    return Candidate(ellipse, first.polarity, ids, "arc pair")
