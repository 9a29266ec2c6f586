"""Small array helpers for the batched hot paths.

``np.unique`` costs tens of microseconds even on a handful of integers (and a
stable argsort with ``return_index``); :func:`unique_sorted` and
:func:`first_occurrences` do the same jobs with one plain sort (:func:`first_of_runs` marks where
a sorted array's values change). Many sets of
points, samples or vertices are kept one after another in flat arrays;
:func:`segment_starts` and :func:`positions_in_segments` index them, and
:func:`split_by_sizes` cuts them apart. Image-sized work
done a few rows at a time takes its rows from :func:`row_blocks`.
"""

from __future__ import annotations

import math

import numpy as np


def unique_sorted(values: np.ndarray) -> np.ndarray:
    """The distinct values in increasing order (``np.unique`` of an integer array).

    Examples
    --------
    >>> unique_sorted(np.array([3, 1, 3, 2, 1])).tolist()
    [1, 2, 3]
    """
    s = np.sort(values)
    if s.size < 2:
        return s
    return s[first_of_runs(s)]


def first_of_runs(values: np.ndarray) -> np.ndarray:
    """Where a 1-D array's values differ from the one before (the first always).

    Examples
    --------
    >>> first_of_runs(np.array([4, 4, 1, 1, 1, 4])).tolist()
    [True, False, True, False, False, True]
    """
    keep = np.empty(values.size, dtype=bool)
    keep[:1] = True
    np.not_equal(values[1:], values[:-1], out=keep[1:])
    return keep


def split_by_sizes(flat: np.ndarray, sizes) -> list[np.ndarray]:
    """``np.split(flat, np.cumsum(sizes)[:-1])`` for ``sizes`` that add up to ``len(flat)``:
    consecutive views of ``flat``, one per size (none for no sizes), without ``np.split``'s overhead.

    Examples
    --------
    >>> [part.tolist() for part in split_by_sizes(np.arange(5), [2, 0, 3])]
    [[0, 1], [], [2, 3, 4]]
    """
    ends = np.cumsum(sizes).tolist()
    return [flat[lo:hi] for lo, hi in zip([0, *ends[:-1]], ends)]


def median(values: np.ndarray) -> float:
    """``np.median`` of a short 1-D array (the same value), without its overhead; NaN when empty.

    Examples
    --------
    >>> median(np.array([4.0, 1.0, 3.0])), median(np.array([4.0, 1.0, 3.0, 2.0]))
    (3.0, 2.5)
    """
    s = np.sort(values)
    n = len(s)
    if n == 0:
        return math.nan
    return float(s[n // 2]) if n % 2 else float((s[n // 2 - 1] + s[n // 2]) / 2)


def row_medians(values: np.ndarray) -> np.ndarray:
    """``np.median(values, axis=1)`` of a 2-D array with a few short rows (the same values),
    without its overhead.

    Examples
    --------
    >>> row_medians(np.array([[4.0, 1.0, 3.0, 2.0], [0.0, 5.0, 9.0, 7.0]])).tolist()
    [2.5, 6.0]
    """
    s = np.sort(values, axis=1)
    n = s.shape[1]
    return s[:, n // 2] if n % 2 else (s[:, n // 2 - 1] + s[:, n // 2]) / 2


def first_occurrences(values: np.ndarray) -> np.ndarray:
    """Positions of the first occurrence of each distinct value of a non-negative integer
    array, in order of the values (``np.unique(values, return_index=True)[1]``).

    Examples
    --------
    >>> first_occurrences(np.array([5, 2, 5, 0, 2])).tolist()
    [3, 1, 0]
    """
    n = values.size
    order = np.argsort(values.astype(np.int64) * n + np.arange(n))
    s = values[order]
    keep = np.ones(n, dtype=bool)
    keep[1:] = s[1:] != s[:-1]
    return order[keep]


def segment_starts(sizes) -> np.ndarray:
    """Where each of consecutive segments of the given sizes starts in a flat array.

    Examples
    --------
    >>> segment_starts([3, 1, 2]).tolist()
    [0, 3, 4]
    """
    sizes = np.asarray(sizes, dtype=np.intp)
    return np.cumsum(sizes) - sizes


def positions_in_segments(sizes) -> np.ndarray:
    """For consecutive segments of the given sizes, each element's position in its own segment.

    Examples
    --------
    >>> positions_in_segments([3, 1, 2]).tolist()
    [0, 1, 2, 0, 0, 1]
    """
    sizes = np.asarray(sizes, dtype=np.intp)
    return np.arange(int(sizes.sum())) - np.repeat(segment_starts(sizes), sizes)


def row_blocks(height: int, width: int, pixels: int) -> list[slice]:
    """Slices of consecutive rows of an image ``height`` x ``width``, each about ``pixels``
    pixels (at least one row), covering all its rows.

    Examples
    --------
    >>> [(r.start, r.stop) for r in row_blocks(5, 4, 8)]
    [(0, 2), (2, 4), (4, 5)]
    """
    step = max(1, pixels // max(1, width))
    return [slice(r, min(r + step, height)) for r in range(0, height, step)]


def null_vectors_3x3(r0, r1, r2) -> tuple[np.ndarray, np.ndarray]:
    """For stacked 3x3 matrices of rank 2 given by their rows (each a tuple of three (K,)
    arrays), a null vector each: the largest of the cross products of two rows (they
    span the row space), unnormalised, and its squared norm.

    Examples
    --------
    >>> one = np.ones(1)
    >>> v, n2 = null_vectors_3x3((one, 0 * one, -one), (0 * one, one, -one), (one, one, -2 * one))
    >>> (v / np.sqrt(n2)[:, None] * np.sqrt(3)).round(6).tolist()
    [[1.0, 1.0, 1.0]]
    """
    rows = np.array([r0, r1, r2], dtype=float)             # (row, column, K)
    c = rows[_FIRST, _NEXT] * rows[_SECOND, _AFTER] - rows[_FIRST, _AFTER] * rows[_SECOND, _NEXT]
    square = c * c
    norm = square[:, 0] + square[:, 1] + square[:, 2]        # (pair, K)
    # ties keep the earlier product, as argmax would (and a NaN norm the products before it)
    second = norm[1] > norm[0]
    best_norm = np.maximum(norm[1], norm[0])
    third = norm[2] > best_norm
    best_norm = np.maximum(norm[2], best_norm)
    choice = np.where(third, 2, second.view(np.int8))
    return c[choice, :, np.arange(c.shape[2])], best_norm


#: The row pairs (0, 1), (0, 2), (1, 2) whose cross products :func:`null_vectors_3x3` compares,
#: and the columns of the cross product's terms (``u[1] v[2] - u[2] v[1]``, and cyclically).
_FIRST, _SECOND = np.array([[0], [0], [1]]), np.array([[1], [2], [2]])
_NEXT, _AFTER = np.array([1, 2, 0]), np.array([2, 0, 1])
