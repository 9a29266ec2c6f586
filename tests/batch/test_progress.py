"""Progress: a bar on a terminal, plain lines otherwise, nothing when quiet."""

import io

from visionfit.batch.progress import Progress, choose_mode


class Terminal(io.StringIO):
    def isatty(self):
        return True


def test_the_mode_follows_the_stream():
    assert choose_mode(False, Terminal()) == "bar"
    assert choose_mode(False, io.StringIO()) == "lines"
    assert choose_mode(True, Terminal()) == "quiet"


def test_the_bar_counts_images_and_errors():
    stream = Terminal()
    progress = Progress(3, mode="bar", stream=stream)
    for ok in (True, False, True):
        progress.update(ok)
    progress.note("error: broken.png: cannot read")
    progress.close()
    text = stream.getvalue()
    assert "3/3" in text and "errors=1" in text and "error: broken.png: cannot read" in text


def test_lines_are_periodic_and_say_rate_and_time_left():
    stream = io.StringIO()
    progress = Progress(4, mode="lines", stream=stream, every=0.0)
    progress.update(True)
    progress.update(False)
    first = stream.getvalue().splitlines()[-1]
    assert first.startswith("batch: 2/4 images, 1 error, ") and "images/s, about" in first and "s left" in first
    progress.update(True)
    progress.update(True)
    progress.close()
    assert stream.getvalue().splitlines()[-1].startswith("batch: 4/4 images, 1 error, ")


def test_quiet_writes_nothing():
    stream = io.StringIO()
    progress = Progress(2, mode="quiet", stream=stream)
    progress.update(False)
    progress.note("error: x")
    progress.close()
    assert stream.getvalue() == ""
