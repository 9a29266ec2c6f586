"""Progress of a batch: a tqdm bar on a terminal, plain periodic lines otherwise, or nothing.

The bar shows the images done, the rate, the time left and the errors so far;
off a terminal (a log file, CI) a line such as ``batch: 120/500 images, 3
errors, 14.2 images/s, about 27 s left`` is printed every ``every`` seconds
and at the end. Error messages of single images go through :meth:`Progress.note`
so that they do not tear the bar.
"""

from __future__ import annotations

import sys
import time


class Progress:
    """Counts finished images and shows them.

    Parameters
    ----------
    total : int
        Images to process in this run.
    mode : {"bar", "lines", "quiet"}
    stream : file, optional
        Where to write (default standard error).
    every : float
        Seconds between lines in ``"lines"`` mode.
    """

    def __init__(self, total: int, mode: str = "lines", stream=None, every: float = 10.0):
        self.total, self.mode, self.every = total, mode, every
        self.stream = stream if stream is not None else sys.stderr
        self.done = self.errors = 0
        self._start = self._last = time.monotonic()
        self._bar = self._new_bar() if mode == "bar" else None

    def _new_bar(self):
        from tqdm import tqdm

        return tqdm(total=self.total, unit="img", file=self.stream, dynamic_ncols=True, smoothing=0.1,
                    postfix={"errors": 0})

    def update(self, ok: bool) -> None:
        """One more image finished (``ok`` False for an error)."""
        self.done += 1
        self.errors += not ok
        if self._bar is not None:
            if not ok:
                self._bar.set_postfix(errors=self.errors, refresh=False)
            self._bar.update(1)
        elif self.mode == "lines" and time.monotonic() - self._last >= self.every:
            self._print_line()

    def note(self, text: str) -> None:
        """Print a message (an image's error) without disturbing the bar."""
        if self.mode == "quiet":
            return
        if self._bar is not None:
            self._bar.write(text, file=self.stream)
        else:
            print(text, file=self.stream, flush=True)

    def status_line(self) -> str:
        """``batch: DONE/TOTAL images, E errors, R images/s, about T s left``."""
        elapsed = max(time.monotonic() - self._start, 1e-9)
        rate = self.done / elapsed
        left = (self.total - self.done) / rate if rate > 0 else float("nan")
        eta = f", about {left:.0f} s left" if self.done < self.total and rate > 0 else ""
        return (f"batch: {self.done}/{self.total} images, {self.errors} error{'s' * (self.errors != 1)}, "
                f"{rate:.1f} images/s{eta}")

    def _print_line(self) -> None:
        self._last = time.monotonic()
        print(self.status_line(), file=self.stream, flush=True)

    def close(self) -> None:
        """End the bar, or print the last line."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None
        elif self.mode == "lines" and self.done:
            self._print_line()


def choose_mode(quiet: bool, stream=None) -> str:
    """``"quiet"``, ``"bar"`` on a terminal, else ``"lines"``."""
    stream = stream if stream is not None else sys.stderr
    if quiet:
        return "quiet"
    isatty = getattr(stream, "isatty", None)
    return "bar" if isatty is not None and isatty() else "lines"
