"""The accuracy limit and per-fit uncertainty of (cx, cy, a, b, angle).

Noise model: each observed point is ``x_i = z + Q(alpha) (a cos t_i, b sin t_i)
+ e_i`` with independent isotropic Gaussian noise ``e_i ~ N(0, sigma^2 I)``;
the five ellipse parameters p = (cx, cy, a, b, angle) are wanted and the
angles t_i are nuisance parameters.

The Fisher information of (p, t) is ``J^T J / sigma^2`` with J the
2N x (5 + N) Jacobian of the model. Each t_i enters only its own two rows, so
eliminating it (the Schur complement of the t-block) leaves, per point, the
projection of that point's rows onto the curve normal n_i:
``I_p = (1/sigma^2) sum_i (n_i^T J_p,i)^T (n_i^T J_p,i) = G^T G / sigma^2``.
Its inverse is the KCR (Kanatani-Cramer-Rao) lower bound on the covariance of
any unbiased estimator of p (K. Kanatani, *Statistical Optimization for
Geometric Computation*, 1996; Chernov and Lesort, "Statistical efficiency of
curve fitting algorithms", CSDA 47, 2004). It is computed from the QR factor
of G (O(N) work), never by inverting a normal matrix of the full problem.

A fit's own uncertainty (geometric and sampson fits) is the same expression
evaluated at the fitted ellipse and the feet of the points on it, with sigma
estimated from the orthogonal residuals: ``sigma^2 = sum d_i^2 / (N - 5)``
(2N coordinates, N + 5 unknowns, so N - 5 degrees of freedom).
"""

from __future__ import annotations

import math
from numbers import Real

import numpy as np

from ..errors import FitError
from ..geometry.conics import Ellipse
from ..geometry.ellipse_distance import foot_points_local
from .geometric import GeometricSolution, tall_qr_r

#: Order of the parameters in every covariance matrix.
PARAMETERS = ("cx", "cy", "a", "b", "angle")

#: |R_ii| below this fraction of the largest: the information matrix is singular.
_RANK_TOL = 1e-12


def normal_jacobian(ellipse: Ellipse, t) -> np.ndarray:
    """G (N, 5): derivative of each point's normal displacement w.r.t. (cx, cy, a, b, angle).

    The derivatives of the model point, rotated into the ellipse frame, at the
    sample positions, projected on the unit normal ``(b cos t, a sin t) / |.|``.
    """
    a, b = ellipse.semi_axes
    c, s = math.cos(ellipse.angle), math.sin(ellipse.angle)
    t = np.asarray(t, dtype=float).reshape(-1)
    ct, st = np.cos(t), np.sin(t)
    norm = np.hypot(b * ct, a * st)
    n1, n2 = b * ct / norm, a * st / norm
    return np.column_stack([n2 * s - n1 * c, -n1 * s - n2 * c, -n1 * ct, -n2 * st,
                            (n1 * b * st - n2 * a * ct)])


def kcr_bound(ellipse: Ellipse, t, sigma: float) -> np.ndarray:
    """The KCR / Cramer-Rao lower bound on the covariance of (cx, cy, a, b, angle).

    Parameters
    ----------
    ellipse : Ellipse
        The true ellipse (its canonical parameters: a >= b, angle of the major axis).
    t : array_like, shape (N,)
        Parameter values of the sample positions, ``ellipse.point_at(t)``.
    sigma : float
        Standard deviation of the isotropic Gaussian noise on each coordinate.

    Returns
    -------
    ndarray, shape (5, 5)
        ``sigma^2 (G^T G)^-1`` in the order of :data:`PARAMETERS`.

    Raises
    ------
    FitError
        No Ellipse, positions that are no numbers or fewer than five, a sigma that is
        no positive finite number, or a singular
        information matrix (e.g. a circle, whose angle is undefined).

    Examples
    --------
    >>> import numpy as np, visionfit
    >>> e = visionfit.Ellipse((0, 0), (100, 50), 0.0)
    >>> t = np.linspace(0, 2 * np.pi, 100, endpoint=False)
    >>> sd = np.sqrt(np.diag(visionfit.kcr_bound(e, t, 1.0)))
    >>> np.round(sd[:4], 4)
    array([0.1732, 0.1225, 0.2   , 0.1581])
    """
    if not isinstance(ellipse, Ellipse):
        raise FitError(f"the bound needs the true Ellipse, got {type(ellipse).__name__}")
    if isinstance(sigma, (bool, np.bool_)) or not isinstance(sigma, Real) or not (math.isfinite(sigma) and sigma > 0):
        raise FitError(f"sigma must be positive and finite, got {sigma!r}")
    try:
        t = np.asarray(t, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise FitError(f"the sample positions must be numbers, got {t!r}") from None
    if len(t) < 5 or not np.all(np.isfinite(t)):
        raise FitError("the bound needs at least five finite sample positions")
    R = tall_qr_r(normal_jacobian(ellipse, t))
    diag = np.abs(np.diag(R))
    if diag.min() <= _RANK_TOL * diag.max():
        raise FitError("the information matrix is singular (a circle has no angle, or too few "
                       "distinct positions): no finite bound")
    Rinv = np.linalg.solve(R, np.eye(5))
    return sigma * sigma * (Rinv @ Rinv.T)


def foot_parameters(ellipse: Ellipse, points) -> tuple[np.ndarray, np.ndarray]:
    """(t_i, d_i): parameter of each point's foot on the ellipse, and its orthogonal distance."""
    a, b = ellipse.semi_axes
    local = ellipse.to_local(points)
    foot = foot_points_local(local, a, b)
    dist = np.hypot(local[:, 0] - foot[:, 0], local[:, 1] - foot[:, 1])
    return np.arctan2(foot[:, 1] / b, foot[:, 0] / a), dist


def fit_covariance(ellipse: Ellipse, points, feet=None) -> tuple[np.ndarray | None, float, float]:
    """(covariance, sigma, RSS) of a fitted ellipse, sigma estimated from the residuals.

    First-order covariance of the maximum-likelihood fit: the bound evaluated
    at the fit, with ``sigma^2 = RSS / (N - 5)``, RSS the sum of squared
    orthogonal distances. ``feet`` = (t, RSS) when the fit already knows them
    (the parameters of the feet on ``ellipse``); else they are computed.
    The covariance is None when undefined (N <= 5, zero residuals, a circle).

    Examples
    --------
    >>> import visionfit
    >>> e = visionfit.Ellipse((0, 0), (10, 5), 0.3)
    >>> pts = visionfit.perturb(e.sample(200), 0.05, seed=1)
    >>> cov, sigma, rss = fit_covariance(e, pts)
    >>> round(sigma, 2), cov.shape
    (0.05, (5, 5))
    """
    if feet is None:
        t, dist = foot_parameters(ellipse, points)
        rss = float(np.sum(dist * dist))
    else:
        t, rss = feet
    sigma = residual_sigma(rss, len(t))
    return bound_at_fit(ellipse, t, sigma), sigma, rss


def residual_sigma(rss: float, n: int) -> float:
    """``sqrt(rss / (n - 5))``, the noise level of a fit of n points; NaN for n <= 5.

    Examples
    --------
    >>> residual_sigma(2.0, 7), residual_sigma(2.0, 5)
    (1.0, nan)
    """
    dof = n - 5
    return math.sqrt(rss / dof) if dof > 0 else math.nan


def bound_at_fit(ellipse: Ellipse, t, sigma: float) -> np.ndarray | None:
    """:func:`kcr_bound` at a fitted ellipse and its feet t with the fit's sigma, or None
    where it is undefined (no degrees of freedom, zero residuals, a circle).

    Examples
    --------
    >>> import numpy as np, visionfit
    >>> e = visionfit.Ellipse((0, 0), (10, 5), 0.3)
    >>> t = np.linspace(0, 6, 20)
    >>> bound_at_fit(e, t, 0.1).shape, bound_at_fit(e, t, 0.0)
    ((5, 5), None)
    """
    try:
        return kcr_bound(ellipse, t, sigma)
    except FitError:
        return None


def standard_errors(covariance) -> dict | None:
    """``{name: sqrt(variance)}`` for :data:`PARAMETERS`, or None."""
    if covariance is None:
        return None
    return {k: float(math.sqrt(max(v, 0.0))) for k, v in zip(PARAMETERS, np.diag(covariance))}


def solution_parameters(sol: GeometricSolution, ellipse) -> np.ndarray:
    """The solver's foot parameters t_i re-expressed on ``ellipse`` (canonical
    a >= b and angle, which may swap the solver's axes or flip their signs)."""
    a, b = sol.semi_axes
    c, s = math.cos(sol.angle), math.sin(sol.angle)
    x, y = a * np.cos(sol.t), b * np.sin(sol.t)
    model = np.column_stack([c * x - s * y + sol.center[0], s * x + c * y + sol.center[1]])
    local = ellipse.to_local(model)
    return np.arctan2(local[:, 1] / ellipse.b, local[:, 0] / ellipse.a)
