"""Shared timing helper for the benchmark scripts (run them as ``python scripts/NAME.py``)."""

from __future__ import annotations

import statistics
import time


def median_time(func, repeat: int) -> float:
    """Median wall time of ``func()`` over ``repeat`` calls, in seconds."""
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        func()
        times.append(time.perf_counter() - start)
    return statistics.median(times)
