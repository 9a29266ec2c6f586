"""Direct (Fitzgibbon) ellipse fits of many point sets at once, for the detector.

Each set is centred on its centroid and scaled to unit RMS radius, where the
6x6 scatter matrix of the design matrix is well conditioned for any edge arc
of a few pixels' extent and more; the scatter comes from fourteen moments of
the normalised points, summed per set in one pass over all points. Halir and
Flusser's reduction then leaves the 3x3 eigenproblem ``C^-1 W u = mu u`` per
set, solved in closed form for all sets together: its eigenvalues are real
(W is positive semi-definite) and the wanted one, the only positive one, is the
largest, found by the trigonometric formula for the characteristic cubic and
a Newton step; u is the largest cross product of two rows of ``C^-1 W - mu I``.
Exact or nearly exact points are fine, since mu is then only rounding noise
around zero and still the largest. The classification and geometry of the
conics are whole-array operations (the same rules as
:class:`visionfit.geometry.conics.Conic`). The ellipses agree with ``fit(points,
"fitzgibbon", normalize=True)`` to about 1e-7 of their size on detector arcs,
and to about 1e-4 on the flattest (minor axes of a tenth of a pixel), which
is ample for verification (the detector's final fits are separate). Python
loops only to wrap the results, and over blocks of at most :data:`BLOCK_POINTS`
points (so that memory stays bounded however many sets there are).
"""

from __future__ import annotations

import math

import numpy as np

from .._arrays import null_vectors_3x3, segment_starts
from ..geometry.conic_arrays import ellipse_rows_geometry
from ..geometry.conics import Ellipse

#: Sets this small, or this close to collinear (the 3x3 linear block of the normalised
#: scatter nearly singular), get no fit.
_MIN_POINTS = 6
_SINGULAR = 1e-10
#: Points fitted together at most (in blocks of whole sets): the moments take 14 doubles a
#: point, so a block's arrays stay within some tens of MB however many sets there are.
BLOCK_POINTS = 100_000
#: Slender ellipses (``b <= SLENDER_RATIO * a``, with ``a`` at least ``SLENDER_LENGTH`` times
#: ``min_axis``) are in the axis range down to ``SLENDER_FLOOR`` times ``min_axis`` (see
#: :func:`axes_in_range`).
SLENDER_RATIO = 0.2
SLENDER_FLOOR = 0.5
SLENDER_LENGTH = 5.0
#: Where the 3x3 blocks of the scatter matrix (linear x linear, quadratic x linear,
#: quadratic x quadratic) find their moments among the 14 of :func:`_moments` and the count.
_BLOCKS = np.array([2, 3, 0, 3, 4, 1, 0, 1, 14,
                    5, 6, 2, 6, 7, 3, 7, 8, 4,
                    9, 10, 11, 10, 11, 12, 11, 12, 13])
#: :data:`_BLOCKS` and the second block transposed.
_BLOCKS_T = np.concatenate([_BLOCKS, _BLOCKS[9:18].reshape(3, 3).T.ravel()])


def direct_fits(points: np.ndarray, counts, *, min_axis: float = 0.0, max_axis: float = math.inf,
                max_rms: float | None = math.inf) -> list:
    """Fitzgibbon fits of consecutive point sets: (Ellipse, RMS Sampson distance) or None each.

    Parameters
    ----------
    points : ndarray, shape (N, 2)
        The sets one after another.
    counts : sequence of int
        The size of each set (summing to N).
    min_axis, max_axis : float
        Fits whose semi-axes are out of this range (:func:`axes_in_range`: a slender
        ellipse's semi-minor axis may be down to ``SLENDER_FLOOR * min_axis``) give None.
    max_rms : float or None
        Fits farther than this (RMS Sampson distance, pixels) from their points give
        None; None skips the distances (the RMS is then NaN).

    Returns
    -------
    list
        Per set, ``(ellipse, rms)`` with the RMS first-order (Sampson) distance of
        the set's points to the fitted conic in pixels, or None when the set has
        fewer than six points, is (nearly) collinear, fits no ellipse, or fails the
        limits above.

    Examples
    --------
    >>> pts = np.vstack([Ellipse((5, 4), (3, 2), 0.5).sample(12), Ellipse((0, 0), (9, 1), 2.0).sample(30)])
    >>> [[round(v, 6) for v in e.semi_axes] for e, _ in direct_fits(pts, [12, 30])]
    [[3.0, 2.0], [9.0, 1.0]]
    """
    rows, rms = direct_fit_rows(points, counts, min_axis=min_axis, max_axis=max_axis, max_rms=max_rms)
    return _wrapped(rows, rms, np.isfinite(rows[:, 0]))


def fits_within(rows: np.ndarray, rms: np.ndarray, *, min_axis: float = 0.0, max_axis: float = math.inf,
                max_rms: float = math.inf) -> list:
    """:func:`direct_fits` with these limits, from the rows and RMS distances that
    :func:`direct_fit_rows` gave without limits (so that sets fitted in one batch can be judged
    by different limits): the same ellipses, to the bit, and the same Nones.

    Examples
    --------
    >>> rows, rms = direct_fit_rows(np.vstack([Ellipse((5, 4), (3, 2), 0.5).sample(12)] * 2), [12, 12])
    >>> [f is None for f in fits_within(rows, rms, min_axis=2.5)]
    [True, True]
    """
    with np.errstate(invalid="ignore"):
        ok = np.isfinite(rows[:, 0]) & axes_in_range(rows[:, 2], rows[:, 3], min_axis, max_axis) & (rms <= max_rms)
    return _wrapped(rows, rms, ok)


def _wrapped(rows: np.ndarray, rms: np.ndarray, ok: np.ndarray) -> list:
    trusted = Ellipse._trusted     # finite, a >= b > 0 and angle in [0, pi): checked by direct_fit_rows
    return [(trusted((cx, cy), (a, b), angle), r) if good else None
            for (cx, cy, a, b, angle), r, good in zip(rows.tolist(), rms.tolist(), ok.tolist())]


def direct_fit_rows(points: np.ndarray, counts, *, min_axis: float = 0.0, max_axis: float = math.inf,
                    max_rms: float | None = math.inf) -> tuple[np.ndarray, np.ndarray]:
    """:func:`direct_fits` as arrays: (rows (K, 5) of (cx, cy, a, b, angle), NaN where a set
    gets no fit; RMS Sampson distances (K,), NaN where not computed or no fit).

    Examples
    --------
    >>> rows, rms = direct_fit_rows(Ellipse((5, 4), (3, 2), 0.5).sample(12), [12])
    >>> rows.round(6).tolist()
    [[5.0, 4.0, 3.0, 2.0, 0.5]]
    """
    counts = np.asarray(counts, dtype=np.intp)
    k = len(counts)
    rows, rms = np.full((k, 5), np.nan), np.full(k, np.nan)
    if k == 0:
        return rows, rms
    limits = {"min_axis": min_axis, "max_axis": max_axis, "max_rms": max_rms}
    ends = np.cumsum(counts)
    if ends[-1] > BLOCK_POINTS and k > 1:
        return _in_blocks(points, counts, ends, limits)
    usable = counts >= _MIN_POINTS
    if not usable.all():   # reduceat cannot sum empty sets
        if usable.any():
            rows[usable], rms[usable] = direct_fit_rows(points[np.repeat(usable, counts)], counts[usable], **limits)
        return rows, rms
    start = segment_starts(counts)
    centroid = np.add.reduceat(points, start, axis=0) / counts[:, None]
    centred = points - np.repeat(centroid, counts, axis=0)
    scale = np.sqrt(np.add.reduceat(np.einsum("ij,ij->i", centred, centred), start) / counts)
    powers = _normalised(centred, np.repeat(np.where(scale > 0, scale, 1.0), counts))
    coeffs, ok = _solve(_moments(powers, start), counts)
    ok &= scale > 0
    center, axes, angle, is_ellipse = ellipse_rows_geometry(coeffs)
    cx, cy = centroid[:, 0] + scale * center[:, 0], centroid[:, 1] + scale * center[:, 1]
    a, b = axes[:, 0] * scale, axes[:, 1] * scale
    with np.errstate(invalid="ignore"):
        ok &= is_ellipse & np.isfinite(cx) & np.isfinite(cy) & np.isfinite(a) & (b > 0)
        ok &= axes_in_range(a, b, min_axis, max_axis)
    if max_rms is not None:
        rms = scale * np.sqrt(np.add.reduceat(_sampson_squares(coeffs, counts, powers[0], powers[1]), start) / counts)
        ok &= np.isfinite(rms) & (rms <= max_rms)
    rows[ok] = np.column_stack([cx, cy, a, b, angle])[ok]
    return rows, np.where(ok, rms, np.nan)


def axes_in_range(a, b, min_axis: float, max_axis: float):
    """Whether semi-axes ``a >= b`` (floats or arrays) are in the detector's axis range: ``a``
    at most ``max_axis`` and ``b`` at least ``min_axis``, or, for a slender ellipse (``b`` at
    most :data:`SLENDER_RATIO` times ``a``, and ``a`` at least :data:`SLENDER_LENGTH` times
    ``min_axis``), at least :data:`SLENDER_FLOOR` times ``min_axis``.

    The smallest semi-minor axis keeps out the small things of an image that are closed
    curves every way (noise, dots, letters, texture); a long slender ellipse is no small
    thing whatever its width: its perimeter (``> 4 a``) is at least that of a circle of
    radius ``3 min_axis``.

    Examples
    --------
    >>> [bool(axes_in_range(a, b, 4.0, 500.0)) for a, b in ((10, 3), (200, 3), (200, 1.5), (15, 2.5))]
    [False, True, False, False]
    """
    slender = (b >= SLENDER_FLOOR * min_axis) & (b <= SLENDER_RATIO * a) & (a >= SLENDER_LENGTH * min_axis)
    return ((b >= min_axis) | slender) & (a <= max_axis)


def _in_blocks(points, counts, ends, limits) -> tuple[np.ndarray, np.ndarray]:
    """:func:`direct_fit_rows` of consecutive blocks of whole sets of at most :data:`BLOCK_POINTS`
    points each (or one set, if it alone has more)."""
    rows, rms, lo = [], [], 0
    while lo < len(counts):
        base = int(ends[lo - 1]) if lo else 0
        hi = max(lo + 1, int(np.searchsorted(ends, base + BLOCK_POINTS, side="right")))
        block = direct_fit_rows(points[base:int(ends[hi - 1])], counts[lo:hi], **limits)
        rows.append(block[0])
        rms.append(block[1])
        lo = hi
    return np.concatenate(rows), np.concatenate(rms)


def _normalised(centred: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """A (14, N) array whose first two rows are the points' x and y divided by ``scale`` (the
    rest for :func:`_moments`): each coordinate a contiguous row, where products run several
    times faster than on the columns of an (N, 2) array."""
    powers = np.empty((14, len(centred)))
    np.divide(centred[:, 0], scale, out=powers[0])
    np.divide(centred[:, 1], scale, out=powers[1])
    return powers


def _moments(powers: np.ndarray, start: np.ndarray) -> np.ndarray:
    """Per set, the sums of x^i y^j for 1 <= i + j <= 4 (14 columns, x-major), from the rows x
    and y of ``powers`` (:func:`_normalised`); the other rows are filled with the monomials."""
    x, y, xx, xy, yy = powers[:5]
    np.multiply(x, x, out=xx)
    np.multiply(x, y, out=xy)
    np.multiply(y, y, out=yy)
    for k, (first, second) in enumerate(((xx, x), (xx, y), (yy, x), (yy, y), (xx, xx), (xx, xy), (xx, yy),
                                         (xy, yy), (yy, yy)), start=5):
        np.multiply(first, second, out=powers[k])
    return np.add.reduceat(powers, start, axis=1).T


def _solve(m: np.ndarray, counts: np.ndarray):
    """Coefficients (A..F, in the normalised frame, 4AC - B^2 = 1) and which sets succeeded."""
    n = counts.astype(float)
    # each block, and the transposed one of s12, a contiguous stack: the products of stacks
    # of 3x3 matrices run about twice as fast on them (with the same results)
    blocks = np.moveaxis(np.concatenate([m, n[:, None]], axis=1)[:, _BLOCKS_T].reshape(len(m), 4, 3, 3), 1, 0)
    s22, s12, s11, s12_t = np.ascontiguousarray(blocks)
    adjugate, det = _adjugate(s22)
    ok = (det > _SINGULAR * n**3) & np.isfinite(m).all(axis=1)
    T = -(adjugate @ s12_t) / np.where(ok, det, 1.0)[:, None, None]
    W = (s11 + s12 @ T).reshape(-1, 9)
    w00, w01, w02, w11, w12, w22 = (0.5 * (W[:, _UPPER_FLAT] + W[:, _LOWER_FLAT])).T
    # C^-1 W (C the constraint matrix) has the rows (W2 / 2, -W1, W0 / 2)
    rows = ((0.5 * w02, 0.5 * w12, 0.5 * w22), (-w01, -w11, -w12), (0.5 * w00, 0.5 * w01, 0.5 * w02))
    trace = w02 - w11
    minors = w01 * w12 - w02 * w11 + 0.25 * (w02 * w02 - w00 * w22)
    det_w = w00 * (w11 * w22 - w12 * w12) - w01 * (w01 * w22 - w12 * w02) + w02 * (w01 * w12 - w11 * w02)
    lam = _largest_root(-trace, minors, -0.25 * det_w)
    (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = rows
    u, _ = null_vectors_3x3((m00 - lam, m01, m02), (m10, m11 - lam, m12), (m20, m21, m22 - lam))
    cond = 4 * u[:, 0] * u[:, 2] - u[:, 1] ** 2
    ok &= np.isfinite(cond) & (cond > 0)
    u = u / np.sqrt(np.where(ok, cond, 1.0))[:, None]
    return np.concatenate([u, np.einsum("kij,kj->ki", T, u)], axis=1), ok


#: The upper triangle of a 3x3 matrix, row by row, as flat indices, and the same entries'
#: mirror images.
_UPPER_FLAT = np.array([0, 1, 2, 4, 5, 8])
_LOWER_FLAT = np.array([0, 3, 6, 4, 7, 8])
#: The cofactors (0,0), (0,1), (0,2), (1,1), (1,2), (2,2) of a symmetric 3x3 matrix
#: ``[[a, b, c], [b, d, e], [c, e, f]]`` are ``p q - r s``, with p, q, r, s these flat entries
#: (``d f - e e``, ``c e - b f``, ``b e - c d``, ``a f - c c``, ``b c - a e``, ``a d - b b``),
#: and the adjugate's nine entries these cofactors.
_COFACTOR_TERMS = np.array([[4, 2, 1, 0, 1, 0], [8, 5, 5, 8, 2, 4], [5, 1, 2, 2, 0, 1], [5, 8, 4, 2, 5, 1]])
_ADJUGATE = np.array([0, 1, 2, 1, 3, 4, 2, 4, 5])


def _adjugate(s: np.ndarray):
    """Adjugates and determinants of symmetric 3x3 matrices (K, 3, 3)."""
    flat = s.reshape(-1, 9)
    p, q, r, t = np.moveaxis(flat[:, _COFACTOR_TERMS], 1, 0)
    cofactors = p * q - r * t
    first = flat[:, :3] * cofactors[:, :3]          # a c00, b c01, c c02
    return cofactors[:, _ADJUGATE].reshape(-1, 3, 3), first[:, 0] + first[:, 1] + first[:, 2]


def _largest_root(a2, a1, a0):
    """The largest root of ``x^3 + a2 x^2 + a1 x + a0`` whose roots are all real (the
    eigenvalues of C^-1 W, W positive semi-definite), by the trigonometric formula and one
    Newton step."""
    shift = a2 / 3
    p = a1 - a2 * shift
    q = 2 * shift**3 - shift * a1 + a0
    radius = np.sqrt(np.maximum(-p / 3, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        cosine = np.clip(np.where(radius > 0, -q / (2 * radius**3), 0.0), -1.0, 1.0)
    x = 2 * radius * np.cos(np.arccos(cosine) / 3) - shift
    slope = (3 * x + 2 * a2) * x + a1
    value = ((x + a2) * x + a1) * x + a0
    with np.errstate(divide="ignore", invalid="ignore"):
        step = np.where(slope > 0, value / slope, 0.0)
    return x - step


def _sampson_squares(c: np.ndarray, counts: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Squared first-order distance of each point (x, y) to its set's row of conic coefficients
    c (the sets ``counts`` points each); every operand a contiguous array.

    ``(A x x + B x y + C y y + D x + E y + F)^2 / ((2 A x + B y + D)^2 + (B x + 2 C y + E)^2)``,
    each sum and product in that order, in place."""
    A, B, C, D, E, F = np.repeat(c.T, counts, axis=1)
    value, term = A * x, B * x
    value *= x
    term *= y
    value += term
    for coefficient, first, second in ((C, y, y), (D, x, None), (E, y, None)):
        np.multiply(coefficient, first, out=term)
        if second is not None:
            term *= second
        value += term
    value += F
    np.multiply(A, 2, out=A)        # gx = 2 A x + B y + D, in A
    A *= x
    np.multiply(B, y, out=term)
    A += term
    A += D
    B *= x                          # gy = B x + 2 C y + E, in B
    C *= 2
    C *= y
    B += C
    B += E
    A *= A
    B *= B
    A += B
    np.maximum(A, 1e-300, out=A)
    value *= value
    value /= A
    return value
