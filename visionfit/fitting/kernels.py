"""Products over many points that never start multi-threaded BLAS.

numpy hands ``@`` to OpenBLAS, which splits a product over threads once it is
large enough (a dot product of more than 10,000 entries, a 6 x 6 Gram matrix
over more than about 7,000 points). On a machine whose cores are busy those
threads wait for each other and a fit gets several times slower than with one
thread (measured by ``scripts/bench_fit.py``: a geometric fit on 100,000
points). These kernels give the same numbers in one thread: dot products and
vector-matrix products by ``einsum`` (numpy's own loops), Gram matrices by
BLAS on column blocks small enough to stay single-threaded, the R factor of a
tall matrix by LAPACK on row blocks (:func:`tall_qr_r`). Below those sizes
they are numpy's own ``@`` and QR (OpenBLAS runs them in one thread), so small
fits give exactly the numbers they always gave. :func:`total` and
:func:`difference` are two fused products written into a given array.
"""

from __future__ import annotations

import numpy as np

#: Columns per block of :func:`gram`: 6 x 6 x 4096 stays under OpenBLAS's threading threshold.
GRAM_BLOCK = 4096

#: OpenBLAS threads a dot product above this many entries.
DOT_THREADED = 10_000

#: OpenBLAS threads a matrix-vector product from this many matrix entries on.
GEMV_THREADED = 9_216


def gram(A: np.ndarray) -> np.ndarray:
    """``A @ A.T`` for a wide (m, N) array, summed over blocks of columns.

    Examples
    --------
    >>> import numpy as np
    >>> A = np.arange(12.0).reshape(2, 6)
    >>> bool(np.allclose(gram(A), A @ A.T))
    True
    """
    n = A.shape[1]
    if n <= GRAM_BLOCK:
        return A @ A.T
    G = np.zeros((A.shape[0], A.shape[0]))
    for lo in range(0, n, GRAM_BLOCK):
        block = A[:, lo:lo + GRAM_BLOCK]
        G += block @ block.T
    return G


def dot(u: np.ndarray, v: np.ndarray) -> float:
    """``u @ v`` of two 1-D arrays, as a float.

    Examples
    --------
    >>> import numpy as np
    >>> dot(np.array([1.0, 2.0]), np.array([3.0, 4.0]))
    11.0
    """
    if len(u) <= DOT_THREADED:
        return float(u @ v)
    return float(np.einsum("i,i->", u, v))


def combine(d: np.ndarray, M: np.ndarray) -> np.ndarray:
    """``d @ M``: the rows of M (k, N) weighted by d (k,) and summed.

    Examples
    --------
    >>> import numpy as np
    >>> combine(np.array([1.0, 2.0]), np.array([[1.0, 0.0], [0.0, 1.0]])).tolist()
    [1.0, 2.0]
    """
    if M.size < GEMV_THREADED:
        return d @ M
    return np.einsum("i,ij->j", d, M)


#: Rows per block of :func:`tall_qr_r` (small enough for single-threaded BLAS inside LAPACK).
QR_CHUNK = 1 << 10


def tall_qr_r(A: np.ndarray) -> np.ndarray:
    """R of ``A = QR`` for a tall, narrow A: Householder QR of row blocks, then
    of their stacked R factors (same R up to row signs; cache-sized blocks, all
    full blocks in one call of LAPACK's stacked QR).

    Examples
    --------
    >>> import numpy as np
    >>> A = np.random.default_rng(0).normal(size=(5000, 3))
    >>> R = tall_qr_r(A)
    >>> bool(np.allclose(R.T @ R, A.T @ A))
    True
    """
    n = len(A)
    if n <= 2 * QR_CHUNK:
        return np.linalg.qr(A, mode="r")
    whole = n - n % QR_CHUNK
    parts = np.linalg.qr(A[:whole].reshape(-1, QR_CHUNK, A.shape[1]), mode="r").reshape(-1, A.shape[1])
    if whole < n:
        parts = np.vstack([parts, np.linalg.qr(A[whole:], mode="r")])
    return np.linalg.qr(parts, mode="r")


def total(x, u, y, v, out, w):
    """``x * u + y * v`` into out, rounded the same (w: work of out's shape)."""
    np.multiply(x, u, out=out)
    np.multiply(y, v, out=w)
    out += w


def difference(x, u, y, v, out, w):
    """``x * u - y * v`` into out, rounded the same (w: work of out's shape)."""
    np.multiply(x, u, out=out)
    np.multiply(y, v, out=w)
    out -= w


#: OpenBLAS threads a matrix product of m x k by k x n above this many m * n * k.
GEMM_THREADED = 4 * 65_536


def rows_times(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """``A @ B`` for a tall (m, k) A and a small (k, n) B, by blocks of A's rows small
    enough for OpenBLAS to keep each product in one thread (by ``einsum`` when even one
    row is too many).

    Examples
    --------
    >>> import numpy as np
    >>> A, B = np.arange(6.0).reshape(3, 2), np.array([[1.0, 0.0, 2.0], [0.0, 1.0, 0.0]])
    >>> rows_times(A, B).tolist()
    [[0.0, 1.0, 0.0], [2.0, 3.0, 4.0], [4.0, 5.0, 8.0]]
    """
    per_row = A.shape[1] * B.shape[1]
    if per_row > GEMM_THREADED:                 # even one row would be threaded: numpy's own loop
        return np.einsum("ik,kj->ij", A, B)
    rows = GEMM_THREADED // per_row
    if len(A) <= rows:
        return A @ B
    out = np.empty((len(A), B.shape[1]))
    for lo in range(0, len(A), rows):
        np.matmul(A[lo:lo + rows], B, out=out[lo:lo + rows])
    return out
