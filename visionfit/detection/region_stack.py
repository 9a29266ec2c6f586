"""All region outlines of an image at once: one array of points, per-outline sums.

The regions source fits every outline several times (a direct fit, robust refits, a
final orthogonal-distance fit) and measures each fit's support. One outline at a time
that costs numpy's per-call overhead per outline and per step; here the outlines are
stacked (:class:`Stack`) and each step is a few array operations over all of them:

- :func:`direct_fits`: Fitzgibbon's direct fit of each outline's kept points, all at once
  (:func:`.candidate_fits.direct_fit_rows`, the edge detector's);
- :func:`signed_distances`: exact signed orthogonal distances of every point to its
  outline's ellipse (foot points of :mod:`visionfit.geometry.ellipse_distance`);
- :func:`orthogonal_fits`: the geometric (orthogonal-distance) fit, Gauss-Newton on the
  five ellipse parameters with every point's foot parameter eliminated (the derivative of
  a point's distance at its foot point), all outlines stepped together, a step kept only
  where it lowers that outline's sum of squared distances;
- :func:`group_medians`, :meth:`Stack.sums`: per-outline medians and sums.

Ellipses are rows (cx, cy, a, b, angle) of a (K, 5) array with a >= b.
"""

from __future__ import annotations

import numpy as np

from .._arrays import positions_in_segments, segment_starts
from ..geometry.ellipse_distance import foot_points_local
from .candidate_fits import direct_fit_rows

#: Gauss-Newton steps of :func:`orthogonal_fits` at most.
MAX_STEPS = 30


class Stack:
    """K point sets (at least one point each) as one (M, 2) array ``points`` in set order,
    with ``sizes``, ``starts`` and ``group`` (each point's set).

    Examples
    --------
    >>> s = Stack([np.zeros((3, 2)), np.ones((2, 2))])
    >>> s.sums(s.points[:, 0]).tolist(), s.group.tolist()
    ([0.0, 2.0], [0, 0, 0, 1, 1])
    """

    def __init__(self, point_sets):
        points = np.concatenate(point_sets).astype(np.float64) if len(point_sets) else np.zeros((0, 2))
        self._set(points, np.array([len(s) for s in point_sets], dtype=np.intp))

    def _set(self, points: np.ndarray, sizes: np.ndarray) -> None:
        self.points, self.sizes = points, sizes.astype(np.intp)
        self.starts = segment_starts(self.sizes).astype(np.intp)
        self.group = np.repeat(np.arange(len(self.sizes)), self.sizes)
        self.k = len(self.sizes)

    def sums(self, values: np.ndarray) -> np.ndarray:
        """Per-set sums of per-point ``values`` (M, ...) -> (K, ...)."""
        if self.k == 0:
            return np.zeros((0,) + values.shape[1:])
        return np.add.reduceat(values, self.starts, axis=0)

    def local_index(self) -> np.ndarray:
        """Each point's index within its set."""
        return positions_in_segments(self.sizes)

    def subset(self, keep: np.ndarray) -> Stack:
        """The sets with ``keep`` (K,) True."""
        return _stack(self.points[keep[self.group]], self.sizes[keep])

    def masked(self, mask: np.ndarray) -> Stack:
        """Each set's points with ``mask`` (M,) True (all K sets kept)."""
        return _stack(self.points[mask], np.bincount(self.group[mask], minlength=self.k))

    def spread(self, most: int) -> Stack:
        """At most ``most`` points of each set, evenly spread over its order
        (:func:`~visionfit.detection.final_corrections.spread` of each)."""
        m = np.minimum(self.sizes, most)
        sample = np.repeat(np.arange(self.k), m)
        j = positions_in_segments(m)
        n = self.sizes[sample]
        local = np.where(n <= most, j, np.rint(j * ((n - 1) / max(most - 1, 1))).astype(np.intp))
        return _stack(self.points[self.starts[sample] + local], m)

    def sets(self) -> list[np.ndarray]:
        """The point sets again."""
        return np.split(self.points, self.starts[1:])


def _stack(points: np.ndarray, sizes: np.ndarray) -> Stack:
    out = Stack.__new__(Stack)
    out._set(points, sizes)
    return out


def group_medians(stack: Stack, values: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """The median of each set's ``values`` among its points with ``weights`` True (NaN for none).

    Examples
    --------
    >>> s = Stack([np.zeros((4, 2)), np.zeros((3, 2))])
    >>> group_medians(s, np.array([4., 1, 3, 2, 9, 7, 8]), np.ones(7, bool)).tolist()
    [2.5, 8.0]
    """
    g = np.where(weights, stack.group, stack.k)
    by_value = np.argsort(values)
    order = by_value[np.argsort(g[by_value], kind="stable")]      # by set, then value (a lexsort, faster)
    counts = np.bincount(g, minlength=stack.k + 1)[:stack.k]
    first = segment_starts(counts)
    lo = np.minimum(first + (counts - 1) // 2, len(values) - 1)
    hi = np.minimum(first + counts // 2, len(values) - 1)
    med = 0.5 * (values[order[lo]] + values[order[hi]]) if len(values) else np.zeros(stack.k)
    return np.where(counts > 0, med, np.nan)


def direct_fits(stack: Stack, keep: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(ellipses (K, 5), ok (K,)): the direct fit (:func:`.candidate_fits.direct_fit_rows`) of
    each set's points with ``keep`` True; ok is False (the row NaN) where they admit no
    ellipse (under six points, collinear, a parabola's)."""
    kept = stack.masked(keep)
    ellipses = direct_fit_rows(kept.points, kept.sizes, max_rms=None)[0]
    return ellipses, np.isfinite(ellipses[:, 0])


def local_points(ellipses: np.ndarray, stack: Stack) -> tuple[np.ndarray, ...]:
    """(points in their ellipse's frame, cos and sin of its angle, its a and b), per point."""
    g = stack.group
    c, s = np.cos(ellipses[:, 4])[g], np.sin(ellipses[:, 4])[g]
    dx, dy = stack.points[:, 0] - ellipses[g, 0], stack.points[:, 1] - ellipses[g, 1]
    return np.column_stack([c * dx + s * dy, c * dy - s * dx]), c, s, ellipses[g, 2], ellipses[g, 3]


def signed_distances(ellipses: np.ndarray, stack: Stack) -> tuple[np.ndarray, np.ndarray]:
    """(signed orthogonal distances (M,), foot points (M, 2) in the ellipse's frame) of every
    point to its set's ellipse: positive outside."""
    u, _, _, a, b = local_points(ellipses, stack)
    foot = foot_points_local(u, a, b)
    outside = np.where((u[:, 0] / a) ** 2 + (u[:, 1] / b) ** 2 > 1, 1.0, -1.0)
    return outside * np.hypot(u[:, 0] - foot[:, 0], u[:, 1] - foot[:, 1]), foot


def _distances_and_jacobian(ellipses: np.ndarray, stack: Stack) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(signed distances, their derivatives (M, 5) in (cx, cy, a, b, angle), foot points).

    At its foot point a distance's derivative in the foot's parameter is zero, so the
    derivatives are those of n . (u - foot) with the foot's parameter held, n the unit
    outward normal there."""
    u, c, s, a, b = local_points(ellipses, stack)
    foot = foot_points_local(u, a, b)
    nx, ny = foot[:, 0] / (a * a), foot[:, 1] / (b * b)
    norm = np.maximum(np.hypot(nx, ny), 1e-300)
    nx, ny = nx / norm, ny / norm
    d = nx * (u[:, 0] - foot[:, 0]) + ny * (u[:, 1] - foot[:, 1])
    jac = np.column_stack([-(c * nx - s * ny), -(s * nx + c * ny), -nx * foot[:, 0] / a, -ny * foot[:, 1] / b,
                           nx * u[:, 1] - ny * u[:, 0]])
    return d, jac, foot


def orthogonal_fits(ellipses: np.ndarray, stack: Stack, xtol: float) -> tuple:
    """(ellipses, steps taken, converged, (signed distances, foot points, the distances'
    derivatives) of the points at the ellipses) of the orthogonal-distance fits of all sets,
    started from ``ellipses``.

    A set has converged when its last step moves its points by under ``xtol`` of its RMS
    radius (the centre's and semi-axes' changes, and the angle's times a - b). A step that
    would raise a set's sum of squared distances is not taken and ends that set's
    iteration (converged if the step before was under ``10 xtol``). Each step works on
    the points of the sets still iterating only."""
    e = ellipses.copy()
    radius = _rms_radius(stack)
    converged = np.zeros(stack.k, bool)
    steps = np.zeros(stack.k, np.intp)
    last = np.full(stack.k, np.inf)
    idx, sub = np.arange(stack.k), stack
    d, jac, foot = _distances_and_jacobian(e, stack)
    at_fit = (d.copy(), foot.copy(), jac.copy())
    cost = stack.sums(d * d)
    for _ in range(MAX_STEPS):
        normal = sub.sums(jac[:, :, None] * jac[:, None, :])
        normal += np.eye(5) * (1e-12 * np.trace(normal, axis1=1, axis2=2) + 1e-300)[:, None, None]
        step = -np.linalg.solve(normal, sub.sums(jac * d[:, None])[:, :, None])[:, :, 0]
        trial = _ordered(e[idx] + step)
        d_new, jac_new, foot_new = _distances_and_jacobian(trial, sub)
        cost_new = sub.sums(d_new * d_new)
        moves = np.maximum(np.max(np.abs(step[:, :4]), axis=1), np.abs(step[:, 4]) * (e[idx, 2] - e[idx, 3]))
        size = moves / np.maximum(radius[idx], 1e-300)
        better = (trial[:, 3] > 0) & np.isfinite(cost_new) & (cost_new <= cost[idx] * (1 + 1e-12) + 1e-300)
        e[idx[better]] = trial[better]
        cost[idx[better]] = cost_new[better]
        steps[idx[better]] += 1
        taken = np.flatnonzero(better[sub.group])
        rows = stack.starts[idx[sub.group[taken]]] + sub.local_index()[taken]
        at_fit[0][rows], at_fit[1][rows], at_fit[2][rows] = d_new[taken], foot_new[taken], jac_new[taken]
        done = size < xtol
        converged[idx] |= done | (~better & (last[idx] < 10 * xtol))
        last[idx[better]] = size[better]
        going = better & ~done
        if not going.any():
            break
        moved, keep = better[sub.group], going[sub.group]
        d = np.where(moved, d_new, d)[keep]
        jac = np.where(moved[:, None], jac_new, jac)[keep]
        idx, sub = idx[going], sub.subset(going)
    return e, steps, converged, at_fit


def _rms_radius(stack: Stack) -> np.ndarray:
    centre = stack.sums(stack.points) / np.maximum(stack.sizes, 1)[:, None]
    spread = stack.points - centre[stack.group]
    return np.sqrt(stack.sums(np.einsum("ij,ij->i", spread, spread)) / np.maximum(stack.sizes, 1))


def _ordered(ellipses: np.ndarray) -> np.ndarray:
    """Rows with a >= b (the axes swapped and the angle turned where a step crossed them),
    angles in [0, pi), semi-axes positive."""
    e = ellipses.copy()
    a, b = np.abs(ellipses[:, 2]), np.abs(ellipses[:, 3])
    e[:, 2], e[:, 3] = np.maximum(a, b), np.minimum(a, b)
    e[:, 4] = np.mod(ellipses[:, 4] + np.where(b > a, 0.5 * np.pi, 0.0), np.pi)
    return e


#: Fits whose distances' derivatives are this close to rank deficient (smallest over largest
#: singular value; a near-circle's angle) get their covariance from the QR-based
#: :func:`visionfit.fitting.uncertainty.fit_covariance`, which decides its rank test exactly.
NEAR_SINGULAR = 1e-6


def covariances(jac: np.ndarray, rss: np.ndarray, stack: Stack) -> tuple[np.ndarray, np.ndarray]:
    """(covariances (K, 5, 5), decided (K,)): the first-order covariance ``sigma^2 (J^T J)^-1``
    of each orthogonal-distance fit, ``sigma^2 = RSS / (N - 5)``, J the distances'
    derivatives at the fit (:func:`orthogonal_fits`): the KCR bound at the fit, as
    :func:`~visionfit.fitting.uncertainty.fit_covariance` computes it one fit at a time.
    ``decided`` is False where J is near rank deficient (:data:`NEAR_SINGULAR`) or N <= 5."""
    normal = stack.sums(jac[:, :, None] * jac[:, None, :])
    scale = np.sqrt(np.maximum(np.einsum("kii->ki", normal), 1e-300))
    unit = normal / (scale[:, :, None] * scale[:, None, :])
    eig = np.linalg.eigvalsh(normal)            # unscaled, as the QR rule's test of J's columns
    decided = (eig[:, 0] > NEAR_SINGULAR ** 2 * eig[:, -1]) & (stack.sizes > 5) & (rss > 0)
    unit[~decided] = np.eye(5)
    inverse = np.linalg.inv(unit) / (scale[:, :, None] * scale[:, None, :])
    sigma2 = rss / np.maximum(stack.sizes - 5, 1)
    return sigma2[:, None, None] * inverse, decided
