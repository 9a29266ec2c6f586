"""The damped 5 x 5 solve of :mod:`.geometric_small`'s steps, on Python floats (for one small
system a Cholesky factor in scalar arithmetic costs less than one numpy call)."""

from __future__ import annotations

import math

#: A step's Cholesky factor must have a diagonal ratio below this (the general path turns
#: to QR at 1e4): a clear margin, else the general path answers.
COND = 1e3


def cholesky_solve(H, GU, k, lam, second):
    """(x, -g.x) with ``(M + lam diag(H)) x = -g``, ``M = H - k GU`` (plus ``second``: the
    terms of the angle's row 0, 1, 4) and g the same combination of their last columns, by
    the Cholesky factor, or None unless its diagonal ratio is below :data:`COND`.

    Examples
    --------
    >>> H = [[float(i == j) for j in range(5)] + [1.0] for i in range(5)]
    >>> zero = [[0.0] * 6 for _ in range(5)]
    >>> cholesky_solve(H, zero, 1.0, 0.0, (0.0, 0.0, 0.0))
    ([-1.0, -1.0, -1.0, -1.0, -1.0], 5.0)
    """
    r0, r1, r2, r3, r4 = H[:5]
    damp = 1 + lam
    u0, u1, u2, u3, u4 = GU[:5]
    h00, g0 = r0[0] * damp - k * u0[0], r0[5] - k * u0[5]
    h10, h11, g1 = r1[0] - k * u1[0], r1[1] * damp - k * u1[1], r1[5] - k * u1[5]
    h20, h21, g2 = r2[0] - k * u2[0], r2[1] - k * u2[1], r2[5] - k * u2[5]
    h22 = r2[2] * damp - k * u2[2]
    h30, h31, h32 = r3[0] - k * u3[0], r3[1] - k * u3[1], r3[2] - k * u3[2]
    h33, g3 = r3[3] * damp - k * u3[3], r3[5] - k * u3[5]
    h40, h41, h42, h43 = r4[0] - k * u4[0] + second[0], r4[1] - k * u4[1] + second[1], \
        r4[2] - k * u4[2], r4[3] - k * u4[3]
    h44, g4 = r4[4] * damp - k * u4[4] + second[2], r4[5] - k * u4[5]
    if not h00 > 0:
        return None
    l00 = math.sqrt(h00)
    l10, l20, l30, l40 = h10 / l00, h20 / l00, h30 / l00, h40 / l00
    d = h11 - l10 * l10
    if not d > 0:
        return None
    l11 = math.sqrt(d)
    l21, l31, l41 = (h21 - l20 * l10) / l11, (h31 - l30 * l10) / l11, (h41 - l40 * l10) / l11
    d = h22 - l20 * l20 - l21 * l21
    if not d > 0:
        return None
    l22 = math.sqrt(d)
    l32, l42 = (h32 - l30 * l20 - l31 * l21) / l22, (h42 - l40 * l20 - l41 * l21) / l22
    d = h33 - l30 * l30 - l31 * l31 - l32 * l32
    if not d > 0:
        return None
    l33 = math.sqrt(d)
    l43 = (h43 - l40 * l30 - l41 * l31 - l42 * l32) / l33
    d = h44 - l40 * l40 - l41 * l41 - l42 * l42 - l43 * l43
    if not d > 0:
        return None
    l44 = math.sqrt(d)
    if not min(l00, l11, l22, l33, l44) * COND > max(l00, l11, l22, l33, l44):
        return None
    y0 = -g0 / l00
    y1 = (-g1 - l10 * y0) / l11
    y2 = (-g2 - l20 * y0 - l21 * y1) / l22
    y3 = (-g3 - l30 * y0 - l31 * y1 - l32 * y2) / l33
    y4 = (-g4 - l40 * y0 - l41 * y1 - l42 * y2 - l43 * y3) / l44
    descent = y0 * y0 + y1 * y1 + y2 * y2 + y3 * y3 + y4 * y4
    x4 = y4 / l44
    x3 = (y3 - l43 * x4) / l33
    x2 = (y2 - l32 * x3 - l42 * x4) / l22
    x1 = (y1 - l21 * x2 - l31 * x3 - l41 * x4) / l11
    x0 = (y0 - l10 * x1 - l20 * x2 - l30 * x3 - l40 * x4) / l00
    return [x0, x1, x2, x3, x4], descent
