"""Shared timing helper for the benchmark scripts (run them as ``python scripts/NAME.py``)."""

from __future__ import annotations

import statistics
import time

#: The clock of the timings: wall time, or ``time.process_time`` (the process's CPU time, which
#: time slices given to other processes do not count) where a script is asked for it.
clock = time.perf_counter


def median_time(func, repeat: int) -> float:
    """Median time (:data:`clock`) of ``func()`` over ``repeat`` calls, in seconds."""
    return interleaved_medians([func], repeat)[0]


def interleaved_medians(funcs, repeat: int) -> list[float]:
    """Median time (:data:`clock`) of each function, timed in turn within each of ``repeat`` rounds
    (so that a slow spell of a shared machine hits them all alike), in seconds."""
    times = [[] for _ in funcs]
    for _ in range(repeat):
        for func, samples in zip(funcs, times):
            start = clock()
            func()
            samples.append(clock() - start)
    return [statistics.median(samples) for samples in times]
