"""The windowed loop: a bounded number in flight, lost workers retried, given up, or abandoned on stop."""

from concurrent.futures import Future

from visionfit.batch.executors import (
    MAX_ATTEMPTS,
    StopRequest,
    WorkerLost,
    _windowed,
    unordered,
)


class FakeBackend:
    """Runs each item at submission; ``lost`` maps an item to how many times its worker dies."""

    def __init__(self, lost=None, window=2):
        self.lost, self.window, self.submitted, self.most_in_flight, self.closed = dict(lost or {}), window, [], 0, None
        self.in_flight = 0

    def submit(self, fn, item):
        self.submitted.append(item)
        self.in_flight += 1
        self.most_in_flight = max(self.most_in_flight, self.in_flight)
        future = Future()
        if self.lost.get(item, 0) > 0:
            self.lost[item] -= 1
            future.set_exception(WorkerLost("worker died"))
        else:
            future.set_result(fn(item))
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
