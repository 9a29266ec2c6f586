"""The two shapes of the package: the general :class:`Conic` and the :class:`Ellipse`.

A :class:`Conic` holds the six coefficients of ``A x^2 + B xy + C y^2 + D x + E y + F = 0``
in that order, classifies itself (ellipse, hyperbola, parabola, degenerate) and
gives the geometry of central conics: centre, semi-axes and angle. An
:class:`Ellipse` is that geometry: centre, semi-axes (a >= b) and the angle of the
major axis. Each converts to the other, so both live here.

Conventions (fixed for the whole package): points are (x, y); in images x is the
column and y the row with pixel centres on integers; the angle is in radians in
[0, pi), measured from +x towards +y, and is the direction of the major semi-axis.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.special import ellipe

from ..errors import ConicError
from .conic_algebra import (
    _as_coefficients,
    _center,
    _central_geometry,
    classify,
    coefficients_from_matrix,
    conic_matrix,
    similarity_matrix,
    wrap_angle,
)
from .ellipse_distance import foot_points_local
from .overlap import intersection_area


def _real_number(value, what: str) -> float:
    """``value`` as a float, or a ConicError naming ``what`` it should have been."""
    if isinstance(value, (str, bytes)) or np.iscomplexobj(value):
        raise ConicError(f"{what} must be a real number, got {value!r}")
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ConicError(f"{what} must be a real number, got {value!r}") from None


def _number_pair(values, what: str) -> tuple[float, float]:
    """``values`` as two floats, or a ConicError naming ``what`` they should have been."""
    if isinstance(values, (str, bytes)):
        raise ConicError(f"{what} must be two numbers, got {values!r}")
    try:
        items = list(values)
    except TypeError:
        raise ConicError(f"{what} must be two numbers, got {values!r}") from None
    if len(items) != 2:
        raise ConicError(f"{what} must be two numbers, got {len(items)}: {values!r}")
    try:
        return _real_number(items[0], what), _real_number(items[1], what)
    except ConicError:
        raise ConicError(f"{what} must be two real numbers, got {values!r}") from None


def _real_array(values, what: str) -> np.ndarray:
    """``values`` as a float array, or a ConicError naming ``what`` they should have been."""
    if isinstance(values, (str, bytes)) or np.iscomplexobj(values):
        raise ConicError(f"{what} must be real numbers, got {values!r}")
    try:
        return np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise ConicError(f"{what} must be real numbers, got {values!r}") from None


def _points_array(points) -> np.ndarray:
    """(N, 2) float points, or a ConicError saying what is wrong with them."""
    p = _real_array(points, "points")
    if p.size % 2 or (p.ndim > 1 and p.shape[-1] != 2):
        raise ConicError(f"points must be an (N, 2) array of (x, y), got shape {p.shape}")
    return p.reshape(-1, 2)


class Conic:
    """A conic section ``A x^2 + B xy + C y^2 + D x + E y + F = 0``.

    Parameters
    ----------
    coeffs : array_like, shape (6,)
        The coefficients (A, B, C, D, E, F), in that order.
    origin, scale : optional
        The frame in which the classification tolerances are applied: the conic is
        expressed in ``q = (p - origin) / scale`` before its discriminant and
        determinant are compared with zero. Fits set them to the centroid and
        RMS radius of their points, so that "degenerate" and "parabola" mean the
        same at any position and size. The coefficients are never changed.

    Examples
    --------
    >>> c = Conic([1, 0, 4, 0, 0, -4])        # x^2/4 + y^2 = 1
    >>> c.kind
    'ellipse'
    >>> [round(v, 6) for v in c.semi_axes]
    [2.0, 1.0]
    """

    __slots__ = ("coeffs", "origin", "scale", "_reference", "_kind")

    def __init__(self, coeffs, *, origin=(0.0, 0.0), scale: float = 1.0):
        self.coeffs = _as_coefficients(coeffs)
        self.coeffs.setflags(write=False)
        self.origin = _number_pair(origin, "conic origin")
        self.scale = _real_number(scale, "conic scale")
        if not (self.scale > 0 and math.isfinite(self.scale)):
            raise ConicError(f"conic scale must be positive and finite, got {scale}")
        self._reference = None
        self._kind = None

    @classmethod
    def from_reference(cls, reference_coeffs, origin, scale) -> "Conic":
        """A conic given by its coefficients in ``q = (p - origin) / scale``.

        Geometry and classification are then computed from those coefficients,
        which keeps full precision for points far from the origin (the
        coefficients in the caller's coordinates are ill-conditioned there).
        """
        ref = _as_coefficients(reference_coeffs)
        H = similarity_matrix(origin, scale)
        conic = cls(coefficients_from_matrix(H.T @ conic_matrix(ref) @ H), origin=origin, scale=scale)
        conic._reference = ref / np.linalg.norm(ref)
        return conic

    @classmethod
    def _trusted(cls, coeffs: np.ndarray, origin, scale: float, reference: np.ndarray) -> "Conic":
        """A conic from already validated parts (batch fits): finite, read-only
        coefficients, a positive scale and the unit-norm reference coefficients; no checks."""
        conic = object.__new__(cls)
        conic.coeffs, conic.origin, conic.scale, conic._reference = coeffs, origin, scale, reference
        conic._kind = None
        return conic

    def __repr__(self) -> str:
        A, B, C, D, E, F = self.coeffs
        return f"Conic(A={A:.6g}, B={B:.6g}, C={C:.6g}, D={D:.6g}, E={E:.6g}, F={F:.6g}; {self.kind})"

    @property
    def matrix(self) -> np.ndarray:
        return conic_matrix(self.coeffs)

    # --- invariants ---------------------------------------------------------
    @property
    def discriminant(self) -> float:
        """B^2 - 4AC: negative for ellipses, zero for parabolas, positive for hyperbolas."""
        A, B, C = self.coeffs[:3]
        return float(B * B - 4 * A * C)

    @property
    def trace(self) -> float:
        """A + C, invariant under rotation (the gander constraint)."""
        return float(self.coeffs[0] + self.coeffs[2])

    @property
    def bookstein_norm(self) -> float:
        """A^2 + B^2/2 + C^2, invariant under rotation (the bookstein constraint)."""
        A, B, C = self.coeffs[:3]
        return float(A * A + B * B / 2 + C * C)

    @property
    def determinant(self) -> float:
        """det of the 3x3 conic matrix; zero for degenerate conics (line pairs, points)."""
        return float(np.linalg.det(self.matrix))

    # --- evaluation and transformation --------------------------------------
    def evaluate(self, points) -> np.ndarray:
        """The algebraic value ``A x^2 + ... + F`` at each of the (N, 2) points."""
        p = _points_array(points)
        x, y = p[:, 0], p[:, 1]
        A, B, C, D, E, F = self.coeffs
        return A * x * x + B * x * y + C * y * y + D * x + E * y + F

    def transformed(self, H) -> "Conic":
        """The same curve in new coordinates ``q = H p`` (H a 3x3 homogeneous map)."""
        H = _real_array(H, "the map H")
        if H.shape != (3, 3) or not np.all(np.isfinite(H)):
            raise ConicError(f"the map H must be a finite 3x3 matrix, got shape {H.shape}")
        try:
            Hinv = np.linalg.inv(H)
        except np.linalg.LinAlgError:
            raise ConicError("the map H is singular: it has no inverse") from None
        M = Hinv.T @ self.matrix @ Hinv
        new_origin = (H @ np.array([*self.origin, 1.0]))[:2]
        linear_scale = math.sqrt(abs(np.linalg.det(H[:2, :2])))
        return Conic(coefficients_from_matrix(M), origin=new_origin, scale=self.scale * linear_scale)

    def normalized(self) -> "Conic":
        """The same conic with unit-norm coefficients and A + C >= 0."""
        a = self.coeffs / np.linalg.norm(self.coeffs)
        if a[0] + a[2] < 0 or (a[0] + a[2] == 0 and a[5] > 0):
            a = -a
        return Conic(a, origin=self.origin, scale=self.scale)

    # --- classification -------------------------------------------------------
    def _reference_coefficients(self) -> np.ndarray:
        """Unit-norm coefficients in the reference frame ``q = (p - origin) / scale``."""
        if self._reference is None:
            (ox, oy), k = self.origin, self.scale
            to_caller = np.array([[k, 0.0, ox], [0.0, k, oy], [0.0, 0.0, 1.0]])   # p = k q + origin
            a = coefficients_from_matrix(to_caller.T @ self.matrix @ to_caller)
            self._reference = a / np.linalg.norm(a)
        return self._reference

    @property
    def kind(self) -> str:
        """One of ``"ellipse"``, ``"hyperbola"``, ``"parabola"``, ``"degenerate"``.

        Decided in the reference frame (see the class docstring) on unit-norm
        coefficients: ``|B^2 - 4AC| <= PARABOLA_TOL (A^2 + B^2/2 + C^2)`` is a
        parabola (degenerate when ``|det M| <= DEGENERATE_TOL``: parallel or double
        lines); a central conic whose value at its centre is negligible against
        its size and position (line pairs, single points; see
        :func:`~visionfit.geometry.conic_algebra.central_value_ratio`) is degenerate,
        and so is an ellipse equation with no real points (x^2 + y^2 + 1 = 0).
        """
        if self._kind is None:
            self._kind = classify(self._reference_coefficients())
        return self._kind

    @property
    def is_central(self) -> bool:
        return self.kind in ("ellipse", "hyperbola")

    # --- geometry of central conics (computed in the reference frame) ----------
    def _to_caller(self, center_q):
        return (self.origin[0] + self.scale * center_q[0], self.origin[1] + self.scale * center_q[1])

    @property
    def center(self) -> tuple[float, float]:
        """Centre of an ellipse or hyperbola: where the gradient of the conic vanishes."""
        return self._to_caller(_center(self._reference_coefficients()))

    @property
    def geometry(self) -> tuple[tuple[float, float], tuple[float, float], float]:
        """``(center, semi_axes, angle)`` of an ellipse or hyperbola.

        For an ellipse the semi-axes are (a, b) with a >= b and the angle is that
        of the major axis. For a hyperbola they are (transverse, conjugate) and the
        angle is that of the transverse axis (the one that meets the curve). The
        angle is in [0, pi), from +x towards +y.
        """
        kind = self.kind
        if kind not in ("ellipse", "hyperbola"):
            raise ConicError(f"a {kind} conic has no centre, semi-axes and angle")
        center, (p, q), angle = _central_geometry(self._reference_coefficients(), kind)
        return self._to_caller(center), (p * self.scale, q * self.scale), angle

    @property
    def semi_axes(self) -> tuple[float, float]:
        return self.geometry[1]

    @property
    def angle(self) -> float:
        return self.geometry[2]

    @property
    def eccentricity(self) -> float:
        """Eccentricity of an ellipse (< 1) or hyperbola (> 1)."""
        _, (p, q), _ = self.geometry
        if self.kind == "ellipse":
            return math.sqrt((p - q) * (p + q)) / p
        return math.hypot(p, q) / p

    def to_ellipse(self):
        """The :class:`~visionfit.Ellipse` of an ellipse-kind conic."""
        if self.kind != "ellipse":
            raise ConicError(f"the conic is a {self.kind}, not an ellipse")
        center, axes, angle = self.geometry
        return Ellipse(center, axes, angle)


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
        cx, cy = _number_pair(self.center, "ellipse centre")
        p, q = _number_pair(self.semi_axes, "ellipse semi-axes")
        angle = _real_number(self.angle, "ellipse angle")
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
        """An ellipse from canonical float parameters (a >= b > 0, angle in [0, pi)); no checks:
        one object and three slot writes."""
        e = object.__new__(cls)
        _SET_CENTER(e, center)
        _SET_SEMI_AXES(e, semi_axes)
        _SET_ANGLE(e, angle)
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
        return Conic.from_reference(self.frame_coefficients(), self.center, self.a)

    def frame_coefficients(self) -> list:
        """The coefficients of :meth:`to_conic` in its reference frame ``(p - center) / a``.

        Examples
        --------
        >>> [abs(v) for v in Ellipse((4, 5), (2, 1), 0.0).frame_coefficients()]   # x^2 + 4 y^2 - 1
        [1.0, 0.0, 4.0, 0.0, 0.0, 1.0]
        """
        r = self.b / self.a
        c, s = math.cos(self.angle), math.sin(self.angle)
        return [c * c + s * s / (r * r), 2 * c * s * (1 - 1 / (r * r)), s * s + c * c / (r * r), 0.0, 0.0, -1.0]

    def to_opencv(self):
        """OpenCV RotatedRect ``((cx, cy), (width, height), angle_degrees)``, full axes, width along the angle."""
        return (self.center, (2 * self.a, 2 * self.b), math.degrees(self.angle))

    @classmethod
    def from_opencv(cls, rect) -> "Ellipse":
        """From an OpenCV RotatedRect (as returned by ``cv2.fitEllipse``)."""
        try:
            center, (w, h), deg = rect
        except (TypeError, ValueError):
            raise ConicError(f"an OpenCV RotatedRect is ((cx, cy), (width, height), degrees), got {rect!r}") from None
        w, h = _number_pair((w, h), "RotatedRect size")
        return cls(center, (w / 2, h / 2), math.radians(_real_number(deg, "RotatedRect angle")))

    def to_skimage(self):
        """scikit-image EllipseModel parameters ``(center, axis_lengths, theta)`` (semi-axes)."""
        return (self.center, self.semi_axes, self.angle)

    @classmethod
    def from_skimage(cls, model) -> "Ellipse":
        """From a ``skimage.measure.EllipseModel`` or its ``(center, axis_lengths, theta)``."""
        if hasattr(model, "axis_lengths"):
            return cls(model.center, model.axis_lengths, model.theta)
        try:
            center, axes, theta = model
        except (TypeError, ValueError):
            raise ConicError("scikit-image ellipse parameters are (center, axis_lengths, theta), "
                             f"got {model!r}") from None
        return cls(center, axes, theta)

    def to_dict(self) -> dict:
        return {"center": list(self.center), "semi_axes": list(self.semi_axes), "angle": self.angle}

    @classmethod
    def from_dict(cls, d) -> "Ellipse":
        try:
            return cls(d["center"], d["semi_axes"], d["angle"])
        except (TypeError, KeyError, IndexError):
            raise ConicError(f"an ellipse dict has 'center', 'semi_axes' and 'angle', got {d!r}") from None

    # --- points -------------------------------------------------------------------
    def point_at(self, t) -> np.ndarray:
        """Points at parameter values t (radians along the parametric form)."""
        t = _real_array(t, "parameter values t")
        local = np.stack([self.a * np.cos(t), self.b * np.sin(t)], axis=-1)
        return local @ self._rotation().T + np.asarray(self.center)

    def sample(self, n: int, t0: float = 0.0, t1: float = 2 * math.pi) -> np.ndarray:
        """n points at evenly spaced parameter values from t0 (included) to t1.

        For the full turn t1 is excluded, so no point repeats; for an arc both
        ends are included.
        """
        if isinstance(n, (bool, np.bool_)) or not isinstance(n, (int, np.integer)) or n < 0:
            raise ConicError(f"the number of points to sample must be a whole number >= 0, got {n!r}")
        try:
            t0, t1 = float(t0), float(t1)
        except (TypeError, ValueError):
            raise ConicError(f"the parameter range must be two numbers, got {t0!r}, {t1!r}") from None
        full = math.isclose(abs(t1 - t0), 2 * math.pi)
        return self.point_at(np.linspace(t0, t1, int(n), endpoint=not full))

    def to_local(self, points) -> np.ndarray:
        """Points in the ellipse's own frame (centre at 0, major axis along x)."""
        p = _points_array(points)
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
        if not isinstance(other, Ellipse):
            raise ConicError(f"iou needs another Ellipse, got {type(other).__name__}")
        inter = intersection_area(self, other)
        return float(inter / (self.area + other.area - inter))


#: The slot writers of :meth:`Ellipse._trusted` (a frozen dataclass's slots, written once).
_SET_CENTER, _SET_SEMI_AXES, _SET_ANGLE = (Ellipse.__dict__[name].__set__ for name in ("center", "semi_axes", "angle"))
