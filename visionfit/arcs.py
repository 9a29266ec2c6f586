"""Edge chains and arcs: link the sub-pixel edge points into ordered chains, then cut the
chains into arcs at corners, inflection points and straight runs.

Chains come from OpenCV's border following (``cv2.findContours``) on the thin Canny
map: a border visits every pixel of a one-pixel-wide curve, going out and coming back
along open branches. Keeping only the first visit of each pixel (over all borders)
leaves every edge pixel in exactly one ordered chain; the Python loop runs over
borders, never over pixels.

Each chain is approximated by a polygon (Ramer-Douglas-Peucker, ``cv2.approxPolyDP``);
the signed turning angles at its vertices locate corners (a large turn), inflections
(a change of sign) and straight runs (a side much longer than the local curvature
allows). An arc is a run of vertices between cuts that turns one way only.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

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
    visited = np.zeros(mask.shape, dtype=bool)
    chains = []
    for contour in contours:
        if len(contour) < min_points:
            continue
        for run in _first_visits(contour.reshape(-1, 2), visited):
            if len(run) >= min_points:
                chains.append(edges.index[run[:, 1], run[:, 0]])
    return chains


def _first_visits(pix: np.ndarray, visited: np.ndarray) -> list[np.ndarray]:
    """Runs of a border that visit pixels for the first time; marks them visited."""
    lin = pix[:, 1] * visited.shape[1] + pix[:, 0]
    _, first = np.unique(lin, return_index=True)
    keep = np.zeros(len(pix), dtype=bool)
    keep[first] = True
    keep &= ~visited.ravel()[lin]
    visited.ravel()[lin] = True
    if not keep.any():
        return []
    edges = np.flatnonzero(np.diff(np.concatenate([[0], keep.view(np.int8), [0]])))
    runs = [pix[s:e] for s, e in zip(edges[::2], edges[1::2])]
    return _join_at_start(runs, keep[0])


def _join_at_start(runs, starts_at_zero) -> list[np.ndarray]:
    """The border starts mid-curve: the run leaving its start and the one coming back join there."""
    if not starts_at_zero or len(runs) < 2:
        return runs
    head = runs[0][0]
    for k in range(1, len(runs)):
        if np.max(np.abs(runs[k][0] - head)) <= 1:
            joined = np.concatenate([runs[0][::-1], runs[k]])
            return [joined] + runs[1:k] + runs[k + 1:]
    return runs


def split_arcs(edges: EdgeMap, chain: np.ndarray, min_points: int = MIN_POINTS) -> list[Arc]:
    """Cut one chain into convex arcs (see the module docstring)."""
    pix = edges.pixels[chain]
    closed = len(chain) > 2 and np.max(np.abs(pix[0] - pix[-1])) <= 1
    poly = cv2.approxPolyDP(pix.reshape(-1, 1, 2).astype(np.int32), POLY_EPSILON, False).reshape(-1, 2)
    vertex = _vertex_positions(pix, poly)
    if closed and vertex[-1] != len(chain) - 1:
        vertex = np.append(vertex, len(chain) - 1)
    if len(vertex) < 3:
        return []
    sides = np.diff(edges.points[chain[vertex]], axis=0)
    lengths = np.hypot(sides[:, 0], sides[:, 1])
    turns = _turning_angles(sides)
    pieces = _pieces(turns, lengths)
    arcs = []
    for first, last in pieces:
        ids = chain[vertex[first]:vertex[last + 1] + 1]
        if len(ids) >= min_points:
            sign = 1 if turns[first:last].sum() > 0 else -1
            arcs.append(Arc(ids=ids, convexity=sign, polarity=_polarity(edges, ids),
                            turn=float(np.abs(turns[first:last]).sum() + _end_turn(turns, first, last))))
    return arcs


def _vertex_positions(pix, poly) -> np.ndarray:
    """Positions in the chain of the polygon's vertices (the chain's pixels are distinct)."""
    lin = pix[:, 1].astype(np.int64) * 100003 + pix[:, 0]
    order = np.argsort(lin)
    where = np.searchsorted(lin[order], poly[:, 1].astype(np.int64) * 100003 + poly[:, 0])
    return np.unique(order[np.clip(where, 0, len(lin) - 1)])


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

    Vertex k (between side k and side k + 1) has turn ``turns[k]``.
    """
    n_sides = len(lengths)
    cut = np.abs(turns) > CORNER_ANGLE
    cut[1:] |= np.sign(turns[1:]) != np.sign(turns[:-1])
    straight = _straight_sides(turns, lengths)
    pieces, start = [], 0
    for k in range(n_sides):
        end_here = k == n_sides - 1 or cut[k] or straight[k] or straight[k + 1]
        if straight[k]:
            start = k + 1
            continue
        if end_here:
            if k > start:
                pieces.append((start, k))
            start = k + 1
    return pieces


def _straight_sides(turns, lengths) -> np.ndarray:
    """Sides far longer than the curvature near their ends allows (a curve of curvature k
    is approximated to tolerance eps by sides of length about sqrt(8 eps / k)).

    Side k runs from vertex k to k + 1; ``turns[j]`` is the turn at vertex j + 1.
    """
    n = len(lengths)
    ends = np.abs(turns)
    # the sharpest turn within two vertices of either end (a corner is often cut in two turns)
    padded = np.concatenate([np.zeros(2), ends, np.zeros(2)])
    side_turn = np.max(np.stack([padded[k:k + n] for k in range(4)]), axis=0)
    neighbour = np.minimum(np.concatenate([lengths[1:], [np.inf]]), np.concatenate([[np.inf], lengths[:-1]]))
    mean_len = 0.5 * (lengths + np.where(np.isfinite(neighbour), neighbour, lengths))
    curvature = side_turn / np.maximum(mean_len, 1e-9)
    expected = np.sqrt(8 * POLY_EPSILON / np.maximum(curvature, 1e-9))
    return lengths > STRAIGHT_RATIO * expected


def _polarity(edges: EdgeMap, ids) -> int:
    """Whether the gradient points away from (+1) or towards (-1) the arc's concave side."""
    pts = edges.points[ids]
    n = len(ids)
    middle = ids[n // 3: max(n // 3 + 1, 2 * n // 3)]
    inward = 0.5 * (pts[0] + pts[-1]) - edges.points[middle].mean(axis=0)
    return 1 if float(np.sum(edges.normals[middle] @ inward)) < 0 else -1


def find_arcs(edges: EdgeMap, min_points: int = MIN_POINTS) -> list[Arc]:
    """All arcs of an edge map: chains, then :func:`split_arcs` on each."""
    arcs = []
    for chain in edge_chains(edges, min_points):
        arcs.extend(split_arcs(edges, chain, min_points))
    return arcs
