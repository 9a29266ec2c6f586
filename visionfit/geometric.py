"""The geometric (orthogonal-distance) ellipse fit, O(N) per iteration.

Model: ``x(t) = z + Q(alpha) (a cos t, b sin t)``, unknowns p = (z1, z2, a, b,
alpha) and one t_i per point. With the residual of point i rotated into the
ellipse frame, ``r_i = Q^T (x_i - z) - (a cos t_i, b sin t_i)``, each t_i enters
only its own two residuals. Every step eliminates the t_i point by point (a
projection orthogonal to each point's t-column, the Givens/Schur step of the
study), solves the small reduced least-squares problem for p by QR, and
back-substitutes the t_i, so a step costs O(N) time and memory.

Computation is done in coordinates centred on the centroid and scaled by the
RMS radius of the points; the orthogonal distance is invariant under that
similarity, so the answer is the same and only rounding improves.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .ellipse import foot_points_local


def rms_radius(centred: np.ndarray) -> float:
    """sqrt(mean(|p|^2)) without underflow or overflow for tiny or huge coordinates."""
    peak = float(np.max(np.abs(centred)))
    if peak == 0:
        return 0.0
    scaled = centred / peak
    return peak * math.sqrt(float(np.mean(np.sum(scaled * scaled, axis=1))))

SOLVERS = ("lm", "gn")


@dataclass
class GeometricSolution:
    center: tuple[float, float]
    semi_axes: tuple[float, float]
    angle: float
    t: np.ndarray
    iterations: int
    status: str
    message: str
    cost: float

    @property
    def converged(self) -> bool:
        return self.status == "converged"


def _rotation(alpha):
    c, s = math.cos(alpha), math.sin(alpha)
    return np.array([[c, -s], [s, c]])


def _residuals(points, p, t):
    zx, zy, a, b, alpha = p
    local = (points - np.array([zx, zy])) @ _rotation(alpha)
    res = local - np.column_stack([a * np.cos(t), b * np.sin(t)])
    return res, local


def _cost(points, p, t) -> float:
    res, _ = _residuals(points, p, t)
    return float(np.sum(res * res))


def parameter_jacobian(p, t, local):
    """Derivatives of the frame residuals ``r_i = Q^T (x_i - z) - (a cos t_i, b sin t_i)``.

    Returns ``(j1, j2, J0, J1)``: the t_i-column ``(j1_i, j2_i)`` of point i and
    its (N, 5) rows ``J0``, ``J1`` for p = (z1, z2, a, b, alpha); ``local`` is
    ``Q^T (x_i - z)``.
    """
    _, _, a, b, alpha = p
    n = len(t)
    ct, st = np.cos(t), np.sin(t)
    c, s = math.cos(alpha), math.sin(alpha)
    J0 = np.column_stack([np.full(n, -c), np.full(n, -s), -ct, np.zeros(n), local[:, 1]])
    J1 = np.column_stack([np.full(n, s), np.full(n, -c), np.zeros(n), -st, -local[:, 0]])
    return a * st, -b * ct, J0, J1


def _step(points, p, t, lam):
    """One damped Gauss-Newton step (lam = 0: plain Gauss-Newton).

    Per point, the rows ``[j_t | J_p]`` (and, when damped, ``[mu_i | 0]``) are
    projected orthogonally to the t-column j_t, which eliminates dt_i exactly;
    the projected rows form the reduced least-squares problem for dp, solved
    by QR. Returns (dp, dt, predicted cost of the linear model, gradient).
    """
    res, local = _residuals(points, p, t)
    j1, j2, J0, J1 = parameter_jacobian(p, t, local)
    mu2 = lam * (j1 * j1 + j2 * j2)
    vv = j1 * j1 + j2 * j2 + mu2
    vJ = j1[:, None] * J0 + j2[:, None] * J1
    ve = j1 * res[:, 0] + j2 * res[:, 1]
    w, q = vJ / vv[:, None], ve / vv
    blocks = [
        np.column_stack([J0 - j1[:, None] * w, res[:, 0] - j1 * q]),
        np.column_stack([J1 - j2[:, None] * w, res[:, 1] - j2 * q]),
    ]
    if lam > 0:
        mu = np.sqrt(mu2)
        blocks.append(np.column_stack([-mu[:, None] * w, -mu * q]))
        col = np.sqrt(np.sum(J0 * J0, axis=0) + np.sum(J1 * J1, axis=0))
        blocks.append(np.column_stack([np.diag(math.sqrt(lam) * col), np.zeros(5)]))
    R = np.linalg.qr(np.vstack(blocks), mode="r")
    dp = np.linalg.lstsq(R[:5, :5], -R[:5, 5], rcond=None)[0]
    dt = -(vJ @ dp + ve) / vv
    lin0 = res[:, 0] + j1 * dt + J0 @ dp
    lin1 = res[:, 1] + j2 * dt + J1 @ dp
    grad = np.concatenate([J0.T @ res[:, 0] + J1.T @ res[:, 1], j1 * res[:, 0] + j2 * res[:, 1]])
    return dp, dt, float(np.sum(lin0 * lin0 + lin1 * lin1)), grad


def _start(points, center, semi_axes, angle):
    """Initial parameters, and t_i = arg(x'_i / a + i y'_i / b) as in the study."""
    p = np.array([center[0], center[1], semi_axes[0], semi_axes[1], angle], dtype=float)
    local = (points - p[:2]) @ _rotation(angle)
    t = np.arctan2(local[:, 1] / p[3], local[:, 0] / p[2])
    return p, t


def _foot_parameters(points, p):
    """The t_i of the exact nearest points of the ellipse p (variable projection)."""
    zx, zy, a, b, alpha = p
    local = (points - np.array([zx, zy])) @ _rotation(alpha)
    foot = foot_points_local(local, abs(a), abs(b))
    return np.arctan2(foot[:, 1] / b, foot[:, 0] / a)


def _no_descent(grad, gtol=1e-6):
    """No damped step lowers the cost: a minimum if the gradient is (numerically) zero."""
    gnorm = float(np.max(np.abs(grad)))
    if gnorm <= gtol:
        return "converged", "no step lowers the cost further (at a minimum)"
    return "stalled", f"no step lowers the cost (gradient {gnorm:.3g})"


def _check_iterate(p, axis, extent, max_axis_ratio):
    """Stop at once when the ellipse runs off to infinity or collapses to a segment."""
    if axis > max_axis_ratio * extent or math.hypot(p[0], p[1]) > max_axis_ratio * extent:
        return "unbounded", (
            f"no finite best ellipse: a semi-axis grew to {axis / extent:.3g} times the "
            "data's extent (the points follow a hyperbola or a nearly straight line)"
        )
    if min(abs(p[2]), abs(p[3])) < 1e-9 * extent:
        return "degenerate", "the ellipse collapsed to a line segment"
    return "running", ""


def _still_growing(history, extent) -> bool:
    """Over the last quarter of the iterations the major axis grew by more than 10%."""
    if len(history) < 8:
        return False
    recent = history[-max(2, len(history) // 4):]
    return recent[-1] > 3 * extent and recent[-1] > 1.1 * recent[0]


def fit_geometric_ellipse(
    points,
    center,
    semi_axes,
    angle,
    *,
    solver: str = "lm",
    xtol: float = 1e-10,
    ftol: float = 1e-14,
    max_iter: int = 200,
    max_axis_ratio: float = 1e3,
) -> GeometricSolution:
    """Least-squares orthogonal-distance fit from an initial ellipse.

    Parameters
    ----------
    points : ndarray, shape (N, 2)
    center, semi_axes, angle : the starting ellipse.
    solver : "lm" (Levenberg-Marquardt, default) or "gn" (Gauss-Newton as in the study).
    xtol : stop when every parameter step is below ``xtol`` relative to the
        parameter (lengths in units of the data's RMS radius, angles in radians).
    ftol : LM also stops when an accepted step lowers the cost by less than this fraction.
    max_iter : most iterations.
    max_axis_ratio : a semi-axis (or the centre's distance) beyond this many data
        extents means the best ellipse runs off to infinity: status "unbounded".

    Returns
    -------
    GeometricSolution
        ``status`` is "converged", "max_iterations", "unbounded" (no finite best
        ellipse), "degenerate" (the ellipse collapsed to a segment) or "stalled"
        (LM found no step that lowers the cost, away from a stationary point).
    """
    pts = np.asarray(points, dtype=float)
    centroid = pts.mean(axis=0)
    scale = rms_radius(pts - centroid)
    q = (pts - centroid) / scale
    extent = float(np.max(np.hypot(q[:, 0], q[:, 1])))
    p, t = _start(q, (np.asarray(center) - centroid) / scale, np.asarray(semi_axes) / scale, angle)
    initial_cost = _cost(q, p, t)
    t = _foot_parameters(q, p)
    cost = _cost(q, p, t)
    axis_history = []
    lam, nu = (1e-3, 2.0) if solver == "lm" else (0.0, 2.0)
    status, message = "max_iterations", f"stopped after {max_iter} iterations without converging"
    iterations = 0
    while iterations < max_iter:
        iterations += 1
        dp, dt, predicted, grad = _step(q, p, t, lam)
        new_p = p + dp
        new_t = _foot_parameters(q, new_p) if min(abs(new_p[2]), abs(new_p[3])) > 0 else t + dt
        new_cost = _cost(q, new_p, new_t)
        small = np.all(np.abs(dp) <= xtol * (1 + np.abs(p))) and np.max(np.abs(dt)) <= xtol
        if solver == "lm" and not new_cost <= cost:
            lam, nu = lam * nu, nu * 2
            if lam > 1e12 or small:
                status, message = _no_descent(grad)
                break
            continue
        if solver == "lm":
            gain = min(1.0, (cost - new_cost) / max(cost - predicted, 1e-300))
            lam, nu = max(lam * max(1 / 3, 1 - (2 * gain - 1) ** 3), 1e-15), 2.0
        relative_drop = (cost - new_cost) / max(cost, 1e-300)
        p, t, cost = new_p, new_t, new_cost
        axis = max(abs(p[2]), abs(p[3]))
        axis_history.append(axis)
        status, message = _check_iterate(p, axis, extent, max_axis_ratio)
        if status != "running":
            break
        if small:
            status, message = "converged", f"step below xtol={xtol:g}"
            break
        if solver == "lm" and 0 <= relative_drop < ftol:
            status, message = "converged", f"relative cost decrease below ftol={ftol:g}"
            break
        status, message = "max_iterations", f"stopped after {max_iter} iterations without converging"
    if status == "max_iterations" and _still_growing(axis_history, extent):
        status = "unbounded"
        message = (
            f"no finite best ellipse: after {iterations} iterations the major semi-axis is "
            f"{axis_history[-1] / extent:.3g} data extents and still growing, while the cost "
            "barely falls (the points follow a hyperbola or a nearly straight line)"
        )
    if status == "converged" and not cost < initial_cost * (1 + 1e-12) + 1e-300:
        status, message = "stalled", "the fit did not lower the cost of its starting ellipse"
    zx, zy, a, b, alpha = p
    return GeometricSolution(
        center=(float(zx * scale + centroid[0]), float(zy * scale + centroid[1])),
        semi_axes=(abs(float(a)) * scale, abs(float(b)) * scale),
        angle=float(alpha),
        t=t,
        iterations=iterations,
        status=status,
        message=message,
        cost=cost * scale * scale,
    )
