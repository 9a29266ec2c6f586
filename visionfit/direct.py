"""Direct (Fitzgibbon) ellipse fits of many point sets at once, for the detector.

Each set is centred on its centroid and scaled to unit RMS radius, where the
6x6 scatter matrix of the design matrix is well conditioned for any edge arc
of a few pixels' extent and more; the scatter comes from fourteen moments of
the normalised points, summed per set in one pass over all points. Halir and
Flusser's reduction then leaves a 3x3 eigenproblem per set, solved for all
sets together, and the classification and geometry of the conics are
whole-array operations (the same rules as :class:`visionfit.conic.Conic`).
The answers agree with ``fit(points, "fitzgibbon", normalize=True)`` to
rounding (about 1e-9 relative on detector arcs); exact or nearly exact points
are fine too, since the smallest eigenvalue is then only rounding noise around
zero. Python loops only to wrap the results.
"""

from __future__ import annotations

import math

import numpy as np

from ._arrays import segment_starts
from .conic_stack import ellipse_geometry_stack
from .ellipse import Ellipse

_CONSTRAINT_INV = np.array([[0.0, 0.0, 0.5], [0.0, -1.0, 0.0], [0.5, 0.0, 0.0]])
#: Sets this small, or this close to collinear (the 3x3 linear block of the normalised
#: scatter nearly singular), get no fit.
_MIN_POINTS = 6
_SINGULAR = 1e-10
#: Where the 3x3 blocks of the scatter matrix (linear x linear, quadratic x linear,
#: quadratic x quadratic) find their moments among the 14 of :func:`_moments` and the count.
_BLOCKS = np.array([2, 3, 0, 3, 4, 1, 0, 1, 14,
                    5, 6, 2, 6, 7, 3, 7, 8, 4,
                    9, 10, 11, 10, 11, 12, 11, 12, 13])


def direct_fits(points: np.ndarray, counts, *, min_axis: float = 0.0, max_axis: float = math.inf,
                max_rms: float | None = math.inf) -> list:
    """Fitzgibbon fits of consecutive point sets: (Ellipse, RMS Sampson distance) or None each.

    Parameters
    ----------
    points : ndarray, shape (N, 2)
        The sets one after another.
    counts : sequence of int
        The size of each set (summing to N).
    min_axis, max_axis : float
        Fits whose semi-minor axis is below ``min_axis`` or whose semi-major axis is
        above ``max_axis`` give None.
    max_rms : float or None
        Fits farther than this (RMS Sampson distance, pixels) from their points give
        None; None skips the distances (the RMS is then NaN).

    Returns
    -------
    list
        Per set, ``(ellipse, rms)`` with the RMS first-order (Sampson) distance of
        the set's points to the fitted conic in pixels, or None when the set has
        fewer than six points, is (nearly) collinear, fits no ellipse, or fails the
        limits above.

    Examples
    --------
    >>> pts = np.vstack([Ellipse((5, 4), (3, 2), 0.5).sample(12), Ellipse((0, 0), (9, 1), 2.0).sample(30)])
    >>> [[round(v, 6) for v in e.semi_axes] for e, _ in direct_fits(pts, [12, 30])]
    [[3.0, 2.0], [9.0, 1.0]]
    """
    counts = np.asarray(counts, dtype=np.intp)
    k = len(counts)
    if k == 0:
        return []
    usable = counts >= _MIN_POINTS
    start = segment_starts(counts)
    limits = {"min_axis": min_axis, "max_axis": max_axis, "max_rms": max_rms}
    if not usable.all():   # reduceat cannot sum empty sets
        return _with_small_sets(points, counts, start, usable, limits)
    centroid = np.add.reduceat(points, start, axis=0) / counts[:, None]
    centred = points - np.repeat(centroid, counts, axis=0)
    scale = np.sqrt(np.add.reduceat(np.einsum("ij,ij->i", centred, centred), start) / counts)
    q = centred / np.repeat(np.where(scale > 0, scale, 1.0), counts)[:, None]
    coeffs, ok = _solve(_moments(q, start), counts)
    ok &= scale > 0
    center, axes, angle, is_ellipse = ellipse_geometry_stack(coeffs)
    cx, cy = centroid[:, 0] + scale * center[:, 0], centroid[:, 1] + scale * center[:, 1]
    a, b = axes[:, 0] * scale, axes[:, 1] * scale
    with np.errstate(invalid="ignore"):
        ok &= is_ellipse & np.isfinite(cx) & np.isfinite(cy) & np.isfinite(a) & (b > 0)
        ok &= (b >= min_axis) & (a <= max_axis)
    if max_rms is None:
        rms = np.full(k, np.nan)
    else:
        rms = scale * np.sqrt(np.add.reduceat(_sampson_squares(np.repeat(coeffs, counts, axis=0), q), start) / counts)
        ok &= np.isfinite(rms) & (rms <= max_rms)
    cx, cy, a, b, angle, rms = (v.tolist() for v in (cx, cy, a, b, angle, rms))
    trusted = Ellipse._trusted     # finite, a >= b > 0 and angle in [0, pi): checked above
    return [(trusted((cx[j], cy[j]), (a[j], b[j]), angle[j]), rms[j]) if good else None
            for j, good in enumerate(ok.tolist())]


def _with_small_sets(points, counts, start, usable, limits) -> list:
    out = [None] * len(counts)
    big = np.flatnonzero(usable)
    if big.size:
        pieces = np.concatenate([np.arange(start[j], start[j] + counts[j]) for j in big])
        for j, r in zip(big, direct_fits(points[pieces], counts[big], **limits)):
            out[j] = r
    return out


def _moments(q: np.ndarray, start: np.ndarray) -> np.ndarray:
    """Per set, the sums of x^i y^j for 1 <= i + j <= 4 (14 columns, x-major)."""
    x, y = q[:, 0], q[:, 1]
    xx, xy, yy = x * x, x * y, y * y
    cols = np.column_stack([x, y, xx, xy, yy, xx * x, xx * y, x * yy, yy * y,
                            xx * xx, xx * xy, xx * yy, xy * yy, yy * yy])
    return np.add.reduceat(cols, start, axis=0)


def _solve(m: np.ndarray, counts: np.ndarray):
    """Coefficients (A..F, in the normalised frame, 4AC - B^2 = 1) and which sets succeeded."""
    k = len(m)
    n = counts.astype(float)
    blocks = np.concatenate([m, n[:, None]], axis=1)[:, _BLOCKS].reshape(k, 3, 3, 3)
    s22, s12, s11 = blocks[:, 0].copy(), blocks[:, 1], blocks[:, 2]
    ok = np.linalg.det(s22) > _SINGULAR * n**3
    ok &= np.isfinite(m).all(axis=1)
    s22[~ok] = np.eye(3)
    T = -np.linalg.solve(s22, np.transpose(s12, (0, 2, 1)))
    W = s11 + s12 @ T
    W = 0.5 * (W + np.transpose(W, (0, 2, 1)))
    M = _CONSTRAINT_INV @ W
    ok &= np.isfinite(M).all(axis=(1, 2))
    M[~ok] = np.eye(3)
    _, vectors = np.linalg.eig(M)
    vectors = np.real(vectors)
    cond = 4 * vectors[:, 0] * vectors[:, 2] - vectors[:, 1] ** 2
    best = np.argmax(cond / np.sum(vectors**2, axis=1), axis=1)
    rows = np.arange(k)
    cond_best = cond[rows, best]
    ok &= cond_best > 0
    u = vectors[rows, :, best] / np.sqrt(np.where(ok, cond_best, 1.0))[:, None]
    return np.concatenate([u, np.einsum("kij,kj->ki", T, u)], axis=1), ok


def _sampson_squares(c: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Squared first-order distance of each point q to its row of conic coefficients c."""
    A, B, C, D, E, F = c.T
    x, y = q[:, 0], q[:, 1]
    value = A * x * x + B * x * y + C * y * y + D * x + E * y + F
    gx, gy = 2 * A * x + B * y + D, B * x + 2 * C * y + E
    return value * value / np.maximum(gx * gx + gy * gy, 1e-300)
