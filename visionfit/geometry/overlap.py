"""Area of the intersection of two ellipses, by Green's theorem.

The boundary of the intersection is made of arcs of either ellipse that lie
inside the other. Over an arc t1..t2 of ``c + R(t)``, with R(t) the parametric
offset, ``integral of (x dy - y dx) = a b (t2 - t1) + c x (R(t2) - R(t1))``, so
once the crossing parameters are known the area is exact in closed form.
The crossings are bracketed on a fine grid and refined by bisection.
"""

from __future__ import annotations

import math

import numpy as np

_GRID = 720
_BISECTION_STEPS = 60


def _inside_value(ellipse, points) -> np.ndarray:
    """Negative inside, zero on, positive outside (normalised so the centre is -1)."""
    u = ellipse.to_local(points)
    return (u[:, 0] / ellipse.a) ** 2 + (u[:, 1] / ellipse.b) ** 2 - 1.0


def _crossings(first, second) -> np.ndarray:
    """Parameter values of ``first`` where it crosses ``second``, sorted in [0, 2 pi)."""
    t = np.linspace(0.0, 2 * math.pi, _GRID + 1)
    f = _inside_value(second, first.point_at(t))
    change = np.nonzero(np.signbit(f[:-1]) != np.signbit(f[1:]))[0]
    if change.size == 0:
        return change.astype(float)
    lo, hi = t[change], t[change + 1]
    flo = f[change]
    for _ in range(_BISECTION_STEPS):
        mid = 0.5 * (lo + hi)
        fm = _inside_value(second, first.point_at(mid))
        same = np.signbit(fm) == np.signbit(flo)
        lo = np.where(same, mid, lo)
        flo = np.where(same, fm, flo)
        hi = np.where(same, hi, mid)
    return np.sort(0.5 * (lo + hi) % (2 * math.pi))


def _arc_integral(ellipse, t1: float, t2: float) -> float:
    r1, r2 = ellipse.point_at(np.array([t1, t2])) - np.asarray(ellipse.center)
    cx, cy = ellipse.center
    dx, dy = r2 - r1
    return ellipse.a * ellipse.b * (t2 - t1) + cx * dy - cy * dx


def _inside_arcs_integral(first, second, crossings) -> float:
    """Sum of (x dy - y dx) over the arcs of ``first`` that lie inside ``second``."""
    bounds = np.concatenate([crossings, [crossings[0] + 2 * math.pi]])
    total = 0.0
    for t1, t2 in zip(bounds[:-1], bounds[1:]):
        mid = first.point_at(np.array([0.5 * (t1 + t2)]))
        if _inside_value(second, mid)[0] < 0:
            total += _arc_integral(first, t1, t2)
    return total


def intersection_area(first, second) -> float:
    """Area common to two :class:`~visionfit.Ellipse` regions."""
    if _coincide(first, second):
        return min(first.area, second.area)
    c1 = _crossings(first, second)
    c2 = _crossings(second, first)
    if c1.size < 2 or c2.size < 2:
        if _contains_all(second, first):
            return first.area
        if _contains_all(first, second):
            return second.area
        return 0.0
    area = 0.5 * (_inside_arcs_integral(first, second, c1) + _inside_arcs_integral(second, first, c2))
    return float(min(max(area, 0.0), first.area, second.area))


def _contains_all(outer, inner) -> bool:
    """Whether ``inner``'s boundary lies within ``outer`` (checked on the grid)."""
    t = np.linspace(0.0, 2 * math.pi, _GRID, endpoint=False)
    return bool(np.all(_inside_value(outer, inner.point_at(t)) <= 1e-12))


def _coincide(first, second) -> bool:
    """Same curve to rounding: the crossing search would only see noise."""
    t = np.linspace(0.0, 2 * math.pi, 64, endpoint=False)
    return bool(np.max(np.abs(_inside_value(second, first.point_at(t)))) < 1e-10)
