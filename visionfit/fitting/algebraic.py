"""The study's five algebraic fits.

Each minimises the algebraic distance ``||D a||^2`` over the conic coefficients
``a = (A, B, C, D, E, F)``, where D is the N x 6 design matrix with rows
``(x^2, xy, y^2, x, y, 1)``. They differ only in the constraint that excludes
``a = 0``; that choice decides invariance and ellipse specificity.

The functions here take an (N, 2) float array that has already been validated
and return the coefficient vector, in the coordinates they were given.
"""

from __future__ import annotations

import numpy as np

from ..errors import FitError
from .kernels import tall_qr_r

#: |R_ii| below this fraction of the largest makes a least-squares system rank-deficient.
RANK_TOL = 1e-13

_BOOKSTEIN_WEIGHTS = np.array([1.0, 0.5, 1.0])
_FITZGIBBON_CONSTRAINT_INV = np.array([[0.0, 0.0, 0.5], [0.0, -1.0, 0.0], [0.5, 0.0, 0.0]])


def design_matrix(points: np.ndarray) -> np.ndarray:
    """Rows ``(x^2, xy, y^2, x, y, 1)``."""
    x, y = points[:, 0], points[:, 1]
    return np.column_stack([x * x, x * y, y * y, x, y, np.ones_like(x)])


def _least_squares_qr(M: np.ndarray, rhs: np.ndarray, method: str) -> np.ndarray:
    """Least squares by QR, columns equilibrated first so the rank test sees shape, not units."""
    norms = np.linalg.norm(M, axis=0)
    norms[norms == 0] = 1.0
    Q, R = np.linalg.qr(M / norms)
    diag = np.abs(np.diag(R))
    if diag.min() <= RANK_TOL * diag.max():
        raise FitError(f"{method}: the least-squares system is rank-deficient for these points "
                       "(they lie on a degenerate conic, or the constraint excludes their conic)")
    return np.linalg.solve(R, Q.T @ rhs) / norms


def fit_paton(points: np.ndarray) -> np.ndarray:
    """Minimise ||D a|| subject to ||a|| = 1: the last right singular vector of D.

    With exactly five points D is 5 x 6 and its null vector is the sixth right
    singular vector, so the full V is needed then.
    """
    _, _, vt = np.linalg.svd(design_matrix(points), full_matrices=len(points) < 6)
    return vt[-1]


def fit_rosin(points: np.ndarray) -> np.ndarray:
    """Minimise ||D a|| subject to F = 1: least squares on x^2..y with right-hand side -1."""
    D = design_matrix(points)
    sol = _least_squares_qr(D[:, :5], -np.ones(len(points)), "rosin")
    return np.append(sol, 1.0)


def fit_gander(points: np.ndarray) -> np.ndarray:
    """Minimise ||D a|| subject to A + C = 1: substitute A = 1 - C, least squares in B..F."""
    x, y = points[:, 0], points[:, 1]
    M = np.column_stack([x * y, y * y - x * x, x, y, np.ones_like(x)])
    B, C, D, E, F = _least_squares_qr(M, -x * x, "gander")
    return np.array([1.0 - C, B, C, D, E, F])


def _reduced_quadratic_system(points: np.ndarray):
    """Eliminate the linear part v = (D, E, F) of the coefficients.

    For fixed u = (A, B, C) the best v is ``T u`` with ``T = -D2^+ D1``; what
    remains is ``||R u||^2`` with R the triangular factor of the part of D1
    orthogonal to the columns of D2. ``R^T R`` is the reduced scatter matrix
    ``S11 - S12 S22^-1 S12^T`` of Halir and Flusser, obtained here without
    forming ``D^T D``: one QR of the design matrix with its columns ordered
    (x, y, 1, x^2, xy, y^2) gives both, as its trailing 3x3 block (R) and from
    its leading rows (T). Many points: by row blocks (:func:`.kernels.tall_qr_r`), the
    same factor up to row signs, which neither T nor ``R^T R`` sees.
    """
    x, y = points[:, 0], points[:, 1]
    R = tall_qr_r(np.column_stack([x, y, np.ones_like(x), x * x, x * y, y * y]))
    T = -np.linalg.solve(R[:3, :3], R[:3, 3:])
    return R[3:, 3:], T


def fit_bookstein(points: np.ndarray) -> np.ndarray:
    """Minimise ||D a|| subject to A^2 + B^2/2 + C^2 = 1.

    With w = diag(1, 1/2, 1)^(1/2) u the constraint is ||w|| = 1, so u is the
    last right singular vector of ``R diag(1, 1/2, 1)^(-1/2)``.
    """
    R, T = _reduced_quadratic_system(points)
    scale = np.sqrt(_BOOKSTEIN_WEIGHTS)
    _, _, vt = np.linalg.svd(R / scale[None, :])
    u = vt[-1] / scale
    return np.concatenate([u, T @ u])


def fit_fitzgibbon(points: np.ndarray) -> np.ndarray:
    """Minimise ||D a|| subject to 4AC - B^2 = 1 (Fitzgibbon's direct ellipse fit).

    Halir and Flusser's form: u is the eigenvector of ``C^-1 W`` (W the reduced
    scatter matrix, C the 3x3 constraint matrix) with 4AC - B^2 > 0.
    """
    R, T = _reduced_quadratic_system(points)
    W = R.T @ R
    values, vectors = np.linalg.eig(_FITZGIBBON_CONSTRAINT_INV @ W)
    vectors = np.real(vectors)
    cond = 4 * vectors[0] * vectors[2] - vectors[1] ** 2
    best = int(np.argmax(cond / np.sum(vectors**2, axis=0)))
    if not cond[best] > 0:
        raise FitError("fitzgibbon: no eigenvector satisfies 4AC - B^2 > 0 for these points")
    u = vectors[:, best] / np.sqrt(cond[best])
    return np.concatenate([u, T @ u])


#: Singular values of the reduced factor below this fraction of the largest: the points lie
#: on those conics to rounding.
EXACT_TOL = 1e-9

#: 4AC - B^2 of a unit (A, B, C) within this of zero is on the parabola boundary.
BOUNDARY_TOL = 1e-8


def _constraint_matrix() -> np.ndarray:
    """K with ``u^T K u = 4AC - B^2`` for u = (A, B, C)."""
    return np.array([[0.0, 0.0, 2.0], [0.0, -1.0, 0.0], [2.0, 0.0, 0.0]])


def no_ellipse_through(points: np.ndarray) -> bool:
    """Whether the (normalised) points lie, to rounding, only on conics none of which is
    clearly an ellipse, with the best of them on the parabola boundary: a line pair
    that contains four collinear points, two parallel lines, a parabola.

    Fitzgibbon's eigenvector is then decided by rounding (an ellipse in one frame, a
    degenerate conic or no solution in another); points exactly on a hyperbola or on
    two crossing lines in general position (one such conic, clearly not an ellipse)
    still give its well-determined ellipse.
    """
    R, _ = _reduced_quadratic_system(points)
    _, sv, vt = np.linalg.svd(R)               # R has fewer than 3 rows for five points
    sv = np.concatenate([sv, np.zeros(3 - len(sv))])
    null = vt[sv <= EXACT_TOL * sv[0]]
    if not len(null):
        return False
    best = float(np.linalg.eigvalsh(null @ _constraint_matrix() @ null.T)[-1])
    if best > BOUNDARY_TOL:
        return False                         # the points lie on an ellipse
    return len(null) > 1 or best >= -BOUNDARY_TOL


ALGEBRAIC_FITTERS = {
    "paton": fit_paton,
    "rosin": fit_rosin,
    "gander": fit_gander,
    "bookstein": fit_bookstein,
    "fitzgibbon": fit_fitzgibbon,
}

CONSTRAINTS = {
    "paton": "||a||^2 = 1",
    "rosin": "F = 1",
    "gander": "A + C = 1",
    "bookstein": "A^2 + B^2/2 + C^2 = 1",
    "fitzgibbon": "4AC - B^2 = 1",
}
