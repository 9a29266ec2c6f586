"""The ellipse as geometry: centre, semi-axes (a >= b) and angle of the major axis.

Conventions (fixed for the whole package): points are (x, y); in images x is the
column and y the row with pixel centres on integers; the angle is in radians in
[0, pi), measured from +x towards +y, and is the direction of the major semi-axis.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.special import ellipe

from .conic import Conic, wrap_angle
from .errors import ConicError

_NEWTON_STEPS = 60
#: Newton steps taken on the whole array before only the unconverged points are iterated.
_WHOLE_ARRAY_STEPS = 8
#: Relative Newton step that counts as converged: a few units in the last place.
_ROUNDING = 8e-15


@dataclass(frozen=True, slots=True)
class Ellipse:
    """An ellipse ``center + Q(angle) (a cos t, b sin t)``.

    Parameters
    ----------
    center : (float, float)
    semi_axes : (float, float)
        Any order: they are stored as (a, b) with a >= b, and the angle is turned
        by pi/2 when the first one given is the minor one.
    angle : float
        Direction of the first semi-axis given, radians.

    Examples
    --------
    >>> e = Ellipse((10, 20), (3, 5), 0.0)     # first axis is the minor one
    >>> e.semi_axes, round(e.angle, 6)
    ((5.0, 3.0), 1.570796)
    >>> round(e.area, 4), round(e.perimeter, 4)
    (47.1239, 25.527)
    """

    center: tuple[float, float]
    semi_axes: tuple[float, float]
    angle: float

    def __post_init__(self):
        cx, cy = (float(v) for v in self.center)
        p, q = (float(v) for v in self.semi_axes)
        angle = float(self.angle)
        values = (cx, cy, p, q, angle)
        if not all(math.isfinite(v) for v in values):
            raise ConicError(f"ellipse parameters must be finite, got {values}")
        if p <= 0 or q <= 0:
            raise ConicError(f"semi-axes must be positive, got ({p}, {q})")
        if q > p:
            p, q, angle = q, p, angle + math.pi / 2
        object.__setattr__(self, "center", (cx, cy))
        object.__setattr__(self, "semi_axes", (p, q))
        object.__setattr__(self, "angle", wrap_angle(angle))

    @classmethod
    def _trusted(cls, center: tuple, semi_axes: tuple, angle: float) -> "Ellipse":
        """An ellipse from canonical float parameters (a >= b > 0, angle in [0, pi)); no checks."""
        e = object.__new__(cls)
        object.__setattr__(e, "center", center)
        object.__setattr__(e, "semi_axes", semi_axes)
        object.__setattr__(e, "angle", angle)
        return e

    # --- scalar properties --------------------------------------------------------
    @property
    def a(self) -> float:
        return self.semi_axes[0]

    @property
    def b(self) -> float:
        return self.semi_axes[1]

    @property
    def eccentricity(self) -> float:
        a, b = self.semi_axes
        return math.sqrt((a - b) * (a + b)) / a

    @property
    def area(self) -> float:
        return math.pi * self.a * self.b

    @property
    def perimeter(self) -> float:
        """Exact perimeter ``4 a E(e^2)``, E the complete elliptic integral of the second kind."""
        return float(4 * self.a * ellipe(self.eccentricity**2))

    def _rotation(self) -> np.ndarray:
        c, s = math.cos(self.angle), math.sin(self.angle)
        return np.array([[c, -s], [s, c]])

    # --- conversions ----------------------------------------------------------------
    def to_conic(self) -> Conic:
        """The conic of the ellipse, scaled so that its value at the centre is -1.

        The conic keeps the ellipse's own frame (centre, major semi-axis) as its
        reference, so converting back to an ellipse loses no precision.
        """
        r = self.b / self.a
        c, s = math.cos(self.angle), math.sin(self.angle)
        local = [c * c + s * s / (r * r), 2 * c * s * (1 - 1 / (r * r)), s * s + c * c / (r * r), 0.0, 0.0, -1.0]
        return Conic.from_reference(local, self.center, self.a)

    def to_opencv(self):
        """OpenCV RotatedRect ``((cx, cy), (width, height), angle_degrees)``, full axes, width along the angle."""
        return (self.center, (2 * self.a, 2 * self.b), math.degrees(self.angle))

    @classmethod
    def from_opencv(cls, rect) -> "Ellipse":
        """From an OpenCV RotatedRect (as returned by ``cv2.fitEllipse``)."""
        (cx, cy), (w, h), deg = rect
        return cls((cx, cy), (w / 2, h / 2), math.radians(deg))

    def to_skimage(self):
        """scikit-image EllipseModel parameters ``(center, axis_lengths, theta)`` (semi-axes)."""
        return (self.center, self.semi_axes, self.angle)

    @classmethod
    def from_skimage(cls, model) -> "Ellipse":
        """From a ``skimage.measure.EllipseModel`` or its ``(center, axis_lengths, theta)``."""
        if hasattr(model, "axis_lengths"):
            return cls(tuple(model.center), tuple(model.axis_lengths), float(model.theta))
        center, axes, theta = model
        return cls(tuple(center), tuple(axes), float(theta))

    def to_dict(self) -> dict:
        return {"center": list(self.center), "semi_axes": list(self.semi_axes), "angle": self.angle}

    @classmethod
    def from_dict(cls, d) -> "Ellipse":
        return cls(tuple(d["center"]), tuple(d["semi_axes"]), d["angle"])

    # --- points -------------------------------------------------------------------
    def point_at(self, t) -> np.ndarray:
        """Points at parameter values t (radians along the parametric form)."""
        t = np.asarray(t, dtype=float)
        local = np.stack([self.a * np.cos(t), self.b * np.sin(t)], axis=-1)
        return local @ self._rotation().T + np.asarray(self.center)

    def sample(self, n: int, t0: float = 0.0, t1: float = 2 * math.pi) -> np.ndarray:
        """n points at evenly spaced parameter values from t0 (included) to t1.

        For the full turn t1 is excluded, so no point repeats; for an arc both
        ends are included.
        """
        full = math.isclose(abs(t1 - t0), 2 * math.pi)
        return self.point_at(np.linspace(t0, t1, int(n), endpoint=not full))

    def to_local(self, points) -> np.ndarray:
        """Points in the ellipse's own frame (centre at 0, major axis along x)."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        return (p - np.asarray(self.center)) @ self._rotation()

    def contains(self, points) -> np.ndarray:
        """True for points inside or on the ellipse."""
        u = self.to_local(points)
        return (u[:, 0] / self.a) ** 2 + (u[:, 1] / self.b) ** 2 <= 1.0

    def closest_points(self, points) -> tuple[np.ndarray, np.ndarray]:
        """For each point, the nearest point of the ellipse and the distance to it.

        Robust for thin ellipses and for points at or near the centre: the
        foot point is found by bisection on the secular equation (Eberly,
        "Distance from a point to an ellipse"), not by Newton iteration.
        """
        u, foot = self._local_feet(points)
        world = foot @ self._rotation().T + np.asarray(self.center)
        return world, np.hypot(u[:, 0] - foot[:, 0], u[:, 1] - foot[:, 1])

    def distance(self, points) -> np.ndarray:
        """Orthogonal (Euclidean) distance from each (N, 2) point to the ellipse."""
        u, foot = self._local_feet(points)
        return np.hypot(u[:, 0] - foot[:, 0], u[:, 1] - foot[:, 1])

    def _local_feet(self, points):
        """The points and their nearest points on the ellipse, in the ellipse's frame."""
        u = self.to_local(points)
        return u, foot_points_local(u, self.a, self.b)

    def iou(self, other: "Ellipse") -> float:
        """Intersection over union of the two elliptical regions (closed form per arc)."""
        from .overlap import intersection_area

        inter = intersection_area(self, other)
        return float(inter / (self.area + other.area - inter))


def foot_points_local(local, p, q):
    """Nearest points of x^2/p^2 + y^2/q^2 = 1 to points given in that frame (any p, q > 0)."""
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
