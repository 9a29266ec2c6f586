"""Where the images are processed: this process, worker processes, or a Dask cluster.

:func:`unordered` applies a function to every item and yields ``(item,
outcome)`` as each finishes. Only a small window (about two tasks per
worker) is in flight at a time, so memory stays bounded however many items
there are, and a stop request (the first Ctrl-C) stops new submissions while the
items in flight finish. A worker process that dies takes only its items in
flight with it: they are submitted again (Dask does this itself; a pool of
processes is rebuilt), and an item that keeps killing workers gets the outcome
of ``fail``. Dask is imported only when a client is given.

On Dask, several items go in one task (:func:`run_chunk`), as many as take
about :data:`TASK_SECONDS` of CPU time by the time measured so far, fewer
towards the end so that the last tasks spread over every worker: each task
costs the scheduler, the client and the worker some milliseconds of CPU time of
their own, as much as a third of an image's detection. CPU time, not wall
time: on a busy machine an item takes longer, but so does that overhead. A
chunk whose worker died, or that the cluster failed, is split and its items are
submitted one by one, so only the item at fault gets the outcome of ``fail``.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing as mp
import os
import signal
import threading
import time
from collections.abc import Sized
from dataclasses import dataclass

from .allocator import keep_freed_memory

#: How often an item may be in flight when its worker process dies before it is given up.
MAX_ATTEMPTS = 3

#: Seconds between looks at a stop request while waiting for results.
POLL_SECONDS = 0.25

#: About how much CPU time one Dask task should take, seconds (its items' own).
TASK_SECONDS = 0.5

#: The most items in one Dask task.
MAX_CHUNK = 32


@dataclass
class StopRequest:
    """Set ``requested`` (the first Ctrl-C does) to submit nothing more and let the work in flight finish."""

    requested: bool = False


class WorkerLost(Exception):
    """The worker process running an item died; ``final`` when it must not be retried."""

    def __init__(self, message: str, final: bool = False):
        super().__init__(message)
        self.final = final


def default_jobs() -> int:
    """The number of cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def unordered(fn, items, *, fail, jobs: int = 1, client=None, stop: StopRequest | None = None, light=None):
    """Yield ``(item, fn(item))`` for every item, in the order they finish.

    Parameters
    ----------
    fn : callable
        A picklable function of one item (run in another process unless ``jobs == 1``).
    items : iterable
        Consumed lazily, a few at a time.
    fail : callable
        ``fail(item, message)`` gives the outcome of an item that could not be run
        (its worker died too often, or the cluster raised).
    jobs : int
        Worker processes on this machine; 1 runs in this process.
    client : distributed.Client, optional
        Run on this Dask cluster instead (``jobs`` is then ignored).
    stop : StopRequest, optional
        Checked before each submission.
    light : callable, optional
        ``light(item)`` is false for an item too big to travel with others (an
        image array): it goes in a task of its own. By default every item may.

    Examples
    --------
    >>> sorted(unordered(abs, [-2, 1], fail=None))
    [(-2, 2), (1, 1)]
    """
    stop = stop or StopRequest()
    if client is None and jobs == 1:
        yield from _serial(fn, items, stop)
        return
    backend = _DaskBackend(client) if client is not None else _ProcessBackend(jobs)
    yield from _windowed(fn, items, backend, fail, stop, light)


def run_chunk(fn, chunk: list) -> tuple:
    """In a worker: ``[fn(item) for item in chunk]`` and the CPU seconds it took."""
    _prepare_worker()
    start = time.thread_time()
    outcomes = [fn(item) for item in chunk]
    return outcomes, time.thread_time() - start


def _prepare_worker() -> None:
    """Once in each worker process (a pool's or Dask's): OpenCV gets one thread, as the workers
    are the parallelism, and the allocator keeps freed memory (:mod:`.allocator`)."""
    if _PREPARED:
        return
    import cv2

    cv2.setNumThreads(1)
    keep_freed_memory()
    _PREPARED.append(True)


_PREPARED: list = []


def _serial(fn, items, stop):
    for item in items:
        if stop.requested:
            return
        yield item, fn(item)


def _windowed(fn, items, backend, fail, stop, light=None):
    pending, feed = {}, _Feed(items, light)
    try:
        while True:
            while not stop.requested and len(pending) < backend.window:
                chunk = feed.take(backend.chunk_size(feed.remaining))
                if not chunk:
                    break
                pending[backend.submit(fn, chunk)] = (chunk, 1)
            if not pending:
                return
            for future in backend.wait_some(list(pending)):
                chunk, attempts = pending.pop(future)
                try:
                    yield from zip(chunk, backend.result(future))
                except WorkerLost as lost:
                    if stop.requested:
                        continue  # abandoned: the workers may have died of the same Ctrl-C, not of these items
                    if len(chunk) > 1:  # split, so that only the item at fault gets its failure
                        for item in chunk:
                            pending[backend.submit(fn, [item])] = ([item], 1)
                    elif lost.final or attempts >= MAX_ATTEMPTS:
                        yield chunk[0], fail(chunk[0], str(lost))
                    else:
                        pending[backend.submit(fn, chunk)] = (chunk, attempts + 1)
    finally:
        backend.close(list(pending))


class _Feed:
    """The items, taken a chunk at a time; ``remaining`` is how many are left (None for an iterator)."""

    def __init__(self, items, light=None):
        self.remaining = len(items) if isinstance(items, Sized) else None
        self._source, self._light, self._held = iter(items), light, []

    def take(self, size: int) -> list:
        """Up to ``size`` items; an item that is not light comes alone."""
        chunk = []
        while len(chunk) < size:
            item = self._held.pop() if self._held else next(self._source, _END)
            if item is _END:
                break
            if self._light is not None and not self._light(item):
                if chunk:
                    self._held.append(item)
                else:
                    chunk.append(item)
                break
            chunk.append(item)
        if self.remaining is not None:
            self.remaining -= len(chunk)
        return chunk


_END = object()


class _ProcessBackend:
    """A pool of worker processes, rebuilt when one of them dies."""

    def __init__(self, jobs: int):
        self.jobs = jobs
        self.window = 2 * jobs
        self._pool = self._new_pool()

    @staticmethod
    def chunk_size(remaining) -> int:
        """One item per task: a pool's own cost per task is a fraction of a millisecond."""
        return 1

    def _new_pool(self):
        return cf.ProcessPoolExecutor(max_workers=self.jobs, mp_context=_worker_context(),
                                      initializer=_worker_setup, initargs=(os.getpid(),))

    def submit(self, fn, chunk):
        try:
            return self._pool.submit(run_chunk, fn, chunk)
        except cf.BrokenExecutor:
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = self._new_pool()
            return self._pool.submit(run_chunk, fn, chunk)

    def wait_some(self, futures):
        return cf.wait(futures, timeout=POLL_SECONDS, return_when=cf.FIRST_COMPLETED).done

    def result(self, future):
        try:
            return future.result()[0]
        except cf.BrokenExecutor:
            raise WorkerLost("the worker process died while this image was in flight "
                             f"({MAX_ATTEMPTS} times; out of memory?)") from None

    def close(self, unfinished) -> None:
        abandon = bool(unfinished)
        if abandon:
            for process in list((getattr(self._pool, "_processes", None) or {}).values()):
                process.terminate()
        self._pool.shutdown(wait=not abandon, cancel_futures=True)


def _worker_context():
    """Workers forked from a fresh server that has imported visionfit but run nothing: forking this
    process could copy OpenCV's thread pool in a locked state (the workers then hang); spawning would
    import visionfit again in every worker."""
    if "forkserver" not in mp.get_all_start_methods():
        return mp.get_context("spawn")
    context = mp.get_context("forkserver")
    context.set_forkserver_preload(["visionfit.batch.work"])
    return context


def _worker_setup(main_pid: int) -> None:
    """In each worker: Ctrl-C is the main process's to handle, and the worker ends when the main
    process is gone (killed: nothing else would end it, as it holds its own queue's pipes open)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_end_with, args=(main_pid,), daemon=True).start()


def _end_with(pid: int) -> None:
    while _alive(pid):
        time.sleep(POLL_SECONDS)
    os._exit(1)


def _alive(pid: int) -> bool:
    """Whether a process is running (a zombie, dead but not yet reaped, is not)."""
    try:
        with open(f"/proc/{pid}/stat", encoding="ascii") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] not in ("Z", "X")
    except FileNotFoundError:
        return False
    except OSError:
        pass
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass
    return True


class _DaskBackend:
    """An existing Dask ``distributed`` client; the cluster reruns the tasks of a lost worker itself."""

    def __init__(self, client):
        self.client = client
        self.threads = sum(client.nthreads().values()) or 1
        self.window = 2 * self.threads + 2
        self._item_seconds = None

    def chunk_size(self, remaining) -> int:
        """Items for the next task: about TASK_SECONDS of CPU time, and no more than the remaining
        items spread twice over every worker thread (one item while nothing is measured yet)."""
        if self._item_seconds is None:
            return 1
        size = int(TASK_SECONDS / max(self._item_seconds, 1e-6))
        if remaining is not None:
            size = min(size, -(-remaining // (2 * self.threads)))
        return max(1, min(MAX_CHUNK, size))

    def submit(self, fn, chunk):
        return self.client.submit(run_chunk, fn, chunk, pure=False)

    def wait_some(self, futures):
        import distributed

        try:
            with self.client.as_current():  # wait() uses the current client: not always this one
                return distributed.wait(futures, timeout=POLL_SECONDS, return_when="FIRST_COMPLETED").done
        except (TimeoutError, distributed.TimeoutError):
            return set()

    def result(self, future):
        from distributed import KilledWorker

        try:
            outcomes, seconds = future.result()
        except KilledWorker as exc:
            raise WorkerLost(f"Dask workers kept dying while processing this image ({exc})", final=True) from None
        except Exception as exc:  # noqa: BLE001 - the cluster's failure of one item, reported as its outcome
            raise WorkerLost(f"the Dask cluster failed on this image ({type(exc).__name__}: {exc})",
                             final=True) from None
        per_item = seconds / max(len(outcomes), 1)
        self._item_seconds = per_item if self._item_seconds is None else 0.7 * self._item_seconds + 0.3 * per_item
        return outcomes

    def close(self, unfinished) -> None:
        if unfinished:
            self.client.cancel(unfinished)
