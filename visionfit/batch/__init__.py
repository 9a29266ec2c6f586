"""Batch runs over folders: every image gets its result or its error, line by line.

:func:`run` (and :func:`iter_results`, which yields the records as they finish)
detects ellipses in every image of folders, globs or path lists and appends one
JSON line per image to ``OUT/results.jsonl``; a rerun skips what is already
there with the same parameters and the same file, and repairs a line torn by a
killed process. The work runs in this process, in ``jobs`` worker processes, or
on a Dask cluster (``client=``; :func:`local_client` starts one on this machine).
:func:`detect_many` is the in-memory form.
:mod:`.command` is the ``visionfit batch`` sub-command.

Rooms it may import: geometry, io, fitting, detection, cross_check, drawing.
"""

from .cluster import local_client
from .many import detect_many
from .runner import BatchReport, iter_results, run

__all__ = ["BatchReport", "detect_many", "iter_results", "local_client", "run"]
