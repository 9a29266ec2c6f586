"""Point sets made and moved: points on an ellipse, translation, rotation, the study's
change of axes, and Gaussian noise."""

from __future__ import annotations

import math
from numbers import Real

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
    if isinstance(n, (bool, np.bool_)) or not isinstance(n, Real) or not math.isfinite(n) or int(n) != n or n < 1:
        raise FitError(f"the number of points must be a positive whole number, got {n!r}")
    noise = _noise(noise)
    pts = Ellipse(center, semi_axes, angle).sample(int(n), *t_range)
    return perturb(pts, noise, seed) if noise > 0 else pts


def _finite(name: str, value, what: str = "a finite number") -> float:
    """``value`` as a float, or a FitError naming ``name`` when it is no finite real number."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, Real) or not math.isfinite(value):
        raise FitError(f"{name} must be {what}, got {value!r}")
    return float(value)


def _noise(value) -> float:
    """A noise level as a float, or a FitError unless it is a finite number >= 0."""
    noise = _finite("noise", value, "a non-negative standard deviation")
    if noise < 0:
        raise FitError(f"noise must be a non-negative standard deviation, got {noise!r}")
    return noise


def _xy(name: str, value) -> np.ndarray:
    """``value`` as a float array whose last axis is (x, y), or a FitError naming ``name``."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise FitError(f"{name} must be numbers (x, y): {exc}") from None
    if arr.ndim == 0 or arr.shape[-1] != 2:
        raise FitError(f"{name} must be (x, y) pairs, got shape {arr.shape}")
    return arr


def _pair(name: str, value) -> np.ndarray:
    """``value`` as one float (x, y), or a FitError naming ``name``."""
    arr = _xy(name, value)
    if arr.shape != (2,):
        raise FitError(f"{name} must be one (x, y) pair, got shape {arr.shape}")
    return arr


def translate(points, offset) -> np.ndarray:
    """Points moved by ``offset = (dx, dy)``."""
    return _xy("points", points) + _pair("the offset", offset)


def rotate(points, angle, about=(0.0, 0.0)) -> np.ndarray:
    """Points rotated by ``angle`` radians (from +x towards +y) about ``about``."""
    angle = _finite("angle", angle)
    c, s = math.cos(angle), math.sin(angle)
    centre = _pair("the centre of the rotation", about)
    return (_xy("points", points) - centre) @ np.array([[c, s], [-s, c]]) + centre


def change_axes(points, origin, angle=0.0) -> np.ndarray:
    """Coordinates of the points in axes moved to ``origin`` and rotated by ``angle``.

    This is the study's "translate the origin to (ox, oy) and rotate the axes":
    ``q = R(-angle) (p - origin)``.
    """
    return rotate(translate(points, -_pair("the origin", origin)), -_finite("angle", angle))


def perturb(points, sigma, seed=None) -> np.ndarray:
    """Points with independent Gaussian noise of standard deviation ``sigma`` on x and y."""
    sigma = _noise(sigma)
    pts = _xy("points", points)
    try:
        rng = np.random.default_rng(seed)
    except (TypeError, ValueError):
        raise FitError(f"seed must be None, a non-negative whole number or a numpy Generator, got {seed!r}") from None
    return pts + rng.normal(0.0, sigma, pts.shape)
