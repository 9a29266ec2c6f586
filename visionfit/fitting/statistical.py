"""Statistically motivated algebraic fits: Taubin and HyperLS.

Both solve a generalised eigenproblem ``M theta = lambda N theta`` in Kanatani's
notation (K. Kanatani, Y. Sugaya, Y. Kanazawa, *Ellipse Fitting for Computer
Vision*, Morgan & Claypool 2016, chapter 2): each point gives a vector xi of
its monomials, ``M = (1/n) sum xi xi^T`` and
``V0[xi] = (d xi/dx)(d xi/dx)^T + (d xi/dy)(d xi/dy)^T`` is the normalised
first-order covariance of xi under isotropic noise. The conic is
``(xi, theta) = 0``.

Kanatani writes ``xi = (x^2, 2xy, y^2, 2 f0 x, 2 f0 y, f0^2)``; here
``xi = (x^2, sqrt2 xy, y^2, sqrt2 x, sqrt2 y, 1)`` (f0 = 1 after normalising),
the basis in which a rotation of the plane acts orthogonally on xi. Taubin's
fit does not depend on the basis; HyperLS does, through the truncated
pseudo-inverse below, and in this basis it is exactly invariant under
rotation (in Kanatani's only to leading order). The coefficients are
``a = (th1, sqrt2 th2, th3, sqrt2 th4, sqrt2 th5, th6)``.

- **Taubin** (G. Taubin, IEEE PAMI 13(11), 1991): ``N = (1/n) sum V0[xi]``,
  the gradient-weighted normalisation. Invariant under similarities, not
  guaranteed to give an ellipse.
- **HyperLS** (K. Kanatani and P. Rangarajan, "Hyper least squares fitting of
  circles and ellipses", Computational Statistics & Data Analysis 55(6),
  2197-2208, 2011): ``N`` adds the terms that cancel the second-order bias::

      N = (1/n) sum (V0[xi_a] + 2 S[xi_a e^T])
          - (1/n^2) sum ((xi_a, M5^- xi_a) V0[xi_a] + 2 S[V0[xi_a] M5^- xi_a xi_a^T])

  with ``e = (1, 0, 1, 0, 0, 0)`` (the expectation of the second-order noise
  term of xi, divided by sigma^2), ``S[A] = (A + A^T)/2`` and ``M5^-`` the
  rank-5 truncated pseudo-inverse of M. N is not definite; theta is the
  eigenvector for the smallest ``|lambda|``.

Numerics: the points are always centred and scaled to unit RMS radius first
(f0 = 1 there; both fits are similarity invariant, so only rounding changes).
M is never formed: with the triangular factor ``R`` of the stacked xi and its
SVD ``R / sqrt(n) = U S V^T``, the pencil becomes the symmetric 6x6 problem
``S^-1 V^T N V S^-1 w = mu w`` (mu = 1/lambda), theta = V S^-1 w for the
largest ``|mu|``; ``M5^-`` is ``V5 S5^-2 V5^T`` from the same SVD.

Everything here works on stacks of padded point sets (shape (K, n, 2) with a
(K, n) mask of real points) so that :func:`visionfit.fit_many` runs thousands
of fits at once; a single fit is a stack of one.
"""

from __future__ import annotations

import math

import numpy as np

from .kernels import rows_times

#: theta (the xi basis above) to the coefficients (A, B, C, D, E, F).
XI_TO_COEFFS = np.array([1.0, math.sqrt(2), 1.0, math.sqrt(2), math.sqrt(2), 1.0])

_E = np.array([1.0, 0.0, 1.0, 0.0, 0.0, 0.0])

#: Singular values of the xi matrix below this fraction of the largest are clipped
#: (exact, noise-free points make the smallest one vanish).
_SV_FLOOR = 1e-14


def xi_vectors(q: np.ndarray, mask: np.ndarray):
    """xi and its derivatives d xi/dx, d xi/dy, each (K, n, 6), zero on padding."""
    x, y = q[..., 0], q[..., 1]
    m = mask.astype(float)
    one, zero = m, np.zeros_like(x)
    r = math.sqrt(2)
    xi = np.stack([x * x, r * x * y, y * y, r * x, r * y, one], axis=-1) * m[..., None]
    dx = np.stack([2 * x, r * y, zero, r * one, zero, zero], axis=-1) * m[..., None]
    dy = np.stack([zero, r * x, 2 * y, zero, r * one, zero], axis=-1) * m[..., None]
    return xi, dx, dy


def _sym(A):
    return (A + np.swapaxes(A, -1, -2)) / 2


def _gram(A, B=None, weights=None):
    """Stacked ``sum_a w_a A_a B_a^T`` for (K, n, 6) arrays."""
    B = A if B is None else B
    if weights is not None:
        A = A * weights[..., None]
    return np.swapaxes(A, -1, -2) @ B


def taubin_matrix(dx, dy, counts):
    """``N = (1/n) sum V0[xi]``."""
    return (_gram(dx) + _gram(dy)) / counts[:, None, None]


def hyper_matrix(xi, dx, dy, counts, V, s):
    """HyperLS's N (see the module docstring), from the SVD ``R/sqrt(n) = U diag(s) V^T``."""
    n = counts[:, None, None]
    V5 = V[:, :, :5]
    M5 = (V5 / s[:, None, :5] ** 2) @ np.swapaxes(V5, -1, -2)
    m = xi @ M5                                   # rows M5^- xi_a (M5 symmetric)
    lev = np.sum(m * xi, axis=-1)                 # (xi_a, M5^- xi_a)
    first = _gram(dx) + _gram(dy) + 2 * _sym(np.sum(xi, axis=1)[:, :, None] * _E[None, None, :])
    # V0[xi] M5^- xi xi^T = dx (dx . m) xi^T + dy (dy . m) xi^T
    cross = _gram(dx, xi, np.sum(dx * m, axis=-1)) + _gram(dy, xi, np.sum(dy * m, axis=-1))
    second = _gram(dx, weights=lev) + _gram(dy, weights=lev) + 2 * _sym(cross)
    return first / n - second / n**2


def xi_svd(xi, counts):
    """``V`` and ``s`` of ``R / sqrt(n) = U diag(s) V^T``, R the QR factor of the stacked xi.

    Householder QR then a 6x6 SVD: M = V diag(s^2) V^T is never formed. The
    singular values are floored at a tiny fraction of the largest, so exact
    (noise-free) points keep a finite, dominant direction.
    """
    R = np.linalg.qr(xi, mode="r")
    _, s, Vt = np.linalg.svd(R / np.sqrt(counts)[:, None, None])
    return np.swapaxes(Vt, -1, -2), np.maximum(s, _SV_FLOOR * s[:, :1])


def solve_pencil(V, s, N):
    """Unit theta (K, 6) of ``M theta = lambda N theta`` for the smallest |lambda|."""
    T = V / s[:, None, :]                          # V S^-1
    K = _sym(np.swapaxes(T, -1, -2) @ N @ T)
    mu, w = np.linalg.eigh(K)
    pick = np.where(np.abs(mu[:, -1]) >= np.abs(mu[:, 0]), 5, 0)
    w = np.take_along_axis(w, pick[:, None, None], axis=2)[..., 0]
    theta = np.einsum("kij,kj->ki", T, w)
    return theta / np.linalg.norm(theta, axis=1, keepdims=True)


def fit_stack(q, mask, method: str) -> np.ndarray:
    """Coefficients (K, 6) of the "taubin" or "hyper" fit to each padded, normalised set."""
    counts = mask.sum(axis=1).astype(float)
    xi, dx, dy = xi_vectors(q, mask)
    V, s = xi_svd(xi, counts)
    if method == "taubin":
        N = taubin_matrix(dx, dy, counts)
    else:
        N = hyper_matrix(xi, dx, dy, counts, V, s)
    return solve_pencil(V, s, N) * XI_TO_COEFFS


def _single(q: np.ndarray):
    """One set as a stack of one, padded to six rows so its QR factor is square."""
    n = len(q)
    width = max(n, 6)
    stack = np.zeros((1, width, 2))
    stack[0, :n] = q
    mask = np.zeros((1, width), bool)
    mask[0, :n] = True
    return stack, mask


def fit_taubin(q: np.ndarray) -> np.ndarray:
    """Taubin's fit to one normalised (N, 2) point set; coefficients in q's frame.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0, 2 * np.pi, 12, endpoint=False)
    >>> a = fit_taubin(np.column_stack([2 * np.cos(t), np.sin(t)]))
    >>> np.round(a / a[0], 6) + 0.0
    array([ 1.,  0.,  4.,  0.,  0., -4.])
    """
    return fit_stack(*_single(q), "taubin")[0]


def fit_hyper(q: np.ndarray) -> np.ndarray:
    """HyperLS (Kanatani and Rangarajan 2011) on one normalised point set.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0, 2 * np.pi, 12, endpoint=False)
    >>> a = fit_hyper(np.column_stack([2 * np.cos(t), np.sin(t)]))
    >>> np.round(a / a[0], 6) + 0.0
    array([ 1.,  0.,  4.,  0.,  0., -4.])
    """
    return fit_stack(*_single(q), "hyper")[0]


#: The fits here, by name; each takes points already centred and scaled to unit RMS radius.
STATISTICAL_FITTERS = {"taubin": fit_taubin, "hyper": fit_hyper}


def v0_sum(mom: np.ndarray) -> np.ndarray:
    """``sum_a w_a V0[xi_a]`` (K, 6, 6) from the weighted moments
    ``mom = sum_a w_a (x^2, xy, y^2, x, y, 1)`` (K, 6)."""
    r = math.sqrt(2)
    sxx, sxy, syy, sx, sy, s1 = mom.T
    N = np.zeros(mom.shape[:1] + (6, 6))
    for (i, j), value in (((0, 0), 4 * sxx), ((0, 1), 2 * r * sxy), ((0, 3), 2 * r * sx),
                          ((1, 1), 2 * (sxx + syy)), ((1, 2), 2 * r * sxy), ((1, 3), 2 * sy),
                          ((1, 4), 2 * sx), ((2, 2), 4 * syy), ((2, 4), 2 * r * sy),
                          ((3, 3), 2 * s1), ((4, 4), 2 * s1)):
        N[:, i, j] = N[:, j, i] = value
    return N


#: xi's entries divided by these are the monomials (x^2, xy, y^2, x, y, 1).
#: Squarings of a 6x6 matrix in :func:`dominant_eigenvector`: a first try with few
#: (A^2 becomes A^16 over its trace), then, for the sets that did not converge, with many
#: (A^64).
_SQUARINGS = (3, 5)

#: A dominant eigenvector is accepted when ``||A v - mu v|| <= _EIG_TOL |mu|``.
_EIG_TOL = 1e-13


def dominant_eigenvector(A: np.ndarray):
    """Unit eigenvectors (K, 6) for the largest |eigenvalue| of symmetric (K, 6, 6) A,
    those eigenvalues, and flags where they converged.

    Repeated squaring (each a stacked 6x6 product, far cheaper than a stacked
    ``eigh``), a residual check and a power step, tried with few squarings first
    and with more for the sets that did not converge; a set whose two largest
    |eigenvalues| are too close to separate this way is flagged.

    Examples
    --------
    >>> import numpy as np
    >>> v, mu, ok = dominant_eigenvector(np.diag([1.0, -3.0, 2.0, 0.5, 0.1, 0.0])[None])
    >>> np.abs(v).round(12) + 0.0, mu, ok
    (array([[0., 1., 0., 0., 0., 0.]]), array([-3.]), array([ True]))
    """
    return _few_then_many(_squared_power, A)


def _few_then_many(squared, A):
    """``squared(A, few)``, redone with more squarings (:data:`_SQUARINGS`) for the sets it
    flags as not converged; ``squared`` returns arrays indexed by set, the flags last."""
    few, many = _SQUARINGS
    out = squared(A, few)
    redo = np.nonzero(~out[-1])[0]
    if len(redo):
        for part, again in zip(out, squared(A[redo], many)):
            part[redo] = again
    return out


def _normalised_power(A, squarings):
    """``(A^2 / tr(A^2))`` squared ``squarings`` times (one stacked 6x6 product each), and a
    spare array of its shape for one more product."""
    P = A @ A
    P *= (1.0 / np.einsum("kii->k", P))[:, None, None]       # products, not quotients: faster
    spare = np.empty_like(P)
    for _ in range(squarings):
        np.matmul(P, P, out=spare)
        P, spare = spare, P
    return P, spare


def _squared_power(A, squarings):
    """:func:`dominant_eigenvector` with a given number of squarings of ``A^2 / tr(A^2)``
    (its eigenvalues are at most 1, so the powers cannot overflow): the power's largest
    column, checked against A, then one power step of it."""
    P, _ = _normalised_power(A, squarings)
    v = P[np.arange(len(P)), :, np.argmax(np.einsum("kii->ki", P), axis=1)]
    v *= (1.0 / np.sqrt(np.einsum("ki,ki->k", v, v)))[:, None]
    Av = np.einsum("kij,kj->ki", A, v)
    mu = np.einsum("ki,ki->k", Av, v)
    step = Av * (1.0 / mu)[:, None]              # A v / mu: the power step, v's orientation kept
    Av -= mu[:, None] * v
    ok = np.einsum("ki,ki->k", Av, Av) <= (_EIG_TOL * mu) ** 2
    step *= (1.0 / np.sqrt(np.einsum("ki,ki->k", step, step)))[:, None]
    return step, mu, ok


#: A power of :func:`dominant_power` is taken as rank one when its squared Frobenius norm
#: falls short of its squared trace by at most this fraction (twice the weight left in the
#: other eigenvectors; the error of a vector read from it is about as large).
_RANK_ONE_TOL = 1e-13

#: The same test read one squaring short, on the power whose square is returned (free:
#: the square's trace is that power's ``tr(P^2)``). Near rank one, with the other
#: eigenvalues r_i of P / tr(P), the defect is about 2 sum r_i, and the square's about
#: 2 sum r_i^2 <= (2 sum r_i)^2 / 2: a defect of at most sqrt(2 * :data:`_RANK_ONE_TOL`)
#: one squaring short leaves at most :data:`_RANK_ONE_TOL` in the returned power.
_SHORT_RANK_ONE_TOL = math.sqrt(2 * _RANK_ONE_TOL)


def dominant_power(A: np.ndarray):
    """(P, trace, ok): ``P = trace v v^T`` (K, 6, 6), for the unit eigenvector v of the
    largest |eigenvalue| of each symmetric 6x6 matrix of ``A``, and flags where it is (for
    A similar to a symmetric S, ``A = X S X^-1``, P is ``X P_S X^-1``, of rank one too).

    P is ``(A^2 / tr A^2)`` to a power of two (each squaring one stacked 6x6 product; few
    first, more for the sets where few do not do, as :func:`dominant_eigenvector`): it is
    ``trace v v^T`` up to the weight of the other eigenvectors, which the flags bound by
    :data:`_RANK_ONE_TOL` (P's eigenvalues are not negative: only at rank one is
    ``tr(P^2)``, the squared Frobenius norm when P is symmetric, equal to ``tr(P)^2``).
    Sets whose two largest |eigenvalues| are too close are flagged.

    Examples
    --------
    >>> import numpy as np
    >>> P, trace, ok = dominant_power(np.diag([1.0, -3.0, 0.5, 0.2, 0.1, 0.0])[None])
    >>> (P[0] / trace[0]).round(12).diagonal() + 0.0, ok
    (array([0., 1., 0., 0., 0., 0.]), array([ True]))
    """
    return _few_then_many(_squared_trace, A)


def _squared_trace(A, squarings):
    """:func:`dominant_power` with a given number (at least one) of squarings."""
    P, spare = _normalised_power(A, squarings - 1)
    before = np.einsum("kii->k", P)
    P = np.matmul(P, P, out=spare)
    trace = np.einsum("kii->k", P)            # tr(P^2) of the power one squaring short
    square = before * before
    return P, trace, square - trace <= _SHORT_RANK_ONE_TOL * square


# --- HyperLS from the moments of each set --------------------------------------------------

def monomial_index(p: int, q: int) -> int:
    """Where ``x^p y^q`` is in the monomials ordered by degree, then by the power of y:
    1, x, y, x^2, xy, y^2, x^3, ... (the order of :func:`~visionfit.fitting.many.moments.centred_moments`' rows).

    Examples
    --------
    >>> monomial_index(0, 0), monomial_index(0, 1), monomial_index(1, 2)
    (0, 2, 8)
    """
    d = p + q
    return d * (d + 1) // 2 + q


#: xi's entries as monomials x^p y^q: (p, q) of x^2, xy, y^2, x, y, 1.
_XI_POWERS = ((2, 0), (1, 1), (0, 2), (1, 0), (0, 1), (0, 0))


def _tables():
    """The constant index tables of :func:`_leverage_polynomials`, :func:`_leverage_sums`
    and :func:`moment_matrix`."""
    cubic = [(d - b, b) for d in range(4) for b in range(d + 1)]
    times = {s: [monomial_index(p + dp, q + dq) for p, q in cubic] for s, (dp, dq) in (("x", (1, 0)), ("y", (0, 1)))}
    xi = {s: [monomial_index(p + dp, q + dq) for p, q in _XI_POWERS]
          for s, (dp, dq) in (("1", (0, 0)), ("x", (1, 0)), ("y", (0, 1)))}
    quartic = [(d - b, b) for d in range(5) for b in range(d + 1)]
    # entry (alpha, s) of H: the moment of monomial alpha times xi_s's monomial
    H = np.array([[monomial_index(p + ps, q + qs) for ps, qs in _XI_POWERS] for p, q in quartic])
    # the leverage's coefficient of each quartic monomial: the sum of up to three entries
    # (r <= s) of the symmetric (6, 6) M5^- (scaled), doubled off the diagonal; 36 is a zero
    lev_index, lev_weight = np.full((3, 15), 36), np.zeros((3, 15))
    filled = [0] * 15
    for r, (pr, qr) in enumerate(_XI_POWERS):
        for s, (ps, qs) in enumerate(_XI_POWERS[r:], start=r):
            t = monomial_index(pr + ps, qr + qs)
            lev_index[filled[t], t], lev_weight[filled[t], t] = 6 * r + s, 1.0 if r == s else 2.0
            filled[t] += 1
    M = np.array([[monomial_index(pr + ps, qr + qs) for ps, qs in _XI_POWERS] for pr, qr in _XI_POWERS])
    return times, xi, H, (lev_index, lev_weight), M


_TIMES, _XI_TIMES, _H_INDEX, _LEV_TERMS, _M_INDEX = _tables()


def moment_matrix(mom: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """``M = (1/n) sum xi xi^T`` (K, 6, 6) from the sets' sums of monomials up to degree 4
    ``mom`` (K, 15 or more; column :func:`monomial_index`).

    Examples
    --------
    >>> import numpy as np
    >>> x, y = np.array([[1.0, -1.0, 0.0, 0.0], [0.0, 0.0, 2.0, -2.0]])
    >>> mom = np.array([np.sum(x ** (d - b) * y**b) for d in range(5) for b in range(d + 1)])
    >>> M = moment_matrix(mom[None], np.array([4.0]))[0]
    >>> float(M[5, 5]), float(M[0, 0]), float(M[2, 2])      # mean of 1, of x^4, of y^4
    (1.0, 0.5, 8.0)
    """
    scale = np.outer(XI_TO_COEFFS, XI_TO_COEFFS)
    return mom[:, _M_INDEX] * (scale / counts[:, None, None])


def _leverage_polynomials(M5: np.ndarray) -> np.ndarray:
    """(K, 6, 15): the coefficients, over the quartic monomials, of the per-point rows
    ``u = dx gx + dy gy`` (rows 0-4) and of the leverage ``lev = xi . m`` (row 5), with
    ``m = M5^- xi``, ``gx = dx . m`` and ``gy = dy . m`` (see :func:`_leverage_sums`)."""
    K, r = len(M5), math.sqrt(2)
    Mc = M5 * XI_TO_COEFFS                       # m_r = sum_s Mc[r, s] x^p_s y^q_s
    g = np.zeros((K, 2, 10))                     # gx, gy
    g[:, :, _XI_TIMES["x"]] = Mc[:, :2] * np.array([[2.0], [r]])
    g[:, :, _XI_TIMES["y"]] += Mc[:, 1:3] * np.array([[r], [2.0]])
    g[:, :, _XI_TIMES["1"]] += Mc[:, 3:5] * r
    u = np.zeros((K, 6, 15))
    u[:, 0:2, _TIMES["x"]] = g * np.array([[2.0], [r]])     # 2x gx; the x gy of u1
    u[:, 1:3, _TIMES["y"]] += g * np.array([[r], [2.0]])    # the y gx of u1; 2y gy
    u[:, 3:5, :10] = r * g
    index, weight = _LEV_TERMS
    mcc = np.concatenate([(Mc * XI_TO_COEFFS[:, None]).reshape(K, 36), np.zeros((K, 1))], axis=1)
    u[:, 5] = mcc[:, index[0]] * weight[0] + mcc[:, index[1]] * weight[1] + mcc[:, index[2]] * weight[2]
    return u


#: :func:`_leverage_polynomials` as the linear map it is, from M5^-'s 36 entries to the
#: 90 coefficients: a (36, 90) matrix.
_LEVERAGE_MAP = _leverage_polynomials(np.eye(36).reshape(36, 6, 6)).reshape(36, 90)

#: The upper entries (i <= j) of a symmetric 6x6 matrix: rows, columns, flat positions.
_UPPER_I, _UPPER_J = np.triu_indices(6)
_UPPER = 6 * _UPPER_I + _UPPER_J

#: :data:`_LEVERAGE_MAP` for a symmetric M5^- given by its 21 upper entries (a (21, 90)
#: matrix: the rows of (i, j) and (j, i) added).
_LEVERAGE_UPPER = _LEVERAGE_MAP[_UPPER] + np.where((_UPPER_I != _UPPER_J)[:, None],
                                                   _LEVERAGE_MAP[6 * _UPPER_J + _UPPER_I], 0.0)


def _leverage_sums(mom: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """(K, 6, 6): the sums over the points of the rows ``u = dx gx + dy gy`` (rows 0-4)
    and of the leverage (row 5) times xi's monomials (columns: x^2, xy, y^2, x, y, 1), from
    the sets' sums of monomials up to degree 6 ``mom`` (K, 28) and the upper entries
    ``upper`` (K, 21) of the symmetric ``M5^-``. Times :data:`XI_TO_COEFFS`, row 5 is
    ``sum_a lev_a xi_a`` and rows 0-4 are ``sum_a V0[xi_a] M5^- xi_a xi_a^T`` (whose row 5 is 0).

    Every per-point quantity is a polynomial in (x, y) whose coefficients are linear in
    ``M5^-`` (:func:`_leverage_polynomials`, applied as :data:`_LEVERAGE_UPPER`): with
    ``m = M5^- xi``, ``gx = dx . m`` and ``gy = dy . m`` (degree 3), the rows
    ``u = dx gx + dy gy`` (degree 4) and the leverage ``lev = xi . m`` (degree 4).
    Their sums against xi are those coefficients times moments of degree up to 6 (H).
    """
    K = len(mom)
    return rows_times(upper, _LEVERAGE_UPPER).reshape(K, 6, 15) @ mom[:, _H_INDEX]


def _hyper_n(mean: np.ndarray, lev: np.ndarray) -> np.ndarray:
    """HyperLS's N (K, 6, 6) from ``mean = mom_xi / n`` (K, 6; the sums of xi's monomials
    over n) and ``lev`` = :func:`_leverage_sums` / n^2 (K, 6, 6): with ``mean_xi = (1/n) sum xi``,
    ``N = (1/n) sum V0 - (1/n^2) sum lev V0 + B + B^T``, ``B = mean_xi e^T - cross / n^2``."""
    B = lev * -XI_TO_COEFFS
    B[:, 5] = 0.0
    for column in np.nonzero(_E)[0]:
        B[:, :, column] += mean * XI_TO_COEFFS
    return v0_sum(mean - lev[:, 5]) + B + np.swapaxes(B, 1, 2)


#: :func:`_hyper_n` as the linear map it is, from (mean (6), lev (36)) to N's 36 entries.
_N_MAP = np.concatenate([_hyper_n(np.eye(6), np.zeros((6, 6, 6))).reshape(6, 36),
                         _hyper_n(np.zeros((36, 6)), np.eye(36).reshape(36, 6, 6)).reshape(36, 36)])


def hyper_from_moments(mom: np.ndarray, counts: np.ndarray, Minv: np.ndarray):
    """HyperLS coefficients (K, 6) of normalised sets from the sums of their monomials,
    and flags where the fast eigen-solves converged.

    ``mom`` (K, 28) holds each set's sums of the monomials of its normalised points up
    to degree 6 (column :func:`monomial_index`), ``Minv`` (K, 6, 6) the inverse of
    ``M = (1/n) sum xi xi^T`` (the caller makes it from its factors). The batched form
    of :func:`fit_stack`'s "hyper": ``M5^- = M^-1 - v v^T / e`` with (v, e) M's smallest
    eigenpair found as the dominant one of ``M^-1`` (v v^T from :func:`dominant_power`,
    ``1 / e = v^T M^-1 v``); N's terms, leverages included, are polynomial sums read
    from the moments (:func:`_leverage_sums`) and put together by one linear map
    (:data:`_N_MAP`); theta is the dominant eigenvector of ``M^-1 N`` (similar to the
    symmetric ``W^T N W`` for any W with ``M^-1 = W W^T``; the longest column of its
    :func:`dominant_power`).
    The answers are the single fit's up to the rounding of forming the moments.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0, 5, 30)
    >>> q = np.column_stack([1.3 * np.cos(t), 0.6 * np.sin(t)]) + 0.01 * np.cos(7 * t)[:, None]
    >>> q = q - q.mean(axis=0)
    >>> x, y = q.T
    >>> mom = np.array([[np.sum(x**(d - b) * y**b) for d in range(7) for b in range(d + 1)]])
    >>> counts = np.array([30.0])
    >>> coeffs, ok = hyper_from_moments(mom, counts, np.linalg.inv(moment_matrix(mom, counts)))
    >>> single = fit_hyper(q)
    >>> bool(ok[0]), bool(np.allclose(coeffs[0] * np.sign(coeffs[0, 0]), single * np.sign(single[0])))
    (True, True)
    """
    K = len(mom)
    P, trace, ok = dominant_power(Minv)                 # P / trace = v v^T
    # M5^- = M^-1 - v v^T / e, with 1 / e = v^T M^-1 v = <M^-1, P> / trace
    upper = P.reshape(K, 36)[:, _UPPER]
    upper *= (-np.einsum("kij,kij->k", Minv, P) / (trace * trace))[:, None]
    upper += Minv.reshape(K, 36)[:, _UPPER]
    inverse = 1.0 / counts
    features = np.empty((K, 42))
    np.multiply(mom[:, _XI_TIMES["1"]], inverse[:, None], out=features[:, :6])
    np.multiply(_leverage_sums(mom, upper).reshape(K, 36), (inverse * inverse)[:, None], out=features[:, 6:])
    N = rows_times(features, _N_MAP).reshape(K, 6, 6)
    # M^-1 N = W (W^T N W) W^-1: its power is trace theta phi^T, theta (W times the pencil's
    # vector) in every column; the one of largest norm is read
    P, _, solved = dominant_power(Minv @ N)
    length = np.einsum("kij,kij->kj", P, P)
    pick = np.argmax(length, axis=1)
    theta = P[np.arange(K), :, pick]
    theta *= XI_TO_COEFFS / np.sqrt(length[np.arange(K), pick])[:, None]
    return theta, ok & solved
