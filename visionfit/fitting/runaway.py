"""One rule for every iterative fit (geometric, sampson, jeffreys): is there a finite best ellipse?

When the points follow a hyperbola, a parabola or a nearly straight line, the
cost of a fit keeps falling as the ellipse grows, ever more slowly: an
iteration then stops wherever its tolerances happen to be met along that
valley, hundreds of data extents out, at a place that depends on rounding
(rotating the points moves it), and calls that "converged". The rule: an answer
whose major semi-axis is beyond :data:`SUSPECT_EXTENTS` data extents is started
again from itself. A minimum stays where it is (a restart takes one step); an
answer that moves is followed, and one the restarts are still pushing outwards
(by more than :data:`GROWTH`) after :data:`ROUNDS` of them, or that the fit
itself then calls "unbounded", has no finite best ellipse; neither has one that
stalled out there (no step lowers the cost, though it is no minimum).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from .geometric import GeometricSolution

#: Answers with a major semi-axis beyond this many data extents are checked.
SUSPECT_EXTENTS = 3.0

#: A restart that lengthens the major semi-axis by more than this fraction is still growing.
GROWTH = 1e-3

#: Restarts that may each keep growing before the answer is declared to have no finite best ellipse.
ROUNDS = 5


def data_extent(points: np.ndarray) -> float:
    """The largest distance of a point from the centroid."""
    centred = points - points.sum(axis=0) / len(points)        # points.mean(axis=0), bit for bit
    return float(np.hypot(centred[:, 0], centred[:, 1]).max())


def settled(sol: GeometricSolution, points: np.ndarray, refit) -> GeometricSolution:
    """``sol``, the answer its restarts settle on, or an "unbounded" solution.

    Parameters
    ----------
    sol : GeometricSolution
        A fit's answer.
    points : ndarray, shape (N, 2)
        The fitted points.
    refit : callable
        ``refit(solution) -> GeometricSolution``: the same method with the same
        options, started from ``solution``'s ellipse.
    """
    if sol.status in ("unbounded", "degenerate"):
        return sol
    extent = data_extent(points) if sol.extent is None else sol.extent
    current, iterations, grew = sol, sol.iterations, False
    for _ in range(ROUNDS):
        axis = max(current.semi_axes)
        if axis <= SUSPECT_EXTENTS * extent:
            break
        if current.status == "stalled":
            return _unbounded(current, iterations, extent, "stopped on a slope")
        again = refit(current)
        iterations += again.iterations
        if again.status in ("unbounded", "degenerate"):
            return replace(again, iterations=iterations)
        if abs(max(again.semi_axes) - axis) <= GROWTH * axis:
            break                                       # a minimum: the restart stays put
        grew, current = max(again.semi_axes) > axis, again
    else:
        if grew:
            return _unbounded(current, iterations, extent, "keeps growing when started again from its answer")
    return current if current is sol else replace(current, iterations=iterations)


def _unbounded(sol, iterations, extent, how) -> GeometricSolution:
    size = max(sol.semi_axes) / extent if extent > 0 else math.inf
    return replace(sol, iterations=iterations, status="unbounded", message=(
        f"no finite best ellipse: the fit {how}, with a major semi-axis of {size:.3g} data extents "
        "(the cost keeps falling as the ellipse grows: the points follow a hyperbola, a parabola "
        "or a nearly straight line)"))
