"""The closed-form fits on stacks of point sets: the linear algebra of :func:`visionfit.fit_many`.

Point sets of different sizes are padded with zero rows to a common length
(zero rows change neither the triangular QR factor nor the singular values
and right singular vectors of a design matrix), so numpy's stacked ``qr``,
``svd``, ``eig`` and ``solve`` run them all at once. Each set's design matrix
D is reduced to its 6x6 triangular factor R (Householder QR, on points centred
and scaled to unit RMS radius); every algebraic method only needs a matrix
``M`` with ``M^T M = D^T D``, which for raw coordinates is ``R L^T`` with L the
linear map from the normalised monomials to the raw ones. The per-method
solvers below then mirror :mod:`visionfit.algebraic` step for step on M.

Every solver returns ``(coeffs, ok)``; sets with ``ok`` False (a rank test or
a sign condition failed) are refitted one by one by the caller, which gives
them exactly the single-fit behaviour (usually a FitError).
"""

from __future__ import annotations

import numpy as np

from .algebraic import _BOOKSTEIN_WEIGHTS, _FITZGIBBON_CONSTRAINT_INV, RANK_TOL
from .statistical import fit_stack

#: Columns of D in the order (x, y, 1, x^2, xy, y^2): linear part first.
_LINEAR_FIRST = [3, 4, 5, 0, 1, 2]


def design_stack(q: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Rows (x^2, xy, y^2, x, y, 1), shape (K, n, 6), zero on padding."""
    x, y = q[..., 0], q[..., 1]
    m = mask.astype(float)
    return np.stack([x * x, x * y, y * y, x, y, m], axis=-1) * m[..., None]


# Entry (r, c) of D^T D, columns linear first (x, y, 1, x^2, xy, y^2), is the moment x^i y^j:
_COLUMN_POWERS = [(1, 0), (0, 1), (0, 0), (2, 0), (1, 1), (0, 2)]
_POWER_I = np.array([[a[0] + b[0] for b in _COLUMN_POWERS] for a in _COLUMN_POWERS])
_POWER_J = np.array([[a[1] + b[1] for b in _COLUMN_POWERS] for a in _COLUMN_POWERS])


def _powers(v, mask):
    """(K, n, 5): v^0 .. v^4 (v^0 is the mask, so padding rows are zero)."""
    out = np.empty(v.shape + (5,))
    out[..., 0] = mask
    out[..., 1] = v
    np.multiply(v, v, out=out[..., 2])
    np.multiply(out[..., 2], v, out=out[..., 3])
    np.multiply(out[..., 2], out[..., 2], out=out[..., 4])
    return out


def moment_factor(cx: np.ndarray, cy: np.ndarray, mask: np.ndarray, radius: np.ndarray):
    """Triangular factor of each set's normalised design matrix, from its moments.

    ``cx``, ``cy`` (K, n) are the centred coordinates, zero on padding, and
    ``radius`` (K,) the scale: the moments ``sum x^i y^j`` (i, j <= 4) of the
    centred points come from one stacked product of their power tables and
    are divided by ``radius^(i+j)``, which gives ``S = D^T D`` of the
    normalised points (columns linear first: x, y, 1, x^2, xy, y^2). S is
    factored ``S = R^T R`` by a Cholesky factorisation vectorised over the
    sets. Forming S squares the condition number of D, so a set is flagged
    (ok False) unless every pivot keeps more than ``_PIVOT_SCREEN`` of its
    column's length (the sine of the angle to the previous columns); flagged
    sets are refitted by the QR-based single fit.
    """
    moments = np.swapaxes(_powers(cx, mask), 1, 2) @ _powers(cy, mask)
    inv = 1.0 / radius[:, None]
    moments *= (inv ** np.arange(5))[:, :, None] * (inv ** np.arange(5))[:, None, :]
    return cholesky_stack(moments[:, _POWER_I, _POWER_J])


#: A Cholesky pivot must keep this fraction (a sine) of its column's length.
_PIVOT_SCREEN = 1e-4


def cholesky_stack(S: np.ndarray):
    """Upper R with ``R^T R = S`` for each (6, 6) S; ok False where a pivot is too small."""
    K, m, _ = S.shape
    R = np.zeros_like(S)
    ok = np.ones(K, bool)
    for j in range(m):
        d = S[:, j, j] - np.sum(R[:, :j, j] ** 2, axis=1)
        ok &= d > _PIVOT_SCREEN**2 * S[:, j, j]
        r = np.sqrt(np.where(ok, d, 1.0))
        R[:, j, j] = r
        R[:, j, j + 1:] = (S[:, j, j + 1:] - np.einsum("ki,kij->kj", R[:, :j, j], R[:, :j, j + 1:])) / r[:, None]
    return R, ok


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
    """Stacked :func:`visionfit.algebraic._least_squares_qr`: equilibrated QR, rank test."""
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


def _upper_inverse3(R):
    """Inverses of stacked 3x3 upper-triangular matrices (back substitution)."""
    a, b, c, d, e, f = R[:, 0, 0], R[:, 0, 1], R[:, 0, 2], R[:, 1, 1], R[:, 1, 2], R[:, 2, 2]
    inv = np.zeros_like(R)
    inv[:, 0, 0], inv[:, 1, 1], inv[:, 2, 2] = 1 / a, 1 / d, 1 / f
    inv[:, 0, 1] = -b / (a * d)
    inv[:, 1, 2] = -e / (d * f)
    inv[:, 0, 2] = (b * e - c * d) / (a * d * f)
    return inv


def _reduced(Rp):
    """(R, T) of :func:`visionfit.algebraic._reduced_quadratic_system` from the factor
    of D with its linear columns first: ``Rp = [[R2, R2 T'], [0, R]]``, T = -R2^-1 (R2 T')."""
    return Rp[:, 3:, 3:], -_upper_inverse3(Rp[:, :3, :3]) @ Rp[:, :3, 3:]


def _bookstein(M, Rp):
    R, T = _reduced(Rp)
    scale = np.sqrt(_BOOKSTEIN_WEIGHTS)
    _, _, vt = np.linalg.svd(R / scale[None, None, :])
    u = vt[:, -1] / scale
    return np.concatenate([u, np.einsum("kij,kj->ki", T, u)], axis=1), np.ones(len(M), bool)


_CONSTRAINT = np.linalg.inv(_FITZGIBBON_CONSTRAINT_INV)


def _fitzgibbon(M, Rp):
    """The positive eigenvector of ``C^-1 W``, W = R^T R, through the symmetric
    ``R^-T C R^-1 y = mu y`` (its one positive eigenvalue, u = R^-1 y), in closed form."""
    R, T = _reduced(Rp)
    Ri = _upper_inverse3(R)
    y = _top_eigenvector(np.swapaxes(Ri, 1, 2) @ _CONSTRAINT @ Ri)
    u = np.einsum("kij,kj->ki", Ri, y)
    cond = 4 * u[:, 0] * u[:, 2] - u[:, 1] ** 2
    ok = cond > 0
    u = u / np.sqrt(np.where(ok, cond, 1.0))[:, None]
    return np.concatenate([u, np.einsum("kij,kj->ki", T, u)], axis=1), ok


def _top_eigenvector(K):
    """Unit eigenvector of the largest eigenvalue of stacked symmetric 3x3 matrices.

    The eigenvalue by the trigonometric formula for the roots of the
    characteristic cubic, the vector as the largest cross product of two rows
    of ``K - lambda I`` (they span its 2-D row space when lambda is simple).
    """
    q = np.trace(K, axis1=1, axis2=2) / 3
    off = K[:, 0, 1] ** 2 + K[:, 0, 2] ** 2 + K[:, 1, 2] ** 2
    diag = np.diagonal(K, axis1=1, axis2=2) - q[:, None]
    p = np.sqrt((np.sum(diag**2, axis=1) + 2 * off) / 6)
    p = np.where(p > 0, p, 1.0)
    B = (K - q[:, None, None] * np.eye(3)) / p[:, None, None]
    phi = np.arccos(np.clip(np.linalg.det(B) / 2, -1.0, 1.0)) / 3
    A = K - (q + 2 * p * np.cos(phi))[:, None, None] * np.eye(3)
    cands = np.stack([np.cross(A[:, 0], A[:, 1]), np.cross(A[:, 0], A[:, 2]),
                      np.cross(A[:, 1], A[:, 2])], axis=1)
    norms = np.linalg.norm(cands, axis=2)
    best = np.argmax(norms, axis=1)
    v = cands[np.arange(len(K)), best]
    return v / norms[np.arange(len(K)), best][:, None]


_SOLVERS = {"paton": _paton, "rosin": _rosin, "gander": _gander, "bookstein": _bookstein,
            "fitzgibbon": _fitzgibbon}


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
    M = Rp[:, :, STANDARD_ORDER]
    if L is not None:
        M = M @ np.swapaxes(L, 1, 2)
    coeffs, ok = _SOLVERS[method](M, Rp)
    return coeffs, ok & np.all(np.isfinite(coeffs), axis=1) & np.any(coeffs != 0, axis=1)


def solve_statistical(method, q, mask):
    """Taubin or hyper coefficients (K, 6) in the normalised frame, and ok flags."""
    coeffs = fit_stack(q, mask, method)
    return coeffs, np.all(np.isfinite(coeffs), axis=1)
