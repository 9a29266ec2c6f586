"""Edge chains and arcs: link the sub-pixel edge points into ordered chains, then cut the
chains into arcs at corners, inflection points and straight runs.

Chains come from OpenCV's border following (``cv2.findContours``) on the thin Canny
map: a border visits every pixel of a one-pixel-wide curve, going out and coming back
along open branches. Keeping only the first visit of each pixel (over all borders)
leaves every edge pixel in exactly one ordered chain; this is done for all borders at
once, and the Python loops run over chains, never over pixels.

Each chain is approximated by a polygon (Ramer-Douglas-Peucker, ``cv2.approxPolyDP``);
the signed turning angles at its vertices locate corners (a large turn), inflections
(a change of sign) and straight runs (a side much longer than the local curvature
allows). An arc is a run of vertices between cuts that turns one way only.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import repeat

import cv2
import numpy as np

from .._arrays import (
    first_occurrences,
    positions_in_segments,
    segment_starts,
    split_by_sizes,
    unique_sorted,
)
from .edges import EdgeMap

#: RDP tolerance of the polygon approximation, pixels.
POLY_EPSILON = 0.75
#: A turn sharper than this (radians) at a polygon vertex is a corner.
CORNER_ANGLE = np.deg2rad(60.0)
#: A polygon side longer than this many times the side the neighbouring curvature
#: predicts is a straight run.
STRAIGHT_RATIO = 3.0
#: Chains and arcs with fewer points are dropped.
MIN_POINTS = 8


@dataclass
class Arc:
    """A convex piece of an edge chain.

    Attributes
    ----------
    ids : ndarray of int
        Indices of its points in the :class:`~visionfit.detection.edges.EdgeMap`, in chain order.
    convexity : int
        +1 when the chain turns counter-clockwise in (x, y) (positive cross products), -1 otherwise.
    polarity : int
        +1 when the gradient points away from the centre of curvature (darker on the
        concave side), -1 when towards it (brighter on the concave side).
    turn : float
        Total absolute turning of the arc's polygon, radians (its angular span for a circle).
    """

    ids: np.ndarray
    convexity: int
    polarity: int
    turn: float

    def __len__(self) -> int:
        return len(self.ids)


def edge_chains(edges: EdgeMap, min_points: int = MIN_POINTS) -> list[np.ndarray]:
    """Ordered chains of edge-point indices, each edge point in at most one chain.

    Examples
    --------
    >>> import numpy as np
    >>> from visionfit.detection.edges import detect_edges
    >>> img = np.zeros((60, 60), np.float32); img[20:40, 20:40] = 255
    >>> chains = edge_chains(detect_edges(img))
    >>> len(chains), sum(map(len, chains)) > 70
    (1, True)
    """
    flat, sizes = _chains(edges, min_points)
    return split_by_sizes(flat, sizes)


def _chains(edges: EdgeMap, min_points: int) -> tuple[np.ndarray, np.ndarray]:
    """:func:`edge_chains` one after another in one array, and their sizes."""
    mask = cv2.compare(edges.index, -1, cv2.CMP_GT)
    contours, _ = cv2.findContours(mask, cv2.RETR_LIST, cv2.CHAIN_APPROX_NONE)
    lengths = np.fromiter(map(len, contours), dtype=np.intp, count=len(contours))
    long = np.flatnonzero(lengths >= min_points).tolist()
    if not long:
        return np.zeros(0, np.intp), np.zeros(0, np.intp)
    pix = np.concatenate([contours[k] for k in long]).reshape(-1, 2)     # (n, 1, 2) each
    sizes = lengths[long]
    begin = segment_starts(sizes)
    index = edges.index.ravel().take(pix[:, 1] * mask.shape[1] + pix[:, 0])   # border pixels are edge pixels
    starts, ends = _first_visit_runs(index, begin, sizes, len(edges))
    border = np.searchsorted(begin, starts, side="right") - 1
    partner = _partners(pix, begin, starts, border)
    length = ends - starts
    length[partner >= 0] += length[partner[partner >= 0]]
    length[partner[partner >= 0]] = 0
    # a chain is its run, or its run reversed followed by its partner's run
    r = np.flatnonzero(length >= min_points)
    k = partner[r]
    joined = k >= 0
    k = np.where(joined, k, 0)
    parts = np.column_stack([ends[r] - starts[r], np.where(joined, ends[k] - starts[k], 0)]).ravel()
    base = np.column_stack([np.where(joined, ends[r] - 1, starts[r]), starts[k]]).ravel()
    step = np.column_stack([np.where(joined, -1, 1), np.ones_like(k)]).ravel()
    part = np.repeat(np.arange(len(parts)), parts)
    flat = index[base[part] + step[part] * positions_in_segments(parts)]
    return flat, length[r]


def _first_visit_runs(index, begin, sizes, n_points):
    """(start, end) of the runs of border positions that visit a pixel for the first time
    (over all borders in order), never across the end of a border; ``index`` is the edge
    point of each border position's pixel (one per pixel), of ``n_points``."""
    n = len(index)
    # each pixel's first position: written from the last position back, the earliest write wins
    first = np.empty(n_points, dtype=np.int32)
    first[index[::-1]] = np.arange(n - 1, -1, -1, dtype=np.int32)
    keep = first[index] == np.arange(n, dtype=np.int32)
    opens = np.zeros(n, dtype=bool)
    opens[begin] = True
    closes = np.zeros(n, dtype=bool)
    closes[begin + sizes - 1] = True
    starts = np.flatnonzero(keep & (opens | ~np.concatenate([[False], keep[:-1]])))
    ends = np.flatnonzero(keep & (closes | ~np.concatenate([keep[1:], [False]]))) + 1
    return starts, ends


def _partners(pix, begin, starts, border) -> np.ndarray:
    """Per run, the later run of its border that it joins (-1 for none).

    A border starts mid-curve: when its first position is a first visit, the run leaving
    it and the first later run that comes back next to it are one chain, joined there.
    """
    partner = np.full(len(starts), -1)
    head = begin[border]
    leading = starts == head
    cheb = np.max(np.abs(pix[starts] - pix[head]), axis=1)
    has_lead = np.zeros(len(begin), dtype=bool)
    has_lead[border[leading]] = True
    candidate = np.flatnonzero(~leading & has_lead[border] & (cheb <= 1))
    first = first_occurrences(border[candidate])
    joined = border[candidate[first]]
    lead_run = np.flatnonzero(leading)
    partner[lead_run[np.searchsorted(border[lead_run], joined)]] = candidate[first]
    return partner


def split_arcs(edges: EdgeMap, chain: np.ndarray, min_points: int = MIN_POINTS) -> list[Arc]:
    """Cut one chain into convex arcs (see the module docstring)."""
    vertex = _vertex_positions(np.take(edges.pixels, chain, axis=0), _polygon(edges, chain))
    return _split(edges, np.asarray(chain), np.array([len(chain)]), vertex, np.array([len(vertex)]), min_points)


def _polygon(edges: EdgeMap, chain: np.ndarray) -> np.ndarray:
    """The chain's RDP polygon, as pixel (x, y) vertices."""
    pix = np.take(edges.pixels, chain, axis=0).astype(np.int32).reshape(-1, 1, 2)
    return cv2.approxPolyDP(pix, POLY_EPSILON, False).reshape(-1, 2)


def _vertex_positions(pix, poly) -> np.ndarray:
    """Positions in the chain of the polygon's vertices (the chain's pixels are distinct)."""
    lin = pix[:, 1].astype(np.int64) * 100003 + pix[:, 0]
    order = np.argsort(lin)
    where = np.searchsorted(lin[order], poly[:, 1].astype(np.int64) * 100003 + poly[:, 0])
    return unique_sorted(order[np.clip(where, 0, len(lin) - 1)])


class _Polygons:
    """The polygons of many chains in flat arrays: chain c has vertices ``vstart[c]:`` (nv[c]
    of them), sides ``sstart[c]:`` (nv - 1) and vertex turns ``tstart[c]:`` (nv - 2); per
    side, ``chain`` and its position ``local`` in the chain; turn k sits between sides k and k + 1.
    Chain c's points are ``flat[offsets[c]:]``, its vertices the positions ``vertex[vstart[c]:]``
    among them."""

    def __init__(self, edges: EdgeMap, flat, offsets, vertex, nv):
        self.vstart = segment_starts(nv)
        self.sstart = self.vstart - np.arange(len(nv))
        self.tstart = self.sstart - np.arange(len(nv))
        self.n_sides = nv - 1
        self.offsets = offsets
        self.vertex = vertex
        ids = flat[np.repeat(offsets, nv) + vertex]
        pts = np.take(edges.points, ids, axis=0)
        inner = np.ones(len(pts) - 1, dtype=bool)    # a side joins vertices of one chain
        inner[(self.vstart + nv - 1)[:-1]] = False
        sides = (pts[1:] - pts[:-1])[inner]
        self.lengths = np.hypot(sides[:, 0], sides[:, 1])
        self.chain = np.repeat(np.arange(len(nv)), self.n_sides)
        self.local = np.arange(len(sides)) - self.sstart[self.chain]
        self.turns = _turning_angles(sides)[(self.local < self.n_sides[self.chain] - 1)[:-1]]

    def turn_after(self, k: int, values: np.ndarray) -> np.ndarray:
        """Per side, ``values`` at the turn k places after the side's end vertex (turn index
        local + k), 0 where that turn is not in the chain."""
        j = self.local + k
        valid = (j >= 0) & (j < self.n_sides[self.chain] - 1)
        return np.where(valid, values[np.clip(self.tstart[self.chain] + j, 0, max(len(values) - 1, 0))], 0)


def _split(edges: EdgeMap, flat, sizes, vertex, nv, min_points: int) -> list[Arc]:
    """The arcs of all chains, given one after another in ``flat`` (``sizes`` points each)
    with the positions in them of their polygon vertices, ``vertex`` (``nv`` per chain)."""
    offsets = segment_starts(sizes)
    vertex, nv = _closed(edges, flat, offsets, sizes, vertex, nv)
    kept = nv >= 3
    if not kept.any():
        return []
    poly = _Polygons(edges, flat, offsets[kept], vertex[np.repeat(kept, nv)], nv[kept])
    first, last = _pieces(poly)
    c = poly.chain[first]
    lo = poly.vertex[poly.vstart[c] + poly.local[first]]
    hi = poly.vertex[poly.vstart[c] + poly.local[last] + 1] + 1
    long = hi - lo >= min_points
    first, last, c, lo, hi = first[long], last[long], c[long], lo[long], hi[long]
    # the turns inside a piece: from the end of its first side to the start of its last
    t0 = poly.tstart[c] + poly.local[first]
    bounds = np.column_stack([t0, t0 + (last - first)]).ravel()
    padded = np.append(poly.turns, 0.0)
    signed = np.add.reduceat(padded, bounds)[::2] if len(bounds) else np.zeros(0)
    total = np.add.reduceat(np.abs(padded), bounds)[::2] if len(bounds) else np.zeros(0)
    turn = total + total / (last - first)
    start = poly.offsets[c] + lo
    polarity = _polarities(edges, flat, start, hi - lo)
    return [Arc(ids=flat[a:b], convexity=1 if s > 0 else -1, polarity=pol, turn=float(t))
            for a, b, s, t, pol in zip(start.tolist(), (start + hi - lo).tolist(), signed.tolist(), turn.tolist(),
                                       polarity)]


def _closed(edges, flat, offsets, sizes, vertex, nv):
    """``(vertex, nv)`` with the last point of each closed chain (ends adjacent) added as a
    polygon vertex where it is not one."""
    ends = np.take(edges.pixels, np.column_stack([flat[offsets], flat[offsets + sizes - 1]]), axis=0)
    last = vertex[segment_starts(nv) + nv - 1]
    adjacent = np.max(np.abs(ends[:, 0] - ends[:, 1]), axis=1) <= 1
    closing = np.flatnonzero((sizes > 2) & (last != sizes - 1) & adjacent)
    if closing.size == 0:
        return vertex, nv
    vertex = np.insert(vertex, (segment_starts(nv) + nv)[closing], sizes[closing] - 1)
    nv = nv.copy()
    nv[closing] += 1
    return vertex, nv


def _turning_angles(sides) -> np.ndarray:
    """Signed turn from side k to side k + 1 (length: sides - 1)."""
    a, b = sides[:-1], sides[1:]
    cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    dot = a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1]
    return np.arctan2(cross, dot)


def _pieces(poly: _Polygons) -> tuple[np.ndarray, np.ndarray]:
    """First and last side of the runs of polygon sides with no corner, inflection or
    straight run inside, over all chains.

    A piece ends at a side followed by a cut (a corner or an inflection at its end
    vertex, the chain's end, or a straight side); straight sides belong to no piece.
    """
    turns = poly.turns
    cut = np.abs(turns) > CORNER_ANGLE
    sign = np.sign(turns)
    follows = np.ones(len(turns), dtype=bool)     # an inflection needs a turn before, in the chain
    follows[poly.tstart] = False
    cut[1:] |= (sign[1:] != sign[:-1]) & follows[1:]
    straight = _straight_sides(poly)
    at_end = poly.local == poly.n_sides[poly.chain] - 1
    end_here = at_end.copy()
    inner = ~at_end
    idx = np.flatnonzero(inner)
    end_here[idx] = cut[poly.tstart[poly.chain[idx]] + poly.local[idx]] | straight[idx] | straight[idx + 1]
    boundary = np.flatnonzero(end_here | straight)
    start = np.concatenate([[0], boundary[:-1] + 1])
    piece = ~straight[boundary] & (boundary > start)
    return start[piece], boundary[piece]


def _straight_sides(poly: _Polygons) -> np.ndarray:
    """Sides far longer than the curvature near their ends allows (a curve of curvature k
    is approximated to tolerance eps by sides of length about sqrt(8 eps / k))."""
    ends = np.abs(poly.turns)
    # the sharpest turn within two vertices of either end (a corner is often cut in two turns)
    side_turn = np.maximum(np.maximum(poly.turn_after(-2, ends), poly.turn_after(-1, ends)),
                           np.maximum(poly.turn_after(0, ends), poly.turn_after(1, ends)))
    lengths = poly.lengths
    n = poly.n_sides[poly.chain]
    after = np.where(poly.local < n - 1, np.append(lengths[1:], np.inf), np.inf)
    before = np.where(poly.local > 0, np.concatenate([[np.inf], lengths[:-1]]), np.inf)
    neighbour = np.minimum(after, before)
    mean_len = 0.5 * (lengths + np.where(np.isfinite(neighbour), neighbour, lengths))
    curvature = side_turn / np.maximum(mean_len, 1e-9)
    expected = np.sqrt(8 * POLY_EPSILON / np.maximum(curvature, 1e-9))
    return lengths > STRAIGHT_RATIO * expected


def _polarities(edges: EdgeMap, flat: np.ndarray, start: np.ndarray, n: np.ndarray) -> list[int]:
    """Per arc (the edge points ``flat[start[k]:start[k] + n[k]]``), whether the gradient points
    away from (+1) or towards (-1) its concave side, judged on its middle third."""
    if len(n) == 0:
        return []
    lo = n // 3
    hi = np.maximum(lo + 1, 2 * n // 3)
    middle = flat[np.repeat(start + lo, hi - lo) + positions_in_segments(hi - lo)]
    begin = segment_starts(hi - lo)
    ends = edges.points[np.column_stack([flat[start], flat[start + n - 1]])]
    centre = np.add.reduceat(np.take(edges.points, middle, axis=0), begin, axis=0) / (hi - lo)[:, None]
    inward = 0.5 * (ends[:, 0] + ends[:, 1]) - centre
    _, _, nx, ny = edges.columns
    dots = nx.take(middle) * np.repeat(inward[:, 0], hi - lo) + ny.take(middle) * np.repeat(inward[:, 1], hi - lo)
    return np.where(np.add.reduceat(dots, begin) < 0, 1, -1).tolist()


def find_arcs(edges: EdgeMap, min_points: int = MIN_POINTS) -> list[Arc]:
    """All arcs of an edge map: chains, then :func:`split_arcs` on each."""
    ids, sizes = _chains(edges, min_points)
    if len(sizes) == 0:
        return []
    begin = segment_starts(sizes)
    pix = np.take(edges.pixels, ids, axis=0)
    # each edge point is in at most one chain: one array over the edge points gives every
    # polygon vertex's position in its chain (the vertices are edge pixels, found by edges.index)
    position = np.zeros(len(edges), dtype=np.int32)
    position[ids] = positions_in_segments(sizes)
    pix32 = pix.astype(np.int32).reshape(-1, 1, 2)
    polys = list(map(cv2.approxPolyDP, map(pix32.__getitem__, map(slice, begin.tolist(), (begin + sizes).tolist())),
                     repeat(POLY_EPSILON), repeat(False)))      # (m, 1, 2) each; no Python frame per chain
    corners = np.concatenate(polys).reshape(-1, 2)
    owner = np.repeat(np.arange(len(sizes)), np.fromiter(map(len, polys), dtype=np.intp, count=len(polys)))
    keys = unique_sorted(owner * (int(sizes.max()) + 1) + position[edges.index[corners[:, 1], corners[:, 0]]])
    chain_of_key = keys // (int(sizes.max()) + 1)
    bounds = np.searchsorted(chain_of_key, np.arange(len(sizes) + 1))
    vertex = keys - chain_of_key * (int(sizes.max()) + 1)
    return _split(edges, ids, sizes, vertex, np.diff(bounds), min_points)
