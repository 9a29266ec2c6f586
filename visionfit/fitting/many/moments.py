"""The one pass over the points of :func:`~visionfit.fit_many`'s closed-form fits: each set's
centroid and the sums of the monomials of its centred points, and the triangular factor of
its normalised design matrix from those sums.

The sums come out as rows, one per monomial, each a (K,) array over the sets of a stack,
so everything computed from them (the normalisation, the Cholesky factor, the methods'
closed forms) works on contiguous rows of numbers with no per-set Python and no strided
reads of stacked matrices.
"""

from __future__ import annotations

import numpy as np

from ..kernels import GEMM_THREADED, GEMV_THREADED, rows_times
from ..statistical import monomial_index

#: The columns of the design matrix as powers (p, q) of x^p y^q, linear first:
#: x, y, 1, x^2, xy, y^2.
LINEAR_FIRST_POWERS = ((1, 0), (0, 1), (0, 0), (2, 0), (1, 1), (0, 2))


def monomial_count(degree: int) -> int:
    """How many monomials have degree at most ``degree``."""
    return (degree + 1) * (degree + 2) // 2


def centred_moments(Q: np.ndarray, mask: np.ndarray | None, degree: int):
    """(centroid (K, 2), sums (M, K)): each padded set's centroid and the sums over its
    centred points of every monomial ``x^p y^q`` with ``p + q <= degree``, row
    ``monomial_index(p, q)`` (row 0 counts the points).

    ``Q`` (K, n, 2) holds the sets, padded with zeros, ``mask`` (K, n) their real points
    (None when there is no padding). A set with a non-finite value gets a non-finite centroid. Block by
    block, the monomials up to degree 3 are built one contiguous plane each and summed along
    the points by one matrix-vector product per block, small enough to stay in one thread (see
    :mod:`visionfit.fitting.kernels`); those of degree 4 to 6 are never built: their sums are
    products of two built planes summed along the points (:func:`_high_sums`, one stacked
    matrix product per block; reading two planes costs less than writing a third and
    reading it).

    Examples
    --------
    >>> import numpy as np
    >>> Q = np.array([[[1.0, 5.0], [-1.0, 5.0], [0.0, 7.0], [0.0, 3.0]]])
    >>> centroid, sums = centred_moments(Q, None, 4)
    >>> centroid.tolist(), sums[:, 0].tolist()[:6]       # 1, x, y, x^2, xy, y^2
    ([[0.0, 5.0]], [4.0, 0.0, 0.0, 2.0, 0.0, 8.0])
    """
    if degree > 2 * BUILT_DEGREE:
        raise ValueError(f"sums of monomials up to degree {2 * BUILT_DEGREE}, not {degree}")
    K, width = Q.shape[:2]
    m, built = monomial_count(degree), monomial_count(min(degree, BUILT_DEGREE))
    counts = np.full(K, float(width)) if mask is None else mask.sum(axis=1).astype(float)
    coordinate = np.zeros((2 * width, 2))                 # picks the x and the y of each point
    coordinate[0::2, 0] = coordinate[1::2, 1] = 1.0
    centroid = rows_times(Q.reshape(K, 2 * width), coordinate) / counts[:, None]
    per = max(1, (GEMV_THREADED - 1) // width)
    sums = np.empty((m, K))
    block = np.empty((built, min(per, K), width))  # reused: no page faults per block
    first_plane = 0 if mask is not None else 1     # without padding, row 0 is the count
    block[0] = 1.0
    sums[0] = counts
    ones = np.ones(width)
    for lo in range(0, K, per):
        hi = min(lo + per, K)
        planes, q, c = block[:, :hi - lo], Q[lo:hi], centroid[lo:hi]
        x, y = planes[1], planes[2]
        np.subtract(q[..., 0], c[:, :1], out=x)
        np.subtract(q[..., 1], c[:, 1:], out=y)
        if mask is not None:
            planes[0] = mask[lo:hi]
            planes[1:3] *= planes[0]
        for d in range(2, min(degree, BUILT_DEGREE) + 1):
            first, previous = monomial_index(d, 0), monomial_index(d - 1, 0)
            np.multiply(x, planes[previous:first], out=planes[first:first + d])
            np.multiply(y, planes[first - 1], out=planes[first + d])
        if width < GEMV_THREADED:
            sums[first_plane:built, lo:hi] = planes[first_plane:] @ ones
        else:                          # sets too long for one-thread BLAS: numpy's own loop
            sums[first_plane:built, lo:hi] = np.einsum("mkn,n->mk", planes[first_plane:], ones)
        if degree > BUILT_DEGREE:
            sums[built:, lo:hi] = _high_sums(planes, degree).T
    return centroid, sums


#: :func:`centred_moments` builds the planes of the monomials up to this degree.
BUILT_DEGREE = 3


def _high_pairs(degree: int) -> tuple[int, np.ndarray]:
    """(rows, picks) of :func:`_high_sums`: how many built planes from plane 1 on it
    multiplies by the top-degree ones, and where, among those products flattened (plane
    major), each monomial of degree above :data:`BUILT_DEGREE` up to ``degree`` is, in
    the order of :func:`centred_moments`' rows. With ``a = d - BUILT_DEGREE``, ``x^a`` times
    each top monomial gives x^d down to x^a y^(d-a), and ``y^a`` times the last a of them
    the rest."""
    top = BUILT_DEGREE + 1
    rows = monomial_index(0, degree - BUILT_DEGREE)
    picks = []
    for d in range(BUILT_DEGREE + 1, degree + 1):
        a = d - BUILT_DEGREE
        picks += [(monomial_index(a, 0) - 1) * top + j for j in range(top)]
        picks += [(monomial_index(0, a) - 1) * top + j for j in range(top - a, top)]
    return rows, np.array(picks)


_HIGH_PAIRS = {d: _high_pairs(d) for d in range(BUILT_DEGREE + 1, 2 * BUILT_DEGREE + 1)}


def _high_sums(planes: np.ndarray, degree: int) -> np.ndarray:
    """The sums (k, m) along the points of the monomials of degree above
    :data:`BUILT_DEGREE` up to ``degree`` (at most twice it), from the built ``planes``
    (monomials, k sets, n points): the products of planes 1 to ``rows`` with the
    top-degree planes (:func:`_high_pairs`), summed along the points for each set by one
    stacked matrix product (read through transposed views, no copy; numpy's own loop
    when one set's product would start threaded BLAS), of which the needed ones are picked."""
    rows, picks = _HIGH_PAIRS[degree]
    top = monomial_index(BUILT_DEGREE, 0)
    left = planes[1:rows + 1].transpose(1, 0, 2)
    right = planes[top:top + BUILT_DEGREE + 1].transpose(1, 2, 0)
    if rows * (BUILT_DEGREE + 1) * planes.shape[2] > GEMM_THREADED:
        products = np.einsum("kin,knj->kij", left, right)
    else:
        products = np.matmul(left, right)
    return products.reshape(len(products), -1)[:, picks]


def normalised(sums: np.ndarray, radius: np.ndarray) -> np.ndarray:
    """The sums of :func:`centred_moments` for the points scaled by ``1 / radius`` (K,)
    (in place: the rows of degree d are multiplied by ``radius^-d``)."""
    inverse = 1.0 / radius
    power = inverse.copy()
    degree = 1
    while monomial_index(degree, 0) < len(sums):
        first = monomial_index(degree, 0)
        sums[first:first + degree + 1] *= power
        power *= inverse
        degree += 1
    return sums


def scatter_entries(sums: np.ndarray) -> list:
    """``D^T D`` (columns x, y, 1, x^2, xy, y^2) as rows of (K,) arrays, entry [i][j]
    the sum of the product of columns i and j, from sums up to degree 4."""
    return [[sums[monomial_index(p + r, q + s)] for r, s in LINEAR_FIRST_POWERS] for p, q in LINEAR_FIRST_POWERS]


#: A Cholesky pivot must keep this fraction (a sine) of its column's length.
PIVOT_SCREEN = 1e-4


def cholesky_entries(entry: list):
    """(r, ok): the upper factor ``R^T R = S`` of symmetric S given as rows of (K,)
    arrays (``entry[i][j]``), as rows of (K,) arrays (``r[i][j]`` for j >= i, None
    below), and flags where every pivot keeps more than :data:`PIVOT_SCREEN` of its
    column's length (the sine of the angle to the previous columns).

    Forming S squares the condition number of the design matrix, so flagged sets are
    left to the QR-based single fit.
    """
    m = len(entry)
    r = [[None] * m for _ in range(m)]
    ok = np.ones(len(entry[0][0]), bool)
    for j in range(m):
        d = entry[j][j] - sum(r[i][j] * r[i][j] for i in range(j)) if j else entry[j][j]
        ok &= d > PIVOT_SCREEN**2 * entry[j][j]
        r[j][j] = np.sqrt(np.where(ok, d, 1.0))
        inv = 1.0 / r[j][j]
        for c in range(j + 1, m):
            dot = sum(r[i][j] * r[i][c] for i in range(j)) if j else 0.0
            r[j][c] = (entry[j][c] - dot) * inv
    return r, ok


def upper_matrix(r: list, rows=None, scales=None) -> np.ndarray:
    """The stacked (K, m, m) upper-triangular matrices of :func:`cholesky_entries`' rows;
    ``rows`` (default all, in order) picks and orders their rows, each times its entry of
    ``scales`` (a (K,) array or a number, default 1) when given. Written entry by entry into
    a (m, m, K) array, then transposed in one copy."""
    m = len(r)
    rows = range(m) if rows is None else rows
    out = np.zeros((len(rows), m, len(r[0][0])))
    for i, row in enumerate(rows):
        for j in range(row, m):
            out[i, j] = r[row][j] if scales is None else r[row][j] * scales[i]
    return np.ascontiguousarray(np.moveaxis(out, 2, 0))


def take_entries(r: list, index) -> list:
    """The rows of :func:`cholesky_entries` for the sets ``index`` only."""
    return [[None if e is None else e[index] for e in row] for row in r]


def triangular_times(r: list, v) -> list:
    """``R v`` as rows, for R given by :func:`cholesky_entries`' rows and v a sequence of (K,) rows."""
    m = len(r)
    return [sum(r[i][j] * v[j] for j in range(i, m)) for i in range(m)]


def upper_inverse_entries(r: list) -> list:
    """The inverse of upper-triangular R given as rows of (K,) arrays (``r[i][j]``, j >= i),
    as rows the same way, by back substitution."""
    m = len(r)
    x = [[None] * m for _ in range(m)]
    for i in range(m - 1, -1, -1):
        inv = 1.0 / r[i][i]
        x[i][i] = inv
        for j in range(i + 1, m):
            x[i][j] = -sum(r[i][k] * x[k][j] for k in range(i + 1, j + 1)) * inv
    return x
