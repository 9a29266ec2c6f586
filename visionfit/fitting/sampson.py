"""Sampson-distance ellipse fit, parametrised so that it is always an ellipse.

The Sampson distance of point x to the conic Q(x) = 0 is ``Q(x) / |grad Q(x)|``,
the first-order approximation of its orthogonal distance; minimising its sum of
squares is what FNS (Chojnacki, Brooks, van den Hengel and Gawley, IEEE PAMI
22(11), 2000) does over the conic coefficients. Here it is minimised by
Levenberg-Marquardt (MINPACK, through scipy) directly over the ellipse's
geometric parameters p = (cx, cy, a, b, angle), with, in the ellipse's frame
``u = Q(angle)^T (x - c)``::

    Q(u) = (u1^2 / a^2 + u2^2 / b^2 - 1) / 2,   grad Q = (u1 / a^2, u2 / b^2)

That parametrisation is the safeguard: every iterate is an ellipse, so the
answer is one too (the guaranteed-ellipse variant of the Sampson fit, in the
spirit of Szpak, Chojnacki and van den Hengel, "Guaranteed ellipse fitting
with the Sampson distance", ECCV 2012, which uses a barrier term instead). When
the best ellipse runs off to infinity the fit stops with status "unbounded",
as the geometric fit does. The residuals and their analytic Jacobian cost
O(N) per iteration; computation is in coordinates centred and scaled to unit
RMS radius.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import least_squares

from .geometric import GeometricSolution, _check_iterate, rms_radius


def _frame(q, p):
    cx, cy, _, _, alpha = p
    c, s = math.cos(alpha), math.sin(alpha)
    X, Y = q[:, 0] - cx, q[:, 1] - cy
    return c, s, c * X + s * Y, -s * X + c * Y


def sampson_residuals(q, p) -> np.ndarray:
    """Sampson distances of the (N, 2) points to the ellipse p = (cx, cy, a, b, angle)."""
    _, _, u1, u2 = _frame(q, p)
    A, B = 1 / p[2] ** 2, 1 / p[3] ** 2
    g = np.hypot(A * u1, B * u2)
    return (A * u1 * u1 + B * u2 * u2 - 1) / (2 * g)


def _jacobian(q, p) -> np.ndarray:
    c, s, u1, u2 = _frame(q, p)
    A, B = 1 / p[2] ** 2, 1 / p[3] ** 2
    g = np.hypot(A * u1, B * u2)
    f = (A * u1 * u1 + B * u2 * u2 - 1) / 2
    k = f / g**3
    r1 = A * u1 / g - k * A * A * u1          # dr/du1
    r2 = B * u2 / g - k * B * B * u2          # dr/du2
    rA = u1 * u1 / (2 * g) - k * A * u1 * u1  # dr/dA, A = 1/a^2
    rB = u2 * u2 / (2 * g) - k * B * u2 * u2
    return np.column_stack([
        -c * r1 + s * r2,
        -s * r1 - c * r2,
        rA * (-2 * A / p[2]),
        rB * (-2 * B / p[3]),
        r1 * u2 - r2 * u1,
    ])


_STATUS = {0: "max_iterations", 1: "converged", 2: "converged", 3: "converged", 4: "converged"}


def fit_sampson_ellipse(points, center, semi_axes, angle, *, xtol: float = 1e-10,
                        ftol: float = 1e-12, max_iter: int = 200,
                        max_axis_ratio: float = 1e3) -> GeometricSolution:
    """Minimise the sum of squared Sampson distances from a starting ellipse.

    Parameters
    ----------
    points : ndarray, shape (N, 2)
    center, semi_axes, angle : the starting ellipse (e.g. from an algebraic fit).
    xtol, ftol : MINPACK's relative step and cost tolerances.
    max_iter : most Jacobian evaluations (iterations).
    max_axis_ratio : a semi-axis (or the centre's distance) beyond this many
        data extents means there is no finite best ellipse: status "unbounded".

    Returns
    -------
    GeometricSolution
        With ``status`` "converged", "max_iterations", "unbounded" or
        "degenerate"; ``cost`` is the sum of squared Sampson distances and
        ``t`` is empty (the fit has no per-point parameters).
    """
    pts = np.asarray(points, dtype=float)
    centroid = pts.mean(axis=0)
    scale = rms_radius(pts - centroid)
    q = (pts - centroid) / scale
    extent = float(np.max(np.hypot(q[:, 0], q[:, 1])))
    p0 = np.array([(center[0] - centroid[0]) / scale, (center[1] - centroid[1]) / scale,
                   semi_axes[0] / scale, semi_axes[1] / scale, angle])
    sol = least_squares(lambda p: sampson_residuals(q, p), p0, jac=lambda p: _jacobian(q, p),
                        method="lm", xtol=xtol, ftol=ftol, gtol=1e-15, max_nfev=max_iter * 6)
    p = sol.x
    status = _STATUS.get(sol.status, "stalled")
    message = sol.message
    axis = max(abs(p[2]), abs(p[3]))
    bad, why = _check_iterate(p, axis, extent, max_axis_ratio)
    if bad != "running" or not np.all(np.isfinite(p)):
        status, message = (bad, why) if bad != "running" else ("degenerate", "non-finite parameters")
    return GeometricSolution(
        center=(float(p[0] * scale + centroid[0]), float(p[1] * scale + centroid[1])),
        semi_axes=(abs(float(p[2])) * scale, abs(float(p[3])) * scale),
        angle=float(p[4]),
        t=np.empty(0),
        iterations=int(sol.njev if sol.njev is not None else sol.nfev),
        status=status,
        message=message,
        cost=float(2 * sol.cost) * scale * scale,
    )
