"""The lean per-call path of every closed-form method: the fits solved on one 6 x 6 factor.

:func:`.lean.clear_frame` gives the triangular factor R of the normalised design
matrix (one Householder QR of the N x 6 matrix, see :func:`.lean.triangular_factor`).
Every closed-form fit needs the design matrix D only through ``D^T D = R^T R``
(least squares, SVD and eigenproblems are unchanged when D is replaced by any
matrix with the same Gram matrix), so each is solved here on 6 x 6 matrices
derived from R, without forming ``D^T D``:

- normalised fits on R itself; a fit in raw coordinates on ``R T``, T the map
  from the monomials of q to those of p (``D_p = D_q T``), as accurate as a
  factor of the raw design matrix;
- paton by an SVD of that 6 x 6 matrix (the SVD of D itself costs a pass over
  the N x 6 matrix for U); rosin and gander by a QR of the columns of their
  least-squares problem (equilibrated, rank-tested as :mod:`.algebraic` does);
  bookstein on the reduced factor (R's trailing 3 x 3 block); taubin and hyper by
  an SVD of R in xi's basis and the 6 x 6 pencil of :mod:`.statistical`, hyper's
  per-point terms in one pass over the rows of q.

Measured with ``scripts/bench_fit.py --only speed``, this is the fastest of the
accurate options: LAPACK's QR of the N x 6 matrix costs about as much as one
product with it, and the rest is N-independent. Each solver returns None where
its answer might differ from the general path's beyond rounding (a rank test, a
classification or a singular-value gap near its tolerance); the general path
then answers, or raises its error.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg.lapack import dgeqrf, dgesvd, dsyevd, dtrtrs

from ..geometry.conic_algebra import (
    DEGENERATE_TOL,
    PARABOLA_TOL,
    wrap_angle,
)
from . import lean
from .algebraic import _BOOKSTEIN_WEIGHTS, RANK_TOL
from .result import LazyFitResult
from .statistical import _E, _SV_FLOOR, XI_TO_COEFFS

#: Columns (x^2, xy, y^2, x, y, 1) of the frame's (x, y, 1, x^2, xy, y^2); its own inverse.
_TO_DESIGN = np.array([3, 4, 5, 0, 1, 2])

#: A lean answer needs its tolerance test passed by this factor (a clear margin).
_MARGIN = 1e3

#: The smallest singular value must sit this far (relative to the largest) below the next:
#: its singular vector then moves by at most about eps / _GAP, far below 1e-10.
_GAP = 1e-6

#: Gander's least-squares columns (xy, y^2 - x^2, x, y, 1) and right-hand side -x^2, from
#: the design columns (x^2, xy, y^2, x, y, 1).
_GANDER = np.array([[0, -1, 0, 0, 0, -1], [1, 0, 0, 0, 0, 0], [0, 1, 0, 0, 0, 0],
                    [0, 0, 1, 0, 0, 0], [0, 0, 0, 1, 0, 0], [0, 0, 0, 0, 1, 0]], dtype=float)

#: Hyper's truncated pseudo-inverse weighs points by 1 / s_5^2 (xi's fifth singular value):
#: beyond this ratio of the first to it, rounding in either path moves the answer by more
#: than 1e-11 (measured on random sets of 6 to 20 points), so the general path answers.
_HYPER_SPREAD = 1e3

_ROOT_WEIGHTS = np.sqrt(_BOOKSTEIN_WEIGHTS)
_ROOT2 = math.sqrt(2)

#: xi's scale in the frame's column order, and the pair products of it.
_XI_FRAME = XI_TO_COEFFS[_TO_DESIGN]
_XI_PAIRS = np.outer(XI_TO_COEFFS, XI_TO_COEFFS)

#: Indexes a 6 x 6 matrix of the frame's columns in the design order (and back).
_SWAP = np.ix_(_TO_DESIGN, _TO_DESIGN)

#: The derivatives of the frame's monomials (x, y, 1, x^2, xy, y^2) as maps of them:
#: d/dx gives (1, 0, 0, 2x, y, 0), d/dy gives (0, 1, 0, 0, x, 2y).
_D_DX = np.zeros((6, 6))
_D_DY = np.zeros((6, 6))
_D_DX[0, 2], _D_DX[3, 0], _D_DX[4, 1] = 1.0, 2.0, 1.0
_D_DY[1, 2], _D_DY[4, 0], _D_DY[5, 1] = 1.0, 1.0, 2.0

#: K (6 x 6) to the three maps whose products with r, dotted with r, give gx, gy and lev.
_DERIVATIVES = np.concatenate([_D_DX.T, _D_DY.T, np.eye(6)])

#: Weights of the cross sums in xi's basis (design order): xi's scales; 2 for the rows of
#: x^2 and y^2 (their U entries lack it); 0 for the row of 1 (it carries the leverages).
_CROSS_WEIGHTS = np.outer(XI_TO_COEFFS * [2.0, 1.0, 2.0, 1.0, 1.0, 0.0], XI_TO_COEFFS)


def raw_columns(framed) -> np.ndarray:
    """``R T``: a 6 x 6 matrix with the Gram matrix of the raw design matrix (columns
    x, y, 1, x^2, xy, y^2 of p = centroid + radius q)."""
    (cx, cy), r = framed.centroid, framed.radius
    T = np.array([[r, 0, 0, 2 * cx * r, cy * r, 0], [0, r, 0, 0, cx * r, 2 * cy * r],
                  [cx, cy, 1, cx * cx, cx * cy, cy * cy], [0, 0, 0, r * r, 0, 0],
                  [0, 0, 0, 0, r * r, 0], [0, 0, 0, 0, 0, r * r]])
    return framed.R @ T


def paton(G):
    """The last right singular vector of the design columns of G."""
    _, s, vt, info = dgesvd(G.take(_TO_DESIGN, axis=1))
    if info or not s[4] - s[5] > _GAP * s[0]:
        return None
    return vt[5].tolist()


def _least_squares(A):
    """x minimising ``||A[:, :5] x - A[:, 5]||`` by QR of the equilibrated columns, as
    :func:`.algebraic._least_squares_qr`; None near its rank test."""
    norms = np.sqrt(np.einsum("ij,ij->j", A, A))
    norms[5] = 1.0
    R = dgeqrf(A / norms)[0]
    diag = [abs(v) for v in R.diagonal()[:5].tolist()]
    if not min(diag) > _MARGIN * RANK_TOL * max(diag):
        return None
    x, info = dtrtrs(R[:5, :5], R[:5, 5])
    return None if info else (x / norms[:5]).tolist()


def rosin(G):
    """F = 1: least squares on the columns x^2 .. y with right-hand side -1."""
    x = _least_squares(G.take(_TO_DESIGN, axis=1))
    return None if x is None else [-v for v in x] + [1.0]


def gander(G):
    """A + C = 1: least squares in B .. F with A = 1 - C."""
    x = _least_squares(G.take(_TO_DESIGN, axis=1) @ _GANDER)
    if x is None:
        return None
    B, C, D, E, F = x
    return [1.0 - C, B, C, D, E, F]


def bookstein(G, triangular: bool):
    """A^2 + B^2/2 + C^2 = 1 on the reduced factor of G (its trailing 3 x 3 block)."""
    R = G if triangular else lean.upper_factor(G)
    _, s, vt, info = dgesvd(R[3:, 3:] / _ROOT_WEIGHTS)
    if info or not s[1] - s[2] > _GAP * s[0]:
        return None
    u = vt[2] / _ROOT_WEIGHTS
    linear, info = dtrtrs(R[:3, :3], R[:3, 3:] @ u)
    return None if info else [*u.tolist(), *(-linear).tolist()]


def statistical(framed, method: str):
    """Unit coefficients (in q) of taubin's or hyper's fit, as :func:`.statistical.fit_stack`."""
    n = framed.rows.shape[1]
    _, s, vt, info = dgesvd(framed.R.take(_TO_DESIGN, axis=1) * (XI_TO_COEFFS / math.sqrt(n)))
    if info:
        return None
    V, s = vt.T, np.maximum(s, _SV_FLOOR * s[0])
    R = framed.R
    mean = (R[:3, 2] @ R[:3]).take(_TO_DESIGN) / n     # mean (x^2, xy, y^2, x, y, 1): column 1 . D
    N = _v0(mean.tolist())
    if method == "hyper":
        if not s[4] * _HYPER_SPREAD > s[0]:
            return None
        first = np.outer(mean * XI_TO_COEFFS, _E)
        N += first + first.T - _hyper_second(framed.rows, V, s) / (n * n)
    return _pencil(V, s, N)


def _v0(m) -> np.ndarray:
    """``sum_a w_a V0[xi_a]`` (6 x 6) from the weighted moments ``m`` = sum_a w_a (x^2, xy, y^2,
    x, y, 1), written out (:func:`.statistical.v0_sum` for one set)."""
    sxx, sxy, syy, sx, sy, s1 = m
    r = _ROOT2
    return np.array([[4 * sxx, 2 * r * sxy, 0.0, 2 * r * sx, 0.0, 0.0],
                     [2 * r * sxy, 2 * (sxx + syy), 2 * r * sxy, 2 * sy, 2 * sx, 0.0],
                     [0.0, 2 * r * sxy, 4 * syy, 0.0, 2 * r * sy, 0.0],
                     [2 * r * sx, 2 * sy, 0.0, 2 * s1, 0.0, 0.0],
                     [0.0, 2 * sx, 2 * r * sy, 0.0, 2 * s1, 0.0],
                     [0.0] * 6])


def _pencil(V, s, N):
    """Unit coefficients of ``M theta = lambda N theta`` for the smallest |lambda|, as
    :func:`.statistical.solve_pencil` for one set (LAPACK's dsyevd, as ``np.linalg.eigh``)."""
    T = V / s
    K = T.T @ N @ T
    mu, w, info = dsyevd(K + K.T)
    if info:
        return None
    theta = T @ w[:, 5 if abs(mu[5]) >= abs(mu[0]) else 0]
    return (theta * (XI_TO_COEFFS / math.sqrt(theta @ theta))).tolist()


def _hyper_second(rows, V, s) -> np.ndarray:
    """HyperLS's second-order term ``sum lev V0[xi] + 2 S[sum V0[xi] M5^- xi xi^T]`` (see
    :func:`.statistical.hyper_matrix`) in one pass over the frame's rows.

    With K the truncated pseudo-inverse M5^- in the frame's monomials r, the leverage
    is ``r^T K r`` and the gradient products ``(dr/dx)^T K r``, ``(dr/dy)^T K r``; the
    cross sum is ``sum U r^T`` with U = gx dr/dx + gy dr/dy, whose third entry is
    always zero and carries the leverages instead (giving ``sum lev r``). Blocks of
    :data:`.lean.QR_BLOCK` points keep the products off threaded BLAS."""
    V5 = V[:, :5]
    Z = _DERIVATIVES @ ((V5 / (s[:5] * s[:5])) @ V5.T * _XI_PAIRS)[_SWAP]
    n = rows.shape[1]
    C = sum(_cross_sums(rows[:, lo:lo + lean.QR_BLOCK], Z) for lo in range(0, n, lean.QR_BLOCK))
    weighted = C[2].take(_TO_DESIGN)                       # sum lev (x^2, xy, y^2, x, y, 1)
    cross = C[_SWAP] * _CROSS_WEIGHTS
    return _v0(weighted.tolist()) + cross + cross.T


def _cross_sums(rows, Z) -> np.ndarray:
    """``sum U r^T`` over the points of ``rows`` (see :func:`_hyper_second`), U's entries
    for 2x gx and 2y gy without their factor 2."""
    U = np.empty_like(rows)
    np.einsum("kin,in->kn", (Z @ rows).reshape(3, 6, -1), rows, out=U[:3])     # gx, gy, lev
    gx, gy, x, y = U[0], U[1], rows[0], rows[1]
    np.multiply(x, gx, out=U[3])
    np.multiply(y, gx, out=U[4])
    U[4] += x * gy
    np.multiply(y, gy, out=U[5])
    return U @ rows.T


def _coefficients(framed, method: str, raw: bool):
    """(coefficients in p, unit coefficients in q) of the method's fit, or None."""
    if method == "fitzgibbon":
        ref = lean.direct_fit(framed, raw)
    elif method in ("taubin", "hyper"):
        ref = statistical(framed, method)
        raw = False
    elif raw:
        if not lean.raw_is_clear(framed, method):
            return None
        G = raw_columns(framed)
        a = bookstein(G, False) if method == "bookstein" else _SOLVERS[method](G)
        if a is None or not all(map(math.isfinite, a)):
            return None
        ref = lean.reference_coefficients(a, framed.centroid, framed.radius)
        norm = math.hypot(*ref)
        return a, [v / norm for v in ref]
    else:
        ref = bookstein(framed.R, True) if method == "bookstein" else _SOLVERS[method](framed.R)
    if ref is None:
        return None
    caller = lean.caller_coefficients(ref, framed.centroid, framed.radius, raw=raw)
    norm = math.hypot(*ref)
    return caller, [v / norm for v in ref]


_SOLVERS = {"paton": paton, "rosin": rosin, "gander": gander}

#: The methods :func:`lean_fit` solves.
LEAN_METHODS = ("paton", "rosin", "gander", "bookstein", "fitzgibbon", "taubin", "hyper")


def clear_kind(unit):
    """(kind, centre, F') of unit coefficients, the kind as
    :func:`~visionfit.geometry.conic_algebra.classify` decides it (its tests in its order,
    each with a margin), centre and F' (the value there) as it computes them; None when
    one of its tolerances is near."""
    A, B, C, D, E, F = unit
    quad = A * A + B * B / 2 + C * C
    disc = B * B - 4 * A * C
    if not abs(disc) > _MARGIN * PARABOLA_TOL * quad:
        return None
    den = 4 * A * C - B * B
    cx, cy = (B * E - 2 * C * D) / den, (B * D - 2 * A * E) / den
    f0 = F + (D * cx + E * cy) / 2
    if not abs(f0) / (math.sqrt(quad) * (1 + cx * cx + cy * cy)) > _MARGIN * DEGENERATE_TOL:
        return None
    if disc > 0:
        return "hyperbola", (cx, cy), f0
    return ("ellipse" if f0 * (A + C) < 0 else "degenerate"), (cx, cy), f0


def _ellipse(unit, center, f0, origin, radius):
    """The fitted ellipse's (center, semi_axes, angle) in the caller's frame, as
    ``Conic.to_ellipse`` gives them (:func:`~visionfit.geometry.conic_algebra._central_geometry`),
    or None if not finite."""
    A, B, C = unit[:3]                  # _principal_coefficients, for an ellipse (a1 c1 > 0)
    alpha = 0.5 * math.atan2(B, A - C)
    r, det2 = math.hypot(A - C, B), A * C - B * B / 4
    if A + C >= 0:
        a1 = (A + C + r) / 2
        c1 = det2 / a1
    else:
        c1 = (A + C - r) / 2
        a1 = det2 / c1
    ax1, ax2 = math.sqrt(-f0 / a1), math.sqrt(-f0 / c1)
    (a, b), angle = ((ax1, ax2), wrap_angle(alpha)) if ax1 >= ax2 else ((ax2, ax1), wrap_angle(alpha + math.pi / 2))
    cx, cy, a, b = origin[0] + radius * center[0], origin[1] + radius * center[1], a * radius, b * radius
    if not (math.isfinite(cx) and math.isfinite(cy) and math.isfinite(a) and b > 0):
        return None
    return (cx, cy), (a, b), angle


def lean_fit(points, framed, method: str, normalize: bool):
    """The result of ``fit(points, method, normalize=normalize)`` from the points' clear
    frame, or None when the general path must answer.

    Examples
    --------
    >>> import numpy as np
    >>> from visionfit.fitting import lean
    >>> t = np.linspace(0, 6, 20)
    >>> pts = np.column_stack([30 + 5 * np.cos(t), 20 + 2 * np.sin(t)]) + 0.01 * np.cos(5 * t)[:, None]
    >>> r = lean_fit(pts, lean.clear_frame(pts), "bookstein", False)
    >>> r.kind, [round(v, 2) for v in r.ellipse.center]
    ('ellipse', [30.0, 20.0])
    """
    normalized = normalize or method in ("taubin", "hyper")
    found = _coefficients(framed, method, raw=not normalized)
    if found is None:
        return None
    caller, unit = found
    classified = clear_kind(unit)
    if classified is None:
        return None
    kind, center, f0 = classified
    if kind == "ellipse":
        ellipse = _ellipse(unit, center, f0, framed.centroid, framed.radius)
        if ellipse is None:
            return None
    elif method == "fitzgibbon":
        return None
    else:
        ellipse = None
    if not all(map(math.isfinite, caller)):
        return None
    return LazyFitResult._closed_form(method, (caller, framed.centroid, framed.radius, unit), kind, ellipse,
                                      points, normalized)
