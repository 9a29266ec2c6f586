"""A worker process keeps the memory it freed for its next image instead of handing it back at once.

Detection allocates and frees arrays of a few megabytes per image. With
glibc's defaults those come back from the heap, but a small
``MALLOC_TRIM_THRESHOLD_`` in the environment (a Dask nanny sets 65536 for the
workers it starts, and writes it into the environment of the process that
started the cluster, so the ``--jobs`` workers forked later inherit it too)
turns off glibc's adaptive thresholds: every array over 128 KiB is then mapped
and unmapped again, and its pages fault in afresh, about 5,600 page faults and
a quarter more CPU time per 480x360 image. :func:`keep_freed_memory` sets the
thresholds that glibc's adaptive rule would reach by itself, once per process;
a worker then keeps at most :data:`TRIM_THRESHOLD` bytes of freed memory above
its own peak. It does nothing where the C library is not glibc.
"""

from __future__ import annotations

import ctypes
import sys

#: Arrays from this size on are mapped on their own (glibc's adaptive rule stops at 32 MiB on 64-bit systems).
MMAP_THRESHOLD = 32 * 2**20

#: Freed memory at the top of the heap beyond this goes back to the system (glibc's rule: twice the above).
TRIM_THRESHOLD = 2 * MMAP_THRESHOLD

_M_TRIM_THRESHOLD = -1
_M_MMAP_THRESHOLD = -3

_state: dict = {}


def keep_freed_memory() -> bool:
    """Set this process's allocator thresholds (once); whether they are set.

    Examples
    --------
    >>> keep_freed_memory() in (True, False)
    True
    """
    if "set" not in _state:
        _state["set"] = _set_thresholds()
    return _state["set"]


def _set_thresholds() -> bool:
    if not sys.platform.startswith("linux"):
        return False
    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes, mallopt.restype = (ctypes.c_int, ctypes.c_int), ctypes.c_int
    return bool(mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD)) and bool(mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD))
