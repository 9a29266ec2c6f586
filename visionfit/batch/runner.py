"""A batch run: plan, process, append line by line, summarise; interrupted cleanly or resumed.

:func:`iter_results` yields each image's record as it finishes (already written
to ``results.jsonl``); :func:`run` consumes it, shows progress and returns a
:class:`BatchReport`. At the end (also after Ctrl-C or an error) the journal is
compacted to one line per image and ``summary.csv`` is written.
"""

from __future__ import annotations

import csv
import io
import os
import signal
import threading
from contextlib import contextmanager
from dataclasses import dataclass
from functools import partial

from ..errors import ParameterError, VisionfitError
from ..io.files import describe_os_error, write_text
from .executors import StopRequest, default_jobs, unordered
from .inputs import expand_inputs
from .journal import Journal
from .plan import make_settings, outside, plan_run
from .progress import Progress
from .work import DEFAULT_MAX_PIXELS, error_record, process_image

SUMMARY_NAME = "summary.csv"


@dataclass
class BatchReport:
    """What a run did.

    Attributes
    ----------
    out : str
        The output folder.
    total : int
        Images named by the inputs.
    processed, skipped : int
        Images processed in this run, and skipped because their line still held.
    failed, pending : int
        Images whose current line is an error, and images with no line (an interrupted run).
    interrupted : bool
        Whether Ctrl-C stopped the run.
    repaired : int
        Bytes of a torn last line cut off ``results.jsonl`` (0 for none).
    """

    out: str
    total: int = 0
    processed: int = 0
    skipped: int = 0
    failed: int = 0
    pending: int = 0
    interrupted: bool = False
    repaired: int = 0

    @property
    def exit_status(self) -> int:
        """130 when interrupted, 1 when some image failed, else 0."""
        return 130 if self.interrupted else 1 if self.failed else 0

    def describe(self) -> str:
        """One line: how many images, done, skipped, failed."""
        text = (f"batch: {self.total} images, {self.processed} processed, {self.skipped} already done, "
                f"{self.failed} failed")
        if self.pending:
            text += f", {self.pending} not done yet"
        return text + f"; results in {os.path.join(self.out, 'results.jsonl')}"


class _Batch:
    """One run's state between its planning and its summary."""

    def __init__(self, inputs, out, *, client=None, jobs=None, render=False, with_points=False,
                 content_hash=False, retry_errors=False, max_pixels=DEFAULT_MAX_PIXELS, stop=None, **params):
        self.out = os.fspath(out)
        self.client, self.stop = client, stop or StopRequest()
        self.jobs = _check_jobs(jobs)
        self.settings = make_settings(params, max_pixels, with_points)
        paths = outside(expand_inputs(inputs), self.out)
        self.journal = Journal.open(self.out)
        self.plan = plan_run(paths, self.journal.records, self.settings, self.out, render=render,
                             content_hash=content_hash, retry_errors=retry_errors)
        self.report = BatchReport(self.out, total=len(paths), skipped=self.plan.skipped,
                                  repaired=self.journal.repaired)

    def records(self):
        todo = self.plan.todo
        jobs = max(1, min(self.jobs, len(todo)))
        work = partial(process_image, settings=self.settings)
        for _task, record in unordered(work, todo, fail=self._unprocessed, jobs=jobs, client=self.client,
                                       stop=self.stop):
            self.journal.append(record)
            self.report.processed += 1
            yield record
        self.report.interrupted = self.stop.requested and self.report.processed < len(todo)

    def _unprocessed(self, task, message: str) -> dict:
        return error_record(task, self.settings, message)

    def finish(self, failing: bool) -> BatchReport:
        """Compact the journal, write the summary, count; while already failing, never mask the error."""
        try:
            self.journal.compact()
            write_summary(self.out, self.plan.paths, self.journal.records)
        except (VisionfitError, OSError):
            if not failing:
                raise
        finally:
            self.journal.close()
        self._count()
        return self.report

    def _count(self) -> None:
        current = [self.journal.records.get(p) for p in self.plan.paths]
        self.report.pending = sum(r is None for r in current)
        self.report.failed = sum(r is not None and r.get("status") != "ok" for r in current)


def _check_jobs(jobs) -> int:
    if jobs is None:
        return default_jobs()
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ParameterError(f"jobs must be a positive integer, got {jobs!r}")
    return jobs


def iter_results(inputs, out, *, client=None, jobs=None, render=False, with_points=False, content_hash=False,
                 retry_errors=False, max_pixels=DEFAULT_MAX_PIXELS, stop=None, **params):
    """Yield the record of each image as it finishes, already appended to ``OUT/results.jsonl``.

    Takes the arguments of :func:`run`, and ``stop`` (a
    :class:`~visionfit.batch.executors.StopRequest`: once set, nothing more is
    submitted and the images in flight finish). Closing the generator early
    abandons the images in flight; their lines are simply not written, and a
    rerun does them.
    """
    batch = _Batch(inputs, out, client=client, jobs=jobs, render=render, with_points=with_points,
                   content_hash=content_hash, retry_errors=retry_errors, max_pixels=max_pixels, stop=stop,
                   **params)
    yield from _drive(batch)


def _drive(batch: _Batch):
    failing = True
    try:
        yield from batch.records()
        failing = False
    finally:
        batch.finish(failing)


def run(inputs, out, *, client=None, jobs=None, render=False, with_points=False, content_hash=False,
        retry_errors=False, max_pixels=DEFAULT_MAX_PIXELS, progress="quiet", **params) -> BatchReport:
    """Detect ellipses in every image of ``inputs``; one JSON line per image in ``OUT/results.jsonl``.

    Parameters
    ----------
    inputs : str, path-like or sequence of them
        Folders (searched recursively), glob patterns, text files listing paths, image paths.
    out : str or path-like
        Output folder: ``results.jsonl``, ``summary.csv`` and, with ``render``, ``render/``.
    client : distributed.Client, optional
        Run on this Dask cluster (workers read the images from shared storage).
    jobs : int, optional
        Worker processes on this machine (default: one per core; 1 runs in this process).
    render : bool
        Also write each image with its detections drawn, under ``OUT/render/``.
    with_points : bool
        Include each detection's supporting edge points in its line.
    content_hash : bool
        Tell changed files by their SHA-256 instead of their size and modification time.
    retry_errors : bool
        Process again the images whose line is an error.
    max_pixels : int
        Largest image (width x height) accepted; bigger ones get an error line.
    progress : {"quiet", "bar", "lines"}
        How to show progress on standard error.
    **params
        Parameters of :func:`visionfit.detect`.

    Returns
    -------
    BatchReport
        ``exit_status`` is 0 when every image succeeded, 1 when some failed, 130 after Ctrl-C.

    Raises
    ------
    ParameterError
        For inputs that name nothing, a bad parameter, a bad ``jobs``.
    VisionfitError
        When the output folder cannot be written (a full disk: the lines written so far stay whole).
    """
    stop = StopRequest()
    batch = _Batch(inputs, out, client=client, jobs=jobs, render=render, with_points=with_points,
                   content_hash=content_hash, retry_errors=retry_errors, max_pixels=max_pixels, stop=stop,
                   **params)
    shown = Progress(len(batch.plan.todo), mode=progress)
    if batch.report.repaired:
        shown.note(f"batch: cut a torn last line ({batch.report.repaired} bytes, left by a killed run) "
                   f"off {batch.journal.path}")
    with _first_interrupt_stops(stop, shown):
        try:
            for record in _drive(batch):
                shown.update(record["status"] == "ok")
                if record["status"] != "ok":
                    shown.note(f"error: {record['error']}")
        except KeyboardInterrupt:
            batch.report.interrupted = True
        finally:
            shown.close()
    return batch.report


@contextmanager
def _first_interrupt_stops(stop: StopRequest, shown: Progress):
    """While inside: the first Ctrl-C sets ``stop`` (the images in flight finish), the second interrupts."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def on_interrupt(signum, frame):
        if stop.requested:
            raise KeyboardInterrupt
        stop.requested = True
        shown.note("batch: stopping after the images in flight (Ctrl-C again to abandon them)")

    previous = signal.signal(signal.SIGINT, on_interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def write_summary(out: str, paths, records: dict) -> None:
    """``OUT/summary.csv``: image, count, time, status, error; one row per input, in input order."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(["image", "count", "seconds", "status", "error"])
    for path in paths:
        record = records.get(path)
        if record is None:
            writer.writerow([path, "", "", "pending", ""])
            continue
        count = len(record["detections"]) if "detections" in record else ""
        writer.writerow([path, count, record.get("seconds", ""), record["status"], record.get("error") or ""])
    target = os.path.join(out, SUMMARY_NAME)
    try:
        write_text(target, buffer.getvalue())
    except OSError as exc:
        raise VisionfitError(f"{target}: cannot write the summary ({describe_os_error(exc)})") from None
