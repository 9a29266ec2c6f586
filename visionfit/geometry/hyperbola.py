"""Orthogonal distance from points to a hyperbola.

In the hyperbola's frame the curve is ``k1 x^2 + k2 y^2 = 1`` with k1 = 1/a^2,
k2 = -1/b^2. The foot point of u satisfies ``x_i = u_i / (1 + lam k_i)`` for a
Lagrange multiplier lam that is a root of a quartic; all four roots are found
at once (eigenvalues of companion matrices, one per point) and the nearest real
candidate is kept.
"""

from __future__ import annotations

import math

import numpy as np


def hyperbola_distance(points, center, semi_axes, angle) -> np.ndarray:
    """Distance from each (N, 2) point to the hyperbola (transverse, conjugate semi-axes)."""
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    c, s = math.cos(angle), math.sin(angle)
    u = (p - np.asarray(center, dtype=float)) @ np.array([[c, -s], [s, c]])
    k1, k2 = 1.0 / semi_axes[0] ** 2, -1.0 / semi_axes[1] ** 2
    u1, u2 = u[:, 0] ** 2, u[:, 1] ** 2
    n = len(p)
    coeffs = np.zeros((n, 5))
    coeffs[:] = -np.polymul([k1 * k1, 2 * k1, 1.0], [k2 * k2, 2 * k2, 1.0])
    coeffs[:, 2] += k1 * u1 * k2 * k2 + k2 * u2 * k1 * k1
    coeffs[:, 3] += 2 * k1 * k2 * (u1 + u2)
    coeffs[:, 4] += k1 * u1 + k2 * u2
    companion = np.zeros((n, 4, 4))
    companion[:, 0, :] = -coeffs[:, 1:] / coeffs[:, :1]
    companion[:, 1, 0] = companion[:, 2, 1] = companion[:, 3, 2] = 1.0
    lam = np.linalg.eigvals(companion)
    real = np.abs(lam.imag) <= 1e-7 * np.maximum(1.0, np.abs(lam.real))
    lam = lam.real
    with np.errstate(divide="ignore", invalid="ignore"):
        x = u[:, :1] / (1 + lam * k1)
        y = u[:, 1:] / (1 + lam * k2)
        d = np.hypot(x - u[:, :1], y - u[:, 1:])
    d = np.where(real & np.isfinite(d), d, np.inf)
    best = d.min(axis=1)
    return _fallback_near_axes(best, u, semi_axes)


def _fallback_near_axes(best, u, semi_axes):
    """Points on the symmetry axes can make the multiplier singular: use the vertex distance."""
    a = semi_axes[0]
    vertex = np.hypot(np.abs(u[:, 0]) - a, u[:, 1])
    return np.where(np.isfinite(best), np.minimum(best, vertex), vertex)


def hyperbola_branches(center, semi_axes, angle, s) -> list[np.ndarray]:
    """Points of both branches at parameters ``s``: ``center + Q(angle) (+-a cosh s, b sinh s)``."""
    (cx, cy), (a, b) = center, semi_axes
    c, si = math.cos(angle), math.sin(angle)
    s = np.asarray(s, dtype=float)
    branches = []
    for sign in (1.0, -1.0):
        u, v = sign * a * np.cosh(s), b * np.sinh(s)
        branches.append(np.column_stack([cx + c * u - si * v, cy + si * u + c * v]))
    return branches
