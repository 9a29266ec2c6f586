"""Candidate ellipses: from single long arcs, and from pairs of arcs that belong together.

Two arcs can lie on one ellipse only if they have the same gradient polarity,
each lies on the concave side of the other, they turn enough together, they are no farther apart than the
largest allowed ellipse, and the ellipse fitted to their union passes close to
the points of both. Pairs are looked up among each arc's ``k`` nearest
neighbours (a k-d tree over the arcs' midpoints), never over all combinations:
with K arcs and N edge points the search costs O(K log K) for the tree and
O(k N) for the fits. Larger groups form later, when a candidate is validated
against the whole edge map and collects every edge point on its perimeter.

Candidate fits are direct (Fitzgibbon) in coordinates centred on the points and
scaled to unit RMS radius, all the candidates of a kind in one batch
(:func:`visionfit.detection.candidate_fits.direct_fits`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from scipy.spatial import cKDTree

from .._arrays import first_occurrences, split_by_sizes
from ..geometry.conics import Ellipse
from .arcs import Arc
from .candidate_fits import axes_in_range, direct_fits
from .edges import EdgeMap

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
    """An ellipse proposed by one arc or a group of arcs (``arcs``: their indices in the
    list of arcs it came from; ``ids``: its edge points)."""

    ellipse: Ellipse
    polarity: int
    ids: np.ndarray
    source: str
    arcs: tuple = ()


def direct_fit(points: np.ndarray):
    """Fitzgibbon fit in normalised coordinates: (Ellipse, RMS Sampson distance), or None.

    Examples
    --------
    >>> e, rms = direct_fit(Ellipse((5, 4), (3, 2), 0.5).sample(12))
    >>> [round(v, 6) for v in e.semi_axes], rms < 1e-9
    ([3.0, 2.0], True)
    """
    return direct_fits(np.asarray(points, dtype=float), [len(points)])[0]


def _fits_of(edges: EdgeMap, id_sets: list[np.ndarray], min_axis: float, max_axis: float) -> list:
    """Per index set, the ellipse of the direct fit of its edge points, or None when the fit
    fails, is farther than :data:`MAX_CANDIDATE_RMS` from them or leaves the axis range."""
    if not id_sets:
        return []
    fits = direct_fits(np.take(edges.points, np.concatenate(id_sets), axis=0), [len(ids) for ids in id_sets],
                       min_axis=min_axis, max_axis=max_axis, max_rms=MAX_CANDIDATE_RMS)
    return ellipses_of(fits)


def ellipses_of(fits: list) -> list:
    """The ellipses of direct fits ``(ellipse, rms)``, None where there is no fit.

    Examples
    --------
    >>> ellipses_of([(Ellipse((0, 0), (2, 1), 0.0), 0.1), None])[1] is None
    True
    """
    return [None if f is None else f[0] for f in fits]


def in_axis_range(ellipse: Ellipse, min_axis: float, max_axis: float) -> bool:
    """Whether the ellipse's semi-axes are in the range (:func:`~visionfit.detection.candidate_fits.axes_in_range`):
    the semi-major at most ``max_axis``, the semi-minor at least ``min_axis`` (half of it for a slender ellipse)."""
    return bool(axes_in_range(ellipse.a, ellipse.b, min_axis, max_axis))


def propose(edges: EdgeMap, arcs: list[Arc], min_axis: float, max_axis: float) -> tuple[list, list]:
    """The candidates of the arcs: (from single arcs, from pairs of arcs), each largest first.

    Single arcs must turn at least :data:`MIN_SINGLE_TURN`. An arc whose points fit
    no ellipse well (it runs on into a crossing line, say) is tried again in pieces
    that each turn about :data:`MIN_SINGLE_TURN` (the pieces of every arc that turns
    enough are fitted with the rest, and used only where the whole arc failed).
    Pairs are the compatible ones of the module docstring. All the fits are one
    batch (:func:`proposal_sets`, then :func:`proposed`).
    """
    proposal = proposal_sets(edges, arcs, max_axis)
    return proposed(arcs, proposal, _fits_of(edges, proposal.sets, min_axis, max_axis))


class Proposal(NamedTuple):
    """The point sets :func:`propose` fits (``sets``: the turning arcs', their pieces', the
    pairs'), and what they came from."""

    turning: list
    pieces: list
    pairs: tuple
    pair_sets: list

    @property
    def sets(self) -> list:
        return [arc.ids for _, arc in self.turning] + [ids for split in self.pieces for ids in split] + self.pair_sets


def proposal_sets(edges: EdgeMap, arcs: list[Arc], max_axis: float) -> Proposal:
    """The point sets of :func:`propose`, to be fitted (their ellipses, or None, then go to
    :func:`proposed`).

    Examples
    --------
    >>> from visionfit.detection.arcs import find_arcs
    >>> from visionfit.detection.edges import detect_edges
    >>> yy, xx = np.mgrid[0:80, 0:100]
    >>> img = np.where(((xx - 50.3) / 30) ** 2 + ((yy - 40) / 20) ** 2 <= 1, 200.0, 30.0).astype(np.float32)
    >>> edges = detect_edges(img)
    >>> arcs = find_arcs(edges)
    >>> proposal = proposal_sets(edges, arcs, 100.0)
    >>> singles, pairs = proposed(arcs, proposal, _fits_of(edges, proposal.sets, 4.0, 100.0))
    >>> [round(c.ellipse.a) for c in singles][:1]
    [30]
    """
    turning = [(k, arc) for k, arc in enumerate(arcs) if arc.turn >= MIN_SINGLE_TURN]
    pieces = [_split_evenly(arc.ids, min(4, int(arc.turn // MIN_SINGLE_TURN)))
              if arc.turn >= 2 * MIN_SINGLE_TURN else [] for _, arc in turning]
    i, j = _compatible_pairs(edges, arcs, max_axis) if len(arcs) >= 2 else (np.zeros(0, int),) * 2
    i, j = i.tolist(), j.tolist()
    return Proposal(turning, pieces, (i, j), _joined(arcs, i, j))


def _joined(arcs: list[Arc], i: list[int], j: list[int]) -> list[np.ndarray]:
    """Per pair (i[k], j[k]), the ids of arc i[k] followed by those of arc j[k]: views of one
    array, concatenated at once (a concatenation per pair costs more than the copying)."""
    if not i:
        return []
    flat = np.concatenate([arcs[k].ids for pair in zip(i, j) for k in pair])
    return split_by_sizes(flat, [len(arcs[a].ids) + len(arcs[b].ids) for a, b in zip(i, j)])


def proposed(arcs: list[Arc], proposal: Proposal, ellipses: list) -> tuple[list, list]:
    """:func:`propose`'s candidates, given the ellipse (or None) of each of ``proposal.sets``
    (as :func:`_fits_of` gives them; example at :func:`proposal_sets`)."""
    fitted = iter(ellipses)
    whole = [next(fitted) for _ in proposal.turning]
    singles = []
    for (k, arc), ellipse, split in zip(proposal.turning, whole, proposal.pieces):
        piece_fits = [next(fitted) for _ in split]
        if ellipse is not None:
            singles.append(Candidate(ellipse, arc.polarity, arc.ids, "arc", (k,)))
            continue
        singles += [Candidate(e, arc.polarity, ids, "arc", (k,)) for ids, e in zip(split, piece_fits) if e is not None]
    i, j = proposal.pairs
    pairs = [Candidate(ellipse, arcs[a].polarity, ids, "arc pair", (a, b))
             for a, b, ids, ellipse in zip(i, j, proposal.pair_sets, fitted) if ellipse is not None]
    singles.sort(key=lambda c: -len(c.ids))
    pairs.sort(key=lambda c: -len(c.ids))
    return singles, pairs


def _split_evenly(ids: np.ndarray, n: int) -> list[np.ndarray]:
    """``np.array_split(ids, n)`` of a 1-D array (the first ``len % n`` parts one longer),
    without its overhead.

    Examples
    --------
    >>> [p.tolist() for p in _split_evenly(np.arange(7), 3)]
    [[0, 1, 2], [3, 4], [5, 6]]
    """
    size, extra = divmod(len(ids), n)
    ends = [(k + 1) * size + min(k + 1, extra) for k in range(n)]
    return [ids[end - size - (k < extra):end] for k, end in enumerate(ends)]


def _arc_frames(edges, arcs):
    """Midpoint and unit direction towards the concave side of each arc."""
    first = np.array([arc.ids[0] for arc in arcs])
    middle = np.array([arc.ids[len(arc.ids) // 2] for arc in arcs])
    last = np.array([arc.ids[-1] for arc in arcs])
    mids = edges.points[middle]
    d = 0.5 * (edges.points[first] + edges.points[last]) - mids
    inward = d / np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-9)[:, None]
    return mids, inward


def _compatible_pairs(edges, arcs, max_axis):
    """Arc pairs (i, j) among each other's nearest neighbours, each pair once, in the order
    the neighbour lists first name them, that pass the polarity, turn and concavity tests."""
    mids, inward = _arc_frames(edges, arcs)
    polarity = np.array([a.polarity for a in arcs])
    turn = np.array([a.turn for a in arcs])
    k = min(NEIGHBOURS + 1, len(arcs))
    dist, nbr = cKDTree(mids).query(mids, k=k, distance_upper_bound=2 * max_axis)
    i = np.repeat(np.arange(len(arcs)), k - 1)
    j = nbr[:, 1:].ravel()
    found = np.isfinite(dist[:, 1:].ravel())
    i, j = i[found], j[found]
    key = np.minimum(i, j) * len(arcs) + np.maximum(i, j)
    first = np.sort(first_occurrences(key))
    i, j = i[first], j[first]
    gap = mids[j] - mids[i]
    concave = (np.einsum("ij,ij->i", gap, inward[i]) > 0) & (np.einsum("ij,ij->i", -gap, inward[j]) > 0)
    keep = (polarity[i] == polarity[j]) & (turn[i] + turn[j] >= MIN_PAIR_TURN) & concave
    return i[keep], j[keep]
