"""The closed-form fits on stacks of point sets: the linear algebra of :func:`visionfit.fit_many`.

Point sets of different sizes are padded with zero rows to a common length
(zero rows change neither the triangular QR factor nor the singular values
and right singular vectors of a design matrix), so numpy's stacked ``qr``,
``svd``, ``eig`` and ``solve`` run them all at once. Each set's design matrix
D is reduced to its 6x6 triangular factor R (Householder QR, on points centred
and scaled to unit RMS radius); every algebraic method only needs a matrix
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
from ..statistical import XI_TO_COEFFS, dominant_eigenvector, fit_stack, hyper_from_gram

#: Columns of D in the order (x, y, 1, x^2, xy, y^2): linear part first.
_LINEAR_FIRST = [3, 4, 5, 0, 1, 2]


#: Points per block of the scatter products (their monomial rows then stay in cache).
_SCATTER_CHUNK = 1 << 15

#: The degree of each column, linear first (x, y, 1, x^2, xy, y^2).
_DEGREES = np.array([1, 1, 0, 2, 2, 2])


def centred_scatter(Q: np.ndarray, centroid: np.ndarray, mask: np.ndarray | None) -> np.ndarray:
    """(K, 6, 6): ``D^T D`` of each set's centred points, columns linear first.

    ``Q`` (K, n, 2) holds the sets, ``centroid`` (K, 2) their centroids and
    ``mask`` (K, n) their real points (None when there is no padding). The
    monomial rows x, y, 1, x^2, xy, y^2 are built block by block, one
    contiguous plane per monomial, and multiplied set by set as strided views.
    """
    per = max(1, _SCATTER_CHUNK // Q.shape[1])
    blocks = []
    block = np.empty((6, min(per, len(Q)), Q.shape[1]))      # reused: no page faults per block
    for lo in range(0, len(Q), per):
        q, c = Q[lo:lo + per], centroid[lo:lo + per]
        planes = block[:, :len(q)]
        x, y = planes[0], planes[1]
        np.subtract(q[..., 0], c[:, :1], out=x)
        np.subtract(q[..., 1], c[:, 1:], out=y)
        if mask is None:
            planes[2] = 1.0
        else:
            planes[2] = mask[lo:lo + per]
            x *= planes[2]
            y *= planes[2]
        np.multiply(x, x, out=planes[3])
        np.multiply(x, y, out=planes[4])
        np.multiply(y, y, out=planes[5])
        rows = planes.transpose(1, 0, 2)
        blocks.append(rows @ np.swapaxes(rows, 1, 2))
    return np.concatenate(blocks)


def scatter_factor(scatter: np.ndarray, radius: np.ndarray):
    """Triangular factor of each set's normalised design matrix, from its scatter matrix.

    ``scatter`` (K, 6, 6) is ``D^T D`` of the centred points
    (:func:`centred_scatter`) and ``radius`` (K,) the scale: entry (i, j)
    divided by ``radius^(deg i + deg j)`` gives ``D^T D`` of the normalised
    points. It is factored ``S = R^T R`` by a Cholesky factorisation
    vectorised over the sets. Forming S squares the condition number of D, so
    a set is flagged (ok False) unless every pivot keeps more than
    ``_PIVOT_SCREEN`` of its column's length (the sine of the angle to the
    previous columns); flagged sets are refitted by the QR-based single fit.
    """
    w = (1.0 / radius[:, None]) ** _DEGREES
    return cholesky_stack(scatter * (w[:, :, None] * w[:, None, :]))


#: A Cholesky pivot must keep this fraction (a sine) of its column's length.
_PIVOT_SCREEN = 1e-4


def cholesky_stack(S: np.ndarray):
    """Upper R with ``R^T R = S`` for each (6, 6) S; ok False where a pivot is too small.

    Unrolled over the 21 entries, each a (K,) array, which keeps numpy's
    per-call overhead independent of the stack's shape.
    """
    K, m, _ = S.shape
    entry = [[S[:, i, j] for j in range(m)] for i in range(m)]
    r = [[None] * m for _ in range(m)]
    ok = np.ones(K, bool)
    for j in range(m):
        d = entry[j][j] - sum(r[i][j] * r[i][j] for i in range(j)) if j else entry[j][j]
        ok &= d > _PIVOT_SCREEN**2 * entry[j][j]
        r[j][j] = np.sqrt(np.where(ok, d, 1.0))
        inv = 1.0 / r[j][j]
        for c in range(j + 1, m):
            dot = sum(r[i][j] * r[i][c] for i in range(j)) if j else 0.0
            r[j][c] = (entry[j][c] - dot) * inv
    R = np.zeros_like(S)
    for i in range(m):
        for j in range(i, m):
            R[:, i, j] = r[i][j]
    return R, ok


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
    return np.concatenate([u, _linear_part(Rp, u)], axis=1), np.ones(len(Rp), bool)


def _upper_entries(R):
    """The six upper entries (a, b, c, d, e, f) of stacked 3x3 upper-triangular R, and
    those of its inverse (back substitution)."""
    a, b, c, d, e, f = R[:, 0, 0], R[:, 0, 1], R[:, 0, 2], R[:, 1, 1], R[:, 1, 2], R[:, 2, 2]
    return (a, b, c, d, e, f), (1 / a, -b / (a * d), (b * e - c * d) / (a * d * f), 1 / d,
                                -e / (d * f), 1 / f)


def _fitzgibbon(M, Rp):
    """The positive eigenvector of ``C^-1 W``, W = R^T R, through the symmetric
    ``R^-T C R^-1 y = mu y`` (its one positive eigenvalue, u = R^-1 y), in closed form.

    With C = [[0, 0, 2], [0, -1, 0], [2, 0, 0]] and ``R^-1`` upper triangular,
    ``R^-T C R^-1`` has the entries written out below.
    """
    _, (i00, i01, i02, i11, i12, i22) = _upper_entries(Rp[:, 3:, 3:])
    zero = np.zeros(len(Rp))
    y0, y1, y2 = _top_eigenvector(zero, zero, 2 * i00 * i22, -i11 * i11, 2 * i01 * i22 - i11 * i12,
                                  4 * i02 * i22 - i12 * i12)
    u = np.column_stack([i00 * y0 + i01 * y1 + i02 * y2, i11 * y1 + i12 * y2, i22 * y2])
    cond = 4 * u[:, 0] * u[:, 2] - u[:, 1] ** 2
    ok = cond > 0
    u = u / np.sqrt(np.where(ok, cond, 1.0))[:, None]
    return np.concatenate([u, _linear_part(Rp, u)], axis=1), ok


def _linear_part(Rp, u):
    """The linear coefficients ``T u`` of :func:`visionfit.fitting.algebraic._reduced_quadratic_system`
    from the factor of D with its linear columns first, ``Rp = [[R2, R2 T'], [0, R]]``:
    ``T u = -R2^-1 (R2 T') u``, without forming T."""
    v = np.einsum("kij,kj->ki", Rp[:, :3, 3:], u)
    _, (i00, i01, i02, i11, i12, i22) = _upper_entries(Rp[:, :3, :3])
    v0, v1, v2 = v.T
    return -np.column_stack([i00 * v0 + i01 * v1 + i02 * v2, i11 * v1 + i12 * v2, i22 * v2])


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


def upper_inverse_stack(R: np.ndarray) -> np.ndarray:
    """Inverses of stacked upper-triangular (K, m, m) R by back substitution, unrolled
    over the entries (each a (K,) array)."""
    m = R.shape[1]
    r = [[R[:, i, j] for j in range(m)] for i in range(m)]
    x = [[None] * m for _ in range(m)]
    for i in range(m - 1, -1, -1):
        inv = 1.0 / r[i][i]
        x[i][i] = inv
        for j in range(i + 1, m):
            x[i][j] = -sum(r[i][k] * x[k][j] for k in range(i + 1, j + 1)) * inv
    X = np.zeros_like(R)
    for i in range(m):
        for j in range(i, m):
            X[:, i, j] = x[i][j]
    return X


def solve_taubin(Rp: np.ndarray, scatter: np.ndarray, radius: np.ndarray):
    """Taubin's coefficients (K, 6) in the normalised frame from the scatter matrices
    alone, and ok flags.

    Taubin's normalisation ``N = sum grad(d_i) grad(d_i)^T`` involves only moments of
    degree up to two, which the scatter matrix holds: with d = (x, y, 1, x^2, xy, y^2)
    (linear first, as ``Rp``), the gradients are (1, 0, 0, 2x, y, 0) and
    (0, 1, 0, 0, x, 2y). The pencil ``N c = mu S c`` with ``S = Rp^T Rp`` becomes the
    symmetric ``Rp^-T N Rp^-1 w = mu w``; Taubin's conic is ``c = Rp^-1 w`` for the
    largest mu (N is semidefinite, so it is the dominant eigenvector, found by repeated
    squaring; a set where that does not converge gets a stacked ``eigh``).
    """
    r2 = radius * radius
    m20, m11, m02 = scatter[:, 0, 0] / r2, scatter[:, 0, 1] / r2, scatter[:, 1, 1] / r2
    m10, m01, n = scatter[:, 0, 2] / radius, scatter[:, 1, 2] / radius, scatter[:, 2, 2]
    N = np.zeros_like(Rp)
    for (i, j), value in (((0, 0), n), ((1, 1), n), ((0, 3), 2 * m10), ((0, 4), m01), ((1, 4), m10),
                          ((1, 5), 2 * m01), ((3, 3), 4 * m20), ((3, 4), 2 * m11), ((4, 4), m20 + m02),
                          ((4, 5), 2 * m11), ((5, 5), 4 * m02)):
        N[:, i, j] = N[:, j, i] = value
    T = upper_inverse_stack(Rp)
    A = np.swapaxes(T, 1, 2) @ N @ T
    w, _, converged = dominant_eigenvector(A)      # A is semidefinite: its largest mu
    redo = np.nonzero(~converged)[0]
    if len(redo):
        w[redo] = np.linalg.eigh(A[redo])[1][:, :, -1]
    c = np.einsum("kij,kj->ki", T, w)
    coeffs = c[:, STANDARD_ORDER]
    coeffs /= np.linalg.norm(coeffs, axis=1, keepdims=True)
    return coeffs, np.all(np.isfinite(coeffs), axis=1)


def cubic_gram(Q: np.ndarray, centroid: np.ndarray, mask: np.ndarray | None) -> np.ndarray:
    """(K, 10, 10): each set's Gram of the cubic monomials 1, x, y, x^2, xy, y^2, x^3,
    x^2 y, x y^2, y^3 of its centred points, so entry (i, j) is the sum of monomial i
    times monomial j: every sum of a monomial of degree up to 6 (see
    :func:`visionfit.fitting.statistical.monomial_index`); its rows and columns
    :data:`CUBIC_SCATTER` are :func:`centred_scatter`'s matrix. ``mask`` as there.
    Built block by block, one plane per monomial.

    Examples
    --------
    >>> import numpy as np
    >>> Q = np.array([[[1.0, 0.0], [-1.0, 0.0], [0.0, 2.0], [0.0, -2.0]]])
    >>> G = cubic_gram(Q, np.zeros((1, 2)), None)[0]
    >>> float(G[0, 0]), float(G[3, 3]), float(G[5, 9])      # sums of 1, x^4, y^5
    (4.0, 2.0, 0.0)
    """
    per = max(1, _GRAM_CHUNK // Q.shape[1])
    out = np.empty((len(Q), 10, 10))
    block = np.empty((10, min(per, len(Q)), Q.shape[1]))     # reused: no page faults per block
    for lo in range(0, len(Q), per):
        q, c = Q[lo:lo + per], centroid[lo:lo + per]
        planes = block[:, :len(q)]
        x, y = planes[1], planes[2]
        np.subtract(q[..., 0], c[:, :1], out=x)
        np.subtract(q[..., 1], c[:, 1:], out=y)
        if mask is None:
            planes[0] = 1.0
        else:
            planes[0] = mask[lo:lo + per]
            x *= planes[0]
            y *= planes[0]
        np.multiply(x, planes[1:3], out=planes[3:5])       # x^2, xy
        np.multiply(y, y, out=planes[5])
        np.multiply(planes[3], planes[1:3], out=planes[6:8])   # x^3, x^2 y
        np.multiply(planes[5], planes[1:3], out=planes[8:10])  # x y^2, y^3
        rows = planes.transpose(1, 0, 2)
        np.matmul(rows, rows.transpose(0, 2, 1), out=out[lo:lo + per])
    return out


#: The rows of :func:`cubic_gram` that make :func:`centred_scatter`'s (x, y, 1, x^2, xy, y^2).
CUBIC_SCATTER = np.array([1, 2, 0, 3, 4, 5])

#: The degree of each monomial of :func:`cubic_gram`.
_CUBIC_DEGREES = np.array([0, 1, 1, 2, 2, 2, 3, 3, 3, 3])


#: Below this RMS radius a set's sixth powers in :func:`cubic_gram` (centred, not
#: normalised) come near floating-point underflow; hyper then fits it from its points.
GRAM_MIN_RADIUS = 1e-40

#: Points per block of :func:`cubic_gram`.
_GRAM_CHUNK = 1 << 13


#: Sets per block of the hyper solve (its (K, 6, 6) temporaries then stay in cache).
_SOLVE_BLOCK = 1024


def _hyper_block(gram, n, radius, Rp):
    """:func:`~visionfit.fitting.statistical.hyper_from_gram` for a block of sets, from their
    centred cubic Grams, sizes, radii and normalised factors."""
    w = (1.0 / radius[:, None]) ** _CUBIC_DEGREES
    scale = XI_TO_COEFFS[:, None] / np.sqrt(n[:, None, None])     # xi = scale * d, by rows of R
    Tp = upper_inverse_stack(Rp)[:, STANDARD_ORDER, :] / scale
    return hyper_from_gram(gram * (w[:, :, None] * w[:, None, :]), n.astype(float),
                           Tp @ np.swapaxes(Tp, 1, 2), Tp)


def solve_hyper(Q, mask, centroid, radius, Rp, gram):
    """Hyper coefficients (K, 6) in the normalised frame, and ok flags.

    ``Q`` (K, n, 2) and ``mask`` hold the padded sets, ``centroid`` and ``radius`` their
    normalisation and ``Rp`` their normalised factors. Hyper takes its moments from each
    set's cubic Gram (``gram``, :func:`cubic_gram`) and ``M^-1`` and a whitening from the
    factors (see :func:`visionfit.fitting.statistical.hyper_from_gram`); sets whose fast
    eigen-solves do not converge get the QR-based stacked fit.
    """
    n = mask.sum(axis=1)
    coeffs, ok = np.empty((len(n), 6)), np.empty(len(n), bool)
    for lo in range(0, len(n), _SOLVE_BLOCK):
        part = slice(lo, lo + _SOLVE_BLOCK)
        coeffs[part], ok[part] = _hyper_block(gram[part], n[part], radius[part], Rp[part])
    ok &= radius >= GRAM_MIN_RADIUS
    redo = np.nonzero(~ok)[0]
    if len(redo):
        q = (Q[redo] - centroid[redo, None, :]) * (mask[redo, :, None] / radius[redo, None, None])
        coeffs[redo] = fit_stack(q, mask[redo], "hyper")
    return coeffs, np.all(np.isfinite(coeffs), axis=1)
