"""Penalised maximum likelihood with the Jeffreys prior (Firth's bias reduction).

The geometric (maximum-likelihood) fit is unbiased only to first order: on
short, noisy arcs its distribution is skewed towards larger, more elongated
ellipses, and its RMS error grows well beyond the KCR bound. Firth
("Bias reduction of maximum likelihood estimates", Biometrika 80(1), 1993)
removes the leading bias term by adding half the log-determinant of the Fisher
information to the log-likelihood, i.e. by taking the mode of the posterior
under the Jeffreys prior. For the ellipse, with ``G`` the normal-projected
Jacobian of :mod:`visionfit.fitting.uncertainty` at the feet of the points, this fit
minimises::

    sum d_i(p)^2  -  sigma^2 log det(G(p)^T G(p))

over p = (cx, cy, a, b, angle), d_i the orthogonal distances and sigma^2 the
ML fit's residual variance ``sum d_i^2 / (N - 5)``. The penalty is O(sigma^2):
on long arcs or small noise the answer is the ML answer to within a small
fraction of its standard error; where the information collapses (an ellipse
growing along a short arc) the penalty grows and pulls the estimate back.
The result is biased (towards the better-determined ellipses) and may have an
RMS error below the KCR bound, which holds for unbiased estimators only.

Solved by Gauss-Newton on the data term with the exact gradient of both
terms (the penalty's by central differences), from the ML solution, with a
backtracking line search; every evaluation is O(N). Leaving out the penalty's
curvature makes the convergence linear where the penalty is strong (up to 140
steps on the study's small samples, 6 to 40 on 100-point arcs), hence the
default of 200 steps and a stopping rule on the estimated distance to the
limit. A start that fits the points to rounding is returned as it is: with no
noise the penalty has no weight.
"""

from __future__ import annotations

import numpy as np

from ..errors import ConicError
from ..geometry.conics import Ellipse
from .geometric import GeometricSolution, _foot_parameters, rms_radius, tall_qr_r
from .kernels import combine, dot, gram
from .uncertainty import normal_jacobian

_STEP = 1e-6


def _terms(q, p, t0=None):
    """(sum d^2, log det G^T G, G, signed d, ellipse, t) at p, or None if p is no ellipse.

    The feet are found from ``t0`` (those of a nearby ellipse) when given.
    """
    try:
        e = Ellipse((p[0], p[1]), (p[2], p[3]), p[4])
    except ConicError:
        return None
    canonical = _canonical(e)
    if t0 is not None and np.max(np.abs(canonical - p)) > 1e-12 * (1 + np.max(np.abs(p))):
        t0 = None                                   # axes swapped or angle wrapped: start afresh
    t = _foot_parameters(q, canonical, t0)
    G = normal_jacobian(e, t)
    local = e.to_local(q)
    foot = np.column_stack([e.a * np.cos(t), e.b * np.sin(t)])
    normal = np.column_stack([e.b * np.cos(t), e.a * np.sin(t)])
    normal /= np.hypot(normal[:, 0], normal[:, 1])[:, None]
    d = np.sum((local - foot) * normal, axis=1)
    R = tall_qr_r(G)
    logdet = 2 * float(np.sum(np.log(np.abs(np.diag(R)))))
    return dot(d, d), logdet, G, d, e, t


def _canonical(e: Ellipse) -> np.ndarray:
    return np.array([*e.center, *e.semi_axes, e.angle])


def _penalty_gradient(q, p, t):
    grad = np.zeros(5)
    for k in range(5):
        h = _STEP * (1 + abs(p[k]))
        up, down = p.copy(), p.copy()
        up[k] += h
        down[k] -= h
        tu, td = _terms(q, up, t), _terms(q, down, t)
        if tu is None or td is None:
            return None
        grad[k] = (tu[1] - td[1]) / (2 * h)
    return grad


#: A start whose sum of squared distances is below this per point (in units of the RMS
#: radius squared) fits to rounding: there is no noise level to weigh the penalty by.
_EXACT_RSS = 1e-24


def _objective(terms, s2) -> float:
    """The penalised cost; +inf where the information is singular (a circle's angle)."""
    if s2 == 0:
        return terms[0]
    return terms[0] - s2 * terms[1] if np.isfinite(terms[1]) else np.inf


#: A Newton step below this (relative) that lowers nothing has reached the rounding of the cost.
_ROUNDING_STEP = 1e-7

#: Largest convergence rate the stopping rule assumes (a step larger than the last one says
#: nothing about the rate).
_MAX_RATE = 0.99


def _gauss_newton_step(G, grad) -> np.ndarray:
    """The step minimising the Gauss-Newton model ``2 G^T G`` of the penalised cost; a
    least-squares step where G is singular (a circle, whose angle moves no point)."""
    R = tall_qr_r(G)
    diag = np.abs(np.diag(R))
    if diag.min() > 1e-12 * diag.max():
        return -np.linalg.solve(R, np.linalg.solve(R.T, grad)) / 2
    return -np.linalg.lstsq(2 * gram(G.T), grad, rcond=None)[0]


def fit_jeffreys_ellipse(points, center, semi_axes, angle, *, sigma: float | None = None,
                         xtol: float = 1e-9, max_iter: int = 200) -> GeometricSolution:
    """Jeffreys-penalised orthogonal-distance fit from a starting ellipse (the ML fit).

    Parameters
    ----------
    points : ndarray, shape (N, 2), N > 5
    center, semi_axes, angle : the starting ellipse, normally the geometric fit's.
    sigma : noise level; default: estimated from the residuals of the start.
    xtol : stop when the estimated distance to the limit, ``step / (1 - rate)`` with
        the rate at which the steps shrink, is below this, relative to the
        parameters (lengths in units of the data's RMS radius): Gauss-Newton
        converges only linearly here, often slowly, so the step alone would
        stop it too early.
    max_iter : most steps (default 200; each costs about a dozen O(N) evaluations).
        The study's samples converge in up to 140; status "max_iterations" when
        the budget runs out first.

    Returns
    -------
    GeometricSolution
        status "converged", "max_iterations" or "stalled" (no step lowered the
        penalised cost); ``cost`` is the sum of squared orthogonal distances.
    """
    pts = np.asarray(points, dtype=float)
    centroid = pts.mean(axis=0)
    scale = rms_radius(pts - centroid)
    q = (pts - centroid) / scale
    p = _canonical(Ellipse(((center[0] - centroid[0]) / scale, (center[1] - centroid[1]) / scale),
                           (semi_axes[0] / scale, semi_axes[1] / scale), angle))
    current = _terms(q, p)
    s2 = (current[0] / max(len(q) - 5, 1)) if sigma is None else (sigma / scale) ** 2
    status, message = "max_iterations", f"stopped after {max_iter} iterations without converging"
    iterations = 0
    if current[0] <= _EXACT_RSS * len(q) and sigma is None:
        max_iter, status, message = 0, "converged", "the start fits the points to rounding (no noise to penalise)"
    objective = _objective(current, s2)
    previous = np.inf
    while iterations < max_iter:
        iterations += 1
        _, _, G, d, _, t = current
        pen = _penalty_gradient(q, p, t)
        if pen is None:
            status, message = "stalled", "the penalty's gradient left the ellipses"
            break
        grad = 2 * combine(d, G) - s2 * pen
        step = _gauss_newton_step(G, grad)
        accepted, tiny = False, bool(np.all(np.abs(step) <= _ROUNDING_STEP * (1 + np.abs(p))))
        for _ in range(30):
            trial = _terms(q, p + step, t)
            if trial is not None and _objective(trial, s2) <= objective:
                accepted = True
                break
            step /= 2
        if not accepted:
            status, message = (("converged", "no step lowers the penalised cost: at a minimum, to rounding")
                               if tiny else ("stalled", "no step lowers the penalised cost"))
            break
        p = _canonical(trial[4])
        current, objective = trial, _objective(trial, s2)
        size = float(np.linalg.norm(step))
        rate = min(size / previous, _MAX_RATE)     # the iteration converges linearly at about this rate
        previous = size
        if np.all(np.abs(step) / (1 - rate) <= xtol * (1 + np.abs(p))):
            status, message = "converged", f"estimated distance to the limit below xtol={xtol:g}"
            break
    e = current[4]
    return GeometricSolution(
        center=(float(e.center[0] * scale + centroid[0]), float(e.center[1] * scale + centroid[1])),
        semi_axes=(e.a * scale, e.b * scale), angle=e.angle, t=np.empty(0),
        iterations=iterations, status=status, message=message,
        cost=current[0] * scale * scale, sigma=float(np.sqrt(s2) * scale))
