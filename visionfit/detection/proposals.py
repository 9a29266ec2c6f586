"""The candidates of one edge map: arcs and arc pairs (:mod:`~visionfit.detection.candidates`)
and thin ellipses from whole connected sets (:mod:`~visionfit.detection.thin`), their first
direct fits made in one batch.

Each direct fit depends only on its own points, so fitting the two stages' point sets
together gives every set the ellipse it gets alone, to the bit; each stage then applies
its own limits (:func:`~visionfit.detection.candidate_fits.fits_within`). One batch
instead of two saves the fixed cost of a batch (about a hundred array operations on a
few dozen sets) on every level of the pyramid.
"""

from __future__ import annotations

import math

import numpy as np

from .arcs import Arc
from .candidate_fits import direct_fit_rows, fits_within
from .candidates import MAX_CANDIDATE_RMS, ellipses_of, proposal_sets, proposed
from .edges import EdgeMap
from .thin import thin_from_fits, thin_sets

__all__ = ["all_candidates"]


def all_candidates(edges: EdgeMap, arcs: list[Arc], unexplained: EdgeMap, min_axis: float,
                   max_axis: float) -> tuple[list, list, list]:
    """``propose(edges, arcs, ...)`` and ``thin_candidates(unexplained, ...)``: (single-arc
    candidates, arc-pair candidates, thin candidates), the same candidates as those two give.

    ``unexplained`` is ``edges`` with some pixels taken out of its ``index`` (the same points).

    Examples
    --------
    >>> from visionfit.detection.arcs import find_arcs
    >>> from visionfit.detection.edges import detect_edges
    >>> yy, xx = np.mgrid[0:90, 0:90]
    >>> edges = detect_edges(np.where(np.hypot(xx - 45.2, yy - 44.7) <= 25, 200.0, 30.0).astype(np.float32))
    >>> singles, pairs, thin = all_candidates(edges, find_arcs(edges), edges, 4.0, 90.0)
    >>> round(singles[0].ellipse.a), thin
    (25, [])
    """
    proposal = proposal_sets(edges, arcs, max_axis)
    arc_sets, chain_sets = proposal.sets, thin_sets(unexplained)
    sets = arc_sets + chain_sets
    if not sets:
        return [], [], []
    rows, rms = direct_fit_rows(np.take(edges.points, np.concatenate(sets), axis=0), [len(s) for s in sets])
    n = len(arc_sets)
    singles, pairs = proposed(arcs, proposal, ellipses_of(
        fits_within(rows[:n], rms[:n], min_axis=min_axis, max_axis=max_axis, max_rms=MAX_CANDIDATE_RMS)))
    thin = thin_from_fits(unexplained, chain_sets, fits_within(rows[n:], rms[n:], max_axis=max_axis, max_rms=math.inf),
                          min_axis, max_axis)
    return singles, pairs, thin
