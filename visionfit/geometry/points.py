"""Point sets made and moved: points on an ellipse, translation, rotation, the study's
change of axes, and Gaussian noise."""

from __future__ import annotations

import math

import numpy as np

from ..errors import FitError
from .conics import Ellipse


def ellipse_points(center, semi_axes, angle=0.0, n=50, t_range=(0.0, 2 * math.pi), noise=0.0, seed=None):
    """n points on an ellipse, optionally with Gaussian noise.

    Parameters
    ----------
    center : (cx, cy)
    semi_axes : (a, b)
    angle : rotation of the first semi-axis, radians.
    n : number of points, evenly spaced in the parameter t.
    t_range : (t0, t1), the parameter range; a full turn excludes the end point.
    noise : standard deviation of the Gaussian noise added to x and y (0: exact).
    seed : seed for the noise, for reproducible point sets.

    Examples
    --------
    >>> pts = ellipse_points((0, 0), (2, 1), n=4)
    >>> pts.round(6).tolist()
    [[2.0, 0.0], [0.0, 1.0], [-2.0, 0.0], [-0.0, -1.0]]
    """
    if int(n) != n or n < 1:
        raise FitError(f"the number of points must be a positive whole number, got {n}")
    if not noise >= 0:
        raise FitError(f"noise must be a non-negative standard deviation, got {noise}")
    pts = Ellipse(center, semi_axes, angle).sample(int(n), *t_range)
    return perturb(pts, noise, seed) if noise > 0 else pts


def translate(points, offset) -> np.ndarray:
    """Points moved by ``offset = (dx, dy)``."""
    return np.asarray(points, dtype=float) + np.asarray(offset, dtype=float)


def rotate(points, angle, about=(0.0, 0.0)) -> np.ndarray:
    """Points rotated by ``angle`` radians (from +x towards +y) about ``about``."""
    c, s = math.cos(angle), math.sin(angle)
    centre = np.asarray(about, dtype=float)
    return (np.asarray(points, dtype=float) - centre) @ np.array([[c, s], [-s, c]]) + centre


def change_axes(points, origin, angle=0.0) -> np.ndarray:
    """Coordinates of the points in axes moved to ``origin`` and rotated by ``angle``.

    This is the study's "translate the origin to (ox, oy) and rotate the axes":
    ``q = R(-angle) (p - origin)``.
    """
    return rotate(translate(points, -np.asarray(origin, dtype=float)), -angle)


def perturb(points, sigma, seed=None) -> np.ndarray:
    """Points with independent Gaussian noise of standard deviation ``sigma`` on x and y."""
    if not sigma >= 0:
        raise FitError(f"noise must be a non-negative standard deviation, got {sigma}")
    pts = np.asarray(points, dtype=float)
    return pts + np.random.default_rng(seed).normal(0.0, sigma, pts.shape)
