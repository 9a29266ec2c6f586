"""Exact orthogonal distance from points to an ellipse.

The foot point of each point on ``x^2/a^2 + y^2/b^2 = 1`` comes from Eberly's
secular equation ("Distance from a point to an ellipse"), solved by a
safeguarded Newton iteration in a form that keeps full precision near the
centre of thin ellipses. From a warm start (an iterative fit's previous feet),
:func:`foot_angles_newton` refines the feet's parameters t by Halley's method.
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
    on_axis = v <= 0
    if not on_axis.any():            # the usual case: nothing to set apart
        return np.column_stack(_off_axis_feet(u, v, a, b))
    n = u.shape[0]
    foot = np.zeros((n, 2))
    inner = on_axis & (u < (a * a - b * b) / a)
    x0 = np.where(inner, a * a * u / np.where(a > b, a * a - b * b, 1.0), a)
    foot[on_axis, 0] = x0[on_axis]
    foot[on_axis, 1] = np.where(inner, b * np.sqrt(np.clip(1 - (x0 / a) ** 2, 0, None)), 0.0)[on_axis]

    general = ~on_axis
    if np.ndim(a):
        a, b = a[general], b[general]
    foot[general, 0], foot[general, 1] = _off_axis_feet(u[general], v[general], a, b)
    return foot


def _off_axis_feet(uu, vv, a, b):
    """(x, y) of the foot points of points (uu, vv) with vv > 0 (the secular equation)."""
    z0, z1 = uu / a, vv / b
    r0 = (a / b) ** 2
    gap = (a - b) * (a + b) / (b * b)
    g = z0 * z0 + z1 * z1 - 1
    w = _secular_root(r0 * z0, z1, gap, g)
    return r0 * uu / (w + gap), vv / w


def _newton_step(w, n0, z1, gap, lower):
    """The Newton step for F(w) = (n0 / (w + gap))^2 + (z1 / w)^2 - 1, kept at or above ``lower``."""
    shifted = w + gap
    p0, p1 = n0 / shifted, z1 / w
    p0, p1 = p0 * p0, p1 * p1          # squared
    f = p0 + p1 - 1.0
    df = -2.0 * (p0 / shifted + p1 / w)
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


#: Most Halley steps of :func:`foot_angles_newton`.
_FOOT_NEWTON_STEPS = 8

#: Below this many points, compacting the unconverged ones costs more than it saves.
_FOOT_COMPACT = 2048

#: Halley steps up to this size turn (cos t, sin t) by a rotation instead of new cos and sin.
_TURN = 1e-3

#: Blocks of more points than this turn (cos t, sin t) when the caller passes ``near``.
TURNED_FROM = 2048

#: Points per block of :func:`foot_angles_newton`: a block's dozen work arrays stay in a
#: core's cache (each point's iteration is its own, so blocks give the same numbers).
_FOOT_BLOCK = 16384


def foot_angles_newton(local, a, b, t, near=None):
    """Halley's method from t on ``f(t) = u1 sin t - u2 cos t - (a^2 - b^2) sin t cos t``,
    u = (x' a, y' b), whose roots are the parameters of the feet of the points ``local``
    (in the ellipse's frame) on ``(a cos t, b sin t)``.

    Returns (t, converged in the point's own quadrant, cos t, sin t). ``a`` and
    ``b`` are scalars or one value per point. Converged points stay put; once
    most have converged the rest continue alone. cos t and sin t are those of
    the returned t where it converged. A Halley step that does not point
    downhill falls back to Newton's. Given ``near`` = (cos t0, sin t0, t - t0) (t - t0
    None: t0 is t), the first cos t and sin t are turned from those of the nearby t0,
    and on blocks of more than :data:`TURNED_FROM` points those after small steps are
    turned by the steps (to rounding those of t, at a fraction of the cost); without
    it every cos and sin is computed, so the numbers of a point do not depend on the
    others'.

    Examples
    --------
    >>> import numpy as np
    >>> local = np.array([[3.0, 0.1]])
    >>> t, ok, c, s = foot_angles_newton(local, 2.0, 1.0, np.array([0.2]))
    >>> foot = foot_points_local(local, 2.0, 1.0)
    >>> bool(ok[0]), bool(np.allclose([2 * c[0], s[0]], foot[0], rtol=1e-12))
    (True, True)
    """
    n = len(t)
    if n <= _FOOT_BLOCK:
        return _halley(local, a, b, t, near)
    out = np.empty(n), np.empty(n, bool), np.empty(n), np.empty(n)
    for lo in range(0, n, _FOOT_BLOCK):
        part = slice(lo, lo + _FOOT_BLOCK)
        _halley(local[part], a[part] if np.ndim(a) else a, b[part] if np.ndim(b) else b, t[part],
                None if near is None else tuple(None if v is None else v[part] for v in near),
                tuple(v[part] for v in out))
    return out


def _halley(local, a, b, t, near, out=None):
    """:func:`foot_angles_newton` on one block, in place in a few work arrays; its (t,
    converged, cos t, sin t) written into ``out`` when given."""
    u1, u2 = local[:, 0] * a, local[:, 1] * b
    gap = a * a - b * b
    per_point = np.ndim(gap) > 0
    tol = np.abs(u1)
    tol += np.abs(u2)
    tol += np.abs(gap)
    tol *= 1e-13
    gap4 = 4 * gap
    n = len(t)
    t_out, good, cos_t, sin_t = (np.empty(n), np.empty(n, bool), np.empty(n), np.empty(n)) if out is None else out
    tt, c, s = t_out, cos_t, sin_t    # until the unconverged points are compacted
    tt[:] = t
    sc, f, df, w, v, us, uc = (np.empty(n) for _ in range(7))
    active = None                     # every point, until the unconverged ones are compacted
    turn = None                       # the last steps, when small enough to rotate (cos t, sin t) by
    known = False                     # (c, s) are already those of tt
    if near is not None and (near[2] is None or _turnable(near[2])):
        c[:], s[:] = near[0], near[1]
        turn, known = (None, True) if near[2] is None else (-near[2], False)
    for _ in range(_FOOT_NEWTON_STEPS):
        if known:
            known = False
        elif turn is None:
            np.cos(tt, out=c)
            np.sin(tt, out=s)
        else:
            _rotate(c, s, turn, sc, f, df, v)
        np.multiply(s, c, out=sc)
        np.multiply(u1, s, out=us)
        np.multiply(u2, c, out=uc)
        np.subtract(us, uc, out=f)
        np.multiply(gap, sc, out=w)
        f -= w                                   # u1 s - u2 c - gap sc
        _slope(u1, u2, c, s, gap, df, w, v)
        np.abs(f, out=w)
        converged = w <= tol
        downhill = df > 0
        converged &= downhill
        if converged.all():
            break
        step = _halley_step(us, uc, sc, gap4, f, df, downhill, w, v)
        step[converged] = 0.0
        left = ~converged
        if len(tt) > _FOOT_COMPACT and 2 * np.count_nonzero(left) < len(tt):
            if active is None:
                active = np.arange(n)
                good[:] = False
            _record(active[converged], tt[converged], c[converged], s[converged], (u1 * c > 0)[converged]
                    & (u2 * s > 0)[converged], t_out, cos_t, sin_t, good)
            active, u1, u2, tol = active[left], u1[left], u2[left], tol[left]
            if per_point:
                gap, gap4 = gap[left], gap4[left]
            step = step[left]
            tt, c, s, converged = tt[left] - step, c[left], s[left], converged[left]
            sc, f, df, w, v, us, uc = (np.empty(len(tt)) for _ in range(7))
        else:
            tt -= step
        turn = step if near is not None and _turnable(step) else None
    inside = converged & (u1 * c > 0) & (u2 * s > 0)
    if active is None:
        good[:] = inside
    else:
        _record(active, tt, c, s, inside, t_out, cos_t, sin_t, good)
    return t_out, good, cos_t, sin_t


def _turnable(step) -> bool:
    """Whether (cos t, sin t) are to be turned by the steps rather than computed again: more
    than :data:`TURNED_FROM` points (fewer keep the cos and sin of their t to the last bit),
    all steps small."""
    return len(step) > TURNED_FROM and step.max() <= _TURN and -step.min() <= _TURN


def _rotate(c, s, d, sd, d2, cm, w):
    """(c, s) = (cos t, sin t) to (cos(t - d), sin(t - d)) in place, for |d| <= _TURN: sin d and
    cos d - 1 by their Taylor series (error below 1e-20), the rest work arrays."""
    np.multiply(d, d, out=d2)
    np.multiply(d2, 1 / 120, out=sd)
    sd -= 1 / 6
    sd *= d2
    sd += 1
    sd *= d                                  # sin d
    np.multiply(d2, 1 / 24, out=cm)
    cm -= 0.5
    cm *= d2                                 # cos d - 1
    np.multiply(c, cm, out=w)
    np.multiply(s, sd, out=d2)
    w += d2                                  # cos(t - d) - cos t = c (cos d - 1) + s sin d
    np.multiply(s, cm, out=d2)
    np.multiply(c, sd, out=cm)
    d2 -= cm                                 # sin(t - d) - sin t = s (cos d - 1) - c sin d
    c += w
    s += d2


def _slope(u1, u2, c, s, gap, df, w, v):
    """df = u1 c + u2 s - gap (c^2 - s^2), into df (w, v: work)."""
    np.multiply(u1, c, out=df)
    np.multiply(u2, s, out=w)
    df += w
    np.multiply(c, c, out=w)
    np.multiply(s, s, out=v)
    w -= v
    np.multiply(gap, w, out=w)
    df -= w


def _halley_step(us, uc, sc, gap4, f, df, downhill, w, v):
    """Halley's step ``2 f df / (2 df^2 - f ddf)`` (ddf = u2 c - u1 s + 4 gap sc, from us = u1 s
    and uc = u2 c), Newton's ``f / df`` where it does not point downhill (0 where df <= 0); in
    w (v, us: work)."""
    np.subtract(uc, us, out=v)
    np.multiply(gap4, sc, out=w)
    v += w                                   # ddf
    v *= f
    np.multiply(2, df, out=w)
    np.multiply(w, df, out=us)
    np.subtract(us, v, out=v)                # the denominator
    halley = v > 0
    halley &= downhill
    w *= f                                   # 2 df f, as 2 f df rounds
    np.divide(w, v, out=w, where=halley)
    if not halley.all():
        other = ~halley
        w[other] = f[other] / np.where(downhill[other], df[other], np.inf)
    return w


def _record(index, t_done, c, s, good_done, t, cos_t, sin_t, good):
    t[index], cos_t[index], sin_t[index], good[index] = t_done, c, s, good_done
