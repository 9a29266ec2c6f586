"""The command line: ``visionfit fit | detect | compare | demo | experiments``.

:func:`main` is the entry point. It catches Ctrl-C before anything heavy is
imported (the parser, and through it numpy, OpenCV and SciPy, are imported inside
its guard), so an interrupt at any moment, start-up included, gives one line
("visionfit: interrupted") and exit status 130. :mod:`.parser` builds the
argument parser and turns errors into one line on stderr and an exit status;
:mod:`.commands` and :mod:`.image_commands` carry out the sub-commands;
:mod:`.output` writes their files and standard output.

Rooms it may import: geometry, io, fitting, detection, cross_check, drawing, experiments.
"""

from __future__ import annotations

import os
import signal
import sys

#: Exit status after Ctrl-C (128 + SIGINT), as shells report it.
INTERRUPTED = 130


def main(argv=None) -> int:
    """Run the command line with the arguments ``argv`` (default: ``sys.argv[1:]``); return the exit status."""
    try:
        if getattr(signal.getsignal(signal.SIGINT), "visionfit_start_up", False):
            # set by visionfit/__init__ while the command line starts; from here on, KeyboardInterrupt
            signal.signal(signal.SIGINT, signal.default_int_handler)
        os.environ.setdefault("OPENCV_LOG_LEVEL", "SILENT")   # before OpenCV is first imported
        from .parser import run

        return run(argv)
    except KeyboardInterrupt:
        return interrupted()


def interrupted() -> int:
    """Say that the run was interrupted (once, whatever further Ctrl-Cs come) and give its status."""
    try:
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    except ValueError:    # not the main thread
        previous = None
    try:
        sys.stderr.write("visionfit: interrupted\n")
        sys.stderr.flush()
    except (OSError, ValueError):
        pass
    if previous is not None:
        signal.signal(signal.SIGINT, previous)
    return INTERRUPTED


def build_parser():
    """The argument parser (see :func:`visionfit.cli.parser.build_parser`)."""
    from .parser import build_parser as build

    return build()


__all__ = ["build_parser", "main"]
