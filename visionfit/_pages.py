"""Fresh memory in ordinary pages while the detector runs.

numpy asks the kernel for transparent huge pages (``madvise(MADV_HUGEPAGE)``) for every
array of 4 MB or more. Where the kernel's THP ``defrag`` setting is ``madvise`` (a common
default), the first touch of such an array waits for the kernel to compact memory into a
free 2 MB page, and on a machine whose memory is fragmented (a long-running one, or a
virtual machine that hands freed memory back to its host) that wait can cost more than the
detector's own work: on a 44-megapixel image, a first ``detect`` spent 163 ms per megapixel
in the kernel against 29 in user time, and 22 with ordinary pages. The detector touches each
large array a few times and frees it (edge maps, gradients, labels), so huge pages buy it
little in fewer TLB misses. :func:`small_pages` turns numpy's request off while the
detector runs and restores what was there when the last concurrent call ends; a user who
set ``NUMPY_MADVISE_HUGEPAGE`` (numpy's own switch) keeps their choice.
"""

from __future__ import annotations

import functools
import os
import threading

try:
    from numpy._core.multiarray import _set_madvise_hugepage
except ImportError:                     # numpy 1.x
    try:
        from numpy.core.multiarray import _set_madvise_hugepage
    except ImportError:
        _set_madvise_hugepage = None

_lock = threading.Lock()
_holders = 0
_saved = None


def _enter() -> None:
    global _holders, _saved
    with _lock:
        if _holders == 0:
            _saved = _set_madvise_hugepage(False)
        _holders += 1


def _leave() -> None:
    global _holders
    with _lock:
        _holders -= 1
        if _holders == 0:
            _set_madvise_hugepage(_saved)


def small_pages(func):
    """``func`` run with numpy's huge-page request off (restored after the last of
    concurrent calls in any thread), unless the user set ``NUMPY_MADVISE_HUGEPAGE``.

    Examples
    --------
    >>> import numpy as np
    >>> @small_pages
    ... def total(n):
    ...     return float(np.ones(n).sum())
    >>> total(1_000_000)
    1000000.0
    """
    @functools.wraps(func)
    def run(*args, **kwargs):
        if _set_madvise_hugepage is None or "NUMPY_MADVISE_HUGEPAGE" in os.environ:
            return func(*args, **kwargs)
        _enter()
        try:
            return func(*args, **kwargs)
        finally:
            _leave()
    return run
