"""The closed-form fits on stacks of point sets: the linear algebra of :func:`visionfit.fit_many`.

Point sets of different sizes are padded with zero rows to a common length
(zero rows change neither the triangular QR factor nor the singular values
and right singular vectors of a design matrix), so numpy's stacked ``qr``,
``svd``, ``eig`` and ``solve`` run them all at once. Each set's design matrix
D is reduced to its 6x6 triangular factor R (the Cholesky factor of ``D^T D``, from the
sums of :mod:`.moments`, on points centred and scaled to unit RMS radius); every algebraic method only needs a matrix
``M`` with ``M^T M = D^T D``, which for raw coordinates is ``R L^T`` with L the
linear map from the normalised monomials to the raw ones. The per-method
solvers below then mirror :mod:`visionfit.fitting.algebraic` step for step on M.

Every solver returns ``(coeffs, ok)``; sets with ``ok`` False (a rank test or
a sign condition failed) are refitted one by one by the caller, which gives
them exactly the single-fit behaviour (usually a FitError).
"""

from __future__ import annotations

import numpy as np

from ..._arrays import null_vectors_3x3
from ..algebraic import _BOOKSTEIN_WEIGHTS, RANK_TOL
from ..statistical import (
    XI_TO_COEFFS,
    dominant_eigenvector,
    fit_stack,
    hyper_from_moments,
)
from .moments import upper_inverse_entries, upper_matrix

#: Columns of D in the order (x, y, 1, x^2, xy, y^2): linear part first.
_LINEAR_FIRST = [3, 4, 5, 0, 1, 2]


def to_caller_frame(ref: np.ndarray, centroid: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """Coefficients (K, 6) in p of the conics with coefficients ``ref`` in ``q = (p - centroid) / scale``."""
    A, B, C, D, E, F = ref.T
    cx, cy = centroid[:, 0], centroid[:, 1]
    s2, s = scale * scale, scale
    D2 = (-2 * A * cx - B * cy) / s2 + D / s
    E2 = (-B * cx - 2 * C * cy) / s2 + E / s
    F2 = (A * cx * cx + B * cx * cy + C * cy * cy) / s2 - (D * cx + E * cy) / s + F
    return np.column_stack([A / s2, B / s2, C / s2, D2, E2, F2])


def raw_monomial_map(centroid: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """L (K, 6, 6) with ``d(p) = L d(q)`` for ``p = scale q + centroid``, d the monomials."""
    cx, cy, s = centroid[:, 0], centroid[:, 1], scale
    K = len(s)
    L = np.zeros((K, 6, 6))
    L[:, 0, [0, 3, 5]] = np.column_stack([s * s, 2 * s * cx, cx * cx])
    L[:, 1, [1, 3, 4, 5]] = np.column_stack([s * s, s * cy, s * cx, cx * cy])
    L[:, 2, [2, 4, 5]] = np.column_stack([s * s, 2 * s * cy, cy * cy])
    L[:, 3, [3, 5]] = np.column_stack([s, cx])
    L[:, 4, [4, 5]] = np.column_stack([s, cy])
    L[:, 5, 5] = 1.0
    return L


def _least_squares(M, rhs):
    """Stacked :func:`visionfit.fitting.algebraic._least_squares_qr`: equilibrated QR, rank test."""
    norms = np.linalg.norm(M, axis=1)
    norms[norms == 0] = 1.0
    Q, R = np.linalg.qr(M / norms[:, None, :])
    diag = np.abs(np.diagonal(R, axis1=1, axis2=2))
    ok = diag.min(axis=1) > RANK_TOL * diag.max(axis=1)
    R[~ok] = np.eye(R.shape[-1])
    sol = np.linalg.solve(R, np.einsum("kji,kj->ki", Q, rhs)[..., None])[..., 0]
    return sol / norms, ok


def _paton(M, Rp=None):
    _, _, vt = np.linalg.svd(M)
    return vt[:, -1], np.ones(len(M), bool)


def _rosin(M, Rp=None):
    sol, ok = _least_squares(M[:, :, :5], -M[:, :, 5])
    return np.concatenate([sol, np.ones((len(M), 1))], axis=1), ok


def _gander(M, Rp=None):
    cols = np.stack([M[:, :, 1], M[:, :, 2] - M[:, :, 0], M[:, :, 3], M[:, :, 4], M[:, :, 5]], axis=-1)
    sol, ok = _least_squares(cols, -M[:, :, 0])
    B, C, D, E, F = sol.T
    return np.column_stack([1.0 - C, B, C, D, E, F]), ok


def _bookstein(M, Rp):
    scale = np.sqrt(_BOOKSTEIN_WEIGHTS)
    _, _, vt = np.linalg.svd(Rp[:, 3:, 3:] / scale[None, None, :])
    u = vt[:, -1] / scale
    return np.column_stack([u, *_linear_part(entries_of(Rp), u.T)]), np.ones(len(Rp), bool)


def _upper_inverse(a, b, c, d, e, f):
    """The upper entries of the inverse of [[a, b, c], [0, d, e], [0, 0, f]] (any shape)."""
    return 1 / a, -b / (a * d), (b * e - c * d) / (a * d * f), 1 / d, -e / (d * f), 1 / f


def _fitzgibbon(M, Rp):
    return fitzgibbon_entries(entries_of(Rp))


def entries_of(R: np.ndarray) -> list:
    """Stacked upper-triangular (K, m, m) R as rows of (K,) arrays (``r[i][j]``, j >= i)."""
    m = R.shape[1]
    return [[R[:, i, j] if j >= i else None for j in range(m)] for i in range(m)]


def fitzgibbon_entries(r: list):
    """The positive eigenvector of ``C^-1 W``, W = R^T R, through the symmetric
    ``R^-T C R^-1 y = mu y`` (its one positive eigenvalue, u = R^-1 y), in closed form,
    for the factor R of each normalised design matrix given as rows of (K,) arrays
    (:func:`~visionfit.fitting.many.moments.cholesky_entries`, linear columns first).

    With C = [[0, 0, 2], [0, -1, 0], [2, 0, 0]] and ``R^-1`` upper triangular,
    ``R^-T C R^-1`` has the entries written out below.
    """
    i00, i01, i02, i11, i12, i22 = _upper_inverse(r[3][3], r[3][4], r[3][5], r[4][4], r[4][5], r[5][5])
    zero = np.zeros(len(i00))
    y0, y1, y2 = _top_eigenvector(zero, zero, 2 * i00 * i22, -i11 * i11, 2 * i01 * i22 - i11 * i12,
                                  4 * i02 * i22 - i12 * i12)
    u0, u1, u2 = i00 * y0 + i01 * y1 + i02 * y2, i11 * y1 + i12 * y2, i22 * y2
    cond = 4 * u0 * u2 - u1 * u1
    ok = cond > 0
    scale = 1 / np.sqrt(np.where(ok, cond, 1.0))
    u = (u0 * scale, u1 * scale, u2 * scale)
    coeffs = np.empty((len(i00), 6))
    coeffs[:, 0], coeffs[:, 1], coeffs[:, 2] = u
    coeffs[:, 3], coeffs[:, 4], coeffs[:, 5] = _linear_part(r, u)
    return coeffs, ok


def _linear_part(r, u):
    """The linear coefficients ``T u`` of :func:`visionfit.fitting.algebraic._reduced_quadratic_system`
    from the factor of D with its linear columns first, ``Rp = [[R2, R2 T'], [0, R]]`` (as
    rows of (K,) arrays): ``T u = -R2^-1 (R2 T') u``, without forming T."""
    v0, v1, v2 = (r[i][3] * u[0] + r[i][4] * u[1] + r[i][5] * u[2] for i in range(3))
    i00, i01, i02, i11, i12, i22 = _upper_inverse(r[0][0], r[0][1], r[0][2], r[1][1], r[1][2], r[2][2])
    return -(i00 * v0 + i01 * v1 + i02 * v2), -(i11 * v1 + i12 * v2), -(i22 * v2)


def _top_eigenvector(a, b, c, d, e, f):
    """Unit eigenvector (three (K,) arrays) of the largest eigenvalue of the symmetric
    3x3 matrices ``[[a, b, c], [b, d, e], [c, e, f]]`` (entries (K,) arrays).

    The eigenvalue by the trigonometric formula for the roots of the
    characteristic cubic, the vector as the largest cross product of two rows
    of ``K - lambda I`` (they span its 2-D row space when lambda is simple).
    """
    q = (a + d + f) / 3
    a0, d0, f0 = a - q, d - q, f - q
    p = np.sqrt((a0 * a0 + d0 * d0 + f0 * f0 + 2 * (b * b + c * c + e * e)) / 6)
    p = np.where(p > 0, p, 1.0)
    det = a0 * (d0 * f0 - e * e) - b * (b * f0 - e * c) + c * (b * e - d0 * c)
    lam = q + 2 * p * np.cos(np.arccos(np.clip(det / (2 * p**3), -1.0, 1.0)) / 3)
    a1, d1, f1 = a - lam, d - lam, f - lam
    v, norm2 = null_vectors_3x3((a1, b, c), (b, d1, e), (c, e, f1))
    v = v / np.sqrt(norm2)[:, None]
    return v[:, 0], v[:, 1], v[:, 2]


_SOLVERS = {"paton": _paton, "rosin": _rosin, "gander": _gander, "bookstein": _bookstein,
            "fitzgibbon": _fitzgibbon}

#: The closed-form methods with a stacked solver (the study's five here, taubin and hyper
#: through :func:`solve_taubin` and :func:`solve_hyper`); ``fit_many`` fits any other method set by set.
STACKED_METHODS = (*_SOLVERS, "taubin", "hyper")


#: Invariant methods: the answer does not depend on the frame, so the batch always
#: solves them in normalised coordinates.
FRAME_FREE = ("gander", "bookstein", "fitzgibbon")

#: Column order (x^2, xy, y^2, x, y, 1) from the factor's linear-first order.
STANDARD_ORDER = np.argsort(_LINEAR_FIRST)


def solve_stack(method, Rp, L=None):
    """Coefficients (K, 6) and ok flags of a study method for stacked factors.

    ``Rp`` is the triangular factor of each normalised design matrix with the
    linear columns first; ``L`` (raw fits of paton and rosin) maps the
    normalised monomials to raw ones. The coefficients are in the raw frame
    when L is given, else in the normalised one.
    """
    M = None
    if method not in ("bookstein", "fitzgibbon"):      # they work on Rp's blocks
        M = Rp[:, :, STANDARD_ORDER]
        if L is not None:
            M = M @ np.swapaxes(L, 1, 2)
    coeffs, ok = _SOLVERS[method](M, Rp)
    return coeffs, ok & np.all(np.isfinite(coeffs), axis=1) & np.any(coeffs != 0, axis=1)


def solve_taubin(r: list, sums: np.ndarray):
    """Taubin's coefficients (K, 6) in the normalised frame from the sums of monomials
    alone, and ok flags.

    Taubin's normalisation ``N = sum grad(d_i) grad(d_i)^T`` involves only moments of
    degree up to two, which ``sums`` holds (the normalised sums of
    :func:`~visionfit.fitting.many.moments.centred_moments`, one row per monomial): with
    d = (x, y, 1, x^2, xy, y^2) (linear first, as the factor ``Rp``, given as rows ``r``,
    see :func:`~visionfit.fitting.many.moments.cholesky_entries`), the gradients are
    (1, 0, 0, 2x, y, 0) and (0, 1, 0, 0, x, 2y). The pencil ``N c = mu S c`` with
    ``S = Rp^T Rp`` becomes the symmetric ``Rp^-T N Rp^-1 w = mu w``; Taubin's conic is ``c = Rp^-1 w`` for the
    largest mu (N is semidefinite, so it is the dominant eigenvector, found by repeated
    squaring; a set where that does not converge gets a stacked ``eigh``).
    """
    n, m10, m01, m20, m11, m02 = sums[:6]
    N = np.zeros((len(n), 6, 6))
    for (i, j), value in (((0, 0), n), ((1, 1), n), ((0, 3), 2 * m10), ((0, 4), m01), ((1, 4), m10),
                          ((1, 5), 2 * m01), ((3, 3), 4 * m20), ((3, 4), 2 * m11), ((4, 4), m20 + m02),
                          ((4, 5), 2 * m11), ((5, 5), 4 * m02)):
        N[:, i, j] = N[:, j, i] = value
    T = upper_matrix(upper_inverse_entries(r))
    A = np.swapaxes(T, 1, 2) @ N @ T
    w, _, converged = dominant_eigenvector(A)      # A is semidefinite: its largest mu
    redo = np.nonzero(~converged)[0]
    if len(redo):
        w[redo] = np.linalg.eigh(A[redo])[1][:, :, -1]
    c = np.einsum("kij,kj->ki", T, w)
    coeffs = c[:, STANDARD_ORDER]
    coeffs /= np.linalg.norm(coeffs, axis=1, keepdims=True)
    return coeffs, np.all(np.isfinite(coeffs), axis=1)


#: Below this RMS radius a set's sums of sixth powers (centred, not normalised) come near
#: floating-point underflow; hyper then fits it from its points.
GRAM_MIN_RADIUS = 1e-40


#: Sets per block of the hyper solve (its (K, 6, 6) temporaries then stay in cache).
_SOLVE_BLOCK = 1024


def _inverse_moments(r, n):
    """(K, 6, 6): ``M^-1`` for ``M = (1/n) sum xi xi^T``, rows and columns in the standard
    order, from factors given as rows (:func:`~visionfit.fitting.many.moments.cholesky_entries`):
    ``M^-1 = W W^T`` for ``W = R^-1`` in xi's scale (R^-1's rows times ``sqrt(n)`` over
    xi's factors), summed entry by entry over W's rows (an upper-triangular W leaves 56
    products of rows, far cheaper than building W)."""
    t = upper_inverse_entries(r)
    root = np.sqrt(n)
    w = []
    for a, pa in enumerate(STANDARD_ORDER):
        scale = root * (1.0 / XI_TO_COEFFS[a])
        w.append([None if j < pa else t[pa][j] * scale for j in range(6)])
    out = np.empty((6, 6, len(n)))
    for a, pa in enumerate(STANDARD_ORDER):
        for b in range(a, 6):
            first = max(pa, STANDARD_ORDER[b])
            entry = w[a][first] * w[b][first]
            for j in range(first + 1, 6):
                entry += w[a][j] * w[b][j]
            out[a, b] = entry
            out[b, a] = entry
    return np.ascontiguousarray(np.moveaxis(out, 2, 0))


def solve_hyper(Q, mask, centroid, radius, r, sums):
    """Hyper coefficients (K, 6) in the normalised frame, and ok flags.

    ``Q`` (K, n, 2) and ``mask`` hold the padded sets, ``centroid`` and ``radius`` their
    normalisation and ``r`` their normalised factors (as rows, see
    :func:`~visionfit.fitting.many.moments.cholesky_entries`). Hyper takes its moments
    from each set's normalised sums of monomials up to degree 6 (``sums``, one row per
    monomial, see :func:`~visionfit.fitting.many.moments.centred_moments`) and ``M^-1``
    from the factors (see
    :func:`visionfit.fitting.statistical.hyper_from_moments`), in blocks of
    :data:`_SOLVE_BLOCK` sets; sets whose fast eigen-solves do not converge get the
    QR-based stacked fit.
    """
    n = sums[0]                                  # the counts of points
    Minv = _inverse_moments(r, n)
    mom = np.ascontiguousarray(sums.T)
    coeffs, ok = np.empty((len(n), 6)), np.empty(len(n), bool)
    blocks = max(1, -(-len(n) // _SOLVE_BLOCK))
    size = max(1, -(-len(n) // blocks))          # equal blocks of at most _SOLVE_BLOCK sets
    for lo in range(0, len(n), size):
        part = slice(lo, lo + size)
        coeffs[part], ok[part] = hyper_from_moments(mom[part], n[part], Minv[part])
    ok &= radius >= GRAM_MIN_RADIUS
    redo = np.nonzero(~ok)[0]
    if len(redo):
        q = (Q[redo] - centroid[redo, None, :]) * (mask[redo, :, None] / radius[redo, None, None])
        coeffs[redo] = fit_stack(q, mask[redo], "hyper")
    return coeffs, np.all(np.isfinite(coeffs), axis=1)
