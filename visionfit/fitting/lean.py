"""The lean per-call path of :func:`visionfit.fit`: a few fused numpy calls, then scalars.

A fit of tens of points is dominated by fixed costs, so here the checks of
:mod:`.validation` are done on one 6 x 6 triangular factor of the normalised
design matrix (:func:`clear_frame`), and the direct (fitzgibbon) fit with plain
Python arithmetic on its 21 numbers; :mod:`.lean_methods` solves the other
closed-form fits from the same factor. Every function
answers only when it can vouch for the same result as the general path
(:mod:`.validation`, :mod:`.algebraic`) to rounding, and returns None otherwise
(an error to report, points near a tolerance, a poorly conditioned system): the
caller then takes the general path, which gives the answer or the error.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg.lapack import dgeqrf

from .kernels import DOT_THREADED
from .validation import (
    MAX_COORDINATE,
    MAX_RAW_OFFSET_RATIO,
    MIN_RAW_RADIUS,
    paton_raw_unclear,
)

#: Sums of squares (of the centred points) that neither overflow nor underflow.
_SAFE_RANGE = (1e-200, 1e200)

#: Points per block of :func:`triangular_factor` (6 x 4096 stays off threaded BLAS).
QR_BLOCK = 1024

_LOWER = np.tril(np.ones((6, 6), bool), -1)

#: The dtype of the arrays the lean path takes (native float64; others go the general way).
_FLOAT = np.dtype(np.float64)

#: The collinearity test is decided here only when the two singular values of the
#: centred points differ by less than this factor (far from its tolerance, 1e-10).
_CLEARLY_SPREAD = 1e-6
_CLEARLY_SPREAD_SQUARED = _CLEARLY_SPREAD**2

#: A pivot of the design matrix's QR factor must keep this fraction (a sine) of its
#: column's length: the lean fits are taken only on sets this far from rank deficiency,
#: where their answers match the general path's well under 1e-10. Passing it also
#: means the design matrix has full rank 6, so there are six distinct points.
_PIVOT_SCREEN = 1e-3
_PIVOT_FACTOR = 1 / _PIVOT_SCREEN**2 - 1            # pivot^2 > screen^2 (pivot^2 + the rest)

#: The reduced 3x3 factor's condition bound (Frobenius norms) under which no singular
#: value can fall below the exact-points tolerance of :func:`.algebraic.no_ellipse_through`.
_CLEAR_CONDITION = 1e7

#: Raw fits are taken here only for points this close to the origin (relative to their
#: spread): the raw and the normalised solutions then agree far below 1e-10.
_RAW_OFFSET = 10.0


class Frame:
    """The normalised points of :func:`clear_frame`: ``q = (p - centroid) / radius``.

    ``rows`` (6, N): the design matrix's transpose, rows x, y, 1, x^2, xy, y^2 of q
    (overwritten unless kept); ``R``: its triangular factor (6 x 6, upper); ``entries``:
    R's upper triangle as rows of lists, for scalar arithmetic.
    """

    __slots__ = ("_factor", "_zeroed", "centroid", "entries", "radius", "rows")

    def __init__(self, centroid: tuple, radius: float, rows: np.ndarray, factor: np.ndarray, entries: list):
        self.centroid, self.radius, self.rows, self.entries = centroid, radius, rows, entries
        self._factor, self._zeroed = factor, False

    @property
    def R(self) -> np.ndarray:
        if not self._zeroed:                 # LAPACK leaves its reflectors below the diagonal
            self._factor[_LOWER] = 0.0
            self._zeroed = True
        return self._factor


def clear_frame(points, keep_rows: bool = True):
    """The :class:`Frame` of a float (N, 2) array that clearly passes the checks of
    :func:`.validation.as_points` and :func:`.validation.check_fittable`, or None.

    Clearly: finite sums, a bound on every coordinate, clearly not collinear, and a
    design matrix of the normalised points of full rank 6 (each pivot of its QR
    factor keeps a fair part of its column), which takes six distinct points.
    ``keep_rows``: keep the frame's ``rows`` (else they are overwritten by the QR).
    """
    if type(points) is not np.ndarray or points.dtype is not _FLOAT or points.ndim != 2 \
            or points.shape[1] != 2 or len(points) < 6:
        return None
    n = len(points)
    rows = np.empty((6, n))
    xy = rows[:2]
    np.copyto(xy, points.T)              # contiguous x and y: sums along them are fast
    mean = np.add.reduce(xy, axis=1, keepdims=True)   # ndarray.sum without its Python wrapper
    np.divide(mean, n, out=mean)
    (cx,), (cy,) = mean.tolist()
    if not (math.isfinite(cx) and math.isfinite(cy)):
        return None                      # a NaN or an infinity among the points
    centroid = cx, cy
    np.subtract(xy, mean, out=xy)
    # vdot and einsum (past OpenBLAS's threading size) overflow to inf without a warning
    total = float(np.vdot(xy, xy) if 2 * n <= DOT_THREADED else np.einsum("ij,ij->", xy, xy))
    if not (_SAFE_RANGE[0] < total < _SAFE_RANGE[1]):
        return None
    if max(abs(cx), abs(cy)) + math.sqrt(total) > MAX_COORDINATE:
        return None
    radius = math.sqrt(total / n)
    xy *= 1 / radius
    rows[2] = 1.0
    np.multiply(rows[0], xy, out=rows[3:5])
    np.multiply(rows[1], rows[1], out=rows[5])
    R = triangular_factor(rows, keep_rows)
    entries = R.tolist()
    if not _clearly_full_rank(entries):
        return None
    return Frame(centroid, radius, rows, R, entries)


def _clearly_full_rank(R) -> bool:
    """Whether the factor R (rows of lists) is clearly of points not collinear (its
    leading 2 x 2 block) and of full rank (every pivot against its column's length)."""
    (r00, r01), r11 = R[0][:2], R[1][1]
    sxx, sxy, syy = r00 * r00, r00 * r01, r01 * r01 + r11 * r11
    big = (sxx + syy + math.hypot(sxx - syy, 2 * sxy)) / 2
    m = r00 * r11
    if not m * m / big > _CLEARLY_SPREAD_SQUARED * big:
        return False
    r0, r1, r2, r3, r4, r5 = R
    t = _PIVOT_FACTOR
    p1, p2, p3, p4, p5 = r1[1], r2[2], r3[3], r4[4], r5[5]
    if not (r00 != 0 and t * (p1 * p1) > r01 * r01):
        return False
    x, y = r0[2], r1[2]
    if not t * (p2 * p2) > x * x + y * y:
        return False
    x, y, z = r0[3], r1[3], r2[3]
    if not t * (p3 * p3) > x * x + y * y + z * z:
        return False
    x, y, z, w = r0[4], r1[4], r2[4], r3[4]
    if not t * (p4 * p4) > x * x + y * y + z * z + w * w:
        return False
    x, y, z, w, v = r0[5], r1[5], r2[5], r3[5], r4[5]
    return t * (p5 * p5) > x * x + y * y + z * z + w * w + v * v


def triangular_factor(rows: np.ndarray, keep: bool = True) -> np.ndarray:
    """The upper triangle of R (6 x 6) of a QR factorisation of ``rows.T`` (N x 6) (what
    lies below it is not R's; :attr:`Frame.R` clears it).

    Householder QR of the (normalised) design matrix, not a Cholesky factor of its
    scatter matrix: it is as accurate as an SVD of the design matrix (squaring the
    condition number would cost digits on thin or short-arc sets) and, through
    LAPACK directly, cheaper than ``np.linalg.qr``'s checks at tens of points. Over
    more than :data:`QR_BLOCK` points it factors blocks of rows and then their
    stacked factors (TSQR, as accurate), which keeps OpenBLAS's matrix-vector
    products single-threaded (see :mod:`.kernels`).
    """
    n = rows.shape[1]
    if n <= QR_BLOCK:           # the upper triangle; LAPACK's reflectors below it
        return dgeqrf(rows.T, overwrite_a=not keep)[0][:6]
    stacked = np.concatenate([upper_factor(rows[:, lo:lo + QR_BLOCK].T)
                              for lo in range(0, n, QR_BLOCK) if n - lo >= 6])
    tail = n % QR_BLOCK
    if 0 < tail < 6:
        stacked = np.concatenate([stacked, rows[:, n - tail:].T])
    return upper_factor(stacked)


def upper_factor(A: np.ndarray, overwrite: bool = False) -> np.ndarray:
    """R (6 x 6) of a Householder QR of A (at least 6 rows, 6 columns), by LAPACK's dgeqrf
    (in A's place when ``overwrite`` and A is Fortran-ordered)."""
    R = dgeqrf(A, overwrite_a=overwrite)[0][:6]
    R[_LOWER] = 0.0
    return R


def direct_fit(framed, raw: bool):
    """Reference coefficients of fitzgibbon's fit, six floats in ``q = (p - centroid) / radius``,
    from the :func:`clear_frame` of the points; None when the general path must decide
    (see the module docstring).

    ``raw``: the fit was asked in raw coordinates; it is taken here only close to the
    origin, where its answer equals the normalised one to rounding, after the
    general path's offset guard.
    """
    if raw and not raw_is_clear(framed):
        return None
    return _direct_solution(framed.entries)


def raw_is_clear(framed, method: str | None = None) -> bool:
    """Whether a fit in raw coordinates by ``method`` is taken here: past the general path's
    offset guard (and paton's scale guard) and close to the origin, where raw answers are as
    well determined as normalised ones."""
    offset, radius = math.hypot(*framed.centroid), framed.radius
    if method == "paton" and paton_raw_unclear(offset, radius):
        return False
    return not (radius < MIN_RAW_RADIUS or offset > MAX_RAW_OFFSET_RATIO * radius or offset > _RAW_OFFSET * radius)


def _upper_inverse(a, b, c, d, e, f):
    """The upper entries of the inverse of [[a, b, c], [0, d, e], [0, 0, f]]."""
    return 1 / a, -b / (a * d), (b * e - c * d) / (a * d * f), 1 / d, -e / (d * f), 1 / f


def _direct_solution(R):
    """Halir and Flusser's solution from the triangular factor R of the design matrix (columns
    x, y, 1, x^2, xy, y^2): u = R33^-1 y with y the eigenvector of ``R33^-T C R33^-1`` for
    its one positive eigenvalue, then the linear part ``-R11^-1 R12 u``.

    y is found as the top eigenvector of the inverse, ``R33 C^-1 R33^T``, and u as
    ``C^-1 R33^T y`` (the same direction): no inverse of R33 enters the eigenproblem,
    whose wanted eigenvalue is then not small against the others (with R33^-1 it can
    be 1e-5 of them on short arcs, and the eigenvector lost digits)."""
    _, _, _, a, b, c = R[3]
    d, e, f = R[4][4], R[4][5], R[5][5]
    i00, i01, i02, i11, i12, i22 = _upper_inverse(a, b, c, d, e, f)
    size = math.sqrt(a * a + b * b + c * c + d * d + e * e + f * f)
    inverse_size = math.sqrt(i00 * i00 + i01 * i01 + i02 * i02 + i11 * i11 + i12 * i12 + i22 * i22)
    if not size * inverse_size < _CLEAR_CONDITION:
        return None                       # near-exact points: no_ellipse_through decides
    y0, y1, y2 = _top_eigenvector(a * c - b * b, a * e / 2 - b * d, a * f / 2, -d * d)
    u0, u1, u2 = (c * y0 + e * y1 + f * y2) / 2, -(b * y0 + d * y1), a * y0 / 2
    cond = 4 * u0 * u2 - u1 * u1
    if not cond > 0:
        return None
    scale = math.copysign(1 / math.sqrt(cond), u0)     # A > 0 (and C > 0)
    u0, u1, u2 = u0 * scale, u1 * scale, u2 * scale
    r0, r1, r2 = R[0], R[1], R[2]
    v0 = r0[3] * u0 + r0[4] * u1 + r0[5] * u2
    v1 = r1[3] * u0 + r1[4] * u1 + r1[5] * u2
    v2 = r2[3] * u0 + r2[4] * u1 + r2[5] * u2
    j00, j01, j02, j11, j12, j22 = _upper_inverse(r0[0], r0[1], r0[2], r1[1], r1[2], r2[2])
    return [u0, u1, u2, -(j00 * v0 + j01 * v1 + j02 * v2), -(j11 * v1 + j12 * v2), -j22 * v2]


def _top_eigenvector(a, b, c, d):
    """Unit eigenvector of the largest eigenvalue of [[a, b, c], [b, d, 0], [c, 0, 0]]:
    the eigenvalue from the trigonometric roots of the characteristic cubic, the
    vector as the largest cross product of two rows of ``K - lambda I``."""
    q = (a + d) / 3
    a0, d0 = a - q, d - q
    p = math.sqrt((a0 * a0 + d0 * d0 + q * q + 2 * (b * b + c * c)) / 6) or 1.0
    det = -(a0 * (d0 * q)) + b * (b * q) - c * (d0 * c)
    lam = q + 2 * p * math.cos(math.acos(min(1.0, max(-1.0, det / (2 * p**3)))) / 3)
    al, dl = a - lam, d - lam             # the rows (al, b, c), (b, dl, 0), (c, 0, -lam)
    v01 = (-(c * dl), c * b, al * dl - b * b)
    v02 = (-(b * lam), c * c + al * lam, -(b * c))
    v12 = (-(dl * lam), b * lam, -(dl * c))
    n01 = v01[0] * v01[0] + v01[1] * v01[1] + v01[2] * v01[2]
    n02 = v02[0] * v02[0] + v02[1] * v02[1] + v02[2] * v02[2]
    n12 = v12[0] * v12[0] + v12[1] * v12[1] + v12[2] * v12[2]
    best, best_norm = (v01, n01) if n01 >= n02 else (v02, n02)
    if n12 > best_norm:
        best, best_norm = v12, n12
    length = math.sqrt(best_norm)
    return best[0] / length, best[1] / length, best[2] / length


def reference_coefficients(a, centroid, scale) -> list:
    """The coefficients in ``q = (p - centroid) / scale`` of the conic with coefficients ``a`` in p."""
    A, B, C, D, E, F = a
    cx, cy = centroid
    s2 = scale * scale
    return [A * s2, B * s2, C * s2, scale * (2 * A * cx + B * cy + D), scale * (B * cx + 2 * C * cy + E),
            A * cx * cx + B * cx * cy + C * cy * cy + D * cx + E * cy + F]


def caller_coefficients(ref, centroid, scale, raw: bool) -> list:
    """The coefficients in p of the conic with coefficients ``ref`` in ``q = (p - centroid) / scale``;
    ``raw``: scaled so that 4AC - B^2 = 1 in p (the raw direct fit's constraint)."""
    A, B, C, D, E, F = ref
    cx, cy = centroid
    s2 = scale * scale
    if raw:                 # 4AC - B^2 = 1 in q: divide by 1 / s^4 in p
        A, B, C, D, E, F = A * s2, B * s2, C * s2, D * s2, E * s2, F * s2
    return [A / s2, B / s2, C / s2, (-2 * A * cx - B * cy) / s2 + D / scale,
            (-B * cx - 2 * C * cy) / s2 + E / scale,
            (A * cx * cx + B * cx * cy + C * cy * cy) / s2 - (D * cx + E * cy) / scale + F]
