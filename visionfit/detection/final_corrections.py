"""Steps shared by the final fits (edges, regions, strokes, thin ellipses): the points a fit
uses, the ellipse's outward normals at points, and the correction of the inward shift that
smoothing gives curved outlines.
"""

from __future__ import annotations

import math

import numpy as np

from .._arrays import segment_starts
from ..geometry.conics import Ellipse


def spread(points: np.ndarray, most: int) -> np.ndarray:
    """At most ``most`` of the points, evenly spread over their order (edge-map order is by row)."""
    if len(points) <= most:
        return points
    return points[np.linspace(0, len(points) - 1, most).round().astype(np.intp)]


def outward_normals(ellipse: Ellipse, points: np.ndarray) -> np.ndarray:
    """Unit normals (N, 2) of the ellipse's level curve through each point, pointing outwards
    (the gradient of ``(x/a)^2 + (y/b)^2`` in the ellipse's frame, turned back to the image's).

    Examples
    --------
    >>> outward_normals(Ellipse((0, 0), (2, 1), 0.0), np.array([[2.0, 0.0], [0.0, -1.0]])).tolist()
    [[1.0, 0.0], [0.0, -1.0]]
    """
    grad = ellipse.to_local(points) / np.array([ellipse.a ** 2, ellipse.b ** 2])
    grad /= np.maximum(np.hypot(grad[:, 0], grad[:, 1]), 1e-300)[:, None]
    c, s = math.cos(ellipse.angle), math.sin(ellipse.angle)
    return grad @ np.array([[c, s], [-s, c]])


def blur_corrected(ellipses: list[Ellipse], point_sets: list[np.ndarray], variance: float) -> list[Ellipse]:
    """Each ellipse with its semi-axes grown so that its normal displacement best matches
    ``variance * k / 2`` at its points, all at once.

    At parameter t the normal displacement of the semi-axes' changes (da, db) is
    ``(b cos^2 t da + a sin^2 t db) / W`` and the curvature is ``a b / W^3``, with
    ``W = sqrt(a^2 sin^2 t + b^2 cos^2 t)``; (da, db) is their least-squares match
    over the points (2x2 normal equations per ellipse).
    """
    if not ellipses:
        return []
    par = np.array([(e.center[0], e.center[1], e.a, e.b, math.cos(e.angle), math.sin(e.angle)) for e in ellipses])
    da, db = blur_steps(par, np.concatenate(point_sets), np.array([len(pts) for pts in point_sets]), variance)
    return [_grown(e, e.a + step_a, e.b + step_b) for e, step_a, step_b in zip(ellipses, da.tolist(), db.tolist())]


def _grown(e: Ellipse, a: float, b: float) -> Ellipse:
    """``Ellipse(e.center, (a, b), e.angle)``, without its checks where ``e`` was checked and
    ``a >= b > 0`` are finite (the same ellipse)."""
    if a >= b > 0 and math.isfinite(a):
        return Ellipse._trusted(e.center, (a, b), e.angle)
    return Ellipse(e.center, (a, b), e.angle)


def blur_steps(par: np.ndarray, pts: np.ndarray, counts: np.ndarray, variance: float) -> tuple[np.ndarray, np.ndarray]:
    """The semi-axes' changes (da, db) of :func:`blur_corrected`, per ellipse given as a row
    (cx, cy, a, b, cos angle, sin angle) of ``par``, its points ``counts`` consecutive rows of ``pts``."""
    start = segment_starts(counts)
    cx, cy, a, b, ca, sa = (np.repeat(par[:, j], counts) for j in range(6))
    dx, dy = pts[:, 0] - cx, pts[:, 1] - cy
    t = np.arctan2((sa * -dx + ca * dy) / b, (ca * dx + sa * dy) / a)
    c2, s2 = np.cos(t) ** 2, np.sin(t) ** 2
    w = np.sqrt(a * a * s2 + b * b * c2)
    d1, d2 = b * c2 / w, a * s2 / w
    target = 0.5 * variance * a * b / w**3
    g11, g12, g22, r1, r2 = np.add.reduceat(np.column_stack([d1 * d1, d1 * d2, d2 * d2, d1 * target, d2 * target]),
                                            start, axis=0).T
    det = g11 * g22 - g12 * g12
    return (g22 * r1 - g12 * r2) / det, (g11 * r2 - g12 * r1) / det
