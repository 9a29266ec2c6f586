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

import cv2
import numpy as np

from ._arrays import first_occurrences, unique_sorted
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
        Indices of its points in the :class:`~visionfit.edges.EdgeMap`, in chain order.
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
    >>> from visionfit.edges import detect_edges
    >>> img = np.zeros((60, 60), np.float32); img[20:40, 20:40] = 255
    >>> chains = edge_chains(detect_edges(img))
    >>> len(chains), sum(map(len, chains)) > 70
    (1, True)
    """
    mask = (edges.index >= 0).astype(np.uint8)
    contours, _ = cv2.findContours(mask, cv2.RETR_LIST, cv2.CHAIN_APPROX_NONE)
    borders = [c.reshape(-1, 2) for c in contours if len(c) >= min_points]
    if not borders:
        return []
    pix = np.concatenate(borders)
    sizes = np.array([len(b) for b in borders])
    begin = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    starts, ends = _first_visit_runs(pix, begin, sizes, mask.shape[1])
    border = np.searchsorted(begin, starts, side="right") - 1
    partner = _partners(pix, begin, starts, border)
    index = edges.index[pix[:, 1], pix[:, 0]]
    length = ends - starts
    length[partner >= 0] += length[partner[partner >= 0]]
    length[partner[partner >= 0]] = 0
    chains = []
    for r in np.flatnonzero(length >= min_points).tolist():
        k = partner[r]
        run = index[starts[r]:ends[r]]
        chains.append(run if k < 0 else np.concatenate([run[::-1], index[starts[k]:ends[k]]]))
    return chains


def _first_visit_runs(pix, begin, sizes, width):
    """(start, end) of the runs of border positions that visit a pixel for the first time
    (over all borders in order), never across the end of a border."""
    lin = pix[:, 1] * width + pix[:, 0]
    keep = np.zeros(len(pix), dtype=bool)
    keep[first_occurrences(lin)] = True
    opens = np.zeros(len(pix), dtype=bool)
    opens[begin] = True
    closes = np.zeros(len(pix), dtype=bool)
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
    pieces = _arc_pieces(edges, chain, _vertex_positions(edges.pixels[chain], _polygon(edges, chain)), min_points)
    return _arcs(edges, pieces)


def _polygon(edges: EdgeMap, chain: np.ndarray) -> np.ndarray:
    """The chain's RDP polygon, as pixel (x, y) vertices."""
    pix = np.take(edges.pixels, chain, axis=0).astype(np.int32).reshape(-1, 1, 2)
    return cv2.approxPolyDP(pix, POLY_EPSILON, False).reshape(-1, 2)


def _arc_pieces(edges: EdgeMap, chain: np.ndarray, vertex: np.ndarray, min_points: int) -> list[tuple]:
    """(ids, convexity, turn) of the arcs of a chain whose polygon vertices are at ``vertex``."""
    pix = np.take(edges.pixels, chain, axis=0)
    closed = len(chain) > 2 and max(abs(int(pix[0, 0] - pix[-1, 0])), abs(int(pix[0, 1] - pix[-1, 1]))) <= 1
    if closed and vertex[-1] != len(chain) - 1:
        vertex = np.append(vertex, len(chain) - 1)
    if len(vertex) < 3:
        return []
    sides = np.diff(np.take(edges.points, chain[vertex], axis=0), axis=0)
    lengths = np.hypot(sides[:, 0], sides[:, 1])
    turns = _turning_angles(sides)
    out = []
    for first, last in _pieces(turns, lengths):
        ids = chain[vertex[first]:vertex[last + 1] + 1]
        if len(ids) >= min_points:
            inner = np.abs(turns[first:last])
            sign = 1 if turns[first:last].sum() > 0 else -1
            out.append((ids, sign, float(inner.sum() + _end_turn(turns, first, last))))
    return out


def _arcs(edges: EdgeMap, pieces: list[tuple]) -> list[Arc]:
    polarity = _polarities(edges, [ids for ids, _, _ in pieces])
    return [Arc(ids=ids, convexity=sign, polarity=pol, turn=turn)
            for (ids, sign, turn), pol in zip(pieces, polarity)]


def _vertex_positions(pix, poly) -> np.ndarray:
    """Positions in the chain of the polygon's vertices (the chain's pixels are distinct)."""
    lin = pix[:, 1].astype(np.int64) * 100003 + pix[:, 0]
    order = np.argsort(lin)
    where = np.searchsorted(lin[order], poly[:, 1].astype(np.int64) * 100003 + poly[:, 0])
    return unique_sorted(order[np.clip(where, 0, len(lin) - 1)])


def _turning_angles(sides) -> np.ndarray:
    """Signed turn from side k to side k + 1 (length: sides - 1)."""
    a, b = sides[:-1], sides[1:]
    cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    dot = a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1]
    return np.arctan2(cross, dot)


def _end_turn(turns, first, last) -> float:
    """Turning within the two end sides, estimated as half a neighbouring vertex turn each."""
    inner = np.abs(turns[first:last])
    return float(inner.mean()) if inner.size else 0.0


def _pieces(turns, lengths) -> list[tuple[int, int]]:
    """Runs of polygon sides (first, last) with no corner, inflection or straight run inside.

    Vertex k (between side k and side k + 1) has turn ``turns[k]``. A piece ends at a
    side followed by a cut (a corner or inflection at its end vertex, the chain's end,
    or a straight side); straight sides belong to no piece.
    """
    n_sides = len(lengths)
    cut = np.abs(turns) > CORNER_ANGLE
    cut[1:] |= np.sign(turns[1:]) != np.sign(turns[:-1])
    straight = _straight_sides(turns, lengths)
    end_here = np.ones(n_sides, dtype=bool)
    end_here[:-1] = cut | straight[:-1] | straight[1:]
    boundary = np.flatnonzero(end_here | straight)
    start = np.concatenate([[0], boundary[:-1] + 1])
    last = boundary
    piece = ~straight[boundary] & (last > start)
    return list(zip(start[piece].tolist(), last[piece].tolist()))


def _straight_sides(turns, lengths) -> np.ndarray:
    """Sides far longer than the curvature near their ends allows (a curve of curvature k
    is approximated to tolerance eps by sides of length about sqrt(8 eps / k)).

    Side k runs from vertex k to k + 1; ``turns[j]`` is the turn at vertex j + 1.
    """
    n = len(lengths)
    ends = np.abs(turns)
    # the sharpest turn within two vertices of either end (a corner is often cut in two turns)
    padded = np.concatenate([np.zeros(2), ends, np.zeros(2)])
    side_turn = np.maximum(np.maximum(padded[:n], padded[1:n + 1]), np.maximum(padded[2:n + 2], padded[3:n + 3]))
    neighbour = np.minimum(np.concatenate([lengths[1:], [np.inf]]), np.concatenate([[np.inf], lengths[:-1]]))
    mean_len = 0.5 * (lengths + np.where(np.isfinite(neighbour), neighbour, lengths))
    curvature = side_turn / np.maximum(mean_len, 1e-9)
    expected = np.sqrt(8 * POLY_EPSILON / np.maximum(curvature, 1e-9))
    return lengths > STRAIGHT_RATIO * expected


def _polarities(edges: EdgeMap, id_sets: list[np.ndarray]) -> list[int]:
    """Per arc, whether the gradient points away from (+1) or towards (-1) its concave side,
    judged on its middle third."""
    if not id_sets:
        return []
    n = np.array([len(ids) for ids in id_sets])
    lo = n // 3
    hi = np.maximum(lo + 1, 2 * n // 3)
    middle = np.concatenate([ids[a:b] for ids, a, b in zip(id_sets, lo.tolist(), hi.tolist())])
    begin = np.concatenate([[0], np.cumsum(hi - lo)[:-1]])
    ends = edges.points[np.array([[ids[0], ids[-1]] for ids in id_sets])]
    centre = np.add.reduceat(np.take(edges.points, middle, axis=0), begin, axis=0) / (hi - lo)[:, None]
    inward = 0.5 * (ends[:, 0] + ends[:, 1]) - centre
    owner = np.repeat(np.arange(len(id_sets)), hi - lo)
    dots = np.einsum("ij,ij->i", np.take(edges.normals, middle, axis=0), np.repeat(inward, hi - lo, axis=0))
    return np.where(np.add.reduceat(dots, begin) < 0, 1, -1).tolist()


def find_arcs(edges: EdgeMap, min_points: int = MIN_POINTS) -> list[Arc]:
    """All arcs of an edge map: chains, then :func:`split_arcs` on each."""
    chains = edge_chains(edges, min_points)
    if not chains:
        return []
    # each edge pixel is in at most one chain: one map gives every polygon vertex's position
    position = np.zeros(edges.shape, dtype=np.intp)
    pix = edges.pixels[np.concatenate(chains)]
    sizes = [len(c) for c in chains]
    position[pix[:, 1], pix[:, 0]] = np.arange(len(pix)) - np.repeat(np.cumsum([0] + sizes[:-1]), sizes)
    pieces = []
    for chain in chains:
        poly = _polygon(edges, chain)
        pieces += _arc_pieces(edges, chain, unique_sorted(position[poly[:, 1], poly[:, 0]]), min_points)
    return _arcs(edges, pieces)
