"""Classification and geometry of many conics at once (mirroring :class:`visionfit.geometry.conics.Conic`).

Coefficient rows (A, B, C, D, E, F) are classified with the same scale-aware
tolerances as :func:`visionfit.geometry.conic_algebra.classify`, and the centre, semi-axes and
angle of the central ones come from the same closed forms, as whole-array
operations. :func:`visionfit.fit_many` and the detector's batched direct fits
(:mod:`visionfit.detection.candidate_fits`) use them.
"""

from __future__ import annotations

import math

import numpy as np

from .conic_algebra import DEGENERATE_TOL, PARABOLA_TOL

#: Kind names by code (:func:`kind_codes`).
KIND_NAMES = np.array(["ellipse", "hyperbola", "parabola", "degenerate"])
ELLIPSE, HYPERBOLA, PARABOLA, DEGENERATE = range(4)


def kind_codes(a) -> np.ndarray:
    """:func:`visionfit.geometry.conic_algebra.classify` for unit-norm coefficient rows, as codes into
    :data:`KIND_NAMES`."""
    A, B, C, D, E, F = a.T
    b, d, e = B / 2, D / 2, E / 2
    det = A * (C * F - e * e) - b * (b * F - e * d) + d * (b * e - C * d)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        disc, f0, central_ratio, near_parabola, _ = _kind_terms(A, B, C, D, E, F)
    codes = np.where(disc > 0, HYPERBOLA, np.where(f0 * (A + C) < 0, ELLIPSE, DEGENERATE))
    codes[central_ratio <= DEGENERATE_TOL] = DEGENERATE
    codes[near_parabola] = np.where(np.abs(det[near_parabola]) <= DEGENERATE_TOL, DEGENERATE, PARABOLA)
    return codes


def _kind_terms(A, B, C, D, E, F) -> tuple:
    """What :func:`kind_codes` decides on: the discriminant, the value at the centre, its ratio to
    the coefficients' scale (a degenerate conic's is zero), which rows are near a parabola, and
    the centre (cx, cy)."""
    quad = A * A + B * B / 2 + C * C
    disc = B * B - 4 * A * C
    cx, cy = _center(A, B, C, D, E)
    f0 = F + (D * cx + E * cy) / 2
    central_ratio = np.abs(f0) / (np.sqrt(quad) * (1 + cx * cx + cy * cy))
    return disc, f0, central_ratio, (quad == 0) | (np.abs(disc) <= PARABOLA_TOL * quad), (cx, cy)


def classify_stack(a) -> np.ndarray:
    """:func:`visionfit.geometry.conic_algebra.classify` for unit-norm coefficient rows: the kind names."""
    return KIND_NAMES[kind_codes(a)]


def _center(A, B, C, D, E):
    den = 4 * A * C - B * B
    return (B * E - 2 * C * D) / den, (B * D - 2 * A * E) / den


def _wrap(angle):
    w = np.fmod(angle, math.pi)
    w = np.where(w < 0, w + math.pi, w)
    return np.where(w >= math.pi, 0.0, w)


def central_geometry_stack(a, kinds):
    """Centre, semi-axes and angle (the reference frame) of each central conic; NaN otherwise.

    ``kinds`` are the rows' kind names (:func:`classify_stack`)."""
    return _central_geometry(a, kinds == "ellipse", kinds == "hyperbola")


def _central_geometry(a, ell, hyp):
    central = ell | hyp
    a = np.where(central[:, None], a, np.array([1.0, 0, 1, 0, 0, -1]))
    A, B, C, D, E, F = a.T
    with np.errstate(divide="ignore", invalid="ignore"):
        cx, cy = _center(A, B, C, D, E)
        f0 = F + (D * cx + E * cy) / 2
        alpha, a1, c1 = _principal(A, B, C)
        s1, s2 = -f0 / a1, -f0 / c1
        e1, e2 = np.sqrt(np.where(ell, s1, 1.0)), np.sqrt(np.where(ell, s2, 1.0))
        major_first = e1 >= e2
        axes = np.empty((len(a), 2))
        axes[:, 0], axes[:, 1] = np.maximum(e1, e2), np.minimum(e1, e2)
        if hyp.any():
            h_first = s1 > 0
            major_first = np.where(ell, major_first, h_first)
            axes[hyp, 0] = np.sqrt(np.abs(np.where(h_first, s1, s2)))[hyp]
            axes[hyp, 1] = np.sqrt(np.abs(np.where(h_first, s2, s1)))[hyp]
    center = np.empty((len(a), 2))
    center[:, 0], center[:, 1] = cx, cy
    angle = _wrap(np.where(major_first, alpha, alpha + math.pi / 2))
    if not central.all():
        nan = ~central
        center[nan], axes[nan], angle[nan] = np.nan, np.nan, np.nan
    return center, axes, angle


def _principal(A, B, C):
    """The angle of the quadratic part's principal axes and its eigenvalues along them (the
    second from the determinant, for accuracy), as :func:`_central_geometry` uses them."""
    alpha = 0.5 * np.arctan2(B, A - C)
    r = np.hypot(A - C, B)
    det2 = A * C - B * B / 4
    plus = A + C >= 0
    a1 = np.where(plus, (A + C + r) / 2, 0.0)
    c1 = np.where(plus, np.where(a1 != 0, det2 / a1, 0.0), (A + C - r) / 2)
    a1 = np.where(plus, a1, np.where(c1 != 0, det2 / c1, 0.0))
    return alpha, a1, c1


def ellipse_rows_geometry(coeffs):
    """(centre (K, 2), semi-axes (K, 2), angle (K,), is_ellipse (K,)) of coefficient rows of any
    scale, for a caller that keeps only the ellipses: on the rows that are ellipses
    (:func:`kind_codes` of the rows made unit-norm) the geometry of :func:`_central_geometry`, to
    the bit; arbitrary values (no NaN guaranteed) on the others.

    The classification and the closed forms are :func:`kind_codes`' (:func:`_kind_terms`) and
    :func:`_central_geometry`'s (:func:`_principal`), sharing the centre and the value there, and
    skipping what only the other kinds need.

    Examples
    --------
    >>> center, axes, angle, ok = ellipse_rows_geometry(np.array([[1.0, 0, 4, -2, 0, -3]]))
    >>> center.tolist() == [[1.0, 0.0]], axes.tolist(), angle.tolist(), ok.tolist()
    (True, [[2.0, 1.0]], [0.0], [True])
    """
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        a = coeffs / np.sqrt(np.add.reduce(coeffs * coeffs, axis=1))[:, None]
        A, B, C, D, E, F = a.T
        disc, f0, central_ratio, near_parabola, (cx, cy) = _kind_terms(A, B, C, D, E, F)
        ell = ~(disc > 0) & (f0 * (A + C) < 0) & ~(central_ratio <= DEGENERATE_TOL) & ~near_parabola
        alpha, a1, c1 = _principal(A, B, C)
        e1, e2 = np.sqrt(-f0 / a1), np.sqrt(-f0 / c1)
    center = np.empty((len(a), 2))
    center[:, 0], center[:, 1] = cx, cy
    axes = np.empty((len(a), 2))
    axes[:, 0], axes[:, 1] = np.maximum(e1, e2), np.minimum(e1, e2)
    return center, axes, _wrap(np.where(e1 >= e2, alpha, alpha + math.pi / 2)), ell
