"""The windowed loop: a bounded number in flight, lost workers retried, given up, or abandoned on stop;
items grouped into tasks, and split again when a task's worker dies."""

import subprocess
import sys
from concurrent.futures import Future

import pytest

from visionfit.batch.executors import (
    MAX_ATTEMPTS,
    MAX_CHUNK,
    TASK_SECONDS,
    StopRequest,
    WorkerLost,
    _DaskBackend,
    _Feed,
    _windowed,
    unordered,
)


class FakeBackend:
    """Runs each task at submission; ``lost`` maps an item to how many times a worker running it dies."""

    def __init__(self, lost=None, window=2, chunk=1, final=False):
        self.lost, self.window, self.submitted, self.most_in_flight, self.closed = dict(lost or {}), window, [], 0, None
        self.in_flight, self.chunk, self.final, self.tasks = 0, chunk, final, []

    def chunk_size(self, remaining):
        return self.chunk

    def submit(self, fn, chunk):
        self.submitted.extend(chunk)
        self.tasks.append(list(chunk))
        self.in_flight += 1
        self.most_in_flight = max(self.most_in_flight, self.in_flight)
        future = Future()
        dying = [item for item in chunk if self.lost.get(item, 0) > 0]
        for item in dying:
            self.lost[item] -= 1
        if dying:
            future.set_exception(WorkerLost("worker died", final=self.final))
        else:
            future.set_result([fn(item) for item in chunk])
        return future

    def wait_some(self, futures):
        return futures[:1]

    def result(self, future):
        self.in_flight -= 1
        return future.result()

    def close(self, unfinished):
        self.closed = list(unfinished)


def fail(item, message):
    return f"failed: {message}"


def test_at_most_a_window_is_in_flight_and_every_item_comes_back():
    backend = FakeBackend(window=3)
    out = dict(_windowed(lambda x: x * 10, range(20), backend, fail, StopRequest()))
    assert out == {i: i * 10 for i in range(20)}
    assert backend.most_in_flight == 3 and backend.closed == []


def test_a_lost_worker_is_retried_then_given_up():
    backend = FakeBackend(lost={1: MAX_ATTEMPTS - 1, 2: MAX_ATTEMPTS})
    out = dict(_windowed(lambda x: x, [0, 1, 2], backend, fail, StopRequest()))
    assert out == {0: 0, 1: 1, 2: "failed: worker died"}
    assert backend.submitted.count(1) == MAX_ATTEMPTS and backend.submitted.count(2) == MAX_ATTEMPTS


def test_after_a_stop_request_lost_items_are_abandoned_not_failed():
    stop = StopRequest()

    class StoppedWhileWaiting(FakeBackend):
        def wait_some(self, futures):
            stop.requested = True  # Ctrl-C arrives with both items in flight; item 0's worker dies of it
            return futures

    out = list(_windowed(lambda x: x, [0, 1, 2], StoppedWhileWaiting(lost={0: 1}), fail, stop))
    assert out == [(1, 1)], "item 0 gets no error line (a rerun does it); item 2 was never submitted"


def test_serial_stops_between_items():
    stop = StopRequest()
    seen = []
    for item, outcome in unordered(lambda x: x, range(10), fail=fail, stop=stop):
        seen.append(outcome)
        stop.requested = item == 2
    assert seen == [0, 1, 2]


def test_items_travel_in_chunks_and_a_lost_chunk_is_split_so_only_the_culprit_fails():
    backend = FakeBackend(lost={4: 2}, chunk=3, final=True)  # final, as on Dask: Dask retried it already
    out = dict(_windowed(lambda x: x * 10, range(8), backend, fail, StopRequest()))
    assert out == {**{i: i * 10 for i in range(8) if i != 4}, 4: "failed: worker died"}
    assert backend.tasks[:2] == [[0, 1, 2], [3, 4, 5]]
    assert [3] in backend.tasks and [5] in backend.tasks, "the lost chunk's items were resubmitted alone"
    assert sorted(backend.submitted).count(3) == 2 and backend.submitted.count(6) == 1


def test_a_heavy_item_travels_alone():
    feed = _Feed(["a", "b", [1], "c", [2], [3]], light=lambda item: isinstance(item, str))
    assert [feed.take(5) for _ in range(5)] == [["a", "b"], [[1]], ["c"], [[2]], [[3]]]
    assert feed.take(5) == [] and feed.remaining == 0


class FakeClient:
    def nthreads(self):
        return {"tcp://a": 1, "tcp://b": 1}

    def submit(self, fn, *args, pure=True):
        future = Future()
        future.set_result(fn(*args))
        return future


def test_dask_tasks_grow_to_the_target_time_and_shrink_towards_the_end():
    backend = _DaskBackend(FakeClient())
    assert backend.chunk_size(200) == 1, "one item while nothing is measured"
    outcomes = backend.result(backend.submit(lambda x: x, [1, 2]))
    assert outcomes == [1, 2]
    backend._item_seconds = TASK_SECONDS / 5
    assert backend.chunk_size(200) == 5 and backend.chunk_size(None) == 5
    assert backend.chunk_size(9) == 3, "9 left over 2 workers x 2: tasks of 3"
    assert backend.chunk_size(1) == 1
    backend._item_seconds = 1e-9
    assert backend.chunk_size(None) == MAX_CHUNK


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's allocator")
def test_a_worker_keeps_its_freed_memory_under_a_small_trim_threshold():
    """A Dask nanny's MALLOC_TRIM_THRESHOLD_=65536 made every array fault in afresh (thousands of
    page faults per image); the worker's allocator setting brings that back to what glibc does alone."""
    script = """
import resource, sys
import numpy as np
from visionfit.batch.allocator import keep_freed_memory
if sys.argv[1] == "keep":
    assert keep_freed_memory()
for _ in range(3):
    np.ones((360, 480)) * 2.0
before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(20):
    np.ones((360, 480)) * 2.0
print(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
"""
    env = {"MALLOC_TRIM_THRESHOLD_": "65536", "PATH": "/usr/bin:/bin"}
    faults = {mode: int(subprocess.run([sys.executable, "-c", script, mode], env={**env, "PYTHONPATH": sys.path[0]},
                                       capture_output=True, text=True, check=True).stdout)
              for mode in ("plain", "keep")}
    assert faults["plain"] > 20 * 300, "two 1.4 MB arrays mapped afresh each time: about 700 page faults"
    assert faults["keep"] < 200, faults
