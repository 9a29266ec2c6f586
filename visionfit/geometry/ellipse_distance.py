"""Exact orthogonal distance from points to an ellipse.

The foot point of each point on ``x^2/a^2 + y^2/b^2 = 1`` comes from Eberly's
secular equation ("Distance from a point to an ellipse"), solved by a
safeguarded Newton iteration in a form that keeps full precision near the
centre of thin ellipses.
"""

from __future__ import annotations

import numpy as np

_NEWTON_STEPS = 60
#: Newton steps taken on the whole array before only the unconverged points are iterated.
_WHOLE_ARRAY_STEPS = 8
#: Relative Newton step that counts as converged: a few units in the last place.
_ROUNDING = 8e-15


def foot_points_local(local, p, q):
    """Nearest points of x^2/p^2 + y^2/q^2 = 1 to points given in that frame (any p, q > 0;
    or arrays of p >= q, one value per point)."""
    if np.ndim(p) or np.ndim(q):
        foot = _closest_on_canonical(np.abs(local[:, 0]), np.abs(local[:, 1]), p, q)
        return foot * np.where(local < 0, -1.0, 1.0)
    swap = q > p
    u = local[:, ::-1] if swap else local
    big, small = (q, p) if swap else (p, q)
    foot = _closest_on_canonical(np.abs(u[:, 0]), np.abs(u[:, 1]), big, small)
    foot *= np.where(u < 0, -1.0, 1.0)
    return foot[:, ::-1] if swap else foot


def _closest_on_canonical(u, v, a, b):
    """Foot points on x^2/a^2 + y^2/b^2 = 1 for points (u, v) in the first quadrant, a >= b.

    a and b are scalars or arrays with one value per point.
    """
    n = u.shape[0]
    foot = np.zeros((n, 2))
    on_axis = v <= 0
    inner = on_axis & (u < (a * a - b * b) / a)
    x0 = np.where(inner, a * a * u / np.where(a > b, a * a - b * b, 1.0), a)
    foot[on_axis, 0] = x0[on_axis]
    foot[on_axis, 1] = np.where(inner, b * np.sqrt(np.clip(1 - (x0 / a) ** 2, 0, None)), 0.0)[on_axis]

    general = ~on_axis
    uu, vv = u[general], v[general]
    if np.ndim(a):
        a, b = a[general], b[general]
    z0, z1 = uu / a, vv / b
    r0 = (a / b) ** 2
    gap = (a - b) * (a + b) / (b * b)
    g = z0 * z0 + z1 * z1 - 1
    w = _secular_root(r0 * z0, z1, gap, g)
    foot[general, 0] = r0 * uu / (w + gap)
    foot[general, 1] = vv / w
    return foot


def _newton_step(w, n0, z1, gap, lower):
    """The Newton step for F(w) = (n0 / (w + gap))^2 + (z1 / w)^2 - 1, kept at or above ``lower``."""
    p0, p1 = n0 / (w + gap), z1 / w
    f = p0 * p0 + p1 * p1 - 1.0
    df = -2.0 * (p0 * p0 / (w + gap) + p1 * p1 / w)
    return np.maximum(w - f / df, lower) - w


def _secular_root(n0, z1, gap, g):
    """Root w > 0 of F(w) = (n0 / (w + gap))^2 + (z1 / w)^2 - 1.

    This is Eberly's secular equation in w = s + 1 (gap = a^2/b^2 - 1), which
    keeps full relative precision when the root is tiny (points near the
    major axis, inside). F is convex and decreasing for w > 0, so a Newton step
    from either side lands at or left of the root, and from the left the
    iteration rises monotonically to it. ``lower`` is the largest of z1,
    n0 - gap and, outside the ellipse (g > 0), hypot(z0, z1): points where
    F >= 0, i.e. lower bounds of the root; every iterate is kept above it.
    The start is one Newton step from w = 1 (where F = g), exact to first
    order for points near the ellipse, so fitted points converge in a few steps.
    """
    lower = np.maximum(z1, n0 - gap)
    lower = np.where(g > 0, np.maximum(lower, np.hypot(n0 / (gap + 1), z1)), lower)
    gaps = np.broadcast_to(gap, lower.shape)
    w = np.maximum(1.0 + g / (2.0 * ((n0 / (gap + 1)) ** 2 / (gap + 1) + z1 * z1)), lower)
    converged = False
    for _ in range(_WHOLE_ARRAY_STEPS):
        step = _newton_step(w, n0, z1, gaps, lower)
        w += step
        if np.all(np.abs(step) <= _ROUNDING * w):
            converged = True
            break
    active = ~(np.abs(step) <= _ROUNDING * w) & (g != 0) if not converged else np.zeros(w.shape, dtype=bool)
    for _ in range(_NEWTON_STEPS):
        if not active.any():
            break
        idx = np.nonzero(active)[0]
        wa = w[idx]
        step = _newton_step(wa, n0[idx], z1[idx], gaps[idx], lower[idx])
        w[idx] = wa + step
        active[idx[np.abs(step) <= _ROUNDING * (wa + step)]] = False
    return np.where(g == 0, 1.0, w)
