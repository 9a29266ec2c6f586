"""Shared timing helper for the benchmark scripts (run them as ``python scripts/NAME.py``)."""

from __future__ import annotations

import statistics
import time


def median_time(func, repeat: int) -> float:
    """Median wall time of ``func()`` over ``repeat`` calls, in seconds."""
    return interleaved_medians([func], repeat)[0]


def interleaved_medians(funcs, repeat: int) -> list[float]:
    """Median wall time of each function, timed in turn within each of ``repeat`` rounds
    (so that a slow spell of a shared machine hits them all alike), in seconds."""
    times = [[] for _ in funcs]
    for _ in range(repeat):
        for func, samples in zip(funcs, times):
            start = time.perf_counter()
            func()
            samples.append(time.perf_counter() - start)
    return [statistics.median(samples) for samples in times]
