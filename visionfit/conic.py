"""General conics ``A x^2 + B xy + C y^2 + D x + E y + F = 0``.

A :class:`Conic` holds the six coefficients in that order, classifies itself
(ellipse, hyperbola, parabola, degenerate) and gives the geometry of central
conics: centre, semi-axes and angle.
"""

from __future__ import annotations

import math

import numpy as np

from .errors import ConicError

KINDS = ("ellipse", "hyperbola", "parabola", "degenerate")

#: Relative tolerance under which the discriminant counts as zero (parabola).
PARABOLA_TOL = 1e-10
#: Relative tolerance under which det of the conic matrix counts as zero.
DEGENERATE_TOL = 1e-12


def _as_coefficients(coeffs) -> np.ndarray:
    arr = np.asarray(coeffs, dtype=float).reshape(-1)
    if arr.shape != (6,):
        raise ConicError(f"a conic has 6 coefficients (A, B, C, D, E, F), got {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise ConicError("conic coefficients must be finite")
    if not np.any(arr):
        raise ConicError("all six conic coefficients are zero")
    return arr


def conic_matrix(coeffs) -> np.ndarray:
    """The symmetric 3x3 matrix M with ``[x y 1] M [x y 1]^T`` equal to the conic."""
    A, B, C, D, E, F = coeffs
    return np.array([[A, B / 2, D / 2], [B / 2, C, E / 2], [D / 2, E / 2, F]])


def coefficients_from_matrix(M) -> np.ndarray:
    M = (np.asarray(M, dtype=float) + np.asarray(M, dtype=float).T) / 2
    return np.array([M[0, 0], 2 * M[0, 1], M[1, 1], 2 * M[0, 2], 2 * M[1, 2], M[2, 2]])


def similarity_matrix(origin=(0.0, 0.0), scale=1.0, angle=0.0) -> np.ndarray:
    """Homogeneous 3x3 map ``q = R(-angle) (p - origin) / scale``.

    This is the change of coordinates that moves the origin to ``origin``,
    rotates the axes by ``angle`` and divides lengths by ``scale``.
    """
    c, s = math.cos(angle), math.sin(angle)
    ox, oy = origin
    R = np.array([[c, s], [-s, c]]) / scale
    H = np.eye(3)
    H[:2, :2] = R
    H[:2, 2] = -R @ np.array([ox, oy], dtype=float)
    return H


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
        self.origin = (float(origin[0]), float(origin[1]))
        self.scale = float(scale)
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
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        x, y = p[:, 0], p[:, 1]
        A, B, C, D, E, F = self.coeffs
        return A * x * x + B * x * y + C * y * y + D * x + E * y + F

    def transformed(self, H) -> "Conic":
        """The same curve in new coordinates ``q = H p`` (H a 3x3 homogeneous map)."""
        H = np.asarray(H, dtype=float)
        Hinv = np.linalg.inv(H)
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
        parabola, ``|det M| <= DEGENERATE_TOL`` is degenerate (line pairs, single
        points), and an ellipse equation with no real points (x^2 + y^2 + 1 = 0)
        is degenerate too.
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
        from .ellipse import Ellipse

        if self.kind != "ellipse":
            raise ConicError(f"the conic is a {self.kind}, not an ellipse")
        center, axes, angle = self.geometry
        return Ellipse(center, axes, angle)


def wrap_angle(angle: float) -> float:
    """Angle modulo pi, in [0, pi)."""
    w = math.fmod(angle, math.pi)
    if w < 0:
        w += math.pi
    return 0.0 if w >= math.pi else w


def classify(a) -> str:
    """Kind of the conic with unit-norm coefficients ``a`` (see :attr:`Conic.kind`)."""
    A, B, C = a[:3]
    quad = A * A + B * B / 2 + C * C
    if abs(np.linalg.det(conic_matrix(a))) <= DEGENERATE_TOL:
        return "degenerate"
    disc = B * B - 4 * A * C
    if quad == 0 or abs(disc) <= PARABOLA_TOL * quad:
        return "parabola"
    if disc > 0:
        return "hyperbola"
    return "ellipse" if _central_constant(a) * (A + C) < 0 else "degenerate"


def _center(a) -> tuple[float, float]:
    A, B, C, D, E, _ = a
    den = 4 * A * C - B * B
    if den == 0:
        raise ConicError("a parabola (B^2 = 4AC) has no centre")
    return (float((B * E - 2 * C * D) / den), float((B * D - 2 * A * E) / den))


def _central_constant(a) -> float:
    """F', the conic's value at its centre (the constant term after moving there)."""
    cx, cy = _center(a)
    return float(a[5] + (a[3] * cx + a[4] * cy) / 2)


def _principal_coefficients(a) -> tuple[float, float, float]:
    """(alpha, A', C'): the rotation by alpha = atan2(B, A - C) / 2 removes the xy term."""
    A, B, C = (float(v) for v in a[:3])
    alpha = 0.5 * math.atan2(B, A - C)
    r = math.hypot(A - C, B)
    det2 = A * C - B * B / 4
    if A + C >= 0:
        a1 = (A + C + r) / 2
        c1 = det2 / a1 if a1 != 0 else 0.0
    else:
        c1 = (A + C - r) / 2
        a1 = det2 / c1 if c1 != 0 else 0.0
    return alpha, a1, c1


def _central_geometry(a, kind):
    center = _center(a)
    f0 = _central_constant(a)
    alpha, a1, c1 = _principal_coefficients(a)
    s1, s2 = -f0 / a1, -f0 / c1
    if kind == "ellipse":
        ax1, ax2 = math.sqrt(s1), math.sqrt(s2)
        if ax1 >= ax2:
            return center, (ax1, ax2), wrap_angle(alpha)
        return center, (ax2, ax1), wrap_angle(alpha + math.pi / 2)
    if s1 > 0:
        return center, (math.sqrt(s1), math.sqrt(-s2)), wrap_angle(alpha)
    return center, (math.sqrt(s2), math.sqrt(-s1)), wrap_angle(alpha + math.pi / 2)
