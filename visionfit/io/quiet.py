"""Keep OpenCV's and libpng's own messages off the terminal: visionfit says what went wrong itself.

Used by the command line and by the folder runs' workers around a decode. The file
descriptor is the process's, so this is for code that decodes in one thread at a time.

OpenCV's log is silenced by its log level (``OPENCV_LOG_LEVEL``, set by
:func:`visionfit.cli.main` before OpenCV is imported, and here once more in case it
was imported earlier). libpng and some other decoders write straight to the C
library's stderr, which no Python setting reaches: :func:`c_stderr_silenced`
points file descriptor 2 at the null device around a decode.
"""

from __future__ import annotations

import os
import sys
from contextlib import contextmanager


def silence_opencv_log() -> None:
    import cv2

    try:
        cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_SILENT)
    except AttributeError:    # an OpenCV build without the logging utilities
        pass


@contextmanager
def c_stderr_silenced():
    """Send what C code writes to file descriptor 2 to the null device while the block runs.

    Python's own ``sys.stderr`` is flushed first and keeps working afterwards; the
    descriptor is restored however the block ends (Ctrl-C included).
    """
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError, AttributeError):    # no usable stderr: nothing to protect
        yield
        return
    try:
        null = os.open(os.devnull, os.O_WRONLY)
        try:
            os.dup2(null, 2)
        finally:
            os.close(null)
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)
