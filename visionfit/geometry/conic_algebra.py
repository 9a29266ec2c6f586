"""The algebra of conics ``A x^2 + B xy + C y^2 + D x + E y + F = 0``, on coefficient arrays.

The matrix form, changes of frame, classification by the discriminant and the
determinant, and the centre, semi-axes and angle of central conics. The
:class:`~visionfit.Conic` class is built on these functions.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ConicError

KINDS = ("ellipse", "hyperbola", "parabola", "degenerate")

#: Relative tolerance under which the discriminant counts as zero (parabola).
PARABOLA_TOL = 1e-10
#: Tolerance under which a conic counts as degenerate: for a central conic, its value at
#: its centre relative to the size of its quadratic part at the centre's distance
#: (:func:`central_value_ratio`); for a nearly parabolic one, det of the unit-norm matrix.
DEGENERATE_TOL = 1e-12


def _as_coefficients(coeffs) -> np.ndarray:
    if isinstance(coeffs, (str, bytes)) or np.iscomplexobj(coeffs):
        raise ConicError(f"conic coefficients must be six real numbers, got {coeffs!r}")
    try:
        arr = np.asarray(coeffs, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ConicError(f"conic coefficients must be six real numbers, got {coeffs!r}") from None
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


def wrap_angle(angle: float) -> float:
    """Angle modulo pi, in [0, pi)."""
    w = math.fmod(angle, math.pi)
    if w < 0:
        w += math.pi
    return 0.0 if w >= math.pi else w


def classify(a) -> str:
    """Kind of the conic with unit-norm coefficients ``a`` (see :attr:`Conic.kind`).

    A conic whose discriminant is not (relatively) zero is central: it is degenerate
    (a line pair, a point) when its value at its centre is negligible against its
    quadratic part over the centre's distance from the origin plus one unit
    (:func:`central_value_ratio`), so the verdict depends on the conic's own shape,
    size and position, not on how large its coefficients happen to be. A nearly
    parabolic conic is degenerate (parallel or double lines) when the determinant of
    its unit-norm matrix is below :data:`DEGENERATE_TOL`.
    """
    A, B, C = a[:3]
    quad = A * A + B * B / 2 + C * C
    disc = B * B - 4 * A * C
    if quad == 0 or abs(disc) <= PARABOLA_TOL * quad:
        return "degenerate" if abs(np.linalg.det(conic_matrix(a))) <= DEGENERATE_TOL else "parabola"
    center = _center(a)
    f0 = _constant_at(a, center)
    if _value_ratio(a, center, f0) <= DEGENERATE_TOL:
        return "degenerate"
    if disc > 0:
        return "hyperbola"
    return "ellipse" if f0 * (A + C) < 0 else "degenerate"


def central_value_ratio(a) -> float:
    """``|F'| / (sqrt(A^2 + B^2/2 + C^2) (1 + |c|^2))`` for a central conic: F' its value
    at its centre c, so about (smaller semi-axis / (1 + distance of the centre))^2.

    Zero for line pairs and points; not changed by scaling the coefficients, and a
    pixel-sized ellipse hundreds of pixels from the origin scores far above any
    rounding (an ellipse 252 x 87 px at (265, 452): 0.03).
    """
    center = _center(a)
    return _value_ratio(a, center, _constant_at(a, center))


def _value_ratio(a, center, f0) -> float:
    """:func:`central_value_ratio` from the conic's centre and its value ``f0`` there."""
    A, B, C = a[:3]
    cx, cy = center
    quad = math.sqrt(A * A + B * B / 2 + C * C)
    return abs(f0) / (quad * (1 + cx * cx + cy * cy))


def _center(a) -> tuple[float, float]:
    A, B, C, D, E, _ = a
    den = 4 * A * C - B * B
    if den == 0:
        raise ConicError("a parabola (B^2 = 4AC) has no centre")
    return (float((B * E - 2 * C * D) / den), float((B * D - 2 * A * E) / den))


def _central_constant(a) -> float:
    """F', the conic's value at its centre (the constant term after moving there)."""
    return _constant_at(a, _center(a))


def _constant_at(a, center) -> float:
    """The conic's value at its centre ``center``."""
    cx, cy = center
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


def ellipse_geometry(a):
    """``(center, semi_axes, angle)`` of the conic with unit-norm coefficients ``a`` when
    :func:`classify` calls it an ellipse (the same tests), else None: the arithmetic of
    :func:`_center`, :func:`_value_ratio` and :func:`_geometry_at` in one pass of scalars (it
    starts every small geometric fit).

    Examples
    --------
    >>> ellipse_geometry([0.25, 0.0, 1.0, 0.0, 0.0, -1.0])
    ((0.0, 0.0), (2.0, 1.0), 0.0)
    >>> ellipse_geometry([1.0, 0.0, -1.0, 0.0, 0.0, -1.0]) is None       # a hyperbola
    True
    """
    A, B, C, D, E, F = a
    quad = A * A + B * B / 2 + C * C
    disc = B * B - 4 * A * C
    if quad == 0 or abs(disc) <= PARABOLA_TOL * quad or disc > 0:
        return None
    den = 4 * A * C - B * B
    cx, cy = (B * E - 2 * C * D) / den, (B * D - 2 * A * E) / den
    f0 = F + (D * cx + E * cy) / 2
    if abs(f0) / (math.sqrt(quad) * (1 + cx * cx + cy * cy)) <= DEGENERATE_TOL or not f0 * (A + C) < 0:
        return None
    alpha, a1, c1 = _principal_coefficients(a)
    ax1, ax2 = math.sqrt(-f0 / a1), math.sqrt(-f0 / c1)
    if ax1 >= ax2:
        return (cx, cy), (ax1, ax2), wrap_angle(alpha)
    return (cx, cy), (ax2, ax1), wrap_angle(alpha + math.pi / 2)


def _central_geometry(a, kind):
    center = _center(a)
    return _geometry_at(a, center, _constant_at(a, center), kind)


def _geometry_at(a, center, f0, kind):
    """:func:`_central_geometry` from the conic's centre and its value ``f0`` there."""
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
